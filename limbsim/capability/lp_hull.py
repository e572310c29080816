"""A force polytope of any number of balanced joints, by an exact iterative hull of LP supports.

For more than 3 torque dimensions the zonotope has C(K, J-1) facet pairs, too many to write
down; the polytope ``P = {g : A F = b + G g, lower <= F <= upper}`` (g: coordinates in the
resisted subspace, r <= 3) is then built from its support points: the LP ``max c.g`` over
(F, g) gives the point of P furthest along c. Start from the points along +-axes and
+-(1, .., 1); for each facet of their hull, the LP along its outward normal either lands on the
facet (within ``HULL_RTOL`` of the polytope's size: the facet is P's) or beyond it (a new point:
add it and rebuild the hull). When every facet is P's, the hull is P, exactly up to round-off.
This is the iterative convex-hull method of Skuric et al. (pycapacity) run to closure.

The LPs of one round (one per new facet) are solved together by a batched bounded primal
simplex (:class:`_Simplex`, NumPy over the batch), each started from the basis of a vertex of
its facet: the basis of a vertex of ``P`` (m - r muscles between their bounds, the rest at one)
gives the LP's dual, so the bound

    h_P(c) <= c.g_v + sum_k max(p_k (upper_k - F_k), p_k (lower_k - F_k))

(``p`` the reduced costs of the muscles at the vertex ``v``, weak duality) decides most facets
with no pivot: a facet of ``P`` whose vertices are known is certified by the basis of any of them.
The others pivot to their optimum (a vertex of P beyond the facet). HiGHS (``highspy``, which
cvxpy brings) solves the first LPs, those still pivoting after ``MAX_PIVOTS`` (far from their
start, or cycling at a degenerate vertex), the last few of a batch (``HIGHS_TAIL``) and any that
meets a singular basis. The vertices are basic solutions recomputed from their bases, exact to
round-off. Qhull adds each round's points to its hull incrementally.
"""

from __future__ import annotations

import dataclasses

import highspy
import numpy as np
import scipy.sparse
import scipy.spatial

__all__ = ["HULL_RTOL", "Hull", "chebyshev_ball", "iterative_hull"]

HULL_RTOL = 1e-9
"""A facet is accepted when the dual bound on P's support along its normal exceeds its offset by
at most this times the polytope's size (its largest support point's distance from the origin,
>= 1 N)."""

MAX_LPS = 20_000
"""The hull stops with an error past this many support LPs (a closed hull of a 63-muscle,
7-coordinate arm takes ~1200)."""

MAX_PIVOTS = 8
"""A support LP still not optimal after this many simplex pivots (cycling at a degenerate vertex)
is solved by HiGHS instead."""

HIGHS_TAIL = 4
"""When this few LPs of a batch are left pivoting, HiGHS solves them (one batched pivot costs
about as much as two HiGHS LPs)."""

_RANK_RTOL = 1e-9  # singular values of the scaled moment arms below this fraction are zero
_MERGE_RTOL = 1e-9  # support points closer than this times the size are one point
_OPTIMAL_RTOL = 1e-13  # a reduced-cost gain below this times the size is round-off: optimal
_PIVOT_ATOL = 1e-11  # basic-variable rates below this (scaled forces, ~1) do not limit a step
_NORMAL_DECIMALS = 9  # coplanar triangles of one facet (normals equal to 9 decimals): one LP


class _Reduced:
    """The LP data reduced to what moves: muscles with a range and a moment arm (forces scaled by
    ``max(|bounds|, 1 N)``, coefficients of order 10) and the m torque rows they span."""

    def __init__(self, a, lower, upper, b, g) -> None:
        gen = (upper > lower) & np.any(a != 0.0, axis=0)
        unit = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)[gen]
        rhs = b - a[:, ~gen] @ lower[~gen]  # muscles fixed at a bound, or moving no joint
        scaled = a[:, gen] * unit
        u, s, _ = np.linalg.svd(scaled, full_matrices=False)
        m = int(np.sum(s > _RANK_RTOL * s[0]))
        rows = u[:, :m].T  # polytope.py checked that b and G lie in these rows' span
        self.a, self.g, self.b = rows @ scaled, rows @ g, rows @ rhs  # (m, K), (m, r), (m,)
        self.lower, self.upper = lower[gen] / unit, upper[gen] / unit
        self.m, self.k, self.r = m, int(np.sum(gen)), g.shape[1]
        self.q = m - self.r  # basic muscles at a vertex: the g's are always basic


