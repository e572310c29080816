"""The force-sharing problem's data, shared by its solvers: :class:`Formulation` (the validated
muscle and joint sets, the objective and bounds, the scaled objective, its value, gradient and
duality gap, the analysis of a load that cannot be held) and one posture's validated inputs, with
what ``Status.OPTIMAL`` promises (``OPTIMALITY_RTOL``, ``OPTIMALITY_ATOL``)."""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from limbsim.sharing.load_interval import LoadInterval, load_interval
from limbsim.sharing.holdable import (_LOAD_HEADROOM, INFEASIBILITY_TOL_NM, _min_l1_deficit,
                                      holds_load_either_side, interval_sentence, outside)
from limbsim.sharing.inputs import _check_sign, _finite_array, _names
from limbsim.sharing.objectives import Bounds, Objective
from limbsim.sharing.result import SharingResult, Status

__all__ = ["Formulation", "OPTIMALITY_RTOL", "OPTIMALITY_ATOL", "REFERENCE_ACTIVITY"]

OPTIMALITY_RTOL = 1e-6
"""What ``Status.OPTIMAL`` promises: the KKT conditions hold to this relative tolerance, so the
reported objective is within ``OPTIMALITY_RTOL`` (relative) of the optimum, or within the
absolute floor ``OPTIMALITY_ATOL`` where the objective is nearly zero. For the smooth
objectives it is checked as the Lagrangian duality gap of the forces and their equilibrium
multipliers ``y`` (``dual_Nm``), ``f(F) - min_{lower <= G <= upper} [f(G) - y^T (A G - tau)]``,
which bounds ``f(F) - f*`` and is zero exactly when the KKT conditions hold:
``gap <= OPTIMALITY_RTOL * f(F) + OPTIMALITY_ATOL * f_ref`` (``f_ref``:
:attr:`Formulation.reference_value`); for the min-max LP as the stationarity and
complementarity of :meth:`ForceSharingProblem.kkt_residual`. A solver's "optimal" that misses
it is re-solved with tighter solver tolerances, else reported INACCURATE. The fast backend
(:mod:`limbsim.statics.batched`) is held to the same numbers against this reference."""

OPTIMALITY_ATOL = 1e-12
"""The absolute floor of the ``OPTIMALITY_RTOL`` promise, as a fraction of the objective with
every muscle at ``REFERENCE_ACTIVITY`` of Fmax (:attr:`Formulation.reference_value`): a gap
relative to an objective near zero (no torque to supply, the forces at their lower bounds) says
nothing, so differences below this are not told apart. On the paper arm it is 4.7e-8 N² for
F01 (one muscle at 2e-4 N), 990 Pa³ for F02 (one muscle at a stress of 10 Pa), 2.3e-13 for F03
(one muscle at 5e-7 of Fmax): far below any force that matters, far above round-off."""

REFERENCE_ACTIVITY = 0.1
"""F / Fmax at which the scaled F01 and F02 objectives equal 1 (see the module docstring)."""


class _Posture(NamedTuple):
    """Validated per-posture data, in SI units (immutable; a named tuple, since one is built
    for every posture solved and a frozen dataclass's fields cost ~3 µs to set)."""

    moment_arms: np.ndarray  # (J, K) m
    torque: np.ndarray  # (J,) N·m
    active: np.ndarray | None  # (K,) N
    passive: np.ndarray | None  # (K,) N
    lower: np.ndarray  # (K,) N
    upper: np.ndarray  # (K,) N
    load_direction: np.ndarray | None  # (J,) N·m per N
    load: float | None  # N


