"""Tests of limbsim.statics.mechanics: closed-form moment arms and torques, then the real model.

Order: analytic cases on small inline MJCF models (a string over one hinge, a string through a
bisector special point, a string wrapping a cylinder, gravity and loads on a two-link chain and
on a collinear chain), then properties of the real model (moment arms against finite
differences of tendon length, gravity against a hand formula, loads against r x F, the paper's
system against ``R F = required``).

Conventions under test (the module docstring of limbsim.statics.mechanics): hinges about -Y, positive
angle = flexion; moment arm ``r = -dL/dq`` (a flexor has r > 0); torques positive = acting to
flex; ``R F + load + gravity = 0``.
"""

from __future__ import annotations

import csv
import itertools
import math
from importlib import resources

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from limbsim.statics.engine import compute_statics
from limbsim.models.paper_arm.model import BALANCED_BY_DEFAULT
from limbsim.statics.mechanics import (BodyMoment, PointLoad, StaticsSolver,
                               body_moment_torque, dense_tendon_jacobian,
                               downward_load, gravity_torque, moment_arm_matrix,
                               point_load_torque)
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import JOINT_NAMES, load_model

# Tolerances, each with its reason.
GEOMETRY_ATOL_M = 1e-9  # closed-form lengths and moment arms of ~0.1 m strings: MuJoCo and the
                        # closed forms agree to a few ulps (~1e-16 m); 1e-9 m leaves room for
                        # acos/sqrt conditioning and still catches any 1-um geometry error
TORQUE_ATOL_NM = 1e-10  # torques of ~1-30 N·m from sums of a dozen products: ~1e-14 N·m of
                        # roundoff; 1e-10 N·m is far below any physical error (1 um x 1 N)
EXACT_ZERO_ATOL = 1e-12  # collinear chain: every lever arm is 0 up to the ~1e-17 m of cos(0)
FD_STEP_RAD = 1e-5  # central difference of ten_length. Truncation h^2 |L'''| / 6 with
                    # |L'''| < 0.2 m/rad^3 on this model: < 1e-11 m. Roundoff ~ 4 ulp x L / h
                    # with L < 0.6 m: ~5e-11 m. 1e-5 balances the two (1e-6 gives 2.5e-10 m).
FD_ATOL_M = 1e-9  # ~20x the measured worst FD error (4e-11 m) over the grid below; a wrong
                  # chain-rule factor (bisector 0.5) or a wrong sign errs by millimetres
SOLVE_ATOL_NM = 1e-8  # residual of a least-squares F (~100 N, moment arms ~0.05 m, <= 3 rows):
                      # ~cond x eps x |R| |F| ~ 1e-12 N·m; 1e-8 is generous and still exact
G = 9.81  # m/s^2, the gravity of every model here (checked against m.opt.gravity)
AXIS = np.array([0.0, -1.0, 0.0])  # every hinge axis, world frame (rotations about Y keep it)
GRID_PER_JOINT = 6  # postures per joint range for the real-model grids (endpoints included)


# --- helpers shared by the analytic cases -----------------------------------------------------


def _rot_minus_y(phi: float) -> np.ndarray:
    """Rotation by phi about -Y: a flexion by phi (x' = x cos - z sin, z' = x sin + z cos)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _chord(p: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """Length |p - q| and its derivative with respect to the angle between p and q about Y.

    Law of cosines with p, q relative to a hinge on the Y axis: in the xz plane p and q lie at
    radii rho_p, rho_q and polar angles alpha_p, alpha_q (a rotation about -Y by theta adds
    theta to alpha); dy is their offset along Y. Then
    L^2 = rho_p^2 + rho_q^2 - 2 rho_p rho_q cos(alpha_q - alpha_p) + dy^2 and
    dL/d(alpha_q - alpha_p) = rho_p rho_q sin(alpha_q - alpha_p) / L.
    """
    rho_p, rho_q = math.hypot(p[0], p[2]), math.hypot(q[0], q[2])
    delta = math.atan2(q[2], q[0]) - math.atan2(p[2], p[0])
    dy = q[1] - p[1]
    length = math.sqrt(rho_p**2 + rho_q**2 - 2 * rho_p * rho_q * math.cos(delta) + dy**2)
    return length, rho_p * rho_q * math.sin(delta) / length


def _compile(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # statics: no equality
    return m, mujoco.MjData(m)


def _posture(m: mujoco.MjModel, d: mujoco.MjData, qpos) -> None:
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)


# --- (a) one hinge ----------------------------------------------------------------------------

# link1 is fixed to the world; link2 turns about -Y through the world origin. The origin site is
# anterior (+X) above the joint, the insertion anterior below it, offset in Y so the string is
# not planar: a flexor.
ORIGIN = np.array([0.03, 0.01, 0.15])
INSERTION = np.array([0.02, -0.01, -0.05])
ONE_HINGE_XML = f"""
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1">
      <site name="origin" pos="{ORIGIN[0]} {ORIGIN[1]} {ORIGIN[2]}"/>
      <body name="link2">
        <inertial pos="0 0 -0.1" mass="1" diaginertia="0.01 0.01 0.001"/>
        <joint name="hinge" type="hinge" axis="0 -1 0"/>
        <site name="insertion" pos="{INSERTION[0]} {INSERTION[1]} {INSERTION[2]}"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="string"><site site="origin"/><site site="insertion"/></spatial>
  </tendon>
