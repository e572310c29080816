"""The paper's, Millard 2012's and MuJoCo's muscle curves side by side at the paper's position 3.

:func:`curve_comparison_markdown` writes the short section of ``limbsim reproduce``'s written
comparison that names the curves the tables use (the paper's) and shows what the other choices
(:mod:`limbsim.models.paper_arm.curves`) change at position 3 with 30 N at the end of the hand: the
force at full activation ``F_CE/Fmax``, the F02 activations under the paper's bounds, and the
forces of the Σa² objective under physiological bounds (where the curves move force between
muscles).
"""

from __future__ import annotations

import math

import numpy as np

from limbsim.statics.mechanics import downward_load
from limbsim.statics.engine import compute_statics
from limbsim.models.paper_arm.curves import CurveChoice, muscle_curve_set
from limbsim.models.paper_arm.millard import active_force_length
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import segment_to_joint_angles
from limbsim.solve.posture_solver import PostureSolver

__all__ = ["TABLE_CURVES", "SHOWN_MUSCLES", "curve_comparison_markdown"]

TABLE_CURVES = CurveChoice.PAPER
"""The curves of the paper's tables."""
SHOWN_MUSCLES = ("BIClong", "BICshort", "FCU")
POSITION_3_SEGMENT_RAD = (0.0, math.pi / 2, math.pi / 2)
LOAD_N = 30.0
LOAD_SITE = "hand_end"


def curve_comparison_markdown(model: Model) -> str:
    """The "Muscle curves" section (Markdown, ends with a newline)."""
    q = segment_to_joint_angles(list(POSITION_3_SEGMENT_RAD))
    loads = [downward_load(LOAD_N, LOAD_SITE)]
    idx = [model.muscle_names.index(n) for n in SHOWN_MUSCLES]
    fmax = model.muscle_parameters.fmax_N[idx]
    rows = []
    for choice in CurveChoice:
        f02 = PostureSolver(model, objective="F02", curves=choice).solve(q, loads)
        sq = PostureSolver(model, objective="sum_activation_power", bounds="physiological",
                           curves=choice).solve(q, loads)
        fraction = f02.hill.active_force_N[idx] / fmax
        row = [f"`{choice.value}`"] + [f"{v:.3f}" for v in fraction]
        row += [f"{v:.3f}" for v in f02.activations[idx]]
        row += ([f"{v:.1f}" for v in sq.forces_N[idx]] if sq.success
                else [sq.status.name] * len(idx))
        rows.append(row)
    header = (["curves"] + [f"{n} F_CE/Fmax" for n in SHOWN_MUSCLES]
              + [f"{n} activation, F02" for n in SHOWN_MUSCLES]
              + [f"{n} [N], Σa², physiological" for n in SHOWN_MUSCLES])
    table = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    table += ["| " + " | ".join(r) + " |" for r in rows]
    names = "; ".join(f"`{c.value}`: {muscle_curve_set(c, model).description}"
                      for c in CurveChoice if c is not TABLE_CURVES)
    biceps = [model.muscle_names.index(n) for n in ("BIClong", "BICshort")]
    st = compute_statics(model, q, [])
    biceps_passive = max(float(np.max(muscle_curve_set(c, model).at(st.mtu_length_m)[2][biceps]))
                         for c in CurveChoice)
    table4 = ("and so is Table 4's normalised activation, since the biceps carry no passive force "
              "at position 3 under any of them" if biceps_passive == 0.0 else
              f"but Table 4's normalised activation is not: the biceps carry up to "
              f"{biceps_passive:.1f} N of passive force at position 3 under some of them")
    lines = [
        "## Muscle curves", "",
        f"The tables above use the paper's curves (`curves=\"{TABLE_CURVES.value}\"`, the "
        f"default): {muscle_curve_set(TABLE_CURVES, model).description}. The other choices "
        f"(`PostureSolver(..., curves=...)`, `limbsim solve --curves`) are {names}. Under the "
        f"paper's bounds (0 <= F <= Fmax) F01-F03 do not see the curves, so Tables 1 and 3 are "
        f"the same under any of them, {table4}. The activations differ, and under "
        f"physiological bounds (activation in [0, 1]) or OpenSim's Σaᵖ the forces too. Position "
        f"3, {LOAD_N:g} N at the end of the hand; Σa² with physiological bounds as OpenSim's "
        f"static optimisation:", "",
        *table, "",
        _pennation_note(model, q),
        "",
    ]
    return "\n".join(lines)


def _pennation_note(model: Model, q: np.ndarray) -> str:
    """What MoBL-ARMS's pennation would change for FCU (limbsim keeps the paper's rigid,
    unpennated fibre for every choice of curves)."""

    st = compute_statics(model, q, [])
    m = model.muscle_parameters
    k = model.muscle_names.index("FCU")
    along = st.mtu_length_m[k] - m.tendon_slack_length_m[k]
    lopt, phi = m.optimal_fibre_length_m[k], m.pennation_rad[k]
    plain, pennate = along / lopt, math.hypot(along, lopt * math.sin(phi)) / lopt
    fal = active_force_length(np.array([plain, pennate]))
    return (f"Every choice keeps the paper's rigid tendon and unpennated fibre "
            f"(`l = L_MTU - l_slack`), so only the curves differ. MoBL-ARMS itself pennates FCU "
            f"({math.degrees(phi):.0f}° at l_opt, constant fibre width): its fibre would be "
            f"{pennate:.3f} l_opt long instead of {plain:.3f}, and the Millard curve would give "
            f"{fal[1]:.3f} of Fmax along the fibre instead of {fal[0]:.3f}.")
