"""Fast statics and force sharing for many postures at once, equal to the reference path.

The reference path (:class:`limbsim.mechanics.StaticsSolver` and
:class:`limbsim.sharing.ForceSharingProblem`) solves one posture per call: a few MuJoCo calls
from Python, then a cvxpy re-solve with Clarabel. This module computes the same numbers for
``N`` postures at once:

* :class:`FastStatics` runs MuJoCo's position and velocity stages (``mjSTAGE_VEL``: kinematics,
  tendons, and the recursive Newton-Euler bias force) for a whole chunk of postures in one call
  of :class:`mujoco.batch.Batch` (C threads, no Python per posture, no allocation per posture),
  on the statics-only model of :mod:`limbsim.statics_model` (no actuators, no visual geoms, no
  path points that change no moment arm; checked equal to the full model when built).
  Gravity is MuJoCo's ``qfrc_bias`` at ``qvel = 0``, which is ``mj_rne(m, d, 0)``: that equals
  ``mj_inverse``'s ``qfrc_inverse`` at ``qvel = qacc = 0`` when the model has no passive forces
  at rest, which the constructor checks against ``mj_inverse`` itself. Moment arms come from
  MuJoCo's sparse ``ten_J`` by gathering, per moment arm, the few entries it sums; load torques
  from the joint axes and anchors, ``(axis x (p - anchor)) . f``.
* :class:`FastSharing` solves the force-sharing problem of a
  :class:`~limbsim.sharing.ForceSharingProblem` -- the cvxpy formulation stays the model and the
  reference -- for the separable objectives F01 ``ΣF²``, F02 ``Σ(F/PCSA)³`` and F03
  ``Σ(F/Fmax)²`` with box bounds, by a damped Newton method on the ``J``-dimensional dual,
  vectorised over postures with numpy.

The dual method, in the reference's scaled unknowns ``x = F / Fmax`` and scaled objective
``Σ c_k x_k^p`` (``p = 2`` for F01 and F03, ``p = 3`` for F02; ``c`` from the cvxpy problem's
weights): for a dual vector ``ν`` (J,) each muscle's Lagrangian term
``c x^p - (Ãᵀν)_k x`` is minimised over ``[lo_k, hi_k]`` in closed form,

    x_k(ν) = clip(s_k / (2 c_k), lo_k, hi_k)               p = 2,   s = Ãᵀν
    x_k(ν) = clip(sqrt(max(s_k, 0) / (3 c_k)), lo_k, hi_k)  p = 3,

and ``ν`` is found by maximising the concave dual ``g(ν)``, whose gradient is the equilibrium
residual ``τ - Ã x(ν)``: Newton steps with the Jacobian ``Ã diag(dx/ds) Ãᵀ`` over the free
muscles, a line search on ``g`` (curvature condition on its directional derivative), and a
Farkas certificate for loads that cannot be held. At convergence ``x(ν)`` satisfies every KKT
condition except equilibrium exactly (it is within bounds and minimises the Lagrangian by
construction), and equilibrium to ``EQUILIBRIUM_RTOL``. Postures that are certified
infeasible get the reference's own infeasibility analysis (the deficit LP and the largest load);
postures that do not converge within ``NEWTON_MAX_ITERATIONS`` are solved by the cvxpy
reference; both are recorded per posture (``fallback``). The results equal the reference's
within 1e-6 relative objective (or 1e-12 of the objective at 10 % of Fmax, if larger) and 1e-6 N
per muscle (:data:`FAST_EQUALS_REFERENCE`; the floor matters only at torques near zero, see
:data:`FAST_EQUALS_REFERENCE_ATOL`; tested on grids of postures and loads, including light
loads in low-torque postures, torques of 1e-6 N·m and loads 1e-5 either side of the largest
holdable load; nearer to it the reference's interior point balances the torque only to ~1e-6
N·m, and where its polish does not verify, its forces may differ by more, while the objective
stays within 1e-6: see tests/test_single_posture.py).

The other objectives stay with cvxpy: OpenSim's activation power ``Σ a^p`` (separable too, but
for any real ``p >= 1``, including the linear programme ``p = 1``) and AnyBody's min-max (a
linear programme whose forces are not unique); :class:`limbsim.solve.PostureSolver` with
``backend="fast"`` keeps the cvxpy problem for them, and its results name the cvxpy solver.

Example::

    import numpy as np
    import limbsim
    from limbsim.fast import FastSharing, FastStatics

    model = limbsim.load_model()
    q = np.radians([[0, 90, 0], [0, 60, 10], [0, 120, -20]])        # (N, 3) joint angles, rad
    statics = FastStatics(model).compute(q, [limbsim.downward_load(30.0)])
    A, _, _ = statics.paper_system(model.default_balanced)           # (N, J, K) m
    problem = limbsim.ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=("elbow", "wrist"),
        fmax_N=model.muscles.fmax_N, pcsa_m2=model.muscles.pcsa_m2, objective="F02")
    batch = FastSharing(problem).solve_batch(A, statics.required_torque_Nm[:, 1:])
    batch.forces_N            # (N, K) N
    batch.result(0)           # a SharingResult, as problem.solve(A[0], tau[0]) returns
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from limbsim.mujoco_import import mujoco  # first: MuJoCo's safe import (MUJOCO_GL care)
from limbsim.joint_angle_model import ANGLE_TOLERANCE_RAD
from limbsim.joint_angle_model import JointAngleModel
from limbsim.mechanics import (BodyMoment, PointLoad, Statics, gravity_torque)
from limbsim.sharing import (OPTIMALITY_ATOL, OPTIMALITY_RTOL, Bounds, ForceSharingProblem,
                             Objective, Outcome, SharingBatch, SharingResult, Status,
                             holds_load_either_side)
from limbsim.sharing import DualNewtonMethod, register_dual_newton
from limbsim.sharing import _LOAD_HEADROOM  # the reference's own margin (outside_holdable_loads)
from limbsim.statics_model import StaticsModel, probe_postures, statics_model, statics_stages
import limbsim.fast_one as fast_one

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

SOLVER_NAME = "limbsim-dual-newton"
"""``SharingResult.solver`` of a posture solved by :class:`FastSharing`'s own method."""

FAST_OBJECTIVES = (Objective.SUM_SQUARED_FORCE, Objective.SUM_CUBED_STRESS,
                   Objective.SUM_SQUARED_NORMALIZED_FORCE)
"""Objectives :class:`FastSharing` solves (F01, F02, F03); the others need cvxpy."""

FAST_EQUALS_REFERENCE_RTOL = OPTIMALITY_RTOL
"""Relative objective difference allowed between the fast backend and the reference: the
reference's own promise for OPTIMAL (``limbsim.sharing.OPTIMALITY_RTOL``, 1e-6); the fast
method itself satisfies its KKT conditions by construction, and equilibrium to
``EQUILIBRIUM_RTOL`` of the muscles' capacity."""

