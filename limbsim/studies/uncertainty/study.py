"""Monte Carlo over a model's parameters: 5/50/95 % bands of strength, effort and forces.

This module holds the paper arm's sample and the result types; :func:`monte_carlo` hands any
MuJoCo model (a :class:`~limbsim.model.model.Model`) to
:mod:`limbsim.studies.uncertainty.models`, which varies the parameters such a model has (Fmax, optimal
lengths, body masses, site positions) and returns the same :class:`MonteCarloResult`. Both run on
one driver, :mod:`limbsim.studies.uncertainty.driver` (the draw, the samples on an executor, the
force sharing, the result's fields); each supplies its parameters and its sample study (a
:class:`~limbsim.studies.uncertainty.driver.SampleStudy`: how one row of parameter values
becomes the sample's model, with its moment-arm scale, load, curves and statics). The bands of a
map (:func:`map_bands`) draw and make their samples through the same study of the map's kind of
model, a capability map's in :mod:`limbsim.studies.uncertainty.capability_bands`. The rest of
this docstring is the paper arm's.

The model's parameters are not known exactly: a muscle's Fmax, its optimal fibre length and its
moment arms differ between people and between published parameter sets, and so do segment
masses, centres of mass and where the hand holds a load. :func:`monte_carlo` draws ``samples``
parameter sets by Latin hypercube (``scipy.stats.qmc.LatinHypercube``, seeded: the same seed
gives the same sets, bit for bit), solves every posture of an (N, 3) array under each set, and
reports per posture and sample

* **strength**: the largest load along the load direction that the muscles can hold, N (the
  upper end of the holdable interval, :func:`limbsim.sharing.largest_load.largest_loads`, equal to the
  reference LP; a posture that needs some load to be held has a strength too);
* **effort** under the given load: the objective value (``objective.units``) and the largest
  activation (Eq. 13);
* each muscle's **force**, N;

and their 5, 50 and 95 % quantiles over the samples (:meth:`MonteCarloResult.bands`; effort
and forces over the samples in which the load can be held, ``held_fraction`` says in how
many). :func:`plot_settling` draws how the bands settle as samples grow.

The distributions are stated in one place, :class:`ParameterDistributions`, with their sources
(:data:`SOURCES`), in :mod:`limbsim.studies.uncertainty.distributions`. What a sample changes, exactly:

* ``fmax_scale[m]``: Fmax of muscle ``m`` and its PCSA (limbsim's PCSA is Fmax / one specific
  tension), so the bounds, F02's stresses and F03's weights, and the Hill curves' F_CE, F_PE;
* ``optimal_fibre_length_scale[m]``: l_opt (Hill curves: activations, physiological bounds);
* ``moment_arm_scale[m]``: muscle ``m``'s column of the moment-arm matrix (the MTU lengths stay
  MuJoCo's: a scale of the lever, not of the path);
* ``segment_mass_scale[s]`` and ``com_offset[s]`` (fraction of the segment's length, along the
  segment from its proximal joint): the MuJoCo model's ``body_mass`` and ``body_ipos`` of arm,
  forearm, hand, so MuJoCo's gravity torques;
* ``load_offset_m``: the load site moved along the hand's length (m, distal positive).

Each sample is one task (:mod:`limbsim.studies.executors`): ``executor=`` runs them on any
``concurrent.futures.Executor`` (Dask's ``Client.get_executor()`` too); the result equals the
one-process run. Postures from a grid of hand positions (the maps' cells) are just an (N, 3)
array here.

Example::

    import numpy as np, limbsim
    from limbsim.studies.uncertainty.study import monte_carlo

    model = limbsim.load_model()
    q = np.radians([[0, 90, 0], [30, 60, 0], [60, 100, 10]])
    mc = monte_carlo(model, q, load_N=19.6, samples=64, seed=1)
    mc.bands().strength_N        # (3 quantiles, 3 postures), N
    mc.to_xarray()               # the same as a labelled xarray.Dataset (needs xarray)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.arrays import frozen_float_array
from limbsim.studies.executors import cached
from limbsim.statics.batched import FastStatics, PointLoadArray
from limbsim.sharing.largest_load import largest_loads
from limbsim.model.loading import load_model
from limbsim.model.reference import ModelReference
import limbsim.model.registry as model_registry
from limbsim.model.model import Model
from limbsim.names import checked_names
from limbsim.sharing import Bounds, Objective, Status
from limbsim.statics.statics_model import statics_model
from limbsim.studies.uncertainty.driver import (SampleModel, SampleStatics, SampleStudy, checked_run,
                                                checked_sampling, draw, force_bounds, run_samples)
from limbsim.studies.uncertainty.models import (ModelDistributions, map_cell_postures, model_monte_carlo,
                                                model_study)
from limbsim.studies.uncertainty.distributions import (SOURCES, ParameterDistributions, SampleValues,
                                               perturbed_model)
from limbsim.studies.maps.settings import LOADED_KINDS
from limbsim.studies.maps.study import settings_of
from limbsim.studies.uncertainty.capability_bands import capability_bands

CURVES = "paper"  # the paper's Hill-type curves (found by name in limbsim.model.registry)

__all__ = ["Bands", "DEFAULT_QUANTILES", "MonteCarloResult", "ModelDistributions",
           "ParameterDistributions", "SOURCES", "map_bands", "monte_carlo", "plot_settling"]
# ParameterDistributions and SOURCES live in limbsim.studies.uncertainty.distributions; docs/uncertainty.md
# imports and names them from here, ModelDistributions (limbsim.studies.uncertainty.models) likewise.

DEFAULT_QUANTILES = (0.05, 0.5, 0.95)


@dataclasses.dataclass(frozen=True)
class _Study(SampleStudy):
    """The paper arm's sample (frozen, hashable, picklable): its perturbed model and statics-only
    model, the moment-arm scale on A, its Hill curves (postures: an (N, 3) array)."""

    model: ModelReference  # how a worker loads the model again

    def sample_model(self, row: np.ndarray) -> SampleModel:
        base = cached(("limbsim.studies.uncertainty.study", self), lambda: _Base(self))
        model = base.model
        values = SampleValues.from_named(model.n_muscles, self.parameter_names, row,
                                         model.muscle_names)
        sample, reduced = perturbed_model(model, values, load_site=self.load_site,
                                          statics=base.statics)
        muscles = sample.muscle_parameters
        return SampleModel(sample, np.asarray(values.moment_arm_scale, dtype=float),
                           muscles.fmax_N, muscles.pcsa_m2,
                           curves=model_registry.curve_provider(CURVES).build(sample, None),
                           statics=reduced)

    def curves(self, sample: SampleModel, statics: Any) -> tuple[np.ndarray, np.ndarray]:
        _, active, passive, _ = sample.curves.at(statics.mtu_length_m)
        return active, passive

    def sample_statics(self, postures: np.ndarray, row: np.ndarray) -> SampleStatics:
        sample = self.sample_model(row)
        n = len(postures)
        direction = np.array(self.load_direction, dtype=float)
        engine = FastStatics(sample.model, chunk_size=min(n, 4096), statics=sample.statics)
        bs = engine.compute(postures, [PointLoadArray(self.load_site,
                                                      np.tile(direction, (n, 1)))])  # 1 N
        rows = [sample.model.joint_names.index(j) for j in self.balanced]
        arms = bs.moment_arms_m[:, rows] * sample.moment_arm_scale
        fixed = -bs.gravity_torque_Nm[:, rows]
        per_newton = -bs.load_torque_Nm[:, rows]  # the muscles' torque per newton of load
        f_ce, f_pe = self.curves(sample, bs)
        problem = self.problem(sample)
        # this module's own call of the one entry (tests/test_one_largest_load.py)
        strength = largest_loads(arms, fixed, per_newton,
                                 *force_bounds(problem.bounds, f_ce, f_pe, sample.fmax_N)).load
        return SampleStatics(problem, arms, fixed, per_newton, f_ce, f_pe, strength)


class _Base:
    """A worker's nominal model and statics model for a study (built once per process)."""

    def __init__(self, study: _Study) -> None:
        self.model = study.model.load("monte_carlo needs the model as limbsim.load_model "
                                      "gives it.")
        self.statics = statics_model(self.model)


