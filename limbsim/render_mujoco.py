"""Offscreen images of any MuJoCo musculoskeletal model in MuJoCo's geometry, tendons by activation.

Where :mod:`limbsim.render` draws the paper's arm as lines, this module draws any
:class:`~limbsim.model.Model` (an MJCF, an ``MjSpec``, MyoSuite's
``"myoelbow"`` or ``"myoarm"``) the way MuJoCo's own visualiser does: its meshes and geoms with
MuJoCo's lighting, and each muscle's spatial tendon along its computed path, coloured by the
muscle's activation::

    import numpy as np
    from limbsim.musculoskeletal import load_musculoskeletal
    from limbsim.render_mujoco import MusculoskeletalRenderer, render_posture_image

    model = load_musculoskeletal("myoelbow")
    posture = {"r_elbow_flex": np.pi / 2}                    # named coordinates, rad
    with MusculoskeletalRenderer(model, width=800, height=800) as r:
        image = r.render(posture, activations=np.linspace(0, 1, 6))   # (800, 800, 3) uint8
    render_posture_image(model, posture, np.linspace(0, 1, 6), "renders/myoelbow.png")

**What is drawn.** The model's geoms in the groups MuJoCo shows by default (0, 1 and 2), with
their meshes, materials and colours, and its spatial tendons. Geoms of the world body (floors,
furniture, a room: MyoSuite's scene) are left out, as are sites, and the skybox, shadows,
reflections and fog are off; the background is white. The tendon of each muscle on a spatial
tendon takes its activation's colour on the fixed 0-1 scale
(:data:`limbsim.render.ACTIVATION_RANGE`) with the colour map of the paper-arm renders
(:func:`limbsim.render.muscle_colours`: gray at 0, orange, red at 1), drawn at least
``TENDON_RADIUS_PX`` thick, and a colour bar at the left says so; without activations the
tendons keep the model's own colours and no bar is drawn. A muscle whose activation is NaN (not
solved) stays gray. Muscles on fixed tendons or joints have no path, so MuJoCo draws nothing for
them. Each :class:`~limbsim.musculoskeletal_statics.SiteLoad` in ``loads`` is a dark arrow of a
fixed length in pixels from its site along the force. Over the frame go (as in
:mod:`limbsim.render`, through :mod:`limbsim.image_annotations`) the label, a scale bar of a round
length in the image's plane at the bottom left, and the names of the muscles -- the most active
ones, with their activations, or without activations those with the longest paths in view --
beside their tendons. Before that, the framed geometry's own points (mesh vertices, other geoms'
centres, tendon path points) must land on drawn pixels (:mod:`limbsim.render_check`), else
:class:`limbsim.render.BlankRenderError` is raised and nothing is written.

**Camera.** Orthographic, fixed by the model and posture alone (no randomness, no state), so
the same call gives the same bytes. :class:`MujocoView` gives its direction: by default
azimuth 0 and elevation 0 (MuJoCo's free-camera angles), looking along +X with Z up -- for
MyoSuite's models, whose right arm lies at -X and faces -Y, a view of the right side with the
front (ventral, -Y) to the right of the image, like the paper-arm renders. The camera is fitted
to the geometry of :class:`Framing` ``BALANCED`` (default: the bodies the balanced coordinates
move, the body each balanced joint hangs from -- the limb the muscles hold -- and the paths of
the muscles attached only to these bodies) or ``MODEL`` (every body and muscle path): the
vertices of their meshes and the bounding boxes of their other geoms fill the image inside a
free border, clear of the colour bar's strip at the left, the label's at the top and the scale
bar's at the bottom; other geometry may run out of the frame. :meth:`MusculoskeletalRenderer.project` maps world points to
the pixels of the latest image.

**Backend and size.** As :mod:`limbsim.render`: :func:`limbsim.render.select_backend` chooses
EGL or OSMesa (``MUJOCO_GL``), :func:`limbsim.render.check_image_size` refuses a size the OpenGL
cannot hold, the offscreen framebuffer is set to the image size in a private copy of the model,
and :func:`limbsim.render.save_image` writes PNG or JPEG.

**Command line.** ``limbsim render --model MODEL`` (:func:`limbsim.cli.render.model_main`;
without ``--model`` the command draws the paper arm with :mod:`limbsim.render`) takes the
posture and load options of ``limbsim solve --model`` (``--set``, ``--lock``, ``--balance``,
``--add-site``, ``--load``, ``--load-at``, ``--objective``, ``--bounds``;
:mod:`limbsim.cli.any_model` parses them); with
``--color-by activation`` it solves the posture with :class:`limbsim.PostureSolver` and colours
the tendons by the activations, else the model's own colours are kept and nothing is solved.
``--view-azimuth`` and ``--view-elevation`` are degrees. The output path follows the paper
render's rules. A load that cannot be held (exit 2) or a solver failure (exit 4) still writes
the image, with gray tendons; bad input exits 1 before anything is drawn, no OpenGL exits 3.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import logging
import math
import os
import weakref
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from limbsim import render
from limbsim.model import Model
from limbsim.musculoskeletal_statics import SiteLoad
from limbsim.orthographic_camera import check_orthographic_view, orthographic_fovy
from limbsim.image_annotations import Label, PlacedLabel, annotate
from limbsim.render_check import FrameCheck, require_drawn

__all__ = [
    "Framing",
    "MujocoView",
    "MusculoskeletalRenderer",
    "joint_and_site_pixels",
    "render_musculoskeletal",
    "render_posture_image",
]

logger = logging.getLogger(__name__)

TENDON_RADIUS_PX = 1.5  # at 800 px: thinner tendons of the model are widened to this
TENDON_EMISSION = 0.0  # MuJoCo's lighting alone (a material's glow would wash the colours out)
LOAD_LENGTH_PX = 90.0  # at 800 px: the load arrow's length
LOAD_RADIUS_PX = 3.5  # at 800 px
LOAD_RGB = (0.12, 0.12, 0.12)
ARROW_DRAWN_FRACTION = 0.5  # MuJoCo 4.0 draws an mjGEOM_ARROW made by mjv_connector over about
# half the connector's length (measured: 0.48); the connector is made 1 / this long so that
# the arrow drawn is LOAD_LENGTH_PX (tests/test_render_mujoco.py measures it)
MIN_FRAME_PX = 16  # the framed model must get at least this many pixels each way
PROBES_PER_MESH = 200  # mesh vertices the drawn check looks at, per mesh (evenly through it)
DEPTH_MARGIN_M = 0.5  # the camera sits this far in front of the nearest geometry, the
# background this far behind the farthest (orthographic: only the order matters)
HIDDEN_GROUP = 5  # a geom group MuJoCo does not show by default: the world body's geoms go there
DEFAULT_GEOM_GROUPS = (0, 1, 2)  # the groups MuJoCo's visualiser shows by default


Posture = Mapping[str, float] | Sequence[float] | np.ndarray | None
"""Named coordinates ``{name: rad or m}``, a full (nq,) ``qpos``, or None (the default)."""

_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


class Framing(enum.Enum):
    """What the camera is fitted to."""

    BALANCED = "balanced"  # the bodies the balanced coordinates move, those they hang from, and
    # the muscles attached only to these bodies
    MODEL = "model"  # every body (but the world's) and every muscle path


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
class _Camera:
    """A fitted orthographic camera: the world point at the image centre and the scale."""

    lookat_m: np.ndarray  # (3,)
    pixels_per_m: float
    distance_m: float


def _parse_framing(value: Framing | str) -> Framing:
    if isinstance(value, Framing):
        return value
    try:
        return Framing(str(value).lower())
    except ValueError:
        raise ValueError(f"Unknown framing {value!r}; choose one of "
                         f"{', '.join(repr(f.value) for f in Framing)}.") from None


def _moved_bodies(model: Model) -> set[int]:
    """Bodies the balanced coordinates move (with their followers), and those they hang from."""
    m = model.mj_model
    driven = set(model.balanced)
    for coupling in model.couplings:  # drivers come before followers
        if coupling.driver in driven:
            driven.add(coupling.follower)
    joint_bodies = {int(m.jnt_bodyid[model.coordinate(n).joint_id]) for n in driven}
    moved: set[int] = set()
    for b in range(1, m.nbody):  # a parent's id is smaller than its children's
        if b in joint_bodies or int(m.body_parentid[b]) in moved:
            moved.add(b)
    hung_from = {int(m.body_parentid[int(m.jnt_bodyid[model.coordinate(n).joint_id])])
                 for n in model.balanced}
    return (moved | hung_from) - {0}


class MusculoskeletalRenderer(render.ClosingRenderer):
    """Offscreen renderer of one musculoskeletal model in MuJoCo's own geometry; a context manager.

    Args:
        model: from :func:`limbsim.musculoskeletal.load_musculoskeletal`.
        width, height: image size, pixels (at least 16).
        backend: ``"egl"``, ``"osmesa"``, ``"glfw"`` or None (see
            :func:`limbsim.render.select_backend`).
        view: the camera's direction (default: along +X, Z up).
        framing: what the camera is fitted to, :class:`Framing` or its value.

    Raises:
        RenderError: no OpenGL backend works (the message says what to install).
        ValueError: a bad size, backend, view or framing, or a size larger than this OpenGL's
            largest framebuffer (the message gives the limit).

    Use it in a ``with`` block, or call :meth:`close`: MuJoCo's renderer holds an OpenGL context.
    """

    def __init__(self, model: Model, *, width: int = 800, height: int = 800,
                 backend: str | None = None, view: MujocoView | None = None,
                 framing: Framing | str = Framing.BALANCED) -> None:
        if not isinstance(model, Model):
            raise ValueError(f"MusculoskeletalRenderer needs a Model from "
                             f"limbsim.musculoskeletal.load_musculoskeletal; got "
                             f"{type(model).__name__}. The paper's arm renders with "
                             f"limbsim.render.PostureRenderer.")
        self.framing = _parse_framing(framing)
        self.view = view if view is not None else MujocoView()
        if not isinstance(self.view, MujocoView):
            raise ValueError(f"view must be a MujocoView; got {type(view).__name__}.")
        self.backend = render.select_backend(backend)
        self.width, self.height = render.check_image_size(width, height, self.backend)
        self.model = model
        m = copy.deepcopy(model.mj_model)  # private: its visual settings and groups change
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), self.width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), self.height)
        m.geom_group[m.geom_bodyid == 0] = HIDDEN_GROUP  # the world's scenery
        self._m, self._d = m, mujoco.MjData(m)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0
        self._option.geomgroup[list(DEFAULT_GEOM_GROUPS)] = 1
        self._option.sitegroup[:] = 0
        self._scale = min(self.width, self.height) / render.REFERENCE_SIZE_PX
        self._own_width = m.tendon_width.copy()
        self._tendon_of: list[int] = []  # per muscle: its spatial tendon, or -1
        for mu in model.muscles:
            t = -1
            if mu.transmission == "tendon":
                t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, mu.target)
                if t >= 0 and m.tendon_num[t] > 0 and \
                        m.wrap_type[m.tendon_adr[t]] == mujoco.mjtWrap.mjWRAP_JOINT:
                    t = -1  # a fixed tendon: no path to draw
            self._tendon_of.append(int(t))
        shown = np.isin(m.geom_group, DEFAULT_GEOM_GROUPS) & (m.geom_bodyid != 0) \
            & (m.geom_type != mujoco.mjtGeom.mjGEOM_PLANE)
        framed_bodies = (set(range(1, m.nbody)) if self.framing is Framing.MODEL
                         else _moved_bodies(model))
        self._shown_geoms = np.flatnonzero(shown)
        self._framed_geoms = np.array([g for g in self._shown_geoms
                                       if int(m.geom_bodyid[g]) in framed_bodies], dtype=int)
        if self._framed_geoms.size == 0:
            self._framed_geoms = self._shown_geoms
        drawn = [t for t in self._tendon_of if t >= 0]
        if self.framing is Framing.MODEL:
            self._framed_tendons = drawn
        else:  # the muscles whose every attachment site lies on a framed body
            self._framed_tendons = [t for t in drawn if all(
                int(m.site_bodyid[m.wrap_objid[w]]) in framed_bodies
                for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t])
                if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE)]
        self.camera: _Camera | None = None
        self.drawn: FrameCheck | None = None  # the latest frame's check
        self.labels: tuple[PlacedLabel, ...] = ()  # the muscle names of the latest image
        try:
            self._renderer = mujoco.Renderer(m, self.height, self.width,
                                             max_geom=m.ngeom + 2 * m.nwrap + m.ntendon + 64)
        except Exception as e:  # GL errors come as RuntimeError, ImportError, OSError, GLError
            raise render.RenderError(f"MuJoCo could not create a {self.width} x {self.height} "
                                     f"offscreen OpenGL context with the {self.backend} backend: "
                                     f"{render.error_sentence(e)}. {render.INSTALL_HINT}") from None
        self._close = weakref.finalize(self, self._renderer.close)
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_FOG",
                     "mjRND_HAZE"):
            self._renderer.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        logger.info("MusculoskeletalRenderer %dx%d with the %s backend", self.width,
                    self.height, self.backend)

    # -- input ----------------------------------------------------------------------------

    def qpos(self, posture: Posture) -> np.ndarray:
        """(nq,) ``qpos`` of a posture: named coordinates (rad or m; the rest at the model's
        default, followers through their couplings), a full (nq,) ``qpos``, or None (the
        model's default).

        Raises:
            ValueError: as :meth:`Model.qpos`, or a ``qpos`` of the wrong length
                or not finite.
        """
        if posture is None or isinstance(posture, Mapping):
            return self.model.qpos(posture)
        if isinstance(posture, str):
            raise ValueError(f"A posture is a mapping of coordinate names to values or a (nq,) "
                             f"qpos; got the string {posture!r}.")
        nq = self.model.mj_model.nq
        try:
            q = np.array(posture, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"A posture is a mapping of coordinate names to values (rad or m) or "
                             f"a ({nq},) qpos; got {posture!r}.") from None
        if q.shape != (nq,):
            raise ValueError(f"A qpos posture needs shape ({nq},) (the model's nq); got shape "
                             f"{q.shape}. Give named coordinates, e.g. "
                             f"{{{self.model.coordinate_names[0]!r}: 0.5}}, to set only some.")
        if not np.all(np.isfinite(q)):
            bad = np.flatnonzero(~np.isfinite(q)).tolist()
            raise ValueError(f"qpos has non-finite entries at indices {bad}; give finite values.")
        return q

    def _loads(self, loads: Sequence[SiteLoad]) -> list[tuple[int, np.ndarray]]:
        if isinstance(loads, SiteLoad):
            loads = [loads]
        out = []
        for load in loads:
            if not isinstance(load, SiteLoad):
                raise ValueError(f"loads must be SiteLoad(site, force_N) items; got {load!r}.")
            force = np.array(load.force_N)
            norm = float(np.linalg.norm(force))
            if norm > 0.0:  # a zero force has no direction and no arrow
                out.append((self.model.site_id(load.site), force / norm))
        return out

    # -- camera ---------------------------------------------------------------------------

    def _geom_points(self, geoms: np.ndarray) -> np.ndarray:
        """(N, 3) world points whose box holds ``geoms`` as drawn in the current posture: the
        vertices of a mesh, else the 8 corners of the geom's bounding box (``geom_aabb``)."""
        m, d = self._m, self._d
        points = []
        for g in geoms:
            mesh = int(m.geom_dataid[g]) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH else -1
            if mesh >= 0:
                adr, num = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
                local = m.mesh_vert[adr:adr + num]
            else:
                centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
                local = centre + half * _CORNERS
            points.append(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)
        return np.concatenate(points) if points else np.zeros((0, 3))

    def _tendon_points(self, tendons: Sequence[int]) -> np.ndarray:
        """(N, 3) the path points (sites and wrapping tangent points) of ``tendons`` now."""
        d = self._d
        xpos = d.wrap_xpos.reshape(-1, 3)
        rows = [xpos[int(d.ten_wrapadr[t]):int(d.ten_wrapadr[t]) + int(d.ten_wrapnum[t])]
                for t in tendons]
        return np.concatenate(rows) if rows else np.zeros((0, 3))

    def _drawn_points(self) -> np.ndarray:
        """(N, 3) points bounding everything MuJoCo draws now: geoms and muscle tendons."""
        return np.concatenate([self._geom_points(self._shown_geoms),
                               self._tendon_points([t for t in self._tendon_of if t >= 0])])

    def _fit(self, loads: list[tuple[int, np.ndarray]], *, colour_bar: bool,
             label: bool, scale_bar: bool) -> _Camera:
        """The camera framing this posture's framed geometry as large as the image allows."""
        forward, right, up = self.view.axes()
        points = np.concatenate([self._geom_points(self._framed_geoms),
                                 self._tendon_points(self._framed_tendons)])
        if len(points) == 0:
            raise ValueError(f"{self.model.source} has nothing to frame: no geom outside the "
                             f"world body in groups {DEFAULT_GEOM_GROUPS} and no spatial muscle "
                             f"tendon.")
        s, t = points @ right, points @ up
        lo_s, hi_s = float(np.min(s)), float(np.max(s))
        lo_t, hi_t = float(np.min(t)), float(np.max(t))
        margin = render.FIT_MARGIN_PX * self._scale
        left = margin + (render.COLOUR_BAR_STRIP_PX * self._scale if colour_bar else 0.0)
        top = margin + (render.LABEL_STRIP_PX * self._scale if label else 0.0)
        bottom = margin + (render.SCALE_BAR_STRIP_PX * self._scale if scale_bar else 0.0)
        avail_w, avail_h = self.width - left - margin, self.height - top - bottom
        arrow_px = LOAD_LENGTH_PX * self._scale
        # The load arrows extend a fixed number of pixels beyond their sites: keep room for them.
        pad = {"l": 0.0, "r": 0.0, "b": 0.0, "t": 0.0}
        for site, direction in loads:
            ds, dt = float(direction @ right) * arrow_px, float(direction @ up) * arrow_px
            pad["r"], pad["l"] = max(pad["r"], ds), max(pad["l"], -ds)
            pad["t"], pad["b"] = max(pad["t"], dt), max(pad["b"], -dt)
        free_w, free_h = avail_w - pad["l"] - pad["r"], avail_h - pad["t"] - pad["b"]
        if free_w < MIN_FRAME_PX or free_h < MIN_FRAME_PX:
            raise ValueError(f"An image of {self.width} x {self.height} pixels is too small to "
                             f"frame the model beside its margins, colour bar, label and load "
                             f"arrows; give a larger image (400 x 400 pixels or more).")
        ppm = min(free_w / max(hi_s - lo_s, 1e-9), free_h / max(hi_t - lo_t, 1e-9))
        # image-centre coordinates (s, t) so that the framed box sits centred in the free area
        used_w = (hi_s - lo_s) * ppm + pad["l"] + pad["r"]
        used_h = (hi_t - lo_t) * ppm + pad["t"] + pad["b"]
        col_lo = left + 0.5 * (avail_w - used_w) + pad["l"]  # pixel column of lo_s
        row_hi = top + 0.5 * (avail_h - used_h) + pad["t"]  # pixel row of hi_t
        centre_s = lo_s + (0.5 * self.width - col_lo) / ppm
        centre_t = hi_t - (0.5 * self.height - row_hi) / ppm
        depth = self._drawn_points() @ forward
        mid_depth = float(np.median(depth))
        lookat = centre_s * right + centre_t * up + mid_depth * forward
        front = mid_depth - float(np.min(depth))
        return _Camera(lookat, float(ppm), front + DEPTH_MARGIN_M)

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """(..., 2) ``(column, row)`` pixels of world points in the latest image: the pixel of a
        point is ``image[round(row), round(column)]`` (orthographic: depth does not matter).

        Raises:
            RuntimeError: nothing has been rendered yet.
        """
        if self.camera is None:
            raise RuntimeError("project() needs a rendered image first: call render().")
        p = np.asarray(points_m, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"Points to project need shape (..., 3) (world X, Y, Z in m); got "
                             f"{p.shape}.")
        _, right, up = self.view.axes()
        rel = p - self.camera.lookat_m
        col = 0.5 * self.width + (rel @ right) * self.camera.pixels_per_m - 0.5
        row = 0.5 * self.height - (rel @ up) * self.camera.pixels_per_m - 0.5
        return np.stack([col, row], axis=-1)

    # -- drawing --------------------------------------------------------------------------

    def render(self, posture: Posture = None,
               activations: np.ndarray | Sequence[float] | None = None, *,
               loads: Sequence[SiteLoad] = (), label: str | None = None,
               colour_bar: bool = True, scale_bar: bool = True,
               muscle_labels: Sequence[str] | str | None = "auto") -> np.ndarray:
        """Draw one posture.

        Once MuJoCo has drawn the frame, the framed geometry's own points (mesh vertices, the
        centres of other geoms, the framed muscles' path points) must land on drawn pixels
        where :meth:`project` puts them (:mod:`limbsim.render_check`): a frame without the
        model raises :class:`limbsim.render.BlankRenderError`. Then the colour bar, the label,
        the scale bar and the muscles' names are written over it
        (:mod:`limbsim.image_annotations`).

        Args:
            posture: named coordinates ``{name: value}`` (rad or m; the rest at the model's
                default), a full (nq,) ``qpos``, or None for the model's default.
            activations: (K,) one activation per muscle in ``model.muscle_names`` order, on the
                fixed 0-1 scale (NaN = not solved, drawn gray); None keeps the model's own
                tendon colours.
            loads: forces whose arrows are drawn at their sites (fixed length, along the force).
            label: text at the top right.
            colour_bar: draw the activation colour bar at the left (with activations only).
            scale_bar: draw a length scale at the bottom left (a round length in the image's
                plane, :func:`limbsim.image_annotations.scale_bar_length_m`).
            muscle_labels: the muscles to name beside their tendons: ``"auto"`` (with
                activations, the ``render.MAX_MUSCLE_LABELS`` most active, with their
                activations; without, as many of the framed muscles with the longest paths in
                the image), a list of names, or None. :attr:`labelled` says which were drawn.

        Returns:
            (height, width, 3) uint8 RGB image.

        Raises:
            ValueError: a bad posture, activations of the wrong shape or infinite, an unknown
                load site, an unknown muscle name (all checked before anything is drawn).
            limbsim.render.BlankRenderError: MuJoCo drew a frame without the model.
            RuntimeError: the renderer is closed.
        """
        q = self.qpos(posture)
        if not (muscle_labels is None or isinstance(muscle_labels, str)):
            render.muscle_label_texts(self.model.muscle_names, render.muscle_colours(
                self.model.muscle_names), muscle_labels, gray=())  # unknown names, before drawing
        colours = None
        if activations is not None:
            k = len(self.model.muscles)
            if np.ndim(activations) != 1 or np.shape(activations) != (k,):
                raise ValueError(f"activations need shape ({k},), one per muscle in the order of "
                                 f"model.muscle_names ({', '.join(self.model.muscle_names[:3])}"
                                 f"{', ...' if k > 3 else ''}); got shape {np.shape(activations)}.")
            colours = render.muscle_colours(self.model.muscle_names, activations,
                                            render.ColorBy.ACTIVATION,
                                            value_range=render.ACTIVATION_RANGE)
        arrows = self._loads(loads)
        if self.closed:
            raise RuntimeError("This MusculoskeletalRenderer is closed; create a new one to "
                               "render.")
        bar = colours is not None and colour_bar
        m, d = self._m, self._d
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)  # kinematics and tendon paths
        self.camera = cam = self._fit(arrows, colour_bar=bar, label=bool(label),
                                      scale_bar=scale_bar)
        m_per_px = 1.0 / cam.pixels_per_m
        view_height_m = self.height * m_per_px
        m.vis.global_.fovy = orthographic_fovy(view_height_m, cam.distance_m)
        m.tendon_width[:] = self._own_width
        if colours is not None:  # every coloured tendon at least TENDON_RADIUS_PX thick
            least = TENDON_RADIUS_PX * self._scale * m_per_px
            for t in self._tendon_of:
                if t >= 0:
                    m.tendon_width[t] = max(self._own_width[t], least)
        forward, _, _ = self.view.axes()
        behind = self._backdrop_depth(forward, cam)
        m.vis.map.zfar = max(float(m.vis.map.zfar),
                             (cam.distance_m + behind + 1.0) / max(float(m.stat.extent), 1e-9))
        mv = mujoco.MjvCamera()
        mv.type = mujoco.mjtCamera.mjCAMERA_FREE
        mv.lookat[:] = cam.lookat_m
        mv.azimuth = math.degrees(self.view.azimuth_rad)  # MuJoCo's camera angles are degrees
        mv.elevation = math.degrees(self.view.elevation_rad)
        mv.distance = cam.distance_m
        mv.orthographic = 1
        self._renderer.update_scene(d, mv, self._option)
        scene = self._renderer.scene
        check_orthographic_view(scene, view_height_m)
        if colours is not None:
            self._colour_tendons(scene, colours)
        self._add_backdrop(scene, cam, forward, behind)
        for site, direction in arrows:
            self._add_arrow(scene, d.site_xpos[site], direction,
                            LOAD_LENGTH_PX * self._scale * m_per_px / ARROW_DRAWN_FRACTION,
                            LOAD_RADIUS_PX * self._scale * m_per_px)
        image = self._renderer.render()
        self.drawn = require_drawn(image, self.project(self._probe_points()),
                                   self._drawn_boxes(arrows, LOAD_LENGTH_PX * self._scale,
                                                     LOAD_RADIUS_PX * self._scale),
                                   what=f"MuJoCo {mujoco.__version__} with the {self.backend} "
                                        f"backend")
        self.labels = self._annotate(image, colours, bar=bar, label=label,
                                     scale_bar=scale_bar, muscle_labels=muscle_labels)
        return image

    def _drawn_boxes(self, arrows: list[tuple[int, np.ndarray]], arrow_px: float,
                     arrow_radius_px: float) -> list[tuple[float, float, float, float]]:
        """The pixel box (left, top, right, bottom) of everything MuJoCo drew: each shown geom
        (its mesh's vertices or its bounding box's corners), each tendon segment (with its
        width) and each load arrow."""
        m, d = self._m, self._d
        ppm = self.camera.pixels_per_m
        boxes = []

        def box(px: np.ndarray, r: float) -> tuple[float, float, float, float]:
            return (float(px[:, 0].min() - r), float(px[:, 1].min() - r),
                    float(px[:, 0].max() + r), float(px[:, 1].max() + r))

        for g in self._shown_geoms:
            boxes.append(box(self.project(self._geom_points(np.array([g]))), 1.0))
        xpos = d.wrap_xpos.reshape(-1, 3)
        for t in range(m.ntendon):
            adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
            r = float(m.tendon_width[t]) * ppm
            for j in range(adr, adr + num - 1):
                boxes.append(box(self.project(xpos[j:j + 2]), r))
        for site, direction in arrows:
            start = d.site_xpos[site]
            ends = np.array([start, start + direction * arrow_px / ppm])
            boxes.append(box(self.project(ends), render.ARROW_HEAD_WIDTHS * arrow_radius_px))
        return boxes

    @property
    def labelled(self) -> tuple[str, ...]:
        """The muscles named in the latest image, in the order they were placed."""
        return tuple(p.name for p in self.labels)

    def _probe_points(self) -> np.ndarray:
        """(N, 3) world points that must be drawn: the framed meshes' vertices (at most
        ``PROBES_PER_MESH`` of each), the centres of the other framed geoms (inside every
        primitive) and the framed muscles' path points."""
        m, d = self._m, self._d
        points = [self._tendon_points(self._framed_tendons)]
        for g in self._framed_geoms:
            mesh = int(m.geom_dataid[g]) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH else -1
            if mesh >= 0:
                adr, num = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
                local = m.mesh_vert[adr:adr + num:max(1, num // PROBES_PER_MESH)]
                points.append(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)
            else:
                points.append(d.geom_xpos[g][None])
        return np.concatenate(points)

    def _annotate(self, image: np.ndarray, colours: render.MuscleColours | None, *, bar: bool,
                  label: str | None, scale_bar: bool,
                  muscle_labels: Sequence[str] | str | None) -> tuple[PlacedLabel, ...]:
        """Colour bar, label, scale bar and muscle names over the frame; returns the names
        placed."""
        s, ppm = self._scale, self.camera.pixels_per_m
        drawn = [k for k, t in enumerate(self._tendon_of) if t >= 0]
        paths = {k: self.project(self._tendon_points([self._tendon_of[k]])) for k in drawn}
        if muscle_labels == "auto" and colours is None:  # no values: the longest paths in view
            framed = set(self._framed_tendons)
            length = {k: float(np.linalg.norm(np.diff(paths[k], axis=0), axis=1).sum())
                      for k in drawn if self._tendon_of[k] in framed}
            ranked = sorted(length, key=lambda k: -length[k])[:render.MAX_MUSCLE_LABELS]
            muscle_labels = [self.model.muscle_names[k] for k in ranked]
        shown = colours if colours is not None else render.muscle_colours(self.model.muscle_names)
        named = render.muscle_label_texts(self.model.muscle_names, shown, muscle_labels, gray=())
        margin = render.FIT_MARGIN_PX * s
        return tuple(annotate(
            image, s, margin_px=margin, colours=colours if bar else None,
            colour_bar_strip_px=render.COLOUR_BAR_STRIP_PX * s, title=label,
            pixels_per_m=ppm if scale_bar else None,
            scale_bar_bottom_px=margin + 0.5 * render.SCALE_BAR_STRIP_PX * s,
            labels=[Label(text, paths[k], max(1.0, float(self._m.tendon_width[  # a radius
                self._tendon_of[k]]) * ppm), name=self.model.muscle_names[k])
                for k, text in named if k in paths]))

    def _backdrop_depth(self, forward: np.ndarray, cam: _Camera) -> float:
        far = float(np.max((self._drawn_points() - cam.lookat_m) @ forward))
        return max(far, 0.0) + DEPTH_MARGIN_M

    def _colour_tendons(self, scene: mujoco.MjvScene, colours: render.MuscleColours) -> None:
        """Give each muscle's tendon geoms (those MuJoCo added for it) its activation colour."""
        rgb_of = {t: colours.rgb[k] for k, t in enumerate(self._tendon_of) if t >= 0}
        tendon = int(mujoco.mjtObj.mjOBJ_TENDON)
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if int(g.objtype) == tendon and int(g.objid) in rgb_of:
                g.rgba[:] = (*rgb_of[int(g.objid)], 1.0)
                g.emission = TENDON_EMISSION

    def _new_geom(self, scene: mujoco.MjvScene) -> mujoco.MjvGeom:
        if scene.ngeom >= scene.maxgeom:
            raise RuntimeError(f"The scene holds at most {scene.maxgeom} geoms and the model "
                               f"needs more (a bug in limbsim.render_mujoco's geom count).")
        scene.ngeom += 1
        return scene.geoms[scene.ngeom - 1]

    def _add_backdrop(self, scene: mujoco.MjvScene, cam: _Camera, forward: np.ndarray,
                      behind: float) -> None:
        """A white, unlit plate behind everything, facing the camera: the background."""
        _, right, up = self.view.axes()
        half = 2.0 * max(self.width, self.height) / cam.pixels_per_m
        g = self._new_geom(scene)
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_BOX, np.array([half, half, 1e-3]),
                            cam.lookat_m + behind * forward,
                            np.column_stack([right, up, forward]).ravel(),
                            np.array([1.0, 1.0, 1.0, 1.0], dtype=np.float32))
        g.emission = 1.0  # with MuJoCo's ambient and headlight on top it saturates to white
        g.specular = 0.0
        g.reflectance = 0.0

    def _add_arrow(self, scene: mujoco.MjvScene, site_m: np.ndarray, direction: np.ndarray,
                   length_m: float, radius_m: float) -> None:
        g = self._new_geom(scene)
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                            np.eye(3).ravel(), np.array([*LOAD_RGB, 1.0], dtype=np.float32))
        start = np.asarray(site_m, dtype=float)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, radius_m, start,
                             start + length_m * direction)
        g.specular = 0.2


