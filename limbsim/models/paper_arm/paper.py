"""The source paper's cases and published numbers, transcribed as typed constants.

Source: Valdmanová L., Čechová H. (2013). *Three-body segment musculoskeletal model of the upper
limb.* © 2013 University of West Bohemia. All rights reserved. (The transcribed text names no
journal, volume or pages. The journal's own article page, acm.kme.zcu.cz/article/view/175, lists
it in *Applied and Computational Mechanics* 7(1), published 30 June 2013; page numbers are not
confirmed here.)

This module holds only what the paper publishes, plus the minimum limbsim needs to read it:

- :data:`TABLE_2_POSITIONS` -- the four tested postures (Table 2), in radians.
- :data:`TABLE_1` -- iterations and biceps force of the three objectives (Table 1).
- :data:`TABLE_3` -- the forces of the 15 muscles in the four postures (Table 3).
- :data:`TABLE_4` -- measured and computed normalised biceps activations for 0.5-5 kg (Table 4).
- :data:`LOAD_CASES` -- the external loads behind Tables 1, 3 and 4.
- :data:`TABLE_3_MODEL_MUSCLES` -- which of limbsim's muscle strings stand for each Table 3 row.
  This is limbsim's assumption, not the paper's data; its docstring says where it is a choice.

Numbers are kept exactly as printed (including apparent misprints, which the docstrings point
out); units are SI (N, kg, rad) and Table 4's differences are percent. The functions that
reproduce these tables with limbsim's model and set them side by side belong below the data
section of this module; they are not written yet.

Example::

    from limbsim.models.paper_arm import paper

    paper.TABLE_2_POSITIONS[3].forearm_rad          # pi/2
    paper.TABLE_3[0].force_at(3)                    # 138.706 N, biceps brachii (LH)
    [row.measured_emg for row in paper.TABLE_4]     # 0.180 ... 1.000
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

__all__ = [
    "CITATION",
    "GRAVITY_M_PER_S2",
    "Posture",
    "TABLE_2_POSITIONS",
    "PaperObjective",
    "Table1Row",
    "TABLE_1",
    "Table3Row",
    "TABLE_3",
    "Table4Row",
    "TABLE_4",
    "LoadPoint",
    "LoadCase",
    "LOAD_CASES",
    "TABLE_3_MODEL_MUSCLES",
    "MODEL_MUSCLES_NOT_IN_TABLE_3",
]

CITATION = (
    "Valdmanová L., Čechová H. (2013). Three-body segment musculoskeletal model of the upper "
    "limb. © 2013 University of West Bohemia."
)

GRAVITY_M_PER_S2 = 9.81
"""Gravitational acceleration the paper uses (Sec. 2.4, Eq 2), m/s²."""

# ============================================================================================
# Published data
# ============================================================================================


@dataclass(frozen=True)
class Posture:
    """One tested posture of Table 2: absolute segment rotations, rad.

    Each angle is the rotation of the whole segment from the initial posture (the limb hanging
    freely along the body, palm forward; Sec. 2.2), in the plane of motion, not the angle of a
    joint relative to the segment above it. The joint angles are therefore differences:
    shoulder = ``arm_rad``, elbow = ``forearm_rad - arm_rad``, wrist = ``hand_rad -
    forearm_rad``. Table 3 supports reading the angles as absolute: positions 3 and 4 both put
    the forearm horizontal (absolute ``pi/2``) and give nearly the same forces, whereas as
    relative joint angles position 4 would point the forearm straight up and leave the elbow
    flexors almost unloaded.

    Attributes:
        number: Position number of Table 2 (1-4).
        arm_rad: Arm (upper arm) rotation, rad.
        forearm_rad: Forearm rotation, rad.
        hand_rad: Hand rotation, rad.
    """

    number: int
    arm_rad: float
    forearm_rad: float
    hand_rad: float


TABLE_2_POSITIONS: Mapping[int, Posture] = MappingProxyType(
    {
        1: Posture(1, 0.0, 0.0, 0.0),
        2: Posture(2, 0.0, 3.0 * math.pi / 4.0, math.pi / 2.0),
        3: Posture(3, 0.0, math.pi / 2.0, math.pi / 2.0),
        4: Posture(4, math.pi / 2.0, math.pi / 2.0, math.pi / 2.0),
    }
)
"""Table 2: position number -> :class:`Posture` (absolute segment rotations, rad).

