"""Tests of limbsim.sharing: closed forms first, then properties on random 23-muscle limbs."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from limbsim.sharing import (
    Bounds,
    ForceSharingProblem,
    Objective,
    SharingResult,
    Status,
    max_load_scale,
    solve_slsqp,
)

# ------------------------------------------------------------------------------------ tolerances

EQUILIBRIUM_TOL_NM = 1e-8  # N·m; required of every solve; polished residuals are ~1e-14 N·m.
EQUILIBRIUM_TOL_RAW_NM = 1e-7  # N·m; without the polish, Clarabel's feasibility tolerance (1e-8,
# relative) on Σσ³'s power cones leaves up to ~1e-8 N·m on torques of tens of N·m.
BOUND_TOL_N = 1e-6  # N; an interior point stays inside up to 1e-8 of Fmax (observed <= 3e-8 N).
CLOSED_FORM_RTOL = 1e-10  # relative; the polished optimum is exact to round-off (~1e-15).
CLOSED_FORM_RTOL_LP = 1e-7  # relative; the min-max LP is not polished: Clarabel's 1e-8 gap.
DUAL_FD_RTOL = 1e-5  # relative to max |dual|; central difference with a 1e-3 relative step on a
# piecewise-smooth f*(tau), whose second-order error is ~1e-6.
# KKT residuals (see KKTResidual; all relative). The polished point is exact to round-off; the
# raw interior point satisfies the conditions to the solver's tolerances. Observed on 45-90
# random limbs per case: polished <= 3e-15; raw stationarity <= 1e-10 for the QPs and LPs; raw
# complementarity <= 1.2e-7. Objectives on power cones (Σσ³, a^p with p != 1, 2) reach 3e-4..1e-2
# raw: muscles near their lower bound stay slightly off it, where the cone's apex carries part of
# the bound multiplier that the bound's own dual then lacks.
KKT_TOL_POLISHED = 1e-12
KKT_STATIONARITY_TOL_RAW = 1e-8
KKT_STATIONARITY_TOL_RAW_CONE = 3e-2
KKT_COMPLEMENTARITY_TOL_RAW = 1e-6
KKT_DUAL_FEASIBILITY_TOL = 1e-12  # conic duals of bounds are >= 0 by construction.
SLSQP_FTOL = 1e-12  # SLSQP's absolute ftol on the normalised objective (values ~1e-2..10).
# SLSQP is the less accurate of the two at that ftol (cvxpy + polish is never worse than it by
# more than round-off); observed: objective 9e-11, forces 3e-4 N, duals 5e-7 of max |dual|.
OBJECTIVE_RTOL = 1e-8
FORCE_ATOL_N = 5e-3  # N
DUAL_RTOL = 1e-5  # relative to max |dual|
NOT_WORSE_RTOL = 1e-12  # relative; ours minus SLSQP's objective, observed <= 3e-15.
RESOLVE_RTOL = 1e-12  # relative; a re-solve runs the same arithmetic as a fresh problem.
LOAD_MARGIN = 1e-3  # relative; at exactly max_load_scale the feasible set has no interior and an
# interior-point solver may stop at OPTIMAL_INACCURATE; 0.1 % inside is a clean OPTIMAL.

# ------------------------------------------------------------------------------------ a limb

JOINTS = ("shoulder", "elbow", "wrist")
# Moment-arm signs about (shoulder, elbow, wrist), positive = flexion; 0 = does not cross.
# Wrist muscles cross the elbow with small arms.
MUSCLE_SIGNS = {
    "deltoid_anterior": (1, 0, 0),
    "deltoid_middle": (1, 0, 0),
    "deltoid_posterior": (-1, 0, 0),
    "pectoralis_major": (1, 0, 0),
    "latissimus_dorsi": (-1, 0, 0),
    "teres_major": (-1, 0, 0),
    "infraspinatus": (-1, 0, 0),
    "coracobrachialis": (1, 0, 0),
    "biceps_long": (1, 1, 0),
    "biceps_short": (1, 1, 0),
    "triceps_long": (-1, -1, 0),
    "brachialis": (0, 1, 0),
    "brachioradialis": (0, 1, 0),
    "triceps_lateral": (0, -1, 0),
    "triceps_medial": (0, -1, 0),
    "anconeus": (0, -1, 0),
    "pronator_teres": (0, 1, 0),
    "flexor_carpi_radialis": (0, 1, 1),
    "flexor_carpi_ulnaris": (0, 1, 1),
    "palmaris_longus": (0, 1, 1),
    "extensor_carpi_radialis_longus": (0, 1, -1),
    "extensor_carpi_radialis_brevis": (0, -1, -1),
    "extensor_carpi_ulnaris": (0, -1, -1),
}
MUSCLES = tuple(MUSCLE_SIGNS)
SIGNS = np.array([MUSCLE_SIGNS[m] for m in MUSCLES], dtype=float).T  # (J, K)
J, K = SIGNS.shape
WRIST = JOINTS.index("wrist")
SMOOTH_OBJECTIVES = [o for o in Objective if o is not Objective.MIN_MAX_NORMALIZED_FORCE]
ALL_CASES = list(itertools.product(Objective, Bounds))
SMOOTH_CASES = list(itertools.product(SMOOTH_OBJECTIVES, Bounds))


@dataclasses.dataclass(frozen=True)
class Limb:
    fmax: np.ndarray  # (K,) N
    pcsa: np.ndarray  # (K,) m²


@dataclasses.dataclass(frozen=True)
class Posture:
    moment_arms: np.ndarray  # (J, K) m
    torque: np.ndarray  # (J,) N·m
    active: np.ndarray  # (K,) N, F_CE(l)
    passive: np.ndarray  # (K,) N, F_PE(l)

    @property
    def state(self) -> dict:
        return {"active_force_N": self.active, "passive_force_N": self.passive}


def make_limb(seed: int = 0) -> Limb:
    rng = np.random.default_rng(seed)
    fmax = rng.uniform(40.0, 1200.0, K)
    specific_tension = rng.uniform(3e5, 1e6, K)  # Pa, the physiological range
    return Limb(fmax=fmax, pcsa=fmax / specific_tension)


def lower_upper(limb: Limb, posture: Posture, objective: Objective, bounds: Bounds):
    if bounds is Bounds.PHYSIOLOGICAL:
        return posture.passive, posture.passive + posture.active
    lower = posture.passive if objective is Objective.SUM_ACTIVATION_POWER else np.zeros(K)
    return lower, limb.fmax


def make_posture(limb: Limb, rng: np.random.Generator, objective: Objective, bounds: Bounds,
                 *, level: float = 0.3) -> Posture:
    """A random posture whose torque some force within the bounds supplies (feasible)."""
    magnitude = rng.uniform(0.01, 0.05, (J, K))  # m
    magnitude[1, 17:] = rng.uniform(0.002, 0.012, 6)  # wrist muscles at the elbow: small arms
    moment_arms = SIGNS * magnitude
    active = limb.fmax * rng.uniform(0.5, 1.0, K)
    passive = limb.fmax * rng.uniform(0.0, 0.1, K)
    draft = Posture(moment_arms, np.zeros(J), active, passive)
    lower, upper = lower_upper(limb, draft, objective, bounds)
    held = lower + (upper - lower) * rng.uniform(0.0, level, K)
    return dataclasses.replace(draft, torque=moment_arms @ held)


def make_problem(limb: Limb, objective: Objective, bounds: Bounds = Bounds.PAPER, **kwargs):
    return ForceSharingProblem(muscle_names=MUSCLES, joint_names=JOINTS, fmax_N=limb.fmax,
                               pcsa_m2=limb.pcsa, objective=objective, bounds=bounds, **kwargs)


@pytest.fixture(scope="module")
def limb() -> Limb:
    return make_limb(0)


# ------------------------------------------------------------------------------------ closed forms

ONE_JOINT = ("elbow",)
TWO_MUSCLES = ("biceps", "brachialis")
R = np.array([0.04, 0.025])  # m, both flexors
FMAX = np.array([600.0, 1000.0])  # N
PCSA = np.array([6e-4, 1.4e-3])  # m²
TAU = 12.0  # N·m; within capacity (r · Fmax = 49 N·m)


def solve_two(objective, **kwargs) -> SharingResult:
    problem = ForceSharingProblem(muscle_names=TWO_MUSCLES, joint_names=ONE_JOINT, fmax_N=FMAX,
                                  pcsa_m2=PCSA, objective=objective)
    result = problem.solve(R[None, :], [TAU], **kwargs)
    assert result.success, result.message
    return result


def test_sum_squared_force_closed_form():
    # min sum F² s.t. r·F = tau: F_i = r_i tau / sum r², f* = tau² / sum r², df*/dtau = 2 tau / sum r².
    result = solve_two(Objective.SUM_SQUARED_FORCE)
    expected = R * TAU / np.sum(R**2)
    np.testing.assert_allclose(result.forces_N, expected, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.objective_value, TAU**2 / np.sum(R**2), rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.dual_Nm, [2 * TAU / np.sum(R**2)], rtol=CLOSED_FORM_RTOL)


def test_sum_squared_normalized_force_closed_form():
    # 2 F_i / Fmax_i² = y r_i  =>  F_i = r_i Fmax_i² tau / sum r_j² Fmax_j², y = 2 tau / sum r² Fmax².
    result = solve_two("F03")
    weight = np.sum(R**2 * FMAX**2)
    np.testing.assert_allclose(result.forces_N, R * FMAX**2 * TAU / weight, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.objective_value, TAU**2 / weight, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.dual_Nm, [2 * TAU / weight], rtol=CLOSED_FORM_RTOL)


def test_sum_cubed_stress_closed_form():
    # 3 F_i² / P_i³ = y r_i  =>  F_i = sqrt(y r_i P_i³ / 3) ∝ (r_i P_i³)^½;
    # r·F = tau fixes the constant: F_i = tau (r_i P_i³)^½ / sum_j (r_j P_j)^(3/2).
    result = solve_two("f02")
    expected = TAU * np.sqrt(R * PCSA**3) / np.sum((R * PCSA) ** 1.5)
    np.testing.assert_allclose(result.forces_N, expected, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.objective_value, np.sum((expected / PCSA) ** 3), rtol=CLOSED_FORM_RTOL)
    assert result.objective.units == "Pa^3"
    np.testing.assert_allclose(result.dual_Nm, [3 * expected[0] ** 2 / (PCSA[0] ** 3 * R[0])], rtol=CLOSED_FORM_RTOL)


def test_sum_activation_power_closed_form():
    # F = F_CE a + F_PE; min sum a² s.t. sum r (F_CE a + F_PE) = tau
    # => a_i = r_i F_CE,i (tau - r·F_PE) / sum (r F_CE)².
    active = np.array([500.0, 700.0])
    passive = np.array([20.0, 5.0])
    result = solve_two(Objective.SUM_ACTIVATION_POWER, active_force_N=active, passive_force_N=passive)
    activation = R * active * (TAU - R @ passive) / np.sum((R * active) ** 2)
    np.testing.assert_allclose(result.forces_N, active * activation + passive, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.objective_value, np.sum(activation**2), rtol=CLOSED_FORM_RTOL)


def test_min_max_normalized_force_closed_form():
    # Both muscles flex: the maximum is smallest when both share it, F_i = t Fmax_i with
    # t = tau / r·Fmax (unique here).
    result = solve_two(Objective.MIN_MAX_NORMALIZED_FORCE)
    t = TAU / (R @ FMAX)
    np.testing.assert_allclose(result.forces_N, t * FMAX, rtol=CLOSED_FORM_RTOL_LP)
    np.testing.assert_allclose(result.objective_value, t, rtol=CLOSED_FORM_RTOL_LP)


def test_antagonist_stays_slack_and_module_example():
    # The module docstring's example: the triceps (negative arm) gets no force, and the
    # flexors share as in the closed form.
    problem = ForceSharingProblem(
        muscle_names=("biceps", "brachialis", "triceps"), joint_names=("elbow",),
        fmax_N=[600.0, 1000.0, 800.0], pcsa_m2=[6e-4, 1e-3, 8e-4],
        objective=Objective.SUM_SQUARED_FORCE)
    result = problem.solve([[0.04, 0.02, -0.02]], [10.0])
    np.testing.assert_allclose(result.force("biceps"), 200.0, rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(result.force("brachialis"), 100.0, rtol=CLOSED_FORM_RTOL)
    assert result.force("triceps") == 0.0  # the polish holds it exactly at its bound
    np.testing.assert_allclose(result.dual_Nm, [10000.0], rtol=CLOSED_FORM_RTOL)
    assert result.lower_bound_dual[2] == pytest.approx(0.02 * 10000.0, rel=CLOSED_FORM_RTOL)


@pytest.mark.parametrize("objective", SMOOTH_OBJECTIVES + [Objective.MIN_MAX_NORMALIZED_FORCE])
def test_dual_is_derivative_of_optimal_cost(limb, objective):
    # dual_Nm[j] = d f*/d tau[j]: compare with a central difference of the optimal value.
    # PAPER bounds: with PHYSIOLOGICAL ones the largest F/Fmax may be a passive force, making the
    # min-max cost independent of tau (a zero dual, correctly, but nothing to test).
    rng = np.random.default_rng(11)
    posture = make_posture(limb, rng, objective, Bounds.PAPER)
    problem = make_problem(limb, objective, Bounds.PAPER)
    result = problem.solve(posture.moment_arms, posture.torque, **posture.state)
    assert result.success, result.message
    step = 1e-3 * np.max(np.abs(posture.torque))
    for joint in range(J):
        delta = np.zeros(J)
        delta[joint] = step
        up = problem.solve(posture.moment_arms, posture.torque + delta, **posture.state)
        down = problem.solve(posture.moment_arms, posture.torque - delta, **posture.state)
        slope = (up.objective_value - down.objective_value) / (2 * step)
        scale = np.max(np.abs(result.dual_Nm))
        assert abs(slope - result.dual_Nm[joint]) <= DUAL_FD_RTOL * scale, (joint, slope, result.dual_Nm)


# ------------------------------------------------------------------------------------ properties


@pytest.mark.parametrize(("objective", "bounds"), ALL_CASES)
def test_every_problem_is_dpp(limb, objective, bounds):
    problem = make_problem(limb, objective, bounds)
    assert problem.is_dpp()
    assert problem.cvxpy_problem.is_dpp()
    assert problem.solver == "CLARABEL"


@pytest.mark.parametrize("polish", [True, False], ids=["polished", "raw"])
@pytest.mark.parametrize(("objective", "bounds"), ALL_CASES)
def test_random_feasible_problems_hold_equilibrium_bounds_and_kkt(limb, objective, bounds, polish):
    # polish=False checks the KKT conditions with cvxpy's own duals of the equilibrium and bounds.
    rng = np.random.default_rng(1)
    problem = make_problem(limb, objective, bounds, polish=polish)
    exact = polish and objective is not Objective.MIN_MAX_NORMALIZED_FORCE  # the LP is never polished
    cubed = objective is Objective.SUM_CUBED_STRESS
    if exact:
        equilibrium_tol, stationarity_tol, complementarity_tol = EQUILIBRIUM_TOL_NM, KKT_TOL_POLISHED, KKT_TOL_POLISHED
    else:
        equilibrium_tol = EQUILIBRIUM_TOL_RAW_NM if cubed else EQUILIBRIUM_TOL_NM
        stationarity_tol = KKT_STATIONARITY_TOL_RAW_CONE if cubed else KKT_STATIONARITY_TOL_RAW
        complementarity_tol = KKT_COMPLEMENTARITY_TOL_RAW
    for _ in range(6):
        posture = make_posture(limb, rng, objective, bounds, level=rng.uniform(0.05, 0.6))
        result = problem.solve(posture.moment_arms, posture.torque, **posture.state)
        assert result.success, result.message
        assert ("polished" in result.message) == exact, result.message
        assert np.max(np.abs(result.residual_Nm)) < equilibrium_tol
        np.testing.assert_allclose(result.residual_Nm, posture.moment_arms @ result.forces_N - posture.torque)
        lower, upper = lower_upper(limb, posture, objective, bounds)
        np.testing.assert_array_equal(result.lower_bound_N, lower)
        np.testing.assert_array_equal(result.upper_bound_N, upper)
        assert np.all(result.forces_N >= lower - BOUND_TOL_N)
        assert np.all(result.forces_N <= upper + BOUND_TOL_N)
        np.testing.assert_array_equal(result.deficit_Nm, np.zeros(J))
        kkt = problem.kkt_residual(result, posture.moment_arms, **posture.state)
        assert kkt.primal_residual_Nm < equilibrium_tol
        assert kkt.bound_violation_N < BOUND_TOL_N
        assert kkt.stationarity < stationarity_tol, kkt
        assert kkt.dual_infeasibility < KKT_DUAL_FEASIBILITY_TOL, kkt
        assert kkt.complementarity < complementarity_tol, kkt


@pytest.mark.parametrize("exponent", [1.0, 1.5, 3.0])
def test_activation_exponents_other_than_two(limb, exponent):
    # p = 1 is an LP, 1.5 and 3 use power cones; only p = 3 is polished (p < 2 has unbounded
    # curvature at a = 0). All must satisfy KKT to their tolerances.
    rng = np.random.default_rng(5)
    objective, bounds = Objective.SUM_ACTIVATION_POWER, Bounds.PHYSIOLOGICAL
    problem = make_problem(limb, objective, bounds, activation_exponent=exponent)
    assert problem.is_dpp()
    posture = make_posture(limb, rng, objective, bounds)
    result = problem.solve(posture.moment_arms, posture.torque, **posture.state)
    assert result.success, result.message
    activation = (result.forces_N - posture.passive) / posture.active
    assert result.objective_value == pytest.approx(np.sum(np.maximum(activation, 0) ** exponent), rel=1e-12)
    kkt = problem.kkt_residual(result, posture.moment_arms, **posture.state)
    assert kkt.primal_residual_Nm < EQUILIBRIUM_TOL_NM
    assert kkt.complementarity < KKT_COMPLEMENTARITY_TOL_RAW, kkt
    assert ("polished" in result.message) == (exponent >= 2.0)
    tolerance = {1.0: KKT_STATIONARITY_TOL_RAW, 1.5: KKT_STATIONARITY_TOL_RAW_CONE, 3.0: KKT_TOL_POLISHED}
    assert kkt.stationarity < tolerance[exponent], kkt


@pytest.mark.parametrize(("objective", "bounds"), SMOOTH_CASES)
def test_cvxpy_agrees_with_slsqp(limb, objective, bounds):
    rng = np.random.default_rng(2)
    problem = make_problem(limb, objective, bounds)
    for _ in range(3):
        posture = make_posture(limb, rng, objective, bounds, level=rng.uniform(0.05, 0.6))
        ours = problem.solve(posture.moment_arms, posture.torque, **posture.state)
        reference = solve_slsqp(
            posture.moment_arms, posture.torque, muscle_names=MUSCLES, joint_names=JOINTS,
            fmax_N=limb.fmax, pcsa_m2=limb.pcsa, objective=objective, bounds=bounds,
            ftol=SLSQP_FTOL, maxiter=500, normalized=True, **posture.state)
        assert ours.success and reference.success, (ours.message, reference.message)
        assert reference.solver == "SLSQP" and reference.iterations > 0
        assert np.max(np.abs(reference.residual_Nm)) < EQUILIBRIUM_TOL_NM
        assert ours.objective_value == pytest.approx(reference.objective_value, rel=OBJECTIVE_RTOL)
        assert ours.objective_value <= reference.objective_value * (1 + NOT_WORSE_RTOL)
        np.testing.assert_allclose(ours.forces_N, reference.forces_N, rtol=0, atol=FORCE_ATOL_N)
        np.testing.assert_allclose(ours.dual_Nm, reference.dual_Nm, rtol=0,
                                   atol=DUAL_RTOL * np.max(np.abs(reference.dual_Nm)))


def test_slsqp_default_ftol_stops_early_on_normalized_force(limb):
    # The paper's formulation (forces in N) with SciPy's default ftol = 1e-6 on Σ(F/Fmax)²:
    # SLSQP reports success but stops well above the optimum, so the result is INACCURATE (its
    # duality gap misses OPTIMALITY_RTOL) with the forces SLSQP returned. Normalising the unknowns
    # (F / Fmax) with the same default ftol reaches the optimum: the cause is the variable
    # scaling (Hessian 2/Fmax² ~ 1e-6 per N² against the identity SLSQP starts from) combined with
    # the absolute tolerance. Observed over 40 random postures: 1 % to 150 % above the optimum.
    rng = np.random.default_rng(3)
    objective = Objective.SUM_SQUARED_NORMALIZED_FORCE
    posture = make_posture(limb, rng, objective, Bounds.PAPER)
    optimum = make_problem(limb, objective).solve(posture.moment_arms, posture.torque)
    common = dict(muscle_names=MUSCLES, joint_names=JOINTS, fmax_N=limb.fmax, pcsa_m2=limb.pcsa,
                  objective=objective)
    paper_like = solve_slsqp(posture.moment_arms, posture.torque, **common)
    assert paper_like.status is Status.INACCURATE, paper_like.message
    assert "stopped early" in paper_like.message
    assert paper_like.objective_value > 1.02 * optimum.objective_value
    assert np.max(np.abs(paper_like.forces_N - optimum.forces_N)) > 1.0  # N
    normalized = solve_slsqp(posture.moment_arms, posture.torque, normalized=True, **common)
    assert normalized.success
    assert normalized.objective_value == pytest.approx(optimum.objective_value, rel=1e-6)


def test_slsqp_rejects_min_max():
    with pytest.raises(ValueError, match="non-smooth"):
        solve_slsqp(R[None, :], [TAU], muscle_names=TWO_MUSCLES, joint_names=ONE_JOINT, fmax_N=FMAX,
                    pcsa_m2=PCSA, objective=Objective.MIN_MAX_NORMALIZED_FORCE)


@pytest.mark.parametrize("objective", list(Objective))
def test_resolve_matches_fresh_problem(limb, objective):
    rng = np.random.default_rng(4)
    bounds = Bounds.PHYSIOLOGICAL
    reused = make_problem(limb, objective, bounds)
    first, second = (make_posture(limb, rng, objective, bounds) for _ in range(2))
    reused.solve(first.moment_arms, first.torque, **first.state)
    again = reused.solve(second.moment_arms, second.torque, **second.state)
    fresh = make_problem(limb, objective, bounds).solve(second.moment_arms, second.torque, **second.state)
    assert again.success and fresh.success
    np.testing.assert_allclose(again.forces_N, fresh.forces_N, rtol=RESOLVE_RTOL, atol=1e-12)
    np.testing.assert_allclose(again.dual_Nm, fresh.dual_Nm, rtol=RESOLVE_RTOL)
    assert again.objective_value == pytest.approx(fresh.objective_value, rel=RESOLVE_RTOL)


# ------------------------------------------------------------------------------------ infeasible


def wrist_overload(limb: Limb, objective: Objective):
    """A posture whose wrist needs more flexion torque than its muscles give (fixed + s u)."""
    rng = np.random.default_rng(6)
    posture = make_posture(limb, rng, objective, Bounds.PHYSIOLOGICAL, level=0.1)
    per_newton = np.array([0.0, 0.0, 0.08])  # N·m per N: a hand load 8 cm from the wrist
    return posture, per_newton


@pytest.mark.parametrize("objective", [Objective.SUM_SQUARED_FORCE, Objective.SUM_ACTIVATION_POWER,
                                       Objective.MIN_MAX_NORMALIZED_FORCE])
def test_infeasible_load_names_joint_and_largest_load(limb, objective):
    posture, per_newton = wrist_overload(limb, objective)
    problem = make_problem(limb, objective, Bounds.PHYSIOLOGICAL)
    load = 5000.0  # N, far beyond the wrist flexors
    result = problem.solve(posture.moment_arms, posture.torque + load * per_newton,
                           load_torque_per_newton_Nm=per_newton, load_N=load, **posture.state)
    assert result.status is Status.INFEASIBLE and not result.success
    assert np.all(np.isnan(result.forces_N)) and math.isnan(result.objective_value)
    assert result.deficit_Nm[WRIST] > 0  # lacks flexion torque
    np.testing.assert_array_equal(np.delete(result.deficit_Nm, WRIST), 0.0)
    assert "'wrist'" in result.message and "'elbow'" not in result.message
    assert "flexion" in result.message
    # What the wrist flexors can give at most, beyond what the rest of the torque needs, bounds the
    # deficit from below: the deficit LP must not report less than the plain capacity shortfall.
    lower, upper = posture.passive, posture.passive + posture.active
    arms = posture.moment_arms[WRIST]
    capacity = arms @ np.where(arms > 0, upper, lower)
    assert result.deficit_Nm[WRIST] == pytest.approx(
        posture.torque[WRIST] + load * per_newton[WRIST] - capacity, rel=1e-9)

    largest = result.max_load_scale
    assert largest is not None and 0 < largest < load
    printed = float(result.message.split("can be held is ")[1].split(" N")[0])
    assert largest * (1 - 1e-5) <= printed <= largest  # six digits, rounded down: holdable
    held = problem.solve(posture.moment_arms, posture.torque + (1 - LOAD_MARGIN) * largest * per_newton,
                         **posture.state)
    assert held.success, held.message
    dropped = problem.solve(posture.moment_arms, posture.torque + (1 + LOAD_MARGIN) * largest * per_newton,
                            **posture.state)
    assert dropped.status is Status.INFEASIBLE


def test_max_load_scale_function(limb):
    posture, per_newton = wrist_overload(limb, Objective.SUM_SQUARED_FORCE)
    lower, upper = posture.passive, posture.passive + posture.active
    largest = max_load_scale(posture.moment_arms, posture.torque, per_newton, lower, upper)
    arms = posture.moment_arms[WRIST]
    capacity = arms @ np.where(arms > 0, upper, lower)
    # Only the wrist limits this load: the largest load uses the whole wrist flexor capacity.
    assert largest == pytest.approx((capacity - posture.torque[WRIST]) / per_newton[WRIST], rel=1e-7)
    assert max_load_scale(posture.moment_arms, posture.torque, np.zeros(J), lower, upper) == math.inf
    with pytest.raises(ValueError, match="Even at zero load.*'wrist'"):
        max_load_scale(posture.moment_arms, posture.torque + 1e4 * per_newton, per_newton, lower, upper,
                       joint_names=JOINTS)


def test_unholdable_even_without_load_is_reported(limb):
    posture, per_newton = wrist_overload(limb, Objective.SUM_SQUARED_FORCE)
    problem = make_problem(limb, Objective.SUM_SQUARED_FORCE, Bounds.PHYSIOLOGICAL)
    # The fixed part alone overloads the wrist; the load (10 N) only adds to it.
    torque = posture.torque + 1e4 * per_newton
    result = problem.solve(posture.moment_arms, torque, load_torque_per_newton_Nm=per_newton, load_N=10.0,
                           **posture.state)
    assert result.status is Status.INFEASIBLE
    assert result.max_load_scale is None
    assert "Even without the load" in result.message


def test_passive_force_above_fmax_is_infeasible_with_paper_bounds():
    problem = ForceSharingProblem(muscle_names=TWO_MUSCLES, joint_names=ONE_JOINT, fmax_N=FMAX, pcsa_m2=PCSA,
                                  objective=Objective.SUM_ACTIVATION_POWER, bounds=Bounds.PAPER)
    result = problem.solve(R[None, :], [TAU], active_force_N=[500.0, 700.0], passive_force_N=[700.0, 5.0])
    assert result.status is Status.INFEASIBLE
    assert "'biceps'" in result.message and "Bounds.PHYSIOLOGICAL" in result.message


# ------------------------------------------------------------------------------------ API and errors


@pytest.mark.parametrize(("text", "member"), [
    ("F01", Objective.SUM_SQUARED_FORCE), ("f02", Objective.SUM_CUBED_STRESS),
    ("F03", Objective.SUM_SQUARED_NORMALIZED_FORCE), ("sum_activation_power", Objective.SUM_ACTIVATION_POWER),
    ("MIN_MAX_NORMALIZED_FORCE", Objective.MIN_MAX_NORMALIZED_FORCE), ("Sum_Squared_Force", Objective.SUM_SQUARED_FORCE),
    (Objective.SUM_CUBED_STRESS, Objective.SUM_CUBED_STRESS),
])
def test_objective_parse(text, member):
    assert Objective.parse(text) is member


def test_objective_parse_unknown_lists_all_names():
    with pytest.raises(ValueError) as info:
        Objective.parse("F04")
    message = str(info.value)
    assert "'F04'" in message
    for member in Objective:  # each once, in the case of its value (any case is accepted)
        assert member.value in message
    for alias in ("F01", "F02", "F03"):
        assert alias in message
    with pytest.raises(TypeError, match="int"):
        Objective.parse(3)


def test_bounds_parse():
    assert Bounds.parse("physiological") is Bounds.PHYSIOLOGICAL
    assert Bounds.parse("PAPER") is Bounds.PAPER
    with pytest.raises(ValueError, match="paper, physiological"):
        Bounds.parse("loose")


def test_shape_errors_name_expected_and_got(limb):
    problem = make_problem(limb, Objective.SUM_SQUARED_FORCE)
    with pytest.raises(ValueError, match=r"moment_arms_m must have shape \(3, 23\).*got shape \(23, 3\)"):
        problem.solve(np.zeros((K, J)), np.zeros(J))
    with pytest.raises(ValueError, match=r"required_torque_Nm must have shape \(3,\).*got shape \(2,\)"):
        problem.solve(np.zeros((J, K)), np.zeros(2))
    with pytest.raises(ValueError, match=r"fmax_N must have shape \(23,\)"):
        ForceSharingProblem(muscle_names=MUSCLES, joint_names=JOINTS, fmax_N=limb.fmax[:-1],
                            pcsa_m2=limb.pcsa, objective="F01")


def test_non_finite_inputs_name_the_argument(limb):
    problem = make_problem(limb, Objective.SUM_ACTIVATION_POWER, Bounds.PHYSIOLOGICAL)
    posture = make_posture(limb, np.random.default_rng(7), Objective.SUM_ACTIVATION_POWER, Bounds.PHYSIOLOGICAL)
    arms = posture.moment_arms.copy()
    arms[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"moment_arms_m contains a non-finite value nan at index \(1, 4\)"):
        problem.solve(arms, posture.torque, **posture.state)
    with pytest.raises(ValueError, match="required_torque_Nm contains a non-finite value inf"):
        problem.solve(posture.moment_arms, [0.0, np.inf, 0.0], **posture.state)
    with pytest.raises(ValueError, match="passive_force_N contains a non-finite"):
        problem.solve(posture.moment_arms, posture.torque, active_force_N=posture.active,
                      passive_force_N=np.full(K, np.nan))


def test_value_errors_say_what_to_do(limb):
    problem = make_problem(limb, Objective.SUM_ACTIVATION_POWER)
    posture = make_posture(limb, np.random.default_rng(8), Objective.SUM_ACTIVATION_POWER, Bounds.PAPER)
    with pytest.raises(ValueError, match="missing active_force_N and passive_force_N"):
        problem.solve(posture.moment_arms, posture.torque)
    negative_active = posture.active.copy()
    negative_active[3] = -1.0  # (0 is allowed: the muscle is held at its passive force)
    with pytest.raises(ValueError, match=f"active_force_N must be >= 0.*'{MUSCLES[3]}'"):
        problem.solve(posture.moment_arms, posture.torque, active_force_N=negative_active,
                      passive_force_N=posture.passive)
    with pytest.raises(ValueError, match="give both"):
        problem.solve(posture.moment_arms, posture.torque, load_N=3.0, **posture.state)
    with pytest.raises(ValueError, match="activation_exponent must be a finite number >= 1"):
        make_problem(limb, Objective.SUM_ACTIVATION_POWER, activation_exponent=0.5)
    with pytest.raises(ValueError, match=f"fmax_N must be > 0.*'{MUSCLES[0]}'"):
        ForceSharingProblem(muscle_names=MUSCLES, joint_names=JOINTS, fmax_N=np.r_[0.0, limb.fmax[1:]],
                            pcsa_m2=limb.pcsa, objective="F01")
    with pytest.raises(ValueError, match="repeated: elbow"):
        ForceSharingProblem(muscle_names=MUSCLES, joint_names=("elbow", "elbow", "wrist"), fmax_N=limb.fmax,
                            pcsa_m2=limb.pcsa, objective="F01")
    with pytest.raises(ValueError, match="not installed.*CLARABEL"):
        make_problem(limb, Objective.SUM_SQUARED_FORCE, solver="NO_SUCH_SOLVER")
    with pytest.raises(ValueError, match="OSQP cannot solve the SUM_CUBED_STRESS"):
        make_problem(limb, Objective.SUM_CUBED_STRESS, solver="OSQP")


def test_result_accessors_and_immutability():
    result = solve_two(Objective.SUM_SQUARED_FORCE)
    assert result.forces_by_name() == {"biceps": result.forces_N[0], "brachialis": result.forces_N[1]}
    assert result.force("biceps") == result.forces_N[0]
    with pytest.raises(KeyError, match="Unknown muscle 'triceps'; this result has biceps, brachialis"):
        result.force("triceps")
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.status = Status.SOLVER_ERROR
    with pytest.raises(ValueError, match="read-only"):
        result.forces_N[0] = 0.0
    assert result.solve_time_s > 0 and result.iterations > 0 and result.solver == "CLARABEL"


def test_inaccurate_solver_status_is_a_failure_with_nan_forces(limb):
    # An iteration limit of 2 cannot reach OPTIMAL; the result must say so and carry NaN forces.
    posture = make_posture(limb, np.random.default_rng(9), Objective.SUM_SQUARED_FORCE, Bounds.PAPER)
    problem = make_problem(limb, Objective.SUM_SQUARED_FORCE,
                           solver_options={"max_iter": 2})
    result = problem.solve(posture.moment_arms, posture.torque)
    assert not result.success
    assert result.status in (Status.ITERATION_LIMIT, Status.INACCURATE)
    assert np.all(np.isnan(result.forces_N))
    assert "numerical failure" in result.message


def test_the_formulation_is_what_both_solvers_read() -> None:
    """FastSharing is built from the cvxpy problem's own validated formulation, not a copy."""
    from limbsim.statics.batched import FastSharing
    from limbsim.sharing import Formulation

    problem = ForceSharingProblem(muscle_names=("a", "b"), joint_names=("elbow",),
                                  fmax_N=[100.0, 200.0], pcsa_m2=[1e-4, 2e-4], objective="F02")
    assert isinstance(problem.formulation, Formulation)
    assert problem.formulation.scale == problem.objective_scale
    assert FastSharing(problem)._setup is problem.formulation
    with pytest.raises(ValueError, match="fmax_N"):
        Formulation.create(("a", "b"), ("elbow",), [100.0, -1.0], [1e-4, 2e-4], "F02", "paper", 2.0)