@dataclasses.dataclass(frozen=True, eq=False)
class Bands:
    """Quantiles over the samples, per posture (arrays with the quantile first).

    Attributes:
        quantiles: (Q,) e.g. (0.05, 0.5, 0.95).
        strength_N: (Q, N) largest holdable load, N (over the samples in which some load along
            the direction can be held).
        objective_value: (Q, N) objective in its units, over the samples that hold the load.
        max_activation: (Q, N), likewise.
        forces_N: (Q, N, K), likewise.
        held_fraction: (N,) share of the samples in which the load is held.
    """

    quantiles: np.ndarray
    strength_N: np.ndarray
    objective_value: np.ndarray
    max_activation: np.ndarray
    forces_N: np.ndarray
    held_fraction: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """Every sample's answers at every posture (read-only arrays; S samples, N postures,
    K muscles, P varied parameters).

    Attributes:
        postures_rad: (N, Z) the postures over ``coordinate_names``: the paper arm's joint
            angles (shoulder, elbow, wrist), rad; a MuJoCo model's independent coordinates
            (rad for a hinge, m for a slide).
        load_N, load_site, load_direction: the load (magnitude N, site, unit world direction).
        objective, bounds, balanced: the force-sharing problem.
        muscle_names: (K,).
        parameter_names: (P,) e.g. ``fmax_scale[BIClong]``, ``com_offset[hand]``.
        parameters: (S, P) each sample's values (factors, segment lengths or m).
        seed: the Latin hypercube's seed.
        strength_N: (S, N) largest holdable load along the load direction, N (NaN: no load
            along it can be held, not even zero).
        objective_value: (S, N) objective under the load (``objective.units``; NaN: not held).
        max_activation: (S, N) the largest activation (Eq. 13) under the load (NaN: not held).
        forces_N: (S, N, K) muscle forces under the load, N (NaN: not held).
        status: (S, N) :class:`~limbsim.sharing.Status` names of the loaded solve.
        distributions: what the samples were drawn from (:class:`ParameterDistributions` for the
            paper arm, :class:`~limbsim.studies.uncertainty.models.ModelDistributions` for a MuJoCo model).
        coordinate_names: (Z,) the columns of ``postures_rad``.
    """

    postures_rad: np.ndarray
    load_N: float
    load_site: str
    load_direction: tuple[float, float, float]
    objective: Objective
    bounds: Bounds
    balanced: tuple[str, ...]
    muscle_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    parameters: np.ndarray
    seed: int
    strength_N: np.ndarray
    objective_value: np.ndarray
    max_activation: np.ndarray
    forces_N: np.ndarray
    status: np.ndarray
    distributions: ParameterDistributions | ModelDistributions
    coordinate_names: tuple[str, ...] = ("shoulder", "elbow", "wrist")

    def __post_init__(self) -> None:
        for name in ("postures_rad", "parameters", "strength_N", "objective_value",
                     "max_activation", "forces_N"):
            object.__setattr__(self, name, frozen_float_array(getattr(self, name)))
        self.status.setflags(write=False)

    @property
    def n_samples(self) -> int:
        return self.parameters.shape[0]

    @property
    def held(self) -> np.ndarray:
        """(S, N) the load is held (status OPTIMAL)."""
        return self.status == Status.OPTIMAL.name

    def bands(self, quantiles: Sequence[float] = DEFAULT_QUANTILES, *,
              samples: int | None = None) -> Bands:
        """Quantiles over the first ``samples`` samples (default all), per posture.

        NaN where no sample counts (e.g. a load that no sample holds).
        """
        s = self.n_samples if samples is None else int(samples)
        if not 1 <= s <= self.n_samples:
            raise ValueError(f"samples must be in 1..{self.n_samples}; got {samples!r}.")
        qs = np.array(quantiles, dtype=float)
        if qs.ndim != 1 or np.any((qs < 0) | (qs > 1)):
            raise ValueError(f"quantiles must be numbers in [0, 1]; got {list(quantiles)!r}.")
        held = self.held[:s]
        with np.errstate(invalid="ignore"), _quiet_all_nan():
            def q(values: np.ndarray) -> np.ndarray:
                return np.nanquantile(values, qs, axis=0)
            strength = q(self.strength_N[:s])
            objective = q(np.where(held, self.objective_value[:s], np.nan))
            activation = q(np.where(held, self.max_activation[:s], np.nan))
            forces = q(np.where(held[..., None], self.forces_N[:s], np.nan))
        return Bands(quantiles=qs, strength_N=strength, objective_value=objective,
                     max_activation=activation, forces_N=forces,
                     held_fraction=held.mean(axis=0))

    def to_xarray(self, quantiles: Sequence[float] = DEFAULT_QUANTILES) -> Any:
        """The samples and their bands as a labelled ``xarray.Dataset`` (``pip install
        xarray``): dims sample, posture, muscle, quantile, parameter; units in attrs."""
        try:
            import xarray as xr  # noqa: PLC0415
        except ImportError as e:
            raise ImportError("to_xarray needs xarray: pip install xarray (or the maps "
                              "extra).") from e
        b = self.bands(quantiles)
        units = self.objective.units
        ds = xr.Dataset(
            {
                "strength_N": (("sample", "posture"), self.strength_N,
                               {"units": "N", "long_name": "largest holdable load"}),
                "objective_value": (("sample", "posture"), self.objective_value,
                                    {"units": units, "long_name": self.objective.value}),
                "max_activation": (("sample", "posture"), self.max_activation,
                                   {"units": "1", "long_name": "largest activation (Eq. 13)"}),
                "forces_N": (("sample", "posture", "muscle"), self.forces_N, {"units": "N"}),
                "status": (("sample", "posture"), self.status.astype(str)),
                "parameters": (("sample", "parameter"), self.parameters),
                "posture_rad": (("posture", "joint"), self.postures_rad, {"units": "rad"}),
                "strength_N_band": (("quantile", "posture"), b.strength_N, {"units": "N"}),
                "objective_value_band": (("quantile", "posture"), b.objective_value,
                                         {"units": units}),
                "max_activation_band": (("quantile", "posture"), b.max_activation,
                                        {"units": "1"}),
                "forces_N_band": (("quantile", "posture", "muscle"), b.forces_N,
                                  {"units": "N"}),
                "held_fraction": (("posture",), b.held_fraction, {"units": "1"}),
            },
            coords={"muscle": list(self.muscle_names), "parameter": list(self.parameter_names),
                    "quantile": b.quantiles, "joint": list(self.coordinate_names)},
            attrs={"load_N": self.load_N, "load_site": self.load_site,
                   "load_direction": list(self.load_direction), "objective": self.objective.value,
                   "bounds": self.bounds.value, "balanced": list(self.balanced),
                   "seed": self.seed, "sampling": "Latin hypercube (scipy.stats.qmc)"})
        return ds


