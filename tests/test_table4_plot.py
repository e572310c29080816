"""Tests of the Table 4 plot (``out/table4.png``, limbsim.models.paper_arm.table4_plot): no note over the
plot, no legend entry for a line that is not drawn, and coinciding lines said to coincide, all
decided from the curves' data. The figure is caught at ``savefig`` through the entry
``reproduce`` uses (``reproduce._plot_table4``)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.figure  # noqa: E402
import matplotlib.pyplot  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from limbsim.models.paper_arm import reproduce  # noqa: E402
from limbsim.models.paper_arm.table4_plot import Table4Curve  # noqa: E402
from limbsim.models.paper_arm.table4_plot import COINCIDE_TOL, coinciding_groups  # noqa: E402

LOADS = np.arange(1, 11) * 0.5  # kg, as Table 4
SLSQP = "F03 (SLSQP, ftol 1e-6)"


def _curve(label: str, normalized, statuses=None) -> Table4Curve:
    normalized = np.asarray(normalized, dtype=float)
    statuses = statuses or tuple("OPTIMAL" if np.isfinite(v) else "ITERATION_LIMIT"
                                 for v in normalized)
    return Table4Curve(label, LOADS, normalized * 0.2, normalized, tuple(statuses))


def _figure(curves, monkeypatch, tmp_path) -> matplotlib.figure.Figure:
    caught = []

    def catch(self, path, **kwargs):
        caught.append(self)
        with open(path, "wb") as f:
            f.write(b"\x89PNG\r\n\x1a\n")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", catch)
    monkeypatch.setattr(matplotlib.pyplot, "close", lambda fig=None: None)
    reproduce._plot_table4(tmp_path / "table4.png", {"anatomical": curves})
    assert len(caught) == 1
    fig = caught[0]
    fig.canvas.draw()
    return fig


def _legend_texts(fig) -> list[str]:
    legends = fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    return [t.get_text() for legend in legends for t in legend.get_texts()]


def _plot_axes(fig):
    return next(ax for ax in fig.axes if ax.get_title().startswith("Table 4"))


def _texts(fig) -> list[Text]:
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


def _limbsim_as_reproduced() -> list[Table4Curve]:
    """The shape of limbsim's curves: F01-F03 affine and within 1e-3 of each other, SLSQP with
    no solution at 3.0-5.0 kg, so with no normalised value at all (normalised by 5.0 kg)."""
    line = np.linspace(0.272, 1.0, 10)
    slsqp = Table4Curve(SLSQP, LOADS, np.r_[line[:5] * 0.2, [np.nan] * 5], np.full(10, np.nan),
                        ("INACCURATE",) * 5 + ("ITERATION_LIMIT",) * 5,
                        np.r_[np.linspace(24.4, 87.8, 5), [np.nan] * 5])
    return [_curve("F01", line), _curve("F02", line - 4e-4), _curve("F03", line + 1e-3), slsqp]


def test_a_curve_without_values_is_not_in_the_legend_and_the_caption_says_why(monkeypatch,
                                                                              tmp_path):
    fig = _figure(_limbsim_as_reproduced(), monkeypatch, tmp_path)
    legend = _legend_texts(fig)
    assert legend and not any("SLSQP" in t for t in legend), legend
    notes = [t.get_text() for t in _texts(fig) if "SLSQP" in t.get_text()]
    assert notes, "no caption names the SLSQP curve"
    assert any("5.0 kg" in t and "no line" in t for t in notes), notes
    assert not any("SLSQP" in str(line.get_label()) for line in _plot_axes(fig).get_lines())


def test_no_note_is_written_over_the_plot(monkeypatch, tmp_path):
    fig = _figure(_limbsim_as_reproduced(), monkeypatch, tmp_path)
    ax = _plot_axes(fig)
    plot_box = ax.get_window_extent()
    renderer = fig.canvas.get_renderer()
    legends = fig.legends + ([ax.get_legend()] if ax.get_legend() else [])
    legend_texts = {t for legend in legends for t in legend.get_texts()}
    edge = set(ax.get_xticklabels()) | set(ax.get_yticklabels()) | {  # at the plot's edge
        ax.title, ax.xaxis.label, ax.yaxis.label}
    inside = [t.get_text() for t in _texts(fig)
              if t not in legend_texts and t not in edge
              and t.get_window_extent(renderer).overlaps(plot_box)]
    assert not inside, f"text over the plot: {inside}"


def test_coinciding_curves_are_said_to_coincide_and_each_stays_visible(monkeypatch, tmp_path):
    fig = _figure(_limbsim_as_reproduced(), monkeypatch, tmp_path)
    legend = _legend_texts(fig)
    said = [t for t in legend if "coincide" in t and "limbsim" in t]
    assert said and all(o in said[0] for o in ("F01", "F02", "F03")), legend
    assert "0.0014" in said[0]  # the largest difference, from the data (1e-3 + 4e-4)
    ax = _plot_axes(fig)
    marked = {}
    for line in ax.get_lines():
        label = str(line.get_label())
        if label.startswith("limbsim F0"):
            marked[label] = line.get_markevery()
    # the markers alternate: each curve marks other loads
    assert len({tuple(v) if isinstance(v, (tuple, list)) else v for v in marked.values()}) == 3


def test_curves_apart_are_not_said_to_coincide_and_a_gap_is_named(monkeypatch, tmp_path):
    line = np.linspace(0.272, 1.0, 10)
    gap = 0.8 * line + 0.2
    gap[4] = np.nan  # 2.5 kg not solved: its line breaks there
    curves = [_curve("F01", line), _curve("F02", line * 0.9 + 0.1),
              _curve("F03", (line - 0.272) ** 2 + 0.272), _curve(SLSQP, gap)]
    fig = _figure(curves, monkeypatch, tmp_path)
    legend = _legend_texts(fig)
    assert not any("coincide" in t and "limbsim" in t for t in legend), legend
    assert f"limbsim {SLSQP}" in legend  # drawn: in the legend
    notes = [t.get_text() for t in _texts(fig) if "SLSQP" in t.get_text()
             and t.get_text() not in legend]
    assert any("2.5 kg" in t and "gap" in t for t in notes), notes


def test_coinciding_groups_follow_the_data():
    a = np.linspace(0.0, 1.0, 5)
    groups = coinciding_groups({"a": a, "b": a + 0.6 * COINCIDE_TOL, "c": a + 1.2 * COINCIDE_TOL,
                                "d": a + 0.5})
    assert groups == [["a", "b", "c"]]  # c joins through b; d is far
    assert coinciding_groups({"a": a, "d": a + 0.5}) == []
    # NaN points do not count; one shared point is not enough to call two lines one
    sparse = np.array([0.0, np.nan, np.nan, np.nan, 1.0])
    assert coinciding_groups({"a": a, "s": sparse}) == [["a", "s"]]
    assert coinciding_groups({"a": a, "one": np.array([0.0, np.nan, np.nan, np.nan, np.nan])}) == []
