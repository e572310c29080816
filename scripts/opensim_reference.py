"""Recompute the reference moment-arm table from the MoBL-ARMS OpenSim model, and probe it.

The reference data set's ``moment_arms_mobl_supinated.csv`` (``../shared/reference``; MoBL-ARMS,
Holzbaur, Murray and Delp 2005, Ann Biomed Eng 33:829-840; dynamic version Saul et al. 2015,
Comput Methods Biomech Biomed Engin 18:1445-1458) holds, for the 23 muscle strings, the
muscle-tendon length and the moment arms about ``shoulder_elv``, ``elbow_flexion`` and ``flexion``
(wrist) over three sweeps of the supinated arm. This script recomputes those numbers from the
source file itself, ``MOBL_ARMS.osim`` (SHA-256 acb0dd54...bd2e; fetched as the data set's
NOTES.md says, from kyuhyuckro/armsimulation commit 90d1326f; not in this repository, whose
licence terms are unclear), with OpenSim, and:

- ``--check CSV``: compares every row of that table with the recomputed one and prints the largest
  absolute difference of the length and of each moment-arm column [m]; the exit status is 1 if
  any exceeds ``CHECK_TOLERANCE`` (1e-6 m; the table prints 6 decimals).
- ``--fine OUT.csv [--step-deg 0.5]``: writes the elbow sweep 0..140 deg and the wrist sweep
  -70..70 deg (the other joints as in the table's sweeps) at ``--step-deg`` steps: per muscle and
  angle the length ``mtu_length_m``, the moment arm OpenSim reports about the swept coordinate
  (``GeometryPath.computeMomentArm``, ``ma_reported_m``) and the mean moment arm over the step to
  the next angle from the lengths, ``-(L(q + h) - L(q)) / h`` (``ma_mean_next_m``; h in rad; empty
  at the last angle).
- ``--consistency OUT.csv [--fd-step-deg 0.05 --grid-deg 0.1]``: on a grid over all three sweeps,
  the reported moment arm beside the length slope by central differences
  ``-(L(q + h) - L(q - h)) / 2h``, and prints, per muscle and sweep, the angle ranges where the
  two differ by more than 1 mm and by more than 3 mm and the largest difference.
- ``--wrap-methods OUT.csv``: every string that wraps the ``Elbow_PT_ECRL`` ellipsoid (PT, ECRL,
  FCU, FCR, FDSL, FDSR) over the table's elbow sweep (0..130 deg, its 10 deg steps, the table's
  clamping) with that wrap's method set in turn to each of OpenSim's three, ``hybrid`` (the
  file's own: these rows are the table's), ``midpoint`` and ``axial``: length and reported elbow
  moment arm. limbsim ships it as ``limbsim/models/paper_arm/data/wrap_methods.csv``: where the methods
  give both signs, the sign depends on the wrapping algorithm (:mod:`limbsim.models.paper_arm.reference`).
- ``--wrap-study``: the ECRL elbow sweep's ``Elbow_PT_ECRL`` wrap (active or not, tangent points
  in the humerus frame) at 0..12 deg, and ECRL's reported moment arm and length slope at a few
  elbow angles with that wrap's method set to hybrid (the file's), midpoint and axial.

Conventions: moment arm = OpenSim's ``computeMomentArm`` = -dL/dq [m], positive = the muscle acts
to increase the coordinate. The pose is the table's: elv_angle 90, shoulder_elv (sweep value or
0), shoulder_rot 0, elbow_flexion as given, pro_sup -90 (supinated), deviation 0, flexion (sweep
value or 0) deg; the shoulder-girdle and midcarpal coordinates follow from the model's coupler
constraints through ``Model.assemble``.

Clamping and assembly: the model clamps its coordinates to their ranges (elbow_flexion 0..130,
pro_sup -90..90, flexion -70..70, shoulder_elv 0..180 deg), and ``Model.assemble`` then puts a
coordinate given at its range limit about 5e-4 deg inside it. The table was computed that way: its elbow rows at 140
deg are the model at 130 deg. ``--check`` therefore keeps the model's clamping; ``--fine``,
``--consistency`` and ``--wrap-study`` switch it off (``--clamp`` keeps it), so that every angle
is the one named, beyond the model's range where the sweep leaves it (elbow above 130 deg), and
finite differences at a range limit see both sides; they also assemble to 1e-12 rather than the
file's 1e-9 (``PROBE_ASSEMBLY_ACCURACY``). A central difference at a range limit then sees the
path outside the range: BRA's conditional points (elbow 0..46.59 deg) are off at elbow -0.05 deg,
and FPL-P5's spline in wrist flexion ends at +-70 deg.

Needs ``opensim`` (not a dependency of limbsim): ``pip install opensim`` (4.6 was used) into a
separate environment, then ``python scripts/opensim_reference.py --osim MOBL_ARMS.osim --check
../shared/reference/moment_arms_mobl_supinated.csv``.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

OSIM_SHA256 = "acb0dd54bbd2a0d8f4dc8acab9d5179e6fea21b70c834020b527116fa192bd2e"
CHECK_TOLERANCE = 1e-6  # m; the reference table prints lengths and moment arms to 6 decimals
THRESHOLDS = (1e-3, 3e-3)  # m; the consistency map's two levels of disagreement
MA_COLUMNS = {"ma_shoulder_m": "shoulder_elv", "ma_elbow_m": "elbow_flexion",
              "ma_wrist_m": "flexion"}
SWEEP_COLUMN = {"elbow_flexion": "elbow_deg", "flexion": "wrist_deg",
                "shoulder_elv": "shoulder_deg"}
# The table's sweeps: (swept coordinate, first, last angle [deg], the other joints [deg]).
SWEEPS = {"elbow_flexion": (0.0, 140.0, {"wrist_deg": 0.0, "shoulder_deg": 0.0}),
          "flexion": (-70.0, 70.0, {"elbow_deg": 90.0, "shoulder_deg": 0.0}),
          "shoulder_elv": (0.0, 90.0, {"elbow_deg": 90.0, "wrist_deg": 0.0})}
FIXED_DEG = {"elv_angle": 90.0, "shoulder_rot": 0.0, "pro_sup": -90.0, "deviation": 0.0}
ECRL_WRAP = "Elbow_PT_ECRL"
WRAP_METHODS = ("hybrid", "midpoint", "axial")  # OpenSim's PathWrap methods; the file uses hybrid
ELBOW_GRID_DEG = tuple(float(a) for a in range(0, 131, 10))  # the table's elbow sweep, to 130
# Model.assemble's accuracy for the probes (the file's is 1e-9). At 1e-9 the solved coupled
# coordinates move by ~1e-7 m of length between poses, 0.1 mm in a slope over 0.1 deg; at 1e-12
# the muscles that do not cross the shoulder have a length slope of 0 over the shoulder sweep.
PROBE_ASSEMBLY_ACCURACY = 1e-12
# The reference table's 23 muscle strings, in its order (OpenSim muscle names).
MUSCLES = ("BIClong", "BICshort", "BRA", "BRD", "TRIlong", "TRIlat", "TRImed", "ANC", "PT", "ECRL",
           "ECRB", "EDCL", "EDCR", "EDCM", "EDCI", "ECU", "FCU", "FCR", "FPL", "FDSL", "FDSR",
           "FDSM", "FDSI")


@dataclass(frozen=True)
class Posture:
    """The three swept joints [deg]; the rest is ``FIXED_DEG``."""

    elbow_deg: float
    wrist_deg: float
    shoulder_deg: float

    def with_angle(self, coordinate: str, angle_deg: float) -> Posture:
        values = {"elbow_deg": self.elbow_deg, "wrist_deg": self.wrist_deg,
                  "shoulder_deg": self.shoulder_deg}
        values[SWEEP_COLUMN[coordinate]] = angle_deg
        return Posture(**values)


class Arm:
    """The OpenSim model and one working state; poses it and measures muscle paths."""

    def __init__(self, osim: Path, clamp: bool = True) -> None:
        import opensim

        digest = hashlib.sha256(osim.read_bytes()).hexdigest()
        if digest != OSIM_SHA256:
            raise SystemExit(f"error: {osim} has SHA-256 {digest}, not the reference's "
                             f"{OSIM_SHA256}; fetch the file NOTES.md names.")
        opensim.Logger.setLevelString("error")
        self.opensim = opensim
        self.clamp = clamp
        self.model = opensim.Model(str(osim))
        self.coordinates = self.model.getCoordinateSet()
        if not clamp:  # the property, before initSystem: the state's flag does not reach assemble
            for i in range(self.coordinates.getSize()):
                self.coordinates.get(i).set_clamped(False)
            self.model.set_assembly_accuracy(PROBE_ASSEMBLY_ACCURACY)
        self.initialise()
        muscles = self.model.getMuscles()
        self.paths = {muscles.get(i).getName(): muscles.get(i).getGeometryPath()
                      for i in range(muscles.getSize())}

    def initialise(self) -> None:
        """A new working state (after a property of the model changed)."""
        self.state = self.model.initSystem()

    def pose(self, posture: Posture) -> None:
        """Set the table's pose, solve the coupled coordinates, realise positions."""
        values = dict(FIXED_DEG, elbow_flexion=posture.elbow_deg, flexion=posture.wrist_deg,
                      shoulder_elv=posture.shoulder_deg)
        for name, deg in values.items():
            self.coordinates.get(name).setValue(self.state, math.radians(deg), False)
        self.model.assemble(self.state)
        self.model.realizePosition(self.state)

    def path(self, muscle: str):
        if muscle not in self.paths:
            raise SystemExit(f"error: unknown muscle {muscle!r}; the model has "
                             f"{', '.join(self.paths)}.")
        return self.paths[muscle]

    def length(self, muscle: str) -> float:
        """Muscle-tendon length [m] in the current pose."""
        return self.path(muscle).getLength(self.state)

    def moment_arm(self, muscle: str, coordinate: str) -> float:
        """OpenSim's moment arm -dL/dq [m] about ``coordinate`` in the current pose."""
        return self.path(muscle).computeMomentArm(self.state, self.coordinates.get(coordinate))

    def lengths_at(self, posture: Posture, muscles: Sequence[str]) -> np.ndarray:
        self.pose(posture)
        return np.array([self.length(m) for m in muscles])


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def recompute(arm: Arm, rows: Iterable[dict[str, str]]) -> list[dict[str, float]]:
    """Every row of the reference table (its sweep, angles and muscle) recomputed: length and
    the three moment arms [m]."""
    out = []
    last = None
    for r in rows:
        posture = Posture(float(r["elbow_deg"]), float(r["wrist_deg"]), float(r["shoulder_deg"]))
        if posture != last:
            arm.pose(posture)
            last = posture
        values = {"mtu_length_m": arm.length(r["muscle"])}
        for column, coordinate in MA_COLUMNS.items():
            values[column] = arm.moment_arm(r["muscle"], coordinate)
        out.append(values)
    return out


