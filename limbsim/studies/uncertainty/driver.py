"""The one Monte Carlo driver of :func:`limbsim.studies.uncertainty.study.monte_carlo`, for every
kind of model.

The driver checks what every run shares (the load, the number of samples, the seed, the
objective: :func:`checked_run`; each distribution: :func:`distribution_support`), draws the parameter sets (:func:`draw`: one seeded
``scipy.stats.qmc.LatinHypercube``, each column through its distribution's ``ppf``: the same
seed gives the same sets, bit for bit), runs one task per sample, serially or on any
``concurrent.futures.Executor`` (:func:`run_tasks`, :mod:`limbsim.studies.executors`), solves
each sample's postures (the force sharing of the load by the batched dual Newton and the largest
activation: :func:`sample_row`) and stacks the samples into the fields of a
:class:`~limbsim.studies.uncertainty.study.MonteCarloResult` (:func:`run_samples`).

A kind of model supplies only what differs: a :class:`SampleStudy` (frozen, picklable: it is
sent with every task) with how one row of parameter values becomes the sample's model
(:meth:`SampleStudy.sample_model`: a :class:`SampleModel`, the model with its moment-arm scale and
muscle strengths), whose muscle curves it has (:meth:`SampleStudy.curves`), and the sample's
statics at the postures under the Monte Carlo's load (:meth:`SampleStudy.sample_statics`, a
:class:`SampleStatics`, made from ``sample_model``):

* the paper arm (:mod:`limbsim.studies.uncertainty.study`): its perturbed model and statics-only
  model, the moment-arm scale on A, its Hill curves;
* any MuJoCo model (:mod:`limbsim.studies.uncertainty.models`): a
  :class:`~limbsim.model.parameters.ModelChange` on a copy, MuJoCo's statics and curves.

The Monte Carlo bands of a capability map (:mod:`limbsim.studies.uncertainty.capability_bands`)
take the same study: its ``sample_model``, ``curves`` and :meth:`SampleStudy.problem` (the
loads are :class:`limbsim.PointLoad`, the one load class of every model).

The sample's strength (the largest load along the load direction,
:func:`limbsim.sharing.largest_load.largest_loads`, with the force bounds of
:func:`force_bounds`) is asked for by that kind's module, so that each Monte Carlo's call of the
one entry is its own (``tests/test_one_largest_load.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
from scipy.stats import qmc

from limbsim.sharing import Bounds, ForceSharingProblem, Objective, Status
from limbsim.sharing.largest_load import checked_load
from limbsim.statics.batched import FAST_OBJECTIVES, FastSharing
from limbsim.studies.executors import check_executor, executor_width, run_in_order

__all__ = ["SampleModel", "SampleStatics", "SampleStudy", "checked_run", "checked_sampling", "distribution_support", "draw",
           "force_bounds", "run_samples", "run_tasks", "sample_row"]


def checked_sampling(samples: Any, seed: Any) -> None:
    """A ValueError naming ``samples`` unless an integer >= 2, or ``seed`` unless an integer >= 0."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2; got {samples!r}.")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0 (the same seed gives the same samples); "
                         f"got {seed!r}.")


def checked_run(load_N: Any, load_direction: Any, samples: Any, seed: Any,
                objective: Objective | str) -> tuple[float, np.ndarray, Objective]:
    """The load (N, unit direction) and the objective of a Monte Carlo, checked in this order
    with its samples and seed; a ValueError names the first bad value."""
    load, direction = checked_load(load_N, load_direction)
    checked_sampling(samples, seed)
    parsed = Objective.parse(objective)
    if parsed not in FAST_OBJECTIVES:
        raise ValueError(f"monte_carlo solves F01, F02 and F03 (the batched solver's); got "
                         f"{parsed.name}.")
    return load, direction, parsed


def distribution_support(owner: str, name: str, dist: Any) -> tuple[float, float] | None:
    """The ``(low, high)`` support of ``owner.name``'s distribution (None: kept nominal), or a
    ValueError naming it unless it is a frozen ``scipy.stats`` distribution (``ppf``, ``support``)."""
    if dist is None:
        return None
    if not (hasattr(dist, "ppf") and hasattr(dist, "support")):
        raise ValueError(f"{owner}.{name} must be a frozen scipy.stats distribution (e.g. "
                         f"scipy.stats.lognorm(s=0.2)) or None; got {dist!r}.")
    low, high = (float(v) for v in dist.support())
    return low, high


