"""Hill-type muscle curves and isometric activations (Valdmanová & Čechová 2013, Eqs 8-14).

The force-sharing step gives each muscle string a total force ``F`` [N] for a loaded static
posture. This module turns it into the activation the paper compares with EMG (Sec. 4.2):

    F = N_a F_CE(l, v) + F_PE(l) + F_DE(v)                       (Eq 8)
    F_CE(l, v) = F_l(l) F_v(v)                                   (Eq 9)
    F_l(l) = Fmax exp(-((l/l_opt - 1)/C_sh)^2)                   (Eq 10)
    F_PE(l) = Fmax/(exp(C_PE) - 1) (exp(C_PE/PE_max (l/l_opt - 1)) - 1),  l >= l_opt  (Eq 11)
    F_DE(v) = k_DE v                                             (Eq 12)

The posture is held still, so every contraction is isometric: ``v = 0``, ``F_v = 1`` and
``F_DE = 0``, which leaves

    N_a = (F - F_PE(l)) / F_CE(l)                                (Eq 13)
    N_a,norm = N_a / N_a,ref                                     (Eq 14)

where the paper's reference case ``N_a,ref`` is the 5 kg load.

These are the default curves of the paper arm and of the paper's tables; the Millard 2012 curves
of MoBL-ARMS and MuJoCo's own are the other choices (:mod:`limbsim.models.paper_arm.curves`).

Quick start::

    import numpy as np
    from limbsim.models.paper_arm import hill as muscle

    muscles = muscle.MuscleParameters(
        names=("BIClong", "BRA"),
        fmax_N=np.array([525.1, 1177.37]),
        optimal_fibre_length_m=np.array([0.1157, 0.0858]),
        tendon_slack_length_m=np.array([0.2723, 0.0535]),
        pennation_rad=np.array([0.0, 0.0]),
        pcsa_m2=np.array([525.1, 1177.37]) / 0.3e6,  # Fmax / specific tension
    )
    state = muscle.hill_state(np.array([0.39, 0.14]), muscles)  # MTU lengths [m]
    a = state.activation(np.array([138.7, 74.5]))               # Eq 13, forces [N]

Conventions of this module (the limb's signs are owned by :mod:`limbsim.statics.mechanics`):

- SI units: lengths in m, forces in N. Tension is positive; a muscle cannot push.
- Shapes: ``K`` is the number of muscle strings. Per-muscle parameters are ``(K,)``; lengths,
  forces and activations are ``(..., K)`` -- any leading batch axes, muscles on the last axis --
  and broadcast against the parameters with numpy's rules.
- Rigid tendon, pennation neglected (as in the paper's equations): the fibre length is the
  muscle-tendon-unit (MTU) length minus the tendon slack length, and the fibre force is the
  tendon force. ``MuscleParameters.pennation_rad`` is carried for other models but unused here.
- Parallel elastic element: Eq 11 as printed is negative for ``l < l_opt``. Here it is slack
  there (``F_PE = 0``); see :func:`passive_force` for why.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from limbsim.muscles.muscle_model import HillState, broadcast_shape, finite_array, first_index

__all__ = [
    "HillParameters",
    "MuscleParameters",
    "HillState",
    "fibre_length",
    "active_force_length",
    "passive_force",
    "activation",
    "normalize_activation",
    "hill_state",
    "HillCurves",
]

FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike

# the muscle state and the array checks it shares with these curves are the core's
_first, _finite, _broadcast_shape = first_index, finite_array, broadcast_shape


@dataclass(frozen=True)
class HillParameters:
    """Shape parameters of the Hill-type curves (dimensionless), shared by all muscles.

    The defaults are the values the paper uses (Sec. 4.2, after its reference [12]). The
    paper's reference list is not in the text this module was written from. The brief attributed
    [12] to Haeufle et al. 2014, but the paper appeared in June 2013, so it cannot cite a 2014
    article. For orientation only: Eq 11 has the same form as the passive force-length law of
    Thelen (2003, J Biomech Eng 125:70), with ``C_PE`` as its ``k_PE`` and ``PE_max`` as its
    ``epsilon_0``.

    Attributes:
        c_sh: ``C_sh``, width of the Gaussian active force-length curve (Eq 10), in units of
            normalised fibre strain ``l/l_opt - 1``. At strain ``±C_sh``, ``F_l = Fmax/e``.
        c_pe: ``C_PE``, exponential shape factor of the parallel elastic element (Eq 11).
        pe_max: ``PE_max``, the fibre strain ``l/l_opt - 1`` at which the passive force reaches
            ``Fmax`` (Eq 11).

    Raises:
        ValueError: If a parameter is not a positive finite number.
    """

    c_sh: float = 0.4
    c_pe: float = 5.0
    pe_max: float = 0.6

    def __post_init__(self) -> None:
        for field_name in ("c_sh", "c_pe", "pe_max"):
            value = getattr(self, field_name)
            is_real = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (is_real and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"HillParameters.{field_name} = {value!r} is invalid; it must be a positive "
                    f"finite number. Omit it to use the paper's value "
                    f"({getattr(HillParameters, field_name)})."
                )


_DEFAULT_HILL = HillParameters()


@dataclass(frozen=True, eq=False)
class MuscleParameters:
    """Per-muscle-string parameters of the Hill-type model.

    The arrays are converted to read-only float64 arrays, so an instance cannot change after it
    has been validated. Equality is identity (``eq=False``): numpy arrays have no single truth
    value.

    Attributes:
        names: (K,) names of the muscle strings, unique, in the order of every array.
        fmax_N: (K,) maximal isometric force ``Fmax``, N.
        optimal_fibre_length_m: (K,) optimal fibre length ``l_opt``, m.
        tendon_slack_length_m: (K,) tendon slack length, m.
        pennation_rad: (K,) pennation angle at optimal fibre length, rad, in ``[0, pi/2)``.
            Carried, not used: the paper's equations neglect pennation.
        pcsa_m2: (K,) physiological cross-sectional area, m², for the stress objective
            ``sum (F/PCSA)^3``. The reference data give none; ``Fmax / sigma`` with one specific
            tension ``sigma`` for all muscles leaves that objective's minimiser unchanged.

    Raises:
        ValueError: If a name is empty or repeated, an array is not one-dimensional with one
            entry per name, or a value is not finite and positive (pennation: not in
            ``[0, pi/2)``). The message names the muscle.
    """

    names: tuple[str, ...]
    fmax_N: FloatArray
    optimal_fibre_length_m: FloatArray
    tendon_slack_length_m: FloatArray
    pennation_rad: FloatArray
    pcsa_m2: FloatArray

    def __post_init__(self) -> None:
        names = tuple(self.names)
        if not names:
            raise ValueError("MuscleParameters.names is empty; give at least one muscle string.")
        for name in names:
            if not isinstance(name, str) or not name:
                raise ValueError(
                    f"Muscle name {name!r} is invalid; names must be non-empty strings."
                )
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(
                f"Muscle names {', '.join(map(repr, repeated))} occur more than once; "
                "each muscle string needs a unique name."
            )
        object.__setattr__(self, "names", names)
        units = {
            "fmax_N": "N",
            "optimal_fibre_length_m": "m",
            "tendon_slack_length_m": "m",
            "pennation_rad": "rad",
            "pcsa_m2": "m²",
        }
        for field_name, unit in units.items():
            values = np.array(getattr(self, field_name), dtype=np.float64)
            if values.shape != (len(names),):
                raise ValueError(
                    f"MuscleParameters.{field_name} has shape {values.shape}; expected "
                    f"({len(names)},), one value per name in the order of names."
                )
            if field_name == "pennation_rad":
                bad = ~(np.isfinite(values) & (values >= 0.0) & (values < np.pi / 2))
                allowed = "a finite angle in [0, pi/2) rad"
            else:
                bad = ~(np.isfinite(values) & (values > 0.0))
                allowed = f"a positive finite value in {unit}"
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise ValueError(
                    f"Muscle {names[k]!r} has {field_name} = {float(values[k])!r} {unit}; it "
                    f"must be {allowed}. Fix that muscle's row of the parameter table."
                )
            values.setflags(write=False)
            object.__setattr__(self, field_name, values)

    def __len__(self) -> int:
        """Number of muscle strings ``K``."""
        return len(self.names)

    def index(self, name: str) -> int:
        """Position of muscle string ``name`` on the muscle axis.

        Raises:
            ValueError: If ``name`` is not one of ``names``.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(
                f"Unknown muscle {name!r}; the parameters have {', '.join(self.names)}."
            ) from None


