"""Static optimisation over a motion (limbsim.motion.static_optimisation): closed forms on one hinge,
reserves, infeasible frames, force-velocity, warm against cold starts, and Arm26 against OpenSim."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim.motion import (CoordinateKind, Kinematics, MotionSolution, compute_kinematics,
                            read_motion, read_sto, solve_motion)
from limbsim.motion.muscle_velocity import (MujocoMuscleParameters, active_force_N,
                                            force_velocity, passive_force_N)
from limbsim.sharing import Status

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
ARM26 = SHARED / "reference" / "arm26"

G = 9.81  # m/s², MuJoCo's default
MASS, ARM, IYY = 2.0, 0.3, 0.01  # kg, m (centre of mass beside the hinge), kg m² about the COM
R = 0.03  # m, each muscle's constant moment arm (a fixed tendon: L = -R q)
F0 = 400.0  # N
LENGTHRANGE = (-0.06, 0.03)  # m, the tendons' lengths over q in [-1, 2] rad
SOLVED = 1e-9  # relative: the dual Newton stops at 1e-11 of the torque scale; the closed forms
#                agree to round-off, so 1e-9 leaves room and still catches any wrong term


def _hinge(n_flexors: int = 1, *, extensor: bool = False, f0: float = F0) -> mujoco.MjModel:
    """One hinge about y with a point-like mass ARM beside it (lifted by positive q) and
    ``n_flexors`` equal flexors (moment arm +R), optionally one extensor (-R)."""
    tendons, muscles = [], []
    for i in range(n_flexors):
        tendons.append(f'<fixed name="t{i}"><joint joint="elbow" coef="{-R}"/></fixed>')
        muscles.append(f'<muscle name="flexor{i}" tendon="t{i}" force="{f0}" '
                       f'lengthrange="{LENGTHRANGE[0]} {LENGTHRANGE[1]}"/>')
    if extensor:
        tendons.append(f'<fixed name="te"><joint joint="elbow" coef="{R}"/></fixed>')
        muscles.append(f'<muscle name="extensor" tendon="te" force="{f0}" '
                       f'lengthrange="{-LENGTHRANGE[1]} {-LENGTHRANGE[0]}"/>')
    xml = f"""
    <mujoco>
      <compiler angle="radian"/>
      <worldbody>
        <body name="forearm">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-1 2"/>
          <inertial pos="-{ARM} 0 0" mass="{MASS}" diaginertia="0.01 {IYY} 0.01"/>
          <site name="hand" pos="-{ARM} 0 0"/>
        </body>
      </worldbody>
      <tendon>{''.join(tendons)}</tendon>
      <actuator>{''.join(muscles)}</actuator>
    </mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _swing(t: np.ndarray, amplitude: float = 0.6, omega: float = 2.0):
    """q = 0.5 + amplitude sin(omega t): rad, rad/s, rad/s²."""
    return (0.5 + amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t),
            -amplitude * omega ** 2 * np.sin(omega * t))


def _kinematics(t: np.ndarray, q, qd, qdd) -> Kinematics:
    column = lambda x: np.asarray(x, float).reshape(-1, 1)  # noqa: E731
    return Kinematics(time=t, coordinates=("elbow",), kinds=(CoordinateKind.ROTATIONAL,),
                      q=column(q), qdot=column(qd), qddot=column(qdd), lowpass_hz=None)


def _torque(q, qdd) -> np.ndarray:
    """Closed form: what lifts the mass, (Iyy + m l²) q̈ + m g l cos q (positive q lifts it)."""
    return (IYY + MASS * ARM ** 2) * qdd + MASS * G * ARM * np.cos(q)


def _gain(model: mujoco.MjModel, actuator: int, length: float, velocity: float) -> float:
    """MuJoCo's own force per activation, F0 FL FV (independent of limbsim's numpy curves)."""
    return -mujoco.mju_muscleGain(length, velocity, model.actuator_lengthrange[actuator],
                                  model.actuator_acc0[actuator], model.actuator_gainprm[actuator, :9])


