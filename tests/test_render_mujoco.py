"""Tests of limbsim.render's mujoco style: MuJoCo's own geometry of any musculoskeletal model.

OpenGL runs in subprocesses (a process can use only one MuJoCo GL backend, and test_render.py
tries both), each rendering everything its tests look at and saving the images; a machine
without a working backend skips them with the renderer's own message (what was tried and what
to install). MyoSuite's models need the myo extra and are skipped without it.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from limbsim import render
from limbsim.render import model_geometry
from limbsim.cli import EXIT_ENVIRONMENT

SUBPROCESS_TIMEOUT_S = 300
WIDTH, HEIGHT = 400, 300  # not square: rows are height, columns width
WHITE_LEVEL = 250  # a background pixel: all channels at least this
RED_MIN_R, RED_MAX_GB = 150, 90  # a red-ish pixel: R at least this, G and B at most this
# (the top of the gray -> orange -> red map, (0.80, 0.05, 0.05), as MuJoCo lights it)
MIN_RED_PIXELS = 30  # a fully active tendon covers at least this many pixels
COLOUR_CHROMA = 60  # max - min channel above this is a colour, not a gray
FILL_TOL_PX = 8  # the fit uses geoms' bounding boxes: a rotated capsule's box reaches up to
# (sqrt(2) - 1) x radius (~6 px here) beyond its round end
ARROW_LENGTH_TOL = 0.25  # the drawn arrow within 25% of LOAD_LENGTH_PX (its head tapers)

# A two-segment arm seen from the side: the default view looks along +X (image right = -Y,
# up = +Z). The upper arm hangs from the shoulder at the origin; the forearm points forward
# (-Y) at elbow 0 and flexes upwards. The flexor runs in front of the upper arm, the extensor
# behind it, 1 cm clear of its capsule, so that both show. The tendons' own colour is green; a
# blue box on the world body (scenery) sits in view behind the arm and must not be drawn.
ARM_XML = """
<mujoco model="side_arm">
  <compiler angle="radian"/>
  <worldbody>
    <light pos="-1 -1 1" dir="1 1 -1"/>
    <geom name="scenery" type="box" pos="0.4 -0.1 -0.25" size="0.08 0.08 0.08" rgba="0 0 1 1"/>
    <body name="upper">
      <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.02" rgba="0.8 0.8 0.8 1"/>
      <site name="upper_front" pos="0 -0.04 -0.08"/>
      <site name="upper_back" pos="0 0.04 -0.08"/>
      <body name="fore" pos="0 0 -0.3">
        <joint name="elbow" type="hinge" axis="-1 0 0" range="0 2.2"/>
        <geom type="capsule" fromto="0 0 0 0 -0.25 0" size="0.018" rgba="0.8 0.8 0.8 1"/>
        <site name="fore_front" pos="0 -0.07 0.025"/>
        <site name="fore_back" pos="0 0.03 0.0"/>
        <site name="hand" pos="0 -0.25 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flexor_t" width="0.004" rgba="0 0.8 0 1">
      <site site="upper_front"/><site site="fore_front"/>
    </spatial>
    <spatial name="extensor_t" width="0.004" rgba="0 0.8 0 1">
      <site site="upper_back"/><site site="fore_back"/>
    </spatial>
  </tendon>
  <actuator>
    <muscle name="flexor" tendon="flexor_t" force="300"/>
    <muscle name="extensor" tendon="extensor_t" force="300"/>
  </actuator>
</mujoco>
"""
POSTURE = {"elbow": 0.6}  # rad

INLINE_SCRIPT = """
import json, os, sys
import numpy as np
import mujoco
from limbsim import render
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.statics.general import SiteLoad
from limbsim import render as rm

backend, out, xml, posture = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4])
backend = None if backend == "auto" else backend
W, H = int(sys.argv[5]), int(sys.argv[6])
model = load_musculoskeletal(mujoco.MjSpec.from_string(xml))
try:
    r = rm.Renderer(model, width=W, height=H, backend=backend)
