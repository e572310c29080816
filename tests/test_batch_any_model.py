"""Batches for any MuJoCo model: solve_batch(model=...) and `limbsim batch --model ...`.

The inline model has a hinge (the elbow), a hinge coupled to it (the wrist, not a column) and a
slide (a sled under the shoulder), so the table has a ``_rad`` and an ``_m`` column, a torque
column in N·m and one in N. Each case must equal a single ``PostureSolver.solve`` of the same
posture and loads (the batch adds no physics), hold in MuJoCo (the balance column) and keep the
batch guarantees (record, resume refusals, lock, links, ids, per-case failures, processes).
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import subprocess
import sys

import mujoco
import numpy as np
import pandas as pd
import pytest

import limbsim
from limbsim.studies.batch.study import (BALANCE_COLUMN, INVALID_INPUT, TABLE_COLUMNS, read_postures_csv,
                           read_results, solve_batch)
from limbsim.studies.batch.record import read_record, record_path
from limbsim.cli import main
from limbsim.solve.closed_loop import BALANCE_TOL_NM
from limbsim.model.musculoskeletal import SiteSpec
from limbsim.statics.general import SiteLoad
from limbsim.output.files import OutputLock

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

# A sled (slide along x, range +-0.1 m) carries a forearm on an elbow hinge (range 0..2.5 rad)
# and a hand on a wrist hinge that follows the elbow (wrist = 0.2 elbow). Three muscles on the
# elbow, two on the sled (pushing and pulling along x), a load site at the hand.
SLED_XML = """
<mujoco model="sled arm">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="sled">
      <joint name="sled" type="slide" axis="1 0 0" range="-0.1 0.1" limited="true"/>
      <geom type="box" size="0.05 0.05 0.02" mass="2.0"/>
      <body name="forearm">
        <joint name="elbow" type="hinge" axis="0 -1 0" range="0 2.5" limited="true"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1.5"/>
        <body name="hand" pos="0.3 0 0">
          <joint name="wrist" type="hinge" axis="0 -1 0" range="-1 1" limited="true"/>
          <geom type="sphere" size="0.03" mass="0.4" pos="0.05 0 0"/>
          <site name="palm" pos="0.05 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="wrist_follows_elbow" joint1="wrist" joint2="elbow" polycoef="0 0.2 0 0 0"/>
  </equality>
  <actuator>
    <muscle name="flexor_a" joint="elbow" gear="-0.04" force="400"/>
    <muscle name="flexor_b" joint="elbow" gear="-0.02" force="300"/>
    <muscle name="extensor" joint="elbow" gear="0.03" force="500"/>
    <muscle name="sled_push" joint="sled" gear="-1" force="200"/>
    <muscle name="sled_pull" joint="sled" gear="1" force="200"/>
  </actuator>
