"""The postures of a map's cells: the grid plane of a model and the inverse kinematics that fills it.

Two ways, one interface (``candidates(xz)``: postures, in range, branch, miss):

- the paper's arm: :class:`limbsim.ik.ArmIK`, closed form, for each preferred wrist angle both
  elbow branches (:func:`arm_candidates`); the grid's ``x`` and ``z`` are world X and Z and the
  site's ``y`` is where the arm puts it;
- any other model: :class:`PlaneIK`, damped least squares (:func:`limbsim.ik.solve_ik_dls`) of
  the end site onto the cell's point of a stated plane, moving the stated coordinates and holding
  the others at the stated posture (or the model's default). One candidate per cell (branch 0).

**The grid plane of another model.** The plane is spanned by a horizontal world unit vector
``h`` (``plane_axis``: the grid's ``x``) and world Z (the grid's ``z``; MuJoCo's gravity is -Z);
its normal is ``n = h x Z`` and it lies at ``plane_offset_m`` along ``n``. A cell ``(x, z)`` is
the world point ``x h + plane_offset_m n + z Z``. Defaults: ``h`` from :data:`PLANE_AXES` for
a model named there (myoArm: world -Y, anterior, so the plane is parallel to the sagittal
plane and ``n`` = world -X, lateral for its right arm), else world +X; the offset is where the
end site lies along ``n`` in the held posture (the arm hanging at the model's default), so the
plane passes through the hand. The moved coordinates default to :data:`MOVED_COORDINATES` for
a named model (myoArm: shoulder elevation plane, elevation, elbow flexion: three coordinates for
the three components of a point), else every independent, unlocked coordinate that moves the
end site's body. The grid's centre (the "shoulder") is the anchor of the first moved
coordinate's joint, and the reach is the farthest the site gets from it over postures spread
evenly over the moved coordinates' ranges (a bound for the grid, not a promise: cells the IK
cannot reach are ``UNREACHABLE`` with the distance by which its closest posture misses them).

**A plane the site cannot cover is refused.** The rank of the site's Jacobian by the moved
coordinates (at the held posture and :data:`DIMENSION_SAMPLES` spread postures) is the
dimension of the positions the site reaches; the grid plane cuts one from it unless the site
moves parallel to the plane. Below 2 (one coordinate, as myoElbow's elbow: an arc; or a surface
across the plane) a plane of cells meets the reached set in points or a curve, almost every
cell would be unreachable, and :class:`PlaneIK` raises ``ValueError`` with both dimensions and
what to do (more coordinates, the plane axis holding a planar motion, or a batch along the one
coordinate).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from limbsim.mujoco_import import mujoco  # MuJoCo's safe import (MUJOCO_GL care)
from limbsim.ik import IKStatus, solve_ik_dls

__all__ = ["MOVED_COORDINATES", "PLANE_AXES", "PlaneIK", "arm_candidates", "IK_TOLERANCE_M"]

PLANE_AXES: Mapping[str, tuple[float, float, float]] = {
    "myoarm": (0.0, -1.0, 0.0),  # MyoSuite's arm faces world -Y; -X is lateral (right arm)
}
"""The grid's horizontal axis (world) of named models, by the name they load with."""

MOVED_COORDINATES: Mapping[str, tuple[str, ...]] = {
    "myoarm": ("elv_angle_r", "shoulder_elv_r", "elbow_flexion_r"),
}
"""The coordinates a map of a named model moves unless others are given."""

IK_TOLERANCE_M = 1e-6
"""A cell counts as reached when the damped least squares puts the site within this distance
of the cell's point (1 um: far below a cell, far above round-off)."""

REACH_SAMPLES = 512  # postures spread over the moved coordinates' ranges for the reach bound
DIMENSION_SAMPLES = 32  # of those, the postures whose site Jacobian gives the reachable dimension
RANK_RTOL = 1e-6  # a singular value (or the Jacobian's component along the plane's normal)
#                   below this fraction of the largest is zero
DLS_RESTARTS = 4  # further descents from postures spread over the ranges (deterministic)


def arm_candidates(ik: Any, wrist_rad: Sequence[float], xz: np.ndarray):
    """The paper arm's (n, C, 3) postures, (n, C) in range, (n, C) branch, (n,) miss (m) of the
    cells ``xz`` (n, 2): for each wrist angle both elbow branches (:meth:`ArmIK.solve_planar`)."""
    qs, ok, br, miss = [], [], [], None
    for w in wrist_rad:
        q, in_range, m = ik.solve_planar(xz, w)
        qs.append(q)
        ok.append(in_range)
        br.append(np.broadcast_to(np.array([1, -1], dtype=np.int8), in_range.shape))
        miss = m if miss is None else np.minimum(miss, m)
    return (np.concatenate(qs, axis=1), np.concatenate(ok, axis=1), np.concatenate(br, axis=1),
            miss)


