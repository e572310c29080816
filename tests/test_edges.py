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
STATED_RTOL = 1e-6  # the stated "fast equals reference" and OPTIMAL tolerance (relative objective)
STATED_FORCE_N = 1e-6  # ... and per muscle force; test_one_statement_... checks the package's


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


# -- item 7: OPTIMAL means optimal to a stated tolerance -------------------------------------

# The issue's posture: forearm near vertical, 0.01 N at the hand: the gravity torque is tiny, the
# scaled F02 objective ~1e-7 of its reference, and Clarabel's default gaps stopped 1.6 % high.
LOW_TORQUE_POSTURE_RAD = (0.8868401418799098, 2.2326525952368166, 0.0)


def _near_vertical_forearms(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) postures with the forearm within 3 deg of vertical, and light loads [N]."""
    rng = np.random.default_rng(seed)
    shoulder = rng.uniform(0.6, 1.5, n)  # the elbow reaches 150 deg at most
    elbow = np.pi - shoulder + rng.uniform(-0.05, 0.05, n)
    return (np.column_stack([shoulder, elbow, np.zeros(n)]),
            rng.choice([0.0, 0.01, 0.1, 1.0], n))


def test_issue_low_torque_posture_is_optimal_to_tolerance(capsys) -> None:
    """The issue's command: the reference's OPTIMAL objective equals the fast backend's."""
    import limbsim

    args = ["solve", "--radians", "--angles", *map(str, LOW_TORQUE_POSTURE_RAD), "--load", "0.01",
            "--json"]
    values = {}
    for backend in ("reference", "fast"):
        model = limbsim.load_model()
        solver = limbsim.PostureSolver(model, objective="F02", backend=backend)
        sol = solver.solve(LOW_TORQUE_POSTURE_RAD, [limbsim.downward_load(0.01)])
        assert sol.success, sol.message
        values[backend] = sol.sharing.objective_value
        kkt = solver.problem.kkt_residual(
            sol.sharing, sol.statics.moment_arms_m[1:], active_force_N=sol.hill.active_force_N,
            passive_force_N=sol.hill.passive_force_N)
        assert kkt.stationarity <= STATED_RTOL, (backend, kkt)
    assert abs(values["reference"] - values["fast"]) <= STATED_RTOL * values["fast"], values
    code, out, _ = _run(capsys, *args)
    assert code == EXIT_OK
    assert json.loads(out)["objective_value"] == pytest.approx(values["fast"], rel=STATED_RTOL)


@pytest.mark.parametrize("objective", ["F02", "F03"])
def test_reference_optimal_equals_fast_in_low_torque_postures(objective) -> None:
    """Property over near-vertical forearms: every OPTIMAL reference solution is within the
    stated tolerance of the fast backend's (exact to round-off) in objective and forces."""
    import limbsim

    model = limbsim.load_model()
    reference = limbsim.PostureSolver(model, objective=objective)
    fast = limbsim.PostureSolver(model, objective=objective, backend="fast")
    postures, loads = _near_vertical_forearms(120, seed=1)
    for q, load in zip(postures, loads):
        items = [limbsim.downward_load(float(load))] if load > 0 else []
        ref, got = reference.solve(q, items), fast.solve(q, items)
        assert ref.success and got.success, (q, load, ref.message)
        gap = abs(ref.sharing.objective_value - got.sharing.objective_value)
        assert gap <= STATED_RTOL * got.sharing.objective_value, (q, load, ref.message)
        assert np.max(np.abs(ref.forces_N - got.forces_N)) <= STATED_FORCE_N, (
            q, load, ref.message)


