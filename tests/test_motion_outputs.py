"""A solved motion's files (limbsim.motion.motion_outputs) and its chunked runner
(limbsim.motion.motion_chunks): the netCDF round trip, OpenSim .sto files read back, the plot,
the video, and parts that are joined, resumed and checked."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from limbsim.motion import compute_kinematics, read_motion, read_sto
from limbsim.motion.motion_chunks import MotionChunksError, part_name, solve_in_chunks
from limbsim.motion.motion_outputs import (MotionOutputError, plot_motion, read_motion_netcdf,
                                           render_motion_video, write_motion_netcdf,
                                           write_motion_sto)
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.output.part_checksums import DamagedPartWarning
from tests import motion_fake
from tests.motion_fake import fake_solve

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
ARM26 = SHARED / "reference" / "arm26"
MODEL = ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"
MOTION = ARM26 / "opensim" / "arm26_InverseKinematics.mot"


@pytest.fixture(scope="module")
def arm26():
    if not MODEL.is_file():
        pytest.skip(f"the Arm26 reference is not at {ARM26} (../shared beside the repository)")
    model = load_musculoskeletal(str(MODEL))
    kin = compute_kinematics(read_motion(MOTION, model.mj_model), lowpass_hz=6.0)
    return model, kin


@pytest.fixture(scope="module")
def solved(arm26):
    model, kin = arm26
    ds = fake_solve(model, kin)
    ds["reserve_torque"][:, 1] = np.linspace(0.0, 2.0, kin.n_frames)  # the elbow's reserve acts
    return ds


def test_netcdf_round_trip_equals_the_dataset(solved, tmp_path):
    path = write_motion_netcdf(solved, tmp_path / "arm26.nc")
    back = read_motion_netcdf(path)
    xr.testing.assert_identical(back, solved)
    assert back["activation"].dims == ("time", "muscle")


def test_netcdf_is_not_overwritten_unless_asked(solved, tmp_path):
    path = write_motion_netcdf(solved, tmp_path / "arm26.nc")
    before = path.read_bytes()
    with pytest.raises(MotionOutputError, match="exists; pass overwrite=True"):
        write_motion_netcdf(solved.assign(activation=solved.activation * 0.5), path)
    assert path.read_bytes() == before
    write_motion_netcdf(solved.assign(activation=solved.activation * 0.5), path, overwrite=True)
    assert np.allclose(read_motion_netcdf(path).activation, solved.activation * 0.5)


def test_a_cut_netcdf_file_is_refused(solved, tmp_path):
    path = write_motion_netcdf(solved, tmp_path / "arm26.nc")
    path.write_bytes(path.read_bytes()[:300])
    with pytest.raises(MotionOutputError, match="not a netCDF3 file"):
        read_motion_netcdf(path)


def test_a_dataset_without_activation_is_refused(solved, tmp_path):
    with pytest.raises(MotionOutputError, match="no 'activation' variable over"):
        write_motion_netcdf(solved.drop_vars("activation"), tmp_path / "x.nc")


def test_sto_files_read_back_with_opensims_columns(solved, tmp_path):
    activation, force = write_motion_sto(solved, tmp_path, "arm26")
    assert (activation.name, force.name) == ("arm26_activation.sto", "arm26_force.sto")
    muscles = tuple(str(m) for m in solved.muscle.values)
    a = read_sto(activation)
    assert a.name == "Static Optimization" and a.in_degrees is False
    assert a.labels == ("time", *muscles)
    assert np.array_equal(a.data[:, 0], solved.time.values)
    assert np.array_equal(a.data[:, 1:], solved.activation.values)
    f = read_sto(force)
    # the elbow's reserve acts, the shoulder's never does: one reserve column, OpenSim's name
    assert f.labels == ("time", *muscles, "r_elbow_flex_reserve")
    assert np.array_equal(f.data[:, 1:-1], solved.force.values)
    assert np.array_equal(f.data[:, -1], solved.reserve_torque.values[:, 1])


def test_sto_files_are_not_overwritten_unless_asked(solved, tmp_path):
    write_motion_sto(solved, tmp_path, "arm26")
    with pytest.raises(MotionOutputError, match="arm26_activation.sto' exists"):
        write_motion_sto(solved, tmp_path, "arm26")
    write_motion_sto(solved, tmp_path, "arm26", overwrite=True)


def test_plot_is_a_png_and_names_unknown_coordinates(solved, tmp_path):
    from PIL import Image

    path = plot_motion(solved, tmp_path / "arm26.png")
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size[0] > 400
    with pytest.raises(MotionOutputError, match="Unknown coordinate"):
        plot_motion(solved, tmp_path / "b.png", coordinates=["knee"])
    with pytest.raises(MotionOutputError, match="exists"):
        plot_motion(solved, path)


def test_video_of_the_motion(arm26, solved, tmp_path):
    from limbsim.render import RenderError

    model, _ = arm26
    try:
        path = render_motion_video(model, solved, tmp_path / "arm26.mp4", every=30, width=160,
                                   height=160)
    except RenderError as e:
        pytest.skip(f"no OpenGL or ffmpeg here: {e}")
    assert path.stat().st_size > 1000 and path.read_bytes()[4:8] == b"ftyp"


# --- chunks ------------------------------------------------------------------------------------

def test_joined_file_equals_the_frames_solved_at_once(arm26, tmp_path):
    model, kin = arm26
    whole = fake_solve(model, kin)
    result = solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path, name="arm26",
                             chunk_frames=25)
    assert result.chunks == 5 and result.solved == (0, 1, 2, 3, 4)
    joined = read_motion_netcdf(result.path)
    xr.testing.assert_equal(joined, whole)
    in_memory = solve_in_chunks(str(MODEL), kin, solve=fake_solve, chunk_frames=25).dataset
    xr.testing.assert_equal(in_memory, whole)


def test_chunks_on_an_executor_give_the_same_file(arm26, tmp_path):
    _, kin = arm26
    here = solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path / "a",
                           chunk_frames=30)
    with ThreadPoolExecutor(2) as pool:
        there = solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path / "b",
                                chunk_frames=30, executor=pool)
    assert here.path.read_bytes() == there.path.read_bytes()


def _run(kin, out, **kw):
    return solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=out, name="arm26",
                           chunk_frames=40, overwrite=True, **kw)


def test_resume_solves_only_a_deleted_chunk(arm26, tmp_path):
    _, kin = arm26
    first = _run(kin, tmp_path)
    before = first.path.read_bytes()
    (tmp_path / "arm26.parts" / part_name(1)).unlink()
    motion_fake.SOLVED.clear()
    again = _run(kin, tmp_path)
    assert again.solved == (1,)
    assert motion_fake.SOLVED == [(float(kin.time[40]), 40)]
    assert again.path.read_bytes() == before


def test_resume_solves_a_corrupted_chunk_again_and_says_so(arm26, tmp_path):
    _, kin = arm26
    before = _run(kin, tmp_path).path.read_bytes()
    part = tmp_path / "arm26.parts" / part_name(2)
    data = bytearray(part.read_bytes())
    data[-5] ^= 0xFF  # one value of the last frame
    part.write_bytes(bytes(data))
    motion_fake.SOLVED.clear()
    with pytest.warns(DamagedPartWarning, match="part-000002.nc does not match its checksum"):
        again = _run(kin, tmp_path)
    assert again.solved == (2,) and len(motion_fake.SOLVED) == 1
    assert again.path.read_bytes() == before


def test_resume_with_other_settings_is_refused(arm26, tmp_path):
    _, kin = arm26
    _run(kin, tmp_path)
    with pytest.raises(MotionOutputError, match=r"other settings \(changed: options, "
                                                r"options_sha256\)"):
        _run(kin, tmp_path, options={"scale": 0.5})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        redone = _run(kin, tmp_path, options={"scale": 0.5}, resume=False)
    assert redone.solved == (0, 1, 2, 3)


def _edited_copy(tmp_path: Path) -> Path:
    """A copy of Arm26's MJCF (its meshes linked beside it) that the test may edit."""
    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "Geometry").symlink_to(MODEL.parent / "Geometry")
    copy = folder / MODEL.name
    copy.write_text(MODEL.read_text(encoding="utf-8"), encoding="utf-8")
    return copy


