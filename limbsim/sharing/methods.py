"""Which method ``ForceSharingProblem(solver=DUAL_NEWTON)`` runs: :mod:`limbsim.sharing.dual_newton`
registers itself here when imported (``limbsim.sharing`` imports it), so that the entry point and
the result types need no import of the method that builds on them."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

__all__ = ["DUAL_NEWTON", "DualNewtonMethod", "register_dual_newton", "dual_newton_method"]

DUAL_NEWTON = "DUAL_NEWTON"
"""``ForceSharingProblem(solver=DUAL_NEWTON)``: limbsim's dual Newton method
(:class:`limbsim.sharing.dual_newton.FastSharing`) for F01-F03, vectorised over postures; the cvxpy problem
(:data:`limbsim.sharing.REFERENCE_SOLVER`) solves what it does not converge on."""


@dataclasses.dataclass(frozen=True)
class DualNewtonMethod:
    """The dual Newton method as :mod:`limbsim.sharing.dual_newton` registers it (:func:`register_dual_newton`).

    Attributes:
        build: ``build(problem) -> solver`` of a :class:`ForceSharingProblem`.
        objectives: the objectives it solves (F01-F03).
        solver_name: ``SharingResult.solver`` of a posture it solved.
        converged_message: the message of a posture it solved.
    """

    build: Callable[[Any], Any]
    objectives: tuple[Any, ...]
    solver_name: str
    converged_message: str


_DUAL_NEWTON_METHOD: list[DualNewtonMethod] = []


def register_dual_newton(method: DualNewtonMethod) -> None:
    """Make ``ForceSharingProblem(solver=DUAL_NEWTON)`` use ``method``;
    :mod:`limbsim.sharing.dual_newton` calls it when imported (:mod:`limbsim.sharing` imports
    it), so that the entry point needs no import of the method that builds on it."""
    _DUAL_NEWTON_METHOD[:] = [method]


def dual_newton_method() -> DualNewtonMethod:
    """The registered dual Newton method.

    Raises:
        RuntimeError: none is registered (``import limbsim.sharing`` registers its dual_newton's).
    """
    if not _DUAL_NEWTON_METHOD:
        raise RuntimeError(f"The {DUAL_NEWTON} solver is limbsim.statics.batched's and is not registered; "
                           f"import limbsim (which imports limbsim.statics.batched) first.")
    return _DUAL_NEWTON_METHOD[0]
