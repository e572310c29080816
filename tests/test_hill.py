"""Tests of limbsim.models.paper_arm.hill: hand-computed values, properties, a scalar reference loop, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from limbsim.models.paper_arm import hill as muscle
from limbsim.models.paper_arm.hill import HillParameters, MuscleParameters

# Tolerances, each with its reason.
EXACT_REL = 1e-12  # one exp/expm1 and a few products in float64: a few ulps, far below 1e-12
ROUND_TRIP_REL = 1e-9  # force -> activation -> force subtracts F_PE; cancellation loses digits
                       # when F_PE >> a F_CE, bounded here because strain <= 0.6 keeps
                       # F_PE <= Fmax and F_CE >= Fmax exp(-2.25)

FMAX = 500.0  # N, a round test force
LOPT = 0.1  # m, a round optimal fibre length
E_MINUS_1 = 0.36787944117144233  # exp(-1), for F_l at strain ±C_sh = ±0.4


def _muscles(**overrides: object) -> MuscleParameters:
    """Three strings with round numbers; keyword arguments replace fields."""
    fields: dict[str, object] = dict(
        names=("A", "B", "C"),
        fmax_N=np.array([500.0, 1000.0, 250.0]),
        optimal_fibre_length_m=np.array([0.1, 0.2, 0.05]),
        tendon_slack_length_m=np.array([0.2, 0.1, 0.3]),
        pennation_rad=np.array([0.0, 0.1, 0.2]),
        pcsa_m2=np.array([500.0, 1000.0, 250.0]) / 0.3e6,
    )
    fields.update(overrides)
    return MuscleParameters(**fields)  # type: ignore[arg-type]


# --- reference implementation: plain Python scalars, written from Eqs 10, 11, 13 -----------


def _ref_fl(l: float, lopt: float, fmax: float) -> float:
    return fmax * math.exp(-(((l / lopt - 1.0) / 0.4) ** 2))


def _ref_fpe(l: float, lopt: float, fmax: float) -> float:
    if l < lopt:
        return 0.0
    return fmax / (math.exp(5.0) - 1.0) * (math.exp(5.0 / 0.6 * (l / lopt - 1.0)) - 1.0)


# --- HillParameters --------------------------------------------------------------------------


def test_hill_parameters_default_to_the_paper() -> None:
    p = HillParameters()
    assert (p.c_sh, p.c_pe, p.pe_max) == (0.4, 5.0, 0.6)


@pytest.mark.parametrize("field", ["c_sh", "c_pe", "pe_max"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, True])
def test_hill_parameters_reject_non_positive(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"HillParameters\.{field} = .* positive finite"):
        HillParameters(**{field: value})


def test_hill_parameters_are_frozen() -> None:
    with pytest.raises(AttributeError):
        HillParameters().c_sh = 0.5  # type: ignore[misc]


# --- active force-length (Eq 10) -------------------------------------------------------------


def test_active_force_is_fmax_at_optimal_length() -> None:
    assert muscle.active_force_length(LOPT, LOPT, FMAX) == pytest.approx(FMAX, rel=EXACT_REL)


@pytest.mark.parametrize("ratio", [1.4, 0.6])
def test_active_force_is_fmax_over_e_at_strain_c_sh(ratio: float) -> None:
    # ((ratio - 1)/0.4)^2 = 1, so F_l = Fmax exp(-1).
    expected = FMAX * E_MINUS_1
    got = muscle.active_force_length(ratio * LOPT, LOPT, FMAX)
    assert got == pytest.approx(expected, rel=EXACT_REL)


def test_active_force_uses_c_sh() -> None:
    # Strain 0.2 with C_sh = 0.2 is again one width: Fmax/e.
    got = muscle.active_force_length(1.2 * LOPT, LOPT, FMAX, params=HillParameters(c_sh=0.2))
    assert got == pytest.approx(FMAX * E_MINUS_1, rel=EXACT_REL)


@given(st.floats(min_value=0.0, max_value=0.99))
def test_active_force_is_symmetric_in_strain(d: float) -> None:
    long = muscle.active_force_length(LOPT * (1 + d), LOPT, FMAX)
    short = muscle.active_force_length(LOPT * (1 - d), LOPT, FMAX)
    assert long == pytest.approx(short, rel=1e-9)  # 1 ± d rounds differently: ~1e-16 in strain
    assert 0.0 < long <= FMAX


# --- passive force (Eq 11, slack below l_opt) ------------------------------------------------


def test_passive_force_is_zero_at_optimal_length() -> None:
    assert muscle.passive_force(LOPT, LOPT, FMAX) == 0.0


@pytest.mark.parametrize("ratio", [0.3, 0.6, 0.9, 0.999999])
def test_passive_force_is_slack_below_optimal_length(ratio: float) -> None:
    # Eq 11 as printed would give Fmax (exp(5/0.6 (ratio-1)) - 1)/(exp(5) - 1) < 0 here.
    printed = FMAX * (math.exp(5.0 / 0.6 * (ratio - 1.0)) - 1.0) / (math.exp(5.0) - 1.0)
    assert printed < 0.0
    assert muscle.passive_force(ratio * LOPT, LOPT, FMAX) == 0.0


def test_passive_force_hand_value_at_strain_0_4() -> None:
    expected = FMAX * (math.exp(5.0 * 0.4 / 0.6) - 1.0) / (math.exp(5.0) - 1.0)  # 0.18337... Fmax
    got = muscle.passive_force(1.4 * LOPT, LOPT, FMAX)
    assert got == pytest.approx(expected, rel=EXACT_REL)
    assert got == pytest.approx(0.18337 * FMAX, rel=1e-4)  # printed to 5 digits


def test_passive_force_reaches_fmax_at_pe_max() -> None:
    # Strain PE_max = 0.6: exp(C_PE) - 1 over exp(C_PE) - 1.
    assert muscle.passive_force(1.6 * LOPT, LOPT, FMAX) == pytest.approx(FMAX, rel=EXACT_REL)


@given(st.lists(st.floats(min_value=0.2, max_value=1.8), min_size=2, max_size=30))
def test_passive_force_is_monotonic(ratios: list[float]) -> None:
    ratios = sorted(ratios)
    f = muscle.passive_force(np.array(ratios) * LOPT, LOPT, FMAX)
    assert np.all(np.diff(f) >= 0.0)
    assert np.all(f >= 0.0)
    above = np.array(ratios) > 1.0
    assert np.all(f[above] > 0.0)
    assert np.all(f[~above] == 0.0)


# --- batched path against the scalar reference loop -----------------------------------------


def test_batched_curves_match_scalar_loop() -> None:
    rng = np.random.default_rng(0)
    lopt = np.array([0.1, 0.2, 0.05, 0.12])
    fmax = np.array([500.0, 1000.0, 250.0, 80.0])
    length = lopt * rng.uniform(0.4, 1.7, size=(6, 5, 4))  # (batch1, batch2, K)
    force = fmax * rng.uniform(0.0, 1.0, size=(6, 5, 4))
    fl = muscle.active_force_length(length, lopt, fmax)
    fpe = muscle.passive_force(length, lopt, fmax)
    a = muscle.activation(force, length, lopt, fmax)
    assert fl.shape == fpe.shape == a.shape == (6, 5, 4)
    for idx in np.ndindex(length.shape):
        k = idx[-1]
        ref_fl = _ref_fl(length[idx], lopt[k], fmax[k])
        ref_fpe = _ref_fpe(length[idx], lopt[k], fmax[k])
        assert fl[idx] == pytest.approx(ref_fl, rel=EXACT_REL)
        assert fpe[idx] == pytest.approx(ref_fpe, rel=EXACT_REL, abs=1e-12 * fmax[k])
        assert a[idx] == pytest.approx((force[idx] - ref_fpe) / ref_fl, rel=1e-10)


# --- activation (Eq 13) and normalisation (Eq 14) -------------------------------------------


def test_activation_hand_values() -> None:
    # At l_opt: F_CE = Fmax, F_PE = 0, so N_a = F / Fmax.
    assert muscle.activation(0.25 * FMAX, LOPT, LOPT, FMAX) == pytest.approx(0.25, rel=EXACT_REL)
    # At 1.4 l_opt: N_a = (F - F_PE)/(Fmax/e).
    fpe = FMAX * (math.exp(5.0 * 0.4 / 0.6) - 1.0) / (math.exp(5.0) - 1.0)
    expected = (300.0 - fpe) / (FMAX * E_MINUS_1)
    got = muscle.activation(300.0, 1.4 * LOPT, LOPT, FMAX)
    assert got == pytest.approx(expected, rel=EXACT_REL)


def test_activation_is_not_clipped() -> None:
    # Zero force on a stretched muscle: the passive force alone is too much, N_a < 0.
    assert muscle.activation(0.0, 1.3 * LOPT, LOPT, FMAX) < 0.0
    # More than the muscle can give at l_opt: N_a > 1.
    assert muscle.activation(1.5 * FMAX, LOPT, LOPT, FMAX) == pytest.approx(1.5, rel=EXACT_REL)


@settings(max_examples=200)
@given(
    a=st.floats(min_value=0.0, max_value=1.0),
    ratio=st.floats(min_value=0.4, max_value=1.6),
)
def test_activation_round_trips_force(a: float, ratio: float) -> None:
    length = ratio * LOPT
    fce = muscle.active_force_length(length, LOPT, FMAX)
    fpe = muscle.passive_force(length, LOPT, FMAX)
    force = a * fce + fpe
    back = muscle.activation(force, length, LOPT, FMAX)
    assert back == pytest.approx(a, rel=ROUND_TRIP_REL, abs=ROUND_TRIP_REL)


def test_normalize_activation_is_one_at_reference_case() -> None:
    # Rows: loads 0.5, 2.5, 5.0 kg; columns: two muscles. Reference = last row (5 kg).
    a = np.array([[0.05, 0.02], [0.25, 0.10], [0.50, 0.20]])
    norm = muscle.normalize_activation(a, a[-1])
    np.testing.assert_allclose(norm[-1], [1.0, 1.0], rtol=0, atol=0)
    np.testing.assert_allclose(norm[0], [0.1, 0.1], rtol=EXACT_REL)


@pytest.mark.parametrize("bad", [0.0, -0.1])
def test_normalize_activation_rejects_inactive_reference(bad: float) -> None:
    with pytest.raises(ValueError, match=r"index \(1,\) is .*must be positive.*5 kg"):
        muscle.normalize_activation(np.ones((2, 2)), np.array([0.5, bad]))


def test_normalize_activation_rejects_mismatched_shapes() -> None:
    with pytest.raises(ValueError, match=r"do not broadcast: activation \(2, 3\)"):
        muscle.normalize_activation(np.ones((2, 3)), np.ones(2))


# --- fibre length ----------------------------------------------------------------------------


def test_fibre_length_is_mtu_minus_slack() -> None:
    mtu = np.array([[0.35, 0.4, 0.36], [0.30, 0.25, 0.32]])
    slack = np.array([0.2, 0.1, 0.3])
    np.testing.assert_allclose(
        muscle.fibre_length(mtu, slack), [[0.15, 0.3, 0.06], [0.10, 0.15, 0.02]], rtol=1e-12
    )


def test_fibre_length_error_names_the_muscle() -> None:
    mtu = np.array([[0.35, 0.4, 0.36], [0.30, 0.25, 0.29]])  # C at batch 1: 0.29 - 0.3 < 0
    with pytest.raises(ValueError, match=r"Muscle 'C' at batch index \(1,\).*-0\.01 m.*0\.29 m"):
        muscle.fibre_length(mtu, np.array([0.2, 0.1, 0.3]), names=("A", "B", "C"))


def test_fibre_length_zero_is_rejected_without_names() -> None:
    with pytest.raises(ValueError, match=r"Entry \(1,\) has fibre length 0 m"):
        muscle.fibre_length(np.array([0.3, 0.1]), np.array([0.2, 0.1]))


# --- MuscleParameters, HillState, hill_state ------------------------------------------------


def test_muscle_parameters_are_read_only_arrays() -> None:
    m = _muscles()
    assert len(m) == 3 and m.index("B") == 1
    with pytest.raises(ValueError):
        m.fmax_N[0] = 1.0
    with pytest.raises(AttributeError):
        m.fmax_N = np.ones(3)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "values", "pattern"),
    [
        ("fmax_N", [500.0, -1.0, 250.0], r"Muscle 'B' has fmax_N = -1\.0 N; it must be a positive"),
        ("optimal_fibre_length_m", [0.1, 0.2, np.nan], r"Muscle 'C' has optimal_fibre_length_m"),
        ("tendon_slack_length_m", [0.0, 0.1, 0.3], r"Muscle 'A' has tendon_slack_length_m = 0"),
        ("pcsa_m2", [1e-3, np.inf, 1e-3], r"Muscle 'B' has pcsa_m2 = inf"),
        ("pennation_rad", [0.0, 1.6, 0.0], r"Muscle 'B' has pennation_rad = 1\.6 rad.*\[0, pi/2\)"),
        ("fmax_N", [500.0, 1000.0], r"fmax_N has shape \(2,\); expected \(3,\)"),
    ],
)
def test_muscle_parameters_validation_names_the_muscle(
    field: str, values: list[float], pattern: str
) -> None:
    with pytest.raises(ValueError, match=pattern):
        _muscles(**{field: np.array(values)})


def test_muscle_parameters_reject_repeated_and_empty_names() -> None:
    with pytest.raises(ValueError, match=r"'A' occur more than once"):
        _muscles(names=("A", "B", "A"))
    with pytest.raises(ValueError, match=r"non-empty strings"):
        _muscles(names=("A", "", "C"))


def test_unknown_muscle_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"Unknown muscle 'X'; the parameters have A, B, C\."):
        _muscles().index("X")


def test_hill_state_composes_the_curves_and_round_trips() -> None:
    m = _muscles()
    mtu = m.tendon_slack_length_m + m.optimal_fibre_length_m * np.array(
        [[1.0, 1.4, 0.8], [1.2, 0.9, 1.0]]
    )
    state = muscle.hill_state(mtu, m)
    assert state.names == ("A", "B", "C")
    np.testing.assert_allclose(state.fibre_length_m / m.optimal_fibre_length_m,
                               [[1.0, 1.4, 0.8], [1.2, 0.9, 1.0]], rtol=1e-12)
    np.testing.assert_allclose(state.active_force_N[0, 0], 500.0, rtol=EXACT_REL)
    np.testing.assert_allclose(state.active_force_N[0, 1], 1000.0 * E_MINUS_1, rtol=1e-11)
    assert state.passive_force_N[0, 2] == 0.0 and state.passive_force_N[0, 1] > 0.0
    a = np.array([0.1, 0.5, 0.9])
    np.testing.assert_allclose(state.activation(state.force(a)), np.broadcast_to(a, (2, 3)),
                               rtol=ROUND_TRIP_REL)


def test_hill_state_rejects_wrong_muscle_count() -> None:
    with pytest.raises(ValueError, match=r"shape \(2, 2\); expected \(\.\.\., 3\)"):
        muscle.hill_state(np.ones((2, 2)), _muscles())


def test_hill_state_names_the_muscle_with_a_short_path() -> None:
    m = _muscles()
    with pytest.raises(ValueError, match=r"Muscle 'C' has fibre length"):
        muscle.hill_state(np.array([0.35, 0.4, 0.25]), m)


# --- invalid curve inputs --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        ((0.0, LOPT, FMAX), r"fibre_length_m is 0\.0 m at index \(\)"),
        ((LOPT, -LOPT, FMAX), r"optimal_fibre_length_m is -0\.1 m"),
        ((LOPT, LOPT, 0.0), r"fmax_N is 0\.0 N"),
        ((np.nan, LOPT, FMAX), r"fibre_length_m has the non-finite value nan"),
    ],
)
def test_curves_reject_invalid_inputs(args: tuple[float, float, float], pattern: str) -> None:
    for curve in (muscle.active_force_length, muscle.passive_force):
        with pytest.raises(ValueError, match=pattern):
            curve(*args)


def test_activation_rejects_non_finite_force_and_vanishing_active_force() -> None:
    with pytest.raises(ValueError, match=r"force_N has the non-finite value inf"):
        muscle.activation(np.inf, LOPT, LOPT, FMAX)
    with pytest.raises(ValueError, match=r"F_CE is 0 .*strain l/l_opt - 1 = 29"):
        # Strain 29 = 72.5 C_sh: exp(-72.5^2) underflows; also far beyond any real muscle.
        muscle.activation(1.0, 30 * LOPT, LOPT, FMAX)


def test_curves_reject_shapes_that_do_not_broadcast() -> None:
    with pytest.raises(ValueError, match=r"Shapes do not broadcast: fibre_length_m \(2, 3\)"):
        muscle.active_force_length(np.ones((2, 3)), np.ones(2), np.ones(2))


# --- HillCurves: the unvalidated evaluator the solvers use -----------------------------------


def test_hill_curves_equal_the_validated_functions_bit_for_bit() -> None:
    m = _muscles()
    params = HillParameters(c_sh=0.5, c_pe=4.0, pe_max=0.7)
    rng = np.random.default_rng(3)
    mtu = m.tendon_slack_length_m + m.optimal_fibre_length_m * rng.uniform(0.3, 1.8, (50, 3))
    fibre, active, passive, slack = muscle.HillCurves(m, params).at(mtu)
    state = muscle.hill_state(mtu, m, params=params)
    assert not slack.any()
    assert np.array_equal(fibre, state.fibre_length_m)
    assert np.array_equal(active, state.active_force_N)
    assert np.array_equal(passive, state.passive_force_N)
    for (i, k), l in np.ndenumerate(fibre):  # and the plain-Python Eqs 10-11 (paper params)
        lopt, fmax = m.optimal_fibre_length_m[k], m.fmax_N[k]
        got = muscle.HillCurves(m).at(mtu[i])
        assert got[1][k] == pytest.approx(_ref_fl(l, lopt, fmax), rel=EXACT_REL)
        assert got[2][k] == pytest.approx(_ref_fpe(l, lopt, fmax), rel=EXACT_REL, abs=1e-12)


def test_one_posture_of_taut_strings_equals_the_batch_path_bit_for_bit() -> None:
    """HillCurves.at of one posture whose strings are all taut (its in-place path) gives what
    the general path gives for the same lengths as a row of a batch, bit for bit."""
    m = _muscles()
    params = HillParameters(c_sh=0.5, c_pe=4.0, pe_max=0.7)
    curves = muscle.HillCurves(m, params)
    rng = np.random.default_rng(11)
    mtu = m.tendon_slack_length_m + m.optimal_fibre_length_m * rng.uniform(0.3, 1.8, (40, 3))
    batch = curves.at(mtu)
    for i in range(len(mtu)):
        one = curves.at(mtu[i])
        for got, want in zip(one, batch):
            assert np.array_equal(got, want[i])
        assert not one[3].flags.writeable  # the shared mask of no slack string


def test_hill_curves_give_slack_strings_no_force() -> None:
    m = _muscles()
    mtu = m.tendon_slack_length_m + np.array([0.05, 0.0, -0.01])  # B at, C below its tendon
    fibre, active, passive, slack = muscle.HillCurves(m).at(mtu)
    assert slack.tolist() == [False, True, True]
    assert active[1:].tolist() == [0.0, 0.0] and passive[1:].tolist() == [0.0, 0.0]
    np.testing.assert_allclose(fibre, [0.05, 0.0, -0.01], rtol=0, atol=1e-15)
    assert active[0] == pytest.approx(_ref_fl(0.05, 0.1, 500.0), rel=EXACT_REL)
    with pytest.raises(ValueError, match="fibre length"):  # the validated path refuses them
        muscle.hill_state(mtu, m)
