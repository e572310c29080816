"""Renders are checked for drawn pixels, in tests and at run time (issue 20's image items).

- A normal render draws the limb where the camera projects it, and the run-time check
  (``renderer.drawn``, limbsim.render.check) sees every projected point drawn.
- A frame without the limb -- MuJoCo reading the orthographic camera otherwise than limbsim
  asked (4.0's fovy convention on 4.1+), or a camera looking away -- is an error: exit 3 with one
  line, and no file, for the paper arm and for ``--model``; ``render_paper_figures`` stops there.
- ``--label`` works for the paper arm; abbreviated options (``--angle``) are refused.
- The image's size follows the limb's aspect when not given; the scale bar is as long as it
  says; the muscles' names are placed where nothing is drawn.

OpenGL runs in subprocesses (a process can use only one backend); without a working backend
those tests are skipped with the renderer's own message.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from limbsim import load_model, render
from limbsim.render import sagittal_camera
from limbsim.cli import EXIT_BAD_INPUT, EXIT_ENVIRONMENT, EXIT_OK
from limbsim.cli import render as cli_render
from limbsim.render.annotations import scale_bar_length_m
from limbsim.models.paper_arm.model import segment_to_joint_angles
from limbsim.models.paper_arm.paper import TABLE_2_POSITIONS

SUBPROCESS_TIMEOUT_S = 300
SIZE_PX = 400
POSTURE_RAD = (0.4, 1.3, 0.3)
BACKGROUND_MIN = 250  # every channel at least this: background
DARK_MAX = 60  # a black element's pixel
BAR_LENGTH_TOL_PX = 2  # the bar's drawn length within this of its length times the scale
FIT_TOL_PX = 2.0  # a fitted side holds the limb and its strips to within this

# A two-segment arm seen from its side by the default view (along +X, image right = -Y); the
# tendons' own colour is green.
from side_arm import ARM_XML  # tests/side_arm.py

NORMAL_SCRIPT = """
import json, sys
import numpy as np
import mujoco
from limbsim import load_model, render
from limbsim.model.musculoskeletal import load_musculoskeletal

out, size, xml = sys.argv[1], int(sys.argv[2]), sys.argv[3]
q = json.loads(sys.argv[4])
model = load_model()
try:
    r = render.Renderer(model, width=size, height=size)
except render.RenderError as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(3)
values = np.linspace(0.0, 1.0, model.n_muscles)
info, images = {}, {}
with r:
    for name, kwargs in {"gray": {}, "shaded": {"style": "shaded"},
                         "coloured": {"color_by": "activation", "values": values,
                                      "value_range": (0.0, 1.0)},
                         "bare": {"muscle_labels": None, "scale_bar": False}}.items():
        images[name] = r.render(q, **kwargs)
        sites = r.site_positions(q, ["elbow_centre", "wrist_centre", "hand_end"])
        info[name] = {"drawn": [r.drawn.n_points, r.drawn.n_in_frame, r.drawn.n_drawn],
                      "pixels": r.project(sites).tolist(), "labelled": list(r.labelled),
                      "boxes": [list(p.box) for p in r.labels],
                      "ppm": r.camera.pixels_per_m(size, size)}
    images["bare_for_gray"] = r.render(q, muscle_labels=None)  # the gray image without names
arm = load_musculoskeletal(mujoco.MjSpec.from_string(xml))
with render.Renderer(arm, width=size, height=size) as m:
    images["model"] = m.render({"elbow": 0.6}, [1.0, 0.2])
    d = arm.new_data()
    d.qpos[:] = arm.qpos({"elbow": 0.6})
    mujoco.mj_forward(arm.mj_model, d)
    info["model"] = {"drawn": [m.drawn.n_points, m.drawn.n_in_frame, m.drawn.n_drawn],
                     "pixels": m.project(d.site_xpos[arm.site_id("hand")][None]).tolist(),
                     "labelled": list(m.labelled), "ppm": m.camera.pixels_per_m}
