"""The postures of a batch: an (N, 3) array or a DataFrame / CSV file with named angle columns.

Angles are in the units of their column names (``shoulder_deg``, ``arm_rad``, ...) and come out
in rad; the optional columns (``posture_id``, ``load_N``, ``load_site``, ``load_dir_*``) are
checked cell by cell, so that a bad cell is that posture's ``INVALID_INPUT`` and not the file's
failure. See :mod:`limbsim.studies.batch.study` for the column sets.
"""

from __future__ import annotations

import csv
import dataclasses
import enum
import io
import math
import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from limbsim.studies.batch.layout import LOAD_DIR_COLUMNS, _fmt, _one_line
from limbsim.names import enum_option


class AngleConvention(enum.Enum):
    """What the three angles of an array of postures are (the model's own conventions: the paper
    arm's are described in :mod:`limbsim.models.paper_arm.model`)."""

    JOINT = "joint"  # (shoulder, elbow, wrist), each relative to its parent segment
    SEGMENT = "segment"  # (arm, forearm, hand), absolute rotations (the paper's Table 2)

    @classmethod
    def parse(cls, value: AngleConvention | str) -> AngleConvention:
        return enum_option(cls, value, "angle convention")


# Input angle column sets: (convention, unit) -> the three column names.
ANGLE_COLUMN_SETS: dict[tuple[AngleConvention, str], tuple[str, str, str]] = {
    (AngleConvention.JOINT, "rad"): ("shoulder_rad", "elbow_rad", "wrist_rad"),
    (AngleConvention.JOINT, "deg"): ("shoulder_deg", "elbow_deg", "wrist_deg"),
    (AngleConvention.SEGMENT, "rad"): ("arm_rad", "forearm_rad", "hand_rad"),
    (AngleConvention.SEGMENT, "deg"): ("arm_deg", "forearm_deg", "hand_deg"),
}
OPTIONAL_INPUT_COLUMNS = ("posture_id", "load_N", "load_site", *LOAD_DIR_COLUMNS)
_TEXT_INPUT_COLUMNS = ("load_site",)


def _describe_column_sets() -> str:
    return "; ".join(", ".join(names) for names in ANGLE_COLUMN_SETS.values())


# --------------------------------------------------------------------------- input postures


@dataclass(frozen=True, eq=False)
class _Postures:
    """Validated postures, N rows; per-row load fields are None when not given."""

    posture_id: np.ndarray  # (N,) int64
    angles_rad: np.ndarray  # (N, 3) joint angles, rad (NaN where a cell was not a number)
    errors: tuple[str | None, ...]  # (N,) why a row cannot be solved, found while reading it
    load_N: np.ndarray | None  # (N,) N
    load_site: tuple[str, ...] | None  # (N,)
    load_dir: np.ndarray | None  # (N, 3), unit vectors where valid
    segment: bool = False  # angles_rad holds segment angles still: see joint_angles()

    def __len__(self) -> int:
        return len(self.posture_id)

    def joint_angles(self, model: Any) -> _Postures:
        """These postures in joint angles: segment angles are converted by the model's own
        convention (its ``segment_to_joint_angles``, which the paper's arm has; see
        :class:`limbsim.model.model.Model`).

        Raises:
            ValueError: segment angles, and a model without a segment-angle convention.
        """
        if not self.segment:
            return self
        convert = getattr(model, "segment_to_joint_angles", None)
        if convert is None:
            raise ValueError(f"The postures are segment angles, and the model "
                             f"({type(model).__name__}) has no segment-angle convention; give "
                             f"its joint angles instead.")
        return dataclasses.replace(self, angles_rad=np.asarray(convert(self.angles_rad),
                                                               dtype=float), segment=False)


class IgnoredColumnsWarning(UserWarning):
    """Columns of a postures table or file that the batch does not read (they are left out)."""


_KNOWN_INPUT_COLUMNS = tuple(dict.fromkeys(
    [n for names in ANGLE_COLUMN_SETS.values() for n in names] + list(OPTIONAL_INPUT_COLUMNS)))


def _canonical_columns(columns: Sequence[str]) -> list[str]:
    """Column names as the batch reads them: a known name in any case (``Elbow_Deg``) becomes
    its lower-case form; other names are kept as they are (and later ignored)."""
    known = {c.lower(): c for c in _KNOWN_INPUT_COLUMNS}
    return [known.get(str(c).strip().lower(), str(c).strip()) for c in columns]