def test_one_statement_of_fast_equals_reference(capsys) -> None:
    """README, `limbsim batch --help` and the docstrings state the same tolerance, and it is
    the number the reference's OPTIMAL promises."""
    from pathlib import Path

    import limbsim.studies.batch.study
    import limbsim.statics.batched
    from limbsim.statics.batched import (FAST_EQUALS_REFERENCE, FAST_EQUALS_REFERENCE_ATOL,
                              FAST_EQUALS_REFERENCE_FORCE_N, FAST_EQUALS_REFERENCE_RTOL)
    from limbsim.sharing import OPTIMALITY_ATOL, OPTIMALITY_RTOL, REFERENCE_ACTIVITY

    assert FAST_EQUALS_REFERENCE_RTOL == OPTIMALITY_RTOL == STATED_RTOL
    assert FAST_EQUALS_REFERENCE_FORCE_N == STATED_FORCE_N
    def short(value: float) -> str:  # 1e-06 -> 1e-6
        return f"{value:.0e}".replace("e-0", "e-")

    assert FAST_EQUALS_REFERENCE_ATOL == OPTIMALITY_ATOL
    assert FAST_EQUALS_REFERENCE == (f"within {short(FAST_EQUALS_REFERENCE_RTOL)} relative "
                                     f"objective (or {short(FAST_EQUALS_REFERENCE_ATOL)} of the "
                                     f"objective at {REFERENCE_ACTIVITY:.0%} of Fmax, if larger) "
                                     f"and {short(FAST_EQUALS_REFERENCE_FORCE_N)} N per muscle"
                                     ).replace("10%", "10 %")

    def flat(text: str) -> str:
        return " ".join(text.split())

    readme = flat((Path(__file__).resolve().parents[1] / "docs" / "speed.md").read_text(
        encoding="utf-8"))  # the README's page on the fast backend
    assert FAST_EQUALS_REFERENCE in readme
    assert main(["batch", "--help"]) == EXIT_OK
    assert FAST_EQUALS_REFERENCE in flat(capsys.readouterr().out)
    for doc in (limbsim.statics.batched.__doc__, limbsim.statics.batched.FastSharing.__doc__,
                limbsim.studies.batch.study.solve_batch.__doc__):
        assert FAST_EQUALS_REFERENCE in flat(doc)
    for text in (readme, flat(limbsim.statics.batched.__doc__), flat(limbsim.studies.batch.study.solve_batch.__doc__)):
        assert "1e-3 N" not in text  # the other number that used to be stated


# -- item 8: every load up to the reported largest load solves, every load above it does not --

INSIDE = (0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3)  # relative distances below the reported largest
OUTSIDE = (1e-11, 1e-9, 1e-7, 1e-5, 1e-3)  # ... and above it (1e-12 is round-off: see sharing)
ALL_JOINTS = ("shoulder", "elbow", "wrist")


def _largest_load_json(capsys, *balance: str) -> float:
    extra = ["--balance", *balance] if balance else []
    code, out, _ = _run(capsys, "solve", "--load", "1000", "--json", *extra)
    assert code == EXIT_CANNOT_HOLD
    return json.loads(out)["max_load_N"]


@pytest.mark.parametrize("balance", [(), ALL_JOINTS], ids=["elbow-wrist", "three-joints"])
def test_issue_f02_at_and_around_the_reported_largest_load(capsys, balance) -> None:
    """The issue's commands: `limbsim solve --load 306.4713` (F02, elbow 90 deg) failed with
    exit 4 below the reported 306.47137 N; with three joints, loads just above the largest came
    back ITERATION_LIMIT / SOLVER_ERROR (exit 4) or OPTIMAL with a negative force."""
    largest = _largest_load_json(capsys, *balance)
    extra = ["--balance", *balance] if balance else []
    loads = [largest * (1.0 - d) for d in INSIDE] + ([306.4713] if not balance else [])
    for load in loads:
        code, out, err = _run(capsys, "solve", "--load", repr(load), "--json", *extra)
        data = json.loads(out)
        assert code == EXIT_OK, (load, largest, data["message"])
        assert min(data["forces_N"].values()) >= 0.0, (load, data["forces_N"])
    for d in OUTSIDE:
        load = largest * (1.0 + d)
        code, out, err = _run(capsys, "solve", "--load", repr(load), "--json", *extra)
        data = json.loads(out)
        assert code == EXIT_CANNOT_HOLD, (load, largest, data["status"], data["message"])
        assert data["max_load_N"] == pytest.approx(largest, rel=1e-9)
        code, _, err = _run(capsys, "solve", "--load", repr(load), *extra)  # the text output
        assert code == EXIT_CANNOT_HOLD
        printed = float(err.split("direction: ")[1].split(" N")[0])
        assert printed <= largest  # rounded down: the printed load can be held


