"""The core runs on every shipped MJCF of the paper arm's options (issue 12).

The forearm-neutral and moving-shoulder-girdle files add bodies, hinges and couplings; the
statics-only model (limbsim.statics.statics_model) must still reduce them and check itself equal to the
full model, and the batched backend must still equal the reference one.
"""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.statics.statics_model import statics_model

OPTIONS = [{}, {"forearm": "neutral"}, {"shoulder_girdle": True},
           {"forearm": "neutral", "shoulder_girdle": True}]
SAME_FORCES_ATOL_N = 1e-6  # the fast backend's promise (README, Speed)


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: "-".join(f"{k}={v}" for k, v in o.items()) or "default")
def test_statics_model_reduces_every_option(options) -> None:
    sm = statics_model(limbsim.load_model(**options))
    assert sm.reduced, sm.note
    assert sm.note == ""


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: "-".join(f"{k}={v}" for k, v in o.items()) or "default")
def test_fast_backend_equals_the_reference_on_every_option(options) -> None:
    model = limbsim.load_model(**options)
    q = np.column_stack([np.linspace(0.0, 1.0, 5), np.linspace(0.4, 2.2, 5),
                         np.linspace(-0.5, 0.5, 5)])
    loads = [limbsim.PointLoadArray.downward(np.full(5, 20.0), "hand_end")]
    fast = limbsim.PostureSolver(model, objective="F02", backend="fast").solve(q, loads)
    reference = limbsim.PostureSolver(model, objective="F02")
    solved = 0
    for i in range(5):
        sol = reference.solve(q[i], [limbsim.downward_load(20.0)])
        assert bool(fast.success[i]) == sol.success
        if sol.success:
            solved += 1
            np.testing.assert_allclose(fast.forces_N[i], sol.forces_N, rtol=0,
                                       atol=SAME_FORCES_ATOL_N)
    assert solved >= 3


def test_batch_takes_the_options_and_records_them(tmp_path) -> None:
    import json

    from limbsim.studies.batch.study import solve_batch

    q = np.array([[0.0, np.pi / 2, 0.0], [0.2, 1.0, 0.1]])
    out = tmp_path / "r.csv"
    result = solve_batch(q, forearm="neutral", shoulder_girdle=True, out=out)
    assert result.n_failed == 0
    settings = json.loads((tmp_path / "r.csv.settings.json").read_text())["settings"]
    assert settings["forearm"] == "neutral" and settings["shoulder_girdle"] == "True"
    # the same solve as the model loaded with the options
    model = limbsim.load_model(forearm="neutral", shoulder_girdle=True)
    sol = limbsim.PostureSolver(model, objective="F02").solve(q[0], [limbsim.downward_load(30.0)])
    assert np.asarray(result.forces("F02"))[0] == pytest.approx(sol.forces_N, abs=1e-9)
    with pytest.raises(ValueError, match="shoulder_girdle must be True or False"):
        solve_batch(q, shoulder_girdle="yes")