class _quiet_all_nan:
    """nanquantile warns for all-NaN columns; those give NaN, which is the answer."""

    def __enter__(self) -> None:
        import warnings  # noqa: PLC0415

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc: object) -> None:
        self._ctx.__exit__(*exc)


def _checked_postures(postures: Any, model: Model) -> np.ndarray:
    q = np.array(postures, dtype=float)
    if q.ndim != 2 or q.shape[1] != 3 or len(q) == 0:
        raise ValueError(f"postures must be an (N, 3) array of joint angles (shoulder, elbow, "
                         f"wrist) in rad with N >= 1; got shape {q.shape}.")
    return FastStatics.check_joint_angles(_AngleChecker(model), q)


class _AngleChecker:
    """The part of FastStatics that checks angles, without building a MuJoCo batch."""

    def __init__(self, model: Model) -> None:
        self.model = model


def monte_carlo(model: Model, postures: Any, load_N: float, *,
                samples: int = 64, seed: int = 0,
                objective: Objective | str = Objective.SUM_CUBED_STRESS,
                bounds: Bounds | str | None = None,
                balanced: Sequence[str] | None = None, load_site: str | None = None,
                load_direction: Sequence[float] = (0.0, 0.0, -1.0),
                distributions: ParameterDistributions | ModelDistributions | None = None,
                executor: Executor | None = None) -> MonteCarloResult:
    """Strength, effort and forces of N postures under ``samples`` parameter sets.

    Args:
        model: the paper arm as :func:`limbsim.load_model` gives it (a worker reloads it from
            its file; a model changed in memory is refused), or any MuJoCo model
            (:class:`~limbsim.model.model.Model`, e.g.
            ``limbsim.load_model("myoarm")``; :mod:`limbsim.studies.uncertainty.models`), whose
            parameters are its muscles' F0 and optimal lengths, its bodies' masses and its
            sites' positions (:class:`~limbsim.studies.uncertainty.models.ModelDistributions`).
        postures: the paper arm: (N, 3) joint angles (shoulder, elbow, wrist), rad, within the
            joint ranges; e.g. the postures of a map's reachable cells (a NaN row is refused,
            naming it: leave unreachable cells out and put the answers back by index). A MuJoCo
            model: a list of ``{coordinate: value}`` mappings or an (N, Z) array over its
            independent coordinates, as ``MuJoCoMuscleSolver.solve`` takes them.
        load_N: the load's magnitude, N (>= 0), acting at ``load_site`` (default the paper
            arm's ``hand_end``, a MuJoCo model's default load site) along
            ``load_direction`` (world frame, normalised; default down).
        samples: parameter sets (>= 2), drawn by a seeded Latin hypercube.
        seed: the hypercube's seed (same seed, same sets, same result).
        objective: F01, F02 or F03 (solved by the batched dual Newton of
            :mod:`limbsim.statics.batched`, with its cvxpy fallback).
        bounds: ``"paper"`` or ``"physiological"`` (default: the paper arm ``"paper"``, a MuJoCo
            model ``"physiological"``, as their solvers).
        balanced: the joints the muscles balance (default ``model.default_balanced``: elbow and
            wrist). A MuJoCo model balances the set it was loaded with (``load_model(...,
            balanced=...)``); giving ``balanced=`` here is refused.
        distributions: default :class:`ParameterDistributions` (see :data:`SOURCES`), for a
            MuJoCo model :class:`~limbsim.studies.uncertainty.models.ModelDistributions`.
        executor: any ``concurrent.futures.Executor`` to run the samples on (one task per
            sample); default: this process.

    Returns:
        The samples' answers (:class:`MonteCarloResult`; :meth:`~MonteCarloResult.bands` for
        the 5/50/95 % bands). It holds every sample: S x N x K forces (64 x 10 000 x 23
        float64 = 118 MB); split a larger study into batches of postures.

    Raises:
        ValueError: bad postures (the first bad row named), a negative or non-finite load, a
            zero direction, fewer than 2 samples, a seed that is not an integer >= 0 (None
            would not repeat), an objective other than F01-F03, a model
            changed in memory (with an executor), a distribution refused by
            :class:`ParameterDistributions`.
    """
    if isinstance(model, Model) and model.package is None:
        if balanced is not None:
            raise ValueError("A MuJoCo model balances the coordinates it was loaded with; give "
                             "balanced= to limbsim.load_model, not to monte_carlo.")
        return MonteCarloResult(**model_monte_carlo(
            model, postures, load_N, samples=samples, seed=seed, objective=objective,
            bounds=bounds, load_site=load_site, load_direction=load_direction,
            distributions=distributions, executor=executor))
    if not isinstance(model, Model):
        raise ValueError(f"monte_carlo varies a model's parameters; model must be what "
                         f"limbsim.load_model() gives: a Model (the paper arm, "
                         f"myoelbow, myoarm, an MJCF); got "
                         f"{type(model).__name__}.")
    _paper_distributions(distributions)
    load_site = "hand_end" if load_site is None else load_site
    bounds = Bounds.PAPER if bounds is None else bounds
    q = _checked_postures(postures, model)
    load, direction, objective = checked_run(load_N, load_direction, samples, seed, objective)
    study, table, dists = _paper_study(
        model, distributions, samples=samples, seed=seed, objective=objective,
        bounds=Bounds.parse(bounds), balanced=model.default_balanced if balanced is None else balanced,
        load_site=load_site, load_direction=direction, load_N=load)
    return MonteCarloResult(postures_rad=q, muscle_names=model.muscle_names, distributions=dists,
                            **run_samples(study, q, table, seed, executor))


