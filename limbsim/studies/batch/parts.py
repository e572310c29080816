"""Per-chunk part files of a batch on any executor: each worker writes its own chunk.

:func:`limbsim.studies.batch.study.solve_batch` with ``executor=`` and ``out=`` comes here. The rows of the
table are never sent back to the calling process; instead each task solves one chunk of cases
and writes the rows that chunk contributes to the table to its own Parquet file (pyarrow) in
the part folder ``<out>.parts/``::

    <out>.parts/settings.json                      the batch's settings record (written first)
    <out>.parts/part-<first>-<n>.parquet           cases first..first+n-1 (case order), one row
                                                   per case and muscle, as in the table

A part is written to a temporary name in the folder and renamed (``os.replace``), so it is whole
or absent, and then its checksum file ``<part>.sha256`` (:mod:`limbsim.output.part_checksums`); its
Parquet metadata records the chunk, the worker's pid and host. The task returns only a small
acknowledgement (:class:`PartDone`). The calling process submits only the chunks whose part is
absent, does not match its checksum (damaged or edited on disk, or cut short before its
checksum: a :class:`~limbsim.output.part_checksums.DamagedPartWarning` names it), or holds a case
whose status a retry can change (``INACCURATE``, ``ITERATION_LIMIT``, ``SOLVER_ERROR``), and
at the end reads the parts in case order (each checked again as it is read) and writes
``out`` (CSV or Parquet, as without an executor) to a temporary file renamed to ``out``. The
part folder is kept: a rerun of the same batch solves nothing and writes ``out`` again.

The settings record (:mod:`limbsim.studies.batch.record`) holds the batch's settings plus
``cases_sha256``, a digest of every case's key and input in case order: a rerun with other
settings, or other postures, loads or objectives, is refused, naming what changed
(``resume=False`` removes the parts and recomputes). Any worker that can reach the folder
writes there (a shared file system on a cluster); the calling process holds the output's lock
(:class:`~limbsim.output.files.OutputLock`) as for any batch.
"""

from __future__ import annotations

import csv
import hashlib
import io
import os
import platform
import re
import stat
import tempfile
import warnings
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, NamedTuple

import pandas as pd

from limbsim.studies.batch.record import BatchRecord, make_record, read_record, write_record
from limbsim.studies.executors import executor_died, run_in_order
from limbsim.output.files import OutputLock, refuse_link, remove_file
from limbsim.output.part_checksums import (CHECKSUM_SUFFIX, DamagedPart, DamagedPartWarning,
                                    read_verified, write_verified)
from limbsim.studies.batch.layout import _OPTIMAL, _fmt
from limbsim.studies.batch.run import _solve_chunk
from limbsim.studies.batch.sink import _table_from_results

__all__ = ["PARTS_SUFFIX", "PartDone", "part_dir", "solve_in_parts"]

PARTS_SUFFIX = ".parts"
"""The part folder of ``out`` is ``<out>.parts``."""

_PART = re.compile(r"^part-(\d+)-(\d+)\.parquet$")
_RECORD_NAME = "settings.json"


class PartDone(NamedTuple):
    """A task's acknowledgement: which cases it wrote, how many failed, and where it ran."""

    first: int
    n: int
    n_failed: int
    pid: int
    host: str


def part_dir(out: Path) -> Path:
    """The part folder of the results file ``out``: ``<out>.parts``."""
    return out.with_name(out.name + PARTS_SUFFIX)


def _part_name(first: int, n: int) -> str:
    return f"part-{first:09d}-{n:06d}.parquet"


def _solve_chunk_to_part(settings: Any, cases: list, folder: str, muscles: tuple[str, ...],
                         layout: Any) -> PartDone:
    """A task: solve the chunk with this process's solvers and write its part file."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    outcomes = _solve_chunk(settings, cases)
    table = _table_from_results(list(zip(cases, outcomes)), muscles, layout)
    first, n = cases[0].index, len(cases)
    pid, host = os.getpid(), platform.node()
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}),
                                           b"limbsim_chunk": f"{first},{n}".encode(),
                                           b"limbsim_pid": str(pid).encode(),
                                           b"limbsim_host": host.encode()})
    buffer = pa.BufferOutputStream()
    pq.write_table(arrow, buffer)
    # whole or absent (a temporary name, then os.replace), then its checksum file
    write_verified(Path(folder) / _part_name(first, n), buffer.getvalue().to_pybytes())
    return PartDone(first, n, sum(o.status != _OPTIMAL for o in outcomes), pid, host)


def cases_digest(cases: Iterable[Any], input_text: Callable[[Any], tuple[str, ...]]) -> str:
    """SHA-256 of every case's index, key and input, in case order."""
    digest = hashlib.sha256()
    for case in cases:
        digest.update(repr((case.index, case.key, input_text(case))).encode())
    return digest.hexdigest()


