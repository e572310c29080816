"""The map kinds beside strength and effort: endurance, capability, joint-load. Each cell must equal
the library's own single-posture answer at the cell's posture, computed here independently:
%MVC by a linear programme written in this file and the endurance curves of limbsim.endurance;
the force polytope of limbsim.capability; the joint reactions of limbsim.statics.joint_reactions (and
the glenohumeral angle of limbsim.statics.glenohumeral on myoArm)."""

import math

import numpy as np
import pytest
import scipy.optimize

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

import limbsim  # noqa: E402
from limbsim import endurance  # noqa: E402
from limbsim.studies.maps import study as maps
from limbsim.capability import force_polytope  # noqa: E402
from limbsim.statics.joint_reactions import solution_reactions  # noqa: E402
from limbsim.studies.maps.study import CellStatus  # noqa: E402
from limbsim.statics.engine import StaticsEngine  # noqa: E402

STEP = 0.15  # 9 x 9 cells of the paper arm's reach
LOAD = 19.6
PAPER = limbsim.load_model()
LP_RTOL = 1e-6  # two HiGHS LPs of the same problem, scaled differently


def _ok(ds):
    iz, ix = np.nonzero(ds.status.values == CellStatus.OK)
    assert iz.size >= 5
    return list(zip(iz.tolist(), ix.tolist()))


def _q(ds, iz, ix):
    return np.array([ds[n].values[iz, ix] for n in ("shoulder_rad", "elbow_rad", "wrist_rad")])


def _solver(model=PAPER, **kw):
    return limbsim.PostureSolver(model, bounds=kw.pop("bounds", "paper"), backend="fast", **kw)


def _largest_torque(arms, required, j, lower, upper):
    """max s: (A F)_j = sign(tau_j) s, (A F)_i = tau_i (i != j), lower <= F <= upper."""
    k = arms.shape[1]
    sign = -1.0 if required[j] < 0 else 1.0
    a_eq = np.hstack([arms, np.zeros((len(required), 1))])
    a_eq[j, k] = -sign
    b_eq = required.copy()
    b_eq[j] = 0.0
    res = scipy.optimize.linprog(np.r_[np.zeros(k), -1.0], A_eq=a_eq, b_eq=b_eq,
                                 bounds=[*zip(lower, upper), (0, None)], method="highs")
    assert res.status == 0
    return res.x[-1]


@pytest.fixture(scope="module")
def endurance_paper():
    return maps.endurance_map(LOAD, STEP, workers=1)


@pytest.fixture(scope="module")
def capability_paper():
    return maps.capability_map(STEP, workers=1)


@pytest.fixture(scope="module")
def joint_load_paper():
    return maps.joint_load_map(LOAD, STEP, workers=1)


def test_endurance_cells_are_limbsims_endurance_at_the_cells_mvc(endurance_paper) -> None:
    ds = endurance_paper
    solver = _solver()
    timed = 0
    for iz, ix in _ok(ds):
        sol = solver.solve(_q(ds, iz, ix), [limbsim.PointLoad("hand_end", (0.0, 0.0, -LOAD))])
        assert sol.success
        rows = [sol.statics.joint_names.index(j) for j in solver.balanced]
        arms = sol.statics.moment_arms_m[rows]
        tau = np.asarray(sol.statics.required_torque_Nm)[rows]
        lower, upper = solver.problem.formulation.force_bounds(sol.hill.active_force_N,
                                                               sol.hill.passive_force_N)
        times = []
        for j, joint in enumerate(solver.balanced):
            frac = abs(tau[j]) / _largest_torque(arms, tau, j, lower, upper)
            assert ds[f"mvc_fraction_{joint}"].values[iz, ix] == pytest.approx(frac, rel=LP_RTOL)
            region = "elbow" if joint == "elbow" else "general"
            try:
                t = endurance.endurance_time_s(f"frey_law_avin_2010_{region}_power", frac)
            except endurance.OutOfRangeError:
                t = math.nan
            got = ds[f"endurance_time_s_{joint}"].values[iz, ix]
            if math.isnan(t):
                assert math.isnan(got)
            else:
                timed += 1
                # the curve is steep: the %MVC's LP tolerance, times its slope
                assert got == pytest.approx(t, rel=1e-4)
            times.append(t)
        expected = np.nanmin(times) if np.isfinite(times).any() else math.nan
        assert ds.endurance_time_s.values[iz, ix] == pytest.approx(expected, rel=1e-4,
                                                                   nan_ok=True)
        fracs = [ds[f"mvc_fraction_{j}"].values[iz, ix] for j in solver.balanced]
        assert ds.limiting_joint.values[iz, ix] == int(np.argmax(fracs))
    assert timed > 0, "some cells lie inside the curves' fit ranges"


