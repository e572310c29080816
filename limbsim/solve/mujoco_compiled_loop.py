"""The fast batch loop on MuJoCo's muscles as one compiled call: MuJoCo's C functions called from numba.

:func:`limbsim.solve.mujoco_fast_rows.solve_rows` runs, for each posture, MuJoCo's stages at
rest, the compiled row (:func:`limbsim.solve.mujoco_row_kernel.row`) and the closed-loop check.
From Python that is ~15 calls a posture, each with a fixed cost of a microsecond or more; on
myoElbow, whose MuJoCo work is ~15 µs, those costs are most of the time. :func:`loop` runs the
whole batch in machine code instead: it calls MuJoCo's own C functions (``mj_fwdPosition``,
``mj_fwdVelocity``, ``mj_fwdActuation``, ``mj_invConstraint``, ``mj_jacSite`` for the statics;
``mj_fwdActuation``, ``mj_fwdAcceleration``, ``mj_fwdConstraint`` for the check, as
:func:`limbsim.solve.closed_loop.check_balance_at` calls them) through their addresses in the
MuJoCo library the Python bindings load, on the bindings' own ``mjModel`` and ``mjData``
(``_address``), and reads and writes the ``mjData`` arrays through the bindings' numpy views.

The same operations as the Python loop, in the same order; sums the Python loop leaves to BLAS
(the holding forces of the coordinates the world holds, ``T_h^T qfrc_smooth``) are plain loops
here, so the closed-loop balance may differ from the Python loop's in its last bits (the forces
and activations do not: they come from the same row kernel). Tested equal to it to round-off
(tests/test_mujoco_fast_rows.py).

:func:`compiled` returns the compiled loop, or None where it cannot run: no numba, the MuJoCo
library not found next to the bindings, or ``LIMBSIM_NUMBA=0``; the Python loop runs then.
"""

from __future__ import annotations

import ctypes
import glob
import logging
import os
from typing import Any

import numpy as np

import limbsim.solve.fast_one as fast_one
import limbsim.solve.mujoco_row_kernel as row_module
from limbsim.mujoco_import import mujoco

__all__ = ["FUNCTIONS", "compiled", "function_addresses", "loop"]

logger = logging.getLogger(__name__)

FUNCTIONS = ("mj_fwdPosition", "mj_fwdVelocity", "mj_fwdActuation", "mj_invConstraint",
             "mj_fwdAcceleration", "mj_fwdConstraint", "mj_jacSite")
"""MuJoCo's C functions :func:`loop` calls, in the order of its ``functions`` argument."""
(_FWD_POSITION, _FWD_VELOCITY, _FWD_ACTUATION, _INV_CONSTRAINT, _FWD_ACCELERATION,
 _FWD_CONSTRAINT, _JAC_SITE) = range(len(FUNCTIONS))

_row = row_module.row
_call_model_data: Any = None  # numba intrinsics, made by _compile
_call_jac_site: Any = None


def function_addresses() -> np.ndarray | None:
    """(7,) int64 addresses of :data:`FUNCTIONS` in the MuJoCo library the bindings load, or
    None when the library is not found beside them."""
    folder = os.path.dirname(mujoco.__file__)
    names = sorted(glob.glob(os.path.join(folder, f"libmujoco.so.{mujoco.__version__}"))
                   + glob.glob(os.path.join(folder, "libmujoco.so*"))
                   + glob.glob(os.path.join(folder, "libmujoco*.dylib"))
                   + glob.glob(os.path.join(folder, "mujoco.dll")))
    names = [n for n in names if "filament" not in n and "plugin" not in n]
    if not names:
        return None
    try:
        library = ctypes.CDLL(names[0])
        return np.array([ctypes.cast(getattr(library, f), ctypes.c_void_p).value
                         for f in FUNCTIONS], dtype=np.int64)
    except (OSError, AttributeError):
        return None


