"""Maps of the reach workspace (limbsim.studies.maps.study): cells equal single solves, executors agree,
interrupted runs resume to the same map, bad input is refused."""

from concurrent.futures import Executor, Future, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import mujoco
import numpy as np
import pytest

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

import limbsim  # noqa: E402
from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.studies.maps.study import CellStatus, MapIncompleteError, effort_map, strength_map  # noqa: E402
from limbsim.sharing.largest_load import largest_loads  # noqa: E402
from limbsim.sharing import max_load_scale  # noqa: E402

STEP = 0.1  # 13 x 13 cells: small enough for the reference solver, cell by cell
LOAD = 19.6


def _serial():
    return ThreadPoolExecutor(max_workers=1)


@pytest.fixture(scope="module")
def strength():
    with _serial() as ex:
        return strength_map(STEP, executor=ex)


@pytest.fixture(scope="module")
def effort():
    with _serial() as ex:
        return effort_map(LOAD, STEP, executor=ex)


def _ok_cells(ds):
    iz, ix = np.nonzero(ds.status.values == CellStatus.OK)
    return list(zip(iz, ix))


def _posture(ds, iz, ix):
    return np.array([float(ds[n].values[iz, ix]) for n in ("shoulder_rad", "elbow_rad",
                                                            "wrist_rad")])


def _site(model, q, site="hand_end"):
    d = mujoco.MjData(model.mj_model)
    d.qpos[:] = model.qpos(q)
    mujoco.mj_kinematics(model.mj_model, d)
    return d.site_xpos[model.site_id(site)].copy()


def test_dataset_is_labelled(strength, effort):
    for ds in (strength, effort):
        assert ds.x.attrs["units"] == "m" and ds.z.attrs["units"] == "m"
        assert ds.status.attrs["flag_meanings"].split() == [s.name.lower() for s in CellStatus]
        for name, var in ds.data_vars.items():
            assert "long_name" in var.attrs, name
        assert set(np.unique(ds.status.values)) <= {s.value for s in CellStatus}
        assert (ds.status.values == CellStatus.OK).sum() > 20
        assert (ds.status.values == CellStatus.UNREACHABLE).sum() > 0
    assert strength.strength_N.attrs["units"] == "N"
    assert effort.objective_value.attrs["units"] == "Pa3"  # F02, sum of cubed stresses
    # the cell spacing and centre: the grid is centred on the shoulder
    shoulder = np.asarray(strength.attrs["shoulder_m"])
    assert np.min(np.abs(strength.x.values - shoulder[0])) < 1e-12
    assert np.min(np.abs(strength.z.values - shoulder[2])) < 1e-12
    np.testing.assert_allclose(np.diff(strength.x.values), STEP)


def test_posture_used_puts_the_site_in_the_cell(strength):
    model = limbsim.load_model()
    for iz, ix in _ok_cells(strength):
        p = _site(model, _posture(strength, iz, ix))
        assert p[0] == pytest.approx(float(strength.x[ix]), abs=1e-9)
        assert p[2] == pytest.approx(float(strength.z[iz]), abs=1e-9)
        assert p[1] == pytest.approx(float(strength.site_y_m.values[iz, ix]), abs=1e-12)


