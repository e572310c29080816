"""Tests of limbsim.statics.batched: the batched statics and the dual Newton force sharing against the
reference path (StaticsSolver, mj_inverse, the cvxpy/Clarabel ForceSharingProblem), and the
batch against a plain loop of single solves."""

from __future__ import annotations

import copy
import dataclasses
import itertools
import pickle

import mujoco
import numpy as np
import pytest

import limbsim
import limbsim.statics.batched as fast
import limbsim.sharing.dual_newton_kernels as dual_newton_kernels
from limbsim.statics.batched import (FastSharing, FastStatics, PointLoadArray, BodyMomentArray,
                          SOLVER_NAME)
from limbsim.statics.engine import StaticsEngine
from limbsim.statics.mechanics import BodyMoment, PointLoad, StaticsSolver, downward_load
from limbsim.sharing import Bounds, ForceSharingProblem, Objective, Status
from limbsim.solve.posture_solver import PostureSolver

# ------------------------------------------------------------------------------------ tolerances

STATICS_TOL = 1e-12  # m, N·m; the same MuJoCo stages on the same qpos. Lengths and moment arms
# are bit-identical; load torques differ by ~1e-14 N·m (axis x lever instead of mj_jacSite).
GRAVITY_TOL_NM = 1e-12  # mj_rne and mj_inverse run the same recursive Newton-Euler code: 0 seen.
OBJECTIVE_RTOL = 1e-6  # the requirement, relative to the reference's objective
FORCE_ATOL_N = 1e-3  # the requirement, per muscle; observed <= 5e-8 N
FORCE_ATOL_OBSERVED_N = 1e-6  # tighter check of the same: both sides are at round-off
DEFICIT_ATOL_NM = 1e-9  # the same deficit LP (HiGHS) on the same numbers: identical in practice
MAX_LOAD_RTOL = 1e-9  # the same load LP
BATCH_VS_SINGLE_N = 1e-9  # N; two implementations of one iteration: they differ by round-off
BATCH_VS_SINGLE_RTOL = 1e-9  # the same, relative: 1e-5 below the largest holdable load the
# optimum is nearly flat along some forces (shoulder -60, elbow 0, wrist 5 deg, F01: batch and
# single differ by 2.1e-8 N on a 337 N force, 6e-11 relative, with the same 15 iterations, both
# balanced to 1e-11 N·m and their objectives 7e-15 apart)
KKT_PRIMAL_TOL_NM = 1e-9  # N·m; converged at 1e-12 of the muscles' capacity (~1e-10 N·m)
KKT_RELATIVE_TOL = 1e-12  # stationarity, dual feasibility, complementarity hold by construction
ACTIVATION_ATOL = 1e-6  # activations = (F - F_PE) / F_CE: force error / F_CE (>= ~1 N)
MAX_FALLBACK_SHARE = 0.05  # of postures Newton may hand to the reference; observed: 0 to 1 of
# the 120 cases below, all 1e-5 below the largest holdable load (F02), 3 in 1600 such cases.

PAPER_OBJECTIVES = ("F01", "F02", "F03")


@pytest.fixture(scope="module")
def model():
    return limbsim.load_model()


def grid(model, per_joint=(3, 4, 4)) -> np.ndarray:
    """Postures spanning every joint's range, edges included (joint angles, rad)."""
    lo, hi = model.joint_ranges_rad.T
    axes = [np.linspace(lo[k], hi[k], n) for k, n in enumerate(per_joint)]
    return np.array(list(itertools.product(*axes)))


def problem(model, objective, joints=("elbow", "wrist"), bounds=Bounds.PAPER):
    mus = model.muscle_parameters
    return ForceSharingProblem(muscle_names=model.muscle_names, joint_names=joints,
                               fmax_N=mus.fmax_N, pcsa_m2=mus.pcsa_m2, objective=objective,
                               bounds=bounds)


def sharing_inputs(model, q, newtons, joints=("elbow", "wrist")):
    """(A, tau, load direction, load) per posture for a weight at the end of the hand."""
    st = FastStatics(model).compute(q, [PointLoadArray.downward(newtons)])
    rows = st.joint_index(joints)
    return (st.moment_arms_m[:, rows], st.required_torque_Nm[:, rows],
            -st.load_torque_per_newton_Nm[:, rows], np.asarray(newtons, dtype=float))


