"""Models and muscle curves found by name: a model package registers them, the core looks them up.

The core never imports a model package. A package such as :mod:`limbsim.models.paper_arm` registers,
when it is imported, the model sources it loads (:func:`register_model`: ``"anatomical"``,
the default, and ``"paper"``) and the muscle curves it provides (:func:`register_curves`:
``"paper"``, ``"millard"``, ``"mujoco"``); :mod:`limbsim` imports it, so every user of
``import limbsim`` finds them. :mod:`limbsim.model.loading` registers MyoSuite's ``"myoelbow"`` and
``"myoarm"`` the same way. :func:`limbsim.load_model` then finds a source by name,
:class:`limbsim.PostureSolver` its curves by name, and :func:`posture_solver_for` the solver class
a model of another kind gets (:func:`register_posture_solver`).

Example (a model source of one's own)::

    import limbsim
    from limbsim.model import registry as model_registry
    from limbsim.model.loading import load_generic_model

    model_registry.register_model("my_arm", lambda **kw: load_generic_model("my_arm.xml", **kw),
                                  options=("locked", "balanced", "sites"))
    arm = limbsim.load_model("my_arm")
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from limbsim.names import nearest_names

__all__ = ["CurveProvider", "ModelSource", "curve_names", "curve_provider", "default_model",
           "find_model", "model_names", "muscle_groups", "register_curves",
           "register_model",
           "register_muscle_groups", "unknown_model_error", "unregister_curves",
           "unregister_model"]


@dataclass(frozen=True)
class ModelSource:
    """A model limbsim loads by name.

    Attributes:
        name: the name (lower case); :func:`limbsim.load_model` takes it in any case.
        load: ``load(**options) -> model``.
        options: the keyword options ``load`` takes (:func:`limbsim.load_model` refuses others).
        owner: what the source belongs to, for messages (``"the paper's arm"``): the sources of
            the default source's owner are its variants, listed when a name is unknown.
        description: one line on what it is.
    """

    name: str
    load: Callable[..., Any]
    options: tuple[str, ...] = ()
    owner: str = ""
    description: str = ""


@dataclass(frozen=True)
class CurveProvider:
    """Muscle curves limbsim builds by name.

    Attributes:
        choice: what a solver reports as its curves (e.g. ``limbsim.CurveChoice.PAPER``): an
            enum member whose value is the name, or the name itself.
        build: ``build(model, parameters) -> MuscleCurveSet``
            (:class:`limbsim.muscles.muscle_model.MuscleCurveSet`); ``parameters`` None means the curves'
            own; the provider refuses parameters it does not take.
        default_parameters: the parameters the curves are built with by default (None: they
            take none).
    """

    choice: Any
    build: Callable[[Any, Any], Any]
    default_parameters: Any = None

    @property
    def name(self) -> str:
        return _name_of(self.choice)


_MODELS: dict[str, ModelSource] = {}
_DEFAULT_MODEL: list[str] = []  # the name of the default source, once registered
_CURVES: dict[str, CurveProvider] = {}
_SOLVERS: list[tuple[type, Callable[..., Any]]] = []
_MUSCLE_GROUPS: list[Callable[[Any], dict[str, tuple[str, ...]]]] = []


def _name_of(choice: Any) -> str:
    value = choice.value if isinstance(choice, enum.Enum) else choice
    if not isinstance(value, str) or not value.strip():
        raise TypeError(f"A registered name must be a non-empty string (or an enum member whose "
                        f"value is one); got {choice!r}.")
    return value.strip().lower()


# --------------------------------------------------------------------------- model sources

def register_model(name: str, load: Callable[..., Any], *, options: tuple[str, ...] = (),
                   owner: str = "", description: str = "", default: bool = False,
                   replace: bool = False) -> ModelSource:
    """Make ``limbsim.load_model(name, **options)`` return ``load(**options)``.

    Args:
        name: the source's name (any case; stored lower case).
        load: the loader; it is called with the options given to :func:`limbsim.load_model`.
        options: the names of the options ``load`` takes.
        owner: what the source belongs to, for messages.
        description: one line on what it is.
        default: the source :func:`limbsim.load_model` loads when given none.
        replace: replace a source already registered under ``name`` (else a ValueError).

    Raises:
        ValueError: ``name`` is registered already (and ``replace`` is False).
    """
    key = _name_of(name)
    if key in _MODELS and not replace:
        raise ValueError(f"A model source named {key!r} is registered already; choose another "
                         f"name, or pass replace=True.")
    source = ModelSource(key, load, tuple(options), owner, description)
    _MODELS[key] = source
    if default:
        _DEFAULT_MODEL[:] = [key]
    return source


def unregister_model(name: str) -> None:
    """Forget the source registered under ``name`` (nothing if there is none)."""
    key = _name_of(name)
    _MODELS.pop(key, None)
    if _DEFAULT_MODEL == [key]:
        _DEFAULT_MODEL.clear()


def find_model(source: Any) -> ModelSource | None:
    """The source registered under a name (any case) or an enum member whose value is one."""
    if isinstance(source, enum.Enum):
        source = source.value
    if not isinstance(source, str):
        return None
    return _MODELS.get(source.strip().lower())


def default_model() -> ModelSource:
    """The source :func:`limbsim.load_model` loads when given none.

    Raises:
        LookupError: no model package registered a default (``import limbsim`` does).
    """
    if not _DEFAULT_MODEL:
        raise LookupError("No default model is registered; import limbsim (it imports the paper's "
                          "arm, which registers itself) or give a model source.")
    return _MODELS[_DEFAULT_MODEL[0]]


def model_names(owner: str | None = None) -> tuple[str, ...]:
    """The registered names (of one owner's sources, if given), in registration order."""
    return tuple(n for n, s in _MODELS.items() if owner is None or s.owner == owner)


def unknown_model_error(value: Any) -> ValueError:
    """The error of a name no source is registered under: the default's variants, and the
    registered name it is close to, if any."""
    variants = model_names(default_model().owner) if _DEFAULT_MODEL else model_names()
    others = [n for n in model_names() if n not in variants]
    message = f"Unknown model variant {value!r}; choose one of {', '.join(variants)}."
    close = nearest_names(str(value).lower(), others) if isinstance(value, str) else []
    if close:
        message += f" Or did you mean the MuJoCo model {' or '.join(repr(c) for c in close)}?"
    return ValueError(message)


# --------------------------------------------------------------------------- muscle curves

def register_curves(choice: Any, build: Callable[[Any, Any], Any], *,
                    default_parameters: Any = None, replace: bool = False) -> CurveProvider:
    """Make ``PostureSolver(model, curves=name)`` use ``build(model, parameters)``.

    Args:
        choice: the name, or an enum member whose value is the name; solvers report it.
        build: ``build(model, parameters) -> MuscleCurveSet``.
        default_parameters: the parameters the curves take by default (None: they take none).
        replace: replace curves already registered under the name (else a ValueError).

    Raises:
        ValueError: the name is registered already (and ``replace`` is False).
    """
    key = _name_of(choice)
    if key in _CURVES and not replace:
        raise ValueError(f"Muscle curves named {key!r} are registered already; choose another "
                         f"name, or pass replace=True.")
    provider = CurveProvider(choice, build, default_parameters)
    _CURVES[key] = provider
    return provider


def unregister_curves(name: Any) -> None:
    """Forget the curves registered under ``name`` (nothing if there are none)."""
    _CURVES.pop(_name_of(name), None)


def curve_names() -> tuple[str, ...]:
    """The registered muscle curves' names, in registration order."""
    return tuple(_CURVES)


def curve_provider(value: Any) -> CurveProvider:
    """The curves registered under a name (any case) or a registered choice.

    Raises:
        ValueError: an unknown name (the message lists the known ones).
    """
    if isinstance(value, (str, enum.Enum)):
        key = value.value if isinstance(value, enum.Enum) else value
        provider = _CURVES.get(key.strip().lower()) if isinstance(key, str) else None
        if provider is not None and (not isinstance(value, enum.Enum) or provider.choice is value
                                     or not isinstance(provider.choice, enum.Enum)):
            return provider
    raise ValueError(f"Unknown muscle curves {value!r}; choose one of {', '.join(_CURVES)}.")


# --------------------------------------------------------------------------- muscle groups

def register_muscle_groups(groups: Callable[[Any], dict[str, tuple[str, ...]]]) -> None:
    """Make :func:`muscle_groups` ask ``groups(muscle_names)`` (a model package's muscle table)."""
    _MUSCLE_GROUPS[:] = [groups]


def muscle_groups(muscle_names: Any) -> dict[str, tuple[str, ...]]:
    """Anatomical muscle -> its strings among ``muscle_names``, from the registered muscle table.

    Raises:
        LookupError: no model package registered a muscle table.
        ValueError: a string the table does not have (the table's message).
    """
    if not _MUSCLE_GROUPS:
        raise LookupError("No muscle table is registered; import limbsim (the paper's arm "
                          "registers its own), or group the strings with forces_by_group.")
    return _MUSCLE_GROUPS[0](muscle_names)
