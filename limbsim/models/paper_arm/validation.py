"""Moment arms of the model against the MoBL-ARMS reference curves.

The reference curves and the points left out of every comparison are described in
:mod:`limbsim.models.paper_arm.reference`. In the source the scapula and clavicle move with shoulder elevation;
in limbsim's model the frame stays fixed, so the shoulder comparison shows what a fixed frame
costs (the shoulder is not balanced by default).

A jump check samples every moment arm on a fine grid over the whole joint range and reports the
largest change between neighbouring samples: a routing whose string snaps over a wrapping
surface or through a special point shows up there.

A muscle that does not cross a joint has no moment arm about it in the model nor in the
reference; its RMSE there (zero) would read as a perfect match, so the tables say "n/a (does not
cross)" instead. ``python -m limbsim.models.paper_arm.validation`` prints :func:`validation_report`, which is
``docs/validation.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from limbsim.statics.engine import StaticsEngine
from limbsim.statics.mechanics import mean_moment_arm
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import arm_build
from limbsim.models.paper_arm.model import JOINT_NAMES, Variant, load_model
from limbsim.models.paper_arm.reference import (CONSISTENCY_LIMIT_M, WRAP_METHODS, InconsistentStep,
                                         inconsistent_steps, neighbouring_steps,
                                         reference_points,
                                         sign_depends_on_wrap_method)

__all__ = ["MAIN_ELBOW_MUSCLES", "MomentArmCheck", "StepCheck", "TargetCheck",
           "WRAP_SPREAD_QUANTITY", "format_steps", "format_targets", "format_validation",
           "format_wrap_methods", "step_checks", "target_checks", "validate_all",
           "validate_moment_arms", "validation_report"]

MAIN_ELBOW_MUSCLES = ("BIClong", "BICshort", "BRA", "BRD", "TRIlong", "TRIlat", "TRImed")
JOINTS = JOINT_NAMES
JUMP_GRID_STEP_DEG = 0.5
NEGLIGIBLE_M = 1e-3  # |moment arm| below 1 mm: "negligible" (the reference's NOTES.md roles)
REFERENCE_ANGLE_DEG = 0.0  # the reference posture of every sweep: the swept joint at 0
CROSSING_TOL_M = 1e-9  # |moment arm| below this everywhere: the muscle does not span the joint
# (the model's arms about a joint a string does not span are ~1e-17 m: round-off)


@dataclass(frozen=True)
class MomentArmCheck:
    """One muscle and joint of one model variant against the reference curve.

    Attributes:
        variant: model variant.
        muscle: muscle string.
        joint: ``shoulder``, ``elbow`` or ``wrist`` (the sweep over that joint).
        rmse_m: root-mean-square difference over the compared reference points, m.
        max_abs_error_m: largest absolute difference, m.
        n_points: reference points compared.
        max_jump_m: largest change of the model's moment arm between neighbouring samples
            ``JUMP_GRID_STEP_DEG`` apart over the whole joint range (other joints as in the sweep).
        model_m: (n_points,) the model's moment arms, m.
        reference_m: (n_points,) the reference's, m.
        angles_deg: (n_points,) sweep angles.
        model_crosses: the model's moment arm about ``joint`` exceeds :data:`CROSSING_TOL_M`
            somewhere on the fine grid over the joint range.
        slope_at_zero_m: where the reference's point at the reference posture is left out because
            its moment arm is not the slope of its own length there
            (:func:`~limbsim.models.paper_arm.reference.inconsistent_steps`), the mean moment arm over
            the two steps next to it from the lengths, ``-(L(+s) - L(-s)) / 2s``, as
            (model, reference), m; None otherwise.
        length_slope_rmse_m: over every step of the sweep, inconsistent ones included, the RMSE
            of the model's mean moment arm from its lengths against the reference's from its
            lengths, ``-(L2 - L1) / (q2 - q1)``: the two paths compared by their lengths alone
            (NaN with fewer than two points).
        left_out_steps_m: the sweep's steps where the reference's moment arm is not the slope of
            its length (:func:`~limbsim.models.paper_arm.reference.inconsistent_steps`; their points are
            left out of the comparison above), each as (from deg, to deg, model's mean moment
            arm from its lengths, reference's from its lengths), m.
        wrap_spread_steps_m: the left-out steps whose sign depends on OpenSim's wrapping
            algorithm (:func:`~limbsim.models.paper_arm.reference.sign_depends_on_wrap_method`: the
            reference's mean moment arm from its lengths has both signs among the algorithms,
            beyond :data:`NEGLIGIBLE_M`), each as (from deg, to deg, smallest, largest of
            those), m.

    The sign check of :attr:`sign_mismatch_deg` covers the kept points; on the left-out steps
    :attr:`left_out_sign_mismatch_deg` compares the two lengths' slopes (the reference's under
    its own algorithm), and :attr:`outside_wrap_spread_deg` the model's slope with the
    algorithms' spread where the sign depends on the algorithm.
    """

    variant: str
    muscle: str
    joint: str
    rmse_m: float
    max_abs_error_m: float
    n_points: int
    max_jump_m: float
    model_m: np.ndarray
    reference_m: np.ndarray
    angles_deg: np.ndarray
    model_crosses: bool = True
    slope_at_zero_m: tuple[float, float] | None = None
    length_slope_rmse_m: float = float("nan")
    left_out_steps_m: tuple[tuple[float, float, float, float], ...] = ()
    wrap_spread_steps_m: tuple[tuple[float, float, float, float], ...] = ()

    @property
    def worst_angle_deg(self) -> float:
        """Sweep angle of the largest absolute error (NaN without points)."""
        if not self.n_points:
            return float("nan")
        return float(self.angles_deg[int(np.argmax(np.abs(self.model_m - self.reference_m)))])

    def at_angle(self, angle_deg: float) -> tuple[float, float] | None:
        """(model, reference) moment arm at a sweep angle, m; None when the reference has no
        usable point there."""
        hit = np.flatnonzero(self.angles_deg == angle_deg)
        if not len(hit):
            return None
        return float(self.model_m[hit[0]]), float(self.reference_m[hit[0]])

    @property
    def sign_mismatch_deg(self) -> tuple[float, ...]:
        """Sweep angles where the model's moment arm has the other sign than the reference's,
        counting only points where the reference's exceeds :data:`NEGLIGIBLE_M` (a moment arm
        that small crosses zero somewhere near, and its sign is no anatomical role)."""
        bad = (np.abs(self.reference_m) >= NEGLIGIBLE_M) & (
            np.sign(self.model_m) != np.sign(self.reference_m))
        return tuple(float(a) for a in self.angles_deg[bad])

    @property
    def left_out_sign_mismatch_deg(self) -> tuple[tuple[float, float], ...]:
        """Left-out steps (from, to deg) where the model's mean moment arm from its lengths has
        the other sign than the reference's from its lengths, counting steps where the
        reference's is at least :data:`NEGLIGIBLE_M`."""
        return tuple((a, b) for a, b, mine, ref in self.left_out_steps_m
                     if abs(ref) >= NEGLIGIBLE_M and np.sign(mine) != np.sign(ref))

    @property
    def outside_wrap_spread_deg(self) -> tuple[tuple[float, float], ...]:
        """Steps of :attr:`wrap_spread_steps_m` (from, to deg) where the model's mean moment arm
        from its lengths lies outside the spread of OpenSim's wrapping algorithms."""
        mine = {(a, b): m for a, b, m, _ref in self.left_out_steps_m}
        return tuple((a, b) for a, b, lo, hi in self.wrap_spread_steps_m
                     if not lo <= mine[(a, b)] <= hi)

    @property
    def crosses_joint(self) -> bool:
        """False when neither the model nor the reference gives the muscle a moment arm about the
        joint: it does not cross it (the reference's arms, where there are any, are all below
        :data:`CROSSING_TOL_M` too)."""
        if self.model_crosses:
            return True
        return bool(self.n_points) and bool(np.max(np.abs(self.reference_m)) >= CROSSING_TOL_M)


