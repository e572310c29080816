"""Closed-loop check: do the computed activations hold the posture in MuJoCo's own physics?

:func:`check_balance` sets the activations on MuJoCo's muscle actuators (bypassing activation
dynamics: ``act = ctrl = a``, so that ``d act / dt = 0``), applies the loads as
``xfrc_applied`` at the sites, runs MuJoCo's forward dynamics at ``qvel = 0`` (``mj_forward``'s
stages, the position stage shared with the statics: :func:`check_balance_at`) and reports the generalised
force balance

    balance = T^T (qfrc_actuator + qfrc_passive + qfrc_applied + J^T xfrc_applied - qfrc_bias)

at the balanced coordinates (MuJoCo's ``qfrc_smooth``, mapped to the independent coordinates by
``T = dq/dz``; see :mod:`limbsim.model.musculoskeletal`). ``qfrc_constraint`` is left out on purpose:
with couplings, what holds the posture is the balance of *applied* forces along the motions the
couplings allow; the couplings' constraint forces do no work along them (``T^T J_eq^T = 0``).
A static-optimisation solution must give ``|balance| <= BALANCE_TOL_NM``.

The coordinates held by the world (locked ones, free and ball joints) receive the holding force
as ``qfrc_applied``, so that ``qacc`` shows what MuJoCo's forward dynamics does with the rest.
Without couplings ``qacc`` is then zero to round-off; with couplings MuJoCo's equality
constraints are soft (``solref``/``solimp``), and a coupled joint whose own torque is carried by
its driver accelerates a little while the constraint force builds up: ``qacc`` is reported, not
asserted.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from limbsim.arrays import frozen_float_array as _frozen
from limbsim.model.model import Model
from limbsim.statics.general import statics_plan
from limbsim.statics.mechanics import PointLoad

__all__ = ["BALANCE_TOL_NM", "ACTIVATION_ROUNDOFF", "BalanceCheck", "check_balance", "check_balance_at",
           "set_activations"]

BALANCE_TOL_NM = 1e-8
"""N·m (or N on slide joints): the largest balance a solution may leave. Round-off of the force
sharing and of MuJoCo's sums is ~1e-12 N·m on models of tens of muscles."""


ACTIVATION_ROUNDOFF = 1e-9
"""Activations this far outside [0, 1] are accepted and passed to MuJoCo unchanged: a force on its
physiological bound gives ``a = 1`` only up to round-off of ``(F - F_PE) / (F0 FL)``."""


