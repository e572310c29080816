"""What every ``limbsim`` subcommand shares: the parser class, the posture and model options,
the output helpers (JSON, posture echo, numbers) and the error texts of :mod:`limbsim.cli`.

Angles on the command line are in degrees (``--radians`` to give radians); everything printed
or written is in SI units with the unit in the name (``angles_rad``, ``forces_N``).
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import re
import sys
from typing import Callable, Sequence

import numpy as np

from limbsim.exit_codes import EXIT_BAD_INPUT

COMPACT_ABOVE = 1e6  # numbers in messages this large are written in exponent notation

NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
"""A negative number as typed: ``-1``, ``-1.``, ``-.5``, ``-1e0``, ``-2.5E-3``."""


class _Parser(argparse.ArgumentParser):
    """argparse that exits with EXIT_BAD_INPUT (not 2, which means 'cannot hold') on bad usage,
    reads every negative number as a value (argparse's own pattern misses ``-1e0`` and ``-1.``,
    which it then takes for unknown options: ``--load-dir 0 0 -1e0``: "expected 3 arguments"),
    and takes options only as spelt: argparse's prefix matching (``allow_abbrev``) is off, so
    ``--angle`` is an unknown option, not ``--angles``. Every limbsim parser and subparser is one."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER  # argparse has no public setting
        self._argv: list[str] = []

    def parse_known_args(self, args=None, namespace=None):
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def _option_hint(self, message: str) -> str:
        """``; did you mean --angles?`` for the unknown options of ``message`` that are close to
        an option of this parser or of the subcommand given (prefix matching is off)."""
        from limbsim.names import option_hint  # noqa: PLC0415

        known = [o for a in self._actions for o in a.option_strings]
        command = next((a for a in self._argv if not a.startswith("-")), None)
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction) and command in action.choices:
                known += [o for a in action.choices[command]._actions for o in a.option_strings]
        return option_hint(message.split(":", 1)[1].split(), known)

    def error(self, message: str) -> None:  # noqa: D401
        wanted = re.match(r"argument (--[\w-]+)(?:/\S+)?: expected (\d+) arguments", message)
        given = [i for i, a in enumerate(self._argv) if wanted and a.startswith(wanted[1] + "=")]
        if given:  # --angles=-1e1 90 0: argparse takes one value after "="
            option, count, i = wanted[1], int(wanted[2]), given[0]
            typed = [self._argv[i].split("=", 1)[1], *self._argv[i + 1:i + count]]
            message += (f" ({option}=VALUE gives one value: write {option} and its {count} "
                        f"values with spaces, e.g. {option} {' '.join(typed)})")
        if message.startswith("unrecognized arguments:"):
            message += self._option_hint(message)
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


PAPER_LOAD_SITE = "hand_end"  # --load-at's default: the paper arm's load point