np.savez(out, **images)
print(json.dumps(info))
"""

# Runs a command with the renderer broken on purpose, in one of two ways, and reports its exit
# code: "fovy" gives MuJoCo 4.0's fovy (metres) to MuJoCo 4.1+ (degrees) -- the cause of the
# white images -- with the frustum check off, so that only the pixel check is left to notice;
# "away" points MuJoCo's camera 5 m beside the limb while limbsim projects as asked.
# Runs a command with the renderer broken on purpose, in one of two ways, and reports its exit
# code: "fovy" gives MuJoCo 4.0's fovy (metres) to MuJoCo 4.1+ (degrees) -- the cause of the
# white images -- with the frustum check off, so that only the pixel check is left to notice;
# "away" turns MuJoCo's camera 5 m up, away from the limb, while limbsim projects as asked.
BROKEN_SCRIPT = """
import json, sys
import mujoco
from limbsim import render
from limbsim.render import line_figure, model_geometry
from limbsim.render import orthographic as oc
from limbsim.cli import render as cli_render
from limbsim.models.paper_arm import figures

how, argv = sys.argv[1], json.loads(sys.argv[2])
if how == "fovy":
    wrong = (4, 0) if oc.fovy_in_degrees() else (4, 2)
    for module in (line_figure, model_geometry):
        module.check_orthographic_view = lambda scene, height: None
        module.orthographic_fovy = lambda h, d: oc.orthographic_fovy(h, d, version=wrong)
else:
    update = mujoco.Renderer.update_scene
    def away(self, data, camera=-1, scene_option=None):
        camera.lookat[2] += 5.0
        return update(self, data, camera, scene_option)
    mujoco.Renderer.update_scene = away
if argv == ["figures"]:
    try:
        figures.render_paper_figures(sys.argv[3], video=False, width=200, height=200)
        code = 0
    except render.BlankRenderError as e:
        print(str(e), file=sys.stderr)
        code = 3
else:
    code = cli_render.main(argv, prog="limbsim render")