EDGE_CASES = [  # objective, balanced joints, backend
    ("F02", ("elbow", "wrist"), "reference"),
    ("F02", ALL_JOINTS, "reference"),
    ("F02", ("elbow", "wrist"), "fast"),
    ("F03", ALL_JOINTS, "fast"),
    ("F01", ("elbow", "wrist"), "reference"),
    ("min_max_normalized_force", ALL_JOINTS, "reference"),
]


@pytest.mark.parametrize("objective, balance, backend", EDGE_CASES)
def test_loads_around_the_largest_load_solve_or_are_infeasible(objective, balance, backend) -> None:
    """Property over random postures: at and below the reported largest load every solve is
    OPTIMAL with forces within their bounds; above it every one is INFEASIBLE and reports the
    same largest load."""
    import limbsim

    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective=objective, balanced=balance, backend=backend)
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(6):
        q = [rng.uniform(0.0, 1.2), rng.uniform(0.2, 2.4), rng.uniform(-0.8, 0.8)]
        largest = solver.solve(q, [limbsim.downward_load(5000.0)]).max_load_N
        if largest is None:  # not even gravity alone can be held here
            continue
        checked += 1
        for d in INSIDE:
            sol = solver.solve(q, [limbsim.downward_load(largest * (1.0 - d))])
            assert sol.success, (q, d, largest, sol.message)
            assert np.all(sol.forces_N >= sol.sharing.lower_bound_N), (q, d)
            assert np.all(sol.forces_N <= sol.sharing.upper_bound_N), (q, d)
        for d in OUTSIDE:
            sol = solver.solve(q, [limbsim.downward_load(largest * (1.0 + d))])
            assert sol.status.name == "INFEASIBLE", (q, d, largest, sol.message)
            assert sol.max_load_N == pytest.approx(largest, rel=1e-9)
    assert checked >= 4


def test_batched_fast_backend_agrees_at_the_largest_load() -> None:
    """solve (batched Newton) calls the same loads holdable or not as single solves."""
    import limbsim

    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective="F02", backend="fast")
    q = np.array([[0.0, np.pi / 2, 0.0], [0.3, 1.2, 0.4], [0.8, 2.0, -0.5]])
    largest = [solver.solve(row, [limbsim.downward_load(5000.0)]).max_load_N for row in q]
    factors = [1.0 - d for d in INSIDE] + [1.0 + d for d in OUTSIDE]
    postures = np.repeat(q, len(factors), axis=0)
    loads = np.array([m * f for m in largest for f in factors])
    batch = solver.solve(postures, [limbsim.PointLoadArray.downward(loads, "hand_end")])
    expected = np.tile([True] * len(INSIDE) + [False] * len(OUTSIDE), len(q))
    np.testing.assert_array_equal(batch.success, expected)
    np.testing.assert_allclose(batch.max_load_N[~expected], np.repeat(largest, len(OUTSIDE)),
                               rtol=1e-9)


# -- item 9: the largest load scales the point load only, whatever was asked ----------------

ELBOW_90_RAD = (0.0, np.pi / 2, 0.0)
HAND_MOMENT_NM = (0.0, 8.0, 0.0)  # the issue's BodyMoment on the hand
ABSURD_LOADS_N = (1e3, 1e6, 1e14, 1e20, 1e100, 1e300)


