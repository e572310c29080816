"""Running limbsim's work on any ``concurrent.futures.Executor``: the plumbing, in one place.

limbsim's batches (:func:`limbsim.studies.batch.study.solve_batch`,
:meth:`limbsim.solve.posture_solver.PostureSolver.solve` of N postures, :func:`limbsim.studies.uncertainty.study.monte_carlo`) send
*tasks* to an executor: a module-level function and picklable arguments, one of which is a
frozen, hashable description of the solver settings
(the model's source, the objective, the bounds...). Nothing relies on a worker initializer: a
worker process builds its model and solvers on its first task with those settings and keeps them
in :func:`cached` (a small per-process cache keyed by the settings), so the same functions run on

* the default local pool (``ProcessPoolExecutor`` with ``spawn``, which limbsim starts and shuts
  down itself),
* any executor the caller owns and passes as ``executor=``: a ``ProcessPoolExecutor`` or
  ``ThreadPoolExecutor`` of their own, or Dask's ``Client.get_executor()`` (a local cluster or
  ``Client("tcp://scheduler:8786")``); limbsim never shuts down an executor it was given, and
  cancels only the tasks it submitted.

:func:`run_in_order` yields results in submission order with a bounded number of tasks in
flight (memory stays flat in the number of tasks), and :func:`executor_died` tells an executor
that lost its workers (a killed process, a Dask worker that died: ``KilledWorker``, a closed
connection) from an error raised by the task itself.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import itertools
import os
import threading
from collections import OrderedDict, deque
from collections.abc import Callable, Hashable, Iterable, Iterator
from typing import Any, ContextManager, TypeVar

import limbsim.model.registry as model_registry
from limbsim.statics.batched import slice_loads
from limbsim.model.reference import ModelReference

__all__ = ["CACHE_SIZE", "SolverSettings", "cached", "check_executor", "executor_died",
           "executor_width", "run_in_order", "solve_many_on"]

T = TypeVar("T")

CACHE_SIZE = 8
"""Settings (per thread) whose solvers a worker process keeps at once (the least recently used
go first): a cluster shared by several studies does not grow without bound."""

_CACHE: OrderedDict[Hashable, Any] = OrderedDict()
_CACHE_LOCK = threading.Lock()

# Exceptions by which an executor says that it lost the worker running a task, not that the
# task raised; Dask's are named, not imported (limbsim does not depend on Dask).
_DIED_NAMES = frozenset({"KilledWorker", "CommClosedError", "FutureCancelledError",
                         "StreamClosedError", "WorkerDiedError", "BrokenProcessPool",
                         "BrokenThreadPool", "BrokenExecutor"})


def cached(key: Hashable, build: Callable[[], T]) -> T:
    """The object built by ``build()`` for ``key`` in this thread of this process, built on
    first use.

    ``key`` is a frozen description of the settings (equal settings, equal key). Each thread
    has its own object (limbsim's solvers are not thread-safe), so a threaded executor (a
    ``ThreadPoolExecutor``, a Dask worker with several threads) is safe too.
    """
    key = (threading.get_ident(), key)
    with _CACHE_LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key]
        value = build()
        _CACHE[key] = value
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
        return value


def check_executor(executor: Any, what: str = "executor") -> concurrent.futures.Executor:
    """``executor`` if it is a ``concurrent.futures.Executor``; else TypeError saying what is."""
    if not isinstance(executor, concurrent.futures.Executor):
        raise TypeError(f"{what} must be a concurrent.futures.Executor (e.g. a "
                        f"ProcessPoolExecutor, or Dask's Client.get_executor()); got "
                        f"{type(executor).__name__}.")
    return executor


def executor_width(executor: concurrent.futures.Executor) -> int:
    """How many tasks ``executor`` runs at once, as far as it says (>= 1).

    The standard pools' ``_max_workers``, a Dask ``ClientExecutor``'s client's threads (at the
    time of the call; a cluster that scales later is not seen), else this machine's cores.
    """
    width = getattr(executor, "_max_workers", None)
    if width is None:
        client = getattr(executor, "_client", None)
        try:
            width = sum(client.nthreads().values()) if client is not None else None
        except Exception:  # noqa: BLE001 -- a client that cannot say: fall back to the cores
            width = None
    if not width:
        try:
            width = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):
            width = os.cpu_count() or 1
    return max(1, int(width))


def executor_died(error: BaseException) -> bool:
    """Whether ``error``, raised by a future's ``result()``, means the executor lost the worker
    (or was shut down) rather than that the task itself raised."""
    if isinstance(error, (concurrent.futures.BrokenExecutor, concurrent.futures.CancelledError)):
        return True
    return any(cls.__name__ in _DIED_NAMES for cls in type(error).__mro__)


def run_in_order(executor: concurrent.futures.Executor, function: Callable[..., T],
                 tasks: Iterable[tuple], in_flight: int, *,
                 starting: Callable[[], ContextManager[Any]] = contextlib.nullcontext,
                 ) -> Iterator[tuple[tuple, concurrent.futures.Future]]:
    """``(args, future of function(*args))`` for each ``args`` of ``tasks``, in submission
    order; the caller takes ``future.result()`` (and so knows which task an error is of).

    At most ``in_flight`` tasks are submitted and not yet yielded; the first ``in_flight``
    submissions run within ``starting()`` (e.g. a context that ignores Ctrl-C while a pool
    starts its processes). On ``close()`` of this generator (or an error or Ctrl-C in the
    caller's loop, which closes it) the tasks not yet started are cancelled (running ones finish
    on their worker) and the executor is left running: it is the caller's to shut down.
    """
    if in_flight < 1:
        raise ValueError(f"in_flight must be >= 1; got {in_flight!r}.")
    pending: deque[tuple[tuple, concurrent.futures.Future]] = deque()
    it = iter(tasks)

    def submit(args: tuple) -> None:
        try:
            future = executor.submit(function, *args)
        except Exception as e:  # noqa: BLE001 -- e.g. a broken pool: that task's error
            future = concurrent.futures.Future()
            future.set_exception(e)
        pending.append((args, future))

    try:
        with starting():
            for args in itertools.islice(it, in_flight):
                submit(args)
        while pending:
            args, future = pending.popleft()
            concurrent.futures.wait([future])
            yield args, future
            nxt = next(it, None)  # after the caller took this result, as a pool's map does
            if nxt is not None:
                submit(nxt)
    finally:
        for _, future in pending:
            future.cancel()


# --------------------------------------------------------------------------- PostureSolver


@dataclasses.dataclass(frozen=True)
class SolverSettings:
    """A :class:`~limbsim.solve.posture_solver.PostureSolver`'s settings, to rebuild it in a worker process:
    the model as a worker loads it again (:class:`~limbsim.model.reference.ModelReference`: a
    model package's, or a MuJoCo model loaded by name or from an MJCF file) and the solver's
    options. Frozen and hashable: the key of the worker's cache.

    ``slsqp_ftol``, ``slsqp_normalized``, ``hill`` and ``curves`` are a model package's
    (None for a model with MuJoCo's muscles); ``locked`` and ``check`` a MuJoCo model's (None
    for a package's)."""

    model: ModelReference
    objective: str
    bounds: str
    balanced: tuple[str, ...]
    activation_exponent: float
    solver: str
    backend: str
    solver_type: type  # the solver's class (PostureSolver), rebuilt in the worker
    slsqp_ftol: float | None = None
    slsqp_normalized: bool | None = None
    hill: Any = None  # the curves' parameters (the paper's HillParameters, frozen), or None
    curves: str | None = None  # the name of the solver's muscle curves (limbsim.model.registry)
    locked: tuple[str, ...] | None = None
    check: bool | None = None

    @classmethod
    def of(cls, solver: Any) -> SolverSettings:
        """The settings of a ``PostureSolver``: of a model package's model (the paper arm), or
        of a MuJoCo model loaded by name or from an MJCF file.

        Raises:
            ValueError: the solver's model exists only in memory (:meth:`ModelReference.of`).
        """
        common = dict(objective=solver.objective.value, bounds=solver.bounds.value,
                      balanced=tuple(solver.balanced),
                      activation_exponent=solver.activation_exponent, solver=solver.solver,
                      backend=getattr(solver.backend, "value", solver.backend),
                      solver_type=type(solver))
        engine = getattr(solver, "_mujoco_solver", None)
        if engine is not None:  # MuJoCo's muscles: the model as given, its solver's coordinates
            return cls(model=ModelReference.of(engine.given_model), locked=engine.model.locked,
                       check=engine.check, **common)
        return cls(model=ModelReference.of(solver.model),
                   slsqp_ftol=solver.slsqp_ftol, slsqp_normalized=solver.slsqp_normalized,
                   hill=solver.hill_parameters,
                   curves=model_registry.curve_provider(solver.curves).name, **common)

    def build(self) -> Any:
        """The solver (ValueError when the model file now loads as another model)."""
        model = self.model.load("Solve without executor=, or save the model as an MJCF file.")
        balanced: tuple[str, ...] | None = self.balanced
        if self.check is not None:  # MuJoCo's muscles: rebalanced only as the caller's solver was
            own = dict(check=self.check, locked=None if self.locked == model.locked else self.locked)
            balanced = None if balanced == model.balanced else balanced
        else:
            own = dict(slsqp_ftol=self.slsqp_ftol, slsqp_normalized=self.slsqp_normalized,
                       hill=self.hill, curves=self.curves)
        return self.solver_type(model, objective=self.objective, bounds=self.bounds,
                                balanced=balanced,
                                activation_exponent=self.activation_exponent, solver=self.solver,
                                backend=self.backend, **own)


def _solve_part(settings: SolverSettings, q: Any, loads: list, batched: bool) -> Any:
    """A task: one chunk of postures with this process's solver for ``settings``."""
    solver = cached(("limbsim.solve.posture_solver", settings), settings.build)
    if settings.check is not None:  # MuJoCo's muscles: its own batch of the chunk
        return solver.solve(q, loads)
    return solver.solve(q, loads, chunk_size=len(q), batched=batched)


def solve_many_on(executor: Any, solver: Any, q: Any, loads: list, chunk_size: int,
                  batched: bool, check: bool | None = None) -> Iterator[tuple[int, Any]]:
    """``(start, PostureBatch)`` of each chunk of ``chunk_size`` postures of
    ``solver.solve(q, loads)`` of N postures, solved on ``executor``, in order, a few in flight
    (``check``: a MuJoCo model's closed-loop check of this call, if not the solver's)."""
    check_executor(executor)
    settings = SolverSettings.of(solver)
    if check is not None and settings.check is not None:
        settings = dataclasses.replace(settings, check=bool(check))
    starts = range(0, len(q), chunk_size)
    tasks = ((settings, q[a:a + chunk_size], slice_loads(loads, a, a + chunk_size), batched)
             for a in starts)
    solved = run_in_order(executor, _solve_part, tasks, 2 * executor_width(executor))
    for start, (_, future) in zip(starts, solved):
        yield start, future.result()
