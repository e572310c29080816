"""Offscreen images and videos of a posture, drawn by MuJoCo's OpenGL renderer (EGL or OSMesa).

This is the only module of limbsim that touches OpenGL. It draws the limb the way the paper's
Figs 7-10 do, in a sagittal view on a white background: the segments as thick black lines from
joint centre to joint centre to the hand's end point, the muscles as gray lines along MuJoCo's
computed tendon paths (drawn over the segments, which they hug in horizontal postures), the
joint centres as black dots, origins and insertions as gray dots and the H-point (the world
origin) as a gray square::

    import numpy as np
    import limbsim
    from limbsim import render

    model = limbsim.load_model()
    q = [0.0, np.pi / 2, 0.0]                                  # joint angles, rad
    sol = limbsim.PostureSolver(model, objective="F02").solve(q, [limbsim.downward_load(30.0)])
    with render.PostureRenderer(model) as r:                   # 800 x 800 px
        gray = r.render(q)                                     # (800, 800, 3) uint8
        print(r.labelled)                                      # the muscles named in it
        hot = r.render(q, color_by="activation", values=sol.activations,
                       value_range=render.ACTIVATION_RANGE)   # the fixed 0-1 scale
    render.save_image(hot, "renders/elbow90.png")              # .png or .jpg

The paper's own figures (Table 2's positions, Fig. 13 and the flexion video) are
:func:`limbsim.paper_arm.figures.render_paper_figures`; ``limbsim render`` is
:mod:`limbsim.cli.render`.

**Backend.** MuJoCo picks its OpenGL backend from the environment variable ``MUJOCO_GL`` when
``mujoco`` is first imported, and one process can use only one backend. :func:`select_backend`
(called by :class:`PostureRenderer`) sets ``MUJOCO_GL`` if ``mujoco`` is not imported yet: the
preferred backend, else ``MUJOCO_GL`` as already set, else EGL, falling back to OSMesa when EGL's
library or devices are missing. If ``mujoco`` is already imported -- ``import limbsim`` imports
it -- it reports the backend in effect; when that is MuJoCo's implicit default (``MUJOCO_GL``
unset: GLFW, which needs a display) and no OpenGL context exists yet, it binds EGL or OSMesa in
its place (:func:`_bind_backend`, the one function that knows where MuJoCo keeps its
``GLContext``). To be sure of a backend, set ``MUJOCO_GL=egl`` or ``MUJOCO_GL=osmesa`` before
starting Python. EGL needs Debian's ``libegl1`` and ``libegl-mesa0`` (or a GPU driver), OSMesa
``libosmesa6``. When none works, :class:`RenderError` says which backends were tried, why each
failed and what to install.

**Camera.** :class:`SagittalCamera` (:mod:`limbsim.sagittal_camera`) is an orthographic camera
looking along +Y (from the right side of this right arm) with X (ventral) to the right of the
image and Z (cranial) up. By default it is fitted to each image: it frames a posture as large
as the image allows (:meth:`SagittalCamera.fit`: the segments, muscle paths and load arrow,
inside a free border and clear of the colour bar's strip at the left, the label's strip at the
top and the scale bar's at the bottom); a video uses one camera fitted to all its frames. The
paper figures, the video and ``limbsim render`` without ``--width``/``--height`` also fit the
image's size to the limb's aspect (:func:`fitted_image_size`: 800 pixels on the longer side,
the shorter at least half of it). A fixed camera can be given instead:
:meth:`SagittalCamera.for_model` frames the shoulder centre +- 0.8 m, which holds every posture
of the joint ranges (the limb reaches 0.63 m) and the H-point. :func:`camera_projection` maps
world points to the pixels of a camera. In the paper style every element is drawn at its true
X and Z but at a depth chosen by its layer (segments behind muscles behind dots), which an
orthographic view does not show; the shaded style keeps the true depths and lights the scene.

**Drawn check.** After MuJoCo has drawn a frame, the limb's own points (segment ends, joint
centres, muscle path points) must land on drawn pixels where the camera projects them
(:mod:`limbsim.render_check`); a frame without the limb -- MuJoCo reading the camera otherwise
than limbsim asked, as 4.1 did with the orthographic ``fovy`` -- raises
:class:`BlankRenderError` (a :class:`RenderError`: the command line exits 3 with one line) and
nothing is written.

**Size.** MuJoCo renders offscreen into a framebuffer of ``<visual><global offwidth
offheight>`` pixels, which :class:`PostureRenderer` sets to the image size; OpenGL caps it (16384
pixels a side with Mesa's llvmpipe). A larger image is refused with that limit before any
drawing.

**Colour.** ``color_by="activation"`` or ``"force"`` colours each muscle by its value on a
colour map (default gray -> orange -> red, so that an inactive muscle stays the paper's gray),
scaled from 0 to the largest value unless ``value_range`` is given. :data:`ACTIVATION_RANGE`
(0-1: no activation to full activation) is the fixed scale on which images compare; the paper
figures, the video and ``limbsim render --color-by activation`` use it (``--auto-range`` for
0 to the image's largest value). Values outside the scale get the nearer end's colour: the bar's
top label then ends in "+", and a negative activation -- the passive force exceeding the
total -- is drawn like 0. Under the bar, "max" gives the largest value in the image; muscles
whose value is NaN (not solved) stay gray and the bar says so.

**Annotations** (:mod:`limbsim.image_annotations`, text in DejaVu Sans through Pillow): the
colour bar with its end values, any ``label`` at the top right, a scale bar of a round length
(10 cm at 800 px) at the bottom left, and the names of the main muscles beside their paths
(:data:`MAIN_MUSCLES` with gray muscles; the most active ones, with their values, when
coloured), each joined to its path by a thin line and placed only where nothing is drawn.

Between the two tangent points on a wrapping surface the muscle line is a straight chord, as in
MuJoCo's own visualiser; at 2 mm per pixel the arc's sagitta is 1-2 pixels.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import ctypes.util
import enum
import importlib
import logging
import math
import os
import shutil
import sys
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Self, Sequence

import numpy as np

from limbsim.orthographic_camera import check_orthographic_view, orthographic_fovy
from limbsim.image_annotations import Label, PlacedLabel, annotate
from limbsim.muscle_colours import MUSCLE_GRAY, ColorBy, MuscleColours, muscle_colours
from limbsim.render_errors import BlankRenderError, RenderError
from limbsim.render_check import FrameCheck, require_drawn
from limbsim.sagittal_camera import (  # noqa: F401  (re-exported: render.py is their entry)
    CAMERA_DISTANCE_M, COLOUR_BAR_STRIP_PX, FIT_MARGIN_PX, IMAGE_LONG_SIDE_PX, LABEL_STRIP_PX,
    LOAD_LENGTH_PX, MAX_SCALE_ASPECT, MIN_SHORT_SIDE_SHARE, PAPER_HALF_EXTENT_M,
    REFERENCE_SIZE_PX, SCALE_BAR_STRIP_PX, SEGMENT_SITES, WRAP_PULLEY, SagittalCamera,
    _check_size_type, _limb_points, camera_projection, fitted_image_size, image_scale)

if TYPE_CHECKING:  # mujoco is imported only after select_backend has set MUJOCO_GL
    import mujoco

    from limbsim.model import Model

__all__ = [
    "ACTIVATION_RANGE",
    "AUTO_BACKENDS",
    "BACKENDS",
    "FLEXION_ANGLES_DEG",
    "IMAGE_FORMATS",
    "INSTALL_HINT",
    "MAIN_MUSCLES",
    "MAX_MUSCLE_LABELS",
    "MUSCLE_GRAY",
    "PAPER_HALF_EXTENT_M",
    "BlankRenderError",
    "ColorBy",
    "FlexionVideo",
    "MuscleColours",
    "PostureRenderer",
    "RenderError",
    "SagittalCamera",
    "Style",
    "camera_projection",
    "check_image_path",
    "check_image_size",
    "draw_colour_bar",
    "draw_label",
    "fitted_image_size",
    "image_scale",
    "muscle_colours",
    "muscle_label_texts",
    "render_flexion_video",
    "save_image",
    "save_png",
    "select_backend",
]

logger = logging.getLogger(__name__)

BACKENDS = ("egl", "osmesa", "glfw")
"""Backends :func:`select_backend` accepts (``glfw`` needs a display)."""
AUTO_BACKENDS = ("egl", "osmesa")
"""Offscreen backends tried in this order when none is asked for."""
INSTALL_HINT = ("Install an offscreen OpenGL library: `apt-get install -y libegl1 libegl-mesa0` "
                "(EGL) or `apt-get install -y libosmesa6` (OSMesa), or set MUJOCO_GL to a backend "
                "that works here before starting Python.")

BACKDROP_DEPTH_M = 1.0  # a white box this far behind the shoulder is the background

# Sizes in pixels of an 800-pixel image (they scale with the image).
SEGMENT_RADIUS_PX = 3.5
MUSCLE_RADIUS_PX = 1.0
COLOURED_MUSCLE_RADIUS_PX = 1.6
JOINT_RADIUS_PX = 6.5
ATTACHMENT_RADIUS_PX = 2.6
H_POINT_HALF_PX = 6.0
LOAD_RADIUS_PX = 2.2
MIN_LINE_RADIUS_PX = 0.5  # lines stay at least 1 pixel wide and dots 1.5 in small images
MIN_DOT_RADIUS_PX = 0.75
ARROW_HEAD_WIDTHS = 3.0  # an arrow's head reaches this many shaft radii from its axis

MAIN_MUSCLES = ("BIClong", "BRA", "BRD", "TRIlong", "ECRL", "FCU")
"""Muscles named in an image with gray muscles: the paper's main elbow flexors (biceps long head,
brachialis, brachioradialis), its elbow extensor (triceps long head) and a wrist extensor and
flexor (Table 3's rows 1, 5, 2, 3, 8 and 12)."""
MAX_MUSCLE_LABELS = 6  # an image coloured by value names its most active muscles, at most this many

ACTIVATION_RANGE = (0.0, 1.0)
"""The fixed activation colour scale (no activation to full activation): images on it compare."""
IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}
"""Image file extensions :func:`save_image` writes, and the format each names."""
JPEG_QUALITY = 95

