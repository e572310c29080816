"""Ergonomic maps of the reach workspace: strength and effort over a grid of hand positions.

The cells are (x, z) targets of the end site, world frame: a square grid centred on the
shoulder, ``step_m`` apart, covering the farthest reach unless ``x_m``/``z_m`` are given. The
site's ``y`` is not chosen: it is where the arm puts the hand for that (x, z). In the paper
variant every hinge turns about -Y and that is one plane per wrist angle (``ArmIK.plane_y_at``);
the anatomical elbow turns about the reference's own axis, 3.5 deg off mediolateral, so the
hand's ``y`` changes with the elbow angle (by cm). Each cell records it: ``site_y_m``, the y of
the posture used. For each cell:

1. **Postures** (:class:`limbsim.ik.ArmIK`, geometric): for each preferred wrist angle in
   ``wrist_rad`` (default only 0, the neutral wrist) both elbow branches; the candidates are
   those with every joint inside its range. A cell no candidate reaches is ``UNREACHABLE``.
2. **Strength**: for every candidate, the largest load along ``direction`` that the muscles
   can hold (the upper end of :func:`limbsim.load_interval.load_interval`: ``max s`` with
   ``A F = -gravity + s u``, ``F`` in its bounds); the cell keeps the **strongest** candidate.
   *Which joint limits it*: the LP's multipliers ``y`` of the balanced joints' equations give
   each joint's share ``y_j u_j / sum(y u)`` of the limit (they sum to one; a joint whose
   equation does not bind has share 0); ``limiting_joint`` is the joint of the largest share.
   The multiplier is the rate at which the strength falls per N·m more that joint must supply.
   A cell where no load along ``direction`` can be held at any candidate (not even zero) is
   ``CANNOT_HOLD``; a candidate that needs some load to be held (gravity alone is too much)
   still has a strength, the upper end of its holdable loads.
3. **Effort**: for a load ``load_N`` along ``direction``, every candidate is solved
   (:meth:`limbsim.PostureSolver.solve` of N postures, the fast backend) and the cell keeps the
   candidate of **least objective value** among those that hold the load (ties: the first, in
   the order wrist angles as given, branch +1 before -1). Recorded: the objective value, the
   largest and the mean activation (over the strings whose activation is defined), each
   string's force and activation (``force_N``, ``activation``: dimension ``muscle``) and the
   posture used. A cell where no candidate holds the load is ``CANNOT_HOLD``, with the largest
   load its candidates could hold; one where the solver failed is ``SOLVER_FAILED``.

Output: a labelled :class:`xarray.Dataset` (coordinates ``x``, ``z`` in m; every variable with
``units`` and ``long_name`` in its attrs; ``status`` with CF ``flag_values``/``flag_meanings``),
written as netCDF (:func:`write_map`, SciPy's netCDF3 writer: no other dependency).

**Scale-out** (``executor=``): the cells are cut into chunks of ``chunk_cells``; each chunk is
one task ``_map_chunk(settings, ...)`` submitted to any :class:`concurrent.futures.Executor`
(Dask's ``Client(...).get_executor()`` works the same way). Without one, limbsim starts its own
local spawn pool of ``workers`` processes (default one per available core; ``workers=1``
computes in this process with no pool at all), whose workers exit when the calling process
dies, even by SIGKILL, and leave Ctrl-C to it (:mod:`limbsim.own_pool`, shared with the
batches); as with any spawn pool, a script must make the call under
``if __name__ == "__main__":``, which is checked before a worker starts
(:class:`~limbsim.own_pool.MainNotGuardedError` says so). A worker builds its model, IK and
solver once per process and per settings (:func:`_engine`, a cache keyed by the settings and the
thread: no worker initializer), so tasks need nothing but their arguments. With ``out=`` each
task writes its own part file ``<out>/<kind>.parts/part-<k>.parquet`` (pyarrow; written to a
temporary name and renamed, so a part file is whole or absent) and then its checksum file
``part-<k>.parquet.sha256`` (:mod:`limbsim.part_checksums`); a rerun with the same settings
skips the chunks whose part files match their checksums and this map's settings and cells, and
computes again, with a :class:`~limbsim.part_checksums.DamagedPartWarning` naming them, those
that do not (damaged on disk, edited, or cut short before their checksum). The assembled map
equals a one-process run with the same ``chunk_cells``, bit for bit (another chunk size batches
the postures differently: equal to round-off, ~1e-16 relative). ``out`` must be a folder every
worker can write (on a cluster, a shared file system). A grid of more than :data:`MAX_CELLS`
cells is refused before it is allocated. ``progress`` shows a tqdm bar of the chunks on stderr
(by default on a terminal). On Ctrl-C the pool is stopped (running chunks finish and are kept)
and the ``KeyboardInterrupt`` says how many chunks are done.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from tqdm import tqdm

from limbsim import map_parts
from limbsim.own_pool import SigintIgnored, own_process_pool
from limbsim.part_checksums import DamagedPart

__all__ = ["MAX_CELLS", "CellStatus", "MapIncompleteError", "MapInterrupted", "MapSettings", "effort_map", "map_grid",
           "read_map", "settings_of", "strength_map", "write_map"]

SCHEMA_VERSION = 1
"""Bumped when the part files' columns change; a folder of another version is not resumed."""