def _angle_column_set(columns: Sequence[str], where: str
                      ) -> tuple[AngleConvention, str, tuple[str, str, str], list[str]]:
    """The one angle column set among ``columns`` (canonical names, see
    :func:`_canonical_columns`) and the columns that will be ignored; ValueError naming what
    was found."""
    present = [(key, names) for key, names in ANGLE_COLUMN_SETS.items()
               if any(n in columns for n in names)]
    found = ", ".join(columns) if columns else "none"
    duplicated = sorted({c for c in columns
                         if c in _KNOWN_INPUT_COLUMNS and list(columns).count(c) > 1})
    if duplicated:
        raise ValueError(f"{where} repeats column(s) {', '.join(duplicated)} (names are matched "
                         f"without regard to case); each column may appear once.")
    if not present:
        raise ValueError(f"{where} has no angle columns; expected one set of: "
                         f"{_describe_column_sets()}; found columns: {found}.")
    if len(present) > 1:
        raise ValueError(f"{where} mixes angle column sets "
                         f"{' and '.join('(' + ', '.join(n) + ')' for _, n in present)}; give "
                         f"exactly one set; found columns: {found}.")
    (convention, unit), names = present[0]
    missing = [n for n in names if n not in columns]
    if missing:
        raise ValueError(f"{where} lacks column(s) {', '.join(missing)}: the set "
                         f"{', '.join(names)} needs all three; found columns: {found}.")
    present_dir = [c for c in LOAD_DIR_COLUMNS if c in columns]
    if present_dir and len(present_dir) != len(LOAD_DIR_COLUMNS):
        raise ValueError(f"{where} has {', '.join(present_dir)} but not all of "
                         f"{', '.join(LOAD_DIR_COLUMNS)}; give the three components or none.")
    ignored = [c for c in columns if c not in names and c not in OPTIONAL_INPUT_COLUMNS]
    return convention, unit, names, ignored


def _note_ignored(ignored: Sequence[str], where: str, names: Sequence[str],
                  stacklevel: int) -> None:
    """Warn that ``ignored`` columns are left out; ``stacklevel`` points at the user's call."""
    if ignored:
        warnings.warn(IgnoredColumnsWarning(
            f"{where}: ignoring column(s) {', '.join(c or '(unnamed)' for c in ignored)}; "
            f"the batch reads "
            f"{', '.join(names)} and optionally {', '.join(OPTIONAL_INPUT_COLUMNS)} (names in any "
            f"case)."), stacklevel=stacklevel + 1)


_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1
_NUMBER = re.compile(r"[+-]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)",
                     re.IGNORECASE | re.ASCII)
"""A number in a postures file: decimal digits with an optional point and exponent, or nan/inf.
Python's ``float`` and ``Decimal`` also take ``1_0`` (as 10), non-ASCII digits and inner
whitespace; a cell must be written as a spreadsheet writes it."""


def _strict_number(text: str, where: str) -> float:
    """A cell of a postures file as a float, read strictly (see :data:`_NUMBER`)."""
    cell = text.strip()
    if _NUMBER.fullmatch(cell) is None:
        hint = (" (underscores are not digit separators here: write 10, not 1_0)" if "_" in cell
                else "")
        raise ValueError(f"{where}: {cell!r} is not a number{hint}.")
    return float(cell)
_FLOAT_EXACT_INT = 2**53  # every integer up to this magnitude is exactly one float64


