"""Recorded motions: reading them, their filtered kinematics, and their inverse dynamics.

The foundations of static optimisation over a motion (issue #22), model-agnostic: everything takes
a plain ``mujoco.MjModel`` whose hinge and slide joints are the coordinates a motion names.

* :mod:`~limbsim.motion.motion_file`: OpenSim ``.mot``/``.sto``, CSV, Parquet in (checked) and
  ``.sto`` out; :class:`Motion` in rad and m.
* :mod:`~limbsim.motion.kinematics`: OpenSim's low-pass (padding, 3rd-order Butterworth forward
  and backward) and quintic-spline speeds and accelerations; resampling.
* :mod:`~limbsim.motion.external_loads`: forces and moments at a site or a body's point, constant
  or over time.
* :mod:`~limbsim.motion.inverse_dynamics`: ``mj_inverse`` per frame with the loads' ``J^T f``;
  owns the sign convention.
* :mod:`~limbsim.motion.muscle_velocity`: MuJoCo's muscle curves with force-velocity, over frames.
* :mod:`~limbsim.motion.frame_sharing`: the dual Newton over frames, warm-started.
* :mod:`~limbsim.motion.static_optimisation`: :func:`solve_motion` -> :class:`MotionSolution`.
* :mod:`~limbsim.motion.motion_reactions`: every frame's joint reactions (``reactions=True``).
* :mod:`~limbsim.motion.motion_fatigue`: 3CC-r residual capacity over a solved motion, per muscle or joint.
* :mod:`~limbsim.motion.motion_outputs`: netCDF, OpenSim ``.sto``, the plot and the video.
* :mod:`~limbsim.motion.motion_chunks`: long motions in chunks, parts on disk, one netCDF.

Example::

    model = mujoco.MjModel.from_xml_path("arm26.xml")
    motion = read_motion("arm26_InverseKinematics.mot", model)
    kin = compute_kinematics(motion, lowpass_hz=6.0)
    result = compute_inverse_dynamics(model, kin)
    result.column("r_elbow_flex")  # N·m per frame
"""

from limbsim.motion.coordinates import CoordinateKind, Follower, ModelCoordinates
from limbsim.motion.external_loads import ExternalLoad, LoadFrame, read_external_loads
from limbsim.motion.inverse_dynamics import (InverseDynamics, MotionPass,
                                             compute_inverse_dynamics, motion_pass)
from limbsim.motion.kinematics import (Kinematics, butterworth_lowpass, compute_kinematics,
                                       natural_quintic_spline, pad_odd, resample_motion)
from limbsim.motion.motion_file import (Motion, MotionError, StoTable, make_motion, read_motion,
                                        read_sto, write_motion, write_sto)
from limbsim.motion.motion_chunks import (ChunkedMotion, MotionChunksError, part_name,
                                          solve_in_chunks, solve_motion_frames)
from limbsim.motion.motion_outputs import (MotionOutputError, check_motion_dataset,
                                           check_new_file, moving_coordinates, plot_motion,
                                           read_motion_netcdf, render_motion_video,
                                           write_motion_netcdf, write_motion_sto)
from limbsim.motion.motion_fatigue import MotionFatigue, motion_fatigue
from limbsim.motion.motion_reactions import motion_reactions
from limbsim.motion.static_optimisation import (PRESETS, MotionSolution, SharingSettings,
                                                solve_motion)

__all__ = [
    "ChunkedMotion",
    "CoordinateKind",
    "ExternalLoad",
    "Follower",
    "InverseDynamics",
    "Kinematics",
    "LoadFrame",
    "ModelCoordinates",
    "Motion",
    "MotionChunksError",
    "MotionError",
    "MotionOutputError",
    "MotionPass",
    "MotionSolution",
    "PRESETS",
    "SharingSettings",
    "StoTable",
    "butterworth_lowpass",
    "check_motion_dataset",
    "check_new_file",
    "compute_inverse_dynamics",
    "compute_kinematics",
    "make_motion",
    "motion_pass",
    "MotionFatigue",
    "motion_fatigue",
    "motion_reactions",
    "moving_coordinates",
    "natural_quintic_spline",
    "pad_odd",
    "part_name",
    "plot_motion",
    "read_external_loads",
    "read_motion",
    "read_motion_netcdf",
    "read_sto",
    "render_motion_video",
    "resample_motion",
    "solve_in_chunks",
    "solve_motion",
    "solve_motion_frames",
    "write_motion",
    "write_motion_netcdf",
    "write_motion_sto",
    "write_sto",
]
