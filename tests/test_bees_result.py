"""Tests for bees.result (BeesResult)."""

from __future__ import annotations

import numpy as np
import pytest

import bees
from bees import BeesResult, Status
from bees.problems import sphere


def test_item_and_attribute_access_and_keys() -> None:
    res = bees.minimize(sphere, [(-1.0, 1.0)] * 2, max_evals=100, seed=0)
    assert res.keys() == ["x", "fun", "nfev", "nit", "success", "message", "history", "status"]
    for key in res.keys():
        assert res[key] is getattr(res, key)
    with pytest.raises(KeyError):
        res["_algorithm"]


def test_repr_is_short_and_informative() -> None:
    res = bees.minimize(sphere, [(-1.0, 1.0)] * 2, max_evals=100, seed=0)
    text = repr(res)
    assert "MAX_EVALS" in text and "nfev=100" in text and "history=<" in text


def test_history_is_read_only() -> None:
    res = bees.minimize(sphere, [(-1.0, 1.0)] * 2, max_evals=100, seed=0)
    with pytest.raises(ValueError):
        res.history[0, 0] = 1.0


def test_stale_snapshot_refuses_state_dict() -> None:
    snaps: list[BeesResult] = []
    bees.minimize(sphere, [(-1.0, 1.0)] * 2, max_iter=3, seed=0, callback=snaps.append)
    with pytest.raises(RuntimeError, match="moved on"):
        snaps[0].state_dict()
    assert snaps[-1].state_dict()["nit"] == 3  # the last one is still current


def test_result_without_algorithm_has_no_state() -> None:
    res = BeesResult(
        x=np.zeros(1), fun=0.0, nfev=0, nit=0, success=True, message="", history=np.zeros((0, 2))
    )
    assert res.status is Status.RUNNING
    with pytest.raises(RuntimeError):
        res.state_dict()
