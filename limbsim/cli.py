"""The ``limbsim`` command line: a thin layer over the public API.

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

Angles on the command line are in degrees (``--radians`` to give radians); everything printed
or written is in SI units with the unit in the name (``angles_rad``, ``forces_N``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Sequence

import numpy as np

__all__ = ["main", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_CANNOT_HOLD", "EXIT_ENVIRONMENT",
           "EXIT_SOLVER_FAILED"]

EXIT_OK = 0
EXIT_BAD_INPUT = 1
EXIT_CANNOT_HOLD = 2
EXIT_ENVIRONMENT = 3
EXIT_SOLVER_FAILED = 4


class _Parser(argparse.ArgumentParser):
    """argparse that exits with EXIT_BAD_INPUT (not 2, which means 'cannot hold') on bad usage."""

    def error(self, message: str) -> None:  # noqa: D401
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def _add_posture_args(p: argparse.ArgumentParser, *, load: bool = True) -> None:
    p.add_argument("--angles", nargs=3, type=float, metavar=("SH", "EL", "WR"),
                   default=[0.0, 90.0, 0.0],
                   help="joint angles shoulder, elbow, wrist in degrees, each relative to its "
                        "parent segment, positive = flexion (default 0 90 0)")
    p.add_argument("--segment-angles", action="store_true",
                   help="read --angles as the paper's absolute segment rotations (arm, forearm, "
                        "hand) measured from the hanging posture (Table 2)")
    p.add_argument("--radians", action="store_true", help="--angles are in radians")
    p.add_argument("--variant", default="anatomical", choices=["anatomical", "paper"],
                   help="muscle routing (default anatomical)")
    p.add_argument("--com", default="midpoint", choices=["midpoint", "reference"],
                   help="segment centres of mass: mid-way (the paper) or the reference model's")
    if load:
        p.add_argument("--load", type=float, default=30.0, metavar="NEWTONS",
                       help="external load magnitude in N (default 30)")
        p.add_argument("--load-at", default="hand_end", metavar="SITE",
                       help="site the load acts at (default hand_end; hand_com is the hand's "
                            "centre of gravity)")
        p.add_argument("--load-dir", nargs=3, type=float, default=[0.0, 0.0, -1.0],
                       metavar=("X", "Y", "Z"),
                       help="load direction in the world frame (default 0 0 -1: straight down)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _joint_angles(args: argparse.Namespace, model) -> np.ndarray:
    from limbsim.model import segment_to_joint_angles

    values = np.array(args.angles, dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"--angles {args.angles} must be finite numbers.")
    if not args.radians:
        values = np.radians(values)
    if not args.segment_angles:
        return values
    q = segment_to_joint_angles(values)
    from limbsim.model import JOINT_NAMES

    try:
        model.check_joint_angles(q)
    except ValueError as e:
        raise ValueError(
            f"--segment-angles {args.angles} (arm, forearm, hand) give the joint angles "
            f"{', '.join(f'{n} {math.degrees(v):.1f} deg' for n, v in zip(JOINT_NAMES, q))}: "
            f"{str(e).split('. Joint angles are')[0]}.") from None
    return q


def _loads(args: argparse.Namespace, model) -> list:
    from limbsim.mechanics import PointLoad

    if not math.isfinite(args.load) or args.load < 0:
        raise ValueError(f"--load {args.load} is not a finite non-negative number of newtons; "
                         f"give the magnitude and set the direction with --load-dir.")
    direction = np.array(args.load_dir, dtype=float)
    norm = float(np.linalg.norm(direction))
    if not math.isfinite(norm) or norm == 0.0:
        raise ValueError(f"--load-dir {args.load_dir} must be a finite non-zero vector.")
    model.site_id(args.load_at)  # raises with the list of load sites
    if args.load == 0:
        return []
    return [PointLoad(args.load_at, tuple(args.load * direction / norm))]


def _json_safe(value):
    """NaN and infinities -> None (JSON has no NaN), recursively."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _print_json(obj) -> None:
    print(json.dumps(_json_safe(obj), indent=2, allow_nan=False))


