"""The renderer: one offscreen renderer of any model, the drawing style an option of it.

:class:`Renderer` draws a posture of any loaded model -- the paper's arm, MyoSuite's myoElbow
and myoArm, an MJCF -- in one of three :class:`Style` s: ``paper`` (the limb as flat black lines
and gray muscles on white, the paper's Figs 7-10; :mod:`limbsim.render.line_figure`),
``shaded`` (the same lines as lit 3D capsules) or ``mujoco`` (the model's own meshes and geoms,
each muscle's tendon coloured by its value; :mod:`limbsim.render.model_geometry`). The default
is ``paper`` for a model the line styles can draw (joint angles and the paper's named sites),
else ``mujoco``. The camera is the style's: the line styles' sagittal camera
(:class:`~limbsim.render.sagittal_camera.SagittalCamera`, fitted to each image unless fixed),
the ``mujoco`` style's :class:`~limbsim.render.views.MujocoView` direction fitted to its
:class:`~limbsim.render.views.Framing`. What the renderer reads of a model is read in one place,
:func:`limbsim.render.posed_model.read_model`.
"""

from __future__ import annotations

import copy
import enum
import logging
import os
import weakref
from pathlib import Path
from typing import Any, Self, Sequence

import numpy as np

from limbsim.render.annotations import PlacedLabel
from limbsim.render.backend import (INSTALL_HINT, _gl_max_size_px, check_image_size,
                                    error_sentence, select_backend)
from limbsim.render.check import FrameCheck
from limbsim.render.colours import ACTIVATION_RANGE, ColorBy, muscle_colours
from limbsim.render.errors import RenderError
from limbsim.render.files import check_image_path, save_image
from limbsim.render.line_figure import MAIN_MUSCLES, LineFigure
from limbsim.render.line_figure import missing as _line_figure_missing
from limbsim.render.model_geometry import ModelGeometry
from limbsim.render.muscle_labels import muscle_label_texts
from limbsim.render.posed_model import Posture, read_model
from limbsim.render.sagittal_camera import SagittalCamera, _check_size_type
from limbsim.render.views import FittedView, Framing, MujocoView
from limbsim.names import enum_option

__all__ = ["Renderer", "Style", "render_image", "render_posture_image"]

logger = logging.getLogger(__name__)


class Style(enum.Enum):
    """How a model is drawn."""

    PAPER = "paper"  # flat black segments, gray muscles on white (the paper's Figs 7-10)
    SHADED = "shaded"  # lit 3D capsules and spheres at their true depths
    MUJOCO = "mujoco"  # the model's own geoms and meshes, MuJoCo's lighting, tendons by value

    @classmethod
    def parse(cls, value: "Style | str") -> "Style":
        return enum_option(cls, value, "style")

    @property
    def draws_lines(self) -> bool:
        """The paper and shaded styles: the limb as lines and dots."""
        return self is not Style.MUJOCO


