"""Rendering of Impedance2R: frames through Gymnasium's MuJoCo viewers, overlays, captions.

``render_frame`` is the body of ``Impedance2REnv.render``: it creates the renderer on demand,
checks the camera and the display, queues the overlays and converts depth to metres.

The env renders through Gymnasium's ``MujocoRenderer`` (``gymnasium.envs.mujoco``); its viewers
draw every marker queued with ``viewer.add_marker(**marker)`` into the scene after
``mjv_updateScene``, for one frame. ``overlay_markers`` returns those markers: the desired path
A -> B -> C, the desired point x_d, the tip trail and two arrows at the contact point, the
measured contact force Fn (thick, red) and the target F_d (thin, green, drawn over it), both the
wall's push on the tip (along -n), ``FORCE_SCALE`` m/N. ``draw_caption`` writes text lines onto
a frame with Pillow.

Headless use needs ``MUJOCO_GL=egl`` (set by ``import envs`` when no display exists) or
``MUJOCO_GL=osmesa``.
"""

from __future__ import annotations

import functools
import itertools
import warnings
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import mujoco
import numpy as np
from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

from controllers.exceptions import InvalidParameterError, UnknownNameError
from envs.scenario import PHASES, Scenario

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
_LINE = mujoco.mjtGeom.mjGEOM_LINE
#: Width of the trail's line segments [pixels].
TRAIL_WIDTH_PX = 3.0
_SCRATCH = mujoco.MjvGeom()  # mjv_connector writes here; markers copy size, pos and mat out


def overlay_state(
    scenario: Scenario,
    step: int,
    tip: Sequence[float],
    offset: Sequence[float],
    fn: float,
    trail: Trail,
    time: float,
    gains: np.ndarray,
) -> dict[str, Any]:
    """What the overlays draw at physics step ``step``: tip, x_d (shifted by ``offset``), Fn,
    F_d, the trail and the law's parameters."""
    ref = scenario.reference()
    row = min(step, ref.n - 1)
    x_d = (ref.x[row] + np.asarray(offset, dtype=float)).tolist()
    return {
        "tip": [float(tip[0]), float(tip[1])],
        "x_d": x_d,
        "fn": float(fn),
        "f_d": float(ref.force[row]),
        "trail": list(trail),
        "time": float(time),
        "gains": gains,
        "phase": PHASES[int(scenario.phase(step * scenario.timestep))],
    }


#: Trail points closer than this to the last one are not stored [m^2] (at the episode's start).
TRAIL_SPACING2 = 1e-5
#: At most this many trail points are kept, so a frame draws at most this many - 1 segments
#: whatever the episode's length (a frame's cost must not grow over an episode).
TRAIL_MAX_POINTS = 128


class Trail:
    """The tip's path drawn by the overlays: bounded, the whole episode at a coarser grain.

    A point is kept when the tip moved more than ``sqrt(spacing2)`` from the last one. When
    ``max_points`` are reached every other point is dropped and the spacing doubles, so the
    trail still spans the episode from its start but never holds more than ``max_points``.
    """

    def __init__(self, max_points: int = TRAIL_MAX_POINTS, spacing2: float = TRAIL_SPACING2):
        if max_points < 3:
            raise InvalidParameterError("max_points", max_points, "an int >= 3")
        self.max_points = int(max_points)
        self.base_spacing2 = float(spacing2)
        self.spacing2 = self.base_spacing2
        self.points: list[tuple[float, float]] = []

    def add(self, tip: Sequence[float]) -> None:
        """Appends the tip if it moved more than the current spacing since the last point."""
        x0, x1 = float(tip[0]), float(tip[1])
        if self.points:
            last = self.points[-1]
            if (x0 - last[0]) ** 2 + (x1 - last[1]) ** 2 <= self.spacing2:
                return
        self.points.append((x0, x1))
        if len(self.points) > self.max_points:  # keep the first and the last point
            last = [] if len(self.points) % 2 else self.points[-1:]
            self.points = self.points[::2] + last
            self.spacing2 *= 4.0  # twice the distance between the points kept

    def clear(self) -> None:
        """Empties the trail (a new episode) and restores the starting spacing."""
        self.points.clear()
        self.spacing2 = self.base_spacing2

    def __iter__(self):
        return iter(self.points)

    def __len__(self) -> int:
        return len(self.points)


