"""``limbsim batch``: many postures from a CSV file into one results table (:mod:`limbsim.studies.batch.study`).

The CSV is read by :func:`limbsim.studies.batch.study.read_postures_csv` and solved by
:func:`limbsim.studies.batch.study.solve_batch`, which streams the rows to ``--out``; this module parses the
options, turns the API's parameter names in messages into the options (``--no-resume``), and
turns Ctrl-C, SIGTERM and a dead worker into one line saying what was kept. Exit codes are those
of :mod:`limbsim.cli`.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import Any

from limbsim.studies.batch.study import (BatchWorkerDied, IgnoredColumnsWarning, _check_out, read_postures_csv,
                           solve_batch)
from limbsim.studies.batch.inputs import OPTIONAL_INPUT_COLUMNS, _describe_column_sets
from limbsim.studies.batch.layout import _PARTIAL_SUFFIX, DEFAULT_LOAD_N, DEFAULT_LOAD_SITE
from limbsim.studies.batch.run import (AUTO_PROCESSES, _auto_processes, _parse_processes,
                               _serial_estimate_s)
from limbsim.studies.batch.record import read_record, record_path
from limbsim.cli.any_model import parse_site
from limbsim.exit_codes import (EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_SOLVER_FAILED,
                                EXIT_TERMINATED)
from limbsim.models.paper_arm.model import BALANCED_BY_DEFAULT, load_model
from limbsim.output.part_checksums import DamagedPartWarning, notes_on_stderr

__all__ = ["add_parser", "run"]


class _Terminated(BaseException):
    """SIGTERM arrived (``kill PID``, a job scheduler, systemd): raised in the main thread so
    that the batch stops as on Ctrl-C (the working file is kept, the pool shut down) and the
    command line can say what was kept. A BaseException, like KeyboardInterrupt, so that no
    ``except Exception`` on the way swallows it."""


class _SigtermRaises:
    """While the command runs, SIGTERM raises :class:`_Terminated` instead of ending the process
    silently; the previous handler is restored after. Only the main thread can set handlers;
    elsewhere this does nothing."""

    def __enter__(self) -> None:
        self._old = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGTERM, self._raise)

    @staticmethod
    def _raise(signum: int, frame: Any) -> None:
        raise _Terminated

    def __exit__(self, *exc: object) -> None:
        if self._old is not None:
            signal.signal(signal.SIGTERM, self._old)


_CLI_OPTIONS = ((re.compile(r"\bresume=False\b"), "--no-resume"),
                (re.compile(r"\bbackend='([a-z]+)'"), r"--backend \1"),
                (re.compile(r"\bprocesses=1\b"), "--processes 1"))
"""The API's parameters as the messages of :func:`solve_batch` name them, and the command
line's options for them: a ``limbsim batch`` user is told the option to pass."""


def _for_cli(message: str) -> str:
    """A message of :func:`solve_batch` with its parameter names (``resume=False``) replaced by
    the command line's options (``--no-resume``)."""
    for pattern, option in _CLI_OPTIONS:
        message = pattern.sub(option, message)
    return message


def _processes_arg(text: str) -> int | str:
    """``--processes``: an integer >= 1 or ``auto``."""
    if text.strip().lower() == AUTO_PROCESSES:
        return AUTO_PROCESSES
    try:
        return _parse_processes(int(text))  # type: ignore[return-value]  # int for an int
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 1 or "
                                         f"{AUTO_PROCESSES!r}") from None


def _cli_model(args: argparse.Namespace) -> Any:
    """``--model``'s model, loaded once here to read the input's columns (None: the paper
    arm); the paper arm's options with --model, and --model's options without it, are
    refused."""
    if args.model is None:
        for value, option in ((args.lock, "--lock"), (args.add_site, "--add-site")):
            if value:
                raise ValueError(f"{option} is for a generic model; give --model NAME|PATH too.")
        return None
    for value, option in ((args.variant, "--variant"), (args.com, "--com"),
                          (args.forearm, "--forearm"), (args.shoulder_girdle or None,
                                                        "--shoulder-girdle")):
        if value is not None:
            raise ValueError(f"{option} is for the paper's arm; with --model leave it out.")
    from limbsim.model.loading import load_generic_model  # noqa: PLC0415

    return load_generic_model(args.model, locked=args.lock, balanced=args.balance,
                              sites=[parse_site(t) for t in args.add_site])


