"""A batch's working files, its SIGTERM, its resume messages (found by an adversarial review).

- 1: ``--out`` may not be another output's working file, and a batch whose working file was
  replaced by another program while it ran does not report success (two real processes).
- 4: SIGTERM of a real ``limbsim batch`` says what was kept and how to resume, exit 143.
- 7: messages: the resume hint names ``--no-resume`` on the command line and ``resume=False``
  in the API; a non-regular ``--input`` is named as such; ``--out R.CSV`` is accepted; the
  lock message's start time reads ``YYYY-MM-DD HH:MM:SS UTC``.
- 10: a resume under another backend than the file's is refused, naming both.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from limbsim import cli
from limbsim.studies.batch.study import read_results, solve_batch
from limbsim.models.paper_arm.model import load_model
from limbsim.output.files import OutputInUseError, OutputLock
from processes import alive as _alive
from processes import children as _children
from processes import wait_until as _wait_until

K = load_model().n_muscles
START_TIMEOUT_S = 120.0  # a child batch imports cvxpy and MuJoCo (and may start workers) first
EXIT_TIMEOUT_S = 60.0  # for a process to end after a signal or an error (it should in ~1 s)
LIMBSIM_CLI = [sys.executable, "-m", "limbsim.cli"]
needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="lists child processes through Linux /proc")


def _postures_csv(path: Path, n: int, seed: int = 1) -> Path:
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(0.1, 2.4, n),
                         rng.uniform(-1.0, 1.0, n)])
    pd.DataFrame(q, columns=["shoulder_rad", "elbow_rad", "wrist_rad"]).to_csv(path, index=False)
    return path


def _batch(*argv: object) -> tuple[int, str]:
    """``limbsim batch`` in this process: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = cli.main(["batch", *map(str, argv)])
    return code, err.getvalue()


def _complete_cases(partial: Path) -> int:
    return max(0, partial.read_bytes().count(b"\n") - 1) // K if partial.exists() else 0


