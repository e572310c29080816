"""Properties of the whole pipeline on the real model, over random postures and loads.

Postures are drawn inside ``model.joint_ranges_rad`` (edges included), loads with a magnitude of
0..400 N, a direction on the unit sphere and a point among ``model.load_sites``. Whatever is
drawn, a solve either holds the posture (equilibrium to ``EQUILIBRIUM_TOL_NM``, every force
within its bounds) or fails because the load cannot be held, and then the largest holdable load
it reports is itself held. The cvxpy result agrees with the SLSQP reference wherever SLSQP
converges, and the moment arms are the finite differences of MuJoCo's tendon lengths.

Hypothesis runs derandomised (the examples are a function of the test alone) without its
example database, so CI runs the same examples every time. Solvers are built once per module:
a re-solve costs ~5 ms.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, Phase, event, example, given, settings
from hypothesis import strategies as st

from limbsim.models.paper_arm.model import arm_build
from limbsim import PointLoad, PostureSolver, Status, load_model
from limbsim.statics.mechanics import StaticsSolver
from limbsim.sharing import Bounds, Objective, solve_slsqp

# -- tolerances, each with its reason ------------------------------------------------------

EQUILIBRIUM_TOL_NM = 1e-8  # N·m; the contract of a successful solve (polished residuals are
# ~1e-14 N·m, raw interior points of the Σσ³ power cones ~1e-10 N·m).
BOUND_TOL_N = 1e-6  # N; the min-max LP is not polished and its interior point may sit ~1e-11 N
# outside a bound; polished points are clipped exactly. A micronewton decides nothing.
HOLDABLE_FRACTION = 0.999  # the reported largest load, less 0.1 %, must be held: exactly at the
# maximum the feasible set has no interior and an interior-point solver may fail there.
UNHOLDABLE_FRACTION = 1.001  # 0.1 % above the reported largest load must not be held: the LP's
# own margin (1e-9 relative) is far below this.
SLSQP_FTOL = 1e-12  # absolute, on the normalised objective (values 1e-2..10): SLSQP converges
# to ~1e-10 relative (see limbsim.sharing.solve_slsqp) at ordinary loads.
SLSQP_FTOL_TIGHT = 1e-16  # a second SLSQP run where the first is more than OBJECTIVE_RTOL
# above the cvxpy optimum: near-zero torques (gravity only, elbow straight), where Σσ³ is nearly
# flat and an absolute ftol is a loose relative one (observed 1.004e-6 at ftol 1e-12; 4e-13
# at 1e-16). It may fail ("Positive directional derivative"); the first run is kept then.
SLSQP_TIGHT_MAXITER = 3000
OBJECTIVE_RTOL = 1e-6  # relative; observed <= 1e-8 at ordinary loads (F02, the least accurate).
FORCE_ATOL_N = 1e-3  # N; for forces that the objective pins down (see _force_tolerance_N).
NOT_WORSE_RTOL = 1e-9  # relative; cvxpy + polish is never worse than SLSQP beyond round-off.
FD_STEP_RAD = 1e-5  # central difference: truncation ~step² L''' ~ 1e-11 m, round-off
# ~eps L / step ~ 1e-11 m (observed maximum error 3e-11 m over 300 random postures).
FD_TOL_M = 1e-8  # m; 300x the observed error, still 1e-6 of a typical 1-5 cm moment arm.

MAX_LOAD_N = 400.0

# -- examples per test: 900 + 400 + 300 = 1600 in all (~30 s) ------------------------------

SOLVE_EXAMPLES = 900
SLSQP_EXAMPLES = 400
MOMENT_ARM_EXAMPLES = 300


def _settings(n: int) -> settings:
    # No explain phase: on a failure it re-runs the example hundreds of times (minutes here).
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow],
                    phases=[Phase.explicit, Phase.generate, Phase.shrink])


# -- the models and solvers, built once ----------------------------------------------------

ANATOMICAL = load_model("anatomical")
PAPER = load_model("paper")
MODELS = {"anatomical": ANATOMICAL, "paper": PAPER}

# One solver per configuration worth distinguishing: each objective of the paper, AnyBody's LP,
# the physiological bounds (bounds that move with the posture), the shoulder balanced as well
# (often unholdable: the frame no longer helps) and the paper's routing (unholdable in many
# postures), and OpenSim's activation objective (needs the Hill state).
CONFIGURATIONS = {
    "F01": (ANATOMICAL, dict(objective="F01")),
    "F02": (ANATOMICAL, dict(objective="F02")),
    "F03": (ANATOMICAL, dict(objective="F03")),
    "min_max": (ANATOMICAL, dict(objective="min_max_normalized_force")),
    "F02_physiological": (ANATOMICAL, dict(objective="F02", bounds="physiological")),
    "activation_physiological": (ANATOMICAL, dict(objective="sum_activation_power",
                                                  bounds="physiological")),
    "F02_shoulder_too": (ANATOMICAL, dict(objective="F02",
                                          balanced=("shoulder", "elbow", "wrist"))),
    "F02_paper_routing": (PAPER, dict(objective="F02")),
}
SOLVERS = {name: PostureSolver(model, **kwargs) for name, (model, kwargs) in
           CONFIGURATIONS.items()}
STATICS = {name: StaticsSolver(model) for name, model in MODELS.items()}  # independent of SOLVERS


# -- strategies ----------------------------------------------------------------------------


def _angles(model, margin: float = 0.0) -> st.SearchStrategy[np.ndarray]:
    """Joint angles (3,) rad inside the joint ranges shrunk by ``margin`` at each end."""
    return st.tuples(*[st.floats(float(lo) + margin, float(hi) - margin, allow_nan=False)
                       for lo, hi in model.joint_ranges_rad]).map(np.array)


@st.composite
def _directions(draw) -> np.ndarray:
    """A unit vector (3,), uniform on the sphere (Archimedes: z uniform in [-1, 1], azimuth
    uniform); Hypothesis's edges give straight up, straight down and the X axis."""
    z = draw(st.floats(-1.0, 1.0))
    azimuth = draw(st.floats(0.0, 2.0 * math.pi))
    r = math.sqrt(max(0.0, 1.0 - z * z))
    return np.array([r * math.cos(azimuth), r * math.sin(azimuth), z])


