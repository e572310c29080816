"""The README and the pages in docs/: every Python example runs, every example with a quoted output
prints what the page quotes, and every relative link points to a file or heading that exists.

An example is a fenced ``python`` or ``bash`` block; its quoted output is the plain fenced block
right after it (with at most one short sentence ending in ":" between them). Each example is
named in :data:`RUN_BY` (the test that runs it) or :data:`NOT_RUN` (why no test runs it here),
so that a new example without a test fails :func:`test_every_example_in_the_docs_is_run_by_a_test`.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import re
import shutil
import subprocess
import sys
import unicodedata
from dataclasses import dataclass
from pathlib import Path

import pytest

from limbsim.models.paper_arm.reproduce_comparison import VERSIONED_PACKAGES
from lock_pins import off_lock

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = (README, *sorted((ROOT / "docs").glob("*.md")))
FENCE = re.compile(r"^```([A-Za-z]*)\n(.*?)^```[ \t]*$", re.S | re.M)
BETWEEN_CODE_AND_OUTPUT = 400  # characters: "prints (our run, ...):" and the like, no more
QUOTED_RTOL = 1e-6  # relative: the reference solver's optimality (limbsim.sharing.OPTIMALITY_RTOL)
NEGLIGIBLE_NM = 1e-8  # a residual or balance below this (the closed-loop check's BALANCE_TOL_NM)
#                       is round-off, whose digits change with the releases: any such value agrees
SUBPROCESS_TIMEOUT_S = 600  # a map over a process pool on a shared two-core machine


@dataclass(frozen=True)
class Example:
    """A fenced ``python`` or ``bash`` block of a page, and the plain block quoting its output."""

    page: Path
    language: str
    code: str
    output: str | None


def _examples() -> list[Example]:
    found = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        blocks = list(FENCE.finditer(text))
        for k, block in enumerate(blocks):
            if block.group(1) not in ("python", "bash"):
                continue
            output = None
            if k + 1 < len(blocks) and blocks[k + 1].group(1) == "":
                between = text[block.end():blocks[k + 1].start()].strip()
                if not between or (len(between) <= BETWEEN_CODE_AND_OUTPUT
                                   and between.endswith(":")):
                    output = blocks[k + 1].group(2)
            found.append(Example(page, block.group(1), block.group(2), output))
    return found


EXAMPLES = _examples()

# a text that occurs in exactly one example -> the test of this module that runs it
RUN_BY = {
    'solver = limbsim.PostureSolver(model, objective="F02")        # built once':
        "test_first_python_call_prints_the_numbers_in_its_comments",
    "limbsim solve --angles 0 90 0 --load 30": "test_first_solve_prints_what_the_readme_says",
    'arm = limbsim.load_model("myoarm", locked=["elv_angle_r"':
        "test_first_python_call_on_myoarm_prints_the_numbers_in_its_comments",
    "limbsim solve --model myoarm --set elv_angle_r=90":
        "test_first_solve_on_myoarm_prints_what_the_readme_says",
    "limbsim map capability --model myoarm": "test_readme_capability_map_and_report_on_myoarm",
    "PointLoadArray.downward(np.full(1000, 30.0)": "test_speed_example_prints_what_it_says",
    'objectives=["F01", "F02"], out="sweep.csv")': "test_batch_example_runs",
    "maps.strength_map(0.02)": "test_maps_example_runs_as_a_script",
    'q = np.radians([[0, 90, 0], [90, 90, 0]])': "test_uncertainty_first_run_runs",
    "ParameterDistributions, monte_carlo, plot_settling": "test_uncertainty_page_examples_run",
    's.d_force("BIClong", "fmax_N[BIClong]")': "test_uncertainty_page_examples_run",
    'elbow = limbsim.load_model("myoelbow")                         # 6 muscles': "test_uncertainty_other_models_example_runs",
    'arm = limbsim.load_model("myoarm", sites=[head]': "test_myoarm_example_prints_what_the_page_says",
    "limbsim solve --model myoarm --set elbow_flexion_r=90":
        "test_myoarm_command_line_prints_what_the_page_says",
    "limbsim batch --model myoelbow --input elbow.csv":
        "test_myoelbow_batch_prints_what_the_page_says",
    "limbsim batch --model myoelbow --input angles.csv":
        "test_myoelbow_strength_along_the_elbow_prints_what_the_page_says",
    'motion = read_motion("arm26_InverseKinematics.mot", model)':
        "test_motion_example_runs_on_arm26",
    "limbsim motion --model arm26_cvt3_mj3.xml": "test_motion_command_example_writes_its_files",
    "limbsim map capability --step 0.04 --out out/maps": "test_readme_capability_map_and_report",
    "limbsim motion --model ../shared/reference/arm26/mujoco/arm26_cvt3_mj3.xml":
        "test_readme_motion_command_writes_its_plot",
    'write_motion_sto(ds, ".", "arm26")': "test_motion_outputs_example_writes_its_files",
    'reserves={"r_elbow_flex": 1.0}, reactions=True)':
        "test_motion_reactions_example_prints_what_the_page_says",
    "sagittal = force_polytope(": "test_capability_example_prints_what_the_page_says",
    "limbsim capability --angles 0 90 0": "test_capability_command_prints_what_the_page_says",
    "r = solution_reactions(arm, sol)": "test_joint_reactions_example_prints_what_the_page_says",
    "limbsim solve --reactions --angles 0 90 0 --load 30":
        "test_solve_reactions_table_prints_what_the_page_says",
    'maps.strength_map(0.3, model="myoarm"': "test_maps_of_another_model_example_runs",
    "hold = maps.endurance_map(19.6, 0.15, workers=1)": "test_map_kinds_example_runs",
}
# a text that occurs in exactly one example -> why no test here runs it
NOT_RUN = {
    "python3 -m venv .venv && .venv/bin/pip install -c constraints.txt -e . &&":
        "the Quick start: CI runs its test command verbatim (tests/test_ci.py), and its quoted "
        "output is checked against docs/reproduction.md (tests/test_reproduce.py)",
    'client = Client("tcp://scheduler:8786")':
        "needs a Dask scheduler at a real address; the same solve_batch on a LocalCluster: "
        "tests/test_executors.py",
    'with Client("tcp://scheduler:8786") as client':
        "needs a Dask scheduler at a real address; the same map on a LocalCluster: "
        "tests/test_maps.py",
}


def example(key: str) -> Example:
    matches = [e for e in EXAMPLES if key in e.code]
    assert len(matches) == 1, f"{len(matches)} examples contain {key!r}"
    return matches[0]


def _on_lock() -> bool:
    return not off_lock(VERSIONED_PACKAGES)


NUMBER = re.compile(r"(?<![A-Za-z_])(-?\d+(?:\.\d+)?(?:e[+-]?\d+)?)")


def _decimals_unit(text: str) -> float:
    """One unit of the last digit ``text`` shows (0 for an integer: those must be equal)."""
    mantissa, _, exponent = text.lower().partition("e")
    if "." not in mantissa:
        return 0.0 if not exponent else 10.0 ** int(exponent)
    return 10.0 ** (-len(mantissa.split(".")[1]) + (int(exponent) if exponent else 0))


def _same_number(printed: str, quoted: str) -> bool:
    a, b = float(printed), float(quoted)
    if a == b or (abs(a) < NEGLIGIBLE_NM and abs(b) < NEGLIGIBLE_NM):
        return True
    unit = max(_decimals_unit(printed), _decimals_unit(quoted))
    return abs(a - b) <= max(QUOTED_RTOL * max(abs(a), abs(b)), unit * (1.0 + 1e-9))


def assert_prints(printed: str, quoted: str) -> None:
    """``printed`` is what ``quoted`` shows: the same words, and numbers within
    :data:`QUOTED_RTOL` or one unit of the last digit shown (integers exactly), residuals below
    :data:`NEGLIGIBLE_NM` alike; a solver's iteration count exactly on the lock's versions only
    (it depends on them; elsewhere any count)."""
    on_lock = _on_lock()
    got, want = NUMBER.split(" ".join(printed.split())), NUMBER.split(" ".join(quoted.split()))
    assert len(got) == len(want), f"printed\n{printed}\nquoted\n{quoted}"
    for k, (g, w) in enumerate(zip(got, want)):
        if k % 2 == 0:
            assert g == w, f"printed {g!r} where the page quotes {w!r}"
        elif not on_lock and want[k + 1].lstrip().startswith("iterations"):
            continue
        else:
            assert _same_number(g, w), f"printed {g} where the page quotes {w} (…{want[k - 1]})"


def _run_bash(code: str, cwd: Path) -> str:
    """Run a shell example as a user would, with this interpreter's limbsim and python first on
    the PATH (``.venv/bin/`` in an example means them)."""
    bindir = Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c",
                           code.replace(".venv/bin/", f"{bindir}/")],
                          cwd=cwd, capture_output=True, text=True, env=env,
                          timeout=SUBPROCESS_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def _exec(code: str, where: Path, scope: dict | None = None) -> str:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, str(where), "exec"), {} if scope is None else scope)
    return printed.getvalue()


# -- the registry -----------------------------------------------------------------------------


def test_every_example_in_the_docs_is_run_by_a_test() -> None:
    keys = {**RUN_BY, **NOT_RUN}
    for e in EXAMPLES:
        if e.language != "python" and e.output is None:
            continue  # a shell example with nothing quoted: commands to copy
        claimed = [k for k in keys if k in e.code]
        assert len(claimed) == 1, (
            f"{e.page.relative_to(ROOT)}: this {e.language} example is claimed by {claimed}; "
            f"name a test that runs it in RUN_BY (or why none can in NOT_RUN):\n{e.code}")
    for key in keys:
        example(key)  # each key names exactly one example that still exists
    for name in RUN_BY.values():
        assert callable(globals().get(name)), f"RUN_BY names {name}, which is not a test here"


# -- the README -----------------------------------------------------------------------------


def _assert_prints_its_comments(code: str, lines: list[str]) -> None:
    """The README's Python calls print a status line, then a force, an activation and a moment arm
    that the last three comments quote to the digits shown."""
    printed = [float(lines[1].split()[0]), float(lines[2]), float(lines[3].split()[0])]
    quoted = re.findall(r"# (\d+\.(\d+))", code)[-3:]  # the last three comments' numbers
    assert len(quoted) == 3, quoted
    for value, (text, decimals) in zip(printed, quoted):
        assert value == pytest.approx(float(text), abs=0.5 * 10.0 ** -len(decimals)), text


def test_first_python_call_prints_the_numbers_in_its_comments() -> None:
    e = example('solver = limbsim.PostureSolver(model, objective="F02")        # built once')
    assert e.page == README
    lines = _exec(e.code, e.page).splitlines()
    assert lines[0].startswith("OPTIMAL")
    _assert_prints_its_comments(e.code, lines)


def test_first_python_call_on_myoarm_prints_the_numbers_in_its_comments() -> None:
    """The myoArm twin, run after the paper arm's call in the same session, as the README says."""
    _needs_myo()
    first = example('solver = limbsim.PostureSolver(model, objective="F02")        # built once')
    twin = example('arm = limbsim.load_model("myoarm", locked=["elv_angle_r"')
    assert twin.page == README and "in the same session" in README.read_text(encoding="utf-8")
    scope: dict = {}
    _exec(first.code, first.page, scope)
    lines = _exec(twin.code, twin.page, scope).splitlines()
    assert lines[0] == "OPTIMAL True"  # the comment's status, and MuJoCo holds the posture
    _assert_prints_its_comments(twin.code, lines)