def _unit_horizontal(axis: Any) -> np.ndarray:
    try:
        h = np.array(axis, dtype=float)
    except (TypeError, ValueError):
        h = np.full(1, np.nan)
    if h.shape != (3,) or not np.all(np.isfinite(h)):
        raise ValueError(f"plane_axis {axis!r} is not three finite numbers; give the grid's "
                         f"horizontal axis as a world vector, e.g. (0, -1, 0) for myoArm's "
                         f"anterior.")
    if abs(h[2]) > 1e-9 * max(1.0, float(np.linalg.norm(h))) or np.linalg.norm(h[:2]) == 0:
        raise ValueError(f"plane_axis {h.tolist()} is not horizontal (its Z must be 0): the grid's "
                         f"other axis is world Z, so give a horizontal vector such as (1, 0, 0) "
                         f"or (0, -1, 0).")
    return h / np.linalg.norm(h)


class PlaneIK:
    """The postures putting a model's end site at the points of a grid plane (module docstring).

    Args:
        model: a :class:`~limbsim.model.model.Model`.
        site: the end site.
        coordinates: the coordinates moved (None: the default, see the module docstring).
        posture: ``{coordinate: value}`` held (rad or m); unnamed ones at the model's default.
        plane_axis: (3,) the grid's horizontal axis, world (None: the default).
        plane_offset_m: the plane's position along its normal (None: through the site).
        name: the name the model loaded with (for the defaults of :data:`PLANE_AXES`).

    Attributes:
        coordinates: the moved coordinates; ``axis``, ``normal`` (3,) world unit vectors;
        ``offset_m``; ``shoulder_world_m`` (3,) the grid's centre, world;
        ``shoulder_m`` (3,) it in the grid's frame (x along ``axis``, y along ``normal``, z up);
        ``site_dimension``, ``plane_dimension`` the dimension of the site's reached positions and
        of their cut with the plane (module docstring).

    Raises:
        ValueError: an unknown site or coordinate (nearest names suggested), a coupled or
            locked coordinate to move, a held value outside its range, a plane axis that is not
            horizontal, no coordinate to move, moved coordinates whose site cannot cover an
            area of the plane (``plane_dimension`` < 2).
    """

    def __init__(self, model: Any, site: str, *, coordinates: Sequence[str] | None = None,
                 posture: Mapping[str, float] | None = None, plane_axis: Any = None,
                 plane_offset_m: float | None = None, name: str = "") -> None:
        self.model = model
        self.site = site
        self.site_id = model.site_id(site)  # ValueError naming the nearest sites
        self.posture = dict(posture or {})
        model.qpos(self.posture)  # unknown, coupled or out-of-range held values: ValueError
        m = model.mj_model
        if coordinates is None:
            coordinates = MOVED_COORDINATES.get(name) or _site_moving_coordinates(model, site)
        coordinates = tuple(coordinates)
        if not coordinates:
            raise ValueError(f"No coordinate moves site {site!r}; name the coordinates to move "
                             f"(coordinates=..., --move ...).")
        for c in coordinates:
            model.coordinate(c)  # unknown: ValueError with the nearest names
            if c not in model.coordinate_names:
                raise ValueError(f"Coordinate {c!r} is not independent (a follower of a joint "
                                 f"coupling); move its driver instead.")
            if c in model.locked:
                raise ValueError(f"Coordinate {c!r} is locked in this model; it cannot be moved "
                                 f"by the map's inverse kinematics.")
        if len(set(coordinates)) != len(coordinates):
            raise ValueError(f"A moved coordinate is named twice: {list(coordinates)}.")
        held_moved = sorted(set(coordinates) & set(self.posture))
        if held_moved:
            raise ValueError(f"Coordinate(s) {', '.join(held_moved)} are both moved by the map and "
                             f"held by posture=/--set; give each in one of them.")
        self.coordinates = coordinates
        self.axis = _unit_horizontal(PLANE_AXES.get(name, (1.0, 0.0, 0.0)) if plane_axis is None
                                     else plane_axis)
        self.normal = np.cross(self.axis, [0.0, 0.0, 1.0])
        self._data = model.new_data()
        ranges = [model.coordinate(c).range or (-math.pi, math.pi) for c in coordinates]
        self.ranges = np.array(ranges, dtype=float)
        base = self._site(self._z0())
        if plane_offset_m is None:
            plane_offset_m = float(base @ self.normal)
        if not math.isfinite(float(plane_offset_m)):
            raise ValueError(f"plane_offset_m {plane_offset_m!r} is not a finite distance in m.")
        self.offset_m = float(plane_offset_m)
        joint = m.joint(model.coordinate(coordinates[0]).name).id
        self.shoulder_world_m = self._anchor(self._z0(), joint)
        self.shoulder_m = self.to_grid(self.shoulder_world_m)
        from limbsim.ik.dls import _spread_fractions  # noqa: PLC0415  (the DLS restarts' sequence)

        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        far = max(float(np.linalg.norm(self._site(lo + (hi - lo) * f) - self.shoulder_world_m))
                  for f in _spread_fractions(REACH_SAMPLES, len(coordinates)))
        self.reach = far
        self.site_dimension, self.plane_dimension = self._dimensions(
            [self._z0()] + [lo + (hi - lo) * f
                            for f in _spread_fractions(DIMENSION_SAMPLES, len(coordinates))])
        if self.plane_dimension < 2:
            raise ValueError(self._not_an_area(name))

    def _jacobian(self, z: np.ndarray) -> np.ndarray:
        """(3, Z) the site's world position's derivative by the moved coordinates at ``z``
        (through the couplings' followers)."""
        m = self.model.mj_model
        d = self._kinematics(z)
        mujoco.mj_comPos(m, d)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, self.site_id)
        cols = [self.model.coordinate_names.index(c) for c in self.coordinates]
        return jacp @ self.model.coordinate_jacobian(d.qpos)[:, cols]

    def _dimensions(self, postures: Sequence[np.ndarray]) -> tuple[int, int]:
        """(the dimension of the set of site positions the moved coordinates reach, that of its
        cut with the grid plane), the largest over ``postures``; ``self._turn_to`` the plane
        axis of a vertical grid plane holding the site's motion when it lies in one (else
        None). With the Jacobian ``J``: the first is ``rank J``; the plane (normal ``n``) cuts
        one dimension from it unless ``n^T J = 0``, i.e. unless the site moves within planes
        parallel to the grid."""
        site = plane = 0
        normals = []
        for z in postures:
            jac = self._jacobian(z)
            u, s, _ = np.linalg.svd(jac)
            if not s.size or s[0] == 0.0:
                continue
            rank = int(np.sum(s > RANK_RTOL * s[0]))
            leaves = float(np.linalg.norm(self.normal @ jac)) > RANK_RTOL * s[0]
            site, plane = max(site, rank), max(plane, rank - int(leaves))
            normals.append(u[:, 2] if rank == 2 else None)
        self._turn_to = None
        if site == 2 and normals and all(v is not None and abs(v @ normals[0]) > 1 - RANK_RTOL
                                         for v in normals) and abs(normals[0][2]) < RANK_RTOL:
            axis = np.cross([0.0, 0.0, 1.0], normals[0])  # axis x Z = the motion's normal
            self._turn_to = axis / np.linalg.norm(axis)
        return site, plane

    def _not_an_area(self, name: str) -> str:
        """The refusal of a plane the site cannot cover: the dimensions and what to do."""
        k, coords = len(self.coordinates), ", ".join(self.coordinates)
        swept = {0: "a point", 1: "a curve", 2: "a surface"}.get(self.site_dimension, "a volume")
        cut = "points at most" if self.plane_dimension == 0 else "a curve"
        text = (f"A map of {name or 'this model'} needs its end site {self.site!r} to cover an "
                f"area of the grid plane, and it cannot: moving {coords} ({k} coordinate"
                f"{'s' if k > 1 else ''}) the site sweeps {swept} (dimension "
                f"{self.site_dimension}), which the grid plane (normal "
                f"{np.round(self.normal, 3).tolist()}, offset {self.offset_m:.3f} m) meets in "
                f"{cut} (dimension {self.plane_dimension} within the grid plane); a map of (x, "
                f"z) cells needs 2, else almost every cell is unreachable. ")
        ways = []
        if self._turn_to is not None:
            ways.append(f"turn the grid plane to hold the site's motion (plane_axis="
                        f"{np.round(self._turn_to, 6).tolist()}, --plane-axis)")
        others = [c for c in _site_moving_coordinates(self.model, self.site)
                  if c not in self.coordinates and c not in self.posture]
        if others:
            ways.append(f"move more coordinates (coordinates=, --move; others that move the "
                        f"site: {', '.join(others)})")
        if ways:
            way = " or ".join(ways)
            return text + way[0].upper() + way[1:] + "."
        c = self.coordinates[0]
        unit = "_m" if self.model.coordinate(c).kind.value == "slide" else "_deg"
        return text + (f"The model has no other coordinate to move: compute along {coords} "
                       f"instead, e.g. limbsim batch --model {name or 'MJCF'} --input a CSV of "
                       f"the column {c}{unit} (docs/maps.md, 'A model that cannot cover the "
                       f"plane').")

    def _z0(self) -> np.ndarray:
        q0 = self.model.qpos(self.posture)
        return np.array([q0[self.model.coordinate(c).qpos_index] for c in self.coordinates])

    def qpos(self, z: np.ndarray) -> np.ndarray:
        """The model's qpos with the moved coordinates at ``z`` and the others held."""
        posture = dict(self.posture)
        posture.update({c: float(v) for c, v in zip(self.coordinates, z)})
        return self.model.qpos(posture)

    def _kinematics(self, z: np.ndarray):
        d = self._data
        d.qpos[:] = self.qpos(z)
        mujoco.mj_kinematics(self.model.mj_model, d)
        return d

    def _site(self, z: np.ndarray) -> np.ndarray:
        return self._kinematics(z).site_xpos[self.site_id].copy()

    def _anchor(self, z: np.ndarray, joint: int) -> np.ndarray:
        return self._kinematics(z).xanchor[joint].copy()

    def to_grid(self, world: np.ndarray) -> np.ndarray:
        """(..., 3) world points in the grid's frame: (along ``axis``, along ``normal``, Z)."""
        w = np.asarray(world, dtype=float)
        return np.stack([w @ self.axis, w @ self.normal, w[..., 2]], axis=-1)

    def point(self, x: float, z: float) -> np.ndarray:
        """(3,) the world point of the cell (x, z)."""
        return x * self.axis + self.offset_m * self.normal + np.array([0.0, 0.0, z])

    def reach_m(self, wrist_rad: float = 0.0) -> tuple[float, float]:
        """(0, farthest) distance of the site from the grid's centre, m (as ArmIK.reach_m)."""
        del wrist_rad
        return 0.0, self.reach

    def candidates(self, xz: np.ndarray):
        """(n, 1, Z) postures over ``model.coordinate_names``, (n, 1) reached in range, (n, 1)
        branch 0, (n,) miss (m) of the cells ``xz`` (n, 2): one DLS per cell from the held
        posture, restarted from spread postures when it stops short."""

        names = self.model.coordinate_names
        n = len(xz)
        q = np.full((n, 1, len(names)), np.nan)
        ok = np.zeros((n, 1), dtype=bool)
        miss = np.full(n, np.nan)
        cols = [names.index(c) for c in self.coordinates]
        base = self._independent(self.model.qpos(self.posture))
        for i, (x, z) in enumerate(np.asarray(xz, dtype=float)):
            sol = solve_ik_dls(self.model, self.site, self.point(x, z),
                               coordinates=self.coordinates, fixed=self.posture,
                               tolerance_m=IK_TOLERANCE_M, restarts=DLS_RESTARTS)
            row = base.copy()
            row[cols] = sol.joint_angles_rad
            q[i, 0] = row
            ok[i, 0] = sol.status is IKStatus.REACHED
            miss[i] = 0.0 if ok[i, 0] else sol.miss_m
        return q, ok, np.zeros((n, 1), dtype=np.int8), miss

    def _independent(self, qpos: np.ndarray) -> np.ndarray:
        return np.array([qpos[self.model.coordinate(c).qpos_index]
                         for c in self.model.coordinate_names])

    def forward(self, postures: np.ndarray) -> np.ndarray:
        """(N, 3) the site in the grid's frame at (N, Z) postures over ``coordinate_names``."""
        names = self.model.coordinate_names
        out = []
        for row in np.atleast_2d(postures):
            d = self._data
            d.qpos[:] = self.model.qpos(dict(zip(names, row)))
            mujoco.mj_kinematics(self.model.mj_model, d)
            out.append(self.to_grid(d.site_xpos[self.site_id]))
        return np.array(out)

    def joint_points(self, moved_values: Any) -> np.ndarray:
        """(P, 2) grid (x, z) of the moved joints' anchors and the site at the moved
        coordinates' values (the others held): the arm a map draws."""
        z = np.asarray(moved_values, dtype=float)
        d = self._kinematics(z)
        m = self.model.mj_model
        anchors = [d.xanchor[m.joint(self.model.coordinate(c).name).id] for c in self.coordinates]
        points = self.to_grid(np.array(anchors + [d.site_xpos[self.site_id]]))
        keep = [0] + [i for i in range(1, len(points))
                      if np.linalg.norm(points[i] - points[i - 1]) > 1e-6]
        return points[keep][:, [0, 2]]


def _site_moving_coordinates(model: Any, site: str) -> tuple[str, ...]:
    """Every independent, unlocked coordinate that moves the site's body."""
    body = int(model.mj_model.site_bodyid[model.site_id(site)])
    moving = set(model.coordinates_moving_body(body))
    return tuple(c for c in model.coordinate_names if c in moving and c not in model.locked)
