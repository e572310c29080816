"""Inverse dynamics over a motion with MuJoCo: the generalized force each coordinate needs, per frame.

**Sign convention (owned here).** For every frame, with the model at ``q``, ``qdot``, ``qddot``::

    tau = qfrc_inverse - J^T f_ext

* ``qfrc_inverse`` is MuJoCo's ``mj_inverse``: ``M(q) qddot + c(q, qdot) - qfrc_passive``, the
  generalized force that produces the motion against inertia, gravity and the model's passive
  forces (joint damping and stiffness, tendon springs, gravity compensation; with the armature in
  ``M``). Actuators (muscles, including their passive force) are not in it.
* ``J^T f_ext`` is the generalized force of the external loads
  (:mod:`limbsim.motion.external_loads`): for each load, ``J_p(point)^T F + J_r(body)^T M`` with
  ``F`` and ``M`` in the world frame (``mj_jac``). ``mj_inverse`` ignores ``xfrc_applied``, so
  this module adds them itself.
* ``tau`` is what the actuators (muscles, reserve actuators) must supply, in N·m for a rotational
  coordinate and N for a translational one, **positive in the direction that increases the
  coordinate** (MuJoCo's ``qfrc`` sign, and OpenSim's InverseDynamicsTool's, whose
  ``<coordinate>_moment`` / ``_force`` columns :meth:`InverseDynamics.write_sto` writes). A load
  that pushes the way the motion goes lowers ``tau``.

**What is switched off.** The inverse is ``mj_inverse`` as it runs with MuJoCo's constraint
solver disabled (``mjDSBL_CONSTRAINT``, and so ``mjDSBL_CONTACT``; computed by its stages on the
model itself, :func:`_inverse_without_constraints`, rather than on a copy): no contacts; no joint-limit
forces (the recorded values were checked against the ranges when read, with a tolerance, and
OpenSim's inverse dynamics applies no limit force either); no joint friction loss; no equality
constraints; and the inverse is the continuous-time one (``mjENBL_INVDISCRETE`` cleared), as a
recorded motion has no integrator step. A joint-equality follower is moved by its leader (:mod:`limbsim.motion.coordinates`)
and gets a generalized force of its own: ``tau`` on both joints is what each needs, and the total
work through the coupling is ``tau_leader + dq_follower/dq_leader * tau_follower`` per unit of
the leader's motion (folding it onto the leader is the force-sharing layer's step).

**Coordinates the motion does not give** are held at ``qpos0`` (or the ``held`` values passed),
with zero speed and acceleration: their ``tau`` is the generalized force that holds them there.
"""

from __future__ import annotations

import os
import threading
import weakref
from dataclasses import dataclass
from typing import Mapping, Sequence

import mujoco
import numpy as np

from limbsim.motion.coordinates import CoordinateKind, ModelCoordinates, nearest_names
from limbsim.motion.external_loads import ExternalLoad, LoadFrame
from limbsim.motion.kinematics import Kinematics
from limbsim.motion.motion_file import write_sto

__all__ = ["DISABLED", "InverseDynamics", "MotionPass", "compute_inverse_dynamics", "motion_pass"]

DISABLED = mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_CONTACT
"""The ``opt.disableflags`` bits with which ``mj_inverse`` (``mjENBL_INVDISCRETE`` cleared) gives
what :func:`compute_inverse_dynamics` computes."""


@dataclass(frozen=True, eq=False)
class InverseDynamics:
    """The generalized forces of a motion, per frame and coordinate (see the module's convention).

    Attributes:
        time: ``(N,)`` s.
        coordinates: ``(C,)`` every coordinate of the model, in joint order.
        kinds: ``(C,)`` rotational (N·m) or translational (N).
        tau: ``(N, C)`` the generalized force the actuators must supply: ``qfrc_inverse -
            external``.
        qfrc_inverse: ``(N, C)`` MuJoCo's ``mj_inverse`` (no loads).
        external: ``(N, C)`` the loads' generalized force ``J^T f_ext``.
        q, qdot, qddot: ``(N, C)`` the state it was computed at (rad or m, per s, per s²).
        held: coordinates held still (not in the motion, not following one).
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    kinds: tuple[CoordinateKind, ...]
    tau: np.ndarray
    qfrc_inverse: np.ndarray
    external: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    held: tuple[str, ...]

    @property
    def units(self) -> tuple[str, ...]:
        """``(C,)`` the unit of each column of ``tau``: ``"N·m"`` or ``"N"``."""
        return tuple(k.force_unit for k in self.kinds)

    def column(self, name: str) -> np.ndarray:
        """``(N,)`` ``tau`` of coordinate ``name``."""
        if name not in self.coordinates:
            raise KeyError(f"No coordinate {name!r}{nearest_names(name, self.coordinates)}; the "
                           f"coordinates are {', '.join(self.coordinates)}.")
        return self.tau[:, self.coordinates.index(name)]

    def write_sto(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """Write ``tau`` as OpenSim's InverseDynamicsTool does (``<name>_moment``/``_force``)."""
        columns = {f"{c}{k.opensim_suffix}": self.tau[:, i]
                   for i, (c, k) in enumerate(zip(self.coordinates, self.kinds))}
        write_sto(path, self.time, columns, name="Inverse Dynamics", in_degrees=False,
                  overwrite=overwrite)