def _posture_id(value: Any, where: str) -> int:
    """One posture id, exactly: an integer (or integral text, e.g. ``"7"``, ``"7.0"``) in the
    int64 range; ValueError naming the value otherwise.

    Text is parsed as a decimal (not through a float), so ``9007199254740993`` stays itself; a
    float id above 2**53 is refused because neighbouring integers share that float."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{where}: {value!r} is not an integer.")
    if isinstance(value, (int, np.integer)):
        number = int(value)
    elif isinstance(value, (float, np.floating)):
        f = float(value)
        if not (math.isfinite(f) and f == int(f)):
            raise ValueError(f"{where}: {value!r} is not an integer.")
        if abs(f) > _FLOAT_EXACT_INT:
            raise ValueError(
                f"{where}: {value!r} is a float above 2**53, which cannot tell "
                f"neighbouring integers apart; give posture ids as integers (int64) or text.")
        number = int(f)
    else:
        text = str(value).strip()
        if _NUMBER.fullmatch(text) is None:  # Decimal takes '1_0' as 10
            raise ValueError(f"{where}: {text!r} is not an integer"
                             f"{' (write it without underscores)' if '_' in text else ''}.")
        try:
            d = Decimal(text)
        except InvalidOperation:
            raise ValueError(f"{where}: {text!r} is not an integer.") from None
        if not d.is_finite() or d != d.to_integral_value():
            raise ValueError(f"{where}: {text!r} is not an integer.")
        if d.adjusted() > 30:  # far outside int64; do not build a huge integer
            raise ValueError(f"{where}: {text!r} is outside the int64 range "
                             f"[{_INT64_MIN}, {_INT64_MAX}]; use smaller ids.")
        number = int(d)
    if not _INT64_MIN <= number <= _INT64_MAX:
        raise ValueError(f"{where}: {value!r} is outside the int64 range "
                         f"[{_INT64_MIN}, {_INT64_MAX}]; use smaller ids.")
    return number


def _numeric_column(values: pd.Series, column: str, errors: list[str | None]) -> np.ndarray:
    """Float values of a column; non-numeric cells become NaN with a per-row error."""
    if pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values):
        return values.to_numpy(dtype=float, na_value=np.nan)
    out = np.empty(len(values))
    for i, v in enumerate(values.tolist()):
        try:
            if isinstance(v, bool):
                raise TypeError
            out[i] = _strict_number(v, f"Column {column}") if isinstance(v, str) else float(v)
        except (TypeError, ValueError) as e:
            out[i] = math.nan
            if errors[i] is None:
                errors[i] = (str(e) if isinstance(e, ValueError) and isinstance(v, str)
                             else f"Column {column}: {v!r} is not a number.")
    return out


def _unit_direction(d: np.ndarray) -> np.ndarray | None:
    norm = float(np.linalg.norm(d))
    return d / norm if math.isfinite(norm) and norm > 0 else None


def _postures_from_frame(frame: pd.DataFrame, convention: AngleConvention | None) -> _Postures:
    columns = _canonical_columns(frame.columns)
    if len(frame) == 0:
        raise ValueError(f"The postures DataFrame has no rows (columns: "
                         f"{', '.join(columns) or 'none'}); give at least one posture.")
    conv, unit, names, ignored = _angle_column_set(columns, "The postures DataFrame")
    _note_ignored(ignored, "The postures DataFrame", names, stacklevel=4)  # via solve_batch
    frame = frame.set_axis(columns, axis=1)
    if convention is not None and convention is not conv:
        raise ValueError(f"angle_convention={convention.value!r} contradicts the columns "
                         f"{', '.join(names)}, which hold {conv.value} angles; leave "
                         f"angle_convention unset for a DataFrame.")
    frame = frame.set_axis(columns, axis=1)
    n = len(frame)
    errors: list[str | None] = [None] * n
    angles = np.column_stack([_numeric_column(frame[c], c, errors) for c in names])
    if unit == "deg":
        angles = np.radians(angles)
    return _finish_postures(frame, columns, angles, errors,
                            segment=conv is AngleConvention.SEGMENT)


def _finish_postures(frame: pd.DataFrame, columns: Sequence[str], angles: np.ndarray,
                     errors: list[str | None], segment: bool = False) -> _Postures:
    """The postures with their ids and per-row load fields read from ``frame`` (``segment``:
    ``angles`` are segment angles, converted later by the model, :meth:`_Postures.joint_angles`)."""
    n = len(frame)
    if "posture_id" in columns:
        ids = np.array([_posture_id(v, f"The postures DataFrame, row {i}, column posture_id")
                        for i, v in enumerate(frame["posture_id"].tolist())], dtype=np.int64)
    else:
        ids = np.arange(n, dtype=np.int64)

    load = _numeric_column(frame["load_N"], "load_N", errors) if "load_N" in columns else None
    site = None
    if "load_site" in columns:
        site = tuple("" if (isinstance(s, float) and math.isnan(s)) or s is None
                     else _one_line(str(s)) for s in frame["load_site"].tolist())
    direction = None
    if LOAD_DIR_COLUMNS[0] in columns:
        raw_dir = np.column_stack([_numeric_column(frame[c], c, errors)
                                   for c in LOAD_DIR_COLUMNS])
        direction = raw_dir.copy()
        for i, d in enumerate(raw_dir):
            unit_d = _unit_direction(d)
            if unit_d is None:
                if errors[i] is None:
                    errors[i] = (f"Load direction {d.tolist()} is not a finite non-zero vector; "
                                 f"give load_dir_x/y/z in the world frame (0, 0, -1 = down).")
            else:
                direction[i] = unit_d

    keys = pd.Series(list(zip(ids.tolist(), [""] * n if load is None
                              else [_fmt(v) for v in load])))
    repeated = keys[keys.duplicated()]
    if len(repeated):
        what = "posture_id" if load is None else "(posture_id, load_N) pair"
        shown = ", ".join(str(k[0]) if load is None else f"({k[0]}, {k[1] or 'nan'})"
                          for k in repeated.unique()[:10])
        raise ValueError(f"Each {what} must be unique (it labels the case); repeated: {shown}"
                         f"{' ...' if repeated.nunique() > 10 else ''}. Number the rows uniquely "
                         f"or drop the posture_id column.")
    return _Postures(posture_id=ids, angles_rad=angles, errors=tuple(errors), load_N=load,
                     load_site=site, load_dir=direction, segment=segment)


def _postures_from_array(postures: Any, convention: AngleConvention | None) -> _Postures:
    conv = convention or AngleConvention.JOINT
    names = ANGLE_COLUMN_SETS[(conv, "rad")]
    try:
        a = np.array(postures, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"postures must be an (N, 3) array of {conv.value} angles in rad "
                         f"({', '.join(names)}) or a DataFrame; got a {type(postures).__name__} "
                         f"that is not numeric.") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"postures must have shape (N, 3), {conv.value} angles "
                         f"({', '.join(names)}) in rad; got shape {a.shape}. For one posture "
                         f"write [[a, b, c]].")
    if a.shape[0] == 0:
        raise ValueError("postures is empty (shape (0, 3)); give at least one posture.")
    n = a.shape[0]
    return _Postures(posture_id=np.arange(n, dtype=np.int64), angles_rad=a,
                     errors=(None,) * n, load_N=None, load_site=None, load_dir=None,
                     segment=conv is AngleConvention.SEGMENT)


def _read_postures(postures: Any, convention: AngleConvention | None) -> _Postures:
    """The postures as given: segment angles stay segment angles until the model converts them
    (:meth:`_Postures.joint_angles`), so that they are read and checked before it is loaded."""
    if isinstance(postures, pd.DataFrame):
        return _postures_from_frame(postures, convention)
    if isinstance(postures, (str, os.PathLike)):
        raise ValueError(f"postures is a path ({str(postures)!r}); read it first with "
                         f"read_postures_csv(path) and pass the DataFrame.")
    return _postures_from_array(postures, convention)


# --------------------------------------------------------------------- a generic model's postures

COORDINATE_UNITS = {"deg": "hinge, degrees", "rad": "hinge, radians", "m": "slide, metres"}
"""Suffixes of a generic model's posture columns ``<coordinate>_<unit>``."""


