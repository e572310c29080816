"""Tests of limbsim.studies.batch.study's input side and worker processes: posture ids kept exactly, the
default load, postures files with other header case, extra columns or other separators, and
parallel batches under SIGKILL, Ctrl-C and a dying worker (real subprocesses and signals,
each bounded in time)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from limbsim import cli
from limbsim.cli.common import _paper_defaults
from limbsim.studies.batch.study import (
    DEFAULT_LOAD_N,
    IgnoredColumnsWarning,
    _auto_processes,
    read_postures_csv,
    read_results,
    solve_batch,
)
from limbsim.statics.mechanics import downward_load
from limbsim.models.paper_arm.model import load_model
from limbsim.solve.posture_solver import PostureSolver
from processes import alive as _alive
from processes import children as _children
from processes import wait_until


def _wait_until(condition, timeout_s: float, what: str) -> None:
    wait_until(condition, timeout_s, what, poll_s=0.1)


FORCE_TOL_N = 1e-9  # the batch runs the same PostureSolver code on the same inputs
START_TIMEOUT_S = 120.0  # a child batch imports cvxpy and MuJoCo and starts 2 workers (~5 s
                         # alone; the test machine is shared)
EXIT_TIMEOUT_S = 60.0  # for processes to end after a signal (they should within a second)

MODEL = load_model()
K = MODEL.n_muscles

INT64_MAX = 2**63 - 1
INT64_MIN = -(2**63)
# 2**53 + 1 is the first integer that a float64 cannot hold: through a float it becomes 2**53
BIG_IDS = (2**53 + 1, 2**53, INT64_MAX, INT64_MIN)


def _write(tmp_path: Path, text: str, name: str = "postures.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _run_cli(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
             *argv: str) -> tuple[int, str]:
    code = cli.main(["batch", *argv])
    return code, capsys.readouterr().err


# --------------------------------------------------------------------------- posture ids


def test_large_posture_ids_are_kept_exactly_from_file_to_results(tmp_path: Path) -> None:
    lines = "".join(f"{i},0,{40 + 10 * n},0\n" for n, i in enumerate(BIG_IDS))
    path = _write(tmp_path, "posture_id,shoulder_deg,elbow_deg,wrist_deg\n" + lines)
    frame = read_postures_csv(path)
    assert frame["posture_id"].tolist() == list(BIG_IDS)
    out = tmp_path / "results.csv"
    result = solve_batch(frame, out=out)
    assert result.n_cases == len(BIG_IDS) and result.success
    written = [line.split(",", 1)[0] for line in out.read_text().splitlines()[1::K]]
    assert written == [str(i) for i in BIG_IDS]
    assert read_results(out)["posture_id"].iloc[::K].tolist() == list(BIG_IDS)
    again = solve_batch(frame, out=out)  # resume matches the exact ids: nothing re-solved
    assert again.n_resumed == len(BIG_IDS)


def test_large_posture_ids_in_a_dataframe_are_kept_exactly() -> None:
    frame = pd.DataFrame({"posture_id": np.array(BIG_IDS, dtype=np.int64),
                          "elbow_deg": [40.0, 50.0, 60.0, 70.0], "shoulder_deg": 0.0,
                          "wrist_deg": 0.0})
    table = solve_batch(frame).table
    assert table["posture_id"].iloc[::K].tolist() == list(BIG_IDS)
    as_text = frame.astype({"posture_id": str})  # ids as text are parsed exactly too
    assert solve_batch(as_text).table["posture_id"].iloc[::K].tolist() == list(BIG_IDS)


@pytest.mark.parametrize("cell, words", [
    ("1e20", ["'1e20' is outside the int64 range", "use smaller ids"]),
    (str(INT64_MAX + 1), [f"'{INT64_MAX + 1}' is outside the int64 range"]),
    (str(INT64_MIN - 1), [f"'{INT64_MIN - 1}' is outside the int64 range"]),
    ("1e999999999", ["'1e999999999' is outside the int64 range"]),
    ("inf", ["'inf' is not an integer"]),
    ("2.5", ["'2.5' is not an integer"]),
])
def test_posture_id_outside_int64_is_a_clear_error(tmp_path: Path, capsys, monkeypatch,
                                                   cell: str, words: list[str]) -> None:
    path = _write(tmp_path, f"posture_id,shoulder_deg,elbow_deg,wrist_deg\n1,0,90,0\n"
                            f"{cell},0,80,0\n")
    with pytest.raises(ValueError, match="line 3, column posture_id"):
        read_postures_csv(path)
    code, err = _run_cli(capsys, monkeypatch, "--input", str(path), "--out",
                         str(tmp_path / "r.csv"))
    assert code == 1 and "Traceback" not in err
    for word in words:
        assert word in err, err


@pytest.mark.parametrize("ids, match", [
    ([float(2**53 + 2), 1.0], "float above 2\\*\\*53"),  # its neighbours share that float
    ([2**64, 1], "outside the int64 range"),
    ([True, 1], "True is not an integer"),
])
def test_posture_ids_that_cannot_be_kept_exactly_are_refused(ids, match) -> None:
    frame = pd.DataFrame({"posture_id": pd.Series(ids, dtype=object),
                          "shoulder_deg": 0.0, "elbow_deg": [90.0, 80.0], "wrist_deg": 0.0})
    with pytest.raises(ValueError, match=match):
        solve_batch(frame)


# --------------------------------------------------------------------------- default load


def test_the_default_load_is_the_one_of_limbsim_solve() -> None:
    solve_args = cli.build_parser().parse_args(["solve", "--angles", "0", "90", "0"])
    _paper_defaults(solve_args)  # --load-at's default depends on --model: the paper arm's here
    assert DEFAULT_LOAD_N == solve_args.load == 30.0 and solve_args.load_at == "hand_end"
    q = np.radians([[0.0, 90.0, 0.0], [10.0, 60.0, 10.0]])
    table = solve_batch(q).table
    assert (table["load_N"] == solve_args.load).all()
    assert (table["load_site"] == solve_args.load_at).all()
    solver = PostureSolver(MODEL, objective="F02")
    for i, angles in enumerate(q):
        expected = solver.solve(angles, [downward_load(solve_args.load)]).sharing.forces_N
        got = table["force_N"].to_numpy()[i * K:(i + 1) * K]
        np.testing.assert_allclose(got, expected, rtol=0, atol=FORCE_TOL_N)


def test_the_batch_command_without_load_uses_the_default(tmp_path, capsys, monkeypatch) -> None:
    path = _write(tmp_path, "shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n")
    out = tmp_path / "r.csv"
    code, err = _run_cli(capsys, monkeypatch, "--input", str(path), "--out", str(out))
    assert code == 0, err
    assert read_results(out)["load_N"].unique().tolist() == [DEFAULT_LOAD_N]


# --------------------------------------------------------------------------- postures files

REFERENCE_TEXT = ("posture_id,shoulder_deg,elbow_deg,wrist_deg,load_N\n"
                  "3,0,90,0,30\n5,10,45.5,-10,12.5\n")


@pytest.mark.parametrize("text", [
    "Posture_ID,Shoulder_Deg,ELBOW_DEG,wrist_DEG,Load_n\n3,0,90,0,30\n5,10,45.5,-10,12.5\n",
    "posture_id;shoulder_deg;elbow_deg;wrist_deg;load_N\n3;0;90;0;30\n5;10;45.5;-10;12.5\n",
    "posture_id\tshoulder_deg\telbow_deg\twrist_deg\tload_N\n3\t0\t90\t0\t30\n"
    "5\t10\t45.5\t-10\t12.5\n",
    " POSTURE_ID ; Shoulder_deg ; elbow_deg ; wrist_deg ; load_n \n"
    "3;0;90;0;30\n5;10;45.5;-10;12.5\n",
])
def test_header_case_and_separator_do_not_matter(tmp_path: Path, text: str) -> None:
    reference = read_postures_csv(_write(tmp_path, REFERENCE_TEXT, "reference.csv"))
    frame = read_postures_csv(_write(tmp_path, text))
    pd.testing.assert_frame_equal(frame, reference)


def test_extra_columns_are_ignored_with_a_note(tmp_path, capsys, monkeypatch) -> None:
    path = _write(tmp_path, "subject,shoulder_deg,elbow_deg,wrist_deg,comment\n"
                            "S1,0,90,0,first try\nS2,10,45.5,-10,\n")
    with pytest.warns(IgnoredColumnsWarning, match="ignoring column.*subject, comment"):
        frame = read_postures_csv(path)
    assert list(frame.columns) == ["shoulder_deg", "elbow_deg", "wrist_deg"]
    assert frame["elbow_deg"].tolist() == [90.0, 45.5]
    out = tmp_path / "r.csv"
    code, err = _run_cli(capsys, monkeypatch, "--input", str(path), "--out", str(out))
    assert code == 0
    assert "limbsim batch: note:" in err and "ignoring column(s) subject, comment" in err
    assert err.strip().endswith("2 cases, 0 failed")


def test_extra_dataframe_columns_are_ignored_with_a_warning() -> None:
    frame = pd.DataFrame({"Shoulder_Rad": [0.0], "elbow_rad": [1.5], "WRIST_RAD": [0.0],
                          "note": ["x"]})
    with pytest.warns(IgnoredColumnsWarning, match="ignoring column.*note") as record:
        result = solve_batch(frame)
    assert result.success and result.table["elbow_rad"].iloc[0] == 1.5
    assert record[0].filename == __file__  # the warning points at the caller


def test_the_same_column_twice_in_other_case_is_an_error(tmp_path: Path) -> None:
    path = _write(tmp_path, "shoulder_deg,elbow_deg,ELBOW_DEG,wrist_deg\n0,90,90,0\n")
    with pytest.raises(ValueError, match="repeats column.*elbow_deg.*without regard to case"):
        read_postures_csv(path)


@pytest.mark.parametrize("text, words", [
    ("shoulder;elbow;wrist\n0;90;0\n", ["no angle columns", "semicolon-separated"]),
    ("shoulder_deg;elbow_deg;wrist_deg\n0;90;0;5\n", ["line 2: 4 fields", "semicolon-separated"]),
    ("shoulder_deg;elbow_deg;wrist_deg\n0;90,5;0\n", ["'90,5' is not a number",
                                                      "decimal comma"]),
    ("shoulder_deg|elbow_deg|wrist_deg\n0|90|0\n", ["no angle columns", "comma-separated",
                                                    "shoulder_deg|elbow_deg|wrist_deg"]),
])
def test_format_errors_name_the_separator(tmp_path: Path, text: str, words: list[str]) -> None:
    with pytest.raises(ValueError) as info:
        read_postures_csv(_write(tmp_path, text))
    for word in words:
        assert word in str(info.value), str(info.value)


# --------------------------------------------------------------------------- processes


def test_auto_processes_solves_a_small_batch_in_this_process(monkeypatch) -> None:
    import limbsim.studies.batch.study as batch
    import limbsim.studies.batch.run as batch_run

    def no_pool(*args, **kwargs):
        raise AssertionError("a pool was started for a small batch")

    monkeypatch.setattr(batch, "_run_parallel", no_pool)
    q = np.radians([[0.0, 90.0, 0.0], [0.0, 60.0, 10.0]])
    auto = solve_batch(q, processes="auto")
    pd.testing.assert_frame_equal(auto.table, solve_batch(q, processes=1).table)
    assert _auto_processes(10, "reference") == 1 and _auto_processes(10, "fast") == 1
    many = _auto_processes(10**7, "reference")
    assert many == batch_run._available_cores()


def test_the_command_says_when_processes_do_not_pay(tmp_path, capsys, monkeypatch) -> None:
    import limbsim.studies.batch.study as batch

    path = _write(tmp_path, "shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n")
    monkeypatch.setattr(batch, "_run_parallel", lambda *a: (c for c in ()))  # only the note
    code, err = _run_cli(capsys, monkeypatch, "--input", str(path), "--out",
                         str(tmp_path / "r.csv"), "--processes", "2")
    assert "--processes 1 (or auto) is faster here" in err and "1 case(s)" in err
    parser = cli.build_parser()
    assert parser.parse_args(["batch", "--input", "p.csv", "--out", "r.csv"]).processes == "auto"
    assert parser.parse_args(["batch", "--input", "p.csv", "--out", "r.csv",
                              "--processes", "AUTO"]).processes == "auto"
    code, err = _run_cli(capsys, monkeypatch, "--input", str(path), "--out",
                         str(tmp_path / "r.csv"), "--processes", "two")
    assert code == 1 and "'two' is not an integer >= 1 or 'auto'" in err


def _complete_cases(partial: Path) -> int:
    return max(0, partial.read_bytes().count(b"\n") - 1) // K if partial.exists() else 0


def _start_batch(tmp_path: Path, processes: int) -> tuple[subprocess.Popen, Path, Path]:
    """A command-line batch far too long to finish (20 000 cases), in its own session (so a
    signal to its process group reaches it and its workers, as Ctrl-C in a terminal does),
    once at least one chunk is on disk."""
    rng = np.random.default_rng(1)
    n = 20000
    q = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(0.1, 2.4, n),
                         rng.uniform(-1.0, 1.0, n)])
    postures = tmp_path / "postures.csv"
    pd.DataFrame(q, columns=["shoulder_rad", "elbow_rad", "wrist_rad"]).to_csv(postures,
                                                                               index=False)
    out = tmp_path / "results.csv"
    partial = tmp_path / "results.csv.partial.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "limbsim.cli", "batch", "--input", str(postures), "--out",
         str(out), "--processes", str(processes), "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"})
    try:
        _wait_until(lambda: _complete_cases(partial) > 0 or proc.poll() is not None,
                    START_TIMEOUT_S, "the first finished chunk")
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    assert proc.poll() is None, proc.communicate()
    return proc, out, partial


needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="lists child processes through Linux /proc")


@needs_proc
def test_sigkill_of_a_parallel_batch_ends_its_workers_and_resource_tracker(tmp_path) -> None:
    proc, _, _ = _start_batch(tmp_path, processes=2)
    children = _children(proc.pid)
    try:
        assert len(children) == 3, children  # two workers and multiprocessing's tracker
        proc.kill()
        proc.communicate(timeout=EXIT_TIMEOUT_S)
        _wait_until(lambda: not any(_alive(c) for c in children), EXIT_TIMEOUT_S,
                    "the workers and the resource tracker to exit after their parent died")
    finally:
        for c in children:  # never leave them behind, even when the test fails
            if _alive(c):
                os.kill(c, signal.SIGKILL)


@needs_proc
@pytest.mark.parametrize("processes", [1, 2])
def test_ctrl_c_says_what_was_kept_and_how_to_resume(tmp_path, processes: int) -> None:
    proc, out, partial = _start_batch(tmp_path, processes)
    children = _children(proc.pid)
    try:
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends on Ctrl-C
        _, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
        assert proc.returncode == 130, err
        assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
        kept = _complete_cases(partial)
        assert kept > 0
        assert (f"limbsim batch: interrupted. {kept} finished case(s) are kept in "
                f"{str(partial)!r}. Run the same command again to resume") in err, err
        assert not out.exists()
        _wait_until(lambda: not any(_alive(c) for c in children), EXIT_TIMEOUT_S,
                    "the workers to exit after Ctrl-C")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for c in children:
            if _alive(c):
                os.kill(c, signal.SIGKILL)


@needs_proc
def test_a_dying_worker_gives_a_clear_message(tmp_path) -> None:
    proc, out, partial = _start_batch(tmp_path, processes=2)
    children = _children(proc.pid)
    try:
        workers = [c for c in children
                   if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text()]
        assert len(workers) == 2, children
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
        assert proc.returncode == 4, err
        assert "Traceback" not in err and "__main__" not in err, err
        assert "a worker process stopped abruptly" in err
        assert "finished case(s) are kept in" in err and "Run the same command again" in err
        _wait_until(lambda: not any(_alive(c) for c in children), EXIT_TIMEOUT_S,
                    "the other worker to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for c in children:
            if _alive(c):
                os.kill(c, signal.SIGKILL)


def test_worker_death_in_the_api_raises_batch_worker_died(monkeypatch) -> None:
    """The API raises BatchWorkerDied (a RuntimeError) naming the cases, not BrokenProcessPool."""
    import limbsim.studies.batch.study as batch
    import limbsim.studies.batch.run as batch_run

    monkeypatch.setattr(batch_run, "_solve_chunk", _die)
    q = np.radians([[0.0, 90.0, 0.0], [0.0, 60.0, 10.0]])
    with pytest.raises(batch.BatchWorkerDied, match="stopped abruptly.*posture_id 0..0"):
        solve_batch(q, processes=2, chunk_size=1)


def _die(*args):  # in place of batch_run._solve_chunk(settings, cases)
    os._exit(9)


def test_empty_trailing_columns_of_a_spreadsheet_export_are_ignored(tmp_path: Path) -> None:
    path = _write(tmp_path, "shoulder_deg,elbow_deg,wrist_deg,,\n0,90,0,,\n10,45,0,,\n")
    with pytest.warns(IgnoredColumnsWarning, match=r"\(unnamed\), \(unnamed\)"):
        frame = read_postures_csv(path)
    assert list(frame.columns) == ["shoulder_deg", "elbow_deg", "wrist_deg"]
    assert frame["elbow_deg"].tolist() == [90.0, 45.0]
