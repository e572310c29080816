"""The fast backend's single-posture path (issue 13): ``PostureSolver(backend="fast").solve``
equals the cvxpy reference backend within the one stated tolerance
(``limbsim.statics.batched.FAST_EQUALS_REFERENCE``) over grids of postures and loads for F01, F02 and F03 --
light and heavy loads, loads that cannot be held and the largest holdable load itself -- with
the compiled kernels of :mod:`limbsim.solve.fast_one` (numba) and with the numpy fallback; the
kernels equal the numpy functions they replace; bad input still gets the reference's errors;
and the solver is warm when built. No test here times anything (benchmarks/ does)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

import limbsim
import limbsim.statics.batched as fast
import limbsim.solve.fast_one as fast_one
import limbsim.sharing.dual_newton_kernels as dual_newton_kernels
from limbsim.statics.batched import (FAST_EQUALS_REFERENCE_ATOL, FAST_EQUALS_REFERENCE_FORCE_N,
                          FAST_EQUALS_REFERENCE_RTOL,
                          FastSharing, FastStatics, PointLoadArray, SOLVER_NAME)
from limbsim.statics.mechanics import BodyMoment, PointLoad, downward_load
from limbsim.sharing import OPTIMALITY_RTOL, ForceSharingProblem, SharingResult, Status
from limbsim.solve.posture_solver import PostureSolver

PAPER_OBJECTIVES = ("F01", "F02", "F03")
MAX_LOAD_RTOL = 1e-9  # the same load LP on statics equal to ~1e-14 N·m
ACTIVATION_ATOL = 1e-6  # (F - F_PE) / F_CE with the force error above and F_CE >= ~1 N
KERNEL_VS_NUMPY_X = 1e-9  # one iteration in two codes: round-off (sums in another order)

try:
    import numba  # noqa: F401
    HAVE_NUMBA = True
except ImportError:
    HAVE_NUMBA = False

KERNELS = [pytest.param("numba", marks=pytest.mark.skipif(
    not HAVE_NUMBA, reason="numba not installed (the `numba` extra)")), "numpy"]


@pytest.fixture(scope="module")
def model():
    return limbsim.load_model()


@pytest.fixture
def kernel(request, monkeypatch):
    """Solvers built inside the test use the compiled kernels ("numba") or numpy ("numpy")."""
    monkeypatch.setenv("LIMBSIM_NUMBA", "1" if request.param == "numba" else "0")
    return request.param


def grid(model, per_joint=(2, 4, 3)) -> np.ndarray:
    lo, hi = model.joint_ranges_rad.T
    axes = [np.linspace(lo[k], hi[k], n) for k, n in enumerate(per_joint)]
    return np.array(list(itertools.product(*axes)))


EDGE = (1 - 1e-6, 1.0)
# Loads this close to the largest holdable one (and the largest itself, which the LP reports
# 1e-9 below its optimum) leave a feasible set a few µN·m wide. There the reference's Clarabel
# answer is OPTIMAL within its promise, 1e-6 relative objective, but balances the torque only
# to 1e-7..1e-6 N·m, and its forces differ from the exact optimum by up to ~0.1 N (F02; 1e-4 N
# F01 and F03; observed on this grid, with the numpy path exactly as with the compiled one).
# Those cases are checked against the stated objective tolerance and for the fast answer's
# own optimality (equilibrium to 1e-8 N·m and a duality gap within OPTIMALITY_RTOL) instead of
# force by force.
EDGE_RESIDUAL_NM = 1e-8


@pytest.fixture(scope="module")
def cases(model):
    """(posture, newtons, edge) triples: no load, light, heavy, 1e-5 and 1e-6 either side of
    the largest holdable load, the largest holdable load itself, and far beyond it."""
    reference = PostureSolver(model, objective="F02")
    out = []
    for q in grid(model):
        largest = reference.solve(q, [downward_load(5000.0)]).max_load_N
        out += [(q, 0.0, False), (q, 10.0, False)]
        if largest is None:  # holds 5 kN, or cannot hold even its own weight
            continue
        out += [(q, largest * s, s in EDGE)
                for s in (0.5, 1 - 1e-5, 1 - 1e-6, 1.0, 1 + 1e-6, 1 + 1e-5, 2.0)]
    return out


def assert_same_solution(got, ref, what, edge=False):
    """A fast PostureSolution equals the reference's: status, forces, objective, activations,
    or deficit, largest load and message (``edge``: see EDGE)."""
    assert got.status is ref.status, f"{what}: {got.status} vs {ref.status}: {got.message}"
    if ref.success:
        fast_value = got.sharing.objective_value
        if edge:
            # At the edge the reference holds equilibrium only to ~1e-6 N·m (its residual r):
            # its objective is that of the torque A F_ref = tau + r, which costs to first order
            # the dual times r more or less than tau itself (the fast answer is exact).
            fast_value += float(np.dot(got.sharing.dual_Nm, ref.sharing.residual_Nm))
        assert abs(fast_value - ref.sharing.objective_value) <= (
            FAST_EQUALS_REFERENCE_RTOL * abs(ref.sharing.objective_value)
            + FAST_EQUALS_REFERENCE_ATOL * _formulation(got).reference_value), what
        if edge and got.sharing.solver == SOLVER_NAME:  # (else the reference answered)
            assert np.max(np.abs(got.sharing.residual_Nm)) <= EDGE_RESIDUAL_NM, what
            posture = _posture_of(got)
            gap = _formulation(got).duality_gap(got.forces_N, got.sharing.dual_Nm, posture)
            assert gap <= OPTIMALITY_RTOL, what
        else:
            assert np.max(np.abs(got.forces_N - ref.forces_N)) <= (
                FAST_EQUALS_REFERENCE_FORCE_N), what
            np.testing.assert_allclose(got.activations, ref.activations, atol=ACTIVATION_ATOL,
                                       err_msg=what)
        assert got.max_load_N is None and ref.max_load_N is None
    else:
        assert (got.max_load_N is None) == (ref.max_load_N is None), what
        if ref.max_load_N is not None:
            assert got.max_load_N == pytest.approx(ref.max_load_N, rel=MAX_LOAD_RTOL), what
        assert got.message == ref.message, what
        assert np.all(np.isnan(got.activations))
    assert got.slack_muscles == ref.slack_muscles
    np.testing.assert_allclose(got.statics.required_torque_Nm, ref.statics.required_torque_Nm,
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_single_solve_equals_the_reference_backend(model, cases, objective, kernel):
    fast_solver = PostureSolver(model, objective=objective, backend="fast")
    assert fast_solver.problem.compiled is (kernel == "numba")
    reference = PostureSolver(model, objective=objective)
    statuses, newton = set(), 0
    for i, (q, newtons, edge) in enumerate(cases):
        loads = [downward_load(newtons)] if newtons else []
        got, ref = fast_solver.solve(q, loads), reference.solve(q, loads)
        assert_same_solution(got, ref, f"{objective} {kernel}, case {i} ({newtons:.6g} N)",
                             edge)
        statuses.add(ref.status)
        newton += got.sharing.solver == SOLVER_NAME
    assert statuses == {Status.OPTIMAL, Status.INFEASIBLE}  # both kinds were tested
    assert newton >= 0.9 * len(cases)  # the fast path, not the reference, answered


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
def test_the_largest_holdable_load_is_held_and_one_ppm_more_is_not(model, kernel):
    """The edge both backends must agree on: every load up to max_load_N solves."""
    solver = PostureSolver(model, objective="F03", backend="fast")
    for q in grid(model, (1, 3, 3)):
        largest = solver.solve(q, [downward_load(5000.0)]).max_load_N
        if largest is None:
            continue
        assert solver.solve(q, [downward_load(largest)]).success
        beyond = solver.solve(q, [downward_load(largest * (1 + 1e-6))])
        assert beyond.status is Status.INFEASIBLE
        assert beyond.max_load_N == pytest.approx(largest, rel=MAX_LOAD_RTOL)


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_physiological_bounds_three_joints_and_moments(model, objective, kernel):
    joints = ("shoulder", "elbow", "wrist")
    kw = dict(objective=objective, bounds="physiological", balanced=joints)
    fast_solver = PostureSolver(model, backend="fast", **kw)
    reference = PostureSolver(model, **kw)
    loads = [PointLoad("hand_end", (1.0, -2.0, -15.0)), BodyMoment("hand", (0.0, 0.3, 0.0))]
    for i, q in enumerate(grid(model, (2, 3, 3))):
        assert_same_solution(fast_solver.solve(q, loads), reference.solve(q, loads),
                             f"{objective} {kernel}, posture {i}")


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_torques_near_zero_equal_the_reference_within_the_stated_floor(model, objective, kernel):
    """Issue #20 item 4: the wrist balanced alone, a hand moment leaving 1e-6 to 4.3e-5 N·m of
    the wrist torque. The fast method balances to 1e-12 of the capacity whatever the torque, so
    its objective may differ from the exact one by more than 1e-6 relative here (8.6e-5 seen);
    the statement's absolute floor covers it, and the forces stay within 1e-6 N."""
    from limbsim.statics.mechanics import StaticsSolver

    kw = dict(objective=objective, balanced=["wrist"])
    fast_solver, reference = PostureSolver(model, backend="fast", **kw), PostureSolver(model, **kw)
    statics = StaticsSolver(model)
    for q in (np.array([0.0, np.pi / 2, 0.0]), np.array([0.3, 1.0, 0.2]),
              np.array([0.0, 0.5, -0.5])):
        alone = statics.compute(q).required_torque_Nm[2]
        per_unit = statics.compute(q, [BodyMoment("hand", (0.0, 1.0, 0.0))]).required_torque_Nm[2]
        for left in (4.3e-5, 1e-6, -4.3e-5):
            loads = [BodyMoment("hand", (0.0, (left - alone) / (per_unit - alone), 0.0))]
            got, ref = fast_solver.solve(q, loads), reference.solve(q, loads)
            assert abs(got.sharing.required_torque_Nm[0] - left) < 1e-12
            assert_same_solution(got, ref, f"{objective} {kernel} at {q}, {left:g} N·m left")