def _coordinate_columns(columns: Sequence[str], where: str, model: Any
                        ) -> tuple[list[tuple[str, str, str]], list[str]]:
    """A generic model's posture columns: ``[(column, coordinate, unit)]`` and the ignored
    columns; ValueError for an unknown or coupled coordinate, a unit that does not fit its
    joint (``_deg``/``_rad`` for hinges, ``_m`` for slides) or a coordinate given twice."""
    from limbsim.model.elements import CoordinateKind  # noqa: PLC0415 (one-way import)

    duplicated = sorted({c for c in columns if list(columns).count(c) > 1})
    if duplicated:
        raise ValueError(f"{where} repeats column(s) {', '.join(duplicated)}; each column may "
                         f"appear once.")
    present_dir = [c for c in LOAD_DIR_COLUMNS if c in columns]
    if present_dir and len(present_dir) != len(LOAD_DIR_COLUMNS):
        raise ValueError(f"{where} has {', '.join(present_dir)} but not all of "
                         f"{', '.join(LOAD_DIR_COLUMNS)}; give the three components or none.")
    out: list[tuple[str, str, str]] = []
    ignored: list[str] = []
    seen: dict[str, str] = {}
    for column in columns:
        if column in OPTIONAL_INPUT_COLUMNS:
            continue
        name, _, unit = column.rpartition("_")
        if not name or unit not in COORDINATE_UNITS:
            ignored.append(column)
            continue
        try:
            coordinate = model.coordinate(name)
            if name not in model.coordinate_names:  # a coupled or held joint: names why
                model.checked_value(name, coordinate.default)
        except ValueError as e:
            raise ValueError(f"{where}, column {column}: {e}") from None
        hinge = coordinate.kind is CoordinateKind.HINGE
        if hinge != (unit in ("deg", "rad")):
            want = "_deg or _rad" if hinge else "_m"
            raise ValueError(f"{where}, column {column}: {name!r} is a "
                             f"{'hinge' if hinge else 'slide'} joint; name its column "
                             f"{name}{want}.")
        if name in seen:
            raise ValueError(f"{where} gives coordinate {name!r} twice ({seen[name]} and "
                             f"{column}); give one column per coordinate.")
        seen[name] = column
        out.append((column, name, unit))
    return out, ignored


