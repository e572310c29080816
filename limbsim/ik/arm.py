"""Closed-form inverse kinematics of the paper's arm, :class:`ArmIK`: the method, the site's
y and the elbow branches are described in :mod:`limbsim.ik`.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from limbsim.mujoco_import import mujoco  # MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.model import Model
from limbsim.model.elements import ANGLE_TOLERANCE_RAD
from limbsim.ik.result import IKSolution, IKStatus

__all__ = ["ArmIK", "REACH_TOLERANCE_M"]

REACH_TOLERANCE_M = 1e-9
"""Closed form: a target this close outside the annulus the site sweeps in (x, z) counts as on
its edge (round-off at full extension); with the shoulder girdle, the largest planar residual
of a posture counted as reaching the target."""


def _rot(angle: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate planar (x, z) vectors ``v`` (..., 2) by ``angle`` (...) about -Y (the shoulder's
    axis, and the paper variant's elbow): in the (x, z) plane a counter-clockwise rotation
    (flexion moves a hanging segment forward, +X, and up)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def _wrap_into(angle: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """The representative of ``angle`` (mod 2 pi) in ``[lo, lo + 2 pi)``."""
    return lo + np.mod(angle - lo, 2.0 * math.pi)


def _axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices about the unit ``axis`` (3,) by ``angle`` (...) rad
    (Rodrigues' formula, right-handed)."""
    x, y, z = (float(v) for v in axis)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    a = np.asarray(angle, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


class _BodyChain:
    """Vectorised forward kinematics of the bodies from the world down to one body, computed
    as ``mj_kinematics`` does (body offset, then each hinge about its anchor), for (N, nq) qpos
    at once. Hinges only (the paper's arm has no other joint)."""

    def __init__(self, m: Any, body: int) -> None:
        path = []
        while body > 0:
            path.append(body)
            body = int(m.body_parentid[body])
        self.steps = []
        for b in reversed(path):
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, m.body_quat[b])
            joints = []
            for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b] + m.body_jntnum[b])):
                if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                    raise ValueError(f"Joint {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)!r} "
                                     f"is not a hinge; ArmIK needs a chain of hinges. "
                                     f"Use limbsim.ik.solve_ik_dls for this model.")
                adr = int(m.jnt_qposadr[j])
                joints.append((j, m.jnt_pos[j].copy(), m.jnt_axis[j].copy(), adr,
                               float(m.qpos0[adr])))
            self.steps.append((m.body_pos[b].copy(), rot.reshape(3, 3), joints))

    def __call__(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[int, np.ndarray]]:
        """(R (N, 3, 3), p (N, 3)) of the last body's frame and {joint id: anchor (N, 3)}."""
        n = len(qpos)
        rot = np.broadcast_to(np.eye(3), (n, 3, 3))
        pos = np.zeros((n, 3))
        anchors = {}
        for offset, body_rot, joints in self.steps:
            pos = pos + rot @ offset
            rot = rot @ body_rot
            for j, jpos, axis, adr, q0 in joints:
                anchor = pos + rot @ jpos
                anchors[j] = anchor
                rot = rot @ _axis_rotation(axis, qpos[:, adr] - q0)
                pos = anchor - rot @ jpos
        return rot, pos, anchors


_ROOT_ITERATIONS = 64  # safeguarded Newton on the elbow angle: Newton steps, bisection fallback
_EXTREME_SAMPLES = 72  # elbow angles sampled to bracket the farthest and nearest reach
_GIRDLE_PASSES = 4  # fixed-point passes (shoulder centre <- shoulder angle) before Newton
_NEWTON_STEPS = 100  # Newton steps on (shoulder, elbow) when the girdle moves the shoulder
_STEP_TOLERANCE_RAD = 1e-14