def assert_same_result(got, ref, what=""):
    """A fast result equals the reference: status, then forces/objective or deficit/max load."""
    assert got.status is ref.status, f"{what}: {got.status} vs {ref.status}: {got.message}"
    if ref.success:
        assert abs(got.objective_value - ref.objective_value) <= OBJECTIVE_RTOL * abs(
            ref.objective_value), what
        assert np.max(np.abs(got.forces_N - ref.forces_N)) <= FORCE_ATOL_OBSERVED_N, what
        assert np.max(np.abs(got.forces_N - ref.forces_N)) <= FORCE_ATOL_N, what
    else:
        np.testing.assert_allclose(got.deficit_Nm, ref.deficit_Nm, atol=DEFICIT_ATOL_NM,
                                   err_msg=what)
        assert (got.max_load_scale is None) == (ref.max_load_scale is None), what
        if ref.max_load_scale is not None:
            assert got.max_load_scale == pytest.approx(ref.max_load_scale, rel=MAX_LOAD_RTOL)
        assert got.message == ref.message, what


# ------------------------------------------------------------------------------------ statics


def test_fast_statics_equal_statics_solver_over_a_grid(model):
    q = grid(model)
    weights = np.linspace(0.0, 80.0, len(q))
    moment = BodyMoment("forearm", (0.0, 1.5, -0.3))
    push = PointLoad("hand_com", (2.0, -1.0, 3.0))
    twist = np.column_stack([np.zeros(len(q)), np.linspace(-1, 1, len(q)), np.zeros(len(q))])
    batch = FastStatics(model, chunk_size=17).compute(  # 17: several chunks and a partial one
        q, [PointLoadArray.downward(weights), moment, push, BodyMomentArray("hand", twist)])
    reference = StaticsSolver(model)
    for i in range(len(q)):
        ref = reference.compute(q[i], [downward_load(weights[i]), moment, push,
                                       BodyMoment("hand", tuple(twist[i]))])
        got = batch[i]
        for name in ("mtu_length_m", "moment_arms_m", "gravity_torque_Nm", "load_torque_Nm",
                     "required_torque_Nm", "load_torque_per_newton_Nm"):
            np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                       atol=STATICS_TOL, err_msg=f"{name} at posture {i}")
        a, b, c = got.paper_system(model.default_balanced)
        ra, rb, rc = ref.paper_system(model.default_balanced)
        # bit-identical, but for a moment arm through a polynomial follower (FPL's slide), whose
        # chain-rule term the two sum in another order (~1e-18 m)
        np.testing.assert_allclose(a, ra, rtol=0, atol=STATICS_TOL)


def test_compute_one_equals_statics_solver_and_the_batch(model):
    """The single-posture statics of the fast backend: loads at a path-free site (hand_end is
    not in the statics model), at a COM site, and moments on two segments."""
    q = grid(model)
    loads = [downward_load(35.0), PointLoad("hand_com", (2.0, -1.0, 3.0)),
             BodyMoment("forearm", (0.0, 1.5, -0.3)), BodyMoment("hand", (0.2, -0.4, 0.1))]
    engine = FastStatics(model, chunk_size=1)
    reference = StaticsSolver(model)
    batch = FastStatics(model).compute(q, loads)
    for i in range(len(q)):
        got = engine.compute_one(q[i], loads)
        for other, what in ((reference.compute(q[i], loads), "StaticsSolver"),
                            (batch[i], "FastStatics.compute")):
            for name in ("angles_rad", "mtu_length_m", "moment_arms_m", "gravity_torque_Nm",
                         "load_torque_Nm", "required_torque_Nm", "load_torque_per_newton_Nm"):
                np.testing.assert_allclose(getattr(got, name), getattr(other, name), rtol=0,
                                           atol=STATICS_TOL, err_msg=f"{name} vs {what}, {i}")
    assert engine.compute_one(q[0]).load_torque_per_newton_Nm.tolist() == [0.0, 0.0, 0.0]