def _independent_largest_load(model, q, balance, moment) -> float:
    """The LP of max_load_scale on statics computed separately: gravity and the moment fixed,
    the point load's torque per newton from a 1 N load."""
    from limbsim.statics.mechanics import BodyMoment, StaticsSolver, downward_load
    from limbsim.sharing import max_load_scale

    statics = StaticsSolver(model)
    rows = [model.joint_names.index(j) for j in balance]
    fixed = statics.compute(q, [BodyMoment("hand", moment)]).required_torque_Nm[rows]
    unit = statics.compute(q, [downward_load(1.0)])
    return max_load_scale(unit.moment_arms_m[rows], fixed, -unit.load_torque_Nm[rows],
                          np.zeros(model.n_muscles), model.muscle_parameters.fmax_N)


@pytest.mark.parametrize("backend", ["reference", "fast"])
def test_issue_largest_load_with_a_body_moment_is_holdable(backend) -> None:
    import limbsim
    from limbsim.statics.batched import BodyMomentArray, PointLoadArray
    from limbsim.statics.mechanics import BodyMoment

    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective="F02", backend=backend)
    moment = BodyMoment("hand", HAND_MOMENT_NM)
    sol = solver.solve(ELBOW_90_RAD, [limbsim.downward_load(1000.0), moment])
    assert sol.status.name == "INFEASIBLE"
    largest = sol.max_load_N
    expected = _independent_largest_load(model, ELBOW_90_RAD, solver.balanced, HAND_MOMENT_NM)
    assert largest == pytest.approx(expected, rel=1e-9)
    at = solver.solve(ELBOW_90_RAD, [limbsim.downward_load(largest), moment])
    assert at.success, at.message  # the answer can be held, with the moment as given
    above = solver.solve(ELBOW_90_RAD, [limbsim.downward_load(largest * (1 + 1e-6)), moment])
    assert above.status.name == "INFEASIBLE"
    assert above.max_load_N == pytest.approx(largest, rel=1e-9)
    # the batch path, with the moment given once or per posture
    q = np.array([ELBOW_90_RAD] * 3)
    loads = PointLoadArray.downward(np.array([1000.0, largest, largest * (1 + 1e-6)]), "hand_end")
    for moments in (moment, BodyMomentArray("hand", np.tile(HAND_MOMENT_NM, (3, 1)))):
        batch = solver.solve(q, [loads, moments])
        np.testing.assert_array_equal(batch.success, [False, True, False])
        np.testing.assert_allclose(batch.max_load_N[[0, 2]], largest, rtol=1e-9)


@pytest.mark.filterwarnings("error::RuntimeWarning")  # no overflow warnings either
@pytest.mark.parametrize("backend", ["reference", "fast"])
def test_largest_load_does_not_depend_on_the_asked_load(backend) -> None:
    """1e3 N to 1e300 N asked: the same largest load, INFEASIBLE every time, and holdable."""
    import limbsim
    from limbsim.statics.batched import PointLoadArray

    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective="F02", backend=backend)
    reported = []
    for asked in ABSURD_LOADS_N:
        sol = solver.solve(ELBOW_90_RAD, [limbsim.downward_load(asked)])
        assert sol.status.name == "INFEASIBLE", (asked, sol.message)
        assert f"asked: {asked:.6g} N" in sol.message
        reported.append(sol.max_load_N)
    assert reported == pytest.approx([reported[0]] * len(reported), rel=1e-12)
    assert solver.solve(ELBOW_90_RAD, [limbsim.downward_load(reported[0])]).success
    q = np.array([ELBOW_90_RAD] * len(ABSURD_LOADS_N))
    batch = solver.solve(q, [PointLoadArray.downward(np.array(ABSURD_LOADS_N), "hand_end")])
    assert not np.any(batch.success)
    np.testing.assert_allclose(batch.max_load_N, reported[0], rtol=1e-12)


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_cli_absurd_load_is_infeasible_with_the_same_largest_load(capsys) -> None:
    largest = _largest_load_json(capsys)
    for asked in ("1e14", "1e300"):
        code, out, _ = _run(capsys, "solve", "--load", asked, "--json")
        assert code == EXIT_CANNOT_HOLD
        assert json.loads(out)["max_load_N"] == pytest.approx(largest, rel=1e-12)
