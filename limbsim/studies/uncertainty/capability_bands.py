"""Monte Carlo bands of a capability map: per held cell, the quantiles of its polytope.

:func:`limbsim.studies.uncertainty.study.map_bands` sends a capability map (:func:`limbsim.studies.maps.study.capability_map`)
here. Each cell the map holds (status ``ok``) keeps the posture the map chose for it; under each
of ``samples`` parameter sets, drawn as :func:`limbsim.studies.uncertainty.study.monte_carlo` draws them (the
same distributions, the same seeded Latin hypercube: same seed, same sets), the force polytope
(:func:`limbsim.capability.force_polytope`) of that posture is computed again as the map
computes it (:mod:`limbsim.studies.maps.cells`: the unloaded statics, ``Jb`` from 1 N loads along world
X, Y, Z at the map's site, the map's balanced joints and force bounds) on the sample's model:

* the paper arm: :func:`limbsim.studies.uncertainty.distributions.perturbed_model` of the sample's
  :class:`~limbsim.studies.uncertainty.distributions.SampleValues`, its moment arms times the sample's moment-arm
  scale (as ``monte_carlo`` applies it);
* another model: :func:`limbsim.model.parameters.perturbed_mujoco` of the sample's
  :func:`~limbsim.studies.uncertainty.models.change_from_named`, rebuilt.

Per cell: the quantiles of the polytope's volume, of the isotropic force and of the largest
force along the weakest direction (over the samples whose polytope is not empty; NaN when none
is), and the share of samples with a non-empty polytope (``held_fraction``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from concurrent.futures import Executor
from typing import Any

import numpy as np

from limbsim.studies.executors import cached
import limbsim
from limbsim.capability import CapabilityStatus, force_polytope
from limbsim.model.loading import load_model
from limbsim.model.model import Model
from limbsim.model.parameters import perturbed_mujoco, rebuilt
from limbsim.statics.engine import StaticsEngine
from limbsim.statics.general import SiteLoad
from limbsim.statics.mechanics import PointLoad
from limbsim.studies.maps.settings import load_map_model
from limbsim.studies.uncertainty.driver import checked_sampling, draw, run_tasks
from limbsim.studies.uncertainty.models import (
    ModelDistributions,
    change_from_named,
    map_cell_postures,
)

__all__ = ["PaperSampling", "capability_bands", "sample_parameters", "sample_polytopes"]

VALUES = ("polytope_volume", "isotropic_force_N", "weakest_force_N")
_LONG = {"polytope_volume": ("polytope volume", "N^d"),
         "isotropic_force_N": ("isotropic force", "N"),
         "weakest_force_N": ("largest force along the weakest direction", "N")}


@dataclass(frozen=True)
class PaperSampling:
    """The paper arm's sampling, as :mod:`limbsim.studies.uncertainty.study` defines it (given by
    ``map_bands``, so that this module does not import that one): its
    ``ParameterDistributions`` class, ``SampleValues`` class and ``perturbed_model``."""

    distributions: Any
    values: Any
    perturbed_model: Callable[..., Any]


def sample_parameters(model: Any, site: str, samples: int, seed: int, distributions: Any,
                      paper: PaperSampling) -> tuple[tuple[str, ...], np.ndarray, Any]:
    """The parameter names, the (samples, P) table and the distributions, drawn as
    :func:`limbsim.studies.uncertainty.study.monte_carlo` draws them for ``model`` with its load at ``site``.

    Raises:
        ValueError: fewer than 2 samples, a seed that is not an integer >= 0, the distributions
            of the other kind of model.
    """

    ParameterDistributions = paper.distributions  # noqa: N806  (a class)

    checked_sampling(samples, seed)
    if isinstance(model, Model) and model.package is None:
        if distributions is not None and not isinstance(distributions, ModelDistributions):
            raise ValueError(f"A MuJoCo model's map draws from limbsim.studies.uncertainty.models."
                             f"ModelDistributions; got {type(distributions).__name__}.")
        dists = distributions if distributions is not None else ModelDistributions()
        varied = dists.varied(model, site)
    else:
        if distributions is not None and not isinstance(distributions, ParameterDistributions):
            raise ValueError(f"The paper arm's map draws from limbsim.studies.uncertainty.study."
                             f"ParameterDistributions; got {type(distributions).__name__}.")
        dists = distributions if distributions is not None else ParameterDistributions()
        varied = dists.varied(model.muscle_names)
    names, table = draw(varied, samples, seed)  # monte_carlo's draw
    return names, table, dists


def _nominal(settings: Any) -> Any:
    if settings.paper_arm:
        return load_model(settings.variant, centre_of_mass=settings.centre_of_mass)
    return load_map_model(settings)


def sample_polytopes(settings: Any, postures: Sequence[Any], names: Sequence[str],
                     row: np.ndarray, paper: PaperSampling) -> dict[str, np.ndarray]:
    """One sample's (N,) volume, isotropic force and weakest-direction force at each posture
    (NaN where the polytope is empty), computed as :mod:`limbsim.studies.maps.cells` computes a
    capability cell (a task: the nominal model is loaded once per process and thread)."""

    model = cached(("limbsim.studies.uncertainty.capability_bands", settings), lambda: _nominal(settings))
    if settings.paper_arm:
        Load: Any = PointLoad  # noqa: N806  (a class)

        values = paper.values.from_named(model.n_muscles, names, row, model.muscle_names)
        sample, _ = paper.perturbed_model(model, values, load_site=settings.site)
        scale = np.asarray(values.moment_arm_scale, dtype=float)
    else:
        Load = SiteLoad  # noqa: N806  (a class)

        sample = rebuilt(model, perturbed_mujoco(model, change_from_named(names, row)))
        scale = np.ones(len(model.muscle_names))
    solver = limbsim.PostureSolver(sample, objective=settings.objective, bounds=settings.bounds,
                                   balanced=settings.balanced, backend="fast")
    engine = StaticsEngine(sample)
    out = {name: np.full(len(postures), np.nan) for name in VALUES}
    out["held"] = np.zeros(len(postures), dtype=bool)
    for i, posture in enumerate(postures):
        st = engine.compute(posture, [])
        curves = solver.solve(posture, []).hill if settings.paper_arm else st.curves
        rows = [list(st.joint_names).index(j) for j in solver.balanced]
        jac = np.array([np.asarray(engine.compute(
            posture, [Load(settings.site, tuple(float(v) for v in e))]).load_torque_Nm)
            for e in np.eye(3)]).T[rows]
        lower, upper = solver.problem.formulation.force_bounds(curves.active_force_N,
                                                               curves.passive_force_N)
        p = force_polytope(np.asarray(st.moment_arms_m)[rows] * scale, lower, upper,
                           np.asarray(st.required_torque_Nm)[rows], jac)
        if p.status is CapabilityStatus.EMPTY:
            continue
        weakest = np.asarray(p.weakest_direction, dtype=float)
        out["held"][i] = True
        out["polytope_volume"][i] = float(p.volume)
        out["isotropic_force_N"][i] = float(p.isotropic_force_N)
        out["weakest_force_N"][i] = (float(p.largest_force_N(weakest))
                                     if np.all(np.isfinite(weakest)) else math.nan)
    return out


def capability_bands(cap_map: Any, settings: Any, *, samples: int, seed: int,
                     quantiles: Sequence[float], distributions: Any,
                     executor: Executor | None, paper: PaperSampling) -> Any:
    """:func:`limbsim.studies.uncertainty.study.map_bands` of a capability map (the module docstring);
    ``paper``: the paper arm's sampling, from :mod:`limbsim.studies.uncertainty.study`.

    Raises:
        ValueError: a map with no held cell, without (or with a non-finite) posture variable of
            a held cell, bad samples, seed or quantiles, the other kind of model's distributions.

    Returns:
        An ``xarray.Dataset`` on the map's grid with a ``quantile`` dimension:
        ``polytope_volume_band``, ``isotropic_force_N_band``, ``weakest_force_N_band``; every
        sample's values (``<value>_samples``, a ``sample`` dimension), the drawn ``parameters``
        (``sample`` x ``parameter``) and ``held_fraction``; the map's settings and the sampling
        in its attributes.
    """
    import xarray as xr  # noqa: PLC0415  (the maps extra)

    held = np.asarray(cap_map["status"].values) == 0
    if not held.any():
        raise ValueError("The capability map holds no cell (no status ok); there is nothing to "
                         "sample.")
    if settings.paper_arm:
        axes = ("shoulder_rad", "elbow_rad", "wrist_rad")
        missing = [n for n in axes if n not in cap_map]
        if missing:
            raise ValueError(f"The paper arm's map has no posture variable {missing[0]!r}; give "
                             f"the map as limbsim.studies.maps.study made it (or read_map wrote it).")
        q = np.stack([np.asarray(cap_map[n].values, dtype=float)[held] for n in axes], axis=-1)
        if not np.all(np.isfinite(q)):
            raise ValueError("The map's posture is not finite in a cell it holds (status ok); "
                             "the map is damaged: make it again.")
        postures: list[Any] = list(q)
    else:
        _, postures = map_cell_postures(cap_map, settings, held)
    model = cached(("limbsim.studies.uncertainty.capability_bands", settings), lambda: _nominal(settings))
    names, table, _ = sample_parameters(model, settings.site, samples, seed, distributions, paper)
    qs = np.asarray(quantiles, dtype=float)
    if qs.ndim != 1 or qs.size == 0 or not np.all((qs >= 0) & (qs <= 1)):
        raise ValueError(f"quantiles must be values in [0, 1]; got {list(quantiles)!r}.")
    results = run_tasks(sample_polytopes, ((settings, postures, names, row, paper) for row in table),
                        executor)
    stack = {name: np.stack([r[name] for r in results]) for name in (*VALUES, "held")}  # (S, N)
    shape = held.shape
    dims = tuple(cap_map["status"].dims)
    variables: dict[str, Any] = {}
    import warnings  # noqa: PLC0415

    for name in VALUES:
        long, units = _LONG[name]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a cell no sample holds: NaN
            band = np.nanquantile(stack[name], qs, axis=0)
        grid = np.full((len(qs), *shape), np.nan)
        grid[(slice(None), held)] = band
        per_sample = np.full((len(table), *shape), np.nan)
        per_sample[(slice(None), held)] = stack[name]
        variables[f"{name}_band"] = (("quantile", *dims), grid,
                                     {"units": units, "long_name": long})
        variables[f"{name}_samples"] = (("sample", *dims), per_sample,
                                        {"units": units, "long_name": long})
    fraction = np.full(shape, np.nan)
    fraction[held] = np.mean(stack["held"], axis=0)
    variables["held_fraction"] = (dims, fraction, {
        "units": "1", "long_name": "share of samples with a non-empty polytope"})
    variables["parameters"] = (("sample", "parameter"), table, {"long_name": "drawn parameters"})
    return xr.Dataset(
        variables,
        coords={"x": cap_map["x"], "z": cap_map["z"], "quantile": qs,
                "sample": np.arange(len(table)), "parameter": list(names)},
        attrs={"settings": cap_map.attrs["settings"], "samples": int(samples),
               "seed": int(seed), "sampling": "Latin hypercube (scipy.stats.qmc)",
               "cells": int(held.sum()), "quantiles": list(map(float, qs)),
               "n_quantiles": len(qs)})