except render.RenderError as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(3)
load = SiteLoad("hand", (0.0, 0.0, -30.0))
d = model.new_data()
d.qpos[:] = model.qpos(posture)
mujoco.mj_forward(model.mj_model, d)
site = lambda n: d.site_xpos[model.site_id(n)]
images, pixels, errors = {}, {}, {}
with r:
    images["flexor_on"] = r.render(posture, [1.0, 0.0])
    pixels["flexor_mid"] = r.project(0.5 * (site("upper_front") + site("fore_front"))).tolist()
    pixels["extensor_mid"] = r.project(0.5 * (site("upper_back") + site("fore_back"))).tolist()
    pixels["hand"] = r.project(site("hand")).tolist()
    pixels["elbow"] = r.project(np.array([0.0, 0.0, -0.3])).tolist()
    pixels["scenery"] = r.project(np.array([0.4, -0.1, -0.25])).tolist()
    images["off"] = r.render(posture, [0.0, 0.0])
    images["own"] = r.render(posture)
    pixels["own_flexor_mid"] = r.project(0.5 * (site("upper_front") + site("fore_front"))).tolist()
    images["missing"] = r.render(posture, [np.nan, 0.0])
    images["load"] = r.render(posture, loads=[load])
    pixels["load_hand"] = r.project(site("hand")).tolist()
    pixels["load_ppm"] = r.camera.pixels_per_m
    images["qpos"] = r.render(model.qpos(posture), [1.0, 0.0])
    images["twice"] = r.render(posture, [1.0, 0.0])
    for name, call in {
        "shape": lambda: r.render(posture, [1.0, 0.0, 0.5]),
        "infinite": lambda: r.render(posture, [np.inf, 0.0]),
        "coordinate": lambda: r.render({"elbw": 0.5}),
        "range": lambda: r.render({"elbow": 3.0}),
        "qpos_length": lambda: r.render(np.zeros(3)),
        "site": lambda: r.render(posture, loads=[SiteLoad("hnd", (0, 0, -1))]),
        "load_type": lambda: r.render(posture, loads=[(0, 0, -1)]),
    }.items():
        try:
            call()
            errors[name] = None
        except ValueError as e:
            errors[name] = str(e)
with rm.Renderer(model, width=W, height=H, backend=backend) as fresh:
    images["fresh"] = fresh.render(posture, [1.0, 0.0])
with rm.Renderer(model, width=W, height=H, backend=backend,
                                framing="model") as whole:
    images["model_framing"] = whole.render(posture, [1.0, 0.0])
try:
    r.render(posture)
    errors["closed"] = None
except RuntimeError as e:
    errors["closed"] = str(e)
for name, call in {
    "framing": lambda: rm.Renderer(model, framing="torso"),
    "small": lambda: rm.render_image(model, posture, [1.0, 0.0], width=16, height=16,
                                                 loads=[load], backend=backend),
    "size": lambda: rm.Renderer(model, width=8, height=8),
    "model_type": lambda: rm.Renderer("myoelbow"),
    "extension": lambda: rm.render_posture_image(model, posture, None, out + ".gif"),
}.items():
    try:
        call()
        errors[name] = None
    except ValueError as e:
        errors[name] = str(e)
first = rm.render_posture_image(model, posture, [1.0, 0.0], out + ".a.png", width=W, height=H,
                                loads=[load], label="ELBOW 0.6 RAD", backend=backend)
second = rm.render_posture_image(model, posture, [1.0, 0.0], out + ".b.png", width=W, height=H,
                                 loads=[load], label="ELBOW 0.6 RAD", backend=backend)
files_equal = open(first, "rb").read() == open(second, "rb").read()
np.savez(out, **images)
print(json.dumps({"backend": r.backend, "pixels": pixels, "errors": errors,
                  "files_equal": files_equal, "gif_written": os.path.exists(out + ".gif")}))
"""

MYO_SCRIPT = """
import json, sys
import numpy as np
import myo_sim
from limbsim import render
from limbsim.model.musculoskeletal import load_musculoskeletal, SiteSpec
from limbsim.statics.general import SiteLoad, musculoskeletal_statics
from limbsim.muscles.mujoco_muscle import activation_from_force
from limbsim.sharing import ForceSharingProblem, Objective
from limbsim import render as rm

backend, out, W, H = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
backend = None if backend == "auto" else backend
images, info = {}, {}
elbow = load_musculoskeletal("myoelbow")
k = len(elbow.muscles)
biceps = np.zeros(k)
biceps[elbow.muscle_names.index("BIClong")] = 1.0
try:
    r = rm.Renderer(elbow, width=W, height=H, backend=backend)