def test_first_solve_prints_what_the_readme_says(tmp_path) -> None:
    e = example("limbsim solve --angles 0 90 0 --load 30")
    assert e.page == README and e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


def test_first_solve_on_myoarm_prints_what_the_readme_says(tmp_path) -> None:
    _needs_myo()
    e = example("limbsim solve --model myoarm --set elv_angle_r=90")
    assert e.page == README and e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


def test_the_readme_is_a_front_page() -> None:
    """What it is, the picture, the quick start, a first solve, a first Python call and a
    recorded motion (issue 22), where to go next; the rest is in docs/ (issue 20: the README was
    939 lines)."""
    text = README.read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, flags=re.M)
    assert headings[:7] == ["Quick start", "A first solve", "A first Python call",
                            "A recorded motion", "Ergonomics: how strong, how long, how hard on "
                            "the joints", "What it computes", "Where to go next"], headings
    assert len(text.splitlines()) <= 250
    assert "![" in text.split("## Quick start")[0]
    listed = set(re.findall(r"\]\((docs/[^)#]+\.md)\)", text.split("## Where to go next")[1]))
    pages = {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")}
    assert listed == pages, ("the README's 'Where to go next' should list every page in docs/",
                             pages ^ listed)


# -- docs/speed.md, docs/batches.md, docs/maps.md ------------------------------------------------


def test_speed_example_prints_what_it_says() -> None:
    e = example("PointLoadArray.downward(np.full(1000, 30.0)")
    assert _exec(e.code, e.page).split() == ["True", "(1000,", "23)"]


def test_batch_example_runs(tmp_path, monkeypatch) -> None:
    e = example('objectives=["F01", "F02"], out="sweep.csv")')
    monkeypatch.chdir(tmp_path)
    _exec(e.code, e.page)
    assert (tmp_path / "sweep.csv").is_file()


def test_maps_example_runs_as_a_script(tmp_path) -> None:
    """Pasted into a script and run, as the page says (issue 20: without the ``__main__``
    guard every spawned worker re-ran the map and the map failed)."""
    pytest.importorskip("xarray", reason="the maps extra: pip install -e \".[maps]\"")
    e = example("maps.strength_map(0.02)")
    assert 'if __name__ == "__main__":' in e.code
    script = tmp_path / "maps_example.py"
    script.write_text(e.code, encoding="utf-8")
    words = _run_bash(f"python {script.name}", tmp_path).split()
    assert (tmp_path / "maps" / "effort.nc").is_file()
    assert (tmp_path / "maps" / "strength.png").is_file()
    assert words[0] == "N" and int(words[1]) > 1000 and words[2:] == ["cells", "held"]


# -- docs/uncertainty.md ------------------------------------------------------------------------


def test_uncertainty_first_run_runs() -> None:
    e = example('q = np.radians([[0, 90, 0], [90, 90, 0]])')
    scope: dict = {}
    _exec(e.code, e.page, scope)
    assert scope["mc"].bands().strength_N.shape == (3, 2)
    assert scope["s"].d_strength[scope["s"].parameter("fmax_N[BIClong]")] > 0


def test_uncertainty_page_examples_run(tmp_path, monkeypatch) -> None:
    """The page's Monte Carlo example, then its sensitivity example in the same session."""
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    first = example("ParameterDistributions, monte_carlo, plot_settling")
    _exec(first.code, first.page, scope)
    assert scope["bands"].forces_N.shape == (3, 3, 23)
    assert (tmp_path / "settling.png").is_file()
    second = example('s.d_force("BIClong", "fmax_N[BIClong]")')
    _exec(second.code, second.page, scope)
    assert scope["s"].d_forces.shape == (23, scope["s"].d_objective.shape[0])


def test_uncertainty_other_models_example_runs() -> None:
    """The page's "Other models" example: Monte Carlo and sensitivities of myoElbow."""
    _needs_myo()
    e = example('elbow = limbsim.load_model("myoelbow")')
    scope: dict = {}
    _exec(e.code, e.page, scope)
    strength = scope["mc"].bands().strength_N
    assert strength.shape == (3, 2)
    assert all(a <= b <= c for a, b, c in strength.T.tolist())  # 5 <= 50 <= 95 %
    assert scope["s"].strength_N > 20.0 and scope["s"].strength_unique


# -- docs/any-model.md ---------------------------------------------------------------------------


def _needs_myo() -> None:
    pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install -e \".[myo]\"")