def test_capability_cells_are_force_polytopes_at_the_cells_posture(capability_paper) -> None:
    ds = capability_paper
    solver = _solver()
    engine = StaticsEngine(PAPER)
    for iz, ix in _ok(ds):
        q = _q(ds, iz, ix)
        sol = solver.solve(q, [])
        st = sol.statics
        rows = [st.joint_names.index(j) for j in solver.balanced]
        jac = np.array([engine.compute(q, [limbsim.PointLoad("hand_end", tuple(e))]).load_torque_Nm
                        for e in np.eye(3)]).T[rows]
        lower, upper = solver.problem.formulation.force_bounds(sol.hill.active_force_N,
                                                               sol.hill.passive_force_N)
        p = force_polytope(st.moment_arms_m[rows], lower, upper,
                           np.asarray(st.required_torque_Nm)[rows], jac)
        assert ds.polytope_volume.values[iz, ix] == pytest.approx(p.volume, rel=1e-9)
        assert ds.isotropic_force_N.values[iz, ix] == pytest.approx(p.isotropic_force_N,
                                                                    rel=1e-9, nan_ok=True)
        assert ds.polytope_dimension.values[iz, ix] == p.dimension == 2  # the planar arm
        w = [ds[f"weakest_direction_{a}"].values[iz, ix] for a in "xyz"]
        if np.all(np.isfinite(w)):
            np.testing.assert_allclose(w, p.weakest_direction, atol=1e-12)
            assert ds.weakest_force_N.values[iz, ix] == pytest.approx(
                p.largest_force_N(p.weakest_direction), rel=1e-9)


def test_joint_load_cells_are_the_joint_reactions_of_a_single_solve(joint_load_paper) -> None:
    ds = joint_load_paper
    solver = _solver()
    loads = [limbsim.PointLoad("hand_end", (0.0, 0.0, -LOAD))]
    names = [v for v in ds.data_vars if v.startswith("joint_force_N_")]
    assert {"joint_force_N_shoulder", "joint_force_N_elbow"} <= set(names)
    for iz, ix in _ok(ds):
        sol = solver.solve(_q(ds, iz, ix), loads)
        r = solution_reactions(PAPER, sol, loads)
        for name in names:
            connection = name[len("joint_force_N_"):].replace("__", "+")
            f = np.linalg.norm(r.force_world_N[r.index(connection)])
            assert ds[name].values[iz, ix] == pytest.approx(f, rel=1e-9)
        assert ds.max_joint_force_N.values[iz, ix] == pytest.approx(
            max(ds[n].values[iz, ix] for n in names))


def test_the_kinds_mark_unreachable_cells(capability_paper, joint_load_paper) -> None:
    for ds in (capability_paper, joint_load_paper):
        far = ds.status.values == CellStatus.UNREACHABLE
        # beyond the reach annulus the miss is its distance; inside it, out of the joints' range
        assert far.any() and (ds.miss_m.values[far] > 0).any()
        assert np.isnan(ds[ds.attrs["primary_variable"]].values[far]).all()


