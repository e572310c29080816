"""The command line under Ctrl-C, without OSMesa, and with awkward arguments: negative numbers in
any notation, option=value forms, reproduce's folders (found by an adversarial review).

Ctrl-C is a real SIGINT sent to a real ``limbsim`` process; every wait is bounded.
"""

from __future__ import annotations

import ctypes.util
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from limbsim.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_OK, main
from limbsim.interrupt import EXIT_INTERRUPTED

SUBPROCESS_TIMEOUT_S = 240
WAIT_TIMEOUT_S = 120  # longest wait for the moment a signal is sent
POLL_S = 0.01


def _console_script() -> list[str]:
    script = Path(sys.executable).with_name("limbsim")
    if script.is_file():
        return [str(script)]
    found = shutil.which("limbsim")
    if not found:
        pytest.skip("the limbsim console script is not installed")
    return [found]


def _environment(**env: str) -> dict[str, str]:
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    environment.update(env)
    return environment


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _wait_for(condition, proc: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + WAIT_TIMEOUT_S
    while not condition():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"limbsim ended (exit {proc.returncode}) before {what}:\n{out}\n{err}")
        if time.monotonic() > deadline:
            proc.kill()
            proc.communicate()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(POLL_S)


def _interrupt(argv: list[str], condition, what: str, **env: str) -> tuple[int, str, str]:
    """Start ``limbsim argv``, send SIGINT once ``condition(pid)`` holds, return its outcome."""
    proc = subprocess.Popen([*_console_script(), *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=_environment(**env))
    try:
        _wait_for(lambda: condition(proc.pid), proc, what)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=SUBPROCESS_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


def _assert_interrupted(code: int, err: str) -> str:
    assert "Traceback" not in err, err
    assert "KeyboardInterrupt" not in err, err
    assert "Exception ignored" not in err, err
    lines = [ln for ln in err.splitlines() if "interrupted" in ln]
    assert len(lines) == 1, err
    assert err.rstrip().splitlines()[-1] == lines[0], err
    assert code == EXIT_INTERRUPTED, err
    return lines[0]


def _importing(library: str):
    """True while ``pid`` has ``library`` mapped: it is importing (or has imported) it."""
    def check(pid: int) -> bool:
        try:
            return library in Path(f"/proc/{pid}/maps").read_text()
        except OSError:
            return False
    return check


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc (Linux)")
def test_ctrl_c_while_importing_at_startup_exits_130_with_one_line(tmp_path) -> None:
    # mujoco's shared library is loaded by limbsim/__init__ (via limbsim.models.paper_arm.model), long before
    # the command runs; then cvxpy (its _cvxcore) is imported
    for library in ("libmujoco", "_cvxcore"):
        code, _, err = _interrupt(["reproduce", "--out", str(tmp_path / library),
                                   "--no-render"], _importing(library), f"{library} loaded")
        _assert_interrupted(code, err)


def test_ctrl_c_during_render_figures_exits_130_without_traceback(tmp_path) -> None:
    figures = tmp_path / "figs"
    code, _, err = _interrupt(["render", "--figures", str(figures)],
                              lambda pid: any(figures.glob("*.png")), "the first figure",
                              MUJOCO_GL="egl")
    if code == EXIT_ENVIRONMENT:
        pytest.skip(f"EGL is not available here: {err.strip()}")
    _assert_interrupted(code, err)


def test_ctrl_c_during_reproduce_render_says_what_was_written(tmp_path) -> None:
    out = tmp_path / "rep"
    renders = out / "renders"
    code, _, err = _interrupt(["reproduce", "--out", str(out)],
                              lambda pid: any(renders.glob("*.png")), "the first image",
                              MUJOCO_GL="egl")
    if code == EXIT_ENVIRONMENT:
        pytest.skip(f"EGL is not available here: {err.strip()}")
    line = _assert_interrupted(code, err)
    assert line.startswith("limbsim reproduce: interrupted"), line
    assert str(out) in line and "table1.csv" in line and "comparison.md" in line, line
    named = line.split("before it: ")[1].split(";")[0].split(", ")
    assert all((out / name).is_file() for name in named), (line, list(out.rglob("*")))


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None,
                    reason="libOSMesa is installed here: its absence cannot be shown")
