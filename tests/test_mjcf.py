"""Tests of the committed MJCF files and limbsim.models.paper_arm.mjcf_writer.

Order: the files are what the writer writes; their structure keeps the writer's promises
(bisector bodies, equalities, side sites, one muscle per tendon); the paper routing is the
paper's construction, checked geometrically; the files simulate cleanly in MuJoCo.
"""

from __future__ import annotations

import csv
import math
import re
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pytest

from limbsim.models.paper_arm import mjcf_writer
from limbsim.models.paper_arm.model import JOINT_NAMES

MJCF_DIR = Path(__file__).resolve().parents[1] / "mjcf"
FILES = {v: MJCF_DIR / mjcf_writer.FILE_NAMES[v] for v in mjcf_writer.VARIANTS}
ALL_FILES = {key: MJCF_DIR / name for key, name in mjcf_writer.FILES.items()}
PROXIMAL_BODY = {"shoulder": "shoulder_frame", "elbow": "arm", "wrist": "forearm"}
DISTAL_BODY = {"shoulder": "arm", "elbow": "forearm", "wrist": "hand"}
HELPERS = {"anatomical": (), "paper": JOINT_NAMES}  # the paper's bisector bodies

# Tolerances, each with its reason.
WRITTEN_DIGITS_ATOL_M = 1e-6  # the writer prints coordinates with 6 significant digits (%.6g):
                              # below 0.3 m that rounds each by at most 5e-7 m
SIM_STEPS = 200  # 0.4 s at the files' 2 ms timestep: the limb swings under gravity
BISECTOR_TRACKING_RAD = 5e-3  # the equality is soft (MuJoCo's default solref, 0.02 s time
                              # constant): while the limb swings the helper lags by ~4e-4 rad;
                              # starting 0.5 rad off it must have converged to within this


