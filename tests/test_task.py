"""limbsim.studies.task: the holds file's checks, and %MVC, endurance time and 3CC-r against the papers'
equations worked by hand on a one-hinge arm, the per-joint LP against an LP written out here,
and a task on the paper's arm and on myoArm."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.optimize

import limbsim
from limbsim import endurance
from limbsim.studies.task import Hold, Rest, TaskFileError, largest_joint_torques, read_task, run_task

G = 9.81  # m/s², the inline model's gravity
FOREARM_KG, COM_M, SITE_M = 1.5, 0.15, 0.3  # capsule mass, its centre and the load site (m)
# One elbow hinge (named "elbow": Frey-Law & Avin's elbow curve and 3CC-r parameters) and three
# joint-driven muscles, moment arm = -gear: flexors 0.04 m x 400 N and 0.02 m x 300 N, an
# extensor -0.03 m x 500 N. Under the paper's bounds (0 <= F <= F0) the largest flexion torque
# is 0.04*400 + 0.02*300 = 22 N·m, by hand.
HINGE_XML = f"""
<mujoco model="one hinge">
  <compiler angle="radian"/>
  <option gravity="0 0 -{G}"/>
  <worldbody>
    <body name="forearm">
      <joint name="elbow" type="hinge" axis="0 -1 0" range="-1 2.5" limited="true"/>
      <geom type="capsule" fromto="0 0 0 {2 * COM_M} 0 0" size="0.02" mass="{FOREARM_KG}"/>
      <site name="palm" pos="{SITE_M} 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <muscle name="flexor_a" joint="elbow" gear="-0.04" force="400"/>
    <muscle name="flexor_b" joint="elbow" gear="-0.02" force="300"/>
    <muscle name="extensor" joint="elbow" gear="0.03" force="500"/>
  </actuator>
