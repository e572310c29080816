"""A value that prints as a joint's limit is that limit: within RANGE_TOLERANCE it is accepted and clipped exactly."""

from __future__ import annotations

import importlib.util
import json
import math

import mujoco
import pytest

import limbsim
from limbsim.cli import EXIT_BAD_INPUT, EXIT_OK, main
from limbsim.model.elements import RANGE_TOLERANCE

STORED_LIMIT_RAD = 0.785398  # how myoArm's MJCF writes 45 deg: 1.6e-7 rad inside it
WRIST_XML = f"""
<mujoco model="a wrist whose range is written to six decimals">
  <compiler angle="radian"/>
  <worldbody>
    <body name="hand">
      <joint name="flexion" type="hinge" axis="0 -1 0" range="-{STORED_LIMIT_RAD} {STORED_LIMIT_RAD}" limited="true"/>
      <geom type="sphere" size="0.03" mass="0.4" pos="0.05 0 0"/>
      <site name="palm" pos="0.05 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <muscle name="flexor" joint="flexion" gear="-0.02" force="300"/>
    <muscle name="extensor" joint="flexion" gear="0.02" force="300"/>
  </actuator>
</mujoco>
"""

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')


@pytest.fixture(scope="module")
def wrist_path(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mjcf") / "wrist.xml"
    path.write_text(WRIST_XML)
    return str(path)


@pytest.fixture(scope="module")
def wrist(wrist_path):
    return limbsim.load_model(wrist_path)


def test_the_stored_limit_is_a_hair_inside_45_degrees(wrist) -> None:
    low, high = wrist.coordinate("flexion").range
    assert 0 < math.pi / 4 - high < RANGE_TOLERANCE  # the case the tolerance exists for


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_a_value_within_the_tolerance_is_clipped_to_the_limit_exactly(wrist, sign) -> None:
    limit = sign * wrist.coordinate("flexion").range[1]
    for value in (sign * math.pi / 4, limit + sign * 0.99 * RANGE_TOLERANCE):
        assert wrist.checked_value("flexion", value) == limit  # exactly, not approximately
        q = wrist.qpos({"flexion": value})
        assert q[wrist.coordinate("flexion").qpos_index] == limit


def test_a_value_inside_is_unchanged_and_one_beyond_the_tolerance_refused(wrist) -> None:
    assert wrist.checked_value("flexion", 0.5) == 0.5
    with pytest.raises(ValueError, match="outside the range of 'flexion'"):
        wrist.checked_value("flexion", STORED_LIMIT_RAD + 2 * RANGE_TOLERANCE)


def test_the_command_line_accepts_the_printed_limit(capsys, wrist_path, wrist) -> None:
    code = main(["solve", "--model", wrist_path, "--set", "flexion=-45", "--load", "0", "--json"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    assert json.loads(out)["posture"]["flexion"] == wrist.coordinate("flexion").range[0]
    code = main(["solve", "--model", wrist_path, "--set", "flexion=-45.01", "--load", "0"])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT and "outside the range of 'flexion'" in err


def test_a_default_within_the_tolerance_is_the_limit() -> None:
    spec = mujoco.MjSpec.from_string(WRIST_XML.replace(f'range="-{STORED_LIMIT_RAD} {STORED_LIMIT_RAD}"',
                                                       'range="5e-7 0.5"'))
    model = limbsim.load_model(spec)  # qpos0 = 0 is 5e-7 rad below the lower limit
    assert model.defaults_out_of_range() == ()
    assert model.qpos()[model.coordinate("flexion").qpos_index] == 5e-7


@needs_myo
def test_the_issue_command_solves(capsys) -> None:
    """The issue: --set flexion_r=-45 was refused as outside [-45, 45] deg."""
    code = main(["solve", "--model", "myoarm", "--set", "flexion_r=-45", "--balance", "flexion_r",
                 "--load", "0", "--json"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK, err
    assert json.loads(out)["posture"]["flexion_r"] == -STORED_LIMIT_RAD
