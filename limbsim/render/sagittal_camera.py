"""The paper arm's sagittal camera: an orthographic view from the right side, fitted to the limb.

:class:`SagittalCamera` looks along +Y (from the right side of this right arm) with X (ventral)
to the right of the image and Z (cranial) up. :meth:`SagittalCamera.fit` frames the limb as
drawn (segments, muscle paths, the load's arrow) as large as an image allows, inside a free
border and clear of the strips the annotations use (colour bar at the left, label at the top,
scale bar at the bottom); :func:`fitted_image_size` chooses an image size fitted to the limb's
aspect; :func:`camera_projection` maps world points to pixels. Sizes in pixels are given for an
800-pixel image and scale with :func:`image_scale`. :mod:`limbsim.render` draws with it (and
re-exports these names); nothing here touches OpenGL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

if TYPE_CHECKING:
    import mujoco

    from limbsim.model.model import Model

__all__ = [
    "SagittalCamera",
    "camera_projection",
    "fitted_image_size",
    "image_scale",
]

PAPER_HALF_EXTENT_M = 0.8  # the view frames the shoulder +- 0.8 m (the limb reaches 0.63 m)
REFERENCE_SIZE_PX = 800  # line widths and text are given for an 800-pixel image side
CAMERA_DISTANCE_M = 2.0  # orthographic: the distance only has to put the scene inside the frustum

# Sizes in pixels of an 800-pixel image (they scale with the image).
LOAD_LENGTH_PX = 60.0  # the load's arrow
FIT_MARGIN_PX = 24.0  # free border around the fitted limb
LABEL_STRIP_PX = 40.0  # the label's rows at the top, kept free of the limb
COLOUR_BAR_STRIP_PX = 165.0  # the colour bar's columns at the left, kept free of the limb
SCALE_BAR_STRIP_PX = 22.0  # the scale bar's rows at the bottom (above the free border), kept free
MAX_SCALE_ASPECT = 2.0  # see image_scale
IMAGE_LONG_SIDE_PX = 800  # a fitted image (no width or height given): its longer side
MIN_SHORT_SIDE_SHARE = 0.5  # ... and its shorter side at least this share of it (room for names)

SEGMENT_SITES = ("shoulder_centre", "elbow_centre", "wrist_centre", "hand_end")
WRAP_PULLEY = -2  # mjData.wrap_obj of a pulley: the path is split there


def image_scale(width: int, height: int) -> float:
    """The factor on the pixel sizes given for an 800-pixel image (line widths, text, strips):
    the longer side over 800, but at most twice the shorter side over 800 (so that an image
    half as tall as it is wide draws as an 800 x 800 one does, and a thin strip does not get
    text taller than itself)."""
    return min(max(width, height), MAX_SCALE_ASPECT * min(width, height)) / REFERENCE_SIZE_PX



def _check_size_type(width: object, height: object) -> None:
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 16:
            raise ValueError(f"Image {name} {v!r} must be an integer of at least 16 pixels.")


@dataclass(frozen=True)
class SagittalCamera:
    """Orthographic camera looking along +Y: X (ventral) to the right, Z (cranial) up.

    Attributes:
        centre_m: (3,) world point at the image centre, m (the shoulder centre by default).
        half_extent_m: half the width of the view along the image's shorter side, m.
    """

    centre_m: tuple[float, float, float]
    half_extent_m: float = PAPER_HALF_EXTENT_M

    def __post_init__(self) -> None:
        if not (math.isfinite(self.half_extent_m) and self.half_extent_m > 0):
            raise ValueError(f"Camera half extent {self.half_extent_m!r} m must be a positive "
                             f"number of metres (0.8 frames the whole reach of the limb).")

    @classmethod
    def for_model(cls, model: Model, half_extent_m: float = PAPER_HALF_EXTENT_M
                  ) -> "SagittalCamera":
        """Camera centred on the model's shoulder centre (fixed to the world in every posture)."""
        import mujoco

        m = model.mj_model
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        centre = d.site_xpos[model.site_id("shoulder_centre")]
        return cls(tuple(float(c) for c in centre), float(half_extent_m))

    @classmethod
    def fit(cls, model: Model,
            postures_rad: Sequence[Sequence[float]] | np.ndarray, width: int, height: int, *,
            load_site: str = "hand_end", show_load: bool = True, colour_bar: bool = False,
            label: bool = False, scale_bar: bool = True) -> "SagittalCamera":
        """The camera that frames everything drawn in ``postures_rad`` as large as the image allows.

        The limb as drawn counts: the segments, every muscle path and the load's arrow (the
        H-point, a reference mark at the world origin, is drawn only where it falls in the
        frame). The limb is centred in the image less a free border of ``FIT_MARGIN_PX`` (at
        800 px; it scales with the image, :func:`image_scale`), the colour bar's strip at the
        left, the label's strip at the top and the scale bar's at the bottom when they are
        drawn, so that none covers the limb. Give several postures to frame them all with one
        camera (the frames of a video).

        Args:
            model: the loaded model.
            postures_rad: (3,) one posture or (N, 3) several, rad.
            width, height: image size, pixels.
            load_site, show_load: the load's arrow hangs below this site when shown.
            colour_bar, label, scale_bar: reserve their strips.

        Raises:
            ValueError: a posture outside the joint ranges, an unknown site or an image too
                small to hold the margins.
        """
        extent = _LimbExtent.of(model, postures_rad, image_scale(width, height),
                                load_site=load_site, show_load=show_load)
        left, top, right, bottom = _free_area(image_scale(width, height), colour_bar=colour_bar,
                                              label=label, scale_bar=scale_bar)
        avail_w, avail_h = width - left - right, height - top - bottom
        ppm = extent.pixels_per_m(avail_w, avail_h)
        if ppm is None:
            raise ValueError(f"An image of {width} x {height} pixels is too small to frame the "
                             f"limb beside its margins; give a larger image.")
        row_top = top + 0.5 * (avail_h - extent.height_px(ppm))
        col_mid = left + 0.5 * avail_w
        x, z_top = extent.points_m[:, 0], extent.z_top_m
        centre_x = 0.5 * (float(x.min()) + float(x.max())) - (col_mid - 0.5 * width) / ppm
        centre_z = z_top - (0.5 * height - row_top) / ppm
        shoulder = cls.for_model(model).centre_m
        return cls((centre_x, shoulder[1], centre_z), 0.5 * min(width, height) / ppm)

    def pixels_per_m(self, width: int, height: int) -> float:
        return min(width, height) / (2.0 * self.half_extent_m)

    def half_height_m(self, width: int, height: int) -> float:
        return 0.5 * height / self.pixels_per_m(width, height)

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]], width: int, height: int
                ) -> np.ndarray:
        """See :func:`camera_projection`."""
        p = np.asarray(points_m, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"Points to project need shape (..., 3) (world X, Y, Z in m); got "
                             f"{p.shape}.")
        s = self.pixels_per_m(width, height)
        col = 0.5 * width + (p[..., 0] - self.centre_m[0]) * s - 0.5
        row = 0.5 * height - (p[..., 2] - self.centre_m[2]) * s - 0.5
        return np.stack([col, row], axis=-1)

    def mjv_camera(self) -> mujoco.MjvCamera:
        """The free, orthographic MuJoCo camera of this view (azimuth 90 deg looks along +Y)."""
        import mujoco

        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.centre_m
        cam.azimuth = 90.0
        cam.elevation = 0.0
        cam.distance = CAMERA_DISTANCE_M
        cam.orthographic = 1
        return cam


