"""The active-set polish of force sharing: an interior-point optimum refined to round-off.

An interior-point solver (Clarabel) stops within its tolerances of the optimum: forces to
~1e-5..1e-8 relative, muscles whose optimum is a bound ~1e-3..1 N off it, multipliers
approximate. For the smooth objectives :func:`polish` guesses the active set from that point
(which muscles sit at a bound), solves the KKT system of the free muscles by Newton's method,
corrects the active set until the point is within bounds with multipliers of the right sign,
and returns it only when it verifies: the problem is convex, so such a point is the global
optimum. :class:`limbsim.sharing.ForceSharingProblem` keeps the solver's point otherwise. Units
and signs as in :mod:`limbsim.sharing`, which owns them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

# The formulation and the posture are limbsim.sharing's (Formulation, _Posture): sharing imports
# this module, so they are typed Any here and read by attribute.
Formulation = _Posture = Any

__all__ = ["POLISH_MAX_ROUNDS", "POLISH_MAX_STEPS", "polish"]

POLISH_MAX_STEPS = 30
"""Newton steps per active set. They converge quadratically (one step for the quadratic
objectives), in 2-4 steps from an interior-point solution otherwise; but a muscle freed from its
lower bound starts next to it, where Σσ³'s curvature ``6 F / PCSA³`` vanishes, and the steps
then halve its distance to the optimum for up to ~15 steps before quadratic convergence sets in
(seen at gravity-only loads, where Σσ³ of 8 steps left ~1 posture in 150 unpolished and up to
4e-4 above the optimum). A converged set stops early, so the limit costs nothing otherwise."""

POLISH_MAX_ROUNDS = 6
"""Active-set corrections the polish may make (a free muscle crossing its bound is fixed there,
a fixed muscle whose multiplier has the wrong sign is freed) before it gives up."""

_POLISH_STATIONARITY_TOL = 1e-9
# Relative stationarity the polished point must reach (Newton gets ~1e-15); above it the
# polish is rejected and the interior-point solution kept.
_POLISH_SIGN_TOL = 1e-8
# Relative tolerance on the sign of the multiplier of a muscle held at a bound: a weakly active
# bound (multiplier ~0) may come out at -1e-12 either way.
_POLISH_BOUND_TOL = 1e-12  # in units of Fmax: a free muscle beyond its bound by more is fixed there
_POLISH_START_INSIDE = 1e-6  # in units of Fmax: where a flat free muscle starts (see polish)


def polish(
    setup: Formulation,
    posture: _Posture,
    forces: np.ndarray,
    dual: np.ndarray,
    lower_dual: np.ndarray,
    upper_dual: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Refines an interior-point optimum by Newton's method on its active set.

    The first guess holds a muscle at a bound when its bound multiplier (relative to the gradient
    scale) exceeds its slack (in units of Fmax): at an interior-point solution one of the two is
    far below the other unless the bound is nearly degenerate. Newton steps on the
    equality-constrained KKT system of the free muscles then converge to round-off, and the
    active set is corrected (primal-dual active-set method) until the point is within bounds and
    every held muscle's multiplier has the right sign. The problem is convex, so a point that
    passes these checks (feasible, stationary, multipliers of the right sign, complementary by
    construction) is a global optimum.

    Where the interior point has not separated the multipliers of muscles that leave their
    bounds by a hair from those of the held ones, the first guess is wrong; further guesses are
    then tried in turn (see :func:`_polish_guesses`), each verified the same way. Returns None
    if none verifies within ``POLISH_MAX_ROUNDS``, or if the result is not stationary or leaves a
    larger equilibrium residual than the input; the caller then keeps the interior-point
    solution.

    Returns:
        ``(forces_N, dual_Nm, lower_bound_dual, upper_bound_dual)`` in SI units, or None.
    """
    fmax, scale = setup.fmax, setup.scale
    x = forces / fmax
    gradient = setup.gradient(forces, posture) * fmax / scale
    arms = posture.moment_arms * fmax  # N·m per unit of x = F / Fmax
    size = max(float(np.max(np.abs(gradient))), float(np.max(np.abs(arms.T @ (dual / scale)))))
    if not size > 0.0:
        return None
    lower_rel = lower_dual * fmax / scale / size  # multipliers relative to the gradient scale
    upper_rel = upper_dual * fmax / scale / size
    for at_lower, at_upper in _polish_guesses(posture, fmax, x, lower_rel, upper_rel):
        fixed = posture.lower >= posture.upper  # held at F_PE (no active force): never freed
        at_lower, at_upper = at_lower | fixed, at_upper & ~fixed
        polished = _polish_active_set(setup, posture, forces, at_lower, at_upper, size)
        if polished is not None:
            return polished
    return None


