"""Hold a loaded posture: statics from MuJoCo, force sharing, Hill-type activations.

This module composes :mod:`limbsim.statics.mechanics`, :mod:`limbsim.sharing` and the muscle curves
found by name in :mod:`limbsim.model.registry` (the paper's Hill-type curves by default); it adds
no physics. A :class:`PostureSolver` builds the force-sharing
problem once for a model, objective and set of balanced joints, and re-solves it posture by
posture::

    import numpy as np
    import limbsim

    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective="F02")
    sol = solver.solve([0.0, np.pi / 2, 0.0], [limbsim.downward_load(30.0)])
    sol.forces_by_name()["BIClong"]      # N
    sol.activations_by_name()["BIClong"]  # Eq. 13, dimensionless

When the muscles cannot hold the load, the solution's status is ``INFEASIBLE``, its message
names the joint(s) and the missing torque, and ``min_load_N`` and ``max_load_N`` are the ends of
the interval of loads along the same direction that the posture can hold (``min_load_N`` is 0
unless the posture needs the load to be held; see :mod:`limbsim.sharing.load_interval`).
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
import time
from collections.abc import Iterator, Mapping
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from limbsim.statics.batched import (DEFAULT_CHUNK, FAST_OBJECTIVES, BodyMomentArray, FastStatics, LoadItem,
                          PointLoadArray, row_load, slice_loads)
from limbsim.statics.mechanics import BodyMoment, PointLoad, Statics, StaticsSolver
from limbsim.names import checked_names, enum_option
from limbsim.studies.executors import solve_many_on
from limbsim.statics.statics_model import StaticsModel
from limbsim.model.model import Model
from limbsim.muscles.muscle_model import HillState, MuscleCurveSet
import limbsim.model.registry as model_registry
from limbsim.solve.mujoco_muscle_solver import MuJoCoMuscleSolver, _is_batch as _is_mujoco_batch
from limbsim.solve.batch_parts import BatchSink, concatenate_parts
from limbsim.solve.exact_largest_load import exact_largest_load, exact_largest_loads, unit_point_loads
from limbsim.solve.posture_result import PostureBatch, PostureSolution, _BuiltOnRead
from limbsim.sharing import (DUAL_NEWTON, SLSQP, Bounds, ForceSharingProblem, Objective, SharingBatch, SharingResult)
from limbsim.sharing import _Posture  # a validated posture, as Formulation.posture returns it

__all__ = ["Backend", "PostureBatch", "PostureSolution", "PostureSolver", "solve_posture"]

_UNSET: Any = object()  # an option not given (told apart from any value a user may give)

logger = logging.getLogger(__name__)


class Backend(enum.Enum):
    """How :class:`PostureSolver` solves.

    * ``REFERENCE`` (``"reference"``, the default): MuJoCo per posture
      (:class:`~limbsim.statics.mechanics.StaticsSolver`) and the cvxpy problem (or SciPy's SLSQP with
      ``solver="SLSQP"``) per posture; :meth:`PostureSolver.solve` of N postures is a plain loop
      of single postures.
    * ``FAST`` (``"fast"``): :mod:`limbsim.statics.batched`: the dual Newton method for F01, F02 and F03
      (built from, and falling back to, the same cvxpy problem); the statics of
      :class:`~limbsim.statics.batched.FastStatics` on the statics-only model of
      :mod:`limbsim.statics.statics_model`, batched for N postures and one posture per call
      (``compute_one``) in ``solve``, where one posture's dual Newton runs compiled by numba
      when the ``numba`` extra is installed (:mod:`limbsim.solve.fast_one`; numpy otherwise, or with
      ``LIMBSIM_NUMBA=0``). The constructor builds the statics model, the MuJoCo engines and
      the kernels and runs one posture through each path, so that the first ``solve`` of one
      posture and of N cost what later ones do. Like every FastStatics it works on a copy of the
      MuJoCo model taken when built; a model with forces at rest other than gravity (springs)
      gets its statics from StaticsSolver instead. Other objectives keep the cvxpy problem
      (the problem's solver is then the cvxpy one, and results name it).
    """

    REFERENCE = "reference"
    FAST = "fast"

    @classmethod
    def parse(cls, value: "Backend | str") -> "Backend":
        return enum_option(cls, value, "backend")


class PostureSolver:
    """Solves many postures of one model with one objective, bounds and balanced joints.

    One solver for every model. A model package's model (the paper's arm) is solved with its
    package's muscle curves (the paper's Hill curves by default) by the joint-angle engine below;
    a model read from MuJoCo alone (myoElbow, myoArm, an MJCF) with MuJoCo's own muscles by
    :class:`~limbsim.solve.mujoco_muscle_solver.MuJoCoMuscleSolver`, each solution checked in MuJoCo's
    physics. Both return :class:`~limbsim.solve.posture_result.PostureSolution` for one posture and
    :class:`~limbsim.solve.posture_result.PostureBatch` for N.

    Args:
        model: the loaded model (:func:`limbsim.load_model`).
        objective: an :class:`~limbsim.sharing.Objective` or a name/alias (``"F02"``,
            ``"sum_cubed_stress"``...). Default F02, the paper's choice.
        bounds: ``"paper"`` (0 <= F <= Fmax) or ``"physiological"``; default the model
            package's (the paper arm's ``"paper"``), else ``"physiological"`` (activations in
            [0, 1], what MuJoCo can be given).
        balanced: joints the muscles balance (default ``model.default_balanced``; the paper
            arm's elbow and wrist, the frame holds the shoulder, as in the paper).
        locked: a MuJoCo model's coordinates held by the world instead of its own set.
        activation_exponent: p of the Σa^p objective.
        solver: cvxpy solver name (default Clarabel), or ``"SLSQP"`` for the paper's SciPy
            solver as a reference (a model package's curves only).
        slsqp_ftol: SLSQP's tolerance when ``solver="SLSQP"`` (SciPy's default 1e-6).
        slsqp_normalized: let SLSQP work in F/Fmax with a scaled objective (converges tightly)
            instead of the paper's forces in N (see :func:`limbsim.sharing.solve_slsqp`).
        hill: Hill-curve shape parameters (the paper's by default); with ``curves="paper"`` only.
        curves: the muscle curves that give ``F_CE`` and ``F_PE`` (and so the activations and
            the physiological bounds) of a model package's model: ``"paper"`` (Eqs 10-11, the
            paper arm's default), ``"millard"`` (Millard 2012 with MoBL-ARMS's parameters) or
            ``"mujoco"`` (MuJoCo's own); see :mod:`limbsim.models.paper_arm.curves`; any curves
            registered by name in :mod:`limbsim.model.registry` too. A model read from MuJoCo
            alone has MuJoCo's curves only.
        backend: ``"reference"`` (default) or ``"fast"``; see :class:`Backend`. The fast backend
            needs a cvxpy solver (not ``"SLSQP"``): its problem is the fast path's reference.
        check: MuJoCo's closed-loop check of every solved posture of a model with MuJoCo's
            muscles (default True).

    Raises:
        TypeError: ``model`` is not a loaded :class:`~limbsim.model.model.Model`.
        ValueError: unknown objective, bounds, joints, solver or backend; ``backend="fast"``
            with ``solver="SLSQP"``; an option for the other kind of muscles (``hill``,
            ``slsqp_*``, ``solver="SLSQP"`` or other curves with MuJoCo's muscles; ``locked`` or
            ``check`` with a model package's).
    """

    def __init__(self, model: Model, *, objective: Objective | str = Objective.SUM_CUBED_STRESS,
                 bounds: Bounds | str | None = None,
                 balanced: Sequence[str] | None = None,
                 activation_exponent: float = 2.0, solver: str = "CLARABEL",
                 slsqp_ftol: Any = _UNSET, slsqp_normalized: Any = _UNSET,
                 hill: Any = _UNSET,
                 backend: Backend | str = Backend.REFERENCE,
                 curves: Any = None, locked: Sequence[str] | None = None,
                 check: Any = _UNSET) -> None:
        if not isinstance(model, Model):
            raise TypeError(f"PostureSolver needs a model from limbsim.load_model(...); got "
                            f"{type(model).__name__}.")
        self._mujoco_solver = None
        if model.package is None:  # MuJoCo's own muscles, checked in MuJoCo
            others = {name: value for name, value in (("slsqp_ftol", slsqp_ftol),
                                                      ("slsqp_normalized", slsqp_normalized),
                                                      ("hill", hill), ("curves", curves))
                      if value is not _UNSET and value is not None}
            self._mujoco_solver = MuJoCoMuscleSolver(
                model, objective=objective, bounds=Bounds.PHYSIOLOGICAL if bounds is None else bounds,
                balanced=balanced, locked=locked, activation_exponent=activation_exponent,
                solver=solver, backend=backend, check=True if check is _UNSET else check, **others)
            engine = self._mujoco_solver
            self.model, self.objective, self.bounds = engine.model, engine.objective, engine.bounds
            self.balanced, self.activation_exponent = engine.balanced, engine.activation_exponent
            self.problem, self.backend = engine.problem, engine.backend
            return
        if locked is not None:
            raise ValueError(f"locked= holds a MuJoCo model's coordinates by the world; "
                             f"{model.source} balances {', '.join(model.joint_names)} or a "
                             f"subset: give balanced= instead.")
        if check is not _UNSET:
            raise ValueError("check= is MuJoCo's closed-loop check of MuJoCo's own muscles; this "
                             "model is solved with its package's curves, which MuJoCo does not "
                             "simulate. Leave check= out.")
        slsqp_ftol = 1e-6 if slsqp_ftol is _UNSET else slsqp_ftol
        slsqp_normalized = False if slsqp_normalized is _UNSET else slsqp_normalized
        hill = None if hill is _UNSET else hill
        bounds = model.package.bounds if bounds is None else bounds
        curves = model.package.curves if curves is None else curves
        self.model = model
        self.objective = Objective.parse(objective)
        self.bounds = Bounds.parse(bounds)
        if balanced is None:
            balanced = model.default_balanced
        balanced = checked_names(balanced, model.joint_names)  # the one check of every entry point
        self.balanced = tuple(j for j in model.joint_names if j in balanced)
        self._rows = [model.joint_names.index(j) for j in self.balanced]
        self._row_index = np.array(self._rows, dtype=np.intp)
        self.activation_exponent = float(activation_exponent)
        provider = model_registry.curve_provider(curves)
        # the curves' shape parameters (the paper's Hill parameters; None for curves without)
        self.hill_parameters = hill or provider.default_parameters
        self.statics_solver = StaticsSolver(model)
        self.solver = str(solver).upper()
        self.slsqp_ftol = float(slsqp_ftol)
        self.slsqp_normalized = bool(slsqp_normalized)
        mus = model.muscle_parameters
        self._common = dict(muscle_names=model.muscle_names, joint_names=self.balanced,
                            fmax_N=mus.fmax_N, pcsa_m2=mus.pcsa_m2, objective=self.objective,
                            bounds=self.bounds, activation_exponent=self.activation_exponent)
        self.backend = Backend.parse(backend)
        if self.backend is Backend.FAST and self.solver == "SLSQP":
            raise ValueError("backend='fast' is built from, and checked against, the cvxpy "
                             "problem; give a cvxpy solver (default CLARABEL), or "
                             "backend='reference' to solve with SLSQP.")
        # one force-sharing formulation; the backend and solver choose its solver
        if self.solver == SLSQP:
            self.problem = ForceSharingProblem(
                **self._common, solver=SLSQP,
                solver_options=dict(ftol=self.slsqp_ftol, normalized=self.slsqp_normalized))
        elif self.backend is Backend.FAST and self.objective in FAST_OBJECTIVES:
            self.problem = ForceSharingProblem(**self._common, solver=DUAL_NEWTON,
                                               reference_solver=self.solver)
        else:
            self.problem = ForceSharingProblem(**self._common, solver=self.solver)
        # the problem's dual Newton solver, whose compiled one-posture path solve() calls directly
        self._fast_sharing = self.problem._dual_newton
        self.curves = provider.choice
        self._curve_provider = provider
        self._curve_parameters = self.hill_parameters if provider.default_parameters is not None else hill
        self._curves: MuscleCurveSet = provider.build(model, self._curve_parameters)
        # the fast backend's FastStatics by (chunk size, threads), and their statics model
        self._engines: dict[tuple[int, int], FastStatics] = {}
        self._statics: StaticsModel | None = None
        self._fast_refused = False
        # seconds spent by solve() in MuJoCo, set-up (Hill, arrays) and force sharing
        self._timings = [0.0, 0.0, 0.0]
        if self.backend is Backend.FAST:
            self._warm_up()

    def _warm_up(self) -> None:
        """Builds now what the first ``solve`` of one posture and of N would otherwise build: the
        statics model and the engines for one posture and for a chunk (~60 ms together), the
        compiled kernels (:mod:`limbsim.solve.fast_one`, loaded once per process), and runs one
        posture through each path (numpy's, MuJoCo's and the Hill curves' first calls)."""
        if self._engine(1, 1) is None:  # the model has forces at rest: StaticsSolver
            return
        if self._fast_sharing is not None:
            self._engine(DEFAULT_CHUNK, 1)
        q = self.model.joint_ranges_rad.mean(axis=1)
        timings = list(self._timings)
        try:
            self._solve_one(q, ())
            if self._fast_sharing is not None:
                self._solve_batch(np.repeat(q[None], _SINGLE_PATH_MAX + 1, axis=0))
                # a load no arm holds: the deficit and largest-load LPs (HiGHS) and the
                # reference statics of the largest holdable load run once here
                self._solve_one(q, [PointLoad(self.model.load_sites[0], (0.0, 0.0, -1e6))])
        except ValueError as e:  # a model or posture the warm-up does not suit: no warm-up
            logger.info("warm-up skipped: %s", e)
        self._timings = timings

    def solve(self, joint_angles_rad: Any = None, loads: Iterable[LoadItem] = (), *,
              out: str | Path | None = None, chunk_size: int = DEFAULT_CHUNK, threads: int = 1,
              batched: bool = True, executor: Executor | None = None, check: bool | None = None
              ) -> "PostureSolution | PostureBatch":
        """Forces and activations holding one posture, or N, under the loads.

        One posture is a batch of one: joint angles (J,) (every independent coordinate's value)
        give a :class:`PostureSolution`; (N, J) give a :class:`PostureBatch` whose row i equals
        the solution of posture i (``out``, ``chunk_size``, ``threads``, ``batched`` and
        ``executor`` are the batch's, see :meth:`_solve_batch`; a (1, J) array is a batch of
        one). A model with MuJoCo's muscles also takes ``{coordinate: value}`` (unnamed
        coordinates at their default; None: the model's default posture) or a sequence of
        them, site loads, and ``check`` (its closed-loop check, default the solver's); its
        batches are solved one posture after another, into arrays with the fast backend
        (:meth:`limbsim.solve.mujoco_muscle_solver.MuJoCoMuscleSolver.solve`), or in chunks of
        ``chunk_size`` postures on ``executor``, each worker loading the model again by its name
        or MJCF file (:class:`limbsim.model.reference.ModelReference`); the rows equal this
        process's.

        Raises:
            ValueError: bad angles (non-finite, outside the ranges; the first bad row of a
                batch is named), unknown sites, a muscle shorter than its tendon in this posture
                under the activation objective, ``out`` with one posture, batch options other
                than ``executor`` and ``chunk_size`` with MuJoCo's muscles, ``executor`` with a
                model that exists only in memory (an ``MjSpec``, ``MjModel``).
        """
        if self._mujoco_solver is not None:
            given = [name for name, value, default in (
                ("out", out, None), ("chunk_size", chunk_size, DEFAULT_CHUNK), ("threads", threads, 1),
                ("batched", batched, True)) if value != default
                and not (name == "chunk_size" and executor is not None)]
            if given:
                raise ValueError(f"{', '.join(given)}= are the joint-angle engine's batch options; "
                                 f"{self.model.source} is solved with MuJoCo's muscles one posture "
                                 f"after another: leave them out.")
            if executor is not None:
                return self._mujoco_on(executor, joint_angles_rad, loads, chunk_size, check)
            return self._mujoco_solver.solve(joint_angles_rad, loads, check=check)
        if check is not None:
            raise ValueError("check= is MuJoCo's closed-loop check of MuJoCo's own muscles; this "
                             "model is solved with its package's curves. Leave check= out.")
        if joint_angles_rad is None:
            raise ValueError(f"Give the joint angles ({', '.join(self.model.joint_names)}) in rad.")
        if (joint_angles_rad.ndim == 2 if type(joint_angles_rad) is np.ndarray
                else _is_batch(joint_angles_rad)):
            return self._solve_batch(joint_angles_rad, loads, out=out, chunk_size=chunk_size,
                                     threads=threads, batched=batched, executor=executor)
        if out is not None:
            raise ValueError(f"out={str(out)!r} streams a batch of postures to a folder; give "
                             f"joint angles of shape (N, 3), or leave out= for one posture.")
        if executor is not None:
            raise ValueError("executor= runs the chunks of a batch of postures; give joint angles "
                             "of shape (N, 3), or leave executor= for one posture.")
        return self._solve_one(joint_angles_rad, loads)

    def _mujoco_on(self, executor: Executor, postures: Any, loads: Iterable[Any], chunk_size: int,
                   check: bool | None) -> PostureBatch:
        """N postures of a model with MuJoCo's muscles, in chunks of ``chunk_size`` on
        ``executor`` (:func:`limbsim.studies.executors.solve_many_on`); equal to the batch solved
        here. The model must be one a worker loads again (by name or from its MJCF file)."""
        if not _is_mujoco_batch(postures):
            raise ValueError("executor= runs the chunks of a batch of postures; give a sequence of "
                             "{coordinate: value} mappings or an (N, Z) array, or leave executor= "
                             "for one posture.")
        if not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
            raise ValueError(f"chunk_size must be a positive integer; got {chunk_size!r}.")
        rows = postures if isinstance(postures, np.ndarray) else list(postures)
        if len(rows) == 0:
            raise ValueError("No postures given; give at least one.")
        started = time.perf_counter()
        parts = [part for _, part in solve_many_on(executor, self, rows, list(loads), chunk_size,
                                                   True, check)]
        timings = {"total": time.perf_counter() - started}
        return dataclasses.replace(parts[0], timings_s=timings) if len(parts) == 1 else (
            concatenate_parts(parts, timings))

    def __getattr__(self, name: str) -> Any:
        """The MuJoCo-muscle solver's own attributes (``posture_mapping``, ``site_loads``,
        ``check``, ``backend_note``...) for a model solved with MuJoCo's muscles."""
        engine = self.__dict__.get("_mujoco_solver")
        if engine is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(engine, name)

    def __repr__(self) -> str:
        if self._mujoco_solver is not None:
            return repr(self._mujoco_solver).replace(type(self._mujoco_solver).__name__, type(self).__name__, 1)
        return (f"PostureSolver({self.model!r}, objective={self.objective.value}, "
                f"bounds={self.bounds.value}, backend={self.backend.value})")

    def _solve_one(self, joint_angles_rad: Sequence[float] | np.ndarray,
                   loads: Iterable[PointLoad | BodyMoment]) -> PostureSolution:
        """:meth:`solve` of one posture: statics, Hill state, force sharing, activations.

        Where the compiled kernel solves the posture (the fast backend's common case), the
        solution's ``statics``, ``hill`` and ``sharing`` are built from the arrays made here
        when first read (:class:`limbsim.solve.posture_result._BuiltOnRead`): building them
        costs more Python than the force sharing. Everywhere else they are built here.
        """
        loads = tuple(loads)
        tic = time.perf_counter()
        engine = self._engines.get((1, 1)) or self._engine(1, 1)
        if engine is not None:  # the Statics' fields (the Statics itself when it is needed)
            st, fields = None, engine._compute_one_fields(joint_angles_rad, loads)
        else:
            st = self.statics_solver.compute(joint_angles_rad, loads)
            fields = vars(st)
        toc = time.perf_counter()
        self._timings[0] += toc - tic
        fibre, f_ce, f_pe, slack = self._hill_arrays(fields["mtu_length_m"])
        total, with_moments = 0.0, False
        for ld in loads:
            if isinstance(ld, PointLoad):
                total += math.hypot(*ld.force_N)
            else:
                with_moments = True
        fs = self._fast_sharing
        rows = self._row_index
        started = None  # when the compiled kernel was tried
        if fs is not None and st is None and not with_moments:  # the kernel picks the rows
            started = time.perf_counter()
            self._timings[1] += started - toc
            solved = fs._solve_rows(fields["moment_arms_m"], rows, fields["required_torque_Nm"],
                                    fields["load_torque_per_newton_Nm"], f_ce, f_pe, total)
            toc = time.perf_counter()
            self._timings[2] += toc - started
            if solved is not None:  # converged in the kernel, activations too
                out, iterations, value = solved
                k = f_ce.shape[0]
                return _BuiltOnRead._made_on_read(
                    statics=fields, hill=(self.model.muscle_parameters.names, fibre, f_ce, f_pe),
                    sharing=fs._converged_parts(out, value, iterations, toc - started),
                    forces_N=out[:k], activations=out[3 * k:4 * k], balanced_joints=self.balanced,
                    loads=loads, slack_muscles=slack)
        A = fields["moment_arms_m"].take(rows, 0)
        tau = fields["required_torque_Nm"].take(rows)
        direction = None
        if total > 0:
            per_newton = fields["load_torque_per_newton_Nm"]
            if with_moments:  # Statics scales the moments too; only the point loads are scaled
                per_newton = self.statics_solver.compute(
                    joint_angles_rad, unit_point_loads(
                        [ld for ld in loads if isinstance(ld, PointLoad)], total)).load_torque_Nm
            direction = -per_newton.take(rows)
        tic = time.perf_counter()
        self._timings[1] += tic - toc
        if st is None:
            st = Statics._made(**fields)
        hill = HillState._made(self.model.muscle_parameters.names, fibre, f_ce, f_pe)
        if fs is None:
            extra = {} if direction is None else dict(load_torque_per_newton_Nm=direction,
                                                      load_N=total)
            state = dict(active_force_N=hill.active_force_N,
                         passive_force_N=hill.passive_force_N)
            res = self.problem.solve(A, tau, **state, **extra)
        else:  # (its solve time counts from the kernel's try)
            res = self._fast_sharing_one(A, tau, hill, direction, total,
                                         tic if started is None else started)
        if total > 0 and not res.success:
            res = exact_largest_load(
                self.statics_solver, self._rows, res, joint_angles_rad,
                [ld for ld in loads if isinstance(ld, PointLoad)],
                [ld for ld in loads if not isinstance(ld, PointLoad)], total)
        toc = time.perf_counter()
        self._timings[2] += toc - tic
        activations = np.full(len(st.muscle_names), np.nan)
        if res.success:  # Eq. 13 where F_CE > 0
            np.divide(res.forces_N - hill.passive_force_N, hill.active_force_N, out=activations,
                      where=hill.active_force_N > 0)
        self._timings[1] += time.perf_counter() - toc
        return PostureSolution._made(statics=st, sharing=res, hill=hill, activations=activations,
                                     balanced_joints=self.balanced, loads=loads,
                                     max_load_N=res.max_load_scale, min_load_N=res.min_load_scale,
                                     slack_muscles=slack)

    def _fast_sharing_one(self, A: np.ndarray, tau: np.ndarray, hill: HillState,
                          direction: np.ndarray | None, total: float,
                          started: float) -> SharingResult:
        """The fast backend's force sharing of one posture whose inputs this solver made.

        The muscle constants were validated when the solver was built, and the Hill forces
        come from the Hill curves (finite, F_CE, F_PE >= 0), so only the finiteness of the
        statics is checked here (by the compiled kernel, or by two sums); anything else (an
        absurd load whose torque overflows) goes through :meth:`FastSharing.solve`'s full
        validation, and its errors.
        """
        fs = self._fast_sharing
        active, passive = hill.active_force_N, hill.passive_force_N
        res = None
        finite = fs.compiled or math.isfinite(
            float(A.sum()) + float(tau.sum()) + (0.0 if direction is None else float(direction.sum())))
        if finite:
            bounds = fs.paper_bounds_N
            if bounds is None:  # physiological: F_PE <= F <= F_PE + F_CE
                bounds = self.problem.formulation.force_bounds(active, passive)
            posture = _Posture(A, tau, active, passive, *bounds, direction,
                               None if direction is None else total)
            res = fs._solve_posture(posture, started, bounds_ordered=True)
        if res is None:
            extra = {} if direction is None else dict(load_torque_per_newton_Nm=direction,
                                                      load_N=total)
            res = fs.solve(A, tau, active_force_N=active, passive_force_N=passive, **extra)
        return res

    def _hill_curves(self) -> MuscleCurveSet:
        """The chosen curves of the model's muscles (curves with parameters, the paper's: with
        the current ``hill_parameters``)."""
        if (self._curve_provider.default_parameters is not None
                and self._curve_parameters is not self.hill_parameters):
            self._curves = self._curve_provider.build(self.model, self.hill_parameters)
            self._curve_parameters = self.hill_parameters
        return self._curves

    def _engine(self, chunk_size: int, threads: int, whole: bool = False) -> FastStatics | None:
        """The fast backend's FastStatics for this chunk size and thread count, built on first
        use; one posture uses (1, 1) and keeps it, a batch keeps its latest one. All run on
        one statics model, built once. None for the reference backend, or when the model has
        forces at rest other than gravity (FastStatics refuses it: then StaticsSolver, which
        handles them, computes the statics). ``whole``: the caller computes ``chunk_size``
        postures in one piece, so any engine with as many threads and at least that chunk
        size does (a larger batch computes only the postures asked, as fast)."""
        if self.backend is not Backend.FAST or self._fast_refused:
            return None
        key = (chunk_size, threads)
        engine = self._engines.get(key)
        if engine is None and whole:
            engine = next((e for (c, t), e in self._engines.items()
                           if t == threads and c >= chunk_size and c > 1), None)
        if engine is None:
            try:
                engine = FastStatics(self.model, chunk_size=chunk_size, threads=threads,
                                     statics=self._statics)
            except ValueError as e:
                self._fast_refused = True
                logger.info("the statics are computed with StaticsSolver: %s", e)
                return None
            self._statics = engine.statics_model
            kept = ((1, 1), (DEFAULT_CHUNK, 1))  # solve's and the warm-up's
            self._engines = {k: v for k, v in self._engines.items() if k in kept}
            self._engines[key] = engine
        return engine

    def _hill(self, st: Statics) -> tuple[HillState, tuple[str, ...]]:
        """Hill state at the posture's lengths; slack strings get zero F_CE and F_PE."""
        fibre, f_ce, f_pe, slack = self._hill_arrays(st.mtu_length_m)
        return HillState._made(self.model.muscle_parameters.names, fibre, f_ce, f_pe), slack

    def _hill_arrays(self, mtu_length_m: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
        """:meth:`_hill`'s fibre lengths, F_CE, F_PE (K,) and slack strings, without the
        HillState."""
        fibre, f_ce, f_pe, slack_mask = self._hill_curves().at(mtu_length_m)
        # np.count_nonzero: the mask's test without a ufunc reduction (~1 µs less than .any())
        slack = (tuple(n for n, s in zip(self.model.muscle_parameters.names, slack_mask) if s)
                 if np.count_nonzero(slack_mask) else ())
        return fibre, f_ce, f_pe, slack

    # ------------------------------------------------------------------ many postures

    def _solve_batch(self, joint_angles_rad: Any, loads: Iterable[LoadItem] = (), *,
                     out: str | Path | None = None, chunk_size: int = DEFAULT_CHUNK,
                     threads: int = 1, batched: bool = True,
                     executor: Executor | None = None) -> PostureBatch:
        """Forces and activations of N postures (``solve`` of an (N, 3) array); row i equals
        ``solve(q[i], loads_i)``.

        With ``backend="fast"`` (and F01-F03) the statics run batched in MuJoCo and the force
        sharing vectorised; otherwise, with ``batched=False``, for one or two postures
        (where two single solves cost less than the batch's fixed cost), or for a model with
        forces at rest other than gravity (see :class:`Backend`), this is a plain loop of
        :meth:`solve` -- the reference loop the batch is tested against.

        Args:
            joint_angles_rad: (N, 3) joint angles (shoulder, elbow, wrist), rad.
            loads: :class:`~limbsim.statics.mechanics.PointLoad` / ``BodyMoment`` acting on every
                posture, or :class:`~limbsim.statics.batched.PointLoadArray` / ``BodyMomentArray`` with
                one vector per posture (e.g. ``PointLoadArray.downward(newtons)``).
            out: a directory to stream the results to, chunk by chunk, as ``<field>.npy`` files
                (and ``messages.json``); the returned batch then reads them memory-mapped, so
                memory stays flat in N. None keeps everything in memory. The files are staged
                in a hidden ``.partial-*`` subfolder and moved in only when the batch is
                complete, ``messages.json`` last: an earlier run's files in the folder stay
                whole if this run is interrupted, and a folder without ``messages.json`` is
                incomplete.
            chunk_size: postures per chunk (MuJoCo call, Newton sweep, write).
            threads: fast backend: 1 runs everything in the calling thread; otherwise MuJoCo
                computes the next chunk's statics on ``threads`` threads (0 = every CPU) while
                the calling thread solves the current chunk's force sharing. The results are
                identical (``mujoco.batch`` is bit-identical at any thread count).
            batched: False solves posture by posture with :meth:`solve`, whatever the backend.
            executor: any ``concurrent.futures.Executor`` (a process pool, Dask's
                ``Client.get_executor()``) to solve the chunks of ``chunk_size`` postures on,
                a few at a time, in order; it is the caller's (never shut down here). Each task
                carries this solver's settings, and a worker builds the solver once per process
                (:mod:`limbsim.studies.executors`), from the model's MJCF file: a model changed in
                memory since it was loaded is refused (ValueError). ``threads`` is then not
                used. The result equals the one-process run.

        Returns:
            The batch (see :class:`PostureBatch`); ``timings_s`` splits its time.

        Raises:
            ValueError: bad angles (the first bad row is named), unknown sites, per-posture
                loads of the wrong length, ``out`` an existing file.
        """
        started = time.perf_counter()
        q = np.array(joint_angles_rad, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3:
            raise ValueError(f"Joint angles need shape (N, 3) for (shoulder, elbow, wrist); got "
                             f"shape {q.shape}.")
        if not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
            raise ValueError(f"chunk_size must be a positive integer; got {chunk_size!r}.")
        if len(q) == 0:
            raise ValueError("No postures given; joint_angles_rad needs at least one row.")
        loads = list(loads)
        sink = BatchSink(Path(out), len(q)) if out is not None else None
        parts: list[PostureBatch] = []
        spent: list[Mapping[str, float]] = []
        engine = None
        if (executor is None and self.problem.solver == DUAL_NEWTON and batched
                and len(q) > _SINGLE_PATH_MAX):
            if threads != 1:  # at least ~4 chunks to overlap, of >= 256 postures
                chunk_size = max(_MIN_PIPELINE_CHUNK, min(chunk_size, -(-len(q) // 4)))
            engine = self._engine(min(chunk_size, len(q)), threads,
                                  whole=len(q) <= chunk_size)  # None: model refused
        if executor is not None:  # limbsim.studies.executors: chunks as tasks, in order
            chunks = solve_many_on(executor, self, q, loads, chunk_size, batched)
        elif engine is not None:
            chunks = self._fast_chunks(engine, q, loads, threads)
        else:
            chunks = ((a, self._reference_chunk(q[a:a + chunk_size],
                                                slice_loads(loads, a, a + chunk_size)))
                      for a in range(0, len(q), chunk_size))
        try:
            for start, part in chunks:
                spent.append(part.timings_s)
                if sink is not None:
                    sink.write(part, start)
                else:
                    parts.append(part)
        except BaseException:
            if sink is not None:
                sink.abort()  # the folder keeps the earlier run's files, whole
            raise
        timings = {key: sum(t[key] for t in spent) for key in _TIMING_KEYS}
        timings["total"] = time.perf_counter() - started
        if sink is not None:
            try:
                return sink.finish(timings)
            except BaseException:
                sink.abort()
                raise
        if len(parts) == 1:
            return dataclasses.replace(parts[0], timings_s=timings)
        return concatenate_parts(parts, timings)

    def _fast_statics_stage(self, engine: FastStatics, q: np.ndarray, loads: list
                            ) -> tuple[Statics, float]:
        tic = time.perf_counter()
        return engine.compute(q, loads), time.perf_counter() - tic

    def _fast_sharing_stage(self, bs: Statics, t_mujoco: float, loads: list,
                            engine: FastStatics) -> PostureBatch:
        """Hill state, force sharing and activations of one chunk whose statics are done."""
        tic = time.perf_counter()
        fibre, f_ce, f_pe, slack = self._hill_curves().at(bs.mtu_length_m)
        rows = self._rows
        arms = bs.moment_arms_m[:, rows]
        tau = bs.required_torque_Nm[:, rows]
        has_load = bs.load_N > 0
        per_newton = bs.load_torque_per_newton_Nm
        if np.any(has_load) and any(isinstance(ld, (BodyMoment, BodyMomentArray)) for ld in loads):
            # Statics scales the moments too; only the point loads are scaled (as in solve)
            unit = [PointLoadArray(ld.site, _per_newton(ld, bs.load_N)) for ld in loads
                    if isinstance(ld, (PointLoad, PointLoadArray))]
            per_newton = engine.compute(bs.angles_rad, unit).load_torque_Nm
        direction = np.where(has_load[:, None], -per_newton[:, rows], np.nan)
        load = np.where(has_load, bs.load_N, np.nan)
        t_setup = time.perf_counter() - tic
        sb = self.problem.solve_batch(arms, tau, active_force_N=f_ce, passive_force_N=f_pe,
                                           load_torque_per_newton_Nm=direction, load_N=load)
        sb = exact_largest_loads(self.statics_solver, self._rows, sb, bs, loads)
        tic = time.perf_counter()
        activations = _activations(sb, f_ce, f_pe)
        t_setup += time.perf_counter() - tic
        return PostureBatch(
            statics=bs, sharing=sb, fibre_length_m=fibre, active_force_N=f_ce,
            passive_force_N=f_pe, activations=activations, slack=slack,
            balanced_joints=self.balanced,
            timings_s={"mujoco": t_mujoco, "setup": t_setup + sb.solve_time_s
                       - sb.newton_time_s - sb.reference_time_s,
                       "solver": sb.newton_time_s, "reference": sb.reference_time_s})

    def _fast_chunks(self, engine: FastStatics, q: np.ndarray, loads: list, threads: int
                     ) -> Iterator[tuple[int, PostureBatch]]:
        """(start, batch) of each chunk of ``engine.chunk_size`` postures by the fast path.

        With ``threads == 1`` each chunk's statics and force sharing run in turn in the calling
        thread. Otherwise a helper thread computes the statics of the next chunk in MuJoCo
        (``mujoco.batch`` releases the GIL, using ``threads`` threads, 0 = every CPU) while the
        calling thread solves the force sharing of the current one.
        """
        chunk_size = engine.chunk_size
        starts = list(range(0, len(q), chunk_size))
        pieces = [(q[a:a + chunk_size], slice_loads(loads, a, a + chunk_size)) for a in starts]
        if threads == 1 or len(starts) == 1:
            for start, (qc, lc) in zip(starts, pieces):
                yield start, self._fast_sharing_stage(*self._fast_statics_stage(engine, qc, lc), lc,
                                                      engine)
            return
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="limbsim-statics") as pool:
            ahead = pool.submit(self._fast_statics_stage, engine, *pieces[0])
            for k, start in enumerate(starts):
                bs, t_mujoco = ahead.result()
                if k + 1 < len(starts):  # MuJoCo on the next chunk while numpy works on this
                    ahead = pool.submit(self._fast_statics_stage, engine, *pieces[k + 1])
                yield start, self._fast_sharing_stage(bs, t_mujoco, pieces[k][1], engine)

    def _reference_chunk(self, q: np.ndarray, loads: list) -> PostureBatch:
        """One chunk by a plain loop of :meth:`solve`, stacked into arrays."""
        before = list(self._timings)
        sols, totals = [], np.zeros(len(q))
        for i in range(len(q)):
            items = [row_load(item, i) for item in loads]
            totals[i] = sum(math.hypot(*ld.force_N) for ld in items
                            if isinstance(ld, PointLoad))
            sols.append(self._solve_one(q[i], items))
        mujoco_s, setup_s, sharing_s = (a - b for a, b in zip(self._timings, before))
        return _stack(sols, self, totals, {"mujoco": mujoco_s, "setup": setup_s,
                                           "solver": sharing_s, "reference": 0.0})


def _per_newton(item: PointLoad | PointLoadArray, total_N: np.ndarray) -> np.ndarray:
    """(n, 3) the point load's force per newton of each posture's total point load."""
    force = np.broadcast_to(np.asarray(item.force_N, dtype=float), (len(total_N), 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total_N[:, None] > 0, force / np.where(total_N > 0, total_N, 1.0)[:, None],
                        0.0)


def _is_batch(joint_angles_rad: Any) -> bool:
    """True for joint angles of N postures (a 2-D array), False for one posture."""
    try:
        return np.ndim(joint_angles_rad) == 2
    except ValueError:  # ragged nested lists: the one-posture check names the shape
        return False


def solve_posture(model: Any, joint_angles_rad: Any, loads: Iterable[Any] = (), *,
                  objective: Objective | str = Objective.SUM_CUBED_STRESS,
                  bounds: Bounds | str | None = None,
                  balanced: Sequence[str] | None = None) -> "PostureSolution | PostureBatch":
    """One call: ``PostureSolver(model, ...).solve(joint_angles_rad, loads)`` for any model
    (builds the solver each time; keep a :class:`PostureSolver` for many calls). ``bounds`` and
    ``balanced`` default to the model's own (the paper arm: paper bounds, elbow and wrist; any
    MuJoCo model: physiological bounds, the coordinates chosen when loading)."""
    options = {name: value for name, value in (("bounds", bounds), ("balanced", balanced))
               if value is not None}
    return PostureSolver(model, objective=objective, **options).solve(joint_angles_rad, loads)


# --------------------------------------------------------------------------- many postures

_TIMING_KEYS = ("mujoco", "setup", "solver", "reference")
_MIN_PIPELINE_CHUNK = 256  # postures; smaller chunks pay numpy's per-call overhead
_SINGLE_PATH_MAX = 2
# a batch this small is solved posture by posture even when batched: the batch's fixed cost
# (~1.4 ms: a MuJoCo batch call, ~300 numpy calls per Newton sweep) exceeds two single solves;
# measured crossover between 2 and 4 postures.


def _activations(sharing: SharingBatch, f_ce: np.ndarray, f_pe: np.ndarray) -> np.ndarray:
    """(N, K) Eq. 13 where solved and F_CE > 0, NaN elsewhere (as PostureSolver.solve)."""
    live = (f_ce > 0) & sharing.success[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(live, (sharing.forces_N - f_pe) / np.where(live, f_ce, 1.0), np.nan)


def _stack(solutions: Sequence[PostureSolution], solver: PostureSolver, load_N: np.ndarray,
           timings: Mapping[str, float]) -> PostureBatch:
    """A PostureBatch of single-posture solutions (the reference loop's output)."""
    n = len(solutions)
    model = solver.model
    k = model.n_muscles

    def rows(get, shape) -> np.ndarray:
        return np.array([get(sol) for sol in solutions], dtype=float).reshape(n, *shape)

    statics = Statics(
        joint_names=model.joint_names, muscle_names=model.muscle_names,
        angles_rad=rows(lambda s: s.statics.angles_rad, (3,)),
        mtu_length_m=rows(lambda s: s.statics.mtu_length_m, (k,)),
        moment_arms_m=rows(lambda s: s.statics.moment_arms_m, (3, k)),
        gravity_torque_Nm=rows(lambda s: s.statics.gravity_torque_Nm, (3,)),
        load_torque_Nm=rows(lambda s: s.statics.load_torque_Nm, (3,)),
        required_torque_Nm=rows(lambda s: s.statics.required_torque_Nm, (3,)),
        load_torque_per_newton_Nm=rows(lambda s: s.statics.load_torque_per_newton_Nm, (3,)),
        load_N=np.asarray(load_N, dtype=float))
    sharing = SharingBatch.from_results([s.sharing for s in solutions], solver.objective)
    return PostureBatch(
        statics=statics, sharing=sharing, fibre_length_m=rows(lambda s: s.hill.fibre_length_m, (k,)),
        active_force_N=rows(lambda s: s.hill.active_force_N, (k,)),
        passive_force_N=rows(lambda s: s.hill.passive_force_N, (k,)),
        activations=rows(lambda s: s.activations, (k,)),
        slack=np.array([[name in s.slack_muscles for name in model.muscle_names]
                        for s in solutions], dtype=bool).reshape(n, k),
        balanced_joints=solver.balanced, timings_s=dict(timings))
