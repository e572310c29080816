"""The README's Python examples run and print what the README says."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_the_api_example() -> None:
    assert any("PostureSolver" in b for b in _python_blocks())


def test_api_example_runs_and_prints_the_numbers_in_its_comments() -> None:
    block = next(b for b in _python_blocks() if "PostureSolver" in b)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("OPTIMAL")
    # the comments quote the biceps force, activation and moment arm to the digits shown
    printed = [float(lines[1].split()[0]), float(lines[2]), float(lines[3].split()[0])]
    quoted = re.findall(r"# (\d+\.(\d+))", block)[-3:]  # the last three comments' numbers
    assert len(quoted) == 3, quoted
    for value, (text, decimals) in zip(printed, quoted):
        assert value == pytest.approx(float(text), abs=0.5 * 10.0 ** -len(decimals)), text


def test_batch_example_runs(tmp_path, monkeypatch) -> None:
    block = next(b for b in _python_blocks() if "solve_batch" in b)
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "README.md", "exec"), {})
    assert (tmp_path / "sweep.csv").is_file()


def test_speed_example_runs_and_prints_what_it_says() -> None:
    block = next(b for b in _python_blocks() if "PointLoadArray" in b)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, "README.md", "exec"), {})
    assert out.getvalue().split() == ["True", "(1000,", "23)"]
