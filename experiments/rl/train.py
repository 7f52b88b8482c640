"""Trains an SB3 agent (SAC or PPO) on Impedance2R-v0 and scores it as the paper scores gains.

    python -m experiments.train_rl --task paper --action-mode gains --algo sac \\
        --timesteps 20000 --seed 0 --out results/rl/paper-gains-sac-0 [--resume]

Needs the ``rl`` extra (``pip install -e ".[rl]"``). Hyperparameters come from
``experiments/rl/hyperparams/<algo>.yml`` (rl-baselines3-zoo layout); the entries ``default``,
``<action mode>`` and ``<task>-<action mode>`` are merged in that order. Besides the
algorithm's own arguments an entry may set ``policy``, ``n_envs``, ``normalize`` (VecNormalize:
``true`` or a dict of its arguments) and ``env_kwargs`` (of the training and evaluation envs:
the env's arguments and ``gym.make``'s ``max_episode_steps``). Unknown keys are refused before
anything is written.

Every ``--eval-freq`` env steps the deterministic policy plays ``--eval-episodes`` episodes on
held-out reset seeds (for a randomized task, its test split) in an env with the paper's
objective window, scored as -f_obj (``experiments.rl.evaluation``); the scores go to
``evaluations.npz``/``evaluations.csv``. Evaluations and checkpoints are taken at the
boundaries of the algorithm's loop (after a PPO update, after a SAC step), the first at or after
each multiple of ``--eval-freq``. A checkpoint (``checkpoint/``) holds everything the rest of the
run depends on: the model with its optimizers, the replay buffer, the VecNormalize statistics,
the training envs' state (the native vector env's, ``--num-envs``; single envs' episodes so far,
replayed on resume), the Monitor state, the RNG states
(Python, NumPy, torch, the action space) and the counters; it is written, atomically, before the
evaluation record it covers. Ctrl-C stops at the next boundary with a checkpoint and exits 130
saying how to resume (a second Ctrl-C stops at once, from the last checkpoint). ``--resume``
continues from the checkpoint up to ``--timesteps`` in all, appending to the monitor and
evaluation files, and ends with exactly the result of an uninterrupted run. The run ends with
``final.json`` (scores, for a randomized task also on its ood split, wall time, env steps/s;
the steps count every segment).
"""

from __future__ import annotations

import argparse
import copy
import csv
import inspect
import io
import json
import math
import os
import pickle
import random
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import envs
from envs.impedance2r_env import ACTION_MODES, Impedance2REnv
from experiments.io import discard_output_dir, prepare_output_dir, write_atomic, write_json
from experiments.rl.evaluation import EpisodeScores, run_episodes, summary

ALGOS: tuple[str, ...] = ("sac", "ppo")
HYPERPARAMS_DIR = Path(__file__).parent / "hyperparams"
#: Reset seeds of evaluation episodes start here (training resets use the run's --seed + i).
EVAL_SEED_BASE = 1_000_000
#: Keys of a hyperparameter entry that are not arguments of the algorithm.
_OWN_KEYS = ("policy", "n_envs", "normalize", "env_kwargs", "n_timesteps")
#: ``gym.make``'s own arguments an ``env_kwargs`` entry may set besides the env's.
_MAKE_KEYS = ("max_episode_steps", "disable_env_checker")
#: What --resume must find unchanged in config.json.
_RESUME_KEYS = ("task", "action_mode", "algo", "seed", "eval_freq", "eval_episodes")
#: What a Monitor keeps between steps (its CSV file aside).
_MONITOR_STATE = (
    "rewards",
    "needs_reset",
    "episode_returns",
    "episode_lengths",
    "episode_times",
    "total_steps",
    "current_reset_info",
)
#: The packages of the ``rl`` extra, by import name.
_RL_MODULES = ("yaml", "stable_baselines3", "torch")
RL_EXTRA = 'pip install -e ".[rl]"'


# -- tasks ----------------------------------------------------------------------------------------
def env_kwargs_for(task: str, split: str, action_mode: str, **extra: Any) -> dict[str, Any]:
    """Keyword arguments of ``gym.make(ENV_ID, ...)`` for ``task`` (its ``split``) in a mode.

    Uses the env's ``task=`` argument where the env has it; otherwise the task's scenario and
    feedforward (then a randomized task cannot be run).
    """
    spec = envs.get_task(task)
    params = inspect.signature(Impedance2REnv.__init__).parameters
    kwargs: dict[str, Any] = {"action_mode": action_mode}
    if "task" in params:
        kwargs["task"] = task
        if "split" in params and spec.randomized:
            kwargs["split"] = split
    else:
        if spec.randomized:
            raise RuntimeError(f"task {task!r} is randomized but the env has no task= argument")
        kwargs["scenario"] = spec.scenario
        kwargs["feedforward"] = spec.feedforward
    kwargs.update(extra)
    return kwargs


