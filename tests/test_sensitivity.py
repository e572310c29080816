"""Sensitivities from the KKT conditions equal central finite differences of the reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import limbsim
from limbsim.studies.sensitivity import sensitivities
from limbsim.sharing import ForceSharingProblem, max_load_scale
from limbsim.studies.uncertainty.distributions import SampleValues, perturbed_model

MODEL = limbsim.load_model()
Q = np.radians([10.0, 80.0, 10.0])
H = 1e-4  # relative step of the central differences


def _solve(model, objective, bounds, load_N, q=Q):
    solver = limbsim.PostureSolver(model, objective=objective, bounds=bounds)
    held = solver.solve(q, [limbsim.downward_load(load_N)])
    beyond = solver.solve(q, [limbsim.downward_load(1e5)])  # INFEASIBLE: the LP's largest load
    assert held.success and not beyond.success
    return held.forces_N, held.sharing.objective_value, beyond.max_load_N


def _with(**values):
    return dataclasses.replace(SampleValues.nominal(MODEL.n_muscles), **values)


def _finite_difference(objective, bounds, load_N, parameter: str, value: float):
    h = H * value
    out = []
    for sign in (1.0, -1.0):
        if parameter.startswith("fmax_N["):
            f = np.ones(MODEL.n_muscles)
            f[MODEL.muscle_names.index(parameter[7:-1])] += sign * H
            model, load = perturbed_model(MODEL, _with(fmax_scale=f))[0], load_N
        elif parameter.startswith("segment_mass_kg["):
            s = np.ones(3)
            s[("arm", "forearm", "hand").index(parameter[16:-1])] += sign * H
            model, load = perturbed_model(MODEL, _with(segment_mass_scale=s))[0], load_N
        else:
            model, load = MODEL, load_N + sign * h
        out.append(_solve(model, objective, bounds, load))
    return [(a - b) / (2 * h) for a, b in zip(*out)]


CASES = [("F01", "paper", 30.0), ("F03", "paper", 30.0), ("F02", "paper", 30.0),
         ("F02", "physiological", 30.0), ("F01", "paper", 250.0), ("F02", "paper", 250.0)]


@pytest.mark.parametrize("objective,bounds,load_N", CASES)
@pytest.mark.parametrize("parameter", ["fmax_N[BRA]", "fmax_N[BIClong]",
                                       "segment_mass_kg[forearm]", "segment_mass_kg[hand]",
                                       "load_N"])
def test_derivatives_equal_finite_differences(objective, bounds, load_N, parameter) -> None:
    s = sensitivities(MODEL, Q, load_N, objective=objective, bounds=bounds)
    assert not s.degenerate and s.strength_unique
    p = s.parameter(parameter)
    d_f, d_obj, d_strength = _finite_difference(objective, bounds, load_N, parameter,
                                                s.parameter_values[p])
    scale = max(np.max(np.abs(d_f)), 1e-3)
    np.testing.assert_allclose(s.d_forces[:, p], d_f, rtol=1e-5, atol=1e-6 * scale)
    np.testing.assert_allclose(s.d_objective[p], d_obj, rtol=1e-5, atol=1e-9 * abs(s.objective_value))
    np.testing.assert_allclose(s.d_strength[p], d_strength, rtol=1e-5, atol=1e-9)


def test_a_heavy_load_saturates_muscles_and_fmax_moves_them() -> None:
    s = sensitivities(MODEL, Q, 250.0, objective="F01")
    saturated = [m for m, f, fmax in zip(MODEL.muscle_names, s.forces_N, MODEL.muscle_parameters.fmax_N)
                 if f >= fmax * (1 - 1e-9)]
    assert saturated  # at 250 N of 297 N some muscle is at Fmax: dF/dFmax = 1 there
    assert s.d_force(saturated[0], f"fmax_N[{saturated[0]}]") == pytest.approx(1.0)


@pytest.mark.parametrize("objective", ["F01", "F02", "F03"])
def test_moment_arm_scale_derivatives_equal_finite_differences(objective) -> None:
    s = sensitivities(MODEL, Q, 30.0, objective=objective)
    solver = limbsim.PostureSolver(MODEL, objective=objective)
    sol = solver.solve(Q, [limbsim.downward_load(30.0)])
    arms = sol.statics.moment_arms_m[1:]  # elbow, wrist
    tau = sol.sharing.required_torque_Nm
    unit = -limbsim.PostureSolver(MODEL).statics_solver.compute(
        Q, [limbsim.downward_load(1.0)]).load_torque_Nm[1:]
    problem = ForceSharingProblem(muscle_names=MODEL.muscle_names, joint_names=("elbow", "wrist"),
                                  fmax_N=MODEL.muscle_parameters.fmax_N, pcsa_m2=MODEL.muscle_parameters.pcsa_m2,
                                  objective=objective)
    for muscle in ("BRA", "BIClong", "ECRL", "TRIlong"):
        k = MODEL.muscle_names.index(muscle)
        p = s.parameter(f"moment_arm_scale[{muscle}]")
        out = []
        for sign in (1.0, -1.0):
            a = arms.copy()
            a[:, k] *= 1 + sign * H
            r = problem.solve(a, tau)
            assert r.success
            lp = max_load_scale(a, tau - 30.0 * unit, unit, np.zeros(MODEL.n_muscles),
                                MODEL.muscle_parameters.fmax_N)
            out.append((r.forces_N, r.objective_value, lp))
        d_f, d_obj, d_s = [(x - y) / (2 * H) for x, y in zip(*out)]
        np.testing.assert_allclose(s.d_forces[:, p], d_f, rtol=1e-5,
                                   atol=1e-6 * max(np.max(np.abs(d_f)), 1e-3))
        np.testing.assert_allclose(s.d_objective[p], d_obj, rtol=1e-5,
                                   atol=1e-9 * abs(s.objective_value))
        np.testing.assert_allclose(s.d_strength[p], d_s, rtol=1e-5, atol=1e-9)


def test_the_load_derivative_keeps_equilibrium_and_frees_only_free_muscles() -> None:
    """A dF/dL = d tau/dL (the torque of 1 N), and muscles at a bound do not move with L."""
    s = sensitivities(MODEL, Q, 30.0, objective="F01")
    p = s.parameter("load_N")
    assert np.all(s.d_forces[~s.free, p] == 0.0) and np.any(s.d_forces[s.free, p] != 0.0)
    sol = limbsim.PostureSolver(MODEL, objective="F01").solve(Q, [limbsim.downward_load(30.0)])
    arms = sol.statics.moment_arms_m[1:]
    unit = -limbsim.PostureSolver(MODEL).statics_solver.compute(
        Q, [limbsim.downward_load(1.0)]).load_torque_Nm[1:]
    # A dF = d tau: the derivative keeps the equilibrium
    np.testing.assert_allclose(arms @ s.d_forces[:, p], unit, rtol=1e-9, atol=1e-12)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match="not smooth"):
        sensitivities(MODEL, Q, 30.0, objective="min_max_normalized_force")
    with pytest.raises(ValueError, match="sensitivities need an optimum"):
        sensitivities(MODEL, Q, 1e5)
    with pytest.raises(ValueError, match="finite load >= 0"):
        sensitivities(MODEL, Q, -1.0)
    with pytest.raises(KeyError, match="fmax_N"):
        sensitivities(MODEL, Q, 30.0).parameter("Fmax")
