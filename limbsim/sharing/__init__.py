"""Muscle force sharing by static optimisation: find forces F with A F = tau within bounds.

The muscles of a posture must supply a joint torque ``tau`` (gravity and external load,
from the mechanics step). With more muscles ``K`` than joints ``J`` the equilibrium

    A F = tau,      A: (J x K) moment arms [m],  F: (K,) muscle forces [N],  tau: (J,) [N·m]

has infinitely many solutions, and one is picked by minimising an objective within force bounds
(Valdmanová & Čechová 2013, Sec. 2.5)::

    minimise  f(F)   subject to   A F = tau,   lower <= F <= upper.

Signs: the limb's conventions (tension positive, moment arm ``r = -dL/dq`` positive for a flexor,
``tau`` = the torque the muscles must supply, positive = flexion) are owned by
:mod:`limbsim.statics.mechanics`, which produces ``A`` and ``tau``; this module only assumes them. The
signs it owns itself:

* ``residual_Nm = A F - tau`` (zero at equilibrium) and, for an infeasible load,
  ``deficit_Nm = tau - A F`` at the force that comes closest (positive: the muscles lack
  flexion torque at that joint).
* ``dual_Nm[j] = d f* / d tau[j]``: the marginal cost of one more N·m of required flexion torque at
  joint ``j``, in objective units per N·m (N²/(N·m), Pa³/(N·m) or 1/(N·m)). With it, stationarity
  reads ``grad f(F) = A^T dual + lower_bound_dual - upper_bound_dual``; the bound duals are
  ``>= 0`` (``lower_bound_dual[k] = d f*/d lower[k]``, ``upper_bound_dual[k] = -d f*/d upper[k]``,
  objective units per N). cvxpy's own equality dual has the opposite sign; it is flipped here.

Objectives (:class:`Objective`) and bounds (:class:`Bounds`)::

    SUM_SQUARED_FORCE             F01  sum F_k²                  [N²]
    SUM_CUBED_STRESS              F02  sum (F_k / PCSA_k)³       [Pa³]
    SUM_SQUARED_NORMALIZED_FORCE  F03  sum (F_k / Fmax_k)²       [1]
    SUM_ACTIVATION_POWER          OpenSim: sum a_k^p, a_k = (F_k - F_PE,k) / F_CE,k   [1]
    MIN_MAX_NORMALIZED_FORCE      AnyBody: max_k F_k / Fmax_k    [1]  (an LP; see the enum)

    Bounds.PAPER          0 <= F <= Fmax
    Bounds.PHYSIOLOGICAL  F_PE(l) <= F <= F_PE(l) + F_CE(l)   (activation in [0, 1])

``F_CE(l)`` (``active_force_N``) is the force the contractile element produces at full activation
at the current length and velocity, ``F_PE(l)`` (``passive_force_N``) the passive force; both come
from the Hill-type muscle model. With ``SUM_ACTIVATION_POWER`` the activation is always kept
``>= 0`` (i.e. ``F >= F_PE``), and the upper bound is ``Fmax`` (PAPER) or ``a <= 1``
(PHYSIOLOGICAL); see :class:`Bounds`.

Numerics: the cvxpy problem is built once per muscle set, joint set, objective and bounds from
``cp.Parameter`` s (it is DPP, so a re-solve skips canonicalisation) and solved in the normalised
unknown ``x = F / Fmax`` with the objective divided by a fixed reference, its value with every
muscle at 10 % of Fmax (``sum (0.1 Fmax)²`` for F01, ``sum (0.1 Fmax / PCSA)³`` for F02), so all
solver quantities are of order one. Forces, the objective value and duals are converted back and
reported in SI units. For the smooth objectives the interior-point optimum is then polished by
Newton steps on its active set (see ``ForceSharingProblem``), which brings forces and multipliers
to round-off.

Example::

    problem = ForceSharingProblem(
        muscle_names=("biceps", "brachialis", "triceps"), joint_names=("elbow",),
        fmax_N=[600.0, 1000.0, 800.0], pcsa_m2=[6e-4, 1e-3, 8e-4],
        objective=Objective.SUM_SQUARED_FORCE)
    result = problem.solve([[0.04, 0.02, -0.02]], [10.0])
    result.force("biceps")        # 200.0 N = 0.04 * 10 / (0.04² + 0.02²)
    result.dual_Nm                # [10000.] N² per N·m (d f*/d tau = 2 tau / sum r² = 20 / 0.002)

:func:`solve_slsqp` is the paper's solver (SciPy SLSQP), kept as an independent reference, and
:func:`~limbsim.sharing.load_interval.load_interval` finds the loads along a direction that can be held
(an interval; :func:`max_load_scale` its upper end for a posture held without the load).

Modules (scipy's layout: one entry point, one result type, one module per method)::

    problem.py              ForceSharingProblem, the entry point, and its cvxpy/Clarabel method;
                            REFERENCE_SOLVER, FALLBACK_SOLVER_OPTIONS
    methods.py              DUAL_NEWTON and the registry of its method (dual_newton registers)
    dual_newton.py          FastSharing, the dual Newton method (DUAL_NEWTON) for F01-F03
    dual_newton_kernels.py  the method written once (numpy and numba bindings), its constants
    slsqp_method.py         solve_slsqp, SciPy's SLSQP (SLSQP, SLSQP_OPTIONS)
    formulation.py          Formulation: the problem's data, objective values, duality gap, the
                            analysis of an unholdable load; OPTIMALITY_RTOL/ATOL, REFERENCE_ACTIVITY
    objectives.py           Objective, Bounds
    result.py               Status, SharingResult, SharingBatch, Outcome, KKTResidual
    holdable.py             the loads a posture can hold: max_load_scale, the deficit LP,
                            holds_load_either_side, the interval's sentences; INFEASIBILITY_TOL_NM
    optimality.py           the checks that an "optimal" point is the optimum (shared by methods)
    inputs.py               the checks of input names and arrays

This package re-exports the names others import from ``limbsim.sharing``.
"""