def _add_posture_args(p: argparse.ArgumentParser, *, load: bool = True, paper: bool = True) -> None:
    if paper:
        p.add_argument("--angles", nargs=3, type=float, metavar=("SH", "EL", "WR"),
                       default=None,
                       help="joint angles shoulder, elbow, wrist in degrees, each relative to its "
                            "parent segment, positive = flexion (default 0 90 0)")
        p.add_argument("--segment-angles", action="store_true",
                       help="read --angles as the paper's absolute segment rotations (arm, forearm, "
                            "hand) measured from the hanging posture (Table 2)")
    p.add_argument("--radians", action="store_true",
                   help="--angles (or --set values of hinges) are in radians")
    if paper:
        p.add_argument("--variant", default="anatomical", choices=["anatomical", "paper"],
                       help="muscle routing (default anatomical)")
        p.add_argument("--com", default="midpoint", choices=["midpoint", "reference"],
                       help="segment centres of mass: mid-way (the paper) or the reference model's")
        p.add_argument("--forearm", default="supinated", choices=["supinated", "neutral"],
                       help="forearm rotation: supinated (default; palm forward with the arm "
                            "hanging) or neutral (palm to the body; anatomical routing only)")
        p.add_argument("--shoulder-girdle", action="store_true",
                       help="clavicle and scapula follow shoulder elevation as in the reference "
                            "model (default: the paper's fixed frame; anatomical routing only)")
    if load:
        p.add_argument("--load", type=float, default=30.0, metavar="NEWTONS",
                       help="external load magnitude in N (default 30)")
        p.add_argument("--load-at", default=None, metavar="SITE",
                       help="site the load acts at (paper arm: default hand_end; hand_com is the "
                            "hand's centre of gravity; with --model a site of that model, default "
                            "its load site: myoarm mc3_head_r, myoelbow wrist; limbsim info lists "
                            "the sites)")
        p.add_argument("--load-dir", nargs=3, type=float, default=[0.0, 0.0, -1.0],
                       metavar=("X", "Y", "Z"),
                       help="load direction in the world frame (default 0 0 -1: straight down)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _add_model_args(p)


PAPER_DEFAULTS = {"angles": [0.0, 90.0, 0.0], "bounds": "paper", "load_at": PAPER_LOAD_SITE}
"""The paper arm's defaults of options that mean something else with ``--model``."""


def _add_model_args(p: argparse.ArgumentParser) -> None:
    """Options for any MuJoCo model (``--model``); see :mod:`limbsim.cli.any_model`."""
    g = p.add_argument_group("any MuJoCo model (--model)")
    g.add_argument("--model", default=None, metavar="MODEL",
                   help="an MJCF file, myoelbow or myoarm (needs pip install -e \".[myo]\"); "
                        "without it, the paper's arm")
    g.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a coordinate's value, degrees for hinges (radians with --radians), "
                        "metres for slides; repeat; unnamed ones stay at the model's default")
    g.add_argument("--lock", nargs="+", action="extend", default=[], metavar="NAME",
                   help="coordinates held by the world (not balanced by the muscles)")
    g.add_argument("--add-site", action="append", default=[], metavar="NAME=BODY:X,Y,Z",
                   help="add a site (e.g. a load point) to BODY at X,Y,Z metres in its frame")


def _paper_defaults(args: argparse.Namespace) -> None:
    """Fill in the paper arm's defaults of options left unset (see PAPER_DEFAULTS)."""
    for name, value in PAPER_DEFAULTS.items():
        if getattr(args, name, value) is None:
            setattr(args, name, list(value) if isinstance(value, list) else value)


def _numbers(values: Sequence[float]) -> str:
    """Numbers as typed on the command line, compactly (``1e+308``, not 309 digits)."""
    return " ".join(f"{v:.6g}" for v in values)