def _paper_distributions(distributions: Any) -> ParameterDistributions:
    """``distributions``, default :class:`ParameterDistributions`; a ValueError for another kind."""
    if distributions is None:
        return ParameterDistributions()
    if isinstance(distributions, ParameterDistributions):
        return distributions
    what = ("ModelDistributions are for a MuJoCo model" if isinstance(distributions, ModelDistributions)
            else f"got {type(distributions).__name__}")
    raise ValueError(f"{what}; the paper arm draws from limbsim.studies.uncertainty.study."
                     f"ParameterDistributions (its Hill curves, moment-arm scales, segments).")


def _paper_study(model: Model, distributions: Any, *, samples: int, seed: int,
                 objective: Objective, bounds: Bounds, balanced: Sequence[str], load_site: str,
                 load_direction: Sequence[float], load_N: float
                 ) -> tuple[_Study, np.ndarray, ParameterDistributions]:
    """The paper arm's sample study, its (samples, P) parameter table (drawn by
    :func:`~limbsim.studies.uncertainty.driver.draw`) and the distributions: for
    :func:`monte_carlo` and for the bands of a capability map. ``samples`` and ``seed`` are
    checked already; the distributions, the balanced joints and the load site here."""
    dists = _paper_distributions(distributions)
    named = checked_names(balanced, model.joint_names)  # the one check of every entry point
    balanced = tuple(j for j in model.joint_names if j in named)  # in the model's order
    model.site_id(load_site)  # raises listing the load sites
    names, table = draw(dists.varied(model.muscle_names), samples, seed)
    study = _Study(objective=objective, bounds=bounds, balanced=balanced, load_site=load_site,
                   load_direction=tuple(float(v) for v in load_direction), load_N=load_N,
                   parameter_names=names, model=ModelReference.of(model))
    return study, table, dists


