"""The paper arm's segments and attachment points in the initial posture, read from
``limbsim/models/paper_arm/data/`` (MoBL-ARMS tables) for one forearm pose: what
:mod:`limbsim.models.paper_arm.mjcf_writer` builds the bodies and the muscle paths from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from limbsim.models.paper_arm.data import read_table

__all__ = ["FOREARM_POSES", "JOINTS", "JOINT_RANGES", "SEGMENTS"]

JOINTS = ("shoulder", "elbow", "wrist")
SEGMENTS = ("arm", "forearm", "hand")
PROXIMAL = {"shoulder": "frame", "elbow": "arm", "wrist": "forearm"}
DISTAL = {"shoulder": "arm", "elbow": "forearm", "wrist": "hand"}
# Anatomical ranges of motion (rad), sagittal plane, positive = flexion (AAOS normal values:
# shoulder flexion 180 deg / extension 60 deg, elbow flexion 150 deg, wrist palmar flexion
# 80 deg / extension 70 deg).
JOINT_RANGES = {
    "shoulder": (-math.radians(60), math.radians(180)),
    "elbow": (0.0, math.radians(150)),
    "wrist": (-math.radians(70), math.radians(80)),
}
FOREARM_POSES = ("supinated", "neutral")


@dataclass(frozen=True)
class _Point:
    segment: str  # frame, arm, forearm, hand, or <joint>_bisector
    xyz: tuple[float, float, float]
    name: str


def _fmt(values) -> str:
    return " ".join(f"{v:.6g}" if abs(v) > 1e-12 else "0" for v in values)


class _Geometry:
    """Segment origins and attachment points in the initial posture of one forearm pose."""

    def __init__(self, pose: str = "supinated") -> None:
        self.pose = pose
        self.muscles = read_table("muscles.csv")
        self.segments = {r["segment"]: r for r in read_table("segments.csv") if r["pose"] == pose}
        self.wraps = {r["name"]: r for r in read_table("wrap_surfaces.csv")}
        self.wrap_objects: dict[str, list[dict[str, str]]] = {}
        for r in read_table("wrap_objects.csv"):
            if r["pose"] == pose:
                self.wrap_objects.setdefault(r["muscle"], []).append(r)
        self.tangents: dict[str, list[dict[str, str]]] = {}
        for r in read_table("path_tangents.csv"):
            if r["pose"] == pose:
                self.tangents.setdefault(r["muscle"], []).append(r)
        # (muscle, index) -> (driving angles rad, (n, 3) locations in the hand segment frame)
        self.moving: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
        for r in read_table("moving_points.csv"):
            if r["pose"] == pose:
                q, xyz = self.moving.get((r["muscle"], r["index"]), (np.zeros(0), np.zeros((0, 3))))
                self.moving[(r["muscle"], r["index"])] = (
                    np.append(q, float(r["value_rad"])),
                    np.vstack([xyz, [float(r[k]) for k in ("x_m", "y_m", "z_m")]]))
        self.points: dict[str, list[dict[str, str]]] = {}
        for r in read_table("attachments.csv"):
            if r["pose"] == pose:
                self.points.setdefault(r["muscle"], []).append(r)
        # joint centres in the frame of the shoulder (GH centre), initial posture
        self.joint_origin = {"shoulder": np.zeros(3)}
        self.joint_origin["elbow"] = self.distal("arm")
        self.joint_origin["wrist"] = self.joint_origin["elbow"] + self.distal("forearm")
        self.midcarpal = self.distal("proximal_row")  # from the radiocarpal centre
        self.segment_origin = {"frame": np.zeros(3), "arm": np.zeros(3),
                               "forearm": self.joint_origin["elbow"],
                               "hand": self.joint_origin["wrist"]}

    def distal(self, segment: str) -> np.ndarray:
        r = self.segments[segment]
        return np.array([float(r["distal_x_m"]), float(r["distal_y_m"]), float(r["distal_z_m"])])

    def to_shoulder(self, segment: str, xyz) -> np.ndarray:
        return self.segment_origin[segment] + np.asarray(xyz, dtype=float)

    def crossed(self, muscle: dict[str, str]) -> list[str]:
        return muscle["joints_crossed"].split(";")

