"""The dual Newton method's one source: its Newton step, Farkas certificate and line search, for
one problem (:func:`newton`) and for many in order, cold or warm-started (:func:`newton_many`),
with the method's constants.

Every caller runs these functions: :class:`limbsim.sharing.dual_newton.FastSharing` for one
posture (inside the compiled :mod:`limbsim.solve.fast_one`) and for a batch, and
:mod:`limbsim.motion.frame_sharing` for the frames of a motion. The problem, in the caller's
scaled unknowns y::

    minimise  Σ_k c_k |y_k|^p   subject to   Ã y = τ,   lo <= y <= hi        (p > 1)

``Ã`` (J, K) the torque per unit of each unknown, τ (J,), bounds (K,) that may be infinite
(a motion's reserve actuators). For a dual ν (J,) each unknown's Lagrangian term is minimised in
closed form, ``y_k(ν) = clip(sign(s_k) (|s_k| / (p c_k))^(1/(p-1)), lo_k, hi_k)`` with
``s = Ãᵀν``; the concave dual ``g(ν)`` has the equilibrium residual ``τ - Ã y(ν)`` as gradient
and is maximised by Newton steps (matrix ``Ã diag(dy/ds) Ãᵀ`` over the unknowns strictly inside
their bounds), a line search on g and, where the residual stagnates, a Farkas certificate that
the box cannot supply τ.

**Written once, run two ways.** The method (:func:`newton`, :func:`_line_search`,
:func:`newton_many`, :func:`_prepare`) is written once as scalar control flow over a handful of
vector primitives (``s = Ãᵀν`` and y(s), the residual, g, the Newton matrix, the box's support).
:func:`numpy_kernels` runs that source in Python with the primitives as numpy one-liners;
:func:`compiled_kernels` compiles the same source with numba (``cache=True``) with the primitives
as loops. Only the primitives have two forms (tested equal); the iteration, tolerances,
certificate and line search are the same code.
"""

from __future__ import annotations

import math
import types
from typing import Any, NamedTuple

import numpy as np

__all__ = ["CURVATURE_ETA", "EQUILIBRIUM_RTOL", "LINE_SEARCH_MAX_TRIALS", "NEWTON_MAX_ITERATIONS",
           "NewtonKernels", "compiled_kernels", "newton_params", "numpy_kernels"]

EQUILIBRIUM_RTOL = 1e-12
"""Force sharing: a posture is converged when ``max_j |A F - τ|_j <= EQUILIBRIUM_RTOL *
capacity``, where capacity is the largest torque its muscles can produce about any balanced
joint (N·m, tens to hundreds): ~100 ulp of the torques summed, so round-off cannot stall it, and
~1e-10 N·m, four orders below the tests' equilibrium tolerance (1e-8 N·m). Newton converges
quadratically, so the last step takes the residual from ~1e-6 to round-off anyway."""

NEWTON_MAX_ITERATIONS = 50
"""Newton iterations before a posture is handed to the cvxpy reference. Observed on the real
model: 2-5 iterations for F01 and F03, 3-12 for F02 (its ``x(s) = sqrt(s)`` has unbounded
slope where a muscle switches on); a posture near the edge of what the muscles can hold may
take more."""

LINE_SEARCH_MAX_TRIALS = 40
"""Step lengths tried per Newton iteration before the best one is taken."""

CURVATURE_ETA = 0.5
"""Line-search acceptance: |d g / d t| at the new point at most this fraction of its value at
t = 0 (a curvature condition, as in strong Wolfe). It stops Newton from cycling across the
kink of F02's x(s) at s = 0, where an Armijo-only search accepts steps that overshoot."""

DUAL_NOISE_RTOL = 1e-12
"""The dual may not decrease by more than this relative amount along an accepted step: near the
optimum its changes are at round-off, and only the directional derivative is informative."""

