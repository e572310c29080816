"""Input refused before solving: a default posture outside a range, absurd site offsets and loads, repeated names, loose numbers in a postures file."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import limbsim
from limbsim import SiteSpec
from limbsim.studies.batch.study import read_postures_csv, solve_batch
from limbsim.cli import EXIT_BAD_INPUT, EXIT_OK, main
from limbsim.model.musculoskeletal import MAX_SITE_OFFSET_M
from limbsim.statics.general import LARGEST_SQUARABLE, SiteLoad

LOW_DEG, HIGH_DEG = 10.0, 90.0
RANGED_XML = f"""
<mujoco model="elbow with a range that excludes qpos0">
  <compiler angle="degree"/>
  <worldbody>
    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 -1 0" range="{LOW_DEG} {HIGH_DEG}" limited="true"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1.5"/>
      <site name="palm" pos="0.3 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <muscle name="flexor" joint="elbow" gear="-0.04" force="400"/>
    <muscle name="extensor" joint="elbow" gear="0.03" force="500"/>
  </actuator>
</mujoco>
"""


@pytest.fixture(scope="module")
def ranged(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mjcf") / "ranged.xml"
    path.write_text(RANGED_XML)
    return str(path)


def _cli(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().err


# ---------------------------------------------------------------- a default outside its range

def test_a_default_outside_the_range_is_refused_by_the_api(ranged) -> None:
    model = limbsim.load_model(ranged)
    assert model.coordinate("elbow").default == 0.0  # MuJoCo keeps qpos0 = 0 outside the range
    with pytest.raises(ValueError, match=r"'elbow' is not in the posture.*qpos0, 0 rad.*outside its "
                                         r"range \[0.174533, 1.5708\] rad"):
        limbsim.PostureSolver(model).solve()
    sol = limbsim.PostureSolver(model).solve({"elbow": math.radians(45)})
    assert sol.success


def test_a_default_outside_the_range_is_refused_by_the_command_line(capsys, ranged) -> None:
    """The issue: --load 0 solved at 0 deg, which --set refuses."""
    code, err = _cli(capsys, "solve", "--model", ranged, "--load", "0")
    assert code == EXIT_BAD_INPUT
    for words in ("'elbow'", "qpos0 = 0 deg", f"[{LOW_DEG:g} deg, {HIGH_DEG:g} deg]", "--set elbow=VALUE"):
        assert words in err
    code, err = _cli(capsys, "solve", "--model", ranged, "--load", "0", "--set", "elbow=45")
    assert code == EXIT_OK, err
    code, err = _cli(capsys, "statics", "--model", ranged, "--load", "0")
    assert code == EXIT_BAD_INPUT and "--set elbow=VALUE" in err


def test_a_batch_row_that_sets_it_solves_and_one_that_does_not_fails_alone(ranged) -> None:
    table = pd.DataFrame({"elbow_deg": [45.0, math.nan]})
    cases = solve_batch(table, loads=0.0, model=ranged).cases()
    assert cases["status"].tolist()[0] == "OPTIMAL"
    assert cases["status"].tolist()[1] != "OPTIMAL"


# ---------------------------------------------------------------- site offsets

@pytest.mark.parametrize("pos", [(1e300, 0.0, 0.0), (0.0, -MAX_SITE_OFFSET_M * 1.01, 0.0),
                                 (math.nan, 0.0, 0.0), (math.inf, 0.0, 0.0)])
def test_an_absurd_site_offset_is_refused(pos) -> None:
    with pytest.raises(ValueError, match="Site 'x'"):
        SiteSpec("x", "forearm", pos)


def test_a_site_within_the_limit_is_kept_exactly() -> None:
    assert SiteSpec("x", "forearm", (MAX_SITE_OFFSET_M, 0, -0.5)).pos == (MAX_SITE_OFFSET_M, 0.0, -0.5)


def test_the_command_line_refuses_it_before_solving(capsys, ranged) -> None:
    """The issue: --add-site x=thirdmc_r:1e300,0,0 reached the solver (exit 4)."""
    code, err = _cli(capsys, "solve", "--model", ranged, "--set", "elbow=45", "--add-site",
                     "x=forearm:1e300,0,0", "--load", "10", "--load-at", "x")
    assert code == EXIT_BAD_INPUT and f"more than {MAX_SITE_OFFSET_M:g} m" in err


# ---------------------------------------------------------------- loads that overflow

def test_a_load_whose_square_overflows_is_refused(tmp_path: Path) -> None:
    # on a MuJoCo model, where it is given (the paper's arm answers it: tests/test_edges.py)
    model = limbsim.load_model(limbsim.model.musculoskeletal.mujoco.MjSpec.from_string(RANGED_XML))
    huge = SiteLoad("palm", (0.0, 0.0, -1e308))
    with pytest.raises(ValueError, match="Force at site 'palm' of 1e\\+308 N is too large to compute with"):
        limbsim.PostureSolver(model).solve({"elbow": 0.5}, [huge])
    with pytest.raises(ValueError, match="too large to compute with"):
        limbsim.compute_statics(model, {"elbow": 0.5}, [huge])
    largest = SiteLoad("palm", (0.0, 0.0, -LARGEST_SQUARABLE))  # the largest accepted
    assert not limbsim.PostureSolver(model).solve({"elbow": 0.5}, [largest]).success


def test_one_load_class_for_every_model() -> None:
    """PointLoad is the one load class (SiteLoad is its other name): its checks hold on every
    model, and a MuJoCo model takes it."""
    assert SiteLoad is limbsim.PointLoad is limbsim.SiteLoad
    with pytest.raises(ValueError, match="is not three numbers"):
        limbsim.PointLoad("palm", ("down", 0.0, 0.0))
    model = limbsim.load_model(limbsim.model.musculoskeletal.mujoco.MjSpec.from_string(RANGED_XML))
    sol = limbsim.PostureSolver(model).solve({"elbow": 0.5}, [limbsim.PointLoad("palm", (0, 0, -1.0))])
    assert sol.success


def test_a_load_torque_that_overflows_is_refused(tmp_path: Path) -> None:
    xml = RANGED_XML.replace('<site name="palm" pos="0.3 0 0"/>', '<site name="far" pos="9 0 0"/>')
    model = limbsim.load_model(limbsim.model.musculoskeletal.mujoco.MjSpec.from_string(xml))
    load = SiteLoad("far", (0.0, 0.0, -LARGEST_SQUARABLE))  # accepted alone, 9 m away: 9x too much
    with pytest.raises(ValueError, match=r"N·m at 'elbow'.*overflows"):
        limbsim.PostureSolver(model).solve({"elbow": 0.5}, [load])


def test_the_command_line_refuses_an_overflowing_load_without_a_warning(capsys, ranged) -> None:
    """The issue: --load 1e308 with --model printed a numpy RuntimeWarning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any RuntimeWarning fails the test
        code, err = _cli(capsys, "solve", "--model", ranged, "--set", "elbow=45", "--load", "1e308",
                         "--load-at", "palm")
    assert code == EXIT_BAD_INPUT and "too large to compute with" in err and "Warning" not in err


