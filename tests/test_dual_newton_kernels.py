"""The dual Newton method is one source: the one-posture path, the batch path and the motion path
run the same functions of limbsim.sharing.dual_newton_kernels, and give the same forces."""

from __future__ import annotations

import types

import numpy as np
import pytest

import limbsim
import limbsim.solve.fast_one as fast_one
import limbsim.sharing.dual_newton_kernels as dnk
from limbsim.statics.batched import FastSharing, FastStatics, PointLoadArray
from limbsim.motion import frame_sharing
from limbsim.sharing import ForceSharingProblem

try:
    import numba  # noqa: F401
    HAVE_NUMBA = True
except ImportError:
    HAVE_NUMBA = False

PRIMITIVES_RTOL = 1e-13  # the same sums in another order: round-off of ~10-term sums
SAME_FORCES_N = 1e-9  # one posture and the batch: the same stop, the same steps (round-off)
MOTION_FORCES_N = 1e-7
# The motion path stops at 1e-11 (1 + capacity) (~4e-9 N·m on the paper arm), force sharing at
# 1e-12 capacity (~3e-10 N·m): where F02's x = sqrt(s) slows Newton near a muscle switching on, a
# posture may stop a step earlier in the motion; observed 1.5e-8 N at most, on forces of 1-1000 N.


@pytest.fixture(scope="module")
def model():
    return limbsim.load_model()


def _postures(model, n=40, seed=3):
    rng = np.random.default_rng(seed)
    q = rng.uniform(np.radians([-10, 10, -40]), np.radians([60, 140, 40]), size=(n, 3))
    st = FastStatics(model).compute(q, [PointLoadArray.downward(rng.uniform(0.0, 60.0, n))])
    return st.moment_arms_m[:, 1:], st.required_torque_Nm[:, 1:]


def _sharing(model, objective):
    mus = model.muscle_parameters
    return FastSharing(ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=("elbow", "wrist"), fmax_N=mus.fmax_N,
        pcsa_m2=mus.pcsa_m2, objective=objective))


def test_every_caller_runs_the_one_newton():
    """The compiled one-posture kernel, the batch and the motion's frames call the kernels'
    newton: there is no second Newton step or line search to drift apart."""
    for module, name in ((frame_sharing, "_one_frame"), (dnk, "_dual_newton"),
                         (dnk, "_dual_newton_one")):
        assert not hasattr(module, name), f"{module.__name__}.{name}"
    loops = dnk.loop_kernels()
    assert loops.newton.__code__ is dnk.newton.__code__
    assert loops.newton_many.__code__ is dnk.newton_many.__code__
    if not isinstance(fast_one.newton_one, types.FunctionType):  # compiled in this process
        assert fast_one.newton_one.py_func.__code__ is dnk.newton.__code__
    else:
        assert fast_one.newton_one.__code__ is dnk.newton.__code__
    if HAVE_NUMBA and fast_one.numba_wanted():
        k = fast_one.kernels()
        assert k.newton.py_func.__code__ is dnk.newton.__code__
        assert k.newton_many.py_func.__code__ is dnk.newton_many.__code__
        assert fast_one.newton_one is k.newton  # solve_one's Newton
        assert frame_sharing._method() is k


@pytest.mark.parametrize("objective", ["F01", "F02", "F03"])
def test_one_posture_batch_and_motion_give_the_same_forces(model, objective):
    A, tau = _postures(model)
    fs = _sharing(model, objective)
    batch = fs.solve_batch(A, tau)
    assert batch.success.all()
    lo, hi = fs._paper_x
    n = len(A)
    at = A * fs._fmax
    # the motion's frames: the same problem in F / Fmax, cold and warm-started
    for warm in (False, True):
        y, _, _, outcome = frame_sharing.solve_frames(
            at, tau, np.broadcast_to(lo, (n, len(lo))), np.broadcast_to(hi, (n, len(hi))),
            fs._c, fs._p, warm)
        assert (outcome == frame_sharing.CONVERGED).all()
        np.testing.assert_allclose(fs._fmax * y, batch.forces_N, rtol=0, atol=MOTION_FORCES_N)
    for i in range(n):
        one = fs.solve(A[i], tau[i])
        np.testing.assert_allclose(one.forces_N, batch.forces_N[i], rtol=0, atol=SAME_FORCES_N)
    fs._loaded_kernels = None  # the numpy binding of the same source
    for i in range(0, n, 5):
        one = fs.solve(A[i], tau[i])
        np.testing.assert_allclose(one.forces_N, batch.forces_N[i], rtol=0, atol=SAME_FORCES_N)


