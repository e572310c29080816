"""MuJoCo's own muscle curves for the paper arm, from the MJCF's ``<muscle>`` parameters.

The paper arm's MJCF (``mjcf/upper_limb.xml``) gives every muscle string a MuJoCo ``<muscle>``
actuator (``force`` = Fmax, ``lengthrange`` = its tendon's length range over the joint ranges,
MuJoCo's default ``range="0.75 1.05"``, ``lmin 0.5``, ``lmax 1.6``, ``fpmax 1.3``). MuJoCo's
muscle normalises the actuator length ``L`` by ``L0 = (lengthrange[1] - lengthrange[0]) /
(range[1] - range[0])`` so that the shortest length of the range is ``range[0] L0``; its
force-length ``FL`` and passive ``FP`` curves are MuJoCo's (``mju_muscleGain`` and
``mju_muscleBias`` at zero velocity, where its force-velocity factor is 1). This module evaluates
them through :mod:`limbsim.muscles.mujoco_muscle` (which calls MuJoCo's functions on each actuator's own
parameters), with the interface of :class:`limbsim.models.paper_arm.hill.HillCurves`.

MuJoCo's muscle is a rigid-tendon muscle whose optimal length is ``L0`` and whose tendon is
``lengthrange[0] - range[0] L0`` long (the rest of ``L``): that is the fibre length reported here,
``L - (lengthrange[0] - range[0] L0) = (L/L0 normalised) L0``. It is MuJoCo's, not MoBL-ARMS's
``l_opt``/``l_slack``: under these curves the muscle's optimum sits where its length range puts it.

Conventions: the actuator length is the tendon (MTU) length (gear 1, checked); tensions [N]
positive when pulling (MuJoCo's actuator force is ``-F``).
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from limbsim.muscles.mujoco_muscle import muscle_curves

__all__ = ["MujocoCurves"]

FloatArray = npt.NDArray[np.float64]
RANGE_PRM = slice(0, 2)
"""``gainprm[0:2]``: MuJoCo's operating range of the normalised length."""


class MujocoCurves:
    """MuJoCo's muscle curves of the model's muscle strings, evaluated at MTU lengths.

    Args:
        mj_model: the compiled paper-arm model; one ``<muscle>`` actuator per string, named after
            it, with gear 1.
        muscle_names: (K,) the strings, in the order of the length arrays.

    Raises:
        ValueError: a string without a MuJoCo muscle actuator, or one whose gear is not 1 (its
            length would not be the tendon's).
    """

    name = "mujoco"

    def __init__(self, mj_model: mujoco.MjModel, muscle_names: tuple[str, ...]) -> None:
        ids = []
        for name in muscle_names:
            a = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if a < 0:
                raise ValueError(f"Muscle string {name!r} has no MuJoCo actuator of that name; "
                                 f"MuJoCo's curves need one <muscle> per string.")
            if mj_model.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_MUSCLE:
                raise ValueError(f"Actuator {name!r} is not a MuJoCo <muscle>; MuJoCo's muscle "
                                 f"curves need one.")
            gear = mj_model.actuator_gear[a]
            if gear[0] != 1.0 or np.any(gear[1:] != 0.0):
                raise ValueError(f"Muscle {name!r} has gear {gear.tolist()}; MuJoCo's curves are "
                                 f"evaluated at the tendon's length, which needs gear 1.")
            ids.append(a)
        self.mj_model = mj_model
        self.muscle_names = tuple(muscle_names)
        self.actuator_ids = np.array(ids, dtype=int)
        lengthrange = mj_model.actuator_lengthrange[self.actuator_ids]
        operating = mj_model.actuator_gainprm[self.actuator_ids, RANGE_PRM]
        self.optimal_length_m = (lengthrange[:, 1] - lengthrange[:, 0]) / (operating[:, 1] - operating[:, 0])
        """(K,) MuJoCo's ``L0`` [m]."""
        self.tendon_length_m = lengthrange[:, 0] - operating[:, 0] * self.optimal_length_m
        """(K,) the length of ``L`` that is not fibre [m]: ``lengthrange[0] - range[0] L0``."""
        for a in (self.optimal_length_m, self.tendon_length_m):
            a.setflags(write=False)

    @property
    def description(self) -> str:
        """One line naming the curves, for reports."""
        return ("MuJoCo's muscle curves (mju_muscleGain / mju_muscleBias at zero velocity with the "
                "MJCF's <muscle> parameters; optimal length from each muscle's lengthrange)")

    def at(self, mtu_length_m: FloatArray
           ) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """MuJoCo's fibre length [m], ``F0 FL`` [N], ``FP`` [N] (..., K) and the slack mask
        (fibre length <= 0: no force) at MTU lengths (..., K) m."""
        mtu = np.asarray(mtu_length_m, dtype=float)
        k = len(self.muscle_names)
        if mtu.ndim == 0 or mtu.shape[-1] != k:
            raise ValueError(f"mtu_length_m has shape {mtu.shape}; expected (..., {k}), the "
                             f"muscles on the last axis.")
        rows = mtu.reshape(-1, k)
        active, passive = np.empty_like(rows), np.empty_like(rows)
        for i, lengths in enumerate(rows):
            curves = muscle_curves(self.mj_model, self.actuator_ids, lengths, names=self.muscle_names)
            active[i], passive[i] = curves.active_force_N, curves.passive_force_N + 0.0  # no -0.0
        fibre = mtu - self.tendon_length_m
        slack = ~(fibre > 0.0)
        active, passive = active.reshape(mtu.shape), passive.reshape(mtu.shape)
        if slack.any():
            active = np.where(slack, 0.0, active)
            passive = np.where(slack, 0.0, passive)
        return fibre, active, passive, slack
