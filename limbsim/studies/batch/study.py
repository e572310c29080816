"""Many postures × loads × objectives -> one labelled table of muscle forces and activations.

This module composes :class:`limbsim.solve.posture_solver.PostureSolver`; it adds no physics. A *case* is one
posture, one load and one objective; its result is one row per muscle string::

    import numpy as np
    from limbsim.studies.batch.study import solve_batch

    postures = np.radians([[0, 90, 0], [0, 60, 10], [0, 120, -20]])  # (N, 3) joint angles, rad
    result = solve_batch(postures, loads=(0.0, 30.0), objectives=("F02", "F01"))
    result.table                 # long table, one row per (posture_id, load_N, objective, muscle)
    result.forces("F02")         # cases x muscles, N
    result.failed()              # one row per case that was not solved, with status and message
    result.n_cases, result.n_failed   # 12 cases, 0 failed

Inputs. ``postures`` is an (N, 3) array of angles in rad (``angle_convention`` says whether they
are the joint angles ``(shoulder, elbow, wrist)``, the default, or the paper's absolute segment
angles ``(arm, forearm, hand)``, converted by the model's own convention; see
:mod:`limbsim.models.paper_arm.model`), or a DataFrame with exactly one of
these column sets::

    shoulder_rad, elbow_rad, wrist_rad      shoulder_deg, elbow_deg, wrist_deg    (joint angles)
    arm_rad, forearm_rad, hand_rad          arm_deg, forearm_deg, hand_deg        (segment angles)

and optionally ``posture_id`` (integers in the int64 range, kept exactly; default 0..N-1),
``load_N`` (a load per row, instead of crossing every posture with ``loads``; with neither, 30 N,
:data:`DEFAULT_LOAD_N`), ``load_site`` and ``load_dir_x, load_dir_y, load_dir_z`` (per-row load
point and direction). Names are matched without regard to case; other columns are ignored with
an :class:`IgnoredColumnsWarning`. :func:`read_postures_csv` reads and checks such a file
(comma-, semicolon- or tab-separated).

Any MuJoCo model (``model=``: an MJCF path, ``"myoelbow"``/``"myoarm"``, an ``MjSpec``, an
``MjModel`` or a loaded :class:`~limbsim.model.model.Model`; with ``locked=``,
``balanced=`` and ``sites=`` as for :func:`limbsim.load_model`). The posture columns are then
the model's coordinates, ``<coordinate>_deg`` or ``<coordinate>_rad`` for a hinge and
``<coordinate>_m`` for a slide (names as the MJCF spells them; unnamed coordinates at the
model's default; an unknown or coupled coordinate is refused with the nearest names or its
driver), or an (N, Z) array over ``model.coordinate_names`` (rad or m); the optional columns
are the same. Each case is :meth:`MuJoCoMuscleSolver.solve
<limbsim.solve.mujoco_muscle_solver.MuJoCoMuscleSolver.solve>` (physiological bounds by default,
MuJoCo's activations, the closed-loop check). The table has one ``<coordinate>_rad`` (or
``_m``) column per independent coordinate in place of the three joint angles, one
``required_torque_<coordinate>_Nm`` (``_N`` for a slide) per balanced coordinate, and a last
column :data:`BALANCE_COLUMN`, MuJoCo's closed-loop balance of the case. A value outside a
joint's range, NaN or an unknown site is that case's ``INVALID_INPUT``; the others go on. The
settings record names the model, for a file the SHA-256 of its bytes, the SHA-256 of the
compiled model, the locked and balanced coordinates and the added sites, so that a resume
against an edited MJCF is refused. Worker processes (``processes > 1``, ``executor=``) load
the model themselves from its path or name and the options it was loaded with, and check that
it is the caller's (:class:`limbsim.model.reference.ModelReference`; a loaded ``Model`` read
from a file or by name too); an ``MjSpec``, an ``MjModel`` or a model rebuilt after loading
lives only in the calling process, so it needs ``processes=1`` (``"auto"`` then picks 1; a
number above 1 is refused, saying to save the model as an MJCF file). limbsim does not serialise it to XML: ``MjSpec.to_xml`` does not
reproduce every model (MuJoCo warns for specs attached with an empty prefix, as myo_sim
composes myoArm), and a batch must not silently solve another model.

Cases are enumerated posture-major: for each posture, each load, each objective. A case that
cannot be solved is a result, not an exception: it keeps its rows with NaN forces and its
``status`` says why (:data:`STATUS_VALUES`): ``OPTIMAL`` (solved), ``INFEASIBLE`` (the muscles
cannot hold the load; ``max_load_N`` gives the largest load that they can hold),
``INVALID_INPUT`` (an angle outside its range, NaN, a non-numeric cell, a negative load, an
unknown site), ``INACCURATE``, ``ITERATION_LIMIT`` or ``SOLVER_ERROR``; ``message`` says what
happened. Input that makes the whole batch meaningless (wrong columns or shape, an unknown
objective, no postures) raises ``ValueError`` before anything is solved.

File format (``out=...csv``). UTF-8 CSV, comma-separated, ``\\n`` line ends, one record per line
(messages never contain line breaks); the header is :data:`TABLE_COLUMNS`, the long table::

    posture_id                      int64, the case's posture label (exactly as given)
    shoulder_rad, elbow_rad,        joint angles, rad (converted from degrees / segment angles)
      wrist_rad
    load_N                          load magnitude, N (0: gravity only)
    load_site                       site the load acts at
    load_dir_x, load_dir_y,         unit direction of the load in the world frame (Z up)
      load_dir_z
    objective                       canonical objective name (e.g. sum_cubed_stress for F02)
    muscle                          muscle string, in model order within each case
    force_N                         muscle tension, N
    activation                      Hill-type activation (Eq. 13), dimensionless
    status, message                 outcome of the case (same on each of its rows)
    residual_Nm                     max |A F - tau| over the balanced joints, N·m
    iterations                      solver iterations
    required_torque_<joint>_Nm      torque the muscles must supply at shoulder, elbow, wrist, N·m
    objective_value                 objective at the forces (N², Pa³ or 1; Objective.units)
    min_load_N, max_load_N          when INFEASIBLE: the smallest and largest loads that can be
                                    held along the case's direction, N

An empty cell is NaN (not computed: e.g. the forces of a failed case); floats are written with
Python's ``repr``, so they read back bit-identical. A case's rows are contiguous, and the final
file lists cases in case order. The case key is ``(posture_id, load_N, objective)``.

Streaming and resume. With ``out`` each finished chunk of cases is appended, in one ``write`` of
complete lines then flushed and ``fsync``-ed, to the working file ``<out>.partial.csv``, so a
killed batch keeps every finished chunk and leaves no file under the name ``out`` that could be
taken for the finished table. Before each append the SHA-256 of each case's lines is appended
to ``<out>.partial.csv.sha256`` (one per line, flushed and ``fsync``-ed too); a resume keeps
only the cases whose lines match a digest there, so a case edited or damaged on disk since it
was written is solved again, and a
:class:`~limbsim.output.part_checksums.DamagedPartWarning` says how many (``limbsim batch`` prints it as
one ``note:`` line). A finished ``out`` resumed from is the user's own file and is taken as it
is. At the end the table is written in case order to a temporary file and renamed to ``out``
(``os.replace``), and the working file and its checksums are removed, so the result of an
interrupted-and-resumed batch is byte-identical to an uninterrupted one.

A resume continues the same batch or refuses. Beside ``out`` the settings record
``<out>.settings.json`` (:mod:`limbsim.studies.batch.record`) names what the rows were made with:
variant, centre of mass, bounds, balanced joints, solver, limbsim version, the muscles and the
backend (the fast backend agrees with the reference one only within 1e-6, so a resume under
the other backend is refused: the table would be neither backend's, and not byte-identical to
an uninterrupted run). With ``resume=True`` (default) an existing working file
(or else an existing ``out``) is resumed only when its record equals this batch's settings, every
case in it is a case of this batch, and each was made from the same input (the angles, load site
and direction it records); otherwise ``ValueError`` names what changed (``limbsim batch`` exits
1) and nothing is written. A file without a record (from an earlier limbsim) is not resumed. The
file is then scanned: a trailing partial line and any case with fewer rows than muscles are
dropped, the finished cases are kept, and cases that failed for a reason a retry can change
(``INACCURATE``, ``ITERATION_LIMIT``, ``SOLVER_ERROR``) are solved again; ``INFEASIBLE`` and
``INVALID_INPUT`` are answers about the unchanged input and are kept. A resume may add cases
(more postures, loads or objectives). ``resume=False`` (``--no-resume``) removes an existing
``out``, its working file and record before the first case, and recomputes.

Output safety (:mod:`limbsim.output.files`). One batch at a time writes an output: a run holds
an exclusive lock (``flock``) on ``<out>.lock`` from before it reads the file until it has
renamed the result, and a second run on the same ``out`` raises ``ValueError`` naming the pid,
host, start time and command of the first (the lock dies with its process). No file is written
through a symbolic link: ``out``, the working file, the record or the lock being a link is
refused, and new files are created with ``O_EXCL | O_NOFOLLOW``. ``out`` (and those files) being
a directory, or, for ``limbsim batch``, the ``--input`` file, is refused before any case is
solved, and so is an ``out`` whose name ends in ``.partial.csv`` (another output's working
file; the suffix is matched in any case, as ``.csv`` and ``.parquet`` are). The lock keeps
other batches out, not other programs: before each append and before renaming the result to
``out`` a batch checks that the working file is still the one it created (same inode, the size
it wrote) and otherwise stops with ``ValueError`` instead of reporting success over rows that
are not its own.

With ``keep_in_memory=False`` no row is held in memory, only the postures and an index of about
0.5 kB per case (measured peak Python allocations: 1.3 MB for 500 cases, 2.0 MB for 2000), so
memory stays flat in the number of rows. ``.parquet`` output needs pyarrow: the working CSV is
converted at the end (that conversion holds the table once).

Parallel runs (``processes > 1``) use worker processes started with ``spawn``; each builds its
model and one :class:`~limbsim.solve.posture_solver.PostureSolver` per objective once (the cvxpy problem is
built once per worker and objective) and solves chunks of cases. Results are written in case
order and are identical to ``processes=1``. As with any ``spawn`` pool, call it from a script
guarded by ``if __name__ == "__main__":``. Starting the pool takes a few seconds, so small
batches are faster with ``processes=1``; ``processes="auto"`` picks 1 or every available core
from the number of cases. Workers exit as soon as the calling process dies (even by SIGKILL),
ignore Ctrl-C (the caller gets the KeyboardInterrupt, finished chunks stay in the working
file), and a worker that dies abruptly raises :class:`BatchWorkerDied`.

Any executor (``executor=``): a ``concurrent.futures.Executor`` of the caller's -- Dask's
``Client.get_executor()`` on a ``LocalCluster`` or ``Client("tcp://scheduler:8786")``, or a pool
of their own -- solves the chunks instead of limbsim's pool. Each chunk is one task carrying the
batch's settings; a worker builds its solvers on its first chunk and keeps them per process,
keyed by the settings (:mod:`limbsim.studies.executors`; no worker initializer). Without ``out`` the
outcomes come back to this process. With ``out`` no rows come back: each task writes the rows
its chunk contributes to the table to its own Parquet part file
``<out>.parts/part-<first case>-<n cases>.parquet`` (pyarrow; a temporary name, then
``os.replace``, so a part is whole or absent; its metadata names the worker's pid and host) and
returns a small acknowledgement (:mod:`limbsim.studies.batch.parts`). The folder's ``settings.json``
(written before any task is submitted) is the settings record plus ``cases_sha256``, a digest of
every case's key and input: a rerun with other settings or cases is refused naming what changed
(``resume=False`` removes the parts). Chunks are cut from the whole batch, so a rerun submits
only the chunks whose part is absent (or holds a case a retry can change), and at the end
``out`` (CSV or Parquet) is assembled from the parts in case order and renamed into place: the
table equals a one-process run, and the CSV is byte-identical to one. The part folder is kept
(a rerun then solves nothing). An ``out`` written without an executor is not taken over
(``resume=False`` recomputes it). An executor that loses its workers raises
:class:`BatchWorkerDied` with the finished parts kept for a rerun to resume. The assembly holds
the table once in memory, and the calling process holds the list of cases. The executor is the
caller's: limbsim never shuts it down.
"""

