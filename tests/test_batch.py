"""Tests of limbsim.studies.batch.study: the batch against a loop of single solves, failures as rows,
parallel = serial, streaming to CSV with resume after truncation and after a real SIGKILL,
input checking (arrays, DataFrames, postures CSV files) and the ``batch`` command."""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from limbsim import cli
from limbsim.studies.batch.study import (
    CASE_KEY,
    INVALID_INPUT,
    STATUS_VALUES,
    TABLE_COLUMNS,
    BatchResult,
    read_postures_csv,
    read_results,
    solve_batch,
)
from limbsim.statics.mechanics import downward_load
from limbsim.models.paper_arm.model import Variant, joint_to_segment_angles, load_model
from limbsim.sharing import Objective
from limbsim.solve.posture_solver import PostureSolver

# Tolerances, each with its reason.
FORCE_TOL_N = 1e-9  # the batch runs the same PostureSolver code on the same inputs: only
                    # float round-off could differ, and it does not (the check is exact in
                    # practice; 1e-9 N is the contract)
KILL_TIMEOUT_S = 90.0  # generous: the child imports cvxpy (~2 s) before its first chunk

MODEL = load_model()
MUSCLES = MODEL.muscle_names
K = len(MUSCLES)


def _postures(n: int, seed: int = 0) -> np.ndarray:
    """(n, 3) joint angles, rad, inside the joint ranges (shoulder 0..60, elbow 6..137,
    wrist -57..57 deg)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(0.1, 2.4, n),
                            rng.uniform(-1.0, 1.0, n)])


def _cases(result: BatchResult) -> pd.DataFrame:
    return result.cases().set_index(list(CASE_KEY))


# --------------------------------------------------------------------------- against a loop


def test_batch_equals_loop_of_single_posture_solves() -> None:
    q = _postures(10)
    loads = (0.0, 30.0)
    objectives = ("F02", "F01")
    result = solve_batch(q, loads=loads, objectives=objectives, chunk_size=7)
    assert result.n_cases == 10 * 2 * 2
    assert tuple(result.table.columns) == TABLE_COLUMNS
    assert len(result.table) == result.n_cases * K

    table = result.table
    row = 0
    for i, angles in enumerate(q):
        for load in loads:
            for objective in objectives:
                solver = PostureSolver(MODEL, objective=objective)
                sol = solver.solve(angles, [downward_load(load)] if load else [])
                block = table.iloc[row:row + K]
                row += K
                assert (block["posture_id"] == i).all()
                assert (block["load_N"] == load).all()
                assert (block["objective"] == sol.sharing.objective.value).all()
                assert list(block["muscle"]) == list(MUSCLES)
                assert (block["status"] == sol.status.name).all()
                np.testing.assert_allclose(block["force_N"], sol.forces_N, rtol=0,
                                           atol=FORCE_TOL_N)
                np.testing.assert_allclose(block["activation"], sol.activations, rtol=0,
                                           atol=FORCE_TOL_N)
                np.testing.assert_allclose(
                    block.iloc[0][[f"required_torque_{j}_Nm" for j in MODEL.joint_names]]
                    .to_numpy(dtype=float), sol.statics.required_torque_Nm, rtol=0, atol=1e-12)
                assert block.iloc[0]["residual_Nm"] == pytest.approx(
                    np.max(np.abs(sol.sharing.residual_Nm)), abs=1e-12)
                assert block.iloc[0]["iterations"] == sol.sharing.iterations
                assert block.iloc[0][list(TABLE_COLUMNS[1:4])].to_numpy(
                    dtype=float) == pytest.approx(angles, abs=0)
    assert result.n_failed == 0 and result.success


def test_model_options_reach_the_solver() -> None:
    q = _postures(3, seed=6)
    result = solve_batch(q, loads=10.0, variant=Variant.PAPER, balanced=["elbow"],
                         bounds="physiological", objectives=Objective.SUM_SQUARED_FORCE)
    paper = load_model("paper")
    solver = PostureSolver(paper, objective="F01", balanced=("elbow",), bounds="physiological")
    for i, angles in enumerate(q):
        sol = solver.solve(angles, [downward_load(10.0)])
        block = result.table.iloc[i * K:(i + 1) * K]
        assert (block["status"] == sol.status.name).all()
        np.testing.assert_allclose(block["force_N"], sol.forces_N, rtol=0, atol=FORCE_TOL_N)


def test_views_are_labelled_by_case_and_muscle() -> None:
    result = solve_batch(_postures(3), loads=(0.0, 30.0), objectives=("F02", "F03"))
    forces = result.forces("F02")
    assert forces.shape == (6, K)
    assert list(forces.columns) == list(MUSCLES)
    assert forces.index.names == ["posture_id", "load_N"]
    both = result.forces()
    assert both.index.names == ["posture_id", "load_N", "objective"]
    assert both.loc[(1, 30.0, "sum_cubed_stress"), "BIClong"] == forces.loc[(1, 30.0), "BIClong"]

    wide = result.wide()
    assert len(wide) == result.n_cases == 12
    assert "force_N.BIClong" in wide and "activation.FDSI" in wide and "muscle" not in wide
    long = result.table
    pick = long[(long.posture_id == 2) & (long.load_N == 30.0)
                & (long.objective == "sum_squared_normalized_force") & (long.muscle == "BRA")]
    wide_pick = wide[(wide.posture_id == 2) & (wide.load_N == 30.0)
                     & (wide.objective == "sum_squared_normalized_force")]
    assert wide_pick["force_N.BRA"].item() == pick["force_N"].item()
    assert result.activations("F03").shape == (6, K)
    with pytest.raises(ValueError, match="No case used objective 'sum_squared_force'"):
        result.forces("F01")


# --------------------------------------------------------------------------- failures are rows


def test_failed_rows_are_recorded_and_the_others_go_on() -> None:
    q = _postures(4)
    q[1, 1] = math.radians(200.0)  # elbow beyond its 150 deg limit
    q[2, 0] = math.nan
    result = solve_batch(q, loads=(30.0, 5000.0))
    cases = _cases(result)
    assert set(cases["status"]) <= set(STATUS_VALUES)

    bad_angle = cases.loc[(1, 30.0, "sum_cubed_stress")]
    assert bad_angle["status"] == INVALID_INPUT
    assert "elbow" in bad_angle["message"] and "outside its range" in bad_angle["message"]
    assert cases.loc[(2, 30.0, "sum_cubed_stress"), "status"] == INVALID_INPUT
    assert "not a finite number" in cases.loc[(2, 30.0, "sum_cubed_stress"), "message"]

    for i in (0, 3):
        assert cases.loc[(i, 30.0, "sum_cubed_stress"), "status"] == "OPTIMAL"
        heavy = cases.loc[(i, 5000.0, "sum_cubed_stress")]
        assert heavy["status"] == "INFEASIBLE"
        assert "cannot be held" in heavy["message"]
        assert 0 < heavy["max_load_N"] < 5000.0
        assert math.isfinite(heavy["required_torque_elbow_Nm"])  # statics were computed

    failed = result.failed()
    assert len(failed) == result.n_failed == 6  # 2 bad postures x 2 loads + 2 heavy loads
    forces = result.forces("F02")
    assert forces.loc[(0, 30.0)].notna().all()
    assert forces.loc[(1, 30.0)].isna().all() and forces.loc[(0, 5000.0)].isna().all()


def test_bad_per_row_inputs_are_invalid_rows() -> None:
    frame = pd.DataFrame({
        "posture_id": [10, 11, 12, 13, 14],
        "shoulder_deg": [0.0, 0.0, 0.0, 0.0, 0.0],
        "elbow_deg": [90.0, "abc", 90.0, 90.0, 90.0],
        "wrist_deg": [0.0, 0.0, 0.0, 0.0, 0.0],
        "load_N": [30.0, 30.0, -5.0, 30.0, 30.0],
        "load_site": ["hand_end", "hand_end", "hand_end", "nowhere", "hand_com"],
    })
    cases = _cases(solve_batch(frame))
    status = cases["status"].droplevel([1, 2])
    message = cases["message"].droplevel([1, 2])
    assert list(status) == ["OPTIMAL", INVALID_INPUT, INVALID_INPUT, INVALID_INPUT, "OPTIMAL"]
    assert message[11] == "Column elbow_deg: 'abc' is not a number."
    assert "Load -5.0 N" in message[12]
    assert "Unknown site 'nowhere'" in message[13]


# --------------------------------------------------------------------------- input forms


def test_degree_segment_and_per_row_load_inputs_match_the_array_form() -> None:
    q = _postures(4, seed=1)
    reference = solve_batch(q, loads=(20.0,)).table
    deg = pd.DataFrame(np.degrees(q), columns=["shoulder_deg", "elbow_deg", "wrist_deg"])
    seg = pd.DataFrame(joint_to_segment_angles(q), columns=["arm_rad", "forearm_rad",
                                                           "hand_rad"])
    for frame in (deg, seg):
        table = solve_batch(frame, loads=20.0).table
        np.testing.assert_allclose(table["force_N"], reference["force_N"], rtol=0, atol=1e-6)
    seg_array = solve_batch(joint_to_segment_angles(q), loads=20.0, angle_convention="segment")
    np.testing.assert_allclose(seg_array.table["force_N"], reference["force_N"], atol=1e-6)

    per_row = pd.DataFrame(q, columns=["shoulder_rad", "elbow_rad", "wrist_rad"]).assign(
        posture_id=[7, 3, 5, 1], load_N=20.0, load_dir_x=0.0, load_dir_y=0.0, load_dir_z=-2.0)
    table = solve_batch(per_row).table
    assert list(table["posture_id"].unique()) == [7, 3, 5, 1]
    assert (table["load_dir_z"] == -1.0).all()  # directions are normalised
    np.testing.assert_array_equal(table["force_N"], reference["force_N"])


@pytest.mark.parametrize("postures, kwargs, match", [
    (np.zeros((4, 2)), {}, r"shape \(N, 3\).*got shape \(4, 2\)"),
    (np.zeros(3), {}, r"got shape \(3,\)"),
    (np.zeros((0, 3)), {}, "postures is empty"),
    ([["a", "b", "c"]], {}, "not numeric"),
    (pd.DataFrame(columns=["shoulder_rad", "elbow_rad", "wrist_rad"]), {}, "has no rows"),
    (pd.DataFrame({"shoulder": [0.0], "elbow": [1.0], "wrist": [0.0]}), {},
     "has no angle columns.*found columns: shoulder, elbow, wrist"),
    (pd.DataFrame({"shoulder_rad": [0.0], "elbow_rad": [1.0]}), {}, "lacks column.*wrist_rad"),
    (pd.DataFrame({"shoulder_rad": [0.0], "elbow_deg": [1.0], "wrist_rad": [0.0]}), {},
     "mixes angle column sets"),
    (pd.DataFrame({"shoulder_rad": [0.0, 0.1], "elbow_rad": [1.0, 1.0],
                   "wrist_rad": [0.0, 0.0], "posture_id": [4, 4]}), {}, "repeated: 4"),
    (pd.DataFrame({"shoulder_rad": [0.0], "elbow_rad": [1.0], "wrist_rad": [0.0],
                   "load_N": [3.0]}), {"loads": (5.0,)}, "ambiguous"),
    (pd.DataFrame({"shoulder_rad": [0.0], "elbow_rad": [1.0], "wrist_rad": [0.0]}),
     {"angle_convention": "segment"}, "contradicts the columns"),
    (np.zeros((1, 3)), {"objectives": ("F02", "F09")}, "Unknown objective 'F09'"),
    (np.zeros((1, 3)), {"objectives": ("F02", "sum_cubed_stress")}, "more than once"),
    (np.zeros((1, 3)), {"objectives": ()}, "objectives is empty"),
    (np.zeros((1, 3)), {"loads": (-1.0,)}, "not finite non-negative"),
    (np.zeros((1, 3)), {"load_site": "foot"}, "Unknown site 'foot'"),
    (np.zeros((1, 3)), {"balanced": ("knee",)}, "Unknown joint 'knee'"),
    (np.zeros((1, 3)), {"processes": 0}, "processes must be an integer >= 1"),
    (np.zeros((1, 3)), {"keep_in_memory": False}, "needs out="),
    (np.zeros((1, 3)), {"out": "results.txt"}, "must end in .csv or .parquet"),
])
def test_whole_batch_errors_name_expected_and_got(postures, kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        solve_batch(postures, **kwargs)


def test_parquet_without_pyarrow_is_a_clear_error(tmp_path: Path, monkeypatch) -> None:
    found = importlib.util.find_spec  # pyarrow made absent, whether or not it is installed
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a, **k: None if name == "pyarrow" else found(name, *a, **k))
    with pytest.raises(ValueError, match="needs pyarrow.*pip install pyarrow"):
        solve_batch(np.zeros((1, 3)), out=tmp_path / "r.parquet")
    assert not (tmp_path / "r.parquet").exists()


@pytest.mark.skipif(importlib.util.find_spec("pyarrow") is None,
                    reason="pyarrow is not installed; .parquet output needs it")
def test_parquet_round_trip_and_resume(tmp_path: Path) -> None:
    q = _postures(4)
    reference = solve_batch(q, loads=(0.0, 30.0)).table
    out = tmp_path / "r.parquet"
    first = solve_batch(q[:2], loads=(0.0, 30.0), out=out)
    assert first.n_cases == 4 and not out.with_name("r.parquet.partial.csv").exists()
    second = solve_batch(q, loads=(0.0, 30.0), out=out)
    assert second.n_resumed == 4
    pd.testing.assert_frame_equal(second.table, reference)
    pd.testing.assert_frame_equal(read_results(out), reference)


# --------------------------------------------------------------------------- processes


def test_two_processes_equal_one() -> None:
    q = _postures(8, seed=2)
    q[3, 2] = 3.0  # wrist out of range: failures travel through the pool too
    kwargs = dict(loads=(0.0, 30.0, 5000.0), objectives=("F02", "F03"), chunk_size=5)
    serial = solve_batch(q, processes=1, **kwargs)
    parallel = solve_batch(q, processes=2, **kwargs)
    pd.testing.assert_frame_equal(parallel.table, serial.table)
    assert (parallel.n_cases, parallel.n_failed) == (serial.n_cases, serial.n_failed)


# --------------------------------------------------------------------------- streaming


def test_streamed_csv_equals_in_memory_table(tmp_path: Path) -> None:
    q = _postures(5)
    q[0, 1] = -1.0
    memory = solve_batch(q, loads=(0.0, 30.0, 5000.0), chunk_size=4)
    out = tmp_path / "results.csv"
    streamed = solve_batch(q, loads=(0.0, 30.0, 5000.0), chunk_size=4, out=out)
    pd.testing.assert_frame_equal(streamed.table, memory.table)
    pd.testing.assert_frame_equal(read_results(out), memory.table)
    text = out.read_text(encoding="utf-8")
    assert text.splitlines()[0] == ",".join(TABLE_COLUMNS)
    assert text.endswith("\n") and text.count("\n") == 1 + memory.n_cases * K

    flat = solve_batch(q, loads=(0.0, 30.0, 5000.0), out=out, keep_in_memory=False)
    assert flat.table is None and flat.n_resumed == flat.n_cases == memory.n_cases
    pd.testing.assert_frame_equal(flat.long(), memory.table)
    assert len(flat.failed()) == memory.n_failed == flat.n_failed


@pytest.mark.parametrize("cut", ["half_line", "mid_case", "header_only", "partial_header"])
def test_resume_after_truncation_gives_the_uninterrupted_file(tmp_path: Path, cut: str) -> None:
    q = _postures(6, seed=3)
    kwargs = dict(loads=(0.0, 30.0), objectives=("F02", "F01"), chunk_size=3)
    full = tmp_path / "full.csv"
    solve_batch(q, out=full, **kwargs)
    data = full.read_bytes()
    lines = data.split(b"\n")
    if cut == "half_line":  # 2 complete cases, then half a line
        kept = b"\n".join(lines[:1 + 2 * K]) + b"\n" + lines[1 + 2 * K][:40]
    elif cut == "mid_case":  # 3 complete cases and 5 complete lines of the fourth
        kept = b"\n".join(lines[:1 + 3 * K + 5]) + b"\n"
    elif cut == "header_only":
        kept = lines[0] + b"\n"
    else:
        kept = lines[0][:20]
    part = tmp_path / "part.csv"
    part.write_bytes(kept)
    # the settings record travels with the file (a file without one is not resumed)
    (tmp_path / "part.csv.settings.json").write_bytes(
        (tmp_path / "full.csv.settings.json").read_bytes())

    resumed = solve_batch(q, out=part, **kwargs)
    assert part.read_bytes() == data
    table = read_results(part)
    keys = table.drop_duplicates(list(CASE_KEY))[list(CASE_KEY)]
    assert len(keys) == resumed.n_cases == 6 * 2 * 2
    assert len(table) == resumed.n_cases * K  # every case once, each with all its muscles
    assert resumed.n_resumed == {"half_line": 2, "mid_case": 3}.get(cut, 0)


def test_resume_keeps_the_finished_cases_of_the_same_batch(tmp_path: Path) -> None:
    # (other input under the same ids, or fewer cases, is refused: tests/test_batch_output.py)
    q = _postures(4, seed=4)
    out = tmp_path / "r.csv"
    first = solve_batch(q[:3], loads=(30.0,), out=out)
    grown = solve_batch(q, loads=(30.0,), out=out)
    assert grown.n_resumed == 3 and grown.n_cases == 4
    pd.testing.assert_frame_equal(grown.table.iloc[:3 * K], first.table)


def test_existing_foreign_file_is_not_overwritten_on_resume(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    out.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(ValueError, match="not a limbsim batch results file.*resume=False"):
        solve_batch(np.zeros((1, 3)), out=out)
    assert out.read_text() == "a,b,c\n1,2,3\n"
    solve_batch(np.array([[0.0, 1.0, 0.0]]), out=out, resume=False)
    assert read_results(out)["posture_id"].tolist() == [0] * K


def test_killed_batch_resumes_without_loss_or_duplicates(tmp_path: Path) -> None:
    """SIGKILL a real run once the file has some chunks, resume, compare byte for byte."""
    n_postures, loads, chunk = 100, (0.0, 20.0, 40.0), 4  # 300 cases, 75 chunks
    killed = tmp_path / "killed.csv"
    streaming = tmp_path / "killed.csv.partial.csv"  # rows stream here; killed.csv is the result
    child = textwrap.dedent(f"""
        import numpy as np
        from limbsim.studies.batch.study import solve_batch
        rng = np.random.default_rng(5)
        n = {n_postures}
        q = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(0.1, 2.4, n),
                             rng.uniform(-1.0, 1.0, n)])
        np.save({str(tmp_path / "q.npy")!r}, q)
        solve_batch(q, loads={loads!r}, out={str(killed)!r}, chunk_size={chunk}, progress=False)
    """)
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    wanted_lines = 1 + 3 * chunk * K  # header and three chunks
    deadline = time.monotonic() + KILL_TIMEOUT_S
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if streaming.exists() and streaming.read_bytes().count(b"\n") >= wanted_lines:
                break
            time.sleep(0.002)
        assert proc.poll() is None, f"the child ended before it was killed: {proc.stderr.read()}"
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()
    rows_at_kill = streaming.read_bytes().count(b"\n") - 1
    assert K * 3 * chunk <= rows_at_kill < 300 * K  # partial output, not a finished file
    assert not killed.exists()  # nothing that looks complete carries the result's name

    q = np.load(tmp_path / "q.npy")
    resumed = solve_batch(q, loads=loads, out=killed, chunk_size=chunk)
    assert resumed.n_resumed >= 3 * chunk and resumed.n_cases == 300
    reference = tmp_path / "reference.csv"
    solve_batch(q, loads=loads, out=reference, chunk_size=chunk)
    assert killed.read_bytes() == reference.read_bytes()
    assert not streaming.exists()
    table = read_results(killed)
    assert not table.duplicated(list(CASE_KEY) + ["muscle"]).any()
    assert len(table) == 300 * K


def test_progress_bar_goes_to_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    solve_batch(_postures(2), progress=True)
    assert "2/2" in capsys.readouterr().err
    solve_batch(_postures(2))  # auto: off for small batches
    assert capsys.readouterr().err == ""


# --------------------------------------------------------------------------- postures CSV


def _write(tmp_path: Path, text: str, name: str = "postures.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_read_postures_csv_returns_a_frame_the_batch_accepts(tmp_path: Path) -> None:
    path = _write(tmp_path, "posture_id,shoulder_deg,elbow_deg,wrist_deg,load_N,load_site\n"
                            "3,0,90,0,30,hand_end\n\n5, 10, 45.5, -10 ,0,hand_com\n")
    frame = read_postures_csv(path)
    assert list(frame.columns) == ["posture_id", "shoulder_deg", "elbow_deg", "wrist_deg",
                                   "load_N", "load_site"]
    assert frame["posture_id"].tolist() == [3, 5] and frame["posture_id"].dtype == np.int64
    assert frame["elbow_deg"].tolist() == [90.0, 45.5]
    result = solve_batch(frame)
    assert result.n_cases == 2 and result.success


@pytest.mark.parametrize("text, match", [
    ("", "postures.csv is empty; expected a header line"),
    ("\n  \n", "postures.csv is empty"),
    ("shoulder_deg,elbow_deg,wrist_deg\n", "has a header .* but no postures"),
    ("shoulder_deg,elbow_deg,wrist\n0,90,0\n", "lacks column.*wrist_deg.*found columns: "
                                               "shoulder_deg, elbow_deg, wrist"),
    ("shoulder_deg,elbow_deg,elbow_deg,wrist_deg\n0,90,90,0\n", "repeats column.*elbow_deg"),
    ("shoulder_deg,elbow_deg,wrist_deg\n" + "0,90,0\n" * 5 + "0,abc,0\n",
     "postures.csv line 7, column elbow_deg: 'abc' is not a number"),
    ("shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n0,,0\n",
     "postures.csv line 3, column elbow_deg: '' is not a number"),
    ("shoulder_deg,elbow_deg,wrist_deg\n0,90\n", r"line 2: 2 fields, but the header has 3"),
    ("posture_id,shoulder_deg,elbow_deg,wrist_deg\n1.5,0,90,0\n",
     "line 2, column posture_id: '1.5' is not an integer"),
])
def test_read_postures_csv_errors_name_file_line_and_column(tmp_path: Path, text: str,
                                                            match: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ValueError, match=match):
        read_postures_csv(path)


def test_read_postures_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        read_postures_csv(tmp_path / "nope.csv")


# --------------------------------------------------------------------------- command line


def test_batch_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    postures = _write(tmp_path, "shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n0,170,0\n0,45,10\n")
    out = tmp_path / "results.csv"
    argv = ["batch", "--input", str(postures), "--out", str(out), "--objective", "F02", "F01",
            "--load", "0", "30"]
    assert cli.main(argv) == 0
    assert capsys.readouterr().err.strip().endswith("12 cases, 4 failed")  # elbow 170 deg
    table = read_results(out)
    assert len(table) == 12 * K and set(table["objective"]) == {"sum_cubed_stress",
                                                                "sum_squared_force"}
    assert cli.main(argv) == 0  # resumed: nothing left to solve, same file
    assert capsys.readouterr().err.strip() == "12 cases, 4 failed"
    pd.testing.assert_frame_equal(read_results(out), table)

    bad = _write(tmp_path, "shoulder_deg,elbow_deg,wrist_deg\n0,x,0\n", "bad.csv")
    assert cli.main(["batch", "--input", str(bad), "--out", str(out)]) == 1
    assert "bad.csv line 2, column elbow_deg: 'x' is not a number" in capsys.readouterr().err
    assert cli.main(["batch", "--input", str(postures), "--out", str(out),
                     "--objective", "F9"]) == 1
    assert "Unknown objective 'F9'" in capsys.readouterr().err


def test_the_batch_command_on_a_plain_parser() -> None:
    from limbsim.cli import batch as cli_batch

    parser = argparse.ArgumentParser()
    cli_batch.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["batch", "--input", "p.csv", "--out", "r.csv", "--load", "5",
                              "--load", "10", "--processes", "2"])
    assert args.load == [5.0, 10.0] and args.processes == 2 and args.objective is None


def test_fast_backend_equals_the_reference_backend() -> None:
    """The batched fast path (dual Newton) against the per-case cvxpy reference."""
    q = _postures(12, seed=11)
    q[3, 1] = 5.0  # out of range: recorded as INVALID_INPUT by both
    kwargs = dict(loads=(0.0, 30.0, 2000.0), objectives=("F01", "F02", "F03"))
    ref = solve_batch(q, **kwargs).table
    fast = solve_batch(q, backend="fast", **kwargs).table
    assert list(fast["status"]) == list(ref["status"])
    ok = ref["status"] == "OPTIMAL"
    assert ok.any() and (~ok).any()
    np.testing.assert_allclose(fast.loc[ok, "force_N"], ref.loc[ok, "force_N"], atol=1e-3)
    np.testing.assert_allclose(fast.loc[ok, "objective_value"], ref.loc[ok, "objective_value"],
                               rtol=1e-6)
    np.testing.assert_allclose(fast["max_load_N"], ref["max_load_N"], rtol=1e-9)
