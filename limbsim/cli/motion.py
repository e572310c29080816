"""``limbsim motion``: static optimisation over a recorded motion, written as netCDF, .sto and a plot.

``limbsim motion --model PATH|NAME --motion FILE --out DIR`` reads the motion (OpenSim
``.mot``/``.sto``, CSV or Parquet: :func:`limbsim.motion.read_motion`), filters and differentiates
it (``--lowpass HZ``, OpenSim's filter: :mod:`limbsim.motion.kinematics`), and solves the force
sharing of every frame (:func:`limbsim.solve_motion`) in chunks of ``--chunk-frames``
(:mod:`limbsim.motion.motion_chunks`), then writes into ``DIR``:

* ``<name>.nc``: the labelled Dataset (``activation`` over ``(time, muscle)``, forces, ``q``,
  ``qdot``, ``qddot``, inverse-dynamics torque, reserves...), netCDF3;
* ``<name>_activation.sto``, ``<name>_force.sto``: OpenSim's StaticOptimization files;
* ``<name>.png``: the activations under the coordinates that move; ``--video`` adds
  ``<name>.mp4`` (tendons coloured by activation);
* ``<name>.parts/``: one checksummed part per chunk, kept so that the same command resumes after
  an interruption or a failure, solving only the chunks that are missing or damaged (a damaged
  part is one ``note:`` line); ``--no-resume`` discards them.

``<name>`` is the motion file's stem unless ``--name`` says. Nothing in ``DIR`` is overwritten
without ``--force``. A constant load takes the three options of ``limbsim solve`` (``--load N
--load-at SITE --load-dir X Y Z``, world frame); a load over time comes from an OpenSim
ExternalLoads data file (``--loads FILE --load-at SITE [--load-id PREFIX]``). ``--reserves
COORD=N·m`` adds a reserve actuator of that optimal force on a coordinate; ``--reactions`` adds
every frame's joint reactions to ``<name>.nc`` (:mod:`limbsim.motion.motion_reactions`). Progress goes to
stderr; the exit codes are :mod:`limbsim.exit_codes`' (1 bad input, 3 a missing extra or
renderer, 4 chunks or frames that failed).

Register it with ``add_parser(subparsers)``; ``run(args)`` returns the exit code.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from limbsim.exit_codes import (EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_OK, EXIT_SOLVER_FAILED)

__all__ = ["add_parser", "output_paths", "parse_reserves", "run"]

COMMAND = "limbsim motion"
KEPT = ("activation", "force", "q", "reserve_torque", "coordinate_unit", "status")
"""The variables the command keeps in memory besides the file: its .sto files, plot and video's."""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim motion`` on an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "motion", help="static optimisation over a recorded motion (netCDF, .sto, plot)",
        description="Reads a recorded motion, filters it, runs inverse dynamics and solves the "
                    "muscles' force sharing at every frame. Writes DIR/NAME.nc (activation over "
                    "time x muscle and the rest), DIR/NAME_activation.sto and "
                    "DIR/NAME_force.sto (OpenSim's StaticOptimization layout) and DIR/NAME.png; "
                    "DIR/NAME.parts/ keeps the solved chunks, so the same command resumes.",
        epilog="example: limbsim motion --model arm26.xml --motion arm26_InverseKinematics.mot "
               "--lowpass 6 --like opensim --out results/\n"
               "exit codes: 0 done, 1 bad input, 3 a missing extra or renderer, 4 chunks or "
               "frames that failed (the finished chunks are kept; the same command completes "
               "the run)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True, metavar="PATH|NAME",
                   help="an MJCF file, or a named model (myoelbow, myoarm)")
    p.add_argument("--motion", required=True, metavar="FILE",
                   help="the motion: OpenSim .mot/.sto (units from its inDegrees), .csv or "
                        ".parquet (rotational columns in degrees unless --radians)")
    p.add_argument("--radians", action="store_true",
                   help="a CSV/Parquet motion's rotational columns are in rad (default deg)")
    loads = p.add_argument_group("loads (a constant load, as in limbsim solve, or a file)")
    loads.add_argument("--loads", metavar="FILE", default=None,
                       help="an OpenSim ExternalLoads data file (.mot/.sto): a force over time, "
                            "world frame, applied at --load-at")
    loads.add_argument("--load-id", metavar="PREFIX", default=None,
                       help="the force columns' prefix in --loads (default: the one prefix whose "
                            "x, y, z columns the file has)")
    loads.add_argument("--load", type=float, default=0.0, metavar="N",
                       help="a constant load's magnitude, N (default 0: gravity alone)")
    loads.add_argument("--load-at", default=None, metavar="SITE",
                       help="the site the load acts at (default: the model's load site)")
    loads.add_argument("--load-dir", nargs=3, type=float, default=None, metavar=("X", "Y", "Z"),
                       help="the constant load's direction, world frame (default 0 0 -1: down)")
    p.add_argument("--lowpass", type=float, default=None, metavar="HZ",
                   help="low-pass cutoff of the coordinates (OpenSim's filter; Arm26's setup: 6)")
    p.add_argument("--like", choices=("opensim",), default=None,
                   help="opensim: OpenSim's static optimisation (no passive force, activation in "
                        "[0.01, 1], sum of a^2)")
    p.add_argument("--reserves", nargs="+", default=[], metavar="COORD=N·m",
                   help="reserve actuators: a coordinate and its optimal force (N·m, or N for a "
                        "slide), e.g. r_elbow_flex=10")
    p.add_argument("--reactions", action="store_true",
                   help="also write every frame's joint reactions into NAME.nc "
                        "(joint_reaction_force_N, joint_reaction_moment_Nm over time x joint x "
                        "xyz, child body's frame, and their _world twins)")
    p.add_argument("--out", required=True, metavar="DIR", help="the output folder (created)")
    p.add_argument("--name", default=None, help="the files' stem (default: the motion's)")
    p.add_argument("--force", action="store_true", help="overwrite the files in DIR")
    p.add_argument("--no-resume", action="store_true",
                   help="discard the parts of an earlier run instead of resuming from them")
    p.add_argument("--chunk-frames", type=int, default=None, metavar="N",
                   help="frames per chunk (default 2000)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="solve the chunks on N processes (default: in this process)")
    p.add_argument("--video", action="store_true",
                   help="also write DIR/NAME.mp4, the motion with tendons by activation")
    p.add_argument("--view-azimuth", type=float, default=0.0, metavar="DEG",
                   help="the video's camera azimuth about +Z, degrees (default 0: along +X)")
    p.add_argument("--view-elevation", type=float, default=0.0, metavar="DEG",
                   help="the video's camera elevation, degrees (default 0)")
    p.add_argument("--no-plot", action="store_true", help="do not write DIR/NAME.png")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="a progress bar of the chunks on stderr (default: on a terminal)")
    p.set_defaults(handler=run)
    return p


