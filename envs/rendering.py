"""Offscreen rendering of Impedance2R with the overlays a viewer wants.

``Impedance2RRenderer`` wraps ``mujoco.Renderer`` (created on the first frame, so an env that is
never rendered never opens an OpenGL context) and adds user geoms to the scene after
``mjv_updateScene``: the desired path A -> B -> C, the desired point x_d, the tip trail and two
arrows at the contact point, the measured contact force Fn (thick, red) and the target F_d
(thin, green, drawn over it), both the wall's push on the tip (along -n), ``FORCE_SCALE`` m/N.
``draw_caption`` writes text lines onto a frame with Pillow.

Headless use needs ``MUJOCO_GL=egl`` (set by ``import envs`` when no display exists) or
``MUJOCO_GL=osmesa``, set before ``mujoco`` is first imported.
"""

from __future__ import annotations

import functools
import itertools
import os
import sys
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from envs.scenario import Scenario

#: Arrow length per newton of contact force [m/N]: 50 N -> 0.3 m.
FORCE_SCALE = 0.006
#: Overlays sit this far in front of the plane of motion (towards the camera), above the links.
OVERLAY_Z = 0.04
PATH_RGBA = (0.10, 0.55, 0.20, 0.85)
TARGET_RGBA = (0.05, 0.75, 0.25, 1.0)
TRAIL_RGBA = (0.95, 0.55, 0.05, 0.9)
FORCE_RGBA = (0.85, 0.10, 0.10, 1.0)
FORCE_TARGET_RGBA = (0.05, 0.55, 0.15, 1.0)

_CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
_SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE
_ARROW = mujoco.mjtGeom.mjGEOM_ARROW
_EYE = np.eye(3).reshape(-1)


class Impedance2RRenderer:
    """Renders an Impedance2R ``MjData`` to RGB or depth arrays, offscreen.

    Args:
        model: the arm model (its offscreen buffer must be at least width x height).
        scenario: the task whose path and wall normal the overlays draw.
        width, height: image size [px].
        camera_name, camera_id: a model camera; both None selects the free camera.
        default_camera_config: ``MjvCamera`` attributes of the free camera (e.g. distance,
            azimuth, elevation, lookat).
        max_geom: capacity of the scene (model geoms plus overlays).
        shadows: render shadows (about 5x slower on a CPU renderer such as llvmpipe).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        scenario: Scenario,
        *,
        width: int = 480,
        height: int = 480,
        camera_name: str | None = "side",
        camera_id: int | None = None,
        default_camera_config: dict[str, Any] | None = None,
        max_geom: int = 10000,
        shadows: bool = False,
    ) -> None:
        self.model = model
        self.scenario = scenario
        self.width, self.height = int(width), int(height)
        self.max_geom = int(max_geom)
        self.shadows = shadows
        if camera_name is not None:
            cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name)
            if cam < 0:
                names = tuple(model.camera(i).name for i in range(model.ncam))
                raise ValueError(f"unknown camera {camera_name!r}; the model has {names}")
            self.camera: int | mujoco.MjvCamera = cam
        elif camera_id is not None:
            if not 0 <= camera_id < model.ncam:
                raise ValueError(f"camera_id={camera_id} is out of range [0, {model.ncam})")
            self.camera = int(camera_id)
        else:
            self.camera = _free_camera(model, default_camera_config or {})
        self._renderer: mujoco.Renderer | None = None
        a, b, c = (np.append(p, OVERLAY_Z + 0.01) for p in (scenario.point_a, scenario.point_b,
                                                              scenario.point_c))
        self._path = (a, b, c)
        self._normal = np.append(scenario.normal, 0.0)

    @property
    def renderer(self) -> mujoco.Renderer:
        """The ``mujoco.Renderer``, created (with its OpenGL context) on first use."""
        if self._renderer is None:
            model = self.model
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
            try:
                self._renderer = mujoco.Renderer(model, self.height, self.width, self.max_geom)
            except Exception as err:  # the backend's own errors are terse; say what to do
                if not _switch_to_egl():
                    raise _context_error(err) from err
                try:
                    self._renderer = mujoco.Renderer(
                        model, self.height, self.width, self.max_geom
                    )
                except Exception as err2:
                    raise _context_error(err2) from err2
            flags = self._renderer.scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
            flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.shadows
        return self._renderer

    def render(
        self,
        data: mujoco.MjData,
        mode: str = "rgb_array",
        overlay: dict[str, Any] | None = None,
        caption: Sequence[str] | None = None,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """One frame of ``data``.

        Args:
            data: the state (positions computed: after ``mj_forward``, ``mj_kinematics`` or a
                step).
            mode: ``"rgb_array"`` -> (H, W, 3) uint8; ``"depth_array"`` -> (H, W) float32 metres;
                ``"rgbd_tuple"`` -> both.
            overlay: what ``Impedance2REnv.overlay_state`` returns; None draws no overlay.
                Overlays appear in RGB only (depth shows the physical scene).
            caption: text lines drawn on the RGB image's top-left corner.
        """
        if mode not in ("rgb_array", "depth_array", "rgbd_tuple"):
            raise ValueError(f"unknown render mode {mode!r}")
        r = self.renderer
        rgb = depth = None
        if mode in ("rgb_array", "rgbd_tuple"):
            r.update_scene(data, self.camera)
            if overlay is not None:
                self.add_overlays(r.scene, overlay)
            rgb = r.render()
            if caption:
                rgb = draw_caption(rgb, caption)
        if mode in ("depth_array", "rgbd_tuple"):
            r.update_scene(data, self.camera)
            r.enable_depth_rendering()
            try:
                depth = r.render()
            finally:
                r.disable_depth_rendering()
        if mode == "rgb_array":
            return rgb
        if mode == "depth_array":
            return depth
        return rgb, depth

    def add_overlays(self, scene: mujoco.MjvScene, overlay: dict[str, Any]) -> None:
        """Appends the overlay geoms for ``overlay`` to ``scene`` (skips what does not fit)."""
        z = OVERLAY_Z
        trail = overlay.get("trail") or ()
        for p, q in itertools.pairwise(trail):
            _segment(scene, (p[0], p[1], z), (q[0], q[1], z), 0.008, TRAIL_RGBA)
        a, b, c = self._path  # thin, just in front of the trail
        _segment(scene, a, b, 0.004, PATH_RGBA)
        _segment(scene, b, c, 0.004, PATH_RGBA)
        for p in self._path:
            _sphere(scene, p, 0.014, PATH_RGBA)
        x_d = overlay["x_d"]
        _sphere(scene, (x_d[0], x_d[1], z), 0.018, TARGET_RGBA)
        tip = np.array([overlay["tip"][0], overlay["tip"][1], z])
        contact = tip + self.scenario.tip_radius * self._normal
        fn = float(overlay.get("fn", 0.0))
        if fn > 0.5:
            _arrow(scene, contact, contact - FORCE_SCALE * fn * self._normal, 0.03, FORCE_RGBA)
        f_d = float(overlay.get("f_d", 0.0))
        if f_d > 0.5:  # a thin arrow drawn over the measured one: where Fn should end
            front = contact + np.array([0.0, 0.0, 0.04])
            _arrow(scene, front, front - FORCE_SCALE * f_d * self._normal, 0.012,
                   FORCE_TARGET_RGBA)

    def close(self) -> None:
        """Frees the OpenGL context (a later frame creates a new one)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _switch_to_egl() -> bool:
    """Points mujoco's Renderer at EGL when mujoco was imported before ``envs`` without a backend.

    MuJoCo picks its backend when first imported; with ``MUJOCO_GL`` unset it picks GLFW, which
    needs a display. On a display-less Linux this switches to EGL once; False if not applicable.
    """
    if not sys.platform.startswith("linux") or os.environ.get("DISPLAY") or os.environ.get(
        "WAYLAND_DISPLAY"
    ):
        return False
    try:
        from mujoco.rendering.classic import gl_context

        if getattr(gl_context, "_MUJOCO_GL", None) not in ("", "glfw"):
            return False
        from mujoco.egl import GLContext
    except Exception:  # another mujoco layout, or no EGL: keep the original error
        return False
    gl_context.GLContext = GLContext
    gl_context._MUJOCO_GL = "egl"
    return True


