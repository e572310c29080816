"""CI runs the README's test command verbatim, and that command installs the myo extra."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _readme_test_command() -> str:
    commands = [line for line in (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
                if line.startswith("python3 -m venv .venv") and "pytest" in line]
    assert len(commands) == 1, commands
    return commands[0]


def test_ci_runs_exactly_the_readme_test_command():
    command = _readme_test_command()
    lines = [line for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
             if line.strip() and not line.lstrip().startswith("#")]
    assert command in lines, f".ci/run does not run the README's test command {command!r}"


def test_the_test_command_installs_the_myo_extra():
    extras = re.search(r'pip install -e "\.\[([^\]]*)\]"', _readme_test_command())
    assert extras is not None and {"test", "myo"} <= set(extras.group(1).split(","))
