"""Closed-loop check: do the computed activations hold the posture in MuJoCo's own physics?

:func:`check_balance` sets the activations on MuJoCo's muscle actuators (bypassing activation
dynamics: ``act = ctrl = a``, so that ``d act / dt = 0``), applies the loads as
``xfrc_applied`` at the sites, runs ``mj_forward`` at ``qvel = 0`` and reports the generalised
force balance

    balance = T^T (qfrc_actuator + qfrc_passive + qfrc_applied + J^T xfrc_applied - qfrc_bias)

at the balanced coordinates (MuJoCo's ``qfrc_smooth``, mapped to the independent coordinates by
``T = dq/dz``; see :mod:`limbsim.musculoskeletal`). ``qfrc_constraint`` is left out on purpose:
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
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from limbsim.arrays import frozen_float_array as _frozen
from limbsim.musculoskeletal import MusculoskeletalModel
from limbsim.musculoskeletal_statics import SiteLoad

__all__ = ["BALANCE_TOL_NM", "ACTIVATION_ROUNDOFF", "BalanceCheck", "check_balance", "set_activations"]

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

    @property
    def max_abs_balance_Nm(self) -> float:
        """The largest ``|balance|`` [N·m]."""
        return float(np.max(np.abs(self.balance_Nm)))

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


def set_activations(model: MusculoskeletalModel, data: mujoco.MjData, activations: Any) -> None:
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
    m = model.mj_model
    a = np.asarray(activations, dtype=float)
    k = len(model.muscles)
    if a.shape != (k,) or not np.all(np.isfinite(a)):
        raise ValueError(f"activations must be {k} finite numbers in [0, 1], one per muscle; got shape {a.shape}.")
    outside = np.flatnonzero((a < -ACTIVATION_ROUNDOFF) | (a > 1.0 + ACTIVATION_ROUNDOFF))
    if outside.size:
        i = int(outside[0])
        raise ValueError(f"Activation of {model.muscle_names[i]!r} is {a[i]:.6g}, outside [0, 1]; a muscle "
                         f"cannot push nor exceed full activation.")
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


def check_balance(
    model: MusculoskeletalModel,
    posture: Mapping[str, float] | None,
    activations: Any,
    *,
    loads: Sequence[SiteLoad] = (),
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
    d.qvel[:] = 0.0  # statics
    d.qfrc_applied[:] = 0.0
    d.xfrc_applied[:] = 0.0
    set_activations(model, d, activations)
    mujoco.mj_kinematics(m, d)
    for load in loads:
        site = model.site_id(load.site)
        body = int(m.site_bodyid[site])
        force = np.asarray(load.force_N)
        # xfrc_applied acts at the body's centre of mass: move the force there with its moment.
        d.xfrc_applied[body, :3] += force
        d.xfrc_applied[body, 3:] += np.cross(d.site_xpos[site] - d.xipos[body], force)
    mujoco.mj_forward(m, d)
    jac = model.coordinate_jacobian(qpos)
    # The world holds what is not balanced: give those dofs the force that holds them, so that
    # qacc shows only what the balanced coordinates (and the couplings' softness) do.
    held_columns = [i for i, c in enumerate(model.coordinates) if c.name not in model.balanced]
    holding_q = np.zeros(m.nv)
    holding_z = -(jac[:, held_columns].T @ d.qfrc_smooth)
    for column, value in zip(held_columns, holding_z):
        holding_q[model.coordinates[column].dof_index] = value
    free_dofs = _free_and_ball_dofs(model)
    holding_q[free_dofs] = -d.qfrc_smooth[free_dofs]
    d.qfrc_applied[:] = holding_q
    mujoco.mj_forward(m, d)
    balance = jac[:, model.balanced_columns].T @ d.qfrc_smooth
    dofs = [model.coordinate(name).dof_index for name in model.balanced]
    return BalanceCheck(
        coordinate_names=model.balanced,
        muscle_names=model.muscle_names,
        balance_Nm=balance,
        qacc=d.qacc[dofs],
        max_abs_qacc=float(np.max(np.abs(d.qacc))) if m.nv else 0.0,
        tension_N=-d.actuator_force[model.muscle_actuator_ids],
        tolerance_Nm=float(tolerance_Nm),
    )


def _free_and_ball_dofs(model: MusculoskeletalModel) -> np.ndarray:
    m = model.mj_model
    dofs: list[int] = []
    for j in range(m.njnt):
        jtype = mujoco.mjtJoint(m.jnt_type[j])
        if jtype == mujoco.mjtJoint.mjJNT_FREE:
            dofs.extend(range(int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + 6))
        elif jtype == mujoco.mjtJoint.mjJNT_BALL:
            dofs.extend(range(int(m.jnt_dofadr[j]), int(m.jnt_dofadr[j]) + 3))
    return np.array(dofs, dtype=int)
