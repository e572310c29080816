"""Generic musculoskeletal core on a small inline MJCF: loading, discovery, statics, curves, closed loop."""

from __future__ import annotations

import sys

import mujoco
import numpy as np
import pytest

from limbsim.solve.closed_loop import BALANCE_TOL_NM, check_balance, set_activations
from limbsim.model.musculoskeletal import load_musculoskeletal, MissingExtraError, ModelLoadError, SiteSpec
from limbsim.model.elements import dense_actuator_moment, PassiveKind
from limbsim.statics.general import SiteLoad, musculoskeletal_statics
from limbsim.muscles.mujoco_muscle import activation_from_force, force_from_activation
from limbsim.sharing import ForceSharingProblem

from coupled_arm import ARM_XML  # tests/coupled_arm.py: the arm with a coupled girdle, shared

FD_STEP = 1e-6  # rad; central differences, error ~ step² x third derivative, far below the tolerances
FD_TOL_M = 1e-7  # m; moment arms of a few cm, FD error ~1e-10 m plus MuJoCo round-off
FD_TOL_NM = 1e-6  # N·m; torques of a few N·m

POSTURES = (
    {"shoulder": 0.0, "elbow": 0.3},
    {"shoulder": 0.7, "elbow": 1.2},
    {"shoulder": 1.4, "elbow": 2.0},
)


@pytest.fixture(scope="module")
def arm_spec() -> mujoco.MjSpec:
    return mujoco.MjSpec.from_string(ARM_XML)


@pytest.fixture(scope="module")
def arm(arm_spec):
    return load_musculoskeletal(arm_spec)


def _lengths(model, qpos: np.ndarray, data: mujoco.MjData) -> np.ndarray:
    data.qpos[:] = qpos
    mujoco.mj_fwdPosition(model.mj_model, data)
    return data.actuator_length[model.muscle_actuator_ids].copy()


def _fd_moment_arms(model, posture) -> np.ndarray:
    """-dL/dz by central differences of MuJoCo's actuator lengths, couplings applied by qpos()."""
    data = model.new_data()
    rows = []
    for name in model.balanced:
        up, down = dict(posture), dict(posture)
        base = posture.get(name, model.coordinate(name).default)
        up[name], down[name] = base + FD_STEP, base - FD_STEP
        rows.append(-(_lengths(model, model.qpos(up), data) - _lengths(model, model.qpos(down), data)) / (2 * FD_STEP))
    return np.array(rows)


def _potential_energy(model, qpos: np.ndarray, data: mujoco.MjData) -> float:
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model.mj_model, data)
    g = model.mj_model.opt.gravity
    return float(-np.sum(model.mj_model.body_mass[:, None] * (data.xipos @ g)[:, None]))


# ---------------------------------------------------------------------- discovery


def test_discovery_finds_coordinates_couplings_held_joints_and_muscles(arm):
    assert arm.coordinate_names == ("shoulder", "elbow")
    assert arm.balanced == ("shoulder", "elbow")
    assert arm.held_joints == ("loose",)
    (coupling,) = arm.couplings
    assert (coupling.name, coupling.follower, coupling.driver) == ("rhythm", "girdle", "shoulder")
    assert coupling.polycoef == (0.0, 0.4, -0.15, 0.05, 0.0)
    assert arm.muscle_names == ("deltoid", "flexor", "extensor", "biarticular", "fixed_flexor", "joint_flexor")
    transmissions = {mu.name: (mu.transmission, mu.target) for mu in arm.muscles}
    assert transmissions["deltoid"] == ("tendon", "t_deltoid")
    assert transmissions["joint_flexor"] == ("joint", "elbow")
    assert [mu.gear for mu in arm.muscles][-1] == pytest.approx(0.04)


def test_discovery_classifies_passive_structures(arm):
    kinds = {p.name: p.kind for p in arm.passive_structures}
    assert kinds == {"shoulder": PassiveKind.JOINT_SPRING, "ligament": PassiveKind.LIGAMENT,
                     "marker_string": PassiveKind.INERT_TENDON}
    ligament = next(p for p in arm.passive_structures if p.name == "ligament")
    assert ligament.stiffness == 300.0 and ligament.exerts_force
    assert not next(p for p in arm.passive_structures if p.name == "marker_string").exerts_force
    assert {p.name for p in arm.ligaments} == {"ligament", "marker_string"}


