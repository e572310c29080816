"""The dual Newton method's numpy kernels, vectorised over postures (:func:`_dual_newton`) and
for one posture (:func:`_dual_newton_one`, the reference of the compiled twin in
:mod:`limbsim.fast_one`), sharing the line search (:func:`_line_search`), with the method's
constants; :class:`limbsim.sharing.dual_newton.FastSharing` runs them (the method is described
there)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["EQUILIBRIUM_RTOL", "NEWTON_MAX_ITERATIONS", "LINE_SEARCH_MAX_TRIALS"]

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
