"""Glenohumeral stability: the shoulder's joint reaction against the glenoid's normal and a cone.

**What is measured.** The glenohumeral reaction is the force the scapula (the body holding the
glenoid) exerts on the arm through the joint (:mod:`limbsim.statics.joint_reactions`: the reaction of the
connection whose parent is the glenoid's body). In myoArm that connection is reported as
``unrothum_r1_r+unrothum_r3_r+unrothum_r2_r`` (the joints of body ``scapphant_r``, on
``scapula_r``: the first link of its shoulder chain, whose phantom bodies carry 3 g and no
muscle); :attr:`GlenohumeralStability.connection` names it. Its angle from the
glenoid's outward normal ``n`` (pointing from the glenoid fossa towards the humeral head's centre)
is ``angle = arccos(F . n / |F|)`` in ``[0, pi]``:

* ``angle = 0``: pure compression (the glenoid pushes the head straight out of the fossa, i.e.
  the head presses straight into it); ``compression_N = F . n > 0``.
* ``angle > pi/2``: the reaction pulls the head out (distraction); ``compression_N < 0``.
* ``shear_N = |F - (F . n) n|``: the tangential part; ``tan(angle) = shear / compression``.

The reaction is **inside the stability cone** when ``angle <= half_angle``: concavity-compression
holds the head in the fossa without ligament or labral tension.

**The cone (stated once).** :data:`STABILITY_RATIO` = 0.60: with the labrum intact, the humeral
head resisted tangential forces of up to 60 % of the compressive load (Lippitt, Vanderhooft,
Harris, Sidles, Harryman and Matsen 1993, "Glenohumeral stability from concavity-compression: a
quantitative analysis", J Shoulder Elbow Surg 2(1):27-35, doi:10.1016/S1058-2746(09)80134-1;
cadaver joints, 50 N and 100 N compression, eight directions). The ratio is largest superiorly
and inferiorly and smaller anteriorly and posteriorly, so one circular cone of half-angle
``atan(0.60)`` = 31.0° (:data:`STABILITY_HALF_ANGLE_RAD`) is the most permissive bound of that
study; pass a smaller ``half_angle_rad`` for a stricter one (an elliptical cone, as in Dickerson
et al. 2007, is not modelled).

**The glenoid's normal (an assumption).** Neither myoArm nor the MoBL-ARMS data in
``/work/shared/reference`` give the glenoid's orientation (they give the glenohumeral centre
only). :func:`glenoid_normal` estimates it from the model's own scapula mesh: the scapula surface
facing the humeral head is the fossa, so the normal is the unit vector from the centroid of the
mesh vertices within :data:`FOSSA_BAND_M` of the vertex nearest the glenohumeral centre, to that
centre. For myoArm's 770-vertex scapula this gives a fossa ~3 cm from the centre and the normal
``(0.40, -0.25, 0.88)`` in ``scapula_r``'s frame (MoBL-ARMS's axes: x anterior, y up, z lateral at
rest): lateral, anterior and ~15° down, away from the blade. The estimate moves by 11° for a 5 mm
band and 2° for a 15 mm one (from the default 10 mm), so angles near the cone's edge are
uncertain by as much. Give ``normal=`` (the glenoid body's frame) to use your own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from limbsim.arrays import frozen_float_array
from limbsim.statics.joint_reactions import JointReactions

__all__ = ["FOSSA_BAND_M", "GLENOID_BODY", "STABILITY_HALF_ANGLE_RAD", "STABILITY_RATIO",
           "GlenohumeralStability", "glenohumeral_stability", "glenoid_normal"]

STABILITY_RATIO = 0.60
"""Largest tangential / compressive force the labrum-intact glenoid holds (Lippitt et al. 1993)."""

STABILITY_HALF_ANGLE_RAD = math.atan(STABILITY_RATIO)
"""≈ 0.540 rad (31.0°): the stability cone's half-angle, ``atan(STABILITY_RATIO)``."""

FOSSA_BAND_M = 0.010
"""m: scapula mesh vertices within this distance of the one nearest the glenohumeral centre
make up the fossa in :func:`glenoid_normal`."""

GLENOID_BODY = "scapula_r"
"""myoArm's body holding the glenoid (MoBL-ARMS's scapula)."""


