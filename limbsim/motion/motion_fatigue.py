"""3CC-r fatigue over a solved motion: residual capacity over time, per muscle or per joint.

:func:`motion_fatigue` runs the 3CC-r model (:func:`limbsim.endurance.simulate_load_series`)
on a :class:`~limbsim.motion.static_optimisation.MotionSolution`, one history per column,
from rest (every unit resting) at the motion's first frame. The target load of a frame is
held from that frame to the next (zero-order hold; the last frame's ends the series):

* ``per="muscle"``: the target load of muscle ``k`` is its activation ``a_k`` (the usual 3CC-r
  reading of the activation as the fraction of maximum effort);
* ``per="joint"``: the target load of balanced coordinate ``j`` is ``|tau_j| / T_j``, with
  ``tau_j`` the torque the muscles supply (``id_torque - reserve_torque``) and ``T_j`` the
  largest torque they can give about ``j`` in that direction **while holding the other
  balanced coordinates at theirs**, within the frame's force bounds ``passive + a_min F_a <=
  F <= passive + F_a`` (:func:`limbsim.studies.task.largest_joint_torques`, a row per joint and
  frame): the %MVC of :mod:`limbsim.studies.task`, frame by frame. A model whose coordinates are coupled
  by joint equalities is refused here (the solution does not carry the coupling).

Parameters ``F``, ``R``, ``r`` by body region (:data:`limbsim.endurance.THREE_COMPARTMENT_
PARAMETERS`): a joint takes its name's region (:func:`limbsim.studies.task.joint_region`: shoulder,
elbow, else the pooled ``general`` set, with a note); a muscle takes the region of the balanced
coordinate about which its mean ``|moment arm|`` over the solved frames is largest.
``regions={name: region}`` overrides either. A target of exactly 0 is a rest (``r`` applies);
a region without a published ``r`` (the shoulder, the trunk) needs ``rest_multipliers=
{region: r}`` when its column rests, else that column is not computed (NaN, with a note).

A frame that is not solved (its status is not OPTIMAL: activation NaN) has no target load:
each history stops at the first such frame (capacity NaN from the next frame on, a note
names the frame); the frames before it are kept.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from limbsim import endurance
from limbsim.arrays import frozen_float_array
from limbsim.sharing import Status
from limbsim.studies.task import joint_region, largest_joint_torques

__all__ = ["MotionFatigue", "motion_fatigue"]

PER = ("muscle", "joint")
EQUILIBRIUM_TOL_NM = 1e-6  # N·m: sum r F + reserve - tau recomputed from the stored arrays
RATIO_ROUND_OFF = 1e-6  # |tau| / T above 1 by less than this is the LP's tolerance: read as 1


@dataclasses.dataclass(frozen=True, eq=False)
class MotionFatigue:
    """The 3CC-r over a motion; shapes in ``N`` frames and ``M`` columns (muscles or joints).

    Attributes:
        per: ``"muscle"`` or ``"joint"``.
        names: (M,) the muscles or the balanced coordinates.
        time_s: (N,) the motion's frame times [s].
        target_load_fraction: (N, M) the target load held from each frame on (fraction of
            MVC); NaN where not known (a frame not solved).
        residual_capacity: (N, M) ``1 - M_F`` (fraction of MVC); NaN where not computed.
        first_failure_s: (M,) the first time the capacity fell below the target [s]; NaN if
            never (or not computed).
        regions: (M,) the body region whose parameters each column takes.
        parameters: (M,) the :class:`~limbsim.endurance.ThreeCompartmentParameters` used
            (``source`` says where their values come from).
        computed: (M,) the column's history was integrated (at least in part).
        notes: sentences on what was assumed or left out.
    """

    per: str
    names: tuple[str, ...]
    time_s: np.ndarray
    target_load_fraction: np.ndarray
    residual_capacity: np.ndarray
    first_failure_s: np.ndarray
    regions: tuple[str, ...]
    parameters: tuple[endurance.ThreeCompartmentParameters, ...]
    computed: np.ndarray
    notes: tuple[str, ...]

    @property
    def success(self) -> bool:
        """Every column computed over every frame."""
        return bool(self.computed.all() and np.isfinite(self.residual_capacity).all())

    def to_dataset(self) -> Any:
        """An ``xarray.Dataset`` over ``(time, muscle)`` or ``(time, joint)``:
        ``residual_capacity``, ``target_load``, ``first_failure``, ``region``; each column's
        parameters as ``F``, ``R``, ``r`` (NaN: none) and their ``parameter_source``."""
        import xarray as xr

        dim = self.per
        r = [math.nan if p.rest_multiplier is None else p.rest_multiplier for p in self.parameters]
        data = {
            "residual_capacity": (("time", dim), self.residual_capacity,
                                  {"units": "1", "long_name": "3CC-r residual capacity 1 - M_F"}),
            "target_load": (("time", dim), self.target_load_fraction,
                            {"units": "1", "long_name": "target load held from the frame on"}),
            "first_failure": ((dim,), self.first_failure_s,
                              {"units": "s", "long_name": "capacity first below target"}),
            "region": ((dim,), np.array(self.regions)),
            "F": ((dim,), np.array([p.fatigue_rate_per_s for p in self.parameters]),
                  {"units": "1/s"}),
            "R": ((dim,), np.array([p.recovery_rate_per_s for p in self.parameters]),
                  {"units": "1/s"}),
            "r": ((dim,), np.array(r), {"units": "1", "long_name": "rest multiplier"}),
            "parameter_source": ((dim,), np.array([p.source for p in self.parameters],
                                                  dtype=object)),
        }
        return xr.Dataset(data, coords={"time": ("time", self.time_s, {"units": "s"}),
                                        dim: list(self.names)},
                          attrs={"model": "3CC-r", "notes": "\n".join(self.notes)})


def motion_fatigue(solution: Any, *, per: str = "muscle",
                   regions: Mapping[str, str] | None = None,
                   rest_multipliers: Mapping[str, float] | None = None) -> MotionFatigue:
    """The 3CC-r residual capacity over a solved motion, per muscle or per balanced joint.

    Args:
        solution: ``limbsim.solve_motion(model, motion, ...)``.
        per: ``"muscle"`` (target = activation) or ``"joint"`` (target = %MVC of the frame).
        regions: ``{muscle or joint: region}`` overriding the regions chosen (module docstring).
        rest_multipliers: ``{region: r}`` for regions without a published ``r``, used only
            where a column rests (target exactly 0).

    Returns:
        :class:`MotionFatigue`.

    Raises:
        ValueError: ``per`` is neither, a region is unknown, the motion has fewer than two
            frames, or (``per="joint"``) the coordinates are coupled.
    """
    if per not in PER:
        raise ValueError(f"per must be 'muscle' or 'joint'; got {per!r}.")
    time_s = np.asarray(solution.time, dtype=float)
    if time_s.size < 2:
        raise ValueError(f"The motion has {time_s.size} frame(s); fatigue over time needs at "
                         f"least two.")
    solved = np.array([s is Status.OPTIMAL for s in solution.status], dtype=bool)
    rows = [solution.coordinates.index(b) for b in solution.balanced]
    arms = np.asarray(solution.moment_arm_m)[:, rows, :]  # (N, J, K)
    notes: list[str] = []
    if per == "muscle":
        names = tuple(solution.muscles)
        target = np.where(solved[:, None], np.asarray(solution.activation, dtype=float), np.nan)
        reach = np.nanmean(np.where(solved[:, None, None], np.abs(arms), np.nan), axis=0) if (
            solved.any()) else np.zeros(arms.shape[1:])
        crossed = [solution.balanced[int(np.argmax(reach[:, k]))] for k in range(len(names))]
        chosen = [_region(n, c, regions) for n, c in zip(names, crossed)]
    else:
        names = tuple(solution.balanced)
        target = _joint_targets(solution, solved, rows, arms)
        chosen = [_region(n, n, regions) for n in names]
    for name, region in zip(names, chosen):
        if region == "general" and not (regions and name in regions):
            notes.append(f"{name}: no region-specific 3CC-r parameters; the pooled ('general') "
                         f"ones are used (regions= to choose).")
    unsolved = np.flatnonzero(~solved)
    stop = int(unsolved[0]) if unsolved.size else time_s.size  # first frame without a target
    if unsolved.size:
        notes.append(f"frame {stop} (t = {time_s[stop]:.6g} s) is not solved "
                     f"({solution.status[stop].name}); the fatigue is computed up to it only "
                     f"({unsolved.size} frame(s) not solved in all).")
    n, m = target.shape
    capacity = np.full((n, m), np.nan)
    failure = np.full(m, np.nan)
    computed = np.zeros(m, dtype=bool)
    params_used = []
    for c in range(m):
        params = endurance.THREE_COMPARTMENT_PARAMETERS[chosen[c]]
        column = target[:stop, c]
        rests = bool((column[:-1] == 0.0).any()) if stop > 1 else False
        if rests and params.rest_multiplier is None:
            chosen_r = (rest_multipliers or {}).get(chosen[c])
            if chosen_r is None:
                notes.append(f"{names[c]}: rests (target 0) but the {chosen[c]!r} parameters "
                             f"have no published rest multiplier r; not computed (choose one: "
                             f"rest_multipliers={{{chosen[c]!r}: 15.0}}).")
                params_used.append(params)
                continue
            params = params.with_rest_multiplier(float(chosen_r), source="chosen by the user")
        params_used.append(params)
        computed[c] = True
        capacity[0, c] = 1.0  # rested at the first frame
        if stop < 2:
            continue
        history = endurance.simulate_load_series(time_s[:stop], column, params)
        k = history.time_s.size
        capacity[:k, c] = history.residual_capacity
        if history.first_failure_s is not None:
            failure[c] = history.first_failure_s
        if not history.success:
            notes.append(f"{names[c]}: the 3CC-r integration stopped: {history.message}")
    return MotionFatigue(
        per=per, names=names, time_s=frozen_float_array(time_s),
        target_load_fraction=frozen_float_array(target), residual_capacity=frozen_float_array(
            capacity), first_failure_s=frozen_float_array(failure), regions=tuple(chosen),
        parameters=tuple(params_used), computed=computed, notes=tuple(notes))


def _region(name: str, coordinate: str, regions: Mapping[str, str] | None) -> str:
    if regions and name in regions:
        region = regions[name]
        if region not in endurance.THREE_COMPARTMENT_PARAMETERS:
            raise ValueError(f"Unknown region {region!r} for {name!r}; choose one of "
                             f"{', '.join(endurance.THREE_COMPARTMENT_PARAMETERS)}.")
        return region
    return joint_region(coordinate)


def _joint_targets(solution: Any, solved: np.ndarray, rows: list[int],
                   arms: np.ndarray) -> np.ndarray:
    """(N, J) ``|tau_j| / T_j`` per frame (NaN where the frame is not solved)."""
    tau = (np.asarray(solution.id_torque) - np.asarray(solution.reserve_torque))[:, rows]
    force = np.asarray(solution.force_N)
    per_activation = np.asarray(solution.force_per_activation_N)
    passive = np.asarray(solution.passive_force_N)
    lower = passive + solution.settings.min_activation * per_activation
    upper = passive + per_activation
    out = np.full(tau.shape, np.nan)
    for f in np.flatnonzero(solved):
        gap = np.abs(arms[f] @ force[f] - tau[f])
        if gap.max() > EQUILIBRIUM_TOL_NM:
            raise ValueError(
                f"Frame {f}: the stored moment arms and forces miss the balanced coordinates' "
                f"torques by {gap.max():.3g} N·m: the model couples coordinates (joint "
                f"equalities), which the solution does not carry. Use per='muscle'.")
        held, _ = largest_joint_torques(arms[f], tau[f], lower[f], upper[f])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(tau[f] == 0.0, 0.0, np.abs(tau[f]) / held)
        over = ratio > 1.0 + RATIO_ROUND_OFF
        if over.any():  # cannot happen at a solved frame but for the LP's tolerance
            raise RuntimeError(f"Frame {f}: |tau| / T = {ratio[over]} > 1 at a solved frame.")
        out[f] = np.minimum(ratio, 1.0)
    return out