def parse_reserves(items: list[str], coordinates: tuple[str, ...]) -> dict[str, float]:
    """``["r_elbow_flex=10", ...]`` -> ``{"r_elbow_flex": 10.0}``, checked against the model.

    Raises:
        ValueError: not ``COORD=VALUE``, an unknown or repeated coordinate, a value that is not a
            positive finite number.
    """
    from limbsim.motion.coordinates import nearest_names  # noqa: PLC0415

    reserves: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--reserves {item!r} is not COORD=N·m; write e.g. "
                             f"{coordinates[0] if coordinates else 'elbow'}=10.")
        if name not in coordinates:
            raise ValueError(f"--reserves {item!r}: {name!r} is not a coordinate of the model"
                             f"{nearest_names(name, coordinates)}; the coordinates are "
                             f"{', '.join(coordinates)}.")
        if name in reserves:
            raise ValueError(f"--reserves names {name!r} twice; give each coordinate once.")
        try:
            optimal = float(value)
        except ValueError:
            optimal = math.nan
        if not (math.isfinite(optimal) and optimal > 0):
            raise ValueError(f"--reserves {item!r}: the optimal force {value!r} must be a "
                             f"positive number (N·m for a hinge, N for a slide).")
        reserves[name] = optimal
    return reserves


def output_paths(out: Path, name: str, *, plot: bool, video: bool) -> list[Path]:
    """The files a run writes in ``out`` (the parts folder aside)."""
    files = [out / f"{name}.nc", out / f"{name}_activation.sto", out / f"{name}_force.sto"]
    if plot:
        files.append(out / f"{name}.png")
    if video:
        files.append(out / f"{name}.mp4")
    return files


def _say(text: str) -> None:
    print(f"{COMMAND}: {text}", file=sys.stderr, flush=True)


