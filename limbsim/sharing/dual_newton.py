"""The dual Newton method of force sharing (``ForceSharingProblem(solver=DUAL_NEWTON)``), equal to
the cvxpy reference, for one posture or a batch.

:class:`FastSharing` solves the force-sharing problem of a
:class:`~limbsim.sharing.ForceSharingProblem` -- the cvxpy formulation stays the model and the
reference -- for the separable objectives F01 ``ΣF²``, F02 ``Σ(F/PCSA)³`` and F03
``Σ(F/Fmax)²`` with box bounds, by a damped Newton method on the ``J``-dimensional dual, written
once in :mod:`limbsim.sharing.dual_newton_kernels`: compiled by numba where it is installed (one
posture inside :mod:`limbsim.solve.fast_one`'s single call, a batch posture after posture), else run
over numpy. (Moved here from :mod:`limbsim.statics.batched`, which re-exports its names.)

The dual method, in the reference's scaled unknowns ``x = F / Fmax`` and scaled objective
``Σ c_k x_k^p`` (``p = 2`` for F01 and F03, ``p = 3`` for F02; ``c`` from the cvxpy problem's
weights): for a dual vector ``ν`` (J,) each muscle's Lagrangian term
``c x^p - (Ãᵀν)_k x`` is minimised over ``[lo_k, hi_k]`` in closed form,

    x_k(ν) = clip(s_k / (2 c_k), lo_k, hi_k)               p = 2,   s = Ãᵀν
    x_k(ν) = clip(sqrt(max(s_k, 0) / (3 c_k)), lo_k, hi_k)  p = 3,

and ``ν`` is found by maximising the concave dual ``g(ν)``, whose gradient is the equilibrium
residual ``τ - Ã x(ν)``: Newton steps with the Jacobian ``Ã diag(dx/ds) Ãᵀ`` over the free
muscles, a line search on ``g`` (curvature condition on its directional derivative), and a
Farkas certificate for loads that cannot be held. At convergence ``x(ν)`` satisfies every KKT
condition except equilibrium exactly (it is within bounds and minimises the Lagrangian by
construction), and equilibrium to ``EQUILIBRIUM_RTOL``. Postures that are certified
infeasible get the reference's own infeasibility analysis (the deficit LP and the largest load);
postures that do not converge within ``NEWTON_MAX_ITERATIONS`` are solved by the cvxpy
reference; both are recorded per posture (``fallback``). The results equal the reference's
within 1e-6 relative objective (or 1e-12 of the objective at 10 % of Fmax, if larger) and 1e-6 N
per muscle (:data:`FAST_EQUALS_REFERENCE`; the floor matters only at torques near zero, see
:data:`FAST_EQUALS_REFERENCE_ATOL`; tested on grids of postures and loads, including light
loads in low-torque postures, torques of 1e-6 N·m and loads 1e-5 either side of the largest
holdable load; nearer to it the reference's interior point balances the torque only to ~1e-6
N·m, and where its polish does not verify, its forces may differ by more, while the objective
stays within 1e-6: see tests/test_single_posture.py).

The other objectives stay with cvxpy: OpenSim's activation power ``Σ a^p`` (separable too, but
for any real ``p >= 1``, including the linear programme ``p = 1``) and AnyBody's min-max (a
linear programme whose forces are not unique); :class:`limbsim.solve.posture_solver.PostureSolver` with
``backend="fast"`` keeps the cvxpy problem for them, and its results name the cvxpy solver.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import limbsim.solve.fast_one as fast_one
from limbsim.sharing.formulation import OPTIMALITY_ATOL, OPTIMALITY_RTOL
import limbsim.sharing.dual_newton_kernels as kernels_module
from limbsim.sharing.dual_newton_kernels import (CERTIFIED as _CERTIFIED, EQUILIBRIUM_RTOL,
                                                 NEWTON as _NEWTON, NEWTON_MAX_ITERATIONS,
                                                 NOT_CONVERGED as _NOT_CONVERGED, newton_params,
                                                 numpy_kernels)
from limbsim.sharing.holdable import _LOAD_HEADROOM  # the reference's own margin (outside_holdable_loads)
from limbsim.sharing.holdable import holds_load_either_side
from limbsim.sharing.objectives import Bounds, Objective
from limbsim.sharing.methods import DualNewtonMethod, register_dual_newton
from limbsim.sharing.problem import ForceSharingProblem
from limbsim.sharing.result import _CODE, _OPTIMAL_CODE  # the batch's status codes
from limbsim.sharing.result import Outcome, SharingBatch, SharingResult, Status

__all__ = [
    "DEFAULT_CHUNK",
    "EQUILIBRIUM_RTOL",
    "FAST_EQUALS_REFERENCE",
    "FAST_EQUALS_REFERENCE_ATOL",
    "FAST_EQUALS_REFERENCE_FORCE_N",
    "FAST_EQUALS_REFERENCE_RTOL",
    "FAST_OBJECTIVES",
    "FastSharing",
    "NEWTON_MAX_ITERATIONS",
    "SOLVER_NAME",
]

SOLVER_NAME = "limbsim-dual-newton"
"""``SharingResult.solver`` of a posture solved by :class:`FastSharing`'s own method."""

