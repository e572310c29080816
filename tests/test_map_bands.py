"""Per-cell Monte Carlo bands of an effort map: the map's cells, solved under sampled parameters.

:func:`limbsim.studies.uncertainty.study.map_bands` feeds the postures an effort map chose to
:func:`limbsim.studies.uncertainty.study.monte_carlo` and puts the bands back on the map's grid. The bands
must be exactly those of ``monte_carlo`` on the same postures and settings, NaN outside the
cells the map holds, and the nominal answer (the map's own) must lie inside them.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

import limbsim  # noqa: E402
from limbsim.studies.maps.study import effort_map, strength_map  # noqa: E402
from limbsim.studies.uncertainty.study import map_bands, monte_carlo  # noqa: E402

STEP = 0.15  # a coarse grid: a few dozen held cells
LOAD = 19.6
SAMPLES = 8


@pytest.fixture(scope="module")
def effort():
    with ThreadPoolExecutor(max_workers=1) as ex:
        return effort_map(LOAD, STEP, executor=ex)


def test_bands_are_monte_carlo_on_the_maps_postures(effort) -> None:
    bands = map_bands(effort, samples=SAMPLES, seed=3)
    held = effort["status"].values == 0
    assert held.sum() == bands.attrs["cells"] > 5
    q = np.stack([effort[n].values[held] for n in ("shoulder_rad", "elbow_rad", "wrist_rad")], -1)
    ref = monte_carlo(limbsim.load_model(), q, LOAD, samples=SAMPLES, seed=3).bands()
    np.testing.assert_array_equal(bands["strength_N_band"].values[:, held], ref.strength_N)
    np.testing.assert_array_equal(bands["force_N_band"].values[:, held], ref.forces_N)
    np.testing.assert_array_equal(bands["held_fraction"].values[held], ref.held_fraction)
    assert np.isnan(bands["strength_N_band"].values[:, ~held]).all()
    assert bands["force_N_band"].dims == ("quantile", *effort["status"].dims, "muscle")
    assert bands["strength_N_band"].attrs["units"] == "N"


def test_the_nominal_map_lies_inside_its_bands(effort) -> None:
    bands = map_bands(effort, samples=32, seed=0)
    held = effort["status"].values == 0
    lo, hi = bands["max_activation_band"].values[0], bands["max_activation_band"].values[-1]
    nominal = effort["max_activation"].values
    inside = (nominal[held] >= lo[held] - 1e-12) & (nominal[held] <= hi[held] + 1e-12)
    assert inside.mean() >= 0.8  # a 5-95 % band holds the nominal answer in most cells


def test_a_strength_map_is_refused() -> None:
    with ThreadPoolExecutor(max_workers=1) as ex:
        strength = strength_map(0.3, executor=ex)
    with pytest.raises(ValueError, match="takes an effort map"):
        map_bands(strength, samples=4)
