"""The camera of the ``mujoco`` style: its direction (:class:`MujocoView`), what it is fitted to
(:class:`Framing`) and the fitted orthographic view (:class:`FittedView`), which maps world points
to pixels. The line styles' camera is :class:`limbsim.render.sagittal_camera.SagittalCamera`.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Sequence

import numpy as np

from limbsim.names import enum_option

__all__ = ["FittedView", "Framing", "MujocoView"]


class Framing(enum.Enum):
    """What the camera is fitted to."""

    BALANCED = "balanced"  # the bodies the balanced coordinates move, those they hang from, and
    # the muscles attached only to these bodies
    MODEL = "model"  # every body (but the world's) and every muscle path

    @classmethod
    def parse(cls, value: "Framing | str") -> "Framing":
        return enum_option(cls, value, "framing", quoted=True)


@dataclasses.dataclass(frozen=True)
class MujocoView:
    """The direction the orthographic camera looks, as MuJoCo's free camera gives it.

    Attributes:
        azimuth_rad: rotation about +Z; 0 looks along +X, pi/2 along +Y.
        elevation_rad: above the horizontal; negative looks down, within (-pi/2, pi/2).
    """

    azimuth_rad: float = 0.0
    elevation_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("azimuth_rad", "elevation_rad"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not math.isfinite(value):
                raise ValueError(f"View {name} {value!r} must be a finite number of radians.")
        if not abs(self.elevation_rad) < math.pi / 2 - 1e-6:
            raise ValueError(f"View elevation {self.elevation_rad!r} rad must lie strictly "
                             f"between -pi/2 and pi/2 (a camera looking straight up or down has "
                             f"no 'up' in the image).")

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up) unit vectors in the world: the camera looks along forward, the
        image's columns grow along right and its rows against up."""
        ca, sa = math.cos(self.azimuth_rad), math.sin(self.azimuth_rad)
        ce, se = math.cos(self.elevation_rad), math.sin(self.elevation_rad)
        forward = np.array([ce * ca, ce * sa, se])
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        return forward, right, np.cross(right, forward)


@dataclasses.dataclass(frozen=True)
class FittedView:
    """A fitted orthographic camera: its direction, the world point at the image centre and the
    scale.

    Attributes:
        view: the direction it looks.
        lookat_m: (3,) world point at the image centre, m.
        pixels_per_m: the scale, pixels per metre in the image's plane.
        distance_m: from the camera to ``lookat_m`` along the view, m (orthographic: it only
            orders depths).
    """

    view: MujocoView
    lookat_m: np.ndarray  # (3,)
    pixels_per_m: float
    distance_m: float

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]], width: int, height: int
                ) -> np.ndarray:
        """(..., 2) ``(column, row)`` pixels of world points in an image of ``width`` x
        ``height``: the pixel of a point is ``image[round(row), round(column)]`` (orthographic:
        depth does not matter)."""
        p = np.asarray(points_m, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"Points to project need shape (..., 3) (world X, Y, Z in m); got "
                             f"{p.shape}.")
        _, right, up = self.view.axes()
        rel = p - self.lookat_m
        col = 0.5 * width + (rel @ right) * self.pixels_per_m - 0.5
        row = 0.5 * height - (rel @ up) * self.pixels_per_m - 0.5
        return np.stack([col, row], axis=-1)
