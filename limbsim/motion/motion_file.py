"""Recorded motions in and out: OpenSim ``.mot``/``.sto``, CSV and Parquet, checked against a model.

A motion is a table of coordinate values over time, one column per coordinate, named as the
model's joints (:mod:`limbsim.motion.coordinates`), plus a ``time`` column in s. Inside limbsim a
:class:`Motion` holds SI values: rotational coordinates (hinge joints) in rad, translational ones
(slide joints) in m. Degrees exist only in files:

* **OpenSim** ``.mot`` / ``.sto``: a header up to ``endheader`` (``nRows``, ``nColumns`` -- which
  counts the time column --, ``inDegrees=yes|no``, ``version``), then a tab-separated row of labels
  and the rows of numbers. ``inDegrees=yes`` means the rotational columns are in degrees; the
  translational ones are in m either way (OpenSim's rule). Which column is which is read from the
  MuJoCo model's joint types, not guessed from the numbers.
* **CSV** (``.csv``) and **Parquet** (``.parquet``, needs pyarrow: ``pip install pyarrow``): a
  ``time`` column and one column per coordinate. These carry no unit header, so the caller says
  ``in_degrees=True`` or ``False``.

A motion may give a subset of the model's coordinates (``coordinates=`` chooses columns of a file
that has more); the model's other coordinates are *held* at ``qpos0`` by
:mod:`limbsim.motion.inverse_dynamics` (followers of a moving joint equality follow it).

Every file is checked before it is trusted, and a failure is a :class:`MotionError` (a
``ValueError``) naming the value, the frame (0-based) and its time, and what to do: unknown
columns (with the nearest coordinate names), a missing ``time``, NaN or infinite values, time not
strictly increasing (duplicated or going back), a gap (a step more than ``gap_factor`` times the
median step, :data:`GAP_FACTOR` = 1.5 by default), a value outside its joint's range by more than a
tolerance (:data:`ANGLE_TOLERANCE_RAD`, :data:`LENGTH_TOLERANCE_M`), a header whose ``nRows`` or
``nColumns`` disagree with the data. Nothing is clamped, dropped or interpolated.

:func:`write_sto` writes OpenSim's storage format (``version=1``), which OpenSim's tools and its
plotter read; :func:`write_motion` writes a :class:`Motion` as a ``.mot``/``.sto`` that
:func:`read_motion` reads back unchanged.
"""

from __future__ import annotations

import importlib.util
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import mujoco
import numpy as np

from limbsim.motion.coordinates import CoordinateKind, ModelCoordinates, nearest_names
from limbsim.output.files import create_new, refuse_link

__all__ = [
    "ANGLE_TOLERANCE_RAD",
    "GAP_FACTOR",
    "LENGTH_TOLERANCE_M",
    "Motion",
    "MotionError",
    "StoTable",
    "make_motion",
    "read_motion",
    "read_sto",
    "write_motion",
    "write_sto",
]

GAP_FACTOR = 1.5
"""A time step longer than this many median steps is a gap (a frame missing from the recording)."""

ANGLE_TOLERANCE_RAD = math.radians(1.0)
"""How far (rad) a rotational coordinate may sit outside its joint's range: inverse kinematics
does not clamp unclamped coordinates (Arm26's own IK result starts 0.054 deg below the elbow's
lower limit); a value further out points at wrong units or a wrong model."""

LENGTH_TOLERANCE_M = 1e-3
"""How far (m) a translational coordinate may sit outside its joint's range."""

TIME_LABEL = "time"
OPENSIM_SUFFIXES = (".mot", ".sto")
CSV_SUFFIX = ".csv"
PARQUET_SUFFIXES = (".parquet", ".pq")
END_HEADER = "endheader"
PYARROW_HINT = 'pip install pyarrow  (or the maps extra: pip install -e ".[maps]")'


class MotionError(ValueError):
    """A motion (file or arrays) that cannot be used as it is; the message says why and what to do."""


@dataclass(frozen=True, eq=False)
class StoTable:
    """The contents of an OpenSim ``.mot``/``.sto`` file, as written (no unit conversion).

    Attributes:
        name: the header's first line (OpenSim's storage name).
        header: the header's ``key=value`` lines (``version``, ``nRows``, ``inDegrees``, ...).
        labels: ``(1 + K,)`` column labels, the first the time column's.
        data: ``(N, 1 + K)`` the numbers, in the file's units.
        lines: ``(N,)`` the 1-based line number of each row in the file.
    """

    name: str
    header: Mapping[str, str]
    labels: tuple[str, ...]
    data: np.ndarray
    lines: np.ndarray

    @property
    def in_degrees(self) -> bool | None:
        """The header's ``inDegrees`` (``None`` when the file does not say)."""
        value = self.header.get("inDegrees")
        if value is None:
            return None
        return value.strip().lower() in ("yes", "true", "1")


