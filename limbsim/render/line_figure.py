"""The ``paper`` and ``shaded`` styles: the limb as lines and dots, as the paper's Figs 7-10 draw it.

In a sagittal view on a white background (:class:`~limbsim.render.sagittal_camera.SagittalCamera`):
the segments as thick black lines from joint centre to joint centre to the hand's end point
(``SEGMENT_SITES``), the muscles as gray lines along MuJoCo's computed tendon paths (drawn over
the segments, which they hug in horizontal postures), the joint centres (``JOINT_SITES``) as
black dots, origins and insertions as gray dots and the H-point (the world origin,
``H_POINT_SITE``) as a gray square; a load hanging at a site is a downward arrow of fixed
length. In the paper style every element is drawn at its true X and Z but at a depth chosen by
its layer (segments behind muscles behind dots), which an orthographic view does not show; the
shaded style keeps the true depths and lights the scene. Every element is a geom added to
MuJoCo's scene; the model's own geoms, sites and tendons are hidden.

A model drawn so has joint angles and these named sites (:func:`missing`); the paper's arm has.
Between the two tangent points on a wrapping surface the muscle line is a straight chord, as in
MuJoCo's own visualiser; at 2 mm per pixel the arc's sagitta is 1-2 pixels.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from limbsim.render.annotations import Label, PlacedLabel, annotate
from limbsim.render.check import FrameCheck, require_drawn
from limbsim.render.colours import MuscleColours
from limbsim.render.orthographic import check_orthographic_view, orthographic_fovy
from limbsim.render.sagittal_camera import (
    CAMERA_DISTANCE_M, COLOUR_BAR_STRIP_PX, FIT_MARGIN_PX, LOAD_LENGTH_PX, SCALE_BAR_STRIP_PX,
    SEGMENT_SITES, WRAP_PULLEY, SagittalCamera, _limb_points, image_scale)

if TYPE_CHECKING:
    import mujoco

    from limbsim.render.posed_model import PosedModel

__all__ = ["ARROW_HEAD_WIDTHS", "H_POINT_SITE", "JOINT_SITES", "MAIN_MUSCLES", "LineFigure",
           "missing"]

BACKDROP_DEPTH_M = 1.0  # a white box this far behind the shoulder is the background

# Sizes in pixels of an 800-pixel image (they scale with the image).
SEGMENT_RADIUS_PX = 3.5
MUSCLE_RADIUS_PX = 1.0
COLOURED_MUSCLE_RADIUS_PX = 1.6
JOINT_RADIUS_PX = 6.5
ATTACHMENT_RADIUS_PX = 2.6
H_POINT_HALF_PX = 6.0
LOAD_RADIUS_PX = 2.2
MIN_LINE_RADIUS_PX = 0.5  # lines stay at least 1 pixel wide and dots 1.5 in small images
MIN_DOT_RADIUS_PX = 0.75
ARROW_HEAD_WIDTHS = 3.0  # an arrow's head reaches this many shaft radii from its axis

MAIN_MUSCLES = ("BIClong", "BRA", "BRD", "TRIlong", "ECRL", "FCU")
"""Muscles named in an image with gray muscles: the paper's main elbow flexors (biceps long head,
brachialis, brachioradialis), its elbow extensor (triceps long head) and a wrist extensor and
flexor (Table 3's rows 1, 5, 2, 3, 8 and 12)."""

BLACK = (0.0, 0.0, 0.0)
WHITE = (1.0, 1.0, 1.0)
DOT_GRAY = (0.42, 0.42, 0.42)
H_POINT_GRAY = (0.5, 0.5, 0.5)
BONE = (0.72, 0.66, 0.55)  # the shaded style's segments

# Paper style: depth of each layer in front of the backdrop (metres in front of the shoulder's
# plane, larger = nearer the camera). The orthographic view keeps X and Z, so depth only orders.
# The muscles lie over the segments: in a horizontal posture their paths run within a few
# millimetres of the bone line, and a thick black segment drawn over them would hide them.
LAYER_SEGMENT_M = -0.2
LAYER_MUSCLE_M = -0.15
LAYER_MUSCLE_STEP_M = 0.006  # a more active muscle is drawn over a less active one
LAYER_ATTACHMENT_M = 0.0
LAYER_JOINT_M = 0.1
LAYER_MARK_M = 0.15  # H-point and load

JOINT_SITES = ("shoulder_centre", "elbow_centre", "wrist_centre")
H_POINT_SITE = "h_point"

def missing(posed: PosedModel) -> str | None:
    """Why the line styles cannot draw a model (None when they can): they pose it by its joint
    angles and draw it from its named sites, every muscle along a spatial tendon."""
    import mujoco

    if not posed.joint_angles:
        return "it is posed by named coordinates, not by joint angles"
    m = posed.mj_model
    sites = [n for n in (*SEGMENT_SITES, *JOINT_SITES, H_POINT_SITE)
             if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) < 0]
    if sites:
        return f"it has no site {', '.join(repr(s) for s in sites)}"
    tendons = [n for n in posed.muscle_names
               if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, n) < 0]
    if tendons:
        return f"muscle {tendons[0]!r} has no spatial tendon of its name"
    return None


