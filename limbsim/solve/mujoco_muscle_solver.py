"""Static optimisation for any MuJoCo musculoskeletal model: statics, force sharing, MuJoCo's activations.

This module composes :mod:`limbsim.statics.general` (moment arms ``A`` and the torque
``tau`` the muscles' tension must supply, passive structures on the right-hand side),
:class:`limbsim.sharing.ForceSharingProblem` (the one force-sharing formulation) and
:mod:`limbsim.muscles.mujoco_muscle` (MuJoCo's own muscle curves: physiological bounds and activations),
and checks every solution in MuJoCo's own physics (:func:`limbsim.solve.closed_loop.check_balance`).
It adds no physics and knows no joint, muscle or site name. :class:`limbsim.PostureSolver`
solves a :class:`~limbsim.model.model.Model` read from MuJoCo alone with :class:`MuJoCoMuscleSolver`::

    import numpy as np
    import limbsim

    head = limbsim.SiteSpec("mc3_head_r", "thirdmc_r", (0.00024, -0.02629, 0.001778))
    arm = limbsim.load_model("myoarm", sites=[head], balanced=["shoulder_elv_r", "elbow_flexion_r"])
    solver = limbsim.PostureSolver(arm, objective="sum_activation_power")
    sol = solver.solve({"elbow_flexion_r": np.pi / 2}, [limbsim.downward_load(30.0, "mc3_head_r")])
    sol.activations_by_name()["BRA"]       # MuJoCo's activation, in [0, 1]
    sol.closed_loop.max_abs_balance_Nm    # <= 1e-8 N·m: MuJoCo holds the posture

(``mc3_head_r`` is the head of the 3rd metacarpal, where myoArm's proximal phalanx 3proxph_r
starts in the frame of thirdmc_r; myoArm has no site there.)

Conventions (all owned upstream and only used here): tension ``F`` [N] positive when pulling,
the muscle's passive part included, so the physiological bounds are
``F_PE(L) <= F <= F_PE(L) + F0 FL(L)``; the activation is ``a = (F - F_PE) / (F0 FL)``
(MuJoCo's ``mju_muscleGain``/``mju_muscleBias`` at zero velocity); ``A F = tau`` at the balanced
coordinates.

Objectives on a MuJoCo model: Σa² (``SUM_ACTIVATION_POWER``, MuJoCo's curves), F01 ``ΣF²``,
F03 ``Σ(F/F0)²``, F02 ``Σσ³`` with ``σ = F / PCSA`` and ``PCSA = F0 /`` :data:`SPECIFIC_TENSION_PA`
(the paper arm's 35 N/cm², :data:`limbsim.models.paper_arm.model.SPECIFIC_TENSION_PA`; an MJCF holds no PCSA, and
with one specific tension for every muscle the minimiser does not depend on its value), and
min-max ``max F/F0``.

Backends: the statics are always :func:`~limbsim.statics.general.musculoskeletal_statics`
(``FastStatics`` is built for the paper arm's three hinges). ``backend="fast"`` solves F01, F02
and F03 by the dual Newton method of :class:`limbsim.statics.batched.FastSharing` on the same
``ForceSharingProblem``, called with the statics' arrays directly (one compiled call with numba
installed, numpy otherwise; see :meth:`MuJoCoMuscleSolver._fast_sharing`); a posture it does
not solve goes to the cvxpy problem, the reference; for the other objectives the cvxpy problem
solves. :attr:`MuJoCoMuscleSolver.backend_note` and every solution's ``backend_note`` say what
ran. The closed-loop check (``check=True``, the default) runs in the statics' ``MjData`` and
reuses their position stage (:func:`limbsim.solve.closed_loop.check_balance_at`). A batch with
the fast backend runs the same computations posture after posture into arrays
(:mod:`limbsim.solve.mujoco_fast_rows`), without an object per posture; each row equals ``solve``
of its posture to the bit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from limbsim.arrays import frozen_float_array as _frozen
from limbsim.solve.closed_loop import ACTIVATION_ROUNDOFF, BALANCE_TOL_NM, check_balance_at
from limbsim.statics.batched import FAST_OBJECTIVES
from limbsim.statics.mechanics import BodyMoment, PointLoad, Statics
from limbsim.muscles.muscle_model import SPECIFIC_TENSION_PA
from limbsim.model.model import Model
from limbsim.statics.general import checked_site_loads, musculoskeletal_statics, statics_plan
from limbsim.solve.mujoco_row_kernel import kernel as row_kernel
from limbsim.solve.mujoco_fast_rows import ENGAGED_LIMIT_TOL_NM, RowLoop, batch_of_rows, solution_of_row
from limbsim.muscles.mujoco_muscle import MuscleCurves, defined_activations
from limbsim.sharing.dual_newton import SOLVER_NAME as DUAL_NEWTON_SOLVER
from limbsim.sharing import DUAL_NEWTON, Bounds, ForceSharingProblem, Objective, SharingResult, Status
from limbsim.sharing import _Posture  # a validated posture, as Formulation.posture returns it
from limbsim.solve.posture_result import PostureBatch, PostureSolution

__all__ = ["SPECIFIC_TENSION_PA", "MuJoCoMuscleSolver"]

_BACKENDS = ("reference", "fast")


RESTORE_MAX_CHANGE_N = 1e-3
"""Largest change of any force [N] the equilibrium restoration may make (it corrects solver
round-off of ~1e-8 N·m, i.e. micro-newtons; anything larger is not round-off)."""

RESTORE_PASSES = 8
"""Least-squares passes of the restoration; each leaves out the muscles the last one pushed past a
bound (near the largest holdable load many muscles sit at their upper bound)."""


def _restore_equilibrium(st: Statics, res: SharingResult) -> SharingResult | None:
    """The least-norm change of the forces off their bounds that makes ``A F = tau`` exact.

    Clarabel's power cones (Σσ³) may stop with a residual of ~1e-8 N·m on models of many muscles,
    which MuJoCo's balance then shows. Moving only the muscles strictly inside their bounds, by
    ``dF = -pinv(A_f) r``, restores equilibrium without touching an active bound; the
    forces move by micro-newtons, far below the force tolerance of the optimum. Returns None when that is not possible (no free
    muscle, a bound crossed, or a change larger than :data:`RESTORE_MAX_CHANGE_N`)."""
    forces = np.asarray(res.forces_N, dtype=float)
    lower, upper = res.lower_bound_N, res.upper_bound_N
    if lower is None or upper is None or not np.all(np.isfinite(forces)):
        return None
    margin = 1e-9 * np.maximum(1.0, np.abs(upper))
    free = (forces > lower + margin) & (forces < upper - margin)
    residual = st.moment_arms_m @ forces - st.required_torque_Nm
    for _ in range(RESTORE_PASSES):  # a muscle the change would push past a bound stays put
        if not free.any():
            return None
        try:  # least squares: rows no free muscle crosses stay as they are (and fail the recheck)
            change = np.linalg.lstsq(st.moment_arms_m[:, free], -residual, rcond=None)[0]
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(change)) or np.max(np.abs(change), initial=0.0) > RESTORE_MAX_CHANGE_N:
            return None
        new = forces.copy()
        new[free] += change
        crossed = (new < lower) | (new > upper)
        if not crossed.any():
            break
        free &= ~crossed
    else:
        return None
    return dataclasses.replace(
        res, forces_N=new, residual_Nm=st.moment_arms_m @ new - st.required_torque_Nm,
        message=(f"{res.message} Equilibrium restored to round-off by a least-norm change of "
                 f"at most {np.max(np.abs(change), initial=0.0):.2g} N on the muscles off their "
                 f"bounds (the solver stopped {np.max(np.abs(residual)):.2g} N·m from it)."))



def _engaged_limits(model: Model, data: Any, st: Statics) -> str:
    """A sentence naming the limits MuJoCo engages at the posture (tendons outside their range,
    e.g. a ligament without stiffness), whose forces static optimisation does not count; empty
    when none adds more than :data:`ENGAGED_LIMIT_TOL_NM`. ``data`` holds the posture's state."""
    torque = np.asarray(st.constraint_torque_Nm, dtype=float)
    if all(abs(v) <= ENGAGED_LIMIT_TOL_NM for v in torque.tolist()):  # (a NaN counts as engaged)
        return ""
    m = model.mj_model
    names = []
    for t in range(m.ntendon):
        if m.tendon_limited[t]:
            low, high = m.tendon_range[t]
            length = float(data.ten_length[t])
            if length < low or length > high:
                label = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, t) or f"tendon {t}"
                names.append(f"{label} at {length:.4g} m outside [{low:.4g}, {high:.4g}] m")
    worst = int(np.argmax(np.abs(torque)))
    where = "; ".join(names) if names else "a joint or tendon limit"
    return (f"At this posture MuJoCo engages limits ({where}) that would add "
            f"{torque[worst]:.3g} N·m at {st.joint_names[worst]!r}; static optimisation and "
            f"the closed-loop balance do not count limit forces, so MuJoCo's simulation would not "
            f"stay at this answer: move the posture inside the limits.")


