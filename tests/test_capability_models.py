"""Force polytopes of real models (the paper's arm, myoArm) against limbsim's own answers: the
largest-load LP (:func:`limbsim.sharing.max_load_scale`) and the force-sharing solver, whose
single solves must hold every load inside the polytope and none beyond it.

The arrays come from the public statics: ``A``, ``b`` from the unloaded posture, and ``Jb``'s
columns from three 1 N loads along the world axes (``load_torque_Nm`` is ``J_site^T e_i``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

import limbsim
from limbsim.capability import CapabilityStatus, force_polytope
from limbsim.sharing import max_load_scale

MAX_LOAD_RTOL = 1e-8  # max_load_scale returns its LP's value shrunk by 1e-9 (relative)
INSIDE, OUTSIDE = 0.98, 1.02  # loads at these fractions of the largest: clearly held, clearly not


def polytope_inputs(model, posture, site: str, load_type):
    """The unloaded statics, and Jb (J, 3): the torques of 1 N loads along x, y, z at the site."""
    st = limbsim.compute_statics(model, posture, [])
    jac = np.array([limbsim.compute_statics(model, posture, [load_type(site, tuple(e))]).load_torque_Nm
                    for e in np.eye(3)]).T
    return st, jac


def lp_holds(a, lower, upper, b, jac, f) -> bool:
    lp = scipy.optimize.linprog(np.zeros(a.shape[1]), A_eq=a, b_eq=b + jac @ f,
                                bounds=list(zip(lower, upper)), method="highs")
    return lp.status == 0


PAPER = limbsim.load_model()
POSTURES = [limbsim.segment_to_joint_angles(np.radians(s)) for s in ([0, 90, 90], [-30, 45, 0],
                                                                     [20, 120, 60])]


@pytest.mark.parametrize("posture", POSTURES, ids=["position 3", "reach", "high"])
def test_paper_arm_largest_force_is_the_largest_load_lp(posture) -> None:
    st, jac = polytope_inputs(PAPER, posture, "hand_end", limbsim.PointLoad)
    lower, upper = np.zeros(PAPER.n_muscles), np.asarray(PAPER.muscle_parameters.fmax_N)
    p = force_polytope(st.moment_arms_m, lower, upper, st.required_torque_Nm, jac)
    assert p.status is CapabilityStatus.OK and p.dimension == 3  # its hinge axes are tilted
    rng = np.random.default_rng(0)
    for w in np.vstack([[0, 0, -1], [1, 0, 0], [0, 0, 1], rng.normal(size=(6, 3))]):
        w = w / np.linalg.norm(w)
        ref = max_load_scale(st.moment_arms_m, st.required_torque_Nm, -jac @ w, lower, upper)
        assert p.largest_force_N(-w) == pytest.approx(ref, rel=MAX_LOAD_RTOL)


@pytest.mark.parametrize("balanced,directions", [
    (("shoulder", "elbow", "wrist"), [(1, 0, 0), (0, 0, 1)]),  # a slice: the sagittal plane
    (None, None),  # the paper's default, elbow and wrist: one force direction unresisted
], ids=["all three, sagittal plane", "elbow and wrist, every force"])
def test_paper_arm_solver_holds_the_loads_inside_and_not_beyond(balanced, directions) -> None:
    solver = limbsim.PostureSolver(PAPER, objective="F02", balanced=balanced)
    rows = [PAPER.joint_names.index(j) for j in solver.balanced]
    posture = POSTURES[0]
    st, jac = polytope_inputs(PAPER, posture, "hand_end", limbsim.PointLoad)
    lower, upper = np.zeros(PAPER.n_muscles), np.asarray(PAPER.muscle_parameters.fmax_N)  # paper bounds
    p = force_polytope(st.moment_arms_m[rows], lower, upper, st.required_torque_Nm[rows],
                       jac[rows], directions=directions)
    assert p.dimension == 2
    assert len(p.unresisted_directions) == (0 if directions else 1)
    rng = np.random.default_rng(1)
    for u in rng.normal(size=(6, 3)) * ([1, 0, 1] if directions else 1):
        u /= np.linalg.norm(u)  # a hand force direction
        s = p.largest_force_N(u)
        for factor in (INSIDE, OUTSIDE):
            load = -factor * s * u  # what the hand feels
            sol = solver.solve(posture, [limbsim.PointLoad("hand_end", tuple(load))])
            assert sol.success == (factor < 1) == p.holds_load(load), (u, factor)
    for e in p.unresisted_directions:  # 10 kN through the elbow and wrist axes: held
        assert p.holds_load(1e4 * e)
        assert solver.solve(posture, [limbsim.PointLoad("hand_end", tuple(1e4 * e))]).success


def test_paper_arm_vertices_are_holdable() -> None:
    st, jac = polytope_inputs(PAPER, POSTURES[1], "hand_end", limbsim.PointLoad)
    lower, upper = np.zeros(PAPER.n_muscles), np.asarray(PAPER.muscle_parameters.fmax_N)
    p = force_polytope(st.moment_arms_m, lower, upper, st.required_torque_Nm, jac)
    for v in p.vertices_N:
        assert lp_holds(st.moment_arms_m, lower, upper, st.required_torque_Nm, jac, v)


MYO_SITE = "mc3_head_r"
MYO_ARM = ["elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
           "deviation_r", "flexion_r"]


@pytest.mark.parametrize("balanced", [MYO_ARM, ["shoulder_elv_r", "elv_angle_r", "elbow_flexion_r"]],
                         ids=["7 coordinates (LP hull)", "3 coordinates (closed form)"])
def test_myoarm_polytope_matches_the_lp_and_the_solver(balanced) -> None:
    pytest.importorskip("myo_sim", reason='MyoSuite models need the myo extra: '
                        'pip install -e ".[myo]" (myo-sim 0.2.3)')
    site = limbsim.SiteSpec(MYO_SITE, "thirdmc_r", (0.00024, -0.02629, 0.001778))
    arm = limbsim.load_model("myoarm", sites=[site], balanced=balanced)
    posture = {"shoulder_elv_r": 0.5, "elbow_flexion_r": np.pi / 2, "pro_sup_r": 1.2}
    st, jac = polytope_inputs(arm, posture, MYO_SITE, limbsim.SiteLoad)
    lower = st.curves.passive_force_N
    upper = st.curves.passive_force_N + st.curves.active_force_N  # physiological bounds
    a, b = st.moment_arms_m, st.required_torque_Nm
    p = force_polytope(a, lower, upper, b, jac)
    assert p.status is CapabilityStatus.OK
    assert p.method == ("LP hull" if len(balanced) > 3 else "zonotope facets")
    for v in p.vertices_N[:: max(1, len(p.vertices_N) // 40)]:
        assert lp_holds(a, lower, upper, b, jac, v)
    rng = np.random.default_rng(2)
    solver = limbsim.PostureSolver(arm, objective="sum_activation_power")
    for i, w in enumerate(np.vstack([[0, 0, -1], rng.normal(size=(3, 3))])):
        w = w / np.linalg.norm(w)
        ref = max_load_scale(a, b, -jac @ w, lower, upper)
        rtol = MAX_LOAD_RTOL if p.method == "zonotope facets" else 1e-7  # LP hull: LP facets
        assert p.largest_force_N(-w) == pytest.approx(ref, rel=rtol)
        if i < 2:
            for factor in (INSIDE, OUTSIDE):
                sol = solver.solve(posture, [limbsim.SiteLoad(MYO_SITE, tuple(factor * ref * w))])
                assert sol.success == (factor < 1) == p.holds_load(factor * ref * w)
