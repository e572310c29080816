"""Named models' defaults (balanced set, load site) and ``limbsim info``: a newcomer solves myoArm without reading its MJCF."""

from __future__ import annotations

import importlib.util
import json

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim import SiteSpec
from limbsim.studies.batch.study import solve_batch
from limbsim.cli import EXIT_BAD_INPUT, EXIT_OK, main
from limbsim.model.named_models import MYOARM_ARM_COORDINATES, NAMED

from test_musculoskeletal_solve import ARM_XML

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

README_ARM = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
              "deviation_r", "flexion_r")  # the README's --balance list for myoArm
POSITION_TOL_M = 1e-12  # the site is put at the child body's origin: equal up to round-off


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mjcf") / "arm.xml"
    path.write_text(ARM_XML)
    return str(path)


@pytest.fixture(scope="module")
def myoarm():
    return limbsim.load_model("myoarm")


# ---------------------------------------------------------------- the defaults

def test_myoarms_default_set_is_the_readmes_arm() -> None:
    assert MYOARM_ARM_COORDINATES == README_ARM
    assert NAMED["myoarm"].balanced == README_ARM


@needs_myo
def test_myoarm_by_name_balances_the_arm_and_loads_the_third_metacarpal_head(myoarm) -> None:
    assert myoarm.balanced == README_ARM and myoarm.default_load_site == "mc3_head_r"
    # independent of the number the site was placed with: at any posture the site is where
    # MuJoCo puts the origin of the proximal phalanx 3proxph_r
    m, d = myoarm.mj_model, myoarm.new_data()
    d.qpos[:] = myoarm.qpos({"elbow_flexion_r": 1.2, "flexion_r": 0.3, "pro_sup_r": -0.5})
    mujoco.mj_kinematics(m, d)
    site = myoarm.site_id("mc3_head_r")
    child = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "3proxph_r")
    assert m.body_parentid[child] == m.site_bodyid[site]
    np.testing.assert_allclose(d.site_xpos[site], d.xpos[child], rtol=0, atol=POSITION_TOL_M)


@needs_myo
def test_the_same_model_from_a_spec_has_no_defaults() -> None:
    import myo_sim

    model = limbsim.load_model(myo_sim.load_spec("myoarm"))
    assert len(model.balanced) == 27 and model.default_load_site is None


@needs_myo
def test_locked_coordinates_leave_the_default_set() -> None:
    model = limbsim.load_model("myoarm", locked=["pro_sup_r"])
    assert model.balanced == tuple(c for c in README_ARM if c != "pro_sup_r")


@needs_myo
def test_the_readmes_site_given_again_is_the_same_site_and_a_different_one_is_refused(myoarm) -> None:
    pos = tuple(float(v) for v in myoarm.mj_model.site_pos[myoarm.site_id("mc3_head_r")])
    again = limbsim.load_model("myoarm", sites=[SiteSpec("mc3_head_r", "thirdmc_r", pos)])
    assert again.site_names == myoarm.site_names
    with pytest.raises(ValueError, match="a site of that name exists"):
        limbsim.load_model("myoarm", sites=[SiteSpec("mc3_head_r", "thirdmc_r", (0.0, 0.0, 0.0))])


@needs_myo
def test_myoelbow_has_its_defaults() -> None:
    model = limbsim.load_model("myoelbow")
    assert model.balanced == ("r_elbow_flex",) and model.default_load_site == "wrist"
    assert "r_elbow_flex" in model.coordinates_moving_body(model.mj_model.site_bodyid[model.site_id("wrist")])


@needs_myo
def test_the_issue_commands_solve_with_the_defaults(capsys) -> None:
    """The issue: `--set elbow_flexion_r=90` needed --load-at; with --load 0 all 27 coordinates
    were balanced and it exited 2."""
    code, out, err = _run(capsys, "solve", "--model", "myoarm", "--set", "elbow_flexion_r=90", "--json")
    assert code == EXIT_OK, err
    data = json.loads(out)
    assert tuple(data["balanced_joints"]) == README_ARM
    assert data["loads"] == [{"site": "mc3_head_r", "force_N": [0.0, 0.0, -30.0]}]
    code, out, err = _run(capsys, "solve", "--model", "myoarm", "--set", "elbow_flexion_r=90",
                          "--load", "0", "--json")
    assert code == EXIT_OK, err
    assert tuple(json.loads(out)["balanced_joints"]) == README_ARM


