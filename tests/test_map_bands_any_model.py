"""Map bands of any model and of every loaded kind (issue 23 item 4).

:func:`limbsim.studies.uncertainty.study.map_bands` solves each held cell of an effort, endurance or
joint-load map again under sampled parameters. With no parameter varied every sample is the
nominal model, so the bands must collapse onto the map's own cells; an endurance map holds the
same load in the same postures as the effort map of the same settings, so its bands must be
the effort map's.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

import limbsim  # noqa: E402
from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.studies.uncertainty.study import ParameterDistributions, map_bands  # noqa: E402
from limbsim.studies.uncertainty.models import ModelDistributions  # noqa: E402

try:
    limbsim.load_model("myoarm")
    HAVE_MYOARM = True
except Exception:  # noqa: BLE001  (the myo extra is optional)
    HAVE_MYOARM = False

STEP = 0.3  # a coarse myoArm grid around the shoulder: 5 x 3 cells, some out of reach
X_M, Z_M = (-0.3, 0.9), (1.0, 1.6)
LOAD = 10.0
# the map's PostureSolver (fast backend) and monte_carlo's FastSharing solve the same problem
# at the same posture, by the same dual Newton: they agree to the solver's tolerance
RTOL = 1e-6


@pytest.fixture(scope="module")
def myo_effort():
    if not HAVE_MYOARM:
        pytest.skip("myoArm needs the myo extra: pip install -e '.[myo]'")
    return maps.effort_map(LOAD, STEP, model="myoarm", x_m=X_M, z_m=Z_M, workers=1)


def test_zero_spread_bands_of_a_myoarm_effort_map_are_its_cells(myo_effort) -> None:
    none = ModelDistributions(fmax_scale=None, optimal_length_scale=None, mass_scale=None,
                              site_offset_m=None)
    bands = map_bands(myo_effort, samples=2, seed=0, distributions=none)
    held = myo_effort["status"].values == 0
    assert held.sum() == bands.attrs["cells"] >= 2
    assert bands.sizes["muscle"] == myo_effort.sizes["muscle"] == 63
    for q in range(bands.sizes["quantile"]):
        np.testing.assert_allclose(bands["objective_value_band"].values[q][held],
                                   myo_effort["objective_value"].values[held], rtol=RTOL)
        np.testing.assert_allclose(bands["force_N_band"].values[q][held],
                                   myo_effort["force_N"].values[held], rtol=RTOL, atol=1e-6)
        np.testing.assert_allclose(bands["max_activation_band"].values[q][held],
                                   myo_effort["max_activation"].values[held], rtol=RTOL)
    np.testing.assert_array_equal(bands["held_fraction"].values[held], 1.0)
    assert np.isnan(bands["objective_value_band"].values[:, ~held]).all()


def test_a_myoarm_map_samples_its_own_distributions_by_default(myo_effort) -> None:
    bands = map_bands(myo_effort, samples=4, seed=1)
    held = myo_effort["status"].values == 0
    lo, hi = bands["objective_value_band"].values[0], bands["objective_value_band"].values[-1]
    assert np.all(hi[held] > lo[held])  # Fmax, L0, masses and the load site vary


def test_a_myoarm_map_refuses_the_paper_arms_distributions(myo_effort) -> None:
    with pytest.raises(ValueError, match="ModelDistributions"):
        map_bands(myo_effort, samples=2, distributions=ParameterDistributions())


def test_a_myoarm_map_without_its_posture_variable_is_named(myo_effort) -> None:
    moved = myo_effort.attrs["moved_coordinates"].split()[0]
    with pytest.raises(ValueError, match=f"{moved}_rad"):
        map_bands(myo_effort.drop_vars(f"{moved}_rad"), samples=2)
    broken = myo_effort.copy(deep=True)
    held = broken["status"].values == 0
    values = broken[f"{moved}_rad"].values
    values[np.argwhere(held)[0][0], np.argwhere(held)[0][1]] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        map_bands(broken, samples=2)


@pytest.fixture(scope="module")
def paper_effort():
    with ThreadPoolExecutor(max_workers=1) as ex:
        return maps.effort_map(19.6, 0.2, executor=ex)


@pytest.mark.parametrize("kind", ["endurance_map", "joint_load_map"])
def test_a_loaded_map_has_the_bands_of_the_effort_map_of_its_settings(paper_effort, kind) -> None:
    with ThreadPoolExecutor(max_workers=1) as ex:
        other = getattr(maps, kind)(19.6, 0.2, executor=ex)
    held = paper_effort["status"].values == 0
    np.testing.assert_array_equal(other["status"].values == 0, held)
    for q in ("shoulder_rad", "elbow_rad", "wrist_rad"):  # the same chosen postures
        np.testing.assert_array_equal(other[q].values[held], paper_effort[q].values[held])
    a = map_bands(paper_effort, samples=4, seed=2)
    b = map_bands(other, samples=4, seed=2)
    assert a.attrs["cells"] == b.attrs["cells"] >= 3
    for name in ("strength_N_band", "objective_value_band", "max_activation_band",
                 "force_N_band", "held_fraction"):
        np.testing.assert_array_equal(b[name].values, a[name].values, err_msg=name)


def test_a_strength_map_is_refused_naming_its_kind() -> None:
    with ThreadPoolExecutor(max_workers=1) as ex:
        strength = maps.strength_map(0.3, executor=ex)
    with pytest.raises(ValueError, match="got a strength map"):
        map_bands(strength, samples=4)
