"""Coordinates, speeds and accelerations from a recorded motion, filtered the way OpenSim does it.

OpenSim's InverseDynamicsTool and AnalyzeTool (which runs StaticOptimization) treat
``lowpass_cutoff_frequency_for_coordinates`` alike (``InverseDynamicsTool::run``,
``AnalyzeTool::loadStatesFromFile`` in opensim-core):

1. **Pad** (``Storage::pad(getSize()/2)``, ``Signal::Pad``): ``N // 2`` samples are added at
   each end by *odd reflection* about the end sample, ``x[-k] = 2 x[0] - x[k]`` (the time column
   is padded the same way, which continues a uniform grid). Value and slope stay continuous at the
   ends; the second derivative changes sign there (it stays continuous only where it is 0).
2. **Low-pass** (``Storage::lowpassIIR`` -> ``Signal::LowpassIIR``): a **3rd-order Butterworth**
   IIR filter (bilinear transform, cutoff pre-warped: ``tan(pi fc T)``), run **forward, then
   backward** over the padded record, which cancels its phase: the result is a zero-phase
   6th-order response ``|H|^2``, 0.5 (-6 dB) at the cutoff. Each pass starts with its first three
   outputs equal to its inputs (no steady-state initial condition); the start-up transient falls in
   the padding. If the steps are not uniform (to ``SimTK::Eps``), ``lowpassIIR`` first resamples
   the padded record at the *smallest* step with the spline of step 3; a cutoff at or above half
   the sampling rate is silently lowered to 0.49 of the sampling rate.
3. **Differentiate** (``GCVSplineSet(5, storage)``, Woltring's GCVSPL with error variance 0): a
   quintic spline *interpolating* the padded, filtered record with natural end conditions (third
   and fourth derivatives 0 at the padded ends). The tool evaluates it and its first and second
   derivatives at the frames (InverseDynamicsTool), or stores the first derivative as the speeds
   and differentiates a spline of those for the accelerations (StaticOptimization). Without
   filtering, nothing is padded: the spline runs through the recorded frames themselves.

This module does the same with SciPy: :func:`pad_odd` (step 1), :func:`butterworth_lowpass`
(step 2: ``scipy.signal.butter(3, ...)``, the same coefficients, and ``scipy.signal.lfilter``
started as OpenSim starts it) and :func:`natural_quintic_spline` (step 3:
``scipy.interpolate.make_interp_spline(k=5)`` with the natural end conditions, the variance-0
limit of GCVSPL's smoothing spline). It differs from OpenSim in two ways, both on purpose:

* a record whose steps differ from their mean by more than :data:`UNIFORM_STEP_RTOL` is refused
  (resample it first, :func:`resample_motion`) rather than resampled at its smallest step, and a
  record within that tolerance is filtered at its *mean* step. OpenSim resamples whenever the
  printed times are rounded (Arm26's ``0.00833333`` steps): its outputs then sit on a grid that
  starts ``N//2`` smallest steps before the first frame (-2e-7 s on Arm26);
* a cutoff at or above half the sampling rate is an error, not lowered.

Accuracy (tested in ``tests/test_motion_kinematics.py``, 120 Hz sampling, 6 Hz cutoff): the
filter passes 1 Hz with ``|H|^2 = 1 - 2.0e-5`` and attenuates 30 Hz to ``1.58e-5``, as designed.
Away from the ends (more than about two cutoff periods), speeds and accelerations are the filtered
signal's analytic derivatives to 1e-8 relative. At an end where the true acceleration is not 0,
the odd reflection flips its sign across the end and the filter averages the two sides: the
acceleration there comes out near 0 and the speed about 10 % off (OpenSim's behaviour too).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline
from scipy.signal import butter, lfilter

from limbsim.motion.coordinates import CoordinateKind
from limbsim.motion.motion_file import Motion, MotionError

__all__ = [
    "BUTTERWORTH_ORDER",
    "Kinematics",
    "SPLINE_DEGREE",
    "UNIFORM_STEP_RTOL",
    "butterworth_lowpass",
    "compute_kinematics",
    "natural_quintic_spline",
    "pad_odd",
    "resample_motion",
    "uniform_grid",
]

BUTTERWORTH_ORDER = 3
"""Order of OpenSim's IIR low-pass (``Signal::LowpassIIR``), per pass; two passes make it 6."""

