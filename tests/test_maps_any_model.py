"""Maps on another model than the paper's arm (myoArm): the grid plane, the damped-least-squares
IK per cell, strength and effort equal to single solves at each cell's posture, unreachable cells
marked, the same netCDF + PNG, and bad input refused with a clear message."""

import json
import re

import mujoco
import numpy as np
import pytest

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")

import limbsim  # noqa: E402
from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.studies.maps.ik import IK_TOLERANCE_M  # noqa: E402
from limbsim.studies.maps.settings import MapSettings  # noqa: E402
from limbsim.studies.maps.study import CellStatus  # noqa: E402
from limbsim.statics.general import SiteLoad  # noqa: E402

try:
    MYOARM = limbsim.load_model("myoarm")
except limbsim.MissingExtraError:  # pragma: no cover - the myo extra is in the CI image
    pytest.skip("myoArm needs the myo extra: pip install -e '.[myo]'", allow_module_level=True)

SITE = "mc3_head_r"
STEP = 0.3  # a coarse grid around the shoulder: 5 x 3 cells, some out of reach
X_M, Z_M = (-0.3, 0.9), (1.0, 1.6)  # grid frame: x along world -Y (anterior), z up
LOAD = 10.0
HUGE_LOAD_N = 1e7  # no posture holds it: the solve reports the largest load it can hold
STRENGTH_RTOL = 1e-6  # the map's LP and the solve's interval: the same HiGHS LP, two scalings


@pytest.fixture(scope="module")
def strength():
    return maps.strength_map(STEP, model="myoarm", x_m=X_M, z_m=Z_M, workers=1)


@pytest.fixture(scope="module")
def effort():
    return maps.effort_map(LOAD, STEP, model="myoarm", x_m=X_M, z_m=Z_M, workers=1)


def _cells(ds, status):
    iz, ix = np.nonzero(ds.status.values == status)
    return list(zip(iz.tolist(), ix.tolist()))


def _posture(ds, iz, ix):
    names = ds.attrs["moved_coordinates"].split()
    held = json.loads(ds.attrs["held_posture"])
    return {**held, **{c: float(ds[f"{c}_rad"].values[iz, ix]) for c in names}}


def _site_at(posture):
    d = MYOARM.new_data()
    d.qpos[:] = MYOARM.qpos(posture)
    mujoco.mj_kinematics(MYOARM.mj_model, d)
    return d.site_xpos[MYOARM.site_id(SITE)].copy()


def test_the_grid_plane_and_moved_coordinates_are_stated(strength) -> None:
    a = strength.attrs
    assert a["model"] == "myoarm" and a["site"] == SITE
    np.testing.assert_allclose(a["plane_axis"], [0.0, -1.0, 0.0])  # anterior
    np.testing.assert_allclose(a["plane_normal"], [-1.0, 0.0, 0.0])  # lateral (right arm)
    assert a["moved_coordinates"] == "elv_angle_r shoulder_elv_r elbow_flexion_r"
    assert a["balanced_joints"].split() == list(MYOARM.balanced)
    assert a["bounds"] == "physiological"
    # the default plane passes through the site with the arm hanging (the model's default)
    assert a["plane_offset_m"] == pytest.approx(_site_at({}) @ a["plane_normal"], abs=1e-12)
    assert "[0.0, -1.0, 0.0]" in strength.x.attrs["long_name"]


def test_reached_cells_put_the_site_on_the_cell(strength) -> None:
    a = strength.attrs
    reached = [c for c in np.ndindex(strength.status.shape)
               if strength.status.values[c] != CellStatus.UNREACHABLE]
    assert len(reached) >= 4
    for iz, ix in reached:
        target = (strength.x.values[ix] * np.asarray(a["plane_axis"])
                  + a["plane_offset_m"] * np.asarray(a["plane_normal"])
                  + np.array([0.0, 0.0, strength.z.values[iz]]))
        if strength.status.values[iz, ix] != CellStatus.OK:
            continue  # reached but not held: no posture recorded (the IK did reach it)
        reached_at = _site_at(_posture(strength, iz, ix))
        assert np.linalg.norm(reached_at - target) <= 1.5 * IK_TOLERANCE_M
        assert strength.site_y_m.values[iz, ix] == pytest.approx(a["plane_offset_m"], abs=1e-5)


