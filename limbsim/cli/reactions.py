"""The joint reactions that ``limbsim solve`` (and ``check``) add: JSON keys and a short table.

``--json`` always carries the keys of :meth:`limbsim.statics.joint_reactions.JointReactions.to_json` of
the solved posture (:func:`limbsim.statics.joint_reactions.solution_reactions`; statics, the loads of the
solve), and for a model with the glenoid's body (:data:`limbsim.statics.glenohumeral.GLENOID_BODY`,
myoArm's ``scapula_r``) the keys of
:meth:`limbsim.statics.glenohumeral.GlenohumeralStability.to_json`. When the posture was not solved there
are no muscle forces to take them from: every one of those keys is then present and ``null``
(so a reader finds the same keys whatever the status), and ``joint_reaction_note`` (and
``glenohumeral_note``) says why; they are null when the reactions were computed. A model whose
muscles the reactions cannot take (an actuator on a joint, not a tendon) gets null keys and the
reason the same way: the solve itself is not affected. The text table (``--reactions``) gives
each connection's ``|F|`` and world-frame force. Signs and frames: :mod:`limbsim.statics.joint_reactions`.
"""

from __future__ import annotations

import math
import textwrap
from typing import Any

import mujoco
import numpy as np

from limbsim.cli.common import NOTE_WIDTH, _fixed
from limbsim.statics.glenohumeral import GLENOID_BODY, GlenohumeralStability, glenohumeral_stability
from limbsim.statics.joint_reactions import JointReactions, solution_reactions

__all__ = ["GLENOHUMERAL_NOTE_KEY", "NOTE_KEY", "NOT_SOLVED", "has_glenoid", "print_reactions",
           "reactions_json"]

NOTE_KEY = "joint_reaction_note"
"""Why the reaction keys are null (the posture was not solved, or the model has a muscle the
reactions cannot take); null when they are computed."""

GLENOHUMERAL_NOTE_KEY = "glenohumeral_note"
"""Why the glenohumeral keys are null; null when they are computed (only with a glenoid)."""


def has_glenoid(model: Any) -> bool:
    """Whether the model has the glenoid's body, so its JSON carries the ``glenohumeral_*`` keys."""
    return mujoco.mj_name2id(model.mj_model, mujoco.mjtObj.mjOBJ_BODY, GLENOID_BODY) >= 0


def _none_keys(example: dict[str, Any]) -> dict[str, None]:
    return dict.fromkeys(example)


def _reaction_keys() -> dict[str, None]:
    """The keys of :meth:`JointReactions.to_json`, every value null (from an empty instance, so
    the key list is written once, in ``to_json``)."""
    empty = np.zeros((0, 3))
    rotations = np.zeros((0, 3, 3))
    return _none_keys(JointReactions(
        names=(), joints=(), child_bodies=(), parent_bodies=(), force_N=empty, moment_Nm=empty,
        force_world_N=empty, moment_world_Nm=empty, anchor_world_m=empty,
        child_rotation=rotations, parent_rotation=rotations, joint_axis_world=empty,
        joint_anchor_world_m=empty, all_joints=()).to_json())


def _glenohumeral_keys() -> dict[str, None]:
    """The keys of :meth:`GlenohumeralStability.to_json`, every value null."""
    nan = np.full(3, math.nan)
    return _none_keys(GlenohumeralStability(
        connection="", glenoid_body="", normal=nan, force_N=nan, angle_rad=np.array(math.nan),
        compression_N=np.array(math.nan), shear_N=np.array(math.nan), half_angle_rad=math.nan,
        inside_cone=np.array(False)).to_json())


NOT_SOLVED = "the posture was not solved: there are no muscle forces to take them from"


def _reactions(model: Any, sol: Any, loads: list
               ) -> tuple[JointReactions | None, str | None, Any, str | None]:
    """``(reactions, why none, glenohumeral stability, why none)`` of a solution."""
    if not sol.sharing.success:
        return None, NOT_SOLVED, None, NOT_SOLVED
    try:
        reactions = solution_reactions(model, sol, loads)
    except ValueError as exc:  # e.g. a muscle on a joint, not along a tendon path
        why = f"not computed: {exc}"
        return None, why, None, why
    if not has_glenoid(model):
        return reactions, None, None, None
    try:
        return reactions, None, glenohumeral_stability(model, reactions), None
    except ValueError as exc:  # a scapula_r with no mesh or no single jointed child
        return reactions, None, None, f"not computed: {exc}"


def reactions_json(model: Any, sol: Any, loads: list) -> dict[str, Any]:
    """The reaction keys of ``solve --json`` for a solution (module docstring: null if none).

    Args:
        model: the model solved (the paper's arm or a MuJoCo model).
        sol: its :class:`~limbsim.PostureSolution`.
        loads: the loads it was solved with.
    """
    reactions, why, glenohumeral, gh_why = _reactions(model, sol, loads)
    out: dict[str, Any] = _reaction_keys() if reactions is None else reactions.to_json()
    out[NOTE_KEY] = why
    if has_glenoid(model):
        out.update(_glenohumeral_keys() if glenohumeral is None else glenohumeral.to_json())
        out[GLENOHUMERAL_NOTE_KEY] = gh_why
    return out


def print_reactions(model: Any, sol: Any, loads: list) -> None:
    """The ``--reactions`` table: each connection's ``|F|`` and its world-frame force (N)."""
    reactions, why, glenohumeral, gh_why = _reactions(model, sol, loads)
    if reactions is None:
        print()
        print(textwrap.fill(f"joint reactions: none ({why})", width=NOTE_WIDTH))
        return
    width = max(len("joint reaction"), *(len(n) for n in reactions.names)) + 2
    print(f"\n{'joint reaction':{width}s}{'|F| [N]':>10s}   world-frame force on the child [N]")
    for name, force in zip(reactions.names, reactions.force_world_N):
        print(f"{name:{width}s}{np.linalg.norm(force):10.1f}   "
              f"({', '.join(f'{_fixed(v, 1):.1f}' for v in force)})")
    print("F: the force the parent body exerts on the child through the joint "
          "(docs/joint_reactions.md);\nthe child-frame components and the moments are in --json.")
    if glenohumeral is not None:
        print(textwrap.fill(
            f"glenohumeral ({glenohumeral.connection}): {float(glenohumeral.angle_deg):.1f} deg "
            f"from the glenoid normal, compression {float(glenohumeral.compression_N):.1f} N, "
            f"shear {float(glenohumeral.shear_N):.1f} N, inside the "
            f"{math.degrees(glenohumeral.half_angle_rad):.1f} deg stability cone: "
            f"{'yes' if bool(glenohumeral.inside_cone) else 'no'}", width=NOTE_WIDTH))
    elif gh_why is not None:
        print(textwrap.fill(f"glenohumeral stability: none ({gh_why})", width=NOTE_WIDTH))

