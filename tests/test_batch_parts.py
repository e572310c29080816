"""solve_batch(executor=, out=): each worker writes its chunk's part file; a rerun skips them.

The assembled table must equal a one-process run of the same cases and settings; the parts
must be written by the workers (their pid in the part's metadata); a rerun after losing a part
solves only that chunk; another setting on the same out is refused, naming it.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from limbsim.studies.batch.study import read_results, solve_batch

POSTURES = np.radians([[0, 90, 0], [0, 60, 10], [0, 120, -20], [10, 30, 0], [20, 100, 30]])
N_CASES = len(POSTURES) * 2 * 2
CHUNK = 3
FIRSTS = list(range(0, N_CASES, CHUNK))


def _batch(**kwargs):
    return solve_batch(POSTURES, loads=(0.0, 30.0), objectives=("F02", "F01"), progress=False,
                       **kwargs)


@pytest.fixture(scope="module")
def one_process(tmp_path_factory) -> tuple[pd.DataFrame, bytes]:
    out = tmp_path_factory.mktemp("one") / "one.csv"
    return _batch(out=out).table, out.read_bytes()


class Counting(Executor):
    """A thread pool that records the first case of every chunk submitted to it."""

    def __init__(self, workers: int = 2) -> None:
        self._pool = ThreadPoolExecutor(max_workers=workers)
        self.firsts: list[int] = []
        self._lock = threading.Lock()

    def submit(self, fn, *args, **kwargs):
        with self._lock:
            self.firsts.append(args[1][0].index)
        return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, **kwargs):
        self._pool.shutdown(wait=wait)


def _parts(out: Path) -> list[Path]:
    return sorted(out.with_name(out.name + ".parts").glob("part-*.parquet"))


def _meta(part: Path) -> dict[bytes, bytes]:
    return pq.read_schema(part).metadata


def test_a_thread_pool_writes_one_part_per_chunk_and_the_table_equals_one_process(
        tmp_path: Path, one_process) -> None:
    table, text = one_process
    out = tmp_path / "r.csv"
    with ThreadPoolExecutor(max_workers=2) as pool:
        result = _batch(executor=pool, chunk_size=CHUNK, out=out)
    pd.testing.assert_frame_equal(result.table, table, check_exact=True)
    assert out.read_bytes() == text  # the file is the one a single process writes
    parts = _parts(out)
    assert [p.name for p in parts] == [f"part-{a:09d}-{min(CHUNK, N_CASES - a):06d}.parquet"
                                       for a in FIRSTS]
    k = len(result.muscle_names)
    assert len(table) == N_CASES * k
    for part, first in zip(parts, FIRSTS):  # each part holds exactly its chunk's rows
        rows = pd.read_parquet(part)
        n = min(CHUNK, N_CASES - first)
        expected = table.iloc[first * k:(first + n) * k].reset_index(drop=True)
        pd.testing.assert_frame_equal(rows.astype(table.dtypes.to_dict()), expected,
                                      check_exact=True)
        assert _meta(part)[b"limbsim_chunk"] == f"{first},{n}".encode()
    assert result.n_cases == N_CASES and result.n_resumed == 0


def test_a_process_pool_parts_are_written_by_its_workers_and_parquet_out_equals(
        tmp_path: Path, one_process) -> None:
    table, _ = one_process
    out = tmp_path / "r.parquet"
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        result = _batch(executor=pool, chunk_size=CHUNK, out=out)
        pids = {p.pid for p in pool._processes.values()}
    pd.testing.assert_frame_equal(result.table, table, check_exact=True)
    pd.testing.assert_frame_equal(read_results(out), table, check_exact=True)
    writers = {int(_meta(p)[b"limbsim_pid"]) for p in _parts(out)}
    assert writers and writers <= pids and os.getpid() not in writers


def test_a_rerun_after_deleting_one_part_solves_only_that_chunk(tmp_path: Path,
                                                               one_process) -> None:
    table, text = one_process
    out = tmp_path / "r.csv"
    first = Counting()
    _batch(executor=first, chunk_size=CHUNK, out=out)
    assert sorted(first.firsts) == FIRSTS
    _parts(out)[2].unlink()
    out.unlink()
    second = Counting()
    rerun = _batch(executor=second, chunk_size=CHUNK, out=out)
    assert second.firsts == [FIRSTS[2]]
    assert rerun.n_resumed == N_CASES - CHUNK
    pd.testing.assert_frame_equal(rerun.table, table, check_exact=True)
    assert out.read_bytes() == text
    third = Counting()  # everything there: nothing solved, out written again
    again = _batch(executor=third, chunk_size=CHUNK, out=out)
    assert third.firsts == [] and again.n_resumed == N_CASES
    for c in (first, second, third):
        c.shutdown()


def test_a_rerun_with_another_chunk_size_keeps_the_parts(tmp_path: Path, one_process) -> None:
    table, _ = one_process
    out = tmp_path / "r.csv"
    with ThreadPoolExecutor(max_workers=2) as pool:
        _batch(executor=pool, chunk_size=CHUNK, out=out)
    _parts(out)[0].unlink()  # cases 0..2 lost
    counting = Counting()
    rerun = _batch(executor=counting, chunk_size=2, out=out)
    counting.shutdown()
    assert sorted(counting.firsts) == [0, 2]  # the gap, in chunks of two
    pd.testing.assert_frame_equal(rerun.table, table, check_exact=True)


def test_another_setting_on_the_same_out_is_refused_naming_it(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    with ThreadPoolExecutor(max_workers=2) as pool:
        _batch(executor=pool, chunk_size=CHUNK, out=out)
        before = {p.name: p.read_bytes() for p in _parts(out)}
        with pytest.raises(ValueError, match="other settings.*bounds: 'paper' in the file, "
                                             "'physiological' now"):
            _batch(executor=pool, chunk_size=CHUNK, out=out, bounds="physiological")
        with pytest.raises(ValueError, match="cases_sha256"):  # other postures, same ids
            solve_batch(POSTURES + 0.01, loads=(0.0, 30.0), objectives=("F02", "F01"),
                        progress=False, executor=pool, chunk_size=CHUNK, out=out)
        assert {p.name: p.read_bytes() for p in _parts(out)} == before  # nothing touched
        fresh = _batch(executor=pool, chunk_size=CHUNK, out=out, bounds="physiological",
                       resume=False)
    assert fresh.n_resumed == 0 and (fresh.table["status"] == "OPTIMAL").any()


def test_an_out_written_without_executor_is_not_taken_over(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    _batch(out=out)
    with ThreadPoolExecutor(max_workers=1) as pool:
        with pytest.raises(ValueError, match="has no part folder.*resume=False"):
            _batch(executor=pool, out=out)


def test_a_dask_local_cluster_writes_the_parts_and_equals_one_process(
        dask_executor, tmp_path: Path, one_process) -> None:
    table, text = one_process
    out = tmp_path / "r.csv"
    result = _batch(executor=dask_executor, chunk_size=CHUNK, out=out)
    pd.testing.assert_frame_equal(result.table, table, check_exact=True)
    assert out.read_bytes() == text
    writers = {int(_meta(p)[b"limbsim_pid"]) for p in _parts(out)}
    assert len(_parts(out)) == len(FIRSTS) and os.getpid() not in writers


def test_a_generic_model_batch_in_parts_equals_one_process(tmp_path: Path) -> None:
    from test_batch_any_model import SLED_XML, _postures

    model = tmp_path / "sled.xml"
    model.write_text(SLED_XML)
    kwargs = dict(model=model, load_site="palm", objectives=("F02", "F01"), progress=False)
    one = solve_batch(_postures(), out=tmp_path / "one.csv", **kwargs)
    with ThreadPoolExecutor(max_workers=2) as pool:
        parts = solve_batch(_postures(), executor=pool, chunk_size=2, out=tmp_path / "r.csv",
                            **kwargs)
    pd.testing.assert_frame_equal(parts.table, one.table, check_exact=True)
    assert (tmp_path / "r.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()
    assert len(_parts(tmp_path / "r.csv")) == 3  # 6 cases in chunks of 2
