"""The ``limbsim`` command line: a thin layer over the public API, and nothing imports it.

One module per group of subcommands, each thin over the library: :mod:`~limbsim.cli.solve`
(``statics``, ``solve``, ``check``; their ``--model`` side in :mod:`~limbsim.cli.any_model`),
:mod:`~limbsim.cli.paper` (``validate``, ``reproduce``), :mod:`~limbsim.cli.batch`,
:mod:`~limbsim.cli.render`, :mod:`~limbsim.cli.map`, :mod:`~limbsim.cli.info` and
:mod:`~limbsim.cli.capability`; what they share (the parser class, the posture and model
options, the output helpers) is :mod:`~limbsim.cli.common`.

Adding a subcommand is one entry of :data:`COMMANDS`: a module with
``add_parser(subparsers)``, which adds its subcommand(s) with ``subparsers.add_parser(...)``
(each a :class:`~limbsim.cli.common._Parser`, so bad usage exits 1), and
``run(args) -> int``, which runs the parsed command and returns its exit code; e.g.
``limbsim motion`` is :mod:`limbsim.cli.motion`, imported here and listed in ``COMMANDS``
(nothing outside ``limbsim.cli`` imports ``limbsim.cli``, tests/test_architecture.py checks it). :func:`build_parser` calls each
module's ``add_parser`` in that order (the order of ``limbsim --help``) and has the subcommands
it added call its ``run``; :func:`main` turns the errors a user can cause (``ValueError``,
``OSError``, a ``RenderError``) into one line and the exit code below.

Exit codes (the same for every command):

- 0: done.
- 1: bad input (a value out of range, an unknown name, a malformed file, a path that cannot be
  read or written); the message says which.
- 2: the muscles cannot hold the load in that posture; the message gives the largest load that
  can be held.
- 3: the environment lacks something (no OpenGL backend for rendering); the message says what
  to install.
- 4: the solver did not solve a load that the muscles can hold (a numerical failure, not bad
  input); the message gives the solver's status.
- 130: interrupted by Ctrl-C, at any moment from the imports at startup on (see
  :mod:`limbsim.interrupt`); one line on stderr, never a traceback.

Angles on the command line are in degrees (``--radians`` to give radians); everything printed
or written is in SI units with the unit in the name (``angles_rad``, ``forces_N``).
"""

from __future__ import annotations

import argparse
import sys
from types import ModuleType
from typing import Sequence

from limbsim.cli import batch, capability, info, motion, paper, render, report, solve, task
from limbsim.cli import map as map_command  # not the builtin map
from limbsim.cli.common import _NamedStdout, _os_error_text, _Parser, run_interruptible
from limbsim.exit_codes import (EXIT_BAD_INPUT, EXIT_CANNOT_HOLD, EXIT_ENVIRONMENT, EXIT_OK,
                                EXIT_SOLVER_FAILED)

__all__ = ["main", "build_parser", "COMMANDS", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_CANNOT_HOLD",
           "EXIT_ENVIRONMENT", "EXIT_SOLVER_FAILED"]

COMMANDS: list[ModuleType] = [solve, paper, batch, render, map_command, info, capability, motion,
                              task, report]
"""The subcommand modules, each with ``add_parser(subparsers)`` and ``run(args) -> int``."""


def build_parser() -> argparse.ArgumentParser:
    """The ``limbsim`` parser: every module of :data:`COMMANDS` adds its subcommands."""
    parser = _Parser(prog="limbsim",
                     description="Muscle forces and Hill-type activations that hold a loaded "
                                 "static posture of the upper limb.",
                     epilog="Exit codes: 0 done, 1 bad input, 2 load cannot be held, "
                            "3 environment lacks a renderer backend, 4 the solver failed on a "
                            "load that can be held, 130 interrupted (Ctrl-C).",
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMANDS:
        before = set(sub.choices)
        module.add_parser(sub)
        for name in set(sub.choices) - before:  # the subcommands this module added run its run
            sub.choices[name].set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = "limbsim" + (f" {argv[0]}" if argv and not argv[0].startswith("-") else "")
    return run_interruptible(command, lambda: _main(argv))


def _main(argv: list[str]) -> int:
    if argv[:1] == ["render"]:  # its own parser (limbsim.cli.render.main) reads the rest
        return render.main(argv[1:], prog="limbsim render")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help (0) or bad usage (EXIT_BAD_INPUT): return it, as documented
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    stdout = sys.stdout
    sys.stdout = _NamedStdout(stdout)
    try:
        return _run_command(args)
    finally:
        sys.stdout = stdout


def _run_command(args: argparse.Namespace) -> int:
    """Run the parsed command; every error a user can cause becomes a message and an exit code."""
    from limbsim.models.paper_arm.model import ModelError

    try:
        code = int(args.run(args))
        sys.stdout.flush()  # a full disk or closed pipe shows here, not after the exit code
        return code
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. head)
        sys.stderr.close()
        return EXIT_OK
    except (ValueError, ModelError, KeyError) as e:
        msg = e.args[0] if e.args else str(e)
        print(f"limbsim {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # a path given that cannot be read or written (missing folder, a file
        # where a folder is needed, no permission, disk full)
        print(f"limbsim {args.command}: error: {_os_error_text(e, args)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # an environment problem the render module names (no GL backend)
        from limbsim.render import RenderError  # noqa: PLC0415

        if isinstance(e, RenderError):
            print(f"limbsim {args.command}: error: {e}", file=sys.stderr)
            return EXIT_ENVIRONMENT
        raise

