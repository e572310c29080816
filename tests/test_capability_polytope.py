"""Force polytopes (limbsim.capability): hand-drawn cases, properties against independent LPs,
and the paper arm against limbsim's own largest load and force-sharing solver.

The independent statements are SciPy ``linprog`` (HiGHS) problems written here from the
definition ``A F = b + Jb f``, ``lower <= F <= upper`` (f: the force the site exerts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
import scipy.spatial

from limbsim.capability import CapabilityStatus, force_polytope

LP_RTOL = 1e-9  # the polytope's closed form against HiGHS (feasibility tolerance 1e-7 on ~10 N·m rows)
HULL_LP_RTOL = 1e-7  # the LP hull's facets come from HiGHS solutions themselves
STEP_OUT_RTOL = 1e-6  # a force this far (relative to the polytope's size) past a facet is outside


# ---------------------------------------------------------------- independent statements (LPs)

def lp_largest(a, lower, upper, b, jac, u) -> float:
    """max s  s.t.  A F = b + s Jb u,  lower <= F <= upper  (s free); NaN if infeasible."""
    k = a.shape[1]
    lp = scipy.optimize.linprog(np.r_[np.zeros(k), -1.0], A_eq=np.c_[a, -(jac @ u)], b_eq=b,
                                bounds=list(zip(lower, upper)) + [(None, None)], method="highs")
    if lp.status == 3:
        return math.inf
    return float(lp.x[-1]) if lp.status == 0 else math.nan


def lp_holds(a, lower, upper, b, jac, f) -> bool:
    """Is there F in the box with A F = b + Jb f?"""
    lp = scipy.optimize.linprog(np.zeros(a.shape[1]), A_eq=a, b_eq=b + jac @ f,
                                bounds=list(zip(lower, upper)), method="highs")
    return lp.status == 0


def arm_like(rng, j: int, k: int):
    """Moment arms (j, k) like an arm's: each muscle crosses 1 to j consecutive joints (exact
    zeros elsewhere, so generators are coplanar or parallel, as in real models), 1-5 cm, either
    sign; bounds 0 to 50-1500 N; a gravity-like b; and a spatial Jacobian."""
    a = np.zeros((j, k))
    for m in range(k):
        first = rng.integers(j)
        span = rng.integers(1, j - first + 1)
        a[first:first + span, m] = rng.choice([-1, 1], span) * rng.uniform(0.01, 0.05, span)
    upper = rng.uniform(50, 1500, k)
    lower = np.zeros(k)
    b = rng.normal(0, 1.0, j)
    jac = rng.normal(0, 0.3, (j, 3))
    return a, lower, upper, b, jac


def assert_same(got: float, ref: float, rtol: float) -> None:
    """Equal within rtol, or both NaN (the line misses P), or both the same infinity."""
    if math.isfinite(ref):
        assert got == pytest.approx(ref, rel=rtol, abs=1e-9)
    else:
        assert (math.isnan(got) and math.isnan(ref)) or got == ref, (got, ref)


def facet_points(poly):
    """For each facet, a point in its relative interior (the mean of its vertices)."""
    v = poly.vertices_N
    size = max(np.max(np.abs(poly.facet_offsets_N)), 1.0)
    on = np.abs(v @ poly.facet_normals.T - poly.facet_offsets_N) <= 1e-9 * size  # (V, F)
    return np.array([v[on[:, i]].mean(axis=0) for i in range(on.shape[1])])


# ---------------------------------------------------------------- hand-drawn cases

def test_one_joint_two_muscles_is_an_interval_along_the_jacobian() -> None:
    # A flexor (2 cm, <= 500 N) and an extensor (3 cm, <= 400 N): the muscles supply -12..10 N·m.
    # The posture needs 3 N·m; a 1 N push along e = (0.6, 0.8, 0) adds 0.5 N·m.
    a, lower, upper = np.array([[0.02, -0.03]]), np.zeros(2), np.array([500.0, 400.0])
    b, jac = np.array([3.0]), np.array([[0.3, 0.4, 0.0]])
    p = force_polytope(a, lower, upper, b, jac)
    e = np.array([0.6, 0.8, 0.0])
    lo, hi = (-12 - 3) / 0.5, (10 - 3) / 0.5  # -30 N and 14 N along e
    assert p.status is CapabilityStatus.OK and p.dimension == 1 and p.volume_unit == "N"
    np.testing.assert_allclose(sorted(p.vertices_N @ e), [lo, hi], rtol=1e-12)
    np.testing.assert_allclose(p.vertices_N - np.outer(p.vertices_N @ e, e), 0, atol=1e-12)
    assert p.volume == pytest.approx(hi - lo, rel=1e-12)
    assert p.isotropic_force_N == pytest.approx(14.0, rel=1e-12)
    np.testing.assert_allclose(p.weakest_direction, e, atol=1e-12)
    np.testing.assert_allclose(p.chebyshev_centre_N, (lo + hi) / 2 * e, atol=1e-9)
    assert p.chebyshev_radius_N == pytest.approx((hi - lo) / 2, rel=1e-12)
    # the unresisted directions: the plane orthogonal to e
    assert p.unresisted_directions.shape == (2, 3)
    np.testing.assert_allclose(p.unresisted_directions @ e, 0, atol=1e-12)
    assert p.largest_force_N(e) == pytest.approx(14.0, rel=1e-12)
    assert p.largest_force_N(-e) == pytest.approx(30.0, rel=1e-12)
    assert p.largest_force_N([0, 0, 1]) == math.inf  # along z the joint feels nothing
    assert p.largest_force_N([0.6, 0.8, 1.0]) == pytest.approx(14.0 * math.sqrt(2), rel=1e-12)
    assert p.contains(13.9 * e + [0, 0, 1e4]) and not p.contains(14.1 * e)
    # a 20 N weight hanging along -e is a hand force +20 e: beyond 14 N
    assert p.holds_load(-10 * e) and not p.holds_load(-20 * e)


def _two_link(l1: float, l2: float) -> np.ndarray:
    """Jb of a planar arm hinged about y: shoulder at 0, elbow at (l1, 0, 0), hand at
    (l1, 0, -l2); row j is axis x (hand - joint), so that torque = row . f."""
    y = np.array([0.0, 1.0, 0.0])
    hand = np.array([l1, 0.0, -l2])
    return np.array([np.cross(y, hand), np.cross(y, hand - [l1, 0.0, 0.0])])


def test_two_joints_square_zonotope_is_a_parallelogram_drawn_by_hand() -> None:
    # Two monoarticular pairs: the muscles supply |tau1| <= T1, |tau2| <= T2 (a square).
    l1, l2, t1, t2 = 0.3, 0.25, 20.0, 12.0
    a = np.array([[0.02, -0.02, 0.0, 0.0], [0.0, 0.0, 0.03, -0.03]])
    upper = np.array([t1 / 0.02, t1 / 0.02, t2 / 0.03, t2 / 0.03])
    jac = _two_link(l1, l2)  # rows (-l2, 0, -l1) and (-l2, 0, 0)
    b = np.array([4.0, -2.0])
    p = force_polytope(a, np.zeros(4), upper, b, jac)
    assert p.status is CapabilityStatus.OK and p.dimension == 2 and p.volume_unit == "N^2"
    # -l2 fx = s2 T2 - b2 and -l2 fx - l1 fz = s1 T1 - b1 (s1, s2 = +-1)
    expected = []
    for s1 in (-1, 1):
        for s2 in (-1, 1):
            fx = -(s2 * t2 - b[1]) / l2
            fz = -(s1 * t1 - b[0] + l2 * fx) / l1
            expected.append([fx, 0.0, fz])
    got = p.vertices_N[np.lexsort(p.vertices_N.T)]
    expected = np.array(expected)[np.lexsort(np.array(expected).T)]
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9)
    assert p.volume == pytest.approx(4 * t1 * t2 / (l1 * l2), rel=1e-12)
    np.testing.assert_allclose(np.abs(p.unresisted_directions), [[0, 1, 0]], atol=1e-12)
    assert len(p.facet_offsets_N) == 4
    assert p.largest_force_N([0, 1, 0]) == math.inf


def test_a_biarticular_muscle_cuts_the_square_into_a_hexagon() -> None:
    # One muscle crossing both joints with equal arms adds a third generator direction (1, 1).
    a = np.array([[0.02, -0.02, 0.0, 0.0, 0.02], [0.0, 0.0, 0.02, -0.02, 0.02]])
    upper = np.full(5, 500.0)
    jac = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # torques = forces: Z itself
    p = force_polytope(a, np.zeros(5), upper, np.zeros(2), jac)
    assert len(p.vertices_N) == 6 and len(p.facet_offsets_N) == 6
    # the zonogon [-10, 10]^2 + [0, 10](1, 1): area 400 + 2 * |det((20, 0), (10, 10))| = 800
    assert p.volume == pytest.approx(800.0, rel=1e-12)
    expected = [(-10, -10), (-10, 10), (0, 20), (10, -10), (20, 0), (20, 20)]
    got = sorted(map(tuple, np.round(p.vertices_N[:, [0, 2]], 9)))
    np.testing.assert_allclose(got, expected, atol=1e-9)
    np.testing.assert_allclose(p.vertices_N[:, 1], 0, atol=1e-12)
    assert p.largest_force_N([1, 0, 1]) == pytest.approx(20 * math.sqrt(2), rel=1e-12)
    assert p.largest_force_N([-1, 0, -1]) == pytest.approx(10 * math.sqrt(2), rel=1e-12)


def test_a_planar_three_joint_arm_resists_no_force_along_its_hinge_axis() -> None:
    # Three hinges about y: Jb has rank 2, J = 3 > 2, so P is a slice of the 3-D zonotope.
    rng = np.random.default_rng(3)
    a, lower, upper, b, _ = arm_like(rng, 3, 12)
    y = np.array([0.0, 1.0, 0.0])
    joints = np.array([[0, 0, 0], [0.3, 0, 0], [0.3, 0, -0.25]])
    hand = np.array([0.3, 0.0, -0.32])
    jac = np.array([np.cross(y, hand - p) for p in joints])
    p = force_polytope(a, lower, upper, b, jac)
    assert p.status is CapabilityStatus.OK and p.dimension == 2
    np.testing.assert_allclose(np.abs(p.unresisted_directions), [y], atol=1e-12)
    np.testing.assert_allclose(p.vertices_N[:, 1], 0, atol=1e-9)
    np.testing.assert_allclose(p.facet_normals[:, 1], 0, atol=1e-12)
    assert p.largest_force_N(y) == math.inf
    assert p.contains(p.chebyshev_centre_N + [0, 1e6, 0])
    for v in p.vertices_N:
        assert lp_holds(a, lower, upper, b, jac, v)
    for u in rng.normal(size=(20, 3)) * [1, 0, 1]:
        u /= np.linalg.norm(u)
        np.testing.assert_allclose(p.largest_force_N(u), lp_largest(a, lower, upper, b, jac, u),
                                   rtol=LP_RTOL)


# ---------------------------------------------------------------- properties on arm-like data

CASES = [(j, k, seed) for j, k in ((1, 4), (2, 6), (2, 10), (3, 8), (3, 14)) for seed in (0, 1)]


@pytest.mark.parametrize("j,k,seed", CASES)
def test_every_vertex_is_holdable_and_a_step_past_each_facet_is_not(j, k, seed) -> None:
    a, lower, upper, b, jac = arm_like(np.random.default_rng(seed), j, k)
    p = force_polytope(a, lower, upper, b, jac)
    assert p.status is CapabilityStatus.OK
    for v in p.vertices_N:
        assert lp_holds(a, lower, upper, b, jac, v), v
    size = np.max(np.abs(p.facet_offsets_N))
    outside = facet_points(p) + STEP_OUT_RTOL * size * p.facet_normals
    for f in outside:
        assert not lp_holds(a, lower, upper, b, jac, f), f
    assert not np.any(p.contains(outside))
    assert np.all(p.contains(facet_points(p)))


@pytest.mark.parametrize("j,k,seed", CASES)
def test_the_largest_force_along_any_direction_is_the_lp(j, k, seed) -> None:
    rng = np.random.default_rng(100 + seed)
    a, lower, upper, b, jac = arm_like(rng, j, k)
    p = force_polytope(a, lower, upper, b, jac)
    weakest = p.weakest_direction[None] if np.all(np.isfinite(p.weakest_direction)) else []
    directions = np.vstack([rng.normal(size=(25, 3)), *weakest, p.facet_normals[:5]])
    got = p.largest_force_N(directions)
    for u, s in zip(directions, got):
        u = u / np.linalg.norm(u)
        assert_same(s, lp_largest(a, lower, upper, b, jac, u), LP_RTOL)
    if math.isfinite(p.isotropic_force_N):
        assert p.largest_force_N(p.weakest_direction) == pytest.approx(p.isotropic_force_N,
                                                                       rel=1e-12)
        assert np.all(got[np.isfinite(got)] >= p.isotropic_force_N * (1 - 1e-12))


@pytest.mark.parametrize("j,k,seed", CASES)
def test_forces_of_random_muscle_forces_in_the_box_lie_inside(j, k, seed) -> None:
    # F uniform in the box; where Jb reaches every torque (f = pinv(Jb)(A F - b)) the force is
    # holdable by construction, plus any unresisted part.
    rng = np.random.default_rng(200 + seed)
    a, lower, upper, b, jac = arm_like(rng, j, k)
    p = force_polytope(a, lower, upper, b, jac)
    forces = lower + rng.uniform(size=(500, k)) * (upper - lower)
    f = np.linalg.lstsq(jac, (forces @ a.T - b).T, rcond=None)[0].T
    assert np.allclose(f @ jac.T, forces @ a.T - b, atol=1e-9)  # J <= 3 and Jb of rank J
    f += rng.normal(size=(500, 1)) * 50 * (p.unresisted_directions.sum(axis=0) if j < 3 else 0)
    assert np.all(p.contains(f))


@pytest.mark.parametrize("j,k,seed", CASES)
def test_volume_ball_and_centre_agree_with_independent_computations(j, k, seed) -> None:
    rng = np.random.default_rng(300 + seed)
    a, lower, upper, b, jac = arm_like(rng, j, k)
    p = force_polytope(a, lower, upper, b, jac)
    basis = p.resisted_directions
    if j >= 2:  # Qhull's volume of the vertices, in the resisted subspace's coordinates
        assert p.volume == pytest.approx(scipy.spatial.ConvexHull(p.vertices_N @ basis.T).volume,
                                         rel=1e-9)
    # Chebyshev ball by its LP on the facets
    n, o = p.facet_normals @ basis.T, p.facet_offsets_N
    lp = scipy.optimize.linprog(np.r_[np.zeros(j), -1.0], A_ub=np.c_[n, np.ones(len(o))],
                                b_ub=o, bounds=[(None, None)] * (j + 1), method="highs")
    assert p.chebyshev_radius_N == pytest.approx(lp.x[-1], rel=1e-9)
    u = rng.normal(size=(200, 3)) @ basis.T @ basis
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    assert np.all(p.contains(p.chebyshev_centre_N + p.chebyshev_radius_N * u))
    if math.isfinite(p.isotropic_force_N):
        assert np.all(p.contains(p.isotropic_force_N * u))
        assert not p.contains(p.isotropic_force_N * (1 + 1e-6) * p.weakest_direction)
        assert p.isotropic_force_N <= p.chebyshev_radius_N * (1 + 1e-12)
    else:
        assert not p.contains(np.zeros(3))


def test_an_origin_outside_has_no_isotropic_force_and_signed_largest_forces() -> None:
    # The posture needs more than the muscles' 10 N·m: only a push along -x, of 10 to 54 N,
    # lets them hold it (15 + 0.5 f_x in [-12, 10]).
    a, upper = np.array([[0.02, -0.03]]), np.array([500.0, 400.0])
    b, jac = np.array([15.0]), np.array([[0.5, 0.0, 0.0]])
    p = force_polytope(a, np.zeros(2), upper, b, jac)
    assert p.status is CapabilityStatus.OK and not p.contains(np.zeros(3))
    assert math.isnan(p.isotropic_force_N) and np.all(np.isnan(p.weakest_direction))
    assert p.largest_force_N([-1, 0, 0]) == pytest.approx(54.0, rel=1e-12)
    # along +x the line meets P at s in [-54, -10]: the largest s is negative, as the LP says
    assert p.largest_force_N([1, 0, 0]) == pytest.approx(-10.0, rel=1e-12)
    assert lp_largest(a, np.zeros(2), upper, b, jac, np.array([1.0, 0, 0])) == pytest.approx(-10.0)
    # a line that misses P: along y nothing changes the joint, which cannot be held alone
    assert math.isnan(p.largest_force_N([0, 1, 0]))


# ---------------------------------------------------------------- more than 3 torque dimensions

def test_more_joints_than_three_use_the_lp_hull_and_match_the_lps() -> None:
    rng = np.random.default_rng(7)
    a, lower, upper, b, jac = arm_like(rng, 5, 12)
    p = force_polytope(a, lower, upper, b, jac)
    assert p.method == "LP hull" and p.status is CapabilityStatus.OK and p.dimension == 3
    for v in p.vertices_N:
        assert lp_holds(a, lower, upper, b, jac, v)
    size = np.max(np.abs(p.facet_offsets_N))
    for f in facet_points(p) + STEP_OUT_RTOL * size * p.facet_normals:
        assert not lp_holds(a, lower, upper, b, jac, f)
    for u in rng.normal(size=(15, 3)):
        u /= np.linalg.norm(u)
        assert_same(p.largest_force_N(u), lp_largest(a, lower, upper, b, jac, u), HULL_LP_RTOL)


def _highs_support(a, lower, upper, b, g, n) -> float:
    """max n.x  s.t.  A F = b + g x,  lower <= F <= upper  (x free: resisted coordinates)."""
    k, r = a.shape[1], g.shape[1]
    lp = scipy.optimize.linprog(np.r_[np.zeros(k), -n], A_eq=np.c_[a, -g], b_eq=b,
                                bounds=list(zip(lower, upper)) + [(None, None)] * r,
                                method="highs")
    assert lp.status == 0
    return float(n @ lp.x[k:])


@pytest.mark.parametrize("j,k,seed", [(5, 12, 7), (7, 30, 3)])
def test_the_batched_simplex_reaches_each_lps_optimum_and_certifies_only_true_facets(
        j, k, seed, monkeypatch) -> None:
    # The LP hull's batched simplex (from one HiGHS vertex's basis, pivoting to the end)
    # against SciPy's HiGHS, one direction at a time; its status 0 (certified by the dual
    # bound) only where the offset given is within the tolerance of the true support, 1 (a
    # point beyond) otherwise.
    from limbsim.capability import lp_hull

    monkeypatch.setattr(lp_hull, "MAX_PIVOTS", 500)
    monkeypatch.setattr(lp_hull, "HIGHS_TAIL", 0)

    rng = np.random.default_rng(seed)
    a, lower, upper, b, jac = arm_like(rng, j, k)
    red = lp_hull._Reduced(a, lower, upper, b, jac)
    g0, x0, basis0 = lp_hull._HighsLP(red)(np.array([1.0, 0.0, 0.0]))
    n = rng.normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    ref = np.array([_highs_support(a, lower, upper, b, jac, c) for c in n])
    size = float(np.max(np.abs(ref)))
    tol = lp_hull.HULL_RTOL * size
    start = (np.repeat(basis0[None], len(n), 0), np.repeat(x0[None], len(n), 0))
    simplex = lp_hull._Simplex(red)
    status, g, _, _ = simplex.solve(n, np.full(len(n), -np.inf), *start, tol, size)
    done = status == 1  # optimal (status 2: cycling, which the hull gives to HiGHS)
    assert np.sum(done) >= len(n) - 2
    np.testing.assert_allclose(np.einsum("ij,ij->i", n, g)[done], ref[done], rtol=0,
                               atol=LP_RTOL * size)
    status, _, _, _ = simplex.solve(n, ref, *start, tol, size)
    assert np.all(status[done] != 1)  # never "beyond" the true support
    status, _, _, _ = simplex.solve(n, ref - 1e-6 * size, *start, tol, size)
    assert np.all(status[done] == 1)  # never certified short of it


def test_the_lp_hull_is_the_same_with_every_lp_by_highs(monkeypatch) -> None:
    # MAX_PIVOTS = 0: the simplex only certifies; every LP that would pivot goes to HiGHS.
    from limbsim.capability import lp_hull

    a, lower, upper, b, jac = arm_like(np.random.default_rng(11), 6, 24)
    fast = force_polytope(a, lower, upper, b, jac)
    monkeypatch.setattr(lp_hull, "MAX_PIVOTS", 0)
    slow = force_polytope(a, lower, upper, b, jac)
    size = np.max(np.abs(fast.vertices_N))
    assert fast.method == slow.method == "LP hull" and len(fast.vertices_N) == len(slow.vertices_N)
    gap = max(scipy.spatial.distance.directed_hausdorff(fast.vertices_N, slow.vertices_N)[0],
              scipy.spatial.distance.directed_hausdorff(slow.vertices_N, fast.vertices_N)[0])
    assert gap <= 1e-9 * size
    assert fast.volume == pytest.approx(slow.volume, rel=1e-9)


def test_the_lp_hull_is_exact_past_a_qhull_precision_error(monkeypatch) -> None:
    # On these matrices the incremental Qhull meets nearly coplanar facets it cannot merge
    # (QH6347), and the hull is rebuilt whole from then on: still every vertex holdable, a step
    # past each facet not, and the largest forces the LP's.
    from limbsim.capability import lp_hull

    abandoned = []
    add = lp_hull._Hull.add

    def recording_add(self, new):
        incremental = self._qhull is not None
        add(self, new)
        abandoned.append(incremental and self._qhull is None)

    monkeypatch.setattr(lp_hull._Hull, "add", recording_add)
    rng = np.random.default_rng(6500)
    a, lower, upper, b, jac = arm_like(rng, 6, 50)
    p = force_polytope(a, lower, upper, b, jac)
    assert any(abandoned) and p.method == "LP hull" and p.status is CapabilityStatus.OK
    for v in p.vertices_N[::5]:
        assert lp_holds(a, lower, upper, b, jac, v)
    size = np.max(np.abs(p.facet_offsets_N))
    for f in facet_points(p) + STEP_OUT_RTOL * size * p.facet_normals:
        assert not lp_holds(a, lower, upper, b, jac, f)
    for u in rng.normal(size=(10, 3)):
        u /= np.linalg.norm(u)
        assert_same(p.largest_force_N(u), lp_largest(a, lower, upper, b, jac, u), HULL_LP_RTOL)


@pytest.mark.parametrize("plane", [[(1, 0, 0), (0, 0, 1)], [(0.6, 0.8, 0)]],
                         ids=["a plane", "a line"])
def test_the_lp_hull_in_a_subspace_of_forces_matches_the_lps(plane) -> None:
    rng = np.random.default_rng(16)
    a, lower, upper, b, jac = arm_like(rng, 5, 14)
    p = force_polytope(a, lower, upper, b, jac, directions=plane)
    basis = np.linalg.qr(np.array(plane, dtype=float).T)[0].T
    assert p.method == "LP hull" and p.status is CapabilityStatus.OK
    assert p.dimension == len(plane)
    for v in p.vertices_N:
        assert lp_holds(a, lower, upper, b, jac, v)
    for u in np.vstack([basis, -basis, rng.normal(size=(8, len(plane))) @ basis]):
        u /= np.linalg.norm(u)
        assert_same(p.largest_force_N(u), lp_largest(a, lower, upper, b, jac, u), HULL_LP_RTOL)


def test_an_lp_hull_line_of_one_point_is_flat() -> None:
    # Beyond three joints, a line of forces along which the muscles hold only f = 0 (found on
    # these arm-like matrices, checked by the LPs): no interior on the line, so FLAT, not OK.
    a, lower, upper, _, jac = arm_like(np.random.default_rng(12), 5, 14)
    b, u = np.zeros(5), np.array([0.6, 0.8, 0.0])
    assert lp_largest(a, lower, upper, b, jac, u) == pytest.approx(0.0, abs=1e-9)
    assert lp_largest(a, lower, upper, b, jac, -u) == pytest.approx(0.0, abs=1e-9)
    p = force_polytope(a, lower, upper, b, jac, directions=[u])
    assert p.status is CapabilityStatus.FLAT and p.volume == 0.0
    assert p.largest_force_N(u) == pytest.approx(0.0, abs=1e-9) and p.contains([0.0, 0.0, 0.0])


def test_joints_moved_together_reduce_to_the_closed_form() -> None:
    # Four balanced rows, but rows 3 and 4 are copies of 1 and 2 (a coupled joint): the
    # muscles span 2 torque dimensions, so the closed form answers, equal to the 2-row problem.
    rng = np.random.default_rng(8)
    a, lower, upper, b, jac = arm_like(rng, 2, 8)
    p2 = force_polytope(a, lower, upper, b, jac)
    p4 = force_polytope(np.vstack([a, a]), lower, upper, np.r_[b, b], np.vstack([jac, jac]))
    assert p4.method == "zonotope facets"
    assert p4.volume == pytest.approx(p2.volume, rel=1e-9)
    u = rng.normal(size=(10, 3))
    np.testing.assert_allclose(p4.largest_force_N(u), p2.largest_force_N(u), rtol=1e-9)


# ---------------------------------------------------------------- empty and flat sets

def test_a_joint_no_muscle_crosses_gives_a_flat_set_answered_by_lp() -> None:
    a = np.array([[0.02, -0.02], [0.0, 0.0]])  # joint 2 has no muscle
    upper = np.array([500.0, 500.0])
    jac = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, 0.2]])
    b = np.array([1.0, 0.0])
    p = force_polytope(a, np.zeros(2), upper, b, jac)
    assert p.status is CapabilityStatus.FLAT and not p.success and p.volume == 0.0
    assert "Flat" in p.message
    # only forces with f_z = 0 hold: along x, (-10 - 1)/0.3 .. (10 - 1)/0.3
    assert p.largest_force_N([1, 0, 0]) == pytest.approx(30.0, rel=1e-9)
    assert p.largest_force_N([0, 0, 1]) == pytest.approx(0.0, abs=1e-9)
    assert p.contains([29.0, 5.0, 0.0]) and not p.contains([29.0, 0.0, 0.1])
    assert p.isotropic_force_N == 0.0


def test_a_posture_no_force_can_rescue_is_empty() -> None:
    # Joint 2 needs 5 N·m the muscles cannot give, and the site force does not load it.
    a = np.array([[0.02, -0.02, 0.0], [0.0, 0.0, 0.01]])
    upper = np.array([500.0, 500.0, 100.0])
    jac = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, 0.0]])
    p = force_polytope(a, np.zeros(3), upper, np.array([0.0, 5.0]), jac)
    assert p.status is CapabilityStatus.EMPTY and "Empty" in p.message
    assert p.vertices_N.shape == (0, 3) and p.volume == 0.0
    assert math.isnan(p.largest_force_N([1, 0, 0])) and not p.contains([0, 0, 0])


def test_a_site_that_loads_no_balanced_joint_holds_every_force_or_none() -> None:
    a, upper = np.array([[0.02, -0.02]]), np.array([500.0, 500.0])
    p = force_polytope(a, np.zeros(2), upper, [1.0], np.zeros((1, 3)))
    assert p.status is CapabilityStatus.OK and p.dimension == 0
    assert p.isotropic_force_N == math.inf and p.largest_force_N([0, 0, 1]) == math.inf
    assert p.unresisted_directions.shape == (3, 3)
    q = force_polytope(a, np.zeros(2), upper, [20.0], np.zeros((1, 3)))
    assert q.status is CapabilityStatus.EMPTY


# ---------------------------------------------------------------- a subspace of forces

def test_directions_slice_the_polytope_to_a_plane() -> None:
    rng = np.random.default_rng(11)
    a, lower, upper, b, jac = arm_like(rng, 3, 10)
    full = force_polytope(a, lower, upper, b, jac)
    plane = force_polytope(a, lower, upper, b, jac, directions=[(1, 0, 0), (0, 0, 2)])
    assert plane.dimension == 2 and plane.unresisted_directions.shape == (0, 3)
    np.testing.assert_allclose(plane.vertices_N[:, 1], 0, atol=1e-9)
    u = rng.normal(size=(20, 3)) * [1, 0, 1]
    np.testing.assert_allclose(plane.largest_force_N(u), full.largest_force_N(u), rtol=1e-9)
    with pytest.raises(ValueError, match="leaves the subspace"):
        plane.largest_force_N([0, 1, 0])
    with pytest.raises(ValueError, match="linearly dependent"):
        force_polytope(a, lower, upper, b, jac, directions=[(1, 0, 0), (2, 0, 0)])


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("change,match", [
    (dict(moment_arms_m=np.zeros(3)), "shape \\(J, K\\)"),
    (dict(lower_N=np.zeros(3)), "lower_N must have shape \\(2,\\)"),
    (dict(upper_N=[1.0, math.nan]), "non-finite entry at \\(1,\\)"),
    (dict(lower_N=[0.0, 600.0]), "muscle #1 has 600.0 > 400.0 N"),
    (dict(jacobian_m=np.zeros((1, 2))), "jacobian_m must have shape \\(1, 3\\)"),
    (dict(required_torque_Nm=[1.0, 2.0]), "required_torque_Nm must have shape \\(1,\\)"),
])
def test_bad_input_names_the_value(change, match) -> None:
    args = dict(moment_arms_m=np.array([[0.02, -0.03]]), lower_N=np.zeros(2),
                upper_N=np.array([500.0, 400.0]), required_torque_Nm=[3.0],
                jacobian_m=np.array([[0.3, 0.4, 0.0]]))
    args.update(change)
    with pytest.raises(ValueError, match=match):
        force_polytope(**args)


def test_bad_queries_name_the_value() -> None:
    p = force_polytope(np.array([[0.02, -0.03]]), np.zeros(2), np.array([500.0, 400.0]), [3.0],
                       np.array([[0.3, 0.4, 0.0]]))
    with pytest.raises(ValueError, match="zero vector"):
        p.largest_force_N([0, 0, 0])
    with pytest.raises(ValueError, match="shape \\(..., 3\\)"):
        p.contains([1.0, 2.0])
    with pytest.raises(ValueError, match="tol_N"):
        p.contains([1.0, 2.0, 3.0], tol_N=-1)
    with pytest.raises(AttributeError):
        p.volume = 3.0  # frozen
    with pytest.raises(ValueError):
        p.vertices_N[0, 0] = 1.0  # read-only
