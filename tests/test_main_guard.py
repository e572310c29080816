"""A script that starts limbsim's own worker processes outside `if __name__ == "__main__":`
gets one clear error before any worker starts (limbsim.studies.own_pool), not a pool that breaks with
multiprocessing's "bootstrapping phase" traceback in every worker; with the guard, or with
workers=1, the same script works. Real scripts in subprocesses, each bounded in time."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from limbsim.studies.own_pool import _is_main_test, unguarded_main_call

RUN_TIMEOUT_S = 300.0  # a script imports limbsim (cvxpy, MuJoCo) and may start 2 workers

MAP = "maps.strength_map(0.1, chunk_cells=40{extra})"  # 13 x 13 cells, 5 chunks: a pool


def _run(tmp_path: Path, body: str) -> subprocess.CompletedProcess:
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(body), encoding="utf-8")
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S, cwd=tmp_path,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})


def _needs_two_cores():
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one core: the default map runs in process and starts no pool")


def test_an_unguarded_map_call_says_to_add_the_guard_before_any_worker_starts(tmp_path):
    _needs_two_cores()
    done = _run(tmp_path, f"""
        from limbsim.studies.maps import study as maps
        ds = {MAP.format(extra='')}
        print("done")
    """)
    assert done.returncode == 1 and "done" not in done.stdout
    err = done.stderr
    assert err.count("Traceback") == 1, err  # this process only: no worker ever started
    last = err.strip().splitlines()[-1]
    assert last.startswith("limbsim.studies.own_pool.MainNotGuardedError: maps.strength_map would "
                           "start worker processes"), err
    assert f"{str(tmp_path / 'script.py')!r} (line 3)" in last
    assert 'under `if __name__ == "__main__":`' in last and "workers=1" in last
    assert "bootstrapping" not in err and "BrokenProcessPool" not in err


@pytest.mark.parametrize("script", [
    f"""
        from limbsim.studies.maps import study as maps
        if __name__ == "__main__":
            ds = {MAP.format(extra='')}
            print(int((ds.status == 0).sum()), "cells held")
    """,
    f"""
        from limbsim.studies.maps import study as maps
        ds = {MAP.format(extra=', workers=1')}  # in this process: no guard needed
        print(int((ds.status == 0).sum()), "cells held")
    """,
], ids=["guarded", "workers=1"])
def test_the_same_map_runs_under_the_guard_or_in_process(tmp_path, script):
    done = _run(tmp_path, script)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[1:] == ["cells", "held"] and int(done.stdout.split()[0]) > 10
    assert "Traceback" not in done.stderr


def test_a_worker_that_starts_the_map_again_says_why_and_the_parent_names_the_guard(tmp_path):
    """Were the check in the calling process to miss the call (here it is switched off), each
    worker refuses while it starts, naming the guard, and the parent's error names it too."""
    _needs_two_cores()
    done = _run(tmp_path, f"""
        import limbsim.studies.own_pool
        limbsim.studies.own_pool.unguarded_main_call = lambda *args: None
        from limbsim.studies.maps import study as maps
        ds = {MAP.format(extra='')}
    """)
    assert done.returncode == 1
    err = done.stderr
    assert ("maps.strength_map was called while this worker process was starting" in err), err
    last = err.strip().splitlines()[-1]
    assert last.startswith("limbsim.studies.maps.study.MapIncompleteError: 5 of 5 chunks did not finish"), err
    assert '`if __name__ == "__main__":`' in last and "workers=1" in last


def test_an_unguarded_parallel_batch_says_so_naming_processes_1(tmp_path):
    _needs_two_cores()
    done = _run(tmp_path, """
        from limbsim.studies.batch.study import solve_batch
        solve_batch([[0.0, 1.0, 0.0], [0.0, 1.2, 0.1]], processes=2, chunk_size=1,
                    progress=False)
    """)
    assert done.returncode == 1
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("limbsim.studies.own_pool.MainNotGuardedError: solve_batch would start"), \
        done.stderr
    assert "processes=1" in last and "bootstrapping" not in done.stderr


# --------------------------------------------------------------------------- the check itself


@pytest.mark.parametrize("test, guarded", [
    ('__name__ == "__main__"', True),
    ("'__main__' == __name__", True),
    ('__name__ != "__main__"', False),
    ('__name__ == "__mp_main__"', False),
    ('name == "__main__"', False),
    ('__name__ == "__main__" and x', False),
])
def test_the_main_test_is_recognised_either_way_round(test, guarded):
    assert _is_main_test(ast.parse(test, mode="eval").body) is guarded


def test_a_call_in_the_else_branch_of_the_guard_is_unguarded(tmp_path, monkeypatch):
    """Only the guard's body is safe; a stack whose top-level frame is at a line of the else
    branch (as spawn's worker would run it) is found."""
    source = textwrap.dedent("""\
        import sys
        if __name__ == "__main__":
            pass
        else:
            found = check()
        guarded_line = 0
    """)
    path = tmp_path / "fake_main.py"
    path.write_text(source)
    module = type(sys)("__main__")
    module.__file__ = str(path)
    found = {}

    def check():
        found["where"] = unguarded_main_call(sys._getframe(1))

    module.__dict__.update(check=check, __name__="__mp_main__")  # the else runs, as in a worker
    monkeypatch.setitem(sys.modules, "__main__", module)
    exec(compile(source, str(path), "exec"), module.__dict__)
    assert found["where"] == (str(path), 5)