def _existing_parts(folder: Path) -> dict[int, tuple[int, Path]]:
    """first case -> (n cases, path) of the part files in ``folder``."""
    found = {}
    for f in folder.iterdir():
        m = _PART.match(f.name)
        if m:
            found[int(m.group(1))] = (int(m.group(2)), f)
    return found


def _prepare(folder: Path, out: Path, record: BatchRecord, resume: bool) -> None:
    """Check (resume) or start (fresh) the part folder; ValueError naming what changed."""
    refuse_link(folder, "The part folder")
    record_file = folder / _RECORD_NAME
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"The part folder {str(folder)!r} exists and is not a folder; move it "
                         f"away or choose another out.")
    if resume and folder.is_dir():
        old = read_record(record_file)
        if old is None:
            raise ValueError(f"The part folder {str(folder)!r} has no settings record "
                             f"({_RECORD_NAME}), so the settings of its parts are unknown; pass "
                             f"resume=False to recompute, or choose another out.")
        changed = old.differences(record)
        if changed:
            raise ValueError(f"The parts in {str(folder)!r} were made with other settings or "
                             f"cases than this batch: {'; '.join(changed)}. Resuming would mix "
                             f"the results of both; pass resume=False to recompute it with "
                             f"these settings, or choose another out.")
        return
    if resume and out.exists():
        raise ValueError(f"{str(out)!r} exists but has no part folder {str(folder)!r} (it was "
                         f"written without executor=); pass resume=False to recompute it on the "
                         f"executor, or choose another out.")
    remove_file(out, "out")
    if folder.is_dir():  # resume=False: only the files a batch writes there
        for f in folder.iterdir():
            if _PART.match(f.name.removesuffix(CHECKSUM_SUFFIX)) or f.name == _RECORD_NAME \
                    or f.name.endswith(".tmp"):
                f.unlink()
    folder.mkdir(exist_ok=True)
    write_record(record_file, record)


def _chunk_plan(n_total: int, size: int, have: dict[int, tuple[int, Path]]
                ) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """(kept parts, chunks to solve) as (first, n), together covering 0..n_total-1 once.

    A part is kept when it lies within the batch and overlaps no earlier kept part; the cases
    no kept part covers are cut into chunks of ``size`` (so a rerun with another chunk size
    keeps the earlier parts)."""
    kept, todo, at = [], [], 0
    for first in sorted(have):
        n = have[first][0]
        if first < at or n < 1 or first + n > n_total:
            continue
        todo.extend((a, min(size, first - a)) for a in range(at, first, size))
        kept.append((first, n))
        at = first + n
    todo.extend((a, min(size, n_total - a)) for a in range(at, n_total, size))
    return kept, todo


def _write_csv(table: pd.DataFrame, path: str, layout: Any) -> None:
    """The table as :func:`limbsim.studies.batch.study.solve_batch` writes a CSV (floats by repr)."""

    floats = [layout.schema[c] == "float64" for c in layout.columns]
    with open(path, "wb") as f:
        f.write(layout.header.encode())
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        for row in table.itertuples(index=False):
            writer.writerow(_fmt(v) if is_float else str(v) for v, is_float in zip(row, floats))
        f.write(buf.getvalue().encode())
        f.flush()
        os.fsync(f.fileno())


def _write_out(table: pd.DataFrame, out: Path, layout: Any) -> None:
    """``out`` written whole: a temporary file in its folder, then ``os.replace``."""
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=out.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # not mkstemp's private 0600
        if out.suffix.lower() == ".parquet":
            import pyarrow as pa  # noqa: PLC0415
            import pyarrow.parquet as pq  # noqa: PLC0415

            pq.write_table(pa.Table.from_pandas(table, preserve_index=False), tmp)
        else:
            _write_csv(table, tmp, layout)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return stat.S_IMODE(mask)


