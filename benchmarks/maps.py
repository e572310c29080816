"""Benchmark of the workspace maps (limbsim.studies.maps.study): a 100 x 100 strength and effort map on one
core against a Dask LocalCluster of 2 worker processes, and the memory of a map as the number
of cells grows. Ratios in one run; writes benchmarks/results_maps.md.

    .venv/bin/pip install -e ".[maps,dask]"
    .venv/bin/python benchmarks/maps.py            # about two minutes here
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core means one core (as benchmarks/run.py)

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from pathlib import Path


import limbsim
from limbsim.studies.maps import study as maps
from limbsim.ik import ArmIK

HERE = Path(__file__).resolve().parent
LOAD_N = 19.6


def _burn(n: int) -> float:
    tic = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - tic


def free_cores() -> float:
    """Effective cores right now: 2 x (one busy loop alone) / (two at once in two processes),
    as benchmarks/run.py probes them."""
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_burn, [1000, 1000])
        one = min(pool.apply(_burn, (2_000_000,)) for _ in range(2))
        tic = time.perf_counter()
        pool.map(_burn, [2_000_000, 2_000_000])
        return 2.0 * one / (time.perf_counter() - tic)


def square(n: int):
    """(step, x_m, z_m) of an n x n grid over the reach around the shoulder."""
    ik = ArmIK(limbsim.load_model())
    reach = ik.reach_m(0.0)[1]
    step = 2 * reach / (n - 1)
    sx, sz = ik.shoulder_m[0], ik.shoulder_m[2]
    return step, (sx - reach, sx + reach + 1e-12), (sz - reach, sz + reach + 1e-12)


def run(kind: str, n: int, executor, out=None):
    step, x_m, z_m = square(n)
    tic = time.perf_counter()
    if kind == "strength":
        ds = maps.strength_map(step, x_m=x_m, z_m=z_m, executor=executor, out=out)
    else:
        ds = maps.effort_map(LOAD_N, step, x_m=x_m, z_m=z_m, executor=executor, out=out)
    seconds = time.perf_counter() - tic
    assert ds.sizes["x"] == n and ds.sizes["z"] == n, ds.sizes
    return ds, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="cells per side (default 100)")
    parser.add_argument("--out", default=str(HERE / "results_maps.md"))
    args = parser.parse_args()
    import distributed
    import xarray as xr

    n = args.n
    load = os.getloadavg()
    lines = [f"# Workspace maps: {n} x {n} cells, one core vs a Dask LocalCluster",
             "",
             f"Run {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC by `benchmarks/maps.py` on "
             f"{platform.machine()} ({os.cpu_count()} cores, shared), Python "
             f"{platform.python_version()}, limbsim {limbsim.__version__}, dask "
             f"{distributed.__version__}. Effort: {LOAD_N} N down at `hand_end`, F02, paper "
             f"bounds; strength: the largest load straight down (one HiGHS LP per reachable "
             f"cell). Wrist at 0; default chunks of {maps.DEFAULT_CHUNK_CELLS} cells. BLAS "
             f"pinned to one thread. Load average at the start: {load[0]:.2f} (1 min).",
             ""]
    # warm the one-process engine (model, IK, solver) so that both sides start built
    with ThreadPoolExecutor(max_workers=1) as one:
        run("effort", 10, one)
        rows = []
        results = {}
        for kind in ("strength", "effort"):
            ds, t1 = run(kind, n, one)
            results[kind] = ds
            rows.append([kind, int((ds.status.values == 0).sum()), t1])
    # wait (up to 4 probes, 15 s apart) for two free cores, as benchmarks/run.py does
    for attempt in range(4):
        cores_before = free_cores()
        if cores_before >= 1.5:
            break
        time.sleep(15.0)
    tic = time.perf_counter()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        start = time.perf_counter() - tic
        ex = client.get_executor()
        for row in rows:
            kind = row[0]
            ds, cold = run(kind, n, ex)  # the first tasks build each worker's engine
            _, warm = run(kind, n, ex)
            xr.testing.assert_equal(ds.drop_attrs(), results[kind].drop_attrs())
            row += [cold, warm]
    cores_after = free_cores()
    lines += ["| map | cells held | one core [s] | Dask 2 workers, first run [s] | "
              "Dask 2 workers, again [s] | speedup (again) |",
              "|---|---:|---:|---:|---:|---:|"]
    for kind, held, t1, cold, warm in rows:
        lines.append(f"| {kind} | {held} of {n * n} | {t1:.2f} | {cold:.2f} | {warm:.2f} | "
                     f"{t1 / warm:.2f}x |")
    lines += ["", f"Free cores probed just before and after the Dask runs (two busy loops in two "
                  f"processes against one; the run waits up to 4 probes 15 s apart for 1.5): "
                  f"{cores_before:.2f} (probe {attempt + 1}) and {cores_after:.2f}; a speedup "
                  f"cannot exceed them.",
              "", f"Starting the LocalCluster took {start:.1f} s (not in the times). The first "
                  "run on the cluster includes each worker building its model, IK and solver "
                  "(once per process, cached by the settings). Both Dask maps were checked equal "
                  "to the one-core maps (`xarray.testing.assert_equal`).", ""]
    # memory: peak traced allocations of a one-process map as the grid grows
    lines += ["## Memory in the number of cells", "",
              "Peak of Python's traced allocations (`tracemalloc`) while one process computes "
              "an effort map (chunks of 400 cells, parts written to disk), and the size of the "
              "finished Dataset:", "",
              "| cells | peak traced [MB] | Dataset [MB] | peak - Dataset [MB] |",
              "|---:|---:|---:|---:|"]
    import tempfile

    with ThreadPoolExecutor(max_workers=1) as one:
        for side in (25, 50, 100, 141):
            with tempfile.TemporaryDirectory() as tmp:
                tracemalloc.start()
                ds, _ = run("effort", side, one, out=tmp)
                peak = tracemalloc.get_traced_memory()[1]
                tracemalloc.stop()
            lines.append(f"| {side * side} | {peak / 1e6:.1f} | {ds.nbytes / 1e6:.2f} | "
                         f"{(peak - ds.nbytes) / 1e6:.1f} |")
    lines += ["", "What grows with the cells is the map itself (the Dataset: 61 numbers per "
                  "cell, each string's force and activation included); the working memory "
                  "beside it (one chunk's solve, one part file read at a time) is the last "
                  "column.", ""]
    load = os.getloadavg()
    lines += [f"Load average at the end of the run: {load[0]:.2f} (1 min), {load[1]:.2f} "
              f"(5 min), on {os.cpu_count()} cores shared with other work.", ""]
    Path(args.out).write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
