"""Reproduce the paper's Tables 1, 3 and 4 with limbsim and set them beside the published numbers.

Everything here is computed from the model, with no factor tuned to the paper: the anatomy is
MoBL-ARMS's (Holzbaur et al. 2005; Saul et al. 2015), the paper's own anatomy table being
unpublished. :func:`reproduce` writes CSV and Markdown tables, a plot of Table 4 and a written
comparison; ``limbsim reproduce`` is its command line. ``docs/reproduction.md`` is the
``comparison.md`` of a run, and a test checks that it equals a fresh one.

Every file is the same from run to run and whatever the number of BLAS threads, and the
tables and text depend on no detail of a failed solve: a solve that did not succeed is reported
by its status class only ("fails (inaccurate: SLSQP stopped early)", "fails (solver_error)",
"infeasible"), without its iterations, forces or solver message, which change from run to run
(a failed SLSQP run stops after a different number of iterations with the BLAS threads) and
from release to release (SciPy's message for the same failure). Iteration counts and forces are
given for successful solves only, and ``comparison.md`` names the versions that made it
(:func:`limbsim.models.paper_arm.reproduce_comparison.versions_made_with`): the iteration counts depend on them. CSV values are rounded to
:data:`CSV_DECIMALS` decimals (converged SLSQP runs differ in the last ~12 digits with the thread
count).

The cases (:mod:`limbsim.models.paper_arm.paper` holds the published numbers):

- Table 1: position 3 (arm hanging, elbow 90 deg, hand in line), 30 N straight down at the end
  of the hand, objectives F01-F03: iterations (Clarabel's and the paper's SLSQP) and the force
  of the biceps long head.
- Table 3: every muscle in positions 1-4, 30 N at the end of the hand, F02.
- Table 4: normalised biceps activation (Eq. 14, by the 5 kg case) for 0.5-5 kg hung at the
  hand's centre of gravity in position 3, F01-F03, beside the measured EMG column.

This module writes the files; the cases are computed in :mod:`limbsim.models.paper_arm.reproduce_cases`,
their cells formatted in :mod:`limbsim.models.paper_arm.reproduce_cells`, and the written comparison
composed in :mod:`limbsim.models.paper_arm.reproduce_comparison`.
"""

from __future__ import annotations

import csv
import io
import math
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from limbsim.models.paper_arm import paper
from limbsim.statics.mechanics import downward_load
from limbsim.models.paper_arm.model import Forearm, load_model, Variant
from limbsim.solve.posture_solver import PostureSolver
from limbsim.models.paper_arm.curve_comparison import curve_comparison_markdown
from limbsim.models.paper_arm.table4_plot import Table4Curve, plot_table4
from limbsim.models.paper_arm.reproduce_cases import (BICEPS, _ExtraSolves, forearm_tables, _joint_angles,
                                               PAPER_OBJECTIVES, SLSQP_TIGHT_FTOL, table1, table3,
                                               table4, TABLE_4_LOAD_SITE, TABLE_LOAD_SITE)
from limbsim.models.paper_arm.reproduce_cells import (_curve_status, _fixed, _force, _iterations,
                                               _md_table, _solved, _status_note, table4_plot_notes)
from limbsim.models.paper_arm.reproduce_comparison import _comparison

__all__ = ["reproduce", "RENDERS_SUBDIR", "CSV_DECIMALS"]

RENDERS_SUBDIR = "renders"  # images and video go to <out>/renders unless a folder is given
CSV_DECIMALS = 6  # N to 1 µN, activations to 1e-6: far above the BLAS-thread noise (~1e-12)


def _write(out: Path, stem: str, header: Sequence[str], rows: Sequence[Sequence[object]],
           title: str) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([_fixed(v, CSV_DECIMALS) if isinstance(v, float) else v for v in r] for r in rows)
    _write_text_atomically(out / f"{stem}.csv", buf.getvalue())
    md = f"### {title}\n\n{_md_table(header, rows)}\n"
    _write_text_atomically(out / f"{stem}.md", md)
    return md


def _write_text_atomically(path: Path, text: str) -> None:
    """Write UTF-8 text under a temporary name beside ``path``, then ``os.replace`` it there, so
    that a crash never leaves a truncated table that looks complete (see
    ``limbsim.render._atomic_output``, which the PNG writers use)."""
    from limbsim.render import _atomic_output  # lazy: limbsim.render needs OpenGL

    with _atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _plot_table4(path: Path, curves: dict[str, list[Table4Curve]]) -> None:
    """``out/table4.png`` (:mod:`limbsim.models.paper_arm.table4_plot`), of the anatomical routing."""
    plot_table4(path, curves["anatomical"], notes=table4_plot_notes(curves["anatomical"]),
                decimals=CSV_DECIMALS)


class _Progress:
    """Reports each step of :func:`reproduce` with the seconds since it started."""

    def __init__(self, report: Callable[[str], None] | None) -> None:
        self._report = report
        self._started = time.perf_counter()

    def __call__(self, what: str) -> None:
        if self._report is not None:
            self._report(f"[{time.perf_counter() - self._started:5.1f} s] {what}")



