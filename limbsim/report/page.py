"""The page every report shares: one HTML file with its data as JSON and its own script.

The data sit in ``<script type="application/json" id="limbsim-data">``: numbers as JSON
numbers (Python's ``repr`` of a float, which reads back as the same double), NaN and infinity
as ``null``; every ``<`` is written ``\\u003c`` so that no text of the data can close the
element. Text from a file (labels, notes) reaches the page as escaped HTML or through
``textContent``, never as markup. The script (:mod:`limbsim.report.script`) draws the plots as
inline SVG; nothing is fetched.
"""

from __future__ import annotations

import html
import json
import math
from typing import Any

import numpy as np

from limbsim.report.script import SCRIPT, STYLE

__all__ = ["ReportInputError", "html_table", "json_ready", "page", "script_json"]


class ReportInputError(ValueError):
    """A dataset or file that is not a limbsim task or map (the message says what is missing)."""


def json_ready(value: Any) -> Any:
    """``value`` with arrays as nested lists and non-finite floats as None (JSON has no NaN)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fiu":
            a = np.asarray(value, dtype=float)
            out = a.astype(object)
            out[~np.isfinite(a)] = None
            return out.tolist()
        return [json_ready(v) for v in value.tolist()]
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (bytes, np.bytes_)):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.str_):
        return str(value)
    return value


def script_json(data: Any) -> str:
    """``data`` as JSON safe inside a ``<script>`` element."""
    text = json.dumps(json_ready(data), allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c")


def page(title: str, body: str, data: Any) -> str:
    """The whole HTML page: ``body`` (trusted markup built by this package) and the data."""
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        "<link rel=\"icon\" href=\"data:,\">\n"
        f"<title>{html.escape(title)}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n"
        f"{body}\n<div id=\"tooltip\" role=\"status\" hidden></div>\n"
        f"<script type=\"application/json\" id=\"limbsim-data\">{script_json(data)}</script>\n"
        f"<script>\n{SCRIPT}</script>\n</body>\n</html>\n")


def html_table(columns: list[str], rows: list[list[Any]], *, table_id: str) -> str:
    """A plain HTML table, every cell escaped; numbers to 6 significant digits with the exact
    value in ``data-value``."""
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = []
    for row in rows:
        cells = []
        for v in row:
            v = json_ready(v)
            if isinstance(v, float):
                cells.append(f"<td class=\"num\" data-value=\"{v!r}\">{v:.6g}</td>")
            elif v is None:
                cells.append("<td class=\"num\" data-value=\"null\">–</td>")
            else:
                cells.append(f"<td>{html.escape(str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (f"<table id=\"{table_id}\"><thead><tr>{head}</tr></thead><tbody>"
            + "".join(body) + "</tbody></table>")
