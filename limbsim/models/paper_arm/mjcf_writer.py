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
    (:func:`limbsim.models.paper_arm.mjcf_routing._ellipsoid_tip_wraps`).

    The elbow turns about the reference's own flexion axis, 3.5° off mediolateral
    (:func:`_joint_axes`). The wrist is the reference's: two hinges, the proximal carpal row
    (``proximal_row``) turning through half the wrist angle about the radiocarpal centre and the
    hand through the other half about the midcarpal centre (the reference splits wrist flexion
    50/50 between its radiocarpal and midcarpal joints). Points of the reference's proximal_row
    body sit on the carpal row, those of its hand body on the hand, whose origin is the
    midcarpal centre. Strings the reference threads through a torus on the carpal row (a ring
    MuJoCo cannot model) pass via points at the reference path's tangent points on it; the
    finger flexors and FPL pass a cylinder standing for the reference's carpal ellipsoid
    (:data:`~limbsim.models.paper_arm.mjcf_routing.WRIST_ROUTE`). FPL-P5, the reference's moving path
    point, rides a slide joint of the hand that follows the wrist through a joint-equality
    quartic through the reference's samples (forearm supinated;
    :func:`~limbsim.models.paper_arm.mjcf_routing._moving_point`); with the forearm neutral it sits on
    the carpal row. The reference's finger wrap cylinders lie between points fixed on the hand:
    they change a path's length by a constant only (taken up by the fitted tendon slack length)
    and are left out.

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

Run ``python -m limbsim.models.paper_arm.mjcf_writer`` to rewrite both files in ``mjcf/``; a test checks that the
committed files equal what this module writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from limbsim.models.paper_arm.data import read_table
from limbsim.models.paper_arm.mjcf_geometry import (_fmt, FOREARM_POSES, _Geometry, JOINT_RANGES, JOINTS,
                                             _Point, SEGMENTS)
from limbsim.models.paper_arm.mjcf_routing import (_anatomical_route, _carpal_wraps, _moving_point,
                                            _paper_route, _wrap_geoms)
from limbsim.models.paper_arm.mjcf_tendons import _fit_tendon_slack, _sweep_lengthranges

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

SIDE_SITE_OFFSET_M = 0.01  # side sites lie this far outside their wrap surface
CARPAL_SIDE_SITE_OFFSET_M = 0.005  # the same for the carpal cylinders
CARPAL_CYLINDER_HALF_LENGTH_M = 0.03
PALM = {"supinated": "palm forward", "neutral": "palm to the body"}
WRAP_CYLINDER_HALF_LENGTH_M = 0.05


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
            first pass fits them (see :func:`limbsim.models.paper_arm.mjcf_tendons._fit_tendon_slack`).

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
  Written by limbsim/models/paper_arm/mjcf_writer.py (python -m limbsim.models.paper_arm.mjcf_writer); do not edit by hand.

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


def main(argv: list[str] | None = None) -> int:
    """Write every MJCF file (:data:`FILES`) into ``mjcf/`` beside the package (or argv[0])."""
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path(__file__).resolve().parents[3] / "mjcf"
    for (variant, forearm, girdle), name in FILES.items():
        path = out / name
        path.write_text(build_mjcf(variant, forearm=forearm, shoulder_girdle=girdle))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
