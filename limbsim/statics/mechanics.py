"""Statics of the upper limb from MuJoCo: lengths, moment arms, gravity and load torques.

This is the only module that calls ``mj_inverse`` or densifies ``ten_J``
(:mod:`limbsim.statics.batched`, its batched twin, gathers ``ten_J``'s sparse entries itself and is tested
equal to it). It owns the sign conventions, stated here once:

- Joint angles q (rad): positive = flexion (see :mod:`limbsim.models.paper_arm.model`).
- Muscle force F (N): tension is positive. (MuJoCo reports a pulling muscle's actuator force as
  negative; limbsim never uses MuJoCo's muscle forces.)
- Moment arm r (m): ``r = -dL/dq``, the total derivative of the muscle-tendon length L through
  the bisector joints. A flexor has a positive moment arm; its tension F adds the torque r F.
- Torques (N·m) are generalised forces about the joint axes, positive = acting to flex:
  ``gravity_torque = -dE_p/dq`` (what gravity does to the limb; from ``mj_inverse`` at rest),
  ``load_torque = sum J_site^T f + J_rot^T m`` (what the external loads do).
- Equilibrium: ``R F + load_torque + gravity_torque = 0``, so the muscles must supply
  ``required_torque = -(gravity_torque + load_torque)`` and ``R F = required_torque``.
- The paper's Eq. 5, ``A F + Ā F̄ = b``: ``A = R``, ``Ā F̄ = load_torque`` and
  ``b = -gravity_torque = +dE_p/dq``. (The paper prints ``b = -dE_p/dq`` with the generalised
  force Q defined as what holds the limb up; the equation solved is the same.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Sequence

import numpy as np

from limbsim.mujoco_import import mujoco  # MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.model import Model

if TYPE_CHECKING:
    from limbsim.muscles.mujoco_muscle import MuscleCurves

__all__ = ["BodyMoment", "PointLoad", "Statics", "StaticsSolver",
           "body_moment_torque", "dense_tendon_jacobian", "downward_load",
           "gravity_torque", "joint_rows", "mean_moment_arm", "moment_arm_matrix",
           "point_load_torque"]



def _finite_vector(value, name: str, what: str) -> np.ndarray:
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} {value!r} at {name} is not three numbers (x, y, z); give them "
                         f"in SI units in the world frame.") from None
    if v.shape != (3,):
        raise ValueError(f"{what} needs 3 components (x, y, z) in the world frame; got shape "
                         f"{v.shape} for {name}.")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what} {v.tolist()} at {name} is not finite; give numbers in SI units.")
    return v


@dataclass(frozen=True)
class PointLoad:
    """An external force applied at a site, on every model (the paper's arm and any MuJoCo
    model; ``SiteLoad`` is this same class under the name MuJoCo models first had for it).

    Attributes:
        site: a site of the model, e.g. ``"hand_end"`` (the paper's arm) or ``"mc3_head_r"``
            (myoArm).
        force_N: (3,) force in the world frame, N; ``(0, 0, -30)`` is 30 N straight down
            (MuJoCo's default gravity points along -z).

    Raises:
        ValueError: a force that is not three finite numbers. (A force of any finite size is a
            load: the paper's arm answers one beyond what it holds as INFEASIBLE with its
            largest holdable load; a MuJoCo model refuses one whose square overflows,
            :data:`limbsim.statics.general.LARGEST_SQUARABLE`, when it is given to it.)
    """

    site: str
    force_N: tuple[float, float, float]

    def __post_init__(self) -> None:
        force = _finite_vector(self.force_N, self.site, "Force")
        object.__setattr__(self, "force_N", tuple(float(v) for v in force))


@dataclass(frozen=True)
class BodyMoment:
    """An external pure moment applied to a segment (``arm``, ``forearm`` or ``hand``).

    Attributes:
        body: the segment.
        moment_Nm: (3,) moment in the world frame, N·m.
    """

    body: str
    moment_Nm: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "moment_Nm", tuple(
            float(v) for v in _finite_vector(self.moment_Nm, self.body, "Moment")))


def downward_load(newtons: float, site: str = "hand_end") -> PointLoad:
    """A weight of ``newtons`` N hanging at ``site`` (force straight down, -Z)."""
    if (isinstance(newtons, bool) or not isinstance(newtons, (int, float, np.integer, np.floating))
            or not math.isfinite(newtons) or newtons < 0):
        raise ValueError(f"Load {newtons!r} N is not a finite non-negative number; give the "
                         f"weight in newtons (e.g. 30 for 30 N; 5 kg is 49.05 N).")
    return PointLoad(site, (0.0, 0.0, -float(newtons)))


def joint_rows(joint_names: Sequence[str], names: Iterable[str]) -> list[int]:
    """Indices of ``names`` in ``joint_names``; ValueError listing the joints if one is unknown."""
    out = []
    for n in names:
        if n not in joint_names:
            raise ValueError(f"Unknown joint {n!r}; the model has {', '.join(joint_names)}.")
        out.append(list(joint_names).index(n))
    return out


@dataclass(frozen=True, eq=False)
class Statics:
    """Geometry and torques of one posture, or of N postures (the one statics result of limbsim).

    Every model gives this type: the paper's arm (:class:`~limbsim.model.model.Model`)
    and any MuJoCo model (:class:`~limbsim.model.model.Model`). Shapes are
    written with ``...``: empty for one posture, ``(N,)`` for a batch (the first axis;
    ``len(statics)`` and ``statics[i]`` then give the batch's size and its posture ``i``).
    Signs are those of the module docstring. The arrays are read-only.

    Attributes:
        joint_names: (J,) the coordinates of the rows: the paper arm's ``(shoulder, elbow,
            wrist)``; a generic model's balanced coordinates.
        muscle_names: (K,) the muscles.
        angles_rad: (..., J) the rows' coordinate values (rad, or m for a slide joint).
        mtu_length_m: (..., K) muscle-tendon (actuator) lengths.
        moment_arms_m: (..., J, K) moment arms ``r = -dL/dq``, positive = pulls the coordinate
            towards larger values (flexes, for the paper arm).
        gravity_torque_Nm: (..., J) what gravity does.
        load_torque_Nm: (..., J) what the external loads do.
        required_torque_Nm: (..., J) what the muscles' tension must supply,
            ``-(gravity + passive + load + other_actuator)``.
        load_torque_per_newton_Nm: (..., J) the torque of the point loads scaled to 1 N of total
            magnitude (for the largest holdable load); zero without point loads.
        load_N: (...) total magnitude of the point loads [N].
        passive_torque_Nm: (..., J) what springs and ligaments do (zero for the paper arm, which
            has none).
        other_actuator_torque_Nm: (..., J) what non-muscle actuators do at zero control.
        constraint_torque_Nm: (..., J) what engaged soft constraints (joint or tendon limits)
            would add; not in the balance.
        qpos: (..., nq) MuJoCo's configuration (couplings applied), or None.
        curves: a generic model's MuJoCo muscle curves at the posture
            (:class:`~limbsim.muscles.mujoco_muscle.MuscleCurves`, arrays (..., K)); None for the paper
            arm, whose Hill curves (:mod:`limbsim.models.paper_arm.hill`) are applied by the solver.
    """

    joint_names: tuple[str, ...]
    muscle_names: tuple[str, ...]
    angles_rad: np.ndarray
    mtu_length_m: np.ndarray
    moment_arms_m: np.ndarray
    gravity_torque_Nm: np.ndarray
    load_torque_Nm: np.ndarray
    required_torque_Nm: np.ndarray
    load_torque_per_newton_Nm: np.ndarray = field(default=None, repr=False)
    load_N: np.ndarray | float = field(default=None, repr=False)
    passive_torque_Nm: np.ndarray = field(default=None, repr=False)
    other_actuator_torque_Nm: np.ndarray = field(default=None, repr=False)
    constraint_torque_Nm: np.ndarray = field(default=None, repr=False)
    qpos: np.ndarray | None = field(default=None, repr=False)
    curves: "MuscleCurves | None" = field(default=None, repr=False)

    def __post_init__(self) -> None:
        shape = np.shape(self.gravity_torque_Nm)
        for name in _ZERO_BY_DEFAULT:
            if getattr(self, name) is None:
                object.__setattr__(self, name, _read_only_zeros(shape))
        if self.load_N is None:
            object.__setattr__(self, "load_N", _read_only_zeros(shape[:-1]))
        setattr_ = object.__setattr__
        for name in _ARRAY_FIELDS:
            value = getattr(self, name)
            if value is None:
                continue
            if type(value) is np.ndarray and value.dtype == np.float64:
                if not value.flags.writeable:
                    continue  # read-only already (a view of ours, or the shared zeros)
                value = value.view()  # a view: the caller's array stays writable
            else:
                value = np.array(value, dtype=float)
            value.flags.writeable = False
            setattr_(self, name, value)

    @classmethod
    def _made(cls, *, joint_names: tuple[str, ...], muscle_names: tuple[str, ...],
              **arrays: np.ndarray) -> "Statics":
        """The statics an engine has just computed, without ``__post_init__``'s checks and views
        (the single-posture hot path): ``arrays`` are float64 arrays the engine made for this
        result alone and nobody else holds; they are made read-only here, and the absent terms
        are the shared read-only zeros."""
        self = object.__new__(cls)
        fields = self.__dict__
        fields["joint_names"] = joint_names
        fields["muscle_names"] = muscle_names
        for name, value in arrays.items():
            value.setflags(write=False)
            fields[name] = value
        zeros = _read_only_zeros(arrays["gravity_torque_Nm"].shape)
        for name in _ZERO_BY_DEFAULT:
            if name not in arrays:
                fields[name] = zeros
        fields.setdefault("qpos", None)
        fields["curves"] = None
        return self

    @property
    def batched(self) -> bool:
        """True for the statics of N postures (a leading batch axis on every array)."""
        return self.moment_arms_m.ndim == 3

    def __len__(self) -> int:
        if not self.batched:
            raise TypeError("The statics of one posture have no length; len() is for a batch.")
        return self.moment_arms_m.shape[0]

    def __getitem__(self, i: int) -> "Statics":
        """The statics of posture ``i`` of a batch."""
        if not self.batched:
            raise TypeError("The statics of one posture cannot be indexed; they are one posture.")
        n = len(self)
        if not isinstance(i, (int, np.integer)) or not -n <= i < n:
            raise IndexError(f"Posture index {i!r} is outside the batch of {n} postures.")
        values = {name: (None if getattr(self, name) is None else getattr(self, name)[i].copy())
                  for name in _ARRAY_FIELDS}
        curves = None
        if self.curves is not None:
            c = self.curves
            curves = type(c)(muscle_names=c.muscle_names, length_m=c.length_m[i],
                             fmax_N=c.fmax_N[i] if c.fmax_N.ndim == 2 else c.fmax_N,
                             active_force_N=c.active_force_N[i],
                             passive_force_N=c.passive_force_N[i])
        return Statics(joint_names=self.joint_names, muscle_names=self.muscle_names, curves=curves,
                       **values)

    @classmethod
    def stack(cls, rows: Sequence["Statics"]) -> "Statics":
        """The batch (N, ...) of N single-posture statics of one model (``stack(rows)[i]`` equals
        ``rows[i]``; the inverse of indexing).

        Raises:
            ValueError: no rows, a batched row, or rows of other joints or muscles.
        """
        if not rows:
            raise ValueError("Statics.stack needs at least one posture's statics.")
        first = rows[0]
        for r in rows:
            if r.batched or r.joint_names != first.joint_names or r.muscle_names != first.muscle_names:
                raise ValueError("Statics.stack takes single-posture statics of the same joints and muscles.")
        # np.array of equal-shaped rows stacks them as np.stack does, in one C call
        values = {name: (None if getattr(first, name) is None
                         else np.array([getattr(r, name) for r in rows], dtype=float))
                  for name in _ARRAY_FIELDS}
        curves = None
        if first.curves is not None:
            c = [r.curves for r in rows]
            curves = type(c[0])(muscle_names=c[0].muscle_names,
                                length_m=np.array([x.length_m for x in c]),
                                fmax_N=np.array([x.fmax_N for x in c]),
                                active_force_N=np.array([x.active_force_N for x in c]),
                                passive_force_N=np.array([x.passive_force_N for x in c]))
        return cls(joint_names=first.joint_names, muscle_names=first.muscle_names, curves=curves, **values)

    def joint_index(self, names: Iterable[str]) -> list[int]:
        """Row indices of the named joints (ValueError listing the joints if one is unknown)."""
        return joint_rows(self.joint_names, names)

    def paper_system(self, balanced: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The paper's ``A``, ``Ā F̄`` and ``b`` (Eqs 5-7) for the balanced joints (the paper
        arm's: ``model.default_balanced``, elbow and wrist).

        Returns:
            A (..., J, K) m, Ā F̄ (..., J) N·m, b (..., J) N·m with ``A F + Ā F̄ = b``.
        """
        idx = self.joint_index(balanced)
        return (self.moment_arms_m[..., idx, :], self.load_torque_Nm[..., idx],
                -self.gravity_torque_Nm[..., idx])

    def moment_arm(self, muscle: str, joint: str) -> float | np.ndarray:
        """The moment arm of ``muscle`` about ``joint`` [m] (an (N,) array for a batch)."""
        if muscle not in self.muscle_names:
            raise ValueError(f"Unknown muscle {muscle!r}; the model has "
                             f"{', '.join(self.muscle_names)}.")
        j = self.joint_index([joint])[0]
        value = self.moment_arms_m[..., j, self.muscle_names.index(muscle)]
        return value.copy() if self.batched else float(value)

    @property
    def muscle_passive_torque_Nm(self) -> np.ndarray:
        """(..., J) the part of the required torque the muscles' passive tension supplies,
        ``A F_PE`` (a generic model's; the paper arm's Hill curves are the solver's)."""
        if self.curves is None:
            raise ValueError("These statics carry no muscle curves (the paper arm's passive "
                             "forces come from its Hill curves, in PostureSolver's solution).")
        return np.einsum("...jk,...k->...j", self.moment_arms_m, self.curves.passive_force_N)

    def residual_Nm(self, forces_N: Any) -> np.ndarray:
        """(..., J) ``A F - required_torque`` for tensions ``F`` (..., K) [N]; zero at equilibrium."""
        forces = np.asarray(forces_N, dtype=float)
        return np.einsum("...jk,...k->...j", self.moment_arms_m, forces) - self.required_torque_Nm


_ZERO_BY_DEFAULT = ("load_torque_per_newton_Nm", "passive_torque_Nm", "other_actuator_torque_Nm",
                    "constraint_torque_Nm")
_ZEROS: dict[tuple[int, ...], np.ndarray] = {}


def _read_only_zeros(shape: tuple[int, ...]) -> np.ndarray:
    """A shared read-only array of zeros of ``shape`` (the absent terms of many statics)."""
    zeros = _ZEROS.get(shape)
    if zeros is None:
        zeros = np.zeros(shape)
        zeros.flags.writeable = False
        if len(_ZEROS) < 64:
            _ZEROS[shape] = zeros
    return zeros


_ARRAY_FIELDS = ("angles_rad", "mtu_length_m", "moment_arms_m", "gravity_torque_Nm",
                 "load_torque_Nm", "required_torque_Nm", "load_torque_per_newton_Nm", "load_N",
                 "passive_torque_Nm", "other_actuator_torque_Nm", "constraint_torque_Nm", "qpos")


def dense_tendon_jacobian(m: mujoco.MjModel, d: mujoco.MjData,
                          out: np.ndarray | None = None) -> np.ndarray:
    """dL/dqvel (ntendon, nv) from the sparse ``d.ten_J`` (MuJoCo >= 3.6 stores it sparse, its
    pattern in the model). Needs the tendon stage (``mj_tendon`` or ``mj_inverse``) done."""
    if out is None:
        out = np.zeros((m.ntendon, m.nv))
    mujoco.mju_sparse2dense(out, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
    return out


def mean_moment_arm(length_from_m: Any, length_to_m: Any, angle_from_rad: Any,
                    angle_to_rad: Any) -> Any:
    """The mean moment arm over a step of a joint angle from the muscle-tendon lengths at its
    two ends, ``-(L2 - L1) / (q2 - q1)`` (m; this module's sign: positive flexes)."""
    return -(np.asarray(length_to_m) - np.asarray(length_from_m)) / (
        np.asarray(angle_to_rad) - np.asarray(angle_from_rad))


def moment_arm_matrix(m: mujoco.MjModel, d: mujoco.MjData, coupling: np.ndarray,
                      ten_J: np.ndarray | None = None) -> np.ndarray:
    """Moment arms (ncoord, ntendon) m, ``r = -dL/dq`` with ``qvel = coupling @ qdot``
    (``ten_J``: an optional (ntendon, nv) buffer for the dense tendon Jacobian)."""
    return -(dense_tendon_jacobian(m, d, ten_J) @ coupling).T


def gravity_torque(m: mujoco.MjModel, d: mujoco.MjData, coupling: np.ndarray) -> np.ndarray:
    """Generalised gravity force (ncoord,) N·m at ``d.qpos``, from ``mj_inverse`` at rest.

    Sets qvel = qacc = 0 (statics: after ``mj_forward`` qacc would hold the free-fall
    acceleration) and runs ``mj_inverse``; then ``qfrc_inverse`` is the force that holds the
    limb still, and gravity's own generalised force is its negative. Constraints and contacts
    must be disabled in ``m`` so that no constraint force enters (:func:`limbsim.load_model`
    does this).
    """
    d.qvel[:] = 0.0
    d.qacc[:] = 0.0
    mujoco.mj_inverse(m, d)
    return -(coupling.T @ d.qfrc_inverse)


def point_load_torque(m: mujoco.MjModel, d: mujoco.MjData, coupling: np.ndarray, site: int,
                      force: np.ndarray, jacp: np.ndarray | None = None) -> np.ndarray:
    """Generalised force (ncoord,) of a world-frame force (3,) N applied at a site: ``J^T f``."""
    if jacp is None:
        jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, site)
    return coupling.T @ (jacp.T @ np.asarray(force, dtype=float))


def body_moment_torque(m: mujoco.MjModel, d: mujoco.MjData, coupling: np.ndarray, body: int,
                       moment: np.ndarray, jacr: np.ndarray | None = None) -> np.ndarray:
    """Generalised force (ncoord,) of a world-frame pure moment (3,) N·m on a body."""
    if jacr is None:
        jacr = np.zeros((3, m.nv))
    mujoco.mj_jacBody(m, d, None, jacr, body)
    return coupling.T @ (jacr.T @ np.asarray(moment, dtype=float))


class StaticsSolver:
    """The reference path of :class:`limbsim.statics.engine.StaticsEngine` for the paper arm: one
    posture per call through ``mj_inverse``, with one preallocated ``MjData``. Users call the
    engine (or :func:`limbsim.compute_statics`); it runs this path where the batched one
    (:class:`limbsim.statics.batched.FastStatics`) cannot hold (a model with forces at rest).

    Not thread-safe: use one per thread or process.
    """

    def __init__(self, model: Model) -> None:
        self.model = model
        m = model.mj_model
        self._m = m
        self._d = mujoco.MjData(m)
        self._ten_J = np.zeros((m.ntendon, m.nv))
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))

    def set_posture(self, joint_angles_rad: Sequence[float] | np.ndarray) -> np.ndarray:
        """Validate the angles, set qpos and run MuJoCo's inverse dynamics at rest.

        Returns the gravity torque (3,) N·m; tendon lengths, ``ten_J`` and site positions of
        the posture are then in the solver's ``MjData``.
        """
        return self._pose(joint_angles_rad)[2]

    def _pose(self, joint_angles_rad: Sequence[float] | np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`set_posture`, returning (checked angles, ``coupling_at`` them, gravity)."""
        q = self.model.check_joint_angles(joint_angles_rad)
        self._d.qpos[:] = self.model.qpos_of(q)
        coupling = self.model.coupling_at(q)
        return q, coupling, gravity_torque(self._m, self._d, coupling)

    def compute(self, joint_angles_rad: Sequence[float] | np.ndarray,
                loads: Iterable[PointLoad | BodyMoment] = ()) -> Statics:
        """Statics of one posture. See the module docstring for signs."""
        model, m, d = self.model, self._m, self._d
        q, C, gravity = self._pose(joint_angles_rad)
        lengths = d.ten_length.copy()
        R = moment_arm_matrix(m, d, C, self._ten_J)  # (3, K), chain rule via C
        load = np.zeros(3)
        per_newton = np.zeros(3)
        total = 0.0
        for item in loads:
            if isinstance(item, PointLoad):
                tau = point_load_torque(m, d, C, model.site_id(item.site), item.force_N,
                                        self._jacp)
                total += math.hypot(*item.force_N)  # no overflow at 1e300 N
            elif isinstance(item, BodyMoment):
                tau = body_moment_torque(m, d, C, model.body_id(item.body), item.moment_Nm,
                                         self._jacr)
            else:
                raise TypeError(f"Loads must be PointLoad or BodyMoment; got {item!r}.")
            load += tau
        if total > 0:
            per_newton = load / total
        return Statics(
            joint_names=model.joint_names, muscle_names=model.muscle_names, angles_rad=q,
            mtu_length_m=lengths, moment_arms_m=R, gravity_torque_Nm=gravity,
            load_torque_Nm=load, required_torque_Nm=-(gravity + load),
            load_torque_per_newton_Nm=per_newton, load_N=total, qpos=d.qpos.copy())

    def site_position(self, site: str) -> np.ndarray:
        """World position (3,) m of a site in the posture last set."""
        return self._d.site_xpos[self.model.site_id(site)].copy()