def draw(varied: Sequence[tuple[str, Any]], samples: int, seed: int
         ) -> tuple[tuple[str, ...], np.ndarray]:
    """The names and the (samples, P) values of the varied parameters (``(name, distribution)``
    pairs, in sample order): one seeded Latin hypercube, each column through its ``ppf``."""
    names = tuple(n for n, _ in varied)
    if varied:
        unit = qmc.LatinHypercube(d=len(varied), seed=seed).random(int(samples))
        table = np.column_stack([dist.ppf(unit[:, i]) for i, (_, dist) in enumerate(varied)])
    else:
        table = np.zeros((int(samples), 0))
    return names, table


def run_tasks(function: Callable[..., Any], tasks: Iterable[tuple[Any, ...]],
              executor: Executor | None) -> list[Any]:
    """``function(*task)`` of every task, in order: in this process, or on ``executor`` (at most
    twice its width in flight)."""
    if executor is None:
        return [function(*t) for t in tasks]
    ex = check_executor(executor)
    return [f.result() for _, f in run_in_order(ex, function, tasks, 2 * executor_width(ex))]


def force_bounds(bounds: Bounds, active_force_N: np.ndarray, passive_force_N: np.ndarray,
                 fmax_N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` [N] per posture and muscle: physiological ``F_PE, F_PE + F_CE`` or the
    paper's ``0, Fmax``."""
    if bounds is Bounds.PHYSIOLOGICAL:
        return passive_force_N, passive_force_N + active_force_N
    return (np.zeros_like(active_force_N),
            np.broadcast_to(fmax_N, np.shape(active_force_N)))


@dataclasses.dataclass(frozen=True, eq=False)
class SampleStatics:
    """One sample's statics at its N postures under 1 N of load: ``A F = fixed + s per_newton``
    for a load s [N].

    Attributes:
        problem: the sample's force-sharing problem (its Fmax, PCSA, objective, bounds).
        moment_arms_m: (N, J, K) over the balanced joints.
        fixed_torque_Nm: (N, J) the torque the muscles supply without the load.
        per_newton_Nm: (N, J) the torque they supply per newton of load.
        active_force_N, passive_force_N: (N, K) the curves' ``F_CE`` (at full activation) and
            ``F_PE``.
        strength_N: (N,) the largest holdable load along the direction, N (NaN: none).
    """

    problem: ForceSharingProblem
    moment_arms_m: np.ndarray
    fixed_torque_Nm: np.ndarray
    per_newton_Nm: np.ndarray
    active_force_N: np.ndarray
    passive_force_N: np.ndarray
    strength_N: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class SampleModel:
    """One sample's model, as its kind makes it from one row of parameter values
    (:meth:`SampleStudy.sample_model`).

    Attributes:
        model: the sample's :class:`~limbsim.model.model.Model` (a copy: the nominal one is not
            changed).
        moment_arm_scale: (K,) the factor on each muscle's column of the moment-arm matrix
            (ones: the model's own moment arms).
        fmax_N, pcsa_m2: (K,) the muscles' Fmax and PCSA in the sample's force sharing.
        curves: the kind's muscle curves of the sample, if they are not the statics' own (the
            paper arm's Hill curves; None: MuJoCo's, in the statics).
        statics: the kind's statics-only model of the sample, if it has one (the paper arm's).
    """

    model: Any
    moment_arm_scale: np.ndarray
    fmax_N: np.ndarray
    pcsa_m2: np.ndarray
    curves: Any = None
    statics: Any = None


@dataclasses.dataclass(frozen=True)
class SampleStudy:
    """What every sample of one Monte Carlo shares (frozen, picklable, sent with each task); a
    kind of model subclasses it with how it makes a sample (:meth:`sample_statics`).

    Attributes:
        objective, bounds, balanced: the force-sharing problem.
        load_site, load_direction, load_N: the load (site, unit world direction, N).
        parameter_names: (P,) the columns of a row of parameter values.
    """

    objective: Objective
    bounds: Bounds
    balanced: tuple[str, ...]
    load_site: str
    load_direction: tuple[float, float, float]
    load_N: float
    parameter_names: tuple[str, ...]

    def sample_statics(self, postures: Any, row: np.ndarray) -> SampleStatics:
        """One sample's statics at ``postures`` with the parameters at ``row`` (P,)."""
        raise NotImplementedError(f"{type(self).__name__} makes no sample statics.")

    def sample_model(self, row: np.ndarray) -> SampleModel:
        """The sample's model with the parameters at ``row`` (P,)."""
        raise NotImplementedError(f"{type(self).__name__} makes no sample model.")

    def curves(self, sample: SampleModel, statics: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(F_CE, F_PE)`` [N] of ``sample``'s muscles (``F_CE`` at full activation) at the
        muscle lengths of ``statics`` (one posture or a batch, of ``sample.model``)."""
        raise NotImplementedError(f"{type(self).__name__} has no muscle curves.")

    def problem(self, sample: SampleModel) -> ForceSharingProblem:
        """The sample's force-sharing problem (its Fmax and PCSA, this study's objective,
        bounds and balanced joints)."""
        return ForceSharingProblem(muscle_names=sample.model.muscle_names, joint_names=self.balanced,
                                   fmax_N=sample.fmax_N, pcsa_m2=sample.pcsa_m2,
                                   objective=self.objective, bounds=self.bounds)


def sample_row(problem: Any, arms: np.ndarray, fixed: np.ndarray, per_newton: np.ndarray,
               f_ce: np.ndarray, f_pe: np.ndarray, load_N: float, strength: np.ndarray
               ) -> dict[str, np.ndarray]:
    """One Monte Carlo sample's row over its postures (every kind of model's): the force
    sharing of ``load_N`` by the dual Newton, the largest activation (Eq. 13, where the active
    force is > 0), with the strengths already computed."""
    n = len(arms)
    sb = FastSharing(problem).solve_batch(
        arms, fixed + load_N * per_newton, active_force_N=f_ce, passive_force_N=f_pe,
        load_torque_per_newton_Nm=per_newton if load_N > 0 else None,
        load_N=np.full(n, load_N) if load_N > 0 else None)
    live = (f_ce > 0) & sb.success[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        activation = np.where(live, (sb.forces_N - f_pe) / np.where(live, f_ce, 1.0), np.nan)
        max_activation = np.where(sb.success, np.nanmax(np.where(live, activation, -np.inf), axis=1),
                                  np.nan)
    return {"strength_N": strength, "objective_value": np.asarray(sb.objective_value),
            "max_activation": max_activation, "forces_N": np.asarray(sb.forces_N),
            "status_code": np.asarray(sb.status_code).astype(np.int8)}


def _solve_sample(study: SampleStudy, postures: Any, row: np.ndarray) -> dict[str, np.ndarray]:
    """One sample's strength, effort and forces at every posture (a task)."""
    s = study.sample_statics(postures, row)
    return sample_row(s.problem, s.moment_arms_m, s.fixed_torque_Nm, s.per_newton_Nm,
                      s.active_force_N, s.passive_force_N, study.load_N, s.strength_N)


def run_samples(study: SampleStudy, postures: Any, table: np.ndarray, seed: int,
                executor: Executor | None) -> dict[str, Any]:
    """Every sample (a row of ``table``) solved at ``postures``: the fields of a
    :class:`~limbsim.studies.uncertainty.study.MonteCarloResult` but the postures, the muscle and
    coordinate names and the distributions (the kind of model's)."""
    results = run_tasks(_solve_sample, ((study, postures, row) for row in table), executor)
    stack = {key: np.stack([r[key] for r in results]) for key in results[0]}
    statuses = np.array([s.name for s in Status])[stack["status_code"]]
    return dict(
        load_N=study.load_N, load_site=study.load_site, load_direction=study.load_direction,
        objective=study.objective, bounds=study.bounds, balanced=study.balanced,
        parameter_names=study.parameter_names, parameters=table, seed=int(seed),
        strength_N=stack["strength_N"], objective_value=stack["objective_value"],
        max_activation=stack["max_activation"], forces_N=stack["forces_N"], status=statuses)
