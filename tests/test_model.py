"""Tests of limbsim.models.paper_arm.model: posture conventions, loading, names, COM options and bad input.

Order: the angle conventions (the paper's Table 2 by hand, then a round-trip property), the loaded
model against the MJCF text and the data tables, the centre-of-mass options, and every error a
user can provoke, each checked for the message that tells them what to fix.
"""

from __future__ import annotations

import csv
import math
import re
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import limbsim
from limbsim.statics.engine import compute_statics
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import arm_build
from limbsim.models.paper_arm.model import (ANGLE_TOLERANCE_RAD, JOINT_NAMES, SPECIFIC_TENSION_PA, CentreOfMass,
                                     ModelError, Variant, joint_to_segment_angles, load_model,
                                     segment_to_joint_angles)

MJCF_DIR = Path(__file__).resolve().parents[1] / "mjcf"
FILES = {"anatomical": MJCF_DIR / "upper_limb.xml", "paper": MJCF_DIR / "upper_limb_paper.xml"}
SEGMENTS = ("arm", "forearm", "hand")
G = 9.81  # m/s^2, the models' gravity

# Tolerances, each with its reason.
EXACT = 1e-15  # one addition or halving of numbers below ~3 rad: exact or one ulp
ROUND_TRIP_ATOL = 1e-12  # cumsum then diff of three angles up to ~10 rad: a few ulps of 10
XML_ATOL_M = 1e-12  # coordinates parsed from the same %g text by MuJoCo and by float()
TORQUE_ATOL_NM = 1e-10  # ~1-10 N·m from a dozen products: roundoff ~1e-14 N·m
HALF = 0.5  # the bisector turns through half its joint's angle


@pytest.fixture(scope="module", params=["anatomical", "paper"])
def model(request) -> Model:
    return load_model(request.param)


# --- angle conventions ----------------------------------------------------------------------


@pytest.mark.parametrize("segment, joint", [
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),  # position 1: hanging, palm forward
    ((0.0, math.pi / 2, math.pi / 2), (0.0, math.pi / 2, 0.0)),  # position 3: forearm and hand level
    ((math.pi / 2, math.pi / 2, math.pi / 2), (math.pi / 2, 0.0, 0.0)),  # position 4: arm level
    ((0.2, 0.5, 0.1), (0.2, 0.3, -0.4)),  # the hand turned back relative to the forearm
])
def test_segment_and_joint_angles_of_the_papers_table_2(segment, joint) -> None:
    np.testing.assert_allclose(segment_to_joint_angles(segment), joint, rtol=0, atol=EXACT)
    np.testing.assert_allclose(joint_to_segment_angles(joint), segment, rtol=0, atol=EXACT)


@settings(max_examples=50, deadline=None)
@given(hnp.arrays(float, st.tuples(st.integers(1, 4), st.just(3)),
                  elements=st.floats(-math.pi, math.pi)))
def test_angle_conversions_are_inverse_and_batched(angles: np.ndarray) -> None:
    joint = segment_to_joint_angles(angles)
    assert joint.shape == angles.shape
    np.testing.assert_allclose(joint_to_segment_angles(joint), angles, rtol=0,
                               atol=ROUND_TRIP_ATOL)
    np.testing.assert_allclose(segment_to_joint_angles(joint_to_segment_angles(angles)), angles,
                               rtol=0, atol=ROUND_TRIP_ATOL)
    # row by row equals the single-posture call
    for row_in, row_out in zip(angles, joint):
        np.testing.assert_array_equal(segment_to_joint_angles(row_in), row_out)


@pytest.mark.parametrize("bad", [(0.0, 1.0), (0.0, 1.0, 2.0, 3.0), 1.0, np.zeros((3, 2))])
def test_angle_conversions_reject_wrong_shapes(bad) -> None:
    shape = np.shape(bad)
    with pytest.raises(ValueError, match=re.escape(f"got {shape}")):
        segment_to_joint_angles(bad)
    with pytest.raises(ValueError, match=r"\(shoulder, elbow, wrist\)"):
        joint_to_segment_angles(bad)


