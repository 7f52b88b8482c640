"""Impedance gains validation."""

import numpy as np
import pytest

from controllers import (
    GAIN_BOUNDS,
    PAPER_INITIAL,
    PAPER_OPTIMUM,
    ImpedanceGains,
    InvalidParameterError,
    validate_gain_batch,
)
from envs import get_task
from experiments.paper.tuning import tune_gains


def test_valid_gains():
    g = ImpedanceGains(25, 3, 0)
    np.testing.assert_array_equal(g.as_array(), [25.0, 3.0, 0.0])
    assert ImpedanceGains.from_array([1, 2, 3]) == ImpedanceGains(1.0, 2.0, 3.0)


def test_the_paper_task_searches_table1_s_box():
    """GAIN_BOUNDS is Table 1's box (its values: tests/test_paper.py); the paper task's Bees
    search stays inside it, starts from Table 2's initial gains and can reach the top of k."""
    task = get_task("paper")
    lo, hi = np.array(GAIN_BOUNDS).T
    for g in (PAPER_INITIAL, PAPER_OPTIMUM):  # Table 2's gains lie in the box
        assert np.all(lo <= g.as_array()) and np.all(g.as_array() <= hi)
    seen = []

    def objective(x: np.ndarray) -> np.ndarray:  # cheap: no rollout, only the points
        seen.append(np.array(x))
        return np.abs(x[:, 0] - hi[0])  # pulls k to the top of the box

    res = tune_gains(task, 200, objective=objective)
    points = np.vstack(seen)
    assert np.all(points >= lo) and np.all(points <= hi)
    np.testing.assert_array_equal(points[0], PAPER_INITIAL.as_array())
    assert res.x[0] == pytest.approx(hi[0], abs=0.5)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((-1, 3, 0), "k"),
        ((25, float("nan"), 0), "b"),
        ((25, 3, float("inf")), "i"),
        (("x", 3, 0), "k"),
    ],
)
def test_bad_gain_names_it(args, name):
    with pytest.raises(InvalidParameterError, match=rf"^{name}="):
        ImpedanceGains(*args)


def test_batch_validation():
    np.testing.assert_array_equal(validate_gain_batch([[1, 2, 3]]).shape, (1, 3))
    with pytest.raises(ValueError, match="shape"):
        validate_gain_batch(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"gains\[1\]\.b"):
        validate_gain_batch([[1, 1, 1], [1, -1, 1]])
    with pytest.raises(ValueError, match=r"gains\[0\]\.i"):
        validate_gain_batch([[1, 1, np.nan]])


@pytest.mark.parametrize(
    ("gains", "field"),
    [
        ("abc", "gains"),
        (b"123", "gains"),
        ({"k": 1}, "gains"),
        (None, "gains"),
        ([[True, 2.0, 3.0]], r"gains\[0\]\.k"),
        (np.array([[1.0, 2.0, 0.0], [1.0, 2.0, 1.0]]) * 1j, r"gains\[0\]\.k"),
        ([[1.0, 2.0 + 0j, 0.0]], r"gains\[0\]\.b"),
        (np.array([True, False, True]), r"gains\.k"),
        ([1.0, 2.0, "3"], r"gains\.i"),
        ([[1.0, 2.0], [3.0]], r"gains\[0\]"),
    ],
)
def test_batch_refuses_what_is_not_a_real_number_naming_the_entry(gains, field):
    with pytest.raises(InvalidParameterError, match=rf"^{field}="):
        validate_gain_batch(gains)


@pytest.mark.parametrize("bad", [True, 1 + 0j, np.complex128(2.0), "3", np.bool_(True)])
def test_gains_refuse_bools_complex_and_strings(bad):
    with pytest.raises(InvalidParameterError, match=r"^b="):
        ImpedanceGains(25.0, bad, 0.0)
    with pytest.raises(InvalidParameterError, match=r"^gains"):
        ImpedanceGains.from_array([25.0, bad, 0.0])


def test_evaluate_and_simulate_name_a_bad_gains_or_scenario_argument():
    from envs import Scenario, evaluate, simulate

    short = Scenario().replace(t_contact=0.3, t_push=0.1, t_slide=0.2)
    for fun in (evaluate, simulate):
        with pytest.raises(InvalidParameterError, match=r"^gains="):
            fun("abc", short)
        with pytest.raises(InvalidParameterError, match=r"^gains.*bool"):
            fun([True, 3.0, 0.0], short)
        with pytest.raises(InvalidParameterError, match=r"^gains.*complex"):
            fun(np.array([25.0, 3.0, 0.0]) + 0j, short)
        for scenario in ({"t_contact": 0.3}, {}, "paper"):
            with pytest.raises(InvalidParameterError, match=r"^scenario=.*Scenario"):
                fun([25.0, 3.0, 0.0], scenario)
    np.testing.assert_array_equal(
        evaluate([[25, 3, 0]], short), evaluate(np.array([[25.0, 3.0, 0.0]]), short)
    )  # ints are real numbers