</mujoco>
"""
HINGE_GRID = np.linspace(-1.5, 2.5, 41)  # rad, beyond any anatomical range on both sides


def test_one_hinge_length_and_moment_arm_match_the_law_of_cosines() -> None:
    m, d = _compile(ONE_HINGE_XML)
    coupling = np.ones((1, 1))
    for theta in HINGE_GRID:
        _posture(m, d, [theta])
        length, dl_ddelta = _chord(ORIGIN, _rot_minus_y(theta) @ INSERTION)
        r = moment_arm_matrix(m, d, coupling)
        assert r.shape == (1, 1)
        assert d.ten_length[0] == pytest.approx(length, abs=GEOMETRY_ATOL_M)
        assert r[0, 0] == pytest.approx(-dl_ddelta, abs=GEOMETRY_ATOL_M)  # r = -dL/dtheta


def test_an_anterior_string_is_a_flexor() -> None:
    """Sign convention: flexion shortens an anterior string, so its moment arm is positive.

    The string stays anterior while the insertion's polar angle is within (-180, 0) deg of the
    origin's: theta in (-0.58, 2.56) rad for these points.
    """
    m, d = _compile(ONE_HINGE_XML)
    for theta in np.linspace(-0.4, 2.4, 15):
        _posture(m, d, [theta])
        assert moment_arm_matrix(m, d, np.ones((1, 1)))[0, 0] > 0.0


def test_dense_tendon_jacobian_fills_a_given_buffer() -> None:
    m, d = _compile(ONE_HINGE_XML)
    _posture(m, d, [0.7])
    out = np.full((1, 1), np.nan)
    res = dense_tendon_jacobian(m, d, out)
    assert res is out
    assert out[0, 0] == pytest.approx(_chord(ORIGIN, _rot_minus_y(0.7) @ INSERTION)[1],
                                      abs=GEOMETRY_ATOL_M)


# --- (b) a bisector special point -------------------------------------------------------------

# A helper body at the joint centre, child of link1, whose hinge is held at half the joint angle
# (statics: we set it); its site is the paper's special point on the joint plane z = 0.
SPECIAL = np.array([0.025, 0.004, 0.0])
BISECTOR_XML = f"""
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1">
      <site name="origin" pos="{ORIGIN[0]} {ORIGIN[1]} {ORIGIN[2]}"/>
      <body name="link2">
        <inertial pos="0 0 -0.1" mass="1" diaginertia="0.01 0.01 0.001"/>
        <joint name="hinge" type="hinge" axis="0 -1 0"/>
        <site name="insertion" pos="{INSERTION[0]} {INSERTION[1]} {INSERTION[2]}"/>
      </body>
      <body name="bisector">
        <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
        <joint name="hinge_bisector" type="hinge" axis="0 -1 0"/>
        <site name="special" pos="{SPECIAL[0]} {SPECIAL[1]} {SPECIAL[2]}"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="string">
      <site site="origin"/><site site="special"/><site site="insertion"/>
    </spatial>
  </tendon>
</mujoco>
"""


def test_bisector_string_has_the_closed_form_total_derivative() -> None:
    """L = |o - s(theta/2)| + |s(theta/2) - i(theta)|; each chord's angle grows at rate 1/2."""
    m, d = _compile(BISECTOR_XML)
    hinge = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hinge")
    helper = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hinge_bisector")
    assert (m.jnt_dofadr[hinge], m.jnt_dofadr[helper]) == (0, 1)  # body order: link2 first
    coupling = np.array([[1.0], [0.5]])  # qvel = coupling @ theta_dot
    for theta in HINGE_GRID:
        _posture(m, d, coupling @ [theta])
        s = _rot_minus_y(theta / 2) @ SPECIAL
        i = _rot_minus_y(theta) @ INSERTION
        l1, d1 = _chord(ORIGIN, s)  # angle between o and s grows at theta/2
        l2, d2 = _chord(s, i)  # angle between s and i grows at theta - theta/2
        r = moment_arm_matrix(m, d, coupling)
        assert d.ten_length[0] == pytest.approx(l1 + l2, abs=GEOMETRY_ATOL_M)
        assert r[0, 0] == pytest.approx(-(0.5 * d1 + 0.5 * d2), abs=GEOMETRY_ATOL_M)


def test_bisector_columns_are_the_partial_derivatives() -> None:
    """Column by column: the joint alone moves i (only the chord s-i changes); the helper alone
    moves s (chord o-s lengthens at the rate chord s-i shortens). The total is joint + helper/2."""
    m, d = _compile(BISECTOR_XML)
    for theta in HINGE_GRID[::5]:
        _posture(m, d, [theta, theta / 2])
        s = _rot_minus_y(theta / 2) @ SPECIAL
        _, d1 = _chord(ORIGIN, s)
        _, d2 = _chord(s, _rot_minus_y(theta) @ INSERTION)
        partial = moment_arm_matrix(m, d, np.eye(2))  # (2 dofs, 1 tendon)
        assert partial[0, 0] == pytest.approx(-d2, abs=GEOMETRY_ATOL_M)
        assert partial[1, 0] == pytest.approx(-(d1 - d2), abs=GEOMETRY_ATOL_M)


# --- (c) wrapping a cylinder centred on the joint axis ------------------------------------------

WRAP_RADIUS = 0.02  # m
WRAP_L1 = 0.10  # m, origin straight above the joint on link1
WRAP_L2 = 0.12  # m, insertion straight below it on link2 at theta = 0
SIDE_OFFSET = 0.01  # m, side site this far outside the cylinder


def _wrap_xml(side: int) -> str:
    return f"""
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1">
      <geom name="bone" type="cylinder" fromto="0 -0.05 0 0 0.05 0" size="{WRAP_RADIUS}"
            contype="0" conaffinity="0"/>
      <site name="side" pos="{side * (WRAP_RADIUS + SIDE_OFFSET)} 0 0"/>
      <site name="origin" pos="0 0 {WRAP_L1}"/>
      <body name="link2">
        <inertial pos="0 0 -0.06" mass="1" diaginertia="0.01 0.01 0.001"/>
        <joint name="hinge" type="hinge" axis="0 -1 0"/>
        <site name="insertion" pos="0 0 {-WRAP_L2}"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="string">
      <site site="origin"/><geom geom="bone" sidesite="side"/><site site="insertion"/>
    </spatial>
  </tendon>
</mujoco>
"""


