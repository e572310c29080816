"""Text and marks drawn over a rendered image with Pillow: title, colour bar, scale bar, muscle names.

The renderer (:mod:`limbsim.render`) draws its annotations
here, after MuJoCo has drawn the limb, into the (H, W, 3) uint8 image. Text is set in DejaVu Sans,
the font file matplotlib ships (``mpl-data/fonts/ttf/DejaVuSans.ttf``; the file itself, not a
font search, so that the same call gives the same bytes on every machine with the same
matplotlib and Pillow). Sizes are pixels of an 800-pixel image and scale with ``scale``.

- :func:`draw_title`: a line of text at the top right (the renderers' ``label``).
- :func:`draw_colour_bar`: the vertical colour bar at the left edge, its end values, the image's
  largest value ("max") and a "not solved" swatch.
- :func:`draw_scale_bar`: a bar of a round length (1-2-5 steps: 10 cm at the paper's scale) and
  its length, in the strip at the bottom that the cameras keep free of the limb.
- :func:`place_labels`: names beside the muscles they name, each joined to a point of its path by
  a thin leader line, placed only on background pixels (never over the limb or another label).
- :func:`annotate`: all of these in that order, the names kept clear of the others.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from limbsim.render.colours import MuscleColours, colormap

if TYPE_CHECKING:
    from PIL import Image, ImageDraw, ImageFont


__all__ = [
    "Label",
    "PlacedLabel",
    "annotate",
    "draw_colour_bar",
    "draw_scale_bar",
    "draw_title",
    "font",
    "font_path",
    "place_labels",
    "scale_bar_length_m",
]

# Sizes in pixels of an 800-pixel image (they scale with the image).
TITLE_SIZE_PX = 17.0
TEXT_SIZE_PX = 14.0
LABEL_SIZE_PX = 13.0
MIN_TEXT_SIZE_PX = 8  # smaller text is unreadable: small images keep this size
EDGE_PX = 12.0  # the title's and the colour bar's distance from the image edge
SCALE_BAR_THICK_PX = 2.0
SCALE_BAR_TICK_PX = 8.0
SCALE_BAR_MAX_SHARE = 0.2  # the bar is the longest round length up to this share of the
# image's longer side (and half its width)
SCALE_BAR_LENGTHS_M = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
LABEL_PAD_PX = 2.0  # white space kept around a label's text
LABEL_GAP_PX = 3.0  # the leader line stops this short of the path (it leaves the path's pixels)
LABEL_DISTANCES_PX = (14.0, 24.0, 38.0, 56.0, 80.0, 110.0, 150.0, 200.0, 260.0)
LABEL_DIRECTIONS = 16  # directions tried at each distance, starting straight up
LABEL_ANCHOR_SHARES = (0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8)  # points along the path tried, by arc
KEEP_CLEAR_PX = 6.0  # names keep this far from the colour bar, the title and the scale bar
COLOUR_BAR_AREA_PX = 420.0  # the colour bar, its values and notes fill this many rows
LEADER_GRAY = (90, 90, 90)
BLACK = (0, 0, 0)
WHITE = (255, 255, 255)
BACKGROUND_MIN = 250  # a pixel with every channel at least this is background (white)


def font_path() -> Path:
    """DejaVu Sans as matplotlib ships it (the file, so that text is the same on every machine)."""
    import matplotlib

    return Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"


@functools.lru_cache(maxsize=32)
def font(size_px: float) -> ImageFont.FreeTypeFont:
    """DejaVu Sans ``size_px`` pixels high (at least ``MIN_TEXT_SIZE_PX``)."""
    from PIL import ImageFont

    return ImageFont.truetype(str(font_path()), max(MIN_TEXT_SIZE_PX, round(size_px)))


class _Canvas:
    """A Pillow image over a numpy image; :meth:`done` writes the drawing back in place."""

    def __init__(self, image: np.ndarray) -> None:
        from PIL import Image, ImageDraw

        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"An image to annotate needs shape (H, W, 3) and dtype uint8; got "
                             f"shape {image.shape} and dtype {image.dtype}.")
        self.array = image
        self.pil: Image.Image = Image.fromarray(image)
        self.draw: ImageDraw.ImageDraw = ImageDraw.Draw(self.pil)

    def done(self) -> None:
        self.array[...] = np.asarray(self.pil)


def _colour(rgb: Sequence[float]) -> tuple[int, int, int]:
    """(r, g, b) in [0, 1] or 0-255 integers -> 0-255 integers."""
    values = [float(c) for c in rgb]
    if all(c <= 1.0 for c in values):
        values = [255.0 * c for c in values]
    return tuple(int(round(c)) for c in values)  # type: ignore[return-value]


def draw_title(image: np.ndarray, text: str, scale: float) -> tuple[int, int, int, int]:
    """Write ``text`` at the top right of ``image`` in place (the renderers keep the top
    ``LABEL_STRIP_PX`` free of the limb for it); returns its box (left, top, right, bottom)."""
    canvas = _Canvas(image)
    edge = EDGE_PX * scale
    where, title_font = (image.shape[1] - edge, edge), font(TITLE_SIZE_PX * scale)
    canvas.draw.text(where, str(text), fill=BLACK, font=title_font, anchor="rt")
    box = canvas.draw.textbbox(where, str(text), font=title_font, anchor="rt")
    canvas.done()
    return tuple(int(v) for v in box)  # type: ignore[return-value]


def draw_colour_bar(image: np.ndarray, colours: MuscleColours, scale: float) -> None:
    """Draw the colour bar of ``colours`` at the left edge of ``image`` in place (the renderers
    keep ``COLOUR_BAR_STRIP_PX`` free there): high values at the top, each end's value beside it
    ("+" when some values lie above the top), the largest value ("max") under it and a gray
    "not solved" swatch when some muscles have no value. Nothing when ``colours`` has no
    ``color_by``."""
    if colours.color_by is None or colours.value_range is None:
        return
    c0, c1 = round(EDGE_PX * scale), round(30 * scale)
    r0, r1 = round(70 * scale), round(330 * scale)
    t = np.linspace(1.0, 0.0, r1 - r0)
    image[r0:r1, c0:c1] = np.round(colormap(colours.cmap)(t) * 255).astype(np.uint8)[:, None, :]
    canvas = _Canvas(image)
    edge = max(1, round(scale))
    canvas.draw.rectangle((c0 - edge, r0 - edge, c1 + edge - 1, r1 + edge - 1), outline=BLACK,
                          width=edge)
    text = font(TEXT_SIZE_PX * scale)
    kind = colours.color_by
    canvas.draw.text((c0, round(48 * scale)), kind.title, fill=BLACK, font=text, anchor="ls")
    low, high = colours.value_range
    beside = c1 + round(6 * scale)
    top = kind.format(high) + ("+" if colours.n_above else "")
    canvas.draw.text((beside, r0), top, fill=BLACK, font=text, anchor="lm")
    canvas.draw.text((beside, r1), kind.format(low), fill=BLACK, font=text, anchor="lm")
    row = r1 + round(30 * scale)
    if math.isfinite(colours.max_value):  # on a fixed scale the bar's top is not the maximum
        canvas.draw.text((c0, row), f"max {kind.format(colours.max_value)}", fill=BLACK,
                         font=text, anchor="lm")
        row += round(24 * scale)
    if colours.n_missing:
        half = round(7 * scale)
        canvas.draw.rectangle((c0, row - half, c1 - 1, row + half),
                              fill=_colour(colours.rgb[np.isnan(colours.values)][0]))
        canvas.draw.text((beside, row), "not solved", fill=BLACK, font=text, anchor="lm")
    canvas.done()


def scale_bar_length_m(pixels_per_m: float, width_px: int, height_px: int | None = None
                       ) -> float:
    """The scale bar's length, m: the longest of ``SCALE_BAR_LENGTHS_M`` (1-2-5 steps) no longer
    than ``SCALE_BAR_MAX_SHARE`` of the image's longer side nor half its width (10 cm for the
    paper arm at 800 px)."""
    if not (math.isfinite(pixels_per_m) and pixels_per_m > 0):
        raise ValueError(f"A scale bar needs a finite scale > 0 pixels per metre; got "
                         f"{pixels_per_m!r}.")
    long_side = max(width_px, height_px or 0)
    longest = min(SCALE_BAR_MAX_SHARE * long_side, 0.5 * width_px) / pixels_per_m
    fitting = [v for v in SCALE_BAR_LENGTHS_M if v <= longest]
    return fitting[-1] if fitting else SCALE_BAR_LENGTHS_M[0]


def _length_text(length_m: float) -> str:
    if length_m >= 1.0:
        return f"{length_m:g} m"
    if length_m >= 0.01:
        return f"{100 * length_m:g} cm"
    return f"{1000 * length_m:g} mm"


def draw_scale_bar(image: np.ndarray, pixels_per_m: float, scale: float, *,
                   bottom_px: float, left_px: float) -> tuple[float, tuple[int, int, int, int]]:
    """Draw a scale bar in place: a black bar of :func:`scale_bar_length_m` with end ticks and
    its length written right of it, its baseline ``bottom_px`` above the image's bottom edge,
    starting ``left_px`` from the left. Where something is drawn under it (geometry outside the
    framed limb), a white box goes behind it first.

    Returns:
        (the bar's length in m, its box (left, top, right, bottom) in pixels).
    """
    length_m = scale_bar_length_m(pixels_per_m, image.shape[1], image.shape[0])
    canvas = _Canvas(image)
    text, label = font(TEXT_SIZE_PX * scale), _length_text(length_m)
    thick = max(1, round(SCALE_BAR_THICK_PX * scale))
    tick = max(3, round(SCALE_BAR_TICK_PX * scale))
    x0 = round(left_px)
    x1 = x0 + max(1, round(length_m * pixels_per_m)) - 1
    y = round(image.shape[0] - bottom_px)
    gap = round(8 * scale)
    text_box = canvas.draw.textbbox((x1 + gap, y), label, font=text, anchor="lm")
    box = (x0 - 1, min(y - tick, text_box[1]) - 1, text_box[2] + 1, max(y + tick, text_box[3]) + 1)
    box = (max(box[0], 0), max(box[1], 0), min(box[2], image.shape[1] - 1),
           min(box[3], image.shape[0] - 1))
    under = image[box[1]:box[3] + 1, box[0]:box[2] + 1]
    if (under < BACKGROUND_MIN).any():
        canvas.draw.rectangle(box, fill=WHITE)
    canvas.draw.rectangle((x0, y - thick // 2, x1, y - thick // 2 + thick - 1), fill=BLACK)
    for x in (x0, x1):
        canvas.draw.rectangle((x, y - tick // 2, x + thick - 1, y + tick // 2), fill=BLACK)
    canvas.draw.text((x1 + gap, y), label, fill=BLACK, font=text, anchor="lm")
    canvas.done()
    return length_m, box


@dataclass(frozen=True)
class Label:
    """A name to write beside a muscle.

    Attributes:
        text: what is written (the muscle's name, with its value when coloured).
        path_px: (N, 2) ``(column, row)`` pixels of the muscle's path as drawn, in order.
        clearance_px: half the drawn line's width: the leader line stops this far from the path.
        name: what the label names (the muscle), for the caller; default the text.
    """

    text: str
    path_px: np.ndarray
    clearance_px: float = 1.0
    name: str = ""


@dataclass(frozen=True)
class PlacedLabel:
    """Where a :class:`Label` went: its text's box (left, top, right, bottom, pixels, padding
    included) and the path point its leader line points to (``(column, row)``)."""

    text: str
    box: tuple[int, int, int, int]
    anchor_px: tuple[float, float]
    name: str


def _along(path: np.ndarray, share: float) -> np.ndarray:
    """The point ``share`` of the way along a polyline, by length."""
    if len(path) == 1:
        return path[0]
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    total = float(steps.sum())
    if total <= 0.0:
        return path[0]
    at = share * total
    i = int(np.searchsorted(np.cumsum(steps), at))
    i = min(i, len(steps) - 1)
    before = float(np.cumsum(steps)[i] - steps[i])
    f = (at - before) / steps[i] if steps[i] > 0 else 0.0
    return path[i] + f * (path[i + 1] - path[i])


def _box_at(anchor: np.ndarray, direction: np.ndarray, distance: float, size: tuple[int, int]
            ) -> tuple[int, int, int, int]:
    """A box of ``size`` (w, h) whose nearest point to ``anchor`` is ``distance`` away along
    ``direction`` (the box's centre moves out along it by half its extent that way)."""
    w, h = size
    reach = 0.5 * (abs(direction[0]) * w + abs(direction[1]) * h)
    cx, cy = anchor + direction * (distance + reach)
    left, top = int(round(cx - 0.5 * w)), int(round(cy - 0.5 * h))
    return left, top, left + w - 1, top + h - 1


def _nearest_on_box(point: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    return np.array([min(max(point[0], box[0]), box[2]), min(max(point[1], box[1]), box[3])])


def place_labels(image: np.ndarray, labels: Sequence[Label], scale: float, *,
                 keep_out: Sequence[tuple[int, int, int, int]] = (), inset_px: float = 0.0
                 ) -> list[PlacedLabel]:
    """Write each label beside its path, in place, and join it to the path by a leader line.

    Each label goes, in the order given, to the nearest free place: for points along its path
    (``LABEL_ANCHOR_SHARES`` of its length, the middle first), at growing distances
    (``LABEL_DISTANCES_PX``) in ``LABEL_DIRECTIONS`` directions, the first box that covers only
    background pixels (with ``LABEL_PAD_PX`` around the text), lies ``inset_px`` inside the
    image, and overlaps no ``keep_out`` box, no earlier label and no earlier leader line. A
    label with no such place is not drawn (the return value says which were).

    Returns:
        The labels drawn, with their boxes.
    """
    h, w = image.shape[:2]
    drawn = (image < BACKGROUND_MIN).any(axis=-1)
    occupied = drawn.copy()
    for left, top, right, bottom in keep_out:
        occupied[max(top, 0):max(bottom + 1, 0), max(left, 0):max(right + 1, 0)] = True
    canvas = _Canvas(image)
    text_font = font(LABEL_SIZE_PX * scale)
    pad = max(1, round(LABEL_PAD_PX * scale))
    gap = LABEL_GAP_PX * scale
    angles = np.arange(LABEL_DIRECTIONS) * 2.0 * math.pi / LABEL_DIRECTIONS
    directions = np.stack([np.sin(angles), -np.cos(angles)], axis=1)  # 0: up, then clockwise
    inset = int(math.ceil(inset_px))
    placed: list[PlacedLabel] = []
    written = np.zeros_like(drawn)  # earlier labels and their leader lines

    def free(box: tuple[int, int, int, int], anchor: np.ndarray) -> bool:
        left, top, right, bottom = box
        if left < inset or top < inset or right > w - 1 - inset or bottom > h - 1 - inset:
            return False
        if occupied[top:bottom + 1, left:right + 1].any():
            return False
        return not _line_hits(written, anchor, _nearest_on_box(anchor, box))

    for label in labels:
        path = np.asarray(label.path_px, dtype=float).reshape(-1, 2)
        if len(path) == 0:
            continue
        x0, y0, x1, y1 = canvas.draw.textbbox((0, 0), label.text, font=text_font, anchor="lt")
        size = (x1 - x0 + 2 * pad, y1 - y0 + 2 * pad)
        found = None
        for share in LABEL_ANCHOR_SHARES:
            anchor = _along(path, share)
            if not (0 <= anchor[0] < w and 0 <= anchor[1] < h):
                continue
            for distance in LABEL_DISTANCES_PX:
                for direction in directions:
                    box = _box_at(anchor, direction, distance * scale, size)
                    if free(box, anchor):
                        found = anchor, box
                        break
                if found:
                    break
            if found:
                break
        if found is None:
            continue
        anchor, box = found
        end = _nearest_on_box(anchor, box)
        offset = end - anchor
        length = float(np.hypot(*offset))
        start = anchor + offset * min(1.0, (label.clearance_px + gap) / length) if length else anchor
        if length > label.clearance_px + 2 * gap:
            canvas.draw.line([tuple(start), tuple(end)], fill=LEADER_GRAY,
                             width=max(1, round(scale)))
        canvas.draw.text((box[0] + pad - x0, box[1] + pad - y0), label.text, fill=BLACK,
                         font=text_font, anchor="lt")
        left, top, right, bottom = box
        for mask in (occupied, written):
            mask[top:bottom + 1, left:right + 1] = True
            _mark_line(mask, start, end, max(1, round(2 * scale)))
        placed.append(PlacedLabel(label.text, box, (float(anchor[0]), float(anchor[1])),
                                  label.name or label.text))
    canvas.done()
    return placed


def _line_pixels(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 2) integer (column, row) pixels along the segment a-b."""
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
    return np.round(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)).astype(int)


def _line_hits(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the segment a-b crosses a marked pixel of ``mask``."""
    h, w = mask.shape
    p = _line_pixels(a, b)
    p = p[(p[:, 0] >= 0) & (p[:, 0] < w) & (p[:, 1] >= 0) & (p[:, 1] < h)]
    return bool(mask[p[:, 1], p[:, 0]].any())


def _mark_line(mask: np.ndarray, a: np.ndarray, b: np.ndarray, half_width: int) -> None:
    """Mark the pixels within ``half_width`` of the segment a-b (later labels keep off it)."""
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
    h, w = mask.shape
    for t in np.linspace(0.0, 1.0, n):
        c, r = (a + t * (b - a)).round().astype(int)
        mask[max(r - half_width, 0):min(r + half_width + 1, h),
             max(c - half_width, 0):min(c + half_width + 1, w)] = True


def annotate(image: np.ndarray, scale: float, *, margin_px: float,
             colours: MuscleColours | None = None, colour_bar_strip_px: float = 0.0,
             title: str | None = None, pixels_per_m: float | None = None,
             scale_bar_bottom_px: float = 0.0, labels: Sequence[Label] = ()
             ) -> list[PlacedLabel]:
    """Write the annotations of a rendered frame in place: the colour bar (when ``colours`` has a
    ``color_by``), the ``title``, a scale bar (when ``pixels_per_m`` is given; its baseline
    ``scale_bar_bottom_px`` above the bottom edge, starting ``margin_px`` from the left) and
    the muscle names (``labels``), which keep ``KEEP_CLEAR_PX`` clear of the others and half
    the free border ``margin_px`` inside the image.

    Returns:
        The names placed (:func:`place_labels`).
    """
    keep_out = []
    if colours is not None and colours.color_by is not None:
        draw_colour_bar(image, colours, scale)
        keep_out.append((0, 0, math.ceil(colour_bar_strip_px), round(COLOUR_BAR_AREA_PX * scale)))
    if title:
        keep_out.append(draw_title(image, title, scale))
    if pixels_per_m is not None:
        keep_out.append(draw_scale_bar(image, pixels_per_m, scale, bottom_px=scale_bar_bottom_px,
                                       left_px=margin_px)[1])
    g = int(math.ceil(KEEP_CLEAR_PX * scale))
    return place_labels(image, labels, scale,
                        keep_out=[(a - g, b - g, c + g, d + g) for a, b, c, d in keep_out],
                        inset_px=0.5 * margin_px + 1)