@dataclasses.dataclass(frozen=True, eq=False)
class BalanceCheck:
    """MuJoCo's verdict on a set of activations.

    Attributes:
        coordinate_names: (J,) the balanced coordinates.
        muscle_names: (K,) the muscles.
        balance_Nm: (J,) net generalised force at the balanced coordinates (see the module docstring).
        qacc: (J,) MuJoCo's ``qacc`` at the balanced coordinates' dofs [rad/s² or m/s²].
        max_abs_qacc: the largest ``|qacc|`` over every dof.
        tension_N: (K,) MuJoCo's muscle tensions, ``-actuator_force`` [N].
        tolerance_Nm: the threshold the balance is held to.
    """

    coordinate_names: tuple[str, ...]
    muscle_names: tuple[str, ...]
    balance_Nm: np.ndarray
    qacc: np.ndarray
    max_abs_qacc: float
    tension_N: np.ndarray
    tolerance_Nm: float = BALANCE_TOL_NM

    def __post_init__(self) -> None:
        for name in ("balance_Nm", "qacc", "tension_N"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @functools.cached_property
    def max_abs_balance_Nm(self) -> float:
        """The largest ``|balance|`` [N·m] (NaN when a balance is NaN)."""
        return _max_abs(self.balance_Nm)

    @property
    def success(self) -> bool:
        """True when every balanced coordinate is in balance within ``tolerance_Nm``."""
        return self.max_abs_balance_Nm <= self.tolerance_Nm

    @property
    def message(self) -> str:
        """One sentence: balanced or not, and where the largest imbalance is."""
        worst = int(np.argmax(np.abs(self.balance_Nm)))
        state = "holds" if self.success else "does not hold"
        return (f"MuJoCo {state} the posture: largest imbalance {self.balance_Nm[worst]:.3g} N·m at "
                f"{self.coordinate_names[worst]!r} (tolerance {self.tolerance_Nm:g} N·m).")


def set_activations(model: Model, data: mujoco.MjData, activations: Any) -> None:
    """Sets muscle activations on MuJoCo's actuators, bypassing activation dynamics.

    For a muscle with an activation state (``dyntype`` muscle, filter), ``act = ctrl = a`` makes
    ``d act/dt = 0`` whether or not ``actearly`` is set; an integrator gets ``act = a`` and
    ``ctrl = 0``; without dynamics ``ctrl = a``. Every other actuator gets zero control.

    Args:
        model: the loaded model.
        data: its ``MjData``; ``ctrl`` and ``act`` are overwritten.
        activations: (K,) activations in [0, 1] (within ``ACTIVATION_ROUNDOFF``), in
            ``model.muscle_names`` order.

    Raises:
        ValueError: wrong shape, non-finite values or values outside [0, 1] (the muscle is named),
            or an activation dynamics type this function does not know how to bypass.
    """
    a = np.asarray(activations, dtype=float)
    _check_activations(model, a)
    _write_activations(model, data, a, _plan(model))


def _check_activations(model: Model, a: np.ndarray) -> None:
    """:func:`set_activations`' errors for activations that are not K finite numbers in [0, 1]."""
    k = len(model.muscles)
    if a.shape != (k,):
        raise ValueError(f"activations must be {k} finite numbers in [0, 1], one per muscle; got shape {a.shape}.")
    if k:
        lowest, highest = float(a.min()), float(a.max())  # NaN if any is NaN
        if not (-ACTIVATION_ROUNDOFF <= lowest and highest <= 1.0 + ACTIVATION_ROUNDOFF):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"activations must be {k} finite numbers in [0, 1], one per muscle; got "
                                 f"shape {a.shape} with non-finite values.")
            i = int(np.flatnonzero((a < -ACTIVATION_ROUNDOFF) | (a > 1.0 + ACTIVATION_ROUNDOFF))[0])
            raise ValueError(f"Activation of {model.muscle_names[i]!r} is {a[i]:.6g}, outside [0, 1]; a muscle "
                             f"cannot push nor exceed full activation.")


