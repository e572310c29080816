"""Read-only float arrays: what every frozen result object of limbsim stores."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["frozen_float_array"]


def frozen_float_array(value: Any) -> np.ndarray:
    """A float copy of ``value`` that cannot be written to (results stay as they were computed)."""
    array = np.array(value, dtype=float)
    array.setflags(write=False)
    return array
