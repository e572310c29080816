"""The statics' and the closed-loop check's precomputed paths against the plain formulas they replace.

:func:`limbsim.statics.general.statics_plan` keeps ``T = dq/dz`` once per model when every
coupling is linear, and projects by selecting dofs when no follower moves with a balanced
coordinate; the check reuses the statics' velocity stage. Each path is compared here with the
formulas written out (``T`` at the posture, dense products, MuJoCo's ``mj_forward``), on a small
arm whose coupling is made nonlinear, linear, or not moved by the balanced coordinates.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import limbsim.muscles.mujoco_muscle_compiled as compiled
from limbsim.solve.closed_loop import BalanceCheck, _max_abs, check_balance, check_balance_at
from limbsim.model.elements import dense_actuator_moment
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.solve.mujoco_muscle_solver import MuJoCoMuscleSolver
from limbsim.statics.general import SiteLoad, musculoskeletal_statics, statics_plan
from limbsim.muscles.mujoco_muscle import ACTIVATION_TOL, defined_activations

from coupled_arm import LINEAR_RHYTHM as LINEAR, NONLINEAR_RHYTHM as NONLINEAR, arm_xml  # tests/coupled_arm.py

ROUNDOFF_RTOL = 1e-12  # same sums in another order (a selection instead of a product by 0 and 1)

LOADS = (SiteLoad("hand", (3.0, 0.0, -20.0)),)
POSTURES = ({"shoulder": 0.7, "elbow": 0.4}, {"shoulder": 1.1, "elbow": 1.3}, {"shoulder": 1.8, "elbow": 2.1})

# (coefficients, locked): which path of the plan each model takes
CASES = {
    "per-posture T": (NONLINEAR, ()),  # plan.jacobian None
    "constant T, product": (LINEAR, ()),  # the girdle moves with the balanced shoulder
    "constant T, selection": (LINEAR, ("shoulder",)),  # the balanced elbow moves no follower
}


def _model(case: str):
    coefficients, locked = CASES[case]
    return load_musculoskeletal(mujoco.MjSpec.from_string(arm_xml(coefficients)), locked=locked)


def _plain_statics(model, posture, loads):
    """The statics by the formulas, as written before the plan: T at the posture, dense products,
    MuJoCo's mj_forward at rest."""
    m, d = model.mj_model, model.new_data()
    qpos = model.qpos(posture)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)  # qvel, ctrl, act = 0
    projection = model.coordinate_jacobian(qpos)[:, model.balanced_columns].T
    moment = dense_actuator_moment(m, d)[model.muscle_actuator_ids]
    arms = -(projection @ moment.T)
    curves = model.muscle_curve_table.at(d.actuator_length[model.muscle_actuator_ids])
    jac = np.zeros((3, m.nv))
    load_q = np.zeros(m.nv)
    for load in loads:
        mujoco.mj_jacSite(m, d, jac, None, model.site_id(load.site))
        load_q += jac.T @ np.array(load.force_N)
    gravity = -(projection @ d.qfrc_bias)
    passive = projection @ d.qfrc_passive
    other = projection @ d.qfrc_actuator - arms @ curves.passive_force_N
    load = projection @ load_q
    return dict(moment_arms_m=arms, gravity_torque_Nm=gravity, passive_torque_Nm=passive,
                other_actuator_torque_Nm=other, load_torque_Nm=load,
                required_torque_Nm=-(gravity + passive + load + other),
                mtu_length_m=curves.length_m, angles_rad=qpos[[model.coordinate(n).qpos_index
                                                               for n in model.balanced]])


def _close(a, b, scale):
    np.testing.assert_allclose(a, b, rtol=ROUNDOFF_RTOL, atol=ROUNDOFF_RTOL * scale)


def test_each_case_takes_its_path():
    assert statics_plan(_model("per-posture T")).jacobian is None
    product = statics_plan(_model("constant T, product"))
    assert product.jacobian is not None and product.balanced_dofs is None
    selection = statics_plan(_model("constant T, selection"))
    assert selection.balanced_dofs is not None
    assert selection.balanced_dofs.tolist() == [_model("constant T, selection").coordinate("elbow").dof_index]


@pytest.mark.parametrize("case", list(CASES))
def test_statics_equal_the_plain_formulas(case):
    model = _model(case)
    data = model.new_data()  # one MjData across postures, as a solver uses it
    for posture in POSTURES:
        given = {k: v for k, v in posture.items() if k in model.balanced}
        st = musculoskeletal_statics(model, given, loads=LOADS, data=data)
        plain = _plain_statics(model, given, LOADS)
        scale = float(np.max(np.abs(plain["required_torque_Nm"]))) + 1.0
        for name, value in plain.items():
            _close(getattr(st, name), value, scale if "torque" in name else 1.0)
        _close(st.load_torque_per_newton_Nm, plain["load_torque_Nm"] / math.hypot(3.0, 20.0), 1.0)


