"""The paper's cases computed with limbsim: Tables 1, 3 and 4, and Tables 1 and 4 by forearm
rotation (:mod:`limbsim.models.paper_arm.paper` holds the published numbers).

- Table 1: position 3 (arm hanging, elbow 90 deg, hand in line), 30 N straight down at the end
  of the hand, objectives F01-F03: Clarabel, the paper's SLSQP, and SLSQP scaled and tight.
- Table 3: every muscle in positions 1-4, 30 N at the end of the hand, F02.
- Table 4: normalised biceps activation (Eq. 14, by the 5 kg case) for 0.5-5 kg hung at the
  hand's centre of gravity in position 3, F01-F03.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from limbsim.models.paper_arm import paper
from limbsim.statics.mechanics import downward_load
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import arm_build, segment_to_joint_angles
from limbsim.sharing import Objective
from limbsim.solve.posture_solver import PostureSolution, PostureSolver
from limbsim.models.paper_arm.table4_plot import Table4Curve
from limbsim.models.paper_arm.reproduce_cells import _above_optimum_pct, _returned, _returned_activation

__all__ = ["BICEPS", "PAPER_OBJECTIVES", "SLSQP_TIGHT_FTOL", "TABLE_4_LOAD_SITE",
           "TABLE_LOAD_SITE", "Table1Case", "forearm_tables", "table1", "table3", "table4"]

TABLE_LOAD_SITE = "hand_end"  # "the end of the hand" (Sec. 3.2)
TABLE_4_LOAD_SITE = "hand_com"  # "the supposed centre of gravity of the hand" (Sec. 4.1)
BICEPS = "BIClong"  # the paper's "biceps brachii (LH)"
PAPER_OBJECTIVES = ("F01", "F02", "F03")
SLSQP_TIGHT_FTOL = 1e-12  # with normalised variables: converges to the cvxpy optimum


def _joint_angles(position: int) -> np.ndarray:
    p = paper.TABLE_2_POSITIONS[position]
    return segment_to_joint_angles([p.arm_rad, p.forearm_rad, p.hand_rad])


@dataclass(frozen=True)
class Table1Case:
    """One objective of Table 1, limbsim's model beside the paper.

    Attributes:
        objective: F01, F02 or F03.
        variant: model variant.
        clarabel: the cvxpy/Clarabel solution.
        slsqp_default: SciPy SLSQP with its default ftol = 1e-6 (the paper's solver).
        slsqp_tight: SLSQP on the normalised problem with ftol = 1e-12.
        paper_iterations, paper_biceps_N: the published values.
    """

    objective: str
    variant: str
    clarabel: PostureSolution
    slsqp_default: PostureSolution
    slsqp_tight: PostureSolution
    paper_iterations: int
    paper_biceps_N: float


def table1(model: Model) -> list[Table1Case]:
    q = _joint_angles(3)
    loads = [downward_load(30.0, TABLE_LOAD_SITE)]
    out = []
    for name in PAPER_OBJECTIVES:
        clar = PostureSolver(model, objective=name).solve(q, loads)
        default = PostureSolver(model, objective=name, solver="SLSQP").solve(q, loads)
        tight = PostureSolver(model, objective=name, solver="SLSQP",
                              slsqp_ftol=SLSQP_TIGHT_FTOL, slsqp_normalized=True).solve(q, loads)
        row = paper.TABLE_1[name]
        out.append(Table1Case(name, arm_build(model).variant.value, clar, default, tight, row.iterations,
                              row.biceps_force_N))
    return out


def table3(model: Model) -> dict[int, PostureSolution]:
    """Position number -> F02 solution with 30 N at the end of the hand."""
    solver = PostureSolver(model, objective=Objective.SUM_CUBED_STRESS)
    return {n: solver.solve(_joint_angles(n), [downward_load(30.0, TABLE_LOAD_SITE)])
            for n in paper.TABLE_2_POSITIONS}


def table4(model: Model, *, slsqp: bool = True) -> list[Table4Curve]:
    """F01-F03 with Clarabel over the Table 4 loads, and (``slsqp``) F03 with SLSQP."""
    q = _joint_angles(3)
    loads_kg = np.array([r.load_kg for r in paper.TABLE_4])
    curves = []
    runs = [(name, PostureSolver(model, objective=name)) for name in PAPER_OBJECTIVES]
    if slsqp:
        runs.append(("F03 (SLSQP, ftol 1e-6)", PostureSolver(model, objective="F03",
                                                             solver="SLSQP")))
    k = model.muscle_index(BICEPS)
    solutions: dict[str, list[PostureSolution]] = {}
    for label, solver in runs:
        solutions[label] = [solver.solve(q, [downward_load(kg * paper.GRAVITY_M_PER_S2,
                                                           TABLE_4_LOAD_SITE)])
                            for kg in loads_kg]
        acts_a = np.array([_returned_activation(sol, k) for sol in solutions[label]])
        above = None
        if label.startswith("F03 (SLSQP"):
            above = np.array([_above_optimum_pct(sol, best)
                              if _returned(sol) and best.success else math.nan
                              for sol, best in zip(solutions[label], solutions["F03"])])
        curves.append(Table4Curve(label, loads_kg, acts_a, acts_a / acts_a[-1],
                                  tuple(sol.status.name for sol in solutions[label]), above))
    return curves


def forearm_tables(supinated: Model, neutral: Model
                   ) -> tuple[dict[str, dict[str, PostureSolution]], dict[str, list[Table4Curve]]]:
    """Table 1's three objectives (Clarabel) and Table 4's curves (F01-F03, Clarabel) with the
    forearm supinated and neutral (palm to the body, the paper's posture for both, Sec. 3.1 and
    4.1), anatomical routing: ``({pose: {objective: solution}}, {pose: curves})``."""
    q = _joint_angles(3)
    loads = [downward_load(30.0, TABLE_LOAD_SITE)]
    t1 = {}
    t4 = {}
    for pose, model in (("supinated", supinated), ("neutral", neutral)):
        t1[pose] = {name: PostureSolver(model, objective=name).solve(q, loads)
                    for name in PAPER_OBJECTIVES}
        t4[pose] = [c for c in table4(model, slsqp=False)]
    return t1, t4



@dataclass(frozen=True)
class _ExtraSolves:
    """Solves the written comparison quotes beyond the tables (anatomical routing, position 3,
    30 N, F02): SLSQP unscaled with the tight ftol, and Clarabel with the load at the hand's
    centre of gravity."""

    slsqp_f02_tight_ftol: PostureSolution
    f02_at_hand_com: PostureSolution