@needs_myo
def test_the_readme_command_still_runs_unchanged(capsys) -> None:
    code, out, err = _run(capsys, "solve", "--model", "myoarm", "--set", "elbow_flexion_r=90",
                          "--set", "shoulder_elv_r=0", "--set", "pro_sup_r=69", "--balance", *README_ARM,
                          "--add-site", "mc3_head_r=thirdmc_r:0.00024,-0.02629,0.001778", "--load", "30",
                          "--load-at", "mc3_head_r", "--objective", "F02", "--json")
    assert code == EXIT_OK, err
    default = _run(capsys, "solve", "--model", "myoarm", "--set", "elbow_flexion_r=90", "--set",
                   "shoulder_elv_r=0", "--set", "pro_sup_r=69", "--objective", "F02", "--json")[1]
    assert json.loads(out)["forces_N"] == json.loads(default)["forces_N"]  # the same problem


@needs_myo
def test_a_batch_of_myoarm_loads_the_default_site() -> None:
    table = solve_batch(np.zeros((1, 27)), loads=10.0, model="myoarm")
    assert table.n_failed == 0
    assert table.cases()["load_site"].tolist() == ["mc3_head_r"]


@needs_myo
def test_an_unknown_site_suggests_the_nearest_names_only(capsys) -> None:
    """The issue: "Unknown site 'wrist'" listed the first 20 of 1 169 sites (all lumbar)."""
    code, _, err = _run(capsys, "solve", "--model", "myoarm", "--load", "1", "--load-at", "wrist")
    assert code == EXIT_BAD_INPUT
    assert "Ps_L1" not in err and "lumbar" not in err
    assert "limbsim info --model myoarm lists them" in err and "'mc3_head_r'" in err
    code, _, err = _run(capsys, "solve", "--model", "myoarm", "--load", "1", "--load-at", "mc3_head")
    assert code == EXIT_BAD_INPUT and "did you mean 'mc3_head_r'" in err


def test_a_plain_mjcf_needs_a_load_site(capsys, arm_path) -> None:
    code, _, err = _run(capsys, "solve", "--model", arm_path, "--set", "elbow=60")
    assert code == EXIT_BAD_INPUT and "needs --load-at SITE" in err and f"limbsim info --model {arm_path}" in err


# ---------------------------------------------------------------- limbsim info

def test_info_json_is_the_models_own_data(capsys, arm_path) -> None:
    code, out, err = _run(capsys, "info", "--model", arm_path, "--json")
    assert code == EXIT_OK, err
    data = json.loads(out)
    model = limbsim.load_model(arm_path)
    assert [c["name"] for c in data["coordinates"]] == list(model.coordinate_names)
    assert data["coordinates"][0]["range"] == list(model.coordinate("elbow").range)
    assert data["couplings"] == [{"name": "wrist_follows_elbow", "follower": "wrist", "driver": "elbow",
                                  "polycoef": [0.0, 0.2, 0.0, 0.0, 0.0]}]
    assert {"name": "palm", "body": "hand"} in data["sites"]
    assert {b["name"]: b["moved_by"] for b in data["bodies"]} == {"world": [], "forearm": ["elbow"],
                                                                 "hand": ["elbow"]}
    assert [mu["name"] for mu in data["muscles"]] == list(model.muscle_names)
    assert data["default_load_site"] is None


def test_info_text_lists_everything_in_degrees(capsys, arm_path) -> None:
    code, out, _ = _run(capsys, "info", "--model", arm_path)
    assert code == EXIT_OK
    for words in ("* elbow", "[0 deg, 143.239 deg]", "wrist", "<- elbow", "hand: palm",
                  "forearm (world): elbow", "flexor_a", "400.0 N", "default load site: none"):
        assert words in out, words


@needs_myo
def test_info_of_myoarm_marks_the_defaults(capsys) -> None:
    code, out, _ = _run(capsys, "info", "--model", "myoarm")
    assert code == EXIT_OK
    marked = [line.split()[1] for line in out.splitlines() if line.startswith("* ")]
    assert tuple(marked) == README_ARM
    assert "default load site (--load-at): mc3_head_r on thirdmc_r" in out
    assert "1170 sites" in out and "63 muscles" in out


def test_info_needs_a_model(capsys) -> None:
    code, _, err = _run(capsys, "info")
    assert code == EXIT_BAD_INPUT and "--model" in err
