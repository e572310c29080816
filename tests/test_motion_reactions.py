"""Joint reactions over a motion (``solve_motion(reactions=True)``, ``limbsim motion --reactions``):
equal to joint_reactions called at a frame, the hinges' free-axis moment is what the muscles did not
supply, unsolved frames are NaN, and the variables reach the netCDF through the chunks."""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import mujoco
import numpy as np
import pytest

from limbsim.cli import motion as cli_motion
from limbsim.exit_codes import EXIT_OK
from limbsim.statics.joint_reactions import joint_reactions
from limbsim.motion import compute_kinematics, read_motion, solve_motion
from limbsim.motion.motion_outputs import read_motion_netcdf, write_motion_netcdf
from limbsim.motion.motion_reactions import VARIABLES, XYZ
from limbsim.sharing import Status

ARM26 = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "arm26"
MODEL = ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"
MOTION = ARM26 / "opensim" / "arm26_InverseKinematics.mot"
JOINTS = ("r_shoulder_elev", "r_elbow_flex")  # Arm26's hinges, one per connection
FRAME = 60  # mid-motion: the elbow moving fast
SAME = 1e-12  # relative: the same joint_reactions call on the same numbers
FREE_AXIS = 1e-9  # N·m: the sharing holds equilibrium to ~1e-10 N·m; the Newton-Euler sums
#                   of joint_reactions agree with mj_inverse to round-off


def _arm26() -> tuple[mujoco.MjModel, object]:
    if not MODEL.is_file():
        pytest.skip(f"the Arm26 reference is not at {ARM26} (../shared beside the repository)")
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    return model, compute_kinematics(read_motion(MOTION, model), lowpass_hz=6.0)


def _free_axis(sol) -> np.ndarray:
    """(N, C) each hinge's reaction moment about its own axis, on the child body."""
    return np.stack([sol.reactions.along_axis(j) for j in sol.coordinates], axis=1)


def test_the_motions_reactions_at_a_frame_equal_joint_reactions_called_directly(tmp_path) -> None:
    model, kin = _arm26()
    sol = solve_motion(model, kin, like="opensim", reactions=True)
    ds = sol.to_dataset()
    assert tuple(ds.joint.values) == JOINTS and tuple(ds.xyz.values) == XYZ
    direct = joint_reactions(model, sol.q[FRAME], sol.force_N[FRAME], qvel=sol.qdot[FRAME],
                             qacc=sol.qddot[FRAME], muscles=sol.muscles)
    assert direct.names == JOINTS
    for name, (field, units, _) in VARIABLES.items():
        assert ds[name].dims == ("time", "joint", "xyz") and ds[name].attrs["units"] == units
        expected = getattr(direct, field)
        np.testing.assert_allclose(ds[name].values[FRAME], expected, rtol=0,
                                   atol=SAME * (1 + np.abs(expected).max()))
    # the frames' muscles pull: the elbow's reaction is tens of newtons, not a zero array
    assert np.abs(ds["joint_reaction_force_world_N"].sel(joint="r_elbow_flex")).max() > 10
    path = write_motion_netcdf(ds, tmp_path / "arm26.nc")
    back = read_motion_netcdf(path)
    for name in VARIABLES:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
    assert tuple(back.joint.values) == JOINTS


def test_a_hinges_free_axis_moment_is_what_the_muscles_did_not_supply() -> None:
    model, kin = _arm26()
    # without the joints' own damper and armature the muscles hold the whole torque: ~0
    bare = copy.deepcopy(model)
    bare.dof_damping[:] = 0.0
    bare.dof_armature[:] = 0.0
    held = solve_motion(bare, kin, like="opensim", reactions=True)
    assert held.success.all()
    np.testing.assert_allclose(_free_axis(held), 0.0, atol=FREE_AXIS)
    # with reserves the joint carries exactly the reserves' torque
    reserves = {"r_shoulder_elev": 1.0, "r_elbow_flex": 1.0}
    helped = solve_motion(bare, kin, like="opensim", reserves=reserves, reactions=True)
    assert helped.success.all() and np.abs(helped.reserve_torque).max() > 0.01  # they act
    np.testing.assert_allclose(_free_axis(helped), helped.reserve_torque, atol=FREE_AXIS)
    # the model as it is: the joints' dampers (0.05 N·m·s) and armature are joint forces too,
    # -b qdot - I_a qddot on top of the reserves
    sol = solve_motion(model, kin, like="opensim", reserves=reserves, reactions=True)
    joint_own = -model.dof_damping * sol.qdot - model.dof_armature * sol.qddot
    assert np.abs(joint_own).max() > 0.1
    np.testing.assert_allclose(_free_axis(sol), sol.reserve_torque + joint_own, atol=FREE_AXIS)


def test_frames_that_are_not_solved_have_nan_reactions_and_the_others_do_not() -> None:
    model, kin = _arm26()
    weak = copy.deepcopy(model)
    weak.actuator_gainprm[:, 2] *= 0.2  # a fifth of the force: the fast middle frames fail
    sol = solve_motion(weak, kin, like="opensim", reactions=True)
    failed = ~sol.success
    assert failed.any() and (~failed).any()
    assert all(sol.status[f] is Status.INFEASIBLE for f in np.flatnonzero(failed))
    force = sol.reactions.force_world_N
    assert np.isnan(force[failed]).all() and np.isfinite(force[~failed]).all()


def test_the_motion_command_writes_the_reactions_through_its_chunks(tmp_path) -> None:
    model, kin = _arm26()
    parser = argparse.ArgumentParser(prog="limbsim")
    cli_motion.add_parser(parser.add_subparsers())
    args = parser.parse_args(["motion", "--model", str(MODEL), "--motion", str(MOTION),
                              "--lowpass", "6", "--like", "opensim", "--out", str(tmp_path),
                              "--chunk-frames", "50", "--no-progress", "--no-plot",
                              "--reactions"])
    assert cli_motion.run(args) == EXIT_OK
    ds = read_motion_netcdf(tmp_path / f"{MOTION.stem}.nc")
    whole = solve_motion(model, kin, like="opensim", reactions=True).to_dataset()
    for name in VARIABLES:  # three chunks, each started cold: the same optimum to the tolerance
        assert ds[name].dims == ("time", "joint", "xyz")
        np.testing.assert_allclose(ds[name].values, whole[name].values, rtol=1e-8, atol=1e-8)


def test_the_paper_arm_held_still_puts_no_moment_on_its_elbows_free_axis() -> None:
    """The paper arm (its own curves, a Model): held at a posture the muscles balance
    the elbow, its damper has no speed, so the elbow's free-axis moment is ~0."""
    import limbsim
    from limbsim.motion import make_motion

    arm = limbsim.load_model()
    t = np.arange(30) / 30.0
    kin = compute_kinematics(make_motion(arm.mj_model, t, np.full((30, 1), 1.2), ["elbow"]))
    sol = solve_motion(arm, kin, reactions=True)
    assert sol.success.all() and "elbow" in sol.reactions.names
    np.testing.assert_allclose(sol.reactions.along_axis("elbow"), 0.0, atol=FREE_AXIS)
    assert np.abs(sol.reactions.force_world_N[:, sol.reactions.index("elbow")]).max() > 10