def test_automatic_force_scale_is_kept_negative_by_the_compiler_and_read_as_scale_over_acc0(arm):
    m = arm.mj_model
    joint_flexor = next(mu for mu in arm.muscles if mu.name == "joint_flexor")
    # MuJoCo 4.0.1 keeps force = -1 in the compiled gainprm and applies scale / acc0 at run time.
    assert m.actuator_gainprm[joint_flexor.actuator_id, 2] == -1.0
    assert joint_flexor.force_is_automatic
    assert joint_flexor.fmax_N == pytest.approx(50.0 / m.actuator_acc0[joint_flexor.actuator_id], rel=1e-12)
    # ... and it is the force MuJoCo produces: at full activation the active part is F0 FL(L).
    statics = musculoskeletal_statics(arm, POSTURES[1])
    k = arm.muscle_names.index("joint_flexor")
    data = arm.new_data()
    data.qpos[:] = statics.qpos
    set_activations(arm, data, np.eye(len(arm.muscles))[k])
    mujoco.mj_forward(m, data)
    full = -data.actuator_force[joint_flexor.actuator_id]
    assert full - statics.curves.passive_force_N[k] == pytest.approx(statics.curves.active_force_N[k], rel=1e-12)
    assert 0.0 < statics.curves.active_force_N[k] <= joint_flexor.fmax_N * (1 + 1e-12)
    assert not next(mu for mu in arm.muscles if mu.name == "flexor").force_is_automatic


def test_optimal_length_follows_lengthrange_and_range(arm):
    m = arm.mj_model
    for mu in arm.muscles:
        lr = m.actuator_lengthrange[mu.actuator_id]
        assert mu.length_range_m == (lr[0], lr[1]) and lr[1] > lr[0]
        assert mu.optimal_length_m == pytest.approx((lr[1] - lr[0]) / (mu.operating_range[1] - mu.operating_range[0]))


# ---------------------------------------------------------------------- postures


def test_posture_applies_the_nonlinear_coupling_as_mujoco_constrains_it(arm):
    m = arm.mj_model
    for posture in POSTURES:
        qpos = arm.qpos(posture)
        x = posture["shoulder"]
        assert qpos[arm.coordinate("girdle").qpos_index] == pytest.approx(0.4 * x - 0.15 * x**2 + 0.05 * x**3)
        data = arm.new_data()
        data.qpos[:] = qpos
        mujoco.mj_forward(m, data)
        rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert rows.sum() == 1
        assert abs(data.efc_pos[: data.nefc][rows][0]) < 1e-15  # MuJoCo's own constraint violation


def test_unnamed_coordinates_stay_at_the_default(arm):
    qpos = arm.qpos({"elbow": 1.0})
    assert qpos[arm.coordinate("shoulder").qpos_index] == arm.mj_model.qpos0[arm.coordinate("shoulder").qpos_index]
    assert qpos[arm.coordinate("elbow").qpos_index] == 1.0


@pytest.mark.parametrize(
    ("posture", "message"),
    [
        ({"elbw": 1.0}, "did you mean 'elbow'"),
        ({"girdle": 0.1}, "driven by 'shoulder' through coupling 'rhythm'; set 'shoulder' instead"),
        ({"elbow": 3.0}, "outside the range of 'elbow', [0, 2.4] rad"),
        ({"elbow": float("nan")}, "finite"),
        ({"elbow": "bent"}, "needs a number"),
        ({"loose": 0.0}, "free or ball joint"),
    ],
)
def test_bad_postures_say_what_is_wrong(arm, posture, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")
                       .replace("(", r"\(").replace(")", r"\)")):
        arm.qpos(posture)


def test_locked_and_balanced_sets(arm_spec):
    locked = load_musculoskeletal(arm_spec, locked=["shoulder"])
    assert locked.balanced == ("elbow",) and locked.locked == ("shoulder",)
    named = load_musculoskeletal(arm_spec, balanced=["elbow"])
    assert named.balanced == ("elbow",)
    with pytest.raises(ValueError, match="driven by 'shoulder'"):
        load_musculoskeletal(arm_spec, balanced=["girdle"])
    with pytest.raises(ValueError, match="both locked and balanced"):
        load_musculoskeletal(arm_spec, locked=["elbow"], balanced=["elbow"])
    with pytest.raises(ValueError, match="No coordinate is left to balance"):
        load_musculoskeletal(arm_spec, locked=["elbow", "shoulder"])