Position 3 (arm hanging, elbow at a right angle, wrist straight) is also the posture of
Table 1 (Sec. 3.1 describes it) and, as limbsim reads Sec. 4.1, of the EMG experiment of Table 4.
"""


class PaperObjective(enum.StrEnum):
    """The paper's three force-sharing objectives (Sec. 2.5), by their Table 1 aliases.

    ``F01 = sum F_k^2`` (forces), ``F02 = sum sigma_k^3`` (average stresses ``F_k / PCSA_k``),
    ``F03 = sum (F_k / Fmax_k)^2`` (normalised forces). The paper uses F02 after Table 1.
    """

    F01 = "F01"
    F02 = "F02"
    F03 = "F03"

    @property
    def formula(self) -> str:
        """The objective as printed in Table 1, in plain text."""
        return _OBJECTIVE_FORMULAS[self]


_OBJECTIVE_FORMULAS = {
    PaperObjective.F01: "sum_k (F^k)^2",
    PaperObjective.F02: "sum_k (sigma^k)^3",
    PaperObjective.F03: "sum_k (F^k / F^k_max)^2",
}


@dataclass(frozen=True)
class Table1Row:
    """One row of Table 1 ("Comparison of used objective functions").

    Attributes:
        objective: The objective function.
        iterations: SLSQP iterations reported.
        biceps_force_N: "Force of the biceps brachii muscle", N, printed with digit groups
            (``138.708 108``). It matches Table 3's "biceps brachii (LH)" row at position 3
            (138.706 N with F02), so it is that string's force.
    """

    objective: PaperObjective
    iterations: int
    biceps_force_N: float


TABLE_1: Mapping[PaperObjective, Table1Row] = MappingProxyType(
    {
        PaperObjective.F01: Table1Row(PaperObjective.F01, 4, 138.708108),
        PaperObjective.F02: Table1Row(PaperObjective.F02, 2, 138.707543),
        PaperObjective.F03: Table1Row(PaperObjective.F03, 20, 135.844856),
    }
)
"""Table 1: objective -> iterations and biceps force (position 3, 30 N at the hand).

Keys are :class:`PaperObjective` members; being string enums they also accept ``"F01"`` etc.
"""


@dataclass(frozen=True)
class Table3Row:
    """One row of Table 3: a muscle's force in the four postures of Table 2.

    The table's caption reads "Resulting forces generated by the biceps brachii muscle for
    different static position", but its rows are fifteen different muscles. The paper computes
    them with objective F02 (Sec. 3.1) and a 30 N load at the end of the hand (Sec. 3.2).

    Attributes:
        id: Row ID as printed (1-15).
        name: Muscle name as printed; names the layout broke over two lines are joined with a
            space ("extensor carpi radialis longus"), abbreviations kept ("extensor dig. com.").
        forces_N: Forces at positions 1, 2, 3, 4, N.
    """

    id: int
    name: str
    forces_N: tuple[float, float, float, float]

    def force_at(self, position: int) -> float:
        """Force at Table 2 position ``position`` (1-4), N.

        Raises:
            ValueError: If ``position`` is not 1, 2, 3 or 4.
        """
        if position not in TABLE_2_POSITIONS:
            raise ValueError(
                f"Position {position!r} is not in Table 2; the paper's positions are "
                f"{', '.join(map(str, TABLE_2_POSITIONS))}."
            )
        return self.forces_N[position - 1]


TABLE_3: tuple[Table3Row, ...] = (
    Table3Row(1, "biceps brachii (LH)", (0.0, 125.981, 138.706, 139.191)),
    Table3Row(2, "brachioradialis", (0.0, 169.028, 215.142, 215.892)),
    Table3Row(3, "triceps brachii", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(4, "triceps brachii", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(5, "brachialis", (0.0, 59.334, 74.492, 75.500)),
    Table3Row(6, "anconeus", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(7, "pronator teres", (0.0, 273.811, 351.334, 354.255)),
    Table3Row(8, "extensor carpi radialis longus", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(9, "extensor carpi radialis brevis", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(10, "extensor dig. com.", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(11, "extensor car. ul.", (0.0, 0.0, 0.0, 0.0)),
    Table3Row(12, "flexor car. ul.", (0.0, 55.929, 73.162, 74.357)),
    Table3Row(13, "flexor carpi radialis", (0.0, 42.636, 57.842, 58.786)),
    Table3Row(14, "flexor pollicis longus", (0.0, 68.861, 93.420, 94.945)),
    Table3Row(15, "flexor dig. sub.", (0.0, 14.896, 20.209, 23.200)),
)
"""Table 3: the 15 rows in printed order (``TABLE_3[i].id == i + 1``)."""


@dataclass(frozen=True)
class Table4Row:
    """One row of Table 4: normalised biceps activations at one hung load.

    Activations are normalised by the 5 kg case (Eq 14), dimensionless. Column assignment:
    the extracted header puts "Model" over the first numeric column and "Experiment" over the
    F01-F03 columns, but the paper's text calls F01-F03 the model results ("the values of
    normalized muscle activations ... are the same using the first and the second objective
    function"), so the first column is the measured EMG and the next three are the model.

    Attributes:
        load_kg: Mass hung at the hand's centre of gravity, kg.
        measured_emg: Measured normalised EMG activation of biceps brachii.
        model_f01, model_f02, model_f03: Computed normalised activation with each objective.
        difference_f01_pct, difference_f02_pct, difference_f03_pct: "Difference [%]" as
            printed. These are NOT ``|model - measured| / measured`` (see :data:`TABLE_4`).
    """

    load_kg: float
    measured_emg: float
    model_f01: float
    model_f02: float
    model_f03: float
    difference_f01_pct: float
    difference_f02_pct: float
    difference_f03_pct: float

    def model(self, objective: PaperObjective | str) -> float:
        """Computed normalised activation for ``objective`` (F01, F02 or F03)."""
        return float(getattr(self, f"model_{_objective(objective).name.lower()}"))

    def difference_pct(self, objective: PaperObjective | str) -> float:
        """Printed "Difference [%]" for ``objective`` (F01, F02 or F03)."""
        return float(getattr(self, f"difference_{_objective(objective).name.lower()}_pct"))


TABLE_4: tuple[Table4Row, ...] = (
    Table4Row(0.5, 0.180, 0.209, 0.209, 0.203, 13.06, 13.6, 16.1),
    Table4Row(1.0, 0.271, 0.297, 0.297, 0.294, 12.6, 12.6, 13.5),
    Table4Row(1.5, 0.362, 0.385, 0.385, 0.383, 8.6, 8.6, 9.1),
    Table4Row(2.0, 0.454, 0.473, 0.473, 0.411, 10.1, 10.1, 21.9),
    Table4Row(2.5, 0.545, 0.561, 0.561, 0.488, 2.9, 2.9, 15.6),
    Table4Row(3.0, 0.636, 0.648, 0.648, 0.564, 9.6, 9.6, 4.5),
    Table4Row(3.5, 0.727, 0.736, 0.736, 0.735, 11.3, 11.3, 11.2),
    Table4Row(4.0, 0.818, 0.824, 0.824, 0.823, 3.3, 3.3, 3.1),
    Table4Row(4.5, 0.909, 0.912, 0.912, 0.912, 13.3, 13.3, 13.3),
    Table4Row(5.0, 1.000, 1.000, 1.000, 1.000, 0.00, 0.0, 0.0),
)
"""Table 4: rows for 0.5-5.0 kg in steps of 0.5 kg, values as printed.

