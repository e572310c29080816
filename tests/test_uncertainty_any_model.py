"""Monte Carlo on any MuJoCo model (limbsim.studies.uncertainty.models): the nominal solve when nothing
varies, each sample the reference on its perturbed model, MuJoCo reads every change, seeded."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import mujoco
import numpy as np
import pytest
import scipy.stats

import limbsim
from limbsim.model.parameters import ModelChange, optimal_lengths_m, perturbed_mujoco, rebuilt
from limbsim.muscles.mujoco_muscle import muscle_curves
from limbsim.statics.general import SiteLoad, musculoskeletal_statics
from limbsim.studies.uncertainty.study import ParameterDistributions, monte_carlo
from limbsim.studies.uncertainty.models import ModelDistributions, change_from_named

pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install -e \".[myo]\"")

ELBOW = limbsim.load_model("myoelbow")
SITE = ELBOW.default_load_site  # "wrist"
Q = np.array([[0.3], [1.0], [1.7]])  # r_elbow_flex, rad
FIXED = ModelDistributions(fmax_scale=None, optimal_length_scale=None, mass_scale=None,
                           site_offset_m=None)
LOAD_N = 15.0


def _reference(model, q, load_N, objective="F02", bounds="physiological"):
    """PostureSolver's answer: forces, objective, largest activation and strength (N)."""
    solver = limbsim.PostureSolver(model, objective=objective, bounds=bounds)
    sol = solver.solve(q, [SiteLoad(SITE, (0.0, 0.0, -load_N))])
    beyond = solver.solve(q, [SiteLoad(SITE, (0.0, 0.0, -1e6))])
    assert sol.success and not beyond.success
    return sol.forces_N, sol.sharing.objective_value, np.nanmax(sol.activations), beyond.max_load_N


def test_with_zero_spread_the_bands_collapse_onto_the_nominal_solve() -> None:
    mc = monte_carlo(ELBOW, Q, LOAD_N, samples=3, distributions=FIXED)
    assert mc.parameter_names == () and mc.coordinate_names == ELBOW.coordinate_names
    b = mc.bands()
    for i, q in enumerate(Q):
        forces, objective, activation, strength = _reference(ELBOW, q, LOAD_N)
        for band in range(3):  # 5, 50 and 95 % all equal the one answer
            np.testing.assert_allclose(b.forces_N[band, i], forces, rtol=1e-6, atol=1e-6)
            assert b.objective_value[band, i] == pytest.approx(objective, rel=1e-6)
            assert b.max_activation[band, i] == pytest.approx(activation, rel=1e-6)
            assert b.strength_N[band, i] == pytest.approx(strength, rel=1e-9)
    assert np.all(b.held_fraction == 1.0)
    # postures as mappings are the same postures
    again = monte_carlo(ELBOW, [{"r_elbow_flex": float(v)} for v in Q[:, 0]], LOAD_N, samples=2,
                        distributions=FIXED)
    np.testing.assert_array_equal(again.forces_N[0], mc.forces_N[0])


def test_a_sample_equals_the_reference_on_its_perturbed_model() -> None:
    mc = monte_carlo(ELBOW, Q, LOAD_N, samples=4, seed=5, objective="F03", bounds="paper")
    assert {n.split("[")[0] for n in mc.parameter_names} == {
        "fmax_scale", "optimal_length_scale", "mass_scale", "site_offset_m"}
    s = 2
    model = rebuilt(ELBOW, perturbed_mujoco(ELBOW, change_from_named(mc.parameter_names, mc.parameters[s])))
    for i, q in enumerate(Q):
        forces, objective, _, strength = _reference(model, q, LOAD_N, "F03", "paper")
        np.testing.assert_allclose(mc.forces_N[s, i], forces, rtol=1e-6, atol=1e-5)
        assert mc.objective_value[s, i] == pytest.approx(objective, rel=1e-6)
        assert mc.strength_N[s, i] == pytest.approx(strength, rel=1e-9)
    assert not np.allclose(mc.forces_N[0], mc.forces_N[1])  # the samples differ


