"""MuJoCo's own muscle curves at zero velocity: forces at full activation, passive forces, activations.

For an MJCF muscle of peak force ``F0`` at actuator length ``L`` (statics: velocity 0, so the
force-velocity factor is 1), MuJoCo's actuator force is ``-(a F0 FL(L) + F_PE(L))``, negative
when pulling. This module evaluates MuJoCo's functions on each actuator's own parameters:

* ``active_force_N = F0 FL(L) = -mju_muscleGain(L, 0, lengthrange, acc0, gainprm)``
* ``passive_force_N = F_PE(L) = -mju_muscleBias(L, lengthrange, acc0, biasprm)`` (bias type
  ``muscle``; ``-(b0 + b1 L)`` for an affine bias, 0 for none)

and, for a tension ``F`` (positive = pulling), the activation ``a = (F - F_PE) / (F0 FL)``, so
that feeding ``a`` to MuJoCo gives back ``F`` (``actuator_force = -F``). The physiological
bounds on ``F`` are ``F_PE <= F <= F_PE + F0 FL`` (``a`` in [0, 1]).

MuJoCo 4.x signatures: ``mju_muscleGain(len, vel, lengthrange[2], acc0, prm[9])`` and
``mju_muscleBias(len, lengthrange[2], acc0, prm[9])``, ``prm = (range[2], force, scale, lmin,
lmax, vmax, fpmax, fvmax)``; both return the force with MuJoCo's sign (negative = pulling).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

import limbsim.muscles.mujoco_muscle_compiled as _compiled
from limbsim.arrays import frozen_float_array as _frozen

__all__ = ["GAIN_PARAMETERS", "ACTIVATION_TOL", "CURVE_CHECK_RTOL", "CHECK_LENGTHS",
           "MuscleCurves", "MuscleCurveTable", "muscle_curves",
           "activation_from_force", "defined_activations", "force_from_activation"]

GAIN_PARAMETERS = 9
"""Entries of ``gainprm``/``biasprm`` the muscle functions read."""

ACTIVATION_TOL = 1e-9
"""Relative to ``F0``: a tension this close to ``F_PE`` where ``FL = 0`` counts as activation 0."""


@dataclasses.dataclass(frozen=True, eq=False)
class MuscleCurves:
    """The muscles' forces at one posture (or N: arrays (N, K)), at zero velocity, from MuJoCo's curves.

    Attributes:
        muscle_names: (K,) the muscles, the order of every array.
        length_m: (K,) actuator lengths [m].
        fmax_N: (K,) peak isometric forces ``F0`` [N].
        active_force_N: (K,) ``F0 FL(L)`` [N], the contractile force at full activation.
        passive_force_N: (K,) ``F_PE(L)`` [N], the passive tension (>= 0 for MuJoCo's muscle bias).
    """

    muscle_names: tuple[str, ...]
    length_m: np.ndarray
    fmax_N: np.ndarray
    active_force_N: np.ndarray
    passive_force_N: np.ndarray

    def __post_init__(self) -> None:
        k = len(self.muscle_names)
        for name in ("length_m", "fmax_N", "active_force_N", "passive_force_N"):
            array = _frozen(getattr(self, name))
            if array.shape[-1:] != (k,):
                raise ValueError(f"MuscleCurves.{name} must have shape (..., {k}), one per muscle; got {array.shape}.")
            object.__setattr__(self, name, array)

    @property
    def lower_force_N(self) -> np.ndarray:
        """(K,) the physiological lower bound ``F_PE`` [N] (activation 0)."""
        return self.passive_force_N

    @property
    def upper_force_N(self) -> np.ndarray:
        """(K,) the physiological upper bound ``F_PE + F0 FL`` [N] (activation 1)."""
        return self.passive_force_N + self.active_force_N


_KNOWN_BIAS = (mujoco.mjtBias.mjBIAS_MUSCLE, mujoco.mjtBias.mjBIAS_AFFINE, mujoco.mjtBias.mjBIAS_NONE)


def _label(model: mujoco.MjModel, actuator: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator) or f"actuator {actuator}"


def muscle_curves(model: mujoco.MjModel, actuator_ids: Sequence[int], lengths_m: Any, *,
                  names: Sequence[str] | None = None) -> MuscleCurves:
    """Evaluates MuJoCo's muscle gain and bias at given actuator lengths, at zero velocity.

    A one-off :class:`MuscleCurveTable`; build one and call :meth:`MuscleCurveTable.at` to
    evaluate the same muscles at many postures.

    Args:
        model: the compiled model holding the actuators' parameters.
        actuator_ids: (K,) ids of actuators with gain type ``muscle``.
        lengths_m: (K,) actuator lengths [m] (``data.actuator_length``).
        names: (K,) labels; default the actuator names.

    Raises:
        ValueError: an actuator whose gain is not MuJoCo's muscle gain, an unsupported bias type,
            or a length array of the wrong shape.
    """
    return MuscleCurveTable(model, actuator_ids, names=names).at(lengths_m)


CURVE_CHECK_RTOL = 1e-12
"""Relative to ``F0``: how far the vectorised curves may be from ``mju_muscleGain`` /
``mju_muscleBias`` at the check lengths before :class:`MuscleCurveTable` falls back to calling
them (round-off of the same formula is ~1e-16; a MuJoCo version with other curves is far off)."""

CHECK_LENGTHS = (-0.5, 0.0, 0.3, 0.49, 0.5, 0.51, 0.75, 0.99, 1.0, 1.01, 1.1, 1.2, 1.3, 1.5, 1.7,
                 1.9, 2.0, 2.5)
"""Normalised lengths ``L`` (1 = optimal) at which the vectorised curves are compared with MuJoCo's
own functions when a table is built: every branch of the force-length and passive curves (for
MuJoCo's default ``lmin = 0.5``, ``lmax = 1.6``) and beyond both ends."""


class MuscleCurveTable:
    """MuJoCo's muscle curves of a set of actuators, vectorised over the muscles.

    Built once per model (the parameters are read and checked here), :meth:`at` evaluates
    ``F0 FL(L)`` and ``F_PE(L)`` of every muscle in a few numpy operations, by MuJoCo's own
    formulas (``mju_muscleGain`` at zero velocity, ``mju_muscleBias``, MuJoCo 4.x)::

        L0 = (lengthrange[1] - lengthrange[0]) / max(mjMINVAL, range[1] - range[0])
        L  = range[0] + (len - lengthrange[0]) / max(mjMINVAL, L0)
        FL: 0 outside [lmin, lmax]; 0.5 x² on [lmin, a], 1 - 0.5 x² on [a, 1] and [1, b],
            0.5 x² on [b, lmax] (a = (lmin + 1) / 2, b = (1 + lmax) / 2)
        F_PE / (F0 fpmax): 0 for L <= 1; 0.5 ((L - 1) / (b - 1))² up to b; 0.5 + (L - b) / (b - 1)

    :attr:`nonnegative` is True when no length can give a negative ``F0 FL`` or ``F_PE``.
    These formulas are version-sensitive, so the table compares them with MuJoCo's functions at
    :data:`CHECK_LENGTHS` for every muscle when built, and where they differ by more than
    :data:`CURVE_CHECK_RTOL` it calls MuJoCo's functions one muscle at a time instead
    (:attr:`vectorised` says which).

    Args:
        model: the compiled model holding the actuators' parameters.
        actuator_ids: (K,) ids of actuators with gain type ``muscle``.
        names: (K,) labels; default the actuator names.

    Raises:
        ValueError: an actuator whose gain is not MuJoCo's muscle gain, or an unsupported bias type.
    """

    def __init__(self, model: mujoco.MjModel, actuator_ids: Sequence[int], *,
                 names: Sequence[str] | None = None) -> None:
        ids = [int(a) for a in actuator_ids]
        index = np.array(ids, dtype=int)
        gaintypes = model.actuator_gaintype[index]
        not_muscle = np.flatnonzero(gaintypes != int(mujoco.mjtGain.mjGAIN_MUSCLE))
        if not_muscle.size:
            a = ids[int(not_muscle[0])]
            raise ValueError(f"Actuator {_label(model, a)!r} has gain type "
                             f"{mujoco.mjtGain(model.actuator_gaintype[a]).name}, not mjGAIN_MUSCLE.")
        biastypes = [mujoco.mjtBias(int(b)) for b in model.actuator_biastype[index]]
        unknown = [k for k, b in enumerate(biastypes) if b not in _KNOWN_BIAS]
        if unknown:
            a = ids[unknown[0]]
            raise ValueError(f"Actuator {_label(model, a)!r} has bias type {biastypes[unknown[0]].name}; the "
                             f"passive force of a muscle is known for muscle, affine and none bias only.")
        self.model = model
        self.actuator_ids = index
        self.muscle_names = tuple(names) if names is not None else tuple(_label(model, a) for a in ids)
        self._biastypes = biastypes
        # Rows of the model's arrays (contiguous float64, as MuJoCo's functions need); each
        # attribute access of an MjModel array builds a new view, so they are taken once.
        self._lengthranges = np.ascontiguousarray(model.actuator_lengthrange[index], dtype=float)
        self._accs = np.array(model.actuator_acc0[index], dtype=float)
        self._gainprms = np.ascontiguousarray(model.actuator_gainprm[index, :GAIN_PARAMETERS], dtype=float)
        self._biasprms = np.ascontiguousarray(model.actuator_biasprm[index, :GAIN_PARAMETERS], dtype=float)
        gain, bias = self._gainprms, self._biasprms
        # F0 by MuJoCo's own rule: a negative force means scale / acc0.
        self.fmax_N = _frozen(np.where(gain[:, 2] < 0, gain[:, 3] / np.maximum(mujoco.mjMINVAL, self._accs),
                                       gain[:, 2]))
        self._muscle_bias = np.array([b == mujoco.mjtBias.mjBIAS_MUSCLE for b in biastypes])
        self._affine_bias = np.array([b == mujoco.mjtBias.mjBIAS_AFFINE for b in biastypes])
        lr = self._lengthranges
        minval = mujoco.mjMINVAL
        # MuJoCo's constants, computed as mju_muscleGain / mju_muscleBias compute them:
        # L = range0 + (len - lengthrange0) / max(mjMINVAL, L0)
        self._length_lo = lr[:, 0].copy()
        self._length0 = np.maximum(minval, (lr[:, 1] - lr[:, 0]) / np.maximum(minval, gain[:, 1] - gain[:, 0]))
        self._range0, self._lmin, self._lmax = gain[:, 0].copy(), gain[:, 4].copy(), gain[:, 5].copy()
        bias_force = np.where(bias[:, 2] < 0, bias[:, 3] / np.maximum(minval, self._accs), bias[:, 2])
        self._bias_length0 = np.maximum(minval, (lr[:, 1] - lr[:, 0]) / np.maximum(minval, bias[:, 1] - bias[:, 0]))
        self._bias_range0, self._bias_lmax = bias[:, 0].copy(), bias[:, 5].copy()
        self._bias_scale = np.where(self._muscle_bias, bias_force * bias[:, 7], 0.0)  # force * fpmax
        # the same constants for the compiled loop (limbsim.muscles.mujoco_muscle_compiled), when numba is there
        kinds = np.where(self._muscle_bias, _compiled.BIAS_MUSCLE,
                         np.where(self._affine_bias, _compiled.BIAS_AFFINE, _compiled.BIAS_NONE))
        self._params = np.ascontiguousarray(np.stack([
            self._length_lo, self._length0, self._range0, self._lmin, self._lmax, np.asarray(self.fmax_N),
            kinds, self._bias_length0, self._bias_range0, self._bias_lmax, self._bias_scale,
            bias[:, 0], bias[:, 1]]))
        self._kernel = _compiled.kernel()
        # True when every muscle's F0 FL and F_PE are >= 0 at any length (F0 >= 0, MuJoCo's
        # muscle bias with F0 fpmax >= 0, no affine bias): the bounds need no check per posture
        self.nonnegative = bool(np.all(np.asarray(self.fmax_N) >= 0) and not self._affine_bias.any()
                                and np.all(self._bias_scale >= 0))
        self.vectorised = True
        self.vectorised = self._agrees_with_mujoco()

    def at(self, lengths_m: Any) -> MuscleCurves:
        """The curves at actuator lengths (K,) [m] (``data.actuator_length`` of the actuators).

        Raises:
            ValueError: a length array of the wrong shape.
        """
        lengths = np.array(lengths_m, dtype=float)
        k = len(self.actuator_ids)
        if lengths.shape != (k,):
            raise ValueError(f"lengths_m must have shape ({k},), one per actuator; got {lengths.shape}.")
        return self._at_owned(lengths)

    def _at_owned(self, lengths: np.ndarray) -> MuscleCurves:
        """:meth:`at` of (K,) float64 lengths [m] the caller made for this call alone (as the
        statics do from ``data.actuator_length``): no copy, no shape check; the array becomes
        the curves' read-only ``length_m``."""
        if self._kernel is not None and self.vectorised:  # the compiled loop: the statics' path
            active, passive = np.empty_like(lengths), np.empty_like(lengths)
            self._kernel(lengths, self._params, active, passive)
        elif self.vectorised:
            active, passive = self._vectorised_numpy(lengths)
        else:
            active, passive = self._one_by_one(lengths)
        return self._made(lengths, active, passive)

    @property
    def compiled(self) -> bool:
        """True when :meth:`curves_into` runs the compiled loop (numba installed, its curves
        checked equal to MuJoCo's when the table was built)."""
        return self._kernel is not None and self.vectorised

    def curves_into(self, lengths: np.ndarray, active: np.ndarray, passive: np.ndarray) -> None:
        """Writes ``F0 FL`` and ``F_PE`` (K,) [N] at actuator lengths (K,) [m] into ``active``
        and ``passive`` (writable float64 arrays): the compiled loop where :attr:`compiled`,
        else the numpy or MuJoCo path of :meth:`_at_owned`."""
        if self._kernel is not None and self.vectorised:
            self._kernel(lengths, self._params, active, passive)
        else:
            active[:], passive[:] = self._vectorised_numpy(lengths) if self.vectorised \
                else self._one_by_one(lengths)

    def _made(self, lengths: np.ndarray, active: np.ndarray, passive: np.ndarray) -> MuscleCurves:
        """The curves of (K,) arrays made for them alone (made read-only here; no copies)."""
        return made_curves(self.muscle_names, self.fmax_N, lengths, active, passive)

    def _vectorised(self, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(F0 FL(L), F_PE(L))`` by MuJoCo's formulas (see the class docstring): one compiled
        loop with numba, numpy's array operations without."""
        if self._kernel is not None:
            active, passive = np.empty_like(lengths), np.empty_like(lengths)
            self._kernel(lengths, self._params, active, passive)
            return active, passive
        return self._vectorised_numpy(lengths)

    def _vectorised_numpy(self, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_vectorised` in numpy: MuJoCo's operations in MuJoCo's order, per piece."""
        minval = mujoco.mjMINVAL
        lmin, lmax = self._lmin, self._lmax
        x = self._range0 + (lengths - self._length_lo) / self._length0  # normalised length
        a = 0.5 * (lmin + 1.0)
        b = 0.5 * (1.0 + lmax)
        below = (x - lmin) / np.maximum(minval, a - lmin)
        rising = (1.0 - x) / np.maximum(minval, 1.0 - a)
        falling = (x - 1.0) / np.maximum(minval, b - 1.0)
        above = (lmax - x) / np.maximum(minval, lmax - b)
        fl = np.where(x <= a, 0.5 * below * below,
                      np.where(x <= 1.0, 1.0 - 0.5 * rising * rising,
                               np.where(x <= b, 1.0 - 0.5 * falling * falling, 0.5 * above * above)))
        fl[(x < lmin) | (x > lmax)] = 0.0
        active = self.fmax_N * fl
        passive = np.zeros_like(lengths)
        if self._muscle_bias.any():
            y = self._bias_range0 + (lengths - self._length_lo) / self._bias_length0
            bb = 0.5 * (1.0 + self._bias_lmax)
            width = np.maximum(minval, bb - 1.0)
            rise = (y - 1.0) / width
            beyond = (y - bb) / width
            curve = np.where(y <= 1.0, 0.0, np.where(y <= bb, self._bias_scale * 0.5 * rise * rise,
                                                     self._bias_scale * (0.5 + beyond)))
            passive = np.where(self._muscle_bias, curve, 0.0)
        if self._affine_bias.any():  # + biasprm[2] * velocity, velocity 0
            affine = -(self._biasprms[:, 0] + self._biasprms[:, 1] * lengths)
            passive = np.where(self._affine_bias, affine, passive)
        return active, passive

    def _one_by_one(self, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(F0 FL(L), F_PE(L))`` from MuJoCo's own functions, one muscle at a time."""
        k = len(self.actuator_ids)
        active, passive = np.empty(k), np.zeros(k)
        for i in range(k):
            length, acc0 = float(lengths[i]), float(self._accs[i])
            active[i] = -mujoco.mju_muscleGain(length, 0.0, self._lengthranges[i], acc0, self._gainprms[i])
            if self._biastypes[i] == mujoco.mjtBias.mjBIAS_MUSCLE:
                passive[i] = -mujoco.mju_muscleBias(length, self._lengthranges[i], acc0, self._biasprms[i])
            elif self._biastypes[i] == mujoco.mjtBias.mjBIAS_AFFINE:
                passive[i] = -(self._biasprms[i, 0] + self._biasprms[i, 1] * length)
        return active, passive

    def _agrees_with_mujoco(self) -> bool:
        """True when the vectorised curves equal MuJoCo's functions at :data:`CHECK_LENGTHS`."""
        for normalised in CHECK_LENGTHS:  # actuator lengths at which L = normalised
            lengths = self._length_lo + (normalised - self._range0) * self._length0
            exact = np.stack(self._one_by_one(lengths))
            scale = CURVE_CHECK_RTOL * np.maximum(np.abs(exact), np.maximum(self.fmax_N, 1.0))
            for fast in (self._vectorised(lengths), self._vectorised_numpy(lengths)):  # both paths
                if not np.all(np.abs(np.stack(fast) - exact) <= scale):
                    return False
        return True


def made_curves(muscle_names: tuple[str, ...], fmax_N: np.ndarray, lengths: np.ndarray,
                active: np.ndarray, passive: np.ndarray) -> MuscleCurves:
    """:class:`MuscleCurves` of (K,) float64 arrays made for them alone and already checked
    (made read-only here; no copies): the statics' hot path."""
    curves = object.__new__(MuscleCurves)
    lengths.setflags(write=False)
    active.setflags(write=False)
    passive.setflags(write=False)
    vars(curves).update(muscle_names=muscle_names, length_m=lengths, fmax_N=fmax_N,
                        active_force_N=active, passive_force_N=passive)
    return curves


def activation_from_force(curves: MuscleCurves, forces_N: Any) -> np.ndarray:
    """Returns ``a = (F - F_PE) / (F0 FL)`` for muscle tensions ``F``.

    Args:
        curves: the muscles' curves at the posture.
        forces_N: (K,) tensions [N], positive = pulling.

    Returns:
        (K,) activations; in [0, 1] exactly when the forces respect the physiological bounds.

    Raises:
        ValueError: wrong shape, non-finite forces, or a force different from ``F_PE`` for a
            muscle that has no active force at its length (``FL = 0``: no activation produces it).
    """
    forces = np.asarray(forces_N, dtype=float)
    k = len(curves.muscle_names)
    if forces.shape != (k,):
        raise ValueError(f"forces_N must have shape ({k},), one tension [N] per muscle; got {forces.shape}.")
    if not np.all(np.isfinite(forces)):
        raise ValueError(f"forces_N must be finite tensions [N]; got {forces.tolist()} (a failed solve "
                         f"reports NaN forces: check its status first).")
    extra = forces - curves.passive_force_N
    active = curves.active_force_N
    silent = active <= 0.0
    stuck = silent & (np.abs(extra) > ACTIVATION_TOL * curves.fmax_N)
    if stuck.any():
        i = int(np.flatnonzero(stuck)[0])
        raise ValueError(
            f"Muscle {curves.muscle_names[i]!r} produces no active force at its length "
            f"({curves.length_m[i]:.6g} m, FL = 0), so its tension can only be the passive "
            f"{curves.passive_force_N[i]:.6g} N; got {forces[i]:.6g} N.")
    return np.where(silent, 0.0, extra / np.where(silent, 1.0, active))


def defined_activations(curves: MuscleCurves, forces_N: np.ndarray) -> np.ndarray:
    """Returns ``a = (F - F_PE) / (F0 FL)`` (K,) for solved tensions, NaN where none is defined.

    Where a muscle has no active force at its length (``F0 FL = 0``), its activation is 0 if
    its tension is its passive force (within :data:`ACTIVATION_TOL` of ``F0``), else NaN: no
    activation gives that tension. Unlike :func:`activation_from_force`, nothing is checked or
    refused: ``forces_N`` (K,) [N] float64 is a solver's answer for these curves. One compiled
    loop with numba (:func:`limbsim.muscles.mujoco_muscle_compiled.activations_one`, the same
    operations), numpy without.
    """
    kernel = _compiled.activation_kernel()
    if kernel is not None:
        out = np.empty(len(curves.muscle_names))
        kernel(forces_N, curves.passive_force_N, curves.active_force_N, curves.fmax_N, ACTIVATION_TOL, out)
        return out
    extra = forces_N - curves.passive_force_N
    active = curves.active_force_N
    live = active > 0
    if live.all():
        return extra / active
    out = np.full(len(curves.muscle_names), np.nan)
    np.divide(extra, active, out=out, where=live)
    out[~live & (np.abs(extra) <= ACTIVATION_TOL * curves.fmax_N)] = 0.0
    return out


def force_from_activation(curves: MuscleCurves, activations: Any) -> np.ndarray:
    """Returns the tensions ``F = F_PE + a F0 FL`` [N] for activations ``a`` (K,)."""
    a = np.asarray(activations, dtype=float)
    k = len(curves.muscle_names)
    if a.shape != (k,):
        raise ValueError(f"activations must have shape ({k},), one per muscle; got {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"activations must be finite; got {a.tolist()}.")
    return curves.passive_force_N + a * curves.active_force_N