def test_compute_one_refuses_bad_input(model):
    engine = FastStatics(model, chunk_size=1)
    with pytest.raises(ValueError, match=r"Joint angle elbow=3\.5"):
        engine.compute_one(np.array([0.0, 3.5, 0.0]))
    with pytest.raises(ValueError, match="not a finite number"):
        engine.compute_one(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="Unknown site 'thumb'"):
        engine.compute_one([0.0, 1.0, 0.0], [PointLoad("thumb", (0.0, 0.0, -1.0))])
    with pytest.raises(TypeError, match="PointLoad or BodyMoment"):
        engine.compute_one([0.0, 1.0, 0.0], [PointLoadArray.downward([1.0])])


def test_mj_rne_gravity_equals_mj_inverse(model):
    """mj_inverse defines the gravity torques; the bias force at rest must be the same."""
    m = model.mj_model
    d = mujoco.MjData(m)
    rne = np.zeros(m.nv)
    q = grid(model, (4, 4, 4))
    bias = FastStatics(model).compute(q).gravity_torque_Nm
    for i, angles in enumerate(q):
        d.qpos[:] = model.qpos_of(angles)
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)
        inverse = d.qfrc_inverse.copy()
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_rne(m, d, 0, rne)
        np.testing.assert_allclose(rne, inverse, rtol=0, atol=GRAVITY_TOL_NM)
        np.testing.assert_allclose(bias[i], -(model.coupling_at(angles).T @ inverse), rtol=0,
                                   atol=GRAVITY_TOL_NM)


def test_fast_statics_refuses_models_with_forces_at_rest(model):
    m = copy.deepcopy(model.mj_model)
    m.jnt_stiffness[:] = 2.0  # a joint spring: mj_inverse now subtracts a passive force
    with pytest.raises(ValueError, match="StaticsSolver"):
        FastStatics(model.replaced(mj_model=m))


def test_bad_angles_name_the_posture(model):
    q = grid(model)[:5].copy()
    q[3, 1] = 3.5  # elbow beyond 150 deg
    with pytest.raises(ValueError, match=r"Posture 3: Joint angle elbow=3\.5"):
        StaticsEngine(model).compute(q)
    with pytest.raises(ValueError, match=r"or \(N, 3\) for N.*got shape \(5, 2\)"):
        StaticsEngine(model).compute(q[:, :2])
    q[3, 1] = 1.0
    with pytest.raises(ValueError, match="one vector per posture"):
        StaticsEngine(model).compute(q, [PointLoadArray.downward(np.ones(4))])