REGULARISATION = 1e-13
"""Newton matrix H + 1e-13 R, R = H_ref + 1e-12 trace(H_ref) I, H_ref the matrix with every
unknown free (p = 2 slopes): keeps H invertible when fewer unknowns than joints are free, in the
problem's own metric (the I term only matters for a joint no muscle crosses). A multiple of I
alone gave steps 1e7 too long near the largest holdable load. A Levenberg-Marquardt term
proportional to the residual was tried: it cost one iteration more on every QP (whose undamped
Newton step is exact once the active set is right) and saved only 2 of 1600 near-limit F02
postures."""

STAGNATION = 0.5
"""A Farkas certificate is looked for only in iterations that did not halve the residual: when
the load cannot be held the residual cannot fall below the deficit, so it stagnates, while a
converging Newton iteration halves it (or better) and skips the test."""

CERTIFICATE_RTOL = 1e-9
"""A direction y certifies that the load cannot be held when max over the box of yᵀÃx falls
short of yᵀτ by more than this times (capacity + |τ|): far above round-off, far below the
deficit LP's 1e-6 N·m, so a certified posture is one the LP also calls infeasible (else the
reference decides). ``inf`` turns the certificate off."""

SLOPE_FLOOR = 1e-12
"""For p != 2, ``dy/ds = 1 / (p (p-1) c |y|^(p-2))`` is evaluated at ``max(|y|, 1e-12)``: finite
where a free unknown is at 0 (a signed reserve at p = 3), and unchanged for any |y| > 1e-12 (a
muscle below 1e-12 of its scale carries no load that matters)."""

NEWTON, CERTIFIED, NOT_CONVERGED = 0, 1, 2
"""Outcomes of :func:`newton`: converged, certified infeasible, not converged."""

_TINY = 2.2250738585072014e-308  # the smallest normal float64


def newton_params(*, max_iterations: int = NEWTON_MAX_ITERATIONS,
                  max_trials: int = LINE_SEARCH_MAX_TRIALS,
                  equilibrium_rtol: float = EQUILIBRIUM_RTOL,
                  certificate_rtol: float = CERTIFICATE_RTOL, stagnation: float = STAGNATION,
                  regularisation: float = REGULARISATION, noise_rtol: float = DUAL_NOISE_RTOL,
                  curvature_eta: float = CURVATURE_ETA, tolerance_floor: float = 0.0,
                  tolerance_counts_torque: bool = False) -> np.ndarray:
    """The method's constants packed for the kernels, (10,) floats.

    The equilibrium tolerance is ``equilibrium_rtol * max(tolerance_floor + max(capacity,
    |τ|_max if tolerance_counts_torque else 0), tiny)``, capacity the largest
    ``Σ_k |Ã_jk| max(|lo_k|, |hi_k|)`` over joints (finite bounds only): force sharing uses
    ``equilibrium_rtol * capacity``, a motion ``1e-11 (1 + max(capacity, |τ|))``.
    """
    return np.array([max_iterations, max_trials, equilibrium_rtol, certificate_rtol, stagnation,
                     regularisation, noise_rtol, curvature_eta, tolerance_floor,
                     float(tolerance_counts_torque)], dtype=float)


# --------------------------------------------------------------------------- the method (once)


def _prepare(at, tau, lo, hi, c, p, params):
    """Per problem: the closed form's factor ``inv`` (K,), the p = 2 slopes (K,), the
    regularisation matrix R (J, J) of :data:`REGULARISATION`, the equilibrium tolerance and the
    certificate's margin."""
    j, k = at.shape
    slope0 = np.empty(k)
    inv = np.empty(k)
    _factors(c, p, slope0, inv)
    h_reg = np.empty((j, j))
    _gram(at, slope0, h_reg, 0.0, h_reg)
    trace = 0.0
    for a in range(j):
        trace += h_reg[a, a]
    trace = max(trace, _TINY)
    for a in range(j):
        h_reg[a, a] += 1e-12 * trace
    capacity = _capacity(at, lo, hi)
    tau_max = _absmax(tau)
    scale = params[8] + max(capacity, tau_max if params[9] != 0.0 else 0.0)
    tol = params[2] * max(scale, _TINY)
    margin = params[3] * (max(capacity, _TINY) + tau_max)
    return inv, slope0, h_reg, tol, margin