from __future__ import annotations

from limbsim.sharing.load_interval import LoadInterval, load_interval
from limbsim.sharing.polish import POLISH_MAX_ROUNDS, POLISH_MAX_STEPS
from limbsim.sharing.formulation import (OPTIMALITY_ATOL, OPTIMALITY_RTOL, REFERENCE_ACTIVITY,
                                         Formulation)
from limbsim.sharing.holdable import INFEASIBILITY_TOL_NM, max_load_scale
from limbsim.sharing.methods import DUAL_NEWTON
from limbsim.sharing.objectives import Bounds, Objective
from limbsim.sharing.problem import FALLBACK_SOLVER_OPTIONS, REFERENCE_SOLVER, ForceSharingProblem
from limbsim.sharing.result import KKTResidual, Outcome, SharingBatch, SharingResult, Status
from limbsim.sharing.slsqp_method import SLSQP, SLSQP_OPTIONS, solve_slsqp

# Names outside __all__ that other modules and tests import from limbsim.sharing (re-exported):
from limbsim.sharing.formulation import _Posture  # noqa: F401
from limbsim.sharing.holdable import (_LOAD_HEADROOM, INTERVAL_SENTENCES,  # noqa: F401
                                      holds_load_either_side, holds_more_load, interval_sentence,
                                      outside)
from limbsim.sharing.methods import (DualNewtonMethod, dual_newton_method,  # noqa: F401
                                     register_dual_newton)
from limbsim.sharing.optimality import _short_of_optimal  # noqa: F401
from limbsim.sharing.result import _CODE, _OPTIMAL_CODE  # noqa: F401

# imported so that it registers itself as ForceSharingProblem(solver=DUAL_NEWTON)'s method
from limbsim.sharing import dual_newton  # noqa: F401

__all__ = [
    "Objective",
    "Bounds",
    "Status",
    "SharingResult",
    "KKTResidual",
    "ForceSharingProblem",
    "Formulation",
    "max_load_scale",
    "load_interval",
    "LoadInterval",
    "solve_slsqp",
    "INFEASIBILITY_TOL_NM",
    "FALLBACK_SOLVER_OPTIONS",
    "POLISH_MAX_STEPS",
    "POLISH_MAX_ROUNDS",
    "REFERENCE_ACTIVITY",
    "OPTIMALITY_RTOL",
    "OPTIMALITY_ATOL",
    "DUAL_NEWTON",
    "SLSQP",
    "SLSQP_OPTIONS",
    "REFERENCE_SOLVER",
    "Outcome",
    "SharingBatch",
]
