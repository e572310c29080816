"""The ``--model`` side of ``limbsim statics``, ``solve`` and ``check``: any MuJoCo musculoskeletal model.

Posture values on the command line are degrees for hinges (radians with ``--radians``) and
metres for slides (``--set elbow_flexion_r=90``); everything printed is SI (``forces_N``,
``residual_Nm``). Exit codes are those of :mod:`limbsim.cli`.
"""

from __future__ import annotations

import argparse
import math
import sys
import textwrap
from typing import Any

import numpy as np

from limbsim.cli.common import (ACTIVATION_DIGITS, NOTE_WIDTH, _fixed, _holdable_loads_line,
                                _load_direction, _print_json)
from limbsim.cli.reactions import print_reactions, reactions_json
from limbsim.exit_codes import EXIT_CANNOT_HOLD, EXIT_OK, EXIT_SOLVER_FAILED
from limbsim.model.loading import load_generic_model
from limbsim.model.musculoskeletal import SiteSpec
from limbsim.model.elements import CoordinateKind, RANGE_TOLERANCE, SITE_LISTING
from limbsim.model.model import Model
from limbsim.statics.mechanics import PointLoad

__all__ = ["solve_any_model", "statics_any_model", "check_any_model", "parse_site", "parse_settings"]

PAPER_ONLY_OPTIONS = (("angles", "--angles"), ("segment_angles", "--segment-angles"))


def parse_site(text: str) -> SiteSpec:
    """``NAME=BODY:X,Y,Z`` (metres in the body's frame) as a :class:`SiteSpec`."""
    name, eq, rest = text.partition("=")
    body, colon, coords = rest.partition(":")
    parts = coords.split(",")
    if not (eq and colon and name.strip() and body.strip() and len(parts) == 3):
        raise ValueError(f"--add-site {text!r} must read NAME=BODY:X,Y,Z (metres in the body's frame), "
                         f"e.g. mc3_head_r=thirdmc_r:0.00024,-0.02629,0.001778.")
    try:
        pos = tuple(float(v) for v in parts)
    except ValueError:
        raise ValueError(f"--add-site {text!r}: X,Y,Z must be three numbers in metres; got {coords!r}.") from None
    return SiteSpec(name.strip(), body.strip(), pos)  # type: ignore[arg-type]


def parse_settings(model: Model, settings: list[str],
                   radians: bool) -> tuple[dict[str, float], dict[str, float]]:
    """``--set NAME=VALUE`` items as ``(posture in rad/m, values as typed)``, checked against the ranges."""
    posture: dict[str, float] = {}
    typed: dict[str, float] = {}
    for item in settings:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise ValueError(f"--set {item!r} must read NAME=VALUE, e.g. --set elbow_flexion_r=90 (degrees).")
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"--set {item!r}: {value!r} is not a number.") from None
        if not math.isfinite(number):
            raise ValueError(f"--set {item!r}: the value must be finite.")
        if name not in model.coordinate_names:
            model.checked_value(name, 0.0)  # raises: unknown (nearest names), coupled (its driver), free
        if name in typed:
            raise ValueError(f"--set {name} is given twice ({name}={typed[name]:g} and {item!r}); "
                             f"give each coordinate once.")
        coordinate = model.coordinate(name)
        hinge = coordinate.kind is CoordinateKind.HINGE
        si = math.radians(number) if hinge and not radians else number
        try:
            si = model.checked_value(name, si)
        except ValueError as exc:
            if hinge and not radians and coordinate.range is not None:
                lo, hi = (math.degrees(v) for v in coordinate.range)
                raise ValueError(f"--set {name}={number:g} deg is outside the range of {name!r}, "
                                 f"[{lo:.6g}, {hi:.6g}] deg (a value within "
                                 f"{math.degrees(RANGE_TOLERANCE):.2g} deg of a limit is that limit); "
                                 f"choose a value inside it.") from None
            raise ValueError(f"--set {item!r}: {exc}") from None
        posture[name] = si
        typed[name] = number
    for c in model.defaults_out_of_range(posture):
        hinge = c.kind is CoordinateKind.HINGE
        show = (lambda v: f"{v:.6g} rad") if radians or not hinge else (lambda v: f"{math.degrees(v):.6g} deg")
        unit = "m" if not hinge else "rad" if radians else "degrees"
        raise ValueError(f"Coordinate {c.name!r} is not set, and the model's default for it (qpos0 = "
                         f"{show(c.default)}) is outside its range [{show(c.range[0])}, "
                         f"{show(c.range[1])}]; pass --set {c.name}=VALUE ({unit}) inside the range.")
    return posture, typed