def _context_error(err: Exception) -> RuntimeError:
    backend = os.environ.get("MUJOCO_GL", "(unset)")
    return RuntimeError(
        f"cannot create an offscreen OpenGL context (MUJOCO_GL={backend}): {err} "
        "Set MUJOCO_GL=egl (or osmesa, which needs libOSMesa) before mujoco is first imported; "
        "`import envs` before mujoco does it when no display is present."
    )


def _free_camera(model: mujoco.MjModel, config: dict[str, Any]) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    for key, value in config.items():
        if isinstance(getattr(cam, key), np.ndarray):
            getattr(cam, key)[:] = value
        else:
            setattr(cam, key, value)
    return cam


def _next_geom(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return geom


def _segment(scene: mujoco.MjvScene, p: Sequence[float], q: Sequence[float], width: float,
             rgba: Sequence[float]) -> None:
    geom = _next_geom(scene)
    if geom is None:
        return
    mujoco.mjv_initGeom(geom, _CAPSULE, np.zeros(3), np.zeros(3), _EYE, np.asarray(rgba, float))
    mujoco.mjv_connector(geom, _CAPSULE, width, np.asarray(p, float), np.asarray(q, float))


def _arrow(scene: mujoco.MjvScene, p: np.ndarray, q: np.ndarray, width: float,
           rgba: Sequence[float]) -> None:
    geom = _next_geom(scene)
    if geom is None:
        return
    mujoco.mjv_initGeom(geom, _ARROW, np.zeros(3), np.zeros(3), _EYE, np.asarray(rgba, float))
    # MuJoCo draws an arrow of size[2] = L as L / 2 long (its mesh spans half the size), so aim
    # the connector twice as far for the arrow to end at q.
    mujoco.mjv_connector(geom, _ARROW, width, p, p + 2.0 * (q - p))


def _sphere(scene: mujoco.MjvScene, p: Sequence[float], radius: float,
            rgba: Sequence[float]) -> None:
    geom = _next_geom(scene)
    if geom is None:
        return
    mujoco.mjv_initGeom(geom, _SPHERE, np.array([radius, radius, radius]),
                        np.asarray(p, float), _EYE, np.asarray(rgba, float))


@functools.lru_cache(maxsize=8)
def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: a fixed bitmap font
        return ImageFont.load_default()


def draw_caption(frame: np.ndarray, lines: Sequence[str], *, size: int | None = None) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 with ``lines`` written top-left on a translucent box (a copy)."""
    from PIL import Image, ImageDraw

    h = frame.shape[0]
    size = size or max(10, h // 28)
    image = Image.fromarray(frame).convert("RGBA")
    layer = Image.new("RGBA", image.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)
    font = _font(size)
    text = "\n".join(lines)
    pad = max(3, size // 3)
    box = draw.multiline_textbbox((pad, pad), text, font=font, spacing=size // 4)
    draw.rectangle((0, 0, box[2] + pad, box[3] + pad), fill=(255, 255, 255, 190))
    draw.multiline_text((pad, pad), text, font=font, fill=(20, 20, 20, 255), spacing=size // 4)
    return np.asarray(Image.alpha_composite(image, layer).convert("RGB"))