class RenderedEnv(Protocol):
    """What ``render_frame`` reads of an env (``Impedance2REnv`` has it)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    scenario: Scenario
    mujoco_renderer: MujocoRenderer | None
    render_mode: str | None
    default_camera_config: dict[str, Any]
    width: int
    height: int
    max_geom: int
    camera_id: int | None
    camera_name: str | None
    overlays: bool

    def overlay_state(self) -> dict[str, Any]: ...


def render_frame(
    env: RenderedEnv, mujoco_env_render: Callable[[], Any]
) -> np.ndarray | tuple[np.ndarray, np.ndarray] | None:
    """One frame of ``env`` in its ``render_mode`` (``MujocoEnv.render`` draws it).

    Raises:
        UnknownNameError, InvalidParameterError: for a camera the model lacks.
        RuntimeError: for ``"human"`` without a display (glfw would abort the process).
    """
    if env.mujoco_renderer is None:  # closed: a new renderer, as MujocoEnv.__init__ makes
        env.mujoco_renderer = MujocoRenderer(
            env.model,
            env.data,
            env.default_camera_config,
            env.width,
            env.height,
            env.max_geom,
            env.camera_id,
            env.camera_name,
        )
    check_camera(env.model, env.camera_name, env.camera_id, env.mujoco_renderer.camera_id)
    if env.render_mode == "human" and env.mujoco_renderer.viewer is None:
        check_display()
    viewer = env.mujoco_renderer._get_viewer(env.render_mode)  # created on the first frame
    # Gymnasium makes a viewer's context current only when one env holds several; several envs
    # of one process each hold their own, so select it before every frame.
    viewer.make_context_current()
    flags = viewer.scn.flags
    flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # ~5x faster on a CPU renderer (llvmpipe)
    flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    if env.overlays and env.render_mode != "depth_array":
        room = viewer.scn.maxgeom - env.model.ngeom - env.model.nsite - 16
        for marker in overlay_markers(env.scenario, env.overlay_state(), room):
            viewer.add_marker(**marker)
    frame = mujoco_env_render()
    if env.render_mode == "depth_array":
        return depth_in_metres(env.model, viewer, frame)
    if env.render_mode == "rgbd_tuple":
        return frame[0], depth_in_metres(env.model, viewer, frame[1])
    return frame


def check_camera(
    model: mujoco.MjModel, camera_name: str | None, camera_id: int | None, resolved_id: int
) -> None:
    """Raises for a camera the model lacks (``MujocoRenderer`` would fall back silently)."""
    names = tuple(model.camera(i).name for i in range(model.ncam))
    if camera_name is not None and resolved_id < 0:
        raise UnknownNameError("camera", str(camera_name), names)
    if camera_id is not None and not -1 <= camera_id < model.ncam:
        raise InvalidParameterError("camera_id", camera_id, f"in [-1, {model.ncam})")


def check_display() -> None:
    """Raises RuntimeError when glfw cannot start (no display), before a window is attempted."""
    import glfw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # glfw warns with its error message; ours says more
        try:
            ok = glfw.init()
        except glfw.GLFWError:
            ok = False
    if not ok:
        raise RuntimeError(
            "render_mode='human' needs a display: glfw could not initialise (no DISPLAY or "
            "WAYLAND_DISPLAY?); render offscreen with render_mode='rgb_array' instead."
        )


def depth_in_metres(model: mujoco.MjModel, viewer: Any, depth: np.ndarray) -> np.ndarray:
    """A viewer's depth buffer as distances [m], as ``mujoco.Renderer`` returns them."""
    extent = model.stat.extent
    near, far = model.vis.map.znear * extent, model.vis.map.zfar * extent
    z = depth.astype(np.float64)  # in [0, 1]
    if viewer.con.readDepthMap == mujoco.mjtDepthMap.mjDEPTH_ZERONEAR:
        z = 1.0 - z  # as mjDEPTH_ZEROFAR: 1 at the near plane, 0 at the far plane
    if viewer.scn.camera[0].orthographic:
        return (far - z * (far - near)).astype(np.float32)
    return (far * near / (z * (far - near) + near)).astype(np.float32)


