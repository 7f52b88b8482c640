"""Named tasks: the registry, the paper's box kept exact, every task through every path."""

from __future__ import annotations

import pytest

import envs
from controllers import GAIN_BOUNDS, PAPER_INITIAL, UnknownNameError
from envs import TASKS, Scenario, get_task


def test_names_and_unknown_name_lists_them():
    assert TASKS[:2] == ("paper", "wide")
    with pytest.raises(UnknownNameError, match="paper, wide"):
        get_task("nope")
    assert isinstance(get_task("paper"), envs.Task)


def test_paper_task_is_exactly_the_default():
    task = get_task("paper")
    assert task.bounds == ((0.0, 30.0), (0.0, 5.0), (0.0, 5.0)) == GAIN_BOUNDS
    assert task.scenario == Scenario()
    assert task.x0 == PAPER_INITIAL and task.feedforward == "gravity"


def test_wide_keeps_the_paper_scenario_but_weights_position():
    wide = get_task("wide")
    assert wide.scenario == Scenario(position_weight=1e4)
    for (lo, hi), x in zip(wide.bounds, PAPER_INITIAL.as_array(), strict=True):
        assert lo <= x <= hi  # the paper's start lies in the box
