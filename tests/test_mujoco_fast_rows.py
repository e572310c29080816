"""The fast backend's batch loop on MuJoCo's muscles (:mod:`limbsim.solve.mujoco_fast_rows`).

A batch of N postures is written into arrays by the same computations as ``solve`` of one
posture, in the same order on the same inputs: every row must equal ``solve`` of its posture to
the bit (forces, activations, statics, duals, status, message, MuJoCo's closed-loop balance),
whether the loop settled it or left it to the one-posture path (a load no arm holds, check off).
Needs the myo extra (myoElbow).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip(
    "myo_sim", reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

from limbsim.model.musculoskeletal import load_musculoskeletal  # noqa: E402
from limbsim.sharing import Status  # noqa: E402
from limbsim.solve.mujoco_muscle_solver import MuJoCoMuscleSolver  # noqa: E402
from limbsim.statics.general import SiteLoad  # noqa: E402

WRIST = "wrist"  # myoElbow's site at the wrist


@pytest.fixture(scope="module")
def elbow():
    return load_musculoskeletal("myoelbow")


def _postures(model, n, seed=3):
    rng = np.random.default_rng(seed)
    (name,) = model.balanced
    lo, hi = model.coordinate(name).range
    return [{name: float(v)} for v in rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), n)]


def _assert_row_is_the_solution(batch, i, single):
    row = batch.solution(i)
    for field in ("forces_N", "activations", "residual_Nm", "required_torque_Nm"):
        np.testing.assert_array_equal(getattr(row, field), getattr(single, field), err_msg=field)
    np.testing.assert_array_equal(batch.forces_N[i], single.forces_N)
    np.testing.assert_array_equal(batch.activations[i], single.activations)
    np.testing.assert_array_equal(batch.sharing.dual_Nm[i], single.sharing.dual_Nm)
    np.testing.assert_array_equal(batch.statics.moment_arms_m[i], single.statics.moment_arms_m)
    np.testing.assert_array_equal(batch.statics.curves.passive_force_N[i],
                                  single.statics.curves.passive_force_N)
    assert row.status is single.status and row.message == single.message
    assert row.posture == single.posture and row.closed_loop_note == single.closed_loop_note
    if single.closed_loop is None:
        assert row.closed_loop is None and np.isnan(batch.max_abs_balance_Nm[i])
    else:
        np.testing.assert_array_equal(row.closed_loop.balance_Nm, single.closed_loop.balance_Nm)
        assert batch.max_abs_balance_Nm[i] == single.closed_loop.max_abs_balance_Nm


@pytest.mark.parametrize("objective", ["F01", "F02", "F03"])
@pytest.mark.parametrize("check", [True, False])
def test_every_row_equals_solve_of_its_posture(elbow, objective, check):
    solver = MuJoCoMuscleSolver(elbow, objective=objective, backend="fast", check=check)
    assert solver._fast_rows  # numba installed (a test dependency): the loop runs
    postures = _postures(elbow, 6)
    loads = [SiteLoad(WRIST, (0.0, 0.0, -20.0))]
    batch = solver.solve(postures, loads)
    assert batch.success.all() and len(batch) == 6
    assert not batch.solutions._solved  # the loop settled every row alone
    for i, posture in enumerate(postures):
        _assert_row_is_the_solution(batch, i, solver.solve(posture, loads))


def test_rows_the_loop_leaves_are_solved_as_solve_does(elbow):
    """A load no forearm holds: Newton certifies it infeasible, which the reference's load LP
    decides; the one-posture path solves that row, and it stands in the batch as solve gives it."""
    solver = MuJoCoMuscleSolver(elbow, objective="F02", backend="fast")
    postures = _postures(elbow, 3)
    loads = [SiteLoad(WRIST, (0.0, 0.0, -5000.0))]
    batch = solver.solve(postures, loads)
    assert set(batch.solutions._solved) == {0, 1, 2}
    for i, posture in enumerate(postures):
        single = solver.solve(posture, loads)
        assert single.status is Status.INFEASIBLE
        _assert_row_is_the_solution(batch, i, single)
        assert batch.max_load_N[i] == single.max_load_N


def test_array_postures_and_mappings_give_the_same_batch(elbow):
    solver = MuJoCoMuscleSolver(elbow, objective="F03", backend="fast")
    postures = _postures(elbow, 4)
    rows = np.array([[p[c] for c in elbow.coordinate_names] for p in postures])
    a, b = solver.solve(postures), solver.solve(rows)
    np.testing.assert_array_equal(a.forces_N, b.forces_N)
    np.testing.assert_array_equal(a.postures, rows)


def test_a_bad_row_is_named(elbow):
    solver = MuJoCoMuscleSolver(elbow, objective="F03", backend="fast")
    (name,) = elbow.balanced
    postures = _postures(elbow, 3)
    postures[2] = {name: 50.0}
    with pytest.raises(ValueError, match=r"Posture 2: .*outside the range"):
        solver.solve(postures)
    with pytest.raises(ValueError, match=r"Posture 0: .*nowhere"):
        solver.solve(_postures(elbow, 2), [SiteLoad("nowhere", (0.0, 0.0, -1.0))])


def test_qpos_of_many_postures_equals_qpos_of_each(elbow):
    postures = _postures(elbow, 5) + [{}]
    many = elbow.qpos_many(postures[:5])
    for i in range(5):
        np.testing.assert_array_equal(many[i], elbow.qpos(postures[i]))
    mixed = elbow.qpos_many(postures)  # rows naming other coordinates: row by row
    np.testing.assert_array_equal(mixed[5], elbow.qpos({}))
    with pytest.raises(ValueError, match=r"Posture 1: .*finite"):
        elbow.qpos_many([postures[0], {elbow.balanced[0]: float("nan")}])


# ---------------------------------------------------------------------- the compiled loop


@pytest.fixture(scope="module")
def arm():
    myo_sim = pytest.importorskip("myo_sim")
    from limbsim.model.musculoskeletal import SiteSpec

    spec = myo_sim.load_spec("myoarm")
    head = tuple(float(v) for v in spec.body("3proxph_r").pos)
    full = load_musculoskeletal(spec, sites=[SiteSpec("mc3_head_r", "thirdmc_r", head)])
    balanced = ("elbow_flexion_r", "pro_sup_r", "deviation_r", "flexion_r")
    return load_musculoskeletal(full.mj_model, balanced=balanced,
                                locked=[c for c in full.coordinate_names if c not in balanced])


def _postures_of(model, n, seed=5):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        posture = {}
        for name in model.balanced:
            lo, hi = model.coordinate(name).range
            posture[name] = float(rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
        out.append(posture)
    return out


@pytest.mark.parametrize("which", ["elbow", "arm"])
def test_the_compiled_loop_equals_the_python_loop(which, request):
    """The whole loop in one compiled call (MuJoCo's C functions called from numba) against the
    same loop from Python: the same row kernel, so the same forces and activations to the bit;
    MuJoCo's balance within round-off (the holding forces' sums are loops, not BLAS)."""
    model = request.getfixturevalue(which)
    solver = MuJoCoMuscleSolver(model, objective="F02", backend="fast")
    loop = solver._row_loop
    assert loop.compiled  # numba and MuJoCo's library found: the compiled loop runs
    site = "mc3_head_r" if which == "arm" else WRIST
    loads = (SiteLoad(site, (0.0, 0.0, -10.0)),)
    qpos = model.qpos_many(_postures_of(model, 5))
    compiled = loop.run(qpos, loads, True)
    head, loop._compiled = loop._compiled, None
    try:
        python = loop.run(qpos, loads, True)
    finally:
        loop._compiled = head
    np.testing.assert_array_equal(compiled.settled, python.settled)
    assert compiled.settled.all()
    np.testing.assert_allclose(compiled.moment_arms_m, python.moment_arms_m, rtol=0, atol=0)
    np.testing.assert_allclose(compiled.terms_Nm, python.terms_Nm, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(compiled.forces_N, python.forces_N, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(compiled.balance_Nm, python.balance_Nm, rtol=0, atol=1e-10)
    np.testing.assert_allclose(compiled.tension_N, python.tension_N, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("which", ["elbow", "arm"])
def test_the_fast_rows_equal_the_one_posture_path(which, request):
    """A posture through the batch loop (compiled) against the path that builds a statics, a
    force-sharing result and a check object (the loop's fallback): the same answer, to
    round-off of the load's Jacobian product."""
    model = request.getfixturevalue(which)
    solver = MuJoCoMuscleSolver(model, objective="F03", backend="fast")
    site = "mc3_head_r" if which == "arm" else WRIST
    loads = [SiteLoad(site, (0.0, 0.0, -15.0))]
    for posture in _postures_of(model, 3):
        fast = solver.solve(posture, loads)
        solver._fast_rows = False
        try:
            slow = solver.solve(posture, loads)
        finally:
            solver._fast_rows = True
        assert fast.success and slow.success and fast.message == slow.message
        np.testing.assert_allclose(fast.forces_N, slow.forces_N, rtol=1e-9, atol=1e-8)
        np.testing.assert_allclose(fast.activations, slow.activations, rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(fast.statics.required_torque_Nm, slow.statics.required_torque_Nm,
                                   rtol=1e-12, atol=1e-12)
        assert fast.closed_loop.success and slow.closed_loop.success
        assert fast.posture == slow.posture


def test_a_solution_keeps_its_numbers_after_the_next_solve(elbow):
    """One posture's solution is a read-only copy of the loop's reused workspace, its statics,
    force sharing and closed-loop check built from that copy when read: a later solve of another
    posture, read or not, changes nothing of it, and it pickles with the same numbers."""
    import pickle  # noqa: PLC0415

    solver = MuJoCoMuscleSolver(elbow, objective="F02", backend="fast", check=True)
    loads = [SiteLoad(WRIST, (0.0, 0.0, -20.0))]
    first_posture, second_posture = _postures(elbow, 2)
    first = solver.solve(first_posture, loads)
    again = pickle.loads(pickle.dumps(first))  # before anything of it was read
    reference = MuJoCoMuscleSolver(elbow, objective="F02", backend="reference",
                                   check=True).solve(first_posture, loads)
    second = solver.solve(second_posture, loads)
    assert not np.array_equal(second.forces_N, first.forces_N)
    for solution in (first, again):
        np.testing.assert_allclose(solution.forces_N, reference.forces_N, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(solution.statics.moment_arms_m, reference.statics.moment_arms_m,
                                   rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(solution.closed_loop.balance_Nm, reference.closed_loop.balance_Nm,
                                   atol=1e-6)
        assert solution.closed_loop.success and solution.sharing.status is Status.OPTIMAL
    for array in (first.forces_N, first.activations, first.statics.moment_arms_m,  # (numpy's
                  first.statics.qpos, first.sharing.lower_bound_N,  # pickle drops the flag)
                  first.closed_loop.tension_N):
        assert not array.flags.writeable
    np.testing.assert_array_equal(again.activations, first.activations)
    np.testing.assert_array_equal(again.closed_loop.tension_N, first.closed_loop.tension_N)
    np.testing.assert_array_equal(again.statics.required_torque_Nm, first.statics.required_torque_Nm)