@st.composite
def _cases(draw, names=tuple(CONFIGURATIONS)):
    """(configuration name, joint angles, load magnitude N, unit direction, load site)."""
    name = draw(st.sampled_from(names))
    model = SOLVERS[name].model
    return (name, draw(_angles(model)), draw(st.floats(0.0, MAX_LOAD_N)), draw(_directions()),
            draw(st.sampled_from(model.load_sites)))


def _load(site: str, newtons: float, direction: np.ndarray) -> list[PointLoad]:
    return [PointLoad(site, tuple(newtons * direction))] if newtons > 0 else []


def _check_holds(name: str, solver: PostureSolver, q: np.ndarray, loads: list[PointLoad]):
    """Solve and check equilibrium and bounds independently of the solver; returns the solution."""
    sol = solver.solve(q, loads)
    assert sol.success, f"{name}: {sol.status.name}: {sol.message}"
    model = solver.model
    statics = STATICS[arm_build(model).variant.value].compute(q, loads)  # its own MjData
    rows = [model.joint_names.index(j) for j in solver.balanced]
    residual = statics.moment_arms_m[rows] @ sol.forces_N - statics.required_torque_Nm[rows]
    assert np.max(np.abs(residual)) <= EQUILIBRIUM_TOL_NM, (name, residual)
    if solver.bounds is Bounds.PHYSIOLOGICAL:
        lower = sol.hill.passive_force_N
        upper = sol.hill.passive_force_N + sol.hill.active_force_N
    else:
        lower = (sol.hill.passive_force_N if solver.objective is Objective.SUM_ACTIVATION_POWER
                 else np.zeros(model.n_muscles))
        upper = model.muscle_parameters.fmax_N
    assert np.all(sol.forces_N >= lower - BOUND_TOL_N), (name, sol.forces_N - lower)
    assert np.all(sol.forces_N <= upper + BOUND_TOL_N), (name, upper - sol.forces_N)
    live = np.array([n not in sol.slack_muscles for n in model.muscle_names])
    assert np.all(np.isfinite(sol.activations[live])), name
    return sol


# -- properties ----------------------------------------------------------------------------


@_settings(SOLVE_EXAMPLES)
@given(case=_cases())
# Found by this test, kept as regressions: Clarabel failed 0.1 % inside the largest load
# (fixed by a third attempt with shorter steps, limbsim.sharing.FALLBACK_SOLVER_OPTIONS) ...
@example(case=("F02_shoulder_too", np.zeros(3), 97.0, np.array([1.0, 0.0, 0.0]),
               "elbow_centre"))
# ... and called "optimal" forces far outside their bounds 0.1 % above it (now rejected).
@example(case=("F02_paper_routing", np.array([0.17256307, 1.38199982, 1.0122295]), 307.93,
               np.array([-0.70409862, -0.64887418, -0.28845698]), "hand_com"))
