"""Solving a batch's cases: the cases, the per-process workers, serial and parallel runs.

A *case* is one posture, one load and one objective; a worker solves a chunk of cases with its
process's cached solvers and returns one outcome per case (never raising for a case's input).
``processes="auto"`` starts worker processes only when the batch is large enough to repay
their start.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
from collections.abc import Iterable, Iterator
from concurrent.futures import Executor
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from limbsim.studies.executors import cached, executor_died, run_in_order
from limbsim.model.reference import ModelReference
from limbsim.statics.mechanics import PointLoad
from limbsim.studies.own_pool import SigintIgnored, own_process_pool
from limbsim.solve.posture_solver import PostureSolver
from limbsim.studies.batch.layout import (INVALID_INPUT, IN_FLIGHT_PER_PROCESS, _SOLVER_ERROR, _fmt,
                                  _one_line)
from limbsim.studies.batch.inputs import _Postures, _unit_direction
from limbsim.statics.batched import PointLoadArray


class _Case(NamedTuple):
    """One posture, load and objective (picklable, sent to worker processes)."""

    index: int  # position in case order
    posture_id: int
    angles_rad: tuple[float, ...]  # joint angles, or a generic model's coordinates (rad or m)
    load_N: float
    load_site: str
    load_dir: tuple[float, float, float]  # unit vector
    objective: str  # Objective value, e.g. "sum_cubed_stress"
    error: str | None  # why the input row cannot be solved, if known before solving

    @property
    def key(self) -> tuple[str, str, str]:
        """The case key as written in the CSV (exact strings, so NaN loads compare equal)."""
        return str(self.posture_id), _fmt(self.load_N), self.objective


def _checked_load(case: _Case) -> tuple[float, np.ndarray]:
    """A case's load magnitude [N] and direction, checked (finite, non-negative, non-zero)."""
    load = case.load_N
    if not (math.isfinite(load) and load >= 0):
        raise ValueError(f"Load {load!r} N is not a finite non-negative number; give the "
                         f"magnitude in newtons (the direction goes in load_dir_x/y/z).")
    direction = np.array(case.load_dir, dtype=float)
    if _unit_direction(direction) is None:
        raise ValueError(f"Load direction {direction.tolist()} is not a finite non-zero "
                         f"vector; give it in the world frame (0, 0, -1 = down).")
    return load, direction


class _Outcome(NamedTuple):
    """The result of one case (picklable, returned by worker processes)."""

    status: str
    message: str
    residual_Nm: float
    iterations: int
    required_torque_Nm: tuple[float, ...]  # at each posed (or balanced) joint, N·m
    objective_value: float
    max_load_N: float
    forces_N: np.ndarray  # (K,)
    activations: np.ndarray  # (K,)
    balance_Nm: float = math.nan  # a generic model's closed-loop balance (not in the paper's table)
    min_load_N: float = math.nan  # when INFEASIBLE: the smallest load that can be held, N


@dataclass(frozen=True)
class _Settings:
    """What every worker needs to build its solvers (picklable)."""

    bounds: str
    balanced: tuple[str, ...]
    objectives: tuple[str, ...]
    solver: str
    backend: str = "reference"
    curves: str = "paper"  # the muscle curves' registered name (limbsim.model.registry)
    # how a worker loads the model again and checks it is the caller's (the paper arm, a model
    # loaded by name or from an MJCF file); None: a model that exists only in the batch's
    # process (an MjSpec, an MjModel, a model rebuilt after loading), solved there alone
    model: ModelReference | None = None