def validate_moment_arms(model: Model | None = None) -> list[MomentArmCheck]:
    """Compare every muscle's moment arms with the reference curves, sweep by sweep."""
    model = model or load_model()
    solver = StaticsEngine(model)
    points = reference_points()
    every = reference_points(consistent_only=False)
    kept = {(p.muscle, p.joint, p.angle_deg) for p in points}
    steps = inconsistent_steps(every)
    checks = []
    for j, joint in enumerate(JOINTS):
        sweep = [p for p in points if p.joint == joint]
        # the statics of each posture of the sweep, once: every muscle's point there shares it
        statics = {}
        for p in every:
            if p.joint == joint and p.angle_deg not in statics:
                statics[p.angle_deg] = solver.compute(p.joint_angles_rad)
        arms = {a: st.moment_arms_m[j] for a, st in statics.items()}
        lengths = {a: st.mtu_length_m for a, st in statics.items()}
        fixed = sweep[0].joint_angles_rad.copy()
        lo, hi = model.joint_ranges_rad[j]
        fine = []
        for v in np.arange(lo, hi + 1e-12, np.radians(JUMP_GRID_STEP_DEG)):
            fixed[j] = v
            fine.append(solver.compute(fixed).moment_arms_m[j])
        jumps = np.max(np.abs(np.diff(np.array(fine), axis=0)), axis=0)
        spans = np.max(np.abs(np.array(fine)), axis=0) >= CROSSING_TOL_M
        for k, muscle in enumerate(model.muscle_names):
            mine = [p for p in sweep if p.muscle == muscle]
            mod_a = np.array([arms[p.angle_deg][k] for p in mine])
            ref_a = np.array([p.moment_arms_m[j] for p in mine])
            err = mod_a - ref_a
            curve = [p for p in every if p.joint == joint and p.muscle == muscle]
            slope = _slope_at_zero(lengths, curve, kept, k)
            slopes = _slopes(lengths, curve, k)
            mine_steps = [st for st in steps if st.muscle == muscle and st.joint == joint]
            flagged = {(st.from_deg, st.to_deg) for st in mine_steps}
            spreads = [(st.from_deg, st.to_deg, min(st.from_length_by_wrap_method_m.values()),
                        max(st.from_length_by_wrap_method_m.values())) for st in mine_steps
                       if sign_depends_on_wrap_method(st.from_length_by_wrap_method_m,
                                                      NEGLIGIBLE_M)]
            checks.append(MomentArmCheck(
                variant=arm_build(model).variant.value, muscle=muscle, joint=joint,
                rmse_m=float(np.sqrt(np.mean(err ** 2))) if len(err) else float("nan"),
                max_abs_error_m=float(np.abs(err).max()) if len(err) else float("nan"),
                n_points=len(err), max_jump_m=float(jumps[k]), model_m=mod_a, reference_m=ref_a,
                angles_deg=np.array([p.angle_deg for p in mine]), model_crosses=bool(spans[k]),
                slope_at_zero_m=slope, length_slope_rmse_m=_length_slope_rmse(slopes),
                left_out_steps_m=tuple(x for x in slopes if x[:2] in flagged),
                wrap_spread_steps_m=tuple(spreads)))
    return checks


