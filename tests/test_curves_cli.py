"""--curves on limbsim solve and limbsim batch, and solve_batch(curves=...)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from limbsim.studies.batch.study import solve_batch
from limbsim.cli import EXIT_BAD_INPUT, EXIT_OK, main
from limbsim.statics.mechanics import downward_load
from limbsim.models.paper_arm.model import load_model
from limbsim.solve.posture_solver import PostureSolver

ELBOW_90 = np.array([0.0, math.pi / 2, 0.0])
ACTIVATION_TOL = 1e-9  # the same solve in and out of the CLI; JSON keeps 17 digits


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("choice", ["paper", "millard", "mujoco"])
def test_solve_json_names_the_curves_and_its_activations_follow_them(capsys, choice: str) -> None:
    code, out, _ = _run(capsys, "solve", "--curves", choice, "--bounds", "physiological", "--json")
    assert code == EXIT_OK
    data = json.loads(out)
    assert data["curves"] == choice
    sol = PostureSolver(load_model(), bounds="physiological", curves=choice).solve(
        ELBOW_90, [downward_load(30.0)])
    for name, a in sol.activations_by_name().items():
        assert data["activations"][name] == pytest.approx(a, abs=ACTIVATION_TOL)


def test_solve_defaults_to_the_papers_curves_and_says_so(capsys) -> None:
    code, out, _ = _run(capsys, "solve")
    assert code == EXIT_OK
    assert out.splitlines()[0].startswith("limbsim solve (anatomical model, paper muscle curves)")


def test_curves_with_a_mujoco_model_is_one_message(capsys) -> None:
    code, out, err = _run(capsys, "solve", "--model", "some.xml", "--curves", "millard")
    assert code == EXIT_BAD_INPUT and out == ""
    assert err.strip().splitlines() == [
        "limbsim solve: error: --curves chooses the paper arm's muscle curves; a MuJoCo model "
        "(--model) uses MuJoCo's own. Drop --curves with --model."]


def test_batch_under_millard_curves_equals_single_solves_and_records_them(tmp_path) -> None:
    q = np.array([[0.0, math.pi / 2, 0.0], [0.0, 1.0, 0.2]])
    result = solve_batch(q, loads=[30.0], bounds="physiological", curves="millard")
    model = load_model()
    solver = PostureSolver(model, bounds="physiological", curves="millard")
    table = result.table
    for i, qi in enumerate(q):
        single = solver.solve(qi, [downward_load(30.0)])
        rows = table[table.posture_id == table.posture_id.unique()[i]]
        np.testing.assert_allclose(rows.activation.to_numpy(), single.activations, atol=1e-9)
    out = tmp_path / "r.csv"
    solve_batch(q, loads=[30.0], curves="mujoco", out=out, keep_in_memory=False)
    record = json.loads((tmp_path / "r.csv.settings.json").read_text())
    assert record["settings"]["curves"] == "mujoco"
    with pytest.raises(ValueError, match=r"'paper' now"):  # resuming with other curves refuses
        solve_batch(q, loads=[30.0], out=out, keep_in_memory=False)


def test_batch_refuses_curves_with_a_generic_model() -> None:
    with pytest.raises(ValueError, match=r"curves='millard' chooses the paper arm's muscle curves"):
        solve_batch(np.zeros((1, 3)), model="myoelbow", curves="millard")
    with pytest.raises(ValueError, match=r"Unknown muscle curves 'hill'"):
        solve_batch(np.zeros((1, 3)), curves="hill")
