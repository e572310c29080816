"""Static optimisation over a recorded motion: limbsim against OpenSim 4.6 and a SciPy SLSQP loop.

Usage::

    python benchmarks/motion.py                      # writes benchmarks/results_motion.md
    python benchmarks/motion.py --myoarm-frames 10000 --out /tmp/results_motion.md

Measured in one run (these are measurements, not tests):

1. **Arm26, the whole recorded motion** (OpenSim's example: 121 frames, elbow 0 -> 90 deg, 6 Hz
   low-pass, ``like="opensim"``), per frame:

   * limbsim: :func:`limbsim.solve_motion` from the read :class:`~limbsim.motion.Motion`:
     filtering, speeds and accelerations, inverse dynamics, MTU lengths, velocities and moment
     arms, force sharing of every frame (warm-started dual Newton), activations; best of
     ``--repeats`` after one warm-up call (numba compiles on the first call: its time is given
     apart). Reading the ``.mot`` is timed apart too.
   * OpenSim 4.6: ``AnalyzeTool(arm26_Setup_StaticOptimization.xml).run()`` (its own filtering,
     splines, inverse dynamics and optimizer) in a subprocess with the interpreter of a separate
     venv (``--opensim-python``, default ``/work/venv-opensim/bin/python``; ``pip install
     opensim`` there); best of ``--repeats`` calls of ``run()``, each on a new tool (building the
     tool, which loads the model, is timed apart; a third ``run()`` of one tool crashes OpenSim
     4.6 with a segmentation fault here). The column is skipped when that interpreter or
     its ``opensim`` is absent.
   * SLSQP, **like for like**: the leanest straightforward pipeline on the same road, timed
     whole from the same :class:`~limbsim.motion.Motion`: limbsim's
     :func:`~limbsim.motion.compute_kinematics` (the same filter and spline), then per frame
     MuJoCo's statics straight from the model (``mj_inverse`` at ``qpos, qvel, qacc``: the
     torque; ``actuator_moment`` densified: the moment arms; ``mju_muscleGain`` per muscle at
     its length and velocity: the force per activation ``F0 FL FV``), then a
     ``scipy.optimize.minimize(method="SLSQP")`` loop on ``x = F / F0`` (the formulation that
     converges: in newtons SLSQP's absolute ``ftol`` stops early, see
     :func:`limbsim.sharing.solve_slsqp`): ``min sum (x F0 / F_a)^2`` (= ``sum a^2``, of order
     0.01-1: the objective scaled to order one) s.t. ``(R F0) x = tau``, ``0.01 F_a / F0 <= x <=
     F_a / F0``, the analytic gradient and Jacobian, each frame started from the previous frame's
     answer. Its ``MjData`` is made once outside the timing. The largest activation difference
     from limbsim is given (the same problem solved).
   * each side's **force sharing alone** is shown too: limbsim's ``timings["sharing"]`` (the
     muscle curves, the problem's set-up, the compiled dual Newton and its checks) and the SLSQP
     loop alone.

2. **myoArm, long synthetic motions in bounded memory**: ``elbow_flexion_r`` flexing 0.3 <->
   1.8 rad with a 2 s period at 100 Hz (the other coordinates held at their defaults; gravity),
   ``--myoarm-frames`` frames (default 1e5) and a tenth of that, each in a fresh subprocess,
   solved by :func:`limbsim.motion.motion_chunks.solve_in_chunks` (chunks of 2000 frames, in the
   process, parts on disk, then joined into one netCDF file, keeping in memory what ``limbsim
   motion`` keeps for its ``.sto`` files and plot: activation, force, q, status): wall time,
   peak RSS (``ru_maxrss`` after the join) and the file's size. Bounded memory means the peak RSS does not grow with
   the frames while the file does.

BLAS threads are pinned to one, as in ``benchmarks/run.py``. The machine is shared: run it when
it is quiet, and read the ratios rather than the absolute times.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT.parent / "shared" / "reference" / "arm26"
MODEL = ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"
OPENSIM_DIR = ARM26 / "opensim"
MOTION = OPENSIM_DIR / "arm26_InverseKinematics.mot"
OPENSIM_PYTHON = Path("/work/venv-opensim/bin/python")
GOAL_VS_OPENSIM = 100.0
GOAL_US_PER_FRAME = 90.0
GOAL_VS_SLSQP = 20.0
SLSQP_FTOL = 1e-10  # on an objective of order 0.01-1 (activations squared): converged, not early
CHUNK_FRAMES = 2000
LIMBSIM_REPEATS_PER_REPEAT = 8  # limbsim's run takes milliseconds: more repeats, a steadier best

OPENSIM_SCRIPT = r"""
import json, sys, time
import opensim as osim
setup = sys.argv[1]; repeats = int(sys.argv[2])
builds, runs = [], []
for _ in range(repeats):  # a new tool each time: a third run() of one tool crashes OpenSim 4.6
    t = time.perf_counter(); tool = osim.AnalyzeTool(setup); builds.append(time.perf_counter() - t)
    t = time.perf_counter(); ok = tool.run(); runs.append(time.perf_counter() - t)
    if not ok:
        raise SystemExit("AnalyzeTool.run() returned false")
