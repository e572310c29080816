"""Joint reactions (limbsim.statics.joint_reactions) and glenohumeral stability (limbsim.statics.glenohumeral):
closed forms on a one-hinge arm, each body's balance, MuJoCo's own interaction forces in a
motion, and the glenoid's angle on myoArm."""

from __future__ import annotations

import copy
import json
import math
import re

import mujoco
import numpy as np
import pytest

import limbsim
import limbsim.statics.glenohumeral
from limbsim.statics.glenohumeral import (STABILITY_HALF_ANGLE_RAD, STABILITY_RATIO, glenohumeral_stability,
                                  glenoid_normal)
from limbsim.statics.joint_reactions import (ExternalWrench, body_wrenches, joint_reactions,
                                     solution_reactions, tension_from_actuator_force)

ROUND_OFF_N = 1e-9  # N; sums of forces of up to ~1e3 N in float64 (~1e-13 relative)
ROUND_OFF_NM = 1e-9  # N·m; the same, times lever arms below 2 m
SOLVER_NM = 1e-6  # N·m; force sharing balances the torques to this (polished Clarabel optimum)
G = 9.81

# A forearm on one hinge (y axis, at the world origin), one straight muscle from the fixed base
# (out of the forearm's plane, so the hinge carries moments about x and z) to the forearm.
HINGE_ARM = """
<mujoco>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <site name="origin" pos="0 0.02 0.15"/>
    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 1 0"/>
      <inertial pos="0.15 0 0" mass="1.2" diaginertia="0.001 0.012 0.011"/>
      <site name="insertion" pos="0.04 0 0"/>
      <site name="hand" pos="0.3 0 0"/>
    </body>
  </worldbody>
  <tendon><spatial name="flexor"><site site="origin"/><site site="insertion"/></spatial></tendon>
  <actuator><muscle name="flexor" tendon="flexor"/></actuator>
</mujoco>
"""
MASS, COM, INSERTION, HAND, ORIGIN, I_YY = 1.2, 0.15, 0.04, 0.3, np.array([0, 0.02, 0.15]), 0.012
LOAD_N = np.array([0.0, 0.0, -20.0])


def _rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _hinge_closed_form(angle: float, omega: float = 0.0, alpha: float = 0.0):
    """Tension holding the forearm's hinge torque (with its motion) and the reaction, by hand."""
    rot = _rot_y(angle)
    r_c, r_ins, r_hand = (rot @ np.array([x, 0, 0]) for x in (COM, INSERTION, HAND))
    gravity = np.array([0, 0, -MASS * G])
    u = (ORIGIN - r_ins) / np.linalg.norm(ORIGIN - r_ins)
    y = np.array([0.0, 1.0, 0.0])
    accel = alpha * np.cross(y, r_c) - omega ** 2 * r_c
    inertial_moment = np.cross(r_c, MASS * accel) + I_YY * alpha * y  # about the hinge
    applied_moment = np.cross(r_c, gravity) + np.cross(r_hand, LOAD_N)
    # the muscle supplies the hinge's whole torque: y . (inertial - applied - r_ins x T u) = 0
    tension = (inertial_moment - applied_moment)[1] / np.cross(r_ins, u)[1]
    force = MASS * accel - (gravity + LOAD_N + tension * u)
    moment = inertial_moment - (applied_moment + np.cross(r_ins, tension * u))
    return tension, force, moment, rot


@pytest.fixture(scope="module")
def hinge_arm() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(HINGE_ARM)


@pytest.mark.parametrize("angle", [-0.3, 0.0, 0.7])
def test_one_hinge_arm_matches_the_closed_form(hinge_arm, angle):
    tension, force, moment, rot = _hinge_closed_form(angle)
    assert tension > 0  # the muscle pulls
    r = joint_reactions(hinge_arm, [angle], [tension], loads=[ExternalWrench(LOAD_N, site="hand")])
    assert r.names == ("elbow",) and r.parent_bodies == ("world",)
    np.testing.assert_allclose(r.force_world_N[0], force, atol=ROUND_OFF_N)
    np.testing.assert_allclose(r.moment_world_Nm[0], moment, atol=ROUND_OFF_NM)
    # the hinge carries no torque about its free axis, but does about the other two
    assert abs(r.along_axis("elbow")) < ROUND_OFF_NM
    assert np.linalg.norm(moment[[0, 2]]) > 0.1
    # child frame: the forearm's axes, R_y(angle)
    np.testing.assert_allclose(r.force_N[0], rot.T @ force, atol=ROUND_OFF_N)
    np.testing.assert_allclose(r.moment_Nm[0], rot.T @ moment, atol=ROUND_OFF_NM)
    # the definition: the reaction is minus everything else acting on the forearm (statics)
    rot_u = ORIGIN - rot @ [INSERTION, 0, 0]
    pull = tension * rot_u / np.linalg.norm(rot_u)
    np.testing.assert_allclose(r.force_world_N[0], -(np.array([0, 0, -MASS * G]) + LOAD_N + pull),
                               atol=ROUND_OFF_N)