@dataclass(frozen=True, eq=False)
class Motion:
    """Coordinate values over time, SI units.

    Attributes:
        time: ``(N,)`` s, strictly increasing.
        coordinates: ``(K,)`` the coordinates given (joint names of the model).
        q: ``(N, K)`` their values: rad for rotational coordinates, m for translational ones.
        kinds: ``(K,)`` :class:`~limbsim.motion.coordinates.CoordinateKind` of each.
        held: the model's coordinates the motion does not give (held at ``qpos0`` or following a
            joint equality's leader, see :mod:`limbsim.motion.coordinates`).
        source: where the values came from (a path, or ``"arrays"``).
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    q: np.ndarray
    kinds: tuple[CoordinateKind, ...]
    held: tuple[str, ...] = ()
    source: str = "arrays"
    _index: Mapping[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        time = np.asarray(self.time, dtype=float)
        q = np.asarray(self.q, dtype=float)
        k = len(self.coordinates)
        if time.ndim != 1 or q.shape != (time.size, k) or len(self.kinds) != k:
            raise ValueError(f"Motion: time {time.shape}, q {q.shape}, {k} coordinates and "
                             f"{len(self.kinds)} kinds; expected time (N,), q (N, K) and K "
                             f"coordinates and kinds.")
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(self.coordinates)})

    @property
    def units(self) -> tuple[str, ...]:
        """``(K,)`` the unit of each column of ``q``: ``"rad"`` or ``"m"``."""
        return tuple(k.unit for k in self.kinds)

    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])

    def column(self, name: str) -> np.ndarray:
        """``(N,)`` the values of coordinate ``name`` (rad or m)."""
        try:
            return self.q[:, self._index[name]]
        except KeyError:
            raise KeyError(f"The motion has no coordinate {name!r}"
                           f"{nearest_names(name, self.coordinates)}; it has "
                           f"{', '.join(self.coordinates)}.") from None


# --- OpenSim storage files --------------------------------------------------------------------

def read_sto(path: str | os.PathLike) -> StoTable:
    """Read an OpenSim ``.mot``/``.sto`` file as written, checking its structure.

    Raises:
        MotionError: no ``endheader``, no labels, a row with the wrong number of fields or a
            field that is not a number, no rows, or ``nRows``/``nColumns`` that disagree with the
            data.
        FileNotFoundError: no such file.
    """
    p = Path(path)
    try:
        with open(p, encoding="utf-8-sig") as f:
            text = f.read().splitlines()
    except UnicodeDecodeError as e:
        raise MotionError(f"{str(p)!r} is not a text file (byte {e.start} is not UTF-8); an "
                          f"OpenSim .mot/.sto is plain text.") from None
    header: dict[str, str] = {}
    # the first line is the storage's name (OpenSim's Storage), unless it is already key=value
    # (files written by OpenSim's STOFileAdapter start with DataRate=..., version=3 ...)
    name = text[0].strip() if text and "=" not in text[0] else ""
    end = None
    for i, line in enumerate(text):
        stripped = line.strip()
        if stripped.lower() == END_HEADER:
            end = i
            break
        if "=" in stripped:
            key, _, value = stripped.partition("=")
            header[key.strip()] = value.strip()
    if end is None:
        raise MotionError(f"{str(p)!r} has no '{END_HEADER}' line; an OpenSim .mot/.sto file has "
                          f"a header that ends with '{END_HEADER}', then the column labels and "
                          f"the rows. Write it with OpenSim or limbsim.motion.write_sto.")
    rest = [(i + 1, line) for i, line in enumerate(text) if i > end and line.strip()]
    if not rest:
        raise MotionError(f"{str(p)!r} has no column labels after '{END_HEADER}'.")
    label_line = rest[0][1]
    labels = tuple(s.strip() for s in (label_line.split("\t") if "\t" in label_line
                                       else label_line.split()))
    labels = tuple(s for s in labels if s)
    rows, lines = [], []
    for number, line in rest[1:]:
        fields = line.split()
        if len(fields) != len(labels):
            raise MotionError(f"Line {number} of {str(p)!r} has {len(fields)} values; the labels "
                              f"name {len(labels)} columns ({', '.join(labels)}). Fix the row or "
                              f"the labels.")
        try:
            rows.append([float(x) for x in fields])
        except ValueError:
            bad = next(x for x in fields if not _is_float(x))
            column = labels[fields.index(bad)]
            raise MotionError(f"Line {number} of {str(p)!r}: {bad!r} in column {column!r} is not "
                              f"a number.") from None
        lines.append(number)
    if not rows:
        raise MotionError(f"{str(p)!r} has labels but no rows of data.")
    data = np.array(rows, dtype=float)
    for key, actual in (("nRows", data.shape[0]), ("nColumns", data.shape[1])):
        if key in header:
            try:
                stated = int(header[key])
            except ValueError:
                raise MotionError(f"{str(p)!r}: header {key}={header[key]!r} is not an "
                                  f"integer.") from None
            if stated != actual:
                what = "rows" if key == "nRows" else "columns (time included)"
                raise MotionError(f"{str(p)!r}: the header says {key}={stated}, the file has "
                                  f"{actual} {what}; the file may be truncated or edited: "
                                  f"regenerate it, or correct the header.")
    return StoTable(name=name, header=header, labels=labels, data=data, lines=np.array(lines))


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def write_sto(path: str | os.PathLike, time: np.ndarray, columns: Mapping[str, np.ndarray], *,
              name: str = "limbsim", in_degrees: bool = False, overwrite: bool = False) -> Path:
    """Write an OpenSim storage file (``version=1``, tab-separated), atomically.

    The values are written as given (convert rotational columns to degrees first if
    ``in_degrees``), each with the shortest text that reads back to the same float.

    Args:
        path: the ``.sto`` or ``.mot`` file to write.
        time: ``(N,)`` s.
        columns: label -> ``(N,)`` values, in the column order wanted.
        name: the header's first line.
        in_degrees: what the header's ``inDegrees`` says about the rotational columns.
        overwrite: replace an existing file (otherwise an existing file is an error).

    Returns:
        The path written.

    Raises:
        MotionError: a column of the wrong length, a label with a tab or newline, or the file
            exists and ``overwrite`` is false.
    """
    p = Path(path)
    t = np.asarray(time, dtype=float).reshape(-1)
    labels = [TIME_LABEL, *columns]
    for label in labels:
        if not label or any(c in label for c in "\t\r\n"):
            raise MotionError(f"Column label {label!r} is empty or holds a tab or newline; "
                              f"OpenSim's labels are single tab-separated words.")
    values = [t]
    for label, column in columns.items():
        v = np.asarray(column, dtype=float).reshape(-1)
        if v.shape != t.shape:
            raise MotionError(f"Column {label!r} has {v.size} values, time has {t.size}; give "
                              f"one value per time.")
        values.append(v)
    table = np.column_stack(values)
    lines = [name.replace("\n", " ") or "limbsim", "version=1", f"nRows={table.shape[0]}",
             f"nColumns={table.shape[1]}", f"inDegrees={'yes' if in_degrees else 'no'}",
             END_HEADER, "\t".join(labels)]
    lines += ["\t".join(repr(float(x)) for x in row) for row in table]
    _write_atomically(p, "\n".join(lines) + "\n", overwrite=overwrite)
    return p


def _write_atomically(path: Path, text: str, *, overwrite: bool) -> None:
    refuse_link(path, "the output file")
    if path.exists() and not overwrite:
        raise MotionError(f"{str(path)!r} exists; pass overwrite=True to replace it, or choose "
                          f"another path.")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = create_new(tmp, "the temporary output file")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_motion(path: str | os.PathLike, motion: Motion, *, in_degrees: bool = True,
                 overwrite: bool = False, name: str = "Coordinates") -> Path:
    """Write a :class:`Motion` as an OpenSim ``.mot``/``.sto`` (rotational columns in degrees when
    ``in_degrees``, as OpenSim's IK writes them; translational ones in m)."""
    columns = {}
    for k, c in enumerate(motion.coordinates):
        v = motion.q[:, k]
        columns[c] = np.degrees(v) if in_degrees and motion.kinds[k] is CoordinateKind.ROTATIONAL else v
    return write_sto(path, motion.time, columns, name=name, in_degrees=in_degrees,
                     overwrite=overwrite)


# --- reading a motion -------------------------------------------------------------------------

def read_motion(path: str | os.PathLike, model: mujoco.MjModel, *,
                coordinates: Sequence[str] | None = None, in_degrees: bool | None = None,
                gap_factor: float = GAP_FACTOR, angle_tolerance_rad: float = ANGLE_TOLERANCE_RAD,
                length_tolerance_m: float = LENGTH_TOLERANCE_M) -> Motion:
    """Read a recorded motion for ``model`` and check it (see the module docstring).

    Args:
        path: ``.mot``/``.sto`` (OpenSim), ``.csv`` or ``.parquet``.
        model: the MuJoCo model whose joints the columns name; its joint types say which columns
            are rotational, its ranges bound the values.
        coordinates: the columns to read (default: all but ``time``, each of which must be a
            coordinate of the model).
        in_degrees: whether the rotational columns are in degrees. Required for CSV and Parquet;
            for OpenSim files the header's ``inDegrees`` decides, and a value given here must
            agree with it.
        gap_factor: a step longer than this many median steps is a gap (an error).
        angle_tolerance_rad, length_tolerance_m: how far a value may sit outside its joint's
            range.

    Returns:
        The :class:`Motion`, in rad and m.

    Raises:
        MotionError: anything the module docstring lists.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in OPENSIM_SUFFIXES:
        table = read_sto(p)
        if table.in_degrees is None and in_degrees is None:
            raise MotionError(f"{str(p)!r} has no inDegrees line in its header; pass "
                              f"in_degrees=True or False to say the units of its rotational "
                              f"columns.")
        if table.in_degrees is not None and in_degrees is not None and in_degrees != table.in_degrees:
            raise MotionError(f"{str(p)!r} says inDegrees={table.header['inDegrees']}, but "
                              f"in_degrees={in_degrees} was passed; drop the argument (the header "
                              f"decides) or correct the header.")
        degrees = table.in_degrees if table.in_degrees is not None else bool(in_degrees)
        labels, data, lines = table.labels, table.data, table.lines
    elif suffix == CSV_SUFFIX or suffix in PARQUET_SUFFIXES:
        if in_degrees is None:
            raise MotionError(f"{str(p)!r} ({suffix}) carries no units; pass in_degrees=True "
                              f"(rotational columns in degrees) or in_degrees=False (radians). "
                              f"Translational columns are in m either way.")
        degrees = in_degrees
        labels, data = _read_frame(p, suffix)
        lines = None
    else:
        raise MotionError(f"{str(p)!r}: unknown motion file type {suffix!r}; limbsim reads "
                          f"{', '.join(OPENSIM_SUFFIXES)} (OpenSim), {CSV_SUFFIX} and "
                          f"{', '.join(PARQUET_SUFFIXES)}.")
    where = _Where(str(p), lines if suffix in OPENSIM_SUFFIXES else None)
    return _build(model, labels, data, degrees=degrees, coordinates=coordinates, where=where,
                  gap_factor=gap_factor, angle_tolerance_rad=angle_tolerance_rad,
                  length_tolerance_m=length_tolerance_m)


def make_motion(model: mujoco.MjModel, time: np.ndarray, q: np.ndarray,
                coordinates: Sequence[str], *, in_degrees: bool = False,
                gap_factor: float = GAP_FACTOR, angle_tolerance_rad: float = ANGLE_TOLERANCE_RAD,
                length_tolerance_m: float = LENGTH_TOLERANCE_M) -> Motion:
    """A :class:`Motion` from arrays, with the same checks as :func:`read_motion`.

    Args:
        model: the MuJoCo model whose joints ``coordinates`` name.
        time: ``(N,)`` s.
        q: ``(N, K)`` values (rotational in rad, or in degrees if ``in_degrees``; translational
            in m).
        coordinates: ``(K,)`` coordinate names.
    """
    t = np.asarray(time, dtype=float)
    values = np.asarray(q, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if t.ndim != 1 or values.ndim != 2 or values.shape != (t.size, len(coordinates)):
        raise MotionError(f"q has shape {np.shape(q)}; expected (N, K) = ({t.size}, "
                          f"{len(coordinates)}) for {t.size} times and the coordinates "
                          f"{list(coordinates)}.")
    data = np.column_stack([t, values])
    return _build(model, (TIME_LABEL, *coordinates), data, degrees=in_degrees, coordinates=None,
                  where=_Where("arrays", None), gap_factor=gap_factor,
                  angle_tolerance_rad=angle_tolerance_rad, length_tolerance_m=length_tolerance_m)


@dataclass(frozen=True)
class _Where:
    """Where rows come from, to name them in messages."""

    source: str
    lines: np.ndarray | None

    def frame(self, i: int, time: float | None = None) -> str:
        """``frame 3 (t = 0.025 s, line 15 of walk.mot)``."""
        parts = [f"t = {time:.9g} s"] if time is not None and np.isfinite(time) else []
        parts.append(f"line {int(self.lines[i])} of {self.source}" if self.lines is not None
                     else self.source)
        return f"frame {i} ({', '.join(parts)})"


def _read_frame(path: Path, suffix: str) -> tuple[tuple[str, ...], np.ndarray]:
    import pandas as pd  # noqa: PLC0415  (pandas is a dependency; imported where used)

    if suffix in PARQUET_SUFFIXES:
        if importlib.util.find_spec("pyarrow") is None:
            raise MotionError(f"Reading {str(path)!r} needs pyarrow (Parquet), which is not "
                              f"installed: {PYARROW_HINT}; or save the motion as .csv or .mot.")
        frame = pd.read_parquet(path)
    else:
        frame = pd.read_csv(path)
    labels = tuple(str(c).strip() for c in frame.columns)
    data = np.empty(frame.shape, dtype=float)
    for k, label in enumerate(labels):
        column = pd.to_numeric(frame.iloc[:, k], errors="coerce")
        bad = np.flatnonzero(column.isna().to_numpy() & frame.iloc[:, k].notna().to_numpy())
        if bad.size:
            raise MotionError(f"{str(path)!r}: {frame.iloc[bad[0], k]!r} in column {label!r} at "
                              f"frame {bad[0]} is not a number.")
        data[:, k] = column.to_numpy(dtype=float)
    if data.shape[0] == 0:
        raise MotionError(f"{str(path)!r} has labels but no rows of data.")
    return labels, data


def _build(model: mujoco.MjModel, labels: Sequence[str], data: np.ndarray, *, degrees: bool,
           coordinates: Sequence[str] | None, where: _Where, gap_factor: float,
           angle_tolerance_rad: float, length_tolerance_m: float) -> Motion:
    if not gap_factor > 1.0:
        raise MotionError(f"gap_factor={gap_factor!r}; it must exceed 1 (a step that many median "
                          f"steps long is a gap).")
    model_coordinates = ModelCoordinates(model)
    labels = tuple(labels)
    duplicated = sorted({x for x in labels if labels.count(x) > 1})
    if duplicated:
        raise MotionError(f"{where.source}: columns {duplicated} appear more than once; keep one "
                          f"of each.")
    time_columns = [i for i, x in enumerate(labels) if x.lower() == TIME_LABEL]
    if not time_columns:
        raise MotionError(f"{where.source} has no '{TIME_LABEL}' column (columns: "
                          f"{', '.join(labels)}); add the time of each frame, in s, as a column "
                          f"named '{TIME_LABEL}'.")
    time_column = time_columns[0]
    available = [x for i, x in enumerate(labels) if i != time_column]
    if coordinates is None:
        unknown = [x for x in available if x not in model_coordinates.names]
        if unknown:
            hints = "; ".join(f"{x!r}{nearest_names(x, model_coordinates.names)}" for x in unknown)
            raise MotionError(f"{where.source}: columns that are not coordinates of the model: "
                              f"{hints}. The model's coordinates are "
                              f"{', '.join(model_coordinates.names)}; rename the columns, or pass "
                              f"coordinates=[...] to read only some of them.")
        chosen = available
    else:
        chosen = list(coordinates)
        for x in chosen:
            if x not in available:
                raise MotionError(f"{where.source} has no column {x!r}"
                                  f"{nearest_names(x, available)}; its columns are "
                                  f"{', '.join(available)}.")
            if x not in model_coordinates.names:
                raise MotionError(f"{where.source}: column {x!r} is not a coordinate of the "
                                  f"model{nearest_names(x, model_coordinates.names)}; the model's "
                                  f"coordinates are {', '.join(model_coordinates.names)}.")
        if len(set(chosen)) != len(chosen):
            raise MotionError(f"coordinates={chosen} names a column twice; name each once.")
    if not chosen:
        raise MotionError(f"{where.source} has no coordinate columns besides '{TIME_LABEL}'.")
    t = data[:, time_column].copy()
    columns = [labels.index(x) for x in chosen]
    raw = data[:, columns].copy()
    _check_finite(t, raw, chosen, where)
    _check_time(t, where, gap_factor)
    kinds = tuple(model_coordinates.kind(x) for x in chosen)
    q = raw.copy()
    for k, kind in enumerate(kinds):
        if degrees and kind is CoordinateKind.ROTATIONAL:
            q[:, k] = np.radians(raw[:, k])
    _check_range(model_coordinates, chosen, kinds, t, raw, q, where, degrees=degrees,
                 angle_tolerance_rad=angle_tolerance_rad, length_tolerance_m=length_tolerance_m)
    held = tuple(n for n in model_coordinates.names if n not in chosen)
    return Motion(time=t, coordinates=tuple(chosen), q=q, kinds=kinds, held=held,
                  source=where.source)


def _check_finite(t: np.ndarray, raw: np.ndarray, names: Sequence[str], where: _Where) -> None:
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise MotionError(f"time is {t[i]} at {where.frame(i)}; every frame needs a finite "
                          f"time in s.")
    bad_rows, bad_cols = np.nonzero(~np.isfinite(raw))
    if bad_rows.size:
        i, k = int(bad_rows[0]), int(bad_cols[0])
        count = bad_rows.size
        raise MotionError(f"{names[k]} is {raw[i, k]} at {where.frame(i, t[i])} ({count} "
                          f"non-finite value{'s' if count > 1 else ''} in all); limbsim does not "
                          f"fill gaps: interpolate or cut the recording before reading it.")


def _check_time(t: np.ndarray, where: _Where, gap_factor: float) -> None:
    if t.size < 2:
        raise MotionError(f"{where.source} has {t.size} frame; a motion needs at least two.")
    step = np.diff(t)
    back = np.flatnonzero(step <= 0.0)
    if back.size:
        i = int(back[0]) + 1
        what = "repeats" if step[i - 1] == 0.0 else "goes back from"
        raise MotionError(f"time {what} {t[i - 1]:.9g} s to {t[i]:.9g} s at {where.frame(i, t[i])}; "
                          f"time must increase strictly: remove duplicated frames and sort the "
                          f"rows by time.")
    median = float(np.median(step))
    gaps = np.flatnonzero(step > gap_factor * median)
    if gaps.size:
        i = int(gaps[0]) + 1
        raise MotionError(f"a gap of {step[i - 1]:.6g} s before {where.frame(i, t[i])}: more than "
                          f"gap_factor = {gap_factor:g} times the median step {median:.6g} s "
                          f"({gaps.size} such gap{'s' if gaps.size > 1 else ''}); fill the missing "
                          f"frames (or cut the recording there), or pass a larger gap_factor if "
                          f"the sampling is meant to vary.")


def _check_range(model_coordinates: ModelCoordinates, names: Sequence[str],
                 kinds: Sequence[CoordinateKind], t: np.ndarray, raw: np.ndarray, q: np.ndarray,
                 where: _Where, *, degrees: bool, angle_tolerance_rad: float,
                 length_tolerance_m: float) -> None:
    for k, name in enumerate(names):
        j = model_coordinates.index(name)
        if not model_coordinates.limited[j]:
            continue
        lo, hi = model_coordinates.range[j]
        rotational = kinds[k] is CoordinateKind.ROTATIONAL
        tol = angle_tolerance_rad if rotational else length_tolerance_m
        outside = np.flatnonzero((q[:, k] < lo - tol) | (q[:, k] > hi + tol))
        if not outside.size:
            continue
        i = int(outside[0])
        file_unit = ("deg" if degrees else "rad") if rotational else "m"
        span = (f"[{lo:.6g}, {hi:.6g}] rad = [{math.degrees(lo):.6g}, {math.degrees(hi):.6g}] deg"
                if rotational else f"[{lo:.6g}, {hi:.6g}] m")
        tol_text = (f"angle_tolerance_rad = {tol:.6g} ({math.degrees(tol):.3g} deg)" if rotational
                    else f"length_tolerance_m = {tol:.6g}")
        hint = ("check the units (inDegrees / in_degrees) and that the motion is for this model"
                if rotational else "check that the motion is for this model")
        raise MotionError(f"{name} = {raw[i, k]:.9g} {file_unit} at {where.frame(i, t[i])} is "
                          f"outside the joint's range {span} by more than {tol_text} "
                          f"({outside.size} frame{'s' if outside.size > 1 else ''} outside); "
                          f"{hint}, or pass a larger tolerance.")
