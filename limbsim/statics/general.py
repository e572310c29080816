"""Statics of any MuJoCo musculoskeletal model at a posture: moment arms and the torque muscles must supply.

Conventions (generalised forces are in the model's independent coordinates ``z``; see
:mod:`limbsim.model.musculoskeletal` for ``q = phi(z)`` and ``T = dq/dz``):

- Muscle tension ``F`` (N) is positive when pulling; MuJoCo's ``actuator_force`` is ``-F``.
- Moment arm ``r = -dL/dz`` (m or m/m): ``L`` is the actuator length (gear included) and the
  derivative is total, through the couplings: ``dL/dz = actuator_moment · T``.
  A muscle with ``r > 0`` at a coordinate pulls it towards larger values.
- A generalised force ``f`` on the dofs acts on the coordinates as ``T^T f`` (virtual work);
  the couplings' own constraint forces drop out, since ``T`` spans the motions they allow.
- Equilibrium at the balanced coordinates: ``A F = required_torque`` with ``A = (r)`` (J x K) and
  ``required_torque = -(gravity_torque + passive_torque + load_torque + other_actuator_torque)``:
  the torque the muscles' total tension (passive part included) must supply. The muscles'
  passive part supplies ``A F_PE`` of it.

Where each term comes from, all from MuJoCo at ``qvel = 0`` with every control and activation 0
(``mj_fwdPosition``, ``mj_fwdVelocity``, ``mj_fwdActuation``, then ``mj_invConstraint`` at
``qacc = 0``: what ``mj_forward`` and ``mj_inverse`` compute for these terms, without their
forward dynamics and inverse Newton-Euler pass):

- ``gravity_torque = -T^T qfrc_bias`` (``mj_rne`` at ``qvel = 0`` inside ``mj_fwdVelocity``:
  at rest the bias is gravity alone). ``constraint_torque = T^T qfrc_constraint`` at
  ``qacc = 0`` (``mj_inverse``'s ``qfrc_bias - qfrc_passive - qfrc_inverse``) is the force
  MuJoCo's soft constraints (joint or tendon limits) would add to hold the posture; zero when
  none is engaged, and not counted in ``required_torque``.
- ``passive_torque = T^T qfrc_passive``: joint and tendon springs (ligaments), gravity
  compensation. The muscles' passive forces are not in it (MuJoCo puts them in the actuators).
- ``load_torque = T^T sum J_site^T f`` for point loads ``f`` at sites (world frame).
- ``other_actuator_torque``: non-muscle actuators at zero control (e.g. servos' bias forces).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import weakref
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

import limbsim.muscles.mujoco_muscle_compiled as _compiled
from limbsim.statics.mechanics import PointLoad, Statics
from limbsim.model.elements import dense_actuator_moment
from limbsim.model.model import Model
from limbsim.muscles.mujoco_muscle import MuscleCurves

__all__ = ["LARGEST_SQUARABLE", "SiteLoad", "StaticsPlan", "checked_site_loads", "many_statics", "musculoskeletal_statics",
           "many_curves", "site_load_force", "statics_at", "statics_fields", "statics_plan"]

LARGEST_SQUARABLE = math.sqrt(sys.float_info.max)
"""≈ 1.34e154: the largest magnitude whose square is a finite float64. Force sharing squares
loads and torques (norms, objectives), so a load [N] or load torque [N·m] above it is refused
before solving instead of overflowing inside the solver; every load a limb can hold is more
than 150 orders of magnitude below it."""


SiteLoad = PointLoad
"""A force at a site: :class:`limbsim.statics.mechanics.PointLoad`, the one load class of every
model (this name is kept for code written when MuJoCo models had a class of their own)."""


def checked_site_loads(loads: Sequence[PointLoad]) -> None:
    """Refuses, for a MuJoCo model, a load whose square overflows float64 (see
    :data:`LARGEST_SQUARABLE`): its force sharing squares loads and torques."""
    for load in loads:
        magnitude = math.hypot(*load.force_N)  # scaled: no overflow for a finite force
        if magnitude > LARGEST_SQUARABLE:
            raise ValueError(f"Force at site {load.site!r} of {magnitude:.6g} N is too large to "
                             f"compute with: its square overflows float64 above "
                             f"{LARGEST_SQUARABLE:.3g} N, and no limb holds a load within 150 "
                             f"orders of magnitude of that; give a realistic load.")


def site_load_force(model: Model, data: mujoco.MjData, loads: Sequence[SiteLoad]) -> np.ndarray:
    """Returns ``sum J_site^T f`` (nv,) for site loads, at the posture ``data`` holds (kinematics done).

    Raises:
        ValueError: an unknown site, or one on a body no balanced coordinate moves (see
            :meth:`Model.load_site_id`).
    """
    m = model.mj_model
    total = None
    jacp = np.empty((3, m.nv))  # mj_jacSite writes every entry
    for load in loads:
        site = model.load_site_id(load.site)
        mujoco.mj_jacSite(m, data, jacp, None, site)
        term = jacp.T @ np.asarray(load.force_N)
        if total is None:
            total = term
        else:
            total += term
    return np.zeros(m.nv) if total is None else total


def _check_load_torque(model: Model, load: np.ndarray, loads: Sequence[SiteLoad]) -> None:
    """Refuses load torques the solver would overflow on (see :data:`LARGEST_SQUARABLE`)."""
    values = load.tolist()  # (J,) a few numbers: Python compares them faster than numpy's calls
    if all(abs(v) <= LARGEST_SQUARABLE for v in values):  # False for NaN and inf
        return
    k = next(i for i, v in enumerate(values) if not abs(v) <= LARGEST_SQUARABLE)
    total = sum(math.hypot(*ld.force_N) for ld in loads)
    raise ValueError(f"The loads ({total:.6g} N in all) give {values[k]:.6g} N·m at "
                     f"{model.balanced[k]!r}, beyond {LARGEST_SQUARABLE:.3g} N·m, whose square "
                     f"overflows float64; give a realistic load (or move the load site "
                     f"nearer the limb).")


@dataclasses.dataclass(frozen=True, eq=False)
class StaticsPlan:
    """What the statics and the closed-loop check of one model need at every posture, found once.

    ``T = dq/dz`` (see :meth:`Model.coordinate_jacobian`) depends on the posture
    only through the couplings' polynomials of degree two and more: when every coupling is
    linear (MyoSuite's are), ``T`` is the same at every posture and is computed once here. When
    moreover the balanced coordinates' columns of ``T`` are unit columns (no follower moves with
    a balanced coordinate), ``T_b^T f`` is ``f`` at their dofs: a selection, not a product.

    Attributes:
        jacobian: (nv x Z) ``T`` when it is the same at every posture, else None (computed per
            posture).
        balanced_jacobian: (nv x J) its balanced columns (C order), or None likewise.
        balanced_dofs: (J,) the balanced coordinates' dofs when ``T_b^T`` is a selection of them,
            else None.
        muscle_actuators: (K,) the muscles' actuator ids, or None when they are the actuators
            0..nu-1 in order (the arrays are taken whole).
        terms_kernel: with ``balanced_dofs``, the compiled
            :func:`~limbsim.muscles.mujoco_muscle_compiled.balanced_terms` (numba installed and
            ``LIMBSIM_NUMBA`` not 0 when the plan was built), else None (numpy).
    """

    jacobian: np.ndarray | None
    balanced_jacobian: np.ndarray | None
    balanced_dofs: np.ndarray | None
    muscle_actuators: np.ndarray | None
    terms_kernel: Any = None


_PLANS: "weakref.WeakKeyDictionary[Model, StaticsPlan]" = weakref.WeakKeyDictionary()


def statics_plan(model: Model) -> StaticsPlan:
    """The model's :class:`StaticsPlan`, built on first use and kept while the model lives."""
    plan = _PLANS.get(model)
    if plan is not None:
        return plan
    m = model.mj_model
    # a coupling's derivative is c1 + 2 c2 x + 3 c3 x² + 4 c4 x³: constant when c2..c4 are 0
    constant = all(c.driver is None or not any(c.polycoef[2:]) for c in model.couplings)
    jacobian = balanced = dofs = None
    if constant:
        jacobian = np.array(model.coordinate_jacobian(np.array(m.qpos0)))
        jacobian.setflags(write=False)
        balanced = np.ascontiguousarray(jacobian[:, model.balanced_columns])
        balanced.setflags(write=False)
        own = np.array([model.coordinate(n).dof_index for n in model.balanced], dtype=int)
        unit = np.zeros_like(balanced)
        unit[own, np.arange(len(own))] = 1.0
        if np.array_equal(balanced, unit):
            dofs = own
            dofs.setflags(write=False)
    actuators = None if model._muscles_are_actuators else model.muscle_actuator_ids
    plan = StaticsPlan(jacobian=jacobian, balanced_jacobian=balanced, balanced_dofs=dofs,
                       muscle_actuators=actuators,
                       terms_kernel=None if dofs is None else _compiled.terms_kernel())
    _PLANS[model] = plan
    return plan


