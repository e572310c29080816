"""``limbsim render``: an image of a posture, of the paper's arm or of any MuJoCo model.

Both draw with :class:`limbsim.render.Renderer`. Without ``--model`` the paper arm drawn as the
paper's figures (the ``paper`` or ``shaded`` style, options of :func:`_parser`), or with
``--figures`` the paper's own figures and video (:mod:`limbsim.models.paper_arm.figures`); with
``--model`` any MuJoCo model in its own geometry (the ``mujoco`` style, options of
:func:`_model_parser`: the posture and load options of ``limbsim solve --model``). :func:`limbsim.cli.main` hands ``limbsim render ...`` to
:func:`main`, which reads the rest itself. Exit codes are those of :mod:`limbsim.cli`: 0
written; 1 bad input (checked before any OpenGL context is made); 2 the load cannot be held
(the image is still written, with gray muscles); 3 no OpenGL backend or no ffmpeg, or MuJoCo
drew a frame without the limb (one line, nothing written); 4 (``--model``) the solver failed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from limbsim import render
from limbsim.cli.any_model import _load, _site_loads, parse_settings
from limbsim.cli.common import _add_posture_args, _echo_posture, _joint_angles, _json_safe, _Parser
from limbsim.exit_codes import (EXIT_BAD_INPUT, EXIT_CANNOT_HOLD, EXIT_ENVIRONMENT, EXIT_OK,
                                EXIT_SOLVER_FAILED)
from limbsim.models.paper_arm.figures import PAPER_LOAD_N
from limbsim.render import (ACTIVATION_RANGE, BACKENDS, IMAGE_FORMATS, SEGMENT_SITES, ColorBy,
                            Framing, MujocoView, Renderer, RenderError, Style, fitted_image_size,
                            muscle_colours, save_image, select_backend)
from limbsim.render.files import _check_output_path

if TYPE_CHECKING:
    from limbsim.model.model import Model

__all__ = ["add_parser", "main", "model_main", "run"]

PROG = "limbsim render"


def add_parser(sub) -> None:
    """List ``render`` in ``limbsim --help``; :func:`limbsim.cli.main` hands ``limbsim render
    ...`` to :func:`main`, which parses the rest with its own parser."""
    sub.add_parser("render", add_help=False,
                   help="an image of a posture (paper style, or coloured by activation/force); "
                        "see `limbsim render --help`")


def run(args: argparse.Namespace) -> int:
    """Not reached from :func:`limbsim.cli.main`, which hands ``limbsim render ...`` to
    :func:`main` before the common parser: the common parser holds no render option, so a
    namespace it parsed is ``limbsim render`` without options (usage, exit 1)."""
    return main([])


def _parser(prog: str = PROG) -> argparse.ArgumentParser:
    """The paper arm's ``limbsim render`` options (:class:`~limbsim.cli.common._Parser` reads
    -1e0 and -1. as numbers, as every limbsim command)."""
    p = _Parser(
        prog=prog, allow_abbrev=False,  # --angle is not --angles: an option is written whole
        description="Render a posture offscreen (PNG or JPEG), or the paper's figures and video. "
                    "The camera is fitted to the limb, and the image's size to its shape unless "
                    "--width and --height are given; muscle activations are coloured on a "
                    "fixed 0-1 scale unless --auto-range or --value-range is given. The main "
                    "muscles are named beside their paths (the most active ones with "
                    "--color-by) and a scale bar gives the length. A render that draws no limb "
                    "is an error (exit 3), never a blank image.",
        epilog=f"example: {prog} --out elbow90.png --angles 0 90 0 --color-by activation "
               f"(--backend osmesa to choose OpenGL's backend). Any MuJoCo model: {prog} "
               f"--model MODEL ... (options: {prog} --model myoelbow --help)")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="OpenGL backend (default: MUJOCO_GL, else egl, else osmesa)")
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--out", metavar="FILE",
                        help="image to write: .png, or .jpg/.jpeg for JPEG; its folder must "
                             "exist")
    target.add_argument("--figures", metavar="DIR",
                        help="write the paper's figures and the flexion video into DIR "
                             "(created if missing; its parent folder must exist)")
    p.add_argument("--angles", nargs=3, type=float, default=[0.0, 90.0, 0.0],
                   metavar=("SH", "EL", "WR"),
                   help="joint angles in degrees, relative to the parent segment (default 0 90 0)")
    p.add_argument("--segment-angles", action="store_true",
                   help="read --angles as the paper's absolute segment rotations (Table 2)")
    p.add_argument("--radians", action="store_true", help="--angles are in radians")
    p.add_argument("--variant", default="anatomical", choices=["anatomical", "paper"],
                   help="muscle routing: anatomical (the reference model's via points and "
                        "elbow wrapping, default) or paper (origin, insertion and one special "
                        "point per crossed joint, the paper's Sec. 2.3)")
    p.add_argument("--style", default="paper", choices=[s.value for s in Style if s.draws_lines],
                   help="paper: flat black segments and gray muscles on white, as the paper's "
                        "figures (default); shaded: lit 3D capsules")
    p.add_argument("--color-by", default=None, choices=[c.value for c in ColorBy],
                   help="colour the muscles by the F02 solution holding --load")
    p.add_argument("--value-range", nargs=2, type=float, default=None, metavar=("LOW", "HIGH"),
                   help="ends of the colour scale (default: 0 1 for activation, 0 to the "
                        "largest force for force)")
    p.add_argument("--auto-range", action="store_true",
                   help="scale the colours from 0 to this image's largest value instead")
    p.add_argument("--load", type=float, default=PAPER_LOAD_N, metavar="NEWTONS",
                   help="weight at --load-at, N (default 30; 0 = none)")
    p.add_argument("--load-at", default="hand_end", metavar="SITE",
                   help="model site the load hangs from: hand_end (default), hand_com, ...; "
                        "an arrow marks it")
    p.add_argument("--width", type=int, default=None, metavar="PX",
                   help="image width in pixels (at least 16; default: fitted to the limb, 800 "
                        "on the longer side)")
    p.add_argument("--height", type=int, default=None, metavar="PX",
                   help="image height in pixels (at least 16; default: fitted to the limb, 800 "
                        "on the longer side)")
    p.add_argument("--label", default=None, metavar="TEXT",
                   help="text written at the top right of the --out image")
    p.add_argument("--no-scale-bar", action="store_true",
                   help="leave out the length scale bar at the bottom left")
    p.add_argument("--no-muscle-names", action="store_true",
                   help="leave out the muscles' names (default: the main muscles, or the most "
                        "active ones with --color-by)")
    p.add_argument("--no-video", action="store_true", help="with --figures: skip the MP4 video")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(command="render")  # named in the warnings limbsim.cli.common prints
    return p


def _render_one(args: argparse.Namespace, model: Model) -> tuple[dict[str, Any], str]:
    """Render the posture of ``args`` to ``args.out``; returns (JSON info, unsolved message)."""
    from limbsim.statics.mechanics import downward_load
    from limbsim.solve.posture_solver import PostureSolver

    out = _check_output_path(args.out, suffixes=tuple(IMAGE_FORMATS), what="--out image")
    value_range = _value_range(args)
    q = model.check_joint_angles(_joint_angles(args, model))  # warns of radians read as degrees
    model.site_id(args.load_at)
    if not (math.isfinite(args.load) and args.load >= 0):
        raise ValueError(f"--load {args.load} is not a finite non-negative number of newtons.")
    values, message = None, ""
    if args.color_by is not None:
        loads = [downward_load(args.load, args.load_at)] if args.load > 0 else []
        sol = PostureSolver(model, objective="F02").solve(q, loads)
        if sol.success:
            values = sol.activations if args.color_by == "activation" else sol.forces_N
        else:
            values, message = np.full(model.n_muscles, np.nan), sol.message
    width, height = fitted_image_size(model, q, width=args.width, height=args.height,
                                      load_site=args.load_at, show_load=args.load > 0,
                                      colour_bar=args.color_by is not None,
                                      label=bool(args.label), scale_bar=not args.no_scale_bar)
    with Renderer(model, width=width, height=height, backend=args.backend) as r:
        image = r.render(q, style=args.style, color_by=args.color_by, values=values,
                         value_range=value_range, load_site=args.load_at,
                         show_load=args.load > 0, label=args.label,
                         scale_bar=not args.no_scale_bar,
                         muscle_labels=None if args.no_muscle_names else "auto")
        labelled = list(r.labelled)
        pixels = {n: [round(float(c), 2) for c in r.project(p)]
                  for n, p in zip(SEGMENT_SITES, r.site_positions(q, SEGMENT_SITES))}
        backend = r.backend
    colours = muscle_colours(model.muscle_names, values, args.color_by, value_range=value_range)
    save_image(image, out)
    return {"backend": backend, "out": str(out), "shape": list(image.shape),
            "joint_angles_rad": [float(v) for v in q], "pixels": pixels,
            "muscles_named": labelled,
            "value_range": list(colours.value_range) if colours.value_range else None,
            "solved": not message, "message": message}, message


def _value_range(args: argparse.Namespace) -> tuple[float, float] | None:
    """The colour scale the options ask for; None = 0 to the image's largest value."""
    if args.color_by is None and (args.value_range is not None or args.auto_range):
        raise ValueError("--value-range and --auto-range set the colour scale of --color-by; "
                         "add --color-by activation or --color-by force.")
    if args.value_range is not None:
        if args.auto_range:
            raise ValueError("--value-range and --auto-range contradict each other; give one.")
        low, high = args.value_range
        if not (math.isfinite(low) and math.isfinite(high) and high > low):
            raise ValueError(f"--value-range {low:g} {high:g} must be two finite numbers, LOW "
                             f"< HIGH (e.g. --value-range 0 1).")
        return (low, high)
    if args.auto_range or args.color_by != ColorBy.ACTIVATION.value:
        return None
    return ACTIVATION_RANGE


