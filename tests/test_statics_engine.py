"""The one statics engine: one posture is a batch of one, for the paper arm and any MuJoCo model.

:class:`limbsim.StaticsEngine` returns one type, :class:`limbsim.Statics`, whichever MuJoCo path
runs inside (``mujoco.batch`` on the statics-only model, ``mj_inverse`` per posture, or the
generic per-posture path). These tests pin that a batch equals the loop of its postures on every
path, that a batch's row is the single posture's statics, and the result's read-only contract.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import limbsim
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.statics.general import SiteLoad

JOINTS = ("shoulder", "elbow", "wrist")
POSTURES_RAD = np.array([(0.0, np.pi / 2, 0.0), (0.5, 1.0, -0.4), (1.2, 0.3, 0.6), (-0.6, 2.4, 1.2)])
FIELDS = ("angles_rad", "mtu_length_m", "moment_arms_m", "gravity_torque_Nm", "load_torque_Nm",
          "required_torque_Nm", "load_torque_per_newton_Nm", "load_N", "passive_torque_Nm")
# The batched path (statics-only model plus a constant length offset) and the single path (the
# same model, one MjData) sum the same terms; lengths differ by round-off of the offset.
ROW_TOL = 1e-12


@pytest.fixture(scope="module")
def paper_arm():
    return limbsim.load_model()


@pytest.fixture(scope="module")
def generic(paper_arm):
    """The paper arm's own MJCF loaded as any MuJoCo model (the generic path)."""
    return load_musculoskeletal(str(paper_arm.path), balanced=list(JOINTS))


def _same(a: limbsim.Statics, b: limbsim.Statics) -> None:
    assert a.joint_names == b.joint_names and a.muscle_names == b.muscle_names
    for name in FIELDS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=ROW_TOL,
                                   err_msg=name)


def test_paper_arm_batch_rows_equal_single_postures(paper_arm) -> None:
    engine = limbsim.StaticsEngine(paper_arm)
    assert engine.path == "batched" and engine.note == ""
    loads = [limbsim.downward_load(30.0)]
    batch = engine.compute(POSTURES_RAD, loads)
    assert batch.batched and len(batch) == len(POSTURES_RAD)
    assert batch.moment_arms_m.shape == (len(POSTURES_RAD), 3, paper_arm.n_muscles)
    for i, q in enumerate(POSTURES_RAD):
        one = engine.compute(q, loads)
        assert not one.batched
        _same(batch[i], one)
        _same(one, limbsim.statics.mechanics.StaticsSolver(paper_arm).compute(q, loads))  # mj_inverse path
    np.testing.assert_array_equal(batch.load_N, 30.0)


def test_a_model_with_springs_takes_the_mj_inverse_path(tmp_path, paper_arm) -> None:
    stiff, count = re.subn(r'(<joint name="elbow"[^>]*?)/>', r'\1 stiffness="0.3"/>',
                           paper_arm.path.read_text())
    assert count == 1
    path = tmp_path / "springs.xml"
    path.write_text(stiff)
    model = limbsim.load_model(path=path)
    engine = limbsim.StaticsEngine(model)
    assert engine.path == "mj_inverse" and "at rest" in engine.note
    per_posture = limbsim.PointLoadArray.downward(np.array([10.0, 20.0, 30.0, 40.0]))
    batch = engine.compute(POSTURES_RAD, [per_posture])
    for i, q in enumerate(POSTURES_RAD):
        _same(batch[i], engine.compute(q, [limbsim.downward_load(10.0 * (i + 1))]))
    # the spring is felt: the elbow's gravity-plus-spring torque differs from the springless arm's
    springless = limbsim.compute_statics(paper_arm, POSTURES_RAD)
    assert np.max(np.abs(batch.gravity_torque_Nm[:, 1] - springless.gravity_torque_Nm[:, 1])) > 1e-3


def test_generic_model_batch_equals_its_postures_and_the_paper_arm(paper_arm, generic) -> None:
    engine = limbsim.StaticsEngine(generic)
    assert engine.path == "generic"
    loads = [SiteLoad("hand_end", (0.0, 0.0, -30.0))]
    batch = engine.compute(POSTURES_RAD, loads)  # (N, Z) over generic.coordinate_names
    assert generic.coordinate_names == JOINTS
    assert batch.batched and len(batch) == len(POSTURES_RAD)
    assert batch.curves.active_force_N.shape == (len(POSTURES_RAD), len(generic.muscle_names))
    own = limbsim.compute_statics(paper_arm, POSTURES_RAD, [limbsim.downward_load(30.0)])
    for i, q in enumerate(POSTURES_RAD):
        one = engine.compute(dict(zip(JOINTS, q)), loads)
        _same(batch[i], one)
        np.testing.assert_array_equal(batch[i].curves.passive_force_N, one.curves.passive_force_N)
        np.testing.assert_allclose(batch.moment_arms_m[i], own.moment_arms_m[i], rtol=0, atol=ROW_TOL)
        np.testing.assert_allclose(batch.required_torque_Nm[i], own.required_torque_Nm[i], rtol=0,
                                   atol=ROW_TOL)


def test_the_residual_and_the_paper_system_work_on_batches(paper_arm) -> None:
    st = limbsim.compute_statics(paper_arm, POSTURES_RAD, [limbsim.downward_load(5.0)])
    forces = np.random.default_rng(3).uniform(0, 100, (len(POSTURES_RAD), paper_arm.n_muscles))
    residual = st.residual_Nm(forces)
    for i in range(len(st)):
        np.testing.assert_allclose(residual[i], st[i].residual_Nm(forces[i]), rtol=0, atol=1e-12)
    A, load, b = st.paper_system(paper_arm.default_balanced)
    assert A.shape == (len(POSTURES_RAD), 2, paper_arm.n_muscles) and load.shape == b.shape == (4, 2)
    np.testing.assert_array_equal(st.moment_arm("BIClong", "elbow"), A[:, 0, paper_arm.muscle_names.index("BIClong")])


