"""Which points of the MoBL-ARMS reference curves are used (limbsim.models.paper_arm.reference).

The consistency rule first on made-up curves whose answer is known, then on the shipped table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from limbsim.models.paper_arm import reference
from limbsim.models.paper_arm.reference import (CONSISTENCY_LIMIT_M, ReferencePoint, inconsistent_steps,
                                         reference_points)


def _curve(arms_m, angles_deg, *, length_offset_m=None, muscle="X", joint="elbow"):
    """Points of one elbow sweep whose lengths integrate ``arms_m`` exactly (L' = -r, r linear
    between points), with an optional error added to the lengths."""
    angles = np.radians(angles_deg)
    lengths = [0.3]
    for k in range(1, len(angles)):
        lengths.append(lengths[-1] - (angles[k] - angles[k - 1]) * (arms_m[k] + arms_m[k - 1]) / 2)
    lengths = np.array(lengths) + (0.0 if length_offset_m is None else length_offset_m)
    j = ("shoulder", "elbow", "wrist").index(joint)
    out = []
    for a, q, L, r in zip(angles_deg, angles, lengths, arms_m):
        arms = np.zeros(3)
        arms[j] = r
        pose = np.zeros(3)
        pose[j] = q
        out.append(ReferencePoint(joint, float(a), pose, muscle, float(L), arms))
    return out


def test_a_curve_whose_lengths_integrate_its_moment_arms_has_no_inconsistent_step() -> None:
    arms = 0.02 + 0.01 * np.sin(np.radians(np.arange(0, 140, 10)))
    assert inconsistent_steps(_curve(arms, np.arange(0, 140, 10))) == []


def test_a_moment_arm_off_by_more_than_the_limit_flags_its_two_steps() -> None:
    angles = np.arange(0, 140, 10)
    arms = np.full(len(angles), 0.02)
    lengths_from = _curve(arms, angles)
    bad = arms.copy()
    bad[5] += 2.2 * CONSISTENCY_LIMIT_M  # each step's mean moves by 1.1 x the limit
    points = [ReferencePoint(p.joint, p.angle_deg, p.joint_angles_rad, p.muscle, p.mtu_length_m,
                             np.array([0.0, r, 0.0])) for p, r in zip(lengths_from, bad)]
    steps = inconsistent_steps(points)
    assert [(s.from_deg, s.to_deg) for s in steps] == [(40.0, 50.0), (50.0, 60.0)]
    assert steps[0].from_length_m == pytest.approx(0.02)
    assert steps[0].reported_m == pytest.approx(0.02 + 1.1 * CONSISTENCY_LIMIT_M)
    # just inside the limit: nothing is flagged
    bad[5] = 0.02 + 1.8 * CONSISTENCY_LIMIT_M
    points = [ReferencePoint(p.joint, p.angle_deg, p.joint_angles_rad, p.muscle, p.mtu_length_m,
                             np.array([0.0, r, 0.0])) for p, r in zip(lengths_from, bad)]
    assert inconsistent_steps(points) == []


def test_the_shipped_curves_fail_it_exactly_where_the_module_says() -> None:
    steps = {(s.muscle, s.joint, s.from_deg) for s in inconsistent_steps()}
    expected = ({("ECRL", "elbow", 0.0), ("FCU", "elbow", 0.0), ("TRIlong", "shoulder", 45.0)}
                | {("FPL", "wrist", float(a)) for a in range(-10, 70, 10)})
    assert steps == expected
    # FPL's lengths grow faster than its moment arms say, the more so the more flexed
    fpl = [s for s in inconsistent_steps() if s.muscle == "FPL"]
    gaps = [s.from_length_m - s.reported_m for s in fpl]
    assert all(g > CONSISTENCY_LIMIT_M for g in gaps) and gaps[-1] == max(gaps)
    for s in inconsistent_steps():  # named in the module's docstring
        assert s.muscle in reference.__doc__


def test_points_next_to_an_inconsistent_step_are_left_out_and_no_others() -> None:
    every = reference_points(consistent_only=False)
    kept = reference_points()
    dropped = {(p.muscle, p.joint, p.angle_deg) for p in every} - {
        (p.muscle, p.joint, p.angle_deg) for p in kept}
    expected = set()
    for s in inconsistent_steps():
        expected |= {(s.muscle, s.joint, s.from_deg), (s.muscle, s.joint, s.to_deg)}
    assert dropped == expected
    assert ("FPL", "wrist", -20.0) not in dropped and ("FPL", "wrist", 0.0) in dropped
    assert len(every) - len(kept) == len(expected)
    # the raw table still has every point
    assert len(reference_points(usable_only=False)) > len(every)
    assert math.isclose(CONSISTENCY_LIMIT_M, 3e-3)


# --------------------------------------------------------------------- wrapping algorithms


def test_the_hybrid_rows_of_the_wrap_method_table_are_the_reference_table() -> None:
    """wrap_methods.csv was recomputed with OpenSim from the source model itself; under the
    source's own algorithm (hybrid) it must reproduce the shipped reference rows (6 decimals)."""
    from limbsim.models.paper_arm.data import read_table

    table = {(p.muscle, p.angle_deg): p for p in reference_points(usable_only=False)
             if p.joint == "elbow"}
    hybrid = [r for r in read_table("wrap_methods.csv") if r["method"] == "hybrid"]
    assert {r["muscle"] for r in hybrid} == {"PT", "ECRL", "FCU", "FCR", "FDSL", "FDSR"}
    assert len(hybrid) == 6 * 14
    for r in hybrid:
        p = table[(r["muscle"], float(r["elbow_deg"]))]
        assert abs(float(r["mtu_length_m"]) - p.mtu_length_m) <= 6e-7
        assert abs(float(r["ma_elbow_m"]) - p.moment_arms_m[1]) <= 6e-7
    # the other algorithms change the paths (else the table would prove nothing)
    other = {(r["muscle"], r["method"], r["elbow_deg"]): float(r["mtu_length_m"])
             for r in read_table("wrap_methods.csv")}
    assert abs(other[("ECRL", "midpoint", "0")] - other[("ECRL", "hybrid", "0")]) > 5e-4


def test_ecrls_sign_at_full_extension_depends_on_the_wrapping_algorithm_and_fcus_not() -> None:
    """Over the left-out elbow steps, ECRL's mean moment arm from the lengths changes sign with
    OpenSim's wrapping algorithm (hybrid extends, midpoint negligible, axial flexes); FCU's
    does not."""
    ecrl = reference.step_moment_arms_by_wrap_method("ECRL", "elbow", 0.0, 10.0)
    assert ecrl["hybrid"] < -5e-3 and abs(ecrl["midpoint"]) < 1e-3 and ecrl["axial"] > 5e-3
    assert reference.sign_depends_on_wrap_method(ecrl, 1e-3)
    fcu = reference.step_moment_arms_by_wrap_method("FCU", "elbow", 0.0, 10.0)
    assert min(fcu.values()) > 5e-3 and not reference.sign_depends_on_wrap_method(fcu, 1e-3)
    # the hybrid value is the reference table's own step
    step = next(s for s in inconsistent_steps() if s.muscle == "ECRL" and s.joint == "elbow")
    assert ecrl["hybrid"] == pytest.approx(step.from_length_m, abs=1e-5)
    # no data: another joint, another muscle
    assert reference.step_moment_arms_by_wrap_method("ECRL", "wrist", 0.0, 10.0) is None
    assert reference.step_moment_arms_by_wrap_method("BIClong", "elbow", 0.0, 10.0) is None
    assert reference.wrap_method_point("ECRL", "axial", 0.0)[1] > 4e-3
