"""Speed of limbsim's generic path on MyoSuite's myoElbow and myoArm against a SciPy SLSQP loop.

Usage::

    python benchmarks/myo.py            # 100-posture batches, writes benchmarks/results_myo.md
    python benchmarks/myo.py --quick    # 20-posture batches, a few seconds, results_myo_quick.md

It needs the myo extra (``pip install -e ".[myo]"``). Everything is measured in one run on the
same postures, loads and statics, and compared as ratios (these are measurements, not tests):

* **one posture end to end** and **a batch** of postures (``solver.solve(postures, loads)``,
  one after the other on one thread): :class:`limbsim.solve.mujoco_muscle_solver.MuJoCoMuscleSolver`
  with ``backend="fast"`` (the dual Newton method, numba-compiled where installed, the cvxpy
  problem as fallback) and with ``backend="reference"`` (the cvxpy problem, Clarabel), each with
  the closed-loop MuJoCo check (``check=True``, the default: MuJoCo's forward dynamics with the
  activations) and without it (``check=False``); against the same statics and activations
  with SciPy's SLSQP for the force sharing (``limbsim.sharing.solve_slsqp``, no closed-loop
  check). *End to end* is statics (MuJoCo at the posture, moment arms, gravity, load, muscle
  curves) + force sharing + activations (+ the check where said). SLSQP is formulated on
  ``F / F0`` with the objective scaled to order one (``normalized=True``): in newtons, with
  SciPy's absolute ``ftol``, it stops early on Σ(F/F0)² and fails on Σσ³ (see
  ``solve_slsqp``); on ``F / F0`` it converges, so every method reaches the same optimum and
  the table gives the largest force difference between them;
* **where the time goes**: the fast path's stages per posture (statics, force sharing,
  activations, check), and inside them MuJoCo's calls at one posture.

Times are the best of several repeats of the CPU time of the benchmark's thread
(``time.thread_time``): everything runs on that one thread, so on an idle machine it equals the
wall clock, and on a machine other jobs share it is not lengthened by them. Each method is
called untimed for 0.05 s first, then timed for at least its repeats and 0.1 s (``_best``).

Models: myoElbow (``r_elbow_flex`` balanced, gravity only) and myoArm as in
``docs/myoarm_positions.md`` (``elbow_flexion_r``, ``pro_sup_r``, ``deviation_r``, ``flexion_r``
balanced; shoulder and fingers locked; 30 N down at the head of the third metacarpal). Postures
are uniform in the middle 80 % of each balanced coordinate's range (seeded); physiological bounds.

BLAS threads are pinned to one, as in ``benchmarks/run.py``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
SEED = 20261215
OBJECTIVES = ("F03", "F02")
OBJECTIVE_LABEL = {"F02": "Σσ³ (F02)", "F03": "Σ(F/F0)² (F03)"}
RANGE_FRACTION = 0.8  # postures in the middle 80 % of each range: no range ends
SLSQP_FTOL = 1e-10
# On F/F0 with the scaled objective. 1e-12 (what reproduce uses on the paper arm) made SLSQP stop
# with a failure on 6 of 20 myoElbow Σσ³ postures in a --quick run; 1e-10 solved them all.
STAGE_REPEATS = 200
STAGES = ("mj_kinematics", "mj_tendon", "mj_transmission", "mj_fwdPosition", "mj_fwdVelocity",
          "mj_fwdActuation", "mj_invConstraint", "check_forward", "mj_forward", "mj_inverse",
          "dense_actuator_moment", "coordinate_jacobian", "muscle_curves", "musculoskeletal_statics")
BATCH_REPEATS = 5  # best of: batches
WARMUP_S = 0.05  # untimed calls first: a process's first ~15 solves of a posture after its first
#                  can take ~1.7x (seen here: best of 15 at 65 us, best of the next 2,000 at 37 us)
MEASURE_S = 0.1  # and the timed calls go on for at least this long (CPU time)
CLOCK = time.thread_time
# CPU time of this thread [s]: the work's own time, which other jobs on a shared machine do not
# lengthen (the wall clock does, by up to the machine's load over its cores); on an idle machine
# the two agree, since everything here runs on this one thread (BLAS pinned to one).
SOLVERS = (("fast", True), ("fast", False), ("reference", True), ("reference", False))


from limbsim.models.paper_arm.model import SPECIFIC_TENSION_PA  # noqa: E402


def _models():
    from limbsim.models.paper_arm.model_comparison import HAND_SITE, LOAD_N, load_myoarm  # noqa: PLC0415
    from limbsim.model.musculoskeletal import load_musculoskeletal  # noqa: PLC0415
    from limbsim.statics.general import SiteLoad  # noqa: PLC0415

    elbow = load_musculoskeletal("myoelbow")
    arm, _, _ = load_myoarm()
    return [("myoElbow", elbow, []), ("myoArm", arm, [SiteLoad(HAND_SITE, (0.0, 0.0, -LOAD_N))])]


def _postures(model, n: int, seed: int = SEED) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        posture = {}
        for name in model.balanced:
            lo, hi = model.coordinate(name).range
            mid, half = (lo + hi) / 2, RANGE_FRACTION * (hi - lo) / 2
            posture[name] = float(rng.uniform(mid - half, mid + half))
        out.append(posture)
    return out


def _common(model, objective, keep):
    """ForceSharingProblem / solve_slsqp keyword arguments for the muscles in ``keep``."""
    from limbsim.sharing import Bounds  # noqa: PLC0415

    fmax = np.array([mu.fmax_N for mu in model.muscles])[keep]
    return dict(muscle_names=[n for n, k in zip(model.muscle_names, keep) if k], joint_names=model.balanced,
                fmax_N=fmax, pcsa_m2=fmax / SPECIFIC_TENSION_PA, objective=objective,
                bounds=Bounds.PHYSIOLOGICAL)


def _contracting(statics):
    """Muscles with active force at this length, and the torque left for them.

    The others (outside MuJoCo's force-length curve, ``F0 FL = 0``) are pinned at ``F_PE`` and
    their passive torque moves to the right-hand side, as in ``limbsim.models.paper_arm.model_comparison``.
    """
    curves = statics.curves
    keep = curves.active_force_N > 0.0
    fixed = ~keep
    required = statics.required_torque_Nm - statics.moment_arms_m[:, fixed] @ curves.passive_force_N[fixed]
    return keep, required


def _slsqp_loop(model, loads, postures, objective):
    """The SLSQP loop on the same statics and activations; returns (seconds per stage, forces, successes)."""
    from limbsim.muscles.mujoco_muscle import activation_from_force  # noqa: PLC0415
    from limbsim.statics.general import musculoskeletal_statics  # noqa: PLC0415
    from limbsim.sharing import solve_slsqp  # noqa: PLC0415

    data = model.new_data()
    stages = {"statics": 0.0, "sharing": 0.0, "activations": 0.0}
    forces = np.full((len(postures), len(model.muscles)), np.nan)
    ok = np.zeros(len(postures), dtype=bool)
    for i, posture in enumerate(postures):
        t0 = CLOCK()
        st = musculoskeletal_statics(model, posture, loads=loads, data=data)
        t1 = CLOCK()
        keep, required = _contracting(st)
        curves = dict(active_force_N=st.curves.active_force_N[keep], passive_force_N=st.curves.passive_force_N[keep])
        result = solve_slsqp(st.moment_arms_m[:, keep], required, **_common(model, objective, keep), **curves,
                             normalized=True, ftol=SLSQP_FTOL, maxiter=500)
        t2 = CLOCK()
        if result.success:
            f = st.curves.passive_force_N.copy()
            f[keep] = result.forces_N
            activation_from_force(st.curves, f)
            forces[i], ok[i] = f, True
        t3 = CLOCK()
        stages["statics"] += t1 - t0
        stages["sharing"] += t2 - t1
        stages["activations"] += t3 - t2
    return stages, forces, ok


def _solver(model, objective, backend, check):
    from limbsim.solve.mujoco_muscle_solver import MuJoCoMuscleSolver  # noqa: PLC0415

    return MuJoCoMuscleSolver(model, objective=objective, backend=backend, check=check)


def _best(fn, repeats: int) -> float:
    """The best CPU time of one call of ``fn`` [s], over at least ``repeats`` calls and
    :data:`MEASURE_S` of calls, after :data:`WARMUP_S` of untimed calls (at least one): every
    method gets the same windows, however long one call of it takes."""
    started = CLOCK()
    fn()
    while CLOCK() - started < WARMUP_S:
        fn()
    best, calls, started = math.inf, 0, CLOCK()
    while calls < repeats or CLOCK() - started < MEASURE_S:
        t = CLOCK()
        fn()
        best = min(best, CLOCK() - t)
        calls += 1
    return best


def _fast_stages(model, loads, postures, objective) -> dict[str, float]:
    """Seconds per posture of the fast path's stages, called as MuJoCoMuscleSolver calls them."""
    from limbsim.solve.closed_loop import BALANCE_TOL_NM, check_balance_at  # noqa: PLC0415
    from limbsim.solve.mujoco_muscle_solver import _activations  # noqa: PLC0415
    from limbsim.statics.general import musculoskeletal_statics  # noqa: PLC0415

    solver = _solver(model, objective, "fast", True)
    data = solver._data
    total = sum(math.hypot(*ld.force_N) for ld in loads)
    times = {"statics": math.inf, "sharing": math.inf, "activations": math.inf, "check": math.inf}
    for _ in range(BATCH_REPEATS):
        run = dict.fromkeys(times, 0.0)
        for posture in postures:
            t0 = CLOCK()
            st = musculoskeletal_statics(model, posture, loads=loads, data=data)
            t1 = CLOCK()
            extra = dict(load_torque_per_newton_Nm=-st.load_torque_Nm / total, load_N=total) if total else {}
            res = solver._fast_sharing(st, extra)
            t2 = CLOCK()
            activations = _activations(st.curves, res)
            t3 = CLOCK()
            if res.success:
                check_balance_at(model, data, activations, loads=loads, tolerance_Nm=BALANCE_TOL_NM,
                                 velocity_done=True)
            t4 = CLOCK()
            for key, dt in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                run[key] += dt
        times = {k: min(times[k], run[k] / len(postures)) for k in times}
    return times


def _stage_times(model, posture, loads) -> dict[str, float]:
    """Seconds per call of MuJoCo's stages at one posture, and of the whole statics."""
    from limbsim.model.elements import dense_actuator_moment  # noqa: PLC0415
    from limbsim.statics.general import musculoskeletal_statics  # noqa: PLC0415

    m, d = model.mj_model, model.new_data()
    d.qpos[:] = model.qpos(posture)
    out = {}

    def clock(name, fn):
        out[name] = _best(lambda: [fn() for _ in range(STAGE_REPEATS)], 3) / STAGE_REPEATS

    clock("mj_kinematics", lambda: mujoco.mj_kinematics(m, d))
    mujoco.mj_comPos(m, d)
    clock("mj_tendon", lambda: mujoco.mj_tendon(m, d))
    clock("mj_transmission", lambda: mujoco.mj_transmission(m, d))
    clock("mj_fwdPosition", lambda: mujoco.mj_fwdPosition(m, d))
    clock("mj_fwdVelocity", lambda: mujoco.mj_fwdVelocity(m, d))
    clock("mj_fwdActuation", lambda: mujoco.mj_fwdActuation(m, d))

    def inverse_constraint():
        d.qacc[:] = 0.0
        mujoco.mj_invConstraint(m, d)

    clock("mj_invConstraint", inverse_constraint)
    clock("check_forward", lambda: (mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_POS, 0),
                                    mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)))
    clock("mj_forward", lambda: mujoco.mj_forward(m, d))

    def inverse():
        d.qacc[:] = 0.0
        mujoco.mj_inverse(m, d)

    clock("mj_inverse", inverse)
    clock("dense_actuator_moment", lambda: dense_actuator_moment(m, d))
    clock("coordinate_jacobian", lambda: model.coordinate_jacobian(d.qpos))
    table, ids = model.muscle_curve_table, model.muscle_actuator_ids
    clock("muscle_curves", lambda: table.at(d.actuator_length[ids]))
    clock("musculoskeletal_statics", lambda: musculoskeletal_statics(model, posture, loads=loads, data=d))
    return out