What the printed "Difference [%]" columns are not (checked in ``tests/test_paper_data.py``):

- They are not ``|model - measured| / measured``, nor the same over the model value or over the
  mean of the two, nor the absolute difference in percentage points. Allowing for the 3-decimal
  rounding of both activations (±0.0005 each) and the 1-decimal rounding of the percentage,
  ``|model - measured| / measured`` agrees with the printed value only at 2.5 kg (F01 and F02:
  2.94 % vs 2.9) and trivially at 5 kg; over the model value it also fits F02 at 0.5 kg
  (13.9 ± 0.5 % vs 13.6). For F03 it agrees at no load but 5 kg.
- ``|F01 - measured|`` falls steadily with load (0.029, 0.026, ..., 0.003, 0), so any
  relative difference of the printed activations does too (16.1 % at 0.5 kg to 0.33 % at
  4.5 kg), while the printed F01 column goes up and down (13.06, 12.6, 8.6, 10.1, 2.9, 9.6,
  11.3, 3.3, 13.3, 0.00); at 4.5 kg it prints 13.3 % for 0.912 against 0.909.
- The F03 column contradicts the activations' ordering: at 3.0 kg F03 (0.564) is six times
  farther from the measurement than F01 (0.648) but is printed with the smaller difference
  (4.5 vs 9.6 %).
- F01 and F02 are equal in every row, as the text says, yet their differences at 0.5 kg are
  printed as 13.06 and 13.6; 13.06 is most likely a misprint of 13.6.

The paper does not define the difference. It may have been computed from unnormalised or
per-trial data that are not published; it cannot be reproduced from the table.

One more observation: the measured column is almost exactly the straight line
``(load + 0.5 kg) / 5.5 kg``: from 2 kg up it is that line truncated to 3 decimals, and at
0.5-1.5 kg it lies 0.0016-0.0018 below the line. The paper does not say whether the EMG was
fitted or smoothed.
"""


class LoadPoint(enum.Enum):
    """Where the paper applies its external load on the hand."""

    HAND_END = "end of the hand"
    """Distal end of the hand segment (Sec. 3.2; Sec. 3.1 says "vertically down to the palm")."""
    HAND_CENTRE_OF_GRAVITY = "centre of gravity of the hand"
    """The hand's supposed centre of gravity (Sec. 4.1), mid-segment in the model (Sec. 2.4)."""