def _canonical_model_columns(columns: Sequence[str]) -> list[str]:
    """The optional columns in any case become their lower-case names; coordinate columns keep
    the model's spelling (MuJoCo's names are case-sensitive)."""
    known = {c.lower(): c for c in OPTIONAL_INPUT_COLUMNS}
    return [known.get(str(c).strip().lower(), str(c).strip()) for c in columns]


def _note_ignored_model(ignored: Sequence[str], where: str, stacklevel: int) -> None:
    if ignored:
        warnings.warn(IgnoredColumnsWarning(
            f"{where}: ignoring column(s) {', '.join(c or '(unnamed)' for c in ignored)}; with a "
            f"generic model the batch reads <coordinate>_deg, _rad (hinges) or _m (slides) and "
            f"optionally {', '.join(OPTIONAL_INPUT_COLUMNS)}."), stacklevel=stacklevel + 1)


def _model_postures_from_frame(frame: pd.DataFrame, model: Any) -> _Postures:
    """A generic model's postures: one value per independent coordinate (rad or m), the model's
    default where the table names none."""
    columns = _canonical_model_columns(frame.columns)
    where = "The postures DataFrame"
    if len(frame) == 0:
        raise ValueError(f"The postures DataFrame has no rows (columns: "
                         f"{', '.join(columns) or 'none'}); give at least one posture.")
    given, ignored = _coordinate_columns(columns, where, model)
    _note_ignored_model(ignored, where, stacklevel=3)  # via solve_batch
    frame = frame.set_axis(columns, axis=1)
    n = len(frame)
    errors: list[str | None] = [None] * n
    names = model.coordinate_names
    values = np.tile(np.array([c.default for c in model.coordinates], dtype=float), (n, 1))
    for column, name, unit in given:
        v = _numeric_column(frame[column], column, errors)
        values[:, names.index(name)] = np.radians(v) if unit == "deg" else v
    return _finish_postures(frame, columns, values, errors)


_DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab"}


def _header_delimiter(text: str) -> str:
    """The field separator of a postures file, read off its header line: the most frequent of
    comma, semicolon and tab (column names contain none of them); a comma when there is none."""
    header = next((line for line in text.splitlines() if line.strip()), "")
    counts = {d: header.count(d) for d in _DELIMITERS}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] > 0 else ","