def _check_figures_dir(folder: str) -> Path:
    """``--figures DIR``: DIR is created, but not its parents (as --out needs its folder)."""
    if not str(folder).strip():
        raise ValueError("The --figures folder name is empty; give a folder such as renders.")
    p = Path(folder)
    if p.exists() and not p.is_dir():
        raise ValueError(f"--figures {folder!r} is a file; give a folder.")
    if not p.parent.is_dir():
        raise ValueError(f"The parent folder of --figures {folder!r} does not exist; create "
                         f"{str(p.parent)!r} first.")
    return p


def _asks_for_model(argv: Sequence[str]) -> bool:
    """True when ``argv`` names a model with ``--model`` (before any ``--``)."""
    for arg in argv:
        if arg == "--":
            return False
        if arg == "--model" or arg.startswith("--model="):
            return True
    return False


def main(argv: Sequence[str] | None = None, *, prog: str = PROG) -> int:
    """``limbsim render``; returns a :mod:`limbsim.cli` exit code.

    With ``--model MODEL`` (an MJCF file, ``myoelbow`` or ``myoarm``) the command is
    :func:`model_main`: any MuJoCo model in its own geometry (the renderer's ``mujoco`` style),
    with options of its own (``limbsim render --model myoelbow --help``).

    0 written; 1 bad input; 2 the load cannot be held (the image is still written, with gray
    muscles); 3 no OpenGL backend or no ffmpeg (the message says what to install), or MuJoCo
    drew a frame without the limb (:class:`BlankRenderError`: one line, nothing written).
    Inputs are checked before any OpenGL context is made.
    """
    from limbsim.models.paper_arm.figures import render_paper_figures
    from limbsim.models.paper_arm.model import ModelError, load_model

    argv = list(sys.argv[1:] if argv is None else argv)
    if _asks_for_model(argv):  # any MuJoCo model: its own options
        return model_main(argv, prog=prog)
    try:
        args = _parser(prog).parse_args(argv)
    except SystemExit as e:
        return EXIT_OK if e.code == 0 else EXIT_BAD_INPUT
    start = time.perf_counter()
    message = ""
    try:
        model = load_model(args.variant)
        if args.figures is not None:
            figures = _check_figures_dir(args.figures)
            given = [o for o, v in (("--color-by", args.color_by),
                                    ("--value-range", args.value_range),
                                    ("--auto-range", args.auto_range), ("--label", args.label),
                                    ("--no-scale-bar", args.no_scale_bar),
                                    ("--no-muscle-names", args.no_muscle_names)) if v]
            if given:
                raise ValueError(f"{', '.join(given)} apply to --out; the figures use their "
                                 f"own settings (activation on the 0-1 scale, each figure's "
                                 f"name as its label, a scale bar and the muscles' names).")
            paths = render_paper_figures(figures, model=model, backend=args.backend,
                                         width=args.width, height=args.height,
                                         video=not args.no_video)
            info: dict[str, Any] = {"backend": select_backend(args.backend),
                                    "written": [str(p) for p in paths]}
        else:
            info, message = _render_one(args, model)
    except RenderError as e:
        if args.json:
            print(json.dumps({"error": str(e)}))
        print(f"{prog}: {e}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except (ValueError, ModelError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # --out or --figures names a path that cannot be written
        path = e.filename if e.filename is not None else (args.out or args.figures)
        print(f"{prog}: error: cannot write {str(path)!r}: {e.strerror or e}; check the path and "
              f"that its folder is writable.", file=sys.stderr)
        return EXIT_BAD_INPUT
    info["seconds"] = round(time.perf_counter() - start, 3)
    if message:
        print(f"{prog}: {message} (muscles drawn gray)", file=sys.stderr)
    if args.json:
        print(json.dumps(info))
    else:
        if args.out is not None:  # the posture drawn, as read from --angles (deg and rad)
            from limbsim.models.paper_arm.model import JOINT_NAMES

            _echo_posture(args, JOINT_NAMES, np.array(info["joint_angles_rad"]))
        print(f"wrote {args.out or args.figures} with the {info['backend']} backend in "
              f"{info['seconds']:.2f} s")
    return EXIT_CANNOT_HOLD if message else EXIT_OK


# -- any MuJoCo model: ``limbsim render --model ...`` ------------------------------------

PAPER_RENDER_OPTIONS = (("angles", "--angles"), ("segment_angles", "--segment-angles"),
                        ("variant", "--variant"), ("style", "--style"),
                        ("value_range", "--value-range"), ("auto_range", "--auto-range"),
                        ("figures", "--figures"), ("no_video", "--no-video"))
"""Options of the paper arm's ``limbsim render`` that mean nothing with ``--model``."""


def _model_parser(prog: str) -> argparse.ArgumentParser:
    """``limbsim render --model``'s options."""
    p = _Parser(
        prog=prog, allow_abbrev=False,  # --angle is not --angles: an option is written whole
        description="Render a posture of any MuJoCo musculoskeletal model (an MJCF file, "
                    "myoelbow or myoarm) in MuJoCo's own geometry (PNG or JPEG). With --color-by "
                    "activation the posture is first solved by static optimisation and each "
                    "muscle's tendon is coloured by its activation on the fixed 0-1 scale; "
                    "without it the tendons keep the model's own colours. A load that cannot be "
                    "held still writes the image, with gray tendons, and exits 2.",
        epilog=f"example: {prog} --model myoelbow --set r_elbow_flex=90 --load 0 "
               f"--color-by activation --out myoelbow90.png")
    _add_posture_args(p, paper=False)  # --radians, --load(-at, -dir), --json, --model, --set...
    for action in p._actions:  # argparse has no public way to change an added option
        if action.dest == "model":
            action.required = True
            action.help = ("an MJCF file, myoelbow or myoarm (these need pip install -e "
                           "\".[myo]\"); without --model, limbsim render draws the paper's arm")
    p.add_argument("--balance", nargs="+", default=None, metavar="NAME",
                   help="coordinates the muscles must balance (default: a named model's own set, "
                        "e.g. myoarm's 7 arm coordinates; for an MJCF every one not locked)")
    p.add_argument("--objective", default="F02",
                   help="objective name or alias of the solve behind --color-by (default F02)")
    p.add_argument("--bounds", default=None, choices=["paper", "physiological"],
                   help="force bounds of that solve (default physiological)")
    p.add_argument("--solver", default="CLARABEL", help="cvxpy solver (default CLARABEL)")
    p.add_argument("--color-by", default=None, choices=[c.value for c in render.ColorBy],
                   metavar=render.ColorBy.ACTIVATION.value,
                   help="activation: solve the posture and colour each muscle's tendon by its "
                        "activation on the 0-1 scale (default: the model's own colours)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="image to write: .png, or .jpg/.jpeg for JPEG; its folder must exist")
    p.add_argument("--width", type=int, default=800, metavar="PX",
                   help="image width in pixels (default 800; at least 16)")
    p.add_argument("--height", type=int, default=800, metavar="PX",
                   help="image height in pixels (default 800; at least 16)")
    p.add_argument("--view-azimuth", type=float, default=0.0, metavar="DEG",
                   help="camera azimuth about +Z in degrees, MuJoCo's free-camera angle (default "
                        "0: looking along +X, the right side of MyoSuite's arm)")
    p.add_argument("--view-elevation", type=float, default=0.0, metavar="DEG",
                   help="camera elevation in degrees, negative looks down, strictly between -90 "
                        "and 90 (default 0)")
    p.add_argument("--framing", default=Framing.BALANCED.value, choices=[f.value for f in Framing],
                   help="fit the camera to the limb the balanced coordinates move (balanced, "
                        "default) or to the whole model (model)")
    p.add_argument("--label", default=None, metavar="TEXT",
                   help="text written at the top right of the image")
    p.add_argument("--no-scale-bar", action="store_true",
                   help="leave out the length scale bar at the bottom left")
    p.add_argument("--no-muscle-names", action="store_true",
                   help="leave out the muscles' names (default: the most active ones with "
                        "--color-by activation, else those with the longest paths in view)")
    p.add_argument("--backend", choices=render.BACKENDS, default=None,
                   help="OpenGL backend (default: MUJOCO_GL, else egl, else osmesa)")
    for attr, option in PAPER_RENDER_OPTIONS:  # refused with a message, not argparse's
        nargs = {"angles": 3, "value_range": 2, "figures": None, "variant": None,
                 "style": None}.get(attr, 0)
        if nargs == 0:
            p.add_argument(option, dest=attr, action="store_true", help=argparse.SUPPRESS)
        else:
            p.add_argument(option, dest=attr, nargs=nargs, default=None, help=argparse.SUPPRESS)
    return p


def _view(args: argparse.Namespace):
    """``--view-azimuth`` and ``--view-elevation`` (degrees) as a
    :class:`~limbsim.render.MujocoView`."""
    for option, value in (("--view-azimuth", args.view_azimuth),
                          ("--view-elevation", args.view_elevation)):
        if not math.isfinite(value):
            raise ValueError(f"{option} {value} must be a finite number of degrees.")
    if not abs(args.view_elevation) < 90.0:
        raise ValueError(f"--view-elevation {args.view_elevation:g} must lie strictly between -90 "
                         f"and 90 degrees (a camera looking straight up or down has no 'up' in "
                         f"the image); e.g. --view-elevation -10 looks a little down.")
    return MujocoView(azimuth_rad=math.radians(args.view_azimuth),
                      elevation_rad=math.radians(args.view_elevation))


def _render_model(args: argparse.Namespace) -> tuple[dict, str, int]:
    """Render ``args``'s posture to ``args.out``; returns (JSON info, unsolved message, code)."""
    from limbsim.solve.posture_solver import PostureSolver

    out = render.check_image_path(args.out)  # before anything is loaded, solved or drawn
    for attr, option in PAPER_RENDER_OPTIONS[2:]:  # --angles: any_model's _load says it
        if getattr(args, attr):
            raise ValueError(f"{option} is for the paper's arm; with --model the image is drawn "
                             f"in MuJoCo's geometry (--color-by activation on the 0-1 scale, "
                             f"--view-azimuth/--view-elevation for the camera).")
    if args.color_by not in (None, render.ColorBy.ACTIVATION.value):
        raise ValueError(f"--color-by {args.color_by} is for the paper's arm; with --model the "
                         f"tendons are coloured by activation (--color-by activation).")
    view, framing = _view(args), Framing(args.framing)
    model = _load(args)
    posture, _ = parse_settings(model, args.set, args.radians)
    loads = _site_loads(args, model)
    qpos = model.qpos(posture)
    info: dict = {"model": model.source,
                  "posture": {c.name: float(qpos[c.qpos_index]) for c in model.coordinates},
                  "balanced_joints": list(model.balanced), "locked": list(model.locked),
                  "loads": [{"site": ld.site, "force_N": list(ld.force_N)} for ld in loads],
                  "color_by": args.color_by,
                  "view_deg": {"azimuth": args.view_azimuth, "elevation": args.view_elevation},
                  "framing": framing.value}
    activations, message, code = None, "", EXIT_OK
    if args.color_by is not None:
        solver = PostureSolver(model, objective=args.objective,
                               bounds=args.bounds or "physiological", solver=args.solver)
        sol = solver.solve(posture, loads)
        check = sol.closed_loop
        info.update({"status": sol.status.name, "objective": sol.sharing.objective.value,
                     "activations": sol.activations_by_name() if sol.success else None,
                     "closed_loop": None if check is None else {
                         "max_abs_balance_Nm": check.max_abs_balance_Nm,
                         "success": check.success, "message": check.message}})
        if sol.success:
            activations = sol.activations
        else:
            activations = np.full(len(model.muscles), np.nan)  # drawn gray
            message = sol.message
            infeasible = sol.status.name == "INFEASIBLE"
            code = EXIT_CANNOT_HOLD if infeasible else EXIT_SOLVER_FAILED
            info.update({"short_coordinates": list(sol.short_coordinates),
                         "max_load_N": sol.max_load_N})
    with Renderer(model, width=args.width, height=args.height, backend=args.backend,
                  style=Style.MUJOCO, view=view, framing=framing) as r:
        image = r.render(qpos, activations, loads=loads, label=args.label,
                         scale_bar=not args.no_scale_bar,
                         muscle_labels=None if args.no_muscle_names else "auto")
        joints, sites = _joint_and_site_pixels(r, model, qpos, [ld.site for ld in loads])
        named = list(r.labelled)
        backend = r.backend
    render.save_image(image, out)
    info.update({"backend": backend, "out": str(out), "shape": list(image.shape),
                 "joint_pixels": joints, "site_pixels": sites, "muscles_named": named,
                 "value_range": list(render.ACTIVATION_RANGE) if activations is not None else None,
                 "solved": not message, "message": message})
    return info, message, code


def _joint_and_site_pixels(r: Renderer, model: Any, qpos: np.ndarray, sites: Sequence[str]
                           ) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """(column, row) pixels of the balanced coordinates' joint anchors and of ``sites``."""
    import mujoco

    d = model.new_data()
    d.qpos[:] = qpos
    mujoco.mj_forward(model.mj_model, d)

    def px(point: np.ndarray) -> list[float]:
        return [round(float(c), 2) for c in r.project(point)]

    joints = {n: px(d.xanchor[model.coordinate(n).joint_id]) for n in model.balanced}
    return joints, {s: px(d.site_xpos[model.site_id(s)]) for s in sites}


def model_main(argv: Sequence[str] | None = None, *, prog: str = PROG) -> int:
    """``limbsim render --model ...`` (handed over by :func:`main`).

    Returns a :mod:`limbsim.cli` exit code: 0 written; 1 bad input (checked before any OpenGL
    context is made; the output path before the model is loaded); 2 the load cannot be held
    and 4 the solver failed on a load that can be held (with ``--color-by``: the image is still
    written, with gray tendons, and the message gives the largest load that can be held); 3 no
    OpenGL backend (the message says what to install), or MuJoCo drew a frame without the
    model (:class:`limbsim.render.BlankRenderError`: one line, nothing written).
    """
    try:
        args = _model_parser(prog).parse_args(argv)
    except SystemExit as e:
        return EXIT_OK if e.code == 0 else EXIT_BAD_INPUT
    start = time.perf_counter()
    try:
        info, message, code = _render_model(args)
    except render.RenderError as e:
        if args.json:
            print(json.dumps({"error": str(e)}))
        print(f"{prog}: {e}", file=sys.stderr)
        return EXIT_ENVIRONMENT
    except ValueError as e:  # limbsim's model errors are ValueErrors too
        print(f"{prog}: error: {e.args[0] if e.args else e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:  # --out names a path that cannot be written
        path = e.filename if e.filename is not None else args.out
        print(f"{prog}: error: cannot write {str(path)!r}: {e.strerror or e}; check the path and "
              f"that its folder is writable.", file=sys.stderr)
        return EXIT_BAD_INPUT
    info["seconds"] = round(time.perf_counter() - start, 3)
    if message:
        print(f"{prog}: {message} (tendons drawn gray)", file=sys.stderr)
        if info.get("max_load_N") is not None:
            print(f"largest load this posture can hold along the given direction: "
                  f"{info['max_load_N']:.3f} N", file=sys.stderr)
    if args.json:
        print(json.dumps(_json_safe(info), allow_nan=False))  # one line, as the paper render's
    else:
        if info.get("status"):
            shown = ("drawn gray (not solved)" if message else
                     "coloured by activation on the 0-1 scale")
            print(f"{info['model']}: {info['objective']}, status {info['status']}; tendons {shown}")
        print(f"wrote {info['out']} with the {info['backend']} backend in "
              f"{info['seconds']:.2f} s")
    return code
