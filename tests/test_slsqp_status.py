"""SLSQP's "success" is checked against OPTIMALITY_RTOL like any cvxpy "optimal" (review finding 2).

SciPy's SLSQP stops on an absolute change of the objective; in the paper's formulation (forces in
N) on Σ(F/Fmax)² and Σa² it stops well above the optimum while calling itself successful. Such a
point is reported INACCURATE (its forces kept), so the command line exits 4 and a batch counts it
as failed; a converged SLSQP (scaled unknowns, ftol 1e-12) stays OPTIMAL.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from limbsim.cli import EXIT_SOLVER_FAILED, main
from limbsim.statics.mechanics import downward_load
from limbsim.models.paper_arm.model import load_model
from limbsim.sharing import OPTIMALITY_RTOL, Status
from limbsim.solve.posture_solver import PostureSolver

CLI_DEFAULT_ANGLES_RAD = np.radians([0.0, 90.0, 0.0])  # `limbsim solve` without --angles
CLI_DEFAULT_LOAD = (30.0, "hand_end")  # 30 N straight down at the end of the hand
EARLY_STOP_OBJECTIVES = ("F03", "sum_activation_power")  # the review's two cases
TIGHT_FTOL = 1e-12  # SLSQP's ftol on the scaled objective: converges (limbsim.models.paper_arm.reproduce)


@pytest.fixture(scope="module")
def model():
    return load_model()


def _solve(model, objective, **options):
    solver = PostureSolver(model, objective=objective, **options)
    return solver.solve(CLI_DEFAULT_ANGLES_RAD, [downward_load(*CLI_DEFAULT_LOAD)])


@pytest.mark.parametrize("objective", EARLY_STOP_OBJECTIVES)
def test_slsqp_early_stop_is_inaccurate_with_its_forces(model, objective):
    optimum = _solve(model, objective)  # Clarabel
    early = _solve(model, objective, solver="SLSQP")
    assert optimum.success, optimum.sharing.message
    # the point SLSQP returned is well above the optimum (the review saw 18 % and 14 %)
    assert early.sharing.objective_value > optimum.sharing.objective_value * (1 + 1e3 * OPTIMALITY_RTOL)
    assert early.status is Status.INACCURATE
    assert not early.success
    assert np.all(np.isfinite(early.sharing.forces_N))
    assert np.max(np.abs(early.sharing.residual_Nm)) < 1e-6
    message = early.sharing.message
    assert "stopped early" in message and "duality gap" in message and "%" in message, message
    assert math.isfinite(early.sharing.objective_value)


@pytest.mark.parametrize("objective", EARLY_STOP_OBJECTIVES)
def test_cli_slsqp_early_stop_exits_solver_failed(capsys, objective):
    code = main(["solve", "--solver", "SLSQP", "--objective", objective, "--json"])
    out, _ = capsys.readouterr()
    assert code == EXIT_SOLVER_FAILED
    report = json.loads(out)
    assert report["status"] == "INACCURATE" and report["success"] is False


@pytest.mark.parametrize("objective", EARLY_STOP_OBJECTIVES)
def test_converged_slsqp_stays_optimal_and_agrees_with_clarabel(model, objective):
    optimum = _solve(model, objective)
    tight = _solve(model, objective, solver="SLSQP", slsqp_ftol=TIGHT_FTOL, slsqp_normalized=True)
    assert tight.status is Status.OPTIMAL, tight.sharing.message
    assert tight.sharing.objective_value == pytest.approx(optimum.sharing.objective_value,
                                                          rel=OPTIMALITY_RTOL)
    np.testing.assert_allclose(tight.sharing.forces_N, optimum.sharing.forces_N, rtol=0, atol=1e-3)