def test_one_hinge_arm_in_motion_matches_the_closed_form(hinge_arm):
    angle, omega, alpha = 0.4, 2.5, -7.0
    tension, force, moment, _ = _hinge_closed_form(angle, omega, alpha)
    r = joint_reactions(hinge_arm, [angle], [tension], qvel=[omega], qacc=[alpha],
                        loads=[ExternalWrench(LOAD_N, site="hand")])
    np.testing.assert_allclose(r.force_world_N[0], force, atol=ROUND_OFF_N)
    np.testing.assert_allclose(r.moment_world_Nm[0], moment, atol=ROUND_OFF_NM)
    assert abs(r.along_axis("elbow")) < ROUND_OFF_NM


def test_mujoco_reports_a_pulling_muscle_as_negative_force(hinge_arm):
    """The convention tension_from_actuator_force states: MuJoCo's actuator_force < 0 pulls, and
    the tension it gives does the generalized work MuJoCo applies (qfrc_actuator)."""
    d = mujoco.MjData(hinge_arm)
    d.qpos[0], d.ctrl[0], d.act[0] = -0.3, 1.0, 1.0
    mujoco.mj_forward(hinge_arm, d)
    assert d.actuator_force[0] < 0
    tension = tension_from_actuator_force(d.actuator_force)
    wrench = body_wrenches(hinge_arm, d.qpos, tension)["muscle"]
    np.testing.assert_allclose(_generalized(hinge_arm, d, wrench), d.qfrc_actuator, atol=1e-12)


def test_a_tendon_spring_and_damper_pull_along_their_path():
    """A ligament routed as a tendon (stiffness, rest length, damping) pulls along its path with
    the force MuJoCo puts in qfrc_spring + qfrc_damper."""
    ligament = ('<tendon><spatial name="ligament" stiffness="300" damping="4" springlength="0.05">'
                '<site site="origin"/><site site="hand"/></spatial>')
    m = mujoco.MjModel.from_xml_string(HINGE_ARM.replace("<tendon>", ligament))
    d = mujoco.MjData(m)
    d.qpos[0], d.qvel[0] = -0.3, 1.5
    mujoco.mj_forward(m, d)
    assert abs(d.qfrc_spring[0]) > 1.0 and abs(d.qfrc_damper[0]) > 0.01
    wrench = body_wrenches(m, d.qpos, [0.0], qvel=d.qvel, qacc=d.qacc)["muscle"]
    np.testing.assert_allclose(_generalized(m, d, wrench), d.qfrc_spring + d.qfrc_damper,
                               atol=1e-12)


def _generalized(m: mujoco.MjModel, d: mujoco.MjData, wrench: np.ndarray) -> np.ndarray:
    """(nv,) the generalized force of body wrenches (force, moment about the world origin)."""
    out, jacp, jacr = np.zeros(m.nv), np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for b in range(1, m.nbody):
        mujoco.mj_jac(m, d, jacp, jacr, np.zeros(3), b)  # the point of body b at the origin
        out += jacp.T @ wrench[b, :3] + jacr.T @ wrench[b, 3:]
    return out


def _dense_ten_J(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    if d.ten_J.ndim == 2:
        return np.array(d.ten_J)
    dense = np.zeros((m.ntendon, m.nv))
    mujoco.mju_sparse2dense(dense, d.ten_J.reshape(-1), m.ten_J_rownnz, m.ten_J_rowadr,
                            m.ten_J_colind)
    return dense


# --------------------------------------------------------------- solved postures of real models
@pytest.fixture(scope="module")
def paper_arm_case():
    model = limbsim.load_model()
    loads = [limbsim.downward_load(30.0)]
    sol = limbsim.PostureSolver(model).solve([0.3, np.pi / 2, 0.2], loads)
    assert sol.success
    return model, sol, loads


@pytest.fixture(scope="module")
def myoarm_case():
    pytest.importorskip("myo_sim", reason='myoArm needs the myo extra: pip install -e ".[myo]"')
    from limbsim.statics.general import SiteLoad

    model = limbsim.load_model("myoarm")
    loads = (SiteLoad("mc3_head_r", (0.0, 0.0, -30.0)),)
    sol = limbsim.PostureSolver(model).solve(
        {"shoulder_elv_r": 1.0, "elbow_flexion_r": np.pi / 2, "pro_sup_r": 1.2}, loads)
    assert sol.success
    return model, sol, loads


@pytest.fixture(params=["paper_arm", "myoarm"])
def case(request):
    return request.getfixturevalue(f"{request.param}_case")


def test_path_forces_do_the_work_of_the_tendon_jacobian(case):
    """The muscles' point forces along their paths (via and wrap points) do exactly the
    generalized work -ten_J^T T that MuJoCo's tendon Jacobian gives."""
    model, sol, _ = case
    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = sol.statics.qpos
    mujoco.mj_fwdPosition(m, d)
    wrench = body_wrenches(model, sol.statics.qpos, sol.forces_N)["muscle"]
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in sol.muscle_names]
    tension = np.zeros(m.ntendon)
    tension[m.actuator_trnid[ids, 0]] = sol.forces_N * m.actuator_gear[ids, 0]
    expected = -_dense_ten_J(m, d).T @ tension
    np.testing.assert_allclose(_generalized(m, d, wrench), expected,
                               atol=ROUND_OFF_NM * max(1.0, np.abs(expected).max()))
    assert np.count_nonzero(np.abs(wrench).sum(axis=1)) > 3  # several bodies are pulled on
    points = d.wrap_obj.reshape(-1)[:int(d.ten_wrapadr[-1] + d.ten_wrapnum[-1])]
    assert (points >= 0).any()  # some paths wrap around geoms here (tangent points)


