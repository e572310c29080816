"""A MuJoCo model holding only what statics computes, equal to the full model where it is used.

MuJoCo's position stage computes every site, geom, actuator and path point of a model. Statics
(:class:`limbsim.statics.batched.FastStatics`) reads only the muscle-tendon lengths and their Jacobian
``ten_J`` (``mj_tendon``) and gravity (``mj_rne`` at rest, checked against ``mj_inverse``).
:func:`statics_model` compiles, from the same MJCF file, a model without what none of these
read:

* **path points that change no moment arm**: a via point whose neighbours on its path are via
  points on the same body (or the path's end). The path between them is fixed in that body, so
  leaving the point out shortens the path by a constant and changes no moment arm: MuJoCo adds
  a Jacobian term only for a segment whose two ends lie on different bodies. Points next to a
  wrapping surface always stay (they decide the wrap). The constant is added back:
  ``full length = statics length + length_offset_m``;
* **actuators** (the muscles: limbsim computes muscle forces itself), **sites** no path uses,
  **geoms** no path wraps over (the bones, drawn for pictures; each body's inertia is set
  explicitly to the loaded model's first), and the sensors, keyframes and contact pairs and
  exclusions that refer to them.

Bodies, joints and their order are kept, so body, joint and dof indices are those of the full
model, and the numbers MuJoCo reads (body frames and inertia, joint axes, the kept sites' and
geoms' placement, gravity, the disable flags) are copied from the loaded model, so edits made
to it after loading (``load_model(centre_of_mass="reference")`` moves the COMs) are honoured.

The result is checked on construction against the full model at :data:`PROBE_POSTURES`
postures spread over the joint ranges: lengths (after the offset) within
:data:`LENGTH_CHECK_TOL_M`, ``ten_J`` within :data:`JACOBIAN_CHECK_TOL`, the bias force at rest
within :data:`BIAS_CHECK_TOL_NM`. If the file cannot be re-read, a name does not map, or a
check fails, the full model is used instead (``reduced`` is False and ``note`` says why): the
statics stay exact, only slower.

Example::

    import limbsim
    from limbsim.statics.statics_model import statics_model

    sm = statics_model(limbsim.load_model())
    print(sm.reduced, sm.removed_path_points, sm.removed_sites)    # True 81 90
    print(sm.mj_model.nwrap, limbsim.load_model().mj_model.nwrap)  # 106 187
"""

from __future__ import annotations

import copy
import dataclasses
import logging

import numpy as np

from limbsim.mujoco_import import mujoco  # first: MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.model import Model
from limbsim.statics.mechanics import dense_tendon_jacobian

__all__ = ["BIAS_CHECK_TOL_NM", "JACOBIAN_CHECK_TOL", "LENGTH_CHECK_TOL_M", "PROBE_POSTURES",
           "StaticsModel", "probe_postures", "statics_model", "statics_stages"]

logger = logging.getLogger(__name__)

LENGTH_CHECK_TOL_M = 1e-12
"""m; lengths of the statics model plus its offset against the full model's. Observed: 5e-16
(the offset is a sum of the left-out segments, computed once, so only round-off differs)."""

JACOBIAN_CHECK_TOL = 1e-12
"""m/rad; ``ten_J`` entries of the two models. Observed: 0 (the same terms are summed)."""

BIAS_CHECK_TOL_NM = 1e-12
"""N·m; bias force at rest of the two models. Observed: 0 (the same bodies and inertia)."""

PROBE_POSTURES = 16
"""Postures at which the statics model is checked: the 8 corners of the joint-range box pulled
5 % inwards, and 8 points of a fixed low-discrepancy sequence inside it."""

_SITE = int(mujoco.mjtWrap.mjWRAP_SITE)
_SURFACES = (int(mujoco.mjtWrap.mjWRAP_SPHERE), int(mujoco.mjtWrap.mjWRAP_CYLINDER))


@dataclasses.dataclass(frozen=True)
class StaticsModel:
    """The MuJoCo model statics runs on, and how it relates to the full one.

    Attributes:
        mj_model: the compiled model: the statics-only model, or a copy of the full model when
            ``reduced`` is False. Same bodies, joints, dofs and tendons (in the same order) as
            the full model.
        length_offset_m: (K,) m, full-model tendon length minus this model's, constant over
            postures (zeros when not reduced).
        reduced: True when the statics-only model is in use.
        removed_path_points: path points left out of the tendons (0 when not reduced).
        removed_sites: sites left out of the model.
        removed_geoms: geoms left out of the model.
        note: why the full model is used, or "" when reduced.
    """

    mj_model: mujoco.MjModel
    length_offset_m: np.ndarray
    reduced: bool
    removed_path_points: int
    removed_sites: int
    removed_geoms: int
    note: str


