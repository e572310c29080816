"""Write limbsim's own data tables from the MoBL-ARMS reference numbers.

The reference data set (numbers read from the MoBL-ARMS upper-limb model, Holzbaur, Murray and
Delp 2005, Ann Biomed Eng 33:829-840; dynamic version Saul et al. 2015, Comput Methods Biomech
Biomed Engin 18:1445-1458) is laid out for reading, with many columns limbsim does not use. This
script keeps the numbers limbsim builds its model from and validates it against, in the segment
frames of limbsim's MJCF, and writes them to ``limbsim/models/paper_arm/data/``:

- ``muscles.csv``: one row per muscle string: Fmax, optimal fibre length, tendon slack length,
  pennation, joints crossed, and the muscle-tendon length in the neutral reference pose (all
  joints at 0, forearm neutral) and the elbow moment arm at elbow 90 deg, forearm neutral.
- ``attachments.csv``: every via point of every string with the arm hanging, forearm
  ``supinated`` (palm forward, the paper's initial posture) and ``neutral`` (palm to the body),
  in the frame of the segment it is fixed to, with the source body it belongs to (the hand
  segment holds points of the proximal carpal row and of the hand).
- ``carpal_points.csv``: where each wrist-crossing string passes the proximal carpal row in the
  initial posture (the first wrap tangent point on the proximal row in the reference path).
- ``path_tangents.csv``: every wrap tangent point of the reference's wrapped path in both poses
  (where the string touches a wrap object), with its source body.
- ``wrap_surfaces.csv``: the reference model's elbow wrapping surfaces (centre, axis, radii).
- ``wrap_objects.csv``: every wrap object of every string in both poses: centre, local x and z
  axes in limbsim's segment frames (from a rigid fit of each source body's points, exact to
  1e-5 m), dimensions, quadrant and the path points it applies to.
- ``moving_points.csv``: the source's samples of its moving path points on the hand that wrist
  flexion drives (FPL-P5), in the hand segment frame, per pose.
- ``segments.csv``: joint centres (radiocarpal and midcarpal), hand end point, masses and
  centres of mass, per pose.
- ``reference_moment_arms.csv``: the reference model's moment arms and lengths over the elbow,
  wrist and shoulder sweeps (supinated forearm).

- ``joint_axes.csv`` (only with ``--osim``): the flexion axes of the elbow (humerus -> ulna)
  and of the radiocarpal and midcarpal joints, in both poses.
- ``shoulder_girdle.csv`` (only with ``--osim``): the reference model's shoulder-girdle chain
  (sternoclavicular, unrotscap, acromioclavicular and unrothum joints), each rotation's axis and
  the joint's location in limbsim's frame (X ventral, Y medial, Z cranial; metres from the GH
  centre in the reference pose), and its coupling to shoulder elevation (the model's
  CoordinateCouplerConstraints are straight lines through 0, so one slope in rad/rad). Read
  from the source file itself, ``MOBL_ARMS.osim`` (SHA-256 acb0dd54...bd2e, NOTES.md), which the
  reference data set describes but does not tabulate.

Usage: ``python scripts/import_reference.py [REFERENCE_DIR] [--osim MOBL_ARMS.osim]`` (default
``../shared/reference`` beside the checkout). The written tables are committed; this script is
only needed to redo them.
"""

from __future__ import annotations

import csv
import math
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "limbsim" / "paper_arm" / "data"
CITATION = (
    "MoBL-ARMS (Holzbaur et al. 2005 Ann Biomed Eng 33:829; Saul et al. 2015 "
    "Comput Methods Biomech Biomed Engin 18:1445)"
)
POSE = "supinated"  # the paper's initial posture: hanging, palm forward
POSES = ("supinated", "neutral")
ELBOW_WRAPS = ("Elbow_BIC_BRD", "TRI", "ANC", "Elbow_PT_ECRL")


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _write(name: str, header: list[str], rows: list[list[object]], source: str = "") -> None:
    """data/<name>: a comment line naming the source (and ``source``, its details), then the
    header and the rows."""
    path = OUT / name
    with path.open("w", newline="") as f:
        f.write(f"# {name}: written by scripts/import_reference.py from {CITATION}{source}\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
    print(f"wrote {path.relative_to(ROOT)} ({len(rows)} rows)")


def _rotation_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """OpenSim's body-fixed X-Y-Z rotation of a wrap object, as a matrix (columns: local axes)."""
    cx, sx, cy, sy, cz, sz = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    return (np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
            @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
            @ np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]))