@pytest.mark.parametrize("argv", [["render", "--out", "{tmp}/x.png"],
                                  ["reproduce", "--out", "{tmp}/rep"]])
def test_osmesa_missing_is_one_clean_message(tmp_path, argv) -> None:
    argv = [a.format(tmp=tmp_path) for a in argv]
    proc = subprocess.run([*_console_script(), *argv], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=_environment(MUJOCO_GL="osmesa"))
    assert proc.returncode == EXIT_ENVIRONMENT, proc.stderr
    assert "Exception ignored" not in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert "libOSMesa is not installed" in proc.stderr, proc.stderr
    assert ".." not in proc.stderr.replace("...", ""), proc.stderr


def test_error_sentence_has_one_full_stop() -> None:
    from limbsim.render import error_sentence

    text = error_sentence(RuntimeError("Check bool(OSMesaCreateContextExt) before calling."))
    assert f"{text}. Install".count("..") == 0
    assert text.endswith("before calling")


# -- item 5: negative numbers in exponent notation or with a trailing dot --------------------


@pytest.mark.parametrize("argv", [
    ["statics", "--load-dir", "0", "0", "-1e0", "--json"],
    ["statics", "--load-dir", "0", "0", "-1.", "--json"],
    ["statics", "--angles", "-1e1", "90", "0", "--json"],
    ["statics", "--angles", "-1.0E1", "90", "0", "--json"],
])
def test_negative_numbers_in_any_notation_are_values(capsys, argv) -> None:
    code, out, err = _run(capsys, *argv)
    assert code == EXIT_OK, err
    assert "expected 3 arguments" not in err


def test_negative_exponent_angles_read_as_the_same_posture(capsys) -> None:
    import json

    _, plain, _ = _run(capsys, "statics", "--angles", "-10", "90", "0", "--json")
    _, exponent, _ = _run(capsys, "statics", "--angles", "-1e1", "90", "0", "--json")
    assert json.loads(plain)["angles_rad"] == json.loads(exponent)["angles_rad"]


def test_render_reads_negative_exponent_angles(tmp_path) -> None:
    from limbsim.cli.render import _parser

    args = _parser().parse_args(["--out", str(tmp_path / "x.png"), "--angles", "-1e1", "9e1",
                                 "-5."])
    assert args.angles == [-10.0, 90.0, -5.0]


def test_option_equals_form_with_three_values_says_how_to_write_it(capsys) -> None:
    code, _, err = _run(capsys, "statics", "--angles=-1e1", "90", "0")
    assert code == EXIT_BAD_INPUT
    assert "--angles=VALUE gives one value" in err and "--angles -1e1 90 0" in err


def test_an_unknown_option_is_still_refused(capsys) -> None:
    code, _, err = _run(capsys, "statics", "--angles", "-x1", "90", "0")
    assert code == EXIT_BAD_INPUT


# -- item 6: reproduce --out is checked like render's and batch's ---------------------------


def test_reproduce_refuses_an_empty_out(capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, "reproduce", "--out", "", "--no-render")
    assert code == EXIT_BAD_INPUT
    assert "empty" in err
    assert list(tmp_path.iterdir()) == []


def test_reproduce_refuses_a_missing_parent_folder(capsys, tmp_path) -> None:
    target = tmp_path / "nonexist" / "x"
    code, _, err = _run(capsys, "reproduce", "--out", str(target), "--no-render")
    assert code == EXIT_BAD_INPUT
    assert "does not exist" in err and str(target.parent) in err
    assert not target.parent.exists()


