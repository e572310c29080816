"""The loads a posture can hold, recomputed from its own statics when its solve failed.

:class:`limbsim.PostureSolver` calls this for a loaded posture (or each loaded row of a batch)
whose force sharing failed. The force-sharing layer recovers the torque without the load as
``tau - load * direction``, which loses its digits when the asked load is huge (1e14 N and
more): here gravity and the body moments come from a statics of the posture without the point
loads, and the direction from the point loads scaled to 1 N (:func:`unit_point_loads`), so the
answer does not depend on how much was asked. Only the point loads are scaled. The loads are
:func:`limbsim.sharing.largest_load.largest_loads` of those postures; a load outside the
holdable interval is INFEASIBLE whatever the solver said (a solver may fail outright on an
absurd load), and a holdable load keeps the solver's own status.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from limbsim.sharing import INTERVAL_SENTENCES, SharingBatch, SharingResult, Status, interval_sentence, outside
from limbsim.sharing.largest_load import LargestLoads, largest_loads
from limbsim.sharing.load_interval import LoadInterval
from limbsim.statics.batched import row_load
from limbsim.statics.mechanics import BodyMoment, PointLoad, Statics, StaticsSolver

__all__ = ["exact_largest_load", "exact_largest_loads", "largest_load_inputs", "unit_point_loads"]


def unit_point_loads(points: Sequence[PointLoad], total_N: float) -> list[PointLoad]:
    """The point loads scaled together to 1 N of total magnitude (the direction of the load
    whose largest holdable multiple is asked for)."""
    return [PointLoad(ld.site, tuple(np.asarray(ld.force_N, dtype=float) / total_N))
            for ld in points]


def largest_load_inputs(statics_solver: StaticsSolver, rows: Sequence[int], res: SharingResult,
                        joint_angles_rad: Any, points: Sequence[PointLoad],
                        moments: Sequence[BodyMoment],
                        total_N: float) -> tuple[np.ndarray, ...] | None:
    """(arms (J, K), torque without the point loads (J,), torque per newton of their total
    ``total_N`` (J,), lower (K,), upper (K,)) of one posture for :func:`largest_loads`, on the
    balanced joints' ``rows``; None when the result has no force bounds to hold them within."""
    if res.lower_bound_N is None or res.upper_bound_N is None:
        return None
    unloaded = statics_solver.compute(joint_angles_rad, moments)
    fixed, arms = unloaded.required_torque_Nm[rows], unloaded.moment_arms_m[rows]
    direction = -statics_solver.compute(
        joint_angles_rad, unit_point_loads(points, total_N)).load_torque_Nm[rows]
    return (np.asarray(arms, dtype=float), np.asarray(fixed, dtype=float),
            np.asarray(direction, dtype=float),
            np.asarray(res.lower_bound_N, dtype=float), np.asarray(res.upper_bound_N, dtype=float))


def exact_largest_load(statics_solver: StaticsSolver, rows: Sequence[int], res: SharingResult,
                       joint_angles_rad: Any, points: Sequence[PointLoad],
                       moments: Sequence[BodyMoment], total_N: float) -> SharingResult:
    """The failed result of one posture with the holdable loads computed from the posture itself
    (see the module's docstring); the result as it was when they cannot be computed."""
    inputs = largest_load_inputs(statics_solver, rows, res, joint_angles_rad, points, moments,
                                 total_N)
    if inputs is None:
        return res
    try:
        found = largest_loads(*(a[None] for a in inputs))
    except ValueError:  # inputs the LP refuses: the result stays as the solver left it
        return res
    return _with_found_loads(res, found, 0, total_N)


def exact_largest_loads(statics_solver: StaticsSolver, rows: Sequence[int], sb: SharingBatch,
                        bs: Statics, loads: list) -> SharingBatch:
    """The batch with each failed loaded row's largest holdable load and status as
    :func:`exact_largest_load` gives them for that posture alone: the failed rows' loads by one
    :func:`limbsim.sharing.largest_load.largest_loads`."""
    failed = np.flatnonzero(~sb.success & (bs.load_N > 0))
    if failed.size == 0:
        return sb
    kept, results, inputs = [], [], []
    for i in failed:
        i = int(i)
        items = [row_load(ld, i) for ld in loads]
        res = sb.result(i)
        row = largest_load_inputs(
            statics_solver, rows, res, bs.angles_rad[i],
            [ld for ld in items if isinstance(ld, PointLoad)],
            [ld for ld in items if not isinstance(ld, PointLoad)], float(bs.load_N[i]))
        # inputs the LP refuses (non-finite, crossed bounds): the row stays as it was
        if row is not None and all(np.all(np.isfinite(a)) for a in row) \
                and np.all(row[3] <= row[4]):
            kept.append(i)
            results.append(res)
            inputs.append(row)
    if not kept:
        return sb
    found = largest_loads(*(np.stack(column) for column in zip(*inputs)))
    codes = {st: np.int8(i) for i, st in enumerate(Status)}
    status, largest = sb.status_code.copy(), sb.max_load_scale.copy()
    smallest = sb.min_load_scale.copy()
    messages = dict(sb.messages)
    for r, (i, res) in enumerate(zip(kept, results)):
        res = _with_found_loads(res, found, r, float(bs.load_N[i]))
        status[i] = codes[res.status]
        largest[i] = math.nan if res.max_load_scale is None else res.max_load_scale
        smallest[i] = math.nan if res.min_load_scale is None else res.min_load_scale
        messages[i] = res.message
    return dataclasses.replace(sb, status_code=status, max_load_scale=largest,
                               min_load_scale=smallest, messages=messages)


def _with_found_loads(res: SharingResult, found: LargestLoads, row: int,
                      load_N: float) -> SharingResult:
    """:func:`_with_largest_load` with row ``row`` of ``found``; the result as it was where
    HiGHS failed on that row (the holdable loads are unknown)."""
    if found.failed[row]:
        return res
    return _with_largest_load(res, found.interval(row), load_N)


def _with_largest_load(res: SharingResult, interval: LoadInterval | None,
                       load_N: float) -> SharingResult:
    """A failed result with ``interval`` as its holdable loads (None: none) and the status it
    implies: INFEASIBLE when the load is outside it, else the result as it was (a numerical
    failure on a holdable load)."""
    beyond = outside(interval, load_N)
    if not beyond and res.status is not Status.INFEASIBLE:
        return res
    head = res.message
    for sentence in INTERVAL_SENTENCES:
        head = head.split(sentence)[0]
    if res.status is not Status.INFEASIBLE:
        head = (f"The load cannot be held: it is outside the holdable loads (the solver "
                f"stopped with {res.status.name}).")
    return dataclasses.replace(
        res, status=Status.INFEASIBLE, message=head + interval_sentence(interval, load_N),
        max_load_scale=None if interval is None else interval.highest,
        min_load_scale=None if interval is None else interval.lowest)
