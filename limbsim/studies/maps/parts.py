"""A map's chunks on disk and on executors: part files, their checks, resume, the run loop.

:mod:`limbsim.studies.maps.study` cuts a map's cells into chunks; this module runs them and keeps them. With an
out folder each chunk is one Parquet part file ``<out>/<kind>.parts/part-<k>.parquet`` (its
metadata names the map's settings and the chunk) and its checksum file
``part-<k>.parquet.sha256`` (:mod:`limbsim.output.part_checksums`), written by the task that solved
it. The folder's ``settings.json`` records the settings and the grid; a resume of other
settings is refused naming what changed. A resume trusts a part only when its bytes match its
checksum and it holds this map's settings, this chunk and exactly its cells; any other part is
computed again, and one :class:`~limbsim.output.part_checksums.DamagedPartWarning` names them.

:class:`ChunkRun` sends the chunks to be solved: in the calling process (no pool at all), or to
an executor (limbsim's own pool, :mod:`limbsim.studies.own_pool`, or the caller's), with a progress bar,
and knows which chunks finished (the verified parts on disk, or the arrays merged).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.studies.executors import check_executor, executor_died
from limbsim.output.part_checksums import DamagedPart, DamagedPartWarning, read_verified, write_verified

__all__ = ["ChunkRun", "available_cores", "check_run_options", "finished_chunks", "grid_key",
           "note_damaged", "part_name", "prepare_out", "read_part", "write_part"]


def part_name(index: int) -> str:
    return f"part-{index:06d}.parquet"


def write_part(part_dir: Path, settings: Any, index: int, values: dict[str, np.ndarray]
               ) -> None:
    """Chunk ``index``'s arrays (with their ``cell`` indices) as its part file, whole or absent,
    then its checksum file; the Parquet metadata records the map's settings and the chunk."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    table = pa.table(values).replace_schema_metadata({"limbsim_map": settings.key(),
                                                      "chunk": str(index)})
    buffer = pa.BufferOutputStream()
    pq.write_table(table, buffer)
    write_verified(Path(part_dir) / part_name(index), buffer.getvalue().to_pybytes())


def read_part(part_dir: Path, settings: Any, index: int, first: int, stop: int
               ) -> dict[str, np.ndarray]:
    """The arrays of chunk ``index`` (cells ``first..stop-1``) from its part file, checked
    against its checksum, the map's settings and the chunk's cells.

    Raises:
        DamagedPart: the part cannot be trusted (the message says why).
        FileNotFoundError: there is no part.
    """
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.parquet as pq  # noqa: PLC0415

    name = part_name(index)
    data = read_verified(part_dir / name)  # the bytes checked are the bytes parsed
    try:
        table = pq.read_table(pa.BufferReader(data))
        meta = table.schema.metadata or {}
        cells = table.column("cell").to_numpy()
    except Exception as e:  # noqa: BLE001  pyarrow's errors of a file it cannot read
        raise DamagedPart(f"{name} matches its checksum but is not a map part "
                          f"({type(e).__name__})") from None
    if meta.get(b"limbsim_map", b"").decode() != settings.key() \
            or meta.get(b"chunk", b"").decode() != str(index):
        raise DamagedPart(f"{name} holds a part of another map or chunk")
    if not np.array_equal(cells, np.arange(first, stop)):
        raise DamagedPart(f"{name} holds other cells than chunk {index} ({first}..{stop - 1})")
    return {name: table.column(name).to_numpy() for name in table.column_names}


def grid_key(x: np.ndarray, z: np.ndarray, chunk_cells: int) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(z, dtype=np.float64).tobytes())
    h.update(str(chunk_cells).encode())
    return h.hexdigest()


