"""Tests of limbsim.statics.statics_model: the statics-only MuJoCo model equals the full model in every
number statics reads, honours edits of the loaded model, and falls back to the full model
(exact, slower) when it cannot be built."""

from __future__ import annotations

import logging
import re
import shutil

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim.statics.batched import FastStatics, PointLoadArray
from limbsim.statics.mechanics import StaticsSolver, downward_load
from limbsim.statics.statics_model import (BIAS_CHECK_TOL_NM, JACOBIAN_CHECK_TOL, LENGTH_CHECK_TOL_M,
                                   probe_postures, statics_model)

STATICS_TOL = 1e-12  # m, N·m: FastStatics on the statics model against StaticsSolver on the full
RANDOM_POSTURES = 200  # away from the probes the constructor checks


def random_postures(model, n=RANDOM_POSTURES, seed=7):
    lo, hi = model.joint_ranges_rad.T
    return lo + (hi - lo) * np.random.default_rng(seed).random((n, 3))


def at_rest(m, d, qpos):
    d.qpos[:] = qpos
    d.qvel[:] = 0.0
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_tendon(m, d)
    mujoco.mj_rne(m, d, 0, d.qfrc_bias)
    jac = np.zeros((m.ntendon, m.nv))
    mujoco.mju_sparse2dense(jac, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
    return d.ten_length.copy(), jac, d.qfrc_bias.copy()


def assert_equal_to_full(model, sm, postures):
    full, red = model.mj_model, sm.mj_model
    d_full, d_red = mujoco.MjData(full), mujoco.MjData(red)
    for q in postures:
        qpos = model.qpos_of(q)
        length, jac, bias = at_rest(full, d_full, qpos)
        length_r, jac_r, bias_r = at_rest(red, d_red, qpos)
        np.testing.assert_allclose(length_r + sm.length_offset_m, length, rtol=0,
                                   atol=LENGTH_CHECK_TOL_M)
        np.testing.assert_allclose(jac_r, jac, rtol=0, atol=JACOBIAN_CHECK_TOL)
        np.testing.assert_allclose(bias_r, bias, rtol=0, atol=BIAS_CHECK_TOL_NM)


@pytest.mark.parametrize("variant", ["anatomical", "paper"])
@pytest.mark.parametrize("com", ["midpoint", "reference"])
def test_statics_model_equals_full_model_away_from_the_probes(variant, com):
    model = limbsim.load_model(variant, centre_of_mass=com)
    sm = statics_model(model)
    assert sm.reduced, sm.note
    assert sm.note == ""
    assert sm.mj_model.nu == 0
    assert sm.removed_sites > 0 and sm.removed_geoms > 0
    assert sm.mj_model.nsite == model.mj_model.nsite - sm.removed_sites
    assert sm.mj_model.nwrap == model.mj_model.nwrap - sm.removed_path_points
    assert_equal_to_full(model, sm, random_postures(model))


def test_anatomical_paths_lose_the_via_points_fixed_in_one_body():
    """BIClong runs p0 p1 (scapula) p2..p7 (humerus) wrap p8 p9 (radius): of each same-body
    run only the point next to the other body or to the wrap is kept."""
    model = limbsim.load_model()
    sm = statics_model(model)
    m = sm.mj_model
    t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "BIClong")
    path = []
    for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
        kind = mujoco.mjtObj.mjOBJ_SITE if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE \
            else mujoco.mjtObj.mjOBJ_GEOM
        path.append(mujoco.mj_id2name(m, kind, m.wrap_objid[w]))
    assert path == ["BIClong_p1", "BIClong_p2", "BIClong_p7", "Elbow_BIC_BRD_wrap",
                    "BIClong_p8"]
    # the offset is the length of the left-out segments, a positive constant
    assert sm.length_offset_m[model.muscle_index("BIClong")] > 0
    assert sm.removed_path_points == 81
    assert np.all(sm.length_offset_m >= -LENGTH_CHECK_TOL_M)


COPIED_FIELDS = ("body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass", "body_inertia",
                 "body_gravcomp", "jnt_pos", "jnt_axis", "site_pos", "site_quat", "geom_pos",
                 "geom_quat", "geom_size", "tendon_adr", "tendon_num", "wrap_type", "wrap_objid")


def test_the_loaded_model_is_left_as_it_was():
    """Numbers flow from the loaded model to the statics model, never back: an edit made after
    loading survives, and nothing else changes."""
    model = limbsim.load_model()
    m = model.mj_model
    m.body_mass[model.body_id("hand")] *= 1.5
    before = {f: getattr(m, f).copy() for f in COPIED_FIELDS}
    gravity, flags = m.opt.gravity.copy(), m.opt.disableflags
    sm = statics_model(model)
    assert sm.reduced and sm.mj_model is not m
    for f, value in before.items():
        np.testing.assert_array_equal(getattr(m, f), value, err_msg=f)
    np.testing.assert_array_equal(m.opt.gravity, gravity)
    assert m.opt.disableflags == flags
    assert sm.mj_model.body_mass[model.body_id("hand")] == m.body_mass[model.body_id("hand")]


