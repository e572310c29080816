"""A map's cells posture by posture: any model, every kind (strength, effort, endurance, capability, joint-load).

:mod:`limbsim.studies.maps.study` solves the paper arm's strength and effort maps in batches; every other map
(another model, or one of the kinds beside strength and effort) is solved here, one candidate
posture at a time, with the library's single-posture functions, so that each cell equals the
call a user would make at its posture:

* the candidates come from :mod:`limbsim.studies.maps.ik` (the paper arm: each wrist angle x elbow
  branch in range; another model: one damped-least-squares posture, or none);
* **strength**: the largest load, :func:`limbsim.sharing.largest_load.largest_loads`, on the statics
  of a 1 N load along ``direction`` (``fixed = required + load torque``, ``per newton = -load
  torque``), its shares of the limit from the LP's multipliers; the strongest candidate;
* **effort**: ``PostureSolver.solve`` with the load; the candidate of least objective value
  among those that hold it;
* **endurance**: that solve, then per balanced joint the required torque ``tau_j`` over the
  largest torque ``T_j`` the posture allows about it with the other joints held
  (:func:`limbsim.studies.task.largest_joint_torques`): the %MVC ``|tau_j| / T_j``
  (``mvc_fraction_<joint>``), the endurance time of the joint's region's Frey-Law and Avin
  (2010) power curve (:func:`limbsim.studies.task.joint_region`, :func:`limbsim.endurance.endurance_time_s`;
  NaN outside its fit range or at 0 %MVC), the cell's ``endurance_time_s`` (the shortest) and
  ``limiting_joint`` (the joint of largest %MVC); the candidate as for effort;
* **capability**: :func:`limbsim.capability.force_polytope` of the unloaded posture (gravity
  only; ``Jb`` from 1 N loads along world X, Y, Z at the site): its volume and dimension, the
  isotropic force, the weakest direction and the largest force along it; the candidate of
  largest isotropic force; a posture no site force lets the muscles hold is ``CANNOT_HOLD``;
* **joint-load**: that solve, then :func:`limbsim.statics.joint_reactions.joint_reactions` of its
  muscle forces and the load: the reaction force's magnitude at every connection on the chain
  from the world to the end site's body (``joint_force_N_<connection>``, ``+`` written ``__``),
  their largest, and for a model with a glenoid body (myoArm's ``scapula_r``) the glenohumeral
  reaction's angle from the glenoid's normal and whether it lies in the stability cone
  (:func:`limbsim.statics.glenohumeral.glenohumeral_stability`); the candidate as for effort.

A cell no candidate reaches is ``UNREACHABLE`` (with ``miss_m``); one where no candidate holds
the load ``CANNOT_HOLD`` (``largest_load_N``: the largest load one could hold); one where the
force sharing failed on a holdable load ``SOLVER_FAILED``. Ties go to the first candidate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from limbsim.sharing.largest_load import largest_loads
from limbsim.studies.maps.dataset import ACTIVATION, FORCE
from limbsim.studies.maps.ik import arm_candidates
from limbsim.studies.maps.settings import CellStatus, MapSettings
from limbsim import endurance
from limbsim.capability import CapabilityStatus, force_polytope
from limbsim.sharing import Status
from limbsim.statics.engine import StaticsEngine
from limbsim.statics.glenohumeral import GLENOID_BODY, glenohumeral_stability
from limbsim.statics.joint_reactions import joint_reactions
from limbsim.statics.mechanics import PointLoad
from limbsim.studies.task import joint_region, largest_joint_torques

__all__ = ["posture_variable", "solve_cells"]


def posture_variable(model: Any, coordinate: str) -> str:
    """The map variable holding a moved coordinate: ``<name>_rad`` (``<name>_m`` for a slide)."""
    kind = model.coordinate(coordinate).kind.value
    return f"{coordinate}_{'m' if kind == 'slide' else 'rad'}"


def _column(name: str) -> str:
    return name.replace("+", "__")


@dataclass
class _Result:
    """One candidate's answer: whether it holds, the score the cell maximises, its values."""

    held: bool
    score: float = -math.inf
    values: dict[str, Any] = field(default_factory=dict)
    failed: bool = False  # the force sharing failed on a holdable load
    largest_load_N: float = math.nan


