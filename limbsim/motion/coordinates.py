"""A MuJoCo model's scalar coordinates (hinge and slide joints), as a recorded motion names them.

OpenSim names a motion's columns after the model's coordinates; on a MuJoCo model a coordinate is
a one-degree-of-freedom joint, named as the joint:

* a **hinge** joint is *rotational*: its value is an angle in rad (``qpos``, relative to the joint's
  ``ref``, as MuJoCo stores it), its generalized force a moment in N·m;
* a **slide** joint is *translational*: its value is a length in m, its generalized force a force
  in N.

Ball and free joints are not coordinates (four or seven ``qpos`` values, three or six speeds):
:class:`ModelCoordinates` refuses a model that has one, naming it.

A motion may give only some of a model's coordinates. The others are **held**: at the model's
``qpos0`` (or a value the caller gives), with zero speed and acceleration, so that inverse
dynamics reports the generalized force that holds them there. The exception is a **follower** of
an active joint equality (MJCF ``<equality><joint joint1="follower" joint2="leader"
polycoef="c0 ... c4"/>``) that the motion does not give: it follows its leader (moving or held)
through the polynomial, ``y - y0 = c0 + c1 x + ... + c4 x^4`` with ``x = q_leader - q0_leader``,
its speed and acceleration by the chain rule (:func:`limbsim.model.joint_equality.polycoef_value`).
A follower the motion does give keeps the motion's values (they are not checked against the
polynomial).
"""

from __future__ import annotations

import difflib
import enum
from dataclasses import dataclass
from typing import Mapping, Sequence

import mujoco
import numpy as np

from limbsim.model.joint_equality import POLYCOEF_COUNT, polycoef_slope, polycoef_value

__all__ = ["CoordinateKind", "Follower", "ModelCoordinates", "nearest_names"]


class CoordinateKind(enum.Enum):
    """What a coordinate measures, and so its units."""

    ROTATIONAL = "rotational"  # hinge: rad, generalized force in N·m
    TRANSLATIONAL = "translational"  # slide: m, generalized force in N

    @property
    def unit(self) -> str:
        """The coordinate's SI unit: ``"rad"`` or ``"m"``."""
        return "rad" if self is CoordinateKind.ROTATIONAL else "m"

    @property
    def force_unit(self) -> str:
        """The unit of its generalized force: ``"N·m"`` or ``"N"``."""
        return "N·m" if self is CoordinateKind.ROTATIONAL else "N"

    @property
    def opensim_suffix(self) -> str:
        """OpenSim's label suffix for its generalized force (InverseDynamicsTool)."""
        return "_moment" if self is CoordinateKind.ROTATIONAL else "_force"


@dataclass(frozen=True)
class Follower:
    """A joint-equality follower: ``q - q0 = polycoef(q_leader - q0_leader)``.

    Attributes:
        follower: the follower's coordinate name.
        leader: the leader's coordinate name, or ``None`` for an equality that fixes the joint
            (``q = q0 + c0``).
        coefficients: ``c0 .. c4`` of the polynomial (MuJoCo's ``eq_data``).
    """

    follower: str
    leader: str | None
    coefficients: tuple[float, ...]


def nearest_names(name: str, choices: Sequence[str], n: int = 3) -> str:
    """A phrase for an error message: the ``choices`` closest to ``name`` (difflib), or ''."""
    close = difflib.get_close_matches(name, list(choices), n=n, cutoff=0.5)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