def fibre_length(
    mtu_length_m: ArrayLike,
    tendon_slack_length_m: ArrayLike,
    *,
    names: Sequence[str] | None = None,
) -> FloatArray:
    """Fibre length of a rigid-tendon muscle: ``l = L_MTU - l_slack``.

    The tendon is taken as inextensible at its slack length and pennation is neglected, as in
    the paper's equations, so all of the MTU length beyond the tendon is fibre.

    Args:
        mtu_length_m: (..., K) muscle-tendon-unit lengths, m.
        tendon_slack_length_m: (K,) tendon slack lengths, m, broadcastable to ``mtu_length_m``.
        names: (K,) muscle string names, used only to name the muscle in error messages.

    Returns:
        (..., K) fibre lengths, m, all positive.

    Raises:
        ValueError: If an input is not finite, the shapes do not broadcast, or a fibre length is
            zero or negative (the path is shorter than the tendon). The message names the muscle
            (if ``names`` is given), the batch index and both lengths.
    """
    mtu = _finite(mtu_length_m, "mtu_length_m", "m")
    slack = _finite(tendon_slack_length_m, "tendon_slack_length_m", "m")
    shape = _broadcast_shape(mtu_length_m=mtu, tendon_slack_length_m=slack)
    length = mtu - slack
    bad = ~(length > 0.0)
    if bad.any():
        idx = _first(bad)
        mtu_b = np.broadcast_to(mtu, shape)[idx]
        slack_b = np.broadcast_to(slack, shape)[idx]
        raise ValueError(
            f"{_which(idx, names)} has fibre length {length[idx]:.6g} m (MTU length "
            f"{mtu_b:.6g} m minus tendon slack length {slack_b:.6g} m); a rigid-tendon muscle "
            "needs an MTU length greater than its tendon slack length. Check the posture, the "
            "muscle path or the tendon slack length."
        )
    return length