def _kept_text(out: str, variant: str | None) -> str:
    """What an interrupted batch left for a resume, in one sentence."""
    p = Path(out)
    working = p.with_name(p.name + _PARTIAL_SUFFIX)
    if not working.is_file():
        return (f"No case was finished; {str(p)!r} is unchanged." if p.exists()
                else "No case was finished.")
    try:
        with open(working, "rb") as f:
            lines = sum(block.count(b"\n") for block in iter(lambda: f.read(1 << 20), b""))
    except OSError:
        return f"The finished cases are kept in {str(working)!r}."
    record = None
    try:
        record = read_record(record_path(p))
    except ValueError:
        pass
    n_muscles = len(record.muscles) if record is not None else load_model(
        variant or "anatomical").n_muscles
    n_cases = max(0, lines - 1) // n_muscles  # one line per muscle
    return f"{n_cases} finished case(s) are kept in {str(working)!r}."


def run(args: argparse.Namespace) -> int:
    """``limbsim batch``: 0 when done (even with failed cases), 1 on bad input, 4 when a worker
    process died, 130 on Ctrl-C and 143 on SIGTERM (no traceback; the message says what was
    kept). A part or working-file case that did not match its checksum, and is solved again,
    is one ``note:`` line."""
    with _SigtermRaises(), notes_on_stderr("limbsim batch", DamagedPartWarning):
        return _run_batch_command(args)


