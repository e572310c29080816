"""Joint reactions over a solved motion: each frame's muscle forces, loads and inertia, per connection.

:func:`limbsim.solve_motion` with ``reactions=True`` calls :func:`motion_reactions` after the
force sharing: :func:`limbsim.statics.joint_reactions.joint_reactions` (which owns the definition and the
sign convention: the wrench the parent exerts on the child through the joint, about the child's
joint anchor) at every solved frame, with

* the frame's configuration, speeds and accelerations (``q``, ``qdot``, ``qddot`` of the
  kinematics, the held coordinates at their held values: the state the inverse dynamics used);
* the frame's muscle tensions (``force``, N, positive pulling; passive part included when the
  settings include it), acting along the muscles' paths;
* the motion's external loads (sampled at the frames' times).

Reserve actuators are not forces on bodies along a path: what a reserve supplies is carried by
the joint, so the reaction's component along a hinge's axis (its *free-axis moment*,
:meth:`~limbsim.statics.joint_reactions.JointReactions.along_axis`) is the torque the muscles did not
supply: ~0 when they hold the whole torque, the reserve torque where reserves act (tested).

The Dataset variables (:data:`VARIABLES`) are over ``(time, joint, xyz)``: ``joint`` is named as
``joint_reactions`` names its connections (a body's joint names, ``+`` between several), ``xyz``
the three components; the child body's frame, and the world frame in the ``_world`` twins. A
frame that was not solved has NaN there.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from limbsim.statics.joint_reactions import JointReactions, joint_reactions
from limbsim.motion.coordinates import ModelCoordinates
from limbsim.arrays import frozen_float_array

__all__ = ["VARIABLES", "XYZ", "motion_reactions", "reaction_variables"]

XYZ = ("x", "y", "z")
"""The ``xyz`` dimension's labels: the components along the frame's axes."""

VARIABLES = {
    "joint_reaction_force_N": ("force_N", "N",
                               "joint reaction force on the child body, child body's frame"),
    "joint_reaction_moment_Nm": ("moment_Nm", "N m",
                                 "joint reaction moment on the child body about its joint "
                                 "anchor, child body's frame"),
    "joint_reaction_force_world_N": ("force_world_N", "N",
                                     "joint reaction force on the child body, world frame"),
    "joint_reaction_moment_world_Nm": ("moment_world_Nm", "N m",
                                       "joint reaction moment on the child body about its joint "
                                       "anchor, world frame"),
}
"""Dataset variable -> (:class:`~limbsim.statics.joint_reactions.JointReactions` field, units, long
name)."""


def motion_reactions(model: mujoco.MjModel, coordinates: ModelCoordinates, *, time: np.ndarray,
                     q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, force_N: np.ndarray,
                     muscles: Sequence[str], loads: Sequence[Any] = ()) -> JointReactions:
    """The reaction at every connection and frame (module docstring).

    Args:
        model: the MuJoCo model.
        coordinates: its coordinates (``q``'s columns, joint order).
        time: ``(N,)`` s; q, qdot, qddot: ``(N, C)`` every coordinate's value, speed and
            acceleration (rad or m, per s, per s²).
        force_N: ``(N, K)`` tensions over ``muscles`` (N, positive pulling); a row with a NaN is
            a frame that was not solved.
        muscles: the ``K`` muscles' actuator names.
        loads: the motion's :class:`~limbsim.motion.external_loads.ExternalLoad` list.

    Returns:
        :class:`~limbsim.statics.joint_reactions.JointReactions` with ``(N, J, 3)`` arrays, NaN in the
        frames that were not solved.

    Raises:
        ValueError: a muscle that does not act along a spatial tendon (joint_reactions needs
            its path).
    """
    n = int(np.shape(time)[0])
    qpos = np.tile(np.asarray(model.qpos0, dtype=float), (n, 1))
    qpos[:, coordinates.qpos_address] = q
    qvel, qacc = np.zeros((n, model.nv)), np.zeros((n, model.nv))
    qvel[:, coordinates.dof_address] = qdot
    qacc[:, coordinates.dof_address] = qddot
    forces = np.asarray(force_N, dtype=float)
    solved = np.flatnonzero(np.all(np.isfinite(forces), axis=1))
    rows = solved if solved.size else np.array([0])  # none solved: names and shapes, all NaN
    found = joint_reactions(model, qpos[rows], np.nan_to_num(forces[rows]), qvel=qvel[rows],
                            qacc=qacc[rows], loads=list(loads), muscles=tuple(muscles),
                            times=np.asarray(time, dtype=float)[rows])
    if solved.size == n:
        return found
    import dataclasses  # noqa: PLC0415

    filled = {}
    for name in ("force_N", "moment_Nm", "force_world_N", "moment_world_Nm", "anchor_world_m",
                 "child_rotation", "parent_rotation", "joint_axis_world",
                 "joint_anchor_world_m"):
        value = np.asarray(getattr(found, name))
        full = np.full((n,) + value.shape[1:], np.nan)
        full[solved] = value[:solved.size]
        filled[name] = frozen_float_array(full)
    return dataclasses.replace(found, **filled)


def reaction_variables(reactions: JointReactions) -> dict[str, Any]:
    """The Dataset variables of :data:`VARIABLES` as ``{name: (dims, values, attrs)}``, and the
    ``joint`` and ``xyz`` coordinates under ``"coords"``."""
    data: dict[str, Any] = {}
    for name, (field, units, long_name) in VARIABLES.items():
        data[name] = (("time", "joint", "xyz"), np.array(getattr(reactions, field)),
                      {"units": units, "long_name": long_name})
    return {"data": data, "coords": {"joint": list(reactions.names), "xyz": list(XYZ)}}