</mujoco>
"""
ROUNDOFF_NM = 1e-12  # N·m; balances of equal forces differ at round-off (~1e-16) only
BIG_ID = 2**62 + 1  # above 2**53: kept exactly only if never passed through a float


@pytest.fixture(scope="module")
def sled_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjcf") / "sled.xml"
    path.write_text(SLED_XML)
    return path


@pytest.fixture(scope="module")
def sled(sled_path):
    return limbsim.load_model(sled_path)


def _postures() -> pd.DataFrame:
    return pd.DataFrame({"posture_id": [BIG_ID, -3, 7],
                         "elbow_deg": [30.0, 80.0, 120.0],
                         "sled_m": [0.0, 0.05, -0.02],
                         "load_N": [0.0, 10.0, 20.0],
                         "load_dir_x": [0.0, 0.3, 0.0], "load_dir_y": [0.0, 0.0, 0.0],
                         "load_dir_z": [-1.0, -1.0, -1.0]})


def _cases(table: pd.DataFrame, k: int) -> pd.DataFrame:
    return table.iloc[::k].reset_index(drop=True)


def test_each_case_is_a_single_solve_and_holds_in_mujoco(sled_path, sled):
    result = solve_batch(_postures(), model=sled_path, load_site="palm", objectives=("F02", "F01"))
    table = result.table
    assert tuple(table.columns) == (
        "posture_id", "sled_m", "elbow_rad", "load_N", "load_site", "load_dir_x", "load_dir_y",
        "load_dir_z", "objective", "muscle", "force_N", "activation", "status", "message",
        "residual_Nm", "iterations", "required_torque_sled_N", "required_torque_elbow_Nm",
        "objective_value", "min_load_N", "max_load_N", BALANCE_COLUMN)
    assert result.n_cases == 6 and result.n_failed == 0
    assert result.joint_names == sled.balanced == ("sled", "elbow")
    k = len(sled.muscles)
    cases = _cases(table, k)
    assert cases["posture_id"].tolist() == [BIG_ID, BIG_ID, -3, -3, 7, 7]
    frame = _postures()
    for objective in ("F02", "F01"):
        solver = limbsim.PostureSolver(sled, objective=objective)
        for i, row in frame.iterrows():
            direction = np.array([row.load_dir_x, row.load_dir_y, row.load_dir_z])
            loads = [SiteLoad("palm", tuple(row.load_N * direction / np.linalg.norm(direction)))]
            posture = {"elbow": math.radians(row.elbow_deg), "sled": row.sled_m}
            sol = solver.solve(posture, loads if row.load_N > 0 else [])
            mask = (table["posture_id"] == row.posture_id) & (
                table["objective"] == limbsim.Objective.parse(objective).value)
            block = table[mask]
            assert block["muscle"].tolist() == list(sled.muscle_names)
            np.testing.assert_array_equal(block["force_N"].to_numpy(), sol.forces_N)
            np.testing.assert_array_equal(block["activation"].to_numpy(), sol.activations)
            head = block.iloc[0]
            assert head["elbow_rad"] == math.radians(row.elbow_deg) and head["sled_m"] == row.sled_m
            assert head["required_torque_elbow_Nm"] == sol.required_torque_Nm[1]
            assert head["required_torque_sled_N"] == sol.required_torque_Nm[0]
            # the balance is MuJoCo's own at the same forces; its round-off (~1e-16 N·m) depends
            # on the history of the MjData it ran in, so it is compared at round-off
            assert head[BALANCE_COLUMN] <= BALANCE_TOL_NM
            assert head[BALANCE_COLUMN] == pytest.approx(sol.closed_loop.max_abs_balance_Nm,
                                                         abs=ROUNDOFF_NM)
    # the sideways part of the load is held by the sled's muscles: a non-zero sled force
    assert abs(cases.loc[2, "required_torque_sled_N"]) > 1.0


def test_unnamed_coordinates_stay_at_the_default_and_arrays_work(sled_path, sled):
    named = solve_batch(pd.DataFrame({"elbow_rad": [1.0]}), model=sled_path, loads=0.0)
    assert named.table["sled_m"].iloc[0] == sled.coordinate("sled").default
    array = solve_batch(np.array([[sled.coordinate("sled").default, 1.0]]), model=sled_path,
                        loads=0.0)
    pd.testing.assert_frame_equal(named.table, array.table)
    with pytest.raises(ValueError, match=r"shape \(N, 2\).*sled, elbow"):
        solve_batch(np.array([[1.0, 2.0, 3.0]]), model=sled_path, loads=0.0)


def test_a_bad_row_fails_alone_while_the_others_are_solved(sled_path):
    frame = pd.DataFrame({"elbow_deg": [30.0, 170.0, float("nan"), 60.0],
                          "load_site": ["palm", "palm", "palm", "plam"]})
    result = solve_batch(frame, model=sled_path, loads=10.0)
    cases = result.cases()
    assert cases["status"].tolist() == ["OPTIMAL", INVALID_INPUT, INVALID_INPUT, INVALID_INPUT]
    assert "outside the range of 'elbow'" in cases.loc[1, "message"]
    assert "finite" in cases.loc[2, "message"]
    assert "Unknown site 'plam'" in cases.loc[3, "message"] and "palm" in cases.loc[3, "message"]
    assert cases.loc[1:, BALANCE_COLUMN].isna().all() and result.n_failed == 3


@pytest.mark.parametrize(("column", "message"), [
    ("wrist_deg", "driven by 'elbow'"),
    ("elbo_deg", "elbow"),
    ("sled_deg", "slide joint; name its column sled_m"),
    ("elbow_m", "hinge joint; name its column elbow_deg or _rad"),
])
def test_posture_columns_are_checked_against_the_model(sled_path, column, message):
    with pytest.raises(ValueError, match=message):
        solve_batch(pd.DataFrame({column: [0.1]}), model=sled_path, loads=0.0)


def test_loads_need_a_site_and_paper_options_are_refused(sled_path):
    frame = pd.DataFrame({"elbow_deg": [30.0]})
    with pytest.raises(ValueError, match="give load_site="):
        solve_batch(frame, model=sled_path, loads=10.0)
    with pytest.raises(ValueError, match="variant= and centre_of_mass="):
        solve_batch(frame, model=sled_path, loads=0.0, variant="paper")
    with pytest.raises(ValueError, match="angle_convention"):
        solve_batch(frame, model=sled_path, loads=0.0, angle_convention="segment")
    with pytest.raises(ValueError, match="locked= and sites= apply to a generic"):
        solve_batch(np.zeros((1, 3)), locked=["elbow"])


def test_csv_input_reads_the_models_columns(tmp_path, sled):
    path = tmp_path / "postures.csv"
    path.write_text(f"Posture_ID;elbow_deg;sled_m;note\n{BIG_ID};45;0.01;x\n")
    with pytest.warns(limbsim.studies.batch.study.IgnoredColumnsWarning, match="note"):
        frame = read_postures_csv(path, model=sled)
    assert frame.columns.tolist() == ["posture_id", "elbow_deg", "sled_m"]
    assert frame["posture_id"].iloc[0] == BIG_ID
    path.write_text("elbow_deg,wrist_deg\n45,1\n")
    with pytest.raises(ValueError, match="column wrist_deg.*set 'elbow' instead"):
        read_postures_csv(path, model=sled)


def test_record_resume_and_refusals(tmp_path, sled_path):
    model_file = tmp_path / "model.xml"
    model_file.write_text(SLED_XML)
    out = tmp_path / "results.csv"
    frame = _postures()
    whole = tmp_path / "whole.csv"
    solve_batch(frame, model=model_file, load_site="palm", out=whole)
    first = solve_batch(frame.iloc[:1], model=model_file, load_site="palm", out=out)
    assert first.n_cases == 1
    record = read_record(record_path(out))
    assert record.settings["model"] == str(model_file)
    assert record.settings["model_file_sha256"] == hashlib.sha256(model_file.read_bytes()).hexdigest()
    assert record.settings["balanced"] == ["sled", "elbow"] and record.settings["locked"] == []
    assert record.settings["bounds"] == "physiological"
    resumed = solve_batch(frame, model=model_file, load_site="palm", out=out)
    assert resumed.n_resumed == 1 and resumed.n_cases == 3
    assert out.read_bytes() == whole.read_bytes()  # resumed == uninterrupted, byte for byte

    before = out.read_bytes()
    with pytest.raises(ValueError, match="locked: \\(\\) in the file, \\(sled\\) now"):
        solve_batch(frame, model=model_file, load_site="palm", out=out, locked=["sled"])
    with pytest.raises(ValueError, match="sites: .* now"):
        solve_batch(frame, model=model_file, load_site="palm", out=out,
                    sites=[SiteSpec("tip", "hand", (0.1, 0.0, 0.0))])
    model_file.write_text(SLED_XML.replace('force="500"', 'force="501"'))
    with pytest.raises(ValueError, match=r"model_file_sha256: .* \(the MJCF file was changed\)"):
        solve_batch(frame, model=model_file, load_site="palm", out=out)
    moved = frame.copy()
    moved.loc[0, "elbow_deg"] = 31.0
    model_file.write_text(SLED_XML)
    with pytest.raises(ValueError, match="made from other input.*elbow_rad"):
        solve_batch(moved, model=model_file, load_site="palm", out=out)
    assert out.read_bytes() == before  # every refusal left the file as it was
    redone = solve_batch(frame, model=model_file, load_site="palm", out=out, locked=["sled"],
                         resume=False)
    assert redone.joint_names == ("elbow",) and "required_torque_sled_N" not in redone.table
    assert read_results(out).columns.tolist() == redone.table.columns.tolist()


def test_the_lock_and_links_are_refused(tmp_path, sled_path):
    out = tmp_path / "r.csv"
    frame = pd.DataFrame({"elbow_deg": [30.0]})
    held = OutputLock(out).acquire()
    try:
        with pytest.raises(ValueError, match="pid"):
            solve_batch(frame, model=sled_path, loads=0.0, out=out)
    finally:
        held.release()
    target = tmp_path / "elsewhere.csv"
    target.write_text("keep\n")
    link = tmp_path / "link.csv"
    os.symlink(target, link)
    with pytest.raises(ValueError, match="symbolic link"):
        solve_batch(frame, model=sled_path, loads=0.0, out=link)
    assert target.read_text() == "keep\n"


def test_processes_load_the_recorded_file_and_in_memory_models_stay_in_one(sled_path):
    frame = pd.DataFrame({"elbow_deg": np.linspace(5.0, 140.0, 8)})
    serial = solve_batch(frame, model=sled_path, load_site="palm", loads=(0.0, 10.0))
    parallel = solve_batch(frame, model=sled_path, load_site="palm", loads=(0.0, 10.0),
                           processes=2, chunk_size=3)
    pd.testing.assert_frame_equal(serial.table, parallel.table)
    spec = mujoco.MjSpec.from_string(SLED_XML)
    with pytest.raises(ValueError, match="processes=2 needs a model the worker processes can load"):
        solve_batch(frame, model=spec, load_site="palm", processes=2)
    for source in (spec, mujoco.MjModel.from_xml_string(SLED_XML), limbsim.load_model(sled_path)):
        in_memory = solve_batch(frame, model=source, load_site="palm", loads=(0.0, 10.0),
                                processes="auto")
        pd.testing.assert_frame_equal(serial.table, in_memory.table)


def test_workers_load_the_model_with_its_options_and_refuse_one_changed_in_memory(sled_path):
    """The worker processes load the model as the caller loaded it (locked coordinates, added
    sites; a loaded Model read from a file too) and check it is the caller's
    (limbsim.model.reference.ModelReference): equal tables, and an edit in memory refused by the
    workers naming the file and what to do."""
    frame = pd.DataFrame({"elbow_deg": np.linspace(5.0, 140.0, 6)})
    options = dict(load_site="tip", loads=(0.0, 10.0), locked=["sled"], sites=[SiteSpec(
        "tip", "hand", (0.08, 0.0, 0.0))])
    serial = solve_batch(frame, model=sled_path, **options)
    parallel = solve_batch(frame, model=sled_path, processes=2, chunk_size=2, **options)
    pd.testing.assert_frame_equal(serial.table, parallel.table)
    loaded = limbsim.load_model(sled_path, locked=["sled"], sites=options.pop("sites"))
    del options["locked"]
    from_model = solve_batch(frame, model=loaded, processes=2, chunk_size=2, **options)
    pd.testing.assert_frame_equal(serial.table, from_model.table)
    loaded.mj_model.body_mass[loaded.body_id("hand")] *= 2.0  # changed after loading
    with pytest.raises(ValueError, match=rf"{sled_path.resolve()} loads as another model in this "
                                         rf"worker.*Run the batch with processes=1"):
        solve_batch(frame, model=loaded, processes=2, chunk_size=2, **options)


@needs_myo
def test_a_myoelbow_batch_on_two_processes_equals_one():
    frame = pd.DataFrame({"r_elbow_flex_deg": np.linspace(0.0, 130.0, 6)})
    options = dict(model="myoelbow", load_site="wrist", loads=(0.0, 15.0), objectives=("F02",))
    serial = solve_batch(frame, processes=1, **options)
    pd.testing.assert_frame_equal(serial.table, solve_batch(frame, processes=2, chunk_size=3,
                                                            **options).table)


def test_cli_batch_with_a_model(tmp_path, sled_path, capsys):
    source = tmp_path / "in.csv"
    source.write_text("posture_id,elbow_deg,load_N\n1,30,0\n2,60,10\n3,170,10\n")
    out = tmp_path / "out.csv"
    argv = ["batch", "--model", str(sled_path), "--input", str(source), "--out", str(out),
            "--load-at", "tip", "--add-site", "tip=hand:0.08,0,0", "--lock", "sled",
            "--processes", "1"]
    assert main(argv) == 0
    assert "3 cases, 1 failed" in capsys.readouterr().err
    table = read_results(out)
    cases = _cases(table, 5)
    assert cases["status"].tolist() == ["OPTIMAL", "OPTIMAL", INVALID_INPUT]
    assert "required_torque_sled_N" not in table.columns and (cases["load_site"] == "tip").all()
    assert read_record(record_path(out)).settings["sites"] == ["tip=hand:0.08,0.0,0.0"]
    assert main(argv) == 0  # the same command resumes
    assert main([*argv, "--variant", "paper"]) == 1
    assert "--variant is for the paper's arm" in capsys.readouterr().err
    assert main(["batch", "--input", str(source), "--out", str(tmp_path / "x.csv"), "--lock",
                 "sled"]) == 1
    assert "give --model" in capsys.readouterr().err


def test_cli_batch_from_a_shell(tmp_path, sled_path):
    source = tmp_path / "in.csv"
    source.write_text("elbow_deg,sled_m\n45,0.02\n")
    out = tmp_path / "out.csv"
    command = [sys.executable, "-m", "limbsim.cli", "batch", "--model", str(sled_path), "--input",
               str(source), "--out", str(out), "--load", "0", "--processes", "1"]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "1 cases, 0 failed" in proc.stderr
    assert read_results(out)[BALANCE_COLUMN].iloc[0] <= BALANCE_TOL_NM
    source.write_text("elbow_deg,wrist_deg\n45,1\n")
    proc = subprocess.run([*command[:-2], "--no-resume"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "set 'elbow' instead" in proc.stderr


def test_the_paper_arm_keeps_its_columns():
    result = solve_batch(np.radians([[0.0, 90.0, 0.0]]))
    assert tuple(result.table.columns) == TABLE_COLUMNS and BALANCE_COLUMN not in TABLE_COLUMNS


@needs_myo
def test_myoelbow_batch_0_to_130_degrees_holds_in_mujoco(tmp_path):
    elbow = limbsim.load_model("myoelbow")
    frame = pd.DataFrame({"r_elbow_flex_deg": [0.0, 45.0, 90.0, 130.0]})
    out = tmp_path / "elbow.csv"
    result = solve_batch(frame, model="myoelbow", load_site="wrist", loads=(0.0, 20.0),
                         objectives=("sum_activation_power",), out=out, processes=2, chunk_size=2)
    assert result.n_cases == 8
    table = result.long()
    cases = result.cases()
    solver = limbsim.PostureSolver(elbow, objective="sum_activation_power")
    solved = cases["status"] == "OPTIMAL"
    assert solved[cases["load_N"] == 0.0].all()  # the muscles hold the forearm alone everywhere
    assert (cases.loc[solved, BALANCE_COLUMN] <= BALANCE_TOL_NM).all()
    for _, case in cases[~solved].iterrows():  # a load too heavy: the largest one is held
        assert case["status"] == "INFEASIBLE" and "r_elbow_flex" in case["message"]
        assert 0 < case["max_load_N"] < case["load_N"]
        lighter = solver.solve({"r_elbow_flex": case["r_elbow_flex_rad"]},
                               [limbsim.downward_load(0.99 * case["max_load_N"], "wrist")])
        assert lighter.success
    acts = table.loc[table["status"] == "OPTIMAL", "activation"].to_numpy()
    assert np.all((acts >= -1e-9) & (acts <= 1 + 1e-9))  # physiological bounds, the default
    assert read_record(record_path(out)).settings["model"] == "myoelbow"
    sol = solver.solve({"r_elbow_flex": math.radians(90.0)}, [limbsim.downward_load(20.0, "wrist")])
    block = table[(table["posture_id"] == 2) & (table["load_N"] == 20.0)]
    np.testing.assert_array_equal(block["force_N"].to_numpy(), sol.forces_N)