def _bias(model: mujoco.MjModel, actuator: int, length: float) -> float:
    return -mujoco.mju_muscleBias(length, model.actuator_lengthrange[actuator],
                                  model.actuator_acc0[actuator], model.actuator_biasprm[actuator, :9])


T = np.linspace(0.0, 3.0, 61)


def test_one_muscle_activation_is_torque_over_moment_arm_times_force_per_activation() -> None:
    model = _hinge()
    q, qd, qdd = _swing(T)
    sol = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim")
    assert isinstance(sol, MotionSolution) and sol.success.all()
    tau = _torque(q, qdd)
    np.testing.assert_allclose(sol.id_torque[:, 0], tau, rtol=1e-9)
    fa = np.array([_gain(model, 0, -R * qi, -R * vi) for qi, vi in zip(q, qd)])
    np.testing.assert_allclose(sol.mtu_length_m[:, 0], -R * q, rtol=1e-12)
    np.testing.assert_allclose(sol.mtu_velocity_m_s[:, 0], -R * qd, rtol=1e-12)
    np.testing.assert_allclose(sol.moment_arm_m[:, 0, 0], R, rtol=1e-12)
    np.testing.assert_allclose(sol.force_per_activation_N[:, 0], fa, rtol=1e-12)
    expected = tau / (R * fa)
    assert 0.01 < expected.min() and expected.max() < 1.0  # inside the bounds: no clipping
    np.testing.assert_allclose(sol.activation[:, 0], expected, rtol=SOLVED)
    np.testing.assert_allclose(sol.force_N[:, 0], tau / R, rtol=SOLVED)
    np.testing.assert_allclose(sol.objective_value, expected ** 2, rtol=2 * SOLVED)
    assert np.abs(sol.residual).max() < 1e-8


def test_a_weight_in_the_hand_adds_its_torque_to_what_the_flexor_lifts() -> None:
    """5 N downward at the hand site, ARM beside the hinge: 5 ARM cos q more to lift."""
    from limbsim.motion import ExternalLoad
    model = _hinge()
    q, qd, qdd = _swing(T)
    weight = ExternalLoad(force_N=[0.0, 0.0, -5.0], site="hand")
    sol = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim", loads=[weight])
    assert sol.success.all()
    tau = _torque(q, qdd) + 5.0 * ARM * np.cos(q)
    np.testing.assert_allclose(sol.id_torque[:, 0], tau, rtol=1e-9)
    np.testing.assert_allclose(sol.force_N[:, 0], tau / R, rtol=SOLVED)


def test_two_equal_muscles_share_equally_and_the_antagonist_stays_at_its_floor() -> None:
    model = _hinge(2, extensor=True)
    q, qd, qdd = _swing(T)
    sol = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim")
    assert sol.success.all()
    a0, a1 = sol.activation[:, sol.muscle("flexor0")], sol.activation[:, sol.muscle("flexor1")]
    np.testing.assert_allclose(a0, a1, rtol=SOLVED)
    ext = sol.muscle("extensor")
    np.testing.assert_allclose(sol.activation[:, ext], 0.01, rtol=SOLVED)  # OpenSim's floor
    fa = sol.force_per_activation_N
    # the flexors supply tau plus what the extensor's 0.01 costs
    need = _torque(q, qdd) + R * 0.01 * fa[:, ext]
    np.testing.assert_allclose(a0, need / (2 * R * fa[:, 0]), rtol=SOLVED)


def test_the_default_keeps_the_passive_force_in_the_muscles_force() -> None:
    model = _hinge()
    # q around -0.9: the tendon is long (L = 0.027 m, normalized length above 1): passive force
    t = np.linspace(0.0, 1.0, 21)
    q, qd, qdd = _swing(t, amplitude=0.05, omega=1.0)
    q = q - 1.4
    kin = _kinematics(t, q, qd, qdd)
    default = solve_motion(model, kin)
    opensim = solve_motion(model, kin, like="opensim")
    passive = np.array([_bias(model, 0, -R * qi) for qi in q])
    assert passive.min() > 1.0  # N: the case tests something
    np.testing.assert_allclose(default.passive_force_N[:, 0], passive, rtol=1e-12)
    assert np.all(opensim.passive_force_N == 0.0)
    fa = default.force_per_activation_N[:, 0]
    tau = _torque(q, qdd)
    np.testing.assert_allclose(default.activation[:, 0], (tau / R - passive) / fa, rtol=SOLVED)
    np.testing.assert_allclose(opensim.activation[:, 0], tau / R / fa, rtol=SOLVED)
    np.testing.assert_allclose(default.force_N[:, 0], tau / R, rtol=SOLVED)


