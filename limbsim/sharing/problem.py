"""The one entry point of force sharing, :class:`ForceSharingProblem`, and its cvxpy method: the
problem built once from Parameters (DPP) and solved with Clarabel by default, retried with
:data:`FALLBACK_SOLVER_OPTIONS`, polished and verified; ``solver=DUAL_NEWTON`` and
``solver=SLSQP`` dispatch to :mod:`limbsim.sharing.dual_newton` (registered in
:mod:`limbsim.sharing.methods`) and :mod:`limbsim.sharing.slsqp_method`."""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import cvxpy as cp
import numpy as np

from limbsim.sharing.polish import polish as _polish
from limbsim.sharing.formulation import Formulation, _Posture
from limbsim.sharing.methods import DUAL_NEWTON, dual_newton_method
from limbsim.sharing.objectives import Bounds, Objective
from limbsim.sharing.optimality import (_UNVERIFIED, _kkt_residual, _short_of_optimal,
                                        _unverified_optimum)
from limbsim.sharing.result import KKTResidual, SharingBatch, SharingResult, Status
from limbsim.sharing.slsqp_method import SLSQP, SLSQP_OPTIONS, solve_slsqp

__all__ = ["ForceSharingProblem", "REFERENCE_SOLVER", "FALLBACK_SOLVER_OPTIONS"]

REFERENCE_SOLVER = "CLARABEL"
"""The cvxpy solver of the reference problem behind ``DUAL_NEWTON`` and ``SLSQP``."""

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

_ORDINALS = {2: "second attempt", 3: "third attempt"}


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
            method for F01-F03 (:class:`limbsim.statics.batched.FastSharing`: exact KKT conditions,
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
            fast_objectives = dual_newton_method().objectives  # limbsim.statics.batched's, registered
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
        (:mod:`limbsim.solve.fast_one`); False for its numpy path and for every other solver."""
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
        posture = posture._replace(lower=result.lower_bound_N, upper=result.upper_bound_N)
        return _kkt_residual(setup, posture, result.forces_N, result.dual_Nm, result.lower_bound_dual,
                             result.upper_bound_dual)
