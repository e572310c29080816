"""Internal consistency of the Valdmanová & Čechová (2013) data transcribed in limbsim.models.paper_arm.paper.

Besides typos in the transcription, these tests pin down what the published numbers do and do
not satisfy, so later reproduction code does not build on a relation the paper does not obey.
The finding on Table 4's "Difference [%]" columns is written out in ``paper.TABLE_4``'s
docstring; ``test_table_4_differences_are_not_relative_differences`` checks it.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
from importlib import resources

import pytest

from limbsim.models.paper_arm import paper
from limbsim.models.paper_arm.paper import PaperObjective

# The model's muscle strings, in the order of limbsim/models/paper_arm/data/muscles.csv (MoBL-ARMS).
MODEL_STRINGS = (
    "BIClong BICshort BRA BRD TRIlong TRIlat TRImed ANC PT ECRL ECRB EDCL EDCR EDCM EDCI "
    "ECU FCU FCR FPL FDSL FDSR FDSM FDSI"
).split()

# Tolerances, each with its reason.
PRINT_HALF_ULP_ACTIVATION = 0.0005  # Table 4 activations are printed to 3 decimals
PRINT_HALF_ULP_PERCENT = 0.05  # Table 4 differences are printed to 1 decimal (one to 2)
TABLE_1_VS_3_N = 0.002  # N; Table 3 prints 1 mN; its F02 run sits 1.5 mN from Table 1's
FLOAT_EXACT = 1e-12  # transcribed decimals compared with the same decimals computed in float64


# --- Table 2 --------------------------------------------------------------------------------


def test_table_2_has_the_four_positions_in_radians() -> None:
    assert list(paper.TABLE_2_POSITIONS) == [1, 2, 3, 4]
    expected = {
        1: (0.0, 0.0, 0.0),
        2: (0.0, 0.75 * math.pi, 0.5 * math.pi),
        3: (0.0, 0.5 * math.pi, 0.5 * math.pi),
        4: (0.5 * math.pi, 0.5 * math.pi, 0.5 * math.pi),
    }
    for number, posture in paper.TABLE_2_POSITIONS.items():
        assert posture.number == number
        angles = (posture.arm_rad, posture.forearm_rad, posture.hand_rad)
        assert angles == pytest.approx(expected[number], abs=FLOAT_EXACT)
        # Radians, not degrees: every printed angle is between 0 and pi.
        assert all(0.0 <= a <= math.pi for a in angles)


def test_table_2_is_read_only() -> None:
    with pytest.raises(TypeError):
        paper.TABLE_2_POSITIONS[5] = paper.Posture(5, 0.0, 0.0, 0.0)  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.TABLE_2_POSITIONS[1].arm_rad = 1.0  # type: ignore[misc]


# --- Table 1 --------------------------------------------------------------------------------


def test_table_1_rows() -> None:
    assert [(o.value, r.iterations) for o, r in paper.TABLE_1.items()] == [
        ("F01", 4), ("F02", 2), ("F03", 20),
    ]
    for objective, row in paper.TABLE_1.items():
        assert row.objective is objective
    assert paper.TABLE_1["F02"].biceps_force_N == 138.707543  # string keys work (StrEnum)
    assert PaperObjective.F03.formula == "sum_k (F^k / F^k_max)^2"


def test_table_1_is_the_position_3_case_of_table_3() -> None:
    # Sec. 3.1 says F02 is used "for the following computation": Table 3, position 3, row 1.
    biceps_lh = paper.TABLE_3[0]
    assert biceps_lh.name == "biceps brachii (LH)"
    assert biceps_lh.force_at(3) == pytest.approx(
        paper.TABLE_1[PaperObjective.F02].biceps_force_N, abs=TABLE_1_VS_3_N
    )


# --- Table 3 --------------------------------------------------------------------------------


def test_table_3_has_15_numbered_rows() -> None:
    assert [row.id for row in paper.TABLE_3] == list(range(1, 16))
    assert len({row.name for row in paper.TABLE_3}) == 14  # "triceps brachii" is printed twice
    assert all(len(row.forces_N) == 4 for row in paper.TABLE_3)


def test_table_3_forces_are_tensions_zero_in_the_hanging_posture() -> None:
    for row in paper.TABLE_3:
        assert all(f >= 0.0 for f in row.forces_N)
        assert row.force_at(1) == 0.0  # position 1: limb hangs, the load passes the joints


def test_table_3_antagonists_stay_silent_and_agonists_grow() -> None:
    silent = {row.id for row in paper.TABLE_3 if not any(row.forces_N)}
    assert silent == {3, 4, 6, 8, 9, 10, 11}  # triceps, anconeus, the extensors
    for row in paper.TABLE_3:
        if row.id not in silent:
            # "the muscle activation grows up for the next static positions" (Sec. 3.2)
            assert 0.0 < row.force_at(2) < row.force_at(3) < row.force_at(4)


def test_table_3_rejects_unknown_position() -> None:
    with pytest.raises(ValueError, match=r"Position 5 is not in Table 2; .* 1, 2, 3, 4\."):
        paper.TABLE_3[0].force_at(5)


# --- Table 4 --------------------------------------------------------------------------------

OBJECTIVES = tuple(PaperObjective)


def test_table_4_rows_and_loads() -> None:
    assert [row.load_kg for row in paper.TABLE_4] == [0.5 * k for k in range(1, 11)]


def test_table_4_normalised_columns_end_at_one_and_increase() -> None:
    columns = {"measured": [r.measured_emg for r in paper.TABLE_4]}
    columns |= {o.value: [r.model(o) for r in paper.TABLE_4] for o in OBJECTIVES}
    for name, values in columns.items():
        assert values[-1] == 1.000, name  # Eq 14: the 5 kg case is the reference
        assert all(a < b for a, b in itertools.pairwise(values)), name
        assert all(0.0 < v <= 1.0 for v in values), name


def test_table_4_f01_and_f02_agree_as_the_text_says() -> None:
    for row in paper.TABLE_4:
        assert row.model_f01 == row.model_f02
    # ... but not their printed differences at 0.5 kg (13.06 vs 13.6), kept as printed.
    differing = [r.load_kg for r in paper.TABLE_4 if r.difference_f01_pct != r.difference_f02_pct]
    assert differing == [0.5]
    assert (paper.TABLE_4[0].difference_f01_pct, paper.TABLE_4[0].difference_f02_pct) == (
        13.06, 13.6,
    )
    assert all(r.difference_pct(o) == 0.0 for r in paper.TABLE_4[-1:] for o in OBJECTIVES)


def _relative_difference_range(
    model: float, measured: float, denominator: str
) -> tuple[float, float]:
    """Range of 100 |model - measured| / d over the rounding box of both printed values, %.

    ``d`` is the measured value, the model value or their mean. The extremes of this function
    over the box lie at its corners or where model = measured (the 5 kg row, at the centre), so
    the corners, edge midpoints and centre sampled here are enough.
    """
    h = PRINT_HALF_ULP_ACTIVATION
    values = []
    for dm, de in itertools.product((-h, 0.0, h), repeat=2):
        m, e = model + dm, measured + de
        d = {"measured": e, "model": m, "mean": 0.5 * (m + e)}[denominator]
        values.append(100.0 * abs(m - e) / d)
    return min(values) - PRINT_HALF_ULP_PERCENT, max(values) + PRINT_HALF_ULP_PERCENT


def _loads_where_printed_difference_fits(
    objective: PaperObjective, denominator: str
) -> list[float]:
    fits = []
    for row in paper.TABLE_4:
        lo, hi = _relative_difference_range(row.model(objective), row.measured_emg, denominator)
        if lo <= row.difference_pct(objective) <= hi:
            fits.append(row.load_kg)
    return fits


@pytest.mark.parametrize(
    ("objective", "denominator", "fitting_loads"),
    [
        (PaperObjective.F01, "measured", [2.5, 5.0]),
        (PaperObjective.F02, "measured", [2.5, 5.0]),
        (PaperObjective.F03, "measured", [5.0]),
        (PaperObjective.F01, "model", [2.5, 5.0]),
        (PaperObjective.F02, "model", [0.5, 2.5, 5.0]),
        (PaperObjective.F03, "model", [5.0]),
        (PaperObjective.F01, "mean", [2.5, 5.0]),
        (PaperObjective.F02, "mean", [2.5, 5.0]),
        (PaperObjective.F03, "mean", [5.0]),
    ],
)
def test_table_4_differences_are_not_relative_differences(
    objective: PaperObjective, denominator: str, fitting_loads: list[float]
) -> None:
    """The printed "Difference [%]" is not 100 |model - measured| / d for d = measured, model
    or their mean: allowing for all print rounding, it fits at most 3 of the 10 loads (one of
    them the trivial 5 kg reference). The exact loads are pinned so a transcription change
    shows up here."""
    assert _loads_where_printed_difference_fits(objective, denominator) == fitting_loads


def test_table_4_differences_do_not_follow_the_gap() -> None:
    rows = paper.TABLE_4[:-1]  # without the 5 kg reference
    gaps = [round(abs(r.model_f01 - r.measured_emg), 3) for r in rows]
    assert gaps == [0.029, 0.026, 0.023, 0.019, 0.016, 0.012, 0.009, 0.006, 0.003]
    relative = [g / r.measured_emg for g, r in zip(gaps, rows)]
    assert all(a > b for a, b in itertools.pairwise(relative))  # falls with load ...
    printed = [r.difference_f01_pct for r in rows]
    assert not all(a >= b for a, b in itertools.pairwise(printed))  # ... the printed one doesn't
    # At 3.0 kg F03 is much farther from the measurement than F01 but printed as closer.
    row = paper.TABLE_4[5]
    assert row.load_kg == 3.0
    assert abs(row.model_f03 - row.measured_emg) > 5 * abs(row.model_f01 - row.measured_emg)
    assert row.difference_f03_pct < row.difference_f01_pct


def test_table_4_measured_column_is_nearly_a_straight_line() -> None:
    for row in paper.TABLE_4:
        line = (row.load_kg + 0.5) / 5.5
        truncated = math.floor(line * 1000 + 1e-9) / 1000  # 1e-9: 5.5/5.5 * 1000 rounding
        if row.load_kg >= 2.0:
            assert row.measured_emg == pytest.approx(truncated, abs=FLOAT_EXACT)
        else:
            assert 0.0015 < line - row.measured_emg < 0.0019


def test_table_4_row_accessors() -> None:
    row = paper.TABLE_4[3]
    assert (row.model("F03"), row.difference_pct(PaperObjective.F03)) == (0.411, 21.9)
    with pytest.raises(ValueError, match=r"Unknown objective 'F04'; the paper's are F01, F02"):
        row.model("F04")


# --- load cases -----------------------------------------------------------------------------


def test_load_cases() -> None:
    assert set(paper.LOAD_CASES) == {"Table 1", "Table 3", "Table 4"}
    t1, t3, t4 = (paper.LOAD_CASES[k] for k in ("Table 1", "Table 3", "Table 4"))
    for case in (t1, t3):
        assert case.forces_N == (30.0,)
        assert case.point is paper.LoadPoint.HAND_END
        assert case.masses_kg is None
    assert t3.positions == (1, 2, 3, 4) and t1.positions == (3,) and t4.positions == (3,)
    assert t4.point is paper.LoadPoint.HAND_CENTRE_OF_GRAVITY
    assert t4.masses_kg == tuple(r.load_kg for r in paper.TABLE_4)
    assert t4.forces_N == pytest.approx([9.81 * 0.5 * k for k in range(1, 11)], rel=FLOAT_EXACT)
    assert paper.GRAVITY_M_PER_S2 == 9.81
    for case in paper.LOAD_CASES.values():
        assert case.table in paper.LOAD_CASES
        assert case.direction == (0.0, 0.0, -1.0)  # vertically down, global Z is cranial
        assert set(case.positions) <= set(paper.TABLE_2_POSITIONS)


# --- mapping to the model's muscle strings --------------------------------------------------


def test_model_strings_match_the_package_muscle_table() -> None:
    text = resources.files("limbsim.models.paper_arm.data").joinpath("muscles.csv").read_text()
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    assert [row["name"] for row in rows] == MODEL_STRINGS


def test_mapping_covers_every_model_string_once() -> None:
    assert list(paper.TABLE_3_MODEL_MUSCLES) == [row.id for row in paper.TABLE_3]
    mapped = [s for strings in paper.TABLE_3_MODEL_MUSCLES.values() for s in strings]
    assert len(mapped) == len(set(mapped)), "a model string is mapped to two rows"
    assert all(strings for strings in paper.TABLE_3_MODEL_MUSCLES.values())
    assert paper.MODEL_MUSCLES_NOT_IN_TABLE_3 == ("BICshort",)
    assert sorted(mapped + list(paper.MODEL_MUSCLES_NOT_IN_TABLE_3)) == sorted(MODEL_STRINGS)


def test_mapping_pairs_names_sensibly() -> None:
    by_id = {row.id: row.name for row in paper.TABLE_3}
    m = paper.TABLE_3_MODEL_MUSCLES
    assert by_id[1] == "biceps brachii (LH)" and m[1] == ("BIClong",)
    assert by_id[3] == by_id[4] == "triceps brachii"
    assert m[3] == ("TRIlong",) and m[4] == ("TRIlat", "TRImed")
    assert by_id[10] == "extensor dig. com." and all(s.startswith("EDC") for s in m[10])
    assert by_id[15] == "flexor dig. sub." and all(s.startswith("FDS") for s in m[15])