from __future__ import annotations

import enum
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor
from contextlib import closing
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

import limbsim.model.registry as model_registry
from limbsim import __version__
from limbsim.studies.batch.record import make_record
from limbsim.studies.executors import check_executor, executor_width
from limbsim.model.loading import load_model
from limbsim.names import checked_names
from limbsim.model.reference import ModelReference, model_fingerprint
from limbsim.output.files import refuse_link
from limbsim.sharing import Bounds, Objective
from limbsim.studies.batch.layout import (AUTO_PROGRESS_CASES, BALANCE_COLUMN, CASE_KEY,
                                  DEFAULT_LOAD_DIRECTION, DEFAULT_LOAD_N, DEFAULT_LOAD_SITE,
                                  INVALID_INPUT, IN_FLIGHT_PER_PROCESS, MAX_AUTO_CHUNK,
                                  MAX_AUTO_CHUNK_FAST, STATUS_VALUES, TABLE_COLUMNS,
                                  TABLE_JOINTS, _CSV_SUFFIX,
                                  _Layout, _OPTIMAL, _PAPER_LAYOUT, _PARQUET_SUFFIX,
                                  _PARTIAL_SUFFIX, _RETRIED_ON_RESUME, _one_line)
from limbsim.studies.batch.inputs import (AngleConvention, IgnoredColumnsWarning, _Postures,
                                 _model_postures_from_frame, _read_postures, _unit_direction,
                                 read_postures_csv)