def _load(args: argparse.Namespace) -> Model:
    for attr, option in PAPER_ONLY_OPTIONS:
        if getattr(args, attr, None):
            raise ValueError(f"{option} is for the paper's arm; with --model give the posture with "
                             f"--set NAME=VALUE (degrees for hinges).")
    sites = [parse_site(text) for text in args.add_site]
    balanced = getattr(args, "balance", None)
    return load_generic_model(args.model, locked=args.lock, balanced=balanced, sites=sites)


def _site_id(model: Model, site: str, model_option: str) -> int:
    try:
        return model.load_site_id(site)
    except ValueError as exc:
        text = str(exc).replace("Add one with SiteSpec(name, body, pos) when loading.",
                                "Add one with --add-site NAME=BODY:X,Y,Z (metres in the body's frame).")
        text = text.replace(SITE_LISTING, f"limbsim info --model {model_option} lists them")
        raise ValueError(text) from None


def _site_loads(args: argparse.Namespace, model: Model) -> list[PointLoad]:
    if not math.isfinite(args.load) or args.load < 0:
        raise ValueError(f"--load {args.load} is not a finite non-negative number of newtons; give the "
                         f"magnitude and set the direction with --load-dir.")
    if args.load == 0:
        return []
    site = args.load_at if args.load_at is not None else model.default_load_site
    if site is None:
        raise ValueError(f"--load {args.load:g} N needs --load-at SITE, a site of {model.source} "
                         f"(limbsim info --model {args.model} lists them; add one with --add-site "
                         f"NAME=BODY:X,Y,Z), or --load 0 for gravity alone.")
    _site_id(model, site, args.model)  # unknown: nearest names suggested; one no balanced coordinate moves
    unit = _load_direction(args)
    return [PointLoad(site, tuple(args.load * unit))]


def _named(names, values) -> dict[str, float]:
    return {n: float(v) for n, v in zip(names, values)}


def _typed_unit(model: Model, name: str, radians: bool) -> str:
    """The unit a --set value was typed in: deg (or rad with --radians) for a hinge, m for a slide."""
    if model.coordinate(name).kind is CoordinateKind.HINGE:
        return "rad" if radians else "deg"
    return "m"


def _header(args: argparse.Namespace, model: Model, typed: dict[str, float],
            loads: list[PointLoad]) -> None:
    print(f"model: {model!r}")
    if typed:
        print("set: " + ", ".join(f"{n} {v:g} {_typed_unit(model, n, args.radians)}" for n, v in typed.items())
              + "; every other coordinate at the model's default")
    else:
        print("set: nothing; every coordinate at the model's default")
    held = len(model.coordinates) - len(model.balanced)
    if held:
        print(f"held by the world: {held} of {len(model.coordinates)} coordinates (locked or not balanced)")
    print(f"balanced by the muscles: {', '.join(model.balanced)}")
    if loads:
        print(f"load: {np.linalg.norm(loads[0].force_N):.6g} N at {loads[0].site}, force "
              f"({', '.join(f'{_fixed(v, 6):.6g}' for v in loads[0].force_N)}) N")
    else:
        print("load: none: gravity only")