FAST_OBJECTIVES = (Objective.SUM_SQUARED_FORCE, Objective.SUM_CUBED_STRESS,
                   Objective.SUM_SQUARED_NORMALIZED_FORCE)
"""Objectives :class:`FastSharing` solves (F01, F02, F03); the others need cvxpy."""

FAST_EQUALS_REFERENCE_RTOL = OPTIMALITY_RTOL
"""Relative objective difference allowed between the fast backend and the reference: the
reference's own promise for OPTIMAL (``limbsim.sharing.OPTIMALITY_RTOL``, 1e-6); the fast
method itself satisfies its KKT conditions by construction, and equilibrium to
``EQUILIBRIUM_RTOL`` of the muscles' capacity."""

FAST_EQUALS_REFERENCE_ATOL = OPTIMALITY_ATOL
"""The absolute floor of ``FAST_EQUALS_REFERENCE_RTOL``, as a fraction of the objective with
every muscle at 10 % of Fmax (``Formulation.reference_value``): the reference's own
(``limbsim.sharing.OPTIMALITY_ATOL``, 1e-12). Needed at torques near zero: the fast method
balances the torque to ``EQUILIBRIUM_RTOL`` of the capacity (~1e-10 N·m) whatever the torque, so
where a body moment leaves 1e-6 N·m to supply its objective differs from the exact one by ~1e-4
relative (seen on the paper arm with the wrist balanced, at (0.3, 1.0, 0.2) rad: F02 1.17715e-5
against 1.17726e-5 Pa³, residual 2.9e-11 N·m; at 4.3e-5 N·m ~1e-6), while the floor is ~1e3 Pa³
there."""

FAST_EQUALS_REFERENCE_FORCE_N = 1e-6
"""Force difference allowed per muscle between the fast backend and the reference [N]: both
are polished to round-off (observed <= 5e-8 N)."""

FAST_EQUALS_REFERENCE = ("within 1e-6 relative objective (or 1e-12 of the objective at 10 % of "
                         "Fmax, if larger) and 1e-6 N per muscle")
"""The one statement of how equal the fast backend is to the reference, used word for word in
the README, ``limbsim batch --help`` and the docstrings (tests check that it is)."""

DEFAULT_CHUNK = 2048
"""Postures per MuJoCo batch call and per Newton sweep: large enough that Python's overhead
per call is far below the work (2048 postures are ~40 ms of MuJoCo), small enough that a
chunk's arrays (~4 MB) stay in cache-sized blocks and memory does not grow with N."""

_CONVERGED_MESSAGE = (f"{SOLVER_NAME}: converged; KKT conditions hold to round-off "
                      f"(equilibrium within {EQUILIBRIUM_RTOL:g} of the muscles' capacity).")