except render.RenderError as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(3)
with r:
    images["elbow_biceps"] = r.render({"r_elbow_flex": np.pi / 2}, biceps)
    images["elbow_off"] = r.render({"r_elbow_flex": np.pi / 2}, np.zeros(k))
    images["elbow_twice"] = r.render({"r_elbow_flex": np.pi / 2}, biceps)

# myoArm as tests/test_musculoskeletal_myo.py sets it up: 30 N down at the 3rd metacarpal head,
# the seven arm coordinates balanced, activations from static optimisation.
spec = myo_sim.load_spec("myoarm")
head = tuple(float(v) for v in spec.body("3proxph_r").pos)
full = load_musculoskeletal(spec, sites=[SiteSpec("mc3_head_r", "thirdmc_r", head)])
arm_coordinates = ("elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r",
                   "pro_sup_r", "deviation_r", "flexion_r")
arm = load_musculoskeletal(full.mj_model,
                           locked=[c for c in full.coordinate_names if c not in arm_coordinates])
posture = {"shoulder_elv_r": 0.0, "elbow_flexion_r": np.pi / 2, "pro_sup_r": 1.2}
load = SiteLoad("mc3_head_r", (0.0, 0.0, -30.0))
statics = musculoskeletal_statics(arm, posture, loads=[load])
problem = ForceSharingProblem(
    muscle_names=arm.muscle_names, joint_names=arm.balanced,
    fmax_N=[mu.fmax_N for mu in arm.muscles],
    pcsa_m2=np.ones(len(arm.muscles)), objective=Objective.SUM_SQUARED_NORMALIZED_FORCE,
    bounds="physiological")
result = problem.solve(statics.moment_arms_m, statics.required_torque_Nm,
                       active_force_N=statics.curves.active_force_N,
                       passive_force_N=statics.curves.passive_force_N)
activations = activation_from_force(statics.curves, result.forces_N)
info["arm_solved"] = bool(result.success)
info["arm_max_activation"] = float(np.max(activations))
with rm.Renderer(arm, width=W, height=H, backend=backend) as r:
    images["arm"] = r.render(posture, activations, loads=[load])
    images["arm_off"] = r.render(posture, np.zeros(len(arm.muscles)), loads=[load])
    images["arm_twice"] = r.render(posture, activations, loads=[load])
np.savez(out, **images)
print(json.dumps({"backend": r.backend, **info}))
"""


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}


def _backend() -> str:
    """The backend to render with: MUJOCO_GL when it names an offscreen one, else "auto" (the
    first of EGL and OSMesa that works, as limbsim.render.select_backend picks)."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    return chosen if chosen in render.AUTO_BACKENDS else "auto"


def _run(script: str, *args: str) -> tuple[dict, dict]:
    backend = args[0]
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(script), *args],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
                          env=_clean_env())
    if proc.returncode == EXIT_ENVIRONMENT:
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        message = json.loads(lines[-1])["error"] if lines else proc.stderr.strip()
        pytest.skip(f"No OpenGL backend ({backend}) renders here: {message}")
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    assert "Exception ignored" not in proc.stderr, proc.stderr  # every renderer closed cleanly
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    with np.load(args[1] if args[1].endswith(".npz") else args[1] + ".npz") as f:
        images = {k: f[k] for k in f.files}
    return info, images


@pytest.fixture(scope="module")
def inline(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("inline") / "images")
    return _run(INLINE_SCRIPT, _backend(), out, ARM_XML, json.dumps(POSTURE), str(WIDTH),
                str(HEIGHT))


def _red(image: np.ndarray) -> np.ndarray:
    """Mask of red-ish pixels (the top of the activation colour map)."""
    i = image.astype(int)
    return (i[..., 0] >= RED_MIN_R) & (i[..., 1] <= RED_MAX_GB) & (i[..., 2] <= RED_MAX_GB)


def _right_of_bar(image: np.ndarray) -> np.ndarray:
    """The image right of the colour bar's strip (the bar's own top is red)."""
    scale = min(image.shape[:2]) / render.REFERENCE_SIZE_PX
    return image[:, int(np.ceil(render.COLOUR_BAR_STRIP_PX * scale)):]


def _pixel(image: np.ndarray, col_row: list[float]) -> np.ndarray:
    col, row = col_row
    return image[int(round(row)), int(round(col))].astype(int)


