"""limbsim's own local process pool, shared by every study that starts one (batches, maps).

When the caller passes no executor, a study may start its own ``spawn`` pool
(:func:`own_process_pool`). Its workers are made to behave as part of the calling process:

* **They exit with it.** A pool worker otherwise waits for work forever when its parent is
  killed (SIGKILL, a crash, out of memory): it, and the multiprocessing resource tracker it
  keeps alive, would be left running under init. Each worker watches its parent's sentinel
  (:func:`exit_when_parent_dies`) and ends itself when the parent is gone.
* **They leave Ctrl-C to it.** A terminal sends SIGINT to the whole process group. The workers
  are started with SIGINT ignored (:class:`SigintIgnored` around the submissions that start
  them, and again in their initializer), so that none prints a traceback or a message of its
  own; the parent stops the pool and says once what was kept and how to resume.
* **The script that starts them can be re-imported.** ``spawn`` starts each worker by running
  the top level of the main script again (as ``__mp_main__``). A call at the top level of a
  script, outside ``if __name__ == "__main__":``, would run again in every worker and fail
  there with multiprocessing's "bootstrapping phase" RuntimeError, which the parent sees only
  as a pool that broke. :func:`refuse_unguarded_main` tells the caller before any worker is
  started, and :func:`refuse_in_bootstrapping_worker` says the same inside such a worker.

An executor the caller passes (a pool of their own, Dask) is theirs: none of this is applied.
"""

from __future__ import annotations

import ast
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from types import FrameType

__all__ = ["PARENT_DIED_EXIT", "MainNotGuardedError", "SigintIgnored", "exit_when_parent_dies",
           "guard_advice", "own_process_pool", "prepare_pool_process", "refuse_in_bootstrapping_worker",
           "refuse_unguarded_main", "unguarded_main_call"]

PARENT_DIED_EXIT = 70
"""Exit status of a worker whose parent process died (EX_SOFTWARE)."""


class MainNotGuardedError(RuntimeError):
    """limbsim's own worker processes cannot start: the call runs at the top level of the main
    script, outside ``if __name__ == "__main__":`` (the message names the file and line)."""


def exit_when_parent_dies() -> None:
    """Start a daemon thread that ends this worker process as soon as its parent is gone.

    The parent's sentinel (a pipe the parent holds open; see
    :func:`multiprocessing.parent_process`) becomes readable when the parent dies, on every
    platform; the thread wakes then, unless a native call holds the GIL (solver calls are
    short). In a process that is not a multiprocessing child this does nothing.
    """
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(PARENT_DIED_EXIT)

    threading.Thread(target=watch, name="limbsim-exit-with-parent", daemon=True).start()


def prepare_pool_process() -> None:
    """The initializer of limbsim's own pool: exit with the parent, leave Ctrl-C to it."""
    exit_when_parent_dies()
    # Ctrl-C reaches the whole process group; the parent stops the pool and says what was kept.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class SigintIgnored:
    """Ignore Ctrl-C while worker processes are started, so that they start with SIGINT ignored
    (Python then installs no KeyboardInterrupt handler in them, and limbsim's start-up guard of
    the command line, :mod:`limbsim.interrupt`, none either) and never print a line of their
    own; the parent handles Ctrl-C (one pressed in the milliseconds this lasts is lost). Only
    the main thread can change signal handlers; elsewhere this does nothing."""

    def __enter__(self) -> None:
        self._old = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, signal.SIG_IGN)

    def __exit__(self, *exc: object) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def own_process_pool(processes: int, what: str, in_process: str = "workers=1"
                     ) -> ProcessPoolExecutor:
    """A ``spawn`` pool of ``processes`` workers that exit with this process and ignore Ctrl-C.

    Submit its first tasks (which start the workers) within :class:`SigintIgnored`.

    Args:
        processes: worker processes (>= 1).
        what: the call, for the message of :func:`refuse_unguarded_main` (e.g.
            ``"maps.effort_map"``).
        in_process: the argument that computes in the calling process instead (for the
            message).

    Raises:
        MainNotGuardedError: the call runs at the top level of a script outside
            ``if __name__ == "__main__":``.
    """
    refuse_unguarded_main(what, in_process)
    return ProcessPoolExecutor(max_workers=processes, mp_context=multiprocessing.get_context("spawn"),
                               initializer=prepare_pool_process)


# --------------------------------------------------------------------------- the main guard


def _is_main_test(test: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either way round)."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1
            and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s for s in sides if isinstance(s, ast.Name) and s.id == "__name__"]
    mains = [s for s in sides if isinstance(s, ast.Constant) and s.value == "__main__"]
    return len(names) == 1 and len(mains) == 1


def _main_frame(frame: FrameType | None) -> FrameType | None:
    """The frame running the top level of the ``__main__`` module, if it is on the stack."""
    main = sys.modules.get("__main__")
    while frame is not None:
        if frame.f_code.co_name == "<module>" and main is not None \
                and frame.f_globals is vars(main):
            return frame
        frame = frame.f_back
    return None


def unguarded_main_call(frame: FrameType | None = None) -> tuple[str, int] | None:
    """(script, line) when this call runs at the top level of the main script outside
    ``if __name__ == "__main__":``, which ``spawn`` would run again in every worker; else None.

    None too when the main module is not a file that ``spawn`` re-runs (an interactive session,
    ``python -c``, a notebook) or its source cannot be read.
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if not path:
        return None
    top = _main_frame(frame if frame is not None else sys._getframe(1))
    if top is None:  # called from a thread, or after the script's top level returned
        return None
    line = top.f_lineno
    try:
        tree = ast.parse(Path(top.f_code.co_filename).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError, UnicodeDecodeError):
        return None
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_main_test(node.test) and node.body \
                and node.body[0].lineno <= line <= (node.body[-1].end_lineno or line):
            return None
    return str(path), line


def guard_advice(what: str, in_process: str) -> str:
    """The sentence that says how to call ``what`` from a script so that workers can start."""
    return (f"put the call to {what} under `if __name__ == \"__main__\":`, or pass "
            f"{in_process} to compute in this process")


def refuse_unguarded_main(what: str, in_process: str = "workers=1") -> None:
    """Raise :class:`MainNotGuardedError` when :func:`unguarded_main_call` finds the call at the
    top level of the main script outside ``if __name__ == "__main__":``; also in a worker that
    is still starting (:func:`refuse_in_bootstrapping_worker`)."""
    refuse_in_bootstrapping_worker(what, in_process)
    found = unguarded_main_call(sys._getframe(1))
    if found is not None:
        script, line = found
        raise MainNotGuardedError(
            f"{what} would start worker processes, but it was called at the top level of the "
            f"script {script!r} (line {line}), outside `if __name__ == \"__main__\":`; each "
            f"worker (multiprocessing's spawn) runs the top level of the script again as it "
            f"starts, and so the call, which cannot work there. To use the workers, "
            f"{guard_advice(what, in_process)}.")


def refuse_in_bootstrapping_worker(what: str, in_process: str = "workers=1") -> None:
    """Raise :class:`MainNotGuardedError` in a spawn worker that is still importing the main
    script (``multiprocessing``'s bootstrapping phase), where starting workers cannot work."""
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise MainNotGuardedError(
            f"{what} was called while this worker process was starting (it runs the top level "
            f"of the main script again): {guard_advice(what, in_process)}.")
