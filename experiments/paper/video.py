"""Render one Impedance2R episode to MP4, headless.

    python -m experiments.paper.video --gains 25.1 2.42 0.54 --out best.mp4
        [--width 640] [--height 480] [--fps 30] [--action-mode gains|offset|torque]
        [--feedforward gravity|bias|computed_torque|desired] [--duration S] [--camera NAME]
        [--no-caption]

Prints the path of the video. Bad arguments exit with status 2 and a message saying what is
allowed; a failure while rendering exits with status 1.
"""

from __future__ import annotations

import argparse
import math
import sys

import envs  # noqa: F401  (first: picks a headless OpenGL backend before mujoco loads)
from controllers.exceptions import Impedance2RError
from controllers.feedforward import FEEDFORWARD_MODES
from controllers.gains import GAIN_NAMES
from controllers.paper import GAIN_BOUNDS, PAPER_OPTIMUM
from envs.impedance2r_env import ACTION_MODES
from envs.video import MAX_SIZE, record_episode


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def _size(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 16 <= value <= MAX_SIZE or value % 2:
        raise argparse.ArgumentTypeError(
            f"{value} must be an even number of pixels in [16, {MAX_SIZE}] (H.264)"
        )
    return value


def _positive(text: str) -> float:
    value = _finite(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m experiments.paper.video``."""
    p = argparse.ArgumentParser(
        prog="python -m experiments.paper.video",
        description="Render one Impedance2R episode to an MP4 (real time, headless).",
    )
    p.add_argument(
        "--gains",
        nargs=3,
        type=_finite,
        metavar=("K", "B", "I"),
        default=PAPER_OPTIMUM.as_array().tolist(),
        help="impedance gains k [N/m], b [N s/m], i [N/(m s)] (default: the paper's optimum)",
    )
    p.add_argument("--out", required=True, help="output file, ending in .mp4")
    p.add_argument("--width", type=_size, default=640, help="frame width [px] (default 640)")
    p.add_argument("--height", type=_size, default=480, help="frame height [px] (default 480)")
    p.add_argument(
        "--fps",
        type=_positive,
        default=30.0,
        help="frames per second of simulated time (default 30)",
    )
    p.add_argument(
        "--action-mode",
        choices=ACTION_MODES,
        default="gains",
        help="gains: hold the gains; offset: fixed gains, zero offset; torque: feedforward only",
    )
    p.add_argument(
        "--feedforward",
        choices=FEEDFORWARD_MODES,
        default="gravity",
        help="tau_ff mode (default gravity)",
    )
    p.add_argument(
        "--duration",
        type=_positive,
        default=None,
        help="record only the first S seconds (default: the whole episode)",
    )
    p.add_argument("--camera", default="side", help="camera of the model (default side)")
    p.add_argument("--no-caption", action="store_true", help="no text on the frames")
    return p


def main(argv: list[str] | None = None) -> int:
    """Parses ``argv``, records the video and prints its path; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.out.lower().endswith(".mp4"):
        parser.error(f"--out {args.out!r} must end in .mp4")
    for name, value in zip(GAIN_NAMES, args.gains, strict=True):
        if value < 0:
            parser.error(f"--gains: {name}={value} must be >= 0")
    if args.action_mode == "gains":
        for name, value, (lo, hi) in zip(GAIN_NAMES, args.gains, GAIN_BOUNDS, strict=True):
            if not lo <= value <= hi:
                parser.error(
                    f"--gains: {name}={value} is outside [{lo}, {hi}], which the 'gains' action "
                    "mode cannot select; use --action-mode offset for any gains >= 0"
                )
    if args.fps > 1000.0:
        parser.error(f"--fps {args.fps} exceeds the 1000 Hz physics rate")
    try:
        path = record_episode(
            tuple(args.gains),
            args.out,
            feedforward=args.feedforward,
            action_mode=args.action_mode,
            width=args.width,
            height=args.height,
            fps=args.fps,
            duration=args.duration,
            camera_name=args.camera,
            caption=not args.no_caption,
        )
    except (Impedance2RError, ValueError) as err:
        parser.error(str(err))
    except RuntimeError as err:  # no OpenGL context, ffmpeg failure
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
