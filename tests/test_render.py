"""Tests of limbsim.render.

OpenGL tests run in subprocesses, one per backend, because a process can use only one MuJoCo GL
backend; a backend that cannot work here is skipped with the renderer's own message (what was
tried and what to install). Tests without OpenGL (colour checks, camera maths, CLI input) run
in-process and never create a GL context.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import mediapy
import numpy as np
import pytest

from limbsim import load_model
from limbsim import render
from limbsim.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_OK
from limbsim.cli import render as cli_render
from limbsim.statics.mechanics import StaticsSolver

BACKENDS = ("egl", "osmesa")
SIZE_PX = 400  # small images keep each subprocess quick
POSTURE_RAD = (0.4, 1.3, 0.3)  # shoulder, elbow, wrist: every joint away from zero
SUBPROCESS_TIMEOUT_S = 180
WHITE_LEVEL = 250  # a background pixel: all channels at least this
DARK_LEVEL = 60  # a pixel of a black element: all channels at most this
COLOUR_CHROMA = 60  # max - min channel above this is a colour, not a gray
GRAY_CHROMA = 3  # the paper style is gray: max - min channel at most this (rounding)
JOINT_NEIGHBOURHOOD_PX = 1  # the (2n+1)^2 pixels around a projected joint centre must all be
# black: the joint dot's radius is 3.25 px at 400 px, so a projection off by 2 px fails

RENDER_SCRIPT = """
import json, sys
import numpy as np
from limbsim import load_model, render

backend, out, size = sys.argv[1], sys.argv[2], int(sys.argv[3])
q = json.loads(sys.argv[4])
model = load_model()
try:
    r = render.Renderer(model, width=size, height=size, backend=backend)
except render.RenderError as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(3)
errors = {}
with r:
    paper = r.render(q)
    coloured = r.render(q, color_by="activation", values=np.linspace(0.0, 1.0, model.n_muscles))
    shaded = r.render(q, style="shaded")
    for name, kwargs in {"color_by": {"color_by": "stress", "values": np.ones(model.n_muscles)},
                         "length": {"color_by": "force", "values": np.ones(3)}}.items():
        try:
            r.render(q, **kwargs)
        except ValueError as e:
            errors[name] = str(e)
    used = r.backend
np.savez(out, paper=paper, coloured=coloured, shaded=shaded)
print(json.dumps({"backend": used, "errors": errors}))
"""


def _clean_env(**extra: str) -> dict[str, str]:
    """The environment without a preset backend, so that --backend alone chooses it."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(extra)
    return env


def _run(args: list[str], **extra_env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S, env=_clean_env(**extra_env))


def _skip_if_no_backend(proc: subprocess.CompletedProcess, backend: str) -> None:
    if proc.returncode == EXIT_ENVIRONMENT:
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        message = json.loads(lines[-1])["error"] if lines else proc.stderr.strip()
        pytest.skip(f"OpenGL backend {backend} is not available here: {message}")
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    # an unclosed renderer raises at interpreter exit under OSMesa; ours must close cleanly
    assert "Exception ignored" not in proc.stderr, proc.stderr


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module", params=BACKENDS)
def rendered(request, tmp_path_factory):
    """Images of POSTURE_RAD rendered in a subprocess with one backend."""
    backend = request.param
    out = tmp_path_factory.mktemp(backend) / "images.npz"
    proc = _run(["-c", RENDER_SCRIPT, backend, str(out), str(SIZE_PX), json.dumps(POSTURE_RAD)])
    _skip_if_no_backend(proc, backend)
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    with np.load(out) as f:
        images = {k: f[k] for k in f.files}
    return backend, info, images


def _joint_pixels(model, q, sites, size=SIZE_PX) -> np.ndarray:
    """Pixel (column, row) of each site, projected independently of the renderer with the camera
    fitted to the posture (what the renderer uses for an image without colour bar or label)."""
    statics = StaticsSolver(model)
    statics.set_posture(q)
    points = np.array([statics.site_position(s) for s in sites])
    camera = render.SagittalCamera.fit(model, q, size, size)
    return render.camera_projection(points, camera, width=size, height=size)


def _chroma(image: np.ndarray) -> np.ndarray:
    return image.max(axis=-1).astype(int) - image.min(axis=-1).astype(int)


# -- OpenGL, in subprocesses ---------------------------------------------------------------


def test_images_have_the_requested_shape_and_backend(rendered):
    backend, info, images = rendered
    assert info["backend"] == backend
    for name, image in images.items():
        assert image.shape == (SIZE_PX, SIZE_PX, 3), name
        assert image.dtype == np.uint8, name


