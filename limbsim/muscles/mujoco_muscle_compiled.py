"""MuJoCo's muscle curves, the statics' balanced terms and the activations of one posture in one compiled loop each (numba, when installed).

:class:`limbsim.muscles.mujoco_muscle.MuscleCurveTable` evaluates ``F0 FL(L)`` and ``F_PE(L)`` of every
muscle by MuJoCo's formulas. In numpy that is ~25 calls on K-element arrays, whose fixed cost
(~1 µs each) is most of the time for tens of muscles; :func:`curves_one` is the same formulas as
one loop over the muscles, compiled by numba (``cache=True``, as :mod:`limbsim.solve.fast_one`) on
first use. Without numba (or with ``LIMBSIM_NUMBA=0``) :func:`kernel` returns None and the
table uses numpy; both are checked against MuJoCo's own functions when a table is built.
:func:`activations_one` is :func:`limbsim.muscles.mujoco_muscle.defined_activations` as one loop (the
same operations: the same bits). :func:`balanced_terms` is the tail of
:func:`limbsim.statics.general.musculoskeletal_statics` where the balanced coordinates'
projection selects their dofs (its ~20 numpy calls on J-element arrays: moment arms from MuJoCo's
sparse actuator moment, gravity, passive, other-actuator, constraint, load and required torques).

``params`` (:data:`ROWS` x K) packs the per-muscle constants, so that a call converts four
arguments: the rows are named by the ``ROW_*`` constants. The loop does MuJoCo's operations in
MuJoCo's order, so that its curves are MuJoCo's to the bit (the force-sharing reference, an
interior-point solver, stops at points that move with the last bits of its inputs).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from limbsim.solve.fast_one import numba_wanted

__all__ = ["ROWS", "BIAS_NONE", "BIAS_MUSCLE", "BIAS_AFFINE", "TERMS", "activation_kernel",
           "activations_one", "balanced_terms", "curves_one", "kernel", "terms_kernel"]

logger = logging.getLogger(__name__)

(ROW_LENGTH_LO, ROW_LENGTH0, ROW_RANGE0, ROW_LMIN, ROW_LMAX, ROW_FMAX, ROW_BIAS_KIND,
 ROW_BIAS_LENGTH0, ROW_BIAS_RANGE0, ROW_BIAS_LMAX, ROW_BIAS_FORCE_FPMAX, ROW_AFFINE0,
 ROW_AFFINE1) = range(13)
ROWS = 13
BIAS_NONE, BIAS_MUSCLE, BIAS_AFFINE = 0.0, 1.0, 2.0  # ROW_BIAS_KIND's values
MINVAL = 1e-15  # mujoco.mjMINVAL


def curves_one(lengths, params, active, passive) -> None:
    """Writes ``F0 FL(L)`` into ``active`` and ``F_PE(L)`` into ``passive`` (K,) for actuator
    lengths (K,) [m]: MuJoCo's ``mju_muscleGain`` (velocity 0) and ``mju_muscleBias``, the same
    operations in the same order (so the same bits), signs turned to tension. ``ROW_LENGTH0``
    holds ``max(mjMINVAL, L0)`` and ``ROW_FMAX`` the force after MuJoCo's ``scale / acc0`` rule."""
    for k in range(lengths.shape[0]):
        length = lengths[k]
        x = params[ROW_RANGE0, k] + (length - params[ROW_LENGTH_LO, k]) / params[ROW_LENGTH0, k]
        lmin, lmax = params[ROW_LMIN, k], params[ROW_LMAX, k]
        if x < lmin or x > lmax:
            fl = 0.0
        else:
            a = 0.5 * (lmin + 1.0)
            b = 0.5 * (1.0 + lmax)
            if x <= a:
                u = (x - lmin) / max(MINVAL, a - lmin)
                fl = 0.5 * u * u
            elif x <= 1.0:
                u = (1.0 - x) / max(MINVAL, 1.0 - a)
                fl = 1.0 - 0.5 * u * u
            elif x <= b:
                u = (x - 1.0) / max(MINVAL, b - 1.0)
                fl = 1.0 - 0.5 * u * u
            else:
                u = (lmax - x) / max(MINVAL, lmax - b)
                fl = 0.5 * u * u
        active[k] = params[ROW_FMAX, k] * fl  # MuJoCo: -force * FL * FV, FV = 1 at rest
        kind = params[ROW_BIAS_KIND, k]
        if kind == BIAS_MUSCLE:
            y = params[ROW_BIAS_RANGE0, k] + (length - params[ROW_LENGTH_LO, k]) / params[ROW_BIAS_LENGTH0, k]
            b = 0.5 * (1.0 + params[ROW_BIAS_LMAX, k])
            scale = params[ROW_BIAS_FORCE_FPMAX, k]  # force * fpmax
            if y <= 1.0:
                passive[k] = 0.0
            elif y <= b:
                u = (y - 1.0) / max(MINVAL, b - 1.0)
                passive[k] = scale * 0.5 * u * u  # MuJoCo: -force * fpmax * 0.5 * x * x
            else:
                u = (y - b) / max(MINVAL, b - 1.0)
                passive[k] = scale * (0.5 + u)
        elif kind == BIAS_AFFINE:  # + biasprm[2] * velocity, velocity 0
            passive[k] = -(params[ROW_AFFINE0, k] + params[ROW_AFFINE1, k] * length)
        else:
            passive[k] = 0.0


