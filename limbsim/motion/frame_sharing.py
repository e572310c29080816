"""Force sharing frame after frame by a dual Newton method that starts from the previous frame's dual.

Each frame ``f`` of a motion asks for the same kind of problem, with matrices that change a
little from one frame to the next::

    minimise  sum_k c_k |y_k|^p   subject to   At_f y = tau_f,   lo_f <= y <= hi_f

``y`` are the unknowns in the caller's scaling (activations, ``F / F0``, reserve activations),
``At_f`` ``(J, K)`` the generalized force per unit of each (moment arm times force per unit),
``tau_f`` ``(J,)`` the torque to supply, ``c`` ``(K,)`` positive weights, ``p > 1``. Bounds may
be infinite (reserve actuators).

**Method.** The dual function ``g(nu) = min_{lo<=y<=hi} sum c |y|^p - nu^T (At y - tau)`` is
concave and smooth; its minimiser is explicit, ``y_k(nu) = clip(sign(s_k) (|s_k| / (p c_k))^(1 /
(p - 1)), lo_k, hi_k)`` with ``s = At^T nu``, and its gradient is the equilibrium residual
``tau - At y(nu)``. Newton's method on ``g`` (Hessian ``-At W At^T``, ``W`` the derivative
``dy/ds`` of the muscles strictly inside their bounds, a backtracking Armijo line search) stops
when the residual is below :data:`EQUILIBRIUM_RTOL` of the torque scale. At that point the primal
``y(nu)`` is within bounds and stationary by construction, so the only error is the residual.

**Warm start.** The dual ``nu`` holds the active set (which muscles sit at a bound), so starting
frame ``f`` from frame ``f-1``'s ``nu`` usually needs one or two Newton steps. A cold start
(``warm=False``) starts every frame from the unconstrained quadratic optimum. Both stop at the same
tolerance on the same strictly convex problem, so they give the same answer (tested).

A frame that does not converge in :data:`MAX_ITERATIONS` (an infeasible frame: the muscles cannot
supply ``tau`` and ``nu`` runs off to infinity) is reported with outcome :data:`NOT_CONVERGED`;
the caller decides (a linear programme for the torque short, or the cvxpy problem). The next frame
then starts cold.

The loops are written for numba (``cache=True``) and run as plain Python without it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CONVERGED", "EQUILIBRIUM_RTOL", "MAX_ITERATIONS", "NOT_CONVERGED", "solve_frames"]

CONVERGED = 0
NOT_CONVERGED = 1

EQUILIBRIUM_RTOL = 1e-11
"""Newton stops when ``max |tau - At y| <= EQUILIBRIUM_RTOL * (1 + capacity)``, ``capacity`` the
largest ``sum_k |At_jk| max(|lo_k|, |hi_k|)`` over joints (finite bounds only) and ``|tau|``: on
Arm26 (~40 N·m of capacity) 4e-10 N·m, far below anything physical, well above round-off
(a dual Newton on the right active set lands at ~1e-14 relative)."""

MAX_ITERATIONS = 60
"""Newton steps per frame before the frame is handed back as not converged (a feasible frame
takes 1-3 warm, 3-8 cold)."""

_ARMIJO = 1e-4
_MAX_HALVINGS = 50
_REGULARISATION = 1e-12  # times the cold-start Hessian: keeps H invertible with no free muscle


def _solve_small(h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``h^-1 r`` for a small square ``h`` (Gaussian elimination with partial pivoting)."""
    j = r.shape[0]
    m = h.copy()
    v = r.copy()
    for col in range(j):
        piv = col
        big = abs(m[col, col])
        for row in range(col + 1, j):
            if abs(m[row, col]) > big:
                big = abs(m[row, col])
                piv = row
        if piv != col:
            for cc in range(j):
                tmp = m[col, cc]
                m[col, cc] = m[piv, cc]
                m[piv, cc] = tmp
            tmp = v[col]
            v[col] = v[piv]
            v[piv] = tmp
        if m[col, col] == 0.0:
            m[col, col] = 1e-300
        for row in range(col + 1, j):
            factor = m[row, col] / m[col, col]
            for cc in range(col, j):
                m[row, cc] -= factor * m[col, cc]
            v[row] -= factor * v[col]
    out = np.empty(j)
    for row in range(j - 1, -1, -1):
        acc = v[row]
        for cc in range(row + 1, j):
            acc -= m[row, cc] * out[cc]
        out[row] = acc / m[row, row]
    return out


def _primal(at, nu, c, p, lo, hi, y, s, free) -> None:
    """``s = At^T nu``, ``y = y(nu)`` and which ``y`` are strictly inside their bounds, in place."""
    j, k = at.shape
    inv = 1.0 / (p - 1.0)
    for kk in range(k):
        acc = 0.0
        for a in range(j):
            acc += at[a, kk] * nu[a]
        s[kk] = acc
        if p == 2.0:
            yk = acc / (2.0 * c[kk])
        else:
            mag = (abs(acc) / (p * c[kk])) ** inv
            yk = mag if acc >= 0.0 else -mag
        free[kk] = lo[kk] < yk < hi[kk]
        y[kk] = min(max(yk, lo[kk]), hi[kk])


def _dual_value(at, nu, tau, c, p, y, s) -> float:
    acc = 0.0
    for kk in range(y.shape[0]):
        acc += c[kk] * abs(y[kk]) ** p - s[kk] * y[kk]
    for a in range(nu.shape[0]):
        acc += nu[a] * tau[a]
    return acc


def _residual(at, tau, y, r) -> float:
    """``r = tau - At y`` in place; returns ``max |r|``."""
    j, k = at.shape
    size = 0.0
    for a in range(j):
        acc = 0.0
        for kk in range(k):
            acc += at[a, kk] * y[kk]
        r[a] = tau[a] - acc
        size = max(size, abs(r[a]))
    return size


