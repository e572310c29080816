"""Any concurrent.futures.Executor runs solve_batch and solve(N): equal to one process.

The Dask tests run on a dask.distributed LocalCluster of 2 worker processes with 1 thread each
(the ``dask`` extra), on loopback only.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import importlib.util
import os
import threading
import types
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import limbsim
from limbsim.studies import executors
from limbsim.studies.batch.study import BatchWorkerDied, solve_batch

MODEL = limbsim.load_model()
POSTURES = np.radians([[0, 90, 0], [0, 60, 10], [0, 120, -20], [10, 30, 0], [20, 100, 30],
                       [-10, 45, -40], [40, 140, 0]])
GRID = np.column_stack([np.zeros(300), np.linspace(0.05, 2.5, 300), np.linspace(-1, 1, 300)])
GRID_LOADS = [limbsim.PointLoadArray.downward(np.linspace(0.0, 60.0, 300))]


def _batch(**kwargs):
    return solve_batch(POSTURES, loads=(0.0, 30.0), objectives=("F02", "F01"), progress=False,
                       **kwargs)


ONE_PROCESS = _batch().table


def _same_batch(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def _same_posture_batch(a, b) -> None:
    assert len(a) == len(b)
    for name in ("forces_N", "activations", "max_load_N"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.success.tolist() == b.success.tolist()


# --------------------------------------------------------------------------- plumbing


def test_cached_builds_once_per_settings_and_thread() -> None:
    built = []

    def build():
        built.append(1)
        return object()

    key = ("test", "settings-a")
    first = executors.cached(key, build)
    assert executors.cached(key, build) is first and len(built) == 1
    other = executors.cached(("test", "settings-b"), build)
    assert other is not first and len(built) == 2
    seen = []
    t = threading.Thread(target=lambda: seen.append(executors.cached(key, build)))
    t.start()
    t.join()
    assert seen[0] is not first and len(built) == 3  # another thread: its own object


def test_a_non_executor_is_refused_naming_its_type() -> None:
    with pytest.raises(TypeError, match="concurrent.futures.Executor.*got int"):
        _batch(executor=3)
    with pytest.raises(TypeError, match="got str"):
        limbsim.PostureSolver(MODEL).solve(POSTURES, executor="dask")


def test_executor_died_tells_a_lost_worker_from_a_task_error() -> None:
    assert executors.executor_died(BrokenProcessPool("gone"))
    assert executors.executor_died(concurrent.futures.CancelledError())

    class KilledWorker(Exception):  # Dask's is matched by name: limbsim does not import Dask
        pass

    assert executors.executor_died(KilledWorker("worker died three times"))
    assert not executors.executor_died(ValueError("a bad angle"))
    assert not executors.executor_died(ZeroDivisionError())


def test_run_in_order_keeps_order_and_bounds_the_tasks_in_flight() -> None:
    submitted = []

    class Recording(ThreadPoolExecutor):
        def submit(self, fn, *args, **kwargs):
            submitted.append(args[0])
            return super().submit(fn, *args, **kwargs)

    with Recording(max_workers=3) as pool:
        solved = executors.run_in_order(pool, lambda x: x * x, ((i,) for i in range(20)), 4)
        got = []
        for args, future in solved:
            got.append(future.result())
            assert len(submitted) <= len(got) + 4
    assert got == [i * i for i in range(20)]


# --------------------------------------------------------------------------- the caller's pools


def test_solve_batch_on_a_thread_pool_equals_one_process() -> None:
    with ThreadPoolExecutor(max_workers=2) as pool:
        _same_batch(_batch(executor=pool, chunk_size=3).table, ONE_PROCESS)
        _same_batch(_batch(executor=pool, processes=1, chunk_size=1).table, ONE_PROCESS)


def test_solve_batch_and_solve_of_n_postures_on_a_process_pool_equal_one_process() -> None:
    solver = limbsim.PostureSolver(MODEL, objective="F02", backend="fast")
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        _same_batch(_batch(executor=pool, chunk_size=4).table, ONE_PROCESS)
        _same_posture_batch(solver.solve(GRID, GRID_LOADS, executor=pool, chunk_size=64),
                            solver.solve(GRID, GRID_LOADS))
    assert not pool._processes  # limbsim shut nothing down before the `with` did


def test_a_solver_with_other_muscle_curves_is_rebuilt_with_them() -> None:
    """Every setting reaches the worker's solver: under physiological bounds the curves change
    the answer, and the executor's batch equals this process's."""
    solver = limbsim.PostureSolver(MODEL, objective="F03", bounds="physiological",
                                   curves="millard", backend="fast")
    paper = limbsim.PostureSolver(MODEL, objective="F03", bounds="physiological", backend="fast")
    here = solver.solve(GRID[:40], [limbsim.PointLoadArray.downward(np.full(40, 10.0))])
    assert np.nanmax(np.abs(here.forces_N - paper.solve(
        GRID[:40], [limbsim.PointLoadArray.downward(np.full(40, 10.0))]).forces_N)) > 1e-3
    with ThreadPoolExecutor(max_workers=2) as pool:
        _same_posture_batch(solver.solve(GRID[:40], [limbsim.PointLoadArray.downward(
            np.full(40, 10.0))], executor=pool, chunk_size=10), here)


def test_solve_of_n_postures_on_an_executor_streams_to_a_folder(tmp_path: Path) -> None:
    solver = limbsim.PostureSolver(MODEL, objective="F01", backend="fast")
    with ThreadPoolExecutor(max_workers=2) as pool:
        streamed = solver.solve(GRID, GRID_LOADS, executor=pool, chunk_size=50,
                                     out=tmp_path / "out")
    _same_posture_batch(streamed, solver.solve(GRID, GRID_LOADS))
    assert (tmp_path / "out" / "messages.json").exists()


def test_a_model_changed_in_memory_is_refused_by_a_worker() -> None:
    m = limbsim.load_model()
    muscles = dataclasses.replace(m.muscle_parameters, fmax_N=m.muscle_parameters.fmax_N * 1.5)
    changed = m.replaced(package=m.package.replaced(muscle_parameters=muscles))
    solver = limbsim.PostureSolver(changed, objective="F02")
    with ThreadPoolExecutor(max_workers=1) as pool:
        with pytest.raises(ValueError, match="loads as another model in this worker"):
            solver.solve(POSTURES, [limbsim.downward_load(10.0)], executor=pool)


@pytest.mark.skipif(importlib.util.find_spec("myo_sim") is None,
                    reason='MyoSuite models need the myo extra: pip install -e ".[myo]"')
def test_solve_of_n_postures_of_a_mujoco_model_on_a_process_pool_equals_one_process() -> None:
    """A PostureSolver of MuJoCo's muscles (myoElbow) rebuilt in each worker from its name
    (SolverSettings.of): the executor's batch equals this process's, with the call's check."""
    elbow = limbsim.load_model("myoelbow")
    postures = [{"r_elbow_flex": v} for v in np.linspace(0.1, 2.2, 7)]
    loads = [limbsim.PointLoad("wrist", (0.0, 0.0, -15.0))]
    solvers = [limbsim.PostureSolver(elbow, objective="F02"),
               limbsim.PostureSolver(elbow, objective="F01", backend="fast")]
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        for solver in solvers:
            here = solver.solve(postures, loads)
            there = solver.solve(postures, loads, executor=pool, chunk_size=3)
            _same_posture_batch(there, here)
            np.testing.assert_array_equal(there.postures, here.postures)
            np.testing.assert_array_equal(there.max_abs_balance_Nm, here.max_abs_balance_Nm)
            assert np.isfinite(here.max_abs_balance_Nm).all()  # MuJoCo's check ran in the workers
        unchecked = solvers[0].solve(postures, loads, executor=pool, chunk_size=4, check=False)
    _same_posture_batch(unchecked, solvers[0].solve(postures, loads, check=False))
    assert np.isnan(unchecked.max_abs_balance_Nm).all()  # check=False reached the workers