class _HighsLP:
    """``max c.g`` over ``{(x, g) : a x - G g = b, lower <= x <= upper}``, one HiGHS model
    re-solved with new costs (its simplex starts from the previous basis)."""

    def __init__(self, red: _Reduced) -> None:
        k, r = red.k, red.r
        matrix = scipy.sparse.csc_matrix(np.hstack([red.a, -red.g]))
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = k + r, red.m
        lp.col_cost_ = np.zeros(k + r)
        inf = highspy.kHighsInf
        lp.col_lower_ = np.r_[red.lower, np.full(r, -inf)]
        lp.col_upper_ = np.r_[red.upper, np.full(r, inf)]
        lp.row_lower_ = lp.row_upper_ = red.b
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = matrix.indptr
        lp.a_matrix_.index_ = matrix.indices
        lp.a_matrix_.value_ = matrix.data
        self._highs = highspy.Highs()
        self._highs.setOptionValue("output_flag", False)
        self._highs.passModel(lp)
        self._cols = np.arange(k, k + r, dtype=np.int32)
        self._red = red

    def __call__(self, c: np.ndarray):
        """(g (r,), x (K,), basis (q,) or None) at the optimum along ``c``; None when P is
        empty. The basis is None when HiGHS's is not one of q muscles and the r g's."""
        red, h = self._red, self._highs
        h.changeColsCost(red.r, self._cols, -np.asarray(c, dtype=float))
        h.run()
        status = h.getModelStatus()
        if status == highspy.HighsModelStatus.kInfeasible:
            return None
        if status != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError(f"The support LP of the force polytope ended with HiGHS status "
                               f"{h.modelStatusToString(status)}; please report the posture's "
                               f"matrices.")
        value = np.array(h.getSolution().col_value)
        basic = np.array([s == highspy.HighsBasisStatus.kBasic
                          for s in h.getBasis().col_status])
        basis = np.flatnonzero(basic[:red.k])
        ok = basis.size == red.q and bool(np.all(basic[red.k:]))
        return value[red.k:], value[:red.k], basis if ok else None


