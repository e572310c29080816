"""Tests of limbsim.render's output files, framing, colour scale and command-line help (issue 10,
items 17 and 19).

OpenGL runs in subprocesses with MUJOCO_GL=egl (a process can use only one backend); without a
working EGL those tests are skipped with the renderer's own message.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from limbsim import load_model
from limbsim import render
from limbsim.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_OK
from limbsim.cli import render as cli_render
from limbsim.models.paper_arm import figures

SUBPROCESS_TIMEOUT_S = 300
SIZE_PX = 400
WHITE_LEVEL = 250
COLOUR_CHROMA = 60  # max - min channel above this: a coloured (red) pixel, not black/gray/white
JPEG_MAGIC = b"\xff\xd8\xff"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FILL_SHARE = 0.8  # the limb spans at least this share of the image's width or height
VISIBLE_SHARE = 0.95  # each muscle's line shows (not hidden by a segment) over this share


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env["MUJOCO_GL"] = "egl"
    return env


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=_env())


def _cli(*args: str) -> subprocess.CompletedProcess:
    return _run(["-m", "limbsim.cli", "render", *args])


def _skip_without_egl(proc: subprocess.CompletedProcess) -> None:
    if proc.returncode == EXIT_ENVIRONMENT:
        pytest.skip(f"EGL is not available here: {proc.stderr.strip() or proc.stdout.strip()}")


@pytest.fixture(scope="module")
def model():
    return load_model()


# -- item 17: the file written is the file asked for ---------------------------------------


def test_out_jpg_writes_jpeg_bytes(tmp_path):
    out = tmp_path / "elbow.jpg"
    proc = _cli("--out", str(out), "--width", "64", "--height", "64")
    _skip_without_egl(proc)
    assert proc.returncode == EXIT_OK, proc.stderr
    assert out.read_bytes()[:3] == JPEG_MAGIC


def test_save_image_writes_the_format_of_the_extension(tmp_path):
    image = np.full((8, 8, 3), 200, dtype=np.uint8)
    assert render.save_image(image, tmp_path / "a.png").read_bytes()[:8] == PNG_MAGIC
    assert render.save_image(image, tmp_path / "b.JPG").read_bytes()[:3] == JPEG_MAGIC
    assert render.save_image(image, tmp_path / "c.jpeg").read_bytes()[:3] == JPEG_MAGIC
    for name in ("d.gif", "e"):
        with pytest.raises(ValueError, match=r"\.png.*\.jpg") as e:
            render.save_image(image, tmp_path / name)
        assert repr(str(tmp_path / name)) in str(e.value)
    with pytest.raises(ValueError, match="save_image"):  # save_png does not write JPEG as PNG
        render.save_png(image, tmp_path / "f.jpg")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.JPG", "c.jpeg"]


def test_unknown_extension_is_refused_before_rendering(tmp_path):
    out = tmp_path / "x.gif"
    proc = _cli("--out", str(out))
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "'.gif'" in proc.stderr and ".png" in proc.stderr and ".jpg" in proc.stderr
    assert not out.exists()


def test_empty_out_gets_a_clear_message():
    proc = _cli("--out", "")
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "PosixPath" not in proc.stderr
    assert "--out" in proc.stderr and "empty" in proc.stderr


def test_missing_folder_is_refused_and_named(tmp_path):
    missing = tmp_path / "nonexist" / "deep"
    proc = _cli("--out", str(missing / "x.png"))
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert repr(str(missing)) in proc.stderr and "create" in proc.stderr
    assert not (tmp_path / "nonexist").exists()
    proc = _cli("--figures", str(missing), "--no-video")
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert repr(str(tmp_path / "nonexist")) in proc.stderr
    assert not (tmp_path / "nonexist").exists()
    with pytest.raises(ValueError, match="does not exist"):
        render.save_png(np.zeros((4, 4, 3), dtype=np.uint8), missing / "y.png")
    assert not (tmp_path / "nonexist").exists()


def test_folder_as_out_is_refused(tmp_path):
    proc = _cli("--out", str(tmp_path))
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert f"cannot write {str(tmp_path)!r}: it is a folder" in proc.stderr


def test_too_large_image_names_the_size_limit(tmp_path):
    out = tmp_path / "huge.png"
    _skip_without_egl(_cli("--out", str(tmp_path / "small.png"), "--width", "64", "--height",
                           "64"))
    proc = _cli("--out", str(out), "--width", "20000", "--height", "20000")
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "Install an offscreen OpenGL library" not in proc.stderr
    assert "20000 x 20000" in proc.stderr and "--width" in proc.stderr
    limits = [int(w) for w in proc.stderr.replace(",", " ").split() if w.isdigit()]
    assert any(0 < n < 20000 for n in limits), proc.stderr  # the limit itself is given
    assert not out.exists()


# -- item 19: framing, colour scale, muscles over segments, help ----------------------------

FRAMING_SCRIPT = """
import json, sys
import numpy as np
import mujoco
from limbsim import load_model, render
from limbsim.models.paper_arm import figures
from limbsim.models.paper_arm.model import segment_to_joint_angles
from limbsim.models.paper_arm.paper import TABLE_2_POSITIONS

