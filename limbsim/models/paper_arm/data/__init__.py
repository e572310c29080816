"""Muscle, geometry and validation tables of limbsim (package data).

Each table is a CSV file whose first line, a ``#`` comment, names its source.
"""

from __future__ import annotations

import csv
from importlib import resources

__all__ = ["read_table"]


def read_table(name: str) -> list[dict[str, str]]:
    """Rows of the package table ``name`` (e.g. ``"muscles.csv"``), comment lines skipped."""
    text = resources.files(__name__).joinpath(name).read_text(encoding="utf-8")
    return list(csv.DictReader(ln for ln in text.splitlines() if ln and not ln.startswith("#")))