def _slopes(lengths: dict, curve: list, k: int) -> list[tuple[float, float, float, float]]:
    """(from deg, to deg, model, reference) mean moment arm from the lengths over each step of
    the curve, m; ``lengths``: sweep angle -> the model's (K,) muscle-tendon lengths there."""
    out = []
    for a, b in neighbouring_steps(curve):
        qa, qb = np.radians(a.angle_deg), np.radians(b.angle_deg)
        out.append((a.angle_deg, b.angle_deg,
                    float(mean_moment_arm(lengths[a.angle_deg][k], lengths[b.angle_deg][k], qa,
                                          qb)),
                    float(mean_moment_arm(a.mtu_length_m, b.mtu_length_m, qa, qb))))
    return out


def _length_slope_rmse(slopes: list[tuple[float, float, float, float]]) -> float:
    """RMSE over the steps of the model's mean moment arm from its lengths against the
    reference's from its lengths, m (NaN without a step)."""
    if not slopes:
        return float("nan")
    err = np.array([mine - ref for _a, _b, mine, ref in slopes])
    return float(np.sqrt(np.mean(err ** 2)))


def _slope_at_zero(lengths: dict, curve: list, kept: set, k: int
                   ) -> tuple[float, float] | None:
    """(model, reference) mean moment arm from the lengths over the steps on both sides of the
    reference posture, when the reference's own point there was left out as inconsistent."""
    at = {p.angle_deg: p for p in curve}
    zero = at.get(REFERENCE_ANGLE_DEG)
    if zero is None or (zero.muscle, zero.joint, zero.angle_deg) in kept:
        return None
    angles = sorted(at)
    i = angles.index(REFERENCE_ANGLE_DEG)
    if i == 0 or i == len(angles) - 1:
        return None
    a, b = at[angles[i - 1]], at[angles[i + 1]]
    qa, qb = np.radians(a.angle_deg), np.radians(b.angle_deg)
    model = mean_moment_arm(lengths[a.angle_deg][k], lengths[b.angle_deg][k], qa, qb)
    return float(model), float(mean_moment_arm(a.mtu_length_m, b.mtu_length_m, qa, qb))


