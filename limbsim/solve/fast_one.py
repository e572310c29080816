"""One posture's force sharing compiled with numba, when numba is installed.

:meth:`limbsim.sharing.dual_newton.FastSharing.solve` solves one posture by the dual Newton
method of :mod:`limbsim.sharing.dual_newton_kernels`. In numpy that method makes ~25 calls on
23-element arrays per iteration, and each call's fixed cost (~0.5-1 µs) is most of the time.
:func:`solve_one` runs the same method -- the kernels' own :func:`newton
<limbsim.sharing.dual_newton_kernels.newton>`, compiled over its loop primitives -- and the
post-processing (forces, residual, objective, duals, and the linear-algebra proof that more and
less load could be held of :func:`limbsim.sharing.holds_load_either_side`) in one machine-code
call, compiled by numba (``pip install -e ".[numba]"``).

Without numba (or with ``LIMBSIM_NUMBA=0`` in the environment) :func:`kernels` returns None and
FastSharing runs the kernels' numpy binding; both are tested equal to the cvxpy reference (the
tests run with each). The compiled code is cached on disk by numba (``cache=True``, in
``__pycache__`` or ``NUMBA_CACHE_DIR``), so only the first process that uses it compiles: ~15-40
s, said in one line on stderr (a logging warning of ``limbsim.solve.fast_one``) before it starts;
later processes load it in ~1 s. ``python -c "import limbsim.solve.fast_one as f; f.kernels()"``
compiles it ahead of time (after installing, or when building an image). It is loaded on the
first single-posture solve or batch of a :class:`~limbsim.sharing.dual_newton.FastSharing`;
:class:`limbsim.PostureSolver` with ``backend="fast"`` solves one posture in its constructor,
so that no solve pays for it.

The three objectives cost the same here but for their Newton iterations: F01, F02 and F03 run
the same kernels, the same post-processing and the same Python around them
(:meth:`limbsim.solve.posture_solver.PostureSolver._solve_one`), and differ only in the
exponent and weights Newton is given. On ``benchmarks/run.py``'s workload (300 postures
uniform in the joint ranges, 0-100 N at the hand end; all solved in the kernel) they take 1.5,
5.6 and 1.4 iterations a posture, and :func:`solve_rows` 5.5, 8.2 and 6.0 µs (CPU time, best
of 15 rounds, 2 shared cores), within the ~75-80 µs of a whole ``solve``: F03 is not slower
than F01. The 60 % that issue #21 quoted (F03 against F01, one posture at a time) was the
order of its measurements on a shared machine (see docs/speed.md, "F03 against F01").
"""

from __future__ import annotations

import logging
import math
import os
from typing import Any, NamedTuple

import numpy as np

import limbsim.sharing.dual_newton_kernels as dnk
from limbsim.sharing.dual_newton_kernels import _solve_sym_loops

__all__ = ["COMPILING_MESSAGE", "INVALID", "Kernels", "compiled_once", "kernels", "numba_wanted"]

logger = logging.getLogger(__name__)

_NEWTON = dnk.NEWTON
_F01, _F02, _F03 = 0, 1, 2  # objective codes of finish_one


class Kernels(NamedTuple):
    """The compiled functions: the method's :func:`newton
    <limbsim.sharing.dual_newton_kernels.newton>` and :func:`newton_many
    <limbsim.sharing.dual_newton_kernels.newton_many>`, and :func:`finish_one`,
    :func:`solve_one`, :func:`solve_packed` and :func:`solve_rows`."""

    newton: Any
    newton_many: Any
    finish_one: Any
    solve_one: Any
    solve_packed: Any
    solve_rows: Any


# --------------------------------------------------------------------------- plain Python
# Written for numba (loops over small arrays, no Python objects). Without numba they are not
# used: FastSharing then runs the numpy binding of limbsim.sharing.dual_newton_kernels.

