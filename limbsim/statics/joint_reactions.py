"""Joint reactions: the force and moment each body's parent exerts on it through the joint.

**Definition and sign convention (owned here).** For every connection of the kinematic tree (a
body with at least one joint, and its parent body), the *reaction* is the wrench the parent exerts
on the child through the joint's own structure (articular surfaces, capsule, ligaments that the
model does not route as tendons, and MuJoCo's joint-level forces: joint springs and dampers,
armature, joint-equality and limit constraints). It is what holds the child's whole subtree ``S``
in Newton-Euler balance with everything else acting on it::

    (F, M_p) = sum over bodies b in S of [ m_b a_b - m_b g - f_load,b - f_muscle,b ]   (forces)
                                      and [ moments of the same, about the point p ]
    with the inertial moment  I_b alpha_b + omega_b x I_b omega_b  at each body's centre of mass.

* ``F`` (N) and ``M`` (N·m) are reported **about the child's joint anchor** ``p`` (MuJoCo's
  ``xanchor`` of the child body's first joint), in the **child body's frame** (``force_N``,
  ``moment_Nm``: components along the child body's axes, MuJoCo's ``xmat``) and in the **world
  frame** (``force_world_N``, ``moment_world_Nm``). The force on the parent is ``-F`` (Newton's
  third law). With gravity only (a limb hanging), ``F`` points up: the parent holds the child up.
* ``a_b``, ``alpha_b``, ``omega_b``: the centre of mass's acceleration and the body's angular
  acceleration and velocity from ``qpos``, ``qvel``, ``qacc`` (zero for statics), through MuJoCo's
  Jacobians and their time derivatives (``mj_jac``, ``mj_jacDot``); ``I_b`` is the body's inertia
  about its centre of mass in the world frame. Gravity is ``opt.gravity`` (none when disabled),
  less the bodies' ``gravcomp`` fraction.
* Muscles act **along their paths**: a tension ``T`` pulls each path point towards its neighbours
  along the path's straight segments, at the via points (sites) and at the two tangent points of
  every wrapping geom MuJoCo reports (``d.wrap_obj``, ``d.wrap_xpos``, ``d.ten_wrapadr``,
  ``d.ten_wrapnum``). A point belongs to its site's body or to its wrapping geom's body, so a
  wrapping body receives the sum of the two segment pulls at its tangent points (the pressure of
  the wrapped arc, on a frictionless surface, adds no moment). Segments whose ends lie on one body
  cancel. A pulley divides the branches after it by its divisor. The sum of these point forces
  does exactly the generalised work ``-ten_J^T T`` (tested).
* Muscle forces are tensions: **positive pulling**, as everywhere in limbsim, given per actuator
  (the muscle's actuator force with MuJoCo's sign flipped: MuJoCo's ``d.actuator_force`` is
  *negative* when a muscle pulls, see :func:`tension_from_actuator_force`); the tendon carries
  ``gear x`` that tension. A tendon's own spring and damper (MuJoCo's ``stiffness``,
  ``springlength``, ``damping``; a ligament routed as a tendon) add the tension
  ``-(f_spring + f_damper)`` along the same path.
* External loads (:class:`ExternalWrench`, or limbsim's ``PointLoad`` and
  ``BodyMoment``) are forces at a site or a point of a body and pure moments on a body, in the
  world frame; a motion's :class:`~limbsim.motion.external_loads.ExternalLoad` is taken in the
  frames it states and sampled at the frames' ``times``.

**Bodies with several joints.** A reaction is reported **per connection** (per body with joints,
to its parent), not per joint: the wrench is one physical quantity whatever the number of hinges
that make up the connection. Its name joins the body's joint names with ``+`` in the model's
order (``"deviation_r+flexion_r"`` for myoArm's radiocarpal joint; ``"elbow"`` for a single
hinge); :meth:`JointReactions.index` accepts the connection's name, any one of its joints or the
child body's name. MuJoCo models that chain several one-hinge (phantom) bodies for one anatomical
joint, like myoArm's shoulder (``scapula_r -> scapphant_r -> humphant_r -> humphant1_r ->
humerus_r``), get one reaction per link of that chain; they differ only by what acts on the
phantom bodies in between (1 g each in myoArm, no muscle attachment). Joint-equality couplings
(myoArm's shoulder girdle, the paper arm's wrist bisector) are joint-level constraints and so part
of each coupled connection's reaction. Bodies welded to their parent (no joint) are not reported:
their wrenches count in their parent's subtree.

**The free axis.** The component of a reaction along a joint's own axis through its own anchor
(:meth:`JointReactions.along_axis`: a hinge's moment, a slide's force) is the generalised force
the joint structure transmits along its free motion. When the muscles supply exactly the torque a
joint needs, it is ~0 (tested), and it equals the joint spring, damper and armature torque and the
coupling's constraint torque otherwise. At a body with several joints whose anchors differ, the
moment about the connection's anchor and about another joint's anchor differ by ``(p - p') x F``.

Example::

    import numpy as np
    import limbsim
    from limbsim.statics.joint_reactions import joint_reactions

    model = limbsim.load_model()
    loads = [limbsim.downward_load(30.0)]
    sol = limbsim.PostureSolver(model).solve([0.0, np.pi / 2, 0.0], loads)
    r = joint_reactions(model, sol.statics.qpos, sol.forces_N, loads=loads)
    r.force_world_N[r.index("elbow")]       # N, what the arm exerts on the forearm
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from limbsim.arrays import frozen_float_array
from limbsim.motion.external_loads import ExternalLoad, LoadFrame

__all__ = ["ExternalWrench", "JointReactions", "body_wrenches", "joint_reactions",
           "solution_reactions", "tension_from_actuator_force"]

MIN_SEGMENT_M = 1e-12
"""m: a path segment shorter than this has no direction and carries no force (MuJoCo's own
tendon Jacobian skips such segments too)."""

_SITE, _PULLEY = -1, -2  # d.wrap_obj's codes for a site point and a pulley (>= 0: a geom id)


@dataclass(frozen=True, eq=False)
class ExternalWrench:
    """An external force and moment on the model, in the world frame.

    Give ``site`` (the force acts at the site), or ``body`` with ``point_m`` (the force acts at
    that point, in the body's frame; default its origin).

    Attributes:
        force_N: (3,) or (T, 3) world-frame force, N (T: one per frame of a batch).
        moment_Nm: (3,) or (T, 3) world-frame pure moment, N·m.
        site: a site of the model, or None.
        body: a body of the model, or None.
        point_m: (3,) the point of application in the body's frame, m.
    """

    force_N: Any = (0.0, 0.0, 0.0)
    moment_Nm: Any = (0.0, 0.0, 0.0)
    site: str | None = None
    body: str | None = None
    point_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if (self.site is None) == (self.body is None):
            raise ValueError(f"An ExternalWrench acts at a site or on a body; give exactly one of "
                             f"site= and body= (got site={self.site!r}, body={self.body!r}).")
        for name in ("force_N", "moment_Nm"):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape[-1:] != (3,) or value.ndim > 2 or not np.all(np.isfinite(value)):
                raise ValueError(f"ExternalWrench {name} needs 3 finite world-frame components "
                                 f"(or (T, 3) over frames); got {getattr(self, name)!r}.")
            object.__setattr__(self, name, frozen_float_array(value))
        point = np.array(self.point_m, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError(f"ExternalWrench point_m needs 3 finite numbers (m, body frame); got "
                             f"{self.point_m!r}.")
        object.__setattr__(self, "point_m", tuple(float(v) for v in point))


@dataclass(frozen=True, eq=False)
class JointReactions:
    """The reaction at every connection of the tree (see the module docstring for the signs).

    Shapes: ``...`` is ``(T,)`` for T frames, empty for one; ``J`` connections.

    Attributes:
        names: (J,) the connections, named by their joints (``"+"`` between several).
        joints: (J,) each connection's joint names, in the model's order.
        child_bodies, parent_bodies: (J,) the bodies each connection joins.
        force_N, moment_Nm: (..., J, 3) the reaction on the child (N; N·m about the anchor),
            in the child body's frame.
        force_world_N, moment_world_Nm: (..., J, 3) the same in the world frame.
        anchor_world_m: (..., J, 3) the anchor the moments are taken about (world, m).
        child_rotation: (..., J, 3, 3) the child body's orientation (world <- child: columns are
            its axes in the world frame), so ``force_world_N = child_rotation @ force_N``.
        parent_rotation: (..., J, 3, 3) the parent body's orientation, the same way.
        joint_axis_world: (..., A, 3) the axis of every joint in :attr:`all_joints` (world).
        joint_anchor_world_m: (..., A, 3) the anchor of every joint in :attr:`all_joints`.
        all_joints: (A,) every joint of every connection, in the model's order.
    """

    names: tuple[str, ...]
    joints: tuple[tuple[str, ...], ...]
    child_bodies: tuple[str, ...]
    parent_bodies: tuple[str, ...]
    force_N: np.ndarray
    moment_Nm: np.ndarray
    force_world_N: np.ndarray
    moment_world_Nm: np.ndarray
    anchor_world_m: np.ndarray
    child_rotation: np.ndarray
    parent_rotation: np.ndarray
    joint_axis_world: np.ndarray
    joint_anchor_world_m: np.ndarray
    all_joints: tuple[str, ...]
    _joint_kinds: tuple[int, ...] = ()

    units = {"force_N": "N", "moment_Nm": "N·m", "force_world_N": "N", "moment_world_Nm": "N·m",
             "anchor_world_m": "m"}

    def index(self, name: str) -> int:
        """The row of a connection given by its name, one of its joints or its child body."""
        for i, (n, js, b) in enumerate(zip(self.names, self.joints, self.child_bodies)):
            if name == n or name == b or name in js:
                return i
        raise KeyError(f"No joint reaction named {name!r}; the connections are "
                       f"{', '.join(self.names)} (a joint's or the child body's name also works).")

    def to_json(self) -> dict[str, Any]:
        """The reactions as JSON-ready keys (the layout proposed for ``solve --json``): arrays
        as nested lists over (joint, xyz), or (time, joint, xyz) for frames, joints in
        ``joint_reaction_joints`` order."""
        return {
            "joint_reaction_joints": list(self.names),
            "joint_reaction_bodies": [[p, c] for p, c in zip(self.parent_bodies, self.child_bodies)],
            "joint_reaction_force_N": self.force_N.tolist(),
            "joint_reaction_moment_Nm": self.moment_Nm.tolist(),
            "joint_reaction_force_world_N": self.force_world_N.tolist(),
            "joint_reaction_moment_world_Nm": self.moment_world_Nm.tolist(),
            "joint_reaction_anchor_world_m": self.anchor_world_m.tolist(),
        }

    def along_axis(self, joint: str) -> np.ndarray:
        """(...) the reaction along ``joint``'s free motion: for a hinge the moment (N·m) about
        its axis through its own anchor; for a slide the force (N) along its axis."""
        if joint not in self.all_joints:
            raise KeyError(f"No joint {joint!r} in the reactions; the joints are "
                           f"{', '.join(self.all_joints)}.")
        a = self.all_joints.index(joint)
        kind = self._joint_kinds[a]
        if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ValueError(f"Joint {joint!r} is a ball or free joint: it has no single axis; "
                             f"read moment_world_Nm or force_world_N of its connection.")
        i = next(k for k, js in enumerate(self.joints) if joint in js)
        axis = self.joint_axis_world[..., a, :]
        force = self.force_world_N[..., i, :]
        if kind == mujoco.mjtJoint.mjJNT_SLIDE:
            return np.sum(axis * force, axis=-1)
        moment = (self.moment_world_Nm[..., i, :]
                  + np.cross(self.anchor_world_m[..., i, :] - self.joint_anchor_world_m[..., a, :],
                             force))
        return np.sum(axis * moment, axis=-1)


def tension_from_actuator_force(actuator_force: Any) -> np.ndarray:
    """Tension (N, positive pulling) from MuJoCo's ``d.actuator_force``, negative when pulling."""
    return -np.asarray(actuator_force, dtype=float)