def compute_inverse_dynamics(model: mujoco.MjModel, kinematics: Kinematics, *,
                             loads: Sequence[ExternalLoad] = (),
                             held: Mapping[str, float] | None = None) -> InverseDynamics:
    """``mj_inverse`` at each frame of ``kinematics``, with external loads (module docstring).

    Args:
        model: the MuJoCo model (not changed, not copied: read only).
        kinematics: the motion's coordinates, speeds and accelerations
            (:func:`~limbsim.motion.kinematics.compute_kinematics`).
        loads: external loads, constant or over time (covering the frames' times).
        held: rad or m at which to hold coordinates the motion does not give (default qpos0).

    Returns:
        :class:`InverseDynamics`.

    Raises:
        ValueError: an unknown coordinate, site or body; a load whose time span does not cover
            the frames; a ball or free joint in the model.
    """
    return motion_pass(model, kinematics, loads=loads, held=held).inverse


_DATA = threading.local()


def _reusable_data(m: mujoco.MjModel) -> mujoco.MjData:
    """An ``MjData`` of ``m`` for this thread, reset: made once per model and thread and kept
    while the model lives (making one allocates the model's whole arena: 0.5 ms for Arm26's
    53 MB, more than its motion's 121 frames of inverse dynamics took)."""
    cache = getattr(_DATA, "by_model", None)
    if cache is None:
        cache = _DATA.by_model = weakref.WeakKeyDictionary()
    d = cache.get(m)
    if d is None:
        d = cache[m] = mujoco.MjData(m)
    else:
        mujoco.mj_resetData(m, d)
    return d


@dataclass(frozen=True, eq=False)
class MotionPass:
    """One MuJoCo pass over a motion: its inverse dynamics and, when asked, its actuators.

    Attributes:
        inverse: :class:`InverseDynamics`.
        lengths_m: ``(N, K)`` ``actuator_length`` of the ``K`` actuators asked for (else None).
        velocities_m_s: ``(N, K)`` ``actuator_velocity`` (positive lengthening), or None.
        moment_arms_m: ``(N, C, K)`` ``-dL/dq`` = ``-actuator_moment^T`` at the coordinates'
            dofs (N·m per N of tension), or None.
    """

    inverse: InverseDynamics
    lengths_m: np.ndarray | None = None
    velocities_m_s: np.ndarray | None = None
    moment_arms_m: np.ndarray | None = None