def statics_any_model(args: argparse.Namespace) -> int:
    """``limbsim statics --model ...``."""
    from limbsim.statics.engine import compute_statics

    model = _load(args)
    posture, typed = parse_settings(model, args.set, args.radians)
    loads = _site_loads(args, model)
    st = compute_statics(model, posture, loads)
    j_names = st.joint_names
    if args.json:
        _print_json({
            "model": model.source,
            "posture": {c.name: float(st.qpos[c.qpos_index]) for c in model.coordinates},
            "balanced_joints": list(j_names),
            "locked": list(model.locked),
            "loads": [{"site": ld.site, "force_N": list(ld.force_N)} for ld in loads],
            "length_m": _named(st.muscle_names, st.curves.length_m),
            "moment_arms_m": {j: _named(st.muscle_names, st.moment_arms_m[k]) for k, j in enumerate(j_names)},
            "gravity_torque_Nm": _named(j_names, st.gravity_torque_Nm),
            "passive_torque_Nm": _named(j_names, st.passive_torque_Nm),
            "load_torque_Nm": _named(j_names, st.load_torque_Nm),
            "required_torque_Nm": _named(j_names, st.required_torque_Nm),
            "muscle_passive_force_N": _named(st.muscle_names, st.curves.passive_force_N),
            "muscle_active_force_N": _named(st.muscle_names, st.curves.active_force_N),
        })
        return EXIT_OK
    print("limbsim statics")
    _header(args, model, typed, loads)
    width = max(12, max(len(n) for n in j_names) + 2)
    print(f"\n{'coordinate':{width}s}{'gravity':>12s}{'passive':>12s}{'load':>12s}{'required':>12s}   [N m]")
    for k, name in enumerate(j_names):
        print(f"{name:{width}s}" + "".join(f"{_fixed(v, 4):12.4f}" for v in (
            st.gravity_torque_Nm[k], st.passive_torque_Nm[k], st.load_torque_Nm[k], st.required_torque_Nm[k])))
    print("\nrequired = what the muscles' tension (their passive part included) must supply; "
          "moment arms r = -dL/dq in --json.")
    return EXIT_OK


def _solve(args: argparse.Namespace):
    from limbsim.solve.posture_solver import PostureSolver

    model = _load(args)
    posture, typed = parse_settings(model, args.set, args.radians)
    loads = _site_loads(args, model)
    solver = PostureSolver(model, objective=args.objective, bounds=args.bounds or "physiological",
                           solver=args.solver)
    return model, typed, loads, solver.solve(posture, loads)


def _closed_loop_json(sol) -> dict[str, Any] | None:
    check = sol.closed_loop
    if check is None:
        return None
    return {"balance_Nm": _named(check.coordinate_names, check.balance_Nm),
            "max_abs_balance_Nm": check.max_abs_balance_Nm,
            "qacc": _named(check.coordinate_names, check.qacc),
            "max_abs_qacc": check.max_abs_qacc,
            "tolerance_Nm": check.tolerance_Nm,
            "success": check.success,
            "message": check.message}


