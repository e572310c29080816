"""The errors of loading a MuJoCo model source (re-exported by :mod:`limbsim.model.musculoskeletal`)."""

from __future__ import annotations

__all__ = ["MissingExtraError", "ModelLoadError"]


class ModelLoadError(ValueError):
    """A model source that cannot be loaded: missing file, compile error, unsupported content."""


class MissingExtraError(ModelLoadError):
    """A named model whose package (an optional extra of limbsim) is not installed."""