@dataclass(frozen=True)
class StepCheck:
    """A step of a reference sweep where the reference's moment arm is not the slope of its own
    length (:func:`~limbsim.models.paper_arm.reference.inconsistent_steps`), with the model's.

    Attributes:
        step: the reference's step: its mean moment arm from its lengths and from its reported
            moment arms.
        model_m: the model's mean moment arm over the step from its own lengths,
            ``-(L2 - L1) / (q2 - q1)``, m.
    """

    step: InconsistentStep
    model_m: float


def step_checks(checks: list[MomentArmCheck]) -> list[StepCheck]:
    """Every :func:`~limbsim.models.paper_arm.reference.inconsistent_steps` step with the model's mean
    moment arm over it from its lengths, read from one model's checks
    (:attr:`MomentArmCheck.left_out_steps_m`, where :func:`validate_moment_arms` computed it)."""
    model_m = {(c.muscle, c.joint, a, b): mine for c in checks
               for a, b, mine, _ref in c.left_out_steps_m}
    return [StepCheck(step, model_m[(step.muscle, step.joint, step.from_deg, step.to_deg)])
            for step in inconsistent_steps()]


def format_steps(checks: list[StepCheck]) -> str:
    """A Markdown table of the steps where the reference disagrees with itself, with the
    model's mean moment arm over each."""
    lines = ["| muscle | joint | step [°] | reference from its lengths [mm] | reference, mean of "
             "its moment arms [mm] | model from its lengths [mm] |",
             "|---|---|---|---:|---:|---:|"]
    for c in checks:
        s = c.step
        lines.append(f"| {s.muscle} | {s.joint} | {s.from_deg:g} to {s.to_deg:g} | "
                     f"{_mm(s.from_length_m)} | {_mm(s.reported_m)} | {_mm(c.model_m)} |")
    return "\n".join(lines)


def format_wrap_methods(checks: list[StepCheck]) -> str:
    """A Markdown table of the inconsistent steps that ``wrap_methods.csv`` covers: the mean
    moment arm from the source's lengths under each of OpenSim's wrapping algorithms, whether
    the sign depends on the algorithm, and the model's."""
    names = {m: f"{m} (the source's)" if m == "hybrid" else m for m in WRAP_METHODS}
    head = (["muscle", "joint", "step [°]"] + [f"{names[m]} [mm]" for m in WRAP_METHODS]
            + ["sign depends on the algorithm", "model [mm]"])
    lines = ["| " + " | ".join(head) + " |",
             "|---|---|---|" + "---:|" * len(WRAP_METHODS) + "---|---:|"]
    for c in checks:
        s = c.step
        by_method = s.from_length_by_wrap_method_m
        if by_method is None:
            continue
        depends = sign_depends_on_wrap_method(by_method, NEGLIGIBLE_M)
        lines.append(f"| {s.muscle} | {s.joint} | {s.from_deg:g} to {s.to_deg:g} | "
                     + " | ".join(_mm(by_method[m]) for m in WRAP_METHODS)
                     + f" | {'yes' if depends else 'no'} | {_mm(c.model_m)} |")
    return "\n".join(lines)