class _Worker:
    """A model package's model (the paper arm) and one PostureSolver per objective, built
    once per process (``model``: as ``settings.model`` loads it again, or loaded so already in
    this process)."""

    def __init__(self, settings: _Settings, model: Any) -> None:
        self.model = model
        self.solvers: dict[str, PostureSolver] = {
            name: PostureSolver(self.model, objective=name, bounds=settings.bounds,
                                balanced=settings.balanced, solver=settings.solver,
                                backend=settings.backend, curves=settings.curves)
            for name in settings.objectives}
        self.batched = settings.backend == "fast"
        self._nan = np.full(self.model.n_muscles, math.nan)

    def _invalid(self, status: str, message: str) -> _Outcome:
        """A case that was not solved: NaN forces, activations and torques."""
        return _Outcome(status, _one_line(message), math.nan, 0,
                        (math.nan,) * len(self.model.joint_names), math.nan, math.nan, self._nan,
                        self._nan)

    def _loads(self, case: _Case) -> list:
        load, direction = _checked_load(case)
        if not case.load_site:
            raise ValueError(f"No load site given; load sites are "
                             f"{', '.join(self.model.load_sites)}.")
        self.model.site_id(case.load_site)  # raises listing the load sites
        if load == 0:
            return []
        return [PointLoad(case.load_site, tuple(load * direction))]

    def solve(self, case: _Case) -> _Outcome:
        """Solve one case; any failure becomes an outcome with its status and message."""
        if case.error is not None:
            return self._invalid(INVALID_INPUT, case.error)
        try:
            q = self.model.check_joint_angles(case.angles_rad)
            loads = self._loads(case)
            sol = self.solvers[case.objective].solve(q, loads)
        except ValueError as e:
            return self._invalid(INVALID_INPUT, str(e))
        except Exception as e:  # noqa: BLE001 -- a solver failure is one failed row, not a crash
            return self._invalid(_SOLVER_ERROR, f"{type(e).__name__}: {e}")
        return self._outcome(sol)

    def solve_chunk(self, cases: list[_Case]) -> list[_Outcome]:
        """Solve a chunk: case by case, or (fast backend) batched per objective and load site.

        The batched path (:meth:`PostureSolver.solve`) is tested equal to the case-by-case
        loop; cases with bad input get their INVALID_INPUT outcome first, and a chunk whose
        batched solve raises falls back to solving its cases one by one.
        """
        if not self.batched:
            return [self.solve(c) for c in cases]

        outcomes: list[_Outcome | None] = [None] * len(cases)
        groups: dict[tuple[str, str], list[int]] = {}
        for i, case in enumerate(cases):
            if case.error is not None:
                outcomes[i] = self._invalid(INVALID_INPUT, case.error)
                continue
            try:
                self.model.check_joint_angles(case.angles_rad)
                self._loads(case)
            except ValueError as e:
                outcomes[i] = self._invalid(INVALID_INPUT, str(e))
                continue
            groups.setdefault((case.objective, case.load_site), []).append(i)
        for (objective, site), idx in groups.items():
            q = np.array([cases[i].angles_rad for i in idx])
            force = np.array([cases[i].load_N * np.asarray(cases[i].load_dir, dtype=float)
                              for i in idx])
            try:
                batch = self.solvers[objective].solve(q, [PointLoadArray(site, force)])
            except Exception:  # noqa: BLE001 -- fall back to the per-case path, row by row
                for i in idx:
                    outcomes[i] = self.solve(cases[i])
                continue
            for row, i in enumerate(idx):
                outcomes[i] = self._outcome(batch.solution(row))
        return [o for o in outcomes if o is not None]

    def _outcome(self, sol) -> _Outcome:
        res = sol.sharing
        residual = (float(np.max(np.abs(res.residual_Nm))) if res.success else math.nan)
        return _Outcome(
            status=res.status.name, message=_one_line(res.message), residual_Nm=residual,
            iterations=int(res.iterations),
            required_torque_Nm=tuple(float(v) for v in sol.statics.required_torque_Nm),
            objective_value=float(res.objective_value),
            max_load_N=math.nan if sol.max_load_N is None else float(sol.max_load_N),
            min_load_N=math.nan if sol.min_load_N is None else float(sol.min_load_N),
            forces_N=np.asarray(res.forces_N, dtype=float),
            activations=np.asarray(sol.activations, dtype=float))


