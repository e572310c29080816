"""``limbsim report``: one self-contained HTML page (:mod:`limbsim.report`) of a task or a map.

The input is a netCDF written by ``limbsim task --out`` or ``limbsim map``, or a holds file
(``.csv``/``.json``) run as ``limbsim task`` would with the same options. The page goes to
``--out`` (default: the input's name with ``.html``); an existing file is replaced only with
``--overwrite``. Exit 0, or 1 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from limbsim.exit_codes import EXIT_BAD_INPUT, EXIT_OK

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim report`` on an argparse subparsers object; returns its parser."""
    from limbsim.cli.task import add_task_options  # noqa: PLC0415

    p = subparsers.add_parser(
        "report", help="a self-contained HTML page of a task or a map (hover for the numbers)",
        description="Write one HTML page, with its data embedded and its plots drawn in the "
                    "page (no server, no network): of a map netCDF (limbsim map), a heat map "
                    "whose cells show their posture, forces and activations on hover; of a "
                    "task (limbsim task --out, or a holds file), its table and the residual "
                    "capacity of each joint over time.",
        epilog="examples: limbsim report maps/strength.nc; limbsim report task.nc --out "
               "task.html; limbsim report --holds task.csv --model myoarm")
    p.add_argument("input", nargs="?", default=None, metavar="INPUT",
                   help="a netCDF of limbsim map or limbsim task --out, or a holds file "
                        "(.csv/.json; or give it with --holds)")
    p.add_argument("--out", default=None, metavar="FILE.html",
                   help="the page (default: INPUT with .html)")
    p.add_argument("--variable", default=None, metavar="NAME",
                   help="the map variable the heat map shows (default: strength_N or "
                        "max_activation)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing page")
    add_task_options(p)
    p.set_defaults(func=run, command="report")
    return p


def _page(args: argparse.Namespace) -> tuple[str, Path]:
    from limbsim.report import map_report_html, report_html, task_report_html  # noqa: PLC0415
    from limbsim.report.report_file import read_dataset  # noqa: PLC0415

    source = args.input
    if source is not None and args.holds is not None:
        raise ValueError("Give the input once: INPUT or --holds FILE, not both.")
    holds = args.holds or (source if source and Path(source).suffix.lower() in (".csv", ".json")
                           else None)
    if holds is not None:
        from limbsim.cli.task import run_from_args  # noqa: PLC0415

        args.holds = holds
        text = task_report_html(run_from_args(args).to_dataset())
        return text, Path(args.out or Path(holds).with_suffix(".html"))
    if source is None:
        raise ValueError("Give the input: a netCDF of limbsim map or limbsim task --out, or a "
                         "holds file (--holds FILE).")
    if args.model is not None:
        raise ValueError("--model applies to a holds file; a netCDF carries its own model.")
    ds = read_dataset(source)
    if args.variable is not None:
        text = map_report_html(ds, args.variable)
    else:
        text = report_html(ds)
    return text, Path(args.out or Path(source).with_suffix(".html"))


def run(args: argparse.Namespace) -> int:
    """Run ``limbsim report``; returns the exit code."""
    from limbsim.report import write_report  # noqa: PLC0415

    try:
        text, out = _page(args)
        write_report(text, out, overwrite=args.overwrite)
    except (ValueError, KeyError, FileExistsError) as e:
        print(f"limbsim report: error: {e.args[0] if e.args else e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        print(f"limbsim report: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"wrote {out}")
    return EXIT_OK
