"""The overlays of Impedance2R as markers of Gymnasium's MuJoCo viewers, and frame captions.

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
_SCRATCH = mujoco.MjvGeom()  # mjv_connector writes here; markers copy size, pos and mat out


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
    z = OVERLAY_Z
    return _connector(_CAPSULE, 0.008, (p[0], p[1], z), (q[0], q[1], z), TRAIL_RGBA)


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
