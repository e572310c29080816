"""Per-frame time of :func:`limbsim.statics.joint_reactions.joint_reactions` (a measurement, not a test).

Usage::

    python benchmarks/joint_reactions_speed.py [--frames 200] [--repeats 5]

Arm26 (OpenSim's example converted to MJCF, the model ``solve_motion(reactions=True)`` runs on)
and myoArm, static (qvel = qacc = 0) and moving (random qvel, qacc); random postures within the
joint ranges and random muscle tensions. Prints the best of ``--repeats`` calls over
``--frames`` frames, divided by the frames, and one single-frame call; then
:func:`limbsim.solution_reactions` of one solved posture (what ``limbsim solve --json`` adds) on
the paper's arm and myoArm, the fastest and the median of 20 calls.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

import limbsim
from limbsim.statics.joint_reactions import joint_reactions
from limbsim.statics.general import SiteLoad

ARM26 = "/work/shared/reference/arm26/mujoco/arm26_cvt3_mj3.xml"


def _inputs(m: mujoco.MjModel, k: int, frames: int, moving: bool, rng: np.random.Generator):
    qpos = np.repeat(m.qpos0[None], frames, 0)
    for j in range(m.njnt):
        if m.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            low, high = m.jnt_range[j] if m.jnt_limited[j] else (-1.0, 1.0)
            qpos[:, m.jnt_qposadr[j]] = rng.uniform(low, high, frames)
    forces = rng.uniform(0.0, 200.0, (frames, k))
    qvel = rng.normal(0.0, 1.0, (frames, m.nv)) if moving else None
    qacc = rng.normal(0.0, 5.0, (frames, m.nv)) if moving else None
    return qpos, forces, qvel, qacc


def _best(call, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    cases = [("Arm26", mujoco.MjModel.from_xml_path(ARM26)), ("myoArm", limbsim.load_model("myoarm"))]
    for label, model in cases:
        m = model if isinstance(model, mujoco.MjModel) else model.mj_model
        k = (len(model.muscle_names) if not isinstance(model, mujoco.MjModel)
             else sum(m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON for i in range(m.nu)))
        for moving in (False, True):
            q, f, v, a = _inputs(m, k, args.frames, moving, rng)
            batch = _best(lambda: joint_reactions(model, q, f, qvel=v, qacc=a), args.repeats)
            one = _best(lambda: joint_reactions(model, q[0], f[0],
                                                qvel=None if v is None else v[0],
                                                qacc=None if a is None else a[0]),
                        args.repeats * 10)
            print(f"{label:7s} {'moving' if moving else 'static':7s} "
                  f"{1e3 * batch / args.frames:7.3f} ms/frame over {args.frames} frames, "
                  f"{1e3 * one:7.3f} ms one frame")
    postures = [("paper arm", limbsim.load_model(), [limbsim.downward_load(30.0)],
                 [0.0, np.pi / 2, 0.0]),
                ("myoArm", cases[1][1], [SiteLoad("mc3_head_r", (0.0, 0.0, -30.0))],
                 {"shoulder_elv_r": 1.0, "elbow_flexion_r": np.pi / 2, "pro_sup_r": 1.2})]
    for label, model, loads, angles in postures:
        sol = limbsim.PostureSolver(model).solve(angles, loads)
        runs = []
        for _ in range(20):
            start = time.perf_counter()
            limbsim.solution_reactions(model, sol, loads)
            runs.append(time.perf_counter() - start)
        print(f"solution_reactions, {label}: fastest {1e3 * min(runs):.2f} ms, median "
              f"{1e3 * float(np.median(runs)):.2f} ms of 20")


if __name__ == "__main__":
    main()
