"""Writing a batch's rows: the text of a case's rows, the streaming file sink, reading them back.

The sink appends each finished case to ``<out>.partial.csv`` with its checksum, so that an
interrupted batch resumes from the cases already written; at the end the working file becomes
``out`` (CSV, or Parquet with pyarrow). :func:`read_results` reads such a file back, checked.
"""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import io
import os
import shutil
import stat
import tempfile
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from limbsim.studies.batch.record import BatchRecord, read_record, record_path, write_record
from limbsim.output.part_checksums import CHECKSUM_SUFFIX, DamagedPartWarning
from limbsim.output.files import (LOCK_SUFFIX, OutputLock, create_new, open_existing,
                                  refuse_link, remove_file, replace_whole)
from limbsim.studies.batch.layout import (BALANCE_COLUMN, CASE_KEY, LOAD_DIR_COLUMNS, TABLE_COLUMNS,
                                  _Layout, _PAPER_LAYOUT, _PARQUET_SUFFIX, _PARTIAL_SUFFIX,
                                  _PER_MUSCLE, _ROUND_TRIP, _fmt, _layout_from_columns)
from limbsim.studies.batch.run import _Case, _Outcome


def _case_text(case: _Case, outcome: _Outcome, muscles: Sequence[str],
               layout: _Layout = _PAPER_LAYOUT) -> str:
    """The case's CSV lines, one per muscle, each ending in a newline."""
    head = [str(case.posture_id), *map(_fmt, case.angles_rad), _fmt(case.load_N),
            case.load_site, *map(_fmt, case.load_dir), case.objective]
    tail = [outcome.status, outcome.message, _fmt(outcome.residual_Nm), str(outcome.iterations),
            *map(_fmt, outcome.required_torque_Nm), _fmt(outcome.objective_value),
            _fmt(outcome.min_load_N), _fmt(outcome.max_load_N),
            *((_fmt(outcome.balance_Nm),) if layout.balance else ())]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(
        [*head, m, _fmt(f), _fmt(a), *tail]
        for m, f, a in zip(muscles, outcome.forces_N, outcome.activations))
    return buf.getvalue()


def _table_from_results(results: Sequence[tuple[_Case, _Outcome]], muscles: Sequence[str],
                        layout: _Layout = _PAPER_LAYOUT) -> pd.DataFrame:
    """The long table of solved cases, built column-wise (no per-row Python objects)."""
    k, n = len(muscles), len(results)
    cases = [c for c, _ in results]
    outs = [o for _, o in results]

    def per_case(values: list, dtype: Any = None) -> np.ndarray:
        return np.repeat(np.array(values, dtype=dtype), k)

    z, j_count = len(layout.coordinate_columns), len(layout.torque_columns)
    angles = np.array([c.angles_rad for c in cases], dtype=float).reshape(n, z)
    dirs = np.array([c.load_dir for c in cases], dtype=float).reshape(n, 3)
    torques = np.array([o.required_torque_Nm for o in outs], dtype=float).reshape(n, j_count)
    cols: dict[str, Any] = {"posture_id": per_case([c.posture_id for c in cases], np.int64)}
    cols.update({name: np.repeat(angles[:, j], k)
                 for j, name in enumerate(layout.coordinate_columns)})
    cols["load_N"] = per_case([c.load_N for c in cases], float)
    cols["load_site"] = per_case([c.load_site for c in cases], object)
    cols.update({name: np.repeat(dirs[:, j], k) for j, name in enumerate(LOAD_DIR_COLUMNS)})
    cols["objective"] = per_case([c.objective for c in cases], object)
    cols["muscle"] = np.tile(np.array(muscles, dtype=object), n)
    cols["force_N"] = (np.concatenate([o.forces_N for o in outs]) if n else np.zeros(0))
    cols["activation"] = (np.concatenate([o.activations for o in outs]) if n else np.zeros(0))
    cols["status"] = per_case([o.status for o in outs], object)
    cols["message"] = per_case([o.message for o in outs], object)
    cols["residual_Nm"] = per_case([o.residual_Nm for o in outs], float)
    cols["iterations"] = per_case([o.iterations for o in outs], np.int64)
    cols.update({name: np.repeat(torques[:, j], k)
                 for j, name in enumerate(layout.torque_columns)})
    cols["objective_value"] = per_case([o.objective_value for o in outs], float)
    cols["min_load_N"] = per_case([o.min_load_N for o in outs], float)
    cols["max_load_N"] = per_case([o.max_load_N for o in outs], float)
    if layout.balance:
        cols[BALANCE_COLUMN] = per_case([o.balance_Nm for o in outs], float)
    return pd.DataFrame(cols, columns=list(layout.columns)).astype(layout.schema)