def _id(m: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(m, kind, name)
    assert i >= 0, name
    return i


@pytest.fixture(scope="module", params=mjcf_writer.VARIANTS)
def variant(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def raw(variant: str) -> mujoco.MjModel:
    """The committed file compiled as a viewer would: constraints on, nothing changed."""
    return mujoco.MjModel.from_xml_path(str(FILES[variant]))


# --- the files are the writer's output --------------------------------------------------------


@pytest.mark.parametrize("key", list(ALL_FILES), ids=lambda k: ALL_FILES[k].stem)
def test_committed_file_equals_the_writer_output(key: tuple[str, str, bool]) -> None:
    variant, forearm, girdle = key
    written = mjcf_writer.build_mjcf(variant, forearm=forearm, shoulder_girdle=girdle)
    assert ALL_FILES[key].read_text() == written, (
        f"{ALL_FILES[key].name} is stale; regenerate it with `python -m limbsim.models.paper_arm.mjcf_writer`.")


def test_build_mjcf_rejects_an_unknown_forearm_pose() -> None:
    with pytest.raises(ValueError, match=r"Unknown forearm pose 'pronated'.*supinated, neutral"):
        mjcf_writer.build_mjcf("anatomical", forearm="pronated")


def test_build_mjcf_rejects_an_unknown_variant() -> None:
    with pytest.raises(ValueError, match=r"Unknown model variant 'opensim'.*anatomical, paper"):
        mjcf_writer.build_mjcf("opensim")


def test_main_writes_both_files_into_the_given_directory(tmp_path: Path, monkeypatch,
                                                         capsys) -> None:
    monkeypatch.setattr(mjcf_writer, "build_mjcf", lambda v, forearm, shoulder_girdle:
                        f"<mujoco model='{v}_{forearm}_{shoulder_girdle}'/>\n")
    assert mjcf_writer.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for (v, forearm, girdle), name in mjcf_writer.FILES.items():
        assert (tmp_path / name).read_text() == f"<mujoco model='{v}_{forearm}_{girdle}'/>\n"
        assert f"wrote {tmp_path / name}" in out


# --- structure -------------------------------------------------------------------------------


def test_units_gravity_and_contacts(variant: str, raw: mujoco.MjModel) -> None:
    text = FILES[variant].read_text()
    assert '<compiler angle="radian"' in text
    np.testing.assert_array_equal(raw.opt.gravity, [0.0, 0.0, -9.81])
    assert raw.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def _bisector_cases():
    for v in mjcf_writer.VARIANTS:
        for joint in HELPERS[v]:
            yield pytest.param(v, joint, id=f"{v}-{joint}")


@pytest.mark.parametrize("v, joint", list(_bisector_cases()))
def test_bisector_body_is_a_child_of_the_proximal_segment_at_the_joint(v: str, joint: str) -> None:
    """mjcf_writer's promise: a body at the joint centre, child of the proximal segment."""
    m = mujoco.MjModel.from_xml_path(str(FILES[v]))
    helper = _id(m, mujoco.mjtObj.mjOBJ_BODY, f"{joint}_bisector")
    distal = _id(m, mujoco.mjtObj.mjOBJ_BODY, DISTAL_BODY[joint])
    assert m.body_parentid[helper] == _id(m, mujoco.mjtObj.mjOBJ_BODY, PROXIMAL_BODY[joint])
    assert m.body_parentid[helper] == m.body_parentid[distal]
    np.testing.assert_array_equal(m.body_pos[helper], m.body_pos[distal])


def test_bisector_joints_have_half_ranges_and_a_half_angle_equality() -> None:
    m = mujoco.MjModel.from_xml_path(str(FILES["paper"]))
    helpers = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)
               if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i).endswith("_bisector")]
    assert tuple(h.removesuffix("_bisector") for h in helpers) == HELPERS["paper"]
    assert m.neq == len(helpers)
    for h in helpers:
        joint = h.removesuffix("_bisector")
        hid = _id(m, mujoco.mjtObj.mjOBJ_JOINT, h)
        jid = _id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
        np.testing.assert_allclose(m.jnt_range[hid], 0.5 * m.jnt_range[jid], rtol=1e-11)
        np.testing.assert_array_equal(m.jnt_axis[hid], m.jnt_axis[jid])
        eq = [e for e in range(m.neq) if m.eq_obj1id[e] == hid]
        assert len(eq) == 1
        e = eq[0]
        assert m.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT
        assert m.eq_obj2id[e] == jid
        np.testing.assert_array_equal(m.eq_data[e, :5], [0.0, 0.5, 0.0, 0.0, 0.0])  # q_h = q/2


def _reference_joint(pose: str, name: str) -> np.ndarray:
    text = resources.files("limbsim.models.paper_arm.data").joinpath("segments.csv").read_text()
    table = list(csv.DictReader(ln for ln in text.splitlines() if ln and not ln.startswith("#")))
    row = next(r for r in table if r["pose"] == pose and r["distal_point"] == name)
    return np.array([float(row[k]) for k in ("distal_x_m", "distal_y_m", "distal_z_m")])