@dataclasses.dataclass(frozen=True)
class Formulation:
    """The validated numbers a force-sharing problem is built from, shared by its solvers.

    :class:`ForceSharingProblem` builds its cvxpy problem from one, and
    :class:`limbsim.statics.batched.FastSharing` its dual Newton method from the same one
    (``ForceSharingProblem.formulation``): the muscle and joint sets, ``fmax`` (K,) N,
    ``pcsa`` (K,) m², the objective, the bounds and the activation exponent; ``scale`` and
    ``weights`` give the scaled objective the solvers see (``Σ (w x)^p`` in ``x = F / Fmax``,
    times ``scale`` in SI units). Build it with :meth:`create`, which validates every input.
    Its methods ``posture``, ``force_bounds``, ``value`` and ``failure_result`` are the solvers'
    own steps (validating one posture's inputs, the bounds, the SI objective, the analysis of a
    load that cannot be held), shared so that both solvers take them identically.
    """

    muscle_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    fmax: np.ndarray
    pcsa: np.ndarray
    objective: Objective
    bounds: Bounds
    exponent: float

    @classmethod
    def create(
        cls,
        muscle_names: Sequence[str],
        joint_names: Sequence[str],
        fmax_N: Any,
        pcsa_m2: Any,
        objective: Objective | str,
        bounds: Bounds | str,
        activation_exponent: float,
    ) -> Formulation:
        muscles = _names(muscle_names, "muscle_names")
        joints = _names(joint_names, "joint_names")
        k = len(muscles)
        fmax = _finite_array(fmax_N, "fmax_N", (k,), "maximal isometric force per muscle [N]")
        pcsa = _finite_array(pcsa_m2, "pcsa_m2", (k,), "physiological cross-sectional area per muscle [m^2]")
        _check_sign(fmax, "fmax_N", muscles, strict=True, why="a maximal force")
        _check_sign(pcsa, "pcsa_m2", muscles, strict=True, why="an area")
        exponent = float(activation_exponent)
        if not (math.isfinite(exponent) and exponent >= 1.0):
            raise ValueError(
                f"activation_exponent must be a finite number >= 1 (sum a^p is then convex); got "
                f"{activation_exponent!r}."
            )
        fmax.setflags(write=False)
        pcsa.setflags(write=False)
        return cls(muscles, joints, fmax, pcsa, Objective.parse(objective), Bounds.parse(bounds), exponent)

    @property
    def needs_muscle_state(self) -> bool:
        return self.objective is Objective.SUM_ACTIVATION_POWER or self.bounds is Bounds.PHYSIOLOGICAL

    @functools.cached_property
    def scale(self) -> float:
        """SI objective value per unit of the scaled objective solved in ``x = F / Fmax``.

        For F01 and F02 it is the objective with every muscle at ``REFERENCE_ACTIVITY * Fmax``,
        so that the scaled objective is of order one at typical loads (the solvers' absolute
        tolerances then mean what their relative ones do); the other objectives are
        dimensionless and of order one already.
        """
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return float(np.sum((REFERENCE_ACTIVITY * self.fmax) ** 2))
        if self.objective is Objective.SUM_CUBED_STRESS:
            return float(np.sum((REFERENCE_ACTIVITY * self.fmax / self.pcsa) ** 3))
        return 1.0

    @functools.cached_property
    def reference_value(self) -> float:
        """The objective with every muscle at ``REFERENCE_ACTIVITY`` of Fmax (activation objective:
        every activation at ``REFERENCE_ACTIVITY``), in SI units: the yardstick of the absolute
        floor ``OPTIMALITY_ATOL``. Equal to :attr:`scale` for F01 and F02."""
        k = len(self.muscle_names)
        if self.objective in (Objective.SUM_SQUARED_FORCE, Objective.SUM_CUBED_STRESS):
            return self.scale
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return k * REFERENCE_ACTIVITY**2
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            return k * REFERENCE_ACTIVITY**self.exponent
        return REFERENCE_ACTIVITY

    def optimal_within(self, gap: float, value: float) -> bool:
        """True when an absolute duality gap [objective units] keeps the promise of
        ``OPTIMALITY_RTOL`` at objective ``value``: ``gap <= OPTIMALITY_RTOL * |value| +
        OPTIMALITY_ATOL * reference_value``."""
        return gap <= OPTIMALITY_RTOL * abs(value) + OPTIMALITY_ATOL * self.reference_value

    @property
    def weights(self) -> np.ndarray:
        """(K,) w such that the scaled objective is sum (w x)^n, x = F / Fmax (F01: n = 2, F02: 3)."""
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return self.fmax / math.sqrt(self.scale)
        if self.objective is Objective.SUM_CUBED_STRESS:
            return (self.fmax / self.pcsa) / self.scale ** (1.0 / 3.0)
        return np.ones_like(self.fmax)

    def posture(
        self,
        moment_arms_m: Any,
        required_torque_Nm: Any,
        active_force_N: Any,
        passive_force_N: Any,
        load_torque_per_newton_Nm: Any,
        load_N: Any,
    ) -> _Posture:
        j, k = len(self.joint_names), len(self.muscle_names)
        moment_arms = _finite_array(
            moment_arms_m, "moment_arms_m", (j, k), f"J x K = {j} joints x {k} muscles, metres"
        )
        torque = _finite_array(required_torque_Nm, "required_torque_Nm", (j,), "one torque per joint [N·m]")
        active = passive = None
        if active_force_N is not None:
            active = _finite_array(active_force_N, "active_force_N", (k,), "F_CE per muscle [N]")
            _check_sign(active, "active_force_N", self.muscle_names, strict=False,
                        why="a force at full activation")
        if passive_force_N is not None:
            passive = _finite_array(passive_force_N, "passive_force_N", (k,), "F_PE per muscle [N]")
            _check_sign(passive, "passive_force_N", self.muscle_names, strict=False, why="a tension")
        if self.needs_muscle_state and (active is None or passive is None):
            missing = [n for n, v in (("active_force_N", active), ("passive_force_N", passive)) if v is None]
            raise ValueError(
                f"{self.objective.name} with Bounds.{self.bounds.name} needs the Hill-model forces "
                f"at the current length; missing {' and '.join(missing)}. Pass F_CE(l) as "
                f"active_force_N and F_PE(l) as passive_force_N, each of shape ({k},) in N."
            )
        if (load_torque_per_newton_Nm is None) != (load_N is None):
            raise ValueError(
                "load_torque_per_newton_Nm and load_N go together: give both (the torque of a 1 N "
                "load and the load in N already included in required_torque_Nm) or neither."
            )
        direction = load = None
        if load_torque_per_newton_Nm is not None:
            direction = _finite_array(
                load_torque_per_newton_Nm, "load_torque_per_newton_Nm", (j,), "N·m per N of load per joint"
            )
            load = float(load_N)
            if not (math.isfinite(load) and load >= 0.0):
                raise ValueError(f"load_N must be a finite load >= 0 N; got {load_N!r}.")
        lower, upper = self.force_bounds(active, passive)
        return _Posture(moment_arms, torque, active, passive, lower, upper, direction, load)

    def force_bounds(self, active: np.ndarray | None, passive: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(K,) lower and upper force bounds [N] (see :class:`Bounds`). A muscle without active
        force at its length (``F_CE = 0``, e.g. a fibre far from its optimal length, or a slack
        string) can carry only its passive force wherever the bounds depend on the muscle's
        state: ``[F_PE, F_PE]`` under ``PHYSIOLOGICAL`` and with ``SUM_ACTIVATION_POWER`` (there
        ``min(F_PE, Fmax)`` above, so that a passive force beyond Fmax stays infeasible). Its
        activation is undefined (any activation gives that force); the objective counts it as
        0. The paper's bounds of F01-F03, ``0 <= F <= Fmax``, do not depend on length."""
        if self.bounds is Bounds.PHYSIOLOGICAL:
            return passive.copy(), passive + active
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            return passive.copy(), np.where(active > 0.0, self.fmax, np.minimum(passive, self.fmax))
        return np.zeros_like(self.fmax), self.fmax.copy()

    @staticmethod
    def _activation(forces: np.ndarray, posture: _Posture) -> np.ndarray:
        """(K,) ``a = (F - F_PE) / F_CE`` of the activation objective, 0 where ``F_CE = 0`` (such a
        muscle is held at ``F_PE``: see :meth:`force_bounds`) and round-off below 0 clipped
        (``a^p`` with non-integer ``p`` is undefined there)."""
        active = posture.active
        out = np.zeros_like(forces)
        np.divide(forces - posture.passive, active, out=out, where=active > 0.0)
        return np.maximum(out, 0.0)

    # ---------------------------------------------------------------- objective in SI units

    def value(self, forces: np.ndarray, posture: _Posture) -> float:
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return float(np.sum(forces**2))
        if self.objective is Objective.SUM_CUBED_STRESS:
            return float(np.sum(np.abs(forces / self.pcsa) ** 3))
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return float(np.sum((forces / self.fmax) ** 2))
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            return float(np.sum(self._activation(forces, posture) ** self.exponent))
        return float(np.max(forces / self.fmax))

    def gradient(self, forces: np.ndarray, posture: _Posture) -> np.ndarray:
        """(K,) gradient of the SI objective with respect to F [objective units per N]."""
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return 2.0 * forces
        if self.objective is Objective.SUM_CUBED_STRESS:
            return 3.0 * forces * np.abs(forces) / self.pcsa**3
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return 2.0 * forces / self.fmax**2
        if self.objective is Objective.SUM_ACTIVATION_POWER:
            # a muscle without active force (held at F_PE) adds nothing: gradient 0
            per_newton = np.zeros_like(forces)
            np.divide(1.0, posture.active, out=per_newton, where=posture.active > 0.0)
            activation = self._activation(forces, posture)
            return self.exponent * activation ** (self.exponent - 1.0) * per_newton
        raise ValueError(
            "MIN_MAX_NORMALIZED_FORCE is not differentiable; it has no gradient (its KKT "
            "conditions use the epigraph form)."
        )

    def hessian_diagonal(self, forces: np.ndarray, posture: _Posture) -> np.ndarray:
        """(K,) diagonal of the (diagonal) Hessian of the SI objective [objective units per N²]."""
        if self.objective is Objective.SUM_SQUARED_FORCE:
            return np.full_like(forces, 2.0)
        if self.objective is Objective.SUM_CUBED_STRESS:
            return 6.0 * np.abs(forces) / self.pcsa**3
        if self.objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            return 2.0 / self.fmax**2
        activation = self._activation(forces, posture)
        p = self.exponent
        curvature = p * (p - 1.0) * np.power(activation, p - 2.0, where=activation > 0, out=np.zeros_like(activation))
        if p == 2.0:
            curvature = np.full_like(activation, 2.0)
        per_newton = np.zeros_like(forces)  # 0 without active force: F is held at F_PE
        np.divide(1.0, posture.active, out=per_newton, where=posture.active > 0.0)
        return curvature * per_newton**2

    def duality_gap(self, forces: np.ndarray, dual: np.ndarray, posture: _Posture) -> float:
        """Relative Lagrangian duality gap of a smooth objective at (forces, dual) (see
        ``OPTIMALITY_RTOL``): :meth:`absolute_duality_gap` over ``f(F)`` (0 when the gap is,
        infinite when only ``f(F)`` is 0); NaN for min-max."""
        gap = self.absolute_duality_gap(forces, dual, posture)
        if not gap > 0.0:
            return gap
        value = self.value(forces, posture)
        return gap / value if value > 0.0 else math.inf

    def absolute_duality_gap(self, forces: np.ndarray, dual: np.ndarray, posture: _Posture) -> float:
        """Lagrangian duality gap of a smooth objective at (forces, dual) [objective units]:
        ``f(F) - g(y)``, with the dual function ``g(y) = min_{lower <= G <= upper} f(G) - y^T (A G
        - tau)`` in closed form per muscle (the objectives are separable); it bounds ``f(F) -
        f*``. Round-off of the sums is allowed for (a gap within it is 0); NaN for min-max."""
        lower, upper = posture.lower, posture.upper
        push = posture.moment_arms.T @ dual  # (K,) s = A^T y, objective units per N
        objective = self.objective
        if objective is Objective.SUM_SQUARED_FORCE:
            best = np.clip(push / 2.0, lower, upper)
        elif objective is Objective.SUM_CUBED_STRESS:
            best = np.clip(np.sign(push) * np.sqrt(np.abs(push) * self.pcsa**3 / 3.0), lower, upper)
        elif objective is Objective.SUM_SQUARED_NORMALIZED_FORCE:
            best = np.clip(push * self.fmax**2 / 2.0, lower, upper)
        elif objective is Objective.SUM_ACTIVATION_POWER:
            active, passive, p = posture.active, posture.passive, self.exponent
            slope = push * active  # per unit of activation
            live = active > 0.0  # without active force a muscle is held at F_PE (a = 0)
            a_lo, a_hi = np.zeros_like(active), np.zeros_like(active)
            np.divide(lower - passive, active, out=a_lo, where=live)
            np.divide(upper - passive, active, out=a_hi, where=live)
            if p == 1.0:
                free = np.where(slope > 1.0, a_hi, a_lo)
            else:
                free = np.power(np.maximum(slope, 0.0) / p, 1.0 / (p - 1.0))
            best = np.where(live, passive + active * np.clip(free, a_lo, a_hi), lower)
        else:
            return math.nan
        value = self.value(forces, posture)
        best_value = self.value(best, posture)
        lagrangian = best_value - float(push @ best) + float(dual @ posture.torque)
        magnitude = abs(value) + abs(best_value) + float(np.abs(push * best).sum()) + abs(float(dual @ posture.torque))
        gap = value - lagrangian - 64 * np.finfo(float).eps * magnitude
        return max(gap, 0.0)

    @property
    def polishable(self) -> bool:
        """True where Newton's method suits the objective: not the LPs (min-max, ``p = 1``), nor
        ``1 < p < 2``, whose curvature ``p (p - 1) a^(p - 2)`` is unbounded at ``a = 0``."""
        if self.objective is Objective.MIN_MAX_NORMALIZED_FORCE:
            return False
        return not (self.objective is Objective.SUM_ACTIVATION_POWER and self.exponent < 2.0)

    # ---------------------------------------------------------------- results

    def nan_result(self, posture: _Posture, **fields: Any) -> SharingResult:
        k, j = len(self.muscle_names), len(self.joint_names)
        defaults = dict(
            muscle_names=self.muscle_names,
            joint_names=self.joint_names,
            forces_N=np.full(k, np.nan),
            objective=self.objective,
            objective_value=math.nan,
            iterations=0,
            required_torque_Nm=posture.torque,
            residual_Nm=np.full(j, np.nan),
            dual_Nm=np.full(j, np.nan),
            deficit_Nm=np.full(j, np.nan),
            lower_bound_N=posture.lower,
            upper_bound_N=posture.upper,
            lower_bound_dual=np.full(k, np.nan),
            upper_bound_dual=np.full(k, np.nan),
        )
        defaults.update(fields)
        return SharingResult(**defaults)

    def holdable_loads(self, posture: _Posture) -> LoadInterval | None:
        """The loads [N] along the posture's load direction that can be held
        (:func:`~limbsim.sharing.load_interval.load_interval` of the torque without the load), None when
        no load along it can be held, not even zero.

        Raises:
            ValueError: the posture has no load direction, or HiGHS failed on the LP.
        """
        if posture.load_direction is None:
            raise ValueError("holdable_loads needs a load direction (load_torque_per_newton_Nm).")
        fixed = posture.torque - posture.load * posture.load_direction
        return load_interval(posture.moment_arms, fixed, posture.load_direction, posture.lower,
                             posture.upper)

    def outside_holdable_loads(self, posture: _Posture, forces: np.ndarray) -> bool:
        """True when the posture's load, which ``forces`` hold, lies outside
        :meth:`holdable_loads`.

        A solver may call a load just outside the holdable interval optimal, since it accepts a
        small equilibrium residual; such a load is reported INFEASIBLE, so that every load
        inside the reported interval solves and every load outside does not. The LP runs only
        when the forces cannot be corrected, within their bounds, to hold both ``1 + 1e-6`` and
        ``1 - 1e-6`` times the load exactly (a load well inside passes that test by linear
        algebra). An LP that fails is no evidence: False.
        """
        if posture.load_direction is None or not posture.load > 0.0:
            return False
        if holds_load_either_side(posture.moment_arms, posture.torque, posture.load_direction,
                                  forces, posture.lower, posture.upper,
                                  np.array(posture.load * _LOAD_HEADROOM)):
            return False
        try:
            interval = self.holdable_loads(posture)
        except ValueError:
            return False
        return outside(interval, posture.load)

    def failure_result(
        self, posture: _Posture, status: Status, message: str, *, solver: str, iterations: int, started: float
    ) -> SharingResult:
        """A failed solve: decide with LPs whether the load is unholdable, and explain.

        INFEASIBLE when the deficit LP finds a joint short of torque by more than
        ``INFEASIBILITY_TOL_NM``, or when a load direction is given and the load exceeds the
        largest holdable load (:meth:`largest_load`); otherwise the solver's own status (a
        numerical failure on a holdable load).
        """
        empty = np.flatnonzero(posture.lower > posture.upper)
        if empty.size:
            listed = ", ".join(
                f"{self.muscle_names[k]!r} (F_PE {posture.lower[k]:.4g} N > Fmax {posture.upper[k]:.4g} N)"
                for k in empty
            )
            return self.nan_result(
                posture,
                status=Status.INFEASIBLE,
                message=f"No force satisfies the bounds of muscle(s) {listed}: the passive force "
                f"alone exceeds the upper bound; use Bounds.PHYSIOLOGICAL or check the muscle lengths.",
                solver=solver,
                iterations=iterations,
                solve_time_s=time.perf_counter() - started,
            )
        deficit = _min_l1_deficit(posture.moment_arms, posture.torque, posture.lower, posture.upper, self.fmax)
        interval, known = None, False
        if posture.load_direction is not None:
            try:
                interval, known = self.holdable_loads(posture), True
            except ValueError:  # the LP failed: the interval is unknown
                pass
        beyond = known and outside(interval, posture.load)
        if deficit is None and not beyond:
            return self.nan_result(
                posture,
                status=status,
                message=message + " The deficit LP (HiGHS) failed as well, so feasibility is unknown.",
                solver=solver,
                iterations=iterations,
                solve_time_s=time.perf_counter() - started,
            )
        if deficit is None:
            deficit = np.full(len(self.joint_names), math.nan)
        if not beyond and np.max(np.abs(deficit)) <= INFEASIBILITY_TOL_NM:
            # The solver's verdict of infeasibility is overruled by the LP: a numerical failure,
            # typically a load at the very limit of what the muscles can hold.
            return self.nan_result(
                posture,
                status=Status.SOLVER_ERROR if status is Status.INFEASIBLE else status,
                message=message + " The load is within the muscles' capacity (an LP balances it "
                "within the bounds), so this is a numerical failure; try another solver.",
                solver=solver,
                iterations=iterations,
                solve_time_s=time.perf_counter() - started,
                deficit_Nm=deficit,
            )
        short = [
            f"joint {self.joint_names[j]!r} lacks {abs(d):.4g} N·m of "
            f"{'flexion' if d > 0 else 'extension'} torque"
            for j, d in enumerate(deficit)
            if np.isfinite(d) and d != 0.0
        ]
        if short:
            message = "The load cannot be held: " + "; ".join(short) + "."
        elif np.all(np.isfinite(deficit)):
            message = (f"The load cannot be held: it is beyond the largest holdable load (each "
                       f"joint lacks less than {INFEASIBILITY_TOL_NM:g} N·m).")
        else:
            message = ("The load cannot be held: it is beyond the largest holdable load (the "
                       "deficit LP failed on this torque, so what each joint lacks is unknown).")
        if known:
            message += interval_sentence(interval, posture.load)
        return self.nan_result(
            posture,
            status=Status.INFEASIBLE,
            message=message,
            solver=solver,
            iterations=iterations,
            solve_time_s=time.perf_counter() - started,
            deficit_Nm=deficit,
            max_load_scale=None if interval is None else interval.highest,
            min_load_scale=None if interval is None else interval.lowest,
        )