def test_a_solve_holds_the_posture_or_reports_the_largest_load_it_can(case) -> None:
    name, q, newtons, direction, site = case
    solver = SOLVERS[name]
    loads = _load(site, newtons, direction)
    sol = solver.solve(q, loads)
    if sol.success:
        event("held")
        _check_holds(name, solver, q, loads)
        return
    # A failure is never a numerical accident: it is the load (or gravity) that cannot be held.
    assert sol.status is Status.INFEASIBLE, f"{name}: {sol.status.name}: {sol.message}"
    assert "cannot be held" in sol.message, sol.message
    assert np.all(np.isnan(sol.forces_N)), "a failed solve must not report forces"
    if sol.max_load_N is None:
        event("holds no load along the direction")
        # No load along the direction can be held, not even none: zero load must fail too.
        unloaded = solver.solve(q, [])
        assert unloaded.status is Status.INFEASIBLE, (name, unloaded.status, unloaded.message)
        return
    low, high = sol.min_load_N, sol.max_load_N
    assert 0.0 <= low <= high and not low <= newtons <= high, (low, high, newtons)
    if low == 0.0:
        event("cannot hold the load")
        printed = float(sol.message.split("can be held is ")[1].split(" N")[0])
        assert high * (1 - 1e-5) <= printed <= high, sol.message  # rounded down
    else:
        event("holds only loads from a smallest one (the load pushes back)")
        ends = sol.message.split("along this direction are ")[1].split(" (asked")[0]
        printed_low = float(ends.split(" N")[0])
        assert low <= printed_low <= low * (1 + 1e-5), sol.message  # rounded up
        if math.isfinite(high):
            printed_high = float(ends.split(" to ")[1].split(" N")[0])
            assert high * (1 - 1e-5) <= printed_high <= high, sol.message  # rounded down
    # each end, 0.1 % inside, is held; 0.1 % beyond it is not
    inside = [HOLDABLE_FRACTION * high] + ([low / HOLDABLE_FRACTION] if low > 0 else [])
    for held in inside:
        if low <= held <= high and held > 0.0:
            _check_holds(name, solver, q, _load(site, held, direction))
    beyond = [UNHOLDABLE_FRACTION * high] + ([low / UNHOLDABLE_FRACTION] if low > 0 else [])
    for dropped in beyond:
        if dropped > 0.0 and math.isfinite(dropped):
            outside = solver.solve(q, _load(site, dropped, direction))
            assert outside.status is Status.INFEASIBLE, (name, outside.status, outside.message)


SMOOTH = ("F01", "F02", "F03")
SLSQP_CONFIGURATIONS = {(o, b): PostureSolver(ANATOMICAL, objective=o, bounds=b)
                        for o in SMOOTH for b in ("paper", "physiological")}


@_settings(SLSQP_EXAMPLES)
# Found by this test, kept as regressions: gravity only, where the active-set polish of Σσ³ gave
# up (a singular Newton system; too few steps; every muscle guessed at its bound) and the raw
# interior point stood 4e-4 and 3 % above the optimum.
@example(key=("F02", "paper"), q=np.array([-0.875, 0.875, 0.0]), newtons=0.0,
         direction=np.array([0.0, 0.0, -1.0]), site="hand_end")
@example(key=("F02", "paper"), q=np.array([-0.03125, 0.0, 0.0]), newtons=0.0,
         direction=np.array([0.0, 0.0, -1.0]), site="hand_end")
@example(key=("F02", "paper"), q=np.array([0.0, 0.0, -1.140625]), newtons=0.0,
         direction=np.array([0.0, 0.0, -1.0]), site="hand_end")
@given(key=st.sampled_from(sorted(SLSQP_CONFIGURATIONS)), q=_angles(ANATOMICAL),
       newtons=st.floats(0.0, MAX_LOAD_N), direction=_directions(),
       site=st.sampled_from(ANATOMICAL.load_sites))
