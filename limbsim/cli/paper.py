"""``limbsim validate`` and ``limbsim reproduce``: the paper's own commands.

``validate`` compares the moment arms with the MoBL-ARMS reference curves
(:mod:`limbsim.models.paper_arm.validation`); ``reproduce`` reruns the paper's Tables 1, 3 and 4
(:mod:`limbsim.models.paper_arm.reproduce`). Exit codes are those of :mod:`limbsim.cli`.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from limbsim.cli.common import _print_json
from limbsim.exit_codes import EXIT_ENVIRONMENT, EXIT_OK

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    """Register ``validate`` and ``reproduce`` on an argparse subparsers object."""
    p = sub.add_parser("validate", help="moment arms against the reference model's curves",
                       description="Moment arms of both routings against the MoBL-ARMS "
                                   "reference curves: RMSE and largest error per muscle and "
                                   "joint over the joint sweeps, and the largest jump between "
                                   "neighbouring angles.",
                       epilog="example: limbsim validate")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("reproduce", help="the paper's Tables 1, 3, 4 beside its numbers",
                       description="Rerun the paper's cases: Tables 1, 3 and 4 beside the "
                                   "published numbers (CSV and Markdown), the Table 4 plot, a "
                                   "comparison report, and (unless --no-render) the images "
                                   "and video of the postures.",
                       epilog="example: limbsim reproduce --out out")
    p.add_argument("--out", default="out",
                   help="folder for tables, plot and comparison, and for the images and video "
                        "in OUT/renders unless --renders is given (default out; created if "
                        "missing, its parent folder must exist)")
    images = p.add_mutually_exclusive_group()
    images.add_argument("--renders", default=None, metavar="DIR",
                        help="folder for the images and video instead of OUT/renders "
                             "(`--renders renders` regenerates the repository's figures)")
    images.add_argument("--no-render", action="store_true",
                        help="skip the images and video (no OpenGL backend needed)")
    p.set_defaults(func=_cmd_reproduce)


def run(args: argparse.Namespace) -> int:
    """The parsed ``validate`` or ``reproduce`` command; returns its exit code."""
    return args.func(args)


def _cmd_validate(args: argparse.Namespace) -> int:
    from limbsim.models.paper_arm.reference import sign_depends_on_wrap_method
    from limbsim.models.paper_arm.validation import (GIRDLE_KEY, NEGLIGIBLE_M, format_steps,
                                              format_targets, format_validation,
                                              format_wrap_methods, step_checks, target_checks,
                                              validate_all)

    checks = validate_all()
    steps = step_checks(checks[GIRDLE_KEY])
    if args.json:
        # A muscle that does not cross a joint has no moment arm to compare there: its
        # round-off "RMSE" (~1e-17 m) is reported as null beside crosses_joint = false.
        def row(c):
            crosses = c.crosses_joint and c.n_points > 0
            at = c.at_angle(0.0) if crosses else None
            return {"muscle": c.muscle, "joint": c.joint, "crosses_joint": c.crosses_joint,
                    "rmse_m": c.rmse_m if c.crosses_joint else None,
                    "max_abs_error_m": c.max_abs_error_m if c.crosses_joint else None,
                    "max_error_at_deg": c.worst_angle_deg if crosses else None,
                    "model_at_0_m": at[0] if at else None,
                    "reference_at_0_m": at[1] if at else None,
                    "other_sign_at_deg": list(c.sign_mismatch_deg) if crosses else None,
                    "max_jump_m": c.max_jump_m, "n_points": c.n_points}
        out = {v: [row(c) for c in cs] for v, cs in checks.items()}
        out["targets"] = {v: [{"muscle": t.muscle, "joint": t.joint, "quantity": t.quantity,
                               "value": t.value_m, "limit": t.limit_m, "met": t.met}
                              for t in target_checks(cs, shoulder="girdle" in v)]
                          for v, cs in checks.items() if v.startswith("anatomical")}
        # the reference's own steps where its moment arm is not the slope of its length, with
        # its mean moment arm from the lengths under each OpenSim wrapping algorithm (null
        # where wrap_methods.csv does not cover the step)
        def step_row(c):
            s = c.step
            by_method = s.from_length_by_wrap_method_m
            return {"muscle": s.muscle, "joint": s.joint, "from_deg": s.from_deg,
                    "to_deg": s.to_deg, "reference_from_lengths_m": s.from_length_m,
                    "reference_reported_m": s.reported_m, "model_from_lengths_m": c.model_m,
                    "reference_from_lengths_by_wrap_method_m": by_method,
                    "sign_depends_on_wrap_method": sign_depends_on_wrap_method(
                        by_method, NEGLIGIBLE_M)}
        out["reference_inconsistent_steps"] = [step_row(c) for c in steps]
        _print_json(out)
        return EXIT_OK
    print("Moment arms against the MoBL-ARMS reference curves (supinated forearm), mm: RMSE and "
          "largest error (and where) over the elbow sweep 0-130 deg, the wrist sweep -70..70 "
          "deg and the shoulder sweep 0-90 deg, both moment arms at the reference posture "
          "(swept joint at 0), and where the signs differ.\n")
    print(format_validation(checks))
    for variant, cs in checks.items():
        if variant.startswith("anatomical"):
            print(f"\nTargets ({variant}):\n")
            print(format_targets(target_checks(cs, shoulder="girdle" in variant)))
    print("\nWhere the reference disagrees with itself (its mean moment arm over a step from its "
          "lengths against the mean of its reported moment arms; those points are left out "
          "above), with the model's from its lengths, mm:\n")
    print(format_steps(steps))
    print("\nThe same steps under each of OpenSim's wrapping algorithms (the reference model "
          "recomputed, scripts/opensim_reference.py): where the sign depends on the algorithm, "
          "the model is also checked against their spread, mm:\n")
    print(format_wrap_methods(steps))
    return EXIT_OK


def _check_output_folder(name: str, option: str, created_first=None):
    """An output folder as render and batch check it: a name, not a file, its parent existing
    (or being ``created_first``, a folder this command creates before this one)."""
    from pathlib import Path

    if not str(name).strip():
        raise ValueError(f"The {option} folder name is empty; give a folder such as out.")
    folder = Path(name)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{option} {name!r} is a file, not a folder; give a folder (it is "
                         f"created if missing).")
    made_first = created_first is not None and folder.parent.resolve() == Path(created_first).resolve()
    if not folder.parent.is_dir() and not made_first:
        raise ValueError(f"The parent folder of {option} {name!r} does not exist; create "
                         f"{str(folder.parent)!r} first.")
    return folder


def _written_since(started: float, folders: Sequence) -> str:
    """What an interrupted command left on disk: the files in ``folders`` (the first is the
    base the names are given from) changed since ``started`` (seconds since the epoch)."""
    base = folders[0]
    written = sorted({p for folder in folders if folder.is_dir() for p in folder.rglob("*")
                      if p.is_file() and p.stat().st_mtime >= started - 1.0})
    if not written:
        return "nothing was written."
    names = [str(p.relative_to(base)) if p.is_relative_to(base) else str(p) for p in written]
    shown = ", ".join(names[:16]) + (f" and {len(names) - 16} more" if len(names) > 16 else "")
    return (f"wrote {len(names)} file(s) in {str(base)!r} before it: {shown}; rerun to "
            f"complete the rest.")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from limbsim.render import RenderError
    from limbsim.models.paper_arm.reproduce import RENDERS_SUBDIR, reproduce

    out = _check_output_folder(args.out, "--out")
    if args.renders is not None:
        _check_output_folder(args.renders, "--renders", created_first=out)  # out is made first
    renders = None if args.no_render else Path(args.renders or out / RENDERS_SUBDIR)
    wrote = (f"wrote {out}/table1.*, table3.*, table4.*, table4.png, table1_forearm.*, "
             f"table4_forearm.*, comparison.md")
    started = time.time()
    try:
        reproduce(out, render=renders is not None, renders_dir=renders,
                  progress=lambda line: print(f"limbsim reproduce: {line}", file=sys.stderr,
                                              flush=True))
    except KeyboardInterrupt:  # main() prints it; say what is already on disk
        raise KeyboardInterrupt(
            _written_since(started, [out] + ([renders] if renders else []))) from None
    except RenderError as e:  # the tables came first: they are complete, only images are missing
        print(f"\n{wrote}; no images or video (no renderer, see the message on stderr)")
        print(f"limbsim reproduce: error: {e} The tables, plot and comparison are complete in "
              f"{out}/; only the images and video in {renders}/ are missing. Rerun with "
              f"--no-render to skip them.", file=sys.stderr)
        return EXIT_ENVIRONMENT
    print(f"\n{wrote}" + ("" if renders is None else f"; images and video in {renders}/"))
    return EXIT_OK