@pytest.mark.parametrize("forearm", ["supinated", "neutral"])
def test_anatomical_wrist_is_two_hinges_split_half_and_half(forearm: str) -> None:
    """The proximal carpal row turns through half the wrist angle about the radiocarpal centre,
    the hand through the other half about the midcarpal centre (the reference's 50/50 split),
    and the hand's total turn is the wrist angle."""
    m = mujoco.MjModel.from_xml_path(str(ALL_FILES[("anatomical", forearm, False)]))
    forearm_b = _id(m, mujoco.mjtObj.mjOBJ_BODY, "forearm")
    row = _id(m, mujoco.mjtObj.mjOBJ_BODY, "proximal_row")
    hand = _id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
    assert m.body_parentid[row] == forearm_b and m.body_parentid[hand] == row
    np.testing.assert_allclose(m.body_pos[row], _reference_joint(forearm, "wrist_centre_radiocarpal"),
                               atol=WRITTEN_DIGITS_ATOL_M)
    np.testing.assert_allclose(m.body_pos[hand], _reference_joint(forearm, "midcarpal_centre"),
                               atol=WRITTEN_DIGITS_ATOL_M)
    coef = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.eq_obj1id[e]):
            (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, m.eq_obj2id[e]), m.eq_data[e, :5].tolist())
            for e in range(m.neq) if m.jnt_type[m.eq_obj1id[e]] == mujoco.mjtJoint.mjJNT_HINGE}
    assert coef == {"wrist_bisector": ("wrist", [0.0, 0.5, 0.0, 0.0, 0.0]),
                    "wrist_midcarpal": ("wrist", [0.0, -0.5, 0.0, 0.0, 0.0])}
    d = mujoco.MjData(m)
    q = 0.8
    d.qpos[m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, "wrist")]] = q
    d.qpos[m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, "wrist_bisector")]] = q / 2
    d.qpos[m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, "wrist_midcarpal")]] = -q / 2
    mujoco.mj_kinematics(m, d)
    xmat = lambda b: d.xmat[b].reshape(3, 3)  # noqa: E731

    def about(axis: np.ndarray, phi: float) -> np.ndarray:  # Rodrigues
        a = axis / np.linalg.norm(axis)
        k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        return np.eye(3) + math.sin(phi) * k + (1.0 - math.cos(phi)) * k @ k

    rc_axis = m.jnt_axis[_id(m, mujoco.mjtObj.mjOBJ_JOINT, "wrist_bisector")]
    mc_axis = m.jnt_axis[_id(m, mujoco.mjtObj.mjOBJ_JOINT, "wrist")]
    np.testing.assert_array_equal(mc_axis, m.jnt_axis[_id(m, mujoco.mjtObj.mjOBJ_JOINT,
                                                            "wrist_midcarpal")])
    # the carpal row turns q/2 about the radiocarpal axis, the hand q/2 more about the midcarpal
    np.testing.assert_allclose(xmat(forearm_b).T @ xmat(row), about(rc_axis, q / 2), atol=1e-12)
    np.testing.assert_allclose(xmat(row).T @ xmat(hand), about(mc_axis, q / 2), atol=1e-12)
    # both axes are within 12 deg of -Y (palmar flexion positive), the sum within 2 deg
    for axis in (rc_axis, mc_axis, rc_axis + mc_axis):
        assert axis @ [0.0, -1.0, 0.0] / np.linalg.norm(axis) > math.cos(math.radians(
            12.0 if axis is not rc_axis + mc_axis else 2.0))
    # the hand turns about the midcarpal centre, which turns about the radiocarpal one
    radiocarpal = d.xpos[row].copy()
    midcarpal = d.xpos[hand].copy()
    d.qpos[:] = 0.0
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(np.linalg.norm(midcarpal - radiocarpal),
                               np.linalg.norm(d.xpos[hand] - d.xpos[row]), atol=1e-12)
    assert np.linalg.norm(midcarpal - d.xpos[hand]) > 1e-3  # the midcarpal centre moved


def _muscle_rows() -> list[dict[str, str]]:
    text = resources.files("limbsim.models.paper_arm.data").joinpath("muscles.csv").read_text()
    return list(csv.DictReader(ln for ln in text.splitlines() if ln and not ln.startswith("#")))


def test_one_muscle_per_tendon_with_the_tables_force(raw: mujoco.MjModel) -> None:
    m = raw
    rows = _muscle_rows()
    assert m.ntendon == m.nu == len(rows)
    for i, row in enumerate(rows):
        name = row["name"]
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) == name
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON
        assert m.actuator_trnid[i, 0] == _id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        assert m.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_MUSCLE
        assert m.actuator_gainprm[i, 2] == float(row["fmax_N"])  # gainprm[2]: peak force, N
        lo, hi = m.actuator_lengthrange[i]
        assert 0.0 < lo < hi  # filled in by the writer's sweep, not the (0, 1) placeholder
        assert hi != 1.0