SPLINE_DEGREE = 5
"""Degree of OpenSim's coordinate splines (``GCVSplineSet(5, ...)``)."""

UNIFORM_STEP_RTOL = 1e-2
"""A record counts as uniformly sampled if every step is within this fraction of the mean step:
the filter is designed for the mean step, so the cutoff a stretch of record sees is off by at most
this fraction (1 %). Times printed to 8 decimals at 120 Hz vary by 1e-6 of a step."""

_INITIAL_SAMPLES = BUTTERWORTH_ORDER  # OpenSim copies the first 3 inputs to the outputs per pass


@dataclass(frozen=True, eq=False)
class Kinematics:
    """Coordinates with their speeds and accelerations over time, SI units.

    Attributes:
        time: ``(N,)`` s.
        coordinates: ``(K,)`` coordinate names.
        kinds: ``(K,)`` :class:`~limbsim.motion.coordinates.CoordinateKind` of each.
        q: ``(N, K)`` values, rad or m.
        qdot: ``(N, K)`` speeds, rad/s or m/s.
        qddot: ``(N, K)`` accelerations, rad/s² or m/s².
        lowpass_hz: the cutoff the coordinates were filtered with (``None``: not filtered).
        held: the model's coordinates the motion does not give (see :class:`Motion`).
        source: where the motion came from.
    """

    time: np.ndarray
    coordinates: tuple[str, ...]
    kinds: tuple[CoordinateKind, ...]
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    lowpass_hz: float | None
    held: tuple[str, ...] = ()
    source: str = "arrays"

    def __post_init__(self) -> None:
        time = np.asarray(self.time, dtype=float)
        k = len(self.coordinates)
        for label in ("q", "qdot", "qddot"):
            value = np.asarray(getattr(self, label), dtype=float)
            if time.ndim != 1 or value.shape != (time.size, k):
                raise ValueError(f"Kinematics: {label} has shape {value.shape} for time "
                                 f"{time.shape} and {k} coordinates; expected (N, K) = "
                                 f"({time.size}, {k}).")
            object.__setattr__(self, label, value)
        if len(self.kinds) != k:
            raise ValueError(f"Kinematics: {len(self.kinds)} kinds for {k} coordinates.")
        object.__setattr__(self, "time", time)

    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])


def pad_odd(x: np.ndarray, n: int, *, axis: int = 0) -> np.ndarray:
    """OpenSim's ``Signal::Pad``: ``n`` samples at each end by odd reflection about the end sample.

    ``[2 x0 - x[n], ..., 2 x0 - x[1], x0, ..., x[N-1], 2 x[N-1] - x[N-2], ..., 2 x[N-1] - x[N-1-n]]``

    Args:
        x: the signal, samples along ``axis``.
        n: samples to add at each end, ``0 <= n < N``.

    Returns:
        The padded signal, ``N + 2 n`` samples along ``axis``.
    """
    x = np.asarray(x, dtype=float)
    size = x.shape[axis]
    if not 0 <= n < size:
        raise ValueError(f"Pad of {n} samples for a signal of {size}; it must be in [0, {size - 1}].")
    if n == 0:
        return x.copy()
    x = np.moveaxis(x, axis, 0)
    head = 2.0 * x[0] - x[n:0:-1]
    tail = 2.0 * x[-1] - x[-2:-n - 2:-1]
    return np.moveaxis(np.concatenate([head, x, tail]), 0, axis)