PULLEY = """
<mujoco>
  <worldbody>
    <site name="a" pos="0 0 0.2"/>
    <site name="c" pos="0.1 0.1 0.2"/>
    <body name="arm">
      <joint name="shoulder" type="ball"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <site name="b" pos="0.1 0 0"/>
      <site name="e" pos="0.2 0.05 0"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="split"><site site="a"/><site site="b"/><pulley divisor="2"/><site site="c"/>
      <site site="e"/></spatial>
  </tendon>
  <actuator><general name="split" tendon="split"/></actuator>
</mujoco>
"""


def test_a_pulley_divides_the_tension_of_its_branch():
    m = mujoco.MjModel.from_xml_string(PULLEY)
    d = mujoco.MjData(m)
    d.qpos[:] = np.array([0.9, 0.1, 0.3, 0.2]) / np.linalg.norm([0.9, 0.1, 0.3, 0.2])
    mujoco.mj_fwdPosition(m, d)
    assert -2 in d.wrap_obj.reshape(-1)[:d.ten_wrapnum[0]]  # MuJoCo's code for a pulley
    wrench = body_wrenches(m, d.qpos, [10.0])["muscle"]
    np.testing.assert_allclose(_generalized(m, d, wrench), -_dense_ten_J(m, d).T @ [10.0],
                               atol=1e-12)
    r = joint_reactions(m, d.qpos, [10.0])
    with pytest.raises(ValueError, match="ball or free joint"):
        r.along_axis("shoulder")


def _at_origin(r, i: int) -> tuple[np.ndarray, np.ndarray]:
    force = r.force_world_N[i]
    return force, r.moment_world_Nm[i] + np.cross(r.anchor_world_m[i], force)


def test_every_body_is_in_balance(case):
    """Reaction from the parent, minus the reactions on the children, plus gravity, muscle
    segments and loads, equals m a (zero here) on every body (with the bodies welded to it)."""
    model, sol, loads = case
    m = model.mj_model
    r = solution_reactions(model, sol, loads)
    w = body_wrenches(model, sol.statics.qpos, sol.forces_N, loads=loads)
    net = w["muscle"] + w["load"] - w["inertial"]
    child = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b): i
             for i, b in enumerate(r.child_bodies)}
    group = {}  # body -> the jointed body it is welded to
    for b in range(1, m.nbody):
        group[b] = b if b in child else group.get(int(m.body_parentid[b]), 0)
    scale = np.abs(r.force_world_N).max()
    for b, i in child.items():
        total = np.concatenate(_at_origin(r, i))
        for k in range(1, m.nbody):
            if group[k] == b:
                total += net[k]
            if k in child and group.get(int(m.body_parentid[k]), 0) == b:
                total -= np.concatenate(_at_origin(r, child[k]))
        np.testing.assert_allclose(total, 0.0, atol=ROUND_OFF_N * max(1.0, scale),
                                   err_msg=f"body {r.child_bodies[i]} is not in balance")


