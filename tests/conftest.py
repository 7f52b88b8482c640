"""Shared fixtures: the default scenario and its models are built once per test session."""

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
