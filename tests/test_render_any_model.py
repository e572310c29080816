"""Tests of ``limbsim render --model``: any MuJoCo model solved and drawn in MuJoCo's geometry.

The command solves the posture with the generic solver (``PostureSolver`` on a
``Model`` read from MuJoCo alone) and writes :class:`limbsim.render.Renderer` 's image (``mujoco`` style). Bad input is tested
in-process (it is refused before any OpenGL context is made); images are rendered in
subprocesses (a process can use only one MuJoCo GL backend), and a machine without a working
backend skips them with the renderer's own message. MyoSuite's models need the myo extra and
are skipped without it.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import mediapy
import numpy as np
import pytest

import limbsim
from limbsim import cli, render
from limbsim.cli import EXIT_BAD_INPUT, EXIT_CANNOT_HOLD, EXIT_ENVIRONMENT, EXIT_OK
from limbsim.cli import render as cli_render

SUBPROCESS_TIMEOUT_S = 300
WIDTH, HEIGHT = 360, 280  # not square: rows are height, columns width
WHITE_LEVEL = 250  # a background pixel: all channels at least this
COLOUR_CHROMA = 60  # max - min channel above this is a colour, not a gray
MIN_COLOUR_PX = 30  # a tendon drawn in colour covers at least this many pixels
ACTIVATION_TOL = 1e-9  # the command's solve and the test's are the same computation
LOAD_TOL_N = 1e-6  # the largest holdable load: the same LP in both
EDGE_ON_RATIO = 0.35  # seen along the arm's plane, the drawing is this much narrower than tall
ELBOW_DEG = 40.0
PNG_MAGIC, JPEG_MAGIC = b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff"
MYO_SKIP = 'MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)'

# A two-segment arm in the Y-Z plane, seen from its side by the default view (along +X, image
# right = -Y): the upper arm hangs from the origin, the forearm points forward (-Y) at elbow 0
# and flexes upwards; a flexor runs in front of the elbow, an extensor behind it. The tendons'
# own colour is green. A weight at the hand needs the flexor.
from side_arm import ARM_XML  # tests/side_arm.py


@pytest.fixture(scope="module")
def arm_xml(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("mjcf") / "side_arm.xml"
    path.write_text(ARM_XML)
    return str(path)


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(extra)
    return env


def _backend_args() -> list[str]:
    """``--backend`` when MUJOCO_GL names an offscreen backend; else the command picks one."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    return ["--backend", chosen] if chosen in render.AUTO_BACKENDS else []


def _render(*args: str, **extra_env: str) -> subprocess.CompletedProcess:
    """``limbsim render ARGS`` in a subprocess, through the one CLI (``limbsim.cli.main``)."""
    return subprocess.run([sys.executable, "-m", "limbsim.cli", "render", *args, *_backend_args()],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
                          env=_clean_env(**extra_env))


def _info(proc: subprocess.CompletedProcess, expected: int = EXIT_OK) -> dict:
    """The JSON line of a ``--json`` run; skips the test when no OpenGL backend works here."""
    if proc.returncode == EXIT_ENVIRONMENT:
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        message = json.loads(lines[-1])["error"] if lines else proc.stderr.strip()
        pytest.skip(f"No OpenGL backend renders here: {message}")
    assert proc.returncode == expected, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    assert "Exception ignored" not in proc.stderr, proc.stderr  # the renderer closed cleanly
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _chroma(image: np.ndarray) -> np.ndarray:
    return image.max(axis=-1).astype(int) - image.min(axis=-1).astype(int)


def _green(image: np.ndarray) -> np.ndarray:
    i = image.astype(int)
    return (i[..., 1] - np.maximum(i[..., 0], i[..., 2])) > COLOUR_CHROMA


def _warm(image: np.ndarray) -> np.ndarray:
    """Orange or red: the activation colour map above gray."""
    i = image.astype(int)
    return (i[..., 0] - i[..., 2]) > COLOUR_CHROMA


def _limb(image: np.ndarray) -> np.ndarray:
    """The image right of the colour bar's strip: the model alone."""
    scale = min(image.shape[:2]) / render.REFERENCE_SIZE_PX
    strip = int(np.ceil(render.COLOUR_BAR_STRIP_PX * scale))
    return image[:, strip:]


