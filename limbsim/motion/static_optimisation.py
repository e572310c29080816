"""Static optimisation over a recorded motion: kinematics, inverse dynamics and force sharing per frame.

:func:`solve_motion` does what OpenSim's StaticOptimization analysis does, on a MuJoCo model:

1. **kinematics** (:func:`~limbsim.motion.kinematics.compute_kinematics`): OpenSim's low-pass and
   quintic-spline speeds and accelerations;
2. **inverse dynamics** (:func:`~limbsim.motion.inverse_dynamics.compute_inverse_dynamics`):
   ``tau = qfrc_inverse - J^T f_ext`` per frame, the generalized force the muscles (and reserve
   actuators) must supply, positive in the direction that increases the coordinate; in the same
   pass each muscle's MTU length ``L`` (``actuator_length``, a rigid tendon), velocity ``V``
   (``actuator_velocity``, positive lengthening) and moment arm ``r = -dL/dq`` (N·m per N of
   tension; positive where tension increases the coordinate);
3. **force sharing** per frame: tensions ``F = b + a F_a`` with ``F_a = F0 FL(L) FV(V)`` the force
   per activation (MuJoCo's curves with their force-velocity factor, :mod:`limbsim.motion.
   muscle_velocity`; on the paper arm its own curve sets, ``curves=``, whose ``F_v = 1``) and
   ``b`` the passive force ``F_PE(L)`` or 0, such that
   ``sum_k r_jk F_k + R_j u_j = tau_j`` at every balanced coordinate ``j`` (``u_j`` the activation
   of coordinate ``j``'s reserve actuator of optimal force ``R_j``, if any), minimising the
   objective within the bounds ``a_min <= a <= 1``.

**Objectives** (:class:`~limbsim.sharing.Objective`), each with reserves as OpenSim adds them
(``+ c_ref sum_j |u_j|^p``, ``c_ref`` the mean muscle weight, so that a reserve costs what an
average muscle costs at the same activation; for ``SUM_ACTIVATION_POWER`` ``c_ref = 1``, OpenSim's
``sum a^p + sum u^p``):

* ``SUM_ACTIVATION_POWER``: ``sum a_k^p``, ``p = activation_exponent`` (> 1);
* ``SUM_SQUARED_FORCE`` (F01) ``sum F^2``; ``SUM_SQUARED_NORMALIZED_FORCE`` (F03) ``sum (F/F0)^2``;
  ``SUM_CUBED_STRESS`` (F02) ``sum (F/PCSA)^3`` with ``PCSA = F0 / 35 N/cm²`` for every muscle;
* ``MIN_MAX_NORMALIZED_FORCE``: ``max F/F0``, a linear programme per frame (no reserves).

The smooth ones are solved by the dual Newton method of :mod:`limbsim.motion.frame_sharing`,
one compiled call over all frames, each frame starting from the previous frame's dual (its
active set); a frame it does not solve goes to a linear programme (is the torque within reach?)
and then to a cvxpy problem.

**Presets** (``like=``): see :data:`PRESETS`. ``like="opensim"`` is OpenSim's StaticOptimization
(with its default ``use_muscle_physiology``): the force per activation is the active force-length
times force-velocity at activation 1 with a rigid tendon, the passive force is left out of the
muscle's force (``b = 0``), ``0.01 <= a <= 1``, ``sum a^p``. The default (``like=None``) keeps
the passive force in the muscle's force, ``0 <= a <= 1``, as limbsim's posture solver does
(a stretched muscle pulls whatever its activation; leaving that out makes the muscles pay in
activation for a torque the passive tissue already supplies, or ignores a torque it adds). Any
of the preset's settings can be given explicitly (``min_activation=``, ``passive_force=``,
``force_velocity=``).

**Infeasible frames.** Without reserves, a frame the muscles cannot hold within their bounds is
``Status.INFEASIBLE``: its forces and activations are NaN, ``torque_short_Nm`` is ``tau - sum r F``
at the force within bounds that comes closest (a linear programme minimising the L1 shortfall),
and the message names the coordinates and the N·m short. The other frames are solved as usual.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
import scipy.optimize

from limbsim.model.model import Model
from limbsim.model.registry import curve_provider
from limbsim.muscles.muscle_model import SPECIFIC_TENSION_PA  # F02's PCSA = F0 / SPECIFIC_TENSION_PA
from limbsim.motion.coordinates import ModelCoordinates, nearest_names
from limbsim.motion.external_loads import ExternalLoad
from limbsim.motion.frame_sharing import CONVERGED, solve_frames
from limbsim.motion.inverse_dynamics import InverseDynamics, motion_pass
from limbsim.motion.kinematics import Kinematics, compute_kinematics
from limbsim.motion.motion_file import Motion, read_motion
from limbsim.motion.muscle_velocity import MujocoMuscleParameters, active_force_N, passive_force_N
from limbsim.sharing import INFEASIBILITY_TOL_NM, Objective, Status
from limbsim.model.joint_equality import polycoef_slope
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.motion.motion_reactions import motion_reactions, reaction_variables

__all__ = ["MotionSolution", "PRESETS", "SharingSettings", "solve_motion"]

OPENSIM_MIN_ACTIVATION = 0.01
"""OpenSim 4.6's lower bound on a muscle's activation in static optimisation."""

EQUILIBRIUM_CHECK_NM = 1e-6
"""N·m: a solved frame whose ``|sum r F + R u - tau|`` exceeds this is not reported OPTIMAL."""


@dataclass(frozen=True)
class SharingSettings:
    """What the force sharing of every frame uses (module docstring).

    Attributes:
        objective: the objective.
        activation_exponent: ``p`` of ``sum a^p`` (and of the reserves' term).
        min_activation: the lower bound of every muscle's activation.
        passive_force: whether a muscle's tension includes its passive force ``F_PE(L)``.
        force_velocity: whether the force per activation includes MuJoCo's ``FV(V)``.
        like: the preset these came from (``None``: limbsim's defaults).
        curves: the muscle curves: ``"mujoco"`` (the model's own, with force-velocity), or the
            paper arm's ``"paper"`` / ``"millard"`` sets (no force-velocity: ``F_v = 1``).
    """

    objective: Objective = Objective.SUM_ACTIVATION_POWER
    activation_exponent: float = 2.0
    min_activation: float = 0.0
    passive_force: bool = True
    force_velocity: bool = True
    like: str | None = None
    curves: str = "mujoco"


PRESETS: Mapping[str | None, SharingSettings] = {
    None: SharingSettings(),
    "opensim": SharingSettings(min_activation=OPENSIM_MIN_ACTIVATION, passive_force=False,
                               like="opensim"),
}
"""``like=`` presets: ``None`` (limbsim: passive force in the muscle's force, ``a >= 0``) and
``"opensim"`` (OpenSim's StaticOptimization: no passive force, ``a >= 0.01``)."""


class _Code(enum.IntEnum):
    OPTIMAL = 0
    INFEASIBLE = 1
    FAILED = 2


@dataclass(frozen=True, eq=False)
class MotionSolution:
    """Static optimisation of a motion, frame by frame; SI units, shapes in ``N`` frames, ``K``
    muscles, ``C`` coordinates (all of the model's, joint order).

    Attributes (the names of :meth:`to_dataset`'s variables in brackets):
        time: ``(N,)`` s [``time``].
        muscles: ``(K,)`` muscle (actuator) names [``muscle``].
        coordinates: ``(C,)`` coordinate (joint) names [``coordinate``].
        balanced: the coordinates the muscles balance (the others are held by the world).
        coordinate_units: ``(C,)`` ``"rad"`` or ``"m"``.
        activation: ``(N, K)`` [``activation``, 1] NaN where the frame is not solved.
        force_N: ``(N, K)`` tension [``force``, N], positive pulling, ``passive + activation *
            force_per_activation``.
        force_per_activation_N: ``(N, K)`` ``F0 FL(L) FV(V)`` (MuJoCo's curves; the paper arm's
            sets: ``F_CE(L)``) [``force_per_activation``, N].
        passive_force_N: ``(N, K)`` the part of ``force_N`` that is passive
            [``passive_force``, N] (0 everywhere with ``passive_force=False``).
        mtu_length_m: ``(N, K)`` [``mtu_length``, m].
        mtu_velocity_m_s: ``(N, K)`` positive lengthening [``mtu_velocity``, m/s].
        moment_arm_m: ``(N, C, K)`` ``-dL/dq`` [``moment_arm``, m (N·m/N) or 1 (N/N)].
        q, qdot, qddot: ``(N, C)`` [``q``, ``qdot``, ``qddot``: rad or m, /s, /s²].
        id_torque: ``(N, C)`` inverse dynamics' generalized force [``id_torque``, N·m or N].
        reserve_torque: ``(N, C)`` what the reserve actuators supply [``reserve_torque``]; 0
            without a reserve.
        torque_short: ``(N, C)`` for an INFEASIBLE frame, ``tau`` minus the most the muscles can
            supply towards it [``torque_short``]; 0 elsewhere.
        residual: ``(N, C)`` ``sum r F + reserve - tau`` at balanced coordinates [``residual``].
        status: ``(N,)`` :class:`~limbsim.sharing.Status` per frame [``status``, its value].
        messages: ``(N,)`` one sentence per frame ('' when optimal).
        objective_value: ``(N,)`` the objective at the optimum [``objective``].
        iterations: ``(N,)`` Newton steps (0 for a frame solved otherwise) [``iterations``].
        solver: ``(N,)`` what solved each frame: ``"dual_newton"``, ``"cvxpy"``, ``"highs"``.
        settings: the :class:`SharingSettings` used.
        reserves: coordinate -> optimal force of its reserve actuator (N·m or N).
        lowpass_hz: the kinematics' cutoff (None: unfiltered).
        timings: seconds spent in ``kinematics``, ``inverse_dynamics``, ``sharing`` (and
            ``reactions``).
        reactions: with ``reactions=True``, the :class:`~limbsim.statics.joint_reactions.JointReactions`
            of every frame (``(N, J, 3)`` arrays, NaN where the frame is not solved; :mod:`limbsim.
            motion.motion_reactions`) [``joint_reaction_force_N``, ``joint_reaction_moment_Nm``
            over ``(time, joint, xyz)``, child body's frame, and their ``_world`` twins]; else
            None.
    """

    time: np.ndarray
    muscles: tuple[str, ...]
    coordinates: tuple[str, ...]
    balanced: tuple[str, ...]
    coordinate_units: tuple[str, ...]
    activation: np.ndarray
    force_N: np.ndarray
    force_per_activation_N: np.ndarray
    passive_force_N: np.ndarray
    mtu_length_m: np.ndarray
    mtu_velocity_m_s: np.ndarray
    moment_arm_m: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    id_torque: np.ndarray
    reserve_torque: np.ndarray
    torque_short: np.ndarray
    residual: np.ndarray
    status: tuple[Status, ...]
    messages: tuple[str, ...]
    objective_value: np.ndarray
    iterations: np.ndarray
    solver: tuple[str, ...]
    settings: SharingSettings
    reserves: Mapping[str, float] = field(default_factory=dict)
    lowpass_hz: float | None = None
    timings: Mapping[str, float] = field(default_factory=dict)
    reactions: Any = None

    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])

    @property
    def success(self) -> np.ndarray:
        """``(N,)`` True where the frame is OPTIMAL."""
        return np.array([s is Status.OPTIMAL for s in self.status], dtype=bool)

    def muscle(self, name: str) -> int:
        """The column of muscle ``name``."""
        if name not in self.muscles:
            raise KeyError(f"No muscle {name!r}{nearest_names(name, self.muscles)}; the muscles "
                           f"are {', '.join(self.muscles)}.")
        return self.muscles.index(name)

    def coordinate(self, name: str) -> int:
        """The column of coordinate ``name``."""
        if name not in self.coordinates:
            raise KeyError(f"No coordinate {name!r}{nearest_names(name, self.coordinates)}; the "
                           f"coordinates are {', '.join(self.coordinates)}.")
        return self.coordinates.index(name)

    def to_dataset(self) -> Any:
        """A labelled ``xarray.Dataset``: dims ``time``, ``muscle``, ``coordinate``; the
        variables named in the class docstring, each with ``units`` and ``long_name`` attrs.

        Coordinate-wise variables mix units when the model has rotational and translational
        coordinates: their ``units`` attr then says so, and ``coordinate_unit`` (over
        ``coordinate``) gives each one's unit.
        """
        import xarray as xr

        units = set(self.coordinate_units)
        rot = units == {"rad"}
        q_units = "rad" if rot else ("m" if units == {"m"} else "rad or m (see coordinate_unit)")
        f_units = "N m" if rot else ("N" if units == {"m"} else "N m or N (see coordinate_unit)")

        def tm(values: np.ndarray, unit: str, long: str) -> Any:
            return (("time", "muscle"), values, {"units": unit, "long_name": long})

        def tc(values: np.ndarray, unit: str, long: str) -> Any:
            return (("time", "coordinate"), values, {"units": unit, "long_name": long})

        per_s = q_units if q_units.startswith("rad or") else f"{q_units}/s"
        per_s2 = q_units if q_units.startswith("rad or") else f"{q_units}/s^2"
        data = {
            "activation": tm(self.activation, "1", "muscle activation"),
            "force": tm(self.force_N, "N", "muscle tension (positive pulling)"),
            "force_per_activation": tm(self.force_per_activation_N, "N",
                                       "active force at activation 1 (F0 FL FV)"),
            "passive_force": tm(self.passive_force_N, "N", "passive part of the tension"),
            "mtu_length": tm(self.mtu_length_m, "m", "muscle-tendon unit length"),
            "mtu_velocity": tm(self.mtu_velocity_m_s, "m/s",
                               "muscle-tendon unit velocity (positive lengthening)"),
            "moment_arm": (("time", "coordinate", "muscle"), self.moment_arm_m,
                           {"units": "m" if rot else "m or 1", "long_name": "-dL/dq"}),
            "q": tc(self.q, q_units, "coordinate value"),
            "qdot": tc(self.qdot, per_s, "coordinate speed"),
            "qddot": tc(self.qddot, per_s2, "coordinate acceleration"),
            "id_torque": tc(self.id_torque, f_units, "inverse dynamics generalized force"),
            "reserve_torque": tc(self.reserve_torque, f_units, "reserve actuators' torque"),
            "torque_short": tc(self.torque_short, f_units,
                               "torque the muscles cannot supply (infeasible frames)"),
            "residual": tc(self.residual, f_units, "sum r F + reserve - id_torque"),
            "status": (("time",), np.array([s.value for s in self.status]),
                       {"long_name": "force-sharing status per frame"}),
            "message": (("time",), np.array(self.messages, dtype=object),
                        {"long_name": "why a frame is not optimal"}),
            "objective": (("time",), self.objective_value,
                          {"units": self.settings.objective.units,
                           "long_name": self.settings.objective.value}),
            "iterations": (("time",), self.iterations, {"long_name": "Newton steps"}),
            "solver": (("time",), np.array(self.solver), {"long_name": "what solved the frame"}),
            "coordinate_unit": (("coordinate",), np.array(self.coordinate_units),
                                {"long_name": "unit of each coordinate"}),
            "balanced": (("coordinate",), np.array([c in self.balanced for c in self.coordinates]),
                         {"long_name": "balanced by the muscles"}),
            "reserve_optimal_force": (("coordinate",),
                                      np.array([self.reserves.get(c, 0.0)
                                                for c in self.coordinates]),
                                      {"units": f_units,
                                       "long_name": "reserve actuator optimal force (0: none)"}),
        }
        attrs = {
            "objective": self.settings.objective.value,
            "activation_exponent": self.settings.activation_exponent,
            "min_activation": self.settings.min_activation,
            "passive_force": int(self.settings.passive_force),
            "force_velocity": int(self.settings.force_velocity),
            "like": self.settings.like or "limbsim",
            "curves": self.settings.curves,
            "lowpass_hz": -1.0 if self.lowpass_hz is None else self.lowpass_hz,
        }
        coords = {"time": ("time", self.time, {"units": "s"}), "muscle": list(self.muscles),
                  "coordinate": list(self.coordinates)}
        if self.reactions is not None:
            extra = reaction_variables(self.reactions)
            data.update(extra["data"])
            coords.update(extra["coords"])
        return xr.Dataset(data, coords=coords, attrs=attrs)


def solve_motion(model: Any, motion: Motion | Kinematics | str | os.PathLike, *,
                 loads: Sequence[ExternalLoad] = (), lowpass_hz: float | None = None,
                 objective: Objective | str | None = None, activation_exponent: float = 2.0,
                 like: str | None = None, reserves: Mapping[str, float] | None = None,
                 balanced: Sequence[str] | None = None, held: Mapping[str, float] | None = None,
                 min_activation: float | None = None, passive_force: bool | None = None,
                 force_velocity: bool | None = None, rate_hz: float | None = None,
                 curves: str | None = None, warm_start: bool = True,
                 reactions: bool = False) -> MotionSolution:
    """Static optimisation over a motion (module docstring).

    Args:
        model: a ``mujoco.MjModel``, a :class:`~limbsim.model.model.Model`,
            or what :func:`~limbsim.model.musculoskeletal.load_musculoskeletal` loads (an MJCF path, a
            model name). Its muscles are its actuators with MuJoCo's muscle gain.
        motion: a :class:`~limbsim.motion.motion_file.Motion`, a file
            :func:`~limbsim.motion.motion_file.read_motion` reads, or ready
            :class:`~limbsim.motion.kinematics.Kinematics` (then ``lowpass_hz`` and ``rate_hz``
            must be None).
        loads: external loads (:class:`~limbsim.motion.external_loads.ExternalLoad`).
        lowpass_hz: OpenSim's low-pass of the coordinates (None: unfiltered).
        objective: an :class:`~limbsim.sharing.Objective` or its name (default ``sum a^p``).
        activation_exponent: ``p`` (> 1) of ``sum a^p`` and of the reserves' term.
        like: a preset of :data:`PRESETS` (``None`` or ``"opensim"``).
        reserves: coordinate -> optimal force (N·m or N, > 0) of a reserve actuator on it.
        balanced: the coordinates the muscles balance (default: the Model's, else
            every coordinate that no joint equality drives).
        held: rad or m at which to hold coordinates the motion does not give (default qpos0).
        min_activation, passive_force, force_velocity: override the preset's.
        rate_hz: evaluate the kinematics on a uniform grid at this rate.
        curves: ``"mujoco"`` (the default for a MuJoCo model: MuJoCo's curves with force-velocity);
            for the paper arm (:func:`limbsim.load_model`, default ``"paper"``) also ``"paper"``
            or ``"millard"``, its curve sets without force-velocity (``F_v = 1``).
        warm_start: start each frame's dual Newton from the previous frame's dual.
        reactions: also compute every frame's joint reactions from its muscle forces, the loads
            and the motion's speeds and accelerations (:mod:`limbsim.motion.motion_reactions`;
            needs muscles on spatial tendons).

    Returns:
        :class:`MotionSolution`.

    Raises:
        ValueError: an unknown preset, objective, coordinate or reserve; a bad exponent, bound or
            optimal force; a model without muscles; reserves with the min-max objective.
    """
    settings = _settings(like, objective, activation_exponent, min_activation, passive_force,
                         force_velocity)
    mj, default_balanced, muscle_ids, curve_set, curve_name = _model_parts(model, curves)
    if curve_set is not None:
        if force_velocity:
            raise ValueError(f"The {curve_name!r} curves have no force-velocity relation (F_v = "
                             f"1); drop force_velocity=True or use curves='mujoco'.")
        settings = dataclasses.replace(settings, force_velocity=False, curves=curve_name)
    coordinates = ModelCoordinates(mj)
    if muscle_ids.size == 0:
        raise ValueError("The model has no muscle (no actuator with MuJoCo's muscle gain, "
                         "<muscle> in MJCF); static optimisation shares torque among muscles.")
    params = MujocoMuscleParameters(mj, muscle_ids)
    muscle_names = tuple(mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, int(a)) or f"actuator {a}"
                         for a in muscle_ids)
    independent = [n for n in coordinates.names if n not in {f.follower for f in coordinates.followers}]
    chosen = _balanced(balanced if balanced is not None else default_balanced, independent,
                       coordinates.names)
    reserve_map = _reserves(reserves, chosen, coordinates.names)
    if reserve_map and settings.objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        raise ValueError("Reserves with the min-max objective are not supported (its value is "
                         "one muscle's F/F0, with no term to charge a reserve); use a smooth "
                         "objective or no reserves.")

    t0 = _time.perf_counter()
    kin = _kinematics(motion, mj, lowpass_hz, rate_hz)
    t1 = _time.perf_counter()
    passed = motion_pass(mj, kin, loads=loads, held=held, actuators=muscle_ids)
    inverse, lengths, velocities, arms = (passed.inverse, passed.lengths_m,
                                          passed.velocities_m_s, passed.moment_arms_m)
    t2 = _time.perf_counter()
    solution = _share(settings, params, muscle_names, coordinates, chosen, reserve_map, kin,
                      inverse, lengths, velocities, arms, warm_start, curve_set)
    t3 = _time.perf_counter()
    timings = {"kinematics": t1 - t0, "inverse_dynamics": t2 - t1, "sharing": t3 - t2}
    found = None
    if reactions:
        found = motion_reactions(mj, coordinates, time=solution["time"], q=inverse.q,
                                 qdot=inverse.qdot, qddot=inverse.qddot,
                                 force_N=solution["force_N"], muscles=muscle_names, loads=loads)
        timings["reactions"] = _time.perf_counter() - t3
    return MotionSolution(**solution, reserves=reserve_map, timings=timings,
                          lowpass_hz=kin.lowpass_hz, reactions=found)


# --------------------------------------------------------------------------- checks and inputs

def _settings(like: str | None, objective: Objective | str | None, exponent: float,
              min_activation: float | None, passive: bool | None,
              velocity: bool | None) -> SharingSettings:
    key = like.strip().lower() if isinstance(like, str) else like
    if key not in PRESETS:
        raise ValueError(f"Unknown preset like={like!r}; choose one of "
                         f"{', '.join(repr(p) for p in PRESETS)}.")
    base = PRESETS[key]
    p = float(exponent)
    if not (math.isfinite(p) and p > 1.0):
        raise ValueError(f"activation_exponent {exponent!r} must be a number > 1 (the objective "
                         f"sum a^p must be strictly convex); OpenSim's default is 2.")
    lo = base.min_activation if min_activation is None else float(min_activation)
    if not (0.0 <= lo < 1.0):
        raise ValueError(f"min_activation {min_activation!r} must be in [0, 1) (OpenSim uses "
                         f"{OPENSIM_MIN_ACTIVATION}).")
    return SharingSettings(
        objective=base.objective if objective is None else Objective.parse(objective),
        activation_exponent=p, min_activation=lo,
        passive_force=base.passive_force if passive is None else bool(passive),
        force_velocity=base.force_velocity if velocity is None else bool(velocity),
        like=base.like)


def _model_parts(model: Any, curves: str | None
                 ) -> tuple[mujoco.MjModel, Sequence[str] | None, np.ndarray, Any, str]:
    """``(MjModel, default balanced, muscle actuator ids, curve set or None, curves' name)``."""
    if isinstance(model, Model) and model.package is not None:  # a model package's arm (the paper's): its own curves
        provider = curve_provider("paper" if curves is None else curves)
        mj = model.mj_model
        ids = np.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                        for n in model.muscle_names], dtype=int)
        curve_set = None if provider.name == "mujoco" else provider.build(model, None)
        return mj, model.default_balanced, ids, curve_set, provider.name
    if curves is not None and str(curves).strip().lower() != "mujoco":
        raise ValueError(f"curves={curves!r}: a MuJoCo model's muscles use MuJoCo's curves "
                         f"('mujoco'); the 'paper' and 'millard' sets belong to the paper arm "
                         f"(limbsim.load_model()).")
    balanced = None
    if not isinstance(model, mujoco.MjModel):
        if not isinstance(model, Model):
            model = load_musculoskeletal(model)
        model, balanced = model.mj_model, model.balanced
    ids = np.flatnonzero(np.asarray(model.actuator_gaintype) == int(mujoco.mjtGain.mjGAIN_MUSCLE))
    return model, balanced, ids, None, "mujoco"


