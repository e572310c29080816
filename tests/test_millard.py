"""Millard 2012 curves: OpenSim's own values, the points the construction passes through, shape."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from limbsim.models.paper_arm import millard
from limbsim.models.paper_arm.hill import MuscleParameters
from limbsim.models.paper_arm.millard import MOBL_ARMS, OPENSIM_DEFAULT, MillardCurves, MillardParameters

GOLDEN = Path(__file__).parent / "data" / "millard_opensim.csv"
OPENSIM_TOL = 1e-12  # OpenSim inverts x(u) by Newton to ~1e-14 in u; we bisect + Newton to round-off
KNOT_TOL = 1e-12  # a section's end point is its control point: exact up to the inversion of x(u)
SETS = {"MOBL_ARMS": MOBL_ARMS, "OPENSIM_DEFAULT": OPENSIM_DEFAULT}


def _golden() -> dict[str, dict[str, np.ndarray]]:
    rows: dict[str, list[list[float]]] = {}
    with open(GOLDEN, newline="") as f:
        for r in csv.DictReader(f):
            rows.setdefault(r["parameters"], []).append(
                [float(r["normalized_fibre_length"]), float(r["active_force_length"]),
                 float(r["passive_force_length"])])
    return {k: dict(zip(("x", "fal", "fpe"), np.array(v).T)) for k, v in rows.items()}


@pytest.mark.parametrize("name", sorted(SETS))
def test_curves_equal_opensim_4_6(name: str) -> None:
    """Golden values from OpenSim itself (tests/data/make_millard_opensim.py, opensim 4.6)."""
    ref = _golden()[name]
    assert len(ref["x"]) == 35
    np.testing.assert_allclose(millard.active_force_length(ref["x"], SETS[name]), ref["fal"],
                               rtol=0, atol=OPENSIM_TOL)
    np.testing.assert_allclose(millard.passive_force_length(ref["x"], SETS[name]), ref["fpe"],
                               rtol=0, atol=OPENSIM_TOL)


@pytest.mark.parametrize("params", [MOBL_ARMS, OPENSIM_DEFAULT])
def test_active_curve_peaks_at_one_at_the_optimal_length(params: MillardParameters) -> None:
    fal = millard.active_force_length_curve(params)
    assert fal(1.0) == pytest.approx(1.0, abs=KNOT_TOL)
    x = np.linspace(0.2, 2.2, 4001)
    y = fal(x)
    assert y.max() <= 1.0 + KNOT_TOL
    assert x[np.argmax(y)] == pytest.approx(1.0, abs=1e-3)
    rising, falling = x < 1.0, x > 1.0
    assert np.all(np.diff(y[rising]) >= -KNOT_TOL) and np.all(np.diff(y[falling]) <= KNOT_TOL)


@pytest.mark.parametrize("params", [MOBL_ARMS, OPENSIM_DEFAULT])
def test_active_curve_passes_through_its_published_points(params: MillardParameters) -> None:
    """The minimum at x0 and x3 and beyond, the shallow ascending limb's midpoint (the shoulder:
    halfway between the transition length and 1 - 0.05, at the line of slope
    shallow_ascending_slope through (0.95, 1)), the descending midpoint at 1/2."""
    fal = millard.active_force_length_curve(params)
    x0, x1 = params.min_norm_active_fiber_length, params.transition_norm_fiber_length
    x3, ymin, k = params.max_norm_active_fiber_length, params.minimum_value, params.shallow_ascending_slope
    assert fal(np.array([x0 - 0.2, x0, x3, x3 + 0.5])).tolist() == pytest.approx([ymin] * 4, abs=KNOT_TOL)
    y1 = 1.0 - k * (0.95 - x1)
    shoulder = x1 + 0.5 * (0.95 - x1)
    assert fal(shoulder) == pytest.approx(y1 + 0.5 * (1.0 - y1), abs=KNOT_TOL)
    assert fal(x0 + 0.5 * (x1 - x0)) == pytest.approx(0.5 * y1, abs=KNOT_TOL)
    assert fal(1.05 + 0.5 * (x3 - 1.05)) == pytest.approx(0.5, abs=KNOT_TOL)


def test_mobl_arms_active_curve_against_the_papers_gaussian() -> None:
    """Below the optimum (where BICshort and FCU sit at position 3, l~ about 0.73-0.77) the
    Millard curve of MoBL-ARMS is far higher than the paper's Eq 10 (C_sh = 0.4); on the
    descending limb it is lower."""
    x = np.array([0.6, 0.77, 1.4])
    paper = np.exp(-np.square((x - 1.0) / 0.4))
    fal = millard.active_force_length(x)
    assert np.all(fal[:2] > paper[:2] + 0.15) and fal[2] < paper[2]


@pytest.mark.parametrize("params", [MOBL_ARMS, OPENSIM_DEFAULT])
def test_passive_curve_reaches_one_at_its_reference_strain(params: MillardParameters) -> None:
    fpe = millard.passive_force_length_curve(params)
    e0, e1 = params.strain_at_zero_force, params.strain_at_one_norm_force
    k_iso = params.stiffness_at_one_norm_force
    assert fpe(1.0 + e1) == pytest.approx(1.0, abs=KNOT_TOL)
    assert fpe(np.array([0.5, 1.0 + e0])).tolist() == [0.0, 0.0]
    beyond = 1.0 + e1 + np.array([0.1, 0.3])
    np.testing.assert_allclose(fpe(beyond), 1.0 + k_iso * (beyond - 1.0 - e1), rtol=1e-14)
    x = np.linspace(1.0 + e0, 1.0 + e1, 2001)
    assert np.all(np.diff(fpe(x)) >= 0.0)
    # the toe ends on the line of slope stiffness_at_low_force through the toe's midpoint
    dx = min(0.1 / k_iso, 0.1 * (e1 - e0))
    assert fpe(1.0 + e0 + dx) == pytest.approx(params.stiffness_at_low_force * dx / 2, abs=KNOT_TOL)


def test_mobl_arms_parameters_are_the_model_files() -> None:
    assert (MOBL_ARMS.min_norm_active_fiber_length, MOBL_ARMS.transition_norm_fiber_length,
            MOBL_ARMS.max_norm_active_fiber_length, MOBL_ARMS.shallow_ascending_slope,
            MOBL_ARMS.minimum_value) == (0.4327, 0.728, 1.595, 0.4613, 0.0)
    assert (MOBL_ARMS.strain_at_one_norm_force, MOBL_ARMS.stiffness_at_low_force,
            MOBL_ARMS.stiffness_at_one_norm_force, MOBL_ARMS.curviness) == (0.6405, 0.0751, 6.3163, 0.6658)


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"transition_norm_fiber_length": 0.3}, r"0 <= min_norm_active_fiber_length \(0\.4327\) <"),
        ({"minimum_value": 1.0}, r"minimum_value = 1\.0 must be in \[0, 1\)"),
        ({"shallow_ascending_slope": 4.0}, r"shallow_ascending_slope = 4\.0 must be in \[0, 3\.67"),
        ({"strain_at_one_norm_force": 0.0}, r"strain_at_zero_force \(0\.0\) must be below"),
        ({"stiffness_at_one_norm_force": 1.0}, r"stiffness_at_one_norm_force = 1\.0 must exceed"),
        ({"stiffness_at_low_force": 0.0}, r"stiffness_at_low_force = 0\.0 must be in"),
        ({"curviness": 1.5}, r"curviness = 1\.5 must be in \[0, 1\]"),
        ({"curviness": float("nan")}, r"MillardParameters\.curviness = nan is invalid"),
    ],
)
def test_parameters_are_checked_as_opensims_factory_checks_them(change: dict, pattern: str) -> None:
    values = {f: getattr(MOBL_ARMS, f) for f in MillardParameters.__dataclass_fields__}
    with pytest.raises(ValueError, match=pattern):
        MillardParameters(**{**values, **change})


def test_bezier_curve_rejects_sections_that_do_not_join() -> None:
    with pytest.raises(ValueError, match=r"\(S, 6\)"):
        millard.QuinticBezierCurve(np.zeros((1, 5)), np.zeros((1, 5)), 0, 0, 0, 0)
    x = np.array([[0, 1, 1, 2, 2, 3], [3.5, 4, 4, 5, 5, 6]], dtype=float)
    with pytest.raises(ValueError, match="join end to start"):
        millard.QuinticBezierCurve(x, x, 0, 0, 0, 0)


def _muscles() -> MuscleParameters:
    fmax = np.array([500.0, 1000.0, 250.0])
    return MuscleParameters(names=("A", "B", "C"), fmax_N=fmax,
                            optimal_fibre_length_m=np.array([0.1, 0.2, 0.05]),
                            tendon_slack_length_m=np.array([0.2, 0.1, 0.3]),
                            pennation_rad=np.zeros(3), pcsa_m2=fmax / 0.3e6)


def test_millard_curves_scale_by_fmax_on_the_rigid_tendon_fibre_length() -> None:
    m = _muscles()
    strain = np.array([[0.0, 0.6405, -0.3], [0.2, 0.0, 0.0]])
    mtu = m.tendon_slack_length_m + m.optimal_fibre_length_m * (1.0 + strain)
    fibre, active, passive, slack = MillardCurves(m).at(mtu)
    assert not slack.any()
    np.testing.assert_allclose(fibre, m.optimal_fibre_length_m * (1.0 + strain), rtol=1e-12)
    np.testing.assert_allclose(active, m.fmax_N * millard.active_force_length(1.0 + strain), rtol=1e-12)
    np.testing.assert_allclose(passive, m.fmax_N * millard.passive_force_length(1.0 + strain),
                               rtol=1e-12, atol=1e-12)
    assert active[0, 0] == pytest.approx(500.0, rel=1e-12) and passive[0, 1] == pytest.approx(1000.0)


def test_millard_curves_give_slack_strings_no_force() -> None:
    m = _muscles()
    mtu = m.tendon_slack_length_m + np.array([0.1, 0.0, -0.01])
    _, active, passive, slack = MillardCurves(m).at(mtu)
    assert slack.tolist() == [False, True, True]
    assert active[1:].tolist() == [0.0, 0.0] and passive[1:].tolist() == [0.0, 0.0]
    assert "MOBL_ARMS.osim" in MillardCurves(m).description
