"""The paper's three-segment arm (Valdmanová and Čechová 2013), one model package beside the core.

Everything that knows this arm lives here: its data tables (``data/``, from MoBL-ARMS), the MJCF
writer, the model class and its postures, the paper's Hill-type curves (Eqs 8-14), the paper's
cases and published numbers, the reproduction of its tables, and the validation of its moment
arms against the reference. The generic core (:mod:`limbsim.statics.mechanics`, :mod:`limbsim.sharing`,
:mod:`limbsim.solve.posture_solver`, :mod:`limbsim.studies.batch.study`, ...) reads the arm only through what its MJCF and
:class:`~limbsim.model.model.Model` say. Importing this package registers the arm's
variants (``"anatomical"``, the default, and ``"paper"``) and its muscle curves (``"paper"``,
``"millard"``, ``"mujoco"``) in :mod:`limbsim.model.registry`; :mod:`limbsim` imports it.
"""

from __future__ import annotations

import functools
from typing import Any

import limbsim.model.registry as _registry
from limbsim.models.paper_arm import model as _model
from limbsim.models.paper_arm.curves import CurveChoice as _CurveChoice
from limbsim.models.paper_arm.curves import muscle_curve_set as _muscle_curve_set
from limbsim.models.paper_arm.hill import HillParameters as _HillParameters

_OWNER = "the paper's arm"
_OPTIONS = ("centre_of_mass", "forearm", "shoulder_girdle", "path")


def _load(variant: _model.Variant, **options: Any) -> _model.Model:
    return _model.load_model(variant, **options)


def _curves(choice: _CurveChoice, model: Any, parameters: Any) -> Any:
    return _muscle_curve_set(choice, model, hill=parameters)


def _register() -> None:
    """The paper arm's model sources (its variants, the anatomical one the default) and its
    muscle curves, by name (see :mod:`limbsim.model.registry`)."""
    for variant in _model.Variant:
        _registry.register_model(variant.value, functools.partial(_load, variant), options=_OPTIONS,
                                 owner=_OWNER, default=variant is _model.Variant.ANATOMICAL,
                                 description=f"the paper's arm, {variant.value} muscle routing")
    for choice in _CurveChoice:
        _registry.register_curves(choice, functools.partial(_curves, choice),
                                  default_parameters=(_HillParameters() if choice is _CurveChoice.PAPER
                                                      else None))
    _registry.register_muscle_groups(_model.muscle_groups)


_register()