class ArmIK:
    """Closed-form inverse kinematics of the paper's arm for one end site.

    The shoulder must turn the arm about world -Y; the elbow may turn the forearm about any
    fixed axis of the arm (read from MuJoCo at posture 0), the wrist about any axes.

    Args:
        model: the paper's arm (``limbsim.load_model()``, any variant).
        site: the end site, on the hand or the forearm (``"hand_end"``, ``"hand_com"``,
            ``"wrist_centre"``).

    Attributes:
        site: the end site.
        shoulder_m: (3,) the shoulder centre at posture 0, world frame.
        elbow_axis: (3,) unit axis of the elbow hinge at posture 0, world frame.
        planar: True when the site's ``y`` depends on the wrist angle only (elbow about -Y and
            a shoulder centre that stays put: the paper variant); False for an oblique elbow
            (the anatomical variants) or a moving shoulder centre (``shoulder_girdle=True``).
        plane_y_m: the site's ``y`` at posture 0 (shoulder, elbow and wrist at 0). Only when
            :attr:`planar` does every shoulder and elbow angle keep it; otherwise the ``y`` of
            a posture is ``forward(q)[..., 1]``.
        segments_m: (3, 2) the planar (x, z) vectors shoulder->elbow, elbow->wrist and
            wrist->site at posture 0 (the site's is zero for a forearm site).

    Raises:
        ValueError: an unknown site, a site on neither the hand nor the forearm, or a model whose
            shoulder does not turn the arm about world -Y (or whose elbow axis is so oblique that
            the site's distance from the shoulder has more than one maximum over the elbow angle).
    """

    def __init__(self, model: Model, site: str = "hand_end") -> None:
        if not isinstance(model, Model) or model.package is None:
            raise TypeError(f"ArmIK is the geometric solution for the paper's arm (a Model); got "
                            f"{type(model).__name__}. Use limbsim.ik.solve_ik_dls for any model.")
        self.model = model
        m = model.mj_model
        sid = model.site_id(site)  # ValueError naming the sites when unknown
        self.site = site
        self.joint_names = tuple(model.joint_names)
        self.ranges_rad = np.array(model.joint_ranges_rad, dtype=float)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        d = mujoco.MjData(m)
        d.qpos[:] = model.qpos(np.zeros(3))
        mujoco.mj_kinematics(m, d)
        axis = d.xaxis[ids[0]].copy()
        if not np.allclose(axis, [0.0, -1.0, 0.0], atol=1e-9):
            raise ValueError(f"Joint {self.joint_names[0]!r} turns about {axis.tolist()} in the "
                             f"world frame; ArmIK needs the shoulder about -Y (the "
                             f"paper's arm). Use limbsim.ik.solve_ik_dls for this model.")
        centres = [d.xanchor[j].copy() for j in ids]
        body = int(m.site_bodyid[sid])
        forearm = int(m.jnt_bodyid[ids[1]])
        site_pos = d.site_xpos[sid].copy()
        below = body  # is the site's body the forearm or a body the wrist moves (carpals, hand)?
        while below not in (forearm, 0):
            below = int(m.body_parentid[below])
        if below == forearm and body != forearm:
            self.on_hand = True
        elif body == forearm:
            self.on_hand = False
        else:
            raise ValueError(f"Site {site!r} is on body "
                             f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)!r}; the "
                             f"ArmIK places a site on the hand or the forearm (e.g. "
                             f"'hand_end', 'wrist_centre').")
        self._chain = _BodyChain(m, body)
        self._site_local = m.site_pos[sid].copy()
        self._ids = ids
        xz = lambda v: np.array([v[0], v[2]])  # noqa: E731
        self.shoulder_m = centres[0]
        self.elbow_axis = d.xaxis[ids[1]].copy()
        self.plane_y_m = float(site_pos[1])
        self.segments_m = np.array([xz(centres[1] - centres[0]), xz(centres[2] - centres[1]),
                                    xz(site_pos - centres[2]) if self.on_hand else [0.0, 0.0]])
        if not self.on_hand:  # a forearm site: the forearm vector ends at the site
            self.segments_m[1] = xz(site_pos - centres[1])
        self._elbow_m = centres[1]
        self._upper_m = centres[1] - centres[0]  # shoulder -> elbow at posture 0
        self._wrist_from_elbow = (centres[2] if self.on_hand else site_pos) - centres[1]
        # the structure the solver relies on: the shoulder turns the arm's frame about -Y
        # (whatever the girdle does to the shoulder centre); checked, not assumed
        arm = int(m.jnt_bodyid[ids[0]])
        rot0 = d.xmat[arm].reshape(3, 3).copy()
        probe = np.linspace(*self.ranges_rad[0], 7)
        moved = []
        for s in probe:
            d.qpos[:] = model.qpos(np.array([s, 0.0, 0.0]))
            mujoco.mj_kinematics(m, d)
            turned = _axis_rotation(np.array([0.0, -1.0, 0.0]), s) @ rot0
            if not np.allclose(d.xmat[arm].reshape(3, 3), turned, atol=1e-9):
                raise ValueError(f"At shoulder {s:.3f} rad the arm's frame is not the one at "
                                 f"posture 0 turned about -Y; ArmIK needs that. Use "
                                 f"limbsim.ik.solve_ik_dls for this model.")
            moved.append(float(np.max(np.abs(d.xanchor[ids[0]] - centres[0]))))
        self._fixed_shoulder = max(moved) <= 1e-12
        self.planar = bool(self._fixed_shoulder and
                           np.allclose(self.elbow_axis, [0.0, -1.0, 0.0], atol=1e-12))
        for w in np.linspace(*self.ranges_rad[2], 13):  # one farthest and one nearest reach
            if self._extremes(self._site_from_elbow(np.array([w])))[4][0] > 1:
                raise ValueError(f"With the elbow about {self.elbow_axis.tolist()} the site's "
                                 f"distance from the shoulder has more than one maximum over the "
                                 f"elbow angle (wrist {w:.3f} rad); ArmIK needs one. "
                                 f"Use limbsim.ik.solve_ik_dls for this model.")

    # ------------------------------------------------------------------ geometry

    def _qpos(self, q: np.ndarray) -> np.ndarray:
        """(N, nq) qpos of postures (N, 3), unchecked."""
        return self.model.qpos_of(q)

    def _site_from_elbow(self, wrist: np.ndarray) -> np.ndarray:
        """(..., 3) the vector elbow centre -> site with shoulder and elbow at 0 and the wrist at
        ``wrist`` (...), from the kinematic chain as MuJoCo computes it (any wrist axes)."""
        w = np.asarray(wrist, dtype=float)
        flat = w.reshape(-1)
        q = np.zeros((flat.size, 3))
        q[:, 2] = flat
        rot, pos, _ = self._chain(self._qpos(q))
        site = pos + rot @ self._site_local
        return (site - self._elbow_m).reshape(w.shape + (3,))

    def _shoulder_centre(self, shoulder: np.ndarray) -> np.ndarray:
        """(..., 3) the shoulder centre with the shoulder at ``shoulder`` (...) rad (it moves
        only with the shoulder girdle)."""
        s = np.asarray(shoulder, dtype=float)
        if self._fixed_shoulder:
            return np.broadcast_to(self.shoulder_m, s.shape + (3,)).copy()
        q = np.zeros((s.size, 3))
        q[:, 0] = s.reshape(-1)
        _, _, anchors = self._chain(self._qpos(q))
        return anchors[self._ids[0]].reshape(s.shape + (3,))

    def _turned(self, elbow: np.ndarray, c: np.ndarray):
        """Elbow -> site ``c`` (..., 3) turned by the elbow angle (...) about the elbow axis
        (Rodrigues), with its first and second derivatives in the angle."""
        a = self.elbow_axis
        along = (c @ a)[..., None] * a
        across = c - along
        normal = np.cross(a, c)
        ce, se = np.cos(elbow)[..., None], np.sin(elbow)[..., None]
        return (along + across * ce + normal * se, -across * se + normal * ce,
                -across * ce - normal * se)

    def _radius2(self, elbow: np.ndarray, c: np.ndarray):
        """The squared planar (x, z) distance shoulder -> site with the shoulder at 0, and its
        first and second derivatives in the elbow angle."""
        turned, d1, d2 = self._turned(elbow, c)
        v = self._upper_m + turned
        vx, vz = v[..., 0], v[..., 2]
        return (vx ** 2 + vz ** 2, 2.0 * (vx * d1[..., 0] + vz * d1[..., 2]),
                2.0 * (d1[..., 0] ** 2 + d1[..., 2] ** 2 + vx * d2[..., 0] + vz * d2[..., 2]))

    def _extremes(self, c: np.ndarray):
        """For elbow->site vectors ``c`` (N, 3): the elbow angles of the farthest and nearest
        planar reach, those reaches (m) and the count of local maxima among the samples."""
        k = np.arange(_EXTREME_SAMPLES) * (2.0 * math.pi / _EXTREME_SAMPLES)
        rho2 = self._radius2(k[None, :], c[:, None, :])[0]
        peaks = np.sum((rho2 > np.roll(rho2, 1, axis=1)) & (rho2 >= np.roll(rho2, -1, axis=1)),
                       axis=1)
        out = []
        for pick in (np.argmax(rho2, axis=1), np.argmin(rho2, axis=1)):
            e = k[pick]
            for _ in range(40):  # Newton on the derivative; the step stays within a sample
                _, d1, d2 = self._radius2(e, c)
                with np.errstate(divide="ignore", invalid="ignore"):
                    step = np.where(d2 != 0, -d1 / d2, 0.0)
                step = np.clip(np.nan_to_num(step), -2 * math.pi / _EXTREME_SAMPLES,
                               2 * math.pi / _EXTREME_SAMPLES)
                e = e + step
                if np.all(np.abs(step) <= _STEP_TOLERANCE_RAD):
                    break
            out.append(e)
        far = np.sqrt(self._radius2(out[0], c)[0])
        near = np.sqrt(self._radius2(out[1], c)[0])
        return out[0], far, out[1], near, peaks

    def _elbow_roots(self, r: np.ndarray, c: np.ndarray, extremes) -> np.ndarray:
        """(N, 2) elbow angles (branch +1, -1) putting the site ``r[:, k]`` (N, 2) from the
        shoulder in the plane (``r`` within the reach), each the root of |P_xz v(e)|^2 = r^2 on
        its arc between the farthest and the nearest reach, by Newton with a bisection
        fallback."""
        e_far, far, e_near, nearest, _ = extremes
        near = e_far + np.mod(e_near - e_far, 2.0 * math.pi)
        # start: the law of cosines of links (far + near) / 2 and (far - near) / 2 (exact for an
        # elbow about -Y); a target at the farthest or nearest reach is at the arc's end
        l1, l2 = 0.5 * (far + nearest), 0.5 * (far - nearest)
        with np.errstate(divide="ignore", invalid="ignore"):
            bend = np.arccos(np.clip((r ** 2 - l1[:, None] ** 2 - l2[:, None] ** 2)
                                     / (2.0 * l1[:, None] * l2[:, None]), -1.0, 1.0))
        bend = np.nan_to_num(bend, nan=0.5 * math.pi)
        out = np.empty((len(r), 2))
        for k, (lo, hi, sign) in enumerate(((e_far, near, 1.0),
                                            (near, e_far + 2.0 * math.pi, -1.0))):
            lo, hi = lo.copy(), hi.copy()
            x = np.clip(e_far + bend[:, k] if k == 0 else e_far + 2.0 * math.pi - bend[:, k],
                        lo, hi)
            edge = (r[:, k] >= far) | (r[:, k] <= nearest)
            x = np.where(r[:, k] >= far, np.where(k == 0, lo, hi), x)
            x = np.where(r[:, k] <= nearest, np.where(k == 0, hi, lo), x)
            active = np.flatnonzero(~edge)  # rows still moving: the others are done
            target2 = r[:, k] ** 2
            for _ in range(_ROOT_ITERATIONS):
                if active.size == 0:
                    break
                xa, la, ha = x[active], lo[active], hi[active]
                rho2, d1, _ = self._radius2(xa, c[active])
                g, dg = sign * (rho2 - target2[active]), sign * d1  # decreasing along the arc
                la = np.where(g > 0, xa, la)
                ha = np.where(g > 0, ha, xa)
                with np.errstate(divide="ignore", invalid="ignore"):
                    newton = xa - g / dg
                inside = np.isfinite(newton) & (newton >= la) & (newton <= ha)
                new = np.where(inside, newton, 0.5 * (la + ha))
                x[active], lo[active], hi[active] = new, la, ha
                active = active[np.abs(new - xa) > _STEP_TOLERANCE_RAD]
            out[:, k] = x
        return out

    def plane_y_at(self, wrist_rad: Any) -> np.ndarray | float:
        """The site's ``y`` (m) with the shoulder and elbow at 0 and the wrist at ``wrist_rad``.
        When :attr:`planar`, every shoulder and elbow angle keeps it; otherwise the ``y`` of a
        solved posture ``q`` is ``forward(q)[..., 1]`` (with the anatomical elbow it changes
        with the elbow angle, by up to a few cm)."""
        y = self._elbow_m[1] + self._site_from_elbow(wrist_rad)[..., 1]
        return float(y) if np.ndim(y) == 0 else y

    # ------------------------------------------------------------------ forward kinematics

    def _points(self, q: np.ndarray):
        flat = q.reshape(-1, 3)
        rot, pos, anchors = self._chain(self._qpos(flat))
        site = pos + rot @ self._site_local
        wrist = anchors.get(self._ids[2], site)  # a forearm site replaces the wrist
        return [anchors[self._ids[0]], anchors[self._ids[1]], wrist, site]

    def joint_points(self, joint_angles_rad: Any) -> np.ndarray:
        """(..., 4, 2) the planar (x, z) positions (world, m) of the shoulder, elbow, wrist and
        site in postures (..., 3) (for a forearm site, the site replaces the wrist and ends the
        chain twice)."""
        q = np.asarray(joint_angles_rad, dtype=float)
        pts = np.stack(self._points(q), axis=-2)[..., [0, 2]]
        return pts.reshape(q.shape[:-1] + (4, 2))

    def forward(self, joint_angles_rad: Any) -> np.ndarray:
        """(..., 3) world position of the site in postures (..., 3) (rad)."""
        q = np.asarray(joint_angles_rad, dtype=float)
        return self._points(q)[3].reshape(q.shape)

    def reach_m(self, wrist_rad: float = 0.0) -> tuple[float, float]:
        """(nearest, farthest) planar (x, z) distance from the shoulder centre that the site
        reaches with the wrist at ``wrist_rad``, over every elbow angle, ignoring the shoulder's
        and elbow's ranges (with the shoulder girdle: from the centre where it has moved)."""
        _, far, _, near, _ = self._extremes(self._site_from_elbow(np.array([float(wrist_rad)])))
        return float(near[0]), float(far[0])

    # ------------------------------------------------------------------ inverse kinematics

    def solve_planar(self, target_xz: Any, wrist_rad: Any
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised geometric solution for planar targets and given wrist angles.

        The site reaches the (x, z) target; its ``y`` is where the arm puts it
        (``forward(q)[..., 1]``: with an oblique elbow it differs between the branches).

        Args:
            target_xz: (N, 2) site targets (x, z), world frame, m.
            wrist_rad: (N,) or scalar wrist angle of each target (rad).

        Returns:
            ``q`` (N, 2, 3): the posture of branch +1 (``[:, 0]``) and -1 (``[:, 1]``), NaN where
            unreachable; ``in_range`` (N, 2) bool; ``miss_m`` (N,) distance outside the annulus
            the site sweeps in the (x, z) plane (0 inside it).
        """
        t = np.atleast_2d(np.asarray(target_xz, dtype=float))
        wrist = np.broadcast_to(np.asarray(wrist_rad, dtype=float), (len(t),))
        return self._planar(t, self._site_from_elbow(wrist), wrist)

    def _planar(self, t: np.ndarray, c: np.ndarray, wrist: np.ndarray):
        """:meth:`solve_planar` for elbow->point vectors ``c`` (N, 3) at posture 0."""
        n = len(t)
        unique, inverse = np.unique(c, axis=0, return_inverse=True)  # often one wrist angle
        ext = tuple(x[inverse.reshape(-1)] for x in self._extremes(unique))
        far, near = ext[1], ext[3]
        shoulder = np.repeat(self._shoulder_centre(np.zeros(n))[:, None, :], 2, axis=1)
        s = np.zeros((n, 2))
        e = np.zeros((n, 2))
        for _ in range(1 if self._fixed_shoulder else _GIRDLE_PASSES):
            # the shoulder centre where each branch's shoulder angle puts it (fixed unless the
            # girdle moves it: then a few fixed-point passes, polished by Newton below)
            rel = t[:, None, :] - shoulder[..., [0, 2]]
            r = np.hypot(rel[..., 0], rel[..., 1])  # (n, 2)
            e = self._elbow_roots(np.clip(r, near[:, None], far[:, None]), c, ext)
            v = self._upper_m + self._turned(e, c[:, None, :])[0]
            s = _wrap_into(np.arctan2(rel[..., 1], rel[..., 0]) - np.arctan2(v[..., 2], v[..., 0]),
                           # the girdle is not 2 pi periodic
                           self.ranges_rad[0, 0] - ANGLE_TOLERANCE_RAD)
            if not self._fixed_shoulder:
                shoulder = self._shoulder_centre(s)
        outside = np.maximum(np.maximum(r - far[:, None], near[:, None] - r), 0.0)
        reach = outside <= REACH_TOLERANCE_M
        if not self._fixed_shoulder:  # Newton on (shoulder, elbow), each branch on its arc
            s, e, residual = self._polish(t, c, s, e, ext)
            reach = residual <= REACH_TOLERANCE_M
            outside = np.where(reach, 0.0, np.maximum(outside, residual))
        miss = np.where(reach.any(axis=1), 0.0, np.min(outside, axis=1))
        tol = ANGLE_TOLERANCE_RAD  # an angle this far outside its range is on its edge
        lo, hi = self.ranges_rad[:, 0], self.ranges_rad[:, 1]
        q = np.empty((n, 2, 3))
        q[..., 0] = _wrap_into(s, lo[0] - tol)
        q[..., 1] = _wrap_into(e, lo[1] - tol)
        q[..., 2] = wrist[:, None]
        q = np.where(reach[..., None], q, np.nan)
        in_range = np.all((q >= lo - tol) & (q <= hi + tol), axis=-1) & reach
        return q, in_range, miss

    def _polish(self, t: np.ndarray, c: np.ndarray, s: np.ndarray, e: np.ndarray, ext):
        """Newton on the planar residual of (shoulder, elbow) (n, 2) when the shoulder centre
        moves with the shoulder angle; each branch's elbow kept on its arc. Returns s, e and
        the planar residual (n, 2), m."""
        e_far, _, e_near, _, _ = ext
        near = e_far + np.mod(e_near - e_far, 2.0 * math.pi)
        arcs = (np.stack([e_far, near], 1), np.stack([near, e_far + 2.0 * math.pi], 1))
        e = arcs[0] + np.mod(e - arcs[0], 2.0 * math.pi)  # each angle on its own arc
        cc = c[:, None, :]
        h = 1e-6

        def residual(s, e):
            v = self._upper_m + self._turned(e, cc)[0]
            return (self._shoulder_centre(s)[..., [0, 2]] + _rot(s, v[..., [0, 2]])
                    - t[:, None, :])

        for _ in range(_NEWTON_STEPS):
            f = residual(s, e)
            v = self._upper_m + self._turned(e, cc)[0]
            d_e = _rot(s, self._turned(e, cc)[1][..., [0, 2]])
            d_s = ((self._shoulder_centre(s + h) - self._shoulder_centre(s - h))[..., [0, 2]]
                   / (2 * h) + _rot(s + 0.5 * math.pi, v[..., [0, 2]]))
            jac = np.stack([d_s, d_e], axis=-1)  # (n, 2, 2 residuals, 2 unknowns)
            det = np.linalg.det(jac)
            safe = np.abs(det) > 1e-14
            jac = np.where(safe[..., None, None], jac, np.eye(2))
            step = np.where(safe[..., None], np.linalg.solve(jac, -f[..., None])[..., 0], 0.0)
            step = np.clip(step, -0.2, 0.2)
            s = _wrap_into(s + step[..., 0], self.ranges_rad[0, 0] - ANGLE_TOLERANCE_RAD)
            e = np.clip(e + step[..., 1], arcs[0], arcs[1])
            if np.all(np.abs(step) <= _STEP_TOLERANCE_RAD):
                break
        return s, e, np.linalg.norm(residual(s, e), axis=-1)

    def _hand_oriented(self, txz: np.ndarray, phi: float):
        """Both branches for a planar target with the hand's segment angle ``phi``: (2, 3)
        postures (NaN where none), (2,) in range, miss (m, of the wrist centre's annulus)."""
        # seed: the wrist centre's two-link problem with the hand as it is at posture 0, then
        # Newton on (shoulder, elbow) with the wrist phi - shoulder - elbow (any wrist axes)
        hand = self.segments_m[2]
        centre = txz - _rot(np.asarray(phi), hand)
        zero = np.zeros(1)
        seed, _, miss = self._planar(centre[None], self._wrist_from_elbow[None], zero)
        q = np.full((2, 3), np.nan)
        if not np.all(np.isfinite(seed)):
            return q, np.zeros(2, dtype=bool), float(miss[0])
        x = seed[0, :, :2].copy()  # (2, 2)
        h = 1e-6
        for _ in range(_NEWTON_STEPS):
            def res(z):
                w = phi - z[..., 0] - z[..., 1]
                p = self.forward(np.stack([z[..., 0], z[..., 1], w], axis=-1))
                return p[..., [0, 2]] - txz
            f = res(x)
            jac = np.stack([(res(x + h * np.eye(2)[i]) - res(x - h * np.eye(2)[i])) / (2 * h)
                            for i in range(2)], axis=-1)  # (2 branches, 2 res, 2 vars)
            det = np.linalg.det(jac)
            safe = np.abs(det) > 1e-14
            jac = np.where(safe[..., None, None], jac, np.eye(2))
            step = np.where(safe[..., None], np.linalg.solve(jac, -f[..., None])[..., 0], 0.0)
            step = np.clip(step, -0.2, 0.2)
            x = x + step
            # the girdle is not 2 pi periodic
            x[:, 0] = _wrap_into(x[:, 0], self.ranges_rad[0, 0] - ANGLE_TOLERANCE_RAD)
            if np.all(np.abs(step) <= _STEP_TOLERANCE_RAD):
                break
        ok = np.all(np.abs(res(x)) <= REACH_TOLERANCE_M, axis=-1)
        tol = ANGLE_TOLERANCE_RAD  # an angle this far outside its range is on its edge
        lo, hi = self.ranges_rad[:, 0], self.ranges_rad[:, 1]
        q[:, 0] = _wrap_into(x[:, 0], lo[0] - tol)
        q[:, 1] = _wrap_into(x[:, 1], lo[1] - tol)
        q[:, 2] = _wrap_into(phi - x[:, 0] - x[:, 1], lo[2] - tol)
        q = np.where(ok[:, None], q, np.nan)
        in_range = np.all((q >= lo - tol) & (q <= hi + tol), axis=-1) & ok
        return q, in_range, float(miss[0])

    def _nearest_m(self, target: np.ndarray, wrist_of) -> float:
        """Distance from ``target`` (3,) to the nearest point the site reaches (every shoulder and
        elbow angle, the wrist ``wrist_of(shoulder, elbow)``): a grid, then least squares."""
        import scipy.optimize  # noqa: PLC0415

        def where(z: np.ndarray) -> np.ndarray:
            z = np.asarray(z, dtype=float)
            return self.forward(np.stack([z[..., 0], z[..., 1], wrist_of(z[..., 0], z[..., 1])],
                                         axis=-1))

        g = np.linspace(-math.pi, math.pi, 61)[:-1]
        grid = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
        dist = np.linalg.norm(where(grid) - target, axis=-1)
        best = math.inf
        for start in grid[np.argsort(dist)[:4]]:
            fit = scipy.optimize.least_squares(lambda z: where(z[None])[0] - target, start,
                                               method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
            best = min(best, float(np.linalg.norm(fit.fun)))
        return best

    def solve(self, target_m: Sequence[float], *, wrist_rad: float | None = None,
              hand_angle_rad: float | None = None) -> tuple[IKSolution, IKSolution]:
        """Both elbow branches (+1, then -1) that put the site at ``target_m``.

        Args:
            target_m: (3,) world target (x, y, z) m. Its (x, z) fixes the posture of each
                branch; a ``y`` other than the one that posture puts the site at
                (``forward(q)[1]``) makes the branch UNREACHABLE (its posture kept), with
                ``miss_m`` the distance from the target to the nearest point the site reaches
                (every shoulder and elbow angle, this wrist or hand orientation).
            wrist_rad: the preferred wrist angle (default 0, neutral) when no hand orientation
                is given.
            hand_angle_rad: the hand's orientation as its segment angle (the paper's convention:
                ``shoulder + elbow + wrist``); the wrist follows from it. Only for a hand site.

        Raises:
            ValueError: a target that is not three finite numbers, both ``wrist_rad`` and
                ``hand_angle_rad``, or an orientation for a forearm site.
        """
        target = np.array(target_m, dtype=float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise ValueError(f"The target must be three finite numbers (x, y, z) in m, world "
                             f"frame; got {target_m!r}.")
        if wrist_rad is not None and hand_angle_rad is not None:
            raise ValueError("Give the wrist angle or the hand orientation, not both.")
        if hand_angle_rad is not None and not self.on_hand:
            raise ValueError(f"Site {self.site!r} is on the forearm: the hand's orientation does "
                             f"not move it; give wrist_rad instead.")
        txz = target[[0, 2]]
        if hand_angle_rad is None:
            wrist = 0.0 if wrist_rad is None else float(wrist_rad)
            if not math.isfinite(wrist):
                raise ValueError(f"wrist_rad must be finite; got {wrist_rad!r}.")
            q, _, miss = self.solve_planar(txz[None], wrist)
            q, planar_miss = q[0], float(miss[0])
            wrist_of = lambda s, e: np.full(np.shape(s), wrist)  # noqa: E731
        else:
            phi = float(hand_angle_rad)
            if not math.isfinite(phi):
                raise ValueError(f"hand_angle_rad must be finite; got {hand_angle_rad!r}.")
            q, _, planar_miss = self._hand_oriented(txz, phi)
            wrist_of = lambda s, e: phi - s - e  # noqa: E731
        nearest = None
        out = []
        for k, branch in enumerate((1, -1)):
            qk = q[k]
            finite = bool(np.all(np.isfinite(qk)))
            reached = self.forward(qk) if finite else np.full(3, np.nan)
            dy = float(target[1] - reached[1]) if finite else math.nan
            if not finite or abs(dy) > REACH_TOLERANCE_M:
                if nearest is None:
                    nearest = self._nearest_m(target, wrist_of)
                where = (f"{planar_miss:.4g} m outside the annulus the site sweeps in (x, z)"
                         if not finite else f"at y = {reached[1]:.4g} m for this (x, z), "
                                            f"{abs(dy):.4g} m off the target's y")
                out.append(IKSolution(
                    IKStatus.UNREACHABLE, target, self.joint_names,
                    qk if finite else np.full(3, np.nan), np.full(3, np.nan), nearest, branch, 0,
                    f"Target {target.tolist()} m cannot be reached by site {self.site!r}: "
                    f"{where}; the nearest point it reaches is {nearest:.4g} m away."))
                continue
            lo, hi = self.ranges_rad.T
            bad = [(n, v, a, b) for n, v, a, b in zip(self.joint_names, qk, lo, hi)
                   if not (a - ANGLE_TOLERANCE_RAD <= v <= b + ANGLE_TOLERANCE_RAD)]
            if bad:
                text = "; ".join(f"{n} {math.degrees(v):.2f} deg outside "
                                 f"[{math.degrees(a):.1f}, {math.degrees(b):.1f}] deg"
                                 for n, v, a, b in bad)
                out.append(IKSolution(IKStatus.OUT_OF_RANGE, target, self.joint_names, qk,
                                      reached, float(np.linalg.norm(reached - target)), branch, 0,
                                      f"Elbow branch {branch:+d} reaches the target with {text}."))
            else:
                qk = np.clip(qk, lo, hi)
                reached = self.forward(qk)
                out.append(IKSolution(IKStatus.REACHED, target, self.joint_names, qk, reached,
                                      float(np.linalg.norm(reached - target)), branch, 0,
                                      f"Elbow branch {branch:+d} reaches the target."))
        return out[0], out[1]
