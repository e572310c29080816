"""What a model package adds to the MuJoCo model it builds (the paper's arm is one such package).

A model package (:mod:`limbsim.models.paper_arm`) writes or ships an MJCF and loads it into a
:class:`limbsim.model.model.Model`, like any other source; beside the MJCF it supplies what MuJoCo's
model does not hold: the muscles' Hill-type parameters (optimal fibre and tendon slack lengths,
pennation, PCSA), the muscle curves and force bounds it is solved with by default, its default
balanced joints and load sites, its segment-angle convention, and how to load it again (in a
worker process, from its registered name and options). The core reads the package only through
this record, and never imports the package itself.
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["ModelPackage"]


@dataclasses.dataclass(frozen=True, eq=False)
class ModelPackage:
    """A model package's part of a loaded :class:`~limbsim.model.model.Model`.

    Attributes:
        source: the registered name that loads the model again (:mod:`limbsim.model.registry`;
            the paper arm's ``"anatomical"`` or ``"paper"``).
        load_options: the options that, with ``source``, load the same model again:
            ``limbsim.load_model(source, **load_options)`` (strings and booleans; read-only).
        description: one line on what was loaded, for reports (e.g. the routing and options).
        muscle_parameters: Fmax, optimal fibre length, tendon slack length, pennation and PCSA
            of every muscle string (:class:`limbsim.models.paper_arm.hill.MuscleParameters`), what
            the package's muscle curves need.
        curves: the name of the muscle curves the model is solved with unless told otherwise
            (:func:`limbsim.model.registry.curve_provider`).
        bounds: the force bounds it is solved with unless told otherwise (``"paper"`` or
            ``"physiological"``, :class:`limbsim.sharing.Bounds`).
        balanced: the joints the muscles balance unless told otherwise.
        load_sites: the sites a load is usually put on, first the default one.
        segment_to_joint_angles: the package's segment-angle convention, absolute segment
            rotations (..., J) -> joint angles (..., J) rad; None when it has none.
        build: the package's own record of how the model was built (the paper arm's
            :class:`~limbsim.models.paper_arm.model.ArmBuild`); the core does not read it.
    """

    source: str
    load_options: Mapping[str, Any]
    description: str
    muscle_parameters: Any
    curves: str
    bounds: str
    balanced: tuple[str, ...]
    load_sites: tuple[str, ...]
    segment_to_joint_angles: Callable[[Any], np.ndarray] | None = None
    build: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "load_options", types.MappingProxyType(dict(self.load_options)))
        object.__setattr__(self, "balanced", tuple(self.balanced))
        object.__setattr__(self, "load_sites", tuple(self.load_sites))

    def replaced(self, **changes: Any) -> ModelPackage:
        """A copy with ``changes`` (e.g. perturbed ``muscle_parameters`` for a Monte Carlo sample)."""
        return dataclasses.replace(self, **changes)