def active_force_length(
    fibre_length_m: ArrayLike,
    optimal_fibre_length_m: ArrayLike,
    fmax_N: ArrayLike,
    *,
    params: HillParameters = _DEFAULT_HILL,
) -> FloatArray:
    """Active force-length curve ``F_l = Fmax exp(-((l/l_opt - 1)/C_sh)^2)`` (Eq 10).

    In isometric contraction ``F_v = 1``, so this is also the contractile-element force at full
    activation, ``F_CE`` (Eq 9). The curve is a Gaussian, symmetric in the strain
    ``l/l_opt - 1``, with its maximum ``Fmax`` at ``l = l_opt``.

    Args:
        fibre_length_m: (..., K) fibre lengths ``l``, m.
        optimal_fibre_length_m: (K,) optimal fibre lengths ``l_opt``, m.
        fmax_N: (K,) maximal isometric forces ``Fmax``, N.
        params: Shape parameters; ``params.c_sh`` is used.

    Returns:
        (..., K) active force at full activation, N, in ``(0, Fmax]`` (it underflows to 0 only
        for strains beyond about ``±27 C_sh``).

    Raises:
        ValueError: If a length or force is not positive and finite, or the shapes do not
            broadcast.
    """
    strain = _strain(fibre_length_m, optimal_fibre_length_m)
    fmax = _positive(fmax_N, "fmax_N", "N")
    _broadcast_shape(strain=strain, fmax_N=fmax)
    return fmax * np.exp(-np.square(strain / params.c_sh))