def check(arm: Arm, table: Path) -> int:
    """Print the largest |recomputed - table| per column; 1 if any exceeds CHECK_TOLERANCE."""
    rows = _read(table)
    ours = recompute(arm, rows)
    worst = 0.0
    print(f"{len(rows)} rows of {table} recomputed")
    for column in ("mtu_length_m", *MA_COLUMNS):
        diffs = [abs(o[column] - float(r[column])) for o, r in zip(ours, rows, strict=True)]
        k = int(np.argmax(diffs))
        worst = max(worst, diffs[k])
        r = rows[k]
        print(f"  {column:13s} max |diff| {diffs[k]:.3g} m  ({r['sweep']} {r['angle_deg']} deg, "
              f"{r['muscle']}: table {r[column]}, recomputed {ours[k][column]:.9f})")
    status = 0 if worst <= CHECK_TOLERANCE else 1
    print(("agrees" if status == 0 else "DISAGREES") + f" within {CHECK_TOLERANCE:g} m")
    return status


def _angles(first: float, last: float, step: float) -> np.ndarray:
    n = int(round((last - first) / step))
    return first + step * np.arange(n + 1)


def fine(arm: Arm, out: Path, step_deg: float, muscles: Sequence[str]) -> None:
    """The elbow and wrist sweeps at ``step_deg``: length, reported moment arm about the swept
    coordinate, and the mean moment arm over the step to the next angle."""
    h = math.radians(step_deg)
    rows = []
    for coordinate in ("elbow_flexion", "flexion"):
        first, last, others = SWEEPS[coordinate]
        base = Posture(**{"elbow_deg": 0.0, "wrist_deg": 0.0, "shoulder_deg": 0.0, **others})
        angles = _angles(first, last, step_deg)
        lengths, arms = [], []
        for a in angles:
            arm.pose(base.with_angle(coordinate, float(a)))
            lengths.append([arm.length(m) for m in muscles])
            arms.append([arm.moment_arm(m, coordinate) for m in muscles])
        lengths_a = np.array(lengths)
        mean = -(lengths_a[1:] - lengths_a[:-1]) / h
        for i, a in enumerate(angles):
            p = base.with_angle(coordinate, float(a))
            for j, m in enumerate(muscles):
                rows.append([coordinate, f"{a:g}", f"{p.elbow_deg:g}", f"{p.wrist_deg:g}",
                             f"{p.shoulder_deg:g}", m, f"{lengths_a[i, j]:.9f}",
                             f"{arms[i][j]:.9f}",
                             f"{mean[i, j]:.9f}" if i < len(angles) - 1 else ""])
    with out.open("w", newline="") as f:
        f.write(f"# {out.name}: written by scripts/opensim_reference.py from MOBL_ARMS.osim "
                f"(SHA-256 {OSIM_SHA256}) with OpenSim {arm.opensim.__version__}; supinated arm, "
                f"coordinates {'clamped' if arm.clamp else 'not clamped'}; moment arms -dL/dq "
                f"[m]; ma_mean_next_m = -(L(q+h)-L(q))/h, h = {step_deg:g} deg\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["sweep", "angle_deg", "elbow_deg", "wrist_deg", "shoulder_deg", "muscle",
                    "mtu_length_m", "ma_reported_m", "ma_mean_next_m"])
        w.writerows(rows)
    print(f"wrote {out} ({len(rows)} rows, {out.stat().st_size / 1e6:.2f} MB)")


