"""Measure why limbsim's Arm26 static optimisation differs from OpenSim's (docs/motion.md's table).

Runs ``limbsim.solve_motion`` on MyoConverter's Arm26 over the recorded elbow flexion and compares
the activations with OpenSim's ``OutputReference`` and, when OpenSim 4.6 is installed in its own
venv (``--opensim-python``, ``pip install opensim`` there), with OpenSim 4.6 itself: its
``AnalyzeTool`` on the same setup file, and its moment arms (``Muscle.computeMomentArm``), the
central differences ``-dL/dq`` of its ``getLength`` and its lengths at the motion's filtered
coordinates. Prints the rows of the table and the numbers of the causes::

    python scripts/motion_arm26_opensim_causes.py --opensim-python /work/venv-opensim/bin/python
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from limbsim.motion import compute_kinematics, read_motion, read_sto, solve_motion
from limbsim.motion.frame_sharing import solve_frames

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT.parent / "shared" / "reference" / "arm26"
REFERENCE = ARM26 / "opensim" / "OutputReference" / "StaticOptimization" / "PhysiologicalResults"
FD_STEP = 1e-6  # rad; central differences of OpenSim's getLength: error ~ step² * L''' ~ 1e-12 m

OPENSIM_CHILD = r"""
import sys, numpy as np, opensim as osim
workdir, q_file = sys.argv[1], sys.argv[2]
tool = osim.AnalyzeTool(workdir + '/arm26_Setup_StaticOptimization.xml')
tool.setResultsDir(workdir + '/out')
tool.run()
model = osim.Model(workdir + '/arm26.osim')
state = model.initSystem()
coords = [model.getCoordinateSet().get(n) for n in ('r_shoulder_elev', 'r_elbow_flex')]
muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
q = np.load(q_file)
n, h = q.shape[0], float(sys.argv[3])
arm = np.zeros((n, 2, len(muscles))); fd = np.zeros_like(arm); length = np.zeros((n, len(muscles)))
for f in range(n):
    for c, v in zip(coords, q[f]):
        c.setValue(state, float(v), False)
    model.realizePosition(state)
    for k, m in enumerate(muscles):
        length[f, k] = m.getLength(state)
        for j, c in enumerate(coords):
            arm[f, j, k] = m.computeMomentArm(state, c)
    for j, c in enumerate(coords):
        for sign in (1, -1):
            c.setValue(state, float(q[f, j] + sign * h), False)
            model.realizePosition(state)
            fd[f, j] -= sign * np.array([m.getLength(state) for m in muscles]) / (2 * h)
        c.setValue(state, float(q[f, j]), False)
np.savez(workdir + '/arms.npz', arm=arm, fd=fd, length=length,
         names=np.array([m.getName() for m in muscles]))
"""


def _like_the_osim(path: Path) -> mujoco.MjModel:
    """The conversion with its joint damping and armature removed, the osim's gravity, the base
    turned by exactly 90 deg and the osim's masses (as tests/test_motion_inverse_dynamics.py)."""
    text = (ARM26 / "opensim" / "arm26.osim").read_text()
    m = mujoco.MjModel.from_xml_path(str(path))
    m.dof_damping[:] = 0.0
    m.dof_armature[:] = 0.0
    gravity = np.array(re.search(r"<gravity>([^<]+)</gravity>", text)[1].split(), float)
    m.opt.gravity[:] = [0.0, 0.0, -np.linalg.norm(gravity)]
    m.body_quat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")] = [
        math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0]
    for body in ("r_humerus", "r_ulna_radius_hand"):
        block = re.search(rf'<Body name="{body}">(.*?)</Body>', text, re.S)[1]
        m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)] = float(
            re.search(r"<mass>([^<]+)</mass>", block)[1])
    return m