def _map_cells(cells: Any, settings: Any, held: np.ndarray
               ) -> tuple[Model, Any, Sequence[str] | None]:
    """The model a map was made of, the posture of each held cell (the paper arm: an (N, 3)
    array of its ``shoulder_rad``, ``elbow_rad``, ``wrist_rad``; another model:
    :func:`~limbsim.studies.uncertainty.models.map_cell_postures`) and the ``balanced=`` to give
    :func:`monte_carlo` (None: the model was loaded balancing the map's coordinates).

    Raises:
        ValueError: the map lacks a posture variable, or a held cell's posture is not finite.
    """
    if not settings.paper_arm:
        model, postures = map_cell_postures(cells, settings, held)
        return model, postures, None
    names = ("shoulder_rad", "elbow_rad", "wrist_rad")
    missing = [n for n in names if n not in cells]
    if missing:
        raise ValueError(f"The paper arm's map has no posture variable {missing[0]!r}; give "
                         f"the map as limbsim.studies.maps.study made it (or read_map wrote it).")
    q = np.stack([np.asarray(cells[n].values, dtype=float)[held] for n in names], axis=-1)
    if not np.all(np.isfinite(q)):
        raise ValueError("The map's posture is not finite in a cell it holds (status ok); "
                         "the map is damaged: make it again.")
    return load_model(settings.variant, centre_of_mass=settings.centre_of_mass), q, settings.balanced


