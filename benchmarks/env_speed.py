"""Simulated steps per second of ``Impedance2R-v0`` against Gymnasium's ``Reacher-v5``.

    python benchmarks/env_speed.py [--seconds 3] [--repeats 3]

Both envs are built with ``gym.make`` (so with Gymnasium's default wrappers: PassiveEnvChecker,
OrderEnforcing, TimeLimit) and stepped with pre-sampled random actions, resetting at episode
ends; the timed runs of the envs are interleaved and the best of ``--repeats`` is kept.
Physics steps/s = env steps/s x frame_skip. Both are ``gymnasium.envs.mujoco.MujocoEnv``
subclasses; Impedance2R runs its impedance law in Python at every physics step (1 kHz, between
``mj_step1`` and ``mj_step2``); Reacher runs ``mj_step`` with ``nstep=frame_skip`` in C.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

import gymnasium as gym

import envs  # noqa: F401  (registers Impedance2R-v0)


class _Bench:
    """One env built with ``gym.make`` and stepped with pre-sampled random actions."""

    def __init__(self, env_id: str, **kwargs) -> None:
        self.env = gym.make(env_id, **kwargs)
        self.env.action_space.seed(0)
        self.actions = [self.env.action_space.sample() for _ in range(512)]
        self.frame_skip = self.env.unwrapped.frame_skip
        self.env.reset(seed=0)
        self.best = 0.0

    def run(self, seconds: float) -> None:
        """Steps for about ``seconds`` and keeps the best env steps/s seen."""
        env, steps, start = self.env, 0, time.perf_counter()
        while True:
            for a in self.actions:
                _, _, terminated, truncated, _ = env.step(a)
                if terminated or truncated:
                    env.reset()
            steps += len(self.actions)
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
        self.best = max(self.best, steps / elapsed)


def main(argv: list[str] | None = None) -> int:
    """Runs the comparison and prints a table and the ratio."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=3.0, help="length of one timed run [s]")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per env (best is kept)")
    args = p.parse_args(argv)
    if not args.seconds > 0 or args.repeats < 1:
        p.error("--seconds must be > 0 and --repeats >= 1")

    benches = {
        "Impedance2R-v0 (frame_skip 10, default)": _Bench("Impedance2R-v0"),
        "Impedance2R-v0 (frame_skip 2)": _Bench(
            "Impedance2R-v0", frame_skip=2, max_episode_steps=6000
        ),
        "Reacher-v5 (frame_skip 2, default)": _Bench("Reacher-v5"),
    }
    for _ in range(args.repeats):  # interleaved, so that a busy machine slows all alike
        for bench in benches.values():
            bench.run(args.seconds)
    rows = {
        name: {"env_steps_per_s": b.best, "physics_steps_per_s": b.best * b.frame_skip}
        for name, b in benches.items()
    }
    print(
        f"python {platform.python_version()}, gymnasium {gym.__version__}, "
        f"{platform.processor() or platform.machine()}"
    )
    print(f"{'env':45s} {'env steps/s':>12s} {'physics steps/s':>16s}")
    for name, r in rows.items():
        print(f"{name:45s} {r['env_steps_per_s']:12,.0f} {r['physics_steps_per_s']:16,.0f}")
    ours = rows["Impedance2R-v0 (frame_skip 10, default)"]["physics_steps_per_s"]
    reacher = rows["Reacher-v5 (frame_skip 2, default)"]["physics_steps_per_s"]
    print(
        f"ratio of simulated (physics) steps/s, Impedance2R-v0 / Reacher-v5: {ours / reacher:.2f}"
    )
    same_skip = rows["Impedance2R-v0 (frame_skip 2)"]["physics_steps_per_s"]
    print(f"ratio at equal frame_skip 2: {same_skip / reacher:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
