"""One posture of the fast batch loop on MuJoCo's muscles, after MuJoCo's stages, in one compiled call.

:func:`limbsim.solve.mujoco_fast_rows.solve_rows` runs MuJoCo's stages at rest for a posture
(:func:`limbsim.statics.general.run_stages`), then :func:`row`: MuJoCo's muscle curves
(:func:`~limbsim.muscles.mujoco_muscle_compiled.curves_one`), the statics' balanced terms
(:func:`~limbsim.muscles.mujoco_muscle_compiled.balanced_terms`), the physiological bounds, the
dual Newton force sharing (:func:`limbsim.solve.fast_one.solve_one`) and the activations
(:func:`~limbsim.muscles.mujoco_muscle_compiled.activations_one`), written into row ``i`` of the
batch's arrays. These are the functions the one-posture path calls one by one, called here with
the same inputs in the same order, so a row has the one-posture path's bits; one call instead of
five saves their fixed costs and the arrays between them.

:func:`kernel` compiles it with numba (``cache=True``) on first use; without numba (or with
``LIMBSIM_NUMBA=0``) it returns None and the batch takes the one-posture path row by row.
"""

from __future__ import annotations

import logging
from typing import Any

import limbsim.muscles.mujoco_muscle_compiled as curves_module
import limbsim.solve.fast_one as fast_one

__all__ = ["ACTIVATIONS_OUTSIDE", "LIMIT_ENGAGED", "LOAD_TOO_LARGE", "NOT_SOLVED", "SETTLED", "kernel", "row"]

logger = logging.getLogger(__name__)

SETTLED = 0
""":func:`row`'s state: solved, activations defined and in [0, 1]: ready for MuJoCo's check."""
LOAD_TOO_LARGE = 1
"""The load torque's square overflows: the one-posture path refuses it, naming the coordinate."""
LIMIT_ENGAGED = 2
"""A limit MuJoCo engages adds torque: the one-posture path names it in its message."""
NOT_SOLVED = 3
"""Newton did not settle the posture alone (not converged, or a load the reference's LP decides)."""
ACTIVATIONS_OUTSIDE = 4
"""Some activation is undefined (NaN) or outside [0, 1]: the one-posture path says why."""

_curves_one = curves_module.curves_one
_balanced_terms = curves_module.balanced_terms
_activations_one = curves_module.activations_one
_solve_one = fast_one.solve_one


def row(i, actuator_length, muscle_ids, params, moment, rownnz, rowadr, colind, dofs, bias,
        passive_q, actuator_q, constraint_q, load_q, load_N, curve_fmax, fmax, pcsa, c, p,
        objective, scale,
        newton_params, headroom, activation_tol, roundoff, engaged_tol, squarable,
        lengths, active, passive, arms, terms, solved, activations, iterations, values):
    """Row ``i`` of the batch from MuJoCo's data at the posture; returns its state
    (:data:`SETTLED` ... :data:`ACTIVATIONS_OUTSIDE`).

    Reads ``actuator_length`` (nu,), MuJoCo's sparse ``actuator_moment`` (``moment``,
    ``rownnz``, ``rowadr``, ``colind``) and generalised forces (nv,) and the load's (nv,)
    ``load_q`` of magnitude ``load_N``; ``curve_fmax`` (K,) is the curves' F0 (the activations'
    tolerance), ``fmax``, ``pcsa``, ``c``, ``p``, ``objective``, ``scale`` and ``newton_params``
    the force sharing's (:class:`~limbsim.sharing.dual_newton.FastSharing`'s); writes ``lengths``, ``active``, ``passive`` (N, K),
    ``arms`` (N, J, K), ``terms`` (N, TERMS, J), and where solved ``solved`` (N, 4K + 2J: forces,
    lower and upper bound duals, -, residual, dual as :func:`~limbsim.solve.fast_one.solve_one`'s
    ``out``), ``activations`` (N, K), ``iterations`` (N,) and ``values`` (N,).
    """
    k = muscle_ids.shape[0]
    j = dofs.shape[0]
    for kk in range(k):
        lengths[i, kk] = actuator_length[muscle_ids[kk]]
    _curves_one(lengths[i], params, active[i], passive[i])
    _balanced_terms(moment, rownnz, rowadr, colind, dofs, muscle_ids, bias, passive_q, actuator_q,
                    constraint_q, load_q, passive[i], arms[i], terms[i])
    for a in range(j):
        if not abs(terms[i, 4, a]) <= squarable:
            return LOAD_TOO_LARGE
    for a in range(j):
        if not abs(terms[i, 3, a]) <= engaged_tol:
            return LIMIT_ENGAGED
    lower = passive[i].copy()
    upper = passive[i] + active[i]
    lo = lower / fmax
    hi = upper / fmax
    tau = terms[i, 5].copy()
    loaded = load_N > 0.0
    direction = -terms[i, 4] / load_N if loaded else tau
    its, outcome, value, holds, out = _solve_one(
        arms[i], fmax, pcsa, tau, lo, hi, lower, upper, c, p, objective, scale, direction,
        load_N * headroom if loaded else 0.0, fmax, fmax, newton_params)
    if outcome != fast_one._NEWTON or (loaded and not holds):
        return NOT_SOLVED
    _activations_one(out[:k], passive[i], active[i], curve_fmax, activation_tol, activations[i])
    for kk in range(k):
        a = activations[i, kk]
        if not (-roundoff <= a <= 1.0 + roundoff):
            return ACTIVATIONS_OUTSIDE
    solved[i] = out
    iterations[i] = its
    values[i] = value
    return SETTLED


_COMPILED: list[Any] = []


def kernel() -> Any:
    """The compiled :func:`row`, or None without numba (or with ``LIMBSIM_NUMBA=0``, or when
    the kernels it calls are not compiled); compiled or loaded from numba's cache once."""
    return fast_one.compiled_once(_COMPILED, _compile)


def _compile() -> Any:
    global _curves_one, _balanced_terms, _activations_one, _solve_one
    if fast_one.kernels() is None or curves_module.kernel() is None:
        return None
    try:
        import numba  # noqa: PLC0415  (optional: the `numba` extra)

        jit = numba.njit(cache=True, nogil=True)
        # the functions row calls, as compiled dispatchers (numba reads these globals when it
        # compiles row)
        _curves_one, _balanced_terms, _activations_one = (
            jit(f) for f in (curves_module.curves_one, curves_module.balanced_terms,
                             curves_module.activations_one))
        _solve_one = fast_one.kernels().solve_one
        return jit(row)
    except Exception as e:  # noqa: BLE001  (a numba that cannot compile here: the slower path)
        logger.warning("numba %s could not compile limbsim.solve.mujoco_row_kernel (%s: %s); "
                       "batches on MuJoCo's muscles run posture by posture", numba.__version__,
                       type(e).__name__, e)
        return None