def test_fmax_scales_mujocos_active_and_passive_force() -> None:
    ids = ELBOW.muscle_actuator_ids
    lengths = musculoskeletal_statics(ELBOW, {"r_elbow_flex": 0.1}).curves.length_m
    base = muscle_curves(ELBOW.mj_model, ids, lengths)
    assert np.any(base.passive_force_N > 0)  # near full extension the triceps are stretched
    m = perturbed_mujoco(ELBOW, ModelChange(fmax_scale={n: 1.3 for n in ELBOW.muscle_names}))
    scaled = muscle_curves(m, ids, lengths)
    np.testing.assert_allclose(scaled.fmax_N, 1.3 * base.fmax_N, rtol=1e-15)
    np.testing.assert_allclose(scaled.active_force_N, 1.3 * base.active_force_N, rtol=1e-12)
    np.testing.assert_allclose(scaled.passive_force_N, 1.3 * base.passive_force_N, rtol=1e-12)
    assert rebuilt(ELBOW, m).muscles[0].fmax_N == pytest.approx(1.3 * ELBOW.muscles[0].fmax_N)
    np.testing.assert_array_equal(ELBOW.mj_model.actuator_gainprm[ids, 2], base.fmax_N)  # a copy


def test_the_optimal_length_scale_moves_the_peak_with_the_tendon_part_fixed() -> None:
    """``L = L_s + L0 l``: the peak (``l = 1``, force F0) moves from ``L_s + L0`` to ``L_s + 1.2 L0``."""
    ids = ELBOW.muscle_actuator_ids
    m0 = ELBOW.mj_model
    length0 = optimal_lengths_m(m0, ids)
    low = m0.actuator_gainprm[ids, 0]
    slack = m0.actuator_lengthrange[ids, 0] - low * length0
    m = perturbed_mujoco(ELBOW, ModelChange(optimal_length_scale={n: 1.2 for n in ELBOW.muscle_names}))
    np.testing.assert_allclose(optimal_lengths_m(m, ids), 1.2 * length0, rtol=1e-12)
    peak = muscle_curves(m, ids, slack + 1.2 * length0)
    np.testing.assert_allclose(peak.active_force_N, peak.fmax_N, rtol=1e-12)  # FL(1) = 1
    old_peak = muscle_curves(m, ids, slack + length0)
    assert np.all(old_peak.active_force_N < peak.fmax_N)


def test_a_mass_change_changes_gravity_torque_by_the_hand_formula() -> None:
    """One hinge: ``Δτ = Δm ((c - p) × g) · axis`` (c the body's COM, p and axis the hinge's)."""
    body, posture, factor = "r_ulna_radius_hand", {"r_elbow_flex": 0.8}, 1.25
    m0 = ELBOW.mj_model
    b = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, body)
    heavy = rebuilt(ELBOW, perturbed_mujoco(ELBOW, ModelChange(mass_scale={body: factor})))
    assert heavy.mj_model.body_mass[b] == pytest.approx(factor * m0.body_mass[b])
    np.testing.assert_allclose(heavy.mj_model.body_inertia[b], factor * m0.body_inertia[b])
    d = mujoco.MjData(m0)
    d.qpos[:] = ELBOW.qpos(posture)
    mujoco.mj_forward(m0, d)
    joint = ELBOW.coordinate("r_elbow_flex").joint_id
    lever = d.xipos[b] - d.xanchor[joint]
    expected = (factor - 1) * m0.body_mass[b] * np.cross(lever, m0.opt.gravity) @ d.xaxis[joint]
    change = (musculoskeletal_statics(heavy, posture).gravity_torque_Nm
              - musculoskeletal_statics(ELBOW, posture).gravity_torque_Nm)
    assert abs(expected) > 0.05  # N·m: a real change
    assert change[0] == pytest.approx(expected, rel=1e-9)


def test_a_site_offset_moves_the_load_in_its_body_frame() -> None:
    site = ELBOW.site_id(SITE)
    m = perturbed_mujoco(ELBOW, ModelChange(site_offset_m={SITE: (0.0, -0.01, 0.0)}))
    np.testing.assert_allclose(m.site_pos[site] - ELBOW.mj_model.site_pos[site], [0, -0.01, 0])


def test_the_same_seed_gives_the_same_result_and_an_executor_the_same_bits() -> None:
    one = monte_carlo(ELBOW, Q, LOAD_N, samples=5, seed=3)
    again = monte_carlo(ELBOW, Q, LOAD_N, samples=5, seed=3)
    other = monte_carlo(ELBOW, Q, LOAD_N, samples=5, seed=4)
    np.testing.assert_array_equal(one.forces_N, again.forces_N)
    np.testing.assert_array_equal(one.strength_N, again.strength_N)
    assert not np.array_equal(one.parameters, other.parameters)
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = monte_carlo(ELBOW, Q, LOAD_N, samples=5, seed=3, executor=pool)
    np.testing.assert_array_equal(threaded.forces_N, one.forces_N)
    with ProcessPoolExecutor(max_workers=2) as pool:  # each worker loads the model by its reference
        processes = monte_carlo(ELBOW, Q, LOAD_N, samples=5, seed=3, executor=pool)
    np.testing.assert_array_equal(processes.forces_N, one.forces_N)
    np.testing.assert_array_equal(processes.strength_N, one.strength_N)
    u = scipy.stats.lognorm(s=0.2).cdf(one.parameters[:, 0])  # one sample per stratum
    assert sorted(np.floor(u * 5).astype(int)) == list(range(5))


