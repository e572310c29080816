"""The batch reads the paper's arm through its model object and the registry, never by import.

The default model (the paper's arm) is loaded by name (:func:`limbsim.model.loading.load_model`, whose
registered source checks the options), its joint names, default balanced joints and segment-angle
convention come from the loaded model, and its muscle curves are found by name
(:func:`limbsim.model.registry.curve_provider`).
"""

from __future__ import annotations

import json
import types
from pathlib import Path

import numpy as np
import pytest

import limbsim
import limbsim.model.registry as model_registry
from limbsim.studies.batch.study import TABLE_COLUMNS, AngleConvention, solve_batch
from limbsim.studies.batch.inputs import _read_postures
from limbsim.studies.batch.layout import TABLE_JOINTS
from limbsim.model.model import Model
from limbsim.models.paper_arm.model import joint_to_segment_angles, segment_to_joint_angles

POSTURES = np.radians([[0.0, 90.0, 0.0], [10.0, 60.0, -10.0]])  # (N, 3) joint angles, rad
EXACT = 0.0  # the same arithmetic on the same floats: bit-identical


@pytest.fixture(scope="module")
def arm():
    return limbsim.load_model()


def test_the_table_joints_are_the_default_models(arm) -> None:
    assert TABLE_JOINTS == arm.joint_names
    assert TABLE_COLUMNS[1:4] == tuple(f"{j}_rad" for j in arm.joint_names)


def test_the_arm_declares_its_segment_angle_convention(arm) -> None:
    assert isinstance(arm, Model)
    segment = joint_to_segment_angles(POSTURES)
    np.testing.assert_allclose(arm.segment_to_joint_angles(segment),
                               segment_to_joint_angles(segment), rtol=0, atol=EXACT)


def test_segment_angles_are_converted_by_the_models_own_convention() -> None:
    """The postures keep their segment angles until a model converts them, by its method."""
    read = _read_postures(POSTURES, None)
    assert read.joint_angles(object()) is read  # joint angles: no conversion asked
    segment = _read_postures(POSTURES, AngleConvention.SEGMENT)
    np.testing.assert_array_equal(segment.angles_rad, POSTURES)  # not converted yet
    doubling = types.SimpleNamespace(segment_to_joint_angles=lambda a: 2 * np.asarray(a))
    np.testing.assert_array_equal(segment.joint_angles(doubling).angles_rad, 2 * POSTURES)
    with pytest.raises(ValueError, match=r"segment angles, and the model \(object\) has no "
                                         r"segment-angle convention; give its joint angles"):
        segment.joint_angles(object())


def test_segment_angles_give_the_joint_angles_batch() -> None:
    joint = solve_batch(POSTURES, loads=20.0)
    segment = solve_batch(joint_to_segment_angles(POSTURES), loads=20.0,
                          angle_convention="segment")
    np.testing.assert_allclose(segment.table["force_N"], joint.table["force_N"], rtol=1e-9,
                               atol=1e-9)  # N; cumsum then diff of the angles: round-off only


def test_a_variant_is_one_of_the_default_models_not_any_registered_name() -> None:
    """'myoarm' is registered (a MuJoCo model), but it is no variant of the paper's arm."""
    with pytest.raises(ValueError, match=r"Unknown model variant 'myoarm'; choose one of "
                                         r"anatomical, paper\.$"):
        solve_batch(POSTURES, variant="myoarm")


@pytest.fixture
def counted_paper_source():
    """The paper routing's registered source, wrapped to count its loads (restored after)."""
    original = model_registry.find_model("paper")
    calls: list[dict] = []

    def load(**options):
        calls.append(options)
        return original.load(**options)

    model_registry.register_model("paper", load, options=original.options, owner=original.owner,
                                  description=original.description, replace=True)
    try:
        yield calls
    finally:
        model_registry.register_model("paper", original.load, options=original.options,
                                      owner=original.owner, description=original.description,
                                      replace=True)


def test_the_batch_loads_the_arm_through_its_registered_source(counted_paper_source,
                                                               tmp_path: Path) -> None:
    out = tmp_path / "paper.csv"
    result = solve_batch(POSTURES, loads=10.0, variant="PAPER", centre_of_mass="Reference",
                         out=out)
    assert result.n_cases == len(POSTURES)
    assert counted_paper_source == [dict(centre_of_mass="Reference", forearm="supinated",
                                         shoulder_girdle=False)]
    record = json.loads(out.with_name(out.name + ".settings.json").read_text())
    assert record["settings"]["variant"] == "paper"  # canonical names, as before
    assert record["settings"]["centre_of_mass"] == "reference"
    assert record["settings"]["balanced"] == ["elbow", "wrist"]  # the model's default set


@pytest.fixture
def other_default_variant():
    """A variant of the default model's owner whose model poses other joints (removed after)."""
    owner = model_registry.default_model().owner
    options = model_registry.default_model().options
    model_registry.register_model("batch_test_other_joints",
                                  lambda **kw: types.SimpleNamespace(joint_names=("hinge",)),
                                  options=options, owner=owner)
    try:
        yield "batch_test_other_joints"
    finally:
        model_registry.unregister_model("batch_test_other_joints")


def test_a_model_whose_joints_do_not_fit_the_table_is_refused(other_default_variant) -> None:
    with pytest.raises(ValueError, match=r"columns for the joints shoulder, elbow, wrist; the "
                                         r"model 'batch_test_other_joints' poses hinge\. Give "
                                         r"it as model="):
        solve_batch(POSTURES, variant=other_default_variant)


@pytest.fixture
def renamed_paper_curves():
    """The paper's curves registered under another name (removed after)."""
    paper = model_registry.curve_provider("paper")
    model_registry.register_curves("batch_test_curves", paper.build,
                                   default_parameters=paper.default_parameters)
    try:
        yield "batch_test_curves"
    finally:
        model_registry.unregister_curves("batch_test_curves")


def test_the_batch_finds_curves_by_name(renamed_paper_curves, tmp_path: Path) -> None:
    out = tmp_path / "curves.csv"
    renamed = solve_batch(POSTURES, loads=10.0, curves=renamed_paper_curves, out=out)
    paper = solve_batch(POSTURES, loads=10.0)
    np.testing.assert_array_equal(renamed.table["force_N"], paper.table["force_N"])
    record = json.loads(out.with_name(out.name + ".settings.json").read_text())
    assert record["settings"]["curves"] == "batch_test_curves"
