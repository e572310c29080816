"""One posture's force sharing compiled with numba, when numba is installed.

:meth:`limbsim.fast.FastSharing.solve` solves one posture by the dual Newton method of
:mod:`limbsim.fast`. In numpy that method makes ~25 calls on 23-element arrays per iteration,
and each call's fixed cost (~0.5-1 µs) is most of the time. The functions here are the same
method written as loops over the muscles -- the same iteration, tolerances, Farkas certificate
and line search as :func:`limbsim.fast._dual_newton_one`, and the same post-processing
(forces, residual, objective, duals, and the linear-algebra proof that more and less load could
be held of :func:`limbsim.sharing.holds_load_either_side`) -- compiled by numba (``pip install -e
".[numba]"``) into one machine-code call each.

Without numba (or with ``LIMBSIM_NUMBA=0`` in the environment) :func:`kernels` returns None and
FastSharing uses its numpy functions; both are tested equal to the cvxpy reference (the tests
run with each). The compiled code is cached on disk by numba (``cache=True``, in
``__pycache__`` or ``NUMBA_CACHE_DIR``), so only the first process that uses it compiles: ~15-40
s, said in one line on stderr (a logging warning of ``limbsim.fast_one``) before it starts;
later processes load it in ~1 s. ``python -c "import limbsim.fast_one as f; f.kernels()"``
compiles it ahead of time (after installing, or when building an image). It is loaded on the
first single-posture solve of a :class:`limbsim.fast.FastSharing` (a FastSharing that only
solves batches never loads it);
:class:`limbsim.PostureSolver` with ``backend="fast"`` solves one posture in its constructor,
so that no solve pays for it.
"""

from __future__ import annotations

import logging
import math
import os
from typing import Any, NamedTuple

import numpy as np

__all__ = ["COMPILING_MESSAGE", "INVALID", "Kernels", "kernels", "numba_wanted"]

logger = logging.getLogger(__name__)

_NEWTON, _CERTIFIED, _NOT_CONVERGED = 0, 1, 2  # as limbsim.fast
_F01, _F02, _F03 = 0, 1, 2  # objective codes of finish_one


class Kernels(NamedTuple):
    """The compiled functions (see :func:`newton_one`, :func:`finish_one`, :func:`solve_one`
    and :func:`solve_packed`)."""

    newton_one: Any
    finish_one: Any
    solve_one: Any
    solve_packed: Any


# --------------------------------------------------------------------------- plain Python
# Written for numba (loops over small arrays, no Python objects). Without numba they are not
# used: FastSharing then runs its numpy functions (limbsim.fast._dual_newton_one and friends).


def _absmax(v: np.ndarray) -> float:
    """max |v_i|, NaN if any entry is NaN (as numpy's ``np.abs(v).max()``)."""
    m = 0.0
    for i in range(v.shape[0]):
        a = abs(v[i])
        if a != a:
            return a
        if a > m:
            m = a
    return m


