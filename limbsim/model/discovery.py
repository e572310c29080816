"""What a compiled MuJoCo model holds, read once when a :class:`limbsim.model.model.Model` is made.

Each function reads the compiled model only (no name is known in advance): the hinge and slide
joints, the joint equalities that couple them, the muscle actuators, and the passive structures
(springs and ligaments). The records are those of :mod:`limbsim.model.elements`.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco

from limbsim.model.elements import (POLYCOEF_COUNT, Coordinate, CoordinateKind, Coupling, Muscle, PassiveKind,
                                    PassiveStructure, element_name)
from limbsim.model.errors import ModelLoadError

__all__ = ["discover_couplings", "discover_muscles", "discover_passive", "scalar_joints"]


def scalar_joints(m: mujoco.MjModel) -> tuple[dict[str, Coordinate], list[str]]:
    """``({name: Coordinate}, held)``: every hinge and slide joint, and the names of the free and
    ball joints (held by the world)."""
    scalar: dict[str, Coordinate] = {}
    held: list[str] = []
    for j in range(m.njnt):
        name = element_name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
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
    return scalar, held


def discover_couplings(m: mujoco.MjModel, scalar: Mapping[str, Coordinate], source: str) -> tuple[Coupling, ...]:
    """The active joint equalities of ``m``, drivers before followers (a follower may drive another).

    Raises:
        ModelLoadError: an active equality that is not a joint coupling, a coupling of a free or
            ball joint, a joint driven twice, or couplings that form a cycle.
    """
    found: dict[str, Coupling] = {}
    for i in range(m.neq):
        if not m.eq_active0[i]:
            continue  # inactive at load: MuJoCo does not enforce it either
        name = element_name(m, mujoco.mjtObj.mjOBJ_EQUALITY, i, "equality")
        etype = mujoco.mjtEq(m.eq_type[i])
        if etype != mujoco.mjtEq.mjEQ_JOINT:
            raise ModelLoadError(
                f"Equality constraint {name!r} of {source} is a {etype.name.removeprefix('mjEQ_').lower()} "
                f"constraint; static optimisation supports joint couplings only. Deactivate it "
                f"(active=\"false\") or remove it.")
        follower = element_name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.eq_obj1id[i]), "joint")
        driver_id = int(m.eq_obj2id[i])
        driver = element_name(m, mujoco.mjtObj.mjOBJ_JOINT, driver_id, "joint") if driver_id >= 0 else None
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

def discover_muscles(m: mujoco.MjModel, source: str) -> tuple[Muscle, ...]:
    """Every actuator of gain type ``muscle``, in actuator order (ModelLoadError when there is none)."""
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
            target = element_name(m, mujoco.mjtObj.mjOBJ_TENDON, target_id, "tendon")
        elif trn in (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT):
            target = element_name(m, mujoco.mjtObj.mjOBJ_JOINT, target_id, "joint")
        elif trn == mujoco.mjtTrn.mjTRN_SITE:
            target = element_name(m, mujoco.mjtObj.mjOBJ_SITE, target_id, "site")
        else:
            target = element_name(m, mujoco.mjtObj.mjOBJ_BODY, target_id, "body")
        lengthrange = (float(m.actuator_lengthrange[a, 0]), float(m.actuator_lengthrange[a, 1]))
        operating = (float(prm[0]), float(prm[1]))
        optimal = (lengthrange[1] - lengthrange[0]) / max(mujoco.mjMINVAL, operating[1] - operating[0])
        muscles.append(Muscle(
            element_name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator"), a, trn.name.removeprefix("mjTRN_").lower(), target,
            float(m.actuator_gear[a, 0]), fmax, automatic, optimal, operating, lengthrange))
    if not muscles:
        kinds = sorted({mujoco.mjtGain(g).name.removeprefix('mjGAIN_').lower() for g in m.actuator_gaintype})
        raise ModelLoadError(
            f"{source} has no muscle actuators (gain type 'muscle'); it has {m.nu} "
            f"actuator(s){' of gain type ' + ', '.join(kinds) if kinds else ''}. Static "
            f"optimisation shares torque among muscles: add <muscle> actuators.")
    return tuple(muscles)

def discover_passive(m: mujoco.MjModel, scalar: Mapping[str, Coordinate]) -> tuple[PassiveStructure, ...]:
    """Joint springs, springs on actuated tendons and every unactuated tendon."""
    structures = []
    for c in scalar.values():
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
            element_name(m, mujoco.mjtObj.mjOBJ_TENDON, t, "tendon"), kind, stiffness, poly, limited,
            (float(m.tendon_range[t, 0]), float(m.tendon_range[t, 1])) if limited else None,
            (float(m.tendon_lengthspring[t, 0]), float(m.tendon_lengthspring[t, 1]))))
    return tuple(structures)
