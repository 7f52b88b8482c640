"""Where the native vector env's time goes at N envs, against the physics limit, in one run.

    python benchmarks/env_step_costs.py [--n 64] [--rounds 5] [--json FILE] [--readme]
    python benchmarks/env_step_costs.py --markdown FILE [--readme]

Microseconds per vector step (N envs x frame_skip physics steps), each the best of
``--rounds`` interleaved rounds, on ``wide`` (``env_speed.py``'s task and motions):

- ``limit``: ``env_speed.py``'s physics limit, whole controlled episodes replayed open loop by
  ``mujoco.rollout`` (the law's plugin inert);
- ``batch_open_loop``: the same controls fed frame by frame to a persistent
  ``mujoco.batch.Batch`` of the same model (law inert), ``rollout(frame_skip)`` recording
  sensordata and time, as the env's engine does: the engine's own cost per call;
- ``env_rollout``: the native vector env's rollout call alone (``EnvCore._rollout``: the law
  running, its kinematics after each frame), timed inside a full run of whole episodes with
  random actions;
- ``env_step``: that run's whole ``step`` (Python, the compiled frame, infos, observations,
  episode metrics, resets).

``env_step - env_rollout`` is the env's own work outside the engine; ``env_rollout -
batch_open_loop`` is the law's. The ratio ``limit / env_step`` is ``env_speed.py``'s
native / limit for this run.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import mujoco.batch
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import env_speed  # the sibling script: its task, motions and limit
from readme_blocks import replace_block  # the sibling module

from envs.vector_env import default_threads

README = Path(__file__).resolve().parent / "README.md"
BEGIN, END = "<!-- env-step-costs:begin -->", "<!-- env-step-costs:end -->"
KINDS = ("limit", "batch_open_loop", "env_rollout", "env_step")


def batch_open_loop(motion: env_speed.Motion, n: int, threads: int) -> float:
    """Seconds per vector step: the motions' controls through a persistent Batch, a frame a call."""
    m, fs = motion.model, motion.frame_skip
    data = mujoco.MjData(m)
    mujoco.mj_setState(m, data, motion.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    b = mujoco.batch.Batch(m, nsim=n, nthread=threads, persistent=True)
    for field in ("qpos", "qvel", "time", "plugin_state"):
        b.bind(field)[:] = getattr(data, field)
    ctrl = np.ascontiguousarray(motion.ctrl[:n])
    nstep = ctrl.shape[1] // fs * fs
    out = {"sensordata": np.empty((n, fs, m.nsensordata)), mujoco.mjtState.mjSTATE_TIME: None}
    out[mujoco.mjtState.mjSTATE_TIME] = np.empty((n, fs, 1))
    record = ("sensordata", mujoco.mjtState.mjSTATE_TIME)
    start = time.perf_counter()
    for c in range(0, nstep, fs):
        b.rollout(fs, control=ctrl[:, c : c + fs], record=record, out=out)
    return (time.perf_counter() - start) / (nstep // fs)


def env_run(n: int, episode: int) -> tuple[float, float]:
    """Seconds per vector step of the native env over one whole episode (from a reset, random
    actions, the last call autoresets every env), and of its rollout calls alone."""
    env = gym.make_vec(
        env_speed.IMPEDANCE, num_envs=n, vectorization_mode="vector_entry_point", task="wide"
    )
    try:
        env.action_space.seed(0)
        actions = [env.action_space.sample() for _ in range(64)]
        env.reset(seed=0)
        for k in range(5):
            env.step(actions[k])
        env.reset(seed=0)
        core = env.unwrapped._core
        inner, spent = core._rollout, [0.0]

        def timed(*args: object, **kwargs: object) -> object:
            t = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                spent[0] += time.perf_counter() - t

        core._rollout = timed
        start = time.perf_counter()
        for k in range(episode + 1):
            env.step(actions[k % len(actions)])
        total = time.perf_counter() - start
        return total / episode, spent[0] / episode  # the last call resets: no rollout
    finally:
        env.close()


def measure(args: argparse.Namespace, command: str) -> dict:
    threads = default_threads()
    motion = env_speed.limit_motion("wide", args.n, threads)
    episode = motion.ctrl.shape[1] // motion.frame_skip
    best = dict.fromkeys(KINDS, float("inf"))
    for _ in range(args.rounds):
        limit = args.n / env_speed.time_limit(motion, args.n, 1.0, threads)
        best["limit"] = min(best["limit"], limit)
        best["batch_open_loop"] = min(
            best["batch_open_loop"], batch_open_loop(motion, args.n, threads)
        )
        step, rollout = env_run(args.n, episode)
        best["env_step"] = min(best["env_step"], step)
        best["env_rollout"] = min(best["env_rollout"], rollout)
    us = {k: v * 1e6 for k, v in best.items()}
    return {
        "command": command,
        "header": (
            f"python {platform.python_version()}, mujoco {mujoco.__version__}, "
            f"{platform.machine()}, {threads} threads, task wide, N = {args.n}, "
            f"best of {args.rounds} rounds"
        ),
        "n": args.n,
        "rounds": args.rounds,
        "us_per_vector_step": us,
    }


def printed(record: dict) -> str:
    us = record["us_per_vector_step"]
    lines = [record["header"], f"{'what':18s} {'us per vector step':>20s} {'/ limit':>8s}"]
    for kind in KINDS:
        lines.append(f"{kind:18s} {us[kind]:20.1f} {us[kind] / us['limit']:8.2f}")
    lines.append(
        f"the env's own work outside the engine (env_step - env_rollout): "
        f"{us['env_step'] - us['env_rollout']:.1f} us; the law and its kinematics "
        f"(env_rollout - batch_open_loop): {us['env_rollout'] - us['batch_open_loop']:.1f} us; "
        f"limit / env_step = {us['limit'] / us['env_step']:.2f}"
    )
    return "\n".join(lines)


def markdown(record: dict) -> str:
    return "\n".join(
        ["Command:", "", "```", record["command"], "```", "", "```", printed(record), "```"]
    )


def with_section(readme: str, record: dict) -> str:
    """``readme`` with its generated block replaced by ``markdown(record)``."""
    return replace_block(readme, BEGIN, END, markdown(record))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=env_speed.TARGET_N, help="envs (N)")
    p.add_argument("--rounds", type=int, default=5, help="interleaved rounds (best kept)")
    p.add_argument("--json", type=Path, default=None, help="write the record here")
    p.add_argument("--markdown", type=Path, default=None, help="print a record's README block")
    p.add_argument("--readme", action="store_true", help="write the block into the README")
    args = p.parse_args(argv)
    if args.markdown is not None:
        record = json.loads(args.markdown.read_text())
    else:
        if args.n < 1 or args.rounds < 1:
            p.error("--n and --rounds must be >= 1")
        command = "python benchmarks/env_step_costs.py " + " ".join(
            sys.argv[1:] if argv is None else argv
        )
        record = measure(args, command.strip())
        if args.json is not None:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(record, indent=1) + "\n")
    print(printed(record))
    if args.readme:
        README.write_text(with_section(README.read_text(), record))
        print(f"wrote {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
