"""Monte Carlo over the paper arm's parameters: seeded, equal to single solves, bad input
refused."""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

import limbsim
from limbsim.statics.batched import FastStatics
from limbsim.sharing import max_load_scale
from limbsim.studies.uncertainty.study import monte_carlo, plot_settling
from limbsim.studies.uncertainty.distributions import (SOURCES, ParameterDistributions, SampleValues,
                                               perturbed_model)

MODEL = limbsim.load_model()
Q = np.radians([[0, 90, 0], [30, 60, 0], [60, 100, 10], [0, 20, 0], [90, 120, -30]])
FIXED = ParameterDistributions(fmax_scale=None, optimal_fibre_length_scale=None,
                               moment_arm_scale=None, segment_mass_scale=None, com_offset=None,
                               load_offset_m=None)


def test_every_default_distribution_states_its_source() -> None:
    d = ParameterDistributions()
    assert set(d.sources) == set(SOURCES)
    for name, _ in d.varied(MODEL.muscle_names):
        assert name.split("[")[0] in SOURCES
    assert len(d.varied(MODEL.muscle_names)) == 3 * MODEL.n_muscles + 3 + 3 + 1


@pytest.mark.parametrize("field,what", [("fmax_scale", "negative Fmax"),
                                        ("segment_mass_scale", "negative segment mass"),
                                        ("moment_arm_scale", "negative moment arm")])
def test_a_distribution_that_allows_negative_values_is_refused(field, what) -> None:
    with pytest.raises(ValueError, match=f"allows negative values.*{what}.*lognorm"):
        ParameterDistributions(**{field: scipy.stats.norm(1.0, 0.2)})
    ParameterDistributions(**{field: scipy.stats.truncnorm(-5, np.inf, loc=1, scale=0.2)})


def test_nominal_parameters_give_the_single_solves() -> None:
    mc = monte_carlo(MODEL, Q, 19.6, samples=2, distributions=FIXED)
    solver = limbsim.PostureSolver(MODEL)
    for i, q in enumerate(Q):
        sol = solver.solve(q, [limbsim.downward_load(19.6)])
        beyond = solver.solve(q, [limbsim.downward_load(1e5)])
        for s in range(2):
            np.testing.assert_allclose(mc.forces_N[s, i], sol.forces_N, rtol=1e-6, atol=1e-6)
            assert mc.objective_value[s, i] == pytest.approx(sol.sharing.objective_value,
                                                             rel=1e-6)
            assert mc.max_activation[s, i] == pytest.approx(np.nanmax(sol.activations), rel=1e-6)
            assert mc.strength_N[s, i] == pytest.approx(beyond.max_load_N, rel=1e-9)


def test_a_sample_equals_the_reference_on_its_perturbed_model() -> None:
    mc = monte_carlo(MODEL, Q, 19.6, samples=3, seed=7, objective="F03", bounds="physiological")
    s = 1
    values = SampleValues.from_named(MODEL.n_muscles, mc.parameter_names, mc.parameters[s],
                                     MODEL.muscle_names)
    model, _ = perturbed_model(MODEL, values)
    # the moment-arm scale acts on A: solve the reference problem with the scaled columns
    solver = limbsim.PostureSolver(model, objective="F03", bounds="physiological")
    for i, q in enumerate(Q):
        st = solver.statics_solver.compute(q, [limbsim.downward_load(19.6)])
        unit = solver.statics_solver.compute(q, [limbsim.downward_load(1.0)]).load_torque_Nm
        hill = solver._hill(st)[0]
        arms = st.moment_arms_m[1:] * values.moment_arm_scale
        res = solver.problem.solve(arms, st.required_torque_Nm[1:],
                                   active_force_N=hill.active_force_N,
                                   passive_force_N=hill.passive_force_N)
        assert res.success
        np.testing.assert_allclose(mc.forces_N[s, i], res.forces_N, rtol=1e-6, atol=1e-5)
        lp = max_load_scale(arms, -st.gravity_torque_Nm[1:], -unit[1:], hill.passive_force_N,
                            hill.passive_force_N + hill.active_force_N)
        assert mc.strength_N[s, i] == pytest.approx(lp, rel=1e-9)


