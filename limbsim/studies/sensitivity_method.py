"""The sensitivities' one method: derivatives of the forces, the objective and the strength from the optimality conditions.

Every model kind (the paper arm: :mod:`limbsim.studies.sensitivity`; any MuJoCo model:
:mod:`limbsim.studies.sensitivity_models`) solves its posture, builds the partials of its
statics in its own parameters (:class:`Partials`) and hands them, with the solution and its
statics (:class:`PostureStatics`), to :func:`differentiate`, which returns the
:class:`Sensitivities`. Not by re-solving, but by implicit differentiation on the active set.

**Forces** solve ``min f(F) s.t. A F = tau, lower <= F <= upper`` (F01 ``ΣF²``, F02
``Σ(F/PCSA)³``, F03 ``Σ(F/Fmax)²``). At the optimum the muscles split into a free set ``Φ``
(strictly inside their bounds) and a bound set ``B`` (at a bound), and the KKT conditions on ``Φ``
are ``∇f_Φ(F) = A_Φᵀ ν`` (ν = ``dual_Nm`` of :mod:`limbsim.sharing`) and ``A F = tau``. With the
active set unchanged, differentiating them in a parameter θ gives the linear system

    [ H_Φ   -A_Φᵀ ] [dF_Φ]   [ -∂∇f_Φ/∂θ + (∂A_Φ/∂θ)ᵀ ν              ]
    [ A_Φ     0   ] [ dν ] = [ ∂tau/∂θ - (∂A/∂θ) F - A_B dF_B          ],

``H`` the (diagonal) Hessian of f and ``dF_B`` the derivative of the bound each bound muscle
sits at (:func:`kkt_response`). One factorisation serves every parameter. The objective's value
follows by the envelope theorem: ``df*/dθ = ∂f/∂θ + νᵀ(∂tau/∂θ - (∂A/∂θ) F) + μ_loᵀ ∂lower/∂θ -
μ_upᵀ ∂upper/∂θ`` (the bound multipliers of :class:`~limbsim.sharing.SharingResult`). The
objective depends on the parameters through each muscle's Fmax (F02's PCSA = Fmax / one specific
tension, F03's weight): :attr:`Partials.d_fmax` says how Fmax moves with each parameter.

**Strength** (the largest load ``s*`` along the load's direction, an LP) follows from its dual:
with ``y`` the normal of the zonotope facet the load leaves through, scaled so ``y.u = 1``
(:mod:`limbsim.sharing.largest_load`), ``s* = Σ_k max(lower_k c_k, upper_k c_k) - y.fixed``
(``c = Aᵀ y``) and, by Danskin's theorem, ``ds*/dθ`` is that expression's partial derivative at
fixed ``y``: ``Σ_k c_k ∂bound*_k/∂θ + F*ᵀ (∂A/∂θ)ᵀ y - y.∂fixed/∂θ - s* y.∂u/∂θ``, ``F*`` the
forces at the bounds the facet takes (``upper`` where ``c > 0``).

A derivative is one-sided where the active set is about to change (a free muscle at a bound, a
bound muscle whose multiplier is 0) or the largest load sits at a vertex; ``degenerate`` and
``strength_unique`` say so.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from limbsim.sharing import Objective, SharingResult
from limbsim.sharing.largest_load import LargestLoads

__all__ = ["Partials", "PostureStatics", "Sensitivities", "differentiate", "kkt_response",
           "objective_terms", "optimum", "smooth_objective"]

_BOUND_RTOL = 1e-9  # a force within this (relative to Fmax) of a bound sits at it
_SMOOTH = (Objective.SUM_SQUARED_FORCE, Objective.SUM_CUBED_STRESS,
           Objective.SUM_SQUARED_NORMALIZED_FORCE)


@dataclasses.dataclass(frozen=True, eq=False)
class Sensitivities:
    """Derivatives at one posture and load (``K`` muscles, ``P`` parameters; read-only).

    Attributes:
        parameter_names: (P,) the paper arm: ``fmax_N[<muscle>]``,
            ``moment_arm_scale[<muscle>]``, ``segment_mass_kg[<segment>]``, ``load_N``; a MuJoCo
            model (:mod:`limbsim.studies.sensitivity_models`): ``fmax_N[<muscle>]``,
            ``optimal_length_m[<muscle>]``, ``body_mass_kg[<body>]``,
            ``site_pos_m[<site>.<x|y|z>]``, ``load_N``.
        parameter_units: (P,) e.g. ``N``, ``1``, ``kg``, ``N``.
        parameter_values: (P,) the values at which the derivatives are taken.
        muscle_names: (K,).
        objective: the force-sharing objective.
        forces_N: (K,) the forces.
        d_forces: (K, P) ``dF_k/dθ_p`` [N per parameter unit].
        objective_value: the objective (``objective.units``).
        d_objective: (P,) ``df*/dθ_p`` [objective units per parameter unit].
        strength_N: the largest holdable load along the load's direction, N.
        d_strength: (P,) ``ds*/dθ_p`` [N per parameter unit]; NaN where the optimum is at a
            vertex (``strength_unique`` False).
        free: (K,) the muscles strictly inside their bounds (the active set's complement).
        degenerate: the active set is weakly determined (a force within 1e-9 Fmax of a bound
            with a zero multiplier): derivatives are one-sided.
        strength_unique: the strength LP's dual is unique (derivatives exist).
    """

    parameter_names: tuple[str, ...]
    parameter_units: tuple[str, ...]
    parameter_values: np.ndarray
    muscle_names: tuple[str, ...]
    objective: Objective
    forces_N: np.ndarray
    d_forces: np.ndarray
    objective_value: float
    d_objective: np.ndarray
    strength_N: float
    d_strength: np.ndarray
    free: np.ndarray
    degenerate: bool
    strength_unique: bool

    def __post_init__(self) -> None:
        for name in ("parameter_values", "forces_N", "d_forces", "d_objective", "d_strength",
                     "free"):
            value = np.array(getattr(self, name))
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def parameter(self, name: str) -> int:
        """Index of a parameter (KeyError listing the names' forms)."""
        try:
            return self.parameter_names.index(name)
        except ValueError:
            forms = sorted({n.split("[")[0] for n in self.parameter_names})
            raise KeyError(f"Unknown parameter {name!r}; the parameters here are "
                           f"{', '.join(f + '[...]' if f != 'load_N' else f for f in forms)} "
                           f"(parameter_names lists them).") from None

    def d_force(self, muscle: str, parameter: str) -> float:
        """``dF_muscle/dθ_parameter`` [N per parameter unit]."""
        return float(self.d_forces[self.muscle_names.index(muscle), self.parameter(parameter)])


@dataclasses.dataclass(frozen=True, eq=False)
class PostureStatics:
    """The statics of the solved posture (``J`` balanced joints, ``K`` muscles): the muscles
    supply ``A F = fixed + load per_newton`` within the strength LP's bounds.

    Attributes:
        moment_arms_m: (J, K) ``A``.
        fixed_torque_Nm: (J,) the torque the muscles must supply without the load.
        per_newton_Nm: (J,) the torque they must supply per newton of load (``u``).
        lower_N, upper_N: (K,) the force bounds of the strength LP.
        load_N: the load's magnitude, N.
    """

    moment_arms_m: np.ndarray
    fixed_torque_Nm: np.ndarray
    per_newton_Nm: np.ndarray
    lower_N: np.ndarray
    upper_N: np.ndarray
    load_N: float

    def one_posture(self) -> tuple[np.ndarray, ...]:
        """The arguments of :func:`~limbsim.sharing.largest_load.largest_loads` for this one
        posture (a leading axis of 1): each model kind asks the one entry for its strength."""
        return (self.moment_arms_m[None], self.fixed_torque_Nm[None], self.per_newton_Nm[None],
                self.lower_N[None], self.upper_N[None])


@dataclasses.dataclass(frozen=True, eq=False)
class Partials:
    """The partials of the statics in ``P`` parameters at fixed forces (what a model kind
    gives :func:`differentiate`; ``J`` balanced joints, ``K`` muscles).

    Attributes:
        names, units: (P,) each parameter's name and unit (:attr:`Sensitivities.parameter_names`).
        values: (P,) the parameters' values.
        d_arms: (P, J, K) ``∂A/∂θ_p``.
        d_fixed: (J, P) ``∂fixed/∂θ`` (the torque without the load).
        d_unit: (J, P) ``∂per_newton/∂θ``.
        d_load: (P,) ``∂load/∂θ`` (1 at ``load_N``).
        d_lower, d_upper: (K, P) the force bounds' partials.
        d_fmax: (K, P) ``∂Fmax_k/∂θ`` (the objective's dependence: F02's PCSA, F03's weight).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    values: np.ndarray
    d_arms: np.ndarray
    d_fixed: np.ndarray
    d_unit: np.ndarray
    d_load: np.ndarray
    d_lower: np.ndarray
    d_upper: np.ndarray
    d_fmax: np.ndarray

    def __post_init__(self) -> None:
        p = len(self.names)
        j, k = np.shape(self.d_arms)[1:]
        shapes = {"units": (p,), "values": (p,), "d_arms": (p, j, k), "d_fixed": (j, p),
                  "d_unit": (j, p), "d_load": (p,), "d_lower": (k, p), "d_upper": (k, p),
                  "d_fmax": (k, p)}
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"Partials.{name} must have shape {shape} ({p} parameters, {j} "
                                 f"joints, {k} muscles); got {np.shape(getattr(self, name))}.")


def smooth_objective(objective: Objective | str) -> Objective:
    """The objective, parsed; a ValueError for one that is not F01-F03 (no Hessian)."""
    objective = Objective.parse(objective)
    if objective not in _SMOOTH:
        raise ValueError(f"sensitivities differentiate the KKT conditions of F01, F02 and F03; got "
                         f"{objective.name} (not smooth).")
    return objective


def optimum(solution: Any, load_N: float) -> SharingResult:
    """The force sharing of a solved posture (a ValueError where there is no optimum)."""
    if not solution.success:
        raise ValueError(f"The posture does not hold {load_N:g} N ({solution.status.name}: "
                         f"{solution.message}); sensitivities need an optimum.")
    return solution.sharing


def objective_terms(objective: Objective, forces: np.ndarray, fmax: np.ndarray, pcsa: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
    """A smooth objective at the forces, per muscle: its terms, gradient and Hessian diagonal,
    and the partials of the terms and the gradient in each muscle's Fmax (F02's PCSA = Fmax /
    sigma, so its stress goes as F / Fmax; F01 does not depend on Fmax)."""
    k = len(forces)
    if objective is Objective.SUM_SQUARED_FORCE:
        terms, grad, hess = forces**2, 2 * forces, np.full(k, 2.0)
        d_terms_fmax, d_grad_fmax = np.zeros(k), np.zeros(k)
    elif objective is Objective.SUM_CUBED_STRESS:
        terms, grad, hess = (forces / pcsa) ** 3, 3 * forces**2 / pcsa**3, 6 * forces / pcsa**3
        d_terms_fmax, d_grad_fmax = -3 * terms / fmax, -3 * grad / fmax
    else:
        terms, grad, hess = (forces / fmax) ** 2, 2 * forces / fmax**2, 2 / fmax**2
        d_terms_fmax, d_grad_fmax = -2 * terms / fmax, -2 * grad / fmax
    return terms, grad, hess, d_terms_fmax, d_grad_fmax


def kkt_response(arms: np.ndarray, forces: np.ndarray, hess: np.ndarray, nu: np.ndarray,
                 at_lower: np.ndarray, at_upper: np.ndarray, *, d_arms: np.ndarray, d_tau: np.ndarray,
                 d_lower: np.ndarray, d_upper: np.ndarray, d_grad: np.ndarray
                 ) -> tuple[np.ndarray, bool]:
    """``dF/dθ`` (K, P) on a fixed active set (the system of this module's docstring), and
    whether the KKT matrix was singular (least squares used).

    Args: ``arms`` (J, K); ``forces``, ``hess`` (Hessian diagonal) (K,); ``nu`` (J,); the bound
    masks (K,); partials at fixed F: ``d_arms`` (P, J, K), ``d_tau`` (J, P), ``d_lower``,
    ``d_upper``, ``d_grad`` (K, P).
    """
    j, k = arms.shape
    d_forces = np.zeros_like(d_lower)
    d_forces[at_lower] = d_lower[at_lower]
    d_forces[at_upper] = d_upper[at_upper]
    free = ~(at_lower | at_upper)
    fr = np.flatnonzero(free)
    n_free = len(fr)
    kkt = np.zeros((n_free + j, n_free + j))
    kkt[:n_free, :n_free] = np.diag(hess[fr])
    kkt[:n_free, n_free:] = -arms[:, fr].T
    kkt[n_free:, :n_free] = arms[:, fr]
    rhs = np.zeros((n_free + j, d_lower.shape[1]))
    rhs[:n_free] = -d_grad[fr] + np.einsum("pjk,j->kp", d_arms, nu)[fr]
    rhs[n_free:] = d_tau - np.einsum("pjk,k->jp", d_arms, forces) - arms[:, ~free] @ d_forces[~free]
    singular = False
    try:
        solved = np.linalg.solve(kkt, rhs)
    except np.linalg.LinAlgError:
        solved, singular = np.linalg.lstsq(kkt, rhs, rcond=None)[0], True
    d_forces[fr] = solved[:n_free]
    return d_forces, singular


def differentiate(sharing: SharingResult, fmax_N: np.ndarray, pcsa_m2: np.ndarray,
                  statics: PostureStatics, strength: LargestLoads, partials: Partials
                  ) -> Sensitivities:
    """The sensitivities at a solution (the method of this module's docstring).

    Args:
        sharing: the force sharing at the optimum (forces, bounds, their duals, the objective).
        fmax_N, pcsa_m2: (K,) the muscles' Fmax and PCSA (the objective's weights).
        statics: the statics the solution balances, and the strength LP's bounds.
        strength: :func:`~limbsim.sharing.largest_load.largest_loads` of
            ``statics.one_posture()`` (its dual ``y`` gives the strength's derivatives).
        partials: the statics' partials in the model kind's parameters.
    """
    objective = sharing.objective
    forces = np.asarray(sharing.forces_N, dtype=float)
    lower, upper = np.asarray(sharing.lower_bound_N), np.asarray(sharing.upper_bound_N)
    nu = np.asarray(sharing.dual_Nm, dtype=float)
    mu_lo = np.asarray(sharing.lower_bound_dual, dtype=float)
    mu_up = np.asarray(sharing.upper_bound_dual, dtype=float)
    fmax = np.asarray(fmax_N, dtype=float)
    arms = statics.moment_arms_m
    _, _, hess, d_terms_fmax, d_grad_fmax = objective_terms(
        objective, forces, fmax, np.asarray(pcsa_m2, dtype=float))
    d_grad = d_grad_fmax[:, None] * partials.d_fmax  # ∂∇f/∂θ at fixed F
    d_value = d_terms_fmax @ partials.d_fmax  # ∂f/∂θ at fixed F
    d_tau = (partials.d_fixed + statics.load_N * partials.d_unit
             + np.outer(statics.per_newton_Nm, partials.d_load))
    d_arms, d_lower, d_upper = partials.d_arms, partials.d_lower, partials.d_upper

    tol = _BOUND_RTOL * fmax
    at_lower, at_upper = forces <= lower + tol, forces >= upper - tol
    degenerate = bool(np.any(at_lower & (mu_lo <= 1e-12 * max(1.0, np.max(np.abs(mu_lo)))))
                      or np.any(at_upper & (mu_up <= 1e-12 * max(1.0, np.max(np.abs(mu_up))))))
    d_forces, singular = kkt_response(arms, forces, hess, nu, at_lower, at_upper, d_arms=d_arms,
                                      d_tau=d_tau, d_lower=d_lower, d_upper=d_upper, d_grad=d_grad)
    d_arm_f = np.einsum("pjk,k->jp", d_arms, forces)
    d_objective = d_value + nu @ (d_tau - d_arm_f) + mu_lo @ d_lower - mu_up @ d_upper

    # strength: ds*/dθ = Σ_k ∂bound*_k c_k + F*·(∂A^T y) - y·∂fixed - s* y·∂u at fixed y
    s_star, is_unique = float(strength.load[0]), bool(strength.unique[0])
    d_strength = np.full(len(partials.names), np.nan)
    if is_unique:
        y = strength.dual[0]
        c = arms.T @ y
        pushing = c > 0
        f_star = np.where(pushing, statics.upper_N, statics.lower_N)
        d_bound = np.where(pushing[:, None], d_upper, d_lower)
        d_strength = (c @ d_bound + np.einsum("pjk,k,j->p", d_arms, f_star, y)
                      - y @ partials.d_fixed - s_star * (y @ partials.d_unit))
        d_strength[partials.d_load != 0] = 0.0  # the strength does not depend on the load
    return Sensitivities(
        parameter_names=tuple(partials.names), parameter_units=tuple(partials.units),
        parameter_values=partials.values, muscle_names=tuple(sharing.muscle_names),
        objective=objective, forces_N=forces, d_forces=d_forces,
        objective_value=float(sharing.objective_value), d_objective=d_objective,
        strength_N=s_star, d_strength=d_strength, free=~(at_lower | at_upper),
        degenerate=degenerate or singular, strength_unique=is_unique)