DEFAULT_CHUNK_CELLS = 400

MAX_CELLS = 2_000_000
"""The most cells a map may have (a 2 cm grid of the default reach has about 4 000). The
calling process holds every cell's result (an effort map of the paper's 23 muscle strings:
about 0.5 kB a cell) besides the grid itself, so a larger grid is refused before anything is
allocated, naming the step that fits; raise it here for a machine with more memory."""

_BYTES_PER_CELL = 500  # an effort map: 2 x 23 strings + ~13 variables, mostly float64


class CellStatus(enum.IntEnum):
    """What happened in a cell (the ``status`` variable; CF ``flag_values``)."""

    OK = 0
    UNREACHABLE = 1  # no candidate posture reaches the cell within the joint ranges
    CANNOT_HOLD = 2  # strength: no load along the direction; effort: not the load, at any candidate
    SOLVER_FAILED = 3  # effort: the force sharing failed on a load that can be held


class MapIncompleteError(RuntimeError):
    """Some chunks failed (an executor or worker that died); the finished ones are kept."""


class MapInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) stopped a map: ``chunks_done`` of its ``chunks`` are done and kept in
    the folder ``part_dir`` (None: no out folder, nothing kept); the same call computes the
    rest. A KeyboardInterrupt, so that code that handles Ctrl-C handles it."""

    def __init__(self, chunks_done: int, chunks: int, part_dir: Path | None) -> None:
        self.chunks_done, self.chunks, self.part_dir = chunks_done, chunks, part_dir
        super().__init__(
            f"{chunks_done} of {chunks} chunks are done and kept in {str(part_dir)!r}; the same "
            f"call computes the rest." if part_dir is not None else
            "nothing was kept (no out folder; give out= to keep finished chunks).")


_OBJECTIVE_UNITS = {"sum_squared_force": "N2", "sum_cubed_stress": "Pa3",
                    "sum_squared_normalized_force": "1", "sum_activation_power": "1",
                    "min_max_normalized_force": "1"}


@dataclass(frozen=True)
class MapSettings:
    """Everything a map's cells depend on (hashable: the key of the per-process cache).

    Attributes:
        kind: ``"strength"`` or ``"effort"``.
        site: the end site the grid places (default ``hand_end``).
        direction: (3,) unit vector of the load, world frame (default straight down).
        load_N: effort: the load's magnitude, N (strength: 0).
        wrist_rad: the preferred wrist angles tried in every cell, rad.
        objective, bounds, balanced: of the force sharing (see :class:`limbsim.PostureSolver`).
        variant, centre_of_mass: of the model (see :func:`limbsim.load_model`).
    """

    kind: str
    site: str = "hand_end"
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    load_N: float = 0.0
    wrist_rad: tuple[float, ...] = (0.0,)
    objective: str = "sum_cubed_stress"
    bounds: str = "paper"
    balanced: tuple[str, ...] = ("elbow", "wrist")
    variant: str = "anatomical"
    centre_of_mass: str = "midpoint"

    def key(self) -> str:
        """A stable text of the settings (recorded in every part file)."""
        d = dataclasses.asdict(self)
        d["schema"] = SCHEMA_VERSION
        return json.dumps(d, sort_keys=True)


def settings_of(ds) -> MapSettings:
    """The :class:`MapSettings` a map was made with (from its ``settings`` attribute)."""
    d = json.loads(ds.attrs["settings"])
    d.pop("schema", None)
    return MapSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


# --------------------------------------------------------------------------- input checks

def _unit_direction(direction: Any) -> tuple[float, float, float]:
    try:
        v = np.array(direction, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"Load direction {direction!r} is not three numbers (x, y, z); give a "
                         f"world-frame vector such as (0, 0, -1) for straight down.") from None
    if v.shape != (3,):
        raise ValueError(f"Load direction needs 3 components (x, y, z); got shape {v.shape}.")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"Load direction {v.tolist()} is not finite; give a world-frame vector "
                         f"such as (0, 0, -1).")
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise ValueError("Load direction (0, 0, 0) has no direction; give a non-zero vector such "
                         "as (0, 0, -1) for straight down.")
    return tuple(float(c) for c in v / norm)


def _settings(kind: str, *, site: str, direction: Any, load_N: float, wrist_rad: Any,
              objective: Any, bounds: Any, balanced: Sequence[str], variant: Any,
              centre_of_mass: Any) -> MapSettings:
    from limbsim.loading import load_model  # noqa: PLC0415
    from limbsim.sharing import Bounds, Objective  # noqa: PLC0415

    wrist = np.atleast_1d(np.array(wrist_rad, dtype=float))
    if wrist.ndim != 1 or wrist.size == 0 or not np.all(np.isfinite(wrist)):
        raise ValueError(f"wrist_rad must be one or more finite angles (rad); got {wrist_rad!r}.")
    from limbsim.names import checked_names  # noqa: PLC0415

    # the model the map is of: its variant's and centre of mass's names, checked, and its joints
    model = load_model(variant, centre_of_mass=centre_of_mass)
    if not hasattr(model, "variant"):
        raise ValueError(f"Maps are of the paper's arm; variant {variant!r} loads another model. "
                         f"Give 'anatomical' or 'paper'.")
    balanced = checked_names(balanced, model.joint_names)  # the one check of every entry point
    return MapSettings(kind=kind, site=str(site), direction=_unit_direction(direction),
                       load_N=float(load_N), wrist_rad=tuple(float(w) for w in wrist),
                       objective=Objective.parse(objective).value,
                       bounds=Bounds.parse(bounds).value, balanced=balanced,
                       variant=model.variant.value,
                       centre_of_mass=model.centre_of_mass.value)


# --------------------------------------------------------------------------- per process

@functools.lru_cache(maxsize=8)
def _engine(settings: MapSettings, thread: int):
    """(model, ArmIK, PostureSolver) of the settings, built once per process and thread."""
    del thread  # part of the key only: a PostureSolver is not thread-safe
    import limbsim  # noqa: PLC0415
    from limbsim.ik import ArmIK  # noqa: PLC0415

    model = limbsim.load_model(settings.variant, centre_of_mass=settings.centre_of_mass)
    ik = ArmIK(model, settings.site)
    solver = limbsim.PostureSolver(model, objective=settings.objective, bounds=settings.bounds,
                                   balanced=settings.balanced, backend="fast")
    return model, ik, solver


def _engine_here(settings: MapSettings):
    return _engine(settings, threading.get_ident())


# --------------------------------------------------------------------------- the grid

def map_grid(step_m: float, *, site: str = "hand_end", wrist_rad: Any = (0.0,),
             x_m: Any = None, z_m: Any = None, model: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """The grid's coordinates (x (nx,), z (nz,), m): centred on the shoulder, ``step_m`` apart,
    as far as the site reaches; or the given ``x_m`` / ``z_m`` (each ``(low, high)``, m, the
    grid then runs from low in steps up to high).

    Raises:
        ValueError: a step that is not a positive finite number or larger than the workspace
            (its diameter), bad ranges, a grid of more than :data:`MAX_CELLS` cells (the
            message names the step that fits).
    """
    from limbsim.ik import ArmIK  # noqa: PLC0415
    import limbsim  # noqa: PLC0415

    ik = ArmIK(model if model is not None else limbsim.load_model(), site)
    reach = max(ik.reach_m(w)[1] for w in np.atleast_1d(np.asarray(wrist_rad, dtype=float)))
    if isinstance(step_m, bool) or not isinstance(step_m, (int, float, np.integer, np.floating)) \
            or not math.isfinite(step_m) or step_m <= 0:
        raise ValueError(f"step {step_m!r} m is not a positive finite number; give the cell "
                         f"size in m (e.g. 0.02 for 2 cm).")
    if step_m > 2.0 * reach:
        raise ValueError(f"step {step_m} m is larger than the workspace ({2 * reach:.3f} m "
                         f"across, site {site!r}); give a step of a few cm, e.g. 0.02.")
    centre = {"x": ik.shoulder_m[0], "z": ik.shoulder_m[2]}
    ranges = {}
    for name, given in (("x", x_m), ("z", z_m)):
        if given is not None:
            lo, hi = (float(v) for v in given)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"{name}_m {given!r} must be (low, high) with finite low <= high, "
                                 f"m.")
            ranges[name] = (lo, hi)

    def axis(name: str, step: float) -> tuple[float, int, int]:
        """(origin, first, last): the axis is origin + step * (first..last)."""
        if name not in ranges:
            n = int(math.floor(reach / step + 1e-9))
            return centre[name], -n, n
        lo, hi = ranges[name]
        return lo, 0, int(math.floor((hi - lo) / step + 1e-9))

    def cells(step: float) -> int:
        return math.prod(last - first + 1 for _, first, last in (axis("x", step),
                                                                  axis("z", step)))

    asked = cells(step_m)
    if asked > MAX_CELLS:  # before any array of the grid is allocated
        fits = _step_that_fits(cells, step_m, 2.0 * reach + sum(hi - lo for lo, hi in
                                                                 ranges.values()))
        raise ValueError(
            f"step {step_m!r} m gives a grid of {asked:,} cells, more than the limit of "
            f"{MAX_CELLS:,} (limbsim.maps.MAX_CELLS: about {MAX_CELLS * _BYTES_PER_CELL / 1e9:.0f}"
            f" GB of results held in memory); give a step of at least {fits:g} m, or a smaller "
            f"x_m/z_m range (--x-range/--z-range).")

    def values(name: str) -> np.ndarray:
        origin, first, last = axis(name, step_m)
        return origin + step_m * np.arange(first, last + 1)

    return values("x"), values("z")


def _step_that_fits(cells: Any, step_m: float, largest_m: float) -> float:
    """The smallest step of two significant digits whose grid has at most MAX_CELLS cells."""
    lo, hi = step_m, max(largest_m, step_m)  # cells(lo) > MAX_CELLS >= cells(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cells(mid) > MAX_CELLS else (lo, mid)
    exponent = math.floor(math.log10(hi)) - 1
    digits = math.ceil(hi / 10.0 ** exponent)
    while cells(float(f"{digits}e{exponent}")) > MAX_CELLS:  # round-off at the boundary
        digits += 1
    return float(f"{digits}e{exponent}")


# --------------------------------------------------------------------------- one chunk

def _candidates(ik, settings: MapSettings, xz: np.ndarray):
    """(n, C, 3) postures, (n, C) in range, (n, C) branch, (n,) miss (m) of the cells."""
    qs, ok, br, miss = [], [], [], None
    for w in settings.wrist_rad:
        q, in_range, m = ik.solve_planar(xz, w)
        qs.append(q)
        ok.append(in_range)
        br.append(np.broadcast_to(np.array([1, -1], dtype=np.int8), in_range.shape))
        miss = m if miss is None else np.minimum(miss, m)
    return (np.concatenate(qs, axis=1), np.concatenate(ok, axis=1), np.concatenate(br, axis=1),
            miss)


def _largest_loads(arms: np.ndarray, fixed: np.ndarray, per_newton: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the upper end of :func:`limbsim.load_interval.load_interval` (the LP ``max s``,
    with its shrink) and HiGHS's multipliers of the joint equations there: (M,) largest load N
    (NaN when no load along the direction can be held, inf when unbounded) and (M, J) each
    joint's share of the limit."""
    from limbsim.load_interval import load_interval  # noqa: PLC0415

    m, j, _ = arms.shape
    largest = np.full(m, np.nan)
    shares = np.full((m, j), np.nan)
    for i in range(m):
        try:
            interval = load_interval(arms[i], fixed[i], per_newton[i], lower[i], upper[i])
        except ValueError:  # HiGHS failed on this row: unknown
            continue
        if interval is None:
            continue
        largest[i] = interval.highest
        if interval.highest_dual is not None:
            weight = interval.highest_dual * per_newton[i]
            total = float(weight.sum())
            if total != 0.0:
                shares[i] = weight / total
    return largest, shares


