"""Tests of the safety of batch outputs (issue 10, items 1-3 and 5).

- Resume is only a continuation of the same batch: the results file's settings record names
  the settings it was made with; a resume with other settings, other input rows under the same
  ids, or fewer cases is refused with a message naming what changed (``resume=False`` /
  ``--no-resume`` recomputes); cases that failed for a reason a retry can change are re-solved.
- One batch at a time per output: a second run on a locked output fails naming the run that
  holds it (two real processes); the lock dies with its holder.
- No write follows a symbolic link, no output overwrites the input, an output that is a
  directory is refused before any case is solved.
- ``PostureSolver.solve(out=DIR)`` over an earlier run's folder, interrupted, leaves the
  earlier run whole (never its messages.json beside new, truncated arrays).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from limbsim import cli
from limbsim.studies.batch.study import read_results, solve_batch
from limbsim.statics.batched import PointLoadArray
from limbsim.models.paper_arm.model import load_model
from limbsim.solve.posture_solver import PostureSolver

MODEL = load_model()
K = MODEL.n_muscles
RUN_TIMEOUT_S = 180.0  # generous: a fresh interpreter imports cvxpy and MuJoCo (~2 s) first
POLL_S = 0.002  # how often the lock test looks at the streaming file


def _postures(n: int, seed: int = 0) -> np.ndarray:
    """(n, 3) joint angles, rad, inside the joint ranges."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(0.1, 2.4, n),
                            rng.uniform(-1.0, 1.0, n)])