def _trusted_result(**fields: Any) -> SharingResult:
    """A SharingResult of arrays made for it, without ``__post_init__``'s checks and copies
    (~10 µs of a single solve): every field given, each (K,)/(J,) array float, of the right
    shape, owned by nobody else (the solve made it, or it is read-only already); each is made
    read-only here."""
    for value in fields.values():
        if type(value) is np.ndarray:
            value.setflags(write=False)
    res = object.__new__(SharingResult)
    vars(res).update(fields)
    return res


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def converged_result(common: dict[str, Any], out: np.ndarray, tau: np.ndarray | None,
                     value: float, iterations: int, lower: np.ndarray, upper: np.ndarray,
                     solve_time_s: float) -> SharingResult:
    """The SharingResult of a posture the compiled kernel solved, from the kernel's one output
    array ``out`` (read-only; see :func:`limbsim.solve.fast_one.solve_one`), the torque ``tau``
    (J,) it was given (read-only; None: the torque ends ``out``, as
    :func:`~limbsim.solve.fast_one.solve_rows` puts it), the bounds (K,) [N] (read-only) and
    ``common``, the fields every converged result of a :class:`FastSharing` shares. Its
    arrays are views of ``out``: no checks and no copies (the hot path; the fast one-posture
    path's :class:`~limbsim.solve.posture_result.PostureSolution` builds it when its
    ``sharing`` is first read)."""
    k, j = lower.shape[0], len(common["joint_names"])
    if tau is None:
        tau = out[4 * k + 2 * j:]
    res = object.__new__(SharingResult)
    fields = vars(res)
    fields.update(common)
    fields.update(forces_N=out[:k], objective_value=float(value), iterations=int(iterations),
                  required_torque_Nm=tau, residual_Nm=out[4 * k:4 * k + j],
                  dual_Nm=out[4 * k + j:4 * k + 2 * j], solve_time_s=solve_time_s,
                  lower_bound_N=lower, upper_bound_N=upper,
                  lower_bound_dual=out[k:2 * k], upper_bound_dual=out[2 * k:3 * k])
    return res


