"""Sensitivities on any MuJoCo model (limbsim.studies.sensitivity_models) against central differences of
two solves on the perturbed model (limbsim.model.parameters)."""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.model.parameters import ModelChange, perturbed_mujoco, rebuilt
from limbsim.statics.general import SiteLoad, musculoskeletal_statics
from limbsim.studies.sensitivity import sensitivities
from limbsim.studies.sensitivity_models import gravity_per_kg

pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install -e \".[myo]\"")

ELBOW = limbsim.load_model("myoelbow")
SITE = ELBOW.default_load_site
POSTURE = {"r_elbow_flex": 1.2}
VIA = "BRA-P2"  # the brachialis's insertion on the forearm: moving it moves the muscle's path
FD_REL_STEP = 1e-4  # relative: central-difference error ~ step²
FD_SITE_STEP_M = 1e-5  # a via point 1-2 cm from its neighbours: error ~ (step / 1 cm)² = 1e-6
FD_RTOL = 1e-5  # of the largest derivative of the same kind: error ~ step² plus solver round-off
FD_FLOOR = 1e-6  # per parameter unit: the solver's ~1e-10 N round-off over a step of ~1e-5 m


def _solve(change: ModelChange, load_N: float, objective: str, bounds: str):
    model = rebuilt(ELBOW, perturbed_mujoco(ELBOW, change))
    solver = limbsim.PostureSolver(model, objective=objective, bounds=bounds, check=False)
    sol = solver.solve(POSTURE, [SiteLoad(SITE, (0.0, 0.0, -load_N))])
    beyond = solver.solve(POSTURE, [SiteLoad(SITE, (0.0, 0.0, -1e6))])
    assert sol.success
    return sol.forces_N, sol.sharing.objective_value, beyond.max_load_N


def _change(name: str, value: float, step: float) -> tuple[ModelChange, float]:
    """The model change of ``name`` moved by ``step`` (and the load, for ``load_N``)."""
    if name == "load_N":
        return ModelChange(), value + step
    group, label = name[:-1].split("[", 1)
    if group == "site_pos_m":
        site, axis = label.rsplit(".", 1)
        offset = [0.0, 0.0, 0.0]
        offset["xyz".index(axis)] = step
        return ModelChange(site_offset_m={site: offset}), None
    factor = {label: 1.0 + step / value}
    key = {"fmax_N": "fmax_scale", "optimal_length_m": "optimal_length_scale",
           "body_mass_kg": "mass_scale"}[group]
    return ModelChange(**{key: factor}), None


@pytest.mark.parametrize("objective,bounds,load_N", [("F02", "physiological", 20.0),
                                                     ("F01", "paper", 20.0),
                                                     ("F03", "physiological", 120.0)])
def test_derivatives_match_central_differences_of_two_solves(objective, bounds, load_N) -> None:
    s = sensitivities(ELBOW, POSTURE, load_N, objective=objective, bounds=bounds,
                      sites=(SITE, VIA))
    assert not s.degenerate and s.strength_unique
    names = ["fmax_N[BIClong]", "fmax_N[BRA]", "optimal_length_m[BRA]", "optimal_length_m[TRIlong]",
             "body_mass_kg[r_ulna_radius_hand]", f"site_pos_m[{SITE}.y]",
             f"site_pos_m[{VIA}.x]", f"site_pos_m[{VIA}.y]", "load_N"]
    for name in names:
        i = s.parameter(name)
        value = s.parameter_values[i]
        step = FD_SITE_STEP_M if name.startswith("site_pos_m") else FD_REL_STEP * abs(value)
        ends = []
        for sign in (1.0, -1.0):
            change, load = _change(name, value, sign * step)
            ends.append(_solve(change, load_N if load is None else load, objective, bounds))
        d_forces = (ends[0][0] - ends[1][0]) / (2 * step)
        d_objective = (ends[0][1] - ends[1][1]) / (2 * step)
        d_strength = (ends[0][2] - ends[1][2]) / (2 * step)
        scale = max(np.max(np.abs(d_forces)), 1e-9)
        np.testing.assert_allclose(s.d_forces[:, i], d_forces, rtol=0, atol=max(FD_RTOL * scale, FD_FLOOR),
                                   err_msg=name)
        assert s.d_objective[i] == pytest.approx(d_objective, rel=FD_RTOL, abs=FD_FLOOR), name
        assert s.d_strength[i] == pytest.approx(d_strength, rel=FD_RTOL, abs=FD_FLOOR), name
    # not trivially zero: F02 and F03 weigh a muscle by its Fmax (F01 does not, off its bounds)
    if objective != "F01":
        assert abs(s.d_force("BRA", "fmax_N[BRA]")) > 1e-3


