"""Speed and memory of limbsim's statics and force sharing, every method compared in one run.

Usage::

    python benchmarks/run.py                      # sizes 1 100 10000, ~5 minutes
    python benchmarks/run.py --quick              # the same sizes, 60-posture loops, one
                                                  # process, ~1 min (into results_quick.md:
                                                  # never the full run's)
    python benchmarks/run.py --sizes 1 100 100000 # choose the sizes

It needs DAQP, the peer it times against, and numba for the compiled single-posture path:
``pip install -e ".[bench]"``. It prints Markdown
tables and writes them to ``benchmarks/results.md`` (and every number to
``benchmarks/results.json``; ``--quick`` to ``results_quick.md`` and ``.json``). Speeds are
compared as ratios of methods measured in the same run on the same postures and loads, never
against fixed thresholds (these are not tests).

What is compared:

* **force sharing alone** on the same ``(A, τ)`` per posture: SciPy SLSQP as in the paper
  (forces in N, ``ftol=1e-6``) and converged (``normalized=True, ftol=1e-12``), a plain cvxpy
  re-solve loop (``ForceSharingProblem``, DPP, Clarabel), DAQP called directly on the same QP
  (a peer; ΣF² and Σ(F/Fmax)² only), limbsim's fast single path (``FastSharing.solve``) and its
  batch (``FastSharing.solve_batch``); accuracy of each against the cvxpy reference;
* **the statics**: the reference Python loop (``StaticsSolver``: ``mj_inverse``, dense ``ten_J``,
  ``mj_jacSite``) and its stages, against ``FastStatics`` (``mujoco.batch``, 1 and 2 threads);
* **SLSQP baselines end to end** (MuJoCo statics + SciPy SLSQP + activations, a loop of
  ``PostureSolver(solver="SLSQP").solve``) in the paper's formulation (forces in N, ftol 1e-6)
  and scaled to F/Fmax (ftol 1e-6 and 1e-12), with their success counts and objective gaps
  against the cvxpy reference; the fastest formulation that converges (OPTIMAL on >= 99 % of
  the postures the reference solves) is the fair baseline, the paper's is quoted beside it;
* **end to end, one posture at a time**: loops of ``PostureSolver.solve`` (SLSQP, cvxpy, the
  fast backend compiled and its numpy fallback), and **batches** of 1, 100 and 10 000
  postures with ``solve`` of N postures on one thread, two threads (MuJoCo computing the next chunk
  while numpy solves the current one) and two processes; the time split into MuJoCo, set-up
  and force sharing;
* **first calls**: in a fresh process per objective and backend, the time to import and load,
  to build a ``PostureSolver``, and its first and second ``solve`` and ``solve`` of N postures;
* **peak memory** (``ru_maxrss`` of a fresh subprocess per configuration), results kept in memory
  or streamed to disk.

Loops that would take minutes at 10 000 and 100 000 postures are timed on a subsample of the
same postures (``--subsample``) and reported per posture; the tables say so.

Work on one thread is timed in this process's CPU time (``time.process_time``, best of the
rounds): the two cores are shared with other work, and the time spent waiting for a core is
not the method's. Two-thread and two-process rows, and the first-call rows, are wall time. The
MuJoCo / set-up / force-sharing split comes from ``PostureBatch.timings_s`` (wall time).

BLAS threads are pinned to one (``OPENBLAS_NUM_THREADS=1`` and friends, set before numpy is
imported): on two shared cores a threaded OpenBLAS made SciPy's SLSQP 10-40x slower and erratic,
which would flatter limbsim unfairly. Process-level parallelism is measured explicitly instead.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
OBJECTIVES = ("F01", "F02", "F03")
OBJECTIVE_LABEL = {"F01": "ΣF²", "F02": "Σσ³", "F03": "Σ(F/Fmax)²"}
SEED = 20240601
LOAD_RANGE_N = (0.0, 100.0)  # weight at the end of the hand: a few % of postures cannot hold it
JOINTS = ("elbow", "wrist")  # the paper's balanced joints (the default)


# --------------------------------------------------------------------------- workload


def workload(model, n: int, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """n postures uniform in the joint ranges and n weights at the hand end (N)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.joint_ranges_rad.T
    return rng.uniform(lo, hi, size=(n, 3)), rng.uniform(*LOAD_RANGE_N, size=n)


def best_of(fn, rounds: int, cpu: bool = True) -> tuple[float, object]:
    """Smallest time of ``rounds`` calls and that call's result (the machine's noise only ever
    adds time). ``cpu``: this process's CPU time (``time.process_time``), for work on one
    thread -- the cores are shared with other work, and waiting for one is not the method's
    cost; else wall time (two threads, two processes)."""
    clock = time.process_time if cpu else time.perf_counter
    best, out = float("inf"), None
    for _ in range(rounds):
        tic = clock()
        result = fn()
        spent = clock() - tic
        if spent < best:
            best, out = spent, result
    return best, out


def parallel_capacity(pool=None) -> float:
    """Effective cores right now: 2 x (one busy loop alone) / (two at once in two processes)."""
    if pool is None:
        with multiprocessing.get_context("spawn").Pool(2) as own:
            return parallel_capacity(own)
    pool.map(_burn, [1000, 1000])  # both workers up
    one = min(pool.apply(_burn, (2_000_000,)) for _ in range(2))
    tic = time.perf_counter()
    pool.map(_burn, [2_000_000, 2_000_000])
    both = time.perf_counter() - tic
    return 2.0 * one / both


PARALLEL_MIN_CAPACITY = 1.5  # cores; below it a parallel measurement waits and retries
PARALLEL_ATTEMPTS = 4
PARALLEL_WAIT_S = 15.0
PARALLEL_WAIT_BUDGET_S = 240.0  # in all, so that a busy machine does not stretch the run
QUICK_WAIT_BUDGET_S = 0.0  # --quick never waits: it probes and records the capacity only