def _edit_mass(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count('mass="1.86457"') == 1  # the humerus
    path.write_text(text.replace('mass="1.86457"', 'mass="1.9"'), encoding="utf-8")


def test_resume_after_the_mjcf_changed_is_refused_naming_the_model(arm26, tmp_path):
    """The parts record the model's fingerprint: the same file resumes every part, the same path
    after an edit of one mass is refused (the parts were solved with another model), and
    resume=False solves every chunk of the edited model."""
    _, kin = arm26
    path = _edited_copy(tmp_path)
    out = tmp_path / "out"
    first = solve_in_chunks(str(path), kin, solve=fake_solve, out_dir=out, chunk_frames=40)
    assert first.solved == (0, 1, 2, 3)
    same = solve_in_chunks(str(path), kin, solve=fake_solve, out_dir=out, chunk_frames=40,
                           overwrite=True)
    assert same.solved == () and same.path.read_bytes() == first.path.read_bytes()
    _edit_mass(path)
    with pytest.raises(MotionOutputError, match=r"\(changed: model_sha256\): .*"
                                                r"arm26_cvt3_mj3.xml is not the model they were "
                                                r"solved with"):
        solve_in_chunks(str(path), kin, solve=fake_solve, out_dir=out, chunk_frames=40,
                        overwrite=True)
    redone = solve_in_chunks(str(path), kin, solve=fake_solve, out_dir=out, chunk_frames=40,
                             overwrite=True, resume=False)
    assert redone.solved == (0, 1, 2, 3)


def test_parts_of_an_earlier_version_without_the_fingerprint_are_refused(arm26, tmp_path):
    import json

    _, kin = arm26
    _run(kin, tmp_path)
    manifest = tmp_path / "arm26.parts" / "settings.json"
    record = json.loads(manifest.read_text(encoding="utf-8"))
    del record["model_sha256"]
    manifest.write_text(json.dumps(record), encoding="utf-8")
    with pytest.raises(MotionOutputError, match="did not record the model's fingerprint"):
        _run(kin, tmp_path)


def test_a_loaded_model_on_an_executor_equals_its_path_in_this_process(arm26, tmp_path):
    """A loaded Model given: the worker threads load it again by its reference and write the
    bytes of the serial run of its path (the same settings record: a resume of either keeps the
    other's parts)."""
    model, kin = arm26
    here = solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path / "a",
                           chunk_frames=30)
    with ThreadPoolExecutor(2) as pool:
        there = solve_in_chunks(model, kin, solve=fake_solve, out_dir=tmp_path / "b",
                                chunk_frames=30, executor=pool)
    assert there.solved == (0, 1, 2, 3, 4)
    assert here.path.read_bytes() == there.path.read_bytes()
    assert (tmp_path / "a" / "motion.parts" / "settings.json").read_bytes() == (
        tmp_path / "b" / "motion.parts" / "settings.json").read_bytes()


