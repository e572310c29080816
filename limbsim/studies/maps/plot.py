"""Heat maps of a strength or effort map (:mod:`limbsim.studies.maps.study`) with matplotlib.

One figure per map: the variable as a heat map over (x, z) with labelled contour lines, the
shoulder marked, the cells that cannot be reached left white (those that can be reached but not
held hatched grey), and the arm drawn, in the posture the map used, at a few cells (chosen by a
stated rule: the cells of the lowest, median and highest value). Uses the Agg backend, so no
display is needed.

Contour labels are placed where the lines are sparse (:func:`spaced_label_points`): at most
``LABELS_PER_LEVEL`` per level, each where its line lies farthest from the other levels' lines,
and only where no other line and no other label comes within the label's half width (plus
``LABEL_GAP_PX``), so that labels do not pile up where the lines crowd (a strength map's ridge).
The colour bar has ticks at both ends of its scale, and where cells lie beyond the scale (the
extended ends) its label gives the cells' own least and largest values.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np

from limbsim.studies.maps.dataset import PRIMARY_VARIABLE as _DEFAULT_VARIABLE
from limbsim.studies.maps.study import CellStatus, _engine_here, settings_of

__all__ = ["arm_cells", "map_figure", "plot_map", "spaced_label_points"]

CONTOUR_FONT_PT = 7
LABEL_GAP_PX = 4.0  # free space kept between a contour label and other lines or labels
LABELS_PER_LEVEL = 2
SECOND_LABEL_APART_PX = 250.0  # a level's second label at least this far from its first
EDGE_KEEP_PX = 12.0  # labels this far inside the axes
END_TICK_SPACE = 0.06  # a colour bar tick this close to an end (share of the bar) gives way to it
LABEL_WRAP_CHARS = 44  # the colour bar's label is wrapped at this width
TITLE_WRAP_CHARS = 80  # each title line is wrapped at this width (10 pt: about the axes' width)


def arm_cells(ds, variable: str, count: int = 3) -> list[tuple[int, int]]:
    """(iz, ix) of ``count`` cells to draw the arm at: the lowest, median and highest finite
    value of ``variable`` (for ``count`` != 3, evenly spaced ranks)."""
    values = np.asarray(ds[variable].values, dtype=float)
    flat = np.flatnonzero(np.isfinite(values))
    if flat.size == 0 or count <= 0:
        return []
    order = flat[np.argsort(values.ravel()[flat], kind="stable")]
    picks = np.unique(np.round(np.linspace(0, len(order) - 1, count)).astype(int))
    return [tuple(int(v) for v in np.unravel_index(order[p], values.shape)) for p in picks]


def plot_map(ds, path: str | os.PathLike, *, variable: str | None = None,
             contour_levels: int | Sequence[float] = 8, highlight: float | None = None,
             arm_count: int = 3, title: str | None = None, dpi: int = 120) -> Path:
    """Draw ``variable`` of the map ``ds`` (default: strength_N, or max_activation for effort)
    and write the image (format from the extension, e.g. ``.png``); see :func:`map_figure`.

    Raises:
        ValueError: an unknown variable, or one without any finite value.
    """
    import matplotlib.pyplot as plt

    fig = map_figure(ds, variable=variable, contour_levels=contour_levels, highlight=highlight,
                     arm_count=arm_count, title=title, dpi=dpi)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path


def map_figure(ds, *, variable: str | None = None,
               contour_levels: int | Sequence[float] = 8, highlight: float | None = None,
               arm_count: int = 3, title: str | None = None, dpi: int = 120):
    """The matplotlib Figure of :func:`plot_map` (close it with ``plt.close(fig)``).

    The colour scale spans the 1st to 99th percentile of the values (beyond them the colour bar
    is extended and its label gives the cells' own extremes), logarithmic when that spans more
    than a factor of 20; the bar has a tick at each end of the scale.

    Args:
        contour_levels: the number of contour lines or their values.
        highlight: a value drawn as a thick contour and named in the legend (e.g. the load a
            strength map is read against).
        arm_count: how many cells the arm is drawn at.

    Raises:
        ValueError: an unknown variable, or one without any finite value.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.patches import Patch

    kind = ds.attrs.get("kind", "strength")
    variable = variable or _DEFAULT_VARIABLE.get(kind, "strength_N")
    if variable not in ds:
        raise ValueError(f"The map has no variable {variable!r}; it has "
                         f"{', '.join(v for v in ds.data_vars)}.")
    values = np.asarray(ds[variable].values, dtype=float)
    if not np.isfinite(values).any():
        counts = {c.name.lower(): int((ds.status.values == c.value).sum()) for c in CellStatus}
        why = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        miss = np.asarray(ds.miss_m.values, dtype=float) if "miss_m" in ds else np.full(1, np.nan)
        if counts["unreachable"] and np.isfinite(miss).any():
            why += f"; the closest posture missed its cell by {np.nanmin(miss) * 1e3:.3g} mm"
        raise ValueError(f"Variable {variable!r} has no finite value to draw: of the map's "
                         f"{ds.status.size} cells {why}. Choose a grid, plane or posture the "
                         f"site reaches (docs/maps.md).")
    x = np.asarray(ds.x.values)
    z = np.asarray(ds.z.values)
    units = ds[variable].attrs.get("units", "")
    label = textwrap.fill(f"{ds[variable].attrs.get('long_name', variable)}"
                          + (f" [{units}]" if units else ""), LABEL_WRAP_CHARS)
    fig, ax = plt.subplots(figsize=(7.2, 6.4), constrained_layout=True, dpi=dpi)
    step = float(x[1] - x[0]) if len(x) > 1 else 0.02
    extent = (x[0] - step / 2, x[-1] + step / 2, z[0] - step / 2, z[-1] + step / 2)
    shown = np.ma.masked_invalid(values)
    finite_values = values[np.isfinite(values)]
    low, high = np.percentile(finite_values, [1.0, 99.0])
    below, above = bool(finite_values.min() < low), bool(finite_values.max() > high)
    extend = {(False, False): "neither", (True, False): "min", (False, True): "max",
              (True, True): "both"}[(below, above)]
    if low > 0 and high / low > 20:  # several decades: a log scale shows them all
        norm = LogNorm(vmin=low, vmax=high)
        levels = np.geomspace(low, high, contour_levels) if isinstance(contour_levels, int) \
            else contour_levels
    else:
        norm = Normalize(vmin=low, vmax=high if high > low else low + 1e-12)
        levels = np.linspace(low, high, contour_levels + 2)[1:-1] \
            if isinstance(contour_levels, int) else contour_levels
    image = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", aspect="equal",
                      interpolation="nearest", norm=norm)
    bar = fig.colorbar(image, ax=ax, shrink=0.85, extend=extend)
    bar.set_label(label)
    status = np.asarray(ds.status.values)
    held_not = status == CellStatus.CANNOT_HOLD
    handles = []
    if held_not.any():
        ax.contourf(x, z, held_not.astype(float), levels=[0.5, 1.5], colors="none",
                    hatches=["////"])
        handles.append(Patch(facecolor="white", edgecolor="0.4", hatch="////",
                             label="reached, load cannot be held"))
    finite = np.isfinite(values)
    cs = None
    if finite.sum() > 3 and len(x) > 1 and len(z) > 1:
        filled = np.where(finite, values, np.nan)
        cs = ax.contour(x, z, filled, levels=levels, colors="white", linewidths=0.7)
        if highlight is not None and np.nanmin(filled) < highlight < np.nanmax(filled):
            ax.contour(x, z, filled, levels=[highlight], colors="red", linewidths=2.0)
            handles.append(plt.Line2D([], [], color="red", lw=2, label=f"{highlight:g} {units}"))
        elif highlight is not None:  # no such contour: say on which side every cell lies
            side = "above" if np.nanmin(filled) >= highlight else "below"
            handles.append(Patch(facecolor="none", edgecolor="none",
                                 label=f"every cell shown is {side} {highlight:g} {units}"))
    _, ik, _ = _engine_here(settings_of(ds))
    shoulder = np.asarray(ds.attrs["shoulder_m"], dtype=float)
    posture_names = str(ds.attrs.get("posture_variables", "shoulder_rad elbow_rad wrist_rad"))
    for iz, ix in arm_cells(ds, variable, arm_count):
        q = [float(ds[n].values[iz, ix]) for n in posture_names.split()]
        if not np.all(np.isfinite(q)):
            continue  # a cell with a value but no posture (none here: every value has one)
        pts = ik.joint_points(np.array(q))
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="black", lw=2.2, ms=3.5, zorder=5)
        ax.plot(pts[:, 0], pts[:, 1], "-", color="white", lw=0.8, zorder=6)
        ax.annotate(f"{values[iz, ix]:.3g}", (pts[-1, 0], pts[-1, 1]), xytext=(4, 4),
                    textcoords="offset points", fontsize=8, zorder=7,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.plot(shoulder[0], shoulder[2], marker="P", color="red", ms=11, mec="black", zorder=8,
            linestyle="none", label="shoulder")
    handles.insert(0, plt.Line2D([], [], marker="P", color="red", mec="black", ms=10,
                                 linestyle="none", label="shoulder"))
    handles.append(plt.Line2D([], [], color="black", lw=2, marker="o", ms=3,
                              label="arm at the lowest, median, highest cell"))
    ax.set_xlabel("x [m] (ventral)" if "plane_axis" not in ds.attrs else
                  f"x [m] (along {np.round(np.asarray(ds.attrs['plane_axis'], dtype=float), 3).tolist()}, world)")
    ax.set_ylabel("z [m] (cranial)")
    if title is None:
        d = np.round(np.asarray(ds.attrs["direction"], dtype=float), 3).tolist()
        balanced = ds.attrs["balanced_joints"].replace(" ", ", ")
        if kind == "strength":
            title = (f"Strength: largest load along {d} at {ds.attrs['site']}\n"
                     f"{ds.attrs['bounds']} bounds, balanced: {balanced}")
        elif kind == "capability":
            title = (f"Force capability at {ds.attrs['site']} (gravity only)\n"
                     f"{ds.attrs['bounds']} bounds, balanced: {balanced}")
        else:
            what = {"effort": "Effort", "endurance": "Endurance",
                    "joint-load": "Joint load"}.get(kind, kind)
            title = (f"{what}: {ds.attrs['load_N']:g} N along {d} at {ds.attrs['site']}\n"
                     f"objective {ds.attrs['objective']}, {ds.attrs['bounds']} bounds, "
                     f"balanced: {balanced}")
        if "model" in ds.attrs:
            title = f"{ds.attrs['model']}: {title}"
        # myoArm's seven balanced coordinates make a line wider than the figure
        title = "\n".join(textwrap.fill(line, TITLE_WRAP_CHARS, break_on_hyphens=False)
                          for line in title.split("\n"))
    ax.set_title(title, fontsize=10)
    _end_ticks(bar, norm)
    if below or above:  # the scale is clipped: say where the cells themselves end
        bar.set_label(f"{label}\ncells {_three_digits(finite_values.min())} to "
                      f"{_three_digits(finite_values.max())}; colours: 1st-99th percentile")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3,
              fontsize=8, frameon=False)
    fig.canvas.draw()  # the layout is final: contour labels are placed in its pixels
    if cs is not None:
        fmt = "%.3g"
        points = spaced_label_points(cs, ax, [len(fmt % v) for v in cs.levels])
        if points:
            from matplotlib.patheffects import withStroke

            for text in ax.clabel(cs, fontsize=CONTOUR_FONT_PT, fmt=fmt, manual=points,
                                  inline=True, inline_spacing=3):
                text.set_path_effects([withStroke(linewidth=2.0, foreground="0.15")])
    return fig


