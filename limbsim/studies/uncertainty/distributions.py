"""The paper arm's parameter distributions for :func:`limbsim.studies.uncertainty.study.monte_carlo`, with
their sources (:data:`SOURCES`), one sample's values (:class:`SampleValues`) and the model a
sample makes (:func:`perturbed_model`). :mod:`limbsim.studies.uncertainty.study` says what a sample changes;
any other MuJoCo model's distributions are :mod:`limbsim.studies.uncertainty.models`'.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.stats

from limbsim.model.model import Model
from limbsim.statics.statics_model import StaticsModel, statics_model
from limbsim.studies.uncertainty.driver import distribution_support

__all__ = ["ParameterDistributions", "SEGMENTS", "SOURCES", "SampleValues", "perturbed_model"]

SEGMENTS = ("arm", "forearm", "hand")
"""The segments whose mass and centre of mass vary (MuJoCo body names)."""

SOURCES: Mapping[str, str] = {
    "fmax_scale": (
        "Lognormal, median 1, sigma 0.2 (about 20 % coefficient of variation), independent per "
        "muscle string. Of the order of the published spreads, not fitted to them: two "
        "published parameter sets of the same MoBL-ARMS arm differ by up to 27 % per muscle "
        "(Holzbaur et al. 2005 vs Saul et al. 2015: BICshort 435.6 vs 316.8 N, BRA 987.3 vs "
        "1177.4 N; shared/reference/NOTES.md), and in 10 adults the volume fraction of a "
        "muscle, which limbsim's Fmax follows, explained on average 85 % of its inter-subject "
        "variation, with a three-fold range of total volume (Holzbaur et al. 2007, J Biomech "
        "40:742-749). The sigma itself is our assumption."),
    "optimal_fibre_length_scale": (
        "Lognormal, median 1, sigma 0.1, independent per string. An assumption: no spread of "
        "l_opt for these strings was found in the sources at hand; Bujalski et al. 2018 (J "
        "Biomech 79:67-77) rank l_opt with tendon slack length as the second group of Hill "
        "parameters by their effect on force."),
    "moment_arm_scale": (
        "Lognormal, median 1, sigma 0.1, independent per string. An assumption: moment arms "
        "scale with bone size and differ between specimens, and Monte Carlo studies point to "
        "them as a main source of model error (e.g. the rat-hindlimb study PMC5954989); no "
        "coefficient of variation for these strings is taken from a source."),
    "segment_mass_scale": (
        "Lognormal, median 1, sigma 0.1, per segment (arm, forearm, hand). An assumption, for "
        "the scatter of segment-mass regressions around an individual; the model's masses are "
        "MoBL-ARMS's (1.998, 1.339, 0.582 kg; shared/reference/NOTES.md)."),
    "com_offset": (
        "Normal, mean 0, SD 0.02 of the segment's length, along the segment. An assumption, "
        "for scale: the paper's mid-segment COM and MoBL-ARMS's lie 1.5 %, 4.9 % and 20 % of "
        "the arm's, forearm's and hand's length apart (0.5 vs 0.485, 0.451, 0.700; "
        "shared/reference/NOTES.md)."),
    "load_offset_m": (
        "Normal, mean 0, SD 0.01 m, along the hand from the load site. An assumption: where in "
        "the hand a held object's weight acts."),
}
"""Where each default distribution of :class:`ParameterDistributions` comes from."""

_POSITIVE = ("fmax_scale", "optimal_fibre_length_scale", "moment_arm_scale",
             "segment_mass_scale")
_WHAT = {"fmax_scale": "Fmax", "optimal_fibre_length_scale": "optimal fibre length",
         "moment_arm_scale": "moment arm", "segment_mass_scale": "segment mass"}


def _lognormal(sigma: float) -> Any:
    return scipy.stats.lognorm(s=sigma, scale=1.0)


@dataclasses.dataclass(frozen=True)
class ParameterDistributions:
    """The distributions the Monte Carlo draws from, each a frozen ``scipy.stats``
    distribution (anything with ``ppf`` and ``support``), or None to keep that parameter at its
    nominal value. Defaults and their sources: :data:`SOURCES`.

    Attributes:
        fmax_scale: factor on each muscle string's Fmax (and PCSA), dimensionless.
        optimal_fibre_length_scale: factor on each string's optimal fibre length.
        moment_arm_scale: factor on each string's moment arms (its column of A).
        segment_mass_scale: factor on the mass of arm, forearm and hand.
        com_offset: shift of each segment's centre of mass along the segment, in segment
            lengths (0: the model's COM).
        load_offset_m: shift of the load site along the hand, m (0: the site itself).
        sources: what each distribution is based on.

    Raises:
        ValueError: a distribution of a factor that must stay positive (Fmax, fibre length,
            moment arm, mass) allows a value below 0, or an entry is not a distribution.
    """

    fmax_scale: Any = dataclasses.field(default_factory=lambda: _lognormal(0.2))
    optimal_fibre_length_scale: Any = dataclasses.field(default_factory=lambda: _lognormal(0.1))
    moment_arm_scale: Any = dataclasses.field(default_factory=lambda: _lognormal(0.1))
    segment_mass_scale: Any = dataclasses.field(default_factory=lambda: _lognormal(0.1))
    com_offset: Any = dataclasses.field(default_factory=lambda: scipy.stats.norm(0.0, 0.02))
    load_offset_m: Any = dataclasses.field(default_factory=lambda: scipy.stats.norm(0.0, 0.01))
    sources: Mapping[str, str] = dataclasses.field(default_factory=lambda: dict(SOURCES))

    def __post_init__(self) -> None:
        for name in (*_POSITIVE, "com_offset", "load_offset_m"):
            support = distribution_support("ParameterDistributions", name, getattr(self, name))
            if support is None:
                continue
            low, high = support
            if name in _POSITIVE and low < 0:
                raise ValueError(
                    f"ParameterDistributions.{name} allows negative values (its support starts "
                    f"at {low:g}), so a sample could have a negative {_WHAT[name]}; a factor on "
                    f"{_WHAT[name]} must stay >= 0. Use a distribution on (0, inf), e.g. "
                    f"scipy.stats.lognorm(s=0.2), or a truncated one, "
                    f"scipy.stats.truncnorm(-1 / 0.2, np.inf, loc=1, scale=0.2).")
            if not (math.isfinite(low) or math.isfinite(high)) and name in _POSITIVE:
                raise ValueError(f"ParameterDistributions.{name} has no finite bound.")

    def varied(self, muscles: Sequence[str]) -> list[tuple[str, Any]]:
        """``(parameter name, distribution)`` of every varied parameter, in sample order."""
        out: list[tuple[str, Any]] = []
        for name, labels in (("fmax_scale", muscles), ("optimal_fibre_length_scale", muscles),
                             ("moment_arm_scale", muscles), ("segment_mass_scale", SEGMENTS),
                             ("com_offset", SEGMENTS)):
            dist = getattr(self, name)
            if dist is not None:
                out.extend((f"{name}[{label}]", dist) for label in labels)
        if self.load_offset_m is not None:
            out.append(("load_offset_m", self.load_offset_m))
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class SampleValues:
    """One parameter set (nominal: factors 1, offsets 0). Arrays per muscle (K,) or segment (3,)."""

    fmax_scale: np.ndarray
    optimal_fibre_length_scale: np.ndarray
    moment_arm_scale: np.ndarray
    segment_mass_scale: np.ndarray
    com_offset: np.ndarray
    load_offset_m: float = 0.0

    @classmethod
    def nominal(cls, n_muscles: int) -> SampleValues:
        return cls(np.ones(n_muscles), np.ones(n_muscles), np.ones(n_muscles), np.ones(3),
                   np.zeros(3), 0.0)

    @classmethod
    def from_named(cls, n_muscles: int, names: Sequence[str], values: np.ndarray,
                   muscles: Sequence[str]) -> SampleValues:
        """The set with the named parameters at ``values`` and the others nominal."""
        v = cls.nominal(n_muscles)
        arrays = {f.name: np.array(getattr(v, f.name), dtype=float)
                  for f in dataclasses.fields(cls) if f.name != "load_offset_m"}
        load = 0.0
        index = {"muscle": {m: i for i, m in enumerate(muscles)},
                 "segment": {s: i for i, s in enumerate(SEGMENTS)}}
        for name, value in zip(names, values):
            if name == "load_offset_m":
                load = float(value)
                continue
            group, label = name[:-1].split("[", 1)
            kind = "segment" if group in ("segment_mass_scale", "com_offset") else "muscle"
            arrays[group][index[kind][label]] = float(value)
        return cls(**arrays, load_offset_m=load)


def _segment_vectors(m: Any, load_site: str) -> dict[str, np.ndarray]:
    """Each segment's vector from its proximal joint to its distal end, in its body frame."""
    import mujoco  # noqa: PLC0415

    def body(name: str) -> int:
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

    hand_end = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand_end")
    return {"arm": np.array(m.body_pos[body("forearm")]),
            "forearm": np.array(m.body_pos[body("hand")]),
            "hand": np.array(m.site_pos[hand_end])}


def _edit_bodies(m: Any, values: SampleValues, vectors: Mapping[str, np.ndarray]) -> None:
    import mujoco  # noqa: PLC0415

    for i, seg in enumerate(SEGMENTS):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, seg)
        m.body_mass[b] *= values.segment_mass_scale[i]
        m.body_ipos[b] += values.com_offset[i] * vectors[seg]


