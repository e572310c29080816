"""``limbsim capability``: the force polytope of one posture (:mod:`limbsim.capability`) on the command line.

The posture, the model, ``--balance``, ``--add-site`` and ``--load-at`` read as in ``limbsim
solve``. The polytope is of the force the end site *exerts* on its surroundings (world frame,
N): a load ``w`` at the site (``solve --load-dir``) is held iff ``-w`` is in it, so the largest
downward load ``solve`` reports is the polytope's largest force straight up. Gravity enters the
torque the muscles must supply; no other load is applied. Exit codes are those of
:mod:`limbsim.cli` (2: no site force lets the muscles hold the posture).
"""

from __future__ import annotations

from limbsim.models.paper_arm.model import arm_build
import argparse
import math
from typing import Any

import numpy as np

__all__ = ["add_parser", "capability_inputs", "run"]

SIGN_NOTE = ("forces the site exerts on its surroundings, world frame; a load w applied to the "
             "site is held iff -w is in the polytope")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim capability`` on an argparse subparsers object; returns its parser."""
    from limbsim.cli.common import _add_posture_args  # noqa: PLC0415

    p = subparsers.add_parser(
        "capability", help="the polytope of end-site forces the muscles can hold in a posture",
        description="The force polytope of one posture: every force the end site can exert with "
                    "the muscles within their bounds, the balanced joints holding gravity: its "
                    "vertices and facets (N, world frame), volume, isotropic force, Chebyshev "
                    "ball, weakest and largest directions. Where the balanced joints resist no "
                    "force along some directions, it says so and gives the polytope in the "
                    "subspace they resist.",
        epilog="example: limbsim capability --angles 0 90 0 --json")
    _add_posture_args(p, load=False)
    p.add_argument("--load-at", default=None, metavar="SITE",
                   help="the end site whose forces are asked (paper arm: default hand_end; with "
                        "--model a site of that model, default its load site: myoarm "
                        "mc3_head_r; limbsim info lists the sites)")
    p.add_argument("--balance", nargs="+", default=None, metavar="JOINT",
                   help="joints the muscles must balance (default as in solve: elbow wrist for "
                        "the paper arm, the model's own set with --model)")
    p.add_argument("--bounds", default=None, choices=["paper", "physiological"],
                   help="muscle force bounds: 0..Fmax (paper, the paper arm's default) or "
                        "F_PE..F_PE + F_CE (physiological, the default with --model)")
    return p


def _unit_loads_jacobian(model, posture, site: str, load_type) -> np.ndarray:
    """(Z, 3) torques of 1 N loads along world x, y, z at ``site`` (columns of ``J_site^T``)."""
    from limbsim.statics.engine import compute_statics  # noqa: PLC0415

    return np.array([compute_statics(model, posture, [load_type(site, tuple(e))]).load_torque_Nm
                     for e in np.eye(3)]).T


def capability_inputs(args: argparse.Namespace) -> tuple[dict[str, Any], tuple[np.ndarray, ...]]:
    """The parsed command's description (model, posture, site, balanced joints, bounds) and the
    arrays of :func:`limbsim.capability.force_polytope`: ``A`` (J, K) [m], ``lower``, ``upper``
    (K,) [N], ``b`` (J,) [N·m] and ``Jb`` (J, 3) [N·m per N], over the balanced joints."""
    from limbsim.solve.posture_solver import PostureSolver  # noqa: PLC0415

    if args.model is not None:
        from limbsim.cli.any_model import _load, _site_id, parse_settings  # noqa: PLC0415
        from limbsim.statics.mechanics import PointLoad  # noqa: PLC0415
        from limbsim.statics.engine import compute_statics  # noqa: PLC0415

        model = _load(args)
        posture, _ = parse_settings(model, args.set, args.radians)
        site = args.load_at if args.load_at is not None else model.default_load_site
        if site is None:
            raise ValueError(f"{model.source} has no default load site; name the end site with "
                             f"--load-at SITE (limbsim info --model {args.model} lists them; add "
                             f"one with --add-site NAME=BODY:X,Y,Z).")
        _site_id(model, site, args.model)
        bounds = args.bounds or "physiological"
        solver = PostureSolver(model, bounds=bounds)
        st = compute_statics(model, posture, [])
        active, passive = st.curves.active_force_N, st.curves.passive_force_N
        jac = _unit_loads_jacobian(model, posture, site, PointLoad)
        described = {"model": model.source,
                     "posture": {c.name: float(st.qpos[c.qpos_index]) for c in model.coordinates},
                     "posture_units": {c.name: "m" if c.kind.value == "slide" else "rad"
                                       for c in model.coordinates}}
    else:
        from limbsim.cli.common import _joint_angles, _paper_defaults, _paper_only  # noqa: PLC0415
        from limbsim.statics.mechanics import PointLoad  # noqa: PLC0415
        from limbsim.models.paper_arm.model import load_model  # noqa: PLC0415

        _paper_only(args)
        _paper_defaults(args)
        model = load_model(args.variant, centre_of_mass=args.com, forearm=args.forearm,
                           shoulder_girdle=args.shoulder_girdle)
        q = _joint_angles(args, model)
        site, bounds = args.load_at, args.bounds
        model.site_id(site)  # raises with the list of sites
        kwargs = {} if args.balance is None else {"balanced": args.balance}
        solver = PostureSolver(model, bounds=bounds, **kwargs)
        sol = solver.solve(q, [])  # unloaded: the statics and the muscles' Hill state
        st, active, passive = sol.statics, sol.hill.active_force_N, sol.hill.passive_force_N
        jac = _unit_loads_jacobian(model, q, site, PointLoad)
        described = {"model": f"paper arm, {arm_build(model).variant.value}",
                     "angles_rad": {n: float(v) for n, v in zip(st.joint_names, st.angles_rad)}}
    rows = [st.joint_names.index(j) for j in solver.balanced]
    lower, upper = solver.problem.formulation.force_bounds(active, passive)
    described.update(site=site, balanced_joints=list(solver.balanced), bounds=str(bounds))
    return described, (st.moment_arms_m[rows], lower, upper, st.required_torque_Nm[rows],
                       jac[rows])


def _largest(p) -> tuple[np.ndarray, float]:
    """The vertex farthest from the origin: the largest force in the resisted subspace [N]
    (a norm's maximum over a polytope is at a vertex), as (unit direction, force)."""
    if not len(p.vertices_N):
        return np.full(3, math.nan), math.nan
    norms = np.linalg.norm(p.vertices_N, axis=1)
    k = int(np.argmax(norms))
    return (p.vertices_N[k] / norms[k] if norms[k] > 0 else np.full(3, math.nan)), float(norms[k])


def _subspace_note(p) -> str:
    if not len(p.unresisted_directions):
        return ""
    dirs = "; ".join(_vec(u) for u in p.unresisted_directions)
    return (f"The balanced joints resist no force along {dirs}: the site holds any force along "
            f"it, so the polytope is unbounded that way and is given in the "
            f"{p.dimension}-dimensional subspace they resist (vertices still as 3-vectors).")


def _vec(v) -> str:
    return "(" + ", ".join(f"{float(x) + 0.0:.3g}" for x in v) + ")"


def run(args: argparse.Namespace) -> int:
    """The parsed ``limbsim capability`` command; returns its exit code."""
    from limbsim.capability import CapabilityStatus, force_polytope  # noqa: PLC0415
    from limbsim.cli.common import _print_json  # noqa: PLC0415
    from limbsim.exit_codes import EXIT_CANNOT_HOLD, EXIT_OK  # noqa: PLC0415

    described, arrays = capability_inputs(args)
    p = force_polytope(*arrays)
    direction, force = _largest(p)
    code = EXIT_CANNOT_HOLD if p.status is CapabilityStatus.EMPTY else EXIT_OK
    if args.json:
        out = {**described, "status": p.status.name, "success": p.success, "message": p.message,
               "sign": SIGN_NOTE, "dimension": p.dimension, "method": p.method,
               "vertices_N": p.vertices_N.tolist(), "facet_normals": p.facet_normals.tolist(),
               "facet_offsets_N": p.facet_offsets_N.tolist(), "volume": float(p.volume),
               "volume_unit": p.volume_unit, "isotropic_force_N": p.isotropic_force_N,
               "weakest_direction": p.weakest_direction.tolist(),
               "largest_force_N": force, "largest_direction": direction.tolist(),
               "chebyshev_centre_N": p.chebyshev_centre_N.tolist(),
               "chebyshev_radius_N": p.chebyshev_radius_N,
               "resisted_directions": p.resisted_directions.tolist(),
               "unresisted_directions": p.unresisted_directions.tolist()}
        if len(p.unresisted_directions):
            out["subspace_note"] = _subspace_note(p)
        _print_json(out)
        return code
    posture = described.get("angles_rad") or described["posture"]
    units = described.get("posture_units", {})
    shown = ", ".join(f"{n} {posture[n]:.6g} m" if units.get(n) == "m" else
                      f"{n} {math.degrees(posture[n]):.6g} deg" for n in described["balanced_joints"])
    print(f"limbsim capability ({described['model']}, {described['bounds']} bounds): forces "
          f"{described['site']} can exert; balanced {', '.join(described['balanced_joints'])}")
    print(f"posture of the balanced joints: {shown}")
    print(f"{p.status.name}: {p.message}")
    if p.status is CapabilityStatus.OK:
        measure = {3: "volume", 2: "area", 1: "length"}.get(p.dimension, "volume")
        if math.isfinite(p.isotropic_force_N):
            print(f"{measure} {p.volume:.6g} {p.volume_unit}; isotropic force "
                  f"{p.isotropic_force_N:.2f} N")
            print(f"weakest direction {_vec(p.weakest_direction)}: {p.isotropic_force_N:.2f} N; "
                  f"largest {_vec(direction)}: {force:.2f} N")
        else:  # the origin is outside P
            print(f"{measure} {p.volume:.6g} {p.volume_unit}; no isotropic force: the posture "
                  f"cannot be held without a force at the site (the origin is outside the "
                  f"polytope)")
            print(f"largest {_vec(direction)}: {force:.2f} N")
    note = _subspace_note(p)
    if note:
        print(note)
    return code
