"""`limbsim reproduce`, the committed docs it writes, and the benchmark's set-up.

Two runs of the reproduction are shared by the tests of this module (each takes ~10-20 s): one in
this process with the default BLAS threads and without rendering, one in a fresh interpreter with
one BLAS thread and no OpenGL backend (so that it also shows what a machine without one sees).
"""

from __future__ import annotations

import ast
import contextlib
import csv
import importlib
import io
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from limbsim.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_OK, main
from limbsim.models.paper_arm.reproduce_cells import table4_plot_notes
from limbsim.models.paper_arm.reproduce_comparison import VERSIONED_PACKAGES, versions_made_with
from limbsim.models.paper_arm.table4_plot import Table4Curve
from limbsim.models.paper_arm.validation import (SWEEP_TITLES, format_validation, validate_all,
                                          validation_report)
from lock_pins import skip_unless_on_lock

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
SUMMARY = DOCS / "reproducing-the-paper.md"  # the README's "in short" on the reproduction
SUBPROCESS_TIMEOUT_S = 300  # a whole reproduction in a fresh interpreter on a shared machine
TABLE_FILES = ("table1.csv", "table1.md", "table3.csv", "table3.md", "table4.csv", "table4.md",
               "table4.png", "table1_forearm.csv", "table1_forearm.md", "table4_forearm.csv",
               "table4_forearm.md", "comparison.md")
ONE_BLAS_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@pytest.fixture(scope="module")
def here(tmp_path_factory) -> dict:
    """`limbsim reproduce --no-render` in this process: exit code, files, stdout, stderr."""
    out = tmp_path_factory.mktemp("reproduce_here") / "out"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["reproduce", "--out", str(out), "--no-render"])
    return dict(code=code, out=out, stdout=stdout.getvalue(), stderr=stderr.getvalue())


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> dict:
    """`limbsim reproduce` in a fresh interpreter, one BLAS thread, no OpenGL backend."""
    out = tmp_path_factory.mktemp("reproduce_fresh") / "out"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(ONE_BLAS_THREAD, PYOPENGL_PLATFORM="no-such-platform")
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from limbsim.cli import main; sys.exit(main())",
         "reproduce", "--out", str(out)],
        capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S, env=env)
    return dict(code=proc.returncode, out=out, stdout=proc.stdout, stderr=proc.stderr)


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


# -- item 13: the committed docs equal a fresh run, whatever the BLAS threads ----------------
# (on the lock's versions only: the iteration counts depend on them; issue 20)


def test_committed_reproduction_equals_a_fresh_run(here) -> None:
    skip_unless_on_lock(VERSIONED_PACKAGES, "docs/reproduction.md")
    assert here["code"] == EXIT_OK, here["stderr"]
    fresh_text = (here["out"] / "comparison.md").read_text(encoding="utf-8")
    assert (DOCS / "reproduction.md").read_text(encoding="utf-8") == fresh_text, (
        "docs/reproduction.md is stale: `limbsim reproduce --no-render` and copy "
        "out/comparison.md to docs/reproduction.md")


def test_files_are_byte_identical_with_one_blas_thread(here, fresh) -> None:
    skip_unless_on_lock(VERSIONED_PACKAGES, "docs/reproduction.md")
    for name in TABLE_FILES:
        assert (fresh["out"] / name).read_bytes() == (here["out"] / name).read_bytes(), name


def test_a_failed_solve_reports_its_status_class_only(here) -> None:
    """No iterations or forces of a failed run in Table 1 (they change with the release and the
    platform; issue 20): its status class, "fails (...)" or "infeasible; ..."."""
    rows = _csv(here["out"] / "table1.csv")
    columns = [("iterations Clarabel", "biceps LH [N] limbsim Clarabel", "Clarabel status"),
               ("iterations SLSQP ftol 1e-6", "biceps LH [N] SLSQP ftol 1e-6",
                "SLSQP ftol 1e-6 status")]
    failed = set()
    for row in rows:
        for iterations, force, status in columns:
            if row[status] == "optimal":
                assert int(row[iterations]) > 0 and float(row[force]) > 0.0
                continue
            failed.add(row[status].split(" ")[0])
            assert re.fullmatch(r"fails \((inaccurate: SLSQP stopped early|[a-z_]+)\)|"
                                r"infeasible; .*", row[status]), row[status]
            assert row[iterations] == "n/a", (row["routing"], row["objective"], iterations)
            assert row[force] == "nan", (row["routing"], row["objective"], force)
    # SLSQP fails on the anatomical F02 and stops early on F03; the paper routing cannot hold
    assert failed == {"fails", "infeasible;"}, failed
    table4 = _csv(here["out"] / "table4.csv")
    slsqp = "limbsim F03 (SLSQP, ftol 1e-6)"
    assert table4[-1][slsqp].startswith("fails (")
    assert all(row[slsqp] == "nan" for row in table4[:-1]), "a failed run's activations"