FAST_EQUALS_REFERENCE_ATOL = OPTIMALITY_ATOL
"""The absolute floor of ``FAST_EQUALS_REFERENCE_RTOL``, as a fraction of the objective with
every muscle at 10 % of Fmax (``Formulation.reference_value``): the reference's own
(``limbsim.sharing.OPTIMALITY_ATOL``, 1e-12). Needed at torques near zero: the fast method
balances the torque to ``EQUILIBRIUM_RTOL`` of the capacity (~1e-10 N·m) whatever the torque, so
where a body moment leaves 1e-6 N·m to supply its objective differs from the exact one by ~1e-4
relative (seen on the paper arm with the wrist balanced, at (0.3, 1.0, 0.2) rad: F02 1.17715e-5
against 1.17726e-5 Pa³, residual 2.9e-11 N·m; at 4.3e-5 N·m ~1e-6), while the floor is ~1e3 Pa³
there."""

FAST_EQUALS_REFERENCE_FORCE_N = 1e-6
"""Force difference allowed per muscle between the fast backend and the reference [N]: both
are polished to round-off (observed <= 5e-8 N)."""

FAST_EQUALS_REFERENCE = ("within 1e-6 relative objective (or 1e-12 of the objective at 10 % of "
                         "Fmax, if larger) and 1e-6 N per muscle")
"""The one statement of how equal the fast backend is to the reference, used word for word in
the README, ``limbsim batch --help`` and the docstrings (tests check that it is)."""

DEFAULT_CHUNK = 2048
"""Postures per MuJoCo batch call and per Newton sweep: large enough that Python's overhead
per call is far below the work (2048 postures are ~40 ms of MuJoCo), small enough that a
chunk's arrays (~4 MB) stay in cache-sized blocks and memory does not grow with N."""

EQUILIBRIUM_RTOL = 1e-12
"""A posture is converged when ``max_j |A F - τ|_j <= EQUILIBRIUM_RTOL * capacity``, where
capacity is the largest torque its muscles can produce about any balanced joint (N·m, tens to
hundreds): ~100 ulp of the torques summed, so round-off cannot stall it, and ~1e-10 N·m, four
orders below the tests' equilibrium tolerance (1e-8 N·m). Newton converges quadratically, so
the last step takes the residual from ~1e-6 to round-off anyway."""

NEWTON_MAX_ITERATIONS = 50
"""Newton iterations before a posture is handed to the cvxpy reference. Observed on the real
model: 2-5 iterations for F01 and F03, 3-12 for F02 (its ``x(s) = sqrt(s)`` has unbounded
slope where a muscle switches on); a posture near the edge of what the muscles can hold may
take more."""

LINE_SEARCH_MAX_TRIALS = 40
"""Step lengths tried per Newton iteration before the last one is taken as it is."""

_CURVATURE_ETA = 0.5
# Line-search acceptance: |d g / d t| at the new point at most this fraction of its value at
# t = 0 (a curvature condition, as in strong Wolfe). It stops Newton from cycling across the
# kink of F02's x(s) at s = 0, where an Armijo-only search accepts steps that overshoot.
_DUAL_NOISE_RTOL = 1e-12
# The dual may not decrease by more than this relative amount along an accepted step: near the
# optimum its changes are at round-off, and only the directional derivative is informative.
_REGULARISATION = 1e-13
# Newton matrix H + 1e-13 R, R = H_ref + 1e-12 trace(H_ref) I, H_ref the matrix with every
# muscle free: keeps H invertible when fewer muscles than joints are free, in the problem's own
# metric (the I term only matters for a joint no muscle crosses). A multiple of I alone gave
# steps 1e7 too long near the largest holdable load). A Levenberg-Marquardt term proportional
# to the residual was tried: it cost one iteration more on every QP (whose undamped Newton step
# is exact once the active set is right) and saved only 2 of 1600 near-limit F02 postures.
_STAGNATION = 0.5
# A Farkas certificate is looked for only in iterations that did not halve the residual: when
# the load cannot be held the residual cannot fall below the deficit, so it stagnates, while a
# converging Newton iteration halves it (or better) and skips the test.
_CERTIFICATE_RTOL = 1e-9
# A direction y certifies that the load cannot be held when max over the box of yᵀÃx falls
# short of yᵀτ by more than this times (capacity + |τ|): far above round-off, far below the
# deficit LP's 1e-6 N·m, so a certified posture is one the LP also calls infeasible (else the
# reference decides).
GRAVITY_CHECK_TOL_NM = 1e-12
"""N·m; the constructor's check that ``qfrc_bias`` at rest equals ``mj_inverse``'s
``qfrc_inverse`` (they run the same recursive Newton-Euler code: observed 0 difference)."""