class _ModelWorker:
    """A generic MuJoCo model and one MuJoCoMuscleSolver per objective, built once per
    process (``model``: as ``settings.model`` loads it again, or loaded so already in this
    process)."""

    batched = False  # MuJoCoMuscleSolver solves case by case (its fast backend per case)

    def __init__(self, settings: _Settings, model: Any) -> None:
        self.model = model
        self.coordinates = model.coordinates
        self.solvers = {name: PostureSolver(model, objective=name, bounds=settings.bounds,
                                            solver=settings.solver, backend=settings.backend)
                        for name in settings.objectives}
        self._nan = np.full(len(model.muscles), math.nan)
        self._n_balanced = len(model.balanced)

    def _invalid(self, status: str, message: str) -> _Outcome:
        return _Outcome(status, _one_line(message), math.nan, 0, (math.nan,) * self._n_balanced,
                        math.nan, math.nan, self._nan, self._nan, math.nan)

    def _loads(self, case: _Case) -> list:
        load, direction = _checked_load(case)
        if load == 0:
            return []
        if not case.load_site:
            raise ValueError(f"Load {load:g} N has no load site; give load_site (a site of "
                             f"{self.model.source}; add one with sites=).")
        self.model.site_id(case.load_site)  # unknown: the nearest names suggested
        return [PointLoad(case.load_site, tuple(load * direction))]

    def posture(self, case: _Case) -> dict[str, float]:
        """The case's coordinates that differ from the model's default (the others stay at
        ``qpos0`` unchecked, as for an unnamed coordinate of ``solve``)."""
        return {c.name: v for c, v in zip(self.coordinates, case.angles_rad)
                if not v == c.default}

    def solve(self, case: _Case) -> _Outcome:
        """Solve one case; any failure becomes an outcome with its status and message."""
        if case.error is not None:
            return self._invalid(INVALID_INPUT, case.error)
        try:
            loads = self._loads(case)
            sol = self.solvers[case.objective].solve(self.posture(case), loads)
        except ValueError as e:
            return self._invalid(INVALID_INPUT, str(e))
        except Exception as e:  # noqa: BLE001 -- a solver failure is one failed row, not a crash
            return self._invalid(_SOLVER_ERROR, f"{type(e).__name__}: {e}")
        res = sol.sharing
        return _Outcome(
            status=res.status.name, message=_one_line(res.message),
            residual_Nm=float(np.max(np.abs(res.residual_Nm))) if res.success else math.nan,
            iterations=int(res.iterations),
            required_torque_Nm=tuple(float(v) for v in sol.required_torque_Nm),
            objective_value=float(res.objective_value),
            max_load_N=math.nan if sol.max_load_N is None else float(sol.max_load_N),
            min_load_N=math.nan if sol.min_load_N is None else float(sol.min_load_N),
            forces_N=np.asarray(res.forces_N, dtype=float),
            activations=np.asarray(sol.activations, dtype=float),
            balance_Nm=(math.nan if sol.closed_loop is None
                        else float(sol.closed_loop.max_abs_balance_Nm)))

    def solve_chunk(self, cases: list[_Case]) -> list[_Outcome]:
        return [self.solve(c) for c in cases]


def _file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _make_worker(settings: _Settings) -> _Worker | _ModelWorker:
    """A worker process's model, as ``settings.model`` loads it again (checked against the
    caller's digest), and its solvers."""
    model = settings.model.load("Run the batch with processes=1 (it solves the model as the "
                                "batch's process has it), or save that model as an MJCF file "
                                "and give its path.")
    return (_Worker if model.package is not None else _ModelWorker)(settings, model)


def _solve_chunk(settings: _Settings, cases: list[_Case]) -> list[_Outcome]:
    """A task of a parallel batch: the chunk's outcomes, with this process's solvers for
    ``settings`` (built on the first chunk, then kept: :func:`limbsim.studies.executors.cached`)."""
    worker = cached(("limbsim.studies.batch.study", settings), lambda: _make_worker(settings))
    return worker.solve_chunk(cases)


def _iter_cases(postures: _Postures, loads: tuple[float, ...] | None,
                objectives: tuple[str, ...], site: str,
                direction: tuple[float, float, float]) -> Iterator[_Case]:
    """Every case in case order: posture, then load, then objective."""
    index = 0
    for i in range(len(postures)):
        q = tuple(float(v) for v in postures.angles_rad[i])
        row_loads = (float(postures.load_N[i]),) if postures.load_N is not None else loads
        row_site = postures.load_site[i] if postures.load_site is not None else site
        row_dir = (tuple(float(v) for v in postures.load_dir[i])
                   if postures.load_dir is not None else direction)
        for load in row_loads:
            for objective in objectives:
                yield _Case(index, int(postures.posture_id[i]), q, load, row_site, row_dir,
                            objective, postures.errors[i])
                index += 1


def _chunks(cases: Iterable[_Case], size: int) -> Iterator[list[_Case]]:
    it = iter(cases)
    while chunk := list(islice(it, size)):
        yield chunk


def _run_serial(worker: _Worker, chunks: Iterable[list[_Case]]
                ) -> Iterator[tuple[list[_Case], list[_Outcome]]]:
    for chunk in chunks:
        yield chunk, worker.solve_chunk(chunk)