def test_a_worker_gets_the_model_by_its_reference_not_pickled_whole() -> None:
    """The study sent with every task carries the model's reference where it has one (a worker
    loads it once, checked by its fingerprint); a model made in memory travels whole."""
    import pickle  # noqa: PLC0415

    from limbsim.model.reference import model_fingerprint  # noqa: PLC0415
    from limbsim.sharing import Bounds, Objective  # noqa: PLC0415
    from limbsim.studies.uncertainty.models import model_study  # noqa: PLC0415

    def study_of(model):
        study, _, _ = model_study(model, None, samples=2, seed=0, objective=Objective.parse("F02"),
                                  bounds=Bounds.PHYSIOLOGICAL, load_site=SITE,
                                  load_direction=(0.0, 0.0, -1.0), load_N=LOAD_N)
        return study

    study = study_of(ELBOW)
    sent = pickle.dumps(study)
    whole = pickle.dumps(ELBOW)
    assert study.reference is not None and len(sent) < len(whole) / 20, (len(sent), len(whole))
    again = pickle.loads(sent)
    assert model_fingerprint(again.model) == model_fingerprint(ELBOW)
    assert again.parameter_names == study.parameter_names and again.balanced == study.balanced
    in_memory = limbsim.load_model(ELBOW.mj_model)  # no file a worker could load
    study = study_of(in_memory)
    assert study.reference is None and len(pickle.dumps(study)) > len(whole) / 2


def test_myoarm_small_run_works_and_repeats_by_seed() -> None:
    arm = limbsim.load_model("myoarm")
    postures = [{"elbow_flexion_r": 1.2, "shoulder_elv_r": 0.4}, {"elbow_flexion_r": 0.6}]
    dists = ModelDistributions(optimal_length_scale=None, bodies=("humerus_r", "ulna_r"))
    one = monte_carlo(arm, postures, 10.0, samples=2, seed=11, distributions=dists)
    again = monte_carlo(arm, postures, 10.0, samples=2, seed=11, distributions=dists)
    assert one.forces_N.shape == (2, 2, len(arm.muscles))
    assert one.postures_rad.shape == (2, len(arm.coordinate_names))
    assert np.all(one.held) and np.all(np.isfinite(one.strength_N)) and np.all(one.strength_N > 10.0)
    np.testing.assert_array_equal(one.forces_N, again.forces_N)
    np.testing.assert_array_equal(one.strength_N, again.strength_N)
    assert "mass_scale[ulna_r]" in one.parameter_names
    assert one.to_xarray()["posture_rad"].coords["joint"].values.tolist() == list(arm.coordinate_names)


def test_what_a_mujoco_model_does_not_have_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="moment-arm scale.*not parameters of a MuJoCo model"):
        monte_carlo(ELBOW, Q, LOAD_N, samples=2, distributions=ParameterDistributions())
    with pytest.raises(ValueError, match="ModelDistributions are for a MuJoCo model"):
        monte_carlo(limbsim.load_model(), np.radians([[0, 90, 0]]), 10.0, samples=2,
                    distributions=FIXED)
    with pytest.raises(ValueError, match="allows negative values"):
        ModelDistributions(mass_scale=scipy.stats.norm(1.0, 0.1))
    with pytest.raises(ValueError, match="Unknown body 'nobody'"):
        monte_carlo(ELBOW, Q, LOAD_N, samples=2, distributions=ModelDistributions(bodies=("nobody",)))
    with pytest.raises(ValueError, match=r"shape \(N, 1\)"):
        monte_carlo(ELBOW, np.zeros((2, 3)), LOAD_N, samples=2)
    with pytest.raises(ValueError, match="Posture 1: .*outside the range"):
        monte_carlo(ELBOW, [[0.5], [9.0]], LOAD_N, samples=2)
    with pytest.raises(ValueError, match="balanced= to limbsim.load_model"):
        monte_carlo(ELBOW, Q, LOAD_N, samples=2, balanced=["r_elbow_flex"])
