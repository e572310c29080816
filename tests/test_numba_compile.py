"""The numba kernels say when they compile, and compile only when a single posture needs them
(issue #20 item 5.2: a silent 17 s first run).

No test times anything: the cold compile is only started (a subprocess with an empty
``NUMBA_CACHE_DIR``), until its line on stderr appears, and then stopped.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import limbsim
import limbsim.solve.fast_one as fast_one
from limbsim.statics.batched import FastSharing, FastStatics, PointLoadArray
from limbsim.sharing import ForceSharingProblem

pytest.importorskip("numba", reason="numba not installed (the `numba` extra)")

LOAD_KERNELS = "import limbsim.solve.fast_one as f; f.kernels()"
MARKER = "compiling the fast backend's numba kernels"
WAIT_S = 600  # a bound on the import and the start of the compile, not a timing


def _environment(**extra: str) -> dict[str, str]:
    env = dict(os.environ, LIMBSIM_NUMBA="1", **extra)
    env.pop("NUMBA_DISABLE_JIT", None)
    return env


def test_a_cold_cache_says_it_compiles_before_it_starts(tmp_path):
    cache = tmp_path / "numba-cache"
    process = subprocess.Popen([sys.executable, "-c", LOAD_KERNELS], stderr=subprocess.PIPE,
                               stdout=subprocess.DEVNULL, text=True,
                               env=_environment(NUMBA_CACHE_DIR=str(cache)))
    lines: list[str] = []
    done = threading.Event()  # the line came, or stderr closed (the process ended)

    def read() -> None:
        try:
            for line in process.stderr:
                lines.append(line)
                if MARKER in line:
                    return
        finally:
            done.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        done.wait(WAIT_S)
    finally:
        process.kill()
        process.wait()
    said = [line for line in lines if MARKER in line]
    assert len(said) == 1, "".join(lines)
    assert str(cache) in said[0]  # where the compiled code goes
    assert "LIMBSIM_NUMBA=0" in said[0]  # and how to do without


def test_a_warm_cache_loads_silently(monkeypatch):
    monkeypatch.setenv("LIMBSIM_NUMBA", "1")
    assert fast_one.kernels() is not None  # this process filled (or loaded) the cache
    done = subprocess.run([sys.executable, "-c", LOAD_KERNELS], capture_output=True, text=True,
                          env=_environment(), timeout=WAIT_S)
    assert done.returncode == 0, done.stderr
    assert MARKER not in done.stderr


def test_a_fast_sharing_loads_the_kernels_once_for_batches_and_single_postures(monkeypatch):
    """FastSharing loads the kernels when first asked to solve (a batch or one posture, both
    run the compiled dual Newton), not when built, and once."""
    calls = []
    real = fast_one.kernels
    monkeypatch.setattr(fast_one, "kernels", lambda: calls.append(1) or real())
    model = limbsim.load_model()
    q = np.radians([[0.0, 90.0, 0.0], [30.0, 60.0, 0.0]])
    st = FastStatics(model).compute(q, [PointLoadArray.downward(np.full(2, 10.0))])
    problem = ForceSharingProblem(muscle_names=model.muscle_names, joint_names=("elbow", "wrist"),
                                  fmax_N=model.muscle_parameters.fmax_N, pcsa_m2=model.muscle_parameters.pcsa_m2,
                                  objective="F02")
    fs = FastSharing(problem)
    assert calls == []
    batch = fs.solve_batch(st.moment_arms_m[:, 1:], st.required_torque_Nm[:, 1:])
    assert batch.success.all() and calls == [1]
    one = fs.solve(st.moment_arms_m[0, 1:], st.required_torque_Nm[0, 1:])
    assert one.success
    fs.solve_batch(st.moment_arms_m[:, 1:], st.required_torque_Nm[:, 1:])
    assert calls == [1]  # once per FastSharing