from limbsim.studies.batch.run import (BatchWorkerDied, _Case, _ModelWorker, _Outcome, _Settings, _Worker,
                               _auto_processes, _chunks, _file_sha256, _iter_cases,
                               _parse_processes, _run_parallel, _run_serial, _worker_died)
from limbsim.studies.batch.sink import (_FileSink, _case_inputs, _output_files, _require_pyarrow,
                                _table_from_results, read_results)
from limbsim.studies.batch.result import BatchResult
from limbsim.model.elements import CoordinateKind
from limbsim.model.loading import load_generic_model
from limbsim.model.model import Model
from limbsim.model.musculoskeletal import NAMED_MODELS
from limbsim.studies.batch.parts import solve_in_parts

__all__ = [
    "AngleConvention",
    "BALANCE_COLUMN",
    "BatchResult",
    "BatchWorkerDied",
    "CASE_KEY",
    "INVALID_INPUT",
    "IgnoredColumnsWarning",
    "STATUS_VALUES",
    "TABLE_COLUMNS",
    "read_postures_csv",
    "read_results",
    "solve_batch",
]


def _parse_objectives(objectives: Any) -> tuple[str, ...]:
    items = (objectives,) if isinstance(objectives, (str, Objective)) else tuple(objectives)
    if not items:
        raise ValueError("objectives is empty; give at least one, e.g. ('F02',).")
    names = tuple(Objective.parse(o).value for o in items)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"objectives name {', '.join(repeated)} more than once "
                         f"(given: {', '.join(map(str, items))}); list each objective once.")
    return names


def _parse_loads(loads: Any, per_row: bool) -> tuple[float, ...] | None:
    if per_row:
        if loads is not None:
            raise ValueError("The postures have a load_N column (one load per row), so "
                             "loads=... would be ambiguous; drop one of the two.")
        return None
    if loads is None:
        return (DEFAULT_LOAD_N,)
    values = np.atleast_1d(np.asarray(loads, dtype=float))
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"loads must be one or more load magnitudes in N; got shape "
                         f"{values.shape}.")
    bad = [v for v in values.tolist() if not (math.isfinite(v) and v >= 0)]
    if bad:
        raise ValueError(f"loads {bad} are not finite non-negative numbers of newtons; give "
                         f"magnitudes (the direction is load_direction).")
    if len(set(values.tolist())) != values.size:
        raise ValueError(f"loads {values.tolist()} repeat a value; each load labels its cases, "
                         f"so list each once.")
    return tuple(float(v) for v in values)


