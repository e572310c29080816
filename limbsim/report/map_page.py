"""The report of a map (:mod:`limbsim.studies.maps.study`): a heat map whose cells show their numbers on hover.

Every variable over the map's two dimensions (``z``, ``x``) is shown in a cell's tooltip, each
variable over one more (``muscle``: forces, activations) as a table; the heat map shows the
map's own quantity (``strength_N``, or ``max_activation`` for an effort map) unless another is
asked. Flag variables (``status``, ``limiting_joint``) show their meaning beside their value.
Whatever the map holds (an endurance, a posture) is shown: the page knows no variable by name
except the default one.
"""

from __future__ import annotations

import html
from typing import Any

import numpy as np

from limbsim.report.page import ReportInputError, page

__all__ = ["DEFAULT_VARIABLE", "map_data", "map_report_html"]

DEFAULT_VARIABLE = {"strength": "strength_N", "effort": "max_activation"}


def _flags(da) -> dict[str, str] | None:
    values, meanings = da.attrs.get("flag_values"), da.attrs.get("flag_meanings")
    if values is None or meanings is None:
        return None
    return {str(int(v)): m for v, m in zip(np.atleast_1d(values), str(meanings).split())}


def _setting(value: Any) -> str:
    """A map's setting as the page shows it: numbers to six significant digits (a step the grid's
    coordinates give carries their round-off), vectors as ``(x, y, z)``."""
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, (list, tuple, np.ndarray)) and np.size(value) and all(
            isinstance(v, (int, float, np.integer, np.floating)) for v in np.ravel(value)):
        return "(" + ", ".join(f"{float(v):.6g}" for v in np.ravel(value)) + ")"
    return str(value)


def map_data(ds, variable: str | None = None) -> dict[str, Any]:
    """The page's JSON of a map dataset (the numbers exactly the dataset's).

    Raises:
        ReportInputError: no ``x``/``z`` coordinates, or an unknown ``variable``.
    """
    for dim in ("x", "z"):
        if dim not in ds.coords:
            raise ReportInputError(f"The map has no {dim!r} coordinate; give a map written by "
                                   f"limbsim map (its coordinates are x and z).")
    grids, vectors = [], []
    for name, da in ds.data_vars.items():
        if set(da.dims) == {"z", "x"}:
            grids.append({"name": name, "units": str(da.attrs.get("units", "")),
                          "long_name": str(da.attrs.get("long_name", "")),
                          "values": np.asarray(da.transpose("z", "x").values, dtype=float),
                          "flags": _flags(da)})
        elif len(da.dims) == 3 and {"z", "x"} <= set(da.dims):
            (dim,) = [d for d in da.dims if d not in ("z", "x")]
            vectors.append({"name": name, "dim": dim, "units": str(da.attrs.get("units", "")),
                            "long_name": str(da.attrs.get("long_name", "")),
                            "labels": [str(v) for v in ds[dim].values],
                            "values": np.asarray(da.transpose("z", "x", dim).values, dtype=float)})
    if vectors:  # one table: the variables of the first extra dimension
        vectors = [v for v in vectors if v["dim"] == vectors[0]["dim"]]
    names = [g["name"] for g in grids]
    kind = str(ds.attrs.get("kind", ""))
    chosen = variable or DEFAULT_VARIABLE.get(kind) or next(
        (g["name"] for g in grids if not g["flags"]), None)
    if chosen not in names:
        raise ReportInputError(f"The map has no variable {chosen!r} over (z, x) to draw; it has "
                               f"{', '.join(names)}.")
    shoulder = ds.attrs.get("shoulder_m")
    shoulder_xz = None
    if shoulder is not None and np.size(shoulder) == 3:
        s = np.asarray(shoulder, dtype=float)
        shoulder_xz = [float(s[0]), float(s[2])]
    return {"kind": "map", "title": str(ds.attrs.get("title", "map")),
            "x": np.asarray(ds["x"].values, dtype=float),
            "z": np.asarray(ds["z"].values, dtype=float), "grids": grids, "vectors": vectors,
            "shown": names.index(chosen), "shoulder": shoulder_xz}


def map_report_html(ds, variable: str | None = None) -> str:
    """One self-contained HTML page of a map dataset (see the module docstring)."""
    data = map_data(ds, variable)
    grid = data["grids"][data["shown"]]
    settings = [f"{k}: {_setting(ds.attrs[k])}" for k in (
        "model", "kind", "site", "direction", "load_N", "objective", "bounds", "balanced_joints",
        "variant", "step_m") if k in ds.attrs]
    status = ds.get("status")
    counts = ""
    flags = _flags(status) if status is not None else None
    if flags:
        values, n = np.unique(np.asarray(status.values).ravel(), return_counts=True)
        counts = "; ".join(f"{flags.get(str(int(v)), v)} {c}" for v, c in zip(values, n))
    body = (
        f"<h1>{html.escape(data['title'])}</h1>\n"
        f"<p class=\"meta\">{html.escape('; '.join(settings))}</p>\n"
        f"<h2>{html.escape(grid['name'])} ({html.escape(grid['units'])}): "
        f"{html.escape(grid['long_name'])}</h2>\n"
        f"<p class=\"meta\">Hover a cell for its numbers (exactly the netCDF's). Grey: no value "
        f"(unreachable, cannot hold). Cells: {html.escape(counts)}.</p>\n"
        "<div id=\"map-plot\"></div>")
    return page(data["title"], body, data)
