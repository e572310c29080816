"""What a loaded model is made of: its coordinates, couplings, muscles and passive structures.

These are the records :class:`limbsim.model.model.Model` discovers in a compiled MuJoCo model (see its
module docstring for the conventions: independent coordinates, joint-equality followers, the
world's and the muscles' share of the torque). Each is frozen; units are SI (rad or m for a
coordinate, N for a force).
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any

import mujoco
import numpy as np

from limbsim.model.joint_equality import POLYCOEF_COUNT, polycoef_slope, polycoef_value

__all__ = ["ANGLE_TOLERANCE_RAD", "POLYCOEF_COUNT", "RANGE_TOLERANCE", "SITE_LISTING", "Coordinate", "CoordinateKind",
           "Coupling", "Muscle", "PassiveKind", "PassiveStructure", "PolynomialFollower", "dense_actuator_moment",
           "element_name", "in_range"]

ANGLE_TOLERANCE_RAD = 1e-9
"""How far outside its range a posture array's value may be and still count as on the edge (rad or m;
:meth:`limbsim.model.model.Model.check_joint_angles`; the value is kept, not clipped)."""

RANGE_TOLERANCE = 1e-6
"""How far outside a joint's range a value may be and still be that limit [rad for a hinge, m for
a slide]. MJCF files write ranges to about six decimals: myoArm's wrist flexion is ±0.785398 rad,
1.6e-7 rad inside ±45°, so ``--set flexion_r=-45`` (which prints as the limit) is meant as the
limit. A value within this of a limit is clipped to the limit exactly; one farther out is
refused. 1e-6 rad is 5.7e-5°, far below any angle that matters to statics."""

SITE_LISTING = "Model.site_names lists them"
"""Where an unknown site's message sends the reader when no site name is close (the command line
says ``limbsim info`` instead)."""



class CoordinateKind(enum.Enum):
    """A scalar joint: ``HINGE`` (rad) or ``SLIDE`` (m)."""

    HINGE = "hinge"
    SLIDE = "slide"


class PassiveKind(enum.Enum):
    """What a passive structure is.

    * ``JOINT_SPRING``: a hinge or slide joint with stiffness.
    * ``TENDON_SPRING``: an actuated tendon with its own stiffness (beside the muscle's passive force).
    * ``LIGAMENT``: an unactuated tendon with stiffness or limits.
    * ``INERT_TENDON``: an unactuated tendon with neither (it exerts no force, e.g. a tendon kept
      for sensing); listed so that nothing in the model goes unreported.
    """

    JOINT_SPRING = "joint_spring"
    TENDON_SPRING = "tendon_spring"
    LIGAMENT = "ligament"
    INERT_TENDON = "inert_tendon"


@dataclasses.dataclass(frozen=True)
class Coordinate:
    """A hinge or slide joint of the model.

    Attributes:
        name: the joint's name in the MJCF.
        joint_id: its MuJoCo joint id.
        qpos_index: its address in ``qpos``.
        dof_index: its address in ``qvel`` (and in every generalised-force vector).
        kind: hinge (rad) or slide (m).
        range: ``(lower, upper)`` limits in rad or m, or None when the joint is unlimited.
        default: the model's default value (``qpos0``), rad or m.
    """

    name: str
    joint_id: int
    qpos_index: int
    dof_index: int
    kind: CoordinateKind
    range: tuple[float, float] | None
    default: float


@dataclasses.dataclass(frozen=True)
class Coupling:
    """A joint equality: the follower joint moves with its driver through a polynomial.

    ``q_follower = q0_follower + c0 + c1 x + c2 x² + c3 x³ + c4 x⁴`` with
    ``x = q_driver - q0_driver`` (MuJoCo's convention; ``q0`` = ``qpos0``). Without a driver,
    the follower is held at ``q0_follower + c0``.

    Attributes:
        name: the equality's name (or ``"equality <id>"`` when unnamed).
        follower: the joint the constraint moves.
        driver: the joint it follows, or None.
        polycoef: (5,) coefficients c0..c4 (units of follower per unit of driver to the power).
        follower_default: ``q0`` of the follower.
        driver_default: ``q0`` of the driver (0 when there is none).
    """

    name: str
    follower: str
    driver: str | None
    polycoef: tuple[float, ...]
    follower_default: float
    driver_default: float

    def follower_value(self, driver_value: float) -> float:
        """The follower's value [rad or m] for a driver value [rad or m]."""
        x = driver_value - self.driver_default if self.driver is not None else 0.0
        return self.follower_default + polycoef_value(self.polycoef, x)

    def derivative(self, driver_value: float) -> float:
        """``d q_follower / d q_driver`` at a driver value (0 without a driver)."""
        if self.driver is None:
            return 0.0
        return polycoef_slope(self.polycoef, driver_value - self.driver_default)


@dataclasses.dataclass(frozen=True)
class Muscle:
    """A muscle actuator as the compiled model holds it.

    Attributes:
        name: the actuator's name.
        actuator_id: its MuJoCo actuator id.
        transmission: MuJoCo's transmission type name, e.g. ``"tendon"`` or ``"joint"``.
        target: the tendon or joint it acts on.
        gear: the first gear component (actuator length = gear x tendon or joint length).
        fmax_N: the peak isometric force ``F0`` [N] (``gainprm[2]``, or ``scale / acc0`` when the
            MJCF asked for the automatic scale with ``force="-1"``).
        force_is_automatic: True when ``fmax_N`` came from ``scale / acc0``.
        optimal_length_m: ``L0 = (lengthrange[1] - lengthrange[0]) / (range[1] - range[0])`` [m]
            (in actuator length units), the length at which the active force peaks.
        operating_range: ``range`` of the muscle, the normalised lengths ``L / L0`` that map to
            ``actuator_lengthrange``.
        length_range_m: ``actuator_lengthrange`` [m], the actuator lengths over the joint ranges.
    """

    name: str
    actuator_id: int
    transmission: str
    target: str
    gear: float
    fmax_N: float
    force_is_automatic: bool
    optimal_length_m: float
    operating_range: tuple[float, float]
    length_range_m: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class PassiveStructure:
    """A spring or ligament of the model.

    Its force at a posture is MuJoCo's (``qfrc_spring``, part of ``qfrc_passive``); these fields
    say where it comes from.

    Attributes:
        name: the joint or tendon name.
        kind: see :class:`PassiveKind`.
        stiffness: linear stiffness [N/m or N·m/rad]; MuJoCo adds ``stiffnesspoly`` terms.
        stiffness_poly: the higher polynomial stiffness coefficients (MuJoCo 4).
        limited: True when the tendon has length limits (a constraint, engaged only beyond them).
        range: the limits [m] when limited, else None.
        spring_length: the rest length or dead band of a tendon spring ``(lower, upper)`` [m], or
            the spring reference of a joint ``(q_spring, q_spring)``.
    """

    name: str
    kind: PassiveKind
    stiffness: float
    stiffness_poly: tuple[float, ...]
    limited: bool
    range: tuple[float, float] | None
    spring_length: tuple[float, float]

    @property
    def exerts_force(self) -> bool:
        """True when it can exert a force (stiffness, polynomial stiffness or limits)."""
        return self.stiffness != 0.0 or any(self.stiffness_poly) or self.limited


def dense_actuator_moment(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Returns ``d actuator_length / d qpos`` as a dense (nu x nv) matrix.

    MuJoCo stores ``actuator_moment`` sparse (pattern ``moment_rownnz/rowadr/colind`` in
    ``mjData``); this is the one place that densifies it. ``data`` must hold a posture processed
    by ``mj_forward`` (or ``mj_fwdPosition``).
    """
    dense = np.empty((model.nu, model.nv))  # mju_sparse2dense zeroes it before it scatters
    if model.nu and model.nv:
        mujoco.mju_sparse2dense(dense, data.actuator_moment, data.moment_rownnz, data.moment_rowadr,
                                data.moment_colind)
    return dense


def in_range(c: Coordinate, value: float) -> float | None:
    """``value`` if inside the coordinate's range, the limit if within :data:`RANGE_TOLERANCE`
    outside it (clipped exactly), None if farther out."""
    if c.range is None:
        return value
    low, high = c.range
    if low - RANGE_TOLERANCE <= value <= high + RANGE_TOLERANCE:
        return min(max(value, low), high)
    return None


def element_name(model: mujoco.MjModel, obj: mujoco.mjtObj, index: int, fallback: str) -> str:
    name = mujoco.mj_id2name(model, obj, index)
    return name if name else f"{fallback} {index}"


@dataclasses.dataclass(frozen=True)
class PolynomialFollower:
    """A joint that follows an independent coordinate through a polynomial (an MJCF joint
    equality ``polycoef="c0 c1 c2 c3 c4"`` that is not a fixed fraction): ``qpos = c0 + c1 q +
    c2 q^2 + c3 q^3 + c4 q^4`` with q the coordinate's value (:mod:`limbsim.model.joint_equality`;
    both joints' ``qpos0`` are 0, :attr:`limbsim.model.model.Model.followers` checks). The paper
    arm's moving path point of FPL rides on one slide joint of this kind, driven by the wrist.

    Attributes:
        name: the helper joint.
        qpos_index, dof_index: its addresses in MuJoCo's qpos and qvel.
        joint_index: the driving coordinate's index among the independent coordinates.
        coefficients: (5,) c0..c4 (the follower's units per rad to the power).
    """

    name: str
    qpos_index: int
    dof_index: int
    joint_index: int
    coefficients: tuple[float, ...]

    def value(self, angle_rad: Any) -> Any:
        """qpos at the joint angle (a float or an array)."""
        return polycoef_value(self.coefficients, angle_rad)

    def slope(self, angle_rad: Any) -> Any:
        """d qpos / d angle at the joint angle (a float or an array)."""
        return polycoef_slope(self.coefficients, angle_rad)
