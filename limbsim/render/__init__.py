"""Offscreen images and videos of any model's posture, drawn by MuJoCo's OpenGL renderer.

This package is the only part of limbsim that touches OpenGL. One renderer,
:class:`Renderer`, draws any loaded model -- the paper's arm, MyoSuite's ``"myoelbow"`` and
``"myoarm"``, an MJCF -- in one of three styles (:class:`Style`)::

    import numpy as np
    import limbsim
    from limbsim import render

    model = limbsim.load_model()
    q = [0.0, np.pi / 2, 0.0]                                  # joint angles, rad
    sol = limbsim.PostureSolver(model, objective="F02").solve(q, [limbsim.downward_load(30.0)])
    with render.Renderer(model) as r:                          # 800 x 800 px, paper style
        gray = r.render(q)                                     # (800, 800, 3) uint8
        print(r.labelled)                                      # the muscles named in it
        hot = r.render(q, sol.activations)                     # on the fixed 0-1 scale
        lit = r.render(q, style="shaded")
    render.save_image(hot, "renders/elbow90.png")              # .png or .jpg

    arm = limbsim.load_model("myoarm")                         # the mujoco style by default
    render.render_posture_image(arm, {"elbow_flexion_r": np.pi / 2}, None, "myoarm.png")

- ``paper`` (the default for a model with joint angles and the paper's named sites): the limb
  the way the paper's Figs 7-10 draw it, in a sagittal view on white -- segments as thick black
  lines, muscles as gray lines along MuJoCo's tendon paths, joint centres as black dots,
  origins and insertions as gray dots, the H-point as a gray square, a hanging load as a
  downward arrow (:mod:`limbsim.render.line_figure`); ``shaded``: the same as lit 3D capsules.
  Their camera is :class:`SagittalCamera` (:mod:`limbsim.render.sagittal_camera`), fitted to
  each image unless fixed (:meth:`SagittalCamera.for_model`: the shoulder +- 0.8 m); the paper
  figures, the video and ``limbsim render`` without ``--width``/``--height`` also fit the
  image's size to the limb's aspect (:func:`fitted_image_size`).
- ``mujoco`` (the default for any other model): the model's own meshes and geoms with MuJoCo's
  lighting, each muscle's tendon by its value, loads as arrows along their forces
  (:mod:`limbsim.render.model_geometry`); the camera looks along :class:`MujocoView` and is
  fitted to the limb the balanced coordinates move, or to the whole model (:class:`Framing`).

**Colour.** ``activations`` (or ``color_by="activation"`` / ``"force"`` with ``values``) colours
each muscle by its value on a colour map (default gray -> orange -> red, so that an inactive
muscle stays the paper's gray; :mod:`limbsim.render.colours`), on :data:`ACTIVATION_RANGE`
(0-1, the fixed scale on which images compare) for activations, else from 0 to the largest value
unless ``value_range`` is given. Values outside the scale get the nearer end's colour: the bar's
top label then ends in "+"; muscles whose value is NaN (not solved) stay gray and the bar says
so.

**Annotations** (:mod:`limbsim.render.annotations`, text in DejaVu Sans through Pillow): the
colour bar with its end values, any ``label`` at the top right, a scale bar of a round length
at the bottom left, and the names of the main or most active muscles beside their paths
(:mod:`limbsim.render.muscle_labels`), each placed only where nothing is drawn.

**Drawn check.** After MuJoCo has drawn a frame, the model's own points must land on drawn
pixels where the camera projects them (:mod:`limbsim.render.check`); a frame without the limb
-- MuJoCo reading the camera otherwise than limbsim asked, as 4.1 did with the orthographic
``fovy`` -- raises :class:`BlankRenderError` (a :class:`RenderError`: the command line exits 3
with one line) and nothing is written.

**Backend and size** (:mod:`limbsim.render.backend`): :func:`select_backend` chooses EGL or
OSMesa (``MUJOCO_GL``); :func:`check_image_size` refuses a size this OpenGL cannot hold.
**Files** (:mod:`limbsim.render.files`): :func:`save_image` writes PNG or JPEG atomically.
The paper's own figures (Table 2's positions, Fig. 13 and the flexion video,
:func:`render_flexion_video`) are :func:`limbsim.models.paper_arm.figures.render_paper_figures`;
``limbsim render`` is :mod:`limbsim.cli.render`.
"""

from limbsim.render.backend import (AUTO_BACKENDS, BACKENDS, INSTALL_HINT, check_image_size,
                                    error_sentence, select_backend)
from limbsim.render.colours import ACTIVATION_RANGE, MUSCLE_GRAY, ColorBy, MuscleColours, muscle_colours
from limbsim.render.errors import BlankRenderError, RenderError
from limbsim.render.files import _atomic_output  # noqa: F401  (paper_arm.reproduce writes with it)
from limbsim.render.files import IMAGE_FORMATS, check_image_path, save_image, save_png
from limbsim.render.line_figure import (ATTACHMENT_RADIUS_PX, H_POINT_SITE, JOINT_RADIUS_PX,
                                        JOINT_SITES, MAIN_MUSCLES)
from limbsim.render.muscle_labels import (MAX_MUSCLE_LABELS, draw_colour_bar, draw_label,
                                          muscle_label_texts)
from limbsim.render.renderer import Renderer, Style, render_image, render_posture_image
from limbsim.render.sagittal_camera import (COLOUR_BAR_STRIP_PX, FIT_MARGIN_PX, IMAGE_LONG_SIDE_PX,
                                            LABEL_STRIP_PX, MIN_SHORT_SIDE_SHARE,
                                            PAPER_HALF_EXTENT_M, REFERENCE_SIZE_PX,
                                            SCALE_BAR_STRIP_PX, SEGMENT_SITES, SagittalCamera,
                                            camera_projection, fitted_image_size, image_scale)
from limbsim.render.video import FLEXION_ANGLES_DEG, FlexionVideo, render_flexion_video
from limbsim.render.views import FittedView, Framing, MujocoView

__all__ = [
    "ACTIVATION_RANGE",
    "ATTACHMENT_RADIUS_PX",
    "COLOUR_BAR_STRIP_PX",
    "FIT_MARGIN_PX",
    "H_POINT_SITE",
    "IMAGE_LONG_SIDE_PX",
    "JOINT_RADIUS_PX",
    "JOINT_SITES",
    "LABEL_STRIP_PX",
    "MIN_SHORT_SIDE_SHARE",
    "REFERENCE_SIZE_PX",
    "SCALE_BAR_STRIP_PX",
    "AUTO_BACKENDS",
    "BACKENDS",
    "FLEXION_ANGLES_DEG",
    "IMAGE_FORMATS",
    "INSTALL_HINT",
    "MAIN_MUSCLES",
    "MAX_MUSCLE_LABELS",
    "MUSCLE_GRAY",
    "PAPER_HALF_EXTENT_M",
    "SEGMENT_SITES",
    "BlankRenderError",
    "ColorBy",
    "FittedView",
    "FlexionVideo",
    "Framing",
    "MujocoView",
    "MuscleColours",
    "RenderError",
    "Renderer",
    "SagittalCamera",
    "Style",
    "camera_projection",
    "check_image_path",
    "check_image_size",
    "draw_colour_bar",
    "draw_label",
    "error_sentence",
    "fitted_image_size",
    "image_scale",
    "muscle_colours",
    "muscle_label_texts",
    "render_flexion_video",
    "render_image",
    "render_posture_image",
    "save_image",
    "save_png",
    "select_backend",
]