def _chroma(image: np.ndarray) -> np.ndarray:
    return image.max(axis=-1).astype(int) - image.min(axis=-1).astype(int)


# -- the inline model ----------------------------------------------------------------------


def test_images_have_the_requested_size(inline):
    info, images = inline
    assert info["backend"] in render.AUTO_BACKENDS  # the backend used is reported
    for name, image in images.items():
        assert image.shape == (HEIGHT, WIDTH, 3), name
        assert image.dtype == np.uint8, name


def test_same_call_gives_the_same_bytes(inline):
    info, images = inline
    assert images["twice"].tobytes() == images["flexor_on"].tobytes()
    assert images["fresh"].tobytes() == images["flexor_on"].tobytes()  # a new renderer
    assert images["qpos"].tobytes() == images["flexor_on"].tobytes()  # qpos = named posture
    assert info["files_equal"], "two PNGs of the same render differ"


def test_a_fully_active_tendon_is_red_and_absent_at_activation_zero(inline):
    info, images = inline
    on, off = _right_of_bar(images["flexor_on"]), _right_of_bar(images["off"])
    assert _red(on).sum() >= MIN_RED_PIXELS, "the active flexor shows no red"
    assert _red(off).sum() == 0, "red pixels at activation 0"
    flexor = _pixel(images["flexor_on"], info["pixels"]["flexor_mid"])
    assert flexor[0] >= RED_MIN_R and flexor[1:].max() <= RED_MAX_GB, flexor  # where projected
    extensor = _pixel(images["flexor_on"], info["pixels"]["extensor_mid"])
    assert _chroma(extensor[None])[0] <= COLOUR_CHROMA and extensor.max() < WHITE_LEVEL, \
        f"the inactive extensor is not the map's gray: {extensor}"
    missing = _right_of_bar(images["missing"])
    assert _red(missing).sum() == 0, "a NaN activation (not solved) must be drawn gray"


def test_without_activations_the_tendons_keep_the_models_colours_and_no_bar(inline):
    info, images = inline
    own = _pixel(images["own"], info["pixels"]["own_flexor_mid"])
    assert own[1] > 120 and own[0] < 60 and own[2] < 60, f"not the model's green: {own}"
    scale = min(HEIGHT, WIDTH) / render.REFERENCE_SIZE_PX
    bar = (slice(round(75 * scale), round(325 * scale)),  # inside the bar's black edge
           slice(round(14 * scale), round(28 * scale)))
    assert (_chroma(images["flexor_on"][bar]) > COLOUR_CHROMA).mean() > 0.5, "no colour bar"
    assert (images["own"][bar] >= WHITE_LEVEL).all(), "a colour bar without activations"


def test_camera_frames_the_limb_and_leaves_out_the_world_scenery(inline):
    info, images = inline
    image = images["off"]
    for name in ("hand", "elbow"):
        col, row = info["pixels"][name]
        assert 0 <= col < WIDTH and 0 <= row < HEIGHT, f"{name} projects off the image"
        assert _pixel(image, info["pixels"][name]).min() < WHITE_LEVEL, f"nothing drawn at {name}"
    scale = min(WIDTH, HEIGHT) / render.REFERENCE_SIZE_PX
    border = int(render.FIT_MARGIN_PX * scale) // 2
    frame = np.ones(image.shape[:2], dtype=bool)
    frame[border:-border, border:-border] = False
    for name in ("own", "off", "model_framing"):  # with activations, the bar's strip is its own
        strip = 0 if name == "own" else int(np.ceil(render.COLOUR_BAR_STRIP_PX * scale))
        assert (images[name][:, strip:][frame[:, strip:]] >= WHITE_LEVEL).all(), \
            f"{name}: the fitted limb runs into the free border"
        blue = (images[name][..., 2] > 150) & (images[name][..., 0] < 80) \
            & (images[name][..., 1] < 80)
        assert not blue.any(), f"{name}: the world body's blue box (scenery) was drawn"
    # the limb fills the free area one way: it reaches the border's inner edge on two sides
    drawn = np.argwhere((images["own"] < WHITE_LEVEL).any(axis=-1))
    gaps = [drawn[:, 0].min(), HEIGHT - 1 - drawn[:, 0].max(), drawn[:, 1].min(),
            WIDTH - 1 - drawn[:, 1].max()]
    inner = render.FIT_MARGIN_PX * scale
    assert sorted(gaps)[1] <= inner + FILL_TOL_PX, f"the limb does not fill the frame: {gaps} px"