def butterworth_lowpass(x: np.ndarray, *, step_s: float, cutoff_hz: float,
                        axis: int = 0) -> np.ndarray:
    """OpenSim's ``Signal::LowpassIIR``: a 3rd-order Butterworth low-pass, forward then backward.

    Each pass copies its first three samples to the output and filters from the fourth on, with
    the previous outputs equal to the inputs (as OpenSim does); pad the record first
    (:func:`pad_odd`) so that this start-up lies outside the frames used.

    Args:
        x: the signal, uniformly sampled along ``axis`` (at least 4 samples).
        step_s: the sampling step, s.
        cutoff_hz: the cutoff of each pass (the two-pass response is 0.5 there), Hz; below half
            the sampling rate.

    Returns:
        The filtered signal, same shape.

    Raises:
        ValueError: a cutoff not in ``(0, 0.5 / step_s)``, a step not positive, or fewer than 4
            samples.
    """
    if not (np.isfinite(step_s) and step_s > 0.0):
        raise ValueError(f"Sampling step {step_s!r} s; it must be a positive number.")
    nyquist = 0.5 / step_s
    if not (np.isfinite(cutoff_hz) and 0.0 < cutoff_hz < nyquist):
        raise ValueError(f"Low-pass cutoff {cutoff_hz!r} Hz for a record sampled at "
                         f"{1.0 / step_s:.6g} Hz; it must be above 0 and below half the sampling "
                         f"rate ({nyquist:.6g} Hz). Lower the cutoff, or resample the motion at a "
                         f"higher rate first.")
    x = np.moveaxis(np.asarray(x, dtype=float), axis, 0)
    if x.shape[0] < _INITIAL_SAMPLES + 1:
        raise ValueError(f"{x.shape[0]} samples; the low-pass filter needs at least "
                         f"{_INITIAL_SAMPLES + 1}.")
    b, a = _butter(float(cutoff_hz / nyquist))
    once = _one_pass(b, a, x)
    twice = _one_pass(b, a, once[::-1])[::-1]
    return np.moveaxis(twice, 0, axis).copy()


