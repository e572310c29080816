"""Millard 2012 muscle curves at zero velocity: the curves MoBL-ARMS's muscles come with.

The anatomy of limbsim's paper arm (Fmax, optimal fibre length, tendon slack length) is taken from
MoBL-ARMS (Saul et al. 2015), whose 50 muscles are OpenSim ``Millard2012EquilibriumMuscle`` s
(Millard M, Uchida T, Seth A, Delp SL 2013, Flexing computational muscle: modeling and
simulation of musculotendon dynamics, J Biomech Eng 135(2):021005). This module evaluates that
muscle's curves -- normalised active force-length ``fal(l~)`` and passive (fibre) force-length
``fpe(l~)`` of the normalised fibre length ``l~ = l / l_opt`` -- the way OpenSim builds them, as
chains of quintic Bézier "corners" (``SmoothSegmentedFunctionFactory``,
``SegmentedQuinticBezierToolkit``, ``SmoothSegmentedFunction`` in opensim-core, tag 4.0,
commit 5bd0f43). In a held posture the fibre velocity is 0, where the force-velocity curve is 1
by construction (it passes through ``(0, 1)``; OpenSim 4.6's ``ForceVelocityCurve.calcValue(0)``
is 1.0 for MoBL-ARMS's force-velocity parameters, 0, 0.25, 5, 0, 0.15, 1.4, and for the
default), and the fibre damping adds nothing, so the isometric tension is

    F = Fmax (a fal(l~) + fpe(l~))          a = (F - Fmax fpe) / (Fmax fal)

with the same rigid tendon and neglected pennation as the paper's curves
(:mod:`limbsim.models.paper_arm.hill`): ``l = L_MTU - l_slack``. Only the curves differ; MoBL-ARMS's
compliant tendon and pennation are not modelled here (they are not part of the paper's model).

Two parameter sets (:class:`MillardParameters`):

* :data:`MOBL_ARMS` (the default): the values every one of MoBL-ARMS's 50 muscles carries in
  ``MOBL_ARMS.osim``, the file limbsim's anatomy data were read from (README, "Anatomy data"):
  active force-length
  ``min_norm_active_fiber_length 0.4327``, ``transition_norm_fiber_length 0.728``,
  ``max_norm_active_fiber_length 1.595``, ``shallow_ascending_slope 0.4613``,
  ``minimum_value 0``; fibre force-length ``strain_at_zero_force 0``,
  ``strain_at_one_norm_force 0.6405``, ``stiffness_at_low_force 0.0751``,
  ``stiffness_at_one_norm_force 6.3163``, ``curviness 0.6658``.
* :data:`OPENSIM_DEFAULT`: OpenSim's defaults for a curve built without properties
  (``ActiveForceLengthCurve::constructProperties``: 0.47 - 0.0259, 0.73, 1.8123, 0.8616, 0.1;
  ``FiberForceLengthCurve``: strains 0 and 0.7, and, when the optional properties are empty,
  ``stiffness_at_low_force 0.2``, ``stiffness_at_one_norm_force 2/(0.7 - 0)``,
  ``curviness 0.75``).

How the curves are built (from the factory's published construction, re-derived here):

* A *corner* joins ``(x0, y0)`` with slope ``k0`` to ``(x1, y1)`` with slope ``k1``: the two
  lines meet at ``(xc, yc)``; the six control points are ``P0, P0 + c (C - P0)`` (twice),
  ``P1 + c (C - P1)`` (twice), ``P1`` with ``c = 0.1 + 0.8 curviness``. ``x(u)`` is increasing,
  so a length gives one ``u`` and ``y(u)`` is the curve's value.
* Active force-length (curviness 1): with ``x0 < x1 < x2 = 1 < x3`` the four lengths above,
  ``d = 0.05``, ``xs = 1 - d``, ``y1 = 1 - slope (xs - x1)``: five corners through
  ``(x0, ymin, 0)``, ``(x0 + (x1 - x0)/2, y1/2, 1.25 y1/(x1 - x0))``,
  ``(x1 + (xs - x1)/2, y1 + (1 - y1)/2, slope)``, ``(1, 1, 0)``,
  ``(1 + d + (x3 - 1 - d)/2, 1/2, -1/(x3 - 1 - 2 d))``, ``(x3, ymin, 0)``; ``ymin`` outside.
  The peak is exactly 1 at ``l~ = 1``.
* Passive force-length: ``xz = 1 + strain_at_zero_force``, ``xi = 1 + strain_at_one_norm_force``,
  ``dx = min(0.1 / k_iso, 0.1 (xi - xz))``, a toe corner from ``(xz, 0, 0)`` to
  ``(xz + dx, k_low dx/2, k_low)`` and a corner from there to ``(xi, 1, k_iso)``; 0 below
  ``xz`` and the straight line ``1 + k_iso (l~ - xi)`` above ``xi``. So ``fpe = 1`` exactly at
  the strain at one normalised force.

Quick start::

    import numpy as np
    from limbsim.models.paper_arm import millard

    millard.active_force_length(np.array([0.4327, 1.0, 1.595]))   # [0, 1, 0]
    millard.passive_force_length(np.array([1.0, 1.6405]))         # [0, 1]

Conventions: dimensionless curves of the normalised fibre length ``l~`` (any shape); forces in N,
lengths in m; tension positive.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from limbsim.models.paper_arm.hill import MuscleParameters

__all__ = [
    "MillardParameters",
    "MOBL_ARMS",
    "OPENSIM_DEFAULT",
    "QuinticBezierCurve",
    "active_force_length_curve",
    "passive_force_length_curve",
    "active_force_length",
    "passive_force_length",
    "MillardCurves",
]

FloatArray = npt.NDArray[np.float64]

SHOULDER_HALF_WIDTH = 0.05
"""``xDelta / x2`` of OpenSim's active force-length construction: the plateau's half width."""
ASCENDING_SLOPE_FACTOR = 1.25
"""The steep ascending limb's slope at its midpoint, relative to the chord ``y1 / (x1 - x0)``."""
ACTIVE_CURVINESS = 1.0
"""OpenSim builds every active force-length curve with curviness 1."""
TOE_FRACTION = 0.1
"""The passive curve's toe spans ``min(0.1 / k_iso, 0.1 (x_iso - x_zero))``."""
_NEWTON_STEPS = 6  # after bisection to 2^-12 in u, Newton's quadratic steps reach round-off
_BISECTION_STEPS = 12


