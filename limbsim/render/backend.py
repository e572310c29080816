"""MuJoCo's OpenGL backend (EGL, OSMesa or GLFW) chosen, bound and checked; the largest image it holds.

MuJoCo picks its OpenGL backend from the environment variable ``MUJOCO_GL`` when ``mujoco`` is
first imported, and one process can use only one backend. :func:`select_backend` (called by
:class:`limbsim.render.Renderer`) sets ``MUJOCO_GL`` if ``mujoco`` is not imported yet: the
preferred backend, else ``MUJOCO_GL`` as already set, else EGL, falling back to OSMesa when EGL's
library or devices are missing. If ``mujoco`` is already imported -- ``import limbsim`` imports
it -- it reports the backend in effect; when that is MuJoCo's implicit default (``MUJOCO_GL``
unset: GLFW, which needs a display) and no OpenGL context exists yet, it binds EGL or OSMesa in
its place (:func:`_bind_backend`, the one function that knows where MuJoCo keeps its
``GLContext``). To be sure of a backend, set ``MUJOCO_GL=egl`` or ``MUJOCO_GL=osmesa`` before
starting Python. EGL needs Debian's ``libegl1`` and ``libegl-mesa0`` (or a GPU driver), OSMesa
``libosmesa6``. When none works, :class:`~limbsim.render.errors.RenderError` says which backends
were tried, why each failed and what to install.

MuJoCo renders offscreen into a framebuffer of ``<visual><global offwidth offheight>`` pixels,
which the renderer sets to the image size; OpenGL caps it (16384 pixels a side with Mesa's
llvmpipe): :func:`check_image_size` refuses a larger image with that limit before any drawing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib
import logging
import os
import sys
from typing import Any

import numpy as np

from limbsim.render.errors import RenderError
from limbsim.render.sagittal_camera import _check_size_type

__all__ = ["AUTO_BACKENDS", "BACKENDS", "INSTALL_HINT", "check_image_size", "error_sentence",
           "select_backend"]

logger = logging.getLogger(__name__)

BACKENDS = ("egl", "osmesa", "glfw")
"""Backends :func:`select_backend` accepts (``glfw`` needs a display)."""
AUTO_BACKENDS = ("egl", "osmesa")
"""Offscreen backends tried in this order when none is asked for."""
INSTALL_HINT = ("Install an offscreen OpenGL library: `apt-get install -y libegl1 libegl-mesa0` "
                "(EGL) or `apt-get install -y libosmesa6` (OSMesa), or set MUJOCO_GL to a backend "
                "that works here before starting Python.")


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
    except Exception:  # no working backend: the Renderer reports it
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