def _load_columns_prefix(path: str) -> str:
    from limbsim.motion import read_sto  # noqa: PLC0415

    labels = read_sto(path).labels[1:]
    prefixes = sorted({label[:-1] for label in labels if label.endswith("x")
                       and {label[:-1] + a for a in "xyz"} <= set(labels)})
    forces = [p for p in prefixes if "force" in p.lower() and "_p" not in p[-3:]]
    chosen = forces or prefixes
    if len(chosen) != 1:
        raise ValueError(f"--loads {path!r}: cannot tell which columns are the force "
                         f"({', '.join(chosen) or 'no x, y, z triple'} among "
                         f"{', '.join(labels)}); name the prefix with --load-id.")
    return chosen[0]


def _loads(args: argparse.Namespace, model: Any) -> list:
    from limbsim.motion import ExternalLoad, read_external_loads  # noqa: PLC0415

    constant = args.load != 0.0 or args.load_dir is not None
    if args.loads is not None and constant:
        raise ValueError("Give --loads FILE (a load over time) or --load N --load-dir X Y Z (a "
                         "constant load), not both.")
    if args.load_id is not None and args.loads is None:
        raise ValueError("--load-id names the force columns of --loads FILE; give --loads too.")
    if args.loads is None and not constant:
        return []
    site = args.load_at if args.load_at is not None else model.default_load_site
    if site is None:
        raise ValueError(f"A load needs --load-at SITE, a site of {args.model} (limbsim info "
                         f"--model {args.model} lists them).")
    model.load_site_id(site)  # an unknown site: the message lists the nearest names
    if args.loads is not None:
        if not Path(args.loads).is_file():
            raise ValueError(f"--loads {args.loads!r}: no such file; give an OpenSim "
                             f"ExternalLoads data file (.mot/.sto).")
        prefix = args.load_id if args.load_id is not None else _load_columns_prefix(args.loads)
        return [read_external_loads(args.loads, force_identifier=prefix, site=site)]
    if not (math.isfinite(args.load) and args.load >= 0):
        raise ValueError(f"--load {args.load} is not a finite non-negative number of newtons; "
                         f"give the magnitude and set the direction with --load-dir.")
    direction = args.load_dir if args.load_dir is not None else (0.0, 0.0, -1.0)
    norm = math.sqrt(sum(float(x) ** 2 for x in direction))
    if not (math.isfinite(norm) and norm > 0):
        raise ValueError(f"--load-dir {' '.join(map(str, direction))} has no direction; give a "
                         f"non-zero vector X Y Z (world frame).")
    force = [args.load * float(x) / norm for x in direction]
    return [ExternalLoad(force_N=force, site=site, name=f"--load at {site}")]


def _check_options(args: argparse.Namespace) -> None:
    if args.lowpass is not None and not (math.isfinite(args.lowpass) and args.lowpass > 0):
        raise ValueError(f"--lowpass {args.lowpass} must be a positive cutoff in Hz (OpenSim's "
                         f"Arm26 setup uses 6), or leave it out not to filter.")
    if args.chunk_frames is not None and args.chunk_frames < 1:
        raise ValueError(f"--chunk-frames {args.chunk_frames} must be at least 1.")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers} must be at least 1 (1 solves in this "
                         f"process).")
    if not Path(args.motion).is_file():
        raise ValueError(f"--motion {args.motion!r}: no such file; give an OpenSim .mot/.sto, a "
                         f".csv or a .parquet with a time column.")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file; give a folder (it is created if "
                         f"missing).")


def run(args: argparse.Namespace) -> int:
    """Run ``limbsim motion`` with parsed arguments; returns the exit code (messages on stderr)."""
    try:
        return _run(args)
    except KeyboardInterrupt:
        _say(f"interrupted; the finished chunks are kept in {args.out}/: the same command "
             f"resumes.")
        raise
    except ImportError as e:
        _say(f"error: {e}")
        return EXIT_ENVIRONMENT
    except (ValueError, TypeError, KeyError, FileNotFoundError) as e:
        message = e.args[0] if isinstance(e, KeyError) and e.args else e
        _say(f"error: {message}")
        return EXIT_BAD_INPUT


