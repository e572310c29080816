"""What a map's cells depend on (:class:`MapSettings`) and what happened in a cell (:class:`CellStatus`).

A map (:mod:`limbsim.studies.maps.study`) is one of :data:`MAP_KINDS` on one model: the paper's arm
(``model == ""``; its ``variant`` and ``centre_of_mass``) or any other model limbsim loads by
a name or an MJCF path (``model``), whose grid plane and moved coordinates the settings
state (``plane_axis``, ``plane_offset_m``, ``coordinates``, ``posture``), with the
:func:`~limbsim.model.reference.model_fingerprint` of that model (``model_sha256``), which every
worker checks the model it loads against (:func:`load_map_model`). The settings are hashable
(the key of each worker's cache) and their :meth:`MapSettings.key` is recorded in every part
file and in the map's ``settings`` attribute; a field at its default is left out of the key,
so that the key of a paper-arm map is the one earlier versions wrote (and a resume against an
edited MJCF of another model is refused: its digest is in the key).
"""

from __future__ import annotations

import dataclasses
import enum
import json
from dataclasses import dataclass
from typing import Any

from limbsim.model.loading import load_model
from limbsim.model.reference import ModelReference

__all__ = ["MAP_KINDS", "SCHEMA_VERSION", "CellStatus", "MapSettings", "load_map_model",
           "settings_of"]

SCHEMA_VERSION = 1
"""Bumped when the part files' columns change; a folder of another version is not resumed."""

MAP_KINDS = ("strength", "effort", "endurance", "capability", "joint-load")
"""Every kind of map (the ``kind`` of :class:`MapSettings`, ``limbsim map KIND``)."""

LOADED_KINDS = ("effort", "endurance", "joint-load")
"""The kinds that hold a load ``load_N`` along ``direction`` in every cell."""


class CellStatus(enum.IntEnum):
    """What happened in a cell (the ``status`` variable; CF ``flag_values``)."""

    OK = 0
    UNREACHABLE = 1  # no candidate posture reaches the cell within the joint ranges
    CANNOT_HOLD = 2  # strength: no load along the direction; effort: not the load, at any candidate
    SOLVER_FAILED = 3  # effort: the force sharing failed on a load that can be held


# the fields added for maps of other models, and the kinds beside strength and effort; at these
# defaults they are left out of the key (a paper-arm map's key is unchanged)
_NEW_FIELD_DEFAULTS = {"model": "", "coordinates": (), "posture": (), "plane_axis": (),
                       "plane_offset_m": None, "model_sha256": ""}


@dataclass(frozen=True)
class MapSettings:
    """Everything a map's cells depend on (hashable: the key of the per-process cache).

    Attributes:
        kind: one of :data:`MAP_KINDS`.
        site: the end site the grid places (default ``hand_end``; another model: its default
            load site, e.g. myoArm's ``mc3_head_r``).
        direction: (3,) unit vector of the load, world frame (default straight down).
        load_N: effort, endurance, joint-load: the load's magnitude, N (otherwise 0).
        wrist_rad: the paper arm: the preferred wrist angles tried in every cell, rad.
        objective, bounds, balanced: of the force sharing (see :class:`limbsim.PostureSolver`).
        variant, centre_of_mass: of the paper arm (see :func:`limbsim.load_model`).
        model: "" for the paper's arm; else the source another model loads from (a registered
            name such as ``"myoarm"``, or an MJCF path).
        coordinates: another model: the coordinates the inverse kinematics moves.
        posture: another model: ``((coordinate, value), ...)`` of the coordinates held
            (rad or m); the others not moved stay at the model's default.
        plane_axis: another model: (3,) world unit vector of the grid's horizontal axis (its
            ``x``); the grid's ``z`` is world Z.
        plane_offset_m: another model: the grid plane's position along its normal
            ``plane_axis x Z``, m.
        model_sha256: another model: :func:`~limbsim.model.reference.model_fingerprint` of
            the model ``model`` loaded when the map was set up ("" in a map of an earlier
            version, which has none).
    """

    kind: str
    site: str = "hand_end"
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    load_N: float = 0.0
    wrist_rad: tuple[float, ...] = (0.0,)
    objective: str = "sum_cubed_stress"
    bounds: str = "paper"
    balanced: tuple[str, ...] = ("elbow", "wrist")
    variant: str = "anatomical"
    centre_of_mass: str = "midpoint"
    model: str = ""
    coordinates: tuple[str, ...] = ()
    posture: tuple[tuple[str, float], ...] = ()
    plane_axis: tuple[float, ...] = ()
    plane_offset_m: float | None = None
    model_sha256: str = ""

    @property
    def paper_arm(self) -> bool:
        """True for a map of the paper's arm (closed-form IK, several candidates per cell)."""
        return self.model == ""

    def key(self) -> str:
        """A stable text of the settings (recorded in every part file)."""
        d = dataclasses.asdict(self)
        for name, default in _NEW_FIELD_DEFAULTS.items():
            if d[name] == default or (isinstance(default, tuple) and tuple(d[name]) == default):
                del d[name]
        d["schema"] = SCHEMA_VERSION
        return json.dumps(d, sort_keys=True)


def settings_of(ds) -> MapSettings:
    """The :class:`MapSettings` a map was made with (from its ``settings`` attribute)."""
    d = json.loads(ds.attrs["settings"])
    d.pop("schema", None)
    if "posture" in d:
        d["posture"] = tuple((str(k), float(v)) for k, v in d["posture"])
    return MapSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def load_map_model(settings: MapSettings, **options: Any) -> Any:
    """The model of a map of another model than the paper arm: ``settings.model`` loaded (with
    ``options``, e.g. ``balanced=``) and checked against ``settings.model_sha256``
    (:class:`~limbsim.model.reference.ModelReference`; unchecked for a map of an earlier version).

    Raises:
        ValueError: the source now loads as another model (its MJCF file changed, or another
            MuJoCo), naming it and what to do.
    """
    if not settings.model_sha256:
        return load_model(settings.model, **options)
    reference = ModelReference(settings.model, tuple(sorted(options.items())),
                               settings.model_sha256)
    return reference.load("The map was made of the model as it was then: restore its file, or "
                          "make the map again (resume=False, --no-resume).")
