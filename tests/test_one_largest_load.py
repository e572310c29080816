"""One entry for the holdable loads of N postures (limbsim.sharing.largest_load.largest_loads): the solve
(one posture and a batch), the maps, the Monte Carlo (the paper's arm and any model), the
sensitivities and the task all go through it, by the import graph and by calling it."""

from __future__ import annotations

import ast
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import limbsim
import limbsim.sharing.largest_load

PACKAGE = Path(__file__).resolve().parents[1] / "limbsim"
# module -> what asks it for the holdable loads
USERS = {"solve": "the solve", "maps": "the paper arm's strength map",
         "map_cells": "any model's strength map", "uncertainty": "the paper arm's Monte Carlo",
         "uncertainty_models": "any model's Monte Carlo", "sensitivity": "the paper arm's "
         "sensitivities", "sensitivity_models": "any model's sensitivities", "task": "the task"}
# label -> its module under limbsim/
PATHS = {"solve": "solve/exact_largest_load", "maps": "studies/maps/study",
         "map_cells": "studies/maps/cells", "uncertainty": "studies/uncertainty/study",
         "uncertainty_models": "studies/uncertainty/models", "sensitivity": "studies/sensitivity",
         "sensitivity_models": "studies/sensitivity_models", "task": "studies/task"}
# the per-posture LP engine is called by the entry itself and by the force-sharing layer's own
# certificate of a failed solve (limbsim.sharing sits below the entry, which reads its tolerance)
ENGINE_CALLERS = {"sharing/largest_load", "sharing/holdable", "sharing/formulation", "sharing/__init__"}


def _imported_names(path: Path) -> set[tuple[str, str]]:
    """(module, name) of every ``from module import name`` anywhere in the file."""
    return {(node.module or "", a.name) for node in ast.walk(ast.parse(path.read_text("utf-8")))
            if isinstance(node, ast.ImportFrom) for a in node.names}


def test_every_study_imports_the_one_entry_and_none_the_lp_engine() -> None:
    for module in USERS:
        names = _imported_names(PACKAGE / f"{PATHS[module]}.py")
        assert ("limbsim.sharing.largest_load", "largest_loads") in names, (
            f"limbsim/{PATHS[module]}.py ({USERS[module]}) does not import largest_loads")
    callers = set()
    for path in PACKAGE.rglob("*.py"):
        names = _imported_names(path)
        if any(m == "limbsim.sharing.load_interval" and n == "load_interval" for m, n in names):
            callers.add(path.relative_to(PACKAGE).with_suffix("").as_posix())
        private = sorted(f"{m}.{n}" for m, n in names
                         if m.startswith("limbsim.") and n.startswith("_") and n != "__version__"
                         and m == "limbsim.sharing.largest_load")
        assert not private, f"{path.name} imports private names of the largest load: {private}"
    assert callers == ENGINE_CALLERS, (
        f"modules that call the load-interval LP directly: {sorted(callers)}; expected only "
        f"{sorted(ENGINE_CALLERS)} (the others ask limbsim.sharing.largest_load.largest_loads)")


@pytest.fixture
def calls(monkeypatch):
    """Every call of the entry, by the module that made it (each study's bound name patched)."""
    made: list[tuple[str, int]] = []
    real = limbsim.sharing.largest_load.largest_loads
    for module in USERS:
        mod = __import__("limbsim." + PATHS[module].replace("/", "."), fromlist=["largest_loads"])

        def counted(*args, _module=module, **kwargs):
            made.append((_module, int(np.shape(args[0])[0])))
            return real(*args, **kwargs)

        monkeypatch.setattr(mod, "largest_loads", counted)
    return made


def test_the_solve_one_posture_and_a_batch_go_through_it(calls) -> None:
    model = limbsim.load_model()
    q = np.radians([30.0, 80.0, 0.0])
    for backend in ("reference", "fast"):
        solver = limbsim.PostureSolver(model, backend=backend)
        calls.clear()
        one = solver.solve(q, [limbsim.downward_load(1e5)])  # no arm holds 100 kN
        assert not one.success and one.max_load_N is not None
        assert calls == [("solve", 1)], backend
        calls.clear()
        many = solver.solve(np.array([q, q, q]), [limbsim.PointLoadArray.downward(
            np.array([10.0, 1e5, 1e5]), "hand_end")])
        assert list(many.success) == [True, False, False]
        # the fast path: the two failed rows in one call; the reference: a loop of solve
        assert calls == ([("solve", 2)] if backend == "fast" else [("solve", 1)] * 2), backend
        np.testing.assert_allclose(many.max_load_N[1:], one.max_load_N, rtol=1e-9)


def test_the_paper_arm_studies_go_through_it(calls) -> None:
    from limbsim.studies.maps.study import strength_map
    from limbsim.studies.sensitivity import sensitivities
    from limbsim.studies.uncertainty.study import ParameterDistributions, monte_carlo

    model = limbsim.load_model()
    with ThreadPoolExecutor(max_workers=1) as ex:  # threads: the patched name is seen
        strength_map(0.2, executor=ex, x_m=(0.0, 0.4), z_m=(-0.2, 0.2))
    assert "maps" in {m for m, _ in calls}
    calls.clear()
    fixed = ParameterDistributions(fmax_scale=None, optimal_fibre_length_scale=None,
                                   moment_arm_scale=None, segment_mass_scale=None,
                                   com_offset=None, load_offset_m=None)
    monte_carlo(model, np.radians([[30.0, 80.0, 0.0]]), 20.0, samples=2, distributions=fixed,
                executor=None)
    assert {m for m, _ in calls} == {"uncertainty"}
    calls.clear()
    sensitivities(model, np.radians([10.0, 80.0, 10.0]), 20.0)
    assert {m for m, _ in calls} == {"sensitivity"}


def test_any_model_studies_and_the_task_go_through_it(calls) -> None:
    pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install -e \".[myo]\"")
    from limbsim.studies.maps.study import strength_map
    from limbsim.studies.sensitivity import sensitivities
    from limbsim.studies.task import Hold, run_task
    from limbsim.studies.uncertainty.study import monte_carlo
    from limbsim.studies.uncertainty.models import ModelDistributions

    elbow = limbsim.load_model("myoelbow")
    fixed = ModelDistributions(fmax_scale=None, optimal_length_scale=None, mass_scale=None,
                               site_offset_m=None)
    monte_carlo(elbow, np.array([[1.0]]), 15.0, samples=2, distributions=fixed)
    assert {m for m, _ in calls} == {"uncertainty_models"}
    calls.clear()
    sensitivities(elbow, np.array([1.0]), 15.0)
    assert {m for m, _ in calls} == {"sensitivity_models"}
    calls.clear()
    site = elbow.default_load_site
    run_task(elbow, [Hold({"r_elbow_flex": 1.0}, 15.0, (0.0, 0.0, -1.0), site, 10.0)])
    assert ("task", len(limbsim.PostureSolver(elbow).balanced)) in calls
    calls.clear()
    with ThreadPoolExecutor(max_workers=1) as ex:  # a coarse grid around MyoArm's shoulder
        arm = strength_map(0.3, model="myoarm", x_m=(-0.3, 0.9), z_m=(1.0, 1.6), executor=ex)
    assert np.isfinite(arm.strength_N.values).any()
    assert "map_cells" in {m for m, _ in calls}