def test_the_comparison_quotes_no_failed_solve_s_message_or_forces(here) -> None:
    """SciPy's message for the same SLSQP failure changed between releases ("Positive
    directional derivative for linesearch", "Inequality constraints incompatible"), and so do
    a failed run's forces: the written comparison gives neither (issue 20)."""
    from limbsim.models.paper_arm.model import load_model
    from limbsim.models.paper_arm.reproduce_cases import BICEPS, table1

    text = (here["out"] / "comparison.md").read_text(encoding="utf-8")
    failed = [sol for case in table1(load_model())
              for sol in (case.clarabel, case.slsqp_default, case.slsqp_tight)
              if not sol.success]
    assert failed  # SLSQP at the default ftol fails on F02 and F03
    for sol in failed:
        reason = sol.sharing.message.removeprefix("SLSQP: ").split(".")[0]
        assert reason not in text, reason
        biceps = sol.forces_by_name()[BICEPS]
        if np.isfinite(biceps):
            assert f"{biceps:.3f}" not in text and f"{biceps:.1f} N" not in text, biceps
    for message in ("Positive directional derivative", "Inequality constraints incompatible"):
        assert message not in text


def test_the_comparison_names_the_versions_that_made_it(here) -> None:
    from importlib.metadata import version

    text = (here["out"] / "comparison.md").read_text(encoding="utf-8")
    line = next(ln for ln in text.splitlines() if ln.startswith("Made with "))
    assert versions_made_with() in line
    for dist, shown in VERSIONED_PACKAGES.items():
        assert f"{shown} {version(dist)}" in line, dist
    assert f"Python {sys.version_info.major}.{sys.version_info.minor}" in line
    assert "MuJoCo" in line and "Clarabel" in line


def test_the_position_2_sum_does_not_depend_on_the_sign_of_round_off(monkeypatch) -> None:
    """"The strings that flex it pull N in all" counted the strings that do not cross the elbow
    by the sign of their round-off moment arm (0.0 or 1e-17 by release): 2284 N or 2314 N."""
    import limbsim.statics.mechanics
    from limbsim.models.paper_arm.model import Variant, load_model
    from limbsim.models.paper_arm.reproduce_cases import table3
    from limbsim.models.paper_arm.reproduce_comparison import _paper_routing_position_2_lines

    model = load_model(Variant.PAPER)
    solutions = table3(model)

    def sum_in_text() -> str:
        line = _paper_routing_position_2_lines(model, solutions, None)[0]
        return re.search(r"pull (\d+) N in all", line).group(1)

    exact = sum_in_text()
    original = limbsim.statics.mechanics.Statics.moment_arm

    def round_off_positive(self, muscle, joint):
        value = original(self, muscle, joint)
        return value if value != 0.0 else 1e-17  # the other release's round-off

    monkeypatch.setattr(limbsim.statics.mechanics.Statics, "moment_arm", round_off_positive)
    assert sum_in_text() == exact


def test_table_3_headers_name_routing_and_published_values_apart(here) -> None:
    with (here["out"] / "table3.csv").open(encoding="utf-8") as f:
        header = next(csv.reader(f))
    assert len(header) == len(set(header)), header
    for n in (1, 2, 3, 4):
        assert f"paper routing P{n} [N]" in header
        assert f"published P{n} [N]" in header
        assert f"anatomical routing P{n} [N]" in header


# -- item 15: progress, where the images go, no OpenGL backend -----------------------------


def test_reproduce_reports_its_progress_on_stderr(here) -> None:
    lines = [ln for ln in here["stderr"].splitlines() if ln.startswith("limbsim reproduce: [")]
    for step in ("Table 1", "Table 3", "Table 4", "comparison", "done"):
        assert any(step in ln for ln in lines), (step, here["stderr"])
    assert "[" not in here["stdout"].split("\n", 1)[0]  # stdout carries the results only


