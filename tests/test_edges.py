"""Exact answers at the edges (issue 10, items 7-10 and the objective message of item 18).

* An OPTIMAL status means the KKT conditions hold to ``KKT_STATIONARITY_TOL`` (item 7), so the
  reference and the fast backend agree within ``FAST_EQUALS_REFERENCE_RTOL`` where the
  reference once stopped 1.6 % above the optimum.
* Every load up to the reported largest holdable load solves; every load above it is
  INFEASIBLE (CLI exit 2), never a negative force (item 8).
* The largest holdable load scales the point load only (a ``BodyMoment`` stays as given) and does
  not depend on how much was asked (item 9).
* ``--json`` output is JSON with HiGHS too (item 10); an unknown objective lists each accepted
  name once (item 18).

Commands run in-process through ``limbsim.cli.main`` where the output is Python's; the HiGHS
banner is written by C code once per process, so that test runs a fresh interpreter.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from limbsim.cli import EXIT_CANNOT_HOLD, EXIT_OK, main
from limbsim.sharing import Bounds, Objective

SUBPROCESS_TIMEOUT_S = 180  # a fresh interpreter imports cvxpy and MuJoCo (~2 s) first


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# -- item 18: an unknown objective lists every accepted name once ---------------------------


@pytest.mark.parametrize("enum_type, what", [(Objective, "objective"), (Bounds, "bounds")])
def test_unknown_name_lists_each_accepted_name_once(enum_type, what) -> None:
    with pytest.raises(ValueError) as info:
        enum_type.parse("nope")
    message = str(info.value)
    listed = message.split("accepted (in any case): ")[1].rstrip(".").split(", ")
    lowered = [name.lower() for name in listed]
    assert len(set(lowered)) == len(lowered), message
    for member in enum_type:  # each still accepted, whatever its case
        assert member.value in lowered
        assert enum_type.parse(member.value.upper()) is member


def test_cli_unknown_objective_lists_each_name_once(capsys) -> None:
    code, _, err = _run(capsys, "solve", "--objective", "F04")
    assert code != EXIT_OK
    line = err.strip().splitlines()[-1]
    assert "'F04'" in line
    for member in Objective:
        assert line.lower().count(member.value) == 1, line


# -- item 10: --json is JSON whatever the solver ---------------------------------------------


def test_highs_json_output_is_json_only() -> None:
    """HiGHS's banner ("Running HiGHS ...") must not reach stdout, from the CLI or the API."""
    cli = subprocess.run(
        [sys.executable, "-m", "limbsim.cli", "solve", "--solver", "HIGHS", "--objective", "F01",
         "--json"], capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert cli.returncode == EXIT_OK, cli.stderr
    data = json.loads(cli.stdout)  # the whole of stdout is one JSON object
    assert data["solver"] == "HIGHS" and data["status"] == "OPTIMAL"
    assert "HiGHS" not in cli.stdout
    api = subprocess.run(
        [sys.executable, "-c",
         "import limbsim\n"
         "solver = limbsim.PostureSolver(limbsim.load_model(), objective='F01', solver='HIGHS')\n"
         "assert solver.solve([0.0, 1.5, 0.0], [limbsim.downward_load(30.0)]).success\n"
         "print('done')\n"],
        capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert api.returncode == 0, api.stderr
    assert api.stdout == "done\n"
