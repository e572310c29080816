"""Monte Carlo bands of a capability map: per held cell, the quantiles of its polytope.

:func:`limbsim.studies.uncertainty.study.map_bands` sends a capability map (:func:`limbsim.studies.maps.study.capability_map`)
here, with the posture of each cell the map holds (status ``ok``), the sample study of the map's
kind of model (a :class:`~limbsim.studies.uncertainty.driver.SampleStudy`: the paper arm's of
:mod:`limbsim.studies.uncertainty.study`, another model's of
:mod:`limbsim.studies.uncertainty.models`) and its ``samples`` parameter sets, drawn as
:func:`limbsim.studies.uncertainty.study.monte_carlo` draws them (the same distributions, the
same seeded Latin hypercube: same seed, same sets). Under each set the force polytope
(:func:`limbsim.capability.force_polytope`) of each posture is computed again as the map
computes it (:mod:`limbsim.studies.maps.cells`: the unloaded statics, ``Jb`` from 1 N loads along world
X, Y, Z at the map's site, the map's balanced joints and force bounds) on the sample's model.
What differs between the kinds is the study's: the sample's model and its moment-arm scale
(:meth:`~limbsim.studies.uncertainty.driver.SampleStudy.sample_model`, as ``monte_carlo`` makes
them), the muscle curves (:meth:`~limbsim.studies.uncertainty.driver.SampleStudy.curves`) and the force-sharing
problem whose bounds the polytope takes (:meth:`~limbsim.studies.uncertainty.driver.SampleStudy.problem`).

Per cell: the quantiles of the polytope's volume, of the isotropic force and of the largest
force along the weakest direction (over the samples whose polytope is not empty; NaN when none
is), and the share of samples with a non-empty polytope (``held_fraction``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np

from limbsim.capability import CapabilityStatus, force_polytope
from limbsim.statics.engine import StaticsEngine
from limbsim.statics.mechanics import PointLoad
from limbsim.studies.uncertainty.driver import SampleStudy, run_tasks

__all__ = ["capability_bands", "sample_polytopes"]

VALUES = ("polytope_volume", "isotropic_force_N", "weakest_force_N")
_LONG = {"polytope_volume": ("polytope volume", "N^d"),
         "isotropic_force_N": ("isotropic force", "N"),
         "weakest_force_N": ("largest force along the weakest direction", "N")}


def sample_polytopes(study: SampleStudy, postures: Sequence[Any], row: np.ndarray
                     ) -> dict[str, np.ndarray]:
    """One sample's (N,) volume, isotropic force and weakest-direction force at each posture
    (NaN where the polytope is empty), computed as :mod:`limbsim.studies.maps.cells` computes a
    capability cell, on ``study``'s sample model of the parameters at ``row`` (a task)."""
    sample = study.sample_model(row)
    formulation = study.problem(sample).formulation
    engine = StaticsEngine(sample.model)
    out = {name: np.full(len(postures), np.nan) for name in VALUES}
    out["held"] = np.zeros(len(postures), dtype=bool)
    for i, posture in enumerate(postures):
        st = engine.compute(posture, [])
        active, passive = study.curves(sample, st)
        rows = [list(st.joint_names).index(j) for j in study.balanced]
        jac = np.array([np.asarray(engine.compute(
            posture, [PointLoad(study.load_site, tuple(float(v) for v in e))]).load_torque_Nm)
            for e in np.eye(3)]).T[rows]  # 1 N along world X, Y, Z
        lower, upper = formulation.force_bounds(active, passive)
        p = force_polytope(np.asarray(st.moment_arms_m)[rows] * sample.moment_arm_scale, lower,
                           upper, np.asarray(st.required_torque_Nm)[rows], jac)
        if p.status is CapabilityStatus.EMPTY:
            continue
        weakest = np.asarray(p.weakest_direction, dtype=float)
        out["held"][i] = True
        out["polytope_volume"][i] = float(p.volume)
        out["isotropic_force_N"][i] = float(p.isotropic_force_N)
        out["weakest_force_N"][i] = (float(p.largest_force_N(weakest))
                                     if np.all(np.isfinite(weakest)) else math.nan)
    return out


def capability_bands(cap_map: Any, study: SampleStudy, postures: Sequence[Any], table: np.ndarray,
                     *, seed: int, quantiles: Sequence[float], executor: Executor | None) -> Any:
    """:func:`limbsim.studies.uncertainty.study.map_bands` of a capability map (the module
    docstring): ``postures``, one per held cell of ``cap_map`` in its order; ``study``, the sample
    study of the map's kind of model (its ``parameter_names`` the columns of ``table``);
    ``table``, (samples, P) the parameter sets drawn with ``seed``.

    Raises:
        ValueError: bad quantiles, not one posture per held cell.

    Returns:
        An ``xarray.Dataset`` on the map's grid with a ``quantile`` dimension:
        ``polytope_volume_band``, ``isotropic_force_N_band``, ``weakest_force_N_band``; every
        sample's values (``<value>_samples``, a ``sample`` dimension), the drawn ``parameters``
        (``sample`` x ``parameter``) and ``held_fraction``; the map's settings and the sampling
        in its attributes.
    """
    import xarray as xr  # noqa: PLC0415  (the maps extra)

    held = np.asarray(cap_map["status"].values) == 0
    if int(held.sum()) != len(postures):
        raise ValueError(f"capability_bands needs one posture per held cell of the map "
                         f"({int(held.sum())}); got {len(postures)}.")
    names = study.parameter_names
    qs = np.asarray(quantiles, dtype=float)
    if qs.ndim != 1 or qs.size == 0 or not np.all((qs >= 0) & (qs <= 1)):
        raise ValueError(f"quantiles must be values in [0, 1]; got {list(quantiles)!r}.")
    results = run_tasks(sample_polytopes, ((study, postures, row) for row in table), executor)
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
        attrs={"settings": cap_map.attrs["settings"], "samples": len(table),
               "seed": int(seed), "sampling": "Latin hypercube (scipy.stats.qmc)",
               "cells": int(held.sum()), "quantiles": list(map(float, qs)),
               "n_quantiles": len(qs)})
