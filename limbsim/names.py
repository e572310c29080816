"""Names a user gives (the joints the muscles balance, the coordinates the world holds): one check for every entry point.

:func:`checked_names` is the only place that reads a ``balanced=`` (or ``locked=``) argument:
:class:`limbsim.PostureSolver`, :func:`limbsim.studies.uncertainty.study.monte_carlo`,
:func:`limbsim.studies.sensitivity.sensitivities` (through the solver), the maps, :func:`limbsim.studies.batch.study.solve_batch`,
:class:`limbsim.model.model.Model` and the command line all refuse the same
inputs with the same message:

* a bare string (``balanced="elbow"``): a string is a sequence of letters, and taking it as one
  name in some places and as letters in others is what dropped names silently; the message
  says to write ``["elbow"]``;
* an empty list, an entry that is not a string, a name given twice;
* a name the model does not have, with the nearest names suggested (:func:`unknown_name_hint`).

Nothing is dropped or reordered here: the caller puts the names in its model's order.
"""

from __future__ import annotations

import difflib
import enum
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

E = TypeVar("E", bound=enum.Enum)

__all__ = ["LIST_ALL_UP_TO", "checked_names", "enum_option", "nearest_names", "option_hint",
           "unknown_name_hint"]

LIST_ALL_UP_TO = 20
"""A model with at most this many names of a kind lists them all when a name is unknown; a larger
one (myoArm has 1 169 sites) suggests the nearest names only."""

_CLOSE_CUTOFF = 0.6  # difflib's similarity ratio a suggestion needs (its own default)
_SUGGESTIONS = 3  # names suggested at most


def nearest_names(name: str, choices: Iterable[str], n: int = _SUGGESTIONS) -> list[str]:
    """Up to ``n`` names of ``choices`` close to ``name``: the same name in another case first,
    then difflib's closest (:func:`difflib.get_close_matches`), then names containing it."""
    choices = list(choices)
    found = [c for c in choices if c.lower() == name.lower() and c != name]
    lowered = {c.lower(): c for c in choices}
    found += [lowered[c] for c in difflib.get_close_matches(name.lower(), list(lowered), n=n,
                                                          cutoff=_CLOSE_CUTOFF)]
    if name:
        found += [c for c in choices if name.lower() in c.lower()]
    unique = list(dict.fromkeys(c for c in found if c != name))
    return unique[:n]


def unknown_name_hint(name: str, choices: Iterable[str], *, kinds: str = "names",
                      listing: str | None = None) -> str:
    """The end of an "unknown name" message: the nearest names, or all of a short list.

    Args:
        name: the name that was not found.
        choices: the names there are.
        kinds: what they are, plural (``"sites"``, ``"bodies"``).
        listing: where a long list can be read (e.g. ``"limbsim info --model myoarm lists them"``),
            said when no name is close.
    """
    choices = list(choices)
    close = nearest_names(name, choices)
    if close:
        return "did you mean " + ", ".join(repr(c) for c in close) + "?"
    if len(choices) <= LIST_ALL_UP_TO:
        return f"the {kinds} are " + ", ".join(choices) + "." if choices else f"there are no {kinds}."
    return (f"none of the {len(choices)} {kinds} is close to it"
            + (f"; {listing}." if listing else "."))


def _some(names: list[str]) -> str:
    return ", ".join(names[:LIST_ALL_UP_TO]) + (", ..." if len(names) > LIST_ALL_UP_TO else "")


def checked_names(names: Any, known: Iterable[str], *, argument: str = "balanced",
                  kind: str = "joint", role: str = "to balance",
                  unknown: Callable[[str], None] | None = None,
                  allow_empty: bool = False) -> tuple[str, ...]:
    """``names`` as a tuple, each one of ``known`` and each once, in the order given.

    Args:
        names: a list or tuple of names (not a bare string).
        known: the names the model has.
        argument: the Python parameter (``"balanced"``, ``"locked"``), named when a bare string
            arrives (the command line always gives a list).
        kind: what the names are, singular (``"joint"``, ``"coordinate"``).
        role: what they are for, as the messages say it (``"to balance"``, ``"to lock"``).
        unknown: called with a name not in ``known`` before the generic message; it may raise
            a more specific error (a coupled joint: "set its driver instead").
        allow_empty: accept an empty list (``locked=()``).

    Raises:
        ValueError: a bare string, something that is not a list of strings, an empty list
            (unless allowed), an unknown name (the nearest are suggested), a name given twice.
    """
    known = list(known)
    if isinstance(names, str):
        raise ValueError(f"{argument}= takes a list of {kind}s, not the string {names!r} (its "
                         f"letters would be read as names); write {argument}=[{names!r}].")
    try:
        items = list(names)
    except TypeError:
        raise ValueError(f"{argument}= takes a list of {kind}s ({_some(known)}); got "
                         f"{names!r}.") from None
    for item in items:
        if not isinstance(item, str):
            raise ValueError(f"The {kind}s {role} are names (strings); got {item!r} in {names!r}.")
    if not items and not allow_empty:
        raise ValueError(f"No {kind} {role} is given; name at least one of {_some(known)}.")
    seen: set[str] = set()
    for item in items:
        if item not in known:
            if unknown is not None:
                unknown(item)
            raise ValueError(f"Unknown {kind} {item!r} {role}; {unknown_name_hint(item, known, kinds=kind + 's')}")
        if item in seen:
            raise ValueError(f"{item!r} is named twice among the {kind}s {role} "
                             f"({', '.join(items)}); name each once, from {_some(known)}.")
        seen.add(item)
    return tuple(items)


def option_hint(typed: Iterable[str], known: Iterable[str]) -> str:
    """``; --angle: did you mean --angles?`` for the unknown long options among ``typed`` (the
    words argparse did not recognise) close to one of ``known``: the options it starts (what
    argparse's prefix matching would have taken), else the nearest. Empty when none is close."""
    long_names = [o[2:] for o in known if o.startswith("--")]
    hints = []
    for word in typed:
        option = word.split("=", 1)[0]
        if not option.startswith("--") or len(option) < 3:
            continue
        name = option[2:]
        close = [o for o in long_names if o.startswith(name)] or nearest_names(name, long_names, n=2)
        if close:
            hints.append(f"{option}: did you mean {' or '.join('--' + o for o in close[:2])}?")
    return ("; " + "; ".join(hints)) if hints else ""


def enum_option(cls: type[E], value: E | str, what: str, *, quoted: bool = False,
                hint: str = "") -> E:
    """The member of the string enum ``cls`` that ``value`` names: a member, or its value in
    any case (every option enum's ``parse``).

    Raises:
        ValueError: ``Unknown {what} {value!r}; choose one of ...`` (values quoted when
            ``quoted``), then ``hint``.
    """
    if isinstance(value, cls):
        return value
    try:
        return cls(str(value).lower())
    except ValueError:
        values = ", ".join(repr(m.value) if quoted else str(m.value) for m in cls)
        raise ValueError(f"Unknown {what} {value!r}; choose one of {values}{hint}.") from None