@pytest.fixture(scope="module")
def myoarm():
    try:
        return limbsim.load_model("myoarm")
    except limbsim.MissingExtraError:  # pragma: no cover - the myo extra is in the CI image
        pytest.skip("myoArm needs the myo extra: pip install -e '.[myo]'")


def _myo_posture(ds, iz, ix):
    return {c: float(ds[f"{c}_rad"].values[iz, ix]) for c in ds.attrs["moved_coordinates"].split()}


def test_myoarm_joint_load_gives_the_glenohumeral_angle(myoarm) -> None:
    from limbsim.statics.glenohumeral import glenohumeral_stability
    from limbsim.statics.general import SiteLoad

    ds = maps.joint_load_map(LOAD, 0.1, model="myoarm", x_m=(0.1, 0.2), z_m=(1.2, 1.2),
                             workers=1)
    solver = _solver(myoarm, bounds="physiological")
    loads = [SiteLoad("mc3_head_r", (0.0, 0.0, -LOAD))]
    ok = list(zip(*np.nonzero(ds.status.values == CellStatus.OK)))
    assert ok
    for iz, ix in ok:
        sol = solver.solve(_myo_posture(ds, iz, ix), loads)
        r = solution_reactions(myoarm, sol, loads)
        g = glenohumeral_stability(myoarm, r)
        assert ds.glenohumeral_angle_rad.values[iz, ix] == pytest.approx(float(g.angle_rad),
                                                                         rel=1e-9)
        assert ds.glenohumeral_inside_cone.values[iz, ix] == int(bool(g.inside_cone))
        elbow = np.linalg.norm(r.force_world_N[r.index("elbow_flexion_r")])
        assert ds.joint_force_N_elbow_flexion_r.values[iz, ix] == pytest.approx(elbow, rel=1e-9)


def test_myoarm_capability_is_the_force_polytope(myoarm) -> None:
    ds = maps.capability_map(0.1, model="myoarm", x_m=(0.1, 0.1), z_m=(1.2, 1.2), workers=1)
    assert ds.status.values[0, 0] == CellStatus.OK
    engine = StaticsEngine(myoarm)
    from limbsim.statics.general import SiteLoad

    posture = _myo_posture(ds, 0, 0)
    st = engine.compute(posture, [])
    jac = np.array([engine.compute(posture, [SiteLoad("mc3_head_r", tuple(e))]).load_torque_Nm
                    for e in np.eye(3)]).T
    solver = _solver(myoarm, bounds="physiological")
    lower, upper = solver.problem.formulation.force_bounds(st.curves.active_force_N,
                                                           st.curves.passive_force_N)
    p = force_polytope(st.moment_arms_m, lower, upper, st.required_torque_Nm, jac)
    assert ds.isotropic_force_N.values[0, 0] == pytest.approx(p.isotropic_force_N, rel=1e-6)
    assert ds.polytope_volume.values[0, 0] == pytest.approx(p.volume, rel=1e-6)


@pytest.mark.parametrize("kind", ["endurance", "capability", "joint-load"])
def test_each_kind_writes_netcdf_png_and_a_report(kind, tmp_path) -> None:
    from limbsim.cli import main
    from limbsim.report.report_file import report_html

    assert main(["map", kind, "--step", "0.3", "--workers", "1", "--out", str(tmp_path)]) == 0
    ds = maps.read_map(tmp_path / f"{kind}.nc")
    assert ds.attrs["title"] == f"limbsim {kind} map" and ds.attrs["kind"] == kind
    assert list(ds.data_vars)[:2] == ["status", ds.attrs["primary_variable"]]
    assert (tmp_path / f"{kind}.png").stat().st_size > 10_000
    page = report_html(ds)
    assert ds.attrs["primary_variable"] in page


def test_a_load_is_refused_when_it_is_not_a_force() -> None:
    with pytest.raises(ValueError, match="not a finite non-negative number"):
        maps.endurance_map(-1.0, STEP, workers=1)