class _Mismatch(Exception):
    """The statics-only model cannot be built or differs from the full one (the reason)."""


def statics_model(model: Model) -> StaticsModel:
    """The statics-only model of a loaded model (see the module docstring); never raises for a
    model :func:`limbsim.load_model` accepted: on any mismatch it returns the full model."""
    try:
        spec = mujoco.MjSpec.from_file(str(model.path))
    except (ValueError, OSError) as e:  # the file is gone, or no longer parses
        note = f"statics use the full model: its MJCF file could not be re-read ({e})."
    else:
        try:
            return _reduce(model, spec)
        except _Mismatch as why:
            note = f"statics use the full model: {why}"
    logger.info("%s", note)
    m = copy.copy(model.mj_model)
    return StaticsModel(mj_model=m, length_offset_m=np.zeros(m.ntendon), reduced=False,
                        removed_path_points=0, removed_sites=0, removed_geoms=0, note=note)


def _kept_path_points(path, site_body: dict[str, int]) -> list:
    """The wraps of one spec tendon that statics needs (module docstring, first bullet).

    ``site_body`` maps site names to their body ids in the loaded model (bodies are told apart
    by id: unnamed bodies share the name "").
    """
    items = list(path)

    def body_of(w) -> int | None:
        if int(w.type) != _SITE:
            return None
        if w.target.name not in site_body:
            raise _Mismatch(f"path site {w.target.name!r} has no namesake in the loaded model.")
        return site_body[w.target.name]

    kept = []
    for i, w in enumerate(items):
        if int(w.type) == _SITE:
            body = body_of(w)
            before = items[i - 1] if i > 0 else None
            after = items[i + 1] if i + 1 < len(items) else None
            inner_before = before is None or body_of(before) == body
            inner_after = after is None or body_of(after) == body
            if inner_before and inner_after and (before is not None or after is not None):
                continue
        elif int(w.type) not in _SURFACES:
            raise _Mismatch(f"a tendon path holds a {mujoco.mjtWrap(int(w.type)).name} "
                            f"element, which the statics-only model does not carry over.")
        kept.append(w)
    if len(kept) < 2:  # a path fixed in one body: keep its two ends (constant length, no arm)
        kept = [items[0], items[-1]]
    return kept


def _reduce(model: Model, spec: mujoco.MjSpec) -> StaticsModel:
    full = model.mj_model
    site_body = {name: int(full.site_bodyid[i])
                 for i, name in enumerate(_names(full, mujoco.mjtObj.mjOBJ_SITE, full.nsite))
                 if name}
    paths = []
    for tendon in spec.tendons:
        kept = [(int(w.type), w.target.name, w.sidesite.name if w.sidesite else "")
                for w in _kept_path_points(tendon.path, site_body)]
        paths.append((tendon.name, kept))
    removed_points = int(full.tendon_num.sum()) - sum(len(k) for _, k in paths)
    # what refers to the elements left out, and reads nothing statics needs (contacts and
    # constraints are disabled in a loaded model)
    for element in [*spec.actuators, *spec.sensors, *spec.keys, *spec.pairs, *spec.excludes]:
        spec.delete(element)
    # the bodies' inertia as loaded, so that leaving out geoms cannot change it
    bodies = list(spec.bodies)  # the world first, then in the compiled model's order
    if [b.name for b in bodies] != _names(full, mujoco.mjtObj.mjOBJ_BODY, full.nbody):
        raise _Mismatch("its bodies are not those of the loaded model (the MJCF file changed "
                        "since it was loaded?).")
    for i, body in enumerate(bodies[1:], start=1):
        body.explicitinertial = True
        body.mass = float(full.body_mass[i])
        body.ipos = full.body_ipos[i].copy()
        body.iquat = full.body_iquat[i].copy()
        body.inertia = full.body_inertia[i].copy()
    for tendon in list(spec.tendons):
        spec.delete(tendon)
    used_sites, used_geoms = set(), set()
    for name, kept in paths:
        tendon = spec.add_tendon(name=name)
        for kind, target, side in kept:
            if kind == _SITE:
                tendon.wrap_site(target)
                used_sites.add(target)
            else:
                tendon.wrap_geom(target, side)
                used_geoms.add(target)
                if side:
                    used_sites.add(side)
    sites = list(spec.sites)
    geoms = list(spec.geoms)
    for site in sites:
        if site.name not in used_sites:
            spec.delete(site)
    for geom in geoms:
        if geom.name not in used_geoms:
            spec.delete(geom)
    try:
        reduced = spec.compile()
    except ValueError as e:
        raise _Mismatch(f"the statics-only model does not compile ({' '.join(str(e).split())})."
                        ) from None
    _copy_live_fields(full, reduced)
    offset = _check(model, reduced)
    return StaticsModel(mj_model=reduced, length_offset_m=offset, reduced=True,
                        removed_path_points=removed_points,
                        removed_sites=len(sites) - reduced.nsite,
                        removed_geoms=len(geoms) - reduced.ngeom, note="")