</mujoco>
"""
LARGEST_FLEXION_NM = 0.04 * 400 + 0.02 * 300
ELBOW_CURVE = (17.98, -2.21)  # Frey-Law & Avin (2010) Table 2, elbow: ET = b0 · f^b1, s
ELBOW_3CC = (0.00912, 0.00094, 15.0)  # F, R [1/s] (Frey-Law et al. 2012), r (Looft et al. 2018)
CONTROLLER_LAG = 2e-3  # fraction of MVC: the controller (L_D = L_R = 10 /s) reaches the target
#                        in ~0.1 s, which the closed forms below ignore: M_F differs by ~F·TL/10


@pytest.fixture(scope="module")
def hinge(tmp_path_factory):
    path = tmp_path_factory.mktemp("hinge") / "hinge.xml"
    path.write_text(HINGE_XML, encoding="utf-8")
    return limbsim.load_model(str(path))


def _solver(model):
    return limbsim.PostureSolver(model, bounds="paper", check=False)


def _hold_torque(angle: float, load: float) -> float:
    return (FOREARM_KG * G * COM_M + load * SITE_M) * math.cos(angle)


def test_mvc_endurance_and_fatigue_of_one_hinge_equal_the_papers_equations(hinge):
    angle, load, hold_s, rest_s = 0.3, 15.0, 60.0, 30.0
    task = [Hold({"elbow": angle}, load, (0.0, 0.0, -1.0), "palm", hold_s, "hold"),
            Rest(rest_s)]
    r = run_task(hinge, task, solver=_solver(hinge), sample_interval_s=5.0)
    assert r.joint_names == ("elbow",) and r.success
    tau = _hold_torque(angle, load)
    f = tau / LARGEST_FLEXION_NM
    assert r.required_torque_Nm[0, 0] == pytest.approx(tau, rel=1e-9)
    assert r.max_torque_Nm[0, 0] == pytest.approx(LARGEST_FLEXION_NM, rel=1e-6)
    assert r.max_torque_free_Nm[0, 0] == pytest.approx(LARGEST_FLEXION_NM, rel=1e-12)
    assert r.mvc_fraction[0, 0] == pytest.approx(f, rel=1e-6)
    b0, b1 = ELBOW_CURVE
    assert r.endurance_time_s[0, 0] == pytest.approx(b0 * f**b1, rel=1e-6)
    assert np.isnan(r.required_torque_Nm[1]).all() and np.isnan(r.endurance_time_s[1]).all()
    # 3CC-r: M_A = TL during the hold, so dM_F/dt = F·TL - R·M_F; during the rest M_A = 0 and
    # dM_F/dt = -r·R·M_F (Xia & Frey-Law 2008; Looft et al. 2018)
    F, R, rr = ELBOW_3CC
    fatigued_end = F * f / R * (1.0 - math.exp(-R * hold_s))
    after_rest = fatigued_end * math.exp(-rr * R * rest_s)
    cap = r.capacity_at_step_ends()[:, 0]
    assert cap[0] == pytest.approx(1.0 - fatigued_end, abs=CONTROLLER_LAG)
    assert cap[1] == pytest.approx(1.0 - after_rest, abs=CONTROLLER_LAG)
    assert r.time_s[-1] == hold_s + rest_s and np.isnan(r.first_failure_s).all()
    assert r.limiting_joint == "elbow" and r.limiting_muscle_per_step[0] == "flexor_a"


def test_a_hold_beyond_the_muscles_is_a_row_and_a_note_not_a_crash(hinge):
    heavy = LARGEST_FLEXION_NM / SITE_M * 1.5  # N: more than the flexors can hold
    task = [Hold({"elbow": 0.0}, heavy, (0, 0, -1), "palm", 10.0),
            Hold({"elbow": 0.0}, 10.0, (0, 0, -1), "palm", 10.0)]
    r = run_task(hinge, task, solver=_solver(hinge))
    assert not r.success and r.status[0] != "OPTIMAL" and r.status[1] == "OPTIMAL"
    assert r.mvc_fraction[0, 0] > 1.0  # the required torque exceeds the largest
    assert np.isfinite(r.endurance_time_s[1, 0])
    assert any("step 1: the hold cannot be held" in n for n in r.notes)
    assert np.isnan(r.residual_capacity).all()  # no fatigue through a hold that is not held


def test_below_the_fit_range_is_a_note_and_extrapolate_evaluates_it(hinge):
    task = [Hold({"elbow": 0.8}, 0.0, (0, 0, -1), "palm", 10.0)]  # the forearm's weight alone
    f = _hold_torque(0.8, 0.0) / LARGEST_FLEXION_NM
    assert f < 0.10  # below Frey-Law & Avin's range
    r = run_task(hinge, task, solver=_solver(hinge))
    assert np.isnan(r.endurance_time_s[0, 0])
    assert any("outside the fit range" in n and "elbow" in n for n in r.notes)
    r2 = run_task(hinge, task, solver=_solver(hinge), extrapolate=True)
    assert r2.endurance_time_s[0, 0] == pytest.approx(ELBOW_CURVE[0] * f ** ELBOW_CURVE[1],
                                                      rel=1e-6)


def test_a_region_without_a_rest_multiplier_asks_for_one(hinge):
    task = [Hold({"elbow": 0.3}, 15.0, (0, 0, -1), "palm", 20.0), Rest(10.0)]
    shoulder = {"elbow": "shoulder"}  # the shoulder's 3CC-r has no published r
    r = run_task(hinge, task, solver=_solver(hinge), joint_regions=shoulder)
    assert np.isnan(r.residual_capacity).all() and r.limiting_joint is None
    assert any("rest_multipliers={'shoulder': 15.0}" in n for n in r.notes)
    r2 = run_task(hinge, task, solver=_solver(hinge), joint_regions=shoulder,
                  rest_multipliers={"shoulder": 15.0})
    expected = endurance.simulate_task(
        [endurance.Hold(float(r2.mvc_fraction[0, 0]), 20.0), endurance.rest(10.0)],
        endurance.THREE_COMPARTMENT_PARAMETERS["shoulder"].with_rest_multiplier(15.0, source="t"))
    np.testing.assert_allclose(r2.residual_capacity[:, 0], expected.residual_capacity)
    assert r2.endurance_models == ("frey_law_avin_2010_shoulder_power",)


def _held_lp(arms, required, lower, upper, j):
    """max sign(tau_j)·(A F)_j with (A F)_i = tau_i (i != j), lower <= F <= upper, written out."""
    sign = -1.0 if required[j] < 0 else 1.0
    others = [i for i in range(arms.shape[0]) if i != j]
    lp = scipy.optimize.linprog(-sign * arms[j], A_eq=arms[others] if others else None,
                                b_eq=required[others] if others else None,
                                bounds=list(zip(lower, upper)), method="highs")
    assert lp.status == 0, lp.message
    return -lp.fun


def test_the_paper_arm_largest_torques_equal_the_lp_written_out():
    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model)
    sol = solver.solve(np.radians([20.0, 80.0, 10.0]), [limbsim.PointLoad("hand_end", (0, 0, -30))])
    st = sol.statics
    rows = [st.joint_names.index(j) for j in solver.balanced]
    arms, tau = st.moment_arms_m[rows], st.required_torque_Nm[rows]
    lower, upper = solver.problem.formulation.force_bounds(sol.hill.active_force_N,
                                                           sol.hill.passive_force_N)
    held, free = largest_joint_torques(arms, tau, lower, upper)
    for j in range(len(rows)):
        assert held[j] == pytest.approx(_held_lp(arms, tau, lower, upper, j), rel=1e-6)
        assert free[j] >= held[j] * (1 - 1e-9)
        assert abs(tau[j]) <= held[j]  # the posture is held: |tau| is one of the torques


def test_a_paper_arm_task_from_a_csv_file(tmp_path):
    path = tmp_path / "task.csv"
    path.write_text("kind,label,duration_s,shoulder_deg,elbow_deg,wrist_deg,load_N\n"
                    "hold,carry,60,0,90,0,60\nrest,,30,,,,\nhold,again,60,0,90,0,60\n",
                    encoding="utf-8")
    model = limbsim.load_model()
    r = run_task(model, read_task(path, model))
    assert r.joint_names == ("elbow", "wrist") and r.success
    np.testing.assert_array_equal(r.mvc_fraction[0], r.mvc_fraction[2])  # the same hold
    cap = r.capacity_at_step_ends()
    assert (cap[2] < cap[0]).all()  # a rest does not recover everything: the second ends lower
    assert (cap[1] > cap[0]).all()  # but it recovers
    table = r.to_table()
    assert list(table["kind"]) == ["hold", "rest", "hold"]
    assert table["elbow_mvc_percent"][0] == pytest.approx(100 * r.mvc_fraction[0, 0])
    ds = r.to_dataset()
    assert ds["residual_capacity"].dims == ("time", "joint")
    assert ds["activation"].sizes["muscle"] == len(model.muscle_names)
    json.dumps(r.to_json(), allow_nan=False)  # JSON without NaN


@pytest.mark.parametrize("text, says", [
    ("duration_s,elbow_deg\n-5,90\n", "row 1 (line 2), column 'duration_s': got '-5'"),
    ("duration_s,elbow_deg\n10,nan\n", "row 1 (line 2), column 'elbow_deg': got 'nan'"),
    ("duration_s,elbow_deg\n10,90\n10,abc\n", "row 2 (line 3), column 'elbow_deg': got 'abc'"),
    ("duration_s,elbw_deg\n10,90\n", "unknown column 'elbw_deg'"),
    ("duration_s,elbow_deg,load_site\n10,90,hand_edn\n", "unknown site 'hand_edn'"),
    ("duration_s,elbow_deg,load_N\n10,90,-3\n", "column 'load_N': got -3.0"),
    ("kind,duration_s,elbow_deg\nrest,10,90\n", "a rest has no posture or load"),
    ("kind,duration_s\nsleep,10\n", "column 'kind': got 'sleep'"),
    ("duration_s\n", "no steps"),
])
def test_a_bad_holds_file_names_the_row_and_the_value(tmp_path, text, says):
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TaskFileError) as error:
        read_task(path, limbsim.load_model())
    assert says in str(error.value)


def test_a_json_holds_file_is_checked_like_a_csv(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps([{"duration_s": 10, "elbow_deg": 90},
                                {"duration_s": float("inf"), "elbow_deg": 90}]), encoding="utf-8")
    with pytest.raises(TaskFileError, match=r"row 2, column 'duration_s': got inf"):
        read_task(path, limbsim.load_model())
    path.write_text(json.dumps({"steps": [{"duration_s": 10, "elbow_deg": 90,
                                           "load_dir_x": 1}]}), encoding="utf-8")
    (hold,) = read_task(path, limbsim.load_model()).steps
    assert hold.direction == (1.0, 0.0, 0.0) and hold.posture == {"elbow": math.radians(90)}


def test_a_myoarm_task_gives_every_balanced_coordinate_and_muscle():
    pytest.importorskip("myo_sim", reason='MyoSuite models need the myo extra: pip install -e '
                                          '".[myo]" (myo-sim 0.2.3)')
    model = limbsim.load_model("myoarm")
    posture = {"shoulder_elv_r": math.radians(60), "elbow_flexion_r": math.radians(60)}
    task = [Hold(posture, 10.0, (0, 0, -1), model.default_load_site, 40.0), Rest(20.0),
            Hold(posture, 10.0, (0, 0, -1), model.default_load_site, 40.0)]
    r = run_task(model, task, rest_multipliers={"shoulder": 15.0}, sample_interval_s=5.0)
    assert r.success and r.joint_names == tuple(model.balanced)
    assert r.activation.shape == (3, len(model.muscle_names))
    assert ((r.mvc_fraction[0] >= 0) & (r.mvc_fraction[0] <= 1 + 1e-9)).all()
    assert r.regions[r.joint_names.index("shoulder_elv_r")] == "shoulder"
    assert r.regions[r.joint_names.index("elbow_flexion_r")] == "elbow"
    assert np.isfinite(r.residual_capacity).all() and r.limiting_joint in r.joint_names