def test_a_mujoco_model_in_memory_is_refused_with_an_executor() -> None:
    import mujoco
    from side_arm import ARM_XML  # tests/side_arm.py: a two-segment arm with muscles

    solver = limbsim.PostureSolver(limbsim.load_model(mujoco.MjSpec.from_string(ARM_XML)))
    with ThreadPoolExecutor(max_workers=1) as pool:
        with pytest.raises(ValueError, match=r"the given MjSpec exists only in this process.*Save "
                                             r"it as an MJCF file"):
            solver.solve([{"elbow": 0.5}, {"elbow": 1.0}], executor=pool)


class _DiesAfter(Executor):
    """A thread pool that loses its workers after ``n`` tasks: later futures fail as a broken
    pool's (or a Dask KilledWorker's) do."""

    def __init__(self, n: int, error: BaseException) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1)
        self._left = n
        self._error = error

    def submit(self, fn, *args, **kwargs):
        if self._left > 0:
            self._left -= 1
            return self._pool.submit(fn, *args, **kwargs)
        future: Future = Future()
        future.set_exception(self._error)
        return future

    def shutdown(self, wait=True, **kwargs):
        self._pool.shutdown(wait=wait)


def _killed_worker() -> BaseException:
    try:
        from distributed.scheduler import KilledWorker
    except ImportError:  # without the dask extra: a stand-in of the same name
        return type("KilledWorker", (Exception,), {})("limbsim-task")
    try:
        worker = types.SimpleNamespace(address="tcp://127.0.0.1:1")  # a WorkerState's address
        return KilledWorker("limbsim-task", worker, 3)
    except TypeError:  # another signature
        return KilledWorker("limbsim-task")


