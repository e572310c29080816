"""Write the upper-limb MJCF files from limbsim's data tables.

Two routing variants are written from the same muscle table, attachment points and segments
(``limbsim/data``, taken from the MoBL-ARMS model: Holzbaur et al. 2005, Saul et al. 2015):

``anatomical`` (``mjcf/upper_limb.xml``, the default; ``upper_limb_neutral.xml`` with the
forearm neutral)
    Every string runs through the reference model's own via points in the initial posture (arm
    hanging; forearm supinated, palm forward, or neutral, palm to the body). The reference's
    conditional via points of the brachialis (active only for elbow flexion 0-46.6 deg) are
    replaced by a wrapping cylinder; PT's conditional point (active for pro_sup -90..29 deg) is
    active in both poses and kept. At the elbow, strings wrap around MuJoCo cylinders (and one
    sphere) placed where the reference model has its elbow wrapping surfaces, each with a side
    site on the side the string runs past: the string goes straight while it clears the surface
    on that side and wraps around it otherwise (MuJoCo >= 4 side-site rule). The forearm
    flexors and ECRL, which the reference wraps near the tips of its Elbow_PT_ECRL ellipsoid,
    get one surface each of the ellipsoid's shape where they touch it
    (:func:`_ellipsoid_tip_wraps`).

    The elbow turns about the reference's own flexion axis, 3.5° off mediolateral
    (:func:`_joint_axes`). The wrist is the reference's: two hinges, the proximal carpal row
    (``proximal_row``) turning through half the wrist angle about the radiocarpal centre and
    the hand through the other half about the midcarpal centre (the reference splits wrist
    flexion 50/50 between its radiocarpal and midcarpal joints). Points of the reference's
    proximal_row body sit on the carpal row, those of its hand body on the hand, whose origin
    is the midcarpal centre. Strings the reference threads through a torus on the carpal row
    (a ring MuJoCo cannot model) pass via points at the reference path's tangent points on
    it; the finger flexors and FPL pass a cylinder standing for the reference's carpal
    ellipsoid (:data:`WRIST_ROUTE`). FPL-P5, the reference's moving path point, rides a slide
    joint of the hand that follows the wrist through a joint-equality quartic through the
    reference's samples (forearm supinated; :func:`_moving_point`); with the forearm neutral it
    sits on the carpal row. The reference's finger wrap cylinders lie between points
    fixed on the hand: they change a path's length by a constant only (taken up by the fitted
    tendon slack length) and are left out.

``paper`` (``mjcf/upper_limb_paper.xml``)
    The construction of Valdmanová and Čechová (2013), Sec. 2.3, applied literally: a string
    goes from its origin (first reference point) to its insertion (last reference point) and,
    at every joint it crosses, through one special point where the straight origin-insertion
    line of the initial posture crosses the plane Omega through the joint centre parallel to
    xy. The point sits on the joint's bisector body, which turns through half the joint angle,
    so it stays on the bisector of the joint angle in every posture. Where the straight line
    does not cross a joint's plane (both ends on one side, as the triceps long head's scapular
    origin below the shoulder centre) the construction gives no point and the string runs
    straight past that joint.

Bisector bodies: ``<joint>_bisector`` is a body at the joint centre, a child of the proximal
segment, with a hinge held at half the joint angle by a joint equality. In statics limbsim sets
its angle itself; the equality keeps it in place in the viewer and in simulation.

Run ``python -m limbsim.paper_arm.mjcf_writer`` to rewrite both files in ``mjcf/``; a test checks that the
committed files equal what this module writes.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from limbsim.joint_equality import POLYCOEF_COUNT
from limbsim.paper_arm.data import read_table

__all__ = ["VARIANTS", "build_mjcf", "main"]

VARIANTS = ("anatomical", "paper")
FILE_NAMES = {"anatomical": "upper_limb.xml", "paper": "upper_limb_paper.xml"}
# (variant, forearm pose, moving shoulder girdle) of every file main() writes
FILES = {("anatomical", "supinated", False): "upper_limb.xml",
         ("paper", "supinated", False): "upper_limb_paper.xml",
         ("anatomical", "neutral", False): "upper_limb_neutral.xml",
         ("anatomical", "supinated", True): "upper_limb_girdle.xml",
         ("anatomical", "neutral", True): "upper_limb_neutral_girdle.xml"}

# Right glenohumeral centre relative to the H-point (world frame: X ventral, Y to the body's
# left, Z cranial), standing upright: the mean of Rajagopal et al. 2016 (-0.041, -0.170, 0.531)
# and Hamner et al. 2010 (-0.027, -0.170, 0.519), both OpenSim full-body models whose arms
# descend from Holzbaur 2005 (anthropometry.md of the reference data).
GH_FROM_H_POINT = (-0.034, -0.170, 0.525)

JOINTS = ("shoulder", "elbow", "wrist")
SEGMENTS = ("arm", "forearm", "hand")
PROXIMAL = {"shoulder": "frame", "elbow": "arm", "wrist": "forearm"}
DISTAL = {"shoulder": "arm", "elbow": "forearm", "wrist": "hand"}
# Anatomical ranges of motion (rad), sagittal plane, positive = flexion (AAOS normal values:
# shoulder flexion 180 deg / extension 60 deg, elbow flexion 150 deg, wrist palmar flexion
# 80 deg / extension 70 deg).
JOINT_RANGES = {
    "shoulder": (-math.radians(60), math.radians(180)),
    "elbow": (0.0, math.radians(150)),
    "wrist": (-math.radians(70), math.radians(80)),
}
# Radius of gyration about the centre of mass / segment length (Winter 2009, Table 4.1).
# Inertia matters only for simulation in the viewer; statics uses masses and COMs alone.
RADIUS_OF_GYRATION = {"arm": 0.322, "forearm": 0.303, "hand": 0.297}
# Bisector bodies: MuJoCo needs mass on a moving body. Placed at the joint centre, their weight
# (about 1e-5 N) enters the gravity torques of the joints above exactly, at ~1e-6 N·m.
HELPER_MASS_KG = 1e-6
HELPER_INERTIA = 1e-10  # kg m^2
HELPER_INERTIAL = (f'<inertial pos="0 0 0" mass="{HELPER_MASS_KG:g}" '
                   f'diaginertia="{HELPER_INERTIA:g} {HELPER_INERTIA:g} {HELPER_INERTIA:g}"/>')
# Rotor inertia on the bisector hinges: keeps the joint-space inertia matrix well conditioned in
# simulation (the viewer) without adding mass; statics does not see it.
HELPER_ARMATURE = 1e-4  # kg m^2

# Anatomical variant: which elbow wrapping surface each string wraps, and on which side
# (+1 anterior / -1 posterior along X), after the reference model's wrap assignments. The strings
# of the Elbow_PT_ECRL ellipsoid get one surface each (_ellipsoid_tip_wraps).
ELBOW_WRAP = {
    "BIClong": ("Elbow_BIC_BRD", +1), "BICshort": ("Elbow_BIC_BRD", +1),
    "BRD": ("Elbow_BIC_BRD", +1),
    "TRIlong": ("TRI", -1), "TRIlat": ("TRI", -1), "TRImed": ("TRI", -1),
    "ANC": ("ANC", -1),
    "PT": ("Elbow_PT_ECRL_PT", +1), "FCU": ("Elbow_PT_ECRL_FCU", +1),
    "FCR": ("Elbow_PT_ECRL_FCR", +1), "FDSL": ("Elbow_PT_ECRL_FDSL", +1),
    "FDSR": ("Elbow_PT_ECRL_FDSR", +1), "ECRL": ("Elbow_PT_ECRL_ECRL", +1),
    "BRA": ("BRA", +1),
}
# The brachialis cylinder replaces the reference model's two conditional via points (BRA-P2 on
# the humerus, BRA-P3 on the ulna, active for elbow flexion 0-46.6 deg). Axis and centre from the
# Elbow_BIC_BRD surface it lies under; radius fitted to the reference brachialis moment-arm curve
# over elbow flexion 0-130 deg about the reference's elbow axis (scan 9-20 mm: RMSE 3.0 mm at
# 9 mm, 0.60 at 15, 0.51 at 15.5, 0.57 at 16, 2.8 mm at 20 mm; the same optimum as about the
# mediolateral axis before; `limbsim validate` prints the current value).
BRA_WRAP_RADIUS_M = 0.0155
# Anatomical variant, wrist: how each wrist-crossing string passes the carpus, after the
# reference model's own wrap objects (wraps.csv). "tangents": the reference wraps it through a
# torus on the proximal carpal row (a ring it threads; MuJoCo has no torus), kept as via points
# at the reference path's tangent points on that ring; "ring": through the torus centre;
# "cylinder": over the reference's carpal ellipsoid, as a MuJoCo cylinder.
WRIST_ROUTE = {
    "ECRL": ("tangents", "ECRL"), "ECRB": ("tangents", "ECRB"),
    "EDCL": ("tangents", "EDCL"), "EDCR": ("tangents", "EDCR"),
    "EDCM": ("ring", "EDCM"), "EDCI": ("tangents", "EDCI"),
    "ECU": ("tangents", "ECU"), "FCU": ("tangents", "FCU"), "FCR": ("tangents", "FCR"),
    "FPL": ("cylinder", "FPL"),
    "FDSL": ("cylinder", "FDS"), "FDSR": ("cylinder", "FDS"), "FDSM": ("cylinder", "FDS"),
    "FDSI": ("cylinder", "FDS"),
}
SIDE_SITE_OFFSET_M = 0.01  # side sites lie this far outside their wrap surface
CARPAL_SIDE_SITE_OFFSET_M = 0.005  # the same for the carpal cylinders
CARPAL_CYLINDER_HALF_LENGTH_M = 0.03
FOREARM_POSES = ("supinated", "neutral")
PALM = {"supinated": "palm forward", "neutral": "palm to the body"}
WRAP_CYLINDER_HALF_LENGTH_M = 0.05
ELLIPSOID_SIDE_CYLINDER = ("ECRL", "FCU")  # see _ellipsoid_tip_wraps
# ECRL's cylinder for the lateral end of the Elbow_PT_ECRL ellipsoid: there the ellipsoid's
# cross-section is an ellipse of semi-axes 8.6 and 11.9 mm, which no circle matches; the radius
# within that range is fitted, as BRA's, to the reference ECRL moment-arm curve over elbow
# flexion 0-130 deg (its consistent points), by RMSE (scan 9-13.4 mm, 0.1 mm near the minimum:
# RMSE / largest error 1.57/3.53 mm at 9 mm, 1.31/3.24 at the cross-section's geometric mean
# 10.1 mm, 1.06/2.47-2.66 over the flat minimum 11.4-11.6 mm, 1.43/4.32 at 13.4 mm).
ECRL_WRAP_RADIUS_M = 0.0115

@dataclass(frozen=True)
class _Point:
    segment: str  # frame, arm, forearm, hand, or <joint>_bisector
    xyz: tuple[float, float, float]
    name: str


def _fmt(values) -> str:
    return " ".join(f"{v:.6g}" if abs(v) > 1e-12 else "0" for v in values)


class _Geometry:
    """Segment origins and attachment points in the initial posture of one forearm pose."""

    def __init__(self, pose: str = "supinated") -> None:
        self.pose = pose
        self.muscles = read_table("muscles.csv")
        self.segments = {r["segment"]: r for r in read_table("segments.csv") if r["pose"] == pose}
        self.wraps = {r["name"]: r for r in read_table("wrap_surfaces.csv")}
        self.wrap_objects: dict[str, list[dict[str, str]]] = {}
        for r in read_table("wrap_objects.csv"):
            if r["pose"] == pose:
                self.wrap_objects.setdefault(r["muscle"], []).append(r)
        self.tangents: dict[str, list[dict[str, str]]] = {}
        for r in read_table("path_tangents.csv"):
            if r["pose"] == pose:
                self.tangents.setdefault(r["muscle"], []).append(r)
        # (muscle, index) -> (driving angles rad, (n, 3) locations in the hand segment frame)
        self.moving: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
        for r in read_table("moving_points.csv"):
            if r["pose"] == pose:
                q, xyz = self.moving.get((r["muscle"], r["index"]), (np.zeros(0), np.zeros((0, 3))))
                self.moving[(r["muscle"], r["index"])] = (
                    np.append(q, float(r["value_rad"])),
                    np.vstack([xyz, [float(r[k]) for k in ("x_m", "y_m", "z_m")]]))
        self.points: dict[str, list[dict[str, str]]] = {}
        for r in read_table("attachments.csv"):
            if r["pose"] == pose:
                self.points.setdefault(r["muscle"], []).append(r)
        # joint centres in the frame of the shoulder (GH centre), initial posture
        self.joint_origin = {"shoulder": np.zeros(3)}
        self.joint_origin["elbow"] = self.distal("arm")
        self.joint_origin["wrist"] = self.joint_origin["elbow"] + self.distal("forearm")
        self.midcarpal = self.distal("proximal_row")  # from the radiocarpal centre
        self.segment_origin = {"frame": np.zeros(3), "arm": np.zeros(3),
                               "forearm": self.joint_origin["elbow"],
                               "hand": self.joint_origin["wrist"]}

    def distal(self, segment: str) -> np.ndarray:
        r = self.segments[segment]
        return np.array([float(r["distal_x_m"]), float(r["distal_y_m"]), float(r["distal_z_m"])])

    def to_shoulder(self, segment: str, xyz) -> np.ndarray:
        return self.segment_origin[segment] + np.asarray(xyz, dtype=float)

    def crossed(self, muscle: dict[str, str]) -> list[str]:
        return muscle["joints_crossed"].split(";")


def _omega_point(geo: _Geometry, joint: str, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Where segment a-b (shoulder frame) crosses the plane z = z_joint, relative to the joint."""
    z = geo.joint_origin[joint][2]
    if (a[2] - z) * (b[2] - z) > 0.0 or a[2] == b[2]:
        return None
    t = (a[2] - z) / (a[2] - b[2])
    return a + t * (b - a) - geo.joint_origin[joint]


