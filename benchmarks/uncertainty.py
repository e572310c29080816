"""Monte Carlo over a grid of postures: one core vs a Dask LocalCluster of 2 workers, one run.

Usage::

    python benchmarks/uncertainty.py            # 64 samples x 100 x 100 postures, ~3-5 minutes
    python benchmarks/uncertainty.py --quick    # 16 samples x 20 x 20, into results_uncertainty_quick.md

It needs the ``dask`` extra (``pip install -e ".[dask]"``). The same study
(:func:`limbsim.studies.uncertainty.study.monte_carlo`: F02, paper bounds, elbow and wrist balanced, 19.6 N
down at the end of the hand, strength along the same direction) runs

* in this process (``executor=None``: one core),
* on limbsim's kind of local pool, a ``ProcessPoolExecutor`` of 2 spawned processes,
* on ``dask.distributed.LocalCluster(n_workers=2, threads_per_worker=1)`` via
  ``Client.get_executor()`` (loopback only, no dashboard),

and the results are compared bit for bit. Wall-clock speed-ups are ratios of runs made one
after the other in this one run; CPU seconds (this process and its children) are reported
beside them, and one sample's CPU time inside a Dask worker beside the same here. A pool's
time includes its workers' first task, which loads the model (the per-process cache of
:mod:`limbsim.studies.executors`); the cluster's start-up is timed apart. BLAS threads are pinned to
one, as in ``benchmarks/run.py``. The machine has 2 cores shared with other work (the load
average is reported), so 2 workers cannot reach a speed-up of 2 here, and the numbers vary
between runs.

The settling plot of the one-core run goes to ``renders/mc_settling.png`` (full run only;
``--plot-only`` runs the one-core study and the plot alone: the same seed gives the same
samples and the same picture).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from multiprocessing import get_context  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def posture_grid(n: int) -> np.ndarray:
    """n x n postures: shoulder -60..180°, elbow 0..150°, wrist 0 (joint angles, rad)."""
    s, e = np.meshgrid(np.radians(np.linspace(-60.0, 180.0, n)),
                       np.radians(np.linspace(0.0, 150.0, n)), indexing="ij")
    return np.column_stack([s.ravel(), e.ravel(), np.zeros(s.size)])


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True)
               for k in ("strength_N", "objective_value", "max_activation", "forces_N",
                         "parameters")) and np.array_equal(a.status, b.status)


def children_cpu_s() -> float:
    """CPU seconds (user + system) of every finished child process (and of the children they
    waited for: a Dask nanny's worker)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def sample_cpu_s(study, q, row, repeats: int = 3) -> float:
    """The least thread CPU time of one sample (the solvers already built), s: in the process
    that calls it, whatever else the machine runs."""
    from limbsim.studies.uncertainty import driver  # the one driver's task: one sample

    driver._solve_sample(study, q, row)
    best = math.inf
    for _ in range(repeats):
        tic = time.thread_time()
        driver._solve_sample(study, q, row)
        best = min(best, time.thread_time() - tic)
    return best


def settling_plot(result, q: np.ndarray) -> None:
    """renders/mc_settling.png: the bands at the grid postures nearest (0, 60, 0)°,
    (0, 90, 0)° and (0, 120, 0)°."""
    from limbsim.studies.uncertainty.study import plot_settling

    picks = [int(np.argmin(np.linalg.norm(np.degrees(q) - np.array(p), axis=1)))
             for p in ((0, 60, 0), (0, 90, 0), (0, 120, 0))]
    plot_settling(result, ROOT / "renders" / "mc_settling.png", postures=picks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="16 samples, 20 x 20 postures")
    parser.add_argument("--grid", type=int, default=None, help="postures per axis (default 100)")
    parser.add_argument("--samples", type=int, default=None, help="default 64")
    parser.add_argument("--plot-only", action="store_true",
                        help="only the one-core study and renders/mc_settling.png")
    args = parser.parse_args()
    grid = args.grid or (20 if args.quick else 100)
    samples = args.samples or (16 if args.quick else 64)

    import distributed

    import limbsim
    from limbsim.model.reference import ModelReference
    from limbsim.sharing import Bounds, Objective
    from limbsim.studies.uncertainty import study as uncertainty
    from limbsim.studies.uncertainty.study import monte_carlo

    model = limbsim.load_model()
    q = posture_grid(grid)
    study = dict(load_N=19.6, samples=samples, seed=2026, objective="F02")
    print(f"{samples} samples x {len(q)} postures = {samples * len(q)} solves per run", flush=True)
    load_before = os.getloadavg()

    tic, cpu = time.perf_counter(), time.process_time()
    local = monte_carlo(model, q, **study)
    t_one, c_one = time.perf_counter() - tic, time.process_time() - cpu
    print(f"one core: {t_one:.1f} s ({c_one:.1f} CPU s)", flush=True)
    if not args.quick:
        settling_plot(local, q)
    if args.plot_only:
        return

    tic, cpu, kids = time.perf_counter(), time.process_time(), children_cpu_s()
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        pooled = monte_carlo(model, q, **study, executor=pool)
    t_pool = time.perf_counter() - tic
    c_pool = children_cpu_s() - kids + time.process_time() - cpu
    print(f"process pool of 2: {t_pool:.1f} s ({c_pool:.1f} CPU s)", flush=True)

    # the probe: one sample's CPU time inside a Dask worker and here (both warm)
    dists = uncertainty.ParameterDistributions()
    varied = dists.varied(model.muscle_names)
    row = np.array([d.median() for _, d in varied])
    probe = uncertainty._Study(
        objective=Objective.SUM_CUBED_STRESS, bounds=Bounds.PAPER, balanced=("elbow", "wrist"),
        load_site="hand_end", load_direction=(0.0, 0.0, -1.0), load_N=19.6,
        parameter_names=tuple(n for n, _ in varied), model=ModelReference.of(model))

    def on_dask(environ: dict | None):
        """(result, wall s, CPU s, start s, probe CPU s) on a fresh 2-worker LocalCluster;
        ``environ``: the workers' environment instead of Dask's default pre-spawn-environ."""
        import dask

        config = {} if environ is None else {"distributed.nanny.pre-spawn-environ": environ}
        # a nanny also sets its pre-spawn-environ in this process's os.environ, where the next
        # cluster's workers would inherit it: start each cluster from this process's own
        for name in set(default_environ) - set(own_environ):
            os.environ.pop(name, None)
        kids, cpu0 = children_cpu_s(), time.process_time()
        with dask.config.set(config):
            tic = time.perf_counter()
            cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                               processes=True, host="127.0.0.1",
                                               dashboard_address=None)
            client = distributed.Client(cluster)
            started = time.perf_counter() - tic
            try:
                tic = time.perf_counter()
                result = monte_carlo(model, q, **study, executor=client.get_executor())
                wall = time.perf_counter() - tic
                in_worker = client.submit(sample_cpu_s, probe, q, row, pure=False).result()
            finally:
                client.close()
                cluster.close()
        return result, wall, children_cpu_s() - kids + time.process_time() - cpu0, started, \
            in_worker

    import dask

    default_environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    own_environ = {k: os.environ[k] for k in default_environ if k in os.environ}
    on_dask_default, t_dask, c_dask, t_start, in_worker = on_dask(None)
    print(f"Dask LocalCluster (2 workers): {t_dask:.1f} s ({c_dask:.1f} CPU s)", flush=True)
    kept = {k: v for k, v in default_environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    on_dask_untrimmed, t_dask2, c_dask2, t_start2, in_worker2 = on_dask(kept)
    print(f"Dask without MALLOC_TRIM_THRESHOLD_: {t_dask2:.1f} s ({c_dask2:.1f} CPU s)",
          flush=True)
    here = sample_cpu_s(probe, q, row)
    load_after = os.getloadavg()
    print(f"one sample's CPU: {here:.2f} s here, {in_worker:.2f} s / {in_worker2:.2f} s in a "
          f"Dask worker", flush=True)

    bands = local.bands()
    width = bands.strength_N[2] - bands.strength_N[0]
    rel_width = width / bands.strength_N[1]
    held = bands.held_fraction
    lines = [
        "# Monte Carlo benchmark: one core vs Dask LocalCluster (2 workers)",
        "",
        f"Made by `python benchmarks/uncertainty.py{' --quick' if args.quick else ''}` on "
        f"{platform.machine()} with {os.cpu_count()} cores shared with other work: load "
        f"average {load_before[0]:.1f} at the start, {load_after[0]:.1f} at the end (Python "
        f"{platform.python_version()}, limbsim {limbsim.__version__}, dask "
        f"{distributed.__version__}).",
        "",
        f"Study: `monte_carlo(model, q, load_N=19.6, samples={samples}, seed=2026, "
        f"objective=\"F02\")`, paper bounds, elbow and wrist balanced, 19.6 N down at "
        f"hand_end; {grid} x {grid} = {len(q)} postures (shoulder -60..180°, elbow 0..150°, "
        f"wrist 0); per posture and sample: strength (largest holdable load), effort "
        f"(objective, largest activation) and 23 forces; {samples * len(q)} posture solves "
        f"per run. Default distributions (`limbsim.studies.uncertainty.study.SOURCES`).",
        "",
        "| run | wall-clock [s] | speed-up vs one core | CPU [s] | same bits as one core |",
        "|---|---:|---:|---:|---|",
        f"| one core (`executor=None`) | {t_one:.1f} | 1.00 | {c_one:.1f} | - |",
        f"| ProcessPoolExecutor, 2 spawned processes | {t_pool:.1f} | {t_one / t_pool:.2f} | "
        f"{c_pool:.1f} | {'yes' if same(pooled, local) else 'NO'} |",
        f"| Dask LocalCluster, 2 workers x 1 thread (`Client.get_executor()`), Dask's "
        f"default worker environment | {t_dask:.1f} | {t_one / t_dask:.2f} | {c_dask:.1f} | "
        f"{'yes' if same(on_dask_default, local) else 'NO'} |",
        f"| the same, workers without `MALLOC_TRIM_THRESHOLD_` | {t_dask2:.1f} | "
        f"{t_one / t_dask2:.2f} | {c_dask2:.1f} | "
        f"{'yes' if same(on_dask_untrimmed, local) else 'NO'} |",
        "",
        f"CPU is user + system time of this process and of the pool's or cluster's processes "
        f"(for Dask including its start, {t_start:.1f} s and {t_start2:.1f} s of wall-clock not "
        f"in the table, and the probe below). The pools' times include each worker's first "
        f"task, which loads the model once per process. One sample ({len(q)} postures) took "
        f"{here:.2f} CPU s in this process, {in_worker:.2f} CPU s in a Dask worker started "
        f"with Dask's default environment ({default_environ}) and {in_worker2:.2f} CPU s in "
        f"one started without `MALLOC_TRIM_THRESHOLD_` (thread time, best of 3, solvers "
        f"built). Setting that variable turns off glibc's dynamic mmap threshold (mallopt(3)), "
        f"so each of numpy's large temporaries is mapped and unmapped again: more page faults "
        f"and system time. On a cluster, start the workers without it (Dask config "
        f"`distributed.nanny.pre-spawn-environ`). Per posture solve on one core: "
        f"{1e6 * c_one / (samples * len(q)):.0f} µs of CPU, {1e6 * t_one / (samples * len(q)):.0f}"
        f" µs of wall-clock (statics, F02 force sharing, strength and activations).",
        "",
        "What the study found (one-core run): the 5-95 % band of strength, relative to its "
        f"median, is {np.nanmin(rel_width):.2f}..{np.nanmax(rel_width):.2f} over the postures "
        f"(median {np.nanmedian(rel_width):.2f}); the 19.6 N load is held in "
        f"{100 * np.mean(held == 1):.0f} % of the postures in every sample "
        f"(lowest share of samples {held.min():.2f}).",
        "",
    ]
    name = "results_uncertainty_quick.md" if args.quick else "results_uncertainty.md"
    (HERE / name).write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
