"""``limbsim info --model NAME|PATH``: what a MuJoCo model holds, for choosing --set, --balance and --load-at.

Lists the independent coordinates (kind, range, default, whether the muscles balance them by
default), the joint couplings, the default load site, the sites by body, the bodies (their
parent and the coordinates that move them: a load on a body no balanced coordinate moves is
refused) and the muscles. Text shows hinge angles in degrees; ``--json`` is SI (rad, m, N).
"""

from __future__ import annotations

import argparse
import math
import textwrap
from typing import Any

__all__ = ["add_parser", "model_info", "run"]

LIST_WIDTH = 96  # characters per line of the wrapped name lists


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim info`` on an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "info", help="a MuJoCo model's coordinates, couplings, sites, bodies and muscles",
        description="What a MuJoCo model holds: its independent coordinates (ranges, defaults, "
                    "the default balanced set marked *), joint couplings, default load site, "
                    "sites by body, bodies with the coordinates that move them, and muscles. "
                    "Hinges in degrees; --json in SI units (rad, m, N).",
        epilog="example: limbsim info --model myoarm")
    p.add_argument("--model", required=True, metavar="MODEL",
                   help="an MJCF file, myoelbow or myoarm (these need pip install -e \".[myo]\")")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def model_info(model: Any) -> dict[str, Any]:
    """A :class:`~limbsim.model.model.Model` described as plain data (SI units)."""
    import mujoco  # noqa: PLC0415

    from limbsim.model.elements import CoordinateKind  # noqa: PLC0415

    m = model.mj_model
    bodies = model.body_names
    named = model.named
    added = {s.name: s for s in named.added_sites} if named is not None else {}
    return {
        "model": model.source,
        "description": named.description if named is not None else None,
        "coordinates": [{"name": c.name, "kind": c.kind.value,
                         "unit": "rad" if c.kind is CoordinateKind.HINGE else "m",
                         "range": list(c.range) if c.range is not None else None,
                         "default": c.default, "balanced_by_default": c.name in model.balanced}
                        for c in model.coordinates],
        "default_balanced": list(model.balanced),
        "couplings": [{"name": c.name, "follower": c.follower, "driver": c.driver,
                       "polycoef": list(c.polycoef)} for c in model.couplings],
        "held_joints": list(model.held_joints),
        "default_load_site": model.default_load_site,
        "added_sites": [{"name": s.name, "body": s.body, "at_origin_of": s.child, "meaning": s.meaning}
                        for s in added.values()],
        "sites": [{"name": name, "body": bodies[int(m.site_bodyid[i])]}
                  for i, name in enumerate(model.site_names)],
        "bodies": [{"name": name, "parent": bodies[int(m.body_parentid[b])] if b else None,
                    "moved_by": list(model.coordinates_moving_body(b))}
                   for b, name in enumerate(bodies)],
        "muscles": [{"name": mu.name, "fmax_N": mu.fmax_N, "transmission": mu.transmission,
                     "target": mu.target} for mu in model.muscles],
        "mujoco_version": mujoco.__version__,
    }


def _shown(value: float, unit: str) -> str:
    return f"{math.degrees(value):.6g} deg" if unit == "rad" else f"{value:.6g} m"


def _wrapped(label: str, names: list[str]) -> list[str]:
    return textwrap.wrap(f"{label}: {', '.join(names)}", width=LIST_WIDTH, initial_indent="  ",
                         subsequent_indent="      ", break_on_hyphens=False)


def _print_info(info: dict[str, Any]) -> None:
    print(f"model: {info['model']}" + (f" ({info['description']})" if info["description"] else ""))
    coordinates = info["coordinates"]
    print(f"\n{len(coordinates)} independent coordinates; * = balanced by default "
          f"({len(info['default_balanced'])}; --balance names others):")
    width = max(len(c["name"]) for c in coordinates) + 2
    for c in coordinates:
        limits = (f"[{_shown(c['range'][0], c['unit'])}, {_shown(c['range'][1], c['unit'])}]"
                  if c["range"] is not None else "unlimited")
        mark = "*" if c["balanced_by_default"] else " "
        print(f"{mark} {c['name']:{width}s}{c['kind']:7s}{limits:32s}default {_shown(c['default'], c['unit'])}")
    if info["couplings"]:
        print(f"\n{len(info['couplings'])} couplings (follower <- driver: q_f = q0_f + c0 + c1 x + ... + c4 x^4, "
              f"x = q_d - q0_d; set the driver):")
        width = max(len(c["follower"]) for c in info["couplings"]) + 2
        for c in info["couplings"]:
            coefficients = " ".join(f"{v:.6g}" for v in c["polycoef"])
            print(f"  {c['follower']:{width}s}<- {c['driver'] or '(fixed)'}   polycoef {coefficients}")
    if info["held_joints"]:
        print("\nfree and ball joints (held by the world): " + ", ".join(info["held_joints"]))
    site = info["default_load_site"]
    if site is not None:
        where = next(s["body"] for s in info["sites"] if s["name"] == site)
        meaning = next((f", added by limbsim: the {s['meaning']}" for s in info["added_sites"]
                        if s["name"] == site), "")
        print()
        print(textwrap.fill(f"default load site (--load-at): {site} on {where}{meaning}", width=LIST_WIDTH,
                            subsequent_indent="    "))
    else:
        print("\ndefault load site: none (give --load-at SITE for a load)")
    by_body: dict[str, list[str]] = {}
    for s in info["sites"]:
        by_body.setdefault(s["body"], []).append(s["name"])
    print(f"\n{len(info['sites'])} sites, by body:")
    for body, names in by_body.items():
        print("\n".join(_wrapped(body, names)))
    print(f"\n{len(info['bodies'])} bodies (parent; the coordinates that move it):")
    for b in info["bodies"]:
        moved = ", ".join(b["moved_by"]) if b["moved_by"] else "none (held by the world)"
        print("\n".join(textwrap.wrap(f"{b['name']} ({b['parent'] or 'root'}): {moved}", width=LIST_WIDTH,
                                      initial_indent="  ", subsequent_indent="      ")))
    muscles = info["muscles"]
    print(f"\n{len(muscles)} muscles (F0; transmission and its target):")
    width = max(len(mu["name"]) for mu in muscles) + 2
    for mu in muscles:
        print(f"  {mu['name']:{width}s}{mu['fmax_N']:10.1f} N   {mu['transmission']} {mu['target']}")


def run(args: argparse.Namespace) -> int:
    """The parsed ``limbsim info`` command; returns its exit code."""
    from limbsim.cli.common import _print_json  # noqa: PLC0415
    from limbsim.exit_codes import EXIT_OK  # noqa: PLC0415
    from limbsim.model.loading import load_generic_model  # noqa: PLC0415

    info = model_info(load_generic_model(args.model))
    if args.json:
        _print_json(info)
    else:
        _print_info(info)
    return EXIT_OK
