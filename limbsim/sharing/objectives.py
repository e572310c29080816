"""The objectives (F01-F03, OpenSim's activation power, AnyBody's min-max) and force bounds of
force sharing, parsed from a member or its name (units and signs: :mod:`limbsim.sharing`)."""

from __future__ import annotations

import enum
from typing import Any

__all__ = ["Objective", "Bounds"]


class Objective(enum.Enum):
    """The cost minimised to share the torque among muscles.

    Members and their values (the value is the canonical name, e.g. for CSV columns):

    * ``SUM_SQUARED_FORCE`` (``"sum_squared_force"``, paper F01): ``sum F_k²`` [N²].
    * ``SUM_CUBED_STRESS`` (``"sum_cubed_stress"``, paper F02): ``sum (F_k / PCSA_k)³`` [Pa³].
    * ``SUM_SQUARED_NORMALIZED_FORCE`` (``"sum_squared_normalized_force"``, paper F03):
      ``sum (F_k / Fmax_k)²`` [dimensionless].
    * ``SUM_ACTIVATION_POWER`` (``"sum_activation_power"``, OpenSim static optimisation):
      ``sum a_k^p`` with ``a_k = (F_k - F_PE,k) / F_CE,k`` and ``p = activation_exponent >= 1``
      (default 2) [dimensionless]; needs ``active_force_N`` and ``passive_force_N``.
    * ``MIN_MAX_NORMALIZED_FORCE`` (``"min_max_normalized_force"``, AnyBody's min/max
      criterion): ``max_k F_k / Fmax_k`` [dimensionless], solved as a linear programme with an
      epigraph variable ``t >= F_k / Fmax_k``. The optimal *value* is unique but the forces in
      general are not: muscles that do not limit the maximum may take any force that keeps them
      below it. No secondary term is added; an interior-point solver returns a point near the
      middle of the optimal face, a simplex solver a vertex.
    """

    SUM_SQUARED_FORCE = "sum_squared_force"
    SUM_CUBED_STRESS = "sum_cubed_stress"
    SUM_SQUARED_NORMALIZED_FORCE = "sum_squared_normalized_force"
    SUM_ACTIVATION_POWER = "sum_activation_power"
    MIN_MAX_NORMALIZED_FORCE = "min_max_normalized_force"

    @classmethod
    def parse(cls, name_or_member: Objective | str) -> Objective:
        """Returns the objective named by a member, its value, its name or a paper alias.

        Args:
            name_or_member: an ``Objective``; or, case-insensitively, a value
                (``"sum_squared_force"``), a member name (``"SUM_SQUARED_FORCE"``) or one of the
                paper's labels ``"F01"``, ``"F02"``, ``"F03"``.

        Returns:
            The matching member.

        Raises:
            ValueError: the name is not one of the accepted names (all are listed).
            TypeError: the argument is neither an ``Objective`` nor a string.
        """
        return _parse_member(cls, name_or_member, "objective", _OBJECTIVE_ALIASES)

    @property
    def units(self) -> str:
        """Units of ``SharingResult.objective_value`` for this objective."""
        return _OBJECTIVE_UNITS[self]


_OBJECTIVE_ALIASES: dict[str, Objective] = {
    "f01": Objective.SUM_SQUARED_FORCE,
    "f02": Objective.SUM_CUBED_STRESS,
    "f03": Objective.SUM_SQUARED_NORMALIZED_FORCE,
}

_OBJECTIVE_UNITS: dict[Objective, str] = {
    Objective.SUM_SQUARED_FORCE: "N^2",
    Objective.SUM_CUBED_STRESS: "Pa^3",
    Objective.SUM_SQUARED_NORMALIZED_FORCE: "1",
    Objective.SUM_ACTIVATION_POWER: "1",
    Objective.MIN_MAX_NORMALIZED_FORCE: "1",
}


class Bounds(enum.Enum):
    """Box bounds on the muscle forces.

    * ``PAPER`` (``"paper"``): ``0 <= F <= Fmax`` (muscles cannot push, nor exceed their
      maximal isometric force), as in the paper. With ``SUM_ACTIVATION_POWER`` the lower bound is
      ``F_PE`` instead of 0 (activation ``>= 0``), and the activation may exceed 1 where
      ``F_PE + F_CE < Fmax``.
    * ``PHYSIOLOGICAL`` (``"physiological"``): ``F_PE(l) <= F <= F_PE(l) + F_CE(l)``, i.e. the
      activation is in ``[0, 1]`` at the current length; needs ``active_force_N`` and
      ``passive_force_N``.
    """

    PAPER = "paper"
    PHYSIOLOGICAL = "physiological"

    @classmethod
    def parse(cls, name_or_member: Bounds | str) -> Bounds:
        """Returns the bounds named by a member, its value or its name (case-insensitive).

        Raises:
            ValueError: unknown name (the accepted ones are listed).
            TypeError: neither a ``Bounds`` nor a string.
        """
        return _parse_member(cls, name_or_member, "bounds", {})


def _parse_member(cls: type[enum.Enum], name_or_member: Any, what: str,
                  aliases: dict[str, Any]) -> Any:
    """The member of ``cls`` named by a member, its value, its name or an alias (any case).

    Raises:
        ValueError: an unknown name (every accepted one is listed).
        TypeError: neither a member of ``cls`` nor a string.
    """
    if isinstance(name_or_member, cls):
        return name_or_member
    if not isinstance(name_or_member, str):
        raise TypeError(f"{what.capitalize()} must be a{'n' if cls.__name__[0] in 'AEIOU' else ''}"
                        f" {cls.__name__} or a string, got {type(name_or_member).__name__} "
                        f"{name_or_member!r}.")
    key = name_or_member.strip().lower()
    for member in cls:
        if key in (member.value, member.name.lower()):
            return member
    if key in aliases:
        return aliases[key]
    # Each accepted name once: a member's name is its value in upper case (listed only where
    # it is not), and case does not matter.
    accepted = [m.value for m in cls] + [m.name for m in cls if m.name.lower() != m.value]
    accepted += sorted(a.upper() for a in aliases)
    raise ValueError(f"Unknown {what} {name_or_member!r}; accepted (in any case): "
                     f"{', '.join(accepted)}.")
