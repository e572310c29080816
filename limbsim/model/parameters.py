"""The parameters a MuJoCo model actually has, and a copy of the model with some of them changed.

Shared by the studies of any model (:mod:`limbsim.studies.uncertainty.models`,
:mod:`limbsim.studies.sensitivity_models`). Every change is made on a copy of the compiled
``MjModel``, in the arrays MuJoCo reads at run time, so MuJoCo's own statics see it:

* **Fmax** of muscle m, by a factor: MuJoCo's muscle reads its peak force ``F0`` from
  ``gainprm[2]`` (``force``) for the active force and from ``biasprm[2]`` for the passive force;
  when ``force < 0`` (``force="-1"`` in the MJCF) it uses ``scale / acc0`` with ``scale`` in
  ``gainprm[3]``/``biasprm[3]``. The factor multiplies whichever of the two is in use, in both
  arrays, so ``F0 FL(L)`` and ``F_PE(L)`` both scale with it (``acc0`` is not recomputed).
* **optimal length** of muscle m, by a factor on ``L0``: MuJoCo maps the actuator length ``L``
  to the normalised length ``l = range[0] + (L - lengthrange[0]) / L0`` with
  ``L0 = (lengthrange[1] - lengthrange[0]) / (range[1] - range[0])``, the length at which
  ``l = 1`` being the optimum. Written ``L = L_s + L0 l`` with ``L_s = lengthrange[0] -
  range[0] L0`` (the part of the actuator length that is not fibre, a tendon slack length), the
  factor scales ``L0`` with ``L_s`` fixed: ``lengthrange`` becomes ``L_s + range L0'``. So the
  optimum moves to ``L_s + L0'`` and the force-length and passive curves widen by the factor,
  as a Hill model's fibre length does with its tendon unchanged. ``range`` (and ``lmin``,
  ``lmax``, ``fpmax``: the curves' shape) is not changed.
* **body mass** of body b, by a factor, with its inertia (``body_inertia``) scaled with it
  (same density and shape: the centre of mass stays); ``body_subtreemass`` is recomputed.
* **site position**: an offset (3,) [m] added to ``site_pos``, in the frame of the site's body
  (a load site, or a via point of a muscle path: MuJoCo's tendon lengths and moment arms
  follow).

The paper arm's other parameters have no counterpart here: a moment-arm scale (a MuJoCo
model's moment arms come from its path geometry: move its sites instead), a centre-of-mass
offset along a segment and the load offset along the hand (move the load site).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from limbsim.model.model import Model

__all__ = ["AXES", "ModelChange", "massive_bodies", "perturbed_mujoco", "optimal_lengths_m",
           "rebuilt"]

AXES = ("x", "y", "z")
"""The components of a site offset, in the site's body frame."""

_FORCE, _SCALE = 2, 3  # gainprm/biasprm entries of MuJoCo's muscle: force, scale
_RANGE = slice(0, 2)   # gainprm entries: the operating range of normalised lengths


@dataclasses.dataclass(frozen=True)
class ModelChange:
    """Changes to a model's parameters (empty: the model itself).

    Attributes:
        fmax_scale: ``{muscle: factor}`` on its peak force F0.
        optimal_length_scale: ``{muscle: factor}`` on ``L0`` (with ``L_s`` fixed; module docstring).
        mass_scale: ``{body: factor}`` on its mass and inertia.
        site_offset_m: ``{site: (dx, dy, dz)}`` [m] in the site's body frame.
    """

    fmax_scale: Mapping[str, float] = dataclasses.field(default_factory=dict)
    optimal_length_scale: Mapping[str, float] = dataclasses.field(default_factory=dict)
    mass_scale: Mapping[str, float] = dataclasses.field(default_factory=dict)
    site_offset_m: Mapping[str, Sequence[float]] = dataclasses.field(default_factory=dict)


def _actuator(model: Model, muscle: str) -> int:
    index = {mu.name: mu.actuator_id for mu in model.muscles}
    if muscle not in index:
        raise ValueError(f"Unknown muscle {muscle!r} in {model.source}; its muscles are "
                         f"{', '.join(model.muscle_names[:10])}{', ...' if len(index) > 10 else ''}.")
    return index[muscle]


