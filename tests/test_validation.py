"""The anatomical model against the MoBL-ARMS reference curves: issue 12's targets.

``limbsim validate`` and ``docs/validation.md`` list every target with the measured value; here
the targets the model meets are asserted, so that a change of routing that loses one fails.
The ones it does not meet yet are named in :data:`NOT_YET_MET` (docs/validation.md gives their
values); a test checks that the report marks exactly those as not met.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from limbsim.models.paper_arm.model import arm_build
import limbsim
from limbsim.models.paper_arm import validation
from limbsim.models.paper_arm.data import read_table
from limbsim.models.paper_arm.validation import GIRDLE_KEY, target_checks, validate_all

# (muscle, joint, quantity) of the targets the model does not meet (docs/validation.md).
NOT_YET_MET = {("ECRL", "elbow", "sign from lengths, left-out steps")}
NEUTRAL_AT_90_TOL_M = 1.5e-3  # the neutral forearm's elbow moment arms at 90° (main muscles)
MAIN = ("BIClong", "BICshort", "BRA", "BRD", "TRIlong", "TRIlat", "TRImed")


@pytest.fixture(scope="module")
def checks() -> dict:
    return validate_all()


def _targets(checks, key):
    return target_checks(checks[key], shoulder=key == GIRDLE_KEY)


@pytest.mark.parametrize("key", ["anatomical", GIRDLE_KEY])
def test_the_targets_met_stay_met(checks, key) -> None:
    targets = _targets(checks, key)
    assert len(targets) >= 60  # every wrist muscle twice, every elbow muscle two or three times
    missed = [(t.muscle, t.joint, t.quantity, t.value_m) for t in targets
              if not t.met and (t.muscle, t.joint, t.quantity) not in NOT_YET_MET]
    assert missed == []


@pytest.mark.parametrize("key", ["anatomical", GIRDLE_KEY])
def test_the_report_marks_what_is_not_met(checks, key) -> None:
    unmet = {(t.muscle, t.joint, t.quantity) for t in _targets(checks, key) if not t.met}
    assert unmet == NOT_YET_MET
    table = validation.format_targets(_targets(checks, key))
    assert table.count("**no**") == len(NOT_YET_MET)


def test_the_moving_girdle_meets_the_shoulder_targets_and_the_fixed_frame_does_not(checks):
    """BIC and TRIlong over the shoulder sweep: within 3 mm RMSE with the girdle moving as the
    reference moves it; with the paper's fixed frame they are 8-14 mm off."""
    for key, within in ((GIRDLE_KEY, True), ("anatomical", False)):
        index = {(c.muscle, c.joint): c for c in checks[key]}
        for m in validation.SHOULDER_RMSE_MUSCLES:
            assert (index[(m, "shoulder")].rmse_m <= validation.SHOULDER_RMSE_M) is within, (key, m)


def test_the_girdle_changes_no_elbow_or_wrist_moment_arm(checks) -> None:
    fixed = {(c.muscle, c.joint): c for c in checks["anatomical"]}
    for c in checks[GIRDLE_KEY]:
        if c.joint in ("elbow", "wrist"):
            np.testing.assert_allclose(c.model_m, fixed[(c.muscle, c.joint)].model_m, atol=1e-12)


def test_a_muscle_that_does_not_cross_says_so(checks) -> None:
    table = validation.format_validation({"anatomical": checks["anatomical"]})
    elbow = table.split("*wrist sweep")[0]
    assert "| FDSM | does not cross |" in elbow and "| BRA | does not cross |" not in elbow
    assert "| 0.00 |" not in table.split("*shoulder sweep")[0]  # no RMSE 0 that reads as a match


def test_largest_error_is_where_the_table_says(checks) -> None:
    for c in checks["anatomical"]:
        if c.crosses_joint and c.n_points:
            k = list(c.angles_deg).index(c.worst_angle_deg)
            assert abs(c.model_m[k] - c.reference_m[k]) == pytest.approx(c.max_abs_error_m)


