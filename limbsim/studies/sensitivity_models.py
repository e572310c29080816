"""Sensitivities of forces, effort and strength to the parameters of any MuJoCo model, from the KKT conditions.

:func:`limbsim.studies.sensitivity.sensitivities` hands a
:class:`~limbsim.model.model.Model` to :func:`model_sensitivities`, which builds the partials
of the statics that a MuJoCo model gives (:class:`~limbsim.studies.sensitivity_method.Partials`)
and hands them to the method every model kind shares
(:func:`limbsim.studies.sensitivity_method.differentiate`: implicit differentiation of the force
sharing's KKT conditions on its active set, the envelope theorem for the objective, Danskin's
theorem on the strength LP's dual). The parameters (:mod:`limbsim.model.parameters` says how
MuJoCo reads each):

* ``fmax_N[<muscle>]`` (N): the muscle's F0. MuJoCo's active and passive forces scale with it,
  so the bounds do (``d bound / d F0 = bound / F0``), and F02's PCSA and F03's weight. Exact.
* ``optimal_length_m[<muscle>]`` (m): ``L0``, with the non-fibre part ``L_s`` fixed. It moves
  MuJoCo's force-length and passive curves, so the physiological bounds (under the paper's
  bounds nothing depends on it: 0). Partials of ``F0 FL`` and ``F_PE`` by a central difference
  of MuJoCo's ``mju_muscleGain``/``mju_muscleBias`` (step :data:`LENGTH_STEP` relative).
* ``body_mass_kg[<body>]`` (kg): the body's mass (its inertia scaled with it, which statics does
  not feel): the required torque changes by ``-Tᵀ J_comᵀ g`` per kg (MuJoCo's COM Jacobian,
  ``mj_jacBodyCom``). Exact. Default: every body with mass a balanced coordinate moves.
* ``site_pos_m[<site>.<x|y|z>]`` (m): the site's position in its body frame (default the load
  site; via sites of muscle paths can be named: their moment arms and lengths change). Partials
  of the moment arms, torques and curves by a central difference of MuJoCo's statics (step
  :data:`SITE_STEP_M`); the solve is not repeated.
* ``load_N`` (N).

The result is a :class:`limbsim.studies.sensitivity.Sensitivities`. The paper arm's
``moment_arm_scale`` and ``segment_mass_kg`` are not parameters here (a MuJoCo model's moment
arms come from its path geometry; its masses are per body).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from limbsim.sharing.largest_load import checked_load, largest_loads
from limbsim.model.parameters import AXES, ModelChange, massive_bodies, optimal_lengths_m, perturbed_mujoco, rebuilt
from limbsim.muscles.mujoco_muscle import muscle_curves
from limbsim.model.model import Model
from limbsim.solve.mujoco_muscle_solver import MuJoCoMuscleSolver
from limbsim.sharing import Bounds, Objective
from limbsim.statics.engine import StaticsEngine
from limbsim.studies.sensitivity_method import (Partials, PostureStatics, Sensitivities, differentiate,
                                                optimum, smooth_objective)
from limbsim.studies.uncertainty.models import unit_load_statics
from limbsim.statics.mechanics import PointLoad

__all__ = ["LENGTH_STEP", "SITE_STEP_M", "gravity_per_kg", "model_sensitivities"]

LENGTH_STEP = 1e-6
"""Relative step of ``L0`` in the central difference of MuJoCo's curves (error ~ step², round-off
~ 1e-16 / step: both far below 1e-9 relative)."""

SITE_STEP_M = 1e-6
"""Step [m] of a site's position in the central difference of MuJoCo's statics (moment arms of
order 0.01-0.1 m vary on millimetres: error ~ (step / 1 mm)² relative)."""


def gravity_per_kg(model: Model, qpos: np.ndarray, bodies: Sequence[str],
                   columns: Sequence[int] | None = None) -> np.ndarray:
    """(B, J) the change of the torque the muscles must supply per kg of each body's mass [N·m/kg]:
    ``-Tᵀ J_comᵀ g`` on the balanced coordinates (``T = dq/dz``), at ``qpos``. ``columns``: the
    balanced coordinates' indices among ``model.coordinates`` (default
    ``model.balanced_columns``; the paper arm balances the joints its solver is given)."""
    columns = model.balanced_columns if columns is None else list(columns)
    m = model.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    projection = model.coordinate_jacobian(qpos)[:, columns]  # (nv, J)
    jacp = np.zeros((3, m.nv))
    out = []
    for body in bodies:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if b <= 0:
            raise ValueError(f"Unknown body {body!r} in {model.source}; its bodies are "
                             f"{', '.join(model.body_names[1:10])}...")
        mujoco.mj_jacBodyCom(m, d, jacp, None, b)
        out.append(-(jacp.T @ np.asarray(m.opt.gravity, dtype=float)) @ projection)
    return np.array(out).reshape(len(bodies), len(columns))


def model_sensitivities(model: Model, posture: Mapping[str, float] | Sequence[float] | np.ndarray | None,
                        load_N: float, *, objective: Objective | str, bounds: Bounds | str | None,
                        load_site: str | None, load_direction: Sequence[float],
                        bodies: Sequence[str] | None = None, sites: Sequence[str] | None = None
                        ) -> Sensitivities:
    """:func:`limbsim.studies.sensitivity.sensitivities` for a MuJoCo model: this model's
    :class:`~limbsim.studies.sensitivity_method.Partials`, differentiated by
    :func:`~limbsim.studies.sensitivity_method.differentiate`.

    Raises:
        ValueError: an objective other than F01-F03, no load site, a bad posture or load, unknown
            bodies or sites, or a load the muscles cannot hold (the message gives the largest).
    """
    objective = smooth_objective(objective)
    bounds = Bounds.PHYSIOLOGICAL if bounds is None else Bounds.parse(bounds)
    site = load_site if load_site is not None else model.default_load_site
    if site is None:
        raise ValueError(f"{model.source} has no default load site; give load_site= (one of its sites: "
                         f"Model.site_names lists them).")
    model.load_site_id(site)
    load, direction = checked_load(load_N, load_direction)
    solver = MuJoCoMuscleSolver(model, objective=objective, bounds=bounds, check=False)
    mapping = solver.posture_mapping(posture)
    loads = [PointLoad(site, tuple(load * direction))] if load > 0 else []
    sol = solver.solve(mapping, loads)
    res = optimum(sol, load)
    base = unit_load_statics(StaticsEngine(model), mapping, site, direction)
    arms, k = base.moment_arms_m, len(model.muscles)
    j = arms.shape[0]
    fmax = base.fmax_N

    bodies = massive_bodies(model) if bodies is None else tuple(bodies)
    sites = (site,) if sites is None else tuple(sites)
    moved = [f"{s}.{a}" for s in sites for a in AXES]
    names = ([f"fmax_N[{m}]" for m in model.muscle_names]
             + [f"optimal_length_m[{m}]" for m in model.muscle_names]
             + [f"body_mass_kg[{b}]" for b in bodies] + [f"site_pos_m[{s}]" for s in moved] + ["load_N"])
    units = ("N",) * k + ("m",) * k + ("kg",) * len(bodies) + ("m",) * len(moved) + ("N",)
    ids = model.muscle_actuator_ids
    length0 = optimal_lengths_m(model.mj_model, ids)
    m = model.mj_model
    values = np.concatenate([fmax, length0,
                             [m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b)] for b in bodies],
                             [m.site_pos[model.site_id(s.rsplit('.', 1)[0]), AXES.index(s[-1])] for s in moved],
                             [load]])
    p = len(names)
    d_arms = np.zeros((p, j, k))
    d_fixed, d_unit = np.zeros((j, p)), np.zeros((j, p))
    d_active, d_passive = np.zeros((k, p)), np.zeros((k, p))
    d_fmax, d_load = np.zeros((k, p)), np.zeros(p)
    idx = np.arange(k)
    d_fmax[idx, idx] = 1.0
    d_load[-1] = 1.0
    d_active[idx, idx] = base.active_force_N / fmax  # F0 FL and F_PE are proportional to F0
    d_passive[idx, idx] = base.passive_force_N / fmax
    # optimal lengths: one central difference of every muscle's curves (each reads only its own)
    plus = perturbed_mujoco(model, ModelChange(optimal_length_scale={n: 1 + LENGTH_STEP for n in model.muscle_names}))
    minus = perturbed_mujoco(model, ModelChange(optimal_length_scale={n: 1 - LENGTH_STEP for n in model.muscle_names}))
    lengths = np.asarray(sol.statics.curves.length_m, dtype=float)
    hi, lo = muscle_curves(plus, ids, lengths), muscle_curves(minus, ids, lengths)
    step = 2 * LENGTH_STEP * length0
    d_active[idx, k + idx] = (hi.active_force_N - lo.active_force_N) / step
    d_passive[idx, k + idx] = (hi.passive_force_N - lo.passive_force_N) / step
    nb = len(bodies)
    d_fixed[:, 2 * k:2 * k + nb] = gravity_per_kg(model, base.qpos, bodies).T
    # site positions: central differences of MuJoCo's statics on a working copy
    work = rebuilt(model, perturbed_mujoco(model, ModelChange()))
    engine = StaticsEngine(work)  # reads work's site positions as they are changed below
    for i, label in enumerate(moved):
        s_name, axis = label.rsplit(".", 1)
        s_id = work.site_id(s_name)
        column = 2 * k + nb + i
        ends = []
        for sign in (1.0, -1.0):
            work.mj_model.site_pos[s_id, AXES.index(axis)] += sign * SITE_STEP_M
            ends.append(unit_load_statics(engine, mapping, site, direction))
            work.mj_model.site_pos[s_id, AXES.index(axis)] -= sign * SITE_STEP_M
        a, b = ends
        h = 2 * SITE_STEP_M
        d_arms[column] = (a.moment_arms_m - b.moment_arms_m) / h
        d_fixed[:, column] = (a.fixed_torque_Nm - b.fixed_torque_Nm) / h
        d_unit[:, column] = (a.per_newton_Nm - b.per_newton_Nm) / h
        d_active[:, column] = (a.active_force_N - b.active_force_N) / h
        d_passive[:, column] = (a.passive_force_N - b.passive_force_N) / h
    if bounds is Bounds.PHYSIOLOGICAL:
        d_lower, d_upper = d_passive, d_passive + d_active
    else:
        d_lower, d_upper = np.zeros((k, p)), d_fmax.copy()  # upper = F0
    partials = Partials(tuple(names), units, values, d_arms=d_arms, d_fixed=d_fixed, d_unit=d_unit,
                        d_load=d_load, d_lower=d_lower, d_upper=d_upper, d_fmax=d_fmax)
    lo_b, up_b = base.bounds(bounds)
    statics = PostureStatics(arms, base.fixed_torque_Nm, base.per_newton_Nm, lo_b, up_b, load)
    return differentiate(res, fmax, solver.pcsa_m2, statics, largest_loads(*statics.one_posture()),
                         partials)