def _problem(rng, p, k=7, j=2):
    """A random motion-like problem: muscles on [0.01, 1], a signed reserve on each joint."""
    at = np.concatenate([rng.normal(size=(j, k)) * 20.0, np.eye(j) * 3.0], axis=1)
    lo = np.r_[np.full(k, 0.01), np.full(j, -np.inf)]
    hi = np.r_[np.ones(k), np.full(j, np.inf)]
    c = np.r_[rng.uniform(0.5, 2.0, k), np.ones(j)]
    return at, rng.normal(size=j) * 4.0, lo, hi, c


@pytest.mark.parametrize("p", [2.0, 3.0, 1.5])
def test_the_numpy_primitives_equal_the_loop_primitives(p):
    """Only the primitives have two forms: each numpy one equals its loop twin."""
    rng = np.random.default_rng(11)
    at, tau, lo, hi, c = _problem(rng, p)
    j, k = at.shape
    nu = rng.normal(size=j)
    pair = {name: (getattr(dnk, name + "_np"), getattr(dnk, name + "_loops"))
            for name in dnk._PRIMITIVES}

    def both(name, *args, outs=()):
        got = []
        for f in pair[name]:
            buffers = [np.empty_like(o) for o in outs]
            value = f(*args, *buffers)
            got.append((value, buffers))
        return got

    (_, (s1, y1, f1)), (_, (s2, y2, f2)) = both(
        "_primal", at, nu, 1.0 / (p * c), lo, hi, p,
        outs=(np.empty(k), np.empty(k), np.empty(k, dtype=bool)))
    np.testing.assert_allclose(s1, s2, rtol=PRIMITIVES_RTOL)
    np.testing.assert_allclose(y1, y2, rtol=PRIMITIVES_RTOL)
    assert np.array_equal(f1, f2) and f1.any() and not f1.all()
    y = y1
    (_, (r1,)), (_, (r2,)) = both("_residual", at, tau, y, outs=(np.empty(j),))
    np.testing.assert_allclose(r1, r2, rtol=PRIMITIVES_RTOL)
    (g1, _), (g2, _) = both("_dual", c, p, y, s1, nu, tau)
    assert g1 == pytest.approx(g2, rel=PRIMITIVES_RTOL)
    slope0 = 0.5 / c
    (_, (w1,)), (_, (w2,)) = both("_slopes", y, f1, c, p, slope0, outs=(np.empty(k),))
    np.testing.assert_allclose(w1, w2, rtol=PRIMITIVES_RTOL)
    add = np.eye(j)
    (_, (h1,)), (_, (h2,)) = both("_gram", at, w1, add, 1e-3, outs=(np.empty((j, j)),))
    np.testing.assert_allclose(h1, h2, rtol=PRIMITIVES_RTOL)
    (c1, _), (c2, _) = both("_capacity", at, lo, hi)
    assert np.isfinite(c1) and c1 == pytest.approx(c2, rel=PRIMITIVES_RTOL)
    (u1, _), (u2, _) = both("_support", at, np.array([1.0, 0.0]), lo, hi)
    assert u1 == u2 == np.inf  # the first joint's reserve can supply any torque
    box = np.r_[np.full(k - j, 0.01), np.zeros(j)], np.r_[np.ones(k - j), np.zeros(j)]
    (u1, _), (u2, _) = both("_support", at, np.array([0.3, -0.7]), *box)
    assert u1 == pytest.approx(u2, rel=PRIMITIVES_RTOL)
    h = h1 + np.eye(j)
    np.testing.assert_allclose(dnk._solve_sym_np(h, tau), dnk._solve_sym_loops(h, tau),
                               rtol=PRIMITIVES_RTOL)


@pytest.mark.parametrize("p", [2.0, 3.0, 1.5])
def test_the_method_over_either_primitive_set_gives_the_same_frames(p):
    """newton_many over numpy and over loops (in Python, no numba needed), warm and cold."""
    rng = np.random.default_rng(5)
    frames = [_problem(rng, p) for _ in range(6)]
    at, tau, lo, hi = (np.stack([f[i] for f in frames]) for i in range(4))
    c = frames[0][4]
    params = frame_sharing._PARAMS
    for warm in (False, True):
        a = dnk.numpy_kernels().newton_many(at, tau, lo, hi, c, p, warm, params)
        b = dnk.loop_kernels().newton_many(at, tau, lo, hi, c, p, warm, params)
        assert (a[3] == dnk.NEWTON).all() and np.array_equal(a[3], b[3])
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(np.einsum("fjk,fk->fj", at, a[0]), tau, atol=1e-9)