def test_strength_cells_equal_single_solves(strength):
    """The map's strength is the largest load PostureSolver.solve reports at that posture."""
    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model)  # the reference backend, cvxpy + Clarabel
    cells = _ok_cells(strength)
    picks = cells[:: max(1, len(cells) // 12)]
    for iz, ix in picks:
        q = _posture(strength, iz, ix)
        sol = solver.solve(q, [limbsim.PointLoad("hand_end", (0.0, 0.0, -1e6))])
        assert sol.status is limbsim.Status.INFEASIBLE
        value = float(strength.strength_N.values[iz, ix])
        assert value == pytest.approx(sol.max_load_N, rel=1e-6)
        # every load just below it holds, just above it does not
        assert solver.solve(q, [limbsim.downward_load(value * 0.999)]).success
        assert not solver.solve(q, [limbsim.downward_load(value * 1.001)]).success
    # the shares of the limit sum to one, and the limiting joint has the largest
    shares = np.stack([strength.limit_share_elbow.values, strength.limit_share_wrist.values])
    ok = strength.status.values == CellStatus.OK
    np.testing.assert_allclose(shares[:, ok].sum(axis=0), 1.0, atol=1e-9)
    np.testing.assert_array_equal(strength.limiting_joint.values[ok], shares[:, ok].argmax(axis=0))


def test_strength_lp_equals_max_load_scale():
    """The map's LP (with multipliers) gives max_load_scale's value."""
    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, backend="fast")
    q = np.column_stack([np.linspace(-0.5, 2.5, 12), np.linspace(0.2, 2.4, 12), np.zeros(12)])
    batch = solver.solve(q, [limbsim.PointLoadArray.downward(np.ones(12), "hand_end")])
    rows = [1, 2]
    st = batch.statics
    args = (st.moment_arms_m[:, rows], -st.gravity_torque_Nm[:, rows],
            -st.load_torque_per_newton_Nm[:, rows], batch.sharing.lower_bound_N,
            batch.sharing.upper_bound_N)
    largest = largest_loads(*args).load
    for i in range(12):
        assert largest[i] == pytest.approx(max_load_scale(*(a[i] for a in args)), rel=1e-9)


def test_limiting_share_is_the_sensitivity(strength):
    """A joint's share is the rate at which the strength falls per N·m that joint must add,
    times its torque per N: a finite difference of the LP in the fixed torque."""
    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model, backend="fast")
    iz, ix = _ok_cells(strength)[len(_ok_cells(strength)) // 2]
    q = _posture(strength, iz, ix)[None]
    b = solver.solve(q, [limbsim.PointLoadArray.downward(np.ones(1), "hand_end")])
    st = b.statics
    rows = [1, 2]
    arms, fixed = st.moment_arms_m[:, rows], -st.gravity_torque_Nm[:, rows]
    u = -st.load_torque_per_newton_Nm[:, rows]
    lo, up = b.sharing.lower_bound_N, b.sharing.upper_bound_N
    found = largest_loads(arms, fixed, u, lo, up)
    s0, share = found.load, found.limit_share
    h = 1e-4
    slopes = []
    for j in range(2):
        bumped = fixed.copy()
        bumped[0, j] += h
        slopes.append((largest_loads(arms, bumped, u, lo, up).load[0] - s0[0]) / h)
    weight = -np.array(slopes) * u[0]
    np.testing.assert_allclose(share[0], weight / weight.sum(), atol=1e-4)


def test_effort_cells_equal_single_solves(effort):
    model = limbsim.load_model()
    solver = limbsim.PostureSolver(model)  # reference backend
    cells = _ok_cells(effort)
    for iz, ix in cells[:: max(1, len(cells) // 12)]:
        q = _posture(effort, iz, ix)
        sol = solver.solve(q, [limbsim.downward_load(LOAD)])
        assert sol.success
        assert float(effort.objective_value.values[iz, ix]) == pytest.approx(
            sol.sharing.objective_value, rel=1e-6)
        assert float(effort.max_activation.values[iz, ix]) == pytest.approx(
            np.nanmax(sol.activations), rel=1e-5, abs=1e-7)
        assert float(effort.mean_activation.values[iz, ix]) == pytest.approx(
            np.nanmean(sol.activations), rel=1e-5, abs=1e-7)
        forces = effort.force_N.sel(muscle=list(sol.muscle_names)).values[iz, ix]
        np.testing.assert_allclose(forces, sol.forces_N, atol=1e-5, rtol=1e-6)
        assert effort.force_N.attrs["units"] == "N"


@pytest.mark.filterwarnings("ignore:All-NaN slice:RuntimeWarning")  # the unreachable cells
def test_effort_keeps_the_least_effort_posture():
    wrists = (-0.6, 0.0, 0.6)
    with _serial() as ex:
        both = effort_map(LOAD, STEP, wrist_rad=wrists, executor=ex)
        singles = [effort_map(LOAD, STEP, wrist_rad=(w,), executor=ex) for w in wrists]
    stacked = np.stack([s.objective_value.values for s in singles])
    best = np.nanmin(stacked, axis=0)
    ok = both.status.values == CellStatus.OK
    np.testing.assert_allclose(both.objective_value.values[ok], best[ok], rtol=1e-12)
    assert ((both.n_postures.values > 1) & ok).any()  # several postures reached some cells
    # the posture recorded is the one of the wrist that won
    which = np.nanargmin(np.where(np.isnan(stacked), np.inf, stacked), axis=0)
    np.testing.assert_allclose(both.wrist_rad.values[ok], np.array(wrists)[which[ok]])
    # and strength keeps the strongest
    with _serial() as ex:
        s_both = strength_map(STEP, wrist_rad=wrists, executor=ex, x_m=(0.0, 0.5),
                              z_m=(0.0, 0.5))
        s_single = [strength_map(STEP, wrist_rad=(w,), executor=ex, x_m=(0.0, 0.5),
                                 z_m=(0.0, 0.5)) for w in wrists]
    ok = s_both.status.values == CellStatus.OK
    np.testing.assert_allclose(
        s_both.strength_N.values[ok],
        np.nanmax(np.stack([s.strength_N.values for s in s_single]), axis=0)[ok], rtol=1e-12)


def test_load_beyond_strength_is_cannot_hold(strength):
    heavy = float(np.nanmedian(strength.strength_N.values))
    with _serial() as ex:
        ds = effort_map(heavy, STEP, executor=ex)
    weak = strength.strength_N.values < heavy * 0.999
    strong = strength.strength_N.values > heavy * 1.001
    assert np.all(ds.status.values[weak] == CellStatus.CANNOT_HOLD)
    assert np.all(ds.status.values[strong] == CellStatus.OK)
    np.testing.assert_allclose(ds.largest_load_N.values[weak], strength.strength_N.values[weak],
                               rtol=1e-6)


class _DyingExecutor(Executor):
    """Runs the first ``survive`` tasks, then behaves like a pool whose workers died."""

    def __init__(self, survive):
        self.survive = survive
        self.submitted = 0
        self.inner = ThreadPoolExecutor(max_workers=1)

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        if self.submitted > self.survive:
            f = Future()
            f.set_exception(BrokenProcessPool("A process in the process pool was terminated"))
            return f
        return self.inner.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, *, cancel_futures=False):
        self.inner.shutdown(wait=wait, cancel_futures=cancel_futures)


def test_executor_dying_mid_run_keeps_chunks_and_rerun_completes(tmp_path, strength):
    out = tmp_path / "maps"
    dying = _DyingExecutor(survive=2)
    with pytest.raises(MapIncompleteError,
                       match="4 of 6 chunks did not finish .*; the 2 finished are kept") as info:
        strength_map(STEP, executor=dying, out=out, chunk_cells=30)
    dying.shutdown()
    assert "BrokenProcessPool" in str(info.value) and "run the same call again" in str(info.value)
    parts = sorted((out / "strength.parts").glob("part-*.parquet"))
    assert len(parts) == 2
    with _serial() as ex:
        resumed = strength_map(STEP, executor=ex, out=out, chunk_cells=30)
    assert resumed.attrs["chunks_resumed"] == 2
    xr.testing.assert_equal(resumed.drop_attrs(), strength.drop_attrs())
    # a second rerun computes nothing and reads the same map
    with _serial() as ex:
        again = strength_map(STEP, executor=ex, out=out, chunk_cells=30)
    assert again.attrs["chunks_resumed"] == 6
    xr.testing.assert_equal(again.drop_attrs(), strength.drop_attrs())


def test_out_of_other_settings_is_refused(tmp_path):
    out = tmp_path / "m"
    with _serial() as ex:
        effort_map(LOAD, STEP, executor=ex, out=out, x_m=(0.0, 0.3), z_m=(0.0, 0.3))
        with pytest.raises(ValueError, match="other settings.*load_N"):
            effort_map(30.0, STEP, executor=ex, out=out, x_m=(0.0, 0.3), z_m=(0.0, 0.3))
        ds = effort_map(30.0, STEP, executor=ex, out=out, x_m=(0.0, 0.3), z_m=(0.0, 0.3),
                        resume=False)
    assert ds.attrs["chunks_resumed"] == 0 and ds.attrs["load_N"] == 30.0


def test_netcdf_round_trip(tmp_path, effort):
    path = maps.write_map(effort, tmp_path / "effort.nc")
    back = maps.read_map(path)
    xr.testing.assert_identical(back.drop_attrs(), effort.drop_attrs())
    assert back.objective_value.attrs["units"] == "Pa3"
    assert back.attrs["load_N"] == LOAD


def test_default_process_pool_equals_one_process(strength):
    ds = strength_map(STEP, chunk_cells=90)  # executor=None: a local spawn process pool
    xr.testing.assert_equal(ds.drop_attrs(), strength.drop_attrs())


def test_dask_local_cluster_equals_local_run(tmp_path, effort):
    distributed = pytest.importorskip("distributed", reason="the dask extra brings Dask")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        ds = effort_map(LOAD, STEP, executor=client.get_executor(), out=tmp_path / "d",
                        chunk_cells=40)
        workers = client.run(lambda: 1)  # {worker address: 1}
    assert len(workers) == 2
    xr.testing.assert_equal(ds.drop_attrs(), effort.drop_attrs())


@pytest.mark.parametrize("kwargs, match", [
    (dict(direction=(0.0, 0.0, 0.0)), "no direction"),
    (dict(direction=(0.0, np.nan, -1.0)), "not finite"),
    (dict(direction=(0.0, 2.0, 0.0)), "across the arm's plane"),
    (dict(step_m=0.0), "not a positive finite number"),
    (dict(step_m=-0.02), "not a positive finite number"),
    (dict(step_m=2.0), "larger than the workspace"),
    (dict(site="no_such_site"), "Unknown site"),
    (dict(x_m=(3.0, 4.0), z_m=(3.0, 4.0)), "No cell of the grid"),
    (dict(wrist_rad=()), "wrist_rad"),
])
def test_bad_input(kwargs, match):
    args = dict(step_m=STEP)
    args.update(kwargs)
    with _serial() as ex:
        with pytest.raises(ValueError, match=match):
            strength_map(executor=ex, **args)
    with pytest.raises(ValueError, match="newtons"):
        effort_map(float("nan"), STEP)
    with pytest.raises(TypeError, match="Executor"):
        strength_map(STEP, executor=object())


def test_plot_writes_a_png(tmp_path, strength, effort):
    from limbsim.studies.maps.plot import arm_cells, plot_map

    for ds in (strength, effort):
        path = plot_map(ds, tmp_path / f"{ds.attrs['kind']}.png", highlight=LOAD)
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cells = arm_cells(strength, "strength_N")
    values = [float(strength.strength_N.values[c]) for c in cells]
    assert values[0] == pytest.approx(np.nanmin(strength.strength_N.values))
    assert values[-1] == pytest.approx(np.nanmax(strength.strength_N.values))
    with pytest.raises(ValueError, match="no variable"):
        plot_map(strength, tmp_path / "x.png", variable="nope")


def test_cli_map(tmp_path, capsys):
    from limbsim.cli import main

    out = tmp_path / "cli"
    code = main(["map", "effort", "--step", "0.1", "--load", "19.6", "--out", str(out),
                 "--workers", "1"])
    assert code == 0, capsys.readouterr().err
    assert (out / "effort.nc").is_file() and (out / "effort.png").is_file()
    ds = maps.read_map(out / "effort.nc")
    assert ds.attrs["load_N"] == 19.6
    assert "cells" in capsys.readouterr().out
    assert main(["map", "strength", "--step", "0", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "step 0.0 m is not a positive finite number" in err and "Traceback" not in err
    assert main(["map", "strength", "--direction", "0", "0", "0", "--out", str(out)]) == 1
    assert "no direction" in capsys.readouterr().err


def test_killed_worker_process_keeps_chunks_and_rerun_completes(tmp_path, strength):
    """A real pool whose worker is killed (SIGKILL) mid-run: the finished part files stay, the
    error says so, and the same call completes the map."""
    import os
    import signal
    import threading
    import time
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    out = tmp_path / "killed"
    parts = out / "strength.parts"
    pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
    caught = []

    def run():
        try:
            strength_map(STEP, executor=pool, out=out, chunk_cells=8)
        except MapIncompleteError as e:
            caught.append(e)

    thread = threading.Thread(target=run)
    thread.start()
    deadline = time.monotonic() + 120
    while not list(parts.glob("part-*.parquet.sha256")) and time.monotonic() < deadline:
        time.sleep(0.02)
    for pid in list(pool._processes):  # the pool's worker processes
        os.kill(pid, signal.SIGKILL)
    thread.join(120)
    pool.shutdown(wait=False)
    # a part is kept once its checksum file follows it (killed between the two: recomputed)
    kept = len(list(parts.glob("part-*.parquet.sha256")))
    assert caught, "the map should report the dead worker"
    assert "are kept in" in str(caught[0]) and 1 <= kept < 22
    with _serial() as ex:
        resumed = strength_map(STEP, executor=ex, out=out, chunk_cells=8)
        one_process = strength_map(STEP, executor=ex, chunk_cells=8)
    assert resumed.attrs["chunks_resumed"] == kept
    xr.testing.assert_equal(resumed.drop_attrs(), one_process.drop_attrs())
    # another chunk size solves other batches: equal to round-off (a chunk with one or two
    # reachable postures takes the single-posture path)
    xr.testing.assert_allclose(resumed.drop_attrs(), strength.drop_attrs(), rtol=1e-12,
                               atol=0)


def test_missing_extra_is_named(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pyarrow" else real(name, *a))
    with pytest.raises(ValueError, match=r"pyarrow.*limbsim\[maps\]"):
        strength_map(STEP, executor=_serial(), out="unused-folder")