def _mm(value_m: float) -> str:
    return f"{1e3 * value_m:.2f}"


def _sweep_table(checks: list[MomentArmCheck], joint: str) -> list[str]:
    head = ["muscle", "RMSE [mm]", "largest error [mm]", "at [°]",
            f"model at {REFERENCE_ANGLE_DEG:g}° [mm]", f"reference at {REFERENCE_ANGLE_DEG:g}° [mm]",
            "other sign at [°]"]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for c in checks:
        if c.joint != joint:
            continue
        if not c.crosses_joint:
            cells = [c.muscle] + ["does not cross"] + [""] * (len(head) - 2)
        elif not c.n_points:
            cells = [c.muscle, "no reference data"] + [""] * (len(head) - 2)
        else:
            at = c.at_angle(REFERENCE_ANGLE_DEG)
            cells = [c.muscle, _mm(c.rmse_m), _mm(c.max_abs_error_m), f"{c.worst_angle_deg:g}",
                     _mm(at[0]) if at else "no point", _mm(at[1]) if at else "no point",
                     ", ".join(f"{a:g}" for a in c.sign_mismatch_deg) or "none"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


SWEEP_TITLES = {"elbow": "elbow sweep 0-130° (shoulder 0, wrist 0)",
                "wrist": "wrist sweep -70..70° (elbow 90°, shoulder 0)",
                "shoulder": "shoulder sweep 0-90° (elbow 90°, wrist 0)"}


def format_validation(checks_by_variant: dict[str, list[MomentArmCheck]]) -> str:
    """Markdown tables, per model and sweep: each muscle's RMSE against the reference, its largest
    error and the angle where it occurs, both moment arms at the reference posture (the swept
    joint at 0) and the angles where the signs differ; "does not cross" for a muscle that does
    not span the swept joint (its zero moment arm is no match to report)."""
    blocks = []
    for variant, checks in checks_by_variant.items():
        lines = [f"**{variant}**"]
        for joint in ("elbow", "wrist", "shoulder"):
            lines += ["", f"*{SWEEP_TITLES[joint]}*", ""] + _sweep_table(checks, joint)
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


@dataclass(frozen=True)
class TargetCheck:
    """One target of the anatomical model against the reference (issue 12).

    Attributes:
        muscle, joint: what is checked.
        quantity: ``"rmse"``, ``"error at 0"``, ``"error at 0, from lengths"``,
            ``"rmse from lengths, all points"``, ``"largest error"``, ``"sign"`` or
            ``"sign from lengths, left-out steps"``.
        value_m: the measured value (m; for the signs the number of points or steps of the
            other sign).
        limit_m: the target (m; 0 for the signs).
        met: value within the target.
    """

    muscle: str
    joint: str
    quantity: str
    value_m: float
    limit_m: float

    @property
    def met(self) -> bool:
        return bool(self.value_m <= self.limit_m)


WRIST_TARGET_MUSCLES = ("FCR", "FCU", "ECRL", "ECRB", "ECU", "EDCL", "EDCR", "EDCM", "EDCI",
                        "FDSL", "FDSR", "FDSM", "FDSI", "FPL")
WRIST_AT_ZERO_M = 1.5e-3
LENGTH_TARGET_MUSCLES = ("FPL",)
"""Wrist muscles also checked on their lengths over the whole sweep: FPL's reported moment arm
leaves out its moving point's slide (limbsim.models.paper_arm.reference), so there the reference's
path is its length, and the points left out must still match by length."""
WRIST_RMSE_M = 2e-3
ELBOW_LARGEST_M = CONSISTENCY_LIMIT_M  # issue 12's 3 mm; the reference's consistency rule uses it
ELBOW_RMSE_MUSCLES = ("PT", "FCU", "FCR", "ECRL")
ELBOW_RMSE_M = 2e-3
SHOULDER_RMSE_MUSCLES = ("BIClong", "BICshort", "TRIlong")
SHOULDER_RMSE_M = 3e-3


WRAP_SPREAD_QUANTITY = "within the wrapping algorithms' spread, left-out steps"
"""The target added beside the sign on a left-out step whose sign depends on OpenSim's wrapping
algorithm (:attr:`MomentArmCheck.outside_wrap_spread_deg`); it does not replace the sign."""


def target_checks(checks: list[MomentArmCheck], *, shoulder: bool = False) -> list[TargetCheck]:
    """The targets of issue 12 on one model's checks: wrist muscles within 1.5 mm at wrist 0 and
    2 mm RMSE; every elbow-crossing muscle of the reference's sign (where the reference's moment
    arm is not negligible) with its largest error within 3 mm, and PT, FCU, FCR, ECRL within
    2 mm RMSE; with ``shoulder`` (the moving shoulder girdle) BIC and TRIlong within 3 mm RMSE
    over the shoulder sweep. A muscle whose reference point at wrist 0 is left out because the
    reference's moment arm there is not the slope of its length (FPL) is checked at 0 on the
    mean moment arm from the lengths over the steps next to 0, model against reference, and
    (:data:`LENGTH_TARGET_MUSCLES`) by its lengths over the whole sweep within 2 mm RMSE; one
    without a reference point there for another reason (EDCM: the reference's own path fails
    there) on RMSE only. An elbow muscle with left-out steps is checked there by the sign of
    its lengths' slope (:attr:`MomentArmCheck.left_out_sign_mismatch_deg`), and where that sign
    depends on OpenSim's wrapping algorithm, also by lying within the algorithms' spread
    (:data:`WRAP_SPREAD_QUANTITY`)."""
    index = {(c.muscle, c.joint): c for c in checks}
    out = []
    for m in WRIST_TARGET_MUSCLES:
        c = index[(m, "wrist")]
        at = c.at_angle(REFERENCE_ANGLE_DEG)
        if at is not None:
            out.append(TargetCheck(m, "wrist", "error at 0", abs(at[0] - at[1]), WRIST_AT_ZERO_M))
        elif c.slope_at_zero_m is not None:
            mine, ref = c.slope_at_zero_m
            out.append(TargetCheck(m, "wrist", "error at 0, from lengths", abs(mine - ref),
                                   WRIST_AT_ZERO_M))
        out.append(TargetCheck(m, "wrist", "rmse", c.rmse_m, WRIST_RMSE_M))
        if m in LENGTH_TARGET_MUSCLES:
            out.append(TargetCheck(m, "wrist", "rmse from lengths, all points",
                                   c.length_slope_rmse_m, WRIST_RMSE_M))
    for c in checks:
        if c.joint != "elbow" or not c.crosses_joint or not c.n_points:
            continue
        out.append(TargetCheck(c.muscle, "elbow", "sign", float(len(c.sign_mismatch_deg)), 0.0))
        if c.left_out_steps_m:
            out.append(TargetCheck(c.muscle, "elbow", "sign from lengths, left-out steps",
                                   float(len(c.left_out_sign_mismatch_deg)), 0.0))
        if c.wrap_spread_steps_m:
            out.append(TargetCheck(c.muscle, "elbow", WRAP_SPREAD_QUANTITY,
                                   float(len(c.outside_wrap_spread_deg)), 0.0))
        out.append(TargetCheck(c.muscle, "elbow", "largest error", c.max_abs_error_m,
                               ELBOW_LARGEST_M))
        if c.muscle in ELBOW_RMSE_MUSCLES:
            out.append(TargetCheck(c.muscle, "elbow", "rmse", c.rmse_m, ELBOW_RMSE_M))
    if shoulder:
        for m in SHOULDER_RMSE_MUSCLES:
            out.append(TargetCheck(m, "shoulder", "rmse", index[(m, "shoulder")].rmse_m,
                                   SHOULDER_RMSE_M))
    return out


# Why a target is not met, for the muscles where limbsim's routing cannot follow the reference
# (printed under the targets table only for targets that are not met).
UNMET_REASONS = {
    "FPL": "the reference's FPL-P5 is a moving path point that slides on the hand as the wrist "
           "flexes (moving_points.csv); limbsim carries it on a slide joint of the hand that "
           "follows the wrist through the quartic through the reference's samples.",
    "PT": "largest error at full extension: the reference's Elbow_PT_ECRL ellipsoid, which "
          "MuJoCo cannot wrap (only spheres and cylinders), is stood for by one sphere or "
          "cylinder per string.",
    "FCU": "as PT.",
    "FDSR": "as PT.",
    "FCR": "as PT.",
    "FDSL": "as PT.",
    "ECRL": "over elbow 0-10° (a left-out step) the reference's ECRL extends the elbow (mean "
            "moment arm from its lengths -7.5 mm; reported -2.2 mm at 0°, +4.3 mm at 10°) and "
            "limbsim's flexes it (+4.1 mm from its lengths; +3.5 mm at 0°). That sign depends on "
            "OpenSim's wrapping algorithm: recomputed with OpenSim on the reference model "
            "(`scripts/opensim_reference.py --wrap-methods`), the same ellipsoid gives an "
            "extensor under hybrid, the file's own algorithm, a negligible moment arm under "
            "midpoint (+0.5 mm from the lengths, +0.7 mm reported at 0°) and a flexor under "
            "axial (+7.9 and +4.9 mm); limbsim's lies within that spread (the target below it "
            "in the table). Under hybrid, the reference's length slope at 1° (-24.9 mm) is 24 "
            "mm from the moment arm it reports there (-0.6 mm). MuJoCo wraps spheres and "
            "cylinders only; the cylinder that stands for the lateral end of the Elbow_PT_ECRL "
            "ellipsoid keeps ECRL in front of the elbow axis for any radius between the "
            "cross-section's semi-axes (+1.4 mm over 0-10° at 8.6 mm, +4.1 mm at the fitted "
            "11.5 mm, limbsim.models.paper_arm.mjcf_writer.ECRL_WRAP_RADIUS_M).",
}
# What a reader must know about a target even when it is met (printed under the table).
TARGET_NOTES = {
    "FPL": "FPL's reported moment arm at the wrist is compared on -70..-20° only: from -10° on it "
           "is not the slope of the reference's own length (its moving FPL-P5 point: the "
           "reported moment arm leaves out the point's slide), and those points are left out "
           "(`limbsim.models.paper_arm.reference`); at 0° the model is checked against the slope of "
           "the reference's length instead, and over the whole sweep by its lengths alone "
           "(\"rmse from lengths, all points\"). limbsim's FPL-P5 slides as the reference's "
           "does: on a slide joint of the hand driven by the wrist (a joint-equality quartic "
           "through the reference's five samples, which lie on one straight line of the hand), "
           "so its moment arm includes the slide; the table \"Where the reference disagrees "
           "with itself\" below sets it beside the reference's lengths step by step.",
}


def format_targets(targets: list[TargetCheck]) -> str:
    """A Markdown table of the targets, the measured values and whether each is met."""
    lines = ["| muscle | joint | quantity | measured | target | met |",
             "|---|---|---|---:|---:|---|"]
    for t in targets:
        if t.quantity == "sign":
            measured, limit = f"{t.value_m:g} points", "0 points"
        elif t.quantity.startswith("sign") or t.quantity == WRAP_SPREAD_QUANTITY:
            measured, limit = f"{t.value_m:g} steps", "0 steps"
        else:
            measured, limit = f"{1e3 * t.value_m:.2f} mm", f"{1e3 * t.limit_m:.1f} mm"
        lines.append(f"| {t.muscle} | {t.joint} | {t.quantity} | {measured} | {limit} | "
                     f"{'yes' if t.met else '**no**'} |")
    met = sum(t.met for t in targets)
    lines += ["", f"{met} of {len(targets)} targets met."]
    unmet = list(dict.fromkeys(t.muscle for t in targets if not t.met))
    if unmet:
        lines += ["", "Not met, and why:", ""]
        lines += [f"- {m}: {UNMET_REASONS.get(m, 'not analysed yet.')}" for m in unmet]
    noted = [m for m in dict.fromkeys(t.muscle for t in targets) if m in TARGET_NOTES]
    if noted:
        lines += ["", "Notes:", ""] + [f"- {TARGET_NOTES[m]}" for m in noted]
    return "\n".join(lines)


def validation_report(checks_by_variant: dict[str, list[MomentArmCheck]]) -> str:
    """The whole Markdown document ``docs/validation.md``: what is compared, the targets of
    the anatomical model, the reference's inconsistent steps beside the model's
    (:func:`format_steps`) and the tables of :func:`format_validation`."""
    lines = [
        "# Moment-arm validation", "",
        "Written by `python -m limbsim.models.paper_arm.validation` (the tables are those `limbsim validate` "
        "prints); a test checks that this file equals a fresh run.", "",
        "Each muscle's moment arms against the MoBL-ARMS reference curves (supinated forearm), "
        "in mm, over the elbow sweep 0-130°, the wrist sweep -70..70° and the shoulder sweep "
        "0-90°: the root-mean-square difference, the largest difference and the angle where it "
        "occurs, both moment arms at the reference posture (the swept joint at 0°), and the "
        "angles where the model's moment arm has the other sign than the reference's (counted "
        f"where the reference's is at least {1e3 * NEGLIGIBLE_M:g} mm). \"does not cross\": "
        "the muscle does not span the swept joint, in the model nor in the reference; it has no "
        "moment arm there to compare. Points the reference itself gets wrong are left out "
        "(`limbsim.models.paper_arm.reference`: elbow 140°, ECRL at wrist -70..-30°, EDCM at wrist 0, "
        "and every point next to a step over which the reference's moment arm is not the slope "
        f"of its own length within {1e3 * CONSISTENCY_LIMIT_M:g} mm; the table \"Where the "
        "reference disagrees with itself\" lists those steps).", ""]
    for variant, checks in checks_by_variant.items():
        if variant.startswith("anatomical"):
            lines += [f"## Targets: {variant}", "",
                      format_targets(target_checks(checks, shoulder="girdle" in variant)), ""]
    steps = step_checks(checks_by_variant[GIRDLE_KEY])
    lines += ["## Where the reference disagrees with itself", "",
              "The steps of the reference sweeps over which its mean moment arm from its own "
              "muscle-tendon lengths, -(L2 - L1) / (q2 - q1), and the mean of the two moment arms "
              f"it reports differ by more than {1e3 * CONSISTENCY_LIMIT_M:g} mm (the points next "
              "to them are left out above), with the model's mean moment arm over each step from "
              "its own lengths (the anatomical model with the moving shoulder girdle, whose elbow "
              "and wrist are the fixed frame's).", "",
              format_steps(steps), "",
              "## Where the sign depends on the wrapping algorithm", "",
              "The source computes its paths over wrap objects with hybrid, one of OpenSim's "
              "three wrapping algorithms. Recomputed with OpenSim under each of the three "
              "(`scripts/opensim_reference.py --wrap-methods`, shipped as "
              "`limbsim/models/paper_arm/data/wrap_methods.csv`), the strings around the Elbow_PT_ECRL "
              "ellipsoid give these mean moment arms from their lengths over the left-out steps "
              "above. Where the algorithms give both signs (each at least "
              f"{1e3 * NEGLIGIBLE_M:g} mm in size), the model is also checked against their "
              "spread; the sign under the source's own algorithm stays a target.", "",
              format_wrap_methods(steps), "",
              "## Moment arms", "", format_validation(checks_by_variant), ""]
    return "\n".join(lines)


GIRDLE_KEY = "anatomical, moving shoulder girdle"


def validate_all() -> dict[str, list[MomentArmCheck]]:
    """Checks of the anatomical model (fixed frame, the default), the anatomical model with the
    moving shoulder girdle (``load_model(shoulder_girdle=True)``) and the paper routing, keyed
    by a label."""
    return {"anatomical": validate_moment_arms(load_model(Variant.ANATOMICAL)),
            GIRDLE_KEY: validate_moment_arms(load_model(Variant.ANATOMICAL, shoulder_girdle=True)),
            "paper": validate_moment_arms(load_model(Variant.PAPER))}


if __name__ == "__main__":
    print(validation_report(validate_all()), end="")