def _fixed(value: float, digits: int) -> float:
    """Round for printing, without a minus sign on zero."""
    return round(float(value), digits) + 0.0


def _joint_dict(names: Sequence[str], values: np.ndarray) -> dict[str, float]:
    return {n: float(v) for n, v in zip(names, values)}


def _cmd_statics(args: argparse.Namespace) -> int:
    from limbsim.model import load_model
    from limbsim.mechanics import StaticsSolver

    model = load_model(args.variant, centre_of_mass=args.com)
    q = _joint_angles(args, model)
    loads = _loads(args, model)
    st = StaticsSolver(model).compute(q, loads)
    if args.json:
        out = {
            "variant": model.variant.value,
            "angles_rad": _joint_dict(st.joint_names, st.angles_rad),
            "loads": [{"site": ld.site, "force_N": list(ld.force_N)} for ld in loads],
            "length_m": {n: float(v) for n, v in zip(st.muscle_names, st.mtu_length_m)},
            "moment_arms_m": {j: {n: float(v) for n, v in zip(st.muscle_names,
                                                              st.moment_arms_m[k])}
                              for k, j in enumerate(st.joint_names)},
            "gravity_torque_Nm": _joint_dict(st.joint_names, st.gravity_torque_Nm),
            "load_torque_Nm": _joint_dict(st.joint_names, st.load_torque_Nm),
            "required_torque_Nm": _joint_dict(st.joint_names, st.required_torque_Nm),
        }
        _print_json(out)
        return EXIT_OK
    deg = np.degrees(st.angles_rad)
    print(f"limbsim statics ({model.variant.value} model, COM {model.centre_of_mass.value})")
    print("joint angles: " + ", ".join(f"{n} {v:.4f} rad ({d:.1f} deg)" for n, v, d in
                                       zip(st.joint_names, st.angles_rad, deg)))
    for ld in loads:
        print(f"load: {np.linalg.norm(ld.force_N):.3f} N at {ld.site}, force (N) "
              f"{tuple(round(f, 4) for f in ld.force_N)}")
    print()
    print(f"{'torque [N m]':24s}" + "".join(f"{j:>12s}" for j in st.joint_names))
    for label, vec in (("gravity", st.gravity_torque_Nm), ("external load", st.load_torque_Nm),
                       ("required from muscles", st.required_torque_Nm)):
        print(f"{label:24s}" + "".join(f"{v:12.4f}" for v in vec))
    print()
    print(f"{'muscle':10s}{'length [m]':>12s}" + "".join(f"{'r_' + j + ' [m]':>16s}"
                                                         for j in st.joint_names))
    for k, n in enumerate(st.muscle_names):
        print(f"{n:10s}{st.mtu_length_m[k]:12.5f}" + "".join(f"{_fixed(st.moment_arms_m[j, k], 5):16.5f}"
                                                             for j in range(3)))
    print("\nmoment arm r = -dL/dq: positive = the muscle flexes the joint.")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from limbsim.validation import MAIN_ELBOW_MUSCLES, format_validation, validate_all

    checks = validate_all()
    if args.json:
        out = {v: [{"muscle": c.muscle, "joint": c.joint, "rmse_m": c.rmse_m,
                    "max_abs_error_m": c.max_abs_error_m, "max_jump_m": c.max_jump_m,
                    "n_points": c.n_points} for c in cs] for v, cs in checks.items()}
        _print_json(out)
        return EXIT_OK
    print("Moment arms against the MoBL-ARMS reference curves (supinated forearm); RMSE over the "
          "elbow sweep 0-130 deg, the wrist sweep -70..70 deg and the shoulder sweep 0-90 deg; "
          "max jump = largest change between samples 0.5 deg apart over the joint ranges.\n")
    print(format_validation(checks))
    worst = max((c for c in checks["anatomical"] if c.joint == "elbow"
                 and c.muscle in MAIN_ELBOW_MUSCLES), key=lambda c: c.rmse_m)
    print(f"\nanatomical model, main elbow muscles: largest elbow RMSE {1e3 * worst.rmse_m:.2f} mm "
          f"({worst.muscle}).")
    return EXIT_OK