def passive_force(
    fibre_length_m: ArrayLike,
    optimal_fibre_length_m: ArrayLike,
    fmax_N: ArrayLike,
    *,
    params: HillParameters = _DEFAULT_HILL,
) -> FloatArray:
    """Parallel elastic force ``F_PE`` (Eq 11), slack below the optimal fibre length.

    ``F_PE = Fmax/(exp(C_PE) - 1) (exp(C_PE/PE_max (l/l_opt - 1)) - 1)`` for ``l >= l_opt``
    and ``F_PE = 0`` for ``l < l_opt``, i.e. ``max(0, Eq 11)``.

    Why slack: Eq 11 as printed turns negative below ``l_opt``, which would make the passive
    element push. The paper describes the parallel elements as the muscle's collagen and elastin
    network (Sec. 4.2), which goes slack when shortened, and it requires that muscles cannot push
    (``F >= 0``, Sec. 2.5); the exponential passive laws of this form are used for stretch only.
    The choice matters little: the printed formula is bounded below by
    ``-Fmax/(exp(C_PE) - 1)``, about ``-0.0068 Fmax`` for the default parameters. The curve is
    continuous at ``l_opt`` (both sides are 0) with a kink in its slope there.

    Args:
        fibre_length_m: (..., K) fibre lengths ``l``, m.
        optimal_fibre_length_m: (K,) optimal fibre lengths ``l_opt``, m.
        fmax_N: (K,) maximal isometric forces ``Fmax``, N.
        params: Shape parameters; ``params.c_pe`` and ``params.pe_max`` are used.

    Returns:
        (..., K) passive force, N, >= 0; it equals ``Fmax`` at strain ``PE_max``.

    Raises:
        ValueError: If a length or force is not positive and finite, or the shapes do not
            broadcast.
    """
    strain = _strain(fibre_length_m, optimal_fibre_length_m)
    fmax = _positive(fmax_N, "fmax_N", "N")
    _broadcast_shape(strain=strain, fmax_N=fmax)
    stretch = np.maximum(strain, 0.0)  # slack parallel element: no force below l_opt
    return fmax * np.expm1(params.c_pe / params.pe_max * stretch) / math.expm1(params.c_pe)


def activation(
    force_N: ArrayLike,
    fibre_length_m: ArrayLike,
    optimal_fibre_length_m: ArrayLike,
    fmax_N: ArrayLike,
    *,
    params: HillParameters = _DEFAULT_HILL,
) -> FloatArray:
    """Isometric activation ``N_a = (F - F_PE(l)) / F_CE(l)`` (Eq 13).

    The result is not clipped to ``[0, 1]``: a value below 0 means the passive force alone
    exceeds ``F`` at this length, a value above 1 that the muscle cannot produce ``F`` at this
    length. Both are diagnostics for the force-sharing step, not errors here.

    Args:
        force_N: (..., K) total muscle forces ``F`` from force sharing, N.
        fibre_length_m: (..., K) fibre lengths ``l``, m.
        optimal_fibre_length_m: (K,) optimal fibre lengths ``l_opt``, m.
        fmax_N: (K,) maximal isometric forces ``Fmax``, N.
        params: Shape parameters of the curves.

    Returns:
        (..., K) activations, dimensionless.

    Raises:
        ValueError: If a force is not finite, a length or ``Fmax`` not positive and finite, the
            shapes do not broadcast, or ``F_CE`` underflows to 0 (a strain so far from 0 that
            the muscle has no active force).
    """
    force = _finite(force_N, "force_N", "N")
    active = active_force_length(fibre_length_m, optimal_fibre_length_m, fmax_N, params=params)
    passive = passive_force(fibre_length_m, optimal_fibre_length_m, fmax_N, params=params)
    _broadcast_shape(force_N=force, fibre_length_m=active)
    if not (active > 0.0).all():
        idx = _first(~(active > 0.0))
        strain = np.broadcast_to(_strain(fibre_length_m, optimal_fibre_length_m), active.shape)
        raise ValueError(
            f"Active force F_CE is 0 at index {idx} (fibre strain l/l_opt - 1 = "
            f"{strain[idx]:.6g}); Eq 13 divides by it. Check the fibre length and l_opt there."
        )
    return (force - passive) / active