def _prepare(data: mujoco.MjData, qpos: np.ndarray) -> None:
    """Puts ``data`` at rest at ``qpos``: zero velocity, controls, activations and applied forces."""
    data.qpos[:] = qpos
    data.qvel.fill(0.0)  # statics
    data.ctrl.fill(0.0)
    data.act.fill(0.0)
    data.qfrc_applied.fill(0.0)
    data.xfrc_applied.fill(0.0)


def run_stages(m: mujoco.MjModel, d: mujoco.MjData, qpos: np.ndarray) -> None:
    """MuJoCo's stages the statics read, at rest at ``qpos`` (see the module docstring)."""
    _prepare(d, qpos)
    mujoco.mj_fwdPosition(m, d)  # kinematics, tendon paths, actuator lengths and moments, constraints
    mujoco.mj_fwdVelocity(m, d)  # qvel = 0: qfrc_passive and qfrc_bias (mj_rne) = gravity alone
    mujoco.mj_fwdActuation(m, d)  # zero controls: the muscles' passive forces, other actuators' biases
    d.qacc.fill(0.0)  # statics: hold the posture
    mujoco.mj_invConstraint(m, d)  # the limits' forces that hold it (mj_inverse's qfrc_constraint)


def statics_at(model: Model, plan: StaticsPlan, d: mujoco.MjData, qpos: np.ndarray,
               loads: Sequence[SiteLoad], lengths: np.ndarray, active: np.ndarray,
               passive: np.ndarray, moment_arms: np.ndarray, terms: np.ndarray) -> None:
    """The statics of one posture written into arrays, where ``plan.terms_kernel`` is there
    (the balanced coordinates' projection selects their dofs, numba installed): the one
    computation behind :func:`musculoskeletal_statics` and a batch's rows
    (:mod:`limbsim.solve.mujoco_fast_rows`).

    ``qpos`` (nq,) is a checked configuration (:meth:`Model.qpos`); ``d`` is left at the
    posture with MuJoCo's position and velocity stages done (what the closed-loop check
    reuses). Writes the actuator lengths, ``F0 FL`` and ``F_PE`` (K,), the moment arms (J, K) and
    ``terms`` (:data:`~limbsim.muscles.mujoco_muscle_compiled.TERMS`, J): gravity, passive,
    other actuators, constraint, load and required torque. The load torque is not checked here
    (:func:`musculoskeletal_statics` refuses one that overflows).
    """
    run_stages(model.mj_model, d, qpos)
    muscles = plan.muscle_actuators
    if muscles is None:
        lengths[:] = d.actuator_length
    else:
        lengths[:] = d.actuator_length[muscles]
    model.muscle_curve_table.curves_into(lengths, active, passive)
    # (a new zeros array without loads: numba's kernel is compiled for writable arrays)
    load_q = site_load_force(model, d, loads) if loads else np.zeros(model.mj_model.nv)
    plan.terms_kernel(d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind,
                      plan.balanced_dofs, model._muscle_actuator_ids, d.qfrc_bias, d.qfrc_passive,
                      d.qfrc_actuator, d.qfrc_constraint, load_q, passive, moment_arms, terms)


