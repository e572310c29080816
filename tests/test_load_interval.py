"""The loads along a direction that a posture can hold are an interval: both ends exact.

Issue #20 item 1: an arm held out sideways (shoulder 90 deg, every joint balanced) cannot hold
its own weight, but pushed up at the hand it can, from ~19 N to ~54 N. Every load inside the
reported interval solves OPTIMAL, every load outside it is INFEASIBLE; the largest load no longer
disappears when the interval does not contain 0; the batched closed form, the maps and the
Monte Carlo give the same interval.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import limbsim
from limbsim.cli import main
from limbsim.statics.batched import FastStatics
from limbsim.sharing.largest_load import largest_loads
from limbsim.sharing.load_interval import LOAD_INTERVAL_MARGIN, load_interval
from limbsim.statics.mechanics import BodyMoment, PointLoad, downward_load
from limbsim.sharing import Status
from limbsim.studies.uncertainty.study import ParameterDistributions, monte_carlo

MODEL = limbsim.load_model()
ALL_JOINTS = ("shoulder", "elbow", "wrist")
SIDEWAYS_RAD = np.radians([90.0, 0.0, 0.0])
OUTSIDE = 1e-6  # relative step beyond an end: far beyond the 1e-9 margin, 1e-12 round-off
LP_RTOL = 1e-9  # the closed form against HiGHS: both exact, HiGHS to its tolerances


def up(newtons: float) -> list:
    return [PointLoad("hand_end", (0.0, 0.0, newtons))]


def test_the_issue_command_reports_both_ends(capsys):
    code = main(["solve", "--angles", "90", "0", "0", "--balance", *ALL_JOINTS, "--load", "100",
                 "--load-dir", "0", "0", "1", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 2 and out["status"] == "INFEASIBLE"
    low, high = out["min_load_N"], out["max_load_N"]
    assert 0 < low < 20 and 40 < high < 100  # the issue's 20, 30 and 40 N solve
    assert "The loads that can be held along this direction are" in out["message"]
    for newtons in (20, 30, 40):
        assert main(["solve", "--angles", "90", "0", "0", "--balance", *ALL_JOINTS, "--load",
                     str(newtons), "--load-dir", "0", "0", "1"]) == 0
    capsys.readouterr()


CASES = [  # (angles, loads other than the scaled one, the scaled load per newton, balanced)
    (SIDEWAYS_RAD, [], lambda n: up(n), ALL_JOINTS),
    # the issue's second case: a hand moment the paper's joints cannot hold without a weight
    (np.radians([0.0, 90.0, 0.0]), [BodyMoment("hand", (0.0, -20.0, 0.0))],
     lambda n: [downward_load(n)], None),
]


@pytest.mark.parametrize("backend", ["reference", "fast"])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_loads_inside_both_ends_solve_and_outside_do_not(case, backend):
    q, fixed, scaled, balanced = CASES[case]
    kw = {} if balanced is None else {"balanced": balanced}
    solver = limbsim.PostureSolver(MODEL, objective="F02", backend=backend, **kw)
    far = solver.solve(q, fixed + scaled(1e4))
    assert far.status is Status.INFEASIBLE
    low, high = far.min_load_N, far.max_load_N
    assert low is not None and high is not None and 0 < low < high < 1e4
    for newtons in (low, high, 0.5 * (low + high)):
        sol = solver.solve(q, fixed + scaled(newtons))
        assert sol.status is Status.OPTIMAL, (newtons, sol.message)
    for newtons in (low * (1 - OUTSIDE), high * (1 + OUTSIDE), 0.0):
        sol = solver.solve(q, fixed + scaled(newtons))
        assert sol.status is Status.INFEASIBLE, (newtons, sol.message)
        if newtons > 0:  # the interval does not depend on the load asked
            assert sol.min_load_N == pytest.approx(low, rel=1e-9)
            assert sol.max_load_N == pytest.approx(high, rel=1e-9)


def test_one_joint_closed_form():
    """One joint, a flexor (r1, 0..F1) and an extensor (-r2, 0..F2): the torques they supply are
    [-r2 F2, r1 F1], so ``b + s u`` is held for s between (-r2 F2 - b)/u and (r1 F1 - b)/u."""
    arms = np.array([[0.04, -0.03]])
    lower, upper = np.zeros(2), np.array([500.0, 400.0])
    top, bottom = 0.04 * 500.0, -0.03 * 400.0
    b, u = np.array([25.0]), np.array([-0.2])  # too much flexion torque; the load takes some off
    got = load_interval(arms, b, u, lower, upper)
    assert got.lowest == pytest.approx((top - b[0]) / u[0] * (1 + LOAD_INTERVAL_MARGIN), rel=1e-12)
    assert got.highest == pytest.approx((bottom - b[0]) / u[0] * (1 - LOAD_INTERVAL_MARGIN),
                                        rel=1e-12)
    assert got.lowest > 0 and got.lowest in got and (got.lowest + got.highest) / 2 in got
    # the same torque with the load adding to it: only negative loads would help
    assert load_interval(arms, b, -u, lower, upper) is None
    # holdable without the load: from 0
    inside = load_interval(arms, np.array([5.0]), u, lower, upper)
    assert inside.lowest == 0.0
    assert inside.highest == pytest.approx((bottom - 5.0) / u[0] * (1 - LOAD_INTERVAL_MARGIN))
    # a load that adds no torque: every load or none
    assert load_interval(arms, np.array([5.0]), np.zeros(1), lower, upper).highest == math.inf
    assert load_interval(arms, b, np.zeros(1), lower, upper) is None


def test_the_batched_closed_form_gives_both_ends_of_the_lp():
    """The zonotope formulas, s_max over the normals with d.u > 0 and s_min with d.u < 0, equal
    the two LPs row by row, on postures that need the load (pushed up, weak muscles)."""
    grid = np.array([[s, e, w] for s in np.radians([0, 45, 90, 120])
                     for e in np.radians([0, 45, 90]) for w in np.radians([-30, 0, 30])])
    st = FastStatics(MODEL).compute(grid, [limbsim.PointLoadArray("hand_end", np.tile(
        [0.0, 0.0, 1.0], (len(grid), 1)))])
    fixed = -st.gravity_torque_Nm
    unit = -st.load_torque_Nm
    for strength in (1.0, 0.3):
        upper = np.broadcast_to(strength * MODEL.muscle_parameters.fmax_N, (len(grid), MODEL.n_muscles))
        lower = np.zeros_like(upper)
        got = largest_loads(st.moment_arms_m, fixed, unit, lower, upper)
        needs_load = 0
        for i in range(len(grid)):
            ref = load_interval(st.moment_arms_m[i], fixed[i], unit[i], lower[i], upper[i])
            if ref is None:
                assert math.isnan(got.load[i]) and math.isnan(got.lowest[i]), i
                continue
            assert got.load[i] == pytest.approx(ref.highest, rel=LP_RTOL), i
            assert got.lowest[i] == pytest.approx(ref.lowest, rel=LP_RTOL, abs=1e-9), i
            assert got.holdable[i] == (ref.lowest == 0.0)
            needs_load += ref.lowest > 0
        assert needs_load > 0  # the grid has postures that only a push holds


def test_monte_carlo_strength_is_the_top_of_the_interval():
    """The issue's NaN: an OPTIMAL sample of a posture that needs the load had no strength."""
    fixed = ParameterDistributions(fmax_scale=None, optimal_fibre_length_scale=None,
                                   moment_arm_scale=None, segment_mass_scale=None,
                                   com_offset=None, load_offset_m=None)
    mc = monte_carlo(MODEL, SIDEWAYS_RAD[None], 30.0, samples=2, distributions=fixed,
                     balanced=ALL_JOINTS, load_direction=(0.0, 0.0, 1.0))
    assert np.all(mc.status == "OPTIMAL")
    solver = limbsim.PostureSolver(MODEL, balanced=ALL_JOINTS)
    high = solver.solve(SIDEWAYS_RAD, up(1e4)).max_load_N
    np.testing.assert_allclose(mc.strength_N[:, 0], high, rtol=1e-9)


