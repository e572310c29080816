"""A model posed by its joint angles (the paper's arm is one): the protocol the core reads it by.

Such a model has a few named hinges (``joint_names``) whose angles, in rad, are the posture;
helper joints follow them (``qpos = coupling_at(q) @ q`` to first order, :meth:`qpos_of` exactly),
and every angle is checked against its range, :data:`ANGLE_TOLERANCE_RAD` outside it counting
as on its edge. The core (:mod:`limbsim.mechanics`, :mod:`limbsim.fast`, :mod:`limbsim.solve`,
...) uses only what this protocol names; the model package that makes such a model (e.g.
:mod:`limbsim.paper_arm`) is found by name through :mod:`limbsim.model_registry`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["ANGLE_TOLERANCE_RAD", "JointAngleModel"]

ANGLE_TOLERANCE_RAD = 1e-9  # angles this close outside a range count as on its edge


@runtime_checkable
class JointAngleModel(Protocol):
    """A loaded model posed by joint angles (e.g. :class:`limbsim.paper_arm.model.LimbModel`).

    Attributes:
        mj_model: the compiled MuJoCo model.
        joint_names: the J posed joints, in the order of a posture's angles.
        muscle_names: the K muscle strings (tendon and actuator alike).
        site_names: every site of the model.
        joint_ranges_rad: (J, 2) lower and upper limit of each joint, rad.
        muscles: Fmax, PCSA and the lengths the muscle curves need, per string.
        coupling: (nv, J) the linear part of ``qvel = coupling_at(q) @ joint_rates``.
        default_balanced: the joints the muscles balance unless asked otherwise.
        load_sites: the sites a load is usually put on.
    """

    mj_model: Any
    joint_names: tuple[str, ...]
    muscle_names: tuple[str, ...]
    site_names: tuple[str, ...]
    joint_ranges_rad: np.ndarray
    muscles: Any
    coupling: np.ndarray

    @property
    def default_balanced(self) -> tuple[str, ...]: ...

    @property
    def load_sites(self) -> tuple[str, ...]: ...

    def site_id(self, name: str) -> int: ...

    def check_joint_angles(self, joint_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
        """The angles (J,) as a float array, checked finite and inside the ranges."""

    def qpos(self, joint_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
        """MuJoCo's qpos (nq,) of checked joint angles."""

    def qpos_of(self, joint_angles_rad: np.ndarray) -> np.ndarray:
        """MuJoCo's qpos (..., nq) of joint angles (..., J), not checked again."""

    def coupling_at(self, joint_angles_rad: np.ndarray) -> np.ndarray:
        """(nv, J) ``qvel = coupling_at(q) @ joint_rates`` at joint angles (J,)."""

    def segment_to_joint_angles(self, segment_angles_rad: Sequence[float] | np.ndarray
                                ) -> np.ndarray:
        """The model's segment-angle convention: absolute segment rotations (..., J) -> joint
        angles (..., J), rad (the paper's arm: ``(arm, forearm, hand)`` -> ``(shoulder, elbow,
        wrist)``). A model whose postures have no such convention raises ValueError saying so."""