def _sizes(model) -> str:
    m = model.mj_model
    kinds = [mujoco.mjtWrap(int(t)) for t in m.wrap_type]
    sites = sum(k == mujoco.mjtWrap.mjWRAP_SITE for k in kinds)
    geoms = sum(k in (mujoco.mjtWrap.mjWRAP_SPHERE, mujoco.mjtWrap.mjWRAP_CYLINDER) for k in kinds)
    return (f"{m.nv} dof, {len(model.coordinates)} independent coordinates ({len(model.balanced)} balanced), "
            f"{len(model.couplings)} couplings, {len(model.muscles)} muscles, {m.ntendon} tendons whose paths "
            f"have {m.nwrap} wrap points ({sites} via sites, {geoms} wrapping geoms, {m.nwrap - sites - geoms} "
            f"other)")


def _label(backend: str, check: bool) -> str:
    return f"{backend}, {'check' if check else 'no check'}"


def run(batch: int, single_repeats: int) -> str:
    from limbsim.solve.fast_one import kernels  # noqa: PLC0415

    from limbsim.solve.mujoco_compiled_loop import compiled as compiled_loop  # noqa: PLC0415

    compiled = kernels() is not None
    loop_note = ("compiled here" if compiled_loop() is not None
                 else "not available here: the Python loop around the compiled row ran")
    lines = ["# limbsim's generic path on MyoSuite's models against a SciPy SLSQP loop", ""]
    lines += [f"Written by `python benchmarks/myo.py{' --quick' if batch < 100 else ''}` on {platform.machine()} "
              f"({os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} when it started), "
              f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}, one BLAS thread, the dual "
              f"Newton kernels {'compiled by numba' if compiled else 'in numpy (no numba)'}. Ratios are of "
              "methods measured in this run on the same postures and statics; times are CPU time of the one thread "
              "that runs everything (`time.thread_time`; on an idle machine the wall clock is the same), the best of "
              f"at least {single_repeats} repeats (one posture) or {BATCH_REPEATS} (batches) and of "
              f"{MEASURE_S:g} s of calls, after {WARMUP_S:g} s of untimed calls. SLSQP works on F/F0 with the "
              f"objective scaled to order one and ftol {SLSQP_FTOL:g}: on forces in N it stops early "
              "(Σ(F/F0)²) or fails (Σσ³), on F/F0 it converges to the same optimum (*max |ΔF|* below).", "",
              "*End to end* is `MuJoCoMuscleSolver.solve`: the statics (MuJoCo at the posture: moment arms, "
              "gravity, load, MuJoCo's muscle curves), the force sharing and the activations; *check* adds the "
              "closed-loop check that is on by default (`check=True`: MuJoCo's forward dynamics with the "
              "activations and the loads, from the statics' position stage); *no check* is `check=False`. "
              "The SLSQP loop is statics + SLSQP + activations, without a check.", ""]
    models = _models()
    for name, model, _ in models:
        lines.append(f"- **{name}**: {_sizes(model)}.")
    lines.append("")
    single_rows, batch_rows, split_rows = [], [], []
    measured = {}  # (model, objective) -> {"single": {...}, "batch": {...}} [s per posture]
    for name, model, loads in models:
        postures = _postures(model, batch)
        for objective in OBJECTIVES:
            solvers = {key: _solver(model, objective, *key) for key in SOLVERS}
            single = {key: _best(lambda s=s: s.solve(postures[0], loads), single_repeats)
                      for key, s in solvers.items()}
            single["SLSQP"] = _best(lambda: _slsqp_loop(model, loads, postures[:1], objective), single_repeats)
            single_rows.append([name, OBJECTIVE_LABEL[objective]]
                               + [f"{1e6 * single[key]:.0f}" for key in SOLVERS] + [f"{1e6 * single['SLSQP']:.0f}"]
                               + [f"{single['SLSQP'] / single[('fast', True)]:.1f}x",
                                  f"{single['SLSQP'] / single[('fast', False)]:.1f}x"])
            runs = {key: _best(lambda s=s: s.solve(postures, loads), BATCH_REPEATS) / batch
                    for key, s in solvers.items()}
            runs["SLSQP"] = _best(lambda: _slsqp_loop(model, loads, postures, objective), BATCH_REPEATS) / batch
            measured[(name, objective)] = {"single": single, "batch": runs}
            fast = solvers[("fast", True)].solve(postures, loads)
            reference = solvers[("reference", True)].solve(postures, loads)
            _, sf, sok = _slsqp_loop(model, loads, postures, objective)
            lok, rok = fast.success, reference.success
            lf = np.asarray(fast.forces_N)
            both = lok & sok
            diff = float(np.nanmax(np.abs(lf[both] - sf[both]))) if both.any() else float("nan")
            agree = lok & rok
            ref_diff = float(np.nanmax(np.abs(lf[agree] - np.asarray(reference.forces_N)[agree]))) \
                if agree.any() else float("nan")
            fmax = np.array([mu.fmax_N for mu in model.muscles])
            value = (lambda f: np.sum((f / fmax) ** 2, axis=1)) if objective == "F03" else \
                (lambda f: np.sum((f / (fmax / SPECIFIC_TENSION_PA)) ** 3, axis=1))
            gap = float(np.max((value(sf[both]) - value(lf[both])) / value(lf[both]))) if both.any() else float("nan")
            batch_rows.append([name, OBJECTIVE_LABEL[objective], str(batch)]
                              + [f"{1e6 * runs[key]:.0f}" for key in SOLVERS] + [f"{1e6 * runs['SLSQP']:.0f}"]
                              + [f"{runs['SLSQP'] / runs[('fast', True)]:.1f}x",
                                 f"{runs['SLSQP'] / runs[('fast', False)]:.1f}x",
                                 f"{int(lok.sum())}/{int(rok.sum())}/{int(sok.sum())}", f"{ref_diff:.1e}",
                                 f"{diff:.1e}", f"{gap:.1e}"])
            stages = _fast_stages(model, loads, postures, objective)
            split_rows.append([name, OBJECTIVE_LABEL[objective]] + [f"{1e6 * stages[k]:.0f}" for k in stages]
                              + [f"{1e6 * sum(stages.values()):.0f}", f"{1e6 * runs[('fast', True)]:.0f}"])
            print(f"{name} {objective}: done", file=sys.stderr, flush=True)

    def table(header, rows):
        return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
            ["| " + " | ".join(r) + " |" for r in rows] + [""]

    heads = [f"{_label(*key)} [µs]" for key in SOLVERS] + ["SLSQP loop [µs]"]
    lines += ["## One posture, end to end", "", "`solver.solve(posture, loads)` of the first posture, best of at least "
              f"{single_repeats} calls and {MEASURE_S:g} s; *SLSQP / fast*: the SLSQP loop's time over the fast backend's, with and "
              "without the check.", ""]
    lines += table(["model", "objective"] + heads + ["SLSQP / fast, check", "SLSQP / fast, no check"], single_rows)
    lines += [f"## A batch of {batch} postures, one after the other (one thread)", "",
              f"`solver.solve(postures, loads)`, µs per posture, best of {BATCH_REPEATS}. The fast backend "
              "runs a batch (and one posture, a batch of one) as one compiled call that runs MuJoCo's C "
              f"functions itself ({loop_note}; `limbsim.solve.mujoco_compiled_loop`); the reference "
              "backend posture by posture.", ""]
    lines += table(["model", "objective", "postures"] + heads
                   + ["SLSQP / fast, check", "SLSQP / fast, no check", "solved fast/reference/SLSQP",
                      "max |ΔF| fast-reference [N]", "max |ΔF| fast-SLSQP [N]", "max objective gap"], batch_rows)
    lines += ["*objective gap*: (SLSQP's objective - fast's) / fast's, over the postures both solved; "
              "positive = limbsim's optimum is lower.", ""]
    lines += ["## Where the time goes", "", "The stages per posture over the batch (µs, best of "
              f"{BATCH_REPEATS}) of the path the fast backend falls back to where its compiled loop does not "
              "settle a posture (statics, force sharing, activations and check as separate calls from "
              "Python, as `MuJoCoMuscleSolver._solve_one` makes them); *end to end* is the batch's time "
              "per posture above, by the compiled loop:", ""]
    lines += table(["model", "objective", "statics", "force sharing", "activations", "check", "sum",
                    "end to end, check"], split_rows)
    lines += ["Inside the statics and the check, MuJoCo's calls at the first posture (µs per call, best of 3 "
              f"means of {STAGE_REPEATS}); `mj_fwdPosition` includes `mj_kinematics`, `mj_tendon` (tendon lengths "
              "along their wrap paths) and `mj_transmission` (actuator lengths and moments). The statics run "
              "`mj_fwdPosition`, `mj_fwdVelocity` (at qvel = 0: passive forces and gravity by `mj_rne`), "
              "`mj_fwdActuation` and `mj_invConstraint` (limits at qacc = 0); `check_forward` is the check's "
              "two `mj_forwardSkip` calls; `mj_forward` and `mj_inverse` (what the statics called before) are "
              "for comparison. `musculoskeletal_statics` is the whole statics with its Python:", ""]
    stage_rows, stage_times = [], {}
    for name, model, loads in models:
        t = stage_times[name] = _stage_times(model, _postures(model, 1)[0], loads)
        stage_rows.append([name] + [f"{1e6 * t[k]:.1f}" for k in STAGES])
    lines += table(["model"] + list(STAGES), stage_rows)
    arm = stage_times["myoArm"]
    mujoco_statics = sum(arm[k] for k in ("mj_fwdPosition", "mj_fwdVelocity", "mj_fwdActuation", "mj_invConstraint"))
    lines += ["## Summary of this run", "",
              "- One posture, fast backend, SLSQP loop's time over it: "
              + "; ".join(f"{r[0]} {r[1]} {r[-2]} with the check, {r[-1]} without" for r in single_rows) + ".",
              "- Largest force difference between the fast and the reference backend "
              f"{max(float(r[-3]) for r in batch_rows):.1e} N; objective gap to SLSQP at most "
              f"{max(float(r[-1]) for r in batch_rows):.1e}.",
              f"- myoArm's statics: MuJoCo's calls are {1e6 * mujoco_statics:.0f} µs of "
              f"{1e6 * arm['musculoskeletal_statics']:.0f} µs; `mj_tendon` (the {models[1][1].mj_model.ntendon} "
              f"tendon paths and their {models[1][1].mj_model.nwrap} wrap points) is "
              f"{100 * arm['mj_tendon'] / arm['mj_fwdPosition']:.0f} % of `mj_fwdPosition`.", ""]
    lines += _goal_lines(measured, batch)
    return "\n".join(lines).rstrip("\n") + "\n"