BLACK = (0.0, 0.0, 0.0)
WHITE = (1.0, 1.0, 1.0)
DOT_GRAY = (0.42, 0.42, 0.42)
H_POINT_GRAY = (0.5, 0.5, 0.5)
BONE = (0.72, 0.66, 0.55)  # the shaded style's segments

# Paper style: depth of each layer in front of the backdrop (metres in front of the shoulder's
# plane, larger = nearer the camera). The orthographic view keeps X and Z, so depth only orders.
# The muscles lie over the segments: in a horizontal posture their paths run within a few
# millimetres of the bone line, and a thick black segment drawn over them would hide them.
LAYER_SEGMENT_M = -0.2
LAYER_MUSCLE_M = -0.15
LAYER_MUSCLE_STEP_M = 0.006  # a more active muscle is drawn over a less active one
LAYER_ATTACHMENT_M = 0.0
LAYER_JOINT_M = 0.1
LAYER_MARK_M = 0.15  # H-point and load

JOINT_SITES = ("shoulder_centre", "elbow_centre", "wrist_centre")
H_POINT_SITE = "h_point"


class Style(enum.Enum):
    """How the limb is drawn."""

    PAPER = "paper"  # flat black segments, gray muscles on white (the paper's Figs 7-10)
    SHADED = "shaded"  # lit 3D capsules and spheres at their true depths

    @classmethod
    def parse(cls, value: "Style | str") -> "Style":
        if isinstance(value, cls):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            raise ValueError(f"Unknown style {value!r}; choose one of "
                             f"{', '.join(s.value for s in cls)}.") from None


# ------------------------------------------------------------------------------------------
# Backend
# ------------------------------------------------------------------------------------------


def _probe_library(backend: str) -> str | None:
    """Why ``backend`` cannot work here (cheap checks with ctypes), or None if it may.

    Loading a library with ctypes does not choose PyOpenGL's platform, so a failed probe leaves
    the other backend possible.
    """
    platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform and backend in AUTO_BACKENDS and platform != backend:
        return (f"PYOPENGL_PLATFORM={platform} forces another OpenGL platform (unset it or set "
                f"it to {backend})")
    if backend == "egl":
        try:
            lib = ctypes.CDLL("libEGL.so.1")
        except OSError as e:
            return f"libEGL.so.1 cannot be loaded ({e})"
        try:
            lib.eglGetProcAddress.restype = ctypes.c_void_p
            lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
            address = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
            if not address:
                return "libEGL has no eglQueryDevicesEXT (no headless EGL)"
            query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.c_void_p,
                                     ctypes.POINTER(ctypes.c_int))(address)
            count = ctypes.c_int(0)
            if not query(0, None, ctypes.byref(count)) or count.value < 1:
                return "EGL finds no rendering device (is libegl-mesa0 or a GPU driver installed?)"
        except (AttributeError, OSError) as e:
            return f"EGL device query failed ({e})"
        return None
    if backend == "osmesa":
        name = ctypes.util.find_library("OSMesa")
        if name is None:
            return "libOSMesa is not installed"
        try:
            ctypes.CDLL(name)
        except OSError as e:
            return f"{name} cannot be loaded ({e})"
        return None
    return None  # glfw: needs a display; nothing cheap to check


