"""Static optimisation on any MuJoCo model through the public API: PostureSolver, solve, load_model."""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim.solve.closed_loop import BALANCE_TOL_NM
from limbsim.model.musculoskeletal import ModelLoadError, SiteSpec
from limbsim.model.model import Model
from limbsim.solve.mujoco_muscle_solver import SPECIFIC_TENSION_PA, MuJoCoMuscleSolver
from limbsim.sharing import Bounds, Objective, Status

G = 9.81  # m/s², the inline model's gravity
ELBOW = 1.0  # rad, the inline model's test posture
# A forearm (1.5 kg capsule, COM 0.15 m) on an elbow hinge, a hand (0.4 kg sphere, COM 0.05 m
# beyond the wrist) on a wrist hinge that follows the elbow (wrist = 0.2 elbow), a load site at
# the hand's centre, two flexors and one extensor on the elbow (moment arm = -gear).
ARM_XML = """
<mujoco model="inline arm">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 -1 0" range="0 2.5" limited="true"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1.5"/>
      <body name="hand" pos="0.3 0 0">
        <joint name="wrist" type="hinge" axis="0 -1 0" range="-1 1" limited="true"/>
        <geom type="sphere" size="0.03" mass="0.4" pos="0.05 0 0"/>
        <site name="palm" pos="0.05 0 0"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="wrist_follows_elbow" joint1="wrist" joint2="elbow" polycoef="0 0.2 0 0 0"/>
  </equality>
  <actuator>
    <muscle name="flexor_a" joint="elbow" gear="-0.04" force="400"/>
    <muscle name="flexor_b" joint="elbow" gear="-0.02" force="300"/>
    <muscle name="extensor" joint="elbow" gear="0.03" force="500"/>
  </actuator>
</mujoco>
"""
FLEXOR_ARMS_M = np.array([0.04, 0.02])
FLEXOR_FMAX_N = np.array([400.0, 300.0])
LOAD_N = 10.0
ALL_OBJECTIVES = ("F01", "F02", "F03", "sum_activation_power", "min_max_normalized_force")
SOLVE_TOL = 1e-9  # relative; the polished optimum of a one-coordinate problem is at round-off


def _required_torque(q: float, load_N: float) -> float:
    """Hand formula: d(potential)/dq of forearm and hand (wrist = 0.2 q) plus the load's torque."""
    hand_lever = 0.3 * math.cos(q) + 0.05 * 1.2 * math.cos(1.2 * q)  # d(height of the hand COM)/dq
    return G * (1.5 * 0.15 * math.cos(q) + 0.4 * hand_lever) + load_N * hand_lever


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjcf") / "arm.xml"
    path.write_text(ARM_XML)
    return path


@pytest.fixture(scope="module")
def arm(arm_path):
    return limbsim.load_model(arm_path)


LOAD = limbsim.SiteLoad("palm", (0.0, 0.0, -LOAD_N))


def test_load_model_keeps_the_paper_arm_and_loads_any_source(arm_path, arm):
    assert isinstance(limbsim.load_model(), limbsim.Model)
    assert isinstance(limbsim.load_model("paper"), limbsim.Model)
    assert isinstance(arm, Model) and arm.coordinate_names == ("elbow",)
    spec = mujoco.MjSpec.from_string(ARM_XML)
    from_spec = limbsim.load_model(spec, sites=[SiteSpec("tip", "hand", (0.1, 0.0, 0.0))])
    assert from_spec.site_id("tip") >= 0
    from_model = limbsim.load_model(mujoco.MjModel.from_xml_string(ARM_XML))
    assert from_model.muscle_names == ("flexor_a", "flexor_b", "extensor")
    with pytest.raises(ValueError, match="apply to a generic MuJoCo model"):
        limbsim.load_model("paper", locked=["elbow"])