def _postures_csv(path: Path, elbows_deg: list[float], first_id: int = 0) -> Path:
    lines = ["posture_id,shoulder_deg,elbow_deg,wrist_deg"]
    lines += [f"{first_id + i},0,{e},0" for i, e in enumerate(elbows_deg)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _batch(*argv: str) -> tuple[int, str]:
    """``limbsim batch`` in this process: (exit code, stderr)."""
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = cli.main(["batch", *map(str, argv)])
    return code, err.getvalue()


# --------------------------------------------------------------------------- item 1: stale


@pytest.mark.parametrize("option, value, named", [
    ("--load-at", "elbow_centre", "load_site"),
    ("--bounds", "physiological", "bounds"),
    ("--variant", "paper", "variant"),
    ("--balance", "shoulder elbow wrist", "balanced"),
])
def test_a_resume_with_other_settings_is_refused_naming_them(tmp_path: Path, option: str,
                                                             value: str, named: str) -> None:
    postures = _postures_csv(tmp_path / "ok.csv", [90, 45])
    out = tmp_path / "r.csv"
    assert _batch("--input", postures, "--out", out, "--load", "30")[0] == 0
    before = out.read_bytes()
    code, err = _batch("--input", postures, "--out", out, "--load", "30", option,
                       *value.split())
    assert code == 1, err
    assert named in err and "--no-resume" in err, err
    assert out.read_bytes() == before  # the old results are kept, not mixed with new ones
    assert not out.with_name("r.csv.partial.csv").exists()

    code, err = _batch("--input", postures, "--out", out, "--load", "30", option,
                       *value.split(), "--no-resume")
    assert code == 0, err
    table = read_results(out)
    assert len(table) == 2 * K
    if named == "load_site":
        assert set(table["load_site"]) == {"elbow_centre"}  # recomputed with the new site
    assert json.loads(out.with_name("r.csv.settings.json").read_text())  # the new record


def test_the_results_file_records_its_settings(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    solve_batch(_postures(2), loads=(30.0,), bounds="physiological", variant="paper",
                balanced=("shoulder", "elbow", "wrist"), out=out)
    record = json.loads(out.with_name("r.csv.settings.json").read_text(encoding="utf-8"))
    settings = record["settings"]
    assert settings["bounds"] == "physiological" and settings["variant"] == "paper"
    assert settings["balanced"] == ["shoulder", "elbow", "wrist"]
    assert settings["solver"] == "CLARABEL" and "limbsim_version" in settings
    assert record["muscles"] == list(MODEL.muscle_names)


def test_a_resume_with_other_input_rows_under_the_same_ids_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    first = _postures_csv(tmp_path / "a.csv", [90, 45])
    other = _postures_csv(tmp_path / "b.csv", [90, 60])  # id 1: another elbow angle
    assert _batch("--input", first, "--out", out)[0] == 0
    before = out.read_bytes()
    code, err = _batch("--input", other, "--out", out)
    assert code == 1
    assert "posture_id 1" in err and "elbow_rad" in err and "--no-resume" in err, err
    assert out.read_bytes() == before


def test_cases_absent_from_the_new_input_do_not_stay_in_the_output(tmp_path: Path) -> None:
    q = _postures(4, seed=4)
    out = tmp_path / "r.csv"
    solve_batch(q, loads=(30.0,), out=out)
    before = out.read_bytes()
    with pytest.raises(ValueError, match=r"2 cases .*not ask for.*posture_id 2.*resume=False"):
        solve_batch(q[:2], loads=(30.0,), out=out)
    assert out.read_bytes() == before
    shrunk = solve_batch(q[:2], loads=(30.0,), out=out, resume=False)
    assert shrunk.n_cases == 2
    assert sorted(set(read_results(out)["posture_id"])) == [0, 1]


def test_a_resume_may_add_cases_of_the_same_batch(tmp_path: Path) -> None:
    q = _postures(4, seed=4)
    out = tmp_path / "r.csv"
    solve_batch(q[:3], loads=(30.0,), out=out)
    grown = solve_batch(q, loads=(0.0, 30.0), objectives=("F02", "F01"), out=out)
    assert grown.n_resumed == 3 and grown.n_cases == 16
    fresh = tmp_path / "fresh.csv"
    solve_batch(q, loads=(0.0, 30.0), objectives=("F02", "F01"), out=fresh)
    assert out.read_bytes() == fresh.read_bytes()


def test_failed_cases_are_retried_on_resume(tmp_path: Path) -> None:
    q = _postures(3, seed=1)
    out = tmp_path / "r.csv"
    solve_batch(q, loads=(30.0, 5000.0), out=out)  # 5000 N: INFEASIBLE, an answer, kept
    good = out.read_bytes()
    lines = good.decode().split("\n")
    # case 0 (first K rows) as a solver failure would have left it
    lines[1:1 + K] = [line.replace(",OPTIMAL,", ",SOLVER_ERROR,") for line in lines[1:1 + K]]
    out.write_bytes("\n".join(lines).encode())
    assert b"SOLVER_ERROR" in out.read_bytes()
    resumed = solve_batch(q, loads=(30.0, 5000.0), out=out)
    assert resumed.n_retried == 1 and resumed.n_resumed == 5
    assert out.read_bytes() == good


def test_a_results_file_without_a_settings_record_is_not_resumed(tmp_path: Path) -> None:
    q = _postures(2)
    out = tmp_path / "r.csv"
    solve_batch(q, out=out)
    out.with_name("r.csv.settings.json").unlink()  # e.g. a file made by an earlier limbsim
    before = out.read_bytes()
    with pytest.raises(ValueError, match="no settings record.*resume=False"):
        solve_batch(q, out=out, bounds="physiological")
    assert out.read_bytes() == before


# --------------------------------------------------------------------------- item 2: lock


def _wait_until_stopped(pid: int) -> None:
    """Wait until the kernel shows `pid` stopped ('T' in /proc/<pid>/stat): SIGSTOP takes effect
    only when the process next leaves the kernel, so a write() it is inside still lands."""
    stat = Path(f"/proc/{pid}/stat")
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while time.monotonic() < deadline:
        state = stat.read_text().rsplit(")", 1)[1].split()[0]
        if state == "T":
            return
        time.sleep(POLL_S)
    raise AssertionError(f"pid {pid} is not stopped {RUN_TIMEOUT_S} s after SIGSTOP")


def test_a_second_run_on_the_same_output_exits_1_naming_the_first(tmp_path: Path) -> None:
    """Two real processes: the first is stopped (SIGSTOP) while it writes; the second must not
    touch the output. Killing the first releases the lock; the output then resumes whole."""
    postures = _postures_csv(tmp_path / "p.csv", list(np.linspace(10, 130, 100)))
    out = tmp_path / "r.csv"
    streaming = tmp_path / "r.csv.partial.csv"
    argv = ["batch", "--input", str(postures), "--out", str(out), "--load", "0", "20", "40"]
    limbsim_cli = [sys.executable, "-m", "limbsim.cli"]
    first = subprocess.Popen([*limbsim_cli, *argv], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + RUN_TIMEOUT_S
        while time.monotonic() < deadline and first.poll() is None:
            if streaming.exists() and streaming.read_bytes().count(b"\n") > K:
                break
            time.sleep(POLL_S)
        os.kill(first.pid, signal.SIGSTOP)
        assert first.poll() is None, f"the first run ended too soon: {first.stderr.read()}"
        _wait_until_stopped(first.pid)  # kill() returns before a write in flight has finished
        rows_before = streaming.read_bytes()

        second = subprocess.run([*limbsim_cli, *argv], capture_output=True, text=True,
                                timeout=RUN_TIMEOUT_S)
        assert second.returncode == 1, second.stderr
        assert f"pid {first.pid}" in second.stderr and "started" in second.stderr
        with pytest.raises(ValueError, match=f"pid {first.pid}"):  # the API says the same
            solve_batch(_postures(1), out=out)
        assert streaming.read_bytes() == rows_before  # nothing written beside the first run
        assert not out.exists()
    finally:
        first.kill()
        first.wait(timeout=30)
        first.stderr.close()
    # the lock died with its holder: the next run resumes the killed run's rows
    again = subprocess.run([*limbsim_cli, *argv], capture_output=True, text=True,
                           timeout=RUN_TIMEOUT_S)
    assert again.returncode == 0, again.stderr
    table = read_results(out)
    assert len(table) == 300 * K and not table.duplicated(
        ["posture_id", "load_N", "objective", "muscle"]).any()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv", "r.csv", "r.csv.settings.json"]


# --------------------------------------------------------------------------- item 3: links


@pytest.mark.parametrize("suffix", [".partial.csv", ".settings.json", ".lock", ""])
def test_no_output_file_is_written_through_a_symbolic_link(tmp_path: Path, suffix: str) -> None:
    postures = _postures_csv(tmp_path / "p.csv", [90])
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    link = tmp_path / f"res.csv{suffix}"
    link.symlink_to(victim)
    code, err = _batch("--input", postures, "--out", tmp_path / "res.csv", "--no-resume")
    assert code == 1 and "symbolic link" in err and str(link) in err, err
    assert victim.read_text() == "precious\n"
    assert link.is_symlink()


# --------------------------------------------------------------------------- item 5: paths


def test_out_equal_to_the_input_is_refused(tmp_path: Path) -> None:
    postures = _postures_csv(tmp_path / "p.csv", [90, 45])
    text = postures.read_text()
    for argv in (["--out", postures, "--no-resume"], ["--out", postures]):
        code, err = _batch("--input", postures, *argv)
        assert code == 1 and "input" in err, err
        assert postures.read_text() == text


def test_an_out_that_is_a_directory_is_refused_before_any_case_is_solved(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    postures = _postures_csv(tmp_path / "p.csv", [90, 45])
    (tmp_path / "r.csv").mkdir()

    solved = []
    real_solve = PostureSolver.solve

    def counted(self, *args, **kwargs):
        solved.append(1)
        return real_solve(self, *args, **kwargs)

    monkeypatch.setattr(PostureSolver, "solve", counted)
    code, err = _batch("--input", postures, "--out", tmp_path / "r.csv")
    assert code == 1 and "is a directory" in err, err
    assert not solved  # refused before the first case
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv", "r.csv"]


def test_an_interrupted_solve_leaves_an_earlier_folder_whole(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    solver = PostureSolver(MODEL, objective="F02")
    run = tmp_path / "run"
    q_old = _postures(6, seed=7)
    loads_old = [PointLoadArray.downward(np.full(len(q_old), 10.0))]
    old = solver.solve(q_old, loads_old, chunk_size=2, out=run, batched=False)
    old_forces = np.array(old.forces_N)
    old_files = sorted(p.name for p in run.iterdir())
    del old

    real_chunk = PostureSolver._reference_chunk
    calls = []

    def interrupted(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_chunk(self, *args, **kwargs)

    monkeypatch.setattr(PostureSolver, "_reference_chunk", interrupted)
    q_new = _postures(10, seed=8)
    with pytest.raises(KeyboardInterrupt):
        solver.solve(q_new, [PointLoadArray.downward(np.full(len(q_new), 20.0))],
                          chunk_size=2, out=run, batched=False)
    assert sorted(p.name for p in run.iterdir()) == old_files  # nothing half-written left
    messages = json.loads((run / "messages.json").read_text())
    assert "messages" in messages
    for name in old_files:
        if name.endswith(".npy"):
            assert np.load(run / name, allow_pickle=False).shape[0] == len(q_old), name
    np.testing.assert_array_equal(np.load(run / "forces_N.npy"), old_forces)