def assert_compiled_terms_equal_numpy(model, postures, loads):
    """The selection path's compiled loop (plan.terms_kernel) against its numpy operations (the
    same plan without the kernel): the same numbers, but for the order of the sum A F_PE."""
    import dataclasses  # noqa: PLC0415

    import limbsim.statics.general as statics_module  # noqa: PLC0415

    plan = statics_plan(model)
    if compiled.terms_kernel() is None:
        pytest.skip("numba is not installed (or LIMBSIM_NUMBA=0): only the numpy path runs")
    assert plan.balanced_dofs is not None and plan.terms_kernel is not None
    data = model.new_data()
    for posture in postures:
        for given in (loads, ()):
            fast = musculoskeletal_statics(model, posture, loads=given, data=data)
            statics_module._PLANS[model] = dataclasses.replace(plan, terms_kernel=None)
            try:
                slow = musculoskeletal_statics(model, posture, loads=given, data=data)
            finally:
                statics_module._PLANS[model] = plan
            scale = float(np.max(np.abs(slow.required_torque_Nm))) + 1.0
            for name in ("moment_arms_m", "gravity_torque_Nm", "passive_torque_Nm",
                         "constraint_torque_Nm", "load_torque_Nm", "load_torque_per_newton_Nm"):
                np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
            for name in ("other_actuator_torque_Nm", "required_torque_Nm"):  # A F_PE summed in another order
                np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-14,
                                           atol=1e-15 * scale, err_msg=name)
            assert not fast.required_torque_Nm.flags.writeable


def test_the_selections_compiled_terms_equal_numpy():
    model = _model("constant T, selection")
    assert_compiled_terms_equal_numpy(
        model, [{k: v for k, v in p.items() if k in model.balanced} for p in POSTURES], LOADS)


@pytest.mark.parametrize("case", list(CASES))
def test_check_after_the_statics_equals_a_fresh_check(case):
    """check_balance_at in the statics' MjData (velocity stage reused, as the solver calls it)
    against check_balance from a fresh MjData (every stage run)."""
    model = _model(case)
    solver = MuJoCoMuscleSolver(model, objective="F03", backend="fast")
    for posture in POSTURES:
        given = {k: v for k, v in posture.items() if k in model.balanced}
        sol = solver.solve(given, LOADS)
        assert sol.success and sol.closed_loop is not None
        musculoskeletal_statics(model, given, loads=LOADS, data=solver._data)
        reused = check_balance_at(model, solver._data, sol.activations, loads=LOADS, velocity_done=True)
        fresh = check_balance(model, given, sol.activations, loads=LOADS)
        _close(reused.balance_Nm, fresh.balance_Nm, 1.0)
        _close(reused.qacc, fresh.qacc, 1.0)
        _close(reused.tension_N, fresh.tension_N, 1.0)
        assert reused.max_abs_qacc == pytest.approx(fresh.max_abs_qacc, rel=ROUNDOFF_RTOL, abs=ROUNDOFF_RTOL)
        assert reused.success and fresh.success


def test_defined_activations_compiled_equal_numpy_and_the_python_loop():
    model = _model("constant T, selection")
    st = musculoskeletal_statics(model, {"elbow": 1.0})
    curves = st.curves
    rng = np.random.default_rng(3)
    forces = curves.passive_force_N + rng.uniform(0.0, 1.0, len(curves.muscle_names)) * curves.active_force_N
    loop = np.empty_like(forces)
    compiled.activations_one(forces, curves.passive_force_N, curves.active_force_N, curves.fmax_N,
                             ACTIVATION_TOL, loop)
    np.testing.assert_array_equal(defined_activations(curves, forces), loop)
    np.testing.assert_array_equal(loop, (forces - curves.passive_force_N) / curves.active_force_N)


def test_defined_activations_where_a_muscle_has_no_active_force():
    model = _model("constant T, selection")
    curves = musculoskeletal_statics(model, {"elbow": 1.0}).curves
    silent = curves.active_force_N.copy()
    silent[1] = 0.0  # FL = 0: activation 0 at the passive force, undefined elsewhere
    table = type(curves)(curves.muscle_names, curves.length_m, curves.fmax_N, silent, curves.passive_force_N)
    at_passive = table.passive_force_N + 0.5 * silent
    off_passive = at_passive.copy()
    off_passive[1] += 1.0
    for loop in (True, False):
        kernel = compiled.activation_kernel() if loop else None
        got = []
        for forces in (at_passive, off_passive):
            if kernel is None:
                out = np.empty_like(forces)
                compiled.activations_one(forces, table.passive_force_N, silent, table.fmax_N, ACTIVATION_TOL, out)
            else:
                out = defined_activations(table, forces)
            got.append(out)
        assert got[0][1] == 0.0 and math.isnan(got[1][1])
        np.testing.assert_array_equal(np.delete(got[0], 1), 0.5)


def test_max_abs_sees_a_nan_anywhere():
    assert math.isnan(_max_abs(np.array([1.0, np.nan])))
    assert math.isnan(_max_abs(np.array([np.nan] + [1.0] * 20)))
    assert math.isnan(_max_abs(np.array([1.0] * 20 + [np.nan])))
    assert _max_abs(np.array([-3.0, 2.0])) == 3.0
    check = BalanceCheck(coordinate_names=("a", "b"), muscle_names=("m",), balance_Nm=np.array([0.0, np.nan]),
                         qacc=np.zeros(2), max_abs_qacc=0.0, tension_N=np.zeros(1))
    assert not check.success