def _run_batch_command(args: argparse.Namespace) -> int:
    resume = "Run the same command again to resume (--no-resume starts over)."
    try:
        _check_out(args.out, input_path=args.input)  # before any work: not the input, no dir
        model = _cli_model(args)
        with warnings.catch_warnings(record=True) as notes:
            warnings.simplefilter("always", IgnoredColumnsWarning)
            postures = read_postures_csv(args.input, model=model)
        for note in notes:
            if issubclass(note.category, IgnoredColumnsWarning):
                print(f"limbsim batch: note: {note.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(note.message, note.category, note.filename, note.lineno)
        objectives = args.objective or ("F02",)
        if isinstance(args.processes, int) and args.processes > 1:
            n_loads = 1 if "load_N" in postures.columns else len(args.load or (DEFAULT_LOAD_N,))
            n_cases = len(postures) * n_loads * len(objectives)
            if _auto_processes(n_cases, args.backend) == 1:
                print(f"limbsim batch: note: {n_cases} case(s) are about "
                      f"{_serial_estimate_s(n_cases, args.backend):.2g} s of work in one "
                      f"process; starting {args.processes} worker processes takes a few "
                      f"seconds, so --processes 1 (or auto) is faster here.", file=sys.stderr)
        if model is None:
            result = solve_batch(
                postures, loads=args.load, objectives=objectives,
                variant=args.variant or "anatomical", centre_of_mass=args.com or "midpoint",
                forearm=args.forearm or "supinated", shoulder_girdle=args.shoulder_girdle,
                bounds=args.bounds or "paper", balanced=args.balance or BALANCED_BY_DEFAULT,
                load_site=args.load_at or DEFAULT_LOAD_SITE, solver=args.solver,
                backend=args.backend, processes=args.processes, out=args.out, curves=args.curves,
                resume=not args.no_resume, keep_in_memory=False, progress=args.progress)
        else:
            result = solve_batch(
                postures, loads=args.load, objectives=objectives, model=args.model,
                locked=args.lock, sites=[parse_site(t) for t in args.add_site],
                bounds=args.bounds, balanced=args.balance, load_site=args.load_at,
                solver=args.solver, backend=args.backend, processes=args.processes, out=args.out,
                resume=not args.no_resume, keep_in_memory=False, progress=args.progress,
                curves=args.curves)
    except ValueError as e:
        print(f"limbsim batch: error: {_for_cli(str(e))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"limbsim batch: interrupted. {_kept_text(args.out, args.variant)} {resume}",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except _Terminated:
        print(f"limbsim batch: terminated (SIGTERM). {_kept_text(args.out, args.variant)} "
              f"{resume}", file=sys.stderr)
        return EXIT_TERMINATED
    except BatchWorkerDied:
        print(f"limbsim batch: error: a worker process stopped abruptly (killed by a signal, "
              f"out of memory, or a crash in native code). {_kept_text(args.out, args.variant)} "
              f"{resume} --processes 1 shows a crash's own error.", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    print(f"{result.n_cases} cases, {result.n_failed} failed", file=sys.stderr)
    return EXIT_OK


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``limbsim batch`` on an argparse subparsers object; returns its parser.

    Its handler (``args.func``) returns 0 when the batch is done, even with failed cases (a
    line ``N cases, M failed`` goes to stderr), 1 on bad input, 4 when a worker process died,
    130 on Ctrl-C and 143 on SIGTERM (the finished cases are kept; the same command resumes).
    """
    p = subparsers.add_parser(
        "batch", help="solve many postures from a CSV file into a results table",
        description="Solve every posture of a CSV file (times every --load and --objective) and "
                    "stream one row per case and muscle to --out. Angles in the input are in the "
                    "units of its column names (shoulder_deg, ..., or arm_deg, ... for the "
                    "paper's segment angles); results are in SI units (rad, N, N m).",
        epilog="example: limbsim batch --input postures.csv --out results.csv --objective F02 "
               "F01 --load 0 30\ninput columns (any case; others are ignored "
               f"with a note): one of {_describe_column_sets()}; optional "
               f"{', '.join(OPTIONAL_INPUT_COLUMNS)}; separated by commas, semicolons or tabs; "
               "posture_id: integers in the int64 range, kept exactly\n"
               "exit codes: 0 done (failed cases are recorded in their rows), 1 bad input, "
               "4 a worker process died, 130 interrupted (Ctrl-C) or 143 terminated (SIGTERM; "
               "in both the finished cases are kept and the same command resumes)\n"
               "a resume continues only the same batch: the same settings, input and --backend "
               "(the two backends agree within 1e-6, so a file is resumed under the backend "
               "that wrote it)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--input", required=True, metavar="POSTURES.CSV",
                   help="postures file, one posture per line (see read_postures_csv)")
    p.add_argument("--out", required=True, metavar="RESULTS.CSV",
                   help="results file (.csv, or .parquet with pyarrow); an existing one of "
                        "the same batch is resumed (other settings or input: exit 1)")
    p.add_argument("--objective", action="extend", nargs="+", metavar="NAME",
                   help="objective name(s) or alias(es) (default F02)")
    p.add_argument("--load", action="extend", nargs="+", type=float, metavar="NEWTONS",
                   help="load magnitude(s) in N at --load-at, straight down (default: the "
                        f"file's load_N column, else {DEFAULT_LOAD_N:g} N as for limbsim solve; "
                        "0 is gravity only)")
    p.add_argument("--load-at", default=None, metavar="SITE",
                   help="site the loads act at (default hand_end, the paper arm's; with --model "
                        "a named model's own load site, e.g. myoarm's mc3_head_r, or a site of "
                        "that model)")
    p.add_argument("--model", default=None, metavar="NAME|PATH",
                   help="any MuJoCo musculoskeletal model instead of the paper arm: an MJCF "
                        "file, myoelbow or myoarm; input columns <coordinate>_deg, _rad "
                        "(hinges) or _m (slides), unnamed coordinates at the model's default")
    p.add_argument("--lock", nargs="+", default=[], metavar="COORDINATE",
                   help="with --model: coordinates held by the world")
    p.add_argument("--add-site", action="append", default=[], metavar="NAME=BODY:X,Y,Z",
                   help="with --model: add a load site to BODY (metres in its frame)")
    p.add_argument("--variant", default=None, choices=["anatomical", "paper"],
                   help="muscle routing of the paper arm (default anatomical)")
    p.add_argument("--com", default=None, choices=["midpoint", "reference"],
                   help="segment centres of mass of the paper arm (default midpoint)")
    p.add_argument("--forearm", default=None, choices=["supinated", "neutral"],
                   help="forearm rotation of the paper arm (default supinated)")
    p.add_argument("--shoulder-girdle", action="store_true",
                   help="the paper arm's clavicle and scapula follow shoulder elevation")
    p.add_argument("--bounds", default=None, choices=["paper", "physiological"],
                   help="force bounds (default paper: 0..Fmax; with --model physiological, "
                        "MuJoCo's own curves)")
    p.add_argument("--curves", default=None, choices=["paper", "millard", "mujoco"],
                   help="muscle curves of the paper arm: the paper's (default), Millard 2012 "
                        "with MoBL-ARMS's parameters, or MuJoCo's own")
    p.add_argument("--balance", nargs="+", default=None, metavar="JOINT",
                   help="joints the muscles balance (default elbow wrist; with --model a named "
                        "model's own set, or for an MJCF every coordinate not locked)")
    p.add_argument("--solver", default="CLARABEL", help="cvxpy solver (default CLARABEL)")
    p.add_argument("--backend", default="reference", choices=["reference", "fast"],
                   help="force sharing: cvxpy per case (reference, default) or limbsim's "
                        "vectorised dual Newton for F01-F03 (fast; equal to the reference "
                        "within 1e-6 relative objective (or 1e-12 of the objective at 10 %% "
                        "of Fmax, if larger) and 1e-6 N per muscle)")
    p.add_argument("--processes", type=_processes_arg, default=AUTO_PROCESSES, metavar="P",
                   help="worker processes, or auto (default): every core when the batch is "
                        "large enough to repay their start (a few seconds), else 1; small "
                        "batches (hundreds of cases, tens of thousands with --backend fast) "
                        "are faster in one process")
    p.add_argument("--no-resume", action="store_true",
                   help="discard an existing --out and recompute instead of resuming it")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar (default: on for more than 200 cases on a terminal)")
    return p