def test_the_mass_derivative_is_the_statics_change_per_kg() -> None:
    """``d tau / d m`` is exact: the required torque of a heavier body, minus the nominal, per kg."""
    body = "r_ulna_radius_hand"
    q = ELBOW.qpos(POSTURE)
    per_kg = gravity_per_kg(ELBOW, q, [body])[0]
    heavy = rebuilt(ELBOW, perturbed_mujoco(ELBOW, ModelChange(mass_scale={body: 2.0})))
    mass = ELBOW.mj_model.body_mass[ELBOW.body_names.index(body)]
    change = (musculoskeletal_statics(heavy, POSTURE).required_torque_Nm
              - musculoskeletal_statics(ELBOW, POSTURE).required_torque_Nm)
    np.testing.assert_allclose(change, per_kg * mass, rtol=1e-9)


def test_an_array_posture_and_named_parameters() -> None:
    s = sensitivities(ELBOW, np.array([1.2]), 20.0)
    t = sensitivities(ELBOW, POSTURE, 20.0)
    np.testing.assert_array_equal(s.d_forces, t.d_forces)
    assert s.d_forces.shape == (len(ELBOW.muscles), len(s.parameter_names))
    assert s.parameter_units[s.parameter("optimal_length_m[BRA]")] == "m"
    with pytest.raises(KeyError, match=r"body_mass_kg\[...\].*site_pos_m\[...\]"):
        s.parameter("moment_arm_scale[BRA]")


def test_what_cannot_be_differentiated_or_given_is_refused() -> None:
    with pytest.raises(ValueError, match="not smooth"):
        sensitivities(ELBOW, POSTURE, 20.0, objective="sum_activation_power")
    with pytest.raises(ValueError, match="balanced= to limbsim.load_model"):
        sensitivities(ELBOW, POSTURE, 20.0, balanced=["r_elbow_flex"])
    with pytest.raises(ValueError, match="does not hold"):
        sensitivities(ELBOW, POSTURE, 1e5)
    with pytest.raises(ValueError, match="choose the parameters of a MuJoCo model"):
        sensitivities(limbsim.load_model(), np.radians([0, 90, 0]), 20.0, sites=["hand_end"])


def test_myoarm_seven_coordinates_strength_by_the_lp_dual() -> None:
    """myoArm balances 7 coordinates: the strength's derivative comes from HiGHS's dual."""
    arm = limbsim.load_model("myoarm")
    posture = {"elbow_flexion_r": 1.2, "shoulder_elv_r": 0.5}
    site, load_N = arm.default_load_site, 10.0
    s = sensitivities(arm, posture, load_N, bodies=("ulna_r",))
    assert len(arm.balanced) == 7 and s.strength_unique

    def solve(change: ModelChange):
        model = rebuilt(arm, perturbed_mujoco(arm, change))
        solver = limbsim.PostureSolver(model, check=False)
        sol = solver.solve(posture, [SiteLoad(site, (0.0, 0.0, -load_N))])
        beyond = solver.solve(posture, [SiteLoad(site, (0.0, 0.0, -1e6))])
        return sol.forces_N, beyond.max_load_N

    for name, change in (("fmax_N[BRA]", lambda h: ModelChange(fmax_scale={"BRA": 1 + h})),
                         ("body_mass_kg[ulna_r]", lambda h: ModelChange(mass_scale={"ulna_r": 1 + h}))):
        i = s.parameter(name)
        h = FD_REL_STEP
        (f_plus, s_plus), (f_minus, s_minus) = solve(change(h)), solve(change(-h))
        step = 2 * h * s.parameter_values[i]
        d_forces = (f_plus - f_minus) / step
        np.testing.assert_allclose(s.d_forces[:, i], d_forces, rtol=0,
                                   atol=max(FD_RTOL * np.max(np.abs(d_forces)), FD_FLOOR), err_msg=name)
        assert s.d_strength[i] == pytest.approx((s_plus - s_minus) / step, rel=FD_RTOL), name