_FORCE = "force_N/"  # per-muscle columns of the part files, one variable in the Dataset
_ACTIVATION = "activation/"


def _solve_cells(settings: MapSettings, x: np.ndarray, z: np.ndarray) -> dict[str, np.ndarray]:
    """Every variable of the cells (x[i], z[i]) as flat arrays (see the module docstring)."""
    import limbsim  # noqa: PLC0415

    _, ik, solver = _engine_here(settings)
    xz = np.column_stack([x, z])
    n = len(xz)
    q, ok, branch, miss = _candidates(ik, settings, xz)
    c = q.shape[1]
    cell, cand = np.nonzero(ok)
    status = np.full(n, CellStatus.UNREACHABLE, dtype=np.int8)
    out = {"status": status, "miss_m": np.asarray(miss, dtype=float),
           "n_postures": ok.sum(axis=1).astype(np.int8),
           "shoulder_rad": np.full(n, np.nan), "elbow_rad": np.full(n, np.nan),
           "wrist_rad": np.full(n, np.nan), "branch": np.zeros(n, dtype=np.int8),
           "site_y_m": np.full(n, np.nan)}
    if settings.kind == "strength":
        out["strength_N"] = np.full(n, np.nan)
        out["limiting_joint"] = np.full(n, -1, dtype=np.int8)
        for name in solver.balanced:
            out[f"limit_share_{name}"] = np.full(n, np.nan)
    else:
        for name in ("objective_value", "max_activation", "mean_activation", "largest_load_N"):
            out[name] = np.full(n, np.nan)
        for muscle in solver.model.muscle_names:  # one column each in the part files
            out[f"{_FORCE}{muscle}"] = np.full(n, np.nan)
            out[f"{_ACTIVATION}{muscle}"] = np.full(n, np.nan)
    if cell.size == 0:
        return out
    postures = np.clip(q[cell, cand], ik.ranges_rad[:, 0], ik.ranges_rad[:, 1])
    direction = np.asarray(settings.direction)
    magnitude = 1.0 if settings.kind == "strength" else settings.load_N
    force = np.broadcast_to(direction * magnitude, (len(postures), 3))
    batch = solver.solve(postures, [limbsim.PointLoadArray(settings.site, np.array(force))])
    score = np.full((n, c), np.nan)  # the value the cell's choice maximises
    if settings.kind == "strength":
        rows = [solver.model.joint_names.index(name) for name in solver.balanced]
        st = batch.statics
        largest, shares = _largest_loads(
            st.moment_arms_m[:, rows], -st.gravity_torque_Nm[:, rows],
            -st.load_torque_per_newton_Nm[:, rows], batch.sharing.lower_bound_N,
            batch.sharing.upper_bound_N)
        score[cell, cand] = largest
        held = np.isfinite(score) | (score == math.inf)
        best = np.argmax(np.where(np.isnan(score), -math.inf, score), axis=1)
    else:
        success = np.asarray(batch.success)
        obj = np.where(success, np.asarray(batch.sharing.objective_value), np.nan)
        score[cell, cand] = -obj
        held = np.isfinite(score)
        best = np.argmax(np.where(held, score, -math.inf), axis=1)
    row_of = np.full((n, c), -1)
    row_of[cell, cand] = np.arange(len(cell))
    reach = ok.any(axis=1)
    any_held = held.any(axis=1)
    chosen = np.flatnonzero(any_held)
    r = row_of[chosen, best[chosen]]
    status[reach] = CellStatus.CANNOT_HOLD
    status[chosen] = CellStatus.OK
    for k, name in enumerate(("shoulder_rad", "elbow_rad", "wrist_rad")):
        out[name][chosen] = postures[r, k]
    out["branch"][chosen] = branch[chosen, best[chosen]]
    out["site_y_m"][chosen] = ik.forward(postures[r])[:, 1]  # where the arm puts the site
    if settings.kind == "strength":
        out["strength_N"][chosen] = largest[r]
        sh = shares[r]
        has = np.isfinite(sh).all(axis=1)
        out["limiting_joint"][chosen[has]] = np.argmax(sh[has], axis=1)
        for a, name in enumerate(solver.balanced):
            out[f"limit_share_{name}"][chosen] = sh[:, a]
    else:
        act = np.asarray(batch.activations)[r]
        with np.errstate(invalid="ignore"):
            out["objective_value"][chosen] = np.asarray(batch.sharing.objective_value)[r]
            out["max_activation"][chosen] = np.nanmax(act, axis=1)
            out["mean_activation"][chosen] = np.nanmean(act, axis=1)
        forces = np.asarray(batch.forces_N)[r]
        for k, muscle in enumerate(solver.model.muscle_names):
            out[f"{_FORCE}{muscle}"][chosen] = forces[:, k]
            out[f"{_ACTIVATION}{muscle}"][chosen] = act[:, k]
        # the cells that cannot hold the load: the largest load any candidate can hold, and
        # the cells where the solver failed on a holdable load
        failed = reach & ~any_held
        if failed.any():
            lim = np.full((n, c), np.nan)
            lim[cell, cand] = np.asarray(batch.max_load_N)
            statuses = np.full((n, c), -1)
            statuses[cell, cand] = np.asarray(batch.sharing.status_code)
            from limbsim.sharing import Status  # noqa: PLC0415

            infeasible = list(Status).index(Status.INFEASIBLE)
            for i in np.flatnonzero(failed):
                tried = statuses[i][ok[i]]
                if np.all(tried == infeasible):
                    if np.isfinite(lim[i]).any():  # NaN: no load along the direction is held
                        out["largest_load_N"][i] = np.nanmax(lim[i])
                else:
                    status[i] = CellStatus.SOLVER_FAILED
    return out


