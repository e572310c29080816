"""Any MuJoCo musculoskeletal model: load it, discover what it holds, turn a named posture into qpos.

This module reads only what the compiled MJCF says; it knows no joint, muscle or site name.
:func:`load_musculoskeletal` takes an MJCF path, an ``mujoco.MjSpec``, an ``mujoco.MjModel``
or one of the names in :data:`NAMED_MODELS` (MyoSuite's models, from the optional ``myo-sim``
package: ``pip install -e ".[myo]"``), and returns a :class:`MusculoskeletalModel` with:

* **coordinates**: the hinge and slide joints (rad or m). A joint driven by an active joint
  equality (``<equality><joint joint1="c" joint2="d" polycoef="c0 c1 c2 c3 c4"/>``) is a
  :class:`Coupling` follower: MuJoCo's own constraint is
  ``q_c - q0_c = c0 + c1 x + c2 x² + c3 x³ + c4 x⁴`` with ``x = q_d - q0_d`` and ``q0`` the
  model's ``qpos0``, and limbsim evaluates it at every posture (it is nonlinear in general). The
  remaining hinge and slide joints are the *independent* coordinates ``z``; the full
  configuration is ``q = phi(z)`` and ``T = dq/dz`` (:meth:`MusculoskeletalModel.coordinate_jacobian`)
  is the chain rule through the polynomials. Free and ball joints, and the independent
  coordinates the user locks, are *held by the world*; the *balanced* coordinates, whose
  torque the muscles must supply, are the rest (or those the user names).
* **muscles** (:class:`Muscle`): every actuator whose gain type is ``muscle``, on any
  transmission (spatial or fixed tendon, joint), with ``F0`` as the compiled model holds it
  (with ``force="-1"`` MuJoCo keeps ``gainprm[2] = -1`` and uses ``F0 = scale / acc0`` at run
  time; :attr:`Muscle.fmax_N` is that value), the optimal length, ``actuator_lengthrange`` and
  the gear.
* **passive structures** (:class:`PassiveStructure`): joint springs, springs on actuated tendons,
  and every unactuated tendon (a *ligament* when it has stiffness or limits).

Contacts are disabled in the model this module compiles (``opt.disableflags`` gets
``mjDSBL_CONTACT``): static optimisation balances the muscles against gravity, external loads
and passive structures, and bone-on-bone contact forces of the rest pose are not part of that.
Equality constraints other than joint couplings (connect, weld, tendon, flex) are not
supported and are reported as an error naming the constraint.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import functools
import math
import os
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from limbsim.added_sites import MAX_SITE_OFFSET_M, SiteSpec, add_site
from limbsim.joint_equality import POLYCOEF_COUNT, polycoef_slope, polycoef_value
from limbsim.model_errors import MissingExtraError, ModelLoadError
from limbsim.mujoco_muscle import MuscleCurveTable
from limbsim.named_models import MYO_EXTRA_HINT, NAMED, NAMED_MODELS, NamedModel, named_spec
from limbsim.names import checked_names, nearest_names, unknown_name_hint

__all__ = [
    "NAMED_MODELS",
    "MYO_EXTRA_HINT",
    "MissingExtraError",
    "ModelLoadError",
    "CoordinateKind",
    "Coordinate",
    "Coupling",
    "Muscle",
    "PassiveKind",
    "PassiveStructure",
    "SiteSpec",
    "MusculoskeletalModel",
    "MAX_SITE_OFFSET_M",
    "RANGE_TOLERANCE",
    "load_musculoskeletal",
    "dense_actuator_moment",
]

RANGE_TOLERANCE = 1e-6
"""How far outside a joint's range a value may be and still be that limit [rad for a hinge, m for
a slide]. MJCF files write ranges to about six decimals: myoArm's wrist flexion is ±0.785398 rad,
1.6e-7 rad inside ±45°, so ``--set flexion_r=-45`` (which prints as the limit) is meant as the
limit. A value within this of a limit is clipped to the limit exactly; one farther out is
refused. 1e-6 rad is 5.7e-5°, far below any angle that matters to statics."""

SITE_LISTING = "MusculoskeletalModel.site_names lists them"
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
    dense = np.zeros((model.nu, model.nv))
    if model.nu and model.nv:
        mujoco.mju_sparse2dense(dense, data.actuator_moment, data.moment_rownnz, data.moment_rowadr,
                                data.moment_colind)
    return dense


def _in_range(c: Coordinate, value: float) -> float | None:
    """``value`` if inside the coordinate's range, the limit if within :data:`RANGE_TOLERANCE`
    outside it (clipped exactly), None if farther out."""
    if c.range is None:
        return value
    low, high = c.range
    if low - RANGE_TOLERANCE <= value <= high + RANGE_TOLERANCE:
        return min(max(value, low), high)
    return None


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, index: int, fallback: str) -> str:
    name = mujoco.mj_id2name(model, obj, index)
    return name if name else f"{fallback} {index}"


class MusculoskeletalModel:
    """A compiled MuJoCo model with its coordinates, couplings, muscles and passive structures.

    Build it with :func:`load_musculoskeletal`. The compiled ``MjModel`` is its own copy (contacts
    disabled, see the module docstring); do not edit it.

    Attributes:
        mj_model: the compiled model.
        source: a description of where it came from (path or model name).
        coordinates: (Z,) the independent hinge and slide joints, in joint order.
        couplings: the active joint equalities, in the order they are evaluated (drivers first).
        muscles: (K,) the muscle actuators, in actuator order.
        passive_structures: joint springs, tendon springs and unactuated tendons.
        held_joints: free and ball joints (held by the world; not coordinates).
        locked: names of the independent coordinates the user locks (held by the world).
        balanced: (J,) names of the coordinates the muscles balance.
        named: the named model's defaults (:mod:`limbsim.named_models`) when it was loaded by
            name, else None.
        default_load_site: the site a load acts at unless another is named (a named model's;
            None for any other model).
    """

    def __init__(self, mj_model: mujoco.MjModel, *, source: str, locked: Sequence[str] = (),
                 balanced: Sequence[str] | None = None, named: NamedModel | None = None) -> None:
        self.mj_model = mj_model
        self.source = source
        self.named = named
        self.default_load_site = named.load_site if named is not None else None
        m = mj_model
        scalar: dict[str, Coordinate] = {}
        held: list[str] = []
        for j in range(m.njnt):
            name = _name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
            jtype = mujoco.mjtJoint(m.jnt_type[j])
            if jtype in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                adr = int(m.jnt_qposadr[j])
                limits = (float(m.jnt_range[j, 0]), float(m.jnt_range[j, 1])) if m.jnt_limited[j] else None
                scalar[name] = Coordinate(
                    name, j, adr, int(m.jnt_dofadr[j]),
                    CoordinateKind.HINGE if jtype == mujoco.mjtJoint.mjJNT_HINGE else CoordinateKind.SLIDE,
                    limits, float(m.qpos0[adr]))
            else:
                held.append(name)
        self._scalar = scalar
        self.held_joints = tuple(held)
        couplings = self._discover_couplings(scalar)
        self.couplings = couplings
        self._coupling_of = {c.follower: c for c in couplings}
        self.coordinates = tuple(c for n, c in scalar.items() if n not in self._coupling_of)
        self._index = {c.name: i for i, c in enumerate(self.coordinates)}
        self.muscles = self._discover_muscles()
        self.passive_structures = self._discover_passive()
        self.locked = tuple(self._independent_names(locked, "locked"))
        if balanced is None:  # a named model's own set, or every coordinate; less the locked
            default = named.balanced if named is not None else self.coordinate_names
            chosen = [n for n in self._independent_names(default, "balanced") if n not in self.locked]
        else:
            chosen = self._independent_names(balanced, "balanced")
            overlap = sorted(set(chosen) & set(self.locked))
            if overlap:
                raise ValueError(f"Coordinates {overlap} are both locked and balanced; a coordinate is "
                                 f"either held by the world (locked) or by the muscles (balanced).")
        if not chosen:
            raise ValueError(f"No coordinate is left to balance in {source}: all of "
                             f"{[c.name for c in self.coordinates]} are locked.")
        self.balanced = tuple(chosen)
        self._balanced_columns = np.array([self._index[n] for n in self.balanced], dtype=int)

    # ------------------------------------------------------------------ discovery

    def _discover_couplings(self, scalar: Mapping[str, Coordinate]) -> tuple[Coupling, ...]:
        m = self.mj_model
        found: dict[str, Coupling] = {}
        for i in range(m.neq):
            if not m.eq_active0[i]:
                continue  # inactive at load: MuJoCo does not enforce it either
            name = _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, i, "equality")
            etype = mujoco.mjtEq(m.eq_type[i])
            if etype != mujoco.mjtEq.mjEQ_JOINT:
                raise ModelLoadError(
                    f"Equality constraint {name!r} of {self.source} is a {etype.name.removeprefix('mjEQ_').lower()} "
                    f"constraint; static optimisation supports joint couplings only. Deactivate it "
                    f"(active=\"false\") or remove it.")
            follower = _name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.eq_obj1id[i]), "joint")
            driver_id = int(m.eq_obj2id[i])
            driver = _name(m, mujoco.mjtObj.mjOBJ_JOINT, driver_id, "joint") if driver_id >= 0 else None
            if follower not in scalar or (driver is not None and driver not in scalar):
                raise ModelLoadError(f"Joint equality {name!r} couples a joint that is not a hinge or slide.")
            if follower in found:
                raise ModelLoadError(
                    f"Joint {follower!r} is driven by two equalities, {found[follower].name!r} and "
                    f"{name!r}; a joint can follow one driver only.")
            found[follower] = Coupling(
                name, follower, driver, tuple(float(v) for v in m.eq_data[i, :POLYCOEF_COUNT]),
                scalar[follower].default, scalar[driver].default if driver is not None else 0.0)
        # Order drivers before followers (a follower may drive another follower).
        ordered: list[Coupling] = []
        state: dict[str, int] = {}

        def visit(joint: str, path: tuple[str, ...]) -> None:
            if state.get(joint) == 2 or joint not in found:
                return
            if state.get(joint) == 1:
                raise ModelLoadError(f"Joint couplings form a cycle: {' -> '.join(path + (joint,))}.")
            state[joint] = 1
            if found[joint].driver is not None:
                visit(found[joint].driver, path + (joint,))
            state[joint] = 2
            ordered.append(found[joint])

        for joint in found:
            visit(joint, ())
        return tuple(ordered)

    def _discover_muscles(self) -> tuple[Muscle, ...]:
        m = self.mj_model
        muscles = []
        for a in range(m.nu):
            if m.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_MUSCLE:
                continue
            prm = m.actuator_gainprm[a]
            automatic = bool(prm[2] < 0)
            # MuJoCo's own rule (mju_muscleGain): a negative force means scale / acc0.
            fmax = float(prm[3] / max(mujoco.mjMINVAL, m.actuator_acc0[a])) if automatic else float(prm[2])
            trn = mujoco.mjtTrn(m.actuator_trntype[a])
            target_id = int(m.actuator_trnid[a, 0])
            if trn == mujoco.mjtTrn.mjTRN_TENDON:
                target = _name(m, mujoco.mjtObj.mjOBJ_TENDON, target_id, "tendon")
            elif trn in (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT):
                target = _name(m, mujoco.mjtObj.mjOBJ_JOINT, target_id, "joint")
            elif trn == mujoco.mjtTrn.mjTRN_SITE:
                target = _name(m, mujoco.mjtObj.mjOBJ_SITE, target_id, "site")
            else:
                target = _name(m, mujoco.mjtObj.mjOBJ_BODY, target_id, "body")
            lengthrange = (float(m.actuator_lengthrange[a, 0]), float(m.actuator_lengthrange[a, 1]))
            operating = (float(prm[0]), float(prm[1]))
            optimal = (lengthrange[1] - lengthrange[0]) / max(mujoco.mjMINVAL, operating[1] - operating[0])
            muscles.append(Muscle(
                _name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator"), a, trn.name.removeprefix("mjTRN_").lower(), target,
                float(m.actuator_gear[a, 0]), fmax, automatic, optimal, operating, lengthrange))
        if not muscles:
            kinds = sorted({mujoco.mjtGain(g).name.removeprefix('mjGAIN_').lower() for g in m.actuator_gaintype})
            raise ModelLoadError(
                f"{self.source} has no muscle actuators (gain type 'muscle'); it has {m.nu} "
                f"actuator(s){' of gain type ' + ', '.join(kinds) if kinds else ''}. Static "
                f"optimisation shares torque among muscles: add <muscle> actuators.")
        return tuple(muscles)

    def _discover_passive(self) -> tuple[PassiveStructure, ...]:
        m = self.mj_model
        structures = []
        for c in self._scalar.values():
            j = c.joint_id
            poly = tuple(float(v) for v in m.jnt_stiffnesspoly[j])
            if m.jnt_stiffness[j] != 0.0 or any(poly):
                spring = float(m.qpos_spring[c.qpos_index])
                structures.append(PassiveStructure(c.name, PassiveKind.JOINT_SPRING, float(m.jnt_stiffness[j]),
                                                   poly, False, None, (spring, spring)))
        actuated = {int(m.actuator_trnid[a, 0]) for a in range(m.nu)
                    if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON}
        for t in range(m.ntendon):
            poly = tuple(float(v) for v in m.tendon_stiffnesspoly[t])
            stiffness = float(m.tendon_stiffness[t])
            limited = bool(m.tendon_limited[t])
            if t in actuated:
                if stiffness == 0.0 and not any(poly):
                    continue
                kind = PassiveKind.TENDON_SPRING
            else:
                kind = PassiveKind.LIGAMENT if (stiffness != 0.0 or any(poly) or limited) else PassiveKind.INERT_TENDON
            structures.append(PassiveStructure(
                _name(m, mujoco.mjtObj.mjOBJ_TENDON, t, "tendon"), kind, stiffness, poly, limited,
                (float(m.tendon_range[t, 0]), float(m.tendon_range[t, 1])) if limited else None,
                (float(m.tendon_lengthspring[t, 0]), float(m.tendon_lengthspring[t, 1]))))
        return tuple(structures)

    def _independent_names(self, names: Sequence[str], what: str) -> list[str]:
        """``locked=`` or ``balanced=`` checked as every entry point checks them (:mod:`limbsim.names`)."""
        role = "to balance" if what == "balanced" else "to lock"
        return list(checked_names(names, self._index, argument=what, kind="coordinate", role=role,
                                  unknown=lambda name: self._check_settable(name, f"{what} coordinate"),
                                  allow_empty=what == "locked"))

    def _check_settable(self, name: str, what: str) -> None:
        if name in self._index:
            return
        if name in self._coupling_of:
            coupling = self._coupling_of[name]
            if coupling.driver is None:
                raise ValueError(f"{what.capitalize()} {name!r} is held at a fixed value by equality "
                                 f"{coupling.name!r}; it cannot be set or balanced.")
            raise ValueError(f"{what.capitalize()} {name!r} is driven by {coupling.driver!r} through "
                             f"coupling {coupling.name!r}; set {coupling.driver!r} instead.")
        if name in self.held_joints:
            raise ValueError(f"Joint {name!r} is a free or ball joint, held by the world; only hinge and "
                             f"slide joints are coordinates.")
        raise ValueError(f"Unknown {what} {name!r} in {self.source}; "
                         f"{unknown_name_hint(name, list(self._index) + list(self._coupling_of), kinds='coordinates')}")

    # ------------------------------------------------------------------ names and sizes

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """(Z,) names of the independent coordinates."""
        return tuple(c.name for c in self.coordinates)

    @functools.cached_property
    def muscle_names(self) -> tuple[str, ...]:
        """(K,) muscle names."""
        return tuple(mu.name for mu in self.muscles)

    @property
    def muscle_actuator_ids(self) -> np.ndarray:
        """(K,) MuJoCo actuator ids of the muscles."""
        return self._muscle_actuator_ids.copy()

    @functools.cached_property
    def _muscle_actuator_ids(self) -> np.ndarray:
        ids = np.array([mu.actuator_id for mu in self.muscles], dtype=int)
        ids.setflags(write=False)
        return ids

    @functools.cached_property
    def _muscles_are_actuators(self) -> bool:
        """True when the muscles are actuators 0..nu-1 in order (no row selection needed)."""
        return bool(np.array_equal(self._muscle_actuator_ids, np.arange(self.mj_model.nu)))

    @property
    def default_balanced(self) -> tuple[str, ...]:
        """The coordinates the muscles balance: those chosen when loading (``balanced=``)."""
        return self.balanced

    @property
    def balanced_columns(self) -> np.ndarray:
        """(J,) indices of the balanced coordinates among :attr:`coordinates`."""
        return self._balanced_columns.copy()

    @property
    def ligaments(self) -> tuple[PassiveStructure, ...]:
        """The unactuated tendons (ligaments, and inert ones)."""
        return tuple(p for p in self.passive_structures
                     if p.kind in (PassiveKind.LIGAMENT, PassiveKind.INERT_TENDON))

    def coordinate(self, name: str) -> Coordinate:
        """The independent coordinate or coupled joint called ``name``."""
        if name not in self._scalar:
            self._check_settable(name, "coordinate")  # not a scalar joint: raises, naming why
        return self._scalar[name]

    @property
    def site_names(self) -> tuple[str, ...]:
        """The names of the model's sites, in site order."""
        return tuple(_name(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, s, "site") for s in range(self.mj_model.nsite))

    @property
    def body_names(self) -> tuple[str, ...]:
        """The names of the model's bodies, in body order (the world first)."""
        return tuple(_name(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in range(self.mj_model.nbody))

    def site_id(self, name: str) -> int:
        """The MuJoCo id of a site, with the nearest names suggested when it does not exist."""
        site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, name)
        if site < 0:
            names = self.site_names
            default = (f" Its default load site is {self.default_load_site!r}."
                       if self.default_load_site is not None else "")
            raise ValueError(f"Unknown site {name!r} in {self.source}; "
                             f"{unknown_name_hint(name, names, kinds='sites', listing=SITE_LISTING)}"
                             f"{default} Add one with SiteSpec(name, body, pos) when loading.")
        return site

    def coordinates_moving_body(self, body: str | int) -> tuple[str, ...]:
        """The independent coordinates that move a body (by name or id), in coordinate order.

        These are the coordinates of the hinge and slide joints between the body and the world,
        a coupled joint counted as the coordinate that drives it; free and ball joints are held
        by the world and count for none. The world body, and a body welded to it, give ``()``.
        """
        m = self.mj_model
        b = body if isinstance(body, (int, np.integer)) else mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if not 0 <= int(b) < m.nbody:
            raise ValueError(f"Unknown body {body!r} in {self.source}; "
                             f"{unknown_name_hint(str(body), self.body_names, kinds='bodies')}")
        moving: set[str] = set()
        b = int(b)
        while b > 0:
            for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b])):
                name = _name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
                while name in self._coupling_of:  # a follower moves with its driver
                    name = self._coupling_of[name].driver
                if name in self._index:
                    moving.add(name)
            b = int(m.body_parentid[b])
        return tuple(c for c in self.coordinate_names if c in moving)

    def load_site_id(self, name: str) -> int:
        """:meth:`site_id` of a site that carries a load: one on a body some balanced coordinate moves.

        Raises:
            ValueError: an unknown site (the nearest names suggested), or one on a body that no
                balanced coordinate moves (the world body, the torso of an arm whose shoulder is
                not balanced): the world would hold such a load and the muscles feel nothing
                of it, so a load there is refused rather than ignored.
        """
        cached = self._load_sites.get(name)
        if cached is not None:
            return cached
        site = self.site_id(name)
        m = self.mj_model
        body = int(m.site_bodyid[site])
        moving = self.coordinates_moving_body(body)
        if not set(moving) & set(self.balanced):
            body_name = _name(m, mujoco.mjtObj.mjOBJ_BODY, body, "body")
            moved_by = (f"only {', '.join(moving)} move{'s' if len(moving) == 1 else ''} it, and the "
                        f"world holds {'it' if len(moving) == 1 else 'them'}" if moving
                        else "no coordinate moves it")
            raise ValueError(
                f"A load at site {name!r} acts on body {body_name!r}, which none of the balanced "
                f"coordinates ({', '.join(self.balanced)}) moves ({moved_by}): the muscles would "
                f"hold nothing of it. Put the load at a site on a body the balanced coordinates "
                f"move, or balance a coordinate that moves {body_name!r}.")
        self._load_sites[name] = site
        return site

    @functools.cached_property
    def _load_sites(self) -> dict[str, int]:
        """The sites :meth:`load_site_id` has accepted, by name (the balanced set is fixed)."""
        return {}

    # ------------------------------------------------------------------ postures

    def qpos(self, posture: Mapping[str, float] | None = None) -> np.ndarray:
        """Returns the full configuration for a posture given by named coordinates.

        Args:
            posture: ``{coordinate name: value}`` in rad (hinge) or m (slide); unnamed
                coordinates stay at the model's default (``qpos0``). Coupled joints follow their
                drivers.

        Returns:
            (nq,) ``qpos``.

        Raises:
            ValueError: an unknown name (the nearest are suggested), a coupled joint (its driver
                is named), a free or ball joint, a non-finite value or one outside the joint's
                range, or an unnamed coordinate whose default is outside its range (MuJoCo
                allows ``qpos0`` outside a joint's range; a posture there is one no value
                given for it would be accepted at).
        """
        q = self._default_qpos.copy()
        posture = posture or {}
        scalar = self._scalar
        for name, value in posture.items():
            q[scalar[name].qpos_index] = self.checked_value(name, value)
        for c in self._defaults_outside:
            if c.name in posture:
                continue
            unit = "rad" if c.kind is CoordinateKind.HINGE else "m"
            raise ValueError(
                f"Coordinate {c.name!r} is not in the posture, and its default (the model's qpos0, "
                f"{c.default:g} {unit}) is outside its range [{c.range[0]:g}, {c.range[1]:g}] "
                f"{unit}; give it a value inside the range.")
        flat = self._flat_couplings
        if flat is not None:  # no driver is itself a follower: every follower at once
            followers, drivers, driver_default, follower_default, coefficients = flat
            x = q[drivers] - driver_default
            c0, c1, c2, c3, c4 = coefficients
            q[followers] = follower_default + ((((c4 * x + c3) * x + c2) * x + c1) * x + c0)
            return q
        for follower, coupling, driver in self._coupling_slots:
            q[follower] = coupling.follower_value(q[driver] if driver >= 0 else 0.0)
        return q

    @functools.cached_property
    def _flat_couplings(self) -> tuple[np.ndarray, ...] | None:
        """The couplings as arrays when no driver is itself a follower (one level, as in
        MyoSuite's models), else None: (follower qpos indices, driver qpos indices, driver
        defaults, follower defaults, (5, C) polycoef rows c0..c4). A coupling without a driver
        (a joint held at a fixed value) keeps the loop."""
        followers = {c.follower for c in self.couplings}
        if not self.couplings or any(c.driver is None or c.driver in followers for c in self.couplings):
            return None
        return (np.array([self._scalar[c.follower].qpos_index for c in self.couplings], dtype=int),
                np.array([self._scalar[c.driver].qpos_index for c in self.couplings], dtype=int),
                np.array([c.driver_default for c in self.couplings]),
                np.array([c.follower_default for c in self.couplings]),
                np.array([c.polycoef for c in self.couplings], dtype=float).T.copy())

    @functools.cached_property
    def _default_qpos(self) -> np.ndarray:
        """(nq,) ``qpos0`` with each independent coordinate's default as :meth:`qpos` takes it (a
        default within RANGE_TOLERANCE of a limit is that limit; one farther out is left, and
        :meth:`qpos` refuses a posture that does not name it)."""
        q = np.array(self.mj_model.qpos0, dtype=float)
        for c in self.coordinates:
            inside = _in_range(c, c.default)
            if inside is not None:
                q[c.qpos_index] = inside
        q.setflags(write=False)
        return q

    @functools.cached_property
    def _balanced_qpos(self) -> np.ndarray:
        """(J,) qpos indices of the balanced coordinates."""
        return np.array([self._scalar[n].qpos_index for n in self.balanced], dtype=int)

    @functools.cached_property
    def _defaults_outside(self) -> tuple[Coordinate, ...]:
        return self.defaults_out_of_range()

    @functools.cached_property
    def _coupling_slots(self) -> tuple[tuple[int, Coupling, int], ...]:
        """(follower qpos index, coupling, driver qpos index or -1), drivers first."""
        return tuple((self._scalar[c.follower].qpos_index, c,
                      self._scalar[c.driver].qpos_index if c.driver is not None else -1)
                     for c in self.couplings)

    @functools.cached_property
    def _unit_jacobian(self) -> np.ndarray:
        """(nv x Z) the independent coordinates' unit rows of ``T`` (read-only)."""
        jac = np.zeros((self.mj_model.nv, len(self.coordinates)))
        for i, c in enumerate(self.coordinates):
            jac[c.dof_index, i] = 1.0
        jac.setflags(write=False)
        return jac

    @functools.cached_property
    def _jacobian_slots(self) -> tuple[tuple[int, Coupling, int, int], ...]:
        """(follower dof, coupling, driver qpos index, driver dof) of the couplings with a driver."""
        return tuple((self._scalar[c.follower].dof_index, c, self._scalar[c.driver].qpos_index,
                      self._scalar[c.driver].dof_index) for c in self.couplings if c.driver is not None)

    @functools.cached_property
    def muscle_curve_table(self) -> MuscleCurveTable:
        """MuJoCo's curves of the muscles (:class:`limbsim.mujoco_muscle.MuscleCurveTable`),
        built once: ``muscle_curve_table.at(data.actuator_length[muscle_actuator_ids])``."""
        return MuscleCurveTable(self.mj_model, self.muscle_actuator_ids, names=self.muscle_names)

    def checked_value(self, name: str, value: float) -> float:
        """The value [rad or m] an independent coordinate takes for ``value``, checked against its range.

        Raises:
            ValueError: an unknown name (the nearest suggested), a coupled joint (its driver
                named), a free or ball joint, a value that is not a finite number or is outside
                the joint's range.
        """
        self._check_settable(name, "coordinate")
        c = self._scalar[name]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"Coordinate {name!r} needs a number (rad or m); got {value!r}.") from None
        if not math.isfinite(v):
            raise ValueError(f"Coordinate {name!r} needs a finite value; got {value!r}.")
        inside = _in_range(c, v)
        if inside is None:
            unit = "rad" if c.kind is CoordinateKind.HINGE else "m"
            raise ValueError(
                f"{v:.9g} {unit} is outside the range of {name!r}, [{c.range[0]:.9g}, {c.range[1]:.9g}] "
                f"{unit} (by more than {RANGE_TOLERANCE:g} {unit}); choose a value inside it.")
        return inside

    def defaults_out_of_range(self, given: Iterable[str] = ()) -> tuple[Coordinate, ...]:
        """The independent coordinates not in ``given`` whose default (``qpos0``) is outside their range."""
        given = set(given)
        return tuple(c for c in self.coordinates if c.name not in given and _in_range(c, c.default) is None)

    def coordinate_jacobian(self, qpos: np.ndarray) -> np.ndarray:
        """Returns ``T = dq/dz`` (nv x Z): how each dof moves with each independent coordinate.

        An independent coordinate's dof row is a unit row; a follower's row is its driver's row
        times the polynomial's derivative at the driver's value (the chain rule, evaluated at
        this posture); rows of free and ball joints are zero (the world holds them). Generalised
        forces map to the independent coordinates as ``T^T f``.

        Args:
            qpos: (nq,) a configuration that satisfies the couplings (from :meth:`qpos`).
        """
        jac = self._unit_jacobian.copy()
        flat = self._flat_jacobian
        if flat is not None:  # one level of couplings: every follower row at once
            rows, driver_q, driver_dofs, driver_default, coefficients = flat
            x = qpos[driver_q] - driver_default
            _, c1, c2, c3, c4 = coefficients
            jac[rows] = ((((4.0 * c4 * x + 3.0 * c3) * x + 2.0 * c2) * x + c1))[:, None] * jac[driver_dofs]
            return jac
        for row, coupling, driver_q, driver_dof in self._jacobian_slots:
            jac[row] = coupling.derivative(float(qpos[driver_q])) * jac[driver_dof]
        return jac

    @functools.cached_property
    def _flat_jacobian(self) -> tuple[np.ndarray, ...] | None:
        """:attr:`_jacobian_slots` as arrays when no driver is itself a follower, else None."""
        slots = self._jacobian_slots
        followers = {c.follower for c in self.couplings}
        if not slots or any(c.driver in followers for _, c, _, _ in slots):
            return None
        return (np.array([row for row, _, _, _ in slots], dtype=int),
                np.array([q for _, _, q, _ in slots], dtype=int),
                np.array([dof for _, _, _, dof in slots], dtype=int),
                np.array([c.driver_default for _, c, _, _ in slots]),
                np.array([c.polycoef for _, c, _, _ in slots], dtype=float).T.copy())

    def new_data(self) -> mujoco.MjData:
        """A fresh ``MjData`` for :attr:`mj_model`."""
        return mujoco.MjData(self.mj_model)

    def __repr__(self) -> str:
        return (f"MusculoskeletalModel({self.source!r}: {len(self.coordinates)} independent coordinates, "
                f"{len(self.couplings)} couplings, {len(self.muscles)} muscles, "
                f"{len(self.balanced)} balanced)")


