"""``limbsim solve --json`` carries the joint reactions of the solved posture (issue 23 item 2):
the keys of ``JointReactions.to_json()`` over (joint, xyz), the same numbers as
``limbsim.solution_reactions`` of the same solve, and for myoArm the ``glenohumeral_*`` keys; all
null when the posture was not solved. ``--reactions`` adds a table to the text output and
leaves every line before it as it was."""

from __future__ import annotations

import importlib.util
import json
import math

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim.cli import EXIT_CANNOT_HOLD, EXIT_OK, main
from limbsim.cli.reactions import NOT_SOLVED
from limbsim.statics.general import SiteLoad

from side_arm import ARM_XML as SIDE_ARM_XML
from test_musculoskeletal_solve import ARM_XML as JOINT_ARM_XML

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

ARRAY_KEYS = ("joint_reaction_force_N", "joint_reaction_moment_Nm", "joint_reaction_force_world_N",
              "joint_reaction_moment_world_Nm", "joint_reaction_anchor_world_m")
REACTION_KEYS = ("joint_reaction_joints", "joint_reaction_bodies", *ARRAY_KEYS)
GLENOHUMERAL_KEYS = ("glenohumeral_connection", "glenohumeral_glenoid_body", "glenohumeral_normal",
                     "glenohumeral_force_N", "glenohumeral_angle_deg", "glenohumeral_compression_N",
                     "glenohumeral_shear_N", "glenohumeral_cone_half_angle_deg",
                     "glenohumeral_inside_cone")
SAME_SOLVE_RTOL = 1e-9  # the CLI and the API run the same deterministic solve; JSON floats
#                         round-trip exactly, so only the solver's own round-off may differ
SAME_SOLVE_ATOL = 1e-9  # N, N·m, m: for components that are round-off around zero
FREE_AXIS_NM = 1e-8  # N·m: the muscles supply a balanced hinge's torque to the solver's residual
#                      (~1e-15 N·m), so the reaction about its axis is round-off


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _solve_json(capsys, *argv, expect=EXIT_OK):
    code, out, err = _run(capsys, "solve", *argv, "--json")
    assert code == expect, err
    return json.loads(out)


def _assert_same_reactions(data: dict, reactions) -> None:
    expected = reactions.to_json()
    assert data["joint_reaction_joints"] == expected["joint_reaction_joints"]
    assert data["joint_reaction_bodies"] == expected["joint_reaction_bodies"]
    for key in ARRAY_KEYS:
        np.testing.assert_allclose(data[key], expected[key], rtol=SAME_SOLVE_RTOL,
                                   atol=SAME_SOLVE_ATOL, err_msg=key)


def _assert_shapes(data: dict) -> int:
    joints = data["joint_reaction_joints"]
    assert joints and all(isinstance(j, str) for j in joints)
    assert [len(pair) for pair in data["joint_reaction_bodies"]] == [2] * len(joints)
    for key in ARRAY_KEYS:
        assert np.array(data[key], dtype=float).shape == (len(joints), 3), key
    return len(joints)


# -- the paper's arm ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_arm():
    return limbsim.load_model()


@pytest.fixture(scope="module")
def paper_solve(paper_arm):
    """The CLI's default solve (F02, paper bounds, Clarabel, 30 N down at hand_end) by the API."""
    loads = [limbsim.downward_load(30.0)]
    sol = limbsim.PostureSolver(paper_arm, objective="F02", bounds="paper", solver="CLARABEL",
                                curves="paper").solve(np.radians([0.0, 90.0, 0.0]), loads)
    assert sol.success
    return sol, loads


def test_paper_arm_solve_json_has_the_reactions_of_the_same_solve(capsys, paper_arm, paper_solve):
    data = _solve_json(capsys, "--angles", "0", "90", "0", "--load", "30")
    assert data["success"] is True
    assert set(REACTION_KEYS) <= set(data)
    assert not [k for k in data if k.startswith("glenohumeral_")]  # no glenoid in the paper arm
    _assert_shapes(data)
    sol, loads = paper_solve
    _assert_same_reactions(data, limbsim.solution_reactions(paper_arm, sol, loads))
    assert "elbow" in data["joint_reaction_joints"]  # named by the model's joints
    # the world twins are the same vectors turned: the same lengths
    for frame, world in (("joint_reaction_force_N", "joint_reaction_force_world_N"),
                         ("joint_reaction_moment_Nm", "joint_reaction_moment_world_Nm")):
        np.testing.assert_allclose(np.linalg.norm(data[frame], axis=1),
                                   np.linalg.norm(data[world], axis=1), rtol=1e-12, atol=1e-12)