# ---------------------------------------------------------------------- statics


def test_coordinate_jacobian_is_the_derivative_of_qpos(arm):
    for posture in POSTURES:
        jac = arm.coordinate_jacobian(arm.qpos(posture))
        for i, name in enumerate(arm.coordinate_names):
            up, down = dict(posture), dict(posture)
            up[name] += FD_STEP
            down[name] -= FD_STEP
            dq = (arm.qpos(up) - arm.qpos(down)) / (2 * FD_STEP)
            # hinge joints: one qpos entry and one dof each
            joints = [arm.coordinate(n) for n in (*arm.coordinate_names, *(c.follower for c in arm.couplings))]
            np.testing.assert_allclose(jac[[c.dof_index for c in joints], i], dq[[c.qpos_index for c in joints]],
                                       atol=1e-8)


def test_moment_arms_are_total_derivatives_of_actuator_length(arm):
    for posture in POSTURES:
        statics = musculoskeletal_statics(arm, posture)
        np.testing.assert_allclose(statics.moment_arms_m, _fd_moment_arms(arm, posture), atol=FD_TOL_M)
    # The coupling matters: the deltoid crosses the girdle joint too, so its shoulder moment arm is
    # not the partial derivative alone.
    statics = musculoskeletal_statics(arm, POSTURES[1])
    data = arm.new_data()
    data.qpos[:] = statics.qpos
    mujoco.mj_forward(arm.mj_model, data)
    k = arm.muscle_names.index("deltoid")
    partial = -dense_actuator_moment(arm.mj_model, data)[arm.muscles[k].actuator_id, arm.coordinate("shoulder").dof_index]
    assert abs(statics.moment_arms_m[0, k] - partial) > 1e-3


def test_gravity_torque_is_minus_the_gradient_of_potential_energy(arm):
    data = arm.new_data()
    for posture in POSTURES:
        statics = musculoskeletal_statics(arm, posture)
        for j, name in enumerate(arm.balanced):
            up, down = dict(posture), dict(posture)
            up[name] += FD_STEP
            down[name] -= FD_STEP
            gradient = (_potential_energy(arm, arm.qpos(up), data) - _potential_energy(arm, arm.qpos(down), data)) / (2 * FD_STEP)
            assert statics.gravity_torque_Nm[j] == pytest.approx(-gradient, abs=FD_TOL_NM)


def test_load_torque_is_the_virtual_work_of_the_force(arm):
    force = np.array([5.0, 0.0, -20.0])
    data = arm.new_data()
    site = arm.site_id("hand")
    for posture in POSTURES:
        statics = musculoskeletal_statics(arm, posture, loads=[SiteLoad("hand", tuple(force))])
        for j, name in enumerate(arm.balanced):
            positions = []
            for step in (FD_STEP, -FD_STEP):
                p = dict(posture)
                p[name] += step
                data.qpos[:] = arm.qpos(p)
                mujoco.mj_kinematics(arm.mj_model, data)
                positions.append(data.site_xpos[site].copy())
            assert statics.load_torque_Nm[j] == pytest.approx(force @ (positions[0] - positions[1]) / (2 * FD_STEP), abs=FD_TOL_NM)