def _check_out(out: str | os.PathLike[str] | None,
               input_path: str | os.PathLike[str] | None = None) -> Path | None:
    """The output path, checked before any work: its suffix and folder, and that none of the
    files the batch writes for it (``out``, its working file, settings record and lock) is a
    directory, a symbolic link, or the input file ``input_path``."""
    if out is None:
        return None
    p = Path(out)
    if p.suffix.lower() not in (_CSV_SUFFIX, _PARQUET_SUFFIX):
        raise ValueError(f"out={str(out)!r} must end in {_CSV_SUFFIX} or {_PARQUET_SUFFIX} (in "
                         f"any case); got suffix {p.suffix!r}.")
    if p.name.lower().endswith(_PARTIAL_SUFFIX):
        # another output's working file: writing there (even with resume=False) would replace
        # the rows of the batch that streams into it
        owner = p.with_name(p.name[:-len(_PARTIAL_SUFFIX)])
        raise ValueError(f"out={str(out)!r} ends in {_PARTIAL_SUFFIX!r}, the name of the working "
                         f"file a batch streams the rows of {str(owner)!r} into; limbsim does not "
                         f"write there. Choose a name that does not end in {_PARTIAL_SUFFIX!r}.")
    if p.suffix.lower() == _PARQUET_SUFFIX:
        _require_pyarrow(p)
    if not p.parent.is_dir():
        raise ValueError(f"The folder of out={str(out)!r} does not exist; create "
                         f"{str(p.parent)!r} first.")
    source = Path(input_path) if input_path is not None else None
    for path, what in _output_files(p):
        refuse_link(path, what)
        if path.is_dir():
            raise ValueError(f"{what} {str(path)!r} is a directory; give out as the path of a "
                             f"results file (e.g. {str(p.parent / 'results.csv')!r}), or move "
                             f"the directory away.")
        if source is not None and source.exists() and path.exists() and os.path.samefile(
                path, source):
            raise ValueError(f"{what} {str(path)!r} is the input file {str(source)!r}; the "
                             f"batch would overwrite its own input. Choose another out.")
    return p


def _in_model_order(joints: Sequence[str], model_joints: Sequence[str]) -> list[str]:
    """A set of joints in model order (the balanced set is a set: its order changes nothing)."""
    order = {j: i for i, j in enumerate(model_joints)}
    return sorted(set(joints), key=lambda j: (order.get(j, len(order)), j))


# The default model's options as solve_batch takes them: the paper arm's source (registered by
# limbsim.models.paper_arm) checks them when it loads; with model= they must stay at these.
_DEFAULT_VARIANT, _DEFAULT_CENTRE_OF_MASS, _DEFAULT_FOREARM = "anatomical", "midpoint", "supinated"


def _option_name(value: Any) -> str:
    """An option as its source reads it: an enum member's value, or the text in lower case."""
    return value.value if isinstance(value, enum.Enum) else str(value).lower()


def _default_model_variant(variant: Any) -> str:
    """The name of ``variant``, one of the default model's variants (the paper arm's routings,
    the sources registered by its owner); ValueError listing them otherwise."""
    variants = model_registry.model_names(model_registry.default_model().owner)
    name = _option_name(variant)
    if name not in variants:
        raise ValueError(f"Unknown model variant {variant!r}; choose one of "
                         f"{', '.join(variants)}.")
    return name


def _load_default_model(variant: str, centre_of_mass: Any, forearm: Any,
                        shoulder_girdle: Any) -> Any:
    """The default model's variant, loaded by name (its source checks the options), with the
    joints of the batch's table (:data:`~limbsim.studies.batch.layout.TABLE_JOINTS`)."""
    model = load_model(variant, centre_of_mass=centre_of_mass, forearm=forearm,
                       shoulder_girdle=shoulder_girdle)
    if tuple(model.joint_names) != TABLE_JOINTS:
        raise ValueError(f"The batch's table has columns for the joints "
                         f"{', '.join(TABLE_JOINTS)}; the model {variant!r} poses "
                         f"{', '.join(model.joint_names)}. Give it as model=... (its coordinates "
                         f"become the columns).")
    return model


def _positive_int(value: Any, name: str, allow_none: bool = False) -> int | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1; got {value!r}.")
    return int(value)


def _model_layout(model: Any) -> _Layout:
    """A generic model's columns: every independent coordinate (``_rad`` for a hinge, ``_m`` for
    a slide), the required torque at each balanced coordinate (``_Nm``, or ``_N`` for a slide),
    and :data:`BALANCE_COLUMN`."""

    def hinge(name: str) -> bool:
        return model.coordinate(name).kind is CoordinateKind.HINGE

    return _Layout(tuple(f"{c.name}_{'rad' if hinge(c.name) else 'm'}" for c in model.coordinates),
                   tuple(f"required_torque_{n}_{'Nm' if hinge(n) else 'N'}"
                         for n in model.balanced),
                   balance=True)


def _read_model_postures(postures: Any, model: Any) -> _Postures:
    if isinstance(postures, pd.DataFrame):
        return _model_postures_from_frame(postures, model)
    if isinstance(postures, (str, os.PathLike)):
        raise ValueError(f"postures is a path ({str(postures)!r}); read it first with "
                         f"read_postures_csv(path, model=model) and pass the DataFrame.")
    names = model.coordinate_names
    try:
        a = np.array(postures, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"postures must be an (N, {len(names)}) array over the model's "
                         f"coordinates (rad or m) or a DataFrame with <coordinate>_deg/_rad/_m "
                         f"columns; got a {type(postures).__name__} that is not numeric.") from None
    if a.ndim != 2 or a.shape[1] != len(names) or a.shape[0] == 0:
        shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
        raise ValueError(f"postures must have shape (N, {len(names)}), one value per independent "
                         f"coordinate ({shown}) in rad or m, N >= 1; got shape {a.shape}. Or give "
                         f"a DataFrame naming only the coordinates it sets.")
    n = a.shape[0]
    return _Postures(posture_id=np.arange(n, dtype=np.int64), angles_rad=a, errors=(None,) * n,
                     load_N=None, load_site=None, load_dir=None)