class _Probe:
    """Waits (up to PARALLEL_ATTEMPTS probes, ``budget_s`` in all) until two cores are free for
    a parallel row; the capacity found is recorded beside the row either way."""

    def __init__(self, budget_s: float = PARALLEL_WAIT_BUDGET_S) -> None:
        self.pool = multiprocessing.get_context("spawn").Pool(2)
        self.waited_s = 0.0
        self.budget_s = budget_s

    def wait(self) -> tuple[float, int]:
        for attempt in range(1, PARALLEL_ATTEMPTS + 1):
            capacity = parallel_capacity(self.pool)
            if (capacity >= PARALLEL_MIN_CAPACITY or attempt == PARALLEL_ATTEMPTS
                    or self.waited_s >= self.budget_s):
                return capacity, attempt
            time.sleep(PARALLEL_WAIT_S)
            self.waited_s += PARALLEL_WAIT_S
        return capacity, attempt

    def close(self) -> None:
        self.pool.close()
        self.pool.join()


def _burn(n: int) -> float:
    tic = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - tic


# --------------------------------------------------------------------------- sharing alone


def sharing_alone(model, subsample: int, batch_sizes: list[int], rounds: int) -> list[dict]:
    import daqp  # checked in main(): the `bench` extra
    import scipy.optimize

    import limbsim.sharing as sharing
    import limbsim.sharing.dual_newton as dual_newton  # FastSharing's module: patched below
    from limbsim.statics.batched import FastSharing, FastStatics, PointLoadArray

    big = max([subsample, *batch_sizes])
    q, w = workload(model, big)
    st = FastStatics(model).compute(q, [PointLoadArray.downward(w)])
    rows = st.joint_index(JOINTS)
    A_all, tau_all = st.moment_arms_m[:, rows], st.required_torque_Nm[:, rows]
    A, tau = A_all[:subsample], tau_all[:subsample]
    mus = model.muscle_parameters
    out = []
    for objective in OBJECTIVES:
        kw = dict(muscle_names=model.muscle_names, joint_names=JOINTS, fmax_N=mus.fmax_N,
                  pcsa_m2=mus.pcsa_m2, objective=objective)
        problem = sharing.ForceSharingProblem(**kw)
        fs = FastSharing(problem)
        reference = [problem.solve(A[i], tau[i]) for i in range(subsample)]
        methods = {}

        # solver time inside each call, by wrapping the numerical core
        spent = {"t": 0.0}

        def timed(fn):
            def wrapper(*a, **k):
                tic = time.process_time()
                try:
                    return fn(*a, **k)
                finally:
                    spent["t"] += time.process_time() - tic
            return wrapper

        def run_loop(solve_one, core_patch=None):
            spent["t"] = 0.0
            results = [solve_one(i) for i in range(subsample)]
            return results, spent["t"]

        minimize = scipy.optimize.minimize
        scipy.optimize.minimize = timed(minimize)
        try:
            for name, kwargs in (("SLSQP, paper (N, ftol 1e-6)", {}),
                                 ("SLSQP, converged (F/Fmax, ftol 1e-12)",
                                  dict(normalized=True, ftol=1e-12))):
                methods[name] = _time_loop(
                    lambda: run_loop(lambda i: sharing.solve_slsqp(A[i], tau[i], **kw, **kwargs)),
                    rounds)
        finally:
            scipy.optimize.minimize = minimize

        def cvxpy_loop():
            results, solver_time = [], 0.0
            for i in range(subsample):
                results.append(problem.solve(A[i], tau[i]))
                stats = problem.cvxpy_problem.solver_stats
                solver_time += stats.solve_time or 0.0
            return results, solver_time
        methods["cvxpy re-solve (DPP, Clarabel)"] = _time_loop(cvxpy_loop, rounds)

        if objective != "F02":  # DAQP solves QPs; Σσ³ is not one
            setup = problem._setup  # the weights the cvxpy objective is built from
            c = np.asarray(setup.weights) ** 2
            k = len(c)
            H = np.diag(2.0 * c)
            f = np.zeros(k)
            sense = np.concatenate([np.zeros(k, dtype=np.int32), np.full(len(JOINTS), 5, dtype=np.int32)])

            def daqp_loop():
                results, solver_time = [], 0.0
                for i in range(subsample):
                    at = A[i] * setup.fmax
                    upper = np.concatenate([np.ones(k), tau[i]])
                    lower = np.concatenate([np.zeros(k), tau[i]])
                    x, fval, flag, info = daqp.solve(H, f, at, upper, lower, sense)
                    solver_time += info["solve_time"] + info["setup_time"]
                    results.append(_Plain(setup.fmax * np.asarray(x), flag == 1, setup, at, tau[i]))
                return results, solver_time
            methods["DAQP called directly (peer)"] = _time_loop(daqp_loop, rounds)

        kernels = fs._kernels
        if kernels is not None:  # the compiled one-posture kernel (limbsim.solve.fast_one)
            fs._loaded_kernels = kernels._replace(solve_one=timed(kernels.solve_one))
            try:
                methods["limbsim fast, single (compiled)"] = _time_loop(
                    lambda: run_loop(lambda i: fs.solve(A[i], tau[i])), rounds)
            finally:
                fs._loaded_kernels = kernels
        core = dual_newton.numpy_kernels
        numpy_method = core()
        dual_newton.numpy_kernels = lambda: numpy_method._replace(
            newton=timed(numpy_method.newton))
        fs._loaded_kernels = None  # the numpy fallback (LIMBSIM_NUMBA=0, or numba missing)
        try:
            methods["limbsim fast, single (numpy)"] = _time_loop(
                lambda: run_loop(lambda i: fs.solve(A[i], tau[i])), rounds)
        finally:
            dual_newton.numpy_kernels = core
            fs._loaded_kernels = kernels

        holder = {}

        def batch_run(a, t):
            holder["batch"] = fs.solve_batch(a, t)
            return holder["batch"]
        t, res = best_of(lambda: batch_run(A, tau), rounds)
        share = res.newton_time_s / res.solve_time_s  # of the call's wall time
        methods[f"limbsim fast, batch of {subsample}"] = {
            "us": t / subsample * 1e6, "solver_us": share * t / subsample * 1e6,
            "results": [res.result(i) for i in range(subsample)]}
        slsqp_us = methods["SLSQP, paper (N, ftol 1e-6)"]["us"]
        for name, m in methods.items():
            acc = _accuracy(m.pop("results"), reference, name.startswith("limbsim"))
            out.append(dict(objective=objective, method=name, postures=subsample,
                            us_per_posture=m["us"], solver_us=m["solver_us"],
                            interface_us=m["us"] - m["solver_us"],
                            speedup_vs_slsqp_paper=slsqp_us / m["us"], **acc))
        for n in batch_sizes:
            if n <= subsample:
                continue
            t, res = best_of(lambda: fs.solve_batch(A_all[:n], tau_all[:n]), max(1, rounds // 2))
            us = t / n * 1e6
            solver_us = res.newton_time_s / res.solve_time_s * us  # its share of the wall time
            out.append(dict(objective=objective, method=f"limbsim fast, batch of {n}", postures=n,
                            us_per_posture=us, solver_us=solver_us,
                            interface_us=us - solver_us,
                            speedup_vs_slsqp_paper=slsqp_us / us,
                            failed=int(np.count_nonzero(~res.success)),
                            fallback=int(np.count_nonzero(res.fallback)),
                            max_rel_objective_error=None, max_force_error_N=None))
    return out


class _Plain:
    """A minimal result of a direct QP solve, for the accuracy table."""

    def __init__(self, forces, ok, setup, at, tau):
        self.forces_N = forces
        self.success = bool(ok)
        self.objective_value = float(np.sum((forces / setup.fmax) ** 2)) if setup.objective.name \
            == "SUM_SQUARED_NORMALIZED_FORCE" else float(np.sum(forces ** 2))
        self.solver = "DAQP"


def _time_loop(fn, rounds: int) -> dict:
    best, best_solver, results = float("inf"), 0.0, None
    for _ in range(rounds):
        tic = time.process_time()  # CPU time, as best_of
        res, solver_time = fn()
        wall = time.process_time() - tic
        if wall < best:
            best, best_solver, results = wall, solver_time, res
    n = len(results)
    return {"us": best / n * 1e6, "solver_us": best_solver / n * 1e6, "results": results}


def _accuracy(results, reference, limbsim_method: bool) -> dict:
    rel, force, failed, fallback, compared = 0.0, 0.0, 0, 0, 0
    for got, ref in zip(results, reference):
        if not getattr(got, "success", False):
            failed += 1
            continue
        if getattr(got, "solver", "") == "CLARABEL" and limbsim_method:
            fallback += 1
        if ref.success:
            compared += 1
            rel = max(rel, abs(got.objective_value - ref.objective_value) / abs(ref.objective_value))
            force = max(force, float(np.max(np.abs(got.forces_N - ref.forces_N))))
    return dict(failed=failed, fallback=fallback, compared=compared,
                max_rel_objective_error=rel if compared else None,
                max_force_error_N=force if compared else None)


# --------------------------------------------------------------------------- statics alone


def statics_alone(model, n: int, rounds: int, probe: _Probe) -> list[dict]:
    import mujoco
    import mujoco.batch

    from limbsim.statics.batched import FastStatics, PointLoadArray
    from limbsim.statics.mechanics import StaticsSolver, downward_load

    q, w = workload(model, n)
    m = model.mj_model
    d = mujoco.MjData(m)
    qpos = q @ model.coupling.T
    dense = np.zeros((m.ntendon, m.nv))
    loop_n = min(n, 2000)
    out = []

    def stage(name, body):
        t, _ = best_of(lambda: [body(i) for i in range(loop_n)], rounds)
        out.append(dict(method=name, postures=loop_n, us_per_posture=t / loop_n * 1e6))

    def fwd(i):
        d.qpos[:] = qpos[i]
        mujoco.mj_fwdPosition(m, d)

    def arms(i):
        mujoco.mju_sparse2dense(dense, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        return -(dense @ model.coupling).T

    def inverse(i):
        d.qpos[:] = qpos[i]
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)

    stage("reference loop: mj_fwdPosition", fwd)
    stage("reference loop: moment arms (sparse2dense, @ coupling)", arms)
    stage("reference loop: mj_inverse", inverse)
    ss = StaticsSolver(model)
    stage("reference loop: StaticsSolver.compute (all of the above, load torque)",
          lambda i: ss.compute(q[i], [downward_load(w[i])]))

    # the stages statics needs, called one by one, on the full and on the statics-only model
    one = FastStatics(model, chunk_size=1)
    for label, mm in (("full model", m), ("statics model", one.statics_model.mj_model)):
        dd = mujoco.MjData(mm)

        def upto_com(i, mm=mm, dd=dd):
            dd.qpos[:] = qpos[i]
            mujoco.mj_kinematics(mm, dd)
            mujoco.mj_comPos(mm, dd)

        def needed(i, mm=mm, dd=dd):
            upto_com(i)
            mujoco.mj_tendon(mm, dd)
            mujoco.mj_rne(mm, dd, 0, dd.qfrc_bias)

        stage(f"stages loop, {label}: mj_kinematics + mj_comPos + mj_tendon + mj_rne", needed)
        base = out[-1]["us_per_posture"]
        stage(f"  of which mj_kinematics + mj_comPos ({label})", upto_com)
        out.append(dict(method=f"  of which mj_tendon + mj_rne ({label}; by difference)",
                        postures=loop_n, us_per_posture=base - out[-1]["us_per_posture"]))
    stage("FastStatics.compute_one (one posture per call, load torque)",
          lambda i: one.compute_one(q[i], [downward_load(w[i])]))

    loads = [PointLoadArray.downward(w)]
    for threads in (1, 2):
        capacity = attempts = None
        if threads > 1:
            capacity, attempts = probe.wait()
        fs = FastStatics(model, threads=threads)
        full = mujoco.batch.Batch(m, nsim=fs.chunk_size, nthread=threads)
        # one full chunk of postures, repeated when the run has fewer (--quick: 2000 < 2048)
        full.bind("qpos")[:] = np.resize(qpos, (fs.chunk_size, qpos.shape[1]))
        for name in ("ten_J", "ten_length", "qfrc_bias", "xpos", "xmat", "xanchor", "xaxis"):
            full.bind(name)  # the outputs FastStatics copies out of every call
        one_thread = threads == 1  # CPU time on one thread, wall time on two
        t, _ = best_of(lambda: fs.compute(q, loads), rounds, cpu=one_thread)
        forward, _ = best_of(lambda: fs._batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL),
                             rounds, cpu=one_thread)
        forward_full, _ = best_of(lambda: full.forward(stage=mujoco.mjtStage.mjSTAGE_VEL),
                                  rounds, cpu=one_thread)
        out.append(dict(method=f"FastStatics.compute, {threads} MuJoCo thread(s)", postures=n,
                        us_per_posture=t / n * 1e6, capacity=capacity, attempts=attempts))
        out.append(dict(method=f"  of which mujoco.batch forward alone ({fs.chunk_size} postures"
                               f" per call, {threads} thread(s))", postures=fs.chunk_size,
                        us_per_posture=forward / fs.chunk_size * 1e6, capacity=capacity,
                        attempts=attempts))
        out.append(dict(method=f"  the same forward on the full model ({threads} thread(s))",
                        postures=fs.chunk_size, us_per_posture=forward_full / fs.chunk_size * 1e6,
                        capacity=capacity, attempts=attempts))
    return out


# --------------------------------------------------------------------------- end to end


_WORKER = {}


def _init_worker(objective: str) -> None:
    import limbsim
    from limbsim.solve.posture_solver import PostureSolver

    warnings.filterwarnings("ignore", category=RuntimeWarning)
    model = limbsim.load_model()
    _WORKER["solver"] = PostureSolver(model, objective=objective, backend="fast")


def _worker_solve(args) -> tuple[int, float]:
    from limbsim.statics.batched import PointLoadArray

    q, w = args
    batch = _WORKER["solver"].solve(q, [PointLoadArray.downward(w)])
    return int(np.count_nonzero(batch.success)), float(batch.timings_s["total"])


SLSQP_FORMULATIONS = (
    ("SLSQP, paper (forces in N, ftol 1e-6)", dict()),
    ("SLSQP, F/Fmax scaled (ftol 1e-6)", dict(slsqp_normalized=True)),
    ("SLSQP, F/Fmax scaled (ftol 1e-12)", dict(slsqp_normalized=True, slsqp_ftol=1e-12)),
)
CONVERGED_SHARE = 0.99
# An SLSQP formulation "converges" on a workload when it is OPTIMAL (limbsim's check: SciPy's
# success and a duality gap within 1e-6, the reference's own promise) on at least 99 % of the
# postures the cvxpy reference solves; the fastest such formulation is the fair baseline.


def _gaps(batch, reference) -> dict:
    """Success counts and relative objective gaps of a loop against the reference loop."""
    ok = reference.success
    got = batch.sharing.objective_value
    ref = reference.sharing.objective_value
    both = ok & np.isfinite(got)
    gap = np.abs(got[both] - ref[both]) / np.abs(ref[both])
    statuses = {}
    for i in range(len(batch)):
        name = batch.sharing.status(i).name
        statuses[name] = statuses.get(name, 0) + 1
    return dict(optimal=int(np.count_nonzero(batch.success)),
                optimal_where_reference=int(np.count_nonzero(batch.success & ok)),
                reference_optimal=int(np.count_nonzero(ok)), statuses=statuses,
                max_gap=float(gap.max()) if gap.size else None,
                median_gap=float(np.median(gap)) if gap.size else None)


def end_to_end(model, sizes: list[int], subsample: int, rounds: int, processes: bool,
               probe: _Probe) -> tuple[list[dict], list[dict]]:
    """The end-to-end rows, and the SLSQP baselines (one row per objective and formulation)."""
    from limbsim.statics.batched import PointLoadArray
    from limbsim.statics.mechanics import downward_load
    from limbsim.solve.posture_solver import PostureSolver, _stack

    out, baselines = [], []
    big = max(sizes)
    q_all, w_all = workload(model, max(big, subsample))
    for objective in OBJECTIVES:
        cvx = PostureSolver(model, objective=objective)
        fast = PostureSolver(model, objective=objective, backend="fast")
        fast2 = PostureSolver(model, objective=objective, backend="fast")
        os.environ["LIMBSIM_NUMBA"] = "0"
        try:
            fast_numpy = PostureSolver(model, objective=objective, backend="fast")
        finally:
            del os.environ["LIMBSIM_NUMBA"]
        loops = [(name, PostureSolver(model, objective=objective, solver="SLSQP", **kw))
                 for name, kw in SLSQP_FORMULATIONS]
        loops += [("cvxpy loop (DPP, Clarabel)", cvx),
                  ("limbsim fast, solve() per posture, compiled" if fast.problem.compiled
                   else "limbsim fast, solve() per posture (numba missing: numpy)", fast),
                  ("limbsim fast, solve() per posture, numpy fallback", fast_numpy)]

        # the loops over the first `subsample` postures, once per objective (their rate is
        # what every size's row quotes)
        n_loop = subsample
        q, w = q_all[:n_loop], w_all[:n_loop]
        rates = {}
        for name, solver in loops:
            def loop(solver=solver):
                # a plain loop of solve(), as a caller writes it (the load made per call)
                before = list(solver._timings)
                sols = [solver.solve(q[i], [downward_load(w[i])]) for i in range(n_loop)]
                return sols, [a - b for a, b in zip(solver._timings, before)]

            t, (sols, spent) = best_of(loop, max(1, rounds))
            batch = _stack(sols, solver, w, {"mujoco": spent[0], "setup": spent[1],
                                             "solver": spent[2], "reference": 0.0})
            rates[name] = (t / n_loop, batch)
        reference = rates["cvxpy loop (DPP, Clarabel)"][1]
        converged = []
        for name, _ in SLSQP_FORMULATIONS:
            per, batch = rates[name]
            g = _gaps(batch, reference)
            ok = g["optimal_where_reference"] >= CONVERGED_SHARE * g["reference_optimal"]
            baselines.append(dict(objective=objective, method=name, postures=n_loop,
                                  us_per_posture=per * 1e6, converged=ok, **g, **_split(batch)))
            if ok:
                converged.append((per, name))
        paper = rates[SLSQP_FORMULATIONS[0][0]][0]
        fair_per, fair_name = min(converged) if converged else (math.nan, "none converged")
        for row in baselines:
            if row["objective"] == objective:
                row["fair_baseline"] = row["method"] == fair_name

        def row(n, name, per, batch=None, **extra):
            d = dict(objective=objective, size=n, method=name, us_per_posture=per * 1e6,
                     postures_per_s=1.0 / per, vs_converged_slsqp=fair_per / per,
                     vs_paper_slsqp=paper / per, converged_slsqp=fair_name, **extra)
            if batch is not None:
                d.update(failed=int(np.count_nonzero(~batch.success)),
                         fallback=int(np.count_nonzero(batch.sharing.fallback)), **_split(batch))
            return d

        pool = None
        if processes:
            ctx = multiprocessing.get_context("spawn")
            tic = time.perf_counter()
            pool = ctx.Pool(2, initializer=_init_worker, initargs=(objective,))
            pool.map(_worker_solve, [(q_all[:2], w_all[:2])] * 2)  # workers ready
            startup = time.perf_counter() - tic
        try:
            for name, _ in loops:
                per, batch = rates[name]
                out.append(row("one at a time", name + f" ({n_loop} postures)", per, batch,
                               measured_postures=n_loop))
            for n in sizes:
                q, w = q_all[:n], w_all[:n]
                r = rounds if n <= 10_000 else 1
                for name, solver, threads in (("limbsim fast, solve(N) (1 thread)", fast, 1),
                                              ("limbsim fast, solve(N) (2 threads: MuJoCo "
                                               "overlapped with numpy)", fast2, 2)):
                    capacity = attempts = None
                    if threads > 1 and n > 2:
                        capacity, attempts = probe.wait()
                    t, batch = best_of(lambda: solver.solve(
                        q, [PointLoadArray.downward(w)], threads=threads), r, cpu=threads == 1)
                    label = name + (" (1-2 postures: the single path)" if n <= 2 else "")
                    out.append(row(n, label, t / n, batch, measured_postures=n,
                                   capacity=capacity, attempts=attempts))
                if pool is not None and n >= 2:
                    halves = [(q[: n // 2], w[: n // 2]), (q[n // 2:], w[n // 2:])]
                    capacity, attempts = probe.wait()
                    t, _ = best_of(lambda: pool.map(_worker_solve, halves), r, cpu=False)
                    out.append(row(n, f"limbsim fast, solve(N) (2 processes; pool start-up "
                                      f"{startup:.1f} s not included)", t / n,
                                   measured_postures=n, startup_s=startup, capacity=capacity,
                                   attempts=attempts))
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    return out, baselines


# --------------------------------------------------------------------------- first call


def first_call_child(objective: str, backend: str) -> None:
    """In this fresh process: import, build a PostureSolver, time its first and second solve
    and solve(N), then build a second solver and time the same (prints JSON)."""
    tic = time.perf_counter()
    import limbsim
    from limbsim.statics.batched import PointLoadArray
    from limbsim.statics.mechanics import downward_load
    from limbsim.solve.posture_solver import PostureSolver

    warnings.filterwarnings("ignore", category=RuntimeWarning)
    model = limbsim.load_model()
    imported = time.perf_counter() - tic
    q, w = workload(model, 200)
    row = dict(objective=objective, backend=backend, import_and_load_s=imported)
    def timed(fn):
        wall, cpu = time.perf_counter(), time.process_time()
        out = fn()
        return out, (time.perf_counter() - wall, time.process_time() - cpu)

    for which in ("first solver in the process", "second solver"):
        solver, built = timed(lambda: PostureSolver(model, objective=objective, backend=backend))
        times = [timed(lambda: solver.solve(q[k], [downward_load(w[k])]))[1]
                 for k in range(2)]  # first and second solve, on different postures
        many = [timed(lambda: solver.solve(  # on 100 other postures each
            q[2 + 100 * k:102 + 100 * k], [PointLoadArray.downward(w[2 + 100 * k:102 + 100 * k])]))[1]
            for k in range(2)]
        row[which] = dict(build_s=built, solve_first_s=times[0], solve_second_s=times[1],
                          solve_n_first_s=many[0], solve_n_second_s=many[1],
                          compiled=bool(solver.problem.compiled))
    # solve(N) first, on a third solver
    solver = PostureSolver(model, objective=objective, backend=backend)
    _, first = timed(lambda: solver.solve(q[:100], [PointLoadArray.downward(w[:100])]))
    _, second = timed(lambda: solver.solve(q[100:200],
                                                [PointLoadArray.downward(w[100:200])]))
    row["solve(N) before any solve"] = dict(first_s=first, second_s=second)
    print(json.dumps(row))


def first_call(objectives=OBJECTIVES, backends=("fast", "reference")) -> list[dict]:
    out = []
    for backend in backends:
        for objective in objectives:
            proc = subprocess.run([sys.executable, __file__, "--first-call-child", objective,
                                   backend], capture_output=True, text=True, check=True)
            out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


def _split(batch) -> dict:
    t = batch.timings_s
    n = len(batch)
    return dict(mujoco_us=t["mujoco"] / n * 1e6, setup_us=t["setup"] / n * 1e6,
                sharing_us=(t["solver"] + t["reference"]) / n * 1e6,
                reference_us=t["reference"] / n * 1e6)


# --------------------------------------------------------------------------- memory


def memory_child(n: int, objective: str, stream: bool) -> None:
    """Runs one fast batch in this (fresh) process and prints its peak RSS as JSON."""
    import limbsim
    from limbsim.statics.batched import PointLoadArray
    from limbsim.solve.posture_solver import PostureSolver

    warnings.filterwarnings("ignore", category=RuntimeWarning)
    model = limbsim.load_model()
    solver = PostureSolver(model, objective=objective, backend="fast")
    q, w = workload(model, n)
    solver.solve(q[:2], [PointLoadArray.downward(w[:2])])  # warm: imports, first chunk
    before = _rss_mb("VmRSS")
    _reset_peak()
    with tempfile.TemporaryDirectory() as tmp:
        tic = time.perf_counter()
        batch = solver.solve(q, [PointLoadArray.downward(w)], out=Path(tmp) / "r" if stream
                                  else None)
        wall = time.perf_counter() - tic
        solved = int(np.count_nonzero(batch.success))  # reads one byte per posture
        del batch
    peak = _rss_mb("VmHWM")
    inputs_mb = (q.nbytes + w.nbytes) / 2**20
    print(json.dumps(dict(size=n, objective=objective, stream=stream, rss_before_MB=before,
                          rss_peak_MB=peak, inputs_MB=inputs_mb, wall_s=wall, solved=solved)))


def _rss_mb(field: str) -> float:
    """VmRSS (now) or VmHWM (peak since the last reset) of this process, MB.

    Not ``ru_maxrss``: Linux keeps it across ``execve``, so a child started by a large parent
    reports the parent's peak.
    """
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024
    return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) / 1024


def _reset_peak() -> None:
    """Resets VmHWM to the current RSS (Linux >= 4.0: write 5 to clear_refs)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        pass


def memory(sizes: list[int], objective: str = "F02") -> list[dict]:
    out = []
    for n in sizes:
        for stream in (False, True):
            proc = subprocess.run([sys.executable, __file__, "--memory-child", str(n), objective,
                                   "stream" if stream else "memory"], capture_output=True,
                                  text=True, check=True)
            out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


# --------------------------------------------------------------------------- report


def _f(x, digits=1) -> str:
    if x is None:
        return "–"
    if isinstance(x, float) and (x != x):
        return "–"
    if isinstance(x, (int, np.integer)):
        return f"{x:,}"
    if abs(x) >= 100:
        return f"{x:,.0f}"
    return f"{x:.{digits}f}"


def _e(x) -> str:
    return "–" if x is None else f"{x:.1e}"


def _ms(x) -> str:
    """ms of a time in s, or of a (wall, CPU) pair as 'wall (CPU)'."""
    if x is None:
        return "–"
    if isinstance(x, (tuple, list)):
        return f"{x[0] * 1e3:.1f} ({x[1] * 1e3:.1f})"
    return f"{x * 1e3:.1f}"


def _end_to_end_report(meta: dict, e2e: list[dict], baselines: list[dict],
                       first: list[dict]) -> list[str]:
    lines = ["## End to end: SLSQP baselines (MuJoCo statics + SciPy SLSQP + activations)", "",
             "| objective | formulation | postures | µs / posture | OPTIMAL | of the reference's "
             "OPTIMAL | statuses | max objective gap | median gap | converges | fair baseline |",
             "|---|---|---:|---:|---:|---:|---|---:|---:|---|---|"]
    for r in baselines:
        st = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
        lines.append(f"| {r['objective']} {OBJECTIVE_LABEL[r['objective']]} | {r['method']} | "
                     f"{r['postures']:,} | {_f(r['us_per_posture'])} | {r['optimal']} | "
                     f"{r['optimal_where_reference']} of {r['reference_optimal']} | {st} | "
                     f"{_e(r['max_gap'])} | {_e(r['median_gap'])} | "
                     f"{'yes' if r['converged'] else 'no'} | "
                     f"{'**yes**' if r.get('fair_baseline') else ''} |")
    lines += ["", "The same postures and loads as every row below, through "
              "`PostureSolver(solver=\"SLSQP\")`. OPTIMAL is limbsim's check of SciPy's answer "
              "(SciPy's success and a duality gap within 1e-6, the reference's own promise; "
              "else INACCURATE); gaps are |f - f_ref| / f_ref against the cvxpy reference on "
              "postures both returned. A formulation converges when it is OPTIMAL on at least "
              f"{CONVERGED_SHARE:.0%} of the postures the reference solves; the fastest one that "
              "converges is the fair baseline of the '× vs converging SLSQP' columns, the "
              "paper's formulation (forces in N) that of '× vs paper SLSQP'.", ""]
    lines += ["## End to end: statics + force sharing + activations", "",
              "| objective | postures | method | µs / posture | postures / s | × vs converging "
              "SLSQP | × vs paper SLSQP | MuJoCo µs | set-up µs | force sharing µs | failed | "
              "free cores |",
              "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in e2e:
        size = r["size"] if isinstance(r["size"], str) else f"{r['size']:,}"
        lines.append(
            f"| {r['objective']} {OBJECTIVE_LABEL[r['objective']]} | {size} | "
            f"{r['method']} | {_f(r['us_per_posture'])} | {_f(r['postures_per_s'])} | "
            f"{_f(r['vs_converged_slsqp'])} | {_f(r['vs_paper_slsqp'])} | "
            f"{_f(r.get('mujoco_us'))} | {_f(r.get('setup_us'))} | "
            f"{_f(r.get('sharing_us'))} | {r.get('failed', '–')} | {_f(r.get('capacity'), 2)} |")
    lines += ["", "'one at a time': a loop of `PostureSolver.solve` over the first postures of "
              "the workload (`solve(N)(..., batched=False)`); the other rows batch the first N "
              "postures with `solve` of N postures. 'compiled': the dual Newton of one posture in "
              "numba (`limbsim.solve.fast_one`, the `numba` extra); 'numpy fallback': the same "
              "solver built with `LIMBSIM_NUMBA=0`. 'failed' counts postures whose load cannot "
              "be held (INFEASIBLE, with deficit and largest load from the reference's LP; most "
              "of their force-sharing time is that LP) plus, for SLSQP, postures it did not "
              "solve. Two processes: `multiprocessing` spawn pool, each worker with its own "
              "model and solver built before timing. 'free cores': the parallel capacity probed "
              "just before a "
              + (f"two-core row (it waits up to {PARALLEL_ATTEMPTS} x {PARALLEL_WAIT_S:g} s for "
                 f"{PARALLEL_MIN_CAPACITY:g}, {meta['wait_budget_s']:g} s in all; the attempts "
                 "are in results.json)." if meta["wait_budget_s"] > 0 else
                 "two-core row (--quick: measured once, never waited for)."), ""]
    lines += ["## First calls (a fresh process per row; ms of wall time, CPU time in brackets)",
              "",
              "| objective | backend | import + load model [ms] | solver | build [ms] | 1st solve "
              "[ms] | 2nd solve [ms] | 1st solve(N)(100) [ms] | 2nd [ms] | compiled |",
              "|---|---|---:|---|---:|---:|---:|---:|---:|---|"]
    for r in first:
        for which in ("first solver in the process", "second solver"):
            x = r[which]
            lines.append(f"| {r['objective']} | {r['backend']} | "
                         f"{_ms(r['import_and_load_s']) if which.startswith('first') else ''} | "
                         f"{which} | {_ms(x['build_s'])} | {_ms(x['solve_first_s'])} | "
                         f"{_ms(x['solve_second_s'])} | {_ms(x['solve_n_first_s'])} | "
                         f"{_ms(x['solve_n_second_s'])} | {'yes' if x['compiled'] else 'no'} |")
        x = r["solve(N) before any solve"]
        lines.append(f"| {r['objective']} | {r['backend']} | | third solver, solve(N) first "
                     f"| | | | {_ms(x['first_s'])} | {_ms(x['second_s'])} | |")
    lines += ["", "Each row: `python benchmarks/run.py --first-call-child OBJECTIVE BACKEND` in a "
              "new process: import limbsim and load the model, build a `PostureSolver`, time its "
              "first and second `solve` (different postures and loads) and `solve` of N postures of 100 "
              "postures (different ones each time), then the same for a second solver in the "
              "same process, and a third whose first call is `solve` of N postures. The fast backend's "
              "constructor builds the statics model and the engines and loads the compiled "
              "kernels (from numba's disk cache; the first solver of a process pays for that), "
              "so the first calls build nothing.", ""]
    return lines


def report(meta: dict, sharing: list[dict], statics: list[dict], e2e: list[dict],
           baselines: list[dict], first: list[dict], mem: list[dict]) -> str:
    lines = ["# limbsim benchmark results", "",
             f"Run {meta['date']} on {meta['machine']}, Python {meta['python']}, MuJoCo "
             f"{meta['mujoco']}, cvxpy {meta['cvxpy']}, SciPy {meta['scipy']}, NumPy "
             f"{meta['numpy']}. {meta['cpus']} CPUs; effective parallel capacity (two busy "
             f"processes against one; the cores are shared with other work): "
             f"{meta['capacity']:.2f} cores at the start, {meta['capacity_before_e2e']:.2f} "
             f"before and {meta['capacity_after_e2e']:.2f} after the end-to-end runs. BLAS "
             f"pinned to one thread. Workload: the real model "
             f"(23 muscle strings), elbow and wrist balanced, postures uniform in the joint "
             f"ranges, a weight uniform in {LOAD_RANGE_N[0]:g}-{LOAD_RANGE_N[1]:g} N at the hand "
             f"end (seed {SEED}). Times are the best of {meta['rounds']} rounds where a method "
             f"takes under a few seconds, else one run; work on one thread is timed in the "
             f"process's CPU time (`time.process_time`: waiting for a shared core is not "
             f"counted), two-thread, two-process and first-call rows in wall time. Numba "
             f"{meta.get('numba') or 'not installed'}. Command: `{meta['command']}` "
             f"({meta['elapsed_s']:.0f} s in all).", ""]
    lines += ["## Force sharing alone (the same (A, τ) for every method)", "",
              "| objective | method | postures | µs / posture | of which solver | "
              "× faster than SLSQP (paper) | failed | fell back | max rel. objective error | "
              "max force error [N] |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in sharing:
        lines.append(f"| {r['objective']} {OBJECTIVE_LABEL[r['objective']]} | {r['method']} | "
                     f"{r['postures']:,} | {_f(r['us_per_posture'])} | {_f(r['solver_us'])} | "
                     f"{_f(r['speedup_vs_slsqp_paper'])} | {r['failed']} | {r.get('fallback', 0)} | "
                     f"{_e(r['max_rel_objective_error'])} | {_e(r['max_force_error_N'])} |")
    lines += ["", "Errors are against the cvxpy/Clarabel reference (polished), on postures both "
              "solved; 'failed' counts postures the method did not solve (SLSQP stops with an "
              "error; an infeasible load also counts). 'of which solver': SLSQP inside "
              "`scipy.optimize.minimize`, cvxpy Clarabel's own solve time, DAQP's setup+solve, "
              "limbsim the Newton iterations; the rest is validation, parameter application, "
              "interface and result assembly (for the batches: the Newton sweeps' share of the call's "
              "wall time, applied to its CPU time). 'fell back': postures limbsim handed to the "
              "cvxpy reference.", ""]
    lines += ["## Statics (MuJoCo) per posture", "",
              "| method | postures | µs / posture | free cores |", "|---|---:|---:|---:|"]
    for r in statics:
        lines.append(f"| {r['method']} | {r['postures']:,} | {_f(r['us_per_posture'], 2)} | "
                     f"{_f(r.get('capacity'), 2)} |")
    lines += ["", "FastStatics runs on the statics-only model of `limbsim.statics.statics_model` (no "
              "actuators, no bone geoms, no via points fixed in one body; checked equal to the "
              "full model when built). 'stages loop' calls the four stages statics needs from "
              "Python, one posture at a time; `mujoco.batch` runs the whole position and "
              "velocity stages (`mjSTAGE_VEL`) in C.",
              ""]
    lines += _end_to_end_report(meta, e2e, baselines, first)
    lines += ["## Peak memory (fast batch, Σσ³, fresh process per row)", "",
              "| postures | results | RSS before [MB] | peak RSS [MB] | growth [MB] | inputs [MB] | "
              "wall [s] |", "|---:|---|---:|---:|---:|---:|---:|"]
    for r in mem:
        lines.append(f"| {r['size']:,} | {'streamed to .npy files' if r['stream'] else 'in memory'}"
                     f" | {r['rss_before_MB']:.0f} | {r['rss_peak_MB']:.0f} | "
                     f"{r['rss_peak_MB'] - r['rss_before_MB']:.0f} | {r['inputs_MB']:.1f} | "
                     f"{r['wall_s']:.2f} |")
    lines += ["", "Streamed results go to disk chunk by chunk (2048 postures) and are read back "
              "memory-mapped; the inputs (angles and loads, 32 bytes per posture) are the only "
              "per-posture memory the caller holds.", ""]
    return "\n".join(lines)


def _numba_version() -> str | None:
    try:
        import numba
    except ImportError:
        return None
    return numba.__version__


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 100, 10_000])
    p.add_argument("--subsample", type=int, default=None,
                   help="postures for the per-posture loops (default 300; --quick 60)")
    p.add_argument("--rounds", type=int, default=None, help="repeats, best taken (default 3)")
    p.add_argument("--quick", action="store_true", help="small sizes and subsamples")
    p.add_argument("--no-processes", action="store_true",
                   help="skip the 2-process runs (--quick skips them too)")
    p.add_argument("--out", type=Path, default=None,
                   help="Markdown report; the JSON goes beside it (default "
                        "benchmarks/results.md, with --quick benchmarks/results_quick.md so "
                        "that a quick run never replaces the full run's tables)")
    p.add_argument("--memory-child", nargs=3, metavar=("N", "OBJECTIVE", "MODE"),
                   help=argparse.SUPPRESS)
    p.add_argument("--first-call-child", nargs=2, metavar=("OBJECTIVE", "BACKEND"),
                   help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    try:
        import daqp  # noqa: F401  (the peer timed in sharing_alone)
    except ImportError:
        p.error("DAQP is not installed; the benchmarks time it as a peer of limbsim's QP solver. "
                'Install the benchmark extra: pip install -e ".[bench]"')
    if args.out is None:
        args.out = HERE / ("results_quick.md" if args.quick else "results.md")
    if args.first_call_child:
        first_call_child(*args.first_call_child)
        return 0
    if args.memory_child:
        n, objective, mode = args.memory_child
        memory_child(int(n), objective, mode == "stream")
        return 0
    sizes = args.sizes
    subsample = args.subsample or (60 if args.quick else 300)
    rounds = args.rounds or (2 if args.quick else 3)
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    started = time.perf_counter()

    import cvxpy
    import mujoco
    import scipy

    import limbsim

    model = limbsim.load_model()
    probe = _Probe(QUICK_WAIT_BUDGET_S if args.quick else PARALLEL_WAIT_BUDGET_S)
    capacity = parallel_capacity(probe.pool)
    print(f"effective parallel capacity: {capacity:.2f} cores", flush=True)
    sharing = sharing_alone(model, subsample, [s for s in sizes if s > subsample], rounds)
    print("sharing alone done", flush=True)
    statics = statics_alone(model, min(max(sizes), 20_000) if not args.quick else 2000, rounds,
                            probe)
    print("statics done", flush=True)
    capacity_before_e2e = parallel_capacity(probe.pool)
    e2e, baselines = end_to_end(model, sizes, subsample, rounds,
                                processes=not (args.no_processes or args.quick), probe=probe)
    capacity_after_e2e = parallel_capacity(probe.pool)
    probe.close()
    print(f"end to end done (capacity {capacity_before_e2e:.2f} before, "
          f"{capacity_after_e2e:.2f} after)", flush=True)
    first = first_call(backends=("fast",) if args.quick else ("fast", "reference"))
    print("first calls done", flush=True)
    mem = memory([max(sizes)] if args.quick else sorted({s for s in sizes if s >= 100}))
    meta = dict(date=time.strftime("%Y-%m-%d %H:%M"), machine=platform.platform(),
                python=platform.python_version(), mujoco=mujoco.__version__,
                cvxpy=cvxpy.__version__, scipy=scipy.__version__, numpy=np.__version__,
                cpus=os.cpu_count(), capacity=capacity, rounds=rounds, numba=_numba_version(),
                wait_budget_s=probe.budget_s,
                capacity_before_e2e=capacity_before_e2e, capacity_after_e2e=capacity_after_e2e,
                command="python benchmarks/run.py " + " ".join(argv if argv is not None
                                                                else sys.argv[1:]),
                elapsed_s=time.perf_counter() - started)
    text = report(meta, sharing, statics, e2e, baselines, first, mem)
    print(text)
    args.out.write_text(text + "\n")
    args.out.with_suffix(".json").write_text(json.dumps(
        dict(meta=meta, sharing_alone=sharing, statics=statics, end_to_end=e2e,
             slsqp_baselines=baselines, first_call=first, memory=mem),
        indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