def _polish_guesses(posture: _Posture, fmax: np.ndarray, x: np.ndarray, lower_rel: np.ndarray,
                    upper_rel: np.ndarray):
    """The active sets ``(at_lower, at_upper)`` (K,) bools that :func:`polish` starts from, in
    turn, each other than the ones before and with free muscles whose moment arms span the
    joints (else the Newton system is singular).

    1. A muscle is held when its relative multiplier exceeds its slack (in units of Fmax).
    2. At tiny torques the slacks are as small as the multipliers: the slacks measured against
       the posture's largest slack instead.
    3. From the first guess, held muscles freed one by one until the free ones span the joints:
       each time the one that adds a direction, first among those that, moving off their
       bound, supply the torque still missing with the others held at their bounds, then by
       least evidence (relative multiplier over slack). Seen needed at the edge of what can be
       held (the feasible set a sliver: a slack of 1e-6 Fmax with a multiplier still at 1e-3 of
       the gradient, or every muscle of one joint looking held) and at torques near zero (every
       force within the solver's absolute tolerances of 0, ~1e-4 Fmax).
    """
    lower, upper = posture.lower / fmax, posture.upper / fmax
    arms = posture.moment_arms * fmax
    n_joints = arms.shape[0]
    fixed = posture.lower >= posture.upper  # held at F_PE: never freed
    tried: list[tuple[np.ndarray, np.ndarray]] = []

    def rank(free: np.ndarray) -> int:
        return int(np.linalg.matrix_rank(arms[:, free])) if np.any(free) else 0

    def fresh(at_lower: np.ndarray, at_upper: np.ndarray) -> bool:
        if rank(~(at_lower | at_upper)) < n_joints:
            return False
        if any(np.array_equal(a, at_lower) and np.array_equal(b, at_upper) for a, b in tried):
            return False
        tried.append((at_lower, at_upper))
        return True

    first_lower = lower_rel > x - lower
    first_upper = (upper_rel > upper - x) & ~first_lower
    if fresh(first_lower, first_upper):
        yield first_lower.copy(), first_upper.copy()
    room = max(float(np.max(np.minimum(x - lower, upper - x))), np.finfo(float).tiny)
    at_lower = lower_rel > (x - lower) / room
    at_upper = (upper_rel > (upper - x) / room) & ~at_lower
    if fresh(at_lower, at_upper):
        yield at_lower.copy(), at_upper.copy()
    held = (first_lower | first_upper) & ~fixed
    slack = np.where(first_lower, x - lower, upper - x)
    held_rel = np.where(first_lower, lower_rel, upper_rel)
    with np.errstate(divide="ignore", invalid="ignore"):
        evidence = np.where(slack > 0.0, held_rel / slack, np.inf)
    pinned = np.where(first_lower, lower, np.where(first_upper, upper, x))
    missing = posture.torque - arms @ pinned  # N·m, with the held muscles at their bounds
    supplies = np.where(first_lower, 1.0, -1.0) * (arms.T @ missing) > 0.0
    order = np.lexsort((evidence, ~supplies))  # supplying first, then least evidence
    free = ~(first_lower | first_upper)
    spanned = rank(free)
    for k in order:
        if spanned >= n_joints:
            break
        if not (held[k] and np.isfinite(evidence[k])):
            continue
        trial = free.copy()
        trial[k] = True
        if rank(trial) > spanned:
            free, spanned = trial, spanned + 1
    at_lower, at_upper = first_lower & ~free, first_upper & ~free
    if fresh(at_lower, at_upper):
        yield at_lower.copy(), at_upper.copy()


