"""The ``mujoco`` style: any model in MuJoCo's own geometry, each muscle's tendon by its value.

Where the line styles (:mod:`limbsim.render.line_figure`) draw the paper's arm as lines, this
style draws any model (an MJCF, an ``MjSpec``, MyoSuite's ``"myoelbow"`` or ``"myoarm"``, the
paper's arm too) the way MuJoCo's own visualiser does: its meshes and geoms with MuJoCo's
lighting, and each muscle's spatial tendon along its computed path.

**What is drawn.** The model's geoms in the groups MuJoCo shows by default (0, 1 and 2), with
their meshes, materials and colours, and its spatial tendons. Geoms of the world body (floors,
furniture, a room: MyoSuite's scene) are left out, as are sites, and the skybox, shadows,
reflections and fog are off; the background is white. With values (activations on the fixed
0-1 scale, :data:`limbsim.render.ACTIVATION_RANGE`) the tendon of each muscle on a spatial
tendon takes its value's colour on the colour map of every style
(:func:`limbsim.render.colours.muscle_colours`: gray at 0, orange, red at 1), drawn at least
``TENDON_RADIUS_PX`` thick, and a colour bar at the left says so; without values the tendons
keep the model's own colours and no bar is drawn. A muscle whose value is NaN (not solved)
stays gray. Muscles on fixed tendons or joints have no path, so MuJoCo draws nothing for them.
Each load (a site and a force) is a dark arrow of a fixed length in pixels from its site along
the force. Over the frame go the label, a scale bar of a round length in the image's plane at
the bottom left, and the names of the muscles -- the most active ones, with their values, or
without values those with the longest paths in view -- beside their tendons. Before that, the
framed geometry's own points (mesh vertices, other geoms' centres, tendon path points) must
land on drawn pixels (:mod:`limbsim.render.check`), else
:class:`limbsim.render.BlankRenderError` is raised and nothing is written.

**Camera.** Orthographic, fixed by the model and posture alone (no randomness, no state), so
the same call gives the same bytes. :class:`~limbsim.render.views.MujocoView` gives its
direction: by default azimuth 0 and elevation 0 (MuJoCo's free-camera angles), looking along +X
with Z up -- for MyoSuite's models, whose right arm lies at -X and faces -Y, a view of the right
side with the front (ventral, -Y) to the right of the image, like the paper style. The camera
is fitted to the geometry of :class:`~limbsim.render.views.Framing` ``BALANCED`` (default: the
bodies the balanced coordinates move, the body each balanced joint hangs from -- the limb the
muscles hold -- and the paths of the muscles attached only to these bodies) or ``MODEL`` (every
body and muscle path): the vertices of their meshes and the bounding boxes of their other geoms
fill the image inside a free border, clear of the colour bar's strip at the left, the label's at
the top and the scale bar's at the bottom; other geometry may run out of the frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from limbsim.render.annotations import Label, PlacedLabel, annotate
from limbsim.render.check import FrameCheck, require_drawn
from limbsim.render.colours import MuscleColours, muscle_colours
from limbsim.render.line_figure import ARROW_HEAD_WIDTHS
from limbsim.render.muscle_labels import MAX_MUSCLE_LABELS, muscle_label_texts
from limbsim.render.orthographic import check_orthographic_view, orthographic_fovy
from limbsim.render.posed_model import PosedModel
from limbsim.render.sagittal_camera import (COLOUR_BAR_STRIP_PX, FIT_MARGIN_PX, LABEL_STRIP_PX,
                                            REFERENCE_SIZE_PX, SCALE_BAR_STRIP_PX)
from limbsim.render.views import FittedView, Framing, MujocoView

__all__ = ["ModelGeometry", "muscle_tendons"]

TENDON_RADIUS_PX = 1.5  # at 800 px: thinner tendons of the model are widened to this
TENDON_EMISSION = 0.0  # MuJoCo's lighting alone (a material's glow would wash the colours out)
LOAD_LENGTH_PX = 90.0  # at 800 px: the load arrow's length
LOAD_RADIUS_PX = 3.5  # at 800 px
LOAD_RGB = (0.12, 0.12, 0.12)
ARROW_DRAWN_FRACTION = 0.5  # MuJoCo 4.0 draws an mjGEOM_ARROW made by mjv_connector over about
# half the connector's length (measured: 0.48); the connector is made 1 / this long so that
# the arrow drawn is LOAD_LENGTH_PX (tests/test_render_mujoco.py measures it)
MIN_FRAME_PX = 16  # the framed model must get at least this many pixels each way
PROBES_PER_MESH = 200  # mesh vertices the drawn check looks at, per mesh (evenly through it)
DEPTH_MARGIN_M = 0.5  # the camera sits this far in front of the nearest geometry, the
# background this far behind the farthest (orthographic: only the order matters)
HIDDEN_GROUP = 5  # a geom group MuJoCo does not show by default: the world body's geoms go there
DEFAULT_GEOM_GROUPS = (0, 1, 2)  # the groups MuJoCo's visualiser shows by default

_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def _moved_bodies(posed: PosedModel) -> set[int]:
    """Bodies the balanced coordinates move (with their followers), and those they hang from."""
    m = posed.mj_model
    joint_bodies = {int(m.jnt_bodyid[j]) for j in posed.driven_joints}
    moved: set[int] = set()
    for b in range(1, m.nbody):  # a parent's id is smaller than its children's
        if b in joint_bodies or int(m.body_parentid[b]) in moved:
            moved.add(b)
    hung_from = {int(m.body_parentid[int(m.jnt_bodyid[j])]) for j in posed.balanced_joints}
    return (moved | hung_from) - {0}


def muscle_tendons(m: mujoco.MjModel, muscle_names: Sequence[str]) -> list[int]:
    """Per muscle: the spatial tendon that carries it, or -1 (a fixed tendon, a joint).

    A muscle is the actuator of its name acting on a tendon, else (no such actuator) the tendon
    of its name.
    """
    out = []
    for name in muscle_names:
        a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if a >= 0:
            t = (int(m.actuator_trnid[a, 0])
                 if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_TENDON else -1)
        else:
            t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, name)
        if t >= 0 and m.tendon_num[t] > 0 and \
                m.wrap_type[m.tendon_adr[t]] == mujoco.mjtWrap.mjWRAP_JOINT:
            t = -1  # a fixed tendon: no path to draw
        out.append(int(t))
    return out


class ModelGeometry:
    """The ``mujoco`` style's drawing into a renderer's scene (one per
    :class:`limbsim.render.Renderer`).

    Args:
        posed: the model.
        m, d: the renderer's private MuJoCo model and data.
        renderer: MuJoCo's renderer.
        width, height: image size, pixels.
        view: the camera's direction.
        framing: what the camera is fitted to.
        what: the renderer and backend, for the drawn check's message.
    """

    def __init__(self, posed: PosedModel, m: mujoco.MjModel, d: mujoco.MjData,
                 renderer: mujoco.Renderer, width: int, height: int, view: MujocoView,
                 framing: Framing, what: str) -> None:
        self.posed, self.model = posed, posed.model
        self.framing, self.view = framing, view
        self.width, self.height, self._what = width, height, what
        own = posed.mj_model  # the user's: its lights, as the line styles change the copy's
        self._lights = (own.vis.headlight.ambient.copy(), own.light_diffuse.copy(),
                        own.vis.headlight.diffuse.copy(), own.vis.headlight.specular.copy())
        self._zfar = float(own.vis.map.zfar)
        m.geom_group[m.geom_bodyid == 0] = HIDDEN_GROUP  # the world's scenery
        self._m, self._d, self._renderer = m, d, renderer
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0
        self._option.geomgroup[list(DEFAULT_GEOM_GROUPS)] = 1
        self._option.sitegroup[:] = 0
        self._scale = min(self.width, self.height) / REFERENCE_SIZE_PX
        self._own_width = m.tendon_width.copy()
        self._tendon_of = muscle_tendons(m, posed.muscle_names)  # per muscle, or -1
        shown = np.isin(m.geom_group, DEFAULT_GEOM_GROUPS) & (m.geom_bodyid != 0) \
            & (m.geom_type != mujoco.mjtGeom.mjGEOM_PLANE)
        framed_bodies = (set(range(1, m.nbody)) if self.framing is Framing.MODEL
                         else _moved_bodies(posed))
        self._shown_geoms = np.flatnonzero(shown)
        self._framed_geoms = np.array([g for g in self._shown_geoms
                                       if int(m.geom_bodyid[g]) in framed_bodies], dtype=int)
        if self._framed_geoms.size == 0:
            self._framed_geoms = self._shown_geoms
        drawn = [t for t in self._tendon_of if t >= 0]
        if self.framing is Framing.MODEL:
            self._framed_tendons = drawn
        else:  # the muscles whose every attachment site lies on a framed body
            self._framed_tendons = [t for t in drawn if all(
                int(m.site_bodyid[m.wrap_objid[w]]) in framed_bodies
                for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t])
                if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE)]
        self.camera: FittedView | None = None
        self.drawn: FrameCheck | None = None  # the latest frame's check
        self.labels: tuple[PlacedLabel, ...] = ()  # the muscle names of the latest image

    @staticmethod
    def max_geom(m: mujoco.MjModel) -> int:
        """The geoms a frame holds, at most: the model's own and those added."""
        return m.ngeom + 2 * m.nwrap + m.ntendon + 64

    def loads(self, loads: Sequence) -> list[tuple[int, np.ndarray]]:
        """(site id, unit direction) of each load's arrow: a load has a ``site`` and a
        ``force_N``; a zero force has no direction and no arrow."""
        if hasattr(loads, "site") and hasattr(loads, "force_N"):
            loads = [loads]
        out = []
        for load in loads:
            if not (hasattr(load, "site") and hasattr(load, "force_N")):
                raise ValueError(f"loads must be PointLoad(site, force_N) items; got {load!r}.")
            force = np.array(load.force_N, dtype=float)
            norm = float(np.linalg.norm(force))
            if norm > 0.0:
                out.append((self.model.site_id(load.site), force / norm))
        return out

    # -- camera ---------------------------------------------------------------------------

    def _geom_points(self, geoms: np.ndarray) -> np.ndarray:
        """(N, 3) world points whose box holds ``geoms`` as drawn in the current posture: the
        vertices of a mesh, else the 8 corners of the geom's bounding box (``geom_aabb``)."""
        m, d = self._m, self._d
        points = []
        for g in geoms:
            mesh = int(m.geom_dataid[g]) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH else -1
            if mesh >= 0:
                adr, num = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
                local = m.mesh_vert[adr:adr + num]
            else:
                centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
                local = centre + half * _CORNERS
            points.append(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)
        return np.concatenate(points) if points else np.zeros((0, 3))

    def _tendon_points(self, tendons: Sequence[int]) -> np.ndarray:
        """(N, 3) the path points (sites and wrapping tangent points) of ``tendons`` now."""
        d = self._d
        xpos = d.wrap_xpos.reshape(-1, 3)
        rows = [xpos[int(d.ten_wrapadr[t]):int(d.ten_wrapadr[t]) + int(d.ten_wrapnum[t])]
                for t in tendons]
        return np.concatenate(rows) if rows else np.zeros((0, 3))

    def _drawn_points(self) -> np.ndarray:
        """(N, 3) points bounding everything MuJoCo draws now: geoms and muscle tendons."""
        return np.concatenate([self._geom_points(self._shown_geoms),
                               self._tendon_points([t for t in self._tendon_of if t >= 0])])

    def _fit(self, loads: list[tuple[int, np.ndarray]], *, colour_bar: bool,
             label: bool, scale_bar: bool) -> FittedView:
        """The camera framing this posture's framed geometry as large as the image allows."""
        forward, right, up = self.view.axes()
        points = np.concatenate([self._geom_points(self._framed_geoms),
                                 self._tendon_points(self._framed_tendons)])
        if len(points) == 0:
            raise ValueError(f"{self.posed.name} has nothing to frame: no geom outside the "
                             f"world body in groups {DEFAULT_GEOM_GROUPS} and no spatial muscle "
                             f"tendon.")
        s, t = points @ right, points @ up
        lo_s, hi_s = float(np.min(s)), float(np.max(s))
        lo_t, hi_t = float(np.min(t)), float(np.max(t))
        margin = FIT_MARGIN_PX * self._scale
        left = margin + (COLOUR_BAR_STRIP_PX * self._scale if colour_bar else 0.0)
        top = margin + (LABEL_STRIP_PX * self._scale if label else 0.0)
        bottom = margin + (SCALE_BAR_STRIP_PX * self._scale if scale_bar else 0.0)
        avail_w, avail_h = self.width - left - margin, self.height - top - bottom
        arrow_px = LOAD_LENGTH_PX * self._scale
        # The load arrows extend a fixed number of pixels beyond their sites: keep room for them.
        pad = {"l": 0.0, "r": 0.0, "b": 0.0, "t": 0.0}
        for site, direction in loads:
            ds, dt = float(direction @ right) * arrow_px, float(direction @ up) * arrow_px
            pad["r"], pad["l"] = max(pad["r"], ds), max(pad["l"], -ds)
            pad["t"], pad["b"] = max(pad["t"], dt), max(pad["b"], -dt)
        free_w, free_h = avail_w - pad["l"] - pad["r"], avail_h - pad["t"] - pad["b"]
        if free_w < MIN_FRAME_PX or free_h < MIN_FRAME_PX:
            raise ValueError(f"An image of {self.width} x {self.height} pixels is too small to "
                             f"frame the model beside its margins, colour bar, label and load "
                             f"arrows; give a larger image (400 x 400 pixels or more).")
        ppm = min(free_w / max(hi_s - lo_s, 1e-9), free_h / max(hi_t - lo_t, 1e-9))
        # image-centre coordinates (s, t) so that the framed box sits centred in the free area
        used_w = (hi_s - lo_s) * ppm + pad["l"] + pad["r"]
        used_h = (hi_t - lo_t) * ppm + pad["t"] + pad["b"]
        col_lo = left + 0.5 * (avail_w - used_w) + pad["l"]  # pixel column of lo_s
        row_hi = top + 0.5 * (avail_h - used_h) + pad["t"]  # pixel row of hi_t
        centre_s = lo_s + (0.5 * self.width - col_lo) / ppm
        centre_t = hi_t - (0.5 * self.height - row_hi) / ppm
        depth = self._drawn_points() @ forward
        mid_depth = float(np.median(depth))
        lookat = centre_s * right + centre_t * up + mid_depth * forward
        front = mid_depth - float(np.min(depth))
        return FittedView(self.view, lookat, float(ppm), front + DEPTH_MARGIN_M)

    def project(self, points_m: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """(..., 2) ``(column, row)`` pixels of world points in the latest image."""
        if self.camera is None:
            raise RuntimeError("project() needs a rendered image first: call render().")
        return self.camera.project(points_m, self.width, self.height)

    def draw(self, qpos: np.ndarray, colours: MuscleColours | None,
             arrows: list[tuple[int, np.ndarray]], *, label: str | None, colour_bar: bool,
             scale_bar: bool, muscle_labels: Sequence[str] | str | None) -> np.ndarray:
        """Draw one posture (checked by the caller): the frame, its drawn check and its
        annotations. ``colours`` None keeps the model's own tendon colours."""
        m = self._m
        m.vis.headlight.ambient[:], m.light_diffuse[:] = self._lights[0], self._lights[1]
        m.vis.headlight.diffuse[:], m.vis.headlight.specular[:] = self._lights[2:]
        m.vis.map.zfar = self._zfar
        bar = colours is not None and colour_bar
        d = self._d
        d.qpos[:] = qpos
        d.qvel[:] = 0.0  # statics
        mujoco.mj_forward(m, d)  # kinematics and tendon paths
        self.camera = cam = self._fit(arrows, colour_bar=bar, label=bool(label),
                                      scale_bar=scale_bar)
        m_per_px = 1.0 / cam.pixels_per_m
        view_height_m = self.height * m_per_px
        m.vis.global_.fovy = orthographic_fovy(view_height_m, cam.distance_m)
        m.tendon_width[:] = self._own_width
        if colours is not None:  # every coloured tendon at least TENDON_RADIUS_PX thick
            least = TENDON_RADIUS_PX * self._scale * m_per_px
            for t in self._tendon_of:
                if t >= 0:
                    m.tendon_width[t] = max(self._own_width[t], least)
        forward, _, _ = self.view.axes()
        behind = self._backdrop_depth(forward, cam)
        self._zfar = m.vis.map.zfar = max(float(m.vis.map.zfar), (cam.distance_m + behind + 1.0)
                                          / max(float(m.stat.extent), 1e-9))
        mv = mujoco.MjvCamera()
        mv.type = mujoco.mjtCamera.mjCAMERA_FREE
        mv.lookat[:] = cam.lookat_m
        mv.azimuth = math.degrees(self.view.azimuth_rad)  # MuJoCo's camera angles are degrees
        mv.elevation = math.degrees(self.view.elevation_rad)
        mv.distance = cam.distance_m
        mv.orthographic = 1
        self._renderer.update_scene(d, mv, self._option)
        scene = self._renderer.scene
        check_orthographic_view(scene, view_height_m)
        if colours is not None:
            self._colour_tendons(scene, colours)
        self._add_backdrop(scene, cam, forward, behind)
        for site, direction in arrows:
            self._add_arrow(scene, d.site_xpos[site], direction,
                            LOAD_LENGTH_PX * self._scale * m_per_px / ARROW_DRAWN_FRACTION,
                            LOAD_RADIUS_PX * self._scale * m_per_px)
        image = self._renderer.render()
        self.drawn = require_drawn(image, self.project(self._probe_points()),
                                   self._drawn_boxes(arrows, LOAD_LENGTH_PX * self._scale,
                                                     LOAD_RADIUS_PX * self._scale),
                                   what=self._what)
        self.labels = self._annotate(image, colours, bar=bar, label=label,
                                     scale_bar=scale_bar, muscle_labels=muscle_labels)
        return image


    def _drawn_boxes(self, arrows: list[tuple[int, np.ndarray]], arrow_px: float,
                     arrow_radius_px: float) -> list[tuple[float, float, float, float]]:
        """The pixel box (left, top, right, bottom) of everything MuJoCo drew: each shown geom
        (its mesh's vertices or its bounding box's corners), each tendon segment (with its
        width) and each load arrow."""
        m, d = self._m, self._d
        ppm = self.camera.pixels_per_m
        boxes = []

        def box(px: np.ndarray, r: float) -> tuple[float, float, float, float]:
            return (float(px[:, 0].min() - r), float(px[:, 1].min() - r),
                    float(px[:, 0].max() + r), float(px[:, 1].max() + r))

        for g in self._shown_geoms:
            boxes.append(box(self.project(self._geom_points(np.array([g]))), 1.0))
        xpos = d.wrap_xpos.reshape(-1, 3)
        for t in range(m.ntendon):
            adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
            r = float(m.tendon_width[t]) * ppm
            for j in range(adr, adr + num - 1):
                boxes.append(box(self.project(xpos[j:j + 2]), r))
        for site, direction in arrows:
            start = d.site_xpos[site]
            ends = np.array([start, start + direction * arrow_px / ppm])
            boxes.append(box(self.project(ends), ARROW_HEAD_WIDTHS * arrow_radius_px))
        return boxes

    def _probe_points(self) -> np.ndarray:
        """(N, 3) world points that must be drawn: the framed meshes' vertices (at most
        ``PROBES_PER_MESH`` of each), the centres of the other framed geoms (inside every
        primitive) and the framed muscles' path points."""
        m, d = self._m, self._d
        points = [self._tendon_points(self._framed_tendons)]
        for g in self._framed_geoms:
            mesh = int(m.geom_dataid[g]) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH else -1
            if mesh >= 0:
                adr, num = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
                local = m.mesh_vert[adr:adr + num:max(1, num // PROBES_PER_MESH)]
                points.append(d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T)
            else:
                points.append(d.geom_xpos[g][None])
        return np.concatenate(points)

    def _annotate(self, image: np.ndarray, colours: MuscleColours | None, *, bar: bool,
                  label: str | None, scale_bar: bool,
                  muscle_labels: Sequence[str] | str | None) -> tuple[PlacedLabel, ...]:
        """Colour bar, label, scale bar and muscle names over the frame; returns the names
        placed."""
        s, ppm = self._scale, self.camera.pixels_per_m
        drawn = [k for k, t in enumerate(self._tendon_of) if t >= 0]
        paths = {k: self.project(self._tendon_points([self._tendon_of[k]])) for k in drawn}
        if muscle_labels == "auto" and colours is None:  # no values: the longest paths in view
            framed = set(self._framed_tendons)
            length = {k: float(np.linalg.norm(np.diff(paths[k], axis=0), axis=1).sum())
                      for k in drawn if self._tendon_of[k] in framed}
            ranked = sorted(length, key=lambda k: -length[k])[:MAX_MUSCLE_LABELS]
            muscle_labels = [self.model.muscle_names[k] for k in ranked]
        shown = colours if colours is not None else muscle_colours(self.model.muscle_names)
        named = muscle_label_texts(self.model.muscle_names, shown, muscle_labels, gray=())
        margin = FIT_MARGIN_PX * s
        return tuple(annotate(
            image, s, margin_px=margin, colours=colours if bar else None,
            colour_bar_strip_px=COLOUR_BAR_STRIP_PX * s, title=label,
            pixels_per_m=ppm if scale_bar else None,
            scale_bar_bottom_px=margin + 0.5 * SCALE_BAR_STRIP_PX * s,
            labels=[Label(text, paths[k], max(1.0, float(self._m.tendon_width[  # a radius
                self._tendon_of[k]]) * ppm), name=self.model.muscle_names[k])
                for k, text in named if k in paths]))

    def _backdrop_depth(self, forward: np.ndarray, cam: FittedView) -> float:
        far = float(np.max((self._drawn_points() - cam.lookat_m) @ forward))
        return max(far, 0.0) + DEPTH_MARGIN_M

    def _colour_tendons(self, scene: mujoco.MjvScene, colours: MuscleColours) -> None:
        """Give each muscle's tendon geoms (those MuJoCo added for it) its activation colour."""
        rgb_of = {t: colours.rgb[k] for k, t in enumerate(self._tendon_of) if t >= 0}
        tendon = int(mujoco.mjtObj.mjOBJ_TENDON)
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if int(g.objtype) == tendon and int(g.objid) in rgb_of:
                g.rgba[:] = (*rgb_of[int(g.objid)], 1.0)
                g.emission = TENDON_EMISSION

    def _new_geom(self, scene: mujoco.MjvScene) -> mujoco.MjvGeom:
        if scene.ngeom >= scene.maxgeom:
            raise RuntimeError(f"The scene holds at most {scene.maxgeom} geoms and the model "
                               f"needs more (a bug in limbsim.render.model_geometry's geom count).")
        scene.ngeom += 1
        return scene.geoms[scene.ngeom - 1]

    def _add_backdrop(self, scene: mujoco.MjvScene, cam: FittedView, forward: np.ndarray,
                      behind: float) -> None:
        """A white, unlit plate behind everything, facing the camera: the background."""
        _, right, up = self.view.axes()
        half = 2.0 * max(self.width, self.height) / cam.pixels_per_m
        g = self._new_geom(scene)
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_BOX, np.array([half, half, 1e-3]),
                            cam.lookat_m + behind * forward,
                            np.column_stack([right, up, forward]).ravel(),
                            np.array([1.0, 1.0, 1.0, 1.0], dtype=np.float32))
        g.emission = 1.0  # with MuJoCo's ambient and headlight on top it saturates to white
        g.specular = 0.0
        g.reflectance = 0.0

    def _add_arrow(self, scene: mujoco.MjvScene, site_m: np.ndarray, direction: np.ndarray,
                   length_m: float, radius_m: float) -> None:
        g = self._new_geom(scene)
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                            np.eye(3).ravel(), np.array([*LOAD_RGB, 1.0], dtype=np.float32))
        start = np.asarray(site_m, dtype=float)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, radius_m, start,
                             start + length_m * direction)
        g.specular = 0.2
