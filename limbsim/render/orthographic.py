"""How tall a free orthographic MuJoCo camera's view is, on every MuJoCo limbsim allows.

MuJoCo reads ``mjModel.vis.global.fovy`` differently for an orthographic free camera depending
on its version (measured here by drawing a box of known size, ``tests/test_orthographic_camera.py``
keeps the check):

- **MuJoCo 4.0**: ``fovy`` is the view's full height in metres (the frustum's half-height is
  ``fovy / 2``, whatever the camera's distance).
- **MuJoCo 4.1 and later**: ``fovy`` is an angle in degrees, and the view's full height is that of
  a perspective camera at the camera's distance: ``2 * distance * tan(fovy / 2)``.

:func:`orthographic_fovy` gives the value that makes a view ``view_height_m`` tall under the
installed MuJoCo, and :func:`check_orthographic_view` reads the frustum MuJoCo actually built
(``scene.camera[0].frustum_top`` is the half-height in metres in both conventions) and refuses a
mismatch, so that a future change of convention is an error rather than a blank image.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco

#: The first MuJoCo release that reads an orthographic free camera's fovy in degrees.
FOVY_IN_DEGREES_SINCE = (4, 1)

#: Relative difference between the asked and the built view height that is still the same view
#: (MuJoCo stores the frustum in float32).
VIEW_HEIGHT_RTOL = 1e-4


def mujoco_version() -> tuple[int, int]:
    """(major, minor) of the installed MuJoCo."""
    import mujoco

    major, minor = mujoco.__version__.split(".")[:2]
    return int(major), int("".join(c for c in minor if c.isdigit()) or 0)


def fovy_in_degrees(version: tuple[int, int] | None = None) -> bool:
    """Whether ``version`` (default: the installed MuJoCo) reads an orthographic fovy in degrees."""
    return (version or mujoco_version()) >= FOVY_IN_DEGREES_SINCE


def orthographic_fovy(view_height_m: float, distance_m: float,
                      version: tuple[int, int] | None = None) -> float:
    """The ``vis.global.fovy`` that makes a free orthographic camera ``distance_m`` from its
    look-at point show a view ``view_height_m`` tall (m) under MuJoCo ``version``."""
    if not (math.isfinite(view_height_m) and view_height_m > 0):
        raise ValueError(f"An orthographic view needs a finite height > 0 m; got {view_height_m!r}.")
    if not (math.isfinite(distance_m) and distance_m > 0):
        raise ValueError(f"An orthographic camera needs a finite distance > 0 m; got "
                         f"{distance_m!r}.")
    if not fovy_in_degrees(version):
        return view_height_m
    return 2.0 * math.degrees(math.atan(0.5 * view_height_m / distance_m))


def check_orthographic_view(scene: mujoco.MjvScene, view_height_m: float) -> None:
    """Raise RuntimeError unless the camera MuJoCo built into ``scene`` (after ``update_scene``)
    is orthographic and ``view_height_m`` tall."""
    cam = scene.camera[0]
    built = float(cam.frustum_top) - float(cam.frustum_bottom)
    if not cam.orthographic or abs(built - view_height_m) > VIEW_HEIGHT_RTOL * view_height_m:
        import mujoco

        raise RuntimeError(
            f"MuJoCo {mujoco.__version__} built a view {built:.6g} m tall "
            f"({'orthographic' if cam.orthographic else 'perspective'}) where limbsim asked for "
            f"an orthographic view {view_height_m:.6g} m tall: this MuJoCo reads the camera's "
            f"fovy in a way limbsim does not know (limbsim.render.orthographic). Install the "
            f"tested version (pip install -c constraints.txt ...) or report it.")
