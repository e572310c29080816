"""What the renderer reads of a model, in one place: :func:`read_model`.

The renderer draws any loaded model: the paper's arm (posed by its joint angles, helper joints
following through its coupling) and any MuJoCo model (posed by named coordinates, joint-equality
followers through their couplings). What it needs of either -- the MuJoCo model, the muscle
names, how a posture becomes a ``qpos``, the joints the muscles balance and those that follow
them -- is read here by what the model has, not by its type.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PosedModel", "Posture", "read_model"]

Posture = Mapping[str, float] | Sequence[float] | np.ndarray | None
"""A model posed by joint angles: its (J,) joint angles, rad. Any other model: named coordinates
``{name: rad or m}``, a full (nq,) ``qpos``, or None (the model's default)."""


@dataclass(frozen=True)
class PosedModel:
    """What the renderer reads of a model.

    Attributes:
        model: the model itself.
        mj_model: its compiled MuJoCo model.
        name: how messages name it.
        muscle_names: the K muscles, in the order of a render's values.
        joint_angles: True when a posture is the model's joint angles (the paper's arm).
        balanced_joints: MuJoCo joint ids of the coordinates the muscles balance.
        driven_joints: those and every joint that follows them.
    """

    model: Any
    mj_model: Any
    name: str
    muscle_names: tuple[str, ...]
    joint_angles: bool
    balanced_joints: tuple[int, ...]
    driven_joints: tuple[int, ...]

    def pose(self, posture: Posture) -> tuple[np.ndarray, np.ndarray | None]:
        """(qpos, joint angles or None) of a posture (see :data:`Posture`).

        Raises:
            ValueError: angles outside the joint ranges, an unknown coordinate, a value outside
                its range, a ``qpos`` of the wrong length or not finite.
        """
        model = self.model
        if self.joint_angles:
            q = model.check_joint_angles(posture)
            return model.qpos(q), q
        if posture is None or isinstance(posture, Mapping):
            return model.qpos(posture), None
        if isinstance(posture, str):
            raise ValueError(f"A posture is a mapping of coordinate names to values or a (nq,) "
                             f"qpos; got the string {posture!r}.")
        nq = self.mj_model.nq
        try:
            q = np.array(posture, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"A posture is a mapping of coordinate names to values (rad or m) or "
                             f"a ({nq},) qpos; got {posture!r}.") from None
        if q.shape != (nq,):
            raise ValueError(f"A qpos posture needs shape ({nq},) (the model's nq); got shape "
                             f"{q.shape}. Give named coordinates, e.g. "
                             f"{{{model.coordinate_names[0]!r}: 0.5}}, to set only some.")
        if not np.all(np.isfinite(q)):
            bad = np.flatnonzero(~np.isfinite(q)).tolist()
            raise ValueError(f"qpos has non-finite entries at indices {bad}; give finite values.")
        return q, None


def read_model(model: Any) -> PosedModel:
    """What the renderer needs of ``model`` (from :func:`limbsim.load_model`).

    Raises:
        ValueError: ``model`` is not a loaded model (a name, a path: load it first).
    """
    import mujoco

    m = getattr(model, "mj_model", None)
    if not isinstance(m, mujoco.MjModel) or not hasattr(model, "muscle_names"):
        raise ValueError(f"The renderer draws a loaded model (limbsim.load_model(...): the "
                         f"paper's arm, 'myoelbow', 'myoarm' or an MJCF); got "
                         f"{type(model).__name__}. Load it first.")
    if getattr(model, "package", None) is not None:  # a model package: posed by joint angles,
        # helpers follow by coupling
        balanced = tuple(model.default_balanced)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in balanced]
        columns = [list(model.joint_names).index(n) for n in balanced]
        dofs = np.flatnonzero(np.any(np.asarray(model.coupling)[:, columns] != 0.0, axis=1))
        driven = sorted({int(m.dof_jntid[v]) for v in dofs} | set(ids))
        return PosedModel(model, m, str(getattr(model, "source", None) or "the paper's arm"),
                          tuple(model.muscle_names), True, tuple(ids), tuple(driven))
    names = set(model.balanced)  # posed by coordinates; joint-equality followers
    for coupling in model.couplings:  # drivers come before followers
        if coupling.driver in names:
            names.add(coupling.follower)
    return PosedModel(model, m, str(model.source), tuple(model.muscle_names), False,
                      tuple(model.coordinate(n).joint_id for n in model.balanced),
                      tuple(model.coordinate(n).joint_id for n in sorted(names)))