def test_force_velocity_lowers_the_force_per_activation_in_shortening() -> None:
    model = _hinge()
    q, qd, qdd = _swing(T)
    kin = _kinematics(T, q, qd, qdd)
    with_fv = solve_motion(model, kin, like="opensim")
    without = solve_motion(model, kin, like="opensim", force_velocity=False)
    shortening = with_fv.mtu_velocity_m_s[:, 0] < -1e-6  # qdot > 0 shortens the flexor
    lengthening = with_fv.mtu_velocity_m_s[:, 0] > 1e-6
    assert shortening.sum() > 10 and lengthening.sum() > 10
    ratio = with_fv.force_per_activation_N[:, 0] / without.force_per_activation_N[:, 0]
    assert np.all(ratio[shortening] < 1.0) and np.all(ratio[lengthening] > 1.0)
    a_fv, a_0 = with_fv.activation[:, 0], without.activation[:, 0]
    assert np.all(a_fv[shortening] > a_0[shortening])  # a slower muscle needs more activation
    np.testing.assert_allclose(a_fv * ratio, a_0, rtol=SOLVED)


def test_mujocos_force_velocity_curve_in_numpy_equals_mujocos_own() -> None:
    model = _hinge(extensor=True)
    rng = np.random.default_rng(1)
    params = MujocoMuscleParameters(model, range(model.nu))
    lr = model.actuator_lengthrange
    lengths = lr[:, 0] + (lr[:, 1] - lr[:, 0]) * rng.uniform(-0.5, 1.5, (400, model.nu))
    velocities = rng.uniform(-1.5, 1.5, (400, model.nu))
    active = active_force_N(params, lengths, velocities)
    passive = passive_force_N(params, lengths)
    for i in range(400):
        for k in range(model.nu):
            assert active[i, k] == pytest.approx(_gain(model, k, lengths[i, k], velocities[i, k]),
                                                 rel=1e-12, abs=1e-9)
            assert passive[i, k] == pytest.approx(_bias(model, k, lengths[i, k]), rel=1e-12, abs=1e-9)
    assert force_velocity(params, np.zeros((1, model.nu))) == pytest.approx(1.0)


def _overloaded() -> tuple[mujoco.MjModel, Kinematics, np.ndarray]:
    """One weak flexor (F0 = 60 N): it cannot lift the mass near q = 0.5 (cos q large)."""
    model = _hinge(f0=60.0)
    t = np.linspace(0.0, 3.0, 31)
    q, qd, qdd = _swing(t, amplitude=1.2, omega=1.0)
    return model, _kinematics(t, q, qd, qdd), _torque(q, qdd)


def test_without_reserves_a_frame_the_muscles_cannot_hold_is_infeasible_and_the_others_solve() -> None:
    model, kin, tau = _overloaded()
    sol = solve_motion(model, kin, like="opensim")
    capacity = R * sol.force_per_activation_N[:, 0]  # a = 1
    floor = 0.01 * capacity  # a = 0.01: the least a lone flexor can pull (it cannot push)
    over, under = tau > capacity, tau < floor
    assert over.sum() > 3 and under.sum() > 3 and (~over & ~under).sum() > 3
    status = np.array([s.value for s in sol.status])
    assert np.all(status[over | under] == Status.INFEASIBLE.value)
    assert np.all(status[~over & ~under] == Status.OPTIMAL.value)
    short = tau - np.clip(tau, floor, capacity)  # + lacks flexion, - has too much
    np.testing.assert_allclose(sol.torque_short[:, 0], short, rtol=1e-6, atol=1e-9)
    assert np.isnan(sol.activation[over | under]).all()
    fine = ~over & ~under
    np.testing.assert_allclose(sol.activation[fine, 0], (tau / capacity)[fine], rtol=SOLVED)
    first = int(np.flatnonzero(over)[0])
    assert "elbow +" in sol.messages[first] and "N·m" in sol.messages[first]
    assert "reserves=" in sol.messages[first]