def _body(model: Model, body: str) -> int:
    b = mujoco.mj_name2id(model.mj_model, mujoco.mjtObj.mjOBJ_BODY, body)
    if b <= 0:
        raise ValueError(f"Unknown body {body!r} in {model.source} (or the world, which has no "
                         f"mass to vary); its bodies are {', '.join(model.body_names[1:10])}...")
    return b


def massive_bodies(model: Model) -> tuple[str, ...]:
    """The bodies with mass that some balanced coordinate moves (their weight loads the muscles)."""
    m = model.mj_model
    balanced = set(model.balanced)
    return tuple(model.body_names[b] for b in range(1, m.nbody)
                 if m.body_mass[b] > 0 and set(model.coordinates_moving_body(b)) & balanced)


def optimal_lengths_m(mj_model: mujoco.MjModel, actuator_ids: Sequence[int]) -> np.ndarray:
    """(K,) ``L0`` [m] of the actuators, from ``lengthrange`` and ``range`` (module docstring)."""
    ids = np.asarray(actuator_ids, dtype=int)
    lr = mj_model.actuator_lengthrange[ids]
    rng = mj_model.actuator_gainprm[ids, _RANGE]
    return (lr[:, 1] - lr[:, 0]) / (rng[:, 1] - rng[:, 0])


def _recompute_subtree_mass(m: mujoco.MjModel) -> None:
    subtree = np.array(m.body_mass, dtype=float)
    for b in range(m.nbody - 1, 0, -1):  # children come after their parents
        subtree[m.body_parentid[b]] += subtree[b]
    m.body_subtreemass[:] = subtree


def perturbed_mujoco(model: Model, change: ModelChange) -> mujoco.MjModel:
    """A copy of ``model.mj_model`` with ``change`` applied (see the module docstring).

    Raises:
        ValueError: an unknown muscle, body or site; a factor that is not finite and > 0; an
            offset that is not 3 finite numbers.
    """
    m = copy.deepcopy(model.mj_model)
    for what, table in (("fmax_scale", change.fmax_scale),
                        ("optimal_length_scale", change.optimal_length_scale),
                        ("mass_scale", change.mass_scale)):
        for name, factor in table.items():
            if not (np.isfinite(factor) and factor > 0):
                raise ValueError(f"{what}[{name}] = {factor!r}; a factor must be finite and > 0.")
    for muscle, factor in change.fmax_scale.items():
        a = _actuator(model, muscle)
        entry = _FORCE if m.actuator_gainprm[a, _FORCE] > 0 else _SCALE
        m.actuator_gainprm[a, entry] *= factor
        m.actuator_biasprm[a, entry] *= factor
    for muscle, factor in change.optimal_length_scale.items():
        a = _actuator(model, muscle)
        low, high = m.actuator_gainprm[a, _RANGE]
        length0 = (m.actuator_lengthrange[a, 1] - m.actuator_lengthrange[a, 0]) / (high - low)
        slack = m.actuator_lengthrange[a, 0] - low * length0
        m.actuator_lengthrange[a] = slack + np.array([low, high]) * length0 * factor
    for body, factor in change.mass_scale.items():
        b = _body(model, body)
        m.body_mass[b] *= factor
        m.body_inertia[b] *= factor
    if change.mass_scale:
        _recompute_subtree_mass(m)
    for site, offset in change.site_offset_m.items():
        s = model.site_id(site)
        delta = np.asarray(offset, dtype=float)
        if delta.shape != (3,) or not np.all(np.isfinite(delta)):
            raise ValueError(f"site_offset_m[{site}] needs 3 finite numbers (m, in the site's body "
                             f"frame); got {offset!r}.")
        m.site_pos[s] += delta
    return m


def rebuilt(model: Model, mj_model: mujoco.MjModel) -> Model:
    """``model`` (same locked and balanced coordinates, same named defaults) on another ``MjModel``."""
    return Model(mj_model, source=model.source, locked=model.locked,
                                balanced=model.balanced, named=model.named)
