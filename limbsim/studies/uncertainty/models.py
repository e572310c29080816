"""Monte Carlo over the parameters of any MuJoCo model: 5/50/95 % bands of strength, effort and forces.

:func:`limbsim.studies.uncertainty.study.monte_carlo` hands a
:class:`~limbsim.model.model.Model` (``limbsim.load_model("myoarm")``,
``"myoelbow"``, an MJCF path) to :func:`model_monte_carlo`. It draws ``samples`` parameter sets
by a seeded Latin hypercube (``scipy.stats.qmc.LatinHypercube``: the same seed gives the same
sets, bit for bit) from :class:`ModelDistributions`, applies each to a copy of the MuJoCo model
(:mod:`limbsim.model.parameters` says exactly which arrays change and how MuJoCo reads them):

* ``fmax_scale[<muscle>]``: a factor on the muscle's F0 (active and passive force);
* ``optimal_length_scale[<muscle>]``: a factor on its ``L0``, the tendon-like part fixed;
* ``mass_scale[<body>]``: a factor on the body's mass and inertia (default: every body with mass
  that a balanced coordinate moves);
* ``site_offset_m[<site>.<x|y|z>]``: an offset [m] of a site in its body's frame (default: the
  load site; a muscle's via sites can be named too: MuJoCo's paths then move);

and solves every posture with MuJoCo's statics (:mod:`limbsim.statics.general`) and the
force sharing of :class:`limbsim.sharing.ForceSharingProblem` (F01-F03 by the batched dual Newton
of :class:`limbsim.statics.batched.FastSharing`, with its cvxpy fallback). The strength is the largest
load along the load direction that the muscles can hold (:func:`limbsim.sharing.largest_load.largest_loads`:
closed form for up to 3 balanced coordinates, one LP per posture beyond). The
result is a :class:`limbsim.studies.uncertainty.study.MonteCarloResult`, its postures an (N, Z) array over
the model's independent coordinates (``coordinate_names``). The closed-loop check in MuJoCo that
``PostureSolver`` runs is not run per sample. The draw, the samples (on an executor too), the force
sharing and the result's fields are the paper arm's too: :mod:`limbsim.studies.uncertainty.driver`.
:func:`model_study` makes the model's sample study and draws its parameter sets, for the Monte
Carlo and for the bands of a capability map (:mod:`limbsim.studies.uncertainty.capability_bands`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
import scipy.stats

from limbsim.sharing.largest_load import largest_loads
from limbsim.muscles.muscle_model import SPECIFIC_TENSION_PA
from limbsim.model.model import Model
from limbsim.model.reference import ModelReference
from limbsim.studies.executors import cached
from limbsim.statics.engine import StaticsEngine
from limbsim.model.parameters import AXES, ModelChange, massive_bodies, perturbed_mujoco, rebuilt
from limbsim.sharing import Bounds, Objective
from limbsim.studies.maps.cells import posture_variable
from limbsim.studies.maps.settings import load_map_model
from limbsim.studies.uncertainty.driver import (SampleModel, SampleStatics, SampleStudy,
                                                checked_run, distribution_support, draw,
                                                force_bounds, run_samples, sample_row)
from limbsim.statics.mechanics import PointLoad

__all__ = ["MODEL_SOURCES", "ModelDistributions", "UnitLoadStatics", "model_monte_carlo", "model_study", "sample_row",
           "checked_postures", "map_cell_postures", "unit_load_statics"]

MODEL_SOURCES: Mapping[str, str] = {
    "fmax_scale": "Lognormal, median 1, sigma 0.2, per muscle: as the paper arm's "
                  "(limbsim.studies.uncertainty.study.SOURCES['fmax_scale']).",
    "optimal_length_scale": "Lognormal, median 1, sigma 0.1, per muscle: an assumption, as the "
                            "paper arm's optimal fibre length.",
    "mass_scale": "Lognormal, median 1, sigma 0.1, per body: an assumption, as the paper arm's "
                  "segment masses.",
    "site_offset_m": "Normal, mean 0, SD 0.01 m per axis: an assumption, as the paper arm's "
                     "load offset (where a held object's weight acts).",
}
"""Where each default distribution of :class:`ModelDistributions` comes from."""

_POSITIVE = ("fmax_scale", "optimal_length_scale", "mass_scale")


@dataclasses.dataclass(frozen=True)
class ModelDistributions:
    """What the Monte Carlo of a MuJoCo model draws from: frozen ``scipy.stats`` distributions
    (anything with ``ppf`` and ``support``), or None to keep that parameter nominal.

    Attributes:
        fmax_scale: factor on each muscle's F0.
        optimal_length_scale: factor on each muscle's ``L0``.
        mass_scale: factor on the mass (and inertia) of each body in ``bodies``.
        site_offset_m: offset [m] of each site in ``sites`` along each axis of its body frame.
        bodies: the bodies whose mass varies; None: every body with mass a balanced coordinate
            moves (:func:`limbsim.model.parameters.massive_bodies`).
        sites: the sites that move; None: the load site.
        sources: what each default is based on (:data:`MODEL_SOURCES`).

    Raises:
        ValueError: a factor's distribution allows values below 0, or an entry is not a
            distribution.
    """

    fmax_scale: Any = dataclasses.field(default_factory=lambda: scipy.stats.lognorm(s=0.2))
    optimal_length_scale: Any = dataclasses.field(default_factory=lambda: scipy.stats.lognorm(s=0.1))
    mass_scale: Any = dataclasses.field(default_factory=lambda: scipy.stats.lognorm(s=0.1))
    site_offset_m: Any = dataclasses.field(default_factory=lambda: scipy.stats.norm(0.0, 0.01))
    bodies: Sequence[str] | None = None
    sites: Sequence[str] | None = None
    sources: Mapping[str, str] = dataclasses.field(default_factory=lambda: dict(MODEL_SOURCES))

    def __post_init__(self) -> None:
        for name in (*_POSITIVE, "site_offset_m"):
            support = distribution_support("ModelDistributions", name, getattr(self, name))
            if support is None:
                continue
            low = support[0]
            if name in _POSITIVE and low < 0:
                raise ValueError(f"ModelDistributions.{name} allows negative values (its support starts "
                                 f"at {low:g}); a factor must stay > 0. Use a distribution on (0, inf), "
                                 f"e.g. scipy.stats.lognorm(s=0.2).")

    def varied(self, model: Model, load_site: str) -> list[tuple[str, Any]]:
        """``(parameter name, distribution)`` of every varied parameter, in sample order."""
        bodies = massive_bodies(model) if self.bodies is None else tuple(self.bodies)
        sites = (load_site,) if self.sites is None else tuple(self.sites)
        out: list[tuple[str, Any]] = []
        for name, labels in (("fmax_scale", model.muscle_names),
                             ("optimal_length_scale", model.muscle_names),
                             ("mass_scale", bodies),
                             ("site_offset_m", [f"{s}.{a}" for s in sites for a in AXES])):
            dist = getattr(self, name)
            if dist is not None:
                out.extend((f"{name}[{label}]", dist) for label in labels)
        return out


def change_from_named(names: Sequence[str], values: Sequence[float]) -> ModelChange:
    """The :class:`ModelChange` of parameters named as :meth:`ModelDistributions.varied` names them."""
    tables: dict[str, dict[str, Any]] = {"fmax_scale": {}, "optimal_length_scale": {},
                                         "mass_scale": {}, "site_offset_m": {}}
    for name, value in zip(names, values):
        group, label = name[:-1].split("[", 1)
        if group == "site_offset_m":
            site, axis = label.rsplit(".", 1)
            offset = tables[group].setdefault(site, [0.0, 0.0, 0.0])
            offset[AXES.index(axis)] = float(value)
        else:
            tables[group][label] = float(value)
    return ModelChange(**tables)


@dataclasses.dataclass(frozen=True, eq=False)
class UnitLoadStatics:
    """The statics of one posture with a 1 N load: ``A F = fixed + s per_newton`` for a load s [N].

    Attributes:
        moment_arms_m: (J, K). fixed_torque_Nm: (J,) without the load. per_newton_Nm: (J,) the
        torque the muscles must supply per newton of load. active_force_N, passive_force_N,
        fmax_N: (K,) MuJoCo's ``F0 FL(L)``, ``F_PE(L)`` and ``F0``. qpos: (nq,).
    """

    moment_arms_m: np.ndarray
    fixed_torque_Nm: np.ndarray
    per_newton_Nm: np.ndarray
    active_force_N: np.ndarray
    passive_force_N: np.ndarray
    fmax_N: np.ndarray
    qpos: np.ndarray

    def bounds(self, bounds: Bounds) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` [N]: physiological ``F_PE, F_PE + F0 FL`` or the paper's ``0, F0``."""
        if bounds is Bounds.PHYSIOLOGICAL:
            return self.passive_force_N, self.passive_force_N + self.active_force_N
        return np.zeros_like(self.fmax_N), self.fmax_N