def _solve_sym(h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solves the small symmetric system h x = r: the closed forms of
    :func:`limbsim.fast._solve_small` for J <= 3 (upper triangle read), Gauss otherwise."""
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
    else:  # Gaussian elimination with partial pivoting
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


def _primal(at, nu, inv, lo, hi, cube, s, x, free) -> None:
    """s = Ãᵀν, x(s) clipped to [lo, hi] and the free muscles (x strictly inside), in place."""
    j, k = at.shape
    for kk in range(k):
        acc = 0.0
        for i in range(j):
            acc += at[i, kk] * nu[i]
        s[kk] = acc
        if cube:
            xk = math.sqrt(max(acc, 0.0) * inv[kk])
        else:
            xk = acc * inv[kk]
        free[kk] = lo[kk] < xk < hi[kk]
        x[kk] = min(max(xk, lo[kk]), hi[kk])


def _residual(at, tau, x, r) -> None:
    """r = τ - Ã x, in place."""
    j, k = at.shape
    for i in range(j):
        acc = 0.0
        for kk in range(k):
            acc += at[i, kk] * x[kk]
        r[i] = tau[i] - acc


def _dual(c, cube, x, s, nu, tau) -> float:
    """g(ν) = Σ (c x^p - s x) + νᵀτ at x = x(ν)."""
    acc = 0.0
    for kk in range(x.shape[0]):
        xk = x[kk]
        xp = xk * xk * xk if cube else xk * xk
        acc += c[kk] * xp - s[kk] * xk
    for i in range(nu.shape[0]):
        acc += nu[i] * tau[i]
    return acc


def _dot(a, b) -> float:
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


def newton_one(arms, fmax, tau, lo, hi, c, cube, max_iterations, max_trials, equilibrium_rtol,
               certificate_rtol, stagnation, regularisation, noise_rtol, curvature_eta):
    """:func:`limbsim.fast._dual_newton_one` as loops: maximises the dual of
    ``min Σ c x^p  s.t.  Ã x = τ, lo <= x <= hi`` for one posture (p = 3 if ``cube`` else 2),
    ``Ã = arms * fmax``.

    Args:
        arms: (J, K) moment arms, m; fmax: (K,) N; tau: (J,) N·m; lo, hi, c: (K,); the rest
            are limbsim.fast's constants.

    Returns:
        x (K,), ν (J,), iterations, outcome (0 converged, 1 certified infeasible, 2 not
        converged).
    """
    j, k = arms.shape
    at = np.empty((j, k))
    for a in range(j):
        for kk in range(k):
            at[a, kk] = arms[a, kk] * fmax[kk]
    tiny = 2.2250738585072014e-308
    slope0 = np.empty(k)
    inv = np.empty(k)
    for kk in range(k):
        slope0[kk] = 1.0 / (2.0 * c[kk])
        inv[kk] = 1.0 / (3.0 * c[kk]) if cube else slope0[kk]
    h_reg = np.empty((j, j))
    for a in range(j):
        for b in range(j):
            acc = 0.0
            for kk in range(k):
                acc += at[a, kk] * slope0[kk] * at[b, kk]
            h_reg[a, b] = acc
    trace = 0.0
    for a in range(j):
        trace += h_reg[a, a]
    trace = max(trace, tiny)
    for a in range(j):
        h_reg[a, a] += 1e-12 * trace
    nu = _solve_sym(h_reg, tau)
    capacity = 0.0
    for a in range(j):
        acc = 0.0
        for kk in range(k):
            acc += abs(at[a, kk]) * max(abs(lo[kk]), abs(hi[kk]))
        capacity = max(capacity, acc)
    capacity = max(capacity, tiny)
    tol = equilibrium_rtol * capacity
    margin = certificate_rtol * (capacity + _absmax(tau))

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
    _primal(at, nu, inv, lo, hi, cube, s, x, free)
    _residual(at, tau, x, r)
    have_g = False
    g = 0.0
    outcome = _NOT_CONVERGED
    iterations = 0
    previous = math.inf
    for sweep in range(max_iterations + 1):
        size = _absmax(r)
        if size <= tol:
            outcome = _NEWTON
            break
        if sweep == max_iterations:
            break
        iterations += 1
        for kk in range(k):  # dx/ds of the free muscles
            if not free[kk]:
                weight[kk] = 0.0
            elif cube:
                weight[kk] = 1.0 / (6.0 * c[kk] * x[kk])
            else:
                weight[kk] = slope0[kk]
        for a in range(j):
            for b in range(j):
                acc = 0.0
                for kk in range(k):
                    acc += at[a, kk] * weight[kk] * at[b, kk]
                h[a, b] = acc + regularisation * h_reg[a, b]
        step = _solve_sym(h, r)
        if size > stagnation * previous:
            certified = False
            for which in range(3):
                y = step if which == 0 else (r if which == 1 else nu)
                big = max(_absmax(y), 1e-300)
                for a in range(j):
                    unit[a] = y[a] / big
                support = 0.0
                for kk in range(k):
                    acc = 0.0
                    for a in range(j):
                        acc += unit[a] * at[a, kk]
                    support += max(acc * lo[kk], acc * hi[kk])
                if support - _dot(unit, tau) < -margin:
                    certified = True
            if certified:
                outcome = _CERTIFIED
                break
        previous = size
        g0 = g if have_g else _dual(c, cube, x, s, nu, tau)
        d0 = _dot(r, step)
        noise = noise_rtol * (abs(g0) + 1.0)
        low, high, d_low, d_high = 0.0, math.inf, d0, -math.inf
        best_t, best_g = 0.0, g0
        t = 1.0
        accepted = False
        for _ in range(max_trials):
            for a in range(j):
                cand[a] = nu[a] + t * step[a]
            _primal(at, cand, inv, lo, hi, cube, s2, x2, free2)
            _residual(at, tau, x2, r2)
            d = _dot(r2, step)
            g2 = _dual(c, cube, x2, s2, cand, tau)
            if g2 > best_g:
                best_t, best_g = t, g2
            if abs(d) <= curvature_eta * d0 and g2 >= g0 - noise:
                nu = cand.copy()
                s, s2 = s2, s
                x, x2 = x2, x
                free, free2 = free2, free
                r, r2 = r2, r
                g, have_g = g2, True
                accepted = True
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
            if low + 0.05 * width < secant < high - 0.05 * width:
                t = secant
            else:
                t = low + 0.5 * width
        if not accepted:  # the best trial, or the full step if φ is flat to round-off
            t = best_t if best_t > 0.0 else 1.0
            nu2 = np.empty(j)
            for a in range(j):
                nu2[a] = nu[a] + t * step[a]
            nu = nu2
            _primal(at, nu, inv, lo, hi, cube, s, x, free)
            _residual(at, tau, x, r)
            have_g = False
    return x, nu, iterations, outcome


def _holds_extra(arms, tau, direction, forces, residual, lower, upper, extra) -> bool:
    """:func:`limbsim.sharing.holds_more_load` for one posture: whether the forces can be
    corrected within their bounds to hold ``extra`` more load (less, if negative) exactly."""
    j, k = arms.shape
    weight = np.empty(k)
    for kk in range(k):
        room = max(min(forces[kk] - lower[kk], upper[kk] - forces[kk]), 0.0)
        weight[kk] = room * room
    target = np.empty(j)
    need = np.empty(j)
    for a in range(j):
        target[a] = tau[a] + extra * direction[a]
        need[a] = target[a] - (residual[a] + tau[a])
    normal = np.empty((j, j))
    trace = 0.0
    for a in range(j):
        for b in range(j):
            acc = 0.0
            for kk in range(k):
                acc += arms[a, kk] * weight[kk] * arms[b, kk]
            normal[a, b] = acc
        trace += normal[a, a]
    ridge = 1e-15 * trace + 1e-300
    for a in range(j):
        normal[a, a] += ridge
    multiplier = _solve_sym(normal, need)
    holds = True
    moved = np.empty(k)
    for kk in range(k):
        acc = 0.0
        for a in range(j):
            acc += arms[a, kk] * multiplier[a]
        moved[kk] = forces[kk] + weight[kk] * acc
        if not (lower[kk] <= moved[kk] <= upper[kk]):
            holds = False
    capacity = 0.0
    miss = 0.0
    for a in range(j):
        cap = 0.0
        acc = 0.0
        for kk in range(k):
            cap += abs(arms[a, kk]) * max(abs(lower[kk]), abs(upper[kk]))
            acc += arms[a, kk] * moved[kk]
        capacity = max(capacity, cap)
        gap = abs(acc - target[a])
        if not gap <= miss:  # NaN counts as a miss
            miss = gap
    if not miss <= 1e-12 * max(capacity, 1.0):
        holds = False
    return holds


def finish_one(arms, tau, fmax, pcsa, x, nu, lower, upper, scale, objective, direction, extra):
    """The SI results of a converged posture, as :meth:`limbsim.fast.FastSharing.solve` computes
    them in numpy, and whether the forces provably hold ``extra`` N more load and ``extra`` N
    less (the load is inside the holdable interval by that much).

    Args:
        arms: (J, K) moment arms, m; tau: (J,) N·m; fmax, pcsa: (K,); x, nu: Newton's answer;
        lower, upper: (K,) force bounds, N; scale: the objective's SI scale; objective: 0 F01,
        1 F02, 2 F03; direction: (J,) torque per N of load (any values when ``extra <= 0``);
        extra: N of load headroom to prove (<= 0: no proof asked).

    Returns:
        forces (K,) N, residual (J,) N·m, dual (J,), lower_dual (K,), upper_dual (K,), SI
        objective value, and True when :func:`limbsim.sharing.holds_load_either_side` would
        prove it.
    """
    j, k = arms.shape
    forces = np.empty(k)
    for kk in range(k):
        # a muscle on a bound is given the bound itself: Fmax (lower / Fmax) may differ from
        # lower by a unit of round-off, and the force would then sit outside its own bound
        if x[kk] <= lower[kk] / fmax[kk]:
            forces[kk] = lower[kk]
        elif x[kk] >= upper[kk] / fmax[kk]:
            forces[kk] = upper[kk]
        else:
            forces[kk] = fmax[kk] * x[kk]
    residual = np.empty(j)
    dual = np.empty(j)
    for a in range(j):
        acc = 0.0
        for kk in range(k):
            acc += arms[a, kk] * forces[kk]
        residual[a] = acc - tau[a]
        dual[a] = nu[a] * scale
    value = 0.0
    lower_dual = np.empty(k)
    upper_dual = np.empty(k)
    for kk in range(k):
        f = forces[kk]
        if objective == _F01:
            value += f * f
            gradient = 2.0 * f
        elif objective == _F02:
            stress = abs(f / pcsa[kk])
            value += stress * stress * stress
            gradient = 3.0 * f * abs(f) / pcsa[kk] ** 3
        else:
            value += (f / fmax[kk]) ** 2
            gradient = 2.0 * f / fmax[kk] ** 2
        acc = 0.0
        for a in range(j):
            acc += dual[a] * arms[a, kk]
        reduced = gradient - acc
        lower_dual[kk] = max(reduced, 0.0) if x[kk] <= lower[kk] / fmax[kk] else 0.0
        upper_dual[kk] = max(-reduced, 0.0) if x[kk] >= upper[kk] / fmax[kk] else 0.0
    # limbsim.sharing.holds_load_either_side for one posture
    holds = extra > 0.0 and (_holds_extra(arms, tau, direction, forces, residual, lower, upper,
                                          extra)
                             and _holds_extra(arms, tau, direction, forces, residual, lower,
                                              upper, -extra))
    return forces, residual, dual, lower_dual, upper_dual, value, holds


def _finite(v: np.ndarray) -> bool:
    for i in range(v.size):
        if not math.isfinite(v.flat[i]):
            return False
    return True


INVALID = 3
"""solve_one's outcome for an input with a non-finite entry."""


def solve_one(arms, fmax, pcsa, tau, lo, hi, lower, upper, c, cube, objective, scale, direction,
              extra, active, passive, max_iterations, max_trials, equilibrium_rtol,
              certificate_rtol, stagnation, regularisation, noise_rtol, curvature_eta):
    """:func:`newton_one` and, when it converged, :func:`finish_one` and the activations
    ``(F - F_PE) / F_CE`` (Eq. 13; NaN where ``F_CE = 0``) of ``active``, ``passive`` (K,) N,
    in one call.

    Returns:
        iterations, outcome (3 and nothing solved when ``arms``, ``tau`` or, with
        ``extra > 0``, ``direction`` has a non-finite entry: the caller then validates and
        says which), the SI objective value, ``holds`` and one array
        ``[forces (K) | lower_dual (K) | upper_dual (K) | activations (K) | residual (J) |
        dual (J)]`` (filled when outcome is 0; one array, so that one array crosses back to
        Python).
    """
    j, k = arms.shape
    out = np.empty(4 * k + 2 * j)
    if not (_finite(arms) and _finite(tau) and (extra <= 0.0 or _finite(direction))):
        return 0, INVALID, 0.0, False, out
    x, nu, iterations, outcome = newton_one(
        arms, fmax, tau, lo, hi, c, cube, max_iterations, max_trials, equilibrium_rtol,
        certificate_rtol, stagnation, regularisation, noise_rtol, curvature_eta)
    if outcome != _NEWTON:
        return iterations, outcome, 0.0, False, out
    forces, residual, dual, lower_dual, upper_dual, value, holds = finish_one(
        arms, tau, fmax, pcsa, x, nu, lower, upper, scale, objective, direction, extra)
    for kk in range(k):
        out[kk] = forces[kk]
        out[k + kk] = lower_dual[kk]
        out[2 * k + kk] = upper_dual[kk]
        out[3 * k + kk] = ((forces[kk] - passive[kk]) / active[kk] if active[kk] > 0.0
                           else math.nan)
    for a in range(j):
        out[4 * k + a] = residual[a]
        out[4 * k + j + a] = dual[a]
    return iterations, outcome, value, holds, out


def solve_packed(arms, tau, direction, active, passive, muscles, params, extra):
    """:func:`solve_one` with the per-solver constants packed, so that a call converts eight
    arguments instead of twenty-four: ``muscles`` (7, K) = fmax, pcsa, c, lo, hi, lower,
    upper; ``params`` = cube, objective, scale, then the eight constants of
    :func:`newton_one` (as floats)."""
    return solve_one(arms, muscles[0], muscles[1], tau, muscles[3], muscles[4], muscles[5],
                     muscles[6], muscles[2], params[0] != 0.0, int(params[1]), params[2],
                     direction, extra, active, passive, int(params[3]), int(params[4]),
                     params[5], params[6], params[7], params[8], params[9], params[10])


# --------------------------------------------------------------------------- compiled

_COMPILED: list[Kernels | None] = []


def numba_wanted() -> bool:
    """False when ``LIMBSIM_NUMBA`` is ``0``/``false``/``no``/``off`` (use the numpy path)."""
    return os.environ.get("LIMBSIM_NUMBA", "1").strip().lower() not in ("0", "false", "no", "off")


def kernels() -> Kernels | None:
    """The compiled functions, or None without numba (or with ``LIMBSIM_NUMBA=0``).

    Compiled (or loaded from numba's disk cache) on the first call, for float64 arrays, and
    kept for the process.
    """
    if not numba_wanted():
        return None
    if not _COMPILED:
        _COMPILED.append(_compile())
    return _COMPILED[0]


def _compile() -> Kernels | None:
    try:
        import numba  # noqa: PLC0415  (optional: the `numba` extra)
    except ImportError:
        return None
    try:
        return _jit(numba)
    except Exception as e:  # noqa: BLE001  (a numba that cannot compile here: numpy instead)
        logger.warning("numba %s could not compile limbsim.fast_one (%s: %s); the fast "
                       "backend's single posture runs in numpy", numba.__version__,
                       type(e).__name__, e)
        return None


COMPILING_MESSAGE = ("limbsim: compiling the fast backend's numba kernels into numba's cache "
                     "({cache}); this first time takes ~15-40 s, later processes load them in "
                     "~1 s (LIMBSIM_NUMBA=0 runs numpy instead)")
"""The one line logged (a warning, so on stderr by default) before a compile that numba's cache
cannot spare; ``{cache}`` is the cache folder."""


def _jit(numba: Any) -> Kernels:
    jit = numba.njit(cache=True, nogil=True)
    global _absmax, _solve_sym, _primal, _residual, _dual, _dot, _finite, _holds_extra
    global newton_one, finish_one, solve_one
    # the helpers are compiled first and rebound, so the kernels call compiled code
    _absmax, _solve_sym, _primal, _residual, _dual, _dot, _finite, _holds_extra = (
        jit(f) for f in (_absmax, _solve_sym, _primal, _residual, _dual, _dot, _finite,
                         _holds_extra))
    newton_one, finish_one, solve_one = jit(newton_one), jit(finish_one), jit(solve_one)
    compiled = Kernels(newton_one, finish_one, solve_one, jit(solve_packed))
    cold = _cold_cache(compiled)  # (the dispatchers compile on their first call, in _warm)
    if cold is not None:
        logger.warning(COMPILING_MESSAGE.format(cache=cold))
    _warm(compiled)
    return compiled


def _cold_cache(compiled: Kernels) -> str | None:
    """The cache folder when some kernel has no valid entry in numba's on-disk cache (so that
    calling it compiles), else None.

    Asks numba's own cache index (``FunctionCache``'s index file, which numba reads the same way
    before it compiles: empty when missing, of another numba, or stamped with another version
    of this source file). If numba's cache objects do not look like that (another numba), the
    cache is taken as cold: the line then says what may happen, not what does.
    """
    for dispatcher in compiled:
        try:
            cache = dispatcher._cache
            folder = cache.cache_path
            entries = cache._cache_file._load_index()
        except Exception:  # noqa: BLE001  (another numba's internals: say it may compile)
            return "numba's cache folder"
        if not entries:
            return str(folder)
    return None


def _warm(k: Kernels) -> None:
    """Compiles (or loads) both kernels for the argument types the solvers pass."""
    at = np.array([[1.0, -1.0, 0.5], [0.2, 0.3, -0.4]])
    tau = np.array([0.3, 0.1])
    lo, hi, c = np.zeros(3), np.ones(3), np.ones(3)
    for cube in (False, True):
        x, nu, _, _ = k.newton_one(at, c, tau, lo, hi, c, cube, 50, 40, 1e-12, 1e-9, 0.5,
                                   1e-13, 1e-12, 0.5)
        k.finish_one(at, tau, c, c, x, nu, lo, hi, 1.0, 1, tau, 1e-6)
        k.solve_one(at, c, c, tau, lo, hi, lo, hi, c, cube, 1, 1.0, tau, 1e-6, c, lo, 50, 40,
                    1e-12, 1e-9, 0.5, 1e-13, 1e-12, 0.5)
        k.solve_packed(at, tau, tau, c, lo, np.stack([c, c, c, lo, hi, lo, hi]),
                       np.array([float(cube), 1.0, 1.0, 50, 40, 1e-12, 1e-9, 0.5, 1e-13, 1e-12,
                                 0.5]), 1e-6)

