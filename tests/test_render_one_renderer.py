"""One renderer for every model (issue 21, item 5): ``limbsim.render.Renderer`` draws the paper's
arm and any MuJoCo model; the style (paper, shaded, mujoco) is an option, chosen by default from
what the model has, and the model is read in one place (``limbsim.render.posed_model``), never by
its type.

Drawing runs in a subprocess (a process can use only one OpenGL backend); without a working
backend that test is skipped with the renderer's own message.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from limbsim import load_model, render
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.render.posed_model import read_model

from side_arm import ARM_XML  # tests/side_arm.py: a two-segment arm with muscles, no paper sites

ROOT = Path(__file__).resolve().parents[1]
SUBPROCESS_TIMEOUT_S = 300
SIZE_PX = 300
WHITE_LEVEL = 250  # a background pixel: every channel at least this


@pytest.fixture(scope="module")
def side_arm():
    return load_musculoskeletal(mujoco.MjSpec.from_string(ARM_XML))


def test_the_model_is_read_by_what_it_has(side_arm) -> None:
    paper = read_model(load_model())
    assert paper.joint_angles and paper.muscle_names == load_model().muscle_names
    m = paper.mj_model
    balanced = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in paper.balanced_joints}
    assert balanced == set(load_model().default_balanced)
    assert set(paper.balanced_joints) <= set(paper.driven_joints)
    other = read_model(side_arm)
    assert not other.joint_angles and other.muscle_names == side_arm.muscle_names
    qpos, angles = other.pose({"elbow": 0.6})
    assert angles is None and qpos[side_arm.coordinate("elbow").qpos_index] == pytest.approx(0.6)
    with pytest.raises(ValueError, match="loaded model.*got str"):
        read_model("myoelbow")


def test_a_style_the_model_cannot_be_drawn_in_is_refused_before_any_drawing(side_arm) -> None:
    for style in ("paper", "shaded"):
        with pytest.raises(ValueError, match=r"cannot be drawn so: .*named coordinates.*"
                                             r"style='mujoco'"):
            render.Renderer(side_arm, style=style)
    with pytest.raises(ValueError, match="Unknown style 'flat'; choose one of paper, shaded, "
                                         "mujoco"):
        render.Renderer(load_model(), style="flat")
    with pytest.raises(ValueError, match="camera must be a SagittalCamera"):
        render.Renderer(load_model(), camera=render.MujocoView())


def test_no_renderer_module_asks_the_model_for_its_type() -> None:
    """The styles ask the model what it has (posed_model.read_model), not what class it is."""
    names = {"LimbModel", "MusculoskeletalModel", "JointAngleModel"}
    for path in sorted((ROOT / "limbsim" / "render").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance":
                args = ast.dump(node.args[1]) if len(node.args) > 1 else ""
                assert not any(n in args for n in names), f"{path.name}: {ast.unparse(node)}"


DRAW_SCRIPT = """
import json, sys
import mujoco
import numpy as np
from limbsim import load_model, render
from limbsim.model.musculoskeletal import load_musculoskeletal
from limbsim.statics.general import SiteLoad

out, size, xml = sys.argv[1], int(sys.argv[2]), sys.argv[3]
paper = load_model()
side = load_musculoskeletal(mujoco.MjSpec.from_string(xml))
q = [0.4, 1.3, 0.3]
try:
    r = render.Renderer(paper, width=size, height=size)
except render.RenderError as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(3)
info = {}
images = {}
with r:
    info["default_style"] = r.style.value
    images["paper"] = r.render(q)
    images["mujoco"] = r.render(q, style="mujoco", activations=np.ones(paper.n_muscles))
    info["mujoco_drawn"] = bool(r.drawn.success) if hasattr(r.drawn, "success") else True
    images["paper_again"] = r.render(q)
    try:
        r.render(q, style="mujoco", load_site="hand_end")
    except ValueError as e:
        info["mixed"] = str(e)
with render.Renderer(side, width=size, height=size) as s:
    info["side_style"] = s.style.value
    images["side"] = s.render({"elbow": 0.6}, loads=[SiteLoad("hand", (0.0, 0.0, -30.0))])
with render.Renderer(paper, width=size, height=size) as fresh:
    images["paper_fresh"] = fresh.render(q)
np.savez(out, **images)
print(json.dumps(info))
"""


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("one_renderer") / "images.npz"
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'tests'}")
    proc = subprocess.run([sys.executable, "-c", DRAW_SCRIPT, str(out), str(SIZE_PX), ARM_XML],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S, env=env)
    lines = proc.stdout.strip().splitlines()
    info = json.loads(lines[-1]) if lines else {}
    if proc.returncode == 3 and "error" in info:
        pytest.skip(f"no OpenGL backend here: {info['error']}")
    assert proc.returncode == 0, proc.stderr
    return info, dict(np.load(out))


def test_one_renderer_draws_the_paper_arm_in_every_style_and_any_model(drawn) -> None:
    info, images = drawn
    assert info["default_style"] == "paper" and info["side_style"] == "mujoco"
    for name in ("paper", "mujoco", "side"):
        image = images[name]
        assert image.shape == (SIZE_PX, SIZE_PX, 3) and image.dtype == np.uint8
        drawn_px = (image < WHITE_LEVEL).any(axis=-1).sum()
        assert drawn_px > 0.01 * SIZE_PX * SIZE_PX, f"{name}: almost nothing drawn"
    # the mujoco style on the paper arm is another picture (its geoms, red tendons), and drawing
    # in it leaves the paper style's next image as a fresh renderer draws it
    assert not np.array_equal(images["mujoco"], images["paper"])
    red = (images["mujoco"][..., 0].astype(int) - images["mujoco"][..., 1]) > 100
    assert red.sum() > 0, "no tendon coloured by a full activation"
    np.testing.assert_array_equal(images["paper_again"], images["paper"])
    np.testing.assert_array_equal(images["paper_fresh"], images["paper"])
    assert "load_site" in info["mixed"] and "loads=" in info["mixed"]
