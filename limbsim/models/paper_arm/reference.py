"""The MoBL-ARMS reference curves and which of their points are usable.

``limbsim/models/paper_arm/data/reference_moment_arms.csv`` holds the source model's muscle-tendon lengths and
moment arms (supinated forearm) over an elbow sweep 0-140 deg (shoulder 0, wrist 0), a wrist
sweep -70..70 deg (elbow 90 deg) and a shoulder-elevation sweep 0-90 deg (elbow 90 deg). Some
points are not a smooth path's and are left out of every comparison and fit:

- elbow 140 deg: the source's elbow range ends at 130 deg; its 140 deg row repeats 130 deg.
- ECRL, wrist -70..-30 deg: the source's ECRL length jumps by 220 mm between -30 and -20 deg
  (its wrapping torus switches branch).
- EDCM at wrist 0 (the whole elbow sweep and the wrist sweep's 0 deg point): the source's EDCM
  length there is 87 mm longer than at wrist -10 and +10 deg (a wrapping failure at exactly 0).
- Every point next to a step where the source's moment arm is not the slope of its own length
  (:func:`inconsistent_steps`): over each step between neighbouring sweep points, the mean
  moment arm the length gives, ``-(L2 - L1) / (q2 - q1)``, and the mean of the two moment arms
  the source reports, ``(r1 + r2) / 2``, must agree within :data:`CONSISTENCY_LIMIT_M` (3 mm,
  the largest error the model is allowed; on every other step they agree within 2.6 mm, the
  largest next to the failing steps, and on most within 0.3 mm: the trapezoid rule's own
  error on curved moment arms). Four curves fail it (:func:`inconsistent_steps` lists the steps):

  - ECRL and FCU, elbow 0-10 deg: both wrap the source's Elbow_PT_ECRL ellipsoid at full
    extension, where its path changes wrap branch (ECRL's moment arm jumps from -2.2 to +4.3
    mm and back to 3.3, FCU's dips from 7.9 to 2.2 and back to 7.0, while their lengths change
    by 8.6 and 4.2 mm per rad more than those moment arms give);
  - FPL, wrist -10..70 deg: the source's FPL-P5 is a MovingPathPoint on the hand driven by wrist
    flexion; its length grows with flexion by up to 11.8 mm per rad more than its reported
    moment arm gives, which matches the slide of that point (moving_points.csv): the reported
    moment arm leaves out the point's own motion, and the two cannot both be one path's;
  - TRIlong, shoulder 45-60 deg: its path jumps over a wrap object (11.8 mm per rad).

Where the source's sign depends on how it wraps. The source computes its paths over wrap objects
with ``hybrid``, one of OpenSim's three wrapping algorithms (the others: ``midpoint`` and
``axial``). ``data/wrap_methods.csv`` holds the elbow sweep of every string around its
``Elbow_PT_ECRL`` ellipsoid recomputed with OpenSim under each of the three
(``scripts/opensim_reference.py --wrap-methods``; the hybrid rows are the table's, a test checks
it). :func:`step_moment_arms_by_wrap_method` gives a step's mean moment arm from the lengths
under each, and :func:`sign_depends_on_wrap_method` says whether they have different signs
beyond a negligible size. ECRL over elbow 0-10 deg is the one such step: -7.5 mm under hybrid
(an extensor), +0.5 mm under midpoint (negligible), +7.9 mm under axial (a flexor).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from limbsim.statics.mechanics import mean_moment_arm
from limbsim.models.paper_arm.data import read_table
from limbsim.models.paper_arm.model import JOINT_NAMES

__all__ = ["CONSISTENCY_LIMIT_M", "InconsistentStep", "ReferencePoint", "SWEEPS", "WRAP_METHODS",
           "inconsistent_steps", "neighbouring_steps", "reference_points",
           "sign_depends_on_wrap_method", "step_moment_arms_by_wrap_method", "wrap_method_point"]

# sweep name in the table -> (joint swept, moment-arm column, joint index)
SWEEPS = {"shoulder_elv": ("shoulder", "ma_shoulder_m", 0),
          "elbow_flexion": ("elbow", "ma_elbow_m", 1),
          "flexion": ("wrist", "ma_wrist_m", 2)}
ELBOW_MAX_DEG = 130.0
CONSISTENCY_LIMIT_M = 3e-3
"""Largest disagreement allowed between a step's mean moment arm from the source's lengths and
the mean of its reported moment arms (the largest moment-arm error the model is allowed)."""


@dataclass(frozen=True)
class ReferencePoint:
    """One muscle at one posture of one sweep of the source model.

    Attributes:
        joint: the joint swept (``shoulder``, ``elbow``, ``wrist``).
        angle_deg: the swept joint's angle.
        joint_angles_rad: (3,) shoulder, elbow, wrist.
        muscle: muscle string.
        mtu_length_m: the source's muscle-tendon length.
        moment_arms_m: (3,) the source's moment arms about shoulder, elbow, wrist.
    """

    joint: str
    angle_deg: float
    joint_angles_rad: np.ndarray
    muscle: str
    mtu_length_m: float
    moment_arms_m: np.ndarray


def _usable(muscle: str, joint: str, angle: float, wrist_deg: float) -> bool:
    if joint == "elbow" and angle > ELBOW_MAX_DEG:
        return False
    if muscle == "ECRL" and joint == "wrist" and -70.0 <= angle <= -30.0:
        return False
    if muscle == "EDCM" and wrist_deg == 0.0 and joint in ("elbow", "wrist"):
        return False
    return True


@dataclass(frozen=True)
class InconsistentStep:
    """A step of a sweep where the source's moment arm is not the slope of its own length.

    Attributes:
        muscle: muscle string.
        joint: the joint swept.
        from_deg, to_deg: the step's two sweep angles.
        from_length_m: ``-(L2 - L1) / (q2 - q1)``, the step's mean moment arm from the
            source's muscle-tendon lengths, m.
        reported_m: ``(r1 + r2) / 2``, the mean of the two moment arms the source reports, m.
        from_length_by_wrap_method_m: ``from_length_m`` under each of OpenSim's
            :data:`WRAP_METHODS` (:func:`step_moment_arms_by_wrap_method`), or None where
            ``wrap_methods.csv`` does not cover the step.
    """

    muscle: str
    joint: str
    from_deg: float
    to_deg: float
    from_length_m: float
    reported_m: float
    from_length_by_wrap_method_m: dict[str, float] | None = field(
        default=None, hash=False, compare=False)


def neighbouring_steps(points: list[ReferencePoint]
                       ) -> list[tuple[ReferencePoint, ReferencePoint]]:
    """Neighbouring points of each muscle's sweep curve, in angle order."""
    curves: dict[tuple[str, str], list[ReferencePoint]] = {}
    for p in points:
        curves.setdefault((p.muscle, p.joint), []).append(p)
    out = []
    for curve in curves.values():
        curve.sort(key=lambda p: p.angle_deg)
        out.extend(zip(curve[:-1], curve[1:]))
    return out