def test_myoarm_example_prints_what_the_page_says() -> None:
    _needs_myo()
    e = example('arm = limbsim.load_model("myoarm", sites=[head]')
    assert e.output is not None
    assert_prints(_exec(e.code, e.page), e.output)


def test_myoarm_command_line_prints_what_the_page_says(tmp_path) -> None:
    _needs_myo()
    if shutil.which("jq") is None:
        pytest.skip("the example pipes limbsim's JSON through jq, which is not installed "
                    "(apt-get install jq)")
    e = example("limbsim solve --model myoarm --set elbow_flexion_r=90")
    assert e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


def test_myoelbow_batch_prints_what_the_page_says(tmp_path) -> None:
    _needs_myo()
    e = example("limbsim batch --model myoelbow --input elbow.csv")
    assert e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


def test_myoelbow_strength_along_the_elbow_prints_what_the_page_says(tmp_path) -> None:
    _needs_myo()  # docs/maps.md: what to do where a map is refused for one coordinate
    e = example("limbsim batch --model myoelbow --input angles.csv")
    assert e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


# -- how quoted outputs are compared --------------------------------------------------------------


def test_quoted_numbers_agree_within_the_stated_tolerances() -> None:
    assert_prints("OPTIMAL 1.6e-15 378.2 N", "OPTIMAL 1.8e-15 378.2 N")  # round-off
    assert_prints('{"BRA_N":290.43850205955755}', '{"BRA_N":290.43858138691525}')  # 2.7e-7
    assert_prints("force -0.0004", "force -0.0003")  # the last digit shown
    with pytest.raises(AssertionError):
        assert_prints("378.4 N", "378.2 N")
    with pytest.raises(AssertionError):
        assert_prints("4 cases, 2 failed", "4 cases, 1 failed")
    with pytest.raises(AssertionError):
        assert_prints("balance 2.0e-08", "balance 1.0e-09")  # above the negligible balance
    with pytest.raises(AssertionError):
        assert_prints("OPTIMAL", "INFEASIBLE")
    if _on_lock():
        with pytest.raises(AssertionError):
            assert_prints("CLARABEL, 21 iterations", "CLARABEL, 19 iterations")
    else:
        assert_prints("CLARABEL, 21 iterations", "CLARABEL, 19 iterations")


