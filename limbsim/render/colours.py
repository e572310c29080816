"""A muscle's colour in an image: what it shows (:class:`ColorBy`), the colour map and the scale.

Values are activations (dimensionless, Eq. 13 of the paper) or forces (N); ``value_range``
(low, high) maps to the two ends of the colour map, and a value outside it gets the nearer
end's colour. NaN marks a muscle that was not solved: it keeps :data:`MUSCLE_GRAY`, the paper's
gray. The renderer (:mod:`limbsim.render`, every style) and its colour bar
(:mod:`limbsim.render.annotations`) read it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from limbsim.names import enum_option

__all__ = ["ACTIVATION_RANGE", "MUSCLE_GRAY", "ColorBy", "MuscleColours", "colormap", "muscle_colours"]

MUSCLE_GRAY = (0.6, 0.6, 0.6)  # RGB in [0, 1]: the paper's gray muscles
ACTIVATION_RANGE = (0.0, 1.0)
"""The fixed activation colour scale (no activation to full activation): images on it compare."""


class ColorBy(enum.Enum):
    """What a muscle's colour shows."""

    ACTIVATION = "activation"  # dimensionless, Eq. 13 of the paper
    FORCE = "force"  # N

    @classmethod
    def parse(cls, value: "ColorBy | str") -> "ColorBy":
        return enum_option(cls, value, "color_by", quoted=True, hint=", or None for the paper's gray muscles")

    @property
    def title(self) -> str:
        return "activation" if self is ColorBy.ACTIVATION else "force (N)"

    def format(self, value: float) -> str:
        return f"{value:.2f}" if self is ColorBy.ACTIVATION else f"{value:.0f} N"


_GRAY_RED_STOPS = np.array([MUSCLE_GRAY, (0.96, 0.62, 0.16), (0.80, 0.05, 0.05)])


def colormap(name: str) -> Callable[[np.ndarray], np.ndarray]:
    """t in [0, 1] (N,) -> RGB (N, 3) in [0, 1]: "gray_red" or a matplotlib colour map name."""
    if name == "gray_red":
        def gray_red(t: np.ndarray) -> np.ndarray:
            x = np.clip(t, 0.0, 1.0) * (len(_GRAY_RED_STOPS) - 1)
            i = np.minimum(x.astype(int), len(_GRAY_RED_STOPS) - 2)
            f = (x - i)[:, None]
            return (1 - f) * _GRAY_RED_STOPS[i] + f * _GRAY_RED_STOPS[i + 1]
        return gray_red
    import matplotlib

    try:
        cmap = matplotlib.colormaps[name]
    except KeyError:
        raise ValueError(f"Unknown colour map {name!r}; use 'gray_red' (the default) or a "
                         f"matplotlib colour map such as 'viridis'.") from None
    return lambda t: np.asarray(cmap(np.clip(t, 0.0, 1.0)))[:, :3]


@dataclass(frozen=True)
class MuscleColours:
    """Colour of each muscle and the scale behind it.

    Attributes:
        rgb: (K, 3) colours in [0, 1]; the paper's gray for a NaN value.
        color_by: what the colours show, or None for the paper's gray muscles.
        values: (K,) the values coloured (NaN = not solved), or None.
        value_range: (low, high) mapped to the two ends of the colour map, in the value's unit.
        cmap: colour map name.
    """

    rgb: np.ndarray
    color_by: ColorBy | None
    values: np.ndarray | None
    value_range: tuple[float, float] | None
    cmap: str

    @property
    def n_missing(self) -> int:
        """Muscles without a value (NaN: their posture was not solved)."""
        return 0 if self.values is None else int(np.isnan(self.values).sum())

    @property
    def n_above(self) -> int:
        """Muscles whose value exceeds the scale's top (drawn in the top colour)."""
        if self.values is None or self.value_range is None:
            return 0
        return int((self.values[np.isfinite(self.values)] > self.value_range[1]).sum())

    @property
    def max_value(self) -> float:
        """The largest value coloured (NaN if none): the bar prints it under the scale."""
        if self.values is None or not np.isfinite(self.values).any():
            return math.nan
        return float(np.nanmax(self.values))


def muscle_colours(muscle_names: Sequence[str], values: np.ndarray | Sequence[float] | None = None,
                   color_by: ColorBy | str | None = None, *,
                   value_range: tuple[float, float] | None = None,
                   cmap: str = "gray_red") -> MuscleColours:
    """Check a colouring request and colour each muscle (what :meth:`PostureRenderer.render` does).

    Args:
        muscle_names: the model's K muscle names (``model.muscle_names``).
        values: (K,) activations (dimensionless) or forces (N), in the order of
            ``muscle_names``; NaN marks a muscle that was not solved (drawn gray).
        color_by: ``"activation"``, ``"force"`` or None (gray muscles; then ``values`` must be
            None).
        value_range: (low, high) for the ends of the colour map, default ``(0, max(values))``
            (1 if no value is positive); values outside it get the colour of the nearer end.
        cmap: ``"gray_red"`` (gray -> orange -> red) or a matplotlib colour map name.

    Raises:
        ValueError: an unknown ``color_by`` or colour map; ``values`` missing, of the wrong
            length or infinite; ``values`` without ``color_by``; a bad ``value_range``.
    """
    k = len(muscle_names)
    if color_by is None:
        if values is not None:
            raise ValueError("values were given but color_by is None; pass color_by='activation' "
                             "or color_by='force' to colour the muscles by them.")
        return MuscleColours(np.tile(MUSCLE_GRAY, (k, 1)), None, None, None, cmap)
    kind = ColorBy.parse(color_by)
    if values is None:
        raise ValueError(f"color_by={kind.value!r} needs values=(K,) with one {kind.value} per "
                         f"muscle (K={k}), e.g. PostureSolver(model).solve(q, loads)."
                         f"{'activations' if kind is ColorBy.ACTIVATION else 'forces_N'}.")
    v = np.array(values, dtype=float).reshape(-1) if np.ndim(values) <= 1 else None
    if v is None or v.shape != (k,):
        raise ValueError(f"values for color_by={kind.value!r} need shape ({k},), one per muscle "
                         f"in the order of model.muscle_names; got shape {np.shape(values)}.")
    if np.isinf(v).any():
        bad = [n for n, x in zip(muscle_names, v) if np.isinf(x)]
        raise ValueError(f"values are infinite for {', '.join(bad)}; give finite values, or NaN "
                         f"for a muscle that was not solved (it is drawn gray).")
    finite = v[np.isfinite(v)]
    if value_range is None:
        high = float(finite.max()) if finite.size else 0.0
        value_range = (0.0, high if high > 0.0 else 1.0)
    else:
        low, high = (float(x) for x in value_range)
        if not (math.isfinite(low) and math.isfinite(high) and high > low):
            raise ValueError(f"value_range {value_range!r} must be two finite numbers, low < "
                             f"high.")
        value_range = (low, high)
    t = (np.nan_to_num(v, nan=value_range[0]) - value_range[0]) / (value_range[1] - value_range[0])
    rgb = colormap(cmap)(t)
    rgb[np.isnan(v)] = MUSCLE_GRAY
    return MuscleColours(rgb, kind, v, value_range, cmap)
