"""A map's cells as one labelled :class:`xarray.Dataset`, merged chunk by chunk; netCDF in and out.

Every variable is over (``z``, ``x``) with ``units`` and ``long_name`` in its attrs, the
per-muscle ones over (``z``, ``x``, ``muscle``); ``status`` and ``limiting_joint`` carry CF
``flag_values``/``flag_meanings``. Per-joint variables are one each, named by a prefix and the
joint (``limit_share_elbow``, ``mvc_fraction_elbow_flexion_r``, ...; a connection of several
joints joins them with ``__``, e.g. ``joint_force_N_deviation_r__flexion_r``). A map of another
model than the paper's arm records the posture of each cell as one variable per moved
coordinate, ``<coordinate>_rad`` (``_m`` for a slide), and states its grid frame in the
attributes (``plane_axis``, ``plane_normal``, ``plane_offset_m``, ``moved_coordinates``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from limbsim.studies.maps import parts as map_parts
from limbsim.studies.maps.settings import CellStatus, MapSettings
from limbsim.output.part_checksums import DamagedPart
import limbsim

__all__ = ["FORCE", "ACTIVATION", "MapIncompleteError", "Merger", "PRIMARY_VARIABLE", "dataset",
           "read_map", "write_map"]

FORCE = "force_N/"  # per-muscle columns of the part files, one variable in the Dataset
ACTIVATION = "activation/"

PRIMARY_VARIABLE = {"strength": "strength_N", "effort": "max_activation",
                    "endurance": "endurance_time_s", "capability": "isotropic_force_N",
                    "joint-load": "max_joint_force_N"}
"""The variable a map of each kind is drawn by (first after ``status`` in the Dataset)."""

_OBJECTIVE_UNITS = {"sum_squared_force": "N2", "sum_cubed_stress": "Pa3",
                    "sum_squared_normalized_force": "1", "sum_activation_power": "1",
                    "min_max_normalized_force": "1"}


class MapIncompleteError(RuntimeError):
    """Some chunks failed (an executor or worker that died); the finished ones are kept."""

    __module__ = "limbsim.studies.maps.study"  # its public name (limbsim.studies.maps.study re-exports it), in tracebacks


class Merger:
    """The map's flat (n,) arrays (per-muscle columns as (n, K)), filled chunk by chunk, so
    that only one chunk is held besides the result."""

    def __init__(self, n: int, muscles: Sequence[str]) -> None:
        self.n = n
        self.arrays: dict[str, np.ndarray] = {}
        self.muscles = tuple(muscles)
        self._column = {m: i for i, m in enumerate(self.muscles)}
        self.filled = np.zeros(n, dtype=bool)

    def add(self, part: dict[str, np.ndarray]) -> None:
        cells = np.asarray(part["cell"])
        for name, value in part.items():
            if name == "cell":
                continue
            value = np.asarray(value)
            prefix = next((p for p in (FORCE, ACTIVATION) if name.startswith(p)), None)
            if prefix is not None:
                key, column = prefix, self._column[name[len(prefix):]]
            else:
                key, column = name, None
            if key not in self.arrays:
                fill = np.nan if np.issubdtype(value.dtype, np.floating) else -1
                shape = (self.n,) if column is None else (self.n, len(self.muscles))
                self.arrays[key] = np.full(shape, fill, dtype=value.dtype)
            if column is None:
                self.arrays[key][cells] = value
            else:
                self.arrays[key][cells, column] = value
        self.filled[cells] = True

    def add_parts(self, part_dir: Path, settings: MapSettings, starts: Sequence[int]) -> None:
        for k, first in enumerate(starts):  # one file in memory at a time
            stop = starts[k + 1] if k + 1 < len(starts) else self.n
            try:
                self.add(map_parts.read_part(part_dir, settings, k, first, stop))
            except (DamagedPart, FileNotFoundError) as e:
                why = str(e) if isinstance(e, DamagedPart) else f"{map_parts.part_name(k)} is missing"
                raise MapIncompleteError(
                    f"in {str(part_dir)!r}: {why}, after this run had written or checked it "
                    f"(another program changed the folder?); run the same call again to "
                    f"compute it anew.") from None

    def result(self, n_chunks: int) -> dict[str, np.ndarray]:
        if not self.filled.all():
            raise MapIncompleteError(f"{int((~self.filled).sum())} of {self.n} cells have no "
                                     f"result ({n_chunks} chunks expected); run the same call "
                                     f"again.")
        return {key: (value, self.muscles) if key in (FORCE, ACTIVATION) else value
                for key, value in self.arrays.items()}


_VARIABLES = {
    "status": ("", "what happened in the cell (see flag_meanings)"),
    "miss_m": ("m", "distance by which the site misses the cell outside the reach annulus "
                    "(0 inside it)"),
    "n_postures": ("1", "candidate postures that reach the cell within the joint ranges"),
    "shoulder_rad": ("rad", "shoulder angle of the posture used"),
    "elbow_rad": ("rad", "elbow angle of the posture used"),
    "wrist_rad": ("rad", "wrist angle of the posture used"),
    "site_y_m": ("m", "site position, Y (world frame) in the posture used: where the arm puts "
                      "the site for the cell's (x, z)"),
    "branch": ("1", "elbow branch of the posture used (+1 larger elbow angle, -1 its mirror, "
                    "0 none)"),
    "strength_N": ("N", "largest load along the direction that the muscles can hold"),
    "limiting_joint": ("", "balanced joint of the largest share of the limit (see "
                           "flag_meanings; -1 none)"),
    "objective_value": (None, "force-sharing objective at the posture used"),
    "max_activation": ("1", "largest muscle activation (Eq. 13)"),
    "mean_activation": ("1", "mean muscle activation over the strings whose activation is "
                             "defined"),
    "largest_load_N": ("N", "where the load cannot be held: the largest load any candidate "
                            "posture can hold"),
    # endurance
    "endurance_time_s": ("s", "endurance time of the limiting joint: the shortest over the "
                              "balanced joints (Frey-Law and Avin 2010 per joint region)"),
    "max_mvc_fraction": ("1", "largest %MVC over the balanced joints, as a fraction (0.3 = 30 %MVC)"),
    # capability
    "polytope_volume": (None, "force-polytope volume in the subspace the balanced joints resist "
                              "(units N^dimension: see polytope_dimension)"),
    "polytope_dimension": ("1", "dimension of the force subspace the balanced joints resist"),
    "isotropic_force_N": ("N", "isotropic force: the largest force the site can exert in every "
                               "direction (the ball at the origin inside the polytope)"),
    "weakest_force_N": ("N", "largest force the site can exert along its weakest direction"),
    "weakest_direction_x": ("1", "weakest direction (unit, world frame), X"),
    "weakest_direction_y": ("1", "weakest direction (unit, world frame), Y"),
    "weakest_direction_z": ("1", "weakest direction (unit, world frame), Z"),
    # joint load
    "max_joint_force_N": ("N", "largest joint reaction force over the reported connections"),
    "glenohumeral_angle_rad": ("rad", "glenohumeral reaction's angle from the glenoid's normal "
                                      "(limbsim.statics.glenohumeral)"),
    "glenohumeral_inside_cone": ("1", "1 where the glenohumeral reaction lies inside the "
                                      "stability cone, 0 outside, -1 no value"),
}

_PER_JOINT = {
    "limit_share_": ("1", "share of joint {joint!r} in the strength limit (LP multiplier x "
                          "torque per N, normalised to sum 1)"),
    "mvc_fraction_": ("1", "%MVC of joint {joint!r} as a fraction: required torque over the "
                           "largest torque the posture allows about it (others held)"),
    "endurance_time_s_": ("s", "endurance time of joint {joint!r} at its %MVC (NaN outside "
                               "the curve's fit range or at 0 %MVC)"),
    "joint_force_N_": ("N", "magnitude of the joint reaction force at connection {joint!r} "
                            "(limbsim.statics.joint_reactions)"),
}


def dataset(settings: MapSettings, x_axis: np.ndarray, z_axis: np.ndarray,
            values: dict[str, np.ndarray], model_attrs: dict[str, Any],
            axis_names: tuple[str, str] = ("site position, X ventral (world frame)",
                                           "site position, Z cranial (world frame)")):
    """The Dataset of the merged cells; ``model_attrs`` adds the model's own attributes (the
    shoulder, the grid frame), ``axis_names`` the long names of ``x`` and ``z``."""
    import xarray as xr  # noqa: PLC0415

    shape = (len(z_axis), len(x_axis))
    data = {}
    values = dict(values)
    muscles: tuple[str, ...] = ()
    per_muscle = {
        "force_N": (FORCE, "N", "muscle (string) force at the posture used"),
        "activation": (ACTIVATION, "1", "muscle (string) activation (Eq. 13) at the posture "
                                         "used, NaN where undefined"),
    }
    for var, (prefix, units, long) in per_muscle.items():
        if prefix in values:
            table, muscles = values.pop(prefix)
            data[var] = (("z", "x", "muscle"), table.reshape(shape + (len(muscles),)),
                         {"units": units, "long_name": long})
    primary = PRIMARY_VARIABLE.get(settings.kind)
    order = list(values)
    if settings.kind not in ("strength", "effort"):  # the primary variable first after status
        order.sort(key=lambda v: (v != "status", v != primary))  # (a report draws it)
    moved = {f"{c}_{unit}": c for c in settings.coordinates for unit in ("rad", "m")}
    for name in order:
        flat = values[name]
        prefix = next((p for p in _PER_JOINT if name.startswith(p)), None)
        if prefix is not None:
            joint = name[len(prefix):].replace("__", "+")
            units, long = _PER_JOINT[prefix]
            long = long.format(joint=joint)
        elif name in moved:
            units = name.rsplit("_", 1)[1]
            long = f"coordinate {moved[name]!r} of the posture used"
        else:
            units, long = _VARIABLES[name]
        if units is None and name == "polytope_volume":
            units = ""  # N^dimension, per cell
        elif units is None:
            units = _OBJECTIVE_UNITS.get(settings.objective, "1")
        attrs = {"long_name": long}
        if units:
            attrs["units"] = units
        if name == "status":
            attrs["flag_values"] = np.array([s.value for s in CellStatus], dtype=np.int8)
            attrs["flag_meanings"] = " ".join(s.name.lower() for s in CellStatus)
        if name == "limiting_joint":
            attrs["flag_values"] = np.arange(len(settings.balanced), dtype=np.int8)
            attrs["flag_meanings"] = " ".join(settings.balanced)
        data[name] = (("z", "x"), flat.reshape(shape), attrs)
    ds = xr.Dataset(
        data,
        coords={"x": ("x", np.asarray(x_axis, dtype=float),
                      {"units": "m", "long_name": axis_names[0]}),
                "z": ("z", np.asarray(z_axis, dtype=float),
                      {"units": "m", "long_name": axis_names[1]}),
                **({"muscle": ("muscle", np.array(muscles, dtype=object),
                               {"long_name": "muscle string"})} if muscles else {})})
    step = float(x_axis[1] - x_axis[0]) if len(x_axis) > 1 else float("nan")
    ds.attrs.update({
        "title": f"limbsim {settings.kind} map",
        "kind": settings.kind, "site": settings.site,
        "direction": np.array(settings.direction), "load_N": settings.load_N,
        "objective": settings.objective,
        "bounds": settings.bounds, "balanced_joints": " ".join(settings.balanced),
        "step_m": step, "limbsim_version": limbsim.__version__,
        "primary_variable": primary or "",
        **model_attrs,
        "settings": settings.key(),
    })
    return ds


def write_map(ds, path: str | os.PathLike) -> Path:
    """Write the map as netCDF (SciPy's netCDF3 writer), to a temporary name then renamed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        ds.to_netcdf(tmp, engine="scipy")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def read_map(path: str | os.PathLike):
    """A map written by :func:`write_map`, loaded into memory."""
    import xarray as xr  # noqa: PLC0415

    with xr.open_dataset(path, engine="scipy") as ds:
        return ds.load()