def _polish_active_set(
    setup: Formulation,
    posture: _Posture,
    forces: np.ndarray,
    at_lower: np.ndarray,
    at_upper: np.ndarray,
    size: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`polish` from one active set (``at_lower``, ``at_upper``: (K,) bools, changed in
    place); ``size`` is the gradient scale the multipliers are measured against."""
    fmax, scale = setup.fmax, setup.scale
    arms = posture.moment_arms * fmax  # N·m per unit of x = F / Fmax
    lower, upper = posture.lower / fmax, posture.upper / fmax
    n_joints = arms.shape[0]
    x = forces / fmax
    fixed = posture.lower >= posture.upper
    for _ in range(POLISH_MAX_ROUNDS):
        free = ~(at_lower | at_upper)
        n_free = int(np.count_nonzero(free))
        if n_free < n_joints:
            return None
        x = np.where(at_lower, lower, np.where(at_upper, upper, np.clip(x, lower, upper)))
        # A free muscle where the objective has no curvature (Σσ³ at F = 0, a muscle just freed
        # from its lower bound) would make the Newton system singular: start it a little inside.
        flat = free & (setup.hessian_diagonal(fmax * x, posture) <= 0.0)
        x[flat] = np.minimum(x[flat] + _POLISH_START_INSIDE, upper[flat])
        y = None
        for _ in range(POLISH_MAX_STEPS):
            current = fmax * x
            gradient = setup.gradient(current, posture) * fmax / scale
            curvature = setup.hessian_diagonal(current, posture) * fmax**2 / scale
            free_arms = arms[:, free]
            system = np.block(
                [[np.diag(curvature[free]), -free_arms.T], [free_arms, np.zeros((n_joints, n_joints))]]
            )
            rhs = np.concatenate([-gradient[free], posture.torque - arms @ x])
            try:
                step = np.linalg.solve(system, rhs)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(step)):
                return None
            x[free] += step[:n_free]
            y = step[n_free:]
            if np.max(np.abs(step[:n_free])) <= 4 * np.finfo(float).eps:
                break
        below = free & (x < lower - _POLISH_BOUND_TOL)
        above = free & (x > upper + _POLISH_BOUND_TOL)
        if np.any(below | above):
            at_lower |= below
            at_upper |= above
            continue
        x = np.clip(x, lower, upper)
        reduced = setup.gradient(fmax * x, posture) * fmax / scale - arms.T @ y
        wrong = (at_lower & (reduced < -_POLISH_SIGN_TOL * size)) | (at_upper & (reduced > _POLISH_SIGN_TOL * size))
        wrong &= ~fixed  # lower = upper: a multiplier of either sign
        if np.any(wrong):
            at_lower &= ~wrong
            at_upper &= ~wrong
            continue
        break
    else:
        return None
    polished = fmax * x
    if np.any(np.abs(reduced[free]) > _POLISH_STATIONARITY_TOL * size):
        return None
    if np.max(np.abs(arms @ x - posture.torque)) > np.max(np.abs(arms @ (forces / fmax) - posture.torque)) + 1e-12:
        return None
    lower_dual = np.where(at_lower, np.maximum(reduced, 0.0), 0.0) * scale / fmax
    upper_dual = np.where(at_upper | fixed, np.maximum(-reduced, 0.0), 0.0) * scale / fmax
    return polished, y * scale, lower_dual, upper_dual