def _end_ticks(bar, norm) -> None:
    """Ticks at both ends of the colour bar's scale (its own ticks within ``END_TICK_SPACE`` of
    an end give way), labelled with three significant digits."""
    low, high = float(norm.vmin), float(norm.vmax)

    def share(v: float) -> float:
        return float(norm(v))

    inner = [float(t) for t in bar.get_ticks() if low < t < high
             and END_TICK_SPACE < share(t) < 1.0 - END_TICK_SPACE]
    ticks = [low, *inner, high]
    bar.set_ticks(ticks, labels=[_three_digits(t) for t in ticks])
    bar.ax.minorticks_off()


def _three_digits(value: float) -> str:
    """Three significant digits, positional between 1e-4 and 1e5 (9160, 0.00466), else e-notation."""
    if value == 0 or 1e-4 <= abs(value) < 1e5:
        return np.format_float_positional(value, precision=3, unique=False, fractional=False,
                                          trim="-")
    return f"{value:.3g}"


def spaced_label_points(cs, ax, label_chars: Sequence[int]) -> list[tuple[float, float]]:
    """Data points at which to label the contour set ``cs`` of ``ax`` (after a draw: display
    coordinates are final) so that labels do not crowd.

    For each level in turn: the candidate points are its line's vertices at least
    ``EDGE_KEEP_PX`` inside the axes; the label goes to the one farthest from every other
    level's line, provided that no other line and no earlier label lies within the label's half
    width plus ``LABEL_GAP_PX`` (a label is about ``label_chars[i]`` characters of
    ``CONTOUR_FONT_PT`` wide); a second one, at least ``SECOND_LABEL_APART_PX`` from the first,
    by the same rule. A level with no such place is left unlabelled.
    """
    to_px = ax.transData
    box = ax.get_window_extent()
    char_px = 0.62 * CONTOUR_FONT_PT * ax.figure.dpi / 72.0
    vertices = [to_px.transform(p.vertices) if len(p.vertices) else np.zeros((0, 2))
                for p in cs.get_paths()]
    placed: list[tuple[np.ndarray, float]] = []  # (display point, half width)
    points = []
    for i, own in enumerate(vertices):
        if len(own) == 0:
            continue
        half = 0.5 * label_chars[i] * char_px
        others = np.concatenate([v for j, v in enumerate(vertices) if j != i] or
                                [np.zeros((0, 2))])
        inside = ((own[:, 0] > box.x0 + EDGE_KEEP_PX) & (own[:, 0] < box.x1 - EDGE_KEEP_PX)
                  & (own[:, 1] > box.y0 + EDGE_KEEP_PX) & (own[:, 1] < box.y1 - EDGE_KEEP_PX))
        candidates = own[inside]
        if len(candidates) == 0:
            continue
        clear = np.full(len(candidates), np.inf)
        if len(others):
            for start in range(0, len(candidates), 256):  # memory: chunks of candidates
                chunk = candidates[start:start + 256]
                clear[start:start + 256] = np.min(
                    np.linalg.norm(chunk[:, None] - others[None], axis=-1), axis=1)
        ok = clear >= half + LABEL_GAP_PX
        mine: list[np.ndarray] = []
        for _ in range(LABELS_PER_LEVEL):
            keep = ok.copy()
            for centre, other_half in placed:
                keep &= np.linalg.norm(candidates - centre, axis=1) >= half + other_half \
                    + 2 * LABEL_GAP_PX
            for centre in mine:
                keep &= np.linalg.norm(candidates - centre, axis=1) >= SECOND_LABEL_APART_PX
            if not keep.any():
                break
            best = candidates[np.flatnonzero(keep)[np.argmax(clear[keep])]]
            mine.append(best)
            placed.append((best, half))
            points.append(tuple(float(v) for v in to_px.inverted().transform(best)))
    return points