def _gl_context_module() -> Any:
    """MuJoCo's module that binds ``GLContext`` from MUJOCO_GL at import (MuJoCo 3.x-4.x)."""
    try:
        return importlib.import_module("mujoco.rendering.classic.gl_context")
    except ImportError:
        return importlib.import_module("mujoco.gl_context")


def _backend_in_effect() -> tuple[str, str]:
    """(backend of mujoco's GLContext or "none", MUJOCO_GL as it was when mujoco was imported)."""
    module = _gl_context_module()
    cls = getattr(module, "GLContext", None)
    origin = getattr(cls, "__module__", "") or ""
    backend = "none"
    for name in ("egl", "osmesa", "glfw", "cgl", "wgl"):
        if origin == f"mujoco.{name}" or origin.startswith(f"mujoco.{name}."):
            backend = name
    chosen = str(getattr(module, "_MUJOCO_GL", os.environ.get("MUJOCO_GL", ""))).strip().lower()
    return backend, chosen


def _bind_backend(backend: str) -> None:
    """Make MuJoCo's Renderer use ``backend`` although mujoco was imported with another.

    Version-sensitive: MuJoCo's ``Renderer`` looks up ``gl_context.GLContext`` each time it is
    created, so rebinding that name (and the copies in ``mujoco`` and ``mujoco.gl_context``)
    switches the backend. Only valid before PyOpenGL is imported, since PyOpenGL fixes its
    platform then.
    """
    os.environ["MUJOCO_GL"] = backend
    try:
        cls = importlib.import_module(f"mujoco.{backend}").GLContext
    except (ImportError, AttributeError, OSError, RuntimeError) as e:
        raise RenderError(f"MuJoCo's {backend} backend failed to load: {error_sentence(e)}. "
                          f"{INSTALL_HINT}") from None
    for target in (_gl_context_module(), sys.modules.get("mujoco"),
                   sys.modules.get("mujoco.gl_context")):
        if target is not None:
            target.GLContext = cls


def error_sentence(e: BaseException) -> str:
    """``Type: message`` without the message's own final full stop, for a sentence that goes on
    (PyOpenGL's "... before calling." would otherwise read "before calling.. Install")."""
    return f"{type(e).__name__}: {str(e).rstrip(' .')}"


def select_backend(preferred: str | None = None) -> str:
    """Choose MuJoCo's OpenGL backend, or report the one in effect; returns its name.

    Args:
        preferred: ``"egl"``, ``"osmesa"`` or ``"glfw"``; None for ``MUJOCO_GL`` if set, else
            EGL, else OSMesa.

    Returns:
        The backend MuJoCo will use in this process.

    Raises:
        ValueError: ``preferred`` is not a known backend.
        RenderError: no backend can work here (the message lists each one tried, why it failed
            and what to install), or mujoco already uses a different backend in this process.
    """
    backend = _select_backend(preferred)
    if backend == "osmesa":  # also when MUJOCO_GL=osmesa chose it: MuJoCo's OSMesa GLContext,
        # made without libOSMesa, fails half-built and its __del__ prints "Exception ignored"
        reason = _probe_library(backend)
        if reason is not None:
            raise _no_backend_error({backend: reason})
    return backend


def _select_backend(preferred: str | None) -> str:
    if preferred is not None:
        preferred = str(preferred).strip().lower()
        if preferred not in BACKENDS:
            raise ValueError(f"Unknown OpenGL backend {preferred!r}; choose one of "
                             f"{', '.join(BACKENDS)} (or None to pick the first that works).")
    from limbsim.mujoco_import import REJECTED_MUJOCO_GL

    if preferred is None and REJECTED_MUJOCO_GL is not None:
        raise RenderError(f"MUJOCO_GL={REJECTED_MUJOCO_GL!r} is not a backend MuJoCo knows (it "
                          f"refused it at import); set MUJOCO_GL to egl or osmesa, unset it, or "
                          f"pass a backend ({', '.join(BACKENDS)}). {INSTALL_HINT}")
    gl_imported = "OpenGL" in sys.modules  # PyOpenGL's platform is fixed once it is imported

    if "mujoco" in sys.modules:
        effect, chosen = _backend_in_effect()
        if preferred is None and chosen and effect != "none":
            return effect  # the user set MUJOCO_GL before importing mujoco
        if preferred is not None and effect == preferred:
            return effect
        if preferred is None and effect in AUTO_BACKENDS:
            return effect
        if gl_imported:
            if preferred is None:
                if effect != "none":
                    return effect
                raise RenderError(f"MuJoCo has no OpenGL backend in this process (MUJOCO_GL="
                                  f"{chosen or 'unset'} failed to load) and OpenGL is already "
                                  f"initialised, so none can be chosen now. Start a new process "
                                  f"with MUJOCO_GL=egl or MUJOCO_GL=osmesa. {INSTALL_HINT}")
            raise RenderError(f"This process already renders with MuJoCo's {effect} backend, "
                              f"and a process can use only one; {preferred!r} needs a new "
                              f"process started with MUJOCO_GL={preferred}.")
        candidates = [preferred] if preferred else list(AUTO_BACKENDS)
        tried = {}
        for backend in candidates:
            reason = _probe_library(backend)
            if reason is None:
                _bind_backend(backend)
                logger.info("OpenGL backend %s bound after mujoco was imported (MUJOCO_GL was "
                            "%r then).", backend, chosen)
                return backend
            tried[backend] = reason
        raise _no_backend_error(tried)

    if preferred is not None:
        reason = _probe_library(preferred)
        if reason is not None:
            raise _no_backend_error({preferred: reason})
        os.environ["MUJOCO_GL"] = preferred
        return preferred
    current = os.environ.get("MUJOCO_GL", "").strip().lower()
    if current:
        return current  # the user's choice; mujoco reports any problem with it
    if not sys.platform.startswith("linux"):
        return "default"  # macOS and Windows: MuJoCo's own choice (CGL, WGL or GLFW)
    tried = {}
    for backend in AUTO_BACKENDS:
        reason = _probe_library(backend)
        if reason is None:
            os.environ["MUJOCO_GL"] = backend
            return backend
        tried[backend] = reason
    raise _no_backend_error(tried)


_GL_MAX_SIZE_PX: dict[str, int | None] = {}


