"""The choice of muscle curves: MuJoCo's for the paper arm, and PostureSolver under each choice."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from limbsim.statics.mechanics import StaticsSolver, downward_load
from limbsim.muscles.mujoco_muscle import muscle_curves
from limbsim.models.paper_arm import millard
from limbsim.models.paper_arm.curves import CurveChoice, muscle_curve_set
from limbsim.models.paper_arm.hill import HillCurves, HillParameters
from limbsim.models.paper_arm.millard import MillardCurves
from limbsim.models.paper_arm.model import load_model, segment_to_joint_angles
from limbsim.models.paper_arm.mujoco_curves import MujocoCurves
from limbsim.solve.posture_solver import PostureSolver

POSITION_3 = segment_to_joint_angles([0.0, math.pi / 2, math.pi / 2])
EQUILIBRIUM_TOL_NM = 1e-8  # the sharing module's own acceptance bound
BOUND_TOL_N = 1e-6  # Clarabel's interior point stays within ~1e-8 of a bound; 1e-6 N is far below
ROUND_TRIP_REL = 1e-12  # MuJoCo's actuator force is F_PE + a F_CE in the same float operations
CHOICES = ("paper", "millard", "mujoco")


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def statics(model):
    # the statics the reference backend solves from (the mj_inverse path): the same bits
    return StaticsSolver(model).compute(POSITION_3, [downward_load(30.0)])


# --- MuJoCo's curves -------------------------------------------------------------------------


def test_mujoco_curves_are_mujocos_functions_at_the_tendon_lengths(model, statics) -> None:
    curves = MujocoCurves(model.mj_model, model.muscle_names)
    fibre, active, passive, slack = curves.at(statics.mtu_length_m)
    direct = muscle_curves(model.mj_model, curves.actuator_ids, statics.mtu_length_m)
    assert not slack.any()
    assert np.array_equal(active, direct.active_force_N)
    assert np.array_equal(passive, direct.passive_force_N + 0.0)
    np.testing.assert_allclose(fibre, statics.mtu_length_m - curves.tendon_length_m, rtol=0, atol=0)
    # batches: rows are the single evaluations
    rows = np.stack([statics.mtu_length_m, statics.mtu_length_m * 1.01])
    batch = curves.at(rows)
    assert batch[1].shape == (2, model.n_muscles)
    assert np.array_equal(batch[1][0], active)


def test_mujoco_curves_peak_at_mujocos_optimal_length(model) -> None:
    """MuJoCo's muscle gives F0 at normalised length 1: MTU = (lengthrange[0] - range[0] L0) + L0."""
    curves = MujocoCurves(model.mj_model, model.muscle_names)
    fibre, active, passive, _ = curves.at(curves.tendon_length_m + curves.optimal_length_m)
    np.testing.assert_allclose(active, model.muscle_parameters.fmax_N, rtol=1e-12)
    np.testing.assert_allclose(fibre, curves.optimal_length_m, rtol=1e-12)
    np.testing.assert_allclose(passive, 0.0, atol=1e-9)  # passive starts at normalised length 1 (round-off past it)
    lr = model.mj_model.actuator_lengthrange[curves.actuator_ids]
    np.testing.assert_allclose((lr[:, 0] - curves.tendon_length_m) / curves.optimal_length_m, 0.75,
                               rtol=1e-12)  # the MJCF's range="0.75 1.05" (MuJoCo's default)


def test_activation_to_mujoco_force_round_trip(model, statics) -> None:
    """Feeding a = (F - F_PE)/F_CE to MuJoCo's actuators gives back actuator_force = -F."""
    curves = MujocoCurves(model.mj_model, model.muscle_names)
    _, active, passive, _ = curves.at(statics.mtu_length_m)
    a = np.linspace(0.05, 0.95, model.n_muscles)
    tension = passive + a * active
    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = model.qpos(POSITION_3)
    d.act[:] = 0.0
    for k, actuator in enumerate(curves.actuator_ids):
        d.act[m.actuator_actadr[actuator]] = a[k]
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_length[curves.actuator_ids], statics.mtu_length_m, rtol=1e-12)
    np.testing.assert_allclose(-d.actuator_force[curves.actuator_ids], tension, rtol=ROUND_TRIP_REL)
    np.testing.assert_allclose((tension - passive) / active, a, rtol=ROUND_TRIP_REL)


def test_mujoco_curves_refuse_a_geared_muscle(model) -> None:
    m = mujoco.MjModel.from_xml_path(str(model.path))
    m.actuator_gear[0, 0] = 2.0
    with pytest.raises(ValueError, match=r"Muscle 'BIClong' has gear \[2\.0.*needs gear 1"):
        MujocoCurves(m, model.muscle_names)
    with pytest.raises(ValueError, match=r"'XYZ' has no MuJoCo actuator"):
        MujocoCurves(model.mj_model, ("XYZ",))


# --- the choice -------------------------------------------------------------------------------


def test_each_choice_builds_its_curves(model) -> None:
    assert isinstance(muscle_curve_set("paper", model), HillCurves)
    built = muscle_curve_set(CurveChoice.MILLARD, model)
    assert isinstance(built, MillardCurves) and built.params is millard.MOBL_ARMS
    assert isinstance(muscle_curve_set(" MuJoCo ", model), MujocoCurves)
    assert [muscle_curve_set(c, model).name for c in CHOICES] == list(CHOICES)
    assert "C_sh = 0.4" in muscle_curve_set("paper", model).description


