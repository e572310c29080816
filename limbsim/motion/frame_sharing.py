"""Force sharing frame after frame by a dual Newton method that starts from the previous frame's dual.

Each frame ``f`` of a motion asks for the same kind of problem, with matrices that change a
little from one frame to the next::

    minimise  sum_k c_k |y_k|^p   subject to   At_f y = tau_f,   lo_f <= y <= hi_f

``y`` are the unknowns in the caller's scaling (activations, ``F / F0``, reserve activations),
``At_f`` ``(J, K)`` the generalized force per unit of each (moment arm times force per unit),
``tau_f`` ``(J,)`` the torque to supply, ``c`` ``(K,)`` positive weights, ``p > 1``. Bounds may
be infinite (reserve actuators).

**Method.** The dual Newton method of :mod:`limbsim.sharing.dual_newton_kernels` (the one source
that the force sharing of one posture and of a batch runs too): the dual function ``g(nu) =
min_{lo<=y<=hi} sum c |y|^p - nu^T (At y - tau)`` is concave and smooth; its minimiser is
explicit, ``y_k(nu) = clip(sign(s_k) (|s_k| / (p c_k))^(1 / (p - 1)), lo_k, hi_k)`` with ``s =
At^T nu``, and its gradient is the equilibrium residual ``tau - At y(nu)``. Newton's method on
``g`` (the matrix ``At W At^T``, ``W`` the derivative ``dy/ds`` of the unknowns strictly inside
their bounds, a line search on ``g`` with a curvature condition) stops when the residual is below
:data:`EQUILIBRIUM_RTOL` of the torque scale. At that point the primal ``y(nu)`` is within bounds
and stationary by construction, so the only error is the residual.

**Warm start.** The dual ``nu`` holds the active set (which muscles sit at a bound), so starting
frame ``f`` from frame ``f-1``'s ``nu`` usually needs one or two Newton steps. A cold start
(``warm=False``) starts every frame from the unconstrained quadratic optimum. Both stop at the same
tolerance on the same strictly convex problem, so they give the same answer (tested).

A frame that does not converge in :data:`MAX_ITERATIONS` (an infeasible frame: the muscles cannot
supply ``tau`` and ``nu`` runs off to infinity) is reported with outcome :data:`NOT_CONVERGED`;
the caller decides (a linear programme for the torque short, or the cvxpy problem). The next frame
then starts cold.

The frames run compiled by numba where it is installed (:func:`limbsim.solve.fast_one.kernels`), else
over numpy.
"""

from __future__ import annotations

import numpy as np

import limbsim.solve.fast_one as fast_one
from limbsim.sharing import dual_newton_kernels as kernels_module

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

_REGULARISATION = 1e-12  # times the cold-start Newton matrix: keeps H invertible with no free muscle

_PARAMS = kernels_module.newton_params(
    max_iterations=MAX_ITERATIONS, equilibrium_rtol=EQUILIBRIUM_RTOL,
    certificate_rtol=float("inf"),  # no certificate: the caller's LP decides a frame Newton leaves
    regularisation=_REGULARISATION, tolerance_floor=1.0, tolerance_counts_torque=True)


def _method() -> kernels_module.NewtonKernels:
    """The compiled kernels where numba is installed and wanted, else the numpy binding."""
    compiled = fast_one.kernels()
    return kernels_module.numpy_kernels() if compiled is None else compiled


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
    arrays = [np.ascontiguousarray(v, dtype=float) for v in (at, tau, lo, hi, c)]
    with np.errstate(over="ignore", invalid="ignore"):  # a frame that diverges: NOT_CONVERGED
        y, nu, iterations, outcome = _method().newton_many(*arrays[:4], arrays[4], float(p),
                                                           bool(warm), _PARAMS)
    outcome = np.where(outcome == kernels_module.NEWTON, CONVERGED, NOT_CONVERGED)
    return y, nu, iterations, outcome