def _gl_max_size_px(backend: str) -> int | None:
    """The largest image side, pixels, this process's OpenGL can render, or None if unknown.

    Asked once per backend with a 16 x 16 context: the smaller of GL_MAX_RENDERBUFFER_SIZE and
    GL_MAX_VIEWPORT_DIMS (MuJoCo renders offscreen into a renderbuffer). A backend that cannot
    make even that context answers None, and the renderer's own error then says what to install.
    """
    if backend in _GL_MAX_SIZE_PX:
        return _GL_MAX_SIZE_PX[backend]
    import mujoco

    limit = None
    try:
        context = mujoco.GLContext(16, 16)
    except Exception:  # no working backend: PostureRenderer reports it
        return None
    try:
        context.make_current()
        from OpenGL import GL

        renderbuffer = int(GL.glGetIntegerv(GL.GL_MAX_RENDERBUFFER_SIZE))
        viewport = [int(v) for v in np.asarray(GL.glGetIntegerv(GL.GL_MAX_VIEWPORT_DIMS)).ravel()]
        limit = min([renderbuffer, *viewport])
        limit = limit if limit > 0 else None
    except Exception as e:  # an OpenGL without these queries: no limit known
        logger.info("OpenGL size limits unknown (%s: %s)", type(e).__name__, e)
    finally:
        context.free()
    _GL_MAX_SIZE_PX[backend] = limit
    return limit


def check_image_size(width: int, height: int, backend: str) -> tuple[int, int]:
    """``(width, height)`` as ints once an image of that size can be rendered with ``backend``.

    Args:
        width, height: image size, pixels (integers of at least 16).
        backend: the OpenGL backend in use (from :func:`select_backend`).

    Raises:
        ValueError: a size that is not an integer of at least 16 pixels, or larger than this
            OpenGL's largest framebuffer (the message gives the limit).
    """
    _check_size_type(width, height)
    w, h = int(width), int(height)
    limit = _gl_max_size_px(backend)
    if limit is not None and max(w, h) > limit:
        raise ValueError(f"An image of {w} x {h} pixels is larger than "
                         f"the {backend} OpenGL here can render: at most {limit} "
                         f"pixels a side (GL_MAX_RENDERBUFFER_SIZE / GL_MAX_VIEWPORT_DIMS). "
                         f"Give --width and --height of at most {limit} (width= and height= "
                         f"in Python); limbsim sets MuJoCo's <visual><global offwidth "
                         f"offheight> to the image size itself.")
    return w, h


def _no_backend_error(tried: dict[str, str]) -> RenderError:
    listing = "; ".join(f"{b}: {why}" for b, why in tried.items())
    return RenderError(f"No OpenGL backend for offscreen rendering works here (tried {listing}). "
                       f"{INSTALL_HINT}")


# ------------------------------------------------------------------------------------------
# Annotations: drawn over the frame with Pillow (limbsim.image_annotations)
# ------------------------------------------------------------------------------------------


def draw_colour_bar(image: np.ndarray, colours: MuscleColours, scale: float | None = None
                    ) -> None:
    """Draw the colour bar of ``colours`` into an (H, W, 3) uint8 image in place, at its left
    edge, sized for the image (keep ``COLOUR_BAR_STRIP_PX`` at 800 px free there); nothing when
    ``colours`` has no ``color_by``. ``scale``: the size factor (default the image's shorter
    side over 800)."""
    from limbsim.image_annotations import draw_colour_bar as draw

    draw(image, colours, min(image.shape[:2]) / REFERENCE_SIZE_PX if scale is None else scale)


def draw_label(image: np.ndarray, text: str, scale: float | None = None) -> None:
    """Write ``text`` at the top right of an (H, W, 3) uint8 image in place, sized for the image
    (keep ``LABEL_STRIP_PX`` free there). ``scale``: as for :func:`draw_colour_bar`."""
    from limbsim.image_annotations import draw_title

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


# ------------------------------------------------------------------------------------------
# Renderer
# ------------------------------------------------------------------------------------------