def _map_chunk(settings: MapSettings, index: int, x: np.ndarray, z: np.ndarray,
               cells: np.ndarray, part_dir: str | None) -> dict[str, np.ndarray] | int:
    """One task: solve the cells and, with ``part_dir``, write ``part-<index>.parquet`` and its
    checksum file (returns the number of cells) or else return the arrays (with the ``cell``
    indices)."""
    values = _solve_cells(settings, x, z)
    values = {"cell": np.asarray(cells, dtype=np.int64), **values}
    if part_dir is None:
        return values
    map_parts.write_part(Path(part_dir), settings, index, values)
    return len(cells)


# --------------------------------------------------------------------------- driving

def _require_extras(parts: bool) -> None:
    """ValueError naming the extra when xarray (or, for part files, pyarrow) is missing."""
    import importlib.util  # noqa: PLC0415

    missing = [m for m in ("xarray",) + (("pyarrow",) if parts else ())
               if importlib.util.find_spec(m) is None]
    if missing:
        raise ValueError(f"The maps need {' and '.join(missing)}, which are not installed: "
                         f"pip install 'limbsim[maps]' (and 'limbsim[dask]' for Dask).")


def _compute(settings: MapSettings, x_axis: np.ndarray, z_axis: np.ndarray, *,
             executor: Executor | None, workers: int | None, out: str | os.PathLike | None,
             chunk_cells: int, resume: bool, progress: bool | None, what: str) -> Any:
    _require_extras(out is not None)
    map_parts.check_run_options(executor, workers, chunk_cells, progress)
    started = time.perf_counter()
    _, ik, _ = _engine_here(settings)  # checks the site; the IK of the whole grid is cheap
    zz, xx = np.meshgrid(z_axis, x_axis, indexing="ij")
    flat_x, flat_z = xx.ravel(), zz.ravel()
    reachable = False
    for a in range(0, flat_x.size, 100_000):  # in slices: memory stays flat in the cells
        xz = np.column_stack([flat_x[a:a + 100_000], flat_z[a:a + 100_000]])
        if any(ik.solve_planar(xz, w)[1].any() for w in settings.wrist_rad):
            reachable = True
            break
    if not reachable:
        raise ValueError(
            f"No cell of the grid (x {x_axis[0]:.3f}..{x_axis[-1]:.3f} m, z {z_axis[0]:.3f}.."
            f"{z_axis[-1]:.3f} m, {flat_x.size} cells) can be reached by site {settings.site!r} "
            f"within the joint ranges; the shoulder is at x {ik.shoulder_m[0]:.3f}, z "
            f"{ik.shoulder_m[2]:.3f} m and the site reaches {ik.reach_m()[1]:.3f} m from it.")
    n = flat_x.size
    starts = list(range(0, n, chunk_cells))
    part_dir = None
    done: set[int] = set()
    if out is not None:
        part_dir = map_parts.prepare_out(Path(out), settings,
                                         map_parts.grid_key(x_axis, z_axis, chunk_cells), resume)
        done, damaged = map_parts.finished_chunks(part_dir, settings, starts, n)
        map_parts.note_damaged(part_dir, damaged)
    todo = [k for k in range(len(starts)) if k not in done]
    merger = _Merger(n, _engine_here(settings)[0].muscle_names)
    width = 1
    if executor is None and todo:
        width = min(len(todo), workers if workers is not None else map_parts.available_cores())
    show = progress if progress is not None else bool(getattr(sys.stderr, "isatty",
                                                              lambda: False)())
    run = map_parts.ChunkRun(_map_chunk, settings, flat_x, flat_z, starts, n, part_dir, merger)
    own = executor is None and width > 1
    with tqdm(total=len(starts), initial=len(done), disable=not show, unit="chunk",
              file=sys.stderr, desc=f"limbsim map {settings.kind}", leave=False) as bar:
        try:
            if executor is None and width == 1:
                run.in_process(todo, bar)  # no pool at all
            elif own:
                pool = own_process_pool(width, what)  # exits with this process, no Ctrl-C
                try:
                    run.on(pool, todo, bar, starting=SigintIgnored)
                finally:
                    pool.shutdown(wait=True, cancel_futures=True)  # running chunks finish
            else:
                run.on(executor, todo, bar)
        except KeyboardInterrupt:
            raise MapInterrupted(len(run.finished()) if part_dir is not None else 0,
                                 len(starts), part_dir) from None
    if run.errors:
        finished = run.finished()
        missing = len(starts) - len(finished)
        if missing:
            raise MapIncompleteError(
                f"{missing} of {len(starts)} chunks did not finish ({run.errors[0]}); "
                + (f"the {len(finished)} finished"
                   + (f" ({len(done & finished)} of them from an earlier run)" if done else "")
                   + f" are kept in {str(part_dir)!r}; run the same call again to compute the "
                     f"rest." if part_dir is not None else
                   "nothing was kept (no out folder); give out= to keep finished chunks.")
                + (" A worker process stopped abruptly (killed, out of memory, a crash in "
                   "native code, or, from a script, the call outside `if __name__ == "
                   "\"__main__\":`, which each worker runs again as it starts); workers=1 "
                   "computes in this process and shows a crash's own error."
                   if own and run.died else ""))
    if part_dir is not None:
        merger.add_parts(part_dir, settings, starts)
    ds = _dataset(settings, x_axis, z_axis, merger.result(len(starts)))
    ds.attrs["compute_time_s"] = round(time.perf_counter() - started, 3)
    ds.attrs["chunks"] = len(starts)
    ds.attrs["chunks_resumed"] = len(done)
    return ds


