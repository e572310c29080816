"""The generic muscle model: the curves' protocol, the state they give, the specific tension.

Every set of muscle curves (the paper's Hill-type curves, Millard 2012's, MuJoCo's own; found by
name in :mod:`limbsim.model.registry`) is a :class:`MuscleCurveSet`: at MTU lengths it gives the
fibre length [m], the force at full activation ``F_CE`` [N] and the passive force ``F_PE`` [N],
each ``(..., K)`` with the K muscle strings on the last axis. A :class:`HillState` holds them for
a solved posture and turns forces into activations, ``a = (F - F_PE) / F_CE``. Tension is
positive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

__all__ = ["SPECIFIC_TENSION_PA", "HillState", "MuscleCurveSet", "broadcast_shape", "finite_array",
           "first_index"]

FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike

# Specific tension used to turn Fmax into PCSA (PCSA = Fmax / sigma): 35 N/cm^2, a commonly used
# value for human muscle, inside the range of reported values reviewed by Buchanan (1995, Med Eng
# Phys 17:529-536, "Evidence that maximum muscle stress is not a constant"). The minimiser of the
# paper's sum of cubed stresses does not depend on it (sigma^3 only scales the objective).
SPECIFIC_TENSION_PA = 35e4


class MuscleCurveSet(Protocol):
    """Muscle curves evaluated at MTU lengths (the interface the solvers use)."""

    name: str

    @property
    def description(self) -> str:
        """One line naming the curves, for reports."""

    def at(self, mtu_length_m: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """Fibre length [m], ``F_CE`` [N], ``F_PE`` [N] (..., K) and the slack mask."""


@dataclass(frozen=True, eq=False)
class HillState:
    """Isometric Hill-type state of every muscle string at one or more postures.

    Attributes:
        names: (K,) muscle string names, the order of the last axis.
        fibre_length_m: (..., K) fibre length ``l``, m.
        active_force_N: (..., K) ``F_CE(l) = F_l(l)``, the force at full activation with
            ``F_v = 1``, N (Eqs 9-10).
        passive_force_N: (..., K) ``F_PE(l)``, N (Eq 11, slack below ``l_opt``).
    """

    names: tuple[str, ...]
    fibre_length_m: FloatArray
    active_force_N: FloatArray
    passive_force_N: FloatArray

    @classmethod
    def _made(cls, names: tuple[str, ...], fibre_length_m: FloatArray,
              active_force_N: FloatArray, passive_force_N: FloatArray) -> HillState:
        """The state a solver has just computed (the one-posture hot path): the same object as
        the constructor's, without the frozen dataclass's field-by-field set-up (~2 µs)."""
        self = object.__new__(cls)
        vars(self).update(names=names, fibre_length_m=fibre_length_m,
                          active_force_N=active_force_N, passive_force_N=passive_force_N)
        return self

    def activation(self, force_N: ArrayLike) -> FloatArray:
        """Activation ``N_a = (F - F_PE) / F_CE`` (Eq 13) for total muscle forces ``force_N``.

        Args:
            force_N: (..., K) total muscle forces, N, broadcastable to ``fibre_length_m``.

        Returns:
            (..., K) activations, dimensionless; not clipped.

        Raises:
            ValueError: If a force is not finite or the shapes do not broadcast.
        """
        force = finite_array(force_N, "force_N", "N")
        broadcast_shape(force=force, fibre_length_m=self.fibre_length_m)
        return (force - self.passive_force_N) / self.active_force_N

    def force(self, activation_: ArrayLike) -> FloatArray:
        """Total isometric muscle force ``N_a F_CE + F_PE`` (Eq 8 with ``F_v = 1, F_DE = 0``).

        Args:
            activation_: (..., K) activations, dimensionless, broadcastable to
                ``fibre_length_m``.

        Returns:
            (..., K) total muscle forces, N.

        Raises:
            ValueError: If an activation is not finite or the shapes do not broadcast.
        """
        a = finite_array(activation_, "activation", "")
        broadcast_shape(activation=a, fibre_length_m=self.fibre_length_m)
        return a * self.active_force_N + self.passive_force_N


def first_index(mask: npt.NDArray[np.bool_]) -> tuple[int, ...]:
    """Index of the first True entry of ``mask``, as a tuple (``()`` for a 0-d mask)."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def finite_array(value: ArrayLike, name: str, unit: str) -> FloatArray:
    """``value`` as a float64 array, rejecting NaN and infinities with a message naming it."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not numeric; pass a float array.") from None
    if not np.isfinite(array).all():
        idx = first_index(~np.isfinite(array))
        raise ValueError(
            f"{name} has the non-finite value {float(array[idx])!r} at index {idx}; every "
            f"entry must be a finite number{f' in {unit}' if unit else ''}."
        )
    return array


def broadcast_shape(**arrays: FloatArray) -> tuple[int, ...]:
    """Common broadcast shape of ``arrays``, or a ValueError listing every name and shape."""
    try:
        return np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        listing = ", ".join(f"{name} {a.shape}" for name, a in arrays.items())
        raise ValueError(
            f"Shapes do not broadcast: {listing}. Per-muscle arrays must be (K,) and per-case "
            "arrays (..., K) with the same K, muscles on the last axis."
        ) from None