def read_postures_csv(path: str | os.PathLike[str], *, model: Any = None) -> pd.DataFrame:
    """Read and check a postures CSV file for :func:`solve_batch`.

    With ``model`` (a loaded :class:`~limbsim.model.model.Model`) the
    posture columns are that model's coordinates instead of the paper arm's angle sets:
    ``<coordinate>_deg`` or ``<coordinate>_rad`` for a hinge, ``<coordinate>_m`` for a slide
    (names as the MJCF spells them; unnamed coordinates at the model's default).

    The file has a header line and one posture per line. Columns: exactly one angle set
    (``shoulder_deg, elbow_deg, wrist_deg``, ``shoulder_rad, ...``, or the segment angles
    ``arm_deg, forearm_deg, hand_deg`` / ``arm_rad, ...``), optionally ``posture_id`` (integers),
    ``load_N``, ``load_site`` and ``load_dir_x, load_dir_y, load_dir_z``. Column names are
    matched without regard to case (``Elbow_Deg`` is ``elbow_deg``); other columns are left
    out with an :class:`IgnoredColumnsWarning` naming them (a spreadsheet's extra columns need
    not be deleted). Fields are separated by commas, or by semicolons or tabs when the header
    line is (the separator is read off the header; messages name it). Every cell except
    ``load_site`` must be a number (``nan`` is accepted and recorded as an invalid case by the
    batch). ``posture_id`` values are kept exactly (parsed as decimal integers, not through a
    float) and must fit in int64. Blank lines are skipped; a UTF-8 byte-order mark is ignored.

    Args:
        path: the CSV file.

    Returns:
        The postures, one row per data line, the columns the batch reads in file order under
        their lower-case names; numbers as float64, ``posture_id`` as int64, ``load_site`` as
        str.

    Raises:
        ValueError: the file is missing or empty, has no data rows, missing, mixed or repeated
            columns, a line with the wrong number of fields, a cell that is not a number, or a
            posture_id that is not an integer in the int64 range; the message names the file,
            line and column, e.g. ``postures.csv line 7, column elbow_deg: 'abc' is not a
            number``.
    """
    name = str(path)
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"Postures file {name!r} is a directory; give the path of a CSV file "
                         f"with a header such as 'posture_id,shoulder_deg,elbow_deg,wrist_deg'.")
    if p.exists() and not p.is_file():  # a device (/dev/null, /dev/zero), a pipe or a socket
        raise ValueError(f"Postures file {name!r} is not a regular file (a device, pipe or "
                         f"socket), which could be empty or endless; save the postures to a CSV "
                         f"file and give its path.")
    if not p.is_file():
        raise ValueError(f"Postures file {name!r} does not exist; give the path of a CSV file "
                         f"with a header such as 'posture_id,shoulder_deg,elbow_deg,wrist_deg'.")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{name} is not UTF-8 text ({e.reason} at byte {e.start}); save it as "
                         f"UTF-8 CSV.") from None
    if not text.strip():
        raise ValueError(f"{name} is empty; expected a header line such as "
                         f"'posture_id,shoulder_deg,elbow_deg,wrist_deg' and one line per "
                         f"posture.")
    delimiter = _header_delimiter(text)
    separated = f"read as {_DELIMITERS[delimiter]}-separated"  # named in format errors
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    header: list[str] | None = None
    names: tuple[str, ...] = ()
    ignored: list[str] = []
    rows: list[tuple[int, list[str]]] = []
    for fields in reader:
        if not fields or all(not f.strip() for f in fields):
            continue  # blank line
        if header is None:
            where = f"{name} line {reader.line_num} (the header)"
            try:
                if model is None:
                    header = _canonical_columns(fields)
                    _, _, names, ignored = _angle_column_set(header, where)
                else:
                    header = _canonical_model_columns(fields)
                    given, ignored = _coordinate_columns(header, where, model)
                    names = tuple(c for c, _, _ in given)
            except ValueError as e:  # say how the line was split: a wrong separator shows
                raise ValueError(f"{str(e).rstrip('.')} (fields {separated}).") from None
            continue
        rows.append((reader.line_num, fields))
    if header is None or not rows:
        raise ValueError(f"{name} has a header ({', '.join(header or [])}) but no postures; add "
                         f"one line per posture.")
    if model is None:
        _note_ignored(ignored, name, names, stacklevel=2)
    else:
        _note_ignored_model(ignored, name, stacklevel=2)
    data: dict[str, list[Any]] = {c: [] for c in header if c not in ignored}
    read = [c not in ignored for c in header]
    for line, fields in rows:
        if len(fields) != len(header):
            raise ValueError(f"{name} line {line}: {len(fields)} fields, but the header has "
                             f"{len(header)} ({', '.join(header)}; {separated}).")
        for column, cell, wanted in zip(header, fields, read):
            if not wanted:
                continue
            cell = cell.strip()
            if column in _TEXT_INPUT_COLUMNS:
                data[column].append(cell)
            elif column == "posture_id":
                data[column].append(_posture_id(cell, f"{name} line {line}, column posture_id"))
            else:
                try:
                    data[column].append(_strict_number(cell, f"{name} line {line}, column {column}"))
                except ValueError as e:
                    if delimiter != "," and "," in cell:
                        raise ValueError(f"{name} line {line}, column {column}: {cell!r} is not a "
                                         f"number (a decimal comma? write the number with a "
                                         f"point).") from None
                    raise ValueError(str(e)) from None
    frame = pd.DataFrame(data, columns=list(data))
    return frame.astype({c: ("int64" if c == "posture_id" else "str"
                             if c in _TEXT_INPUT_COLUMNS else "float64") for c in data})


# --------------------------------------------------------------------------- cases and solving
