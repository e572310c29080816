"""3CC-r over a solved motion (limbsim.motion.motion_fatigue): against limbsim.endurance's own
functions on synthetic motions, and the properties that must hold on Arm26."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from limbsim import endurance, solve_motion
from limbsim.motion.motion_fatigue import motion_fatigue
from limbsim.motion.motion_file import read_motion
from limbsim.motion.static_optimisation import MotionSolution, SharingSettings
from limbsim.sharing import Status

ARM26 = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "arm26"
# the series restarts the stiff integrator at every frame, the hold does not: both at
# RTOL 1e-8 on compartments of order 1
SAME_INTEGRATION = 1e-6
GENERAL = endurance.THREE_COMPARTMENT_PARAMETERS["general"]


def _solution(activation: np.ndarray, *, arm_m: float = 0.05, f_max_N: float = 1000.0,
              coordinate: str = "knee_angle", dt: float = 0.5,
              status: list[Status] | None = None) -> MotionSolution:
    """A one-coordinate, one-muscle 'motion' holding ``activation`` (N,) per frame: the muscle
    of force ``f_max_N`` at activation 1 and moment arm ``arm_m`` supplies all the torque."""
    n = activation.size
    a = activation[:, None].astype(float)
    force = a * f_max_N
    zeros_nc = np.zeros((n, 1))
    return MotionSolution(
        time=np.arange(n) * dt, muscles=("m",), coordinates=(coordinate,), balanced=(coordinate,),
        coordinate_units=("rad",), activation=a, force_N=force,
        force_per_activation_N=np.full((n, 1), f_max_N), passive_force_N=np.zeros((n, 1)),
        mtu_length_m=np.full((n, 1), 0.3), mtu_velocity_m_s=np.zeros((n, 1)),
        moment_arm_m=np.full((n, 1, 1), arm_m), q=zeros_nc, qdot=zeros_nc, qddot=zeros_nc,
        id_torque=force * arm_m, reserve_torque=zeros_nc, torque_short=zeros_nc,
        residual=zeros_nc, status=tuple(status or [Status.OPTIMAL] * n), messages=("",) * n,
        objective_value=np.zeros(n), iterations=np.zeros(n, dtype=int),
        solver=("dual_newton",) * n, settings=SharingSettings())


@pytest.mark.parametrize("per", ["muscle", "joint"])
def test_a_constant_activation_is_the_3cc_of_a_constant_hold(per: str) -> None:
    # one muscle alone about the joint: its activation is also the joint's %MVC (tau / r F0)
    load, dt, n = 0.4, 0.5, 121
    fatigue = motion_fatigue(_solution(np.full(n, load), dt=dt), per=per)
    hold = endurance.simulate_task([endurance.Hold(load, dt * (n - 1))], GENERAL,
                                   sample_interval_s=dt)
    assert fatigue.regions == ("general",) and fatigue.parameters == (GENERAL,)
    np.testing.assert_allclose(fatigue.time_s, hold.time_s, atol=1e-12)
    np.testing.assert_allclose(fatigue.target_load_fraction[:, 0], load, atol=1e-12)
    np.testing.assert_allclose(fatigue.residual_capacity[:, 0], hold.residual_capacity,
                               atol=SAME_INTEGRATION)
    assert fatigue.residual_capacity[-1, 0] < 0.9  # it did fatigue: the check can fail
    assert fatigue.success


def test_the_joint_target_is_torque_over_the_largest_torque() -> None:
    # half the muscle's force needed at every frame: 50 %MVC whatever the arm and F0
    sol = _solution(np.full(5, 0.5), arm_m=0.03, f_max_N=700.0)
    fatigue = motion_fatigue(sol, per="joint")
    np.testing.assert_allclose(fatigue.target_load_fraction, 0.5, atol=1e-9)


def test_zero_activation_keeps_full_capacity() -> None:
    fatigue = motion_fatigue(_solution(np.zeros(30)))  # rests throughout: general has r = 15
    np.testing.assert_allclose(fatigue.residual_capacity, 1.0, atol=1e-12)
    assert np.isnan(fatigue.first_failure_s).all()


def test_a_region_without_r_that_rests_is_left_out_with_a_note_or_computed_with_one() -> None:
    sol = _solution(np.array([0.3, 0.0, 0.3, 0.0]), coordinate="r_shoulder_elev")
    fatigue = motion_fatigue(sol)
    assert fatigue.regions == ("shoulder",)
    assert not fatigue.computed[0] and np.isnan(fatigue.residual_capacity).all()
    assert any("rest multiplier" in note for note in fatigue.notes)
    chosen = motion_fatigue(sol, rest_multipliers={"shoulder": 15.0})
    assert chosen.computed[0] and chosen.parameters[0].rest_multiplier == 15.0
    assert np.isfinite(chosen.residual_capacity).all()


def test_an_unsolved_frame_stops_the_history_there_and_keeps_the_frames_before() -> None:
    status = [Status.OPTIMAL] * 3 + [Status.INFEASIBLE] + [Status.OPTIMAL] * 2
    activation = np.array([0.5, 0.5, 0.5, np.nan, 0.5, 0.5])
    fatigue = motion_fatigue(_solution(activation, status=status))
    assert np.isfinite(fatigue.residual_capacity[:3]).all()
    assert np.isnan(fatigue.residual_capacity[4:]).all()
    assert not fatigue.success and any("frame 3" in note for note in fatigue.notes)


def test_bad_arguments_are_named() -> None:
    sol = _solution(np.full(3, 0.2))
    with pytest.raises(ValueError, match="per must be"):
        motion_fatigue(sol, per="muscles")
    with pytest.raises(ValueError, match="Unknown region 'wrist'"):
        motion_fatigue(sol, regions={"m": "wrist"})


def test_the_dataset_is_labelled_with_its_parameters() -> None:
    fatigue = motion_fatigue(_solution(np.full(4, 0.2)), per="joint",
                             regions={"knee_angle": "knee"})  # joint_region knows no knee
    assert not any("general" in note for note in fatigue.notes)
    ds = fatigue.to_dataset()
    assert ds.residual_capacity.dims == ("time", "joint")
    assert list(ds.joint.values) == ["knee_angle"] and str(ds.region.values[0]) == "knee"
    assert float(ds.F.values[0]) == endurance.THREE_COMPARTMENT_PARAMETERS["knee"].fatigue_rate_per_s
    assert "Frey-Law" in str(ds.parameter_source.values[0])


@pytest.fixture(scope="module")
def arm26_solution() -> MotionSolution:
    if not ARM26.is_dir():
        pytest.skip(f"the Arm26 reference is not at {ARM26} (../shared beside the repository)")
    model = mujoco.MjModel.from_xml_path(str(ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"))
    motion = read_motion(ARM26 / "opensim" / "arm26_InverseKinematics.mot", model)
    return solve_motion(model, motion, like="opensim", lowpass_hz=6.0)


@pytest.mark.parametrize("per", ["muscle", "joint"])
def test_arm26_capacity_is_a_fraction_that_falls_while_the_units_fatigue(
        arm26_solution: MotionSolution, per: str) -> None:
    sol = arm26_solution
    assert sol.success.all()
    fatigue = motion_fatigue(sol, per=per)
    cap, tl = fatigue.residual_capacity, fatigue.target_load_fraction
    assert fatigue.success and np.isfinite(tl).all() and (tl >= 0).all() and (tl <= 1).all()
    assert (cap > 0).all() and (cap <= 1 + 1e-12).all()
    # min activation 0.01 (like="opensim"): no rest, so M_F only grows while F·M_A > R·M_F;
    # from rest M_A <= max TL, so M_F <= F·max(TL)·t: early on recovery cannot catch up and
    # 1 - M_F never falls faster than F·max(TL) per second
    f = np.array([p.fatigue_rate_per_s for p in fatigue.parameters])
    t = fatigue.time_s - fatigue.time_s[0]
    assert (1.0 - cap <= f * tl.max(axis=0) * t[:, None] + SAME_INTEGRATION).all()
    assert (np.diff(cap, axis=0) <= SAME_INTEGRATION).all()
    assert (cap[-1] < 1.0).all()
    # each column is limbsim.endurance's own series on that column's target
    for c in range(cap.shape[1]):
        ref = endurance.simulate_load_series(fatigue.time_s, tl[:, c], fatigue.parameters[c])
        np.testing.assert_allclose(cap[:, c], ref.residual_capacity, atol=1e-12)
    if per == "muscle":
        np.testing.assert_allclose(tl, sol.activation, atol=0)
        assert set(fatigue.regions) <= {"shoulder", "elbow"}
    else:
        assert fatigue.names == sol.balanced and fatigue.regions == ("shoulder", "elbow")


def test_per_joint_refuses_arms_and_forces_that_miss_the_torques() -> None:
    # what a joint-equality coupling looks like from the stored arrays: sum r F != tau
    sol = _solution(np.full(3, 0.2))
    coupled = dataclasses.replace(sol, id_torque=2.0 * sol.id_torque)
    with pytest.raises(ValueError, match="couples coordinates"):
        motion_fatigue(coupled, per="joint")
    assert motion_fatigue(coupled, per="muscle").success  # per muscle needs no torques