@functools.lru_cache(maxsize=64)
def _butter(normalized_cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.butter(3, normalized_cutoff)``, designed once per cutoff (read-only)."""
    b, a = butter(BUTTERWORTH_ORDER, normalized_cutoff)
    b, a = b / a[0], a / a[0]
    b.flags.writeable = False
    a.flags.writeable = False
    return b, a


def _one_pass(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """One forward pass of Signal::LowpassIIR's recursion, along axis 0, every column at once.

    The filter's state at the fourth sample is ``scipy.signal.lfiltic``'s from the three
    samples before it (inputs and outputs equal there), written out over all the columns.
    """
    m = _INITIAL_SAMPLES
    y = np.empty_like(x)
    y[:m] = x[:m]
    flat = x.reshape(x.shape[0], -1)
    out = y.reshape(y.shape[0], -1)
    past = flat[m - 1::-1]  # newest first; the past outputs equal the past inputs
    order = max(b.size, a.size) - 1
    zi = np.zeros((order, flat.shape[1]))
    for i in range(b.size - 1):
        zi[i] += b[i + 1:] @ past[:b.size - 1 - i]
    for i in range(a.size - 1):
        zi[i] -= a[i + 1:] @ past[:a.size - 1 - i]
    out[m:], _ = lfilter(b, a, flat[m:], axis=0, zi=zi)
    return y


def natural_quintic_spline(time: np.ndarray, values: np.ndarray) -> BSpline:
    """The quintic spline through ``(time, values)`` with natural ends (OpenSim's GCVSplineSet(5)).

    Third and fourth derivatives are 0 at both ends; the knots are the sample times. This is the
    limit of Woltring's smoothing spline as its error variance goes to 0, which is what
    ``GCVSplineSet(5, storage)`` fits (``SplineFitter::fitFromErrorVariance(5, x, y, 0)``).

    Args:
        time: ``(N,)`` strictly increasing, ``N >= 6``.
        values: ``(N, ...)``.

    Returns:
        A ``scipy.interpolate.BSpline``; ``spline(t, nu)`` is its ``nu``-th derivative.
    """
    t = np.asarray(time, dtype=float)
    if t.size < SPLINE_DEGREE + 1:
        raise ValueError(f"{t.size} samples; a quintic spline needs at least {SPLINE_DEGREE + 1}.")
    y = np.asarray(values, dtype=float)
    zero = np.zeros(y.shape[1:])  # one 0 per column: a scalar only fits one or two columns
    natural = [(3, zero), (4, zero)]
    return make_interp_spline(t, y, k=SPLINE_DEGREE, bc_type=(natural, natural), axis=0)


def uniform_grid(start_s: float, stop_s: float, rate_hz: float) -> np.ndarray:
    """``start_s + k / rate_hz`` for ``k = 0, 1, ...`` up to ``stop_s`` (within 1e-9 of a step)."""
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"Rate {rate_hz!r} Hz; it must be a positive number.")
    count = int(np.floor((stop_s - start_s) * rate_hz + 1e-9)) + 1
    return start_s + np.arange(count) / rate_hz


def _mean_uniform_step(time: np.ndarray, source: str) -> float:
    step = np.diff(time)
    mean = (time[-1] - time[0]) / (time.size - 1)
    worst = int(np.argmax(np.abs(step - mean)))
    if abs(step[worst] - mean) > UNIFORM_STEP_RTOL * mean:
        raise MotionError(
            f"{source}: the step before frame {worst + 1} (t = {time[worst + 1]:.9g} s) is "
            f"{step[worst]:.6g} s, the mean step {mean:.6g} s; the low-pass filter needs uniform "
            f"sampling (steps within {UNIFORM_STEP_RTOL:.0%} of the mean). Resample first: "
            f"resample_motion(motion, rate_hz=...).")
    return float(mean)


def compute_kinematics(motion: Motion, *, lowpass_hz: float | None = None,
                       rate_hz: float | None = None) -> Kinematics:
    """Speeds and accelerations of a motion, optionally low-pass filtered first, as OpenSim does.

    With ``lowpass_hz``: pad ``N // 2`` frames at each end by odd reflection, filter with the
    two-pass 3rd-order Butterworth at the mean step, fit a natural quintic interpolating spline
    over the padded record. Without: the spline runs through the frames themselves. ``q``,
    ``qdot`` and ``qddot`` are the spline and its derivatives at the frames' times, or on a new
    uniform grid from the first frame at ``rate_hz``.

    Args:
        motion: the recorded motion (at least 6 frames).
        lowpass_hz: the cutoff (OpenSim's ``lowpass_cutoff_frequency_for_coordinates``; 6 Hz in
            its Arm26 example), or ``None`` not to filter.
        rate_hz: evaluate on ``t0 + k / rate_hz`` up to the last frame instead of at the frames.

    Raises:
        MotionError: filtering asked for a record that is not uniformly sampled.
        ValueError: a cutoff not below half the sampling rate, too few frames, a bad rate.
    """
    t = np.asarray(motion.time, dtype=float)
    q = np.asarray(motion.q, dtype=float)
    if t.size < SPLINE_DEGREE + 1:
        raise ValueError(f"{motion.source}: {t.size} frames; speeds and accelerations need at "
                         f"least {SPLINE_DEGREE + 1} (a quintic spline).")
    if lowpass_hz is not None:
        step = _mean_uniform_step(t, motion.source)
        pad = t.size // 2
        t_fit = pad_odd(t, pad)
        q_fit = butterworth_lowpass(pad_odd(q, pad), step_s=step, cutoff_hz=float(lowpass_hz))
    else:
        t_fit, q_fit = t, q
    spline = natural_quintic_spline(t_fit, q_fit)
    times = t if rate_hz is None else uniform_grid(float(t[0]), float(t[-1]), float(rate_hz))
    return Kinematics(time=times.copy(), coordinates=motion.coordinates, kinds=motion.kinds,
                      q=spline(times), qdot=spline(times, 1), qddot=spline(times, 2),
                      lowpass_hz=None if lowpass_hz is None else float(lowpass_hz),
                      held=motion.held, source=motion.source)


def resample_motion(motion: Motion, *, rate_hz: float) -> Motion:
    """The motion on a uniform grid ``t0 + k / rate_hz`` (up to the last frame).

    The values come from the natural quintic spline through the frames, as OpenSim's
    ``Storage::resample`` interpolates (a GCV quintic of error variance 0). A spline can overshoot
    between frames, so the result is not checked against the joints' ranges again.
    """
    t = np.asarray(motion.time, dtype=float)
    if t.size < SPLINE_DEGREE + 1:
        raise ValueError(f"{motion.source}: {t.size} frames; resampling needs at least "
                         f"{SPLINE_DEGREE + 1} (a quintic spline).")
    times = uniform_grid(float(t[0]), float(t[-1]), float(rate_hz))
    spline = natural_quintic_spline(t, motion.q)
    return Motion(time=times, coordinates=motion.coordinates, q=spline(times), kinds=motion.kinds,
                  held=motion.held, source=f"{motion.source} resampled at {rate_hz:g} Hz")