def test_reserves_take_up_exactly_the_deficit_when_expensive_and_share_like_opensim() -> None:
    model, kin, tau = _overloaded()
    # an expensive reserve (optimal force 0.01 N m: u = 100 per N m) supplies only what the
    # muscle cannot: where a would exceed 1 it stays at 1 and the reserve gives tau - capacity
    strong = solve_motion(model, kin, like="opensim", reserves={"elbow": 0.01})
    assert strong.success.all()
    capacity = R * strong.force_per_activation_N[:, 0]
    over = tau > capacity
    np.testing.assert_allclose(strong.activation[over, 0], 1.0, rtol=1e-12)
    np.testing.assert_allclose(strong.reserve_torque[over, 0], (tau - capacity)[over], rtol=1e-9)
    # a cheap reserve shares by OpenSim's objective a² + u²  s.t.  r Fa a + R u = tau:
    # a = r Fa tau / ((r Fa)² + R²), u = R tau / ((r Fa)² + R²) while a < 1
    optimal = 2.0
    cheap = solve_motion(model, kin, like="opensim", reserves={"elbow": optimal})
    k = R * cheap.force_per_activation_N[:, 0]
    a = k * tau / (k ** 2 + optimal ** 2)
    inside = (a < 1.0) & (a > 0.01)
    assert inside.sum() > 10
    np.testing.assert_allclose(cheap.activation[inside, 0], a[inside], rtol=SOLVED)
    np.testing.assert_allclose(cheap.reserve_torque[inside, 0],
                               (optimal ** 2 * tau / (k ** 2 + optimal ** 2))[inside], rtol=SOLVED)
    u = cheap.reserve_torque[:, 0] / optimal
    np.testing.assert_allclose(cheap.objective_value, cheap.activation[:, 0] ** 2 + u ** 2,
                               rtol=1e-9)


@pytest.mark.parametrize("objective", ["sum_activation_power", "F01", "F02", "F03"])
def test_warm_starts_give_the_cold_starts_answer(objective: str) -> None:
    model = _hinge(2, extensor=True)
    q, qd, qdd = _swing(T)
    kin = _kinematics(T, q, qd, qdd)
    warm = solve_motion(model, kin, objective=objective, reserves={"elbow": 1.0})
    cold = solve_motion(model, kin, objective=objective, reserves={"elbow": 1.0},
                        warm_start=False)
    assert warm.success.all() and cold.success.all()
    np.testing.assert_allclose(warm.force_N, cold.force_N, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(warm.reserve_torque, cold.reserve_torque, atol=1e-9)
    assert warm.iterations.sum() <= cold.iterations.sum()  # one hinge: both take a step a frame


def test_an_exponent_other_than_two_matches_its_closed_form() -> None:
    # two equal flexors and nothing else: equal shares whatever p; p = 3 with a reserve:
    # stationarity 3 a² / (r Fa) = 3 u² / R at equilibrium  ->  u = a sqrt(R / (r Fa))
    model = _hinge()
    q, qd, qdd = _swing(T)
    sol = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim", activation_exponent=3.0,
                       reserves={"elbow": 1.0})
    assert sol.success.all()
    k = R * sol.force_per_activation_N[:, 0]
    a, u = sol.activation[:, 0], sol.reserve_torque[:, 0] / 1.0
    np.testing.assert_allclose(u, a * np.sqrt(1.0 / k), rtol=1e-7)
    np.testing.assert_allclose(k * a + u, _torque(q, qdd), rtol=1e-9)