def test_neutral_forearm_matches_the_references_neutral_moment_arms_at_elbow_90() -> None:
    """The reference's own table (NOTES.md, forearm neutral, elbow 90°), not the supinated
    curves: the neutral model's main elbow muscles are within 1.5 mm of it."""
    model = limbsim.load_model(forearm="neutral")
    assert arm_build(model).forearm is limbsim.Forearm.NEUTRAL
    st = limbsim.compute_statics(model, [0.0, math.pi / 2, 0.0])
    ref = {r["name"]: float(r["ma_elbow_90_neutral_m"]) for r in read_table("muscles.csv")}
    for m in MAIN:
        assert st.moment_arm(m, "elbow") == pytest.approx(ref[m], abs=NEUTRAL_AT_90_TOL_M), m
    supinated = limbsim.compute_statics(limbsim.load_model(), [0.0, math.pi / 2, 0.0])
    # forearm rotation matters: the supinated biceps is several mm shorter-armed here
    assert st.moment_arm("BIClong", "elbow") - supinated.moment_arm("BIClong", "elbow") > 3e-3


# --- the elbow axis -----------------------------------------------------------------------

def test_the_elbow_axis_is_the_references_and_makes_the_epicondyle_muscles_match(checks) -> None:
    """About the reference's own elbow axis (3.5° off mediolateral) the strings from the lateral
    epicondyle have the reference's elbow moment arms to 0.05 mm over the whole sweep; about the
    mediolateral axis (the paper variant's) they were 1.5-1.9 mm off."""
    axis = next([float(r[k]) for k in ("axis_x", "axis_y", "axis_z")]
                for r in read_table("joint_axes.csv") if r["joint"] == "elbow")
    model = limbsim.load_model()
    m = model.mj_model
    elbow = m.joint("elbow").id
    np.testing.assert_allclose(m.jnt_axis[elbow], np.array(axis) / np.linalg.norm(axis),
                               atol=1e-6)
    paper = limbsim.load_model("paper").mj_model
    np.testing.assert_array_equal(paper.jnt_axis[paper.joint("elbow").id], [0.0, -1.0, 0.0])
    index = {(c.muscle, c.joint): c for c in checks["anatomical"]}
    for muscle in ("ECRB", "EDCL", "EDCR", "EDCI", "ECU", "ANC", "TRIlat"):
        assert index[(muscle, "elbow")].max_abs_error_m < 5e-5, muscle


# --- points the reference gets wrong itself ------------------------------------------------

def test_the_fpl_target_at_zero_is_on_the_slope_of_the_lengths(checks) -> None:
    """FPL's reference point at wrist 0 is left out (its moment arm is not its length's slope);
    the target there compares the two lengths' slopes over -10..10°, and the model's slope is
    the mean of its own moment arms over that span (its moment arm is -dL/dq)."""
    fpl = {(c.muscle, c.joint): c for c in checks["anatomical"]}[("FPL", "wrist")]
    assert fpl.at_angle(0.0) is None and fpl.slope_at_zero_m is not None
    mine, ref = fpl.slope_at_zero_m
    target = next(t for t in _targets(checks, "anatomical")
                  if t.muscle == "FPL" and t.quantity.startswith("error at 0"))
    assert target.value_m == pytest.approx(abs(mine - ref))
    st = limbsim.compute_statics(limbsim.load_model(), [[0.0, math.pi / 2, w] for w in
                                                        np.radians(np.linspace(-10, 10, 41))])
    arms = np.array([st[i].moment_arm("FPL", "wrist") for i in range(len(st))])
    assert mine == pytest.approx(np.trapezoid(arms, dx=math.radians(0.5)) / math.radians(20),
                                 abs=2e-5)
    table = validation.format_targets(_targets(checks, "anatomical"))
    assert "error at 0, from lengths" in table and "moving" in table  # the note says why


