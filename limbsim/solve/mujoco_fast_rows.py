"""The fast backend's batch on a MuJoCo-muscle model: N postures written into (N, ...) arrays.

:meth:`limbsim.solve.mujoco_muscle_solver.MuJoCoMuscleSolver.solve` of N postures with the fast
backend (F01-F03, physiological bounds, numba's kernels) runs each posture through the same
computations as its one-posture path, in the same order on the same inputs, but writes the
results straight into the batch's arrays instead of building a statics, a curves, a
force-sharing result, a closed-loop verdict and a solution object per posture:

1. MuJoCo's stages at rest (those of :func:`limbsim.statics.general.statics_at`);
2. one compiled row (:func:`limbsim.solve.mujoco_row_kernel.row`): the muscle curves, the
   balanced terms, the bounds, the dual Newton force sharing and the activations;
3. the closed-loop check in the statics' ``MjData`` (as
   :func:`limbsim.solve.closed_loop.check_balance_at` runs it).

:class:`RowLoop` runs the whole loop as one compiled call where it can
(:mod:`limbsim.solve.mujoco_compiled_loop`), else the three steps from Python.

A posture that this loop does not settle alone is marked in :attr:`FastRows.settled` and left to
the one-posture path, which decides it as ``solve`` of that posture does: Newton not converged or
a load that may need the reference's load LP, activations that are not all defined within
[0, 1], a limit MuJoCo engages, a load torque too large to square, or a check MuJoCo does not
pass. The others equal ``solve`` of their posture to the bit (tests/test_mujoco_fast_rows.py).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from limbsim.model.model import Model
from limbsim.muscles.mujoco_muscle import ACTIVATION_TOL, made_curves
from limbsim.muscles.mujoco_muscle_compiled import TERMS
from limbsim.sharing import SharingBatch
from limbsim.sharing.result import _CODE, _OPTIMAL_CODE, Outcome  # the batch's status codes
from limbsim.solve.closed_loop import (ACTIVATION_ROUNDOFF, BALANCE_TOL_NM, BalanceCheck, _balance_check,
                                      check_balance_at)
from limbsim.solve.closed_loop import _plan as closed_loop_plan
from limbsim.solve.closed_loop import site_body
from limbsim.solve.mujoco_compiled_loop import compiled as compiled_loop
from limbsim.solve.posture_result import PostureBatch, PostureSolution, _BuiltOnRead
from limbsim.sharing.dual_newton import converged_result
from limbsim.statics.mechanics import PointLoad, Statics
from limbsim.solve.mujoco_row_kernel import SETTLED
from limbsim.statics.general import (LARGEST_SQUARABLE, many_curves, run_stages, site_load_force, statics_fields,
                                    statics_plan)

__all__ = ["FastRows", "RowLoop", "RowSolutions", "batch_of_rows", "solution_of_row"]

ENGAGED_LIMIT_TOL_NM = 1e-9
"""A limit constraint adding more than this at a balanced coordinate [N·m] is reported (by the
one-posture path, which these rows are then left to)."""


@dataclasses.dataclass(eq=False, slots=True)  # not frozen: made once per solve, on the hot path
class FastRows:
    """The arrays of N postures (``K`` muscles, ``J`` balanced coordinates); rows where
    :attr:`settled` is False hold whatever the loop had reached and are to be replaced.

    Attributes:
        settled: (N,) True where the loop solved and checked the posture alone.
        lengths_m, active_force_N, passive_force_N: (N, K) actuator lengths, ``F0 FL``, ``F_PE``.
        moment_arms_m: (N, J, K).
        terms_Nm: (N, TERMS, J) gravity, passive, other-actuator, constraint, load and
            required torque (:data:`~limbsim.muscles.mujoco_muscle_compiled.TERMS`).
        load_N: the loads' total magnitude [N] as the force sharing takes it (the same for
            every row).
        sharing_out: (N, 4K + 2J) the force sharing kernel's ``out`` of each row
            (:func:`limbsim.solve.fast_one.solve_one`); the next fields are views of it.
        forces_N, lower_bound_dual, upper_bound_dual, activations: (N, K).
        residual_Nm, dual_Nm: (N, J).
        objective_value: (N,); iterations: (N,) Newton's.
        balance_Nm, qacc: (N, J) MuJoCo's closed-loop balance and ``qacc`` at the balanced
            dofs; max_abs_qacc: (N,); tension_N: (N, K) MuJoCo's tensions (NaN where not
            checked).
        checks: (N,) the rows' :class:`~limbsim.solve.closed_loop.BalanceCheck` where kept, else
            None.
    """

    settled: np.ndarray
    lengths_m: np.ndarray
    active_force_N: np.ndarray
    passive_force_N: np.ndarray
    moment_arms_m: np.ndarray
    terms_Nm: np.ndarray
    load_N: float
    sharing_out: np.ndarray
    forces_N: np.ndarray
    lower_bound_dual: np.ndarray
    upper_bound_dual: np.ndarray
    activations: np.ndarray
    residual_Nm: np.ndarray
    dual_Nm: np.ndarray
    objective_value: np.ndarray
    iterations: np.ndarray
    balance_Nm: np.ndarray
    qacc: np.ndarray
    max_abs_qacc: np.ndarray
    tension_N: np.ndarray
    checks: list[BalanceCheck | None]


class RowLoop:
    """The fast backend's loop over postures of one solver: its model, ``MjData`` and force
    sharing (a :class:`~limbsim.sharing.dual_newton.FastSharing` with compiled kernels), with
    everything the loop passes at every call found once (MjData's views, whose buffers stay
    where they are for the data's life; the model's constants; the check's plan).

    The whole loop runs as one compiled call (:mod:`limbsim.solve.mujoco_compiled_loop`) where
    that can run; else posture by posture from Python around the compiled row
    (:func:`limbsim.solve.mujoco_row_kernel.row`) and :func:`check_balance_at`.
    """

    def __init__(self, model: Model, data: Any, sharing: Any, row: Any) -> None:
        self.model, self.data, self.sharing, self._row = model, data, sharing, row
        plan = self._plan = statics_plan(model)
        table = model.muscle_curve_table
        d, m = data, model.mj_model
        self._k, self._j = len(model.muscles), len(plan.balanced_dofs)
        self._views = (d.actuator_length, model._muscle_actuator_ids, table._params,
                       d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind,
                       plan.balanced_dofs, d.qfrc_bias, d.qfrc_passive, d.qfrc_actuator,
                       d.qfrc_constraint)
        self._constants = sharing.row_constants()
        self._limits = (ACTIVATION_TOL, ACTIVATION_ROUNDOFF, ENGAGED_LIMIT_TOL_NM, LARGEST_SQUARABLE)
        self._no_load = np.zeros(m.nv)
        self._check_plan = check_plan = closed_loop_plan(model)
        self._loads: tuple[tuple[PointLoad, ...], tuple] | None = None
        self._layout = row_layout(self._k, self._j, m.nq)
        self._one: tuple | None = None  # a workspace for one posture, reused
        self._one_block = self._one_qpos = np.empty(0)  # its flat block and configuration (1, nq)
        self._one_call: tuple | None = None  # solve_one's call: (key, arguments, qpos, states, ...)
        self._compiled = None
        found = compiled_loop()
        if found is not None and check_plan.activation_error is None and plan.jacobian is not None:
            function, addresses = found
            (length, muscle_ids, params, moment, rownnz, rowadr, colind, dofs, bias, passive_q,
             actuator_q, constraint_q) = self._views
            held = check_plan.held_jacobian if check_plan.held_jacobian is not None \
                else np.zeros((m.nv, 0))
            self._compiled = function
            self._head = (addresses, m._address, d._address, d.qpos, d.qvel, d.ctrl, d.act,
                          d.qfrc_applied, d.xfrc_applied, d.qacc, length, moment, rownnz, rowadr,
                          colind, bias, passive_q, actuator_q, constraint_q, d.site_xpos, d.xipos,
                          d.qfrc_smooth, d.actuator_force, muscle_ids, params, dofs,
                          table.fmax_N, *self._constants, *self._limits)
            self._check_args = (check_plan.ctrl_index, check_plan.ctrl_gets_activation,
                                check_plan.act_index, check_plan.act_muscles,
                                bool(check_plan.ctrl_whole and m.nu == self._k),
                                bool(check_plan.act_whole and m.na == self._k),
                                check_plan.held_dofs, held, check_plan.free_dofs, BALANCE_TOL_NM)
            self._jacp = np.zeros((3, m.nv))

    @property
    def compiled(self) -> bool:
        """True when the whole loop runs as one compiled call."""
        return self._compiled is not None

    def solve_one(self, qpos: np.ndarray, loads: tuple[PointLoad, ...], check: bool,
                  backend_note: str) -> PostureSolution | None:
        """One checked configuration ``qpos`` (nq,) by the compiled loop, as a batch of one: its
        solution, or None where the loop does not settle it (or is not compiled here); the
        caller then solves it by the one-posture path. The call's arguments are kept for the
        last loads and ``check`` given (a solve of the same loads builds nothing but the answer)."""
        if self._compiled is None:
            return None
        key = (tuple(loads), bool(check))
        if self._one_call is None or self._one_call[0] != key:
            work = self._workspace(1, True)
            total = float(sum(math.sqrt(sum(c * c for c in ld.force_N)) for ld in loads))
            magnitude = float(sum(math.hypot(*ld.force_N) for ld in loads))
            args = (*self._head, *self._load_args(loads), total, self._jacp, bool(check),
                    *self._check_args, self._one_qpos, *work)
            self._one_call = (key, args, self._one_qpos, work[-1], work[8], work[7], work[11],
                              magnitude)
        _, args, qbuf, states, value, iterations, max_qacc, magnitude = self._one_call
        qbuf[0] = qpos
        started = time.perf_counter()
        self._compiled(*args)
        if states[0] != SETTLED:
            return None
        return solution_of(self.model, self.sharing, self._one_block.copy(), self._layout,
                           float(value[0]), int(iterations[0]), float(max_qacc[0]), loads,
                           magnitude, None, check, backend_note, time.perf_counter() - started)

    def run(self, qpos_rows: np.ndarray, loads: tuple[PointLoad, ...], check: bool, *,
            one: bool = False) -> FastRows:
        """Statics, force sharing, activations and (with ``check``) the closed-loop check of N
        checked configurations ``qpos_rows`` (N, nq) under the same site loads.

        With ``one`` (a solve of one posture by the Python loop, whose solution copies what it
        keeps; the compiled loop solves one posture by :meth:`solve_one`) the arrays are a
        workspace the next call with ``one`` overwrites, and the row's :class:`BalanceCheck` is
        kept in :attr:`FastRows.checks`.
        """
        n = qpos_rows.shape[0]
        # the load's magnitude as the one-posture path's force sharing takes it
        total = float(sum(math.sqrt(sum(c * c for c in ld.force_N)) for ld in loads))
        work = self._workspace(n, one)
        states = work[-1]
        checks: list[BalanceCheck | None] = [None] * n
        if self._compiled is not None:
            self._compiled(*self._head, *self._load_args(loads), total, self._jacp, bool(check),
                           *self._check_args, qpos_rows, *work)
            settled = states == SETTLED
        else:
            settled = self._python_loop(qpos_rows, loads, check, total, work, checks, one)
        return self._rows_of(work, settled, total, checks)

    def _rows_of(self, work: tuple, settled: np.ndarray, total: float, checks: list) -> FastRows:
        """The :class:`FastRows` over the loop's output arrays ``work``."""
        k, j = self._k, self._j
        (lengths, active, passive, arms, terms, solved, activations, iterations, value, balance,
         qacc, max_qacc, tension, _) = work
        return FastRows(settled=settled, lengths_m=lengths, active_force_N=active,
                        passive_force_N=passive, moment_arms_m=arms, terms_Nm=terms, load_N=total,
                        sharing_out=solved, forces_N=solved[:, :k],
                        lower_bound_dual=solved[:, k:2 * k], upper_bound_dual=solved[:, 2 * k:3 * k],
                        activations=activations, residual_Nm=solved[:, 4 * k:4 * k + j],
                        dual_Nm=solved[:, 4 * k + j:], objective_value=value,
                        iterations=iterations, balance_Nm=balance, qacc=qacc,
                        max_abs_qacc=max_qacc, tension_N=tension, checks=checks)

    def _python_loop(self, qpos_rows: np.ndarray, loads: tuple[PointLoad, ...], check: bool,
                     total: float, work: tuple, checks: list, one: bool) -> np.ndarray:
        """The loop from Python: MuJoCo's stages, the compiled row, the check; the settled rows."""
        model, d, m = self.model, self.data, self.model.mj_model
        outputs = work[:9]
        activations, balance, qacc, max_qacc, tension = work[6], *work[9:13]
        settled = np.zeros(qpos_rows.shape[0], dtype=bool)
        fmax = model.muscle_curve_table.fmax_N
        for i in range(qpos_rows.shape[0]):
            run_stages(m, d, qpos_rows[i])
            load_q = site_load_force(model, d, loads) if loads else self._no_load
            state = self._row(i, *self._views, load_q, total, fmax, *self._constants,
                              *self._limits, *outputs)
            if state != SETTLED:
                continue  # the one-posture path decides it, and says why
            if check:
                closed = check_balance_at(model, d, activations[i], loads=loads,
                                          tolerance_Nm=BALANCE_TOL_NM, velocity_done=True,
                                          activations_checked=True)
                if not closed.success:
                    continue  # the one-posture path tries its restoration, then reports
                balance[i], qacc[i], tension[i] = closed.balance_Nm, closed.qacc, closed.tension_N
                max_qacc[i] = closed.max_abs_qacc
                if one:
                    checks[i] = closed
            settled[i] = True
        return settled

    def _workspace(self, n: int, one: bool) -> tuple:
        """The loop's output arrays for n rows (NaN where a row is not reached); for ``one``
        the reused workspace of one row, whose float arrays and configuration are views of one
        flat block (:attr:`_one_block`, laid out by :func:`row_layout`), so that a solution
        copies the row in one call."""
        if one and self._one is not None:  # (no reset: a row is read only where settled, and
            return self._one               # settling writes it whole)
        k, j = self._k, self._j
        if one:
            layout = self._layout
            block = self._one_block = np.full(layout["end"], np.nan)
            views = {name: block[item[0]].reshape((1, *item[1]))
                     for name, item in layout.items() if name != "end"}
            work = (views["lengths"], views["active"], views["passive"], views["arms"],
                    views["terms"], views["out"], views["activations"], np.zeros(1, dtype=np.int32),
                    np.full(1, np.nan), views["balance"], views["qacc"], np.full(1, np.nan),
                    views["tension"], np.zeros(1, dtype=np.int64))
            self._one_qpos = views["qpos"]
            self._one = work
            return work
        return (np.empty((n, k)), np.empty((n, k)), np.empty((n, k)), np.empty((n, j, k)),
                np.empty((n, TERMS, j)), np.full((n, 4 * k + 2 * j), np.nan),
                np.full((n, k), np.nan), np.zeros(n, dtype=np.int32), np.full(n, np.nan),
                np.full((n, j), np.nan), np.full((n, j), np.nan), np.full(n, np.nan),
                np.full((n, k), np.nan), np.zeros(n, dtype=np.int64))

    def _load_args(self, loads: tuple[PointLoad, ...]) -> tuple:
        """(site ids, body ids, forces (L, 3)) of the loads, kept for the last loads given."""
        if self._loads is not None and self._loads[0] == loads:
            return self._loads[1]
        sites = [site_body(self.model, self._check_plan, ld.site) for ld in loads]
        args = (np.array([s for s, _ in sites], dtype=np.int64),
                np.array([b for _, b in sites], dtype=np.int64),
                np.array([ld.force_N for ld in loads], dtype=float).reshape(len(loads), 3))
        self._loads = (tuple(loads), args)
        return args



def row_layout(k: int, j: int, nq: int) -> dict[str, Any]:
    """Where one row's arrays sit in a flat block: {name: (slice, shape)}, and ``"end"`` its
    length. ``out`` is the force sharing kernel's output (4K + 2J; the forces first), ``qpos``
    the row's configuration; the others as in :class:`FastRows`."""
    layout: dict[str, Any] = {}
    start = 0
    for name, shape in (("lengths", (k,)), ("active", (k,)), ("passive", (k,)), ("arms", (j, k)),
                        ("terms", (TERMS, j)), ("out", (4 * k + 2 * j,)), ("activations", (k,)),
                        ("balance", (j,)), ("qacc", (j,)), ("tension", (k,)), ("qpos", (nq,))):
        size = math.prod(shape)
        layout[name] = (slice(start, start + size), shape)
        start += size
    layout["end"] = start
    return layout


def solution_of_row(model: Model, sharing: Any, rows: FastRows, qpos: np.ndarray, i: int,
                    loads: tuple[PointLoad, ...], closed: BalanceCheck | None, check: bool,
                    backend_note: str, solve_time_s: float = 0.0) -> PostureSolution:
    """The :class:`PostureSolution` of settled row ``i`` (``qpos`` its configuration), equal to
    the one the one-posture path builds from the same numbers (:func:`solution_of` of the row's
    arrays copied into one block); ``closed`` is the row's check (None: built from the row's
    arrays where ``check``), ``solve_time_s`` the force-sharing result's time (the loop's, per
    row)."""
    magnitude = float(sum(math.hypot(*ld.force_N) for ld in loads))  # as the statics' load_N
    block = np.concatenate([
        rows.lengths_m[i], rows.active_force_N[i], rows.passive_force_N[i],
        rows.moment_arms_m[i].ravel(), rows.terms_Nm[i].ravel(), rows.sharing_out[i],
        rows.activations[i], rows.balance_Nm[i], rows.qacc[i], rows.tension_N[i], qpos])
    layout = row_layout(rows.lengths_m.shape[1], rows.balance_Nm.shape[1], qpos.shape[0])
    return solution_of(model, sharing, block, layout, float(rows.objective_value[i]),
                       int(rows.iterations[i]), float(rows.max_abs_qacc[i]), loads, magnitude,
                       closed, check, backend_note, solve_time_s)


def solution_of(model: Model, sharing: Any, block: np.ndarray, layout: dict[str, Any],
                value: float, iterations: int, max_abs_qacc: float,
                loads: tuple[PointLoad, ...], load_N: float, closed: BalanceCheck | None,
                check: bool, backend_note: str, solve_time_s: float) -> PostureSolution:
    """The solution of one settled row from ``block``, a flat array made for it alone that holds
    the row's arrays as :func:`row_layout` lays them out (made read-only here): its forces and
    activations are views of it, and its statics, force-sharing result and closed-loop check
    are built from it when first read (:class:`~limbsim.solve.posture_result._BuiltOnRead`);
    ``load_N`` the loads' magnitude as the statics take it."""
    block.setflags(write=False)  # and so every view of it
    out_span, k = layout["out"][0], layout["lengths"][1][0]
    statics = (_statics_of_block, (model.balanced, model.muscle_names, model._balanced_qpos,
                                   model.muscle_curve_table.fmax_N, block, layout, load_N))
    result = (_sharing_of_block, (sharing._converged, block, layout, value, iterations,
                                  solve_time_s))
    note = "" if check else "not checked (check=False)."
    if check and closed is None:  # built on read, as the statics
        closed = (_check_of_block, (model.balanced, model.muscle_names, block, layout,
                                    max_abs_qacc))
    values = block[layout["qpos"][0]].tolist()
    posture = {c.name: values[c.qpos_index] for c in model.coordinates}
    return _BuiltOnRead._made_on_read(
        statics=statics, hill=None, sharing=result,
        forces_N=block[out_span.start:out_span.start + k],
        activations=block[layout["activations"][0]], balanced_joints=model.balanced,
        posture=posture, loads=loads, closed_loop=closed, closed_loop_note=note,
        backend_note=backend_note)


def _views(block: np.ndarray, layout: dict[str, Any], *names: str) -> list[np.ndarray]:
    """The arrays ``names`` of a row's ``block`` (:func:`row_layout`), as views."""
    return [block[layout[n][0]].reshape(layout[n][1]) for n in names]


def _statics_of_block(balanced: tuple[str, ...], muscle_names: tuple[str, ...],
                      balanced_qpos: np.ndarray, fmax_N: np.ndarray, block: np.ndarray,
                      layout: dict[str, Any], load_N: float) -> Statics:
    """The statics of one row (its block's views; plain values, so that a solution holding
    them pickles without its model), as
    :func:`~limbsim.statics.general.musculoskeletal_statics` builds them from the same numbers."""
    lengths, active, passive, arms, terms, qpos = _views(
        block, layout, "lengths", "active", "passive", "arms", "terms", "qpos")
    gravity, passive_t, other, constraint, load, required = terms
    per_newton = dict(load_torque_per_newton_Nm=load / load_N) if load_N > 0 else {}
    statics = Statics._made(
        joint_names=balanced, muscle_names=muscle_names, angles_rad=qpos[balanced_qpos],
        mtu_length_m=lengths, moment_arms_m=arms, gravity_torque_Nm=gravity, load_torque_Nm=load,
        required_torque_Nm=required, **per_newton, passive_torque_Nm=passive_t,
        other_actuator_torque_Nm=other, constraint_torque_Nm=constraint, qpos=qpos)
    vars(statics).update(load_N=load_N,
                         curves=made_curves(muscle_names, fmax_N, lengths, active, passive))
    return statics


def _sharing_of_block(common: dict[str, Any], block: np.ndarray, layout: dict[str, Any],
                      value: float, iterations: int, solve_time_s: float) -> Any:
    """The converged force-sharing result of one row's block (:func:`converged_result`)."""
    out, terms, active, passive = _views(block, layout, "out", "terms", "active", "passive")
    upper = passive + active
    upper.setflags(write=False)
    return converged_result(common, out, terms[5], value, iterations, passive, upper,
                            solve_time_s)


def _check_of_block(balanced: tuple[str, ...], muscle_names: tuple[str, ...],
                    block: np.ndarray, layout: dict[str, Any], max_abs_qacc: float) -> BalanceCheck:
    """The closed-loop check of one row's block, as the loop made it."""
    balance, qacc, tension = _views(block, layout, "balance", "qacc", "tension")
    return _balance_check(coordinate_names=balanced, muscle_names=muscle_names,
                          balance_Nm=balance, qacc=qacc, max_abs_qacc=max_abs_qacc,
                          tension_N=tension, tolerance_Nm=BALANCE_TOL_NM)


class RowSolutions(Sequence):
    """The N solutions of a batch, built from its rows when asked for (row ``i`` as ``solve``
    of posture ``i`` returns it); the rows the one-posture path solved are kept as it made them."""

    def __init__(self, model: Model, sharing: Any, rows: FastRows, qpos_rows: np.ndarray,
                 solved: dict[int, PostureSolution], loads: tuple[PointLoad, ...], check: bool,
                 backend_note: str) -> None:
        self._model, self._sharing, self._rows, self._qpos = model, sharing, rows, qpos_rows
        self._solved, self._loads, self._check, self._note = solved, loads, check, backend_note

    def __len__(self) -> int:
        return self._qpos.shape[0]

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[r] for r in range(*i.indices(len(self)))]
        n = len(self)
        if not -n <= int(i) < n:
            raise IndexError(f"Posture index {i!r} is outside the batch of {n} postures.")
        i = int(i) % n
        solved = self._solved.get(i)
        if solved is not None:
            return solved
        return solution_of_row(self._model, self._sharing, self._rows, self._qpos[i], i,
                               self._loads, None, self._check, self._note)