def _paper_route(geo: _Geometry, muscle: dict[str, str]) -> tuple[list, list[str]]:
    pts = geo.points[muscle["name"]]
    first, last = pts[0], pts[-1]
    a = geo.to_shoulder(first["segment"], [float(first[k]) for k in ("x_m", "y_m", "z_m")])
    b = geo.to_shoulder(last["segment"], [float(last[k]) for k in ("x_m", "y_m", "z_m")])
    route: list = [_Point(first["segment"], tuple(a - geo.segment_origin[first["segment"]]),
                          "origin")]
    notes = []
    for joint in JOINTS:
        if joint not in geo.crossed(muscle):
            continue
        p = _omega_point(geo, joint, a, b)
        if p is None:
            notes.append(f"{joint}: origin-insertion line does not cross the joint plane")
            continue
        route.append(_Point(f"{joint}_bisector", tuple(p), f"{joint}_special"))
    route.append(_Point(last["segment"], tuple(b - geo.segment_origin[last["segment"]]),
                        "insertion"))
    return route, notes


def _wrap_row(geo: _Geometry, muscle: str, wrap: str) -> dict[str, str]:
    return next(r for r in geo.wrap_objects[muscle] if r["wrap"] == wrap)


def _wrist_items(geo: _Geometry, name: str) -> tuple[list, list[str]]:
    """What a string passes between its last forearm point and its first hand point."""
    how = WRIST_ROUTE.get(name)
    if how is None:
        return [], []
    kind, wrap = how
    if kind == "tangents":  # the reference path's tangent points on the carpal ring (torus)
        rows = [t for t in geo.tangents.get(name, []) if t["source_body"] in ("proximal_row",
                                                                             "radius")]
        items = []
        for k, t in enumerate(rows):
            segment = "proximal_row" if t["source_body"] == "proximal_row" else "forearm"
            items.append(_Point(segment, tuple(float(t[c]) for c in ("x_m", "y_m", "z_m")),
                                f"{wrap}_ring{k + 1}"))
        return items, [f"wrist: through the {wrap} torus at its tangent points"]
    if kind == "ring":  # the torus centre: the string threads the ring
        w = _wrap_row(geo, name, wrap)
        return ([_Point("proximal_row", tuple(float(w[c]) for c in ("x_m", "y_m", "z_m")),
                        f"{wrap}_ring")], [f"wrist: through the centre of the {wrap} torus"])
    return [("wrap", (f"{wrap}_carpal", +1))], [f"wrist: over the {wrap} surface"]


