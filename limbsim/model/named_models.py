"""The models limbsim finds by name (MyoSuite's ``myoelbow`` and ``myoarm``) and the defaults each ships with.

A model loaded by name gets what a newcomer needs to solve it without reading its MJCF:

* a **default balanced set**: the coordinates the muscles balance unless ``balanced=`` (or
  ``--balance``) says otherwise. myoArm's is the arm's seven coordinates (shoulder elevation
  plane, elevation and rotation, elbow flexion, pronation-supination, wrist deviation and
  flexion); its 20 finger and thumb coordinates are held by the world, as a hand holding a
  load with a fixed grip is.
* a **default load site**: where ``--load`` acts unless ``--load-at`` names another. myoArm has
  no site at the hand's usual load point, so limbsim adds ``mc3_head_r`` at the head of the
  third metacarpal: the origin of the proximal phalanx ``3proxph_r`` in the frame of
  ``thirdmc_r``, read from the MJCF when loading (not a copied number). myoElbow's is its own
  ``wrist`` site.

The same model given as an MJCF path, an ``MjSpec`` or an ``MjModel`` has no defaults: every
coordinate not locked is balanced and a load needs a site named.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping

import mujoco

from limbsim.model.errors import MissingExtraError, ModelLoadError

__all__ = ["MYO_EXTRA_HINT", "NAMED", "NAMED_MODELS", "ChildOriginSite", "NamedModel", "named_spec"]

MYO_EXTRA_HINT = 'pip install -e ".[myo]"  (or: pip install "myo-sim==0.2.3")'
"""How to install MyoSuite's models (the ``myo`` extra of limbsim)."""


@dataclasses.dataclass(frozen=True)
class ChildOriginSite:
    """A site limbsim adds to a named model: at the origin of ``child``, in the frame of its parent ``body``.

    Attributes:
        name: the site's name.
        body: the body that carries it (the parent of ``child``).
        child: the child body whose origin (its ``pos`` in ``body``'s frame) the site marks.
        meaning: what the point is, for ``limbsim info``.
    """

    name: str
    body: str
    child: str
    meaning: str


@dataclasses.dataclass(frozen=True)
class NamedModel:
    """A model limbsim resolves by name, with its defaults.

    Attributes:
        name: the name (lower case).
        description: one line on what it is.
        balanced: the default balanced coordinates (see the module docstring).
        load_site: the default load site.
        added_sites: sites limbsim adds when loading it by name.
    """

    name: str
    description: str
    balanced: tuple[str, ...]
    load_site: str
    added_sites: tuple[ChildOriginSite, ...] = ()


MYOARM_ARM_COORDINATES = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r",
                          "pro_sup_r", "deviation_r", "flexion_r")
"""myoArm's arm: shoulder (plane of elevation, elevation, rotation), elbow, forearm, wrist."""

NAMED: Mapping[str, NamedModel] = {
    "myoelbow": NamedModel(
        "myoelbow", "MyoSuite's elbow: 1 dof, 6 muscles (myo_sim.get_xml_path('myoelbow'))",
        balanced=("r_elbow_flex",), load_site="wrist"),
    "myoarm": NamedModel(
        "myoarm", "MyoSuite's arm: 38 dof, 63 muscles, 11 couplings (myo_sim.load_spec('myoarm'))",
        balanced=MYOARM_ARM_COORDINATES, load_site="mc3_head_r",
        added_sites=(ChildOriginSite("mc3_head_r", "thirdmc_r", "3proxph_r",
                                     "head of the 3rd metacarpal (origin of the proximal phalanx "
                                     "3proxph_r)"),)),
}
"""The named models and their defaults."""

NAMED_MODELS: Mapping[str, str] = {name: m.description for name, m in NAMED.items()}
"""Model names :func:`limbsim.model.musculoskeletal.load_musculoskeletal` resolves itself, with what they are."""


def _myo_sim():
    try:
        import myo_sim  # noqa: PLC0415  (optional extra)
    except ImportError:
        raise MissingExtraError(
            f"MyoSuite's models need the 'myo-sim' package, which is not installed; install the "
            f"myo extra: {MYO_EXTRA_HINT}") from None
    return myo_sim


def named_spec(name: str) -> mujoco.MjSpec:
    """The ``MjSpec`` of a named model, with the sites limbsim adds (see :data:`NAMED`).

    Raises:
        MissingExtraError: ``myo-sim`` is not installed (says what to install).
        ModelLoadError: an added site's child body is missing or not a child of its body (a
            myo-sim version whose MJCF differs from the one these defaults were read from).
    """
    myo_sim = _myo_sim()
    with warnings.catch_warnings():
        # myo_sim composes the arm by attaching specs with an empty prefix and warns that the
        # composed model may not save to XML; limbsim compiles it in memory only.
        warnings.filterwarnings("ignore", message=".*empty prefix.*")
        if name == "myoelbow":
            spec = mujoco.MjSpec.from_file(str(myo_sim.get_xml_path("myoelbow")))
        else:
            spec = myo_sim.load_spec(name)
    for site in NAMED[name].added_sites:
        child = spec.body(site.child)
        if child is None or child.parent is None or child.parent.name != site.body:
            raise ModelLoadError(
                f"{name}'s default load site {site.name!r} sits at the origin of body {site.child!r} "
                f"in {site.body!r}, but this myo-sim's {name} has no such child body; install "
                f"myo-sim 0.2.3, or load the model from its MJCF path and add a site with SiteSpec.")
        spec.body(site.body).add_site(name=site.name, pos=[float(v) for v in child.pos])
    return spec