class _Simplex:
    """A batch of LPs ``max n_i.g`` over P, by the bounded primal simplex from given bases.

    A basis is q muscle indices; with the r g's it makes the m x m matrix ``[a_S, -G]``. Every
    pivot recomputes the basic values from the non-basic ones (no drift)."""

    def __init__(self, red: _Reduced) -> None:
        self.red = red

    def basic_solution(self, basis: np.ndarray, x: np.ndarray):
        """(inverses (N, m, m) of the basis matrices, x (N, K) with the basic muscles
        recomputed from the non-basic ones, g (N, r))."""
        red = self.red
        n = len(basis)
        mats = np.empty((n, red.m, red.m))
        mats[:, :, :red.q] = red.a.T[basis].transpose(0, 2, 1)
        mats[:, :, red.q:] = -red.g
        inv = np.linalg.inv(mats)
        nonbasic = x.copy()
        rows = np.arange(n)[:, None]
        nonbasic[rows, basis] = 0.0
        z = np.einsum("nij,nj->ni", inv, red.b - nonbasic @ red.a.T)
        x = nonbasic
        x[rows, basis] = z[:, :red.q]
        return inv, x, z[:, red.q:]

    def solve(self, n, offsets, basis, x, accept_tol, size):
        """Run the batch (n (N, r), the facets' offsets (N,), start bases (N, q), x (N, K)).

        Returns (status (N,): 0 certified within ``accept_tol`` of its offset, 1 optimal beyond
        it, 2 failed (cycling or a singular basis: for HiGHS); g (N, r); x; basis)."""
        red = self.red
        count = len(n)
        status = np.full(count, 2)
        g_out = np.zeros((count, red.r))
        basis, x = basis.copy(), x.copy()
        opt_tol = _OPTIMAL_RTOL * size
        active = np.arange(count)
        for pivot in range(MAX_PIVOTS + 1):
            if active.size == 0:
                break
            s_a, na = basis[active], n[active]
            try:
                inv, xa, ga = self.basic_solution(s_a, x[active])
            except np.linalg.LinAlgError:
                break  # a singular basis somewhere in the batch: HiGHS solves the rest
            rows = np.arange(len(active))
            y = np.einsum("nji,nj->ni", inv[:, red.q:], na)  # B^T y = (0, .., 0, n)
            p = -(y @ red.a)  # d(n.g)/dx_k along the basis' solution
            p[rows[:, None], s_a] = 0.0
            gain = np.maximum(np.where(p > 0, p * (red.upper - xa), p * (red.lower - xa)), 0.0)
            value = np.einsum("ij,ij->i", na, ga)
            bound = value + gain.sum(axis=1)  # weak duality: h_P(n) <= bound
            certified = bound - offsets[active] <= accept_tol
            optimal = gain.max(axis=1) <= opt_tol
            done = certified | optimal
            idx = active[done]
            status[idx] = np.where(certified[done], 0, 1)
            g_out[idx], x[idx] = ga[done], xa[done]
            x[active] = xa
            if pivot == MAX_PIVOTS or active.size - int(np.sum(done)) <= HIGHS_TAIL:
                break  # the few left: HiGHS (~0.1 ms each) is cheaper than more batched pivots
            keep = ~done
            active, rows = active[keep], np.arange(int(np.sum(keep)))
            if active.size == 0:
                break
            p, gain, inv, s_a, xa = p[keep], gain[keep], inv[keep], s_a[keep], xa[keep]
            enter = np.argmax(np.where(gain > opt_tol, np.abs(p), -1.0), axis=1)  # Dantzig
            sign = np.sign(p[rows, enter])
            rate = -np.einsum("nij,nj->ni", inv, red.a.T[enter] * sign[:, None])
            d_s = rate[:, :red.q]
            x_s = xa[rows[:, None], s_a]
            lo_s, up_s = red.lower[s_a], red.upper[s_a]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(d_s > _PIVOT_ATOL, (up_s - x_s) / d_s,
                                 np.where(d_s < -_PIVOT_ATOL, (lo_s - x_s) / d_s, np.inf))
            ratio = np.maximum(ratio, 0.0)
            leave = np.argmin(ratio, axis=1)
            step = ratio[rows, leave]
            span = red.upper[enter] - red.lower[enter]
            flip = span <= step  # the entering muscle reaches its other bound first
            start = xa[rows, enter]
            xa[rows, enter] = np.where(flip, np.where(sign > 0, red.upper[enter],
                                                      red.lower[enter]),
                                       start + sign * step)
            pivoting = ~flip
            pr, pl = rows[pivoting], leave[pivoting]
            out = s_a[pr, pl]
            xa[pr, out] = np.where(d_s[pr, pl] > 0, red.upper[out], red.lower[out])
            s_a[pr, pl] = enter[pivoting]
            basis[active], x[active] = s_a, xa
        return status, g_out, x, basis


@dataclasses.dataclass(frozen=True)
class Hull:
    """The result of :func:`iterative_hull`: ``status`` "ok", "empty" or "flat"; for "ok" the
    vertices (V, r) (LP support points: basic solutions, exact to round-off, where intersecting
    nearly parallel facet planes would amplify the LP's tolerance), the facets
    ``normals @ g <= offsets`` (unit normals, each through an LP point), its volume
    [N^r], and the support LPs solved (by the batched simplex or HiGHS)."""

    status: str
    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    volume: float
    lp_count: int