def render_musculoskeletal(model: Model, posture: Posture = None,
                           activations: np.ndarray | Sequence[float] | None = None, *,
                           width: int = 800, height: int = 800, loads: Sequence[SiteLoad] = (),
                           label: str | None = None, backend: str | None = None,
                           view: MujocoView | None = None,
                           framing: Framing | str = Framing.BALANCED) -> np.ndarray:
    """One image of ``model`` at ``posture`` (see :meth:`MusculoskeletalRenderer.render`).

    Returns:
        (height, width, 3) uint8 RGB image.

    Raises:
        RenderError: no OpenGL backend works.
        ValueError: bad input (see :class:`MusculoskeletalRenderer` and its ``render``).
    """
    with MusculoskeletalRenderer(model, width=width, height=height, backend=backend, view=view,
                                 framing=framing) as r:
        return r.render(posture, activations, loads=loads, label=label)


def render_posture_image(model: Model,
                         posture: Posture,
                         activations: np.ndarray | Sequence[float] | None,
                         out_path: str | os.PathLike[str], *, width: int = 800,
                         height: int = 800, loads: Sequence[SiteLoad] = (),
                         label: str | None = None, backend: str | None = None,
                         view: MujocoView | None = None,
                         framing: Framing | str = Framing.BALANCED) -> Path:
    """Render ``model`` at ``posture`` and write the image (PNG or JPEG by its extension).

    The output path is checked before anything is rendered; the file appears complete or not
    at all (:func:`limbsim.render.save_image`).

    Returns:
        The path written.

    Raises:
        ValueError: a bad output path (extension, missing folder, a folder), or bad input to
            :func:`render_musculoskeletal`.
        RenderError: no OpenGL backend works.
    """
    path = render.check_image_path(out_path)
    image = render_musculoskeletal(model, posture, activations, width=width, height=height,
                                   loads=loads, label=label, backend=backend, view=view,
                                   framing=framing)
    return render.save_image(image, path)


def joint_and_site_pixels(r: MusculoskeletalRenderer, model: Model, qpos: np.ndarray,
            sites: Sequence[str]) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """(column, row) pixels of the balanced coordinates' joint anchors and of ``sites``."""
    d = model.new_data()
    d.qpos[:] = qpos
    mujoco.mj_forward(model.mj_model, d)

    def px(point: np.ndarray) -> list[float]:
        return [round(float(c), 2) for c in r.project(point)]

    joints = {n: px(d.xanchor[model.coordinate(n).joint_id]) for n in model.balanced}
    return joints, {s: px(d.site_xpos[model.site_id(s)]) for s in sites}