def inconsistent_steps(points: list[ReferencePoint] | None = None) -> list[InconsistentStep]:
    """The steps of the source's sweeps (its usable points by default) over which the mean
    moment arm its lengths give and the mean of its reported moment arms differ by more than
    :data:`CONSISTENCY_LIMIT_M`; a muscle that does not cross the swept joint is skipped."""
    if points is None:
        points = reference_points(usable_only=True, consistent_only=False)
    out = []
    for a, b in neighbouring_steps(points):
        j = JOINT_NAMES.index(a.joint)
        from_length = float(mean_moment_arm(a.mtu_length_m, b.mtu_length_m,
                                            math.radians(a.angle_deg), math.radians(b.angle_deg)))
        reported = 0.5 * (a.moment_arms_m[j] + b.moment_arms_m[j])
        if abs(from_length - reported) > CONSISTENCY_LIMIT_M:
            out.append(InconsistentStep(
                a.muscle, a.joint, a.angle_deg, b.angle_deg, from_length, reported,
                step_moment_arms_by_wrap_method(a.muscle, a.joint, a.angle_deg, b.angle_deg)))
    return out


WRAP_METHODS = ("hybrid", "midpoint", "axial")
"""OpenSim's wrapping algorithms; the source uses ``hybrid``."""


@functools.cache
def _wrap_method_table() -> dict[tuple[str, str, float], tuple[float, float]]:
    """(muscle, method, elbow deg) -> (muscle-tendon length, elbow moment arm), m
    (``wrap_methods.csv``)."""
    return {(r["muscle"], r["method"], float(r["elbow_deg"])):
            (float(r["mtu_length_m"]), float(r["ma_elbow_m"]))
            for r in read_table("wrap_methods.csv")}