_solve_sym = _solve_sym_loops
newton_one = dnk.loop_kernels().newton  # compiled in _jit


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
    """The SI results of a converged posture, as :meth:`limbsim.statics.batched.FastSharing.solve` computes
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


def solve_one(arms, fmax, pcsa, tau, lo, hi, lower, upper, c, p, objective, scale, direction,
              extra, active, passive, params):
    """The kernels' :func:`newton <limbsim.sharing.dual_newton_kernels.newton>` on
    ``Ã = arms * fmax`` (cold start; ``p`` the exponent, ``params`` its
    :func:`~limbsim.sharing.dual_newton_kernels.newton_params`) and, when it converged,
    :func:`finish_one` and the activations ``(F - F_PE) / F_CE`` (Eq. 13; NaN where
    ``F_CE = 0``) of ``active``, ``passive`` (K,) N, in one call.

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
    at = np.empty((j, k))
    for a in range(j):
        for kk in range(k):
            at[a, kk] = arms[a, kk] * fmax[kk]
    x, nu, iterations, outcome = newton_one(at, tau, lo, hi, c, p, tau, False, params)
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
    arguments instead of seventeen: ``muscles`` (7, K) = fmax, pcsa, c, lo, hi, lower,
    upper; ``params`` = p, objective, scale, then the kernels'
    :func:`~limbsim.sharing.dual_newton_kernels.newton_params`."""
    return solve_one(arms, muscles[0], muscles[1], tau, muscles[3], muscles[4], muscles[5],
                     muscles[6], muscles[2], params[0], int(params[1]), params[2],
                     direction, extra, active, passive, params[3:])


def solve_rows(arms, rows, required, per_newton, active, passive, muscles, params, extra):
    """:func:`solve_packed` of one posture's statics as
    :meth:`limbsim.statics.batched.FastStatics.compute_one` gives them, the balanced joints
    picked here: ``arms`` (Z, K) m, ``required`` (Z,) N·m and ``per_newton`` (Z,) N·m per N of
    load of every joint; ``rows`` (J,) the balanced joints' indices. The moment arms, the
    torque ``tau = required[rows]`` and the load direction ``-per_newton[rows]`` are the ones
    the caller would take (the same numbers, so the same answer), without the three numpy
    calls. Returns solve_packed's, its array followed by ``tau``: ``[forces (K) | lower_dual
    (K) | upper_dual (K) | activations (K) | residual (J) | dual (J) | tau (J)]``."""
    j = rows.shape[0]
    k = arms.shape[1]
    picked = np.empty((j, k))
    tau = np.empty(j)
    direction = np.empty(j)
    for a in range(j):
        z = rows[a]
        for kk in range(k):
            picked[a, kk] = arms[z, kk]
        tau[a] = required[z]
        direction[a] = -per_newton[z]
    iterations, outcome, value, holds, out = solve_packed(picked, tau, direction, active, passive,
                                                          muscles, params, extra)
    n = out.shape[0]
    full = np.empty(n + j)
    for i in range(n):
        full[i] = out[i]
    for a in range(j):
        full[n + a] = tau[a]
    return iterations, outcome, value, holds, full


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
    return compiled_once(_COMPILED, _compile)


def compiled_once(slot: list, compile_: Any) -> Any:
    """``compile_()``'s result, made on the first call and kept in ``slot`` (a module's one-item
    cache) for the process; None with ``LIMBSIM_NUMBA=0`` (asked at every call, so that the
    numpy path can be chosen after a compile)."""
    if not numba_wanted():
        return None
    if not slot:
        slot.append(compile_())
    return slot[0]


def _compile() -> Kernels | None:
    try:
        import numba  # noqa: PLC0415  (optional: the `numba` extra)
    except ImportError:
        return None
    try:
        return _jit(numba)
    except Exception as e:  # noqa: BLE001  (a numba that cannot compile here: numpy instead)
        logger.warning("numba %s could not compile limbsim.solve.fast_one (%s: %s); the fast "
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
    global _solve_sym, _finite, _holds_extra, newton_one, finish_one, solve_one, solve_packed
    # the helpers are compiled first and rebound, so the kernels call compiled code
    _solve_sym, _finite, _holds_extra = (jit(f) for f in (_solve_sym, _finite, _holds_extra))
    method = dnk.compiled_kernels(numba)
    newton_one = method.newton
    finish_one, solve_one = jit(finish_one), jit(solve_one)
    solve_packed = jit(solve_packed)
    compiled = Kernels(method.newton, method.newton_many, finish_one, solve_one, solve_packed,
                       jit(solve_rows))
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
    """Compiles (or loads) the kernels for the argument types the solvers pass."""
    at = np.array([[1.0, -1.0, 0.5], [0.2, 0.3, -0.4]])
    tau = np.array([0.3, 0.1])
    lo, hi, c = np.zeros(3), np.ones(3), np.ones(3)
    params = dnk.newton_params()
    for p in (2.0, 3.0):
        x, nu, _, _ = k.newton(at, tau, lo, hi, c, p, tau, False, params)
        k.newton_many(at[None], tau[None], lo[None], hi[None], c, p, True, params)
        k.finish_one(at, tau, c, c, x, nu, lo, hi, 1.0, 1, tau, 1e-6)
        k.solve_one(at, c, c, tau, lo, hi, lo, hi, c, p, 1, 1.0, tau, 1e-6, c, lo, params)
        muscles = np.stack([c, c, c, lo, hi, lo, hi])
        packed = np.concatenate([[p, 1.0, 1.0], params])
        k.solve_packed(at, tau, tau, c, lo, muscles, packed, 1e-6)
        k.solve_rows(at, np.arange(2), tau, tau, c, lo, muscles, packed, 1e-6)