def cold_start(at, tau, c, p, lo, hi, params):
    """The dual of the unconstrained p = 2 optimum, ``R ν = τ``: Newton's cold start."""
    _, _, h_reg, _, _ = _prepare(at, tau, lo, hi, c, p, params)
    return _solve_sym(h_reg, tau)


def newton(at, tau, lo, hi, c, p, start, warm, params):
    """Maximises the dual for one problem (module docstring), from ``start`` if ``warm`` else
    from :func:`cold_start`.

    Args:
        at: (J, K) Ã; tau: (J,); lo, hi, c: (K,); p: the exponent (> 1); start: (J,) a dual
            (read only when ``warm``); params: :func:`newton_params`.

    Returns:
        y (K,), ν (J,), iterations, outcome (:data:`NEWTON`, :data:`CERTIFIED`,
        :data:`NOT_CONVERGED`).
    """
    j, k = at.shape
    max_iterations, max_trials = int(params[0]), int(params[1])
    stagnation, regularisation = params[4], params[5]
    inv, slope0, h_reg, tol, margin = _prepare(at, tau, lo, hi, c, p, params)
    nu = start.copy() if warm else _solve_sym(h_reg, tau)
    s = np.empty(k)
    x = np.empty(k)
    free = np.empty(k, dtype=np.bool_)
    r = np.empty(j)
    s2 = np.empty(k)
    x2 = np.empty(k)
    free2 = np.empty(k, dtype=np.bool_)
    r2 = np.empty(j)
    cand = np.empty(j)
    h = np.empty((j, j))
    weight = np.empty(k)
    unit = np.empty(j)
    # the state at ν: s = Ãᵀν, y(ν), its free unknowns, the residual r and the dual g (have_g
    # False: not yet computed); an accepted line-search trial hands its own state on
    _primal(at, nu, inv, lo, hi, p, s, x, free)
    _residual(at, tau, x, r)
    have_g = False
    g = 0.0
    outcome = NOT_CONVERGED
    iterations = 0
    previous = math.inf
    for sweep in range(max_iterations + 1):
        size = _absmax(r)
        if size <= tol:
            outcome = NEWTON
            break
        if sweep == max_iterations:
            break
        iterations += 1
        _slopes(x, free, c, p, slope0, weight)
        _gram(at, weight, h_reg, regularisation, h)
        step = _solve_sym(h, r)
        if size > stagnation * previous:
            # look for a Farkas direction among the step, the residual and ν itself (which
            # grows along one when the load cannot be held): the box cannot reach τ along y if
            # max over the box of yᵀÃx < yᵀτ
            certified = False
            for which in range(3):
                y = step if which == 0 else (r if which == 1 else nu)
                big = max(_absmax(y), 1e-300)
                for a in range(j):
                    unit[a] = y[a] / big
                if _support(at, unit, lo, hi) - _dot(unit, tau) < -margin:
                    certified = True
            if certified:
                outcome = CERTIFIED
                break
        previous = size
        g0 = g if have_g else _dual(c, p, x, s, nu, tau)
        t, accepted, g2 = _line_search(at, tau, lo, hi, c, p, inv, nu, step, r, g0, max_trials,
                                       params[6], params[7], cand, s2, x2, free2, r2)
        if accepted:  # the trial's state is the new state
            nu, cand = cand, nu
            s, s2 = s2, s
            x, x2 = x2, x
            free, free2 = free2, free
            r, r2 = r2, r
            g, have_g = g2, True
        else:
            _axpy(nu, t, step, cand)
            nu, cand = cand, nu
            _primal(at, nu, inv, lo, hi, p, s, x, free)
            _residual(at, tau, x, r)
            have_g = False
    return x, nu, iterations, outcome


