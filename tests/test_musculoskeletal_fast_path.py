"""The generic path's fast parts against their references, on MyoSuite's myoElbow and myoArm.

* MuJoCo's muscle curves vectorised (:class:`limbsim.muscles.mujoco_muscle.MuscleCurveTable`) against
  ``mju_muscleGain`` / ``mju_muscleBias`` called one muscle at a time;
* the statics (``mj_fwdPosition`` + ``mj_fwdVelocity`` + ``mj_fwdActuation`` +
  ``mj_invConstraint``) against the same terms from ``mj_forward`` and ``mj_inverse``;
* the closed-loop check that reuses the statics' position stage against :func:`check_balance`;
* ``backend="fast"`` (the dual Newton method, numba-compiled where installed) against
  ``backend="reference"`` (the cvxpy problem) for every objective it covers, on interior
  postures, postures with muscles at ``FL = 0`` and loads that cannot be held.

Needs the myo extra.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

myo_sim = pytest.importorskip(
    "myo_sim", reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

from limbsim.solve.closed_loop import check_balance, check_balance_at  # noqa: E402
from limbsim.statics.batched import FAST_EQUALS_REFERENCE_FORCE_N, FAST_OBJECTIVES  # noqa: E402
from limbsim.model.musculoskeletal import load_musculoskeletal, SiteSpec  # noqa: E402
from limbsim.model.elements import dense_actuator_moment  # noqa: E402
from limbsim.solve.mujoco_muscle_solver import MuJoCoMuscleSolver  # noqa: E402
from limbsim.statics.general import SiteLoad, musculoskeletal_statics  # noqa: E402
from limbsim.muscles.mujoco_muscle import CURVE_CHECK_RTOL, MuscleCurveTable  # noqa: E402
from limbsim.sharing import Status  # noqa: E402

HAND_SITE = "mc3_head_r"
WRIST_SITE = "wrist"  # myoElbow's
ARM_BALANCED = ("elbow_flexion_r", "pro_sup_r", "deviation_r", "flexion_r")
LOAD = SiteLoad(HAND_SITE, (0.0, 0.0, -30.0))  # 30 N straight down
HEAVY = SiteLoad(HAND_SITE, (0.0, 0.0, -5000.0))  # no forearm holds 5 kN at the hand
STATICS_RTOL = 1e-9  # the same MuJoCo terms by two call sequences: round-off of sums
STATICS_ATOL = 1e-10  # N·m or N; terms that are zero (no limit engaged) up to round-off
OBJECTIVE_RTOL = 1e-6  # FAST_EQUALS_REFERENCE's relative objective
# Forces: the reference (Clarabel + active-set polish) and Newton meet the same KKT point; the
# stated 1e-6 N per muscle, relative to the muscles' strength on myoArm (F0 up to ~1.3 kN).
FORCE_ATOL_N = FAST_EQUALS_REFERENCE_FORCE_N * 1e3


@pytest.fixture(scope="module")
def elbow():
    return load_musculoskeletal("myoelbow")


@pytest.fixture(scope="module")
def arm():
    spec = myo_sim.load_spec("myoarm")
    head = tuple(float(v) for v in spec.body("3proxph_r").pos)
    full = load_musculoskeletal(spec, sites=[SiteSpec(HAND_SITE, "thirdmc_r", head)])
    return load_musculoskeletal(full.mj_model, balanced=ARM_BALANCED,
                                locked=[c for c in full.coordinate_names if c not in ARM_BALANCED])


def _postures(model, n, seed=7, fraction=0.8):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        posture = {}
        for name in model.balanced:
            lo, hi = model.coordinate(name).range
            mid, half = (lo + hi) / 2, fraction * (hi - lo) / 2
            posture[name] = float(rng.uniform(mid - half, mid + half))
        out.append(posture)
    return out


def _silent_posture(model, candidates=200):
    """A posture (range ends included) at which some muscle has no active force (FL = 0), or
    None (myoElbow's six muscles stay on their force-length curves over the whole range)."""
    data = model.new_data()
    for posture in _postures(model, candidates, seed=11, fraction=1.0):
        if np.any(musculoskeletal_statics(model, posture, data=data).curves.active_force_N <= 0):
            return posture
    return None


# ---------------------------------------------------------------------- muscle curves


@pytest.mark.parametrize("numba", ["1", "0"])  # the compiled loop, and numpy's operations
@pytest.mark.parametrize("which", ["elbow", "arm"])
def test_vectorised_muscle_curves_equal_mujocos_functions(which, numba, request, monkeypatch):
    model = request.getfixturevalue(which)
    m, ids = model.mj_model, model.muscle_actuator_ids
    monkeypatch.setenv("LIMBSIM_NUMBA", numba)
    table = MuscleCurveTable(m, ids)
    assert table.vectorised  # MuJoCo's formulas as this MuJoCo computes them
    if numba == "0":
        assert table._kernel is None
    rng = np.random.default_rng(3)
    low, high = m.actuator_lengthrange[ids].T
    for _ in range(50):  # beyond both ends of the length range too: FL = 0 and the passive tail
        lengths = low + rng.uniform(-1.0, 2.0, len(ids)) * (high - low)
        curves = table.at(lengths)
        for k, a in enumerate(ids):
            gain = -mujoco.mju_muscleGain(lengths[k], 0.0, m.actuator_lengthrange[a], m.actuator_acc0[a],
                                          m.actuator_gainprm[a, :9])
            bias = -mujoco.mju_muscleBias(lengths[k], m.actuator_lengthrange[a], m.actuator_acc0[a],
                                          m.actuator_biasprm[a, :9])
            scale = CURVE_CHECK_RTOL * max(curves.fmax_N[k], abs(bias))
            assert abs(curves.active_force_N[k] - gain) <= scale, (k, lengths[k])
            assert abs(curves.passive_force_N[k] - bias) <= scale, (k, lengths[k])
            assert (curves.active_force_N[k] <= 0) == (gain <= 0), (k, lengths[k])


def test_muscle_curve_table_falls_back_to_mujoco_when_its_formulas_disagree(elbow, monkeypatch):
    """A MuJoCo whose curves differ from the table's formulas gets its own functions called."""
    m, ids = elbow.mj_model, elbow.muscle_actuator_ids
    real = mujoco.mju_muscleGain
    monkeypatch.setattr(mujoco, "mju_muscleGain", lambda *args: 1.01 * real(*args))
    table = MuscleCurveTable(m, ids)
    assert not table.vectorised
    lengths = m.actuator_lengthrange[ids].mean(axis=1)
    expected = [-1.01 * real(lengths[k], 0.0, m.actuator_lengthrange[a], m.actuator_acc0[a],
                             m.actuator_gainprm[a, :9]) for k, a in enumerate(ids)]
    np.testing.assert_allclose(table.at(lengths).active_force_N, expected, rtol=1e-15)


# ---------------------------------------------------------------------- statics


def test_dense_actuator_moment_is_the_sparse_moment_with_zeros_elsewhere(arm):
    m, d = arm.mj_model, arm.new_data()
    for posture in _postures(arm, 2):
        d.qpos[:] = arm.qpos(posture)
        mujoco.mj_fwdPosition(m, d)
        expected = np.zeros((m.nu, m.nv))
        for row in range(m.nu):
            start = d.moment_rowadr[row]
            for i in range(start, start + d.moment_rownnz[row]):
                expected[row, d.moment_colind[i]] = d.actuator_moment[i]
        np.testing.assert_array_equal(dense_actuator_moment(m, d), expected)


def _statics_by_forward_and_inverse(model, posture, loads):
    """The statics' terms as mj_forward + mj_inverse give them (the previous implementation)."""
    m, d = model.mj_model, model.new_data()
    qpos = model.qpos(posture)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    ids = model.muscle_actuator_ids
    moment = dense_actuator_moment(m, d)[ids]
    jac = model.coordinate_jacobian(qpos)[:, model.balanced_columns]
    passive_force = np.array([-mujoco.mju_muscleBias(d.actuator_length[a], m.actuator_lengthrange[a],
                                                     m.actuator_acc0[a], m.actuator_biasprm[a, :9]) for a in ids])
    passive_q = d.qfrc_passive.copy()
    other_q = d.qfrc_actuator + moment.T @ passive_force
    load_q = np.zeros(m.nv)
    jacp = np.zeros((3, m.nv))
    for load in loads:
        mujoco.mj_jacSite(m, d, jacp, None, model.site_id(load.site))
        load_q += jacp.T @ np.asarray(load.force_N)
    d.qacc[:] = 0.0
    mujoco.mj_inverse(m, d)
    bias_q = d.qfrc_bias.copy()
    return dict(moment_arms_m=-(moment @ jac).T, gravity_torque_Nm=-jac.T @ bias_q,
                passive_torque_Nm=jac.T @ passive_q, load_torque_Nm=jac.T @ load_q,
                other_actuator_torque_Nm=jac.T @ other_q,
                constraint_torque_Nm=jac.T @ (bias_q - passive_q - d.qfrc_inverse))


@pytest.mark.parametrize("which", ["elbow", "arm"])
def test_compiled_statics_terms_equal_numpy(which, request):
    from tests.test_statics_paths import assert_compiled_terms_equal_numpy  # noqa: PLC0415

    model = request.getfixturevalue(which)
    assert_compiled_terms_equal_numpy(model, _postures(model, 4), [LOAD] if which == "arm" else [])


@pytest.mark.parametrize("which", ["elbow", "arm"])
def test_statics_equal_mj_forward_and_mj_inverse(which, request):
    model = request.getfixturevalue(which)
    loads = [LOAD] if which == "arm" else []
    data = model.new_data()  # reused, as the solver does
    for posture in _postures(model, 5) + _postures(model, 3, seed=5, fraction=1.0):
        st = musculoskeletal_statics(model, posture, loads=loads, data=data)
        expected = _statics_by_forward_and_inverse(model, posture, loads)
        for name, value in expected.items():
            np.testing.assert_allclose(getattr(st, name), value, rtol=STATICS_RTOL, atol=STATICS_ATOL,
                                       err_msg=name)


# ---------------------------------------------------------------------- closed-loop check


def test_check_at_the_statics_position_equals_check_balance(arm):
    solver = MuJoCoMuscleSolver(arm, objective="F03", check=False)
    data = arm.new_data()
    for posture in _postures(arm, 3):
        sol = solver.solve(posture, [LOAD])
        musculoskeletal_statics(arm, posture, loads=[LOAD], data=data)
        fast = check_balance_at(arm, data, sol.activations, loads=[LOAD])
        full = check_balance(arm, posture, sol.activations, loads=[LOAD])
        np.testing.assert_allclose(fast.balance_Nm, full.balance_Nm, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.qacc, full.qacc, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(fast.tension_N, full.tension_N, rtol=1e-12, atol=1e-9)
        assert fast.success and full.success


@pytest.mark.parametrize("which", ["elbow", "arm"])
def test_check_of_checked_activations_equals_the_validating_check(which, request):
    """The solver's call (activations it has found finite and in [0, 1]) skips set_activations'
    checks and gives the same balance, qacc and tensions, bit for bit."""
    model = request.getfixturevalue(which)
    loads = [LOAD] if which == "arm" else []
    solver = MuJoCoMuscleSolver(model, objective="F03", check=False)
    data = model.new_data()
    for posture in _postures(model, 3):
        sol = solver.solve(posture, loads)
        checks = []
        for checked in (False, True):
            musculoskeletal_statics(model, posture, loads=loads, data=data)
            checks.append(check_balance_at(model, data, sol.activations, loads=loads,
                                           velocity_done=True, activations_checked=checked))
        for name in ("balance_Nm", "qacc", "tension_N", "max_abs_qacc"):
            np.testing.assert_array_equal(getattr(checks[0], name), getattr(checks[1], name), err_msg=name)
        assert checks[1].success
    with pytest.raises(ValueError, match="outside"):  # unchecked activations are still checked
        check_balance_at(model, data, np.full(len(model.muscles), 1.5), loads=loads)


# ---------------------------------------------------------------------- fast against reference


def _assert_same(fast, reference, where):
    assert fast.status is reference.status, (where, fast.message, reference.message)
    if reference.status is not Status.OPTIMAL:
        assert np.all(np.isnan(fast.activations)) and np.all(np.isnan(reference.activations))
        if reference.max_load_N is not None:
            assert fast.max_load_N == pytest.approx(reference.max_load_N, rel=1e-6), where
        return
    value_f, value_r = fast.sharing.objective_value, reference.sharing.objective_value
    assert value_f <= value_r * (1 + OBJECTIVE_RTOL) + 1e-12, where
    np.testing.assert_allclose(fast.forces_N, reference.forces_N, rtol=0, atol=FORCE_ATOL_N, err_msg=where)
    np.testing.assert_allclose(fast.activations, reference.activations, rtol=0,
                               atol=FORCE_ATOL_N / np.min(fast.curves.fmax_N), err_msg=where)
    assert np.all(fast.forces_N >= fast.sharing.lower_bound_N), where  # on its bound, not below
    assert np.all(fast.forces_N <= fast.sharing.upper_bound_N), where
    assert fast.closed_loop is not None and fast.closed_loop.success, where
    assert reference.closed_loop is not None and reference.closed_loop.success, where


@pytest.mark.parametrize(("which", "objective", "numba"),
                         [(w, o.value, "1") for w in ("elbow", "arm") for o in FAST_OBJECTIVES]
                         + [("arm", "F02", "0"), ("arm", "F03", "0")])  # "0": the numpy path
def test_fast_backend_equals_the_reference(which, objective, numba, request, monkeypatch):
    model = request.getfixturevalue(which)
    monkeypatch.setenv("LIMBSIM_NUMBA", numba)
    loads = [LOAD] if which == "arm" else []
    fast = MuJoCoMuscleSolver(model, objective=objective, backend="fast")
    reference = MuJoCoMuscleSolver(model, objective=objective)
    assert "dual Newton" in fast.backend_note
    assert fast.problem.compiled is (numba == "1")
    heavy = SiteLoad(HAND_SITE if which == "arm" else WRIST_SITE, HEAVY.force_N)
    cases = [(p, loads) for p in _postures(model, 6)] + [(_postures(model, 1)[0], [heavy])]
    silent = _silent_posture(model)
    if which == "arm":
        assert silent is not None  # myoArm's wrist and forearm muscles leave their curves
    if silent is not None:
        cases.append((silent, loads))
    for i, (posture, case_loads) in enumerate(cases):
        f = fast.solve(posture, case_loads)
        r = reference.solve(posture, case_loads)
        _assert_same(f, r, (which, objective, i))
        if i == 6:
            assert f.status is Status.INFEASIBLE and f.max_load_N is not None
        if i == 7:
            assert np.any(f.curves.active_force_N <= 0) and f.success


def test_a_solution_equals_one_built_by_its_constructor(elbow):
    """The solver builds its PostureSolution without the dataclass's per-field set-up: the
    same fields and defaults, activations read-only."""
    sol = MuJoCoMuscleSolver(elbow, objective="F03", backend="fast").solve(_postures(elbow, 1)[0])
    again = type(sol)(**{f.name: getattr(sol, f.name) for f in dataclasses.fields(sol)})
    for f in dataclasses.fields(sol):
        assert getattr(sol, f.name) is getattr(again, f.name) or f.name == "activations", f.name
    np.testing.assert_array_equal(sol.activations, again.activations)
    assert not sol.activations.flags.writeable and sol.closed_loop.success


def test_fast_batch_equals_a_loop_of_single_postures(arm):
    solver = MuJoCoMuscleSolver(arm, objective="F02", backend="fast")
    postures = _postures(arm, 4)
    batch = solver.solve(postures, [LOAD])
    for i, posture in enumerate(postures):
        np.testing.assert_array_equal(batch.forces_N[i], solver.solve(posture, [LOAD]).forces_N)


# ---------------------------------------------------------------------- couplings, warm-up


def test_couplings_as_arrays_equal_the_loop_over_couplings(arm):
    """qpos and T with myoArm's one level of couplings evaluated at once equal each coupling's
    own follower_value and derivative (drivers moved too: the shoulder drives 11 followers)."""
    assert arm._flat_couplings is not None and arm._flat_jacobian is not None
    rng = np.random.default_rng(2)
    for _ in range(5):
        posture = {}
        for name in ("shoulder_elv_r", "elv_angle_r") + ARM_BALANCED:
            lo, hi = arm.coordinate(name).range
            posture[name] = float(rng.uniform(lo, hi))
        qpos = arm.qpos(posture)
        jac = arm.coordinate_jacobian(qpos)
        # myoArm's couplings are linear: Horner's scheme over c0, c1 only, the same numbers as
        # over c0..c4 with zeros above
        assert len(arm._flat_couplings[4]) == 2
        followers, drivers, driver_default, follower_default, _ = arm._flat_couplings
        c0, c1, c2, c3, c4 = np.array([c.polycoef for c in arm.couplings]).T
        x = qpos[drivers] - driver_default
        np.testing.assert_array_equal(
            qpos[followers], follower_default + ((((c4 * x + c3) * x + c2) * x + c1) * x + c0))
        for coupling in arm.couplings:
            follower, driver = arm.coordinate(coupling.follower), arm.coordinate(coupling.driver)
            assert qpos[follower.qpos_index] == pytest.approx(
                coupling.follower_value(qpos[driver.qpos_index]), rel=1e-14, abs=1e-15)
            np.testing.assert_allclose(
                jac[follower.dof_index], coupling.derivative(qpos[driver.qpos_index]) * jac[driver.dof_index],
                rtol=1e-14, atol=1e-15)


def test_a_fast_solver_loads_its_kernels_when_built(arm):
    solver = MuJoCoMuscleSolver(arm, objective="F03", backend="fast")
    assert solver.problem._dual_newton._loaded_kernels is not False  # asked for, not left to solve()
    assert "muscle_curve_table" in vars(arm)  # built (and its loop loaded) once for the model