def test_side_sites_lie_outside_their_wrap_surfaces(raw: mujoco.MjModel) -> None:
    """A side site inside the surface switches MuJoCo to 'inside' wrapping; none may be."""
    m = raw
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    wraps = [g for g in range(m.ngeom)
             if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "").endswith("_wrap")]
    for g in wraps:
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g).removesuffix("_wrap")
        side = d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE, f"{name}_side")] - d.geom_xpos[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
            side = side - (side @ axis) * axis
        assert np.linalg.norm(side) > m.geom_size[g, 0], name
    geom_wraps = [w for w in range(m.nwrap) if int(m.wrap_type[w]) in (
        int(mujoco.mjtWrap.mjWRAP_CYLINDER), int(mujoco.mjtWrap.mjWRAP_SPHERE))]
    assert {int(m.wrap_objid[w]) for w in geom_wraps} == set(wraps)  # every surface is used
    for w in geom_wraps:  # wrap_prm holds the side site's id
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, m.wrap_objid[w]).removesuffix("_wrap")
        assert int(m.wrap_prm[w]) == _id(m, mujoco.mjtObj.mjOBJ_SITE, f"{name}_side")


def _path_sites(m: mujoco.MjModel, tendon: int) -> list[int]:
    adr, num = m.tendon_adr[tendon], m.tendon_num[tendon]
    return [int(m.wrap_objid[w]) for w in range(adr, adr + num)
            if int(m.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_SITE)]


def test_paper_strings_cross_the_wrist_through_one_special_point() -> None:
    m = mujoco.MjModel.from_xml_path(str(FILES["paper"]))
    wrist_helper = _id(m, mujoco.mjtObj.mjOBJ_BODY, "wrist_bisector")
    for row in _muscle_rows():
        t = _id(m, mujoco.mjtObj.mjOBJ_TENDON, row["name"])
        on_helper = [s for s in _path_sites(m, t) if m.site_bodyid[s] == wrist_helper]
        crossing = "wrist" in row["joints_crossed"].split(";")
        assert len(on_helper) <= (1 if crossing else 0), row["name"]


def test_anatomical_wrist_strings_pass_the_carpal_row() -> None:
    """Every string that crosses the wrist touches the proximal carpal row: a via point on it
    (the reference's carpal rings) or one of its wrapping cylinders (the carpal ellipsoids);
    ECU, whose reference ring is on the distal radius, passes via points there instead."""
    m = mujoco.MjModel.from_xml_path(str(FILES["anatomical"]))
    row_body = _id(m, mujoco.mjtObj.mjOBJ_BODY, "proximal_row")
    for row in _muscle_rows():
        t = _id(m, mujoco.mjtObj.mjOBJ_TENDON, row["name"])
        adr, num = m.tendon_adr[t], m.tendon_num[t]
        on_row = [w for w in range(adr, adr + num)
                  if (int(m.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_SITE)
                      and m.site_bodyid[m.wrap_objid[w]] == row_body)
                  or (int(m.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_CYLINDER)
                      and m.geom_bodyid[m.wrap_objid[w]] == row_body)]
        crossing = "wrist" in row["joints_crossed"].split(";")
        if row["name"] == "ECU":
            names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in _path_sites(m, t)]
            assert [n for n in names if "_ECU_ring" in n] == ["ECU_ECU_ring1", "ECU_ECU_ring2"]
            continue
        assert bool(on_row) == crossing, row["name"]


# --- the paper's construction, checked geometrically ------------------------------------------