def test_passive_torque_is_joint_spring_plus_ligament(arm):
    m = arm.mj_model
    ligament = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "ligament")
    data = arm.new_data()
    for posture in POSTURES:
        statics = musculoskeletal_statics(arm, posture)
        data.qpos[:] = statics.qpos
        mujoco.mj_fwdPosition(m, data)
        stretch = data.ten_length[ligament] - 0.05
        tension = 300.0 * max(stretch, 0.0) if stretch > 0 else 300.0 * stretch  # spring both ways
        dL = []
        for name in arm.balanced:
            up, down = dict(posture), dict(posture)
            up[name] += FD_STEP
            down[name] -= FD_STEP
            lengths = []
            for p in (up, down):
                data.qpos[:] = arm.qpos(p)
                mujoco.mj_fwdPosition(m, data)
                lengths.append(data.ten_length[ligament])
            dL.append((lengths[0] - lengths[1]) / (2 * FD_STEP))
        expected = -tension * np.array(dL)
        expected[0] += -2.0 * (posture["shoulder"] - 0.3)  # joint spring, stiffness 2 N·m/rad
        np.testing.assert_allclose(statics.passive_torque_Nm, expected, atol=FD_TOL_NM)
        np.testing.assert_allclose(statics.constraint_torque_Nm, 0.0, atol=1e-12)
        np.testing.assert_allclose(
            statics.required_torque_Nm,
            -(statics.gravity_torque_Nm + statics.passive_torque_Nm + statics.load_torque_Nm), atol=1e-12)


def test_statics_does_not_change_the_callers_spec(arm_spec):
    before = arm_spec.to_xml()
    load_musculoskeletal(arm_spec, sites=[SiteSpec("extra", "fore", (0.0, 0.0, -0.1))])
    assert arm_spec.to_xml() == before


# ---------------------------------------------------------------------- muscle curves


def test_activation_fed_to_mujoco_gives_back_the_force(arm):
    rng = np.random.default_rng(7)
    data = arm.new_data()
    for posture in POSTURES:
        statics = musculoskeletal_statics(arm, posture)
        curves = statics.curves
        a = rng.uniform(0.0, 1.0, len(arm.muscles))
        forces = force_from_activation(curves, a)
        data.qpos[:] = statics.qpos
        set_activations(arm, data, activation_from_force(curves, forces))
        mujoco.mj_forward(arm.mj_model, data)
        np.testing.assert_allclose(-data.actuator_force[arm.muscle_actuator_ids], forces, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(activation_from_force(curves, forces), a, rtol=1e-10, atol=1e-12)


def test_physiological_bounds_are_mujocos_forces_at_zero_and_full_activation(arm):
    data = arm.new_data()
    statics = musculoskeletal_statics(arm, POSTURES[2])
    for level, bound in ((0.0, statics.curves.lower_force_N), (1.0, statics.curves.upper_force_N)):
        data.qpos[:] = statics.qpos
        set_activations(arm, data, np.full(len(arm.muscles), level))
        mujoco.mj_forward(arm.mj_model, data)
        np.testing.assert_allclose(-data.actuator_force[arm.muscle_actuator_ids], bound, rtol=1e-12, atol=1e-9)
    assert np.all(statics.curves.passive_force_N >= 0.0)


def test_activation_rejects_a_force_a_muscle_without_active_force_cannot_make(arm):
    statics = musculoskeletal_statics(arm, POSTURES[0])
    curves = statics.curves
    silent = type(curves)(curves.muscle_names, curves.length_m, curves.fmax_N,
                          np.where(np.arange(len(curves.fmax_N)) == 0, 0.0, curves.active_force_N),
                          curves.passive_force_N)
    forces = np.array(curves.passive_force_N) + 1.0
    with pytest.raises(ValueError, match="'deltoid' produces no active force"):
        activation_from_force(silent, forces)


# ---------------------------------------------------------------------- closed loop


@pytest.mark.parametrize("posture", POSTURES)
def test_static_optimisation_holds_the_posture_in_mujoco(arm, posture):
    loads = [SiteLoad("hand", (0.0, 0.0, -10.0))]
    statics = musculoskeletal_statics(arm, posture, loads=loads)
    problem = ForceSharingProblem(
        muscle_names=arm.muscle_names, joint_names=arm.balanced, fmax_N=[mu.fmax_N for mu in arm.muscles],
        pcsa_m2=np.ones(len(arm.muscles)), objective="F03", bounds="physiological")
    result = problem.solve(statics.moment_arms_m, statics.required_torque_Nm,
                           active_force_N=statics.curves.active_force_N,
                           passive_force_N=statics.curves.passive_force_N)
    assert result.success, result.message
    activations = activation_from_force(statics.curves, result.forces_N)
    check = check_balance(arm, posture, activations, loads=loads)
    assert check.success, check.message
    assert check.max_abs_balance_Nm <= BALANCE_TOL_NM
    np.testing.assert_allclose(check.tension_N, result.forces_N, rtol=1e-10, atol=1e-8)
    assert np.all(np.isfinite(check.qacc))
    # The check can fail: without the load the same activations over-hold the posture.
    unloaded = check_balance(arm, posture, activations)
    assert not unloaded.success and "does not hold" in unloaded.message


def test_without_couplings_mujoco_does_not_accelerate_a_balanced_posture(arm_spec):
    spec = arm_spec.copy()
    spec.equality("rhythm").active = False  # the girdle becomes an independent coordinate, locked
    model = load_musculoskeletal(spec, locked=["girdle"])
    posture = {"shoulder": 0.7, "elbow": 1.2}
    statics = musculoskeletal_statics(model, posture)
    problem = ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=model.balanced, fmax_N=[mu.fmax_N for mu in model.muscles],
        pcsa_m2=np.ones(len(model.muscles)), objective="F03", bounds="physiological")
    result = problem.solve(statics.moment_arms_m, statics.required_torque_Nm,
                           active_force_N=statics.curves.active_force_N,
                           passive_force_N=statics.curves.passive_force_N)
    check = check_balance(model, posture, activation_from_force(statics.curves, result.forces_N))
    assert check.success
    assert check.max_abs_qacc < 1e-6  # rad/s²: the held girdle and free body get their holding force