def unit_load_statics(engine: StaticsEngine, posture: Mapping[str, float], site: str,
                      direction: np.ndarray) -> UnitLoadStatics:
    """MuJoCo's statics (``engine``'s model) at ``posture`` with 1 N at ``site`` along
    ``direction`` (world frame)."""
    st = engine.compute(posture, [PointLoad(site, tuple(direction))])
    load = np.asarray(st.load_torque_Nm, dtype=float)
    return UnitLoadStatics(
        moment_arms_m=np.asarray(st.moment_arms_m, dtype=float),
        fixed_torque_Nm=np.asarray(st.required_torque_Nm, dtype=float) + load,
        per_newton_Nm=-load, active_force_N=np.asarray(st.curves.active_force_N, dtype=float),
        passive_force_N=np.asarray(st.curves.passive_force_N, dtype=float),
        fmax_N=np.asarray(st.curves.fmax_N, dtype=float), qpos=np.asarray(st.qpos, dtype=float))


def checked_postures(model: Model, postures: Any) -> tuple[np.ndarray, list[dict[str, float]]]:
    """(N, Z) values of every independent coordinate, and the mappings, for N postures given as a
    sequence of ``{coordinate: value}`` mappings or an (N, Z) array (each checked by ``model.qpos``)."""
    names = model.coordinate_names
    if isinstance(postures, np.ndarray) or (isinstance(postures, (list, tuple)) and postures
                                            and not isinstance(postures[0], Mapping)):
        array = np.asarray(postures, dtype=float)
        if array.ndim != 2 or array.shape[1] != len(names) or len(array) == 0:
            raise ValueError(f"postures as an array need shape (N, {len(names)}), one value per "
                             f"independent coordinate of {model.source} ({', '.join(names[:6])}"
                             f"{', ...' if len(names) > 6 else ''}), N >= 1; got shape {array.shape}. "
                             f"Or give a list of {{coordinate: value}} mappings.")
        rows: list[Mapping[str, float]] = [dict(zip(names, r.tolist())) for r in array]
    else:
        rows = list(postures)
        if not rows or not all(isinstance(r, Mapping) for r in rows):
            raise ValueError(f"postures must be a non-empty list of {{coordinate: value}} mappings or "
                             f"an (N, {len(names)}) array; got {postures!r:.80}.")
    out, mappings = np.empty((len(rows), len(names))), []
    for i, row in enumerate(rows):
        try:
            q = model.qpos(row)
        except ValueError as exc:
            raise ValueError(f"Posture {i}: {exc}") from None
        out[i] = [q[c.qpos_index] for c in model.coordinates]
        mappings.append(dict(zip(names, out[i].tolist())))
    return out, mappings


