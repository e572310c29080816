"""Inverse kinematics: the postures that put an end site at a target in the world frame.

Two methods, one result type (:class:`IKSolution`):

- :class:`ArmIK`, the geometric solution for the paper's arm (:class:`~limbsim.model.model.Model`,
  every variant): the shoulder turns the arm about world -Y; the elbow turns the forearm about
  any fixed axis of the arm (read from MuJoCo at posture 0: in the anatomical variants the
  MoBL-ARMS elbow flexion axis, 3.5 deg off mediolateral; in the paper variant -Y); the wrist
  about any axes (the anatomical wrist turns about the reference's oblique radiocarpal and
  midcarpal axes). The geometry is read from MuJoCo's model and evaluated by the same chain of
  body offsets and hinges ``mj_kinematics`` uses (vectorised; equal to MuJoCo to ~1e-15 m).

  *Method.* The shoulder's turn about Y keeps the site's ``y`` and its (x, z) distance from the
  shoulder centre, so for a target ``(x, z)`` and a wrist angle ``w`` the elbow angle ``e``
  solves one scalar equation, ``|P_xz v(e, w)| = |t_xz - s_xz|``, with
  ``v(e, w) = (elbow - shoulder) + Rot(elbow axis, e) c(w)`` the site relative to the shoulder
  at shoulder 0 (``c(w)``: elbow -> site at elbow 0, Rodrigues' formula for ``Rot``). Over a
  turn of the elbow that distance has one farthest and one nearest value (checked when the IK
  is built), and between them one root on each arc: the two *elbow branches*, found by Newton
  with a bisection fallback to ~1e-14 rad. ``+1`` is the arc from the farthest reach in
  flexion (the elbow bent), ``-1`` the other (for this arm a hyperextended elbow, outside the
  elbow's range 0..150 deg, for nearly every target). The shoulder angle is then the angle
  from ``P_xz v`` to the target. With an elbow about -Y this is the two-link law of cosines
  (equal to it to ~1e-12 rad). With the shoulder girdle (``shoulder_girdle=True``) the
  shoulder centre moves with the shoulder angle: a few passes of that solution, each at the
  centre where the last shoulder angle put it, then Newton on (shoulder, elbow) per branch;
  within a few mm of full reach its two postures can lie on one arc, and a branch then finds
  one of them only.

  *The site's y.* With an elbow about -Y (the paper variant) the site moves in one plane
  parallel to the sagittal plane per wrist angle (:meth:`ArmIK.plane_y_at`). With the oblique
  elbow it does not: the ``y`` depends on the elbow angle (by up to a few cm over its range),
  so the two branches for one (x, z) put the hand at different ``y``.
  :meth:`ArmIK.solve_planar` solves (x, z) targets and the caller reads the ``y`` the arm puts
  the site at from the posture (``forward(q)[..., 1]``; the maps record it per cell).
  :meth:`ArmIK.solve` takes a 3-D target: a branch whose posture puts the site at another
  ``y`` is ``UNREACHABLE`` (its posture kept), and ``miss_m`` is the distance from the target
  to the nearest point the site reaches at that wrist angle (or hand orientation), over every
  shoulder and elbow angle (a grid, then least squares).
  The wrist angle comes from a preferred wrist angle or from a hand orientation (the hand's
  segment angle ``shoulder + elbow + wrist``, the paper's convention; seeded by the wrist
  centre's two-link problem, then Newton on (shoulder, elbow) with the wrist following).
- :func:`solve_ik_dls`, damped least squares on MuJoCo's site Jacobian (``mj_jacSite``), for any
  model with a named end site and a set of free coordinates: the paper's arm or a
  :class:`~limbsim.model.model.Model` (``limbsim.load_model("myoarm")``);
  position, and optionally the orientation of the site's frame.
  The iterate is kept inside the coordinates' ranges (each step is projected onto them).

A target that cannot be reached is an answer, not an exception: status
:attr:`IKStatus.UNREACHABLE` with the distance by which it is missed; a posture that reaches
the target only with a joint outside its range is :attr:`IKStatus.OUT_OF_RANGE`, naming the
joint. Angles in rad, positions in m, world frame (see :mod:`limbsim.statics.mechanics`).
"""

from limbsim.ik.arm import ArmIK
from limbsim.ik.dls import solve_ik_dls
from limbsim.ik.result import IKSolution, IKStatus

__all__ = ["ArmIK", "IKSolution", "IKStatus", "solve_ik_dls"]