def activations_one(forces, passive, active, fmax, tolerance, out) -> None:
    """Writes the activations ``(F - F_PE) / (F0 FL)`` of tensions ``forces`` (K,) [N] into
    ``out``: where ``F0 FL = 0`` (no active force at the length), 0 when ``|F - F_PE| <=
    tolerance F0``, else NaN (no activation gives the force). numpy's operations, one loop."""
    for k in range(forces.shape[0]):
        extra = forces[k] - passive[k]
        if active[k] > 0.0:
            out[k] = extra / active[k]
        elif abs(extra) <= tolerance * fmax[k]:
            out[k] = 0.0
        else:
            out[k] = math.nan


TERMS = 6
"""Rows of :func:`balanced_terms`' ``terms``: gravity, passive, other actuators, constraint, load,
required torque."""


def balanced_terms(moment, rownnz, rowadr, colind, dofs, muscles, bias, passive, actuator,
                   constraint, load, passive_force, arms, terms) -> None:
    """The statics' terms at the balanced coordinates when ``T_b^T`` selects their ``dofs`` (J,)
    (:attr:`limbsim.statics.general.StaticsPlan.balanced_dofs`), from MuJoCo's sparse
    actuator moment (``moment``, ``rownnz``, ``rowadr``, ``colind`` of ``mjData``) and its
    generalised forces (nv,): writes ``arms`` (J, K) ``= -actuator_moment`` at the ``muscles``'
    actuator rows (K,) and the dofs' columns, and ``terms`` (:data:`TERMS`, J) gravity
    ``-qfrc_bias``, ``qfrc_passive``, other actuators ``qfrc_actuator - arms F_PE``
    (``passive_force`` (K,) N), ``qfrc_constraint``, ``load`` and the required torque
    ``-(gravity + passive + load + other)``, summed in numpy's order."""
    row_of_dof = np.full(bias.shape[0], -1)
    for a in range(dofs.shape[0]):
        row_of_dof[dofs[a]] = a
    column_of_actuator = np.full(rownnz.shape[0], -1)
    for kk in range(muscles.shape[0]):
        column_of_actuator[muscles[kk]] = kk
    arms[:] = 0.0
    for i in range(rownnz.shape[0]):
        column = column_of_actuator[i]
        if column >= 0:
            for e in range(rowadr[i], rowadr[i] + rownnz[i]):
                row = row_of_dof[colind[e]]
                if row >= 0:
                    arms[row, column] = -moment[e]
    for a in range(dofs.shape[0]):
        dof = dofs[a]
        muscles_passive = 0.0
        for kk in range(arms.shape[1]):
            muscles_passive += arms[a, kk] * passive_force[kk]
        gravity = -bias[dof]
        other = actuator[dof] - muscles_passive
        terms[0, a] = gravity
        terms[1, a] = passive[dof]
        terms[2, a] = other
        terms[3, a] = constraint[dof]
        terms[4, a] = load[dof]
        terms[5, a] = -(gravity + passive[dof] + load[dof] + other)


_COMPILED: list[Any] = []


def kernel() -> Any:
    """The compiled :func:`curves_one`, or None without numba (or with ``LIMBSIM_NUMBA=0``);
    compiled (or loaded from numba's disk cache) on the first call and kept for the process."""
    return _kernels()[0]


def activation_kernel() -> Any:
    """The compiled :func:`activations_one`, or None, as :func:`kernel`."""
    return _kernels()[1]


def terms_kernel() -> Any:
    """The compiled :func:`balanced_terms`, or None, as :func:`kernel`."""
    return _kernels()[2]


def _kernels() -> tuple[Any, Any, Any]:
    if not numba_wanted():
        return None, None, None
    if not _COMPILED:
        _COMPILED.append(_compile())
    return _COMPILED[0]


def _compile() -> tuple[Any, Any, Any]:
    try:
        import numba  # noqa: PLC0415  (optional: the `numba` extra)
    except ImportError:
        return None, None, None
    try:
        curves = numba.njit(cache=True, nogil=True)(curves_one)
        activations = numba.njit(cache=True, nogil=True)(activations_one)
        terms = numba.njit(cache=True, nogil=True)(balanced_terms)
        one = np.ones(1)
        curves(one, np.ones((ROWS, 1)), np.empty(1), np.empty(1))  # compile or load now
        frozen = np.ones(1)
        frozen.setflags(write=False)  # the curves' arrays and a solver's forces are read-only
        for forces in (frozen, one):
            activations(forces, frozen, frozen, frozen, 1e-9, np.empty(1))
        index = np.zeros(1, dtype=np.int32)  # mjData's sparse pattern; the plan's ids read-only
        ids = np.zeros(1, dtype=np.int64)
        ids.setflags(write=False)
        terms(one, index + 1, index, index, ids, ids, one, one, one, one, one, frozen,
              np.empty((1, 1)), np.empty((TERMS, 1)))
        return curves, activations, terms
    except Exception as e:  # noqa: BLE001  (a numba that cannot compile here: numpy instead)
        logger.warning("numba %s could not compile limbsim.muscles.mujoco_muscle_compiled (%s: %s); "
                       "MuJoCo's muscle curves and statics run in numpy", numba.__version__,
                       type(e).__name__, e)
        return None, None, None