def loop(functions, m_address, d_address, qpos, qvel, ctrl, act, qfrc_applied, xfrc_applied,
         qacc, actuator_length, moment, rownnz, rowadr, colind, bias, passive_q, actuator_q,
         constraint_q, site_xpos, xipos, smooth, actuator_force,
         muscle_ids, params, dofs, curve_fmax, fmax, pcsa, c, p, objective, scale,
         newton_params, headroom, activation_tol, roundoff, engaged_tol, squarable,
         load_sites, load_bodies, load_forces, load_N, jacp,
         check, ctrl_index, ctrl_gets, act_index, act_muscles, ctrl_whole, act_whole,
         held_dofs, held_jacobian, free_dofs, tolerance,
         qpos_rows, lengths, active, passive, arms, terms, solved, activations, iterations,
         values, balance, qacc_rows, max_qacc, tension, states):
    """Every posture of ``qpos_rows`` (N, nq): the statics, :func:`~limbsim.solve.mujoco_row_kernel.row`
    and (with ``check``) the closed-loop check, writing row i of the outputs and its state
    (``states``: the row's state, or -1 where the check failed). See the module docstring."""
    n = qpos_rows.shape[0]
    k = muscle_ids.shape[0]
    j = dofs.shape[0]
    nv = bias.shape[0]
    load_q = np.zeros(nv)
    for i in range(n):
        qpos[:] = qpos_rows[i]
        qvel[:] = 0.0
        ctrl[:] = 0.0
        act[:] = 0.0
        qfrc_applied[:] = 0.0
        xfrc_applied[:] = 0.0
        _call_model_data(functions[_FWD_POSITION], m_address, d_address)
        _call_model_data(functions[_FWD_VELOCITY], m_address, d_address)
        _call_model_data(functions[_FWD_ACTUATION], m_address, d_address)
        qacc[:] = 0.0
        _call_model_data(functions[_INV_CONSTRAINT], m_address, d_address)
        load_q[:] = 0.0
        for s in range(load_sites.shape[0]):  # sum J_site^T f (limbsim.statics.general.site_load_force)
            _call_jac_site(functions[_JAC_SITE], m_address, d_address, jacp.ctypes.data,
                           load_sites[s])
            fx, fy, fz = load_forces[s, 0], load_forces[s, 1], load_forces[s, 2]
            for v in range(nv):
                load_q[v] += jacp[0, v] * fx + jacp[1, v] * fy + jacp[2, v] * fz
        state = _row(i, actuator_length, muscle_ids, params, moment, rownnz, rowadr, colind, dofs,
                     bias, passive_q, actuator_q, constraint_q, load_q, load_N, curve_fmax, fmax,
                     pcsa, c, p, objective, scale, newton_params, headroom, activation_tol,
                     roundoff, engaged_tol, squarable, lengths, active, passive, arms, terms,
                     solved, activations, iterations, values)
        states[i] = state
        if state != row_module.SETTLED or not check:
            continue
        # the check (limbsim.solve.closed_loop.check_balance_at, velocity stage done)
        a = activations[i]
        if ctrl_whole:
            ctrl[:k] = a
        else:
            ctrl[:] = 0.0
            for kk in range(k):
                ctrl[ctrl_index[kk]] = a[kk] if ctrl_gets[kk] else 0.0
        if act_whole:
            act[:k] = a
        else:
            act[:] = 0.0
            slot = 0
            for kk in range(k):
                if act_muscles[kk]:
                    act[act_index[slot]] = a[kk]
                    slot += 1
        for s in range(load_sites.shape[0]):
            site, body = load_sites[s], load_bodies[s]
            fx, fy, fz = load_forces[s, 0], load_forces[s, 1], load_forces[s, 2]
            rx = site_xpos[site, 0] - xipos[body, 0]
            ry = site_xpos[site, 1] - xipos[body, 1]
            rz = site_xpos[site, 2] - xipos[body, 2]
            xfrc_applied[body, 0] += fx
            xfrc_applied[body, 1] += fy
            xfrc_applied[body, 2] += fz
            xfrc_applied[body, 3] += ry * fz - rz * fy
            xfrc_applied[body, 4] += rz * fx - rx * fz
            xfrc_applied[body, 5] += rx * fy - ry * fx
        _call_model_data(functions[_FWD_ACTUATION], m_address, d_address)
        _call_model_data(functions[_FWD_ACCELERATION], m_address, d_address)
        if held_dofs.shape[0] or free_dofs.shape[0]:
            for h in range(held_dofs.shape[0]):
                acc = 0.0
                for v in range(nv):
                    acc += held_jacobian[v, h] * smooth[v]
                qfrc_applied[held_dofs[h]] = -acc
            for f in range(free_dofs.shape[0]):
                qfrc_applied[free_dofs[f]] = -smooth[free_dofs[f]]
            _call_model_data(functions[_FWD_ACCELERATION], m_address, d_address)
        _call_model_data(functions[_FWD_CONSTRAINT], m_address, d_address)
        held = True
        for a_ in range(j):
            value = smooth[dofs[a_]]
            balance[i, a_] = value
            qacc_rows[i, a_] = qacc[dofs[a_]]
            if not abs(value) <= tolerance:  # (False for NaN)
                held = False
        top = 0.0
        for v in range(nv):
            if qacc[v] != qacc[v]:  # NaN, as numpy's max
                top = np.nan
                break
            if abs(qacc[v]) > top:
                top = abs(qacc[v])
        max_qacc[i] = top
        for kk in range(k):
            tension[i, kk] = -actuator_force[muscle_ids[kk]]
        if not held:
            states[i] = -1
    return 0


