"""The command line on bad input: a one-line message that names the value and what is allowed,
and the documented exit code (0 done, 1 bad input, 2 load cannot be held, 3 no renderer
backend), never a traceback.

Commands run in-process through ``limbsim.cli.main`` with pytest's ``capsys``; the tests that
need a fresh interpreter (the console script itself, the OpenGL environment) run in
subprocesses. No test here creates an OpenGL context in the test process.
"""

from __future__ import annotations

import csv
import json
import re
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from limbsim.studies.batch.study import read_results
from limbsim.cli import EXIT_BAD_INPUT, EXIT_CANNOT_HOLD, EXIT_ENVIRONMENT, EXIT_OK, main
from limbsim.models.paper_arm.reference import CONSISTENCY_LIMIT_M
from limbsim.render import INSTALL_HINT

SUBPROCESS_TIMEOUT_S = 180  # a fresh interpreter imports cvxpy and MuJoCo (~2 s) first
PAPER_BICEPS_F01_N = "138.708"  # the paper's Table 1, biceps LH with F01 (limbsim.models.paper_arm.paper)


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _strict_json(text: str):
    """Parse JSON, failing on NaN or Infinity (not JSON, though Python writes them by default)."""
    def reject(token: str):
        raise AssertionError(f"{token} in JSON output")
    return json.loads(text, parse_constant=reject)