def test_unreachable_cells_are_marked_not_dropped(strength) -> None:
    far = _cells(strength, CellStatus.UNREACHABLE)
    assert far, "the grid runs 0.9 m anterior of the shoulder, beyond the arm's reach"
    for iz, ix in far:
        assert strength.miss_m.values[iz, ix] > 0
        assert np.isnan(strength.strength_N.values[iz, ix])
        assert np.isnan(strength.elbow_flexion_r_rad.values[iz, ix])
    assert strength.status.size == 15  # every cell of the grid is in the map


def test_strength_equals_a_single_solve_at_the_cells_posture(strength) -> None:
    solver = limbsim.PostureSolver(MYOARM, bounds="physiological", check=False)
    ok = _cells(strength, CellStatus.OK)
    assert ok
    for iz, ix in ok:
        sol = solver.solve(_posture(strength, iz, ix), [SiteLoad(SITE, (0.0, 0.0, -HUGE_LOAD_N))])
        assert not sol.success and sol.max_load_N is not None
        assert strength.strength_N.values[iz, ix] == pytest.approx(sol.max_load_N,
                                                                  rel=STRENGTH_RTOL)
        shares = [strength[f"limit_share_{j}"].values[iz, ix] for j in MYOARM.balanced]
        assert sum(shares) == pytest.approx(1.0, abs=1e-9)


def test_effort_equals_a_single_solve_at_the_cells_posture(effort) -> None:
    solver = limbsim.PostureSolver(MYOARM, bounds="physiological", backend="fast")
    ok = _cells(effort, CellStatus.OK)
    assert ok
    for iz, ix in ok:
        sol = solver.solve(_posture(effort, iz, ix), [SiteLoad(SITE, (0.0, 0.0, -LOAD))])
        assert sol.success
        np.testing.assert_allclose(effort.force_N.values[iz, ix], sol.forces_N, rtol=1e-9,
                                   atol=1e-9)
        assert effort.max_activation.values[iz, ix] == pytest.approx(np.nanmax(sol.activations))


def test_the_same_netcdf_and_png_as_the_paper_arm(strength, tmp_path) -> None:
    from limbsim.studies.maps.plot import plot_map

    path = maps.write_map(strength, tmp_path / "strength.nc")
    back = maps.read_map(path)
    np.testing.assert_array_equal(back.strength_N.values, strength.strength_N.values)
    assert maps.settings_of(back) == maps.settings_of(strength)
    assert set(back.status.attrs["flag_meanings"].split()) >= {"ok", "unreachable"}
    image = plot_map(back, tmp_path / "strength.png")
    assert image.stat().st_size > 10_000


def test_a_paper_arm_maps_key_is_unchanged() -> None:
    key = json.loads(MapSettings(kind="strength").key())
    assert not {"model", "coordinates", "posture", "plane_axis", "plane_offset_m",
                "model_sha256"} & set(key)


def test_the_command_line_maps_myoarm(tmp_path) -> None:
    from limbsim.cli import main

    code = main(["map", "strength", "--model", "myoarm", "--set", "pro_sup_r=20",
                 "--end-site", SITE, "--step", "0.3", "--x-range", "0.3", "0.3",
                 "--z-range", "1.3", "1.3", "--workers", "1", "--out", str(tmp_path)])
    assert code == 0
    ds = maps.read_map(tmp_path / "strength.nc")
    assert json.loads(ds.attrs["held_posture"]) == {"pro_sup_r": pytest.approx(np.radians(20))}
    assert (tmp_path / "strength.png").is_file()


@pytest.mark.parametrize(("options", "words"), [
    ({"end_site": "mc3_hed_r"}, ["mc3_hed_r"]),
    ({"coordinates": ["elbow_flex_r"]}, ["elbow_flex_r"]),
    ({"posture": {"pro_sup": 0.1}}, ["pro_sup"]),
    ({"posture": {"pro_sup_r": 9.0}}, ["pro_sup_r"]),
    ({"plane_axis": (0.0, 0.0, 1.0)}, ["not horizontal"]),
    ({"coordinates": ["elbow_flexion_r"], "posture": {"elbow_flexion_r": 1.0}}, ["both moved"]),
])
def test_bad_inputs_are_refused_by_name(options, words) -> None:
    with pytest.raises(ValueError) as e:
        maps.strength_map(STEP, model="myoarm", x_m=X_M, z_m=Z_M, workers=1, **options)
    for w in words:
        assert w in str(e.value)


