"""PostureSolver: the composition of statics, force sharing and the Hill model."""

from __future__ import annotations

import math

import numpy as np
import pytest

import limbsim
from limbsim.statics.mechanics import downward_load
from limbsim.statics.engine import compute_statics
from limbsim.models.paper_arm.model import load_model, muscle_groups
from limbsim.solve.posture_solver import PostureSolver

ELBOW_90 = np.array([0.0, math.pi / 2, 0.0])
EQUILIBRIUM_TOL_NM = 1e-8  # the sharing module's own acceptance bound
FORCE_TOL_N = 1e-9  # sums of the same floats


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def solver(model):
    return PostureSolver(model, objective="F02")


def test_forces_balance_the_required_torque_of_the_statics(model, solver) -> None:
    sol = solver.solve(ELBOW_90, [downward_load(30.0)])
    st = compute_statics(model, ELBOW_90, [downward_load(30.0)])
    rows = [model.joint_names.index(j) for j in sol.balanced_joints]
    residual = st.moment_arms_m[rows] @ sol.forces_N - st.required_torque_Nm[rows]
    assert sol.success and np.max(np.abs(residual)) < EQUILIBRIUM_TOL_NM
    assert sol.balanced_joints == ("elbow", "wrist")


def test_activation_is_equation_13_at_the_posture_lengths(model, solver) -> None:
    sol = solver.solve(ELBOW_90, [downward_load(30.0)])
    mus = model.muscle_parameters
    fibre = sol.statics.mtu_length_m - mus.tendon_slack_length_m
    strain = fibre / mus.optimal_fibre_length_m - 1.0
    f_ce = mus.fmax_N * np.exp(-(strain / 0.4) ** 2)
    f_pe = np.where(strain > 0, mus.fmax_N / (math.exp(5.0) - 1.0)
                    * (np.exp(5.0 / 0.6 * strain) - 1.0), 0.0)
    np.testing.assert_allclose(sol.activations, (sol.forces_N - f_pe) / f_ce, rtol=1e-12)


def test_forces_by_muscle_sums_the_strings_of_each_muscle(model, solver) -> None:
    sol = solver.solve(ELBOW_90, [downward_load(30.0)])
    by_muscle = sol.forces_by_muscle()
    f = sol.forces_by_name()
    assert by_muscle["biceps brachii"] == pytest.approx(f["BIClong"] + f["BICshort"],
                                                        abs=FORCE_TOL_N)
    assert by_muscle["triceps brachii"] == pytest.approx(
        f["TRIlong"] + f["TRIlat"] + f["TRImed"], abs=FORCE_TOL_N)
    groups = muscle_groups(model.muscle_names)
    assert len(groups) == 14  # the paper's 15 rows list triceps brachii twice
    assert sorted(s for g in groups.values() for s in g) == sorted(model.muscle_names)
    with pytest.raises(ValueError, match="Unknown muscle 'XYZ'"):
        muscle_groups(["XYZ"])


def test_a_single_balanced_joint_is_a_list_of_one(model) -> None:
    sol = PostureSolver(model, balanced=["elbow"]).solve(ELBOW_90, [downward_load(30.0)])
    assert sol.balanced_joints == ("elbow",) and sol.success
    with pytest.raises(ValueError, match=r"not the string 'elbow'.*balanced=\['elbow'\]"):
        PostureSolver(model, balanced="elbow")  # refused as every entry point refuses it


def test_unknown_balanced_joint_lists_the_joints(model) -> None:
    with pytest.raises(ValueError, match="Unknown joint 'knee'.*shoulder, elbow, wrist"):
        PostureSolver(model, balanced=("knee",))


def test_an_unholdable_load_is_a_result_with_the_largest_holdable_load(model, solver) -> None:
    sol = solver.solve(ELBOW_90, [downward_load(3000.0)])
    assert not sol.success and sol.status is limbsim.Status.INFEASIBLE
    assert "elbow" in sol.message and sol.max_load_N is not None
    assert np.all(np.isnan(sol.activations))
    assert solver.solve(ELBOW_90, [downward_load(0.999 * sol.max_load_N)]).success
    assert not solver.solve(ELBOW_90, [downward_load(1.001 * sol.max_load_N)]).success