def test_paper_arm_elbow_hinge_axis_moment_is_zero_and_the_held_shoulder_is_not(capsys, paper_arm):
    """The muscles balance the elbow (the default balanced set), so the elbow's reaction has no
    moment about the hinge axis; the frame holds the shoulder, so its reaction carries the
    shoulder's whole torque about its axis. Read from the JSON alone and the model's axes (in
    the child body's frame, the frame of ``joint_reaction_moment_Nm``)."""
    data = _solve_json(capsys, "--angles", "0", "90", "0", "--load", "30")
    m = paper_arm.mj_model
    joints = data["joint_reaction_joints"]

    def about_axis(joint: str) -> float:
        axis = m.jnt_axis[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]
        return float(np.dot(data["joint_reaction_moment_Nm"][joints.index(joint)], axis))

    elbow_moment = np.linalg.norm(data["joint_reaction_moment_Nm"][joints.index("elbow")])
    assert elbow_moment > 1.0  # N·m: the elbow carries moments about its other axes
    assert abs(about_axis("elbow")) < FREE_AXIS_NM
    assert abs(about_axis("shoulder")) > 1.0  # N·m: the shoulder is not balanced by the muscles


def test_an_unsolvable_load_gives_null_reactions(capsys):
    """Exit 2 (cannot hold): every reaction key is present and null (docs/cli.md)."""
    data = _solve_json(capsys, "--angles", "0", "90", "0", "--load", "100000",
                       expect=EXIT_CANNOT_HOLD)
    assert data["success"] is False
    assert {k: data[k] for k in REACTION_KEYS} == dict.fromkeys(REACTION_KEYS)
    assert data["joint_reaction_note"].startswith("the posture was not solved")


def test_reactions_table_comes_after_the_unchanged_text(capsys, paper_arm, paper_solve):
    code, plain, _ = _run(capsys, "solve", "--angles", "0", "90", "0", "--load", "30")
    assert code == EXIT_OK
    code, table, _ = _run(capsys, "solve", "--angles", "0", "90", "0", "--load", "30",
                          "--reactions")
    assert code == EXIT_OK
    assert table.startswith(plain) and len(table) > len(plain)  # every line before kept as it was
    added = table[len(plain):].splitlines()
    sol, loads = paper_solve
    r = limbsim.solution_reactions(paper_arm, sol, loads)
    rows = {line.split()[0]: line.split() for line in added if line.split()
            and line.split()[0] in r.names}
    assert set(rows) == set(r.names)
    for name, row in rows.items():
        assert float(row[1]) == pytest.approx(np.linalg.norm(r.force_world_N[r.index(name)]),
                                              abs=0.05)  # printed to 0.1 N


def test_reactions_table_says_when_not_solved(capsys):
    code, out, _ = _run(capsys, "solve", "--angles", "0", "90", "0", "--load", "100000",
                        "--reactions")
    assert code == EXIT_CANNOT_HOLD
    assert "joint reactions: none (the posture was not solved" in out


# -- any MuJoCo model ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mjcf_paths(tmp_path_factory):
    """A tendon-driven arm (its muscles along paths) and one whose muscles act on a joint."""
    folder = tmp_path_factory.mktemp("mjcf")
    (folder / "side_arm.xml").write_text(SIDE_ARM_XML)
    (folder / "joint_arm.xml").write_text(JOINT_ARM_XML)
    return str(folder / "side_arm.xml"), str(folder / "joint_arm.xml")


def test_an_mjcf_solve_and_check_json_have_the_reactions(capsys, mjcf_paths):
    side_arm, _ = mjcf_paths
    argv = ("--model", side_arm, "--set", "elbow=60", "--load", "5", "--load-at", "hand",
            "--load-dir", "0", "0", "1")  # 5 N up at the hand: the extensor holds it
    data = _solve_json(capsys, *argv)
    assert data["success"] is True and data["joint_reaction_note"] is None
    assert _assert_shapes(data) == 1 and data["joint_reaction_joints"] == ["elbow"]
    assert not [k for k in data if k.startswith("glenohumeral_")]  # no scapula_r body
    model = limbsim.load_model(side_arm)
    sol = limbsim.PostureSolver(model, objective="F02").solve(
        {"elbow": math.radians(60)}, [SiteLoad("hand", (0.0, 0.0, 5.0))])
    assert max(sol.forces_N) > 0.1  # N: a muscle pulls, so the reaction is not gravity's alone
    _assert_same_reactions(data, limbsim.solution_reactions(model, sol))
    axis = model.mj_model.jnt_axis[0]  # the elbow's, in the forearm's frame
    assert abs(np.dot(data["joint_reaction_moment_Nm"][0], axis)) < FREE_AXIS_NM
    code, out, err = _run(capsys, "check", *argv, "--json")
    assert code == EXIT_OK, err
    assert json.loads(out)["joint_reaction_force_N"] == data["joint_reaction_force_N"]


