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

Example::

    model = mujoco.MjModel.from_xml_path("arm26.xml")
    motion = read_motion("arm26_InverseKinematics.mot", model)
    kin = compute_kinematics(motion, lowpass_hz=6.0)
    result = compute_inverse_dynamics(model, kin)
    result.column("r_elbow_flex")  # N·m per frame
"""

from limbsim.motion.coordinates import CoordinateKind, Follower, ModelCoordinates
from limbsim.motion.external_loads import ExternalLoad, LoadFrame, read_external_loads
from limbsim.motion.inverse_dynamics import InverseDynamics, compute_inverse_dynamics
from limbsim.motion.kinematics import (Kinematics, butterworth_lowpass, compute_kinematics,
                                       natural_quintic_spline, pad_odd, resample_motion)
from limbsim.motion.motion_file import (Motion, MotionError, StoTable, make_motion, read_motion,
                                        read_sto, write_motion, write_sto)
from limbsim.motion.static_optimisation import (PRESETS, MotionSolution, SharingSettings,
                                                solve_motion)

__all__ = [
    "CoordinateKind",
    "ExternalLoad",
    "Follower",
    "InverseDynamics",
    "Kinematics",
    "LoadFrame",
    "ModelCoordinates",
    "Motion",
    "MotionError",
    "MotionSolution",
    "PRESETS",
    "SharingSettings",
    "StoTable",
    "butterworth_lowpass",
    "compute_inverse_dynamics",
    "compute_kinematics",
    "make_motion",
    "natural_quintic_spline",
    "pad_odd",
    "read_external_loads",
    "read_motion",
    "read_sto",
    "resample_motion",
    "solve_motion",
    "write_motion",
    "write_sto",
]
