"""``limbsim task``: a task of holds and rests (:mod:`limbsim.studies.task`) on the command line.

Prints the per-step table (%MVC, endurance time, residual capacity at each step's end, the
limiting joint and muscle) or, with ``--json``, the table, the fatigue curves and the notes;
``--out FILE.nc`` writes the task's dataset (the input of ``limbsim report``). Exit 0 when every
hold is held, 2 when one is not (its row says so; the others are computed), 1 on bad input.
Nothing existing is overwritten without ``--overwrite``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from limbsim.exit_codes import EXIT_BAD_INPUT, EXIT_CANNOT_HOLD, EXIT_OK

__all__ = ["add_parser", "add_task_options", "run", "run_from_args", "write_dataset"]


def add_task_options(p: argparse.ArgumentParser) -> None:
    """The options that describe a task run (shared with ``limbsim report``)."""
    p.add_argument("--model", default=None, metavar="NAME|PATH",
                   help="the model: the paper's arm (default; 'anatomical' or 'paper'), "
                        "'myoarm', 'myoelbow' or an MJCF path")
    p.add_argument("--holds", metavar="FILE",
                   help="the task: a CSV or JSON holds file (format: docs/report.md)")
    p.add_argument("--balance", nargs="+", default=None, metavar="JOINT",
                   help="joints the muscles balance (default: the model's own set)")
    p.add_argument("--bounds", default=None, choices=["paper", "physiological"],
                   help="muscle force bounds (default: the model's: paper for the paper arm, "
                        "physiological for a MuJoCo model)")
    p.add_argument("--joint-region", action="append", default=[], metavar="JOINT=REGION",
                   help="the region whose endurance curve and 3CC-r parameters JOINT takes "
                        "(shoulder, elbow, hand_grip, trunk, knee, ankle, general); repeatable")
    p.add_argument("--rest-multiplier", action="append", default=[], metavar="REGION=R",
                   help="3CC-r rest multiplier r for a region that has none published (the "
                        "shoulder, the trunk), e.g. shoulder=15; repeatable")
    p.add_argument("--extrapolate", action="store_true",
                   help="evaluate the endurance curves outside their fit range")
    p.add_argument("--sample-interval", type=float, default=1.0, metavar="S",
                   help="spacing of the fatigue samples inside a step, s (default 1)")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim task`` on an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "task", help="a task of holds and rests: %%MVC, endurance, 3CC-r fatigue per joint",
        description="Solve every hold of a task (posture, load, duration; rests between) and "
                    "give per step the required and largest torque of each balanced joint, "
                    "%%MVC, the endurance time (Frey-Law & Avin 2010), the 3CC-r residual "
                    "capacity, and the limiting joint and muscle.",
        epilog="example: limbsim task --holds task.csv --out task.nc")
    add_task_options(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.add_argument("--out", default=None, metavar="FILE.nc",
                   help="also write the task's dataset (netCDF) for limbsim report")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=run, command="task")
    return p


def _pairs(items: list[str], option: str, number: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            raise ValueError(f"{option} takes NAME=VALUE; got {item!r}.")
        if number:
            try:
                out[key] = float(value)
            except ValueError:
                raise ValueError(f"{option} {item!r}: {value!r} is not a number.") from None
            if not (math.isfinite(out[key]) and out[key] > 0):
                raise ValueError(f"{option} {item!r}: r must be a positive finite number.")
        else:
            out[key] = value
    return out


def run_from_args(args: argparse.Namespace):
    """The :class:`limbsim.studies.task.TaskResult` of the parsed options."""
    import limbsim  # noqa: PLC0415
    from limbsim.studies.task import read_task, run_task  # noqa: PLC0415

    if not args.holds:
        raise ValueError("--holds FILE is required: the task's holds file (CSV or JSON).")
    regions = _pairs(args.joint_region, "--joint-region", False)
    multipliers = _pairs(args.rest_multiplier, "--rest-multiplier", True)
    model = limbsim.load_model(args.model)
    options = {}
    if args.balance is not None:
        options["balanced"] = args.balance
    if args.bounds is not None:
        options["bounds"] = args.bounds
    solver = limbsim.PostureSolver(model, **options)
    task = read_task(args.holds, model)
    return run_task(model, task, solver=solver,
                    joint_regions=regions, rest_multipliers=multipliers,
                    extrapolate=args.extrapolate, sample_interval_s=args.sample_interval)


def write_dataset(ds, path: str, *, overwrite: bool) -> Path:
    """Write ``ds`` as netCDF (SciPy's netCDF3 writer) whole or not at all; an existing file only
    with ``overwrite``."""
    from limbsim.output.files import refuse_link, replace_whole  # noqa: PLC0415

    out = Path(path)
    refuse_link(out, "the task file")
    if out.exists() and not overwrite:
        raise FileExistsError(f"{str(out)!r} exists; pass --overwrite to replace it, or choose "
                              f"another path.")
    replace_whole(out, bytes(ds.to_netcdf(engine="scipy")), "the task file")
    return out


def _print_table(result) -> None:
    import pandas as pd  # noqa: PLC0415

    table = result.to_table()
    with pd.option_context("display.width", 200, "display.max_columns", None):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"limiting joint: {result.limiting_joint or 'none computed'}")
    for note in result.notes:
        print(f"note: {note}")


def run(args: argparse.Namespace) -> int:
    """Run ``limbsim task``; returns the exit code."""
    from limbsim.studies.task import TaskFileError  # noqa: PLC0415

    try:
        result = run_from_args(args)
        if args.out:
            write_dataset(result.to_dataset(), args.out, overwrite=args.overwrite)
    except (ValueError, KeyError, FileExistsError, TaskFileError) as e:
        print(f"limbsim task: error: {e.args[0] if e.args else e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        print(f"limbsim task: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(result.to_json(), indent=2, allow_nan=False))
    else:
        _print_table(result)
        if args.out:
            print(f"wrote {args.out}")
    return EXIT_OK if result.success else EXIT_CANNOT_HOLD