def test_reproduce_refuses_a_file_as_out(capsys, tmp_path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("mine")
    code, _, err = _run(capsys, "reproduce", "--out", str(afile), "--no-render")
    assert code == EXIT_BAD_INPUT
    assert "is a file, not a folder" in err
    assert afile.read_text() == "mine"


def test_reproduce_refuses_a_file_as_renders(capsys, tmp_path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("mine")
    code, _, err = _run(capsys, "reproduce", "--out", str(tmp_path / "o"), "--renders",
                        str(afile))
    assert code == EXIT_BAD_INPUT
    assert "--renders" in err and "is a file, not a folder" in err
    assert not (tmp_path / "o").exists()


# -- item 7: CLI wording --------------------------------------------------------------------


def test_slsqp_min_max_tells_the_cli_option(capsys) -> None:
    code, _, err = _run(capsys, "solve", "--solver", "SLSQP", "--objective",
                        "min_max_normalized_force")
    assert code == EXIT_BAD_INPUT
    assert "--solver CLARABEL" in err
    assert "ForceSharingProblem" not in err


def test_dimensionless_objective_prints_without_unit(capsys) -> None:
    code, out, _ = _run(capsys, "solve", "--objective", "F03")
    assert code == EXIT_OK
    line = next(ln for ln in out.splitlines() if ln.startswith("objective value"))
    value = line.split(";")[0].split()
    assert len(value) == 3, line  # "objective value 0.125287", no unit "1"
    code, out, _ = _run(capsys, "solve", "--objective", "F01")
    line = next(ln for ln in out.splitlines() if ln.startswith("objective value"))
    assert line.split(";")[0].split()[-1] != "1" and len(line.split(";")[0].split()) == 4, line


# -- item 9: render echoes the posture and warns of radians read as degrees ------------------


def test_render_warns_and_echoes_the_posture(tmp_path) -> None:
    out = tmp_path / "x.png"
    proc = subprocess.run([*_console_script(), "render", "--out", str(out), "--angles", "0",
                           "1.5708", "0"], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=_environment(MUJOCO_GL="egl"))
    assert "below pi" in proc.stderr and "--radians" in proc.stderr, proc.stderr
    if proc.returncode == EXIT_ENVIRONMENT:
        pytest.skip(f"EGL is not available here: {proc.stderr.strip()}")
    assert proc.returncode == EXIT_OK, proc.stderr
    assert "elbow 1.5708 deg (0.0274156 rad)" in proc.stdout, proc.stdout


def test_render_in_radians_neither_warns_nor_misreads(tmp_path) -> None:
    out = tmp_path / "x.png"
    proc = subprocess.run([*_console_script(), "render", "--out", str(out), "--angles", "0",
                           "1.5708", "0", "--radians"], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=_environment(MUJOCO_GL="egl"))
    assert "below pi" not in proc.stderr, proc.stderr
    if proc.returncode == EXIT_ENVIRONMENT:
        pytest.skip(f"EGL is not available here: {proc.stderr.strip()}")
    assert "elbow 90.0002 deg (1.5708 rad)" in proc.stdout, proc.stdout


def test_reproduce_accepts_renders_inside_the_out_it_creates(tmp_path, monkeypatch) -> None:
    """``--out X --renders X/renders`` with X not yet there: X is created first, so the check of
    --renders' parent must not refuse it (it did, after the folder checks were added)."""
    from limbsim.cli import paper

    out = tmp_path / "new"
    paper._check_output_folder(str(out / "renders"), "--renders", created_first=str(out))
    with pytest.raises(ValueError, match="does not exist"):
        paper._check_output_folder(str(tmp_path / "other" / "renders"), "--renders",
                                 created_first=str(out))


def test_reproduce_command_passes_renders_inside_a_new_out(tmp_path, monkeypatch) -> None:
    """The command line end to end (the reproduction itself replaced by a recorder)."""
    import limbsim.models.paper_arm.reproduce
    from limbsim import cli

    seen = {}

    def record(out, **kwargs):
        seen.update(out=Path(out), **kwargs)
        return Path(out) / "comparison.md"

    monkeypatch.setattr(limbsim.models.paper_arm.reproduce, "reproduce", record)
    out = tmp_path / "fresh"
    code = cli.main(["reproduce", "--out", str(out), "--renders", str(out / "renders")])
    assert code == 0, code
    assert seen["renders_dir"] == out / "renders"