def _point_segment(geo: _Geometry, p: dict[str, str]) -> tuple[str, tuple[float, float, float]]:
    """Body and body-frame position of an attachment in the anatomical variant: points of the
    source's proximal_row body on the proximal carpal row, those of its hand body on the hand
    (whose origin is the midcarpal centre)."""
    xyz = np.array([float(p[k]) for k in ("x_m", "y_m", "z_m")])
    if p["segment"] != "hand":
        return p["segment"], tuple(xyz)
    if p["source_type"] == "MovingPathPoint" and (p["muscle"], p["index"]) in geo.moving \
            and geo.pose == "supinated":
        # FPL-P5, the reference's one moving point at the wrist, slides on the hand as the wrist
        # flexes (moving_points.csv), so that the tendon stays palmar of the carpus: here it
        # sits on a slider body of the hand whose slide joint follows the wrist through the
        # quartic that interpolates the reference's samples (:func:`_moving_point`).
        return "hand_slider", tuple(_moving_point(geo, p)[0] - geo.midcarpal)
    if p["source_body"] == "proximal_row" or p["source_type"] == "MovingPathPoint":
        # With the forearm neutral the model's wrist hinge is not the reference's flexion (see
        # _joint_axes), so FPL-P5 is fixed where it comes nearest: a fixed point on the hand
        # lets the tendon cross behind the wrist axis in flexion; on the proximal carpal row,
        # which turns through half the wrist angle, it stays palmar.
        return "proximal_row", tuple(xyz)
    return "hand", tuple(xyz - geo.midcarpal)