def motion_pass(model: mujoco.MjModel, kinematics: Kinematics, *,
                loads: Sequence[ExternalLoad] = (), held: Mapping[str, float] | None = None,
                actuators: np.ndarray | None = None) -> MotionPass:
    """:func:`compute_inverse_dynamics`, and in the same pass the lengths, velocities and moment
    arms of ``actuators`` (ids; None: none), which each frame's position and velocity stages
    compute anyway.

    The loop is lean on purpose (it is most of static optimisation's time over a motion): the
    MjData arrays are bound once, a model whose coordinates are all its dofs in order (the usual
    case) is written and read by whole-row copies instead of gathers, and ``M qacc`` is written
    straight into the frame's row. Tested equal to a plain loop of ``mj_inverse`` on a model
    copy with :data:`DISABLED` set.
    """
    coordinates = ModelCoordinates(model)
    Q, Qd, Qdd, held_names = coordinates.full_trajectory(
        kinematics.coordinates, kinematics.q, kinematics.qdot, kinematics.qddot, held=held)
    m = model  # read only: the constraint-free inverse below needs no copy with flags changed
    d = _reusable_data(m)
    n, c = kinematics.n_frames, len(coordinates)
    times = np.asarray(kinematics.time, dtype=float)
    sampled = [(_resolve(m, load), *load.at(times)) for load in loads]
    qfrc = np.empty((n, c))
    external = np.zeros((n, c))
    qadr, dofs = coordinates.qpos_address, coordinates.dof_address
    # every qpos entry and every dof a coordinate, in order: whole-row copies, no gathers
    whole = (m.nq == c and m.nv == c and np.array_equal(qadr, np.arange(c))
             and np.array_equal(dofs, np.arange(c)))
    ids = None if actuators is None else np.asarray(actuators, dtype=int)
    every_actuator = ids is not None and np.array_equal(ids, np.arange(m.nu))
    k = 0 if ids is None else ids.size
    lengths = np.empty((n, k)) if ids is not None else None
    velocities = np.empty((n, k)) if ids is not None else None
    arms = np.empty((n, c, k)) if ids is not None else None
    moment = np.zeros((m.nu, m.nv))
    moment_t = moment.T
    qpos, qvel, qacc = d.qpos, d.qvel, d.qacc
    bias, passive = d.qfrc_bias, d.qfrc_passive
    length, velocity = d.actuator_length, d.actuator_velocity
    sparse = (d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
    to_dense = mujoco.mju_sparse2dense
    mass_times_qacc = np.zeros(m.nv)
    flex = bool(m.nflex)
    stages = [mujoco.mj_kinematics, mujoco.mj_comPos]
    if flex:
        stages.append(mujoco.mj_flex)
    stages += [mujoco.mj_tendon, mujoco.mj_makeM, mujoco.mj_transmission, mujoco.mj_fwdVelocity]
    mul_m = mujoco.mj_mulM
    for f in range(n):
        if whole:
            qpos[:] = Q[f]
            qvel[:] = Qd[f]
            qacc[:] = Qdd[f]
        else:
            qpos[qadr] = Q[f]
            qvel[dofs] = Qd[f]
            qacc[dofs] = Qdd[f]
        for stage in stages:  # _inverse_without_constraints, unrolled
            stage(m, d)
        row = qfrc[f] if whole else mass_times_qacc
        mul_m(m, d, row, qacc)
        row += bias
        row -= passive
        if not whole:
            qfrc[f] = mass_times_qacc[dofs]
        if ids is not None:
            to_dense(moment, *sparse)
            if every_actuator and whole:
                lengths[f] = length
                velocities[f] = velocity
                np.negative(moment_t, out=arms[f])  # r = -dL/dq
            else:
                lengths[f] = length[ids]
                velocities[f] = velocity[ids]
                arms[f] = -moment[ids][:, dofs].T
        for target, force, torque, point in sampled:
            external[f] += _load_generalized_force(m, d, target, force[f], torque[f], point[f])[dofs]
    inverse = InverseDynamics(time=times.copy(), coordinates=coordinates.names,
                              kinds=coordinates.kinds, tau=qfrc - external, qfrc_inverse=qfrc,
                              external=external, q=Q, qdot=Qd, qddot=Qdd, held=held_names)
    return MotionPass(inverse, lengths, velocities, arms)


@dataclass(frozen=True)
class _Target:
    """Where a load acts, resolved against a model."""

    body: int
    site: int  # -1 for a body load
    force_frame: LoadFrame
    point_frame: LoadFrame
    name: str


def _inverse_without_constraints(m: mujoco.MjModel, d: mujoco.MjData, out: np.ndarray) -> None:
    """``out = M qacc + qfrc_bias - qfrc_passive``: ``mj_inverse`` with :data:`DISABLED` set and
    ``mjENBL_INVDISCRETE`` cleared, without copying the model to set them (a copy of a model
    with meshes costs milliseconds; tested equal to ``mj_inverse`` on such a copy to round-off).

    The position stage without collisions or constraints (kinematics, centres of mass, flexes,
    tendons, the inertia matrix with armature, transmissions: ``actuator_length`` and
    ``actuator_moment``), the velocity stage (``actuator_velocity``, passive forces, ``qfrc_bias``
    from ``mj_rne``), then ``M qacc``.
    """
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    if m.nflex:
        mujoco.mj_flex(m, d)
    mujoco.mj_tendon(m, d)
    mujoco.mj_makeM(m, d)
    mujoco.mj_transmission(m, d)
    mujoco.mj_fwdVelocity(m, d)
    mujoco.mj_mulM(m, d, out, d.qacc)
    out += d.qfrc_bias
    out -= d.qfrc_passive


def _resolve(m: mujoco.MjModel, load: ExternalLoad) -> _Target:
    if load.site is not None:
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, load.site)
        if site < 0:
            names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i) or "" for i in range(m.nsite)]
            raise ValueError(f"Load {load.name!r}: unknown site {load.site!r}"
                             f"{nearest_names(load.site, names)}; the model has {m.nsite} sites.")
        return _Target(int(m.site_bodyid[site]), site, load.force_frame, load.point_frame, load.name)
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, load.body)
    if body < 0:
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) or "" for i in range(m.nbody)]
        raise ValueError(f"Load {load.name!r}: unknown body {load.body!r}"
                         f"{nearest_names(load.body, names)}; the bodies are "
                         f"{', '.join(n for n in names if n)}.")
    return _Target(body, -1, load.force_frame, load.point_frame, load.name)


def _load_generalized_force(m: mujoco.MjModel, d: mujoco.MjData, target: _Target,
                           force: np.ndarray, moment: np.ndarray, point: np.ndarray) -> np.ndarray:
    """``(nv,)`` ``J_p^T F + J_r^T M`` of one load at the pose in ``d`` (kinematics computed).

    ``force``, ``moment`` are in ``target.force_frame``, ``point`` (body loads) in
    ``target.point_frame``; everything is turned into the world frame first.
    """
    if target.site >= 0:
        rotation = d.site_xmat[target.site].reshape(3, 3)
        where = d.site_xpos[target.site].copy()
    else:
        rotation = d.xmat[target.body].reshape(3, 3)
        where = (d.xpos[target.body] + rotation @ point if target.point_frame is LoadFrame.LOCAL
                 else np.asarray(point, dtype=float).copy())
    if target.force_frame is LoadFrame.LOCAL:
        force, moment = rotation @ force, rotation @ moment
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, jacr, where, target.body)
    return jacp.T @ force + jacr.T @ moment
