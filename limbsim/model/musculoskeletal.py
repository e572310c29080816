"""Load any MuJoCo musculoskeletal model: an MJCF path, an ``MjSpec``, an ``MjModel`` or a MyoSuite name.

:func:`load_musculoskeletal` takes an MJCF path, an ``mujoco.MjSpec``, an ``mujoco.MjModel``
or one of the names in :data:`NAMED_MODELS` (MyoSuite's models, from the optional ``myo-sim``
package: ``pip install -e ".[myo]"``), adds the sites asked for, compiles it and returns a
:class:`limbsim.model.model.Model` (see its module for what is discovered: coordinates, couplings,
muscles, passive structures). It reads only what the MJCF says; it knows no joint, muscle or site
name.

Contacts are disabled in the model this module compiles (``opt.disableflags`` gets
``mjDSBL_CONTACT``): static optimisation balances the muscles against gravity, external loads
and passive structures, and bone-on-bone contact forces of the rest pose are not part of that.
"""

from __future__ import annotations

import copy
import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import mujoco

from limbsim.model.added_sites import MAX_SITE_OFFSET_M, SiteSpec, add_site
from limbsim.model.model import Model
from limbsim.model.errors import MissingExtraError, ModelLoadError
from limbsim.model.named_models import MYO_EXTRA_HINT, NAMED, NAMED_MODELS, named_spec
from limbsim.names import nearest_names

__all__ = ["MAX_SITE_OFFSET_M", "MYO_EXTRA_HINT", "NAMED_MODELS", "MissingExtraError",
           "ModelLoadError", "SiteSpec", "load_musculoskeletal"]

def _compile(spec: mujoco.MjSpec, source: str) -> mujoco.MjModel:
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*empty prefix.*")
            return spec.compile()
    except ValueError as exc:
        raise ModelLoadError(f"MuJoCo could not compile {source}: {str(exc).strip()}") from None


def load_musculoskeletal(
    source: str | os.PathLike | mujoco.MjSpec | mujoco.MjModel,
    *,
    locked: Sequence[str] = (),
    balanced: Sequence[str] | None = None,
    sites: Sequence[SiteSpec] = (),
) -> Model:
    """Loads a MuJoCo musculoskeletal model and discovers its coordinates, couplings and muscles.

    Args:
        source: an MJCF file path; a name from :data:`NAMED_MODELS` (``"myoelbow"``,
            ``"myoarm"``; needs the ``myo`` extra); an ``mujoco.MjSpec`` (copied, not changed);
            or a compiled ``mujoco.MjModel`` (copied; ``sites`` cannot be added to it).
        locked: independent coordinates held by the world (not balanced by the muscles).
        balanced: the coordinates the muscles balance; default a named model's own set (myoArm:
            the arm's seven coordinates; see :mod:`limbsim.model.named_models`), for any other source
            all independent coordinates; less the locked ones.
        sites: sites to add before compiling (e.g. a load point). A named model comes with its
            default load site (myoArm: ``mc3_head_r``, added); a site given again with the same
            body and position is that site.

    Returns:
        The model, with contacts disabled (see the module docstring).

    Raises:
        MissingExtraError: a MyoSuite name without ``myo-sim`` installed (says what to install).
        ModelLoadError: a missing file, an MJCF MuJoCo cannot compile (its message, which names
            the element and line), a model without muscle actuators, unsupported equalities.
        ValueError: unknown or coupled names in ``locked``/``balanced``, or a bad site.
    """
    named = None
    if isinstance(source, mujoco.MjModel):
        if sites:
            raise ValueError("Sites can be added to an MJCF file or an MjSpec, not to a compiled MjModel; "
                             "pass the MjSpec instead.")
        compiled, label = copy.deepcopy(source), "the given MjModel"
    else:
        if isinstance(source, mujoco.MjSpec):
            spec, label = source.copy(), "the given MjSpec"
        elif isinstance(source, (str, os.PathLike)):
            text = os.fspath(source)
            if text.lower() in NAMED:
                spec, label, named = named_spec(text.lower()), text.lower(), NAMED[text.lower()]
            else:
                path = Path(text)
                if not path.is_file():
                    close = nearest_names(text.lower(), NAMED)
                    raise ModelLoadError(
                        f"Model {text!r} is neither an MJCF file that exists nor a known model name "
                        f"({', '.join(NAMED_MODELS)})"
                        + (f"; did you mean {', '.join(repr(c) for c in close)}?" if close else "."))
                label = str(path)
                try:
                    spec = mujoco.MjSpec.from_file(str(path))
                except ValueError as exc:
                    raise ModelLoadError(f"MuJoCo could not read {path}: {str(exc).strip()}") from None
        else:
            raise TypeError(f"A model source is a path, a model name, an MjSpec or an MjModel; got "
                            f"{type(source).__name__}.")
        for site in sites:
            add_site(spec, site, label)
        compiled = _compile(spec, label)
    compiled.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return Model(compiled, source=label, locked=locked, balanced=balanced, named=named,
                 path=label if isinstance(source, (str, os.PathLike)) and named is None else None,
                 added_sites=sites)