class ModelCoordinates:
    """The scalar coordinates of an ``mujoco.MjModel``, in joint order.

    Attributes:
        names: ``(C,)`` coordinate (joint) names.
        kinds: ``(C,)`` :class:`CoordinateKind` of each.
        qpos_address: ``(C,)`` index of each in ``qpos``.
        dof_address: ``(C,)`` index of each in ``qvel``/``qacc``/``qfrc_*``.
        qpos0: ``(C,)`` the model's reference values, rad or m.
        range: ``(C, 2)`` joint ranges, rad or m (meaningful where ``limited``).
        limited: ``(C,)`` whether the joint has a range.
        followers: the active joint equalities between coordinates, in an order in which each
            leader comes before its followers.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        """Read the coordinates of ``model``.

        Raises:
            ValueError: the model has a ball or free joint, an unnamed joint, or a cycle of
                joint equalities.
        """
        names, kinds = [], []
        for j in range(model.njnt):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            jtype = mujoco.mjtJoint(int(model.jnt_type[j]))
            if jtype not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                raise ValueError(
                    f"Joint {name or j!r} is a {jtype.name.removeprefix('mjJNT_').lower()} joint; "
                    f"motion input and inverse dynamics take models whose joints are all hinge or "
                    f"slide joints (one coordinate each). Replace it by hinges/slides in the MJCF.")
            if not name:
                raise ValueError(f"Joint {j} has no name; a motion names its coordinates after the "
                                 f"joints: give it a name in the MJCF.")
            names.append(name)
            kinds.append(CoordinateKind.ROTATIONAL if jtype == mujoco.mjtJoint.mjJNT_HINGE
                         else CoordinateKind.TRANSLATIONAL)
        self.names: tuple[str, ...] = tuple(names)
        self.kinds: tuple[CoordinateKind, ...] = tuple(kinds)
        self.qpos_address = np.array(model.jnt_qposadr, dtype=int)
        self.dof_address = np.array(model.jnt_dofadr, dtype=int)
        self.qpos0 = np.array(model.qpos0[self.qpos_address], dtype=float)
        self.range = np.array(model.jnt_range, dtype=float).reshape(-1, 2)
        self.limited = np.array(model.jnt_limited, dtype=bool)
        self._index = {n: i for i, n in enumerate(self.names)}
        self.followers: tuple[Follower, ...] = self._read_followers(model)

    def _read_followers(self, model: mujoco.MjModel) -> tuple[Follower, ...]:
        found = []
        for e in range(model.neq):
            if model.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or not model.eq_active0[e]:
                continue
            follower = self.names[int(model.eq_obj1id[e])]
            leader_id = int(model.eq_obj2id[e])
            leader = self.names[leader_id] if leader_id >= 0 else None
            found.append(Follower(follower, leader,
                                  tuple(float(c) for c in model.eq_data[e, :POLYCOEF_COUNT])))
        # leaders before followers (a follower may lead another)
        ordered: list[Follower] = []
        pending = list(found)
        placed = set(self.names) - {f.follower for f in found}  # coordinates no equality moves
        while pending:
            ready = [f for f in pending if f.leader is None or f.leader in placed]
            if not ready:
                raise ValueError(
                    f"The joint equalities of {', '.join(f.follower for f in pending)} form a "
                    f"cycle; a motion can drive only an acyclic chain of followers.")
            for f in ready:
                ordered.append(f)
                placed.add(f.follower)
                pending.remove(f)
        return tuple(ordered)

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """The position of coordinate ``name``.

        Raises:
            ValueError: no such coordinate (the message lists the nearest names).
        """
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(f"Unknown coordinate {name!r}{nearest_names(name, self.names)}; the "
                             f"model's coordinates are {', '.join(self.names)}.") from None

    def kind(self, name: str) -> CoordinateKind:
        """The kind (rotational or translational) of coordinate ``name``."""
        return self.kinds[self.index(name)]

    def full_trajectory(self, coordinates: Sequence[str], q: np.ndarray, qdot: np.ndarray,
                        qddot: np.ndarray, *, held: Mapping[str, float] | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
        """Every coordinate over time from the ones a motion gives.

        Args:
            coordinates: ``(K,)`` names of the coordinates given.
            q, qdot, qddot: ``(N, K)`` their values (rad or m), speeds (/s), accelerations (/s²).
            held: values (rad or m) at which to hold coordinates the motion does not give;
                the others not given are held at ``qpos0``. A joint-equality follower that is
                neither given nor in ``held`` follows its leader (moving or held); a follower of
                a moving leader may not be in ``held``.

        Returns:
            ``(Q, Qdot, Qddot, held_names)``: ``(N, C)`` arrays in this object's order, and the
            names of the coordinates that stand still (neither given nor following a moving
            leader).

        Raises:
            ValueError: an unknown name, a name given twice, or a held value for a given or
                following coordinate.
        """
        held = dict(held or {})
        given = [self.index(c) for c in coordinates]
        if len(set(given)) != len(given):
            twice = sorted({c for c in coordinates if list(coordinates).count(c) > 1})
            raise ValueError(f"Coordinates {twice} are given twice; give each once.")
        n = np.shape(q)[0]
        Q = np.tile(self.qpos0, (n, 1))
        Qd = np.zeros((n, len(self)))
        Qdd = np.zeros((n, len(self)))
        Q[:, given], Qd[:, given], Qdd[:, given] = q, qdot, qddot
        given_names = {self.names[i] for i in given}
        for name, value in held.items():
            if self.index(name) in given:
                raise ValueError(f"Coordinate {name!r} is given by the motion and cannot also be "
                                 f"held: remove it from held.")
            Q[:, self.index(name)] = float(value)
        moving = set(given_names)
        for f in self.followers:  # leaders first
            if f.follower in given_names:
                continue  # the motion's own values
            if f.follower in held:
                if f.leader in moving:
                    raise ValueError(f"Coordinate {f.follower!r} follows {f.leader!r} (a joint "
                                     f"equality), which moves: it cannot be held; remove it from "
                                     f"held.")
                continue
            i = self.index(f.follower)
            if f.leader is None:  # an equality that fixes the joint at q0 + c0
                Q[:, i] = self.qpos0[i] + f.coefficients[0]
                continue
            lead = self.index(f.leader)
            x = Q[:, lead] - self.qpos0[lead]
            c = f.coefficients
            slope = polycoef_slope(c, x)
            curvature = (12.0 * c[4] * x + 6.0 * c[3]) * x + 2.0 * c[2]  # d²/dx² of the polynomial
            Q[:, i] = self.qpos0[i] + polycoef_value(c, x)
            Qd[:, i] = slope * Qd[:, lead]
            Qdd[:, i] = curvature * Qd[:, lead] ** 2 + slope * Qdd[:, lead]
            if f.leader in moving:
                moving.add(f.follower)
        held_names = tuple(nm for nm in self.names if nm not in moving)
        return Q, Qd, Qdd, held_names