# ---------------------------------------------------------------------- loading

def _compile(spec: mujoco.MjSpec, source: str) -> mujoco.MjModel:
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*empty prefix.*")
            return spec.compile()
    except ValueError as exc:
        raise ModelLoadError(f"MuJoCo could not compile {source}: {str(exc).strip()}") from None


def load_musculoskeletal(
    source: str | os.PathLike | mujoco.MjSpec | mujoco.MjModel,
    *,
    locked: Sequence[str] = (),
    balanced: Sequence[str] | None = None,
    sites: Sequence[SiteSpec] = (),
) -> MusculoskeletalModel:
    """Loads a MuJoCo musculoskeletal model and discovers its coordinates, couplings and muscles.

    Args:
        source: an MJCF file path; a name from :data:`NAMED_MODELS` (``"myoelbow"``,
            ``"myoarm"``; needs the ``myo`` extra); an ``mujoco.MjSpec`` (copied, not changed);
            or a compiled ``mujoco.MjModel`` (copied; ``sites`` cannot be added to it).
        locked: independent coordinates held by the world (not balanced by the muscles).
        balanced: the coordinates the muscles balance; default a named model's own set (myoArm:
            the arm's seven coordinates; see :mod:`limbsim.named_models`), for any other source
            all independent coordinates; less the locked ones.
        sites: sites to add before compiling (e.g. a load point). A named model comes with its
            default load site (myoArm: ``mc3_head_r``, added); a site given again with the same
            body and position is that site.

    Returns:
        The model, with contacts disabled (see the module docstring).

    Raises:
        MissingExtraError: a MyoSuite name without ``myo-sim`` installed (says what to install).
        ModelLoadError: a missing file, an MJCF MuJoCo cannot compile (its message, which names
            the element and line), a model without muscle actuators, unsupported equalities.
        ValueError: unknown or coupled names in ``locked``/``balanced``, or a bad site.
    """
    named = None
    if isinstance(source, mujoco.MjModel):
        if sites:
            raise ValueError("Sites can be added to an MJCF file or an MjSpec, not to a compiled MjModel; "
                             "pass the MjSpec instead.")
        compiled, label = copy.deepcopy(source), "the given MjModel"
    else:
        if isinstance(source, mujoco.MjSpec):
            spec, label = source.copy(), "the given MjSpec"
        elif isinstance(source, (str, os.PathLike)):
            text = os.fspath(source)
            if text.lower() in NAMED:
                spec, label, named = named_spec(text.lower()), text.lower(), NAMED[text.lower()]
            else:
                path = Path(text)
                if not path.is_file():
                    close = nearest_names(text.lower(), NAMED)
                    raise ModelLoadError(
                        f"Model {text!r} is neither an MJCF file that exists nor a known model name "
                        f"({', '.join(NAMED_MODELS)})"
                        + (f"; did you mean {', '.join(repr(c) for c in close)}?" if close else "."))
                label = str(path)
                try:
                    spec = mujoco.MjSpec.from_file(str(path))
                except ValueError as exc:
                    raise ModelLoadError(f"MuJoCo could not read {path}: {str(exc).strip()}") from None
        else:
            raise TypeError(f"A model source is a path, a model name, an MjSpec or an MjModel; got "
                            f"{type(source).__name__}.")
        for site in sites:
            add_site(spec, site, label)
        compiled = _compile(spec, label)
    compiled.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return MusculoskeletalModel(compiled, source=label, locked=locked, balanced=balanced, named=named)
