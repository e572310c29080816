"""The written comparison (``comparison.md``): limbsim's tables beside the paper's and where
and why they differ, what changed with issue 12, and the versions that made it.

:mod:`limbsim.models.paper_arm.reproduce` computes the tables and calls :func:`_comparison`;
``docs/reproduction.md`` is the ``comparison.md`` of a run.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from limbsim.models.paper_arm import paper
from limbsim.statics.mechanics import downward_load
from limbsim.models.paper_arm.data import read_table
from limbsim.models.paper_arm.reference import WRAP_METHODS, wrap_method_point
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import JOINT_NAMES, load_model, Variant
from limbsim.sharing import Status
from limbsim.solve.posture_solver import PostureSolution
from limbsim.models.paper_arm.table4_plot import Table4Curve
from limbsim.models.paper_arm.reproduce_cases import (BICEPS, _ExtraSolves, _joint_angles,
                                               PAPER_OBJECTIVES, Table1Case, TABLE_LOAD_SITE)
from limbsim.models.paper_arm.reproduce_cells import (_and_list, _curve_status, _force, _iterations,
                                               _md_table, _no_forces, _status_note)
from limbsim.models.paper_arm.reference import reference_points
from limbsim.statics.engine import StaticsEngine, compute_statics

__all__ = ["VERSIONED_PACKAGES", "versions_made_with"]

ROUND_OFF = 1e-9  # a deviation below this from a straight line is floating-point round-off
ROUND_OFF_ARM_M = 1e-9  # m: a moment arm below this is round-off (a string that does not cross
#                         the joint has 0 or +-1e-17 by release); real ones here are >= 1.8e-4 m
# The releases the comparison's numbers depend on (iteration counts, the optimum a tolerance
# stops at): distribution name -> the name comparison.md gives it. Python is named besides.
VERSIONED_PACKAGES = {"mujoco": "MuJoCo", "numpy": "numpy", "scipy": "SciPy", "cvxpy": "cvxpy",
                      "clarabel": "Clarabel"}


def versions_made_with() -> str:
    """The installed versions a run's numbers depend on, as comparison.md names them:
    ``"MuJoCo 4.2.0, numpy 2.4.6, SciPy 1.17.1, cvxpy 1.9.4, Clarabel 0.11.1 and Python 3.11"``
    (Python's major.minor: its patch releases change no number here)."""
    import sys
    from importlib.metadata import version

    names = [f"{shown} {version(dist)}" for dist, shown in VERSIONED_PACKAGES.items()]
    return ", ".join(names) + f" and Python {sys.version_info.major}.{sys.version_info.minor}"


def _linearity(curve: Table4Curve) -> float:
    """Largest deviation of a normalised curve from its straight-line fit."""
    good = ~np.isnan(curve.normalized)
    if good.sum() < 2:  # the 5 kg load it is normalised by returned no forces
        return math.nan
    coef = np.polyfit(curve.loads_kg[good], curve.normalized[good], 1)
    return float(np.max(np.abs(np.polyval(coef, curve.loads_kg[good]) - curve.normalized[good])))


def _sci(value: float) -> str:
    """Two significant digits in scientific notation, ``6.9e14``."""
    mantissa, exponent = f"{value:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _deviation_text(value: float) -> str:
    """A deviation for the text; round-off is named as such (its digits change with BLAS)."""
    if math.isnan(value):
        return "an unknown amount (the 5 kg load it is normalised by returned no forces)"
    return f"less than {_sci(ROUND_OFF)} (round-off)" if value < ROUND_OFF else f"{value:.3f}"


def _reference_arms_at_90() -> str:
    ref = {p.muscle: p.moment_arms_m[1] for p in reference_points()
           if p.joint == "elbow" and p.angle_deg == 90.0}
    return ", ".join(f"{1e3 * ref[n]:.1f}" for n in ("BIClong", "BRA", "BRD")) + " mm"


def _moment_arms_at_90(model: Model) -> dict[str, float]:
    st = compute_statics(model, [0.0, math.pi / 2, 0.0])
    return {n: st.moment_arm(n, "elbow") for n in ("BIClong", "BRA", "BRD", "TRIlong")}


TRICEPS = ("TRIlong", "TRIlat", "TRImed")
SILENT_N = 1e-3  # N: a force below this prints as 0.000 in the tables

# The anatomical model's results before issue 12 (commit a6a1f9d: one wrist hinge at the
# radiocarpal centre, carpal-row special points, one 21 mm cylinder for the Elbow_PT_ECRL
# ellipsoid, ECRL without it), as docs/reproduction.md printed them then; the "what changed"
# section sets today's numbers beside them. History, not a target: nothing is fitted to them.
PREVIOUS_COMMIT = "a6a1f9d"
PREVIOUS_TABLE_1_N = {"F01": 54.542, "F02": 72.813, "F03": 75.750}
PREVIOUS_TABLE_3_N = {  # Table 3 row id -> anatomical F02 forces P1-P4
    1: (5.653, 45.361, 72.813, 211.602), 2: (2.117, 37.762, 35.319, 79.246),
    3: (0.0, 0.0, 0.0, 0.0), 4: (0.0, 0.0, 0.0, 0.0), 5: (16.659, 169.534, 183.684, 623.558),
    6: (0.0, 0.0, 0.0, 0.0), 7: (1.394, 41.687, 45.862, 52.162), 8: (0.0, 9.240, 11.843, 0.0),
    9: (1.499, 0.0, 0.0, 38.190), 10: (0.0, 0.0, 0.0, 0.0), 11: (0.0, 0.0, 0.0, 0.0),
    12: (0.0, 68.524, 64.520, 35.583), 13: (0.739, 50.570, 49.531, 88.805),
    14: (0.0, 13.958, 11.933, 18.097), 15: (0.0, 49.903, 45.178, 64.249)}
PREVIOUS_BICSHORT_N = (2.649, 21.257, 34.121, 99.160)
PREVIOUS_WRIST_TORQUE_NM = 2.643  # required at the wrist, 30 N at the end of the hand, P2-P4
# moment arms (mm) then: about the elbow at elbow 0 (position 4), about the wrist at wrist 0
PREVIOUS_ELBOW_0_MM = {"PT": 0.8, "FCU": -2.4, "FCR": 2.7, "FDSR": 0.1, "ECRL": -12.2}
PREVIOUS_WRIST_0_MM = {"FCU": 17.7, "FCR": 17.3, "ECRL": -12.5, "FPL": 11.7, "FDSR": 14.7}
PREVIOUS_TABLE_4_F02_AT_05 = 0.272
# elbow moment arms (mm) at elbow 90 deg before the elbow turned about the reference's axis
# (docs/reproduction.md of commit bb896db)
PREVIOUS_ARMS_AT_90_MM = {"BIClong": 40.4, "BRA": 22.8, "BRD": 65.5}
# passive force (paper's Eq. 11) of PT at position 1 (elbow straight), N; docs/myoarm_positions.md
# bounds the paper arm's forces below by it
PREVIOUS_PT_PASSIVE_P1_N = 121.5


def _elbow_angle_where(fn: Callable[[float], float], lo_deg: float, hi_deg: float
                       ) -> float | None:
    """Elbow angle (deg) in [lo, hi] where ``fn(elbow_rad)`` changes sign, None if it does not."""
    import scipy.optimize

    lo, hi = math.radians(lo_deg), math.radians(hi_deg)
    if fn(lo) * fn(hi) > 0.0:
        return None
    return math.degrees(scipy.optimize.brentq(fn, lo, hi, xtol=1e-6))


def _triceps_geometry(model: Model) -> dict[str, float] | None:
    """Why the paper routing's triceps flex the elbow in deep flexion (see :func:`_comparison`).

    Returns None unless every triceps head runs straight from origin to insertion (no special
    point) and inserts on the forearm; else the insertion's position in the forearm frame
    (``behind_mm``, ``above_mm`` the elbow centre), the elbow angle at which it passes in front
    of the elbow centre (``insertion_deg``) and the angle at which TRIlong's moment arm turns
    positive (``arm_deg``).
    """
    import mujoco

    m = model.mj_model
    for name in TRICEPS:
        tendon = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{name}_insertion")
        if tendon < 0 or site < 0 or m.tendon_num[tendon] != 2 \
                or m.body(int(m.site_bodyid[site])).name != "forearm":
            return None
    site = m.site("TRIlong_insertion")
    data = mujoco.MjData(m)

    def insertion_ahead_m(elbow: float) -> float:  # world X: ventral
        data.qpos[:] = model.qpos_of(np.array([0.0, elbow, 0.0]))
        mujoco.mj_kinematics(m, data)
        return float(data.site("TRIlong_insertion").xpos[0] - data.site("elbow_centre").xpos[0])

    statics = StaticsEngine(model)
    insertion_deg = _elbow_angle_where(insertion_ahead_m, 0.0, 150.0)
    arm_deg = _elbow_angle_where(
        lambda e: statics.compute([0.0, e, 0.0]).moment_arm("TRIlong", "elbow"), 0.0, 150.0)
    if insertion_deg is None or arm_deg is None:
        return None
    return dict(behind_mm=-1e3 * float(site.pos[0]), above_mm=1e3 * float(site.pos[2]),
                insertion_deg=insertion_deg, arm_deg=arm_deg)


def _comparison(models: dict[str, Model], curves: dict[str, list[Table4Curve]],
                sections: list[str], t1_cases: dict[str, list[Table1Case]],
                t3_solutions: dict[str, dict[int, PostureSolution]],
                extras: _ExtraSolves) -> str:
    """The written comparison, from the tables already computed and ``extras``."""

    c4 = {c.label: c for c in curves["anatomical"]}
    lines = ["# limbsim against Valdmanová & Čechová (2013)", "",
             "Computed by `limbsim reproduce`; nothing is tuned to the paper. "
             "Anatomy: MoBL-ARMS (Holzbaur et al. 2005; Saul et al. 2015). Forces in N. "
             "*published* marks the paper's numbers; *anatomical* and *paper* are limbsim's two "
             "muscle routings (`--variant`). Iterations as the solvers report them, for "
             "successful solves. A solve that did not succeed is given by its status class "
             "only (\"fails (inaccurate: SLSQP stopped early)\", \"fails (solver_error)\", "
             "\"infeasible\"; n/a for its iterations and forces): a failed run's iterations, "
             "forces and message change from run to run, with the number of BLAS threads and "
             "from release to release.", "",
             f"Made with {versions_made_with()}. The iteration counts, and the optimum a "
             f"solver's tolerance stops at, depend on these versions; `constraints.txt` pins "
             f"the ones the committed copy (`docs/reproduction.md`) is checked with.", ""]
    lines += sections
    if "anatomical" in models:
        lines += _issue12_lines(models["anatomical"], t1_cases["anatomical"],
                                t3_solutions["anatomical"], c4)
    lines += ["", "## Where and why we differ", ""]
    arms = {v: _moment_arms_at_90(m) for v, m in models.items()}
    if "anatomical" in arms:
        a = arms["anatomical"]
        lines.append(
            f"- **Anatomy.** The paper's muscle table is not published; limbsim uses MoBL-ARMS "
            f"attachments, Fmax and fibre lengths. At 90° of elbow flexion the anatomical model's "
            f"moment arms are biceps {1e3 * a['BIClong']:.1f} mm, brachialis "
            f"{1e3 * a['BRA']:.1f} mm, brachioradialis {1e3 * a['BRD']:.1f} mm (the reference "
            f"model's: {_reference_arms_at_90()}), so the forces differ from the paper's even "
            f"where the pattern agrees: in positions 2-4 the elbow and wrist flexors carry the "
            f"load.")
        lines += _extensor_lines(t3_solutions["anatomical"])
        sol3 = t3_solutions["anatomical"]
        st1 = sol3[1].statics
        lines.append(
            f"- **Position 1 (hanging).** The paper's forces are all zero. In limbsim the joint "
            f"centres, centres of mass and the end of the hand have the reference model's "
            f"few-millimetre horizontal offsets, so the hanging limb still needs "
            f"{st1.required_torque_Nm[1]:.3f} N·m at the elbow and "
            f"{st1.required_torque_Nm[2]:.3f} N·m at the wrist, and small forces remain.")
        q4 = _joint_angles(4)
        st4 = compute_statics(models["anatomical"], q4)
        lines.append(
            f"- **Positions 3 and 4.** Read as absolute segment rotations, position 4 puts the arm "
            f"forward and the elbow straight (joint angles {np.degrees(q4).round(1).tolist()} "
            f"deg). The load torque is that of position 3, but a straight elbow gives the flexors "
            f"short moment arms (biceps {1e3 * st4.moment_arm('BIClong', 'elbow'):.1f} mm), so "
            f"limbsim needs much larger forces there; the paper's nearly equal forces in "
            f"positions 3 and 4 suggest moment arms that hardly change with the elbow angle.")
    if "paper" in arms:
        p_ = arms["paper"]
        sol3p = t3_solutions["paper"]
        held = ", ".join(
            f"P{n}: {'held' if s_.success else 'not held'}"
            + (f" (at most {s_.max_load_N:.1f} N)" if s_.max_load_N is not None else "")
            for n, s_ in sol3p.items())
        lines.append(
            f"- **Routing.** The `paper` variant applies the paper's special-point construction "
            f"literally to the same attachments. The bisector points pull flexor strings towards "
            f"the elbow centre: at 90° its moment arms are biceps {1e3 * p_['BIClong']:.1f} mm, "
            f"brachialis {1e3 * p_['BRA']:.1f} mm, brachioradialis {1e3 * p_['BRD']:.1f} mm. "
            f"With 30 N at the end of the hand: {held}. The paper's own, unpublished, "
            f"attachment points evidently avoided this; `limbsim validate` lists both variants' "
            f"moment arms against the reference curves.")
        lines += _paper_routing_position_2_lines(models["paper"], sol3p,
                                                 t3_solutions.get("anatomical"))
    lines += _table1_case_lines(t1_cases, extras)
    if "anatomical" in models:
        t1 = {c.objective: c for c in t1_cases["anatomical"]}
        f1 = _force(t1["F01"].clarabel, [BICEPS])
        f2 = _force(t1["F02"].clarabel, [BICEPS])
        lines.append(
            f"- **F01 and F02.** The paper's biceps forces for F01 and F02 agree to 0.6 mN "
            f"(138.708108 and 138.707543 N). In limbsim they are {f1:.1f} and {f2:.1f} N: with "
            f"PCSA proportional to Fmax (Fmax / 35 N/cm²), Σσ³ = Σ(F/PCSA)³ shifts force to the "
            f"muscles with large PCSA (brachialis) while ΣF² spreads it by moment arm.")
        lines += _slsqp_f02_lines(models["anatomical"], t1["F02"], extras)
    c0 = c4.get("F02")
    if c0 is not None:
        measured = np.array([p.measured_emg for p in paper.TABLE_4])
        lines.append(
            f"- **Table 4 intercept.** Normalised by the 5 kg case, the activation at 0.5 kg is "
            f"{c0.normalized[0]:.3f} in limbsim against {measured[0]:.3f} measured: it is set by "
            f"how the weight of forearm and hand (MoBL-ARMS 1.34 + 0.58 kg, centres of mass "
            f"mid-segment) compares with the load torque. The curves are straight lines in the "
            f"load (the active set does not change), so the three objectives give nearly the same "
            f"normalised activation; the mean absolute difference from the measured EMG is "
            f"{np.mean(np.abs(c0.normalized - measured)):.3f} (the paper's model: "
            f"{np.mean([abs(p.model_f02 - p.measured_emg) for p in paper.TABLE_4]):.3f}).")
    tight_f03 = c4.get("F03")
    slsqp = c4.get("F03 (SLSQP, ftol 1e-6)")
    if tight_f03 is not None and slsqp is not None and "anatomical" in models:
        t1 = {c.objective: c for c in t1_cases["anatomical"]}["F03"]
        failed = [i for i, st in enumerate(slsqp.statuses) if st != Status.OPTIMAL.name]
        count = "every load" if len(failed) == len(slsqp.statuses) else (
            f"{len(failed)} of the {len(slsqp.statuses)} loads")
        outcome = ("it converges at every load" if not failed else
                   f"it fails at {count} ({_curve_status(slsqp, fails=False)}; Table 4's "
                   f"status row)")
        early = ""
        if Status.INACCURATE.name in slsqp.statuses:
            early = (" Where it stops early SciPy reports success, but limbsim checks the "
                     "point's duality gap against `OPTIMALITY_RTOL` and reports it inaccurate "
                     "(`limbsim solve --solver SLSQP` exits 4 on it).")
        gap = ""
        if _no_forces(slsqp):
            gap = (" The plot `table4.png` draws the forces SLSQP returned where it stopped "
                   "early, and a gap in its dotted line where it returned none; the tables give "
                   "a failed run's status class only, since where such a run stops changes with "
                   "the release and the platform.")
        in_table_1 = ("converges" if t1.slsqp_default.success else
                      _status_note(t1.slsqp_default).replace("fails", "fails too", 1))
        lines.append(
            f"- **F03 and SLSQP's stopping rule.** At a fixed posture the F03 optimum is affine in "
            f"the load while the set of active muscles stays the same, so the normalised "
            f"activation is a straight line in the load: limbsim's F03 (Clarabel) deviates from "
            f"its straight-line fit by {_deviation_text(_linearity(tight_f03))}. SciPy's SLSQP "
            f"with its default ftol = 1e-6, the paper's solver, works on F in newtons with an "
            f"objective of order 0.1-1, so its absolute tolerance is met early: {outcome}."
            f"{early}{gap} In Table 1 it {in_table_1}, where Clarabel is optimal in "
            f"{_iterations(t1.clarabel)} iterations. The paper's F03 "
            f"column is not affine either (deviation {_paper_f03_nonlinearity():.3f} from a "
            f"straight line), and its Table 1 gives F03 20 iterations against 4 and 2 and a "
            f"biceps force 2 % off F01's: an early stop of the same kind fits both, though the "
            f"published numbers alone cannot prove it.")
    lines.append("")
    return "\n".join(lines)


def _issue12_lines(model: Model, t1: list[Table1Case],
                   t3: dict[int, PostureSolution], c4: dict[str, Table4Curve]) -> list[str]:
    """What changed in the anatomical model's numbers with issue 12, and why."""

    ref = {(p.muscle, p.joint, p.angle_deg): p.moment_arms_m
           for p in reference_points(consistent_only=False)}
    kept = {(p.muscle, p.joint, p.angle_deg) for p in reference_points()}
    load = [downward_load(30.0, TABLE_LOAD_SITE)]
    st3 = compute_statics(model, _joint_angles(3), load)
    st4 = compute_statics(model, _joint_angles(4), load)
    st_w = compute_statics(model, [0.0, math.pi / 2, 0.0])
    mm = lambda v: f"{1e3 * v:+.1f}"  # noqa: E731
    t1_now = {c.objective: _force(c.clarabel, [BICEPS]) for c in t1}
    header = ["Table 3 row", "model strings"] + [
        f"P{n} [N] {when}" for n in paper.TABLE_2_POSITIONS for when in (PREVIOUS_COMMIT, "now")]
    rows = []
    for row in paper.TABLE_3:
        strings = paper.TABLE_3_MODEL_MUSCLES[row.id]
        r: list[object] = [f"{row.id} {row.name}", "+".join(strings)]
        for k, n in enumerate(paper.TABLE_2_POSITIONS):
            r += [PREVIOUS_TABLE_3_N[row.id][k], _force(t3[n], strings)]
        rows.append(r)
    r = ["- biceps brachii (SH)", "BICshort"]
    for k, n in enumerate(paper.TABLE_2_POSITIONS):
        r += [PREVIOUS_BICSHORT_N[k], _force(t3[n], ["BICshort"])]
    rows.append(r)
    def reference(m: str, joint: str) -> str:
        value = mm(ref[(m, joint, 0.0)][JOINT_NAMES.index(joint)])
        if (m, joint, 0.0) in kept:
            return f"reference {value}"
        return f"reference {value}, not the slope of its own length there: left out"

    # ECRL's reported elbow moment arm at 0 under each of OpenSim's wrapping algorithms, mm
    ecrl_by_method = {w: 1e3 * wrap_method_point("ECRL", w, 0.0)[1] for w in WRAP_METHODS}
    elbow0 = ", ".join(
        f"{m} {PREVIOUS_ELBOW_0_MM[m]:+.1f} → {mm(st4.moment_arm(m, 'elbow'))} "
        f"({reference(m, 'elbow')})" for m in PREVIOUS_ELBOW_0_MM)
    wrist0 = ", ".join(
        f"{m} {PREVIOUS_WRIST_0_MM[m]:+.1f} → {mm(st_w.moment_arm(m, 'wrist'))} "
        f"({reference(m, 'wrist')})" for m in PREVIOUS_WRIST_0_MM)
    f02 = c4.get("F02")
    arms_90 = _moment_arms_at_90(model)
    return [
        "", f"## What changed with the anatomical fidelity work (issue 12), against {PREVIOUS_COMMIT}", "",
        "Only the anatomical routing changed; the paper routing's numbers are as before (its file "
        "differs only in the reference hand COM, which `centre_of_mass=\"reference\"` uses, "
        "carried to the supinated pose). The changes, each from the reference model's geometry "
        "(`docs/validation.md` has the moment arms against the reference curves), not from the "
        "paper's tables:", "",
        f"- **Two-hinge wrist.** The hand now turns as MoBL-ARMS's does: half the wrist angle "
        f"about the radiocarpal centre (the proximal carpal row), half about the midcarpal "
        f"centre, 15 mm more distal. The hand's frame, centre of mass and end point are the "
        f"reference's. The torque the wrist needs with 30 N at the end of the hand in positions "
        f"2-4 falls from {PREVIOUS_WRIST_TORQUE_NM:.2f} to {st3.required_torque_Nm[2]:.2f} N·m.",
        f"- **Wrist routing.** The two wrist hinges turn about the reference's own radiocarpal "
        f"and midcarpal flexion axes (12° and 8° off mediolateral); the wrist strings pass the "
        f"reference's carpal tori at its tangent points on the carpal row and the finger flexors "
        f"and FPL its carpal ellipsoids (as cylinders); FPL-P5, the reference's moving path "
        f"point, slides on the hand with the wrist as the reference's does (a slide joint "
        f"driven by the wrist); wrist moment arms at wrist 0, mm, before → now: {wrist0}. With the smaller "
        f"wrist torque and moment arms nearer the reference's, the wrist flexors' forces change "
        f"(Table 3 rows 12-15).",
        "- **Elbow axis.** The elbow turns about the reference's own flexion axis, "
        "(0.049, -0.998, 0.037) in the arm's frame, 3.5° off mediolateral, where it turned "
        "about the mediolateral axis. About the mediolateral axis every string that passes the "
        "elbow far from its centre along the axis had a moment arm off by about 0.05 of that "
        "offset: 1.5-1.9 mm for the extensors from the lateral epicondyle (EDC crossed zero "
        "10° early), up to 3.4 mm for the flexors from the medial one. About the reference's "
        "axis the biceps, triceps, anconeus, ECRB, EDC and ECU match the reference curves to "
        "0.01 mm. The forearm now swings a little out of the sagittal plane as the "
        "elbow flexes, as the reference's does (the end of the hand moves 3 cm medially over the "
        "elbow's range); `limbsim.ik.ArmIK` solves for it.",
        f"- **Elbow routing near full extension.** PT, FCR and FDS, from the medial "
        f"epicondyle, wrap the osculating sphere of the tip of the reference's Elbow_PT_ECRL "
        f"ellipsoid, FCU and ECRL a cylinder on its axis where they touch it (FCU's of the "
        f"cross-section there, ECRL's radius fitted to the reference ECRL curve), where "
        f"before one 21 mm cylinder never touched them and ECRL wrapped nothing. Elbow moment arms at elbow 0 (position 4 has the elbow "
        f"straight), mm, before → now: {elbow0}. At position 4 PT, FCU, FCR and FDS now flex "
        f"the elbow as the reference's do (FCU no longer extends it), PT, FCR and FDS with "
        f"moment arms still short of the reference's, and ECRL a weak flexor: they take load "
        f"off the biceps and brachialis (rows 1, 5 and 7-15, column P4). In the reference ECRL "
        f"extends the elbow there ({ecrl_by_method['hybrid']:+.1f} mm at 0°, limbsim "
        f"{mm(st4.moment_arm('ECRL', 'elbow'))}); that sign depends on OpenSim's wrapping "
        f"algorithm: recomputed with OpenSim's midpoint and axial algorithms instead of the "
        f"file's hybrid, the same ellipsoid gives {ecrl_by_method['midpoint']:+.1f} mm "
        f"(negligible) and {ecrl_by_method['axial']:+.1f} mm (a flexor) at 0° "
        f"(docs/validation.md, \"Where the sign depends on the wrapping algorithm\"; limbsim "
        f"does not meet the reference's sign there).",
        "- **Table 1.** Biceps LH, N, before → now: "
        + ", ".join(f"{o} {PREVIOUS_TABLE_1_N[o]:.3f} → {t1_now[o]:.3f}" for o in PAPER_OBJECTIVES)
        + ": at position 3 the elbow axis moved the main elbow moment arms a little (mm, "
          "before the axis → now: "
        + ", ".join(f"{n} {PREVIOUS_ARMS_AT_90_MM[n]:.1f} → {arms_90[n] * 1e3:.1f}"
                    for n in PREVIOUS_ARMS_AT_90_MM)
        + ") and the wrist changes move force between the wrist flexors, which cross the elbow "
          "too. Clarabel's iteration counts follow the new problem numbers (Table 1).",
        f"- **Table 4.** The normalised F02 activation at 0.5 kg is "
        f"{PREVIOUS_TABLE_4_F02_AT_05:.3f} → "
        f"{(f02.normalized[0] if f02 is not None else math.nan):.3f}.",
        f"- **docs/myoarm_positions.md** sets myoArm beside this anatomical model with the "
        f"physiological bounds F_PE ≤ F ≤ F_PE + F0·FL, so its paper-arm columns change with "
        f"it. At P1 (elbow straight) PT now wraps the epicondyle sphere and is longer there, "
        f"and its passive force, its lower bound, is {PREVIOUS_PT_PASSIVE_P1_N:.1f} → "
        f"{t3[1].hill.passive_force_N[model.muscle_index('PT')]:.1f} N; the triceps and the "
        f"wrist muscles follow the equilibrium.", "",
        _md_table(header, rows), ""]


def _extensor_lines(solutions: dict[int, PostureSolution]) -> list[str]:
    """Which extensors limbsim recruits in positions 2-4 where the paper has none, and why."""
    loaded = [n for n in (2, 3, 4) if solutions[n].success]
    active, silent = [], []
    for row in paper.TABLE_3:
        strings = paper.TABLE_3_MODEL_MUSCLES[row.id]
        on = [(n, _force(solutions[n], strings)) for n in loaded]
        on = [(n, f) for n, f in on if f > SILENT_N]
        if not on and all(row.force_at(n) == 0.0 for n in loaded):
            if row.name not in silent:  # the triceps has two rows
                silent.append(row.name)
        elif on and row.name.startswith("extensor"):
            active.append((row, on))
    if not active:
        return ["- **Extensors.** As in the paper, the extensors stay off in positions 2-4."]
    parts, arms, flexing = [], [], True
    for row, on in active:
        strings = paper.TABLE_3_MODEL_MUSCLES[row.id]
        parts.append(f"{'+'.join(strings)} " + _and_list(
            [f"{f:.1f} N at P{n}" for n, f in on]))
        for n, _ in on:
            forces = solutions[n].forces_by_name()
            main = max(strings, key=lambda s: forces[s])
            st = solutions[n].statics
            elbow, wrist = st.moment_arm(main, "elbow"), st.moment_arm(main, "wrist")
            flexing &= elbow > 0.0 and wrist < 0.0
            arms.append(f"{main} at P{n}: elbow {1e3 * elbow:+.1f} mm, wrist {1e3 * wrist:+.1f} mm")
    need = _and_list([f"P{n} {solutions[n].statics.required_torque_Nm[1]:.1f} against "
                      f"{solutions[n].statics.required_torque_Nm[2]:.1f}" for n in loaded])
    why = (" Both cross the elbow as well as the wrist, and at the elbow they flex: the "
           "elbow needs far more torque than the wrist (N·m, elbow against wrist: "
           f"{need}), so F02 uses them as elbow flexors while the wrist flexors balance their "
           "wrist extension." if flexing else "")
    return [f"- **Extensors.** The paper's extensors carry nothing in positions 2-4. limbsim's "
            f"anatomical routing recruits {_and_list(parts)} (Table 3); their moment arms there "
            f"({'; '.join(arms)}; positive = flexing).{why} Silent in positions 2-4, as in the "
            f"paper: {_and_list(silent).rstrip('.')}."]


def _paper_routing_position_2_lines(model: Model, solutions: dict[int, PostureSolution],
                                    anatomical: dict[int, PostureSolution] | None) -> list[str]:
    """Why the paper routing recruits the triceps at position 2 (elbow 135 deg)."""
    sol = solutions.get(2)
    if sol is None or not sol.success:
        return []
    forces = sol.forces_by_name()
    fmax = dict(zip(sol.muscle_names, sol.sharing.upper_bound_N))
    st = sol.statics
    if not all(forces[n] > SILENT_N and st.moment_arm(n, "elbow") > 0.0 for n in TRICEPS):
        return []
    elbow_deg = math.degrees(st.angles_rad[1])
    tri = ", ".join(f"{n} {forces[n]:.1f} N ({100 * forces[n] / fmax[n]:.0f} % of Fmax)"
                    for n in TRICEPS)
    tri_arms = ", ".join(f"{1e3 * st.moment_arm(n, 'elbow'):+.1f}" for n in TRICEPS)
    others = ", ".join(f"{n} {1e3 * st.moment_arm(n, 'elbow'):+.1f}"
                       for n in ("BIClong", "BICshort", "BRA", "BRD"))
    flexors = [n for n in sol.muscle_names
               if n not in TRICEPS and st.moment_arm(n, "elbow") > ROUND_OFF_ARM_M]
    largest = (f", whose Fmax ({min(fmax[n] for n in TRICEPS):.0f}-"
               f"{max(fmax[n] for n in TRICEPS):.0f} N) exceeds that of every other string that "
               f"flexes the elbow there" if min(fmax[n] for n in TRICEPS)
               > max(fmax[n] for n in flexors) else "")
    geometry = _triceps_geometry(model)
    how = ""
    if geometry is not None:
        how = (f" The construction gives the three triceps heads no special point at the elbow "
               f"(their straight origin-insertion line does not cross the elbow's plane Ω in the "
               f"hanging posture), so each runs straight to the olecranon insertion, "
               f"{geometry['behind_mm']:.1f} mm behind and {geometry['above_mm']:.1f} mm above "
               f"the elbow centre in the forearm's frame. Flexing the elbow swings that point "
               f"forward: it passes in front of the elbow centre at "
               f"{geometry['insertion_deg']:.1f}°, and from {geometry['arm_deg']:.1f}° on "
               f"(TRIlong) the straight strings run in front of the joint and shorten as the "
               f"elbow flexes further, i.e. they flex it.")
    wrap = ""
    if anatomical is not None and 2 in anatomical:
        wrap = (f" In the anatomical routing the triceps wrap around the distal humerus (the "
                f"reference model's wrapping cylinder) and keep an extending moment arm "
                f"({1e3 * anatomical[2].statics.moment_arm('TRIlong', 'elbow'):+.1f} mm for "
                f"TRIlong at {elbow_deg:.0f}°).")
    return [f"- **Position 2 in the paper routing.** The triceps carry {tri}, "
            f"{forces['TRIlat'] + forces['TRImed']:.1f} N for TRIlat + TRImed (Table 3 row 4), "
            f"where the paper's triceps carry nothing.{how} At {elbow_deg:.0f}° their elbow "
            f"moment arms are {tri_arms} mm against {others} mm (positive = flexing): the "
            f"triceps are the strongest elbow flexors this routing has there. The load and the "
            f"limb's weight need {st.required_torque_Nm[1]:.1f} N·m of elbow flexion; with moment "
            f"arms of a few millimetres the strings that flex it pull "
            f"{sum(forces[n] for n in TRICEPS + tuple(flexors)):.0f} N in all. F02's optimum "
            f"gives a string below its bounds whose only balanced joint is the elbow a force "
            f"F ∝ PCSA^1.5 √r (PCSA ∝ Fmax), so most of it goes to the triceps{largest}, "
            f"close to their upper bound Fmax.{wrap}"]


def _table1_case_lines(t1_cases: dict[str, list[Table1Case]], extras: _ExtraSolves) -> list[str]:
    """What limbsim computes for Table 1 instead of Sec. 3.1's palm-to-body case, and why."""
    p_t1 = paper.TABLE_1["F02"].biceps_force_N
    p_t3 = paper.TABLE_3[0].force_at(3)
    here = ""
    if "anatomical" in t1_cases:
        f02 = {c.objective: c for c in t1_cases["anatomical"]}["F02"]
        here = (f" With the 30 N at the hand's centre of gravity instead (Table 4's site, "
                f"mid-way along the hand, about where the middle of the palm is) the F02 biceps force is "
                f"{_force(extras.f02_at_hand_com, [BICEPS]):.1f} N instead of "
                f"{_force(f02.clarabel, [BICEPS]):.1f} N.")

    arm = {pose: compute_statics(load_model(Variant.ANATOMICAL, forearm=pose),
                                 [0.0, math.pi / 2, 0.0]).moment_arm(BICEPS, "elbow")
           for pose in ("supinated", "neutral")}
    reference_neutral = float(next(r for r in read_table("muscles.csv")
                                   if r["name"] == BICEPS)["ma_elbow_90_neutral_m"])
    return [f"- **Table 1's case (Sec. 3.1) and forearm rotation.** The paper computes Table 1 "
            f"with the palm turned to the body and the 30 N \"vertically down to the palm\", and "
            f"its EMG experiment (Table 4) has the palm turned to the body too. limbsim's Tables "
            f"1, 3 and 4 above use Table 3's position 3: the forearm supinated (palm forward when "
            f"the arm hangs, so palm up at 90° of elbow flexion) and the load at the end of the "
            f"hand (the head of the third metacarpal), because MoBL-ARMS's reference moment arms, "
            f"which the model is validated against, are those of the supinated forearm, and the "
            f"paper's own Table 1 F02 biceps force ({p_t1:.6f} N) equals its Table 3 position 3 "
            f"value ({p_t3:.3f} N) to {1e3 * abs(p_t1 - p_t3):.1f} mN, so its Table 1 run was "
            f"evidently the Table 3 case, whatever Sec. 3.1 says; \"down to the palm\" names no "
            f"point of the hand.{here} The tables \"by forearm rotation\" give Tables 1 and 4 "
            f"with the forearm neutral as well (`load_model(forearm=\"neutral\")`, `--forearm "
            f"neutral`: MoBL-ARMS's paths, wraps and joint centres with the palm to the body; "
            f"the rotation is fixed, the model has no pronation-supination joint). At 90° of "
            f"elbow flexion the biceps' moment arm is {1e3 * arm['neutral']:.1f} mm with the "
            f"forearm neutral (the reference model's, neutral: {1e3 * reference_neutral:.1f} mm) "
            f"and {1e3 * arm['supinated']:.1f} mm supinated; the wrist hinge, still sagittal, "
            f"turns the hand in radial-ulnar deviation when the palm faces the body."]


def _slsqp_f02_lines(model: Model, case: Table1Case, extras: _ExtraSolves) -> list[str]:
    """Why SciPy's SLSQP fails on F02 in the paper's units, and what the paper may have done."""
    default, tight = case.slsqp_default, extras.slsqp_f02_tight_ftol
    if default.success or not case.clarabel.success:
        return []
    # the status class only: SciPy's message for this failure changed between releases
    # ("Positive directional derivative for linesearch", "Inequality constraints incompatible")
    same = ("fails the same way" if tight.status is default.status
            else "converges" if tight.success else _status_note(tight))
    forces = case.clarabel.sharing.forces_N
    pcsa = model.muscle_parameters.pcsa_m2
    gradient = float(np.max(3.0 * forces ** 2 / pcsa ** 3))
    scaled = case.slsqp_tight
    converged = ""
    if scaled.success:
        converged = (f" Scaled, with F/Fmax as unknowns and the objective divided by its value "
                     f"with every muscle at 10 % of Fmax (`PostureSolver(..., solver=\"SLSQP\", "
                     f"slsqp_normalized=True)`), the same SLSQP with ftol = 1e-12 converges in "
                     f"{_iterations(scaled)} iterations to Clarabel's optimum (biceps "
                     f"{_force(scaled, [BICEPS]):.3f} N against "
                     f"{_force(case.clarabel, [BICEPS]):.3f} N; Table 1, \"SLSQP scaled\").")
    return [f"- **SLSQP on F02.** On the paper's formulation (forces in N, σ = F/PCSA in Pa) "
            f"SciPy's SLSQP {_status_note(default)} on F02 at the default ftol = 1e-6 (Table 1; "
            f"an LP confirms that the load can be held), and with ftol = 1e-12 it {same}: the "
            f"tolerance is not the cause, the scaling is. In SI "
            f"units Σσ³ is {_sci(case.clarabel.sharing.objective_value)} Pa³ at the optimum and "
            f"its gradient 3σ²/PCSA up to {_sci(gradient)} Pa³/N, while the equilibrium "
            f"constraints are a few N·m; SLSQP starts from F = 0 with the identity as its "
            f"Hessian estimate, a model of the problem off by many orders of magnitude, and its "
            f"step fails (the message SciPy gives for it changes with SciPy's release, so only "
            f"the status class is given here).{converged} The paper reports convergence in 2 iterations and does not "
            f"state σ's units: in N/cm² or MPa the same objective is 1e12 or 1e18 times "
            f"smaller than in Pa, which changes how SLSQP behaves; the published numbers cannot "
            f"tell what the paper used."]


def _paper_f03_nonlinearity() -> float:
    loads = np.array([r.load_kg for r in paper.TABLE_4])
    vals = np.array([r.model_f03 for r in paper.TABLE_4])
    coef = np.polyfit(loads, vals, 1)
    return float(np.max(np.abs(np.polyval(coef, loads) - vals)))
