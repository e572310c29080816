"""The upper-limb model: loading the MJCF, its names, and postures.

This is the only module that knows file paths, XML names and the bisector helper joints.

Postures come in two conventions, both in radians:

- **joint angles** ``(shoulder, elbow, wrist)``: each segment's rotation relative to its parent,
  positive = flexion (arm forward and up, elbow flexion, palmar flexion of the hand). These are
  the MJCF hinge angles.
- **segment angles** ``(arm, forearm, hand)``: each segment's absolute rotation in the sagittal
  plane measured from the initial posture (hanging, palm forward), the convention of the paper's
  Table 2. ``segment = cumsum(joint)``; e.g. the paper's position 3, segment angles
  ``(0, pi/2, pi/2)``, is joint angles ``(0, pi/2, 0)``: forearm and hand horizontal.

The paper's hinges are all mediolateral. The anatomical model's elbow turns about the reference
model's own axis instead (3.5° off mediolateral), and with the forearm supinated so do its two
wrist hinges (12° and 8° off; with the forearm neutral they stay mediolateral): there an angle is
the rotation about that axis, and the forearm and hand leave the sagittal plane by those few
degrees as they turn.

Bisector joints (``<joint>_bisector`` in the MJCF) carry the paper's special points and always
sit at half their joint's angle; other helper hinges follow a joint at the fraction their joint
equality gives (``wrist_midcarpal``: the anatomical wrist's second hinge, see
:mod:`limbsim.models.paper_arm.mjcf_writer`). Helper slides may follow a joint through a polynomial
instead (the slide that carries FPL's moving path point with the wrist). Each is a joint equality
of the MJCF, so the loaded model is a :class:`limbsim.model.model.Model` like any other: its
``qpos`` sets the helpers, its ``coupling`` maps joint-angle rates to all generalised velocities
(``qvel = coupling @ joint_rates``, so that moment arms and torques are total derivatives) and
its ``followers`` are the polynomial helpers. This package adds what the MJCF does not hold
(:class:`limbsim.model.package.ModelPackage`): the muscle table's Hill-type parameters, the
paper's curves and bounds as defaults, the balanced joints (elbow, wrist), the load sites, the
segment-angle convention and its build options (:class:`ArmBuild`).
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import numpy as np

# MuJoCo through the core's safe import (a MUJOCO_GL value MuJoCo refuses is set aside there);
# REJECTED_MUJOCO_GL stays readable here for the renderers that look for it in this module.
from limbsim.mujoco_import import REJECTED_MUJOCO_GL, mujoco  # noqa: F401
from limbsim.model.elements import ANGLE_TOLERANCE_RAD  # noqa: F401  (re-exported)
from limbsim.muscles.muscle_model import SPECIFIC_TENSION_PA
from limbsim.model.joint_equality import POLYCOEF_COUNT
from limbsim.model.model import Model
from limbsim.model.package import ModelPackage
from limbsim.models.paper_arm.data import read_table
from limbsim.models.paper_arm.hill import MuscleParameters
from limbsim.names import enum_option

logger = logging.getLogger(__name__)

__all__ = [
    "BALANCED_BY_DEFAULT",
    "CentreOfMass",
    "ArmBuild",
    "Forearm",
    "JOINT_NAMES",
    "ModelError",
    "SPECIFIC_TENSION_PA",
    "Variant",
    "arm_build",
    "joint_to_segment_angles",
    "load_model",
    "muscle_groups",
    "segment_to_joint_angles",
]

JOINT_NAMES = ("shoulder", "elbow", "wrist")
# The paper fixes the limb to the frame at the shoulder, which carries the shoulder moment: only
# elbow and wrist are balanced by the muscles unless asked otherwise.
BALANCED_BY_DEFAULT = ("elbow", "wrist")
SEGMENT_NAMES = ("arm", "forearm", "hand")
# the sites a load is usually put on, the default first
LOAD_SITES = ("hand_end", "hand_com", "wrist_centre", "forearm_com", "elbow_centre", "arm_com")
MJCF_FILES = {"anatomical": "upper_limb.xml", "paper": "upper_limb_paper.xml"}
# the shipped file of each (variant, forearm pose, moving shoulder girdle); mjcf_writer.FILES
# writes them
POSE_FILES = {("anatomical", "supinated", False): "upper_limb.xml",
              ("anatomical", "neutral", False): "upper_limb_neutral.xml",
              ("paper", "supinated", False): "upper_limb_paper.xml",
              ("anatomical", "supinated", True): "upper_limb_girdle.xml",
              ("anatomical", "neutral", True): "upper_limb_neutral_girdle.xml"}
# Index of the peak force in a MuJoCo muscle's gainprm (mjGAIN_MUSCLE: range0, range1, force,
# scale, lmin, lmax, vmax, fpmax, fvmax).
MUSCLE_FORCE_PRM = 2
# SPECIFIC_TENSION_PA (Fmax -> PCSA) is the core muscle model's, ANGLE_TOLERANCE_RAD the model
# elements' (limbsim.muscles.muscle_model, limbsim.model.elements); both are re-exported here.


class ModelError(ValueError):
    """The MJCF or the muscle table is missing, malformed or inconsistent."""


class Variant(enum.Enum):
    """Muscle routing of the model (see :mod:`limbsim.models.paper_arm.mjcf_writer`)."""

    ANATOMICAL = "anatomical"
    PAPER = "paper"

    @classmethod
    def parse(cls, value: "Variant | str") -> "Variant":
        return enum_option(cls, value, "model variant")


class Forearm(enum.Enum):
    """Forearm rotation of the model (fixed: the model has no pronation-supination joint)."""

    SUPINATED = "supinated"  # palm forward with the arm hanging: the paper's initial posture
    NEUTRAL = "neutral"  # palm to the body (thumb forward): the paper's Table 1 and 4 posture

    @classmethod
    def parse(cls, value: "Forearm | str") -> "Forearm":
        return enum_option(cls, value, "forearm option")


class CentreOfMass(enum.Enum):
    """Where each segment's centre of mass lies."""

    MIDPOINT = "midpoint"  # mid-way between the segment's joint centres (the paper, Sec. 2.4)
    REFERENCE = "reference"  # the MoBL-ARMS model's COM positions (neutral forearm)

    @classmethod
    def parse(cls, value: "CentreOfMass | str") -> "CentreOfMass":
        return enum_option(cls, value, "centre-of-mass option")


