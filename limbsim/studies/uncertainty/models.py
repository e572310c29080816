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
``PostureSolver`` runs is not run per sample.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
import scipy.stats
from scipy.stats import qmc

from limbsim.studies.executors import check_executor, executor_width, run_in_order
from limbsim.statics.batched import FAST_OBJECTIVES, FastSharing
from limbsim.sharing.largest_load import checked_load, largest_loads
from limbsim.muscles.muscle_model import SPECIFIC_TENSION_PA
from limbsim.model.model import Model
from limbsim.statics.engine import StaticsEngine
from limbsim.statics.general import SiteLoad
from limbsim.model.parameters import AXES, ModelChange, massive_bodies, perturbed_mujoco, rebuilt
from limbsim.sharing import Bounds, ForceSharingProblem, Objective, Status
from limbsim.model.loading import load_model
from limbsim.studies.maps.cells import posture_variable

__all__ = ["MODEL_SOURCES", "ModelDistributions", "UnitLoadStatics", "model_monte_carlo", "sample_row",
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
            dist = getattr(self, name)
            if dist is None:
                continue
            if not (hasattr(dist, "ppf") and hasattr(dist, "support")):
                raise ValueError(f"ModelDistributions.{name} must be a frozen scipy.stats "
                                 f"distribution (e.g. scipy.stats.lognorm(s=0.2)) or None; got {dist!r}.")
            low = float(dist.support()[0])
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
    st = engine.compute(posture, [SiteLoad(site, tuple(direction))])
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
class _Study:
    model: Model
    postures: tuple[Mapping[str, float], ...]
    objective: Objective
    bounds: Bounds
    load_site: str
    direction: tuple[float, float, float]
    load_N: float
    parameter_names: tuple[str, ...]


def _solve_sample(study: _Study, row: np.ndarray) -> dict[str, np.ndarray]:
    """One sample's strength, effort and forces at every posture (a task)."""
    model = rebuilt(study.model, perturbed_mujoco(study.model, change_from_named(study.parameter_names, row)))
    engine = StaticsEngine(model)
    direction = np.array(study.direction)
    sts = [unit_load_statics(engine, p, study.load_site, direction) for p in study.postures]
    arms = np.stack([s.moment_arms_m for s in sts])
    fixed = np.stack([s.fixed_torque_Nm for s in sts])
    per_newton = np.stack([s.per_newton_Nm for s in sts])
    f_ce = np.stack([s.active_force_N for s in sts])
    f_pe = np.stack([s.passive_force_N for s in sts])
    fmax = sts[0].fmax_N
    lower, upper = zip(*(s.bounds(study.bounds) for s in sts))
    strength = largest_loads(arms, fixed, per_newton, np.stack(lower), np.stack(upper)).load
    problem = ForceSharingProblem(muscle_names=model.muscle_names, joint_names=model.balanced,
                                  fmax_N=fmax, pcsa_m2=fmax / SPECIFIC_TENSION_PA,
                                  objective=study.objective, bounds=study.bounds)
    return sample_row(problem, arms, fixed, per_newton, f_ce, f_pe, study.load_N, strength)


def sample_row(problem: Any, arms: np.ndarray, fixed: np.ndarray, per_newton: np.ndarray,
               f_ce: np.ndarray, f_pe: np.ndarray, load_N: float, strength: np.ndarray
               ) -> dict[str, np.ndarray]:
    """One Monte Carlo sample's row over its postures (the paper arm's and any model's): the
    force sharing of ``load_N`` by the dual Newton, the largest activation (Eq. 13, where the
    active force is > 0), with the strengths already computed."""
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


def model_monte_carlo(model: Model, postures: Any, load_N: float, *, samples: int,
                      seed: int, objective: Objective | str, bounds: Bounds | str | None,
                      load_site: str | None, load_direction: Sequence[float],
                      distributions: ModelDistributions | None,
                      executor: Executor | None) -> dict[str, Any]:
    """:func:`limbsim.studies.uncertainty.study.monte_carlo` for a MuJoCo model: its arguments, and the fields
    of its :class:`~limbsim.studies.uncertainty.study.MonteCarloResult` (which that module builds).

    Raises:
        ValueError: as ``monte_carlo``; no load site (a model without a default one needs
            ``load_site=``); a paper-arm :class:`~limbsim.studies.uncertainty.study.ParameterDistributions`
            (its moment-arm scale, centre-of-mass and load offsets are not parameters of a
            MuJoCo model: give :class:`ModelDistributions`).
    """
    if distributions is not None and not isinstance(distributions, ModelDistributions):
        raise ValueError(
            f"A MuJoCo model's Monte Carlo draws from limbsim.studies.uncertainty.models.ModelDistributions "
            f"(Fmax, optimal length, body mass, site offsets); got {type(distributions).__name__}. "
            f"The paper arm's moment-arm scale, centre-of-mass offset and load offset along the "
            f"hand are not parameters of a MuJoCo model: its moment arms come from its path "
            f"geometry (vary its via sites) and its load site moves by site_offset_m.")
    site = load_site if load_site is not None else model.default_load_site
    if site is None:
        raise ValueError(f"{model.source} has no default load site; give load_site= (one of its "
                         f"sites: Model.site_names lists them).")
    model.load_site_id(site)
    load, direction = checked_load(load_N, load_direction)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ValueError(f"samples must be an integer >= 2; got {samples!r}.")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0 (the same seed gives the same samples); got {seed!r}.")
    objective = Objective.parse(objective)
    if objective not in FAST_OBJECTIVES:
        raise ValueError(f"monte_carlo solves F01, F02 and F03 (the batched solver's); got {objective.name}.")
    bounds = Bounds.PHYSIOLOGICAL if bounds is None else Bounds.parse(bounds)
    q, mappings = checked_postures(model, postures)
    dists = distributions if distributions is not None else ModelDistributions()
    varied = dists.varied(model, site)
    names = tuple(n for n, _ in varied)
    if varied:
        unit = qmc.LatinHypercube(d=len(varied), seed=seed).random(int(samples))
        table = np.column_stack([dist.ppf(unit[:, i]) for i, (_, dist) in enumerate(varied)])
    else:
        table = np.zeros((int(samples), 0))
    perturbed_mujoco(model, change_from_named(names, table[0]))  # unknown names: one clear error now
    study = _Study(model=model, postures=tuple(mappings), objective=objective, bounds=bounds,
                   load_site=site, direction=tuple(float(v) for v in direction), load_N=load,
                   parameter_names=names)
    tasks = ((study, row) for row in table)
    if executor is None:
        results = [_solve_sample(*t) for t in tasks]
    else:
        ex = check_executor(executor)
        results = [f.result() for _, f in run_in_order(ex, _solve_sample, tasks, 2 * executor_width(ex))]
    stack = {key: np.stack([r[key] for r in results]) for key in results[0]}
    statuses = np.array([s.name for s in Status])[stack["status_code"]]
    return dict(
        postures_rad=q, load_N=load, load_site=site, load_direction=study.direction,
        objective=objective, bounds=bounds, balanced=model.balanced,
        muscle_names=model.muscle_names, parameter_names=names, parameters=table, seed=int(seed),
        strength_N=stack["strength_N"], objective_value=stack["objective_value"],
        max_activation=stack["max_activation"], forces_N=stack["forces_N"], status=statuses,
        distributions=dists, coordinate_names=model.coordinate_names)


def map_cell_postures(cells: Any, settings: Any, held: np.ndarray) -> tuple[Model, list[dict[str, float]]]:
    """The model of a map of another model than the paper arm (loaded by its source, balancing
    the map's coordinates) and the posture of each held cell: the map's held posture
    (``settings.posture``) with the moved coordinates at the cell's values (``<coordinate>_rad``,
    ``_m`` for a slide), for :func:`limbsim.studies.uncertainty.study.map_bands`.

    Raises:
        ValueError: the map lacks a moved coordinate's variable, or a held cell's value is not
            finite (a map read from disk is checked, not trusted).
    """

    model = load_model(settings.model, balanced=settings.balanced)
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
