"""MuJoCo's muscle curves with velocity, over the frames of a motion: FL x FV and the passive force.

:mod:`limbsim.muscles.mujoco_muscle` evaluates MuJoCo's muscle gain at zero velocity (a posture at
rest). Over a motion the muscle-tendon unit (MTU: MuJoCo's actuator length, a rigid tendon)
shortens or lengthens, and MuJoCo's gain has a force-velocity factor. For an actuator of peak
force ``F0`` (``gainprm[2]``, or ``scale / acc0`` when negative), ``prm = (range[2], force,
scale, lmin, lmax, vmax, fpmax, fvmax)``, with ``L0 = (lengthrange[1] - lengthrange[0]) /
(range[1] - range[0])``, normalized length ``l = range[0] + (L - lengthrange[0]) / L0`` and
normalized velocity ``v = V / (L0 vmax)`` (``V`` = ``actuator_velocity``, positive lengthening):

* ``FL(l)``: MuJoCo's ``mju_muscleGainLength``, quadratic pieces between ``lmin``, ``(lmin+1)/2``,
  1, ``(1+lmax)/2`` and ``lmax`` (0 outside);
* ``FV(v)``: 0 for ``v <= -1``, ``(v+1)^2`` up to 0 (shortening), ``fvmax - (y - v)^2 / y`` up
  to ``y = fvmax - 1``, ``fvmax`` beyond (lengthening);
* ``F_PE(l)`` (``mju_muscleBias``): 0 for ``l <= 1``, ``F0 fpmax x^2 / 2`` up to
  ``b = (1+lmax)/2`` with ``x = (l-1)/(b-1)``, then ``F0 fpmax (1/2 + (l-b)/(b-1))``.

The force at activation ``a`` is ``F = a F0 FL FV + F_PE`` (tension positive; MuJoCo's
``actuator_force`` is ``-F``). This module writes those formulas in numpy over ``(N, K)`` arrays
(one call for a whole motion instead of one MuJoCo call per frame and muscle); the tests hold it
equal to ``mujoco.mju_muscleGain`` / ``mju_muscleBias`` to round-off.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

__all__ = ["MujocoMuscleParameters", "active_force_N", "force_velocity", "passive_force_N"]

_MINVAL = mujoco.mjMINVAL


class MujocoMuscleParameters:
    """The muscle parameters of some actuators of a model, as arrays ``(K,)``.

    Raises:
        ValueError: an actuator whose gain is not MuJoCo's muscle gain, or whose bias is neither
            MuJoCo's muscle bias nor none (an affine bias is not a muscle's passive curve).
    """

    def __init__(self, model: mujoco.MjModel, actuator_ids: Sequence[int]) -> None:
        ids = np.asarray(actuator_ids, dtype=int)
        for a in ids:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, int(a)) or f"actuator {a}"
            if int(model.actuator_gaintype[a]) != int(mujoco.mjtGain.mjGAIN_MUSCLE):
                raise ValueError(f"Actuator {name!r} has gain type "
                                 f"{mujoco.mjtGain(model.actuator_gaintype[a]).name}, not "
                                 f"mjGAIN_MUSCLE; only MuJoCo muscles share the force.")
            if int(model.actuator_biastype[a]) not in (int(mujoco.mjtBias.mjBIAS_MUSCLE),
                                                       int(mujoco.mjtBias.mjBIAS_NONE)):
                raise ValueError(f"Actuator {name!r} has bias type "
                                 f"{mujoco.mjtBias(model.actuator_biastype[a]).name}; a muscle over "
                                 f"a motion needs MuJoCo's muscle bias (or none).")
        gain = np.array(model.actuator_gainprm[ids, :9], dtype=float)
        bias = np.array(model.actuator_biasprm[ids, :9], dtype=float)
        lengthrange = np.array(model.actuator_lengthrange[ids], dtype=float)
        acc0 = np.array(model.actuator_acc0[ids], dtype=float)
        self.fmax_N = np.where(gain[:, 2] > 0, gain[:, 2], gain[:, 3] / np.maximum(_MINVAL, acc0))
        self.bias_fmax_N = np.where(bias[:, 2] > 0, bias[:, 2],
                                    bias[:, 3] / np.maximum(_MINVAL, acc0))
        self.has_passive = np.array(model.actuator_biastype[ids] == int(mujoco.mjtBias.mjBIAS_MUSCLE))
        self.range = gain[:, 0:2]
        self.bias_range = bias[:, 0:2]
        self.lmin, self.lmax, self.vmax = gain[:, 4], gain[:, 5], gain[:, 6]
        self.fvmax = gain[:, 8]
        self.bias_lmax, self.fpmax = bias[:, 5], bias[:, 7]
        self.lengthrange = lengthrange
        self.optimal_length_m = ((lengthrange[:, 1] - lengthrange[:, 0])
                                 / np.maximum(_MINVAL, self.range[:, 1] - self.range[:, 0]))
        self.bias_optimal_length_m = ((lengthrange[:, 1] - lengthrange[:, 0])
                                      / np.maximum(_MINVAL, self.bias_range[:, 1]
                                                   - self.bias_range[:, 0]))

    def normalized_length(self, length_m: np.ndarray) -> np.ndarray:
        """``(..., K)`` ``l = range[0] + (L - lengthrange[0]) / L0``."""
        return self.range[:, 0] + (length_m - self.lengthrange[:, 0]) / np.maximum(
            _MINVAL, self.optimal_length_m)

    def normalized_velocity(self, velocity_m_s: np.ndarray) -> np.ndarray:
        """``(..., K)`` ``v = V / (L0 vmax)``: -1 is the fastest shortening."""
        return velocity_m_s / np.maximum(_MINVAL, self.optimal_length_m * self.vmax)


def _force_length(l: np.ndarray, lmin: np.ndarray, lmax: np.ndarray) -> np.ndarray:
    a = 0.5 * (lmin + 1.0)
    b = 0.5 * (1.0 + lmax)
    x1 = (l - lmin) / np.maximum(_MINVAL, a - lmin)
    x2 = (1.0 - l) / np.maximum(_MINVAL, 1.0 - a)
    x3 = (l - 1.0) / np.maximum(_MINVAL, b - 1.0)
    x4 = (lmax - l) / np.maximum(_MINVAL, lmax - b)
    out = np.where(l <= a, 0.5 * x1 * x1,
                   np.where(l <= 1.0, 1.0 - 0.5 * x2 * x2,
                            np.where(l <= b, 1.0 - 0.5 * x3 * x3, 0.5 * x4 * x4)))
    return np.where((l < lmin) | (l > lmax), 0.0, out)


def force_velocity(muscles: MujocoMuscleParameters, velocity_m_s: np.ndarray) -> np.ndarray:
    """``(..., K)`` MuJoCo's ``FV``: 1 at rest, below 1 shortening, up to ``fvmax`` lengthening."""
    v = muscles.normalized_velocity(np.asarray(velocity_m_s, dtype=float))
    y = muscles.fvmax - 1.0
    return np.where(v <= -1.0, 0.0,
                    np.where(v <= 0.0, (v + 1.0) ** 2,
                             np.where(v <= y, muscles.fvmax - (y - v) ** 2 / np.maximum(_MINVAL, y),
                                      muscles.fvmax)))


