"""The generic engine reads only what the MJCF says, and that is enough for the paper arm.

The paper arm's own MJCF (``mjcf/upper_limb.xml`` and ``upper_limb_paper.xml``) is a MuJoCo
musculoskeletal model: 23 ``<muscle>`` actuators on spatial tendons and joint-equality
couplings of the bisector hinges. Loaded through :func:`limbsim.model.musculoskeletal.load_musculoskeletal`
(which knows no joint or muscle name), its statics must equal those of the paper arm's own
statics (:func:`limbsim.compute_statics`, which knows the model): the same moment arms and the
same torque the muscles must supply, at any posture, with a load at the hand.
"""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.statics.general import SiteLoad

JOINTS = ("shoulder", "elbow", "wrist")
# Both engines call the same MuJoCo stages on the same model; they differ only in how they map
# generalised forces to the three joints (the paper arm's coupling matrix against the generic
# chain rule through the equality polynomials): round-off only.
SAME_TOL = 1e-12  # m for moment arms, N·m for torques
POSTURES_RAD = ((0.0, np.pi / 2, 0.0), (0.5, 1.0, -0.4), (1.2, 0.3, 0.6), (-0.6, 2.4, 1.2))


@pytest.fixture(scope="module", params=["anatomical", "paper"])
def both(request):
    paper_arm = limbsim.load_model(request.param)
    generic = load_musculoskeletal(str(paper_arm.path), balanced=list(JOINTS))
    return paper_arm, generic


def test_discovery_finds_the_paper_arms_joints_muscles_and_bisector_couplings(both) -> None:
    paper_arm, generic = both
    assert tuple(c.name for c in generic.coordinates) == JOINTS
    assert generic.muscle_names == tuple(paper_arm.muscle_names)
    # the bisectors, the anatomical wrist's midcarpal helper (its second hinge) and the slide
    # of FPL's moving path point (a polynomial of the wrist)
    assert {c.follower for c in generic.couplings} <= ({f"{j}_bisector" for j in JOINTS}
                                                       | {"wrist_midcarpal", "FPL_p4_slide"})
    assert "wrist_bisector" in {c.follower for c in generic.couplings}


@pytest.mark.parametrize("q", POSTURES_RAD)
def test_generic_statics_equal_the_paper_arms_statics(both, q) -> None:
    paper_arm, generic = both
    load = 30.0  # N straight down at the end of the hand
    own = limbsim.compute_statics(paper_arm, q, [limbsim.downward_load(load, "hand_end")])
    any_model = limbsim.compute_statics(generic, dict(zip(JOINTS, q)),
                                        [SiteLoad("hand_end", (0.0, 0.0, -load))])
    assert type(any_model) is type(own) is limbsim.Statics  # one engine, one result type
    assert any_model.joint_names == JOINTS
    np.testing.assert_allclose(any_model.moment_arms_m, own.moment_arms_m, rtol=0, atol=SAME_TOL)
    np.testing.assert_allclose(any_model.required_torque_Nm, own.required_torque_Nm, rtol=0,
                               atol=SAME_TOL)
    np.testing.assert_allclose(any_model.gravity_torque_Nm, own.gravity_torque_Nm, rtol=0,
                               atol=SAME_TOL)
    # The paper arm has no springs or ligaments: nothing passive besides the muscles.
    np.testing.assert_allclose(any_model.passive_torque_Nm, 0.0, atol=SAME_TOL)