def perturbed_model(model: Model, values: SampleValues, *, load_site: str = "hand_end",
                    statics: StaticsModel | None = None) -> tuple[Model, StaticsModel]:
    """The paper arm with one parameter set applied (the moment-arm scale excepted: it acts on
    the moment-arm matrix, see :func:`monte_carlo`), and its statics-only model.

    Copies: ``model`` and ``statics`` (default ``statics_model(model)``) are not changed.
    """
    if statics is None:
        statics = statics_model(model)
    import mujoco  # noqa: PLC0415

    m = copy.copy(model.mj_model)
    vectors = _segment_vectors(m, load_site)
    _edit_bodies(m, values, vectors)
    if values.load_offset_m:
        site = model.site_id(load_site)
        body = int(m.site_bodyid[site])
        seg = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)
        axis = vectors.get(seg, vectors["hand"])
        m.site_pos[site] += values.load_offset_m * axis / np.linalg.norm(axis)
    reduced = copy.copy(statics.mj_model)
    _edit_bodies(reduced, values, vectors)
    mus = model.muscle_parameters
    f = np.asarray(values.fmax_scale, dtype=float)
    muscles = dataclasses.replace(
        mus, fmax_N=mus.fmax_N * f, pcsa_m2=mus.pcsa_m2 * f,
        optimal_fibre_length_m=mus.optimal_fibre_length_m * values.optimal_fibre_length_scale)
    return (model.replaced(mj_model=m, package=model.package.replaced(muscle_parameters=muscles)),
            dataclasses.replace(statics, mj_model=reduced))