@pytest.mark.parametrize("p", [2.0, 3.0, 1.5])
def test_the_cvxpy_fallback_finds_the_dual_newtons_optimum(p: float) -> None:
    """A frame the dual Newton does not solve goes to cvxpy: both solve the same problem."""
    from limbsim.motion.frame_sharing import CONVERGED, solve_frames
    from limbsim.motion.static_optimisation import _cvxpy_frame
    rng = np.random.default_rng(7)
    at = rng.normal(size=(2, 7)) * 20.0
    at[:, -1] = [3.0, 0.0]  # a reserve on the first coordinate: unbounded
    tau = np.array([4.0, -2.5])
    lo = np.r_[np.full(6, 0.01), -np.inf]
    hi = np.r_[np.ones(6), np.inf]
    c = np.r_[rng.uniform(0.5, 2.0, 6), 1.0]
    y, _, _, outcome = solve_frames(at[None], tau[None], lo[None], hi[None], c, p, False)
    assert outcome[0] == CONVERGED
    z, code, message = _cvxpy_frame(at, tau, lo, hi, c, p)
    assert code == 0 and message == ""
    cost = lambda v: float(np.sum(c * np.abs(v) ** p))  # noqa: E731
    # Clarabel stops at 1e-8 gaps: the objectives agree to ~1e-10 (measured 1.5e-10 at p = 1.5,
    # where the optimum is flat: y then agree to only 3e-6)
    assert cost(z) == pytest.approx(cost(y[0]), rel=1e-8)
    np.testing.assert_allclose(z, y[0], atol=1e-5)
    np.testing.assert_allclose(at @ z, tau, atol=1e-8)


def test_min_max_objective_and_the_posture_objectives_solve() -> None:
    model = _hinge(2, extensor=True)
    q, qd, qdd = _swing(T)
    kin = _kinematics(T, q, qd, qdd)
    sol = solve_motion(model, kin, objective="min_max_normalized_force")
    assert sol.success.all()
    np.testing.assert_allclose(sol.residual[:, 0], 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="Reserves with the min-max objective"):
        solve_motion(model, kin, objective="min_max_normalized_force", reserves={"elbow": 1.0})


def test_bad_settings_are_refused_with_what_to_do() -> None:
    model = _hinge()
    q, qd, qdd = _swing(T)
    kin = _kinematics(T, q, qd, qdd)
    with pytest.raises(ValueError, match="Unknown preset like='anybody'"):
        solve_motion(model, kin, like="anybody")
    with pytest.raises(ValueError, match="activation_exponent 1.0 must be a number > 1"):
        solve_motion(model, kin, activation_exponent=1.0)
    with pytest.raises(ValueError, match="Reserve on 'elbw'.*nearest|Reserve on 'elbw'"):
        solve_motion(model, kin, reserves={"elbw": 1.0})
    with pytest.raises(ValueError, match="optimal force -1.0 must be a positive"):
        solve_motion(model, kin, reserves={"elbow": -1.0})
    with pytest.raises(ValueError, match="pass lowpass_hz and rate_hz to compute_kinematics"):
        solve_motion(model, kin, lowpass_hz=6.0)


def test_the_dataset_is_labelled_with_units() -> None:
    pytest.importorskip("xarray")
    model = _hinge(2, extensor=True)
    q, qd, qdd = _swing(T)
    sol = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim", reserves={"elbow": 1.0})
    ds = sol.to_dataset()
    assert ds["activation"].dims == ("time", "muscle")
    assert list(ds["muscle"].values) == ["flexor0", "flexor1", "extensor"]
    assert ds["id_torque"].dims == ("time", "coordinate") and ds["id_torque"].attrs["units"] == "N m"
    for name in ("activation", "force", "force_per_activation", "mtu_length", "mtu_velocity",
                 "q", "qdot", "qddot", "id_torque", "reserve_torque"):
        assert "units" in ds[name].attrs, name
    np.testing.assert_array_equal(ds["activation"].sel(muscle="extensor").values,
                                  sol.activation[:, 2])
    assert ds.attrs["like"] == "opensim" and ds["status"].values[0] == "optimal"
    assert float(ds["reserve_optimal_force"].sel(coordinate="elbow")) == 1.0


