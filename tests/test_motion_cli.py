"""``limbsim motion`` (limbsim.cli.motion) on OpenSim's Arm26 example: the files it writes, resume
after a chunk is deleted or damaged, refusing to overwrite, and the errors of bad options."""

from __future__ import annotations

import os
import argparse
from pathlib import Path

import numpy as np
import pytest

from limbsim.cli import motion as cli_motion
from limbsim.exit_codes import EXIT_BAD_INPUT, EXIT_OK
from limbsim.motion import read_sto
from limbsim.motion.motion_chunks import part_name
from limbsim.motion.motion_outputs import read_motion_netcdf

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
ARM26 = SHARED / "reference" / "arm26"
MODEL = ARM26 / "mujoco" / "arm26_cvt3_mj3.xml"
MOTION = ARM26 / "opensim" / "arm26_InverseKinematics.mot"
NAME = "arm26_InverseKinematics"  # the motion's stem
MUSCLES = ("TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA")


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="limbsim")
    cli_motion.add_parser(parser.add_subparsers())
    return parser.parse_args(["motion", *argv])


def _motion(out: Path, *extra: str) -> int:
    if not MODEL.is_file():
        pytest.skip(f"the Arm26 reference is not at {ARM26} (../shared beside the repository)")
    args = _parse(["--model", str(MODEL), "--motion", str(MOTION), "--lowpass", "6",
                   "--like", "opensim", "--out", str(out), "--chunk-frames", "50",
                   "--no-progress", *extra])
    return cli_motion.run(args)


@pytest.fixture(scope="module")
def arm26_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("motion")
    return out, _motion(out)


def test_arm26_writes_activation_over_time_and_muscle(arm26_run, capsys):
    out, code = arm26_run
    assert code == EXIT_OK
    ds = read_motion_netcdf(out / f"{NAME}.nc")
    assert ds["activation"].dims == ("time", "muscle")
    assert tuple(ds.muscle.values) == MUSCLES and ds.sizes["time"] == 121
    a = ds["activation"].values
    assert np.all(a >= 0.01 - 1e-9) and np.all(a <= 1.0 + 1e-9)  # --like opensim's bounds
    assert set(ds.status.values) == {"optimal"}
    for kind in ("activation", "force"):
        table = read_sto(out / f"{NAME}_{kind}.sto")
        assert table.labels == ("time", *MUSCLES)
        assert np.array_equal(table.data[:, 1:], ds[kind].values)
    assert (out / f"{NAME}.png").stat().st_size > 10_000


def test_progress_goes_to_stderr(tmp_path, capsys):
    assert _motion(tmp_path) == EXIT_OK
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "limbsim motion: 121 frames of r_shoulder_elev, r_elbow_flex" in captured.err
    assert "solved 3 of 3 chunks" in captured.err and "wrote " in captured.err


def test_resume_solves_only_the_deleted_or_damaged_chunk(tmp_path, capsys):
    assert _motion(tmp_path) == EXIT_OK
    before = (tmp_path / f"{NAME}.nc").read_bytes()
    parts = tmp_path / f"{NAME}.parts"
    (parts / part_name(1)).unlink()
    capsys.readouterr()
    assert _motion(tmp_path, "--force") == EXIT_OK
    assert "solved 1 of 3 chunks (2 resumed" in capsys.readouterr().err
    assert (tmp_path / f"{NAME}.nc").read_bytes() == before
    damaged = bytearray((parts / part_name(2)).read_bytes())
    damaged[-3] ^= 0x01
    (parts / part_name(2)).write_bytes(bytes(damaged))
    assert _motion(tmp_path, "--force") == EXIT_OK
    err = capsys.readouterr().err
    assert "note: " in err and "part-000002.nc does not match its checksum" in err
    assert "solved 1 of 3 chunks (2 resumed" in err
    assert (tmp_path / f"{NAME}.nc").read_bytes() == before