from limbsim.sharing import _CODE, _OPTIMAL_CODE  # noqa: E402  (the batch's status codes)
_CONVERGED_MESSAGE = (f"{SOLVER_NAME}: converged; KKT conditions hold to round-off "
                      f"(equilibrium within {EQUILIBRIUM_RTOL:g} of the muscles' capacity).")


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
    (:class:`~limbsim.paper_arm.model.PolynomialFollower`): their moment-arm terms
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
    """MuJoCo statics of many postures per call, equal to :class:`~limbsim.mechanics.StaticsSolver`.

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
            (:class:`~limbsim.statics_model.StaticsModel`: ``reduced``, ``note``).

    Raises:
        ValueError: ``chunk_size`` or ``threads`` is not a positive integer (threads: >= 0),
            ``statics`` is not a statics model of ``model`` (other bodies, dofs or tendons), or
            the model has forces at rest other than gravity (springs, gravity compensation),
            so that ``mj_rne`` would not equal ``mj_inverse``: use ``StaticsSolver``.

    Not thread-safe: use one per thread or process.
    """

    def __init__(self, model: JointAngleModel, *, chunk_size: int = DEFAULT_CHUNK,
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
        self._sites: dict[str, tuple[int, np.ndarray]] = {}  # load site -> (body, local pos)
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
        """(N, 3) joint angles, finite and inside the ranges (as ``LimbModel.check_joint_angles``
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
            loads: :class:`~limbsim.mechanics.PointLoad` and
                :class:`~limbsim.mechanics.BodyMoment` act on every posture;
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
        model, full = self.model, self._m
        q = model.check_joint_angles(joint_angles_rad)
        m, d, view = self.statics_model.mj_model, self._data, self._one
        qpos = view["qpos"]
        qpos[:] = self._coupling @ q
        followers = self._follower_one  # PolynomialFollower.value and .slope, inlined
        for qi, j, _dof, c0, c1, c2, c3, c4, _entries in followers:
            x = q[j]
            qpos[qi] = (((c4 * x + c3) * x + c2) * x + c1) * x + c0
        statics_stages(m, d, view["qfrc_bias"])
        arms = view["ten_J"] @ self._operator
        gravity = view["qfrc_bias"] @ self._coupling
        slopes = []
        if followers:  # the chain rule through the polynomial followers (a few scalars)
            ten_J, bias = view["ten_J"], view["qfrc_bias"]
            for _qi, j, dof, _c0, c1, c2, c3, c4, entries in followers:
                x = q[j]
                slope = ((4.0 * c4 * x + 3.0 * c3) * x + 2.0 * c2) * x + c1
                slopes.append(slope)
                for a, e in entries:
                    arms[a] -= ten_J[e] * slope
                gravity[j] += bias[dof] * slope
        arms = arms.reshape(3, -1)
        gravity = -gravity
        generalised = np.zeros(self._coupling.shape[0])
        total = 0.0
        jac = self._jac
        for item in loads:
            if isinstance(item, PointLoad):
                place = self._sites.get(item.site)
                if place is None:
                    site = model.site_id(item.site)
                    place = self._sites[item.site] = (int(full.site_bodyid[site]),
                                                      full.site_pos[site].copy())
                body, local = place
                # the site's world position, as mj_kinematics: xpos + xmat @ site_pos
                point = view["xpos"][body] + view["xmat"][body].reshape(3, 3) @ local
                mujoco.mj_jac(m, d, jac, None, point, body)
                generalised += jac.T @ np.asarray(item.force_N)
                total += math.hypot(*item.force_N)
            elif isinstance(item, BodyMoment):
                mujoco.mj_jacBody(m, d, None, jac, model.body_id(item.body))
                generalised += jac.T @ np.asarray(item.moment_Nm)
            else:
                raise TypeError(f"Loads must be PointLoad or BodyMoment; got {item!r}.")
        load = generalised @ self._coupling
        for (_qi, j, dof, *_rest), slope in zip(followers, slopes):
            load[j] += generalised[dof] * slope
        return Statics._made(  # every array below is new, made for this result alone
            joint_names=model.joint_names, muscle_names=model.muscle_names, angles_rad=q,
            mtu_length_m=view["ten_length"] + self._length_offset, moment_arms_m=arms,
            gravity_torque_Nm=gravity, load_torque_Nm=load, required_torque_Nm=-(gravity + load),
            load_torque_per_newton_Nm=load / total if total > 0 else np.zeros(3),
            load_N=np.array(float(total)), qpos=view["qpos"].copy())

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


def _gram(a: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """(J, J, n) ``Σ_k a_ik w_k a_jk`` per posture for a (J, n, K), weights (n, K) or (K,)."""
    j, n, _ = a.shape
    out = np.empty((j, j, n))
    for i in range(j):
        aw = a[i] * weight
        for jj in range(i, j):
            out[i, jj] = np.einsum("nk,nk->n", aw, a[jj])
            out[jj, i] = out[i, jj]
    return out


def _solve_small(h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solves the stacked symmetric systems ``h[:, :, n] x[:, n] = r[:, n]`` (closed form, J <= 3).

    Args:
        h: (J, J, n) matrices, one per posture on the last axis.
        r: (J, n) right-hand sides.
    """
    j = h.shape[0]
    if j == 1:
        return r / h[0]
    if j == 2:
        a, b, d = h[0, 0], h[0, 1], h[1, 1]
        det = a * d - b * b
        return np.stack([(d * r[0] - b * r[1]) / det, (a * r[1] - b * r[0]) / det])
    if j == 3:
        a, b, c = h[0, 0], h[0, 1], h[0, 2]
        d, e, f = h[1, 1], h[1, 2], h[2, 2]
        c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
        c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
        det = a * c00 + b * c01 + c * c02
        return np.stack([c00 * r[0] + c01 * r[1] + c02 * r[2],
                         c01 * r[0] + c11 * r[1] + c12 * r[2],
                         c02 * r[0] + c12 * r[1] + c22 * r[2]]) / det
    return np.linalg.solve(h.transpose(2, 0, 1), r.T[..., None])[..., 0].T


def _add_identity(h: np.ndarray, amount: np.ndarray) -> np.ndarray:
    """h + amount I for stacked (J, J, n) matrices (a copy)."""
    out = h.copy()
    for i in range(h.shape[0]):
        out[i, i] += amount
    return out


def _push(a: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, K) ``Ãᵀ y`` per posture for a (J, n, K) and y (J, n)."""
    out = a[0] * y[0][:, None]
    for i in range(1, a.shape[0]):
        out += a[i] * y[i][:, None]
    return out


def _torque(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(J, n) ``Ã x`` per posture for a (J, n, K) and x (n, K)."""
    return np.einsum("jnk,nk->jn", a, x)


class _PowerLaw:
    """The scaled separable objective ``Σ c_k x_k^p`` on x >= 0 (p = 2 or 3) and its conjugate."""

    def __init__(self, c: np.ndarray, p: int) -> None:
        self.c = c
        self.p = p
        self.start_slope = 1.0 / (2.0 * c)  # dx/ds of the p = 2 law: the first Newton matrix
        self._inv = 1.0 / (2.0 * c) if p == 2 else 1.0 / (3.0 * c)

    def primal(self, s: np.ndarray, lo: np.ndarray, hi: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """x(s) clipped to [lo, hi], and True where x is strictly inside (the free muscles)."""
        if self.p == 2:
            x = s * self._inv
        else:
            x = np.sqrt(np.maximum(s, 0.0) * self._inv)
        free = (x > lo) & (x < hi)
        return np.minimum(np.maximum(x, lo), hi), free

    def slope(self, x: np.ndarray, free: np.ndarray) -> np.ndarray:
        """dx/ds of the free muscles (0 for the others): 1/(2c) (p = 2), 1/(6 c x) (p = 3)."""
        if self.p == 2:
            return np.where(free, self.start_slope, 0.0)
        return np.where(free, 1.0 / (6.0 * self.c * np.where(free, x, 1.0)), 0.0)

    def dual(self, x: np.ndarray, s: np.ndarray, nu: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The dual function g(ν) = Σ (c x^p - s x) + νᵀτ at x = x(ν), (n,); ν, τ (J, n)."""
        xp = x * x if self.p == 2 else x * x * x
        return np.einsum("nk->n", self.c * xp - s * x) + np.einsum("jn,jn->n", nu, tau)


_NEWTON, _CERTIFIED, _NOT_CONVERGED = 0, 1, 2


def _dual_newton(at: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 law: _PowerLaw) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Maximises the dual of ``min Σ c x^p  s.t.  Ã x = τ, lo <= x <= hi`` for n postures.

    Args:
        at: (J, n, K) Ã, N·m per unit of x (joint-major, so each joint's rows are contiguous).
        tau: (J, n) N·m.
        lo, hi: (n, K) bounds on x.
        law: the objective.

    Returns:
        x (n, K), ν (J, n), iterations (n,), outcome (n,) in {_NEWTON, _CERTIFIED,
        _NOT_CONVERGED}.
    """
    j, n, k = at.shape
    h_ref = _gram(at, law.start_slope)
    trace = np.maximum(np.einsum("iin->n", h_ref), np.finfo(float).tiny)
    h_reg = _add_identity(h_ref, 1e-12 * trace)
    nu = _solve_small(h_reg, tau)
    reach = np.maximum(np.abs(lo), np.abs(hi))
    capacity = np.maximum(np.max(np.einsum("jnk,nk->jn", np.abs(at), reach), axis=0),
                          np.finfo(float).tiny)  # N·m
    tol = EQUILIBRIUM_RTOL * capacity
    margin = _CERTIFICATE_RTOL * (capacity + np.max(np.abs(tau), axis=0))
    iterations = np.zeros(n, dtype=np.int32)
    outcome = np.full(n, _NOT_CONVERGED, dtype=np.int8)
    active = np.arange(n)
    previous = np.full(n, np.inf)
    a, t_, nu_, lo_, hi_ = at, tau, nu.copy(), lo, hi
    for sweep in range(NEWTON_MAX_ITERATIONS + 1):
        s = _push(a, nu_)
        x, free = law.primal(s, lo_, hi_)
        r = t_ - _torque(a, x)
        size = np.max(np.abs(r), axis=0)
        done = size <= tol[active]
        if done.any():
            outcome[active[done]] = _NEWTON
            nu[:, active[done]] = nu_[:, done]
            go = np.flatnonzero(~done)
            if go.size == 0:
                break
            active, a, t_, nu_, lo_, hi_ = (active[go], a[:, go], t_[:, go], nu_[:, go],
                                            lo_[go], hi_[go])
            s, x, free, r, size = s[go], x[go], free[go], r[:, go], size[go]
        if sweep == NEWTON_MAX_ITERATIONS:
            nu[:, active] = nu_
            break
        iterations[active] += 1
        h = _gram(a, law.slope(x, free))
        step = _solve_small(h + _REGULARISATION * h_reg[:, :, active], r)
        # Where the residual stagnates, look for a Farkas direction among the step, the
        # residual and ν itself (which grows along one when the load cannot be held): the box
        # cannot reach τ along y if max over the box of yᵀÃx < yᵀτ.
        infeasible = np.zeros(active.size, dtype=bool)
        stuck = np.flatnonzero(size > _STAGNATION * previous[active])
        previous[active] = size
        if stuck.size:
            a_s, lo_s, hi_s, t_s = a[:, stuck], lo_[stuck], hi_[stuck], t_[:, stuck]
            for y in (step[:, stuck], r[:, stuck], nu_[:, stuck]):
                unit = y / np.maximum(np.max(np.abs(y), axis=0), 1e-300)
                push = _push(a_s, unit)
                support = np.einsum("nk->n", np.maximum(push * lo_s, push * hi_s))
                infeasible[stuck] |= (support - np.einsum("jn,jn->n", unit, t_s)
                                      < -margin[active[stuck]])
        if infeasible.any():
            outcome[active[infeasible]] = _CERTIFIED
            nu[:, active[infeasible]] = nu_[:, infeasible]
            keep = np.flatnonzero(~infeasible)
            if keep.size == 0:
                break
            active, a, t_, nu_, lo_, hi_ = (active[keep], a[:, keep], t_[:, keep],
                                            nu_[:, keep], lo_[keep], hi_[keep])
            s, x, r, step = s[keep], x[keep], r[:, keep], step[:, keep]
        nu_ = nu_ + _line_search(a, t_, lo_, hi_, law, nu_, s, x, r, step) * step
    x, _ = law.primal(_push(at, nu), lo, hi)
    return x, nu, iterations, outcome


def _solve_one(h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solves one small symmetric system h (J, J) x = r (J,): closed form for J <= 2."""
    if h.shape[0] == 2:
        (a, b), (_, d) = h.tolist()
        r0, r1 = r.tolist()
        det = a * d - b * b
        return np.array([(d * r0 - b * r1) / det, (a * r1 - b * r0) / det])
    return _solve_small(h[:, :, None], r[:, None])[:, 0]


def _dual_newton_one(at: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     law: _PowerLaw) -> tuple[np.ndarray, np.ndarray, int, int]:
    """:func:`_dual_newton` for one posture, written for 1-D arrays (a tenth of the numpy calls).

    Same iteration, tolerances, certificate and line search; kept separate so that the batch is
    tested against an independent loop of single solves.

    Args:
        at: (J, K) Ã; tau: (J,); lo, hi: (K,) bounds on x.

    Returns:
        x (K,), ν (J,), iterations, outcome.
    """
    j = at.shape[0]
    att = at.T.copy()
    c, cube = law.c, law.p == 3
    h_ref = (at * law.start_slope) @ att
    trace = max(float(np.trace(h_ref)), np.finfo(float).tiny)
    h_reg = h_ref + 1e-12 * trace * np.eye(j)
    nu = _solve_one(h_reg, tau)
    capacity = max(float((np.abs(at) @ np.maximum(np.abs(lo), np.abs(hi))).max()),
                   np.finfo(float).tiny)
    tol = EQUILIBRIUM_RTOL * capacity
    margin = _CERTIFICATE_RTOL * (capacity + float(np.abs(tau).max()))

    def dual(x: np.ndarray, s: np.ndarray, nu: np.ndarray) -> float:
        xp = x * x * x if cube else x * x
        return float(c @ xp - s @ x + nu @ tau)

    outcome = _NOT_CONVERGED
    iterations = 0
    previous = math.inf
    # the state at ν: s = Ãᵀν, x(ν), its free muscles, the residual r and the dual g (None:
    # not yet computed). An accepted line-search trial hands its own state on, so nothing is
    # computed twice.
    s = nu @ at
    x, free = law.primal(s, lo, hi)
    r = tau - at @ x
    g = None
    for sweep in range(NEWTON_MAX_ITERATIONS + 1):
        size = float(np.abs(r).max())
        if size <= tol:
            outcome = _NEWTON
            break
        if sweep == NEWTON_MAX_ITERATIONS:
            break
        iterations += 1
        h = (at * law.slope(x, free)) @ att
        step = _solve_one(h + _REGULARISATION * h_reg, r)
        if size > _STAGNATION * previous:
            certified = False
            for y in (step, r, nu):
                unit = y / max(float(np.abs(y).max()), 1e-300)
                push = unit @ at
                certified |= (float(np.maximum(push * lo, push * hi).sum())
                              - float(unit @ tau) < -margin)
            if certified:
                outcome = _CERTIFIED
                break
        previous = size
        g0 = dual(x, s, nu) if g is None else g
        d0 = float(r @ step)
        noise = _DUAL_NOISE_RTOL * (abs(g0) + 1.0)
        low, high, d_low, d_high = 0.0, math.inf, d0, -math.inf
        best_t, best_g = 0.0, g0
        t = 1.0
        for _ in range(LINE_SEARCH_MAX_TRIALS):
            cand = nu + t * step
            s2 = cand @ at
            x2, free2 = law.primal(s2, lo, hi)
            r2 = tau - at @ x2
            d = float(r2 @ step)
            g2 = dual(x2, s2, cand)
            if g2 > best_g:
                best_t, best_g = t, g2
            if abs(d) <= _CURVATURE_ETA * d0 and g2 >= g0 - noise:
                nu, s, x, free, r, g = cand, s2, x2, free2, r2, g2
                break
            if d > 0:
                low, d_low = t, d
            else:
                high, d_high = t, d
            if math.isinf(high):
                t = 2.0 * low
                continue
            width = high - low
            secant = low + width * d_low / (d_low - d_high)
            inside = low + 0.05 * width < secant < high - 0.05 * width
            t = secant if inside else low + 0.5 * width
        else:  # none accepted: the best one, or the full step if φ is flat to round-off
            t = best_t if best_t > 0.0 else 1.0
            nu = nu + t * step
            s = nu @ at
            x, free = law.primal(s, lo, hi)
            r = tau - at @ x
            g = None
    return x, nu, iterations, outcome


def _line_search(a, tau, lo, hi, law: _PowerLaw, nu, s, x, r, step) -> np.ndarray:
    """Step lengths t (m,) along the Newton steps that increase the concave dual g.

    ``φ(t) = g(ν + t step)`` has ``φ'(t) = stepᵀ r(ν + t step)`` (``r`` the equilibrium
    residual), decreasing in t. A trial is accepted when ``|φ'(t)| <= η φ'(0)`` and φ did not
    decrease beyond round-off; otherwise the bracket around the maximum of φ is narrowed
    (doubling while φ' > 0 and no upper end is known, regula falsi with bisection safeguard).
    Where no trial is accepted, the trial with the largest φ is taken, or the full step if none
    increased φ beyond round-off (next to the solution, where φ is flat to round-off and the
    Newton step is the right one).
    """
    m = nu.shape[1]
    g0 = law.dual(x, s, nu, tau)
    d0 = np.einsum("jn,jn->n", r, step)  # φ'(0) > 0: the step is an ascent direction
    noise = _DUAL_NOISE_RTOL * (np.abs(g0) + 1.0)
    t = np.ones(m)
    low, high = np.zeros(m), np.full(m, np.inf)
    d_low, d_high = d0.copy(), np.full(m, -np.inf)
    todo = np.arange(m)
    trial = t.copy()
    best_t, best_g = np.zeros(m), g0.copy()
    a_, tau_, lo_, hi_, nu_, step_ = a, tau, lo, hi, nu, step
    for _ in range(LINE_SEARCH_MAX_TRIALS):
        cand = nu_ + trial * step_
        s2 = _push(a_, cand)
        x2, _ = law.primal(s2, lo_, hi_)
        d = np.einsum("jn,jn->n", tau_ - _torque(a_, x2), step_)
        g = law.dual(x2, s2, cand, tau_)
        t[todo] = trial
        better = g > best_g[todo]
        best_t[todo[better]], best_g[todo[better]] = trial[better], g[better]
        accept = (np.abs(d) <= _CURVATURE_ETA * d0[todo]) & (g >= g0[todo] - noise[todo])
        rising = d > 0
        up = todo[rising]
        low[up], d_low[up] = trial[rising], d[rising]
        down = todo[~rising]
        high[down], d_high[down] = trial[~rising], d[~rising]
        keep = np.flatnonzero(~accept)
        todo = todo[keep]
        if todo.size == 0:
            break
        a_, tau_, lo_, hi_, nu_, step_ = (a_[:, keep], tau_[:, keep], lo_[keep], hi_[keep],
                                          nu_[:, keep], step_[:, keep])
        lo_t, hi_t, dl, dh = low[todo], high[todo], d_low[todo], d_high[todo]
        bounded = np.isfinite(hi_t)
        width = np.where(bounded, hi_t - lo_t, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            secant = lo_t + width * dl / (dl - dh)
        inside = bounded & (secant > lo_t + 0.05 * width) & (secant < hi_t - 0.05 * width)
        trial = np.where(~bounded, 2.0 * lo_t, np.where(inside, secant, lo_t + 0.5 * width))
    t[todo] = np.where(best_t[todo] > 0.0, best_t[todo], 1.0)
    return t


def _trusted_result(**fields: Any) -> SharingResult:
    """A SharingResult of arrays made for it, without ``__post_init__``'s checks and copies
    (~10 µs of a single solve): every field given, each (K,)/(J,) array float, of the right
    shape, owned by nobody else (the solve made it, or it is read-only already); each is made
    read-only here."""
    for value in fields.values():
        if type(value) is np.ndarray:
            value.setflags(write=False)
    res = object.__new__(SharingResult)
    vars(res).update(fields)
    return res


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


class FastSharing:
    """The force-sharing problem of a :class:`~limbsim.sharing.ForceSharingProblem`, solved fast.

    It reads the problem's muscle set, joint set, weights, scale and bounds -- the numbers its
    cvxpy objective and constraints are built from -- and solves the same problem by the dual
    Newton method of the module docstring. The cvxpy problem stays the reference: postures that
    Newton does not solve go to it, and infeasible ones to its deficit LP. Its results equal the
    reference's within 1e-6 relative objective (or 1e-12 of the objective at 10 % of Fmax, if
    larger) and 1e-6 N per muscle.

    Args:
        problem: the cvxpy formulation, with an objective in :data:`FAST_OBJECTIVES`.
        chunk_size: postures per Newton sweep in :meth:`solve_batch`.

    Raises:
        ValueError: the problem's objective is not one of :data:`FAST_OBJECTIVES`.
    """

    def __init__(self, problem: ForceSharingProblem, *, chunk_size: int = DEFAULT_CHUNK) -> None:
        if problem.objective not in FAST_OBJECTIVES:
            raise ValueError(
                f"FastSharing solves {', '.join(o.name for o in FAST_OBJECTIVES)}; the problem's "
                f"objective is {problem.objective.name}, whose terms are not a power of one "
                f"muscle's force: solve it with the ForceSharingProblem itself.")
        if not (isinstance(chunk_size, (int, np.integer)) and chunk_size >= 1):
            raise ValueError(f"chunk_size must be a positive integer; got {chunk_size!r}.")
        self.problem = problem
        self.chunk_size = int(chunk_size)
        # The validated formulation the cvxpy problem was built from (weights, scale, bounds).
        self._setup = problem.formulation
        setup = self._setup
        power = 3 if setup.objective is Objective.SUM_CUBED_STRESS else 2
        # cvxpy minimises Σ (w x)^p (F01, F02) or Σ x² (F03, w = 1): c = w^p
        self._law = _PowerLaw(np.asarray(setup.weights, dtype=float) ** power, power)
        # the single-posture path's constants, computed once (see _solve_posture)
        self._fmax = np.ascontiguousarray(setup.fmax, dtype=float)
        self._pcsa = np.ascontiguousarray(setup.pcsa, dtype=float)
        self._c = np.ascontiguousarray(self._law.c, dtype=float)
        self._scale = float(setup.scale)
        self._code = FAST_OBJECTIVES.index(setup.objective)
        self._loaded_kernels: fast_one.Kernels | None | bool = False  # False: not yet asked
        self._cube = self._law.p == 3
        self._constants = (NEWTON_MAX_ITERATIONS, LINE_SEARCH_MAX_TRIALS, EQUILIBRIUM_RTOL,
                           _CERTIFICATE_RTOL, _STAGNATION, _REGULARISATION, _DUAL_NOISE_RTOL,
                           _CURVATURE_ETA)
        # the fields every converged single result shares
        self._converged = dict(muscle_names=setup.muscle_names, joint_names=setup.joint_names,
                               objective=setup.objective, status=Status.OPTIMAL,
                               message=_CONVERGED_MESSAGE, solver=SOLVER_NAME,
                               max_load_scale=None, min_load_scale=None)
        # Bounds.PAPER: the force bounds (N) and their scaled x = F / Fmax, read-only, shared by
        # every posture (PostureSolver passes them; _solve_posture then divides nothing)
        self.paper_bounds_N: tuple[np.ndarray, np.ndarray] | None = None
        self._paper_x: tuple[np.ndarray, np.ndarray] | None = None
        if setup.bounds is Bounds.PAPER:
            lower, upper = setup.force_bounds(None, None)
            self.paper_bounds_N = (_frozen(lower), _frozen(upper))
            self._paper_x = (_frozen(lower / self._fmax), _frozen(upper / self._fmax))
        self._packed = None  # Bounds.PAPER: solve_packed's muscles and params
        if self._paper_x is not None:
            self._packed = (
                np.ascontiguousarray(np.stack([self._fmax, self._pcsa, self._c, *self._paper_x,
                                               *self.paper_bounds_N])),
                np.array([float(self._cube), float(self._code), self._scale,
                          *map(float, self._constants)]))

    @property
    def objective(self) -> Objective:
        return self._setup.objective

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self._setup.muscle_names

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._setup.joint_names

    # ------------------------------------------------------------------ single posture

    def solve(self, moment_arms_m: Any, required_torque_Nm: Any, *, active_force_N: Any = None,
              passive_force_N: Any = None, load_torque_per_newton_Nm: Any = None,
              load_N: float | None = None) -> SharingResult:
        """Solves one posture; arguments, result and errors as
        :meth:`ForceSharingProblem.solve <limbsim.sharing.ForceSharingProblem.solve>`.

        ``solver`` is :data:`SOLVER_NAME` and ``iterations`` the Newton iterations, unless the
        posture went to the reference (then its solver and iterations). With numba installed
        the Newton iterations and the post-processing run compiled
        (:mod:`limbsim.fast_one`, :attr:`compiled`), else in numpy; both are the same method.
        """
        started = time.perf_counter()
        posture = self._setup.posture(moment_arms_m, required_torque_Nm, active_force_N,
                                      passive_force_N, load_torque_per_newton_Nm, load_N)
        return self._solve_posture(posture, started)

    @property
    def compiled(self) -> bool:
        """True when :meth:`solve` runs the numba kernels of :mod:`limbsim.fast_one` (numba
        installed and ``LIMBSIM_NUMBA`` not 0), False when it runs numpy. Asking loads the
        kernels (see :attr:`_kernels`)."""
        return self._kernels is not None

    @property
    def _kernels(self) -> fast_one.Kernels | None:
        """The compiled single-posture kernels, loaded on the first single-posture solve (not
        when built: a FastSharing that only solves batches, as the Monte Carlo's, never
        compiles them); None without numba or with ``LIMBSIM_NUMBA=0``."""
        if self._loaded_kernels is False:
            self._loaded_kernels = fast_one.kernels()
        return self._loaded_kernels

    def _solve_posture(self, posture, started: float, bounds_ordered: bool = False
                       ) -> SharingResult | None:
        """:meth:`solve` of a posture as ``Formulation.posture`` returns it.

        With ``bounds_ordered`` the caller knows that ``lower <= upper`` (its bounds are
        :attr:`paper_bounds_N`, or F_PE and F_PE + F_CE with F_CE >= 0). The compiled path
        checks that the moment arms, torques and load direction are finite itself and returns
        None when one is not (the caller then validates through :meth:`solve`, whose error
        names the entry); the numpy path expects a validated posture.
        """
        setup = self._setup
        if not bounds_ordered and np.any(posture.lower > posture.upper):
            return self._reference(posture, _NOT_CONVERGED, 0, started)
        fmax = self._fmax
        if self._paper_x is not None and posture.lower is self.paper_bounds_N[0] \
                and posture.upper is self.paper_bounds_N[1]:
            lo, hi = self._paper_x
        else:
            lo, hi = posture.lower / fmax, posture.upper / fmax
        arms, tau = posture.moment_arms, posture.torque
        loaded = posture.load_direction is not None and posture.load > 0.0
        kernels = self._kernels
        if kernels is not None:
            active = passive = self._fmax  # (activations: not asked for here)
            iterations, outcome, value, more, out = kernels.solve_one(
                arms, fmax, self._pcsa, tau, lo, hi, posture.lower, posture.upper, self._c,
                self._cube, self._code, self._scale, posture.load_direction if loaded else tau,
                posture.load * _LOAD_HEADROOM if loaded else 0.0, active, passive,
                *self._constants)
            if outcome == fast_one.INVALID:
                return None
            if outcome != _NEWTON:
                return self._reference(posture, outcome, iterations, started)
            k, j = fmax.shape[0], tau.shape[0]
            forces, lower_dual, upper_dual = out[:k], out[k:2 * k], out[2 * k:3 * k]
            residual, dual = out[4 * k:4 * k + j], out[4 * k + j:]
            # beyond the reference's largest holdable load (as the reference decides it)?
            beyond = loaded and not more and setup.outside_holdable_loads(posture, forces)
        else:
            # An absurd load (~1e300 N) overflows the dual's value; Newton then does not
            # converge and the reference decides, so the overflow is no error.
            with np.errstate(over="ignore", invalid="ignore"):
                x, nu, iterations, outcome = _dual_newton_one(arms * fmax, tau, lo, hi,
                                                              self._law)
            if outcome != _NEWTON:
                return self._reference(posture, outcome, iterations, started)
            # on a bound, the bound itself (Fmax (lower / Fmax) may be a unit of round-off off)
            forces = np.where(x <= lo, posture.lower, np.where(x >= hi, posture.upper, fmax * x))
            beyond = setup.outside_holdable_loads(posture, forces)
            if not beyond:
                d, ld, ud = self._duals(arms[None], forces[None], nu[None], x[None], lo[None],
                                        hi[None])
                dual, lower_dual, upper_dual = d[0], ld[0], ud[0]
                residual = arms @ forces - tau
                value = setup.value(forces, posture)
        if beyond:
            return setup.failure_result(posture, Status.INFEASIBLE, "", solver=SOLVER_NAME,
                                        iterations=iterations, started=started)
        return _trusted_result(
            muscle_names=setup.muscle_names, joint_names=setup.joint_names, forces_N=forces,
            objective=setup.objective, objective_value=float(value), status=Status.OPTIMAL,
            message=_CONVERGED_MESSAGE, solver=SOLVER_NAME, iterations=int(iterations),
            required_torque_Nm=tau, residual_Nm=residual, dual_Nm=dual,
            solve_time_s=time.perf_counter() - started,
            deficit_Nm=np.zeros(len(setup.joint_names)), max_load_scale=None, min_load_scale=None,
            lower_bound_N=posture.lower, upper_bound_N=posture.upper,
            lower_bound_dual=lower_dual, upper_bound_dual=upper_dual)

    def _solve_made(self, arms: np.ndarray, tau: np.ndarray, active: np.ndarray,
                    passive: np.ndarray, direction: np.ndarray | None, load: float,
                    started: float) -> tuple[SharingResult | None, np.ndarray | None]:
        """One posture whose inputs a :class:`~limbsim.solve.PostureSolver` made (moment arms
        and torques from MuJoCo, F_CE and F_PE >= 0 from the Hill curves), under
        Bounds.PAPER with the compiled kernels: the converged result and the activations
        (Eq. 13, NaN where F_CE = 0) in one kernel call and no validation beyond the kernel's
        finiteness check. ``(None, None)`` where it cannot answer alone (no kernels, other
        bounds, non-finite input, Newton not converged, a load that needs the LP): the caller
        then builds the posture and calls :meth:`_solve_posture` or :meth:`solve`."""
        if self._kernels is None or self._packed is None:
            return None, None
        loaded = direction is not None and load > 0.0
        iterations, outcome, value, more, out = self._kernels.solve_packed(
            arms, tau, direction if loaded else tau, active, passive, *self._packed,
            load * _LOAD_HEADROOM if loaded else 0.0)
        if outcome != _NEWTON or (loaded and not more):
            return None, None
        k, j = arms.shape[1], tau.shape[0]
        out.setflags(write=False)  # and so every view of it
        tau.setflags(write=False)
        deficit = np.zeros(j)
        deficit.setflags(write=False)
        res = object.__new__(SharingResult)
        fields = vars(res)
        fields.update(self._converged)
        fields.update(forces_N=out[:k], objective_value=value, iterations=iterations,
                      required_torque_Nm=tau, residual_Nm=out[4 * k:4 * k + j],
                      dual_Nm=out[4 * k + j:], solve_time_s=time.perf_counter() - started,
                      deficit_Nm=deficit, lower_bound_N=self.paper_bounds_N[0],
                      upper_bound_N=self.paper_bounds_N[1], lower_bound_dual=out[k:2 * k],
                      upper_bound_dual=out[2 * k:3 * k])
        return res, out[3 * k:4 * k]

    def _reference(self, posture, outcome: int, iterations: int, started: float) -> SharingResult:
        """The reference's answer for a posture Newton did not solve.

        Certified infeasible: the reference's own infeasibility analysis (deficit LP, largest
        load), as its solve runs it after Clarabel reports infeasibility; if the LP does not
        confirm it, or Newton did not converge, the cvxpy problem solves the posture.
        """
        setup = self._setup
        if outcome == _CERTIFIED:
            res = setup.failure_result(posture, Status.INFEASIBLE, "", solver=SOLVER_NAME,
                                       iterations=iterations, started=started)
            if res.status is Status.INFEASIBLE:
                return res
        return self.problem._solve_cvxpy(
            posture.moment_arms, posture.torque, active_force_N=posture.active,
            passive_force_N=posture.passive,
            load_torque_per_newton_Nm=posture.load_direction,
            load_N=posture.load)

    def _duals(self, arms: np.ndarray, forces: np.ndarray, nu: np.ndarray, x: np.ndarray,
               lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """SI duals: ``d f*/d τ`` (n, J) and the bound multipliers (n, K) from stationarity."""
        setup = self._setup
        dual = nu * setup.scale
        if setup.objective is Objective.SUM_SQUARED_FORCE:
            gradient = 2.0 * forces
        elif setup.objective is Objective.SUM_CUBED_STRESS:
            gradient = 3.0 * forces * np.abs(forces) / setup.pcsa ** 3
        else:
            gradient = 2.0 * forces / setup.fmax ** 2
        reduced = gradient - (dual[:, None, :] @ arms)[:, 0]
        lower_dual = np.where(x <= lo, np.maximum(reduced, 0.0), 0.0)
        upper_dual = np.where(x >= hi, np.maximum(-reduced, 0.0), 0.0)
        return dual, lower_dual, upper_dual

    # ------------------------------------------------------------------ many postures

    def solve_batch(self, moment_arms_m: Any, required_torque_Nm: Any, *,
                    active_force_N: Any = None, passive_force_N: Any = None,
                    load_torque_per_newton_Nm: Any = None, load_N: Any = None) -> SharingBatch:
        """Solves N postures; row i equals ``solve`` of row i.

        Args:
            moment_arms_m: (N, J, K) moment arms, m.
            required_torque_Nm: (N, J) torque the muscles must supply, N·m.
            active_force_N, passive_force_N: (N, K) ``F_CE(l)`` and ``F_PE(l)``, N; needed for
                ``Bounds.PHYSIOLOGICAL``, ignored otherwise.
            load_torque_per_newton_Nm: (N, J) torque per newton of load, with ``load_N`` (N,)
                the load included in ``required_torque_Nm``: used only for the largest holdable
                load of infeasible rows (NaN rows: no load).

        Returns:
            The results, one row per posture.

        Raises:
            ValueError: wrong shapes (expected and got), non-finite entries (the first is
                named), negative muscle forces, bounds needing F_CE/F_PE that are missing.
        """
        started = time.perf_counter()
        setup = self._setup
        j, k = len(setup.joint_names), len(setup.muscle_names)
        arms = _batch_array(moment_arms_m, "moment_arms_m", (j, k),
                            f"N x J x K = postures x {j} joints x {k} muscles, metres")
        n = arms.shape[0]
        tau = _batch_array(required_torque_Nm, "required_torque_Nm", (j,),
                           "N x J torques [N·m]", n)
        lower, upper = self._batch_bounds(active_force_N, passive_force_N, n)
        direction = load = None
        if (load_torque_per_newton_Nm is None) != (load_N is None):
            raise ValueError("load_torque_per_newton_Nm and load_N go together: give both (the "
                             "torque of a 1 N load per posture, and the load in N already "
                             "included in required_torque_Nm) or neither.")
        if load_N is not None:
            direction = np.array(load_torque_per_newton_Nm, dtype=float)
            load = np.array(load_N, dtype=float)
            if direction.shape != (n, j) or load.shape != (n,):
                raise ValueError(f"load_torque_per_newton_Nm must have shape ({n}, {j}) and load_N "
                                 f"shape ({n},); got {direction.shape} and {load.shape}.")
        fmax = setup.fmax
        forces = np.empty((n, k))
        dual = np.empty((n, j))
        lower_dual = np.empty((n, k))
        upper_dual = np.empty((n, k))
        iterations = np.empty(n, dtype=np.int32)
        outcome = np.empty(n, dtype=np.int8)
        newton_time = 0.0
        for start in range(0, n, self.chunk_size):
            sl = slice(start, min(start + self.chunk_size, n))
            lo_x, hi_x = lower[sl] / fmax, upper[sl] / fmax
            at = np.ascontiguousarray((arms[sl] * fmax).transpose(1, 0, 2))  # (J, n, K)
            tic = time.perf_counter()
            with np.errstate(over="ignore", invalid="ignore"):  # absurd loads: as in solve
                x, nu, it, oc = _dual_newton(at, np.ascontiguousarray(tau[sl].T), lo_x, hi_x,
                                             self._law)
            newton_time += time.perf_counter() - tic
            forces[sl] = fmax * x
            dual[sl], lower_dual[sl], upper_dual[sl] = self._duals(arms[sl], forces[sl], nu.T,
                                                                   x, lo_x, hi_x)
            iterations[sl], outcome[sl] = it, oc
        residual = (arms @ forces[:, :, None])[..., 0] - tau
        value = _objective_values(setup, forces)
        status = np.full(n, _OPTIMAL_CODE, dtype=np.int8)
        deficit = np.zeros((n, j))
        max_load = np.full(n, np.nan)
        min_load = np.full(n, np.nan)
        messages: dict[int, str] = {}
        solvers: dict[int, str] = {}
        final = np.full(n, Outcome.NEWTON, dtype=np.int8)
        tic = time.perf_counter()
        # A converged load just outside the reference's holdable interval is INFEASIBLE, as the
        # reference decides it: rows that cannot prove headroom on both sides by linear algebra
        # get the reference's load LP (Formulation.outside_holdable_loads).
        loaded = np.zeros(n, dtype=bool)
        if load is not None:
            loaded = ((outcome == _NEWTON) & np.isfinite(load) & (np.nan_to_num(load) > 0)
                      & np.all(np.isfinite(direction), axis=1))
        if np.any(loaded):
            rows = np.flatnonzero(loaded)
            sure = holds_load_either_side(arms[rows], tau[rows], direction[rows], forces[rows],
                                   lower[rows], upper[rows], load[rows] * _LOAD_HEADROOM)
            loaded[rows[sure]] = False
        for i in np.flatnonzero(loaded):
            i = int(i)
            posture = setup.posture(
                arms[i], tau[i], None if active_force_N is None else np.asarray(active_force_N)[i],
                None if passive_force_N is None else np.asarray(passive_force_N)[i],
                direction[i], load[i])
            if setup.outside_holdable_loads(posture, forces[i]):
                outcome[i] = _CERTIFIED  # handled below as a certified infeasible posture
        for i in np.flatnonzero(outcome != _NEWTON):
            i = int(i)
            has_load = load is not None and np.isfinite(load[i]) and np.all(np.isfinite(direction[i]))
            posture = setup.posture(
                arms[i], tau[i], None if active_force_N is None else np.asarray(active_force_N)[i],
                None if passive_force_N is None else np.asarray(passive_force_N)[i],
                direction[i] if has_load else None, load[i] if has_load else None)
            res = self._reference(posture, int(outcome[i]), int(iterations[i]), started)
            final[i] = (Outcome.CERTIFIED_INFEASIBLE if res.solver == SOLVER_NAME
                        else Outcome.REFERENCE)
            status[i] = _CODE[res.status]
            messages[i] = res.message
            if res.solver != SOLVER_NAME:
                solvers[i] = res.solver
            iterations[i] = res.iterations
            forces[i], value[i], residual[i], dual[i] = (res.forces_N, res.objective_value,
                                                         res.residual_Nm, res.dual_Nm)
            lower_dual[i], upper_dual[i] = res.lower_bound_dual, res.upper_bound_dual
            deficit[i] = res.deficit_Nm
            if res.max_load_scale is not None:
                max_load[i] = res.max_load_scale
                min_load[i] = res.min_load_scale
        reference_time = time.perf_counter() - tic
        return SharingBatch(
            muscle_names=setup.muscle_names, joint_names=setup.joint_names,
            objective=setup.objective, forces_N=forces, objective_value=value,
            status_code=status, outcome=final, iterations=iterations, required_torque_Nm=tau,
            residual_Nm=residual, dual_Nm=dual, deficit_Nm=deficit, max_load_scale=max_load,
            min_load_scale=min_load,
            lower_bound_N=lower, upper_bound_N=upper, lower_bound_dual=lower_dual,
            upper_bound_dual=upper_dual, messages=messages, solvers=solvers,
            solve_time_s=time.perf_counter() - started, newton_time_s=newton_time,
            reference_time_s=reference_time)

    def _batch_bounds(self, active: Any, passive: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
        setup = self._setup
        k = len(setup.muscle_names)
        if setup.bounds is Bounds.PAPER:
            return (np.broadcast_to(np.zeros(k), (n, k)), np.broadcast_to(setup.fmax, (n, k)))
        if active is None or passive is None:
            raise ValueError(f"{setup.objective.name} with Bounds.PHYSIOLOGICAL needs the Hill-model "
                             f"forces at the current length: pass active_force_N and "
                             f"passive_force_N, each of shape ({n}, {k}) in N.")
        f_ce = _batch_array(active, "active_force_N", (k,), "N x K forces [N]", n)
        f_pe = _batch_array(passive, "passive_force_N", (k,), "N x K forces [N]", n)
        for name, v in (("active_force_N", f_ce), ("passive_force_N", f_pe)):
            if np.any(v < 0):
                i, kk = (int(q) for q in np.argwhere(v < 0)[0])
                raise ValueError(f"{name} must be >= 0 (a force); posture {i}, muscle "
                                 f"{setup.muscle_names[kk]!r} has {v[i, kk]}.")
        return f_pe, f_pe + f_ce


def _batch_array(value: Any, name: str, shape: tuple[int, ...], meaning: str,
                 n: int | None = None) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numeric with shape (N, {', '.join(map(str, shape))}) "
                        f"({meaning}).") from None
    expected = ((n if n is not None else array.shape[0] if array.ndim else 0), *shape)
    if array.shape != expected or array.ndim != len(shape) + 1:
        raise ValueError(f"{name} must have shape ({'N' if n is None else n}, "
                         f"{', '.join(map(str, shape))}) ({meaning}); got shape {array.shape}.")
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = tuple(int(v) for v in bad[0])
        raise ValueError(f"{name} contains a non-finite value {array[index]} at index {index}; "
                         f"every entry must be finite.")
    return array


def _objective_values(setup, forces: np.ndarray) -> np.ndarray:
    """(n,) SI objective of each row, as ``Formulation.value`` computes it for one."""
    if setup.objective is Objective.SUM_SQUARED_FORCE:
        return np.sum(forces ** 2, axis=1)
    if setup.objective is Objective.SUM_CUBED_STRESS:
        return np.sum(np.abs(forces / setup.pcsa) ** 3, axis=1)
    return np.sum((forces / setup.fmax) ** 2, axis=1)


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


# ForceSharingProblem(solver=DUAL_NEWTON) builds this module's solver (sharing does not import it)
register_dual_newton(DualNewtonMethod(FastSharing, FAST_OBJECTIVES, SOLVER_NAME, _CONVERGED_MESSAGE))