def _write_activations(model: Model, data: mujoco.MjData, a: np.ndarray, plan: "_Plan") -> None:
    """:func:`set_activations` of checked activations (K,) float64."""
    m, k = model.mj_model, a.shape[0]
    if plan.activation_error is None:  # every muscle's dynamics known: two scatters
        ctrl, act = data.ctrl, data.act
        if plan.ctrl_whole and ctrl.shape[0] == k:  # every control a muscle's, in order, = a
            ctrl[:] = a
        else:
            ctrl.fill(0.0)
            ctrl[plan.ctrl_index] = np.where(plan.ctrl_gets_activation, a, 0.0)
        if plan.act_whole and act.shape[0] == k:  # every activation state a muscle's, in order
            act[:] = a
        else:
            act.fill(0.0)
            act[plan.act_index] = a[plan.act_muscles]
        return
    data.ctrl[:] = 0.0
    data.act[:] = 0.0
    keep_ctrl = (mujoco.mjtDyn.mjDYN_MUSCLE, mujoco.mjtDyn.mjDYN_FILTER, mujoco.mjtDyn.mjDYN_FILTEREXACT)
    for muscle, value in zip(model.muscles, a):
        actuator = muscle.actuator_id
        dyn = mujoco.mjtDyn(m.actuator_dyntype[actuator])
        ctrl = int(m.actuator_ctrladr[actuator])
        if dyn == mujoco.mjtDyn.mjDYN_NONE:
            data.ctrl[ctrl] = value
            continue
        if m.actuator_actnum[actuator] != 1 or not (dyn in keep_ctrl or dyn == mujoco.mjtDyn.mjDYN_INTEGRATOR):
            raise ValueError(f"Muscle {muscle.name!r} has activation dynamics {dyn.name} with "
                             f"{m.actuator_actnum[actuator]} states; only none, muscle, filter, "
                             f"filterexact and integrator can be bypassed.")
        act = int(m.actuator_actadr[actuator])
        data.act[act] = value
        data.ctrl[ctrl] = value if dyn in keep_ctrl else 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class _Plan:
    """What the check of one model needs at every posture, found once (see :func:`_plan`).

    Attributes:
        ctrl_index: (K,) each muscle's ``ctrl`` slot.
        ctrl_gets_activation: (K,) True where ``ctrl = a`` (no dynamics, muscle, filter), False
            where ``ctrl = 0`` (integrator).
        act_index: the ``act`` slots of the muscles with an activation state.
        act_muscles: (K,) True for those muscles (the order of ``act_index``).
        activation_error: None, or a muscle's dynamics :func:`set_activations` cannot bypass (it
            then runs its loop, which names the muscle).
        balanced_columns: (J,) the balanced coordinates' columns of ``T``.
        balanced_dofs: (J,) their dofs.
        held_columns: the other independent coordinates' columns of ``T``.
        held_dofs: their dofs.
        free_dofs: the dofs of free and ball joints.
        ctrl_whole: True when the muscles' ``ctrl`` slots are 0..K-1 in order and each gets its
            activation (with K slots in all: one copy, no scatter).
        act_whole: True when the muscles' ``act`` slots are 0..K-1 in order (likewise).
        held_jacobian: (nv x H) ``T``'s held columns when ``T`` is the same at every posture
            (:class:`~limbsim.statics.general.StaticsPlan`), else None.
        site_bodies: ``{site name: (site id, body id)}`` of the load sites met so far.
    """

    ctrl_index: np.ndarray
    ctrl_gets_activation: np.ndarray
    act_index: np.ndarray
    act_muscles: np.ndarray
    activation_error: str | None
    balanced_columns: np.ndarray
    balanced_dofs: np.ndarray
    held_columns: np.ndarray
    held_dofs: np.ndarray
    free_dofs: np.ndarray
    ctrl_whole: bool
    act_whole: bool
    held_jacobian: np.ndarray | None
    site_bodies: dict[str, tuple[int, int]]


_PLANS: "weakref.WeakKeyDictionary[Model, _Plan]" = weakref.WeakKeyDictionary()


def _plan(model: Model) -> _Plan:
    """The model's :class:`_Plan`, built on first use and kept while the model lives."""
    plan = _PLANS.get(model)
    if plan is not None:
        return plan
    m = model.mj_model
    keep_ctrl = (mujoco.mjtDyn.mjDYN_MUSCLE, mujoco.mjtDyn.mjDYN_FILTER, mujoco.mjtDyn.mjDYN_FILTEREXACT)
    ctrl, gets, act, has_act, error = [], [], [], [], None
    for muscle in model.muscles:
        actuator = muscle.actuator_id
        dyn = mujoco.mjtDyn(m.actuator_dyntype[actuator])
        ctrl.append(int(m.actuator_ctrladr[actuator]))
        if dyn == mujoco.mjtDyn.mjDYN_NONE:
            gets.append(True)
            has_act.append(False)
            continue
        if m.actuator_actnum[actuator] != 1 or not (dyn in keep_ctrl or dyn == mujoco.mjtDyn.mjDYN_INTEGRATOR):
            error = error or muscle.name
        gets.append(dyn in keep_ctrl)
        has_act.append(True)
        act.append(int(m.actuator_actadr[actuator]))
    balanced = set(model.balanced)
    held = [i for i, c in enumerate(model.coordinates) if c.name not in balanced]
    held_columns = np.array(held, dtype=int)
    jacobian = statics_plan(model).jacobian
    held_jacobian = None
    if jacobian is not None:
        held_jacobian = np.ascontiguousarray(jacobian[:, held_columns])
        held_jacobian.setflags(write=False)
    plan = _Plan(
        ctrl_index=np.array(ctrl, dtype=int), ctrl_gets_activation=np.array(gets, dtype=bool),
        act_index=np.array(act, dtype=int), act_muscles=np.array(has_act, dtype=bool),
        activation_error=error, balanced_columns=model.balanced_columns,
        balanced_dofs=np.array([model.coordinate(n).dof_index for n in model.balanced], dtype=int),
        held_columns=held_columns,
        held_dofs=np.array([model.coordinates[i].dof_index for i in held], dtype=int),
        free_dofs=_free_and_ball_dofs(model),
        ctrl_whole=ctrl == list(range(len(ctrl))) and all(gets),
        act_whole=all(has_act) and act == list(range(len(act))),
        held_jacobian=held_jacobian, site_bodies={})
    _PLANS[model] = plan
    return plan