class _Kind:
    """The per-candidate evaluation of one kind on one model (built once per chunk)."""

    def __init__(self, settings: MapSettings, model: Any, solver: Any) -> None:
        self.settings, self.model, self.solver = settings, model, solver
        self.paper = settings.paper_arm
        self.site = settings.site
        self.balanced = tuple(solver.balanced)
        self.engine = StaticsEngine(model)
        self.direction = np.asarray(settings.direction, dtype=float)

    # ---------------------------------------------------------------- helpers
    def load(self, force: np.ndarray) -> Any:
        vec = tuple(float(v) for v in force)
        return PointLoad(self.site, vec)

    def rows(self, st: Any) -> list[int]:
        return [list(st.joint_names).index(j) for j in self.balanced]

    def bounds(self, curves: Any) -> tuple[np.ndarray, np.ndarray]:
        return self.solver.problem.formulation.force_bounds(curves.active_force_N,
                                                             curves.passive_force_N)

    def curves(self, sol: Any) -> Any:
        hill = getattr(sol, "hill", None)
        return hill if hill is not None else sol.statics.curves

    def loaded_solve(self, posture: np.ndarray):
        load = self.load(self.direction * self.settings.load_N)
        loads = [load] if self.settings.load_N > 0 else []
        return self.solver.solve(posture, loads), loads

    def unheld(self, sol: Any) -> _Result:
        largest = sol.max_load_N
        return _Result(held=False, failed=sol.status is not Status.INFEASIBLE,
                       largest_load_N=math.nan if largest is None else float(largest))

    def effort_values(self, sol: Any) -> dict[str, Any]:
        act = np.asarray(sol.activations, dtype=float)
        with np.errstate(invalid="ignore"):
            has = np.isfinite(act).any()
            return {"objective_value": float(sol.sharing.objective_value),
                    "max_activation": float(np.nanmax(act)) if has else math.nan,
                    "mean_activation": float(np.nanmean(act)) if has else math.nan}

    # ---------------------------------------------------------------- kinds
    def strength(self, posture: np.ndarray) -> _Result:
        st = self.engine.compute(posture, [self.load(self.direction)])  # a 1 N load
        if self.paper:
            curves = self.solver.solve(posture, []).hill
        else:
            curves = st.curves
        rows = self.rows(st)
        lt = np.asarray(st.load_torque_Nm)[rows]
        fixed = np.asarray(st.required_torque_Nm)[rows] + lt
        lower, upper = self.bounds(curves)
        found = largest_loads(np.asarray(st.moment_arms_m)[rows][None], fixed[None], -lt[None],
                              lower[None], upper[None])
        s, shares = float(found.load[0]), found.limit_share
        if math.isnan(s):
            return _Result(held=False)
        values = {"strength_N": s, "limiting_joint": -1}
        if np.isfinite(shares[0]).all():
            values["limiting_joint"] = int(np.argmax(shares[0]))
        for a, name in enumerate(self.balanced):
            values[f"limit_share_{name}"] = float(shares[0, a])
        return _Result(held=True, score=s, values=values)

    def effort(self, posture: np.ndarray) -> _Result:
        sol, _ = self.loaded_solve(posture)
        if not sol.success:
            return self.unheld(sol)
        values = self.effort_values(sol)
        values[FORCE] = np.asarray(sol.forces_N, dtype=float)
        values[ACTIVATION] = np.asarray(sol.activations, dtype=float)
        return _Result(held=True, score=-values["objective_value"], values=values)

    def endurance(self, posture: np.ndarray) -> _Result:
        sol, _ = self.loaded_solve(posture)
        if not sol.success:
            return self.unheld(sol)
        st = sol.statics
        rows = self.rows(st)
        arms = np.asarray(st.moment_arms_m)[rows]
        required = np.asarray(st.required_torque_Nm)[rows]
        lower, upper = self.bounds(self.curves(sol))
        held, _ = largest_joint_torques(arms, required, lower, upper)
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(required == 0.0, 0.0, np.abs(required) / held)
        values = self.effort_values(sol)
        times = np.full(len(rows), np.nan)
        for j, joint in enumerate(self.balanced):
            values[f"mvc_fraction_{joint}"] = float(frac[j])
            if math.isfinite(frac[j]) and frac[j] > 0:
                key = f"frey_law_avin_2010_{joint_region(joint)}_power"
                try:
                    times[j] = float(endurance.endurance_time_s(key, float(frac[j])))
                except endurance.OutOfRangeError:
                    pass  # outside the curve's fit range: no endurance time (NaN)
            values[f"endurance_time_s_{joint}"] = float(times[j])
        values["max_mvc_fraction"] = float(np.nanmax(frac)) if np.isfinite(frac).any() else math.nan
        values["endurance_time_s"] = float(np.nanmin(times)) if np.isfinite(times).any() \
            else math.nan
        values["limiting_joint"] = int(np.nanargmax(frac)) if np.isfinite(frac).any() else -1
        return _Result(held=True, score=-values["objective_value"], values=values)

    def capability(self, posture: np.ndarray) -> _Result:
        st = self.engine.compute(posture, [])
        curves = self.solver.solve(posture, []).hill if self.paper else st.curves
        rows = self.rows(st)
        jac = np.array([np.asarray(self.engine.compute(posture, [self.load(e)]).load_torque_Nm)
                        for e in np.eye(3)]).T[rows]
        lower, upper = self.bounds(curves)
        p = force_polytope(np.asarray(st.moment_arms_m)[rows], lower, upper,
                           np.asarray(st.required_torque_Nm)[rows], jac)
        if p.status is CapabilityStatus.EMPTY:
            return _Result(held=False)
        weakest = np.asarray(p.weakest_direction, dtype=float)
        along = (float(p.largest_force_N(weakest)) if np.all(np.isfinite(weakest))
                 else math.nan)
        values = {"polytope_volume": float(p.volume), "polytope_dimension": float(p.dimension),
                  "isotropic_force_N": float(p.isotropic_force_N), "weakest_force_N": along,
                  "weakest_direction_x": float(weakest[0]),
                  "weakest_direction_y": float(weakest[1]),
                  "weakest_direction_z": float(weakest[2])}
        iso = float(p.isotropic_force_N)
        return _Result(held=True, score=iso if math.isfinite(iso) or iso == math.inf
                       else -math.inf, values=values)

    def joint_load(self, posture: np.ndarray) -> _Result:
        sol, loads = self.loaded_solve(posture)
        if not sol.success:
            return self.unheld(sol)
        st = sol.statics
        qpos = st.qpos if getattr(st, "qpos", None) is not None else self.model.qpos(st.angles_rad)
        r = joint_reactions(self.model, qpos, sol.forces_N, loads=loads,
                            muscles=sol.muscle_names)
        values = self.effort_values(sol)
        chain = self.chain_bodies()
        forces = []
        for i, (name, child) in enumerate(zip(r.names, r.child_bodies)):
            if child in chain:
                f = float(np.linalg.norm(r.force_world_N[i]))
                values[f"joint_force_N_{_column(name)}"] = f
                forces.append(f)
        values["max_joint_force_N"] = max(forces) if forces else math.nan

        if r.parent_bodies.count(GLENOID_BODY) == 1:
            g = glenohumeral_stability(self.model, r)
            values["glenohumeral_angle_rad"] = float(g.angle_rad)
            values["glenohumeral_inside_cone"] = int(bool(g.inside_cone))
        return _Result(held=True, score=-values["objective_value"], values=values)

    def chain_bodies(self) -> set[str]:
        m = self.model.mj_model
        b = int(m.site_bodyid[self.model.site_id(self.site)])
        chain = set()
        while b > 0:
            chain.add(m.body(b).name)
            b = int(m.body_parentid[b])
        return chain