def test_the_inverse_without_a_copy_equals_mj_inverse_with_constraints_disabled() -> None:
    """compute_inverse_dynamics runs mj_inverse's stages on the model itself (a copy of a model
    with meshes costs milliseconds): equal to mj_inverse on a copy with DISABLED set, including
    outside the joint's range and with a muscle's tendon, where constraints would act."""
    import copy

    from limbsim.motion.inverse_dynamics import DISABLED, _inverse_without_constraints
    model = _hinge(2, extensor=True)
    model.dof_damping[:] = 0.3
    disabled = copy.deepcopy(model)
    disabled.opt.disableflags |= int(DISABLED)
    disabled.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    d, d2 = mujoco.MjData(model), mujoco.MjData(disabled)
    out = np.zeros(model.nv)
    rng = np.random.default_rng(3)
    for q, v, a in rng.normal(scale=2.0, size=(20, 3, model.nv)):
        for data in (d, d2):
            data.qpos[:], data.qvel[:], data.qacc[:] = q, v, a
        mujoco.mj_inverse(disabled, d2)
        _inverse_without_constraints(model, d, out)
        np.testing.assert_allclose(out, d2.qfrc_inverse, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(d.actuator_velocity, d2.actuator_velocity)
        np.testing.assert_array_equal(d.actuator_length, d2.actuator_length)


COUPLING = 0.5  # the follower turns half as far as its leader


def test_a_joint_equality_follower_folds_onto_its_leader() -> None:
    """A muscle crossing a leader and its follower (q_f = COUPLING q_l): the muscles balance the
    leader only, with the moment arm and the torque through the chain rule, r_l + c r_f and
    tau_l + c tau_f, as the inverse dynamics' docstring says."""
    xml = f"""
    <mujoco>
      <compiler angle="radian"/>
      <worldbody>
        <body name="upper">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-1 2"/>
          <inertial pos="-{ARM} 0 0" mass="{MASS}" diaginertia="0.01 {IYY} 0.01"/>
          <body name="lower" pos="-{ARM} 0 0">
            <joint name="wrist" type="hinge" axis="0 1 0" range="-1 2"/>
            <inertial pos="-0.1 0 0" mass="0.5" diaginertia="0.001 0.002 0.001"/>
          </body>
        </body>
      </worldbody>
      <equality><joint joint1="wrist" joint2="elbow" polycoef="0 {COUPLING} 0 0 0"/></equality>
      <tendon><fixed name="t"><joint joint="elbow" coef="{-R}"/><joint joint="wrist" coef="{-R}"/></fixed></tendon>
      <actuator><muscle name="flexor" tendon="t" force="{F0}" lengthrange="-0.09 0.045"/></actuator>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    q, qd, qdd = _swing(T, amplitude=0.4)
    sol = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim")
    assert sol.balanced == ("elbow",) and sol.success.all()
    e, w = sol.coordinate("elbow"), sol.coordinate("wrist")
    np.testing.assert_allclose(sol.q[:, w], COUPLING * q, rtol=1e-12)
    arm = sol.moment_arm_m[:, e, 0] + COUPLING * sol.moment_arm_m[:, w, 0]
    np.testing.assert_allclose(arm, R * (1 + COUPLING), rtol=1e-12)
    tau = sol.id_torque[:, e] + COUPLING * sol.id_torque[:, w]
    expected = tau / (arm * sol.force_per_activation_N[:, 0])
    np.testing.assert_allclose(sol.activation[:, 0], expected, rtol=SOLVED)
    with pytest.raises(ValueError, match="'wrist' is driven by a joint equality"):
        solve_motion(model, _kinematics(T, q, qd, qdd), balanced=["wrist"])


def test_the_model_may_be_an_mjcf_path_or_a_musculoskeletal_model(tmp_path: Path) -> None:
    model = _hinge(2, extensor=True)
    path = tmp_path / "hinge.xml"
    mujoco.mj_saveLastXML(str(path), model)
    q, qd, qdd = _swing(T)
    kin = _kinematics(T, q, qd, qdd)
    direct = solve_motion(model, kin, like="opensim")
    for source in (str(path), limbsim.load_musculoskeletal(str(path))):
        other = solve_motion(source, kin, like="opensim")
        np.testing.assert_allclose(other.activation, direct.activation, rtol=1e-9)
        assert other.muscles == direct.muscles


def test_the_numpy_path_without_numba_gives_the_same_answer(tmp_path: Path) -> None:
    """LIMBSIM_NUMBA=0 runs frame_sharing's loops as Python: same frames, same answer."""
    import subprocess
    import sys

    script = (
        "import numpy as np, sys; sys.path.insert(0, 'tests');"
        "import test_motion_static_optimisation as t;"
        "from limbsim.motion import frame_sharing as fs;"
        "assert not hasattr(fs.solve_frames, 'py_func'), 'numba is in use';"
        "m = t._hinge(2, extensor=True); q, qd, qdd = t._swing(t.T);"
        "s = t.solve_motion(m, t._kinematics(t.T, q, qd, qdd), like='opensim', reserves={'elbow': 1.0});"
        "np.save(sys.argv[1], s.activation)")
    out = tmp_path / "activation.npy"
    env = {**__import__("os").environ, "LIMBSIM_NUMBA": "0"}
    subprocess.run([sys.executable, "-c", script, str(out)], check=True, env=env,
                   cwd=Path(__file__).resolve().parents[1], timeout=300)
    python = np.load(out)
    model = _hinge(2, extensor=True)
    q, qd, qdd = _swing(T)
    compiled = solve_motion(model, _kinematics(T, q, qd, qdd), like="opensim",
                            reserves={"elbow": 1.0})
    np.testing.assert_allclose(python, compiled.activation, rtol=1e-9)


@pytest.mark.parametrize("objective", ["sum_activation_power", "F02"])
def test_the_paper_arm_held_still_gives_the_posture_solvers_forces(objective: str) -> None:
    """A motion that stands still at a posture is a posture: with the paper's curves (F_v = 1)
    and its followers (the wrist's bisector, midcarpal and FPL slide folded onto the wrist),
    solve_motion gives limbsim.PostureSolver's forces (measured: 2e-11 N, 2e-8 N for F02)."""
    from limbsim.motion import make_motion
    arm = limbsim.load_model()
    posture = [0.3, 1.2, 0.3]
    t = np.linspace(0.0, 1.0, 11)
    motion = make_motion(arm.mj_model, t, np.tile(posture, (t.size, 1)), arm.joint_names)
    sol = solve_motion(arm, motion, objective=objective)
    assert sol.settings.curves == "paper" and not sol.settings.force_velocity
    assert sol.balanced == arm.default_balanced and sol.success.all()
    reference = limbsim.PostureSolver(arm, objective=objective, bounds="physiological").solve(
        posture, [])
    assert reference.success
    expected = np.array([reference.forces_by_name()[n] for n in sol.muscles])
    np.testing.assert_allclose(sol.force_N, np.tile(expected, (t.size, 1)), rtol=1e-6, atol=1e-6)


def test_the_paper_curves_have_no_force_velocity() -> None:
    from limbsim.motion import make_motion
    from limbsim.models.paper_arm.curves import muscle_curve_set
    arm = limbsim.load_model()
    t = np.linspace(0.0, 1.0, 21)
    q = np.stack([np.full(t.size, 0.2), 0.6 + 0.8 * t, np.zeros(t.size)], axis=1)
    motion = make_motion(arm.mj_model, t, q, arm.joint_names)
    sol = solve_motion(arm, motion)
    assert np.abs(sol.mtu_velocity_m_s).max() > 0.01  # m/s: the muscles do move
    _, active, passive, _ = muscle_curve_set("paper", arm).at(sol.mtu_length_m)
    np.testing.assert_allclose(sol.force_per_activation_N, active, rtol=1e-12)
    np.testing.assert_allclose(sol.passive_force_N, passive, rtol=1e-12)
    with pytest.raises(ValueError, match="'paper' curves have no force-velocity"):
        solve_motion(arm, motion, force_velocity=True)
    with pytest.raises(ValueError, match="belong to the paper arm"):
        solve_motion(arm.mj_model, motion, curves="paper")
    mujoco_curves = solve_motion(arm, motion, curves="mujoco")
    assert mujoco_curves.settings.force_velocity and mujoco_curves.settings.curves == "mujoco"


def test_the_quintic_spline_takes_any_number_of_columns() -> None:
    """natural_quintic_spline gave its end conditions as scalars: three or more columns failed
    (scipy could not reshape them), so no motion of three coordinates could be differentiated."""
    from limbsim.motion import natural_quintic_spline
    t = np.linspace(0.0, 1.0, 25)
    y = np.stack([np.sin(t), np.cos(2 * t), t ** 3, np.exp(t)], axis=1)
    together = natural_quintic_spline(t, y)
    for c in range(y.shape[1]):
        alone = natural_quintic_spline(t, y[:, c])
        for nu in (0, 1, 2, 3):
            np.testing.assert_allclose(together(t, nu)[:, c], alone(t, nu), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(together(t), y, rtol=1e-12, atol=1e-12)


def test_the_top_level_package_exports_solve_motion() -> None:
    assert limbsim.solve_motion is solve_motion and "solve_motion" in limbsim.__all__


# --- Arm26 against OpenSim's StaticOptimization -------------------------------------------------

def _arm26() -> mujoco.MjModel:
    if not ARM26.is_dir():
        pytest.skip(f"the Arm26 reference is not at {ARM26} (../shared beside the repository)")
    return mujoco.MjModel.from_xml_path(str(ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"))


def _reference(kind: str):
    return read_sto(ARM26 / "opensim" / "OutputReference" / "StaticOptimization"
                    / "PhysiologicalResults" / f"arm26_StaticOptimization_{kind}.sto")


# Per-muscle tolerances on the activation (RMS, max over the 121 frames), from the measurement in
# docs/motion.md (as converted, a >= 0 as the reference's OpenSim had it): RMS 1e-4 .. 0.013,
# max 1.3e-3 .. 0.039. The causes are the converter's muscles, not the solve (measured there with
# OpenSim 4.6): its force per activation (-18 % .. +29 % from OpenSim's) and BIClong's path
# (shoulder moment arm 1.66 mm short); with OpenSim's own force per activation and moment arms
# limbsim's optimum is within 0.0044 of OpenSim 4.6's (its optimizer tolerance). Each bound is
# the measured value plus a third.
ARM26_RMS = {"TRIlong": 2e-4, "TRIlat": 0.012, "TRImed": 0.018, "BIClong": 0.014,
             "BICshort": 0.002, "BRA": 0.002}
ARM26_MAX = {"TRIlong": 2e-3, "TRIlat": 0.032, "TRImed": 0.052, "BIClong": 0.043,
             "BICshort": 0.006, "BRA": 0.007}


def test_arm26_like_opensim_against_opensims_activations() -> None:
    model = _arm26()
    reference = _reference("activation")
    motion = read_motion(ARM26 / "opensim" / "arm26_InverseKinematics.mot", model)
    # the reference's OpenSim had no 0.01 floor on activation (4.6 has): the reference's
    # TRIlong sits at 2e-5
    sol = solve_motion(model, motion, lowpass_hz=6.0, like="opensim", min_activation=0.0)
    assert sol.success.all() and sol.n_frames == reference.data.shape[0]
    for i, name in enumerate(reference.labels[1:]):
        d = sol.activation[:, sol.muscle(name)] - reference.data[:, i + 1]
        rms, worst = math.sqrt(np.mean(d ** 2)), np.abs(d).max()
        assert rms < ARM26_RMS[name] and worst < ARM26_MAX[name], (name, rms, worst)
    # with OpenSim 4.6's floor every activation is at least 0.01 and the rest barely moves
    floor = solve_motion(model, motion, lowpass_hz=6.0, like="opensim")
    assert floor.success.all() and floor.activation.min() >= 0.01 - 1e-12
    assert np.abs(floor.activation - sol.activation).max() < 0.1


def test_arm26_warm_start_gives_the_cold_starts_answer() -> None:
    model = _arm26()
    motion = read_motion(ARM26 / "opensim" / "arm26_InverseKinematics.mot", model)
    kin = compute_kinematics(motion, lowpass_hz=6.0)
    warm = solve_motion(model, kin, like="opensim")
    cold = solve_motion(model, kin, like="opensim", warm_start=False)
    np.testing.assert_allclose(warm.activation, cold.activation, atol=1e-10)
    assert warm.iterations.sum() < cold.iterations.sum()