@dataclass(frozen=True)
class MillardParameters:
    """Parameters of the active and passive force-length curves (all dimensionless).

    Attributes:
        min_norm_active_fiber_length: ``l~`` where the active curve leaves its minimum (x0).
        transition_norm_fiber_length: ``l~`` where the steep ascending limb meets the shallow
            one (x1).
        max_norm_active_fiber_length: ``l~`` where the descending limb reaches the minimum (x3).
        shallow_ascending_slope: slope of the shallow ascending limb below ``l~ = 1``.
        minimum_value: the active curve's value outside ``[x0, x3]``.
        strain_at_zero_force: fibre strain ``l~ - 1`` where the passive force starts.
        strain_at_one_norm_force: fibre strain where the passive force is Fmax.
        stiffness_at_low_force: passive slope at the end of the toe, per unit ``l~``.
        stiffness_at_one_norm_force: passive slope at one normalised force (and beyond).
        curviness: the passive curve's curviness in [0, 1].

    Raises:
        ValueError: a value not finite, or an inequality OpenSim's factory requires violated
            (``0 <= x0 < x1 < 1 < x3``, ``0 <= minimum < 1``,
            ``0 <= slope < (1 - minimum)/(1 - x1)``, ``e0 < e1``, ``k_iso > 1/(e1 - e0)``,
            ``0 < k_low < 1/(e1 - e0)``, ``0 <= curviness <= 1``); the message names it.
    """

    min_norm_active_fiber_length: float
    transition_norm_fiber_length: float
    max_norm_active_fiber_length: float
    shallow_ascending_slope: float
    minimum_value: float
    strain_at_zero_force: float
    strain_at_one_norm_force: float
    stiffness_at_low_force: float
    stiffness_at_one_norm_force: float
    curviness: float
    source: str = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "source":
                continue
            value = getattr(self, f.name)
            if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                    and math.isfinite(value)):
                raise ValueError(f"MillardParameters.{f.name} = {value!r} is invalid; it must be a "
                                 f"finite number.")
        x0, x1 = self.min_norm_active_fiber_length, self.transition_norm_fiber_length
        x3, ymin = self.max_norm_active_fiber_length, self.minimum_value
        e0, e1 = self.strain_at_zero_force, self.strain_at_one_norm_force
        checks = [
            (0.0 <= x0 < x1 < 1.0 < x3,
             f"the active lengths must satisfy 0 <= min_norm_active_fiber_length ({x0}) < "
             f"transition_norm_fiber_length ({x1}) < 1 < max_norm_active_fiber_length ({x3})"),
            (0.0 <= ymin < 1.0, f"minimum_value = {ymin} must be in [0, 1)"),
            (0.0 <= self.shallow_ascending_slope < (1.0 - ymin) / (1.0 - x1),
             f"shallow_ascending_slope = {self.shallow_ascending_slope} must be in "
             f"[0, {(1.0 - ymin) / (1.0 - x1):.6g}) (= (1 - minimum_value)/(1 - x1))"),
            (e0 < e1, f"strain_at_zero_force ({e0}) must be below strain_at_one_norm_force ({e1})"),
            (self.stiffness_at_one_norm_force > 1.0 / (e1 - e0) if e1 > e0 else False,
             f"stiffness_at_one_norm_force = {self.stiffness_at_one_norm_force} must exceed "
             f"1/(e1 - e0)"),
            (0.0 < self.stiffness_at_low_force < 1.0 / (e1 - e0) if e1 > e0 else False,
             f"stiffness_at_low_force = {self.stiffness_at_low_force} must be in (0, 1/(e1 - e0))"),
            (0.0 <= self.curviness <= 1.0, f"curviness = {self.curviness} must be in [0, 1]"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(f"MillardParameters: {message}; OpenSim's curve factory requires "
                                 f"it. Fix that parameter or use MOBL_ARMS or OPENSIM_DEFAULT.")


MOBL_ARMS = MillardParameters(
    min_norm_active_fiber_length=0.4327, transition_norm_fiber_length=0.728,
    max_norm_active_fiber_length=1.595, shallow_ascending_slope=0.4613, minimum_value=0.0,
    strain_at_zero_force=0.0, strain_at_one_norm_force=0.6405, stiffness_at_low_force=0.0751,
    stiffness_at_one_norm_force=6.3163, curviness=0.6658,
    source="MOBL_ARMS.osim (Saul et al. 2015), the same for all 50 muscles")
"""The curves of MoBL-ARMS's muscles, as its model file gives them."""

OPENSIM_DEFAULT = MillardParameters(
    min_norm_active_fiber_length=0.47 - 0.0259, transition_norm_fiber_length=0.73,
    max_norm_active_fiber_length=1.8123, shallow_ascending_slope=0.8616, minimum_value=0.1,
    strain_at_zero_force=0.0, strain_at_one_norm_force=0.7, stiffness_at_low_force=0.2,
    stiffness_at_one_norm_force=2.0 / 0.7, curviness=0.75,
    source="opensim-core 4.0 ActiveForceLengthCurve / FiberForceLengthCurve defaults")
"""OpenSim's default Millard 2012 curves (a muscle whose file gives no curve properties)."""


def _scaled_curviness(curviness: float) -> float:
    return 0.1 + 0.8 * curviness


def _corner(x0: float, y0: float, k0: float, x1: float, y1: float, k1: float,
            curviness: float) -> tuple[np.ndarray, np.ndarray]:
    """The six x and y control points of the quintic Bézier corner from (x0, y0) with slope k0
    to (x1, y1) with slope k1."""
    if abs(k0 - k1) > math.sqrt(np.finfo(float).eps):
        xc = (y1 - y0 - x1 * k1 + x0 * k0) / (k0 - k1)
    else:
        xc = 0.5 * (x0 + x1)
    yc = (xc - x1) * k1 + y1
    c = _scaled_curviness(curviness)
    xa, ya = x0 + c * (xc - x0), y0 + c * (yc - y0)
    xb, yb = x1 + c * (xc - x1), y1 + c * (yc - y1)
    return np.array([x0, xa, xa, xb, xb, x1]), np.array([y0, ya, ya, yb, yb, y1])


_BINOMIAL5 = np.array([1.0, 5.0, 10.0, 10.0, 5.0, 1.0])


def _power_basis(points: np.ndarray) -> np.ndarray:
    """Coefficients (highest power first, for np.polyval-style Horner) of the quintic Bézier
    polynomial with the given six control points (..., 6)."""
    # B(u) = sum_i C(5,i) u^i (1-u)^(5-i) P_i = sum_j a_j u^j,
    # a_j = C(5,j) sum_{i<=j} (-1)^(j-i) C(j,i) P_i
    coeffs = np.zeros(points.shape[:-1] + (6,))
    for j in range(6):
        total = np.zeros(points.shape[:-1])
        for i in range(j + 1):
            total = total + (-1.0) ** (j - i) * math.comb(j, i) * points[..., i]
        coeffs[..., 5 - j] = math.comb(5, j) * total
    return coeffs


def _horner(coeffs: np.ndarray, u: np.ndarray) -> np.ndarray:
    value = coeffs[..., 0]
    for j in range(1, coeffs.shape[-1]):
        value = value * u + coeffs[..., j]
    return value


@dataclass(frozen=True, eq=False)
class QuinticBezierCurve:
    """A chain of quintic Bézier corners ``(x(u), y(u))``, extended by straight lines.

    Attributes:
        x_points, y_points: (S, 6) control points of the S sections, in increasing x.
        left_value, left_slope: the line ``y = left_value + left_slope (x - x_start)`` below the
            first section.
        right_value, right_slope: the line above the last section.
    """

    x_points: np.ndarray
    y_points: np.ndarray
    left_value: float
    left_slope: float
    right_value: float
    right_slope: float

    def __post_init__(self) -> None:
        x = np.array(self.x_points, dtype=float)
        y = np.array(self.y_points, dtype=float)
        if x.ndim != 2 or x.shape[1] != 6 or y.shape != x.shape:
            raise ValueError(f"QuinticBezierCurve needs (S, 6) x and y control points; got "
                             f"{x.shape} and {y.shape}.")
        if np.any(np.diff(x, axis=1) < 0) or np.any(x[1:, 0] != x[:-1, 5]):
            raise ValueError("QuinticBezierCurve sections must join end to start with "
                             "non-decreasing x control points.")
        for name, value in (("x_points", x), ("y_points", y)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_cx", _power_basis(x))
        object.__setattr__(self, "_cy", _power_basis(y))
        dcx = self._cx[:, :-1] * np.arange(5, 0, -1.0)
        object.__setattr__(self, "_dcx", dcx)

    @property
    def domain(self) -> tuple[float, float]:
        """The x range covered by the Bézier sections."""
        return float(self.x_points[0, 0]), float(self.x_points[-1, 5])

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        """The curve's value at ``x`` (any shape)."""
        x = np.asarray(x, dtype=float)
        start, end = self.domain
        inside = (x >= start) & (x <= end)
        out = np.where(x < start, self.left_value + self.left_slope * (x - start),
                       self.right_value + self.right_slope * (x - end))
        if not inside.any():
            return out
        xs = x[inside]
        section = np.clip(np.searchsorted(self.x_points[:, 0], xs, side="right") - 1,
                          0, len(self.x_points) - 1)
        cx, dcx, cy = self._cx[section], self._dcx[section], self._cy[section]
        lo, hi = np.zeros_like(xs), np.ones_like(xs)
        for _ in range(_BISECTION_STEPS):  # x(u) increases: bracket u
            mid = 0.5 * (lo + hi)
            below = _horner(cx, mid) < xs
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        u = 0.5 * (lo + hi)
        for _ in range(_NEWTON_STEPS):
            slope = _horner(dcx, u)
            step = np.divide(_horner(cx, u) - xs, slope, out=np.zeros_like(u), where=slope > 0)
            u = np.clip(u - step, lo, hi)
        out[inside] = _horner(cy, u)
        return out


def active_force_length_curve(params: MillardParameters = MOBL_ARMS) -> QuinticBezierCurve:
    """The normalised active force-length curve ``fal(l~)`` of ``params``."""
    x0, x1 = params.min_norm_active_fiber_length, params.transition_norm_fiber_length
    x2, x3 = 1.0, params.max_norm_active_fiber_length
    ymin, slope = params.minimum_value, params.shallow_ascending_slope
    delta = SHOULDER_HALF_WIDTH * x2
    xs = x2 - delta
    y1 = 1.0 - slope * (xs - x1)
    knots = [
        (x0, ymin, 0.0),
        (x0 + 0.5 * (x1 - x0), 0.5 * y1, ASCENDING_SLOPE_FACTOR * y1 / (x1 - x0)),
        (x1 + 0.5 * (xs - x1), y1 + 0.5 * (1.0 - y1), slope),
        (x2, 1.0, 0.0),
        ((x2 + delta) + 0.5 * (x3 - (x2 + delta)), 0.5, -1.0 / ((x3 - delta) - (x2 + delta))),
        (x3, ymin, 0.0),
    ]
    sections = [_corner(*a, *b, ACTIVE_CURVINESS) for a, b in zip(knots[:-1], knots[1:])]
    return QuinticBezierCurve(np.array([s[0] for s in sections]), np.array([s[1] for s in sections]),
                              ymin, 0.0, ymin, 0.0)


def passive_force_length_curve(params: MillardParameters = MOBL_ARMS) -> QuinticBezierCurve:
    """The normalised passive (fibre) force-length curve ``fpe(l~)`` of ``params``."""
    x_zero = 1.0 + params.strain_at_zero_force
    x_iso = 1.0 + params.strain_at_one_norm_force
    k_low, k_iso = params.stiffness_at_low_force, params.stiffness_at_one_norm_force
    dx = min(TOE_FRACTION / k_iso, TOE_FRACTION * (x_iso - x_zero))
    x_low = x_zero + dx
    y_low = k_low * (x_low - (x_zero + 0.5 * dx))
    toe = _corner(x_zero, 0.0, 0.0, x_low, y_low, k_low, params.curviness)
    rise = _corner(x_low, y_low, k_low, x_iso, 1.0, k_iso, params.curviness)
    return QuinticBezierCurve(np.array([toe[0], rise[0]]), np.array([toe[1], rise[1]]),
                              0.0, 0.0, 1.0, k_iso)


def active_force_length(normalized_fibre_length: npt.ArrayLike,
                        params: MillardParameters = MOBL_ARMS) -> FloatArray:
    """``fal(l~)``, dimensionless, at normalised fibre lengths ``l / l_opt`` (any shape)."""
    return active_force_length_curve(params)(normalized_fibre_length)


def passive_force_length(normalized_fibre_length: npt.ArrayLike,
                         params: MillardParameters = MOBL_ARMS) -> FloatArray:
    """``fpe(l~)``, dimensionless, at normalised fibre lengths ``l / l_opt`` (any shape)."""
    return passive_force_length_curve(params)(normalized_fibre_length)


class MillardCurves:
    """Millard 2012 curves of one set of muscle strings, for lengths evaluated many times.

    The same interface as :class:`limbsim.models.paper_arm.hill.HillCurves`: rigid tendon, pennation
    neglected, ``l = L_MTU - l_slack``; a string whose MTU is not longer than its tendon is slack
    (no active and no passive force).

    Args:
        muscles: the K muscle strings (Fmax, l_opt, l_slack).
        params: the curves' parameters (default MoBL-ARMS's).
    """

    name = "millard"

    def __init__(self, muscles: MuscleParameters, params: MillardParameters = MOBL_ARMS) -> None:
        self.muscles = muscles
        self.params = params
        self._active = active_force_length_curve(params)
        self._passive = passive_force_length_curve(params)
        self._slack_length = np.asarray(muscles.tendon_slack_length_m, dtype=float)
        self._lopt = np.asarray(muscles.optimal_fibre_length_m, dtype=float)
        self._fmax = np.asarray(muscles.fmax_N, dtype=float)

    @property
    def description(self) -> str:
        """One line naming the curves, for reports."""
        return f"Millard 2012 (OpenSim Millard2012EquilibriumMuscle), parameters of {self.params.source}"

    def at(self, mtu_length_m: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """Fibre length [m], ``Fmax fal`` [N], ``Fmax fpe`` [N] (..., K) and the slack mask at
        MTU lengths (..., K) m."""
        mtu = np.asarray(mtu_length_m, dtype=float)
        fibre = mtu - self._slack_length
        slack = ~(fibre > 0.0)
        normalized = np.where(slack, 1.0, fibre / self._lopt)
        active = self._fmax * self._active(normalized)
        passive = self._fmax * self._passive(normalized)
        if slack.any():
            active = np.where(slack, 0.0, active)
            passive = np.where(slack, 0.0, passive)
        return fibre, active, passive, slack