def test_statics_are_read_only_and_say_what_they_are(paper_arm) -> None:
    q = POSTURES_RAD[0].copy()
    one = limbsim.compute_statics(paper_arm, q)
    with pytest.raises(ValueError, match="read-only"):
        one.moment_arms_m[0, 0] = 1.0
    q[1] = 0.0  # the caller's array stays theirs
    assert one.angles_rad[1] == pytest.approx(np.pi / 2)
    with pytest.raises(TypeError, match="one posture have no length"):
        len(one)
    with pytest.raises(TypeError, match="cannot be indexed"):
        one[0]
    batch = limbsim.compute_statics(paper_arm, POSTURES_RAD)
    with pytest.raises(IndexError, match="outside the batch of 4 postures"):
        batch[4]


def test_bad_postures_name_the_row_and_the_expected_shape(paper_arm, generic) -> None:
    q = POSTURES_RAD.copy()
    q[2, 1] = 3.5
    with pytest.raises(ValueError, match=r"Posture 2: Joint angle elbow=3\.5"):
        limbsim.compute_statics(paper_arm, q)
    with pytest.raises(ValueError, match=r"Posture 2:"):
        limbsim.compute_statics(generic, q)
    with pytest.raises(ValueError, match=r"an \(N, 3\) array over model.coordinate_names; got shape \(4, 2\)"):
        limbsim.compute_statics(generic, q[:, :2])
    with pytest.raises(TypeError, match=r"PointLoad\(site, force_N\)"):  # the one load class
        limbsim.compute_statics(generic, {"elbow": 1.0}, [limbsim.BodyMoment("hand", (0, 0, 1.0))])
    with pytest.raises(ValueError, match="for one posture give PointLoad"):
        limbsim.compute_statics(paper_arm, POSTURES_RAD[0],
                                [limbsim.PointLoadArray.downward(np.array([1.0]))])
    with pytest.raises(TypeError, match="limbsim.load_model"):
        limbsim.StaticsEngine("upper_limb.xml")


def test_solve_posture_takes_any_model(paper_arm) -> None:
    q = POSTURES_RAD[1]
    balanced = ("elbow", "wrist")
    generic = load_musculoskeletal(str(paper_arm.path), balanced=list(balanced))
    own = limbsim.solve_posture(paper_arm, q, [limbsim.downward_load(10.0)], objective="F03",
                                bounds="physiological")
    other = limbsim.solve_posture(generic, dict(zip(JOINTS, q)),
                                  [SiteLoad("hand_end", (0.0, 0.0, -10.0))], objective="F03")
    assert own.balanced_joints == other.statics.joint_names == balanced  # each model's default
    assert own.success and other.success
    # the same arm and load: the same torques to supply (the forces differ by the muscle curves)
    np.testing.assert_allclose(other.statics.required_torque_Nm, own.statics.required_torque_Nm[1:],
                               rtol=0, atol=ROW_TOL)
    np.testing.assert_allclose(other.sharing.residual_Nm, 0.0, atol=1e-8)


@pytest.mark.parametrize("options", [dict(source="paper"), dict(shoulder_girdle=True),
                                     dict(forearm="neutral")], ids=["paper-routing", "girdle", "neutral"])
def test_the_joint_angle_fast_path_equals_the_general_path_on_every_arm(options) -> None:
    """The paper arm's batched statics (FastStatics) and its mj_inverse path (StaticsSolver) are
    optimisations of the one engine: on the arm's own Model, read through the general path that
    every MuJoCo model takes (musculoskeletal_statics), they give the same statics to round-off,
    helper joints, polynomial followers and moving girdle included."""
    from limbsim.statics.mechanics import StaticsSolver
    from limbsim.model.model import Model

    arm = limbsim.load_model(options.pop("source", None), **options)
    every = Model(arm.mj_model, source=arm.source, balanced=JOINTS)  # MuJoCo's reading alone
    assert every.package is None and every.coordinate_names == JOINTS
    rng = np.random.default_rng(7)
    lo, hi = arm.joint_ranges_rad.T
    postures = lo + (hi - lo) * rng.random((12, 3))
    fast = limbsim.compute_statics(arm, postures, [limbsim.downward_load(30.0)])
    reference = StaticsSolver(arm)
    general = limbsim.StaticsEngine(every)
    assert limbsim.StaticsEngine(arm).path == "batched" and general.path == "generic"
    for i, q in enumerate(postures):
        ref = reference.compute(q, [limbsim.downward_load(30.0)])
        gen = general.compute(dict(zip(JOINTS, q)), [SiteLoad("hand_end", (0.0, 0.0, -30.0))])
        for name in ("mtu_length_m", "moment_arms_m", "gravity_torque_Nm", "load_torque_Nm",
                     "required_torque_Nm"):
            np.testing.assert_allclose(getattr(fast[i], name), getattr(gen, name), rtol=0, atol=ROW_TOL,
                                       err_msg=f"{name} at posture {i}")
            np.testing.assert_allclose(getattr(ref, name), getattr(gen, name), rtol=0, atol=ROW_TOL,
                                       err_msg=f"{name} at posture {i} (mj_inverse path)")
