"""Registers ``Impedance2R-v0`` and one id per task with Gymnasium (run by ``import envs``).

Gymnasium 1.x no longer loads entry-point plugins, so registration happens on import:

    import gymnasium as gym
    import envs

    gym.register_envs(envs)            # a no-op that keeps linters from removing the import
    env = gym.make("Impedance2R-v0")
    env = gym.make("envs:Impedance2R-v0")   # no prior import needed: Gymnasium imports ``envs``

    env = gym.make("envs:Impedance2R-v0", task="wide")   # a task by argument ...
    env = gym.make("Impedance2R-wide-v0")                # ... or by its registered id

The entry point is a string, so registering imports neither the env module nor any renderer.

The time limit follows the env's own scenario and ``frame_skip``: the entry point,
``envs.impedance2r_env.make_env``, wraps every env in a ``TimeLimit`` of
``episode_steps(scenario, frame_skip)`` steps, so an episode ends on the env step that
reaches t_end (with ``info["metrics"]``; a ``frame_skip`` that does not divide the episode
makes that last step reach past t_end, where the reward is 0) whatever ``frame_skip`` or
scenario ``gym.make`` was given; ``max_episode_steps=`` can end it earlier, not later. The
vector entry point does the same (``envs.vector_env.TASK_END``).
"""

from __future__ import annotations

import math

import gymnasium as gym

from controllers.exceptions import InvalidParameterError
from controllers.validation import check_int
from envs.scenario import Scenario
from envs.tasks import TASKS

ENV_ID = "Impedance2R-v0"
ENTRY_POINT = "envs.impedance2r_env:make_env"
#: ``gym.make_vec(..., vectorization_mode="vector_entry_point")``: the native vector env.
VECTOR_ENTRY_POINT = "envs.vector_env:make_vector_env"
#: The env's default number of physics steps per env step (1 kHz physics, 100 Hz actions).
DEFAULT_FRAME_SKIP = 10


def episode_steps(scenario: Scenario | None = None, frame_skip: int = DEFAULT_FRAME_SKIP) -> int:
    """Env steps that cover the whole scenario: ceil(n_steps / frame_skip).

    Pass it as ``gym.make(ENV_ID, ..., max_episode_steps=episode_steps(s, f))`` whenever a
    non-default scenario or ``frame_skip`` changes the episode length.
    """
    return math.ceil((scenario or Scenario()).n_steps / frame_skip)


def check_frame_skip(frame_skip: object, scenario: Scenario) -> int:
    """``frame_skip`` if it is an int >= 1 and a multiple of ``scenario.decimation`` (an
    action starts at a control update); the episode's last env step may end past t_end.

    Raises:
        InvalidParameterError: naming ``frame_skip`` and the allowed values.
    """
    dec = scenario.decimation
    fs = check_int(frame_skip, "frame_skip", 1)
    if fs % dec:
        raise InvalidParameterError(
            "frame_skip",
            frame_skip,
            f"a multiple of the scenario's {dec} physics steps per control period "
            f"({dec}, {2 * dec}, {3 * dec}, ...: an action starts at a control update)",
        )
    return fs


def task_env_id(task: str) -> str:
    """The registered id of a task's env, e.g. ``Impedance2R-wide-v0``."""
    return f"Impedance2R-{task}-v0"


def register_envs() -> None:
    """Registers ``Impedance2R-v0`` (the ``paper`` task unless ``task=`` says otherwise) and
    ``Impedance2R-<task>-v0`` for every task, once (later calls do nothing)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=None,  # make_env's TimeLimit follows scenario and frame_skip
            reward_threshold=None,
            nondeterministic=False,
        )
    for name in TASKS:
        if task_env_id(name) not in gym.registry:
            gym.register(
                id=task_env_id(name),
                entry_point=ENTRY_POINT,
                vector_entry_point=VECTOR_ENTRY_POINT,
                kwargs={"task": name},
            )