class _Tree:
    """A model's connections, muscle-to-tendon map and path bookkeeping, built once per call."""

    def __init__(self, m: mujoco.MjModel, muscles: Sequence[str] | None,
                 actuator_ids: Sequence[int] | None) -> None:
        self.m = m

        def name(kind: mujoco.mjtObj, i: int) -> str:  # MuJoCo allows unnamed bodies, joints
            return mujoco.mj_id2name(m, kind, i) or f"{kind.name[6:].lower()}{i}"

        self.body_names = tuple(name(mujoco.mjtObj.mjOBJ_BODY, b) for b in range(m.nbody))
        jntadr, jntnum = np.asarray(m.body_jntadr), np.asarray(m.body_jntnum)
        self.child = [int(b) for b in np.flatnonzero(jntnum[1:] > 0) + 1]
        self.joints = [tuple(range(jntadr[b], jntadr[b] + jntnum[b])) for b in self.child]
        self.joint_names = [tuple(name(mujoco.mjtObj.mjOBJ_JOINT, j) for j in js)
                            for js in self.joints]
        trntype = np.asarray(m.actuator_trntype)
        if actuator_ids is None:
            if muscles is None:
                actuator_ids = np.flatnonzero(trntype == mujoco.mjtTrn.mjTRN_TENDON)
            else:
                actuator_ids = []
                for n in muscles:
                    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                    if i < 0:
                        raise ValueError(f"Unknown muscle (actuator) {n!r}; the model's actuators "
                                         f"are {', '.join(m.actuator(k).name for k in range(m.nu))}.")
                    actuator_ids.append(i)
        self.actuators = np.array(actuator_ids, dtype=int)
        on_tendon = trntype[self.actuators] == mujoco.mjtTrn.mjTRN_TENDON
        first_wrap = np.full(self.actuators.size, -1)
        first_wrap[on_tendon] = m.tendon_adr[m.actuator_trnid[self.actuators[on_tendon], 0]]
        fixed = on_tendon.copy()  # no wrap, or a joint wrap: a fixed tendon
        spatial = (first_wrap >= 0) & (first_wrap < m.nwrap)
        fixed[spatial] = m.wrap_type[first_wrap[spatial]] == mujoco.mjtWrap.mjWRAP_JOINT
        for i in self.actuators[~on_tendon | fixed][:1]:  # the first offending actuator
            if trntype[i] != mujoco.mjtTrn.mjTRN_TENDON:
                raise ValueError(f"Actuator {m.actuator(i).name!r} does not pull on a tendon "
                                 f"(transmission {mujoco.mjtTrn(trntype[i]).name}); "
                                 f"joint reactions take muscles acting along tendon paths.")
            raise ValueError(f"Muscle {m.actuator(i).name!r} drives a fixed (joint) tendon, "
                             f"which has no path in space; give a model whose muscles are "
                             f"spatial tendons.")
        self.tendons = m.actuator_trnid[self.actuators, 0]
        self.gears = m.actuator_gear[self.actuators, 0]
        self.passive_tendons = np.flatnonzero((m.tendon_stiffness != 0) | (m.tendon_damping != 0))
        # every tendon's wrap objects in path order (MuJoCo stores a tendon's from tendon_adr)
        num = np.asarray(m.tendon_num, dtype=int)
        start = np.repeat(np.asarray(m.tendon_adr, dtype=int), num)
        wraps = start + np.arange(num.sum()) - np.repeat(np.cumsum(num) - num, num)
        wrap_tendon = np.repeat(np.arange(m.ntendon), num)
        kind = m.wrap_type[wraps]
        # the sites of the paths, in order (d.wrap_obj says -1 for every site)
        self.site_ids = np.asarray(m.wrap_objid[wraps[kind == mujoco.mjtWrap.mjWRAP_SITE]],
                                   dtype=int)
        pulleys = kind == mujoco.mjtWrap.mjWRAP_PULLEY
        self.pulley_tendons = [int(t) for t in np.unique(wrap_tendon[pulleys])]
        self.pulley_divisors = {t: m.wrap_prm[wraps[pulleys & (wrap_tendon == t)]].astype(float)
                                for t in self.pulley_tendons}
        self.gravity_scale = 1.0 - np.asarray(m.body_gravcomp, dtype=float)
        # bodies by depth, deepest first (children before parents), each level in descending
        # order: adding a level into its parents sums in the order of a reverse pass over bodies
        depth, parent = np.zeros(m.nbody, dtype=int), np.asarray(m.body_parentid)
        for b in range(1, m.nbody):  # MuJoCo orders parents before children
            depth[b] = depth[parent[b]] + 1
        self.levels = [np.flatnonzero(depth == k)[::-1] for k in range(depth.max(), 0, -1)]
        self.all_joints = [j for js in self.joints for j in js]