def prepare_out(out: Path, settings: Any, grid: str, resume: bool) -> Path:
    """The parts folder of ``out``, checked against (or recording) the settings."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"out={str(out)!r} is a file; give a folder for the map's files (it is "
                         f"created if missing).")
    parts = out / f"{settings.kind}.parts"
    parts.mkdir(parents=True, exist_ok=True)
    manifest = parts / "settings.json"
    wanted = {"settings": json.loads(settings.key()), "grid": grid}
    if not resume:
        for f in parts.glob("part-*.parquet*"):  # the parts and their checksum files
            f.unlink()
    elif manifest.exists():
        have = json.loads(manifest.read_text(encoding="utf-8"))
        if have != wanted:
            old, new = have.get("settings", {}), wanted["settings"]
            changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
            if have.get("grid") != grid:
                changed.append("grid (step, extent or chunk_cells)")
            raise ValueError(
                f"{str(parts)!r} holds part files of a map with other settings (changed: "
                f"{', '.join(changed)}); give another out folder, or resume=False "
                f"(--no-resume) to discard them.")
    tmp = manifest.with_name(".settings.json.tmp")
    tmp.write_text(json.dumps(wanted, indent=1), encoding="utf-8")
    os.replace(tmp, manifest)
    return parts


def finished_chunks(parts: Path, settings: Any, starts: Sequence[int], n: int
                     ) -> tuple[set[int], list[str]]:
    """(the chunks whose part files are whole and this map's, what is wrong with the others
    that exist), reading each part once (one in memory at a time)."""
    done, damaged = set(), []
    for k, first in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else n
        try:
            read_part(parts, settings, k, first, stop)
        except FileNotFoundError:
            continue
        except DamagedPart as e:
            damaged.append(str(e))
            continue
        done.add(k)
    return done, damaged


def note_damaged(parts: Path, damaged: Sequence[str]) -> None:
    """One :class:`~limbsim.output.part_checksums.DamagedPartWarning` naming the parts recomputed."""
    if not damaged:
        return
    shown = "; ".join(damaged[:3]) + (f"; and {len(damaged) - 3} more" if len(damaged) > 3
                                      else "")
    which = "it is" if len(damaged) == 1 else f"these {len(damaged)} chunks are"
    warnings.warn(f"in {str(parts)!r}: {shown}; {which} computed again.", DamagedPartWarning,
                  stacklevel=4)


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def check_run_options(executor: Any, workers: Any, chunk_cells: Any, progress: Any) -> None:
    if not (isinstance(chunk_cells, (int, np.integer)) and not isinstance(chunk_cells, bool)
            and chunk_cells >= 1):
        raise ValueError(f"chunk_cells must be a positive integer; got {chunk_cells!r}.")
    if executor is not None:
        check_executor(executor)
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) \
                or workers < 1:
            raise ValueError(f"workers must be an integer >= 1 (1 computes in this process); "
                             f"got {workers!r}.")
        if executor is not None:
            raise ValueError("Give executor= or workers=, not both: workers= sizes limbsim's "
                             "own process pool, which an executor replaces.")
    if progress is not None and not isinstance(progress, bool):
        raise ValueError(f"progress must be True, False or None (on a terminal); got "
                         f"{progress!r}.")


class ChunkRun:
    """The chunks of one map sent to be solved: in this process, or on an executor.

    Args:
        task: ``task(settings, k, x, z, cells, part_dir)``, a module-level function (executors
            pickle it by name): writes chunk ``k``'s part and returns its number of cells, or,
            without ``part_dir``, returns its arrays, which go to ``merger.add``.
        settings: the map's settings (hashable; ``key()`` is recorded in the parts).
        flat_x, flat_z: (n,) the cells' positions, m.
        starts: the first cell of each chunk.
        n: cells.
        part_dir: the parts folder, or None (the arrays come back).
        merger: where arrays that come back go (``add(arrays)``).
    """

    def __init__(self, task: Callable[..., Any], settings: Any, flat_x: np.ndarray,
                 flat_z: np.ndarray, starts: Sequence[int], n: int, part_dir: Path | None,
                 merger: Any) -> None:
        self.task = task
        self.settings, self.flat_x, self.flat_z = settings, flat_x, flat_z
        self.starts, self.n, self.part_dir, self.merger = starts, n, part_dir, merger
        self.errors: list[str] = []
        self.died = False  # a worker or the executor was lost (not a task's own error)
        self.merged: set[int] = set()  # chunks whose arrays came back (no out folder)

    def args(self, k: int) -> tuple:
        a = self.starts[k]
        b = self.starts[k + 1] if k + 1 < len(self.starts) else self.n
        return (self.settings, k, self.flat_x[a:b], self.flat_z[a:b], np.arange(a, b),
                None if self.part_dir is None else str(self.part_dir))

    def _took(self, k: int, value: Any, bar: Any) -> None:
        if isinstance(value, dict):  # no out folder: merged as it arrives
            self.merger.add(value)
            self.merged.add(k)
        bar.update(1)

    def in_process(self, todo: Sequence[int], bar: Any) -> None:
        for k in todo:
            try:
                value = self.task(*self.args(k))
            except Exception as e:  # noqa: BLE001  as on a worker: the other chunks go on
                self.errors.append(f"chunk {k}: {type(e).__name__}: {e}")
                continue
            self._took(k, value, bar)

    def on(self, executor: Executor, todo: Sequence[int], bar: Any,
           starting: Any = contextlib.nullcontext) -> None:
        futures: dict[Future, int] = {}
        try:
            with starting():  # limbsim's own pool starts its workers on these submissions
                for k in todo:
                    try:
                        futures[executor.submit(self.task, *self.args(k))] = k
                    except Exception as e:  # noqa: BLE001  an executor shut down or broken
                        self.errors.append(f"chunk {k}: {type(e).__name__}: {e}")
                        self.died = self.died or executor_died(e)
            for fut in as_completed(futures):
                k = futures[fut]
                try:
                    value = fut.result()
                except Exception as e:  # noqa: BLE001  a worker died or the executor broke
                    self.errors.append(f"chunk {k}: {type(e).__name__}: {e}")
                    self.died = self.died or executor_died(e)
                    continue
                self._took(k, value, bar)
                del value
        finally:
            for fut in futures:  # on Ctrl-C or an error: the chunks not started are dropped
                fut.cancel()

    def finished(self) -> set[int]:
        """The chunks that are done: whole part files, or (no out folder) arrays merged."""
        if self.part_dir is None:
            return set(self.merged)
        return finished_chunks(self.part_dir, self.settings, self.starts, self.n)[0]