def _exit_code(args: argparse.Namespace, sol, *, require_check: bool) -> int:
    res = sol.sharing
    if not res.success:
        if res.status.name == "INFEASIBLE":
            if not args.json:
                print(_holdable_loads_line(sol.min_load_N, sol.max_load_N), file=sys.stderr)
            return EXIT_CANNOT_HOLD
        return EXIT_SOLVER_FAILED
    if require_check and (sol.closed_loop is None or not sol.closed_loop.success):
        why = sol.closed_loop.message if sol.closed_loop is not None else sol.closed_loop_note
        print(f"limbsim {args.command}: closed-loop check failed: {why}", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    return EXIT_OK


def solve_any_model(args: argparse.Namespace, *, require_check: bool | None = None) -> int:
    """``limbsim solve --model ...`` (and ``check``)."""
    model, typed, loads, sol = _solve(args)
    res = sol.sharing
    require = args.check if require_check is None else require_check
    if args.json:
        out = {
            "status": res.status.name,
            "success": res.success,
            "message": res.message,
            "model": model.source,
            "objective": res.objective.value,
            "objective_value": res.objective_value,
            "objective_units": res.objective.units,
            "bounds": args.bounds or "physiological",
            "solver": res.solver,
            "iterations": res.iterations,
            "posture": dict(sol.posture),
            "balanced_joints": list(sol.balanced_joints),
            "locked": list(model.locked),
            "forces_N": sol.forces_by_name(),
            "activations": sol.activations_by_name(),
            "residual_Nm": _named(res.joint_names, res.residual_Nm),
            "required_torque_Nm": _named(res.joint_names, sol.required_torque_Nm),
            "dual_per_Nm": _named(res.joint_names, res.dual_Nm),
            "loads": [{"site": ld.site, "force_N": list(ld.force_N)} for ld in loads],
            "passive_force_N": _named(sol.muscle_names, sol.passive_force_N),
            "closed_loop": _closed_loop_json(sol),
            "closed_loop_note": sol.closed_loop_note,
            "backend_note": sol.backend_note,
        }
        if not res.success:
            out["deficit_Nm"] = None if res.deficit_Nm is None else _named(res.joint_names, res.deficit_Nm)
            out["short_coordinates"] = list(sol.short_coordinates)
            out["max_load_N"] = sol.max_load_N
            out["min_load_N"] = sol.min_load_N
        out.update(reactions_json(model, sol, loads))
        _print_json(out)
        return _exit_code(args, sol, require_check=require)
    print(f"limbsim {args.command}: {res.objective.value} with {res.solver}, {res.iterations} "
          f"iterations, status {res.status.name}")
    _header(args, model, typed, loads)
    print(res.message)
    if res.success:
        print(f"objective value {res.objective_value:.6g} {res.objective.units}; residual "
              f"{np.max(np.abs(res.residual_Nm)):.2e} N m")
        width = max(10, max(len(n) for n in sol.muscle_names) + 2)
        print(f"\n{'muscle':{width}s}{'force [N]':>12s}{'activation':>12s}{'passive [N]':>13s}")
        for n, f, a, p in zip(sol.muscle_names, sol.forces_N, sol.activations, sol.passive_force_N):
            shown = "n/a" if math.isnan(a) else f"{_fixed(a, ACTIVATION_DIGITS):.{ACTIVATION_DIGITS}f}"
            print(f"{n:{width}s}{_fixed(f, 3):12.3f}{shown:>12s}{_fixed(p, 3):13.3f}")
        print()
        print(textwrap.fill("activation = (F - F_PE) / (F0 FL) with MuJoCo's own muscle curves at the "
                            "muscle's length; F_PE is the passive force (passive [N]).", width=NOTE_WIDTH))
    if getattr(args, "reactions", False):  # check has no --reactions
        print_reactions(model, sol, loads)
    _print_closed_loop(sol)
    return _exit_code(args, sol, require_check=require)


def _print_closed_loop(sol) -> None:
    check = sol.closed_loop
    if check is None:
        if sol.sharing.success:
            print(f"closed loop: {sol.closed_loop_note}")
        return
    print(f"closed loop (MuJoCo, activations on the actuators, loads as xfrc_applied): "
          f"max |balance| {check.max_abs_balance_Nm:.3g} N m (tolerance {check.tolerance_Nm:g}), "
          f"max |qacc| {check.max_abs_qacc:.3g}; {check.message}")


def check_any_model(args: argparse.Namespace) -> int:
    """``limbsim check --model ...``: solve, then print the closed-loop balance per coordinate."""
    if args.json:
        return solve_any_model(args, require_check=True)
    model, typed, loads, sol = _solve(args)
    res = sol.sharing
    print(f"limbsim check: {res.objective.value} with {res.solver}, status {res.status.name}")
    _header(args, model, typed, loads)
    if not res.success:
        print(res.message)
        return _exit_code(args, sol, require_check=True)
    check = sol.closed_loop
    if check is not None:
        width = max(12, max(len(n) for n in check.coordinate_names) + 2)
        print(f"\n{'coordinate':{width}s}{'balance [N m]':>16s}{'qacc':>14s}")
        for n, b, q in zip(check.coordinate_names, check.balance_Nm, check.qacc):
            print(f"{n:{width}s}{b:16.3e}{q:14.3e}")
        print()
    _print_closed_loop(sol)
    return _exit_code(args, sol, require_check=True)