# -- links -----------------------------------------------------------------------------------------


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading).strip().lower()
    text = "".join(c for c in text if c in " -" or unicodedata.category(c)[0] in "LN")
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    anchors, seen = set(), {}
    for heading in re.findall(r"^#{1,6} (.+?)\s*$", text, flags=re.M):
        slug = _slug(heading)
        anchors.add(slug if slug not in seen else f"{slug}-{seen[slug]}")
        seen[slug] = seen.get(slug, 0) + 1
    return anchors


def _links(page: Path) -> list[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    text = re.sub(r"`[^`\n]*`", "", text)  # code spans hold no links
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


def test_every_relative_link_points_to_a_file_or_heading_that_exists() -> None:
    broken = []
    for page in PAGES:
        for target in _links(page):
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and (file.suffix != ".md" or anchor not in _anchors(file)):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, "\n".join(broken)


def test_the_link_check_sees_a_broken_link_and_anchor(tmp_path) -> None:
    page = tmp_path / "page.md"
    page.write_text("# A title\n\n## Maps on a cluster\n\n[ok](#maps-on-a-cluster) "
                    "[bad](#maps) [gone](nothing.md) `[code](nothing.md)`\n", encoding="utf-8")
    assert _links(page) == ["#maps-on-a-cluster", "#maps", "nothing.md"]
    assert _anchors(page) == {"a-title", "maps-on-a-cluster"}
    assert _slug("Anatomy data: source, citation and terms") == (
        "anatomy-data-source-citation-and-terms")
    assert math.isfinite(float(NUMBER.split("a 1.5e-3 b")[1]))


ARM26 = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "arm26"


def test_motion_example_runs_on_arm26(tmp_path, monkeypatch) -> None:
    if not ARM26.is_dir():
        pytest.skip(f"OpenSim's Arm26 example is not at {ARM26} (the shared reference folder)")
    shutil.copytree(ARM26 / "mujoco", tmp_path, dirs_exist_ok=True)
    shutil.copy(ARM26 / "opensim" / "arm26_InverseKinematics.mot", tmp_path)
    monkeypatch.chdir(tmp_path)
    e = example('motion = read_motion("arm26_InverseKinematics.mot", model)')
    _exec(e.code, e.page)
    from limbsim.motion import read_sto

    table = read_sto(tmp_path / "arm26_InverseDynamics.sto")
    assert table.data.shape == (121, 3)  # time, shoulder and elbow moments
    assert table.labels[1:] == ("r_shoulder_elev_moment", "r_elbow_flex_moment")


def _arm26_files(tmp_path: Path) -> None:
    if not ARM26.is_dir():
        pytest.skip(f"OpenSim's Arm26 example is not at {ARM26} (the shared reference folder)")
    shutil.copytree(ARM26 / "mujoco", tmp_path, dirs_exist_ok=True)
    shutil.copy(ARM26 / "opensim" / "arm26_InverseKinematics.mot", tmp_path)


def test_motion_command_example_writes_its_files(tmp_path, monkeypatch) -> None:
    """The page's ``limbsim motion`` command, parsed and run in this process by its module
    (limbsim.cli.motion: its parser and run(), whichever way limbsim.cli registers it)."""
    import argparse
    import shlex

    from limbsim.cli import motion as cli_motion

    _arm26_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    words = shlex.split(example("limbsim motion --model arm26_cvt3_mj3.xml").code.replace(
        "\\\n", " "))
    assert words[:2] == ["limbsim", "motion"]
    parser = argparse.ArgumentParser(prog="limbsim")
    cli_motion.add_parser(parser.add_subparsers())
    assert cli_motion.run(parser.parse_args(words[1:])) == 0
    from limbsim.motion.motion_outputs import read_motion_netcdf

    ds = read_motion_netcdf(tmp_path / "results" / "arm26_InverseKinematics.nc")
    assert ds["activation"].dims == ("time", "muscle") and ds.sizes["time"] == 121
    for name in ("arm26_InverseKinematics_activation.sto", "arm26_InverseKinematics_force.sto",
                 "arm26_InverseKinematics.png"):
        assert (tmp_path / "results" / name).is_file()


def test_readme_motion_command_writes_its_plot(tmp_path, monkeypatch) -> None:
    """The README's ``limbsim motion`` command, through ``limbsim.cli.main`` as the installed
    ``limbsim`` runs it, from a folder where ``../shared`` is the shared reference folder."""
    import shlex

    from limbsim.cli import main
    from limbsim.motion.motion_outputs import read_motion_netcdf

    if not ARM26.is_dir():
        pytest.skip(f"OpenSim's Arm26 example is not at {ARM26} (the shared reference folder)")
    e = example("limbsim motion --model ../shared/reference/arm26/mujoco/arm26_cvt3_mj3.xml")
    assert e.page == ROOT / "README.md"
    (tmp_path / "shared").symlink_to(ARM26.parents[1], target_is_directory=True)
    work = tmp_path / "repo"
    work.mkdir()
    monkeypatch.chdir(work)
    words = shlex.split(e.code.replace("\\\n", " "))
    assert words[:2] == [".venv/bin/limbsim", "motion"]
    assert main(words[1:]) == 0
    out = work / "out" / "motion"
    ds = read_motion_netcdf(out / "motion_arm26.nc")
    assert ds["activation"].dims == ("time", "muscle") and ds.sizes["time"] == 121
    for name in ("motion_arm26_activation.sto", "motion_arm26_force.sto", "motion_arm26.png"):
        assert (out / name).is_file()
    assert (ROOT / "renders" / "motion_arm26.png").is_file()


def _run_readme_map_and_report(key: str, tmp_path: Path, monkeypatch) -> str:
    """Run a README map-and-report example through limbsim.cli.main as the installed limbsim runs
    it (in this process: workers=1 would change nothing but the speed); its --out folder."""
    import shlex

    from limbsim.cli import main

    e = example(key)
    assert e.page == README
    monkeypatch.chdir(tmp_path)
    out = None
    for line in e.code.strip().splitlines():
        words = shlex.split(line)
        assert words[0] == ".venv/bin/limbsim"
        if words[1] == "map":
            out = words[words.index("--out") + 1]
        assert main(words[1:] + (["--workers", "1"] if words[1] == "map" else [])) == 0
    assert out is not None
    page = (tmp_path / out / "capability.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "limbsim-data" in page
    assert (tmp_path / out / "capability.png").is_file()
    return out


def test_readme_capability_map_and_report(tmp_path, monkeypatch) -> None:
    """The README's two ergonomics commands."""
    from limbsim.studies.maps.study import read_map

    out = _run_readme_map_and_report("limbsim map capability --step 0.04 --out out/maps",
                                     tmp_path, monkeypatch)
    ds = read_map(tmp_path / out / "capability.nc")
    assert ds.attrs["title"] == "limbsim capability map"
    assert (ROOT / "renders" / "map_capability_paper.png").is_file()


def test_readme_capability_map_and_report_on_myoarm(tmp_path, monkeypatch) -> None:
    """Their myoArm twin: the grid and the held cells the README quotes."""
    _needs_myo()
    from limbsim.studies.maps.study import CellStatus, read_map

    out = _run_readme_map_and_report("limbsim map capability --model myoarm", tmp_path,
                                     monkeypatch)
    ds = read_map(tmp_path / out / "capability.nc")
    assert ds.attrs["title"] == "limbsim capability map" and ds.attrs["model"] == "myoarm"
    text = " ".join(README.read_text(encoding="utf-8").split())
    quoted = re.search(r"myoArm's map \(the `myo` extra;[^)]*\) on ([\d.]+) m cells, (\d+) x (\d+), "
                       r"(\d+) held", text)
    assert quoted is not None, "the README quotes the myoArm map's cells, grid and held cells"
    step, nx, nz, held = float(quoted[1]), int(quoted[2]), int(quoted[3]), int(quoted[4])
    assert f"--step {quoted[1]}" in example("limbsim map capability --model myoarm").code
    assert ds.attrs["step_m"] == pytest.approx(step)
    assert (ds.sizes["x"], ds.sizes["z"]) == (nx, nz)
    assert int((ds.status == CellStatus.OK).sum()) == held
    assert "seven arm coordinates balanced" in text
    assert len(ds.attrs["balanced_joints"].split()) == 7


def test_motion_outputs_example_writes_its_files(tmp_path, monkeypatch) -> None:
    _arm26_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    e = example('write_motion_sto(ds, ".", "arm26")')
    _exec(e.code, e.page)
    from limbsim.motion import read_sto

    assert read_sto(tmp_path / "arm26_activation.sto").labels[1:] == (
        "TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")
    assert (tmp_path / "arm26.nc").is_file() and (tmp_path / "arm26.png").is_file()


def test_motion_reactions_example_prints_what_the_page_says(tmp_path, monkeypatch) -> None:
    _arm26_files(tmp_path)
    monkeypatch.chdir(tmp_path)
    e = example('reserves={"r_elbow_flex": 1.0}, reactions=True)')
    assert e.page == ROOT / "docs" / "motion.md" and e.output is not None
    assert_prints(_exec(e.code, e.page), e.output)


def test_capability_example_prints_what_the_page_says() -> None:
    e = example("sagittal = force_polytope(")
    assert e.page == ROOT / "docs" / "capability.md" and e.output is not None
    assert_prints(_exec(e.code, e.page), e.output)


def test_capability_command_prints_what_the_page_says(tmp_path) -> None:
    e = example("limbsim capability --angles 0 90 0")
    assert e.page == ROOT / "docs" / "capability.md" and e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


def test_joint_reactions_example_prints_what_the_page_says() -> None:
    _needs_myo()
    e = example("r = solution_reactions(arm, sol)")
    assert e.page == ROOT / "docs" / "joint_reactions.md" and e.output is not None
    assert_prints(_exec(e.code, e.page), e.output)


def test_solve_reactions_table_prints_what_the_page_says(tmp_path) -> None:
    e = example("limbsim solve --reactions --angles 0 90 0 --load 30")
    assert e.page == ROOT / "docs" / "joint_reactions.md" and e.output is not None
    assert_prints(_run_bash(e.code, tmp_path), e.output)


# -- docs/maps.md: other models and the other kinds ----------------------------------------------


def test_maps_of_another_model_example_runs() -> None:
    pytest.importorskip("xarray", reason="the maps extra: pip install -e \".[maps]\"")
    e = example('maps.strength_map(0.3, model="myoarm"')
    words = _exec(e.code, e.page).split()
    assert words[:3] == ["elv_angle_r", "shoulder_elv_r", "elbow_flexion_r"]
    assert int(words[6]) > 0 and words[7:] == ["cells", "held", "of", "9"]


def test_map_kinds_example_runs() -> None:
    pytest.importorskip("xarray", reason="the maps extra: pip install -e \".[maps]\"")
    e = example("hold = maps.endurance_map(19.6, 0.15, workers=1)")
    assert _exec(e.code, e.page).split() == ["limbsim", "endurance", "map", "limbsim",
                                            "capability", "map", "N"]
