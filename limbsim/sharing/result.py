"""The results of force sharing: :class:`Status`, one posture's :class:`SharingResult`, N
postures' :class:`SharingBatch` (with :class:`Outcome`) and :class:`KKTResidual` (units and signs:
:mod:`limbsim.sharing`)."""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping, Sequence

import numpy as np

from limbsim.arrays import frozen_float_array as _frozen_array
from limbsim.sharing.methods import dual_newton_method
from limbsim.sharing.objectives import Objective

__all__ = ["Status", "SharingResult", "Outcome", "SharingBatch", "KKTResidual"]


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
            outside it; see :mod:`limbsim.sharing.load_interval`); None when ``max_load_scale`` is.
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

    * ``NEWTON``: the dual Newton method converged (``solver`` is :data:`limbsim.statics.batched.SOLVER_NAME`).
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
        solvers: row -> solver for every row not solved by :data:`limbsim.statics.batched.SOLVER_NAME`.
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