def test_cvxpy_agrees_with_the_slsqp_reference_where_slsqp_converges(key, q, newtons,
                                                                     direction, site) -> None:
    solver = SLSQP_CONFIGURATIONS[key]
    model = solver.model
    sol = solver.solve(q, _load(site, newtons, direction))
    rows = [model.joint_names.index(j) for j in solver.balanced]
    a = sol.statics.moment_arms_m[rows]
    tau = sol.statics.required_torque_Nm[rows]
    common = dict(muscle_names=model.muscle_names, joint_names=solver.balanced,
                  fmax_N=model.muscle_parameters.fmax_N, pcsa_m2=model.muscle_parameters.pcsa_m2,
                  objective=solver.objective, bounds=solver.bounds,
                  active_force_N=sol.hill.active_force_N,
                  passive_force_N=sol.hill.passive_force_N, normalized=True, ftol=SLSQP_FTOL)
    ref = solve_slsqp(a, tau, **common)
    event(f"SLSQP {ref.status.name}")
    if not ref.success:
        return  # SLSQP's own failures (e.g. "Inequality constraints incompatible") say nothing
    assert np.max(np.abs(a @ ref.forces_N - tau)) <= EQUILIBRIUM_TOL_NM, ref.residual_Nm
    # SLSQP found forces that hold the posture, so cvxpy must not call it unholdable.
    assert sol.success, f"SLSQP holds it but cvxpy says {sol.status.name}: {sol.message}"
    if abs(sol.sharing.objective_value - ref.objective_value) > OBJECTIVE_RTOL * abs(
            ref.objective_value):
        tight = solve_slsqp(a, tau, **{**common, "ftol": SLSQP_FTOL_TIGHT,
                                       "maxiter": SLSQP_TIGHT_MAXITER})
        if tight.success and tight.objective_value <= ref.objective_value:
            ref = tight  # the first run had stopped short; compare with the converged one
            event("SLSQP needed the tight ftol")
    ours, theirs = sol.sharing.objective_value, ref.objective_value
    # The problem is convex: the cvxpy optimum is never worse than any feasible point.
    assert ours <= theirs * (1.0 + NOT_WORSE_RTOL), (ours, theirs)
    assert abs(ours - theirs) <= OBJECTIVE_RTOL * abs(theirs), (ours, theirs)
    excess = max(theirs - ours, 0.0) + NOT_WORSE_RTOL * abs(ours)
    tolerance = _force_tolerance_N(solver.objective, sol.forces_N, model.muscle_parameters, excess)
    np.testing.assert_array_less(np.abs(sol.forces_N - ref.forces_N), tolerance)


def _force_tolerance_N(objective: Objective, optimum_N: np.ndarray, muscles,
                       excess: float) -> np.ndarray:
    """(K,) N: how far from the optimum F* the forces of a feasible point can be whose
    objective exceeds the optimum by ``excess`` (objective units), at least FORCE_ATOL_N.

    The objectives are sums of convex per-muscle terms φ_k, and at the optimum of a convex
    problem ∇f(F*)·(F - F*) >= 0 for every feasible F; so
    ``f(F) - f(F*) >= Σ_k [φ_k(F_k) - φ_k(F*_k) - φ_k'(F*_k) (F_k - F*_k)]``, a sum of
    non-negative terms, and each muscle's term is at most the excess. With Δ = F_k - F*_k:
    F01 Δ² <= e; F03 (Δ / Fmax)² <= e; F02 (φ = F³ / PCSA³, F >= 0) Δ² (3 F* + Δ) / PCSA³ <= e,
    which gives |Δ| <= sqrt(e PCSA³ / (2 F*)) and |Δ| <= cbrt(e PCSA³). Where Σσ³ is flat
    (F* ~ 0) a point 4e-11 above the optimum may have forces mN away from it: SLSQP's are.
    """
    if objective is Objective.SUM_SQUARED_FORCE:
        bound = np.full_like(optimum_N, math.sqrt(excess))
    elif objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
        bound = muscles.fmax_N * math.sqrt(excess)
    else:
        cube = muscles.pcsa_m2 ** 3
        with np.errstate(divide="ignore"):
            bound = np.minimum(np.sqrt(excess * cube / (2.0 * np.maximum(optimum_N, 0.0))),
                               np.cbrt(excess * cube))
    return np.maximum(bound, FORCE_ATOL_N)


@_settings(MOMENT_ARM_EXAMPLES)
@given(variant=st.sampled_from(sorted(MODELS)), data=st.data())
def test_moment_arms_are_finite_differences_of_tendon_length(variant, data) -> None:
    model = MODELS[variant]
    statics = STATICS[variant]
    q = data.draw(_angles(model, margin=FD_STEP_RAD), label="joint angles")
    arms = statics.compute(q).moment_arms_m
    for j, joint in enumerate(model.joint_names):
        step = np.zeros(3)
        step[j] = FD_STEP_RAD
        longer = statics.compute(q + step).mtu_length_m
        shorter = statics.compute(q - step).mtu_length_m
        fd = -(longer - shorter) / (2.0 * FD_STEP_RAD)  # r = -dL/dq
        np.testing.assert_allclose(arms[j], fd, rtol=0.0, atol=FD_TOL_M,
                                   err_msg=f"{variant} {joint} at q={q.tolist()}")
