"""limbsim: muscle forces and Hill-type activations that hold a loaded upper-limb posture.

A three-segment (arm, forearm, hand) sagittal-plane model after Valdmanová and Čechová (2013),
with MoBL-ARMS anatomy, MuJoCo statics and cvxpy force sharing. See the README for the
conventions; :mod:`limbsim.statics.mechanics` owns the signs.
"""

from limbsim import interrupt as _interrupt  # first: Ctrl-C while importing the rest

_interrupt.guard_startup()

from limbsim import mujoco_import as _mujoco_import  # noqa: F401  (MuJoCo first, MUJOCO_GL care)
from limbsim.statics.mechanics import BodyMoment, PointLoad, Statics, downward_load
from limbsim.models import paper_arm as _paper_arm  # noqa: F401  (registers the arm and its curves by name)
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import (CentreOfMass, Forearm, ModelError, Variant, joint_to_segment_angles,
                                     segment_to_joint_angles)
from limbsim.model.loading import load_model
from limbsim.models.paper_arm.hill import HillParameters, MuscleParameters
from limbsim.muscles.muscle_model import HillState
from limbsim.sharing import Bounds, ForceSharingProblem, Objective, SharingResult, Status
from limbsim.solve.posture_solver import Backend, PostureBatch, PostureSolution, PostureSolver, solve_posture
from limbsim.statics.batched import BodyMomentArray, PointLoadArray
from limbsim.model.musculoskeletal import load_musculoskeletal, MissingExtraError, ModelLoadError, SiteSpec
from limbsim.model.package import ModelPackage
from limbsim.statics.general import SiteLoad
from limbsim.solve.closed_loop import BalanceCheck, check_balance
from limbsim.statics.engine import StaticsEngine, compute_statics
from limbsim.models.paper_arm.curves import CurveChoice
from limbsim.motion.static_optimisation import MotionSolution, solve_motion
from limbsim.statics.joint_reactions import JointReactions, solution_reactions  # not joint_reactions:
#   that name would hide the module limbsim.statics.joint_reactions (import limbsim.statics.joint_reactions as m)
from limbsim.statics.glenohumeral import GlenohumeralStability, glenohumeral_stability


__all__ = [
    "BalanceCheck",
    "MissingExtraError",
    "ModelLoadError",
    "Model",
    "ModelPackage",
    "SiteLoad",
    "SiteSpec",
    "check_balance",
    "load_musculoskeletal",
    "Backend",
    "BodyMoment",
    "BodyMomentArray",
    "PointLoadArray",
    "PostureBatch",
    "Bounds",
    "CentreOfMass",
    "CurveChoice",
    "Forearm",
    "ForceSharingProblem",
    "HillParameters",
    "HillState",
    "ModelError",
    "MotionSolution",
    "MuscleParameters",
    "Objective",
    "PointLoad",
    "PostureSolution",
    "PostureSolver",
    "SharingResult",
    "Statics",
    "StaticsEngine",
    "Status",
    "Variant",
    "compute_statics",
    "downward_load",
    "joint_to_segment_angles",
    "load_model",
    "segment_to_joint_angles",
    "solve_motion",
    "solve_posture",
    "JointReactions",
    "solution_reactions",
    "GlenohumeralStability",
    "glenohumeral_stability",
]

__version__ = "0.1.0"