@dataclass(frozen=True, eq=False)
class GlenohumeralStability:
    """The glenohumeral reaction against the glenoid (module docstring: signs). ``...`` is
    ``(T,)`` for T frames, empty for one.

    Attributes:
        connection: the reaction's name (the joints of the link below the glenoid's body;
            myoArm's ``unrothum_r1_r+unrothum_r3_r+unrothum_r2_r``).
        glenoid_body: the body holding the glenoid.
        normal: (3,) the glenoid's outward unit normal, in the glenoid body's frame.
        force_N: (..., 3) the reaction on the arm in the glenoid body's frame, N.
        angle_rad: (...) its angle from ``normal``; NaN for a zero force.
        compression_N: (...) ``F . n``; positive presses the head into the fossa.
        shear_N: (...) the tangential magnitude.
        half_angle_rad: the cone's half-angle.
        inside_cone: (...) ``angle_rad <= half_angle_rad`` (False for a zero force).
    """

    connection: str
    glenoid_body: str
    normal: np.ndarray
    force_N: np.ndarray
    angle_rad: np.ndarray
    compression_N: np.ndarray
    shear_N: np.ndarray
    half_angle_rad: float
    inside_cone: np.ndarray

    @property
    def angle_deg(self) -> np.ndarray:
        """(...) :attr:`angle_rad` in degrees (for reports)."""
        return np.degrees(self.angle_rad)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready keys (degrees at this edge; the force in the glenoid body's frame)."""
        return {
            "glenohumeral_connection": self.connection,
            "glenohumeral_glenoid_body": self.glenoid_body,
            "glenohumeral_normal": self.normal.tolist(),
            "glenohumeral_force_N": self.force_N.tolist(),
            "glenohumeral_angle_deg": self.angle_deg.tolist(),
            "glenohumeral_compression_N": self.compression_N.tolist(),
            "glenohumeral_shear_N": self.shear_N.tolist(),
            "glenohumeral_cone_half_angle_deg": math.degrees(self.half_angle_rad),
            "glenohumeral_inside_cone": self.inside_cone.tolist(),
        }


def _body(m: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
    if i < 0:
        raise ValueError(f"Unknown glenoid body {name!r}; the model's bodies are "
                         f"{', '.join(m.body(k).name for k in range(m.nbody))}.")
    return i


def glenoid_normal(model: Any, glenoid_body: str = GLENOID_BODY, *,
                   band_m: float = FOSSA_BAND_M) -> np.ndarray:
    """(3,) the glenoid's outward unit normal in ``glenoid_body``'s frame, estimated from its mesh.

    The glenohumeral centre is the anchor of the first joint of the body's jointed child (in
    myoArm ``scapphant_r``); see the module docstring for the method and its uncertainty.

    Raises:
        ValueError: an unknown body, a body with no mesh geom or with no jointed child.
    """
    m = model if isinstance(model, mujoco.MjModel) else model.mj_model
    b = _body(m, glenoid_body)
    children = [c for c in range(m.nbody) if m.body_parentid[c] == b and m.body_jntnum[c] > 0
                and c != b]
    meshes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b
              and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    if len(children) != 1 or not meshes:
        raise ValueError(f"Body {glenoid_body!r} needs one mesh geom (the bone) and one jointed "
                         f"child (the humerus side) to estimate a glenoid normal; it has "
                         f"{len(meshes)} mesh geom(s) and {len(children)} jointed child(ren). "
                         f"Give normal= instead.")
    c = children[0]
    # the centre in the glenoid body's frame: the child's position plus its first joint's offset
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body_quat[c])
    centre = m.body_pos[c] + rot.reshape(3, 3) @ m.jnt_pos[m.body_jntadr[c]]
    vertices = []
    for g in meshes:
        mesh = m.geom_dataid[g]
        v = m.mesh_vert[m.mesh_vertadr[mesh]:m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
        mujoco.mju_quat2Mat(rot, m.geom_quat[g])
        vertices.append(m.geom_pos[g] + v @ rot.reshape(3, 3).T)
    v = np.concatenate(vertices)
    distance = np.linalg.norm(v - centre, axis=1)
    fossa = v[distance <= distance.min() + band_m].mean(axis=0)
    normal = centre - fossa
    return normal / np.linalg.norm(normal)


def glenohumeral_stability(model: Any, reactions: JointReactions, *,
                           glenoid_body: str = GLENOID_BODY, normal: Any = None,
                           half_angle_rad: float = STABILITY_HALF_ANGLE_RAD
                           ) -> GlenohumeralStability:
    """The glenohumeral reaction's angle from the glenoid's normal, and the stability cone.

    Args:
        model: the model the reactions were computed for (a limbsim model or ``MjModel``).
        reactions: :func:`limbsim.statics.joint_reactions.joint_reactions` of one frame or T.
        glenoid_body: the body holding the glenoid; its jointed child's reaction is used.
        normal: (3,) the glenoid's outward normal in that body's frame; default
            :func:`glenoid_normal` from the model's mesh.
        half_angle_rad: the cone's half-angle (default Lippitt et al. 1993's, module docstring).

    Raises:
        ValueError: no reaction has ``glenoid_body`` as its parent; a zero or non-finite normal;
            a half-angle outside ``(0, pi)``.
    """
    rows = [i for i, p in enumerate(reactions.parent_bodies) if p == glenoid_body]
    if len(rows) != 1:
        raise ValueError(f"No single joint reaction has {glenoid_body!r} as its parent (found "
                         f"{len(rows)}); the parents are {', '.join(sorted(set(reactions.parent_bodies)))}.")
    if not 0.0 < half_angle_rad < math.pi:
        raise ValueError(f"Cone half-angle {half_angle_rad!r} rad is not in (0, pi).")
    if normal is None:
        n = glenoid_normal(model, glenoid_body)
    else:
        n = np.array(normal, dtype=float)
        length = float(np.linalg.norm(n)) if n.shape == (3,) else float("nan")
        if not math.isfinite(length) or length == 0.0:
            raise ValueError(f"Glenoid normal {normal!r} is not a non-zero 3-vector (glenoid body "
                             f"frame).")
        n = n / length
    i = rows[0]
    rot = reactions.parent_rotation[..., i, :, :]
    force = np.einsum("...ji,...j->...i", rot, reactions.force_world_N[..., i, :])
    compression = force @ n
    magnitude = np.linalg.norm(force, axis=-1)
    shear = np.linalg.norm(force - compression[..., None] * n, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        angle = np.where(magnitude > 0, np.arctan2(shear, compression), np.nan)
    inside = np.where(np.isnan(angle), False, angle <= half_angle_rad)
    return GlenohumeralStability(
        connection=reactions.names[i], glenoid_body=glenoid_body, normal=frozen_float_array(n),
        force_N=frozen_float_array(force), angle_rad=frozen_float_array(angle),
        compression_N=frozen_float_array(compression), shear_N=frozen_float_array(shear),
        half_angle_rad=float(half_angle_rad), inside_cone=_frozen_bool(inside))


def _frozen_bool(value: Any) -> np.ndarray:
    array = np.array(value, dtype=bool)
    array.setflags(write=False)
    return array