def test_muscles_on_a_joint_give_null_reactions_with_the_reason(capsys, mjcf_paths):
    """The reactions need muscles along tendon paths; a model whose actuators act on a joint is
    solved as before, its reaction keys null and ``joint_reaction_note`` saying why."""
    _, joint_arm = mjcf_paths
    argv = ("--model", joint_arm, "--set", "elbow=60", "--load", "10", "--load-at", "palm")
    data = _solve_json(capsys, *argv)
    assert data["success"] is True
    assert {k: data[k] for k in REACTION_KEYS} == dict.fromkeys(REACTION_KEYS)
    assert "does not pull on a tendon" in data["joint_reaction_note"]
    code, out, _ = _run(capsys, "solve", *argv, "--reactions")
    assert code == EXIT_OK and "joint reactions: none (not computed: Actuator" in out


# -- myoArm ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def myoarm():
    return limbsim.load_model("myoarm")


@needs_myo
def test_myoarm_solve_json_has_the_glenohumeral_keys(capsys, myoarm):
    data = _solve_json(capsys, "--model", "myoarm", "--set", "elbow_flexion_r=90", "--load", "20",
                       "--load-at", "mc3_head_r")
    assert data["success"] is True
    _assert_shapes(data)
    assert set(GLENOHUMERAL_KEYS) <= set(data)
    assert data["joint_reaction_note"] is None and data["glenohumeral_note"] is None
    assert isinstance(data["glenohumeral_inside_cone"], bool)
    angle = data["glenohumeral_angle_deg"]
    assert 0.0 <= angle <= 180.0
    assert data["glenohumeral_inside_cone"] == (angle <= data["glenohumeral_cone_half_angle_deg"])
    loads = [SiteLoad(ld["site"], tuple(ld["force_N"])) for ld in data["loads"]]
    sol = limbsim.PostureSolver(myoarm, objective="F02", bounds="physiological",
                                solver="CLARABEL").solve({"elbow_flexion_r": math.pi / 2}, loads)
    reactions = limbsim.solution_reactions(myoarm, sol)
    _assert_same_reactions(data, reactions)
    gh = limbsim.glenohumeral_stability(myoarm, reactions).to_json()
    assert data["glenohumeral_connection"] == gh["glenohumeral_connection"]
    assert data["glenohumeral_inside_cone"] == gh["glenohumeral_inside_cone"]
    for key in ("glenohumeral_force_N", "glenohumeral_angle_deg", "glenohumeral_compression_N"):
        np.testing.assert_allclose(data[key], gh[key], rtol=SAME_SOLVE_RTOL, atol=SAME_SOLVE_ATOL)


@needs_myo
def test_myoarm_unsolvable_load_gives_null_glenohumeral_keys(capsys, myoarm):
    data = _solve_json(capsys, "--model", "myoarm", "--set", "elbow_flexion_r=90", "--load",
                       "5000", "--load-at", "mc3_head_r", expect=EXIT_CANNOT_HOLD)
    keys = (*REACTION_KEYS, *GLENOHUMERAL_KEYS)
    assert {k: data[k] for k in keys} == dict.fromkeys(keys)
    assert data["joint_reaction_note"] == data["glenohumeral_note"] == NOT_SOLVED


def test_the_null_keys_are_the_keys_of_to_json():
    """The null keys come from to_json itself (one list of keys), so they match the solved ones."""
    from limbsim.cli.reactions import _glenohumeral_keys, _reaction_keys

    assert tuple(_reaction_keys()) == REACTION_KEYS
    assert tuple(_glenohumeral_keys()) == GLENOHUMERAL_KEYS


def test_the_public_api_has_the_reactions_and_keeps_the_module_importable():
    """``limbsim.solution_reactions`` and ``limbsim.glenohumeral_stability`` are the modules'
    functions; ``limbsim.statics.joint_reactions`` stays the module (a function exported under that name
    would hide it from ``import limbsim.statics.joint_reactions as m``)."""
    import limbsim.statics.joint_reactions as module

    assert module.__name__ == "limbsim.statics.joint_reactions"
    assert limbsim.solution_reactions is module.solution_reactions
    assert limbsim.JointReactions is module.JointReactions
    from limbsim.statics import glenohumeral

    assert limbsim.glenohumeral_stability is glenohumeral.glenohumeral_stability
    assert {"solution_reactions", "glenohumeral_stability", "JointReactions",
            "GlenohumeralStability"} <= set(limbsim.__all__)
