"""The one statics engine: moment arms and the torques the muscles must supply, for any model.

A posture is a batch of one. :class:`StaticsEngine` takes the paper's arm
(:class:`~limbsim.model.model.Model`) or any MuJoCo model
(:class:`~limbsim.model.model.Model`) and returns one result type,
:class:`~limbsim.statics.mechanics.Statics` (signs in :mod:`limbsim.statics.mechanics`), for one posture or
for N. Which MuJoCo path runs inside is the engine's business:

* the paper arm: :class:`limbsim.statics.batched.FastStatics` on the statics-only model of
  :mod:`limbsim.statics.statics_model` (one posture through its single-``MjData`` stages, N postures
  through ``mujoco.batch``), or, for a model with forces at rest other than gravity (springs),
  :class:`limbsim.statics.mechanics.StaticsSolver` through ``mj_inverse`` posture by posture; the two
  are tested equal;
* any other MuJoCo model: :func:`limbsim.statics.general.musculoskeletal_statics`
  (MuJoCo's stages at rest, moment arms as total derivatives through the model's couplings),
  posture by posture on one ``MjData``; N postures written into (N, ...) arrays
  (:func:`limbsim.statics.general.many_statics`).

Example::

    import numpy as np
    import limbsim

    model = limbsim.load_model()
    one = limbsim.compute_statics(model, np.radians([0, 90, 0]), [limbsim.downward_load(30.0)])
    one.moment_arms_m.shape                  # (3, 23): joints x muscles, m
    engine = limbsim.StaticsEngine(model)    # reuse it for many calls
    many = engine.compute(np.radians([[0, 90, 0], [0, 60, 10]]))
    many.moment_arms_m.shape, len(many)      # (2, 3, 23), 2
    many[1].required_torque_Nm               # posture 1, N·m

    elbow = limbsim.load_model("myoelbow")   # pip install -e ".[myo]"
    st = limbsim.compute_statics(elbow, {"r_elbow_flex": 1.2})
    st.joint_names, st.curves.active_force_N  # the balanced coordinates, MuJoCo's F0·FL
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from limbsim.mujoco_import import mujoco  # noqa: F401  (first: MuJoCo's safe import, MUJOCO_GL care)
from limbsim.statics.batched import DEFAULT_CHUNK, BodyMomentArray, FastStatics, PointLoadArray, row_load
from limbsim.statics.mechanics import PointLoad, Statics, StaticsSolver
from limbsim.model.model import Model
from limbsim.statics.general import checked_site_loads, many_statics, musculoskeletal_statics

__all__ = ["StaticsEngine", "compute_statics"]


class StaticsEngine:
    """Statics of one model, posture after posture or many at once.

    Args:
        model: the paper's arm (``limbsim.load_model()``) or any loaded MuJoCo model
            (``limbsim.load_model("myoarm")``, an MJCF path, ...).
        threads: MuJoCo threads across the postures of a batch (paper arm's batched path; 0
            uses every CPU). Results do not depend on it.
        chunk_size: postures per MuJoCo batch call (paper arm's batched path).

    Attributes:
        path: which MuJoCo path runs inside: ``"batched"`` (``mujoco.batch`` on the
            statics-only model), ``"mj_inverse"`` (the paper arm with forces at rest) or
            ``"generic"`` (any other MuJoCo model).
        note: why the batched path is not used, or "".

    Raises:
        TypeError: ``model`` is not a loaded model.
        ValueError: ``threads`` or ``chunk_size`` out of range.

    Not thread-safe: use one per thread or process.
    """

    def __init__(self, model: Any, *, threads: int = 1, chunk_size: int = DEFAULT_CHUNK) -> None:
        self.model = model
        self.note = ""
        self._fast: FastStatics | None = None
        self._reference: StaticsSolver | None = None
        if isinstance(model, Model) and model.package is None:
            self.path = "generic"
            self._data = model.new_data()
        elif isinstance(model, Model):  # a model package's: its joint-angle engine
            try:
                self._fast = FastStatics(model, chunk_size=chunk_size, threads=threads)
                self.path = "batched"
            except ValueError as e:  # forces at rest other than gravity: mj_inverse per posture
                if "generalised forces at rest" not in str(e):
                    raise
                self._reference = StaticsSolver(model)
                self.path = "mj_inverse"
                self.note = str(e)
        else:
            raise TypeError(f"StaticsEngine needs a model from limbsim.load_model(...); got "
                            f"{type(model).__name__} {model!r}.")

    def compute(self, postures: Any, loads: Iterable[Any] = ()) -> Statics:
        """Statics of one posture or of N.

        Args:
            postures: the paper arm: joint angles (shoulder, elbow, wrist) in rad, shape (3,)
                for one posture or (N, 3); a generic model: ``{coordinate: value}`` (one
                posture, unnamed coordinates at the model's default), a (Z,) array over
                ``model.coordinate_names``, or an (N, Z) array (rad or m).
            loads: the paper arm: :class:`~limbsim.statics.mechanics.PointLoad` and
                :class:`~limbsim.statics.mechanics.BodyMoment` on every posture, or
                :class:`~limbsim.statics.batched.PointLoadArray` / ``BodyMomentArray`` with one vector per
                posture; a generic model: :class:`~limbsim.statics.mechanics.PointLoad`
                on every posture.

        Returns:
            One :class:`~limbsim.statics.mechanics.Statics`: unbatched for one posture, batched (first
            axis N) for N.

        Raises:
            ValueError: bad postures (the first bad row is named), unknown sites or bodies.
            TypeError: a load of the wrong type for the model.
        """
        loads = list(loads)
        if self.path == "generic":
            return self._generic(postures, loads)
        q = np.asarray(postures, dtype=float)
        if q.ndim == 2 and q.shape[1] != 3:
            raise ValueError(f"Joint angles need shape (3,) for one posture or (N, 3) for N "
                             f"(shoulder, elbow, wrist), rad; got shape {q.shape}.")
        if q.ndim != 2:  # one posture (the model's own check names a wrong shape)
            if any(isinstance(ld, (PointLoadArray, BodyMomentArray)) for ld in loads):
                raise ValueError("PointLoadArray and BodyMomentArray give one vector per posture of "
                                 "a batch; for one posture give PointLoad or BodyMoment.")
            if self._fast is not None:
                return self._fast.compute_one(q, loads)
            return self._reference.compute(q, loads)
        if self._fast is not None:
            return self._fast.compute(q, loads)
        checked = self.model.check_joint_angles  # per row, as the batched path does
        rows = []
        for i, row in enumerate(q):
            try:
                checked(row)
            except ValueError as e:
                raise ValueError(f"Posture {i}: {e}") from None
            rows.append(self._reference.compute(row, _row_loads(loads, i, len(q))))
        return Statics.stack(rows)

    def _generic(self, postures: Any, loads: list) -> Statics:
        model = self.model
        for ld in loads:
            if not isinstance(ld, PointLoad):
                raise TypeError(f"Loads on a generic MuJoCo model are PointLoad(site, force_N); got "
                                f"{ld!r}.")
        checked_site_loads(loads)
        if postures is None or isinstance(postures, Mapping):
            return musculoskeletal_statics(model, postures, loads=loads, data=self._data)
        z = np.asarray(postures, dtype=float)
        names = model.coordinate_names
        if z.ndim == 1 and z.shape[0] == len(names):
            return musculoskeletal_statics(model, dict(zip(names, z)), loads=loads, data=self._data)
        if z.ndim != 2 or z.shape[1] != len(names):
            raise ValueError(f"Postures of {model.source} are a mapping {{coordinate: value}}, a "
                             f"({len(names)},) array or an (N, {len(names)}) array over "
                             f"model.coordinate_names; got shape {z.shape}.")
        return many_statics(model, model.qpos_many([dict(zip(names, row.tolist())) for row in z]),
                            loads, self._data)


def compute_statics(model: Any, postures: Any, loads: Iterable[Any] = (), *,
                    threads: int = 1) -> Statics:
    """Statics of one posture or of N: ``StaticsEngine(model).compute(postures, loads)``.

    Building the engine costs tens of milliseconds (the statics-only model is compiled and
    checked); keep a :class:`StaticsEngine` for repeated calls.
    """
    return StaticsEngine(model, threads=threads).compute(postures, loads)


def _row_loads(loads: Sequence[Any], i: int, n: int) -> list:
    """Posture ``i``'s loads (:func:`limbsim.statics.batched.row_load` of each), after checking
    that every per-posture array has a vector for each of the ``n`` postures."""
    for ld in loads:
        if isinstance(ld, (PointLoadArray, BodyMomentArray)):
            vec = ld.force_N if isinstance(ld, PointLoadArray) else ld.moment_Nm
            if vec.shape[0] != n:
                raise ValueError(f"{type(ld).__name__} has {vec.shape[0]} rows but there are {n} "
                                 f"postures; give one vector per posture.")
    return [row_load(ld, i) for ld in loads]