def test_unknown_choice_and_hill_with_other_curves_are_refused(model) -> None:
    with pytest.raises(ValueError, match=r"Unknown muscle curves 'thelen'; choose one of paper, "
                                         r"millard, mujoco\."):
        CurveChoice.parse("thelen")
    with pytest.raises(ValueError, match=r"Hill parameters shape the paper's curves"):
        muscle_curve_set("millard", model, hill=HillParameters(c_sh=0.5))
    with pytest.raises(ValueError, match=r"Unknown muscle curves"):
        PostureSolver(model, curves="gaussian")


def test_default_solver_uses_the_papers_curves(model) -> None:
    default = PostureSolver(model)
    assert default.curves is CurveChoice.PAPER
    sol = default.solve(POSITION_3, [downward_load(30.0)])
    explicit = PostureSolver(model, curves="paper").solve(POSITION_3, [downward_load(30.0)])
    assert np.array_equal(sol.activations, explicit.activations)


@pytest.mark.parametrize("choice", CHOICES)
def test_solver_holds_position_3_with_activations_in_0_1(model, statics, choice: str) -> None:
    """Physiological bounds follow the curves: F_PE <= F <= F_PE + F_CE, a = (F - F_PE)/F_CE."""
    solver = PostureSolver(model, objective="sum_activation_power", bounds="physiological",
                           curves=choice)
    sol = solver.solve(POSITION_3, [downward_load(30.0)])
    assert sol.success, sol.sharing.message
    rows = [model.joint_names.index(j) for j in sol.balanced_joints]
    residual = statics.moment_arms_m[rows] @ sol.forces_N - statics.required_torque_Nm[rows]
    assert np.max(np.abs(residual)) < EQUILIBRIUM_TOL_NM
    _, active, passive, _ = muscle_curve_set(choice, model).at(statics.mtu_length_m)
    np.testing.assert_array_equal(sol.hill.active_force_N, active)
    np.testing.assert_array_equal(sol.sharing.lower_bound_N, passive)
    np.testing.assert_allclose(sol.sharing.upper_bound_N, passive + active, rtol=1e-15)
    assert np.all(sol.forces_N >= passive - BOUND_TOL_N)
    assert np.all(sol.forces_N <= passive + active + BOUND_TOL_N)
    np.testing.assert_allclose(sol.activations, (sol.forces_N - passive) / active, rtol=1e-12)
    tol = BOUND_TOL_N / active.min()
    assert np.all((sol.activations >= -tol) & (sol.activations <= 1 + tol))


def test_curves_change_activations_not_the_papers_stress_optimum(model) -> None:
    """Under the paper's bounds F02's forces do not depend on the curves; the activations do:
    at position 3 the wider Millard curve gives BICshort and FCU more force per activation."""
    load = [downward_load(30.0)]
    sols = {c: PostureSolver(model, objective="F02", curves=c).solve(POSITION_3, load)
            for c in CHOICES}
    np.testing.assert_allclose(sols["millard"].forces_N, sols["paper"].forces_N, rtol=1e-9, atol=1e-9)
    k = [model.muscle_names.index(n) for n in ("BICshort", "FCU")]
    fraction = {c: s.hill.active_force_N[k] / model.muscle_parameters.fmax_N[k] for c, s in sols.items()}
    assert np.all(fraction["millard"] > fraction["paper"] + 0.15)
    assert np.all(sols["millard"].activations[k] < sols["paper"].activations[k])


@pytest.mark.parametrize("choice", ["millard", "mujoco"])
def test_batch_rows_equal_single_solves_under_each_curve(model, choice: str) -> None:
    q = np.array([[0.0, 1.2, 0.0], [0.0, math.pi / 2, 0.3], [0.3, 1.8, -0.2]])
    loads = [downward_load(20.0)]
    solver = PostureSolver(model, objective="F03", bounds="physiological", curves=choice,
                           backend="fast")
    batch = solver.solve(q, loads)
    for i, qi in enumerate(q):
        single = PostureSolver(model, objective="F03", bounds="physiological",
                               curves=choice).solve(qi, loads)
        np.testing.assert_allclose(batch.active_force_N[i], single.hill.active_force_N, rtol=1e-12)
        np.testing.assert_allclose(batch.passive_force_N[i], single.hill.passive_force_N,
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch.forces_N[i], single.forces_N, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("choice", CHOICES)
def test_physiological_activations_stay_in_0_1_over_the_joint_ranges(model, choice: str) -> None:
    """Property: wherever the posture is held, every activation is in [0, 1] (NaN only where the
    curves give no active force, there the force is the passive one) and the joints balance."""
    angles = np.radians([[s, e, w] for s in (0, 60, 120) for e in (0, 45, 90, 135, 150)
                         for w in (-70, 0, 70)])
    solver = PostureSolver(model, objective="F02", bounds="physiological", curves=choice,
                           backend="fast")
    batch = solver.solve(angles, [downward_load(30.0)])
    ok = batch.success
    assert ok.any()
    a, f_ce, f_pe = batch.activations[ok], batch.active_force_N[ok], batch.passive_force_N[ok]
    silent = f_ce <= 0.0
    assert np.all(np.isnan(a[silent])) and not np.isnan(a[~silent]).any()
    np.testing.assert_allclose(batch.forces_N[ok][silent], f_pe[silent], atol=BOUND_TOL_N)
    tol = BOUND_TOL_N / f_ce[~silent]
    assert np.all((a[~silent] >= -tol) & (a[~silent] <= 1 + tol))
    assert np.nanmax(np.abs(batch.sharing.residual_Nm[ok])) < EQUILIBRIUM_TOL_NM