class FastSharing:
    """The force-sharing problem of a :class:`~limbsim.sharing.ForceSharingProblem`, solved fast.

    It reads the problem's muscle set, joint set, weights, scale and bounds -- the numbers its
    cvxpy objective and constraints are built from -- and solves the same problem by the dual
    Newton method of the module docstring. The cvxpy problem stays the reference: postures that
    Newton does not solve go to it, and infeasible ones to its deficit LP. Its results equal the
    reference's within 1e-6 relative objective (or 1e-12 of the objective at 10 % of Fmax, if
    larger) and 1e-6 N per muscle.

    Args:
        problem: the cvxpy formulation, with an objective in :data:`FAST_OBJECTIVES`.
        chunk_size: postures per Newton sweep in :meth:`solve_batch`.

    Raises:
        ValueError: the problem's objective is not one of :data:`FAST_OBJECTIVES`.
    """

    def __init__(self, problem: ForceSharingProblem, *, chunk_size: int = DEFAULT_CHUNK) -> None:
        if problem.objective not in FAST_OBJECTIVES:
            raise ValueError(
                f"FastSharing solves {', '.join(o.name for o in FAST_OBJECTIVES)}; the problem's "
                f"objective is {problem.objective.name}, whose terms are not a power of one "
                f"muscle's force: solve it with the ForceSharingProblem itself.")
        if not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
            raise ValueError(f"chunk_size must be a positive integer; got {chunk_size!r}.")
        self.problem = problem
        self.chunk_size = int(chunk_size)
        # The validated formulation the cvxpy problem was built from (weights, scale, bounds).
        self._setup = problem.formulation
        setup = self._setup
        # cvxpy minimises Σ (w x)^p (F01, F02) or Σ x² (F03, w = 1): c = w^p, p = 3 or 2
        self._p = 3.0 if setup.objective is Objective.SUM_CUBED_STRESS else 2.0
        # the single-posture path's constants, computed once (see _solve_posture)
        self._fmax = np.ascontiguousarray(setup.fmax, dtype=float)
        self._pcsa = np.ascontiguousarray(setup.pcsa, dtype=float)
        self._c = np.ascontiguousarray(np.asarray(setup.weights, dtype=float) ** self._p)
        self._scale = float(setup.scale)
        self._code = FAST_OBJECTIVES.index(setup.objective)
        self._loaded_kernels: fast_one.Kernels | None | bool = False  # False: not yet asked
        self._params = newton_params()
        # the fields every converged single result shares (the deficit's zeros read-only)
        self._converged = dict(muscle_names=setup.muscle_names, joint_names=setup.joint_names,
                               objective=setup.objective, status=Status.OPTIMAL,
                               message=_CONVERGED_MESSAGE, solver=SOLVER_NAME,
                               max_load_scale=None, min_load_scale=None,
                               deficit_Nm=_frozen(np.zeros(len(setup.joint_names))))
        # Bounds.PAPER: the force bounds (N) and their scaled x = F / Fmax, read-only, shared by
        # every posture (PostureSolver passes them; _solve_posture then divides nothing)
        self.paper_bounds_N: tuple[np.ndarray, np.ndarray] | None = None
        self._paper_x: tuple[np.ndarray, np.ndarray] | None = None
        if setup.bounds is Bounds.PAPER:
            lower, upper = setup.force_bounds(None, None)
            self.paper_bounds_N = (_frozen(lower), _frozen(upper))
            self._paper_x = (_frozen(lower / self._fmax), _frozen(upper / self._fmax))
        self._packed = None  # Bounds.PAPER: solve_packed's muscles and params
        if self._paper_x is not None:
            self._packed = (
                np.ascontiguousarray(np.stack([self._fmax, self._pcsa, self._c, *self._paper_x,
                                               *self.paper_bounds_N])),
                np.concatenate([[self._p, float(self._code), self._scale], self._params]))

    @property
    def objective(self) -> Objective:
        return self._setup.objective

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self._setup.muscle_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._setup.joint_names

    # ------------------------------------------------------------------ single posture

    def solve(self, moment_arms_m: Any, required_torque_Nm: Any, *, active_force_N: Any = None,
              passive_force_N: Any = None, load_torque_per_newton_Nm: Any = None,
              load_N: float | None = None) -> SharingResult:
        """Solves one posture; arguments, result and errors as
        :meth:`ForceSharingProblem.solve <limbsim.sharing.ForceSharingProblem.solve>`.

        ``solver`` is :data:`SOLVER_NAME` and ``iterations`` the Newton iterations, unless the
        posture went to the reference (then its solver and iterations). With numba installed
        the Newton iterations and the post-processing run compiled
        (:mod:`limbsim.solve.fast_one`, :attr:`compiled`), else in numpy; both are the same method.
        """
        started = time.perf_counter()
        posture = self._setup.posture(moment_arms_m, required_torque_Nm, active_force_N,
                                      passive_force_N, load_torque_per_newton_Nm, load_N)
        return self._solve_posture(posture, started)

    @property
    def compiled(self) -> bool:
        """True when :meth:`solve` runs the numba kernels of :mod:`limbsim.solve.fast_one` (numba
        installed and ``LIMBSIM_NUMBA`` not 0), False when it runs numpy. Asking loads the
        kernels (see :attr:`_kernels`)."""
        return self._kernels is not None

    @property
    def _kernels(self) -> fast_one.Kernels | None:
        """The compiled kernels, loaded on the first solve or batch (not when built); None
        without numba or with ``LIMBSIM_NUMBA=0`` (then the kernels' numpy binding runs)."""
        if self._loaded_kernels is False:
            self._loaded_kernels = fast_one.kernels()
        return self._loaded_kernels

    def _solve_posture(self, posture, started: float, bounds_ordered: bool = False
                       ) -> SharingResult | None:
        """:meth:`solve` of a posture as ``Formulation.posture`` returns it.

        With ``bounds_ordered`` the caller knows that ``lower <= upper`` (its bounds are
        :attr:`paper_bounds_N`, or F_PE and F_PE + F_CE with F_CE >= 0). The compiled path
        checks that the moment arms, torques and load direction are finite itself and returns
        None when one is not (the caller then validates through :meth:`solve`, whose error
        names the entry); the numpy path expects a validated posture.
        """
        setup = self._setup
        if not bounds_ordered and np.any(posture.lower > posture.upper):
            return self._reference(posture, _NOT_CONVERGED, 0, started)
        fmax = self._fmax
        if self._paper_x is not None and posture.lower is self.paper_bounds_N[0] \
                and posture.upper is self.paper_bounds_N[1]:
            lo, hi = self._paper_x
        else:
            lo, hi = posture.lower / fmax, posture.upper / fmax
        arms, tau = posture.moment_arms, posture.torque
        loaded = posture.load_direction is not None and posture.load > 0.0
        kernels = self._kernels
        if kernels is not None:
            active = passive = self._fmax  # (activations: not asked for here)
            iterations, outcome, value, more, out = kernels.solve_one(
                arms, fmax, self._pcsa, tau, lo, hi, posture.lower, posture.upper, self._c,
                self._p, self._code, self._scale, posture.load_direction if loaded else tau,
                posture.load * _LOAD_HEADROOM if loaded else 0.0, active, passive,
                self._params)
            if outcome == fast_one.INVALID:
                return None
            if outcome != _NEWTON:
                return self._reference(posture, outcome, iterations, started)
            # beyond the reference's largest holdable load (as the reference decides it)?
            if loaded and not more and setup.outside_holdable_loads(posture, out[:fmax.shape[0]]):
                return setup.failure_result(posture, Status.INFEASIBLE, "", solver=SOLVER_NAME,
                                            iterations=iterations, started=started)
            for bound in (posture.lower, posture.upper):
                bound.setflags(write=False)
            return self._converged_result(out, tau, value, iterations, posture.lower,
                                          posture.upper, started)
        else:
            # An absurd load (~1e300 N) overflows the dual's value; Newton then does not
            # converge and the reference decides, so the overflow is no error.
            with np.errstate(over="ignore", invalid="ignore"):
                x, nu, iterations, outcome = numpy_kernels().newton(
                    arms * fmax, tau, lo, hi, self._c, self._p, tau, False, self._params)
            if outcome != _NEWTON:
                return self._reference(posture, outcome, iterations, started)
            # on a bound, the bound itself (Fmax (lower / Fmax) may be a unit of round-off off)
            forces = np.where(x <= lo, posture.lower, np.where(x >= hi, posture.upper, fmax * x))
            beyond = setup.outside_holdable_loads(posture, forces)
            if not beyond:
                d, ld, ud = self._duals(arms[None], forces[None], nu[None], x[None], lo[None],
                                        hi[None])
                dual, lower_dual, upper_dual = d[0], ld[0], ud[0]
                residual = arms @ forces - tau
                value = setup.value(forces, posture)
        if beyond:
            return setup.failure_result(posture, Status.INFEASIBLE, "", solver=SOLVER_NAME,
                                        iterations=iterations, started=started)
        return _trusted_result(
            muscle_names=setup.muscle_names, joint_names=setup.joint_names, forces_N=forces,
            objective=setup.objective, objective_value=float(value), status=Status.OPTIMAL,
            message=_CONVERGED_MESSAGE, solver=SOLVER_NAME, iterations=int(iterations),
            required_torque_Nm=tau, residual_Nm=residual, dual_Nm=dual,
            solve_time_s=time.perf_counter() - started,
            deficit_Nm=np.zeros(len(setup.joint_names)), max_load_scale=None, min_load_scale=None,
            lower_bound_N=posture.lower, upper_bound_N=posture.upper,
            lower_bound_dual=lower_dual, upper_bound_dual=upper_dual)

    def row_constants(self) -> tuple[Any, ...]:
        """``(fmax, pcsa, c, p, objective code, scale, newton params, load headroom)``: what a
        compiled caller of :func:`limbsim.solve.fast_one.solve_one` passes for this problem, as
        :meth:`_solve_posture` passes it (:mod:`limbsim.solve.mujoco_row_kernel`)."""
        return (self._fmax, self._pcsa, self._c, self._p, self._code, self._scale, self._params,
                _LOAD_HEADROOM)

    def _solve_rows(self, arms: np.ndarray, rows: np.ndarray, required: np.ndarray,
                    per_newton: np.ndarray, active: np.ndarray, passive: np.ndarray,
                    load: float) -> tuple[np.ndarray, int, float] | None:
        """One posture whose inputs a :class:`~limbsim.solve.posture_solver.PostureSolver` made, as
        its statics give them (moment arms and torques from MuJoCo, F_CE and F_PE >= 0 from
        the Hill curves), under Bounds.PAPER with the compiled kernels, in one kernel call
        (:func:`limbsim.solve.fast_one.solve_rows`) and no validation beyond the kernel's
        finiteness check. ``arms`` (Z, K), ``required`` (Z,) and ``per_newton`` (Z,) are every
        joint's (writable float64 arrays); ``rows`` (J,) the balanced joints' indices;
        ``load`` the point loads' total [N] (0: no load, and ``per_newton`` is not read).

        Returns:
            ``(out, iterations, value)``: the kernel's one output array, read-only, with the
            activations (Eq. 13, NaN where F_CE = 0) at ``out[3 K:4 K]`` and the torque of
            the balanced joints at ``out[-J:]``; its iterations and objective value, from
            which :meth:`_converged_parts` builds the result. None where it cannot answer
            alone (no kernels, other bounds, non-finite input, Newton not converged, a load
            that needs the LP): the caller then picks the rows and calls
            :meth:`_solve_posture` or :meth:`solve`.
        """
        kernels = self._kernels
        if kernels is None or self._packed is None:
            return None
        loaded = load > 0.0
        iterations, outcome, value, more, out = kernels.solve_rows(
            arms, rows, required, per_newton, active, passive, *self._packed,
            load * _LOAD_HEADROOM if loaded else 0.0)
        if outcome != _NEWTON or (loaded and not more):
            return None
        out.setflags(write=False)  # and so every view of it
        return out, iterations, value

    def _converged_parts(self, out: np.ndarray, value: float, iterations: int,
                         solve_time_s: float) -> tuple[Any, tuple[Any, ...]]:
        """(:func:`converged_result`, its arguments) of a posture :meth:`_solve_rows` solved
        (Bounds.PAPER): what builds its SharingResult when called, with plain values only (no
        reference to this solver, so that a solution holding it pickles alone)."""
        return converged_result, (self._converged, out, None, value, iterations,
                                  *self.paper_bounds_N, solve_time_s)

    def _converged_result(self, out: np.ndarray, tau: np.ndarray, value: float, iterations: int,
                          lower: np.ndarray, upper: np.ndarray, started: float) -> SharingResult:
        """The result of a posture the compiled kernel solved: ``out`` is its one output array
        (see :func:`limbsim.solve.fast_one.solve_one`), made read-only here with every view of it;
        ``tau`` (J,) the torque it was given, made read-only too; ``lower``, ``upper`` the
        bounds (K,) [N], read-only already. No checks and no copies (the hot path)."""
        out.setflags(write=False)
        tau.setflags(write=False)
        return converged_result(self._converged, out, tau, value, iterations, lower, upper,
                                time.perf_counter() - started)

    def _reference(self, posture, outcome: int, iterations: int, started: float) -> SharingResult:
        """The reference's answer for a posture Newton did not solve.

        Certified infeasible: the reference's own infeasibility analysis (deficit LP, largest
        load), as its solve runs it after Clarabel reports infeasibility; if the LP does not
        confirm it, or Newton did not converge, the cvxpy problem solves the posture.
        """
        setup = self._setup
        if outcome == _CERTIFIED:
            res = setup.failure_result(posture, Status.INFEASIBLE, "", solver=SOLVER_NAME,
                                       iterations=iterations, started=started)
            if res.status is Status.INFEASIBLE:
                return res
        return self.problem._solve_cvxpy(
            posture.moment_arms, posture.torque, active_force_N=posture.active,
            passive_force_N=posture.passive,
            load_torque_per_newton_Nm=posture.load_direction,
            load_N=posture.load)

    def _duals(self, arms: np.ndarray, forces: np.ndarray, nu: np.ndarray, x: np.ndarray,
               lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """SI duals: ``d f*/d τ`` (n, J) and the bound multipliers (n, K) from stationarity."""
        setup = self._setup
        dual = nu * setup.scale
        if setup.objective is Objective.SUM_SQUARED_FORCE:
            gradient = 2.0 * forces
        elif setup.objective is Objective.SUM_CUBED_STRESS:
            gradient = 3.0 * forces * np.abs(forces) / setup.pcsa ** 3
        else:
            gradient = 2.0 * forces / setup.fmax ** 2
        reduced = gradient - (dual[:, None, :] @ arms)[:, 0]
        lower_dual = np.where(x <= lo, np.maximum(reduced, 0.0), 0.0)
        upper_dual = np.where(x >= hi, np.maximum(-reduced, 0.0), 0.0)
        return dual, lower_dual, upper_dual

    # ------------------------------------------------------------------ many postures

    def solve_batch(self, moment_arms_m: Any, required_torque_Nm: Any, *,
                    active_force_N: Any = None, passive_force_N: Any = None,
                    load_torque_per_newton_Nm: Any = None, load_N: Any = None) -> SharingBatch:
        """Solves N postures; row i equals ``solve`` of row i.

        Args:
            moment_arms_m: (N, J, K) moment arms, m.
            required_torque_Nm: (N, J) torque the muscles must supply, N·m.
            active_force_N, passive_force_N: (N, K) ``F_CE(l)`` and ``F_PE(l)``, N; needed for
                ``Bounds.PHYSIOLOGICAL``, ignored otherwise.
            load_torque_per_newton_Nm: (N, J) torque per newton of load, with ``load_N`` (N,)
                the load included in ``required_torque_Nm``: used only for the largest holdable
                load of infeasible rows (NaN rows: no load).

        Returns:
            The results, one row per posture.

        Raises:
            ValueError: wrong shapes (expected and got), non-finite entries (the first is
                named), negative muscle forces, bounds needing F_CE/F_PE that are missing.
        """
        started = time.perf_counter()
        setup = self._setup
        j, k = len(setup.joint_names), len(setup.muscle_names)
        arms = _batch_array(moment_arms_m, "moment_arms_m", (j, k),
                            f"N x J x K = postures x {j} joints x {k} muscles, metres")
        n = arms.shape[0]
        tau = _batch_array(required_torque_Nm, "required_torque_Nm", (j,),
                           "N x J torques [N·m]", n)
        lower, upper = self._batch_bounds(active_force_N, passive_force_N, n)
        direction = load = None
        if (load_torque_per_newton_Nm is None) != (load_N is None):
            raise ValueError("load_torque_per_newton_Nm and load_N go together: give both (the "
                             "torque of a 1 N load per posture, and the load in N already "
                             "included in required_torque_Nm) or neither.")
        if load_N is not None:
            direction = np.array(load_torque_per_newton_Nm, dtype=float)
            load = np.array(load_N, dtype=float)
            if direction.shape != (n, j) or load.shape != (n,):
                raise ValueError(f"load_torque_per_newton_Nm must have shape ({n}, {j}) and load_N "
                                 f"shape ({n},); got {direction.shape} and {load.shape}.")
        fmax = setup.fmax
        forces = np.empty((n, k))
        dual = np.empty((n, j))
        lower_dual = np.empty((n, k))
        upper_dual = np.empty((n, k))
        iterations = np.empty(n, dtype=np.int32)
        outcome = np.empty(n, dtype=np.int8)
        newton_time = 0.0
        # the compiled kernels where numba is there, else the same method over numpy; the
        # constants are read here (tests change them)
        method = self._kernels or numpy_kernels()
        params = newton_params(max_iterations=kernels_module.NEWTON_MAX_ITERATIONS)
        for start in range(0, n, self.chunk_size):
            sl = slice(start, min(start + self.chunk_size, n))
            lo_x = np.ascontiguousarray(lower[sl] / fmax)
            hi_x = np.ascontiguousarray(upper[sl] / fmax)
            at = np.ascontiguousarray(arms[sl] * fmax)  # (n, J, K)
            tic = time.perf_counter()
            with np.errstate(over="ignore", invalid="ignore"):  # absurd loads: as in solve
                x, nu, it, oc = method.newton_many(at, np.ascontiguousarray(tau[sl]), lo_x,
                                                   hi_x, self._c, self._p, False, params)
            newton_time += time.perf_counter() - tic
            forces[sl] = np.where(x <= lo_x, lower[sl], np.where(x >= hi_x, upper[sl], fmax * x))
            dual[sl], lower_dual[sl], upper_dual[sl] = self._duals(arms[sl], forces[sl], nu, x,
                                                                   lo_x, hi_x)
            iterations[sl], outcome[sl] = it, oc
        residual = (arms @ forces[:, :, None])[..., 0] - tau
        value = _objective_values(setup, forces)
        status = np.full(n, _OPTIMAL_CODE, dtype=np.int8)
        deficit = np.zeros((n, j))
        max_load = np.full(n, np.nan)
        min_load = np.full(n, np.nan)
        messages: dict[int, str] = {}
        solvers: dict[int, str] = {}
        final = np.full(n, Outcome.NEWTON, dtype=np.int8)
        tic = time.perf_counter()
        # A converged load just outside the reference's holdable interval is INFEASIBLE, as the
        # reference decides it: rows that cannot prove headroom on both sides by linear algebra
        # get the reference's load LP (Formulation.outside_holdable_loads).
        loaded = np.zeros(n, dtype=bool)
        if load is not None:
            loaded = ((outcome == _NEWTON) & np.isfinite(load) & (np.nan_to_num(load) > 0)
                      & np.all(np.isfinite(direction), axis=1))
        if np.any(loaded):
            rows = np.flatnonzero(loaded)
            sure = holds_load_either_side(arms[rows], tau[rows], direction[rows], forces[rows],
                                   lower[rows], upper[rows], load[rows] * _LOAD_HEADROOM)
            loaded[rows[sure]] = False
        for i in np.flatnonzero(loaded):
            i = int(i)
            posture = setup.posture(
                arms[i], tau[i], None if active_force_N is None else np.asarray(active_force_N)[i],
                None if passive_force_N is None else np.asarray(passive_force_N)[i],
                direction[i], load[i])
            if setup.outside_holdable_loads(posture, forces[i]):
                outcome[i] = _CERTIFIED  # handled below as a certified infeasible posture
        for i in np.flatnonzero(outcome != _NEWTON):
            i = int(i)
            has_load = load is not None and np.isfinite(load[i]) and np.all(np.isfinite(direction[i]))
            posture = setup.posture(
                arms[i], tau[i], None if active_force_N is None else np.asarray(active_force_N)[i],
                None if passive_force_N is None else np.asarray(passive_force_N)[i],
                direction[i] if has_load else None, load[i] if has_load else None)
            res = self._reference(posture, int(outcome[i]), int(iterations[i]), started)
            final[i] = (Outcome.CERTIFIED_INFEASIBLE if res.solver == SOLVER_NAME
                        else Outcome.REFERENCE)
            status[i] = _CODE[res.status]
            messages[i] = res.message
            if res.solver != SOLVER_NAME:
                solvers[i] = res.solver
            iterations[i] = res.iterations
            forces[i], value[i], residual[i], dual[i] = (res.forces_N, res.objective_value,
                                                         res.residual_Nm, res.dual_Nm)
            lower_dual[i], upper_dual[i] = res.lower_bound_dual, res.upper_bound_dual
            deficit[i] = res.deficit_Nm
            if res.max_load_scale is not None:
                max_load[i] = res.max_load_scale
                min_load[i] = res.min_load_scale
        reference_time = time.perf_counter() - tic
        return SharingBatch(
            muscle_names=setup.muscle_names, joint_names=setup.joint_names,
            objective=setup.objective, forces_N=forces, objective_value=value,
            status_code=status, outcome=final, iterations=iterations, required_torque_Nm=tau,
            residual_Nm=residual, dual_Nm=dual, deficit_Nm=deficit, max_load_scale=max_load,
            min_load_scale=min_load,
            lower_bound_N=lower, upper_bound_N=upper, lower_bound_dual=lower_dual,
            upper_bound_dual=upper_dual, messages=messages, solvers=solvers,
            solve_time_s=time.perf_counter() - started, newton_time_s=newton_time,
            reference_time_s=reference_time)

    def _batch_bounds(self, active: Any, passive: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
        setup = self._setup
        k = len(setup.muscle_names)
        if setup.bounds is Bounds.PAPER:
            return (np.broadcast_to(np.zeros(k), (n, k)), np.broadcast_to(setup.fmax, (n, k)))
        if active is None or passive is None:
            raise ValueError(f"{setup.objective.name} with Bounds.PHYSIOLOGICAL needs the Hill-model "
                             f"forces at the current length: pass active_force_N and "
                             f"passive_force_N, each of shape ({n}, {k}) in N.")
        f_ce = _batch_array(active, "active_force_N", (k,), "N x K forces [N]", n)
        f_pe = _batch_array(passive, "passive_force_N", (k,), "N x K forces [N]", n)
        for name, v in (("active_force_N", f_ce), ("passive_force_N", f_pe)):
            if np.any(v < 0):
                i, kk = (int(q) for q in np.argwhere(v < 0)[0])
                raise ValueError(f"{name} must be >= 0 (a force); posture {i}, muscle "
                                 f"{setup.muscle_names[kk]!r} has {v[i, kk]}.")
        return f_pe, f_pe + f_ce


def _batch_array(value: Any, name: str, shape: tuple[int, ...], meaning: str,
                 n: int | None = None) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numeric with shape (N, {', '.join(map(str, shape))}) "
                        f"({meaning}).") from None
    expected = ((n if n is not None else array.shape[0] if array.ndim else 0), *shape)
    if array.shape != expected or array.ndim != len(shape) + 1:
        raise ValueError(f"{name} must have shape ({'N' if n is None else n}, "
                         f"{', '.join(map(str, shape))}) ({meaning}); got shape {array.shape}.")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = tuple(int(v) for v in bad[0])
        raise ValueError(f"{name} contains a non-finite value {array[index]} at index {index}; "
                         f"every entry must be finite.")
    return array


def _objective_values(setup, forces: np.ndarray) -> np.ndarray:
    """(n,) SI objective of each row, as ``Formulation.value`` computes it for one."""
    if setup.objective is Objective.SUM_SQUARED_FORCE:
        return np.sum(forces ** 2, axis=1)
    if setup.objective is Objective.SUM_CUBED_STRESS:
        return np.sum(np.abs(forces / setup.pcsa) ** 3, axis=1)
    return np.sum((forces / setup.fmax) ** 2, axis=1)


# ForceSharingProblem(solver=DUAL_NEWTON) builds this module's solver (sharing does not import it)
register_dual_newton(DualNewtonMethod(FastSharing, FAST_OBJECTIVES, SOLVER_NAME, _CONVERGED_MESSAGE))
