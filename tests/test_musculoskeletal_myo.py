"""The generic core on MyoSuite's models (myoElbow, myoArm), set up as a user would: needs the myo extra."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

myo_sim = pytest.importorskip(
    "myo_sim", reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

from limbsim.solve.closed_loop import BALANCE_TOL_NM, check_balance  # noqa: E402
from limbsim.model.musculoskeletal import load_musculoskeletal, SiteSpec  # noqa: E402
from limbsim.model.elements import PassiveKind  # noqa: E402
from limbsim.statics.general import SiteLoad, musculoskeletal_statics  # noqa: E402
from limbsim.muscles.mujoco_muscle import activation_from_force  # noqa: E402
from limbsim.sharing import ForceSharingProblem, Objective, Status  # noqa: E402

FD_STEP = 1e-6  # rad; central differences, error ~ step² x third derivative of the wrapped paths
FD_TOL_M = 1e-6  # m; myoArm's moment arms are up to ~8 cm, FD of wrapping paths agrees to ~3e-8 m
FD_TOL_NM = 1e-5  # N·m; gravity torques of up to ~10 N·m
HAND_SITE = "mc3_head_r"
ARM_COORDINATES = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
                   "deviation_r", "flexion_r")
# Arm hanging (shoulder elevation 0), elbow at 90°, forearm pronated 1.2 rad (in myoArm a
# positive pro_sup_r pronates: PT and PQ shorten; docs/myoarm_positions.md uses -90°, supinated).
ARM_POSTURE = {"shoulder_elv_r": 0.0, "elbow_flexion_r": np.pi / 2, "pro_sup_r": 1.2}
LOAD = SiteLoad(HAND_SITE, (0.0, 0.0, -30.0))  # 30 N straight down (gravity is along -z)


def _solve(model, statics, objective=Objective.SUM_SQUARED_NORMALIZED_FORCE):
    problem = ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=model.balanced, fmax_N=[mu.fmax_N for mu in model.muscles],
        pcsa_m2=np.ones(len(model.muscles)), objective=objective, bounds="physiological")
    return problem.solve(statics.moment_arms_m, statics.required_torque_Nm,
                         active_force_N=statics.curves.active_force_N,
                         passive_force_N=statics.curves.passive_force_N)


def _fd_moment_arms(model, posture) -> np.ndarray:
    data = model.new_data()
    ids = model.muscle_actuator_ids
    rows = []
    for name in model.balanced:
        lengths = []
        for step in (FD_STEP, -FD_STEP):
            p = dict(posture)
            p[name] = posture.get(name, model.coordinate(name).default) + step
            data.qpos[:] = model.qpos(p)
            mujoco.mj_fwdPosition(model.mj_model, data)
            lengths.append(data.actuator_length[ids].copy())
        rows.append(-(lengths[0] - lengths[1]) / (2 * FD_STEP))
    return np.array(rows)


def _inside(model, fraction: float) -> dict[str, float]:
    """Every independent coordinate a fraction of the way through its range (no range ends)."""
    return {c.name: c.range[0] + fraction * (c.range[1] - c.range[0]) for c in model.coordinates}


# ---------------------------------------------------------------------- myoElbow


@pytest.fixture(scope="module")
def elbow():
    return load_musculoskeletal("myoelbow")


def test_myoelbow_discovery(elbow):
    assert elbow.coordinate_names == ("r_elbow_flex",) and elbow.couplings == ()
    assert elbow.muscle_names == ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
    assert all(mu.transmission == "tendon" and mu.fmax_N > 0 for mu in elbow.muscles)


@pytest.mark.parametrize("degrees", [0, 45, 90, 130])
def test_myoelbow_moment_arms_match_finite_differences(elbow, degrees):
    posture = {"r_elbow_flex": np.radians(degrees)}
    if degrees in (0, 130):  # at a range end, step inwards only (one-sided, error ~ step)
        statics = musculoskeletal_statics(elbow, posture)
        data = elbow.new_data()
        sign = 1.0 if degrees == 0 else -1.0
        lengths = []
        for q in (posture["r_elbow_flex"], posture["r_elbow_flex"] + sign * 1e-7):
            data.qpos[:] = elbow.qpos({"r_elbow_flex": q})
            mujoco.mj_fwdPosition(elbow.mj_model, data)
            lengths.append(data.actuator_length[elbow.muscle_actuator_ids].copy())
        fd = -(lengths[1] - lengths[0]) / (sign * 1e-7)
        np.testing.assert_allclose(statics.moment_arms_m[0], fd, atol=1e-6)
        return
    statics = musculoskeletal_statics(elbow, posture)
    np.testing.assert_allclose(statics.moment_arms_m, _fd_moment_arms(elbow, posture), atol=FD_TOL_M)
    flexors = [elbow.muscle_names.index(n) for n in ("BIClong", "BICshort", "BRA")]
    assert np.all(statics.moment_arms_m[0, flexors] > 0) and np.all(np.delete(statics.moment_arms_m[0], flexors) < 0)


def test_myoelbow_static_optimisation_0_to_130_degrees_holds_in_mujoco(elbow):
    for degrees in range(0, 131, 10):
        posture = {"r_elbow_flex": min(np.radians(degrees), elbow.coordinate("r_elbow_flex").range[1])}
        statics = musculoskeletal_statics(elbow, posture)
        result = _solve(elbow, statics, Objective.SUM_ACTIVATION_POWER)
        assert result.success, (degrees, result.message)
        activations = activation_from_force(statics.curves, result.forces_N)
        assert np.all(activations >= -1e-9) and np.all(activations <= 1 + 1e-9)
        check = check_balance(elbow, posture, activations)
        assert check.max_abs_balance_Nm <= BALANCE_TOL_NM, (degrees, check.message)
        assert check.max_abs_qacc < 1e-6, degrees  # rad/s²: no couplings, nothing left to accelerate
        np.testing.assert_allclose(check.tension_N, result.forces_N, rtol=1e-9, atol=1e-8)


# ---------------------------------------------------------------------- myoArm


@pytest.fixture(scope="module")
def arm_spec():
    spec = myo_sim.load_spec("myoarm")
    return spec


@pytest.fixture(scope="module")
def arm(arm_spec):
    # The head of the 3rd metacarpal is the MCP3 joint centre, the origin of the proximal
    # phalanx 3proxph_r, 2.6 cm distal of the thirdmc_r body origin: add a site there.
    head = tuple(float(v) for v in arm_spec.body("3proxph_r").pos)
    return load_musculoskeletal(arm_spec, sites=[SiteSpec(HAND_SITE, "thirdmc_r", head)])


@pytest.fixture(scope="module")
def arm_hand_locked(arm):
    locked = [c for c in arm.coordinate_names if c not in ARM_COORDINATES]
    return load_musculoskeletal(arm.mj_model, locked=locked)


def test_myoarm_sizes(arm):
    m = arm.mj_model
    assert (m.nq, m.nv, len(arm.muscles), len(arm.couplings)) == (38, 38, 63, 11)
    assert len(arm.coordinates) == 27 and arm.held_joints == ()
    assert len(arm.ligaments) == 4
    # In myo-sim 0.2.3 the four glenohumeral ligament tendons carry no stiffness nor limits.
    assert all(p.kind is PassiveKind.INERT_TENDON for p in arm.ligaments)
    drivers = {c.driver for c in arm.couplings}
    assert drivers == {"shoulder_elv_r", "elv_angle_r"}


def test_myoarm_named_posture_errors(arm):
    with pytest.raises(ValueError, match="did you mean 'elbow_flexion_r'"):
        arm.qpos({"elbow_flexion": 1.57})
    with pytest.raises(ValueError, match="driven by 'shoulder_elv_r'"):
        arm.qpos({"unrothum_r1_r": 0.1})
    with pytest.raises(ValueError, match="outside the range of 'elbow_flexion_r'"):
        arm.qpos({"elbow_flexion_r": 3.0})


def test_myoarm_moment_arms_match_finite_differences_through_couplings(arm):
    posture = _inside(arm, 0.3)
    statics = musculoskeletal_statics(arm, posture)
    np.testing.assert_allclose(statics.moment_arms_m, _fd_moment_arms(arm, posture), atol=FD_TOL_M)


def test_myoarm_gravity_torque_is_minus_the_gradient_of_potential_energy(arm):
    posture = _inside(arm, 0.4)
    statics = musculoskeletal_statics(arm, posture)
    m, data = arm.mj_model, arm.new_data()

    def energy(p):
        data.qpos[:] = arm.qpos(p)
        mujoco.mj_kinematics(m, data)
        return float(-np.sum(m.body_mass * (data.xipos @ m.opt.gravity)))

    for j, name in enumerate(arm.balanced):
        up, down = dict(posture), dict(posture)
        up[name] += FD_STEP
        down[name] -= FD_STEP
        assert statics.gravity_torque_Nm[j] == pytest.approx(-(energy(up) - energy(down)) / (2 * FD_STEP), abs=FD_TOL_NM)


def test_myoarm_static_optimisation_with_30_N_at_the_hand_holds_in_mujoco(arm_hand_locked):
    model = arm_hand_locked
    assert model.balanced == ARM_COORDINATES
    statics = musculoskeletal_statics(model, ARM_POSTURE, loads=[LOAD])
    result = _solve(model, statics)
    assert result.success, result.message
    activations = activation_from_force(statics.curves, result.forces_N)
    assert np.all(activations >= -1e-9) and np.all(activations <= 1 + 1e-9)
    check = check_balance(model, ARM_POSTURE, activations, loads=[LOAD])
    assert check.success, check.message
    assert check.max_abs_balance_Nm <= BALANCE_TOL_NM
    np.testing.assert_allclose(check.tension_N, result.forces_N, rtol=1e-9, atol=1e-8)
    assert np.all(np.isfinite(check.qacc))
    elbow = model.balanced.index("elbow_flexion_r")
    # The load's own elbow torque is about 30 N times the forearm-and-hand length.
    assert 5.0 < -statics.load_torque_Nm[elbow] < 15.0


def test_myoarm_with_every_coordinate_balanced_names_the_short_coordinate(arm):
    statics = musculoskeletal_statics(arm, ARM_POSTURE, loads=[LOAD])
    result = _solve(arm, statics)
    assert result.status is Status.INFEASIBLE
    short = [name for name, deficit in zip(arm.balanced, result.deficit_Nm) if deficit != 0.0]
    assert short and all(name not in ARM_COORDINATES for name in short)
    assert f"joint {short[0]!r} lacks" in result.message


def test_myoarm_largest_holdable_load_at_the_hand(arm_hand_locked):
    model = arm_hand_locked
    unloaded = musculoskeletal_statics(model, ARM_POSTURE)
    per_newton = musculoskeletal_statics(model, ARM_POSTURE, loads=[SiteLoad(HAND_SITE, (0.0, 0.0, -1.0))])
    direction = per_newton.required_torque_Nm - unloaded.required_torque_Nm  # N·m per N of load
    problem = ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=model.balanced, fmax_N=[mu.fmax_N for mu in model.muscles],
        pcsa_m2=np.ones(len(model.muscles)), objective=Objective.SUM_SQUARED_NORMALIZED_FORCE,
        bounds="physiological")
    curves = dict(active_force_N=unloaded.curves.active_force_N, passive_force_N=unloaded.curves.passive_force_N)

    def solve(load_N):
        return problem.solve(unloaded.moment_arms_m, unloaded.required_torque_Nm + load_N * direction,
                             load_torque_per_newton_Nm=direction, load_N=load_N, **curves)

    heavy = solve(5000.0)
    assert heavy.status is Status.INFEASIBLE and heavy.max_load_scale is not None
    largest = heavy.max_load_scale
    assert 30.0 < largest < 5000.0  # 30 N is held (test above)
    assert solve(0.999 * largest).success
    assert solve(1.001 * largest).status is Status.INFEASIBLE