def normalize_activation(
    activation_: ArrayLike,
    reference_activation: ArrayLike,
) -> FloatArray:
    """Normalised activation ``N_a / N_a,ref`` (Eq 14).

    The paper normalises by the activation at its largest load, 5 kg, instead of a maximal
    voluntary activation, so the reference case itself maps to exactly 1.

    Args:
        activation_: (..., K) activations, dimensionless, e.g. one row per load case.
        reference_activation: (K,) activations in the reference case, broadcastable to
            ``activation_``.

    Returns:
        (..., K) normalised activations, dimensionless.

    Raises:
        ValueError: If an activation is not finite, the shapes do not broadcast, or a reference
            activation is not positive (that muscle is inactive in the reference case, so it
            cannot be normalised by it).
    """
    a = _finite(activation_, "activation", "")
    ref = _finite(reference_activation, "reference_activation", "")
    _broadcast_shape(activation=a, reference_activation=ref)
    if not (ref > 0.0).all():
        idx = _first(~(ref > 0.0))
        raise ValueError(
            f"Reference activation at index {idx} is {float(ref[idx])!r}; Eq 14 divides by "
            "it, so it must be positive. Normalise only muscles that are active in the "
            "reference case (the paper's is the 5 kg load)."
        )
    return a / ref


def hill_state(
    mtu_length_m: ArrayLike,
    muscles: MuscleParameters,
    *,
    params: HillParameters = _DEFAULT_HILL,
) -> HillState:
    """Fibre lengths and isometric forces of every muscle string (Eqs 9-11).

    Args:
        mtu_length_m: (..., K) muscle-tendon-unit lengths, m, muscles in the order of
            ``muscles.names``.
        muscles: Parameters of the K muscle strings.
        params: Shape parameters of the curves.

    Returns:
        The state: fibre length, ``F_CE`` and ``F_PE`` per muscle, each ``(..., K)``.

    Raises:
        ValueError: If the last axis of ``mtu_length_m`` is not K long, or a fibre length is not
            positive (the message names the muscle).
    """
    mtu = _finite(mtu_length_m, "mtu_length_m", "m")
    if mtu.ndim == 0 or mtu.shape[-1] != len(muscles):
        raise ValueError(
            f"mtu_length_m has shape {mtu.shape}; expected (..., {len(muscles)}), the muscles "
            "on the last axis in the order of muscles.names."
        )
    length = fibre_length(mtu, muscles.tendon_slack_length_m, names=muscles.names)
    lopt, fmax = muscles.optimal_fibre_length_m, muscles.fmax_N
    return HillState(
        names=muscles.names,
        fibre_length_m=length,
        active_force_N=active_force_length(length, lopt, fmax, params=params),
        passive_force_N=passive_force(length, lopt, fmax, params=params),
    )