def _capability_bands(cap_map: Any, settings: Any, *, samples: Any, seed: Any,
                      quantiles: Sequence[float], distributions: Any,
                      executor: Executor | None) -> Any:
    """:func:`map_bands` of a capability map: its held cells' postures and the sample study of
    the map's kind of model, handed to
    :func:`limbsim.studies.uncertainty.capability_bands.capability_bands`."""
    held = np.asarray(cap_map["status"].values) == 0
    if not held.any():
        raise ValueError("The capability map holds no cell (no status ok); there is nothing to "
                         "sample.")
    model, postures, balanced = _map_cells(cap_map, settings, held)
    checked_sampling(samples, seed)
    problem = dict(samples=samples, seed=seed, objective=Objective.parse(settings.objective),
                   bounds=Bounds.parse(settings.bounds), load_site=settings.site,
                   load_direction=settings.direction, load_N=0.0)
    if model.package is None:  # a MuJoCo model balances the coordinates it was loaded with
        study, table, _ = model_study(model, distributions, **problem)
    else:
        study, table, _ = _paper_study(model, distributions, balanced=balanced, **problem)
    return capability_bands(cap_map, study, postures, table, seed=seed, quantiles=quantiles,
                            executor=executor)


def plot_settling(result: MonteCarloResult, path: str | Path, *,
                  postures: Sequence[int] | None = None, title: str | None = None) -> Path:
    """A PNG of how the 5/50/95 % bands settle as samples grow: the bands of strength, of the
    largest activation and (of the median over postures) band width, computed over the first
    n samples for n = 2, 3, ..., S, at a few postures (default: 3 spread over the array).

    The first n samples of one Latin hypercube of S are not a hypercube of n: the curves show
    how the estimate of this study settles, not the error of a smaller study.
    """
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    n_post = result.postures_rad.shape[0]
    picks = list(postures) if postures is not None else sorted(
        {0, n_post // 2, n_post - 1})
    counts = np.arange(2, result.n_samples + 1)
    qs = np.array(DEFAULT_QUANTILES)
    held = result.held[:, picks]
    picked_strength = result.strength_N[:, picks]
    picked_activation = np.where(held, result.max_activation[:, picks], np.nan)
    with _quiet_all_nan():  # the same quantiles as bands(samples=n), at the picked postures
        strength = np.array([np.nanquantile(picked_strength[:s], qs, axis=0) for s in counts])
        activation = np.array([np.nanquantile(picked_activation[:s], qs, axis=0)
                               for s in counts])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, data, label in ((axes[0], strength, "strength (largest holdable load) [N]"),
                            (axes[1], activation, f"largest activation at {result.load_N:g} N")):
        for c, p in enumerate(picks):
            deg = np.degrees(result.postures_rad[p]).round().astype(int)
            colour = colours[c % len(colours)]
            ax.plot(counts, data[:, 1, c], color=colour,
                    label=f"posture {p}: ({deg[0]}, {deg[1]}, {deg[2]})°")
            ax.fill_between(counts, data[:, 0, c], data[:, 2, c], color=colour, alpha=0.2)
        ax.set_xlabel("samples")
        ax.set_ylabel(label)
        ax.set_xscale("log", base=2)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title or (f"Monte Carlo bands (5/50/95 %) as samples grow: "
                           f"{result.objective.name}, {result.load_N:g} N, seed {result.seed}"))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def map_bands(effort_map: Any, *, samples: int = 64, seed: int = 0,
              quantiles: Sequence[float] = DEFAULT_QUANTILES,
              distributions: ParameterDistributions | ModelDistributions | None = None,
              executor: Executor | None = None) -> Any:
    """Per-cell Monte Carlo bands of a loaded map: strength, effort and every muscle's force.

    Each cell the map holds (status ``ok``) is solved again, in the posture the map chose for it,
    under ``samples`` parameter sets (:func:`monte_carlo`, the map's own load, site, direction,
    objective, bounds and balanced joints); the other cells stay NaN. The map is an effort,
    endurance or joint-load map (each holds the same load, in the posture of least objective,
    in every cell) of any model: the paper arm (the cell's ``shoulder_rad``, ``elbow_rad``,
    ``wrist_rad``) or another model (its held posture, ``held_posture``, with the moved
    coordinates at the cell's ``<coordinate>_rad``/``_m``), loaded again by its source.
    A capability map (no load) gives instead, per held cell, the bands of its force polytope's
    volume, isotropic force and force along the weakest direction under the same draws
    (:mod:`limbsim.studies.uncertainty.capability_bands`).

    Args:
        effort_map: a map from :func:`limbsim.studies.maps.study.effort_map`, ``endurance_map``,
            ``joint_load_map`` or ``capability_map`` (or :func:`limbsim.studies.maps.study.read_map`).
        samples, seed, executor: as for :func:`monte_carlo`.
        distributions: as for :func:`monte_carlo`: the paper arm's
            :class:`ParameterDistributions`, another model's
            :class:`~limbsim.studies.uncertainty.models.ModelDistributions` (default: the model's own).
        quantiles: the band's quantiles (default 5, 50 and 95 %).

    Returns:
        An ``xarray.Dataset`` on the map's ``x``, ``z`` grid with a ``quantile`` dimension:
        ``strength_N_band``, ``objective_value_band``, ``max_activation_band``,
        ``force_N_band`` (also per ``muscle``) and ``held_fraction`` (the share of samples that
        hold the map's load); the map's settings and the sampling in its attributes. A
        capability map: :func:`limbsim.studies.uncertainty.capability_bands.capability_bands`'s dataset.

    Raises:
        ValueError: a strength map (no load, no chosen posture), a map with no
            held cell, a map without a posture variable of its cells (or not finite where held),
            the distributions of the other kind of model (as :func:`monte_carlo`).
    """
    import xarray as xr  # noqa: PLC0415  (the maps extra)

    settings = settings_of(effort_map)
    if settings.kind == "capability":  # no load: its polytope's bands
        return _capability_bands(effort_map, settings, samples=samples, seed=seed,
                                 quantiles=quantiles, distributions=distributions, executor=executor)
    if settings.kind not in LOADED_KINDS:
        raise ValueError(f"map_bands takes an effort map, or an endurance or joint-load map (its "
                         f"cells hold a load in the posture chosen for it); got a {settings.kind} map, which "
                         f"has no load: make an effort map of the same grid.")
    status = np.asarray(effort_map["status"].values)
    held = status == 0
    if not held.any():
        raise ValueError(f"The {settings.kind} map holds its load in no cell; there is nothing "
                         f"to sample.")
    model, q, balanced = _map_cells(effort_map, settings, held)
    result = monte_carlo(model, q, settings.load_N, samples=samples, seed=seed,
                         objective=settings.objective, bounds=settings.bounds,
                         balanced=balanced, load_site=settings.site,
                         load_direction=settings.direction, distributions=distributions,
                         executor=executor)
    b = result.bands(quantiles)
    shape = status.shape
    nq, k = len(b.quantiles), len(result.muscle_names)

    def grid(values: np.ndarray, extra: tuple[int, ...] = ()) -> np.ndarray:
        """(nq, cells[, K]) on the held cells -> (nq, *shape[, K]) on the grid, NaN elsewhere."""
        out = np.full((values.shape[0], *shape, *extra), np.nan)
        out[(slice(None), held)] = values
        return out

    dims = tuple(effort_map["status"].dims)
    fraction = np.full(shape, np.nan)
    fraction[held] = b.held_fraction
    units = result.objective.units
    return xr.Dataset(
        {
            "strength_N_band": (("quantile", *dims), grid(b.strength_N),
                                {"units": "N", "long_name": "largest holdable load"}),
            "objective_value_band": (("quantile", *dims), grid(b.objective_value),
                                     {"units": units, "long_name": result.objective.value}),
            "max_activation_band": (("quantile", *dims), grid(b.max_activation),
                                    {"units": "1", "long_name": "largest activation (Eq. 13)"}),
            "force_N_band": (("quantile", *dims, "muscle"), grid(b.forces_N, (k,)),
                             {"units": "N", "long_name": "muscle force"}),
            "held_fraction": (dims, fraction,
                              {"units": "1", "long_name": "share of samples holding the load"}),
        },
        coords={"x": effort_map["x"], "z": effort_map["z"], "quantile": b.quantiles,
                "muscle": list(result.muscle_names)},
        attrs={"settings": effort_map.attrs["settings"], "samples": int(samples),
               "seed": int(seed), "sampling": "Latin hypercube (scipy.stats.qmc)",
               "cells": int(held.sum()), "quantiles": list(map(float, b.quantiles)),
               "n_quantiles": nq})
