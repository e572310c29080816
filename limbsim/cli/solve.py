"""``limbsim statics``, ``solve`` and ``check``: one loaded posture, its torques, its muscle forces.

Without ``--model`` the paper's arm (``--angles`` in degrees, ``--variant``, ...); with it any
MuJoCo model (:mod:`limbsim.cli.any_model`). Exit codes are those of :mod:`limbsim.cli`.
"""

from __future__ import annotations

import argparse
import math
import sys
import textwrap

import numpy as np

from limbsim.models.paper_arm.model import arm_build
from limbsim.cli.common import (ACTIVATION_DIGITS, NOTE_WIDTH, _add_posture_args,
                                _echo_posture_and_load, _fixed, _holdable_loads_line,
                                _joint_angles, _joint_dict, _loads, _paper_defaults,
                                _paper_only, _print_json)
from limbsim.cli.reactions import print_reactions, reactions_json
from limbsim.exit_codes import EXIT_CANNOT_HOLD, EXIT_OK, EXIT_SOLVER_FAILED

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    """Register ``statics``, ``solve`` and ``check`` on an argparse subparsers object."""
    p = sub.add_parser("statics", help="lengths, moment arms and joint torques of a posture",
                       description="Muscle-tendon lengths, moment arms, gravity and load torques "
                                   "and the torque the muscles must supply.",
                       epilog="example: limbsim statics --angles 0 90 0 --load 30 --load-at "
                              "hand_end")
    _add_posture_args(p)
    p.set_defaults(func=_cmd_statics)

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
                        "the shoulder; with --model the model's own set: myoarm its 7 arm "
                        "coordinates, an MJCF every coordinate not locked)")
    p.add_argument("--objective", default="F02", help="objective name or alias (default F02)")
    p.add_argument("--bounds", default=None, choices=["paper", "physiological"],
                   help="force bounds: 0..Fmax (paper, the default for the paper arm) or "
                        "activation in [0, 1] (physiological, the default with --model)")
    p.add_argument("--curves", default=None, choices=["paper", "millard", "mujoco"],
                   help="muscle curves of the paper arm (F_CE, F_PE, so the activations and the "
                        "physiological bounds): the paper's Eqs 10-11 (default), Millard 2012 "
                        "with MoBL-ARMS's parameters, or MuJoCo's own")
    p.add_argument("--solver", default="CLARABEL",
                   help="cvxpy solver (default CLARABEL) or SLSQP (the paper's SciPy solver)")
    p.add_argument("--check", action="store_true",
                   help="with --model: exit 4 unless MuJoCo holds the posture with the computed "
                        "activations (the closed-loop balance is always reported)")
    p.add_argument("--reactions", action="store_true",
                   help="print the joint reactions after the muscles: each joint's |F| and "
                        "world-frame force (--json always has them, with the moments and the "
                        "child-frame components; docs/joint_reactions.md)")
    p.set_defaults(func=_cmd_solve)

    p = sub.add_parser("check", help="solve a MuJoCo model's posture and check it in MuJoCo",
                       description="Static optimisation on a MuJoCo model (--model), then MuJoCo's "
                                   "closed-loop check: the activations set on the actuators, the "
                                   "loads applied, the generalised-force balance at the balanced "
                                   "coordinates (at most 1e-8 N m) and qacc.",
                       epilog="example: limbsim check --model myoelbow --set r_elbow_flex=90 "
                              "--load 0",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_posture_args(p, paper=False)
    p.add_argument("--balance", nargs="+", default=None, metavar="NAME",
                   help="coordinates the muscles must balance (default the model's own set: "
                        "myoarm its 7 arm coordinates, an MJCF every one not locked)")
    p.add_argument("--objective", default="F02", help="objective name or alias (default F02)")
    p.add_argument("--bounds", default=None, choices=["paper", "physiological"],
                   help="force bounds (default physiological)")
    p.add_argument("--solver", default="CLARABEL", help="cvxpy solver (default CLARABEL)")
    p.set_defaults(func=_cmd_check, check=True)


def run(args: argparse.Namespace) -> int:
    """The parsed ``statics``, ``solve`` or ``check`` command; returns its exit code."""
    return args.func(args)


def _cmd_statics(args: argparse.Namespace) -> int:
    from limbsim.models.paper_arm.model import load_model
    from limbsim.statics.engine import compute_statics

    if args.model is not None:
        from limbsim.cli.any_model import statics_any_model

        return statics_any_model(args)
    _paper_only(args)
    _paper_defaults(args)

    model = load_model(args.variant, centre_of_mass=args.com, forearm=args.forearm,
                       shoulder_girdle=args.shoulder_girdle)
    q = _joint_angles(args, model)
    loads = _loads(args, model)
    st = compute_statics(model, q, loads)
    if args.json:
        out = {
            "variant": arm_build(model).variant.value,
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
    build = arm_build(model)
    print(f"limbsim statics ({build.variant.value} model, COM {build.centre_of_mass.value}, "
          f"forearm {build.forearm.value}, shoulder girdle "
          f"{'moving' if build.shoulder_girdle else 'fixed'})")
    _echo_posture_and_load(args, st.joint_names, st.angles_rad)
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


def _cmd_solve(args: argparse.Namespace) -> int:
    from limbsim.models.paper_arm.model import load_model
    from limbsim.solve.posture_solver import PostureSolver

    _check_solver_objective(args)
    if args.model is not None:
        from limbsim.cli.any_model import solve_any_model

        if args.curves is not None:
            raise ValueError("--curves chooses the paper arm's muscle curves; a MuJoCo model "
                             "(--model) uses MuJoCo's own. Drop --curves with --model.")
        return solve_any_model(args)
    if args.check:
        raise ValueError("--check runs MuJoCo's closed-loop check on a MuJoCo model: give --model "
                         "(an MJCF file, myoelbow or myoarm).")
    _paper_only(args)
    _paper_defaults(args)

    model = load_model(args.variant, centre_of_mass=args.com, forearm=args.forearm,
                       shoulder_girdle=args.shoulder_girdle)
    q = _joint_angles(args, model)
    loads = _loads(args, model)
    kwargs = {} if args.balance is None else {"balanced": args.balance}
    curves = args.curves or "paper"
    solver = PostureSolver(model, objective=args.objective, bounds=args.bounds,
                           solver=args.solver, curves=curves, **kwargs)
    sol = solver.solve(q, loads)
    res = sol.sharing
    st = sol.statics
    if args.json:
        out = {
            "status": res.status.name,
            "success": res.success,
            "message": res.message,
            "variant": arm_build(model).variant.value,
            "curves": curves,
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
            "loads": [{"site": ld.site, "force_N": list(ld.force_N)} for ld in loads],
            "passive_force_N": dict(zip(sol.muscle_names, map(float, sol.hill.passive_force_N))),
        }
        if not res.success:
            out["deficit_Nm"] = (None if res.deficit_Nm is None
                                 else _joint_dict(res.joint_names, res.deficit_Nm))
            out["max_load_N"] = sol.max_load_N
            out["min_load_N"] = sol.min_load_N
        out.update(reactions_json(model, sol, loads))
        _print_json(out)
    else:
        print(f"limbsim solve ({arm_build(model).variant.value} model, {curves} muscle curves): "
              f"{res.objective.value} with "
              f"{res.solver}, {res.iterations} iterations, status {res.status.name}")
        _echo_posture_and_load(args, st.joint_names, st.angles_rad)
        print(res.message)
        if res.success:
            print(f"objective value {res.objective_value:.6g}{_unit_suffix(res.objective.units)}; "
                  f"residual "
                  f"{np.max(np.abs(res.residual_Nm)):.2e} N m")
            _print_forces(sol, args.bounds)
        if args.reactions:
            print_reactions(model, sol, loads)
    if res.success:
        return EXIT_OK
    if res.status.name == "INFEASIBLE":
        if not args.json:
            print(_holdable_loads_line(sol.min_load_N, sol.max_load_N), file=sys.stderr)
        return EXIT_CANNOT_HOLD
    return EXIT_SOLVER_FAILED  # a holdable load the solver did not solve: not the user's input


DIMENSIONLESS = ("1", "", "-")  # objective units that mean "no unit"


def _unit_suffix(units: str) -> str:
    """`` N^2`` after a value, nothing for a dimensionless one (not ``0.148 1``)."""
    return "" if units.strip() in DIMENSIONLESS else f" {units}"


def _check_solver_objective(args: argparse.Namespace) -> None:
    """SLSQP (the paper's solver) takes the smooth objectives only: say which solver to use."""
    from limbsim.sharing import Objective

    if str(args.solver).strip().upper() != "SLSQP":
        return
    try:
        objective = Objective.parse(args.objective)
    except ValueError:
        return  # the solver's own check names the objectives
    if objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        raise ValueError(f"--solver SLSQP solves the smooth objectives only (F01, F02, F03, "
                         f"sum_activation_power); --objective {args.objective} is non-smooth: "
                         f"use --solver CLARABEL (the default) or another cvxpy solver.")


def _cmd_check(args: argparse.Namespace) -> int:
    if args.model is None:
        raise ValueError("check runs MuJoCo's closed-loop check on a MuJoCo model: give --model (an "
                         "MJCF file, myoelbow or myoarm).")
    from limbsim.cli.any_model import check_any_model

    return check_any_model(args)


def _print_forces(sol, bounds: str) -> None:
    """The table of forces, activations and passive forces, and what its unusual values mean."""
    passive = sol.hill.passive_force_N
    print(f"\n{'muscle':10s}{'force [N]':>12s}{'activation':>12s}{'passive [N]':>13s}")
    for n, f, a, p in zip(sol.muscle_names, sol.forces_N, sol.activations, passive):
        shown = "n/a" if math.isnan(a) else f"{_fixed(a, ACTIVATION_DIGITS):.{ACTIVATION_DIGITS}f}"
        print(f"{n:10s}{_fixed(f, 3):12.3f}{shown:>12s}{_fixed(p, 3):13.3f}")
    negative = [n for n, a in zip(sol.muscle_names, sol.activations)
                if np.round(a, ACTIVATION_DIGITS) < 0]
    notes = ["activation = (F - F_PE) / F_CE (Eq. 13), with F_PE the passive force (passive [N]) "
             "and F_CE the active force at full activation, both at the muscle's length."]
    if negative:
        notes.append(
            f"A negative activation ({', '.join(negative)}) means the force is below the passive "
            f"force its stretched fibres give at this length without any activation. "
            + ("The paper's bounds (--bounds paper, 0 <= F <= Fmax) do not depend on length, so "
               "they allow it; --bounds physiological keeps every activation in [0, 1]."
               if bounds == "paper" else ""))
    if sol.slack_muscles:
        notes.append(f"n/a: {', '.join(sol.slack_muscles)} slack in this posture (path shorter "
                     f"than the tendon slack length): no active or passive force, activation "
                     f"undefined.")
    print()
    for note in notes:
        print(textwrap.fill(note, width=NOTE_WIDTH))

