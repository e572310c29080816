"""The loads along one direction that the muscles can hold: an interval, both ends exact.

With ``A`` (J, K) moment arms, ``b`` (J,) the torque the muscles must supply without the load
and ``u`` (J,) the torque they must supply per unit of load, the load ``s`` can be held when

    A F = b + s u   for some   lower <= F <= upper.

The set of such ``s`` is convex (the image of a box under a linear map, cut by a line): an
interval ``[s_min, s_max]`` of the real line, possibly empty or unbounded. Loads are magnitudes,
``s >= 0``, so the holdable loads are ``[max(s_min, 0), s_max]``. ``s_min > 0`` happens: a
posture that cannot be held without the load (gravity alone pulls the arm beyond what the
muscles hold) may be held when the load pushes back, from some load up to another (the arm held
out sideways, pushed up at the hand). Every load inside solves; every load outside does not.

:func:`load_interval` answers it with two linear programmes (HiGHS through SciPy's
``linprog``): ``max s`` and ``min s`` subject to the above, ``s`` free. Its ends are moved
inside by a relative ``LOAD_INTERVAL_MARGIN`` so that they can be held despite the LP's
tolerances. It is the per-posture LP engine: the studies and the solve ask
:func:`limbsim.sharing.largest_load.largest_loads`, which gives the same interval for N postures (in
closed form up to 3 balanced joints, by this LP otherwise); only it and the force-sharing
layer's certificate of a failed solve (:mod:`limbsim.sharing`) call this directly.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import scipy.optimize

__all__ = ["LOAD_INTERVAL_MARGIN", "LoadInterval", "load_interval", "shrink_interval"]

LOAD_INTERVAL_MARGIN = 1e-9
"""Relative margin taken off each end of the LP's interval, towards its inside: the LP's optima
sit on the boundary of the feasible set, and HiGHS may overshoot it by its feasibility
tolerance (1e-7 on rows of order 10 N·m)."""

_HIGHS_INFEASIBLE, _HIGHS_UNBOUNDED = 2, 3  # scipy.optimize.linprog statuses


@dataclasses.dataclass(frozen=True)
class LoadInterval:
    """The loads ``s >= 0`` along one direction that can be held: ``lowest <= s <= highest``.

    Attributes:
        lowest: the smallest holdable load [units of the load, e.g. N], ``>= 0``; 0 when the
            posture can be held without the load.
        highest: the largest holdable load, ``>= lowest``; ``inf`` when the load's torque lies
            in what the muscles can always add (or ``u = 0``).
        highest_dual: (J,) HiGHS's multipliers of the equilibrium rows at the largest load
            (``d s_max / d b``, the rate at which the largest load changes per N·m more that a
            joint must supply); None when ``highest`` is infinite or the direction is zero.
    """

    lowest: float
    highest: float
    highest_dual: np.ndarray | None = None

    def __contains__(self, load: float) -> bool:
        return self.lowest <= load <= self.highest


def shrink_interval(low: Any, high: Any) -> tuple[Any, Any]:
    """``(lowest, highest)`` of the loads ``s >= 0`` in the LP's ``[low, high]`` (``low <=
    high``, ``high >= 0``), each end moved inside by ``LOAD_INTERVAL_MARGIN`` (relative); an
    interval thinner than the margins becomes its midpoint. Floats or arrays of the same
    shape (elementwise; NaN stays NaN)."""
    low = np.maximum(np.asarray(low, dtype=float), 0.0)
    high = np.asarray(high, dtype=float)
    lowest = np.where(low > 0.0, low * (1.0 + LOAD_INTERVAL_MARGIN), low)
    with np.errstate(invalid="ignore"):
        highest = np.where(np.isfinite(high), high * (1.0 - LOAD_INTERVAL_MARGIN), high)
        crossed = lowest > highest
    middle = 0.5 * (low + high)
    lowest, highest = np.where(crossed, middle, lowest), np.where(crossed, middle, highest)
    if lowest.ndim == 0:
        return float(lowest), float(highest)
    return lowest, highest


def load_interval(moment_arms_m: Any, fixed_torque_Nm: Any, torque_per_unit_load_Nm: Any,
                  lower_N: Any, upper_N: Any) -> LoadInterval | None:
    """The loads ``s >= 0`` along ``u`` that can be held (see the module docstring).

    Args:
        moment_arms_m: (J, K) moment arms [m], positive = flexion.
        fixed_torque_Nm: (J,) torque the muscles must supply without the load [N·m].
        torque_per_unit_load_Nm: (J,) torque the muscles must supply per unit of load ``u``.
        lower_N, upper_N: (K,) force bounds [N], ``lower <= upper``.

    Returns:
        The interval, or None when no load ``s >= 0`` along ``u`` can be held (not even none).

    Raises:
        ValueError: shapes that do not match, non-finite entries, ``lower > upper``, or an LP
            that HiGHS fails on (its status and message are given).
    """
    arms = np.asarray(moment_arms_m, dtype=float)
    if arms.ndim != 2:
        raise ValueError(f"moment_arms_m must have shape (J, K); got shape {arms.shape}.")
    j, k = arms.shape
    fixed = np.asarray(fixed_torque_Nm, dtype=float)
    unit_load = np.asarray(torque_per_unit_load_Nm, dtype=float)
    lower = np.asarray(lower_N, dtype=float)
    upper = np.asarray(upper_N, dtype=float)
    for name, value, shape in (("fixed_torque_Nm", fixed, (j,)),
                               ("torque_per_unit_load_Nm", unit_load, (j,)),
                               ("lower_N", lower, (k,)), ("upper_N", upper, (k,))):
        if value.shape != shape:
            raise ValueError(f"{name} must have shape {shape}; got {value.shape}.")
    for name, value in (("moment_arms_m", arms), ("fixed_torque_Nm", fixed),
                        ("torque_per_unit_load_Nm", unit_load), ("lower_N", lower),
                        ("upper_N", upper)):
        if not np.all(np.isfinite(value)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(value))[0])
            raise ValueError(f"{name} has a non-finite entry at {bad}: {value[bad]!r}.")
    if np.any(lower > upper):
        m = int(np.flatnonzero(lower > upper)[0])
        raise ValueError(f"lower_N must not exceed upper_N; muscle #{m} has {lower[m]} > "
                         f"{upper[m]} N.")
    # Column scale: F / max(|bounds|, 1 N) keeps the LP's coefficients of order 10.
    scale = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)
    box = [(lo / c, up / c) for lo, up, c in zip(lower, upper, scale)]
    if not np.any(unit_load):  # the load adds nothing: all loads or none
        lp = scipy.optimize.linprog(np.zeros(k), A_eq=arms * scale, b_eq=fixed, bounds=box,
                                    method="highs")
        if lp.status == _HIGHS_INFEASIBLE:
            return None
        _check(lp)
        return LoadInterval(0.0, math.inf)
    a_eq = np.hstack([arms * scale, -unit_load[:, None]])
    box.append((None, None))  # s free: the interval on the whole line, then cut at s = 0
    ends = []
    duals = None
    for sense in (-1.0, 1.0):  # max s, then min s
        cost = np.zeros(k + 1)
        cost[-1] = sense
        lp = scipy.optimize.linprog(cost, A_eq=a_eq, b_eq=fixed, bounds=box, method="highs")
        if lp.status == _HIGHS_INFEASIBLE:
            return None
        if lp.status == _HIGHS_UNBOUNDED:
            ends.append(-sense * math.inf)
            continue
        _check(lp)
        ends.append(float(lp.x[-1]))
        if sense < 0:
            duals = -np.asarray(lp.eqlin.marginals, dtype=float)  # of max s = -min(-s)
        if sense < 0 and ends[0] < 0.0:
            return None  # only loads in the opposite direction can be held
    high, low = ends
    lowest, highest = shrink_interval(low, high)
    return LoadInterval(lowest, highest, duals if math.isfinite(highest) else None)


def _check(lp: scipy.optimize.OptimizeResult) -> None:
    if lp.status != 0:
        raise ValueError(f"The load-interval LP failed (HiGHS status {lp.status}: "
                         f"{lp.message}).")