@dataclasses.dataclass(frozen=True, eq=False)
class _Study(SampleStudy):
    """A MuJoCo model's sample: a :class:`ModelChange` on a copy of the model, MuJoCo's statics
    and curves (postures: ``{coordinate: value}`` mappings).

    Pickled for a worker, it carries the model's :class:`~limbsim.model.reference.ModelReference`
    instead of the model (myoArm's ``Model`` pickles to ~50 MB) where the model has one: the
    worker loads it once per process and thread, checked against the caller's fingerprint. A
    model that exists only in memory is pickled whole."""

    model: Model
    reference: ModelReference | None = None  # how a worker loads ``model`` again, if it can

    def __reduce__(self) -> tuple[Any, ...]:
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if self.reference is not None:
            fields["model"] = None  # the worker loads it by its reference
        return (_study_of, (fields,))

    def sample_model(self, row: np.ndarray) -> SampleModel:
        model = rebuilt(self.model, perturbed_mujoco(self.model, change_from_named(self.parameter_names, row)))
        fmax = np.asarray(model.muscle_curve_table.fmax_N, dtype=float)
        return SampleModel(model, np.ones(len(model.muscle_names)), fmax, fmax / SPECIFIC_TENSION_PA)

    def curves(self, sample: SampleModel, statics: Any) -> tuple[np.ndarray, np.ndarray]:
        return (np.asarray(statics.curves.active_force_N, dtype=float),
                np.asarray(statics.curves.passive_force_N, dtype=float))

    def sample_statics(self, postures: Sequence[Mapping[str, float]], row: np.ndarray) -> SampleStatics:
        sample = self.sample_model(row)
        engine = StaticsEngine(sample.model)
        direction = np.array(self.load_direction)
        sts = [unit_load_statics(engine, p, self.load_site, direction) for p in postures]
        arms = np.stack([s.moment_arms_m for s in sts])
        fixed = np.stack([s.fixed_torque_Nm for s in sts])
        per_newton = np.stack([s.per_newton_Nm for s in sts])
        f_ce = np.stack([s.active_force_N for s in sts])
        f_pe = np.stack([s.passive_force_N for s in sts])
        # this module's own call of the one entry (tests/test_one_largest_load.py)
        strength = largest_loads(arms, fixed, per_newton,
                                 *force_bounds(self.bounds, f_ce, f_pe, sample.fmax_N)).load
        return SampleStatics(self.problem(sample), arms, fixed, per_newton, f_ce, f_pe, strength)


