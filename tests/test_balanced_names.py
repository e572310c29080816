"""``balanced=`` names: every entry point refuses what PostureSolver refuses, with the same message (limbsim.names)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import limbsim
from limbsim import cli
from limbsim.studies.maps import study as maps
from limbsim.studies.batch.study import solve_batch
from limbsim.names import checked_names, nearest_names, unknown_name_hint
from limbsim.studies.sensitivity import sensitivities
from limbsim.studies.uncertainty.study import monte_carlo

from test_musculoskeletal_solve import ARM_XML

MODEL = limbsim.load_model()
ELBOW_90 = np.radians([[0.0, 90.0, 0.0]])

# (balanced, what the message must say): the cases and the rest of the contract
BAD_BALANCED = [
    (["Elbow", "wrist"], r"Unknown joint 'Elbow' to balance; did you mean 'elbow'\?"),
    ("elbow", r"not the string 'elbow'.*balanced=\['elbow'\]"),
    (["elbow", "elbow"], r"'elbow' is named twice"),
    ([], r"No joint to balance is given"),
    ([3], r"names \(strings\); got 3"),
]


def _entry_points():
    """Each public entry point that takes balanced=, called so that it fails fast on it."""
    return {
        "PostureSolver": lambda b: limbsim.PostureSolver(MODEL, balanced=b),
        "monte_carlo": lambda b: monte_carlo(MODEL, ELBOW_90, 10.0, samples=2, balanced=b),
        "sensitivities": lambda b: sensitivities(MODEL, ELBOW_90[0], 10.0, objective="F01",
                                                 balanced=b),
        "strength_map": lambda b: maps.strength_map(0.05, balanced=b),
        "effort_map": lambda b: maps.effort_map(10.0, 0.05, balanced=b),
        "solve_batch": lambda b: solve_batch(ELBOW_90, loads=10.0, balanced=b),
    }


@pytest.mark.parametrize("entry", list(_entry_points()))
@pytest.mark.parametrize("balanced, message", BAD_BALANCED)
def test_every_entry_point_refuses_the_same_balanced_names(entry, balanced, message) -> None:
    with pytest.raises(ValueError, match=message):
        _entry_points()[entry](balanced)


def test_monte_carlo_balances_the_joints_it_is_given() -> None:
    """The issue: ["Elbow", "wrist"] balanced the wrist alone; a valid list is kept whole."""
    result = monte_carlo(MODEL, ELBOW_90, 10.0, samples=2, balanced=["wrist", "elbow"])
    assert result.balanced == ("elbow", "wrist")  # the model's order


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mjcf") / "arm.xml"
    path.write_text(ARM_XML)
    return str(path)


@pytest.mark.parametrize("balanced, message", [
    ("elbow", r"not the string 'elbow'"),
    (["elbow", "elbow"], r"'elbow' is named twice"),
    (["elbw"], r"Unknown balanced coordinate 'elbw'.*did you mean 'elbow'\?"),
    (["wrist"], r"driven by 'elbow'"),  # a coupled joint: its driver is named
])
def test_a_mujoco_model_refuses_the_same_names(arm_path, balanced, message) -> None:
    with pytest.raises(ValueError, match=message):
        limbsim.load_model(arm_path, balanced=balanced)
    with pytest.raises(ValueError, match=message):
        solve_batch(np.zeros((1, 1)), loads=0.0, model=arm_path, balanced=balanced)
    model = limbsim.load_model(arm_path)
    with pytest.raises(ValueError, match=message):
        limbsim.PostureSolver(model, balanced=balanced)


def test_a_bare_string_of_locked_coordinates_is_refused_too(arm_path) -> None:
    with pytest.raises(ValueError, match=r"locked= takes a list of coordinates.*locked=\['elbow'\]"):
        limbsim.load_model(arm_path, locked="elbow")


def _cli(capsys, *argv: str) -> tuple[int, str]:
    code = cli.main(list(argv))
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["solve", "--balance", "Elbow", "wrist"], "Unknown joint 'Elbow' to balance; did you mean 'elbow'?"),
    (["solve", "--balance", "elbow", "elbow"], "'elbow' is named twice"),
])
def test_the_command_line_refuses_them_with_the_same_message(capsys, argv, message) -> None:
    code, err = _cli(capsys, *argv)
    assert code == cli.EXIT_BAD_INPUT and message in err


def test_the_command_line_refuses_a_repeated_balance_with_a_model(capsys, arm_path) -> None:
    """The issue: a repeated --balance name was accepted with --model."""
    code, err = _cli(capsys, "solve", "--model", arm_path, "--balance", "elbow", "elbow", "--load", "0")
    assert code == cli.EXIT_BAD_INPUT and "'elbow' is named twice" in err


def test_map_and_batch_commands_refuse_them(capsys, tmp_path: Path) -> None:
    code, err = _cli(capsys, "map", "strength", "--balance", "Elbow", "--out", str(tmp_path / "m"))
    assert code == cli.EXIT_BAD_INPUT and "Unknown joint 'Elbow' to balance; did you mean 'elbow'?" in err
    postures = tmp_path / "p.csv"
    postures.write_text("shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n")
    code, err = _cli(capsys, "batch", "--input", str(postures), "--out", str(tmp_path / "r.csv"),
                     "--balance", "Elbow")
    assert code == cli.EXIT_BAD_INPUT and "Unknown joint 'Elbow' to balance; did you mean 'elbow'?" in err


def test_checked_names_keeps_the_order_given() -> None:
    assert checked_names(("wrist", "elbow"), ("shoulder", "elbow", "wrist")) == ("wrist", "elbow")
    assert checked_names((), ("a",), allow_empty=True) == ()


def test_nearest_names_are_the_close_ones_only() -> None:
    many = [f"lumbar_site_{i}" for i in range(100)] + ["wrist_r", "mc3_head_r"]
    assert nearest_names("wrist", many) == ["wrist_r"]
    assert nearest_names("Elbow", ["shoulder", "elbow", "wrist"])[0] == "elbow"  # case first
    hint = unknown_name_hint("thumb", many, kinds="sites", listing="X lists them")
    assert hint == "none of the 102 sites is close to it; X lists them."
    assert "lumbar" not in hint
    assert unknown_name_hint("knee", ["shoulder", "elbow"], kinds="joints") == \
        "the joints are shoulder, elbow."


def test_every_option_enum_parses_through_one_function() -> None:
    """An option enum's parse takes a member, or its value in any case, and names the value and
    the choices otherwise (limbsim.names.enum_option, the one copy)."""
    import enum

    import pytest

    from limbsim.names import enum_option

    class Colour(enum.Enum):
        RED = "red"
        BLUE = "blue"

    assert enum_option(Colour, "RED", "colour") is Colour.RED
    assert enum_option(Colour, Colour.BLUE, "colour") is Colour.BLUE
    with pytest.raises(ValueError, match=r"^Unknown colour 'green'; choose one of red, blue\.$"):
        enum_option(Colour, "green", "colour")
    with pytest.raises(ValueError, match=r"choose one of 'red', 'blue', or none\.$"):
        enum_option(Colour, 3, "colour", quoted=True, hint=", or none")