def _line_search(at, tau, lo, hi, c, p, inv, nu, step, r, g0, max_trials, noise_rtol,
                 curvature_eta, cand, s2, x2, free2, r2):
    """A step length t along the Newton step that increases the concave dual g.

    ``φ(t) = g(ν + t step)`` has ``φ'(t) = stepᵀ r(ν + t step)`` (r the equilibrium residual),
    decreasing in t. A trial is accepted when ``|φ'(t)| <= η φ'(0)`` and φ did not decrease
    beyond round-off; otherwise the bracket around the maximum of φ is narrowed (doubling while
    φ' > 0 and no upper end is known, regula falsi with a bisection safeguard). Where no trial
    is accepted, the trial with the largest φ is returned, or the full step if none increased φ
    beyond round-off (next to the solution, where φ is flat to round-off and the Newton step is
    the right one).

    Returns:
        t, accepted, g at the accepted trial; when accepted, ``cand, s2, x2, free2, r2`` hold
        that trial's ν, s, y, free unknowns and residual.
    """
    d0 = _dot(r, step)  # φ'(0) > 0: the step is an ascent direction
    noise = noise_rtol * (abs(g0) + 1.0)
    low, high, d_low, d_high = 0.0, math.inf, d0, -math.inf
    best_t, best_g = 0.0, g0
    t = 1.0
    for _ in range(max_trials):
        _axpy(nu, t, step, cand)
        _primal(at, cand, inv, lo, hi, p, s2, x2, free2)
        _residual(at, tau, x2, r2)
        d = _dot(r2, step)
        g2 = _dual(c, p, x2, s2, cand, tau)
        if g2 > best_g:
            best_t, best_g = t, g2
        if abs(d) <= curvature_eta * d0 and g2 >= g0 - noise:
            return t, True, g2
        if d > 0:
            low, d_low = t, d
        else:
            high, d_high = t, d
        if math.isinf(high):
            t = 2.0 * low
            continue
        width = high - low
        secant = low + width * d_low / (d_low - d_high)
        if low + 0.05 * width < secant < high - 0.05 * width:
            t = secant
        else:
            t = low + 0.5 * width
    return (best_t if best_t > 0.0 else 1.0), False, 0.0


def newton_many(at, tau, lo, hi, c, p, warm, params):
    """:func:`newton` for N problems in order; with ``warm`` each starts from the previous
    converged problem's dual (a motion's frames), else cold.

    Args:
        at: (N, J, K); tau: (N, J); lo, hi: (N, K); c: (K,); p, warm, params: as
            :func:`newton`.

    Returns:
        y (N, K), ν (N, J), iterations (N,), outcome (N,).
    """
    n, j, k = at.shape
    y_out = np.empty((n, k))
    nu_out = np.empty((n, j))
    iterations = np.zeros(n, dtype=np.int64)
    outcome = np.zeros(n, dtype=np.int64)
    have = False
    previous = np.zeros(j)
    for f in range(n):
        y, nu, it, out = newton(at[f], tau[f], lo[f], hi[f], c, p, previous, warm and have,
                                params)
        y_out[f] = y
        nu_out[f] = nu
        iterations[f] = it
        outcome[f] = out
        have = out == NEWTON
        if have:
            previous = nu
    return y_out, nu_out, iterations, outcome


_METHOD = ("_prepare", "cold_start", "newton", "_line_search", "newton_many")


# --------------------------------------------------------------------------- primitives: numpy


def _factors_np(c, p, slope0, inv):
    """slope0 = 1/(2c) (the p = 2 slopes); inv = 1/(p c), the closed form's factor."""
    np.divide(0.5, c, out=slope0)
    if p == 2.0:
        inv[:] = slope0
    else:
        np.divide(1.0 / p, c, out=inv)