size = int(sys.argv[1])
model = load_model()
postures = {f"position_{n}": segment_to_joint_angles([p.arm_rad, p.forearm_rad, p.hand_rad])
            for n, p in TABLE_2_POSITIONS.items()}
postures["fig13"] = np.array(figures.FIG13_JOINT_ANGLES_RAD)
m, d = model.mj_model, mujoco.MjData(model.mj_model)
result = {}
with render.Renderer(model, width=size, height=size) as r:
    for name, q in postures.items():
        gray = r.render(q, label="POSITION")
        red = r.render(q, color_by="activation", values=np.ones(model.n_muscles),
                       value_range=(0.0, 1.0))
        d.qpos[:] = model.qpos(q)
        mujoco.mj_forward(m, d)
        paths = []
        for t in range(m.ntendon):
            adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
            xpos, obj = d.wrap_xpos.reshape(-1, 3), d.wrap_obj.reshape(-1)
            pts = [xpos[j].copy() for j in range(adr, adr + num) if obj[j] != -2]
            paths.append(r.project(np.array(pts)).tolist())
        joints = r.project([d.site_xpos[model.site_id(s)] for s in render.JOINT_SITES]).tolist()
        nonwhite = (gray < 250).any(axis=-1)
        nonwhite[: size // 16] = False  # the label strip
        rows, cols = np.nonzero(nonwhite)
        result[name] = {"rows": [int(rows.min()), int(rows.max())],
                        "cols": [int(cols.min()), int(cols.max())],
                        "paths": paths, "joints": joints}
        np.save(sys.argv[2] + f"/{name}.npy", red)
print(json.dumps(result))
"""


@pytest.fixture(scope="module")
def framed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("framing")
    proc = _run(["-c", FRAMING_SCRIPT, str(SIZE_PX), str(folder)])
    _skip_without_egl(proc)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    return info, {name: np.load(folder / f"{name}.npy") for name in info}


def test_the_camera_fits_the_limb(framed):
    info, _ = framed
    for name, box in info.items():
        height = box["rows"][1] - box["rows"][0]
        width = box["cols"][1] - box["cols"][0]
        assert max(height, width) >= FILL_SHARE * SIZE_PX, (name, box["rows"], box["cols"])
        assert box["rows"][0] > 0 and box["cols"][0] > 0, name  # nothing cut at the edges
        assert box["rows"][1] < SIZE_PX - 1 and box["cols"][1] < SIZE_PX - 1, name


def test_muscles_are_not_hidden_by_the_segments(framed):
    info, images = framed
    joint_clear_px = render.JOINT_RADIUS_PX * SIZE_PX / render.REFERENCE_SIZE_PX + 2
    end_clear_px = render.ATTACHMENT_RADIUS_PX * SIZE_PX / render.REFERENCE_SIZE_PX + 2
    model = load_model()
    for name, box in info.items():
        red = (images[name].max(axis=-1).astype(int)
               - images[name].min(axis=-1).astype(int)) > COLOUR_CHROMA
        joints = np.array(box["joints"])
        for muscle, path in zip(model.muscle_names, box["paths"]):
            path = np.array(path)
            samples = []
            for a, b in zip(path[:-1], path[1:]):
                n = max(2, int(np.linalg.norm(b - a) / 2))
                samples += list(a + np.linspace(0, 1, n)[:, None] * (b - a))
            samples = np.array(samples)
            keep = (np.linalg.norm(samples[:, None] - joints[None], axis=-1).min(axis=1)
                    > joint_clear_px)
            keep &= np.linalg.norm(samples - path[0], axis=1) > end_clear_px
            keep &= np.linalg.norm(samples - path[-1], axis=1) > end_clear_px
            if not keep.any():  # a short muscle wholly under its dots (ANC)
                continue
            shown = [red[int(round(r)) - 1:int(round(r)) + 2,
                         int(round(c)) - 1:int(round(c)) + 2].any()
                     for c, r in samples[keep]]
            assert np.mean(shown) >= VISIBLE_SHARE, (
                f"{muscle} in {name}: only {np.mean(shown):.0%} of its line is visible")


class _RecordingRenderer:
    """Stands in for the Renderer: records each render call, draws nothing (no OpenGL)."""

    calls: list[dict] = []

    def __init__(self, model, *, width, height, backend=None):
        self.shape = (height, width, 3)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def render(self, q, **kwargs):
        _RecordingRenderer.calls.append(kwargs)
        return np.full(self.shape, 255, dtype=np.uint8)


def test_committed_figures_use_the_fixed_activation_scale(tmp_path, monkeypatch, model):
    import mediapy

    from limbsim.render import video as render_video

    monkeypatch.setattr(render, "Renderer", _RecordingRenderer)  # the paper figures' renderer
    monkeypatch.setattr(render_video, "Renderer", _RecordingRenderer)  # the video's
    monkeypatch.setattr(render_video, "_ensure_ffmpeg", lambda: None)
    monkeypatch.setattr(mediapy, "write_video",
                        lambda path, frames, fps: Path(path).write_bytes(b"video"))
    _RecordingRenderer.calls = []
    figures.render_paper_figures(tmp_path, model=model, width=32, height=32, video=False)
    coloured = [c for c in _RecordingRenderer.calls if c.get("color_by") is not None]
    assert coloured and all(tuple(c["value_range"]) == render.ACTIVATION_RANGE
                            for c in coloured)
    video = render.render_flexion_video(model, tmp_path / "v.mp4", angles_deg=[30.0, 90.0],
                                        width=32, height=32)
    assert video.value_range == render.ACTIVATION_RANGE == (0.0, 1.0)
    assert video.activations[np.isfinite(video.activations)].max() < 1.0  # not its maximum
    auto = render.render_flexion_video(model, tmp_path / "w.mp4", angles_deg=[30.0, 90.0],
                                       width=32, height=32, value_range=None)
    assert auto.value_range[1] == pytest.approx(np.nanmax(auto.activations))


def test_command_line_colour_scale_is_fixed_unless_asked(tmp_path):
    out = tmp_path / "a.png"
    fixed = _cli("--out", str(out), "--color-by", "activation", "--width", "64", "--height",
                 "64", "--json")
    _skip_without_egl(fixed)
    assert fixed.returncode == EXIT_OK, fixed.stderr
    assert json.loads(fixed.stdout.splitlines()[-1])["value_range"] == [0.0, 1.0]
    auto = _cli("--out", str(out), "--color-by", "activation", "--auto-range", "--width", "64",
                "--height", "64", "--json")
    high = json.loads(auto.stdout.splitlines()[-1])["value_range"][1]
    assert 0.0 < high < 1.0
    chosen = _cli("--out", str(out), "--color-by", "force", "--value-range", "0", "500",
                  "--width", "64", "--height", "64", "--json")
    assert json.loads(chosen.stdout.splitlines()[-1])["value_range"] == [0.0, 500.0]
    bad = _cli("--out", str(out), "--color-by", "force", "--value-range", "5", "1")
    assert bad.returncode == EXIT_BAD_INPUT and "--value-range" in bad.stderr


def test_render_help_describes_every_option():
    parser = cli_render._parser()
    for action in parser._actions:
        if action.option_strings:
            assert action.help and len(action.help) > 10, action.option_strings


def test_colour_bar_marks_values_beyond_the_scale(model):
    values = np.full(model.n_muscles, 0.2)
    values[0] = 1.4
    colours = render.muscle_colours(model.muscle_names, values, "activation",
                                    value_range=render.ACTIVATION_RANGE)
    assert colours.n_above == 1 and math.isclose(colours.max_value, 1.4)


def test_colour_scale_options_need_color_by(tmp_path):
    out = tmp_path / "x.png"
    assert cli_render.main(["--out", str(out), "--value-range", "0", "1"]) == EXIT_BAD_INPUT
    assert cli_render.main(["--out", str(out), "--auto-range"]) == EXIT_BAD_INPUT
    assert cli_render.main(["--figures", str(tmp_path / "f"), "--color-by", "force"]) == EXIT_BAD_INPUT
    assert not out.exists() and not (tmp_path / "f").exists()


def test_rendering_twice_gives_identical_files(tmp_path):
    for name in ("a.png", "b.jpg"):
        runs = []
        for i in range(2):
            out = tmp_path / f"{i}{name}"
            proc = _cli("--out", str(out), "--color-by", "activation", "--width", "160",
                        "--height", "160")
            _skip_without_egl(proc)
            assert proc.returncode == EXIT_OK, proc.stderr
            runs.append(out.read_bytes())
        assert runs[0] == runs[1], name