print(json.dumps({"version": osim.GetVersion(), "build_s": min(builds), "runs_s": runs}))
"""

MYOARM_SCRIPT = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import numpy as np
from limbsim.model.loading import load_generic_model
from limbsim.motion import compute_kinematics, make_motion
from limbsim.motion.motion_chunks import solve_in_chunks, solve_motion_frames
n, out, chunk = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
model = load_generic_model("myoarm")
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = np.arange(n) / 100.0
q = 1.05 - 0.75 * np.cos(2 * np.pi * t / 2.0)
kin = compute_kinematics(make_motion(model.mj_model, t, q[:, None], ["elbow_flexion_r"]),
                         lowpass_hz=6.0)
t1 = time.perf_counter()
r = solve_in_chunks("myoarm", kin, solve=solve_motion_frames, load=load_generic_model,
                    out_dir=out, name="myoarm", chunk_frames=chunk, progress=False,
                    keep=("activation", "force", "q", "status"))  # what limbsim motion keeps
t2 = time.perf_counter()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
status = r.dataset["status"].values.astype(str)
print(json.dumps({"frames": int(status.size), "muscles": int(r.dataset.sizes["muscle"]),
                  "optimal": int(np.count_nonzero(status == "optimal")),
                  "solve_s": t2 - t1, "total_s": t2 - t0, "chunks": r.chunks,
                  "rss_after_model_MB": base / 1024, "peak_rss_MB": peak / 1024,
                  "file_MB": r.path.stat().st_size / 1e6}))
"""


def _limbsim(repeats: int) -> dict:
    import limbsim
    from limbsim.model.loading import load_generic_model
    from limbsim.motion import read_motion

    model = load_generic_model(str(MODEL))
    t = time.perf_counter()
    motion = read_motion(MOTION, model.mj_model)
    read_s = time.perf_counter() - t
    t = time.perf_counter()
    limbsim.solve_motion(model, motion, lowpass_hz=6.0, like="opensim")  # numba compiles
    first_s = time.perf_counter() - t
    runs, stages = [], {}
    for _ in range(repeats):
        t = time.perf_counter()
        solution = limbsim.solve_motion(model, motion, lowpass_hz=6.0, like="opensim")
        runs.append(time.perf_counter() - t)
        for stage, seconds in solution.timings.items():  # where the time goes, best of each
            stages[stage] = min(stages.get(stage, np.inf), seconds)
    ds = solution.to_dataset()
    return {"model": model, "motion": motion, "ds": ds, "frames": int(ds.sizes["time"]),
            "read_s": read_s, "first_s": first_s, "runs_s": runs, "stages_s": stages}


