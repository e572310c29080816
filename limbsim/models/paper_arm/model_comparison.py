"""MyoSuite's myoArm beside limbsim's paper arm at the paper's positions P1-P4: forces, torques, balance.

Run ``python -m limbsim.models.paper_arm.model_comparison`` (needs the myo extra: ``pip install -e ".[myo]"``) to
write ``docs/myoarm_positions.md``; the file is byte-identical from run to run (forces rounded to
0.1 N, balances written as the power of ten they stay below).

How the paper's positions (:data:`limbsim.models.paper_arm.paper.TABLE_2_POSITIONS`, absolute segment rotations
in the sagittal plane; 30 N straight down at the end of the hand, objective F02) map onto
myoArm's coordinates (:func:`myoarm_posture`):

* shoulder: ``elv_angle_r = pi/2`` (the plane of elevation is the sagittal plane: elevation is
  forward flexion), ``shoulder_elv_r`` = the arm's rotation, ``shoulder_rot_r = 0``. At
  ``shoulder_elv_r = 0`` the plane of elevation has no effect (``shoulder1_r2_r`` undoes it).
  The ten shoulder-girdle joints follow ``shoulder_elv_r`` through myoArm's own couplings.
* ``elbow_flexion_r`` = forearm - arm; where that is beyond myoArm's range (P2 asks 135°, the
  range ends at 130°) it is set to the range's end and the wrist takes the difference, so that
  the hand keeps the paper's absolute orientation.
* ``flexion_r`` = hand - forearm (positive = palmar flexion, as in the paper arm), and
  ``deviation_r = 0``.
* ``pro_sup_r = -pi/2``: the paper's initial posture is palm forward (the forearm supinated);
  in myoArm a negative ``pro_sup_r`` is supination (pronator teres and quadratus have positive
  moment arms on it, biceps a negative one; checked in the run and written to the document).

Balanced: ``elbow_flexion_r``, ``pro_sup_r``, ``deviation_r``, ``flexion_r`` (every coordinate
between the humerus and the hand). Locked (held by the world): the shoulder's three coordinates
(the paper's frame holds the shoulder) and the twenty thumb and finger coordinates (the paper's
hand is one rigid segment), at the model's defaults (fingers straight) unless the posture sets
them. The load acts at ``mc3_head_r``, a site this module adds at the head of the third
metacarpal (:data:`HAND_SITE`).

The paper arm is limbsim's anatomical model (:func:`limbsim.load_model`) solved with
:class:`limbsim.PostureSolver` (elbow and wrist balanced, 30 N at ``hand_end``); both models use
physiological bounds (activation in [0, 1]) and the same three objectives.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from limbsim.models.paper_arm import paper
from limbsim.solve.closed_loop import BALANCE_TOL_NM, BalanceCheck, check_balance
from limbsim.statics.mechanics import PointLoad, Statics, downward_load
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import SPECIFIC_TENSION_PA, load_model, segment_to_joint_angles
from limbsim.muscles.mujoco_muscle import activation_from_force
from limbsim.model.musculoskeletal import load_musculoskeletal, MYO_EXTRA_HINT, MissingExtraError, SiteSpec
from limbsim.statics.engine import StaticsEngine
from limbsim.sharing import Bounds, ForceSharingProblem, Objective, SharingResult
from limbsim.solve.posture_solver import PostureSolution, PostureSolver

__all__ = [
    "HAND_SITE", "HAND_SITE_BODY", "HAND_SITE_NEXT_BODY", "LOAD_N", "BALANCED", "ARM_COORDINATES",
    "OBJECTIVES", "MYOARM_COUNTERPARTS", "DOC_PATH", "MyoArmSolution", "Comparison",
    "load_myoarm", "myoarm_posture", "hand_site", "compare", "render_markdown", "main",
]

HAND_SITE = "mc3_head_r"
"""The load point added to myoArm: the head of the third metacarpal."""
HAND_SITE_BODY = "thirdmc_r"
"""The body that carries :data:`HAND_SITE`."""
HAND_SITE_NEXT_BODY = "3proxph_r"
"""The proximal phalanx of the middle finger: its origin (the MCP3 joint centre, in the frame of
``thirdmc_r``) is the head of the third metacarpal, where :data:`HAND_SITE` goes."""
LOAD_N = 30.0
"""The paper's load (Sec. 3.2), N, straight down (-z in both models)."""
PAPER_LOAD_SITE = "hand_end"
"""The paper arm's site for "the end of the hand"."""
BALANCED = ("elbow_flexion_r", "pro_sup_r", "deviation_r", "flexion_r")
"""myoArm's coordinates the muscles balance (the rest are locked)."""
ARM_COORDINATES = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r") + BALANCED
"""myoArm's coordinates whose required torques are reported (shoulder ones too, though locked)."""
SUPINATED_RAD = -math.pi / 2
"""``pro_sup_r`` of a fully supinated forearm (palm forward with the arm hanging)."""
SAGITTAL_PLANE_RAD = math.pi / 2
"""``elv_angle_r`` that makes shoulder elevation a forward flexion."""
OBJECTIVES: Mapping[str, Objective] = {
    "F02": Objective.SUM_CUBED_STRESS,
    "F03": Objective.SUM_SQUARED_NORMALIZED_FORCE,
    "Σa²": Objective.SUM_ACTIVATION_POWER,
}
"""The objectives compared: the paper's F02 and F03, and OpenSim's Σa² (exponent 2)."""
DOC_PATH = Path("docs/myoarm_positions.md")
"""Where :func:`main` writes the document by default (relative to the working directory)."""
FORCE_DECIMALS = 1  # N: 0.1 N is far above the solvers' round-off (~1e-9 N)
LENGTH_DECIMALS = 1  # mm
TORQUE_DECIMALS = 3  # N·m
SAME_LENGTH_M = 1e-3  # lengths this close are called the same
ROUND_OFF_NM = 1e-12  # N·m; residuals below it are round-off (~1e-15 here), which varies with BLAS and CPU

