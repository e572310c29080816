"""map_bands of a capability map: per held cell, the Monte Carlo bands of its force polytope."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("xarray")

from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.studies.uncertainty import study as u  # noqa: E402
from limbsim.studies.uncertainty import distributions as ud  # noqa: E402

VALUES = ("polytope_volume", "isotropic_force_N", "weakest_force_N")
NONE = {k: None for k in ("fmax_scale", "optimal_fibre_length_scale", "moment_arm_scale",
                          "segment_mass_scale", "com_offset", "load_offset_m")}


@pytest.fixture(scope="module")
def cap_map():
    m = maps.capability_map(0.15, workers=1)  # a coarse paper-arm map
    assert (m["status"].values == 0).sum() >= 5
    return m


@pytest.fixture(scope="module")
def bands(cap_map):
    return u.map_bands(cap_map, samples=6, seed=3)


def paper_arm(cap_map):
    """The model the map was made of (its settings' variant and centre of mass)."""
    import limbsim
    from limbsim.studies.maps.study import settings_of

    settings = settings_of(cap_map)
    return limbsim.load_model(settings.variant, centre_of_mass=settings.centre_of_mass)


def held(cap_map):
    return cap_map["status"].values == 0


def test_zero_spread_every_quantile_is_the_maps_value(cap_map):
    b = u.map_bands(cap_map, samples=2, seed=0, distributions=u.ParameterDistributions(**NONE))
    h = held(cap_map)
    for name in VALUES:
        got = b[f"{name}_band"].values[:, h]
        want = np.broadcast_to(cap_map[name].values[h], got.shape)
        np.testing.assert_allclose(got, want, rtol=1e-9, err_msg=name)
        assert np.isnan(b[f"{name}_band"].values[:, ~h]).all()
    np.testing.assert_array_equal(b["held_fraction"].values[h], 1.0)


def test_spread_bands_are_ordered_and_the_median_is_near_the_map(cap_map, bands):
    h = held(cap_map)
    assert list(bands["quantile"].values) == [0.05, 0.5, 0.95]
    for name in VALUES:
        band = bands[f"{name}_band"].values[:, h]
        ok = np.isfinite(band).all(axis=0)
        assert ok.sum() >= h.sum() // 2, name
        lo, mid, hi = band[:, ok]
        assert np.all(lo <= mid) and np.all(mid <= hi), name
        assert np.any(hi > lo), f"{name}: no spread at all"
        nominal = cap_map[name].values[h][ok]
        # near: within the 5-95 % spread (widened by half of it) of the nominal value
        width = hi - lo
        assert np.median(np.abs(mid - nominal) / np.abs(nominal)) < 0.5, name
        assert np.mean(np.abs(mid - nominal) <= width + 1e-12 * np.abs(nominal)) >= 0.5, name


def test_a_samples_value_is_force_polytope_of_its_perturbed_model(cap_map, bands):
    import limbsim
    from limbsim.capability import force_polytope
    from limbsim.statics.mechanics import PointLoad
    from limbsim.statics.engine import compute_statics

    model = paper_arm(cap_map)
    h = held(cap_map)
    cells = np.argwhere(h)
    names = list(bands["parameter"].values)
    for s in (0, 4):
        values = ud.SampleValues.from_named(model.n_muscles, names,
                                           bands["parameters"].values[s], model.muscle_names)
        sample, _ = ud.perturbed_model(model, values, load_site="hand_end")
        solver = limbsim.PostureSolver(sample, bounds="paper", balanced=("elbow", "wrist"))
        for cell in (cells[0], cells[len(cells) // 2], cells[-1]):
            i, j = cell
            q = np.array([cap_map[n].values[i, j] for n in ("shoulder_rad", "elbow_rad",
                                                             "wrist_rad")])
            st = compute_statics(sample, q)
            rows = [list(st.joint_names).index(n) for n in ("elbow", "wrist")]
            jac = np.array([compute_statics(sample, q, [PointLoad("hand_end", tuple(e))])
                            .load_torque_Nm for e in np.eye(3)]).T[rows]
            hill = solver.solve(q, []).hill
            lower, upper = solver.problem.formulation.force_bounds(hill.active_force_N,
                                                                   hill.passive_force_N)
            p = force_polytope(np.asarray(st.moment_arms_m)[rows] * values.moment_arm_scale,
                               lower, upper, np.asarray(st.required_torque_Nm)[rows], jac)
            got = {n: float(bands[f"{n}_samples"].values[s, i, j]) for n in VALUES}
            np.testing.assert_allclose(got["polytope_volume"], p.volume, rtol=1e-9)
            np.testing.assert_allclose(got["isotropic_force_N"], p.isotropic_force_N, rtol=1e-9)
            np.testing.assert_allclose(got["weakest_force_N"],
                                       p.largest_force_N(p.weakest_direction), rtol=1e-9)


def test_parameters_are_drawn_as_monte_carlo_draws_them(cap_map, bands):
    h = held(cap_map)
    q = np.array([[cap_map[n].values[h][0] for n in ("shoulder_rad", "elbow_rad", "wrist_rad")]])
    mc = u.monte_carlo(paper_arm(cap_map), q, 0.0, samples=6, seed=3)
    np.testing.assert_array_equal(bands["parameters"].values, mc.parameters)
    assert list(bands["parameter"].values) == list(mc.parameter_names)


def test_same_seed_same_bands(cap_map, bands):
    again = u.map_bands(cap_map, samples=6, seed=3)
    for name in VALUES:
        np.testing.assert_array_equal(again[f"{name}_band"].values, bands[f"{name}_band"].values)
    other = u.map_bands(cap_map, samples=6, seed=4)
    assert not np.array_equal(other["parameters"].values, bands["parameters"].values)


def test_a_strength_map_is_still_refused():
    m = maps.strength_map(0.3, workers=1)
    with pytest.raises(ValueError, match="strength map"):
        u.map_bands(m, samples=2)


def test_bad_samples_are_refused(cap_map):
    with pytest.raises(ValueError, match="samples must be an integer >= 2"):
        u.map_bands(cap_map, samples=1)


def test_the_paper_arms_map_refuses_other_distributions_by_name(cap_map):
    from limbsim.studies.uncertainty.models import ModelDistributions

    with pytest.raises(ValueError, match="ModelDistributions are for a MuJoCo model"):
        u.map_bands(cap_map, samples=2, distributions=ModelDistributions())
    with pytest.raises(ValueError, match="got dict; the paper arm draws from .*ParameterDistributions"):
        u.map_bands(cap_map, samples=2, distributions={"fmax_scale": None})


@pytest.fixture(scope="module")
def myo_map():
    import limbsim

    try:
        limbsim.load_model("myoarm")
    except Exception:  # noqa: BLE001  (the myo extra is optional)
        pytest.skip("myoArm needs the myo extra: pip install -e '.[myo]'")
    m = maps.capability_map(0.1, model="myoarm", x_m=(0.1, 0.1), z_m=(1.2, 1.2), workers=1)
    assert held(m).any()
    return m


def test_another_models_capability_map_with_zero_spread_is_its_own_values(myo_map):
    from limbsim.studies.uncertainty.models import ModelDistributions

    m = myo_map
    h = held(m)
    zero = ModelDistributions(fmax_scale=None, optimal_length_scale=None, mass_scale=None,
                              site_offset_m=None)
    b = u.map_bands(m, samples=2, seed=0, distributions=zero)
    for name in VALUES:
        got = b[f"{name}_band"].values[:, h]
        np.testing.assert_allclose(got, np.broadcast_to(m[name].values[h], got.shape),
                                   rtol=1e-9, err_msg=name)
    with pytest.raises(ValueError, match="ModelDistributions"):
        u.map_bands(m, samples=2, distributions=u.ParameterDistributions())


def test_a_samples_value_is_force_polytope_of_its_changed_mujoco_model(myo_map):
    """One sample of a myoArm map, one cell: the force polytope of the model with that sample's
    parameters (a ModelChange on a copy), made here from the public pieces."""
    import limbsim
    from limbsim.capability import force_polytope
    from limbsim.model.parameters import perturbed_mujoco, rebuilt
    from limbsim.statics.engine import StaticsEngine
    from limbsim.statics.general import SiteLoad
    from limbsim.studies.maps.cells import posture_variable
    from limbsim.studies.maps.study import settings_of
    from limbsim.studies.uncertainty.models import change_from_named

    m = myo_map
    b = u.map_bands(m, samples=3, seed=5)  # the default distributions: every sample differs
    settings = settings_of(m)
    model = limbsim.load_model(settings.model, balanced=settings.balanced)
    i, j = np.argwhere(held(m))[0]
    posture = {**dict(settings.posture),
               **{c: float(m[posture_variable(model, c)].values[i, j]) for c in settings.coordinates}}
    finite = [k for k in range(3) if np.isfinite(b["isotropic_force_N_samples"].values[k, i, j])]
    assert finite, "no sample has a finite isotropic force in the cell"
    s = finite[-1]  # a sample whose values are all numbers
    row = b["parameters"].values[s]
    sample = rebuilt(model, perturbed_mujoco(model, change_from_named(list(b["parameter"].values),
                                                                       row)))
    engine = StaticsEngine(sample)
    st = engine.compute(posture, [])
    rows = [list(st.joint_names).index(n) for n in sample.balanced]
    jac = np.array([engine.compute(posture, [SiteLoad(settings.site, tuple(e))]).load_torque_Nm
                    for e in np.eye(3)]).T[rows]
    assert settings.bounds == "physiological"
    passive, active = st.curves.passive_force_N, st.curves.active_force_N
    p = force_polytope(np.asarray(st.moment_arms_m)[rows], passive, passive + active,
                       np.asarray(st.required_torque_Nm)[rows], jac)
    got = {n: float(b[f"{n}_samples"].values[s, i, j]) for n in VALUES}
    np.testing.assert_allclose(got["polytope_volume"], p.volume, rtol=1e-9)
    np.testing.assert_allclose(got["isotropic_force_N"], p.isotropic_force_N, rtol=1e-9)
    assert np.isfinite(list(got.values())).all()
    np.testing.assert_allclose(got["weakest_force_N"], p.largest_force_N(p.weakest_direction),
                               rtol=1e-9)
    nominal = float(m["polytope_volume"].values[i, j])
    assert not np.isclose(got["polytope_volume"], nominal, rtol=1e-6), "the sample changed nothing"


def test_an_executor_gives_the_same_bands(cap_map, bands):
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as ex:
        got = u.map_bands(cap_map, samples=6, seed=3, executor=ex)
    for name in VALUES:
        np.testing.assert_array_equal(got[f"{name}_samples"].values,
                                      bands[f"{name}_samples"].values)