class LineFigure:
    """The line styles' drawing into a renderer's scene (one per :class:`limbsim.render.Renderer`).

    Args:
        posed: the model.
        m, d: the renderer's private MuJoCo model and data.
        renderer: MuJoCo's renderer.
        width, height: image size, pixels.
        camera: the fixed camera of every image, or None to fit one to each.
        what: the renderer and backend, for the drawn check's message.
    """

    def __init__(self, posed: PosedModel, m: mujoco.MjModel, d: mujoco.MjData,
                 renderer: mujoco.Renderer, width: int, height: int,
                 camera: SagittalCamera | None, what: str) -> None:
        import mujoco

        self.model = posed.model
        self._own_zfar = float(posed.mj_model.vis.map.zfar)
        self._m, self._d, self._renderer = m, d, renderer
        self.width, self.height, self._what = width, height, what
        # the lights of the shaded style (the paper style has none): MuJoCo adds an ambient 0.3
        # of its own, and the key light is 0.7
        self._lights = {"headlight_ambient": 0.0, "light_diffuse": 0.45,
                        "headlight_diffuse": 0.3, "headlight_specular": 0.1}
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0  # the model's own geoms, sites and tendons are hidden:
        self._option.sitegroup[:] = 0  # every element is a custom geom added below
        self._option.tendongroup[:] = 0
        self._fixed_camera = camera
        self.camera = camera or SagittalCamera.for_model(self.model)
        self._scale = image_scale(self.width, self.height)
        self.drawn: FrameCheck | None = None  # the latest frame's check
        self._extents: list[tuple[np.ndarray, float]] = []  # each element drawn: points, radius
        self.labels: tuple[PlacedLabel, ...] = ()  # the muscle names of the latest image
        self._tendon_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, n)
                            for n in posed.muscle_names]
        self._emission: float | None = None  # measured before the first frame

    @staticmethod
    def max_geom(m: mujoco.MjModel) -> int:
        """The geoms a frame adds to MuJoCo's scene, at most."""
        return 2 * m.nwrap + 2 * m.ntendon + 64

    def _set_lights(self, m: mujoco.MjModel) -> None:
        m.vis.headlight.ambient[:] = self._lights["headlight_ambient"]
        m.light_diffuse[:] = self._lights["light_diffuse"]
        m.vis.headlight.diffuse[:] = self._lights["headlight_diffuse"]
        m.vis.headlight.specular[:] = self._lights["headlight_specular"]
        m.vis.map.zfar = self._own_zfar  # the mujoco style may have moved it

    def _use_camera(self, camera: SagittalCamera) -> None:
        """Point MuJoCo's camera, its frustum and the pixel-sized widths at ``camera``'s view."""
        self.camera = camera
        self._view_height_m = 2.0 * camera.half_height_m(self.width, self.height)
        self._m.vis.global_.fovy = orthographic_fovy(self._view_height_m, CAMERA_DISTANCE_M)
        self._mjv_camera = camera.mjv_camera()
        self._px = 1.0 / camera.pixels_per_m(self.width, self.height)  # m per pixel


    def view_for(self, q: np.ndarray, *, load_site: str, show_load: bool, colour_bar: bool,
                 label: bool, scale_bar: bool, camera: SagittalCamera | None) -> SagittalCamera:
        """The camera of an image: ``camera``; the fixed camera; else fitted to this posture
        (:meth:`SagittalCamera.fit`, with room for the colour bar, label and scale bar)."""
        return camera or self._fixed_camera or SagittalCamera.fit(
            self.model, q, self.width, self.height, load_site=load_site, show_load=show_load,
            colour_bar=colour_bar, label=label, scale_bar=scale_bar)

    def draw(self, qpos: np.ndarray, view: SagittalCamera, *, paper: bool,
             colours: MuscleColours, load_id: int, label: str | None, scale_bar: bool,
             colour_bar: bool, named: Sequence[tuple[int, str]]) -> np.ndarray:
        """Draw one posture (checked by the caller) with ``view``: the frame, its drawn check
        and its annotations."""
        import mujoco

        if self._emission is None:
            self._set_lights(self._m)
            self._use_camera(self.camera)
            self._emission = 1.0 - self._unlit_ambient()
        self._set_lights(self._m)
        self._use_camera(view)
        m, d = self._m, self._d
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)  # kinematics and tendon paths (wrap points)
        self._renderer.update_scene(d, self._mjv_camera, self._option)
        scene = self._renderer.scene
        check_orthographic_view(scene, self._view_height_m)
        if paper:
            scene.nlight = 0  # flat colours: geoms show only their emission (= rgba)
        self._draw_limb(scene, colours, paper=paper, load_id=load_id)
        image = self._renderer.render()
        limb, _ = _limb_points(self.model, d, -1, 0.0)
        ppm = self.camera.pixels_per_m(self.width, self.height)
        boxes = []
        for points, radius in self._extents:
            px, r = self.project(points), radius * ppm
            boxes.append((px[:, 0].min() - r, px[:, 1].min() - r, px[:, 0].max() + r,
                          px[:, 1].max() + r))
        self.drawn = require_drawn(image, self.project(limb), boxes, what=self._what)
        self.labels = self._annotate(image, colours if colour_bar else None, label=label,
                                     scale_bar=scale_bar, named=named,
                                     coloured=colours.color_by is not None)
        return image

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        return self.camera.project(points_m, self.width, self.height)

    def _muscle_path_px(self, k: int) -> np.ndarray:
        """(N, 2) pixels of muscle ``k``'s path in the latest posture (pulleys left out)."""
        d = self._d
        t = self._tendon_ids[k]
        adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
        obj = d.wrap_obj.reshape(-1)[adr:adr + num]
        return self.project(d.wrap_xpos.reshape(-1, 3)[adr:adr + num][obj != WRAP_PULLEY])

    def _annotate(self, image: np.ndarray, colours: MuscleColours | None, *, label: str | None,
                  scale_bar: bool, named: Sequence[tuple[int, str]], coloured: bool
                  ) -> tuple[PlacedLabel, ...]:
        """Colour bar (of ``colours``, None for none), label, scale bar and muscle names over
        the frame; returns the names placed."""
        s = self._scale
        radius = max((COLOURED_MUSCLE_RADIUS_PX if coloured else MUSCLE_RADIUS_PX) * s,
                     MIN_LINE_RADIUS_PX)
        margin = FIT_MARGIN_PX * s
        ppm = self.camera.pixels_per_m(self.width, self.height)
        return tuple(annotate(
            image, s, margin_px=margin, colours=colours,
            colour_bar_strip_px=COLOUR_BAR_STRIP_PX * s, title=label,
            pixels_per_m=ppm if scale_bar else None,
            scale_bar_bottom_px=margin + 0.5 * SCALE_BAR_STRIP_PX * s,
            labels=[Label(text, self._muscle_path_px(k), radius, name=self.model.muscle_names[k])
                    for k, text in named]))

    # -- drawing ------------------------------------------------------------------------------

    def _unlit_ambient(self) -> float:
        """The share of a geom's colour MuJoCo shows with no light and no emission.

        MuJoCo's renderer adds a fixed ambient term (0.3 in MuJoCo 4.0) even to a scene without
        lights, so a geom of colour c shows c * (emission + ambient). Measured once, by drawing
        a white box, so that the paper style's flat colours come out exactly as given.
        """
        import mujoco

        self._d.qpos[:] = self._m.qpos0
        mujoco.mj_kinematics(self._m, self._d)
        self._renderer.update_scene(self._d, self._mjv_camera, self._option)
        scene = self._renderer.scene
        check_orthographic_view(scene, self._view_height_m)
        scene.nlight = 0
        scene.ngeom = 0
        self._add(scene, mujoco.mjtGeom.mjGEOM_BOX, WHITE, paper=True, emission=0.0,
                  size=(50.0, 0.01, 50.0), pos=self.camera.centre_m)
        level = float(np.median(self._renderer.render())) / 255.0
        return min(round(level, 2), 1.0)

    def _add(self, scene: mujoco.MjvScene, kind: int, rgb: Sequence[float], *, paper: bool,
             size: Sequence[float] = (0.0, 0.0, 0.0), pos: Sequence[float] | None = None,
             ends: tuple[np.ndarray, np.ndarray] | None = None, width: float = 0.0,
             emission: float | None = None) -> None:
        import mujoco

        if scene.ngeom >= scene.maxgeom:
            raise RuntimeError(f"The scene holds at most {scene.maxgeom} geoms; the limb needs "
                               f"more (a bug in limbsim.render.line_figure's geom count).")
        g = scene.geoms[scene.ngeom]
        rgba = np.array([*rgb, 1.0], dtype=np.float32)
        mujoco.mjv_initGeom(g, kind, np.asarray(size, dtype=float),
                            np.asarray(pos if pos is not None else np.zeros(3), dtype=float),
                            np.eye(3).ravel(), rgba)
        if ends is not None:
            mujoco.mjv_connector(g, kind, width, np.asarray(ends[0], float),
                                 np.asarray(ends[1], float))
        if ends is not None:  # where it is drawn, for the drawn check (an arrow's head is wider)
            reach = width * (ARROW_HEAD_WIDTHS if kind == mujoco.mjtGeom.mjGEOM_ARROW else 1.0)
            self._extents.append((np.array(ends, dtype=float), float(reach)))
        elif size[0] < 10.0:  # not the backdrop
            self._extents.append((np.asarray(pos, dtype=float)[None], float(max(size))))
        if emission is None:
            emission = self._emission if paper else 0.0
        g.emission = emission
        g.specular = 0.0 if paper else 0.25
        g.shininess = 0.3
        g.reflectance = 0.0
        scene.ngeom += 1

    def _draw_limb(self, scene: mujoco.MjvScene, colours: MuscleColours, *, paper: bool,
                   load_id: int) -> None:
        import mujoco

        G = mujoco.mjtGeom
        d, px, s = self._d, self._px, self._scale
        y0 = self.camera.centre_m[1]

        def at(p: np.ndarray, layer: float) -> np.ndarray:
            """The paper style puts a layer at a fixed depth (Y); the view keeps X and Z."""
            if not paper:
                return np.asarray(p, dtype=float)
            return np.array([p[0], y0 - layer, p[2]])

        def site(name: str) -> np.ndarray:
            return d.site_xpos[self.model.site_id(name)]

        self._extents = []
        # the background: a white box behind everything, unlit colour in both styles
        self._add(scene, G.mjGEOM_BOX, WHITE, paper=True,
                  size=(50.0, 0.01, 50.0), pos=(self.camera.centre_m[0], y0 + BACKDROP_DEPTH_M,
                                                self.camera.centre_m[2]))

        # muscles, least active first so that active ones are drawn over them
        coloured = colours.color_by is not None

        def line(radius_px: float) -> float:  # m; at least 1 pixel wide in a small image
            return max(radius_px * s, MIN_LINE_RADIUS_PX) * px

        def dot(radius_px: float) -> float:
            return max(radius_px * s, MIN_DOT_RADIUS_PX) * px

        radius = line(COLOURED_MUSCLE_RADIUS_PX if coloured else MUSCLE_RADIUS_PX)
        order = np.arange(len(self._tendon_ids))
        if colours.values is not None:
            order = np.argsort(np.nan_to_num(colours.values, nan=-np.inf), kind="stable")
        xpos = d.wrap_xpos.reshape(-1, 3)
        obj = d.wrap_obj.reshape(-1)
        ends = []
        for rank, k in enumerate(order):
            t = self._tendon_ids[k]
            adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
            layer = LAYER_MUSCLE_M + rank * LAYER_MUSCLE_STEP_M
            for j in range(adr, adr + num - 1):
                if obj[j] == WRAP_PULLEY or obj[j + 1] == WRAP_PULLEY:
                    continue
                a, b = at(xpos[j], layer), at(xpos[j + 1], layer)
                if np.linalg.norm(b - a) > 1e-9:
                    self._add(scene, G.mjGEOM_CAPSULE, colours.rgb[k], paper=paper,
                              ends=(a, b), width=radius)
            ends += [xpos[adr], xpos[adr + num - 1]]  # origin and insertion

        for p in ends:
            self._add(scene, G.mjGEOM_SPHERE, DOT_GRAY, paper=paper,
                      size=(dot(ATTACHMENT_RADIUS_PX), 0, 0), pos=at(p, LAYER_ATTACHMENT_M))

        points = [site(n) for n in SEGMENT_SITES]
        for a, b in zip(points[:-1], points[1:]):
            self._add(scene, G.mjGEOM_CAPSULE, BLACK if paper else BONE, paper=paper,
                      ends=(at(a, LAYER_SEGMENT_M), at(b, LAYER_SEGMENT_M)),
                      width=line(SEGMENT_RADIUS_PX))
        for n in JOINT_SITES:
            self._add(scene, G.mjGEOM_SPHERE, BLACK if paper else (0.1, 0.1, 0.1), paper=paper,
                      size=(dot(JOINT_RADIUS_PX), 0, 0), pos=at(site(n), LAYER_JOINT_M))

        half = dot(H_POINT_HALF_PX)
        self._add(scene, G.mjGEOM_BOX, H_POINT_GRAY, paper=paper, size=(half, half, half),
                  pos=at(site(H_POINT_SITE), LAYER_MARK_M))

        if load_id >= 0:
            top = at(d.site_xpos[load_id], LAYER_MARK_M)
            tip = top - np.array([0.0, 0.0, LOAD_LENGTH_PX * s * px])
            self._add(scene, G.mjGEOM_ARROW, BLACK if paper else (0.7, 0.1, 0.1), paper=paper,
                      ends=(top, tip), width=line(LOAD_RADIUS_PX))