def test_an_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="Unknown map kind 'torque'.*joint-load"):
        maps._settings("torque", site=None, direction=(0, 0, -1), load_N=0.0, wrist_rad=0.0,
                       objective="F02", bounds=None, balanced=None, variant="anatomical",
                       centre_of_mass="midpoint")


def test_model_options_without_a_model_are_refused(tmp_path) -> None:
    from limbsim.cli import main

    assert main(["map", "strength", "--set", "elbow=10", "--out", str(tmp_path)]) == 1
    with pytest.raises(ValueError, match="for a map of another model"):
        maps.strength_map(STEP, coordinates=["elbow"], workers=1)


def test_the_resume_command_repeats_the_model_options() -> None:
    import shlex

    from limbsim.cli import build_parser
    from limbsim.cli.map import resume_command

    argv = ["map", "endurance", "--model", "myoarm", "--set", "pro_sup_r=20", "--set",
            "flexion_r=0.1", "--radians", "--move", "elv_angle_r", "shoulder_elv_r",
            "elbow_flexion_r", "--plane-axis", "0", "-1", "0", "--plane-offset", "0.2",
            "--end-site", SITE, "--out", "m"]
    args = build_parser().parse_args(argv)
    again = build_parser().parse_args(shlex.split(resume_command(args))[1:])
    for name in ("kind", "model", "set", "radians", "move", "plane_axis", "plane_offset", "site"):
        assert getattr(again, name) == getattr(args, name), name


# -- a model whose site cannot cover the grid plane (myoElbow: one coordinate, a 1-D arc) ---------

def test_a_one_coordinate_model_is_refused_before_any_cell(tmp_path) -> None:
    # myoElbow moves only r_elbow_flex: the wrist sweeps an arc, which a plane of (x, z) cells
    # meets in points at most; the map is refused with the dimensions and the way out, and
    # nothing is computed (before: 729 cells solved, all unreachable, an empty map)
    with pytest.raises(ValueError) as refused:
        maps.strength_map(0.05, model="myoelbow", workers=1, out=tmp_path)
    text = str(refused.value)
    for part in ("myoelbow", "'wrist'", "r_elbow_flex", "1 coordinate", "a curve",
                 "dimension 0 within the grid plane", "needs 2", "limbsim batch --model myoelbow",
                 "r_elbow_flex_deg"):
        assert part in text, part
    assert not list(tmp_path.iterdir())  # no part file, no map


def test_a_plane_holding_the_arc_is_refused_too() -> None:
    # turned towards the arc (plane axis -Y: normal -X, 3.5 deg from the elbow's axis), the plane
    # meets it in a curve at best, still not an area
    with pytest.raises(ValueError, match=r"sweeps a curve \(dimension 1\).* meets in .*"
                                         r"\(dimension [01] within the grid plane\).* needs 2"):
        maps.strength_map(0.05, model="myoelbow", plane_axis=(0, -1, 0), workers=1)


