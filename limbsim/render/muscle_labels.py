"""Which muscles an image names and with what text; the colour bar and label drawn on their own.

Every style names muscles beside their paths (:func:`limbsim.render.annotations.annotate` places
them): ``"auto"`` gives, with values, the :data:`MAX_MUSCLE_LABELS` of largest value, and without
values a style's own choice (the paper style its main muscles, the ``mujoco`` style the longest
paths in view).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from limbsim.render.annotations import draw_colour_bar as _draw_colour_bar
from limbsim.render.annotations import draw_title
from limbsim.render.colours import MuscleColours
from limbsim.render.sagittal_camera import REFERENCE_SIZE_PX

__all__ = ["MAX_MUSCLE_LABELS", "draw_colour_bar", "draw_label", "muscle_label_texts"]

MAX_MUSCLE_LABELS = 6  # an image coloured by value names its most active muscles, at most this many


def draw_colour_bar(image: np.ndarray, colours: MuscleColours, scale: float | None = None
                    ) -> None:
    """Draw the colour bar of ``colours`` into an (H, W, 3) uint8 image in place, at its left
    edge, sized for the image (keep ``COLOUR_BAR_STRIP_PX`` at 800 px free there); nothing when
    ``colours`` has no ``color_by``. ``scale``: the size factor (default the image's shorter
    side over 800)."""
    _draw_colour_bar(image, colours, min(image.shape[:2]) / REFERENCE_SIZE_PX if scale is None else scale)


def draw_label(image: np.ndarray, text: str, scale: float | None = None) -> None:
    """Write ``text`` at the top right of an (H, W, 3) uint8 image in place, sized for the image
    (keep ``LABEL_STRIP_PX`` free there). ``scale``: as for :func:`draw_colour_bar`."""
    draw_title(image, text, min(image.shape[:2]) / REFERENCE_SIZE_PX if scale is None else scale)


def muscle_label_texts(names: Sequence[str], colours: MuscleColours,
                       muscle_labels: Sequence[str] | str | None, *, gray: Sequence[str]
                       ) -> list[tuple[int, str]]:
    """Which muscles an image names, in the order they are placed, and the text of each:
    ``[(index in names, text)]``.

    Args:
        names: the model's muscle names.
        colours: the image's colours (:func:`muscle_colours`).
        muscle_labels: ``"auto"``: with values, the ``MAX_MUSCLE_LABELS`` of largest value
            above the scale's low end, largest first, each with its value ("BIClong 0.15");
            without, the muscles of ``gray`` the model has. A list of names: those (with their
            values when coloured). None: none.
        gray: the muscles ``"auto"`` names in a gray image.

    Raises:
        ValueError: an unknown muscle name, or a string other than ``"auto"``.
    """
    if muscle_labels is None:
        return []
    values = colours.values
    if isinstance(muscle_labels, str):
        if muscle_labels != "auto":
            raise ValueError(f"muscle_labels {muscle_labels!r} must be 'auto', a list of muscle "
                             f"names or None.")
        if values is None:
            chosen = [names.index(n) for n in gray if n in names]
        else:
            low = colours.value_range[0] if colours.value_range else 0.0
            ranked = [int(k) for k in np.argsort(-np.nan_to_num(values, nan=-np.inf),
                                                 kind="stable")]
            chosen = [k for k in ranked if np.isfinite(values[k]) and values[k] > low]
            chosen = chosen[:MAX_MUSCLE_LABELS]
    else:
        unknown = [n for n in muscle_labels if n not in names]
        if unknown:
            raise ValueError(f"Unknown muscle {unknown[0]!r} in muscle_labels; the model has "
                             f"{', '.join(names)}.")
        chosen = [names.index(n) for n in muscle_labels]
    if values is None or colours.color_by is None:
        return [(k, names[k]) for k in chosen]
    return [(k, names[k] if not np.isfinite(values[k])
             else f"{names[k]} {colours.color_by.format(float(values[k]))}") for k in chosen]