def test_ecrls_fitted_cylinder_lies_inside_the_ellipsoids_cross_section() -> None:
    """ECRL's stand-in for the lateral end of the Elbow_PT_ECRL ellipsoid has a radius fitted to
    the reference curve; the fit stays between the two semi-axes of the ellipsoid's
    cross-section where the reference path touches it, and it is the RMSE minimum: 0.5 mm more
    or less is worse."""
    from limbsim.models.paper_arm import mjcf_routing as routing
    from limbsim.models.paper_arm.mjcf_geometry import _Geometry

    geo = _Geometry("supinated")
    w = geo.wraps["Elbow_PT_ECRL"]
    centre = np.array([float(w[k]) for k in ("x_m", "y_m", "z_m")])
    axis = np.array([float(w[k]) for k in ("axis_x", "axis_y", "axis_z")])
    axis /= np.linalg.norm(axis)
    a, b, c = (float(v) for v in w["radii_m"].split())
    tangents = [np.array([float(t[k]) for k in ("x_m", "y_m", "z_m")])
                for t in geo.tangents["ECRL"] if t["source_body"] == "humerus"]
    s = float((np.mean(tangents, axis=0) - centre) @ axis)
    shrink = math.sqrt(1.0 - (s / c) ** 2)
    assert a * shrink < routing.ECRL_WRAP_RADIUS_M < b * shrink
    cylinder = next(x for x in routing._ellipsoid_tip_wraps(geo) if x[0] == "Elbow_PT_ECRL_ECRL")
    assert cylinder[1] == "cylinder" and cylinder[4] == routing.ECRL_WRAP_RADIUS_M


@pytest.mark.parametrize("delta_m", [-5e-4, 5e-4])
def test_ecrls_radius_is_a_least_squares_minimum(tmp_path, delta_m, checks, monkeypatch) -> None:
    from limbsim.models.paper_arm import mjcf_routing, mjcf_writer as writer

    here = {(c.muscle, c.joint): c for c in checks["anatomical"]}[("ECRL", "elbow")]
    monkeypatch.setattr(mjcf_routing, "ECRL_WRAP_RADIUS_M",
                        mjcf_routing.ECRL_WRAP_RADIUS_M + delta_m)
    path = tmp_path / "ecrl.xml"
    path.write_text(writer.build_mjcf("anatomical"))
    other = {(c.muscle, c.joint): c for c in
             validation.validate_moment_arms(limbsim.load_model(path=path))}[("ECRL", "elbow")]
    assert other.rmse_m > here.rmse_m


def test_fpl_is_checked_by_its_lengths_over_the_whole_sweep(checks) -> None:
    """FPL's lengths against the reference's, step by step over -70..70° (its left-out points
    included): the RMSE of the two mean moment arms from the lengths, recomputed here."""
    from limbsim.models.paper_arm.reference import reference_points

    fpl = {(c.muscle, c.joint): c for c in checks["anatomical"]}[("FPL", "wrist")]
    curve = sorted((p for p in reference_points(consistent_only=False)
                    if p.muscle == "FPL" and p.joint == "wrist"), key=lambda p: p.angle_deg)
    assert len(curve) == 15
    model = limbsim.load_model()
    st = limbsim.compute_statics(model, np.array([p.joint_angles_rad for p in curve]))
    mine = st.mtu_length_m[:, model.muscle_index("FPL")]
    ref = np.array([p.mtu_length_m for p in curve])
    step = math.radians(10.0)
    err = (-np.diff(mine) + np.diff(ref)) / step
    assert fpl.length_slope_rmse_m == pytest.approx(float(np.sqrt(np.mean(err ** 2))), rel=1e-9)
    target = next(t for t in _targets(checks, "anatomical")
                  if t.muscle == "FPL" and t.quantity == "rmse from lengths, all points")
    assert target.value_m == fpl.length_slope_rmse_m and target.met


