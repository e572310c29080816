"""``limbsim map strength|effort|endurance|capability|joint-load``: a map of the reach workspace, as netCDF and PNG.

``--model`` maps another model (``--set`` holds coordinates, ``--move`` names the ones the IK
moves, ``--plane-axis``/``--plane-offset`` place the grid plane; :mod:`limbsim.studies.maps.ik`).

Writes ``<out>/<kind>.nc`` (the :class:`xarray.Dataset` of :mod:`limbsim.studies.maps.study`) and
``<out>/<kind>.png`` (:func:`limbsim.studies.maps.plot.plot_map`); the part files stay in
``<out>/<kind>.parts/`` so that the same command resumes after an interruption. ``--workers``
sizes the library's own pool (1: in this process); a tqdm bar of the chunks goes to stderr on a
terminal (``--progress``/``--no-progress``); a part recomputed because it did not match its
checksum is one ``note:`` line; Ctrl-C is one line saying how many chunks are done and the
command that resumes (:func:`resume_command`). Degrees only here (``--wrist-deg``); everything
written is in SI units.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "resume_command", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim map`` on an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "map", help="strength, effort, endurance, capability or joint load over a grid of hand "
                    "positions (netCDF + PNG)",
        description="A map over a grid of (x, z) positions of the end site (its y is where the "
                    "arm puts it, recorded per cell as site_y_m): 'strength' is the largest load "
                    "along --direction that the muscles can hold and which joint limits it; "
                    "'effort' is, for --load N, the objective value, the largest and mean "
                    "activation and the posture of least effort; 'endurance' each balanced joint's "
                    "%MVC and endurance time for --load; 'capability' the force polytope's "
                    "volume, isotropic force and weakest direction; 'joint-load' the joint "
                    "reaction forces for --load. --model maps another model in a stated plane "
                    "(docs/maps.md). Writes OUT/<kind>.nc and "
                    "OUT/<kind>.png; OUT/<kind>.parts/ keeps finished chunks, so the same command "
                    "resumes.",
        epilog="example: limbsim map effort --step 0.02 --load 19.6 --out maps/\n"
               "cluster: limbsim map strength --step 0.01 --out /shared/maps --scheduler "
               "tcp://scheduler:8786 (the dask extra; OUT on a file system every worker sees)\n"
               "exit codes: 0 done, 1 bad input, 4 chunks failed (a worker or the executor died; "
               "the finished ones are kept and the same command completes the map), 130 "
               "interrupted",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=("strength", "effort", "endurance", "capability",
                                    "joint-load"),
                   help="which map (endurance, joint-load: for --load; capability: no load)")
    p.add_argument("--step", type=float, default=0.02, metavar="M",
                   help="cell size in m (default 0.02)")
    p.add_argument("--load", type=float, default=19.6, metavar="N",
                   help="effort: the load in N (default 19.6, 2 kg); strength: drawn as a thick "
                        "contour (where that load can just be held)")
    p.add_argument("--direction", type=float, nargs=3, default=(0.0, 0.0, -1.0),
                   metavar=("X", "Y", "Z"), help="load direction, world frame (default 0 0 -1, "
                                                 "down)")
    p.add_argument("--site", "--end-site", dest="site", default=None,
                   help="end site placed on the grid (default hand_end; with --model the "
                        "model's load site, myoarm mc3_head_r)")
    p.add_argument("--model", default=None, metavar="NAME|MJCF",
                   help="another model (myoarm, an MJCF path); its grid plane and moved "
                        "coordinates: --move, --plane-axis, --plane-offset (docs/maps.md)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="with --model: a coordinate held in every cell (degrees for a hinge, "
                        "m for a slide; --radians for rad); repeatable")
    p.add_argument("--radians", action="store_true", help="--set hinge values are in rad")
    p.add_argument("--move", nargs="+", default=None, metavar="COORD",
                   help="with --model: the coordinates the IK moves (myoarm default: "
                        "elv_angle_r shoulder_elv_r elbow_flexion_r)")
    p.add_argument("--plane-axis", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="with --model: the grid's horizontal axis, world (myoarm default 0 -1 0)")
    p.add_argument("--plane-offset", type=float, default=None, metavar="M",
                   help="with --model: the plane's position along its normal, m (default: "
                        "through the end site in the held posture)")
    p.add_argument("--wrist-deg", type=float, nargs="+", default=(0.0,), metavar="DEG",
                   help="preferred wrist angle(s) tried in every cell, degrees (default 0); the "
                        "strongest / least-effort posture is kept")
    p.add_argument("--x-range", type=float, nargs=2, metavar=("LOW", "HIGH"),
                   help="grid extent in x, m (default: the reach around the shoulder)")
    p.add_argument("--z-range", type=float, nargs=2, metavar=("LOW", "HIGH"),
                   help="grid extent in z, m")
    p.add_argument("--objective", default="F02", help="force-sharing objective (default F02)")
    p.add_argument("--bounds", default=None, choices=("paper", "physiological"),
                   help="muscle force bounds (default paper; with --model physiological)")
    p.add_argument("--balance", nargs="+", default=None, metavar="JOINT",
                   help="joints the muscles balance (default elbow wrist; with --model the "
                        "model's own set)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: one per core; 1 computes in this "
                        "process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler, e.g. tcp://scheduler:8786 (dask extra)")
    p.add_argument("--chunk-cells", type=int, default=400, metavar="N",
                   help="cells per task (default 400)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the files (created)")
    p.add_argument("--no-resume", action="store_true",
                   help="discard finished chunks of an earlier run in OUT")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar of the chunks on stderr (default: on a terminal)")
    _DEFAULTS.update({dest: p.get_default(dest) for dest, _ in _RESUME_OPTIONS})
    return p


_RESUME_OPTIONS = (("step", "--step"), ("load", "--load"), ("direction", "--direction"),
                   ("site", "--site"), ("model", "--model"), ("set", "--set"),
                   ("move", "--move"), ("plane_axis", "--plane-axis"),
                   ("plane_offset", "--plane-offset"), ("wrist_deg", "--wrist-deg"),
                   ("x_range", "--x-range"),
                   ("z_range", "--z-range"), ("objective", "--objective"),
                   ("bounds", "--bounds"), ("balance", "--balance"),
                   ("workers", "--workers"), ("scheduler", "--scheduler"),
                   ("chunk_cells", "--chunk-cells"), ("out", "--out"))
"""The options a resumed map is run with (not --no-resume, which would discard the parts)."""
_DEFAULTS: dict[str, Any] = {}  # their parser defaults, read when the parser is built
_ALWAYS = ("step", "out")


def _text(value: Any) -> list[str]:
    values = value if isinstance(value, (list, tuple)) else [value]
    return [repr(v) if isinstance(v, float) else str(v) for v in values]


def resume_command(args: argparse.Namespace) -> str:
    """The command that resumes this map: ``limbsim map KIND`` and every option given that is
    not its default (floats by ``repr``, so they parse back to the same grid), shell-quoted."""
    import shlex

    words = ["limbsim", "map", args.kind]
    for dest, option in _RESUME_OPTIONS:
        value = getattr(args, dest)
        default = _DEFAULTS.get(dest)
        same = (value is None if default is None else
                value is not None and _text(value) == _text(default))
        if dest in _ALWAYS or not same:
            if dest == "set":
                for item in value:
                    words += [option, item]
            elif value is not None:
                words += [option, *_text(value)]
    if getattr(args, "radians", False):
        words.append("--radians")
    return shlex.join(words)


def _executor(args: argparse.Namespace):
    """(a Dask executor or None, closer): --workers sizes limbsim's own pool (in the maps)."""
    if args.scheduler and args.workers is not None:
        raise ValueError("Give --scheduler or --workers, not both.")
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--scheduler needs Dask: pip install 'limbsim[dask]'.") from None
        try:
            client = Client(args.scheduler, timeout="20s")
        except OSError as e:
            raise ValueError(f"Cannot reach the Dask scheduler {args.scheduler!r}: {e}") from None
        return client.get_executor(), client.close
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers} must be at least 1 (1 computes in this "
                         f"process).")
    return None, lambda: None


