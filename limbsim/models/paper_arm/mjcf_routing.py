"""The muscle paths of the paper arm's two routings and the surfaces they wrap.

``paper``: origin, one special point per crossed joint on its bisector body, insertion
(:func:`_paper_route`). ``anatomical``: the reference model's via points, the elbow's
wrapping surfaces (:func:`_wrap_geoms`, :func:`_ellipsoid_tip_wraps`) and the carpus's
(:data:`WRIST_ROUTE`, :func:`_carpal_wraps`), and the moving point FPL-P5
(:func:`_moving_point`). :mod:`limbsim.models.paper_arm.mjcf_writer` writes them as MJCF.
"""

from __future__ import annotations

import math

import numpy as np

from limbsim.models.paper_arm.mjcf_geometry import _Geometry, JOINTS, _Point

__all__ = ["BRA_WRAP_RADIUS_M", "ECRL_WRAP_RADIUS_M", "ELBOW_WRAP", "WRIST_ROUTE"]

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
ELLIPSOID_SIDE_CYLINDER = ("ECRL", "FCU")  # see _ellipsoid_tip_wraps
# ECRL's cylinder for the lateral end of the Elbow_PT_ECRL ellipsoid: there the ellipsoid's
# cross-section is an ellipse of semi-axes 8.6 and 11.9 mm, which no circle matches; the radius
# within that range is fitted, as BRA's, to the reference ECRL moment-arm curve over elbow
# flexion 0-130 deg (its consistent points), by RMSE (scan 9-13.4 mm, 0.1 mm near the minimum:
# RMSE / largest error 1.57/3.53 mm at 9 mm, 1.31/3.24 at the cross-section's geometric mean
# 10.1 mm, 1.06/2.47-2.66 over the flat minimum 11.4-11.6 mm, 1.43/4.32 at 13.4 mm).
ECRL_WRAP_RADIUS_M = 0.0115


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