class MuJoCoMuscleSolver:
    """Solves postures of one MuJoCo musculoskeletal model with one objective and bounds.

    ``limbsim.PostureSolver(model, ...)`` solves with one of these for a
    :class:`~limbsim.model.model.Model`.

    Args:
        model: the loaded model; its balanced set gives the rows.
        objective: an :class:`~limbsim.sharing.Objective` or name (``"F02"``,
            ``"sum_activation_power"``...). Default F02.
        bounds: ``"physiological"`` (default here: ``F_PE <= F <= F_PE + F0 FL``, activations in
            [0, 1], what MuJoCo can be given) or ``"paper"`` (``0 <= F <= F0``; activations may
            fall outside [0, 1], and then the closed-loop check is skipped with a note).
        balanced: coordinates the muscles balance instead of the model's own set.
        locked: coordinates held by the world instead of the model's own set.
        activation_exponent: p of Σa^p.
        solver: a cvxpy solver name (default CLARABEL).
        backend: ``"reference"`` (default) or ``"fast"`` (see the module docstring).
        check: run MuJoCo's closed-loop check on every solved posture (default True).

    Raises:
        ValueError: unknown objective, bounds, backend, solver or coordinates; options that
            belong to the paper's arm (``hill``, ``slsqp_*``, ``solver="SLSQP"``).
    """

    def __init__(self, model: Model, *, objective: Objective | str = Objective.SUM_CUBED_STRESS,
                 bounds: Bounds | str = Bounds.PHYSIOLOGICAL, balanced: Sequence[str] | None = None,
                 locked: Sequence[str] | None = None, activation_exponent: float = 2.0,
                 solver: str = "CLARABEL", backend: Any = "reference", check: bool = True,
                 **paper_options: Any) -> None:
        if paper_options:
            raise ValueError(
                f"Option(s) {', '.join(sorted(paper_options))} belong to the paper's arm (its Hill "
                f"curves and SLSQP); a MuJoCo model uses MuJoCo's own muscle curves and cvxpy.")
        if str(solver).upper() == "SLSQP":
            raise ValueError("solver='SLSQP' is the paper arm's reference solver; on a MuJoCo model "
                             "give a cvxpy solver (default CLARABEL).")
        # the model as given, before balanced= or locked= rebalance it: what a worker process
        # loads again (limbsim.studies.executors.SolverSettings)
        self.given_model = model
        if balanced is not None or locked is not None:
            model = Model(
                model.mj_model, source=model.source,
                locked=model.locked if locked is None else locked,
                balanced=balanced)
        self.model = model
        self.objective = Objective.parse(objective)
        self.bounds = Bounds.parse(bounds)
        self.activation_exponent = float(activation_exponent)
        self.solver = str(solver)
        self.check = bool(check)
        name = getattr(backend, "value", backend)
        if str(name).lower() not in _BACKENDS:
            raise ValueError(f"Unknown backend {backend!r}; choose one of {', '.join(_BACKENDS)}.")
        self.backend = str(name).lower()
        self.balanced = model.balanced
        fmax = np.array([mu.fmax_N for mu in model.muscles], dtype=float)
        self.fmax_N = _frozen(fmax)
        self.pcsa_m2 = _frozen(fmax / SPECIFIC_TENSION_PA)
        dual_newton = self.backend == "fast" and self.objective in FAST_OBJECTIVES
        self.problem = ForceSharingProblem(
            muscle_names=model.muscle_names, joint_names=model.balanced, fmax_N=fmax,
            pcsa_m2=self.pcsa_m2, objective=self.objective, bounds=self.bounds,
            activation_exponent=self.activation_exponent,
            solver=DUAL_NEWTON if dual_newton else solver,
            **(dict(reference_solver=solver) if dual_newton else {}))
        statics_note = ("statics by limbsim.statics.general (FastStatics is built for the "
                        "paper arm's three hinges)")
        if dual_newton:
            self.backend_note = f"fast backend: {statics_note}; force sharing by the dual Newton method."
        elif self.backend == "fast":
            self.backend_note = (f"fast backend: {statics_note}; {self.objective.name} has no dual "
                                 f"Newton solver, so the cvxpy problem solved it (the reference path).")
        else:
            self.backend_note = f"reference backend: {statics_note}; force sharing by cvxpy."
        # statics and the closed-loop check share one MjData: the check reuses the statics'
        # position stage (kinematics, tendon paths, moment arms) at the same posture
        self._data = model.new_data()
        self._reduced: dict[tuple[int, ...], ForceSharingProblem] = {}
        # the problem's dual Newton solver (fast backend, F01-F03), called with the statics'
        # arrays directly (see _fast_sharing)
        self._dual_newton = self.problem._dual_newton
        if self._dual_newton is not None:  # load (or compile) the kernels now, not in the first solve
            self._dual_newton.compiled  # noqa: B018  (the property loads them)
            model.muscle_curve_table  # noqa: B018  (built once per model, its numba loop loaded)
        # batches by the fast loop over rows (limbsim.solve.mujoco_fast_rows) where every kernel
        # it runs is compiled and the bounds are ordered at any length
        self._fast_rows = bool(
            self._dual_newton is not None and self._dual_newton.compiled
            and self.bounds is Bounds.PHYSIOLOGICAL and model.muscle_curve_table.nonnegative
            and model.muscle_curve_table.compiled and statics_plan(model).terms_kernel is not None
            and row_kernel() is not None)
        self._row_loop = (RowLoop(model, self._data, self._dual_newton, row_kernel())
                          if self._fast_rows else None)

    # ------------------------------------------------------------------ input

    def posture_mapping(self, posture: Mapping[str, float] | Sequence[float] | np.ndarray | None) -> dict[str, float]:
        """``{coordinate: value}`` from a mapping or a (Z,) array over the independent coordinates."""
        names = self.model.coordinate_names
        if posture is None:
            return {}
        if isinstance(posture, Mapping):
            return {str(k): v for k, v in posture.items()}
        values = np.asarray(posture, dtype=float)
        if values.shape != (len(names),):
            raise ValueError(f"A posture array needs shape ({len(names)},), one value per independent "
                             f"coordinate ({', '.join(names[:8])}{', ...' if len(names) > 8 else ''}); "
                             f"got shape {values.shape}. Or give a mapping {{name: value}}.")
        return dict(zip(names, values.tolist()))

    def site_loads(self, loads: Iterable[Any]) -> tuple[PointLoad, ...]:
        """The loads as a tuple of :class:`limbsim.PointLoad` items (sites checked)."""
        out = []
        for item in loads:
            if isinstance(item, BodyMoment):
                raise ValueError(f"BodyMoment on {item.body!r} is a load of the paper's arm; on a MuJoCo "
                                 f"model give forces at sites (PointLoad).")
            if not isinstance(item, PointLoad):
                raise TypeError(f"A load is a PointLoad(site, force_N); got {type(item).__name__}.")
            self.model.site_id(item.site)  # unknown sites: nearest names suggested
            out.append(item)
        checked_site_loads(out)
        return tuple(out)

    # ------------------------------------------------------------------ solving

    def solve(self, postures: Any = None, loads: Iterable[Any] = (), *,
              check: bool | None = None) -> "PostureSolution | PostureBatch":
        """Forces and activations holding one posture, or N, under the loads, checked in MuJoCo.

        One posture is a batch of one: ``{coordinate: value}``, a (Z,) array over
        ``model.coordinate_names`` or None (the model's default) give a
        :class:`PostureSolution`; a sequence of mappings or an (N, Z) array give a
        :class:`PostureBatch` whose row i equals the solution of posture i.

        Raises:
            ValueError: as :meth:`_solve_one`, naming the first bad row of a batch; an empty
                batch.
        """
        if _is_batch(postures):
            return self._solve_batch(postures, loads, check=check)
        return self._solve_one(postures, loads, check=check)

    def _solve_one(self, posture: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
                   loads: Iterable[Any] = (), *, check: bool | None = None) -> PostureSolution:
        """Forces and activations holding the posture under the loads, checked in MuJoCo.

        Args:
            posture: ``{coordinate: value}`` in rad (hinge) or m (slide), unnamed ones at the
                model's default; or a (Z,) array over ``model.coordinate_names``.
            loads: forces at sites (:class:`limbsim.PointLoad`, world frame, N).
            check: run the closed-loop check (default: the solver's ``check``).

        Raises:
            ValueError: unknown or coupled coordinates, values outside a range, unknown sites,
                and for Σa^p a muscle with no active force at its length.
        """
        mapping = self.posture_mapping(posture)
        site_loads = self.site_loads(loads)
        if self._fast_rows:  # the batch loop, for a batch of one
            check = self.check if check is None else check
            qpos = self.model.qpos(mapping)
            sol = self._row_loop.solve_one(qpos, site_loads, check, self.backend_note)
            if sol is not None:
                return sol
            if not self._row_loop.compiled:  # the Python loop around the compiled row
                found = self._row_loop.run(qpos[None], site_loads, check, one=True)
                if found.settled[0]:
                    return solution_of_row(self.model, self._dual_newton, found, qpos, 0,
                                           site_loads, found.checks[0], check, self.backend_note)
        st = musculoskeletal_statics(self.model, mapping, loads=site_loads, data=self._data)
        curves = st.curves
        total = float(sum(math.sqrt(sum(c * c for c in ld.force_N)) for ld in site_loads))
        extra: dict[str, Any] = {}
        if total > 0:  # the torque the muscles must supply per newton of the same loads
            extra = dict(load_torque_per_newton_Nm=-st.load_torque_Nm / total, load_N=total)
        silent = curves.active_force_N <= 0 if self.objective is Objective.SUM_ACTIVATION_POWER else None
        if silent is not None and silent.any():
            res = self._solve_without(silent, st, extra)
        elif self._dual_newton is not None:
            res = self._fast_sharing(st, extra)
        else:
            res = self.problem.solve(st.moment_arms_m, st.required_torque_Nm,
                               active_force_N=curves.active_force_N,
                               passive_force_N=curves.passive_force_N, **extra)
        if res.status is Status.INFEASIBLE and len(self.balanced) > 1:
            res = dataclasses.replace(res, message=(
                f"{res.message} The muscles balance {len(self.balanced)} coordinates here; the "
                f"world holds the rest: name fewer with balanced= or locked= (on the command "
                f"line --balance or --lock) if some of them are held in the task."))
        engaged = _engaged_limits(self.model, self._data, st)
        if engaged:
            res = dataclasses.replace(res, message=f"{res.message} {engaged}")
        activations = _activations(curves, res)
        closed, note = None, ""
        if not (self.check if check is None else check):
            note = "not checked (check=False)."
        elif not res.success:
            note = f"not checked: the force sharing did not solve the posture ({res.status.name})."
        elif not math.isfinite(lowest := float(activations.min())):  # NaN: some undefined
            note = "not checked: some activations are undefined (no active force at the muscle's length)."
        elif lowest < -ACTIVATION_ROUNDOFF or float(activations.max()) > 1.0 + ACTIVATION_ROUNDOFF:
            note = ("not checked: activations outside [0, 1] (the paper's bounds 0 <= F <= F0 allow a "
                    "force below the passive force); MuJoCo cannot be given them: use bounds='physiological'.")
        else:
            closed = check_balance_at(self.model, self._data, activations, loads=site_loads,
                                      tolerance_Nm=BALANCE_TOL_NM, velocity_done=True,
                                      activations_checked=True)
            if not closed.success:
                restored = _restore_equilibrium(st, res)
                if restored is not None:
                    trial = _activations(curves, restored)
                    check_again = check_balance_at(self.model, self._data, trial, loads=site_loads,
                                                   tolerance_Nm=BALANCE_TOL_NM, velocity_done=True)
                    if check_again.success:
                        res, activations, closed = restored, trial, check_again
            if not closed.success:
                # The promise of a solved posture is that MuJoCo holds it to BALANCE_TOL_NM; a
                # point the force sharing accepted but MuJoCo does not hold is not a success.
                res = dataclasses.replace(res, status=Status.INACCURATE, message=(
                    f"{res.message} But MuJoCo does not hold the posture with these activations: "
                    f"largest imbalance {closed.max_abs_balance_Nm:.3g} N·m, above the "
                    f"{BALANCE_TOL_NM:g} N·m allowed; the forces are kept, not an answer. Another "
                    f"objective (sum_activation_power, F01, F03) or a nearby posture may solve."))
        qpos = st.qpos.tolist()
        solved = {c.name: qpos[c.qpos_index] for c in self.model.coordinates}
        return PostureSolution._made(
            statics=st, sharing=res, activations=activations, balanced_joints=self.balanced,
            posture=solved, loads=site_loads, max_load_N=res.max_load_scale,
            min_load_N=res.min_load_scale, closed_loop=closed,
            closed_loop_note=note, backend_note=self.backend_note)

    def _fast_sharing(self, st: Statics, extra: Mapping[str, Any]) -> SharingResult:
        """The fast backend's force sharing of one posture whose statics this solver made.

        MuJoCo's curves give ``F0 FL >= 0`` and, for a muscle bias, ``F_PE >= 0``, so the
        physiological bounds ``F_PE <= F <= F_PE + F0 FL`` are ordered and the posture goes to
        the dual Newton method (compiled by numba where installed) without
        ``Formulation.posture``'s checks; the compiled path checks finiteness itself. Anything
        else (a negative passive force of an affine bias, non-finite statics, the paper's
        bounds) goes through ``ForceSharingProblem.solve``, its validation and its errors.
        Postures Newton does not solve go to the cvxpy reference either way."""
        fs = self._dual_newton
        started = time.perf_counter()
        curves = st.curves
        active, passive = curves.active_force_N, curves.passive_force_N
        # writable copies: numba compiles (and caches) its kernels for writable arrays, and the
        # statics' arrays are read-only
        arms, tau = st.moment_arms_m.copy(), st.required_torque_Nm.copy()
        direction = extra.get("load_torque_per_newton_Nm")
        res = None
        table = self.model.muscle_curve_table
        if (self.bounds is Bounds.PHYSIOLOGICAL
                and (table.nonnegative or (passive.min() >= 0.0 and active.min() >= 0.0))
                and (fs.compiled or math.isfinite(float(arms.sum()) + float(tau.sum()) + (
                    0.0 if direction is None else float(direction.sum()))))):
            posture = _Posture(arms, tau, active, passive, passive.copy(), passive + active,
                               None if direction is None else direction.copy(),
                               None if direction is None else extra["load_N"])
            res = fs._solve_posture(posture, started, bounds_ordered=True)
        if res is None:
            res = self.problem.solve(arms, tau, active_force_N=active, passive_force_N=passive,
                                     **extra)
        return res

    def _solve_without(self, silent: np.ndarray, st: Statics, extra: Mapping[str, Any]
                       ) -> SharingResult:
        """Σa^p when some muscles have no active force at their length (MuJoCo's FL = 0).

        Their activation is undefined (``a = (F - F_PE) / 0``) and MuJoCo gives them their
        passive force whatever the activation: they are held at ``F = F_PE``, their torque moves
        to the right-hand side, and the others share the rest (a problem built once per set of
        such muscles). The result is reported over every muscle; the bound multipliers of the
        held muscles are NaN (they have no bound of their own in that problem).
        """
        curves = st.curves
        key = tuple(np.flatnonzero(silent).tolist())
        live = ~silent
        problem = self._reduced.get(key)
        if problem is None:
            names = tuple(n for n, s in zip(self.model.muscle_names, silent) if not s)
            if not names:
                raise ValueError("No muscle produces active force at its length in this posture "
                                 "(MuJoCo's FL = 0 for all of them); nothing can be activated.")
            problem = ForceSharingProblem(
                muscle_names=names, joint_names=self.balanced, fmax_N=self.fmax_N[live],
                pcsa_m2=self.pcsa_m2[live], objective=self.objective, bounds=self.bounds,
                activation_exponent=self.activation_exponent, solver=self.problem.reference_solver)
            self._reduced[key] = problem
        arms = st.moment_arms_m
        held = curves.passive_force_N[silent]
        tau = st.required_torque_Nm - arms[:, silent] @ held
        part = problem.solve(arms[:, live], tau, active_force_N=curves.active_force_N[live],
                             passive_force_N=curves.passive_force_N[live], **extra)

        def full(values: np.ndarray | None, fill: Any) -> np.ndarray | None:
            if values is None:
                return None
            out = np.empty(len(silent))
            out[live] = values
            out[silent] = fill
            return out

        forces = full(part.forces_N, held if part.success else np.nan)
        held_names = ", ".join(n for n, s in zip(self.model.muscle_names, silent) if s)
        residual = arms @ forces - st.required_torque_Nm if part.success else part.residual_Nm
        return dataclasses.replace(
            part, muscle_names=self.model.muscle_names, forces_N=forces,
            required_torque_Nm=st.required_torque_Nm, residual_Nm=residual,
            lower_bound_N=full(part.lower_bound_N, held), upper_bound_N=full(part.upper_bound_N, held),
            lower_bound_dual=full(part.lower_bound_dual, np.nan),
            upper_bound_dual=full(part.upper_bound_dual, np.nan),
            message=part.message + f" No active force at their length (MuJoCo's FL = 0), so held at "
                    f"their passive force: {held_names}.")

    def _solve_batch(self, postures: Sequence[Mapping[str, float]] | np.ndarray, loads: Iterable[Any] = (), *,
                     check: bool | None = None) -> PostureBatch:
        """N postures with the same loads; row i equals ``solve(postures[i], loads)``.

        Args:
            postures: a sequence of ``{coordinate: value}`` mappings, or an (N, Z) array over
                ``model.coordinate_names``.
            loads: site loads acting on every posture.
            check: as for :meth:`solve`.

        Raises:
            ValueError: as :meth:`solve`, naming the first bad row; an empty batch.
        """
        if isinstance(postures, np.ndarray):
            if postures.ndim != 2:
                raise ValueError(f"A batch of postures as an array needs shape (N, "
                                 f"{len(self.model.coordinates)}); got shape {postures.shape}.")
            rows: list[Any] = list(postures)
        else:
            rows = list(postures)
        if not rows:
            raise ValueError("No postures given; give at least one.")
        loads = list(loads)
        if self._fast_rows:
            return self._solve_rows(rows, loads, self.check if check is None else check)
        solutions = []
        for i, row in enumerate(rows):
            try:
                solutions.append(self._solve_one(row, loads, check=check))
            except ValueError as exc:
                raise ValueError(f"Posture {i}: {exc}") from None
        return PostureBatch.of_solutions(solutions, coordinate_names=self.model.coordinate_names)

    def _solve_rows(self, rows: list[Any], loads: list[Any], check: bool) -> PostureBatch:
        """:meth:`_solve_batch` by the fast backend's loop over the rows
        (:mod:`limbsim.solve.mujoco_fast_rows`); the rows it leaves are solved by
        :meth:`_solve_one`, as ``solve`` of their posture."""
        started = time.perf_counter()
        mappings = []
        for i, row in enumerate(rows):
            try:
                mappings.append(self.posture_mapping(row))
            except ValueError as exc:
                raise ValueError(f"Posture {i}: {exc}") from None
        qpos_rows = self.model.qpos_many(mappings)
        try:
            site_loads = self.site_loads(loads)
        except ValueError as exc:
            raise ValueError(f"Posture 0: {exc}") from None
        found = self._row_loop.run(qpos_rows, site_loads, check)
        solved = {}
        for i in np.flatnonzero(~found.settled).tolist():
            try:
                solved[i] = self._solve_one(rows[i], loads, check=check)
            except ValueError as exc:
                raise ValueError(f"Posture {i}: {exc}") from None
        total = time.perf_counter() - started
        return batch_of_rows(self.model, self._dual_newton, found, qpos_rows, solved, site_loads,
                             check=check,
                             objective=self.objective, backend_note=self.backend_note,
                             solver_name=DUAL_NEWTON_SOLVER, timings_s={"total": total})

    def __repr__(self) -> str:
        return (f"MuJoCoMuscleSolver({self.model!r}, objective={self.objective.value}, "
                f"bounds={self.bounds.value}, backend={self.backend})")


def _is_batch(postures: Any) -> bool:
    """True for N postures: a sequence of mappings or a 2-D array (an empty sequence too, so that
    its error says a batch needs a posture)."""
    if postures is None or isinstance(postures, Mapping):
        return False
    if isinstance(postures, (list, tuple)) and (not postures or isinstance(postures[0], Mapping)):
        return True
    try:
        return np.ndim(postures) == 2
    except ValueError:
        return False


def _activations(curves: MuscleCurves, res: SharingResult) -> np.ndarray:
    """``(F - F_PE) / (F0 FL)`` where solved; 0 where ``FL = 0`` and ``F = F_PE``; NaN otherwise."""
    if not res.success:
        return np.full(len(curves.muscle_names), np.nan)
    return defined_activations(curves, res.forces_N)