def _one_error_line(err: str, command: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    assert lines and lines[-1].startswith(f"limbsim {command}: error:"), err
    return lines[-1]


# -- statics and solve ---------------------------------------------------------------------


def test_statics_json_parses(capsys) -> None:
    code, out, _ = _run(capsys, "statics", "--angles", "0", "90", "0", "--json")
    assert code == EXIT_OK
    data = _strict_json(out)
    assert data["angles_rad"]["elbow"] == pytest.approx(math.pi / 2)
    assert set(data["required_torque_Nm"]) == {"shoulder", "elbow", "wrist"}


BAD_POSTURE_ARGS = [
    # (argv after the command, words the message must contain)
    (["--angles", "nan", "90", "0"], ["--angles", "nan", "finite"]),
    (["--angles", "0", "inf", "0"], ["--angles", "inf", "finite"]),
    (["--angles", "0", "200", "0"], ["elbow", "200.00 deg", "outside its range",
                                     "[0.0, 150.0] deg", "--segment-angles"]),
    (["--angles", "0", "-0.001", "0"], ["elbow", "outside its range"]),  # not clamped to 0
    (["--radians", "--angles", "0", "3", "0"], ["elbow=3 rad", "[0.0000, 2.6180] rad"]),
    (["--segment-angles", "--angles", "0", "90", "-100"], ["wrist", "outside its range"]),
    (["--load", "nan"], ["--load nan", "finite non-negative"]),
    (["--load", "inf"], ["--load inf"]),
    (["--load", "-5"], ["--load -5.0", "non-negative"]),
    (["--load-dir", "0", "0", "0"], ["--load-dir", "non-zero"]),
    (["--load-dir", "nan", "0", "-1"], ["--load-dir", "finite"]),
    (["--load-at", "nose"], ["Unknown site 'nose'", "hand_end", "hand_com", "elbow_centre"]),
]


@pytest.mark.parametrize("command", ["statics", "solve"])
@pytest.mark.parametrize("args, words", BAD_POSTURE_ARGS)
def test_bad_postures_and_loads_exit_1_naming_the_value(capsys, command, args, words) -> None:
    code, out, err = _run(capsys, command, *args)
    assert code == EXIT_BAD_INPUT, (out, err)
    line = _one_error_line(err, command)
    for word in words:
        assert word in line, f"{word!r} missing from: {line}"
    assert out == ""  # nothing computed, nothing printed


@pytest.mark.parametrize("args, words", [
    (["--angles", "0", "90"], ["--angles", "expected 3 argument"]),
    (["--angles", "0", "-inf", "0"], ["--angles", "expected 3 argument"]),  # '-inf': an option
    (["--angles", "0", "ninety", "0"], ["invalid float value", "'ninety'"]),
    (["--variant", "arm"], ["invalid choice", "'arm'", "anatomical", "paper"]),
    (["--bounds", "loose"], ["invalid choice", "'loose'", "paper", "physiological"]),
    (["--no-such-flag"], ["unrecognized arguments", "--no-such-flag"]),
])
def test_bad_usage_exits_1_not_2(capsys, args, words) -> None:
    """argparse would exit 2, which limbsim reserves for 'the load cannot be held'."""
    code, _, err = _run(capsys, "solve", *args)
    assert code == EXIT_BAD_INPUT
    assert "Traceback" not in err
    for word in words:
        assert word in err, f"{word!r} missing from: {err}"


@pytest.mark.parametrize("args, words", [
    (["--objective", "F9"], ["Unknown objective 'F9'", "F01", "F02", "F03",
                             "sum_activation_power", "min_max_normalized_force"]),
    (["--balance", "knee"], ["Unknown joint 'knee'", "shoulder, elbow, wrist"]),
    (["--balance", "elbow", "elbow"], ["'elbow' is named twice", "shoulder, elbow, wrist"]),
    (["--solver", "NOPE"], ["Solver 'NOPE'", "installed", "CLARABEL"]),
])
def test_unknown_names_list_the_valid_ones(capsys, args, words) -> None:
    code, _, err = _run(capsys, "solve", *args)
    assert code == EXIT_BAD_INPUT
    line = _one_error_line(err, "solve")
    for word in words:
        assert word in line, f"{word!r} missing from: {line}"


def test_help_returns_0(capsys) -> None:
    for command in ([], ["statics"], ["solve"], ["validate"], ["reproduce"], ["batch"]):
        assert main([*command, "--help"]) == EXIT_OK
        assert "usage: limbsim" in capsys.readouterr().out


def test_no_or_unknown_command_exits_1(capsys) -> None:
    assert main([]) == EXIT_BAD_INPUT
    assert "required: command" in capsys.readouterr().err
    assert main(["simulate"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "invalid choice: 'simulate'" in err and "solve" in err


def test_solve_json_parses_and_holds(capsys) -> None:
    code, out, _ = _run(capsys, "solve", "--angles", "0", "90", "0", "--load", "30", "--json")
    assert code == EXIT_OK
    data = _strict_json(out)
    assert data["success"] and data["status"] == "OPTIMAL"
    assert max(abs(v) for v in data["residual_Nm"].values()) <= 1e-8
    assert all(v >= 0 for v in data["forces_N"].values())


def test_unholdable_load_exits_2_with_the_largest_load(capsys) -> None:
    code, out, err = _run(capsys, "solve", "--load", "1000", "--json")
    assert code == EXIT_CANNOT_HOLD
    data = _strict_json(out)  # the NaN forces of a failed solve are null, not NaN
    assert data["status"] == "INFEASIBLE" and not data["success"]
    assert all(v is None for v in data["forces_N"].values())
    assert data["objective_value"] is None
    assert 0 < data["max_load_N"] < 1000
    assert "cannot be held" in data["message"]
    assert "Traceback" not in err

    code, out, err = _run(capsys, "solve", "--load", "1000")
    assert code == EXIT_CANNOT_HOLD
    said = re.search(r"largest load this posture can hold along the given direction: "
                     r"(\d+\.\d{3}) N", err)
    assert said, err  # printed to the millinewton; the JSON run's value rounds to within 1 mN
    assert float(said.group(1)) == pytest.approx(data["max_load_N"], abs=1e-3)


def test_posture_that_cannot_hold_its_own_weight_exits_2(capsys) -> None:
    # The paper's routing applied to MoBL-ARMS attachments cannot hold position 3 (README).
    code, out, err = _run(capsys, "solve", "--variant", "paper", "--angles", "0", "90", "0",
                          "--load", "30", "--json")
    assert code == EXIT_CANNOT_HOLD
    data = _strict_json(out)
    assert data["max_load_N"] is None
    assert "Even without the load the posture cannot be held" in data["message"]
    assert main(["solve", "--variant", "paper", "--angles", "0", "90", "0"]) == EXIT_CANNOT_HOLD
    assert "cannot be held even without the load" in capsys.readouterr().err


def test_validate_json_parses(capsys) -> None:
    code, out, _ = _run(capsys, "validate", "--json")
    assert code == EXIT_OK
    data = _strict_json(out)
    assert set(data) == {"anatomical", "anatomical, moving shoulder girdle", "paper", "targets",
                         "reference_inconsistent_steps"}
    assert set(data["targets"]) == {"anatomical", "anatomical, moving shoulder girdle"}
    steps = data["reference_inconsistent_steps"]
    assert {(s["muscle"], s["joint"]) for s in steps} == {
        ("ECRL", "elbow"), ("FCU", "elbow"), ("FPL", "wrist"), ("TRIlong", "shoulder")}
    assert all(abs(s["reference_from_lengths_m"] - s["reference_reported_m"])
               > CONSISTENCY_LIMIT_M for s in steps)
    assert all(isinstance(t["met"], bool) for t in data["targets"]["anatomical"])
    rmse = [c["rmse_m"] for c in data["anatomical"]]
    assert all(v is None or v >= 0 for v in rmse)  # None: no reference curve (NaN in Python)
    assert any(v is not None for v in rmse)


def test_validate_json_has_no_rmse_where_a_muscle_does_not_cross(capsys) -> None:
    """BIClong crosses no wrist: its wrist row says so and carries no round-off 'RMSE'."""
    code, out, _ = _run(capsys, "validate", "--json")
    assert code == EXIT_OK
    rows = {(c["muscle"], c["joint"]): c for c in _strict_json(out)["anatomical"]}
    assert rows[("BIClong", "wrist")]["crosses_joint"] is False
    assert rows[("BIClong", "wrist")]["rmse_m"] is None
    assert rows[("BIClong", "elbow")]["crosses_joint"] is True
    assert rows[("BIClong", "elbow")]["rmse_m"] > 0


# -- batch ---------------------------------------------------------------------------------


def _file(tmp_path: Path, text: str | bytes, name: str = "postures.csv") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


@pytest.mark.parametrize("text, words", [
    ("", ["postures.csv is empty", "expected a header line"]),
    ("\n\n   \n", ["postures.csv is empty"]),
    ("shoulder_deg,elbow_deg,wrist_deg\n", ["has a header", "but no postures"]),
    ("shoulder,elbow,wrist\n0,90,0\n", ["postures.csv line 1 (the header)", "no angle columns",
                                        "shoulder_deg, elbow_deg, wrist_deg", "found columns: "
                                        "shoulder, elbow, wrist"]),
    ("shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n0,x,0\n",
     ["postures.csv line 3, column elbow_deg: 'x' is not a number"]),
    ("shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n\n0,90,1e400x\n",
     ["postures.csv line 4, column wrist_deg: '1e400x' is not a number"]),
    ("shoulder_deg,elbow_deg,wrist_deg\n0,90\n", ["postures.csv line 2: 2 fields",
                                                  "the header has 3"]),
    (b"shoulder_deg,elbow_deg,wrist_deg\n0,\xe990,0\n", ["postures.csv is not UTF-8",
                                                         "save it as UTF-8"]),
])
def test_malformed_batch_file_exits_1_naming_file_line_and_column(capsys, tmp_path, text,
                                                                  words) -> None:
    postures = _file(tmp_path, text)
    out = tmp_path / "results.csv"
    code, _, err = _run(capsys, "batch", "--input", str(postures), "--out", str(out))
    assert code == EXIT_BAD_INPUT
    line = _one_error_line(err, "batch")
    assert str(postures) in line
    for word in words:
        assert word in line, f"{word!r} missing from: {line}"
    assert not out.exists()  # nothing is written before the input is known to be good


def test_batch_input_or_output_that_is_not_a_file_exits_1(capsys, tmp_path) -> None:
    good = _file(tmp_path, "shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n")
    cases = [
        (["--input", str(tmp_path / "missing.csv")], "does not exist"),
        (["--input", str(tmp_path)], "is a directory"),
        (["--input", str(good), "--out", str(tmp_path / "r.txt")], "must end in .csv"),
        (["--input", str(good), "--out", str(tmp_path / "no" / "r.csv")], "does not exist"),
    ]
    folder = tmp_path / "looks_like.csv"
    folder.mkdir()
    cases.append((["--input", str(good), "--out", str(folder)], "is a directory"))
    for args, words in cases:
        if "--out" not in args:
            args = [*args, "--out", str(tmp_path / "r.csv")]
        code, _, err = _run(capsys, "batch", *args)
        assert code == EXIT_BAD_INPUT, (args, err)
        assert words in _one_error_line(err, "batch"), err


def test_batch_rows_that_fail_do_not_stop_the_others(capsys, tmp_path) -> None:
    postures = _file(tmp_path, "posture_id,shoulder_deg,elbow_deg,wrist_deg\n"
                               "1,0,90,0\n2,0,nan,0\n3,0,151,0\n4,0,45,10\n")
    out = tmp_path / "results.csv"
    code, _, err = _run(capsys, "batch", "--input", str(postures), "--out", str(out), "--load",
                        "30")
    assert code == EXIT_OK
    assert err.strip().endswith("4 cases, 2 failed")
    cases = read_results(out).groupby("posture_id").first()
    assert cases.loc[1, "status"] == "OPTIMAL" and cases.loc[4, "status"] == "OPTIMAL"
    assert cases.loc[2, "status"] == "INVALID_INPUT"
    assert "not a finite number" in cases.loc[2, "message"]
    assert cases.loc[3, "status"] == "INVALID_INPUT"
    assert "151.00 deg" in cases.loc[3, "message"] and "[0.0, 150.0] deg" in cases.loc[3, "message"]
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    numbers = [v for row in rows for k, v in row.items() if k not in ("message", "status")]
    assert "nan" not in {v.lower() for v in numbers}  # a NaN is written as an empty cell


# -- render --------------------------------------------------------------------------------


def test_render_bad_options_exit_1_before_any_drawing(capsys, tmp_path) -> None:
    out = tmp_path / "x.png"
    cases = [
        (["--color-by", "stress"], ["invalid choice: 'stress'", "activation", "force"]),
        (["--angles", "0", "200", "0"], ["elbow", "outside its range"]),
        (["--angles", "nan", "90", "0"], ["--angles", "finite"]),
        (["--load", "-1", "--color-by", "force"], ["--load -1.0"]),
        (["--load-at", "nose"], ["Unknown site 'nose'", "hand_end"]),
    ]
    for args, words in cases:
        code, _, err = _run(capsys, "render", "--out", str(out), *args)
        assert code == EXIT_BAD_INPUT, (args, err)
        assert "Traceback" not in err
        for word in words:
            assert word in err, f"{word!r} missing from: {err}"
    assert not out.exists()


# -- reproduce -----------------------------------------------------------------------------


def test_reproduce_writes_the_tables_with_the_papers_numbers(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    code, stdout, _ = _run(capsys, "reproduce", "--out", str(out), "--no-render")
    assert code == EXIT_OK
    names = {"table1.csv", "table1.md", "table3.csv", "table3.md", "table4.csv", "table4.md",
             "table4.png", "table1_forearm.csv", "table1_forearm.md", "table4_forearm.csv",
             "table4_forearm.md", "comparison.md"}
    assert {p.name for p in out.iterdir()} == names  # and no temporary file left beside them
    assert PAPER_BICEPS_F01_N in (out / "table1.csv").read_text()
    assert PAPER_BICEPS_F01_N in (out / "comparison.md").read_text()
    assert (out / "table4.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Table 1" in stdout


def test_reproduce_into_a_file_exits_1(capsys, tmp_path) -> None:
    blocker = _file(tmp_path, "not a folder", "out")
    code, _, err = _run(capsys, "reproduce", "--out", str(blocker), "--no-render")
    assert code == EXIT_BAD_INPUT
    line = _one_error_line(err, "reproduce")
    assert str(blocker) in line and "is a file, not a folder" in line


# -- in a fresh interpreter ----------------------------------------------------------------


def _console_script() -> list[str]:
    """The installed ``limbsim`` script, else the same entry point through this Python."""
    script = Path(sys.executable).with_name("limbsim")
    if script.is_file():
        return [str(script)]
    found = shutil.which("limbsim")
    return [found] if found else [sys.executable, "-c",
                                  "import sys; from limbsim.cli import main; sys.exit(main())"]


def _limbsim(*argv: str, **env: str | None) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    environment.update({k: v for k, v in env.items() if v is not None})
    return subprocess.run([*_console_script(), *argv], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=environment)


def test_console_script_shows_no_traceback_for_bad_input(tmp_path) -> None:
    not_a_folder = _file(tmp_path, "x", "out")
    cases = [
        (["solve", "--angles", "0", "200", "0"], EXIT_BAD_INPUT, "outside its range"),
        (["statics", "--load", "nan"], EXIT_BAD_INPUT, "--load nan"),
        (["batch", "--input", str(tmp_path / "missing.csv"), "--out",
          str(tmp_path / "r.csv")], EXIT_BAD_INPUT, "does not exist"),
        (["reproduce", "--out", str(not_a_folder), "--no-render"], EXIT_BAD_INPUT,
         "is a file, not a folder"),
        (["solve", "--load", "1000"], EXIT_CANNOT_HOLD, "largest load"),
    ]
    for argv, code, words in cases:
        proc = _limbsim(*argv)
        assert proc.returncode == code, (argv, proc.stderr)
        assert "Traceback" not in proc.stderr, proc.stderr
        assert words in proc.stderr, proc.stderr


def test_render_without_a_gl_backend_exits_3_with_an_install_hint(tmp_path) -> None:
    """No backend works: PYOPENGL_PLATFORM names a platform that neither EGL nor OSMesa is,
    which the backend probe honours, as PyOpenGL would."""
    out = tmp_path / "x.png"
    proc = _limbsim("render", "--out", str(out), PYOPENGL_PLATFORM="no-such-platform")
    assert proc.returncode == EXIT_ENVIRONMENT, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "No OpenGL backend" in proc.stderr and INSTALL_HINT in proc.stderr
    assert not out.exists()


def test_a_mistyped_mujoco_gl_breaks_only_rendering(tmp_path) -> None:
    """MuJoCo refuses an unknown MUJOCO_GL at import; limbsim still solves, and render says
    which value is wrong instead of rendering with another backend."""
    solved = _limbsim("solve", "--json", MUJOCO_GL="osmes")
    assert solved.returncode == EXIT_OK, solved.stderr
    assert _strict_json(solved.stdout)["success"]
    out = tmp_path / "x.png"
    proc = _limbsim("render", "--out", str(out), MUJOCO_GL="osmes")
    assert proc.returncode == EXIT_ENVIRONMENT, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "MUJOCO_GL='osmes' is not a backend MuJoCo knows" in proc.stderr
    assert not out.exists()


def test_render_to_a_path_that_cannot_be_written_exits_1(tmp_path) -> None:
    folder = tmp_path / "image.png"
    folder.mkdir()
    proc = _limbsim("render", "--out", str(folder), "--width", "64", "--height", "64")
    if proc.returncode == EXIT_ENVIRONMENT:
        pytest.skip(f"no OpenGL backend here: {proc.stderr.strip()}")
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"cannot write {str(folder)!r}" in proc.stderr
    assert folder.is_dir() and not any(folder.iterdir())
    assert [p.name for p in tmp_path.iterdir()] == ["image.png"]  # no temporary file left


def test_segment_angles_out_of_range_name_the_converted_joint_angles(capsys) -> None:
    from limbsim.cli import EXIT_BAD_INPUT, main

    assert main(["solve", "--angles", "0", "90", "0", "--segment-angles"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "wrist -90.0 deg" in err and "[-70.0, 80.0] deg" in err


def test_statics_prints_every_joint_and_takes_no_balance_option(capsys) -> None:
    """The statics hold for every joint; which ones the muscles balance is solve's option."""
    code, out, _ = _run(capsys, "statics", "--json")
    assert code == EXIT_OK
    assert '"shoulder"' in out and '"elbow"' in out and '"wrist"' in out
    code, _, err = _run(capsys, "statics", "--balance", "elbow")
    assert code == EXIT_BAD_INPUT
    assert "unrecognized arguments: --balance" in err