def _other_model(args: argparse.Namespace) -> dict[str, Any]:
    """The map's model options: --model, --set (degrees for hinges unless --radians), --move,
    --plane-axis, --plane-offset; refused without --model."""
    given = [o for o, v in (("--set", args.set), ("--move", args.move),
                            ("--plane-axis", args.plane_axis),
                            ("--plane-offset", args.plane_offset)) if v]
    if args.model is None:
        if given:
            raise ValueError(f"{', '.join(given)} need --model (another model than the paper's "
                             f"arm); the paper arm's map moves its shoulder and elbow by closed-"
                             f"form IK (--wrist-deg picks the wrist).")
        return {}
    import limbsim
    from limbsim.cli.any_model import parse_settings

    posture = {}
    if args.set:
        posture, _ = parse_settings(limbsim.load_model(args.model), args.set, args.radians)
    return dict(model=args.model, posture=posture, coordinates=args.move,
                plane_axis=args.plane_axis, plane_offset_m=args.plane_offset)


def run(args: argparse.Namespace) -> int:
    """The parsed ``limbsim map`` command; returns its exit code."""
    from limbsim.exit_codes import EXIT_OK, EXIT_SOLVER_FAILED

    try:
        import xarray  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as e:
        raise ValueError(f"limbsim map needs the maps extra ({e.name} is missing): "
                         f"pip install 'limbsim[maps]'.") from None
    from limbsim.studies.maps import study as maps
    from limbsim.studies.maps.plot import plot_map

    _FUNCTIONS = {"strength": maps.strength_map, "effort": maps.effort_map,
                  "endurance": maps.endurance_map, "capability": maps.capability_map,
                  "joint-load": maps.joint_load_map}
    from limbsim.output.part_checksums import notes_on_stderr

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file; give a folder (it is created if missing).")
    if not math.isfinite(args.load):
        raise ValueError(f"--load {args.load} is not a finite number of newtons.")
    other = _other_model(args)
    common = dict(direction=args.direction, site=args.site, **other,
                  wrist_rad=[math.radians(w) for w in args.wrist_deg],
                  x_m=args.x_range, z_m=args.z_range, objective=args.objective,
                  bounds=args.bounds, balanced=args.balance, out=out,
                  chunk_cells=args.chunk_cells, resume=not args.no_resume,
                  progress=args.progress)
    executor, close = _executor(args)
    command = f"limbsim map {args.kind}"
    try:
        with notes_on_stderr(command):  # a damaged part recomputed: one line naming it
            if args.kind == "capability":
                common.pop("direction")
                common.pop("objective")
            if args.kind in ("strength", "capability"):
                ds = _FUNCTIONS[args.kind](args.step, executor=executor, workers=args.workers,
                                           **common)
            else:
                ds = _FUNCTIONS[args.kind](args.load, args.step, executor=executor,
                                           workers=args.workers, **common)
    except maps.MapIncompleteError as e:
        message = str(e).replace("workers=1 computes", "--workers 1 computes")
        print(f"{command}: error: {message} To complete it: {resume_command(args)}",
              file=sys.stderr)
        return EXIT_SOLVER_FAILED
    except maps.MapInterrupted as e:  # limbsim.cli.main prints one line: what is done, how to resume
        raise KeyboardInterrupt(f"{e.chunks_done} of {e.chunks} chunks are done (kept in "
                                f"{str(e.part_dir)!r}); resume with: {resume_command(args)}"
                                ) from None
    except KeyboardInterrupt:  # before the first chunk was sent
        raise KeyboardInterrupt(f"no chunk is done yet; run it again with: "
                                f"{resume_command(args)}") from None
    finally:
        close()
    out.mkdir(parents=True, exist_ok=True)  # only now: a refused map leaves no folder behind
    data = maps.write_map(ds, out / f"{args.kind}.nc")
    image = plot_map(ds, out / f"{args.kind}.png",
                     highlight=args.load if args.kind == "strength" else None)
    counts = {s.name.lower(): int((ds.status.values == s.value).sum()) for s in maps.CellStatus}
    summary = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    print(f"{ds.sizes['x']} x {ds.sizes['z']} cells ({summary}) in "
          f"{ds.attrs['compute_time_s']:.1f} s ({ds.attrs['chunks_resumed']} of "
          f"{ds.attrs['chunks']} chunks resumed); wrote {data} and {image}")
    return EXIT_OK
