"""Loading a model: the paper's arm (the default), a model registered by name, or any MuJoCo model.

:func:`load_model` is the one entry. A name is looked up in :mod:`limbsim.model.registry`: the
paper arm's variants (``"anatomical"``, the default, and ``"paper"``, registered by
:mod:`limbsim.models.paper_arm`, which give a :class:`~limbsim.model.model.Model`), MyoSuite's
``"myoelbow"`` and ``"myoarm"`` (registered here; ``pip install -e ".[myo]"``), or any source
registered since. Any other source -- an MJCF file path, an ``mujoco.MjSpec``, an
``mujoco.MjModel`` -- is read by :func:`limbsim.model.musculoskeletal.load_musculoskeletal`, which
knows no joint or muscle name, and comes back a
:class:`~limbsim.model.model.Model`.

Example::

    import limbsim

    arm = limbsim.load_model()                          # the paper's arm, anatomical routing
    elbow = limbsim.load_model("myoelbow")              # MyoSuite's elbow (the myo extra)
    mine = limbsim.load_model("my_arm.xml", locked=["shoulder_rot"])
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from typing import Any

from limbsim.mujoco_import import mujoco  # first: MuJoCo's safe import (MUJOCO_GL care)
import limbsim.model.registry as model_registry
from limbsim.model.named_models import NAMED

__all__ = ["load_generic_model", "load_model"]

logger = logging.getLogger(__name__)

GENERIC_OPTIONS = ("locked", "balanced", "sites")
"""The options of a generic MuJoCo model (an MJCF path, MjSpec, MjModel or a named MuJoCo model)."""


def load_model(source: Any = None, *, locked: Sequence[str] = (),
               balanced: Sequence[str] | None = None, sites: Sequence[Any] = (),
               **model_options: Any) -> Any:
    """Load the paper's arm (default), a model registered by name, or any MuJoCo model.

    Args:
        source: None (the default model: the paper's arm, anatomical routing) or the name of a
            registered model source (:mod:`limbsim.model.registry`: the paper arm's variants
            ``"anatomical"`` and ``"paper"``, ``"myoelbow"``, ``"myoarm"``, any source
            registered since), or an enum member whose value is one (``limbsim.Variant.PAPER``);
            or an MJCF file path, an ``mujoco.MjSpec`` or an ``mujoco.MjModel``.
        locked, balanced, sites: a MuJoCo model's coordinates held by the world, the
            coordinates the muscles balance (default: a named model's own set, e.g. myoArm's
            seven arm coordinates, or every coordinate; less the locked ones), and load sites to
            add (:class:`~limbsim.model.musculoskeletal.SiteSpec`); see
            :func:`limbsim.model.musculoskeletal.load_musculoskeletal` and :mod:`limbsim.model.named_models`.
        model_options: a registered source's own options; the paper arm's are
            ``centre_of_mass``, ``forearm``, ``shoulder_girdle`` and ``path`` (see
            :func:`limbsim.models.paper_arm.model.load_model`).

    Returns:
        The source's model: a :class:`~limbsim.model.model.Model` for the paper's arm, a
        :class:`~limbsim.model.model.Model` for any MuJoCo model.

    Raises:
        limbsim.models.paper_arm.model.ModelError: the paper arm's file is missing or malformed.
        ValueError: an unknown name or option, or options of one kind of model given to the
            other.
        TypeError: an option no kind of model takes.
        limbsim.model.musculoskeletal.ModelLoadError: a MuJoCo source that cannot be loaded
            (``MissingExtraError`` names what to install for MyoSuite's models).
    """
    default = model_registry.default_model()
    known = dict.fromkeys(o for name in model_registry.model_names()
                          for o in model_registry.find_model(name).options
                          if o not in GENERIC_OPTIONS)
    unknown = sorted(set(model_options) - set(known))
    if unknown:
        raise TypeError(f"load_model() got unexpected option(s) {', '.join(unknown)}; "
                        f"{_owner(default, 'the default model')} takes "
                        f"{', '.join(o for o in default.options if o not in GENERIC_OPTIONS)}, "
                        f"any MuJoCo model locked, balanced and sites.")
    generic = dict(locked=locked, balanced=balanced, sites=sites)
    found = default if source is None else model_registry.find_model(source)
    if found is None and not _is_generic_source(source):
        raise model_registry.unknown_model_error(source)
    takes = set(found.options) if found is not None else set(GENERIC_OPTIONS)
    given = sorted(k for k, v in model_options.items() if v is not None and k not in takes)
    if given:
        if "path" in given:
            raise ValueError(f"path= loads an MJCF of the paper arm's structure; give the model "
                             f"source {source!r} alone (or path= alone), not both.")
        owners = sorted({_owner(model_registry.find_model(n), "another model")
                         for n in model_registry.model_names()
                         if set(given) & set(model_registry.find_model(n).options)})
        if found is None or set(found.options) <= set(GENERIC_OPTIONS):
            raise ValueError(f"{', '.join(given)} belong to {' or '.join(owners)}; {source!r} is "
                             f"loaded as a MuJoCo model as its MJCF says.")
        raise ValueError(f"{', '.join(given)} belong to {' or '.join(owners)}; {source!r} takes "
                         f"{', '.join(found.options) or 'no options'}.")
    refused = [k for k in GENERIC_OPTIONS if k not in takes]
    if refused and (locked or balanced is not None or sites):
        raise ValueError("locked=, balanced= and sites= apply to a generic MuJoCo model (an MJCF "
                         "path, MjSpec, MjModel, 'myoelbow' or 'myoarm'); the paper's arm chooses "
                         "its balanced joints in PostureSolver(balanced=...).")
    if found is None:
        return load_generic_model(source, **generic)
    options = {k: v for k, v in model_options.items() if k in takes}
    options.update({k: v for k, v in generic.items() if k in takes})
    return found.load(**options)


def _owner(source: model_registry.ModelSource | None, otherwise: str) -> str:
    return source.owner if source is not None and source.owner else otherwise


def load_generic_model(source: Any, *, locked: Sequence[str] = (), balanced: Sequence[str] | None = None,
                       sites: Sequence[Any] = ()) -> Any:
    """:func:`limbsim.model.musculoskeletal.load_musculoskeletal`, with MuJoCo's warnings logged.

    MuJoCo prints its warnings on stdout (which would break JSON output): while loading they go
    to limbsim's logger instead, all but the one myo_sim's composition of myoArm always raises
    (an attached spec with an empty prefix; the model is compiled in memory, never saved).
    """
    from limbsim.model.musculoskeletal import load_musculoskeletal  # noqa: PLC0415 (one-way import)

    said: list[str] = []
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)
    try:
        return load_musculoskeletal(source, locked=locked, balanced=balanced, sites=sites)
    finally:
        mujoco.set_mju_user_warning(previous_handler)
        for text in said:
            if "empty prefix" not in text:
                logger.warning("MuJoCo warns while loading %s: %s", source, text.strip())


def _is_generic_source(source: Any) -> bool:
    """True for a source :func:`load_generic_model` reads: an MjSpec, an MjModel, a path, or a
    string that reads as a file path (any other word is an unknown name)."""
    if isinstance(source, (mujoco.MjSpec, mujoco.MjModel, os.PathLike)):
        return True
    if isinstance(source, str):
        return source.lower().endswith(".xml") or "/" in source or os.sep in source or os.path.isfile(source)
    return False


def _named_loader(name: str):
    """The loader of a named MuJoCo model (MyoSuite's), as the registry calls it."""
    def load(*, locked: Sequence[str] = (), balanced: Sequence[str] | None = None,
             sites: Sequence[Any] = ()) -> Any:
        return load_generic_model(name, locked=locked, balanced=balanced, sites=sites)
    return load


for _name, _named in NAMED.items():
    model_registry.register_model(_name, _named_loader(_name), options=GENERIC_OPTIONS,
                                  owner="a MuJoCo model", description=_named.description)
