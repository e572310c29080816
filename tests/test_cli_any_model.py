"""``limbsim solve/statics/check --model``: any MuJoCo model from the command line, in-process and as a user runs it."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys

import pytest

import limbsim
from limbsim.cli import EXIT_BAD_INPUT, EXIT_CANNOT_HOLD, EXIT_OK, main
from limbsim.solve.closed_loop import BALANCE_TOL_NM

from test_musculoskeletal_solve import ARM_XML

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

JSON_KEYS = {"status", "forces_N", "activations", "residual_Nm", "required_torque_Nm", "closed_loop"}


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjcf") / "arm.xml"
    path.write_text(ARM_XML)
    return str(path)


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_json_has_the_keys_and_the_closed_loop_balance(capsys, arm_path):
    code, out, err = _run(capsys, "solve", "--model", arm_path, "--set", "elbow=60", "--load", "10",
                          "--load-at", "palm", "--objective", "F02", "--json")
    assert code == EXIT_OK, err
    data = json.loads(out)
    assert JSON_KEYS <= set(data) and data["status"] == "OPTIMAL"
    assert data["posture"]["elbow"] == pytest.approx(math.radians(60))  # degrees on the command line
    closed = data["closed_loop"]
    assert {"balance_Nm", "max_abs_balance_Nm", "qacc"} <= set(closed)
    assert closed["max_abs_balance_Nm"] <= BALANCE_TOL_NM and set(closed["balance_Nm"]) == {"elbow"}
    api = limbsim.PostureSolver(limbsim.load_model(arm_path), objective="F02").solve(
        {"elbow": math.radians(60)}, [limbsim.downward_load(10.0, "palm")])
    assert data["forces_N"] == pytest.approx(api.forces_by_name(), rel=1e-12, abs=1e-12)
    assert data["required_torque_Nm"]["elbow"] == pytest.approx(api.required_torque_Nm[0], rel=1e-12)


def test_radians_and_bounds_flags(capsys, arm_path):
    code, out, _ = _run(capsys, "solve", "--model", arm_path, "--set", "elbow=1.0", "--radians", "--load", "0",
                        "--bounds", "paper", "--objective", "F01", "--json")
    data = json.loads(out)
    assert code == EXIT_OK and data["posture"]["elbow"] == 1.0 and data["bounds"] == "paper"


def test_solve_text_prints_forces_and_the_closed_loop(capsys, arm_path):
    code, out, _ = _run(capsys, "solve", "--model", arm_path, "--set", "elbow=45", "--load", "5",
                        "--load-at", "palm")
    assert code == EXIT_OK
    assert "flexor_a" in out and "closed loop" in out and "MuJoCo holds the posture" in out


def test_statics_json_matches_the_api(capsys, arm_path):
    code, out, _ = _run(capsys, "statics", "--model", arm_path, "--set", "elbow=30", "--load", "0", "--json")
    data = json.loads(out)
    st = limbsim.PostureSolver(limbsim.load_model(arm_path)).solve({"elbow": math.radians(30)}).statics
    assert code == EXIT_OK
    assert data["required_torque_Nm"]["elbow"] == pytest.approx(st.required_torque_Nm[0], rel=1e-12)
    assert data["moment_arms_m"]["elbow"]["flexor_a"] == pytest.approx(0.04, rel=1e-12)  # -gear


def test_check_prints_the_balance_per_coordinate(capsys, arm_path):
    code, out, _ = _run(capsys, "check", "--model", arm_path, "--set", "elbow=90", "--load", "10",
                        "--load-at", "palm")
    assert code == EXIT_OK and "balance [N m]" in out and "MuJoCo holds the posture" in out
    code, out, _ = _run(capsys, "solve", "--check", "--model", arm_path, "--load", "0", "--json")
    assert code == EXIT_OK and json.loads(out)["closed_loop"]["success"] is True


def test_a_load_that_cannot_be_held_exits_2_with_the_largest_load(capsys, arm_path):
    code, out, _ = _run(capsys, "solve", "--model", arm_path, "--set", "elbow=60", "--load", "1000",
                        "--load-at", "palm", "--json")
    data = json.loads(out)
    assert code == EXIT_CANNOT_HOLD and data["status"] == "INFEASIBLE"
    assert data["short_coordinates"] == ["elbow"] and 0 < data["max_load_N"] < 1000
    assert data["closed_loop"] is None


@pytest.fixture
def bad_files(tmp_path):
    bare = tmp_path / "bare.xml"
    bare.write_text('<mujoco><worldbody><body><joint name="j" type="hinge"/><geom size="0.1"/></body>'
                    '</worldbody></mujoco>')
    broken = tmp_path / "broken.xml"
    broken.write_text('<mujoco><worldbody><body><geom type="nonsense" size="0.1"/></body></worldbody></mujoco>')
    return {"bare": str(bare), "broken": str(broken)}


@pytest.mark.parametrize("argv, expected", [
    (["--set", "wrist=10"], ["'wrist' is driven by 'elbow'", "set 'elbow' instead"]),
    (["--set", "elbw=10"], ["Unknown coordinate 'elbw'", "did you mean 'elbow'"]),
    (["--set", "elbow=200"], ["elbow=200 deg is outside the range of 'elbow'", "[0, 143.239] deg"]),
    (["--set", "elbow"], ["must read NAME=VALUE"]),
    (["--set", "elbow=10", "--set", "elbow=20"], ["--set elbow is given twice (elbow=10 and 'elbow=20')"]),
    (["--load", "5", "--load-at", "plam"], ["Unknown site 'plam'", "'palm'", "--add-site"]),
    (["--load", "5"], ["needs --load-at SITE"]),
    (["--angles", "0", "90", "0"], ["--angles is for the paper's arm", "--set"]),
    (["--add-site", "tip=nobody:0,0,0", "--load", "0"], ["unknown body 'nobody'"]),
    (["--add-site", "tip=hand:0,0"], ["NAME=BODY:X,Y,Z"]),
    (["--lock", "elbow"], ["No coordinate is left to balance"]),
])
def test_bad_input_is_a_message_and_exit_1(capsys, arm_path, argv, expected):
    code, out, err = _run(capsys, "solve", "--model", arm_path, *argv)
    assert code == EXIT_BAD_INPUT and out == ""
    for text in expected:
        assert text in err


def test_bad_models_are_a_message_and_exit_1(capsys, bad_files, monkeypatch):
    code, _, err = _run(capsys, "solve", "--model", bad_files["bare"])
    assert code == EXIT_BAD_INPUT and "has no muscle actuators" in err
    code, _, err = _run(capsys, "statics", "--model", bad_files["broken"])
    assert code == EXIT_BAD_INPUT and bad_files["broken"] in err and "nonsense" in err
    code, _, err = _run(capsys, "check", "--model", "no_such_model")
    assert code == EXIT_BAD_INPUT and "neither an MJCF file that exists nor a known model name" in err
    monkeypatch.setitem(sys.modules, "myo_sim", None)  # as if the myo extra were not installed
    code, _, err = _run(capsys, "solve", "--model", "myoarm")
    assert code == EXIT_BAD_INPUT and 'pip install -e ".[myo]"' in err


def test_without_model_the_generic_options_are_refused_and_check_needs_a_model(capsys):
    code, _, err = _run(capsys, "solve", "--set", "elbow=90")
    assert code == EXIT_BAD_INPUT and "--set applies to a MuJoCo model given with --model" in err
    code, _, err = _run(capsys, "check")
    assert code == EXIT_BAD_INPUT and "give --model" in err


def test_a_bad_model_from_a_shell_prints_no_traceback(bad_files):
    proc = subprocess.run([sys.executable, "-m", "limbsim.cli", "solve", "--model", bad_files["broken"]],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "Traceback" not in proc.stderr and "limbsim solve: error: MuJoCo could not" in proc.stderr


@needs_myo
def test_myoelbow_from_the_command_line(capsys):
    code, out, _ = _run(capsys, "solve", "--model", "myoelbow", "--set", "r_elbow_flex=90", "--load", "0",
                        "--objective", "sum_activation_power", "--json")
    data = json.loads(out)
    assert code == EXIT_OK and len(data["forces_N"]) == 6
    assert data["closed_loop"]["max_abs_balance_Nm"] <= BALANCE_TOL_NM


@needs_myo
def test_myoarm_from_the_command_line_with_an_added_site(capsys):
    arm = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
           "deviation_r", "flexion_r")
    code, out, err = _run(capsys, "solve", "--model", "myoarm", "--set", "elbow_flexion_r=90",
                          "--set", "shoulder_elv_r=0", "--balance", *arm, "--load", "30",
                          "--load-at", "mc3_head_r", "--add-site", "mc3_head_r=thirdmc_r:0.00024,-0.02629,0.001778",
                          "--objective", "F02", "--bounds", "physiological", "--json")
    assert code == EXIT_OK, err
    data = json.loads(out)
    assert len(data["forces_N"]) == 63 and tuple(data["balanced_joints"]) == arm
    assert data["closed_loop"]["max_abs_balance_Nm"] <= BALANCE_TOL_NM
    assert all(-1e-9 <= a <= 1 + 1e-9 for a in data["activations"].values())
    code, _, err = _run(capsys, "solve", "--model", "myoarm", "--set", "elbow_flexion=90", "--load", "0")
    assert code == EXIT_BAD_INPUT and "did you mean 'elbow_flexion_r'" in err



SLIDE_XML = """
<mujoco model="slider">
  <worldbody>
    <body name="block">
      <joint name="lift" type="slide" axis="0 0 1" range="-0.1 0.1" limited="true"/>
      <geom type="box" size="0.05 0.05 0.05" mass="2"/>
    </body>
  </worldbody>
  <actuator>
    <muscle name="up" joint="lift" gear="-1" force="100"/>
    <muscle name="down" joint="lift" gear="1" force="100"/>
  </actuator>
</mujoco>
"""


def test_a_slide_is_set_in_metres_and_its_muscle_carries_the_weight(capsys, tmp_path):
    path = tmp_path / "slide.xml"
    path.write_text(SLIDE_XML)
    code, out, _ = _run(capsys, "solve", "--model", str(path), "--set", "lift=0.05", "--load", "0", "--json")
    data = json.loads(out)
    assert code == EXIT_OK and data["posture"]["lift"] == 0.05  # metres, not degrees
    assert data["forces_N"]["up"] == pytest.approx(2.0 * 9.81, rel=1e-9)  # m g, MuJoCo's default gravity
    assert data["closed_loop"]["max_abs_balance_Nm"] <= BALANCE_TOL_NM
    code, _, err = _run(capsys, "solve", "--model", str(path), "--set", "lift=5", "--load", "0")
    assert code == EXIT_BAD_INPUT and "5 m is outside the range of 'lift', [-0.1, 0.1] m" in err