def test_slack_muscles_are_flagged_not_hidden() -> None:
    paper = load_model("paper")
    sol = PostureSolver(paper, objective="F02").solve([0.0, 0.0, 0.0])
    for name in sol.slack_muscles:
        k = paper.muscle_index(name)
        assert sol.hill.active_force_N[k] == 0.0 and math.isnan(sol.activations[k])
        assert sol.statics.mtu_length_m[k] <= paper.muscle_parameters.tendon_slack_length_m[k]
    assert "ANC" in sol.slack_muscles  # the paper routing's anconeus is shorter than its tendon
    # the activation objective holds them at their (zero) passive force, activation undefined
    held = PostureSolver(paper, objective="sum_activation_power").solve([0.0, 0.0, 0.0])
    assert held.success, held.message
    for name in held.slack_muscles:
        k = paper.muscle_index(name)
        assert held.forces_N[k] == 0.0 and math.isnan(held.activations[k])


def test_fast_backend_holds_a_model_with_springs(tmp_path):
    """FastStatics refuses forces at rest other than gravity; the fast backend's solve and
    solve then take StaticsSolver's statics and equal the reference backend."""
    import re

    text = limbsim.load_model().path.read_text()
    stiff, count = re.subn(r'(<joint name="elbow"[^>]*?)/>', r'\1 stiffness="0.3"/>', text)
    assert count == 1
    path = tmp_path / "springs.xml"
    path.write_text(stiff)
    model = limbsim.load_model(path=path)
    with pytest.raises(ValueError, match="StaticsSolver"):
        limbsim.statics.batched.FastStatics(model)
    q = np.radians([[0.0, 60.0, 0.0], [0.0, 90.0, 10.0], [10.0, 110.0, -10.0]])
    fast = limbsim.PostureSolver(model, objective="F03", backend="fast")
    ref = limbsim.PostureSolver(model, objective="F03")
    springless = limbsim.PostureSolver(limbsim.load_model(), objective="F03")
    batch = fast.solve(q, [limbsim.downward_load(20.0)])
    for i, angles in enumerate(q):
        a = fast.solve(angles, [limbsim.downward_load(20.0)])
        b = ref.solve(angles, [limbsim.downward_load(20.0)])
        assert a.success and b.success
        np.testing.assert_allclose(a.statics.required_torque_Nm, b.statics.required_torque_Nm,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.forces_N, b.forces_N, rtol=0, atol=1e-3)
        np.testing.assert_allclose(batch.forces_N[i], a.forces_N, rtol=0, atol=1e-9)
        # the spring is really there: the elbow torque differs from the springless model's
        other = springless.solve(angles, [limbsim.downward_load(20.0)])
        assert abs(a.statics.required_torque_Nm[1] - other.statics.required_torque_Nm[1]) > 1e-3


@pytest.mark.parametrize("backend", ["reference", "fast"])
def test_new_hill_parameters_take_effect_on_the_next_solve(backend):
    from limbsim.models.paper_arm.hill import HillParameters, hill_state

    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective="F02", backend=backend)
    q, loads = np.radians([0.0, 80.0, 0.0]), [downward_load(30.0)]
    before = solver.solve(q, loads)
    solver.hill_parameters = HillParameters(c_sh=0.3)
    after = solver.solve(q, loads)
    expected = hill_state(after.statics.mtu_length_m, model.muscle_parameters,
                          params=HillParameters(c_sh=0.3))
    np.testing.assert_array_equal(after.hill.active_force_N, expected.active_force_N)
    assert not np.array_equal(after.hill.active_force_N, before.hill.active_force_N)


def test_fast_backend_builds_its_statics_model_once(monkeypatch):
    """solve() and solve() with other chunk sizes and threads share one statics model."""
    import limbsim.statics.batched as fast

    built = []
    real = fast.statics_model
    monkeypatch.setattr(fast, "statics_model", lambda model: built.append(1) or real(model))
    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, objective="F01", backend="fast")
    q = np.radians([[0.0, 60.0 + k, 0.0] for k in range(5)])
    loads = [downward_load(20.0)]
    single = solver.solve(q[0], loads)
    one = solver.solve(q, loads)
    two = solver.solve(q, loads, threads=2, chunk_size=2)
    assert len(built) == 1
    np.testing.assert_allclose(one.forces_N[0], single.forces_N, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(one.forces_N, two.forces_N)


def test_fast_statics_refuses_a_statics_model_of_another_model():
    from limbsim.statics.batched import FastStatics
    from limbsim.statics.statics_model import statics_model

    anatomical, paper = limbsim.load_model(), limbsim.load_model("paper")
    shared = statics_model(anatomical)
    assert FastStatics(anatomical, statics=shared).statics_model is shared
    with pytest.raises(ValueError, match="statics_model\\(model\\) of this model"):
        FastStatics(paper, statics=shared)