def test_without_opengl_it_says_the_tables_were_written_and_mentions_no_render(fresh) -> None:
    assert fresh["code"] == EXIT_ENVIRONMENT, fresh["stderr"]
    assert "Traceback" not in fresh["stderr"]
    for name in TABLE_FILES:
        assert (fresh["out"] / name).is_file(), name
    assert f"wrote {fresh['out']}/table1.*" in fresh["stdout"]
    assert "--no-render" in fresh["stderr"]
    # the images would have gone under --out, not into ./renders
    assert f"{fresh['out'] / 'renders'}/" in fresh["stderr"]


def test_renders_and_no_render_contradict(capsys, tmp_path) -> None:
    code = main(["reproduce", "--out", str(tmp_path / "o"), "--renders", str(tmp_path / "r"),
                 "--no-render"])
    assert code == EXIT_BAD_INPUT
    assert "not allowed with argument" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# -- item 20: what the written comparison answers, and the README's quotes from it ----------


def test_the_comparison_answers_the_reviewers_questions() -> None:
    text = (DOCS / "reproduction.md").read_text(encoding="utf-8")
    for heading in ("Position 2 in the paper routing", "SLSQP on F02",
                    "Table 1's case (Sec. 3.1)", "Extensors"):
        assert f"**{heading}" in text, heading
    position_2 = next(ln for ln in text.splitlines() if "Position 2 in the paper routing" in ln)
    assert "622.5 N" in position_2 and "1246.5 N" in position_2
    assert "palm turned to the body" in text
    assert "flexors on, extensors off" not in text


def test_readme_says_which_extensors_limbsim_recruits() -> None:
    summary = SUMMARY.read_text(encoding="utf-8")
    assert "extensors stay off" not in summary + README.read_text(encoding="utf-8")
    assert "ECRL" in summary and "ECRB" in summary


def test_readme_numbers_on_the_reproduction_come_from_the_committed_run() -> None:
    readme = README.read_text(encoding="utf-8")
    text = (DOCS / "reproduction.md").read_text(encoding="utf-8")
    section = SUMMARY.read_text(encoding="utf-8").split("In short:", 1)[1]
    numbers = re.findall(r"\d+\.\d+", section)
    assert numbers
    for number in numbers:
        assert number in text, number
    quoted = readme.split("which starts like this", 1)[1].split("```", 2)[1]
    table_lines = [ln.removesuffix(" ...").strip() for ln in quoted.splitlines()
                   if ln.startswith("|")]
    assert table_lines
    for line in table_lines:
        assert any(t.startswith(line) for t in text.splitlines()), line


def test_table_4_plot_notes_name_the_loads_slsqp_did_not_solve() -> None:
    loads = np.arange(1, 11) * 0.5
    statuses = tuple("ITERATION_LIMIT" if kg in (3.0, 3.5) else "OPTIMAL" for kg in loads)
    values = np.where([s == "OPTIMAL" for s in statuses], loads / 5.0, np.nan)
    curve = Table4Curve("F03 (SLSQP, ftol 1e-6)", loads, values, values, statuses)
    solved = Table4Curve("F02", loads, loads / 5.0, loads / 5.0, ("OPTIMAL",) * 10)
    notes = table4_plot_notes([solved, curve])
    assert len(notes) == 1
    assert "3.0 and 3.5 kg" in notes[0] and "iteration_limit" in notes[0] and "gap" in notes[0]


def test_table_4_plot_notes_call_slsqp_early_stops_inaccurate_not_gaps() -> None:
    loads = np.arange(1, 11) * 0.5
    statuses = tuple("INACCURATE" if kg < 3.0 else "OPTIMAL" for kg in loads)
    above = np.where([s == "INACCURATE" for s in statuses], loads * 10.0, 0.0)
    curve = Table4Curve("F03 (SLSQP, ftol 1e-6)", loads, loads / 5.0, loads / 5.0, statuses, above)
    notes = table4_plot_notes([curve])
    assert len(notes) == 1
    assert "inaccurate" in notes[0] and "5.0-25.0 %" in notes[0]
    assert "no solution" not in notes[0]  # its forces are plotted: no gap


def test_the_comparison_names_the_gap_on_the_plot() -> None:
    text = (DOCS / "reproduction.md").read_text(encoding="utf-8")
    f03 = next(ln for ln in text.splitlines() if "F03 and SLSQP's stopping rule" in ln)
    assert "gap" in f03 and "table4.png" in f03


# -- item 20: docs/validation.md -------------------------------------------------------------


@pytest.fixture(scope="module")
def checks() -> dict:
    return validate_all()