def _path_points(tree: _Tree, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         np.ndarray]:
    """Every tendon's path points of this frame: (P, 3) world positions, (P,) bodies (-1 at a
    pulley), (P,) tendons, (P,) the tension scale of each point's branch (1 / pulley divisor)."""
    m = tree.m
    count = int(d.ten_wrapadr[-1] + d.ten_wrapnum[-1]) if m.ntendon else 0
    obj = d.wrap_obj.reshape(-1)[:count]
    tendon = np.repeat(np.arange(m.ntendon), d.ten_wrapnum)
    body = np.full(count, -1)
    sites = obj == _SITE
    if np.count_nonzero(sites) != tree.site_ids.size:
        raise RuntimeError("MuJoCo reported a different number of site points on the tendon "
                           "paths than the model's paths have sites; this MuJoCo version's "
                           "d.wrap_obj layout is not the one limbsim.statics.joint_reactions reads.")
    body[sites] = m.site_bodyid[tree.site_ids]
    geoms = obj >= 0
    body[geoms] = m.geom_bodyid[obj[geoms]]
    scale = np.ones(count)
    for t in tree.pulley_tendons:  # a pulley starts a branch carrying tension / divisor
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        branch = np.cumsum(obj[adr:adr + num] == _PULLEY)
        divisors = np.concatenate([[1.0], tree.pulley_divisors[t]])
        scale[adr:adr + num] = 1.0 / divisors[branch]
    return d.wrap_xpos.reshape(-1, 3)[:count], body, tendon, scale