def test_the_muscles_leave_no_torque_on_a_balanced_hinge(paper_arm_case):
    """Where the muscles supply a joint's whole torque, its reaction has no moment about its
    axis; the paper arm's wrist is three coupled joints, whose moments do no work together."""
    model, sol, loads = paper_arm_case
    r = solution_reactions(model, sol, loads)
    assert abs(r.along_axis("elbow")) < SOLVER_NM
    assert abs(r.along_axis("shoulder")) > 1.0  # the frame holds the shoulder (not balanced)
    coupling = model.coupling_at(sol.statics.angles_rad)[:, model.joint_names.index("wrist")]
    dofs = [model.mj_model.jnt_dofadr[mujoco.mj_name2id(model.mj_model, mujoco.mjtObj.mjOBJ_JOINT,
                                                         j)] for j in r.all_joints]
    work = sum(coupling[k] * r.along_axis(j) for k, j in zip(dofs, r.all_joints))
    assert abs(work) < SOLVER_NM
    assert max(abs(r.along_axis(j)) for j in ("wrist", "wrist_bisector")) > 1e-3  # each is not 0


def test_myoarm_balanced_hinges_carry_no_torque(myoarm_case):
    model, sol, loads = myoarm_case
    r = solution_reactions(model, sol)
    for joint in ("shoulder_rot_r", "elbow_flexion_r", "pro_sup_r", "deviation_r", "flexion_r"):
        assert abs(r.along_axis(joint)) < SOLVER_NM, joint
    # shoulder elevation drives the girdle's coupled joints: their constraint torque is there
    assert abs(r.along_axis("shoulder_elv_r")) > 0.1
    assert r.index("flexion_r") == r.index("deviation_r+flexion_r") == r.index("lunate_r")


def _cfrc_int_reactions(m, qpos, qvel, qacc, applied, r):
    """MuJoCo's own interaction forces (mj_rnePostConstraint), with the muscles and loads applied
    as xfrc_applied at each body's centre of mass, moved to the reactions' anchors."""
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qacc[:] = qpos, qvel, qacc
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)
    d.xfrc_applied[:, :3] = applied[:, :3]
    d.xfrc_applied[:, 3:] = applied[:, 3:] - np.cross(d.xipos, applied[:, :3])
    mujoco.mj_rnePostConstraint(m, d)
    forces, moments = [], []
    for i, name in enumerate(r.child_bodies):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        torque, force = d.cfrc_int[b, :3], d.cfrc_int[b, 3:]
        centre = d.subtree_com[m.body_rootid[b]]
        forces.append(force)
        moments.append(torque + np.cross(centre - r.anchor_world_m[i], force))
    return np.array(forces), np.array(moments)


def test_motion_matches_mujocos_interaction_forces(case):
    model, sol, loads = case
    m = model.mj_model
    rng = np.random.default_rng(7)
    qvel = rng.normal(0.0, 1.5, m.nv)  # rad/s
    qacc = rng.normal(0.0, 10.0, m.nv)  # rad/s²
    extra = ExternalWrench(force_N=(5.0, -3.0, 2.0), moment_Nm=(0.2, 0.1, -0.3),
                           body=r_body(m), point_m=(0.01, 0.02, -0.03))
    all_loads = list(loads) + [extra]
    r = joint_reactions(model, sol.statics.qpos, sol.forces_N, qvel=qvel, qacc=qacc,
                        loads=all_loads)
    w = body_wrenches(model, sol.statics.qpos, sol.forces_N, qvel=qvel, qacc=qacc,
                      loads=all_loads)
    force, moment = _cfrc_int_reactions(m, sol.statics.qpos, qvel, qacc, w["muscle"] + w["load"], r)
    scale = max(1.0, np.abs(force).max())
    np.testing.assert_allclose(r.force_world_N, force, atol=1e-8 * scale)
    np.testing.assert_allclose(r.moment_world_Nm, moment, atol=1e-8 * scale)
    still = joint_reactions(model, sol.statics.qpos, sol.forces_N, loads=all_loads)
    assert np.abs(still.force_world_N - r.force_world_N).max() > 1.0  # the motion matters


def r_body(m: mujoco.MjModel) -> str:
    """A distal body of the model with mass (the forearm's)."""
    for name in ("forearm", "radius_r"):
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name) >= 0:
            return name
    raise AssertionError("no forearm body")


def test_frames_give_a_leading_time_axis_equal_to_single_calls(paper_arm_case):
    model, sol, loads = paper_arm_case
    q0 = np.array(sol.statics.qpos)
    qpos = np.stack([q0, q0 + 0.01, q0 - 0.02])
    forces = np.stack([sol.forces_N, 0.5 * sol.forces_N, 2.0 * sol.forces_N])
    batch = joint_reactions(model, qpos, forces, loads=loads)
    assert batch.force_N.shape == (3, len(batch.names), 3)
    for i in range(3):
        one = joint_reactions(model, qpos[i], forces[i], loads=loads)
        np.testing.assert_array_equal(batch.force_N[i], one.force_N)
        np.testing.assert_array_equal(batch.moment_world_Nm[i], one.moment_world_Nm)
        np.testing.assert_array_equal(batch.along_axis("elbow")[i], one.along_axis("elbow"))