def site_body(model: Model, plan: _Plan, site: str) -> tuple[int, int]:
    """(site id, body id) of a load site: the body whose ``xfrc_applied`` carries its load, kept
    in the check's plan."""
    ids = plan.site_bodies.get(site)
    if ids is None:
        s = model.site_id(site)
        ids = plan.site_bodies[site] = (s, int(model.mj_model.site_bodyid[s]))
    return ids


def check_balance(
    model: Model,
    posture: Mapping[str, float] | None,
    activations: Any,
    *,
    loads: Sequence[PointLoad] = (),
    tolerance_Nm: float = BALANCE_TOL_NM,
    data: mujoco.MjData | None = None,
) -> BalanceCheck:
    """Runs MuJoCo's forward dynamics at rest with the activations and loads, and reports the balance.

    Args:
        model: the loaded model.
        posture: ``{coordinate: value}`` (rad or m), as for the statics.
        activations: (K,) activations in [0, 1], in ``model.muscle_names`` order.
        loads: point loads at sites, applied as ``xfrc_applied`` on the site's body.
        tolerance_Nm: the balance allowed (default :data:`BALANCE_TOL_NM`).
        data: an ``MjData`` of ``model.mj_model`` to work in (default a new one); its state is
            overwritten.

    Returns:
        The balance, ``qacc`` and MuJoCo's tensions; ``result.success`` is the verdict.
    """
    m = model.mj_model
    d = data if data is not None else model.new_data()
    qpos = model.qpos(posture)
    d.qpos[:] = qpos
    mujoco.mj_fwdPosition(m, d)
    return check_balance_at(model, d, activations, loads=loads, tolerance_Nm=tolerance_Nm)