def test_fast_statics_is_deterministic(model):
    q = grid(model)
    loads = [PointLoadArray.downward(np.linspace(0, 50, len(q)))]
    a = FastStatics(model).compute(q, loads)
    b = FastStatics(model).compute(q, loads)
    for name in ("mtu_length_m", "moment_arms_m", "gravity_torque_Nm", "load_torque_Nm"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


# ------------------------------------------------------------------------------------ sharing


@pytest.fixture(scope="module")
def cases(model):
    """A posture grid x loads: light, heavy, 1e-5 on either side of the largest holdable load."""
    q = grid(model, (2, 4, 3))
    A, tau, direction, _ = sharing_inputs(model, q, np.full(len(q), 1000.0))
    ref = problem(model, "F02")
    largest = np.array([ref.solve(A[i], tau[i], load_torque_per_newton_Nm=direction[i],
                                  load_N=1000.0).max_load_scale or 50.0 for i in range(len(q))])
    qs, loads = [], []
    for scale in (None, 0.5, 1 - 1e-5, 1 + 1e-5, 1.5):
        qs.append(q)
        loads.append(np.full(len(q), 10.0) if scale is None else largest * scale)
    return np.concatenate(qs), np.concatenate(loads)


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_fast_sharing_equals_cvxpy_reference_on_every_posture(model, cases, objective):
    q, newtons = cases
    A, tau, direction, load = sharing_inputs(model, q, newtons)
    ref = problem(model, objective)
    solver = FastSharing(ref)
    batch = solver.solve_batch(A, tau, load_torque_per_newton_Nm=direction, load_N=load)
    statuses = set()
    single_fallbacks = 0
    for i in range(len(q)):
        expected = ref.solve(A[i], tau[i], load_torque_per_newton_Nm=direction[i], load_N=load[i])
        single = solver.solve(A[i], tau[i], load_torque_per_newton_Nm=direction[i],
                              load_N=load[i])
        assert_same_result(single, expected, f"{objective} single, posture {i}")
        assert_same_result(batch.result(i), expected, f"{objective} batch, posture {i}")
        statuses.add(expected.status)
        single_fallbacks += single.solver != SOLVER_NAME
    assert statuses == {Status.OPTIMAL, Status.INFEASIBLE}  # the grid has both kinds
    assert single_fallbacks <= MAX_FALLBACK_SHARE * len(q)
    # Newton or the infeasibility certificate handled (nearly) every posture; the rest went to
    # the reference and still had to equal it above
    assert np.count_nonzero(batch.fallback) <= MAX_FALLBACK_SHARE * len(q)


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_three_joints_and_physiological_bounds(model, objective):
    q = grid(model, (3, 3, 3))
    joints = ("shoulder", "elbow", "wrist")
    st = FastStatics(model).compute(q, [PointLoadArray.downward(np.full(len(q), 5.0))])
    solver = PostureSolver(model, objective=objective)
    hill = [solver._hill(st[i])[0] for i in range(len(q))]
    f_ce = np.array([h.active_force_N for h in hill])
    f_pe = np.array([h.passive_force_N for h in hill])
    for js, bounds in ((joints, Bounds.PAPER), (("elbow", "wrist"), Bounds.PHYSIOLOGICAL)):
        rows = st.joint_index(js)
        A, tau = st.moment_arms_m[:, rows], st.required_torque_Nm[:, rows]
        ref = problem(model, objective, js, bounds)
        batch = FastSharing(ref).solve_batch(A, tau, active_force_N=f_ce, passive_force_N=f_pe)
        for i in range(len(q)):
            expected = ref.solve(A[i], tau[i], active_force_N=f_ce[i], passive_force_N=f_pe[i])
            assert_same_result(batch.result(i), expected, f"{js} {bounds} posture {i}")


def test_closed_form_one_joint(model):
    """The ForceSharingProblem docstring's example: biceps 200 N = 0.04 * 10 / (0.04² + 0.02²)."""
    ref = ForceSharingProblem(muscle_names=("biceps", "brachialis", "triceps"),
                              joint_names=("elbow",), fmax_N=[600.0, 1000.0, 800.0],
                              pcsa_m2=[6e-4, 1e-3, 8e-4], objective=Objective.SUM_SQUARED_FORCE)
    result = FastSharing(ref).solve([[0.04, 0.02, -0.02]], [10.0])
    assert result.force("biceps") == pytest.approx(200.0, rel=1e-12)
    assert result.force("triceps") == 0.0
    assert result.dual_Nm[0] == pytest.approx(10000.0, rel=1e-12)


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_kkt_conditions_of_fast_results(model, objective):
    q = grid(model, (2, 5, 5))
    A, tau, _, _ = sharing_inputs(model, q, np.full(len(q), 20.0))
    ref = problem(model, objective)
    batch = FastSharing(ref).solve_batch(A, tau)
    assert batch.success.all()
    for i in range(len(q)):
        kkt = ref.kkt_residual(batch.result(i), A[i])
        assert kkt.primal_residual_Nm <= KKT_PRIMAL_TOL_NM
        assert kkt.bound_violation_N == 0.0  # clipped into the box
        assert kkt.stationarity <= KKT_RELATIVE_TOL
        assert kkt.dual_infeasibility <= KKT_RELATIVE_TOL
        assert kkt.complementarity <= KKT_RELATIVE_TOL


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_batch_equals_loop_of_singles(model, cases, objective):
    q, newtons = cases
    A, tau, direction, load = sharing_inputs(model, q, newtons)
    solver = FastSharing(problem(model, objective), chunk_size=13)  # several chunks
    batch = solver.solve_batch(A, tau, load_torque_per_newton_Nm=direction, load_N=load)
    for i in range(len(q)):
        single = solver.solve(A[i], tau[i], load_torque_per_newton_Nm=direction[i],
                              load_N=load[i])
        row = batch.result(i)
        assert row.status is single.status and row.solver == single.solver
        np.testing.assert_allclose(row.forces_N, single.forces_N, rtol=BATCH_VS_SINGLE_RTOL,
                                   atol=BATCH_VS_SINGLE_N)
        np.testing.assert_allclose(row.deficit_Nm, single.deficit_Nm, rtol=0, atol=1e-12)


def test_same_input_twice_gives_identical_bits(model, cases):
    q, newtons = cases
    A, tau, direction, load = sharing_inputs(model, q, newtons)
    for objective in PAPER_OBJECTIVES:
        solver = FastSharing(problem(model, objective))
        a = solver.solve_batch(A, tau, load_torque_per_newton_Nm=direction, load_N=load)
        b = FastSharing(problem(model, objective)).solve_batch(
            A, tau, load_torque_per_newton_Nm=direction, load_N=load)
        for name in ("forces_N", "dual_Nm", "objective_value", "iterations", "status_code",
                     "lower_bound_dual", "upper_bound_dual", "max_load_scale"):
            assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
        s1, s2 = solver.solve(A[3], tau[3]), solver.solve(A[3], tau[3])
        assert np.array_equal(s1.forces_N, s2.forces_N)


def test_postures_newton_does_not_solve_go_to_the_reference(model, monkeypatch):
    q = grid(model, (2, 3, 3))
    A, tau, direction, load = sharing_inputs(model, q, np.full(len(q), 30.0))
    ref = problem(model, "F02")
    # Newton gives up at once (the kernels read it from their own module)
    monkeypatch.setattr(dual_newton_kernels, "NEWTON_MAX_ITERATIONS", 0)
    batch = FastSharing(ref).solve_batch(A, tau, load_torque_per_newton_Nm=direction,
                                         load_N=load)
    assert batch.fallback.all()
    for i in range(len(q)):
        got = batch.result(i)
        assert got.solver == "CLARABEL"
        assert_same_result(got, ref.solve(A[i], tau[i]), f"posture {i}")


def test_objectives_outside_the_fast_set(model):
    with pytest.raises(ValueError, match="ForceSharingProblem itself"):
        FastSharing(problem(model, Objective.MIN_MAX_NORMALIZED_FORCE))
    solver = PostureSolver(model, objective="min_max_normalized_force", backend="fast")
    assert solver.problem.solver == "CLARABEL"  # falls back to cvxpy, as the docstring says
    assert solver.solve([0.0, 1.2, 0.0], [downward_load(10.0)]).sharing.solver == "CLARABEL"
    with pytest.raises(ValueError, match="cvxpy solver"):
        PostureSolver(model, solver="SLSQP", backend="fast")
    with pytest.raises(ValueError, match="Unknown backend"):
        PostureSolver(model, backend="gpu")


def test_shape_errors_say_expected_and_got(model):
    solver = FastSharing(problem(model, "F01"))
    with pytest.raises(ValueError, match=r"must have shape \(N, 2, 23\).*got shape \(4, 3, 23\)"):
        solver.solve_batch(np.zeros((4, 3, 23)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"required_torque_Nm must have shape \(4, 2\)"):
        solver.solve_batch(np.zeros((4, 2, 23)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        solver.solve_batch(np.full((1, 2, 23), np.nan), np.zeros((1, 2)))


# ------------------------------------------------------------------------------------ end to end


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_solve_equals_posture_solver_solve(model, objective):
    q = grid(model, (2, 4, 3))
    newtons = np.linspace(0.0, 160.0, len(q))  # gravity only up to loads that cannot be held
    loads = [PointLoadArray.downward(newtons)]
    reference = PostureSolver(model, objective=objective)
    expected = reference.solve(q, loads)  # the plain loop of solve()
    fast_solver = PostureSolver(model, objective=objective, backend="fast")
    got = fast_solver.solve(q, loads, chunk_size=10)
    assert not got.success.all() and got.success.any()
    for i in range(len(q)):
        a, b = expected.solution(i), got.solution(i)
        assert a.status is b.status
        assert a.slack_muscles == b.slack_muscles
        np.testing.assert_allclose(b.statics.moment_arms_m, a.statics.moment_arms_m, atol=STATICS_TOL)
        np.testing.assert_allclose(b.statics.required_torque_Nm, a.statics.required_torque_Nm,
                                   atol=STATICS_TOL)
        np.testing.assert_allclose(b.hill.active_force_N, a.hill.active_force_N, rtol=1e-12)
        assert_same_result(b.sharing, a.sharing, f"posture {i}")
        np.testing.assert_allclose(b.activations, a.activations, atol=ACTIVATION_ATOL)
        assert (a.max_load_N is None) == (b.max_load_N is None)
        single = fast_solver.solve(q[i], [downward_load(newtons[i])])
        np.testing.assert_allclose(single.forces_N, b.forces_N, atol=BATCH_VS_SINGLE_N)
    assert set(got.timings_s) == {"mujoco", "setup", "solver", "reference", "total"}


def _every_field(solution, flags: bool = True) -> dict:
    """Every dataclass field of a solution and of its statics, Hill state and sharing result,
    arrays as (bytes, read-only) (without ``flags``: bytes; numpy unpickles arrays writable),
    for exact comparison."""
    out = {}
    for prefix, obj in (("", solution), ("statics.", solution.statics), ("hill.", solution.hill),
                        ("sharing.", solution.sharing)):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, np.ndarray):
                out[prefix + f.name] = (value.dtype.str, value.shape, value.tobytes(),
                                        value.flags.writeable if flags else None)
            elif f.name != "solve_time_s" and not dataclasses.is_dataclass(value):
                out[prefix + f.name] = repr(value)
    return out


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_one_posture_built_on_read_equals_its_parts_built_now(model, objective):
    """A fast one-posture solve that the compiled kernel solves builds its statics, Hill state
    and sharing result when first read: they are those of compute_one, _hill and the kernel's
    result, field for field and bit for bit, read-only, built once; success and status need
    none of them; a pickled, a copied and a replaced solution are the same solution."""
    solver = PostureSolver(model, objective=objective, backend="fast")
    q, loads = np.array([0.2, 1.1, -0.3]), [downward_load(25.0)]
    sol = solver.solve(q, loads)
    assert sol.success and sol.status is Status.OPTIMAL  # before anything is built
    forces, by_name = sol.forces_N, sol.forces_by_name()
    assert list(by_name) == list(model.muscle_names) and sol.muscle_names == model.muscle_names
    assert sol.forces_N is forces and sol.sharing.forces_N is forces  # one array, read first
    assert by_name == dict(zip(model.muscle_names, forces.tolist()))
    assert sol.sharing.solver == SOLVER_NAME and sol.sharing.status is Status.OPTIMAL
    statics = FastStatics(model, chunk_size=1).compute_one(q, loads)
    for name in ("angles_rad", "mtu_length_m", "moment_arms_m", "gravity_torque_Nm",
                 "load_torque_Nm", "required_torque_Nm", "load_torque_per_newton_Nm", "load_N",
                 "qpos"):
        built = getattr(sol.statics, name)
        assert np.array_equal(built, getattr(statics, name)), name
        assert not built.flags.writeable, name
    hill, slack = solver._hill(statics)
    for name in ("fibre_length_m", "active_force_N", "passive_force_N"):
        assert np.array_equal(getattr(sol.hill, name), getattr(hill, name)), name
    assert sol.hill.names == hill.names and sol.slack_muscles == slack
    rows = [model.joint_names.index(j) for j in solver.balanced]
    eager = solver._fast_sharing.solve(  # the validated path, its result built there
        statics.moment_arms_m[rows], statics.required_torque_Nm[rows],
        active_force_N=hill.active_force_N, passive_force_N=hill.passive_force_N,
        load_torque_per_newton_Nm=-statics.load_torque_per_newton_Nm[rows], load_N=25.0)
    for f in dataclasses.fields(eager):
        if f.name != "solve_time_s":
            value, built = getattr(eager, f.name), getattr(sol.sharing, f.name)
            if isinstance(value, np.ndarray):
                assert value.shape == built.shape and np.array_equal(value, built), f.name
                assert not built.flags.writeable, f.name
            else:
                assert value == built, f.name
    assert sol.statics is sol.statics and sol.hill is sol.hill and sol.sharing is sol.sharing
    assert not sol.forces_N.flags.writeable and not sol.activations.flags.writeable
    expected, values = _every_field(sol), _every_field(sol, flags=False)
    for other in (copy.copy(sol), dataclasses.replace(sol)):
        assert _every_field(other) == expected
    for other in (pickle.loads(pickle.dumps(sol)), copy.deepcopy(sol)):
        assert _every_field(other, flags=False) == values
    fresh = solver.solve(q, loads)  # copied before anything is read, then read
    assert _every_field(pickle.loads(pickle.dumps(fresh)), flags=False) == values
    assert _every_field(copy.copy(fresh)) == expected and _every_field(fresh) == expected
    changed = dataclasses.replace(solver.solve(q, loads), activations=np.zeros(model.n_muscles))
    assert changed.success and np.array_equal(changed.forces_N, sol.forces_N)
    assert not changed.activations.any()
    other = solver.solve(q, loads)  # the result first, then the forces: the same array
    assert other.sharing.forces_N is other.forces_N
    failed = dataclasses.replace(other, sharing=dataclasses.replace(other.sharing,
                                                                    status=Status.INFEASIBLE))
    assert not failed.success and failed.status is Status.INFEASIBLE


def test_fast_batch_equals_fast_loop_of_solve(model):
    """The batched pipeline against the plain loop of PostureSolver.solve on the same backend."""
    q = grid(model, (2, 3, 4))
    loads = [PointLoadArray.downward(np.linspace(0.0, 150.0, len(q))),
             BodyMoment("hand", (0.0, 0.2, 0.0))]
    solver = PostureSolver(model, objective="F02", backend="fast")
    batch = solver.solve(q, loads, chunk_size=9)
    loop = solver.solve(q, loads, batched=False)
    assert np.array_equal(batch.success, loop.success)
    np.testing.assert_allclose(batch.forces_N, loop.forces_N, rtol=0, atol=BATCH_VS_SINGLE_N)
    np.testing.assert_allclose(batch.activations, loop.activations, rtol=0,
                               atol=BATCH_VS_SINGLE_N)
    np.testing.assert_allclose(batch.max_load_N, loop.max_load_N, rtol=MAX_LOAD_RTOL)
    np.testing.assert_allclose(batch.statics.required_torque_Nm, loop.statics.required_torque_Nm,
                               rtol=0, atol=STATICS_TOL)


def test_streaming_to_disk_gives_the_same_batch(model, tmp_path):
    q = grid(model, (2, 4, 4))
    loads = [PointLoadArray.downward(np.linspace(0.0, 150.0, len(q)))]
    solver = PostureSolver(model, objective="F02", backend="fast")
    memory = solver.solve(q, loads, chunk_size=7)
    disk = solver.solve(q, loads, chunk_size=7, out=tmp_path / "run")
    assert isinstance(disk.forces_N, np.memmap)
    assert (tmp_path / "run" / "forces_N.npy").is_file()
    assert (tmp_path / "run" / "messages.json").is_file()
    for name in ("forces_N", "activations", "max_load_scale", "status_code", "dual_Nm"):
        assert np.array_equal(np.asarray(getattr(memory.sharing, name, None) if hasattr(
            memory.sharing, name) else getattr(memory, name)), np.asarray(getattr(
                disk.sharing, name, None) if hasattr(disk.sharing, name) else getattr(disk, name)),
            equal_nan=True), name
    for i in range(len(q)):
        assert disk.solution(i).message == memory.solution(i).message
    with pytest.raises(ValueError, match="is a file"):
        solver.solve(q, loads, out=tmp_path / "run" / "forces_N.npy")


def test_module_docstring_example_runs():
    """The example in limbsim.statics.batched's docstring (the module's tutorial) runs as written."""
    text = fast.__doc__.split("Example::", 1)[1]
    code = "\n".join(line[4:] for line in text.splitlines() if line.startswith("    "))
    namespace: dict = {}
    exec(compile(code, "limbsim.statics.batched docstring", "exec"), namespace)
    batch = namespace["batch"]
    assert batch.success.all() and batch.forces_N.shape == (3, 23)
    assert batch.result(0).solver == SOLVER_NAME