def _study_of(fields: dict[str, Any]) -> _Study:
    """A :class:`_Study` unpickled: its model loaded by its reference where it was left out."""
    if fields["model"] is None:
        reference = fields["reference"]
        fields["model"] = cached(("limbsim.studies.uncertainty.models", reference),
                                 lambda: reference.load("Run the Monte Carlo without executor=, "
                                                        "or save the model as an MJCF file."))
    return _Study(**fields)


def model_study(model: Model, distributions: ModelDistributions | None, *, samples: int, seed: int,
                objective: Objective, bounds: Bounds, load_site: str,
                load_direction: Sequence[float], load_N: float) -> tuple[SampleStudy, np.ndarray,
                                                                         ModelDistributions]:
    """A MuJoCo model's sample study, its (samples, P) parameter table (drawn by
    :func:`~limbsim.studies.uncertainty.driver.draw` from ``distributions``, default
    :class:`ModelDistributions`) and the distributions: for :func:`model_monte_carlo` and for the
    bands of a capability map (:mod:`limbsim.studies.uncertainty.capability_bands`).
    ``samples`` and ``seed`` are checked already.

    Raises:
        ValueError: a paper-arm :class:`~limbsim.studies.uncertainty.study.ParameterDistributions`
            (or anything but :class:`ModelDistributions`); a parameter the model does not have.
    """
    if distributions is not None and not isinstance(distributions, ModelDistributions):
        raise ValueError(
            f"A MuJoCo model's Monte Carlo draws from limbsim.studies.uncertainty.models.ModelDistributions "
            f"(Fmax, optimal length, body mass, site offsets); got {type(distributions).__name__}. "
            f"The paper arm's moment-arm scale, centre-of-mass offset and load offset along the "
            f"hand are not parameters of a MuJoCo model: its moment arms come from its path "
            f"geometry (vary its via sites) and its load site moves by site_offset_m.")
    dists = distributions if distributions is not None else ModelDistributions()
    names, table = draw(dists.varied(model, load_site), samples, seed)
    perturbed_mujoco(model, change_from_named(names, table[0]))  # unknown names: one clear error now
    study = _Study(objective=objective, bounds=bounds, balanced=model.balanced, load_site=load_site,
                   load_direction=tuple(float(v) for v in load_direction), load_N=load_N,
                   parameter_names=names, model=model, reference=_reference(model))
    return study, table, dists


