"""What `limbsim solve` and `limbsim statics` print, and the messages a new user meets.

The text output echoes the posture and load that were solved (degrees and radians, newtons),
warns when degrees look like radians, explains negative activations beside the passive force
they are measured from, and every message names the file, value or path it is about in a
compact form. Commands run in-process through ``limbsim.cli.main`` with pytest's ``capsys``;
the full-disk case also runs the console script with its output sent to ``/dev/full``.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from limbsim.cli import EXIT_BAD_INPUT, EXIT_OK, main
from limbsim.models.paper_arm.model import JOINT_NAMES, ModelError, load_model
from limbsim.statics.mechanics import PointLoad
from limbsim.solve.posture_solver import PostureSolver

MJCF = Path(__file__).resolve().parents[1] / "mjcf" / "upper_limb.xml"
SUBPROCESS_TIMEOUT_S = 180  # a fresh interpreter imports cvxpy and MuJoCo (~2 s) first
PRINTED_N = 5e-4  # forces and passive forces are printed with 3 decimals: half a unit of the last
LONGEST_NUMBER = 16  # digits in a row a message may hold (a float's repr has at most 17)


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _line(out: str, prefix: str) -> str:
    lines = [ln for ln in out.splitlines() if ln.startswith(prefix)]
    assert len(lines) == 1, (prefix, out)
    return lines[0]


def _table(out: str) -> dict[str, dict[str, float]]:
    """The solve table (header 'muscle ...'): muscle -> column -> value (NaN for 'n/a')."""
    lines = out.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("muscle "))
    columns = re.findall(r"[a-z]+(?: \[N\])?", lines[start])[1:]
    rows = {}
    for ln in lines[start + 1:]:
        if not ln.strip():
            break
        name, *values = ln.split()
        rows[name] = {c: (math.nan if v == "n/a" else float(v)) for c, v in zip(columns, values)}
    return rows


# -- item 11: the posture and load that were solved ------------------------------------------


@pytest.mark.parametrize("command", ["solve", "statics"])
def test_text_output_echoes_angles_in_degrees_and_radians_and_the_load(capsys, command) -> None:
    code, out, err = _run(capsys, command, "--angles", "10", "90", "-20", "--load", "12.5")
    assert code == EXIT_OK, err
    posture = _line(out, "posture")
    for joint, deg in zip(JOINT_NAMES, (10.0, 90.0, -20.0)):
        assert f"{joint} {deg:g} deg ({math.radians(deg):.6g} rad)" in posture, posture
    load = _line(out, "load")
    assert "12.5 N at hand_end" in load and "direction (0, 0, -1)" in load, load
    assert "warning" not in err


def test_radians_are_echoed_in_degrees_too(capsys) -> None:
    code, out, err = _run(capsys, "solve", "--radians", "--angles", "0", "1.5708", "0")
    assert code == EXIT_OK, err
    assert f"elbow {math.degrees(1.5708):.6g} deg (1.5708 rad)" in _line(out, "posture")
    assert "warning" not in err


def test_zero_load_is_echoed_as_gravity_only(capsys) -> None:
    code, out, _ = _run(capsys, "solve", "--load", "0")
    assert code == EXIT_OK
    assert "gravity only" in _line(out, "load")


@pytest.mark.parametrize("command", ["solve", "statics"])
@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_angles_that_look_like_radians_warn_on_stderr(capsys, command, json_flag) -> None:
    code, out, err = _run(capsys, command, "--angles", "0", "1.5708", "0", *json_flag)
    assert code == EXIT_OK
    warning = _line(err, f"limbsim {command}: warning:")
    assert "degrees" in warning and "--radians" in warning and "1.5708" in warning
    if json_flag:
        json.loads(out)  # stdout stays one JSON object


@pytest.mark.parametrize("args", [
    ["--angles", "0", "90", "0"],  # one angle above pi: degrees for sure
    ["--angles", "0", "0", "0"],  # the same posture in degrees and in radians
    ["--radians", "--angles", "0", "1.5708", "0"],  # radians asked for
])
def test_no_warning_when_the_unit_is_clear(capsys, args) -> None:
    code, _, err = _run(capsys, "solve", *args)
    assert code == EXIT_OK
    assert "warning" not in err


# -- item 12: negative activations and the passive force ------------------------------------


def _api_solution(load_N: float):
    model = load_model()
    solver = PostureSolver(model)
    return solver.solve(np.radians([0.0, 90.0, 0.0]),
                        [PointLoad("hand_end", (0.0, 0.0, -load_N))])


def test_solve_prints_the_passive_force_and_says_what_a_negative_activation_means(capsys) -> None:
    load_N = 3.2  # the case: TRIlong and several extensors below their passive force
    sol = _api_solution(load_N)
    assert (sol.activations < 0).any()  # the case this test is about
    code, out, err = _run(capsys, "solve", "--load", str(load_N))
    assert code == EXIT_OK, err
    rows = _table(out)
    assert list(rows) == list(sol.muscle_names)
    for k, name in enumerate(sol.muscle_names):
        row = rows[name]
        assert row["passive [N]"] == pytest.approx(sol.hill.passive_force_N[k], abs=PRINTED_N)
        if sol.activations[k] < 0:  # Eq. 13: below zero exactly when F < F_PE
            assert row["force [N]"] < row["passive [N]"]
    note = " ".join(out.split())
    assert "negative activation" in note and "below the passive force" in note
    assert "--bounds paper" in note and "--bounds physiological" in note


def test_no_note_on_negative_activations_when_there_are_none(capsys) -> None:
    code, out, _ = _run(capsys, "solve", "--bounds", "physiological")
    assert code == EXIT_OK
    assert min(r["activation"] for r in _table(out).values()) >= 0
    assert "negative activation" not in out


def test_solve_json_adds_passive_force_and_loads_and_keeps_its_keys(capsys) -> None:
    code, out, _ = _run(capsys, "solve", "--load", "3.2", "--json")
    assert code == EXIT_OK
    data = json.loads(out)
    kept = {"status", "success", "message", "variant", "objective", "objective_value",
            "objective_units", "solver", "iterations", "solve_time_s", "angles_rad",
            "balanced_joints", "forces_N", "activations", "residual_Nm", "required_torque_Nm",
            "dual_per_Nm", "slack_muscles"}
    assert kept <= set(data)
    sol = _api_solution(3.2)
    np.testing.assert_allclose(list(data["passive_force_N"].values()), sol.hill.passive_force_N)
    assert list(data["passive_force_N"]) == list(sol.muscle_names)
    assert data["loads"] == [{"site": "hand_end", "force_N": [0.0, 0.0, -3.2]}]


# -- item 18: messages ---------------------------------------------------------------------


def _edited(tmp_path: Path, old: str, new: str, *, regex: bool = False) -> Path:
    text = MJCF.read_text()
    edited = re.sub(old, new, text, flags=re.S) if regex else text.replace(old, new)
    assert edited != text, old
    out = tmp_path / "edited.xml"
    out.write_text(edited)
    return out


def test_mjcf_without_tendons_names_the_file_and_what_is_missing(tmp_path) -> None:
    path = _edited(tmp_path, r"<tendon>.*?</tendon>\s*<actuator>.*?</actuator>", "", regex=True)
    with pytest.raises(ModelError) as info:
        load_model(path=path)
    message = str(info.value)
    assert str(path) in message
    assert "no muscles" in message and "<tendon>" in message and "<muscle>" in message
    assert "MuscleParameters" not in message


@pytest.mark.parametrize("actuator", [
    '<motor name="BRA" tendon="BRA" gear="1"/>',  # in place of the brachialis muscle
    '<motor name="BRA" joint="elbow"/>',  # on a joint, not a tendon
])
def test_a_motor_is_said_to_be_no_muscle_actuator(tmp_path, actuator) -> None:
    muscle = re.search(r'<muscle name="BRA"[^>]*/>', MJCF.read_text()).group(0)
    path = _edited(tmp_path, muscle, actuator)
    with pytest.raises(ModelError) as info:
        load_model(path=path)
    message = str(info.value)
    assert "'BRA'" in message and str(path) in message
    assert "not a muscle actuator" in message and "<motor>" in message
    assert "positive force" not in message


def test_an_unlimited_hinge_takes_any_angle_of_one_full_turn(tmp_path) -> None:
    path = _edited(tmp_path, r'(<joint name="elbow"[^>]*?) range="0 2.61799387799"/>',
                   r'\1 limited="false"/>', regex=True)
    model = load_model(path=path)
    shipped = load_model()
    np.testing.assert_array_equal(model.joint_ranges_rad[1], [-math.pi, math.pi])
    np.testing.assert_array_equal(model.joint_ranges_rad[[0, 2]], shipped.joint_ranges_rad[[0, 2]])
    q = np.array([0.0, -0.5, 0.0])  # outside the shipped elbow range, inside one turn
    np.testing.assert_array_equal(model.check_joint_angles(q), q)
    with pytest.raises(ValueError, match=r"elbow=4 rad .*outside"):
        model.check_joint_angles([0.0, 4.0, 0.0])


def _digit_runs(text: str) -> int:
    return max((len(m) for m in re.findall(r"\d+", text)), default=0)


@pytest.mark.parametrize("command", ["solve", "statics"])
@pytest.mark.parametrize("args", [
    ["--angles", "1e308", "90", "0"],
    ["--segment-angles", "--angles", "1e308", "90", "0"],
    ["--radians", "--angles", "0", "1e300", "0"],
])
def test_huge_angles_are_named_compactly(capsys, command, args) -> None:
    code, out, err = _run(capsys, command, *args)
    assert code == EXIT_BAD_INPUT
    assert "outside its range" in err
    assert _digit_runs(err) <= LONGEST_NUMBER, err
    assert "e+" in err  # the value is still named, in exponent notation


@pytest.mark.parametrize("direction, unit", [
    (("1e308", "1e308", "0"), (math.sqrt(0.5), math.sqrt(0.5), 0.0)),  # |d| overflows
    (("1e-320", "0", "0"), (1.0, 0.0, 0.0)),  # |d| underflows (a subnormal component)
    (("0", "-3", "4"), (0.0, -0.6, 0.8)),
])
def test_load_direction_is_normalised_without_overflow(capsys, direction, unit) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's overflow warning would fail the test
        code, out, err = _run(capsys, "statics", "--load", "10", "--load-dir", *direction,
                              "--json")
    assert code == EXIT_OK, err
    force = json.loads(out)["loads"][0]["force_N"]
    np.testing.assert_allclose(force, 10 * np.array(unit), rtol=1e-15, atol=1e-15)


def test_a_write_error_without_a_file_name_names_the_output_folder(capsys, monkeypatch,
                                                                   tmp_path) -> None:
    import limbsim.models.paper_arm.reproduce

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # as a write() raises it

    monkeypatch.setattr(limbsim.models.paper_arm.reproduce, "reproduce", disk_full)
    out = tmp_path / "tables"
    code, _, err = _run(capsys, "reproduce", "--out", str(out), "--no-render")
    assert code == EXIT_BAD_INPUT
    assert str(out) in err and "No space left on device" in err
    assert "a file" not in err and "free space" in err


def test_a_full_standard_output_is_named(tmp_path) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full on this system to fill the standard output")
    script = Path(sys.executable).with_name("limbsim")
    command = [str(script)] if script.is_file() else [
        sys.executable, "-c", "import sys; from limbsim.cli import main; sys.exit(main())"]
    with open("/dev/full", "w") as full:
        done = subprocess.run([*command, "solve", "--json"], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=SUBPROCESS_TIMEOUT_S, cwd=tmp_path)
    assert done.returncode == EXIT_BAD_INPUT, done.stderr
    lines = [ln for ln in done.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, done.stderr  # no second error when Python exits
    assert "standard output" in lines[0] and "No space left on device" in lines[0]
    assert "a file" not in lines[0]


# -- item 19: every command's --help has a description --------------------------------------


@pytest.mark.parametrize("command", ["statics", "solve", "validate", "reproduce"])
def test_help_has_a_description_line(capsys, command) -> None:
    assert main([command, "--help"]) == EXIT_OK
    text = capsys.readouterr().out
    description = text.split("\n\n")[1]  # argparse: usage, blank line, description, options
    assert not description.startswith(("options:", "optional arguments:")), text
    assert len(description.split()) >= 4, text