def _step_check(mine_m: float, ref_m: float, spread=None) -> "validation.MomentArmCheck":
    return validation.MomentArmCheck(
        variant="anatomical", muscle="X", joint="elbow", rmse_m=0.0, max_abs_error_m=0.0,
        n_points=0, max_jump_m=0.0, model_m=np.zeros(0), reference_m=np.zeros(0),
        angles_deg=np.zeros(0), left_out_steps_m=((0.0, 10.0, mine_m, ref_m),),
        wrap_spread_steps_m=() if spread is None else ((0.0, 10.0, *spread),))


def test_a_left_out_step_keeps_its_sign_check_and_is_also_judged_by_the_spread() -> None:
    # the sign of the reference's lengths' slope, always
    assert _step_check(4e-3, -7e-3).left_out_sign_mismatch_deg == ((0.0, 10.0),)
    assert _step_check(-4e-3, -7e-3).left_out_sign_mismatch_deg == ()
    assert _step_check(4e-3, -0.5e-3).left_out_sign_mismatch_deg == ()  # negligible reference
    assert _step_check(4e-3, -7e-3, (-7.5e-3, 7.9e-3)).left_out_sign_mismatch_deg == (
        (0.0, 10.0),)
    # where the sign depends on the wrapping algorithm: within the algorithms' spread
    assert _step_check(4e-3, -7e-3, (-7.5e-3, 7.9e-3)).outside_wrap_spread_deg == ()
    assert _step_check(-7e-3, -7e-3, (-7.5e-3, 7.9e-3)).outside_wrap_spread_deg == ()
    assert _step_check(9e-3, -7e-3, (-7.5e-3, 7.9e-3)).outside_wrap_spread_deg == ((0.0, 10.0),)
    assert _step_check(9e-3, -7e-3).outside_wrap_spread_deg == ()


def test_the_sign_depends_on_the_algorithm_only_beyond_a_negligible_size() -> None:
    from limbsim.models.paper_arm.reference import sign_depends_on_wrap_method as depends

    neg = validation.NEGLIGIBLE_M
    assert depends({"hybrid": -7.5e-3, "midpoint": 0.5e-3, "axial": 7.9e-3}, neg)
    assert not depends({"hybrid": -7.5e-3, "midpoint": 0.5e-3, "axial": 0.9e-3}, neg)
    assert not depends({"hybrid": -0.2e-3, "midpoint": 3e-3, "axial": 7.9e-3}, neg)
    assert not depends({"hybrid": 0.0, "midpoint": 0.0, "axial": 0.0}, neg)
    assert not depends(None, neg)


def test_ecrl_at_full_extension_has_the_other_sign_but_lies_within_the_spread(checks) -> None:
    """The only left-out step whose sign depends on OpenSim's wrapping algorithm is ECRL's
    over elbow 0-10°; the model's mean moment arm from its lengths there is a flexor's, the other
    sign than the reference's own algorithm's (the unmet target), inside the algorithms'
    spread (the target beside it, met)."""
    for key in ("anatomical", GIRDLE_KEY):
        spread = {(c.muscle, s[:2]): s[2:] for c in checks[key] for s in c.wrap_spread_steps_m}
        assert set(spread) == {("ECRL", (0.0, 10.0))}
        ecrl = next(c for c in checks[key] if c.muscle == "ECRL" and c.joint == "elbow")
        _a, _b, mine, ref = next(s for s in ecrl.left_out_steps_m if s[:2] == (0.0, 10.0))
        lo, hi = spread[("ECRL", (0.0, 10.0))]
        assert lo <= mine <= hi and mine > 0 > ref
        targets = {(t.muscle, t.quantity): t for t in _targets(checks, key)}
        assert targets[("ECRL", validation.WRAP_SPREAD_QUANTITY)].met
        assert not targets[("ECRL", "sign from lengths, left-out steps")].met
        assert sum(q == validation.WRAP_SPREAD_QUANTITY for _m, q in targets) == 1
