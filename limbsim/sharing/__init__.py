"""Muscle force sharing by static optimisation: find forces F with A F = tau within bounds.

The muscles of a posture must supply a joint torque ``tau`` (gravity and external load,
from the mechanics step). With more muscles ``K`` than joints ``J`` the equilibrium

    A F = tau,      A: (J x K) moment arms [m],  F: (K,) muscle forces [N],  tau: (J,) [N·m]

has infinitely many solutions, and one is picked by minimising an objective within force bounds
(Valdmanová & Čechová 2013, Sec. 2.5)::

    minimise  f(F)   subject to   A F = tau,   lower <= F <= upper.

Signs: the limb's conventions (tension positive, moment arm ``r = -dL/dq`` positive for a flexor,
``tau`` = the torque the muscles must supply, positive = flexion) are owned by
:mod:`limbsim.mechanics`, which produces ``A`` and ``tau``; this module only assumes them. The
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
:func:`~limbsim.load_interval.load_interval` finds the loads along a direction that can be held
(an interval; :func:`max_load_scale` its upper end for a posture held without the load).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.optimize

from limbsim.arrays import frozen_float_array as _frozen_array
from limbsim.load_interval import LOAD_INTERVAL_MARGIN, LoadInterval, load_interval
from limbsim.polish import POLISH_MAX_ROUNDS, POLISH_MAX_STEPS
from limbsim.polish import polish as _polish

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

DUAL_NEWTON = "DUAL_NEWTON"
"""``ForceSharingProblem(solver=DUAL_NEWTON)``: limbsim's dual Newton method
(:class:`limbsim.fast.FastSharing`) for F01-F03, vectorised over postures; the cvxpy problem
(:data:`REFERENCE_SOLVER`) solves what it does not converge on."""


@dataclasses.dataclass(frozen=True)
class DualNewtonMethod:
    """The dual Newton method as :mod:`limbsim.fast` registers it (:func:`register_dual_newton`).

    Attributes:
        build: ``build(problem) -> solver`` of a :class:`ForceSharingProblem`.
        objectives: the objectives it solves (F01-F03).
        solver_name: ``SharingResult.solver`` of a posture it solved.
        converged_message: the message of a posture it solved.
    """

    build: Callable[[Any], Any]
    objectives: tuple[Any, ...]
    solver_name: str
    converged_message: str


_DUAL_NEWTON_METHOD: list[DualNewtonMethod] = []


def register_dual_newton(method: DualNewtonMethod) -> None:
    """Make ``ForceSharingProblem(solver=DUAL_NEWTON)`` use ``method``; :mod:`limbsim.fast`
    calls it when imported (:mod:`limbsim` imports it), so that this module needs no import of
    the method that builds on it."""
    _DUAL_NEWTON_METHOD[:] = [method]


def dual_newton_method() -> DualNewtonMethod:
    """The registered dual Newton method.

    Raises:
        RuntimeError: none is registered (``import limbsim`` registers limbsim.fast's).
    """
    if not _DUAL_NEWTON_METHOD:
        raise RuntimeError(f"The {DUAL_NEWTON} solver is limbsim.fast's and is not registered; "
                           f"import limbsim (which imports limbsim.fast) first.")
    return _DUAL_NEWTON_METHOD[0]

SLSQP = "SLSQP"
"""``ForceSharingProblem(solver=SLSQP)``: SciPy's SLSQP, the paper's solver
(:func:`solve_slsqp`), with ``solver_options`` from :data:`SLSQP_OPTIONS`."""

SLSQP_OPTIONS: Mapping[str, Any] = {"ftol": 1e-6, "maxiter": 100, "normalized": False}
"""SLSQP's options and their defaults (SciPy's ``ftol`` and ``maxiter``; ``normalized`` works in
F/Fmax, which converges: see :func:`solve_slsqp`)."""

REFERENCE_SOLVER = "CLARABEL"
"""The cvxpy solver of the reference problem behind ``DUAL_NEWTON`` and ``SLSQP``."""

INFEASIBILITY_TOL_NM = 1e-6
"""N·m; a load is declared unholdable when, at the force within bounds that minimises the L1
equilibrium violation, some joint still lacks more than this. HiGHS's feasibility tolerance
(1e-7 on rows of order 10 N·m) is far below it, and no physiological question turns on a
micro-newton-metre."""

FALLBACK_SOLVER_OPTIONS: Mapping[str, Sequence[Mapping[str, Any]]] = {
    "CLARABEL": (
        # Clarabel's power cones (Σσ³, activation exponents other than 1 and 2) stall now and
        # then short of full accuracy (OPTIMAL_INACCURATE, ~1 solve in 1000 on 23-muscle limbs);
        # a second attempt without equilibration solved every one of those cases. Its defaults
        # (1e-8) are kept otherwise: the active-set polish takes the optimum to round-off.
        {"equilibrate_enable": False},
        # Near the largest holdable load (0.1 % inside it) the feasible set is a thin sliver and
        # both attempts above may fail ("InsufficientProgress") on Σσ³ with the shoulder
        # balanced (~2 % of such loads); shorter steps (0.9 of the way to the cone's boundary
        # instead of 0.99) solved every case found.
        {"max_step_fraction": 0.9},
        # Last: Clarabel's gap tolerances (1e-8, absolute or relative) are loose where the scaled
        # objective is tiny (light loads in low-torque postures, Σσ³ ~1e-7 of its reference):
        # there it stopped "optimal" up to 1.6 % above the optimum, with a polish that could not
        # verify. Such points fail the OPTIMALITY_RTOL check; tighter gaps solved every case found.
        {"tol_gap_abs": 1e-16, "tol_gap_rel": 1e-10},
    ),
}
"""Option sets merged over ``solver_options`` and tried in turn when a solve does not end OPTIMAL
(or ends OPTIMAL at a point that misses equilibrium, the bounds or ``OPTIMALITY_RTOL``). After
the first retry, a repeated verdict of infeasibility is accepted (an LP then confirms it)."""

OPTIMALITY_RTOL = 1e-6
"""What ``Status.OPTIMAL`` promises: the KKT conditions hold to this relative tolerance, so the
reported objective is within ``OPTIMALITY_RTOL`` (relative) of the optimum, or within the
absolute floor ``OPTIMALITY_ATOL`` where the objective is nearly zero. For the smooth
objectives it is checked as the Lagrangian duality gap of the forces and their equilibrium
multipliers ``y`` (``dual_Nm``), ``f(F) - min_{lower <= G <= upper} [f(G) - y^T (A G - tau)]``,
which bounds ``f(F) - f*`` and is zero exactly when the KKT conditions hold:
``gap <= OPTIMALITY_RTOL * f(F) + OPTIMALITY_ATOL * f_ref`` (``f_ref``:
:attr:`Formulation.reference_value`); for the min-max LP as the stationarity and
complementarity of :meth:`ForceSharingProblem.kkt_residual`. A solver's "optimal" that misses
it is re-solved with tighter solver tolerances, else reported INACCURATE. The fast backend
(:mod:`limbsim.fast`) is held to the same numbers against this reference."""

OPTIMALITY_ATOL = 1e-12
"""The absolute floor of the ``OPTIMALITY_RTOL`` promise, as a fraction of the objective with
every muscle at ``REFERENCE_ACTIVITY`` of Fmax (:attr:`Formulation.reference_value`): a gap
relative to an objective near zero (no torque to supply, the forces at their lower bounds) says
nothing, so differences below this are not told apart. On the paper arm it is 4.7e-8 N² for
F01 (one muscle at 2e-4 N), 990 Pa³ for F02 (one muscle at a stress of 10 Pa), 2.3e-13 for F03
(one muscle at 5e-7 of Fmax): far below any force that matters, far above round-off."""

REFERENCE_ACTIVITY = 0.1
"""F / Fmax at which the scaled F01 and F02 objectives equal 1 (see the module docstring)."""

_LOAD_SCALE_SHRINK = LOAD_INTERVAL_MARGIN
# Relative margin taken off each end of the LP's holdable interval, towards its inside.


class Objective(enum.Enum):
    """The cost minimised to share the torque among muscles.

    Members and their values (the value is the canonical name, e.g. for CSV columns):

    * ``SUM_SQUARED_FORCE`` (``"sum_squared_force"``, paper F01): ``sum F_k²`` [N²].
    * ``SUM_CUBED_STRESS`` (``"sum_cubed_stress"``, paper F02): ``sum (F_k / PCSA_k)³`` [Pa³].
    * ``SUM_SQUARED_NORMALIZED_FORCE`` (``"sum_squared_normalized_force"``, paper F03):
      ``sum (F_k / Fmax_k)²`` [dimensionless].
    * ``SUM_ACTIVATION_POWER`` (``"sum_activation_power"``, OpenSim static optimisation):
      ``sum a_k^p`` with ``a_k = (F_k - F_PE,k) / F_CE,k`` and ``p = activation_exponent >= 1``
      (default 2) [dimensionless]; needs ``active_force_N`` and ``passive_force_N``.
    * ``MIN_MAX_NORMALIZED_FORCE`` (``"min_max_normalized_force"``, AnyBody's min/max
      criterion): ``max_k F_k / Fmax_k`` [dimensionless], solved as a linear programme with an
      epigraph variable ``t >= F_k / Fmax_k``. The optimal *value* is unique but the forces in
      general are not: muscles that do not limit the maximum may take any force that keeps them
      below it. No secondary term is added; an interior-point solver returns a point near the
      middle of the optimal face, a simplex solver a vertex.
    """

    SUM_SQUARED_FORCE = "sum_squared_force"
    SUM_CUBED_STRESS = "sum_cubed_stress"
    SUM_SQUARED_NORMALIZED_FORCE = "sum_squared_normalized_force"
    SUM_ACTIVATION_POWER = "sum_activation_power"
    MIN_MAX_NORMALIZED_FORCE = "min_max_normalized_force"

    @classmethod
    def parse(cls, name_or_member: Objective | str) -> Objective:
        """Returns the objective named by a member, its value, its name or a paper alias.

        Args:
            name_or_member: an ``Objective``; or, case-insensitively, a value
                (``"sum_squared_force"``), a member name (``"SUM_SQUARED_FORCE"``) or one of the
                paper's labels ``"F01"``, ``"F02"``, ``"F03"``.

        Returns:
            The matching member.

        Raises:
            ValueError: the name is not one of the accepted names (all are listed).
            TypeError: the argument is neither an ``Objective`` nor a string.
        """
        return _parse_member(cls, name_or_member, "objective", _OBJECTIVE_ALIASES)

    @property
    def units(self) -> str:
        """Units of ``SharingResult.objective_value`` for this objective."""
        return _OBJECTIVE_UNITS[self]


_OBJECTIVE_ALIASES: dict[str, Objective] = {
    "f01": Objective.SUM_SQUARED_FORCE,
    "f02": Objective.SUM_CUBED_STRESS,
    "f03": Objective.SUM_SQUARED_NORMALIZED_FORCE,
}

_OBJECTIVE_UNITS: dict[Objective, str] = {
    Objective.SUM_SQUARED_FORCE: "N^2",
    Objective.SUM_CUBED_STRESS: "Pa^3",
    Objective.SUM_SQUARED_NORMALIZED_FORCE: "1",
    Objective.SUM_ACTIVATION_POWER: "1",
    Objective.MIN_MAX_NORMALIZED_FORCE: "1",
}


class Bounds(enum.Enum):
    """Box bounds on the muscle forces.

    * ``PAPER`` (``"paper"``): ``0 <= F <= Fmax`` (muscles cannot push, nor exceed their
      maximal isometric force), as in the paper. With ``SUM_ACTIVATION_POWER`` the lower bound is
      ``F_PE`` instead of 0 (activation ``>= 0``), and the activation may exceed 1 where
      ``F_PE + F_CE < Fmax``.
    * ``PHYSIOLOGICAL`` (``"physiological"``): ``F_PE(l) <= F <= F_PE(l) + F_CE(l)``, i.e. the
      activation is in ``[0, 1]`` at the current length; needs ``active_force_N`` and
      ``passive_force_N``.
    """

    PAPER = "paper"
    PHYSIOLOGICAL = "physiological"

    @classmethod
    def parse(cls, name_or_member: Bounds | str) -> Bounds:
        """Returns the bounds named by a member, its value or its name (case-insensitive).

        Raises:
            ValueError: unknown name (the accepted ones are listed).
            TypeError: neither a ``Bounds`` nor a string.
        """
        return _parse_member(cls, name_or_member, "bounds", {})


def _parse_member(cls: type[enum.Enum], name_or_member: Any, what: str,
                  aliases: dict[str, Any]) -> Any:
    """The member of ``cls`` named by a member, its value, its name or an alias (any case).

    Raises:
        ValueError: an unknown name (every accepted one is listed).
        TypeError: neither a member of ``cls`` nor a string.
    """
    if isinstance(name_or_member, cls):
        return name_or_member
    if not isinstance(name_or_member, str):
        raise TypeError(f"{what.capitalize()} must be a{'n' if cls.__name__[0] in 'AEIOU' else ''}"
                        f" {cls.__name__} or a string, got {type(name_or_member).__name__} "
                        f"{name_or_member!r}.")
    key = name_or_member.strip().lower()
    for member in cls:
        if key in (member.value, member.name.lower()):
            return member
    if key in aliases:
        return aliases[key]
    # Each accepted name once: a member's name is its value in upper case (listed only where
    # it is not), and case does not matter.
    accepted = [m.value for m in cls] + [m.name for m in cls if m.name.lower() != m.value]
    accepted += sorted(a.upper() for a in aliases)
    raise ValueError(f"Unknown {what} {name_or_member!r}; accepted (in any case): "
                     f"{', '.join(accepted)}.")


class Status(enum.Enum):
    """Outcome of a force-sharing solve. Only ``OPTIMAL`` counts as success.

    * ``OPTIMAL``: solved, with the KKT conditions holding to ``OPTIMALITY_RTOL`` (the
      objective is within 1e-6, relative, of the optimum), forces within their bounds and
      equilibrium within ``INFEASIBILITY_TOL_NM``.
    * ``INFEASIBLE``: the muscles cannot hold the load within their bounds (see ``deficit_Nm``).
    * ``INACCURATE``: the solver stopped near a solution without reaching its tolerances
      (cvxpy's ``*_INACCURATE``), or SLSQP called a point converged that misses
      ``OPTIMALITY_RTOL`` (its forces are then kept; the message says how far above the
      optimum it may be); treated as a failure.
    * ``ITERATION_LIMIT``: the iteration limit was reached.
    * ``SOLVER_ERROR``: the solver failed for another reason (the message says which).
    """

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    INACCURATE = "inaccurate"
    ITERATION_LIMIT = "iteration_limit"
    SOLVER_ERROR = "solver_error"


@dataclasses.dataclass(frozen=True, eq=False)
class SharingResult:
    """Muscle forces for one posture and load, with the evidence that they solve the problem.

    Shapes use ``K`` muscles and ``J`` joints. Arrays are read-only copies. When the solve did not
    succeed, ``forces_N``, ``residual_Nm``, the duals and ``objective_value`` are NaN, except for
    an SLSQP run that stopped early (``INACCURATE`` from :func:`solve_slsqp`), which keeps the
    point SLSQP returned so that it can be compared with the optimum.

    Attributes:
        muscle_names: (K,) muscle names, the order of every (K,) array.
        joint_names: (J,) joint names, the order of every (J,) array.
        forces_N: (K,) muscle tensions [N], positive = pulling.
        objective: the objective that was minimised.
        objective_value: the objective at ``forces_N`` as defined in :class:`Objective`, in SI
            units (N², Pa³ or dimensionless; ``objective.units``).
        status: the outcome; ``success`` is ``status is Status.OPTIMAL``.
        message: one human-readable sentence or two on the outcome.
        solver: the solver that produced the forces (e.g. ``"CLARABEL"``, ``"SLSQP"``).
        iterations: solver iterations (0 when the solver does not report them).
        required_torque_Nm: (J,) torque the muscles had to supply [N·m], positive = flexion.
        residual_Nm: (J,) ``A F - tau`` [N·m].
        dual_Nm: (J,) ``d f*/d tau``: marginal objective cost of one more N·m of required torque
            at each joint [objective units per N·m]; see the module docstring for the sign.
        solve_time_s: wall-clock time of the whole call (validation, solver, post-processing) [s].
        deficit_Nm: (J,) ``tau - A F`` at the force within bounds that minimises the L1
            equilibrium violation [N·m]; entries below ``INFEASIBILITY_TOL_NM`` are reported as
            0, so a joint that can be balanced shows 0. All zeros on success; NaN when unknown.
        max_load_scale: when the result is INFEASIBLE and a load direction was given to
            ``solve``, the largest load [N] (scale of ``load_torque_per_newton_Nm``) that can be
            held; None otherwise, or when no load along the direction can be held, not even
            zero (the message says so).
        min_load_scale: with ``max_load_scale``, the smallest load that can be held [N]: 0 when
            the posture can be held without the load, more when the load must push back
            against gravity (every load in ``[min_load_scale, max_load_scale]`` solves, none
            outside it; see :mod:`limbsim.load_interval`); None when ``max_load_scale`` is.
        lower_bound_N: (K,) lower force bounds that applied [N].
        upper_bound_N: (K,) upper force bounds that applied [N].
        lower_bound_dual: (K,) ``d f*/d lower`` >= 0 [objective units per N].
        upper_bound_dual: (K,) ``-d f*/d upper`` >= 0 [objective units per N].
    """

    muscle_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    forces_N: np.ndarray
    objective: Objective
    objective_value: float
    status: Status
    message: str
    solver: str
    iterations: int
    required_torque_Nm: np.ndarray
    residual_Nm: np.ndarray
    dual_Nm: np.ndarray
    solve_time_s: float
    deficit_Nm: np.ndarray | None = None
    max_load_scale: float | None = None
    min_load_scale: float | None = None
    lower_bound_N: np.ndarray | None = None
    upper_bound_N: np.ndarray | None = None
    lower_bound_dual: np.ndarray | None = None
    upper_bound_dual: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "muscle_names", tuple(self.muscle_names))
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        sizes = {"K": len(self.muscle_names), "J": len(self.joint_names)}
        per_field = {
            "forces_N": "K",
            "required_torque_Nm": "J",
            "residual_Nm": "J",
            "dual_Nm": "J",
            "deficit_Nm": "J",
            "lower_bound_N": "K",
            "upper_bound_N": "K",
            "lower_bound_dual": "K",
            "upper_bound_dual": "K",
        }
        for name, symbol in per_field.items():
            value = getattr(self, name)
            if value is None:
                continue
            array = _frozen_array(value)
            if array.shape != (sizes[symbol],):
                raise ValueError(
                    f"SharingResult.{name} must have shape ({sizes[symbol]},) (one per "
                    f"{'muscle' if symbol == 'K' else 'joint'}); got {array.shape}."
                )
            object.__setattr__(self, name, array)

    @property
    def success(self) -> bool:
        """True when the forces solve the problem (``status is Status.OPTIMAL``)."""
        return self.status is Status.OPTIMAL

    def force(self, name: str) -> float:
        """Returns the force of one muscle [N].

        Raises:
            KeyError: ``name`` is not a muscle of this result (the valid names are listed).
        """
        try:
            index = self.muscle_names.index(name)
        except ValueError:
            raise KeyError(
                f"Unknown muscle {name!r}; this result has {', '.join(self.muscle_names)}."
            ) from None
        return float(self.forces_N[index])

    def forces_by_name(self) -> dict[str, float]:
        """Returns ``{muscle name: force [N]}`` in model order."""
        return {n: float(f) for n, f in zip(self.muscle_names, self.forces_N)}


_STATUS_ORDER = tuple(Status)
_CODE = {s: np.int8(i) for i, s in enumerate(_STATUS_ORDER)}
_OPTIMAL_CODE = _CODE[Status.OPTIMAL]


class Outcome:
    """How a posture of a :class:`SharingBatch` was solved (values of ``SharingBatch.outcome``).

    * ``NEWTON``: the dual Newton method converged (``solver`` is :data:`limbsim.fast.SOLVER_NAME`).
    * ``CERTIFIED_INFEASIBLE``: a Farkas direction showed that the load cannot be held, and the
      reference's deficit LP confirmed it (deficit and largest load as the reference reports);
      or Newton converged on a load beyond the reference's largest holdable load, which the
      reference reports INFEASIBLE too (``Formulation.outside_holdable_loads``).
    * ``REFERENCE``: the posture was solved by the cvxpy reference (Newton did not converge, or
      a certificate was not confirmed by the LP).
    """

    NEWTON = np.int8(0)
    CERTIFIED_INFEASIBLE = np.int8(1)
    REFERENCE = np.int8(2)


@dataclasses.dataclass(frozen=True, eq=False)
class SharingBatch:
    """Force-sharing results of N postures (the arrays of N :class:`~limbsim.sharing.SharingResult`).

    ``K`` muscles, ``J`` balanced joints, units and signs as in :mod:`limbsim.sharing`. Rows that
    did not succeed hold NaN forces, residuals, duals and objective values.

    Attributes:
        muscle_names, joint_names, objective: as the problem's.
        forces_N: (N, K) muscle tensions, N.
        objective_value: (N,) objective in SI units (``objective.units``).
        status_code: (N,) index into ``tuple(Status)``; :meth:`status` gives the member.
        outcome: (N,) :class:`Outcome` values: how each row was solved.
        iterations: (N,) Newton iterations (the reference's iterations where it solved).
        required_torque_Nm: (N, J) torque the muscles had to supply.
        residual_Nm: (N, J) ``A F - τ``.
        dual_Nm: (N, J) ``d f*/d τ``.
        deficit_Nm: (N, J) as ``SharingResult.deficit_Nm`` (zeros on success).
        max_load_scale: (N,) largest load that can be held where the reference computed it,
            NaN otherwise (``SharingResult.max_load_scale`` None).
        min_load_scale: (N,) the smallest load that can be held, likewise.
        lower_bound_N, upper_bound_N: (N, K) force bounds (may be broadcast views).
        lower_bound_dual, upper_bound_dual: (N, K) bound multipliers, objective units per N.
        messages: row -> message for every row whose message is not the converged one.
        solvers: row -> solver for every row not solved by :data:`limbsim.fast.SOLVER_NAME`.
        solve_time_s: wall-clock time of the whole batch call, s.
        newton_time_s: of which in the Newton sweeps, s.
        reference_time_s: of which in the reference (deficit LPs, cvxpy fallbacks), s.
    """

    muscle_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    objective: Objective
    forces_N: np.ndarray
    objective_value: np.ndarray
    status_code: np.ndarray
    outcome: np.ndarray
    iterations: np.ndarray
    required_torque_Nm: np.ndarray
    residual_Nm: np.ndarray
    dual_Nm: np.ndarray
    deficit_Nm: np.ndarray
    max_load_scale: np.ndarray
    min_load_scale: np.ndarray
    lower_bound_N: np.ndarray
    upper_bound_N: np.ndarray
    lower_bound_dual: np.ndarray
    upper_bound_dual: np.ndarray
    messages: Mapping[int, str]
    solvers: Mapping[int, str]
    solve_time_s: float
    newton_time_s: float = 0.0
    reference_time_s: float = 0.0

    def __len__(self) -> int:
        return self.forces_N.shape[0]

    @classmethod
    def from_results(cls, results: Sequence[SharingResult], objective: Objective, *,
                     solve_time_s: float | None = None) -> "SharingBatch":
        """The batch of single-posture results (rows in order; ``outcome`` REFERENCE: each was
        solved by its problem's own solver)."""
        if not results:
            raise ValueError("A SharingBatch needs at least one result.")
        first = results[0]
        j = len(first.joint_names)

        def rows(get) -> np.ndarray:
            return np.array([get(r) for r in results], dtype=float)

        return cls(
            muscle_names=first.muscle_names, joint_names=first.joint_names, objective=objective,
            forces_N=rows(lambda r: r.forces_N),
            objective_value=rows(lambda r: r.objective_value),
            status_code=np.array([_CODE[r.status] for r in results], dtype=np.int8),
            outcome=np.full(len(results), Outcome.REFERENCE, dtype=np.int8),
            iterations=np.array([r.iterations for r in results], dtype=np.int32),
            required_torque_Nm=rows(lambda r: r.required_torque_Nm),
            residual_Nm=rows(lambda r: r.residual_Nm), dual_Nm=rows(lambda r: r.dual_Nm),
            deficit_Nm=rows(lambda r: r.deficit_Nm if r.deficit_Nm is not None
                            else np.full(j, np.nan)),
            max_load_scale=rows(lambda r: math.nan if r.max_load_scale is None
                                else r.max_load_scale),
            min_load_scale=rows(lambda r: math.nan if r.min_load_scale is None
                                else r.min_load_scale),
            lower_bound_N=rows(lambda r: r.lower_bound_N),
            upper_bound_N=rows(lambda r: r.upper_bound_N),
            lower_bound_dual=rows(lambda r: r.lower_bound_dual),
            upper_bound_dual=rows(lambda r: r.upper_bound_dual),
            messages={i: r.message for i, r in enumerate(results)},
            solvers={i: r.solver for i, r in enumerate(results)},
            solve_time_s=float(sum(r.solve_time_s for r in results)) if solve_time_s is None
            else float(solve_time_s))

    @property
    def success(self) -> np.ndarray:
        """(N,) True where the row's status is OPTIMAL."""
        return self.status_code == _OPTIMAL_CODE

    @property
    def fallback(self) -> np.ndarray:
        """(N,) True where the cvxpy reference solved the row (Newton did not)."""
        return self.outcome == Outcome.REFERENCE

    def status(self, i: int) -> Status:
        return _STATUS_ORDER[int(self.status_code[i])]

    def message(self, i: int) -> str:
        return self.messages.get(int(i), dual_newton_method().converged_message)

    def solver(self, i: int) -> str:
        return self.solvers.get(int(i), dual_newton_method().solver_name)

    def result(self, i: int) -> SharingResult:
        """Row ``i`` as the :class:`~limbsim.sharing.SharingResult` a single solve returns.

        ``solve_time_s`` is the batch's time per row.
        """
        i = int(i)
        scale, low = float(self.max_load_scale[i]), float(self.min_load_scale[i])
        return SharingResult(
            muscle_names=self.muscle_names, joint_names=self.joint_names,
            forces_N=self.forces_N[i], objective=self.objective,
            objective_value=float(self.objective_value[i]), status=self.status(i),
            message=self.message(i), solver=self.solver(i),
            iterations=int(self.iterations[i]), required_torque_Nm=self.required_torque_Nm[i],
            residual_Nm=self.residual_Nm[i], dual_Nm=self.dual_Nm[i],
            solve_time_s=self.solve_time_s / max(len(self), 1), deficit_Nm=self.deficit_Nm[i],
            max_load_scale=None if math.isnan(scale) else scale,
            min_load_scale=None if math.isnan(low) else low,
            lower_bound_N=self.lower_bound_N[i], upper_bound_N=self.upper_bound_N[i],
            lower_bound_dual=self.lower_bound_dual[i], upper_bound_dual=self.upper_bound_dual[i])


@dataclasses.dataclass(frozen=True)
class KKTResidual:
    """How well a result satisfies the Karush-Kuhn-Tucker conditions (all values >= 0).

    With ``g = grad f(F)`` (for MIN_MAX the epigraph form, see
    :meth:`ForceSharingProblem.kkt_residual`) the conditions are
    ``g = A^T y + lam_lo - lam_up``, ``lam >= 0``, ``lam_lo (F - lo) = 0``,
    ``lam_up (up - F) = 0``, ``A F = tau``, ``lo <= F <= up``.

    Attributes:
        primal_residual_Nm: ``max |A F - tau|`` [N·m].
        bound_violation_N: largest amount by which a force leaves its bounds [N].
        stationarity: ``max |g - A^T y - lam_lo + lam_up|`` relative to
            ``max(|g|, |A^T y|)`` [dimensionless].
        dual_infeasibility: most negative bound dual, same relative scale [dimensionless].
        complementarity: ``max lam * slack`` relative to the gradient scale times ``Fmax``
            [dimensionless].
    """

    primal_residual_Nm: float
    bound_violation_N: float
    stationarity: float
    dual_infeasibility: float
    complementarity: float


# --------------------------------------------------------------------------- validation helpers


def _names(value: Sequence[str], what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        raise TypeError(f"{what} must be a sequence of names, got the single string {value!r}.")
    names = tuple(value)
    if not names:
        raise ValueError(f"{what} is empty; give at least one name.")
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"{what} must contain strings; got {name!r} ({type(name).__name__}).")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"{what} must be unique; repeated: {', '.join(duplicates)}.")
    return names


def _finite_array(value: Any, name: str, shape: tuple[int, ...], meaning: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numeric with shape {shape} ({meaning}); got {value!r}.") from None
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape} ({meaning}); got shape {array.shape}.")
    if np.isfinite(array).all():
        return array
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        raise ValueError(
            f"{name} contains a non-finite value {array[index]} at index "
            f"{index if len(index) > 1 else index[0]}; every entry must be finite."
        )
    return array


def _check_sign(array: np.ndarray, name: str, labels: tuple[str, ...], *, strict: bool, why: str) -> None:
    if (array > 0).all() if strict else (array >= 0).all():
        return
    bad = np.flatnonzero(array <= 0) if strict else np.flatnonzero(array < 0)
    if bad.size:
        k = int(bad[0])
        relation = "> 0" if strict else ">= 0"
        raise ValueError(f"{name} must be {relation} ({why}); muscle {labels[k]!r} has {array[k]}.")


@dataclasses.dataclass(frozen=True)
class _Posture:
    """Validated per-posture data, in SI units."""

    moment_arms: np.ndarray  # (J, K) m
    torque: np.ndarray  # (J,) N·m
    active: np.ndarray | None  # (K,) N
    passive: np.ndarray | None  # (K,) N
    lower: np.ndarray  # (K,) N
    upper: np.ndarray  # (K,) N
    load_direction: np.ndarray | None  # (J,) N·m per N
    load: float | None  # N


@dataclasses.dataclass(frozen=True)
class Formulation:
    """The validated numbers a force-sharing problem is built from, shared by its solvers.

    :class:`ForceSharingProblem` builds its cvxpy problem from one, and
    :class:`limbsim.fast.FastSharing` its dual Newton method from the same one
    (``ForceSharingProblem.formulation``): the muscle and joint sets, ``fmax`` (K,) N,
    ``pcsa`` (K,) m², the objective, the bounds and the activation exponent; ``scale`` and
    ``weights`` give the scaled objective the solvers see (``Σ (w x)^p`` in ``x = F / Fmax``,
    times ``scale`` in SI units). Build it with :meth:`create`, which validates every input.
    Its methods ``posture``, ``force_bounds``, ``value`` and ``failure_result`` are the solvers'
    own steps (validating one posture's inputs, the bounds, the SI objective, the analysis of a
    load that cannot be held), shared so that both solvers take them identically.
    """

    muscle_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    fmax: np.ndarray
    pcsa: np.ndarray
    objective: Objective
    bounds: Bounds
    exponent: float

    @classmethod
    def create(
        cls,
        muscle_names: Sequence[str],
        joint_names: Sequence[str],
        fmax_N: Any,
        pcsa_m2: Any,
        objective: Objective | str,
        bounds: Bounds | str,
        activation_exponent: float,
    ) -> Formulation:
        muscles = _names(muscle_names, "muscle_names")
        joints = _names(joint_names, "joint_names")
        k = len(muscles)
        fmax = _finite_array(fmax_N, "fmax_N", (k,), "maximal isometric force per muscle [N]")
        pcsa = _finite_array(pcsa_m2, "pcsa_m2", (k,), "physiological cross-sectional area per muscle [m^2]")
        _check_sign(fmax, "fmax_N", muscles, strict=True, why="a maximal force")
        _check_sign(pcsa, "pcsa_m2", muscles, strict=True, why="an area")
        exponent = float(activation_exponent)
        if not (math.isfinite(exponent) and exponent >= 1.0):
            raise ValueError(
                f"activation_exponent must be a finite number >= 1 (sum a^p is then convex); got "
                f"{activation_exponent!r}."
            )
        fmax.setflags(write=False)
        pcsa.setflags(write=False)
        return cls(muscles, joints, fmax, pcsa, Objective.parse(objective), Bounds.parse(bounds), exponent)

    @property
    def needs_muscle_state(self) -> bool:
        return self.objective is Objective.SUM_ACTIVATION_POWER or self.bounds is Bounds.PHYSIOLOGICAL

    @functools.cached_property
    def scale(self) -> float:
        """SI objective value per unit of the scaled objective solved in ``x = F / Fmax``.

        For F01 and F02 it is the objective with every muscle at ``REFERENCE_ACTIVITY * Fmax``,
        so that the scaled objective is of order one at typical loads (the solvers' absolute
        tolerances then mean what their relative ones do); the other objectives are
        dimensionless and of order one already.
        """
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return float(np.sum((REFERENCE_ACTIVITY * self.fmax) ** 2))
        if self.objective is Objective.SUM_CUBED_STRESS:
            return float(np.sum((REFERENCE_ACTIVITY * self.fmax / self.pcsa) ** 3))
        return 1.0

    @functools.cached_property
    def reference_value(self) -> float:
        """The objective with every muscle at ``REFERENCE_ACTIVITY`` of Fmax (activation objective:
        every activation at ``REFERENCE_ACTIVITY``), in SI units: the yardstick of the absolute
        floor ``OPTIMALITY_ATOL``. Equal to :attr:`scale` for F01 and F02."""
        k = len(self.muscle_names)
        if self.objective in (Objective.SUM_SQUARED_FORCE, Objective.SUM_CUBED_STRESS):
            return self.scale
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return k * REFERENCE_ACTIVITY**2
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            return k * REFERENCE_ACTIVITY**self.exponent
        return REFERENCE_ACTIVITY

    def optimal_within(self, gap: float, value: float) -> bool:
        """True when an absolute duality gap [objective units] keeps the promise of
        ``OPTIMALITY_RTOL`` at objective ``value``: ``gap <= OPTIMALITY_RTOL * |value| +
        OPTIMALITY_ATOL * reference_value``."""
        return gap <= OPTIMALITY_RTOL * abs(value) + OPTIMALITY_ATOL * self.reference_value

    @property
    def weights(self) -> np.ndarray:
        """(K,) w such that the scaled objective is sum (w x)^n, x = F / Fmax (F01: n = 2, F02: 3)."""
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return self.fmax / math.sqrt(self.scale)
        if self.objective is Objective.SUM_CUBED_STRESS:
            return (self.fmax / self.pcsa) / self.scale ** (1.0 / 3.0)
        return np.ones_like(self.fmax)

    def posture(
        self,
        moment_arms_m: Any,
        required_torque_Nm: Any,
        active_force_N: Any,
        passive_force_N: Any,
        load_torque_per_newton_Nm: Any,
        load_N: Any,
    ) -> _Posture:
        j, k = len(self.joint_names), len(self.muscle_names)
        moment_arms = _finite_array(
            moment_arms_m, "moment_arms_m", (j, k), f"J x K = {j} joints x {k} muscles, metres"
        )
        torque = _finite_array(required_torque_Nm, "required_torque_Nm", (j,), "one torque per joint [N·m]")
        active = passive = None
        if active_force_N is not None:
            active = _finite_array(active_force_N, "active_force_N", (k,), "F_CE per muscle [N]")
            _check_sign(active, "active_force_N", self.muscle_names, strict=False,
                        why="a force at full activation")
        if passive_force_N is not None:
            passive = _finite_array(passive_force_N, "passive_force_N", (k,), "F_PE per muscle [N]")
            _check_sign(passive, "passive_force_N", self.muscle_names, strict=False, why="a tension")
        if self.needs_muscle_state and (active is None or passive is None):
            missing = [n for n, v in (("active_force_N", active), ("passive_force_N", passive)) if v is None]
            raise ValueError(
                f"{self.objective.name} with Bounds.{self.bounds.name} needs the Hill-model forces "
                f"at the current length; missing {' and '.join(missing)}. Pass F_CE(l) as "
                f"active_force_N and F_PE(l) as passive_force_N, each of shape ({k},) in N."
            )
        if (load_torque_per_newton_Nm is None) != (load_N is None):
            raise ValueError(
                "load_torque_per_newton_Nm and load_N go together: give both (the torque of a 1 N "
                "load and the load in N already included in required_torque_Nm) or neither."
            )
        direction = load = None
        if load_torque_per_newton_Nm is not None:
            direction = _finite_array(
                load_torque_per_newton_Nm, "load_torque_per_newton_Nm", (j,), "N·m per N of load per joint"
            )
            load = float(load_N)
            if not (math.isfinite(load) and load >= 0.0):
                raise ValueError(f"load_N must be a finite load >= 0 N; got {load_N!r}.")
        lower, upper = self.force_bounds(active, passive)
        return _Posture(moment_arms, torque, active, passive, lower, upper, direction, load)

    def force_bounds(self, active: np.ndarray | None, passive: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(K,) lower and upper force bounds [N] (see :class:`Bounds`). A muscle without active
        force at its length (``F_CE = 0``, e.g. a fibre far from its optimal length, or a slack
        string) can carry only its passive force wherever the bounds depend on the muscle's
        state: ``[F_PE, F_PE]`` under ``PHYSIOLOGICAL`` and with ``SUM_ACTIVATION_POWER`` (there
        ``min(F_PE, Fmax)`` above, so that a passive force beyond Fmax stays infeasible). Its
        activation is undefined (any activation gives that force); the objective counts it as
        0. The paper's bounds of F01-F03, ``0 <= F <= Fmax``, do not depend on length."""
        if self.bounds is Bounds.PHYSIOLOGICAL:
            return passive.copy(), passive + active
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            return passive.copy(), np.where(active > 0.0, self.fmax, np.minimum(passive, self.fmax))
        return np.zeros_like(self.fmax), self.fmax.copy()

    @staticmethod
    def _activation(forces: np.ndarray, posture: _Posture) -> np.ndarray:
        """(K,) ``a = (F - F_PE) / F_CE`` of the activation objective, 0 where ``F_CE = 0`` (such a
        muscle is held at ``F_PE``: see :meth:`force_bounds`) and round-off below 0 clipped
        (``a^p`` with non-integer ``p`` is undefined there)."""
        active = posture.active
        out = np.zeros_like(forces)
        np.divide(forces - posture.passive, active, out=out, where=active > 0.0)
        return np.maximum(out, 0.0)

    # ---------------------------------------------------------------- objective in SI units

    def value(self, forces: np.ndarray, posture: _Posture) -> float:
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return float(np.sum(forces**2))
        if self.objective is Objective.SUM_CUBED_STRESS:
            return float(np.sum(np.abs(forces / self.pcsa) ** 3))
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return float(np.sum((forces / self.fmax) ** 2))
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            return float(np.sum(self._activation(forces, posture) ** self.exponent))
        return float(np.max(forces / self.fmax))

    def gradient(self, forces: np.ndarray, posture: _Posture) -> np.ndarray:
        """(K,) gradient of the SI objective with respect to F [objective units per N]."""
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return 2.0 * forces
        if self.objective is Objective.SUM_CUBED_STRESS:
            return 3.0 * forces * np.abs(forces) / self.pcsa**3
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return 2.0 * forces / self.fmax**2
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            # a muscle without active force (held at F_PE) adds nothing: gradient 0
            per_newton = np.zeros_like(forces)
            np.divide(1.0, posture.active, out=per_newton, where=posture.active > 0.0)
            activation = self._activation(forces, posture)
            return self.exponent * activation ** (self.exponent - 1.0) * per_newton
        raise ValueError(
            "MIN_MAX_NORMALIZED_FORCE is not differentiable; it has no gradient (its KKT "
            "conditions use the epigraph form)."
        )

    def hessian_diagonal(self, forces: np.ndarray, posture: _Posture) -> np.ndarray:
        """(K,) diagonal of the (diagonal) Hessian of the SI objective [objective units per N²]."""
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return np.full_like(forces, 2.0)
        if self.objective is Objective.SUM_CUBED_STRESS:
            return 6.0 * np.abs(forces) / self.pcsa**3
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return 2.0 / self.fmax**2
        activation = self._activation(forces, posture)
        p = self.exponent
        curvature = p * (p - 1.0) * np.power(activation, p - 2.0, where=activation > 0, out=np.zeros_like(activation))
        if p == 2.0:
            curvature = np.full_like(activation, 2.0)
        per_newton = np.zeros_like(forces)  # 0 without active force: F is held at F_PE
        np.divide(1.0, posture.active, out=per_newton, where=posture.active > 0.0)
        return curvature * per_newton**2

    def duality_gap(self, forces: np.ndarray, dual: np.ndarray, posture: _Posture) -> float:
        """Relative Lagrangian duality gap of a smooth objective at (forces, dual) (see
        ``OPTIMALITY_RTOL``): :meth:`absolute_duality_gap` over ``f(F)`` (0 when the gap is,
        infinite when only ``f(F)`` is 0); NaN for min-max."""
        gap = self.absolute_duality_gap(forces, dual, posture)
        if not gap > 0.0:
            return gap
        value = self.value(forces, posture)
        return gap / value if value > 0.0 else math.inf

    def absolute_duality_gap(self, forces: np.ndarray, dual: np.ndarray, posture: _Posture) -> float:
        """Lagrangian duality gap of a smooth objective at (forces, dual) [objective units]:
        ``f(F) - g(y)``, with the dual function ``g(y) = min_{lower <= G <= upper} f(G) - y^T (A G
        - tau)`` in closed form per muscle (the objectives are separable); it bounds ``f(F) -
        f*``. Round-off of the sums is allowed for (a gap within it is 0); NaN for min-max."""
        lower, upper = posture.lower, posture.upper
        push = posture.moment_arms.T @ dual  # (K,) s = A^T y, objective units per N
        objective = self.objective
        if objective is Objective.SUM_SQUARED_FORCE:
            best = np.clip(push / 2.0, lower, upper)
        elif objective is Objective.SUM_CUBED_STRESS:
            best = np.clip(np.sign(push) * np.sqrt(np.abs(push) * self.pcsa**3 / 3.0), lower, upper)
        elif objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            best = np.clip(push * self.fmax**2 / 2.0, lower, upper)
        elif objective is Objective.SUM_ACTIVATION_POWER:
            active, passive, p = posture.active, posture.passive, self.exponent
            slope = push * active  # per unit of activation
            live = active > 0.0  # without active force a muscle is held at F_PE (a = 0)
            a_lo, a_hi = np.zeros_like(active), np.zeros_like(active)
            np.divide(lower - passive, active, out=a_lo, where=live)
            np.divide(upper - passive, active, out=a_hi, where=live)
            if p == 1.0:
                free = np.where(slope > 1.0, a_hi, a_lo)
            else:
                free = np.power(np.maximum(slope, 0.0) / p, 1.0 / (p - 1.0))
            best = np.where(live, passive + active * np.clip(free, a_lo, a_hi), lower)
        else:
            return math.nan
        value = self.value(forces, posture)
        best_value = self.value(best, posture)
        lagrangian = best_value - float(push @ best) + float(dual @ posture.torque)
        magnitude = abs(value) + abs(best_value) + float(np.abs(push * best).sum()) + abs(float(dual @ posture.torque))
        gap = value - lagrangian - 64 * np.finfo(float).eps * magnitude
        return max(gap, 0.0)

    @property
    def polishable(self) -> bool:
        """True where Newton's method suits the objective: not the LPs (min-max, ``p = 1``), nor
        ``1 < p < 2``, whose curvature ``p (p - 1) a^(p - 2)`` is unbounded at ``a = 0``."""
        if self.objective is Objective.MIN_MAX_NORMALIZED_FORCE:
            return False
        return not (self.objective is Objective.SUM_ACTIVATION_POWER and self.exponent < 2.0)

    # ---------------------------------------------------------------- results

    def nan_result(self, posture: _Posture, **fields: Any) -> SharingResult:
        k, j = len(self.muscle_names), len(self.joint_names)
        defaults = dict(
            muscle_names=self.muscle_names,
            joint_names=self.joint_names,
            forces_N=np.full(k, np.nan),
            objective=self.objective,
            objective_value=math.nan,
            iterations=0,
            required_torque_Nm=posture.torque,
            residual_Nm=np.full(j, np.nan),
            dual_Nm=np.full(j, np.nan),
            deficit_Nm=np.full(j, np.nan),
            lower_bound_N=posture.lower,
            upper_bound_N=posture.upper,
            lower_bound_dual=np.full(k, np.nan),
            upper_bound_dual=np.full(k, np.nan),
        )
        defaults.update(fields)
        return SharingResult(**defaults)

    def holdable_loads(self, posture: _Posture) -> LoadInterval | None:
        """The loads [N] along the posture's load direction that can be held
        (:func:`~limbsim.load_interval.load_interval` of the torque without the load), None when
        no load along it can be held, not even zero.

        Raises:
            ValueError: the posture has no load direction, or HiGHS failed on the LP.
        """
        if posture.load_direction is None:
            raise ValueError("holdable_loads needs a load direction (load_torque_per_newton_Nm).")
        fixed = posture.torque - posture.load * posture.load_direction
        return load_interval(posture.moment_arms, fixed, posture.load_direction, posture.lower,
                             posture.upper)

    def outside_holdable_loads(self, posture: _Posture, forces: np.ndarray) -> bool:
        """True when the posture's load, which ``forces`` hold, lies outside
        :meth:`holdable_loads`.

        A solver may call a load just outside the holdable interval optimal, since it accepts a
        small equilibrium residual; such a load is reported INFEASIBLE, so that every load
        inside the reported interval solves and every load outside does not. The LP runs only
        when the forces cannot be corrected, within their bounds, to hold both ``1 + 1e-6`` and
        ``1 - 1e-6`` times the load exactly (a load well inside passes that test by linear
        algebra). An LP that fails is no evidence: False.
        """
        if posture.load_direction is None or not posture.load > 0.0:
            return False
        if holds_load_either_side(posture.moment_arms, posture.torque, posture.load_direction,
                                  forces, posture.lower, posture.upper,
                                  np.array(posture.load * _LOAD_HEADROOM)):
            return False
        try:
            interval = self.holdable_loads(posture)
        except ValueError:
            return False
        return outside(interval, posture.load)

    def failure_result(
        self, posture: _Posture, status: Status, message: str, *, solver: str, iterations: int, started: float
    ) -> SharingResult:
        """A failed solve: decide with LPs whether the load is unholdable, and explain.

        INFEASIBLE when the deficit LP finds a joint short of torque by more than
        ``INFEASIBILITY_TOL_NM``, or when a load direction is given and the load exceeds the
        largest holdable load (:meth:`largest_load`); otherwise the solver's own status (a
        numerical failure on a holdable load).
        """
        empty = np.flatnonzero(posture.lower > posture.upper)
        if empty.size:
            listed = ", ".join(
                f"{self.muscle_names[k]!r} (F_PE {posture.lower[k]:.4g} N > Fmax {posture.upper[k]:.4g} N)"
                for k in empty
            )
            return self.nan_result(
                posture,
                status=Status.INFEASIBLE,
                message=f"No force satisfies the bounds of muscle(s) {listed}: the passive force "
                f"alone exceeds the upper bound; use Bounds.PHYSIOLOGICAL or check the muscle lengths.",
                solver=solver,
                iterations=iterations,
                solve_time_s=time.perf_counter() - started,
            )
        deficit = _min_l1_deficit(posture.moment_arms, posture.torque, posture.lower, posture.upper, self.fmax)
        interval, known = None, False
        if posture.load_direction is not None:
            try:
                interval, known = self.holdable_loads(posture), True
            except ValueError:  # the LP failed: the interval is unknown
                pass
        beyond = known and outside(interval, posture.load)
        if deficit is None and not beyond:
            return self.nan_result(
                posture,
                status=status,
                message=message + " The deficit LP (HiGHS) failed as well, so feasibility is unknown.",
                solver=solver,
                iterations=iterations,
                solve_time_s=time.perf_counter() - started,
            )
        if deficit is None:
            deficit = np.full(len(self.joint_names), math.nan)
        if not beyond and np.max(np.abs(deficit)) <= INFEASIBILITY_TOL_NM:
            # The solver's verdict of infeasibility is overruled by the LP: a numerical failure,
            # typically a load at the very limit of what the muscles can hold.
            return self.nan_result(
                posture,
                status=Status.SOLVER_ERROR if status is Status.INFEASIBLE else status,
                message=message + " The load is within the muscles' capacity (an LP balances it "
                "within the bounds), so this is a numerical failure; try another solver.",
                solver=solver,
                iterations=iterations,
                solve_time_s=time.perf_counter() - started,
                deficit_Nm=deficit,
            )
        short = [
            f"joint {self.joint_names[j]!r} lacks {abs(d):.4g} N·m of "
            f"{'flexion' if d > 0 else 'extension'} torque"
            for j, d in enumerate(deficit)
            if np.isfinite(d) and d != 0.0
        ]
        if short:
            message = "The load cannot be held: " + "; ".join(short) + "."
        elif np.all(np.isfinite(deficit)):
            message = (f"The load cannot be held: it is beyond the largest holdable load (each "
                       f"joint lacks less than {INFEASIBILITY_TOL_NM:g} N·m).")
        else:
            message = ("The load cannot be held: it is beyond the largest holdable load (the "
                       "deficit LP failed on this torque, so what each joint lacks is unknown).")
        if known:
            message += interval_sentence(interval, posture.load)
        return self.nan_result(
            posture,
            status=Status.INFEASIBLE,
            message=message,
            solver=solver,
            iterations=iterations,
            solve_time_s=time.perf_counter() - started,
            deficit_Nm=deficit,
            max_load_scale=None if interval is None else interval.highest,
            min_load_scale=None if interval is None else interval.lowest,
        )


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

    The upper end of :func:`~limbsim.load_interval.load_interval` (the LP ``max s`` subject to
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


# --------------------------------------------------------------------------- cvxpy problem


_ACCEPT_RESIDUAL_NM = INFEASIBILITY_TOL_NM
# N·m; a point a solver calls optimal must balance every joint at least this well (the same
# line that separates a holdable load from one that is not). Accepted optima sit at ~1e-14 N·m
# polished and below 1e-8 N·m raw.
_ACCEPT_BOUND_REL = 1e-6
# of Fmax; how far a force may leave its bounds in such a point (interior points stay within
# ~1e-8 of Fmax, polished ones within round-off).
_ORDINALS = {2: "second attempt", 3: "third attempt"}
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


_CVXPY_STATUS = {
    cp.OPTIMAL_INACCURATE: Status.INACCURATE,
    cp.INFEASIBLE_INACCURATE: Status.INACCURATE,
    cp.UNBOUNDED_INACCURATE: Status.INACCURATE,
    cp.INFEASIBLE: Status.INFEASIBLE,
    cp.UNBOUNDED: Status.SOLVER_ERROR,
    cp.USER_LIMIT: Status.ITERATION_LIMIT,
    cp.SOLVER_ERROR: Status.SOLVER_ERROR,
    _UNVERIFIED: Status.INACCURATE,
}


_highs_banner_silenced = False


def _silence_highs_banner() -> None:
    """Lets HiGHS print its start-up banner into /dev/null, once per process.

    highspy prints "Running HiGHS ..." to the C-level stdout when the process builds its first
    ``Highs`` object, before any option can turn output off, and cvxpy builds one on every
    solve; the banner would then land in the middle of a caller's output (``limbsim solve
    --json`` would not be JSON). This builds that first object with file descriptor 1 pointed
    at /dev/null (C's buffers flushed before it is restored); later objects print nothing, and
    cvxpy's own ``verbose=False`` keeps the solves quiet.
    """
    global _highs_banner_silenced
    if _highs_banner_silenced:
        return
    _highs_banner_silenced = True
    try:
        import highspy
    except ImportError:  # cvxpy then cannot offer HIGHS either
        return
    import ctypes
    import os
    import sys

    try:
        libc_fflush = ctypes.CDLL(None).fflush
    except (OSError, AttributeError):  # no C library to flush (e.g. Windows): flush nothing
        libc_fflush = None
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout at all: the banner goes nowhere anyway
        highspy.Highs()
        return
    try:
        with open(os.devnull, "w", encoding="utf-8") as null:
            os.dup2(null.fileno(), 1)
            try:
                highspy.Highs()
            finally:
                if libc_fflush is not None:
                    libc_fflush(None)
                os.dup2(saved, 1)
    finally:
        os.close(saved)


class ForceSharingProblem:
    """The force-sharing problem of one muscle set, joint set, objective and bounds.

    The cvxpy problem is built once from Parameters (moment arms times ``Fmax``, the required
    torque and, where needed, the per-posture ``F_CE / Fmax`` and ``F_PE / Fmax``) and is DPP, so
    each :meth:`solve` only substitutes numbers. The unknown is ``x = F / Fmax`` and the
    objective is divided by :attr:`objective_scale`; reported quantities are in SI units.

    Args:
        muscle_names: (K,) unique muscle names; the order of every (K,) array.
        joint_names: (J,) unique joint names; the order of every (J,) array.
        fmax_N: (K,) maximal isometric forces [N], > 0.
        pcsa_m2: (K,) physiological cross-sectional areas [m²], > 0 (used by F02).
        objective: an :class:`Objective` or a name accepted by :meth:`Objective.parse`.
        bounds: a :class:`Bounds` or its name.
        activation_exponent: ``p >= 1`` of ``SUM_ACTIVATION_POWER`` (ignored otherwise);
            ``p = 1`` is an LP, ``p = 2`` a QP, other values use power cones (any real ``p``).
        solver: the solver of this formulation, interchangeable: a cvxpy solver name, passed
            explicitly to every solve (default ``"CLARABEL"``, the reference; only cvxpy's
            ``OPTIMAL`` status counts as success); ``"DUAL_NEWTON"``, limbsim's dual Newton
            method for F01-F03 (:class:`limbsim.fast.FastSharing`: exact KKT conditions,
            vectorised in :meth:`solve_batch`; what it does not converge on goes to the cvxpy
            problem), equal to the reference within 1e-6 relative objective (or 1e-12 of the
            objective at 10 % of Fmax, if larger) and 1e-6 N per muscle; or ``"SLSQP"``,
            SciPy's SLSQP, the paper's solver (:func:`solve_slsqp`; ``solver_options`` from
            :data:`SLSQP_OPTIONS`).
        solver_options: keyword options for ``problem.solve`` (default: the solver's own). When
            a solve does not end OPTIMAL it is retried with each option set of
            ``FALLBACK_SOLVER_OPTIONS[solver]`` in turn, merged over these, if the solver has
            an entry. A point reported OPTIMAL that misses equilibrium by more than
            ``INFEASIBILITY_TOL_NM`` or leaves the bounds by more than 1e-6 Fmax is rejected
            (and retried) like a failure.
        polish: refine each optimum of a smooth objective (not the LPs: min-max, or the
            activation objective with ``p = 1``; nor ``1 < p < 2``, whose curvature is unbounded
            at ``a = 0``) by Newton's method on the active set found by the interior-point
            solver. Without it, forces are accurate to ~1e-5 relative for Σσ³
            (power cones) and ~1e-8 otherwise, and muscles whose optimum is ``F = 0`` sit at
            ~1e-3..1 N; with it, both are at round-off, bound multipliers are exact, and the
            polish is used only when it verifies (within bounds, stationary, multipliers of the
            right sign), else the interior-point solution is kept. The message says which.
        reference_solver: the cvxpy solver of the reference problem when ``solver`` is
            ``DUAL_NEWTON`` or ``SLSQP`` (default :data:`REFERENCE_SOLVER`).

    Raises:
        ValueError: bad names, shapes, non-finite or non-positive ``fmax_N``/``pcsa_m2``,
            ``activation_exponent < 1``, or a solver that is not installed or cannot solve this
            objective (e.g. OSQP with ``SUM_CUBED_STRESS``).
    """

    def __init__(
        self,
        *,
        muscle_names: Sequence[str],
        joint_names: Sequence[str],
        fmax_N: Any,
        pcsa_m2: Any,
        objective: Objective | str,
        bounds: Bounds | str = Bounds.PAPER,
        activation_exponent: float = 2.0,
        solver: str = "CLARABEL",
        solver_options: Mapping[str, Any] | None = None,
        polish: bool = True,
        reference_solver: str = REFERENCE_SOLVER,
    ) -> None:
        self._setup = Formulation.create(
            muscle_names, joint_names, fmax_N, pcsa_m2, objective, bounds, activation_exponent
        )
        solver_name = str(solver).upper().replace("-", "_")
        self._method = {DUAL_NEWTON: DUAL_NEWTON, SLSQP: SLSQP}.get(solver_name, "CVXPY")
        self._slsqp_options: dict[str, Any] = {}
        self._dual_newton = None
        if self._method == SLSQP:
            unknown = set(solver_options or {}) - set(SLSQP_OPTIONS)
            if unknown:
                raise ValueError(f"SLSQP takes the options {', '.join(SLSQP_OPTIONS)}; got "
                                 f"{', '.join(sorted(unknown))}.")
            self._slsqp_options = {**SLSQP_OPTIONS, **dict(solver_options or {})}
            solver_options = None
        if self._method == DUAL_NEWTON:
            fast_objectives = dual_newton_method().objectives  # limbsim.fast's, registered
            if self._setup.objective not in fast_objectives:
                raise ValueError(
                    f"The dual Newton solver solves {', '.join(o.name for o in fast_objectives)} "
                    f"(F01-F03); {self._setup.objective.name} needs a cvxpy solver (default "
                    f"CLARABEL).")
        # the cvxpy problem: the solver itself, or (DUAL_NEWTON, SLSQP) the reference that the
        # dual Newton hands its unconverged postures to and that the largest load comes from
        solver_name = solver_name if self._method == "CVXPY" else str(reference_solver).upper()
        if solver_name not in cp.installed_solvers():
            raise ValueError(
                f"Solver {solver!r} is not installed for cvxpy; installed: "
                f"{', '.join(cp.installed_solvers())}, and limbsim's {DUAL_NEWTON} and SciPy's "
                f"{SLSQP}."
            )
        self._solver = solver_name
        if solver_name == "HIGHS":
            _silence_highs_banner()
        self._polish = bool(polish)
        self._solver_options = dict(solver_options or {})
        self._fallback_options = tuple({**self._solver_options, **fallback}
                                       for fallback in FALLBACK_SOLVER_OPTIONS.get(solver_name, ()))
        self._build()
        if self._method == DUAL_NEWTON:
            self._dual_newton = dual_newton_method().build(self)
        try:
            # Compiles the DPP chain once (so the first solve is as fast as the others) and
            # checks that the solver accepts this problem class.
            self._problem.get_problem_data(self._solver)
        except cp.error.SolverError as exc:
            raise ValueError(
                f"Solver {self._solver} cannot solve the {self.objective.name} problem ({exc}); "
                "use CLARABEL, which handles all objectives."
            ) from None

    # ---------------------------------------------------------------- construction

    def _build(self) -> None:
        setup = self._setup
        k, j = len(setup.muscle_names), len(setup.joint_names)
        objective = setup.objective
        x = cp.Variable(k, name="force_over_fmax")
        self._x = x
        self._moment_arms = cp.Parameter((j, k), name="moment_arms_times_fmax_Nm")
        self._torque = cp.Parameter(j, name="required_torque_Nm")
        self._equilibrium = self._moment_arms @ x == self._torque
        constraints = [self._equilibrium]
        self._active = self._passive = self._lower = self._upper = None
        # Bound constraints on x or on the activation a, and whether they are expressed in a.
        self._bounds_on_activation = objective is Objective.SUM_ACTIVATION_POWER
        if objective is Objective.SUM_ACTIVATION_POWER:
            activation = cp.Variable(k, name="activation")
            self._active = cp.Parameter(k, nonneg=True, name="active_force_over_fmax")
            self._passive = cp.Parameter(k, nonneg=True, name="passive_force_over_fmax")
            constraints.append(x == cp.multiply(self._active, activation) + self._passive)
            self._lower_constraint = activation >= 0.0
            self._upper_constraint = activation <= 1.0 if setup.bounds is Bounds.PHYSIOLOGICAL else x <= 1.0
            p = setup.exponent
            if p == 1.0:
                cost = cp.sum(activation)
            elif p == 2.0:
                cost = cp.sum_squares(activation)
            else:
                cost = self._power_epigraph(activation, p, constraints)
        else:
            if setup.bounds is Bounds.PHYSIOLOGICAL:
                self._lower = cp.Parameter(k, nonneg=True, name="lower_force_over_fmax")
                self._upper = cp.Parameter(k, nonneg=True, name="upper_force_over_fmax")
                self._lower_constraint = x >= self._lower
                self._upper_constraint = x <= self._upper
            else:
                self._lower_constraint = x >= 0.0
                self._upper_constraint = x <= 1.0
            weights = setup.weights
            if objective is Objective.SUM_SQUARED_FORCE:
                cost = cp.sum_squares(cp.multiply(weights, x))
            elif objective is Objective.SUM_CUBED_STRESS:
                cost = self._power_epigraph(cp.multiply(weights, x), 3.0, constraints)
            elif objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
                cost = cp.sum_squares(x)
            else:
                peak = cp.Variable(name="max_force_over_fmax")
                constraints.append(x <= peak)
                cost = peak
        constraints += [self._lower_constraint, self._upper_constraint]
        self._problem = cp.Problem(cp.Minimize(cost), constraints)

    @staticmethod
    def _power_epigraph(expression: cp.Expression, power: float, constraints: list) -> cp.Expression:
        """Returns sum t with t_k >= |expression_k|^power, as 3-D power cones.

        ``t^(1/p) 1^(1-1/p) >= |z|`` is one power cone per muscle. Unlike ``cp.power``, it adds no
        hidden ``z >= 0`` domain constraint, which would take part of the lower-bound multiplier
        away from the explicit bound (and so from ``lower_bound_dual``); Clarabel also solves it
        more reliably than ``cp.power``'s chain of second-order cones, and ``p`` is used exactly.
        """
        size = expression.shape[0]
        epigraph = cp.Variable(size, name=f"power_{power:g}_epigraph")
        constraints.append(cp.PowCone3D(epigraph, np.ones(size), expression, 1.0 / power))
        return cp.sum(epigraph)

    # ---------------------------------------------------------------- properties

    @property
    def muscle_names(self) -> tuple[str, ...]:
        """(K,) muscle names."""
        return self._setup.muscle_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        """(J,) joint names."""
        return self._setup.joint_names

    @property
    def objective(self) -> Objective:
        """The objective minimised."""
        return self._setup.objective

    @property
    def bounds(self) -> Bounds:
        """The force bounds applied."""
        return self._setup.bounds

    @property
    def solver(self) -> str:
        """The solver every solve uses: a cvxpy solver name, ``DUAL_NEWTON`` or ``SLSQP``."""
        return self._solver if self._method == "CVXPY" else self._method

    @property
    def compiled(self) -> bool:
        """True when the dual Newton solver runs one posture compiled by numba
        (:mod:`limbsim.fast_one`); False for its numpy path and for every other solver."""
        return bool(self._dual_newton is not None and self._dual_newton.compiled)

    @property
    def reference_solver(self) -> str:
        """The cvxpy solver of the reference problem (the solver itself for a cvxpy solver)."""
        return self._solver

    @property
    def objective_scale(self) -> float:
        """SI objective per unit of the scaled objective the solver sees (N², Pa³ or 1)."""
        return self._setup.scale

    @property
    def formulation(self) -> Formulation:
        """The validated numbers the cvxpy problem is built from (see :class:`Formulation`)."""
        return self._setup

    @property
    def cvxpy_problem(self) -> cp.Problem:
        """The underlying cvxpy problem (for inspection, e.g. ``is_dpp()``)."""
        return self._problem

    def is_dpp(self) -> bool:
        """True when the cvxpy problem follows the DPP rules (it always should)."""
        return self._problem.is_dpp()

    # ---------------------------------------------------------------- solving

    def solve(
        self,
        moment_arms_m: Any,
        required_torque_Nm: Any,
        *,
        active_force_N: Any = None,
        passive_force_N: Any = None,
        load_torque_per_newton_Nm: Any = None,
        load_N: float | None = None,
    ) -> SharingResult:
        """Solves for the muscle forces of one posture and load.

        An infeasible load is a result, not an exception: ``status`` is ``INFEASIBLE``,
        ``deficit_Nm`` says which joint lacks how much torque, and when the load direction is
        given, ``max_load_scale`` is the largest load that can be held.

        Args:
            moment_arms_m: (J, K) moment arms [m], positive = the muscle flexes the joint.
            required_torque_Nm: (J,) torque the muscles must supply [N·m], positive = flexion,
                including ``load_N * load_torque_per_newton_Nm`` if a load is given.
            active_force_N: (K,) ``F_CE(l)`` [N] ``>= 0``, needed for ``SUM_ACTIVATION_POWER``
                or ``Bounds.PHYSIOLOGICAL``; ignored otherwise. A muscle with ``F_CE = 0`` is
                held at its passive force there (:meth:`Formulation.force_bounds`).
            passive_force_N: (K,) ``F_PE(l)`` [N] ``>= 0``, needed in the same cases.
            load_torque_per_newton_Nm: (J,) torque the muscles must supply per newton of external
                load [N·m/N]; only used to compute ``max_load_scale`` when infeasible.
            load_N: the load [N] included in ``required_torque_Nm``; give it with the direction.

        Returns:
            The result; ``result.success`` tells whether the forces are valid.

        Raises:
            ValueError: wrong shapes (expected and got are named), NaN/inf entries, negative
                forces, missing ``active_force_N``/``passive_force_N`` where they are needed, or
                only one of ``load_torque_per_newton_Nm`` and ``load_N``.
        """
        state = dict(active_force_N=active_force_N, passive_force_N=passive_force_N,
                     load_torque_per_newton_Nm=load_torque_per_newton_Nm, load_N=load_N)
        if self._dual_newton is not None:
            return self._dual_newton.solve(moment_arms_m, required_torque_Nm, **state)
        if self._method == SLSQP:
            setup = self._setup
            return solve_slsqp(moment_arms_m, required_torque_Nm, muscle_names=setup.muscle_names,
                               joint_names=setup.joint_names, fmax_N=setup.fmax, pcsa_m2=setup.pcsa,
                               objective=setup.objective, bounds=setup.bounds,
                               activation_exponent=setup.exponent,
                               **self._slsqp_options, **state)
        return self._solve_cvxpy(moment_arms_m, required_torque_Nm, **state)

    def solve_batch(self, moment_arms_m: Any, required_torque_Nm: Any, *,
                    active_force_N: Any = None, passive_force_N: Any = None,
                    load_torque_per_newton_Nm: Any = None, load_N: Any = None) -> "SharingBatch":
        """Solves N postures; row i equals :meth:`solve` of row i.

        The dual Newton solver runs vectorised over the postures; the other solvers solve them
        one by one.

        Args:
            moment_arms_m: (N, J, K) moment arms [m].
            required_torque_Nm: (N, J) torques the muscles must supply [N·m].
            active_force_N, passive_force_N: (N, K) ``F_CE(l)`` and ``F_PE(l)`` [N], where the
                objective or the bounds need them.
            load_torque_per_newton_Nm: (N, J) torque per newton of load, with ``load_N`` (N,)
                (NaN rows: no load), for the largest holdable load of infeasible rows.

        Returns:
            The results, one row per posture.

        Raises:
            ValueError: wrong shapes (expected and got), non-finite entries, as :meth:`solve`.
        """
        if self._dual_newton is not None:
            return self._dual_newton.solve_batch(
                moment_arms_m, required_torque_Nm, active_force_N=active_force_N,
                passive_force_N=passive_force_N,
                load_torque_per_newton_Nm=load_torque_per_newton_Nm, load_N=load_N)
        started = time.perf_counter()
        j, k = len(self._setup.joint_names), len(self._setup.muscle_names)
        arms = np.asarray(moment_arms_m, dtype=float)
        if arms.ndim != 3 or arms.shape[1:] != (j, k):
            raise ValueError(f"moment_arms_m must have shape (N, {j}, {k}) = postures x joints x "
                             f"muscles, metres; got {arms.shape}.")
        n = arms.shape[0]

        def row(value: Any, i: int) -> Any:
            return None if value is None else np.asarray(value, dtype=float)[i]

        results = []
        for i in range(n):
            per_newton, load = row(load_torque_per_newton_Nm, i), row(load_N, i)
            if load is not None and not np.isfinite(load):  # a NaN row: no load
                per_newton = load = None
            results.append(self.solve(arms[i], np.asarray(required_torque_Nm, dtype=float)[i],
                                      active_force_N=row(active_force_N, i),
                                      passive_force_N=row(passive_force_N, i),
                                      load_torque_per_newton_Nm=per_newton,
                                      load_N=None if load is None else float(load)))
        return SharingBatch.from_results(results, self._setup.objective,
                                         solve_time_s=time.perf_counter() - started)

    def _solve_cvxpy(
        self,
        moment_arms_m: Any,
        required_torque_Nm: Any,
        *,
        active_force_N: Any = None,
        passive_force_N: Any = None,
        load_torque_per_newton_Nm: Any = None,
        load_N: float | None = None,
    ) -> SharingResult:
        """:meth:`solve` with the cvxpy problem (the reference of the other solvers)."""
        started = time.perf_counter()
        setup = self._setup
        posture = setup.posture(
            moment_arms_m, required_torque_Nm, active_force_N, passive_force_N, load_torque_per_newton_Nm, load_N
        )
        if np.any(posture.lower > posture.upper):
            return setup.failure_result(
                posture, Status.INFEASIBLE, "", solver=self._solver, iterations=0, started=started
            )
        fmax = setup.fmax
        self._moment_arms.value = posture.moment_arms * fmax
        self._torque.value = posture.torque
        if self._active is not None:
            self._active.value = posture.active / fmax
            self._passive.value = posture.passive / fmax
        if self._lower is not None:
            self._lower.value = posture.lower / fmax
            self._upper.value = posture.upper / fmax
        attempts = [self._solver_options, *self._fallback_options]
        details = []
        cvx_status = None
        for attempt, options in enumerate(attempts):
            if attempt >= 2 and cvx_status == cp.INFEASIBLE:
                break  # infeasible again on the retry: believe it (failure_result checks with an LP)
            cvx_status, detail = self._run(options)
            if cvx_status == cp.OPTIMAL:
                forces, dual, lower_dual, upper_dual, polish_note = self._read_optimum(posture)
                flaw = _unverified_optimum(setup, posture, forces)
                if flaw is None:
                    # Within the bounds exactly (an interior point may sit ~1e-8 Fmax outside:
                    # never a negative force), then equilibrium and optimality checked again.
                    forces = np.clip(forces, posture.lower, posture.upper)
                    flaw = (_unverified_optimum(setup, posture, forces)
                            or _short_of_optimal(setup, posture, forces, dual, lower_dual, upper_dual))
                if flaw is None:
                    if setup.outside_holdable_loads(posture, forces):
                        return setup.failure_result(posture, Status.INFEASIBLE, "", solver=self._solver,
                                                    iterations=0, started=started)
                    break
                # Seen with Clarabel on Σσ³ at loads just beyond what can be held: "optimal"
                # with forces far outside their bounds. Such a point is not a solution.
                cvx_status = _UNVERIFIED
                detail = f"cvxpy/{self._solver} returned 'optimal', but {flaw}; the point is rejected."
            details.append(detail)
        stats = self._problem.solver_stats
        iterations = int(stats.num_iters) if stats is not None and stats.num_iters is not None else 0
        if cvx_status != cp.OPTIMAL:
            detail = details[0] + "".join(
                f" Retried with {options}: {d}" for options, d in zip(attempts[1:], details[1:])
            )
            return setup.failure_result(
                posture,
                _CVXPY_STATUS.get(cvx_status, Status.SOLVER_ERROR),
                detail,
                solver=self._solver,
                iterations=iterations,
                started=started,
            )
        message = f"{self._solver} solved the problem to optimality in {iterations} iterations"
        if attempt > 0:
            message += f" ({_ORDINALS.get(attempt + 1, f'attempt {attempt + 1}')}, with {options})"
        message += polish_note
        residual = posture.moment_arms @ forces - posture.torque
        return SharingResult(
            muscle_names=setup.muscle_names,
            joint_names=setup.joint_names,
            forces_N=forces,
            objective=setup.objective,
            objective_value=setup.value(forces, posture),
            status=Status.OPTIMAL,
            message=message + ".",
            solver=self._solver,
            iterations=iterations,
            required_torque_Nm=posture.torque,
            residual_Nm=residual,
            dual_Nm=dual,
            solve_time_s=time.perf_counter() - started,
            deficit_Nm=np.zeros(len(setup.joint_names)),
            lower_bound_N=posture.lower,
            upper_bound_N=posture.upper,
            lower_bound_dual=lower_dual,
            upper_bound_dual=upper_dual,
        )

    def _read_optimum(
        self, posture: _Posture
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
        """Forces, equilibrium and bound duals in SI units from the solved cvxpy problem,
        polished where the objective allows; the last item says how the polish went."""
        setup = self._setup
        fmax = setup.fmax
        forces = fmax * np.asarray(self._x.value, dtype=float)
        scale = setup.scale
        # cvxpy's Lagrangian is f + nu^T (A x - tau), so d f*/d tau = -nu.
        dual = -scale * np.asarray(self._equilibrium.dual_value, dtype=float)
        lower_dual = np.asarray(self._lower_constraint.dual_value, dtype=float)
        upper_dual = np.asarray(self._upper_constraint.dual_value, dtype=float)
        # Bound duals per unit of x (or of a) -> per newton: x = F / Fmax, a = (F - F_PE) / F_CE.
        lower_per = posture.active if self._bounds_on_activation else fmax
        upper_per = posture.active if (self._bounds_on_activation and setup.bounds is Bounds.PHYSIOLOGICAL) else fmax
        with np.errstate(divide="ignore", invalid="ignore"):
            lower_dual = scale * lower_dual / lower_per
            upper_dual = scale * upper_dual / upper_per
        # Σa^p's bounds are on a, which a muscle without active force does not move: it is
        # held at F = F_PE, and the multiplier of that bound is what stationarity leaves.
        held = (posture.lower >= posture.upper) & self._bounds_on_activation
        if np.any(held):
            reduced = setup.gradient(forces, posture) - posture.moment_arms.T @ dual
            lower_dual = np.where(held, np.maximum(reduced, 0.0), lower_dual)
            upper_dual = np.where(held, np.maximum(-reduced, 0.0), upper_dual)
        note = ""
        if self._polish and setup.polishable:
            polished = _polish(setup, posture, forces, dual, lower_dual, upper_dual)
            if polished is None:
                note = "; the active-set polish did not verify, so the solver's point is kept"
            else:
                forces, dual, lower_dual, upper_dual = polished
                note = "; polished by Newton steps on its active set"
        return forces, dual, lower_dual, upper_dual, note

    def _run(self, options: Mapping[str, Any]) -> tuple[str, str]:
        """Runs the solver once; returns cvxpy's status and a sentence describing it."""
        try:
            # warm_start=False: cvxpy would otherwise update the cached Clarabel solver in place,
            # which keeps the first posture's equilibration and makes results depend on history.
            # np.errstate: on an infeasible problem cvxpy evaluates the objective at the solver's
            # certificate point, whose huge entries overflow; that value is never used (only an
            # OPTIMAL status whose point passes the equilibrium and bound checks is accepted).
            with warnings.catch_warnings(), np.errstate(over="ignore", invalid="ignore"):
                # An inaccurate solve is reported in the result's status and message instead.
                warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
                self._problem.solve(solver=self._solver, warm_start=False, **options)
        except cp.error.SolverError as exc:
            return cp.SOLVER_ERROR, f"cvxpy/{self._solver} raised: {str(exc).rstrip('.')}."
        return self._problem.status, f"cvxpy/{self._solver} returned {self._problem.status!r}."

    def kkt_residual(
        self,
        result: SharingResult,
        moment_arms_m: Any,
        *,
        active_force_N: Any = None,
        passive_force_N: Any = None,
    ) -> KKTResidual:
        """Measures how well a successful result satisfies the KKT conditions of this problem.

        For the smooth objectives ``g = grad f(F)`` (SI units). For ``MIN_MAX_NORMALIZED_FORCE``
        the epigraph form ``min t s.t. F_k / Fmax_k <= t`` has multipliers
        ``nu_k = Fmax_k (A^T y + lam_lo - lam_up)_k`` that must satisfy ``nu >= 0``,
        ``sum nu = 1`` and ``nu_k (t - F_k / Fmax_k) = 0``; ``stationarity`` then reports
        ``|sum nu - 1|`` and ``max(-nu)``, and ``complementarity`` includes ``nu_k (t - x_k)``.

        Args:
            result: a successful result of this problem (or of :func:`solve_slsqp` with the same
                setup).
            moment_arms_m: (J, K) moment arms used for the solve [m].
            active_force_N: (K,) ``F_CE`` used for the solve, where needed.
            passive_force_N: (K,) ``F_PE`` used for the solve, where needed.

        Returns:
            The residuals (see :class:`KKTResidual`).

        Raises:
            ValueError: the result did not succeed, or the inputs are invalid.
        """
        if not result.success:
            raise ValueError(f"KKT residuals need a successful result; this one is {result.status.name}.")
        setup = self._setup
        posture = setup.posture(
            moment_arms_m, result.required_torque_Nm, active_force_N, passive_force_N, None, None
        )
        posture = dataclasses.replace(posture, lower=result.lower_bound_N, upper=result.upper_bound_N)
        return _kkt_residual(setup, posture, result.forces_N, result.dual_Nm, result.lower_bound_dual,
                             result.upper_bound_dual)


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


# --------------------------------------------------------------------------- SLSQP reference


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
