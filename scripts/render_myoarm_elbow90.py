"""Regenerate renders/myoarm_elbow90.png: MyoSuite's arm holding 30 N at the hand, elbow 90°.

The load is that of tests/test_musculoskeletal_myo.py; the posture is the paper's position 3: arm hanging (shoulder
elevation 0), elbow flexed 90°, forearm supinated as in the paper (pro_sup_r = -90°: in myoArm a positive pro_sup_r
pronates, PT and PQ shorten), 30 N straight down at
the head of the 3rd metacarpal (a site added with SiteSpec at the origin of the proximal phalanx
3proxph_r), the seven arm coordinates balanced and the hand's coordinates locked. The
activations come from static optimisation (sum of squared normalised forces, physiological
bounds) with MuJoCo's own muscle curves; the view is from the front-right (see VIEW). Run:
``MUJOCO_GL=egl python scripts/render_myoarm_elbow90.py [OUT.png]`` (needs the myo extra).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from limbsim.model.musculoskeletal import load_musculoskeletal, SiteSpec
from limbsim.statics.general import SiteLoad, musculoskeletal_statics
from limbsim.muscles.mujoco_muscle import activation_from_force
from limbsim.render import MujocoView, render_posture_image
from limbsim.sharing import ForceSharingProblem, Objective

HAND_SITE = "mc3_head_r"
ARM_COORDINATES = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r",
                   "pro_sup_r", "deviation_r", "flexion_r")
POSTURE = {"shoulder_elv_r": 0.0, "elbow_flexion_r": np.pi / 2, "pro_sup_r": -np.pi / 2}
LOAD = SiteLoad(HAND_SITE, (0.0, 0.0, -30.0))  # N, straight down
# From the front-right and a little above (the default view is the right side, azimuth 0): the
# elbow flexors run across the front of the elbow and hide behind the bones in a side view.
VIEW = MujocoView(azimuth_rad=np.radians(25.0), elevation_rad=np.radians(-10.0))
OUT = Path(__file__).resolve().parent.parent / "renders" / "myoarm_elbow90.png"


def main(out: Path = OUT) -> int:
    import myo_sim

    spec = myo_sim.load_spec("myoarm")
    head = tuple(float(v) for v in spec.body("3proxph_r").pos)
    full = load_musculoskeletal(spec, sites=[SiteSpec(HAND_SITE, "thirdmc_r", head)])
    hand = [c for c in full.coordinate_names if c not in ARM_COORDINATES]
    model = load_musculoskeletal(full.mj_model, locked=hand)
    statics = musculoskeletal_statics(model, POSTURE, loads=[LOAD])
    problem = ForceSharingProblem(
        muscle_names=model.muscle_names, joint_names=model.balanced,
        fmax_N=[mu.fmax_N for mu in model.muscles], pcsa_m2=np.ones(len(model.muscles)),
        objective=Objective.SUM_SQUARED_NORMALIZED_FORCE, bounds="physiological")
    result = problem.solve(statics.moment_arms_m, statics.required_torque_Nm,
                           active_force_N=statics.curves.active_force_N,
                           passive_force_N=statics.curves.passive_force_N)
    if not result.success:
        print(f"not solved: {result.message}", file=sys.stderr)
        return 1
    activations = activation_from_force(statics.curves, result.forces_N)
    path = render_posture_image(model, POSTURE, activations, out, loads=[LOAD], view=VIEW,
                                label="MYOARM ELBOW 90 DEG, 30 N")
    top = np.argsort(activations)[::-1][:5]
    print(f"wrote {path}; most active: "
          + ", ".join(f"{model.muscle_names[k]} {activations[k]:.2f}" for k in top))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT))
