"""Fast statics and force sharing for many postures at once, equal to the reference path.

The reference path (:class:`limbsim.statics.mechanics.StaticsSolver` and
:class:`limbsim.sharing.ForceSharingProblem`) solves one posture per call: a few MuJoCo calls
from Python, then a cvxpy re-solve with Clarabel. This module computes the same numbers for
``N`` postures at once:

* :class:`FastStatics` runs MuJoCo's position and velocity stages (``mjSTAGE_VEL``: kinematics,
  tendons, and the recursive Newton-Euler bias force) for a whole chunk of postures in one call
  of :class:`mujoco.batch.Batch` (C threads, no Python per posture, no allocation per posture),
  on the statics-only model of :mod:`limbsim.statics.statics_model` (no actuators, no visual geoms, no
  path points that change no moment arm; checked equal to the full model when built).
  Gravity is MuJoCo's ``qfrc_bias`` at ``qvel = 0``, which is ``mj_rne(m, d, 0)``: that equals
  ``mj_inverse``'s ``qfrc_inverse`` at ``qvel = qacc = 0`` when the model has no passive forces
  at rest, which the constructor checks against ``mj_inverse`` itself. Moment arms come from
  MuJoCo's sparse ``ten_J`` by gathering, per moment arm, the few entries it sums; load torques
  from the joint axes and anchors, ``(axis x (p - anchor)) . f``.
* :class:`FastSharing` (the dual Newton method of force sharing, F01-F03, vectorised over
  postures) lives in :mod:`limbsim.sharing.dual_newton` and is re-exported here with its
  constants; its results equal the reference's within 1e-6 relative objective (or 1e-12 of the
  objective at 10 % of Fmax, if larger) and 1e-6 N per muscle (:data:`FAST_EQUALS_REFERENCE`).

Example::

    import numpy as np
    import limbsim
    from limbsim.statics.batched import FastSharing, FastStatics

    model = limbsim.load_model()
    q = np.radians([[0, 90, 0], [0, 60, 10], [0, 120, -20]])        # (N, 3) joint angles, rad
    statics = FastStatics(model).compute(q, [limbsim.downward_load(30.0)])
    A, _, _ = statics.paper_system(model.default_balanced)           # (N, J, K) m
    problem = limbsim.ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=("elbow", "wrist"),
        fmax_N=model.muscle_parameters.fmax_N, pcsa_m2=model.muscle_parameters.pcsa_m2, objective="F02")
    batch = FastSharing(problem).solve_batch(A, statics.required_torque_Nm[:, 1:])
    batch.forces_N            # (N, K) N
    batch.result(0)           # a SharingResult, as problem.solve(A[0], tau[0]) returns
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from limbsim.mujoco_import import mujoco  # first: MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.elements import ANGLE_TOLERANCE_RAD
from limbsim.model.model import Model
from limbsim.statics.mechanics import (BodyMoment, PointLoad, Statics, gravity_torque)
# the dual Newton method, moved to limbsim.sharing.dual_newton: re-exported for those who import it
# from here (the batched statics above it and the force sharing below meet in limbsim.solve.posture_solver)
from limbsim.sharing.dual_newton import (DEFAULT_CHUNK, EQUILIBRIUM_RTOL, FAST_EQUALS_REFERENCE,
                                         FAST_EQUALS_REFERENCE_ATOL, FAST_EQUALS_REFERENCE_FORCE_N,
                                         FAST_EQUALS_REFERENCE_RTOL, FAST_OBJECTIVES,
                                         NEWTON_MAX_ITERATIONS, SOLVER_NAME, FastSharing)
from limbsim.statics.statics_model import StaticsModel, probe_postures, statics_model, statics_stages

import mujoco.batch  # noqa: E402

__all__ = [
    "BodyMomentArray",
    "DEFAULT_CHUNK",
    "EQUILIBRIUM_RTOL",
    "FAST_EQUALS_REFERENCE",
    "FAST_EQUALS_REFERENCE_ATOL",
    "FAST_EQUALS_REFERENCE_FORCE_N",
    "FAST_EQUALS_REFERENCE_RTOL",
    "FAST_OBJECTIVES",
    "FastSharing",
    "FastStatics",
    "GRAVITY_CHECK_TOL_NM",
    "NEWTON_MAX_ITERATIONS",
    "PointLoadArray",
    "SOLVER_NAME",
]

_dot = getattr(np.dot, "_implementation", np.dot)
"""``np.dot`` without its ``__array_function__`` dispatch (NEP 18's ``_implementation``, ~0.3 µs
a call; plain ``np.dot`` where numpy has no such attribute): compute_one's products, all of
plain float64 arrays."""

GRAVITY_CHECK_TOL_NM = 1e-12
"""N·m; the constructor's check that ``qfrc_bias`` at rest equals ``mj_inverse``'s
``qfrc_inverse`` (they run the same recursive Newton-Euler code: observed 0 difference)."""


# --------------------------------------------------------------------------- loads per posture


def _magnitudes(force: np.ndarray) -> np.ndarray:
    """Lengths of (3,) or (N, 3) force vectors without overflow (1e300 N has length 1e300, not
    inf as sqrt(sum of squares) would give): scaled by the largest component first."""
    largest = np.max(np.abs(force), axis=-1)
    scale = np.where(largest > 0, largest, 1.0)
    return largest * np.sqrt(np.sum((force / scale[..., None] if force.ndim == 2 else force / scale)
                                    ** 2, axis=-1))


def _rows_of_vectors(value: Any, name: str, what: str) -> np.ndarray:
    v = np.array(value, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"{what} of {name} needs shape (N, 3), one world-frame vector per "
                         f"posture; got shape {v.shape}.")
    bad = None if np.isfinite(v).all() else np.argwhere(~np.isfinite(v))
    if bad is not None:
        raise ValueError(f"{what} of {name} is not finite at posture {int(bad[0, 0])}: "
                         f"{v[bad[0, 0]].tolist()}; give numbers in SI units.")
    v.setflags(write=False)
    return v


@dataclasses.dataclass(frozen=True, eq=False)
class PointLoadArray:
    """A point force at one site that differs per posture.

    Attributes:
        site: a site of the model, e.g. ``"hand_end"``.
        force_N: (N, 3) world-frame force per posture, N.
    """

    site: str
    force_N: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_N", _rows_of_vectors(self.force_N, self.site, "Force"))

    @classmethod
    def downward(cls, newtons: Any, site: str = "hand_end") -> PointLoadArray:
        """Weights of ``newtons`` (N,) N hanging at ``site``, straight down (-Z)."""
        w = np.array(newtons, dtype=float)
        if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"Loads need shape (N,) of finite non-negative newtons; got "
                             f"shape {w.shape}" + ("" if w.ndim != 1 else
                                                   f" with minimum {np.nanmin(w) if w.size else 0}")
                             + ".")
        force = np.zeros((w.size, 3))
        force[:, 2] = -w
        return cls(site, force)


@dataclasses.dataclass(frozen=True, eq=False)
class BodyMomentArray:
    """A pure moment on one segment that differs per posture.

    Attributes:
        body: the segment (``arm``, ``forearm`` or ``hand``).
        moment_Nm: (N, 3) world-frame moment per posture, N·m.
    """

    body: str
    moment_Nm: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "moment_Nm",
                           _rows_of_vectors(self.moment_Nm, self.body, "Moment"))


LoadItem = PointLoad | BodyMoment | PointLoadArray | BodyMomentArray


# --------------------------------------------------------------------------- statics


def _entry_layout(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(tendons, dofs) of each stored ``ten_J`` entry.

    The only place that knows how MuJoCo lays out the sparse ``ten_J`` (MuJoCo >= 3.6 stores it
    compressed, its pattern in the model): each stored entry is placed by
    ``mju_sparse2dense`` itself, so the layout is MuJoCo's, not an assumption of ours.
    """
    nnz = int(m.ten_J_rownnz.sum())
    tendons, dofs = np.zeros(nnz, dtype=np.intp), np.zeros(nnz, dtype=np.intp)
    values = np.zeros(nnz)
    dense = np.zeros((m.ntendon, m.nv))
    for e in range(nnz):
        values[:] = 0.0
        values[e] = 1.0
        mujoco.mju_sparse2dense(dense, values, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        (tendons[e],), (dofs[e],) = np.nonzero(dense)
    return tendons, dofs


def _moment_arm_operator(layout: tuple[np.ndarray, np.ndarray], ntendon: int,
                         coupling: np.ndarray) -> np.ndarray:
    """(nnz, 3 K) S with ``moment_arms.reshape(3 K) = ten_J_values @ S``, ``r = -dL/dq``
    (``layout``: the stored entries placed by :func:`_entry_layout`)."""
    tendons, dofs = layout
    operator = np.zeros((len(tendons), 3 * ntendon))
    for j in range(3):  # r[j, k] = -sum_v dL_k/dqvel_v coupling[v, j]
        operator[np.arange(len(tendons)), j * ntendon + tendons] = -coupling[dofs, j]
    return operator


def _follower_entries(layout: tuple[np.ndarray, np.ndarray], followers
                      ) -> tuple[np.ndarray, ...]:
    """(entries, tendons, followers) of the stored ``ten_J`` entries (``layout``:
    :func:`_entry_layout`) on the dof of a polynomial follower
    (:class:`~limbsim.model.elements.PolynomialFollower`): their moment-arm terms
    ``-ten_J[t, dof] * slope(q)`` vary with the posture, so the constant operator leaves them
    out and :func:`_follower_terms` adds them."""
    tendons, dofs = layout
    index = {f.dof_index: i for i, f in enumerate(followers)}
    entries = np.flatnonzero(np.isin(dofs, list(index)))
    return (entries, tendons[entries],
            np.array([index[int(v)] for v in dofs[entries]], dtype=np.intp))


def _follower_terms(followers, entries: tuple[np.ndarray, ...], q: np.ndarray,
                    ten_J: np.ndarray | None, arms: np.ndarray | None,
                    generalised: list[np.ndarray], torques: list[np.ndarray]) -> None:
    """Add the polynomial followers' chain-rule terms at joint angles q (N, 3): to the moment
    arms (N, 3 K) from the ``ten_J`` values (N, nnz) when given, and to each torque (N, 3) from
    its generalised force (N, nv)."""
    if not followers:
        return
    slope = np.stack([f.slope(q[:, f.joint_index]) for f in followers], axis=1)  # (N, F)
    if arms is not None:
        k = arms.shape[1] // 3
        e, t, fi = entries
        joint = np.array([followers[i].joint_index for i in fi], dtype=np.intp)
        np.subtract.at(arms, (slice(None), joint * k + t), ten_J[:, e] * slope[:, fi])
    for force, torque in zip(generalised, torques):
        for i, f in enumerate(followers):
            torque[:, f.joint_index] += force[:, f.dof_index] * slope[:, i]


def _sparse_columns(operator: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(columns, M) entry indices and weights of each column of a sparse operator, padded
    with weight 0: ``values @ operator == Σ_m values[:, index[:, m]] * weight[:, m]``.

    Each moment arm sums at most a few ``ten_J`` entries (one per dof its tendon spans that
    maps to the joint), so gathering them costs ~K J M multiplications per posture instead of
    the nnz K J of the dense product.
    """
    nonzero = [np.flatnonzero(operator[:, c]) for c in range(operator.shape[1])]
    width = max(1, max(len(e) for e in nonzero))
    index = np.zeros((operator.shape[1], width), dtype=np.intp)
    weight = np.zeros((operator.shape[1], width))
    for c, entries in enumerate(nonzero):
        index[c, :len(entries)] = entries
        weight[c, :len(entries)] = operator[entries, c]
    return index, weight


def _apply_columns(values: np.ndarray, gather: tuple[np.ndarray, np.ndarray],
                   out: np.ndarray) -> None:
    """out (n, columns) = values (n, nnz) @ operator, from :func:`_sparse_columns`."""
    index, weight = gather
    np.multiply(values[:, index[:, 0]], weight[:, 0], out=out)
    for m in range(1, index.shape[1]):
        out += values[:, index[:, m]] * weight[:, m]


def _descends(m: mujoco.MjModel) -> np.ndarray:
    """(nbody, nv) True where dof v moves body b (v's body is b or an ancestor of b)."""
    out = np.zeros((m.nbody, m.nv), dtype=bool)
    for b in range(m.nbody):
        chain = set()
        a = b
        while a > 0:
            chain.add(a)
            a = int(m.body_parentid[a])
        out[b] = [int(m.dof_bodyid[v]) in chain for v in range(m.nv)]
    return out


class FastStatics:
    """MuJoCo statics of many postures per call, equal to :class:`~limbsim.statics.mechanics.StaticsSolver`.

    Args:
        model: the loaded model (a copy of its MuJoCo model is taken now: later edits of
            ``model.mj_model`` are not seen).
        chunk_size: postures per MuJoCo batch call (see :data:`DEFAULT_CHUNK`).
        threads: MuJoCo threads across the postures of a chunk (``mujoco.batch``); 1 keeps to
            the calling thread, 0 uses every CPU.
        statics: ``statics_model(model)`` to run on, when one is at hand (several engines of
            one model can share it); built now when None.

    Attributes:
        statics_model: the MuJoCo model the batch runs on and how it relates to the loaded one
            (:class:`~limbsim.statics.statics_model.StaticsModel`: ``reduced``, ``note``).

    Raises:
        ValueError: ``chunk_size`` or ``threads`` is not a positive integer (threads: >= 0),
            ``statics`` is not a statics model of ``model`` (other bodies, dofs or tendons), or
            the model has forces at rest other than gravity (springs, gravity compensation),
            so that ``mj_rne`` would not equal ``mj_inverse``: use ``StaticsSolver``.

    Not thread-safe: use one per thread or process.
    """

    def __init__(self, model: Model, *, chunk_size: int = DEFAULT_CHUNK,
                 threads: int = 1, statics: StaticsModel | None = None) -> None:
        if not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
            raise ValueError(f"chunk_size must be a positive integer; got {chunk_size!r}.")
        if not (isinstance(threads, (int, np.integer)) and threads >= 0):
            raise ValueError(f"threads must be an integer >= 0 (0: every CPU); got {threads!r}.")
        self.model = model
        m = self._m = copy.copy(model.mj_model)
        self.chunk_size = int(chunk_size)
        if statics is None:
            statics = statics_model(model)
        reduced = statics.mj_model
        sizes = ("nbody", "njnt", "nv", "ntendon")
        if [getattr(reduced, n) for n in sizes] != [getattr(m, n) for n in sizes]:
            raise ValueError(f"statics has {', '.join(f'{n}={getattr(reduced, n)}' for n in sizes)}"
                             f" but the model {', '.join(f'{n}={getattr(m, n)}' for n in sizes)}; "
                             f"pass statics_model(model) of this model, or None.")
        self.statics_model = statics
        self._length_offset = self.statics_model.length_offset_m
        self._batch = mujoco.batch.Batch(reduced, nsim=self.chunk_size, nthread=int(threads))
        self._qpos = self._batch.bind("qpos")
        self._batch.bind("qvel")[:] = 0.0  # statics: at rest, so qfrc_bias is gravity alone
        self._ten_length = self._batch.bind("ten_length")
        self._ten_J = self._batch.bind("ten_J")
        self._qfrc_bias = self._batch.bind("qfrc_bias")
        self._xpos = self._batch.bind("xpos")
        self._xmat = self._batch.bind("xmat")
        self._xanchor = self._batch.bind("xanchor")
        self._xaxis = self._batch.bind("xaxis")
        self._coupling = np.array(model.coupling, dtype=float)
        layout = _entry_layout(reduced)
        self._operator = _moment_arm_operator(layout, reduced.ntendon, self._coupling)  # (nnz, 3 K)
        self._followers = tuple(model.followers)
        self._follower_entries = _follower_entries(layout, self._followers)
        # compute_one's plain-Python form of the same: per follower (qpos address, joint, dof,
        # c0..c4, [(moment-arm index, ten_J entry), ...])
        entries = list(zip(*(a.tolist() for a in self._follower_entries)))
        self._follower_one = [
            (f.qpos_index, f.joint_index, f.dof_index, *map(float, f.coefficients),
             [(f.joint_index * reduced.ntendon + t, e) for e, t, i in entries if i == n])
            for n, f in enumerate(self._followers)]
        self._gather = _sparse_columns(self._operator)
        self._moves = _descends(m)
        self._dof_joint = np.array([int(np.flatnonzero(m.jnt_dofadr == v)[0])
                                    for v in range(m.nv)])
        d = self._data = mujoco.MjData(reduced)  # compute_one's: qvel stays 0 (at rest)
        # compute_one's views of its fields (each attribute access would build a new array)
        self._one = dict(qpos=d.qpos, ten_J=d.ten_J, ten_length=d.ten_length,
                         qfrc_bias=d.qfrc_bias, xpos=d.xpos, xmat=d.xmat)
        self._jac = np.zeros((3, m.nv))
        self._term = np.empty(m.nv)  # compute_one's J^T f of one load
        self._sites: dict[str, tuple] = {}  # load site -> _site_views
        self._check_gravity()

    @property
    def threads(self) -> int:
        return self._batch.nthread

    def _check_gravity(self) -> None:
        """qfrc_bias at rest must be mj_inverse's qfrc_inverse (no passive forces at rest)."""
        m = self._m
        probe = probe_postures(self.model)
        fast = self.compute(probe).gravity_torque_Nm
        d = mujoco.MjData(m)
        for q, g in zip(probe, fast):
            d.qpos[:] = self.model.qpos_of(q)
            ref = gravity_torque(m, d, self.model.coupling_at(q))  # mj_inverse at rest
            if np.max(np.abs(ref - g)) > GRAVITY_CHECK_TOL_NM:
                raise ValueError(
                    f"The model has generalised forces at rest other than gravity (mj_inverse "
                    f"gives {ref.tolist()} N·m, the bias force {g.tolist()} N·m at joint angles "
                    f"{q.tolist()} rad): springs, gravity compensation or fluid forces. "
                    f"FastStatics computes gravity as the bias force; limbsim.StaticsEngine and "
                    f"PostureSolver use the mj_inverse path (StaticsSolver) for this model.")

    def check_joint_angles(self, joint_angles_rad: Any) -> np.ndarray:
        """(N, 3) joint angles, finite and inside the ranges (as ``Model.check_joint_angles``
        per row). Returns a float copy.

        Raises:
            ValueError: wrong shape, or the first bad row, joint and value.
        """
        q = np.array(joint_angles_rad, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3:
            raise ValueError(f"Joint angles need shape (N, 3) for (shoulder, elbow, wrist); got "
                             f"shape {q.shape}.")
        lo, hi = self.model.joint_ranges_rad.T
        bad = ~np.isfinite(q) | (q < lo - ANGLE_TOLERANCE_RAD) | (q > hi + ANGLE_TOLERANCE_RAD)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            try:
                self.model.check_joint_angles(q[i])
            except ValueError as e:
                raise ValueError(f"Posture {i}: {e}") from None
        return q

    def compute(self, joint_angles_rad: Any, loads: Iterable[LoadItem] = ()) -> Statics:
        """Statics of N postures (joint angles, rad) under the same or per-posture loads.

        Args:
            joint_angles_rad: (N, 3) joint angles (shoulder, elbow, wrist), rad.
            loads: :class:`~limbsim.statics.mechanics.PointLoad` and
                :class:`~limbsim.statics.mechanics.BodyMoment` act on every posture;
                :class:`PointLoadArray` and :class:`BodyMomentArray` give one vector per
                posture.

        Returns:
            The statics of every posture; row i equals ``StaticsSolver.compute(q[i], loads_i)``.

        Raises:
            ValueError: bad angles (the first bad row is named), an unknown site or body, a
                per-posture load whose length is not N.
            TypeError: a load of another type.
        """
        q = self.check_joint_angles(joint_angles_rad)
        n = q.shape[0]
        model, m = self.model, self._m
        point_items, moment_items = self._loads(loads, n)
        k, nv = m.ntendon, m.nv
        lengths = np.empty((n, k))
        arms = np.empty((n, 3 * k))
        gravity = np.empty((n, 3))
        load_q = np.zeros((n, nv))
        size = self.chunk_size
        for start in range(0, n, size):
            stop = min(start + size, n)
            c = stop - start
            ids = None if c == size else np.arange(c)
            self._qpos[:c] = model.qpos_of(q[start:stop])
            self._batch.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
            np.add(self._ten_length[:c], self._length_offset, out=lengths[start:stop])
            _apply_columns(self._ten_J[:c], self._gather, arms[start:stop])
            np.matmul(self._qfrc_bias[:c], self._coupling, out=gravity[start:stop])
            _follower_terms(self._followers, self._follower_entries, q[start:stop],
                            self._ten_J[:c], arms[start:stop], [self._qfrc_bias[:c]],
                            [gravity[start:stop]])
            if point_items or moment_items:
                self._load_chunk(point_items, moment_items, start, stop, load_q[start:stop])
        np.negative(gravity, out=gravity)
        load = load_q @ self._coupling
        _follower_terms(self._followers, self._follower_entries, q, None, None, [load_q], [load])
        total = np.zeros(n)
        for _, force in point_items:
            total += _magnitudes(force)
        per_newton = np.zeros((n, 3))
        held = total > 0
        per_newton[held] = load[held] / total[held, None]
        return Statics(
            joint_names=model.joint_names, muscle_names=model.muscle_names, angles_rad=q,
            mtu_length_m=lengths, moment_arms_m=arms.reshape(n, 3, k),
            gravity_torque_Nm=gravity, load_torque_Nm=load,
            required_torque_Nm=-(gravity + load), load_torque_per_newton_Nm=per_newton,
            load_N=total, qpos=model.qpos_of(q))

    def compute_one(self, joint_angles_rad: Sequence[float] | np.ndarray,
                    loads: Iterable[PointLoad | BodyMoment] = ()) -> Statics:
        """Statics of one posture, equal to ``StaticsSolver.compute(q, loads)`` and to a row of
        :meth:`compute`: on the same statics model, only the stages statics reads
        (``mj_kinematics``, ``mj_comPos``, ``mj_tendon``, ``mj_rne`` at rest) on one ``MjData``,
        without the batch's fixed cost; load torques from ``mj_jac`` at the load point.

        Raises:
            ValueError: bad angles, an unknown site or body.
            TypeError: a load of another type.
        """
        return Statics._made(**self._compute_one_fields(joint_angles_rad, loads))

    def _compute_one_fields(self, joint_angles_rad: Sequence[float] | np.ndarray,
                           loads: Iterable[PointLoad | BodyMoment] = ()) -> dict[str, Any]:
        """:meth:`compute_one`'s Statics as the keyword arguments of ``Statics._made``: every
        array new, made for that result alone and still writable (``Statics._made`` makes them
        read-only). A one-posture solve reads the few it needs and builds the Statics only if
        its solution's ``statics`` is read (see :class:`limbsim.solve.posture_result.PostureSolution`).

        The hot path of a one-posture solve: each numpy call on these 3- to 69-entry arrays
        costs more than its arithmetic, so the products are ``np.dot`` (the same BLAS call as
        ``@``, bit for bit, for less of numpy's dispatch; :data:`_dot`), written into this
        engine's buffers where they are not the result's, the followers' terms run on Python
        floats, and each load site's MjData views are looked up once.

        Raises:
            ValueError: bad angles, an unknown site or body.
            TypeError: a load of another type.
        """
        model = self.model
        q = model.check_joint_angles(joint_angles_rad)
        m, d, view = self.statics_model.mj_model, self._data, self._one
        coupling = self._coupling
        qpos = view["qpos"]
        _dot(coupling, q, out=qpos)
        followers = self._follower_one  # PolynomialFollower.value and .slope, inlined
        if followers:
            angles = q.tolist()
            for qi, j, _dof, c0, c1, c2, c3, c4, _entries in followers:
                x = angles[j]
                qpos[qi] = (((c4 * x + c3) * x + c2) * x + c1) * x + c0
        bias = view["qfrc_bias"]
        statics_stages(m, d, bias)
        ten_J = view["ten_J"]
        arms = _dot(ten_J, self._operator)
        gravity = _dot(bias, coupling)
        slopes = []
        for _qi, j, dof, _c0, c1, c2, c3, c4, entries in followers:
            # the chain rule through the polynomial followers (a few scalars)
            x = angles[j]
            slope = ((4.0 * c4 * x + 3.0 * c3) * x + 2.0 * c2) * x + c1
            slopes.append(slope)
            for a, e in entries:  # on Python floats, as numpy's scalars compute them
                arms[a] = arms.item(a) - ten_J.item(e) * slope
            gravity[j] = gravity.item(j) + bias.item(dof) * slope
        np.negative(gravity, out=gravity)
        total = 0.0
        if loads:
            # the loads' generalised force, summed from 0: the first term lands in place and
            # += 0.0 turns its -0.0 to 0.0, as 0.0 + term does (bit for bit, one call less)
            generalised = None
            jac, term = self._jac, self._term
            for item in loads:
                if isinstance(item, PointLoad):
                    place = self._sites.get(item.site)
                    if place is None:
                        place = self._site_views(item.site)
                    body, local, xpos, xmat, point = place
                    # the site's world position, as mj_kinematics: xpos + xmat @ site_pos
                    _dot(xmat, local, out=point)
                    point += xpos
                    mujoco.mj_jac(m, d, jac, None, point, body)
                    force = item.force_N
                    total += math.hypot(*force)
                    vector = np.asarray(force)
                elif isinstance(item, BodyMoment):
                    mujoco.mj_jacBody(m, d, None, jac, model.body_id(item.body))
                    vector = np.asarray(item.moment_Nm)
                else:
                    raise TypeError(f"Loads must be PointLoad or BodyMoment; got {item!r}.")
                if generalised is None:
                    generalised = _dot(jac.T, vector)
                    generalised += 0.0
                else:
                    _dot(jac.T, vector, out=term)
                    generalised += term
            if generalised is None:  # an empty iterable that was not empty-looking
                generalised = np.zeros(coupling.shape[0])
            load = _dot(generalised, coupling)
            for (_qi, j, dof, *_rest), slope in zip(followers, slopes):
                load[j] = load.item(j) + generalised.item(dof) * slope
        else:
            load = np.zeros(3)
        required = gravity + load
        np.negative(required, out=required)
        return dict(  # every array below is new, made for this result alone
            joint_names=model.joint_names, muscle_names=model.muscle_names, angles_rad=q,
            mtu_length_m=view["ten_length"] + self._length_offset,
            moment_arms_m=arms.reshape(3, -1), gravity_torque_Nm=gravity, load_torque_Nm=load,
            required_torque_Nm=required,
            load_torque_per_newton_Nm=load / total if total > 0 else np.zeros(3),
            load_N=np.array(total), qpos=qpos.copy())

    def _site_views(self, site_name: str) -> tuple[int, np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
        """compute_one's (body, local position, views of the body's ``xpos`` and ``xmat`` (3, 3)
        in its MjData, and a buffer for the world point) of a load site, kept for later calls."""
        site = self.model.site_id(site_name)
        body = int(self._m.site_bodyid[site])
        place = self._sites[site_name] = (body, self._m.site_pos[site].copy(), self._data.xpos[body],
                                          self._data.xmat[body].reshape(3, 3), np.empty(3))
        return place

    def _loads(self, loads: Iterable[LoadItem], n: int
               ) -> tuple[list[tuple[int, np.ndarray]], list[tuple[int, np.ndarray]]]:
        """(site or body id, (3,) or (N, 3) vector) of the point forces and of the moments."""
        points, moments = [], []
        for item in loads:
            if isinstance(item, PointLoad):
                points.append((self.model.site_id(item.site), np.array(item.force_N)))
            elif isinstance(item, BodyMoment):
                moments.append((self.model.body_id(item.body), np.array(item.moment_Nm)))
            elif isinstance(item, (PointLoadArray, BodyMomentArray)):
                vec = item.force_N if isinstance(item, PointLoadArray) else item.moment_Nm
                if vec.shape[0] != n:
                    raise ValueError(f"{type(item).__name__} at {getattr(item, 'site', None) or item.body!r} "
                                     f"has {vec.shape[0]} rows but there are {n} postures; give "
                                     f"one vector per posture.")
                if isinstance(item, PointLoadArray):
                    points.append((self.model.site_id(item.site), vec))
                else:
                    moments.append((self.model.body_id(item.body), vec))
            else:
                raise TypeError(f"Loads must be PointLoad, BodyMoment, PointLoadArray or "
                                f"BodyMomentArray; got {item!r}.")
        return points, moments

    def _load_chunk(self, points, moments, start: int, stop: int, out: np.ndarray) -> None:
        """Adds ``J_site^T f`` and ``J_rot^T m`` (per dof) of a chunk's loads to ``out``."""
        m = self._m
        c = stop - start
        joints = self._dof_joint
        axis = self._xaxis[:c][:, joints]  # (c, nv, 3) world-frame hinge axes
        anchor = self._xanchor[:c][:, joints]  # (c, nv, 3)
        for site, force in points:
            body = int(m.site_bodyid[site])
            f = force[start:stop] if force.ndim == 2 else force
            # site position, as mj_kinematics: xpos + xmat @ site_pos
            p = self._xpos[:c, body] + self._xmat[:c, body].reshape(c, 3, 3) @ m.site_pos[site]
            lever = p[:, None, :] - anchor  # (c, nv, 3)
            torque = np.cross(lever, f[:, None, :] if f.ndim == 2 else f)  # (p - anchor) x f
            out += np.where(self._moves[body], np.einsum("cvi,cvi->cv", axis, torque), 0.0)
        for body, moment in moments:
            mo = moment[start:stop] if moment.ndim == 2 else moment
            proj = (axis @ mo[:, :, None])[..., 0] if mo.ndim == 2 else axis @ mo
            out += np.where(self._moves[body], proj, 0.0)


# --------------------------------------------------------------------------- force sharing


def slice_loads(loads: list, start: int, stop: int) -> list:
    """The loads of postures start..stop (per-posture arrays sliced, others as they are)."""
    out = []
    for item in loads:
        if isinstance(item, PointLoadArray):
            out.append(PointLoadArray(item.site, item.force_N[start:stop]))
        elif isinstance(item, BodyMomentArray):
            out.append(BodyMomentArray(item.body, item.moment_Nm[start:stop]))
        else:
            out.append(item)
    return out


def row_load(item: LoadItem, i: int) -> PointLoad | BodyMoment:
    """The load of posture i as a single-posture load item."""
    if isinstance(item, PointLoadArray):
        return PointLoad(item.site, tuple(item.force_N[i]))
    if isinstance(item, BodyMomentArray):
        return BodyMoment(item.body, tuple(item.moment_Nm[i]))
    return item