def _reference(model: Model) -> ModelReference | None:
    """The model's reference, or None for a model that exists only in memory."""
    try:
        return ModelReference.of(model)
    except ValueError:
        return None


def model_monte_carlo(model: Model, postures: Any, load_N: float, *, samples: int,
                      seed: int, objective: Objective | str, bounds: Bounds | str | None,
                      load_site: str | None, load_direction: Sequence[float],
                      distributions: ModelDistributions | None,
                      executor: Executor | None) -> dict[str, Any]:
    """:func:`limbsim.studies.uncertainty.study.monte_carlo` for a MuJoCo model: its arguments, and the fields
    of its :class:`~limbsim.studies.uncertainty.study.MonteCarloResult` (which that module builds;
    the samples are drawn and run by :mod:`limbsim.studies.uncertainty.driver`).

    Raises:
        ValueError: as ``monte_carlo``; no load site (a model without a default one needs
            ``load_site=``); a paper-arm :class:`~limbsim.studies.uncertainty.study.ParameterDistributions`
            (its moment-arm scale, centre-of-mass and load offsets are not parameters of a
            MuJoCo model: give :class:`ModelDistributions`).
    """
    site = load_site if load_site is not None else model.default_load_site
    if site is None:
        raise ValueError(f"{model.source} has no default load site; give load_site= (one of its "
                         f"sites: Model.site_names lists them).")
    model.load_site_id(site)
    load, direction, objective = checked_run(load_N, load_direction, samples, seed, objective)
    bounds = Bounds.PHYSIOLOGICAL if bounds is None else Bounds.parse(bounds)
    q, mappings = checked_postures(model, postures)
    study, table, dists = model_study(model, distributions, samples=samples, seed=seed,
                                      objective=objective, bounds=bounds, load_site=site,
                                      load_direction=direction, load_N=load)
    return dict(postures_rad=q, muscle_names=model.muscle_names, distributions=dists,
                coordinate_names=model.coordinate_names,
                **run_samples(study, tuple(mappings), table, seed, executor))


def map_cell_postures(cells: Any, settings: Any, held: np.ndarray) -> tuple[Model, list[dict[str, float]]]:
    """The model of a map of another model than the paper arm (loaded by its source, balancing
    the map's coordinates) and the posture of each held cell: the map's held posture
    (``settings.posture``) with the moved coordinates at the cell's values (``<coordinate>_rad``,
    ``_m`` for a slide), for :func:`limbsim.studies.uncertainty.study.map_bands`.

    Raises:
        ValueError: the map lacks a moved coordinate's variable, or a held cell's value is not
            finite (a map read from disk is checked, not trusted).
    """

    model = load_map_model(settings, balanced=tuple(settings.balanced))
    base = dict(settings.posture)
    columns = {}
    for c in settings.coordinates:
        name = posture_variable(model, c)
        if name not in cells:
            raise ValueError(f"The map of {settings.model!r} moves {c!r} but has no variable {name!r}; "
                             f"give the map as limbsim.studies.maps.study made it (or read_map wrote it).")
        values = np.asarray(cells[name].values, dtype=float)[held]
        if not np.all(np.isfinite(values)):
            raise ValueError(f"The map's {name!r} is not finite in a cell it holds (status ok); "
                             f"the map is damaged: make it again.")
        columns[c] = values
    postures = [{**base, **{c: float(v[i]) for c, v in columns.items()}}
                for i in range(int(np.count_nonzero(held)))]
    return model, postures