def musculoskeletal_statics(
    model: Model,
    posture: Mapping[str, float] | None = None,
    *,
    loads: Sequence[SiteLoad] = (),
    data: mujoco.MjData | None = None,
) -> Statics:
    """Computes moment arms and the torque the muscles must supply at a posture.

    Args:
        model: the loaded model (its balanced set decides the rows).
        posture: ``{coordinate: value}`` in rad or m; unnamed ones at the model's default.
        loads: point loads at sites.
        data: an ``MjData`` of ``model.mj_model`` to work in (default a new one); its state is
            overwritten.

    Returns:
        The statics (:class:`limbsim.statics.mechanics.Statics`, rows the balanced coordinates, with
        MuJoCo's muscle curves at the posture); see the module docstring for each term.

    Raises:
        ValueError: bad posture names or values, unknown sites (see :meth:`Model.qpos`).
    """
    plan = statics_plan(model)
    qpos = model.qpos(posture)
    d = data if data is not None else model.new_data()
    if plan.terms_kernel is not None:  # T_b^T f = f at the balanced dofs, in one compiled loop
        j, k = len(plan.balanced_dofs), len(model.muscles)
        lengths, active, passive = np.empty(k), np.empty(k), np.empty(k)
        moment_arms, terms = np.empty((j, k)), np.empty((_compiled.TERMS, j))
        statics_at(model, plan, d, qpos, loads, lengths, active, passive, moment_arms, terms)
        curves = model.muscle_curve_table._made(lengths, active, passive)
        gravity, passive, other, constraint, load, required = terms
    else:
        run_stages(model.mj_model, d, qpos)
        load_q = site_load_force(model, d, loads) if loads else None
        muscles = plan.muscle_actuators
        lengths = d.actuator_length.copy() if muscles is None else d.actuator_length[muscles]
        curves = model.muscle_curve_table._at_owned(lengths)
        moment_arms, gravity, passive, other, constraint, load = _balanced_terms(
            model, plan, d, qpos, load_q, curves.passive_force_N)
        required = -(gravity + passive + load + other)
    if loads:
        _check_load_torque(model, load, loads)
    total = float(sum(math.hypot(*ld.force_N) for ld in loads)) if loads else 0.0
    per_newton = dict(load_torque_per_newton_Nm=load / total) if total > 0 else {}  # else zeros
    statics = Statics._made(
        joint_names=model.balanced,
        muscle_names=model.muscle_names,
        angles_rad=qpos[model._balanced_qpos],
        mtu_length_m=curves.length_m,  # read-only, shared with the curves
        moment_arms_m=moment_arms,
        gravity_torque_Nm=gravity,
        load_torque_Nm=load,
        required_torque_Nm=required,
        **per_newton,
        passive_torque_Nm=passive,
        other_actuator_torque_Nm=other,
        constraint_torque_Nm=constraint,
        qpos=qpos,
    )
    fields = vars(statics)  # the non-array fields _made leaves out
    fields["load_N"] = total
    fields["curves"] = curves
    return statics


