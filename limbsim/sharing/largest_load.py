"""The holdable loads of N postures: the one entry every study uses (:func:`largest_loads`).

For each posture it answers the linear programmes

    max s  and  min s   subject to   A F = b + s u,   lower <= F <= upper,

(``A`` (J, K) moment arms, ``b`` the torque the muscles must supply without the load, ``u`` the
torque per unit of load): the holdable loads are ``[max(s_min, 0), s_max]``. The solve (one
posture and a batch, for the largest load of a load that cannot be held), the maps' strength,
the Monte Carlo (the paper's arm and any model), the sensitivities and the task's largest joint
torques all call :func:`largest_loads`; :func:`limbsim.sharing.load_interval.load_interval` is its
per-posture LP engine (HiGHS), which only this module and the force-sharing layer's own
certificate of a failed solve (:mod:`limbsim.sharing`, below this module) call.

The torques the muscles can supply, ``{A F : lower <= F <= upper}``, are a *zonotope* ``Z``:
the sum of the K segments ``[lower_k, upper_k] a_k`` (``a_k`` the k-th column of ``A``). For
J <= 3 balanced joints its facets are known in closed form -- each facet normal is orthogonal to
J - 1 of the columns (for J = 2 the normal of one column, for J = 3 the cross product of two;
:func:`candidate_normals`) -- and its support function is ``h(d) = sum_k max(lower_k a_k.d,
upper_k a_k.d)``. So, with the slack ``h(d) - d.b`` of each facet normal d,

    b + s u in Z   iff   s (d.u) <= h(d) - d.b for every facet normal d,
    s_max = min over d with d.u > 0 of (h(d) - d.b) / (d.u),
    s_min = max over d with d.u < 0 of (h(d) - d.b) / (d.u)

(``s_min`` is ``s_max`` of ``-u``, negated: the normals come in pairs ``±d``), which this module
evaluates for N postures with numpy: no solver, no iteration, the same numbers as the LPs
(tested against ``load_interval`` to 1e-9 relative; ~1e-15 seen on the paper's arm). The normal
``d*`` that attains ``s_max``, scaled to ``y = d* / (d*.u)``, is the LP's dual: ``ds_max/db =
-y``, and ``ds_max/d upper_k = max(a_k.y, 0)``, ``ds_max/d lower_k = min(a_k.y, 0)``,
``ds_max/da_k = F*_k y`` (:mod:`limbsim.studies.sensitivity` uses it). A posture of more than 3
balanced joints, or whose moment arms do not span the J joints (a degenerate zonotope, e.g.
every muscle crossing one joint only, parallel columns), is answered by the LP, with HiGHS's
dual. Both ends are moved inside by the LP's own relative margin
(:data:`~limbsim.sharing.load_interval.LOAD_INTERVAL_MARGIN`), so that every load between them can be
held, as ``load_interval`` promises.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import numpy as np

from limbsim.arrays import frozen_float_array
from limbsim.sharing.load_interval import LoadInterval, load_interval, shrink_interval
from limbsim.sharing import INFEASIBILITY_TOL_NM

__all__ = ["candidate_normals", "checked_load", "LargestLoads", "largest_loads"]

_MAX_CLOSED_FORM_JOINTS = 3  # beyond, the facets are not enumerated: one LP per posture
_CHUNK_ENTRIES = 4_000_000  # (postures x normals x muscles) floats per numpy step: ~32 MB
_TIE_RTOL = 1e-9  # two facets within this of the minimum: the optimum is at a vertex


@dataclasses.dataclass(frozen=True, eq=False)
class LargestLoads:
    """Holdable loads of N postures: ``lowest <= s <= load`` (read-only arrays).

    Attributes:
        load: (N,) the largest load scale ``s_max`` [units of the load, e.g. N]; ``inf`` when
            the load's torque can always be balanced (``u = 0``, or along a direction the
            muscles can add without bound); NaN when no load ``s >= 0`` along ``u`` can be held,
            not even zero.
        lowest: (N,) the smallest load scale that can be held, ``max(s_min, 0)``: 0 where the
            posture can be held without the load (``holdable``); NaN where ``load`` is.
        dual: (N, J) ``y = d*/(d*.u)`` at ``s_max``: ``ds_max/db = -y`` [units of load per
            N·m] (HiGHS's multipliers, negated, on the rows answered by the LP); NaN where
            ``load`` is not finite.
        limit_share: (N, J) each joint's share of the limit, ``y_j u_j / (y.u)`` (sums to 1):
            the part of the largest load's fall per unit of load that joint j takes; NaN where
            ``dual`` is, or ``y.u = 0``.
        unique: (N,) the dual is unique, so ``load`` is differentiable in the data: the facet
            attaining ``s_max`` is unique (False at a vertex of the zonotope), or, on an LP
            row, the moment arms span the J joints and HiGHS gave a finite dual (a vertex is
            not detected there); False where ``load`` is not finite.
        holdable: (N,) the posture can be held without the load (``b`` in the zonotope).
        by_lp: (N,) the row was answered by the LP (more than 3 joints, or degenerate arms).
        failed: (N,) HiGHS failed on the row's LP: its loads are unknown (NaN), not absent.
    """

    load: np.ndarray
    dual: np.ndarray
    unique: np.ndarray
    holdable: np.ndarray
    by_lp: np.ndarray
    lowest: np.ndarray
    limit_share: np.ndarray
    failed: np.ndarray

    def __post_init__(self) -> None:
        for name in ("load", "dual", "lowest", "limit_share"):
            object.__setattr__(self, name, frozen_float_array(getattr(self, name)))
        for name in ("unique", "holdable", "by_lp", "failed"):
            value = np.array(getattr(self, name), dtype=bool)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def interval(self, i: int) -> LoadInterval | None:
        """Row ``i`` as :func:`~limbsim.sharing.load_interval.load_interval` returns it: the interval,
        or None when no load ``s >= 0`` can be held (not even none).

        Raises:
            ValueError: HiGHS failed on row ``i`` (``failed``): its loads are unknown.
        """
        if self.failed[i]:
            raise ValueError(f"The load-interval LP of posture #{i} failed (HiGHS); its holdable "
                             f"loads are unknown.")
        if math.isnan(self.load[i]):
            return None
        dual = self.dual[i]
        return LoadInterval(float(self.lowest[i]), float(self.load[i]),
                            -np.array(dual) if np.all(np.isfinite(dual)) else None)


def candidate_normals(arms: np.ndarray) -> np.ndarray:
    """(n, C, J) candidate facet normals of the zonotopes of n postures' (n, J, K) moment arms,
    J <= 3: unit vectors orthogonal to J - 1 columns, in pairs ``±d`` (zero rows where
    undefined). :mod:`limbsim.capability.zonotope` deduplicates them into facets."""
    n, j, k = arms.shape
    if j == 1:
        d = np.ones((n, 1, 1))
    elif j == 2:
        d = np.stack([arms[:, 1, :], -arms[:, 0, :]], axis=-1)  # (n, K, 2): a_k rotated by -90°
    else:
        pairs = np.array(list(itertools.combinations(range(k), 2)))
        d = np.cross(arms[:, :, pairs[:, 0]].transpose(0, 2, 1),
                     arms[:, :, pairs[:, 1]].transpose(0, 2, 1))  # (n, P, 3)
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    scale = np.max(norm, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.where(norm > 1e-12 * scale, d / norm, 0.0)
    return np.concatenate([d, -d], axis=1)


def _chunk(arms, fixed, unit, lower, upper):
    n = arms.shape[0]
    d = candidate_normals(arms)  # (n, C, J)
    proj = np.einsum("njk,ncj->nck", arms, d)  # a_k . d
    support = np.sum(np.maximum(lower[:, None, :] * proj, upper[:, None, :] * proj), axis=-1)
    defined = np.any(d != 0.0, axis=-1)
    slack = np.where(defined, support - np.einsum("nj,ncj->nc", fixed, d), np.inf)
    holdable = np.min(slack, axis=1) >= -INFEASIBILITY_TOL_NM
    along = np.einsum("nj,ncj->nc", unit, d)
    u_norm = np.linalg.norm(unit, axis=-1)
    tiny = 1e-12 * np.maximum(u_norm, 1e-300)[:, None]
    rises = defined & (along > tiny)
    falls = defined & (along < -tiny)
    flat = defined & ~rises & ~falls  # no load moves these: their slack must hold at any load
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(rises, slack / np.where(rises, along, 1.0), np.inf)
        floor = np.where(falls, slack / np.where(falls, along, 1.0), -np.inf)
        # the same ends with the slacks widened by the tolerance that decides holdability
        ratio_tol = np.where(rises, (slack + INFEASIBILITY_TOL_NM) / np.where(rises, along, 1.0),
                             np.inf)
        floor_tol = np.where(falls, (slack + INFEASIBILITY_TOL_NM) / np.where(falls, along, 1.0),
                             -np.inf)
    best = np.argmin(ratio, axis=1)
    rows = np.arange(n)
    high = ratio[rows, best]
    low = np.max(floor, axis=1)
    nonempty = (np.all(~flat | (slack >= -INFEASIBILITY_TOL_NM), axis=1)
                & (np.max(floor_tol, axis=1) <= np.min(ratio_tol, axis=1))
                & (np.min(ratio_tol, axis=1) >= 0.0))
    # within the tolerance, an interval whose ends cross is the point between them
    crossed = nonempty & (low > high)
    low[crossed] = high[crossed] = 0.5 * (low[crossed] + high[crossed])
    high = np.where(nonempty, np.maximum(high, 0.0), np.nan)  # s >= 0: loads are magnitudes
    d_best = d[rows, best]
    with np.errstate(invalid="ignore", divide="ignore"):
        dual = d_best / along[rows, best][:, None]
        ties = ratio <= high[:, None] * (1 + _TIE_RTOL) + 1e-12
        apart = np.linalg.norm(d - d_best[:, None, :], axis=-1) > 1e-9
    unique = ~np.any(ties & apart, axis=1) & np.isfinite(high)
    dual[~np.isfinite(high)] = np.nan
    lowest = np.where(nonempty, np.clip(low, 0.0, np.maximum(high, 0.0)), np.nan)
    return high, lowest, dual, unique, holdable


def largest_loads(moment_arms_m: Any, fixed_torque_Nm: Any, torque_per_unit_load_Nm: Any,
                  lower_N: Any, upper_N: Any) -> LargestLoads:
    """Holdable loads of N postures; row i equals ``load_interval`` of row i.

    Args:
        moment_arms_m: (N, J, K) moment arms [m], J >= 1 balanced joints (closed form up to 3,
            one LP per posture beyond).
        fixed_torque_Nm: (N, J) torque the muscles must supply without the load [N·m].
        torque_per_unit_load_Nm: (N, J) torque the muscles must supply per unit of load.
        lower_N, upper_N: (N, K) force bounds [N], lower <= upper ((K,): the same for every
            posture).

    Returns:
        The loads, their duals and flags (:class:`LargestLoads`): a posture along whose load
        direction no load can be held is NaN, not an exception, and so is one whose LP HiGHS
        failed on (``failed``): one posture does not stop the others.

    Raises:
        ValueError: wrong shapes, non-finite entries, lower > upper.
    """
    arms = np.asarray(moment_arms_m, dtype=float)
    if arms.ndim != 3 or arms.shape[1] < 1:
        raise ValueError(f"moment_arms_m must have shape (N, J, K) with J >= 1 balanced joints; "
                         f"got shape {arms.shape}.")
    n, j, k = arms.shape
    arrays = {}
    for name, value, shape in (("fixed_torque_Nm", fixed_torque_Nm, (n, j)),
                               ("torque_per_unit_load_Nm", torque_per_unit_load_Nm, (n, j)),
                               ("lower_N", lower_N, (n, k)), ("upper_N", upper_N, (n, k))):
        a = np.broadcast_to(np.asarray(value, dtype=float), shape) if np.ndim(value) < 2 \
            else np.asarray(value, dtype=float)
        if a.shape != shape:
            raise ValueError(f"{name} must have shape {shape}; got {a.shape}.")
        arrays[name] = a
    fixed, unit = arrays["fixed_torque_Nm"], arrays["torque_per_unit_load_Nm"]
    lower, upper = arrays["lower_N"], arrays["upper_N"]
    for name, a in (("moment_arms_m", arms), ("fixed_torque_Nm", fixed),
                    ("torque_per_unit_load_Nm", unit), ("lower_N", lower), ("upper_N", upper)):
        if not np.all(np.isfinite(a)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
            raise ValueError(f"{name} has a non-finite entry at {bad}: {a[bad]!r}.")
    if np.any(lower > upper):
        bad = tuple(int(i) for i in np.argwhere(lower > upper)[0])
        raise ValueError(f"lower_N must not exceed upper_N; at {bad} {lower[bad]} > "
                         f"{upper[bad]} N.")
    load = np.full(n, math.nan)
    lowest = np.full(n, math.nan)
    dual = np.full((n, j), math.nan)
    unique = np.zeros(n, dtype=bool)
    holdable = np.zeros(n, dtype=bool)
    spans = np.linalg.matrix_rank(arms) == j if k >= j else np.zeros(n, dtype=bool)
    by_lp = ~spans | (j > _MAX_CLOSED_FORM_JOINTS)
    if j <= _MAX_CLOSED_FORM_JOINTS:
        n_normals = 2 * (1 if j == 1 else k if j == 2 else k * (k - 1) // 2)
        step = max(1, _CHUNK_ENTRIES // (n_normals * k))
        for a in range(0, n, step):
            sl = slice(a, min(a + step, n))
            load[sl], lowest[sl], dual[sl], unique[sl], holdable[sl] = _chunk(
                arms[sl], fixed[sl], unit[sl], lower[sl], upper[sl])
        lowest, load = shrink_interval(lowest, load)  # the LP's own margins, inside both ends
    failed = np.zeros(n, dtype=bool)
    for i in np.flatnonzero(by_lp):
        try:
            interval = load_interval(arms[i], fixed[i], unit[i], lower[i], upper[i])
        except ValueError:  # HiGHS failed: unknown
            interval, failed[i] = None, True
        load[i], lowest[i] = ((math.nan, math.nan) if interval is None
                              else (interval.highest, interval.lowest))
        holdable[i] = interval is not None and interval.lowest == 0.0
        finite = (interval is not None and interval.highest_dual is not None
                  and math.isfinite(interval.highest))
        dual[i] = -np.asarray(interval.highest_dual, dtype=float) if finite else math.nan
        unique[i] = finite and bool(spans[i])  # degenerate arms: the dual is not unique
    weight = dual * unit
    total = np.sum(weight, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total[:, None] != 0.0, weight / total[:, None], math.nan)
    return LargestLoads(load=load, dual=dual, unique=unique, holdable=holdable, by_lp=by_lp,
                        lowest=lowest, limit_share=share, failed=failed)


def checked_load(load_N: Any, load_direction: Any) -> tuple[float, np.ndarray]:
    """The load's magnitude (N, finite, >= 0) and unit direction (3,), or a ValueError naming
    the value (shared by the Monte Carlo and the sensitivities)."""
    load = float(load_N)
    if not (math.isfinite(load) and load >= 0):
        raise ValueError(f"load_N must be a finite load >= 0 N; got {load_N!r}.")
    direction = np.array(load_direction, dtype=float)
    norm = float(np.linalg.norm(direction)) if direction.shape == (3,) else 0.0
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError(f"load_direction must be a finite non-zero (x, y, z) vector; got "
                         f"{np.asarray(load_direction).tolist()}.")
    return load, direction / norm
