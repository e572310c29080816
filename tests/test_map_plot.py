"""Tests of the maps' heat maps (limbsim.studies.maps.plot): contour labels do not pile up where the lines
crowd (a strength map's ridge), and the colour bar has a tick at each end of its scale.

The maps are the README's (renders/strength_map.png, renders/effort_map.png): 0.02 m cells,
19.6 N along -Z at the hand's end, where the strength map's ridge crowds its contour lines.
"""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.contour import ContourSet  # noqa: E402
from matplotlib.textpath import TextPath  # noqa: E402

from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.studies.maps.plot import map_figure  # noqa: E402

STEP_M = 0.02
LOAD_N = 19.6
TICK_RTOL = 1e-9  # a tick at the end of the scale is at the end (the same float, printed)


@pytest.fixture(scope="module")
def strength():
    with ThreadPoolExecutor(max_workers=1) as one:
        return maps.strength_map(STEP_M, executor=one)


@pytest.fixture(scope="module")
def effort():
    with ThreadPoolExecutor(max_workers=1) as one:
        return maps.effort_map(LOAD_N, STEP_M, executor=one)


@pytest.fixture(params=["strength", "effort"])
def figure(request, strength, effort):
    ds = strength if request.param == "strength" else effort
    fig = map_figure(ds, highlight=LOAD_N if request.param == "strength" else None)
    fig.canvas.draw()
    yield request.param, fig
    plt.close(fig)


def _map_axes(fig):
    return next(ax for ax in fig.axes if ax.images and ax.get_label() != "<colorbar>")


def _contours(ax) -> ContourSet:
    sets = [c for c in ax.get_children() if isinstance(c, ContourSet) and c.labelTexts]
    assert len(sets) == 1, sets
    return sets[0]


def test_contour_labels_do_not_crowd(figure):
    """No other level's line passes within half a label's length of its centre (so the text
    crosses no other line), and no two labels come closer than half their lengths added."""
    name, fig = figure
    ax = _map_axes(fig)
    cs = _contours(ax)
    labels = cs.labelTexts
    assert len(labels) >= 3, f"{name}: only {len(labels)} contour labels"
    to_px = ax.transData
    px_per_pt = fig.dpi / 72.0
    centres, halves, levels = [], [], []
    for text in labels:
        centres.append(to_px.transform(text.get_position()))
        path = TextPath((0, 0), text.get_text(), size=text.get_fontsize())
        halves.append(0.5 * path.get_extents().width * px_per_pt)
        levels.append(float(text.get_text()))
    lines = [to_px.transform(p.vertices) for p in cs.get_paths()]
    for i, (centre, half) in enumerate(zip(centres, halves)):
        own = int(np.argmin([abs(level - levels[i]) for level in cs.levels]))
        for j, vertices in enumerate(lines):
            if j == own or len(vertices) == 0:
                continue
            nearest = float(np.min(np.linalg.norm(vertices - centre, axis=1)))
            assert nearest > half, (f"{name}: label {labels[i].get_text()!r} has the "
                                    f"{cs.levels[j]:.3g} line {nearest:.1f} px from its centre "
                                    f"(half its length: {half:.1f} px)")
        for k in range(i):
            apart = float(np.linalg.norm(centres[k] - centre))
            assert apart > half + halves[k], (f"{name}: labels {labels[k].get_text()!r} and "
                                              f"{labels[i].get_text()!r} {apart:.1f} px apart")


def test_the_colour_bar_has_a_tick_at_each_end_of_its_scale(figure):
    name, fig = figure
    ax = _map_axes(fig)
    norm = ax.images[0].norm
    bar = next(a for a in fig.axes if a.get_label() == "<colorbar>")
    ticks = np.asarray(bar.get_yticks(), dtype=float)
    labels = {round(float(t.get_position()[1]), 12): t.get_text()
              for t in bar.get_yticklabels() if t.get_text()}
    for end in (norm.vmin, norm.vmax):
        assert np.any(np.isclose(ticks, end, rtol=TICK_RTOL)), (name, end, ticks)
        text = [v for k, v in labels.items() if np.isclose(k, end, rtol=TICK_RTOL)]
        assert text and float(text[0]) == pytest.approx(end, rel=5e-3), (name, end, labels)


def test_an_extended_scale_says_where_the_cells_end(figure, strength, effort):
    name, fig = figure
    ds = strength if name == "strength" else effort
    values = np.asarray(ds[{"strength": "strength_N", "effort": "max_activation"}[name]].values)
    values = values[np.isfinite(values)]
    norm = _map_axes(fig).images[0].norm
    assert values.min() < norm.vmin or values.max() > norm.vmax  # these maps' scales are clipped
    label = next(a for a in fig.axes if a.get_label() == "<colorbar>").get_ylabel()
    written = [float(v) for v in re.findall(r"\d+(?:\.\d+)?(?:e[+-]?\d+)?", label)]
    for extreme in (values.min(), values.max()):
        assert any(v == pytest.approx(extreme, rel=5e-3) for v in written), (name, extreme, label)


def test_a_long_title_is_wrapped_inside_the_figure():
    """myoArm balances seven coordinates: its title line naming them is wrapped, not cut off at
    the figure's edges (the README's myoArm capability map was cut at both ends)."""
    pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install -e \".[myo]\"")
    arm = maps.strength_map(0.3, model="myoarm", x_m=(-0.3, 0.3), z_m=(1.0, 1.6), workers=1)
    assert len(arm.attrs["balanced_joints"].split()) == 7
    fig = map_figure(arm)
    try:
        fig.canvas.draw()
        title = _map_axes(fig).title
        box, page = title.get_window_extent(), fig.bbox
        assert page.x0 <= box.x0 and box.x1 <= page.x1, (box, page, title.get_text())
        for name in arm.attrs["balanced_joints"].split():
            assert name in title.get_text()
    finally:
        plt.close(fig)
