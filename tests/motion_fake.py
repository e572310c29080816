"""A stand-in force-sharing solver for the tests of a motion's outputs and chunks: a Dataset of the
layout of ``MotionSolution.to_dataset()`` (time, muscle, coordinate; activation, force, q, ...)
whose values are a fixed function of each frame's coordinates, so that a chunk solved again gives
the same bytes, and that counts the frames it solved (in this process)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from limbsim.motion import Kinematics

SOLVED: list[tuple[float, int]] = []  # (first time, frames) of every call in this process


def fake_solve(model, kinematics: Kinematics, *, scale: float = 1.0) -> xr.Dataset:
    SOLVED.append((float(kinematics.time[0]), kinematics.n_frames))
    muscles = list(model.muscle_names)
    q = kinematics.q
    phase = np.arange(len(muscles))[None, :]
    activation = scale * 0.5 * (1.0 + np.sin(q.sum(axis=1)[:, None] + phase)) * 0.9 + 0.01
    return xr.Dataset(
        {"activation": (("time", "muscle"), activation),
         "force": (("time", "muscle"), 100.0 * activation),
         "q": (("time", "coordinate"), q),
         "qdot": (("time", "coordinate"), kinematics.qdot),
         "qddot": (("time", "coordinate"), kinematics.qddot),
         "id_torque": (("time", "coordinate"), 2.0 * q),
         "reserve_torque": (("time", "coordinate"), np.zeros_like(q)),
         "status": (("time",), np.zeros(kinematics.n_frames, dtype=np.int32)),
         "message": (("time",), np.array(["" if t < 0.5 else "é" * 3
                                          for t in kinematics.time], dtype=object)),
         "coordinate_unit": (("coordinate",), np.array([k.unit for k in kinematics.kinds]))},
        coords={"time": kinematics.time, "muscle": muscles,
                "coordinate": list(kinematics.coordinates)},
        attrs={"model": "fake"})