def batch_of_rows(model: Model, sharing: Any, rows: FastRows, qpos_rows: np.ndarray,
                  solved: dict[int, PostureSolution], loads: tuple[PointLoad, ...], *, check: bool,
                  objective: Any, backend_note: str, solver_name: str,
                  timings_s: dict[str, float]) -> PostureBatch:
    """The :class:`PostureBatch` of the loop's rows, the rows the one-posture path ``solved``
    ({row: its solution}) put in their place: row ``i`` is ``solve`` of posture ``i``."""
    n = qpos_rows.shape[0]
    statics = statics_fields(model, qpos_rows, rows.lengths_m, rows.moment_arms_m, rows.terms_Nm,
                             loads)
    active, passive = rows.active_force_N.copy(), rows.passive_force_N.copy()
    lengths = statics["mtu_length_m"]
    arrays = dict(forces_N=rows.forces_N, objective_value=rows.objective_value,
                   iterations=rows.iterations, required_torque_Nm=statics["required_torque_Nm"].copy(),
                   residual_Nm=rows.residual_Nm, dual_Nm=rows.dual_Nm,
                   deficit_Nm=np.zeros_like(rows.dual_Nm), max_load_scale=np.full(n, np.nan),
                   min_load_scale=np.full(n, np.nan), lower_bound_N=passive.copy(),
                   upper_bound_N=passive + active, lower_bound_dual=rows.lower_bound_dual,
                   upper_bound_dual=rows.upper_bound_dual)
    status = np.full(n, _OPTIMAL_CODE, dtype=np.int8)
    outcome = np.full(n, Outcome.NEWTON, dtype=np.int8)
    activations = rows.activations
    messages: dict[int, str] = {}
    solvers: dict[int, str] = {}
    balance = np.where(rows.settled, np.max(np.abs(rows.balance_Nm), axis=1), np.nan)
    for i, sol in solved.items():  # the one-posture path's rows in their place
        st, res = sol.statics, sol.sharing
        for name in statics:
            statics[name][i] = getattr(st, name)
        lengths[i], active[i], passive[i] = (st.curves.length_m, st.curves.active_force_N,
                                             st.curves.passive_force_N)
        for name in arrays:
            value = getattr(res, name)
            arrays[name][i] = np.nan if value is None else value
        status[i] = _CODE[res.status]
        outcome[i] = Outcome.NEWTON if res.solver == solver_name else Outcome.REFERENCE
        messages[i], solvers[i] = res.message, res.solver
        activations[i] = sol.activations
        balance[i] = np.nan if sol.closed_loop is None else sol.closed_loop.max_abs_balance_Nm
    if not check:
        balance[:] = np.nan
    curves = many_curves(model, lengths, active, passive)
    statics_batch = Statics(joint_names=model.balanced, muscle_names=model.muscle_names,
                            curves=curves, **statics)
    sharing_batch = SharingBatch(
        muscle_names=model.muscle_names, joint_names=model.balanced, objective=objective,
        status_code=status, outcome=outcome, messages=messages, solvers=solvers,
        solve_time_s=float(timings_s.get("solver", 0.0)), **arrays)
    solutions = RowSolutions(model, sharing, rows, qpos_rows, solved, loads, check, backend_note)
    coordinates = model.coordinates
    postures = qpos_rows[:, [c.qpos_index for c in coordinates]]
    batch = PostureBatch(
        statics=statics_batch, sharing=sharing_batch, activations=_read_only(activations),
        balanced_joints=model.balanced, active_force_N=curves.active_force_N,
        passive_force_N=curves.passive_force_N, timings_s=dict(timings_s),
        coordinate_names=model.coordinate_names, postures=_read_only(postures),
        max_abs_balance_Nm=_read_only(balance), solutions=solutions)
    return batch


def _read_only(values: np.ndarray) -> np.ndarray:
    values.setflags(write=False)
    return values