def _site_text(site: Any) -> str:
    return f"{site.name}={site.body}:{','.join(repr(float(v)) for v in site.pos)}"


def _prepare_model(model: Any, locked: Sequence[str], sites: Sequence[Any],
                   balanced: Sequence[str] | None, bounds: Any, objectives: tuple[str, ...],
                   solver: str, backend: str, n_procs_asked: int | None
                   ) -> tuple[_Settings, _ModelWorker, dict[str, Any]]:
    """Load a generic model once here; its settings for workers, its worker, its record."""
    import mujoco  # noqa: PLC0415

    locked = (locked,) if isinstance(locked, str) else tuple(locked)
    file_sha = None
    if isinstance(model, Model) and model.package is None:
        if locked or sites:
            raise ValueError("A loaded Model has its locked coordinates and sites "
                             "already; pass locked= and sites= to load_model, or give the model's "
                             "source (a path or name) to solve_batch.")
        loaded = model if balanced is None else Model(
            model.mj_model, source=model.source, locked=model.locked, balanced=balanced,
            named=model.named, path=model.path, added_sites=model.added_sites)
        label = model.source
    elif isinstance(model, (mujoco.MjSpec, mujoco.MjModel)):
        loaded = load_generic_model(model, locked=locked, balanced=balanced, sites=sites)
        label = loaded.source
    elif isinstance(model, (str, os.PathLike)):
        text = os.fspath(model)
        if text.lower() in NAMED_MODELS:
            source = label = text.lower()
        else:
            path = Path(text)
            if not path.is_file():  # load_generic_model says so, naming the known models
                source = label = text
            else:
                source, label = str(path.resolve()), text
                file_sha = _file_sha256(path)
        loaded = load_generic_model(source, locked=locked, balanced=balanced, sites=sites)
    else:
        raise TypeError(f"model= is an MJCF path, a model name ('myoelbow', 'myoarm'), an "
                        f"MjSpec, an MjModel or a Model; got "
                        f"{type(model).__name__}.")
    try:  # how a worker loads it again; None: it exists only in this process
        reference: ModelReference | None = ModelReference.of(loaded)
    except ValueError:
        reference = None
    if reference is None and n_procs_asked is not None and n_procs_asked > 1:
        raise ValueError(f"processes={n_procs_asked} needs a model the worker processes can load "
                         f"themselves: {label} lives only in this process (an MjSpec, an MjModel "
                         f"or a model rebuilt after loading cannot be loaded again by a spawned "
                         f"worker). Save it as an MJCF file and pass its path as model=, or use "
                         f"processes=1.")
    digest = model_fingerprint(loaded) if reference is None else reference.sha256
    settings = _Settings(bounds=Bounds.parse(Bounds.PHYSIOLOGICAL if bounds is None
                                             else bounds).value,
                         balanced=loaded.balanced, objectives=objectives, solver=str(solver),
                         backend=str(backend), model=reference)
    worker = _ModelWorker(settings, loaded)  # validates bounds, solver, backend up front
    record: dict[str, Any] = {"model": label}
    if file_sha is not None:
        record["model_file_sha256"] = file_sha
    record.update({"compiled_model_sha256": digest, "locked": list(loaded.locked),
                   "balanced": list(loaded.balanced),
                   "sites": [_site_text(s) for s in sites], "bounds": settings.bounds,
                   "solver": settings.solver.upper(), "limbsim_version": __version__})
    return settings, worker, record


def _checked_bool(value: Any, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r}.")
    return bool(value)