def test_refuses_to_overwrite_without_force(arm26_run, capsys):
    out, _ = arm26_run
    stamps = {p: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert _motion(out) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{NAME}.nc" in err and "exist; pass --force to overwrite" in err
    assert {p: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()} == stamps


@pytest.mark.parametrize("extra, message", [
    (["--reserves", "r_elbo_flex=10"], "'r_elbo_flex' is not a coordinate of the model"),
    (["--reserves", "r_elbow_flex=-1"], "must be a positive number"),
    (["--reserves", "r_elbow_flex"], "is not COORD=N·m"),
    (["--lowpass", "-6"], "--lowpass -6.0 must be a positive cutoff"),
    (["--lowpass", "100"], "cutoff"),
    (["--load", "20", "--load-at", "nowhere"], "nowhere"),
    (["--load", "20", "--load-dir", "0", "0", "0", "--load-at", "r_radius_styloid_marker"],
     "has no direction"),
    (["--loads", "x.mot", "--load", "5"], "not both"),
    (["--load-id", "f_"], "--load-id names the force columns"),
    (["--chunk-frames", "0"], "--chunk-frames 0 must be at least 1"),
])
def test_bad_options_name_the_value_and_the_fix(tmp_path, capsys, extra, message):
    assert _motion(tmp_path / "out", *extra) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("limbsim motion: error: ") and message in err
    assert not (tmp_path / "out" / f"{NAME}.nc").exists()


def test_a_missing_motion_file_is_bad_input(tmp_path, capsys):
    args = _parse(["--model", str(MODEL), "--motion", str(tmp_path / "no.mot"),
                   "--out", str(tmp_path)])
    assert cli_motion.run(args) == EXIT_BAD_INPUT
    assert "no such file" in capsys.readouterr().err


def test_a_constant_load_raises_the_flexors_activation(arm26_run, tmp_path):
    out, _ = arm26_run
    assert _motion(tmp_path, "--load", "20", "--load-at", "r_radius_styloid_marker") == EXIT_OK
    light = read_motion_netcdf(out / f"{NAME}.nc")
    loaded = read_motion_netcdf(tmp_path / f"{NAME}.nc")
    bic = loaded.activation.sel(muscle="BIClong") - light.activation.sel(muscle="BIClong")
    assert float(bic.isel(time=slice(30, None)).min()) > 0.0  # a weight in the hand: more biceps


def test_a_loads_file_of_a_constant_force_equals_the_constant_load(tmp_path):
    from limbsim.motion import write_sto

    t = np.linspace(0.0, 1.0, 11)
    loads = write_sto(tmp_path / "weight.mot", t, {"hand_force_vx": np.zeros(11),
                                                   "hand_force_vy": np.zeros(11),
                                                   "hand_force_vz": np.full(11, -20.0)})
    site = ["--load-at", "r_radius_styloid_marker"]
    assert _motion(tmp_path / "file", "--loads", str(loads), *site) == EXIT_OK
    assert _motion(tmp_path / "constant", "--load", "20", *site) == EXIT_OK
    a = read_motion_netcdf(tmp_path / "file" / f"{NAME}.nc").activation
    b = read_motion_netcdf(tmp_path / "constant" / f"{NAME}.nc").activation
    assert float(np.max(np.abs(a - b))) < 1e-9


def test_frames_that_do_not_solve_exit_4_and_keep_the_files(tmp_path, monkeypatch, capsys):
    from limbsim.exit_codes import EXIT_SOLVER_FAILED
    from limbsim.motion import motion_chunks

    real = motion_chunks.solve_motion_frames

    def some_infeasible(model, kinematics, **options):
        ds = real(model, kinematics, **options).to_dataset()
        status = ds["status"].values.astype(object)
        status[kinematics.time > 0.9] = "infeasible"
        return ds.assign(status=("time", status))

    monkeypatch.setattr(motion_chunks, "solve_motion_frames", some_infeasible)
    assert _motion(tmp_path) == EXIT_SOLVER_FAILED
    err = capsys.readouterr().err
    assert "error: 12 frame(s) did not solve" in err
    assert (tmp_path / f"{NAME}.nc").is_file() and (tmp_path / f"{NAME}_force.sto").is_file()


def test_workers_write_the_same_file_as_one_process(arm26_run, tmp_path):
    """--workers 2: the chunks solved on limbsim's own process pool give the same bytes as the
    chunks solved in this process (the same chunking, the same settings)."""
    out, _ = arm26_run
    assert _motion(tmp_path, "--workers", "2", "--no-plot") == EXIT_OK
    assert (tmp_path / f"{NAME}.nc").read_bytes() == (out / f"{NAME}.nc").read_bytes()


def test_the_settings_digest_is_the_same_in_another_process() -> None:
    """A resume in a new process must find the same settings: the options' digest is made of
    their values (no pickle, no addresses, no hash seed)."""
    import subprocess
    import sys

    code = ("from limbsim.motion.external_loads import ExternalLoad\n"
            "from limbsim.motion.motion_chunks import _canonical, _digest\n"
            "load = ExternalLoad(force_N=[0.0, 0.0, -30.0], site='r_hand')\n"
            "print(_digest(_canonical((('like', 'opensim'), ('loads', (load,)), "
            "('reserves', (('r_elbow_flex', 1.0),))))))\n")
    digests = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, env={**os.environ, "PYTHONHASHSEED": seed}).stdout
               for seed in ("1", "2")}
    assert len(digests) == 1 and len(digests.pop().strip()) == 64
    from limbsim.motion.external_loads import ExternalLoad
    from limbsim.motion.motion_chunks import _canonical

    a = _canonical((ExternalLoad(force_N=[0.0, 0.0, -30.0], site="r_hand"),))
    b = _canonical((ExternalLoad(force_N=[0.0, 0.0, -31.0], site="r_hand"),))
    assert a != b and b"0x" not in a
