"""One force-sharing formulation, interchangeable solvers.

``ForceSharingProblem(solver=...)`` takes a cvxpy solver (CLARABEL, the reference), limbsim's
dual Newton method (``DUAL_NEWTON``) or SciPy's SLSQP (``SLSQP``, the paper's solver) for the
same muscles, joints, objective and bounds; :meth:`solve` and :meth:`solve_batch` give the same
result types whichever solver runs. These tests pin that the solvers agree on real postures of
the paper arm, that a batch equals its rows, and that a solver that cannot take an objective or
an option says so.
"""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.statics.batched import FAST_EQUALS_REFERENCE_FORCE_N, FAST_EQUALS_REFERENCE_RTOL
from limbsim.sharing import DUAL_NEWTON, SLSQP, ForceSharingProblem, SharingBatch, Status

JOINTS = ("elbow", "wrist")
# SLSQP on the normalised problem with ftol 1e-12 converges (see limbsim.sharing.solve_slsqp);
# its forces match the reference to ~1e-4 of Fmax (an SQP stopped at a tolerance, not polished).
SLSQP_FORCE_RTOL = 1e-3


@pytest.fixture(scope="module")
def model():
    return limbsim.load_model()


@pytest.fixture(scope="module")
def postures(model):
    """(A, tau) of 12 postures holding 20 N at the hand, and two that cannot hold 2 kN."""
    rng = np.random.default_rng(11)
    lo, hi = model.joint_ranges_rad.T
    q = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo), (14, 3))
    loads = limbsim.PointLoadArray.downward(np.r_[np.full(12, 20.0), 2000.0, 2000.0])
    st = limbsim.compute_statics(model, q, [loads])
    rows = st.joint_index(JOINTS)
    return (st.moment_arms_m[:, rows], st.required_torque_Nm[:, rows],
            -st.load_torque_per_newton_Nm[:, rows], st.load_N)


def _problem(model, objective: str, solver: str, **options) -> ForceSharingProblem:
    mus = model.muscle_parameters
    return ForceSharingProblem(muscle_names=model.muscle_names, joint_names=JOINTS,
                               fmax_N=mus.fmax_N, pcsa_m2=mus.pcsa_m2, objective=objective,
                               solver=solver, **options)


@pytest.mark.parametrize("objective", ["F01", "F02", "F03"])
def test_the_solvers_agree_on_every_posture(model, postures, objective) -> None:
    A, tau, per_newton, load = postures
    reference = _problem(model, objective, "CLARABEL")
    newton = _problem(model, objective, DUAL_NEWTON)
    slsqp = _problem(model, objective, SLSQP,
                     solver_options=dict(ftol=1e-12, maxiter=500, normalized=True))
    assert (reference.solver, newton.solver, slsqp.solver) == ("CLARABEL", DUAL_NEWTON, SLSQP)
    assert newton.reference_solver == slsqp.reference_solver == "CLARABEL"
    fmax = model.muscle_parameters.fmax_N
    slsqp_converged = 0
    for i in range(len(A)):
        extra = dict(load_torque_per_newton_Nm=per_newton[i], load_N=float(load[i]))
        ref = reference.solve(A[i], tau[i], **extra)
        new = newton.solve(A[i], tau[i], **extra)
        assert new.status is ref.status
        if not ref.success:
            assert ref.status is Status.INFEASIBLE and i >= 12
            assert new.max_load_scale == pytest.approx(ref.max_load_scale, rel=1e-9)
            continue
        np.testing.assert_allclose(new.forces_N, ref.forces_N, rtol=0,
                                   atol=FAST_EQUALS_REFERENCE_FORCE_N)
        assert new.objective_value == pytest.approx(ref.objective_value,
                                                    rel=FAST_EQUALS_REFERENCE_RTOL)
        sq = slsqp.solve(A[i], tau[i], **extra)
        assert sq.solver.startswith("SLSQP") or "SLSQP" in sq.message
        if sq.success:
            slsqp_converged += 1
            np.testing.assert_allclose(sq.forces_N / fmax, ref.forces_N / fmax, rtol=0,
                                       atol=SLSQP_FORCE_RTOL)
    assert slsqp_converged >= 10  # of the 12 holdable postures


@pytest.mark.parametrize("solver", ["CLARABEL", DUAL_NEWTON])
def test_a_batch_equals_its_rows(model, postures, solver) -> None:
    A, tau, per_newton, load = postures
    problem = _problem(model, "F03", solver)
    batch = problem.solve_batch(A, tau, load_torque_per_newton_Nm=per_newton, load_N=load)
    assert isinstance(batch, SharingBatch) and len(batch) == len(A)
    for i in range(len(A)):
        one = problem.solve(A[i], tau[i], load_torque_per_newton_Nm=per_newton[i],
                            load_N=float(load[i]))
        row = batch.result(i)
        assert row.status is one.status
        if one.success:
            np.testing.assert_allclose(row.forces_N, one.forces_N, rtol=0,
                                       atol=FAST_EQUALS_REFERENCE_FORCE_N)
        else:
            assert row.max_load_scale == pytest.approx(one.max_load_scale, rel=1e-9)


def test_a_solver_that_cannot_take_the_objective_or_option_says_so(model) -> None:
    with pytest.raises(ValueError, match="dual Newton solver solves .*MIN_MAX_NORMALIZED_FORCE "
                                         "needs a cvxpy solver"):
        _problem(model, "min_max_normalized_force", DUAL_NEWTON)
    with pytest.raises(ValueError, match="SLSQP takes the options ftol, maxiter, normalized; got tol"):
        _problem(model, "F01", SLSQP, solver_options=dict(tol=1e-9))
    with pytest.raises(ValueError, match="not installed for cvxpy.*DUAL_NEWTON and SciPy's SLSQP"):
        _problem(model, "F01", "GUROBI_NOT_HERE")
    with pytest.raises(ValueError, match=r"moment_arms_m must have shape \(N, 2, 23\)"):
        _problem(model, "F01", "CLARABEL").solve_batch(np.zeros((2, 23)), np.zeros(2))
