"""Whether a point a solver calls optimal is the optimum: equilibrium and bounds
(:func:`_unverified_optimum`), the duality gap or the KKT residuals against ``OPTIMALITY_RTOL``
(:func:`_short_of_optimal`, :func:`_kkt_residual`); shared by the cvxpy and SLSQP methods."""

from __future__ import annotations

import numpy as np

from limbsim.sharing.formulation import (OPTIMALITY_ATOL, OPTIMALITY_RTOL, REFERENCE_ACTIVITY,
                                         Formulation, _Posture)
from limbsim.sharing.holdable import INFEASIBILITY_TOL_NM
from limbsim.sharing.objectives import Objective
from limbsim.sharing.result import KKTResidual


_ACCEPT_RESIDUAL_NM = INFEASIBILITY_TOL_NM
# N·m; a point a solver calls optimal must balance every joint at least this well (the same
# line that separates a holdable load from one that is not). Accepted optima sit at ~1e-14 N·m
# polished and below 1e-8 N·m raw.
_ACCEPT_BOUND_REL = 1e-6
# of Fmax; how far a force may leave its bounds in such a point (interior points stay within
# ~1e-8 of Fmax, polished ones within round-off).
_UNVERIFIED = "unverified"  # our status for a cvxpy 'optimal' whose point fails those checks


def _unverified_optimum(
    setup: Formulation, posture: _Posture, forces: np.ndarray
) -> str | None:
    """Why forces reported optimal are no solution (equilibrium or bounds missed), else None."""
    if not np.all(np.isfinite(forces)):
        return "some forces are not finite"
    residual = float(np.max(np.abs(posture.moment_arms @ forces - posture.torque)))
    excess = np.maximum(posture.lower - forces, forces - posture.upper) / setup.fmax
    flaws = []
    if residual > _ACCEPT_RESIDUAL_NM:
        flaws.append(f"its forces miss equilibrium by {residual:.3g} N·m")
    if float(np.max(excess)) > _ACCEPT_BOUND_REL:
        k = int(np.argmax(excess))
        flaws.append(
            f"the force of {setup.muscle_names[k]!r}, {forces[k]:.6g} N, is outside its bounds "
            f"[{posture.lower[k]:.6g}, {posture.upper[k]:.6g}] N"
        )
    return " and ".join(flaws) or None


def _short_of_optimal(
    setup: Formulation, posture: _Posture, forces: np.ndarray, dual: np.ndarray,
    lower_dual: np.ndarray, upper_dual: np.ndarray,
) -> str | None:
    """Why a point that solves the equilibrium within bounds is not optimal to
    ``OPTIMALITY_RTOL`` (its KKT conditions miss it), else None."""
    if setup.objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        kkt = _kkt_residual(setup, posture, forces, dual, lower_dual, upper_dual)
        worst = max(kkt.stationarity, kkt.dual_infeasibility, kkt.complementarity)
        if worst > OPTIMALITY_RTOL:
            return f"its KKT residual is {worst:.3g} (tolerance {OPTIMALITY_RTOL:g})"
        return None
    gap = setup.absolute_duality_gap(forces, dual, posture)
    if not setup.optimal_within(gap, setup.value(forces, posture)):
        return (f"its duality gap is {setup.duality_gap(forces, dual, posture):.3g} of the "
                f"objective (tolerance {OPTIMALITY_RTOL:g}, or {OPTIMALITY_ATOL:g} of its value "
                f"at {REFERENCE_ACTIVITY:.0%} of Fmax): it is not the optimum")
    return None


def _kkt_residual(setup: Formulation, posture: _Posture, forces: np.ndarray, dual: np.ndarray,
                  lam_lo: np.ndarray, lam_up: np.ndarray) -> KKTResidual:
    """The KKT residuals of :meth:`ForceSharingProblem.kkt_residual` for given multipliers."""
    lower, upper = posture.lower, posture.upper
    pushed = posture.moment_arms.T @ dual + lam_lo - lam_up
    primal = float(np.max(np.abs(posture.moment_arms @ forces - posture.torque)))
    violation = float(max(np.max(lower - forces), np.max(forces - upper), 0.0))
    if setup.objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        ratio = forces / setup.fmax
        nu = pushed * setup.fmax
        stationarity = float(max(abs(np.sum(nu) - 1.0), np.max(-nu), 0.0))
        per_newton = 1.0 / setup.fmax  # gradient scale of max(F / Fmax) per muscle
        epigraph = float(np.max(np.maximum(nu, 0.0) * (np.max(ratio) - ratio)))
    else:
        gradient = setup.gradient(forces, posture)
        scale = max(float(np.max(np.abs(gradient))), float(np.max(np.abs(posture.moment_arms.T @ dual))))
        scale = scale if scale > 0.0 else 1.0
        stationarity = float(np.max(np.abs(gradient - pushed))) / scale
        per_newton = np.full_like(forces, scale)
        epigraph = 0.0
    dual_infeasibility = float(max(np.max(-lam_lo / per_newton), np.max(-lam_up / per_newton), 0.0))
    slack_scale = per_newton * setup.fmax
    complementarity = float(
        max(
            np.max(np.abs(lam_lo * (forces - lower)) / slack_scale),
            np.max(np.abs(lam_up * (upper - forces)) / slack_scale),
            epigraph,
        )
    )
    return KKTResidual(primal, violation, stationarity, dual_infeasibility, complementarity)
