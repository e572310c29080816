"""docs/report.md: its task file is the one its doctest reads, its doctest runs, its quoted error
is the real one, its JSON example reads, and its command-line block runs."""

from __future__ import annotations

import doctest
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import limbsim
from limbsim.studies.task import _STEP_COLUMNS, TaskFileError, read_task

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "report.md"
TEXT = PAGE.read_text(encoding="utf-8")
BLOCKS = re.compile(r"^```(\w*)\n(.*?)^```[ \t]*$", re.S | re.M)
SUBPROCESS_TIMEOUT_S = 600  # a map and two tasks on a shared two-core machine


def _blocks(language: str) -> list[str]:
    return [code for lang, code in BLOCKS.findall(TEXT) if lang == language]


@pytest.fixture()
def in_folder_with_the_task(tmp_path, monkeypatch):
    (csv,) = _blocks("csv")
    (tmp_path / "task.csv").write_text(csv, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_page_doctest_runs(in_folder_with_the_task):
    (block,) = _blocks("pycon")
    parser, runner = doctest.DocTestParser(), doctest.DocTestRunner(
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(parser.get_doctest(block, {}, "docs/report.md", str(PAGE), 0))
    result = runner.summarize(verbose=False)
    assert result.attempted >= 6 and result.failed == 0


def test_the_quoted_error_is_the_real_one(tmp_path):
    quoted = re.search(r"e\.g\. `(task\.csv: row 2 .*?)`", TEXT, re.S).group(1)
    path = tmp_path / "task.csv"
    path.write_text("duration_s,elbow_deg\n10,90\n-5,90\n", encoding="utf-8")
    with pytest.raises(TaskFileError) as error:
        read_task(path, limbsim.load_model())
    assert str(error.value) == " ".join(quoted.split())


def test_the_json_example_reads(tmp_path):
    example = re.search(r"e\.g\. `(\[\{.*?\}\])`", TEXT, re.S).group(1)
    path = tmp_path / "task.json"
    path.write_text(" ".join(example.split()), encoding="utf-8")
    hold, rest = read_task(path, limbsim.load_model()).steps
    assert hold.load_N == 80.0 and rest.duration_s == 30.0


def test_the_page_names_every_column():
    for column in _STEP_COLUMNS:
        assert f"`{column}`" in TEXT, column


def test_the_command_line_block_runs(in_folder_with_the_task):
    (block,) = [b for b in _blocks("bash") if "limbsim task --holds task.csv" in b]
    bindir = Path(sys.executable).parent
    env = dict(os.environ, PATH=f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}")
    registered = subprocess.run(["limbsim", "report", "--help"], capture_output=True, env=env,
                                timeout=SUBPROCESS_TIMEOUT_S)
    assert registered.returncode == 0, registered.stderr  # limbsim.cli registers report
    proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", block], capture_output=True,
                          text=True, env=env, cwd=in_folder_with_the_task,
                          timeout=SUBPROCESS_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr
    folder = in_folder_with_the_task
    assert json.loads((folder / "task.json").read_text())["joints"] == ["elbow", "wrist"]
    for page in (folder / "task.html", folder / "maps" / "strength.html"):
        assert page.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