MYOARM_COUNTERPARTS: Mapping[str, str] = {
    "BIClong": "BIClong", "BICshort": "BICshort", "BRA": "BRA", "BRD": "BRD",
    "TRIlong": "TRIlong", "TRIlat": "TRIlat", "TRImed": "TRImed", "ANC": "ANC", "PT": "PT",
    "ECRL": "ECRL", "ECRB": "ECRB", "ECU": "ECU", "FCU": "FCU", "FCR": "FCR", "FPL": "FPL",
    # extensor digitorum and flexor digitorum superficialis: little, ring, middle, index
    "EDCL": "EDC5", "EDCR": "EDC4", "EDCM": "EDC3", "EDCI": "EDC2",
    "FDSL": "FDS5", "FDSR": "FDS4", "FDSM": "FDS3", "FDSI": "FDS2",
}
"""The paper arm's muscle string -> myoArm's actuator for the same muscle (both come from
MoBL-ARMS; the finger strings pair by digit, L/R/M/I = little/ring/middle/index = 5/4/3/2)."""

MYOARM_ONLY_ROWS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("supinator", ("SUP",)),
    ("pronator quadratus", ("PQ",)),
    ("palmaris longus", ("PL",)),
    ("flexor dig. profundus", ("FDP2", "FDP3", "FDP4", "FDP5")),
)
"""Rows of myoArm's muscles without a counterpart that act on the balanced coordinates."""


def _pcsa(fmax: np.ndarray) -> np.ndarray:
    return np.asarray(fmax, dtype=float) / SPECIFIC_TENSION_PA  # as limbsim's paper arm


def hand_site(spec: mujoco.MjSpec) -> SiteSpec:
    """The site at the head of the third metacarpal, in the frame of ``thirdmc_r``."""
    head = spec.body(HAND_SITE_NEXT_BODY)
    if head is None:
        raise ValueError(f"The model has no body {HAND_SITE_NEXT_BODY!r}, whose origin marks the head "
                         f"of the third metacarpal; is it MyoSuite's myoArm?")
    return SiteSpec(HAND_SITE, HAND_SITE_BODY, tuple(float(v) for v in head.pos))


def load_myoarm() -> tuple[Model, Model, SiteSpec]:
    """myoArm with :data:`HAND_SITE`: the model solved (:data:`BALANCED`) and the torque model.

    Returns:
        (solved model, model balancing :data:`ARM_COORDINATES` for the torque report, the site).

    Raises:
        MissingExtraError: myo-sim is not installed (the message says what to install).
    """
    try:
        import myo_sim  # noqa: PLC0415  (optional extra)
    except ImportError:
        raise MissingExtraError(f"The myoArm comparison needs MyoSuite's models (the 'myo-sim' package), "
                                f"which is not installed; install the myo extra: {MYO_EXTRA_HINT}") from None
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*empty prefix.*")
        spec = myo_sim.load_spec("myoarm")
    site = hand_site(spec)
    full = load_musculoskeletal(spec, sites=[site])
    solved = load_musculoskeletal(full.mj_model, balanced=BALANCED,
                                  locked=[c for c in full.coordinate_names if c not in BALANCED])
    torques = load_musculoskeletal(full.mj_model, balanced=ARM_COORDINATES,
                                   locked=[c for c in full.coordinate_names if c not in ARM_COORDINATES])
    return solved, torques, site


def myoarm_posture(model: Model, position: int) -> tuple[dict[str, float], str]:
    """The myoArm posture for a paper position, and a note on any adjustment.

    Returns:
        ``({coordinate: value [rad]}, note)``; the note is empty when no angle was changed.
    """
    shoulder, elbow, wrist = segment_to_joint_angles(
        [paper.TABLE_2_POSITIONS[position].arm_rad, paper.TABLE_2_POSITIONS[position].forearm_rad,
         paper.TABLE_2_POSITIONS[position].hand_rad])
    note = ""
    elbow_range = model.coordinate("elbow_flexion_r").range
    if elbow > elbow_range[1]:
        clamped = elbow_range[1]
        note = (f"elbow {math.degrees(elbow):.1f}° is beyond myoArm's range (ends at "
                f"{math.degrees(clamped):.1f}°): elbow set to {math.degrees(clamped):.1f}° and wrist to "
                f"{math.degrees(wrist + elbow - clamped):.1f}° instead of {math.degrees(wrist):.1f}°, "
                f"keeping the hand's absolute orientation")
        wrist, elbow = wrist + elbow - clamped, clamped
    posture = {"elv_angle_r": SAGITTAL_PLANE_RAD, "shoulder_elv_r": float(shoulder), "shoulder_rot_r": 0.0,
               "elbow_flexion_r": float(elbow), "pro_sup_r": SUPINATED_RAD, "deviation_r": 0.0,
               "flexion_r": float(wrist)}
    return posture, note


