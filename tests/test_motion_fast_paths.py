"""The lean paths of static optimisation over a motion equal the plain ones they replace.

``limbsim.motion.inverse_dynamics.motion_pass`` (one MuJoCo pass per frame with bound arrays and
whole-row copies, a reused MjData) against a plain loop of ``mj_inverse`` on a model copy with
constraints disabled; the low-pass's one-call state against ``scipy.signal.lfiltic`` per column.
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.signal import butter, lfilter, lfiltic

from limbsim.motion import (CoordinateKind, Kinematics, butterworth_lowpass, compute_kinematics,
                            read_motion, solve_motion)
from limbsim.motion.inverse_dynamics import DISABLED, motion_pass

ARM26 = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "arm26"
ROUND_OFF = 1e-12  # relative: the same MuJoCo stages in the same order; only the copies differ

# a motor first, then two muscles: the muscles are not every actuator (the gather path)
MOTOR_AND_MUSCLES = """
<mujoco>
  <worldbody>
    <body name="upper">
      <joint name="shoulder" type="hinge" axis="0 1 0" range="-2 2" damping="0.2"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1.5"/>
      <site name="s0" pos="0.05 0 0.03"/>
      <body name="lower" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 1 0" range="-0.5 2.5"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" mass="1.0"/>
        <site name="s1" pos="0.04 0 0.02"/>
        <site name="s2" pos="0.04 0 -0.02"/>
      </body>
    </body>
    <site name="w0" pos="0 0 0.05"/>
    <site name="w1" pos="0 0 -0.05"/>
  </worldbody>
  <tendon>
    <spatial name="flexor"><site site="w0"/><site site="s0"/><site site="s1"/></spatial>
    <spatial name="extensor"><site site="w1"/><site site="s2"/></spatial>
  </tendon>
  <actuator>
    <motor name="motor" joint="shoulder"/>
    <muscle name="flexor" tendon="flexor" force="300"/>
    <muscle name="extensor" tendon="extensor" force="300"/>
  </actuator>
</mujoco>
"""


def _plain(model: mujoco.MjModel, kin: Kinematics, actuators: np.ndarray):
    """A plain reference: mj_inverse on a copy with DISABLED set, per-frame gathers."""
    m = copy.deepcopy(model)
    m.opt.disableflags |= int(DISABLED)
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    d = mujoco.MjData(m)
    n, k = kin.n_frames, actuators.size
    tau, lengths, velocities = np.empty((n, m.nv)), np.empty((n, k)), np.empty((n, k))
    arms = np.empty((n, m.nv, k))
    moment = np.zeros((m.nu, m.nv))
    for f in range(n):
        d.qpos[:], d.qvel[:], d.qacc[:] = kin.q[f], kin.qdot[f], kin.qddot[f]
        mujoco.mj_inverse(m, d)
        tau[f] = d.qfrc_inverse
        lengths[f] = d.actuator_length[actuators]
        velocities[f] = d.actuator_velocity[actuators]
        mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr,
                                d.moment_colind)
        arms[f] = -moment[actuators].T
    return tau, lengths, velocities, arms


def _check(model: mujoco.MjModel, kin: Kinematics, actuators: np.ndarray) -> None:
    lean = motion_pass(model, kin, actuators=actuators)
    tau, lengths, velocities, arms = _plain(model, kin, actuators)
    scale = 1.0 + np.abs(tau).max()
    np.testing.assert_allclose(lean.inverse.tau, tau, rtol=0, atol=ROUND_OFF * scale)
    np.testing.assert_allclose(lean.lengths_m, lengths, rtol=ROUND_OFF, atol=0)
    np.testing.assert_allclose(lean.velocities_m_s, velocities, rtol=ROUND_OFF, atol=1e-15)
    np.testing.assert_allclose(lean.moment_arms_m, arms, rtol=ROUND_OFF, atol=1e-15)
    again = motion_pass(model, kin, actuators=actuators)  # the reused MjData leaves no trace
    np.testing.assert_array_equal(again.inverse.tau, lean.inverse.tau)
    np.testing.assert_array_equal(again.moment_arms_m, lean.moment_arms_m)


def test_the_lean_pass_equals_a_plain_mj_inverse_loop_when_some_actuators_are_not_muscles() -> None:
    model = mujoco.MjModel.from_xml_string(MOTOR_AND_MUSCLES)
    mujoco.mj_setLengthRange(model, mujoco.MjData(model), 1, mujoco.MjLROpt())
    mujoco.mj_setLengthRange(model, mujoco.MjData(model), 2, mujoco.MjLROpt())
    t = np.linspace(0.0, 2.0, 41)
    q = np.c_[0.3 * np.sin(2 * t), 1.0 + 0.8 * np.sin(3 * t)]
    qd = np.c_[0.6 * np.cos(2 * t), 2.4 * np.cos(3 * t)]
    qdd = np.c_[-1.2 * np.sin(2 * t), -7.2 * np.sin(3 * t)]
    rot = CoordinateKind.ROTATIONAL
    kin = Kinematics(time=t, coordinates=("shoulder", "elbow"), kinds=(rot, rot), q=q, qdot=qd,
                     qddot=qdd, lowpass_hz=None)
    _check(model, kin, np.array([1, 2]))  # a gather: the motor is actuator 0
    sol = solve_motion(model, kin)  # the muscles found by their gain, balanced at both joints
    assert sol.muscles == ("flexor", "extensor")


def _arm26_kinematics():
    if not ARM26.is_dir():
        pytest.skip(f"the Arm26 reference is not at {ARM26} (../shared beside the repository)")
    model = mujoco.MjModel.from_xml_path(str(ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"))
    motion = read_motion(ARM26 / "opensim" / "arm26_InverseKinematics.mot", model)
    return model, motion, compute_kinematics(motion, lowpass_hz=6.0)


def test_the_lean_pass_equals_a_plain_mj_inverse_loop_on_arm26() -> None:
    model, _, kin = _arm26_kinematics()
    _check(model, kin, np.arange(model.nu))  # every actuator a muscle: whole-row copies


def test_the_low_pass_state_in_one_call_equals_lfiltic_per_column() -> None:
    """OpenSim's start (three samples copied, lfiltic's state from them), per column, forward
    then backward: the plain form the module used to run."""
    rng = np.random.default_rng(7)
    x = rng.normal(size=(150, 4)).cumsum(axis=0)
    step, cutoff = 1 / 120, 6.0
    b, a = butter(3, cutoff / (0.5 / step))

    def one_pass(signal):
        y = np.empty_like(signal)
        y[:3] = signal[:3]
        for c in range(signal.shape[1]):
            zi = lfiltic(b, a, y[2::-1, c], signal[2::-1, c])
            y[3:, c], _ = lfilter(b, a, signal[3:, c], zi=zi)
        return y

    plain = one_pass(one_pass(x)[::-1])[::-1]
    np.testing.assert_allclose(butterworth_lowpass(x, step_s=step, cutoff_hz=cutoff), plain,
                               rtol=0, atol=1e-12 * np.abs(x).max())
