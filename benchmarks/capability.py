"""Force polytopes: limbsim.capability against pycapacity on the same matrices, in one run.

Usage::

    python benchmarks/capability.py            # writes benchmarks/results_capability.md
    python benchmarks/capability.py --quick    # fewer rounds, results_capability_quick.md

It needs pycapacity (``pip install pycapacity==2.1.9``, which brings cvxopt for its GLPK LPs)
and, for the myoArm rows, the myo extra. These are measurements, not tests: times are CPU
times of this process (best of the rounds; the machine's two cores are shared, and waiting for
a core is not a method's cost), compared as ratios of methods measured in the same run.

Cases (each: moment arms A (J, K), bounds, the torque b the muscles supply besides the hand
force, with gravity, and the site Jacobian rows Jb (J, 3)):

* ``random 3 x K``: arm-like random moment arms (seeded): each muscle crosses 1 to 3 consecutive
  joints with 1-5 cm arms of either sign (exact zeros elsewhere), bounds 0 to 50-1500 N, b from
  N(0, 1 N·m); Jb of a spatial arm (shoulder flexion about y and abduction about x at the
  origin, elbow about y at (0, 0, -0.3) m, hand at (0.25, 0, -0.3) m).
* ``random 3 x 50, every muscle crossing every joint``: the same with no zero moment arm, the
  zonotope's worst case (no coplanar generators: K (K - 1) = 2450 facets).
* ``myoArm 3 coordinates``: MyoSuite's myoArm (63 muscles, 37 crossing these coordinates)
  balancing shoulder elevation, elevation plane and elbow flexion (the rest held), physiological
  bounds, gravity, at shoulder_elv 0.5 rad, elbow 90°, pro_sup 1.2 rad, at the head of the third
  metacarpal.
* ``myoArm 7 coordinates``: the same with the 7 arm coordinates balanced (pycapacity's own
  showcase is a 7-dof, 50-muscle arm): limbsim's exact LP hull.

pycapacity runs as users call it, ``human.force_polytope(J, N, F_min, F_max, tol,
torque_bias=b)`` (its iterative convex-hull method stops at ``tol`` N or after 1000 LPs), at
``tol`` = 1 N and 1e-3 N, and towards closure: ``algorithms.iterative_convex_hull_method`` with
``tol`` = 1e-6 N and up to 6000 LPs (at 1e-9 N GLPK's round-off kept it adding points; on
myoArm's 7 coordinates it does not close at 1e-6 N either, and stops at the LP limit).

Accuracy, against limbsim's polytope: the Hausdorff distance between the two polytopes (as sets:
the largest distance of a vertex of one from the other, by point-to-triangle distances to the
hull's faces), the Hausdorff distance between the vertex sets (pycapacity's extreme points
against limbsim's vertices), and the volume difference; limbsim's own accuracy: its largest
force along 200 random directions against SciPy's HiGHS LP (largest relative difference).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.optimize  # noqa: E402
import scipy.spatial  # noqa: E402
from scipy.spatial.distance import directed_hausdorff  # noqa: E402

HERE = Path(__file__).resolve().parent

from limbsim.capability import force_polytope  # noqa: E402


# ---------------------------------------------------------------- cases

def spatial_arm_jacobian() -> np.ndarray:
    """Jb (3, 3) of a spatial three-joint arm: row j = axis_j x (hand - joint_j)."""
    axes = np.array([[0, 1, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    joints = np.array([[0, 0, 0], [0, 0, 0], [0, 0, -0.3]])
    hand = np.array([0.25, 0.0, -0.3])
    return np.array([np.cross(w, hand - p) for w, p in zip(axes, joints)])


def random_case(k: int, seed: int = 0, dense: bool = False):
    rng = np.random.default_rng(seed)
    j = 3
    a = np.zeros((j, k))
    for m in range(k):
        first = 0 if dense else rng.integers(j)
        span = j if dense else rng.integers(1, j - first + 1)
        a[first:first + span, m] = rng.choice([-1, 1], span) * rng.uniform(0.01, 0.05, span)
    upper = rng.uniform(50, 1500, k)
    return a, np.zeros(k), upper, rng.normal(0, 1.0, j), spatial_arm_jacobian()


def myo_case(balanced):
    import limbsim

    site = limbsim.SiteSpec("mc3_head_r", "thirdmc_r", (0.00024, -0.02629, 0.001778))
    arm = limbsim.load_model("myoarm", sites=[site], balanced=balanced)
    posture = {"shoulder_elv_r": 0.5, "elbow_flexion_r": np.pi / 2, "pro_sup_r": 1.2}
    st = limbsim.compute_statics(arm, posture, [])
    jac = np.array([limbsim.compute_statics(arm, posture, [limbsim.SiteLoad(site.name, tuple(e))])
                    .load_torque_Nm for e in np.eye(3)]).T
    lower = np.asarray(st.curves.passive_force_N)
    upper = lower + np.asarray(st.curves.active_force_N)
    return np.asarray(st.moment_arms_m), lower, upper, np.asarray(st.required_torque_Nm), jac


CONVERGED_TOL_N = 1e-6  # pycapacity's hull run towards closure: at 1e-9 N GLPK's round-off kept
#                         it adding "new" points (it had not stopped after 25 minutes)
CONVERGED_MAX_LPS = 6000  # closes the 3-joint cases (the 2450-facet one needs ~5000); myoArm's
#                           7 coordinates do not close at 1e-6 N (3.2e-5 N after 3000 or 10 000 LPs)

MYO_ARM = ["elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
           "deviation_r", "flexion_r"]


# ---------------------------------------------------------------- accuracy

def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("ptk,tk->pt", p[:, None, :] - a, ab) / np.einsum("tk,tk->t", ab, ab),
                0.0, 1.0)
    return np.linalg.norm(p[:, None, :] - (a + t[..., None] * ab), axis=-1)


def _triangle_distance(p, a, b, c):
    """(P, T) distances of points p (P, 3) to the triangles (a, b, c) (T, 3) each."""
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    h = np.einsum("ptk,tk->pt", p[:, None, :] - a, n)
    q = p[:, None, :] - h[..., None] * n
    inside = np.ones(h.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ptk,tk->pt", np.cross(v - u, q - u), n) >= 0
    d = np.where(inside, np.abs(h), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        d = np.minimum(d, _segment_distance(p, u, v))
    return d


def distance_to_polytope(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(P,) Euclidean distance of each point from the convex hull of ``vertices`` (3-D, or
    2-D embedded in a plane: handled in the plane's coordinates)."""
    centre = vertices.mean(axis=0)
    _, sv, vt = np.linalg.svd(vertices - centre)
    dim = int(np.sum(sv > 1e-9 * sv[0]))
    basis = vt[:dim]
    v, p = (vertices - centre) @ basis.T, (points - centre) @ basis.T
    hull = scipy.spatial.ConvexHull(v)
    out = np.max(p @ hull.equations[:, :-1].T + hull.equations[:, -1], axis=1) > 0
    dist = np.zeros(len(p))
    idx = np.flatnonzero(out)
    if dim == 2:  # edges
        e = v[hull.simplices]
        a3 = np.c_[e[:, 0], np.zeros(len(e))]
        b3 = np.c_[e[:, 1], np.zeros(len(e))]
        for chunk in np.array_split(idx, max(1, len(idx) // 64)):
            if chunk.size:
                dist[chunk] = _segment_distance(np.c_[p[chunk], np.zeros(len(chunk))], a3,
                                                b3).min(axis=1)
        return dist
    tri = v[hull.simplices]
    for chunk in np.array_split(idx, max(1, len(idx) // 64)):
        if chunk.size:
            dist[chunk] = _triangle_distance(p[chunk], tri[:, 0], tri[:, 1], tri[:, 2]).min(axis=1)
    return dist


def accuracy(ours, their_points: np.ndarray) -> dict:
    dim = ours.dimension
    theirs = their_points[scipy.spatial.ConvexHull(their_points @ ours.resisted_directions.T)
                          .vertices]
    hull_theirs = scipy.spatial.ConvexHull(theirs @ ours.resisted_directions.T)
    set_h = max(distance_to_polytope(ours.vertices_N, theirs).max(),
                distance_to_polytope(theirs, ours.vertices_N).max())
    vert_h = max(directed_hausdorff(theirs, ours.vertices_N)[0],
                 directed_hausdorff(ours.vertices_N, theirs)[0])
    return dict(set_hausdorff_N=set_h, vertex_hausdorff_N=vert_h, n_vertices=len(theirs),
                volume_rel=(hull_theirs.volume - ours.volume) / ours.volume, dim=dim)


def lp_self_check(case, poly, n: int = 200, seed: int = 1) -> float:
    a, lower, upper, b, jac = case
    rng = np.random.default_rng(seed)
    worst = 0.0
    for u in rng.normal(size=(n, 3)):
        u /= np.linalg.norm(u)
        k = a.shape[1]
        lp = scipy.optimize.linprog(np.r_[np.zeros(k), -1.0], A_eq=np.c_[a, -(jac @ u)], b_eq=b,
                                    bounds=list(zip(lower, upper)) + [(None, None)],
                                    method="highs")
        ref = lp.x[-1]
        worst = max(worst, abs(poly.largest_force_N(u) - ref) / max(abs(ref), 1.0))
    return worst


# ---------------------------------------------------------------- timing

def best_cpu(fn, rounds: int, budget_s: float = 60.0):
    """(best CPU seconds of a call, its result); fewer rounds when one call is long."""
    best, out, spent = np.inf, None, 0.0
    for _ in range(rounds):
        t = time.process_time()
        out = fn()
        dt = time.process_time() - t
        best, spent = min(best, dt), spent + dt
        if spent > budget_s:
            break
    return best, out


def run_case(name, case, rounds, pyc_rounds):
    from pycapacity import human
    from pycapacity.algorithms import iterative_convex_hull_method

    a, lower, upper, b, jac = case
    t_ours, ours = best_cpu(lambda: force_polytope(a, lower, upper, b, jac), rounds)
    rows = [dict(method=f"limbsim ({ours.method})", time=t_ours, n_vertices=len(ours.vertices_N),
                 set_hausdorff_N=0.0, vertex_hausdorff_N=0.0, volume_rel=0.0, lps=ours.lp_count)]
    for tol in (1.0, 1e-3):
        t, poly = best_cpu(lambda: human.force_polytope(jac.T, a, lower, upper, tol,
                                                        torque_bias=b), pyc_rounds)
        rows.append(dict(method=f"pycapacity force_polytope, tol {tol:g} N", time=t,
                         **accuracy(ours, poly.vertices.T), lps=None))
    t, res = best_cpu(lambda: iterative_convex_hull_method(jac, a, lower, upper, CONVERGED_TOL_N,
                                                           bias=b, max_iter=CONVERGED_MAX_LPS),
                      pyc_rounds)
    rows.append(dict(method=f"pycapacity ICHM, tol {CONVERGED_TOL_N:g} N, up to "
                            f"{CONVERGED_MAX_LPS} LPs", time=t,
                     **accuracy(ours, res[0].T), lps=None))
    self_check = lp_self_check(case, ours)
    return dict(name=name, j=a.shape[0], k=a.shape[1], k_crossing=int(np.sum(np.any(a != 0, 0))),
                dim=ours.dimension, facets=len(ours.facet_offsets_N), volume=ours.volume,
                unit=ours.volume_unit, self_check=self_check, rows=rows)


def table(results) -> str:
    out = []
    for r in results:
        out.append(f"### {r['name']}: J = {r['j']} balanced, K = {r['k']} muscles "
                   f"({r['k_crossing']} crossing them)\n")
        out.append(f"limbsim: {len(r['rows'][0:1]) and r['rows'][0]['n_vertices']} vertices, "
                   f"{r['facets']} facets, volume {r['volume']:.6g} {r['unit']}; its largest force "
                   f"along 200 random directions against HiGHS: largest relative difference "
                   f"{r['self_check']:.1e}.\n")
        out.append("| method | CPU time | × limbsim's time | vertices | Hausdorff, polytopes [N] "
                   "| Hausdorff, vertex sets [N] | volume, relative to limbsim's |")
        out.append("|---|---:|---:|---:|---:|---:|---:|")
        t0 = r["rows"][0]["time"]
        for row in r["rows"]:
            out.append(f"| {row['method']} | {row['time'] * 1e3:.1f} ms | {row['time'] / t0:.1f} "
                       f"| {row['n_vertices']} | {row['set_hausdorff_N']:.2e} "
                       f"| {row['vertex_hausdorff_N']:.2e} | {row['volume_rel']:+.1e} |")
        out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds")
    parser.add_argument("--no-myo", action="store_true", help="skip the myoArm cases")
    args = parser.parse_args(argv)
    try:
        import pycapacity
    except ImportError:
        print("pycapacity is not installed: pip install pycapacity==2.1.9", file=sys.stderr)
        return 2
    rounds, pyc_rounds = (5, 1) if args.quick else (20, 3)
    cases = [(f"random 3 x {k}", random_case(k)) for k in (30, 50, 60)]
    cases.append(("random 3 x 50, every muscle crossing every joint", random_case(50, dense=True)))
    if not args.no_myo:
        try:
            cases.append(("myoArm 3 coordinates",
                          myo_case(["shoulder_elv_r", "elv_angle_r", "elbow_flexion_r"])))
            cases.append(("myoArm 7 coordinates", myo_case(MYO_ARM)))
        except Exception as exc:  # the myo extra missing: say so and go on
            print(f"skipping the myoArm cases: {exc}", file=sys.stderr)
    results = []
    for name, case in cases:
        print(f"{name} ...", flush=True)
        t = time.perf_counter()
        results.append(run_case(name, case, rounds, pyc_rounds))
        print(table(results[-1:]), f"({time.perf_counter() - t:.0f} s)", flush=True)
    import cvxopt
    header = (f"# Force polytopes: limbsim.capability against pycapacity\n\n"
              f"One run of `python benchmarks/capability.py{' --quick' if args.quick else ''}` "
              f"({time.strftime('%Y-%m-%d')}; Python {platform.python_version()}, NumPy "
              f"{np.__version__}, SciPy {scipy.__version__}, pycapacity "
              f"{getattr(pycapacity, '__version__', '2.1.9')}, cvxopt {cvxopt.__version__}; "
              f"CPU time, best of {rounds} rounds for limbsim and up to {pyc_rounds} for "
              f"pycapacity, on {os.cpu_count()} cores shared with other work: compare the "
              f"ratios within the run). The cases and measures are in the script's "
              f"docstring.\n\n")
    text = header + table(results)
    print(text)
    path = HERE / ("results_capability_quick.md" if args.quick else "results_capability.md")
    path.write_text(text, encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