def test_the_strength_map_lp_gives_the_top_of_the_interval():
    st = FastStatics(MODEL).compute(SIDEWAYS_RAD[None], up(1.0))
    args = (st.moment_arms_m, -st.gravity_torque_Nm, -st.load_torque_Nm,
            np.zeros((1, MODEL.n_muscles)), MODEL.muscle_parameters.fmax_N[None])
    found = largest_loads(*args)
    largest, shares = found.load, found.limit_share
    ref = load_interval(*(a[0] for a in args))
    assert ref.lowest > 0 and largest[0] == pytest.approx(ref.highest, rel=1e-12)
    assert np.sum(shares[0]) == pytest.approx(1.0)


@pytest.mark.parametrize("backend", ["reference", "fast"])
def test_both_ends_hold_over_a_grid_of_postures(backend):
    """The property over postures pushed up at the hand, every joint balanced: each reported
    end solves, 1e-6 beyond it does not (and nothing of the interval is lost to s = 0)."""
    solver = limbsim.PostureSolver(MODEL, objective="F01", balanced=ALL_JOINTS, backend=backend)
    needs_load = 0
    for q in np.radians([[s, e, 0.0] for s in (0.0, 60.0, 90.0, 120.0) for e in (0.0, 90.0)]):
        far = solver.solve(q, up(1e4))
        if far.success or far.max_load_N is None:
            continue
        low, high = far.min_load_N, far.max_load_N
        for newtons in (low, high):
            if newtons > 0:
                assert solver.solve(q, up(newtons)).status is Status.OPTIMAL, (q, newtons)
        beyond = [high * (1 + OUTSIDE)] + ([low * (1 - OUTSIDE)] if low > 0 else [])
        for newtons in beyond:
            assert solver.solve(q, up(newtons)).status is Status.INFEASIBLE, (q, newtons)
        needs_load += low > 0
    assert needs_load >= 1


@pytest.mark.parametrize("backend", ["reference", "fast"])
def test_a_batch_reports_both_ends_as_the_single_solve_does(backend):
    from limbsim.studies.batch.study import solve_batch

    postures = np.array([SIDEWAYS_RAD, SIDEWAYS_RAD])  # rad
    result = solve_batch(postures, loads=[100.0], load_direction=(0.0, 0.0, 1.0), objectives=("F02",),
                         balanced=ALL_JOINTS, backend=backend, processes=1)
    single = limbsim.PostureSolver(MODEL, objective="F02", balanced=ALL_JOINTS).solve(
        SIDEWAYS_RAD, up(100.0))
    table = result.table
    assert set(table.status) == {"INFEASIBLE"}
    np.testing.assert_allclose(table.min_load_N, single.min_load_N, rtol=1e-9)
    np.testing.assert_allclose(table.max_load_N, single.max_load_N, rtol=1e-9)