def _decimals(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, or in six significant digits where fixed point would
    be long (``1.74533e+308``, not a 309-digit number)."""
    return f"{value:.{digits}f}" if abs(value) < COMPACT_ABOVE else f"{value:.6g}"


def _warn(args: argparse.Namespace, text: str) -> None:
    print(f"limbsim {args.command}: warning: {text}", file=sys.stderr)


def _joint_angles(args: argparse.Namespace, model) -> np.ndarray:
    """The joint angles (3,) rad that ``--angles`` asks for, checked against the joint ranges.

    Degrees are the default, and a posture typed in radians by mistake (``--angles 0 1.5708 0``)
    is a valid posture of a few degrees: when every angle is below pi in magnitude (and not all
    zero, which is the same posture in either unit) a warning on stderr says how they were read.
    """
    from limbsim.models.paper_arm.model import JOINT_NAMES, segment_to_joint_angles

    values = np.array(args.angles, dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"--angles {args.angles} must be finite numbers.")
    if not args.radians and np.any(values != 0) and np.all(np.abs(values) < math.pi):
        _warn(args, f"--angles {_numbers(values)} are read as degrees (the default), but every "
                    f"one is below pi = 3.1416 in magnitude, as angles in radians would be; "
                    f"add --radians if they are radians.")
    if not args.radians:
        values = np.radians(values)
    if not args.segment_angles:
        return values
    q = segment_to_joint_angles(values)
    try:
        model.check_joint_angles(q)
    except ValueError as e:
        converted = ", ".join(f"{n} {_decimals(math.degrees(v), 1)} deg"
                              for n, v in zip(JOINT_NAMES, q))
        raise ValueError(
            f"--segment-angles {_numbers(args.angles)} (arm, forearm, hand) give the joint "
            f"angles {converted}: "
            f"{str(e).split('. Joint angles are')[0]}.") from None
    return q


def _load_direction(args: argparse.Namespace) -> np.ndarray:
    """``--load-dir`` as a unit vector (3,). Only its direction counts, so it is divided by its
    largest component before its length is taken: ``1e308 1e308 0`` (whose length overflows)
    and ``1e-320 0 0`` (whose length underflows) are directions like any other."""
    direction = np.array(args.load_dir, dtype=float)
    if not np.all(np.isfinite(direction)):
        raise ValueError(f"--load-dir {_numbers(direction)} must be finite numbers; give three "
                         f"(x, y, z), e.g. 0 0 -1 for straight down.")
    largest = float(np.max(np.abs(direction)))
    if largest == 0.0:
        raise ValueError(f"--load-dir {_numbers(direction)} has no direction; give a non-zero "
                         f"vector, e.g. 0 0 -1 for straight down.")
    scaled = direction / largest  # largest component +-1: its length is between 1 and sqrt(3)
    return scaled / np.linalg.norm(scaled)


def _loads(args: argparse.Namespace, model) -> list:
    from limbsim.statics.mechanics import PointLoad

    if not math.isfinite(args.load) or args.load < 0:
        raise ValueError(f"--load {args.load} is not a finite non-negative number of newtons; "
                         f"give the magnitude and set the direction with --load-dir.")
    unit = _load_direction(args)
    model.site_id(args.load_at)  # raises with the list of load sites
    if args.load == 0:
        return []
    return [PointLoad(args.load_at, tuple(args.load * unit))]


def _paper_only(args: argparse.Namespace) -> None:
    """Without --model, the options of a generic model have nothing to act on."""
    for option, value in (("--set", args.set), ("--lock", args.lock), ("--add-site", args.add_site)):
        if value:
            hint = ("the paper's arm takes --angles" if option == "--set" else
                    "the paper's arm has its own three joints")
            raise ValueError(f"{option} applies to a MuJoCo model given with --model (an MJCF file, "
                             f"myoelbow or myoarm); {hint}.")


def _vector(values: Sequence[float]) -> str:
    return "(" + ", ".join(f"{_fixed(v, 6):.6g}" for v in values) + ")"


def _echo_posture(args: argparse.Namespace, joint_names: Sequence[str],
                  angles_rad: np.ndarray) -> None:
    """Print the posture (deg and rad) as the program read it from ``--angles``."""
    print("posture (joint angles): " + ", ".join(f"{n} {math.degrees(v):.6g} deg ({v:.6g} rad)"
                                                 for n, v in zip(joint_names, angles_rad)))
    if args.segment_angles:
        unit = "rad" if args.radians else "deg"
        print(f"  from --segment-angles {_numbers(args.angles)} {unit} (arm, forearm, hand)")


def _echo_posture_and_load(args: argparse.Namespace, joint_names: Sequence[str],
                           angles_rad: np.ndarray) -> None:
    """Print the posture (deg and rad) and the load that were solved, as the program read them."""
    _echo_posture(args, joint_names, angles_rad)
    if args.load == 0:
        print("load: none (--load 0): gravity only")
    else:
        unit = _load_direction(args)
        print(f"load: {args.load:.6g} N at {args.load_at}, direction {_vector(unit)}, force "
              f"{_vector(args.load * unit)} N")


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

def _holdable_loads_line(min_load_N: float | None, max_load_N: float | None) -> str:
    """The stderr line of an unholdable load: the loads the posture can hold along its
    direction, to the mN, rounded inwards (so that a printed end can be held)."""
    if max_load_N is None:
        return ("no load along the given direction can be held: the posture cannot be held "
                "even without the load")
    top = (f"{math.floor(max_load_N * 1e3) / 1e3:.3f} N" if math.isfinite(max_load_N)
           else "any load")
    if not min_load_N:
        return f"largest load this posture can hold along the given direction: {top}"
    return (f"loads this posture can hold along the given direction: from "
            f"{math.ceil(min_load_N * 1e3) / 1e3:.3f} N to {top} (not less: without the load "
            f"it cannot be held)")

ACTIVATION_DIGITS = 4  # decimals printed; "negative" means negative as printed
NOTE_WIDTH = 96  # characters per line of the notes under the table

OUTPUT_OPTIONS = ("out", "renders")  # the options naming what a command writes
STDOUT_NAME = "<standard output>"  # the file name an OSError from writing stdout is given
DISK_FULL_ERRNOS = {errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)}  # no space, quota


class _NamedStdout:
    """``sys.stdout`` whose write errors name it: a failed ``write()`` or ``flush()`` raises an
    OSError without a file name (disk full under ``> file``, ``/dev/full``), which would leave
    the message unable to say what could not be written. Everything else is the stream's own."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def _named(self, e: OSError) -> OSError:
        # OSError(errno, ...) is the matching subclass: EPIPE stays a BrokenPipeError
        return OSError(e.errno, e.strerror, STDOUT_NAME) if e.filename is None else e

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as e:
            raise self._named(e) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as e:
            raise self._named(e) from None

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _discard_stdout() -> None:
    """Send what the failed standard output still holds to the null device, so that Python's
    own flush at exit does not raise a second error after limbsim's message."""
    try:
        sys.stdout.flush()
    except OSError:
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, sys.stdout.fileno())
            os.close(null)
        except (OSError, ValueError, AttributeError):
            pass


