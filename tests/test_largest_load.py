"""The batched largest load (torque zonotope) equals the reference LP, row by row."""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.statics.batched import FastStatics
from limbsim.sharing.largest_load import largest_loads
from limbsim.sharing.load_interval import load_interval
from limbsim.sharing import max_load_scale

MODEL = limbsim.load_model()
GRID = np.array([[s, e, w] for s in np.radians([-30, 0, 45, 90, 150])
                 for e in np.radians([0, 30, 75, 120, 150])
                 for w in np.radians([-60, 0, 60])])
STATICS = FastStatics(MODEL).compute(GRID, [limbsim.downward_load(1.0)])


def _reference(a, fixed, unit, lower, upper):
    out = []
    for i in range(len(a)):
        try:
            out.append(max_load_scale(a[i], fixed[i], unit[i], lower[i], upper[i]))
        except ValueError:  # not even the unloaded posture can be held
            out.append(np.nan)
    return np.array(out)


@pytest.mark.parametrize("rows", [[1], [1, 2], [0, 1, 2]], ids=["elbow", "elbow+wrist", "all"])
@pytest.mark.parametrize("strength", [1.0, 0.05], ids=["Fmax", "5% Fmax"])
def test_equals_the_lp_posture_by_posture(rows, strength) -> None:
    a = STATICS.moment_arms_m[:, rows]
    fixed = -STATICS.gravity_torque_Nm[:, rows]
    unit = -STATICS.load_torque_Nm[:, rows]
    upper = np.broadcast_to(strength * MODEL.muscle_parameters.fmax_N, (len(GRID), MODEL.n_muscles))
    lower = np.zeros_like(upper)
    got = largest_loads(a, fixed, unit, lower, upper)
    ref = _reference(a, fixed, unit, lower, upper)
    np.testing.assert_array_equal(np.isnan(got.load), np.isnan(ref))
    np.testing.assert_allclose(got.load, ref, rtol=1e-9)
    assert np.array_equal(got.holdable, ~np.isnan(ref))
    if strength < 1:
        assert not got.holdable.all()  # 5 % of Fmax cannot hold every arm against gravity


def test_the_dual_is_the_derivative_in_the_fixed_torque() -> None:
    a = STATICS.moment_arms_m[:, 1:]
    fixed = -STATICS.gravity_torque_Nm[:, 1:]
    unit = -STATICS.load_torque_Nm[:, 1:]
    upper = np.broadcast_to(MODEL.muscle_parameters.fmax_N, (len(GRID), MODEL.n_muscles))
    lower = np.zeros_like(upper)
    got = largest_loads(a, fixed, unit, lower, upper)
    h = 1e-4
    for j in range(2):
        step = np.zeros(2)
        step[j] = h
        fd = (largest_loads(a, fixed + step, unit, lower, upper).load
              - largest_loads(a, fixed - step, unit, lower, upper).load) / (2 * h)
        ok = got.unique
        assert ok.mean() > 0.9
        np.testing.assert_allclose(-got.dual[ok, j], fd[ok], rtol=1e-6, atol=1e-9)


def test_no_load_torque_is_unbounded_and_degenerate_arms_go_to_the_lp() -> None:
    a = np.array([[[0.04, 0.02, -0.02]]])  # one joint, three muscles
    ones = np.ones((1, 3))
    got = largest_loads(a, [[0.0]], [[0.0]], 0 * ones, 100 * ones)
    assert got.load[0] == np.inf
    got = largest_loads(a, [[1.0]], [[0.1]], 0 * ones, 100 * ones)
    assert got.load[0] == pytest.approx((0.04 * 100 + 0.02 * 100 - 1.0) / 0.1, rel=1e-9)
    flat = np.array([[[0.04, 0.02], [0.0, 0.0]]])  # no muscle crosses the second joint
    got = largest_loads(flat, [[1.0, 0.0]], [[0.1, 0.0]], np.zeros((1, 2)), 100 * np.ones((1, 2)))
    assert got.by_lp[0] and got.load[0] == pytest.approx(50.0, rel=1e-8)


def test_bad_input_is_refused_with_the_shape_or_entry() -> None:
    ones = np.ones((1, 3))
    with pytest.raises(ValueError, match=r"shape \(N, J, K\)"):
        largest_loads(np.ones((4, 3)), np.ones((1, 4)), np.ones((1, 4)), ones, ones)
    with pytest.raises(ValueError, match="non-finite entry"):
        largest_loads(np.ones((1, 1, 3)), [[np.nan]], [[1.0]], ones, ones)
    with pytest.raises(ValueError, match="must not exceed"):
        largest_loads(np.ones((1, 1, 3)), [[0.0]], [[1.0]], 2 * ones, ones)


def test_more_than_three_joints_are_the_lp_row_by_row_with_its_dual() -> None:
    """Beyond 3 joints every row is HiGHS's LP: the same interval, and ``dual`` is its
    multipliers negated (``ds_max/db = -y``, checked by a finite difference)."""
    rng = np.random.default_rng(3)
    n, j, k = 6, 4, 9
    a = rng.normal(scale=0.03, size=(n, j, k))
    fixed = rng.normal(scale=2.0, size=(n, j))
    unit = rng.normal(scale=0.3, size=(n, j))
    lower, upper = np.zeros((n, k)), np.full((n, k), 400.0)
    got = largest_loads(a, fixed, unit, lower, upper)
    assert got.by_lp.all() and not got.failed.any()
    finite = 0
    for i in range(n):
        ref = load_interval(a[i], fixed[i], unit[i], lower[i], upper[i])
        row = got.interval(i)
        assert (row is None) == (ref is None)
        if ref is None:
            continue
        assert (row.lowest, row.highest) == (ref.lowest, ref.highest)
        if not np.isfinite(ref.highest):
            continue
        finite += 1
        np.testing.assert_array_equal(got.dual[i], -ref.highest_dual)
        assert got.unique[i]
        h = 1e-6
        for jj in range(j):
            step = np.zeros(j)
            step[jj] = h
            fd = (load_interval(a[i], fixed[i] + step, unit[i], lower[i], upper[i]).highest
                  - load_interval(a[i], fixed[i] - step, unit[i], lower[i], upper[i]).highest) / (2 * h)
            assert -got.dual[i, jj] == pytest.approx(fd, rel=1e-5, abs=1e-7)
        np.testing.assert_allclose(got.limit_share[i].sum(), 1.0, rtol=1e-12)
    assert finite >= 3  # the random rows include bounded intervals