def test_a_large_finite_load_is_still_solved_as_too_heavy(capsys, ranged) -> None:
    code, err = _cli(capsys, "solve", "--model", ranged, "--set", "elbow=45", "--load", "1e100",
                     "--load-at", "palm")
    assert code == 2 and "largest load" in err  # cannot hold: the largest load is given


# ---------------------------------------------------------------- repeated names

def test_a_repeated_lock_is_refused(capsys) -> None:
    from test_musculoskeletal_solve import ARM_XML

    xml = ARM_XML.replace('<body name="hand" pos="0.3 0 0">',
                          '<body name="hand" pos="0.3 0 0">\n<joint name="twist" type="hinge" axis="1 0 0"/>')
    model = limbsim.model.musculoskeletal.mujoco.MjSpec.from_string(xml)
    with pytest.raises(ValueError, match="'twist' is named twice"):
        limbsim.load_model(model, locked=["twist", "twist"])


# ---------------------------------------------------------------- numbers in a postures file

@pytest.mark.parametrize("cell", ["1_0", "9_0.0", "\u0669\u0660", "1 0"])  # ٩٠: Arabic-Indic digits
def test_a_postures_file_reads_numbers_strictly(tmp_path: Path, cell) -> None:
    """The issue: '1_0' in a batch CSV was read as 10 deg (Python's float takes it)."""
    path = tmp_path / "p.csv"
    path.write_text(f"shoulder_deg,elbow_deg,wrist_deg\n0,{cell},0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"line 2, column elbow_deg: .* is not a number"):
        read_postures_csv(path)


def test_underscores_get_a_hint_and_ids_are_strict_too(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("shoulder_deg,elbow_deg,wrist_deg\n0,1_0,0\n")
    with pytest.raises(ValueError, match="underscores"):
        read_postures_csv(path)
    path.write_text("posture_id,shoulder_deg,elbow_deg,wrist_deg\n1_0,0,10,0\n")
    with pytest.raises(ValueError, match=r"column posture_id: '1_0' is not an integer"):
        read_postures_csv(path)


@pytest.mark.parametrize("cell, value", [("10", 10.0), ("+1.5e1", 15.0), (".5", 0.5), ("7.", 7.0),
                                         ("-0", 0.0), (" 12 ", 12.0)])
def test_ordinary_numbers_are_read_as_before(tmp_path: Path, cell, value) -> None:
    path = tmp_path / "p.csv"
    path.write_text(f"shoulder_deg,elbow_deg,wrist_deg\n0,{cell},0\n")
    assert read_postures_csv(path)["elbow_deg"].iloc[0] == value


def test_nan_is_still_a_failed_case_not_a_file_error(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("shoulder_deg,elbow_deg,wrist_deg\n0,nan,0\n0,90,0\n")
    table = read_postures_csv(path)
    assert np.isnan(table["elbow_deg"].iloc[0])


def test_a_dataframe_of_text_is_read_strictly() -> None:
    frame = pd.DataFrame({"shoulder_deg": ["0", "0"], "elbow_deg": ["1_0", "90"], "wrist_deg": ["0", "0"]})
    result = solve_batch(frame, loads=0.0)
    messages = result.cases()["message"].tolist()
    assert result.n_failed == 1
    assert any("'1_0' is not a number" in m for m in messages)