@dataclasses.dataclass(frozen=True, eq=False)
class MyoArmSolution:
    """One myoArm solve: the force sharing, its activations and MuJoCo's closed-loop verdict.

    Attributes:
        objective: the objective's label (a key of :data:`OBJECTIVES`).
        sharing: the force-sharing result over the muscles that can contract at this posture
            (residual in N·m; see :class:`_MyoArmProblems`).
        forces_N: (K,) every muscle's tension [N] (those that cannot contract at ``F_PE``), NaN
            when not solved.
        activations: (K,) ``(F - F_PE) / (F0 FL)``, NaN when not solved.
        balance: MuJoCo's balance with those activations, None when not solved.
    """

    objective: str
    sharing: SharingResult
    forces_N: np.ndarray
    activations: np.ndarray
    balance: BalanceCheck | None


@dataclasses.dataclass(frozen=True, eq=False)
class Comparison:
    """Everything the document reports, per position 1-4.

    Attributes:
        myoarm: the solved model (balanced coordinates :data:`BALANCED`).
        paper_arm: limbsim's anatomical paper arm.
        site: the site added to myoArm.
        postures: position -> myoArm posture [rad].
        notes: position -> adjustment note ("" when none).
        statics: position -> myoArm statics at :data:`BALANCED`.
        torque_statics: position -> myoArm statics at :data:`ARM_COORDINATES`.
        myo: position -> objective label -> solution.
        paper_solutions: position -> objective label -> the paper arm's solution.
    """

    myoarm: Model
    paper_arm: Model
    site: SiteSpec
    postures: Mapping[int, Mapping[str, float]]
    notes: Mapping[int, str]
    statics: Mapping[int, Statics]
    torque_statics: Mapping[int, Statics]
    myo: Mapping[int, Mapping[str, MyoArmSolution]]
    paper_solutions: Mapping[int, Mapping[str, PostureSolution]]


class _MyoArmProblems:
    """The force-sharing problems of myoArm, one per objective and set of muscles that can contract.

    A muscle whose length puts it outside MuJoCo's force-length curve (``F0 FL = 0``) can only
    carry its passive force: it is taken out of the problem, its passive torque moves to the
    right-hand side, and its force is reported as ``F_PE`` (activation 0). Σa² needs this (the
    activation divides by ``F0 FL``); for F02 and F03 it is the same problem, whose bounds
    ``F_PE <= F <= F_PE + 0`` pin such a muscle anyway.
    """

    def __init__(self, model: Model) -> None:
        self.model = model
        self.fmax = np.array([mu.fmax_N for mu in model.muscles])
        self._cache: dict[tuple[str, tuple[int, ...]], ForceSharingProblem] = {}

    def problem(self, label: str, contracting: np.ndarray) -> ForceSharingProblem:
        key = (label, tuple(int(k) for k in np.flatnonzero(contracting)))
        if key not in self._cache:
            idx = np.array(key[1], dtype=int)
            self._cache[key] = ForceSharingProblem(
                muscle_names=[self.model.muscle_names[k] for k in idx], joint_names=self.model.balanced,
                fmax_N=self.fmax[idx], pcsa_m2=_pcsa(self.fmax[idx]), objective=OBJECTIVES[label],
                bounds=Bounds.PHYSIOLOGICAL)
        return self._cache[key]

    def solve(self, label: str, statics: Statics) -> tuple[SharingResult, np.ndarray]:
        """The result over the contracting muscles, and every muscle's force (K,) [N] (NaN if failed)."""
        curves = statics.curves
        contracting = curves.active_force_N > 0.0
        fixed = ~contracting
        required = statics.required_torque_Nm - statics.moment_arms_m[:, fixed] @ curves.passive_force_N[fixed]
        result = self.problem(label, contracting).solve(
            statics.moment_arms_m[:, contracting], required,
            active_force_N=curves.active_force_N[contracting],
            passive_force_N=curves.passive_force_N[contracting])
        forces = np.full(len(self.model.muscles), np.nan)
        if result.success:
            forces[contracting] = result.forces_N
            forces[fixed] = curves.passive_force_N[fixed]
        return result, forces


def _solve_myoarm(problems: _MyoArmProblems, posture: Mapping[str, float], statics: Statics,
                  load: PointLoad) -> dict[str, MyoArmSolution]:
    model = problems.model
    out = {}
    data = model.new_data()
    for label in OBJECTIVES:
        result, forces = problems.solve(label, statics)
        activations = np.full(len(model.muscles), np.nan)
        balance = None
        if result.success:
            activations = activation_from_force(statics.curves, forces)
            balance = check_balance(model, posture, activations, loads=[load], data=data)
        out[label] = MyoArmSolution(label, result, forces, activations, balance)
    return out