def _run(args: argparse.Namespace) -> int:
    from limbsim.model.loading import load_generic_model  # noqa: PLC0415
    from limbsim.model.errors import MissingExtraError  # noqa: PLC0415
    from limbsim.motion import compute_kinematics, read_motion  # noqa: PLC0415
    from limbsim.motion import motion_chunks, motion_outputs  # noqa: PLC0415
    from limbsim.output.part_checksums import notes_on_stderr  # noqa: PLC0415

    started = time.perf_counter()
    _check_options(args)
    name = args.name if args.name is not None else Path(args.motion).stem
    out = Path(args.out)
    files = output_paths(out, name, plot=not args.no_plot, video=args.video)
    existing = [str(f) for f in files if f.exists() or f.is_symlink()]
    if existing and not args.force:
        raise ValueError(f"{', '.join(existing)} exist{'s' if len(existing) == 1 else ''}; pass "
                         f"--force to overwrite, or give another --out or --name.")
    try:
        model = load_generic_model(args.model)
    except MissingExtraError as e:
        _say(f"error: {e}")
        return EXIT_ENVIRONMENT
    reserves = parse_reserves(args.reserves, tuple(model.coordinate_names))
    loads = _loads(args, model)
    suffix = Path(args.motion).suffix.lower()
    in_degrees = None if suffix in (".mot", ".sto") else not args.radians
    motion = read_motion(args.motion, model.mj_model, in_degrees=in_degrees)
    kin = compute_kinematics(motion, lowpass_hz=args.lowpass)
    _say(f"{motion.n_frames} frames of {', '.join(motion.coordinates)} from {args.motion}"
         + (f", low-passed at {args.lowpass:g} Hz" if args.lowpass is not None else "")
         + f"; {len(model.muscle_names)} muscles")
    out.mkdir(parents=True, exist_ok=True)
    options: dict[str, Any] = {"loads": tuple(loads), "like": args.like,
                               "reserves": tuple(sorted(reserves.items()))}
    if args.reactions:  # only when asked: the parts of a run without it resume as before
        options["reactions"] = True
    chunk = args.chunk_frames or motion_chunks.CHUNK_FRAMES
    executor, own = None, None
    if args.workers is not None and args.workers > 1:
        from limbsim.studies.own_pool import own_process_pool  # noqa: PLC0415

        own = executor = own_process_pool(args.workers, COMMAND, "--workers 1")
    try:
        with notes_on_stderr(COMMAND):
            result = motion_chunks.solve_in_chunks(
                model, kin, solve=motion_chunks.solve_motion_frames, options=options,
                out_dir=out, name=name, chunk_frames=chunk,
                resume=not args.no_resume, overwrite=args.force, executor=executor,
                progress=args.progress, keep=KEPT)
    except motion_chunks.MotionChunksError as e:
        _say(f"error: {e}")
        return EXIT_SOLVER_FAILED
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
    resumed = result.chunks - len(result.solved)
    _say(f"solved {len(result.solved)} of {result.chunks} chunks"
         + (f" ({resumed} resumed from {out / (name + '.parts')})" if resumed else ""))
    ds = result.dataset  # what the .sto files, the plot and the video need (not moment arms)
    written = [result.path, *motion_outputs.write_motion_sto(ds, out, name, overwrite=args.force)]
    if not args.no_plot:
        written.append(motion_outputs.plot_motion(ds, out / f"{name}.png", overwrite=args.force,
                                                  title=f"{Path(args.model).name}: {name}"))
    code = EXIT_OK
    if args.video:
        from limbsim.render import MujocoView, RenderError  # noqa: PLC0415

        view = MujocoView(math.radians(args.view_azimuth), math.radians(args.view_elevation))
        try:
            written.append(motion_outputs.render_motion_video(model, ds, out / f"{name}.mp4",
                                                              view=view, overwrite=args.force))
        except RenderError as e:
            _say(f"error: no video ({e}); the other files are complete.")
            code = EXIT_ENVIRONMENT
    failed = _failed_frames(ds)
    if failed:
        _say(f"error: {failed} frame(s) did not solve (status in {result.path}); the others "
             f"did.")
        code = code if code != EXIT_OK else EXIT_SOLVER_FAILED
    _say(f"wrote {', '.join(str(w) for w in written)} in {time.perf_counter() - started:.1f} s")
    return code


def _failed_frames(ds: Any) -> int:
    """Frames whose ``status`` is not optimal (when the Dataset has one)."""
    if "status" not in ds.data_vars:
        return 0
    import numpy as np  # noqa: PLC0415

    from limbsim.sharing import Status  # noqa: PLC0415

    status = np.asarray(ds["status"].values)
    if status.dtype.kind in "OUS":
        return int(np.count_nonzero(status.astype(str) != Status.OPTIMAL.value))
    return int(np.count_nonzero(status != 0))