def active_force_N(muscles: MujocoMuscleParameters, length_m: np.ndarray,
                   velocity_m_s: np.ndarray | None = None) -> np.ndarray:
    """``(..., K)`` ``F0 FL(l) FV(v)``: the force per unit activation (``-mju_muscleGain``).

    ``velocity_m_s=None`` is zero velocity (``FV = 1``).
    """
    l = muscles.normalized_length(np.asarray(length_m, dtype=float))
    force = muscles.fmax_N * _force_length(l, muscles.lmin, muscles.lmax)
    if velocity_m_s is not None:
        force = force * force_velocity(muscles, velocity_m_s)
    return force


def passive_force_N(muscles: MujocoMuscleParameters, length_m: np.ndarray) -> np.ndarray:
    """``(..., K)`` ``F_PE(l)`` (``-mju_muscleBias``), 0 for an actuator without bias."""
    length = np.asarray(length_m, dtype=float)
    l = muscles.bias_range[:, 0] + (length - muscles.lengthrange[:, 0]) / np.maximum(
        _MINVAL, muscles.bias_optimal_length_m)
    b = 0.5 * (1.0 + muscles.bias_lmax)
    x = (l - 1.0) / np.maximum(_MINVAL, b - 1.0)
    xb = (l - b) / np.maximum(_MINVAL, b - 1.0)
    scale = muscles.bias_fmax_N * muscles.fpmax
    out = np.where(l <= 1.0, 0.0, np.where(l <= b, scale * 0.5 * x * x, scale * (0.5 + xb)))
    return np.where(muscles.has_passive, out, 0.0)
