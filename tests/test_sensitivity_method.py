"""The sensitivities' one method (limbsim.studies.sensitivity_method): every model kind builds its
Partials and calls differentiate; partials of the wrong shape are refused."""

from __future__ import annotations

import numpy as np
import pytest

import limbsim
import limbsim.studies.sensitivity as paper_arm_kind
import limbsim.studies.sensitivity_models as mujoco_kind
from limbsim.studies.sensitivity import sensitivities
from limbsim.studies.sensitivity_method import Partials, differentiate


def _partials(p: int = 3, j: int = 2, k: int = 4, **wrong: np.ndarray) -> Partials:
    fields = dict(d_arms=np.zeros((p, j, k)), d_fixed=np.zeros((j, p)), d_unit=np.zeros((j, p)),
                  d_load=np.zeros(p), d_lower=np.zeros((k, p)), d_upper=np.zeros((k, p)),
                  d_fmax=np.zeros((k, p)))
    fields.update(wrong)
    return Partials(tuple(f"x{i}" for i in range(p)), ("N",) * p, np.ones(p), **fields)


def test_partials_of_the_wrong_shape_are_refused_by_name() -> None:
    assert _partials().d_arms.shape == (3, 2, 4)
    with pytest.raises(ValueError, match=r"Partials.d_fixed must have shape \(2, 3\) \(3 "
                                         r"parameters, 2 joints, 4 muscles\); got \(3, 2\)"):
        _partials(d_fixed=np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"Partials.d_fmax must have shape \(4, 3\)"):
        _partials(d_fmax=np.zeros((4, 2)))


@pytest.fixture
def calls(monkeypatch):
    """The model kinds whose sensitivities went through differentiate."""
    made: list[str] = []
    for label, module in (("paper arm", paper_arm_kind), ("mujoco", mujoco_kind)):
        def counted(*args, _label=label, **kwargs):
            made.append(_label)
            return differentiate(*args, **kwargs)

        monkeypatch.setattr(module, "differentiate", counted)
    return made


def test_the_paper_arm_goes_through_the_one_method(calls) -> None:
    s = sensitivities(limbsim.load_model(), np.radians([10.0, 80.0, 10.0]), 20.0)
    assert calls == ["paper arm"]
    assert s.d_forces.shape == (len(s.muscle_names), len(s.parameter_names))


def test_a_mujoco_model_goes_through_the_one_method(calls) -> None:
    pytest.importorskip("myo_sim", reason="MyoSuite's models: pip install -e \".[myo]\"")
    s = sensitivities(limbsim.load_model("myoelbow"), np.array([1.2]), 15.0)
    assert calls == ["mujoco"]
    assert s.parameter_names[-1] == "load_N"