def test_an_mjdata_gives_its_state(paper_arm_case):
    model, sol, loads = paper_arm_case
    d = mujoco.MjData(model.mj_model)
    d.qpos[:] = sol.statics.qpos
    d.qvel[:] = 0.3
    d.qacc[:] = -1.0
    a = joint_reactions(model, d, sol.forces_N, loads=loads)
    b = joint_reactions(model, d.qpos, sol.forces_N, qvel=d.qvel, qacc=d.qacc, loads=loads)
    np.testing.assert_array_equal(a.force_world_N, b.force_world_N)


def test_hanging_limb_reaction_is_its_weight(paper_arm_case):
    """No muscle force, no load, at rest: each reaction holds up its subtree's weight, straight up."""
    model, _, _ = paper_arm_case
    m = model.mj_model
    r = joint_reactions(model, model.qpos([0.0, 0.0, 0.0]))
    for i, name in enumerate(r.child_bodies):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        weight = sum(m.body_mass[k] for k in range(m.nbody) if _descends(m, k, b)) * G
        np.testing.assert_allclose(r.force_world_N[i], [0.0, 0.0, weight], atol=ROUND_OFF_N)


def _descends(m, k: int, b: int) -> bool:
    while k > b:
        k = int(m.body_parentid[k])
    return k == b


def test_bad_input_is_named(hinge_arm, paper_arm_case):
    with pytest.raises(ValueError, match="qpos needs shape"):
        joint_reactions(hinge_arm, [0.0, 1.0])
    with pytest.raises(ValueError, match="Muscle forces"):
        joint_reactions(hinge_arm, [0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="non-finite"):
        joint_reactions(hinge_arm, [np.nan])
    with pytest.raises(ValueError, match="Unknown load site 'nowhere'"):
        joint_reactions(hinge_arm, [0.0], loads=[ExternalWrench((0, 0, 1), site="nowhere")])
    with pytest.raises(ValueError, match=r"shape \(2, 3\) where the state has 3 frame"):
        joint_reactions(hinge_arm, [[0.0], [0.1], [0.2]],
                        loads=[ExternalWrench(np.zeros((2, 3)), site="hand")])
    with pytest.raises(ValueError, match="exactly one of"):
        ExternalWrench((0, 0, 1))
    with pytest.raises(ValueError, match="Unknown muscle"):
        joint_reactions(hinge_arm, [0.0], [1.0], muscles=["biceps"])
    with pytest.raises(KeyError, match="No joint reaction named 'knee'"):
        joint_reactions(hinge_arm, [0.0]).index("knee")
    model, sol, loads = paper_arm_case
    batch_row = limbsim.PostureSolver(model).solve(np.array([sol.statics.angles_rad]), loads).solution(0)
    with pytest.raises(ValueError, match="does not record its loads"):
        solution_reactions(model, batch_row)


def test_a_solution_records_its_loads_for_its_reactions(paper_arm_case):
    """The paper arm's one-posture solution records its loads: its reactions need none given."""
    model, sol, loads = paper_arm_case
    assert sol.loads == tuple(loads)
    recorded = solution_reactions(model, sol)
    given = solution_reactions(model, sol, loads)
    np.testing.assert_array_equal(recorded.force_N, given.force_N)


# --------------------------------------------------------------- the glenohumeral joint (myoArm)
def test_stability_cone_is_lippitts_ratio():
    assert STABILITY_RATIO == 0.60
    assert math.isclose(math.degrees(STABILITY_HALF_ANGLE_RAD), 30.96, abs_tol=0.01)


def test_glenoid_normal_faces_away_from_the_scapula(myoarm_case):
    model, _, _ = myoarm_case
    m = model.mj_model
    n = glenoid_normal(model)
    assert math.isclose(np.linalg.norm(n), 1.0)
    scapula = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "scapula_r")
    centre = m.body_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "scapphant_r")]
    # the blade (the scapula's centre of mass) lies behind the fossa, the head's centre in front
    assert n @ (m.body_ipos[scapula] - centre) < 0