def statics_fields(model: Model, qpos_rows: np.ndarray, lengths: np.ndarray,
                   moment_arms: np.ndarray, terms: np.ndarray, loads: Sequence[SiteLoad]
                   ) -> dict[str, np.ndarray]:
    """The (N, ...) fields of the :class:`~limbsim.statics.mechanics.Statics` of N postures
    whose rows :func:`statics_at` wrote (``curves`` apart), as arrays of their own; row i is
    :func:`musculoskeletal_statics` of posture i."""
    n = qpos_rows.shape[0]
    gravity, passive, other, constraint, load, required = (terms[:, r] for r in range(_compiled.TERMS))
    total = float(sum(math.hypot(*ld.force_N) for ld in loads))
    fields = dict(angles_rad=qpos_rows[:, model._balanced_qpos], mtu_length_m=lengths,
                  moment_arms_m=moment_arms, gravity_torque_Nm=gravity, load_torque_Nm=load,
                  required_torque_Nm=required,
                  load_torque_per_newton_Nm=load / total if total > 0 else np.zeros_like(load),
                  load_N=np.full(n, total), passive_torque_Nm=passive,
                  other_actuator_torque_Nm=other, constraint_torque_Nm=constraint, qpos=qpos_rows)
    return {name: np.array(value) for name, value in fields.items()}


