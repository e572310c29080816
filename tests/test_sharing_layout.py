"""The layout of force sharing (issue 21, items 3 and 7): one package, one entry point, one result
type, one module per method, none of them large, and the old import paths still working."""

from __future__ import annotations

import importlib
from pathlib import Path

import limbsim.statics.batched as fast
import limbsim.sharing as sharing

SHARING_DIR = Path(sharing.__file__).resolve().parent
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
    for name in ("LINE_SEARCH_MAX_TRIALS", "NEWTON_MAX_ITERATIONS", "EQUILIBRIUM_RTOL"):
        assert getattr(fast, name) is getattr(dual_newton_kernels, name)
    # the dual Newton method registers itself when limbsim.sharing is imported
    assert sharing.dual_newton_method().build is dual_newton.FastSharing
