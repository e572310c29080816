"""Loads at sites the muscles cannot feel are refused, not ignored (a site on the world, or on a body no balanced coordinate moves)."""

from __future__ import annotations

import importlib.util
import json

import pytest

import limbsim
from limbsim import SiteSpec
from limbsim.cli import EXIT_BAD_INPUT, EXIT_OK, main

TWO_LINK_XML = """
<mujoco model="two links">
  <compiler angle="radian"/>
  <worldbody>
    <site name="ground" pos="0 0 -1"/>
    <body name="upper">
      <joint name="shoulder" type="hinge" axis="0 -1 0" range="-1 2" limited="true"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="2"/>
      <site name="upper_mid" pos="0.15 0 0"/>
      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 -1 0" range="0 2.5" limited="true"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1.5"/>
        <site name="palm" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <muscle name="shoulder_flexor" joint="shoulder" gear="-0.04" force="800"/>
    <muscle name="shoulder_extensor" joint="shoulder" gear="0.04" force="800"/>
    <muscle name="elbow_flexor" joint="elbow" gear="-0.04" force="400"/>
    <muscle name="elbow_extensor" joint="elbow" gear="0.03" force="500"/>
  </actuator>
</mujoco>
"""

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')


@pytest.fixture(scope="module")
def xml_path(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mjcf") / "two_links.xml"
    path.write_text(TWO_LINK_XML)
    return str(path)


def test_the_coordinates_that_move_each_body(xml_path) -> None:
    model = limbsim.load_model(xml_path)
    assert model.coordinates_moving_body("world") == ()
    assert model.coordinates_moving_body("upper") == ("shoulder",)
    assert model.coordinates_moving_body("forearm") == ("shoulder", "elbow")


def test_a_follower_moves_its_body_through_its_driver() -> None:
    from test_musculoskeletal_solve import ARM_XML  # the wrist follows the elbow

    model = limbsim.load_model(limbsim.model.musculoskeletal.mujoco.MjSpec.from_string(ARM_XML))
    assert model.coordinates_moving_body("hand") == ("elbow",)


@pytest.mark.parametrize("site, balanced, words", [
    ("ground", None, ["'ground'", "body 'world'", "no coordinate moves it"]),
    ("upper_mid", ["elbow"], ["'upper_mid'", "body 'upper'", "only shoulder moves it"]),
])
def test_a_load_no_balanced_coordinate_feels_is_refused(xml_path, site, balanced, words) -> None:
    model = limbsim.load_model(xml_path, balanced=balanced)
    solver = limbsim.PostureSolver(model)
    with pytest.raises(ValueError) as caught:
        solver.solve({"elbow": 1.0}, [limbsim.downward_load(1000.0, site)])
    for word in words:
        assert word in str(caught.value)


def test_a_load_on_a_body_a_balanced_coordinate_moves_is_solved(xml_path) -> None:
    model = limbsim.load_model(xml_path, balanced=["shoulder"])
    sol = limbsim.PostureSolver(model).solve({"elbow": 1.0}, [limbsim.downward_load(5.0, "upper_mid")])
    assert sol.success and abs(sol.statics.load_torque_Nm[0]) > 0  # the shoulder feels it


def test_the_command_line_refuses_it(capsys, xml_path) -> None:
    code = main(["solve", "--model", xml_path, "--add-site", "x=world:0,0,0", "--load", "1000",
                 "--load-at", "x", "--set", "elbow=60"])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and "acts on body 'world'" in err


@needs_myo
def test_the_issue_command_is_refused(capsys) -> None:
    """The issue: a 1000 N load on a world site was OPTIMAL with the required torque unchanged."""
    argv = ["solve", "--model", "myoarm", "--balance", "elbow_flexion_r", "--add-site",
            "x=world:0,0,0", "--load-at", "x", "--json"]
    code = main(argv + ["--load", "1000"])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and "acts on body 'world'" in err
    assert main(argv + ["--load", "0"]) == EXIT_OK  # no load there: nothing to refuse
    assert json.loads(capsys.readouterr().out)["status"] == "OPTIMAL"


def test_a_site_spec_on_the_world_still_loads(xml_path) -> None:
    """Adding the site is not wrong (it may be used for other things); loading it is."""
    model = limbsim.load_model(xml_path, sites=[SiteSpec("mark", "world", (0.0, 0.0, 0.0))])
    assert model.site_id("mark") >= 0