def test_glenohumeral_angle_and_its_signs(myoarm_case):
    model, sol, loads = myoarm_case
    m = model.mj_model
    r = solution_reactions(model, sol)
    g = glenohumeral_stability(model, r)
    assert g.connection == r.names[r.index("scapphant_r")] and g.glenoid_body == "scapula_r"
    # the force in the scapula's frame, from MuJoCo's orientation of the scapula
    d = mujoco.MjData(m)
    d.qpos[:] = sol.statics.qpos
    mujoco.mj_kinematics(m, d)
    scapula = d.xmat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "scapula_r")].reshape(3, 3)
    force = scapula.T @ r.force_world_N[r.index("scapphant_r")]
    np.testing.assert_allclose(g.force_N, force, atol=ROUND_OFF_N)
    cos = force @ g.normal / np.linalg.norm(force)
    assert math.isclose(math.cos(g.angle_rad), cos, abs_tol=1e-12)
    assert math.isclose(g.compression_N, force @ g.normal, rel_tol=1e-12)
    assert bool(g.inside_cone) == (g.angle_rad <= STABILITY_HALF_ANGLE_RAD)
    # the muscles press the head into the fossa in this loaded posture
    assert g.compression_N > 0
    # the same reaction down the phantom chain, to the humerus: it differs by their 3 g only
    np.testing.assert_allclose(r.force_world_N[r.index("shoulder_rot_r")],
                               r.force_world_N[r.index("scapphant_r")], atol=0.05)
    # the cone's edge: a half-angle just above or below the angle flips the verdict
    assert glenohumeral_stability(model, r, half_angle_rad=float(g.angle_rad) + 1e-6).inside_cone
    assert not glenohumeral_stability(model, r, half_angle_rad=float(g.angle_rad) - 1e-6).inside_cone


def test_glenohumeral_without_muscles_is_distraction(myoarm_case):
    """The arm hanging on the joint alone: the scapula holds it up, the force is the arm's
    weight straight up, and along a normal pointing down it pulls the head out (angle > 90°)."""
    model, _, _ = myoarm_case
    m = model.mj_model
    r = joint_reactions(model, model.qpos({"shoulder_elv_r": 0.0}))
    i = r.index("scapphant_r")
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "scapphant_r")
    weight = sum(m.body_mass[k] for k in range(m.nbody) if _descends(m, k, b)) * G
    np.testing.assert_allclose(r.force_world_N[i], [0.0, 0.0, weight], atol=ROUND_OFF_N)
    down = r.parent_rotation[i].T @ np.array([0.0, 0.0, -1.0])  # world down, scapula frame
    g = glenohumeral_stability(model, r, normal=down)
    assert math.isclose(float(g.angle_rad), math.pi, abs_tol=1e-9)
    assert g.compression_N < 0 and not g.inside_cone
    up = glenohumeral_stability(model, r, normal=-down)
    assert abs(float(up.angle_rad)) < 1e-9 and up.inside_cone


def test_glenohumeral_over_frames(myoarm_case):
    model, sol, _ = myoarm_case
    q = np.stack([sol.statics.qpos] * 2)
    r = joint_reactions(model, q, np.stack([sol.forces_N, 0.0 * sol.forces_N]), loads=sol.loads)
    g = glenohumeral_stability(model, r)
    assert g.angle_rad.shape == (2,) and g.force_N.shape == (2, 3)
    one = glenohumeral_stability(model, solution_reactions(model, sol))
    assert math.isclose(g.angle_rad[0], one.angle_rad, abs_tol=1e-12)


def test_json_layout_round_trips(myoarm_case):
    model, sol, _ = myoarm_case
    r = solution_reactions(model, sol)
    layout = json.loads(json.dumps(r.to_json()))
    i = layout["joint_reaction_joints"].index("elbow_flexion_r")
    assert layout["joint_reaction_bodies"][i] == ["humerus_r", "ulna_r"]
    np.testing.assert_array_equal(layout["joint_reaction_force_N"][i], r.force_N[i])
    np.testing.assert_array_equal(layout["joint_reaction_moment_world_Nm"][i], r.moment_world_Nm[i])
    g = glenohumeral_stability(model, r)
    gh = json.loads(json.dumps(g.to_json()))
    assert gh["glenohumeral_inside_cone"] == bool(g.inside_cone)
    assert math.isclose(gh["glenohumeral_angle_deg"], math.degrees(g.angle_rad))


def test_a_batch_keeps_its_solved_rows(paper_arm_case):
    """Row i of a batch's reactions is the reaction of its posture i; an unsolved row is NaN."""
    model, _, _ = paper_arm_case
    loads = [limbsim.downward_load(500.0)]  # held at the third posture only
    batch = limbsim.PostureSolver(model).solve(np.radians([[0, 90, 0], [0, 20, 0], [60, 120, 0]]),
                                               loads)
    assert list(batch.success) == [False, False, True]
    r = solution_reactions(model, batch, loads)
    assert r.force_N.shape == (3, len(r.names), 3)
    assert np.isnan(r.force_N[:2]).all()
    one = solution_reactions(model, batch.solution(2), loads)
    np.testing.assert_allclose(r.force_world_N[2], one.force_world_N, rtol=0, atol=ROUND_OFF_N)
    with pytest.raises(ValueError, match="was not solved"):
        solution_reactions(model, batch.solution(0), loads)