def check_balance_at(
    model: Model,
    data: mujoco.MjData,
    activations: Any,
    *,
    loads: Sequence[PointLoad] = (),
    tolerance_Nm: float = BALANCE_TOL_NM,
    velocity_done: bool = False,
    activations_checked: bool = False,
) -> BalanceCheck:
    """:func:`check_balance` in an ``MjData`` whose position stage is done at the posture.

    ``data`` holds ``qpos`` and what ``mj_fwdPosition`` computes from it (as
    :func:`~limbsim.statics.general.musculoskeletal_statics` leaves its ``data``), so
    MuJoCo's kinematics, tendon paths and moment arms are not computed again: the velocity,
    actuation and acceleration stages give ``qfrc_smooth`` (from which the holding forces of
    the coordinates the world holds come), then MuJoCo's forward dynamics runs on from the
    actuation stage with the holding forces (``mj_forwardSkip``'s acceleration and constraint
    stages; the actuation stage, whose inputs have not changed, is not run twice), for
    ``qacc``. Velocities, controls, activations and applied forces are overwritten; the
    position stage is left as it was.

    Args:
        velocity_done: True when ``data`` also holds MuJoCo's velocity stage at ``qvel = 0``
            (``mj_fwdVelocity`` after the position stage, as the statics leave it): it is not
            run again. Its results (gravity, passive forces) depend on neither controls nor
            applied forces.
        activations_checked: True when ``activations`` is a (K,) float64 array the caller has
            found finite and within [0, 1] up to :data:`ACTIVATION_ROUNDOFF` (as
            :class:`~limbsim.solve.mujoco_muscle_solver.MuJoCoMuscleSolver` does before it checks):
            :func:`set_activations`' checks are not run again.

    Raises:
        ValueError: as :func:`set_activations`.
    """
    m = model.mj_model
    d = data
    plan = _plan(model)
    if not velocity_done:
        d.qvel.fill(0.0)  # statics
    d.qfrc_applied.fill(0.0)
    xfrc = d.xfrc_applied
    xfrc.fill(0.0)
    if activations_checked:
        _write_activations(model, d, activations, plan)
    else:
        set_activations(model, d, activations)
    if loads:
        site_xpos, xipos = d.site_xpos, d.xipos
        for load in loads:
            site, body = site_body(model, plan, load.site)
            fx, fy, fz = load.force_N
            # xfrc_applied acts at the body's centre of mass: move the force there with its moment
            # (r x f, r from the centre of mass to the site; three numbers, written out).
            rx, ry, rz = (site_xpos[site] - xipos[body]).tolist()
            xfrc[body] += (fx, fy, fz, ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)
    # MuJoCo's smooth forces (passive, gravity, actuators, applied) without the constraint
    # solver, which only the second pass (for qacc) needs
    if not velocity_done:
        mujoco.mj_fwdVelocity(m, d)
    mujoco.mj_fwdActuation(m, d)
    mujoco.mj_fwdAcceleration(m, d)
    statics = statics_plan(model)
    jac = statics.jacobian
    if jac is None:  # T depends on the posture
        jac = model.coordinate_jacobian(d.qpos)
    # The world holds what is not balanced: give those dofs the force that holds them, so that
    # qacc shows only what the balanced coordinates (and the couplings' softness) do.
    held = plan.held_dofs.size or plan.free_dofs.size
    if held:
        smooth = d.qfrc_smooth
        holding_q = d.qfrc_applied  # zero but where the world holds
        if plan.held_dofs.size:
            held_jac = plan.held_jacobian if plan.held_jacobian is not None else jac[:, plan.held_columns]
            holding_q[plan.held_dofs] = -(held_jac.T @ smooth)
        if plan.free_dofs.size:
            holding_q[plan.free_dofs] = -smooth[plan.free_dofs]
        mujoco.mj_fwdAcceleration(m, d)  # qfrc_smooth with the holding forces
    # the rest of mj_forwardSkip(m, d, mjSTAGE_VEL, 0) after its actuation stage: the
    # constraint solver's qacc (mjcb_control and acceleration sensors feed nothing here)
    mujoco.mj_fwdConstraint(m, d)
    dofs = statics.balanced_dofs
    if dofs is not None:  # T_b^T f = f at the balanced dofs
        balance = d.qfrc_smooth[dofs]
    else:
        bal_jac = statics.balanced_jacobian
        if bal_jac is None:
            bal_jac = jac[:, plan.balanced_columns]
        balance = bal_jac.T @ d.qfrc_smooth
    qacc = d.qacc
    muscles = statics.muscle_actuators
    force = d.actuator_force
    return _balance_check(
        coordinate_names=model.balanced,
        muscle_names=model.muscle_names,
        balance_Nm=balance,
        qacc=qacc[plan.balanced_dofs],
        max_abs_qacc=_max_abs(qacc) if m.nv else 0.0,  # NaN if one is NaN
        tension_N=-(force if muscles is None else force[muscles]),
        tolerance_Nm=float(tolerance_Nm),
    )


def _balance_check(**fields: Any) -> BalanceCheck:
    """A :class:`BalanceCheck` of arrays made for it alone (no copies, no checks)."""
    check = object.__new__(BalanceCheck)
    for name in ("balance_Nm", "qacc", "tension_N"):
        fields[name].setflags(write=False)
    vars(check).update(fields)
    return check


def _max_abs(values: np.ndarray) -> float:
    """``max |values|`` of a 1-D array, NaN if one is NaN (as numpy's); for a few values in
    Python, whose loop beats numpy's fixed cost (a balance has one number per balanced
    coordinate)."""
    if values.size > _FEW:
        return float(np.abs(values).max())
    items = values.tolist()
    largest = max(map(abs, items))  # ValueError for no values, as numpy's
    return float(largest) if all(v == v for v in items) else math.nan


_FEW = 8


def _free_and_ball_dofs(model: Model) -> np.ndarray:
    m = model.mj_model
    dofs: list[int] = []
    for j in range(m.njnt):
        jtype = mujoco.mjtJoint(m.jnt_type[j])
        if jtype == mujoco.mjtJoint.mjJNT_FREE:
            dofs.extend(range(int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + 6))
        elif jtype == mujoco.mjtJoint.mjJNT_BALL:
            dofs.extend(range(int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + 3))
    return np.array(dofs, dtype=int)