class HillCurves:
    """The Hill curves of one set of muscle strings, for lengths evaluated many times.

    :func:`hill_state` validates every argument on every call; this validates the parameters
    once and then evaluates the same expressions (bit for bit) on MTU lengths that come from
    the model, with the strings that are slack handled as the solvers need: a string whose MTU
    is not longer than its tendon (fibre length <= 0) cannot pull, so its ``F_CE`` and ``F_PE``
    are 0 (the curves are evaluated at ``l_opt`` there to stay finite).

    Args:
        muscles: the K muscle strings.
        params: shape parameters of the curves.
    """

    name = "paper"

    def __init__(self, muscles: MuscleParameters, params: HillParameters = _DEFAULT_HILL
                 ) -> None:
        self.muscles = muscles
        self.params = params
        self._slack_length = _finite(muscles.tendon_slack_length_m, "tendon_slack_length_m",
                                     "m")
        self._lopt = _positive(muscles.optimal_fibre_length_m, "optimal_fibre_length_m", "m")
        self._fmax = _positive(muscles.fmax_N, "fmax_N", "N")
        self._passive_rate = params.c_pe / params.pe_max
        self._passive_scale = math.expm1(params.c_pe)

    @property
    def description(self) -> str:
        """One line naming the curves, for reports."""
        p = self.params
        return (f"the paper's Hill curves (Eqs 10-11: Gaussian active force-length, C_sh = {p.c_sh:g}; "
                f"exponential passive force, C_PE = {p.c_pe:g}, PE_max = {p.pe_max:g})")

    def at(self, mtu_length_m: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """Fibre length [m], F_CE [N], F_PE [N] (..., K) and the slack mask at MTU lengths
        (..., K) m (finite: from MuJoCo)."""
        fibre = mtu_length_m - self._slack_length
        # one posture, no string slack (NaN fails it); a count, not a ufunc reduction (~0.5 µs)
        if fibre.ndim == 1 and np.count_nonzero(fibre > 0.0) == fibre.shape[0]:
            return self._taut(fibre)
        slack = ~(fibre > 0.0)
        strain = np.where(slack, self._lopt, fibre) / self._lopt - 1.0
        active = self._fmax * np.exp(-np.square(strain / self.params.c_sh))
        passive = (self._fmax * np.expm1(self._passive_rate * np.maximum(strain, 0.0))
                   / self._passive_scale)
        if slack.any():
            active = np.where(slack, 0.0, active)
            passive = np.where(slack, 0.0, passive)
        return fibre, active, passive, slack

    def _taut(self, fibre: FloatArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """:meth:`at` of one posture whose strings are all taut (fibre > 0): the same expressions
        bit for bit, computed in place (fewer temporaries; the one-posture solve's hot path),
        and the shared read-only mask of no slack string."""
        strain = fibre / self._lopt
        strain -= 1.0
        active = strain / self.params.c_sh
        np.square(active, out=active)
        np.negative(active, out=active)
        np.exp(active, out=active)
        np.multiply(self._fmax, active, out=active)
        passive = np.maximum(strain, 0.0)
        np.multiply(self._passive_rate, passive, out=passive)
        np.expm1(passive, out=passive)
        np.multiply(self._fmax, passive, out=passive)
        passive /= self._passive_scale
        return fibre, active, passive, self._no_slack

    @functools.cached_property
    def _no_slack(self) -> npt.NDArray[np.bool_]:
        mask = np.zeros(len(self._fmax), dtype=bool)
        mask.setflags(write=False)
        return mask


def _which(idx: tuple[int, ...], names: Sequence[str] | None) -> str:
    """'Muscle 'BRA' at batch index (2,)' from a full index whose last entry is the muscle."""
    if names is not None and idx and len(names) > idx[-1]:
        batch = f" at batch index {idx[:-1]}" if len(idx) > 1 else ""
        return f"Muscle {names[idx[-1]]!r}{batch}"
    return f"Entry {idx}"


def _positive(value: ArrayLike, name: str, unit: str) -> FloatArray:
    """``value`` as a float64 array, rejecting entries that are not positive and finite."""
    array = _finite(value, name, unit)
    if not (array > 0.0).all():
        idx = _first(~(array > 0.0))
        raise ValueError(
            f"{name} is {float(array[idx])!r} {unit} at index {idx}; it must be positive. "
            "Check the input that produced it."
        )
    return array


def _strain(fibre_length_m: ArrayLike, optimal_fibre_length_m: ArrayLike) -> FloatArray:
    """Normalised fibre strain ``l/l_opt - 1`` after validating both lengths."""
    length = _positive(fibre_length_m, "fibre_length_m", "m")
    lopt = _positive(optimal_fibre_length_m, "optimal_fibre_length_m", "m")
    _broadcast_shape(fibre_length_m=length, optimal_fibre_length_m=lopt)
    return length / lopt - 1.0