def compare() -> Comparison:
    """Solves myoArm and the paper arm at P1-P4 with every objective of :data:`OBJECTIVES`.

    Raises:
        MissingExtraError: myo-sim is not installed.
    """
    myoarm, torque_model, site = load_myoarm()
    problems = _MyoArmProblems(myoarm)
    paper_arm = load_model()
    paper_solvers = {label: PostureSolver(paper_arm, objective=objective, bounds=Bounds.PHYSIOLOGICAL)
                     for label, objective in OBJECTIVES.items()}
    load = PointLoad(HAND_SITE, (0.0, 0.0, -LOAD_N))
    postures, notes, statics, torque_statics, myo, paper_solutions = {}, {}, {}, {}, {}, {}
    myoarm_statics, torque_model_statics = StaticsEngine(myoarm), StaticsEngine(torque_model)
    for n, p in paper.TABLE_2_POSITIONS.items():
        postures[n], notes[n] = myoarm_posture(myoarm, n)
        statics[n] = myoarm_statics.compute(postures[n], [load])
        torque_statics[n] = torque_model_statics.compute(postures[n], [load])
        myo[n] = _solve_myoarm(problems, postures[n], statics[n], load)
        q = segment_to_joint_angles([p.arm_rad, p.forearm_rad, p.hand_rad])
        paper_solutions[n] = {label: solver.solve(q, [downward_load(LOAD_N, PAPER_LOAD_SITE)])
                              for label, solver in paper_solvers.items()}
    return Comparison(myoarm, paper_arm, site, postures, notes, statics, torque_statics, myo, paper_solutions)


# ---------------------------------------------------------------------- the document


def _f(value: float, decimals: int = FORCE_DECIMALS) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    text = f"{value:.{decimals}f}"
    return "0." + "0" * decimals if text.lstrip("-") == "0." + "0" * decimals else text  # no "-0.0"


def _below(value: float) -> str:
    """A small residual as the power of ten it stays below, round-off as ``< 1e-12`` (same text on any machine)."""
    if not math.isfinite(value):
        return "n/a"
    if value < ROUND_OFF_NM:
        return f"< {ROUND_OFF_NM:g}"
    return f"< 1e{math.floor(math.log10(value)) + 1}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def _paper_force(solution: PostureSolution, strings: Sequence[str]) -> float:
    if not solution.success:
        return math.nan
    forces = solution.forces_by_name()
    return float(sum(forces[s] for s in strings))


def _myo_force(comparison: Comparison, solution: MyoArmSolution, actuators: Sequence[str]) -> float:
    names = comparison.myoarm.muscle_names
    return float(sum(solution.forces_N[names.index(a)] for a in actuators))


def _rows() -> list[tuple[str, str, tuple[str, ...], tuple[str, ...], int | None]]:
    """(row id, muscle, paper arm strings, myoArm actuators, Table 3 row id or None)."""
    rows = []
    for row in paper.TABLE_3:
        strings = paper.TABLE_3_MODEL_MUSCLES[row.id]
        rows.append((str(row.id), row.name, strings, tuple(MYOARM_COUNTERPARTS[s] for s in strings), row.id))
    for s in paper.MODEL_MUSCLES_NOT_IN_TABLE_3:
        rows.append(("-", "biceps brachii (SH), not in the paper", (s,), (MYOARM_COUNTERPARTS[s],), None))
    for name, actuators in MYOARM_ONLY_ROWS:
        rows.append(("-", f"{name}, myoArm only", (), actuators, None))
    return rows


def _unmatched(comparison: Comparison) -> tuple[str, ...]:
    listed = set(MYOARM_COUNTERPARTS.values()) | {a for _, acts in MYOARM_ONLY_ROWS for a in acts}
    return tuple(n for n in comparison.myoarm.muscle_names if n not in listed)


def _site_position(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    return data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)].copy()


def _joint_anchor(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    return data.xanchor[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)].copy()