def _body_fits(paths: dict, wraps: list[dict[str, str]], pose: list[dict[str, str]]
               ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Source body -> (rotation, shift) taking its frame's coordinates to limbsim's segment
    frame in one pose: a least-squares rigid fit (Kabsch) of its fixed path points and wrap
    centres, which the reference lists in both frames. Residuals are below 1e-5 m (the
    reference's printed digits): each source body is rigid in its segment frame."""
    pairs: dict[str, list[tuple[list[float], list[float]]]] = {}
    for r in pose:
        if r["kind"] == "path_point":
            src = paths[(r["name"], r["index"])]
            if src["type"] == "MovingPathPoint":
                continue  # paths.csv gives it at pro_sup = 0, not in this pose
            pairs.setdefault(src["body"], []).append(
                ([float(src[k]) for k in "xyz"], [float(r[k]) for k in "XYZ"]))
        elif r["kind"] == "wrap_centre":
            w = next(w for w in wraps if w["wrap_object"] == r["name"])
            pairs.setdefault(w["body"], []).append(
                ([float(w[k]) for k in ("tx", "ty", "tz")], [float(r[k]) for k in "XYZ"]))
    fits = {}
    for body, pp in pairs.items():
        a = np.array([p for p, _ in pp])
        b = np.array([q for _, q in pp])
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        u, _s, vt = np.linalg.svd((a - ca).T @ (b - cb))
        d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
        rot = vt.T @ d @ u.T
        shift = cb - rot @ ca
        residual = float(np.abs(a @ rot.T + shift - b).max())
        if residual > 2e-5:
            raise SystemExit(f"error: the rigid fit of body {body!r} leaves {residual:.2g} m.")
        fits[body] = (rot, shift)
    return fits


GIRDLE_JOINTS = ("sternoclavicular", "unrotscap", "acromioclavicular", "unrothum")
OSIM_SHA256 = "acb0dd54bbd2a0d8f4dc8acab9d5179e6fea21b70c834020b527116fa192bd2e"


def _write_girdle(osim: Path) -> None:
    """shoulder_girdle.csv from the source model's joints and coupler constraints."""
    import hashlib
    import xml.etree.ElementTree as ET

    digest = hashlib.sha256(osim.read_bytes()).hexdigest()
    if digest != OSIM_SHA256:
        raise SystemExit(f"error: {osim} has SHA-256 {digest}, not the reference's {OSIM_SHA256}.")
    root = ET.parse(osim).getroot()
    slopes = {}
    for c in root.iter("CoordinateCouplerConstraint"):
        f = c.find("coupled_coordinates_function")[0]
        x = [float(v) for v in f.find("x").text.split()]
        y = [float(v) for v in f.find("y").text.split()]
        if len(x) == 2 and x[0] == 0.0 and y[0] == 0.0:  # a straight line through 0
            slopes[c.find("dependent_coordinate_name").text] = (
                c.find("independent_coordinate_names").text.strip(), y[1] / x[1])
    to_out = lambda v: [v[0], -v[2], v[1]]  # noqa: E731  ground (x fwd, y up, z right) -> X, Y, Z
    rows = []
    for joint in root.iter("CustomJoint"):
        name = joint.get("name")
        if name not in GIRDLE_JOINTS:
            continue
        parent = joint.find("socket_parent_frame").text
        frame = next(f for f in joint.find("frames") if f.get("name") == parent)
        if any(float(v) for v in frame.find("orientation").text.split()):
            raise SystemExit(f"error: joint {name} has a rotated parent frame; not supported.")
        location = to_out([float(v) for v in frame.find("translation").text.split()])
        for axis in joint.find("SpatialTransform"):
            coordinate = axis.find("coordinates").text
            if not axis.get("name").startswith("rotation") or not coordinate:
                continue
            driver, slope = slopes[coordinate]
            direction = to_out([float(v) for v in axis.find("axis").text.split()])
            rows.append([name, coordinate, *[f"{v:.6g}" for v in location],
                         *[f"{v:.8g}" for v in direction], driver, f"{slope:.8g}"])
    _write("shoulder_girdle.csv",
           ["joint", "coordinate", "x_m", "y_m", "z_m", "axis_x", "axis_y", "axis_z", "driver",
            "slope_rad_per_rad"], rows,
           f", file MOBL_ARMS.osim (SHA-256 {OSIM_SHA256}); location: the joint's parent frame "
           f"origin in its parent body (all frames parallel to the thorax's at shoulder "
           f"elevation 0), rotations in order about body-fixed axes")


def _write_joint_axes(osim: Path, paths: dict, wraps: list[dict[str, str]],
                      all_poses: list[dict[str, str]]) -> None:
    """joint_axes.csv: the flexion axes of the elbow (humerus -> ulna), of the radiocarpal joint
    (radius -> proximal_row) and of the midcarpal joint (wrist_hand: proximal_row -> hand) in
    limbsim's frame, per pose: each axis of the source file turned from its parent body's frame
    by the rigid fit of that body (the humerus's is the same in both forearm poses)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(osim).getroot()
    joints = {j.get("name"): j for j in root.iter("CustomJoint")}
    wanted = (("elbow", "elbow_flexion", "humerus"), ("radiocarpal", "flexion", "radius"),
              ("wrist_hand", "wrist_hand_r3", "proximal_row"))
    rows = []
    for pose_name in POSES:
        fits = _body_fits(paths, wraps, [r for r in all_poses if r["pose"] == pose_name])
        for joint, coordinate, body in wanted:
            j = joints[joint]
            frame = next(f for f in j.find("frames")
                         if f.get("name") == j.find("socket_parent_frame").text)
            if any(float(v) for v in frame.find("orientation").text.split()):
                raise SystemExit(f"error: joint {joint} has a rotated parent frame.")
            axis = next(np.array([float(v) for v in ta.find("axis").text.split()])
                        for ta in j.find("SpatialTransform")
                        if (ta.find("coordinates").text or "") == coordinate)
            direction = fits[body][0] @ (axis / np.linalg.norm(axis))
            rows.append([pose_name, joint, coordinate, *[f"{v:.6f}" for v in direction]])
    _write("joint_axes.csv", ["pose", "joint", "coordinate", "axis_x", "axis_y", "axis_z"], rows,
           f", file MOBL_ARMS.osim (SHA-256 {OSIM_SHA256}); each joint's flexion axis, "
           f"positive = elbow flexion or palmar flexion, in limbsim's segment frames (X ventral, "
           f"Y medial, Z cranial)")


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    osim = None
    if "--osim" in args:
        k = args.index("--osim")
        osim = Path(args[k + 1])
        del args[k:k + 2]
    ref = Path(args[0]) if args else ROOT.parent / "shared" / "reference"
    if not (ref / "reference_pose.csv").is_file():
        print(f"error: no reference_pose.csv in {ref}; pass the reference folder.", file=sys.stderr)
        return 1

    muscles = _read(ref / "muscles.csv")
    _write(
        "muscles.csv",
        ["name", "full_name", "fmax_N", "optimal_fibre_length_m", "tendon_slack_length_m",
         "pennation_rad", "joints_crossed", "mtu_length_neutral_m", "ma_elbow_90_neutral_m"],
        [[m["name"], m["full_name"], m["Fmax_N"], m["lopt_m"], m["lslack_m"],
          m["pennation_rad"], m["joints_crossed"].replace("+", ";"), m["MTU_length_ref_m"],
          m["MA_elbow_90_m"]]
         for m in muscles],
    )

    paths = {(p["name"], p["index"]): p for p in _read(ref / "paths.csv")}
    all_poses = _read(ref / "reference_pose.csv")
    pose = [r for r in all_poses if r["pose"] == POSE]
    rows = []
    for pose_name in POSES:
        for r in all_poses:
            if r["pose"] != pose_name or r["kind"] != "path_point":
                continue
            src = paths[(r["name"], r["index"])]
            condition = src["condition"] if src["type"] == "ConditionalPathPoint" else ""
            rows.append([pose_name, r["name"], r["index"], src["point_name"], src["type"],
                         condition, src["body"], r["segment"], r["X"], r["Y"], r["Z"]])
    _write("attachments.csv",
           ["pose", "muscle", "index", "source_point", "source_type", "condition",
            "source_body", "segment", "x_m", "y_m", "z_m"], rows)

    rows = []
    for pose_name in POSES:
        for r in all_poses:
            if (r["pose"] == pose_name and r["kind"] == "current_path"
                    and r["note"].startswith("pwpt")):
                rows.append([pose_name, r["name"], r["index"], r["note"], r["source_body"],
                             r["segment"], r["X"], r["Y"], r["Z"]])
    _write("path_tangents.csv",
           ["pose", "muscle", "path_index", "point", "source_body", "segment",
            "x_m", "y_m", "z_m"], rows)

    wraps = _read(ref / "wraps.csv")
    rows = []
    for pose_name in POSES:
        fits = _body_fits(paths, wraps, [r for r in all_poses if r["pose"] == pose_name])
        segment_of = {r["name"]: r["segment"] for r in all_poses
                      if r["pose"] == pose_name and r["kind"] == "wrap_centre"}
        for w in wraps:
            rot, shift = fits[w["body"]]
            local = _rotation_xyz(float(w["rx"]), float(w["ry"]), float(w["rz"]))
            axes = rot @ local
            centre = rot @ [float(w["tx"]), float(w["ty"]), float(w["tz"])] + shift
            rows.append([pose_name, w["name"], w["order"], w["wrap_object"], w["type"],
                         w["body"], segment_of[w["wrap_object"]],
                         *[f"{v:.6g}" for v in centre], *[f"{v:.6f}" for v in axes[:, 0]],
                         *[f"{v:.6f}" for v in axes[:, 2]],
                         w["radius_or_dims"].strip("[]").replace(",", ""), w["length"],
                         w["quadrant"], w["point_range_0based"]])
    _write("wrap_objects.csv",
           ["pose", "muscle", "order", "wrap", "source_type", "source_body", "segment",
            "x_m", "y_m", "z_m", "xaxis_x", "xaxis_y", "xaxis_z", "zaxis_x", "zaxis_y",
            "zaxis_z", "dims_m", "length_m", "quadrant", "point_range"], rows)

    rows = []
    seen = set()
    for r in pose:
        if r["kind"] == "current_path" and r["source_body"] == "proximal_row":
            if r["name"] not in seen:
                seen.add(r["name"])
                rows.append([r["name"], r["X"], r["Y"], r["Z"], r["note"]])
    _write("carpal_points.csv", ["muscle", "x_m", "y_m", "z_m", "source_point"], rows)

    dims = {}
    for w in _read(ref / "wraps.csv"):
        dims[w["wrap_object"]] = (w["type"], w["radius_or_dims"], w["length"] or "")
    rows = []
    for r in pose:
        if r["kind"] == "wrap_centre" and r["name"] in ELBOW_WRAPS:
            axis = re.search(r"\(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", r["note"]).groups()
            used_by = r["note"].split("used by ")[1]
            kind, radii, length = dims[r["name"]]
            rows.append([r["name"], kind, r["segment"], r["X"], r["Y"], r["Z"], *axis,
                         radii.strip("[]").replace(",", ""), length, used_by.replace("/", ";")])
    _write("wrap_surfaces.csv",
           ["name", "source_type", "segment", "x_m", "y_m", "z_m", "axis_x", "axis_y", "axis_z",
            "radii_m", "length_m", "used_by"], rows)

    # Masses and centres of mass: NOTES.md, "Masses and COMs" (neutral forearm). Segment ->
    # (mass kg, COM x, y, z in the segment frame). The hand's COM is carried to the supinated
    # pose with the hand body's rigid motion (the fit below); the forearm's (ulna and radius
    # together, 83 % ulna) is kept as in neutral: the source gives no per-pose forearm COM.
    masses = {"arm": (1.9976, 0.0181, 0.0127, -0.1401),
              "forearm": (1.3389, 0.0140, -0.0263, -0.1129),
              "hand": (0.5820, 0.0010, -0.0012, -0.0575)}
    distal = {"arm": "elbow_centre", "forearm": "wrist_centre_radiocarpal", "hand": "MCP3_head",
              "proximal_row": "midcarpal_centre"}
    fit_neutral = _body_fits(paths, wraps, [r for r in all_poses if r["pose"] == "neutral"])
    rows = []
    for pose_name in POSES:
        joints = {r["name"]: r for r in all_poses
                  if r["pose"] == pose_name and r["kind"] == "joint"}
        fit = _body_fits(paths, wraps, [r for r in all_poses if r["pose"] == pose_name])
        for seg in ("arm", "forearm", "hand", "proximal_row"):
            j = joints[distal[seg]]
            if seg == "proximal_row":  # mass 0.0001 kg in the source: part of the hand's
                rows.append([pose_name, seg, distal[seg], j["X"], j["Y"], j["Z"], 0.0, 0, 0, 0])
                continue
            mass, *com = masses[seg]
            if seg == "hand":
                rot_n, shift_n = fit_neutral["hand"]
                rot, shift = fit["hand"]
                com = rot @ (rot_n.T @ (np.array(com) - shift_n)) + shift
            rows.append([pose_name, seg, distal[seg], j["X"], j["Y"], j["Z"], mass,
                         *[f"{v:.5g}" for v in com]])
    # Moving path points of the hand driven by wrist flexion (FPL-P5): the source's samples of
    # its location over the driving coordinate, carried from the hand body's frame into
    # limbsim's hand segment frame (origin at the radiocarpal centre) by the body's rigid fit.
    moving = []
    for pose_name in POSES:
        fit = _body_fits(paths, wraps, [r for r in all_poses if r["pose"] == pose_name])
        for r in _read(ref / "moving_points.csv"):
            if r["body"] != "hand" or r["coordinate"] != "flexion":
                continue
            rot, shift = fit["hand"]
            xyz = rot @ np.array([float(r[k]) for k in "xyz"]) + shift
            moving.append([pose_name, r["name"], r["index"], r["point_name"], r["coordinate"],
                         f"{math.radians(float(r['value_deg'])):.12g}",
                         *[f"{v:.6g}" for v in xyz]])
    _write("moving_points.csv",
           ["pose", "muscle", "index", "point_name", "coordinate", "value_rad", "x_m", "y_m",
            "z_m"], moving)
    _write("segments.csv",
           ["pose", "segment", "distal_point", "distal_x_m", "distal_y_m", "distal_z_m",
            "mass_kg", "reference_com_x_m", "reference_com_y_m", "reference_com_z_m"], rows)

    rows = []
    for r in _read(ref / "moment_arms_mobl_supinated.csv"):
        rows.append([r["sweep"], r["angle_deg"], r["elbow_deg"], r["wrist_deg"], r["shoulder_deg"],
                     r["muscle"], r["mtu_length_m"], r["ma_shoulder_m"], r["ma_elbow_m"],
                     r["ma_wrist_m"]])
    if osim is not None:
        _write_girdle(osim)
        _write_joint_axes(osim, paths, wraps, all_poses)
    _write("reference_moment_arms.csv",
           ["sweep", "angle_deg", "elbow_deg", "wrist_deg", "shoulder_deg", "muscle",
            "mtu_length_m", "ma_shoulder_m", "ma_elbow_m", "ma_wrist_m"], rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
