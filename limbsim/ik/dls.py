"""Damped least squares on MuJoCo's site Jacobian (``mj_jacSite``) for any model with a named
end site, :func:`solve_ik_dls` (:mod:`limbsim.ik` describes it beside the closed form).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from limbsim.mujoco_import import mujoco  # MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.model import Model
from limbsim.model.elements import ANGLE_TOLERANCE_RAD
from limbsim.ik.result import IKSolution, IKStatus

__all__ = ["solve_ik_dls"]


class _Chain:
    """The free coordinates of a model as DLS sees them: names, ranges, qpos(z), dq/dz."""

    def __init__(self, model: Any, coordinates: Sequence[str] | None,
                 fixed: Mapping[str, float] | None) -> None:
        self.model = model
        if isinstance(model, Model) and model.package is not None:
            names = tuple(model.joint_names)
            chosen = names if coordinates is None else tuple(coordinates)
            for c in chosen:
                if c not in names:
                    raise ValueError(f"Unknown coordinate {c!r}; the arm has {', '.join(names)}.")
            if fixed:
                for c in fixed:
                    if c not in names:
                        raise ValueError(f"Unknown coordinate {c!r} in fixed; the arm has "
                                         f"{', '.join(names)}.")
            self.all_names = names
            self.names = chosen
            self.cols = [names.index(c) for c in chosen]
            self.ranges = np.array(model.joint_ranges_rad, dtype=float)[self.cols]
            self.base = np.array([float((fixed or {}).get(n, 0.0)) for n in names])
            self._limb = True
        elif isinstance(model, Model):
            chosen = (tuple(c for c in model.coordinate_names if c not in model.locked)
                      if coordinates is None else tuple(coordinates))
            ranges = []
            for c in chosen:
                coord = model.coordinate(c)  # ValueError with suggestions when unknown
                if c not in model.coordinate_names:
                    raise ValueError(f"Coordinate {c!r} is not independent; name its driver.")
                ranges.append(coord.range if coord.range is not None else (-math.inf, math.inf))
            self.names = chosen
            self.ranges = np.array(ranges, dtype=float).reshape(-1, 2)
            self.fixed = dict(fixed or {})
            model.qpos(self.fixed)  # checks the fixed coordinates
            self._limb = False
        else:
            raise TypeError(f"solve_ik_dls needs a limbsim Model; got "
                            f"{type(model).__name__}.")
        if not self.names:
            raise ValueError("No free coordinates to move; name at least one.")

    def _joint_angles(self, z: np.ndarray) -> np.ndarray:
        """A paper-arm Model's (3,) joint angles with the free ones at ``z``."""
        q = self.base.copy()
        q[self.cols] = z
        return q

    def qpos(self, z: np.ndarray) -> np.ndarray:
        if self._limb:
            return self.model.qpos(self._joint_angles(z))
        posture = dict(self.fixed)
        posture.update({n: float(v) for n, v in zip(self.names, z)})
        return self.model.qpos(posture)

    def jacobian_map(self, qpos: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(nv, Z) dqvel/dz at ``qpos``, the qpos of the free coordinates ``z``."""
        if self._limb:  # with the slopes of the model's polynomial followers
            return self.model.coupling_at(self._joint_angles(z))[:, self.cols]
        full = self.model.coordinate_jacobian(qpos)
        idx = [self.model.coordinate_names.index(n) for n in self.names]
        return full[:, idx]

    def initial(self, initial: Mapping[str, float] | Sequence[float] | None) -> np.ndarray:
        if initial is None:
            if self._limb:
                z = self.base[self.cols]
            else:
                q0 = self.model.qpos(self.fixed)
                z = np.array([q0[self.model.coordinate(n).qpos_index] for n in self.names])
        elif isinstance(initial, Mapping):
            unknown = [k for k in initial if k not in self.names]
            if unknown:
                raise ValueError(f"initial names {unknown}, which are not free coordinates "
                                 f"({', '.join(self.names)}).")
            z = self.initial(None)
            for i, n in enumerate(self.names):
                if n in initial:
                    z[i] = float(initial[n])
        else:
            z = np.array(initial, dtype=float)
            if z.shape != (len(self.names),):
                raise ValueError(f"initial needs {len(self.names)} values ({', '.join(self.names)}); "
                                 f"got shape {z.shape}.")
        if not np.all(np.isfinite(z)):
            raise ValueError(f"initial posture {z.tolist()} is not finite.")
        return np.clip(z, self.ranges[:, 0], self.ranges[:, 1])


def solve_ik_dls(model: Any, site: str, target_m: Sequence[float], *,
                 coordinates: Sequence[str] | None = None,
                 fixed: Mapping[str, float] | None = None,
                 initial: Mapping[str, float] | Sequence[float] | None = None,
                 damping: float = 0.05, tolerance_m: float = 1e-6,
                 max_iterations: int = 500, max_step_rad: float = 0.2,
                 restarts: int = 4, target_orientation: Any = None,
                 orientation_weight_m: float = 0.1, tolerance_rad: float = 1e-5) -> IKSolution:
    """Damped least squares: a posture of the free coordinates putting ``site`` at the target
    (and, optionally, turning the site's frame to ``target_orientation``).

    Each iteration computes the site's position Jacobian with ``mj_jacSite`` (after
    ``mj_kinematics`` and ``mj_comPos``), maps it to the free coordinates (through the paper's
    bisector coupling or the model's joint couplings), takes the step
    ``dz = J^T (J J^T + damping^2 I)^-1 e`` towards the target (scaled to at most
    ``max_step_rad``) and projects ``z`` onto the coordinates' ranges. With an orientation the
    error also holds ``orientation_weight_m`` times the rotation vector from the site's frame
    to the target's (world frame) and ``J`` the same multiple of the rotation Jacobian.

    Args:
        model: a :class:`~limbsim.model.model.Model` (the paper's arm or any MuJoCo model).
        site: the end site (ValueError naming the nearest when unknown).
        target_m: (3,) world target, m.
        coordinates: the free coordinates (default: every independent coordinate that is not
            locked; the paper arm's three joints).
        fixed: values (rad / m) of other coordinates, held during the search (default: the
            model's defaults).
        initial: the start (names -> values, or one value per free coordinate; default the
            model's default posture), clipped into the ranges.
        damping: lambda, m (larger: steadier, slower near the target).
        tolerance_m: the target counts as reached within this distance.
        max_iterations: iterations before giving up.
        max_step_rad: the largest step of any coordinate per iteration.
        restarts: when the descent from ``initial`` stops short (a local minimum, often at a
            range's end), this many further descents from postures spread evenly over the
            ranges (deterministic); the closest result is returned.
        target_orientation: optional (3, 3) rotation matrix of the site's frame in the world
            frame (``data.site_xmat`` reshaped), or a unit quaternion (w, x, y, z).
        orientation_weight_m: metres an orientation error of 1 rad counts as.
        tolerance_rad: with an orientation, it counts as reached within this angle.

    Returns:
        :class:`IKSolution`: REACHED within ``tolerance_m`` (and ``tolerance_rad``); otherwise
        UNREACHABLE with the distance (and ``miss_rad``, the angle) of the closest iterate (a
        local minimum inside the ranges; another ``initial`` may do better).
    """
    target = np.array(target_m, dtype=float)
    if not (isinstance(restarts, int) and restarts >= 0):
        raise ValueError(f"restarts must be a non-negative integer; got {restarts!r}.")
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"The target must be three finite numbers (x, y, z) in m, world frame; "
                         f"got {target_m!r}.")
    for name, value in (("damping", damping), ("tolerance_m", tolerance_m),
                        ("max_step_rad", max_step_rad)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number; got {value!r}.")
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise ValueError(f"max_iterations must be a positive integer; got {max_iterations!r}.")
    goal = _orientation(target_orientation)
    for name, value in (("orientation_weight_m", orientation_weight_m),
                        ("tolerance_rad", tolerance_rad)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number; got {value!r}.")
    chain = _Chain(model, coordinates, fixed)
    sid = model.site_id(site)
    m = model.mj_model
    d = mujoco.MjData(m)
    lo, hi = chain.ranges[:, 0], chain.ranges[:, 1]
    starts = [chain.initial(initial)]
    finite_lo = np.where(np.isfinite(lo), lo, -math.pi)
    finite_hi = np.where(np.isfinite(hi), hi, math.pi)
    starts += [finite_lo + (finite_hi - finite_lo) * f
               for f in _spread_fractions(int(restarts), len(lo))]
    weight = float(orientation_weight_m)
    best = None
    total = 0
    for z0 in starts:
        found = _dls_descent(m, d, chain, sid, target, goal, weight, z0, lo, hi, damping,
                             tolerance_m, tolerance_rad, max_iterations, max_step_rad)
        total += found[-1]
        if best is None or found[0] < best[0]:
            best = found
        if found[1] <= tolerance_m and found[2] <= tolerance_rad:
            break
    _, err, angle, z, p, _ = best
    it = total
    names = chain.names
    turned = f" and {angle:.3g} rad of the orientation" if goal is not None else ""
    if err <= tolerance_m and angle <= tolerance_rad:
        return IKSolution(IKStatus.REACHED, target, names, z, p, err, 0, it,
                          f"Site {site!r} reaches the target within {err:.3g} m{turned} after "
                          f"{it} iterations.", miss_rad=angle)
    at_limit = [n for n, v, a, b in zip(names, z, lo, hi)
                if v <= a + ANGLE_TOLERANCE_RAD or v >= b - ANGLE_TOLERANCE_RAD]
    limits = f"; at the end of its range: {', '.join(at_limit)}" if at_limit else ""
    return IKSolution(IKStatus.UNREACHABLE, target, names, z, p, err, 0, it,
                      f"Site {site!r} misses the target {target.tolist()} m by {err:.4g} m"
                      f"{turned} (the nearest damped least squares found in {it} iterations"
                      f"{limits}).", miss_rad=angle)


def _spread_fractions(count: int, dims: int) -> list[np.ndarray]:
    """``count`` points of (0, 1)^dims spread evenly and deterministically (a Kronecker
    sequence: multiples of the fractional parts of square roots of primes, mod 1); the package
    draws no random numbers, so the same call gives the same answer."""
    primes, n = [], 2
    while len(primes) < dims:
        if all(n % p for p in primes):
            primes.append(n)
        n += 1
    steps = np.array([math.sqrt(p) % 1.0 for p in primes])
    return [np.mod(0.5 + (k + 1) * steps, 1.0) for k in range(count)]


def _orientation(value: Any) -> np.ndarray | None:
    """A (3, 3) rotation matrix from a matrix or a unit quaternion (w, x, y, z); None stays."""
    if value is None:
        return None
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        a = np.full(1, np.nan)
    if a.shape == (4,) and np.all(np.isfinite(a)) and abs(np.linalg.norm(a) - 1.0) < 1e-6:
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, a / np.linalg.norm(a))
        return mat.reshape(3, 3)
    if a.shape in ((3, 3), (9,)) and np.all(np.isfinite(a)):
        a = a.reshape(3, 3)
        if np.allclose(a @ a.T, np.eye(3), atol=1e-6) and np.linalg.det(a) > 0:
            return a
    raise ValueError(f"target_orientation must be a rotation matrix (3 x 3, orthonormal, det "
                     f"+1) or a unit quaternion (w, x, y, z) in the world frame; got {value!r}.")


def _rotation_error(goal: np.ndarray, current: np.ndarray) -> np.ndarray:
    """(3,) world-frame rotation vector turning ``current`` into ``goal`` (axis x angle)."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (goal @ current.T).ravel())
    vel = np.zeros(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


def _dls_descent(m, d, chain: _Chain, sid: int, target: np.ndarray, goal: np.ndarray | None,
                 weight: float, z: np.ndarray, lo: np.ndarray, hi: np.ndarray, damping: float,
                 tolerance_m: float, tolerance_rad: float, max_iterations: int,
                 max_step_rad: float):
    """One damped least-squares descent from ``z``: (combined error, distance m, angle rad, z,
    site position, iterations) of the closest iterate."""
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv)) if goal is not None else None
    z = z.copy()
    best = (math.inf, math.inf, 0.0, z.copy(), np.full(3, np.nan))
    stalled = 0
    it = 0
    # Levenberg-Marquardt damping: halved after a step that lowers the error, quadrupled (and
    # the step taken back) after one that does not. A fixed damping crawls along a direction the
    # site barely moves in (the anatomical wrist's oblique axes move the hand ~0.1 of its
    # planar motion out of the plane): 1e-4 m left after 500 iterations.
    lam = damping
    for it in range(1, max_iterations + 1):
        d.qpos[:] = chain.qpos(z)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        p = d.site_xpos[sid].copy()
        e = target - p
        dist = float(np.linalg.norm(e))
        angle = 0.0
        if goal is not None:
            rot = _rotation_error(goal, d.site_xmat[sid].reshape(3, 3))
            angle = float(np.linalg.norm(rot))
            e = np.concatenate([e, weight * rot])
        err = float(np.linalg.norm(e))
        if err < best[0] - 1e-12:
            best, stalled = (err, dist, angle, z.copy(), p), 0
            lam = max(0.5 * lam, 1e-4 * damping)
        else:
            stalled += 1
            lam = min(4.0 * lam, 1e2 * damping)
            if stalled < 25 and np.isfinite(best[0]):
                z = best[3].copy()  # take the step back and retry with more damping
                d.qpos[:] = chain.qpos(z)
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                e = target - d.site_xpos[sid]
                if goal is not None:
                    e = np.concatenate([e, weight * _rotation_error(goal, d.site_xmat[sid].reshape(3, 3))])
        if (dist <= tolerance_m and angle <= tolerance_rad) or stalled >= 25:
            break
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        jac = jacp if jacr is None else np.vstack([jacp, weight * jacr])
        jac = jac @ chain.jacobian_map(d.qpos, z)
        step = jac.T @ np.linalg.solve(jac @ jac.T + lam ** 2 * np.eye(len(e)), e)
        big = float(np.max(np.abs(step))) if step.size else 0.0
        if big > max_step_rad:
            step *= max_step_rad / big
        z = np.clip(z + step, lo, hi)
    return (*best, it)