# --- parsing options ------------------------------------------------------------------------


@pytest.mark.parametrize("text, expected", [("anatomical", Variant.ANATOMICAL),
                                            ("PAPER", Variant.PAPER),
                                            (Variant.PAPER, Variant.PAPER)])
def test_variant_parse(text, expected) -> None:
    assert Variant.parse(text) is expected


@pytest.mark.parametrize("text, expected", [("midpoint", CentreOfMass.MIDPOINT),
                                            ("Reference", CentreOfMass.REFERENCE),
                                            (CentreOfMass.REFERENCE, CentreOfMass.REFERENCE)])
def test_centre_of_mass_parse(text, expected) -> None:
    assert CentreOfMass.parse(text) is expected


def test_unknown_variant_lists_the_choices() -> None:
    with pytest.raises(ValueError, match=r"Unknown model variant 'opensim'.*anatomical, paper"):
        load_model("opensim")


def test_unknown_centre_of_mass_option_lists_the_choices() -> None:
    with pytest.raises(ValueError, match=r"'proximal'.*midpoint, reference"):
        load_model(centre_of_mass="proximal")


# --- the loaded model against the MJCF text and the tables ----------------------------------


def _muscle_table() -> dict[str, dict[str, str]]:
    text = resources.files("limbsim.models.paper_arm.data").joinpath("muscles.csv").read_text()
    return {r["name"]: r for r in csv.DictReader(
        ln for ln in text.splitlines() if ln and not ln.startswith("#"))}


def test_default_model_is_the_shipped_anatomical_file() -> None:
    m = load_model()
    assert arm_build(m).variant is Variant.ANATOMICAL and arm_build(m).centre_of_mass is CentreOfMass.MIDPOINT
    assert m.path.resolve() == FILES["anatomical"].resolve()
    assert load_model("paper").path.resolve() == FILES["paper"].resolve()


def test_names_come_from_the_mjcf(model: Model) -> None:
    root = ET.parse(model.path).getroot()
    assert model.joint_names == JOINT_NAMES == ("shoulder", "elbow", "wrist")
    assert model.muscle_names == tuple(e.get("name") for e in root.iter("muscle"))
    assert model.muscle_names == tuple(e.get("name") for e in root.find("tendon"))
    assert set(model.site_names) == {e.get("name") for e in root.find("worldbody").iter("site")}
    assert model.n_muscles == 23
    assert model.load_sites == ("hand_end", "hand_com", "wrist_centre", "forearm_com",
                                "elbow_centre", "arm_com")


def test_muscle_parameters_come_from_the_mjcf_and_the_table(model: Model) -> None:
    root = ET.parse(model.path).getroot()
    fmax = {e.get("name"): float(e.get("force")) for e in root.iter("muscle")}
    numeric = {e.get("name"): e.get("data") for e in root.iter("numeric")}
    table = _muscle_table()
    p = model.muscle_parameters
    assert p.names == model.muscle_names
    for i, name in enumerate(model.muscle_names):
        assert p.fmax_N[i] == fmax[name] == float(table[name]["fmax_N"])
        assert p.optimal_fibre_length_m[i] == float(table[name]["optimal_fibre_length_m"])
        # the routing's own slack length from <custom>, else the table's
        slack = float(numeric.get(f"tendon_slack_length_{name}",
                                  table[name]["tendon_slack_length_m"]))
        assert p.tendon_slack_length_m[i] == slack
        assert p.pennation_rad[i] == float(table[name]["pennation_rad"])
    np.testing.assert_allclose(p.pcsa_m2, p.fmax_N / SPECIFIC_TENSION_PA, rtol=1e-15)


def test_joint_ranges_are_the_anatomical_ranges(model: Model) -> None:
    np.testing.assert_allclose(np.degrees(model.joint_ranges_rad),
                               [[-60.0, 180.0], [0.0, 150.0], [-70.0, 80.0]], rtol=0, atol=1e-9)


