"""Shared fixtures: the default scenario, its model and one quick main run, built once."""

import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from envs import Scenario, make_model


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    return Scenario()


@pytest.fixture(scope="session")
def model(scenario):
    return make_model(scenario)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test that uses the main run (the ``quick`` fixture) is ``slow``."""
    for item in items:
        if "quick" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session")
def quick(tmp_path_factory):
    """``reproduce_paper --quick --no-video``: its folder and its results.json."""
    from experiments.paper import reproduce as reproduce_paper

    out = tmp_path_factory.mktemp("quick")
    assert reproduce_paper.main(["--quick", "--no-video", "--out", str(out)]) == 0
    return out, json.loads((out / "results.json").read_text())