class _Hull:
    """Qhull's hull of the points so far, adding each round's points incrementally; rebuilt from
    all of them (Qhull's default options) from the first precision error of the incremental one
    on (its merges of nearly coplanar facets)."""

    def __init__(self, points: np.ndarray) -> None:
        self._points = np.empty((0, points.shape[1]))
        self._qhull: scipy.spatial.ConvexHull | None = None
        self.add(points)

    def add(self, new: np.ndarray) -> None:
        first = len(self._points) == 0
        self._points = np.vstack([self._points, new])
        try:
            if first:
                # without Q12: a wide merge (nearly coplanar facets) is an error, not a
                # hull that can miss a point by far more than round-off
                self._qhull = scipy.spatial.ConvexHull(new, incremental=True)
            elif self._qhull is not None:
                self._qhull.add_points(new)
            hull = self._qhull
        except scipy.spatial.QhullError:
            if self._qhull is not None:
                self._qhull.close()
            self._qhull = None
        if self._qhull is None:
            hull = scipy.spatial.ConvexHull(self._points)
        self.equations, self.simplices = hull.equations, hull.simplices
        self.vertices, self.volume = hull.vertices, float(hull.volume)

    def rebuild(self) -> None:
        """Whole rebuilds from here on (a point Qhull's merges left outside its hull).

        Raises:
            RuntimeError: the hull is rebuilt whole already.
        """
        if self._qhull is None:
            raise RuntimeError("Qhull's hull of the force polytope's support points leaves one "
                               "of them outside; please report the posture's matrices.")
        self._qhull.close()
        self._qhull = None
        self.add(np.empty((0, self._points.shape[1])))

    def close(self) -> None:
        if self._qhull is not None:
            self._qhull.close()


def _merged(points: np.ndarray, tol: float) -> np.ndarray:
    """A mask keeping the first of each cluster of ``points`` closer than ``tol``."""
    pairs = scipy.spatial.cKDTree(points).query_pairs(tol, output_type="ndarray")
    keep = np.ones(len(points), dtype=bool)
    keep[pairs[:, 1]] = False
    return keep