def segment_to_joint_angles(segment_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
    """Absolute segment rotations (arm, forearm, hand) -> relative joint angles, (..., 3) rad."""
    s = np.asarray(segment_angles_rad, dtype=float)
    if s.shape[-1:] != (3,):
        raise ValueError(f"Segment angles need shape (..., 3) for (arm, forearm, hand); got "
                         f"{s.shape}.")
    return np.diff(s, axis=-1, prepend=0.0)


def joint_to_segment_angles(joint_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
    """Relative joint angles (shoulder, elbow, wrist) -> absolute segment rotations, rad."""
    q = np.asarray(joint_angles_rad, dtype=float)
    if q.shape[-1:] != (3,):
        raise ValueError(f"Joint angles need shape (..., 3) for (shoulder, elbow, wrist); got "
                         f"{q.shape}.")
    return np.cumsum(q, axis=-1)


def _read_muscle_table() -> dict[str, dict[str, str]]:
    return {r["name"]: r for r in read_table("muscles.csv")}


def muscle_groups(muscle_names: Sequence[str] | None = None) -> dict[str, tuple[str, ...]]:
    """Anatomical muscle -> its strings, from the muscle table's full names.

    ``"biceps brachii (long head)"`` and ``"(short head)"`` make ``"biceps brachii"``; the four
    finger strings of EDC and FDS make ``"extensor digitorum communis"`` and ``"flexor digitorum
    superficialis"``. Only strings in ``muscle_names`` (default: all of the table) are listed.
    """
    table = _read_muscle_table()
    names = list(table) if muscle_names is None else list(muscle_names)
    groups: dict[str, list[str]] = {}
    for n in names:
        if n not in table:
            raise ValueError(f"Unknown muscle {n!r}; the muscle table has {', '.join(table)}.")
        groups.setdefault(table[n]["full_name"].split(" (")[0], []).append(n)
    return {g: tuple(v) for g, v in groups.items()}


def _tendon_slack(m: mujoco.MjModel, muscle: str, table: dict[str, dict[str, str]]) -> float:
    """The routing's own tendon slack length from the MJCF's <custom>, else the muscle table's.

    The shipped MJCF files carry tendon slack lengths fitted to their routing so that fibre
    lengths equal the reference model's (see ``limbsim.models.paper_arm.mjcf_writer._fit_tendon_slack``).
    """
    nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, f"tendon_slack_length_{muscle}")
    if nid >= 0:
        return float(m.numeric_data[m.numeric_adr[nid]])
    return float(table[muscle]["tendon_slack_length_m"])


def _name(m: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(m, kind, i) or ""


def _actuator_kind(m: mujoco.MjModel, i: int) -> str:
    """What MJCF element actuator ``i`` compiled from, as far as its gain and bias tell."""
    gain, bias = int(m.actuator_gaintype[i]), int(m.actuator_biastype[i])
    if gain == mujoco.mjtGain.mjGAIN_FIXED and bias == mujoco.mjtBias.mjBIAS_NONE:
        return "a <motor> (fixed gain, no bias)"
    if gain == mujoco.mjtGain.mjGAIN_FIXED and bias == mujoco.mjtBias.mjBIAS_AFFINE:
        return "a servo such as <position> or <velocity> (fixed gain, affine bias)"
    return (f"a <general> actuator (gain {mujoco.mjtGain(gain).name}, bias "
            f"{mujoco.mjtBias(bias).name})")


@dataclass(frozen=True)
class ArmBuild:
    """How a paper-arm model was built: the package's record in ``model.package.build``.

    Attributes:
        variant: muscle routing.
        centre_of_mass: COM option applied.
        forearm: the forearm rotation the file was built for.
        shoulder_girdle: the clavicle and scapula follow shoulder elevation.
        path: the MJCF file.
    """

    variant: Variant
    centre_of_mass: CentreOfMass
    forearm: Forearm
    shoulder_girdle: bool
    path: Path


def arm_build(model: Any) -> ArmBuild:
    """The :class:`ArmBuild` of a paper-arm model (ValueError for any other model)."""
    build = getattr(model.package, "build", None) if getattr(model, "package", None) is not None else None
    if not isinstance(build, ArmBuild):
        raise ValueError(f"{getattr(model, 'source', model)!r} is not the paper's arm (load it with "
                         f"limbsim.load_model() or limbsim.models.paper_arm.model.load_model()).")
    return build


def load_model(variant: Variant | str = Variant.ANATOMICAL, *,
               centre_of_mass: CentreOfMass | str = CentreOfMass.MIDPOINT,
               forearm: Forearm | str = Forearm.SUPINATED,
               shoulder_girdle: bool = False,
               path: str | Path | None = None) -> Model:
    """Load the paper's arm (:func:`limbsim.load_model` loads it, or any MuJoCo model).

    Args:
        variant: ``"anatomical"`` (default) or ``"paper"`` routing; ignored when ``path`` is
            given.
        centre_of_mass: ``"midpoint"`` (the paper) or ``"reference"`` (MoBL-ARMS COMs).
        forearm: ``"supinated"`` (default: palm forward with the arm hanging, the paper's
            initial posture and the reference curves' pose) or ``"neutral"`` (palm to the body,
            the posture of the paper's Table 1 and Table 4 experiments): the reference model's
            paths, wraps and joint centres in that forearm rotation (anatomical routing only).
            With ``path`` it names the pose the file was built for.
        shoulder_girdle: False (default: the paper's fixed frame) or True: the clavicle and
            scapula, with the biceps' and triceps long head's origins and the GH centre, follow
            shoulder elevation as the reference model's coupled coordinates move them
            (anatomical routing only; see :class:`limbsim.models.paper_arm.mjcf_writer._GirdleChain`).
        path: an MJCF file of the same structure to load instead of the shipped one. A
            hinge it leaves unlimited (``limited="false"``, or no ``range`` where limits are
            automatic) accepts angles in ``[-pi, pi]``: MuJoCo stores no range for it, and one
            full turn reaches every orientation while each angle stays one posture.

    Raises:
        ModelError: the file is missing or malformed, has no muscles, an actuator is not a
            ``<muscle>`` on its own tendon, or a muscle lacks Fmax or table data.
        ValueError: an unknown variant or COM option.
    """
    variant = Variant.parse(variant)
    com = CentreOfMass.parse(centre_of_mass)
    pose = Forearm.parse(forearm)
    if path is None:
        if not isinstance(shoulder_girdle, (bool, np.bool_)):
            raise ValueError(f"shoulder_girdle must be True or False; got {shoulder_girdle!r}.")
        name = POSE_FILES.get((variant.value, pose.value, bool(shoulder_girdle)))
        if name is None:
            raise ValueError(f"The {variant.value} routing is built for the supinated forearm "
                             f"and the fixed shoulder girdle only; use the anatomical routing "
                             f"for forearm={pose.value!r} or shoulder_girdle=True.")
        with resources.as_file(resources.files("limbsim.mjcf").joinpath(name)) as p:
            path = Path(p)
    path = Path(path)
    if path.is_dir():
        raise ModelError(f"MJCF path {str(path)!r} is a directory; give the path of an MJCF "
                         f"file, e.g. {str(path / MJCF_FILES['anatomical'])!r}.")
    if not path.is_file():
        raise ModelError(f"MJCF file {str(path)!r} does not exist; give the path of an MJCF file "
                         f"or leave path unset to use the shipped model.")
    # MuJoCo's default warning handler appends to MUJOCO_LOG.TXT in the working directory, a
    # file nobody asked for: while compiling, its warnings go to limbsim's logger instead.
    compile_warnings: list[str] = []
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(compile_warnings.append)
    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as e:
        detail = " ".join(str(e).split())  # MuJoCo's parser message spans several lines
        raise ModelError(f"MJCF file {str(path)!r} could not be loaded: {detail}") from None
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    for text in compile_warnings:
        logger.warning("MuJoCo warns while compiling %s: %s", path, text.strip())

    for j in JOINT_NAMES:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        if jid < 0 or m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ModelError(f"MJCF file {str(path)!r} has no hinge joint named {j!r}; an "
                             f"upper-limb model needs hinges {', '.join(JOINT_NAMES)}.")
    if m.nq != m.nv or np.any((m.jnt_type != mujoco.mjtJoint.mjJNT_HINGE)
                              & (m.jnt_type != mujoco.mjtJoint.mjJNT_SLIDE)):
        raise ModelError(f"MJCF file {str(path)!r} has joints other than hinges and slides; "
                         f"limbsim's model has only the three hinges and their helper joints.")

    coupled = np.zeros(m.njnt, dtype=bool)  # the three joints and their helpers
    for j in JOINT_NAMES:
        coupled[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] = True
    for e in range(m.neq):  # helper joints held at a function of a joint's angle
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
            continue
        follower, driver = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        names = (_name(m, mujoco.mjtObj.mjOBJ_JOINT, follower),
                 _name(m, mujoco.mjtObj.mjOBJ_JOINT, driver) if driver >= 0 else "")
        poly = m.eq_data[e, :POLYCOEF_COUNT]
        linear = poly[0] == 0.0 and not np.any(poly[2:] != 0.0)
        slide = m.jnt_type[follower] == mujoco.mjtJoint.mjJNT_SLIDE
        if names[0] in JOINT_NAMES or names[1] not in JOINT_NAMES or not (linear or slide):
            raise ModelError(f"MJCF file {str(path)!r} couples joint {names[0]!r} to "
                             f"{names[1] or 'nothing'!r} with polycoef {poly.tolist()}; limbsim "
                             f"takes only helper hinges at a fixed fraction of one of "
                             f"{', '.join(JOINT_NAMES)} (polycoef=\"0 c 0 0 0\") and helper "
                             f"slides that follow one of them through a polynomial.")
        rest = [float(m.qpos0[m.jnt_qposadr[j]]) for j in (follower, driver)]
        if any(rest):  # MuJoCo's polynomial is relative to qpos0; limbsim's maps start at 0
            raise ModelError(f"MJCF file {str(path)!r} couples joint {names[0]!r} to "
                             f"{names[1]!r} with reference positions (qpos0) {rest}; limbsim "
                             f"takes joint equalities between joints whose qpos0 is 0 (set "
                             f"their ref to 0).")
        coupled[follower] = True
    unmapped = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt) if not coupled[i]]
    if unmapped:
        raise ModelError(f"MJCF file {str(path)!r} has joints {', '.join(unmapped)} that are "
                         f"neither {', '.join(JOINT_NAMES)} nor their helpers (hinges at a "
                         f"fixed fraction of one of them, slides that follow one of them "
                         f"through a polynomial, each by a joint equality).")

    # statics: no constraint forces (bisectors are set exactly), no contacts
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)

    if com is CentreOfMass.REFERENCE:
        for seg in SEGMENT_NAMES:
            nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, f"reference_com_{seg}")
            if nid < 0:
                raise ModelError(f"MJCF file {str(path)!r} has no <numeric "
                                 f"name='reference_com_{seg}'>; use centre_of_mass='midpoint'.")
            adr = m.numeric_adr[nid]
            com_pos = m.numeric_data[adr:adr + 3].copy()
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, seg)
            m.body_ipos[bid] = com_pos
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{seg}_com")
            if sid >= 0:
                m.site_pos[sid] = com_pos

    table = _read_muscle_table()
    if m.nu == 0:
        raise ModelError(
            f"MJCF file {str(path)!r} has no muscles ({m.ntendon} tendons, no actuators); "
            f"limbsim needs one spatial <tendon> per muscle string and a <muscle> actuator on "
            f"it, named after the string (limbsim's muscle table has {', '.join(table)}).")
    names = []
    fmax = []
    for i in range(m.nu):
        name = _name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i)
        if m.actuator_gaintype[i] != mujoco.mjtGain.mjGAIN_MUSCLE:
            raise ModelError(
                f"Actuator {name!r} in {str(path)!r} is not a muscle actuator but "
                f"{_actuator_kind(m, i)}; limbsim reads Fmax and the force-length data from "
                f"<muscle> actuators: write it as <muscle name=\"{name}\" tendon=\"{name}\" "
                f"force=\"...\"/> (force in N), or remove it.")
        if m.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_TENDON:
            raise ModelError(f"Actuator {name!r} in {str(path)!r} does not act on a tendon; every "
                             f"actuator must be a muscle on its own tendon.")
        tendon = _name(m, mujoco.mjtObj.mjOBJ_TENDON, m.actuator_trnid[i, 0])
        if tendon != name:
            raise ModelError(f"Muscle {name!r} acts on tendon {tendon!r}; name each muscle after "
                             f"its tendon.")
        f = float(m.actuator_gainprm[i, MUSCLE_FORCE_PRM])
        if not (math.isfinite(f) and f > 0):
            raise ModelError(f"Muscle {name!r} in {str(path)!r} has no positive force (Fmax) but "
                             f"{f}; set force=\"...\" (N) on its <muscle>.")
        if name not in table:
            raise ModelError(f"Muscle {name!r} is not in limbsim's muscle table (optimal and "
                             f"tendon slack lengths); known muscles: {', '.join(table)}.")
        names.append(name)
        fmax.append(f)
    if m.ntendon != m.nu:
        raise ModelError(f"MJCF file {str(path)!r} has {m.ntendon} tendons but {m.nu} muscles; "
                         f"every tendon needs exactly one muscle.")
    fmax_arr = np.array(fmax)
    muscles = MuscleParameters(
        names=tuple(names),
        fmax_N=fmax_arr,
        optimal_fibre_length_m=np.array([float(table[n]["optimal_fibre_length_m"]) for n in names]),
        tendon_slack_length_m=np.array([_tendon_slack(m, n, table) for n in names]),
        pennation_rad=np.array([float(table[n]["pennation_rad"]) for n in names]),
        pcsa_m2=fmax_arr / SPECIFIC_TENSION_PA,
    )
    build = ArmBuild(variant, com, pose, bool(shoulder_girdle), path)
    package = ModelPackage(
        source=variant.value,
        load_options=dict(centre_of_mass=com.value, forearm=pose.value,
                          shoulder_girdle=bool(shoulder_girdle), path=str(path)),
        description=(f"paper arm, {variant.value} routing, COM {com.value}, forearm {pose.value}"
                     + (", moving shoulder girdle" if shoulder_girdle else "")),
        muscle_parameters=muscles, curves="paper", bounds="paper", balanced=BALANCED_BY_DEFAULT,
        load_sites=tuple(s for s in LOAD_SITES if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) >= 0),
        segment_to_joint_angles=segment_to_joint_angles, build=build)
    model = Model(m, source=str(path), package=package, path=path)
    if model.coordinate_names != JOINT_NAMES:  # the helpers all follow the three joints
        raise ModelError(f"MJCF file {str(path)!r} has the independent joints "
                         f"{', '.join(model.coordinate_names)}; limbsim's arm has {', '.join(JOINT_NAMES)}.")
    return model