def _names(m: mujoco.MjModel, kind: mujoco.mjtObj, n: int) -> list[str]:
    return [mujoco.mj_id2name(m, kind, i) or "" for i in range(n)]


def _copy_live_fields(full: mujoco.MjModel, reduced: mujoco.MjModel) -> None:
    """Copies from the loaded model every number the statics stages read (module docstring)."""
    for kind, n in ((mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
                    (mujoco.mjtObj.mjOBJ_TENDON, "ntendon")):
        if _names(full, kind, getattr(full, n)) != _names(reduced, kind, getattr(reduced, n)):
            raise _Mismatch(f"its {kind.name[6:].lower()}s are not those of the loaded model "
                            f"(the MJCF file changed since it was loaded?).")
    for field in ("body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass",
                  "body_inertia", "body_gravcomp", "jnt_pos", "jnt_axis"):
        getattr(reduced, field)[:] = getattr(full, field)
    for kind, n, fields in ((mujoco.mjtObj.mjOBJ_SITE, "nsite", ("site_pos", "site_quat")),
                            (mujoco.mjtObj.mjOBJ_GEOM, "ngeom",
                             ("geom_pos", "geom_quat", "geom_size"))):
        source = {name: i for i, name in enumerate(_names(full, kind, getattr(full, n)))}
        for i, name in enumerate(_names(reduced, kind, getattr(reduced, n))):
            if not name or name not in source:
                raise _Mismatch(f"{kind.name[6:].lower()} {name!r} of a tendon path has no "
                                f"namesake in the loaded model.")
            for field in fields:
                getattr(reduced, field)[i] = getattr(full, field)[source[name]]
    reduced.opt.gravity[:] = full.opt.gravity
    reduced.opt.disableflags = full.opt.disableflags
    reduced.opt.enableflags = full.opt.enableflags


def probe_postures(model: Model) -> np.ndarray:
    """(PROBE_POSTURES, 3) joint angles, rad: where the statics model is checked."""
    lo, hi = model.joint_ranges_rad.T
    inner_lo, inner_hi = lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo)
    corners = np.array([[(c >> b) & 1 for b in range(3)] for c in range(8)], dtype=float)
    golden = (np.arange(1, 9)[:, None] * np.array([0.7548776662, 0.5698402910, 0.4301597090])) % 1
    unit = np.vstack([corners, golden])[:PROBE_POSTURES]
    return inner_lo + unit * (inner_hi - inner_lo)


def statics_stages(m: mujoco.MjModel, d: mujoco.MjData, bias: np.ndarray) -> None:
    """The MuJoCo stages statics reads, at ``d.qpos`` with ``d.qvel = 0``: kinematics, the COM
    frames, the tendons (``ten_length``, ``ten_J``) and the bias force, which at rest is
    gravity's (written to ``bias``, ``d.qfrc_bias`` or a view of it)."""
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_tendon(m, d)
    mujoco.mj_rne(m, d, 0, bias)


def _check(model: Model, reduced: mujoco.MjModel) -> np.ndarray:
    """The constant length offset, after checking the two models agree at the probes."""
    full = model.mj_model
    d_full, d_red = mujoco.MjData(full), mujoco.MjData(reduced)  # qvel = 0: at rest
    offset = None
    for q in probe_postures(model):
        for m, d in ((full, d_full), (reduced, d_red)):
            d.qpos[:] = model.qpos_of(q)
            statics_stages(m, d, d.qfrc_bias)
        gap = d_full.ten_length - d_red.ten_length
        if offset is None:
            offset = gap.copy()
        worst = {
            "tendon length": (float(np.max(np.abs(gap - offset))), LENGTH_CHECK_TOL_M, "m"),
            "ten_J": (float(np.max(np.abs(dense_tendon_jacobian(full, d_full)
                                          - dense_tendon_jacobian(reduced, d_red)))),
                      JACOBIAN_CHECK_TOL, "m/rad"),
            "bias force at rest": (float(np.max(np.abs(d_full.qfrc_bias - d_red.qfrc_bias))),
                                   BIAS_CHECK_TOL_NM, "N·m"),
        }
        for what, (value, tol, unit) in worst.items():
            if not value <= tol:
                raise _Mismatch(f"its {what} differs from the full model's by {value:.3g} {unit} "
                                f"(tolerance {tol:g}) at joint angles {q.round(4).tolist()} rad.")
    return offset