def _os_error_text(e: OSError, args: argparse.Namespace) -> str:
    """One sentence naming the path and what the system said, e.g. for ``--out`` on a file.

    A write to an already open file (a full disk) raises an OSError without a file name; the
    standard output is named by :class:`_NamedStdout`, other files by the command's output
    options (``--out``, ``--renders``).
    """
    reason = e.strerror or str(e)
    full = e.errno in DISK_FULL_ERRNOS
    advice = ("free space on that disk or write somewhere else" if full else
              "check the path and its folder, and that the folder is writable")
    if e.filename == STDOUT_NAME:
        _discard_stdout()
        return (f"cannot write the standard output: {reason}; "
                + ("free space on the disk it is redirected to, or redirect it elsewhere."
                   if full else "check where the output is redirected."))
    if e.filename is not None:
        return f"cannot read or write {str(e.filename)!r}: {reason}; {advice}."
    outputs = [f"--{name} {str(getattr(args, name))!r}"
               for name in OUTPUT_OPTIONS if getattr(args, name, None)
               and not (name == "renders" and getattr(args, "no_render", False))]
    where = " or ".join(outputs) if outputs else "the command's input or output"
    return f"cannot read or write the files of {where}: {reason}; {advice}."


def run_interruptible(command: str, run: Callable[[], int]) -> int:
    """``run()``'s exit code; on Ctrl-C anywhere in it (imports, solving, rendering, writing) one
    line on stderr and :data:`limbsim.interrupt.EXIT_INTERRUPTED`, never a traceback. A
    ``KeyboardInterrupt`` whose argument is a sentence (what was written) adds it to the line."""
    from limbsim.interrupt import EXIT_INTERRUPTED, end_startup_guard, interrupted_message

    end_startup_guard()  # from here on a Ctrl-C is a KeyboardInterrupt, caught below
    try:
        return run()
    except KeyboardInterrupt as e:
        detail = e.args[0] if e.args and isinstance(e.args[0], str) else ""
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        print(interrupted_message(command, detail), file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED

