"""Tests of limbsim.render.orthographic: how tall an orthographic free camera's view is.

MuJoCo 4.0 reads ``vis.global.fovy`` of an orthographic free camera as the view's height in
metres, 4.1 and later as an angle in degrees (height 2 d tan(fovy / 2) at distance d). The two
conventions are checked as formulas, the frustum check against the scene MuJoCo builds (no
OpenGL: ``mjv_updateScene``), and the installed MuJoCo by drawing a box of known size and
measuring it in pixels (in a subprocess: a process can use only one OpenGL backend).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import mujoco
import pytest

from limbsim.render import orthographic as oc
from limbsim.cli import EXIT_ENVIRONMENT

SUBPROCESS_TIMEOUT_S = 180
PIXEL_TOL = 1.0  # the box's edges fall on pixel boundaries to within one pixel (anti-aliasing)

BOX_XML = """
<mujoco>
  <asset><material name="glow" rgba="1 0 0 1" emission="1" specular="0" shininess="0"/></asset>
  <worldbody>
    <geom type="box" size="{half} {half} {half}" material="glow"/>
  </worldbody>
</mujoco>
"""  # an unlit red box on MuJoCo's black background (no skybox texture)


def _scene(view_height_m: float, distance_m: float, *, orthographic: bool = True,
           fovy: float | None = None) -> mujoco.MjvScene:
    """The scene MuJoCo builds for a free camera asked for a view ``view_height_m`` tall."""
    m = mujoco.MjModel.from_xml_string(BOX_XML.format(half=0.1))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    m.vis.global_.fovy = oc.orthographic_fovy(view_height_m, distance_m) if fovy is None else fovy
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = distance_m
    cam.orthographic = int(orthographic)
    scene = mujoco.MjvScene(m, 16)
    mujoco.mjv_updateScene(m, d, mujoco.MjvOption(), mujoco.MjvPerturb(), cam,
                           mujoco.mjtCatBit.mjCAT_ALL, scene)
    return scene


def test_mujoco_4_0_reads_the_view_height_in_metres():
    for height, distance in ((0.5, 2.0), (1.6, 0.3), (3.0, 10.0)):
        assert oc.orthographic_fovy(height, distance, version=(4, 0)) == height
    assert not oc.fovy_in_degrees((4, 0))
    assert not oc.fovy_in_degrees((3, 9))


@pytest.mark.parametrize("version", [(4, 1), (4, 2), (5, 0)])
def test_mujoco_4_1_and_later_read_an_angle_in_degrees(version):
    assert oc.fovy_in_degrees(version)
    for height, distance in ((0.5, 2.0), (1.6, 0.3), (3.0, 10.0)):
        fovy = oc.orthographic_fovy(height, distance, version=version)
        assert 0.0 < fovy < 180.0
        # the height a perspective camera of that angle sees at the camera's distance
        assert 2.0 * distance * math.tan(math.radians(fovy) / 2.0) == pytest.approx(height,
                                                                                  rel=1e-12)
    # the same view from twice as far needs a smaller angle
    assert oc.orthographic_fovy(1.0, 4.0, version=version) < oc.orthographic_fovy(1.0, 2.0,
                                                                                  version=version)


@pytest.mark.parametrize("height, distance", [(0.0, 1.0), (-1.0, 1.0), (math.nan, 1.0),
                                              (1.0, 0.0), (1.0, math.inf)])
def test_a_view_needs_a_positive_height_and_distance(height, distance):
    with pytest.raises(ValueError, match="finite"):
        oc.orthographic_fovy(height, distance)


def test_the_installed_mujoco_builds_the_view_asked_for():
    for height, distance in ((0.5, 2.0), (1.6, 0.7)):
        scene = _scene(height, distance)
        top, bottom = scene.camera[0].frustum_top, scene.camera[0].frustum_bottom
        assert top - bottom == pytest.approx(height, rel=oc.VIEW_HEIGHT_RTOL)
        oc.check_orthographic_view(scene, height)  # no error


def test_a_view_of_another_height_is_refused():
    # the fovy of the other convention: what made MuJoCo 4.1+ draw white images
    other = (4, 0) if oc.fovy_in_degrees() else (4, 2)
    scene = _scene(0.8, 2.0, fovy=oc.orthographic_fovy(0.8, 2.0, version=other))
    with pytest.raises(RuntimeError, match=r"built a view .* m tall .* asked for an "
                                           r"orthographic view 0\.8 m tall"):
        oc.check_orthographic_view(scene, 0.8)
    with pytest.raises(RuntimeError, match="perspective"):
        oc.check_orthographic_view(_scene(0.8, 2.0, orthographic=False), 0.8)


BOX_SCRIPT = """
import json, sys
from limbsim import render
from limbsim.render.orthographic import orthographic_fovy
try:
    backend = render.select_backend()
except render.RenderError as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(3)
import mujoco
import numpy as np

xml, size = sys.argv[1], int(sys.argv[2])
cases = json.loads(sys.argv[3])
m = mujoco.MjModel.from_xml_string(xml)
m.vis.global_.offwidth = m.vis.global_.offheight = size
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
out = []
try:
    r = mujoco.Renderer(m, size, size)
except Exception as e:
    print(json.dumps({"error": f"{type(e).__name__}: {e}"}))
    sys.exit(3)
with r:
    for view_height, distance in cases:
        m.vis.global_.fovy = orthographic_fovy(view_height, distance)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = 0.0
        cam.distance, cam.azimuth, cam.elevation, cam.orthographic = distance, 90.0, 0.0, 1
        r.update_scene(d, cam)  # no frustum check: the pixels alone say how tall the view is
        image = r.render().astype(int)
        red = (image[..., 0] > 100) & (image[..., 1] < 60) & (image[..., 2] < 60)
        # coverage-weighted extent: a row half covered counts half
        ink = image[..., 0] - image[..., 1]
        weight = np.clip(ink / max(1, ink.max()), 0.0, 1.0)
        out.append({"rows": float(weight[:, size // 2].sum()),
                    "cols": float(weight[size // 2].sum()), "red_rows": int(red.any(axis=1).sum())})
print(json.dumps({"backend": backend, "mujoco": mujoco.__version__, "boxes": out}))
"""


def test_a_box_of_known_size_has_its_size_in_pixels():
    """The installed MuJoCo draws a 0.2 m box in a view 1.0 m (or 0.5 m) tall over 20 % (40 %)
    of the image, from two distances: the view height comes out as asked, within a pixel."""
    size, box_m = 400, 0.2
    cases = [(1.0, 2.0), (1.0, 5.0), (0.5, 2.0)]  # (view height m, camera distance m)
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(BOX_SCRIPT),
                           BOX_XML.format(half=box_m / 2), str(size), json.dumps(cases)],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S, env=env)
    if proc.returncode == EXIT_ENVIRONMENT:
        pytest.skip(f"No OpenGL backend renders here: {proc.stdout.strip() or proc.stderr}")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    for (view_height, distance), box in zip(cases, info["boxes"]):
        expected = box_m / view_height * size
        for key in ("rows", "cols"):
            assert abs(box[key] - expected) <= PIXEL_TOL, (info["mujoco"], view_height,
                                                           distance, key, box, expected)
        assert abs(box["red_rows"] - expected) <= PIXEL_TOL + 1, box  # partly covered edge rows
