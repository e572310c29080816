"""How a worker process loads a model again: :class:`ModelReference`, and :func:`model_fingerprint`.

A study that runs on an executor (a posture batch, ``PostureSolver.solve`` of N postures, a
Monte Carlo study) sends each worker a frozen description of its settings, and the worker builds
the model from it on its first task. That description is how the model was loaded and what it
was then:

* a model package's model (the paper's arm): the package's registered name and the options it
  was loaded with (:attr:`limbsim.model.package.ModelPackage.load_options`: the MJCF file,
  centre of mass, forearm, girdle);
* a MuJoCo model loaded from a registered name (``"myoelbow"``, ``"myoarm"``) or an MJCF file
  (its absolute path): the name or path and the options of :func:`limbsim.load_model`, the
  locked and balanced coordinates and the sites added (:attr:`limbsim.model.model.Model.added_sites`);

and the SHA-256 of the model as the caller had it (:func:`model_fingerprint`). The worker loads
it again and refuses a model whose digest differs (changed in memory after loading, or its file
changed on disk): nothing a worker builds is trusted without that check. A model that exists only
in memory (loaded from an ``MjSpec`` or ``MjModel``, or rebuilt from another model's
``MjModel``) has nothing to be loaded again from: :meth:`ModelReference.of` refuses it, saying
to save it as an MJCF file or to run in one process.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.mujoco_import import mujoco  # MuJoCo's safe import (MUJOCO_GL care)
from limbsim.model.added_sites import SiteSpec
from limbsim.model.loading import load_model

__all__ = ["ModelReference", "model_fingerprint"]

_MUSCLE_FIELDS = ("fmax_N", "optimal_fibre_length_m", "tendon_slack_length_m", "pennation_rad",
                  "pcsa_m2")


def model_fingerprint(model: Any) -> str:
    """SHA-256 of a loaded model as a worker would rebuild it: its compiled ``MjModel``
    (MuJoCo's binary ``mjb`` image: the MJCF and every file it includes, the added sites, the
    MuJoCo version) and, for a model package's model, the muscle parameters the package adds.
    Equal files, options and MuJoCo versions give equal digests; an edit in memory changes it.

    For a model read from MuJoCo alone this is the SHA-256 of the ``mjb`` image alone, the
    ``compiled_model_sha256`` a batch's settings record holds (:mod:`limbsim.studies.batch.record`).
    The couplings and moment arms limbsim discovers are functions of the ``MjModel``: the image
    covers them.
    """
    m = model.mj_model
    image = np.zeros(mujoco.mj_sizeModel(m), dtype=np.uint8)
    mujoco.mj_saveModel(m, None, image)
    digest = hashlib.sha256(image.tobytes())
    muscles = getattr(model, "muscle_parameters", None)
    if muscles is not None:
        digest.update(repr(tuple(muscles.names)).encode())
        for name in _MUSCLE_FIELDS:
            digest.update(np.ascontiguousarray(getattr(muscles, name), dtype=float).tobytes())
    return digest.hexdigest()


@dataclasses.dataclass(frozen=True)
class ModelReference:
    """A model as a worker loads it again (frozen, hashable, picklable).

    Attributes:
        source: the registered name (``"paper"``, ``"myoelbow"``...) or the MJCF file's absolute
            path, as :func:`limbsim.load_model` takes it.
        load_options: ``((option, value), ...)``, sorted, that :func:`limbsim.load_model` takes
            with ``source``: a package's own options, or a MuJoCo model's ``locked`` and
            ``balanced`` coordinates and ``sites`` (``(name, body, (x, y, z) m)`` each).
        sha256: :func:`model_fingerprint` of the model as the caller had it.
    """

    source: str
    load_options: tuple[tuple[str, Any], ...]
    sha256: str

    @classmethod
    def of(cls, model: Any) -> ModelReference:
        """The reference of a loaded model: a model package's, or a MuJoCo model loaded by name
        or from an MJCF file.

        Raises:
            ValueError: the model exists only in memory (loaded from an ``MjSpec`` or
                ``MjModel``, or rebuilt from another's ``MjModel``), naming it and what to do.
        """
        package = getattr(model, "package", None)
        if package is not None:
            return cls(source=package.source,
                       load_options=tuple(sorted(package.load_options.items())),
                       sha256=model_fingerprint(model))
        named = getattr(model, "named", None)
        path = getattr(model, "path", None)
        if named is None and path is None:
            raise ValueError(
                f"{getattr(model, 'source', type(model).__name__)} exists only in this process (a "
                f"model from an MjSpec or MjModel, or rebuilt after loading): a worker process "
                f"cannot load it again. Save it as an MJCF file (e.g. mujoco.mj_saveLastXML or "
                f"MjSpec.to_xml) and load that path, or run in this process (no executor=, "
                f"processes=1).")
        sites = tuple((s.name, s.body, tuple(float(v) for v in s.pos))
                      for s in getattr(model, "added_sites", ()))
        options = {"locked": tuple(model.locked), "balanced": tuple(model.balanced),
                   "sites": sites}
        return cls(source=named.name if named is not None else str(Path(path).resolve()),
                   load_options=tuple(sorted(options.items())), sha256=model_fingerprint(model))

    def load(self, needs: str) -> Any:
        """The model loaded again and checked against :attr:`sha256`.

        Args:
            needs: what the caller does without the check passing, for the message (e.g.
                ``"Solve without executor=, or save the model as an MJCF file."``).

        Raises:
            ValueError: it loads as another model (changed in memory after loading, or the file
                changed), naming the file and what to do.
            limbsim.model.musculoskeletal.ModelLoadError: the file is gone or no longer loads.
        """
        options = dict(self.load_options)
        if "sites" in options:
            options["sites"] = [SiteSpec(name, body, tuple(pos))
                                for name, body, pos in options["sites"]]
        model = load_model(self.source, **options)
        if model_fingerprint(model) != self.sha256:
            raise ValueError(f"{options.get('path', self.source)} loads as another model in this "
                             f"worker than the caller's (it was changed in memory after loading, "
                             f"or the file changed): a worker can only rebuild a model from its "
                             f"file. {needs}")
        return model
