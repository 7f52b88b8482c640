"""Recording an Impedance2R episode to MP4 (mediapy + the ffmpeg of imageio-ffmpeg), headless.

    from envs.video import record_episode
    record_episode((25.1, 2.42, 0.54), "best.mp4")

The video is real time: frame j shows the state after round(j / (fps dt)) physics steps, for
every j whose step lies inside the episode, so a 12 s episode at 30 fps has 360 frames. Each frame
carries the overlays of ``envs.rendering`` and a caption with the time, the phase, Fn and F_d and
the gains in force.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from controllers.exceptions import InvalidParameterError
from controllers.gains import ImpedanceGains
from controllers.paper import PAPER_OPTIMUM
from envs.scenario import Scenario, scenario_or_default

#: Largest frame side accepted [px].
MAX_SIZE = 4096


def configure_ffmpeg() -> str:
    """Points mediapy at imageio-ffmpeg's bundled ffmpeg (none is needed on PATH); returns it."""
    import imageio_ffmpeg
    import mediapy

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    mediapy.set_ffmpeg(exe)
    return exe


def frame_steps(n_physics_steps: int, timestep: float, fps: float) -> list[int]:
    """Physics-step counts at which frames are taken: round(j / (fps timestep)) < n, j = 0, 1, ...

    Frame 0 is the initial state; the count of frames is ``len(frame_steps(...))``.
    """
    per_frame = 1.0 / (fps * timestep)
    n_frames = math.ceil(n_physics_steps / per_frame - 1e-9)
    steps = [round(j * per_frame) for j in range(n_frames + 1)]
    return [k for k in steps if k < n_physics_steps]


def caption_lines(overlay: dict[str, Any], action_mode: str) -> list[str]:
    """The caption of a frame: time and phase, Fn and F_d, the gains (or the action)."""
    lines = [
        f"t = {overlay['time']:5.2f} s   {overlay['phase']}",
        f"Fn = {overlay['fn']:5.1f} N   F_d = {overlay['f_d']:4.1f} N",
    ]
    if action_mode == "torque":
        lines.append("torque mode (feedforward + action)")
    else:
        g = np.asarray(overlay["gains"], dtype=float)
        if g.shape == (3,):  # the paper's law: (k, b, i)
            lines.append(f"k = {g[0]:.2f}  b = {g[1]:.3f}  i = {g[2]:.3f}")
        else:
            lines.append("params = " + " ".join(f"{v:.3g}" for v in g.tolist()))
    return lines


def _check_size(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidParameterError(name, value, f"an even integer in [16, {MAX_SIZE}] px")
    if not 16 <= value <= MAX_SIZE or value % 2:
        raise InvalidParameterError(
            name, value, f"an even integer in [16, {MAX_SIZE}] px (H.264 needs even sizes)"
        )
    return int(value)


def record_episode(
    gains: ImpedanceGains | tuple[float, float, float] | np.ndarray = PAPER_OPTIMUM,
    path: str | Path = "episode.mp4",
    *,
    scenario: Scenario | None = None,
    feedforward: str = "gravity",
    action_mode: str = "gains",
    width: int = 640,
    height: int = 480,
    fps: float = 30.0,
    duration: float | None = None,
    camera_name: str | None = "side",
    caption: bool = True,
    policy: Callable[[np.ndarray], np.ndarray] | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> Path:
    """Runs one episode of ``Impedance2R-v0`` and writes it to an MP4 at real-time speed.

    Args:
        gains: (k, b, i). ``"gains"`` mode holds them (they must lie in
            ``controllers.GAIN_BOUNDS``); ``"offset"`` mode uses them as the fixed gains with zero
            offset; ``"torque"`` mode ignores them (zero action: feedforward only).
        path: the output file (``.mp4``); parent folders are created.
        scenario: the task; the paper's when None.
        feedforward: one of ``controllers.FEEDFORWARD_MODES``.
        action_mode: the env's action mode.
        width, height: frame size [px], even.
        fps: frames per second of simulated (and played) time, at most 1 / timestep.
        duration: record only the first ``duration`` seconds; the whole scenario when None.
        camera_name: a camera of the model, or None for the env's free camera.
        caption: write time, Fn and the gains on each frame.
        policy: optional ``policy(observation) -> action`` called at every env step (one physics
            step each) instead of the constant action.
        env_kwargs: further ``Impedance2REnv`` arguments.

    Returns:
        The absolute path of the video.

    Raises:
        InvalidParameterError: for a bad size, fps, duration or gains outside the action box.
    """
    from envs.impedance2r_env import Impedance2REnv, gains_to_action

    width, height = _check_size(width, "width"), _check_size(height, "height")
    scenario = scenario_or_default(scenario)
    try:
        fps = float(fps)
    except (TypeError, ValueError):
        raise InvalidParameterError("fps", fps, "a number of frames per second") from None
    if not (math.isfinite(fps) and 0 < fps <= 1.0 / scenario.timestep):
        raise InvalidParameterError("fps", fps, f"in (0, {1.0 / scenario.timestep:g}]")
    n_phys = scenario.n_steps
    if duration is not None:
        if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
            raise InvalidParameterError("duration", duration, "None or a duration > 0 [s]")
        n_phys = min(n_phys, max(1, round(duration / scenario.timestep)))
    gains = gains if isinstance(gains, ImpedanceGains) else ImpedanceGains.from_array(gains)
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise InvalidParameterError("path", str(path), "a file name ending in .mp4")

    env = Impedance2REnv(
        scenario,
        action_mode=action_mode,
        frame_skip=1,
        feedforward=feedforward,
        fixed_gains=gains if action_mode == "offset" else None,  # the other modes have none
        render_mode="rgb_array",
        width=width,
        height=height,
        camera_name=camera_name,
        **(env_kwargs or {}),
    )
    if action_mode == "gains":
        action = gains_to_action(gains)
    else:
        action = np.zeros(env.action_space.shape)

    import mediapy

    configure_ffmpeg()
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = frame_steps(n_phys, scenario.timestep, fps)
    try:
        obs, _ = env.reset(seed=0)
        with mediapy.VideoWriter(path, shape=(height, width), fps=fps) as writer:
            for k in range(n_phys):
                if frames and k == frames[0]:
                    frames.pop(0)
                    writer.add_image(_frame(env, caption, action_mode))
                obs, _, terminated, _, _ = env.step(action if policy is None else policy(obs))
                if terminated:
                    break
    finally:
        env.close()
    return path.resolve()


def _frame(env: Any, caption: bool, action_mode: str) -> np.ndarray:
    image = env.render()
    if caption:
        from envs.rendering import draw_caption

        image = draw_caption(image, caption_lines(env.overlay_state(), action_mode))
    return image