def _row(label: str, ours: np.ndarray, theirs: np.ndarray, names: list[str]) -> None:
    d = ours - theirs
    cells = " | ".join(f"{math.sqrt(np.mean(d[:, i] ** 2)):.2g} / {np.abs(d[:, i]).max():.2g}"
                       for i in range(len(names)))
    print(f"| {label} | {cells} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--opensim-python", type=Path, default=None,
                        help="python of a venv with OpenSim 4.6 (pip install opensim)")
    args = parser.parse_args(argv)
    mjcf = ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"
    model = mujoco.MjModel.from_xml_path(str(mjcf))
    motion = read_motion(ARM26 / "opensim" / "arm26_InverseKinematics.mot", model)
    reference = read_sto(REFERENCE / "arm26_StaticOptimization_activation.sto")
    names = list(reference.labels[1:])
    ref = reference.data[:, 1:]
    print("| run | " + " | ".join(names) + " |")
    floor = solve_motion(model, motion, lowpass_hz=6.0, like="opensim")
    order = [floor.muscle(n) for n in names]
    _row("limbsim a >= 0.01 vs the reference", floor.activation[:, order], ref, names)
    bare = solve_motion(model, motion, lowpass_hz=6.0, like="opensim", min_activation=0.0)
    _row("limbsim a >= 0 vs the reference", bare.activation[:, order], ref, names)
    if args.opensim_python is None or not args.opensim_python.exists():
        print("(OpenSim 4.6 not given or not found: --opensim-python; the rest needs it)")
        return 0
    with tempfile.TemporaryDirectory() as work:
        for name in ("arm26.osim", "arm26_InverseKinematics.mot",
                     "arm26_Setup_StaticOptimization.xml"):
            shutil.copy(ARM26 / "opensim" / name, work)
        q_file = Path(work) / "q.npy"
        np.save(q_file, compute_kinematics(motion, lowpass_hz=6.0).q)
        subprocess.run([str(args.opensim_python), "-c", OPENSIM_CHILD, work, str(q_file),
                        repr(FD_STEP)], check=True, capture_output=True, cwd=work)
        out = Path(work) / "out"
        a46 = read_sto(out / "arm26_StaticOptimization_activation.sto").data[:, 1:]
        f46 = read_sto(out / "arm26_StaticOptimization_force.sto").data[:, 1:]
        osim = dict(np.load(Path(work) / "arms.npz"))
    assert list(osim["names"]) == names
    _row("OpenSim 4.6 vs the reference", a46, ref, names)
    _row("limbsim like=opensim vs OpenSim 4.6", floor.activation[:, order], a46, names)
    fa46 = f46 / a46
    rel = floor.force_per_activation_N[:, order] / fa46 - 1.0
    print("force per activation, MuJoCo / OpenSim 4.6 - 1: mean", rel.mean(0).round(3),
          "min", rel.min(0).round(3), "max", rel.max(0).round(3))
    like = _like_the_osim(mjcf)
    solved = solve_motion(like, read_motion(ARM26 / "opensim" / "arm26_InverseKinematics.mot",
                                            like), lowpass_hz=6.0, like="opensim")
    n = solved.n_frames
    for label, arms in (("OpenSim 4.6's force per activation, MuJoCo's moment arms",
                         solved.moment_arm_m[:, :, order]),
                        ("OpenSim 4.6's force per activation and computeMomentArm",
                         osim["arm"])):
        y, _, _, outcome = solve_frames(np.ascontiguousarray(arms * fa46[:, None, :]),
                                        np.ascontiguousarray(solved.id_torque),
                                        np.full((n, 6), 0.01), np.ones((n, 6)), np.ones(6), 2.0,
                                        True)
        assert np.all(outcome == 0)
        _row(label + " vs 4.6", y, a46, names)
        residual = np.einsum("nck,nk->nc", arms, f46) - solved.id_torque
        print("   OpenSim 4.6's forces on these moment arms miss the torque by (RMS, max) N m:",
              np.sqrt((residual ** 2).mean(0)).round(5), np.abs(residual).max(0).round(5))
    d = solved.moment_arm_m[:, :, order] - osim["arm"]
    print("MuJoCo -dL/dq minus OpenSim computeMomentArm, mm (mean, max |.|), shoulder / elbow:")
    for j in range(2):
        print("  ", dict(zip(names, (d[:, j].mean(0) * 1e3).round(3))),
              (np.abs(d[:, j]).max(0) * 1e3).round(3))
    lengths = solved.mtu_length_m[:, order] - osim["length"]
    print("MuJoCo minus OpenSim length, mm (mean):", (lengths.mean(0) * 1e3).round(3))
    e = osim["arm"] - osim["fd"]
    print("OpenSim computeMomentArm minus -dL/dq, mm (max |.|), shoulder / elbow:",
          (np.abs(e[:, 0]).max(0) * 1e3).round(4), (np.abs(e[:, 1]).max(0) * 1e3).round(4))
    return 0


if __name__ == "__main__":
    sys.exit(main())
