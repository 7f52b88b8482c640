"""MP4 recording of an episode and the ``experiments.paper.video`` command."""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np
import pytest

from controllers import PAPER_OPTIMUM
from controllers.exceptions import InvalidParameterError
from envs.video import frame_steps, record_episode
from experiments.paper import video as paper_video


def decode(path) -> list[np.ndarray]:
    """All frames of a video. (mediapy.read_video passes -vsync, which ffmpeg >= 7 rejects.)"""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]


def test_frame_schedule_is_real_time():
    assert len(frame_steps(12000, 0.001, 30)) == 360
    assert frame_steps(500, 0.001, 20) == list(range(0, 500, 50))
    assert frame_steps(100, 0.001, 1000) == list(range(100))


def test_short_episode_decodes_to_expected_frames(tmp_path):
    path = record_episode(
        PAPER_OPTIMUM, tmp_path / "sub" / "short.mp4", width=160, height=120, fps=20, duration=0.3
    )
    assert path.is_file() and path.is_absolute()
    frames = decode(path)
    assert len(frames) == len(frame_steps(300, 0.001, 20)) == 6
    assert frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 10


@pytest.mark.parametrize(
    "kwargs",
    [{"width": 161}, {"height": 8}, {"fps": 0}, {"fps": 5000}, {"duration": -1.0}],
)
def test_record_rejects_bad_settings(kwargs, tmp_path):
    with pytest.raises(InvalidParameterError):
        record_episode(PAPER_OPTIMUM, tmp_path / "x.mp4", **kwargs)


def test_record_rejects_gains_the_action_box_cannot_hold(tmp_path):
    with pytest.raises(InvalidParameterError):
        record_episode((40.0, 1.0, 0.0), tmp_path / "x.mp4", duration=0.01)


def test_cli_writes_and_prints_the_path(tmp_path, capsys):
    out = tmp_path / "cli.mp4"
    code = paper_video.main(
        [
            "--gains",
            "25",
            "3",
            "0",
            "--out",
            str(out),
            "--width",
            "96",
            "--height",
            "64",
            "--fps",
            "10",
            "--duration",
            "0.2",
            "--action-mode",
            "offset",
            "--feedforward",
            "bias",
        ]
    )
    assert code == 0 and out.is_file()
    assert capsys.readouterr().out.strip() == str(out.resolve())
    assert len(decode(out)) == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["--gains", "40", "1", "0"],  # outside the gains action box
        ["--gains", "1", "nan", "0"],
        ["--gains", "1", "-1", "0", "--action-mode", "offset"],
        ["--width", "101"],
        ["--fps", "-3"],
        ["--fps", "2000"],
        ["--action-mode", "velocity"],
        ["--feedforward", "none"],
    ],
)
def test_cli_rejects_bad_arguments(argv, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        paper_video.main([*argv, "--out", str(tmp_path / "x.mp4")])
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err


def test_cli_rejects_other_suffix(tmp_path):
    with pytest.raises(SystemExit) as exc:
        paper_video.main(["--out", str(tmp_path / "x.gif")])
    assert exc.value.code == 2


def test_gymnasium_record_video_writes_the_episode(tmp_path):
    """Gymnasium's RecordVideo on the env: one short episode. RecordVideo needs moviepy, which
    the ``video`` extra installs (and ``test`` with it)."""
    import gymnasium as gym

    from envs import ENV_ID, Scenario
    from envs.impedance2r_env import gains_to_action
    from envs.registration import episode_steps

    short = Scenario().replace(t_contact=0.2, t_push=0.1, t_slide=0.1)
    steps = episode_steps(short)
    env = gym.make(
        ENV_ID,
        scenario=short,
        render_mode="rgb_array",
        width=64,
        height=48,
        max_episode_steps=steps,
    )
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda i: True)
    env.reset(seed=0)
    action, done, n = gains_to_action(PAPER_OPTIMUM), False, 0
    while not done:
        _, _, term, trunc, _ = env.step(action)
        done, n = term or trunc, n + 1
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    frames = decode(video)
    assert n == steps and len(frames) == steps + 1  # the reset frame and one per step
    assert frames[0].shape == (48, 64, 3) and frames[-1].std() > 10
    assert not np.array_equal(frames[0], frames[-1])  # the arm moved