class _Merger:
    """The map's flat (n,) arrays (per-muscle columns as (n, K)), filled chunk by chunk, so
    that only one chunk is held besides the result."""

    def __init__(self, n: int, muscles: Sequence[str]) -> None:
        self.n = n
        self.arrays: dict[str, np.ndarray] = {}
        self.muscles = tuple(muscles)
        self._column = {m: i for i, m in enumerate(self.muscles)}
        self.filled = np.zeros(n, dtype=bool)

    def add(self, part: dict[str, np.ndarray]) -> None:
        cells = np.asarray(part["cell"])
        for name, value in part.items():
            if name == "cell":
                continue
            value = np.asarray(value)
            prefix = next((p for p in (_FORCE, _ACTIVATION) if name.startswith(p)), None)
            if prefix is not None:
                key, column = prefix, self._column[name[len(prefix):]]
            else:
                key, column = name, None
            if key not in self.arrays:
                fill = np.nan if np.issubdtype(value.dtype, np.floating) else -1
                shape = (self.n,) if column is None else (self.n, len(self.muscles))
                self.arrays[key] = np.full(shape, fill, dtype=value.dtype)
            if column is None:
                self.arrays[key][cells] = value
            else:
                self.arrays[key][cells, column] = value
        self.filled[cells] = True

    def add_parts(self, part_dir: Path, settings: MapSettings, starts: Sequence[int]) -> None:
        for k, first in enumerate(starts):  # one file in memory at a time
            stop = starts[k + 1] if k + 1 < len(starts) else self.n
            try:
                self.add(map_parts.read_part(part_dir, settings, k, first, stop))
            except (DamagedPart, FileNotFoundError) as e:
                why = str(e) if isinstance(e, DamagedPart) else f"{map_parts.part_name(k)} is missing"
                raise MapIncompleteError(
                    f"in {str(part_dir)!r}: {why}, after this run had written or checked it "
                    f"(another program changed the folder?); run the same call again to "
                    f"compute it anew.") from None

    def result(self, n_chunks: int) -> dict[str, np.ndarray]:
        if not self.filled.all():
            raise MapIncompleteError(f"{int((~self.filled).sum())} of {self.n} cells have no "
                                     f"result ({n_chunks} chunks expected); run the same call "
                                     f"again.")
        return {key: (value, self.muscles) if key in (_FORCE, _ACTIVATION) else value
                for key, value in self.arrays.items()}


