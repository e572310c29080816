"""A report file: the page of a task or a map dataset (or its netCDF), written whole.

Which page a dataset gets is decided here from its ``title`` attribute; the pages themselves
are :mod:`limbsim.report.task_page` and :mod:`limbsim.report.map_page`, both built on
:mod:`limbsim.report.page`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from limbsim.output.files import refuse_link, replace_whole
from limbsim.report.map_page import map_report_html
from limbsim.report.page import ReportInputError
from limbsim.report.task_page import task_report_html

__all__ = ["read_dataset", "report_html", "write_report"]


def report_html(source: Any) -> str:
    """The report of a task or a map: an ``xarray.Dataset`` (``TaskResult.to_dataset()``, a map
    of :mod:`limbsim.studies.maps.study`), or the path of a netCDF file holding one.

    Raises:
        ReportInputError: a dataset that is neither (its ``title`` attribute says which).
    """
    ds = read_dataset(source) if isinstance(source, (str, os.PathLike)) else source
    title = str(ds.attrs.get("title", ""))
    if title == "limbsim task":
        return task_report_html(ds)
    if title.startswith("limbsim ") and title.endswith(" map"):
        return map_report_html(ds)
    raise ReportInputError(
        f"The dataset's title is {title!r}; a report is made of a task ('limbsim task', from "
        f"limbsim task --out FILE.nc) or a map ('limbsim strength map', 'limbsim effort map', "
        f"from limbsim map).")


def read_dataset(path: str | os.PathLike):
    """A netCDF file read into memory (SciPy's netCDF3 reader, as the maps are written)."""
    import xarray as xr  # noqa: PLC0415

    path = Path(path)
    if not path.is_file():
        raise ReportInputError(f"{str(path)!r} is not a file; give a netCDF written by "
                               f"limbsim task --out or limbsim map.")
    try:
        with xr.open_dataset(path, engine="scipy") as ds:
            return ds.load()
    except (ValueError, TypeError, OSError) as e:
        raise ReportInputError(f"{str(path)!r} cannot be read as netCDF ({e}); give a file "
                               f"written by limbsim task --out or limbsim map.") from None


def write_report(text: str, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Write the page to ``path``, whole or not at all; an existing file only if ``overwrite``.

    Raises:
        FileExistsError: ``path`` exists and ``overwrite`` is False.
        ValueError: ``path`` is a link or a directory (:mod:`limbsim.output.files`).
    """
    path = Path(path)
    refuse_link(path, "the report")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{str(path)!r} exists; limbsim does not overwrite it unless asked "
                              f"(--overwrite, overwrite=True), or choose another path.")
    if path.is_dir():
        raise ValueError(f"{str(path)!r} is a directory; give the report's file name.")
    replace_whole(path, text.encode("utf-8"), "the report")
    return path