def _limb_points(model: Model, d: mujoco.MjData, load_id: int, arrow_px: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """World points of the limb as drawn in the posture of ``d`` (after ``mj_forward``): segment
    ends and every muscle path point; and for each the pixels drawn below it (the load's arrow
    under the load site, else 0). The H-point is left out: it is a reference mark, not the
    limb, and in most postures lies well below it."""
    import mujoco

    points = [d.site_xpos[model.site_id(n)] for n in SEGMENT_SITES]
    below = [0.0] * len(points)
    if load_id >= 0:
        points.append(d.site_xpos[load_id])
        below.append(arrow_px)
    xpos = d.wrap_xpos.reshape(-1, 3)
    obj = d.wrap_obj.reshape(-1)
    for name in model.muscle_names:
        t = mujoco.mj_name2id(model.mj_model, mujoco.mjtObj.mjOBJ_TENDON, name)
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        for j in range(adr, adr + num):
            if obj[j] != WRAP_PULLEY:
                points.append(xpos[j])
                below.append(0.0)
    return np.array(points, dtype=float), np.array(below, dtype=float)


def _free_area(scale: float, *, colour_bar: bool, label: bool, scale_bar: bool
               ) -> tuple[float, float, float, float]:
    """(left, top, right, bottom) pixels kept free of the limb at the image's edges at size
    factor ``scale``: the free border and the strips of the colour bar, label and scale bar
    that are drawn."""
    margin = FIT_MARGIN_PX * scale
    return (margin + (COLOUR_BAR_STRIP_PX * scale if colour_bar else 0.0),
            margin + (LABEL_STRIP_PX * scale if label else 0.0), margin,
            margin + (SCALE_BAR_STRIP_PX * scale if scale_bar else 0.0))


@dataclass(frozen=True)
class _LimbExtent:
    """The limb as drawn in some postures, in the sagittal view: its points and the pixels drawn
    below each (the load's arrow)."""

    points_m: np.ndarray  # (N, 3) world points
    below_px: np.ndarray  # (N,) pixels drawn below each point

    @classmethod
    def of(cls, model: Model, postures_rad: Sequence[Sequence[float]] | np.ndarray,
           scale: float, *, load_site: str, show_load: bool) -> "_LimbExtent":
        import mujoco

        q_all = np.atleast_2d(np.asarray(postures_rad, dtype=float))
        load_id = model.site_id(load_site) if show_load else -1
        m = model.mj_model
        d = mujoco.MjData(m)
        points, below = [], []
        for q in q_all:
            d.qpos[:] = model.qpos(model.check_joint_angles(q))
            mujoco.mj_forward(m, d)  # site positions and tendon paths
            p, b = _limb_points(model, d, load_id, LOAD_LENGTH_PX * scale)
            points.append(p)
            below.append(b)
        return cls(np.concatenate(points), np.concatenate(below))

    @property
    def z_top_m(self) -> float:
        return float(self.points_m[:, 2].max())

    @property
    def width_m(self) -> float:
        return max(float(np.ptp(self.points_m[:, 0])), 1e-9)

    def height_px(self, ppm: float) -> float:
        """Rows from the limb's top to its lowest drawn pixel at ``ppm`` pixels per metre."""
        return float(np.max(ppm * (self.z_top_m - self.points_m[:, 2]) + self.below_px))

    def pixels_per_m(self, avail_w: float, avail_h: float) -> float | None:
        """The largest scale at which the limb fits ``avail_w`` x ``avail_h`` pixels, or None if
        it cannot (the arrow alone is taller)."""
        if avail_w <= 0 or avail_h <= 0 or np.any(self.below_px >= avail_h):
            return None
        drop = self.z_top_m - self.points_m[:, 2]
        limits = [avail_w / self.width_m, avail_h / max(float(drop.max()), 1e-9)]
        arrow = (self.below_px > 0) & (drop > 0)  # an arrow needs its length below its site
        limits += list((avail_h - self.below_px[arrow]) / drop[arrow])
        return min(limits)


def fitted_image_size(model: Model, postures_rad: Sequence[Sequence[float]] | np.ndarray,
                      *, width: int | None = None, height: int | None = None,
                      load_site: str = "hand_end", show_load: bool = True,
                      colour_bar: bool = False, label: bool = False, scale_bar: bool = True
                      ) -> tuple[int, int]:
    """An image size fitted to the limb's aspect in ``postures_rad``: ``(width, height)``, pixels.

    With neither given, the longer side is ``IMAGE_LONG_SIDE_PX`` (800); with one given, that one
    is the longer side. The other side just holds the limb (with its margins and strips, as
    :meth:`SagittalCamera.fit` frames it) at the scale the longer side allows, but is at least
    ``MIN_SHORT_SIDE_SHARE`` of it, which leaves room for the muscles' names beside a limb held
    out straight, and so draws as an image of the longer side squared does
    (:func:`image_scale`). Fitted sides are even (H.264 video needs that). With both given,
    they are returned as given.

    Raises:
        ValueError: as :meth:`SagittalCamera.fit`.
    """
    if width is not None and height is not None:
        return int(width), int(height)
    long_side = int(width if width is not None else height if height is not None
                    else IMAGE_LONG_SIDE_PX)
    _check_size_type(long_side, long_side)
    scale = long_side / REFERENCE_SIZE_PX
    extent = _LimbExtent.of(model, postures_rad, scale, load_site=load_site,
                            show_load=show_load)
    left, top, right, bottom = _free_area(scale, colour_bar=colour_bar, label=label,
                                          scale_bar=scale_bar)
    # the shorter side needed when the limb spans the longer one (width, or height)
    ppm_wide = extent.pixels_per_m(long_side - left - right, math.inf)
    ppm_tall = extent.pixels_per_m(math.inf, long_side - top - bottom)
    if ppm_wide is None or ppm_tall is None:
        raise ValueError(f"An image {long_side} pixels on its longer side is too small to frame "
                         f"the limb beside its margins; give a larger image.")
    needed_h = top + bottom + extent.height_px(ppm_wide)
    needed_w = left + right + extent.width_m * ppm_tall
    landscape = (height is None) if (width is None) != (height is None) else needed_h <= long_side
    needed = needed_h if landscape else needed_w
    short = 2 * int(math.ceil(min(max(needed, MIN_SHORT_SIDE_SHARE * long_side), long_side) / 2))
    return (long_side, short) if landscape else (short, long_side)


def camera_projection(points_m: np.ndarray | Sequence[Sequence[float]], camera: SagittalCamera,
                      *, width: int, height: int) -> np.ndarray:
    """Pixel coordinates of world points in an image of ``camera``.

    Args:
        points_m: (..., 3) world positions, m.
        camera: the view (``PostureRenderer.camera``).
        width, height: image size, pixels.

    Returns:
        (..., 2) ``(column, row)`` in pixel-index units: ``image[round(row), round(column)]`` is
        the pixel the point falls in. The depth (Y) does not matter: the view is orthographic.
    """
    return camera.project(points_m, width, height)