def _cold_dual(at, tau, c) -> np.ndarray:
    """The unconstrained quadratic optimum's dual: ``(At diag(1/2c) At^T) nu = tau``."""
    j, k = at.shape
    h = np.zeros((j, j))
    for a in range(j):
        for b in range(j):
            acc = 0.0
            for kk in range(k):
                acc += at[a, kk] * at[b, kk] / (2.0 * c[kk])
            h[a, b] = acc
    trace = 0.0
    for a in range(j):
        trace += h[a, a]
    for a in range(j):
        h[a, a] += 1e-12 * max(trace, 1e-300)
    return _solve_small(h, tau)


def _one_frame(at, tau, lo, hi, c, p, nu, tol):
    """Newton from ``nu``; returns ``(y, nu, iterations, outcome)``."""
    j, k = at.shape
    y = np.empty(k)
    s = np.empty(k)
    free = np.empty(k, dtype=np.bool_)
    y2 = np.empty(k)
    s2 = np.empty(k)
    free2 = np.empty(k, dtype=np.bool_)
    r = np.empty(j)
    h = np.empty((j, j))
    h0 = np.empty((j, j))
    for a in range(j):
        for b in range(j):
            acc = 0.0
            for kk in range(k):
                acc += at[a, kk] * at[b, kk] / (2.0 * c[kk])
            h0[a, b] = acc
    _primal(at, nu, c, p, lo, hi, y, s, free)
    size = _residual(at, tau, y, r)
    g = _dual_value(at, nu, tau, c, p, y, s)
    iterations = 0
    while size > tol:
        if iterations == MAX_ITERATIONS:
            return y, nu, iterations, NOT_CONVERGED
        iterations += 1
        for a in range(j):
            for b in range(j):
                acc = 0.0
                for kk in range(k):
                    if not free[kk]:
                        continue
                    if p == 2.0:
                        w = 1.0 / (2.0 * c[kk])
                    else:  # dy/ds = 1 / (p (p-1) c |y|^(p-2))
                        w = 1.0 / (p * (p - 1.0) * c[kk] * max(abs(y[kk]), 1e-12) ** (p - 2.0))
                    acc += at[a, kk] * w * at[b, kk]
                h[a, b] = acc + _REGULARISATION * h0[a, b]
        step = _solve_small(h, r)
        slope = 0.0
        for a in range(j):
            slope += r[a] * step[a]
        noise = 1e-14 * (abs(g) + 1.0)
        t = 1.0
        accepted = False
        cand = np.empty(j)
        for _ in range(_MAX_HALVINGS):
            for a in range(j):
                cand[a] = nu[a] + t * step[a]
            _primal(at, cand, c, p, lo, hi, y2, s2, free2)
            g2 = _dual_value(at, cand, tau, c, p, y2, s2)
            if g2 >= g + _ARMIJO * t * slope - noise:
                accepted = True
                break
            t *= 0.5
        if not accepted:
            return y, nu, iterations, NOT_CONVERGED
        nu = cand
        y, y2 = y2, y
        s, s2 = s2, s
        free, free2 = free2, free
        g = g2
        size = _residual(at, tau, y, r)
    return y, nu, iterations, CONVERGED


def solve_frames(at: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: np.ndarray,
                 p: float, warm: bool):
    """Solve every frame in order (module docstring).

    Args:
        at: ``(N, J, K)`` generalized force per unit of each unknown, per frame.
        tau: ``(N, J)`` the generalized force to supply.
        lo, hi: ``(N, K)`` bounds on the unknowns (may be infinite).
        c: ``(K,)`` positive weights; p: the exponent (> 1).
        warm: start each frame from the previous converged frame's dual.

    Returns:
        ``y`` ``(N, K)``, ``nu`` ``(N, J)``, ``iterations`` ``(N,)``, ``outcome`` ``(N,)``
        (:data:`CONVERGED` or :data:`NOT_CONVERGED`).
    """
    n, j, k = at.shape
    y_out = np.empty((n, k))
    nu_out = np.empty((n, j))
    iterations = np.zeros(n, dtype=np.int64)
    outcome = np.zeros(n, dtype=np.int64)
    have = False
    previous = np.zeros(j)
    for f in range(n):
        capacity = 0.0
        for a in range(j):
            acc = 0.0
            for kk in range(k):
                bound = max(abs(lo[f, kk]), abs(hi[f, kk]))
                if bound < math.inf:
                    acc += abs(at[f, a, kk]) * bound
            capacity = max(capacity, acc, abs(tau[f, a]))
        tol = EQUILIBRIUM_RTOL * (1.0 + capacity)
        start = previous.copy() if (warm and have) else _cold_dual(at[f], tau[f], c)
        y, nu, it, out = _one_frame(at[f], tau[f], lo[f], hi[f], c, p, start, tol)
        y_out[f] = y
        nu_out[f] = nu
        iterations[f] = it
        outcome[f] = out
        have = out == CONVERGED
        if have:
            previous = nu.copy()
    return y_out, nu_out, iterations, outcome


def _compile():
    """Replace the loops by numba's compiled versions when numba is installed (and wanted)."""
    global _solve_small, _primal, _dual_value, _residual, _cold_dual, _one_frame, solve_frames
    from limbsim.fast_one import numba_wanted
    if not numba_wanted():
        return
    try:
        import numba
    except ImportError:
        return
    jit = numba.njit(cache=True)
    _solve_small = jit(_solve_small)
    _primal = jit(_primal)
    _dual_value = jit(_dual_value)
    _residual = jit(_residual)
    _cold_dual = jit(_cold_dual)
    _one_frame = jit(_one_frame)
    solve_frames = jit(solve_frames)


_compile()
