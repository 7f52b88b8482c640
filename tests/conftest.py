"""Shared fixtures: the default scenario and its models are built once per test session."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from envs import Scenario, make_model  # noqa: E402


@pytest.fixture(scope="session")
def scenario() -> Scenario:
    return Scenario()


@pytest.fixture(scope="session")
def model(scenario):
    return make_model(scenario)
