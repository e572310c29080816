"""Sensitivities of muscle forces, effort and strength to the model's parameters, exactly.

The cheap first answer before sampling (:mod:`limbsim.studies.uncertainty.study`): at one posture and load,
how much does each muscle's force, the objective value and the largest holdable load change per
unit change of each parameter? Not by re-solving, but from the optimality conditions at the
solution (implicit differentiation on the active set).

**Forces** solve ``min f(F) s.t. A F = tau, lower <= F <= upper`` (F01 ``ΣF²``, F02
``Σ(F/PCSA)³``, F03 ``Σ(F/Fmax)²``). At the optimum the muscles split into a free set ``Φ``
(strictly inside their bounds) and a bound set ``B`` (at a bound), and the KKT conditions on ``Φ``
are ``∇f_Φ(F) = A_Φᵀ ν`` (ν = ``dual_Nm`` of :mod:`limbsim.sharing`) and ``A F = tau``. With the
active set unchanged, differentiating them in a parameter θ gives the linear system

    [ H_Φ   -A_Φᵀ ] [dF_Φ]   [ -∂∇f_Φ/∂θ + (∂A_Φ/∂θ)ᵀ ν              ]
    [ A_Φ     0   ] [ dν ] = [ ∂tau/∂θ - (∂A/∂θ) F - A_B dF_B          ],

``H`` the (diagonal) Hessian of f and ``dF_B`` the derivative of the bound each bound muscle
sits at. One factorisation serves every parameter. The objective's value follows by the
envelope theorem: ``df*/dθ = ∂f/∂θ + νᵀ(∂tau/∂θ - (∂A/∂θ) F) + μ_loᵀ ∂lower/∂θ -
μ_upᵀ ∂upper/∂θ`` (the bound multipliers of :class:`~limbsim.sharing.SharingResult`).

**Strength** (the largest load ``s*`` along the load's direction, an LP) follows from its dual:
with ``y`` the normal of the zonotope facet the load leaves through, scaled so ``y.u = 1``
(:mod:`limbsim.sharing.largest_load`), ``s* = Σ_k max(lower_k a_k.y, upper_k a_k.y) - y.b`` and, by
Danskin's theorem, ``ds*/dθ`` is that expression's partial derivative at fixed ``y``.

Parameters (``K`` muscles; each named as in :attr:`Sensitivities.parameter_names`):

* ``fmax_N[m]`` (N): muscle m's Fmax, with its PCSA (limbsim's PCSA = Fmax / one specific
  tension) and its Hill forces F_CE, F_PE, which scale with it: so its upper bound, its lower
  bound under the physiological bounds, F02's stress and F03's weight;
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
from limbsim.studies.sensitivity_method import Sensitivities, kkt_response, objective_terms
from limbsim.studies.sensitivity_models import model_sensitivities
import limbsim.model.registry as model_registry
from limbsim.sharing import Bounds, Objective
from limbsim.solve.posture_solver import PostureSolver

CURVES = "paper"  # the paper's Hill-type curves (found by name in limbsim.model.registry)

__all__ = ["SEGMENTS", "Sensitivities", "sensitivities"]

SEGMENTS = ("arm", "forearm", "hand")
_BOUND_RTOL = 1e-9  # a force within this (relative to Fmax) of a bound sits at it
_SMOOTH = (Objective.SUM_SQUARED_FORCE, Objective.SUM_CUBED_STRESS,
           Objective.SUM_SQUARED_NORMALIZED_FORCE)


def _gravity_per_kg(model: Model, q: np.ndarray, rows: list[int]) -> np.ndarray:
    """(3 segments, J) d(required torque)/d(segment mass) [N·m/kg]: minus the generalised force
    of 1 kg at each segment's COM (MuJoCo's COM Jacobian), on the balanced joints."""
    import mujoco  # noqa: PLC0415

    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = model.qpos(q)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    jacp = np.zeros((3, m.nv))
    out = []
    coupling = model.coupling_at(np.asarray(q, dtype=float))
    for seg in SEGMENTS:
        body = model.body_id(seg)
        mujoco.mj_jacBodyCom(m, d, jacp, None, body)
        generalised = jacp.T @ np.asarray(m.opt.gravity, dtype=float)  # (nv,) per kg
        out.append(-(generalised @ coupling)[rows])
    return np.array(out)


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
    objective = Objective.parse(objective)
    if objective not in _SMOOTH:
        raise ValueError(f"sensitivities differentiate the KKT conditions of F01, F02 and F03; "
                         f"got {objective.name} (not smooth).")
    load, direction = checked_load(load_N, load_direction)
    solver = PostureSolver(model, objective=objective, bounds=bounds, balanced=balanced)
    q = model.check_joint_angles(joint_angles_rad)
    loads = [PointLoad(load_site, tuple(load * direction))] if load > 0 else []
    sol = solver.solve(q, loads)
    if not sol.success:
        raise ValueError(f"The posture does not hold {load:g} N ({sol.status.name}: "
                         f"{sol.message}); sensitivities need an optimum.")
    res = sol.sharing
    rows = [model.joint_names.index(j) for j in solver.balanced]
    st = sol.statics
    arms = np.asarray(st.moment_arms_m)[rows]  # (J, K)
    j, k = arms.shape
    unit_statics = solver.statics_solver.compute(q, [PointLoad(load_site, tuple(direction))])
    per_newton = -np.asarray(unit_statics.load_torque_Nm)[rows]  # required torque per N
    tau = np.asarray(res.required_torque_Nm)
    fixed = tau - load * per_newton
    _, f_ce, f_pe, _ = model_registry.curve_provider(CURVES).build(model, None).at(
        np.asarray(st.mtu_length_m))
    fmax = np.asarray(model.muscle_parameters.fmax_N, dtype=float)
    pcsa = np.asarray(model.muscle_parameters.pcsa_m2, dtype=float)
    forces = np.asarray(res.forces_N, dtype=float)
    lower, upper = np.asarray(res.lower_bound_N), np.asarray(res.upper_bound_N)
    nu = np.asarray(res.dual_Nm, dtype=float)
    mu_lo = np.asarray(res.lower_bound_dual, dtype=float)
    mu_up = np.asarray(res.upper_bound_dual, dtype=float)

    # objective: value per muscle, gradient, Hessian diagonal, and their partials in Fmax_k
    terms, grad, hess, d_terms_fmax, d_grad_fmax = objective_terms(objective, forces, fmax, pcsa)

    # parameters: their partials of A, tau, bounds, gradient and value at fixed F
    per_kg = _gravity_per_kg(model, q, rows)
    names = ([f"fmax_N[{m}]" for m in model.muscle_names]
             + [f"moment_arm_scale[{m}]" for m in model.muscle_names]
             + [f"segment_mass_kg[{s}]" for s in SEGMENTS] + ["load_N"])
    units = ("N",) * k + ("1",) * k + ("kg",) * 3 + ("N",)
    values = np.concatenate([fmax, np.ones(k),
                             [model.mj_model.body_mass[model.body_id(s)] for s in SEGMENTS],
                             [load]])
    p = len(names)
    d_tau = np.zeros((j, p))
    d_lower = np.zeros((k, p))
    d_upper = np.zeros((k, p))
    d_grad = np.zeros((k, p))
    d_value = np.zeros(p)
    idx = np.arange(k)
    d_lower[idx, idx] = lower / fmax  # the bounds scale with Fmax (F_PE, F_CE ∝ Fmax)
    d_upper[idx, idx] = upper / fmax
    d_grad[idx, idx] = d_grad_fmax
    d_value[:k] = d_terms_fmax
    d_tau[:, 2 * k:2 * k + 3] = per_kg.T
    d_tau[:, -1] = per_newton

    # dA/dθ for the moment-arm scales: column k of A
    d_arms = np.zeros((p, j, k))
    d_arms[k + idx, :, idx] = arms.T
    d_arm_f = np.einsum("pjk,k->jp", d_arms, forces)

    tol = _BOUND_RTOL * fmax
    at_lower = forces <= lower + tol
    at_upper = forces >= upper - tol
    free = ~(at_lower | at_upper)
    degenerate = bool(np.any(at_lower & (mu_lo <= 1e-12 * max(1.0, np.max(np.abs(mu_lo))))
                             ) or np.any(at_upper & (mu_up <= 1e-12 * max(1.0, np.max(
                                 np.abs(mu_up))))))
    d_forces, singular = kkt_response(arms, forces, hess, nu, at_lower, at_upper, d_arms=d_arms,
                                      d_tau=d_tau, d_lower=d_lower, d_upper=d_upper,
                                      d_grad=d_grad)
    degenerate = degenerate or singular

    d_objective = (d_value + nu @ (d_tau - d_arm_f) + mu_lo @ d_lower - mu_up @ d_upper)

    # strength: ds*/dθ = ∂/∂θ [Σ_k max(lo_k c_k, up_k c_k) - y.b] at fixed y (c = a_k.y)
    bounds_lo = f_pe if solver.bounds is Bounds.PHYSIOLOGICAL else np.zeros(k)
    bounds_up = f_pe + f_ce if solver.bounds is Bounds.PHYSIOLOGICAL else fmax
    ll = largest_loads(arms[None], fixed[None], per_newton[None], bounds_lo[None],
                       bounds_up[None])
    strength = float(ll.load[0])
    unique = bool(ll.unique[0])
    d_strength = np.full(p, np.nan)
    if unique:
        y = ll.dual[0]
        c = arms.T @ y  # (K,)
        pushing = c > 0
        f_star = np.where(pushing, bounds_up, bounds_lo)
        d_strength = np.zeros(p)
        d_strength[:k] = np.where(pushing, bounds_up, bounds_lo) / fmax * c
        d_strength[k:2 * k] = f_star * c
        d_strength[2 * k:2 * k + 3] = -(per_kg @ y)
        d_strength[-1] = 0.0
    return Sensitivities(
        parameter_names=tuple(names), parameter_units=units, parameter_values=values,
        muscle_names=model.muscle_names, objective=objective, forces_N=forces,
        d_forces=d_forces, objective_value=float(res.objective_value), d_objective=d_objective,
        strength_N=strength, d_strength=d_strength, free=free, degenerate=degenerate,
        strength_unique=unique)
