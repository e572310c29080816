"""`limbsim map` under SIGKILL and Ctrl-C, in real subprocesses (each bounded in time): its
worker processes and multiprocessing's resource tracker end with it, and Ctrl-C prints one line,
from the parent, saying how many chunks are done and the exact command that resumes."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.cli import build_parser  # noqa: E402
from limbsim.cli.map import resume_command  # noqa: E402
from processes import alive as _alive
from processes import children as _children
from processes import wait_until as _wait_until

START_TIMEOUT_S = 180.0  # a child imports cvxpy and MuJoCo and starts 2 workers (~5-10 s alone;
                         # the test machine is shared)
EXIT_TIMEOUT_S = 60.0  # for processes to end after a signal (they should within seconds)
# 782 chunks of 20 cells: far too long to finish before the signal (tens of seconds)
MAP_ARGS = ["map", "effort", "--step", "0.01", "--chunk-cells", "20", "--no-progress"]

needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="lists child processes through Linux /proc")


def _command() -> list[str]:
    """The installed `limbsim` script beside this Python (as a user runs it), else -m."""
    script = Path(sys.executable).with_name("limbsim")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "limbsim.cli"]


def _start_map(out: Path, workers: int) -> subprocess.Popen:
    """The map in its own session (a signal to its process group reaches it and its workers,
    as Ctrl-C in a terminal does), once its first chunk is on disk."""
    parts = out / "effort.parts"
    proc = subprocess.Popen(
        [*_command(), *MAP_ARGS, "--out", str(out), "--workers", str(workers)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"})
    try:
        _wait_until(lambda: any(parts.glob("part-*.parquet.sha256")) or proc.poll() is not None,
                    START_TIMEOUT_S, "the first finished chunk")
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    assert proc.poll() is None, proc.communicate()
    return proc


def _end(proc: subprocess.Popen, children: list[int]) -> None:
    """Never leave a process behind, even when the test fails."""
    if proc.poll() is None:
        proc.kill()
        proc.communicate()
    for c in children:
        if _alive(c):
            os.kill(c, signal.SIGKILL)


@needs_proc
def test_sigkill_of_a_map_ends_its_workers_and_resource_tracker(tmp_path) -> None:
    proc = _start_map(tmp_path / "m", workers=2)
    children = _children(proc.pid)
    try:
        assert len(children) == 3, children  # two workers and multiprocessing's tracker
        proc.kill()
        proc.wait(timeout=EXIT_TIMEOUT_S)
        _wait_until(lambda: not any(_alive(c) for c in children), EXIT_TIMEOUT_S,
                    "the workers and the resource tracker to exit after their parent died")
    finally:
        _end(proc, children)


def _finished_chunks(out: Path) -> int:
    """Chunks whose part file matches its checksum (as a resume counts them)."""
    from limbsim.output.part_checksums import DamagedPart, read_verified

    n = 0
    for part in (out / "effort.parts").glob("part-*.parquet"):
        try:
            read_verified(part)
        except DamagedPart:
            continue
        n += 1
    return n


@needs_proc
@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_of_a_map_prints_one_line_with_the_chunks_done_and_the_resume_command(
        tmp_path, workers: int) -> None:
    out = tmp_path / "m"
    proc = _start_map(out, workers)
    children = _children(proc.pid)
    try:
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends on Ctrl-C
        _, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
        assert proc.returncode == 130, err
        lines = err.strip().splitlines()
        assert len(lines) == 1, err  # from the parent only: no worker speaks
        done = _finished_chunks(out)
        assert done >= 1
        command = shlex.join(["limbsim", "map", "effort", "--step", "0.01", "--workers",
                              str(workers), "--chunk-cells", "20", "--out", str(out)])
        assert lines[0] == (f"limbsim map: interrupted (Ctrl-C); {done} of 782 chunks are done "
                            f"(kept in {str(out / 'effort.parts')!r}); resume with: {command}")
        _wait_until(lambda: not any(_alive(c) for c in children), EXIT_TIMEOUT_S,
                    "the workers to exit after Ctrl-C")
    finally:
        _end(proc, children)


def test_the_resume_command_repeats_every_option_given_but_no_resume() -> None:
    argv = ["map", "strength", "--step", "0.0015", "--load", "30", "--direction", "1", "0",
            "-1", "--wrist-deg", "0", "20", "--x-range", "0", "0.5", "--balance", "elbow",
            "--workers", "3", "--chunk-cells", "90", "--out", "my maps/a", "--no-resume",
            "--no-progress"]
    args = build_parser().parse_args(argv)
    again = build_parser().parse_args(shlex.split(resume_command(args))[1:])
    for name in ("kind", "step", "load", "direction", "site", "wrist_deg", "x_range", "z_range",
                 "objective", "bounds", "balance", "workers", "scheduler", "chunk_cells", "out"):
        assert getattr(again, name) == getattr(args, name), name
    assert again.no_resume is False  # a resume must not discard the parts
    # the defaults are left out: the command stays short
    short = build_parser().parse_args(["map", "effort", "--out", "m"])
    assert resume_command(short) == "limbsim map effort --step 0.02 --out m"


def test_ctrl_c_in_the_api_says_how_many_chunks_are_kept(tmp_path, monkeypatch) -> None:
    """In process (workers=1): the third chunk is interrupted; two are kept, and the same call
    completes the map."""
    real = maps._map_chunk
    calls = []

    def interrupted(*args):
        calls.append(args[1])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(maps, "_map_chunk", interrupted)
    out = tmp_path / "m"
    with pytest.raises(maps.MapInterrupted) as info:
        maps.strength_map(0.1, out=out, chunk_cells=30, workers=1, progress=False)
    assert isinstance(info.value, KeyboardInterrupt)
    assert (info.value.chunks_done, info.value.chunks) == (2, 6)
    assert str(info.value) == (f"2 of 6 chunks are done and kept in "
                               f"{str(out / 'strength.parts')!r}; the same call computes the "
                               f"rest.")
    assert not list((out / "strength.parts").glob(".*.tmp"))  # no half-written part left
    monkeypatch.setattr(maps, "_map_chunk", real)
    ds = maps.strength_map(0.1, out=out, chunk_cells=30, workers=1, progress=False)
    assert ds.attrs["chunks_resumed"] == 2
