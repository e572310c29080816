"""Loads at the edge of what the muscles can hold: the reported largest load solves.

At the largest holdable load the feasible set of forces is a sliver (the reported value is 1e-9
inside the LP's optimum), and Clarabel's interior point stops "optimal" balancing the torque only
to its feasibility tolerance (~1e-6 N·m here, more than limbsim accepts) with the multipliers of
the muscles that leave their bounds by a hair not yet separated from the held ones. The
active-set polish must still find the exact optimum there (issue #20, items 2 and 6).
"""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.statics.mechanics import downward_load
from limbsim.sharing import Status
from limbsim.solve.posture_solver import PostureSolver

# issue #20 item 2: F02, physiological bounds, the paper's balanced joints (elbow, wrist)
ITEM_2_ANGLES_RAD = (1.9163529511943125, 0.0031407642858424854, 0.09607330382529633)
ITEM_2_LOAD_N = 100.65189608814867  # the largest holdable load as reported then
# issue #20 item 6: test_single_posture's case 176 (F02, paper bounds)
ITEM_6_ANGLES_RAD = (3.14159265359, 1.7453292519933334, 0.08726646259999993)


@pytest.fixture(scope="module")
def model():
    return limbsim.load_model()


def test_the_issue_load_at_the_reported_maximum_solves(model):
    solver = PostureSolver(model, objective="F02", bounds="physiological")
    sol = solver.solve(np.array(ITEM_2_ANGLES_RAD), [downward_load(ITEM_2_LOAD_N)])
    assert sol.status is Status.OPTIMAL, sol.message
    assert np.max(np.abs(sol.sharing.residual_Nm)) <= 1e-9


@pytest.mark.parametrize("angles, bounds", [(ITEM_2_ANGLES_RAD, "physiological"),
                                            (ITEM_6_ANGLES_RAD, "paper")])
def test_the_reported_maximum_itself_solves_and_just_beyond_does_not(model, angles, bounds):
    solver = PostureSolver(model, objective="F02", bounds=bounds)
    q = np.array(angles)
    largest = solver.solve(q, [downward_load(1e4)]).max_load_N
    assert largest is not None and 0 < largest < 1e4
    held = solver.solve(q, [downward_load(largest)])
    assert held.status is Status.OPTIMAL, held.message
    assert np.max(np.abs(held.sharing.residual_Nm)) <= 1e-9
    assert solver.solve(q, [downward_load(largest * (1 + 1e-6))]).status is Status.INFEASIBLE


def test_at_the_edge_the_reference_is_polished_to_the_exact_optimum(model):
    """F02 (power cones, the least accurate interior point) on a grid spanning every joint:
    at the reported largest load and 1e-6 below it the polish verifies, so equilibrium holds to
    round-off rather than to the interior point's ~1e-6 N·m (which the acceptance test of
    1e-6 N·m then sometimes refused: test_single_posture's case 176)."""
    import itertools

    solver = PostureSolver(model, objective="F02")
    lo, hi = model.joint_ranges_rad.T
    axes = [np.linspace(lo[k], hi[k], n) for k, n in enumerate((2, 4, 3))]
    edges = 0
    for q in itertools.product(*axes):
        q = np.array(q)
        largest = solver.solve(q, [downward_load(5000.0)]).max_load_N
        if largest is None:
            continue
        for scale in (1 - 1e-6, 1.0):
            sol = solver.solve(q, [downward_load(largest * scale)])
            assert sol.status is Status.OPTIMAL, sol.message
            assert "polished" in sol.message, sol.message
            assert np.max(np.abs(sol.sharing.residual_Nm)) <= 1e-9
            edges += 1
    assert edges >= 20