def _primal_np(at, nu, inv, lo, hi, p, s, x, free):
    """s = Ãᵀν; y(s) clipped to [lo, hi] in x; free: y strictly inside; in place."""
    np.matmul(nu, at, out=s)
    if p == 2.0:
        y = s * inv
    elif p == 3.0:
        y = np.copysign(np.sqrt(np.abs(s) * inv), s)
    else:
        y = np.copysign((np.abs(s) * inv) ** (1.0 / (p - 1.0)), s)
    np.greater(y, lo, out=free)
    free &= y < hi
    np.minimum(np.maximum(y, lo), hi, out=x)


def _residual_np(at, tau, x, r):
    """r = τ - Ã x, in place."""
    np.subtract(tau, at @ x, out=r)


def _dual_np(c, p, x, s, nu, tau):
    """g(ν) = Σ (c |y|^p - s y) + νᵀτ at y = y(ν)."""
    ax = np.abs(x)
    xp = ax * ax if p == 2.0 else (ax * ax * ax if p == 3.0 else ax ** p)
    return float(c @ xp - s @ x + nu @ tau)


def _slopes_np(x, free, c, p, slope0, weight):
    """dy/ds of the free unknowns (0 for the others), in place."""
    if p == 2.0:
        np.multiply(slope0, free, out=weight)
        return
    ay = np.maximum(np.abs(x), SLOPE_FLOOR)
    if p == 3.0:
        v = 1.0 / (6.0 * c * ay)
    else:
        v = 1.0 / (p * (p - 1.0) * c * ay ** (p - 2.0))
    np.multiply(v, free, out=weight)


def _gram_np(at, weight, add, amount, h):
    """h = Ã diag(weight) Ãᵀ + amount add, in place (h may be add when amount is 0)."""
    out = (at * weight) @ at.T
    if amount != 0.0:
        out += amount * add
    h[:] = out


def _capacity_np(at, lo, hi):
    """max_j Σ_k |Ã_jk| max(|lo_k|, |hi_k|) over finite bounds (N·m)."""
    reach = np.maximum(np.abs(lo), np.abs(hi))
    reach = np.where(np.isfinite(reach), reach, 0.0)
    return float((np.abs(at) @ reach).max())


def _support_np(at, unit, lo, hi):
    """max over the box of unitᵀ Ã y (inf where an unbounded unknown can move along it)."""
    push = unit @ at
    with np.errstate(invalid="ignore"):
        term = np.where(push == 0.0, 0.0, np.maximum(push * lo, push * hi))
    return float(term.sum())


def _absmax_np(v):
    """max |v_i| (NaN if any entry is NaN)."""
    return float(np.abs(v).max())


def _dot_np(a, b):
    return float(a @ b)


def _axpy_np(nu, t, step, out):
    """out = ν + t step."""
    np.multiply(step, t, out=out)
    out += nu


def _solve_sym_np(h, r):
    """Solves the small symmetric system h x = r: closed form for J <= 2."""
    if h.shape[0] == 2:
        (a, b), (_, d) = h.tolist()
        r0, r1 = r.tolist()
        det = a * d - b * b
        return np.array([(d * r0 - b * r1) / det, (a * r1 - b * r0) / det])
    if h.shape[0] == 1:
        return r / h[0]
    return _solve_sym_loops(h, r)


# --------------------------------------------------------------------------- primitives: loops


def _factors_loops(c, p, slope0, inv):
    for kk in range(c.shape[0]):
        slope0[kk] = 0.5 / c[kk]
        inv[kk] = slope0[kk] if p == 2.0 else (1.0 / p) / c[kk]


def _primal_loops(at, nu, inv, lo, hi, p, s, x, free):
    j, k = at.shape
    root = 1.0 / (p - 1.0)
    for kk in range(k):
        acc = 0.0
        for a in range(j):
            acc += at[a, kk] * nu[a]
        s[kk] = acc
        if p == 2.0:
            yk = acc * inv[kk]
        elif p == 3.0:
            yk = math.copysign(math.sqrt(abs(acc) * inv[kk]), acc)
        else:
            yk = math.copysign((abs(acc) * inv[kk]) ** root, acc)
        free[kk] = lo[kk] < yk < hi[kk]
        x[kk] = min(max(yk, lo[kk]), hi[kk])


