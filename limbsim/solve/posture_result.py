"""What :class:`limbsim.PostureSolver` returns for every model: one posture's solution, N postures' batch.

A :class:`PostureSolution` holds the statics, the force-sharing result and the activations of one
loaded posture, with the fields every model fills (the posture, the loads, the interval of loads
the posture can hold) and those only some do: the Hill state of a model package's curves
(``hill``; the paper's arm), MuJoCo's closed-loop verdict (``closed_loop``; a model solved with
MuJoCo's own muscles). A :class:`PostureBatch` holds N of them as arrays whose first axis is the
posture, and gives row ``i`` back as the solution ``solve`` would have returned for it.
Forces are tensions in N (positive when pulling), activations dimensionless.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import limbsim.model.registry as model_registry
from limbsim.arrays import frozen_float_array as _frozen
from limbsim.solve.closed_loop import BalanceCheck
from limbsim.statics.mechanics import Statics
from limbsim.muscles.muscle_model import HillState
from limbsim.sharing import SharingBatch, SharingResult, Status

__all__ = ["PostureBatch", "PostureSolution"]


@dataclass(frozen=True, eq=False, kw_only=True)
class PostureSolution:
    """Muscle forces and activations that hold one loaded posture.

    Attributes:
        statics: lengths, moment arms and torques of the posture (for a model solved with
            MuJoCo's curves, ``statics.curves`` holds them at the posture).
        sharing: the force-sharing result (forces in N, objective, solver, iterations, status,
            residual, duals per balanced joint, deficit).
        activations: (K,) ``a = (F - F_PE) / F_CE`` (the paper's Eq. 13; MuJoCo's
            ``(F - F_PE) / (F0 FL)``), NaN when not solved, and NaN (undefined: any activation
            gives the same force) for a muscle without active force at its length (``F_CE = 0``)
            whose force is not its passive force.
        balanced_joints: (J,) the joints the muscles balance (the order of every (J,) array).
        hill: fibre lengths, ``F_CE(l)`` and ``F_PE(l)`` of every muscle (N) under a model
            package's curves (the paper arm's Hill-type curves, Millard's); None for MuJoCo's
            own curves (``statics.curves``).
        posture: ``{coordinate: value}`` of every independent coordinate solved [rad or m];
            None where the solver does not record it (the paper arm's ``statics.angles_rad``).
        loads: the loads applied, as given to the solver after its checks; None where the
            solution does not record them (a row of the paper arm's batch, whose loads may
            differ per row: ``PostureBatch.solution(i)``).
        max_load_N: when the load cannot be held, the largest load (N, same direction and
            point) that can be; None otherwise, or when no load along the direction can be held.
            Only the point loads are scaled (body moments stay as given), and it is computed
            from the posture without the load, so it does not depend on how much was asked.
        min_load_N: with ``max_load_N``, the smallest load that can be held (N): 0 when the
            posture can be held without the load, more when the load must push back against
            gravity. Every load in ``[min_load_N, max_load_N]`` solves; every load outside it
            is INFEASIBLE (see :mod:`limbsim.sharing.load_interval`).
        slack_muscles: strings whose path is shorter than their tendon slack length in this
            posture (rigid tendon: fibre length <= 0). They produce no active or passive force
            and their activation is NaN; under the paper's bounds of F01-F03, which do not
            depend on length, force sharing may still give them force.
        closed_loop: MuJoCo's verdict on the activations (see :mod:`limbsim.solve.closed_loop`), or
            None when not checked (``closed_loop_note`` says why).
        closed_loop_note: empty when checked or not applicable, else why not checked.
        backend_note: which statics and which force-sharing solver ran.
    """

    statics: Statics
    sharing: SharingResult
    activations: np.ndarray
    balanced_joints: tuple[str, ...]
    hill: HillState | None = None
    posture: Mapping[str, float] | None = None
    loads: tuple[Any, ...] | None = None
    max_load_N: float | None = None
    min_load_N: float | None = None
    slack_muscles: tuple[str, ...] = ()
    closed_loop: BalanceCheck | None = None
    closed_loop_note: str = ""
    backend_note: str = ""

    def __post_init__(self) -> None:
        a = self.activations
        if type(a) is np.ndarray and a.dtype == np.float64:
            a = a.view()  # read-only here, the caller's array untouched (no copy: the hot path)
            a.setflags(write=False)
        else:
            a = _frozen(a)
        object.__setattr__(self, "activations", a)

    @classmethod
    def _made(cls, **fields: Any) -> PostureSolution:
        """The solution a solver has just built (the single-posture hot path): the constructor's
        fields and defaults, and ``activations`` a (K,) float64 array made for it alone, made
        read-only here; without the frozen dataclass's field-by-field set-up (~3 µs)."""
        self = object.__new__(cls)
        values = vars(self)
        if type(fields.get("closed_loop")) is tuple:  # (a function, its arguments): built on read
            fields["_closed_loop_parts"] = fields.pop("closed_loop")
        values.update(_SOLUTION_DEFAULTS)
        values.update(fields)
        values["activations"].setflags(write=False)
        return self

    @property
    def success(self) -> bool:
        """True when the posture was solved (``status is Status.OPTIMAL``)."""
        return self.sharing.success

    @property
    def status(self) -> Status:
        return self.sharing.status

    @property
    def message(self) -> str:
        return self.sharing.message

    @property
    def muscle_names(self) -> tuple[str, ...]:
        return self.statics.muscle_names

    @property
    def forces_N(self) -> np.ndarray:
        """(K,) muscle tensions [N]."""
        return self.sharing.forces_N

    @property
    def curves(self) -> Any:
        """The muscles' MuJoCo curves at the posture (F0, F0 FL, F_PE), or None under a model
        package's curves (see :attr:`hill`)."""
        return self.statics.curves

    @property
    def passive_force_N(self) -> np.ndarray:
        """(K,) each muscle's passive tension ``F_PE`` at its length [N]."""
        if self.hill is not None:
            return self.hill.passive_force_N
        return self.statics.curves.passive_force_N

    @property
    def residual_Nm(self) -> np.ndarray:
        """(J,) ``A F - tau`` [N·m]."""
        return self.sharing.residual_Nm

    @property
    def required_torque_Nm(self) -> np.ndarray:
        """(J,) the torque the muscles' tension must supply at the balanced joints [N·m or N]."""
        return self.sharing.required_torque_Nm

    @property
    def deficit_Nm(self) -> np.ndarray | None:
        """(J,) torque the muscles lack at each balanced joint (0 where it can be balanced)."""
        return self.sharing.deficit_Nm

    @property
    def short_coordinates(self) -> tuple[str, ...]:
        """The balanced joints where the muscles lack torque (empty when solved)."""
        deficit = self.sharing.deficit_Nm
        if self.success or deficit is None:
            return ()
        return tuple(n for n, d in zip(self.balanced_joints, deficit) if np.isfinite(d) and d != 0.0)

    def forces_by_name(self) -> dict[str, float]:
        """Muscle (string) -> tension, N."""
        return {n: float(f) for n, f in zip(self.muscle_names, self.forces_N)}

    def activations_by_name(self) -> dict[str, float]:
        """Muscle (string) -> activation, dimensionless."""
        return {n: float(a) for n, a in zip(self.muscle_names, self.activations)}

    def forces_by_muscle(self) -> dict[str, float]:
        """Anatomical muscle -> sum of its strings' forces, N (the groups of the registered muscle
        table, :func:`limbsim.model.registry.muscle_groups`; the paper arm's: biceps brachii =
        BIClong + BICshort, triceps brachii = its three heads, and so on)."""
        return self.forces_by_group(model_registry.muscle_groups(self.muscle_names))

    def forces_by_group(self, groups: dict[str, Sequence[str]]) -> dict[str, float]:
        """Sum of the string forces of each named group of strings, N."""
        forces = self.forces_by_name()
        out = {}
        for group, strings in groups.items():
            unknown = [s for s in strings if s not in forces]
            if unknown:
                raise ValueError(f"Group {group!r} names unknown muscle strings {unknown}; the "
                                 f"model has {', '.join(self.muscle_names)}.")
            out[group] = float(sum(forces[s] for s in strings))
        return out


_SOLUTION_DEFAULTS = {f.name: f.default for f in dataclasses.fields(PostureSolution)
                      if f.default is not dataclasses.MISSING}


class _OnFirstRead:
    """A field of :class:`_BuiltOnRead` built by the decorated method on its first read, then
    kept as the instance's own attribute (which the class's descriptor then no longer sees):
    ``functools.cached_property`` without its lock, whose cost is a good part of a build here.
    Two threads reading at once may both build it, the same value from the same arrays."""

    def __init__(self, build: Any) -> None:
        self.build, self.name = build, build.__name__
        self.__doc__ = build.__doc__

    def __get__(self, instance: Any, owner: Any = None) -> Any:
        if instance is None:
            return self
        value = vars(instance)[self.name] = self.build(instance)
        return value


class _BuiltOnRead(PostureSolution):
    """The :class:`PostureSolution` of the fast backend's one-posture path where the compiled
    kernel converged (status OPTIMAL): the same solution, whose ``statics``, ``hill`` and
    ``sharing`` (and on a MuJoCo-muscle model ``closed_loop``) are built from the arrays the
    solve made when first read, and kept. Building
    the three (read-only flags on a dozen arrays, views of the kernel's one output array, a
    few dicts) costs more Python than the force sharing itself (~15-25 µs a posture on the
    paper's arm); a caller who reads only the activations, the forces, ``success`` or
    ``status`` does not pay it, and one who reads them pays it once. Made by
    :meth:`_made_on_read`; the constructor and ``dataclasses.replace`` set every field, as for
    any PostureSolution."""

    @classmethod
    def _made_on_read(cls, statics: Statics | Mapping[str, Any], hill: tuple[Any, ...],
                      sharing: tuple[Any, tuple[Any, ...]], forces_N: np.ndarray,
                      **fields: Any) -> PostureSolution:
        """``statics``: the Statics, the keyword arguments of ``Statics._made`` that build it,
        or (a function, its arguments) that builds it; ``hill``: the arguments of
        ``HillState._made``, or None (MuJoCo's curves: no Hill state); ``sharing``: (a
        function, its arguments) that builds the converged SharingResult; ``closed_loop`` among
        the ``fields`` may be a BalanceCheck, None, or (a function, its arguments) that builds
        it on first read; ``forces_N``: its
        forces (K,), read-only (the result built later holds this same array); ``fields``: the
        other fields, as :meth:`PostureSolution._made` takes them (``activations`` a (K,)
        float64 array made for it alone, or a view of a read-only one)."""
        self = object.__new__(cls)
        values = vars(self)
        if type(fields.get("closed_loop")) is tuple:  # (a function, its arguments): built on read
            fields["_closed_loop_parts"] = fields.pop("closed_loop")
        # the fields left out read their defaults from the class, as the dataclass stores them
        # (and hill, built on read, must not be an instance attribute unless there is none)
        values.update(fields)
        values["activations"].setflags(write=False)
        if isinstance(statics, Statics):
            values["statics"] = statics
        elif isinstance(statics, tuple):
            values["_statics_parts"] = statics
        else:
            values["_statics_fields"] = statics
        if hill is None:
            values["hill"] = None
        else:
            values["_hill_arrays"] = hill
        values["_sharing_parts"], values["_forces_N"] = sharing, forces_N
        return self

    @_OnFirstRead
    def statics(self) -> Statics:  # type: ignore[override]
        values = vars(self)
        if "_statics_parts" in values:
            build, arguments = values["_statics_parts"]
            return build(*arguments)
        return Statics._made(**values["_statics_fields"])

    @_OnFirstRead
    def hill(self) -> HillState | None:  # type: ignore[override]
        return HillState._made(*vars(self)["_hill_arrays"])

    @_OnFirstRead
    def sharing(self) -> SharingResult:  # type: ignore[override]
        values = vars(self)
        build, arguments = values["_sharing_parts"]
        result = build(*arguments)
        vars(result)["forces_N"] = values["_forces_N"]  # the one handed out already, if read
        return result

    @_OnFirstRead
    def closed_loop(self) -> BalanceCheck | None:  # type: ignore[override]
        parts = vars(self).get("_closed_loop_parts")
        if parts is None:  # not given: the field's default
            return None
        build, arguments = parts
        return build(*arguments)

    @property
    def forces_N(self) -> np.ndarray:
        """(K,) muscle tensions [N]."""
        values = vars(self)
        return values["sharing"].forces_N if "sharing" in values else values["_forces_N"]

    @property
    def muscle_names(self) -> tuple[str, ...]:
        values = vars(self)
        if "statics" in values or "_statics_fields" not in values:
            return self.statics.muscle_names
        return values["_statics_fields"]["muscle_names"]  # what the statics will hold

    @property
    def success(self) -> bool:
        """True when the posture was solved (``status is Status.OPTIMAL``)."""
        return True if "sharing" not in vars(self) else self.sharing.success

    @property
    def status(self) -> Status:
        return Status.OPTIMAL if "sharing" not in vars(self) else self.sharing.status


@dataclass(frozen=True, eq=False, kw_only=True)
class PostureBatch:
    """Muscle forces and activations that hold N loaded postures (row i is :meth:`solution` ``(i)``).

    Attributes:
        statics: lengths, moment arms and torques, (N, ...) arrays.
        sharing: the force-sharing results, (N, ...) arrays with per-row status.
        activations: (N, K), NaN where not solved or slack.
        balanced_joints: (J,) the joints the muscles balance.
        active_force_N, passive_force_N: (N, K) ``F_CE`` and ``F_PE`` of the muscle curves [N].
        fibre_length_m: (N, K) fibre lengths of a model package's curves [m]; None for MuJoCo's
            curves (rigid tendons of MuJoCo's actuator length).
        slack: (N, K) True where the string is slack (path shorter than its tendon).
        timings_s: seconds spent in ``mujoco`` (statics), ``setup`` (curves, arrays, validation,
            result assembly), ``solver`` (the force-sharing numerics), ``reference`` (the
            reference's deficit LPs and cvxpy fallbacks) and ``total``, where measured.
        coordinate_names: (Z,) the independent coordinates, the columns of :attr:`postures`.
        postures: (N, Z) every independent coordinate of each posture [rad or m].
        max_abs_balance_Nm: (N,) MuJoCo's closed-loop balance, NaN where not checked.
        solutions: the N single-posture solutions, where the rows were solved one by one and
            kept (MuJoCo's curves: each has its closed-loop verdict); None otherwise.
    """

    statics: Statics
    sharing: SharingBatch
    activations: np.ndarray
    balanced_joints: tuple[str, ...]
    active_force_N: np.ndarray
    passive_force_N: np.ndarray
    fibre_length_m: np.ndarray | None = None
    slack: np.ndarray | None = None
    timings_s: Mapping[str, float] = field(default_factory=dict)
    coordinate_names: tuple[str, ...] = ()
    postures: np.ndarray | None = None
    max_abs_balance_Nm: np.ndarray | None = None
    solutions: tuple[PostureSolution, ...] | None = None

    def __post_init__(self) -> None:
        n, k = np.shape(self.activations)
        if self.slack is None:
            object.__setattr__(self, "slack", np.zeros((n, k), dtype=bool))
        if self.postures is None:  # the rows' coordinates are the posture (the paper arm's)
            object.__setattr__(self, "coordinate_names", tuple(self.statics.joint_names))
            object.__setattr__(self, "postures", self.statics.angles_rad)
        if self.max_abs_balance_Nm is None:
            object.__setattr__(self, "max_abs_balance_Nm", _frozen(np.full(n, math.nan)))

    @classmethod
    def of_solutions(cls, solutions: Sequence[PostureSolution], *, coordinate_names: tuple[str, ...],
                     timings_s: Mapping[str, float] | None = None) -> PostureBatch:
        """The batch of single-posture solutions solved one by one (they are kept in
        :attr:`solutions`); ``coordinate_names`` name the columns of their ``posture``."""
        if not solutions:
            raise ValueError("A PostureBatch needs at least one solution.")
        first = solutions[0]
        n = len(solutions)

        def rows(get) -> np.ndarray:
            return _frozen(np.array([get(s) for s in solutions], dtype=float).reshape(n, -1))

        statics = Statics.stack([s.statics for s in solutions])
        hill = first.hill is not None
        curves = statics.curves
        return cls(
            statics=statics,
            sharing=SharingBatch.from_results([s.sharing for s in solutions], first.sharing.objective),
            activations=rows(lambda s: s.activations), balanced_joints=first.balanced_joints,
            active_force_N=rows(lambda s: s.hill.active_force_N) if hill else curves.active_force_N,
            passive_force_N=rows(lambda s: s.hill.passive_force_N) if hill else curves.passive_force_N,
            fibre_length_m=rows(lambda s: s.hill.fibre_length_m) if hill else None,
            slack=_slack_rows(solutions, first.muscle_names),
            timings_s=dict(timings_s or {}), coordinate_names=tuple(coordinate_names),
            postures=(rows(lambda s: [s.posture[c] for c in coordinate_names])
                      if first.posture is not None else None),
            max_abs_balance_Nm=_frozen([math.nan if s.closed_loop is None else s.closed_loop.max_abs_balance_Nm
                                        for s in solutions]),
            solutions=tuple(solutions))

    def __len__(self) -> int:
        return len(self.statics)

    @property
    def muscle_names(self) -> tuple[str, ...]:
        """(K,) the muscles, the columns of every (N, K) array."""
        return self.statics.muscle_names

    @property
    def success(self) -> np.ndarray:
        """(N,) True where the posture was solved."""
        return self.sharing.success

    @property
    def status(self) -> tuple[Status, ...]:
        """(N,) each row's status."""
        return tuple(self.sharing.result(i).status for i in range(len(self)))

    @property
    def forces_N(self) -> np.ndarray:
        """(N, K) tensions [N] (NaN where not solved)."""
        return self.sharing.forces_N

    @property
    def residual_Nm(self) -> np.ndarray:
        """(N, J) ``A F - tau`` [N·m]."""
        return self.sharing.residual_Nm

    @property
    def required_torque_Nm(self) -> np.ndarray:
        """(N, J) the torque the muscles' tension must supply [N·m or N]."""
        return self.sharing.required_torque_Nm

    @property
    def max_load_N(self) -> np.ndarray:
        """(N,) the largest holdable load where a load could not be held, NaN elsewhere."""
        return self.sharing.max_load_scale

    @property
    def min_load_N(self) -> np.ndarray:
        """(N,) the smallest holdable load where a load could not be held, NaN elsewhere."""
        return self.sharing.min_load_scale

    @property
    def backend_note(self) -> str:
        """Which statics and force-sharing solver ran (the same for every row; empty where the
        rows do not record it)."""
        return self.solutions[0].backend_note if self.solutions else ""

    def solution(self, i: int) -> PostureSolution:
        """Posture ``i`` as the :class:`PostureSolution` that ``PostureSolver.solve`` returns."""
        i = int(i)
        if self.solutions is not None:
            return self.solutions[i]
        names = self.statics.muscle_names
        sharing = self.sharing.result(i)
        hill = HillState(names=names, fibre_length_m=np.array(self.fibre_length_m[i]),
                         active_force_N=np.array(self.active_force_N[i]),
                         passive_force_N=np.array(self.passive_force_N[i]))
        return PostureSolution(
            statics=self.statics[i], sharing=sharing, hill=hill,
            activations=np.array(self.activations[i]), balanced_joints=self.balanced_joints,
            max_load_N=sharing.max_load_scale, min_load_N=sharing.min_load_scale,
            slack_muscles=tuple(n for n, s in zip(names, self.slack[i]) if s))


def _slack_rows(solutions: Sequence[PostureSolution], muscle_names: tuple[str, ...]) -> np.ndarray:
    """(N, K) True where row i's ``slack_muscles`` name the muscle (most rows name none)."""
    slack = np.zeros((len(solutions), len(muscle_names)), dtype=bool)
    for i, s in enumerate(solutions):
        if s.slack_muscles:
            slack[i] = [m in s.slack_muscles for m in muscle_names]
    return slack