def _solve_here(arm_xml: str, load_N: float):
    """The solve the command runs, in this process (no OpenGL)."""
    model = limbsim.load_model(arm_xml)
    loads = [limbsim.downward_load(load_N, "hand")] if load_N else []
    solver = limbsim.PostureSolver(model, objective="F02", bounds="physiological")
    return solver.solve({"elbow": np.radians(ELBOW_DEG)}, loads)


# -- OpenGL, in subprocesses ---------------------------------------------------------------


@pytest.fixture(scope="module")
def coloured(arm_xml, tmp_path_factory):
    out = tmp_path_factory.mktemp("coloured") / "arm.png"
    proc = _render("--model", arm_xml, "--set", f"elbow={ELBOW_DEG}", "--load", "10",
                   "--load-at", "hand", "--color-by", "activation", "--out", str(out),
                   "--width", str(WIDTH), "--height", str(HEIGHT), "--json")
    return _info(proc), mediapy.read_image(out), out


def test_colour_by_activation_solves_and_colours_the_tendons(coloured, arm_xml):
    info, image, out = coloured
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert image.shape == (HEIGHT, WIDTH, 3) and info["shape"] == [HEIGHT, WIDTH, 3]
    assert info["status"] == "OPTIMAL" and info["solved"] and info["message"] == ""
    assert info["backend"] in render.AUTO_BACKENDS
    assert info["value_range"] == list(render.ACTIVATION_RANGE)
    here = _solve_here(arm_xml, 10.0)
    for name, a in here.activations_by_name().items():
        assert abs(info["activations"][name] - a) <= ACTIVATION_TOL, name
    assert info["activations"]["flexor"] > 0.1  # the weight needs the flexor
    assert info["closed_loop"]["success"]  # MuJoCo holds the posture with these activations
    assert info["posture"]["elbow"] == pytest.approx(np.radians(ELBOW_DEG))
    assert _warm(_limb(image)).sum() >= MIN_COLOUR_PX  # the active flexor
    assert _green(image).sum() == 0  # the model's own tendon colour is replaced


def test_pixels_of_the_joint_and_the_load_site_are_on_the_drawing(coloured):
    info, image, _ = coloured
    for name, (col, row) in [*info["joint_pixels"].items(), *info["site_pixels"].items()]:
        assert 0 <= col < WIDTH and 0 <= row < HEIGHT, name
        assert image[int(round(row)), int(round(col))].min() < WHITE_LEVEL, name
    assert set(info["joint_pixels"]) == {"elbow"} and set(info["site_pixels"]) == {"hand"}


def test_without_colour_the_tendons_keep_the_models_colours(arm_xml, tmp_path):
    out = tmp_path / "own.jpg"  # the extension chooses JPEG
    info = _info(_render("--model", arm_xml, "--set", f"elbow={ELBOW_DEG}", "--load", "0",
                         "--out", str(out), "--width", str(WIDTH), "--height", str(HEIGHT),
                         "--json"))
    assert out.read_bytes()[:3] == JPEG_MAGIC
    image = mediapy.read_image(out)
    assert "status" not in info and info["value_range"] is None and info["site_pixels"] == {}
    assert _green(image).sum() >= MIN_COLOUR_PX  # the model's green tendons
    assert _warm(image).sum() == 0  # no activation colours and no colour bar


def test_a_load_that_cannot_be_held_still_writes_the_image_with_gray_tendons(arm_xml, tmp_path):
    out = tmp_path / "heavy.png"
    proc = _render("--model", arm_xml, "--set", f"elbow={ELBOW_DEG}", "--load", "500",
                   "--load-at", "hand", "--color-by", "activation", "--out", str(out),
                   "--width", str(WIDTH), "--height", str(HEIGHT), "--json")
    info = _info(proc, expected=EXIT_CANNOT_HOLD)
    here = _solve_here(arm_xml, 500.0)
    assert not here.success
    assert info["status"] == "INFEASIBLE" and not info["solved"]
    assert info["short_coordinates"] == ["elbow"]
    assert abs(info["max_load_N"] - here.max_load_N) <= LOAD_TOL_N
    assert f"{here.max_load_N:.3f} N" in proc.stderr and "gray" in proc.stderr
    image = mediapy.read_image(out)
    assert _warm(_limb(image)).sum() == 0 and _green(image).sum() == 0  # gray: not solved


def test_the_view_options_turn_the_camera(arm_xml, tmp_path):
    out = tmp_path / "edge_on.png"
    _info(_render("--model", arm_xml, "--set", f"elbow={ELBOW_DEG}", "--load", "0",
                  "--view-azimuth", "90", "--out", str(out), "--width", str(WIDTH),
                  "--height", str(HEIGHT), "--no-scale-bar", "--no-muscle-names", "--json"))
    drawn = mediapy.read_image(out).min(axis=-1) < WHITE_LEVEL
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    # along +Y the arm's plane (X = 0) is seen edge-on: only the capsules' thickness is wide
    assert (cols[-1] - cols[0]) < EDGE_ON_RATIO * (rows[-1] - rows[0])


def test_no_backend_exits_3_and_writes_nothing(arm_xml, tmp_path):
    out = tmp_path / "x.png"
    proc = subprocess.run([sys.executable, "-m", "limbsim.cli", "render", "--model", arm_xml,
                           "--load", "0", "--out", str(out)],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S,
                          env=_clean_env(PYOPENGL_PLATFORM="no-such-platform"))
    assert proc.returncode == EXIT_ENVIRONMENT, proc.stderr
    for text in ("tried egl", "osmesa", "apt-get install", "MUJOCO_GL"):
        assert text in proc.stderr, f"{text!r} missing from: {proc.stderr}"
    assert not out.exists()


def test_myoelbow_renders_its_solved_activations(tmp_path):
    if importlib.util.find_spec("myo_sim") is None:
        pytest.skip(MYO_SKIP)
    out = tmp_path / "myoelbow.png"
    info = _info(_render("--model", "myoelbow", "--set", "r_elbow_flex=90", "--load", "0",
                         "--color-by", "activation", "--out", str(out), "--width", str(WIDTH),
                         "--height", str(HEIGHT), "--json"))
    model = limbsim.load_model("myoelbow")
    here = limbsim.PostureSolver(model, objective="F02").solve({"r_elbow_flex": np.pi / 2})
    assert info["status"] == "OPTIMAL" and info["closed_loop"]["success"]
    for name, a in here.activations_by_name().items():
        assert abs(info["activations"][name] - a) <= ACTIVATION_TOL, name
    assert mediapy.read_image(out).shape == (HEIGHT, WIDTH, 3)


def test_myoarm_on_the_command_line_is_the_scripts_image_byte_for_byte(tmp_path):
    """The README's command gives the bytes scripts/render_myoarm_elbow90.py writes through
    render_posture_image (the same solve, view and label), rendered here with one backend."""
    if importlib.util.find_spec("myo_sim") is None:
        pytest.skip(MYO_SKIP)
    out, scripted = tmp_path / "cli.png", tmp_path / "script.png"
    arm = ["elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
           "deviation_r", "flexion_r"]
    info = _info(_render("--model", "myoarm", "--set", "shoulder_elv_r=0", "--set",
                         "elbow_flexion_r=90", "--set", "pro_sup_r=-90", "--balance", *arm,
                         "--add-site", "mc3_head_r=thirdmc_r:0.00024,-0.02629,0.001778",
                         "--load", "30", "--load-at", "mc3_head_r", "--objective", "F03",
                         "--color-by", "activation", "--view-azimuth", "25",
                         "--view-elevation", "-10", "--label", "MYOARM ELBOW 90 DEG, 30 N",
                         "--out", str(out), "--json"))
    assert info["status"] == "OPTIMAL" and info["closed_loop"]["success"]
    assert info["balanced_joints"] == arm
    assert info["posture"]["elbow_flexion_r"] == pytest.approx(np.pi / 2)
    backend = _backend_args()[1:]
    script = os.path.join(os.path.dirname(__file__), "..", "scripts", "render_myoarm_elbow90.py")
    proc = subprocess.run([sys.executable, script, str(scripted)], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT_S,
                          env=_clean_env(**({"MUJOCO_GL": backend[0]} if backend else {})))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == scripted.read_bytes()
    image = mediapy.read_image(out)
    assert _warm(_limb(image)).sum() >= MIN_COLOUR_PX
    col, row = info["site_pixels"]["mc3_head_r"]
    assert 0 <= col < image.shape[1] and 0 <= row < image.shape[0]  # the hand is in the frame


# -- no OpenGL: bad input is refused before any rendering ----------------------------------