def read_results(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a results file written by :func:`solve_batch` (.csv or .parquet) as the long table.

    Raises:
        ValueError: the file is missing or its columns are not :data:`TABLE_COLUMNS` (nor a
            generic model's: its coordinates in their place and :data:`BALANCE_COLUMN` last).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"Results file {str(p)!r} does not exist.")
    if p.suffix.lower() == _PARQUET_SUFFIX:
        _require_pyarrow(p)
        table = pd.read_parquet(p)
        columns = tuple(map(str, table.columns))
    else:
        with open(p, encoding="utf-8", errors="replace") as f:
            columns = tuple(f.readline().rstrip("\r\n").split(","))
    layout = _layout_from_columns(columns)
    if layout is None:
        raise ValueError(f"{str(p)!r} is not a limbsim batch results file: its columns are "
                         f"{', '.join(columns)[:300]}; expected {', '.join(TABLE_COLUMNS)} (or "
                         f"a generic model's coordinates in their place and {BALANCE_COLUMN} "
                         f"last).")
    schema = layout.schema
    if p.suffix.lower() != _PARQUET_SUFFIX:
        floats = [c for c, t in schema.items() if t == "float64"]
        table = pd.read_csv(p, dtype=schema, keep_default_na=False,
                            na_values={c: [""] for c in floats}, encoding="utf-8",
                            **_ROUND_TRIP)
    return table.astype(schema)


# --------------------------------------------------------------------------- streaming to disk


def _require_pyarrow(path: Path, message: str | None = None) -> None:
    """Refuse Parquet at ``path`` without pyarrow (``message``: the refusal's own text)."""
    if importlib.util.find_spec("pyarrow") is None:
        raise ValueError(message or f"Writing or reading {str(path)!r} needs pyarrow for Parquet, "
                                    f"which is not installed; `pip install pyarrow`, or give a "
                                    f".csv path.")


class _Group(NamedTuple):
    offset: int  # byte offset of the case's first line in the working file
    length: int  # bytes of its lines
    status: str
    inputs: tuple[str, ...] | None  # the case's _INPUT_COLUMNS as in the file (until checked)


def _case_inputs(case: _Case) -> tuple[str, ...]:
    """The case's input columns (:attr:`_Layout.input_columns`) as the CSV holds them (exact
    strings)."""
    return (*map(_fmt, case.angles_rad), case.load_site, *map(_fmt, case.load_dir))


def _show_key(key: tuple[str, str, str]) -> str:
    return f"posture_id {key[0]}, load_N {key[1] or 'nan'}, objective {key[2]}"


def _checksums_path(working: Path) -> Path:
    """The working file's checksums: ``<out>.partial.csv.sha256``, one SHA-256 per case."""
    return working.with_name(working.name + CHECKSUM_SUFFIX)


def _output_files(out: Path) -> tuple[tuple[Path, str], ...]:
    """Every file a batch writes for ``out``, with what it is (for messages); the lock last."""
    working = out.with_name(out.name + _PARTIAL_SUFFIX)
    return ((out, "out"), (working, "The working file"),
            (_checksums_path(working), "The working file's checksums"),
            (record_path(out), "The settings record"),
            (out.with_name(out.name + LOCK_SUFFIX), "The lock file"))


class _FileSink:
    """Appends finished cases to the working CSV and keeps a byte index of complete cases.

    The index (case key -> offset, length, status) costs a few hundred bytes per case, not per
    row, and lets the final rewrite put cases in case order without holding rows in memory.

    The sink holds the output's lock (:class:`~limbsim.output.files.OutputLock`) from its
    creation to :meth:`finish` or :meth:`abort`. On resume it refuses a file whose settings
    record differs from ``record``; :meth:`check_cases` then refuses a file whose cases are not
    those of the batch. Files are created without following links (``O_EXCL | O_NOFOLLOW``).
    """

    def __init__(self, out: Path, muscles: Sequence[str], resume: bool,
                 record: BatchRecord, layout: _Layout = _PAPER_LAYOUT) -> None:
        self.out = out
        self.muscles = tuple(muscles)
        self.layout = layout
        self.header = layout.header
        self.parquet = out.suffix.lower() == _PARQUET_SUFFIX
        # Rows stream into <out>.partial.csv; only the finished, complete table ever carries
        # the name ``out`` (it is renamed there at the end), so a killed run leaves no file
        # that looks complete.
        self.working = out.with_name(out.name + _PARTIAL_SUFFIX)
        self.checksums = _checksums_path(self.working)  # one SHA-256 per case written
        self.record_path = record_path(out)
        self.index: dict[tuple[str, str, str], _Group] = {}
        self._fd: int | None = None
        self._sums_fd: int | None = None
        self._copied = False  # the working file is a copy of ``out`` made by this run
        self._checked = False  # check_cases passed: the working file now belongs to this batch
        self._lock = OutputLock(out).acquire()
        try:
            self._open(resume, record)
        except BaseException:
            self.abort()
            raise

    def _open(self, resume: bool, record: BatchRecord) -> None:
        for path, what in _output_files(self.out)[:-1]:  # again, now that the lock is held
            refuse_link(path, what)
        has_out, has_working = self.out.is_file(), self.working.is_file()
        if not (resume and (has_out or has_working)):
            # a fresh file: resume=False discards the earlier results (and their record) first,
            # so that no file is left whose record describes other results
            remove_file(self.out, "out")
            remove_file(self.working, "The working file")
            write_record(self.record_path, record)
            fd = create_new(self.working, "The working file")
            with os.fdopen(fd, "wb") as f:  # header only
                f.write(self.header.encode())
                f.flush()
                os.fsync(f.fileno())
            self._write_checksums([])
        else:
            shown = self.working if has_working else self.out
            old = read_record(self.record_path)
            # other settings first: they say why the header differs (a generic model's columns
            # follow its locked and balanced coordinates)
            changed = old.differences(record) if old is not None else []
            if (has_working or not self.parquet) and not changed:
                self._check_header(shown)
            if old is None:
                raise ValueError(
                    f"{str(shown)!r} has no settings record ({str(self.record_path)!r}), so "
                    f"the settings it was made with are unknown (a file from an earlier limbsim "
                    f"or moved without it); pass resume=False to recompute it, or "
                    f"choose another out.")
            if changed:
                raise ValueError(
                    f"{str(shown)!r} was made with other settings than this batch: "
                    f"{'; '.join(changed)}. Resuming would mix the results of both; pass "
                    f"resume=False to recompute it with these settings, or choose "
                    f"another out.")
            if not has_working:  # resume from a finished (or edited) file
                self._copied = True
                fd = create_new(self.working, "The working file")
                if self.parquet:
                    os.close(fd)
                    _parquet_to_csv(self.out, self.working, self.layout)
                else:
                    with open(self.out, "rb") as src, os.fdopen(fd, "wb") as dst:
                        shutil.copyfileobj(src, dst)
                        dst.flush()
                        os.fsync(dst.fileno())
            # a copy of the user's own out is taken as it is; a working file only where its
            # cases match their checksums
            self._scan(trusted=self._copied)
        self._fd = open_existing(self.working, os.O_WRONLY | os.O_APPEND, "The working file")
        self._sums_fd = open_existing(self.checksums, os.O_WRONLY | os.O_APPEND,
                                      "The working file's checksums")
        self._end = os.fstat(self._fd).st_size  # bytes this run knows the working file holds

    def _check_own(self) -> None:
        """Refuse to go on when the working file is no longer this run's: the path names
        another file (replaced or removed by another program) or its size is not what this run
        wrote (written or cut by another program). The lock keeps other limbsim batches out,
        but not other programs; without this a batch would rename someone else's rows to
        ``out`` and report success."""
        mine = os.fstat(self._fd)
        try:
            here = os.stat(self.working, follow_symlinks=False)
        except FileNotFoundError:
            here = None
        if here is None or (here.st_dev, here.st_ino) != (mine.st_dev, mine.st_ino):
            what = "removed" if here is None else "replaced by another file"
            raise ValueError(
                f"The working file {str(self.working)!r} was {what} by another program while "
                f"this batch wrote it, so the rows this batch wrote there are lost and "
                f"{str(self.out)!r} was not written; the file now there is left as it is. Find "
                f"what writes there, then run the batch again.")
        if mine.st_size != self._end:
            raise ValueError(
                f"The working file {str(self.working)!r} holds {mine.st_size} bytes, not the "
                f"{self._end} this batch wrote: another program wrote to it or cut it while the "
                f"batch ran, so {str(self.out)!r} was not written; find what writes there, then "
                f"run the batch again (a resume re-reads the complete cases).")

    def _check_header(self, path: Path) -> None:
        with open(path, "rb") as f:
            header = f.readline()
        if header.endswith(b"\n") and header.decode("utf-8", "replace").rstrip(
                "\r\n") != self.header.rstrip("\n"):
            raise ValueError(
                f"{str(path)!r} exists but is not a limbsim batch results file (its header is "
                f"{header[:200].decode('utf-8', 'replace').strip()!r}; expected "
                f"{self.header.strip()!r}); delete it, choose another path or pass resume=False to "
                f"overwrite it.")

    def _read_checksums(self) -> set[str] | None:
        """The SHA-256 digests the checksums file lists (complete lines only); None when there
        is no checksums file."""
        try:
            fd = open_existing(self.checksums, os.O_RDONLY, "The working file's checksums")
        except FileNotFoundError:
            return None
        with os.fdopen(fd, "rb") as f:
            return {line[:64].decode("ascii", "replace") for line in f
                    if line.endswith(b"\n") and len(line) == 65}

    def _write_checksums(self, digests: Iterable[str]) -> None:
        """The checksums file anew, listing ``digests`` (a temporary file, then renamed)."""
        replace_whole(self.checksums, "".join(f"{d}\n" for d in digests).encode("ascii"),
                      "The working file's checksums")

    def _scan(self, trusted: bool) -> None:
        """Index the complete cases of an existing file and cut off what follows the last one.

        A case is complete when it has one line per muscle, in model order, each ending in a
        newline, and (unless ``trusted``: a copy of the user's ``out``) the SHA-256 of its
        lines is one the checksums file lists, that is, its lines are as this batch wrote them;
        a case that is not is solved again, and a :class:`DamagedPartWarning` says how many. A
        key seen twice (a failed case retried by an earlier resume) keeps its last lines.
        Anything after the last complete case (a partial line, a case cut short, a case that
        does not match) is truncated, so that appended lines never join a partial one. The
        checksums file is then rewritten to list the indexed cases.
        """
        known = None if trusted else self._read_checksums()
        kept: list[str] = []
        unverified: list[tuple[str, str, str]] = []  # complete, but not as written
        cut: list[tuple[str, str, str]] = []  # fewer lines (not at the end: no crash does that)
        n_garbled = 0  # complete lines that are not rows of the table
        k = len(self.muscles)
        n_columns = len(self.layout.columns)
        key_fields = self.layout.fields(CASE_KEY)
        input_fields = self.layout.fields(self.layout.input_columns)
        muscle_field, status_field = self.layout.fields(("muscle", "status"))
        fd = open_existing(self.working, os.O_RDWR, "The working file")
        with os.fdopen(fd, "rb+") as f:
            header = f.readline()
            if not header.endswith(b"\n"):  # killed while writing the header: start afresh
                f.seek(0)
                f.truncate()
                f.write(self.header.encode())
                f.flush()
                os.fsync(f.fileno())
                self._write_checksums([])
                return
            end_complete = offset = len(header)
            key = None
            start, rows, broken = offset, [], False
            inputs: tuple[str, ...] = ()
            text = hashlib.sha256()  # of the group's lines

            def close_group(last: bool = False) -> None:
                nonlocal end_complete
                if key is None or broken:
                    return
                if len(rows) != k or tuple(m for m, _ in rows) != self.muscles:
                    if not last:  # the last case may be one a killed run cut short
                        cut.append(key)
                    return
                digest = text.hexdigest()
                if not trusted and (known is None or digest not in known):
                    unverified.append(key)
                    return
                kept.append(digest)
                self.index[key] = _Group(start, offset - start, rows[0][1], inputs)
                end_complete = offset

            for line in f:
                if not line.endswith(b"\n"):
                    break  # a partial last line: dropped below
                try:
                    fields = next(csv.reader([line.decode("utf-8")]))
                except (UnicodeDecodeError, csv.Error, StopIteration):
                    fields = []
                if len(fields) != n_columns:
                    close_group()
                    n_garbled += 1
                    key, broken = None, True
                    offset += len(line)
                    continue
                line_key = tuple(fields[i] for i in key_fields)
                if line_key != key:
                    close_group()
                    key, start, rows, broken = line_key, offset, [], False
                    inputs = tuple(fields[i] for i in input_fields)
                    text = hashlib.sha256()
                rows.append((fields[muscle_field], fields[status_field]))
                text.update(line)
                offset += len(line)
            close_group(last=True)
            f.truncate(end_complete)
            f.flush()
            os.fsync(f.fileno())
        unverified = [u for u in unverified if u not in self.index]  # a later copy matched
        cut = [u for u in cut if u not in self.index]
        if unverified and known is None:
            warnings.warn(f"{str(self.working)!r} has no checksums file {str(self.checksums)!r} "
                          f"(an earlier limbsim wrote it, or it was removed), so its cases "
                          f"cannot be checked; its {len(unverified)} case(s) are solved again.",
                          DamagedPartWarning, stacklevel=4)
        elif unverified or cut or n_garbled:
            found = [f"{len(unverified)} case(s) do not match their checksums in "
                     f"{str(self.checksums)!r}"] if unverified else []
            found += [f"{len(cut)} case(s) have fewer lines than muscles"] if cut else []
            found += [f"{n_garbled} line(s) are not rows of the table"] if n_garbled else []
            example = (unverified or cut)[:1]
            warnings.warn(f"in {str(self.working)!r}, {' and '.join(found)}"
                          + (f" (e.g. {_show_key(example[0])})" if example else "")
                          + ": they changed on disk since this batch wrote them, and those "
                            "cases are solved again.", DamagedPartWarning, stacklevel=4)
        self._write_checksums(kept)

    def check_cases(self, all_cases: Callable[[], Iterable[_Case]]) -> None:
        """Refuse a resumed file that is not a part of this batch.

        Every case of the file must be a case of the batch, and made from the same input (the
        angles, load site and direction the file records for it); the message names the first
        differences. Then the sink forgets the inputs (memory stays a few hundred bytes a case).
        """
        self._checked = True
        if not self.index:
            return
        seen = 0
        changed: list[str] = []
        n_changed = 0
        for case in all_cases():
            group = self.index.get(case.key)
            if group is None:
                continue
            seen += 1
            if group.inputs is not None and group.inputs != _case_inputs(case):
                n_changed += 1
                if len(changed) < 3:
                    diff = ", ".join(f"{c} {old or 'nan'} in the file, {new or 'nan'} in the input"
                                     for c, old, new in zip(self.layout.input_columns, group.inputs,
                                                            _case_inputs(case)) if old != new)
                    changed.append(f"{_show_key(case.key)}: {diff}")
        shown = self.out if self._copied else self.working
        if n_changed:
            self._checked = False
            raise ValueError(
                f"{str(shown)!r} holds {n_changed} case(s) made from other input under the same "
                f"posture_id, load and objective ({'; '.join(changed)}"
                f"{'; ...' if n_changed > 3 else ''}): this is another batch, not a "
                f"continuation. Pass resume=False to recompute, or choose another "
                f"out.")
        if seen != len(self.index):
            self._checked = False  # refused: nothing of this batch is in the working file
            wanted = {c.key for c in all_cases()}
            extra = next(k for k in self.index if k not in wanted)
            n_extra = len(self.index) - seen
            raise ValueError(
                f"{str(shown)!r} holds {n_extra} case{'s' if n_extra != 1 else ''} this batch "
                f"does not ask for (e.g. {_show_key(extra)}); a resumed file holds only its "
                f"batch's cases. "
                f"Pass resume=False to recompute this batch alone, or choose "
                f"another out.")
        self.index = {key: g._replace(inputs=None) for key, g in self.index.items()}

    def write(self, results: Sequence[tuple[_Case, _Outcome]]) -> None:
        """Append the cases' checksums, then their lines in one write of complete lines, each
        flushed to disk: a line on disk always has its checksum there before it."""
        texts = [_case_text(c, o, self.muscles, self.layout).encode() for c, o in results]
        self._check_own()
        _write_all(self._sums_fd, "".join(f"{hashlib.sha256(t).hexdigest()}\n"
                                          for t in texts).encode("ascii"))
        os.fsync(self._sums_fd)
        offset = self._end
        data = b"".join(texts)
        _write_all(self._fd, data)
        os.fsync(self._fd)
        self._end = offset + len(data)
        for (case, outcome), text in zip(results, texts):
            # a retried case's new lines replace its old ones (which stay unused in the file)
            self.index[case.key] = _Group(offset, len(text), outcome.status, None)
            offset += len(text)

    def finish(self, keys_in_order: Iterable[tuple[str, str, str]]) -> None:
        """Write ``out`` with every indexed case once, in case order (temp file + os.replace),
        remove the working file and release the lock."""
        try:
            self._check_own()  # the rows about to be renamed to ``out`` are this run's
            src = open(self.working, "rb")  # noqa: SIM115 (closed below, also on error)
            mine = os.fstat(self._fd)
            self._close()
            fd, tmp = tempfile.mkstemp(dir=self.working.parent, prefix=self.working.name + ".",
                                       suffix=".tmp")
            try:
                opened = os.fstat(src.fileno())
                if (opened.st_dev, opened.st_ino) != (mine.st_dev, mine.st_ino):
                    raise ValueError(f"The working file {str(self.working)!r} was replaced by "
                                     f"another program as this batch finished; {str(self.out)!r} "
                                     f"was not written. Find what writes there, then run the "
                                     f"batch again.")
                # mkstemp makes the file private (0600); keep the permissions the results file
                # had
                os.chmod(tmp, stat.S_IMODE(opened.st_mode))
                with src, os.fdopen(fd, "wb") as dst:
                    dst.write(self.header.encode())
                    for key in keys_in_order:
                        group = self.index.get(key)
                        if group is not None:
                            src.seek(group.offset)
                            dst.write(src.read(group.length))
                    dst.flush()
                    os.fsync(dst.fileno())
                os.replace(tmp, self.working if self.parquet else self.out)
            except BaseException:
                src.close()
                Path(tmp).unlink(missing_ok=True)
                raise
            if self.parquet:
                _csv_to_parquet(self.working, self.out)
            self.working.unlink()
            self.checksums.unlink(missing_ok=True)
        finally:
            self._lock.release()

    def _close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._sums_fd is not None:
            os.close(self._sums_fd)
            self._sums_fd = None

    def abort(self) -> None:
        """Stop without finishing: keep the working file (to resume from) unless it is only a
        copy of ``out`` made by this run, and release the lock."""
        try:
            self._close()
            if self._copied and not self._checked:
                self.working.unlink(missing_ok=True)  # refused before writing: out is intact
                self.checksums.unlink(missing_ok=True)
        finally:
            self._lock.release()


def _write_all(fd: int, data: bytes) -> None:
    """``data`` to ``fd``; a short write (e.g. a full disk) is finished or raises."""
    written = os.write(fd, data)
    while written < len(data):
        written += os.write(fd, data[written:])


def _parquet_to_csv(parquet: Path, working: Path, layout: _Layout = _PAPER_LAYOUT) -> None:
    """Turn a finished Parquet results file back into the (new, empty) working CSV."""
    table = read_results(parquet)
    fd = open_existing(working, os.O_WRONLY | os.O_TRUNC, "The working file")
    with os.fdopen(fd, "wb") as f:
        f.write(layout.header.encode())
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        for row in table.itertuples(index=False):
            writer.writerow(_fmt(v) if layout.schema[c] == "float64" else str(v)
                            for c, v in zip(layout.columns, row))
        f.write(buf.getvalue().encode())
        f.flush()
        os.fsync(f.fileno())


def _csv_to_parquet(working: Path, parquet: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    fd, tmp = tempfile.mkstemp(dir=parquet.parent, prefix=parquet.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        os.chmod(tmp, stat.S_IMODE(os.stat(working).st_mode))  # not mkstemp's private 0600
        table = pa.Table.from_pandas(read_results(working), preserve_index=False)
        pq.write_table(table, tmp)
        os.replace(tmp, parquet)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


# --------------------------------------------------------------------------- the result


def _case_columns(table: pd.DataFrame) -> list[str]:
    """The case columns of a long table (everything but muscle, force_N, activation)."""
    return [c for c in table.columns if c not in _PER_MUSCLE]
