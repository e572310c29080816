"""MuJoCo's joint-equality polynomial, written once.

A joint equality (MJCF ``<equality><joint polycoef="c0 c1 c2 c3 c4"/>``) holds a follower joint
at ``y - y0 = c0 + c1 x + c2 x^2 + c3 x^3 + c4 x^4`` with ``x = q_driver - q0_driver`` (``y0``,
``q0``: the joints' ``qpos0``). :class:`limbsim.model.elements.Coupling` (any model) and
:class:`limbsim.model.elements.PolynomialFollower` (the paper's arm) evaluate it here.
"""

from __future__ import annotations

from typing import Any, Sequence

__all__ = ["POLYCOEF_COUNT", "polycoef_slope", "polycoef_value"]

POLYCOEF_COUNT = 5
"""Coefficients of a joint equality's polynomial in ``eq_data`` (c0..c4)."""


def polycoef_value(coefficients: Sequence[float], x: Any) -> Any:
    """``c0 + c1 x + ... + c4 x^4`` (a float or an array; Horner's rule)."""
    c0, c1, c2, c3, c4 = coefficients
    return (((c4 * x + c3) * x + c2) * x + c1) * x + c0


def polycoef_slope(coefficients: Sequence[float], x: Any) -> Any:
    """``d/dx`` of :func:`polycoef_value`: ``c1 + 2 c2 x + 3 c3 x^2 + 4 c4 x^3``."""
    _c0, c1, c2, c3, c4 = coefficients
    return ((4.0 * c4 * x + 3.0 * c3) * x + 2.0 * c2) * x + c1