def solve_batch(postures: pd.DataFrame | np.ndarray | Sequence[Sequence[float]], *,
                loads: float | Sequence[float] | None = None,
                objectives: Objective | str | Sequence[Objective | str] = ("F02",),
                variant: enum.Enum | str = _DEFAULT_VARIANT,
                centre_of_mass: enum.Enum | str = _DEFAULT_CENTRE_OF_MASS,
                forearm: enum.Enum | str = _DEFAULT_FOREARM,
                shoulder_girdle: bool = False,
                bounds: Bounds | str | None = None,
                balanced: Sequence[str] | None = None,
                angle_convention: AngleConvention | str | None = None,
                load_site: str | None = None,
                load_direction: Sequence[float] = DEFAULT_LOAD_DIRECTION,
                solver: str = "CLARABEL",
                backend: str = "reference",
                processes: int | str = 1,
                chunk_size: int | None = None,
                out: str | os.PathLike[str] | None = None,
                resume: bool = True,
                keep_in_memory: bool = True,
                progress: bool | None = None,
                model: Any = None,
                locked: Sequence[str] = (),
                sites: Sequence[Any] = (),
                curves: str | None = None, executor: Executor | None = None) -> BatchResult:
    """Solve every posture × load × objective and collect a labelled long table.

    See the module docstring for the input columns, the statuses and the file format.

    Args:
        postures: an (N, 3) array of angles in rad (see ``angle_convention``) or a DataFrame
            with one angle column set and optional ``posture_id``, ``load_N``, ``load_site``,
            ``load_dir_x/y/z`` columns (see :func:`read_postures_csv`).
        loads: load magnitude(s), N, crossed with every posture; default: the DataFrame's
            ``load_N`` column if it has one, else :data:`DEFAULT_LOAD_N` (30 N, the default of
            every limbsim command and the paper's Tables 1 and 3). Not allowed together with
            a ``load_N`` column.
        objectives: one or more objectives (names or aliases, e.g. ``"F02"``); the table holds
            their canonical names (``Objective.value``).
        variant: ``"anatomical"`` or ``"paper"`` muscle routing.
        centre_of_mass: ``"midpoint"`` or ``"reference"``.
        forearm: ``"supinated"`` or ``"neutral"`` (:func:`limbsim.load_model`).
        shoulder_girdle: move the clavicle and scapula with shoulder elevation
            (:func:`limbsim.load_model`).
        bounds: ``"paper"`` (0 <= F <= Fmax) or ``"physiological"``; default paper for the
            paper arm, physiological with ``model``.
        balanced: joints the muscles balance (default elbow and wrist; with ``model`` the
            model's default set: a named model's own, e.g. myoArm's seven arm coordinates, or
            every coordinate; less the locked ones).
        angle_convention: for an array, ``"joint"`` (default) or ``"segment"`` angles; for a
            DataFrame the column names decide (leave it None, or give the matching one).
        load_site: where the ``loads`` act unless a ``load_site`` column says otherwise
            (default hand_end; with ``model`` a named model's default load site, e.g. myoArm's
            ``mc3_head_r``, and for any other model required for a non-zero load).
        load_direction: (3,) world-frame direction of the loads unless ``load_dir_*`` columns
            say otherwise (normalised; default straight down).
        solver: cvxpy solver name (default CLARABEL), or SLSQP.
        curves: the paper arm's muscle curves, ``"paper"`` (default), ``"millard"`` or
            ``"mujoco"`` (:mod:`limbsim.models.paper_arm.curves`), or any curves registered by name
            (:mod:`limbsim.model.registry`); a generic model uses MuJoCo's own.
        backend: ``"reference"`` (each case through the cvxpy problem) or ``"fast"``
            (:mod:`limbsim.statics.batched`: MuJoCo statics batched per chunk and a vectorised dual Newton
            for F01-F03, cvxpy for the other objectives and for loads that cannot be held;
            tested equal to the reference within 1e-6 relative objective (or 1e-12 of the
            objective at 10 % of Fmax, if larger) and 1e-6 N per muscle).
        processes: worker processes; 1 (default) solves in this process; ``"auto"`` uses
            every available core when the batch is large enough to repay starting them (a
            few seconds: each worker imports cvxpy and MuJoCo and builds its solvers), else 1.
            A pool is slower than one process for small batches (hundreds of reference cases,
            tens of thousands of fast ones).
        chunk_size: cases per chunk (the unit of work of a process and of a write to ``out``);
            default ``min(32, ceil(cases / (4 processes)))``.
        out: a ``.csv`` (or, with pyarrow, ``.parquet``) file that receives finished chunks as
            they come (see the module docstring); None keeps everything in memory.
        resume: with ``out``: continue an earlier run of the same batch (same settings, same
            input rows; see the module docstring): keep its finished cases, solve the rest and
            retry its INACCURATE, ITERATION_LIMIT and SOLVER_ERROR cases. An existing file made
            with other settings or other input is refused. False discards an existing file and
            recomputes.
        keep_in_memory: return the table; False (needs ``out``) keeps memory flat in N (rows
            go to disk only, ``BatchResult.table`` is None and its methods read the file).
        progress: a tqdm progress bar on stderr; None shows one when there are more than 200
            cases and stderr is a terminal.
        model: any MuJoCo musculoskeletal model instead of the paper arm (see the module
            docstring): an MJCF path, ``"myoelbow"``, ``"myoarm"``, an ``MjSpec`` or ``MjModel``
            (``processes=1`` only), or a loaded ``Model`` (``processes=1`` only unless it was
            read from a file or by name).
        locked: with ``model``: coordinates held by the world.
        sites: with ``model``: :class:`~limbsim.model.musculoskeletal.SiteSpec` load points to add.
        executor: any ``concurrent.futures.Executor`` to solve the chunks on instead of
            limbsim's own process pool, e.g. Dask's ``Client.get_executor()`` (see
            :mod:`limbsim.studies.executors`); it is the caller's: never shut down here. ``processes``
            then says how many chunks it runs at once (default: what the executor reports).
            Each chunk carries the settings and a worker builds its solvers on its first
            chunk, so nothing needs a worker initializer; the table equals a one-process run.
            With ``out`` each worker writes its chunk's rows to a Parquet part file in
            ``<out>.parts/`` (needs pyarrow; the folder must be reachable by the workers) and
            ``out`` is assembled from the parts at the end; a rerun submits only the chunks
            whose part is missing, and an executor that loses its workers mid-run raises
            :class:`BatchWorkerDied` with every finished part kept for a rerun to resume.

    Returns:
        The result; ``result.table`` is the long table, ``result.failed()`` the failed cases.

    Raises:
        ValueError: input that makes the whole batch meaningless: wrong columns or array shape,
            no postures, repeated posture ids, an unknown objective, variant, bounds, joint,
            load site or solver, negative or repeated loads, a bad ``out`` path (a directory,
            a symbolic link), an existing ``out`` that is not a results file or (with
            ``resume``) not a part of this batch, ``out`` being written by another run
            (:class:`~limbsim.output.files.OutputInUseError`, naming it),
            ``keep_in_memory=False`` without ``out``.
        BatchWorkerDied: with ``processes`` > 1, a worker process stopped abruptly; the chunks
            finished before are kept in the working file and a rerun resumes from them.
    """
    started = time.perf_counter()
    objective_names = _parse_objectives(objectives)
    convention = None if angle_convention is None else AngleConvention.parse(angle_convention)
    direction = np.array(load_direction, dtype=float)
    unit_dir = _unit_direction(direction) if direction.shape == (3,) else None
    if unit_dir is None:
        raise ValueError(f"load_direction must be a finite non-zero (x, y, z) vector in the "
                         f"world frame; got {np.asarray(load_direction).tolist()}.")
    n_procs_asked = _parse_processes(processes)
    if executor is not None:
        check_executor(executor)
    chunk = _positive_int(chunk_size, "chunk_size", allow_none=True)
    path = _check_out(out)
    if not keep_in_memory and path is None:
        raise ValueError("keep_in_memory=False needs out=... (a file to hold the rows); "
                         "otherwise nothing would be kept.")
    if model is not None:
        if curves is not None:
            raise ValueError(f"curves={curves!r} chooses the paper arm's muscle curves; a generic "
                             f"MuJoCo model uses MuJoCo's own. Drop curves= with model=.")
        if angle_convention is not None:
            raise ValueError("angle_convention is for the paper arm's three angles; a generic "
                             "model's postures are named by coordinate (<coordinate>_deg, "
                             "_rad or _m columns).")
        if _default_model_variant(variant) != _DEFAULT_VARIANT or (
                _option_name(centre_of_mass) != _DEFAULT_CENTRE_OF_MASS) or (
                _option_name(forearm) != _DEFAULT_FOREARM or shoulder_girdle):
            raise ValueError("variant= and centre_of_mass= (and forearm=, shoulder_girdle=) "
                             "choose the paper arm's routing, centres of mass, forearm rotation "
                             "and shoulder girdle; with model= leave them unset.")
        generic = _prepare_model(model, locked, sites, balanced, bounds, objective_names,
                                 solver, backend, n_procs_asked)
        if executor is not None and generic[0].model is None:
            raise ValueError("executor= sends the model's source to its workers, and an "
                             "MjSpec, an MjModel or a model rebuilt after loading lives only "
                             "in this process; save it as an MJCF file and pass its path, or "
                             "leave executor unset.")
        settings, worker, record_settings = generic
        table = _read_model_postures(postures, worker.model)
        per_row = table.load_N is not None
        load_values = _parse_loads(loads, per_row)
        layout = _model_layout(worker.model)
        if load_site is None:  # a named model's own (myoArm: mc3_head_r), else none
            load_site = worker.model.default_load_site
        if load_site is not None:
            worker.model.site_id(load_site)  # unknown: the nearest names suggested
        elif table.load_site is None and any(v > 0 for v in (
                load_values if load_values is not None else table.load_N.tolist())):
            raise ValueError(f"The loads act at a site: give load_site= (a site of "
                             f"{worker.model.source}; add one with sites=[SiteSpec(name, body, "
                             f"pos)]) or a load_site column, or loads=0 for gravity alone.")
        site = "" if load_site is None else str(load_site)
        joints = worker.model.balanced
    else:
        if locked or sites:
            raise ValueError("locked= and sites= apply to a generic MuJoCo model (model=...); "
                             "the paper arm's batch chooses its joints with balanced=.")
        table = _read_postures(postures, convention)
        per_row = table.load_N is not None
        load_values = _parse_loads(loads, per_row)
        # the default model (the paper arm) by name: its source checks COM, forearm and girdle
        variant_name = _default_model_variant(variant)
        arm = _load_default_model(variant_name, centre_of_mass, forearm, shoulder_girdle)
        table = table.joint_angles(arm)  # segment angles by the arm's own convention
        balanced = arm.default_balanced if balanced is None else balanced
        settings = _Settings(model=ModelReference.of(arm),
                             bounds=Bounds.parse(Bounds.PAPER if bounds is None else bounds).value,
                             balanced=checked_names(balanced, arm.joint_names),
                             objectives=objective_names, solver=str(solver),
                             backend=str(backend),
                             curves=model_registry.curve_provider(
                                 "paper" if curves is None else curves).name)
        worker = _Worker(settings, arm)  # validates bounds, joints, solver up front
        site = DEFAULT_LOAD_SITE if load_site is None else str(load_site)
        worker.model.site_id(site)  # raises listing the load sites
        layout = _PAPER_LAYOUT
        record_settings = {"variant": variant_name,
                           "centre_of_mass": _option_name(centre_of_mass),
                           "forearm": _option_name(forearm),
                           "shoulder_girdle": _checked_bool(shoulder_girdle, "shoulder_girdle"),
                           "bounds": settings.bounds, "curves": settings.curves,
                           "balanced": _in_model_order(settings.balanced, arm.joint_names),
                           "solver": settings.solver.upper(), "limbsim_version": __version__}
        joints = tuple(arm.joint_names)
    muscles = worker.model.muscle_names
    dir_t = tuple(float(v) for v in unit_dir)

    def all_cases() -> Iterator[_Case]:
        return _iter_cases(table, load_values, objective_names, site, dir_t)

    n_total = len(table) * (1 if per_row else len(load_values)) * len(objective_names)
    if executor is not None and path is not None:  # workers write per-chunk part files
        return _solve_in_parts(path, executor, settings, all_cases, muscles, layout,
                               record_settings, n_total, n_procs_asked, chunk,
                               worker.batched, resume, keep_in_memory, progress, joints,
                               started)
    record = make_record(record_settings, muscles, settings.backend)
    sink = _FileSink(path, muscles, resume, record, layout) if path is not None else None
    try:
        done: set[tuple[str, str, str]] = set()
        n_retried = 0
        if sink is not None:
            sink.check_cases(all_cases)  # raises unless the file is a part of this batch
            done = {k for k, g in sink.index.items() if g.status not in _RETRIED_ON_RESUME}
            n_retried = len(sink.index) - len(done)
        todo = (c for c in all_cases() if c.key not in done)
        n_resumed = len(done)  # check_cases: every case of the file is a case of this batch
        n_todo = n_total - n_resumed
        if executor is not None:  # the caller's executor: as wide as asked, or as it says
            n_procs = n_procs_asked if n_procs_asked else executor_width(executor)
        else:
            n_procs = n_procs_asked or (1 if settings.model is None  # cannot be sent to a worker
                                        else _auto_processes(n_todo, settings.backend))
        cap = MAX_AUTO_CHUNK_FAST if worker.batched else MAX_AUTO_CHUNK
        size = chunk or max(1, min(cap, math.ceil(n_todo / (4 * n_procs))))
        chunks = _chunks(todo, size)
        # closing(): a parallel run's pool shuts down even when a write fails mid-batch
        runs = closing(_run_serial(worker, chunks) if n_procs == 1 and executor is None
                       else _run_parallel(settings, n_procs, chunks, executor))
        show = (progress if progress is not None else n_total > AUTO_PROGRESS_CASES
                and bool(getattr(sys.stderr, "isatty", lambda: False)()))
        kept: list[tuple[_Case, _Outcome]] = []
        n_failed_new = 0
        with runs as solved, tqdm(total=n_total, initial=n_resumed, disable=not show,
                                  unit="case", file=sys.stderr, desc="limbsim batch") as bar:
            for cases, outcomes in solved:
                results = list(zip(cases, outcomes))
                n_failed_new += sum(o.status != _OPTIMAL for o in outcomes)
                if sink is not None:
                    sink.write(results)
                else:
                    kept.extend(results)
                bar.update(len(cases))
    except BaseException:
        if sink is not None:
            sink.abort()
        raise

    if sink is None:
        kept.sort(key=lambda r: r[0].index)
        return BatchResult(table=_table_from_results(kept, muscles, layout), muscle_names=muscles,
                           joint_names=joints, n_cases=len(kept), n_failed=n_failed_new,
                           n_resumed=0, path=None, elapsed_s=time.perf_counter() - started)
    sink.finish(c.key for c in all_cases())
    n_failed = sum(g.status != _OPTIMAL for g in sink.index.values())
    return BatchResult(table=read_results(path) if keep_in_memory else None,
                       muscle_names=muscles, joint_names=joints, n_cases=len(sink.index),
                       n_failed=n_failed, n_resumed=n_resumed, path=path,
                       elapsed_s=time.perf_counter() - started, n_retried=n_retried)