def test_glenoid_normal_estimate_moves_as_little_as_the_page_says(myoarm_case):
    """docs/joint_reactions.md: from the default 10 mm band, the estimate moves by 11° for a 5 mm
    band and 2° for a 15 mm one."""
    model, _, _ = myoarm_case
    normals = [glenoid_normal(model, band_m=band) for band in (0.005, 0.010, 0.015)]
    for n in normals:
        angle = math.degrees(math.acos(min(1.0, float(n @ normals[1]))))
        assert angle <= 12.0


def test_a_motion_load_is_sampled_in_its_own_frames(hinge_arm):
    """limbsim.motion's ExternalLoad over time, in the forearm's frame at a point of it, gives the
    reactions of the same load turned into the world frame by hand."""
    from limbsim.motion.external_loads import ExternalLoad, LoadFrame

    times = np.array([0.0, 0.5, 1.0])
    angles = np.array([-0.3, 0.1, 0.6])
    local_force = np.array([[0.0, 0.0, 10.0], [5.0, 0.0, 10.0], [0.0, 2.0, -4.0]])
    load = ExternalLoad(force_N=local_force, body="forearm", point_m=np.array([0.25, 0.0, 0.0]),
                        moment_Nm=np.array([0.0, 0.3, 0.0]), force_frame=LoadFrame.LOCAL,
                        time=times, name="push")
    r = joint_reactions(hinge_arm, angles[:, None], loads=[load], times=times)
    with pytest.raises(ValueError, match="pass times="):
        joint_reactions(hinge_arm, angles[:, None], loads=[load])
    for i, angle in enumerate(angles):
        rot = _rot_y(angle)
        world = ExternalWrench(rot @ local_force[i], moment_Nm=rot @ [0.0, 0.3, 0.0],
                               body="forearm", point_m=(0.25, 0.0, 0.0))
        one = joint_reactions(hinge_arm, [angle], loads=[world])
        np.testing.assert_allclose(r.force_world_N[i], one.force_world_N, atol=ROUND_OFF_N)
        np.testing.assert_allclose(r.moment_world_Nm[i], one.moment_world_Nm, atol=ROUND_OFF_NM)


def test_free_axis_moments_are_mujocos_inverse_dynamics(case):
    """With no muscle force and no load, a reaction's component along each joint's free axis is
    the generalized force that joint transmits: MuJoCo's inverse dynamics of the bodies
    (mj_inverse without armature, damping and constraints), hinges and slides alike."""
    model, sol, _ = case
    m = copy.deepcopy(model.mj_model)
    m.dof_armature[:] = 0.0  # rotor inertia and damping act at the joint, not through bodies
    m.dof_damping[:] = 0.0
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    rng = np.random.default_rng(3)
    qvel, qacc = rng.normal(0.0, 1.0, m.nv), rng.normal(0.0, 5.0, m.nv)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qacc[:] = sol.statics.qpos, qvel, qacc
    mujoco.mj_inverse(m, d)
    r = joint_reactions(m, sol.statics.qpos, qvel=qvel, qacc=qacc)
    along = np.array([r.along_axis(j) for j in r.all_joints])
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in r.all_joints]
    np.testing.assert_allclose(along, d.qfrc_inverse[dofs],
                               atol=1e-9 * max(1.0, np.abs(d.qfrc_inverse).max()))


VECTORISED_RTOL = 1e-9  # relative to the largest component: the same sums in another order


