"""The plot of Table 4 (``out/table4.png``): normalised biceps activation against the load.

The measured EMG and the paper's model curves beside limbsim's curves. What the plot shows is
decided from the data:

- a curve is drawn, and listed in the legend, only where it has at least two points with values
  (a curve normalised by a load its solver returned no forces for has none: the caption below
  the axes says so and why, in the ``notes`` given: :func:`limbsim.models.paper_arm.reproduce_cells.table4_plot_notes`);
- curves whose values differ by less than ``COINCIDE_TOL`` at every load they share
  (:func:`coinciding_groups`) are said to coincide in the legend, and their markers alternate
  along the common line so that each stays visible;
- the notes go in a caption under the axes, never over the plot.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
from limbsim.models.paper_arm import paper

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["COINCIDE_TOL", "Table4Curve", "coinciding_groups", "plot_table4", "table4_figure"]

COINCIDE_TOL = 0.005  # normalised activation: closer than this everywhere, two lines are one on
# the plot (about two pixels of its 0-1 axis at 120 dpi)
FIGURE_WIDTH_IN = 9.6  # the axes and, right of them, the legend
CAPTION_CHARS = 150  # the caption is wrapped at this many characters (7.5 pt over the width)
CAPTION_LINE_IN = 0.135  # height of one caption line, inches
OBJECTIVE_STYLE = {"F01": ("C0", "o"), "F02": ("C1", "s"), "F03": ("C2", "^")}
OTHER_STYLE = ("C3", "D")


@dataclass(frozen=True)
class Table4Curve:
    """Normalised biceps activations over the Table 4 loads for one objective and solver.

    Attributes:
        label: e.g. ``"F02"`` or ``"F03 (SLSQP, ftol 1e-6)"``.
        loads_kg: (10,) the hung masses.
        activations: (10,) Eq. 13 activations of the biceps long head.
        normalized: (10,) activations divided by the 5 kg one (Eq. 14).
        statuses: (10,) solver status names.
        above_optimum_pct: (10,) for the SLSQP curve, how far its objective lies above the
            converged F03's at each load [% of it] (NaN where either returned no forces); None
            for the cvxpy curves.
    """

    label: str
    loads_kg: np.ndarray
    activations: np.ndarray
    normalized: np.ndarray
    statuses: tuple[str, ...]
    above_optimum_pct: np.ndarray | None = None


def coinciding_groups(curves: Mapping[str, Sequence[float]], tol: float = COINCIDE_TOL
                      ) -> list[list[str]]:
    """Groups (of two or more) of the named curves that coincide: every pair in a group shares at
    least two finite points and differs by less than ``tol`` at each shared point, or is linked
    to the group by such pairs. In the order the curves are given."""
    names = list(curves)
    values = {n: np.asarray(curves[n], dtype=float) for n in names}
    parent = {n: n for n in names}

    def root(n: str) -> str:
        while parent[n] != n:
            n = parent[n]
        return n

    for i, a in enumerate(names):
        for b in names[i + 1:]:
            both = np.isfinite(values[a]) & np.isfinite(values[b])
            if both.sum() >= 2 and float(np.max(np.abs(values[a][both] - values[b][both]))) < tol:
                parent[root(b)] = root(a)
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(root(n), []).append(n)
    return [g for g in groups.values() if len(g) > 1]


def _largest_difference(curves: Mapping[str, np.ndarray], group: Sequence[str]) -> float:
    stacked = np.array([curves[n] for n in group], dtype=float)
    return float(np.nanmax(np.nanmax(stacked, axis=0) - np.nanmin(stacked, axis=0)))


def _apart(difference: float) -> str:
    return "identical" if difference == 0.0 else f"at most {difference:.2g} apart"


def _and_list(items: Sequence[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def table4_figure(curves: Sequence[Table4Curve], *, notes: Sequence[str] = (),
                  decimals: int = 6) -> Figure:
    """The Table 4 figure of limbsim's ``curves`` (anatomical routing) beside the paper's.

    Args:
        curves: limbsim's curves (:func:`limbsim.models.paper_arm.reproduce_cases.table4`).
        notes: the caption's notes on them
            (:func:`limbsim.models.paper_arm.reproduce_cells.table4_plot_notes`).
        decimals: values are rounded to this many decimals as in the CSV (SLSQP's last digits
            change with the BLAS threads, and so would the anti-aliased pixels).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    loads = np.array([r.load_kg for r in paper.TABLE_4])
    paper_curves = {f"paper model {o}": np.array([r.model(o) for r in paper.TABLE_4])
                    for o in OBJECTIVE_STYLE}
    ours = {f"limbsim {c.label}": np.round(np.asarray(c.normalized, dtype=float), decimals)
            for c in curves}
    loads_of = {f"limbsim {c.label}": np.asarray(c.loads_kg, dtype=float) for c in curves}
    drawn = {n: v for n, v in ours.items() if np.isfinite(v).sum() >= 2}

    notes = list(notes)
    for c in curves:  # a curve without a line that no note explains yet
        name = f"limbsim {c.label}"
        if name not in drawn and not any(n.startswith(f"{name}:") for n in notes):
            notes.append(f"{name}: not drawn, fewer than two of its loads have a value.")
    caption_lines = []
    for note in notes:
        caption_lines += textwrap.wrap(" ".join(note.split()), CAPTION_CHARS)
    caption_in = CAPTION_LINE_IN * (len(caption_lines) + 1) if caption_lines else 0.0

    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 5.0 + caption_in), dpi=120, layout="constrained")
    if caption_lines:
        grid = fig.add_gridspec(2, 1, height_ratios=[5.0, caption_in])
        ax = fig.add_subplot(grid[0])
        caption = fig.add_subplot(grid[1])
        caption.axis("off")
        text = caption.text(0.0, 1.0, "\n".join(caption_lines), transform=caption.transAxes,
                            ha="left", va="top", fontsize=7.5, color="C3")
        text.set_in_layout(False)  # its rows are reserved; wrapped to the figure's width
    else:
        ax = fig.add_subplot()
    ax.plot(loads, [r.measured_emg for r in paper.TABLE_4], "ko", label="measured EMG (paper)")

    handles: list[Line2D] = []
    groups = coinciding_groups(paper_curves)
    for name, values in paper_curves.items():
        colour = OBJECTIVE_STYLE[name.split()[-1]][0]
        ax.plot(loads, values, "--", color=colour, alpha=0.6, label=name)
    for group in groups:
        handles.append(Line2D([], [], linestyle="none", label=(
            f"paper {_and_list([n.split()[-1] for n in group])} coincide "
            f"({_apart(_largest_difference(paper_curves, group))})")))

    groups = coinciding_groups(drawn)
    place = {n: (i, len(g)) for g in groups for i, n in enumerate(g)}
    for name, values in drawn.items():
        objective = name.removeprefix("limbsim ")
        colour, marker = OBJECTIVE_STYLE.get(objective, OTHER_STYLE)
        i, n = place.get(name, (0, 1))
        ax.plot(loads_of[name], values, "-" if objective in OBJECTIVE_STYLE else ":",
                color=colour, lw=1.6, marker=marker, ms=5, markevery=(i, n), label=name)
        for k in np.flatnonzero(~np.isfinite(values)):  # where the line breaks
            ax.axvline(loads_of[name][k], color=colour, lw=0.8, alpha=0.35)
    for group in groups:
        handles.append(Line2D([], [], linestyle="none", label=(
            f"limbsim {_and_list([n.removeprefix('limbsim ') for n in group])} coincide\n"
            f"({_apart(_largest_difference(drawn, group))}; their markers alternate)")))

    ax.set_xlabel("load hung at the hand's centre of gravity [kg]")
    ax.set_ylabel("biceps activation / activation at 5 kg [-]")
    ax.set_title("Table 4: normalised biceps activation, elbow at 90°")
    ax.grid(True, alpha=0.3)
    shown, labels = ax.get_legend_handles_labels()
    fig.legend(shown + handles, labels + [h.get_label() for h in handles], fontsize=8,
               loc="outside right upper", handlelength=2.5, frameon=False)
    finite = np.concatenate([v[np.isfinite(v)] for v in [*paper_curves.values(),
                                                          *drawn.values()]])
    low = min(float(finite.min()), min(r.measured_emg for r in paper.TABLE_4))
    ax.set_ylim(math.floor(10 * low - 0.5) / 10, 1.05)
    return fig


def plot_table4(path: Path, curves: Sequence[Table4Curve], *, notes: Sequence[str] = (),
                decimals: int = 6) -> None:
    """Write :func:`table4_figure` to ``path`` as PNG, complete or not at all."""
    import matplotlib.pyplot as plt

    from limbsim.render.files import _atomic_output  # lazy: limbsim.render needs OpenGL

    fig = table4_figure(curves, notes=notes, decimals=decimals)
    try:
        with _atomic_output(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