def _solve_in_parts(path: Path, executor: Executor, settings: _Settings,
                    all_cases: Callable[[], Iterator[_Case]], muscles: Sequence[str],
                    layout: _Layout, record_settings: dict, n_total: int,
                    n_procs_asked: int | None, chunk: int | None, batched: bool, resume: bool,
                    keep_in_memory: bool, progress: bool | None, joints: Sequence[str],
                    started: float) -> BatchResult:
    """:func:`solve_batch` on the caller's executor with ``out``: each task writes its chunk's
    part file (:mod:`limbsim.studies.batch.parts`); chunks are cut from the whole batch (not from what
    is left), so a rerun finds the same chunks."""

    _require_pyarrow(path, f"executor= with out={str(path)!r} has each worker write its chunk "
                           f"to a Parquet part file, which needs pyarrow (not installed): `pip "
                           f"install -e \".[dask]\"` (or pyarrow), or leave out= unset to get "
                           f"the rows back in this process.")
    n_procs = n_procs_asked if n_procs_asked else executor_width(executor)
    cap = MAX_AUTO_CHUNK_FAST if batched else MAX_AUTO_CHUNK
    size = chunk or max(1, min(cap, math.ceil(n_total / (4 * n_procs))))
    show = (progress if progress is not None else n_total > AUTO_PROGRESS_CASES
            and bool(getattr(sys.stderr, "isatty", lambda: False)()))
    with tqdm(total=n_total, disable=not show, unit="case", file=sys.stderr,
              desc="limbsim batch") as bar:
        done = solve_in_parts(
            out=path, executor=executor, settings=settings, cases=list(all_cases()),
            muscles=muscles, layout=layout, record_settings=record_settings,
            backend=settings.backend, input_text=_case_inputs, size=size,
            in_flight=IN_FLIGHT_PER_PROCESS * n_procs, resume=resume,
            keep_in_memory=keep_in_memory, retried=_RETRIED_ON_RESUME,
            died=lambda chunk, e: _worker_died(chunk, f"of the executor was lost "
                                               f"({type(e).__name__}: {_one_line(str(e))})"),
            progress=bar.update)
    return BatchResult(table=done.table, muscle_names=muscles, joint_names=joints,
                       n_cases=done.n_cases, n_failed=done.n_failed, n_resumed=done.n_resumed,
                       path=path, elapsed_s=time.perf_counter() - started,
                       n_retried=done.n_retried)
