"""A task study: a sequence of loaded holds and rests, what each hold asks of every joint and
muscle, how long each could be held, and how the joints fatigue over the whole sequence.

A task is read from a holds file (:func:`read_task`: CSV or JSON, format in docs/report.md) and
run on any model by :func:`run_task`. Per hold, with the posture solved by
``limbsim.PostureSolver(model)`` (or the solver given):

* **required torque** ``tau_j`` of every balanced joint ``j`` [N·m], the torque the muscles'
  tension must supply (gravity and the load; the sign convention of the solve: positive =
  flexion);
* **largest torque** ``T_j`` the muscles can give about ``j`` in the direction of ``tau_j``
  **while they still hold every other balanced joint** at its required torque (forces within
  the solver's bounds; :func:`limbsim.sharing.largest_load.largest_loads`, one row per joint):
  ``T_j = max s`` subject to ``(A F)_j = sign(tau_j)·s``, ``(A F)_i = tau_i`` for ``i != j``,
  ``lower <= F <= upper``. This is the strength the posture allows at ``j``;
  ``max_torque_free_Nm`` gives, beside it, the largest torque with the other joints free
  (``sum_k max(sign(tau_j) A_jk lower_k, sign(tau_j) A_jk upper_k)``, never smaller);
* **%MVC** of ``j``: ``tau_j / T_j`` as a fraction (``mvc_fraction``; 0.3 = 30 %MVC). When the
  hold is solved, ``0 <= f <= 1`` (``|tau_j|`` is itself holdable);
* **activation** of every muscle (the solve's);
* **endurance time** of ``j`` from its region's Frey-Law & Avin (2010) power curve
  (:mod:`limbsim.endurance`); a %MVC outside the curve's fit range gives NaN and a note, not
  an error (``extrapolate=True`` evaluates it anyway).

Over the sequence, the 3CC-r model (:func:`limbsim.endurance.simulate_task`) per balanced joint
with its region's parameters and ``TL = mvc_fraction`` during each hold, 0 during rests: the
**residual capacity** over time. The **limiting joint** of the task is the one whose capacity
first falls below its target (3CC endurance), or, if none does, the one whose capacity comes
closest to its target; of a hold, the joint of largest %MVC and the muscle of largest activation.

Joint regions: a joint's name chooses its curve and parameters (:func:`joint_region`:
``shoulder``, ``elbow``, else ``general``, the pooled curve, with a note); ``joint_regions=``
overrides. The shoulder's parameters have no published rest multiplier: a task with rests needs
``rest_multipliers={"shoulder": r}`` or that joint's fatigue is left out with a note.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from limbsim import endurance
from limbsim.sharing.largest_load import largest_loads
from limbsim.names import nearest_names
from limbsim.solve.posture_solver import PostureSolver
from limbsim.statics.mechanics import PointLoad

__all__ = ["Hold", "Rest", "Task", "TaskFileError", "TaskResult", "joint_region", "read_task",
           "run_task"]

DEFAULT_DIRECTION = (0.0, 0.0, -1.0)  # a load straight down (world -z, MuJoCo's gravity)
PAPER_ARM_LOAD_SITE = "hand_end"  # the paper arm's load point (limbsim solve's default too)
_UNIT = {"deg": math.pi / 180.0, "rad": 1.0, "m": 1.0}
_STEP_COLUMNS = ("kind", "label", "duration_s", "load_N", "load_site", "load_dir_x",
                 "load_dir_y", "load_dir_z")
_REGION_WORDS = (("shoulder", ("shoulder", "elv_angle", "glenohumeral")), ("elbow", ("elbow",)))


class TaskFileError(ValueError):
    """A holds file that cannot be read as a task (the message names the row and the value)."""


@dataclasses.dataclass(frozen=True)
class Hold:
    """One loaded posture held for ``duration_s`` seconds.

    Attributes:
        posture: ``{coordinate: value}`` [rad, or m for a slide]; unnamed coordinates at the
            model's default (the paper arm: 0).
        load_N: the load's magnitude [N], >= 0.
        direction: (3,) unit vector of the load, world frame (default straight down).
        site: the site the load acts at (None: the model's load site).
        duration_s: seconds, > 0.
        label: a name for the hold ("" if none).
    """

    posture: Mapping[str, float]
    load_N: float
    direction: tuple[float, float, float]
    site: str | None
    duration_s: float
    label: str = ""


@dataclasses.dataclass(frozen=True)
class Rest:
    """No load and no effort for ``duration_s`` seconds (the 3CC-r's target load 0)."""

    duration_s: float
    label: str = ""


@dataclasses.dataclass(frozen=True)
class Task:
    """A checked sequence of :class:`Hold` and :class:`Rest` steps (``source``: where read)."""

    steps: tuple[Hold | Rest, ...]
    source: str = ""


def joint_region(joint: str, overrides: Mapping[str, str] | None = None) -> str:
    """The body region whose endurance curve and 3CC parameters a joint takes, by its name:
    ``"shoulder"`` (a name with shoulder, elv_angle or glenohumeral), ``"elbow"``, else
    ``"general"`` (Frey-Law & Avin's pooled curve); ``overrides`` ({joint: region}) first."""
    if overrides and joint in overrides:
        region = overrides[joint]
        if region not in endurance.THREE_COMPARTMENT_PARAMETERS:
            raise ValueError(f"Unknown region {region!r} for joint {joint!r}; choose one of "
                             f"{', '.join(endurance.THREE_COMPARTMENT_PARAMETERS)}.")
        return region
    name = joint.lower()
    for region, words in _REGION_WORDS:
        if any(w in name for w in words):
            return region
    return "general"


# ---------------------------------------------------------------------------- reading a file


def _model_kind(model: Any) -> tuple[tuple[str, ...], dict[str, str], str, Sequence[str]]:
    """(coordinate names, {coordinate: 'hinge'|'slide'}, default load site, site names)."""
    if hasattr(model, "coordinates"):  # a MuJoCo model (limbsim.model.musculoskeletal)
        names = tuple(model.coordinate_names)
        kinds = {c.name: c.kind.value for c in model.coordinates}
        sites = [model.mj_model.site(i).name for i in range(model.mj_model.nsite)]
        return names, kinds, model.default_load_site, sites
    names = tuple(model.joint_names)  # the paper's arm: three hinges
    return names, dict.fromkeys(names, "hinge"), PAPER_ARM_LOAD_SITE, tuple(model.site_names)


def _number(text: Any, where: str, column: str) -> float | None:
    """A cell as a finite float; None when blank."""
    if text is None or (isinstance(text, str) and not text.strip()):
        return None
    if isinstance(text, bool):
        raise TaskFileError(f"{where}, column {column!r}: got {text!r}; expected a number.")
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise TaskFileError(f"{where}, column {column!r}: got {text!r}; expected a number.") from None
    if not math.isfinite(value):
        raise TaskFileError(f"{where}, column {column!r}: got {text!r}; expected a finite number.")
    return value


def _rows_of(path: Path) -> tuple[list[dict[str, Any]], str]:
    """The file's rows as dicts and how to name one ('row 3 (line 4)' or 'item 3')."""
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise TaskFileError(f"{path}: not valid JSON ({e}).") from None
        if isinstance(data, Mapping):
            data = data.get("steps")
        if not isinstance(data, list) or not all(isinstance(r, Mapping) for r in data):
            raise TaskFileError(f"{path}: expected a JSON list of steps (objects), or an object "
                                f"with 'steps': [...]; see docs/report.md.")
        return [dict(r) for r in data], "json"
    if path.suffix.lower() != ".csv":
        raise TaskFileError(f"{path}: a holds file is .csv or .json; got {path.suffix!r}.")
    reader = csv.DictReader(io.StringIO(text))
    rows = []
    for row in reader:
        if None in row:
            raise TaskFileError(f"{path}: row {len(rows) + 1} (line {reader.line_num}) has more "
                                f"cells than the header has columns: {row[None]!r}.")
        rows.append({k.strip(): v for k, v in row.items() if k is not None})
    return rows, "csv"


def read_task(path: str | os.PathLike, model: Any) -> Task:
    """Read and check a holds file (CSV or JSON) against ``model``.

    Columns (CSV header; the keys of each JSON object): ``kind`` (``hold`` or ``rest``; default
    hold), ``duration_s`` (> 0), ``label``; for a hold, a column per coordinate set,
    ``<coordinate>_deg`` or ``<coordinate>_rad`` (``_m`` for a slide), ``load_N`` (>= 0,
    default 0), ``load_site`` (default the model's load site), ``load_dir_x/y/z`` (world
    frame, normalised; default 0 0 -1). Blank cells are absent.

    Raises:
        TaskFileError: an unknown column, coordinate or site, a non-numeric, NaN or infinite
            value, a negative or zero duration, a negative load, a rest with a posture or load,
            a zero direction, an empty file; each naming the row and the value.
    """
    path = Path(path)
    rows, kind = _rows_of(path)
    if not rows:
        raise TaskFileError(f"{path}: no steps; a task needs at least one hold or rest.")
    names, kinds, default_site, sites = _model_kind(model)
    steps: list[Hold | Rest] = []
    for i, row in enumerate(rows, start=1):
        where = f"{path.name}: row {i}" + (f" (line {i + 1})" if kind == "csv" else "")
        steps.append(_step(row, where, names, kinds, default_site, sites))
    return Task(tuple(steps), str(path))


def _posture_column(column: str, names: tuple[str, ...], kinds: dict[str, str],
                    where: str) -> tuple[str, float]:
    base, _, unit = column.rpartition("_")
    if unit not in _UNIT or base not in kinds:
        close = nearest_names(base or column, names) or nearest_names(column, _STEP_COLUMNS)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise TaskFileError(
            f"{where}: unknown column {column!r}. A column is one of {', '.join(_STEP_COLUMNS)} "
            f"or <coordinate>_deg / _rad / _m with a coordinate of the model "
            f"({', '.join(names[:10])}{', ...' if len(names) > 10 else ''}).{hint}")
    if (unit == "m") != (kinds[base] == "slide"):
        raise TaskFileError(f"{where}: column {column!r}: {base!r} is a {kinds[base]}; give it in "
                            f"{'m' if kinds[base] == 'slide' else 'deg or rad'}.")
    return base, _UNIT[unit]


def _step(row: dict[str, Any], where: str, names: tuple[str, ...], kinds: dict[str, str],
          default_site: str | None, sites: Sequence[str]) -> Hold | Rest:
    kind = str(row.get("kind") or "hold").strip().lower()
    if kind not in ("hold", "rest"):
        raise TaskFileError(f"{where}, column 'kind': got {row.get('kind')!r}; expected 'hold' or "
                            f"'rest'.")
    duration = _number(row.get("duration_s"), where, "duration_s")
    if duration is None or duration <= 0:
        raise TaskFileError(f"{where}, column 'duration_s': got {row.get('duration_s')!r}; "
                            f"expected a positive number of seconds.")
    label = str(row.get("label") or "")
    posture: dict[str, float] = {}
    for column, cell in row.items():
        if column in _STEP_COLUMNS:
            continue
        name, scale = _posture_column(column, names, kinds, where)
        value = _number(cell, where, column)
        if value is None:
            continue
        if name in posture:
            raise TaskFileError(f"{where}: coordinate {name!r} is given twice ({column!r}).")
        posture[name] = value * scale
    load = _number(row.get("load_N"), where, "load_N")
    site = str(row.get("load_site") or "").strip() or None
    given = [_number(row.get(f"load_dir_{a}"), where, f"load_dir_{a}") for a in "xyz"]
    if kind == "rest":
        extra = [c for c, v in row.items() if c not in ("kind", "label", "duration_s")
                 and v not in (None, "")]
        if extra:
            raise TaskFileError(f"{where}: a rest has no posture or load; it sets "
                                f"{', '.join(extra)}. Leave them blank or make the row a hold.")
        return Rest(duration, label)
    if load is not None and load < 0:
        raise TaskFileError(f"{where}, column 'load_N': got {load!r}; expected a magnitude >= 0 N "
                            f"(the direction is load_dir_x/y/z).")
    if any(v is not None for v in given):
        direction = np.array([0.0 if v is None else v for v in given])
    else:
        direction = np.array(DEFAULT_DIRECTION)
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        raise TaskFileError(f"{where}: load_dir_x/y/z is the zero vector; give the load's "
                            f"direction (world frame), e.g. 0 0 -1 for straight down.")
    site = site or default_site
    if site is None:
        raise TaskFileError(f"{where}: the model has no default load site; name one in load_site.")
    if site not in sites:
        close = nearest_names(site, sites)
        raise TaskFileError(f"{where}, column 'load_site': unknown site {site!r}"
                            + (f"; did you mean {', '.join(repr(c) for c in close)}?" if close
                               else "."))
    return Hold(posture, float(load or 0.0), tuple(float(v) for v in direction / norm), site,
                duration, label)


# ---------------------------------------------------------------------------- running a task


@dataclasses.dataclass(frozen=True, eq=False)
class TaskResult:
    """What a task asks of a model's joints and muscles, step by step and over time.

    Shapes: S steps, J balanced joints, K muscles, T fatigue samples. Rest rows are NaN in
    every per-step array (no posture is solved).

    Attributes:
        model: a description of the model and solver.
        step_kind: (S,) ``"hold"`` or ``"rest"``; ``step_label`` (S,); ``step_start_s``,
            ``step_duration_s`` (S,) [s].
        joint_names: (J,) the balanced joints; ``muscle_names`` (K,).
        status: (S,) the solve's status name per hold ("" for a rest).
        required_torque_Nm: (S, J) ``tau`` [N·m].
        max_torque_Nm: (S, J) ``T``, the largest torque in the direction of ``tau`` with the
            other joints held [N·m] (see the module docstring); ``max_torque_free_Nm`` (S, J)
            with them free.
        mvc_fraction: (S, J) ``|tau| / T`` (fraction of MVC).
        endurance_time_s: (S, J) the region's Frey-Law & Avin (2010) endurance time [s]; NaN
            outside its fit range (see ``notes``).
        activation: (S, K) the muscles' activations; ``force_N`` (S, K) their tensions [N].
        time_s: (T,) fatigue samples [s]; ``target_load_fraction`` (T, J) and
            ``residual_capacity`` (T, J) of the 3CC-r (fraction of MVC; NaN where a joint's
            fatigue was not computed).
        first_failure_s: (J,) the 3CC-r's first failure [s]; NaN if none.
        regions, endurance_models, fatigue_parameters: (J,) the region, curve key and 3CC-r
            parameter description each joint used.
        limiting_joint: the task's limiting joint (module docstring), None if none computed.
        limiting_joint_per_step, limiting_muscle_per_step: (S,) ("" for a rest or a failure).
        notes: what was refused or chosen, one sentence each.
    """

    model: str
    step_kind: tuple[str, ...]
    step_label: tuple[str, ...]
    step_start_s: np.ndarray
    step_duration_s: np.ndarray
    joint_names: tuple[str, ...]
    muscle_names: tuple[str, ...]
    status: tuple[str, ...]
    required_torque_Nm: np.ndarray
    max_torque_Nm: np.ndarray
    max_torque_free_Nm: np.ndarray
    mvc_fraction: np.ndarray
    endurance_time_s: np.ndarray
    activation: np.ndarray
    force_N: np.ndarray
    time_s: np.ndarray
    target_load_fraction: np.ndarray
    residual_capacity: np.ndarray
    first_failure_s: np.ndarray
    regions: tuple[str, ...]
    endurance_models: tuple[str, ...]
    fatigue_parameters: tuple[str, ...]
    limiting_joint: str | None
    limiting_joint_per_step: tuple[str, ...]
    limiting_muscle_per_step: tuple[str, ...]
    notes: tuple[str, ...]

    @property
    def success(self) -> bool:
        """Every hold was solved (held within the bounds)."""
        return all(s in ("", "OPTIMAL") for s in self.status)

    def capacity_at_step_ends(self) -> np.ndarray:
        """(S, J) residual capacity at each step's end (fraction of MVC)."""
        ends = self.step_start_s + self.step_duration_s
        out = np.full((len(ends), len(self.joint_names)), np.nan)
        for s, t in enumerate(ends):
            k = np.flatnonzero(np.isclose(self.time_s, t, rtol=0, atol=1e-9))
            if k.size:
                out[s] = self.residual_capacity[k[-1]]
        return out

    def to_table(self):
        """One row per step (pandas DataFrame): kind, label, times, status, then per joint its
        torque, largest torque, %MVC, endurance time and residual capacity at the step's end,
        and the limiting joint and muscle with the largest activation."""
        import pandas as pd  # noqa: PLC0415

        cap = self.capacity_at_step_ends()
        table: dict[str, Any] = {
            "step": np.arange(1, len(self.step_kind) + 1), "kind": list(self.step_kind),
            "label": list(self.step_label), "start_s": self.step_start_s,
            "duration_s": self.step_duration_s, "status": list(self.status)}
        for j, name in enumerate(self.joint_names):
            table[f"{name}_torque_Nm"] = self.required_torque_Nm[:, j]
            table[f"{name}_max_torque_Nm"] = self.max_torque_Nm[:, j]
            table[f"{name}_mvc_percent"] = 100.0 * self.mvc_fraction[:, j]
            table[f"{name}_endurance_s"] = self.endurance_time_s[:, j]
            table[f"{name}_capacity_end_percent"] = 100.0 * cap[:, j]
        table["limiting_joint"] = list(self.limiting_joint_per_step)
        table["limiting_muscle"] = list(self.limiting_muscle_per_step)
        with np.errstate(all="ignore"):
            table["max_activation"] = [float(np.nanmax(a)) if np.isfinite(a).any() else math.nan
                                       for a in self.activation]
        return pd.DataFrame(table)

    def to_dataset(self):
        """An ``xarray.Dataset`` over (step, joint, muscle, time), every variable with units."""
        import xarray as xr  # noqa: PLC0415

        def var(dims, values, units, long_name):
            return (dims, np.asarray(values), {"units": units, "long_name": long_name})

        ds = xr.Dataset(
            {"step_kind": var(("step",), list(self.step_kind), "1", "hold or rest"),
             "step_label": var(("step",), list(self.step_label), "1", "label of the step"),
             "step_start_s": var(("step",), self.step_start_s, "s", "start of the step"),
             "step_duration_s": var(("step",), self.step_duration_s, "s", "duration"),
             "status": var(("step",), list(self.status), "1", "solve status of the hold"),
             "required_torque_Nm": var(("step", "joint"), self.required_torque_Nm, "N m",
                                       "torque the muscles must supply"),
             "max_torque_Nm": var(("step", "joint"), self.max_torque_Nm, "N m",
                                  "largest torque along it, other joints held"),
             "max_torque_free_Nm": var(("step", "joint"), self.max_torque_free_Nm, "N m",
                                       "largest torque along it, other joints free"),
             "mvc_fraction": var(("step", "joint"), self.mvc_fraction, "1",
                                 "required over largest torque (fraction of MVC)"),
             "endurance_time_s": var(("step", "joint"), self.endurance_time_s, "s",
                                     "endurance time of the hold (Frey-Law & Avin 2010)"),
             "activation": var(("step", "muscle"), self.activation, "1", "muscle activation"),
             "force_N": var(("step", "muscle"), self.force_N, "N", "muscle tension"),
             "target_load_fraction": var(("time", "joint"), self.target_load_fraction, "1",
                                         "3CC-r target load (fraction of MVC)"),
             "residual_capacity": var(("time", "joint"), self.residual_capacity, "1",
                                      "3CC-r residual capacity M_A + M_R (fraction of MVC)"),
             "capacity_at_step_end": var(("step", "joint"), self.capacity_at_step_ends(), "1",
                                         "3CC-r residual capacity at the step's end"),
             "limiting_joint_per_step": var(("step",), list(self.limiting_joint_per_step), "1",
                                            "joint of the largest %MVC in the hold"),
             "limiting_muscle_per_step": var(("step",), list(self.limiting_muscle_per_step),
                                             "1", "muscle of the largest activation in the hold"),
             "first_failure_s": var(("joint",), self.first_failure_s, "s",
                                    "3CC-r first failure (NaN: none)"),
             "region": var(("joint",), list(self.regions), "1", "body region of the curves"),
             "endurance_model": var(("joint",), list(self.endurance_models), "1",
                                    "limbsim.endurance.ENDURANCE_MODELS key"),
             "fatigue_parameters": var(("joint",), list(self.fatigue_parameters), "1",
                                       "3CC-r parameters (F, R, r)")},
            coords={"step": np.arange(1, len(self.step_kind) + 1),
                    "joint": list(self.joint_names), "muscle": list(self.muscle_names),
                    "time": ("time", self.time_s, {"units": "s"})},
            attrs={"title": "limbsim task", "model": self.model,
                   "limiting_joint": self.limiting_joint or "",
                   "notes": "\n".join(self.notes),
                   "mvc_definition": "required torque over the largest torque about the joint "
                                     "in its direction, the other balanced joints held"})
        return ds

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict: the table's rows, the fatigue curves and the notes."""
        table = self.to_table()
        return {"model": self.model, "limiting_joint": self.limiting_joint,
                "joints": list(self.joint_names), "steps": _json_rows(table),
                "time_s": _json_list(self.time_s),
                "residual_capacity": {j: _json_list(self.residual_capacity[:, k])
                                      for k, j in enumerate(self.joint_names)},
                "target_load_fraction": {j: _json_list(self.target_load_fraction[:, k])
                                         for k, j in enumerate(self.joint_names)},
                "first_failure_s": {j: _json_value(v) for j, v in
                                    zip(self.joint_names, self.first_failure_s)},
                "endurance_models": dict(zip(self.joint_names, self.endurance_models)),
                "fatigue_parameters": dict(zip(self.joint_names, self.fatigue_parameters)),
                "notes": list(self.notes)}


def _json_value(v: Any) -> Any:
    """NaN and inf as None (JSON has neither); numpy scalars as Python numbers."""
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def _json_list(a: np.ndarray) -> list[Any]:
    return [_json_value(v) for v in np.asarray(a, dtype=float).tolist()]


def _json_rows(table) -> list[dict[str, Any]]:
    return [{k: _json_value(v) for k, v in row.items()} for row in table.to_dict("records")]


def _posture_argument(model: Any, posture: Mapping[str, float]) -> Any:
    if model.package is None:  # MuJoCo's own muscles: the solver takes {coordinate: value}
        return dict(posture)
    return np.array([posture.get(n, 0.0) for n in model.joint_names])  # the paper arm: (3,)


def _bounds(solver: Any, solution: Any) -> tuple[np.ndarray, np.ndarray]:
    hill = getattr(solution, "hill", None)
    curves = hill if hill is not None else solution.statics.curves
    return solver.problem.formulation.force_bounds(curves.active_force_N, curves.passive_force_N)


def largest_joint_torques(arms: np.ndarray, required: np.ndarray, lower: np.ndarray,
                          upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per joint ``j``: the largest torque along ``sign(required_j)`` the muscles can give,
    (a) with every other joint held at its required torque (:func:`largest_loads`, a row
    each; 0 when none can be given while they are held) and (b) with the others free (closed
    form) [N·m].

    Args:
        arms: (J, K) moment arms [m]; required: (J,) [N·m]; lower, upper: (K,) bounds [N].
    """
    j_count = arms.shape[0]
    sign = np.where(required < 0, -1.0, 1.0)
    free = np.sum(np.maximum(sign[:, None] * arms * lower, sign[:, None] * arms * upper), axis=1)
    # row j: joint j's torque is the load, along sign(required_j); the others stay required
    fixed = np.where(np.eye(j_count, dtype=bool), 0.0, required[None, :])  # (J, J)
    found = largest_loads(np.broadcast_to(arms, (j_count, *arms.shape)), fixed,
                          np.diag(sign), lower, upper)
    if found.failed.any():
        bad = int(np.flatnonzero(found.failed)[0])
        raise ValueError(f"The largest-torque LP of joint #{bad} failed (HiGHS); its strength is "
                         f"unknown. Check the posture's moment arms and force bounds.")
    held = np.where(np.isnan(found.load), 0.0, found.load)
    return held, free


def run_task(model: Any, task: Task | Sequence[Hold | Rest], *, solver: Any = None,
             joint_regions: Mapping[str, str] | None = None,
             rest_multipliers: Mapping[str, float] | None = None, extrapolate: bool = False,
             sample_interval_s: float = 1.0) -> TaskResult:
    """Solve every hold of ``task`` on ``model`` and run the 3CC-r over the sequence.

    Args:
        model: ``limbsim.load_model(...)``: the paper's arm or any MuJoCo model.
        task: a :class:`Task` (:func:`read_task`) or a sequence of :class:`Hold` / :class:`Rest`.
        solver: a ``limbsim.PostureSolver(model, ...)`` (default: its defaults).
        joint_regions: ``{joint: region}`` overriding :func:`joint_region`.
        rest_multipliers: ``{region: r}`` for regions without a published rest multiplier
            (the shoulder, the trunk), used only when the task rests.
        extrapolate: evaluate the endurance curves outside their fit range.
        sample_interval_s: spacing of the fatigue samples inside a step [s].

    Returns:
        :class:`TaskResult`. A hold that cannot be held is a row with its status, NaN numbers
        and a note; the others are kept.
    """

    steps = tuple(task.steps if isinstance(task, Task) else task)
    if not steps:
        raise ValueError("The task has no steps; give at least one Hold or Rest.")
    solver = solver if solver is not None else PostureSolver(model)
    joints = tuple(solver.balanced)
    muscles = tuple(model.muscle_names)
    s_count, j_count, k_count = len(steps), len(joints), len(muscles)
    shape_j, shape_k = (s_count, j_count), (s_count, k_count)
    tau, held, free, frac, et = (np.full(shape_j, np.nan) for _ in range(5))
    act, force = np.full(shape_k, np.nan), np.full(shape_k, np.nan)
    status, lim_joint, lim_muscle, notes = [], [], [], []
    regions = tuple(joint_region(j, joint_regions) for j in joints)
    curve_keys = tuple(f"frey_law_avin_2010_{r}_power" for r in regions)
    for j, r in zip(joints, regions):
        if r == "general" and not (joint_regions and j in joint_regions):
            notes.append(f"{j}: no joint-specific curve or 3CC parameters for this joint; the "
                         f"pooled ('general') ones are used (joint_regions= to choose).")
    for s, step in enumerate(steps):
        if isinstance(step, Rest):
            status.append("")
            lim_joint.append("")
            lim_muscle.append("")
            continue
        force_vec = tuple(step.load_N * np.asarray(step.direction))
        loads = [PointLoad(step.site, force_vec)] if step.load_N > 0 else []
        try:
            sol = solver.solve(_posture_argument(model, step.posture), loads)
        except ValueError as e:
            raise ValueError(f"Step {s + 1}{f' ({step.label})' if step.label else ''}: {e}") from None
        status.append(sol.status.name)
        st = sol.statics
        rows = [list(st.joint_names).index(j) for j in joints]
        arms, required = st.moment_arms_m[rows], np.asarray(st.required_torque_Nm)[rows]
        lower, upper = _bounds(solver, sol)
        tau[s] = required
        held[s], free[s] = largest_joint_torques(arms, required, lower, upper)
        act[s], force[s] = sol.activations, sol.forces_N
        with np.errstate(divide="ignore", invalid="ignore"):
            frac[s] = np.where(required == 0.0, 0.0, np.abs(required) / held[s])
        if not sol.success:
            notes.append(f"step {s + 1}: the hold cannot be held ({sol.status.name}: "
                         f"{sol.message}); its endurance and fatigue are not computed.")
            lim_joint.append("")
            lim_muscle.append("")
            continue
        lim_joint.append(joints[int(np.nanargmax(frac[s]))])
        finite = np.isfinite(act[s])
        lim_muscle.append(muscles[int(np.nanargmax(act[s]))] if finite.any() else "")
        for j in range(j_count):
            et[s, j] = _endurance(curve_keys[j], frac[s, j], extrapolate, s, joints[j], notes)
    time_s, target, capacity, failure, params = _fatigue(
        steps, frac, status, joints, regions, rest_multipliers, sample_interval_s, notes)
    start = np.concatenate([[0.0], np.cumsum([st.duration_s for st in steps])[:-1]])
    return TaskResult(
        model=_describe(model, solver), step_kind=tuple(
            "rest" if isinstance(x, Rest) else "hold" for x in steps),
        step_label=tuple(x.label for x in steps), step_start_s=start,
        step_duration_s=np.array([x.duration_s for x in steps]), joint_names=joints,
        muscle_names=muscles, status=tuple(status), required_torque_Nm=tau, max_torque_Nm=held,
        max_torque_free_Nm=free, mvc_fraction=frac, endurance_time_s=et, activation=act,
        force_N=force, time_s=time_s, target_load_fraction=target, residual_capacity=capacity,
        first_failure_s=failure, regions=regions, endurance_models=curve_keys,
        fatigue_parameters=params, limiting_joint=_limiting(joints, target, capacity, failure),
        limiting_joint_per_step=tuple(lim_joint), limiting_muscle_per_step=tuple(lim_muscle),
        notes=tuple(notes))


def _describe(model: Any, solver: Any) -> str:
    source = model.package.description if model.package is not None else model.source
    return (f"{source}; objective {solver.objective.name}, {getattr(solver.bounds, 'value', solver.bounds)} "
            f"bounds; balanced {', '.join(solver.balanced)}")


def _endurance(key: str, fraction: float, extrapolate: bool, s: int, joint: str,
               notes: list[str]) -> float:
    if not math.isfinite(fraction) or fraction <= 0.0:
        notes.append(f"step {s + 1}, {joint}: no torque required (0 %MVC); no endurance time.")
        return math.nan
    try:
        return float(endurance.endurance_time_s(key, fraction, extrapolate=extrapolate))
    except endurance.OutOfRangeError as e:
        notes.append(f"step {s + 1}, {joint} at {100 * fraction:.3g} %MVC: no endurance time: {e}")
        return math.nan


def _fatigue(steps, frac, status, joints, regions, rest_multipliers, sample_interval_s, notes):
    """The 3CC-r per joint on one time grid: (time, target, capacity, first failure, params)."""
    rests = any(isinstance(x, Rest) for x in steps)
    histories: list[Any] = []
    described: list[str] = []
    for j, (joint, region) in enumerate(zip(joints, regions)):
        params = endurance.THREE_COMPARTMENT_PARAMETERS[region]
        if rests and params.rest_multiplier is None:
            chosen = (rest_multipliers or {}).get(region)
            if chosen is None:
                notes.append(f"{joint}: the {region!r} 3CC-r parameters have no published rest "
                             f"multiplier r and the task rests; its fatigue is not computed "
                             f"(choose one: rest_multipliers={{{region!r}: 15.0}}, or "
                             f"--rest-multiplier {region}=15).")
                histories.append(None)
                described.append(_params_text(params))
                continue
            params = params.with_rest_multiplier(float(chosen), source="chosen by the user")
        described.append(_params_text(params))
        bad = [s for s, x in enumerate(steps) if isinstance(x, Hold)
               and (status[s] != "OPTIMAL" or not (0.0 <= frac[s, j] <= 1.0))]
        if bad:
            notes.append(f"{joint}: step {bad[0] + 1} is not held within the muscles' bounds; "
                         f"its fatigue over the task is not computed.")
            histories.append(None)
            continue
        holds = [endurance.rest(x.duration_s) if isinstance(x, Rest)
                 else endurance.Hold(float(frac[s, j]), x.duration_s) for s, x in enumerate(steps)]
        histories.append(endurance.simulate_task(holds, params,
                                                 sample_interval_s=sample_interval_s))
    grid = next((h.time_s for h in histories if h is not None), None)
    if grid is None:  # no joint's fatigue: the steps' ends alone
        grid = np.concatenate([[0.0], np.cumsum([x.duration_s for x in steps])])
    target = np.full((grid.size, len(joints)), np.nan)
    capacity = np.full_like(target, np.nan)
    failure = np.full(len(joints), np.nan)
    for j, h in enumerate(histories):
        if h is None:
            continue
        n = min(h.time_s.size, grid.size)  # a solver failure ends a history early
        target[:n, j] = h.target_load_fraction[:n]
        capacity[:n, j] = h.residual_capacity[:n]
        if h.first_failure_s is not None:
            failure[j] = h.first_failure_s
        if not h.success:
            notes.append(f"{joints[j]}: the 3CC-r integration stopped: {h.message}")
    return np.asarray(grid, dtype=float), target, capacity, failure, tuple(described)


def _params_text(p: Any) -> str:
    r = "none published" if p.rest_multiplier is None else f"{p.rest_multiplier:g}"
    return (f"{p.joint}: F {p.fatigue_rate_per_s:g} /s, R {p.recovery_rate_per_s:g} /s, r {r}")


def _limiting(joints, target, capacity, failure) -> str | None:
    if np.isfinite(failure).any():
        return joints[int(np.nanargmin(failure))]
    with np.errstate(invalid="ignore"):
        margin = capacity - target
    computed = np.isfinite(margin).any(axis=0)
    if not computed.any():
        return None
    least = np.where(computed, np.nanmin(np.where(np.isfinite(margin), margin, np.inf), axis=0),
                     np.inf)
    return joints[int(np.argmin(least))]
