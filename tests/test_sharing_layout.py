"""The layout of force sharing (issue 21, items 3 and 7): one package, one entry point, one result
type, one module per method, none of them large, the old import paths still working, and the
dual Newton method's constants defined in one module."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import limbsim.statics.batched as fast
import limbsim.sharing as sharing

SHARING_DIR = Path(sharing.__file__).resolve().parent
PACKAGE_DIR = SHARING_DIR.parent
NEWTON_CONSTANTS = ("LINE_SEARCH_MAX_TRIALS", "NEWTON_MAX_ITERATIONS", "EQUILIBRIUM_RTOL")
MAX_LINES = 800  # the "no module over about 800 lines"


def test_force_sharing_is_a_package_with_a_module_per_method() -> None:
    assert Path(sharing.__file__).name == "__init__.py"
    methods = {"problem": "ForceSharingProblem", "dual_newton": "FastSharing",
               "slsqp_method": "solve_slsqp"}
    for module, name in methods.items():
        owner = importlib.import_module(f"limbsim.sharing.{module}")
        assert getattr(owner, name).__module__ == owner.__name__
    # one entry point and one result type, re-exported by the package
    assert sharing.ForceSharingProblem.__module__ == "limbsim.sharing.problem"
    assert sharing.SharingResult.__module__ == "limbsim.sharing.result"


def test_no_module_of_force_sharing_or_the_batched_statics_is_large() -> None:
    paths = [*sorted(SHARING_DIR.glob("*.py")), Path(fast.__file__)]
    long = {p.name: n for p in paths
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_the_old_import_paths_still_give_the_same_objects() -> None:
    from limbsim.sharing import dual_newton, dual_newton_kernels
    for name in ("FastSharing", "FAST_OBJECTIVES", "SOLVER_NAME", "DEFAULT_CHUNK",
                 "FAST_EQUALS_REFERENCE"):
        assert getattr(fast, name) is getattr(dual_newton, name)
    for name in ("NEWTON_MAX_ITERATIONS", "EQUILIBRIUM_RTOL"):  # batched's documented re-exports
        assert getattr(fast, name) is getattr(dual_newton_kernels, name)
    # the dual Newton method registers itself when limbsim.sharing is imported
    assert sharing.dual_newton_method().build is dual_newton.FastSharing


def _top_level_names(path: Path) -> set[str]:
    """The names a module assigns at its top level (its own constants, not imported ones)."""
    names = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AnnAssign) else [])
        names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return names


def test_the_dual_newton_constants_have_one_home() -> None:
    """Each Newton constant is assigned in dual_newton_kernels only (a copy elsewhere would not
    follow a change of it, nor a test's monkeypatch of it), and the line search's trial limit,
    which only the kernels read, is not re-exported."""
    from limbsim.sharing import dual_newton, dual_newton_kernels
    paths = [p for folder in ("sharing", "statics", "solve")
             for p in sorted((PACKAGE_DIR / folder).glob("*.py"))]
    homes = {name: sorted(p.relative_to(PACKAGE_DIR).as_posix() for p in paths
                          if name in _top_level_names(p)) for name in NEWTON_CONSTANTS}
    assert homes == {name: ["sharing/dual_newton_kernels.py"] for name in NEWTON_CONSTANTS}, homes
    assert "LINE_SEARCH_MAX_TRIALS" in dual_newton_kernels.__all__
    for module in (fast, dual_newton, sharing):
        assert not hasattr(module, "LINE_SEARCH_MAX_TRIALS"), module.__name__