def test_a_spawned_worker_solves_the_model_of_its_reference(arm26, tmp_path):
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    model, kin = arm26
    here = solve_in_chunks(model, kin, solve=fake_solve, chunk_frames=60).dataset
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        there = solve_in_chunks(model, kin, solve=fake_solve, chunk_frames=60,
                                executor=pool).dataset
    xr.testing.assert_identical(here, there)


def test_a_worker_refuses_a_model_whose_file_changed_after_the_caller_loaded_it(arm26,
                                                                                tmp_path):
    _, kin = arm26
    path = _edited_copy(tmp_path)
    model = load_musculoskeletal(str(path))
    _edit_mass(path)
    with ThreadPoolExecutor(1) as pool, pytest.raises(
            MotionChunksError, match=r"4 of 4 chunks did not finish \(chunk 0: ValueError: "
                                     r".*arm26_cvt3_mj3.xml loads as another model"):
        solve_in_chunks(model, kin, solve=fake_solve, out_dir=tmp_path / "out",
                        chunk_frames=40, executor=pool)


def test_a_model_in_memory_is_solved_here_and_refused_on_an_executor(arm26, tmp_path):
    """A model from an MjSpec has no file a worker could load: it is solved in this process
    (the same rows as its file's), and executor= is refused, saying what to do."""
    from limbsim.mujoco_import import mujoco

    model, kin = arm26
    in_memory = load_musculoskeletal(mujoco.MjSpec.from_file(str(MODEL)))
    here = solve_in_chunks(in_memory, kin, solve=fake_solve, chunk_frames=40).dataset
    xr.testing.assert_equal(here, solve_in_chunks(model, kin, solve=fake_solve,
                                                  chunk_frames=40).dataset)  # attrs: its settings
    with ThreadPoolExecutor(1) as pool, pytest.raises(
            ValueError, match=r"exists only in this process .*Save it as an MJCF file .*"
                              r"or solve without executor="):
        solve_in_chunks(in_memory, kin, solve=fake_solve, chunk_frames=40, executor=pool)


def _failing_solve(model, kinematics, **options):
    if kinematics.time[0] > 0.5:
        raise RuntimeError("this chunk fails")
    return fake_solve(model, kinematics, **options)


def test_a_failing_chunk_keeps_the_others(arm26, tmp_path):
    _, kin = arm26
    with pytest.raises(MotionChunksError, match=r"2 of 4 chunks did not finish .*this chunk "
                                                r"fails.*the 2 finished are kept"):
        solve_in_chunks(str(MODEL), kin, solve=_failing_solve, out_dir=tmp_path, name="arm26",
                        chunk_frames=40)
    assert sorted(p.name for p in (tmp_path / "arm26.parts").glob("*.nc")) == [
        part_name(0), part_name(1)]
    assert not (tmp_path / "arm26.nc").exists()