_VARIABLES = {
    "status": ("", "what happened in the cell (see flag_meanings)"),
    "miss_m": ("m", "distance by which the site misses the cell outside the reach annulus "
                    "(0 inside it)"),
    "n_postures": ("1", "candidate postures that reach the cell within the joint ranges"),
    "shoulder_rad": ("rad", "shoulder angle of the posture used"),
    "elbow_rad": ("rad", "elbow angle of the posture used"),
    "wrist_rad": ("rad", "wrist angle of the posture used"),
    "site_y_m": ("m", "site position, Y (world frame) in the posture used: where the arm puts "
                      "the site for the cell's (x, z)"),
    "branch": ("1", "elbow branch of the posture used (+1 larger elbow angle, -1 its mirror, "
                    "0 none)"),
    "strength_N": ("N", "largest load along the direction that the muscles can hold"),
    "limiting_joint": ("", "balanced joint of the largest share of the limit (see "
                           "flag_meanings; -1 none)"),
    "objective_value": (None, "force-sharing objective at the posture used"),
    "max_activation": ("1", "largest muscle activation (Eq. 13)"),
    "mean_activation": ("1", "mean muscle activation over the strings whose activation is "
                             "defined"),
    "largest_load_N": ("N", "where the load cannot be held: the largest load any candidate "
                            "posture can hold"),
}


