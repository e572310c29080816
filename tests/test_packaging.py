"""What a release holds: pyproject.toml lists every package of the tree, and the wheel built from
it carries every module, the paper arm's data and the MJCF files (an editable install hides a
package missing from the list; a wheel does not)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path



ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "limbsim"


def _tree_packages() -> set[str]:
    """Every directory of limbsim/ with an __init__.py, dotted, and the MJCF package."""
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in PACKAGE.rglob("__init__.py")}
    return found | {"limbsim.mjcf"}


def test_pyproject_lists_every_package_of_the_tree() -> None:
    listed = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))[
        "tool"]["setuptools"]["packages"]
    assert len(listed) == len(set(listed)), "pyproject.toml lists a package twice"
    missing = sorted(_tree_packages() - set(listed))
    extra = sorted(set(listed) - _tree_packages())
    assert not missing, f"pyproject.toml [tool.setuptools] packages misses {missing}: add them"
    assert not extra, f"pyproject.toml lists packages that do not exist: {extra}"


def test_the_wheel_carries_every_module_and_data_file(tmp_path: Path) -> None:
    """Builds the wheel as a release would (pip, build isolation: setuptools from the index), from
    a copy of the tree (setuptools writes build/ beside the sources)."""
    source = tmp_path / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".venv", "out", "build", "renders", "__pycache__", "*.egg-info", ".*_cache"))
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                          str(tmp_path), str(source)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    (wheel,) = tmp_path.glob("limbsim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {p.relative_to(ROOT).as_posix() for p in PACKAGE.rglob("*.py")
               if "__pycache__" not in p.parts}
    assert modules - names == set(), f"the wheel misses {sorted(modules - names)[:10]}"
    data = {p.relative_to(ROOT).as_posix() for p in (PACKAGE / "models" / "paper_arm" / "data").glob("*.csv")}
    assert data and data <= names
    mjcf = {f"limbsim/mjcf/{p.name}" for p in (ROOT / "mjcf").glob("*.xml")}
    assert mjcf and mjcf <= names