class ClosingRenderer:
    """A renderer as a context manager: ``close()`` (or leaving the ``with`` block) frees its
    OpenGL context once. Subclasses set ``self._close``, a :class:`weakref.finalize` that frees it."""

    _close: Any

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Free the OpenGL context (safe to call twice)."""
        self._close()

    @property
    def closed(self) -> bool:
        return not self._close.alive


class PostureRenderer(ClosingRenderer):
    """Offscreen renderer of postures of one model; a context manager.

    Args:
        model: the loaded model.
        width, height: image size, pixels.
        backend: ``"egl"``, ``"osmesa"``, ``"glfw"`` or None (see :func:`select_backend`).
        camera: a fixed view for every image (e.g. :meth:`SagittalCamera.for_model`, the
            shoulder +- 0.8 m, which holds every posture); default None fits the camera to
            each image's posture (:meth:`SagittalCamera.fit`).

    Attributes:
        backend: the OpenGL backend in use.
        camera: the view of the latest image (before the first, the fixed camera or
            :meth:`SagittalCamera.for_model`); :meth:`project` maps world points to its pixels.

    Raises:
        RenderError: no OpenGL backend works (the message says what to install).
        ValueError: a bad size or backend name, or a size larger than this OpenGL's largest
            framebuffer (the message gives the limit).

    Use it in a ``with`` block, or call :meth:`close`: MuJoCo's renderer holds an OpenGL context,
    and under OSMesa an unclosed one raises at interpreter exit.
    """

    def __init__(self, model: Model, *, width: int = 800, height: int = 800,
                 backend: str | None = None, camera: SagittalCamera | None = None) -> None:
        _check_size_type(width, height)
        self.backend = select_backend(backend)
        import mujoco

        self.model = model
        self.width, self.height = check_image_size(width, height, self.backend)
        limit = _gl_max_size_px(self.backend)
        self._fixed_camera = camera
        self.camera = camera or SagittalCamera.for_model(model)
        m = copy.deepcopy(model.mj_model)  # a private copy: its visual settings are changed
        # MuJoCo's offscreen buffer must hold the image: <visual><global offwidth offheight>.
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), self.width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), self.height)
        m.vis.headlight.ambient[:] = 0.0  # shaded style (the paper style has no lights): MuJoCo
        m.light_diffuse[:] = 0.45  # adds an ambient 0.3 of its own, and the key light is 0.7
        m.vis.headlight.diffuse[:] = 0.3
        m.vis.headlight.specular[:] = 0.1
        self._m = m
        self._d = mujoco.MjData(m)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0  # the model's own geoms, sites and tendons are hidden:
        self._option.sitegroup[:] = 0  # every element is a custom geom added below
        self._option.tendongroup[:] = 0
        self._use_camera(self.camera)
        self._scale = image_scale(self.width, self.height)
        self.drawn: FrameCheck | None = None  # the latest frame's check
        self._extents: list[tuple[np.ndarray, float]] = []  # each element drawn: points, radius
        self.labels: tuple[PlacedLabel, ...] = ()  # the muscle names of the latest image
        self._tendon_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, n)
                            for n in model.muscle_names]
        max_geom = 2 * m.nwrap + 2 * m.ntendon + 64
        try:
            self._renderer = mujoco.Renderer(m, self.height, self.width, max_geom=max_geom)
        except Exception as e:  # GL errors come as RuntimeError, ImportError, OSError, GLError
            if limit is not None:  # the backend works (it answered the size query)
                gib = self.width * self.height * (4 * 8 + 8) / 2**30
                raise RenderError(f"MuJoCo could not make a {self.width} x {self.height} "
                                  f"offscreen framebuffer with the {self.backend} backend "
                                  f"({type(e).__name__}: {e}). The backend works; at this "
                                  f"size the framebuffer needs about {gib:.1f} GiB (4x "
                                  f"multisampling) and OpenGL allows at most {limit} pixels a "
                                  f"side: give a smaller --width and --height.") from None
            raise RenderError(f"MuJoCo could not create an offscreen OpenGL context with the "
                              f"{self.backend} backend: {error_sentence(e)}. "
                              f"{INSTALL_HINT}") from None
        self._close = weakref.finalize(self, self._renderer.close)  # also at interpreter exit
        scene = self._renderer.scene
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_FOG",
                     "mjRND_HAZE"):
            scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        self._emission = 1.0 - self._unlit_ambient()
        logger.info("PostureRenderer %dx%d with the %s backend", self.width, self.height,
                    self.backend)

    def _use_camera(self, camera: SagittalCamera) -> None:
        """Point MuJoCo's camera, its frustum and the pixel-sized widths at ``camera``'s view."""
        self.camera = camera
        self._view_height_m = 2.0 * camera.half_height_m(self.width, self.height)
        self._m.vis.global_.fovy = orthographic_fovy(self._view_height_m, CAMERA_DISTANCE_M)
        self._mjv_camera = camera.mjv_camera()
        self._px = 1.0 / camera.pixels_per_m(self.width, self.height)  # m per pixel

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """(..., 2) ``(column, row)`` pixels of world points in the latest image's view (see
        :func:`camera_projection`)."""
        return self.camera.project(points_m, self.width, self.height)

    def site_positions(self, joint_angles_rad: Sequence[float] | np.ndarray,
                       sites: Sequence[str]) -> np.ndarray:
        """(N, 3) world positions, m, of ``sites`` in a posture."""
        import mujoco

        self._d.qpos[:] = self.model.qpos(joint_angles_rad)
        mujoco.mj_kinematics(self._m, self._d)
        return np.array([self._d.site_xpos[self.model.site_id(s)] for s in sites])

    def render(self, joint_angles_rad: Sequence[float] | np.ndarray, *,
               style: Style | str = Style.PAPER, color_by: ColorBy | str | None = None,
               values: np.ndarray | Sequence[float] | None = None,
               value_range: tuple[float, float] | None = None, cmap: str = "gray_red",
               load_site: str = "hand_end", show_load: bool = True,
               label: str | None = None, camera: SagittalCamera | None = None,
               scale_bar: bool = True,
               muscle_labels: Sequence[str] | str | None = "auto") -> np.ndarray:
        """Draw one posture.

        The camera is, in this order: ``camera``; the renderer's fixed camera; else fitted to
        this posture (:meth:`SagittalCamera.fit`, with room for the colour bar, label and scale
        bar), so that the limb fills the image. :attr:`camera` is then the view used.

        Once MuJoCo has drawn the frame, the limb's own points (segment ends, joint centres,
        muscle path points) must land on drawn pixels where :meth:`project` puts them
        (:mod:`limbsim.render_check`): a frame without the limb raises
        :class:`BlankRenderError`. Then the colour bar, the label, the scale bar and the
        muscles' names are written over it (:mod:`limbsim.image_annotations`).

        Args:
            joint_angles_rad: (3,) shoulder, elbow, wrist, rad, relative to the parent segment.
            style: :attr:`Style.PAPER` (flat, the paper's figures) or :attr:`Style.SHADED`.
            color_by: None (gray muscles), ``"activation"`` or ``"force"``.
            values: (K,) one value per muscle in ``model.muscle_names`` order (activations,
                dimensionless, or forces, N); NaN = not solved, drawn gray.
            value_range: (low, high) of the colour scale; default ``(0, max(values))``.
                :data:`ACTIVATION_RANGE` (0-1) fixes it so that images compare; values outside
                it get the colour of the nearer end (the bar then says so).
            cmap: ``"gray_red"`` or a matplotlib colour map name.
            load_site: site the load hangs from (marked by a downward arrow of fixed length).
            show_load: draw that arrow.
            label: text written at the top right.
            camera: the view of this image (see above).
            scale_bar: draw a length scale (10 cm at 800 px) at the bottom left.
            muscle_labels: the muscles to name beside their paths: ``"auto"`` (with colours, the
                ``MAX_MUSCLE_LABELS`` of largest value above 0, with their values; gray, the
                :data:`MAIN_MUSCLES`), a list of names, or None for none. :attr:`labelled` says
                which were drawn (a name with no free place beside its path is left out).

        Returns:
            (height, width, 3) uint8 RGB image.

        Raises:
            ValueError: joint angles outside the ranges, an unknown site, style, colour option
                or muscle name, or values of the wrong length (checked before anything is
                drawn).
            BlankRenderError: MuJoCo drew a frame without the limb.
            RuntimeError: the renderer is closed.
        """
        import mujoco

        q = self.model.check_joint_angles(joint_angles_rad)
        style = Style.parse(style)
        colours = muscle_colours(self.model.muscle_names, values, color_by,
                                 value_range=value_range, cmap=cmap)
        named = muscle_label_texts(self.model.muscle_names, colours, muscle_labels,
                                   gray=MAIN_MUSCLES)
        load_id = self.model.site_id(load_site) if show_load else -1
        if self.closed:
            raise RuntimeError("This PostureRenderer is closed; create a new one to render.")
        view = camera or self._fixed_camera or SagittalCamera.fit(
            self.model, q, self.width, self.height, load_site=load_site, show_load=show_load,
            colour_bar=colours.color_by is not None, label=bool(label), scale_bar=scale_bar)
        self._use_camera(view)
        m, d = self._m, self._d
        d.qpos[:] = self.model.qpos(q)
        mujoco.mj_forward(m, d)  # kinematics and tendon paths (wrap points)
        self._renderer.update_scene(d, self._mjv_camera, self._option)
        scene = self._renderer.scene
        check_orthographic_view(scene, self._view_height_m)
        paper = style is Style.PAPER
        if paper:
            scene.nlight = 0  # flat colours: geoms show only their emission (= rgba)
        self._draw_limb(scene, colours, paper=paper, load_id=load_id)
        image = self._renderer.render()
        limb, _ = _limb_points(self.model, d, -1, 0.0)
        ppm = self.camera.pixels_per_m(self.width, self.height)
        boxes = []
        for points, radius in self._extents:
            px, r = self.project(points), radius * ppm
            boxes.append((px[:, 0].min() - r, px[:, 1].min() - r, px[:, 0].max() + r,
                          px[:, 1].max() + r))
        self.drawn = require_drawn(image, self.project(limb), boxes, what=self._what())
        self.labels = self._annotate(image, colours, label=label, scale_bar=scale_bar,
                                     named=named)
        return image

    @property
    def labelled(self) -> tuple[str, ...]:
        """The muscles named in the latest image, in the order they were placed."""
        return tuple(p.name for p in self.labels)

    def _what(self) -> str:
        import mujoco

        return f"MuJoCo {mujoco.__version__} with the {self.backend} backend"

    def _muscle_path_px(self, k: int) -> np.ndarray:
        """(N, 2) pixels of muscle ``k``'s path in the latest posture (pulleys left out)."""
        d = self._d
        t = self._tendon_ids[k]
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        obj = d.wrap_obj.reshape(-1)[adr:adr + num]
        return self.project(d.wrap_xpos.reshape(-1, 3)[adr:adr + num][obj != WRAP_PULLEY])

    def _annotate(self, image: np.ndarray, colours: MuscleColours, *, label: str | None,
                  scale_bar: bool, named: Sequence[tuple[int, str]]
                  ) -> tuple[PlacedLabel, ...]:
        """Colour bar, label, scale bar and muscle names over the frame; returns the names
        placed."""
        s = self._scale
        radius = max((COLOURED_MUSCLE_RADIUS_PX if colours.color_by is not None
                      else MUSCLE_RADIUS_PX) * s, MIN_LINE_RADIUS_PX)
        margin = FIT_MARGIN_PX * s
        ppm = self.camera.pixels_per_m(self.width, self.height)
        return tuple(annotate(
            image, s, margin_px=margin, colours=colours,
            colour_bar_strip_px=COLOUR_BAR_STRIP_PX * s, title=label,
            pixels_per_m=ppm if scale_bar else None,
            scale_bar_bottom_px=margin + 0.5 * SCALE_BAR_STRIP_PX * s,
            labels=[Label(text, self._muscle_path_px(k), radius, name=self.model.muscle_names[k])
                    for k, text in named]))

    # -- drawing ------------------------------------------------------------------------------

    def _unlit_ambient(self) -> float:
        """The share of a geom's colour MuJoCo shows with no light and no emission.

        MuJoCo's renderer adds a fixed ambient term (0.3 in MuJoCo 4.0) even to a scene without
        lights, so a geom of colour c shows c * (emission + ambient). Measured once, by drawing
        a white box, so that the paper style's flat colours come out exactly as given.
        """
        import mujoco

        self._d.qpos[:] = self._m.qpos0
        mujoco.mj_kinematics(self._m, self._d)
        self._renderer.update_scene(self._d, self._mjv_camera, self._option)
        scene = self._renderer.scene
        check_orthographic_view(scene, self._view_height_m)
        scene.nlight = 0
        scene.ngeom = 0
        self._add(scene, mujoco.mjtGeom.mjGEOM_BOX, WHITE, paper=True, emission=0.0,
                  size=(50.0, 0.01, 50.0), pos=self.camera.centre_m)
        level = float(np.median(self._renderer.render())) / 255.0
        return min(round(level, 2), 1.0)

    def _add(self, scene: mujoco.MjvScene, kind: int, rgb: Sequence[float], *, paper: bool,
             size: Sequence[float] = (0.0, 0.0, 0.0), pos: Sequence[float] | None = None,
             ends: tuple[np.ndarray, np.ndarray] | None = None, width: float = 0.0,
             emission: float | None = None) -> None:
        import mujoco

        if scene.ngeom >= scene.maxgeom:
            raise RuntimeError(f"The scene holds at most {scene.maxgeom} geoms; the limb needs "
                               f"more (a bug in limbsim.render's geom count).")
        g = scene.geoms[scene.ngeom]
        rgba = np.array([*rgb, 1.0], dtype=np.float32)
        mujoco.mjv_initGeom(g, kind, np.asarray(size, dtype=float),
                            np.asarray(pos if pos is not None else np.zeros(3), dtype=float),
                            np.eye(3).ravel(), rgba)
        if ends is not None:
            mujoco.mjv_connector(g, kind, width, np.asarray(ends[0], float),
                                 np.asarray(ends[1], float))
        if ends is not None:  # where it is drawn, for the drawn check (an arrow's head is wider)
            reach = width * (ARROW_HEAD_WIDTHS if kind == mujoco.mjtGeom.mjGEOM_ARROW else 1.0)
            self._extents.append((np.array(ends, dtype=float), float(reach)))
        elif size[0] < 10.0:  # not the backdrop
            self._extents.append((np.asarray(pos, dtype=float)[None], float(max(size))))
        if emission is None:
            emission = self._emission if paper else 0.0
        g.emission = emission
        g.specular = 0.0 if paper else 0.25
        g.shininess = 0.3
        g.reflectance = 0.0
        scene.ngeom += 1

    def _draw_limb(self, scene: mujoco.MjvScene, colours: MuscleColours, *, paper: bool,
                   load_id: int) -> None:
        import mujoco

        G = mujoco.mjtGeom
        d, px, s = self._d, self._px, self._scale
        y0 = self.camera.centre_m[1]

        def at(p: np.ndarray, layer: float) -> np.ndarray:
            """The paper style puts a layer at a fixed depth (Y); the view keeps X and Z."""
            if not paper:
                return np.asarray(p, dtype=float)
            return np.array([p[0], y0 - layer, p[2]])

        def site(name: str) -> np.ndarray:
            return d.site_xpos[self.model.site_id(name)]

        self._extents = []
        # the background: a white box behind everything, unlit colour in both styles
        self._add(scene, G.mjGEOM_BOX, WHITE, paper=True,
                  size=(50.0, 0.01, 50.0), pos=(self.camera.centre_m[0], y0 + BACKDROP_DEPTH_M,
                                                self.camera.centre_m[2]))

        # muscles, least active first so that active ones are drawn over them
        coloured = colours.color_by is not None

        def line(radius_px: float) -> float:  # m; at least 1 pixel wide in a small image
            return max(radius_px * s, MIN_LINE_RADIUS_PX) * px

        def dot(radius_px: float) -> float:
            return max(radius_px * s, MIN_DOT_RADIUS_PX) * px

        radius = line(COLOURED_MUSCLE_RADIUS_PX if coloured else MUSCLE_RADIUS_PX)
        order = np.arange(len(self._tendon_ids))
        if colours.values is not None:
            order = np.argsort(np.nan_to_num(colours.values, nan=-np.inf), kind="stable")
        xpos = d.wrap_xpos.reshape(-1, 3)
        obj = d.wrap_obj.reshape(-1)
        ends = []
        for rank, k in enumerate(order):
            t = self._tendon_ids[k]
            adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
            layer = LAYER_MUSCLE_M + rank * LAYER_MUSCLE_STEP_M
            for j in range(adr, adr + num - 1):
                if obj[j] == WRAP_PULLEY or obj[j + 1] == WRAP_PULLEY:
                    continue
                a, b = at(xpos[j], layer), at(xpos[j + 1], layer)
                if np.linalg.norm(b - a) > 1e-9:
                    self._add(scene, G.mjGEOM_CAPSULE, colours.rgb[k], paper=paper,
                              ends=(a, b), width=radius)
            ends += [xpos[adr], xpos[adr + num - 1]]  # origin and insertion

        for p in ends:
            self._add(scene, G.mjGEOM_SPHERE, DOT_GRAY, paper=paper,
                      size=(dot(ATTACHMENT_RADIUS_PX), 0, 0), pos=at(p, LAYER_ATTACHMENT_M))

        points = [site(n) for n in SEGMENT_SITES]
        for a, b in zip(points[:-1], points[1:]):
            self._add(scene, G.mjGEOM_CAPSULE, BLACK if paper else BONE, paper=paper,
                      ends=(at(a, LAYER_SEGMENT_M), at(b, LAYER_SEGMENT_M)),
                      width=line(SEGMENT_RADIUS_PX))
        for n in JOINT_SITES:
            self._add(scene, G.mjGEOM_SPHERE, BLACK if paper else (0.1, 0.1, 0.1), paper=paper,
                      size=(dot(JOINT_RADIUS_PX), 0, 0), pos=at(site(n), LAYER_JOINT_M))

        half = dot(H_POINT_HALF_PX)
        self._add(scene, G.mjGEOM_BOX, H_POINT_GRAY, paper=paper, size=(half, half, half),
                  pos=at(site(H_POINT_SITE), LAYER_MARK_M))

        if load_id >= 0:
            top = at(d.site_xpos[load_id], LAYER_MARK_M)
            tip = top - np.array([0.0, 0.0, LOAD_LENGTH_PX * s * px])
            self._add(scene, G.mjGEOM_ARROW, BLACK if paper else (0.7, 0.1, 0.1), paper=paper,
                      ends=(top, tip), width=line(LOAD_RADIUS_PX))


# ------------------------------------------------------------------------------------------
# Files: PNG, MP4, the paper's figures
# ------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _atomic_output(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; moved onto ``path`` once complete.

    The writer writes the temporary file; when it returns, the file is flushed to disk and
    ``os.replace``-d onto ``path`` in one step. If it fails or the process dies part way,
    ``path`` keeps what it held before (nothing, or the previous complete file), and the
    temporary name (``.<stem>.<pid>.partial<suffix>``, hidden) does not look finished. The
    suffix is kept because ffmpeg chooses the container from it. Creates the folder.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        try:
            os.replace(tmp, path)
        except OSError as e:  # name the file asked for, not the temporary one
            raise OSError(e.errno, e.strerror, str(path)) from None
    finally:
        tmp.unlink(missing_ok=True)


def _check_output_path(path: str | os.PathLike[str], *, suffixes: Sequence[str] | None = None,
                      what: str = "file", example: str = "elbow90.png") -> Path:
    """``path`` as a Path once it can be written: a file name in an existing folder.

    The folder is not created (as ``limbsim batch`` does not create it): a typing mistake in
    a folder name would otherwise scatter files silently.

    Args:
        path: the file to write.
        suffixes: the allowed extensions (lower case, with the dot), or None for any.
        what: what the file is, for the messages.
        example: a file name to suggest.

    Raises:
        ValueError: an empty name, an existing folder, an extension not in ``suffixes`` or a
            folder that does not exist (the message names it).
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise ValueError(f"The {what} name is empty; give a file name such as {example}.")
    p = Path(text)
    if p.is_dir():
        raise ValueError(f"cannot write {text!r}: it is a folder; give the {what}'s name "
                         f"inside it, e.g. "
                         f"{str(p / example)!r}.")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ValueError(f"{text!r} has the extension {p.suffix!r}; the {what} must end in "
                         f"{', '.join(suffixes[:-1])} or {suffixes[-1]} (the format follows "
                         f"the extension).")
    if not p.parent.is_dir():
        raise ValueError(f"The folder of {text!r} does not exist; create {str(p.parent)!r} "
                         f"first.")
    return p


def check_image_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path once :func:`save_image` can write it: a ``.png``, ``.jpg`` or
    ``.jpeg`` file name in an existing folder (check it before rendering).

    Raises:
        ValueError: an empty name, a folder, another extension or a missing folder.
    """
    return _check_output_path(path, suffixes=tuple(IMAGE_FORMATS), what="image file")


def save_image(image: np.ndarray, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 image in the format its extension names (:data:`IMAGE_FORMATS`:
    ``.png``, or ``.jpg``/``.jpeg`` at quality 95), with Pillow through mediapy.

    The file appears complete or not at all (written under a temporary name, then renamed);
    its folder must exist. The same image gives the same bytes.

    Raises:
        ValueError: a bad image, an unknown extension, a missing folder or an empty name.
    """
    import mediapy

    a = np.asarray(image)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"An image to save needs shape (H, W, 3) and dtype uint8; got shape "
                         f"{a.shape} and dtype {a.dtype}.")
    path = check_image_path(path)
    fmt = IMAGE_FORMATS[path.suffix.lower()]
    options = {"quality": JPEG_QUALITY} if fmt == "JPEG" else {}
    with _atomic_output(path) as tmp:
        mediapy.write_image(tmp, a, fmt=fmt, **options)
    return path


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 image as PNG to a ``.png`` path (see :func:`save_image`).

    Raises:
        ValueError: ``path`` does not end in ``.png`` (:func:`save_image` writes JPEG), or as
            :func:`save_image`.
    """
    if Path(path).suffix.lower() != ".png":
        raise ValueError(f"save_png writes PNG, and {str(path)!r} does not end in .png; use "
                         f"save_image for {', '.join(IMAGE_FORMATS)}.")
    return save_image(image, path)


def _ensure_ffmpeg() -> None:
    """Point mediapy at an ffmpeg: the one on PATH, else imageio-ffmpeg's bundled binary."""
    import mediapy

    if shutil.which("ffmpeg"):
        return
    try:
        import imageio_ffmpeg
    except ImportError:
        raise RenderError("Writing MP4 needs ffmpeg, and none is on PATH; `apt-get install -y "
                          "ffmpeg` or `pip install imageio-ffmpeg`.") from None
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


FLEXION_ANGLES_DEG = np.linspace(0.0, 140.0, 71)  # 2-degree steps: 3.55 s at 20 fps
FLEXION_ANGLES_DEG.flags.writeable = False


@dataclass(frozen=True)
class FlexionVideo:
    """The elbow-flexion video and the activations in it.

    Attributes:
        path: the MP4 file.
        joint_angles_rad: (N, 3) posture of each frame, rad.
        activations: (N, K) activation of each muscle per frame; NaN where not solved.
        success: (N,) whether each frame's posture was solved (failed frames are gray).
        value_range: (low, high) of the colour scale shared by all frames.
        fps: frames per second.
    """

    path: Path
    joint_angles_rad: np.ndarray
    activations: np.ndarray
    success: np.ndarray
    value_range: tuple[float, float]
    fps: float

    @property
    def n_failed(self) -> int:
        return int((~self.success).sum())

    @property
    def duration_s(self) -> float:
        return len(self.success) / self.fps


def render_flexion_video(model: Model, path: str | Path, *,
                         angles_deg: np.ndarray | Sequence[float] = FLEXION_ANGLES_DEG,
                         load_N: float = 30.0, load_site: str = "hand_end", fps: float = 20.0,
                         shoulder_deg: float = 0.0, wrist_deg: float = 0.0,
                         objective: str = "F02", width: int | None = None,
                         height: int | None = None, backend: str | None = None,
                         value_range: tuple[float, float] | None = ACTIVATION_RANGE
                         ) -> FlexionVideo:
    """MP4 of the elbow flexing through ``angles_deg`` holding the load, muscles by activation.

    Each frame's activations come from :class:`limbsim.solve.PostureSolver` (``objective``,
    default F02) with ``load_N`` hanging at ``load_site``; the colour scale is shared by all
    frames (default the fixed 0-1 :data:`ACTIVATION_RANGE`), and so is the camera, fitted to
    every frame's posture at once. A posture that is not solved is drawn with gray muscles
    and "NOT SOLVED", and is logged as a warning.

    Args:
        model: the loaded model.
        path: the MP4 file to write.
        angles_deg: elbow angles of the frames, degrees (default 0-140 in 2-degree steps).
        load_N: weight at ``load_site``, N.
        load_site: where it hangs.
        fps: frames per second (71 frames at 20 fps last 3.55 s).
        shoulder_deg, wrist_deg: the fixed shoulder and wrist angles, degrees.
        objective: force-sharing objective.
        width, height: frame size, pixels (even numbers suit H.264); a side not given is
            fitted to the limb over all frames (:func:`fitted_image_size`).
        backend: OpenGL backend (see :func:`select_backend`).
        value_range: (low, high) of the colour scale; None for 0 to the sweep's largest
            activation.

    Raises:
        ValueError: an angle outside the joint ranges, a bad fps or load, a missing folder.
        RenderError: no OpenGL backend or no ffmpeg.
    """
    import mediapy

    from limbsim.mechanics import downward_load
    from limbsim.solve import PostureSolver

    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"Frame-per-second value {fps!r} is invalid; give a positive number.")
    path = _check_output_path(path, what="video file", example="elbow_flexion.mp4")
    elbow = np.radians(np.asarray(angles_deg, dtype=float).reshape(-1))
    if elbow.size == 0:
        raise ValueError("angles_deg is empty; give the elbow angles of the frames in degrees.")
    q_all = np.stack([np.full_like(elbow, math.radians(shoulder_deg)), elbow,
                      np.full_like(elbow, math.radians(wrist_deg))], axis=1)
    for q in q_all:
        model.check_joint_angles(q)
    loads = [downward_load(load_N, load_site)] if load_N > 0 else []
    solver = PostureSolver(model, objective=objective)
    activations = np.full((len(q_all), model.n_muscles), np.nan)
    success = np.zeros(len(q_all), dtype=bool)
    for i, q in enumerate(q_all):
        sol = solver.solve(q, loads)
        success[i] = sol.success
        if sol.success:
            activations[i] = sol.activations
    if not success.all():
        logger.warning("Not solved at elbow %s deg (drawn gray): %s",
                       ", ".join(f"{a:.1f}" for a in np.degrees(elbow[~success])),
                       "the muscles cannot hold the load there")
    if value_range is None:
        finite = activations[np.isfinite(activations)]
        high = float(finite.max()) if finite.size else 1.0
        value_range = (0.0, high if high > 0.0 else 1.0)
    value_range = (float(value_range[0]), float(value_range[1]))
    width, height = fitted_image_size(model, q_all, width=width, height=height,
                                      load_site=load_site, show_load=load_N > 0,
                                      colour_bar=True, label=True)
    camera = SagittalCamera.fit(model, q_all, width, height, load_site=load_site,
                                show_load=load_N > 0, colour_bar=True, label=True)
    frames = []
    with PostureRenderer(model, width=width, height=height, backend=backend) as r:
        for i, q in enumerate(q_all):
            label = f"elbow {math.degrees(q[1]):.0f}°, {load_N:g} N"
            if not success[i]:
                label += ", not solved"
            frames.append(r.render(q, color_by=ColorBy.ACTIVATION, values=activations[i],
                                   value_range=value_range, load_site=load_site,
                                   show_load=load_N > 0, label=label, camera=camera))
    _ensure_ffmpeg()
    with _atomic_output(path) as tmp:  # a killed ffmpeg leaves no truncated MP4 at path
        mediapy.write_video(tmp, frames, fps=fps)
    return FlexionVideo(path, q_all, activations, success, value_range, float(fps))


if __name__ == "__main__":  # the command is limbsim.cli's; this module draws
    sys.exit("python -m limbsim.render is now `limbsim render ...` (or python -m limbsim.cli "
             "render ...), with the same options.")