def _dataset(settings: MapSettings, x_axis: np.ndarray, z_axis: np.ndarray,
             values: dict[str, np.ndarray]):
    import xarray as xr  # noqa: PLC0415

    import limbsim  # noqa: PLC0415

    shape = (len(z_axis), len(x_axis))
    data = {}
    values = dict(values)
    muscles: tuple[str, ...] = ()
    per_muscle = {
        "force_N": (_FORCE, "N", "muscle (string) force at the posture used"),
        "activation": (_ACTIVATION, "1", "muscle (string) activation (Eq. 13) at the posture "
                                         "used, NaN where undefined"),
    }
    for var, (prefix, units, long) in per_muscle.items():
        if prefix in values:
            table, muscles = values.pop(prefix)
            data[var] = (("z", "x", "muscle"), table.reshape(shape + (len(muscles),)),
                         {"units": units, "long_name": long})
    for name, flat in values.items():
        if name.startswith("limit_share_"):
            joint = name[len("limit_share_"):]
            units, long = "1", (f"share of joint {joint!r} in the strength limit (LP "
                                f"multiplier x torque per N, normalised to sum 1)")
        else:
            units, long = _VARIABLES[name]
        if units is None:
            units = _OBJECTIVE_UNITS.get(settings.objective, "1")
        attrs = {"long_name": long}
        if units:
            attrs["units"] = units
        if name == "status":
            attrs["flag_values"] = np.array([s.value for s in CellStatus], dtype=np.int8)
            attrs["flag_meanings"] = " ".join(s.name.lower() for s in CellStatus)
        if name == "limiting_joint":
            attrs["flag_values"] = np.arange(len(settings.balanced), dtype=np.int8)
            attrs["flag_meanings"] = " ".join(settings.balanced)
        data[name] = (("z", "x"), flat.reshape(shape), attrs)
    ds = xr.Dataset(
        data,
        coords={"x": ("x", np.asarray(x_axis, dtype=float),
                      {"units": "m", "long_name": "site position, X ventral (world frame)"}),
                "z": ("z", np.asarray(z_axis, dtype=float),
                      {"units": "m", "long_name": "site position, Z cranial (world frame)"}),
                **({"muscle": ("muscle", np.array(muscles, dtype=object),
                               {"long_name": "muscle string"})} if muscles else {})})
    _, ik, _ = _engine_here(settings)
    step = float(x_axis[1] - x_axis[0]) if len(x_axis) > 1 else float("nan")
    ds.attrs.update({
        "title": f"limbsim {settings.kind} map",
        "kind": settings.kind, "site": settings.site,
        "direction": np.array(settings.direction), "load_N": settings.load_N,
        "wrist_candidates_rad": np.array(settings.wrist_rad), "objective": settings.objective,
        "bounds": settings.bounds, "balanced_joints": " ".join(settings.balanced),
        "variant": settings.variant, "centre_of_mass": settings.centre_of_mass,
        "shoulder_m": np.array(ik.shoulder_m, dtype=float),
        "step_m": step, "limbsim_version": limbsim.__version__,
        "posture_choice": ("strongest candidate" if settings.kind == "strength" else
                           "candidate of least objective value among those holding the load")
                          + " (candidates: each wrist angle x elbow branch +1, -1, in range; "
                            "ties: the first)",
        "settings": settings.key(),
    })
    return ds


# --------------------------------------------------------------------------- public API

