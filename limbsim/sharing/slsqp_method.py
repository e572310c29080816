"""SciPy's SLSQP, the paper's solver, as an independent reference: :func:`solve_slsqp`
(``ForceSharingProblem(solver=SLSQP)``), with its options :data:`SLSQP_OPTIONS`."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.optimize

from limbsim.sharing.formulation import Formulation
from limbsim.sharing.objectives import Bounds, Objective
from limbsim.sharing.optimality import _short_of_optimal, _unverified_optimum
from limbsim.sharing.result import SharingResult, Status

__all__ = ["SLSQP", "SLSQP_OPTIONS", "solve_slsqp"]

SLSQP = "SLSQP"
"""``ForceSharingProblem(solver=SLSQP)``: SciPy's SLSQP, the paper's solver
(:func:`solve_slsqp`), with ``solver_options`` from :data:`SLSQP_OPTIONS`."""

SLSQP_OPTIONS: Mapping[str, Any] = {"ftol": 1e-6, "maxiter": 100, "normalized": False}
"""SLSQP's options and their defaults (SciPy's ``ftol`` and ``maxiter``; ``normalized`` works in
F/Fmax, which converges: see :func:`solve_slsqp`)."""


_SLSQP_ITERATION_LIMIT = 9  # scipy's SLSQP exit mode "Iteration limit reached"


def solve_slsqp(
    moment_arms_m: Any,
    required_torque_Nm: Any,
    *,
    muscle_names: Sequence[str],
    joint_names: Sequence[str],
    fmax_N: Any,
    pcsa_m2: Any,
    objective: Objective | str,
    bounds: Bounds | str = Bounds.PAPER,
    active_force_N: Any = None,
    passive_force_N: Any = None,
    activation_exponent: float = 2.0,
    ftol: float = 1e-6,
    maxiter: int = 100,
    normalized: bool = False,
    load_torque_per_newton_Nm: Any = None,
    load_N: float | None = None,
) -> SharingResult:
    """Solves the same problem with SciPy's SLSQP, the paper's solver, as an independent reference.

    ``scipy.optimize.minimize(method="SLSQP")`` with the analytic objective gradient, the
    equilibrium as an equality constraint with its Jacobian ``A`` and the force bounds as bounds.
    It starts from the lower bound (zeros under ``Bounds.PAPER``); the paper does not say where it
    started. Supports every objective except ``MIN_MAX_NORMALIZED_FORCE`` (non-smooth).

    ``ftol`` is SLSQP's *absolute* tolerance on the change of the objective it sees between
    iterations. With ``normalized=False`` (the paper's formulation) the unknowns are forces in N
    and the objective is in its SI units, and the default ``1e-6`` behaves very differently per
    objective (observed on 40 random 3-joint, 23-muscle postures):

    * ΣF² (~1e5 N², Hessian 2 I) converges in 3-12 iterations to the optimum.
    * Σ(F/Fmax)² (~0.1) has a Hessian ``2 / Fmax²`` ~ 1e-6..1e-3 per N², far from the identity
      that SLSQP's quasi-Newton model starts from, so its steps change the objective by little and
      it stops early *while SciPy reports success*: 1 % to 150 % above the optimum. Such a point
      is reported ``INACCURATE`` (see Returns). A tighter
      ``ftol`` runs into the iteration limit instead. ``SUM_ACTIVATION_POWER`` behaves alike
      (1 % to 110 %). The cause is the variable scaling together with the absolute tolerance,
      not the tolerance alone: normalised, the same default ``ftol`` reaches the optimum.
    * Σσ³ (~1e15 Pa³, gradients ~1e13 Pa³/N) failed in every case ("Inequality constraints
      incompatible").

    With ``normalized=True`` the unknowns are ``F / Fmax`` and the objective is divided by the
    same reference as the cvxpy problem (its value with every muscle at 10 % of Fmax); every
    objective then converges in 3-25 iterations, to ~1e-4 relative with the default ``ftol`` and to
    ~1e-10 with ``ftol=1e-12``, which is what to use for reference solutions.

    ``dual_Nm`` is SciPy's equality multiplier (same sign convention as the cvxpy path); the bound
    duals are estimated from stationarity, ``max(±(grad f - A^T y), 0)``.

    Args:
        moment_arms_m: (J, K) moment arms [m], positive = flexion.
        required_torque_Nm: (J,) torque the muscles must supply [N·m].
        muscle_names, joint_names, fmax_N, pcsa_m2, objective, bounds, activation_exponent: as for
            :class:`ForceSharingProblem`.
        active_force_N, passive_force_N, load_torque_per_newton_Nm, load_N: as for
            :meth:`ForceSharingProblem.solve`.
        ftol: SLSQP's ``ftol`` (absolute, in the units of the objective it sees).
        maxiter: SLSQP's iteration limit.
        normalized: solve in ``F / Fmax`` with the scaled objective (see above).

    Returns:
        A result with ``solver="SLSQP"``, ``iterations = nit`` and status ``OPTIMAL`` when SciPy
        reports success and the point is optimal to ``OPTIMALITY_RTOL`` (checked like a cvxpy
        "optimal": the duality gap of the forces and SciPy's equality multipliers; SciPy's
        message is kept). ``INACCURATE`` when SciPy reports success but the point misses that
        tolerance (SLSQP stopped early on its absolute ``ftol``): the forces, duals and
        objective value are those SLSQP returned, and the message gives the duality gap and the
        bound it implies on how far above the optimum the objective is. ``ITERATION_LIMIT`` or
        ``SOLVER_ERROR`` when SciPy reports failure, or ``INFEASIBLE`` when an LP confirms that
        the load cannot be held.

    Raises:
        ValueError: invalid inputs (as for the cvxpy path), ``MIN_MAX_NORMALIZED_FORCE``, or
            ``ftol <= 0``.
    """
    started = time.perf_counter()
    setup = Formulation.create(muscle_names, joint_names, fmax_N, pcsa_m2, objective, bounds, activation_exponent)
    if setup.objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        raise ValueError(
            "solve_slsqp supports the smooth objectives only; MIN_MAX_NORMALIZED_FORCE is "
            "non-smooth: use ForceSharingProblem."
        )
    if not (math.isfinite(ftol) and ftol > 0.0):
        raise ValueError(f"ftol must be a finite positive tolerance; got {ftol!r}.")
    posture = setup.posture(
        moment_arms_m, required_torque_Nm, active_force_N, passive_force_N, load_torque_per_newton_Nm, load_N
    )
    if np.any(posture.lower > posture.upper):
        return setup.failure_result(posture, Status.INFEASIBLE, "", solver="SLSQP", iterations=0, started=started)
    # z = F / unit, objective / value_scale.
    unit = setup.fmax if normalized else np.ones_like(setup.fmax)
    value_scale = setup.scale if normalized else 1.0
    a_z = posture.moment_arms * unit

    def cost(z: np.ndarray) -> float:
        return setup.value(z * unit, posture) / value_scale

    def cost_gradient(z: np.ndarray) -> np.ndarray:
        return setup.gradient(z * unit, posture) * unit / value_scale

    equilibrium = {
        "type": "eq",
        "fun": lambda z: a_z @ z - posture.torque,
        "jac": lambda z: a_z,
    }
    box = scipy.optimize.Bounds(posture.lower / unit, posture.upper / unit)
    solution = scipy.optimize.minimize(
        cost,
        posture.lower / unit,
        jac=cost_gradient,
        method="SLSQP",
        bounds=box,
        constraints=[equilibrium],
        options={"ftol": ftol, "maxiter": int(maxiter)},
    )
    iterations = int(solution.nit)
    if not solution.success:
        status = Status.ITERATION_LIMIT if solution.status == _SLSQP_ITERATION_LIMIT else Status.SOLVER_ERROR
        return setup.failure_result(
            posture, status, f"SLSQP: {solution.message}.", solver="SLSQP", iterations=iterations, started=started
        )
    forces = np.clip(solution.x * unit, posture.lower, posture.upper)
    flaw = _unverified_optimum(setup, posture, forces)
    if flaw is not None:  # SciPy's "success" with the equilibrium constraint still violated
        return setup.failure_result(
            posture, Status.SOLVER_ERROR, f"SLSQP: {solution.message}, but {flaw}.", solver="SLSQP",
            iterations=iterations, started=started
        )
    gradient = setup.gradient(forces, posture)
    multipliers = getattr(solution, "multipliers", None)
    if multipliers is not None:
        dual = np.asarray(multipliers, dtype=float)[: len(setup.joint_names)] * value_scale
    else:  # older SciPy: least-squares multiplier estimate from stationarity
        dual = np.linalg.lstsq(posture.moment_arms.T, gradient, rcond=None)[0]
    reduced = gradient - posture.moment_arms.T @ dual
    lower_dual, upper_dual = np.maximum(reduced, 0.0), np.maximum(-reduced, 0.0)
    # SciPy's "success" means the objective changed by less than the absolute ftol: held to
    # OPTIMALITY_RTOL like a cvxpy "optimal" (a point short of it keeps its forces, INACCURATE).
    shortfall = _short_of_optimal(setup, posture, forces, dual, lower_dual, upper_dual)
    status, message = Status.OPTIMAL, f"SLSQP: {solution.message}."
    if shortfall is not None:
        status = Status.INACCURATE
        message = (f"SLSQP stopped early ({solution.message.rstrip('.')}, after {iterations} "
                   f"iterations), but {shortfall}; "
                   f"{_above_optimum_text(setup.duality_gap(forces, dual, posture))} above the "
                   f"optimum. Its forces are kept; for the optimum use a cvxpy solver (CLARABEL, "
                   f"the default) or SLSQP on the scaled problem (normalized=True, ftol=1e-12).")
    return SharingResult(
        muscle_names=setup.muscle_names,
        joint_names=setup.joint_names,
        forces_N=forces,
        objective=setup.objective,
        objective_value=setup.value(forces, posture),
        status=status,
        message=message,
        solver="SLSQP",
        iterations=iterations,
        required_torque_Nm=posture.torque,
        residual_Nm=posture.moment_arms @ forces - posture.torque,
        dual_Nm=dual,
        solve_time_s=time.perf_counter() - started,
        deficit_Nm=np.zeros(len(setup.joint_names)),
        lower_bound_N=posture.lower,
        upper_bound_N=posture.upper,
        lower_bound_dual=lower_dual,
        upper_bound_dual=upper_dual,
    )


def _above_optimum_bound(relative_gap: float) -> float:
    """How far above the optimum, relative to it, a point of relative duality gap
    ``relative_gap`` (``(f(F) - g(y)) / f(F)``, :meth:`Formulation.duality_gap`) may be at most:
    ``g(y) <= f*``, so ``(f(F) - f*) / f* <= gap / (1 - gap)``; infinite when ``gap >= 1``
    (the dual bound is then not positive and says nothing relative)."""
    if not relative_gap < 1.0:
        return math.inf
    return max(relative_gap, 0.0) / (1.0 - relative_gap)


def _above_optimum_text(relative_gap: float) -> str:
    """``"at most 18.5 %"`` (see :func:`_above_optimum_bound`), or an unbounded phrase."""
    bound = _above_optimum_bound(relative_gap)
    if not math.isfinite(bound):
        return "its objective has no finite bound relative to the optimum: it may be far"
    return f"its objective is at most {100.0 * bound:.3g} %"