def _residual_loops(at, tau, x, r):
    j, k = at.shape
    for a in range(j):
        acc = 0.0
        for kk in range(k):
            acc += at[a, kk] * x[kk]
        r[a] = tau[a] - acc


def _dual_loops(c, p, x, s, nu, tau):
    acc = 0.0
    for kk in range(x.shape[0]):
        ax = abs(x[kk])
        xp = ax * ax if p == 2.0 else (ax * ax * ax if p == 3.0 else ax ** p)
        acc += c[kk] * xp - s[kk] * x[kk]
    for a in range(nu.shape[0]):
        acc += nu[a] * tau[a]
    return acc


def _slopes_loops(x, free, c, p, slope0, weight):
    for kk in range(x.shape[0]):
        if not free[kk]:
            weight[kk] = 0.0
        elif p == 2.0:
            weight[kk] = slope0[kk]
        elif p == 3.0:
            weight[kk] = 1.0 / (6.0 * c[kk] * max(abs(x[kk]), SLOPE_FLOOR))
        else:
            weight[kk] = 1.0 / (p * (p - 1.0) * c[kk]
                                * max(abs(x[kk]), SLOPE_FLOOR) ** (p - 2.0))


def _gram_loops(at, weight, add, amount, h):
    j, k = at.shape
    for a in range(j):
        for b in range(a, j):
            acc = 0.0
            for kk in range(k):
                acc += at[a, kk] * weight[kk] * at[b, kk]
            if amount != 0.0:
                acc += amount * add[a, b]
            h[a, b] = acc
            h[b, a] = acc


def _capacity_loops(at, lo, hi):
    j, k = at.shape
    capacity = 0.0
    for a in range(j):
        acc = 0.0
        for kk in range(k):
            reach = max(abs(lo[kk]), abs(hi[kk]))
            if reach < math.inf:
                acc += abs(at[a, kk]) * reach
        capacity = max(capacity, acc)
    return capacity


def _support_loops(at, unit, lo, hi):
    j, k = at.shape
    support = 0.0
    for kk in range(k):
        push = 0.0
        for a in range(j):
            push += unit[a] * at[a, kk]
        if push != 0.0:
            support += max(push * lo[kk], push * hi[kk])
    return support


def _absmax_loops(v):
    m = 0.0
    for i in range(v.shape[0]):
        a = abs(v[i])
        if a != a:
            return a
        if a > m:
            m = a
    return m


def _dot_loops(a, b):
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


def _axpy_loops(nu, t, step, out):
    for a in range(nu.shape[0]):
        out[a] = nu[a] + t * step[a]


def _solve_sym_loops(h, r):
    """Solves the small symmetric system h x = r: closed forms for J <= 3 (upper triangle
    read), Gaussian elimination with partial pivoting otherwise."""
    j = h.shape[0]
    out = np.empty(j)
    if j == 1:
        out[0] = r[0] / h[0, 0]
    elif j == 2:
        a, b, d = h[0, 0], h[0, 1], h[1, 1]
        det = a * d - b * b
        out[0] = (d * r[0] - b * r[1]) / det
        out[1] = (a * r[1] - b * r[0]) / det
    elif j == 3:
        a, b, c = h[0, 0], h[0, 1], h[0, 2]
        d, e, f = h[1, 1], h[1, 2], h[2, 2]
        c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
        c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
        det = a * c00 + b * c01 + c * c02
        out[0] = (c00 * r[0] + c01 * r[1] + c02 * r[2]) / det
        out[1] = (c01 * r[0] + c11 * r[1] + c12 * r[2]) / det
        out[2] = (c02 * r[0] + c12 * r[1] + c22 * r[2]) / det
    else:
        m = h.copy()
        v = r.copy()
        for col in range(j):
            piv = col
            for row in range(col + 1, j):
                if abs(m[row, col]) > abs(m[piv, col]):
                    piv = row
            if piv != col:
                for cc in range(j):
                    m[col, cc], m[piv, cc] = m[piv, cc], m[col, cc]
                v[col], v[piv] = v[piv], v[col]
            if m[col, col] == 0.0:
                m[col, col] = 1e-300
            for row in range(col + 1, j):
                factor = m[row, col] / m[col, col]
                for cc in range(col, j):
                    m[row, cc] -= factor * m[col, cc]
                v[row] -= factor * v[col]
        for row in range(j - 1, -1, -1):
            acc = v[row]
            for cc in range(row + 1, j):
                acc -= m[row, cc] * out[cc]
            out[row] = acc / m[row, row]
    return out