@pytest.mark.parametrize("error", [BrokenProcessPool("a worker was killed"), _killed_worker()],
                         ids=["broken-pool", "dask-killed-worker"])
def test_an_executor_that_dies_keeps_the_finished_chunks_and_a_rerun_completes(
        tmp_path: Path, error: BaseException) -> None:
    out = tmp_path / "r.csv"
    dying = _DiesAfter(3, error)
    with pytest.raises(BatchWorkerDied, match=r"of the executor was lost.*kept \(in the out file.s working copy, or with executor= in the <out>\.parts folder\)"):
        _batch(executor=dying, chunk_size=2, out=out)
    dying.shutdown()
    parts = sorted(p.name for p in out.with_name("r.csv.parts").glob("part-*.parquet"))
    assert parts == [f"part-{a:09d}-000002.parquet" for a in (0, 2, 4)]  # written by workers
    assert not out.exists()
    with ThreadPoolExecutor(max_workers=2) as pool:
        rerun = _batch(executor=pool, chunk_size=2, out=out)
    assert rerun.n_resumed == 3 * 2  # three chunks of two cases survived the executor
    _same_batch(rerun.table, ONE_PROCESS)


def _die_from_posture_4(settings, cases, *args):  # in place of the part task, in the worker
    if cases[0].posture_id >= 4:
        os._exit(9)  # the worker process dies as a killed one does
    from limbsim.studies.batch import parts as batch_parts

    return batch_parts._solve_chunk_to_part(settings, cases, *args)


def test_a_worker_of_the_callers_process_pool_dies_and_a_rerun_completes(tmp_path, monkeypatch):
    import limbsim.studies.batch.parts as batch_parts

    out = tmp_path / "r.csv"
    monkeypatch.setattr(batch_parts, "_solve_chunk_to_part", _die_from_posture_4)
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        with pytest.raises(BatchWorkerDied, match="executor was lost.*BrokenProcessPool"):
            _batch(executor=pool, chunk_size=4, out=out)
    monkeypatch.undo()
    kept = read_results_of_parts(out.with_name("r.csv.parts"))
    assert sorted(kept["posture_id"].unique()) == [0, 1, 2, 3]  # every chunk before the death
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        rerun = _batch(executor=pool, chunk_size=4, out=out)
    assert rerun.n_resumed == 4 * 4
    _same_batch(rerun.table, ONE_PROCESS)


def read_results_of_parts(folder: Path) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(f) for f in sorted(folder.glob("part-*.parquet"))],
                     ignore_index=True)


# --------------------------------------------------------------------------- Dask


def test_solve_batch_on_a_dask_local_cluster_equals_one_process(dask_executor) -> None:
    assert executors.executor_width(dask_executor) == 2
    _same_batch(_batch(executor=dask_executor, chunk_size=3).table, ONE_PROCESS)


def test_solve_batch_on_dask_writes_and_resumes_the_same_file(dask_executor, tmp_path) -> None:
    out = tmp_path / "r.csv"
    local = _batch(out=tmp_path / "local.csv")
    dask_run = _batch(executor=dask_executor, chunk_size=5, out=out)
    assert out.read_bytes() == (tmp_path / "local.csv").read_bytes()
    _same_batch(dask_run.table, local.table)


def test_solve_of_n_postures_on_a_dask_local_cluster_equals_one_process(dask_executor) -> None:
    for backend in ("fast", "reference"):
        solver = limbsim.PostureSolver(MODEL, objective="F03", backend=backend)
        q, loads = (GRID, GRID_LOADS) if backend == "fast" else (
            POSTURES, [limbsim.downward_load(30.0)])
        _same_posture_batch(solver.solve(q, loads, executor=dask_executor, chunk_size=64),
                            solver.solve(q, loads))


def test_monte_carlo_on_a_dask_local_cluster_equals_one_process(dask_executor) -> None:
    from limbsim.studies.uncertainty.study import monte_carlo

    here = monte_carlo(MODEL, POSTURES, 19.6, samples=4, seed=5)
    there = monte_carlo(MODEL, POSTURES, 19.6, samples=4, seed=5, executor=dask_executor)
    for name in ("strength_N", "objective_value", "max_activation", "forces_N", "parameters"):
        np.testing.assert_array_equal(getattr(there, name), getattr(here, name))
    assert there.status.tolist() == here.status.tolist()