def episodes_identical(task: str, kwargs: Mapping[str, Any]) -> bool:
    """Whether every reset seed gives the same episode (no wall draws, noise or reset noise)."""
    spec = envs.get_task(task)
    return not (spec.randomized or spec.noise_seeds or kwargs.get("reset_noise_scale", 0.0))


def env_factory(kwargs: Mapping[str, Any]) -> Callable[[], gym.Env]:
    """A function that builds one ``TimeLimit``-wrapped env with ``kwargs``."""
    kw = dict(kwargs)

    def make() -> gym.Env:
        return gym.make(envs.ENV_ID, **kw)

    return make


class Replayable(gym.Wrapper):
    """Records what an episode depends on (the reset's seed and RNG state, every action), so a
    checkpoint can rebuild a training env mid-episode by replaying it: the physics is
    deterministic, so the replay reaches the very state (and the rewards) of the original."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._start: dict[str, Any] | None = None
        self._actions: list[np.ndarray] = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        rng = copy.deepcopy(self.env.unwrapped.np_random.bit_generator.state)
        self._start = {"seed": seed, "options": copy.deepcopy(options), "rng": rng}
        self._actions = []
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any):
        self._actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def snapshot(self) -> dict[str, Any] | None:
        """The episode so far (None before the first reset)."""
        if self._start is None:
            return None
        return {**copy.deepcopy(self._start), "actions": list(self._actions)}

    def replay(self, snap: dict[str, Any] | None) -> list[float]:
        """Rebuilds the episode of ``snap``; returns its rewards (for the Monitor)."""
        if snap is None:
            return []
        self.env.unwrapped.np_random.bit_generator.state = snap["rng"]
        self.reset(seed=snap["seed"], options=snap["options"])
        rewards = []
        for action in snap["actions"]:
            rewards.append(float(self.step(action)[1]))
        return rewards


def replayable_factory(kwargs: Mapping[str, Any]) -> Callable[[], gym.Env]:
    """``env_factory`` with the ``Replayable`` wrapper (the training envs)."""
    make = env_factory(kwargs)
    return lambda: Replayable(make())


# -- hyperparameters -------------------------------------------------------------------------------
def load_hyperparams(
    algo: str, task: str, action_mode: str, path: Path | None = None
) -> dict[str, Any]:
    """The merged entry (``default`` < ``<mode>`` < ``<task>-<mode>``) of ``<algo>.yml``."""
    import yaml  # the rl extra: the module itself (and --help) work without it

    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    with open(path) as f:
        table = yaml.safe_load(f) or {}
    if not isinstance(table, dict):
        raise ValueError(f"{path}: a mapping of entries, got {type(table).__name__}")
    out: dict[str, Any] = {}
    for key in ("default", action_mode, f"{task}-{action_mode}"):
        entry = table.get(key) or {}
        if not isinstance(entry, dict):
            raise ValueError(f"{path}: entry {key!r} must be a mapping, got {entry!r}")
        if not isinstance(entry.get("env_kwargs", {}), dict):
            raise ValueError(f"{path}: entry {key!r}: env_kwargs must be a mapping")
        env_kwargs = {**out.get("env_kwargs", {}), **entry.get("env_kwargs", {})}
        out.update(entry)
        if env_kwargs:
            out["env_kwargs"] = env_kwargs
    return out


def check_hyperparams(algo: str, hp: Mapping[str, Any]) -> None:
    """Refuses a key the algorithm, the env or VecNormalize does not take (names it).

    Raises:
        ValueError: the bad key and the keys allowed there.
    """
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    def allowed(fn: Callable, drop: tuple[str, ...]) -> set[str]:
        return {n for n in inspect.signature(fn).parameters if n not in ("self", *drop)}

    # seed and verbose are the command line's to set
    drop = ("env", "_init_setup_model", "seed", "verbose")
    algo_keys = allowed({"sac": SAC, "ppo": PPO}[algo].__init__, drop)
    own = algo_keys | set(_OWN_KEYS)
    for key in hp:
        if key not in own:
            raise ValueError(
                f"unknown key {key!r} for {algo.upper()}; allowed: {', '.join(sorted(own))}"
            )
    env_keys = allowed(Impedance2REnv.__init__, ("kwargs",)) | set(_MAKE_KEYS)
    for key in hp.get("env_kwargs", {}):
        if key not in env_keys:
            raise ValueError(
                f"env_kwargs: unknown key {key!r}; allowed: {', '.join(sorted(env_keys))}"
            )
    norm = _normalize_kwargs(hp.get("normalize", False))
    norm_keys = allowed(VecNormalize.__init__, ("venv",))
    for key in norm or {}:
        if key not in norm_keys:
            raise ValueError(
                f"normalize: unknown key {key!r}; allowed: {', '.join(sorted(norm_keys))}"
            )
    n_envs = hp.get("n_envs", 1)
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ValueError(f"n_envs must be an int >= 1, got {n_envs!r}")


def _normalize_kwargs(value: Any) -> dict[str, Any] | None:
    if value in (None, False):
        return None
    if value is True:
        return {}
    if isinstance(value, dict):
        return dict(value)
    raise ValueError(f"normalize must be true, false or a mapping of VecNormalize args: {value!r}")


# -- the command line ------------------------------------------------------------------------------
def _int_at_least(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} is invalid: an integer >= {minimum}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def _task_name(text: str) -> str:
    """A task as the env takes it: a name of ``envs.TASKS``, or ``TASK@LAW`` for another law."""
    try:
        envs.get_task(text)
    except (KeyError, ValueError) as err:  # UnknownNameError, InvalidParameterError
        message = err.args[0] if isinstance(err, KeyError) and err.args else str(err)
        raise argparse.ArgumentTypeError(f"{message} (TASK or TASK@LAW)") from err
    return text


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``python -m experiments.train_rl``."""
    p = argparse.ArgumentParser(
        prog="python -m experiments.train_rl",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--task", type=_task_name, required=True, help="one of envs.TASKS, or TASK@LAW")
    p.add_argument("--action-mode", choices=ACTION_MODES, required=True)
    p.add_argument("--algo", choices=ALGOS, required=True)
    p.add_argument("--timesteps", type=_int_at_least(1), required=True, help="env steps in all")
    p.add_argument("--seed", type=_int_at_least(0), default=0)
    p.add_argument("--out", type=Path, required=True, help="run folder")
    p.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint")
    p.add_argument(
        "--eval-freq", type=_int_at_least(1), default=6000, help="env steps between evaluations"
    )
    p.add_argument("--eval-episodes", type=_int_at_least(1), default=10)
    p.add_argument(
        "--hyperparams", type=Path, default=None, help="YAML file (default hyperparams/ALGO.yml)"
    )
    p.add_argument(
        "--threads", type=_int_at_least(1), default=1, help="torch threads (small nets: 1)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--num-envs",
        type=_int_at_least(1),
        default=None,
        help="train on N envs of the native vector env (envs.vector_env, through envs.sb3); "
        "default: the entry's n_envs single envs in a DummyVecEnv",
    )
    p.add_argument(
        "--env-threads",
        type=_int_at_least(1),
        default=None,
        help="threads of the native vector env's batch (default: every core; the numbers are "
        "the same for any count)",
    )
    return p


def missing_extra() -> str | None:
    """The message for a missing package of the ``rl`` extra (None when all import)."""
    for name in _RL_MODULES:
        try:
            __import__(name)
        except ImportError as err:
            return f"train_rl needs the rl extra ({RL_EXTRA}): {err}"
    return None


def resume_conflict(args: argparse.Namespace, out: Path | None = None) -> str | None:
    """Why ``--resume`` cannot continue the run in ``out`` with ``args`` (None if it can)."""
    out = Path(out if out is not None else args.out)
    if not has_checkpoint(out):
        return f"no checkpoint in {out / 'checkpoint'} (start the run without --resume)"
    try:
        saved = json.loads((out / "config.json").read_text())
    except (OSError, ValueError) as err:
        return f"cannot read {out / 'config.json'}: {err}"
    for key in _RESUME_KEYS:
        if saved.get(key) != getattr(args, key):
            flag = "--" + key.replace("_", "-")
            return (
                f"{flag} {getattr(args, key)!r} differs from the checkpoint's {saved.get(key)!r} "
                f"in {out} (resume with {flag} {saved.get(key)!r})"
            )
    return None


# -- checkpoints -----------------------------------------------------------------------------------
CHECKPOINT = "checkpoint"
_LATEST = "LATEST"


def has_checkpoint(out: Path) -> bool:
    """Whether ``out`` holds a complete checkpoint."""
    return _latest(Path(out) / CHECKPOINT) is not None


def _latest(ckpt: Path) -> Path | None:
    try:
        name = (ckpt / _LATEST).read_text().strip()
    except OSError:
        return None
    path = ckpt / name
    return path if name and (path / "state.pkl").is_file() else None


def _fsync_tree(folder: Path) -> None:
    for f in folder.iterdir():
        with open(f, "rb") as fh:
            os.fsync(fh.fileno())
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Interrupted(Exception):
    """Raised at a checkpoint boundary after Ctrl-C: the checkpoint there has been written."""


class _StopFlag:
    """Set by the first SIGINT; a second one raises KeyboardInterrupt (stop at once)."""

    def __init__(self) -> None:
        self.requested = False

    def handler(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print(
            "train_rl: Ctrl-C: stopping at the next checkpoint boundary (again: stop at once)",
            file=sys.stderr,
            flush=True,
        )


# -- training --------------------------------------------------------------------------------------
class Run:
    """One training run: its envs, model, evaluations and checkpoints, in ``out``."""

    def __init__(self, args: argparse.Namespace, stop: _StopFlag | None = None) -> None:
        import torch
        from stable_baselines3 import PPO, SAC

        torch.set_num_threads(args.threads)
        self.args = args
        self.stop = stop or _StopFlag()
        self.out: Path = args.out
        self.algo_cls = {"sac": SAC, "ppo": PPO}[args.algo]
        self.hp = load_hyperparams(args.algo, args.task, args.action_mode, args.hyperparams)
        self.config = {
            "task": args.task,
            "action_mode": args.action_mode,
            "algo": args.algo,
            "seed": args.seed,
            "eval_freq": args.eval_freq,
            "eval_episodes": args.eval_episodes,
            "hyperparams": self.hp,
            "num_envs": getattr(args, "num_envs", None),
        }
        self.eval_seeds = [EVAL_SEED_BASE + i for i in range(args.eval_episodes)]
        self.ckpt = self.out / CHECKPOINT
        self.history: dict[str, list] = {"timesteps": [], "results": [], "touched": []}
        self.counters = {"wall_s": 0.0, "train_wall_s": 0.0}
        self._ckpt_at: int | None = None  # timesteps of the checkpoint written or loaded last
        self._account: Callable[[], None] | None = None  # updates counters before a checkpoint
        self._last_scores: EpisodeScores | None = None

    def _set_env_kwargs(self) -> None:
        train_kw = dict(self.hp.get("env_kwargs", {}))
        self.train_kwargs = env_kwargs_for(
            self.args.task, "train", self.args.action_mode, **train_kw
        )
        eval_kw = {**train_kw, "objective_window": "contact"}  # the paper's score
        self.eval_kwargs = env_kwargs_for(self.args.task, "test", self.args.action_mode, **eval_kw)
        self.ood_kwargs = env_kwargs_for(self.args.task, "ood", self.args.action_mode, **eval_kw)

    def _make_venv(self, state: dict[str, Any] | None):
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

        monitor = self.out / "monitor"
        if state is not None:  # the rows after the checkpoint are redone: cut them off
            for name, size in state["monitor_sizes"].items():
                path = monitor / name
                if path.exists():
                    with open(path, "r+b") as fh:
                        fh.truncate(size)
        if getattr(self.args, "num_envs", None) is not None:
            # The native vector env: one mujoco.batch for all envs (envs.vector_env); a resume
            # sets its saved state (Run._vector_state).
            from envs.sb3 import SB3VecEnv

            vec = gym.make_vec(
                envs.ENV_ID,
                num_envs=self.args.num_envs,
                threads=getattr(self.args, "env_threads", None),
                vectorization_mode="vector_entry_point",
                **self.train_kwargs,
            )
            monitor.mkdir(parents=True, exist_ok=True)
            if state is None:
                venv = VecMonitor(SB3VecEnv(vec), str(monitor / "vector"))
            else:  # append to the file cut back above (VecMonitor would start it afresh)
                from stable_baselines3.common.monitor import ResultsWriter

                venv = VecMonitor(SB3VecEnv(vec))
                venv.results_writer = ResultsWriter(
                    str(monitor / "vector"), header={}, override_existing=False
                )
            venv.seed(self.args.seed)  # env i: seed + i, as make_vec_env
        else:
            venv = make_vec_env(
                replayable_factory(self.train_kwargs),
                n_envs=int(self.hp.get("n_envs", 1)),
                seed=self.args.seed,
                monitor_dir=str(monitor),
                vec_env_cls=DummyVecEnv,
                monitor_kwargs={"override_existing": state is None},
            )
        norm = _normalize_kwargs(self.hp.get("normalize", False))
        if norm is None:
            return venv
        if state is not None:
            return VecNormalize.load(str(self._gen / "vecnormalize.pkl"), venv)
        norm.setdefault("gamma", self.hp.get("gamma", 0.99))
        return VecNormalize(venv, **norm)

    def _algo_kwargs(self) -> dict[str, Any]:
        return {k: v for k, v in self.hp.items() if k not in _OWN_KEYS}

    def setup(self) -> None:
        """Builds the envs and a new model, or restores the checkpoint with ``--resume``."""
        if self.args.resume:
            problem = resume_conflict(self.args, self.out)
            if problem:
                raise ValueError(f"--resume: {problem}")
            saved = json.loads((self.out / "config.json").read_text())
            self.config["hyperparams"] = self.hp = saved["hyperparams"]
            self._set_env_kwargs()
            self._restore()
            return
        if has_checkpoint(self.out):
            raise ValueError(
                f"{self.out} already holds a run (checkpoint/): pass --resume to continue it, "
                "or choose another --out"
            )
        self._set_env_kwargs()
        self.out.mkdir(parents=True, exist_ok=True)
        write_json(self.out / "config.json", self.config)
        self.venv = self._make_venv(None)
        self.model = self.algo_cls(
            self.hp.get("policy", "MlpPolicy"),
            self.venv,
            seed=self.args.seed,
            verbose=0,
            **self._algo_kwargs(),
        )

    # checkpoints
    def _monitors(self) -> list:
        """The per-env Monitors whose episodes a checkpoint replays (none for the native vector
        env, whose state is saved whole: ``_vector_state``)."""
        if getattr(self.args, "num_envs", None) is not None:
            return []
        return list(self._vec().envs)

    def _vector_state(self) -> dict[str, Any] | None:
        """The native vector env's state with its VecMonitor's (None for single envs)."""
        if getattr(self.args, "num_envs", None) is None:
            return None
        monitor = self._vec()
        return {
            "adapter": monitor.venv.get_state(),
            "monitor": {
                k: copy.deepcopy(getattr(monitor, k))
                for k in ("episode_returns", "episode_lengths", "episode_count")
            },
            "elapsed": time.time() - monitor.t_start,
        }

    def _vec(self):
        from stable_baselines3.common.vec_env import VecNormalize

        return self.venv.venv if isinstance(self.venv, VecNormalize) else self.venv

    def checkpoint(self) -> None:
        """Everything the rest of the run depends on, in a new folder named by ``LATEST``.

        The folder is complete and fsynced before ``LATEST`` (written atomically) names it,
        so a kill at any moment leaves the previous checkpoint or this one, never a mix.
        """
        import torch
        from stable_baselines3.common.vec_env import VecNormalize

        t = int(self.model.num_timesteps)
        if self._account is not None:
            self._account()
        gen = self.ckpt / f"step-{t:012d}"
        if gen.exists():  # left by a run killed before it named it
            shutil.rmtree(gen)
        gen.mkdir(parents=True)
        self.model.save(str(gen / "model.zip"))
        if hasattr(self.model, "save_replay_buffer"):
            self.model.save_replay_buffer(str(gen / "replay_buffer.pkl"))
        if isinstance(self.venv, VecNormalize):
            self.venv.save(str(gen / "vecnormalize.pkl"))
        sizes = {}
        monitors = []
        vec_monitor = getattr(self.venv, "results_writer", None) or getattr(
            getattr(self.venv, "venv", None), "results_writer", None
        )
        if vec_monitor is not None:  # the native vector env's one VecMonitor file
            vec_monitor.file_handler.flush()
            sizes["vector.monitor.csv"] = os.path.getsize(vec_monitor.file_handler.name)
        for i, mon in enumerate(self._monitors()):
            if mon.results_writer is not None:
                mon.results_writer.file_handler.flush()
                sizes[f"{i}.monitor.csv"] = os.path.getsize(mon.results_writer.file_handler.name)
            monitors.append({k: copy.deepcopy(getattr(mon, k)) for k in _MONITOR_STATE})
            monitors[-1]["elapsed"] = time.time() - mon.t_start
        space = self.model.action_space
        state = {
            "num_timesteps": t,
            "vector_env": self._vector_state(),
            "history": self.history,
            "counters": self.counters,
            "episodes": [mon.env.snapshot() for mon in self._monitors()],
            "monitors": monitors,
            "monitor_sizes": sizes,
            "vecnormalize_returns": (
                self.venv.returns.copy() if isinstance(self.venv, VecNormalize) else None
            ),
            "rng": {
                "python": random.getstate(),
                "numpy": np.random.get_state(),  # noqa: NPY002  (SB3 draws from it)
                "torch": torch.get_rng_state(),
                "action_space": copy.deepcopy(space.np_random.bit_generator.state),
            },
        }
        with open(gen / "state.pkl", "wb") as fh:
            pickle.dump(state, fh, protocol=pickle.HIGHEST_PROTOCOL)
        _fsync_tree(gen)
        write_atomic(self.ckpt / _LATEST, gen.name + "\n")
        for old in self.ckpt.iterdir():
            if old.is_dir() and old != gen:
                shutil.rmtree(old, ignore_errors=True)
        self._ckpt_at = t

    def _restore(self) -> None:
        import torch
        from stable_baselines3.common.vec_env import VecNormalize

        self._gen = _latest(self.ckpt)
        with open(self._gen / "state.pkl", "rb") as fh:
            state = pickle.load(fh)
        self.venv = self._make_venv(state)
        self.model = self.algo_cls.load(
            str(self._gen / "model.zip"), env=self.venv, force_reset=False
        )
        buffer = self._gen / "replay_buffer.pkl"
        if buffer.exists() and hasattr(self.model, "load_replay_buffer"):
            self.model.load_replay_buffer(str(buffer))
        if isinstance(self.venv, VecNormalize):
            self.venv.returns = state["vecnormalize_returns"]
        for mon, episode, saved in zip(
            self._monitors(), state["episodes"], state["monitors"], strict=True
        ):
            rewards = mon.env.replay(episode)
            if rewards != saved["rewards"]:
                raise RuntimeError(
                    f"the checkpoint in {self._gen} does not replay to its rewards: the env "
                    "changed since it was written; rerun without --resume"
                )
            elapsed = saved.pop("elapsed")
            for k, v in saved.items():
                setattr(mon, k, v)
            mon.t_start = time.time() - elapsed
        if state.get("vector_env") is not None:
            # The native vector env continues its episodes from their saved state (the model
            # brought its last observations): no replay needed.
            monitor, adapter = self._vec(), self._vec().venv
            adapter.set_state(state["vector_env"]["adapter"])
            for k, v in state["vector_env"]["monitor"].items():
                setattr(monitor, k, copy.deepcopy(v))
            monitor.t_start = time.time() - state["vector_env"]["elapsed"]
        if any(e is not None for e in state["episodes"]):
            self._vec()._reset_seeds()  # the first reset's seeds were used before the checkpoint
            self._vec()._reset_options()
        rng = state["rng"]
        random.setstate(rng["python"])
        np.random.set_state(rng["numpy"])  # noqa: NPY002
        torch.set_rng_state(rng["torch"])
        self.model.action_space.np_random.bit_generator.state = rng["action_space"]
        self.history = state["history"]
        self.counters = state["counters"]
        self._ckpt_at = int(state["num_timesteps"])
        if self._ckpt_at != self.model.num_timesteps:
            raise RuntimeError(f"{self._gen}: the model and the state disagree on timesteps")

    # evaluation and records
    def policy(self) -> Callable[[np.ndarray], np.ndarray]:
        """The deterministic policy on raw observations (VecNormalize's statistics applied)."""
        from stable_baselines3.common.vec_env import VecNormalize

        norm = self.venv if isinstance(self.venv, VecNormalize) else None
        model = self.model

        def act(obs: np.ndarray) -> np.ndarray:
            if norm is not None:
                obs = norm.normalize_obs(obs)
            return model.predict(obs, deterministic=True)[0]

        return act

    def evaluate(self) -> EpisodeScores:
        """Scores the current policy on the held-out seeds (-f_obj per episode).

        A task without randomization, noise or reset noise plays the same episode from every
        seed, so one episode is played and its scores stand for each seed (tested).
        """
        seeds = self.eval_seeds
        if episodes_identical(self.args.task, self.eval_kwargs):
            one = run_episodes(env_factory(self.eval_kwargs), self.policy(), seeds[:1])
            return EpisodeScores(
                *(np.repeat(getattr(one, f.name), len(seeds)) for f in fields(EpisodeScores))
            )
        return run_episodes(env_factory(self.eval_kwargs), self.policy(), seeds)

    def add_evaluation(self, scores: EpisodeScores) -> None:
        """Adds one evaluation at the current timestep to the history (not yet on disk)."""
        self.history["timesteps"].append(int(self.model.num_timesteps))
        self.history["results"].append(scores.returns)
        self.history["touched"].append(scores.touched)
        self._last_scores = scores

    def write_records(self) -> None:
        """evaluations.npz and evaluations.csv from the history: the rows of earlier segments
        and this one, each once (the history comes from the checkpoint on resume)."""
        buf = io.BytesIO()
        np.savez(
            buf,
            timesteps=np.array(self.history["timesteps"]),
            results=np.array(self.history["results"]),
            touched=np.array(self.history["touched"]),
        )
        write_atomic(self.out / "evaluations.npz", buf.getvalue())
        text = io.StringIO()
        w = csv.writer(text, lineterminator="\n")
        w.writerow(["timesteps", "mean_return", "std_return", "n_no_contact_or_diverged"])
        for t, r in zip(self.history["timesteps"], self.history["results"], strict=True):
            mean, std, bad = summary(r)
            w.writerow([t, mean, std, bad])
        write_atomic(self.out / "evaluations.csv", text.getvalue())

    def boundary(self) -> None:
        """At a boundary of the algorithm's loop: evaluate when due, checkpoint before the
        record, and stop (``Interrupted``) after a Ctrl-C."""
        t = int(self.model.num_timesteps)
        last = self.history["timesteps"][-1] if self.history["timesteps"] else -1
        due = last < 0 or t // self.args.eval_freq > last // self.args.eval_freq
        if due:
            self.add_evaluation(self.evaluate())
        if (due or self.stop.requested) and self._ckpt_at != t:
            self.checkpoint()
        if due:
            self.write_records()
        if self.stop.requested:
            raise Interrupted(t)

    def train(self) -> dict[str, Any]:
        """Learns up to ``--timesteps``, evaluating and checkpointing; returns final.json."""
        from stable_baselines3.common.callbacks import BaseCallback

        run = self
        clock = {"eval": 0.0}

        class Boundary(BaseCallback):
            # on_rollout_start runs after PPO's update and after each SAC step's gradient step,
            # before the next env step: the state there is the whole state of the run.
            def _on_rollout_start(self) -> None:
                t0 = time.perf_counter()
                try:
                    run.boundary()
                finally:
                    clock["eval"] += time.perf_counter() - t0

            def _on_step(self) -> bool:
                return True

        t_start = time.perf_counter()
        base = dict(self.counters)
        start_steps = int(self.model.num_timesteps)
        t_learn = [t_start]

        def account() -> None:  # the counters as of now, for the checkpoint and final.json
            now = time.perf_counter()
            self.counters["wall_s"] = base["wall_s"] + now - t_start
            learning = now - t_learn[0] - clock["eval"]
            self.counters["train_wall_s"] = base["train_wall_s"] + max(learning, 0.0)

        self._account = account
        if not self.history["timesteps"]:
            self.boundary()  # the untrained policy: the curve's first point, and checkpoint 0
            t_learn[0] = time.perf_counter()
        left = self.args.timesteps - start_steps
        if left > 0:
            self.model.learn(
                left,
                callback=Boundary(),
                reset_num_timesteps=False,
                progress_bar=not self.args.no_progress,
            )
        account()
        t = int(self.model.num_timesteps)
        if self.history["timesteps"][-1] != t:
            self.add_evaluation(self.evaluate())
        if self._ckpt_at != t:
            self.checkpoint()
        self.write_records()
        returns = np.asarray(self.history["results"][-1])
        scores = self._final_scores(returns)
        mean, std, bad = summary(scores.returns)
        final = {
            **self.config,
            "timesteps": t,
            "returns": [r if math.isfinite(r) else None for r in scores.returns.tolist()],
            # None when no evaluation episode touched the wall (no finite return to average)
            "mean_return": mean if math.isfinite(mean) else None,
            "std_return": std if math.isfinite(std) else None,
            "n_no_contact_or_diverged": bad,
            "touched": scores.touched.tolist(),
            "t1": [None if math.isnan(v) else v for v in scores.t1.tolist()],
            "eval_seeds": self.eval_seeds,
            # wall times add up over the segments of a resumed run (work redone after a kill
            # counts once); env steps are the model's count, every segment's
            "wall_s": self.counters["wall_s"],
            "train_wall_s": self.counters["train_wall_s"],
            "trained_steps": t,
        }
        final["env_steps_per_s"] = final["trained_steps"] / max(final["train_wall_s"], 1e-9)
        if envs.get_task(self.args.task).randomized:  # and on walls outside the training range
            ood = run_episodes(env_factory(self.ood_kwargs), self.policy(), self.eval_seeds)
            final["ood_returns"] = [r if math.isfinite(r) else None for r in ood.returns.tolist()]
            final["ood_touched"] = ood.touched.tolist()
        write_json(self.out / "final.json", final)
        self.venv.close()
        return final

    def _final_scores(self, returns: np.ndarray) -> EpisodeScores:
        """The last evaluation's scores (played again, deterministically, when an earlier
        segment scored it: the history keeps returns only)."""
        scores = self._last_scores
        if scores is not None and np.array_equal(scores.returns, returns):
            return scores
        return self.evaluate()


def _resume_command(argv: list[str]) -> str:
    args = [a for a in argv if a != "--resume"]
    return "python -m experiments.train_rl " + " ".join([*args, "--resume"])


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m experiments.train_rl``; returns the exit status (0 done,
    130 interrupted: a checkpoint was written and the message says how to resume)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    argv = list(sys.argv[1:] if argv is None else argv)
    problem = missing_extra()
    if problem:
        print(problem, file=sys.stderr)
        return 1
    if args.hyperparams is not None and not args.hyperparams.is_file():
        parser.error(f"--hyperparams {args.hyperparams}: no such file")
    try:
        hp = load_hyperparams(args.algo, args.task, args.action_mode, args.hyperparams)
        check_hyperparams(args.algo, hp)
    except Exception as err:  # YAML syntax, a bad entry or key: all the file's fault
        where = args.hyperparams or HYPERPARAMS_DIR / f"{args.algo}.yml"
        parser.error(f"--hyperparams {where}: {err}".splitlines()[0])
    if args.resume:
        problem = resume_conflict(args)
        if problem:
            parser.error(f"--resume: {problem}")
    elif has_checkpoint(args.out):
        parser.error(
            f"--out {args.out} already holds a run (checkpoint/): add --resume to continue it, "
            "or choose another folder"
        )
    try:
        created = prepare_output_dir(args.out)
    except ValueError as err:
        parser.error(f"--out {args.out}: {err}")

    stop = _StopFlag()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, stop.handler) if in_main else None
    run = None
    try:
        run = Run(args, stop)
        run.setup()
        final = run.train()
    except (Interrupted, KeyboardInterrupt) as err:
        if run is None or not has_checkpoint(args.out):
            discard_output_dir(args.out, created)
            print("train_rl: interrupted before the first checkpoint; nothing to resume",
                  file=sys.stderr)  # fmt: skip
            return 130
        at = err.args[0] if isinstance(err, Interrupted) else run._ckpt_at
        print(
            f"train_rl: interrupted; checkpoint at {at} env steps in {args.out / CHECKPOINT}; "
            f"resume with: {_resume_command(argv)}",
            file=sys.stderr,
        )
        return 130
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    print(summary_line(final), file=sys.stderr)
    return 0


def summary_line(final: Mapping[str, Any]) -> str:
    """The one line ``main`` prints about a finished run (from its final.json)."""
    if final["mean_return"] is None:  # no evaluation episode touched the wall and finished
        score = "no finite return"
    else:
        score = f"return (-f_obj) {final['mean_return']:.4g} ± {final['std_return']:.3g}"
    return (
        f"{final['task']}/{final['action_mode']}/{final['algo']} seed {final['seed']}: "
        f"{final['timesteps']} steps, {score} over {len(final['returns'])} episodes "
        f"({final['n_no_contact_or_diverged']} without contact or diverged), "
        f"{final['env_steps_per_s']:.0f} env steps/s, {final['wall_s']:.0f} s"
    )


if __name__ == "__main__":
    raise SystemExit(main())
