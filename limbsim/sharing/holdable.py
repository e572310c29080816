"""The loads a posture can hold: the deficit LP of a load that cannot be held, the largest load
(:func:`max_load_scale`), the proof by linear algebra that a load is inside the holdable
interval, and the sentences that report it (the interval itself is
:func:`limbsim.sharing.load_interval.load_interval`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.optimize

from limbsim.sharing.load_interval import LOAD_INTERVAL_MARGIN, LoadInterval, load_interval
from limbsim.sharing.inputs import _finite_array

__all__ = ["INFEASIBILITY_TOL_NM", "max_load_scale", "holds_load_either_side", "holds_more_load",
           "interval_sentence", "outside", "INTERVAL_SENTENCES"]

INFEASIBILITY_TOL_NM = 1e-6
"""N·m; a load is declared unholdable when, at the force within bounds that minimises the L1
equilibrium violation, some joint still lacks more than this. HiGHS's feasibility tolerance
(1e-7 on rows of order 10 N·m) is far below it, and no physiological question turns on a
micro-newton-metre."""

_LOAD_SCALE_SHRINK = LOAD_INTERVAL_MARGIN
# Relative margin taken off each end of the LP's holdable interval, towards its inside.


def _rounded_down(value: float, digits: int) -> str:
    """``value`` to ``digits`` significant digits, rounded toward zero: a largest load as
    printed is then one that can be held."""
    if not (math.isfinite(value) and value > 0.0):
        return f"{value:.{digits}g}"
    step = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return f"{math.floor(value / step) * step:.{digits}g}"


def _rounded_up(value: float, digits: int) -> str:
    """``value`` to ``digits`` significant digits, rounded away from zero: a smallest load as
    printed is then one that can be held."""
    if not (math.isfinite(value) and value > 0.0):
        return f"{value:.{digits}g}"
    step = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return f"{math.ceil(value / step) * step:.{digits}g}"


INTERVAL_SENTENCES = (" The largest load that can be held is",
                      " The loads that can be held along this direction are",
                      " Even without the load the posture cannot be held")
"""How each sentence of :func:`interval_sentence` begins (to find it in a message)."""


def interval_sentence(interval: LoadInterval | None, load: float) -> str:
    """The sentence a message of an unholdable load ends with: the holdable loads along its
    direction (six digits, rounded inwards so that a printed end can be held), or that none
    can be held."""
    if interval is None:
        return (INTERVAL_SENTENCES[2] + ", nor with any load along this direction.")
    if interval.lowest <= 0.0:
        return (f"{INTERVAL_SENTENCES[0]} {_rounded_down(interval.highest, 6)} N (asked: "
                f"{load:.6g} N).")
    upper = ("up" if not math.isfinite(interval.highest)
             else f"to {_rounded_down(interval.highest, 6)} N")
    return (f"{INTERVAL_SENTENCES[1]} {_rounded_up(interval.lowest, 6)} N {upper} (asked: "
            f"{load:.6g} N); without the load the posture cannot be held.")


def outside(interval: LoadInterval | None, load: float) -> bool:
    """True when ``load`` is not in ``interval`` (None: no load is), beyond round-off of the
    interval recomputed from another load (``_LOAD_ROUNDOFF``)."""
    if interval is None:
        return True
    return (load > interval.highest * (1.0 + _LOAD_ROUNDOFF)
            or load < interval.lowest * (1.0 - _LOAD_ROUNDOFF))


_LOAD_ROUNDOFF = 1e-12
# Relative: the largest load recomputed from another load along the same direction differs by
# round-off (~1e-14 seen, from fixed = tau - load * direction); a load counts as beyond it only
# above this, so that the reported largest load itself is never called unholdable.

_LOAD_HEADROOM = 1e-6
# Relative extra load that forces must be able to take on and give up, within their bounds, for
# Formulation.outside_holdable_loads to skip the load LP (the reported ends are 1e-9 inside the
# LP's, so a load that passes is far inside them).


def holds_load_either_side(moment_arms_m: np.ndarray, torque_Nm: np.ndarray,
                           direction_Nm: np.ndarray, forces_N: np.ndarray, lower_N: np.ndarray,
                           upper_N: np.ndarray, extra_N: np.ndarray) -> np.ndarray:
    """:func:`holds_more_load` with ``+extra_N`` and with ``-extra_N``: a proof, by linear
    algebra, that the load is inside the holdable interval by at least ``extra_N`` from both
    ends. Shapes as there."""
    return (holds_more_load(moment_arms_m, torque_Nm, direction_Nm, forces_N, lower_N, upper_N,
                            extra_N)
            & holds_more_load(moment_arms_m, torque_Nm, direction_Nm, forces_N, lower_N,
                              upper_N, -np.asarray(extra_N)))


def holds_more_load(moment_arms_m: np.ndarray, torque_Nm: np.ndarray, direction_Nm: np.ndarray,
                    forces_N: np.ndarray, lower_N: np.ndarray, upper_N: np.ndarray,
                    extra_N: np.ndarray) -> np.ndarray:
    """Whether forces that hold a torque can be corrected, within their bounds, to hold
    ``extra_N`` more load along ``direction_Nm`` exactly (a proof, by linear algebra, that the
    load is below the largest holdable one by at least ``extra_N``; with ``extra_N < 0``, above
    the smallest by at least ``-extra_N``).

    The correction is the weighted least-norm ``dF`` with ``A dF = tau + extra u - A F`` and
    weights ``min(F - lower, upper - F)`` (a muscle at a bound does not move); it is accepted
    when ``F + dF`` is within the bounds and balances the torque to 1e-12 of the muscles'
    capacity. Arrays may carry leading batch axes: (..., J, K), (..., J), (..., J), (..., K),
    (..., K), (..., K), (...,); returns (...,) bools.
    """
    room = np.maximum(np.minimum(forces_N - lower_N, upper_N - forces_N), 0.0)
    weight = room**2
    target = torque_Nm + extra_N[..., None] * direction_Nm
    need = target - np.einsum("...jk,...k->...j", moment_arms_m, forces_N)
    normal = np.einsum("...jk,...k,...ik->...ji", moment_arms_m, weight, moment_arms_m)
    j = normal.shape[-1]
    ridge = 1e-15 * np.trace(normal, axis1=-2, axis2=-1) + 1e-300  # never singular; checked below
    normal = normal + ridge[..., None, None] * np.eye(j)
    multiplier = np.linalg.solve(normal, need[..., None])[..., 0]
    moved = forces_N + weight * np.einsum("...jk,...j->...k", moment_arms_m, multiplier)
    capacity = np.max(np.einsum("...jk,...k->...j", np.abs(moment_arms_m),
                                np.maximum(np.abs(lower_N), np.abs(upper_N))), axis=-1)
    miss = np.max(np.abs(np.einsum("...jk,...k->...j", moment_arms_m, moved) - target), axis=-1)
    with np.errstate(invalid="ignore"):
        return ((miss <= 1e-12 * np.maximum(capacity, 1.0)) & np.all(moved >= lower_N, axis=-1)
                & np.all(moved <= upper_N, axis=-1))


# --------------------------------------------------------------------------- linear programmes


def _min_l1_deficit(
    moment_arms: np.ndarray, torque: np.ndarray, lower: np.ndarray, upper: np.ndarray, fmax: np.ndarray
) -> np.ndarray | None:
    """(J,) tau - A F at the F within bounds minimising sum |A F - tau|, or None if HiGHS fails."""
    j, k = moment_arms.shape
    scaled = moment_arms * fmax  # N·m per unit of F / Fmax: entries of order 10, well scaled
    # Unknowns [x (K), p (J), n (J)] with A_s x + p - n = tau, p, n >= 0; deficit = p - n.
    a_eq = np.hstack([scaled, np.eye(j), -np.eye(j)])
    cost = np.concatenate([np.zeros(k), np.ones(2 * j)])
    box = [(lo / f, up / f) for lo, up, f in zip(lower, upper, fmax)] + [(0.0, None)] * (2 * j)
    lp = scipy.optimize.linprog(cost, A_eq=a_eq, b_eq=torque, bounds=box, method="highs")
    if lp.status != 0:
        return None
    deficit = lp.x[k : k + j] - lp.x[k + j :]
    deficit[np.abs(deficit) < INFEASIBILITY_TOL_NM] = 0.0
    return deficit


def max_load_scale(
    moment_arms_m: Any,
    fixed_torque_Nm: Any,
    torque_per_unit_load_Nm: Any,
    lower_N: Any,
    upper_N: Any,
    *,
    joint_names: Sequence[str] | None = None,
) -> float:
    """Largest load scale ``s`` such that every load in ``[0, s]`` can be held.

    The upper end of :func:`~limbsim.sharing.load_interval.load_interval` (the LP ``max s`` subject to
    ``A F = fixed + s u``, ``lower <= F <= upper``; SciPy ``linprog``, HiGHS) for a posture that
    can be held without the load. When ``u`` is the joint torque of a 1 N load, ``s`` is the
    largest load in newtons along that direction. Because the feasible set of ``s`` is an
    interval, ``s`` feasible and ``0`` feasible imply every load in between is. The value is
    reduced by a relative ``1e-9`` so that it lies inside the feasible set despite the LP's
    tolerances. For a posture that needs the load to be held, use ``load_interval``.

    The caller who solved with ``tau = fixed + s0 u`` passes ``fixed = tau - s0 u``.

    Args:
        moment_arms_m: (J, K) moment arms [m], positive = flexion.
        fixed_torque_Nm: (J,) torque the muscles must supply without the load (e.g. gravity)
            [N·m].
        torque_per_unit_load_Nm: (J,) torque the muscles must supply per unit of load ``u``
            [N·m per unit, e.g. per N].
        lower_N: (K,) lower force bounds [N].
        upper_N: (K,) upper force bounds [N], ``>= lower_N``.
        joint_names: optional (J,) names for error messages.

    Returns:
        The largest ``s >= 0`` [units of the load]; ``math.inf`` when the load adds torque that the
        muscles can always balance (e.g. ``u = 0``).

    Raises:
        ValueError: bad shapes, non-finite values, ``lower > upper``, or the posture cannot be held
            even at ``s = 0`` (the message names the joint deficits); no load can then be held.
    """
    moment_arms = np.array(moment_arms_m, dtype=float)
    if moment_arms.ndim != 2:
        raise ValueError(f"moment_arms_m must have shape (J, K); got shape {moment_arms.shape}.")
    j, k = moment_arms.shape
    moment_arms = _finite_array(moment_arms, "moment_arms_m", (j, k), "J x K, metres")
    fixed = _finite_array(fixed_torque_Nm, "fixed_torque_Nm", (j,), "one torque per joint [N·m]")
    direction = _finite_array(torque_per_unit_load_Nm, "torque_per_unit_load_Nm", (j,), "torque per unit load per joint")
    lower = _finite_array(lower_N, "lower_N", (k,), "lower force bound per muscle [N]")
    upper = _finite_array(upper_N, "upper_N", (k,), "upper force bound per muscle [N]")
    joints = tuple(joint_names) if joint_names is not None else tuple(f"#{i}" for i in range(j))
    if len(joints) != j:
        raise ValueError(f"joint_names must have {j} names (one per row of moment_arms_m); got {len(joints)}.")
    if np.any(lower > upper):
        m = int(np.flatnonzero(lower > upper)[0])
        raise ValueError(f"lower_N must not exceed upper_N; muscle #{m} has {lower[m]} > {upper[m]} N.")
    # Column scale: F / max(|bounds|, 1 N) keeps the LP's coefficients of order 10.
    unit = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)
    deficit = _min_l1_deficit(moment_arms, fixed, lower, upper, unit)
    if deficit is None or np.max(np.abs(deficit)) > INFEASIBILITY_TOL_NM:
        described = (
            "; ".join(f"joint {joints[i]!r} lacks {abs(d):.4g} N·m" for i, d in enumerate(deficit) if d != 0.0)
            if deficit is not None
            else "the feasibility LP failed"
        )
        raise ValueError(
            f"Even at zero load the fixed torque cannot be supplied ({described}), so no load "
            "s >= 0 can be held; check the posture or relax the bounds."
        )
    interval = load_interval(moment_arms, fixed, direction, lower, upper)
    # zero is holdable (to INFEASIBILITY_TOL_NM), so the interval's upper end is the answer;
    # an interval that misses 0 by less than that tolerance ends at 0 in effect
    return 0.0 if interval is None else interval.highest