def _read_part(path: Path, layout: Any, n_rows: int) -> pd.DataFrame:
    """A part's table, from bytes that match its checksum file.

    Raises:
        DamagedPart: no checksum, a mismatch, or not the part's table (the message says why).
    """
    data = read_verified(path)  # the bytes checked are the bytes parsed
    try:
        table = pd.read_parquet(io.BytesIO(data)).astype(layout.schema)
    except Exception as e:  # noqa: BLE001  what pyarrow or pandas raise for a file they reject
        raise DamagedPart(f"{path.name} matches its checksum but is not a batch part "
                          f"({type(e).__name__})") from None
    if list(table.columns) != list(layout.columns) or len(table) != n_rows:
        raise DamagedPart(f"{path.name} holds {len(table)} rows of other columns than the "
                          f"{n_rows} of its chunk")
    return table


def _note_damaged(folder: Path, damaged: Sequence[str]) -> None:
    if damaged:
        shown = "; ".join(damaged[:3]) + (f"; and {len(damaged) - 3} more" if len(damaged) > 3
                                          else "")
        which = "its cases are" if len(damaged) == 1 else f"the cases of these {len(damaged)} are"
        warnings.warn(f"in {str(folder)!r}: {shown}; {which} solved again.", DamagedPartWarning,
                      stacklevel=3)


class PartsOutcome(NamedTuple):
    table: pd.DataFrame | None
    n_cases: int
    n_failed: int
    n_resumed: int
    n_retried: int
    submitted: int


def solve_in_parts(*, out: Path, executor: Executor, settings: Any, cases: Sequence[Any],
                   muscles: Sequence[str], layout: Any, record_settings: dict, backend: str,
                   input_text: Callable[[Any], tuple[str, ...]], size: int, in_flight: int,
                   resume: bool, keep_in_memory: bool, retried: frozenset[str],
                   died: Callable[[list, BaseException], BaseException],
                   progress: Callable[[int], None] = lambda n: None) -> PartsOutcome:
    """Solve ``cases`` (every case of the batch, in case order) into part files on
    ``executor`` and assemble ``out``; see the module docstring."""

    record = make_record({**record_settings,
                          "cases_sha256": cases_digest(cases, input_text)}, muscles, backend)
    folder = part_dir(out)
    lock = OutputLock(out).acquire()
    try:
        _prepare(folder, out, record, resume)
        have = _existing_parts(folder)
        kept, todo = _chunk_plan(len(cases), size, have)
        n_retried = 0
        k = max(1, len(muscles))
        damaged = []
        for first, n in list(kept):  # a damaged part, or one holding a case a retry can
            try:                     # change: solved again
                statuses = _read_part(have[first][1], layout, n * len(muscles))["status"]
            except DamagedPart as e:
                damaged.append(str(e))
                statuses = None
            if statuses is None or retried.intersection(statuses):
                kept.remove((first, n))
                todo.append((first, n))
                n_retried += 0 if statuses is None else n
        _note_damaged(folder, damaged)
        todo.sort()
        n_resumed = sum(n for _, n in kept)
        progress(n_resumed)
        tasks = ((settings, list(cases[a:a + n]), str(folder), tuple(muscles), layout)
                 for a, n in todo)
        solved = run_in_order(executor, _solve_chunk_to_part, tasks, in_flight)
        try:
            for args, future in solved:
                try:
                    done = future.result()
                except Exception as e:
                    if not executor_died(e):
                        raise
                    raise died(args[1], e) from e
                progress(done.n)
        finally:
            solved.close()
        # assemble: every chunk of the plan, in case order (stale overlapping parts ignored)
        plan = sorted(kept + todo)
        frames = []
        for a, n in plan:
            try:
                frames.append(_read_part(folder / _part_name(a, n), layout, n * len(muscles)))
            except (DamagedPart, FileNotFoundError) as e:
                why = str(e) if isinstance(e, DamagedPart) else f"{_part_name(a, n)} is missing"
                raise ValueError(f"in {str(folder)!r}: {why}, after this run had written or "
                                 f"checked it (another program changed the folder?); "
                                 f"{str(out)!r} was not written. Run the batch again to solve "
                                 f"that chunk anew.") from None
        table = (pd.concat(frames, ignore_index=True) if frames else
                 pd.DataFrame({c: pd.Series(dtype=t) for c, t in layout.schema.items()}))
        table = table.astype(layout.schema)
        _write_out(table, out, layout)
        n_failed = int((table["status"] != "OPTIMAL").sum()) // k
        return PartsOutcome(table if keep_in_memory else None, len(table) // k, n_failed,
                            n_resumed, n_retried, len(todo))
    finally:
        lock.release()