def iterative_hull(a: np.ndarray, lower: np.ndarray, upper: np.ndarray, b: np.ndarray,
                   g: np.ndarray) -> Hull:
    """P = ``{g : A F = b + G g, lower <= F <= upper}`` from its support points (module
    docstring). a (J, K) moment arms [m], bounds (K,) [N], b (J,) [N·m], g (J, r) [N·m per N],
    r >= 1, the muscles' torques spanning more than r dimensions."""
    red = _Reduced(a, lower, upper, b, g)
    r = red.r
    highs, simplex = _HighsLP(red), _Simplex(red)
    count = 1
    eye = np.eye(r)
    first = highs(eye[0])
    empty = np.zeros((0, r))
    if first is None:
        return Hull("empty", empty, empty, np.zeros(0), 0.0, count)
    directions = np.vstack([-eye[:1], eye[1:], -eye[1:], np.ones((1, r)), -np.ones((1, r))])

    def supports(n, offsets, basis, x, size):
        """The batch's outcomes (status 0 or 1, g, x, basis: -1s for none), HiGHS for the LPs
        with no start basis and for the simplex's failures."""
        nonlocal count
        count += len(n)
        if count > MAX_LPS:
            raise RuntimeError(f"The iterative force-polytope hull did not close within "
                               f"{MAX_LPS} LPs; please report the posture's matrices.")
        status = np.full(len(n), 2)
        gs, xs, bases = np.zeros((len(n), r)), x.copy(), basis.copy()
        ok = basis[:, 0] >= 0
        if np.any(ok):
            status[ok], gs[ok], xs[ok], bases[ok] = simplex.solve(
                n[ok], offsets[ok], basis[ok], x[ok], HULL_RTOL * size, size)
        for i in np.flatnonzero(status == 2):
            out = highs(n[i])
            if out is None:
                raise RuntimeError("HiGHS found a non-empty force polytope empty; please "
                                   "report the posture's matrices.")
            gs[i], xs[i], bases[i] = out[0], out[1], -1 if out[2] is None else out[2]
            status[i] = 0 if n[i] @ gs[i] - offsets[i] <= HULL_RTOL * size else 1
        return status, gs, xs, bases

    found = [first] + [highs(c) for c in directions]  # far apart: HiGHS, not pivots
    count += len(directions)
    points = np.array([f[0] for f in found])
    size = max(float(np.max(np.linalg.norm(points, axis=1))), 1.0)
    if r == 1:
        lo, hi = points[:, 0].min(), points[:, 0].max()
        if hi - lo <= _MERGE_RTOL * size:  # one point: no interior on the line
            return Hull("flat", empty, empty, np.zeros(0), 0.0, count)
        return Hull("ok", np.array([[lo], [hi]]), np.array([[1.0], [-1.0]]), np.array([hi, -lo]),
                    hi - lo, count)
    xs = np.array([f[1] for f in found])
    bases = np.array([np.full(red.q, -1) if f[2] is None else f[2] for f in found])
    keep = _merged(points, _MERGE_RTOL * size)
    points, xs, bases = points[keep], xs[keep], bases[keep]
    if len(points) <= r or np.linalg.matrix_rank(points[1:] - points[0],
                                                 tol=_MERGE_RTOL * size) < r:
        return Hull("flat", empty, empty, np.zeros(0), 0.0, count)
    accepted: dict[bytes, tuple[np.ndarray, float]] = {}
    hull = _Hull(points)
    while True:
        keys = [row.tobytes() for row in np.round(hull.equations[:, :-1], _NORMAL_DECIMALS)]
        pending: dict[bytes, int] = {}
        for i, key in enumerate(keys):
            if key not in accepted and key not in pending:
                pending[key] = i
        if not pending:
            break
        idx = np.fromiter(pending.values(), dtype=int, count=len(pending))
        n, o = hull.equations[idx, :-1], -hull.equations[idx, -1]
        corners = hull.simplices[idx]  # the facet's vertices: the first with a basis starts
        vertex = corners[np.arange(len(idx)), np.argmax(bases[corners, 0] >= 0, axis=1)]
        status, gs, new_x, new_b = supports(n, o, bases[vertex], xs[vertex], size)
        reach = np.einsum("ij,ij->i", n, gs)
        new = np.flatnonzero(status == 1)
        tol = _MERGE_RTOL * size
        dist, _ = scipy.spatial.cKDTree(points).query(gs[new], distance_upper_bound=tol)
        known = new[np.isfinite(dist)]  # "new" points that are known ones, to round-off
        if np.any(reach[known] - o[known] > 4 * tol):
            hull.rebuild()  # a known point outside Qhull's hull: its merges went too far
            continue
        status[known] = 0  # on their facets to round-off
        for key, i in zip(pending, range(len(idx))):
            if status[i] == 0:
                accepted[key] = (n[i], max(o[i], reach[i]))
        new = new[~np.isfinite(dist)]
        new = new[_merged(gs[new], tol)] if new.size else new  # one of each found twice
        if not new.size:
            break
        points = np.vstack([points, gs[new]])
        xs, bases = np.vstack([xs, new_x[new]]), np.vstack([bases, new_b[new]])
        hull.add(gs[new])
    hull.close()
    normals = np.array([accepted[key][0] for key in dict.fromkeys(keys)])
    offsets = np.array([accepted[key][1] for key in dict.fromkeys(keys)])
    return Hull("ok", points[hull.vertices], normals, offsets, hull.volume, count)


def chebyshev_ball(normals: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (r,) and radius of the largest ball in ``{x : normals x <= offsets}`` (F, r) with
    unit normals (the LP ``max t`` s.t. ``normals x + t <= offsets``, by HiGHS); a negative
    radius when the set is empty.

    Raises:
        RuntimeError: HiGHS ends otherwise than optimal (an unbounded set).
    """
    f, r = normals.shape
    matrix = scipy.sparse.csc_matrix(np.c_[normals, np.ones(f)])
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = r + 1, f
    lp.col_cost_ = np.r_[np.zeros(r), -1.0]
    inf = highspy.kHighsInf
    lp.col_lower_, lp.col_upper_ = np.full(r + 1, -inf), np.full(r + 1, inf)
    lp.row_lower_, lp.row_upper_ = np.full(f, -inf), np.asarray(offsets, dtype=float)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = matrix.indptr
    lp.a_matrix_.index_ = matrix.indices
    lp.a_matrix_.value_ = matrix.data
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    if status != highspy.HighsModelStatus.kOptimal:
        raise RuntimeError(f"The Chebyshev-centre LP ended with HiGHS status "
                           f"{h.modelStatusToString(status)}; please report the posture's "
                           f"matrices.")
    x = np.array(h.getSolution().col_value)
    return x[:r], float(x[-1])
