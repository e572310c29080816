"""The result of inverse kinematics, whichever method found it: :class:`IKStatus` and
:class:`IKSolution` (:mod:`limbsim.ik` describes the methods).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


__all__ = ["IKSolution", "IKStatus"]


class IKStatus(enum.Enum):
    """How a target was reached."""

    REACHED = "reached"
    """The posture puts the site at the target (ArmIK: to round-off; DLS: within the tolerance)
    with every joint inside its range."""
    OUT_OF_RANGE = "out_of_range"
    """The geometry reaches the target, but only with a joint outside its range (the message
    names it); ``joint_angles_rad`` holds that posture."""
    UNREACHABLE = "unreachable"
    """This result does not reach the target: no posture reaches it, or (ArmIK, oblique elbow)
    this branch reaches the target's (x, z) with the site at another ``y`` (its posture is
    kept). ``miss_m`` is the distance from the target to the nearest point reached (ArmIK: the
    nearest point the site reaches at that wrist angle or hand orientation, over every shoulder
    and elbow angle, so 0 when the other branch reaches the target; DLS: of the last
    iterate)."""


@dataclass(frozen=True, eq=False)
class IKSolution:
    """One posture for a target.

    Attributes:
        status: see :class:`IKStatus`.
        target_m: (3,) the target, world frame.
        coordinate_names: names of the angles in ``joint_angles_rad``.
        joint_angles_rad: the posture (rad; ArmIK: NaN where no posture reaches the target's
            (x, z); a branch that reaches it with the site at another ``y`` keeps its posture).
        reached_m: (3,) where the posture puts the site (ArmIK: NaN for every ``UNREACHABLE``
            result).
        miss_m: distance from ``reached_m`` (or, ArmIK unreachable, the nearest point the site
            reaches) to the target, m.
        branch: ArmIK: the elbow branch, ``+1`` (larger elbow angle) or ``-1``; DLS: 0.
        iterations: DLS iterations (0 for ArmIK).
        message: what happened, in a sentence.
        miss_rad: DLS with a target orientation: the angle between the site's frame and it
            (0 otherwise).
    """

    status: IKStatus
    target_m: np.ndarray
    coordinate_names: tuple[str, ...]
    joint_angles_rad: np.ndarray
    reached_m: np.ndarray
    miss_m: float
    branch: int = 0
    iterations: int = 0
    message: str = ""
    miss_rad: float = 0.0

    @property
    def reached(self) -> bool:
        """True when the status is ``REACHED``."""
        return self.status is IKStatus.REACHED

