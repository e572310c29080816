"""The paper's figures drawn by :mod:`limbsim.render`: Table 2's four positions, Fig. 13 and the
elbow-flexion video, written by ``limbsim render --figures DIR`` and ``limbsim reproduce``.

Angles in rad (Table 2's segment angles converted by
:func:`limbsim.models.paper_arm.model.segment_to_joint_angles`); the load in N at the hand's end.
"""

from __future__ import annotations

import contextlib
import logging
import math
from pathlib import Path

import numpy as np

from limbsim.statics.mechanics import downward_load
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import load_model, segment_to_joint_angles
from limbsim.models.paper_arm.paper import TABLE_2_POSITIONS
from limbsim import render
from limbsim.render import ACTIVATION_RANGE, ColorBy
from limbsim.solve.posture_solver import PostureSolver

__all__ = ["FIG13_JOINT_ANGLES_RAD", "PAPER_LOAD_N", "render_paper_figures"]

logger = logging.getLogger(__name__)

FIG13_JOINT_ANGLES_RAD = (0.0, math.pi / 2, 0.0)  # arm hanging, elbow 90 deg, hand in line
PAPER_LOAD_N = 30.0  # the load of Tables 1 and 3, at the hand's end


def render_paper_figures(out_dir: str | Path, *, model: Model | None = None,
                         backend: str | None = None, width: int | None = None,
                         height: int | None = None, video: bool = True,
                         value_range: tuple[float, float] | None = ACTIVATION_RANGE
                         ) -> list[Path]:
    """Write the paper-style images and the flexion video into ``out_dir``.

    Files: ``position_1.png`` ... ``position_4.png`` (Table 2's segment angles, gray muscles,
    the 30 N load's arrow at the hand), ``fig13_elbow90.png`` (arm hanging, elbow 90 deg, hand
    in line; muscles by F02 activation holding 30 N at the hand end, as in Fig. 13) and
    ``elbow_flexion.mp4`` (:func:`limbsim.render.render_flexion_video`). Each image's size
    (unless given) and camera are fitted to its posture
    (:func:`limbsim.render.fitted_image_size`: 800 pixels on the longer side); the activations
    are on the fixed 0-1 scale unless ``value_range`` says otherwise, so that the figure and the
    video frames compare.

    Args:
        out_dir: folder, created if missing.
        model: default the anatomical model.
        backend: OpenGL backend (see :func:`limbsim.render.select_backend`).
        width, height: image size, pixels; a side not given is fitted to each posture.
        video: also write the MP4.
        value_range: the activation colour scale; None for 0 to each image's largest value.

    Returns:
        The paths written.

    Raises:
        RenderError: no OpenGL backend (or no ffmpeg for the video); BlankRenderError when
            MuJoCo draws a frame without the limb (that image and the later ones are not
            written).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = model or load_model()
    written = []
    with contextlib.ExitStack() as stack:
        renderers: dict[tuple[int, int], render.Renderer] = {}

        def renderer(q: np.ndarray, coloured: bool) -> render.Renderer:
            size = render.fitted_image_size(model, q, width=width, height=height,
                                            colour_bar=coloured, label=True)
            if size not in renderers:
                renderers[size] = stack.enter_context(render.Renderer(
                    model, width=size[0], height=size[1], backend=backend))
            return renderers[size]

        for number, pos in TABLE_2_POSITIONS.items():
            q = segment_to_joint_angles([pos.arm_rad, pos.forearm_rad, pos.hand_rad])
            image = renderer(q, False).render(q, label=f"position {number}")
            written.append(render.save_png(image, out / f"position_{number}.png"))
        q = np.array(FIG13_JOINT_ANGLES_RAD)
        sol = PostureSolver(model, objective="F02").solve(q, [downward_load(PAPER_LOAD_N)])
        values = sol.activations if sol.success else np.full(model.n_muscles, np.nan)
        if not sol.success:
            logger.warning("Fig. 13 posture not solved (%s); muscles drawn gray.", sol.message)
        image = renderer(q, True).render(q, color_by=ColorBy.ACTIVATION, values=values,
                                         value_range=value_range,
                                         label=f"elbow 90°, {PAPER_LOAD_N:g} N, F02")
        written.append(render.save_png(image, out / "fig13_elbow90.png"))
    if video:
        written.append(render.render_flexion_video(
            model, out / "elbow_flexion.mp4", load_N=PAPER_LOAD_N, width=width, height=height,
            backend=backend, value_range=value_range).path)
    return written
