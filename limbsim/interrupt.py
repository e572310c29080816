"""Ctrl-C on the command line: one line on stderr and exit code 130, never a traceback.

``limbsim`` imports numpy, MuJoCo and cvxpy before :func:`limbsim.cli.main` runs (the package's
``__init__`` does), which takes about a second; a Ctrl-C then would print a traceback from deep
inside those imports. :func:`guard_startup`, called first by ``limbsim/__init__.py``, replaces
Python's SIGINT handler for that time, only when the process is the ``limbsim`` command (or
``python -m limbsim.cli``), never for a program that imports limbsim as a library. :func:`end_startup_guard` restores Python's handler once the command line
runs, which then turns a ``KeyboardInterrupt`` into the same one line and exit code.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

from limbsim.exit_codes import EXIT_INTERRUPTED

__all__ = ["EXIT_INTERRUPTED", "guard_startup", "end_startup_guard", "interrupted_message"]

COMMAND_SCRIPTS = ("limbsim", "limbsim.exe", "limbsim-script.py")
COMMAND_MODULES = ("limbsim.cli",)


def _is_command_line() -> bool:
    """True when this process is the limbsim command, not a program importing limbsim."""
    script = os.path.basename(sys.argv[0]) if sys.argv else ""
    if script in COMMAND_SCRIPTS:
        return True
    orig = list(getattr(sys, "orig_argv", []))
    return any(a == "-m" and orig[i + 1:i + 2] and orig[i + 1] in COMMAND_MODULES
               for i, a in enumerate(orig))


def interrupted_message(command: str, detail: str = "") -> str:
    """The one line printed on Ctrl-C: ``limbsim solve: interrupted (Ctrl-C); ...``."""
    return f"{command}: interrupted (Ctrl-C)" + (f"; {detail}" if detail else "; stopped.")


def _interrupted_at_startup(signum, frame) -> None:
    sys.stderr.write(interrupted_message("limbsim", "stopped while starting, nothing was done.")
                     + "\n")
    sys.stderr.flush()
    # Not SystemExit: raised inside a C extension's module initialisation (mujoco's pybind11
    # modules) it becomes "ImportError: initialization failed" with a traceback. Nothing has
    # been written or opened yet that an immediate exit could leave half done.
    os._exit(EXIT_INTERRUPTED)


def guard_startup() -> None:
    """On the command line, make a Ctrl-C during the imports exit 130 with one line."""
    if not _is_command_line() or threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupted_at_startup)


def end_startup_guard() -> None:
    """Give SIGINT back to Python (a ``KeyboardInterrupt``), which the commands handle."""
    if (threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is _interrupted_at_startup):
        signal.signal(signal.SIGINT, signal.default_int_handler)