def test_statics_flags_are_set(model: Model) -> None:
    flags = model.mj_model.opt.disableflags
    assert flags & mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    assert flags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_coupling_maps_joint_rates_to_every_hinge(model: Model) -> None:
    """Each joint's own hinge at 1; the paper's bisectors at 1/2; the anatomical wrist's
    proximal carpal row (wrist_bisector) at 1/2 and its midcarpal take-back at -1/2."""
    m = model.mj_model
    helpers = {"anatomical": {"wrist_bisector": ("wrist", HALF),
                              "wrist_midcarpal": ("wrist", -HALF)},
               "paper": {f"{j}_bisector": (j, HALF) for j in JOINT_NAMES}}[arm_build(model).variant.value]
    expected = np.zeros((m.nv, 3))
    for k, joint in enumerate(JOINT_NAMES):
        expected[m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)], k] = 1.0
    for hinge, (joint, fraction) in helpers.items():
        hid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, hinge)
        expected[m.jnt_dofadr[hid], JOINT_NAMES.index(joint)] = fraction
    np.testing.assert_array_equal(model.coupling, expected)  # FPL's slide row: 0 (a follower)
    assert model.coupling.shape == (m.nv, 3)
    assert m.nq == m.nv == 3 + len(helpers) + len(model.followers)


def test_qpos_puts_each_helper_at_its_fraction_of_its_joint(model: Model) -> None:
    m = model.mj_model
    q = np.array([1.1, 0.7, -0.5])
    qpos = model.qpos(q)
    assert qpos.shape == (m.nq,)
    for k, joint in enumerate(JOINT_NAMES):
        assert qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)]] == q[k]
    for e in range(m.neq):  # each helper at its joint equality's polynomial of its joint
        follower, driver = m.jnt_qposadr[m.eq_obj1id[e]], m.jnt_qposadr[m.eq_obj2id[e]]
        assert qpos[follower] == pytest.approx(
            np.polynomial.polynomial.polyval(qpos[driver], m.eq_data[e, :5]), abs=1e-15)


def test_a_coupling_to_a_non_joint_is_a_model_error(tmp_path: Path) -> None:
    text = FILES["anatomical"].read_text().replace(
        'joint1="wrist_midcarpal" joint2="wrist"', 'joint1="wrist_midcarpal" joint2="wrist_bisector"')
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(ModelError, match=r"couples joint 'wrist_midcarpal' to 'wrist_bisector'"):
        load_model(path=path)


PROXIMAL_BODY = {"shoulder": "shoulder_frame", "elbow": "arm", "wrist": "forearm"}
DISTAL_BODY = {"shoulder": "arm", "elbow": "forearm", "wrist": "hand"}


def _bisector_cases():
    for variant, joints in (("paper", JOINT_NAMES),):
        for joint in joints:
            yield pytest.param(variant, joint, id=f"{variant}-{joint}")


@pytest.mark.parametrize("variant, joint", list(_bisector_cases()))
def test_bisector_bodies_turn_through_half_the_joint_angle(variant: str, joint: str) -> None:
    """In the world: the helper frame is the proximal segment's frame turned by half the joint
    angle about -Y, at the joint centre, so its special points stay on the bisector of the
    angle between the segments (the paper, Sec. 2.3)."""
    model = load_model(variant)
    m = model.mj_model
    d = mujoco.MjData(m)
    q = np.array([1.1, 0.7, -0.5])
    d.qpos[:] = model.qpos(q)
    mujoco.mj_kinematics(m, d)
    body = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)  # noqa: E731
    hid = body(f"{joint}_bisector")
    proximal = d.xmat[body(PROXIMAL_BODY[joint])].reshape(3, 3)
    rel = proximal.T @ d.xmat[hid].reshape(3, 3)  # rotation by q/2 about -Y: [[c,0,-s],..,[s,0,c]]
    np.testing.assert_allclose(rel[1], [0.0, 1.0, 0.0], rtol=0, atol=1e-12)
    half = q[JOINT_NAMES.index(joint)] * HALF
    assert math.atan2(rel[2, 0], rel[0, 0]) == pytest.approx(half, abs=1e-12)
    np.testing.assert_allclose(d.xpos[hid], d.xpos[body(DISTAL_BODY[joint])], rtol=0,
                               atol=1e-12)  # at the joint centre