def _path_forces(tree: _Tree, d: mujoco.MjData, tension: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tendons' point forces of this frame: (E,) bodies, (E, 3) world points, (E, 3) forces.
    Along each straight segment between consecutive path points on different bodies, the tension
    pulls each end towards the other (the first ends, then the second ends)."""
    points, body, tendon, scale = _path_points(tree, d)
    if points.shape[0] < 2:
        return np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros((0, 3))
    a, b = np.arange(points.shape[0] - 1), np.arange(1, points.shape[0])
    segment = points[b] - points[a]
    length = np.linalg.norm(segment, axis=1)
    keep = ((tendon[a] == tendon[b]) & (body[a] >= 0) & (body[b] >= 0) & (body[a] != body[b])
            & (length > MIN_SEGMENT_M) & (tension[tendon[a]] != 0))
    a, b, segment, length = a[keep], b[keep], segment[keep], length[keep]
    pull = (tension[tendon[a]] * scale[a] / length)[:, None] * segment  # on the first end
    ends = np.concatenate([a, b])
    return body[ends], points[ends], np.concatenate([pull, -pull])


def _point_wrenches(frames: int, nbody: int, frame: np.ndarray, body: np.ndarray,
                    point: np.ndarray, force: np.ndarray) -> np.ndarray:
    """(T, nbody, 6) point forces summed per body and frame (force, moment about the origin)."""
    out = np.zeros((frames * nbody, 6))
    at = frame * nbody + body
    np.add.at(out[:, :3], at, force)
    np.add.at(out[:, 3:], at, np.cross(point, force))
    return out.reshape(frames, nbody, 6)


def _tendon_tensions(tree: _Tree, d: mujoco.MjData, forces: np.ndarray) -> np.ndarray:
    """(ntendon,) tension of every tendon: muscles' ``gear x F`` plus the tendons' springs and
    dampers (MuJoCo's tendon passive force, in ``qfrc_spring``/``qfrc_damper``, sign flipped)."""
    m = tree.m
    tension = np.zeros(m.ntendon)
    np.add.at(tension, tree.tendons, tree.gears * forces)
    springs = not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SPRING
    dampers = not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_DAMPER
    for t in tree.passive_tendons:
        length, f = d.ten_length[t], 0.0
        low, high = m.tendon_lengthspring[t]
        if springs and length > high:
            f -= m.tendon_stiffness[t] * (length - high)
        elif springs and length < low:
            f -= m.tendon_stiffness[t] * (length - low)
        if dampers:
            f -= m.tendon_damping[t] * d.ten_velocity[t]
        tension[t] -= f
    return tension


@dataclass(frozen=True, eq=False)
class _Load:
    """One load, checked, over the T frames: (T, 3) force and moment, and the body point."""

    body: int
    site: int  # -1 for a load on a body
    force: np.ndarray
    moment: np.ndarray
    point: np.ndarray  # (T, 3) the point of a body load, in the body's frame or the world's
    local_vectors: bool  # force and moment in the site's or body's frame (else the world's)
    local_point: bool


def _checked_loads(m: mujoco.MjModel, loads: Sequence[Any], frames: int,
                   times: Any) -> list[_Load]:
    """Every load as a :class:`_Load` over ``frames``; a :class:`limbsim.motion.ExternalLoad`
    is sampled at ``times`` (its frames as it states them)."""

    out = []
    for load in loads:
        site, body_name = getattr(load, "site", None), getattr(load, "body", None)
        if isinstance(load, ExternalLoad):
            if load.time is not None and times is None:
                raise ValueError(f"Load {load.name!r} is given over time; pass times= (s, one "
                                 f"per frame) to sample it at the frames.")
            at = np.zeros(frames) if times is None else np.asarray(times, dtype=float)
            if at.shape != (frames,) or not np.all(np.isfinite(at)):
                raise ValueError(f"times needs {frames} finite values (s, one per frame); got "
                                 f"shape {at.shape}.")
            force, moment, point = load.at(at)
            local_vectors = load.force_frame is LoadFrame.LOCAL
            local_point = load.point_frame is LoadFrame.LOCAL
        else:
            def series(name: str) -> np.ndarray:
                value = np.asarray(getattr(load, name, None) if getattr(load, name, None)
                                   is not None else np.zeros(3), dtype=float)
                if value.shape not in ((3,), (frames, 3)) or not np.all(np.isfinite(value)):
                    raise ValueError(f"A load's {name} has shape {value.shape} where the state "
                                     f"has {frames} frame(s); give one finite (3,) value or one "
                                     f"per frame.")
                return np.broadcast_to(value, (frames, 3))

            force, moment, point = series("force_N"), series("moment_Nm"), series("point_m")
            local_vectors, local_point = False, True
        if site is not None:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
            if i < 0:
                raise ValueError(f"Unknown load site {site!r}; the model's sites are "
                                 f"{', '.join(m.site(k).name for k in range(m.nsite))}.")
            out.append(_Load(int(m.site_bodyid[i]), i, force, moment, point, local_vectors,
                             local_point))
            continue
        b = -1 if body_name is None else mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body_name)
        if b < 0:
            raise ValueError(f"Unknown load body {body_name!r}; the model's bodies are "
                             f"{', '.join(m.body(k).name for k in range(m.nbody))}.")
        out.append(_Load(b, -1, force, moment, point, local_vectors, local_point))
    return out


@dataclass(frozen=True)
class _Poses:
    """What the wrenches and reactions read of T frames, gathered from MuJoCo frame by frame:
    (T, nbody, 3) and (T, nbody, 3, 3) body origins, centres of mass and orientations; (T,
    njnt, 3) joint anchors and axes; (T, nsite, ...) sites; (T, nbody, 3) each centre of mass's
    acceleration and each body's angular velocity and acceleration (zero in a static frame);
    and the tendons' point forces of every frame (frame, body, point, force: as
    :func:`_path_forces`)."""

    xpos: np.ndarray
    xmat: np.ndarray
    xipos: np.ndarray
    ximat: np.ndarray
    xanchor: np.ndarray
    xaxis: np.ndarray
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    accel: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    moving: bool
    path: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _gather(tree: _Tree, d: mujoco.MjData, q: np.ndarray, v: np.ndarray, a: np.ndarray,
            f: np.ndarray) -> _Poses:
    """Runs MuJoCo's kinematics frame by frame and keeps what the (vectorised) sums need."""
    m = tree.m
    t, nb = q.shape[0], m.nbody
    xpos, xipos, accel, omega, alpha = (np.zeros((t, nb, 3)) for _ in range(5))
    xmat, ximat = np.zeros((t, nb, 9)), np.zeros((t, nb, 9))
    xanchor, xaxis = np.zeros((t, m.njnt, 3)), np.zeros((t, m.njnt, 3))
    site_xpos, site_xmat = np.zeros((t, m.nsite, 3)), np.zeros((t, m.nsite, 9))
    jacp, jacr, djacp, djacr = (np.zeros((nb, 3, m.nv)) for _ in range(4))  # world rows: zero
    rows = [(b, jacp[b], jacr[b], djacp[b], djacr[b]) for b in range(1, nb)]
    frames, bodies, points, forces = [], [], [], []
    moving_any = False
    for i in range(t):
        moving = _set_state(m, d, q[i], v[i], a[i])
        xpos[i], xmat[i], xipos[i], ximat[i] = d.xpos, d.xmat, d.xipos, d.ximat
        xanchor[i], xaxis[i], site_xpos[i], site_xmat[i] = (d.xanchor, d.xaxis, d.site_xpos,
                                                            d.site_xmat)
        if moving:
            moving_any = True
            com = d.xipos
            for b, jp, jr, djp, djr in rows:
                mujoco.mj_jac(m, d, jp, jr, com[b], b)
                mujoco.mj_jacDot(m, d, djp, djr, com[b], b)
            accel[i] = jacp @ d.qacc + djacp @ d.qvel
            omega[i] = jacr @ d.qvel
            alpha[i] = jacr @ d.qacc + djacr @ d.qvel
        body, point, force = _path_forces(tree, d, _tendon_tensions(tree, d, f[i]))
        frames.append(np.full(body.size, i))
        bodies.append(body)
        points.append(point)
        forces.append(force)
    return _Poses(xpos, xmat.reshape(t, nb, 3, 3), xipos, ximat.reshape(t, nb, 3, 3), xanchor,
                  xaxis, site_xpos, site_xmat.reshape(t, m.nsite, 3, 3), accel, omega, alpha,
                  moving_any, (np.concatenate(frames), np.concatenate(bodies),
                               np.concatenate(points), np.concatenate(forces)))


def _load_wrenches(m: mujoco.MjModel, poses: _Poses, loads: Sequence[_Load]) -> np.ndarray:
    """(T, nbody, 6) the external loads on each body (force, moment about the world origin)."""
    out = np.zeros(poses.xpos.shape[:2] + (6,))
    for load in loads:
        if load.site >= 0:
            rotation = poses.site_xmat[:, load.site]
            point = poses.site_xpos[:, load.site]
        else:
            rotation = poses.xmat[:, load.body]
            point = (poses.xpos[:, load.body] + np.einsum("tij,tj->ti", rotation, load.point)
                     if load.local_point else load.point)
        force, moment = load.force, load.moment
        if load.local_vectors:
            force = np.einsum("tij,tj->ti", rotation, force)
            moment = np.einsum("tij,tj->ti", rotation, moment)
        out[:, load.body, :3] += force
        out[:, load.body, 3:] += np.cross(point, force)
        out[:, load.body, 3:] += moment
    return out


def _inertial_wrenches(tree: _Tree, poses: _Poses) -> np.ndarray:
    """(T, nbody, 6) each body's rate of change of momentum less its weight: ``m a - m g`` and
    ``I alpha + omega x I omega`` at its centre of mass (moment taken about the world origin)."""
    m = tree.m
    gravity = (np.zeros(3) if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY
               else np.asarray(m.opt.gravity, dtype=float))
    mass = np.asarray(m.body_mass, dtype=float)
    minus_weight = -(mass * tree.gravity_scale)[:, None] * gravity  # -m g
    minus_weight[0] = 0.0  # the world
    out = np.zeros(poses.xpos.shape[:2] + (6,))
    out[..., :3] = minus_weight + mass[:, None] * poses.accel
    out[..., 3:] = np.cross(poses.xipos, out[..., :3])
    if poses.moving:  # I = R diag(I_b) R^T in the world frame
        rot = poses.ximat
        inertia = np.einsum("tbij,bj,tbkj->tbik", rot, np.asarray(m.body_inertia), rot)
        out[..., 3:] += (np.einsum("tbij,tbj->tbi", inertia, poses.alpha)
                         + np.cross(poses.omega, np.einsum("tbij,tbj->tbi", inertia,
                                                           poses.omega)))
    return out


def _subtree_sums(tree: _Tree, own: np.ndarray) -> np.ndarray:
    """(T, nbody, 6) each body's wrench summed over its subtree (in place), one level at a time
    from the deepest."""
    parent = tree.m.body_parentid
    for level in tree.levels:
        np.add.at(own, (slice(None), parent[level]), own[:, level])
    return own


def body_wrenches(model: Any, qpos: Any, muscle_forces_N: Any = None, *,
                  qvel: Any = None, qacc: Any = None, loads: Sequence[Any] = (),
                  muscles: Sequence[str] | None = None, times: Any = None
                  ) -> dict[str, np.ndarray]:
    """Each body's wrenches by source, for one frame: what :func:`joint_reactions` sums.

    Returns ``{"inertial", "muscle", "load"}`` -> (nbody, 6) world frame (force N, moment N·m
    about the world origin): ``inertial`` is ``m a - m g`` (and its moment) of each body,
    ``muscle`` the pulls of the tendons along their paths (muscles, and tendon springs and
    dampers), ``load`` the external loads. A body is in balance when ``muscle + load + reactions =
    inertial``. Arguments as :func:`joint_reactions` (one frame).
    """
    m, d, tree = _prepare(model, muscles)
    q, v, a, f = _frames(m, qpos, qvel, qacc, muscle_forces_N, len(tree.actuators))
    if q.shape[0] != 1:
        raise ValueError(f"body_wrenches takes one frame; got {q.shape[0]} (call it per frame).")
    checked = _checked_loads(m, loads, 1, None if times is None else np.ravel(times))
    poses = _gather(tree, d, q, v, a, f)
    return {"inertial": _inertial_wrenches(tree, poses)[0],
            "muscle": _point_wrenches(1, m.nbody, *poses.path)[0],
            "load": _load_wrenches(m, poses, checked)[0]}


def _prepare(model: Any, muscles: Sequence[str] | None):
    m = model if isinstance(model, mujoco.MjModel) else getattr(model, "mj_model", None)
    if not isinstance(m, mujoco.MjModel):
        raise TypeError(f"joint_reactions takes a mujoco.MjModel or a limbsim model (with "
                        f"mj_model); got {type(model).__name__}.")
    actuator_ids = None
    if muscles is None and m is not model:
        muscles = tuple(model.muscle_names)
        ids = getattr(model, "muscle_actuator_ids", None)
        actuator_ids = None if ids is None else [int(i) for i in ids]
    return m, mujoco.MjData(m), _Tree(m, muscles, actuator_ids)


def _frames(m: mujoco.MjModel, qpos: Any, qvel: Any, qacc: Any, forces: Any, k: int):
    """Inputs as (T, n) arrays; an MjData gives its qpos, qvel and qacc."""
    if isinstance(qpos, mujoco.MjData):
        data = qpos
        qpos = np.array(data.qpos)
        qvel = np.array(data.qvel) if qvel is None else qvel
        qacc = np.array(data.qacc) if qacc is None else qacc

    def rows(value: Any, n: int, what: str, frames: int | None) -> np.ndarray:
        if value is None:
            return np.zeros((frames or 1, n))
        array = np.array(value, dtype=float)
        if array.ndim == 1:
            array = array[None]
        if array.ndim != 2 or array.shape[1] != n or (frames is not None
                                                      and array.shape[0] not in (1, frames)):
            want = f"({n},) or ({frames or 'T'}, {n})"
            raise ValueError(f"{what} needs shape {want}; got {np.shape(value)}.")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{what} has non-finite values; give finite numbers.")
        return array if frames is None or array.shape[0] == frames else np.repeat(array, frames, 0)

    q = rows(qpos, m.nq, "qpos", None)
    t = q.shape[0]
    return (q, rows(qvel, m.nv, "qvel", t), rows(qacc, m.nv, "qacc", t),
            rows(forces, k, f"Muscle forces (N, over the {k} muscles)", t))


def _set_state(m: mujoco.MjModel, d: mujoco.MjData, q: np.ndarray, v: np.ndarray,
               a: np.ndarray) -> bool:
    """Positions, path points and (when moving) velocities of one frame; True when moving."""
    d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_tendon(m, d)
    moving = bool(np.any(v) or np.any(a))
    if moving:  # body velocities, cdof_dot (for mj_jacDot) and tendon velocities (dampers)
        mujoco.mj_fwdVelocity(m, d)
    return moving


def joint_reactions(model: Any, qpos: Any, muscle_forces_N: Any = None, *,
                    qvel: Any = None, qacc: Any = None, loads: Sequence[Any] = (),
                    muscles: Sequence[str] | None = None, times: Any = None) -> JointReactions:
    """The reaction at every connection, for one frame or T (module docstring: signs, frames).

    Args:
        model: a ``mujoco.MjModel``, or a limbsim model (``limbsim.load_model(...)``).
        qpos: (nq,) or (T, nq) MuJoCo configuration, or an ``MjData`` (its qpos, qvel, qacc).
        muscle_forces_N: (K,) or (T, K) tensions (N, positive pulling) over ``muscles``; None:
            no muscle force.
        qvel, qacc: (nv,) or (T, nv); None: zero (statics).
        loads: :class:`ExternalWrench`, or objects with ``site`` and ``force_N`` (limbsim's
            ``PointLoad``) or ``body`` and ``moment_Nm`` (``BodyMoment``), all in
            the world frame; or :class:`limbsim.motion.external_loads.ExternalLoad` (in the
            frames it states, sampled at ``times``).
        muscles: the actuators the forces are over (default: a limbsim model's ``muscle_names``;
            for an ``MjModel`` every actuator on a tendon, in actuator order).
        times: (T,) s of the frames: needed only for loads given over time.

    Returns:
        :class:`JointReactions` (arrays (J, 3) for one frame, (T, J, 3) for T).

    Raises:
        ValueError: wrong shapes, non-finite values, unknown names, a muscle that is not on a
            spatial tendon.
    """
    m, d, tree = _prepare(model, muscles)
    q, v, a, f = _frames(m, qpos, qvel, qacc, muscle_forces_N, len(tree.actuators))
    batch = not (np.ndim(qpos) == 1 or isinstance(qpos, mujoco.MjData))
    checked = _checked_loads(m, loads, q.shape[0], times)
    all_joints, parent = tree.all_joints, m.body_parentid
    poses = _gather(tree, d, q, v, a, f)
    own = (_inertial_wrenches(tree, poses)
           - _point_wrenches(q.shape[0], m.nbody, *poses.path)
           - _load_wrenches(m, poses, checked))
    own = _subtree_sums(tree, own)
    child = np.array(tree.child, dtype=int)
    out = {"fw": own[:, child, :3],
           "anchor": poses.xanchor[:, [js[0] for js in tree.joints]]}
    out["mw"] = own[:, child, 3:] - np.cross(out["anchor"], out["fw"])
    rot, parent_rot = poses.xmat[:, child], poses.xmat[:, parent[child]]
    axes, anchors = poses.xaxis[:, all_joints], poses.xanchor[:, all_joints]
    force = np.einsum("tcji,tcj->tci", rot, out["fw"])  # child frame: R^T f
    moment = np.einsum("tcji,tcj->tci", rot, out["mw"])
    pick = (lambda x: x) if batch else (lambda x: x[0])
    names = tuple(tree.joint_names)
    return JointReactions(
        names=tuple("+".join(js) for js in names), joints=names,
        child_bodies=tuple(tree.body_names[b] for b in tree.child),
        parent_bodies=tuple(tree.body_names[parent[b]] for b in tree.child),
        force_N=frozen_float_array(pick(force)), moment_Nm=frozen_float_array(pick(moment)),
        force_world_N=frozen_float_array(pick(out["fw"])),
        moment_world_Nm=frozen_float_array(pick(out["mw"])),
        anchor_world_m=frozen_float_array(pick(out["anchor"])),
        child_rotation=frozen_float_array(pick(rot)),
        parent_rotation=frozen_float_array(pick(parent_rot)),
        joint_axis_world=frozen_float_array(pick(axes)),
        joint_anchor_world_m=frozen_float_array(pick(anchors)),
        all_joints=tuple(j for js in names for j in js),
        _joint_kinds=tuple(int(m.jnt_type[j]) for j in all_joints))


def solution_reactions(model: Any, solution: Any, loads: Sequence[Any] | None = None
                       ) -> JointReactions:
    """The joint reactions of a solved posture, or of a batch of them (statics: qvel = qacc = 0).

    Args:
        model: the limbsim model the solution was solved for.
        solution: a :class:`limbsim.PostureSolution` or
            :class:`limbsim.PostureSolution` of a MuJoCo-muscle model (its ``statics.qpos``, or the model's
            ``qpos`` of its angles, and ``forces_N``); or a :class:`limbsim.PostureBatch` or
            :class:`limbsim.PostureBatch`, giving (N, J, 3) arrays whose rows that were
            not solved are NaN (the others are kept).
        loads: the loads the posture was solved with; default the solution's own ``loads``
            (a MuJoCo-muscle model's solution keeps them; the paper arm's does not: give them).

    Raises:
        ValueError: the posture (every posture of a batch) was not solved, or it has no loads
            recorded and none were given.
    """
    if hasattr(solution, "solution") and hasattr(solution, "__len__"):
        return _batch_reactions(model, solution, loads)
    if not solution.success:
        raise ValueError(f"The posture was not solved ({solution.status.name}: "
                         f"{solution.message}); it has no muscle forces to compute reactions from.")
    return joint_reactions(model, _qpos(model, solution), solution.forces_N,
                           loads=_solution_loads(solution, loads), muscles=solution.muscle_names)


def _qpos(model: Any, solution: Any) -> np.ndarray:
    qpos = solution.statics.qpos
    return model.qpos(solution.statics.angles_rad) if qpos is None else qpos


def _solution_loads(solution: Any, loads: Sequence[Any] | None) -> Sequence[Any]:
    if loads is not None:
        return loads
    recorded = getattr(solution, "loads", None)
    if recorded is None:
        raise ValueError("This solution does not record its loads; pass the loads it was "
                         "solved with (loads=[...], or loads=[] for none).")
    return recorded


_ROW_FIELDS = ("force_N", "moment_Nm", "force_world_N", "moment_world_Nm", "anchor_world_m",
               "child_rotation", "parent_rotation", "joint_axis_world", "joint_anchor_world_m")


def _batch_reactions(model: Any, batch: Any, loads: Sequence[Any] | None) -> JointReactions:
    """Rows of a solved batch: one call over the solved rows, NaN in the others."""
    rows = [batch.solution(i) for i in range(len(batch))]
    solved = [i for i, row in enumerate(rows) if row.success]
    if not solved:
        why = rows[0].message if rows else "an empty batch"
        raise ValueError(f"None of the {len(rows)} postures was solved ({why}); there are no "
                         f"muscle forces to compute reactions from.")
    if loads is None:
        each = [tuple(_solution_loads(rows[i], None)) for i in solved]
        if any(e != each[0] for e in each):
            raise ValueError("The batch's postures were solved with different loads; compute "
                             "their reactions one by one (solution_reactions(model, "
                             "batch.solution(i))).")
        loads = each[0]
    found = joint_reactions(model, np.stack([_qpos(model, rows[i]) for i in solved]),
                            np.stack([rows[i].forces_N for i in solved]), loads=loads,
                            muscles=rows[solved[0]].muscle_names)
    filled = {}
    for name in _ROW_FIELDS:
        value = getattr(found, name)
        full = np.full((len(rows),) + value.shape[1:], np.nan)
        full[solved] = value
        filled[name] = frozen_float_array(full)
    return dataclasses.replace(found, **filled)
