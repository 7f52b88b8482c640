"""Tests for bees.algorithm (BeesAlgorithm: ask/tell, the cycle, state_dict/from_state)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bees import BeesAlgorithm
from bees.problems import sphere

BOUNDS = [(-5.0, 5.0), (0.0, 30.0)]


def _cycle(opt: BeesAlgorithm, fun=sphere) -> np.ndarray:
    x = opt.ask()
    opt.tell(x, fun(x))
    return x


def test_first_batch_is_n_scouts_with_x0_first() -> None:
    opt = BeesAlgorithm(BOUNDS, x0=[1.0, 2.0], n=10, seed=0)
    x = opt.ask()
    assert x.shape == (10, 2)
    np.testing.assert_array_equal(x[0], [1.0, 2.0])
    assert np.all((x >= opt.bounds[:, 0]) & (x <= opt.bounds[:, 1]))


def test_n_init_sets_the_first_population() -> None:
    opt = BeesAlgorithm(BOUNDS, x0=[1.0, 2.0], n_init=32, seed=0)
    x = opt.ask()
    assert x.shape == (32, 2)
    np.testing.assert_array_equal(x[0], [1.0, 2.0])
    opt.tell(x, sphere(x))
    # The best m of the 32 become the sites.
    np.testing.assert_array_equal(opt.sites[1], np.sort(sphere(x))[: opt.m])
    assert opt.ask().shape == (32, 2) and opt.nfev == 32


def test_clip_puts_recruits_of_a_boundary_site_on_the_bound() -> None:
    # A linear slope: the optimum is the corner (5, 30). Clipped recruits land on the
    # bounds exactly; sampling patch-and-box never does (with probability 1).
    def slope(x: np.ndarray) -> np.ndarray:
        return -x[:, 0] / 10.0 - x[:, 1] / 30.0

    on_bound = {}
    for clip in (True, False):
        opt = BeesAlgorithm(BOUNDS, clip=clip, seed=2)
        hits = 0
        for _ in range(40):
            x = _cycle(opt, slope)
            assert np.all((x >= opt.bounds[:, 0]) & (x <= opt.bounds[:, 1]))
            hits += int(np.sum(x[:, 0] == 5.0))
        on_bound[clip] = hits
        if clip:
            np.testing.assert_array_equal(opt.best_x, [5.0, 30.0])
    assert on_bound[True] > 0 and on_bound[False] == 0


def test_paper_cycle_costs_32_evaluations() -> None:
    opt = BeesAlgorithm(BOUNDS, seed=0)
    assert opt.evals_per_cycle == 4 * 5 + 3 * 3 + 3 == 32
    _cycle(opt)
    for _ in range(5):
        x = _cycle(opt)
        assert x.shape == (32, 2)
    assert opt.nfev == 10 + 5 * 32
    assert opt.nit == 5


def test_ask_twice_returns_the_same_batch_and_tell_needs_ask() -> None:
    opt = BeesAlgorithm(BOUNDS, seed=0)
    with pytest.raises(RuntimeError):
        opt.tell(np.zeros((1, 2)), np.zeros(1))
    np.testing.assert_array_equal(opt.ask(), opt.ask())


def test_recruits_lie_in_their_patch_and_scouts_anywhere() -> None:
    opt = BeesAlgorithm(BOUNDS, ngh=0.1, shrink=1.0, stlim=None, seed=1)
    _cycle(opt)
    sx, _, hw = opt.sites
    np.testing.assert_allclose(hw, np.tile([1.0, 3.0], (7, 1)))  # 0.1 * range
    x = opt.ask()
    counts = [5] * 4 + [3] * 3
    start = 0
    for i, c in enumerate(counts):
        block = x[start : start + c]
        assert np.all(np.abs(block - sx[i]) <= hw[i] + 1e-12)
        start += c
    assert start == 29 and x.shape[0] == 32


def test_absolute_ngh_mode() -> None:
    opt = BeesAlgorithm(BOUNDS, ngh=[0.5, 2.0], ngh_mode="absolute", seed=0)
    _cycle(opt)
    np.testing.assert_allclose(opt.sites[2], np.tile([0.5, 2.0], (7, 1)))


@pytest.mark.parametrize(("grow", "widened"), [("auto", 0.2), (1.0, 0.1), (1.5, 0.15)])
def test_site_moves_only_on_strict_improvement_and_patch_shrinks(
    grow: float | str, widened: float
) -> None:
    opt = BeesAlgorithm(
        [(-1.0, 1.0)], n=1, m=1, e=1, nep=4, nsp=1, shrink=0.5, stlim=None, grow=grow, seed=0
    )
    assert opt.grow == (2.0 if grow == "auto" else grow)  # "auto" is 1 / shrink
    opt.ask()
    opt.tell(np.array([[0.3]]), np.array([1.0]))
    x = opt.ask()
    opt.tell(x, np.full(4, 1.0))  # equal is not better: stay, shrink
    sx, sf, hw = opt.sites
    np.testing.assert_array_equal(sx, [[0.3]])
    np.testing.assert_allclose(hw, [[0.5 * 0.2]])
    x = opt.ask()
    opt.tell(x, np.array([2.0, 0.5, 0.7, 3.0]))  # strictly better: move, widen by grow
    sx, sf, hw = opt.sites
    np.testing.assert_array_equal(sx, x[1:2])
    np.testing.assert_array_equal(sf, [0.5])
    np.testing.assert_allclose(hw, [[widened]])


def test_an_improving_patch_widens_at_most_to_the_range() -> None:
    opt = BeesAlgorithm([(0.0, 4.0)], n=1, m=1, e=1, nep=2, nsp=1, shrink=0.5, stlim=None, seed=0)
    opt.ask()
    opt.tell(np.array([[2.0]]), np.array([10.0]))
    sizes = []
    for value in (9.0, 8.0, 7.0, 6.0):  # every cycle improves: 0.4 -> 0.8 -> 1.6 -> 3.2 -> 4
        x = opt.ask()
        opt.tell(x, np.array([value, value + 1]))
        sizes.append(float(opt.sites[2][0, 0]))
    np.testing.assert_allclose(sizes, [0.8, 1.6, 3.2, 4.0])


def test_non_finite_values_rank_worst_and_never_become_best() -> None:
    opt = BeesAlgorithm([(-1.0, 1.0)] * 2, n=4, m=2, e=1, nep=2, nsp=2, seed=0)
    x = opt.ask()
    opt.tell(x, np.array([np.nan, -np.inf, 5.0, np.inf]))
    assert opt.best_f == 5.0
    np.testing.assert_array_equal(opt.best_x, x[2])
    np.testing.assert_array_equal(opt.sites[0][0], x[2])
    x = opt.ask()
    opt.tell(x, np.full(x.shape[0], -np.inf))
    assert opt.best_f == 5.0


def test_all_non_finite_keeps_running() -> None:
    opt = BeesAlgorithm([(-1.0, 1.0)] * 2, seed=0)
    assert np.all(np.isnan(opt.best_x))  # nothing evaluated yet
    first = None
    for _ in range(3):
        x = opt.ask()
        first = x[0].copy() if first is None else first
        opt.tell(x, np.full(x.shape[0], np.nan))
    assert opt.best_f == np.inf
    np.testing.assert_array_equal(opt.best_x, first)  # a point evaluated, never NaN


def test_abandonment_never_loses_the_best() -> None:
    opt = BeesAlgorithm([(-1.0, 1.0)] * 2, n=3, m=1, e=1, nep=2, nsp=1, stlim=2, seed=0)
    x = opt.ask()
    f = np.array([0.0, 1.0, 2.0])
    opt.tell(x, f)
    best = x[0].copy()
    for _ in range(6):  # nothing ever improves: the site is abandoned and replaced
        x = opt.ask()
        opt.tell(x, np.full(x.shape[0], 10.0))
    assert opt.best_f == 0.0
    np.testing.assert_array_equal(opt.best_x, best)
    assert not np.any(np.all(opt.sites[0] == best, axis=1))


def test_abandoned_site_is_replaced_by_a_scout() -> None:
    opt = BeesAlgorithm([(0.0, 1.0)], n=2, m=1, e=1, nep=3, nsp=1, stlim=1, seed=3)
    x = opt.ask()
    opt.tell(x, np.array([0.0, 1.0]))
    x = opt.ask()  # 3 recruits + 1 scout
    opt.tell(x, np.array([5.0, 5.0, 5.0, 7.0]))  # no improvement -> abandoned at stlim=1
    sx, sf, hw = opt.sites
    np.testing.assert_array_equal(sx, x[3:4])  # the scout took the slot
    np.testing.assert_array_equal(sf, [7.0])
    np.testing.assert_allclose(hw, [[0.1]])


def test_restart_recruits_keeps_the_slot_and_scouts_with_its_recruits() -> None:
    opt = BeesAlgorithm(
        [(0.0, 1.0)], n=2, m=1, e=1, nep=3, nsp=1, stlim=1, shrink=0.5, restart="recruits", seed=3
    )
    x = opt.ask()
    opt.tell(x, np.array([0.0, 1.0]))
    x = opt.ask()
    opt.tell(x, np.array([5.0, 5.0, 5.0, 4.0]))  # abandoned; the scout (4.0) does not replace it
    np.testing.assert_array_equal(opt.sites[1], [0.0])  # still ranked by its value
    x = opt.ask()  # its 3 recruits now scout the whole box
    opt.tell(x, np.array([8.0, 6.0, 7.0, 9.0]))
    sx, sf, hw = opt.sites
    np.testing.assert_array_equal(sx, x[1:2])  # the best recruit is the fresh site...
    np.testing.assert_array_equal(sf, [6.0])  # ...even though worse than the abandoned one
    np.testing.assert_allclose(hw, [[0.1]])  # with the initial patch
    assert opt.best_f == 0.0
    with pytest.raises(ValueError, match="restart must be 'scout' or 'recruits'"):
        BeesAlgorithm([(0.0, 1.0)], restart="random")


def test_more_abandoned_sites_than_scouts_rescout_their_slot() -> None:
    opt = BeesAlgorithm([(0.0, 1.0)], n=2, m=2, e=0, nep=1, nsp=3, stlim=1, seed=3)
    x = opt.ask()
    opt.tell(x, np.array([0.0, 1.0]))
    x = opt.ask()
    opt.tell(x, np.full(6, 9.0))  # both sites abandoned, no scouts to replace them
    x = opt.ask()  # both slots send their bees scouting over the whole box
    assert x.shape == (6, 1)
    opt.tell(x, np.arange(6.0) + 3.0)
    sf = opt.sites[1]
    np.testing.assert_array_equal(np.sort(sf), [3.0, 6.0])
    assert opt.best_f == 0.0


def test_tell_accepts_a_prefix_and_counts_it() -> None:
    opt = BeesAlgorithm(BOUNDS, seed=0)
    _cycle(opt)
    x = opt.ask()
    opt.tell(x[:7], sphere(x[:7]))
    assert opt.nfev == 17
    with pytest.raises(ValueError, match="x must have shape"):
        opt.ask()
        opt.tell(np.zeros((40, 2)), np.zeros(40))


def test_tell_checks_shapes() -> None:
    opt = BeesAlgorithm(BOUNDS, seed=0)
    x = opt.ask()
    with pytest.raises(ValueError, match="f must have shape"):
        opt.tell(x, np.zeros(3))
    with pytest.raises(ValueError, match="x must have shape"):
        opt.tell(x[:, :1], np.zeros(10))


def test_history_is_one_row_per_batch_and_never_increases() -> None:
    opt = BeesAlgorithm(BOUNDS, seed=5)
    for _ in range(80):
        _cycle(opt)
    h = opt.history
    assert h.shape == (80, 2)
    np.testing.assert_array_equal(h[:, 0], 10 + 32 * np.arange(80))
    assert np.all(np.diff(h[:, 1]) <= 0)


def _run(opt: BeesAlgorithm, cycles: int) -> None:
    for _ in range(cycles):
        _cycle(opt)


@pytest.mark.parametrize("pending", [False, True])
def test_state_dict_json_round_trip_is_bit_identical(pending: bool) -> None:
    kwargs = {"x0": [0.5, 3.0], "stlim": 3, "shrink": 0.7, "seed": 11, "clip": True, "n_init": 20}
    ref = BeesAlgorithm(BOUNDS, **kwargs)
    _run(ref, 60)
    opt = BeesAlgorithm(BOUNDS, **kwargs)
    _run(opt, 25)
    if pending:
        opt.ask()
    text = json.dumps(opt.state_dict(), allow_nan=False)  # strict JSON
    del opt
    resumed = BeesAlgorithm.from_state(json.loads(text))
    _run(resumed, 35)
    np.testing.assert_array_equal(resumed.best_x, ref.best_x)
    assert resumed.best_f == ref.best_f
    np.testing.assert_array_equal(resumed.history, ref.history)
    for a, b in zip(resumed.sites, ref.sites, strict=True):
        np.testing.assert_array_equal(a, b)
    assert resumed.state_dict() == ref.state_dict()


def test_a_state_saved_before_grow_existed_resumes_without_widening() -> None:
    kwargs = {"seed": 5, "shrink": 0.8, "stlim": 4, "grow": 1.0}
    ref = BeesAlgorithm(BOUNDS, **kwargs)
    _run(ref, 30)
    opt = BeesAlgorithm(BOUNDS, **kwargs)
    _run(opt, 10)
    state = opt.state_dict()
    del state["params"]["grow"]  # what a checkpoint of the earlier version holds
    resumed = BeesAlgorithm.from_state(state)
    assert resumed.grow == 1.0
    _run(resumed, 20)
    np.testing.assert_array_equal(resumed.history, ref.history)


def test_state_dict_with_other_bit_generator_and_unstarted() -> None:
    rng = np.random.Generator(np.random.MT19937(7))
    opt = BeesAlgorithm(BOUNDS, seed=rng)
    state = json.loads(json.dumps(opt.state_dict()))
    a = BeesAlgorithm.from_state(state).ask()
    np.testing.assert_array_equal(a, opt.ask())


def test_from_state_rejects_garbage() -> None:
    with pytest.raises(ValueError, match="state"):
        BeesAlgorithm.from_state({"version": 1})
    with pytest.raises(ValueError, match="version"):
        BeesAlgorithm.from_state({"version": 99})


def test_generator_seed_is_used_directly() -> None:
    a = BeesAlgorithm(BOUNDS, seed=np.random.default_rng(3)).ask()
    b = BeesAlgorithm(BOUNDS, seed=3).ask()
    np.testing.assert_array_equal(a, b)


@settings(max_examples=30, deadline=None)
@given(
    clip=st.booleans(),
    d=st.integers(1, 5),
    data=st.data(),
    seed=st.integers(0, 2**32 - 1),
    colony=st.tuples(st.integers(1, 6), st.integers(1, 6), st.integers(1, 4), st.integers(1, 4)),
)
def test_samples_always_in_bounds(
    clip: bool, d: int, data: st.DataObject, seed: int, colony
) -> None:
    lows = data.draw(st.lists(st.floats(-1e6, 1e6), min_size=d, max_size=d))
    widths = data.draw(st.lists(st.floats(1e-6, 1e6), min_size=d, max_size=d))
    bounds = [(lo, lo + w) for lo, w in zip(lows, widths, strict=True)]
    lower, upper = np.array(bounds).T
    if np.any(lower >= upper):
        return
    extra, m, e, nep = colony
    ngh = data.draw(st.floats(1e-3, 2.0))
    opt = BeesAlgorithm(
        bounds,
        n=m + extra - 1,
        m=m,
        e=min(e, m),
        nep=nep,
        nsp=2,
        ngh=ngh,
        stlim=2,
        seed=seed,
        clip=clip,
    )
    for _ in range(6):
        x = opt.ask()
        assert np.all((x >= lower) & (x <= upper))
        opt.tell(x, np.sum(((x - lower) / (upper - lower) - 0.3) ** 2, axis=1))