def test_paper_style_is_gray_lines_on_white(rendered):
    _, _, images = rendered
    image = images["paper"]
    white = (image >= WHITE_LEVEL).all(axis=-1).mean()
    dark = (image <= DARK_LEVEL).all(axis=-1).mean()
    assert white > 0.9, f"only {white:.1%} white: the background is not white"
    assert 0.001 < dark < 0.05, f"{dark:.2%} of the pixels are black"
    assert _chroma(image).max() <= GRAY_CHROMA, "the paper style has coloured pixels"
    assert image[0, 0].tolist() == [255, 255, 255]


def test_joint_centres_are_black_where_the_camera_projects_them(rendered, model):
    _, _, images = rendered
    image = images["paper"]
    sites = ("shoulder_centre", "elbow_centre", "wrist_centre", "hand_end")
    for site, (col, row) in zip(sites, _joint_pixels(model, POSTURE_RAD, sites)):
        r, c = int(round(row)), int(round(col))
        n = 0 if site == "hand_end" else JOINT_NEIGHBOURHOOD_PX  # no dot at the end: a line
        patch = image[r - n:r + n + 1, c - n:c + n + 1]
        assert patch.shape[:2] == (2 * n + 1, 2 * n + 1), f"{site} projects off the image"
        assert patch.max() <= DARK_LEVEL, f"{site} at pixel ({r}, {c}) is not black: {patch}"
    # and the fitted camera's free border, away from the limb, is background
    border = int(render.FIT_MARGIN_PX * SIZE_PX / render.REFERENCE_SIZE_PX) // 2
    for row, col in ((SIZE_PX // 2, border), (border, SIZE_PX // 2),
                     (SIZE_PX // 2, SIZE_PX - 1 - border)):
        assert image[row, col].min() >= WHITE_LEVEL, (row, col)


def test_colour_by_activation_colours_the_muscles(rendered):
    _, _, images = rendered
    chroma = _chroma(images["coloured"])
    assert (chroma > COLOUR_CHROMA).sum() > 200, "no coloured muscles or colour bar"
    bar = images["coloured"][40:160, 6:14]  # the colour bar at the left edge (400 px image)
    assert (_chroma(bar) > COLOUR_CHROMA).mean() > 0.5
    # the segments stay black over coloured muscles
    assert (images["coloured"] <= DARK_LEVEL).all(axis=-1).sum() > 100


def test_shaded_style_is_lit(rendered):
    _, _, images = rendered
    image = images["shaded"]
    assert (image >= WHITE_LEVEL).all(axis=-1).mean() > 0.9
    limb = image[(image < WHITE_LEVEL).any(axis=-1)]
    assert len(np.unique(limb // 8, axis=0)) > 20, "no shading: too few distinct colours"


def test_render_rejects_bad_colouring_before_drawing(rendered):
    _, info, _ = rendered
    assert "Unknown color_by 'stress'" in info["errors"]["color_by"]
    assert "'activation'" in info["errors"]["color_by"]
    assert "need shape (23,)" in info["errors"]["length"]
    assert "got shape (3,)" in info["errors"]["length"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_command_line_writes_a_png(backend, tmp_path, model):
    out = tmp_path / "elbow.png"
    proc = _run(["-m", "limbsim.cli", "render", "--backend", backend, "--out", str(out), "--angles",
                 "0", "90", "0", "--color-by", "activation", "--width", "320", "--height", "320",
                 "--json"])
    _skip_if_no_backend(proc, backend)
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    assert info["backend"] == backend and info["solved"]
    image = mediapy.read_image(out)
    assert image.shape == (320, 320, 3)
    col, row = info["pixels"]["elbow_centre"]
    assert image[int(round(row)), int(round(col))].max() <= DARK_LEVEL
    assert (_chroma(image) > COLOUR_CHROMA).sum() > 100


def test_python_m_limbsim_render_names_the_command_instead(tmp_path):
    """The command line is limbsim.cli's (``limbsim render``); the renderer module draws only,
    and run as a script it says so in one line, writing nothing."""
    proc = _run(["-m", "limbsim.render", "--out", str(tmp_path / "x.png")])
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "limbsim render" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.png").exists()


def test_no_backend_says_what_was_tried_and_what_to_install(tmp_path):
    proc = _run(["-m", "limbsim.cli", "render", "--out", str(tmp_path / "x.png")],
                PYOPENGL_PLATFORM="no-such-platform")
    assert proc.returncode == EXIT_ENVIRONMENT, proc.stderr
    for text in ("tried egl", "osmesa", "apt-get install -y libosmesa6", "libegl1", "MUJOCO_GL",
                 "PYOPENGL_PLATFORM"):
        assert text in proc.stderr, f"{text!r} missing from: {proc.stderr}"
    assert not (tmp_path / "x.png").exists()


# -- no OpenGL -----------------------------------------------------------------------------


def test_colour_options_are_checked(model):
    names = model.muscle_names
    with pytest.raises(ValueError, match=r"Unknown color_by 'stress'; choose one of 'activation'"):
        render.muscle_colours(names, np.ones(len(names)), "stress")
    with pytest.raises(ValueError, match=r"need shape \(23,\).*got shape \(22,\)"):
        render.muscle_colours(names, np.ones(22), "activation")
    with pytest.raises(ValueError, match=r"need shape \(23,\).*got shape \(23, 1\)"):
        render.muscle_colours(names, np.ones((23, 1)), "force")
    with pytest.raises(ValueError, match="needs values="):
        render.muscle_colours(names, None, "force")
    with pytest.raises(ValueError, match="color_by is None"):
        render.muscle_colours(names, np.ones(len(names)), None)
    with pytest.raises(ValueError, match="infinite for BIClong"):
        render.muscle_colours(names, np.r_[np.inf, np.ones(len(names) - 1)], "force")
    with pytest.raises(ValueError, match="Unknown colour map"):
        render.muscle_colours(names, np.ones(len(names)), "force", cmap="no-such-map")
    with pytest.raises(ValueError, match="Unknown style"):
        render.Style.parse("sketch")
    with pytest.raises(ValueError, match="Unknown OpenGL backend 'vulkan'"):
        render.select_backend("vulkan")


def test_muscle_colours_scale_and_missing_values(model):
    k = model.n_muscles
    values = np.linspace(0.0, 0.5, k)
    values[3] = np.nan
    colours = render.muscle_colours(model.muscle_names, values, "activation")
    assert colours.value_range == (0.0, 0.5)
    assert colours.n_missing == 1
    np.testing.assert_allclose(colours.rgb[0], render.MUSCLE_GRAY)  # zero: the paper's gray
    np.testing.assert_allclose(colours.rgb[3], render.MUSCLE_GRAY)  # not solved: gray
    assert np.ptp(colours.rgb[-1]) > 0.5  # the largest value: a saturated colour
    gray = render.muscle_colours(model.muscle_names)
    assert gray.color_by is None and np.allclose(gray.rgb, render.MUSCLE_GRAY)


def test_camera_projection_axes(model):
    camera = render.SagittalCamera.for_model(model)
    centre = np.array(camera.centre_m)
    ppm = SIZE_PX / (2 * render.PAPER_HALF_EXTENT_M)  # pixels per metre
    pts = centre + np.array([[0, 0, 0], [0.1, 0, 0], [0, 0, 0.1], [0, 0.3, 0]])
    px = render.camera_projection(pts, camera, width=SIZE_PX, height=SIZE_PX)
    c0 = SIZE_PX / 2 - 0.5  # pixel-index coordinate of the image centre
    np.testing.assert_allclose(px[0], [c0, c0])
    np.testing.assert_allclose(px[1], [c0 + 0.1 * ppm, c0])  # +X (ventral) is to the right
    np.testing.assert_allclose(px[2], [c0, c0 - 0.1 * ppm])  # +Z (cranial) is up
    np.testing.assert_allclose(px[3], px[0])  # orthographic: depth does not move a point


def test_every_posture_of_the_joint_ranges_stays_in_frame(model):
    camera = render.SagittalCamera.for_model(model)
    statics = StaticsSolver(model)
    lo, hi = model.joint_ranges_rad.T
    grid = np.stack(np.meshgrid(*[np.linspace(a, b, 7) for a, b in zip(lo, hi)]), -1)
    for q in grid.reshape(-1, 3):
        statics.set_posture(q)
        p = statics.site_position("hand_end")
        col, row = render.camera_projection(p, camera, width=SIZE_PX, height=SIZE_PX)
        assert 0.15 * SIZE_PX < col < SIZE_PX and 0 < row < SIZE_PX, np.degrees(q)


def test_command_line_rejects_bad_input_before_rendering(tmp_path):
    out = tmp_path / "x.png"
    assert cli_render.main(["--out", str(out), "--angles", "0", "200", "0"]) == EXIT_BAD_INPUT
    assert cli_render.main(["--out", str(out), "--load-at", "nose"]) == EXIT_BAD_INPUT
    assert cli_render.main(["--out", str(out), "--color-by", "stress"]) == EXIT_BAD_INPUT
    assert cli_render.main(["--help"]) == EXIT_OK
    assert not out.exists()