def _slsqp(model, motion, ds, repeats: int) -> dict:
    """The lean SLSQP pipeline, timed whole and its sharing alone (see the module docstring)."""
    import mujoco
    from scipy.optimize import minimize

    from limbsim.motion import compute_kinematics

    mj = model.mj_model
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, str(m)) for m in ds.muscle.values]
    if ids != list(range(mj.nu)) or mj.nq != mj.nv:
        raise RuntimeError("the SLSQP baseline expects every actuator a muscle and hinges only")
    amin = float(ds.attrs["min_activation"])
    lengthrange, acc0 = mj.actuator_lengthrange, mj.actuator_acc0
    gainprm = mj.actuator_gainprm[:, :9]
    per_muscle = [(i, lengthrange[i], float(acc0[i]), gainprm[i]) for i in range(mj.nu)]
    # F0: gainprm[2], or scale / acc0 when it is negative (MuJoCo's rule)
    f0 = np.where(gainprm[:, 2] > 0, gainprm[:, 2], gainprm[:, 3] / acc0)
    d = mujoco.MjData(mj)  # made once, outside the timing (0.5 ms for Arm26's arena)
    moment = np.zeros((mj.nu, mj.nv))
    best_whole, best_sharing, best_statics, answer, failures = np.inf, np.inf, np.inf, None, 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        kin = compute_kinematics(motion, lowpass_hz=6.0)  # the same kinematics as limbsim's
        n = kin.n_frames
        R = np.empty((n, mj.nv, mj.nu))
        tau = np.empty((n, mj.nv))
        fa = np.empty((n, mj.nu))
        for f in range(n):  # MuJoCo statics per frame, straight from the model
            d.qpos[:], d.qvel[:], d.qacc[:] = kin.q[f], kin.qdot[f], kin.qddot[f]
            mujoco.mj_inverse(mj, d)  # Arm26: contacts disabled, no limit reached, no equality
            tau[f] = d.qfrc_inverse
            mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz,
                                    d.moment_rowadr, d.moment_colind)
            R[f] = -moment.T
            length, velocity = d.actuator_length, d.actuator_velocity
            for i, lr, a0, prm in per_muscle:  # F0 FL FV per muscle (no passive: like opensim)
                fa[f, i] = -mujoco.mju_muscleGain(length[i], velocity[i], lr, a0, prm)
        t1 = time.perf_counter()
        x = None
        a_all = np.empty_like(fa)
        failures = 0
        for f in range(n):
            w = f0 / fa[f]
            A = R[f] * f0
            lo, hi = amin / w, 1.0 / w
            x0 = np.clip(x if x is not None else 0.5 * (lo + hi), lo, hi)
            res = minimize(lambda v: float(np.sum((w * v) ** 2)), x0,
                           jac=lambda v: 2.0 * w * w * v, method="SLSQP",
                           bounds=list(zip(lo, hi)),
                           constraints=[{"type": "eq", "fun": lambda v: A @ v - tau[f],
                                         "jac": lambda v: A}],
                           options={"ftol": SLSQP_FTOL, "maxiter": 200})
            failures += not res.success
            x = res.x
            a_all[f] = w * x
        t2 = time.perf_counter()
        best_whole = min(best_whole, t2 - t0)
        best_sharing = min(best_sharing, t2 - t1)
        best_statics = min(best_statics, t1 - t0)
        answer = a_all
    diff = float(np.nanmax(np.abs(answer - ds["activation"].values)))
    return {"best_s": best_whole, "sharing_s": best_sharing, "statics_s": best_statics,
            "failures": failures,
            "max_activation_diff": diff}


def _opensim(python: Path, repeats: int) -> dict | None:
    if not python.is_file():
        return {"skipped": f"no interpreter at {python}"}
    with tempfile.TemporaryDirectory(prefix="limbsim-opensim-") as tmp:
        for name in ("arm26.osim", "arm26_InverseKinematics.mot",
                     "arm26_Setup_StaticOptimization.xml"):
            shutil.copy(OPENSIM_DIR / name, Path(tmp) / name)
        run = subprocess.run([str(python), "-c", OPENSIM_SCRIPT,
                              "arm26_Setup_StaticOptimization.xml", str(repeats)],
                             cwd=tmp, capture_output=True, text=True, timeout=600)
        if run.returncode != 0:
            return {"skipped": f"OpenSim did not run (exit {run.returncode}: "
                               f"{(run.stderr.strip().splitlines() or ['no message'])[-1]})"}
        result = json.loads(run.stdout.strip().splitlines()[-1])
        act = Path(tmp) / "PhysiologicalResults" / "arm26_StaticOptimization_activation.sto"
        if act.is_file():
            from limbsim.motion import read_sto

            result["frames"] = int(read_sto(act).data.shape[0])
        return result