GOALS = (
    # (model, what, limit, kind): kind "time" is an upper bound [s], "ratio" a lower bound
    ("myoElbow", "single", 50e-6, "time"),
    ("myoElbow", "single", 10.0, "ratio"),
    ("myoArm", "single", 300e-6, "time"),
    ("myoArm", "batch", 150e-6, "time"),
    ("myoArm", "batch", 20.0, "ratio"),
)
"""Issue #21's speed goals on the models users bring. Each is read against the fast backend
with the closed-loop check on (``check=True``, the default: what a user gets); the value
without it (``check=False``) is shown beside it. A ratio is the SLSQP loop's time per posture
over the fast backend's, on the same postures (one posture: the first; batch: the batch)."""


def _goal_lines(measured, batch: int) -> list[str]:
    rows = []
    for model, what, limit, kind in GOALS:
        for objective in OBJECTIVES:
            times = measured.get((model, objective))
            if times is None:
                continue
            t = times[what]
            if kind == "time":
                values = [t[("fast", check)] for check in (True, False)]
                shown = [f"{1e6 * v:.0f} µs" for v in values]
                goal = f"<= {1e6 * limit:.0f} µs"
                met = values[0] <= limit
            else:
                values = [t["SLSQP"] / t[("fast", check)] for check in (True, False)]
                shown = [f"{v:.1f}x" for v in values]
                goal = f">= {limit:.0f}x the SLSQP loop"
                met = values[0] >= limit
            where = "one posture" if what == "single" else f"batch of {batch}, per posture"
            rows.append([model, where, goal, OBJECTIVE_LABEL[objective], shown[0], shown[1],
                         "met" if met else "not met"])
    head = ["model", "measured on", "goal", "objective", "check on (default)", "check off",
            "goal, check on"]
    return (["## Issue #21's goals", "",
             "Each goal is read against the fast backend **with the closed-loop check on** "
             "(`check=True`, the default: what a user gets); *check off* (`check=False`) is shown "
             "beside it. Ratios are the SLSQP loop's time over the fast backend's on the same "
             "postures. Times are this run's (see the machine's load above).", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            + ["| " + " | ".join(r) + " |" for r in rows] + [""])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20-posture batches (a few seconds)")
    args = parser.parse_args(argv)
    try:
        import myo_sim  # noqa: F401, PLC0415
    except ImportError:
        print('error: the MyoSuite models need the myo extra: pip install -e ".[myo]"', file=sys.stderr)
        return 1
    warnings.filterwarnings("ignore", message=".*empty prefix.*")
    batch, repeats = (20, 5) if args.quick else (100, 15)
    text = run(batch, repeats)
    out = HERE / ("results_myo_quick.md" if args.quick else "results_myo.md")
    out.write_text(text, encoding="utf-8")
    print(text)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