_EVALUATE = {"strength": _Kind.strength, "effort": _Kind.effort, "endurance": _Kind.endurance,
             "capability": _Kind.capability, "joint-load": _Kind.joint_load}


def solve_cells(settings: MapSettings, model: Any, ik: Any, solver: Any, x: np.ndarray,
                z: np.ndarray) -> dict[str, np.ndarray]:
    """Every variable of the cells (x[i], z[i]) as flat arrays (see the module docstring;
    per-muscle values as ``force_N/<muscle>`` and ``activation/<muscle>`` columns)."""
    xz = np.column_stack([x, z])
    n = len(xz)
    if settings.paper_arm:
        q, ok, branch, miss = arm_candidates(ik, settings.wrist_rad, xz)
        posture_names = {"shoulder_rad": 0, "elbow_rad": 1, "wrist_rad": 2}
    else:
        q, ok, branch, miss = ik.candidates(xz)
        names = model.coordinate_names
        posture_names = {posture_variable(model, c): names.index(c) for c in ik.coordinates}
    kind = _Kind(settings, model, solver)
    evaluate = _EVALUATE[settings.kind]
    status = np.full(n, CellStatus.UNREACHABLE, dtype=np.int8)
    out: dict[str, np.ndarray] = {
        "status": status, "miss_m": np.asarray(miss, dtype=float),
        "n_postures": ok.sum(axis=1).astype(np.int8),
        **{name: np.full(n, np.nan) for name in posture_names},
        "branch": np.zeros(n, dtype=np.int8), "site_y_m": np.full(n, np.nan)}
    if settings.kind != "capability" and settings.kind != "strength":
        out["largest_load_N"] = np.full(n, np.nan)
    muscles = tuple(model.muscle_names)
    for i in range(n):
        results = []
        for c in np.flatnonzero(ok[i]):
            posture = q[i, c]
            if settings.paper_arm:
                posture = np.clip(posture, ik.ranges_rad[:, 0], ik.ranges_rad[:, 1])
            results.append((c, posture, evaluate(kind, posture)))
        if not results:
            continue
        held = [r for r in results if r[2].held]
        if not held:
            status[i] = (CellStatus.SOLVER_FAILED if any(r[2].failed for r in results)
                         else CellStatus.CANNOT_HOLD)
            largest = [r[2].largest_load_N for r in results if math.isfinite(r[2].largest_load_N)]
            if largest and "largest_load_N" in out and status[i] == CellStatus.CANNOT_HOLD:
                out["largest_load_N"][i] = max(largest)
            continue
        best = max(range(len(held)), key=lambda k: (held[k][2].score, -k))
        c, posture, result = held[best]
        status[i] = CellStatus.OK
        for name, col in posture_names.items():
            out[name][i] = posture[col]
        out["branch"][i] = branch[i, c]
        out["site_y_m"][i] = ik.forward(np.asarray(posture)[None])[0, 1]
        for name, value in result.values.items():
            if name in (FORCE, ACTIVATION):
                for k, muscle in enumerate(muscles):
                    out.setdefault(f"{name}{muscle}", np.full(n, np.nan))[i] = value[k]
                continue
            if name not in out:
                integer = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
                out[name] = np.full(n, -1, dtype=np.int8) if integer else np.full(n, np.nan)
            out[name][i] = value
    _fill_columns(settings, kind, out, n, muscles)
    return out