def _moving_point(geo: _Geometry, p: dict[str, str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(location at wrist 0 in the hand segment frame, unit direction of its slide, (5,)
    coefficients c0..c4 of its displacement along it in the wrist angle) of a moving path point.

    The reference's samples of FPL-P5 over -90..90 deg lie on one straight line of the hand (its
    three spline functions are proportional: 5e-7 m off the line's best fit), so one slide
    joint carries it; the displacement is the quartic through the five samples (OpenSim
    interpolates them with a cubic spline)."""
    q, xyz = geo.moving[(p["muscle"], p["index"])]
    if len(q) != 5:
        raise ValueError(f"Moving point {p['muscle']} {p['index']}: {len(q)} samples, 5 needed.")
    at_zero = xyz[int(np.argmin(np.abs(q)))]
    offsets = xyz - at_zero
    direction = np.linalg.svd(offsets)[2][0]
    along = offsets @ direction
    if along[np.argmax(np.abs(along))] < 0:
        direction, along = -direction, -along  # positive displacement in flexion
    off_line = float(np.max(np.linalg.norm(offsets - np.outer(along, direction), axis=1)))
    if off_line > 1e-5:
        raise ValueError(f"Moving point {p['muscle']} {p['index']} leaves a straight line by "
                         f"{off_line:.2g} m; one slide joint cannot carry it.")
    coefficients = np.polyfit(q, along, 4)[::-1]
    coefficients[0] = 0.0  # along is 0 at q = 0 by construction
    return at_zero, direction, coefficients


def _anatomical_route(geo: _Geometry, muscle: dict[str, str]) -> tuple[list, list[str]]:
    name = muscle["name"]
    pts = [p for p in geo.points[name] if not (name == "BRA" and p["source_type"] ==
                                                "ConditionalPathPoint")]
    route: list = []
    notes = []
    for p in pts:
        segment, xyz = _point_segment(geo, p)
        if route and isinstance(route[-1], _Point) and route[-1].segment != segment:
            crossing = (route[-1].segment, segment)
            if crossing == ("arm", "forearm") and name in ELBOW_WRAP:
                route.append(("wrap", ELBOW_WRAP[name]))
            if crossing[0] == "forearm" and segment in ("proximal_row", "hand", "hand_slider"):
                items, why = _wrist_items(geo, name)
                route.extend(items)
                notes.extend(why)
        route.append(_Point(segment, xyz, f"p{p['index']}"))
    return route, notes


def _carpal_wraps(geo: _Geometry) -> list[tuple[str, str, str, np.ndarray, np.ndarray, float,
                                                  np.ndarray]]:
    """(name, body, kind, centre, axis, radius, side direction) of the wrist wrapping
    cylinders: the reference's carpal ellipsoids (FDS, FPL), each as a cylinder along its
    longest axis with the mean of its two other radii, the side site on the wrapped quadrant."""
    out = []
    done = set()
    for muscle, (kind, wrap) in WRIST_ROUTE.items():
        if kind != "cylinder" or wrap in done:
            continue
        done.add(wrap)
        w = _wrap_row(geo, muscle, wrap)
        centre = np.array([float(w[c]) for c in ("x_m", "y_m", "z_m")])
        xaxis = np.array([float(w[c]) for c in ("xaxis_x", "xaxis_y", "xaxis_z")])
        zaxis = np.array([float(w[c]) for c in ("zaxis_x", "zaxis_y", "zaxis_z")])
        yaxis = np.cross(zaxis, xaxis)
        dims = [float(v) for v in w["dims_m"].split()]
        axes = [xaxis, yaxis, zaxis]
        long_axis = int(np.argmax(dims))
        others = [k for k in range(3) if k != long_axis]
        radius = float(np.mean([dims[k] for k in others]))
        quadrant = w["quadrant"]
        sign = -1.0 if quadrant.startswith("-") else 1.0
        side = sign * axes["xyz".index(quadrant[-1])]
        out.append((wrap, "proximal_row", "cylinder", centre, axes[long_axis], radius, side))
    return out


def _wrap_geoms(geo: _Geometry) -> list[tuple[str, str, np.ndarray, np.ndarray, float, int]]:
    """(name, kind, centre in arm frame, axis, radius, side) of the elbow wrapping surfaces."""
    out = []
    for name in ("Elbow_BIC_BRD", "TRI", "ANC", "Elbow_PT_ECRL"):
        w = geo.wraps[name]
        centre = np.array([float(w["x_m"]), float(w["y_m"]), float(w["z_m"])])
        axis = np.array([float(w["axis_x"]), float(w["axis_y"]), float(w["axis_z"])])
        radii = [float(v) for v in w["radii_m"].split()]
        if name == "ANC":
            out.append((name, "sphere", centre, axis, radii[0], -1))
        elif name == "Elbow_PT_ECRL":
            out.append((name, "cylinder", centre, axis, math.sqrt(radii[0] * radii[1]), +1))
        elif name == "TRI":
            out.append((name, "cylinder", centre, axis, radii[0], -1))
        else:
            out.append((name, "cylinder", centre, axis, radii[0], +1))
    bic = out[0]
    out.append(("BRA", "cylinder", bic[2], bic[3], BRA_WRAP_RADIUS_M, +1))
    out.extend(_ellipsoid_tip_wraps(geo))
    return out


def _ellipsoid_tip_wraps(geo: _Geometry) -> list[tuple[str, str, np.ndarray, np.ndarray,
                                                      float, int]]:
    """One wrapping surface per string that wraps the reference's Elbow_PT_ECRL ellipsoid.

    The forearm flexors (from the medial epicondyle) and ECRL (from the lateral supracondylar
    ridge) wrap that ellipsoid (semi-axes a = 18, b = 25 mm across, c = 35 mm along the elbow
    axis) near its medial or lateral tip, where it is far thinner than at its middle; a
    cylinder of the middle's radius never touches them. Each string gets a surface of the
    ellipsoid's own shape where the reference path touches it in the initial posture (its two
    tangent points there):

    - PT, FCR and FDS touch it at its very tip (tangent points 30-34 mm out along the axis):
      the osculating sphere of the tip, radius a b / c (the geometric mean of the tip's two
      principal radii of curvature a^2/c and b^2/c), centred on the axis c - ab/c from the
      centre;
    - ECRL runs along the side of its lateral end (tangent points 27-34 mm out), and FCU (see
      below): a cylinder on the ellipsoid's axis with, for FCU, the radius of its cross-section
      (geometric mean of the two semi-axes there) at the axial position of the midpoint of the
      tangent points; for ECRL a radius between that cross-section's two semi-axes fitted to
      the reference ECRL curve (:data:`ECRL_WRAP_RADIUS_M`: with the geometric mean its largest
      error is 3.2 mm at 50°, where the reference string still rides the wider side of the
      ellipse).

    Against the reference curves (elbow sweep about the reference's elbow axis, RMSE / largest
    error, mm), the sphere beats the cross-section cylinder for the flexors (PT 0.6/1.9 against
    0.9/2.3, FCR 0.2/0.5 against 0.4/0.9, FDSL 0.5/1.2 against 1.6/4.1, FDSR 0.7/1.9 against
    1.2/3.2). ECRL over the sphere (1.2/3.4; 1.1/2.5 over its fitted cylinder) snaps over it
    (a 9.8 mm jump of its moment arm between samples 0.5° apart), and so would FCU (0.3/0.9
    against 0.6/1.3, with a 1.8 mm jump): both take the cylinder, over which they run smoothly
    (``tests/test_mechanics.py`` checks every length for such jumps).
    """
    w = geo.wraps["Elbow_PT_ECRL"]
    centre = np.array([float(w["x_m"]), float(w["y_m"]), float(w["z_m"])])
    axis = np.array([float(w["axis_x"]), float(w["axis_y"]), float(w["axis_z"])])
    axis = axis / np.linalg.norm(axis)
    a, b, c = (float(v) for v in w["radii_m"].split())
    out = []
    for muscle, (wrap, _side) in ELBOW_WRAP.items():
        if not wrap.startswith("Elbow_PT_ECRL_"):
            continue
        tangents = [np.array([float(t[k]) for k in ("x_m", "y_m", "z_m")])
                    for t in geo.tangents.get(muscle, []) if t["source_body"] == "humerus"]
        s = float((np.mean(tangents, axis=0) - centre) @ axis)
        if muscle in ELLIPSOID_SIDE_CYLINDER:
            radius = (ECRL_WRAP_RADIUS_M if muscle == "ECRL" else
                      math.sqrt(a * b) * math.sqrt(max(0.0, 1.0 - (s / c) ** 2)))
            out.append((wrap, "cylinder", centre, axis, radius, +1))
        else:
            rho = a * b / c
            out.append((wrap, "sphere", centre + math.copysign(c - rho, s) * axis, axis, rho, +1))
    return out


def _zaxis_quat(axis: np.ndarray) -> np.ndarray:
    """Quaternion (w x y z) turning +z onto ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    a = axis / np.linalg.norm(axis)
    v = np.cross(z, a)
    w = 1.0 + float(z @ a)
    q = np.array([w, *v])
    return q / np.linalg.norm(q)


def _joint_axes(pose: str) -> tuple[str, str, str]:
    """The ``axis`` attributes of the elbow, radiocarpal and midcarpal hinges.

    Elbow: the reference model's elbow flexion axis in the humerus (``joint_axes.csv``,
    (0.0494, -0.9981, 0.0366): 3.5° off mediolateral, tilted forward-up at its lateral end), in
    both forearm poses, so that elbow moment arms are the reference's definition,
    ``-dL/d(elbow_flexion)`` about that axis. About the mediolateral axis instead, every
    string that passes the elbow far from its centre along the axis has a moment arm off by
    about 0.05 (the axis's forward component) of its lateral or medial offset: 1.5-1.9 mm for
    the extensors from the lateral epicondyle (31 mm lateral), up to 3.4 mm for the flexors
    from the medial one.

    Wrist, supinated forearm: the reference model's own flexion axes of its radiocarpal and
    midcarpal joints (12° and 8° off mediolateral, their half-and-half sum 1.8° off), so that the
    wrist moment arms are the reference's definition, ``-dL/d(flexion)``. Neutral forearm: there
    the reference's flexion axis points forward (palm to the body), and the planar model keeps
    its wrist hinges mediolateral (the default ``0 -1 0``): the hand's motion in the sagittal
    plane is then radial-ulnar deviation, which the paper's sagittal model means by a hand
    rotation with the palm to the body.
    """
    axes = {r["joint"]: [float(r[k]) for k in ("axis_x", "axis_y", "axis_z")]
            for r in read_table("joint_axes.csv") if r["pose"] == pose}
    elbow = f' axis="{_fmt(axes["elbow"])}"'
    if pose != "supinated":
        return elbow, "", ""
    return (elbow, f' axis="{_fmt(axes["radiocarpal"])}"', f' axis="{_fmt(axes["wrist_hand"])}"')


class _GirdleChain:
    """The reference model's shoulder girdle, from ``shoulder_girdle.csv``.

    MoBL-ARMS moves the clavicle (sternoclavicular joint, two rotations) and the scapula
    (acromioclavicular joint, three rotations) with shoulder elevation, each rotation a fixed
    multiple of it (its CoordinateCouplerConstraints are straight lines through 0), and
    undoes their orientation at two phantom joints (unrotscap at the acromioclavicular point,
    unrothum at the glenohumeral centre), so that the humerus turns 1:1 with elevation against
    the thorax while the GH centre moves with the scapula. Here each rotation is a MuJoCo hinge
    about the same body-fixed axis, in the same order (MuJoCo composes a body's joints as
    OpenSim composes a CustomJoint's rotations), held at its multiple of the ``shoulder``
    angle by a joint equality: the same kinematics, with the humerus turning about the model's
    sagittal shoulder axis. The scapula carries the ``frame`` points (the scapular origins of
    the biceps and the triceps long head). Shoulder extension (negative angles) extends the
    reference's straight lines, which are defined for elevation only.
    """

    def __init__(self) -> None:
        self.rows = read_table("shoulder_girdle.csv")
        loc = {}
        for r in self.rows:
            loc[r["joint"]] = np.array([float(r[k]) for k in ("x_m", "y_m", "z_m")])
        self.location = loc
        # GH in the thorax frame: the sum of the chain's offsets (all frames parallel at 0)
        self.gh = loc["sternoclavicular"] + loc["unrotscap"] + loc["acromioclavicular"] + loc[
            "unrothum"]

    def hinges(self, joint: str | None = None) -> list[tuple[str, np.ndarray, float]]:
        return [(r["coordinate"], np.array([float(r[k]) for k in ("axis_x", "axis_y", "axis_z")]),
                 float(r["slope_rad_per_rad"])) for r in self.rows
                if joint is None or r["joint"] == joint]

    def xml(self, frame_sites: str, body_inertial) -> tuple[str, str, str, str]:
        """(bodies down to the scapula with the frame sites, the arm's pos attribute, the arm's
        unrothum hinges, the closing tags)."""
        lo, hi = JOINT_RANGES["shoulder"]

        def joints(joint: str, indent: str) -> str:
            out = []
            for name, axis, slope in self.hinges(joint):
                a, b = sorted((slope * lo, slope * hi))
                out.append(f'{indent}<joint name="girdle_{name}" class="bisector" '
                           f'axis="{_fmt(axis)}" range="{a:.12g} {b:.12g}"/>')
            return "\n".join(out)

        helper = HELPER_INERTIAL
        ac = self.location["sternoclavicular"] + self.location["unrotscap"]
        opening = (
            f'      <site name="thorax_origin" pos="{_fmt(-self.gh)}" class="joint_site"/>\n'
            f'      <body name="clavicle" pos="{_fmt(self.location["sternoclavicular"] - self.gh)}">\n'
            f'        {helper}\n{joints("sternoclavicular", " " * 8)}\n'
            f'        <body name="clavphant" pos="{_fmt(self.location["unrotscap"])}">\n'
            f'          {helper}\n{joints("unrotscap", " " * 10)}\n'
            f'          <body name="scapula" pos="{_fmt(self.location["acromioclavicular"])}">\n'
            f'            {helper}\n{joints("acromioclavicular", " " * 12)}\n'
            + "\n".join(f"            <site{line.split('<site', 1)[1]}" if "pos=" not in line else
                        _shift_site(line, -(ac - self.gh))
                        for line in frame_sites.splitlines() if line.strip()) + "\n")
        arm_pos = f' pos="{_fmt(self.location["unrothum"])}"'
        arm_joints = joints("unrothum", " " * 8) + "\n" + (
            '        <site name="shoulder_centre" class="joint_site"/>\n')
        return opening, arm_pos, arm_joints, "          </body>\n        </body>\n      </body>\n"


def _shift_site(line: str, shift: np.ndarray) -> str:
    """A ``<site ... pos="x y z" .../>`` line moved by ``shift`` (m)."""
    head, rest = line.split('pos="', 1)
    value, tail = rest.split('"', 1)
    pos = np.array([float(v) for v in value.split()]) + shift
    return f'            <site{head.split("<site", 1)[1]}pos="{_fmt(pos)}"{tail}'


def build_mjcf(variant: str = "anatomical", *, forearm: str = "supinated",
               shoulder_girdle: bool = False,
               lengthranges: dict[str, tuple[float, float]] | None = None,
               tendon_slack: dict[str, float] | None = None) -> str:
    """Return the MJCF text of one variant.

    Args:
        variant: ``"anatomical"`` or ``"paper"``.
        forearm: ``"supinated"`` (palm forward in the initial posture, the paper's) or
            ``"neutral"`` (palm to the body); the anatomical variant only.
        shoulder_girdle: the clavicle and scapula follow shoulder elevation as the reference's
            coupled coordinates make them (:class:`_GirdleChain`); the anatomical variant only.
        lengthranges: muscle name -> (min, max) tendon length (m) over the joint ranges; when
            None a first pass builds the model, sweeps the joint ranges and fills them in.
        tendon_slack: muscle name -> tendon slack length (m) for this routing; when None the
            first pass fits them (see :func:`_fit_tendon_slack`).

    Raises:
        ValueError: unknown variant.
    """
    if variant not in VARIANTS:
        raise ValueError(f"Unknown model variant {variant!r}; choose one of {', '.join(VARIANTS)}.")
    if forearm not in FOREARM_POSES:
        raise ValueError(f"Unknown forearm pose {forearm!r}; choose one of "
                         f"{', '.join(FOREARM_POSES)}.")
    if variant == "paper" and (forearm != "supinated" or shoulder_girdle):
        raise ValueError("The paper routing is built for the supinated forearm and a fixed "
                         "shoulder girdle only; use variant='anatomical' for the options.")
    geo = _Geometry(forearm)
    two_hinge_wrist = variant == "anatomical"
    route_of = _anatomical_route if variant == "anatomical" else _paper_route
    routes = {m["name"]: route_of(geo, m) for m in geo.muscles}
    helpers = sorted({p.segment.split("_")[0] for r, _ in routes.values() for p in r
                      if isinstance(p, _Point) and p.segment.endswith("_bisector")},
                     key=JOINTS.index)
    sites: dict[str, list[str]] = {s: [] for s in ("frame", "arm", "forearm", "proximal_row",
                                                   "hand", "hand_slider")}
    sliders = []  # (site name, position in the hand body, slide direction, coefficients c0..c4)
    sites.update({f"{j}_bisector": [] for j in helpers})
    tendon_xml = []
    used_wraps = set()
    for m in geo.muscles:
        name = m["name"]
        route, notes = routes[name]
        items = []
        for p in route:
            if isinstance(p, _Point):
                site = f"{name}_{p.name}"
                if p.segment == "hand_slider":
                    source = next(x for x in geo.points[name] if f"p{x['index']}" == p.name)
                    _at, direction, coefficients = _moving_point(geo, source)
                    sliders.append((site, np.array(p.xyz), direction, coefficients))
                else:
                    sites[p.segment].append(f'<site name="{site}" pos="{_fmt(p.xyz)}" '
                                            f'class="path"/>')
                items.append(f'<site site="{site}"/>')
            else:
                wrap, _side = p[1]
                used_wraps.add(wrap)
                items.append(f'<geom geom="{wrap}_wrap" sidesite="{wrap}_side"/>')
        comment = f"  <!-- {'; '.join(notes)} -->" if notes else ""
        tendon_xml.append(f'    <spatial name="{name}" class="muscle">{comment}\n      '
                          + "\n      ".join(items) + "\n    </spatial>")

    wrap_xml = []
    for wname, kind, centre, axis, radius, side in _wrap_geoms(geo):
        if wname not in used_wraps:
            continue
        direction = (np.asarray(side, dtype=float) if np.ndim(side)
                     else np.array([float(side), 0.0, 0.0]))  # +1 / -1: anterior / posterior
        side_pos = centre + direction * (radius + SIDE_SITE_OFFSET_M)
        if kind == "cylinder":
            q = _zaxis_quat(axis)
            wrap_xml.append(f'<geom name="{wname}_wrap" class="wrap" type="cylinder" '
                            f'size="{radius:.6g} {WRAP_CYLINDER_HALF_LENGTH_M:g}" '
                            f'pos="{_fmt(centre)}" quat="{_fmt(q)}"/>')
        else:
            wrap_xml.append(f'<geom name="{wname}_wrap" class="wrap" type="sphere" '
                            f'size="{radius:.6g}" pos="{_fmt(centre)}"/>')
        wrap_xml.append(f'<site name="{wname}_side" pos="{_fmt(side_pos)}" class="side"/>')
    carpal_xml = []
    for wname, _body, kind, centre, axis, radius, side in (_carpal_wraps(geo)
                                                            if two_hinge_wrist else []):
        name = f"{wname}_carpal"
        if name not in used_wraps:
            continue
        q = _zaxis_quat(axis)
        carpal_xml.append(f'<geom name="{name}_wrap" class="wrap" type="cylinder" '
                          f'size="{radius:.6g} {CARPAL_CYLINDER_HALF_LENGTH_M:g}" '
                          f'pos="{_fmt(centre)}" quat="{_fmt(q)}"/>')
        side_pos = centre + side * (radius + CARPAL_SIDE_SITE_OFFSET_M)
        carpal_xml.append(f'<site name="{name}_side" pos="{_fmt(side_pos)}" class="side"/>')

    lengthranges = lengthranges or {}
    slack_xml = "\n".join(
        f'    <numeric name="tendon_slack_length_{n}" data="{v:.6f}"/>'
        for n, v in (tendon_slack or {}).items())
    muscle_xml = []
    for m in geo.muscles:
        lr = lengthranges.get(m["name"], (0.0, 1.0))
        muscle_xml.append(f'    <muscle name="{m["name"]}" tendon="{m["name"]}" '
                          f'force="{float(m["fmax_N"]):g}" lengthrange="{lr[0]:.6f} {lr[1]:.6f}"/>')

    seg = {s: geo.segments[s] for s in SEGMENTS}

    # the hand body's origin: the midcarpal centre (two-hinge wrist) or the wrist centre
    hand_origin = geo.midcarpal if two_hinge_wrist else np.zeros(3)

    def body_inertial(s: str) -> str:
        mass = float(seg[s]["mass_kg"])
        # the paper: centre of gravity mid-way along the segment (the hand: between the wrist
        # centre and the hand end, in the hand body's frame)
        com = 0.5 * geo.distal(s) - (hand_origin if s == "hand" else 0.0)
        length = float(np.linalg.norm(geo.distal(s)))
        i_perp = mass * (RADIUS_OF_GYRATION[s] * length) ** 2
        i_axial = 0.1 * i_perp
        return (f'<inertial pos="{_fmt(com)}" mass="{mass:g}" '
                f'diaginertia="{i_perp:.6g} {i_perp:.6g} {i_axial:.6g}"/>')

    def helper_body(joint: str, indent: str, pos: np.ndarray) -> str:
        lo, hi = JOINT_RANGES[joint]
        body_sites = "\n".join(indent + "  " + s for s in sites[f"{joint}_bisector"])
        return (f'{indent}<body name="{joint}_bisector" pos="{_fmt(pos)}">\n'
                f'{indent}  {HELPER_INERTIAL}\n'
                f'{indent}  <joint name="{joint}_bisector" class="bisector" '
                f'range="{lo / 2:.12g} {hi / 2:.12g}"/>\n'
                f'{body_sites}\n{indent}</body>')

    def segment_sites(s: str, indent: str) -> str:
        return "\n".join(indent + x for x in sites[s])

    e, w, h = geo.distal("arm"), geo.distal("forearm"), geo.distal("hand")
    ref_com = {s: np.array([float(seg[s]["reference_com_x_m"]), float(seg[s]["reference_com_y_m"]),
                            float(seg[s]["reference_com_z_m"])]) for s in SEGMENTS}
    ref_com["hand"] = ref_com["hand"] - hand_origin
    rng = {j: f"{JOINT_RANGES[j][0]:.12g} {JOINT_RANGES[j][1]:.12g}" for j in JOINTS}
    i2 = " " * 8
    arm_helper = (helper_body("shoulder", " " * 6, np.zeros(3)) + "\n"
                  if "shoulder" in helpers else "")
    elbow_helper = helper_body("elbow", i2, e) + "\n" if "elbow" in helpers else ""
    wrist_helper = helper_body("wrist", i2 + "  ", w) + "\n" if "wrist" in helpers else ""
    couplings = [(f"{j}_bisector", j, (0.0, 0.5, 0.0, 0.0, 0.0)) for j in helpers]
    i3 = i2 + "    "
    # the paper's hinges are all mediolateral; the anatomical elbow turns about the reference's
    # own elbow flexion axis (_joint_axes)
    elbow_axis = _joint_axes(geo.pose)[0] if variant == "anatomical" else ""
    if two_hinge_wrist:
        # the proximal carpal row turns through half the wrist angle about the radiocarpal
        # centre; the hand, its child, through the other half about the midcarpal centre: its
        # "wrist" hinge turns the whole angle and "wrist_midcarpal", about the same axis and
        # centre, takes half of it back, so that qpos["wrist"] is the hand's flexion against
        # the forearm (the reference's 50/50 split; with the forearm supinated about the reference's
        # radiocarpal and midcarpal axes, see _joint_axes)
        couplings = [("wrist_bisector", "wrist", (0.0, 0.5, 0.0, 0.0, 0.0)),
                     ("wrist_midcarpal", "wrist", (0.0, -0.5, 0.0, 0.0, 0.0))]
        lo, hi = JOINT_RANGES["wrist"]
        _, rc_axis, mc_axis = _joint_axes(geo.pose)
        row_sites = "\n".join(i3 + x for x in sites["proximal_row"])
        row_wraps = "\n".join(i3 + x for x in carpal_xml)
        hand_open = (
            f'{i2}  <body name="proximal_row" pos="{_fmt(w)}">\n'
            f'{i3}{HELPER_INERTIAL}\n'
            f'{i3}<joint name="wrist_bisector" class="bisector"{rc_axis} '
            f'range="{lo / 2:.12g} {hi / 2:.12g}"/>\n'
            f'{i3}<site name="wrist_centre" class="joint_site"/>\n'
            f'{row_wraps}\n{row_sites}\n'
            f'{i3}<body name="hand" pos="{_fmt(geo.midcarpal)}">\n')
        hand_close = f'{i3}</body>\n{i2}  </body>'
        hand_joints = (f'<joint name="wrist"{mc_axis} range="{rng["wrist"]}"/>\n{i3}  '
                       f'<joint name="wrist_midcarpal" class="bisector"{mc_axis} '
                       f'range="{-hi / 2:.12g} {-lo / 2:.12g}"/>\n{i3}  '
                       f'<site name="midcarpal_centre" class="joint_site"/>')
        hand_indent = i3 + "  "
        wrist_site = ""
    else:
        hand_open = f'{i2}  <body name="hand" pos="{_fmt(w)}">\n'
        hand_close = f'{i2}  </body>'
        hand_joints = f'<joint name="wrist" range="{rng["wrist"]}"/>'
        hand_indent = i2 + "    "
        wrist_site = f'\n{hand_indent}<site name="wrist_centre" class="joint_site"/>'
    # The two-hinge wrist's helpers carry the hand's weight in simulation (the paper's bisector
    # bodies carry nothing): MuJoCo's default soft equality (solref 0.02 s) lets them sag by
    # 0.07 rad under it, so they get the stiffest time constant stable at the 2 ms timestep
    # (two timesteps). Statics sets them exactly and does not see this.
    stiff = ' solref="0.004 1"' if two_hinge_wrist or shoulder_girdle else ""
    frame_block = ('      <site name="shoulder_centre" class="joint_site"/>\n'
                   + segment_sites("frame", "      ") + "\n" + arm_helper)
    arm_pos, arm_girdle_joints, girdle_close = "", "", ""
    if shoulder_girdle:
        girdle = _GirdleChain()
        couplings += [(f"girdle_{c}", "shoulder", (0.0, slope, 0.0, 0.0, 0.0))
                      for c, _axis, slope in girdle.hinges()]
        frame_block, arm_pos, arm_girdle_joints, girdle_close = girdle.xml(
            segment_sites("frame", " " * 12), body_inertial)
    lo, hi = JOINT_RANGES["wrist"]
    slider_xml = []
    for site, pos, direction, coefficients in sliders:
        values = np.polynomial.polynomial.polyval(np.linspace(lo, hi, 281), coefficients)
        slider_xml += [
            f'<body name="{site}_slider" pos="{_fmt(pos)}">',
            f'  {HELPER_INERTIAL}',
            f'  <joint name="{site}_slide" class="bisector" type="slide" axis="{_fmt(direction)}" '
            f'range="{values.min() - 1e-4:.6g} {values.max() + 1e-4:.6g}"/>',
            f'  <site name="{site}" class="path"/>', '</body>']
        couplings.append((f"{site}_slide", "wrist", tuple(coefficients)))
    sites["hand"].extend(slider_xml)
    equalities = "\n".join(
        f'    <joint name="{f}" joint1="{f}" joint2="{d}" polycoef="{" ".join(f"{v:.12g}" for v in c)}"'
        f'{stiff}/>' for f, d, c in couplings)
    h_local = h - hand_origin
    wraps = "\n".join(i2 + "  " + x for x in wrap_xml)
    title = {"anatomical": f"anatomical routing ({forearm} forearm): reference via points, "
                           "elbow wrapping surfaces, two-hinge wrist (radiocarpal and midcarpal)",
             "paper": "paper routing: origin, insertion and one bisector special point per "
                      "crossed joint (Valdmanova & Cechova 2013, Sec. 2.3)"}[variant]
    xml = f"""<!--
  limbsim: three-segment right upper limb (arm, forearm, hand), {title}.
  Written by limbsim/paper_arm/mjcf_writer.py (python -m limbsim.paper_arm.mjcf_writer); do not edit by hand.

  Frames and signs (SI units, radians):
    world: origin at the H-point (mid-point of the hip joint centres); X ventral, Y mediolateral
      (to the body's left: this is a right arm, so +Y points medially), Z cranial.
    shoulder_frame: the fixed frame (thorax and scapula) at the right glenohumeral centre,
      {GH_FROM_H_POINT} m from the H-point (standing; mean of the Rajagopal 2016 and Hamner 2010
      OpenSim full-body models).
    arm, forearm, hand: origin at the proximal joint centre, axes parallel to the world in the
      initial posture (arm hanging, forearm {forearm}: {PALM[forearm]}).
    shoulder, elbow, wrist: hinges about -Y, so a positive angle is flexion (arm and forearm
      forward and up, palmar flexion of the hand). Each angle is relative to the parent segment.
      The anatomical elbow turns about the reference's elbow flexion axis instead, 3.5 deg off -Y,
      and the anatomical wrist with the forearm supinated about the reference's radiocarpal and
      midcarpal flexion axes, within 12 deg of -Y.
  Anatomy: joint centres, masses, muscle strings, via points, wrapping surfaces and Fmax from the
    MoBL-ARMS model, 50th-percentile male (Holzbaur, Murray, Delp 2005, Ann Biomed Eng 33:829-840;
    Saul et al. 2015, Comput Methods Biomech Biomed Engin 18:1445-1458). Its terms of use are
    stated in the README. Centres of mass mid-way along each segment (the paper, Sec. 2.4); the
    reference model's COM positions are kept in <custom> and chosen with com="reference" in
    limbsim.load_model.
  Hand end point: the head of the third metacarpal (MCP3), 0.0815 m from the wrist centre.
  Anatomical wrist: proximal_row turns through half the wrist angle about the radiocarpal
    centre (wrist_bisector), the hand through the other half about the midcarpal centre
    (wrist, minus wrist_midcarpal = half of it); qpos of "wrist" is the hand's flexion.
-->
<mujoco model="limbsim_upper_limb_{variant}">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81" timestep="0.002">
    <flag contact="disable"/>
  </option>
  <size memory="2M"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <custom>
    <numeric name="gh_from_h_point" data="{_fmt(GH_FROM_H_POINT)}"/>
    <numeric name="reference_com_arm" data="{_fmt(ref_com['arm'])}"/>
    <numeric name="reference_com_forearm" data="{_fmt(ref_com['forearm'])}"/>
    <numeric name="reference_com_hand" data="{_fmt(ref_com['hand'])}"/>
{slack_xml}
  </custom>
  <default>
    <joint type="hinge" axis="0 -1 0" limited="true" damping="0.5"/>
    <geom contype="0" conaffinity="0"/>
    <site size="0.003" rgba="0.5 0.5 0.5 1"/>
    <default class="bone">
      <geom type="capsule" size="0.012" rgba="0.85 0.82 0.75 1"/>
    </default>
    <default class="wrap">
      <geom rgba="0.6 0.6 0.9 0.3" group="3"/>
    </default>
    <default class="path">
      <site size="0.002" rgba="0.45 0.45 0.45 1"/>
    </default>
    <default class="side">
      <site size="0.001" rgba="0.2 0.2 0.9 1" group="3"/>
    </default>
    <default class="joint_site">
      <site size="0.006" rgba="0 0 0 1"/>
    </default>
    <default class="bisector">
      <joint damping="0" armature="{HELPER_ARMATURE:g}"/>
    </default>
    <default class="muscle">
      <tendon width="0.0015" rgba="0.55 0.55 0.55 1"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="0.6 -1.5 1.5" dir="-0.3 1 -0.6" directional="true"/>
    <camera name="sagittal" pos="0.25 -2.2 0.3" xyaxes="1 0 0 0 0 1" fovy="32"/>
    <site name="h_point" type="box" size="0.01 0.01 0.01" rgba="0.5 0.5 0.5 1"/>
    <body name="shoulder_frame" pos="{_fmt(GH_FROM_H_POINT)}">
{frame_block}      <body name="arm"{arm_pos}>
        {body_inertial("arm")}
{arm_girdle_joints}        <joint name="shoulder" range="{rng['shoulder']}"/>
        <geom name="arm_bone" class="bone" fromto="0 0 0 {_fmt(e)}"/>
        <site name="arm_com" pos="{_fmt(0.5 * e)}"/>
{wraps}
{segment_sites("arm", i2)}
{elbow_helper}        <body name="forearm" pos="{_fmt(e)}">
          {body_inertial("forearm")}
          <joint name="elbow"{elbow_axis} range="{rng['elbow']}"/>
          <geom name="forearm_bone" class="bone" fromto="0 0 0 {_fmt(w)}"/>
          <site name="elbow_centre" class="joint_site"/>
          <site name="forearm_com" pos="{_fmt(0.5 * w)}"/>
{segment_sites("forearm", i2 + "  ")}
{wrist_helper}{hand_open}{hand_indent}{body_inertial("hand")}
{hand_indent}{hand_joints}
{hand_indent}<geom name="hand_bone" class="bone" fromto="{_fmt(-hand_origin)} {_fmt(h_local)}"/>{wrist_site}
{hand_indent}<site name="hand_com" pos="{_fmt(0.5 * h - hand_origin)}"/>
{hand_indent}<site name="hand_end" pos="{_fmt(h_local)}" size="0.005" rgba="0 0 0 1"/>
{segment_sites("hand", hand_indent)}
{hand_close}
        </body>
      </body>
{girdle_close}    </body>
  </worldbody>
  <equality>
{equalities}
  </equality>
  <tendon>
{chr(10).join(tendon_xml)}
  </tendon>
  <actuator>
{chr(10).join(muscle_xml)}
  </actuator>
</mujoco>
"""
    xml = "\n".join(line for line in xml.splitlines() if line.strip()) + "\n"
    if lengthranges:
        return xml
    return build_mjcf(variant, forearm=forearm, shoulder_girdle=shoulder_girdle, lengthranges=_sweep_lengthranges(xml),
                      tendon_slack=_fit_tendon_slack(xml, geo))


def _fit_tendon_slack(xml: str, geo: _Geometry) -> dict[str, float]:
    """Tendon slack lengths that carry the reference model's fibre lengths over to this routing.

    A string routed differently from the source (straight pieces instead of wrapping, one
    special point instead of several via points) is shorter or longer than the source's by a
    nearly constant amount. To keep the source's fibre lengths (and so its operating range on
    the force-length curve), the tendon slack length is shifted by the mean difference between
    this model's muscle-tendon length and the source's over the usable points of the elbow and
    wrist sweeps (:mod:`limbsim.paper_arm.reference`; the points whose reported moment arm is not
    the slope of the length are kept here: the lengths are what is used; the shoulder sweep is
    left out because the source's shoulder girdle moves there and this model's frame does not):
    ``l_slack = l_slack_source + mean(L_model - L_source)``. The reference curves are the
    supinated forearm's; the neutral-forearm file takes the one neutral reference length, at
    the reference posture (all joints at 0).
    """
    import mujoco

    from limbsim.paper_arm.reference import reference_points

    m, _d, tendon_lengths = _tendon_length_function(xml)
    table = {mus["name"]: float(mus["tendon_slack_length_m"]) for mus in geo.muscles}
    if geo.pose == "neutral":
        # the reference curves are the supinated forearm's; in the neutral pose the one
        # reference length is the reference posture's (all joints at 0)
        at_zero = tendon_lengths((0.0, 0.0, 0.0))
        return {mus["name"]: table[mus["name"]] + float(
            at_zero[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, mus["name"])])
            - float(mus["mtu_length_neutral_m"]) for mus in geo.muscles}
    diffs: dict[str, list[float]] = {}
    for p in reference_points(consistent_only=False):
        if p.joint == "shoulder":
            continue
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, p.muscle)
        diffs.setdefault(p.muscle, []).append(
            float(tendon_lengths(p.joint_angles_rad)[tid]) - p.mtu_length_m)
    return {n: table[n] + float(np.mean(diffs[n])) for n in table}