def overlay_markers(
    scenario: Scenario, overlay: dict[str, Any], max_markers: int | None = None
) -> list[dict[str, Any]]:
    """The viewer markers (``add_marker`` keyword dicts) of the overlays of one frame.

    Args:
        scenario: the task whose path and wall normal are drawn.
        overlay: what ``Impedance2REnv.overlay_state`` returns.
        max_markers: room left in the viewer's scene; the oldest trail segments are dropped
            first when the overlays do not fit (None: no limit).
    """
    z = OVERLAY_Z
    fixed = list(_path_markers(scenario))
    x_d = overlay["x_d"]
    fixed.append(_sphere((x_d[0], x_d[1], z), 0.018, TARGET_RGBA))
    normal = np.array([*scenario.normal, 0.0])
    tip = np.array([overlay["tip"][0], overlay["tip"][1], z])
    contact = tip + scenario.tip_radius * normal
    fn = float(overlay.get("fn", 0.0))
    if fn > 0.5:
        fixed.append(_arrow(contact, contact - FORCE_SCALE * fn * normal, 0.03, FORCE_RGBA))
    f_d = float(overlay.get("f_d", 0.0))
    if f_d > 0.5:  # a thin arrow drawn over the measured one: where Fn should end
        front = contact + np.array([0.0, 0.0, 0.04])
        fixed.append(_arrow(front, front - FORCE_SCALE * f_d * normal, 0.012, FORCE_TARGET_RGBA))

    trail = list(overlay.get("trail") or ())
    if max_markers is not None:
        room = max(max_markers - len(fixed), 0)
        trail = trail[-(room + 1) :] if room else []
        fixed = fixed[: max(max_markers, 0)]
    return [*(_trail_segment(p, q) for p, q in itertools.pairwise(trail)), *fixed]


@functools.lru_cache(maxsize=8)
def _path_markers(scenario: Scenario) -> tuple[dict[str, Any], ...]:
    """The desired path A -> B -> C, thin, just in front of the trail."""
    a, b, c = (
        np.append(p, OVERLAY_Z + 0.01)
        for p in (scenario.point_a, scenario.point_b, scenario.point_c)
    )
    return (
        _connector(_CAPSULE, 0.004, a, b, PATH_RGBA),
        _connector(_CAPSULE, 0.004, b, c, PATH_RGBA),
        *(_sphere(p, 0.014, PATH_RGBA) for p in (a, b, c)),
    )


@functools.lru_cache(maxsize=4096)  # the trail grows at its end: old segments are reused
def _trail_segment(p: tuple[float, float], q: tuple[float, float]) -> dict[str, Any]:
    # A line, not a capsule: a CPU renderer (llvmpipe) spends ~1 ms per translucent capsule
    # and about nothing per line, so a long trail would slow every frame down.
    z = OVERLAY_Z
    return _connector(_LINE, TRAIL_WIDTH_PX, (p[0], p[1], z), (q[0], q[1], z), TRAIL_RGBA)


def _connector(
    kind: int, width: float, p: Sequence[float], q: Sequence[float], rgba: Sequence[float]
) -> dict[str, Any]:
    """A capsule or arrow marker from p to q (its pose computed by ``mjv_connector``)."""
    mujoco.mjv_connector(_SCRATCH, kind, width, np.asarray(p, float), np.asarray(q, float))
    size = _SCRATCH.size.copy()
    if kind == _CAPSULE:  # mjv_initGeom reads a capsule's size as (radius, half-length)
        size[1] = size[2]
    return {
        "type": kind,
        "size": size,
        "pos": _SCRATCH.pos.copy(),
        "mat": _SCRATCH.mat.reshape(-1).copy(),
        "rgba": np.asarray(rgba, float),
    }


def _arrow(p: np.ndarray, q: np.ndarray, width: float, rgba: Sequence[float]) -> dict[str, Any]:
    # MuJoCo draws an arrow of size[2] = L as L / 2 long (its mesh spans half the size), so aim
    # the connector twice as far for the arrow to end at q.
    return _connector(_ARROW, width, p, p + 2.0 * (q - p), rgba)


def _sphere(p: Sequence[float], radius: float, rgba: Sequence[float]) -> dict[str, Any]:
    return {
        "type": _SPHERE,
        "size": np.array([radius, radius, radius]),
        "pos": np.asarray(p, float),
        "rgba": np.asarray(rgba, float),
    }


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