def test_paper_special_points_are_where_the_straight_line_crosses_the_joint_plane() -> None:
    """Initial posture: a string's special point at joint j lies on its straight origin-insertion
    segment and on the plane z = z_j through the joint centre; where that segment does not reach
    the plane, there is no point and the file says so in a comment."""
    m = mujoco.MjModel.from_xml_path(str(FILES["paper"]))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    text = FILES["paper"].read_text()
    centre = {j: d.xpos[_id(m, mujoco.mjtObj.mjOBJ_BODY, DISTAL_BODY[j])] for j in JOINT_NAMES}
    n_points = 0
    for row in _muscle_rows():
        name = row["name"]
        sites = _path_sites(m, _id(m, mujoco.mjtObj.mjOBJ_TENDON, name))
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in sites]
        assert names[0] == f"{name}_origin" and names[-1] == f"{name}_insertion"
        o, i = d.site_xpos[sites[0]], d.site_xpos[sites[-1]]
        crossed = [j for j in JOINT_NAMES if j in row["joints_crossed"].split(";")]
        specials = [j for j in crossed if f"{name}_{j}_special" in names]
        assert names[1:-1] == [f"{name}_{j}_special" for j in specials]  # in joint order
        comment = re.search(rf'<spatial name="{name}"[^>]*>(.*)', text).group(1)
        for j in crossed:
            z = centre[j][2]
            if j not in specials:
                assert (o[2] - z) * (i[2] - z) > 0  # both ends on one side of the plane
                assert f"{j}: origin-insertion line does not cross the joint plane" in comment
                continue
            p = d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE, f"{name}_{j}_special")]
            assert p[2] == pytest.approx(z, abs=WRITTEN_DIGITS_ATOL_M)
            t = (o[2] - p[2]) / (o[2] - i[2])
            assert 0.0 <= t <= 1.0
            np.testing.assert_allclose(p, o + t * (i - o), rtol=0, atol=WRITTEN_DIGITS_ATOL_M)
            n_points += 1
    assert n_points >= 30  # most strings cross at least one plane: the check is not vacuous


# --- simulation -------------------------------------------------------------------------------


def _warnings(d: mujoco.MjData) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning))
            if d.warning[i].number}


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0), (0.5, 1.0, 0.3), (2.5, 2.4, -1.0)])
def test_files_simulate_without_warnings(raw: mujoco.MjModel, q) -> None:
    m = raw
    d = mujoco.MjData(m)
    for k, joint in enumerate(JOINT_NAMES):
        d.qpos[m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]] = q[k]
    for e in range(m.neq):  # helpers where their equality puts them
        d.qpos[m.jnt_qposadr[m.eq_obj1id[e]]] = (m.eq_data[e, 1]
                                                 * d.qpos[m.jnt_qposadr[m.eq_obj2id[e]]])
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    assert _warnings(d) == {}
    for _ in range(SIM_STEPS):
        mujoco.mj_step(m, d)
    assert _warnings(d) == {}
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert np.all(np.isfinite(d.ten_length))


def test_bisectors_follow_half_the_angle_in_simulation(variant: str, raw: mujoco.MjModel) -> None:
    """Start every helper at 0 with its joint at q: the equality pulls it to q/2 and holds it
    there while the limb swings."""
    m = raw
    d = mujoco.MjData(m)
    q = (0.5, 1.0, 0.3)
    for k, joint in enumerate(JOINT_NAMES):
        d.qpos[m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]] = q[k]
    for _ in range(SIM_STEPS):
        mujoco.mj_step(m, d)
    assert _warnings(d) == {}
    assert m.neq >= 2
    for e in range(m.neq):
        qj = d.qpos[m.jnt_qposadr[m.eq_obj2id[e]]]
        qh = d.qpos[m.jnt_qposadr[m.eq_obj1id[e]]]
        assert qh == pytest.approx(m.eq_data[e, 1] * qj, abs=BISECTOR_TRACKING_RAD), e
    moved = d.qpos[m.jnt_qposadr[_id(m, mujoco.mjtObj.mjOBJ_JOINT, "shoulder")]]
    assert abs(moved - q[0]) > 0.1  # rad: the limb did swing; tracking was tested in motion
