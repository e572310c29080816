"""The long table of a batch: its columns (:class:`_Layout`), the status values, the defaults.

One row per case and muscle string. The posture columns are the model's coordinates in SI
(``<coordinate>_rad`` or ``_m``), the loads in N, torques in N·m (N for a slide); a case that is
not solved keeps its rows with NaN forces and a ``status`` from :data:`STATUS_VALUES`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd

from limbsim.sharing import Status

TABLE_JOINTS = ("shoulder", "elbow", "wrist")
"""The posed joints of the default model's table (:data:`TABLE_COLUMNS`): the paper arm's,
which :mod:`limbsim.models.paper_arm` registers as the default model. The batch reads a loaded model's
own ``joint_names`` and refuses one whose joints are not these (its columns would not fit)."""

INVALID_INPUT = "INVALID_INPUT"
"""Status of a case whose input (angles, load, site) cannot be solved; the message says why."""

STATUS_VALUES = (*(s.name for s in Status), INVALID_INPUT)
"""Every value of the ``status`` column: :class:`limbsim.sharing.Status` names and
``INVALID_INPUT``. Only ``OPTIMAL`` counts as solved."""

_OPTIMAL = Status.OPTIMAL.name
_SOLVER_ERROR = Status.SOLVER_ERROR.name
_RETRIED_ON_RESUME = frozenset(s.name for s in (Status.INACCURATE, Status.ITERATION_LIMIT,
                                                Status.SOLVER_ERROR))
"""Statuses a resume solves again: a retry can change them. INFEASIBLE and INVALID_INPUT are
answers about the input under the recorded settings (which a resume checks are unchanged)."""

ANGLE_COLUMNS = tuple(f"{j}_rad" for j in TABLE_JOINTS)  # output angles: joint angles, rad
REQUIRED_TORQUE_COLUMNS = tuple(f"required_torque_{j}_Nm" for j in TABLE_JOINTS)
LOAD_DIR_COLUMNS = ("load_dir_x", "load_dir_y", "load_dir_z")
BALANCE_COLUMN = "balance_max_abs_Nm"
"""A generic model's last column: MuJoCo's closed-loop balance of the case, max over the
balanced coordinates, N·m (NaN where not checked; see :mod:`limbsim.solve.closed_loop`)."""

CASE_KEY = ("posture_id", "load_N", "objective")
"""Columns that identify a case (resume skips cases whose key is in the file)."""

_PER_MUSCLE = ("muscle", "force_N", "activation")
_INT_COLUMNS = ("posture_id", "iterations")
_STR_COLUMNS = ("load_site", "objective", "muscle", "status", "message")


@dataclass(frozen=True)
class _Layout:
    """The columns of one batch's long table: the posture columns and the required-torque
    columns are the model's (the paper arm's three joints, or a generic model's independent
    coordinates and balanced coordinates); a generic model adds :data:`BALANCE_COLUMN`."""

    coordinate_columns: tuple[str, ...]  # a case's posture, SI: <coordinate>_rad or _m
    torque_columns: tuple[str, ...]  # required_torque_<balanced>_Nm (or _N for a slide)
    balance: bool = False

    @property
    def columns(self) -> tuple[str, ...]:
        return ("posture_id", *self.coordinate_columns, "load_N", "load_site", *LOAD_DIR_COLUMNS,
                "objective", "muscle", "force_N", "activation", "status", "message",
                "residual_Nm", "iterations", *self.torque_columns, "objective_value",
                "min_load_N", "max_load_N", *((BALANCE_COLUMN,) if self.balance else ()))

    @property
    def header(self) -> str:
        return ",".join(self.columns) + "\n"

    @property
    def case_columns(self) -> tuple[str, ...]:
        return tuple(c for c in self.columns if c not in _PER_MUSCLE)

    @property
    def schema(self) -> dict[str, str]:
        return {c: ("int64" if c in _INT_COLUMNS else "str" if c in _STR_COLUMNS else "float64")
                for c in self.columns}

    @property
    def input_columns(self) -> tuple[str, ...]:
        """A case's input besides its key (compared on resume)."""
        return (*self.coordinate_columns, "load_site", *LOAD_DIR_COLUMNS)

    def fields(self, names: Sequence[str]) -> tuple[int, ...]:
        return tuple(self.columns.index(c) for c in names)


_PAPER_LAYOUT = _Layout(ANGLE_COLUMNS, REQUIRED_TORQUE_COLUMNS)

TABLE_COLUMNS: tuple[str, ...] = _PAPER_LAYOUT.columns
"""Columns of the paper arm's long table and the CSV header, in order (a generic model's table
has its own coordinates and balanced coordinates in their places, and :data:`BALANCE_COLUMN`
last)."""

_SCHEMA = _PAPER_LAYOUT.schema
_HEADER = _PAPER_LAYOUT.header


def _layout_from_columns(columns: Sequence[str]) -> _Layout | None:
    """The layout whose header is ``columns``, or None when it is not a results header."""
    columns = tuple(columns)
    if columns == TABLE_COLUMNS:
        return _PAPER_LAYOUT
    try:
        i_load, i_torque = columns.index("load_N"), columns.index("iterations") + 1
        i_end = columns.index("objective_value")
    except ValueError:
        return None
    layout = _Layout(columns[1:i_load], columns[i_torque:i_end], balance=True)
    return layout if layout.columns == columns else None


DEFAULT_LOAD_N = 30.0  # N, when no load is given: the same default as `limbsim solve`
DEFAULT_LOAD_SITE = "hand_end"
DEFAULT_LOAD_DIRECTION = (0.0, 0.0, -1.0)  # straight down
AUTO_PROGRESS_CASES = 200  # a progress bar is shown by default above this many cases (on a tty)
MAX_AUTO_CHUNK = 32  # cases per chunk at most by default: ~0.1 s of work between writes
MAX_AUTO_CHUNK_FAST = 2048  # the fast backend batches a chunk: ~0.1 s of work at ~50 µs a case
IN_FLIGHT_PER_PROCESS = 2  # chunks queued per worker: keeps workers busy, memory bounded
_CSV_SUFFIX, _PARQUET_SUFFIX = ".csv", ".parquet"
# pandas < 3 parses floats exactly ("round_trip") only when asked; pandas 3 always does and
# deprecates the option.
_ROUND_TRIP = ({"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3
               else {})
_PARTIAL_SUFFIX = ".partial.csv"


def _fmt(x: float) -> str:
    """A float as written to the CSV: ``repr`` (round-trips exactly), NaN as an empty cell."""
    x = float(x)
    return "" if math.isnan(x) else repr(x)


def _one_line(text: str) -> str:
    return " ".join(text.splitlines()) if ("\n" in text or "\r" in text) else text
