"""The checks of force sharing's inputs: names, finite arrays of a shape, signs (each error names
the value, what was expected and what arrived)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def _names(value: Sequence[str], what: str) -> tuple[str, ...]:
    if isinstance(value, str):
        raise TypeError(f"{what} must be a sequence of names, got the single string {value!r}.")
    names = tuple(value)
    if not names:
        raise ValueError(f"{what} is empty; give at least one name.")
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"{what} must contain strings; got {name!r} ({type(name).__name__}).")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"{what} must be unique; repeated: {', '.join(duplicates)}.")
    return names


def _finite_array(value: Any, name: str, shape: tuple[int, ...], meaning: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numeric with shape {shape} ({meaning}); got {value!r}.") from None
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape} ({meaning}); got shape {array.shape}.")
    if np.isfinite(array).all():
        return array
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        raise ValueError(
            f"{name} contains a non-finite value {array[index]} at index "
            f"{index if len(index) > 1 else index[0]}; every entry must be finite."
        )
    return array


def _check_sign(array: np.ndarray, name: str, labels: tuple[str, ...], *, strict: bool, why: str) -> None:
    if (array > 0).all() if strict else (array >= 0).all():
        return
    bad = np.flatnonzero(array <= 0) if strict else np.flatnonzero(array < 0)
    if bad.size:
        k = int(bad[0])
        relation = "> 0" if strict else ">= 0"
        raise ValueError(f"{name} must be {relation} ({why}); muscle {labels[k]!r} has {array[k]}.")