def test_set_activations_rejects_values_outside_zero_one(arm):
    with pytest.raises(ValueError, match="'flexor' is 1.5, outside"):
        set_activations(arm, arm.new_data(), [0.0, 1.5, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="6 finite numbers"):
        set_activations(arm, arm.new_data(), [0.0, 0.5])


# ---------------------------------------------------------------------- loading errors


def test_missing_file_and_compile_errors_name_the_file(tmp_path):
    with pytest.raises(ModelLoadError, match="neither an MJCF file that exists nor a known model name"):
        load_musculoskeletal(tmp_path / "nope.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text(ARM_XML.replace('mass="0.5"', 'mass="0.5" typo="1"'))
    with pytest.raises(ModelLoadError, match=r"(?s)bad\.xml.*typo.*line \d+"):
        load_musculoskeletal(bad)
    broken = tmp_path / "broken.xml"
    broken.write_text(ARM_XML.replace('joint2="shoulder"', 'joint2="nonexistent"'))
    with pytest.raises(ModelLoadError, match=r"could not compile .*broken\.xml"):
        load_musculoskeletal(broken)


def test_mjcf_file_loads_like_the_spec(tmp_path):
    path = tmp_path / "arm.xml"
    path.write_text(ARM_XML)
    model = load_musculoskeletal(path)
    assert model.source == str(path) and model.muscle_names[0] == "deltoid"


def test_model_without_muscles_is_an_error():
    xml = """<mujoco><worldbody><body><joint name="j" type="hinge"/><geom size="0.1"/></body></worldbody>
             <actuator><motor joint="j"/></actuator></mujoco>"""
    with pytest.raises(ModelLoadError, match="no muscle actuators.*1 actuator.*motor|no muscle actuators"):
        load_musculoskeletal(mujoco.MjSpec.from_string(xml))


def test_unsupported_equality_is_named(arm_spec):
    spec = arm_spec.copy()
    weld = spec.add_equality(name="glue", type=mujoco.mjtEq.mjEQ_WELD)
    weld.name1, weld.name2 = "fore", "upper"
    weld.objtype = mujoco.mjtObj.mjOBJ_BODY
    with pytest.raises(ModelLoadError, match="'glue'.*weld.*joint couplings only"):
        load_musculoskeletal(spec)


def test_missing_myo_extra_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "myo_sim", None)  # import myo_sim now raises ImportError
    with pytest.raises(MissingExtraError, match=r'pip install -e "\.\[myo\]"'):
        load_musculoskeletal("myoarm")


def test_sites_are_added_and_bad_sites_reported(arm_spec):
    model = load_musculoskeletal(arm_spec, sites=[SiteSpec("wrist", "fore", (0.0, 0.0, -0.25))])
    data = model.new_data()
    data.qpos[:] = model.qpos({})
    mujoco.mj_kinematics(model.mj_model, data)
    fore = mujoco.mj_name2id(model.mj_model, mujoco.mjtObj.mjOBJ_BODY, "fore")
    np.testing.assert_allclose(data.site_xpos[model.site_id("wrist")],
                               data.xpos[fore] + data.xmat[fore].reshape(3, 3) @ [0.0, 0.0, -0.25], atol=1e-12)
    with pytest.raises(ValueError, match="unknown body 'foree'.*'fore'"):
        load_musculoskeletal(arm_spec, sites=[SiteSpec("wrist", "foree", (0, 0, 0))])
    with pytest.raises(ValueError, match="a site of that name exists"):
        load_musculoskeletal(arm_spec, sites=[SiteSpec("hand", "fore", (0, 0, 0))])
    with pytest.raises(ValueError, match="Unknown site 'hnd'.*'hand'"):
        musculoskeletal_statics(model, {}, loads=[SiteLoad("hnd", (0, 0, -1))])


CHAIN_XML = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="a"><joint name="driver" type="hinge" axis="0 1 0" range="-1 1"/><geom size="0.05" mass="1"/>
      <site name="s0" pos="0.05 0 0"/>
      <body name="b" pos="0 0 -0.2"><joint name="middle" type="hinge" axis="0 1 0"/><geom size="0.05" mass="1"/>
        <body name="c" pos="0 0 -0.2"><joint name="last" type="hinge" axis="1 0 0"/><geom size="0.05" mass="1"/>
          <site name="s1" pos="0.05 0 -0.1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="last" joint2="middle" polycoef="0.1 -0.5 0.3 0 0"/>
    <joint joint1="middle" joint2="driver" polycoef="0 0.8 0.2 0 0"/>
  </equality>
  <tendon><spatial name="t"><site site="s0"/><site site="s1"/></spatial></tendon>
  <actuator><muscle name="m" tendon="t" force="100" lengthrange="0.1 0.6"/></actuator>
</mujoco>
"""


def test_a_follower_may_drive_another_follower():
    model = load_musculoskeletal(mujoco.MjSpec.from_string(CHAIN_XML))
    assert model.coordinate_names == ("driver",)
    assert [c.follower for c in model.couplings] == ["middle", "last"]  # drivers first
    x = 0.6
    qpos = model.qpos({"driver": x})
    middle = 0.8 * x + 0.2 * x**2
    assert qpos[model.coordinate("middle").qpos_index] == pytest.approx(middle)
    assert qpos[model.coordinate("last").qpos_index] == pytest.approx(0.1 - 0.5 * middle + 0.3 * middle**2)
    jac = model.coordinate_jacobian(qpos)
    dmiddle = 0.8 + 0.4 * x
    assert jac[model.coordinate("last").dof_index, 0] == pytest.approx((-0.5 + 0.6 * middle) * dmiddle)
    statics = musculoskeletal_statics(model, {"driver": x})
    np.testing.assert_allclose(statics.moment_arms_m, _fd_moment_arms(model, {"driver": x}), atol=FD_TOL_M)


def test_coupling_cycles_are_reported():
    xml = CHAIN_XML.replace('joint2="driver"', 'joint2="last"')
    with pytest.raises(ModelLoadError, match="cycle"):
        load_musculoskeletal(mujoco.MjSpec.from_string(xml))


def test_a_muscle_without_activation_dynamics_takes_its_activation_as_control(arm_spec):
    spec = arm_spec.copy()
    spec.actuator("flexor").dyntype = mujoco.mjtDyn.mjDYN_NONE
    model = load_musculoskeletal(spec)
    k = model.muscle_names.index("flexor")
    assert model.mj_model.actuator_actnum[model.muscles[k].actuator_id] == 0
    statics = musculoskeletal_statics(model, POSTURES[1])
    a = np.linspace(0.1, 0.9, len(model.muscles))
    data = model.new_data()
    data.qpos[:] = statics.qpos
    set_activations(model, data, a)
    mujoco.mj_forward(model.mj_model, data)
    np.testing.assert_allclose(-data.actuator_force[model.muscle_actuator_ids],
                               force_from_activation(statics.curves, a), rtol=1e-12)
