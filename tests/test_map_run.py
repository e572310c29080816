"""How a map runs: its progress bar, the counts its MapIncompleteError gives, the grid size it
refuses before allocating, and workers= (1: in this process, no pool)."""

from __future__ import annotations

import re
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import numpy as np
import pytest

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.cli import main  # noqa: E402

STEP = 0.1  # 13 x 13 cells
CHUNK_CELLS = 30  # 6 chunks
CLI = ["map", "strength", "--step", str(STEP), "--chunk-cells", str(CHUNK_CELLS), "--workers",
       "1"]


# --------------------------------------------------------------------------- progress


def test_the_command_line_shows_a_progress_bar_of_the_chunks_on_stderr(tmp_path, capsys):
    assert main([*CLI, "--out", str(tmp_path / "a"), "--progress"]) == 0
    captured = capsys.readouterr()
    assert "limbsim map strength" in captured.err and re.search(r"\d/6 \[", captured.err), \
        captured.err
    assert "chunk" in captured.err
    assert "limbsim map strength" not in captured.out  # stdout keeps only the summary
    assert main([*CLI, "--out", str(tmp_path / "b"), "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


def test_the_api_shows_the_bar_when_asked_and_a_resume_starts_it_at_the_chunks_kept(
        tmp_path, capsys):
    maps.strength_map(STEP, out=tmp_path, chunk_cells=CHUNK_CELLS, workers=1, progress=True)
    assert re.search(r" 0/6 \[", capsys.readouterr().err)
    maps.strength_map(STEP, out=tmp_path, chunk_cells=CHUNK_CELLS, workers=1, progress=True)
    err = capsys.readouterr().err
    assert re.search(r" 6/6 \[", err) and not re.search(r" 0/6 \[", err), err
    maps.strength_map(STEP, out=tmp_path, chunk_cells=CHUNK_CELLS, workers=1, progress=False)
    assert capsys.readouterr().err == ""
    with pytest.raises(ValueError, match="progress must be True, False or None"):
        maps.strength_map(STEP, workers=1, progress="yes")


# --------------------------------------------------------------------------- counts


class _WritesThenFails(Executor):
    """Runs each task in this thread; for the chunks in ``fail_after`` the task runs (its part
    is written) and then the future fails as if the worker died before it answered; the
    chunks in ``fail_before`` fail without running; the rest run."""

    def __init__(self, fail_after=(), fail_before=()):
        self.fail_after, self.fail_before = set(fail_after), set(fail_before)

    def submit(self, fn, *args, **kwargs):
        f = Future()
        k = args[1]
        if k not in self.fail_before:
            value = fn(*args, **kwargs)
        if k in self.fail_after or k in self.fail_before:
            from concurrent.futures.process import BrokenProcessPool

            f.set_exception(BrokenProcessPool(f"worker of chunk {k} died"))
        else:
            f.set_result(value)
        return f


def _numbers(message: str) -> tuple[int, int, int]:
    missing, total = map(int, re.search(r"(\d+) of (\d+) chunks did not finish",
                                        message).groups())
    finished = int(re.search(r"the (\d+) finished", message).group(1))
    return missing, total, finished


def test_the_counts_of_a_map_incomplete_error_add_up_to_the_chunks_on_disk(tmp_path):
    out = tmp_path / "m"
    ex = _WritesThenFails(fail_after={1, 4}, fail_before={2, 3})  # 1, 4 are kept on disk
    with pytest.raises(maps.MapIncompleteError) as info:
        maps.strength_map(STEP, executor=ex, out=out, chunk_cells=CHUNK_CELLS, progress=False)
    missing, total, finished = _numbers(str(info.value))
    on_disk = len(list((out / "strength.parts").glob("part-*.parquet")))
    assert (missing, total, finished) == (2, 6, 4) == (6 - on_disk, 6, on_disk)
    assert "BrokenProcessPool" in str(info.value) and "run the same call again" in str(info.value)
    # a rerun after an earlier run says how many of the finished came from it
    with pytest.raises(maps.MapIncompleteError) as info:
        maps.strength_map(STEP, executor=_WritesThenFails(fail_before={3}), out=out,
                          chunk_cells=CHUNK_CELLS, progress=False)
    assert _numbers(str(info.value)) == (1, 6, 5)
    assert "(4 of them from an earlier run)" in str(info.value)


def test_a_run_whose_failing_futures_had_written_every_part_is_complete(tmp_path):
    """A future that fails after its chunk's part was written leaves nothing to compute."""
    ex = _WritesThenFails(fail_after={0, 5})
    ds = maps.strength_map(STEP, executor=ex, out=tmp_path, chunk_cells=CHUNK_CELLS,
                           progress=False)
    with ThreadPoolExecutor(1) as one:
        clean = maps.strength_map(STEP, executor=one, chunk_cells=CHUNK_CELLS, progress=False)
    xr.testing.assert_equal(ds.drop_attrs(), clean.drop_attrs())


def test_without_an_out_folder_the_counts_add_up_too():
    with pytest.raises(maps.MapIncompleteError) as info:
        maps.strength_map(STEP, executor=_WritesThenFails(fail_before={0, 2, 5}),
                          chunk_cells=CHUNK_CELLS, progress=False)
    assert re.search(r"^3 of 6 chunks did not finish .*; nothing was kept", str(info.value))


# --------------------------------------------------------------------------- the grid's size


def test_a_grid_over_the_cell_limit_is_refused_before_allocating_naming_a_step_that_fits(
        monkeypatch):
    import numpy

    asked = []
    real_arange = numpy.arange
    monkeypatch.setattr(numpy, "arange", lambda *a, **k: asked.append(a) or real_arange(*a, **k))
    with pytest.raises(ValueError) as info:
        maps.strength_map(1e-5, workers=1)
    monkeypatch.setattr(numpy, "arange", real_arange)
    assert not [a for a in asked if a and abs(a[-1]) > 1e5]  # no grid axis was built
    message = str(info.value)
    cells = int(re.search(r"grid of ([\d,]+) cells", message).group(1).replace(",", ""))
    fits = float(re.search(r"a step of at least ([\d.e-]+) m", message).group(1))
    assert f"{maps.MAX_CELLS:,}" in message and "limbsim.studies.maps.study.MAX_CELLS" in message
    x, z = maps.map_grid(fits)  # the step named fits
    assert len(x) * len(z) <= maps.MAX_CELLS < cells
    assert cells == int(np.prod([2 * np.floor(r / 1e-5 + 1e-9) + 1 for r in
                                 [_reach()] * 2]))
    # and it is the smallest such step of two significant digits
    smaller = float(f"{fits:.2g}") - 10 ** (np.floor(np.log10(fits)) - 1)
    xs, zs = _cells(smaller)
    assert xs * zs > maps.MAX_CELLS


def _reach() -> float:
    import limbsim
    from limbsim.ik import ArmIK

    return ArmIK(limbsim.load_model(), "hand_end").reach_m(0.0)[1]


def _cells(step: float) -> tuple[int, int]:
    n = 2 * int(np.floor(_reach() / step + 1e-9)) + 1
    return n, n


def test_the_limit_applies_to_a_given_extent_and_can_be_raised(monkeypatch):
    with pytest.raises(ValueError, match=r"grid of 300,040,001 cells"):
        maps.map_grid(1e-5, x_m=(0.0, 0.3), z_m=(0.0, 0.1))
    monkeypatch.setattr(maps, "MAX_CELLS", 20)
    with pytest.raises(ValueError, match=r"more than the limit of 20 .*at least 0\.051 m"):
        maps.map_grid(0.05, x_m=(0.0, 0.3), z_m=(0.0, 0.1))  # 7 x 3 = 21 cells
    x, z = maps.map_grid(0.051, x_m=(0.0, 0.3), z_m=(0.0, 0.1))
    assert len(x) * len(z) == 6 * 2


def test_the_command_line_refuses_the_step_in_one_line(tmp_path, capsys):
    assert main(["map", "strength", "--step", "1e-5", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("limbsim map: error: step 1e-05 m gives a grid of") and \
        "Traceback" not in err and len(err.strip().splitlines()) == 1


# --------------------------------------------------------------------------- workers


def test_workers_one_computes_in_this_process_with_no_pool(monkeypatch):
    import limbsim.studies.own_pool as own_pool

    def no_pool(*args, **kwargs):
        raise AssertionError("workers=1 started a process pool")

    monkeypatch.setattr(maps, "own_process_pool", no_pool)
    monkeypatch.setattr(own_pool, "own_process_pool", no_pool)
    ds = maps.strength_map(STEP, workers=1, chunk_cells=CHUNK_CELLS, progress=False)
    with ThreadPoolExecutor(1) as one:
        clean = maps.strength_map(STEP, executor=one, chunk_cells=CHUNK_CELLS, progress=False)
    xr.testing.assert_equal(ds.drop_attrs(), clean.drop_attrs())


@pytest.mark.parametrize("kwargs, match", [
    (dict(workers=0), "workers must be an integer >= 1"),
    (dict(workers=True), "workers must be an integer >= 1"),
    (dict(workers=2.0), "workers must be an integer >= 1"),
    (dict(workers=2, executor=ThreadPoolExecutor(1)), "executor= or workers=, not both"),
    (dict(chunk_cells=0), "chunk_cells must be a positive integer"),
])
def test_bad_run_options_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        maps.strength_map(STEP, **kwargs)