def _balanced(names: Sequence[str] | None, independent: Sequence[str],
              every: Sequence[str]) -> tuple[str, ...]:
    if names is None:
        return tuple(independent)
    chosen = []
    for name in names:
        if name not in independent:
            why = ("is driven by a joint equality: balance its leader"
                   if name in every else f"is not a coordinate{nearest_names(name, every)}")
            raise ValueError(f"Balanced coordinate {name!r} {why}; the independent coordinates "
                             f"are {', '.join(independent)}.")
        if name in chosen:
            raise ValueError(f"Balanced coordinate {name!r} is given twice; give each once.")
        chosen.append(name)
    if not chosen:
        raise ValueError("balanced is empty; name at least one coordinate the muscles balance.")
    return tuple(chosen)


def _reserves(reserves: Mapping[str, float] | None, balanced: Sequence[str],
              every: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, value in (reserves or {}).items():
        if name not in balanced:
            where = (f"is not balanced (balanced: {', '.join(balanced)})" if name in every
                     else f"is not a coordinate{nearest_names(name, every)}")
            raise ValueError(f"Reserve on {name!r}: the coordinate {where}; a reserve actuator "
                             f"helps the muscles at a balanced coordinate.")
        optimal = float(value)
        if not (math.isfinite(optimal) and optimal > 0.0):
            raise ValueError(f"Reserve on {name!r}: optimal force {value!r} must be a positive "
                             f"number (N·m for a hinge, N for a slide), e.g. 1.0.")
        out[name] = optimal
    return out


def _kinematics(motion: Any, model: mujoco.MjModel, lowpass_hz: float | None,
                rate_hz: float | None) -> Kinematics:
    if isinstance(motion, Kinematics):
        if lowpass_hz is not None or rate_hz is not None:
            raise ValueError("motion is already Kinematics (filtered and differentiated): pass "
                             "lowpass_hz and rate_hz to compute_kinematics, or pass the Motion.")
        return motion
    if isinstance(motion, (str, os.PathLike)):
        motion = read_motion(motion, model)
    if not isinstance(motion, Motion):
        raise TypeError(f"motion must be a Motion, Kinematics or a path; got "
                        f"{type(motion).__name__}.")
    return compute_kinematics(motion, lowpass_hz=lowpass_hz, rate_hz=rate_hz)


def _coupling(coordinates: ModelCoordinates, q: np.ndarray, columns: Sequence[str]) -> np.ndarray:
    """``(N, C, Z)`` ``dq/dz``: the chain rule through the joint equalities, ``z`` = ``columns``."""
    n = q.shape[0]
    t = np.zeros((n, len(coordinates), len(columns)))
    for z, name in enumerate(columns):
        t[:, coordinates.index(name), z] = 1.0
    for f in coordinates.followers:  # leaders first
        i = coordinates.index(f.follower)
        t[:, i] = 0.0
        if f.leader is None:
            continue
        lead = coordinates.index(f.leader)
        slope = polycoef_slope(f.coefficients, q[:, lead] - coordinates.qpos0[lead])
        t[:, i] = slope[:, None] * t[:, lead]
    return t


# --------------------------------------------------------------------------- the sharing

def _share(settings: SharingSettings, params: MujocoMuscleParameters, muscle_names: tuple[str, ...],
           coordinates: ModelCoordinates, balanced: tuple[str, ...], reserves: dict[str, float],
           kin: Kinematics, inverse: InverseDynamics, lengths: np.ndarray, velocities: np.ndarray,
           arms: np.ndarray, warm: bool, curve_set: Any = None) -> dict[str, Any]:
    n, k = lengths.shape
    c_all = len(coordinates)
    independent = [nm for nm in coordinates.names
                   if nm not in {f.follower for f in coordinates.followers}]
    T = _coupling(coordinates, inverse.q, independent)
    cols = np.array([independent.index(b) for b in balanced], dtype=int)
    Tb = T[:, :, cols]  # (N, C, J)
    A = np.einsum("ncj,nck->njk", Tb, arms)  # moment arms about the balanced coordinates
    tau = np.einsum("ncj,nc->nj", Tb, inverse.tau)
    j = len(balanced)
    units = [coordinates.kind(b).force_unit for b in balanced]
    if curve_set is None:  # MuJoCo's curves
        per_activation = active_force_N(params, lengths,
                                        velocities if settings.force_velocity else None)
        passive = passive_force_N(params, lengths)
    else:  # the paper arm's sets: F_CE(L), F_PE(L), F_v = 1
        _, per_activation, passive, _ = curve_set.at(lengths)
        per_activation, passive = np.asarray(per_activation), np.asarray(passive)
    if not settings.passive_force:
        passive = np.zeros((n, k))
    lower_F = passive + settings.min_activation * per_activation
    upper_F = passive + per_activation
    fmax = params.fmax_N

    objective = settings.objective
    p = settings.activation_exponent
    if objective is Objective.SUM_ACTIVATION_POWER:
        scale, offset, weight = per_activation, passive, np.ones(k)
        lo, hi = np.full((n, k), settings.min_activation), np.ones((n, k))
        c_ref = 1.0
    else:
        scale, offset = np.broadcast_to(fmax, (n, k)), np.zeros((n, k))
        lo, hi = lower_F / fmax, upper_F / fmax
        if objective is Objective.SUM_SQUARED_FORCE:
            weight, p = fmax ** 2, 2.0
        elif objective is Objective.SUM_CUBED_STRESS:
            weight, p = np.full(k, SPECIFIC_TENSION_PA ** 3), 3.0
        else:  # F03 and the min-max LP
            weight, p = np.ones(k), 2.0
        c_ref = float(np.mean(weight))
    reserve_cols = [balanced.index(r) for r in reserves]
    optimal = np.array(list(reserves.values()), dtype=float)
    m = len(reserve_cols)
    At = np.zeros((n, j, k + m))
    At[:, :, :k] = A * scale[:, None, :]
    for i, (row, r_opt) in enumerate(zip(reserve_cols, optimal)):
        At[:, row, k + i] = r_opt
    rhs = tau - np.einsum("njk,nk->nj", A, offset)
    LO = np.concatenate([lo, np.full((n, m), -np.inf)], axis=1)
    HI = np.concatenate([hi, np.full((n, m), np.inf)], axis=1)
    cw = np.concatenate([weight / c_ref, np.ones(m)])

    code = np.full(n, _Code.FAILED, dtype=int)
    y = np.full((n, k + m), np.nan)
    iterations = np.zeros(n, dtype=int)
    solver = ["dual_newton"] * n
    short = np.zeros((n, j))
    messages = [""] * n
    if objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        solver = ["highs"] * n
        for f in range(n):
            y[f, :k], code[f], messages[f], short[f] = _min_max(At[f, :, :k], rhs[f], lo[f], hi[f],
                                                                balanced)
    else:
        ys, _, its, outcome = solve_frames(np.ascontiguousarray(At), np.ascontiguousarray(rhs),
                                           np.ascontiguousarray(LO), np.ascontiguousarray(HI),
                                           cw, float(p), bool(warm))
        iterations[:] = its
        converged = outcome == CONVERGED
        y[converged] = ys[converged]
        code[converged] = _Code.OPTIMAL
        for f in np.flatnonzero(~converged):
            gap = _l1_shortfall(At[f], rhs[f], LO[f], HI[f])
            if gap is not None and np.abs(gap).sum() > INFEASIBILITY_TOL_NM:
                code[f], short[f] = _Code.INFEASIBLE, gap
                messages[f] = _short_message(gap, balanced, kin.time[f], units)
                solver[f] = "highs"
                continue
            y[f], code[f], messages[f] = _cvxpy_frame(At[f], rhs[f], LO[f], HI[f], cw, p)
            solver[f] = "cvxpy"

    solved = code == _Code.OPTIMAL
    activation = np.full((n, k), np.nan)
    force = np.full((n, k), np.nan)
    forces = offset + scale * y[:, :k]
    force[solved] = forces[solved]
    with np.errstate(invalid="ignore", divide="ignore"):
        act = np.where(per_activation > 0, (forces - passive) / np.where(per_activation > 0,
                                                                         per_activation, 1.0),
                       settings.min_activation)
    activation[solved] = act[solved]
    reserve_j = np.zeros((n, j))
    for i, row in enumerate(reserve_cols):
        reserve_j[:, row] += optimal[i] * y[:, k + i]
    residual_j = np.einsum("njk,nk->nj", A, force) + reserve_j - tau
    bad = solved & (np.abs(residual_j).max(axis=1) > EQUILIBRIUM_CHECK_NM)
    for f in np.flatnonzero(bad):
        code[f] = _Code.FAILED
        messages[f] = (f"Frame {f} (t = {kin.time[f]:.6g} s): the forces miss equilibrium by "
                       f"{np.abs(residual_j[f]).max():.3g} N·m; not reported as optimal.")
    objective_value = np.full(n, np.nan)
    ok = code == _Code.OPTIMAL
    if objective is Objective.MIN_MAX_NORMALIZED_FORCE:
        objective_value[ok] = np.max(force[ok] / fmax, axis=1)
    else:
        objective_value[ok] = c_ref * np.sum(cw * np.abs(y[ok]) ** p, axis=1)
    # back onto every coordinate (the balanced columns; the others are held by the world)
    full_cols = np.array([coordinates.index(b) for b in balanced], dtype=int)

    def spread(values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        out = np.full((n, c_all), fill)
        out[:, full_cols] = values
        return out

    reserve_full = spread(np.where(ok[:, None], reserve_j, np.nan))
    by_code = {_Code.OPTIMAL: Status.OPTIMAL, _Code.INFEASIBLE: Status.INFEASIBLE,
               _Code.FAILED: Status.SOLVER_ERROR}
    status = [by_code[_Code(int(x))] for x in code] if not ok.all() else [Status.OPTIMAL] * n
    for f in np.flatnonzero(code == _Code.FAILED):
        if not messages[f]:
            messages[f] = f"Frame {f} (t = {kin.time[f]:.6g} s): no solver converged."
    activation[~ok] = np.nan
    force[~ok] = np.nan
    return dict(time=np.asarray(kin.time, dtype=float).copy(), muscles=muscle_names,
                coordinates=coordinates.names, balanced=balanced,
                coordinate_units=tuple(kd.unit for kd in coordinates.kinds),
                activation=activation, force_N=force, force_per_activation_N=per_activation,
                passive_force_N=passive, mtu_length_m=lengths, mtu_velocity_m_s=velocities,
                moment_arm_m=arms, q=inverse.q, qdot=inverse.qdot, qddot=inverse.qddot,
                id_torque=inverse.tau, reserve_torque=reserve_full, torque_short=spread(short),
                residual=spread(np.where(ok[:, None], residual_j, np.nan)), status=tuple(status),
                messages=tuple(messages), objective_value=objective_value, iterations=iterations,
                solver=tuple(solver), settings=settings)


def _short_message(gap: np.ndarray, balanced: Sequence[str], t: float,
                   units: Sequence[str] | None = None) -> str:
    units = units or ["N·m"] * len(balanced)
    parts = [f"{name} {g:+.4g} {u}" for name, g, u in zip(balanced, gap, units)
             if abs(g) > INFEASIBILITY_TOL_NM]
    when = f"t = {t:.6g} s" if math.isfinite(t) else "A frame"
    return (f"{when}: the muscles cannot supply the torque within their bounds; short (+ = more "
            f"needed in the coordinate's direction): {', '.join(parts)}. Add reserves "
            f"(reserves={{coordinate: optimal force}}) to solve such frames.")


def _l1_shortfall(At: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray
                  ) -> np.ndarray | None:
    """``tau - At y`` at the ``y`` within bounds that minimises ``sum |tau - At y|`` (HiGHS)."""
    j, k = At.shape
    # unknowns: y (k), e+ (j), e- (j);  At y + e+ - e- = tau
    cost = np.concatenate([np.zeros(k), np.ones(2 * j)])
    a_eq = np.hstack([At, np.eye(j), -np.eye(j)])
    bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
              for a, b in zip(lo, hi)] + [(0, None)] * (2 * j)
    res = scipy.optimize.linprog(cost, A_eq=a_eq, b_eq=tau, bounds=bounds, method="highs")
    if res.status != 0:
        return None
    return res.x[k:k + j] - res.x[k + j:]


def _min_max(At: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             balanced: Sequence[str]) -> tuple[np.ndarray, int, str, np.ndarray]:
    """One frame of ``min max y`` (``y = F/F0``) s.t. ``At y = tau``, bounds (HiGHS)."""
    j, k = At.shape
    cost = np.concatenate([np.zeros(k), [1.0]])
    a_ub = np.hstack([np.eye(k), -np.ones((k, 1))])
    a_eq = np.hstack([At, np.zeros((j, 1))])
    bounds = list(zip(lo, hi)) + [(None, None)]
    res = scipy.optimize.linprog(cost, A_ub=a_ub, b_ub=np.zeros(k), A_eq=a_eq, b_eq=tau,
                                 bounds=bounds, method="highs")
    if res.status == 0:
        return res.x[:k], _Code.OPTIMAL, "", np.zeros(j)
    gap = _l1_shortfall(At, tau, lo, hi)
    if gap is not None and np.abs(gap).sum() > INFEASIBILITY_TOL_NM:
        return np.full(k, np.nan), _Code.INFEASIBLE, _short_message(gap, balanced, math.nan), gap
    return np.full(k, np.nan), _Code.FAILED, f"HiGHS: {res.message}", np.zeros(j)


def _cvxpy_frame(At: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray, c: np.ndarray,
                 p: float) -> tuple[np.ndarray, int, str]:
    """One frame by cvxpy (Clarabel), for what the dual Newton did not solve."""
    import cvxpy as cp
    j, k = At.shape
    y = cp.Variable(k)
    cost = cp.sum(cp.multiply(c, cp.power(cp.abs(y), p)))
    constraints = [At @ y == tau]
    finite_lo, finite_hi = np.isfinite(lo), np.isfinite(hi)
    if finite_lo.any():
        constraints.append(y[np.flatnonzero(finite_lo)] >= lo[finite_lo])
    if finite_hi.any():
        constraints.append(y[np.flatnonzero(finite_hi)] <= hi[finite_hi])
    problem = cp.Problem(cp.Minimize(cost), constraints)
    try:
        problem.solve(solver="CLARABEL")
    except cp.error.SolverError as e:
        return np.full(k, np.nan), _Code.FAILED, f"cvxpy: {e}"
    if problem.status != cp.OPTIMAL or y.value is None:
        return np.full(k, np.nan), _Code.FAILED, f"cvxpy: {problem.status}"
    return np.clip(np.asarray(y.value, dtype=float), lo, hi), _Code.OPTIMAL, ""
