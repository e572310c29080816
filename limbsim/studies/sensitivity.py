"""Sensitivities of muscle forces, effort and strength to the model's parameters, exactly.

The cheap first answer before sampling (:mod:`limbsim.studies.uncertainty.study`): at one posture and load,
how much does each muscle's force, the objective value and the largest holdable load change per
unit change of each parameter? Not by re-solving, but from the optimality conditions at the
solution (implicit differentiation on the active set).

The method (implicit differentiation of the force sharing's KKT conditions on its active set,
the envelope theorem for the objective, Danskin's theorem on the strength LP's dual) is one for
every model kind: :func:`limbsim.studies.sensitivity_method.differentiate`, which returns the
:class:`Sensitivities`. This module builds the paper arm's partials of its statics
(:class:`~limbsim.studies.sensitivity_method.Partials`) and hands them to it.

Parameters (``K`` muscles; each named as in :attr:`Sensitivities.parameter_names`):

* ``fmax_N[m]`` (N): muscle m's Fmax, with its PCSA (limbsim's PCSA = Fmax / one specific
  tension) and its Hill forces F_CE, F_PE, which scale with it: so its upper bound, its lower
  bound under the physiological bounds (``d bound / d Fmax = bound / Fmax``), F02's stress and
  F03's weight;
* ``moment_arm_scale[m]`` (1, at 1): a factor on muscle m's moment arms (its column of A);
* ``segment_mass_kg[s]`` (kg) for s in arm, forearm, hand: the MuJoCo body's mass (its gravity
  torque, from MuJoCo's COM Jacobian);
* ``load_N`` (N): the load's magnitude (the strength does not depend on it: 0).

A derivative is one-sided where the active set is about to change (a free muscle at a bound, a
bound muscle whose multiplier is 0) or the largest load sits at a vertex; ``degenerate`` and
``strength_unique`` say so. Checked against finite differences of the reference solver in
tests/test_sensitivity.py.

These are the paper arm's parameters. For any MuJoCo model (a
:class:`~limbsim.model.model.Model`) :func:`sensitivities` differentiates in
the parameters that model has (Fmax, optimal lengths, body masses, site positions, the load):
:mod:`limbsim.studies.sensitivity_models`, with the same :class:`Sensitivities` result.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from limbsim.sharing.largest_load import checked_load, largest_loads
from limbsim.statics.mechanics import PointLoad
from limbsim.model.model import Model
from limbsim.studies.sensitivity_method import (Partials, PostureStatics, Sensitivities, differentiate,
                                                optimum, smooth_objective)
from limbsim.studies.sensitivity_models import gravity_per_kg, model_sensitivities
from limbsim.sharing import Bounds, Objective
from limbsim.solve.posture_solver import PostureSolver

__all__ = ["SEGMENTS", "Sensitivities", "sensitivities"]

SEGMENTS = ("arm", "forearm", "hand")


def sensitivities(model: Model,
                  joint_angles_rad: Any, load_N: float, *,
                  objective: Objective | str = Objective.SUM_CUBED_STRESS,
                  bounds: Bounds | str | None = None,
                  balanced: Sequence[str] | None = None, load_site: str | None = None,
                  load_direction: Sequence[float] = (0.0, 0.0, -1.0),
                  bodies: Sequence[str] | None = None,
                  sites: Sequence[str] | None = None) -> Sensitivities:
    """Derivatives of forces, objective value and strength at one posture and load.

    Args:
        model: the paper arm (:func:`limbsim.load_model`), or any MuJoCo model
            (:class:`~limbsim.model.model.Model`, e.g.
            ``limbsim.load_model("myoelbow")``; its parameters and method:
            :mod:`limbsim.studies.sensitivity_models`).
        joint_angles_rad: the paper arm: (3,) joint angles (shoulder, elbow, wrist), rad. A
            MuJoCo model: its posture as ``MuJoCoMuscleSolver.solve`` takes it, a
            ``{coordinate: value}`` mapping or a (Z,) array (None: the model's default).
        load_N: the load's magnitude, N (>= 0), at ``load_site`` (default the paper arm's
            ``hand_end``, a MuJoCo model's default load site) along ``load_direction``.
        objective: F01, F02 or F03 (smooth objectives: the KKT system has a Hessian).
        bounds: ``"paper"`` or ``"physiological"`` (default: the paper arm ``"paper"``, a
            MuJoCo model ``"physiological"``).
        balanced: the joints the muscles balance (default ``model.default_balanced``); a MuJoCo
            model balances the set it was loaded with (giving it here is refused).
        bodies, sites: a MuJoCo model only: the bodies whose mass and the sites whose position
            are parameters (default: every body with mass a balanced coordinate moves; the load
            site). The paper arm's parameters are fixed (its segments), and giving them is refused.

    Raises:
        ValueError: an objective other than F01-F03, bad angles or load, or a load the muscles
            cannot hold (no optimum to differentiate; the message gives the largest load).
    """
    if isinstance(model, Model) and model.package is None:
        if balanced is not None:
            raise ValueError("A MuJoCo model balances the coordinates it was loaded with; give "
                             "balanced= to limbsim.load_model, not to sensitivities.")
        return model_sensitivities(
            model, joint_angles_rad, load_N, objective=objective, bounds=bounds,
            load_site=load_site, load_direction=load_direction, bodies=bodies, sites=sites)
    if bodies is not None or sites is not None:
        raise ValueError("bodies= and sites= choose the parameters of a MuJoCo model; the paper "
                         "arm's are its segments' masses (segment_mass_kg[arm|forearm|hand]).")
    load_site = "hand_end" if load_site is None else load_site
    bounds = Bounds.PAPER if bounds is None else bounds
    objective = smooth_objective(objective)
    load, direction = checked_load(load_N, load_direction)
    solver = PostureSolver(model, objective=objective, bounds=bounds, balanced=balanced)
    q = model.check_joint_angles(joint_angles_rad)
    loads = [PointLoad(load_site, tuple(load * direction))] if load > 0 else []
    sol = solver.solve(q, loads)
    res = optimum(sol, load)
    rows = [model.joint_names.index(j) for j in solver.balanced]
    arms = np.asarray(sol.statics.moment_arms_m)[rows]  # (J, K)
    j, k = arms.shape
    unit_statics = solver.statics_solver.compute(q, [PointLoad(load_site, tuple(direction))])
    per_newton = -np.asarray(unit_statics.load_torque_Nm)[rows]  # required torque per N
    fixed = np.asarray(res.required_torque_Nm) - load * per_newton
    fmax = np.asarray(model.muscle_parameters.fmax_N, dtype=float)
    lower, upper = np.asarray(res.lower_bound_N), np.asarray(res.upper_bound_N)

    # parameters: the partials of A, tau and the bounds at fixed F
    names = ([f"fmax_N[{m}]" for m in model.muscle_names]
             + [f"moment_arm_scale[{m}]" for m in model.muscle_names]
             + [f"segment_mass_kg[{s}]" for s in SEGMENTS] + ["load_N"])
    units = ("N",) * k + ("1",) * k + ("kg",) * 3 + ("N",)
    values = np.concatenate([fmax, np.ones(k),
                             [model.mj_model.body_mass[model.body_id(s)] for s in SEGMENTS],
                             [load]])
    p = len(names)
    idx = np.arange(k)
    d_fmax, d_load = np.zeros((k, p)), np.zeros(p)
    d_fmax[idx, idx] = 1.0
    d_load[-1] = 1.0
    d_arms = np.zeros((p, j, k))
    d_arms[k + idx, :, idx] = arms.T  # a moment-arm scale multiplies its muscle's column of A
    d_fixed = np.zeros((j, p))
    d_fixed[:, 2 * k:2 * k + 3] = gravity_per_kg(model, model.qpos(q), SEGMENTS, columns=rows).T
    partials = Partials(
        tuple(names), units, values, d_arms=d_arms, d_fixed=d_fixed, d_unit=np.zeros((j, p)),
        d_load=d_load, d_fmax=d_fmax,  # the bounds scale with Fmax (F_PE, F_CE ∝ Fmax):
        d_lower=d_fmax * (lower / fmax)[:, None], d_upper=d_fmax * (upper / fmax)[:, None])
    # the strength LP's bounds are the force sharing's (the paper's or the physiological ones)
    statics = PostureStatics(arms, fixed, per_newton, lower, upper, load)
    return differentiate(res, fmax, model.muscle_parameters.pcsa_m2, statics,
                         largest_loads(*statics.one_posture()), partials)