def test_masses_and_centres_of_mass_reach_mujoco_gravity() -> None:
    """Wrist gravity torque comes from the hand alone: doubling its mass doubles it, and
    moving its COM distally by a fraction c of its length scales it by (x + c L)/x."""
    q = np.radians([[0, 90, 0]])
    base = FastStatics(MODEL).compute(q).gravity_torque_Nm[0, 2]
    heavy_model, heavy_statics = perturbed_model(
        MODEL, dataclasses.replace(SampleValues.nominal(MODEL.n_muscles),
                                   segment_mass_scale=np.array([1.0, 1.0, 2.0])))
    heavy = FastStatics(heavy_model, statics=heavy_statics).compute(q).gravity_torque_Nm[0, 2]
    # (the 1e-6 kg helper bodies, the carpal row and FPL's slider, keep their weight: 1e-7)
    assert heavy == pytest.approx(2 * base, rel=1e-6)
    ref = limbsim.statics.mechanics.StaticsSolver(heavy_model).compute(q[0]).gravity_torque_Nm[2]  # mj_inverse
    assert heavy == pytest.approx(ref, rel=1e-9)
    moved_model, moved_statics = perturbed_model(
        MODEL, dataclasses.replace(SampleValues.nominal(MODEL.n_muscles),
                                   com_offset=np.array([0.0, 0.0, 0.5])))
    moved = FastStatics(moved_model, statics=moved_statics).compute(q).gravity_torque_Nm[0, 2]
    moved_ref = limbsim.statics.mechanics.StaticsSolver(moved_model).compute(q[0]).gravity_torque_Nm[2]
    assert moved == pytest.approx(moved_ref, rel=1e-9)  # the edit reaches MuJoCo's own gravity
    # the COM moves from mid-hand to its end: about twice the lever. Not exactly: the wrist's
    # two hinges (radiocarpal and midcarpal, half each) sit 9 mm apart and turn about the
    # reference's oblique axes, so the lever is not measured from one point (observed 0.7 %)
    assert moved == pytest.approx(2 * base, rel=2e-2)
    assert MODEL.mj_model.body_mass[MODEL.body_id("hand")] == pytest.approx(0.582)  # untouched


def test_the_same_seed_gives_the_same_result_and_an_executor_the_same_bits() -> None:
    one = monte_carlo(MODEL, Q, 19.6, samples=6, seed=3)
    again = monte_carlo(MODEL, Q, 19.6, samples=6, seed=3)
    other = monte_carlo(MODEL, Q, 19.6, samples=6, seed=4)
    np.testing.assert_array_equal(one.forces_N, again.forces_N)
    assert not np.array_equal(one.parameters, other.parameters)
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = monte_carlo(MODEL, Q, 19.6, samples=6, seed=3, executor=pool)
    for name in ("strength_N", "objective_value", "max_activation", "forces_N", "parameters"):
        np.testing.assert_array_equal(getattr(threaded, name), getattr(one, name))
    # a Latin hypercube: each parameter's samples fall one per stratum of its distribution
    u = scipy.stats.lognorm(s=0.2).cdf(one.parameters[:, 0])
    assert sorted(np.floor(u * 6).astype(int)) == list(range(6))


def test_bands_are_ordered_and_count_only_held_loads() -> None:
    mc = monte_carlo(MODEL, Q, 250.0, samples=12, seed=2)
    b = mc.bands()
    assert b.strength_N.shape == (3, len(Q)) and b.forces_N.shape == (3, len(Q), 23)
    finite = np.isfinite(b.strength_N).all(axis=0)
    assert np.all(np.diff(b.strength_N[:, finite], axis=0) >= 0)
    expected = np.mean(mc.strength_N >= 250.0, axis=0)
    np.testing.assert_allclose(b.held_fraction, expected)
    assert 0 < b.held_fraction.min() < 1  # 250 N is near some postures' strength
    with pytest.raises(ValueError, match="samples must be in 1..12"):
        mc.bands(samples=13)


def test_settling_plot_and_dataset(tmp_path: Path) -> None:
    mc = monte_carlo(MODEL, Q, 19.6, samples=8, seed=1)
    path = plot_settling(mc, tmp_path / "settle.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    xr = pytest.importorskip("xarray")
    ds = mc.to_xarray()
    assert isinstance(ds, xr.Dataset) and ds["strength_N"].attrs["units"] == "N"
    assert ds.sizes["sample"] == 8 and ds.sizes["posture"] == len(Q)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        monte_carlo(MODEL, np.zeros((2, 2)), 10.0)
    with pytest.raises(ValueError, match="Posture 1"):
        monte_carlo(MODEL, [[0, 1, 0], [0, 9, 0]], 10.0)
    with pytest.raises(ValueError, match="finite load >= 0"):
        monte_carlo(MODEL, Q, -1.0)
    with pytest.raises(ValueError, match="non-zero"):
        monte_carlo(MODEL, Q, 1.0, load_direction=(0, 0, 0))
    with pytest.raises(ValueError, match="samples must be an integer >= 2"):
        monte_carlo(MODEL, Q, 1.0, samples=1)
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        monte_carlo(MODEL, Q, 1.0, seed=None)
    with pytest.raises(ValueError, match="Model"):
        monte_carlo("myoarm", Q, 1.0)
    with pytest.raises(ValueError, match="F01, F02 and F03"):
        monte_carlo(MODEL, Q, 1.0, objective="min_max_normalized_force")
