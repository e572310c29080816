"""Every limbsim parser takes options only as spelt (no argparse prefix matching) and suggests the near ones; a misspelt model name suggests the model."""

from __future__ import annotations

import argparse

import pytest

import limbsim
from limbsim import cli
from limbsim.cli import EXIT_BAD_INPUT, build_parser, main


def _parsers():
    """The top-level parser and every subcommand's (render's is its own module's)."""
    top = build_parser()
    subs = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return {"limbsim": top, **{name: p for name, p in subs.choices.items() if name != "render"}}


def test_every_parser_has_prefix_matching_off() -> None:
    parsers = _parsers()
    assert {"statics", "solve", "check", "validate", "reproduce", "batch", "map", "info"} <= set(parsers)
    for name, parser in parsers.items():
        assert parser.allow_abbrev is False, name


def _error(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv, typed, meant", [
    (["solve", "--angle", "0", "90", "0"], "--angle", "--angles"),  # the issue
    (["statics", "--radian"], "--radian", "--radians"),
    (["solve", "--objectiv", "F01"], "--objectiv", "--objective"),
    (["check", "--model", "m.xml", "--balanc", "x"], "--balanc", "--balance"),
    (["map", "strength", "--ste", "0.1", "--out", "o"], "--ste", "--step"),
    (["batch", "--input", "p.csv", "--out", "r.csv", "--proc", "2"], "--proc", "--processes"),
    (["info", "--model", "m.xml", "--jso"], "--jso", "--json"),
])
def test_an_abbreviated_option_is_refused_with_the_option_meant(capsys, argv, typed, meant) -> None:
    code, err = _error(capsys, *argv)
    assert code == EXIT_BAD_INPUT
    assert f"unrecognized arguments: {typed}" in err and f"{typed}: did you mean {meant}" in err


def test_an_option_with_no_near_name_gets_no_hint(capsys) -> None:
    code, err = _error(capsys, "solve", "--zzzz")
    assert code == EXIT_BAD_INPUT and "unrecognized arguments: --zzzz" in err and "did you mean" not in err


def test_a_misspelt_model_name_suggests_the_model(capsys) -> None:
    """The issue: --model myoarmm gave no suggestion."""
    code, err = _error(capsys, "solve", "--model", "myoarmm")
    assert code == EXIT_BAD_INPUT and "did you mean 'myoarm'?" in err
    with pytest.raises(ValueError, match="did you mean the MuJoCo model 'myoarm'"):
        limbsim.load_model("myoarmm")
    with pytest.raises(ValueError, match=r"choose one of anatomical, paper\.$"):
        limbsim.load_model("anatomica")  # near a variant, not a MuJoCo model: no MuJoCo hint


def test_full_option_names_still_work(capsys) -> None:
    assert main(["solve", "--angles", "0", "90", "0", "--load", "10", "--json"]) == cli.EXIT_OK
    capsys.readouterr()


def test_a_subcommand_is_one_module_in_the_commands_list(monkeypatch, capsys) -> None:
    """A module with add_parser(subparsers) and run(args) -> int, appended to COMMANDS, is a
    subcommand: listed in --help, parsed by limbsim's parser class (bad usage exits 1), run."""
    import types

    def add_parser(sub) -> None:
        sub.add_parser("hello", help="says hello").add_argument("--times", type=int, default=1)

    def run(args) -> int:
        print("hello " * args.times)
        return args.times  # its exit code, as main returns it

    monkeypatch.setattr(cli, "COMMANDS", [*cli.COMMANDS, types.SimpleNamespace(
        add_parser=add_parser, run=run)])
    assert main(["hello", "--times", "3"]) == 3
    assert capsys.readouterr().out.count("hello") == 3
    assert main(["hello", "--times", "x"]) == EXIT_BAD_INPUT
    assert main(["--help"]) == 0 and "says hello" in capsys.readouterr().out
    assert main(["solve", "--angles", "0", "90", "0", "--json"]) == 0  # the others still run