def _labelled_solve(model, kinematics, **options):
    """A per-frame text longer than TEXT_BYTES in some chunks only: the parts' headers differ."""
    ds = fake_solve(model, kinematics, **options)
    return ds.assign(note=("time", ["x" * (1 + int(t * 400)) for t in kinematics.time]))


def test_parts_with_different_headers_are_joined_in_memory(arm26, tmp_path):
    model, kin = arm26
    result = solve_in_chunks(str(MODEL), kin, solve=_labelled_solve, out_dir=tmp_path,
                             chunk_frames=40)
    xr.testing.assert_equal(read_motion_netcdf(result.path), _labelled_solve(model, kin))


def test_bad_chunk_options_are_refused(arm26, tmp_path):
    _, kin = arm26
    with pytest.raises(MotionOutputError, match="chunk_frames=0; give a whole number"):
        solve_in_chunks(str(MODEL), kin, solve=fake_solve, chunk_frames=0)
    (tmp_path / "file").write_text("x")
    with pytest.raises(MotionOutputError, match="is a file; give a folder"):
        solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path / "file")


def test_kept_variables_come_back_with_the_file(arm26, tmp_path):
    _, kin = arm26
    result = solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path,
                             chunk_frames=40, keep=("activation", "q"))
    assert set(result.dataset.data_vars) == {"activation", "q"}
    xr.testing.assert_equal(result.dataset,
                            read_motion_netcdf(result.path)[["activation", "q"]])


OPENSIM_PYTHON = Path(__file__).resolve().parents[1].parent / "venv-opensim" / "bin" / "python"
OPENSIM_READS = """
import sys
import opensim as osim
for path in sys.argv[1:]:
    s = osim.Storage(path)
    t = osim.TimeSeriesTable(path)
    print(s.getName(), s.getSize(), t.getNumRows(), ",".join(t.getColumnLabels()))
"""


def test_opensims_own_readers_take_the_sto_files(solved, tmp_path):
    """OpenSim 4.6's Storage and TimeSeriesTable (in its own venv beside the repository, as
    benchmarks/motion.py uses it; skipped without it) read both files with their columns."""
    import subprocess

    if not OPENSIM_PYTHON.is_file():
        pytest.skip(f"no OpenSim venv at {OPENSIM_PYTHON.parent.parent} (python3 -m venv "
                    f"venv-opensim && venv-opensim/bin/pip install opensim)")
    files = write_motion_sto(solved, tmp_path, "arm26")
    run = subprocess.run([str(OPENSIM_PYTHON), "-c", OPENSIM_READS, *map(str, files)],
                         capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)  # OpenSim writes opensim.log where it runs
    assert run.returncode == 0, run.stderr
    muscles = ",".join(str(m) for m in solved.muscle.values)
    n = solved.sizes["time"]
    assert [line for line in run.stdout.splitlines() if line.startswith("Static")] == [
        f"Static Optimization {n} {n} {muscles}",
        f"Static Optimization {n} {n} {muscles},r_elbow_flex_reserve"]


def test_a_joined_file_that_changed_on_disk_is_refused(arm26, tmp_path, monkeypatch):
    """The join's read-back check: a byte of the joined file changed between writing and
    checking (a faulty disk) makes the run fail instead of leaving the file."""
    from limbsim.motion import motion_chunks

    _, kin = arm26
    check = motion_chunks._check_joined

    def flip_then_check(path, *args):
        data = bytearray(path.read_bytes())
        data[-100] ^= 0x10
        path.write_bytes(bytes(data))
        check(path, *args)

    monkeypatch.setattr(motion_chunks, "_check_joined", flip_then_check)
    with pytest.raises(MotionOutputError, match="does not read back as written"):
        solve_in_chunks(str(MODEL), kin, solve=fake_solve, out_dir=tmp_path, name="arm26",
                        chunk_frames=40)
    assert not (tmp_path / "arm26.nc").exists()
    assert not list(tmp_path.glob(".arm26.nc.*"))  # the temporary file is gone too


def test_limbsim_motion_re_exports_the_outputs_and_chunks_public_functions():
    import limbsim.motion
    from limbsim.motion import motion_chunks, motion_outputs

    for module in (motion_outputs, motion_chunks):
        for name in module.__all__:
            value = getattr(module, name)
            if callable(value):  # functions and classes; the constants stay in their module
                assert name in limbsim.motion.__all__, (module.__name__, name)
                assert getattr(limbsim.motion, name) is value
