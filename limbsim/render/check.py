"""The run-time check that a render drew the limb where the camera says it is, and nothing else.

A renderer knows where the limb must appear and where nothing is: it projects the limb's own
points (joint centres, segment ends, muscle path points, mesh vertices) with the camera it asked
MuJoCo for, and it knows the pixel box of every element it drew. After MuJoCo has drawn the
frame, and before anything is written over it, :func:`check_frame` looks at both:

- a projected point of the limb counts as drawn when a pixel within ``PROBE_RADIUS_PX`` of it
  is not background (white); at least ``MIN_DRAWN_SHARE`` of those inside the frame must be;
- a pixel of a grid (``FREE_GRID_PX`` apart) farther than ``FREE_MARGIN_PX`` from every
  element's box must be background: MuJoCo's white backdrop shows there, in at least
  ``MIN_FREE_BACKGROUND_SHARE`` of them.

A blank frame -- MuJoCo reading the camera differently from what limbsim asked (the
orthographic ``fovy`` changed meaning in MuJoCo 4.1), a camera looking away, an OpenGL that
draws nothing -- fails the first; a view of another size or place (a part of the limb magnified
over the whole frame, the backdrop out of view) fails one or the other. :func:`require_drawn`
raises :class:`limbsim.render.errors.BlankRenderError` then, so that such an image is an error rather
than a file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from limbsim.render.errors import BlankRenderError

__all__ = ["FrameCheck", "check_frame", "require_drawn"]

BACKGROUND_MIN = 250  # a pixel with every channel at least this is background (white)
PROBE_RADIUS_PX = 1  # a point is drawn when a pixel this close is not background: the
# projection is exact to well under a pixel (tests/test_render.py), a thin line may be
# anti-aliased into its neighbours
MIN_DRAWN_SHARE = 0.5  # a correct frame draws every point (1.0 measured); half of them on
# background is not the view that was asked for
FREE_MARGIN_PX = 3  # beyond an element's box by this (anti-aliasing, a rounded end), no ink
FREE_GRID_PX = 8  # the free pixels looked at: one every this many pixels each way
MIN_FREE_BACKGROUND_SHARE = 0.9  # of the free pixels looked at (1.0 measured)


@dataclass(frozen=True)
class FrameCheck:
    """What a frame drew where the camera says the limb is, and where it says nothing is.

    Attributes:
        n_points: limb points projected.
        n_in_frame: those that fall inside the image.
        n_drawn: those in the image with a non-background pixel within ``PROBE_RADIUS_PX``.
        n_free: grid pixels away from every drawn element's box.
        n_free_background: those that are background.
    """

    n_points: int
    n_in_frame: int
    n_drawn: int
    n_free: int = 0
    n_free_background: int = 0

    @property
    def share(self) -> float:
        """Drawn share of the limb's points in frame (0 when none is in frame)."""
        return self.n_drawn / self.n_in_frame if self.n_in_frame else 0.0

    @property
    def free_share(self) -> float:
        """Background share of the free pixels looked at (1 when there are none)."""
        return self.n_free_background / self.n_free if self.n_free else 1.0

    @property
    def success(self) -> bool:
        return (self.n_in_frame > 0 and self.share >= MIN_DRAWN_SHARE
                and self.free_share >= MIN_FREE_BACKGROUND_SHARE)


def check_frame(image: np.ndarray, points_px: np.ndarray,
                boxes_px: Sequence[tuple[float, float, float, float]] = ()) -> FrameCheck:
    """Look at ``image`` ((H, W, 3) uint8) where the limb's points ``points_px`` ((N, 2)
    ``(column, row)``, as the renderers' ``project`` gives them) fall, and away from the boxes
    (left, top, right, bottom, pixels) of everything drawn."""
    h, w = image.shape[:2]
    background = (image >= BACKGROUND_MIN).all(axis=-1)
    p = np.asarray(points_px, dtype=float).reshape(-1, 2)
    finite = np.isfinite(p).all(axis=1)
    cols = np.round(p[finite, 0]).astype(int)
    rows = np.round(p[finite, 1]).astype(int)
    inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    padded = np.pad(~background, PROBE_RADIUS_PX)
    near = np.zeros((h, w), dtype=bool)
    for dr in range(2 * PROBE_RADIUS_PX + 1):
        for dc in range(2 * PROBE_RADIUS_PX + 1):
            near |= padded[dr:dr + h, dc:dc + w]
    hits = near[rows[inside], cols[inside]]
    taken = np.zeros((h, w), dtype=bool)
    for left, top, right, bottom in boxes_px:
        if not all(np.isfinite((left, top, right, bottom))):
            continue
        r0, r1 = int(np.floor(top)) - FREE_MARGIN_PX, int(np.ceil(bottom)) + FREE_MARGIN_PX
        c0, c1 = int(np.floor(left)) - FREE_MARGIN_PX, int(np.ceil(right)) + FREE_MARGIN_PX
        taken[max(r0, 0):max(min(r1 + 1, h), 0), max(c0, 0):max(min(c1 + 1, w), 0)] = True
    grid = np.zeros((h, w), dtype=bool)
    grid[FREE_GRID_PX // 2::FREE_GRID_PX, FREE_GRID_PX // 2::FREE_GRID_PX] = True
    free = grid & ~taken
    return FrameCheck(int(len(p)), int(inside.sum()), int(hits.sum()), int(free.sum()),
                      int((free & background).sum()))


def require_drawn(image: np.ndarray, points_px: np.ndarray,
                  boxes_px: Sequence[tuple[float, float, float, float]] = (), *,
                  what: str) -> FrameCheck:
    """:func:`check_frame`, raising :class:`limbsim.render.errors.BlankRenderError` (a
    :class:`~limbsim.render.errors.RenderError`: the command line exits 3) unless it succeeds.

    Args:
        image: the frame as MuJoCo drew it (before titles, bars and labels).
        points_px: (N, 2) projected points of the limb.
        boxes_px: the pixel box of every element drawn.
        what: the renderer and backend, for the message (e.g. "MuJoCo 4.2.0 with the egl
            backend").
    """
    check = check_frame(image, points_px, boxes_px)
    if check.success:
        return check
    if check.n_in_frame == 0:
        found = f"none of the limb's {check.n_points} points falls inside the frame"
    elif check.n_drawn == 0:
        found = f"none of the {check.n_in_frame} points of the limb in the frame is drawn"
    elif check.share < MIN_DRAWN_SHARE:
        found = (f"only {check.n_drawn} of the {check.n_in_frame} points of the limb in the frame "
                 f"are drawn (at least {MIN_DRAWN_SHARE:.0%} must be)")
    else:
        found = (f"where nothing should be, {check.n_free - check.n_free_background} of "
                 f"{check.n_free} pixels looked at are not the white background (at most "
                 f"{1 - MIN_FREE_BACKGROUND_SHARE:.0%} may be)")
    raise BlankRenderError(
        f"{what} did not draw the limb where the camera puts it: {found}, so no image "
        f"was written. MuJoCo or OpenGL drew the view differently from what limbsim asked; "
        f"install the tested versions (pip install -c constraints.txt -e .) or another backend "
        f"(MUJOCO_GL=egl or osmesa), or report it with this message.")