def _fill_columns(settings: MapSettings, kind: _Kind, out: dict[str, np.ndarray], n: int,
                  muscles: tuple[str, ...]) -> None:
    """Every chunk has the same columns, whether or not any of its cells is held."""
    names: list[tuple[str, bool]] = []  # (column, integer)
    joints = kind.balanced
    if settings.kind == "strength":
        names += [("strength_N", False), ("limiting_joint", True)]
        names += [(f"limit_share_{j}", False) for j in joints]
    if settings.kind in ("effort", "endurance", "joint-load"):
        names += [(v, False) for v in ("objective_value", "max_activation", "mean_activation")]
    if settings.kind == "effort":
        names += [(f"{p}{m}", False) for p in (FORCE, ACTIVATION) for m in muscles]
    if settings.kind == "endurance":
        names += [("endurance_time_s", False), ("max_mvc_fraction", False),
                  ("limiting_joint", True)]
        names += [(f"{p}{j}", False) for j in joints for p in ("mvc_fraction_",
                                                               "endurance_time_s_")]
    if settings.kind == "capability":
        names += [(v, False) for v in ("isotropic_force_N", "polytope_volume",
                                       "polytope_dimension", "weakest_force_N",
                                       "weakest_direction_x", "weakest_direction_y",
                                       "weakest_direction_z")]
    if settings.kind == "joint-load":
        names += [("max_joint_force_N", False)]
        names += [(f"joint_force_N_{_column(c)}", False) for c in _chain_connections(kind)]
        if _has_glenoid(kind):
            names += [("glenohumeral_angle_rad", False), ("glenohumeral_inside_cone", True)]
    for name, integer in names:
        if name not in out:
            out[name] = np.full(n, -1, dtype=np.int8) if integer else np.full(n, np.nan)


def _chain_connections(kind: _Kind) -> list[str]:
    """The connections (joint_reactions' names) whose child body is on the end site's chain."""
    m = kind.model.mj_model
    chain = kind.chain_bodies()
    out = []
    for b in range(1, m.nbody):
        if m.body(b).name in chain and m.body_jntnum[b] > 0:
            adr = int(m.body_jntadr[b])
            out.append("+".join(m.joint(j).name for j in range(adr, adr + int(m.body_jntnum[b]))))
    return out


def _has_glenoid(kind: _Kind) -> bool:
    m = kind.model.mj_model
    try:
        glenoid = m.body(GLENOID_BODY).id
    except KeyError:
        return False
    return sum(1 for b in range(1, m.nbody)
               if int(m.body_parentid[b]) == glenoid and m.body_jntnum[b] > 0) == 1