_FORMULATIONS: dict = {}


def _formulation(sol):
    key = sol.sharing.objective
    if key not in _FORMULATIONS:
        from limbsim.sharing import Formulation
        m = limbsim.load_model()
        _FORMULATIONS[key] = Formulation.create(
            m.muscle_names, sol.balanced_joints, m.muscle_parameters.fmax_N, m.muscle_parameters.pcsa_m2, key,
            "paper", 2.0)
    return _FORMULATIONS[key]


def _posture_of(sol):
    rows = [sol.statics.joint_names.index(j) for j in sol.balanced_joints]
    return _formulation(sol).posture(sol.statics.moment_arms_m[rows], sol.sharing.required_torque_Nm,
                                     None, None, None, None)


def _inputs(model, n=40, newtons=60.0):
    rng = np.random.default_rng(7)
    lo, hi = model.joint_ranges_rad.T
    q = rng.uniform(lo, hi, size=(n, 3))
    st = FastStatics(model).compute(q, [PointLoadArray.downward(np.full(n, newtons))])
    return st.moment_arms_m[:, 1:], st.required_torque_Nm[:, 1:], -st.load_torque_per_newton_Nm[:, 1:]


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed (the `numba` extra)")
@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_compiled_newton_equals_the_numpy_newton(model, objective):
    """The kernels' newton compiled over its loop primitives and run over its numpy primitives
    (one source): same outcome, same forces to round-off, on postures it solves and on loads
    it certifies infeasible."""
    kernels = fast_one.kernels()
    numpy_newton = dual_newton_kernels.numpy_kernels().newton
    mus = model.muscle_parameters
    fs = FastSharing(ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=("elbow", "wrist"), fmax_N=mus.fmax_N,
        pcsa_m2=mus.pcsa_m2, objective=objective))
    outcomes = set()
    for newtons in (20.0, 400.0):
        A, tau, _ = _inputs(model, newtons=newtons)
        lo, hi = fs._paper_x
        for i in range(len(A)):
            at = A[i] * fs._fmax
            x, nu, it, oc = numpy_newton(at, tau[i], lo, hi, fs._c, fs._p, tau[i], False,
                                         fs._params)
            x2, nu2, it2, oc2 = kernels.newton(at, tau[i], lo, hi, fs._c, fs._p, tau[i], False,
                                               fs._params)
            assert oc2 == oc, f"posture {i}, {newtons} N"
            outcomes.add(oc)
            if oc == dual_newton_kernels.NEWTON:
                np.testing.assert_allclose(x2, x, rtol=0, atol=KERNEL_VS_NUMPY_X)
                assert abs(it2 - it) <= 1
    assert outcomes == {dual_newton_kernels.NEWTON, dual_newton_kernels.CERTIFIED}


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed (the `numba` extra)")
@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_compiled_post_processing_equals_numpy(model, objective):
    """fast_one.finish_one: forces, residual, objective, duals and the proof that more load
    can be held, as FastSharing's numpy code and sharing.holds_more_load compute them."""
    from limbsim.sharing import holds_more_load

    kernels = fast_one.kernels()
    mus = model.muscle_parameters
    fs = FastSharing(ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=("elbow", "wrist"), fmax_N=mus.fmax_N,
        pcsa_m2=mus.pcsa_m2, objective=objective))
    A, tau, direction = _inputs(model)
    lo, hi = fs._paper_x
    lower, upper = fs.paper_bounds_N
    proofs = set()
    for i in range(len(A)):
        x, nu, _, oc = dual_newton_kernels.numpy_kernels().newton(
            A[i] * fs._fmax, tau[i], lo, hi, fs._c, fs._p, tau[i], False, fs._params)
        if oc != dual_newton_kernels.NEWTON:
            continue
        forces = fs._fmax * x
        for extra in (60.0 * 1e-6, 1e4):  # a little more load (provable) and far more
            f2, res2, dual2, ld2, ud2, value2, holds2 = kernels.finish_one(
                A[i], tau[i], fs._fmax, fs._pcsa, x, nu, lower, upper, fs._scale, fs._code,
                direction[i], extra)
            holds = bool(holds_more_load(A[i], tau[i], direction[i], forces, lower, upper,
                                         np.array(extra)))
            assert holds2 == holds, f"posture {i}, extra {extra} N"
            proofs.add(holds)
        d, ld, ud = fs._duals(A[i][None], forces[None], nu[None], x[None], lo[None], hi[None])
        np.testing.assert_allclose(f2, forces, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res2, A[i] @ forces - tau[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dual2, d[0], rtol=1e-12, atol=0)
        np.testing.assert_allclose(ld2, ld[0], rtol=1e-9, atol=1e-12 * np.max(np.abs(ld[0])))
        np.testing.assert_allclose(ud2, ud[0], rtol=1e-9, atol=1e-12 * np.max(np.abs(ud[0])))
        assert value2 == pytest.approx(fs._setup.value(forces, None), rel=1e-12)
    assert proofs == {True, False}


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
def test_the_result_is_an_ordinary_frozen_sharing_result(model, kernel):
    """The single path builds its SharingResult without __post_init__'s copies: it must equal
    one built through it, field by field, and be read-only like one."""
    solver = PostureSolver(model, objective="F02", backend="fast")
    sol = solver.solve(np.radians([0.0, 80.0, 10.0]), [downward_load(25.0)])
    res = sol.sharing
    assert res.solver == SOLVER_NAME and res.success
    rebuilt = SharingResult(**{f.name: getattr(res, f.name) for f in dataclasses.fields(res)})
    for f in dataclasses.fields(res):
        a, b = getattr(res, f.name), getattr(rebuilt, f.name)
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape and np.array_equal(a, b), f.name
            assert not a.flags.writeable, f.name
        else:
            assert a == b, f.name
    with pytest.raises(ValueError):
        res.forces_N[0] = 1.0
    # so is the PostureSolution (built without the dataclass's per-field set-up)
    again = type(sol)(**{f.name: getattr(sol, f.name) for f in dataclasses.fields(sol)})
    for f in dataclasses.fields(sol):
        assert getattr(sol, f.name) is getattr(again, f.name) or f.name == "activations", f.name
    np.testing.assert_array_equal(sol.activations, again.activations)
    with pytest.raises(ValueError):
        sol.activations[0] = 1.0
    # the public FastSharing.solve (with its validation) gives the same numbers
    A = sol.statics.moment_arms_m[1:]
    again = solver.problem.solve(
        A, sol.statics.required_torque_Nm[1:], active_force_N=sol.hill.active_force_N,
        passive_force_N=sol.hill.passive_force_N,
        load_torque_per_newton_Nm=-sol.statics.load_torque_per_newton_Nm[1:], load_N=25.0)
    np.testing.assert_array_equal(again.forces_N, res.forces_N)


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
@pytest.mark.parametrize("bad", [
    dict(q=[0.0, np.nan, 0.0]),
    dict(q=[0.0, 9.0, 0.0]),
    dict(q=[0.0, 1.0]),
    dict(loads=[PointLoad("nowhere", (0.0, 0.0, -1.0))]),
    dict(loads=[BodyMoment("tail", (0.0, 0.1, 0.0))]),
    dict(loads=["30 N"]),
])
def test_bad_input_gets_the_reference_backends_error(model, bad, kernel):
    q = bad.get("q", [0.0, 1.0, 0.0])
    loads = bad.get("loads", [downward_load(10.0)])
    errors = []
    for backend in ("reference", "fast"):
        solver = PostureSolver(model, objective="F01", backend=backend)
        with pytest.raises((ValueError, TypeError)) as info:
            solver.solve(q, loads)
        errors.append((type(info.value), str(info.value)))
    assert errors[0] == errors[1]


@pytest.mark.parametrize("kernel", KERNELS, indirect=True)
def test_an_overflowing_load_gets_the_reference_backends_answer(model, kernel):
    """A load so large that its torque is not finite: the cheap finiteness check sends it
    through FastSharing.solve's full validation, which answers as the reference does."""
    q, loads = [0.0, 1.0, 0.0], [PointLoad("hand_end", (0.0, 0.0, -1e308)),
                                 PointLoad("hand_end", (0.0, 0.0, -1e308))]
    outcomes = []
    for backend in ("reference", "fast"):
        solver = PostureSolver(model, objective="F01", backend=backend)
        try:
            sol = solver.solve(q, loads)
            outcomes.append((sol.status, sol.message))
        except ValueError as e:
            outcomes.append(("error", str(e)))
    assert outcomes[0] == outcomes[1]


def test_the_fast_solver_is_warm_when_built(model):
    """The constructor builds the statics model, the engines for one posture and for a chunk,
    and loads the kernels, so that the first solve and solve(N) build nothing."""
    solver = PostureSolver(model, objective="F02", backend="fast")
    assert set(solver._engines) == {(1, 1), (fast.DEFAULT_CHUNK, 1)}
    assert solver.problem.compiled is (HAVE_NUMBA and fast_one.numba_wanted())
    before = dict(solver._engines)
    q = np.radians([[0.0, 60.0 + k, 0.0] for k in range(50)])
    solver.solve(q, [downward_load(20.0)])
    solver.solve(q[0], [downward_load(20.0)])
    assert solver._engines == before  # nothing was built by the first calls
    assert solver._timings == [pytest.approx(t) for t in solver._timings]
    reference = PostureSolver(model, objective="F02")
    assert reference._engines == {}  # the reference backend builds no fast engine