@contextlib.contextmanager
def _running_batch(tmp_path: Path, n_postures: int, processes: int = 1):
    """A real ``limbsim batch`` on ``r.csv``, yielded once a chunk is on disk; always ended."""
    postures = _postures_csv(tmp_path / "big.csv", n_postures)
    out = tmp_path / "r.csv"
    partial = tmp_path / "r.csv.partial.csv"
    proc = subprocess.Popen(
        [*LIMBSIM_CLI, "batch", "--input", str(postures), "--out", str(out), "--processes",
         str(processes), "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    children: list[int] = []
    try:
        _wait_until(lambda: _complete_cases(partial) > 0 or proc.poll() is not None,
                    START_TIMEOUT_S, "the first finished chunk")
        assert proc.poll() is None, proc.communicate()
        children = _children(proc.pid)
        yield proc, out, partial, children
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=EXIT_TIMEOUT_S)
        for c in children:
            if _alive(c):
                os.kill(c, signal.SIGKILL)


# --------------------------------------------------------------------------- finding 1


def test_out_may_not_be_the_working_file_of_a_running_batch(tmp_path: Path) -> None:
    """Two real processes: a second batch aimed at the first one's working file is refused
    (even with --no-resume) and the first one's file is left alone."""
    small = _postures_csv(tmp_path / "small.csv", 2, seed=2)
    with _running_batch(tmp_path, 20000) as (proc, _, partial, _children_):
        inode = partial.stat().st_ino
        second = subprocess.run([*LIMBSIM_CLI, "batch", "--input", str(small), "--out",
                                 str(partial), "--no-resume", "--processes", "1"],
                                capture_output=True, text=True, timeout=START_TIMEOUT_S)
        assert second.returncode == 1, second.stderr
        assert "working file" in second.stderr and str(partial) in second.stderr, second.stderr
        assert "--no-resume" not in second.stderr  # it must not suggest the way to wipe it
        assert partial.stat().st_ino == inode and _complete_cases(partial) > 0
        assert proc.poll() is None


@pytest.mark.parametrize("name", ["x.csv.partial.csv", "X.CSV.PARTIAL.CSV"])
def test_out_named_like_a_working_file_is_refused_in_the_api(tmp_path: Path, name: str) -> None:
    with pytest.raises(ValueError, match="working file"):
        solve_batch(np.radians([[0.0, 90.0, 0.0]]), out=tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_a_batch_whose_working_file_was_replaced_does_not_report_success(tmp_path: Path) -> None:
    """Two real processes: another program replaces the running batch's working file; the batch
    must stop with an error naming it (exit 1), not print "N cases, 0 failed" over other data."""
    foreign = tmp_path / "foreign.csv"
    with _running_batch(tmp_path, 3000) as (proc, out, partial, _children_):
        header = partial.read_bytes().split(b"\n", 1)[0] + b"\n"
        foreign.write_bytes(header)
        replacer = subprocess.run([sys.executable, "-c", "import os, sys; "
                                   "os.replace(sys.argv[1], sys.argv[2])", str(foreign),
                                   str(partial)], capture_output=True, text=True, timeout=60)
        assert replacer.returncode == 0, replacer.stderr
        _, err = proc.communicate(timeout=START_TIMEOUT_S)
        assert proc.returncode == 1, err
        assert "cases, 0 failed" not in err and "Traceback" not in err, err
        assert str(partial) in err and "replaced" in err, err
        assert not out.exists()
        assert partial.read_bytes() == header  # the other program's file is not touched


# --------------------------------------------------------------------------- finding 4


@needs_proc
@pytest.mark.parametrize("processes", [1, 2])
def test_sigterm_says_what_was_kept_and_how_to_resume(tmp_path: Path, processes: int) -> None:
    with _running_batch(tmp_path, 20000, processes) as (proc, out, partial, children):
        os.kill(proc.pid, signal.SIGTERM)  # `kill PID`, as a scheduler or systemd stops a job
        _, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
        assert proc.returncode == 143, err
        assert "Traceback" not in err, err
        kept = _complete_cases(partial)
        assert kept > 0
        assert (f"limbsim batch: terminated (SIGTERM). {kept} finished case(s) are kept in "
                f"{str(partial)!r}. Run the same command again to resume") in err, err
        assert not out.exists()
        _wait_until(lambda: not any(_alive(c) for c in children), EXIT_TIMEOUT_S,
                    "the workers to exit after SIGTERM")


# --------------------------------------------------------------------------- finding 7


def test_the_resume_hint_names_the_option_of_the_caller(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    out.write_text("a,b\n1,2\n", encoding="utf-8")  # an unrelated CSV
    postures = _postures_csv(tmp_path / "p.csv", 1)
    code, err = _batch("--input", postures, "--out", out, "--processes", "1")
    assert code == 1 and "--no-resume" in err and "resume=False" not in err, err
    with pytest.raises(ValueError) as api:
        solve_batch(np.radians([[0.0, 90.0, 0.0]]), out=out)
    assert "resume=False" in str(api.value) and "--no-resume" not in str(api.value)
    assert out.read_text(encoding="utf-8") == "a,b\n1,2\n"


@pytest.mark.skipif(not Path("/dev/null").exists(), reason="needs /dev/null")
def test_a_non_regular_input_file_is_named_as_such(tmp_path: Path) -> None:
    code, err = _batch("--input", "/dev/null", "--out", tmp_path / "r.csv")
    assert code == 1 and "does not exist" not in err, err
    assert "'/dev/null' is not a regular file" in err, err
    assert list(tmp_path.iterdir()) == []


def test_out_suffix_is_matched_without_regard_to_case(tmp_path: Path) -> None:
    postures = _postures_csv(tmp_path / "p.csv", 2)
    code, err = _batch("--input", postures, "--out", tmp_path / "R.CSV", "--processes", "1")
    assert code == 0, err
    assert len(read_results(tmp_path / "R.CSV")) == 2 * K


def test_the_lock_message_gives_the_start_time_once_in_utc(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    with OutputLock(out), pytest.raises(OutputInUseError) as busy:
        OutputLock(out).acquire()  # a second open file description: flock refuses it
    message = str(busy.value)
    assert re.search(r"started \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC,", message), message
    assert "Z UTC" not in message


# --------------------------------------------------------------------------- finding 10


def test_a_resume_under_another_backend_is_refused_naming_both(tmp_path: Path) -> None:
    q = np.radians([[0.0, 90.0, 0.0], [0.0, 60.0, 10.0]])
    out = tmp_path / "r.csv"
    solve_batch(q, out=out)
    before = out.read_bytes()
    with pytest.raises(ValueError, match="backend: 'reference' in the file, 'fast' now"):
        solve_batch(q, out=out, backend="fast")
    assert out.read_bytes() == before
    code, err = _batch("--input", _postures_csv(tmp_path / "p.csv", 2), "--out",
                       tmp_path / "s.csv", "--processes", "1")
    assert code == 0, err
    code, err = _batch("--input", tmp_path / "p.csv", "--out", tmp_path / "s.csv",
                       "--processes", "1", "--backend", "fast")
    assert code == 1 and "--backend reference" in err, err