def test_load_arrow_hangs_from_its_site(inline):
    info, images = inline
    col, row = info["pixels"]["load_hand"]
    scale = min(WIDTH, HEIGHT) / render.REFERENCE_SIZE_PX
    length = model_geometry.LOAD_LENGTH_PX * scale
    column = images["load"][:, int(round(col))]
    dark = np.flatnonzero(column[int(round(row)):].max(axis=-1) < 90)
    assert dark.size, "no arrow below the load site"
    assert abs(dark.max() - length) <= ARROW_LENGTH_TOL * length, (dark.max(), length)
    # one dark run from where it leaves the forearm's round end to its tip
    assert np.all(np.diff(dark) == 1), f"the arrow is not one dark line below its site: {dark}"
    assert dark.size > length / 2
    assert _red(_right_of_bar(images["load"])).sum() == 0  # no activations: the model's green


def test_bad_input_gets_a_clear_error(inline):
    info, _ = inline
    e = info["errors"]
    assert "activations need shape (2,)" in e["shape"] and "got shape (3,)" in e["shape"]
    assert "flexor, extensor" in e["shape"]
    assert "infinite for flexor" in e["infinite"]
    assert "Unknown coordinate 'elbw'" in e["coordinate"] and "elbow" in e["coordinate"]
    assert "outside the range of 'elbow'" in e["range"]
    assert "needs shape (1,)" in e["qpos_length"] and "got shape (3,)" in e["qpos_length"]
    assert "Unknown site 'hnd'" in e["site"] and "hand" in e["site"]
    assert "PointLoad(site, force_N)" in e["load_type"]
    assert "closed" in e["closed"]
    assert "Unknown framing 'torso'" in e["framing"] and "'balanced'" in e["framing"]
    assert "too small" in e["small"] and "16 x 16" in e["small"]
    assert "at least 16 pixels" in e["size"]
    assert "loaded model" in e["model_type"] and "str" in e["model_type"]
    assert ".gif" in e["extension"] and ".png" in e["extension"]
    assert not info["gif_written"]


def test_view_checks_its_angles():
    MujocoView = render.MujocoView
    forward, right, up = MujocoView().axes()
    np.testing.assert_allclose(forward, [1, 0, 0], atol=1e-15)  # azimuth 0 looks along +X
    np.testing.assert_allclose(right, [0, -1, 0], atol=1e-15)  # -Y to the right
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-15)
    forward, _, _ = MujocoView(azimuth_rad=np.pi / 2, elevation_rad=-0.3).axes()
    assert forward[1] > 0.9 and forward[2] < 0  # along +Y, looking down
    with pytest.raises(ValueError, match="strictly between -pi/2 and pi/2"):
        MujocoView(elevation_rad=np.pi / 2)
    with pytest.raises(ValueError, match="finite number of radians"):
        MujocoView(azimuth_rad=float("nan"))


# -- MyoSuite's models -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def myo(tmp_path_factory):
    if importlib.util.find_spec("myo_sim") is None:
        pytest.skip('MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')
    out = str(tmp_path_factory.mktemp("myo") / "images.npz")
    return _run(MYO_SCRIPT, _backend(), out, "400", "400")


def test_myo_images_are_deterministic_and_sized(myo):
    _, images = myo
    for name, image in images.items():
        assert image.shape == (400, 400, 3) and image.dtype == np.uint8, name
    assert images["elbow_twice"].tobytes() == images["elbow_biceps"].tobytes()
    assert images["arm_twice"].tobytes() == images["arm"].tobytes()


def test_myoelbow_active_biceps_is_red(myo):
    _, images = myo
    assert _red(_right_of_bar(images["elbow_biceps"])).sum() >= MIN_RED_PIXELS
    assert _red(_right_of_bar(images["elbow_off"])).sum() == 0


def test_myoarm_static_optimisation_colours_its_tendons(myo):
    info, images = myo
    assert info["arm_solved"]
    assert info["arm_max_activation"] > 0.5  # the solution has a strongly active muscle
    arm, off = _right_of_bar(images["arm"]), _right_of_bar(images["arm_off"])
    assert (_chroma(arm) > COLOUR_CHROMA).sum() > (_chroma(off) > COLOUR_CHROMA).sum() + 100
    assert _red(off).sum() == 0