def _reference_reactions(model, qpos, forces, qvel, qacc, site: str, load_N: np.ndarray):
    """Per-body, per-segment, per-connection loops (no batching) of the module docstring's
    definition: (T, J, 3) world-frame forces and moments about each child's first joint anchor."""
    m = model.mj_model
    assert not np.any(m.tendon_stiffness) and not np.any(m.tendon_damping)  # none to add here
    assert not np.any(m.wrap_type == mujoco.mjtWrap.mjWRAP_PULLEY) and not np.any(m.body_gravcomp)
    d = mujoco.MjData(m)
    actuators = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in model.muscle_names]
    site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    children = [b for b in range(1, m.nbody) if m.body_jntnum[b] > 0]

    def in_subtree(b: int, root: int) -> bool:
        while b > 0 and b != root:
            b = int(m.body_parentid[b])
        return b == root

    out_f, out_m = np.zeros((len(qpos), len(children), 3)), np.zeros((len(qpos), len(children), 3))
    for i in range(len(qpos)):
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos[i], qvel[i], qacc[i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_fwdVelocity(m, d)
        own = np.zeros((m.nbody, 6))  # m a - m g - applied, moment about the origin

        def add(b: int, point, force) -> None:
            own[b, :3] += force
            own[b, 3:] += np.cross(point, force)

        for b in range(1, m.nbody):
            jp, jr, djp, djr = (np.zeros((3, m.nv)) for _ in range(4))
            mujoco.mj_jac(m, d, jp, jr, d.xipos[b], b)
            mujoco.mj_jacDot(m, d, djp, djr, d.xipos[b], b)
            rot = d.ximat[b].reshape(3, 3)
            inertia = rot @ np.diag(m.body_inertia[b]) @ rot.T
            omega, alpha = jr @ d.qvel, jr @ d.qacc + djr @ d.qvel
            add(b, d.xipos[b], m.body_mass[b] * (jp @ d.qacc + djp @ d.qvel - m.opt.gravity))
            own[b, 3:] += inertia @ alpha + np.cross(omega, inertia @ omega)
        tension = np.zeros(m.ntendon)
        for k, a in enumerate(actuators):
            tension[m.actuator_trnid[a, 0]] += m.actuator_gear[a, 0] * forces[i, k]
        for t in range(m.ntendon):
            adr, num = d.ten_wrapadr[t], d.ten_wrapnum[t]
            points = d.wrap_xpos.reshape(-1, 3)[adr:adr + num]
            objs = d.wrap_obj.reshape(-1)[adr:adr + num]
            site_ids = [int(m.wrap_objid[j]) for j in range(m.tendon_adr[t],
                                                            m.tendon_adr[t] + m.tendon_num[t])
                        if m.wrap_type[j] == mujoco.mjtWrap.mjWRAP_SITE]
            sites = iter(site_ids)
            bodies = [int(m.site_bodyid[next(sites)]) if o == -1 else int(m.geom_bodyid[o])
                      for o in objs]
            for p0, p1, b0, b1 in zip(points[:-1], points[1:], bodies[:-1], bodies[1:]):
                length = np.linalg.norm(p1 - p0)
                if b0 != b1 and length > 1e-12:
                    pull = tension[t] * (p1 - p0) / length
                    add(b0, p0, -pull)  # own holds minus the applied forces
                    add(b1, p1, pull)
        add(int(m.site_bodyid[site_id]), d.site_xpos[site_id], -load_N)
        for c, b in enumerate(children):
            total = sum(own[k] for k in range(1, m.nbody) if in_subtree(k, b))
            anchor = d.xanchor[m.body_jntadr[b]]
            out_f[i, c] = total[:3]
            out_m[i, c] = total[3:] - np.cross(anchor, total[:3])
    return out_f, out_m


@pytest.mark.parametrize("name", [None, "myoarm"])
def test_vectorised_reactions_equal_a_per_body_loop(name):
    """The batched sums over (frames, bodies) equal plain per-body loops, over a random motion
    with a static frame among moving ones, muscles pulling and a load at a site."""
    if name == "myoarm":
        pytest.importorskip("myo_sim", reason='myoArm needs the myo extra: pip install -e ".[myo]"')
    model = limbsim.load_model() if name is None else limbsim.load_model(name)
    m = model.mj_model
    rng = np.random.default_rng(7)
    frames = 4
    qpos = np.repeat(m.qpos0[None], frames, 0)
    for j in range(m.njnt):
        low, high = m.jnt_range[j] if m.jnt_limited[j] else (-1.0, 1.0)
        qpos[:, m.jnt_qposadr[j]] = rng.uniform(low, high, frames)
    qvel, qacc = rng.normal(0.0, 1.0, (frames, m.nv)), rng.normal(0.0, 5.0, (frames, m.nv))
    qvel[1], qacc[1] = 0.0, 0.0  # a static frame in the batch
    forces = rng.uniform(0.0, 300.0, (frames, len(model.muscle_names)))
    site, load = m.site(m.nsite - 1).name, np.array([3.0, -2.0, -30.0])
    r = joint_reactions(model, qpos, forces, qvel=qvel, qacc=qacc,
                        loads=[ExternalWrench(force_N=load, site=site)])
    force, moment = _reference_reactions(model, qpos, forces, qvel, qacc, site, load)
    for got, want in ((r.force_world_N, force), (r.moment_world_Nm, moment),
                      (r.force_N, np.einsum("tcji,tcj->tci", r.child_rotation, force))):
        np.testing.assert_allclose(got, want, rtol=0, atol=VECTORISED_RTOL * np.abs(want).max())


def test_the_glenohumeral_docstring_names_the_connection_the_code_reports(myoarm_case):
    """limbsim.statics.glenohumeral's docstring quotes myoArm's glenohumeral connection as the code
    names it (the child body's joints joined by "+", not the body's name)."""
    model, sol, _ = myoarm_case
    connection = glenohumeral_stability(model, solution_reactions(model, sol)).connection
    quoted = re.search(r"In myoArm that connection is reported as\s+``([^`]+)``", limbsim.statics.glenohumeral.__doc__)
    assert quoted is not None and quoted.group(1) == connection
    assert f"myoArm's ``{connection}``" in limbsim.statics.glenohumeral.GlenohumeralStability.__doc__