def reproduce(out_dir: str | Path = "out", *, render: bool = True,
              renders_dir: str | Path | None = None,
              variants: Sequence[str] = ("anatomical", "paper"), verbose: bool = True,
              progress: Callable[[str], None] | None = None) -> Path:
    """Compute Tables 1, 3, 4 and write them with the paper's numbers beside them.

    The tables, plot and comparison are written before the images, so that they are complete
    even when rendering fails (no OpenGL backend: :class:`limbsim.render.RenderError`).

    Args:
        out_dir: folder for ``table1.*``, ``table3.*``, ``table4.*``, ``table4.png`` and
            ``comparison.md`` (created if missing).
        render: also render the posture images and the flexion video.
        renders_dir: folder for them; default ``<out_dir>/renders`` (:data:`RENDERS_SUBDIR`).
            ``"renders"`` from the repository root regenerates the committed figures.
        variants: model variants for Tables 1 and 3 (Table 4 uses the anatomical model).
        verbose: print the comparison (tables included) on stdout.
        progress: called with one line per step (``limbsim reproduce`` prints them on stderr);
            None for silence.

    Returns:
        The path of ``comparison.md``.
    """
    out = Path(out_dir)
    renders = None if not render else (Path(renders_dir) if renders_dir is not None
                                       else out / RENDERS_SUBDIR)
    step = _Progress(progress)
    out.mkdir(parents=True, exist_ok=True)
    step(f"loading the {', '.join(variants)} model(s)")
    models = {v: load_model(Variant.parse(v)) for v in variants}
    sections = []

    header = ["routing", "objective", "biceps LH [N] limbsim Clarabel",
              "biceps LH [N] published", "iterations Clarabel", "iterations SLSQP ftol 1e-6",
              "biceps LH [N] SLSQP ftol 1e-6", "SLSQP ftol 1e-6 status",
              "iterations SLSQP scaled, ftol 1e-12", "biceps LH [N] SLSQP scaled, ftol 1e-12",
              "iterations published", "Clarabel status"]
    rows = []
    t1_cases = {}
    for v, m in models.items():
        step(f"Table 1, {v} routing: F01-F03 with Clarabel and SLSQP (two tolerances)")
        t1_cases[v] = table1(m)
    for v in models:
        for c in t1_cases[v]:
            rows.append([v, c.objective, _force(c.clarabel, [BICEPS]), c.paper_biceps_N,
                         _iterations(c.clarabel), _iterations(c.slsqp_default),
                         _force(c.slsqp_default, [BICEPS]),
                         _status_note(c.slsqp_default),
                         _iterations(c.slsqp_tight),
                         _force(c.slsqp_tight, [BICEPS]), c.paper_iterations,
                         _status_note(c.clarabel)])
    sections.append(_write(out, "table1", header, rows,
                           "Table 1: objectives at position 3, 30 N at the end of the hand"))

    header = ["id", "muscle (paper)", "model strings"]
    for v in models:
        header += [f"{v} routing P{n} [N]" for n in paper.TABLE_2_POSITIONS]
    header += [f"published P{n} [N]" for n in paper.TABLE_2_POSITIONS]
    sols = {}
    for v, m in models.items():
        step(f"Table 3, {v} routing: F02 in positions 1-4")
        sols[v] = table3(m)
    rows = []
    for row in paper.TABLE_3:
        strings = paper.TABLE_3_MODEL_MUSCLES[row.id]
        r: list[object] = [row.id, row.name, "+".join(strings)]
        for v in models:
            r += [_force(sols[v][n], strings) for n in paper.TABLE_2_POSITIONS]
        r += [row.force_at(n) for n in paper.TABLE_2_POSITIONS]
        rows.append(r)
    extra: list[object] = ["-", "biceps brachii (SH), not in the paper", "BICshort"]
    for v in models:
        extra += [_force(sols[v][n], ["BICshort"]) for n in paper.TABLE_2_POSITIONS]
    rows.append(extra + [math.nan] * len(paper.TABLE_2_POSITIONS))
    status_row: list[object] = ["", "status", ""]
    for v in models:
        status_row += [_status_note(sols[v][n]) for n in paper.TABLE_2_POSITIONS]
    rows.append(status_row + [""] * len(paper.TABLE_2_POSITIONS))
    sections.append(_write(out, "table3", header, rows,
                           "Table 3: muscle forces, F02, 30 N at the end of the hand"))

    step("Table 4: 10 loads, F01-F03 with Clarabel and F03 with SLSQP")
    anatomical = models.get("anatomical") or load_model()
    curves = {"anatomical": table4(anatomical)}
    header = ["load [kg]", "measured EMG (published)"]
    header += [f"limbsim {c.label}" for c in curves["anatomical"]]
    header += [f"published model {o}" for o in PAPER_OBJECTIVES]
    header += [f"diff limbsim {o} vs EMG [%]" for o in PAPER_OBJECTIVES]
    header += [f"published diff {o} [%]" for o in PAPER_OBJECTIVES]
    rows = []
    for i, prow in enumerate(paper.TABLE_4):
        r = [prow.load_kg, prow.measured_emg]
        r += [float(_solved(c)[i]) for c in curves["anatomical"]]
        r += [prow.model(o) for o in PAPER_OBJECTIVES]
        r += [100.0 * (float(_solved(c)[i]) - prow.measured_emg) / prow.measured_emg
              for c in curves["anatomical"][:3]]
        r += [prow.difference_pct(o) for o in PAPER_OBJECTIVES]
        rows.append(r)
    mad = {c.label: float(np.mean(np.abs(_solved(c) - np.array(
        [p.measured_emg for p in paper.TABLE_4])))) for c in curves["anatomical"]}
    mad_paper = {o: float(np.mean([abs(p.model(o) - p.measured_emg) for p in paper.TABLE_4]))
                 for o in PAPER_OBJECTIVES}
    rows.append(["mean |diff|", ""] + [mad[c.label] for c in curves["anatomical"]]
                + [mad_paper[o] for o in PAPER_OBJECTIVES] + [""] * 6)
    rows.append(["status", ""] + [_curve_status(c) for c in curves["anatomical"]]
                + [""] * (len(header) - 2 - len(curves["anatomical"])))
    sections.append(_write(out, "table4", header, rows,
                           "Table 4: normalised biceps activation, position 3, load at the "
                           "hand's centre of gravity"))
    _plot_table4(out / "table4.png", curves)

    step("Tables 1 and 4 with the forearm neutral (palm to the body) beside supinated")
    neutral = load_model(Variant.ANATOMICAL, forearm=Forearm.NEUTRAL)
    t1_pose, t4_pose = forearm_tables(anatomical, neutral)
    header = ["objective", "biceps LH [N] supinated", "biceps LH [N] neutral",
              "biceps LH [N] published", "status supinated", "status neutral"]
    rows = [[o, _force(t1_pose["supinated"][o], [BICEPS]), _force(t1_pose["neutral"][o], [BICEPS]),
             paper.TABLE_1[o].biceps_force_N, _status_note(t1_pose["supinated"][o]),
             _status_note(t1_pose["neutral"][o])] for o in PAPER_OBJECTIVES]
    sections.append(_write(out, "table1_forearm", header, rows,
                           "Table 1 by forearm rotation: anatomical routing, position 3, 30 N "
                           "at the end of the hand, supinated and neutral (palm to the body, "
                           "the paper's Sec. 3.1)"))
    header = ["load [kg]", "measured EMG (published)"]
    header += [f"{pose} {c.label}" for pose in ("supinated", "neutral") for c in t4_pose[pose]]
    header += [f"published model {o}" for o in PAPER_OBJECTIVES]
    rows = []
    for i, prow in enumerate(paper.TABLE_4):
        r = [prow.load_kg, prow.measured_emg]
        r += [float(_solved(c)[i]) for pose in ("supinated", "neutral") for c in t4_pose[pose]]
        r += [prow.model(o) for o in PAPER_OBJECTIVES]
        rows.append(r)
    emg = np.array([p.measured_emg for p in paper.TABLE_4])
    rows.append(["mean |diff|", ""] + [float(np.mean(np.abs(_solved(c) - emg)))
                                       for pose in ("supinated", "neutral") for c in t4_pose[pose]]
                + [mad_paper[o] for o in PAPER_OBJECTIVES])
    sections.append(_write(out, "table4_forearm", header, rows,
                           "Table 4 by forearm rotation: normalised biceps activation, "
                           "position 3, load at the hand's centre of gravity, supinated and "
                           "neutral (palm to the body, the paper's Sec. 4.1)"))

    step("written comparison")
    q3, load30 = _joint_angles(3), 30.0  # Table 1's case: 30 N, position 3
    extras = _ExtraSolves(
        slsqp_f02_tight_ftol=PostureSolver(anatomical, objective="F02", solver="SLSQP",
                                           slsqp_ftol=SLSQP_TIGHT_FTOL).solve(
            q3, [downward_load(load30, TABLE_LOAD_SITE)]),
        f02_at_hand_com=PostureSolver(anatomical, objective="F02").solve(
            q3, [downward_load(load30, TABLE_4_LOAD_SITE)]))
    text = _comparison(models, curves, sections, t1_cases, sols, extras)
    text += "\n" + curve_comparison_markdown(anatomical)  # names the curves; the three side by side
    path = out / "comparison.md"
    _write_text_atomically(path, text)
    if verbose:
        print(text, flush=True)
    if renders is not None:
        from limbsim.models.paper_arm.figures import render_paper_figures  # lazy: the renderer

        step(f"images and video into {renders}/ (--no-render skips them)")
        render_paper_figures(renders)
    step("done")
    return path