def _cmd_solve(args: argparse.Namespace) -> int:
    from limbsim.model import load_model
    from limbsim.solve import PostureSolver

    model = load_model(args.variant, centre_of_mass=args.com)
    q = _joint_angles(args, model)
    loads = _loads(args, model)
    kwargs = {} if args.balance is None else {"balanced": args.balance}
    solver = PostureSolver(model, objective=args.objective, bounds=args.bounds,
                           solver=args.solver, **kwargs)
    sol = solver.solve(q, loads)
    res = sol.sharing
    st = sol.statics
    if args.json:
        out = {
            "status": res.status.name,
            "success": res.success,
            "message": res.message,
            "variant": model.variant.value,
            "objective": res.objective.value,
            "objective_value": res.objective_value,
            "objective_units": res.objective.units,
            "solver": res.solver,
            "iterations": res.iterations,
            "solve_time_s": res.solve_time_s,
            "angles_rad": _joint_dict(st.joint_names, st.angles_rad),
            "balanced_joints": list(sol.balanced_joints),
            "forces_N": sol.forces_by_name(),
            "activations": sol.activations_by_name(),
            "residual_Nm": _joint_dict(res.joint_names, res.residual_Nm),
            "required_torque_Nm": _joint_dict(st.joint_names, st.required_torque_Nm),
            "dual_per_Nm": _joint_dict(res.joint_names, res.dual_Nm),
            "slack_muscles": list(sol.slack_muscles),
        }
        if not res.success:
            out["deficit_Nm"] = (None if res.deficit_Nm is None
                                 else _joint_dict(res.joint_names, res.deficit_Nm))
            out["max_load_N"] = sol.max_load_N
        _print_json(out)
    else:
        print(f"limbsim solve ({model.variant.value} model): {res.objective.value} with "
              f"{res.solver}, {res.iterations} iterations, status {res.status.name}")
        print(res.message)
        if res.success:
            print(f"objective value {res.objective_value:.6g} {res.objective.units}; residual "
                  f"{np.max(np.abs(res.residual_Nm)):.2e} N m")
            print(f"\n{'muscle':10s}{'force [N]':>12s}{'activation':>12s}")
            for n, f, a in zip(sol.muscle_names, res.forces_N, sol.activations):
                print(f"{n:10s}{_fixed(f, 3):12.3f}{_fixed(a, 4):12.4f}")
    if res.success:
        return EXIT_OK
    if res.status.name == "INFEASIBLE":
        if not args.json:
            if sol.max_load_N is not None:
                print(f"largest load this posture can hold along the given direction: "
                      f"{math.floor(sol.max_load_N * 1e3) / 1e3:.3f} N",  # down: a holdable load
                      file=sys.stderr)
            else:
                print("the posture cannot be held even without the load", file=sys.stderr)
        return EXIT_CANNOT_HOLD
    return EXIT_SOLVER_FAILED  # a holdable load the solver did not solve: not the user's input


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from limbsim.reproduce import reproduce

    renders = None if args.no_render else args.renders
    path = reproduce(args.out, renders_dir=renders)
    print(f"\nwrote {path.parent}/table1.*, table3.*, table4.*, table4.png, comparison.md"
          + ("" if renders is None else f"; images and video in {renders}/"))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="limbsim",
                     description="Muscle forces and Hill-type activations that hold a loaded "
                                 "static posture of the upper limb.",
                     epilog="Exit codes: 0 done, 1 bad input, 2 load cannot be held, "
                            "3 environment lacks a renderer backend, 4 the solver failed on a "
                            "load that can be held.",
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("statics", help="lengths, moment arms and joint torques of a posture",
                       description="Muscle-tendon lengths, moment arms, gravity and load torques "
                                   "and the torque the muscles must supply.",
                       epilog="example: limbsim statics --angles 0 90 0 --load 30 --load-at "
                              "hand_end")
    _add_posture_args(p)
    p.set_defaults(func=_cmd_statics)

    p = sub.add_parser("validate", help="moment arms against the reference model's curves",
                       epilog="example: limbsim validate")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("solve", help="muscle forces and activations that hold a loaded posture",
                       description="Static optimisation: muscle forces (N) and Hill-type "
                                   "activations holding the posture against gravity and the load.",
                       epilog="example: limbsim solve --angles 0 90 0 --load 30 --objective F02 "
                              "--json\nobjectives: F01 (sum F^2), F02 (sum stress^3), F03 "
                              "(sum (F/Fmax)^2), sum_activation_power, min_max_normalized_force",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_posture_args(p)
    p.add_argument("--balance", nargs="+", default=None, metavar="JOINT",
                   help="joints the muscles must balance (default elbow wrist; the frame holds "
                        "the shoulder)")
    p.add_argument("--objective", default="F02", help="objective name or alias (default F02)")
    p.add_argument("--bounds", default="paper", choices=["paper", "physiological"],
                   help="force bounds: 0..Fmax (paper) or activation in [0, 1] (physiological)")
    p.add_argument("--solver", default="CLARABEL",
                   help="cvxpy solver (default CLARABEL) or SLSQP (the paper's SciPy solver)")
    p.set_defaults(func=_cmd_solve)

    p = sub.add_parser("reproduce", help="the paper's Tables 1, 3, 4 beside its numbers",
                       epilog="example: limbsim reproduce --out out")
    p.add_argument("--out", default="out", help="folder for tables, plot and comparison")
    p.add_argument("--renders", default="renders", help="folder for images and the video")
    p.add_argument("--no-render", action="store_true", help="skip images and video")
    p.set_defaults(func=_cmd_reproduce)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


def _register_batch(sub) -> None:
    from limbsim.batch import add_batch_command

    add_batch_command(sub)


def _register_render(sub) -> None:
    # Listed here for `limbsim --help`; main() hands `limbsim render ...` to limbsim.render.main.
    sub.add_parser("render", add_help=False,
                   help="an image of a posture (paper style, or coloured by activation/force); "
                        "see `limbsim render --help`")


_EXTRA_COMMANDS: list = [_register_batch, _register_render]


def _os_error_text(e: OSError) -> str:
    """One sentence naming the path and what the system said, e.g. for ``--out`` on a file."""
    path = e.filename if e.filename is not None else "a file"
    reason = e.strerror or str(e)
    return (f"cannot read or write {str(path)!r}: {reason}; check the path and its folder, "
            f"and that the folder is writable.")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    from limbsim.model import ModelError

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["render"]:  # its own parser (limbsim.render.main) reads the rest
        from limbsim.render import main as render_main

        return render_main(argv[1:], prog="limbsim render")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help (0) or bad usage (EXIT_BAD_INPUT): return it, as documented
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. head)
        sys.stderr.close()
        return EXIT_OK
    except (ValueError, ModelError, KeyError) as e:
        msg = e.args[0] if e.args else str(e)
        print(f"limbsim {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # a path given that cannot be read or written (missing folder, a file
        # where a folder is needed, no permission, disk full)
        print(f"limbsim {args.command}: error: {_os_error_text(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # an environment problem the render module names (no GL backend)
        from limbsim.render import RenderError

        if isinstance(e, RenderError):
            print(f"limbsim {args.command}: error: {e}", file=sys.stderr)
            return EXIT_ENVIRONMENT
        raise


if __name__ == "__main__":
    raise SystemExit(main())