def _straight_path_clearance(o: np.ndarray, i: np.ndarray, side: int) -> tuple[float, float]:
    """Distance of segment o-i (xz plane) from the axis, and the side it passes (+1 = side site)."""
    a, b = o[[0, 2]], i[[0, 2]]
    t = float(np.clip(-(a @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0))
    nearest = a + t * (b - a)
    return float(np.linalg.norm(nearest)), float(np.sign(nearest[0] * side))


def _wraps(o: np.ndarray, i: np.ndarray, side: int) -> bool:
    """MuJoCo's rule for a side site outside the cylinder (engine_util_misc.c, wrap_circle):
    the string wraps when its straight path would cut the cylinder or pass it on the side
    *away from* the side site, i.e. the side site says where the string must stay; it runs
    straight when it clears the cylinder on the side-site's side."""
    dist, which = _straight_path_clearance(o, i, side)
    return dist < WRAP_RADIUS or which < 0


# theta where the wrapped string's tangent segments would cross (~ +-1.6 rad here): MuJoCo then
# drops the wrap, a length jump; the grid stops short of it.
WRAP_GRID = np.linspace(-1.5, 1.4, 59)
WRAP_TRANSITION_MARGIN_M = 1e-4  # skip angles whose straight path grazes the cylinder


@pytest.mark.parametrize("side", [+1, -1], ids=["anterior_side", "posterior_side"])
def test_cylinder_wrap_moment_arm_is_the_radius(side: int) -> None:
    """Wrapped: L = sqrt(L1^2-R^2) + sqrt(L2^2-R^2) + R (pi - side theta - acos(R/L1) - acos(R/L2)),
    so r = -dL/dtheta = side R exactly. Straight: the law of cosines."""
    m, d = _compile(_wrap_xml(side))
    coupling = np.ones((1, 1))
    o = np.array([0.0, 0.0, WRAP_L1])
    n_wrapped = n_straight = 0
    for theta in side * WRAP_GRID:
        i = _rot_minus_y(theta) @ np.array([0.0, 0.0, -WRAP_L2])
        if abs(_straight_path_clearance(o, i, side)[0] - WRAP_RADIUS) < WRAP_TRANSITION_MARGIN_M:
            continue
        _posture(m, d, [theta])
        r = moment_arm_matrix(m, d, coupling)[0, 0]
        if _wraps(o, i, side):
            n_wrapped += 1
            assert d.ten_wrapnum[0] == 4, theta  # origin, two tangent points, insertion
            arc = (math.pi - side * theta - math.acos(WRAP_RADIUS / WRAP_L1)
                   - math.acos(WRAP_RADIUS / WRAP_L2))
            length = (math.sqrt(WRAP_L1**2 - WRAP_RADIUS**2)
                      + math.sqrt(WRAP_L2**2 - WRAP_RADIUS**2) + WRAP_RADIUS * arc)
            assert d.ten_length[0] == pytest.approx(length, abs=GEOMETRY_ATOL_M), theta
            assert r == pytest.approx(side * WRAP_RADIUS, abs=GEOMETRY_ATOL_M), theta
        else:
            n_straight += 1
            assert d.ten_wrapnum[0] == 2, theta
            length, dl = _chord(o, i)
            assert d.ten_length[0] == pytest.approx(length, abs=GEOMETRY_ATOL_M), theta
            assert r == pytest.approx(-dl, abs=GEOMETRY_ATOL_M), theta
    assert n_wrapped > 20 and n_straight > 10  # both regimes were exercised


# --- gravity, point loads and body moments on a two-link chain ----------------------------------

# Two moving links, hinges at different points, COMs and the load site off the link axes in X
# and Y so that every lever arm is non-trivial.
TWO_LINK_XML = """
<mujoco>
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base" pos="0.1 0.2 1.0">
      <body name="upper">
        <inertial pos="0.01 0.02 -0.15" mass="2" diaginertia="0.02 0.02 0.002"/>
        <joint name="j1" type="hinge" axis="0 -1 0"/>
        <site name="mid" pos="0.005 0 -0.1"/>
        <body name="lower" pos="0.006 0.01 -0.3">
          <inertial pos="-0.004 -0.03 -0.12" mass="1.5" diaginertia="0.01 0.01 0.001"/>
          <joint name="j2" type="hinge" axis="0 -1 0"/>
          <site name="tip" pos="0.01 -0.02 -0.25"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
TWO_LINK = {  # body: (parent joint index, mass, COM in body frame, body pos in parent frame)
    "upper": (0, 2.0, np.array([0.01, 0.02, -0.15]), np.array([0.0, 0.0, 0.0])),
    "lower": (1, 1.5, np.array([-0.004, -0.03, -0.12]), np.array([0.006, 0.01, -0.3])),
}
TWO_LINK_POSTURES = [(0.0, 0.0), (0.4, 0.9), (-0.7, 1.8), (2.5, -0.3)]


def _two_link_frames(q) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Joint centres and rotations of upper and lower, by hand."""
    base = np.array([0.1, 0.2, 1.0])
    r1 = _rot_minus_y(q[0])
    p2 = base + r1 @ TWO_LINK["lower"][3]
    return [base, p2], [r1, r1 @ _rot_minus_y(q[1])]


@pytest.mark.parametrize("q", TWO_LINK_POSTURES)
def test_two_link_gravity_matches_the_hand_formula(q) -> None:
    """tau_k = sum over links distal of k of ((c - p_k) x m g) . (-Y) = -g sum m (x_c - x_k)."""
    m, d = _compile(TWO_LINK_XML)
    assert np.allclose(m.opt.gravity, [0.0, 0.0, -G])
    d.qpos[:] = q
    tau = gravity_torque(m, d, np.eye(2))
    centres, rots = _two_link_frames(q)
    coms = [centres[k] + rots[k] @ TWO_LINK[b][2] for k, b in enumerate(("upper", "lower"))]
    masses = [TWO_LINK["upper"][1], TWO_LINK["lower"][1]]
    expected = [-G * sum(masses[b] * (coms[b][0] - centres[k][0]) for b in range(k, 2))
                for k in range(2)]
    np.testing.assert_allclose(tau, expected, rtol=0, atol=TORQUE_ATOL_NM)


def test_gravity_sign_a_flexed_limb_is_pulled_back() -> None:
    """Sign convention: gravity extends a link held forward (negative) and flexes one held back."""
    m, d = _compile(TWO_LINK_XML)
    d.qpos[:] = [1.0, 0.0]
    assert gravity_torque(m, d, np.eye(2))[0] < 0
    d.qpos[:] = [-1.0, 0.0]
    assert gravity_torque(m, d, np.eye(2))[0] > 0


def test_gravity_torque_ignores_stale_velocity_and_acceleration() -> None:
    """Statics: qvel and qacc left by a simulation step must not enter the gravity torque."""
    m, d = _compile(TWO_LINK_XML)
    d.qpos[:] = [0.4, 0.9]
    reference = gravity_torque(m, d, np.eye(2)).copy()
    d.qvel[:] = [3.0, -2.0]
    d.qacc[:] = [10.0, 5.0]
    np.testing.assert_allclose(gravity_torque(m, d, np.eye(2)), reference, rtol=0,
                               atol=TORQUE_ATOL_NM)


@pytest.mark.parametrize("q", TWO_LINK_POSTURES)
@pytest.mark.parametrize("site, body_index", [("tip", 1), ("mid", 0)])
def test_two_link_point_load_is_r_cross_f(q, site: str, body_index: int) -> None:
    m, d = _compile(TWO_LINK_XML)
    _posture(m, d, q)
    force = np.array([12.0, -5.0, -30.0])
    tau = point_load_torque(m, d, np.eye(2), mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site),
                            force)
    centres, rots = _two_link_frames(q)
    local = {"tip": np.array([0.01, -0.02, -0.25]), "mid": np.array([0.005, 0.0, -0.1])}[site]
    p = centres[body_index] + rots[body_index] @ local
    expected = [np.cross(p - centres[k], force) @ AXIS if k <= body_index else 0.0
                for k in range(2)]
    np.testing.assert_allclose(tau, expected, rtol=0, atol=TORQUE_ATOL_NM)