# --- centre-of-mass options -------------------------------------------------------------------


def _xml_segment_geometry(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """From the MJCF text: each segment's proximal and distal joint centres (child joint centre
    or hand end) and its reference COM from <custom>, all in the segment body's frame (the
    anatomical hand's origin is the midcarpal centre, so its wrist centre is not at 0)."""
    root = ET.parse(path).getroot()
    vec = lambda s: np.array([float(v) for v in s.split()])  # noqa: E731
    bodies = {b.get("name"): b for b in root.iter("body")}
    sites = {s.get("name"): s for s in root.iter("site")}
    numeric = {n.get("name"): n for n in root.iter("numeric")}
    row = bodies.get("proximal_row")
    wrist = vec(row.get("pos")) if row is not None else vec(bodies["hand"].get("pos"))
    hand_origin = vec(bodies["hand"].get("pos")) if row is not None else np.zeros(3)
    distal = {"arm": vec(bodies["forearm"].get("pos")), "forearm": wrist,
              "hand": vec(sites["hand_end"].get("pos"))}
    proximal = {"arm": np.zeros(3), "forearm": np.zeros(3), "hand": -hand_origin}
    return {s: {"distal": distal[s], "proximal": proximal[s],
                "midpoint": HALF * (proximal[s] + distal[s]),
                "reference": vec(numeric[f"reference_com_{s}"].get("data"))}
            for s in SEGMENTS}


def test_midpoint_com_is_half_way_between_joint_centres(model: Model) -> None:
    m = model.mj_model
    geo = _xml_segment_geometry(model.path)
    for s in SEGMENTS:
        bid = model.body_id(s)
        np.testing.assert_allclose(m.body_ipos[bid], geo[s]["midpoint"], rtol=0,
                                   atol=XML_ATOL_M)
        np.testing.assert_array_equal(m.site_pos[model.site_id(f"{s}_com")], m.body_ipos[bid])


@pytest.mark.parametrize("variant", ["anatomical", "paper"])
def test_reference_com_takes_the_custom_numeric_values(variant: str) -> None:
    ref = load_model(variant, centre_of_mass="reference")
    assert arm_build(ref).centre_of_mass is CentreOfMass.REFERENCE
    geo = _xml_segment_geometry(ref.path)
    for s in SEGMENTS:
        bid = ref.body_id(s)
        np.testing.assert_allclose(ref.mj_model.body_ipos[bid], geo[s]["reference"], rtol=0,
                                   atol=XML_ATOL_M)
        np.testing.assert_array_equal(ref.mj_model.site_pos[ref.site_id(f"{s}_com")],
                                      ref.mj_model.body_ipos[bid])
    # a model loaded before or after keeps its own (midpoint) COMs
    mid = load_model(variant)
    np.testing.assert_allclose(mid.mj_model.body_ipos[mid.body_id("arm")],
                               HALF * geo["arm"]["distal"], rtol=0, atol=XML_ATOL_M)


def _rot_minus_y(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


@pytest.mark.parametrize("q", [(0.0, math.pi / 2, 0.0), (0.4, 1.0, -0.6), (2.0, 0.3, 0.9)])
def test_reference_com_changes_gravity_by_the_moved_weights(q) -> None:
    """Moving segment s's COM by delta (segment frame) changes the generalised gravity force of
    every hinge that moves s by ((R_s delta) x m_s g) . axis (world axis of the hinge), summed
    through the coupling: -g m_s (R_s delta)_x for a hinge about -Y."""
    mid = load_model("anatomical")
    ref = load_model("anatomical", centre_of_mass="reference")
    geo = _xml_segment_geometry(mid.path)
    m = mid.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = mid.qpos(np.array(q))
    mujoco.mj_kinematics(m, d)  # segment rotations and hinge axes only
    per_dof = np.zeros(m.nv)
    for s in SEGMENTS:
        b = mid.body_id(s)
        shift = d.xmat[b].reshape(3, 3) @ (geo[s]["reference"] - geo[s]["midpoint"])
        weight = np.array([0.0, 0.0, -G * m.body_mass[b]])
        for j in range(m.njnt):
            a = b
            while a not in (0, m.jnt_bodyid[j]):
                a = m.body_parentid[a]
            if a == m.jnt_bodyid[j]:  # hinge j moves segment s
                per_dof[m.jnt_dofadr[j]] += np.cross(shift, weight) @ d.xaxis[j]
    expected = mid.coupling_at(np.array(q)).T @ per_dof
    change = compute_statics(ref, q).gravity_torque_Nm - compute_statics(mid, q).gravity_torque_Nm
    np.testing.assert_allclose(change, expected, rtol=0, atol=TORQUE_ATOL_NM)
    assert np.max(np.abs(change)) > 0.01  # N·m: the option makes a visible difference
    # the arm turns about -Y: its part is the planar formula (the anatomical forearm turns
    # about the reference's oblique elbow axis, which the general formula above covers)
    segment_angles = joint_to_segment_angles(q)
    delta = geo["arm"]["reference"] - geo["arm"]["midpoint"]
    assert (_rot_minus_y(segment_angles[0]) @ delta)[0] == pytest.approx(
        (d.xmat[mid.body_id("arm")].reshape(3, 3) @ delta)[0], abs=1e-12)


# --- validation of angles -------------------------------------------------------------------


@pytest.mark.parametrize("q, joint", [((float("nan"), 0.0, 0.0), "shoulder"),
                                      ((0.0, float("inf"), 0.0), "elbow"),
                                      ((0.0, 0.0, -float("inf")), "wrist")])
def test_non_finite_angles_name_the_joint(model: Model, q, joint: str) -> None:
    with pytest.raises(ValueError, match=rf"Joint angle {joint}=.* is not a finite number"):
        model.check_joint_angles(q)
    with pytest.raises(ValueError, match=joint):
        model.qpos(q)


@pytest.mark.parametrize("q, pattern", [
    ((0.0, -0.1, 0.0), r"elbow=-0\.1 rad \(-5\.73 deg\).*\[0\.0000, 2\.6180\] rad"
                       r" \(\[0\.0, 150\.0\] deg\)"),
    ((3.2, 1.0, 0.0), r"shoulder=3\.2 rad.*\[-1\.0472, 3\.1416\] rad"),
    ((0.0, 1.0, 1.5), r"wrist=1\.5 rad \(85\.94 deg\).*\[-1\.2217, 1\.3963\] rad"),
])
def test_angles_outside_ranges_name_joint_value_and_range(model: Model, q, pattern) -> None:
    with pytest.raises(ValueError, match=pattern) as info:
        model.check_joint_angles(q)
    assert "segment_to_joint_angles" in str(info.value)  # the likely fix is named


def test_range_edges_are_inclusive_up_to_the_tolerance(model: Model) -> None:
    lo, hi = model.joint_ranges_rad[1]
    model.check_joint_angles((0.0, lo - 0.5 * ANGLE_TOLERANCE_RAD, 0.0))
    model.check_joint_angles((0.0, hi + 0.5 * ANGLE_TOLERANCE_RAD, 0.0))
    with pytest.raises(ValueError, match="elbow"):
        model.check_joint_angles((0.0, lo - 10 * ANGLE_TOLERANCE_RAD, 0.0))


@pytest.mark.parametrize("q", [(0.0, 1.0), (0.0, 1.0, 0.0, 0.0), [[0.0, 1.0, 0.0]], 0.5])
def test_angles_of_the_wrong_shape_say_expected_and_got(model: Model, q) -> None:
    with pytest.raises(ValueError, match=re.escape(f"need shape (3,) for (shoulder, elbow, wrist);"
                                                   f" got shape {np.shape(q)}")):
        model.check_joint_angles(q)


def test_check_joint_angles_returns_a_copy(model: Model) -> None:
    q = np.array([0.1, 0.2, 0.3])
    out = model.check_joint_angles(q)
    out[0] = 9.0
    assert q[0] == 0.1


# --- unknown names ----------------------------------------------------------------------------


def test_unknown_site_lists_the_load_sites(model: Model) -> None:
    with pytest.raises(ValueError, match=r"Unknown site 'fingertip' in .*; load sites are hand_end, "
                                         r"hand_com, wrist_centre, forearm_com, elbow_centre, "
                                         r"arm_com"):
        model.site_id("fingertip")
    assert model.site_id("hand_end") >= 0


def test_unknown_body_lists_the_segments(model: Model) -> None:
    with pytest.raises(ValueError, match=r"Unknown body 'torso' in .*; the bodies are .*arm, .*forearm, .*"
                                         r"hand"):
        model.body_id("torso")


def test_unknown_muscle_lists_the_muscles(model: Model) -> None:
    with pytest.raises(ValueError, match=r"Unknown muscle 'deltoid' in .*; the model has BIClong, "
                                         r"BICshort, BRA, .*FDSI\."):
        model.muscle_index("deltoid")
    assert model.muscle_index("BRA") == model.muscle_names.index("BRA")


# --- bad files --------------------------------------------------------------------------------


def test_missing_file_is_a_model_error_naming_it(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.xml"
    with pytest.raises(ModelError, match=re.escape(str(missing)) + ".*does not exist"):
        load_model(path=missing)
    assert issubclass(ModelError, ValueError)


def test_malformed_file_is_a_model_error_naming_it(tmp_path: Path) -> None:
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='a'></worldbody></mujoco>")
    with pytest.raises(ModelError, match=r"broken\.xml.*could not be loaded"):
        load_model(path=bad)


def _edited_copy(tmp_path: Path, variant: str, old: str, new: str, count: int = 1) -> Path:
    """The shipped MJCF with ``old`` replaced by ``new`` (exactly ``count`` occurrences)."""
    text = FILES[variant].read_text()
    assert text.count(old) == count, old
    out = tmp_path / f"edited_{variant}.xml"
    out.write_text(text.replace(old, new))
    return out


def test_the_shipped_file_loads_from_an_explicit_path(tmp_path: Path) -> None:
    path = _edited_copy(tmp_path, "anatomical", "<mujoco ", "<mujoco ")
    m = load_model(path=path)
    assert m.path == path and m.n_muscles == 23


def test_muscle_without_force_is_a_model_error_naming_it(tmp_path: Path) -> None:
    text = FILES["anatomical"].read_text()
    force = re.search(r'<muscle name="BRA" [^>]*?( force="[^"]*")', text).group(1)
    path = _edited_copy(tmp_path, "anatomical", f'tendon="BRA"{force}', 'tendon="BRA"')
    with pytest.raises(ModelError, match=r"Muscle 'BRA' in .*edited_anatomical\.xml.* has no "
                                         r"positive force"):
        load_model(path=path)


def test_file_without_an_elbow_hinge_is_a_model_error(tmp_path: Path) -> None:
    path = _edited_copy(tmp_path, "anatomical", '<joint name="elbow" ', '<joint name="ulna" ')
    with pytest.raises(ModelError, match=r"no hinge joint named 'elbow'"):
        load_model(path=path)


def test_file_with_an_extra_hinge_is_a_model_error(tmp_path: Path) -> None:
    path = _edited_copy(tmp_path, "anatomical", '<joint name="wrist" ',
                        '<joint name="finger" range="-1 1"/>\n<joint name="wrist" ')
    with pytest.raises(ModelError, match=r"joints finger that are neither"):
        load_model(path=path)


def test_file_with_an_unlinked_slide_joint_is_a_model_error(tmp_path: Path) -> None:
    path = _edited_copy(tmp_path, "anatomical", '<joint name="wrist" ',
                        '<joint name="slide" type="slide" axis="0 0 1" range="-1 1"/>\n'
                        '<joint name="wrist" ')
    with pytest.raises(ModelError, match=r"joints slide that are neither shoulder, elbow, wrist "
                                          r"nor their helpers"):
        load_model(path=path)


def test_unknown_muscle_in_the_file_is_a_model_error(tmp_path: Path) -> None:
    path = _edited_copy(tmp_path, "anatomical", '"ANC"', '"ANCX"', count=3)  # tendon, muscle
    with pytest.raises(ModelError, match=r"'ANCX' is not in limbsim's muscle table.*BIClong"):
        load_model(path=path)


def test_tendon_without_muscle_is_a_model_error(tmp_path: Path) -> None:
    text = FILES["anatomical"].read_text()
    line = re.search(r"\s*<muscle name=\"ANC\"[^>]*/>", text).group(0)
    path = _edited_copy(tmp_path, "anatomical", line, "")
    with pytest.raises(ModelError, match=r"23 tendons but 22 muscles"):
        load_model(path=path)


def test_reference_com_needs_the_custom_numeric(tmp_path: Path) -> None:
    text = FILES["paper"].read_text()
    line = re.search(r'\s*<numeric name="reference_com_forearm"[^>]*/>', text).group(0)
    path = _edited_copy(tmp_path, "paper", line, "")
    load_model(path=path)  # midpoint COMs do not need it
    with pytest.raises(ModelError, match=r"no <numeric name='reference_com_forearm'>.*midpoint"):
        load_model(path=path, centre_of_mass="reference")


def test_check_joint_angles_float_arrays_take_the_same_rules():
    """A float64 (3,) array is checked in one vectorised test; what fails it gets the message."""
    model = load_model()
    lo, hi = model.joint_ranges_rad.T
    q = (lo + hi) / 2
    out = model.check_joint_angles(q)
    assert out is not q and np.array_equal(out, q)
    edge = hi + 0.5 * ANGLE_TOLERANCE_RAD  # inside the tolerance: accepted
    assert np.array_equal(model.check_joint_angles(edge), edge)
    for bad, message in ((hi + 2 * ANGLE_TOLERANCE_RAD, "outside its range"),
                         (np.array([0.0, np.nan, 0.0]), "not a finite number"),
                         (np.array([0.0, np.inf, 0.0]), "not a finite number")):
        with pytest.raises(ValueError, match=message):
            model.check_joint_angles(bad)


UNLIMITED_SLIDE_XML = """
<mujoco model="a slide without limits">
  <worldbody>
    <body name="cart">
      <joint name="rail" type="slide" axis="1 0 0" limited="false"/>
      <geom type="box" size="0.05 0.05 0.05" mass="1"/>
      <site name="hook" pos="0.05 0 0"/>
    </body>
    <site name="anchor" pos="-0.2 0 0"/>
  </worldbody>
  <tendon><spatial name="cord"><site site="anchor"/><site site="hook"/></spatial></tendon>
  <actuator><muscle name="puller" tendon="cord" force="100" lengthrange="0.05 0.6"/></actuator>
</mujoco>
"""


def test_an_unlimited_coordinate_refuses_infinite_values(tmp_path: Path) -> None:
    """Its range is (-inf, inf), yet an infinite value is not a posture: the quick test of a
    float64 array lets it through to the finiteness check, which names it."""
    path = tmp_path / "slide.xml"
    path.write_text(UNLIMITED_SLIDE_XML)
    model = limbsim.load_model(str(path))
    assert model.joint_ranges_rad.tolist() == [[-math.inf, math.inf]]
    assert model.check_joint_angles(np.array([1e300])).tolist() == [1e300]
    for value in (math.inf, -math.inf):
        with pytest.raises(ValueError, match=r"rail=-?inf is not a finite number"):
            model.check_joint_angles(np.array([value]))


def test_ranges_and_coupling_are_read_only():
    """check_joint_angles caches the accepted ranges, so the ranges cannot change under it."""
    model = load_model()
    for array in (model.joint_ranges_rad, model.coupling):
        with pytest.raises(ValueError, match="read-only"):
            array[0, 0] = 1.0


# --- forearm rotation and shoulder girdle options (issue 12) ---------------------------------


@pytest.mark.parametrize("text, expected", [("supinated", "supinated"), ("NEUTRAL", "neutral")])
def test_forearm_option_picks_the_file_of_that_pose(text, expected) -> None:
    model = load_model(forearm=text)
    assert arm_build(model).forearm.value == expected
    assert model.path.name == {"supinated": "upper_limb.xml",
                               "neutral": "upper_limb_neutral.xml"}[expected]


def test_unknown_forearm_option_lists_the_choices() -> None:
    with pytest.raises(ValueError, match=r"Unknown forearm option 'pronated'.*supinated, neutral"):
        load_model(forearm="pronated")


@pytest.mark.parametrize("kwargs", [{"forearm": "neutral"}, {"shoulder_girdle": True}])
def test_paper_routing_has_neither_option(kwargs) -> None:
    with pytest.raises(ValueError, match=r"paper routing is built for the supinated forearm"):
        load_model("paper", **kwargs)


def test_shoulder_girdle_must_be_a_bool() -> None:
    with pytest.raises(ValueError, match=r"shoulder_girdle must be True or False; got 'yes'"):
        load_model(shoulder_girdle="yes")


def test_neutral_forearm_turns_the_forearm_and_hand_points_not_the_arm() -> None:
    sup, neu = load_model(), load_model(forearm="neutral")
    q = np.zeros(3)
    ds, dn = mujoco.MjData(sup.mj_model), mujoco.MjData(neu.mj_model)
    ds.qpos[:], dn.qpos[:] = sup.qpos(q), neu.qpos(q)
    mujoco.mj_kinematics(sup.mj_model, ds)
    mujoco.mj_kinematics(neu.mj_model, dn)
    site = lambda m, d, n: d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n)]  # noqa: E731
    np.testing.assert_allclose(site(sup.mj_model, ds, "elbow_centre"),
                               site(neu.mj_model, dn, "elbow_centre"),
                               atol=2e-5)  # printed to 1e-5 m (neutral: 0.0061, supinated 0.00611)
    np.testing.assert_allclose(site(sup.mj_model, ds, "BIClong_p0"),
                               site(neu.mj_model, dn, "BIClong_p0"),
                               atol=2e-5)  # the reference prints each pose's points to 1e-5 m
    # the radius turns about the ulna: the radiocarpal centre moves by ~2 cm
    moved = np.linalg.norm(site(sup.mj_model, ds, "wrist_centre") - site(neu.mj_model, dn, "wrist_centre"))
    assert 0.01 < moved < 0.03


def test_shoulder_girdle_moves_the_gh_centre_as_the_reference_notes_say() -> None:
    """NOTES.md of the reference data: the GH centre in the thorax frame at shoulder elevation
    0, 30, 60, 90 deg (4 digits printed); the humerus turns 1:1 with elevation."""
    model = load_model(shoulder_girdle=True)
    assert arm_build(model).shoulder_girdle is True
    m = model.mj_model
    d = mujoco.MjData(m)
    notes = {0: (-0.0176, -0.1700, -0.0070), 30: (-0.0273, -0.1697, 0.0001),
             60: (-0.0364, -0.1664, 0.0086), 90: (-0.0449, -0.1602, 0.0184)}
    arm = model.body_id("arm")
    thorax = model.site_id("thorax_origin")
    for deg, gh in notes.items():
        d.qpos[:] = model.qpos(np.radians([deg, 0.0, 0.0]))
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.xpos[arm] - d.site_xpos[thorax], gh, atol=6e-5)
        assert math.atan2(d.xmat[arm][6], d.xmat[arm][0]) == pytest.approx(math.radians(deg),
                                                                           abs=1e-12)
    assert np.count_nonzero(model.coupling[:, 0]) == 11  # shoulder + 10 girdle hinges