def _tendon_length_function(xml: str):
    """Compile ``xml``; return (model, data, f) with f(joint angles) -> tendon lengths (m).

    The helper joints follow their joints as the file's joint equalities say (this module
    cannot use
    :mod:`limbsim.paper_arm.model`, which loads the files it writes).
    """
    import mujoco

    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    adr = {j: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in JOINTS}
    helper = []  # (qpos address of the follower, of its joint, polynomial coefficients c0..c4)
    for e in range(m.neq):
        if m.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT:
            helper.append((m.jnt_qposadr[m.eq_obj1id[e]], m.jnt_qposadr[m.eq_obj2id[e]],
                           m.eq_data[e, :POLYCOEF_COUNT].copy()))

    def tendon_lengths(q) -> np.ndarray:
        for j, v in zip(JOINTS, q):
            d.qpos[adr[j]] = v
        for follower, driver, coef in helper:
            d.qpos[follower] = np.polynomial.polynomial.polyval(d.qpos[driver], coef)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        return d.ten_length

    return m, d, tendon_lengths


def _sweep_lengthranges(xml: str) -> dict[str, tuple[float, float]]:
    """Min and max of every tendon length over a grid spanning the joint ranges."""
    import mujoco

    m, d, tendon_lengths = _tendon_length_function(xml)
    grids = [np.linspace(*JOINT_RANGES[j], 13) for j in JOINTS]
    lo = np.full(m.ntendon, np.inf)
    hi = np.full(m.ntendon, -np.inf)
    for a in grids[0]:
        for b in grids[1]:
            for c in grids[2]:
                lengths = tendon_lengths((a, b, c))
                lo = np.minimum(lo, lengths)
                hi = np.maximum(hi, lengths)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, i) for i in range(m.ntendon)]
    return {n: (float(lo[i]), float(hi[i])) for i, n in enumerate(names)}


def main(argv: list[str] | None = None) -> int:
    """Write every MJCF file (:data:`FILES`) into ``mjcf/`` beside the package (or argv[0])."""
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path(__file__).resolve().parents[2] / "mjcf"
    for (variant, forearm, girdle), name in FILES.items():
        path = out / name
        path.write_text(build_mjcf(variant, forearm=forearm, shoulder_girdle=girdle))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