_COMPILED: list[Any] = []


def compiled() -> Any:
    """``(the compiled loop, the function addresses)``, or None where it cannot run (see the
    module docstring); compiled or loaded from numba's cache once per process."""
    return fast_one.compiled_once(_COMPILED, _compile)


def _compile() -> Any:
    global _row, _call_model_data, _call_jac_site
    addresses = function_addresses()
    row = row_module.kernel()
    if addresses is None or row is None:
        return None
    try:
        import numba  # noqa: PLC0415  (optional: the `numba` extra)
        _call_model_data, _call_jac_site = _intrinsics(numba)
        _row = row
        return numba.njit(cache=True, nogil=True)(loop), addresses
    except Exception as e:  # noqa: BLE001  (a numba that cannot compile here: the Python loop)
        logger.warning("numba could not compile limbsim.solve.mujoco_compiled_loop (%s: %s); "
                       "batches on MuJoCo's muscles run the Python loop", type(e).__name__, e)
        return None


def _intrinsics(numba: Any) -> tuple[Any, Any]:
    """numba intrinsics that call a C function at an address: ``f(const mjModel*, mjData*)``
    and ``mj_jacSite(m, d, jacp, NULL, site)``."""
    from llvmlite import ir  # noqa: PLC0415  (numba's own dependency)
    from numba.core import types  # noqa: PLC0415
    from numba.extending import intrinsic  # noqa: PLC0415

    pointer = ir.IntType(8).as_pointer()

    @intrinsic
    def call_model_data(typingctx, function, m, d):
        def codegen(context, builder, signature, args):
            fn_type = ir.FunctionType(ir.VoidType(), [pointer, pointer])
            target = builder.inttoptr(args[0], fn_type.as_pointer())
            builder.call(target, [builder.inttoptr(args[1], pointer),
                                  builder.inttoptr(args[2], pointer)])
            return context.get_dummy_value()
        return types.void(types.int64, types.int64, types.int64), codegen

    @intrinsic
    def call_jac_site(typingctx, function, m, d, jacp, site):
        def codegen(context, builder, signature, args):
            double = ir.DoubleType().as_pointer()
            fn_type = ir.FunctionType(ir.VoidType(), [pointer, pointer, double, double,
                                                      ir.IntType(32)])
            target = builder.inttoptr(args[0], fn_type.as_pointer())
            builder.call(target, [builder.inttoptr(args[1], pointer),
                                  builder.inttoptr(args[2], pointer),
                                  builder.inttoptr(args[3], double),
                                  ir.Constant(double, None),
                                  builder.trunc(args[4], ir.IntType(32))])
            return context.get_dummy_value()
        return types.void(types.int64, types.int64, types.int64, types.intp, types.int64), codegen

    return call_model_data, call_jac_site