@pytest.mark.parametrize("extra, expected", [
    (["--set", "elbw=30"], "did you mean 'elbow'"),
    (["--set", "elbow=300"], "outside the range of 'elbow'"),
    (["--set", "elbow"], "NAME=VALUE"),
    (["--angles", "0", "90", "0"], "--angles is for the paper's arm"),
    (["--style", "shaded"], "--style is for the paper's arm"),
    (["--figures", "renders"], "--figures is for the paper's arm"),
    (["--value-range", "0", "1"], "--value-range is for the paper's arm"),
    (["--color-by", "force"], "coloured by activation"),
    (["--view-elevation", "90"], "strictly between -90 and 90 degrees"),
    (["--view-azimuth", "inf"], "finite number of degrees"),
    (["--load", "30"], "needs --load-at SITE"),
    (["--load", "30", "--load-at", "hnd"], "did you mean 'hand'"),
    (["--load", "-1"], "non-negative"),
    (["--lock", "elbow"], "No coordinate is left to balance"),
    (["--add-site", "tip=fore"], "NAME=BODY:X,Y,Z"),
    (["--framing", "torso"], "invalid choice"),
])
def test_bad_input_exits_1_with_a_message_and_writes_nothing(arm_xml, tmp_path, capsys, extra,
                                                             expected):
    out = tmp_path / "x.png"
    argv = ["render", "--model", arm_xml, *(["--load", "0"] if "--load" not in extra else []),
            *extra, "--out", str(out)]
    assert cli.main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert expected in err, err
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("name, expected", [
    ("x.gif", "must end in .png, .jpg or .jpeg"),
    ("missing/x.png", "does not exist; create"),
    ("", "name is empty"),
])
def test_output_path_rules_are_the_paper_renders(arm_xml, tmp_path, capsys, name, expected):
    out = str(tmp_path / name) if name else ""
    assert cli.main(["render", "--model", arm_xml, "--load", "0", "--out", out]) == EXIT_BAD_INPUT
    assert expected in capsys.readouterr().err


def test_a_folder_is_not_an_output_file(arm_xml, tmp_path, capsys):
    assert cli.main(["render", "--model", arm_xml, "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "it is a folder" in capsys.readouterr().err


def test_an_mjcf_that_does_not_compile_is_bad_input(tmp_path, capsys):
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body><geom type='nonsense'/></body></worldbody>"
                      "</mujoco>")
    assert cli.main(["render", "--model", str(broken), "--out", str(tmp_path / "x.png")]) \
        == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "broken.xml" in err and "Traceback" not in err


def test_model_help_lists_the_options_and_every_option_has_help(capsys):
    assert cli.main(["render", "--model", "myoelbow", "--help"]) == EXIT_OK
    text = capsys.readouterr().out
    for option in ("--set", "--lock", "--balance", "--add-site", "--load-at", "--objective",
                   "--bounds", "--color-by", "--view-azimuth", "--view-elevation", "--width"):
        assert option in text, option
    for action in cli_render._model_parser("limbsim render")._actions:
        if action.option_strings and action.help != "==SUPPRESS==":
            assert action.help and len(action.help) > 10, action.option_strings


def test_without_model_the_paper_render_runs_as_before(tmp_path, capsys):
    # the paper render's own parser and wording ("--out image"), and its --help
    assert cli.main(["render", "--out", str(tmp_path / "x.gif")]) == EXIT_BAD_INPUT
    assert "the --out image must end in" in capsys.readouterr().err
    assert cli_render.main(["--help"]) == EXIT_OK
    text = capsys.readouterr().out
    assert "--angles" in text and "--model MODEL" in text  # the paper's help points to --model
    assert cli.main(["render", "--set", "elbow=30", "--out", str(tmp_path / "x.png")]) \
        == EXIT_BAD_INPUT  # --set alone is not the paper render's option
    assert "unrecognized arguments: --set" in capsys.readouterr().err


@pytest.mark.parametrize("argv, expected", [
    (["--model", "m.xml"], True),
    (["--out", "x.png", "--model=m.xml"], True),
    (["--out", "x.png"], False),
    (["--out", "x.png", "--", "--model"], False),
])
def test_model_option_chooses_the_renderer(argv, expected):
    assert cli_render._asks_for_model(argv) is expected
