"""Sites a user adds to a model before compiling (a load point the MJCF lacks): :class:`SiteSpec` checks itself.

A site is a name, a body and a position in that body's frame [m]. The position must be three
finite numbers within :data:`MAX_SITE_OFFSET_M` of the body's origin along each axis, so that an
absurd offset is refused where it is typed, not met later as overflowing torques.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from limbsim.names import unknown_name_hint

__all__ = ["MAX_SITE_OFFSET_M", "SiteSpec", "add_site"]

MAX_SITE_OFFSET_M = 10.0
"""The largest offset of an added site from its body's origin along an axis [m]: no limb segment
is near it, and a site farther away (``1e300``) would only reach the solver as overflowing
torques."""


@dataclasses.dataclass(frozen=True)
class SiteSpec:
    """A site to add to a body before compiling, e.g. a load point the model lacks.

    Attributes:
        name: the new site's name (must not exist yet).
        body: the body that carries it.
        pos: (3,) position in the body's frame [m], each component finite and at most
            :data:`MAX_SITE_OFFSET_M` in magnitude.

    Raises:
        ValueError: a position that is not three finite numbers, or one farther than
            :data:`MAX_SITE_OFFSET_M` from the body's origin along an axis.
    """

    name: str
    body: str
    pos: tuple[float, float, float]

    def __post_init__(self) -> None:
        try:
            pos = np.array(self.pos, dtype=float)
        except (TypeError, ValueError):
            pos = np.array([])
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"Site {self.name!r} needs a finite position (x, y, z) in metres in the "
                             f"frame of {self.body!r}; got {self.pos!r}.")
        if np.max(np.abs(pos)) > MAX_SITE_OFFSET_M:
            raise ValueError(f"Site {self.name!r} at {tuple(float(v) for v in pos)} m is more than "
                             f"{MAX_SITE_OFFSET_M:g} m from the origin of {self.body!r} along an axis, "
                             f"beyond any limb; give the position in metres in the body's frame "
                             f"(e.g. 0.00024,-0.02629,0.001778).")
        object.__setattr__(self, "pos", tuple(float(v) for v in pos))


def add_site(spec: mujoco.MjSpec, site: SiteSpec, label: str) -> None:
    """Adds ``site`` to ``spec`` (``label`` names the model in messages); a site of the same name,
    body and position is already there and is left as it is.

    Raises:
        ValueError: an unknown body (the nearest names suggested), or another site of that name.
    """
    body = spec.body(site.body)
    if body is None:
        names = [b.name for b in spec.bodies]
        raise ValueError(f"Cannot add site {site.name!r}: unknown body {site.body!r} in {label}; "
                         f"{unknown_name_hint(site.body, names, kinds='bodies')}")
    existing = spec.site(site.name)
    if existing is not None:
        if existing.parent.name == site.body and np.array_equal(existing.pos, site.pos):
            return  # the same site given again (e.g. myoArm's mc3_head_r): it is there already
        raise ValueError(f"Cannot add site {site.name!r} to {label}: a site of that name exists "
                         f"(on {existing.parent.name!r} at {tuple(float(v) for v in existing.pos)} m); "
                         f"use it, or choose another name.")
    body.add_site(name=site.name, pos=list(site.pos))  # checked by SiteSpec