def wrap_method_point(muscle: str, method: str, elbow_deg: float) -> tuple[float, float] | None:
    """(muscle-tendon length, reported elbow moment arm), m, of ``muscle`` at ``elbow_deg`` of
    the elbow sweep under OpenSim's wrapping algorithm ``method``; None where
    ``wrap_methods.csv`` has no such point."""
    return _wrap_method_table().get((muscle, method, float(elbow_deg)))


def step_moment_arms_by_wrap_method(muscle: str, joint: str, from_deg: float, to_deg: float
                                    ) -> dict[str, float] | None:
    """The step's mean moment arm from the source's lengths, ``-(L2 - L1) / (q2 - q1)``, under
    each of :data:`WRAP_METHODS` (method -> m), or None where ``wrap_methods.csv`` has no such
    step (it holds the elbow sweep of the strings around ``Elbow_PT_ECRL``)."""
    if joint != "elbow":
        return None
    out = {}
    for method in WRAP_METHODS:
        ends = [wrap_method_point(muscle, method, a) for a in (from_deg, to_deg)]
        if None in ends:
            return None
        out[method] = float(mean_moment_arm(ends[0][0], ends[1][0], math.radians(from_deg),
                                            math.radians(to_deg)))
    return out


def sign_depends_on_wrap_method(by_method: dict[str, float] | None, negligible_m: float) -> bool:
    """Whether the algorithms give moment arms of both signs, each at least ``negligible_m``
    in size (one at most ``-negligible_m``, another at least ``+negligible_m``)."""
    if not by_method:
        return False
    return min(by_method.values()) <= -negligible_m and max(by_method.values()) >= negligible_m


def reference_points(*, usable_only: bool = True,
                     consistent_only: bool | None = None) -> list[ReferencePoint]:
    """The reference curves, one point per muscle and posture.

    Args:
        usable_only: leave out the points listed in this module's docstring.
        consistent_only: leave out the points next to an :func:`inconsistent_steps` step
            (default: as ``usable_only``).
    """
    if consistent_only is None:
        consistent_only = usable_only
    out = []
    for r in read_table("reference_moment_arms.csv"):
        joint, _column, _j = SWEEPS[r["sweep"]]
        angle = float(r["angle_deg"])
        wrist = float(r["wrist_deg"])
        if usable_only and not _usable(r["muscle"], joint, angle, wrist):
            continue
        out.append(ReferencePoint(
            joint=joint, angle_deg=angle,
            joint_angles_rad=np.radians([float(r["shoulder_deg"]), float(r["elbow_deg"]), wrist]),
            muscle=r["muscle"], mtu_length_m=float(r["mtu_length_m"]),
            moment_arms_m=np.array([float(r["ma_shoulder_m"]), float(r["ma_elbow_m"]),
                                    float(r["ma_wrist_m"])])))
    if consistent_only:
        bad = {(s.muscle, s.joint, angle) for s in inconsistent_steps(out)
               for angle in (s.from_deg, s.to_deg)}
        out = [p for p in out if (p.muscle, p.joint, p.angle_deg) not in bad]
    return out