def _myoarm(frames: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="limbsim-myoarm-") as tmp:
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        run = subprocess.run([sys.executable, "-c", MYOARM_SCRIPT, str(frames), tmp,
                              str(CHUNK_FRAMES)], capture_output=True, text=True, env=env,
                             timeout=3600)
        if run.returncode != 0:
            raise RuntimeError(f"the myoArm run of {frames} frames failed: {run.stderr[-2000:]}")
        return json.loads(run.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--myoarm-frames", type=int, default=100_000)
    p.add_argument("--opensim-python", type=Path, default=OPENSIM_PYTHON)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results_motion.md")
    args = p.parse_args(argv)

    load_before = os.getloadavg()[0]
    print("limbsim on Arm26 ...", file=sys.stderr)
    ours = _limbsim(LIMBSIM_REPEATS_PER_REPEAT * args.repeats)
    n = ours["frames"]
    ours_s = min(ours["runs_s"])
    print("the SLSQP pipeline ...", file=sys.stderr)
    slsqp = _slsqp(ours["model"], ours["motion"], ours["ds"], max(1, args.repeats))
    print("OpenSim ...", file=sys.stderr)
    osim = _opensim(args.opensim_python, args.repeats)
    long_runs = []
    for frames in sorted({max(1, args.myoarm_frames // 10), args.myoarm_frames}):
        print(f"myoArm, {frames} frames ...", file=sys.stderr)
        long_runs.append(_myoarm(frames))

    load_after = os.getloadavg()[0]
    us = 1e6 / n
    lines = [
        "# Static optimisation over a motion: limbsim, OpenSim 4.6, SciPy SLSQP",
        "",
        f"Written by `python benchmarks/motion.py` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
        f" ({platform.machine()}, {os.cpu_count()} cores shared with other jobs, Python "
        f"{platform.python_version()}; BLAS threads 1; load average {load_before:.1f} at the "
        f"start, {load_after:.1f} at the end: every time here is slower than on an idle machine, "
        f"the ratios of one run are what to read). See the script's docstring for what is timed.",
        "",
        f"## Arm26, the whole recorded motion ({n} frames, 6 Hz low-pass, `like=\"opensim\"`)",
        "",
        "| method | whole motion | per frame | limbsim is |",
        "|---|---:|---:|---:|",
        f"| limbsim `solve_motion` (filter + derivatives + ID + sharing) | {ours_s * 1e3:.1f} ms | "
        f"{ours_s * us:.0f} us | 1 |",
    ]
    ratios = {}
    if osim is not None and "runs_s" in osim:
        o = min(osim["runs_s"])
        ratios["opensim"] = o / ours_s
        lines.append(f"| OpenSim {osim['version']} `AnalyzeTool.run()` (StaticOptimization) | "
                     f"{o * 1e3:.0f} ms | {o * us:.0f} us | {o / ours_s:.0f}x faster |")
    else:
        lines.append(f"| OpenSim 4.6 | skipped: {osim['skipped'] if osim else 'absent'} | | |")
    ratios["slsqp"] = slsqp["best_s"] / ours_s
    lines.append(f"| SciPy SLSQP pipeline: the same kinematics, MuJoCo statics per frame, SLSQP on "
                 f"F/F0 (whole, like for like) | {slsqp['best_s'] * 1e3:.0f} ms | "
                 f"{slsqp['best_s'] * us:.0f} us | {ratios['slsqp']:.0f}x faster |")
    stages = ours["stages_s"]
    sharing = stages["sharing"]
    lines += [
        "",
        "The force sharing alone (each side's, inside the whole times above):",
        "",
        "| force sharing only | whole motion | per frame | limbsim is |",
        "|---|---:|---:|---:|",
        f"| limbsim (MuJoCo curves FL x FV, set-up, warm-started dual Newton, checks) | "
        f"{sharing * 1e3:.2f} ms | {sharing * us:.1f} us | 1 |",
        f"| SciPy SLSQP loop (`minimize(method=\"SLSQP\")` per frame, warm-started) | "
        f"{slsqp['sharing_s'] * 1e3:.0f} ms | {slsqp['sharing_s'] * us:.0f} us | "
        f"{slsqp['sharing_s'] / sharing:.0f}x faster |",
        "",
        f"- limbsim's first call took {ours['first_s']:.2f} s (numba compiling the frame loop; "
        f"cached on disk for later processes); reading the `.mot` took "
        f"{ours['read_s'] * 1e3:.1f} ms (not in the table).",
        f"- limbsim's stages (best of each over the runs): kinematics (pad, filter, quintic "
        f"spline) {stages['kinematics'] * 1e3:.2f} ms, the MuJoCo pass (inverse dynamics and the "
        f"MTU lengths, velocities and moment arms) {stages['inverse_dynamics'] * 1e3:.2f} ms, "
        f"force sharing {sharing * 1e3:.2f} ms; best of {len(ours['runs_s'])} runs.",
        f"- The SLSQP pipeline's kinematics and statics (everything before its sharing) took "
        f"{slsqp['statics_s'] * 1e3:.1f} ms (best of its runs); its MjData is made once "
        f"outside the timing.",
    ]
    if osim is not None and "runs_s" in osim:
        lines.append(f"- OpenSim: building the AnalyzeTool (loading the model) took "
                     f"{osim['build_s'] * 1e3:.0f} ms (not in the table); runs "
                     f"{', '.join(f'{r * 1e3:.0f}' for r in osim['runs_s'])} ms; it wrote "
                     f"{osim.get('frames', '?')} frames.")
    lines += [
        f"- SLSQP: {slsqp['failures']} frame(s) not reported converged; largest activation "
        f"difference from limbsim {slsqp['max_activation_diff']:.1e}.",
        f"- Goals: >= {GOAL_VS_OPENSIM:.0f}x OpenSim and under {GOAL_US_PER_FRAME:.0f} us per "
        f"frame: {'reached' if ours_s * us < GOAL_US_PER_FRAME and ratios.get('opensim', 0) >= GOAL_VS_OPENSIM else 'not reached'}"
        f" ({ours_s * us:.0f} us per frame"
        + (f", {ratios['opensim']:.0f}x" if "opensim" in ratios else ", OpenSim absent") + "); "
        f">= {GOAL_VS_SLSQP:.0f}x SLSQP: "
        f"{'reached' if ratios['slsqp'] >= GOAL_VS_SLSQP else 'not reached'} "
        f"({ratios['slsqp']:.0f}x).",
        "",
        "## myoArm, long motions through the chunked runner (parts on disk, one netCDF)",
        "",
        "| frames | muscles | chunks | optimal frames | solve + write | per frame | peak RSS | "
        "RSS after loading the model | netCDF file |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in long_runs:
        lines.append(f"| {r['frames']} | {r['muscles']} | {r['chunks']} | {r['optimal']} | "
                     f"{r['solve_s']:.1f} s | {r['solve_s'] / r['frames'] * 1e6:.0f} us | "
                     f"{r['peak_rss_MB']:.0f} MB | {r['rss_after_model_MB']:.0f} MB | "
                     f"{r['file_MB']:.0f} MB |")
    if len(long_runs) == 2:
        a, b = long_runs
        lines += ["", f"Ten times the frames: the file grows {b['file_MB'] / a['file_MB']:.1f}x, "
                      f"the peak RSS {b['peak_rss_MB'] / a['peak_rss_MB']:.2f}x (bounded: one "
                      f"chunk of {CHUNK_FRAMES} frames in memory at a time)."]
    text = "\n".join(lines) + "\n"
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
