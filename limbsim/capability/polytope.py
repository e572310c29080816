"""Force polytopes: every end-site force the muscles can hold in a posture, as vertices and facets.

Definition, with the signs of :mod:`limbsim.statics.mechanics`
------------------------------------------------------
A hand that pushes on its surroundings with the force ``f`` (3,) [N, world frame] feels the load
``-f``. That load does the torque ``Jb (-f)`` on the J balanced joints, ``Jb`` (J, 3) being their
rows of ``J_site^T`` (``Jb[:, i]`` is the ``Statics.load_torque_Nm`` of a 1 N ``PointLoad`` at
the site along world axis ``i``), so the muscles must supply ``b + Jb f``, ``b`` (J,) being what
they supply without the hand force (``Statics.required_torque_Nm``: gravity, the fixed loads,
passive and other torques). The force polytope of the posture is

    P = { f in R^3 :  A F = b + Jb f  for some F with  lower <= F <= upper },

``A`` (J, K) the moment arms ``R = -dL/dq`` [m] and ``lower``, ``upper`` (K,) the muscle force
bounds [N]. A limbsim load ``PointLoad(site, w)`` is held iff ``-w`` is in P
(:meth:`ForcePolytope.holds_load`). The largest force along a unit direction ``u``,
``max {s : s u in P}``, is the LP ``max s`` s.t. ``A F = b + s Jb u``, ``lower <= F <= upper``;
for ``u = -w`` it is :func:`limbsim.sharing.max_load_scale` of the load direction ``w``
(``torque_per_unit_load = -Jb w``) when the posture holds without a load.

The subspace rule
-----------------
A force in the null space of ``Jb`` loads no balanced joint, so the muscles hold it whatever its
size: P is unbounded along those directions (``unresisted_directions``; for an arm whose joints
all hinge about one axis, that axis). P is then reported in the subspace the joints resist, the
row space of ``Jb`` (``resisted_directions``): P = (a bounded polytope in that subspace) +
span(unresisted), the vertices are 3-vectors in the subspace and the facet normals lie in it.
``dimension`` is that subspace's dimension and ``volume`` is in N^dimension (an area for 2).
Rank is decided with :data:`RANK_RTOL`. ``directions`` restricts the question to a subspace of
forces (e.g. a sagittal plane ``[(1, 0, 0), (0, 0, 1)]``): P is then sliced by it and the rule
applies inside it.

How it is computed
------------------
P is the preimage under ``f -> b + Jb f`` of the torque zonotope ``Z = {A F : box}`` of
:mod:`limbsim.sharing.largest_load`, first reduced to the n torque dimensions its generators span (a
torque combination no muscle moves must be met exactly: a flat or empty set otherwise). For
n <= 3, Z's facets are known in closed form (:mod:`limbsim.capability.zonotope`: normals ``d``
orthogonal to n - 1 of its generators, support ``h(d) = sum_k max(lower_k a_k.d, upper_k a_k.d)``,
the maths of the largest load), so P is the intersection of the half-spaces
``(Jb^T d).f <= h(d) - d.b``, written down without a solver. Then

- where the site force reaches every torque the muscles span (r = n: 3 joints and a spatial
  arm, or 2 joints, ...), P is an affine image of Z: its facets, vertices, volume
  (``vol Z / |det|``) and Chebyshev ball (at Z's centre of symmetry) are all closed form;
- where it reaches fewer (r < n: a planar arm's three joints, or a plane of forces), P is a
  slice of Z: one LP finds its Chebyshev centre, and Qhull's half-space intersection about it
  gives the vertices and tells which half-spaces are facets.

For n > 3, Z has C(K, n - 1) facet pairs, too many to write down: P is built by the exact
iterative hull of LP support points of :mod:`limbsim.capability.lp_hull` (the facets are
accepted within :data:`limbsim.capability.lp_hull.HULL_RTOL`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

import numpy as np
import scipy.optimize
import scipy.spatial

from limbsim.arrays import frozen_float_array
import limbsim.capability.lp_hull as lp_hull
import limbsim.capability.zonotope as zonotope

__all__ = ["CapabilityStatus", "ForcePolytope", "force_polytope", "CONTAINS_RTOL", "MERGE_RTOL",
           "RANK_RTOL"]

RANK_RTOL = 1e-9
"""Singular values of ``Jb`` (and of the muscles' torque generators) below this fraction of the
largest count as zero. A force whose torque is 1e-9 of the strongest direction's would need
1e9 times the force to load the muscles as much: it is unresisted for any physiological
question, and the polytope's length along it would otherwise be a round-off artefact."""

MERGE_RTOL = 1e-9
"""Vertices closer than this times the polytope's size (its largest facet distance from the
origin, or from the Chebyshev centre) are one vertex (Qhull can report a vertex where more than
``dimension`` facets meet more than once)."""

CONTAINS_RTOL = 1e-9
"""Default tolerance of :meth:`ForcePolytope.contains`, relative to the polytope's size: a force
on a facet, computed in floating point, is inside."""


_PARALLEL_RTOL = 1e-12  # a direction with |n.u| below this is parallel to facet n


class CapabilityStatus(enum.Enum):
    """What the set of holdable forces is."""

    OK = "ok"
    """A polytope with an interior in the resisted subspace (volume > 0)."""
    EMPTY = "empty"
    """No force at the site lets the muscles hold the posture."""
    FLAT = "flat"
    """Holdable forces exist, but they span less than the resisted subspace (volume 0): e.g. a
    balanced joint that no muscle moves. ``contains`` and ``largest_force_N`` answer by LP."""


@dataclasses.dataclass(frozen=True, eq=False)
class ForcePolytope:
    """The forces an end site can exert in one posture (see the module docstring for ``P``).

    ``P = {f : facet_normals @ f <= facet_offsets_N}`` (+ any force along
    ``unresisted_directions``, which the normals are orthogonal to). Arrays are read-only.

    Attributes:
        status: :class:`CapabilityStatus`; ``success`` is ``status is OK``.
        message: one sentence on what was found (the empty or flat case's reason).
        dimension: dimension r of the resisted subspace (0 to 3).
        vertices_N: (V, 3) vertices [N, world frame], in the resisted subspace; (0, 3) unless OK.
        facet_normals: (F, 3) outward unit normals (in the resisted subspace).
        facet_offsets_N: (F,) offsets [N]: the signed distance of each facet from the origin.
        volume: volume of the polytope in the resisted subspace [N^dimension]
            (``volume_unit``); 0 when EMPTY or FLAT, NaN for dimension 0.
        isotropic_force_N: radius of the largest ball centred at the origin inside P [N]: the
            largest force the site can exert in every direction (``min facet_offsets_N``); NaN
            when the origin is not in P (the posture needs a site force to be held); ``inf``
            for dimension 0.
        weakest_direction: (3,) unit normal of the facet nearest the origin: the direction in
            which the site can push least (``isotropic_force_N`` along it reaches the facet);
            NaN where ``isotropic_force_N`` is not finite.
        chebyshev_centre_N: (3,) centre of the largest ball inside P [N] (in the resisted
            subspace); NaN when EMPTY.
        chebyshev_radius_N: its radius [N]; 0 when FLAT, NaN when EMPTY.
        resisted_directions: (r, 3) orthonormal basis of the forces the balanced joints resist.
        unresisted_directions: (U, 3) orthonormal basis of the forces (within ``directions``)
            they do not resist: P is unbounded along them.
        method: ``"zonotope facets"`` (closed form, <= 3 torque dimensions), ``"LP hull"``
            (more), ``"LP"`` (a flat set, answered by LP) or ``"none"`` (empty, or dimension 0).
        lp_count: the LPs solved (the Chebyshev centre's, and the iterative hull's).
    """

    status: CapabilityStatus
    message: str
    dimension: int
    vertices_N: np.ndarray
    facet_normals: np.ndarray
    facet_offsets_N: np.ndarray
    volume: float
    isotropic_force_N: float
    weakest_direction: np.ndarray
    chebyshev_centre_N: np.ndarray
    chebyshev_radius_N: float
    resisted_directions: np.ndarray
    unresisted_directions: np.ndarray
    method: str
    lp_count: int
    _problem: "_Problem" = dataclasses.field(repr=False)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                object.__setattr__(self, f.name, frozen_float_array(value))

    @property
    def success(self) -> bool:
        """True when P has an interior in the resisted subspace (status OK)."""
        return self.status is CapabilityStatus.OK

    @property
    def volume_unit(self) -> str:
        """The unit of ``volume``: ``"N^3"``, ``"N^2"`` (an area) or ``"N"`` (a length)."""
        return f"N^{self.dimension}" if self.dimension > 1 else "N" if self.dimension == 1 else "1"

    def _size_N(self) -> float:
        o = self.facet_offsets_N
        centre = self.chebyshev_centre_N
        scale = float(np.max(np.abs(o))) if o.size else 0.0
        if np.all(np.isfinite(centre)):
            scale = max(scale, float(np.linalg.norm(centre)), self.chebyshev_radius_N)
        return max(scale, 1.0)

    def largest_force_N(self, direction: Any) -> np.ndarray | float:
        """Largest force ``s`` [N] the site can exert along ``direction``: ``max {s : s u in P}``.

        Args:
            direction: (..., 3) non-zero directions in the world frame (normalised here to
                ``u``); within ``directions`` if those were given.

        Returns:
            (...) ``s`` [N] (a float for one direction); ``inf`` along an unresisted direction
            (or where no facet bounds the ray); NaN where the line ``s u`` misses P (EMPTY, or a
            posture that needs a site force against ``u``). Equal to the LP ``max s`` s.t.
            ``A F = b + s Jb u``, box (tested to 1e-9 relative).

        Raises:
            ValueError: a zero or non-finite direction, or one outside ``directions``.
        """
        u = self._checked_vectors(direction, "direction", unit=True)
        if self.status is CapabilityStatus.EMPTY:
            out = np.full(u.shape[:-1], math.nan)
        elif self.status is CapabilityStatus.FLAT or self.dimension == 0:
            out = np.reshape([self._problem.largest_force(v) for v in u.reshape(-1, 3)],
                             u.shape[:-1])
        else:
            along = u @ self.facet_normals.T  # (..., F)
            o = self.facet_offsets_N
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = o / along
            rises, falls = along > _PARALLEL_RTOL, along < -_PARALLEL_RTOL
            upper = np.min(np.where(rises, ratio, math.inf), axis=-1)
            lower = np.max(np.where(falls, ratio, -math.inf), axis=-1)
            tol = CONTAINS_RTOL * self._size_N()
            misses = np.any(~rises & ~falls & (o < -tol), axis=-1) | (lower > upper + tol)
            out = np.where(misses, math.nan, upper)
        return float(out) if out.ndim == 0 else out

    def contains(self, force_N: Any, tol_N: float | None = None) -> np.ndarray | bool:
        """Whether the site can exert ``force_N`` (..., 3) [N, world frame]: ``f`` in P.

        Args:
            force_N: (..., 3) forces, within ``directions`` if those were given.
            tol_N: how far outside a facet still counts as inside [N]; default
                :data:`CONTAINS_RTOL` times the polytope's size.

        Returns:
            (...) bools (a bool for one force).
        """
        f = self._checked_vectors(force_N, "force_N", unit=False)
        tol = CONTAINS_RTOL * self._size_N() if tol_N is None else float(tol_N)
        if not (math.isfinite(tol) and tol >= 0):
            raise ValueError(f"tol_N must be a finite tolerance >= 0 N; got {tol_N!r}.")
        if self.status is CapabilityStatus.EMPTY:
            out = np.zeros(f.shape[:-1], dtype=bool)
        elif self.status is CapabilityStatus.FLAT or self.dimension == 0:
            out = np.reshape([self._problem.holds(v) for v in f.reshape(-1, 3)], f.shape[:-1])
        else:
            out = np.max(f @ self.facet_normals.T - self.facet_offsets_N, axis=-1) <= tol
        return bool(out) if out.ndim == 0 else out

    def holds_load(self, load_N: Any, tol_N: float | None = None) -> np.ndarray | bool:
        """Whether the muscles hold the load ``load_N`` (..., 3) applied *to* the site (limbsim's
        ``PointLoad`` sign: ``(0, 0, -30)`` is a 30 N weight): ``contains(-load_N)``."""
        return self.contains(-np.asarray(load_N, dtype=float), tol_N)

    def _checked_vectors(self, value: Any, name: str, *, unit: bool) -> np.ndarray:
        try:
            v = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} {value!r} is not numbers (..., 3) in the world frame.") from None
        if v.ndim == 0 or v.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3) (x, y, z in the world frame); got "
                             f"shape {v.shape}.")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} has a non-finite entry: {v.tolist()}.")
        norm = np.linalg.norm(v, axis=-1, keepdims=True)
        if unit:
            if np.any(norm == 0):
                raise ValueError(f"{name} has a zero vector; give a non-zero direction.")
            v = v / norm
        basis = self._problem.subspace
        outside = np.linalg.norm(v - (v @ basis.T) @ basis, axis=-1)
        if np.any(outside > 1e-9 * np.maximum(norm[..., 0], 1.0)):
            raise ValueError(f"{name} {v.reshape(-1, 3)[np.argmax(outside.reshape(-1))].tolist()} "
                             f"leaves the subspace of forces this polytope was computed in "
                             f"(directions {basis.tolist()}); compute it with directions=None "
                             f"for every force.")
        return v


@dataclasses.dataclass(frozen=True, eq=False)
class _Problem:
    """The validated data, for the LP answers of a flat polytope (and for the record)."""

    moment_arms_m: np.ndarray
    lower_N: np.ndarray
    upper_N: np.ndarray
    required_torque_Nm: np.ndarray
    jacobian_m: np.ndarray
    subspace: np.ndarray  # (s, 3) orthonormal rows: the forces considered

    def _lp(self, cost_extra: np.ndarray, extra_torque: np.ndarray, bounds_extra):
        """``min cost_extra.x`` over (F, x) with ``A F - extra_torque x = b``, F in the box."""
        a, lo, up = self.moment_arms_m, self.lower_N, self.upper_N
        unit = np.maximum(np.maximum(np.abs(lo), np.abs(up)), 1.0)  # F / unit: coefficients ~10
        k = len(lo)
        a_eq = np.hstack([a * unit, -extra_torque])
        cost = np.concatenate([np.zeros(k), cost_extra])
        bounds = [(l_ / u_, h_ / u_) for l_, h_, u_ in zip(lo, up, unit)] + bounds_extra
        return scipy.optimize.linprog(cost, A_eq=a_eq, b_eq=self.required_torque_Nm,
                                      bounds=bounds, method="highs")

    def largest_force(self, u: np.ndarray) -> float:
        lp = self._lp(np.array([-1.0]), (self.jacobian_m @ u)[:, None], [(None, None)])
        if lp.status == 3:
            return math.inf
        return float(lp.x[-1]) if lp.status == 0 else math.nan

    def holds(self, f: np.ndarray) -> bool:
        target = self.required_torque_Nm + self.jacobian_m @ f
        lp = scipy.optimize.linprog(
            np.zeros(len(self.lower_N)), A_eq=self.moment_arms_m, b_eq=target,
            bounds=list(zip(self.lower_N, self.upper_N)), method="highs")
        return lp.status == 0


def _checked(value: Any, name: str, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers ({what}); got {value!r}.") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape} ({what}); got shape {a.shape}.")
    if not np.all(np.isfinite(a)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
        raise ValueError(f"{name} has a non-finite entry at {bad}: {a[bad]!r}; give finite "
                         f"numbers ({what}).")
    return a


def _subspace(directions: Any) -> np.ndarray:
    """(s, 3) orthonormal rows spanning ``directions`` (all of R^3 for None)."""
    if directions is None:
        return np.eye(3)
    d = np.array(directions, dtype=float)
    if d.ndim == 1:
        d = d[None]
    if d.ndim != 2 or d.shape[1] != 3 or not 1 <= d.shape[0] <= 3 or not np.all(np.isfinite(d)):
        raise ValueError(f"directions must be 1 to 3 finite world-frame vectors (s, 3) spanning "
                         f"the forces to consider; got {np.asarray(directions).tolist()}.")
    _, sv, vt = np.linalg.svd(d)
    if sv[-1] <= 1e-9 * sv[0]:
        raise ValueError(f"directions {d.tolist()} are linearly dependent; give independent "
                         f"vectors (e.g. [(1, 0, 0), (0, 0, 1)] for the x-z plane).")
    return vt[:len(d)]


def force_polytope(moment_arms_m: Any, lower_N: Any, upper_N: Any, required_torque_Nm: Any,
                   jacobian_m: Any, *, directions: Any = None) -> ForcePolytope:
    """The polytope of forces the end site can exert in one posture (module docstring: ``P``).

    Args:
        moment_arms_m: (J, K) moment arms ``A = R = -dL/dq`` of the balanced joints [m].
        lower_N, upper_N: (K,) muscle force bounds [N], ``lower <= upper``.
        required_torque_Nm: (J,) ``b``, the torque the muscles must supply without the site
            force [N·m] (``Statics.required_torque_Nm`` of the balanced rows: gravity and fixed
            loads enter here).
        jacobian_m: (J, 3) ``Jb``, the balanced rows of ``J_site^T`` [N·m per N]: column i is
            the torque a 1 N load along world axis i at the site does (``Statics.load_torque_Nm``
            of ``PointLoad(site, e_i)``).
        directions: optional (s, 3) world-frame vectors spanning the forces to consider (a
            plane, a line); default every force.

    Returns:
        The :class:`ForcePolytope`. An empty or flat set is a result (its ``status`` and
        ``message``), not an exception.

    Raises:
        ValueError: wrong shapes, non-finite entries, ``lower > upper``, dependent directions.
    """
    a = np.array(moment_arms_m, dtype=float)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"moment_arms_m must have shape (J, K): J balanced joints, K muscles "
                         f"[m]; got shape {a.shape}.")
    j, k = a.shape
    a = _checked(a, "moment_arms_m", (j, k), "J x K moment arms, m")
    lower = _checked(lower_N, "lower_N", (k,), "one lower force bound per muscle, N")
    upper = _checked(upper_N, "upper_N", (k,), "one upper force bound per muscle, N")
    b = _checked(required_torque_Nm, "required_torque_Nm", (j,), "one torque per joint, N·m")
    jac = _checked(jacobian_m, "jacobian_m", (j, 3), "J x 3 rows of J_site^T, N·m per N")
    if np.any(lower > upper):
        m = int(np.flatnonzero(lower > upper)[0])
        raise ValueError(f"lower_N must not exceed upper_N; muscle #{m} has {lower[m]} > "
                         f"{upper[m]} N.")
    subspace = _subspace(directions)
    problem = _Problem(a, lower, upper, b, jac @ subspace.T @ subspace, subspace)

    # The resisted subspace: the row space of Jb within the forces considered.
    _, sv, vt = np.linalg.svd(jac @ subspace.T)
    r = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    resisted, unresisted = vt[:r] @ subspace, vt[r:] @ subspace
    g = jac @ resisted.T  # (J, r): torque per newton along each resisted direction

    # The zonotope Z = A lower + {W t : 0 <= t <= 1}; reduce to the torques its generators span.
    width = upper - lower
    gens = a * width
    tau_scale = max(float(np.max(np.sum(np.abs(a) * np.maximum(np.abs(lower), np.abs(upper)),
                                        axis=1))), float(np.max(np.abs(b))), 1e-300)
    u_full, s_gen, _ = np.linalg.svd(gens)
    ra = int(np.sum(s_gen > RANK_RTOL * s_gen[0])) if s_gen.size and s_gen[0] > 0 else 0
    u1, u2 = u_full[:, :ra], u_full[:, ra:]
    gap = u2.T @ (b - a @ lower)  # Z lies in  A lower + span(u1): the rest must be met exactly
    tilt = u2.T @ g
    g_scale = float(sv[0]) if sv.size else 0.0
    common = dict(resisted=resisted, unresisted=unresisted, problem=problem)
    if np.any(np.abs(tilt) > RANK_RTOL * max(g_scale, 1e-300)) or r == 0:
        # The site force moves a torque the muscles cannot: the holdable forces are flat.
        return _degenerate(r, **common)
    if np.any(np.abs(gap) > RANK_RTOL * tau_scale):
        return _empty(r, "the balanced joints need a torque combination that no muscle and no "
                         "force at the site can supply", 0, **common)
    a_r, b_r, g_r = u1.T @ a, u1.T @ b, u1.T @ g
    if ra <= 3:
        gen = (width > 0) & np.any(a_r != 0.0, axis=0)
        d = zonotope.facet_normals(a_r[:, gen])
        normals, offsets = d @ g_r, zonotope.support(d, a_r, lower, upper) - d @ b_r
        norm = np.linalg.norm(normals, axis=1)
        if r == ra:  # Z's image: everything in closed form
            return _zonotope_image(a_r, lower, upper, b_r, g_r, d, normals / norm[:, None],
                                   offsets / norm, **common)
        flat = norm <= RANK_RTOL * max(float(np.max(norm)), 1e-300)
        if np.any(offsets[flat] < -RANK_RTOL * tau_scale):
            return _empty(r, "the site force cannot help the joints it does not load, and they "
                             "cannot be held", 0, **common)
        normals, offsets = normals[~flat] / norm[~flat, None], offsets[~flat] / norm[~flat]
        return _from_halfspaces(normals, offsets, r, "zonotope facets", **common)
    return _lp_hull(r, **common)


def _zonotope_image(a_r, lower, upper, b_r, g_r, d, normals, offsets, *, resisted, unresisted,
                    problem) -> ForcePolytope:
    """P when the site force reaches every torque the muscles span (``g_r`` square, invertible):
    ``P = g_r^-1 (Z - b)``, an affine image of the zonotope. Its facets are Z's, its vertices
    Z's, its volume Z's over ``|det g_r|``, and its Chebyshev centre Z's centre of symmetry
    (a centrally symmetric body's largest ball can be centred there): no solver."""
    r = len(b_r)
    gen = (upper > lower) & np.any(a_r != 0.0, axis=0)
    z = zonotope.vertices(a_r, lower, upper, d)
    g_inv = np.linalg.inv(g_r)
    verts = (z - b_r) @ g_inv.T
    centre = g_inv @ (a_r @ ((lower + upper) / 2) - b_r)
    radius = float(np.min(offsets - normals @ centre))
    size = max(float(np.max(np.abs(offsets))), float(np.linalg.norm(centre)), 1e-300)
    verts = _merged(verts, MERGE_RTOL * size)
    volume = zonotope.volume(a_r[:, gen], lower[gen], upper[gen]) / abs(np.linalg.det(g_r))
    return _result(CapabilityStatus.OK, f"a {r}-dimensional polytope of {len(verts)} vertices "
                   f"and {len(offsets)} facets", r, verts @ resisted, normals @ resisted,
                   offsets, volume, centre @ resisted, radius, "zonotope facets", 0,
                   resisted=resisted, unresisted=unresisted, problem=problem)