class Renderer:
    """Offscreen renderer of postures of one model, in any style; a context manager.

    Args:
        model: a loaded model (:func:`limbsim.load_model`: the paper's arm, ``"myoelbow"``,
            ``"myoarm"``, an MJCF).
        width, height: image size, pixels (at least 16).
        backend: ``"egl"``, ``"osmesa"``, ``"glfw"`` or None (see
            :func:`limbsim.render.select_backend`).
        style: the default :class:`Style` of :meth:`render`; None for ``paper`` where the model
            has what the line styles draw (joint angles and the paper's named sites), else
            ``mujoco``.
        camera: line styles: a fixed view for every image (e.g.
            :meth:`SagittalCamera.for_model`, the shoulder +- 0.8 m, which holds every posture);
            default None fits the camera to each image's posture (:meth:`SagittalCamera.fit`).
        view: ``mujoco`` style: the camera's direction (default: along +X, Z up).
        framing: ``mujoco`` style: what the camera is fitted to, :class:`Framing` or its value.

    Attributes:
        backend: the OpenGL backend in use.
        style: the default style.
        camera: the view of the latest image (before the first, a line style's fixed camera or
            :meth:`SagittalCamera.for_model`; None for the ``mujoco`` style);
            :meth:`project` maps world points to its pixels.
        drawn: the latest frame's drawn check (:mod:`limbsim.render.check`).
        labels: the muscle names placed in the latest image.

    Raises:
        RenderError: no OpenGL backend works (the message says what to install).
        ValueError: not a loaded model, a bad size, backend, style, view or framing, a style the
            model cannot be drawn in, or a size larger than this OpenGL's largest framebuffer
            (the message gives the limit).

    Use it in a ``with`` block, or call :meth:`close`: MuJoCo's renderer holds an OpenGL context,
    and under OSMesa an unclosed one raises at interpreter exit.
    """

    def __init__(self, model: Any, *, width: int = 800, height: int = 800,
                 backend: str | None = None, style: Style | str | None = None,
                 camera: SagittalCamera | None = None, view: MujocoView | None = None,
                 framing: Framing | str = Framing.BALANCED) -> None:
        import mujoco

        self._posed = read_model(model)
        self.model = model
        self.framing = Framing.parse(framing)
        self.view = view if view is not None else MujocoView()
        if not isinstance(self.view, MujocoView):
            raise ValueError(f"view must be a MujocoView; got {type(view).__name__}.")
        if camera is not None and not isinstance(camera, SagittalCamera):
            raise ValueError(f"camera must be a SagittalCamera (the line styles' view); got "
                             f"{type(camera).__name__}. The mujoco style takes view=.")
        if style is None:
            style = Style.PAPER if _line_figure_missing(self._posed) is None else Style.MUJOCO
        self.style = self._drawable(Style.parse(style))
        _check_size_type(width, height)
        self.backend = select_backend(backend)
        self.width, self.height = check_image_size(width, height, self.backend)
        limit = _gl_max_size_px(self.backend)
        self._fixed_camera = camera
        m = copy.deepcopy(model.mj_model)  # a private copy: its visual settings are changed
        # MuJoCo's offscreen buffer must hold the image: <visual><global offwidth offheight>.
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), self.width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), self.height)
        self._m, self._d = m, mujoco.MjData(m)
        max_geom = max(LineFigure.max_geom(m), ModelGeometry.max_geom(m))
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
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_FOG",
                     "mjRND_HAZE"):
            self._renderer.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        self._lines: LineFigure | None = None
        self._geometry: ModelGeometry | None = None
        self._latest: LineFigure | ModelGeometry | None = None
        self.camera: SagittalCamera | FittedView | None = (
            self._line_figure().camera if self.style.draws_lines else None)
        logger.info("Renderer %dx%d with the %s backend", self.width, self.height, self.backend)

    # -- lifetime -------------------------------------------------------------------------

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

    # -- styles ---------------------------------------------------------------------------

    def _drawable(self, style: Style) -> Style:
        """``style`` once this model can be drawn in it."""
        if style.draws_lines:
            why = _line_figure_missing(self._posed)
            if why is not None:
                raise ValueError(f"The {style.value} style draws the paper's arm as lines, and "
                                 f"{self._posed.name} cannot be drawn so: {why}. Use "
                                 f"style='mujoco' (the model's own geometry).")
        return style

    def _what(self) -> str:
        import mujoco

        return f"MuJoCo {mujoco.__version__} with the {self.backend} backend"

    def _line_figure(self) -> LineFigure:
        if self._lines is None:
            self._lines = LineFigure(self._posed, self._m, self._d, self._renderer, self.width,
                                     self.height, self._fixed_camera, self._what())
        return self._lines

    def _model_geometry(self) -> ModelGeometry:
        if self._geometry is None:
            self._geometry = ModelGeometry(self._posed, self._m, self._d, self._renderer,
                                           self.width, self.height, self.view, self.framing,
                                           self._what())
        return self._geometry

    # -- input ----------------------------------------------------------------------------

    def qpos(self, posture: Posture) -> np.ndarray:
        """(nq,) ``qpos`` of a posture: a model posed by joint angles (the paper's arm) takes
        its (J,) joint angles, rad; any other model named coordinates (rad or m; the rest at the
        model's default, followers through their couplings), a full (nq,) ``qpos``, or None
        (the model's default).

        Raises:
            ValueError: angles outside the ranges, an unknown coordinate, a value outside its
                range, a ``qpos`` of the wrong length or not finite.
        """
        return self._posed.pose(posture)[0]

    def site_positions(self, posture: Posture, sites: Sequence[str]) -> np.ndarray:
        """(N, 3) world positions, m, of ``sites`` in a posture."""
        import mujoco

        self._d.qpos[:] = self.qpos(posture)
        mujoco.mj_kinematics(self._m, self._d)
        return np.array([self._d.site_xpos[self.model.site_id(s)] for s in sites])

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """(..., 2) ``(column, row)`` pixels of world points in the latest image's view: the
        pixel of a point is ``image[round(row), round(column)]`` (orthographic: depth does not
        matter).

        Raises:
            RuntimeError: nothing has been rendered yet in the ``mujoco`` style.
        """
        if self.camera is None:
            raise RuntimeError("project() needs a rendered image first: call render().")
        return self.camera.project(points_m, self.width, self.height)

    @property
    def drawn(self) -> FrameCheck | None:
        return None if self._latest is None else self._latest.drawn

    @property
    def labels(self) -> tuple[PlacedLabel, ...]:
        return () if self._latest is None else self._latest.labels

    @property
    def labelled(self) -> tuple[str, ...]:
        """The muscles named in the latest image, in the order they were placed."""
        return tuple(p.name for p in self.labels)

    # -- drawing --------------------------------------------------------------------------

    def render(self, posture: Posture = None,
               activations: np.ndarray | Sequence[float] | None = None, *,
               style: Style | str | None = None, color_by: ColorBy | str | None = None,
               values: np.ndarray | Sequence[float] | None = None,
               value_range: tuple[float, float] | None = None, cmap: str = "gray_red",
               loads: Sequence[Any] = (), load_site: str | None = None,
               show_load: bool | None = None, label: str | None = None,
               camera: SagittalCamera | None = None, colour_bar: bool = True,
               scale_bar: bool = True,
               muscle_labels: Sequence[str] | str | None = "auto") -> np.ndarray:
        """Draw one posture.

        Once MuJoCo has drawn the frame, the model's own points (line styles: segment ends,
        joint centres, muscle path points; ``mujoco``: mesh vertices, other geoms' centres, the
        framed muscles' path points) must land on drawn pixels where :meth:`project` puts them
        (:mod:`limbsim.render.check`): a frame without the model raises
        :class:`~limbsim.render.errors.BlankRenderError`. Then the colour bar, the label, the
        scale bar and the muscles' names are written over it
        (:mod:`limbsim.render.annotations`).

        Args:
            posture: see :meth:`qpos` (the paper's arm: (3,) shoulder, elbow, wrist, rad,
                relative to the parent segment).
            activations: (K,) one activation per muscle in ``model.muscle_names`` order:
                shorthand for ``color_by="activation", values=activations`` on the fixed 0-1
                scale (:data:`ACTIVATION_RANGE`) unless ``value_range`` is given.
            style: this image's :class:`Style` (default the renderer's).
            color_by: None, ``"activation"`` or ``"force"``: what ``values`` are. Without
                values the paper style draws gray muscles and the ``mujoco`` style keeps the
                model's own tendon colours.
            values: (K,) one value per muscle (activations, dimensionless, or forces, N); NaN =
                not solved, drawn gray.
            value_range: (low, high) of the colour scale; default ``(0, max(values))``.
                :data:`ACTIVATION_RANGE` (0-1) fixes it so that images compare; values outside
                it get the colour of the nearer end (the bar then says so).
            cmap: ``"gray_red"`` or a matplotlib colour map name.
            loads: ``mujoco`` style: loads with a ``site`` and a ``force_N`` (e.g.
                :class:`~limbsim.statics.mechanics.PointLoad`), each an arrow of fixed
                length from its site along the force.
            load_site, show_load: line styles: the site a load hangs from (default
                ``"hand_end"``), marked by a downward arrow of fixed length unless
                ``show_load`` is False.
            label: text written at the top right.
            camera: line styles: the view of this image (default the renderer's fixed camera,
                else fitted to this posture with room for the colour bar, label and scale bar).
            colour_bar: draw the colour bar at the left (with values only).
            scale_bar: draw a length scale (a round length: 10 cm at 800 px in the paper style)
                at the bottom left.
            muscle_labels: the muscles to name beside their paths: ``"auto"`` (with values, the
                ``MAX_MUSCLE_LABELS`` of largest value above the scale's low end, with their
                values; without, the paper style's :data:`MAIN_MUSCLES` or the ``mujoco``
                style's longest paths in view), a list of names, or None for none.
                :attr:`labelled` says which were drawn (a name with no free place beside its
                path is left out).

        Returns:
            (height, width, 3) uint8 RGB image.

        Raises:
            ValueError: a bad posture, an unknown site, style, colour option or muscle name,
                values of the wrong length or infinite, an option of another style (all checked
                before anything is drawn).
            BlankRenderError: MuJoCo drew a frame without the model.
            RuntimeError: the renderer is closed.
        """
        style = self.style if style is None else self._drawable(Style.parse(style))
        qpos, q = self._posed.pose(posture)
        names = self._posed.muscle_names
        if activations is not None:
            if values is not None or color_by not in (None, ColorBy.ACTIVATION,
                                                      ColorBy.ACTIVATION.value):
                raise ValueError("Give activations=, or values= with color_by=, not both.")
            k = len(names)
            if np.ndim(activations) != 1 or np.shape(activations) != (k,):
                raise ValueError(f"activations need shape ({k},), one per muscle in the order of "
                                 f"model.muscle_names ({', '.join(names[:3])}"
                                 f"{', ...' if k > 3 else ''}); got shape {np.shape(activations)}.")
            values, color_by = activations, ColorBy.ACTIVATION
            value_range = ACTIVATION_RANGE if value_range is None else value_range
        if style.draws_lines:
            if len(loads):
                raise ValueError(f"loads= draws arrows along each force in the mujoco style; "
                                 f"the {style.value} style marks one hanging load with "
                                 f"load_site= and show_load=.")
            load_site = "hand_end" if load_site is None else load_site
            show_load = True if show_load is None else show_load
            colours = muscle_colours(names, values, color_by, value_range=value_range, cmap=cmap)
            named = muscle_label_texts(names, colours, muscle_labels, gray=MAIN_MUSCLES)
            load_id = self.model.site_id(load_site) if show_load else -1
            lines = self._check_open(self._line_figure())
            view = lines.view_for(q, load_site=load_site, show_load=show_load,
                                  colour_bar=colour_bar and colours.color_by is not None,
                                  label=bool(label), scale_bar=scale_bar, camera=camera)
            image = lines.draw(qpos, view, paper=style is Style.PAPER,
                               colours=colours, load_id=load_id, label=label,
                               scale_bar=scale_bar, colour_bar=colour_bar, named=named)
        else:
            given = [n for n, v in (("load_site", load_site), ("show_load", show_load),
                                    ("camera", camera)) if v is not None]
            if given:
                raise ValueError(f"{', '.join(given)} belong to the paper and shaded styles; in "
                                 f"the mujoco style give loads=[PointLoad(site, force_N)] and "
                                 f"the renderer's view= and framing=.")
            if not (muscle_labels is None or isinstance(muscle_labels, str)):
                muscle_label_texts(names, muscle_colours(names), muscle_labels,
                                   gray=())  # unknown names, before drawing
            colours = None
            if values is not None or color_by is not None:
                colours = muscle_colours(names, values, color_by, value_range=value_range,
                                         cmap=cmap)
            geometry = self._model_geometry()
            arrows = geometry.loads(loads)
            self._check_open(geometry)
            image = geometry.draw(qpos, colours, arrows, label=label, colour_bar=colour_bar,
                                  scale_bar=scale_bar, muscle_labels=muscle_labels)
        self._latest = self._lines if style.draws_lines else self._geometry
        self.camera = self._latest.camera
        return image

    def _check_open(self, drawer: LineFigure | ModelGeometry) -> LineFigure | ModelGeometry:
        if self.closed:
            raise RuntimeError("This Renderer is closed; create a new one to render.")
        return drawer