AUTO_PROCESSES = "auto"
# Rough costs behind processes="auto", measured on the development machine (2 cores, shared):
# starting the spawn pool (each worker imports cvxpy and MuJoCo and builds its solvers) took
# 2-4 s; one case took about 4 ms with the reference backend and 0.15 ms with the fast one.
WORKER_START_S = 3.0
CASE_COST_S = {"reference": 4e-3, "fast": 1.5e-4}


def _available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def _parse_processes(value: Any) -> int | None:
    """An integer >= 1, or None for ``"auto"``; ValueError otherwise."""
    if isinstance(value, str) and value.strip().lower() == AUTO_PROCESSES:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"processes must be an integer >= 1 or {AUTO_PROCESSES!r}; got "
                         f"{value!r}.")
    return int(value)


def _serial_estimate_s(n_cases: int, backend: str) -> float:
    """Rough seconds of work of ``n_cases`` in one process (see :data:`CASE_COST_S`)."""
    return n_cases * CASE_COST_S.get(backend, CASE_COST_S["reference"])


def _auto_processes(n_cases: int, backend: str) -> int:
    """Processes for ``processes="auto"``: every available core when the time a pool saves,
    (1 - 1/P) of the serial work, exceeds the few seconds it takes to start; else 1.

    Small batches are faster in one process: the pool start alone is longer than their work.
    """
    cores = _available_cores()
    work = _serial_estimate_s(n_cases, backend)
    return cores if cores > 1 and work * (1 - 1 / cores) > WORKER_START_S else 1


class BatchWorkerDied(RuntimeError):
    """A worker process of a parallel batch stopped abruptly (killed, out of memory, a crash in
    native code). The chunks finished before it are kept in the ``out`` file, if any."""


def _worker_died(chunk: list[_Case], cause: str) -> BatchWorkerDied:
    ids = [c.posture_id for c in chunk]
    return BatchWorkerDied(
        f"A batch worker {cause} while solving {len(chunk)} case(s) of posture_id "
        f"{ids[0]}..{ids[-1]}; the cases finished before it are kept (in the out "
        f"file's working copy, or with executor= in the <out>.parts folder), and a rerun resumes "
        f"from them. Try processes=1 (it shows a crash's own error). A "
        f"script that calls solve_batch with processes > 1 must guard its top level with `if "
        f"__name__ == \"__main__\":`, as 'spawn' re-imports it in each worker.")


def _run_parallel(settings: _Settings, processes: int, chunks: Iterable[list[_Case]],
                  executor: Executor | None = None
                  ) -> Iterator[tuple[list[_Case], list[_Outcome]]]:
    """Chunks solved by an executor, yielded in submission order, a bounded number in flight.

    Without ``executor``: limbsim's own spawn pool of ``processes`` workers, which exit when
    this process dies and ignore Ctrl-C (:mod:`limbsim.studies.own_pool`); on Ctrl-C or an error
    here the pool is shut down (queued chunks cancelled, running ones finished) before the
    exception goes on. With ``executor`` (the caller's: never shut down here) ``processes`` is
    its width; on an error the chunks not started are cancelled. Either way each task carries
    the settings, and a worker builds its solvers on its first chunk (no initializer).
    """
    own = executor is None
    pool = own_process_pool(processes, "solve_batch", "processes=1") if own else executor
    tasks = ((settings, chunk) for chunk in chunks)
    # limbsim's own pool starts its worker processes on the first submissions: with Ctrl-C
    # ignored, so that they start with SIGINT ignored (see limbsim.studies.own_pool.SigintIgnored)
    solved = run_in_order(pool, _solve_chunk, tasks, IN_FLIGHT_PER_PROCESS * processes,
                          starting=SigintIgnored if own else contextlib.nullcontext)
    try:
        for (_, chunk), future in solved:
            try:
                outcomes = future.result()
            except Exception as e:
                if not executor_died(e):
                    raise
                if own:
                    raise _worker_died(chunk, "process stopped abruptly (killed by a signal, "
                                       "out of memory, or a crash in native code)") from None
                raise _worker_died(chunk, f"of the executor was lost ({type(e).__name__}: "
                                   f"{_one_line(str(e))})") from e
            yield chunk, outcomes
    finally:
        solved.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)


# --------------------------------------------------------------------------- table rows