def test_edits_of_the_loaded_model_are_honoured():
    """A via point moved on a segment that crosses a joint, and a heavier hand, after loading:
    FastStatics (statics model) still equals StaticsSolver (the edited full model)."""
    model = limbsim.load_model()
    m = model.mj_model
    moved = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "BRD_p0")
    fixed_run = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "BIClong_p4")  # left out
    m.site_pos[moved] += (0.004, -0.002, 0.003)
    m.site_pos[fixed_run] += (0.003, 0.0, 0.0)
    m.body_mass[model.body_id("hand")] *= 1.5
    sm = statics_model(model)
    assert sm.reduced, sm.note
    q = random_postures(model, 40)
    batch = FastStatics(model).compute(q, [PointLoadArray.downward(np.full(len(q), 20.0))])
    reference = StaticsSolver(model)
    for i in range(len(q)):
        ref = reference.compute(q[i], [downward_load(20.0)])
        got = batch[i]
        for name in ("mtu_length_m", "moment_arms_m", "gravity_torque_Nm", "required_torque_Nm"):
            np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=0,
                                       atol=STATICS_TOL, err_msg=f"{name} at posture {i}")


def test_a_missing_file_falls_back_to_the_full_model(tmp_path, caplog):
    path = tmp_path / "limb.xml"
    shutil.copy(limbsim.load_model().path, path)
    model = limbsim.load_model(path=path)
    path.unlink()
    with caplog.at_level(logging.INFO, logger="limbsim.statics.statics_model"):
        sm = statics_model(model)
    assert not sm.reduced
    assert "could not be re-read" in sm.note and str(path) in sm.note
    assert sm.note in caplog.text
    assert sm.mj_model.nwrap == model.mj_model.nwrap and sm.mj_model is not model.mj_model
    np.testing.assert_array_equal(sm.length_offset_m, 0.0)
    q = random_postures(model, 10)
    got = FastStatics(model).compute(q)
    ref = StaticsSolver(model)
    for i in range(len(q)):
        np.testing.assert_allclose(got[i].moment_arms_m, ref.compute(q[i]).moment_arms_m,
                                   rtol=0, atol=STATICS_TOL)


def test_a_file_changed_since_loading_falls_back_to_the_full_model(tmp_path):
    """The file now routes BRA without its wrapping cylinder: the probes catch the difference."""
    path = tmp_path / "limb.xml"
    shutil.copy(limbsim.load_model().path, path)
    model = limbsim.load_model(path=path)
    text = path.read_text()
    changed = text.replace('<geom geom="BRA_wrap" sidesite="BRA_side"/>', "", 1)
    assert changed != text
    path.write_text(changed)
    sm = statics_model(model)
    assert not sm.reduced
    assert "differs from the full model" in sm.note and "ten" in sm.note
    assert_equal_to_full(model, sm, random_postures(model, 10))


SHIPPED = limbsim.load_model().path.read_text()
PAPER = limbsim.load_model("paper").path.read_text()

EDITED_FILES = {
    # a string whose path is fixed in one body: its two ends are kept (no moment arm)
    "one-body tendon": re.sub(r'(<spatial name="BIClong" class="muscle">).*?(</spatial>)',
                              r'\1<site site="BIClong_p0"/><site site="BIClong_p1"/>\2',
                              SHIPPED, flags=re.S),
    # a keyframe with controls for the actuators the statics model leaves out
    "keyframe": SHIPPED.replace("</mujoco>", '<keyframe><key name="k" qpos="0 0 0 0" ctrl="'
                                + " ".join(["0"] * 23) + '"/></keyframe></mujoco>'),
    # sensors on a site and an actuator the statics model leaves out
    "sensors": SHIPPED.replace("</mujoco>", '<sensor><framepos objtype="site" objname='
                               '"hand_end"/><actuatorfrc actuator="BIClong"/></sensor></mujoco>'),
    # inertia from the geoms the statics model leaves out
    "inertia from geoms": re.sub(
        r'\s*<inertial pos="[^"]*" mass="(1\.9976|1\.3389|0\.582)"[^>]*/>', "",
        SHIPPED).replace('<compiler angle="radian" autolimits="true"/>',
                         '<compiler angle="radian" autolimits="true" inertiafromgeom="true"/>'),
    # a contact pair and an exclusion naming a bone the statics model leaves out
    "contact pair": SHIPPED.replace("</mujoco>", '<contact><pair geom1="arm_bone" geom2='
                                    '"hand_bone"/><exclude body1="arm" body2="hand"/>'
                                    '</contact></mujoco>'),
    # bodies without names: told apart by id, not by their (empty) names
    "unnamed segments": SHIPPED.replace('<body name="arm">', "<body>").replace(
        '<body name="forearm" ', "<body "),
    "unnamed bisectors (paper)": re.sub(r'<body name="(shoulder|elbow|wrist)_bisector"', "<body",
                                        PAPER),
}


@pytest.mark.parametrize("case", sorted(EDITED_FILES))
def test_other_model_files_get_an_exact_statics_model(tmp_path, case):
    text = EDITED_FILES[case]
    assert text not in (SHIPPED, PAPER), "the edit must change the file"
    path = tmp_path / "limb.xml"
    path.write_text(text)
    model = limbsim.load_model(path=path)
    sm = statics_model(model)
    assert sm.reduced, sm.note
    assert_equal_to_full(model, sm, random_postures(model, 40))


def test_probe_postures_lie_inside_the_ranges():
    model = limbsim.load_model()
    q = probe_postures(model)
    lo, hi = model.joint_ranges_rad.T
    assert q.shape == (16, 3)
    assert np.all(q > lo) and np.all(q < hi)
    assert len({tuple(r) for r in q.round(9)}) == len(q)


def test_module_docstring_example_prints_what_its_comments_say(capsys):
    doc = limbsim.statics.statics_model.__doc__
    lines = [line[4:] for line in doc.split("Example::\n\n", 1)[1].splitlines()
             if line.startswith("    ")]
    exec(compile("\n".join(lines), "statics_model docstring", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    promised = [line.split("# ", 1)[1] for line in lines if line.startswith("print(")]
    assert printed == promised