@dataclass(frozen=True)
class LoadCase:
    """The external load behind one of the paper's tables: vertical forces on the hand.

    Attributes:
        table: The table it produced ("Table 1", "Table 3" or "Table 4").
        point: Where on the hand the force acts.
        positions: Table 2 position numbers it is applied in.
        forces_N: Force magnitudes, N, one per case of the table; each acts vertically down.
        masses_kg: Hung masses, kg, one per force, when the force is a weight
            (``force = mass * GRAVITY_M_PER_S2``); ``None`` when the paper gives a force.
        direction: Unit vector of the force in the paper's global frame (X ventral,
            Y mediolateral, Z cranial; Sec. 2.2): straight down.
    """

    table: str
    point: LoadPoint
    positions: tuple[int, ...]
    forces_N: tuple[float, ...]
    masses_kg: tuple[float, ...] | None = None
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)


_TABLE_4_MASSES_KG = tuple(row.load_kg for row in TABLE_4)

LOAD_CASES: Mapping[str, LoadCase] = MappingProxyType(
    {
        # Sec. 3.1: "arm hangs vertically ..., upper arm and forearm form the right angle";
        # 30 N vertically down.
        "Table 1": LoadCase("Table 1", LoadPoint.HAND_END, (3,), (30.0,)),
        # Sec. 3.2: "loaded by the weight of 30 N ... applied to the end of the hand".
        "Table 3": LoadCase("Table 3", LoadPoint.HAND_END, (1, 2, 3, 4), (30.0,)),
        # Sec. 4.1: 0.5 to 5 kg in 0.5 kg steps hung at the hand's centre of gravity, elbow at
        # a right angle, palm to the body. The arm is not said to hang; limbsim assumes
        # position 3, the posture of Table 1 described in the same words.
        "Table 4": LoadCase(
            "Table 4",
            LoadPoint.HAND_CENTRE_OF_GRAVITY,
            (3,),
            tuple(m * GRAVITY_M_PER_S2 for m in _TABLE_4_MASSES_KG),
            _TABLE_4_MASSES_KG,
        ),
    }
)
"""The loads of Tables 1, 3 and 4, keyed by table name."""


# ============================================================================================
# limbsim's reading of the paper (assumptions, not published data)
# ============================================================================================

TABLE_3_MODEL_MUSCLES: Mapping[int, tuple[str, ...]] = MappingProxyType(
    {
        1: ("BIClong",),
        2: ("BRD",),
        3: ("TRIlong",),
        4: ("TRIlat", "TRImed"),
        5: ("BRA",),
        6: ("ANC",),
        7: ("PT",),
        8: ("ECRL",),
        9: ("ECRB",),
        10: ("EDCL", "EDCR", "EDCM", "EDCI"),
        11: ("ECU",),
        12: ("FCU",),
        13: ("FCR",),
        14: ("FPL",),
        15: ("FDSL", "FDSR", "FDSM", "FDSI"),
    }
)
"""Table 3 row ID -> the model's muscle strings whose forces sum to that row.

The strings are those of ``limbsim/models/paper_arm/data/muscles.csv`` (MoBL-ARMS). The paper prints
"triceps brachii" twice (rows 3 and 4) without saying which heads; limbsim assumes row 3 is the
long head (the one that also crosses the shoulder) and row 4 the lateral and medial heads
together. Rows 10 (extensor digitorum communis) and 15 (flexor digitorum superficialis) are
the sums of the four finger strings each. See :data:`MODEL_MUSCLES_NOT_IN_TABLE_3`.
"""

MODEL_MUSCLES_NOT_IN_TABLE_3: tuple[str, ...] = ("BICshort",)
"""Model strings no Table 3 row stands for: the paper lists only the long head of biceps
brachii ("biceps brachii (LH)"), although Sec. 2.3 says multi-head muscles are modelled by
several strings. Compare the model's BIClong, not BIClong + BICshort, with row 1 and Table 1."""


def _objective(objective: PaperObjective | str) -> PaperObjective:
    """``objective`` as a :class:`PaperObjective`, or a ValueError listing the valid ones."""
    try:
        return PaperObjective(objective)
    except ValueError:
        raise ValueError(
            f"Unknown objective {objective!r}; the paper's are "
            f"{', '.join(o.value for o in PaperObjective)}."
        ) from None