def _ranges(angles: np.ndarray, bad: np.ndarray) -> str:
    """Contiguous runs of ``bad`` grid angles, as 'a..b' [deg]."""
    runs, start = [], None
    for i, flag in enumerate(bad):
        if flag and start is None:
            start = i
        if start is not None and (not flag or i == len(bad) - 1):
            end = i if flag else i - 1
            runs.append(f"{angles[start]:g}..{angles[end]:g}")
            start = None
    return " ".join(runs) if runs else "-"


def consistency(arm: Arm, out: Path, grid_deg: float, fd_step_deg: float,
                muscles: Sequence[str]) -> None:
    """Reported moment arm against the central-difference length slope on a grid over every
    sweep; writes the grid and prints the map."""
    h = math.radians(fd_step_deg)
    rows, summary = [], []
    for coordinate, (first, last, others) in SWEEPS.items():
        base = Posture(**{"elbow_deg": 0.0, "wrist_deg": 0.0, "shoulder_deg": 0.0, **others})
        angles = _angles(first, last, grid_deg)
        reported, slope = [], []
        for a in angles:
            lo = arm.lengths_at(base.with_angle(coordinate, float(a) - fd_step_deg), muscles)
            hi = arm.lengths_at(base.with_angle(coordinate, float(a) + fd_step_deg), muscles)
            arm.pose(base.with_angle(coordinate, float(a)))
            reported.append([arm.moment_arm(m, coordinate) for m in muscles])
            slope.append(-(hi - lo) / (2 * h))
        reported_a, slope_a = np.array(reported), np.array(slope)
        for i, a in enumerate(angles):
            for j, m in enumerate(muscles):
                rows.append([coordinate, f"{a:g}", m, f"{reported_a[i, j]:.9f}",
                             f"{slope_a[i, j]:.9f}"])
        diff = reported_a - slope_a
        for j, m in enumerate(muscles):
            k = int(np.argmax(np.abs(diff[:, j])))
            summary.append((coordinate, m, _ranges(angles, np.abs(diff[:, j]) > THRESHOLDS[0]),
                            _ranges(angles, np.abs(diff[:, j]) > THRESHOLDS[1]),
                            diff[k, j], angles[k], reported_a[k, j], slope_a[k, j],
                            -slope_a[k, j] * 2 * h))
    with out.open("w", newline="") as f:
        f.write(f"# {out.name}: written by scripts/opensim_reference.py; reported moment arm "
                f"(computeMomentArm) and -(L(q+h)-L(q-h))/2h, h = {fd_step_deg:g} deg [m]\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["sweep", "angle_deg", "muscle", "ma_reported_m", "ma_slope_m"])
        w.writerows(rows)
    print(f"wrote {out} ({len(rows)} rows)")
    print("sweep         muscle    |diff|>1mm [deg]               |diff|>3mm [deg]        "
          "max diff [mm] at [deg] (reported, slope [mm]; L(q+h)-L(q-h) there [mm])")
    for coordinate, m, r1, r3, d, a, rep, sl, dl in summary:
        print(f"{coordinate:13s} {m:8s}  {r1:30s} {r3:22s} {d * 1e3:+8.3f} at {a:g} "
              f"({rep * 1e3:.3f}, {sl * 1e3:.3f}; {dl * 1e3:+.4f})")


def _path_wraps(arm: Arm, muscle: str, wrap_object: str) -> list:
    """The PathWraps of ``muscle``'s path around ``wrap_object``."""
    wraps = arm.path(muscle).getWrapSet()
    return [wraps.get(i) for i in range(wraps.getSize())
            if wraps.get(i).getWrapObjectName() == wrap_object]


def wrap_study(arm: Arm, fd_step_deg: float) -> None:
    """ECRL over the elbow sweep: the Elbow_PT_ECRL wrap's state, then its three methods (it
    leaves the wrap on the last method: :func:`main` runs it last)."""
    base = Posture(0.0, 0.0, 0.0)
    path = arm.path("ECRL")
    wrap = _path_wraps(arm, "ECRL", ECRL_WRAP)[0]
    print(f"ECRL {ECRL_WRAP}: method {wrap.getMethodName()}, quadrant "
          f"{wrap.getWrapObject().get_quadrant()}")
    print("elbow_deg  wrap_active  tangent points in the humerus frame [m]  length [m]  "
          "reported MA [mm]")
    for a in _angles(0.0, 12.0, 0.5):
        arm.pose(base.with_angle("elbow_flexion", float(a)))
        current = path.getCurrentPath(arm.state)
        tangents = []
        for i in range(current.getSize()):
            point = current.get(i)
            if point.getName().startswith("pwpt") and point.getParentFrame().getName() == "humerus":
                loc = point.getLocation(arm.state)
                tangents.append(f"{point.getName()}=({loc.get(0):.6f},{loc.get(1):.6f},"
                                f"{loc.get(2):.6f})")
        print(f"{a:5.1f}  {bool(tangents)!s:5s}  {' '.join(tangents) or '-':90s} "
              f"{arm.length('ECRL'):.7f} {arm.moment_arm('ECRL', 'elbow_flexion') * 1e3:8.4f}")
    h = math.radians(fd_step_deg)
    for method in WRAP_METHODS:
        wrap.set_method(method)  # the PathWrap's `method` property; initSystem applies it
        arm.initialise()
        print(f"method {wrap.getMethodName()}: elbow_deg, length [m], reported MA [mm], "
              f"slope [mm] (h = {fd_step_deg:g} deg)")
        for a in (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0):
            lo = arm.lengths_at(base.with_angle("elbow_flexion", a - fd_step_deg), ["ECRL"])[0]
            hi = arm.lengths_at(base.with_angle("elbow_flexion", a + fd_step_deg), ["ECRL"])[0]
            arm.pose(base.with_angle("elbow_flexion", a))
            print(f"  {a:5.1f} {arm.length('ECRL'):.7f} "
                  f"{arm.moment_arm('ECRL', 'elbow_flexion') * 1e3:8.3f} "
                  f"{-(hi - lo) / (2 * h) * 1e3:8.3f}")


def wrap_methods(arm: Arm, out: Path) -> None:
    """The elbow sweep of every string around ``Elbow_PT_ECRL`` under each wrap method."""
    muscles = [m for m in MUSCLES if _path_wraps(arm, m, ECRL_WRAP)]
    rows = []
    for method in WRAP_METHODS:
        for muscle in muscles:
            for wrap in _path_wraps(arm, muscle, ECRL_WRAP):
                wrap.set_method(method)
        arm.initialise()
        for muscle in muscles:
            for angle in ELBOW_GRID_DEG:
                arm.pose(Posture(angle, 0.0, 0.0))
                rows.append([muscle, method, f"{angle:g}", f"{arm.length(muscle):.7f}",
                             f"{arm.moment_arm(muscle, 'elbow_flexion'):.7f}"])
    with out.open("w", newline="") as f:
        f.write("# wrap_methods.csv: written by scripts/opensim_reference.py --wrap-methods from "
                "MoBL-ARMS (Holzbaur et al. 2005 Ann Biomed Eng 33:829; Saul et al. 2015 Comput "
                "Methods Biomech Biomed Engin 18:1445) with OpenSim "
                f"{arm.opensim.__version__}: the {ECRL_WRAP} wrap under each of OpenSim's wrap "
                "methods (hybrid is the file's own)\n")
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(["muscle", "method", "elbow_deg", "mtu_length_m", "ma_elbow_m"])
        writer.writerows(rows)
    print(f"wrote {out}: {len(rows)} rows ({', '.join(muscles)} x {', '.join(WRAP_METHODS)})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--osim", type=Path, required=True, help="MOBL_ARMS.osim")
    parser.add_argument("--check", type=Path, help="moment_arms_mobl_supinated.csv to compare")
    parser.add_argument("--fine", type=Path, help="write the fine elbow and wrist sweeps here")
    parser.add_argument("--step-deg", type=float, default=0.5, help="--fine's step [deg]")
    parser.add_argument("--consistency", type=Path, help="write the consistency grid here")
    parser.add_argument("--grid-deg", type=float, default=0.1, help="--consistency's grid [deg]")
    parser.add_argument("--fd-step-deg", type=float, default=0.05,
                        help="central-difference half step [deg]")
    parser.add_argument("--wrap-methods", type=Path,
                        help="write the Elbow_PT_ECRL strings' elbow sweep per wrap method here")
    parser.add_argument("--wrap-study", action="store_true", help="ECRL's elbow wrap")
    parser.add_argument("--clamp", action="store_true",
                        help="keep the model's coordinate clamping for --fine, --consistency, "
                             "--wrap-study")
    args = parser.parse_args(argv)
    if not args.osim.is_file():
        parser.error(f"no file {args.osim}; fetch MOBL_ARMS.osim as the reference's NOTES.md says")
    status = 0
    if args.check:
        status = check(Arm(args.osim, clamp=True), args.check)
    if args.wrap_methods:
        wrap_methods(Arm(args.osim, clamp=True), args.wrap_methods)
    if args.fine or args.consistency or args.wrap_study:
        arm = Arm(args.osim, clamp=args.clamp)
        muscles = list(MUSCLES)
        if args.fine:
            fine(arm, args.fine, args.step_deg, muscles)
        if args.consistency:
            consistency(arm, args.consistency, args.grid_deg, args.fd_step_deg, muscles)
        if args.wrap_study:
            wrap_study(arm, args.fd_step_deg)
    return status


if __name__ == "__main__":
    sys.exit(main())