def _chebyshev(normals: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the largest ball in ``{x : normals x <= offsets}`` (unit normals);
    a negative radius when the set is empty."""
    return lp_hull.chebyshev_ball(normals, offsets)


def _from_halfspaces(normals, offsets, r, method, *, resisted, unresisted, problem,
                     lp_count=0) -> ForcePolytope:
    """The polytope ``{g : normals g <= offsets}`` in resisted coordinates (bounded, r >= 1)."""
    centre, radius = _chebyshev(normals, offsets)
    lp_count += 1
    size = max(float(np.max(np.abs(offsets))), float(np.linalg.norm(centre)), 1e-300)
    common = dict(resisted=resisted, unresisted=unresisted, problem=problem)
    if radius < -MERGE_RTOL * size:
        return _empty(r, "no force at the site lets the muscles hold the posture", lp_count,
                      **common)
    if radius <= MERGE_RTOL * size:
        return _degenerate(r, lp_count=lp_count, **common)
    if r == 1:
        n = normals[:, 0]
        hi, lo = np.min(offsets[n > 0]), -np.min(offsets[n < 0])
        verts = np.array([[lo], [hi]])
        facet_n, facet_o = np.array([[1.0], [-1.0]]), np.array([hi, -lo])
        volume = hi - lo
    else:
        hs = scipy.spatial.HalfspaceIntersection(np.c_[normals, -offsets], centre)
        verts = _merged(hs.intersections, MERGE_RTOL * size)
        hull = scipy.spatial.ConvexHull(verts)
        verts = verts[np.sort(hull.vertices)]
        # the half-spaces some vertex lies on: the facets (scipy's dual_vertices fails on
        # non-simplicial dual facets, which a vertex where more than r facets meet makes)
        facets = np.unique(np.concatenate([np.asarray(f, dtype=int) for f in hs.dual_facets]))
        facet_n, facet_o = normals[facets], offsets[facets]
        volume = float(hull.volume)
    return _result(CapabilityStatus.OK, f"a {r}-dimensional polytope of {len(verts)} vertices "
                   f"and {len(facet_o)} facets", r, verts @ resisted, facet_n @ resisted, facet_o,
                   volume, centre @ resisted, radius, method, lp_count, **common)


def _merged(points: np.ndarray, tol: float) -> np.ndarray:
    """``points`` with each cluster closer than ``tol`` replaced by its first member."""
    tree = scipy.spatial.cKDTree(points)
    pairs = tree.query_pairs(tol, output_type="ndarray")
    keep = np.ones(len(points), dtype=bool)
    keep[pairs[:, 1]] = False  # pairs are (i < j): drop the later of each
    return points[keep]


def _result(status, message, r, vertices, facet_normals, facet_offsets, volume, centre, radius,
            method, lp_count, *, resisted, unresisted, problem) -> ForcePolytope:
    if facet_offsets.size and status is CapabilityStatus.OK:
        nearest = int(np.argmin(facet_offsets))
        iso = float(facet_offsets[nearest])
        if iso >= 0:
            weakest = facet_normals[nearest]
        else:
            iso, weakest = math.nan, np.full(3, math.nan)
    else:
        iso, weakest = math.nan, np.full(3, math.nan)
    return ForcePolytope(status=status, message=message, dimension=r, vertices_N=vertices,
                         facet_normals=facet_normals, facet_offsets_N=facet_offsets,
                         volume=volume, isotropic_force_N=iso, weakest_direction=weakest,
                         chebyshev_centre_N=centre, chebyshev_radius_N=radius,
                         resisted_directions=resisted, unresisted_directions=unresisted,
                         method=method, lp_count=lp_count, _problem=problem)


def _empty(r, why, lp_count, *, resisted, unresisted, problem) -> ForcePolytope:
    nan3 = np.full(3, math.nan)
    return _result(CapabilityStatus.EMPTY, f"Empty: {why}; relax the bounds or change the "
                   f"posture or the fixed loads.", r, np.zeros((0, 3)), np.zeros((0, 3)),
                   np.zeros(0), 0.0, nan3, math.nan, "none", lp_count, resisted=resisted,
                   unresisted=unresisted, problem=problem)


def _degenerate(r, *, resisted, unresisted, problem, lp_count=0) -> ForcePolytope:
    """Dimension 0 (every force holds, or none), or a flat set of holdable forces (by LP)."""
    holds_zero = problem.holds(np.zeros(3))
    lp_count += 1
    common = dict(resisted=resisted, unresisted=unresisted, problem=problem)
    if r == 0:
        if not holds_zero:
            return _empty(0, "no force at the site loads the balanced joints, and they cannot "
                             "be held alone", lp_count, **common)
        res = _result(CapabilityStatus.OK, "No force at the site loads the balanced joints: "
                      "every force is held (dimension 0).", 0, np.zeros((1, 3)),
                      np.zeros((0, 3)), np.zeros(0), math.nan, np.zeros(3), math.inf, "none",
                      lp_count, **common)
        object.__setattr__(res, "isotropic_force_N", math.inf)
        return res
    # A point of the flat set, if any: the LP  min 0  over (F, g)  with  A F - G g = b.
    g = problem.jacobian_m @ resisted.T
    lp = problem._lp(np.zeros(r), g, [(None, None)] * r)
    lp_count += 1
    if lp.status != 0:
        return _empty(r, "no force at the site lets the muscles hold the posture", lp_count,
                      **common)
    point = lp.x[-r:] @ resisted
    res = _result(CapabilityStatus.FLAT, "Flat: the holdable forces span less than the "
                  f"{r}-dimensional subspace the joints resist (a torque combination no muscle "
                  "moves); contains() and largest_force_N() answer by LP.", r, np.zeros((0, 3)),
                  np.zeros((0, 3)), np.zeros(0), 0.0, point, 0.0, "LP", lp_count, **common)
    if holds_zero:
        object.__setattr__(res, "isotropic_force_N", 0.0)
    return res


def _lp_hull(r, *, resisted, unresisted, problem) -> ForcePolytope:
    """The polytope by the exact iterative hull of LP supports (more than 3 torque dimensions)."""
    g = problem.jacobian_m @ resisted.T
    hull = lp_hull.iterative_hull(problem.moment_arms_m, problem.lower_N, problem.upper_N,
                                  problem.required_torque_Nm, g)
    common = dict(resisted=resisted, unresisted=unresisted, problem=problem)
    if hull.status == "empty":
        return _empty(r, "no force at the site lets the muscles hold the posture",
                      hull.lp_count, **common)
    if hull.status == "flat":
        return _degenerate(r, lp_count=hull.lp_count, **common)
    centre, radius = _chebyshev(hull.normals, hull.offsets)
    return _result(CapabilityStatus.OK, f"a {r}-dimensional polytope of {len(hull.vertices)} "
                   f"vertices and {len(hull.offsets)} facets", r, hull.vertices @ resisted,
                   hull.normals @ resisted, hull.offsets, hull.volume, centre @ resisted, radius,
                   "LP hull", hull.lp_count + 1, **common)