def test_load_model_without_muscles_says_so(tmp_path):
    path = tmp_path / "bare.xml"
    path.write_text('<mujoco><worldbody><body><joint name="j" type="hinge"/>'
                    '<geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ModelLoadError, match="has no muscle actuators"):
        limbsim.load_model(path)


def test_one_solver_type_and_one_result_type_for_every_model(arm):
    solver = limbsim.PostureSolver(arm)
    assert type(solver) is limbsim.PostureSolver  # the constructor gives what it names
    assert isinstance(solver._mujoco_solver, MuJoCoMuscleSolver)  # MuJoCo's muscles, checked in MuJoCo
    assert solver.bounds is Bounds.PHYSIOLOGICAL and solver.objective is Objective.SUM_CUBED_STRESS
    paper = limbsim.PostureSolver(limbsim.load_model())
    assert type(paper) is limbsim.PostureSolver and paper._mujoco_solver is None
    one = solver.solve({arm.coordinate_names[0]: 0.5})
    both = solver.solve([{arm.coordinate_names[0]: 0.5}, {arm.coordinate_names[0]: 0.6}])
    paper_one = paper.solve(np.array([0.0, 1.0, 0.0]))
    paper_both = paper.solve(np.array([[0.0, 1.0, 0.0], [0.0, 1.2, 0.0]]))
    assert type(one) is type(paper_one) is limbsim.PostureSolution
    assert type(both) is type(paper_both) is limbsim.PostureBatch
    assert type(both.solution(1)) is type(paper_both.solution(1)) is limbsim.PostureSolution
    np.testing.assert_array_equal(both.forces_N[0], one.forces_N)
    np.testing.assert_allclose(solver.pcsa_m2, solver.fmax_N / SPECIFIC_TENSION_PA)
    assert SPECIFIC_TENSION_PA == limbsim.models.paper_arm.model.SPECIFIC_TENSION_PA
    assert isinstance(limbsim.PostureSolver(limbsim.load_model()), limbsim.PostureSolver)


def test_required_torque_follows_the_coupling_and_the_load(arm):
    sol = limbsim.PostureSolver(arm, objective="F01").solve({"elbow": ELBOW}, [LOAD])
    assert sol.required_torque_Nm[0] == pytest.approx(_required_torque(ELBOW, LOAD_N), rel=1e-9)


def test_sum_squared_force_matches_the_closed_form(arm):
    sol = limbsim.PostureSolver(arm, objective="F01", bounds="paper").solve({"elbow": ELBOW}, [LOAD])
    assert sol.success, sol.message
    tau = _required_torque(ELBOW, LOAD_N)
    expected = FLEXOR_ARMS_M * tau / np.sum(FLEXOR_ARMS_M ** 2)  # r_k tau / sum r², extensor idle
    np.testing.assert_allclose(sol.forces_N[:2], expected, rtol=SOLVE_TOL)
    assert abs(sol.forces_N[2]) < 1e-9
    assert sol.forces_by_name()["flexor_a"] == pytest.approx(expected[0], rel=SOLVE_TOL)


def test_normalised_force_matches_the_closed_form(arm):
    sol = limbsim.PostureSolver(arm, objective="F03").solve({"elbow": ELBOW}, [LOAD])
    tau = _required_torque(ELBOW, LOAD_N)
    weights = FLEXOR_FMAX_N ** 2 * FLEXOR_ARMS_M  # F_k = F0_k² r_k tau / sum F0² r²
    np.testing.assert_allclose(sol.forces_N[:2], weights * tau / np.sum(weights * FLEXOR_ARMS_M), rtol=SOLVE_TOL)


@pytest.mark.parametrize("objective", ALL_OBJECTIVES)
def test_every_objective_holds_the_posture_in_mujoco(arm, objective):
    sol = limbsim.PostureSolver(arm, objective=objective).solve({"elbow": ELBOW}, [LOAD])
    assert sol.success and sol.status is Status.OPTIMAL, sol.message
    assert np.all(sol.activations >= -1e-9) and np.all(sol.activations <= 1 + 1e-9)
    assert np.max(np.abs(sol.residual_Nm)) <= BALANCE_TOL_NM
    check = sol.closed_loop
    assert check is not None and check.success, sol.closed_loop_note
    assert check.max_abs_balance_Nm <= BALANCE_TOL_NM
    np.testing.assert_allclose(check.tension_N, sol.forces_N, rtol=1e-9, atol=1e-8)
    assert set(sol.activations_by_name()) == {"flexor_a", "flexor_b", "extensor"}


def test_posture_as_an_array_equals_the_mapping_and_point_loads_equal_site_loads(arm):
    solver = limbsim.PostureSolver(arm, objective="F02")
    by_name = solver.solve({"elbow": ELBOW}, [LOAD])
    by_array = solver.solve(np.array([ELBOW]), [limbsim.downward_load(LOAD_N, "palm")])
    np.testing.assert_array_equal(by_name.forces_N, by_array.forces_N)
    default = solver.solve()
    assert default.posture == {"elbow": arm.coordinate("elbow").default}
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        solver.solve(np.array([ELBOW, 0.0]))


def test_a_load_that_cannot_be_held_names_the_coordinate_and_the_largest_load(arm):
    solver = limbsim.PostureSolver(arm, objective="F02", bounds="paper")
    heavy = solver.solve({"elbow": ELBOW}, [limbsim.SiteLoad("palm", (0.0, 0.0, -1000.0))])
    assert heavy.status is Status.INFEASIBLE and heavy.short_coordinates == ("elbow",)
    assert "joint 'elbow' lacks" in heavy.message and heavy.closed_loop is None
    # Paper bounds: the flexors at F0 give sum F0 r; the load's torque per newton is the lever.
    per_newton = _required_torque(ELBOW, 1.0) - _required_torque(ELBOW, 0.0)
    largest = (np.sum(FLEXOR_FMAX_N * FLEXOR_ARMS_M) - _required_torque(ELBOW, 0.0)) / per_newton
    assert heavy.max_load_N == pytest.approx(largest, rel=1e-6)
    assert solver.solve({"elbow": ELBOW}, [limbsim.downward_load(0.999 * largest, "palm")]).success
    assert not solver.solve({"elbow": ELBOW}, [limbsim.downward_load(1.001 * largest, "palm")]).success


def test_fast_backend_uses_dual_newton_or_falls_back_with_a_note(arm):
    reference = limbsim.PostureSolver(arm, objective="F02").solve({"elbow": ELBOW}, [LOAD])
    fast = limbsim.PostureSolver(arm, objective="F02", backend="fast")
    assert fast.problem.solver == "DUAL_NEWTON" and "dual Newton" in fast.backend_note
    sol = fast.solve({"elbow": ELBOW}, [LOAD])
    np.testing.assert_allclose(sol.forces_N, reference.forces_N, rtol=1e-6, atol=1e-6)
    assert sol.closed_loop.max_abs_balance_Nm <= BALANCE_TOL_NM
    other = limbsim.PostureSolver(arm, objective="min_max_normalized_force", backend="fast")
    assert other.problem.solver == "CLARABEL" and "cvxpy" in other.backend_note
    assert other.solve({"elbow": ELBOW}, [LOAD]).backend_note == other.backend_note


def test_solve_equals_a_loop_of_solve(arm):
    solver = limbsim.PostureSolver(arm, objective="sum_activation_power")
    postures = np.array([[0.2], [1.0], [2.0]])
    batch = solver.solve(postures, [LOAD])
    assert len(batch) == 3 and batch.success.all() and batch.coordinate_names == ("elbow",)
    for i, row in enumerate(postures):
        single = solver.solve(row, [LOAD])
        np.testing.assert_array_equal(batch.forces_N[i], single.forces_N)
        np.testing.assert_array_equal(batch.activations[i], single.activations)
    assert np.all(batch.max_abs_balance_Nm <= BALANCE_TOL_NM) and np.all(np.isnan(batch.max_load_N))
    assert batch.backend_note == solver.backend_note and "reference backend" in batch.backend_note
    with pytest.raises(ValueError, match="Posture 1: .*outside the range of 'elbow'"):
        solver.solve([{"elbow": 0.5}, {"elbow": 9.0}])


def test_bad_input_is_named(arm):
    solver = limbsim.PostureSolver(arm)
    with pytest.raises(ValueError, match="driven by 'elbow'.*set 'elbow' instead"):
        solver.solve({"wrist": 0.1})
    with pytest.raises(ValueError, match="did you mean 'elbow'"):
        solver.solve({"elbw": 0.1})
    with pytest.raises(ValueError, match="Unknown site 'plam'.*'palm'"):
        solver.solve({"elbow": 1.0}, [limbsim.downward_load(5.0, "plam")])
    with pytest.raises(ValueError, match="BodyMoment on 'hand' is a load of the paper's arm"):
        solver.solve({"elbow": 1.0}, [limbsim.BodyMoment("hand", (0.0, 1.0, 0.0))])
    with pytest.raises(ValueError, match="belong to the paper's arm"):
        limbsim.PostureSolver(arm, hill=limbsim.HillParameters())
    with pytest.raises(ValueError, match="SLSQP"):
        limbsim.PostureSolver(arm, solver="SLSQP")
    with pytest.raises(ValueError, match="Unknown backend"):
        limbsim.PostureSolver(arm, backend="gpu")


def test_paper_bounds_with_force_below_passive_skip_the_check_with_a_note(arm):
    # Fully extended, the flexors are stretched and pull passively; a load pushing the hand up
    # needs extension torque. Under 0 <= F <= F0 the F01 optimum gives the flexors less than
    # their passive force (no activation does that); physiological bounds keep them at F_PE.
    push_up = [limbsim.SiteLoad("palm", (0.0, 0.0, 20.0))]
    paper = limbsim.PostureSolver(arm, objective="F01", bounds="paper").solve({"elbow": 0.0}, push_up)
    assert paper.success and np.all(paper.passive_force_N[:2] > 0)
    assert np.all(paper.forces_N[:2] < paper.passive_force_N[:2]) and np.all(paper.activations[:2] < 0)
    assert paper.closed_loop is None and "bounds='physiological'" in paper.closed_loop_note
    physiological = limbsim.PostureSolver(arm, objective="F01").solve({"elbow": 0.0}, push_up)
    np.testing.assert_allclose(physiological.forces_N[:2], physiological.passive_force_N[:2], rtol=1e-9)
    assert physiological.closed_loop.max_abs_balance_Nm <= BALANCE_TOL_NM
    unchecked = limbsim.PostureSolver(arm, objective="F01").solve({"elbow": 1.0}, check=False)
    assert unchecked.closed_loop is None and "check=False" in unchecked.closed_loop_note


# ---------------------------------------------------------------------- MyoSuite (myo extra)

needs_myo = pytest.mark.skipif(
    importlib.util.find_spec("myo_sim") is None,
    reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

HAND_SITE = "mc3_head_r"
ARM_COORDINATES = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
                   "deviation_r", "flexion_r")
# Arm hanging, elbow at 90°, forearm supinated towards the range's end.
ARM_POSTURE = {"shoulder_elv_r": 0.0, "elbow_flexion_r": math.pi / 2, "pro_sup_r": 1.2}
HAND_LOAD = limbsim.downward_load(30.0, HAND_SITE)


@pytest.fixture(scope="module")
def myoelbow():
    return limbsim.load_model("myoelbow")


@needs_myo
@pytest.mark.parametrize("objective", ["sum_activation_power", "F02"])
def test_myoelbow_0_to_130_degrees_holds_in_mujoco(myoelbow, objective):
    solver = limbsim.PostureSolver(myoelbow, objective=objective)
    high = myoelbow.coordinate("r_elbow_flex").range[1]
    batch = solver.solve([{"r_elbow_flex": min(math.radians(d), high)} for d in range(0, 131, 10)])
    assert batch.success.all(), [s.message for s in batch.solutions if not s.success]
    assert np.all(batch.max_abs_balance_Nm <= BALANCE_TOL_NM)
    assert np.all(batch.activations >= -1e-9) and np.all(batch.activations <= 1 + 1e-9)


@pytest.fixture(scope="module")
def myoarm():
    # The head of the 3rd metacarpal is the MCP3 joint centre, the origin of the proximal
    # phalanx 3proxph_r in thirdmc_r's frame: add a site there.
    import myo_sim

    spec = myo_sim.load_spec("myoarm")
    head = tuple(float(v) for v in spec.body("3proxph_r").pos)
    full = limbsim.load_model(spec, sites=[SiteSpec(HAND_SITE, "thirdmc_r", head)])
    return limbsim.load_model(full.mj_model, balanced=list(ARM_COORDINATES))


@needs_myo
@pytest.mark.parametrize("objective", ["sum_activation_power", "F01", "F02", "F03"])
def test_myoarm_30_N_at_the_hand_holds_in_mujoco(myoarm, objective):
    sol = limbsim.PostureSolver(myoarm, objective=objective, bounds="physiological").solve(ARM_POSTURE, [HAND_LOAD])
    assert sol.success, sol.message
    assert sol.balanced_joints == ARM_COORDINATES and len(sol.forces_N) == 63
    assert np.all(sol.activations >= -1e-9) and np.all(sol.activations <= 1 + 1e-9)
    assert sol.closed_loop is not None and sol.closed_loop.max_abs_balance_Nm <= BALANCE_TOL_NM
    assert np.all(np.isfinite(sol.closed_loop.qacc))
    assert sol.posture["elbow_flexion_r"] == pytest.approx(math.pi / 2)
    silent = sol.curves.active_force_N <= 0  # MuJoCo's FL = 0 at this length: only F_PE is possible
    if silent.any():
        np.testing.assert_allclose(sol.forces_N[silent], sol.passive_force_N[silent], rtol=1e-9, atol=1e-9)
        assert np.all(sol.activations[silent] == 0.0)
        if objective == "sum_activation_power":
            assert "held at their passive force" in sol.message


@needs_myo
def test_myoarm_infeasible_load_names_the_short_coordinate_and_the_largest_load(myoarm):
    solver = limbsim.PostureSolver(myoarm, objective="F02")
    heavy = solver.solve(ARM_POSTURE, [limbsim.downward_load(3000.0, HAND_SITE)])
    assert heavy.status is Status.INFEASIBLE and heavy.short_coordinates
    assert f"joint {heavy.short_coordinates[0]!r} lacks" in heavy.message
    largest = heavy.max_load_N
    assert largest is not None and 30.0 < largest < 3000.0
    assert solver.solve(ARM_POSTURE, [limbsim.downward_load(0.999 * largest, HAND_SITE)]).success
    assert not solver.solve(ARM_POSTURE, [limbsim.downward_load(1.001 * largest, HAND_SITE)]).success


def test_load_model_without_myo_sim_says_what_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "myo_sim", None)  # import now raises ImportError
    with pytest.raises(limbsim.MissingExtraError, match=r'pip install -e "\.\[myo\]"'):
        limbsim.load_model("myoarm")


