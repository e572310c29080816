"""The paper arm's elbow-flexion video: one frame per elbow angle, muscles by activation, as MP4."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from limbsim.render.colours import ColorBy
from limbsim.render.files import _atomic_output, _check_output_path, _ensure_ffmpeg
from limbsim.render.renderer import ACTIVATION_RANGE, Renderer
from limbsim.render.sagittal_camera import SagittalCamera, fitted_image_size

if TYPE_CHECKING:
    from limbsim.model.model import Model

__all__ = ["FLEXION_ANGLES_DEG", "FlexionVideo", "render_flexion_video"]

logger = logging.getLogger(__name__)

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

    Each frame's activations come from :class:`limbsim.solve.posture_solver.PostureSolver` (``objective``,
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

    from limbsim.statics.mechanics import downward_load
    from limbsim.solve.posture_solver import PostureSolver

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
    with Renderer(model, width=width, height=height, backend=backend) as r:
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
