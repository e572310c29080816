"""The choice of muscle curves for the paper arm: the paper's, Millard 2012's, or MuJoCo's.

A :class:`CurveChoice` names the curves that turn a muscle-tendon length into the force at full
activation ``F_CE = Fmax FL`` and the passive force ``F_PE`` at zero velocity; everything that
depends on them follows the choice: the activation ``a = (F - F_PE) / F_CE`` and the
physiological bounds ``F_PE <= F <= F_PE + F_CE`` (activation in [0, 1]). The paper's bounds
``0 <= F <= Fmax`` do not depend on the curves.

* ``paper`` (the default, and the curves of the paper's tables): Eqs 10-11 of Valdmanová &
  Čechová 2013 (:class:`limbsim.models.paper_arm.hill.HillCurves`): a Gaussian active force-length of
  width ``C_sh = 0.4`` and an exponential passive force.
* ``millard``: the Millard 2012 curves MoBL-ARMS's muscles come with
  (:class:`limbsim.models.paper_arm.millard.MillardCurves`, the parameters of ``MOBL_ARMS.osim``).
* ``mujoco``: MuJoCo's own muscle curves with the MJCF's ``<muscle>`` parameters
  (:class:`limbsim.models.paper_arm.mujoco_curves.MujocoCurves`).

The first two use MoBL-ARMS's optimal fibre and tendon slack lengths with a rigid tendon; MuJoCo's
normalises the length by its actuator's length range instead.

Every choice builds a :class:`MuscleCurveSet`: ``at(mtu_length_m)`` gives fibre length [m],
``F_CE`` [N], ``F_PE`` [N] and the slack mask, each ``(..., K)``.
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from limbsim.muscles.muscle_model import MuscleCurveSet
from limbsim.models.paper_arm.hill import HillCurves, HillParameters
from limbsim.models.paper_arm.millard import MOBL_ARMS, MillardCurves
from limbsim.models.paper_arm.mujoco_curves import MujocoCurves

if TYPE_CHECKING:
    from limbsim.model.model import Model

__all__ = ["CurveChoice", "MuscleCurveSet", "muscle_curve_set"]

FloatArray = npt.NDArray[np.float64]


class CurveChoice(enum.Enum):
    """Which muscle curves give ``F_CE`` and ``F_PE`` (see the module docstring)."""

    PAPER = "paper"
    MILLARD = "millard"
    MUJOCO = "mujoco"

    @classmethod
    def parse(cls, value: CurveChoice | str) -> CurveChoice:
        """The choice named by a member or its value (any case).

        Raises:
            ValueError: an unknown name (the message lists the known ones).
        """
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            for member in cls:
                if value.strip().lower() == member.value:
                    return member
        raise ValueError(f"Unknown muscle curves {value!r}; choose one of "
                         f"{', '.join(m.value for m in cls)}.")


def muscle_curve_set(choice: CurveChoice | str, model: Model, *,
                     hill: HillParameters | None = None) -> MuscleCurveSet:
    """The curves ``choice`` names for the model's muscle strings.

    Args:
        choice: ``"paper"``, ``"millard"`` or ``"mujoco"`` (or a :class:`CurveChoice`).
        model: the paper arm.
        hill: the paper curves' shape parameters (default the paper's); only with ``"paper"``.

    Raises:
        ValueError: an unknown choice, or ``hill`` given with other curves than the paper's.
    """
    choice = CurveChoice.parse(choice)
    if hill is not None and choice is not CurveChoice.PAPER:
        raise ValueError(f"Hill parameters shape the paper's curves; the {choice.value!r} curves "
                         f"have their own. Drop hill= or use curves='paper'.")
    if choice is CurveChoice.PAPER:
        return HillCurves(model.muscle_parameters, hill or HillParameters())
    if choice is CurveChoice.MILLARD:
        return MillardCurves(model.muscle_parameters, MOBL_ARMS)
    return MujocoCurves(model.mj_model, model.muscle_names)