@pytest.mark.parametrize("body, expected_joints", [("lower", [1, 1]), ("upper", [1, 0])])
def test_body_moment_projects_on_the_axes_of_the_joints_it_follows(body, expected_joints) -> None:
    m, d = _compile(TWO_LINK_XML)
    _posture(m, d, [0.4, 0.9])
    moment = np.array([0.3, -2.0, 0.5])  # only the Y component acts on hinges about -Y
    tau = body_moment_torque(m, d, np.eye(2), mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body),
                             moment)
    np.testing.assert_allclose(tau, 2.0 * np.array(expected_joints), rtol=0, atol=TORQUE_ATOL_NM)


# --- a collinear chain: no lever arms, no torques ---------------------------------------------

COLLINEAR_XML = """
<mujoco>
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="arm" pos="0 0 1">
      <inertial pos="0 0 -0.15" mass="2" diaginertia="0.02 0.02 0.002"/>
      <joint name="shoulder" type="hinge" axis="0 -1 0"/>
      <body name="forearm" pos="0 0 -0.3">
        <inertial pos="0 0 -0.12" mass="1.3" diaginertia="0.01 0.01 0.001"/>
        <joint name="elbow" type="hinge" axis="0 -1 0"/>
        <body name="hand" pos="0 0 -0.25">
          <inertial pos="0 0 -0.04" mass="0.6" diaginertia="0.001 0.001 0.0001"/>
          <joint name="wrist" type="hinge" axis="0 -1 0"/>
          <site name="hand_end" pos="0 0 -0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_collinear_hanging_chain_has_zero_gravity_and_load_torque() -> None:
    m, d = _compile(COLLINEAR_XML)
    d.qpos[:] = 0.0
    tau_g = gravity_torque(m, d, np.eye(3))
    tau_f = point_load_torque(m, d, np.eye(3), 0, np.array([0.0, 0.0, -30.0]))
    np.testing.assert_allclose(tau_g, 0.0, rtol=0, atol=EXACT_ZERO_ATOL)
    np.testing.assert_allclose(tau_f, 0.0, rtol=0, atol=EXACT_ZERO_ATOL)
    # and the same chain held horizontal is loaded: the zero above is not vacuous
    d.qpos[:] = [math.pi / 2, 0.0, 0.0]
    assert np.all(gravity_torque(m, d, np.eye(3)) < -0.1)  # hand: 0.6 kg x g x 0.04 m


# --- the real model -----------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["anatomical", "paper"])
def model(request) -> Model:
    return load_model(request.param)


_PAPER_MODEL = load_model("paper")  # for tests that need one variant only
_ANATOMICAL_MODEL = load_model("anatomical")


def _posture_grid(model: Model, n: int = GRID_PER_JOINT) -> list[np.ndarray]:
    axes = [np.linspace(lo, hi, n) for lo, hi in model.joint_ranges_rad]
    return [np.array(q) for q in itertools.product(*axes)]


def _lengths(model: Model, d: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    """Tendon lengths (K,) m with the bisectors at half angle; no range check (FD steps out)."""
    m = model.mj_model
    d.qpos[:] = model.qpos_of(q)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_tendon(m, d)
    return d.ten_length.copy()


def test_real_moment_arms_match_finite_differences_of_length(model: Model) -> None:
    """r = -dL/dq, total derivative: each step moves a joint and (via qpos) its bisector."""
    solver = StaticsSolver(model)
    d = mujoco.MjData(model.mj_model)
    worst = 0.0
    for q in _posture_grid(model):
        r = solver.compute(q).moment_arms_m
        for k in range(3):
            e = np.zeros(3)
            e[k] = FD_STEP_RAD
            fd = -(_lengths(model, d, q + e) - _lengths(model, d, q - e)) / (2 * FD_STEP_RAD)
            worst = max(worst, float(np.max(np.abs(fd - r[k]))))
    assert worst < FD_ATOL_M


def _crossed_joints() -> dict[str, set[str]]:
    text = resources.files("limbsim.models.paper_arm.data").joinpath("muscles.csv").read_text()
    rows = csv.DictReader(ln for ln in text.splitlines() if ln and not ln.startswith("#"))
    return {r["name"]: set(r["joints_crossed"].split(";")) for r in rows}


NOT_CROSSED_ATOL_M = 1e-15  # both ends move together: ten_J's column is a difference of equal
                            # point Jacobians (~0.3 m), zero up to roundoff (4e-19 m seen)


def test_moment_arms_vanish_about_joints_not_crossed(model: Model) -> None:
    crossed = _crossed_joints()
    solver = StaticsSolver(model)
    seen = np.zeros((3, model.n_muscles), dtype=bool)
    for q in _posture_grid(model, 4):
        r = solver.compute(q).moment_arms_m
        for k, joint in enumerate(JOINT_NAMES):
            for j, name in enumerate(model.muscle_names):
                if joint not in crossed[name]:
                    assert abs(r[k, j]) < NOT_CROSSED_ATOL_M, (name, joint, q)
        seen |= np.abs(r) > 1e-4  # m: a tenth of a millimetre
    for k, joint in enumerate(JOINT_NAMES):
        for j, name in enumerate(model.muscle_names):
            if joint in crossed[name]:
                assert seen[k, j], f"{name} never acts about the {joint} it crosses"


# (muscle, joint, +1 flexor / -1 extensor) from anatomy; checked with the forearm horizontal
FUNCTIONAL_SIGNS = [("BIClong", "elbow", +1), ("BRA", "elbow", +1), ("BRD", "elbow", +1),
                    ("PT", "elbow", +1), ("TRIlong", "elbow", -1), ("TRIlat", "elbow", -1),
                    ("ANC", "elbow", -1), ("FCR", "wrist", +1), ("FCU", "wrist", +1),
                    ("FDSM", "wrist", +1), ("ECRB", "wrist", -1), ("ECU", "wrist", -1),
                    ("EDCM", "wrist", -1)]
MIN_FUNCTIONAL_MOMENT_ARM_M = 0.004  # every one of these is >= 5 mm in MoBL-ARMS at this posture
# The paper's literal construction (one special point where the initial-posture straight line
# crosses the joint plane) puts these muscles' points on the wrong side of the joint centre with
# the MoBL-ARMS attachments, so their moment arms have the wrong sign (measured at this posture:
# BRA -1.8 mm, BRD -6.3 mm, PT -1.7 mm, EDCM +44.7 mm, ECU +1.1 mm).
PAPER_WRONG_SIGN = {"BRA", "BRD", "PT", "EDCM", "ECU"}


def _functional_cases():
    for variant in ("anatomical", "paper"):
        for muscle, joint, sign in FUNCTIONAL_SIGNS:
            marks = ()
            if variant == "paper" and muscle in PAPER_WRONG_SIGN:
                marks = pytest.mark.xfail(strict=True, reason=(
                    "paper routing with MoBL-ARMS attachments gives the wrong sign; see "
                    "PAPER_WRONG_SIGN"))
            yield pytest.param(variant, muscle, joint, sign, marks=marks,
                               id=f"{variant}-{muscle}-{joint}")


@pytest.mark.parametrize("variant, muscle, joint, sign", list(_functional_cases()))
def test_flexors_and_extensors_have_the_documented_sign(variant: str, muscle: str, joint: str,
                                                        sign: int) -> None:
    """Sign convention on the real model: a flexor has a positive moment arm."""
    model = _PAPER_MODEL if variant == "paper" else _ANATOMICAL_MODEL
    st_ = compute_statics(model, [0.0, math.pi / 2, 0.0])
    threshold = MIN_FUNCTIONAL_MOMENT_ARM_M if variant == "anatomical" else 0.0
    assert sign * st_.moment_arm(muscle, joint) > threshold


LENGTH_SWEEP_SAMPLES = 401  # per joint range: steps of <= 0.011 rad
MAX_MOMENT_ARM_M = 0.1  # no muscle of the arm has a moment arm above 10 cm (largest here: BRD,
                        # 8 cm): a length step larger than this x the angle step is a jump


def test_lengths_are_continuous_over_the_joint_ranges(model: Model) -> None:
    """No wrap flips: MuJoCo drops a wrap when the tangent segments would cross, a jump in L."""
    d = mujoco.MjData(model.mj_model)
    ranges = model.joint_ranges_rad
    for k in range(3):
        fine = np.linspace(*ranges[k], LENGTH_SWEEP_SAMPLES)
        others = [j for j in range(3) if j != k]
        for a, b in itertools.product(*(np.linspace(*ranges[j], 3) for j in others)):
            q = np.zeros(3)
            q[others[0]], q[others[1]] = a, b
            lengths = []
            for x in fine:
                q[k] = x
                lengths.append(_lengths(model, d, q))
            steps = np.abs(np.diff(np.array(lengths), axis=0))
            assert steps.max() < MAX_MOMENT_ARM_M * (fine[1] - fine[0]), (k, a, b)


def test_low_level_moment_arms_equal_the_solver(model: Model) -> None:
    q = np.array([0.3, 1.2, -0.4])
    st_ = StaticsSolver(model).compute(q)  # the engine's mj_inverse path, on the full model
    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = model.qpos_of(q)
    mujoco.mj_forward(m, d)
    np.testing.assert_array_equal(moment_arm_matrix(m, d, model.coupling_at(q)), st_.moment_arms_m)
    np.testing.assert_array_equal(d.ten_length, st_.mtu_length_m)
    assert st_.moment_arms_m.shape == (3, model.n_muscles)


def test_solver_results_do_not_depend_on_earlier_postures(model: Model) -> None:
    solver = StaticsSolver(model)
    q1, q2 = [0.3, 1.2, -0.4], [2.0, 0.1, 0.7]
    first = solver.compute(q1, [downward_load(20.0)])
    solver.compute(q2, [BodyMoment("hand", (0.0, 1.0, 0.0))])
    again = solver.compute(q1, [downward_load(20.0)])
    for field in ("moment_arms_m", "gravity_torque_Nm", "load_torque_Nm", "mtu_length_m"):
        np.testing.assert_array_equal(getattr(first, field), getattr(again, field))


# --- gravity and loads on the real model, by hand ---------------------------------------------


def _axis_rotation(axis: np.ndarray, phi: float) -> np.ndarray:
    """Rotation by phi about a unit axis (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(phi) * k + (1.0 - math.cos(phi)) * k @ k


def _hand_kinematics(m: mujoco.MjModel, qpos: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World origin (nbody, 3) and rotation (nbody, 3, 3) of every body, and world axis and
    anchor (njnt, 3) of every hinge, from body_pos and the hinges' rotations in order about
    their body-fixed axes (a slide moves its body along its axis), without MuJoCo's
    kinematics. Joint centres are body origins."""
    assert np.allclose(m.body_quat, [1.0, 0.0, 0.0, 0.0])  # frames parallel to the world
    assert np.allclose(m.jnt_pos, 0.0)
    pos = np.zeros((m.nbody, 3))
    rot = np.tile(np.eye(3), (m.nbody, 1, 1))
    axes = np.zeros((m.njnt, 3))
    anchors = np.zeros((m.njnt, 3))
    for b in range(1, m.nbody):  # MuJoCo orders parents before children
        p = m.body_parentid[b]
        pos[b] = pos[p] + rot[p] @ m.body_pos[b]
        r = rot[p]
        for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
            a = m.jnt_axis[j] / np.linalg.norm(m.jnt_axis[j])
            axes[j], anchors[j] = r @ a, pos[b]
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:  # FPL's slide moves its body
                pos[b] = pos[b] + r @ a * qpos[m.jnt_qposadr[j]]
            else:
                r = r @ _axis_rotation(a, qpos[m.jnt_qposadr[j]])
        rot[b] = r
    return pos, rot, axes, anchors


def _subtree(m: mujoco.MjModel, root: int) -> list[int]:
    out = []
    for b in range(m.nbody):
        a = b
        while a not in (0, root):
            a = m.body_parentid[a]
        if a == root:
            out.append(b)
    return out


def _joint_body(model: Model, joint: str) -> int:
    m = model.mj_model
    return int(m.jnt_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)])


def _hand_gravity(model: Model, q) -> np.ndarray:
    """tau = C(q)^T tau_dof, tau_dof[j] = sum over every body moved by hinge j of
    ((x_COM - anchor_j) x m g) . axis_j, by slide j of m g . axis_j (the helpers' 1e-6 kg
    included)."""
    m = model.mj_model
    pos, rot, axes, anchors = _hand_kinematics(m, model.qpos_of(np.asarray(q, dtype=float)))
    com = pos + np.einsum("bij,bj->bi", rot, m.body_ipos)
    per_dof = np.zeros(m.nv)
    for j in range(m.njnt):
        for b in _subtree(m, m.jnt_bodyid[j]):
            weight = np.array([0.0, 0.0, -G * m.body_mass[b]])
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:  # FPL's slide: force . axis
                per_dof[m.jnt_dofadr[j]] += weight @ axes[j]
            else:
                per_dof[m.jnt_dofadr[j]] += np.cross(com[b] - anchors[j], weight) @ axes[j]
    return model.coupling_at(np.asarray(q, dtype=float)).T @ per_dof


REAL_POSTURES = [(0.0, 0.0, 0.0), (0.0, math.pi / 2, 0.0), (math.pi / 2, 0.0, 0.0),
                 (0.3, 1.2, -0.4), (-0.9, 2.5, 1.2), (3.0, 0.2, -1.1)]


@pytest.mark.parametrize("q", REAL_POSTURES)
def test_real_gravity_matches_the_hand_formula(model: Model, q) -> None:
    assert np.allclose(model.mj_model.opt.gravity, [0.0, 0.0, -G])
    st_ = compute_statics(model, q)
    np.testing.assert_allclose(st_.gravity_torque_Nm, _hand_gravity(model, q), rtol=0,
                               atol=TORQUE_ATOL_NM)


def test_forearm_and_hand_horizontal_hold_their_weight_times_lever(model: Model) -> None:
    """Paper position 3: the elbow carries about (m_f l_f/2 + m_h (l_f + l_h/2)) g; loose check of
    magnitude and sign against the segment masses and lengths (30% for off-axis offsets)."""
    m = model.mj_model
    st_ = compute_statics(model, [0.0, math.pi / 2, 0.0])
    mass = {s: m.body_mass[model.body_id(s)] for s in ("forearm", "hand")}
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)  # initial posture
    site = lambda n: d.site_xpos[model.site_id(n)]  # noqa: E731
    lf = np.linalg.norm(site("wrist_centre") - site("elbow_centre"))
    lh = np.linalg.norm(site("hand_end") - site("wrist_centre"))
    lever_moment = G * (mass["forearm"] * lf / 2 + mass["hand"] * (lf + lh / 2))
    assert -st_.gravity_torque_Nm[1] == pytest.approx(lever_moment, rel=0.3)


HANGING_MAX_OFFSET_M = 0.015  # in the initial posture every joint centre, COM and the hand end
                              # lie within 15 mm of the vertical through the shoulder (MoBL-ARMS
                              # geometry: wrist centre 14.8 mm ventral of it)


def test_hanging_posture_torques_are_only_those_of_the_small_offsets(model: Model) -> None:
    m = model.mj_model
    pos, rot, _axes, _anchors = _hand_kinematics(m, np.zeros(m.nq))
    com = pos + np.einsum("bij,bj->bi", rot, m.body_ipos)
    shoulder = pos[_joint_body(model, "shoulder")]
    hand = model.body_id("hand")
    hand_end = pos[hand] + rot[hand] @ m.site_pos[model.site_id("hand_end")]
    # COMs, joint centres, load point (not the 1e-6 kg slider that carries FPL's moving point
    # at the carpal tunnel, a path point rather than a segment)
    kept = [b for b in range(2, m.nbody) if not m.body(b).name.endswith("_slider")]
    points = np.vstack([com[kept], pos[kept], hand_end])
    assert np.all(np.abs(points[:, 0] - shoulder[0]) < HANGING_MAX_OFFSET_M)
    load_n = 30.0
    st_ = compute_statics(model, [0.0, 0.0, 0.0], [downward_load(load_n)])
    # |tau_k| = g |sum m_b (x_b - x_k)| <= g m_total max |x_b - x_k|, and both x_b and x_k lie
    # within the offset of the shoulder's vertical: |x_b - x_k| < 2 offsets
    lever = 2 * HANGING_MAX_OFFSET_M
    total_mass = float(m.body_mass.sum())
    assert np.all(np.abs(st_.gravity_torque_Nm) < total_mass * G * lever)
    assert np.all(np.abs(st_.load_torque_Nm) < load_n * lever)
    assert np.any(np.abs(st_.gravity_torque_Nm) > 1e-3)  # N·m: the offsets are real, not zero


def _site_expected_torque(model: Model, q, site: str, force: np.ndarray) -> np.ndarray:
    """((p_site - p_joint_k) x f) . axis for every generalised dof, summed through the coupling:
    a site on a bisector body turns at half its joint's rate."""
    m = model.mj_model
    qpos = model.qpos_of(np.asarray(q, dtype=float))
    pos, rot, axes, anchors = _hand_kinematics(m, qpos)
    sid = model.site_id(site)
    b = m.site_bodyid[sid]
    p = pos[b] + rot[b] @ m.site_pos[sid]
    per_dof = np.zeros(m.nv)
    for jid in range(m.njnt):
        if b in _subtree(m, m.jnt_bodyid[jid]):
            per_dof[m.jnt_dofadr[jid]] = np.cross(p - anchors[jid], force) @ axes[jid]
    return model.coupling_at(np.asarray(q, dtype=float)).T @ per_dof


LOAD_CASES = [("hand_end", (0.0, 0.0, -30.0)), ("hand_com", (15.0, 4.0, -10.0)),
              ("wrist_centre", (-8.0, 0.0, 20.0)), ("forearm_com", (0.0, -6.0, -25.0)),
              ("elbow_centre", (5.0, 5.0, 5.0)), ("arm_com", (0.0, 0.0, -50.0))]


@pytest.mark.parametrize("q", REAL_POSTURES[1:])
@pytest.mark.parametrize("site, force", LOAD_CASES)
def test_real_point_load_torque_is_r_cross_f(model: Model, q, site: str, force) -> None:
    st_ = compute_statics(model, q, [PointLoad(site, force)])
    expected = _site_expected_torque(model, q, site, np.array(force))
    np.testing.assert_allclose(st_.load_torque_Nm, expected, rtol=0, atol=TORQUE_ATOL_NM)
    np.testing.assert_allclose(st_.load_torque_per_newton_Nm,
                               expected / np.linalg.norm(force), rtol=0, atol=TORQUE_ATOL_NM)


def test_load_on_a_special_point_counts_half_about_its_joint() -> None:
    """Paper variant: BIClong's elbow special point rides the elbow bisector (half angle)."""
    model = load_model("paper")
    q = (0.4, 1.1, 0.2)
    force = np.array([3.0, 1.0, -12.0])
    st_ = compute_statics(model, q, [PointLoad("BIClong_elbow_special", tuple(force))])
    expected = _site_expected_torque(model, q, "BIClong_elbow_special", force)
    np.testing.assert_allclose(st_.load_torque_Nm, expected, rtol=0, atol=TORQUE_ATOL_NM)
    # the 0.5 is real: about the elbow the point's full lever arm would give twice the torque
    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = model.qpos_of(np.array(q))
    mujoco.mj_forward(m, d)
    lever = d.site_xpos[model.site_id("BIClong_elbow_special")] - d.site_xpos[
        model.site_id("elbow_centre")]
    assert st_.load_torque_Nm[1] == pytest.approx(0.5 * np.cross(lever, force) @ AXIS,
                                                  abs=TORQUE_ATOL_NM)
    assert st_.load_torque_Nm[2] == 0.0


@pytest.mark.parametrize("body, expected", [("hand", [1, 1, 1]), ("forearm", [1, 1, 0]),
                                            ("arm", [1, 0, 0])])
def test_real_body_moment(model: Model, body: str, expected) -> None:
    """A moment on a body projects on the world axis of every hinge that moves it: 2 N·m about
    the mediolateral hinges, and the anatomical wrist's own (oblique) axes for its share."""
    q = (0.3, 1.2, -0.4)
    moment = np.array([0.5, -2.0, 0.1])
    st_ = compute_statics(model, q, [BodyMoment(body, tuple(moment))])
    m = model.mj_model
    _pos, _rot, axes, _anchors = _hand_kinematics(m, model.qpos_of(np.array(q)))
    b = model.body_id(body)
    per_dof = np.array([axes[j] @ moment if b in _subtree(m, m.jnt_bodyid[j]) else 0.0
                        for j in range(m.njnt)])[np.argsort(m.jnt_dofadr)]
    np.testing.assert_allclose(st_.load_torque_Nm, model.coupling_at(np.array(q)).T @ per_dof, rtol=0,
                               atol=TORQUE_ATOL_NM)
    np.testing.assert_allclose(st_.load_torque_Nm, 2.0 * np.array(expected), rtol=0,
                               atol=0.15)  # N·m: the wrist axes are within 12° of -Y
    np.testing.assert_array_equal(st_.load_torque_per_newton_Nm, 0.0)  # no force in the loads


def test_loads_add_and_equilibrium_defines_the_required_torque(model: Model) -> None:
    q = (0.3, 1.2, -0.4)
    a = PointLoad("hand_end", (0.0, 0.0, -30.0))
    b = BodyMoment("forearm", (0.0, -1.5, 0.0))
    both = compute_statics(model, q, [a, b])
    sum_ = compute_statics(model, q, [a]).load_torque_Nm + compute_statics(model, q,
                                                                            [b]).load_torque_Nm
    np.testing.assert_allclose(both.load_torque_Nm, sum_, rtol=0, atol=TORQUE_ATOL_NM)
    np.testing.assert_array_equal(both.required_torque_Nm,
                                  -(both.gravity_torque_Nm + both.load_torque_Nm))
    none = compute_statics(model, q)
    np.testing.assert_array_equal(none.load_torque_Nm, 0.0)
    np.testing.assert_array_equal(none.required_torque_Nm, -none.gravity_torque_Nm)


def test_site_position_is_the_hand_kinematics(model: Model) -> None:
    q = np.array([0.3, 1.2, -0.4])
    solver = StaticsSolver(model)
    solver.compute(q)
    m = model.mj_model
    pos, rot, _axes, _anchors = _hand_kinematics(m, model.qpos_of(q))
    sid = model.site_id("hand_end")
    b = m.site_bodyid[sid]
    np.testing.assert_allclose(solver.site_position("hand_end"), pos[b] + rot[b] @ m.site_pos[sid],
                               rtol=0, atol=GEOMETRY_ATOL_M)


# --- the paper's system -------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_paper_system_is_r_f_equals_required(seed: int) -> None:
    """A F + A_bar F_bar - b equals (R F - required) on the balanced rows, for any F; a F that
    solves R F = required (minimum norm plus a null-space part) satisfies A F + A_bar F_bar = b."""
    model = _PAPER_MODEL
    rng = np.random.default_rng(seed)
    lo, hi = model.joint_ranges_rad.T
    q = lo + rng.random(3) * (hi - lo)
    st_ = compute_statics(model, q, [downward_load(float(rng.uniform(0, 50)))])
    for balanced in (BALANCED_BY_DEFAULT, JOINT_NAMES, ("wrist",)):
        a, abar_fbar, b = st_.paper_system(balanced)
        idx = [JOINT_NAMES.index(j) for j in balanced]
        assert a.shape == (len(idx), model.n_muscles) and b.shape == abar_fbar.shape == (len(idx),)
        f_any = rng.normal(0, 100, model.n_muscles)
        np.testing.assert_allclose(a @ f_any + abar_fbar - b,
                                   (st_.moment_arms_m @ f_any - st_.required_torque_Nm)[idx],
                                   rtol=0, atol=TORQUE_ATOL_NM)
        r = st_.moment_arms_m[idx]
        f0 = np.linalg.lstsq(r, st_.required_torque_Nm[idx], rcond=None)[0]
        null = np.linalg.svd(r)[2][len(idx):]
        f = f0 + null.T @ rng.normal(0, 100, null.shape[0])
        np.testing.assert_allclose(r @ f, st_.required_torque_Nm[idx], rtol=0, atol=SOLVE_ATOL_NM)
        np.testing.assert_allclose(a @ f + abar_fbar, b, rtol=0, atol=SOLVE_ATOL_NM)


def test_paper_system_defaults_to_elbow_and_wrist() -> None:
    st_ = compute_statics(_PAPER_MODEL, (0.0, math.pi / 2, 0.0), [downward_load(30.0)])
    a, abar_fbar, b = st_.paper_system(BALANCED_BY_DEFAULT)
    np.testing.assert_array_equal(a, st_.moment_arms_m[1:])
    np.testing.assert_array_equal(abar_fbar, st_.load_torque_Nm[1:])
    np.testing.assert_array_equal(b, -st_.gravity_torque_Nm[1:])
    assert BALANCED_BY_DEFAULT == ("elbow", "wrist")


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("force", [(float("nan"), 0.0, -1.0), (0.0, float("inf"), 0.0)])
def test_point_load_rejects_non_finite_force(force) -> None:
    with pytest.raises(ValueError, match=r"Force \[.*\] at hand_end is not finite"):
        PointLoad("hand_end", force)


def test_point_load_and_body_moment_need_three_components() -> None:
    with pytest.raises(ValueError, match=r"3 components.*\(2,\)"):
        PointLoad("hand_end", (0.0, -1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="not finite"):
        BodyMoment("hand", (0.0, float("nan"), 0.0))


@pytest.mark.parametrize("newtons", [-1.0, float("nan"), float("inf")])
def test_downward_load_rejects_bad_weights(newtons: float) -> None:
    with pytest.raises(ValueError, match="finite non-negative"):
        downward_load(newtons)


def test_downward_load_points_down() -> None:
    assert downward_load(30.0, "hand_com") == PointLoad("hand_com", (0.0, 0.0, -30.0))


def test_unknown_site_lists_the_load_sites() -> None:
    with pytest.raises(ValueError, match=r"Unknown site 'finger'.*hand_end.*hand_com"):
        compute_statics(_PAPER_MODEL, (0.0, 0.5, 0.0), [PointLoad("finger", (0.0, 0.0, -1.0))])


def test_unknown_body_lists_the_segments() -> None:
    with pytest.raises(ValueError, match=r"Unknown body 'thumb'.*arm, .*forearm, .*hand"):
        compute_statics(_PAPER_MODEL, (0.0, 0.5, 0.0), [BodyMoment("thumb", (0.0, 1.0, 0.0))])


def test_loads_of_another_type_are_a_type_error() -> None:
    with pytest.raises(TypeError, match="PointLoad or BodyMoment"):
        compute_statics(_PAPER_MODEL, (0.0, 0.5, 0.0), [(0.0, 0.0, -30.0)])  # type: ignore[list-item]


def test_unknown_muscle_and_joint_in_statics_are_named() -> None:
    st_ = compute_statics(_PAPER_MODEL, (0.0, 0.5, 0.0))
    with pytest.raises(ValueError, match=r"Unknown muscle 'biceps'.*BIClong"):
        st_.moment_arm("biceps", "elbow")
    with pytest.raises(ValueError, match=r"Unknown joint 'knee'.*shoulder, elbow, wrist"):
        st_.moment_arm("BIClong", "knee")
    with pytest.raises(ValueError, match=r"Unknown joint 'hip'"):
        st_.paper_system(("elbow", "hip"))


@pytest.mark.parametrize("q", [(0.0, float("nan"), 0.0), (float("inf"), 0.0, 0.0),
                               (0.0, -0.2, 0.0), (0.0, 0.5)])
def test_statics_validates_angles(q) -> None:
    with pytest.raises(ValueError, match="Joint angle"):
        compute_statics(_PAPER_MODEL, q)
