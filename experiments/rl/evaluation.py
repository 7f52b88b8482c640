"""Scores a policy on Impedance2R-v0 as the paper scores gains: -f_obj per episode.

The training env may use ``objective_window="episode"`` (every step from t = 0 is scored, so an
agent cannot win by never touching the wall or by touching late); the score here always uses
the paper's window (first contact -> t_end), so that a ``"gains"`` episode with a constant
action equal to gains g returns exactly -``envs.simulate(g).f_obj``. An episode that never
touched the wall, or diverged, is scored like ``envs.evaluate`` scores such gains: f_obj = +inf
(return -inf), and is counted apart so that a table can say so.

The episodes of one evaluation run in lockstep, one env per episode, and the policy is asked for
all of them in one batched ``predict`` call (deterministic actions).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np


@dataclass(frozen=True)
class EpisodeScores:
    """The scores of one evaluation.

    Attributes:
        returns: (n,) the return of each episode under the paper's window (-f_obj; -inf when
            the episode never touched the wall or diverged).
        touched: (n,) whether the tip touched the wall.
        diverged: (n,) whether the episode ended by divergence.
        t1: (n,) time of the first contact [s] (nan when never touched).
        lengths: (n,) env steps of each episode.
    """

    returns: np.ndarray
    touched: np.ndarray
    diverged: np.ndarray
    t1: np.ndarray
    lengths: np.ndarray

    @property
    def finite(self) -> np.ndarray:
        """The returns of the episodes that touched the wall and did not diverge."""
        return self.returns[np.isfinite(self.returns)]


Policy = Callable[[np.ndarray], np.ndarray]
"""Maps a batch of raw observations (n, obs_dim) to a batch of actions (n, act_dim)."""


def run_episodes(
    make_env: Callable[[], gym.Env], policy: Policy, seeds: Sequence[int]
) -> EpisodeScores:
    """Runs one episode per seed in lockstep and scores each as -f_obj.

    Args:
        make_env: builds one env (a ``TimeLimit``-wrapped Impedance2R env); its
            ``objective_window`` should be ``"contact"`` for a -f_obj score.
        policy: batched, deterministic policy on raw observations.
        seeds: the reset seed of each episode (held-out seeds, or a task's test split).
    """
    envs_ = [make_env() for _ in seeds]
    obs = np.stack([e.reset(seed=int(s))[0] for e, s in zip(envs_, seeds, strict=True)])
    n = len(envs_)
    ret = np.zeros(n)
    touched = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    t1 = np.full(n, np.nan)
    lengths = np.zeros(n, dtype=int)
    live = np.ones(n, dtype=bool)
    while live.any():
        idx = np.flatnonzero(live)
        actions = policy(obs[idx])
        for j, i in enumerate(idx):
            o, r, term, trunc, info = envs_[i].step(actions[j])
            obs[i] = o
            ret[i] += r
            lengths[i] += 1
            if info["in_contact"] and not touched[i]:
                touched[i] = True
                t1[i] = info["time"]
            if term or trunc:
                diverged[i] = bool(info["diverged"])
                live[i] = False
    for e in envs_:
        e.close()
    returns = np.where(touched & ~diverged, ret, -np.inf)
    return EpisodeScores(returns, touched, diverged, t1, lengths)


def constant_policy(action: np.ndarray) -> Policy:
    """The policy that always plays ``action`` (fixed gains in ``"gains"`` mode)."""
    a = np.asarray(action, dtype=np.float64)
    return lambda obs: np.broadcast_to(a, (len(obs), a.size))


def summary(values: np.ndarray) -> tuple[float, float, int]:
    """(mean, std, count of non-finite) of ``values``; mean and std over the finite ones."""
    values = np.asarray(values, dtype=np.float64)
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return float("-inf"), float("nan"), int(values.size)
    return float(ok.mean()), float(ok.std()), int(values.size - ok.size)
