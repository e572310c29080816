"""The one Monte Carlo driver (limbsim.studies.uncertainty.driver) on a kind of model of its own:
one joint, an agonist and an antagonist, whose closed-form answers the driver must reproduce. A
kind supplies only its SampleStudy.sample_statics; the draw, the runs, the force sharing and the
result's fields are the driver's."""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import scipy.stats

from limbsim.sharing import Bounds, ForceSharingProblem, Objective, Status
from limbsim.sharing.largest_load import largest_loads
from limbsim.studies.uncertainty.driver import (SampleStatics, SampleStudy, checked_run, draw,
                                                force_bounds, run_samples)

ARMS = np.array([0.04, -0.02])  # m: the agonist and the antagonist
FIXED_NM = 1.0  # the torque the agonist holds without load
FMAX = np.array([100.0, 80.0])  # nominal, N


@dataclasses.dataclass(frozen=True)
class _Lever(SampleStudy):
    """Postures: (N,) levers of the load [m]; a row: one factor on both muscles' Fmax."""

    def sample_statics(self, postures: np.ndarray, row: np.ndarray) -> SampleStatics:
        n = len(postures)
        fmax = FMAX * row[0]
        arms = np.tile(ARMS, (n, 1, 1))
        fixed = np.full((n, 1), FIXED_NM)
        per_newton = np.asarray(postures, dtype=float)[:, None]
        f_ce, f_pe = np.tile(fmax, (n, 1)), np.zeros((n, 2))
        problem = ForceSharingProblem(muscle_names=("ago", "ant"), joint_names=("j",),
                                      fmax_N=fmax, pcsa_m2=fmax / 1e6,
                                      objective=self.objective, bounds=self.bounds)
        strength = largest_loads(arms, fixed, per_newton,
                                 *force_bounds(self.bounds, f_ce, f_pe, fmax)).load
        return SampleStatics(problem, arms, fixed, per_newton, f_ce, f_pe, strength)


def _study(load_N: float) -> _Lever:
    return _Lever(objective=Objective.SUM_SQUARED_FORCE, bounds=Bounds.PAPER, balanced=("j",),
                  load_site="tip", load_direction=(0.0, 0.0, -1.0), load_N=load_N,
                  parameter_names=("fmax_scale",))


LEVERS = np.array([0.2, 0.3, 0.4])


def test_the_driver_solves_each_sample_as_the_closed_form() -> None:
    names, table = draw([("fmax_scale", scipy.stats.lognorm(s=0.2))], 8, seed=4)
    fields = run_samples(_study(2.0), LEVERS, table, 4, None)
    scale = table[:, :1]  # (S, 1)
    # the agonist alone holds the torque: 0.04 F = 1 + lever s, up to its Fmax
    np.testing.assert_allclose(fields["strength_N"], (ARMS[0] * FMAX[0] * scale - FIXED_NM) / LEVERS,
                               rtol=1e-8)  # largest_loads keeps a 1e-9 relative margin
    agonist = (FIXED_NM + 2.0 * LEVERS) / ARMS[0]
    assert fields["strength_N"].min() > 2.0  # every sample holds 2 N
    assert (fields["status"] == Status.OPTIMAL.name).all()
    np.testing.assert_allclose(fields["forces_N"][..., 0], np.broadcast_to(agonist, (8, 3)),
                               rtol=1e-6)
    np.testing.assert_allclose(fields["forces_N"][..., 1], 0.0, atol=1e-6)
    np.testing.assert_allclose(fields["max_activation"], agonist / (FMAX[0] * scale), rtol=1e-6)
    assert fields["parameter_names"] == names == ("fmax_scale",)
    assert fields["parameters"] is table and fields["seed"] == 4
    assert fields["objective"] is Objective.SUM_SQUARED_FORCE and fields["bounds"] is Bounds.PAPER


def test_a_load_beyond_a_samples_strength_is_not_held_and_an_executor_gives_the_same_bits() -> None:
    _, table = draw([("fmax_scale", scipy.stats.lognorm(s=0.2))], 6, seed=1)
    load = 11.0  # (4 f - 1) / 0.3 = 11 at f = 1.075: some samples hold it at lever 0.3, some not
    serial = run_samples(_study(load), LEVERS, table, 1, None)
    held = serial["status"] == Status.OPTIMAL.name
    np.testing.assert_array_equal(held, serial["strength_N"] >= load)
    assert held.any() and not held.all()
    assert np.isnan(serial["forces_N"][~held]).all()
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = run_samples(_study(load), LEVERS, table, 1, pool)
    for key in ("strength_N", "objective_value", "max_activation", "forces_N", "status"):
        np.testing.assert_array_equal(threaded[key], serial[key])


def test_the_draw_is_a_seeded_latin_hypercube() -> None:
    varied = [("a", scipy.stats.norm(0.0, 1.0)), ("b", scipy.stats.lognorm(s=0.1))]
    names, one = draw(varied, 10, seed=3)
    _, again = draw(varied, 10, seed=3)
    _, other = draw(varied, 10, seed=5)
    assert names == ("a", "b") and one.shape == (10, 2)
    np.testing.assert_array_equal(one, again)
    assert not np.array_equal(one, other)
    for column, (_, dist) in enumerate(varied):  # one sample per stratum of each distribution
        assert sorted(np.floor(dist.cdf(one[:, column]) * 10).astype(int)) == list(range(10))
    assert draw([], 3, seed=0)[1].shape == (3, 0)


def test_a_sample_study_without_its_statics_and_bad_run_arguments_are_refused() -> None:
    bare = SampleStudy(objective=Objective.SUM_SQUARED_FORCE, bounds=Bounds.PAPER, balanced=(),
                       load_site="tip", load_direction=(0.0, 0.0, -1.0), load_N=1.0,
                       parameter_names=())
    with pytest.raises(NotImplementedError, match="SampleStudy makes no sample statics"):
        run_samples(bare, LEVERS, np.zeros((2, 0)), 0, None)
    with pytest.raises(ValueError, match="samples must be an integer >= 2; got 1"):
        checked_run(1.0, (0, 0, -1), 1, 0, "F01")
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        checked_run(1.0, (0, 0, -1), 2, -1, "F01")
    with pytest.raises(ValueError, match="F01, F02 and F03"):
        checked_run(1.0, (0, 0, -1), 2, 0, "min_max_normalized_force")
    load, direction, objective = checked_run(3.0, (0, 0, -2), 2, 0, "F02")
    assert load == 3.0 and direction.tolist() == [0.0, 0.0, -1.0]
    assert objective is Objective.SUM_CUBED_STRESS