def many_statics(model: Model, qpos_rows: np.ndarray, loads: Sequence[SiteLoad],
                 data: mujoco.MjData) -> Statics:
    """The statics of N checked configurations ``qpos_rows`` (N, nq) under the same loads, in
    ``data``: :func:`statics_at` per row into (N, ...) arrays where the plan allows it, else
    :func:`musculoskeletal_statics` per row, stacked. Row i equals the statics of posture i.

    Raises:
        ValueError: a load torque too large to square (the first such row named).
    """
    plan = statics_plan(model)
    n, k = qpos_rows.shape[0], len(model.muscles)
    if plan.terms_kernel is None:
        names = model.coordinate_names
        index = [c.qpos_index for c in model.coordinates]
        rows = []
        for i in range(n):
            try:
                rows.append(musculoskeletal_statics(model, dict(zip(names, qpos_rows[i, index])),
                                                    loads=loads, data=data))
            except ValueError as e:
                raise ValueError(f"Posture {i}: {e}") from None
        return Statics.stack(rows)
    j = len(plan.balanced_dofs)
    lengths, active, passive = np.empty((n, k)), np.empty((n, k)), np.empty((n, k))
    arms, terms = np.empty((n, j, k)), np.empty((n, _compiled.TERMS, j))
    for i in range(n):
        statics_at(model, plan, data, qpos_rows[i], loads, lengths[i], active[i], passive[i],
                   arms[i], terms[i])
        if loads:
            try:
                _check_load_torque(model, terms[i, 4], loads)
            except ValueError as e:
                raise ValueError(f"Posture {i}: {e}") from None
    return Statics(joint_names=model.balanced, muscle_names=model.muscle_names,
                   curves=many_curves(model, lengths, active, passive),
                   **statics_fields(model, qpos_rows, lengths, arms, terms, loads))


def many_curves(model: Model, lengths: np.ndarray, active: np.ndarray, passive: np.ndarray
                ) -> MuscleCurves:
    """The (N, K) :class:`MuscleCurves` of N postures' actuator lengths, ``F0 FL`` and ``F_PE``
    (``fmax_N`` repeated per row, as :meth:`Statics.stack` gives it)."""
    fmax = np.broadcast_to(model.muscle_curve_table.fmax_N, lengths.shape).copy()
    return MuscleCurves(muscle_names=model.muscle_names, length_m=lengths, fmax_N=fmax,
                        active_force_N=active, passive_force_N=passive)


def _balanced_terms(model: Model, plan: StaticsPlan, d: mujoco.MjData, qpos: np.ndarray,
                    load_q: np.ndarray | None, passive_force: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
    """The statics' moment arms (J x K) and gravity, passive, other-actuator, constraint and load
    torques (J,) at the balanced coordinates, in numpy (see :func:`musculoskeletal_statics`)."""
    m = model.mj_model
    muscles = plan.muscle_actuators
    dofs = plan.balanced_dofs
    moment = dense_actuator_moment(m, d)  # (nu x nv)
    if dofs is not None:  # T_b^T f = f at the balanced dofs
        moment_arms = moment.T[dofs]  # (J x nu), a new array
        if muscles is not None:
            moment_arms = moment_arms[:, muscles]
        np.negative(moment_arms, out=moment_arms)  # (J x K): r = -dL/dz
        gravity = -d.qfrc_bias[dofs]
        passive = d.qfrc_passive[dofs]
        actuated = d.qfrc_actuator[dofs]
        constraint = d.qfrc_constraint[dofs]
        load = load_q[dofs] if load_q is not None else np.zeros(len(dofs))
    else:
        balanced = plan.balanced_jacobian
        if balanced is None:  # T depends on the posture
            balanced = model.coordinate_jacobian(qpos)[:, model._balanced_columns]
        projection = balanced.T  # (J x nv)
        if muscles is not None:
            moment = moment[muscles]
        moment_arms = -(projection @ moment.T)  # (J x K): r = -dL/dz
        gravity = -(projection @ d.qfrc_bias)
        passive = projection @ d.qfrc_passive
        actuated = projection @ d.qfrc_actuator
        constraint = projection @ d.qfrc_constraint
        load = projection @ load_q if load_q is not None else np.zeros(len(model.balanced))
    # Actuators at zero control: the muscles' passive tension plus whatever other actuators do;
    # the muscles' part, T^T moment^T (-F_PE) = A F_PE, is taken out.
    other = actuated - moment_arms @ passive_force
    return moment_arms, gravity, passive, other, constraint, load