def _body(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def _geometry(comparison: Comparison, position: int) -> dict[str, float]:
    """Segment lengths [m] and masses [kg] of both models (at a position; lengths do not change)."""
    myo = comparison.myoarm
    m, d = myo.mj_model, myo.new_data()
    d.qpos[:] = myo.qpos(comparison.postures[position])
    mujoco.mj_kinematics(m, d)
    elbow, wrist = _joint_anchor(m, d, "elbow_flexion_r"), _joint_anchor(m, d, "flexion_r")
    hand = _site_position(m, d, HAND_SITE)
    lp = comparison.paper_arm
    pm, pd = lp.mj_model, mujoco.MjData(lp.mj_model)
    pd.qpos[:] = lp.qpos(segment_to_joint_angles([0.0, 0.0, 0.0]))
    mujoco.mj_kinematics(pm, pd)
    p_elbow, p_wrist = _site_position(pm, pd, "elbow_centre"), _site_position(pm, pd, "wrist_centre")
    p_hand = _site_position(pm, pd, PAPER_LOAD_SITE)
    hand_mass = float(m.body_subtreemass[_body(m, "lunate_r")])
    return {
        "myo_forearm_m": float(np.linalg.norm(wrist - elbow)), "myo_hand_m": float(np.linalg.norm(hand - wrist)),
        "paper_forearm_m": float(np.linalg.norm(p_wrist - p_elbow)),
        "paper_hand_m": float(np.linalg.norm(p_hand - p_wrist)),
        "myo_arm_kg": float(m.body_mass[_body(m, "humerus_r")]),
        "myo_forearm_kg": float(m.body_subtreemass[_body(m, "ulna_r")]) - hand_mass, "myo_hand_kg": hand_mass,
        "paper_arm_kg": float(pm.body_mass[_body(pm, "arm")]),
        "paper_forearm_kg": float(pm.body_mass[_body(pm, "forearm")]),
        "paper_hand_kg": float(pm.body_subtreemass[_body(pm, "hand")]),
    }


def _moment_arm(comparison: Comparison, position: int, muscle: str, *, wrist: bool = False) -> tuple[float, float]:
    """(myoArm, paper arm) moment arm [m] of a paper-arm muscle at the elbow (or wrist flexion)."""
    st = comparison.statics[position]
    myo = st.moment_arms_m[st.joint_names.index("flexion_r" if wrist else "elbow_flexion_r"),
                           st.muscle_names.index(MYOARM_COUNTERPARTS[muscle])]
    ps = comparison.paper_solutions[position]["F02"].statics
    pap = ps.moment_arms_m[ps.joint_names.index("wrist" if wrist else "elbow"), ps.muscle_names.index(muscle)]
    return float(myo), float(pap)


def render_markdown(comparison: Comparison) -> str:
    """The document: setup, forces per position, torques, closed-loop balance, the differences."""
    c = comparison
    myo = c.myoarm
    positions = list(paper.TABLE_2_POSITIONS)
    labels = list(OBJECTIVES)
    out = ["# myoArm beside limbsim's paper arm at the paper's positions P1-P4", ""]
    out += [
        "Computed by `python -m limbsim.models.paper_arm.model_comparison` (needs the myo extra, "
        "`pip install -e \".[myo]\"`); nothing is tuned. Forces in N, torques in N·m, lengths in mm. "
        f"myoArm is MyoSuite's arm ({myo.mj_model.nv} dof, {len(myo.coordinates)} independent coordinates, "
        f"{len(myo.couplings)} couplings, {len(myo.muscles)} muscles) from myo-sim, solved with limbsim's "
        "generic modules (`musculoskeletal`, `musculoskeletal_statics`, `mujoco_muscle`, `sharing`, "
        "`closed_loop`); the paper arm is limbsim's anatomical model solved with `PostureSolver`; "
        "*published* is Table 3 of Valdmanová & Čechová (2013), computed with F02.", ""]
    out += ["## Set-up", ""]
    out += [
        f"- **Load**: {LOAD_N:g} N straight down (-z in both models). myoArm: at site `{c.site.name}` added "
        f"with `SiteSpec({c.site.name!r}, {c.site.body!r}, pos)`, pos = "
        f"({', '.join(f'{1000 * v:.2f}' for v in c.site.pos)}) mm in the frame of `{c.site.body}`: the origin "
        f"of the proximal phalanx `{HAND_SITE_NEXT_BODY}`, i.e. the MCP3 joint centre, the head of the third "
        f"metacarpal. Paper arm: site `{PAPER_LOAD_SITE}`, the end of its hand segment (Sec. 3.2).",
        f"- **Objectives**: F02 = Σ(F/PCSA)³ with PCSA = F0 / {SPECIFIC_TENSION_PA / 1e4:g} N/cm² "
        "(`limbsim.models.paper_arm.model.SPECIFIC_TENSION_PA`, the paper arm's value, applied to myoArm's F0), "
        "F03 = Σ(F/F0)², Σa² = Σ((F - F_PE)/(F0·FL))². Physiological bounds in both models: "
        "F_PE ≤ F ≤ F_PE + F0·FL (activation in [0, 1]), from MuJoCo's own muscle curves for myoArm "
        "and from the paper's Hill curves (Eqs 10-13) for the paper arm. The Table 3 reproduction with "
        "the paper's bounds 0 ≤ F ≤ F0 is in `docs/reproduction.md`.",
        f"- **myoArm balanced coordinates**: {', '.join(f'`{n}`' for n in BALANCED)}. Locked (held by the "
        f"world): the shoulder's `elv_angle_r`, `shoulder_elv_r`, `shoulder_rot_r` (the paper's frame holds "
        f"the shoulder) and the {len(myo.coordinates) - len(ARM_COORDINATES)} thumb and finger coordinates "
        "at the model's defaults, 0 = straight (the paper's hand is one rigid segment). The paper arm "
        "balances `elbow` and `wrist`; the frame holds `shoulder`.",
        "- **Forearm supinated**: `pro_sup_r` = -90°. In myoArm a negative `pro_sup_r` supinates: its "
        "moment arms on `pro_sup_r` at P3 (mm, positive = towards larger `pro_sup_r`) are "
        + ", ".join(f"{n} {_f(1000 * c.statics[3].moment_arms_m[1, myo.muscle_names.index(n)], LENGTH_DECIMALS)}"
                    for n in ("PT", "PQ", "BIClong", "SUP"))
        + " (the pronators positive, biceps and supinator negative).",
        "- **Shoulder**: `elv_angle_r` = 90° (elevation in the sagittal plane, i.e. forward flexion), "
        "`shoulder_rot_r` = 0; the shoulder girdle follows `shoulder_elv_r` through myoArm's couplings.",
        "", "| position | paper (arm, forearm, hand) absolute | myoArm coordinates [deg] | adjustment |",
        "|---|---|---|---|"]
    for n in positions:
        p = paper.TABLE_2_POSITIONS[n]
        coords = ", ".join(f"{k} {math.degrees(v):.1f}" for k, v in c.postures[n].items())
        out.append(f"| P{n} | {math.degrees(p.arm_rad):.0f}°, {math.degrees(p.forearm_rad):.0f}°, "
                   f"{math.degrees(p.hand_rad):.0f}° | {coords} | {c.notes[n] or 'none'} |")
    out.append("")

    out += ["## Muscle forces", "",
            "Rows are the paper's Table 3 muscles (the paper arm's strings, and myoArm's actuators for the "
            "same muscle), then biceps' short head and myoArm's forearm muscles that have no counterpart. "
            "*F_PE* is myoArm's passive force at that posture, the lower bound of its force.", ""]
    for n in positions:
        out += [f"### P{n}" + (f" ({c.notes[n]})" if c.notes[n] else ""), ""]
        header = (["id", "muscle", "paper arm strings", "myoArm actuators"]
                  + [f"myoArm {lab}" for lab in labels] + ["myoArm F_PE"]
                  + [f"paper arm {lab}" for lab in labels] + ["published F02"])
        rows = []
        st = c.statics[n]
        for rid, name, strings, actuators, t3 in _rows():
            passive = float(sum(st.curves.passive_force_N[myo.muscle_names.index(a)] for a in actuators))
            row = [rid, name, "+".join(strings) or "-", "+".join(actuators)]
            row += [_f(_myo_force(c, c.myo[n][lab], actuators)) for lab in labels] + [_f(passive)]
            row += [_f(_paper_force(c.paper_solutions[n][lab], strings)) if strings else "-" for lab in labels]
            row += [_f(paper.TABLE_3[t3 - 1].force_at(n)) if t3 is not None else "-"]
            rows.append(row)
        rest = _unmatched(c)
        passive_rest = float(sum(st.curves.passive_force_N[myo.muscle_names.index(a)] for a in rest))
        rows.append(["-", f"the other {len(rest)} myoArm muscles (shoulder, thumb, hand), sum", "-", "see below"]
                    + [_f(_myo_force(c, c.myo[n][lab], rest)) for lab in labels] + [_f(passive_rest)]
                    + ["-"] * len(labels) + ["-"])
        out += _table(header, rows)

    out += ["## Required joint torques", "",
            "What the muscles' total tension must supply, positive = towards larger coordinate values "
            "(flexion, pronation, radial deviation, shoulder elevation). myoArm's shoulder coordinates are "
            "locked, so their torques are carried by the world (as the paper arm's shoulder torque is "
            "carried by its frame); they are listed for comparison. *load lever* = -(load torque at the "
            f"elbow) / {LOAD_N:g} N, the horizontal distance of the load point from the elbow axis.", ""]
    header = ["position"] + [f"myoArm {k}" for k in ARM_COORDINATES] + ["myoArm load lever [mm]"] + \
        ["paper arm shoulder", "paper arm elbow", "paper arm wrist", "paper arm load lever [mm]"]
    rows = []
    for n in positions:
        ts = c.torque_statics[n]
        ps = c.paper_solutions[n]["F02"].statics
        myo_lever = -ts.load_torque_Nm[ts.joint_names.index("elbow_flexion_r")] / LOAD_N
        paper_lever = -ps.load_torque_Nm[ps.joint_names.index("elbow")] / LOAD_N
        rows.append([f"P{n}"] + [_f(v, TORQUE_DECIMALS) for v in ts.required_torque_Nm]
                    + [_f(1000 * myo_lever, LENGTH_DECIMALS)]
                    + [_f(v, TORQUE_DECIMALS) for v in ps.required_torque_Nm]
                    + [_f(1000 * paper_lever, LENGTH_DECIMALS)])
    out += _table(header, rows)
    header = ["position", "model", "term"] + ["elbow", "wrist flexion"]
    rows = []
    for n in positions:
        st = c.statics[n]
        e, w = st.joint_names.index("elbow_flexion_r"), st.joint_names.index("flexion_r")
        for term, values in (("gravity", st.gravity_torque_Nm), ("load", st.load_torque_Nm),
                             ("muscles' passive tension", st.muscle_passive_torque_Nm)):
            rows.append([f"P{n}", "myoArm", term, _f(values[e], TORQUE_DECIMALS), _f(values[w], TORQUE_DECIMALS)])
        ps = c.paper_solutions[n]["F02"]
        pe, pw = ps.statics.joint_names.index("elbow"), ps.statics.joint_names.index("wrist")
        passive = ps.statics.moment_arms_m @ ps.hill.passive_force_N
        for term, values in (("gravity", ps.statics.gravity_torque_Nm), ("load", ps.statics.load_torque_Nm),
                             ("muscles' passive tension", passive)):
            rows.append([f"P{n}", "paper arm", term, _f(values[pe], TORQUE_DECIMALS), _f(values[pw], TORQUE_DECIMALS)])
    out += ["Where the elbow and wrist torques come from (what gravity, the load and the muscles' passive "
            "tension do; the active muscles supply the rest):", ""]
    out += _table(header, rows)

    out += ["## Closed-loop balance of each myoArm solution", "",
            "The activations `(F - F_PE)/(F0·FL)` set on MuJoCo's actuators, the load applied as "
            "`xfrc_applied`, `mj_forward` at rest (`limbsim.solve.closed_loop.check_balance`): the generalised-force "
            f"balance at the balanced coordinates must be at most {BALANCE_TOL_NM:g} N·m. *equilibrium* is "
            "|A F - τ| of the force sharing. Small numbers are written as the power of ten they stay below, "
            f"and round-off as < {ROUND_OFF_NM:g}.", ""]
    rows = []
    for n in positions:
        for lab in labels:
            s = c.myo[n][lab]
            ok = s.balance is not None and s.balance.success
            rows.append([f"P{n}", lab, s.sharing.status.value,
                         _below(float(np.max(np.abs(s.sharing.residual_Nm)))),
                         _below(s.balance.max_abs_balance_Nm) if s.balance else "n/a",
                         "holds" if ok else "does not hold",
                         str(int(np.sum(~(c.statics[n].curves.active_force_N > 0))))])
    out += _table(["position", "objective", "status", "equilibrium [N·m]", "MuJoCo balance [N·m]", "verdict",
                   "muscles without active force (held at F_PE)"], rows)
    out += _explanation(c)
    return "\n".join(out).rstrip("\n") + "\n"


def _explanation(c: Comparison) -> list[str]:
    myo = c.myoarm
    g = _geometry(c, 3)
    out = ["## Why the numbers differ", ""]
    # load point and segment lengths
    levers = []
    for n in (2, 3, 4):
        ts = c.torque_statics[n]
        ps = c.paper_solutions[n]["F02"].statics
        levers.append((n, -ts.load_torque_Nm[ts.joint_names.index("elbow_flexion_r")] / LOAD_N,
                       -ps.load_torque_Nm[ps.joint_names.index("elbow")] / LOAD_N))
    gap = max(abs(g["myo_hand_m"] - g["paper_hand_m"]), abs(g["myo_forearm_m"] - g["paper_forearm_m"]))
    lever_text = ", ".join(f"P{n} {1000 * m:.1f} against {1000 * p:.1f}" for n, m, p in levers)
    p2 = levers[0]
    out.append(
        f"- **Where the load acts.** myoArm's forearm (elbow axis to wrist axis) is {1000 * g['myo_forearm_m']:.1f} mm "
        f"and the head of its third metacarpal lies {1000 * g['myo_hand_m']:.1f} mm from the wrist axis; the paper "
        f"arm's forearm is {1000 * g['paper_forearm_m']:.1f} mm and its end of the hand lies "
        f"{1000 * g['paper_hand_m']:.1f} mm from the wrist"
        + (f": both take MoBL-ARMS's bones, and the paper arm's `{PAPER_LOAD_SITE}` is at the same knuckle (within "
           f"{1000 * gap:.2f} mm)" if gap < SAME_LENGTH_M else "")
        + f". The load's lever arm at the elbow (mm, myoArm against "
        f"paper arm) is {lever_text}: nearly equal where the postures are, and at P2 "
        f"{'longer' if p2[1] > p2[2] else 'shorter'} in myoArm by {1000 * abs(p2[1] - p2[2]):.1f} mm because its "
        f"elbow stops at {math.degrees(c.postures[2]['elbow_flexion_r']):.0f}° (the forearm "
        f"{180 - math.degrees(c.postures[2]['elbow_flexion_r']):.0f}° from pointing straight up instead of 45°).")
    out.append(
        f"- **Segment masses** (kg, myoArm against paper arm): arm {g['myo_arm_kg']:.3f} against "
        f"{g['paper_arm_kg']:.3f}, forearm {g['myo_forearm_kg']:.3f} against {g['paper_forearm_kg']:.3f}, hand "
        f"{g['myo_hand_kg']:.3f} against {g['paper_hand_kg']:.3f} (myoArm's hand is the subtree of `lunate_r`, "
        f"its forearm `ulna_r` and `radius_r`): the arm and forearm are the same; myoArm's lighter hand "
        f"and its centres of mass give the gravity torques of the table above.")
    ratios = []
    for s, a in MYOARM_COUNTERPARTS.items():
        pf = float(c.paper_arm.muscle_parameters.fmax_N[c.paper_arm.muscle_names.index(s)])
        mf = myo.muscles[myo.muscle_names.index(a)].fmax_N
        if abs(mf - pf) > 0.005 * pf:
            ratios.append(f"{s} {pf:.1f} against {a} {mf:.1f}")
    same = len(MYOARM_COUNTERPARTS) - len(ratios)
    out.append(
        f"- **F0.** Of the {len(MYOARM_COUNTERPARTS)} paired muscles, {same} have the same F0 within 0.5 % "
        f"(both models take MoBL-ARMS values); these differ (N, paper arm against myoArm): {'; '.join(ratios)}. "
        "With PCSA = F0 / 35 N/cm², a larger F0 is a smaller stress and a smaller F/F0 for the "
        "same force, so F02 and F03 tend to give that muscle more of the torque.")
    arms = []
    for muscle in ("BIClong", "BRA", "BRD", "PT", "FCR", "ECRL"):
        values = [_moment_arm(c, n, muscle) for n in (3, 4)]
        arms.append(f"{muscle} {1000 * values[0][0]:.1f} / {1000 * values[0][1]:.1f} at P3, "
                    f"{1000 * values[1][0]:.1f} / {1000 * values[1][1]:.1f} at P4")
    wrist = [f"{m} {1000 * _moment_arm(c, 3, m, wrist=True)[0]:.1f} / {1000 * _moment_arm(c, 3, m, wrist=True)[1]:.1f}"
             for m in ("FCR", "FCU", "FPL", "ECRL", "ECRB", "ECU")]
    out.append(
        "- **Moment arms** (mm, myoArm / paper arm; positive = flexes). Elbow: " + "; ".join(arms)
        + ". Wrist flexion at P3: " + "; ".join(wrist) + ". At P3 the two models' moment arms agree to a few "
        "millimetres (same MoBL-ARMS paths); at the straight elbow (P4) they differ most.")
    st3 = c.statics[3]
    j = st3.joint_names.index("pro_sup_r")
    f02 = c.myo[3]["F02"]
    turning = st3.moment_arms_m[j] * f02.forces_N
    top = np.argsort(-np.abs(turning), kind="stable")[:6]
    out.append(
        "- **Pronation-supination and deviation are balanced in myoArm**, and the paper arm has neither. Every "
        "muscle that crosses the forearm also turns it: at P3 with F02 the largest `pro_sup_r` torques (N·m, "
        "positive = pronation) are " + ", ".join(f"{myo.muscle_names[k]} {turning[k]:.3f}" for k in top)
        + f", summing with the rest to the required {st3.required_torque_Nm[j]:.3f} N·m. So the elbow flexors "
        "that supinate (biceps) must be matched by ones that pronate (brachioradialis from supination, PT, "
        "the wrist flexors), a constraint the paper arm does not have: its pronator teres is a pure elbow flexor.")
    p1 = c.statics[1]
    e = p1.joint_names.index("elbow_flexion_r")
    stretched = sorted(((float(p1.curves.passive_force_N[k]), myo.muscle_names[k]) for k in range(len(myo.muscles))
                        if p1.moment_arms_m[e, k] > 0), reverse=True)[:3]
    paper_p1 = c.paper_solutions[1]["F02"]
    forearm_passive = float(sum(p1.curves.passive_force_N[myo.muscle_names.index(a)]
                                for _, _, _, acts, _ in _rows() for a in acts))
    out.append(
        "- **Passive forces at the straight elbow (P1, P4).** MuJoCo's muscle curves give the stretched elbow "
        f"flexors of myoArm a passive tension ({', '.join(f'{name} {force:.1f} N' for force, name in stretched)} at "
        f"P1), a floor on their force that the physiological bounds keep; their elbow torque "
        f"({p1.muscle_passive_torque_Nm[e]:.3f} N·m at P1) is part of what the muscles' tension supplies. The "
        f"paper arm's Hill curves give its muscles {float(np.sum(paper_p1.hill.passive_force_N)):.1f} N of passive "
        f"force in all at P1 (myoArm's forearm muscles listed above: "
        f"{forearm_passive:.1f} N); "
        "the paper's Table 3 is all zeros there.")
    torques = c.torque_statics[3]
    shoulder = torques.joint_names.index("shoulder_elv_r")
    out.append(
        f"- **The shoulder.** myoArm's shoulder has three coordinates and a shoulder girdle of "
        f"{len(myo.couplings)} coupled joints (clavicle, scapula and a humeral rhythm driven by `shoulder_elv_r`, "
        f"one by `elv_angle_r`); the paper arm has one hinge. Both are held here, so the shoulder torque "
        f"(myoArm `shoulder_elv_r` {torques.required_torque_Nm[shoulder]:.3f} N·m at P3, paper arm "
        f"{c.paper_solutions[3]['F02'].statics.required_torque_Nm[0]:.3f} N·m) is carried by the world in both, "
        "and so "
        "are the shoulder torques of the biceps and triceps long heads, which cross it. The shoulder "
        "muscles carry their passive force only (the last row of each force table): their length, and so "
        "that force, follows the shoulder's posture (compare P4 with P1-P3).")
    out.append(
        f"- **Locked coordinates.** The {len(myo.coordinates) - len(ARM_COORDINATES)} thumb and finger "
        "coordinates are held straight by the world: the finger flexors and extensors (FDS, FDP, FPL, EDC) "
        "then act on the wrist like the paper's hand-segment strings, while their torques at the fingers are "
        "not balanced. Freeing the fingers would add "
        f"{len(myo.coordinates) - len(ARM_COORDINATES)} equations that these muscles and the hand's intrinsic "
        "muscles must satisfy.")
    out.append(
        "- **Muscles without a counterpart in the paper arm**: "
        f"{', '.join(a for _, acts in MYOARM_ONLY_ROWS for a in acts)} "
        f"(rows above) and {', '.join(_unmatched(c))}; the last group crosses only the shoulder, thumb or "
        "fingers, all locked, so it carries its passive force or what the wrist asks of it.")
    out.append(
        "- **The published numbers** come from the paper's own muscle table, which is not published; "
        "`docs/reproduction.md` explains where limbsim's paper arm differs from them.")
    out.append("")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Writes the comparison document; exit code 1 with a message when myo-sim is missing."""
    parser = argparse.ArgumentParser(prog="python -m limbsim.models.paper_arm.model_comparison", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DOC_PATH, help=f"the Markdown file to write (default {DOC_PATH})")
    args = parser.parse_args(argv)
    if args.out.is_dir():
        print(f"error: cannot write {args.out}: it is a folder; give a file name.", file=sys.stderr)
        return 1
    try:
        comparison = compare()
    except MissingExtraError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(render_markdown(comparison), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