def strength_map(step_m: float = 0.02, *, direction: Any = (0.0, 0.0, -1.0),
                 site: str = "hand_end", wrist_rad: Any = (0.0,), x_m: Any = None,
                 z_m: Any = None, objective: Any = "F02", bounds: Any = "paper",
                 balanced: Sequence[str] = ("elbow", "wrist"), variant: Any = "anatomical",
                 centre_of_mass: Any = "midpoint", executor: Executor | None = None,
                 workers: int | None = None, out: str | os.PathLike | None = None,
                 chunk_cells: int = DEFAULT_CHUNK_CELLS, resume: bool = True,
                 progress: bool | None = None):
    """The strength map: per cell the largest load along ``direction`` the muscles can hold.

    Args:
        step_m: cell size, m.
        direction: (3,) load direction, world frame (normalised; default straight down).
        site: the end site placed on the grid.
        wrist_rad: preferred wrist angle(s) tried per cell (rad); the strongest posture is kept.
        x_m, z_m: optional (low, high) extent of the grid, m (default: the reach around the
            shoulder).
        objective, bounds, balanced, variant, centre_of_mass: see :class:`MapSettings`. The
            objective does not change the strength (the LP has none) but the bounds and the
            balanced joints do.
        executor: any :class:`concurrent.futures.Executor`; default limbsim's own local spawn
            process pool (see ``workers``).
        workers: without ``executor``, the worker processes of limbsim's own pool (default one
            per available core, at most one per chunk); 1 computes in this process, with no
            pool at all.
        out: a folder for the part files (``<out>/strength.parts/``); None keeps them in memory.
        chunk_cells: cells per task.
        resume: reuse the finished part files of the same settings (False discards them).
        progress: a tqdm progress bar of the chunks on stderr; None shows one when stderr is a
            terminal.

    Returns:
        An :class:`xarray.Dataset` (see the module docstring).

    Raises:
        ValueError: a zero or non-finite direction, a bad step, a grid of more than
            :data:`MAX_CELLS` cells, an unknown site, a grid with no reachable cell, an out
            folder of other settings, ``workers`` with ``executor``.
        MapIncompleteError: chunks failed (their error named); the finished ones are kept.
        MainNotGuardedError: limbsim's own pool would start, but the call runs at the top level
            of a script outside ``if __name__ == "__main__":`` (a RuntimeError; see
            :mod:`limbsim.own_pool`).
        MapInterrupted: Ctrl-C (a KeyboardInterrupt), saying how many chunks are done and kept.
    """
    settings = _settings("strength", site=site, direction=direction, load_N=0.0,
                         wrist_rad=wrist_rad, objective=objective, bounds=bounds,
                         balanced=balanced, variant=variant, centre_of_mass=centre_of_mass)
    if abs(settings.direction[0]) < 1e-12 and abs(settings.direction[2]) < 1e-12:
        raise ValueError(f"Load direction {list(direction)} lies along Y, across the arm's "
                         f"plane: the shoulder (and the paper variant's elbow and wrist) turn "
                         f"about Y and the anatomical elbow and wrist only a few degrees off "
                         f"it, so the load has no or almost no torque about the hinges and no "
                         f"meaningful largest load; give a direction with an x or z component, "
                         f"e.g. (0, 0, -1).")
    model = _engine_here(settings)[0]
    x_axis, z_axis = map_grid(step_m, site=site, wrist_rad=settings.wrist_rad, x_m=x_m, z_m=z_m,
                              model=model)
    return _compute(settings, x_axis, z_axis, executor=executor, workers=workers, out=out,
                    chunk_cells=chunk_cells, resume=resume, progress=progress,
                    what=f"maps.{settings.kind}_map")


def effort_map(load_N: float, step_m: float = 0.02, *, direction: Any = (0.0, 0.0, -1.0),
               site: str = "hand_end", wrist_rad: Any = (0.0,), x_m: Any = None, z_m: Any = None,
               objective: Any = "F02", bounds: Any = "paper",
               balanced: Sequence[str] = ("elbow", "wrist"), variant: Any = "anatomical",
               centre_of_mass: Any = "midpoint", executor: Executor | None = None,
               workers: int | None = None, out: str | os.PathLike | None = None,
               chunk_cells: int = DEFAULT_CHUNK_CELLS, resume: bool = True,
               progress: bool | None = None):
    """The effort map: per cell, holding ``load_N`` N along ``direction`` at the site, the
    objective value, largest and mean activation and the posture of least objective value.

    Arguments as :func:`strength_map`, plus ``load_N`` (N, finite, >= 0). Raises as it does.
    """
    if isinstance(load_N, bool) or not isinstance(load_N, (int, float, np.integer, np.floating)) \
            or not math.isfinite(load_N) or load_N < 0:
        raise ValueError(f"Load {load_N!r} N is not a finite non-negative number; give it in "
                         f"newtons (2 kg is 19.6 N).")
    settings = _settings("effort", site=site, direction=direction, load_N=load_N,
                         wrist_rad=wrist_rad, objective=objective, bounds=bounds,
                         balanced=balanced, variant=variant, centre_of_mass=centre_of_mass)
    model = _engine_here(settings)[0]
    x_axis, z_axis = map_grid(step_m, site=site, wrist_rad=settings.wrist_rad, x_m=x_m, z_m=z_m,
                              model=model)
    return _compute(settings, x_axis, z_axis, executor=executor, workers=workers, out=out,
                    chunk_cells=chunk_cells, resume=resume, progress=progress,
                    what=f"maps.{settings.kind}_map")


def write_map(ds, path: str | os.PathLike) -> Path:
    """Write the map as netCDF (SciPy's netCDF3 writer), to a temporary name then renamed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        ds.to_netcdf(tmp, engine="scipy")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def read_map(path: str | os.PathLike):
    """A map written by :func:`write_map`, loaded into memory."""
    import xarray as xr  # noqa: PLC0415

    with xr.open_dataset(path, engine="scipy") as ds:
        return ds.load()
