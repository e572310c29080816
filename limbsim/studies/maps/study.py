"""Ergonomic maps of the reach workspace: strength, effort, endurance, capability and joint load over a grid of hand positions.

This docstring describes the paper arm's strength and effort maps, solved in batches here.
Maps of another model (``model=``: its grid plane, moved coordinates and damped least squares
per cell, :mod:`limbsim.studies.maps.ik`) and the kinds beside strength and effort
(:func:`endurance_map`, :func:`capability_map`, :func:`joint_load_map`) are solved posture by
posture by :mod:`limbsim.studies.maps.cells`, whose docstring defines them; everything else below (the
grid, the Dataset, the chunks, parts and resume) holds for every map.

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
   can hold (:func:`limbsim.sharing.largest_load.largest_loads`, the upper end of the LP ``max s`` with
   ``A F = -gravity + s u``, ``F`` in its bounds); the cell keeps the **strongest** candidate.
   *Which joint limits it*: the LP's multipliers ``y`` of the balanced joints' equations give
   each joint's share ``y_j u_j / sum(y u)`` of the limit (``limit_share``) (they sum to one; a joint whose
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
dies, even by SIGKILL, and leave Ctrl-C to it (:mod:`limbsim.studies.own_pool`, shared with the
batches); as with any spawn pool, a script must make the call under
``if __name__ == "__main__":``, which is checked before a worker starts
(:class:`~limbsim.studies.own_pool.MainNotGuardedError` says so). A worker builds its model, IK and
solver once per process and per settings (:func:`_engine`, a cache keyed by the settings and the
thread: no worker initializer), so tasks need nothing but their arguments. With ``out=`` each
task writes its own part file ``<out>/<kind>.parts/part-<k>.parquet`` (pyarrow; written to a
temporary name and renamed, so a part file is whole or absent) and then its checksum file
``part-<k>.parquet.sha256`` (:mod:`limbsim.output.part_checksums`); a rerun with the same settings
skips the chunks whose part files match their checksums and this map's settings and cells, and
computes again, with a :class:`~limbsim.output.part_checksums.DamagedPartWarning` naming them, those
that do not (damaged on disk, edited, or cut short before their checksum). The assembled map
equals a one-process run with the same ``chunk_cells``, bit for bit (another chunk size batches
the postures differently: equal to round-off, ~1e-16 relative). ``out`` must be a folder every
worker can write (on a cluster, a shared file system). A grid of more than :data:`MAX_CELLS`
cells is refused before it is allocated. ``progress`` shows a tqdm bar of the chunks on stderr
(by default on a terminal). On Ctrl-C the pool is stopped (running chunks finish and are kept)
and the ``KeyboardInterrupt`` says how many chunks are done.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from tqdm import tqdm

from limbsim.studies.maps import parts as map_parts
from limbsim.sharing.largest_load import largest_loads
from limbsim.studies.maps.cells import solve_cells
from limbsim.studies.maps.dataset import (ACTIVATION as _ACTIVATION, FORCE as _FORCE, MapIncompleteError,
                                 Merger as _Merger, dataset, read_map, write_map)
from limbsim.studies.maps.ik import arm_candidates
from limbsim.studies.maps.settings import (MAP_KINDS, CellStatus, MapSettings, load_map_model,
                                           settings_of)
from limbsim.studies.own_pool import SigintIgnored, own_process_pool
import limbsim
from limbsim.ik import ArmIK
from limbsim.model import registry as model_registry
from limbsim.model.loading import load_model
from limbsim.model.model import Model
from limbsim.model.reference import model_fingerprint
from limbsim.names import checked_names
from limbsim.sharing import Bounds, Objective, Status
from limbsim.studies.maps.cells import posture_variable
from limbsim.studies.maps.ik import PlaneIK

__all__ = ["MAP_KINDS", "MAX_CELLS", "CellStatus", "MapIncompleteError", "MapInterrupted",
           "MapSettings", "capability_map", "effort_map", "endurance_map", "joint_load_map",
           "map_grid", "read_map", "settings_of", "strength_map", "write_map"]

DEFAULT_CHUNK_CELLS = 400

MAX_CELLS = 2_000_000
"""The most cells a map may have (a 2 cm grid of the default reach has about 4 000). The
calling process holds every cell's result (an effort map of the paper's 23 muscle strings:
about 0.5 kB a cell) besides the grid itself, so a larger grid is refused before anything is
allocated, naming the step that fits; raise it here for a machine with more memory."""

_BYTES_PER_CELL = 500  # an effort map: 2 x 23 strings + ~13 variables, mostly float64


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


def _settings(kind: str, *, site: str | None, direction: Any, load_N: float, wrist_rad: Any,
              objective: Any, bounds: Any, balanced: Sequence[str] | None, variant: Any,
              centre_of_mass: Any, model: Any = None, end_site: str | None = None,
              coordinates: Sequence[str] | None = None, posture: Any = None,
              plane_axis: Any = None, plane_offset_m: Any = None) -> MapSettings:
    if kind not in MAP_KINDS:
        raise ValueError(f"Unknown map kind {kind!r}; choose one of {', '.join(MAP_KINDS)}.")
    if site is not None and end_site is not None and site != end_site:
        raise ValueError(f"site={site!r} and end_site={end_site!r} name two end sites; give one.")
    site = end_site if end_site is not None else site
    wrist = np.atleast_1d(np.array(wrist_rad, dtype=float))
    if wrist.ndim != 1 or wrist.size == 0 or not np.all(np.isfinite(wrist)):
        raise ValueError(f"wrist_rad must be one or more finite angles (rad); got {wrist_rad!r}.")
    source, variant = _model_source(model, variant)
    common = dict(kind=kind, direction=_unit_direction(direction), load_N=float(load_N),
                  objective=Objective.parse(objective).value)
    if source == "":
        for name, value in (("coordinates", coordinates), ("posture", posture),
                            ("plane_axis", plane_axis), ("plane_offset_m", plane_offset_m)):
            if value is not None and not (name == "posture" and not value):
                raise ValueError(f"{name}= is for a map of another model; the paper's arm moves "
                                 f"its shoulder and elbow by its closed-form IK (wrist_rad= picks "
                                 f"the wrist).")
        # the model the map is of: its variant's and centre of mass's names, checked, and its joints
        arm = load_model(variant, centre_of_mass=centre_of_mass)
        if arm.package is None:
            raise ValueError(f"Maps are of the paper's arm; variant {variant!r} loads another "
                             f"model. Give 'anatomical' or 'paper', or model= for another model.")
        balanced = checked_names(("elbow", "wrist") if balanced is None else balanced,
                                 arm.joint_names)  # the one check of every entry point
        return MapSettings(site="hand_end" if site is None else str(site),
                           wrist_rad=tuple(float(w) for w in wrist),
                           bounds=Bounds.parse("paper" if bounds is None else bounds).value,
                           balanced=balanced, variant=arm.package.source,
                           centre_of_mass=arm.package.load_options["centre_of_mass"], **common)

    other = load_model(source)
    digest = model_fingerprint(other)
    if isinstance(model, Model) and model_fingerprint(model) != digest:
        raise ValueError(f"model= is not the model {source} loads (it was changed after loading, "
                         f"or loaded with sites=): a map loads its model again by name or path in "
                         f"every worker. Save the model as an MJCF file and give its path, or "
                         f"give model={source!r}.")
    if site is None:
        site = other.default_load_site
        if site is None:
            raise ValueError(f"{source} has no default load site; name the end site with "
                             f"end_site= (--end-site; model.site_names lists them).")
    held = _held_posture(other, posture)
    ik = PlaneIK(other, str(site), coordinates=coordinates, posture=dict(held),
                 plane_axis=plane_axis, plane_offset_m=plane_offset_m, name=source)
    balanced = checked_names(other.balanced if balanced is None else balanced,
                             other.coordinate_names)
    return MapSettings(site=str(site), bounds=Bounds.parse("physiological" if bounds is None
                                                           else bounds).value,
                       balanced=balanced, model=source, coordinates=ik.coordinates,
                       posture=held, plane_axis=tuple(float(v) for v in ik.axis),
                       plane_offset_m=ik.offset_m, model_sha256=digest, **common)


def _model_source(model: Any, variant: Any) -> tuple[str, Any]:
    """("" and the paper arm's variant) or (the source another model loads from, variant)."""

    if model is None:
        return "", variant
    if isinstance(model, Model) and model.package is not None:  # a model package's (the paper's arm)
        return "", model.package.source
    if isinstance(model, (str, os.PathLike)):
        text = os.fspath(model)
        found = model_registry.find_model(text)
        if found is not None and found.owner == "the paper's arm":
            return "", text
        return text, variant
    source = getattr(model, "source", None)
    if isinstance(source, str) and (model_registry.find_model(source) is not None
                                    or Path(source).is_file()):
        if getattr(model, "locked", ()):
            raise ValueError(f"The model has locked coordinates ({', '.join(model.locked)}); a map "
                             f"loads its model again by name in every worker: give model="
                             f"{source!r} and hold them with posture= instead.")
        return source, variant
    raise ValueError(f"model= {model!r} cannot be loaded again by the map's worker processes; give "
                     f"it as a registered name (e.g. 'myoarm') or the path of its MJCF file.")


def _held_posture(model: Any, posture: Any) -> tuple[tuple[str, float], ...]:
    """``posture=`` ({coordinate: value}, rad or m) checked against the model, sorted."""
    if posture is None:
        return ()
    if not hasattr(posture, "items"):
        raise ValueError(f"posture= must be a mapping {{coordinate: value}} (rad or m); got "
                         f"{posture!r}.")
    held = {}
    for name, value in posture.items():
        held[str(name)] = model.checked_value(str(name), float(value))  # unknown, out of range
    model.qpos(held)
    return tuple(sorted(held.items()))


# --------------------------------------------------------------------------- per process

@functools.lru_cache(maxsize=8)
def _engine(settings: MapSettings, thread: int):
    """(model, IK, PostureSolver) of the settings, built once per process and thread: the
    paper arm's :class:`~limbsim.ik.ArmIK`, or another model's :class:`~limbsim.studies.maps.ik.PlaneIK`."""
    del thread  # part of the key only: a PostureSolver is not thread-safe

    if settings.paper_arm:
        model = limbsim.load_model(settings.variant, centre_of_mass=settings.centre_of_mass)
        ik = ArmIK(model, settings.site)
    else:
        model = load_map_model(settings)  # checked against the digest the map was set up with
        ik = PlaneIK(model, settings.site, coordinates=settings.coordinates,
                     posture=dict(settings.posture), plane_axis=settings.plane_axis,
                     plane_offset_m=settings.plane_offset_m, name=settings.model)
    solver = limbsim.PostureSolver(model, objective=settings.objective, bounds=settings.bounds,
                                   balanced=settings.balanced, backend="fast")
    return model, ik, solver


def _engine_here(settings: MapSettings):
    return _engine(settings, threading.get_ident())


# --------------------------------------------------------------------------- the grid

def map_grid(step_m: float, *, site: str = "hand_end", wrist_rad: Any = (0.0,),
             x_m: Any = None, z_m: Any = None, model: Any = None, ik: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """The grid's coordinates (x (nx,), z (nz,), m): centred on the shoulder, ``step_m`` apart,
    as far as the site reaches; or the given ``x_m`` / ``z_m`` (each ``(low, high)``, m, the
    grid then runs from low in steps up to high). ``ik``: another model's
    :class:`~limbsim.studies.maps.ik.PlaneIK` (its centre and reach, in its grid's frame).

    Raises:
        ValueError: a step that is not a positive finite number or larger than the workspace
            (its diameter), bad ranges, a grid of more than :data:`MAX_CELLS` cells (the
            message names the step that fits).
    """

    if ik is None:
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
            f"{MAX_CELLS:,} (limbsim.studies.maps.study.MAX_CELLS: about {MAX_CELLS * _BYTES_PER_CELL / 1e9:.0f}"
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

def _solve_cells(settings: MapSettings, x: np.ndarray, z: np.ndarray) -> dict[str, np.ndarray]:
    """Every variable of the cells (x[i], z[i]) as flat arrays (see the module docstring)."""

    model, ik, solver = _engine_here(settings)
    if not settings.paper_arm or settings.kind not in ("strength", "effort"):
        return solve_cells(settings, model, ik, solver, x, z)  # posture by posture
    xz = np.column_stack([x, z])
    n = len(xz)
    q, ok, branch, miss = arm_candidates(ik, settings.wrist_rad, xz)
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
        found = largest_loads(st.moment_arms_m[:, rows], -st.gravity_torque_Nm[:, rows],
                              -st.load_torque_per_newton_Nm[:, rows], batch.sharing.lower_bound_N,
                              batch.sharing.upper_bound_N)
        largest, shares = found.load, found.limit_share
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


def _may_reach(ik: Any, settings: MapSettings, xz: np.ndarray) -> bool:
    """Whether some cell of ``xz`` may be reached: the paper arm's closed form says; for another
    model, a cell within its reach of the grid's centre (the IK decides per cell)."""
    if settings.paper_arm:
        return any(ik.solve_planar(xz, w)[1].any() for w in settings.wrist_rad)
    centre = np.asarray(ik.shoulder_m)[[0, 2]]
    return bool(np.any(np.linalg.norm(xz - centre, axis=1) <= ik.reach_m()[1]))


def _model_attrs(settings: MapSettings) -> tuple[dict[str, Any], tuple[str, str]]:
    """The Dataset's attributes of the model and its grid frame, and the axes' long names."""
    model, ik, _ = _engine_here(settings)
    choice = {"strength": "strongest candidate",
              "capability": "candidate of largest isotropic force"}.get(
        settings.kind, "candidate of least objective value among those holding the load")
    if settings.paper_arm:
        return ({"wrist_candidates_rad": np.array(settings.wrist_rad),
                 "variant": settings.variant, "centre_of_mass": settings.centre_of_mass,
                 "shoulder_m": np.array(ik.shoulder_m, dtype=float),
                 "posture_choice": choice + " (candidates: each wrist angle x elbow branch +1, "
                                            "-1, in range; ties: the first)"},
                ("site position, X ventral (world frame)", "site position, Z cranial (world frame)"))

    axis = np.round(ik.axis, 12).tolist()
    return ({"model": settings.model, "shoulder_m": np.array(ik.shoulder_m, dtype=float),
             "shoulder_world_m": np.array(ik.shoulder_world_m, dtype=float),
             "plane_axis": np.array(ik.axis), "plane_normal": np.array(ik.normal),
             "plane_offset_m": ik.offset_m, "moved_coordinates": " ".join(ik.coordinates),
             "posture_variables": " ".join(posture_variable(model, c) for c in ik.coordinates),
             "held_posture": json.dumps(dict(settings.posture)),
             "grid_frame": "x along plane_axis, y along plane_normal (site_y_m, shoulder_m[1]), "
                           "z world Z; a cell (x, z) is the world point x plane_axis + "
                           "plane_offset_m plane_normal + z Z",
             "posture_choice": "the damped-least-squares posture of the moved coordinates (one "
                               "candidate per cell; the others held)"},
            (f"site position along the grid's horizontal axis {axis} (world frame)",
             "site position, Z up (world frame)"))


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
        if _may_reach(ik, settings, xz):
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
    ds = dataset(settings, x_axis, z_axis, merger.result(len(starts)), *_model_attrs(settings))
    ds.attrs["compute_time_s"] = round(time.perf_counter() - started, 3)
    ds.attrs["chunks"] = len(starts)
    ds.attrs["chunks_resumed"] = len(done)
    return ds


# --------------------------------------------------------------------------- public API

def strength_map(step_m: float = 0.02, *, direction: Any = (0.0, 0.0, -1.0),
                 site: str | None = None, wrist_rad: Any = (0.0,), x_m: Any = None,
                 z_m: Any = None, objective: Any = "F02", bounds: Any = None,
                 balanced: Sequence[str] | None = None, variant: Any = "anatomical",
                 centre_of_mass: Any = "midpoint", model: Any = None,
                 end_site: str | None = None, coordinates: Sequence[str] | None = None,
                 posture: Any = None, plane_axis: Any = None, plane_offset_m: Any = None,
                 executor: Executor | None = None,
                 workers: int | None = None, out: str | os.PathLike | None = None,
                 chunk_cells: int = DEFAULT_CHUNK_CELLS, resume: bool = True,
                 progress: bool | None = None):
    """The strength map: per cell the largest load along ``direction`` the muscles can hold.

    Args:
        step_m: cell size, m.
        direction: (3,) load direction, world frame (normalised; default straight down).
        site, end_site: the end site placed on the grid (either name; default the paper arm's
            ``hand_end``, another model's default load site, e.g. myoArm's ``mc3_head_r``).
        wrist_rad: the paper arm: preferred wrist angle(s) tried per cell (rad); the strongest
            posture is kept.
        x_m, z_m: optional (low, high) extent of the grid, m (default: the reach around the
            shoulder).
        objective, bounds, balanced, variant, centre_of_mass: see :class:`MapSettings`. The
            objective does not change the strength (the LP has none) but the bounds and the
            balanced joints do. Defaults: bounds ``"paper"`` for the paper arm,
            ``"physiological"`` for another model; balanced: elbow and wrist for the paper arm,
            the model's own set otherwise.
        model: None or a loaded paper arm (the paper's arm; ``variant``), or another model by
            its registered name (``"myoarm"``), an MJCF path or a model loaded from one
            (:mod:`limbsim.studies.maps.ik`: the grid plane, damped least squares per cell).
        coordinates: another model: the coordinates the IK moves (default
            :data:`limbsim.studies.maps.ik.MOVED_COORDINATES`, myoArm's shoulder elevation plane,
            elevation and elbow flexion).
        posture: another model: ``{coordinate: value}`` (rad or m) held in every cell; the
            coordinates neither moved nor held stay at the model's default.
        plane_axis, plane_offset_m: another model: the grid's horizontal axis (world) and the
            plane's position along its normal (defaults: :mod:`limbsim.studies.maps.ik`).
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
            :data:`MAX_CELLS` cells, an unknown site or coordinate, a grid with no reachable
            cell, an out folder of other settings, ``workers`` with ``executor``.
        MapIncompleteError: chunks failed (their error named); the finished ones are kept.
        MainNotGuardedError: limbsim's own pool would start, but the call runs at the top level
            of a script outside ``if __name__ == "__main__":`` (a RuntimeError; see
            :mod:`limbsim.studies.own_pool`).
        MapInterrupted: Ctrl-C (a KeyboardInterrupt), saying how many chunks are done and kept.
    """
    return _map("strength", step_m, 0.0, **_options(locals()))


def effort_map(load_N: float, step_m: float = 0.02, *, direction: Any = (0.0, 0.0, -1.0),
               site: str | None = None, wrist_rad: Any = (0.0,), x_m: Any = None,
               z_m: Any = None, objective: Any = "F02", bounds: Any = None,
               balanced: Sequence[str] | None = None, variant: Any = "anatomical",
               centre_of_mass: Any = "midpoint", model: Any = None, end_site: str | None = None,
               coordinates: Sequence[str] | None = None, posture: Any = None,
               plane_axis: Any = None, plane_offset_m: Any = None,
               executor: Executor | None = None,
               workers: int | None = None, out: str | os.PathLike | None = None,
               chunk_cells: int = DEFAULT_CHUNK_CELLS, resume: bool = True,
               progress: bool | None = None):
    """The effort map: per cell, holding ``load_N`` N along ``direction`` at the site, the
    objective value, largest and mean activation and the posture of least objective value.

    Arguments as :func:`strength_map`, plus ``load_N`` (N, finite, >= 0). Raises as it does.
    """
    return _map("effort", step_m, load_N, **_options(locals()))


def endurance_map(load_N: float, step_m: float = 0.02, *, direction: Any = (0.0, 0.0, -1.0),
                  site: str | None = None, wrist_rad: Any = (0.0,), x_m: Any = None,
                  z_m: Any = None, objective: Any = "F02", bounds: Any = None,
                  balanced: Sequence[str] | None = None, variant: Any = "anatomical",
                  centre_of_mass: Any = "midpoint", model: Any = None,
                  end_site: str | None = None, coordinates: Sequence[str] | None = None,
                  posture: Any = None, plane_axis: Any = None, plane_offset_m: Any = None,
                  executor: Executor | None = None, workers: int | None = None,
                  out: str | os.PathLike | None = None, chunk_cells: int = DEFAULT_CHUNK_CELLS,
                  resume: bool = True, progress: bool | None = None):
    """The endurance map: per cell, holding ``load_N``, each balanced joint's %MVC and
    endurance time, the shortest (``endurance_time_s``) and the joint of largest %MVC
    (:mod:`limbsim.studies.maps.cells`). Arguments and errors as :func:`effort_map`."""
    return _map("endurance", step_m, load_N, **_options(locals()))


def capability_map(step_m: float = 0.02, *, site: str | None = None, wrist_rad: Any = (0.0,),
                   x_m: Any = None, z_m: Any = None, bounds: Any = None,
                   balanced: Sequence[str] | None = None, variant: Any = "anatomical",
                   centre_of_mass: Any = "midpoint", model: Any = None,
                   end_site: str | None = None, coordinates: Sequence[str] | None = None,
                   posture: Any = None, plane_axis: Any = None, plane_offset_m: Any = None,
                   executor: Executor | None = None, workers: int | None = None,
                   out: str | os.PathLike | None = None, chunk_cells: int = DEFAULT_CHUNK_CELLS,
                   resume: bool = True, progress: bool | None = None):
    """The capability map: per cell the force polytope of the unloaded posture
    (:func:`limbsim.capability.force_polytope`): its volume, the isotropic force, the weakest
    direction and the force along it. Arguments and errors as :func:`strength_map` (no load,
    no direction, no objective)."""
    return _map("capability", step_m, 0.0, **_options(locals()))


def joint_load_map(load_N: float, step_m: float = 0.02, *, direction: Any = (0.0, 0.0, -1.0),
                   site: str | None = None, wrist_rad: Any = (0.0,), x_m: Any = None,
                   z_m: Any = None, objective: Any = "F02", bounds: Any = None,
                   balanced: Sequence[str] | None = None, variant: Any = "anatomical",
                   centre_of_mass: Any = "midpoint", model: Any = None,
                   end_site: str | None = None, coordinates: Sequence[str] | None = None,
                   posture: Any = None, plane_axis: Any = None, plane_offset_m: Any = None,
                   executor: Executor | None = None, workers: int | None = None,
                   out: str | os.PathLike | None = None, chunk_cells: int = DEFAULT_CHUNK_CELLS,
                   resume: bool = True, progress: bool | None = None):
    """The joint-load map: per cell, holding ``load_N``, the joint reaction force at each
    connection of the end site's chain (:func:`limbsim.statics.joint_reactions.joint_reactions` of the
    solved muscle forces) and, for myoArm, the glenohumeral angle. Arguments and errors as
    :func:`effort_map`."""
    return _map("joint-load", step_m, load_N, **_options(locals()))


_RUN_OPTIONS = ("executor", "workers", "out", "chunk_cells", "resume", "progress")


def _options(given: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in given.items() if k not in ("step_m", "load_N")}


def _map(kind: str, step_m: Any, load_N: Any, *, x_m: Any = None, z_m: Any = None,
         **options: Any):
    if isinstance(load_N, bool) or not isinstance(load_N, (int, float, np.integer, np.floating)) \
            or not math.isfinite(load_N) or load_N < 0:
        raise ValueError(f"Load {load_N!r} N is not a finite non-negative number; give it in "
                         f"newtons (2 kg is 19.6 N).")
    run = {k: options.pop(k) for k in _RUN_OPTIONS}
    options.setdefault("direction", (0.0, 0.0, -1.0))
    options.setdefault("objective", "F02")
    settings = _settings(kind, load_N=load_N, **options)
    if kind == "strength" and settings.paper_arm and abs(settings.direction[0]) < 1e-12 \
            and abs(settings.direction[2]) < 1e-12:
        raise ValueError(f"Load direction {list(options['direction'])} lies along Y, across the "
                         f"arm's plane: the shoulder (and the paper variant's elbow and wrist) "
                         f"turn about Y and the anatomical elbow and wrist only a few degrees off "
                         f"it, so the load has no or almost no torque about the hinges and no "
                         f"meaningful largest load; give a direction with an x or z component, "
                         f"e.g. (0, 0, -1).")
    model, ik, _ = _engine_here(settings)
    x_axis, z_axis = map_grid(step_m, site=settings.site, wrist_rad=settings.wrist_rad, x_m=x_m,
                              z_m=z_m, model=model, ik=None if settings.paper_arm else ik)
    return _compute(settings, x_axis, z_axis, **run, what=f"maps.{kind.replace('-', '_')}_map")