def render_image(model: Any, posture: Posture = None,
                 activations: np.ndarray | Sequence[float] | None = None, *,
                 width: int = 800, height: int = 800, backend: str | None = None,
                 style: Style | str | None = None, view: MujocoView | None = None,
                 framing: Framing | str = Framing.BALANCED, **options: Any) -> np.ndarray:
    """One image of ``model`` at ``posture`` (see :class:`Renderer` and :meth:`Renderer.render`,
    whose keyword options ``options`` are: ``loads``, ``label``, ``color_by``, ...).

    Returns:
        (height, width, 3) uint8 RGB image.

    Raises:
        RenderError: no OpenGL backend works.
        ValueError: bad input (see :class:`Renderer` and its ``render``).
    """
    with Renderer(model, width=width, height=height, backend=backend, style=style, view=view,
                  framing=framing) as r:
        return r.render(posture, activations, **options)


def render_posture_image(model: Any, posture: Posture,
                         activations: np.ndarray | Sequence[float] | None,
                         out_path: str | os.PathLike[str], **options: Any) -> Path:
    """Render ``model`` at ``posture`` (:func:`render_image`, with its options) and write the
    image (PNG or JPEG by its extension).

    The output path is checked before anything is rendered; the file appears complete or not
    at all (:func:`limbsim.render.save_image`).

    Returns:
        The path written.

    Raises:
        ValueError: a bad output path (extension, missing folder, a folder), or bad input to
            :func:`render_image`.
        RenderError: no OpenGL backend works.
    """
    path = check_image_path(out_path)
    return save_image(render_image(model, posture, activations, **options), path)