def test_a_one_coordinate_model_is_refused_on_the_command_line(tmp_path, capsys) -> None:
    from limbsim.cli import main

    out = tmp_path / "elbow_map"
    assert main(["map", "strength", "--model", "myoelbow", "--workers", "1",
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "r_elbow_flex" in err and "dimension 0 within the grid plane" in err
    assert "no finite value to draw" not in err  # before: the map was written, the plot failed
    assert not out.exists()  # refused before anything is written: no empty folder either


def test_the_default_myoarm_plane_is_covered_by_its_three_coordinates() -> None:
    from limbsim.studies.maps.ik import PlaneIK

    ik = PlaneIK(MYOARM, SITE, name="myoarm")
    assert (ik.site_dimension, ik.plane_dimension) == (3, 2)


def _two_joint_arm(tmp_path):
    """The render tests' side arm with a shoulder: two hinges about X, moving the hand in the
    Y-Z plane; its MJCF path."""
    from side_arm import ARM_XML

    path = tmp_path / "two_joint_arm.xml"
    path.write_text(ARM_XML.replace(
        '<body name="upper">',
        '<body name="upper"><joint name="shoulder" type="hinge" axis="-1 0 0" range="-1 1"/>'))
    return path


def test_a_planar_arm_in_another_plane_is_told_the_plane_that_holds_it(tmp_path) -> None:
    from limbsim.studies.maps.ik import PlaneIK

    path = _two_joint_arm(tmp_path)
    arm = limbsim.load_model(str(path))
    with pytest.raises(ValueError, match=r"sweeps a surface \(dimension 2\).* \(dimension 1 "
                                         r"within the grid plane\)") as refused:
        PlaneIK(arm, "hand", name=str(path))  # the default grid plane: X-Z, across the motion
    axis = json.loads(re.search(r"plane_axis=(\[[^\]]*\])", str(refused.value)).group(1))
    np.testing.assert_allclose(np.abs(axis), [0.0, 1.0, 0.0], atol=1e-9)
    ik = PlaneIK(arm, "hand", plane_axis=axis, name=str(path))
    assert (ik.site_dimension, ik.plane_dimension) == (2, 2)
    ds = maps.strength_map(0.1, model=str(path), end_site="hand", plane_axis=axis, workers=1)
    assert int((ds.status != CellStatus.UNREACHABLE).sum()) >= 4  # the advice gives a map
    with pytest.raises(ValueError, match=r"sweeps a curve.*others that move the site: shoulder"):
        PlaneIK(arm, "hand", coordinates=["elbow"], plane_axis=axis, name=str(path))


def test_a_map_with_no_reached_cell_says_why_it_draws_nothing(tmp_path) -> None:
    from limbsim.studies.maps.plot import plot_map

    path = _two_joint_arm(tmp_path)
    # a plane that covers the arm's motion, 1 m beside it: every cell is out of reach
    ds = maps.strength_map(0.1, model=str(path), end_site="hand", plane_axis=(0, 1, 0),
                           plane_offset_m=1.0, workers=1)
    assert (ds.status.values == CellStatus.UNREACHABLE).all()
    with pytest.raises(ValueError, match=rf"of the map's {ds.status.size} cells "
                                         rf"{ds.status.size} unreachable; the closest posture "
                                         rf"missed its cell by 1e\+03 mm"):
        plot_map(ds, tmp_path / "strength.png")


def test_another_models_map_checks_its_model_and_refuses_a_changed_file(tmp_path) -> None:
    """The settings hold the model's fingerprint; every worker loads the model through it
    (limbsim.studies.maps.settings.load_map_model), a resume against an edited MJCF is refused,
    and a loaded model changed after loading is refused before any cell."""
    from limbsim.model.reference import model_fingerprint
    from limbsim.studies.maps.settings import load_map_model

    path = _two_joint_arm(tmp_path)
    options = dict(model=str(path), end_site="hand", plane_axis=(0, 1, 0), workers=1)
    out = tmp_path / "map"
    ds = maps.strength_map(0.1, out=out, **options)
    settings = maps.settings_of(ds)
    assert settings.model_sha256 == model_fingerprint(limbsim.load_model(str(path)))
    assert json.loads(settings.key())["model_sha256"] == settings.model_sha256
    resumed = maps.strength_map(0.1, out=out, **options)
    assert resumed.attrs["chunks_resumed"] == 1  # the same model: its part is kept
    xr.testing.assert_equal(resumed, ds)
    arm = limbsim.load_model(str(path))
    arm.mj_model.body_mass[arm.body_id("fore")] *= 2.0
    with pytest.raises(ValueError, match=r"model= is not the model .*two_joint_arm.xml loads \(it "
                                         r"was changed after loading"):
        maps.strength_map(0.1, **{**options, "model": arm})
    path.write_text(path.read_text().replace('mass="1"', 'mass="1.5"'))  # the forearm, edited
    with pytest.raises(ValueError, match=r"holds part files of a map with other settings "
                                         r"\(changed: model_sha256\)"):
        maps.strength_map(0.1, out=out, **options)
    with pytest.raises(ValueError, match=r"two_joint_arm.xml loads as another model.*restore its "
                                         r"file, or make the map again"):
        load_map_model(settings)
