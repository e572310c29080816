"""The sensitivities' one method: derivatives of the forces, the objective and the strength from the optimality conditions.

The method the paper arm (:mod:`limbsim.studies.sensitivity`) and any MuJoCo model
(:mod:`limbsim.studies.sensitivity_models`) share, and its result (:class:`Sensitivities`). Not by
re-solving, but by implicit differentiation on the active set.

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
tension, F03's weight).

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

import numpy as np

from limbsim.sharing import Objective

__all__ = ["Sensitivities", "kkt_response", "objective_terms"]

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