_PRIMITIVES = ("_factors", "_primal", "_residual", "_dual", "_slopes", "_gram", "_capacity",
               "_support", "_absmax", "_dot", "_axpy", "_solve_sym")

# the module's own names run numpy (numpy_kernels: the method as the module defines it)
_factors, _primal, _residual, _dual = _factors_np, _primal_np, _residual_np, _dual_np
_slopes, _gram, _capacity, _support = _slopes_np, _gram_np, _capacity_np, _support_np
_absmax, _dot, _axpy, _solve_sym = _absmax_np, _dot_np, _axpy_np, _solve_sym_np


# --------------------------------------------------------------------------- binding


class NewtonKernels(NamedTuple):
    """The method's entry points bound to one set of primitives (see the module docstring)."""

    newton: Any
    newton_many: Any
    cold_start: Any
    compiled: bool


_INLINED = ("_prepare", "_line_search")
# compiled inline into their callers, as the primitives are: a call between compiled functions
# passes each array as a struct and counts its references, ~30 calls per Newton iteration


def _bind(primitives: dict[str, Any], jit: Any = None, inline: Any = None) -> NewtonKernels:
    """The method's functions re-created over ``primitives`` (name -> function), compiled by
    ``jit`` (entry points) and ``inline`` (primitives and helpers) if given: the same code
    objects, other globals."""
    space = dict(globals())
    for name, function in primitives.items():
        space[name] = inline(function) if inline is not None else function
    for name in _METHOD:
        original = globals()[name]
        function = types.FunctionType(original.__code__, space, name, original.__defaults__)
        function.__qualname__ = original.__qualname__
        function.__module__ = original.__module__
        function.__doc__ = original.__doc__
        if jit is not None:
            function = (inline if name in _INLINED else jit)(function)
        space[name] = function
    return NewtonKernels(space["newton"], space["newton_many"], space["cold_start"],
                         jit is not None)


_NUMPY = NewtonKernels(newton, newton_many, cold_start, False)


def numpy_kernels() -> NewtonKernels:
    """The method run in Python over numpy primitives."""
    return _NUMPY


def loop_kernels() -> NewtonKernels:
    """The method run in Python over the loop primitives the compiled kernels use (slow: for
    testing the two primitive sets against each other without numba)."""
    return _bind({name: globals()[name + "_loops"] for name in _PRIMITIVES})


_COMPILED: list[NewtonKernels] = []


def compiled_kernels(numba: Any) -> NewtonKernels:
    """The method compiled by ``numba`` over the loop primitives (``cache=True``), once per
    process; raises what numba raises when it cannot compile (the caller decides).

    Compiled with numba's ``error_model="numpy"``: a division by zero (a singular Newton system,
    a flat secant) gives inf or NaN as in the numpy binding, which the caller reads as not
    converged, instead of raising ``ZeroDivisionError`` from inside the kernel."""
    if not _COMPILED:
        jit = numba.njit(cache=True, nogil=True, error_model="numpy")
        inline = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
        _COMPILED.append(_bind({name: globals()[name + "_loops"] for name in _PRIMITIVES},
                               jit, inline))
    return _COMPILED[0]