def test_a_point_mujoco_does_not_hold_is_not_reported_optimal(arm, monkeypatch):
    """The closed-loop check is the verdict: an accepted force-sharing point whose activations
    MuJoCo does not hold to BALANCE_TOL_NM is INACCURATE (forces kept), never OPTIMAL."""
    import limbsim.solve.mujoco_muscle_solver as engine

    solver = limbsim.PostureSolver(arm, objective="F01")
    assert solver.solve({"elbow": ELBOW}, [LOAD]).status is limbsim.Status.OPTIMAL
    real = engine.check_balance_at

    def off_balance(*args, **kwargs):
        check = real(*args, **kwargs)
        return dataclasses.replace(check, balance_Nm=check.balance_Nm + 3 * check.tolerance_Nm)

    monkeypatch.setattr(engine, "check_balance_at", off_balance)
    sol = solver.solve({"elbow": ELBOW}, [LOAD])
    assert sol.status is limbsim.Status.INACCURATE and not sol.success
    assert "MuJoCo does not hold the posture" in sol.message
    assert np.all(np.isfinite(sol.forces_N))


@needs_myo
def test_myoarm_f02_point_short_of_the_balance_is_inaccurate(myoarm):
    """Review case: Σσ³ on myoArm where Clarabel's point left 2.3e-8 N·m (polish not verified)
    and was reported OPTIMAL: success must mean MuJoCo holds the posture (here after the
    least-norm equilibrium restoration, a change of micro-newtons); F03 there holds."""
    arm = myoarm
    posture = {"shoulder_rot_r": math.radians(114.6), "elbow_flexion_r": math.radians(57.0)}
    load = [limbsim.downward_load(10.0, HAND_SITE)]
    sol = limbsim.PostureSolver(arm, objective="F02").solve(posture, load)
    assert sol.closed_loop is not None
    assert sol.success == sol.closed_loop.success
    if not sol.closed_loop.success:
        assert sol.status is limbsim.Status.INACCURATE
        assert "MuJoCo does not hold the posture" in sol.message
    assert sol.success, sol.message  # seen here: restored from 2.3e-8 to ~1e-15 N·m
    assert np.max(np.abs(sol.residual_Nm)) <= BALANCE_TOL_NM
    held = limbsim.PostureSolver(arm, objective="F03").solve(posture, load)
    assert held.status is limbsim.Status.OPTIMAL and held.closed_loop.success


def test_an_engaged_ligament_limit_is_named_not_silently_left_out(tmp_path):
    """Review case: a fixed tendon with a range and no stiffness (a ligament) outside its range
    makes MuJoCo push back through a limit constraint that neither static optimisation nor the
    balance counts: the answer must say so, naming the tendon; inside the range it says nothing."""
    xml = ARM_XML.replace("</equality>", """</equality>
  <tendon>
    <fixed name="capsule" limited="true" range="-0.5 0.5"><joint joint="elbow" coef="1"/></fixed>
  </tendon>""")
    path = tmp_path / "ligament.xml"
    path.write_text(xml)
    model = limbsim.load_model(path)
    solver = limbsim.PostureSolver(model, objective="F01")
    outside = solver.solve({"elbow": 1.0}, [LOAD])  # tendon length 1.0 > 0.5
    assert "engages limits" in outside.message and "capsule" in outside.message
    inside = solver.solve({"elbow": 0.3}, [LOAD])
    assert "engages limits" not in inside.message
