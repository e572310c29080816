"""How a worker process loads a model package's model again: :class:`ModelReference`.

A study that runs on an executor (a posture batch, a Monte Carlo study) sends each worker a
frozen description of its settings, and the worker builds the model from it on its first task.
For a model package's model (the paper's arm) that description is the package's registered name
and the options it was loaded with (:attr:`limbsim.model.package.ModelPackage.load_options`: the
MJCF file, centre of mass, forearm, girdle), and the SHA-256 of the model as loaded
(:func:`model_fingerprint`). The worker loads it again and refuses a model whose digest differs
(changed in memory after loading, or its file changed on disk): nothing a worker builds is
trusted without that check.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Any

import numpy as np

from limbsim.mujoco_import import mujoco  # MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.loading import load_model

__all__ = ["ModelReference", "model_fingerprint"]


def model_fingerprint(model: Any) -> str:
    """SHA-256 of a loaded model as a worker would rebuild it: its compiled ``MjModel``
    (MuJoCo's binary image) and, for a model package's model, the muscle parameters and the
    coupling. Equal files, options and MuJoCo versions give equal digests; an edit in memory
    changes it."""
    m = model.mj_model
    image = np.zeros(mujoco.mj_sizeModel(m), dtype=np.uint8)
    mujoco.mj_saveModel(m, None, image)
    digest = hashlib.sha256(image.tobytes())
    muscles = getattr(model, "muscle_parameters", None)
    if muscles is not None:
        digest.update(repr(tuple(muscles.names)).encode())
        for name in ("fmax_N", "optimal_fibre_length_m", "tendon_slack_length_m",
                     "pennation_rad", "pcsa_m2"):
            digest.update(np.ascontiguousarray(getattr(muscles, name), dtype=float).tobytes())
    coupling = getattr(model, "coupling", None)
    if coupling is not None:
        digest.update(np.ascontiguousarray(coupling, dtype=float).tobytes())
    return digest.hexdigest()


@dataclasses.dataclass(frozen=True)
class ModelReference:
    """A model package's model, as a worker loads it again (frozen, hashable, picklable).

    Attributes:
        source: the package's registered name (``"paper"`` for the paper's arm).
        load_options: ``((option, value), ...)``, sorted, that :func:`limbsim.load_model` takes.
        sha256: :func:`model_fingerprint` of the model as the caller had it.
    """

    source: str
    load_options: tuple[tuple[str, Any], ...]
    sha256: str

    @classmethod
    def of(cls, model: Any) -> ModelReference:
        """The reference of a model package's model.

        Raises:
            ValueError: the model has no package (a model read from MuJoCo alone is loaded
                again by its own path or name).
        """
        package = getattr(model, "package", None)
        if package is None:
            raise ValueError(f"{getattr(model, 'source', type(model).__name__)} is not a model "
                             f"package's model; a worker loads it again by its path or name.")
        return cls(source=package.source, load_options=tuple(sorted(package.load_options.items())),
                   sha256=model_fingerprint(model))

    def load(self, needs: str) -> Any:
        """The model loaded again and checked against :attr:`sha256`.

        Args:
            needs: what the caller does without the check passing, for the message (e.g.
                ``"Solve without executor=, or save the model as an MJCF file."``).

        Raises:
            ValueError: it loads as another model (changed in memory after loading, or the file
                changed), naming the file and what to do.
        """
        options = dict(self.load_options)
        model = load_model(self.source, **options)
        if model_fingerprint(model) != self.sha256:
            raise ValueError(f"{options.get('path', self.source)} loads as another model in this "
                             f"worker than the caller's (it was changed in memory after loading, "
                             f"or the file changed): a worker can only rebuild a model from its "
                             f"file. {needs}")
        return model
