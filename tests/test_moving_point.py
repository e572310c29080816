"""FPL-P5, the reference's moving path point: a slide joint of the hand driven by the wrist.

The reference moves FPL-P5 on the hand as the wrist flexes (OpenSim MovingPathPoint). The
anatomical model (forearm supinated) carries it on a slider body whose slide joint follows the
wrist through a joint-equality polynomial (limbsim.model.elements.PolynomialFollower). These
tests pin the geometry to the reference's samples and the chain rule to finite differences.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim.statics.batched import FastStatics, PointLoadArray
from limbsim.statics.mechanics import StaticsSolver
from limbsim.models.paper_arm.data import read_table
from limbsim.models.paper_arm.model import ModelError, load_model

FD_STEP_RAD = 1e-6
FD_TOL_M = 1e-8  # central differences of lengths ~0.3 m at 1e-6 rad: round-off ~1e-10 / 1e-6
SAMPLE_TOL_M = 1e-6  # the slide is the line through the samples: 5e-7 m off it at most


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_only_the_supinated_anatomical_model_has_the_moving_point() -> None:
    assert [f.name for f in load_model().followers] == ["FPL_p4_slide"]
    assert load_model(shoulder_girdle=True).followers
    assert load_model("paper").followers == ()
    assert load_model(forearm="neutral").followers == ()  # its wrist hinge is not flexion


def test_the_point_is_where_the_reference_puts_it_at_each_sample(model) -> None:
    """At each of the reference's samples of the wrist angle, the site sits at the reference's
    location in the hand's frame (the quartic interpolates the five samples)."""
    m = model.mj_model
    d = mujoco.MjData(m)
    hand = m.body("hand").id
    midcarpal = np.array(m.body("hand").pos)  # from the radiocarpal centre, posture 0
    rows = [r for r in read_table("moving_points.csv") if r["pose"] == "supinated"]
    assert len(rows) == 5
    for r in rows:
        q = np.array([0.0, math.pi / 2, float(r["value_rad"])])
        d.qpos[:] = model.qpos_of(q)  # the samples reach +-90 deg, outside the wrist's range
        mujoco.mj_kinematics(m, d)
        # the samples are fixed in the hand: in its frame (origin the midcarpal centre, axes
        # the world's at posture 0) the site must sit at the sample whatever the wrist angle
        site = d.xmat[hand].reshape(3, 3).T @ (d.site_xpos[m.site("FPL_p4").id] - d.xpos[hand])
        sample = np.array([float(r[k]) for k in ("x_m", "y_m", "z_m")]) - midcarpal
        np.testing.assert_allclose(site, sample, atol=SAMPLE_TOL_M)


@pytest.mark.parametrize("wrist", [-1.2, -0.5, 0.0, 0.4, 1.0, 1.39])
def test_fpl_moment_arm_is_minus_dl_dq_through_the_slide(model, wrist) -> None:
    solver = StaticsSolver(model)
    k = model.muscle_index("FPL")
    q = np.array([0.2, 1.0, wrist])
    step = np.array([0.0, 0.0, FD_STEP_RAD])
    lo = min(FD_STEP_RAD, model.joint_ranges_rad[2, 1] - wrist)
    up = solver.compute(q + [0, 0, lo]).mtu_length_m[k]
    down = solver.compute(q - step).mtu_length_m[k]
    assert solver.compute(q).moment_arm("FPL", "wrist") == pytest.approx(
        -(up - down) / (lo + FD_STEP_RAD), abs=FD_TOL_M)
    # the slide's own share: without it (the slide held still) the moment arm differs
    d = mujoco.MjData(model.mj_model)
    fixed = np.array(model.coupling)  # the follower's row is 0 there
    d.qpos[:] = model.qpos_of(q)
    mujoco.mj_forward(model.mj_model, d)
    jac = np.zeros((model.mj_model.ntendon, model.mj_model.nv))
    mujoco.mju_sparse2dense(jac, d.ten_J, model.mj_model.ten_J_rownnz,
                            model.mj_model.ten_J_rowadr, model.mj_model.ten_J_colind)
    held = -(jac @ fixed)[k, 2]
    if wrist >= 0.4:  # the reference slides the point in flexion; in extension it barely moves
        assert solver.compute(q).moment_arm("FPL", "wrist") - held > 1e-3


def test_coupling_at_is_the_derivative_of_qpos(model) -> None:
    for q in ([0.0, 1.0, -0.9], [0.5, 0.3, 0.7]):
        q = np.array(q)
        numeric = np.stack([(model.qpos_of(q + h) - model.qpos_of(q - h)) / 2e-6
                            for h in np.eye(3) * 1e-6], axis=1)
        np.testing.assert_allclose(model.coupling_at(q), numeric, atol=1e-9)


def test_fast_statics_carry_the_slide_too(model) -> None:
    q = np.array([[0.1, 1.4, 1.1], [0.0, 0.5, -1.0], [-0.5, 2.0, 0.3]])
    fast = FastStatics(model)
    batch = fast.compute(q, [PointLoadArray.downward(np.full(3, 20.0))])
    solver = StaticsSolver(model)
    for i in range(3):
        ref = solver.compute(q[i], [limbsim.downward_load(20.0)])
        one = fast.compute_one(q[i], [limbsim.downward_load(20.0)])
        for got in (batch[i], one):
            np.testing.assert_allclose(got.moment_arms_m, ref.moment_arms_m, atol=1e-12)
            np.testing.assert_allclose(got.required_torque_Nm, ref.required_torque_Nm,
                                       atol=1e-12)
            np.testing.assert_allclose(got.qpos, model.qpos(q[i]), atol=0)


def _edited_model_is_refused(tmp_path, model, old: str, new: str, match: str) -> None:
    """The model's MJCF file with ``old`` replaced by ``new`` fails to load with ``match``."""
    text = model.path.read_text()
    edited = text.replace(old, new)
    assert edited != text
    path = tmp_path / "edited.xml"
    path.write_text(edited)
    with pytest.raises(ModelError, match=match):
        load_model(path=path)


def test_a_hinge_driven_through_a_polynomial_is_refused(tmp_path, model) -> None:
    _edited_model_is_refused(
        tmp_path, model, 'joint1="wrist_midcarpal" joint2="wrist" polycoef="0 -0.5 0 0 0"',
        'joint1="wrist_midcarpal" joint2="wrist" polycoef="0 -0.5 0.1 0 0"', "polycoef")


def test_a_follower_whose_reference_position_is_not_zero_is_refused(tmp_path, model) -> None:
    """MuJoCo's joint-equality polynomial is relative to the joints' qpos0; limbsim's maps
    (qpos_of, coupling_at) start at 0, so a slide with another ref would be read wrongly."""
    _edited_model_is_refused(
        tmp_path, model, '<joint name="FPL_p4_slide" class="bisector" type="slide"',
        '<joint name="FPL_p4_slide" class="bisector" type="slide" ref="0.002"', "qpos0")