print(json.dumps({"code": code}))
"""


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script), *args],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
                          env=_env())


def _skip_without_gl(proc: subprocess.CompletedProcess) -> None:
    if proc.returncode == EXIT_ENVIRONMENT or "No OpenGL backend" in proc.stderr:
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        message = json.loads(lines[-1]).get("error") if lines else proc.stderr.strip()
        if message and "did not draw the limb" not in str(message):
            pytest.skip(f"No OpenGL backend renders here: {message}")


@pytest.fixture(scope="module")
def normal(tmp_path_factory):
    out = tmp_path_factory.mktemp("normal") / "images.npz"
    proc = _run(NORMAL_SCRIPT, str(out), str(SIZE_PX), ARM_XML, json.dumps(POSTURE_RAD))
    _skip_without_gl(proc)
    assert proc.returncode == 0, proc.stderr
    with np.load(out) as f:
        images = {k: f[k] for k in f.files}
    return json.loads(proc.stdout.strip().splitlines()[-1]), images


def _near(image: np.ndarray, col_row, radius: int = 1) -> np.ndarray:
    col, row = (int(round(v)) for v in col_row)
    return image[row - radius:row + radius + 1, col - radius:col + radius + 1]


# -- the run-time check and the pixels it looks at -------------------------------------------


def test_a_normal_render_has_limb_pixels_where_the_projection_says(normal):
    info, images = normal
    for name in ("gray", "shaded", "coloured", "bare"):
        n_points, n_in_frame, n_drawn = info[name]["drawn"]
        assert n_points > 20 and n_in_frame == n_points and n_drawn == n_points, (name,
                                                                                   info[name])
        elbow, wrist, hand = info[name]["pixels"]
        for site, pixel in (("elbow", elbow), ("wrist", wrist)):
            assert _near(images[name], pixel).min(axis=-1).max() <= DARK_MAX or name == "shaded", \
                f"{name}: the {site} dot is not black at {pixel}"
            assert (_near(images[name], pixel) < BACKGROUND_MIN).any(axis=-1).all(), (name, site)
        assert (_near(images[name], hand) < BACKGROUND_MIN).any(), f"{name}: nothing at the hand"
    n_points, n_in_frame, n_drawn = info["model"]["drawn"]
    assert n_in_frame == n_points == n_drawn and n_points > 2
    assert (_near(images["model"], info["model"]["pixels"][0], 2) < BACKGROUND_MIN).any()


@pytest.mark.parametrize("how", ["fovy", "away"])
@pytest.mark.parametrize("which", ["paper", "model"])
def test_a_render_without_the_limb_exits_3_with_one_line_and_writes_nothing(how, which,
                                                                            tmp_path):
    out = tmp_path / "r.png"
    argv = ["--out", str(out), "--width", "200", "--height", "200"]
    if which == "model":
        xml = tmp_path / "arm.xml"
        xml.write_text(ARM_XML)
        argv = ["--model", str(xml), "--load", "0", *argv]
    proc = _run(BROKEN_SCRIPT, how, json.dumps(argv))
    _skip_without_gl(proc)
    assert proc.returncode == 0, proc.stderr  # the script itself ran
    code = json.loads(proc.stdout.strip().splitlines()[-1])["code"]
    assert code == EXIT_ENVIRONMENT, (code, proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("limbsim render: ") and "did not draw the limb" in lines[0]
    assert "no image was written" in lines[0] and "wrote" not in proc.stdout
    assert not out.exists() and list(tmp_path.glob("*.png")) == []  # nor a temporary file


def test_the_paper_figures_stop_at_a_frame_without_the_limb(tmp_path):
    proc = _run(BROKEN_SCRIPT, "fovy", json.dumps(["figures"]), str(tmp_path / "figures"))
    _skip_without_gl(proc)
    assert json.loads(proc.stdout.strip().splitlines()[-1])["code"] == EXIT_ENVIRONMENT
    assert "did not draw the limb" in proc.stderr
    assert list((tmp_path / "figures").glob("*.png")) == []


# -- the command line: --label, whole option names -------------------------------------------


def test_label_is_accepted_for_the_paper_arm(tmp_path):
    images = {}
    for name, extra in (("with", ["--label", "Elbow 90°, 30 N"]), ("without", [])):
        out = tmp_path / f"{name}.png"
        proc = subprocess.run([sys.executable, "-m", "limbsim.cli", "render", "--out", str(out),
                               "--width", "400", "--height", "400", "--json", *extra],
                              capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
                              env=_env())
        _skip_without_gl(proc)
        assert proc.returncode == EXIT_OK, proc.stderr
        import mediapy

        images[name] = mediapy.read_image(out)
    strip = (slice(0, round(render.LABEL_STRIP_PX * 0.5)), slice(200, 400))  # top right
    assert (images["with"][strip] <= DARK_MAX).any(), "no label at the top right"
    assert (images["without"][strip] >= BACKGROUND_MIN).all()


def test_abbreviated_options_are_refused(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert cli_render.main(["--out", str(out), "--angle", "0", "90", "0"]) == EXIT_BAD_INPUT
    assert "unrecognized arguments: --angle" in capsys.readouterr().err
    xml = tmp_path / "arm.xml"
    xml.write_text(ARM_XML)
    assert cli_render.main(["--model", str(xml), "--load", "0", "--out", str(out), "--view-azim",
                        "20"]) == EXIT_BAD_INPUT
    assert "--view-azim" in capsys.readouterr().err
    assert not out.exists()


# -- the frame fits the limb; scale bar; names -------------------------------------------------


@pytest.mark.parametrize("number", list(TABLE_2_POSITIONS))
def test_the_image_size_follows_the_limbs_aspect(number):
    model = load_model()
    pos = TABLE_2_POSITIONS[number]
    q = segment_to_joint_angles([pos.arm_rad, pos.forearm_rad, pos.hand_rad])
    width, height = render.fitted_image_size(model, q, label=True)
    long_side, short_side = max(width, height), min(width, height)
    assert long_side == render.IMAGE_LONG_SIDE_PX
    assert short_side >= render.MIN_SHORT_SIDE_SHARE * long_side
    assert width % 2 == 0 and height % 2 == 0
    # the limb, framed in that image, fills it along the long side and, along the short one,
    # either fills it too or the short side is at its least
    camera = render.SagittalCamera.fit(model, q, width, height, label=True)
    extent = sagittal_camera._LimbExtent.of(model, q, render.image_scale(width, height),
                                                   load_site="hand_end", show_load=True)
    ppm = camera.pixels_per_m(width, height)
    left, top, right, bottom = sagittal_camera._free_area(
        render.image_scale(width, height), colour_bar=False, label=True, scale_bar=True)
    spare_w = (width - left - right) - extent.width_m * ppm
    spare_h = (height - top - bottom) - extent.height_px(ppm)
    assert min(spare_w, spare_h) <= FIT_TOL_PX, (number, width, height, spare_w, spare_h)
    assert max(spare_w, spare_h) <= FIT_TOL_PX or short_side == round(
        render.MIN_SHORT_SIDE_SHARE * long_side), (number, width, height, spare_w, spare_h)
    if number == 4:  # the arm held out straight: a wide image, not a strip in a square
        assert width > height


def test_the_scale_bar_is_as_long_as_it_says(normal):
    info, images = normal
    for name in ("gray", "coloured"):
        image, ppm = images[name], info[name]["ppm"]
        strip = image[-round((render.FIT_MARGIN_PX + render.SCALE_BAR_STRIP_PX) * 0.5):]
        dark = strip.max(axis=-1) <= DARK_MAX
        runs = []
        for row in dark:
            edges = np.flatnonzero(np.diff(np.r_[0, row.astype(int), 0]))
            runs += list(edges[1::2] - edges[::2])
        expected = scale_bar_length_m(ppm, SIZE_PX, SIZE_PX) * ppm
        assert max(runs) == pytest.approx(expected, abs=BAR_LENGTH_TOL_PX), (name, max(runs),
                                                                            expected)
    assert not (images["bare"][-round((render.FIT_MARGIN_PX + render.SCALE_BAR_STRIP_PX)
                                      * 0.5):] <= DARK_MAX).all(axis=-1).any()


def test_scale_bar_lengths_are_round_and_fit_the_image():
    assert scale_bar_length_m(1100.0, 800, 800) == 0.1  # the paper arm at 800 px: 10 cm
    assert scale_bar_length_m(2000.0, 800, 800) == 0.05
    assert scale_bar_length_m(1100.0, 400, 800) == 0.1  # the longer side counts ...
    assert scale_bar_length_m(1100.0, 200, 800) == 0.05  # ... within half the width
    with pytest.raises(ValueError, match="pixels per metre"):
        scale_bar_length_m(0.0, 800, 800)


def test_the_muscles_are_named_where_nothing_is_drawn(normal):
    info, images = normal
    assert info["gray"]["labelled"] and set(info["gray"]["labelled"]) <= set(render.MAIN_MUSCLES)
    model = load_model()
    values = np.linspace(0.0, 1.0, model.n_muscles)
    most = [model.muscle_names[k] for k in np.argsort(-values)[:render.MAX_MUSCLE_LABELS]]
    assert info["coloured"]["labelled"] and set(info["coloured"]["labelled"]) <= set(most)
    assert info["bare"]["labelled"] == []
    bare = images["bare_for_gray"]  # the same gray image without names
    for box in info["gray"]["boxes"]:
        left, top, right, bottom = box
        under = bare[top:bottom + 1, left:right + 1]
        assert (under >= BACKGROUND_MIN).all(), f"a name covers the limb at {box}"
        assert (images["gray"][top:bottom + 1, left:right + 1] <= DARK_MAX).any()  # its text
    assert info["model"]["labelled"] == ["flexor", "extensor"]  # by activation, 1.0 then 0.2