def test_validation_says_so_where_a_muscle_does_not_cross_the_joint(checks) -> None:
    table = format_validation({"anatomical": checks["anatomical"]})
    rows: dict[str, dict[str, list[str]]] = {}
    sweep = None
    for ln in table.splitlines():
        titled = [j for j, title in SWEEP_TITLES.items() if ln == f"*{title}*"]
        if titled:
            sweep = titled[0]
        elif ln.startswith("| ") and not ln.startswith("| muscle"):
            rows.setdefault(sweep, {})[ln.split("|")[1].strip()] = [
                c.strip() for c in ln.split("|")[2:-1]]
    # BRA spans the elbow only; BIClong the shoulder and the elbow, not the wrist
    assert float(rows["elbow"]["BRA"][0]) > 0.0
    assert rows["wrist"]["BRA"][0] == rows["shoulder"]["BRA"][0] == "does not cross"
    assert rows["wrist"]["BIClong"][0] == "does not cross"
    assert float(rows["shoulder"]["BIClong"][0]) > 0.0
    for sweep_rows in rows.values():  # no zero RMSE that reads like a perfect match
        assert all(float(r[0]) > 0.0 for r in sweep_rows.values()
                   if r[0] not in ("does not cross", "no reference data"))


def test_committed_validation_equals_a_fresh_run(checks) -> None:
    assert (DOCS / "validation.md").read_text(encoding="utf-8") == validation_report(checks), (
        "docs/validation.md is stale: python -m limbsim.models.paper_arm.validation > docs/validation.md")


# -- item 14: the benchmark's dependencies and its --quick sizes ------------------------------


@pytest.fixture
def bench(monkeypatch):
    """benchmarks/run.py imported as ``run`` from its folder (its spawned probe workers import it
    by that name), without its BLAS-thread settings leaking into os.environ."""
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    assert "run" not in sys.modules
    saved = dict(os.environ)
    try:
        module = importlib.import_module("run")
    finally:
        os.environ.clear()
        os.environ.update(saved)
    assert Path(module.__file__).resolve() == ROOT / "benchmarks" / "run.py"
    yield module
    sys.modules.pop("run", None)


def _requirement_name(requirement: str) -> str:
    return re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def test_every_module_the_benchmark_imports_is_installed_by_a_readme_step() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    core = {_requirement_name(r) for r in project["dependencies"]}
    extras = {name: {_requirement_name(r) for r in reqs}
              for name, reqs in project["optional-dependencies"].items()}
    tree = ast.parse((ROOT / "benchmarks" / "run.py").read_text(encoding="utf-8"))
    imported = {alias.name.split(".")[0] for node in ast.walk(tree)
                if isinstance(node, ast.Import) for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and node.module and node.level == 0}
    third_party = {m for m in imported if m not in sys.stdlib_module_names and m != "limbsim"}
    needed = third_party - core
    assert needed, "the benchmark times DAQP as a peer: it needs more than the core dependencies"
    docs = "".join(p.read_text(encoding="utf-8") for p in (
        README, *DOCS.glob("*.md"), ROOT / "benchmarks" / "README.md"))
    installed = {e for group in re.findall(
        r'pip install (?:-c constraints\.txt )?-e "\.\[([a-z,]+)\]"', docs)
                 for e in group.split(",")}
    covered = set().union(*(extras[e] for e in installed if e in extras))
    assert needed <= covered, (needed, installed)
    # and the extra is named for what it is: the package itself never imports DAQP
    owner = [e for e in extras if "daqp" in extras[e]]
    assert owner == ["bench"], owner
    package = "\n".join(p.read_text(encoding="utf-8") for p in (ROOT / "limbsim").glob("*.py"))
    assert "import daqp" not in package


def test_benchmark_statics_runs_with_fewer_postures_than_one_mujoco_chunk(bench) -> None:
    """`--quick` used 2000 postures against a 2048-posture MuJoCo batch: a broadcast error."""
    import limbsim
    from limbsim.statics.batched import DEFAULT_CHUNK

    model = limbsim.load_model()
    n = 50
    assert n < DEFAULT_CHUNK
    probe = bench._Probe(bench.QUICK_WAIT_BUDGET_S)
    try:
        rows = bench.statics_alone(model, n, 1, probe)
    finally:
        probe.close()
    assert probe.waited_s == 0.0  # --quick never waits for free cores
    timed = [r for r in rows if r["method"].startswith("FastStatics.compute,")]
    assert len(timed) == 2 and all(r["postures"] == n and r["us_per_posture"] > 0 for r in timed)
