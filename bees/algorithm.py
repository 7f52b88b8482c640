"""The Bees Algorithm as an ask/tell optimizer (:class:`BeesAlgorithm`).

The algorithm is the basic Bees Algorithm of Pham et al. (2006) with the two options of the
"standard" Bees Algorithm of Pham & Castellani (2009):

1. ``n`` scouts are placed uniformly at random in the box (``x0``, if given, is the first
   of them) and evaluated in one batch.
2. The ``n`` bees are ranked; the best ``m`` positions are the *selected sites*, the best ``e``
   of those the *elite sites*.
3. Each cycle, ``nep`` bees are recruited to every elite patch and ``nsp`` bees to every other
   selected patch; they are sampled uniformly in the patch, a box of half-width ``h`` around
   the site, and clipped to the bounds (``clip=True``, the default, as the bees-algorithm
   package does: a site near the boundary puts recruits exactly on it), or sampled in the
   patch intersected with the bounds (``clip=False``). The remaining ``n - m`` bees scout
   uniformly at random. All of a cycle's candidates form **one batch**.
4. A site moves to the best bee of its patch only if that bee is strictly better, and its
   patch then widens, ``h <- min(grow * h, upper - lower)`` (``grow=1``: it keeps its size,
   the standard Bees Algorithm). Otherwise (Pham & Castellani 2009) its patch shrinks,
   ``h <- shrink * h``, and its
   stagnation counter grows; after ``stlim`` cycles without improvement the site is abandoned:
   it ranks worst and is replaced by a random scout (if more sites are abandoned in one cycle
   than there are scouts, the leftover abandoned patches send all their bees scouting at
   random for one cycle and each takes the best of them as a fresh site). The best-so-far
   solution is stored separately, so abandonment never loses it.
5. Sites and scouts are ranked together, the best ``m`` become the new sites; repeat.

A cycle costs ``e*nep + (m-e)*nsp + (n-m)`` evaluations, 32 with the defaults of Pham et al.
(2006), Table 1 (``n=10, m=7, e=4, nep=5, nsp=3, ngh=0.1``); the batch size is the same every
cycle, which suits batched simulators.

**Patch size.** With ``ngh_mode="relative"`` (default) the initial half-width along dimension
``j`` is ``ngh * (upper[j] - lower[j])``, so one ``ngh`` suits parameters with very different
ranges (the paper's gains span [0, 30] and [0, 5]); ``ngh_mode="absolute"`` takes ``ngh``
(a scalar or one value per dimension) as the half-width itself. A site found by a scout
starts with the initial half-width; a site that moves keeps its current one, widened by
``grow``.

**Defaults for shrink and stlim** (``DEFAULT_SHRINK = DEFAULT_STLIM = "auto"``): both follow
the evaluation budget (``budget``; :func:`bees.minimize` passes its ``max_evals``), see
:mod:`bees.schedule`: the patch must be able to shrink by 1e-4 within half of the
budget's cycles, and a site is abandoned once its patch has shrunk tenfold without an
improvement. At 5 000 evaluations of the Table 1 colony that is ``shrink ~ 0.89, stlim = 20``;
from about 11 500 evaluations on, ``shrink = 0.95, stlim = 45``. The fixed defaults of
earlier versions (0.95 and 30) were tuned at 10^4-10^5 evaluations on :mod:`bees.problems`
and failed at small budgets (Ackley-3 at 5 000 evaluations: 1/10 runs within 1e-3). The
evidence for the rule (BBOB, ``benchmarks/bbob.py``, and the standard functions of
``benchmarks/bees_benchmark.py --standard``) is in ``docs/bbob.md`` and
``benchmarks/README.md``. Numbers still work: ``stlim=None`` disables abandonment,
``shrink=1`` disables shrinking.

**Widening an improving patch** (``DEFAULT_GROW = "auto"``, ``grow = 1 / shrink``,
:func:`bees.schedule.auto_grow`): without it a patch can only narrow, so a site on a slope or
in a valley crawls at the size its patch had when it got there, and a site whose patch has
narrowed cannot leave a local basin. With it the patch size follows the success rate (the
step-size rule of evolution strategies). Chosen on BBOB tuning instances, it took the Table 1
colony from below the bees-algorithm package at d = 5 and 10 to above it in 3 of those 4
(dimension, budget) cells of the published instances (``docs/bbob.md``), at 12-45 % more
evaluations to 1e-3 on smooth 2-6-D problems (``benchmarks/README.md``). ``grow=1`` restores
the earlier behaviour.

**Non-finite values.** NaN, +inf and -inf returned by the objective are all treated as +inf:
they rank worst and never become the best-so-far.

**Resuming.** :meth:`BeesAlgorithm.state_dict` returns a JSON-serializable dict (plain lists,
floats, ints, ``None`` for infinities) holding everything, including the random generator's
``bit_generator.state``; :meth:`BeesAlgorithm.from_state` rebuilds the optimizer, and a run
continued from it is bit-identical to an uninterrupted one.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from bees._validation import (
    as_pairs,
    check_bool,
    check_bounds,
    check_colony,
    check_grow,
    check_ngh,
    check_optional_int,
    check_shrink,
    check_stlim,
    check_x0,
)
from bees.exceptions import BeesValueError
from bees.schedule import DEFAULT_EVALS_PER_DIM, auto_grow, auto_shrink, auto_stlim

__all__ = ["DEFAULT_GROW", "DEFAULT_SHRINK", "DEFAULT_STLIM", "BeesAlgorithm"]

DEFAULT_SHRINK = "auto"
"""Default patch shrink factor: derived from the budget (:func:`bees.schedule.auto_shrink`)."""

DEFAULT_STLIM = "auto"
"""Default abandonment limit: derived from the shrink factor (:func:`bees.schedule.auto_stlim`)."""

DEFAULT_GROW = "auto"
"""Default widening of an improving patch: ``1 / shrink`` (:func:`bees.schedule.auto_grow`)."""

_STATE_VERSION = 1
_INF = np.inf


def _make_rng(seed: Any) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError):
        raise BeesValueError(
            f"seed must be None, a non-negative int or a numpy Generator, got {seed!r}"
        ) from None


def _to_json(value: Any) -> Any:
    """Recursively turn numpy containers into plain Python (for bit-generator states)."""
    if isinstance(value, dict):
        return {str(k): _to_json(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return {"__ndarray__": value.tolist(), "dtype": str(value.dtype)}
    if isinstance(value, list | tuple):
        return [_to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _from_json(value: Any) -> Any:
    if isinstance(value, dict):
        if "__ndarray__" in value:
            return np.asarray(value["__ndarray__"], dtype=value["dtype"])
        return {k: _from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_from_json(v) for v in value]
    return value


def _enc(values: np.ndarray) -> list[Any]:
    """Float array -> nested list with ``None`` for +inf (strict-JSON friendly)."""
    out = values.astype(object)
    out[~np.isfinite(values)] = None
    return out.tolist()


def _dec(values: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    arr = np.array(values, dtype=object)
    if shape is not None:
        arr = arr.reshape(shape)
    arr[np.equal(arr, None)] = _INF
    return arr.astype(float)


class BeesAlgorithm:
    """Bees Algorithm optimizer driven by ``ask()`` / ``tell(x, f)`` (minimization).

    Args:
        bounds: Sequence of ``(low, high)`` pairs, one per dimension (finite, ``low < high``).
        x0: Optional initial point (inside the bounds), evaluated in the first population.
        n: Number of scout bees (population size), ``n >= 1``.
        m: Number of selected sites, ``1 <= m <= n``.
        e: Number of elite sites among them, ``0 <= e <= m``.
        nep: Bees recruited to each elite patch, ``>= 1``.
        nsp: Bees recruited to each other selected patch, ``>= 1``.
        ngh: Initial patch half-width, ``> 0``: a fraction of each dimension's range
            (``ngh_mode="relative"``) or absolute units (``"absolute"``); scalar or one
            value per dimension.
        ngh_mode: ``"relative"`` (default) or ``"absolute"``.
        shrink: Factor in ``(0, 1]`` applied to a patch whose cycle brought no improvement
            (``1`` disables shrinking), or ``"auto"`` (default): derived from ``budget``.
        stlim: Non-improving cycles after which a site is abandoned (``>= 1``), ``None``
            to disable abandonment, or ``"auto"`` (default): derived from the shrink factor.
        grow: Factor ``>= 1`` by which the patch of a site that moved widens (capped at the
            box's range; ``1`` keeps its size, the standard Bees Algorithm), or ``"auto"``
            (default): ``1 / shrink``.
        budget: The number of evaluations the run is expected to last (``>= 1``); only
            ``shrink="auto"`` uses it. ``None`` assumes ``10_000 * d``.
        clip: Sample recruits in the whole patch and clip them to the bounds (default; a
            site on or near the boundary puts recruits exactly on it), or sample the patch
            intersected with the box (``False``, the behaviour before issue 11).
        n_init: Size of the first (random) population, ``>= m``; ``None`` means ``n``.
        restart: What replaces an abandoned site: ``"scout"`` (it ranks worst, so this
            cycle's random scouts take its place; Pham & Castellani 2009) or ``"recruits"``
            (it keeps its rank and its recruits scout the whole box for one cycle, the best
            of them becoming the fresh site; the bees-algorithm package's rule).
        seed: ``None``, an int, or a ``numpy.random.Generator`` (used directly). All
            randomness comes from ``np.random.default_rng(seed)``.

    Raises:
        ValueError: (:class:`bees.BeesValueError`) for any argument outside its range.

    Example:
        >>> opt = BeesAlgorithm([(-5, 5), (-5, 5)], seed=0)
        >>> for _ in range(100):
        ...     x = opt.ask()
        ...     opt.tell(x, (x**2).sum(axis=1))
        >>> bool(opt.best_f < 1e-3)
        True
    """

    def __init__(
        self,
        bounds: Any,
        *,
        x0: Any = None,
        n: int = 10,
        m: int = 7,
        e: int = 4,
        nep: int = 5,
        nsp: int = 3,
        ngh: float | Any = 0.1,
        ngh_mode: Literal["relative", "absolute"] = "relative",
        shrink: float | str = DEFAULT_SHRINK,
        stlim: int | str | None = DEFAULT_STLIM,
        grow: float | str = DEFAULT_GROW,
        seed: int | np.random.Generator | None = None,
        budget: int | None = None,
        clip: bool = True,
        n_init: int | None = None,
        restart: Literal["scout", "recruits"] = "scout",
    ) -> None:
        self._lower, self._upper = check_bounds(bounds)
        self._x0 = check_x0(x0, self._lower, self._upper)
        self.n, self.m, self.e, self.nep, self.nsp = check_colony(n, m, e, nep, nsp)
        self._ngh_arg = np.asarray(ngh, dtype=float) if np.ndim(ngh) else ngh
        self._hw0 = check_ngh(ngh, ngh_mode, self._lower, self._upper)
        self.ngh_mode = ngh_mode
        self._shrink_arg = check_shrink(shrink)
        self._stlim_arg = check_stlim(stlim)
        self._grow_arg = check_grow(grow)
        self.budget = check_optional_int("budget", budget, low=1)
        self.clip = check_bool("clip", clip)
        if restart not in ("scout", "recruits"):
            raise BeesValueError(f"restart must be 'scout' or 'recruits', got {restart!r}")
        self.restart = restart
        self._n_init_arg = check_optional_int("n_init", n_init, low=self.m)
        self.n_init = self.n if n_init is None else self._n_init_arg
        self._rng = _make_rng(seed)
        self._setup()
        self.shrink, self.stlim, self.grow = self._resolve_schedule()
        # Mutable state.
        d, m = self.dim, self.m
        self._x = np.empty((m, d))
        self._f = np.full(m, _INF)
        self._hw = np.empty((m, d))
        self._stag = np.zeros(m, dtype=np.int64)
        self._scouting = np.zeros(m, dtype=bool)
        self._any_scouting = False
        self._best_x = np.full(d, np.nan)
        self._best_f = _INF
        self._nfev = 0
        self._nit = 0
        self._started = False
        self._pending: np.ndarray | None = None
        self._hist = np.empty((64, 2))
        self._nhist = 0

    def _setup(self) -> None:
        """Precompute the constant batch layout (which site owns which row)."""
        d, m, e = self.dim, self.m, self.e
        counts = np.array([self.nep] * e + [self.nsp] * (m - e), dtype=np.int64)
        self._n_recruits = int(counts.sum())
        self._n_scouts = self.n - m
        self._batch = self._n_recruits + self._n_scouts
        self._block_start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._owner = np.concatenate([np.repeat(np.arange(m), counts), np.full(self._n_scouts, m)])
        self._span = self._upper - self._lower
        self._lo_ext = np.empty((m + 1, d))
        self._hi_ext = np.empty((m + 1, d))
        self._lo_ext[m] = self._lower
        self._hi_ext[m] = self._upper
        self._ar_e = np.arange(e)
        self._ar_r = np.arange(m - e)

    def _resolve_schedule(self) -> tuple[float, int | None, float]:
        """The shrink factor, abandonment limit and growth factor in force ("auto" resolved)."""
        shrink = self._shrink_arg
        if shrink == "auto":
            budget = self.budget if self.budget is not None else DEFAULT_EVALS_PER_DIM * self.dim
            shrink = auto_shrink(max(budget - self.n_init, 0) // self._batch)
        stlim = self._stlim_arg
        if stlim == "auto":
            stlim = auto_stlim(float(shrink))
        grow = self._grow_arg
        if grow == "auto":
            grow = auto_grow(float(shrink))
        return float(shrink), stlim, float(grow)

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        """Number of dimensions ``d``."""
        return int(self._lower.size)

    @property
    def bounds(self) -> np.ndarray:
        """The box as a ``(d, 2)`` array of ``[low, high]`` rows."""
        return np.stack([self._lower, self._upper], axis=1)

    @property
    def evals_per_cycle(self) -> int:
        """Evaluations of one foraging cycle: ``e*nep + (m-e)*nsp + (n-m)``."""
        return self._batch

    @property
    def nfev(self) -> int:
        """Number of evaluations told so far."""
        return self._nfev

    @property
    def nit(self) -> int:
        """Number of completed foraging cycles (the initial population is cycle 0)."""
        return self._nit

    @property
    def started(self) -> bool:
        """Whether the initial population has been told."""
        return self._started

    @property
    def best_x(self) -> np.ndarray:
        """Best point evaluated so far (a copy; NaNs before any finite value is seen)."""
        return self._best_x.copy()

    @property
    def best_f(self) -> float:
        """Best (lowest finite) value so far, ``inf`` before any finite value is seen."""
        return float(self._best_f)

    @property
    def sites(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the current sites ``(x (m, d), f (m,), half_width (m, d))``, ranked."""
        return self._x.copy(), self._f.copy(), self._hw.copy()

    @property
    def history(self) -> np.ndarray:
        """Read-only ``(nit + 1, 2)`` array of ``[nfev, best_f]``, one row per told batch."""
        view = self._hist[: self._nhist]
        view.flags.writeable = False
        return view

    # ------------------------------------------------------------------ ask / tell
    def ask(self) -> np.ndarray:
        """Return the next batch of candidates, shape ``(N, d)``.

        The first batch is the initial population (``n`` rows, ``x0`` first if given);
        every later batch is one whole cycle: the recruits of every patch (elite patches
        first, in rank order) followed by the ``n - m`` scouts. Calling ``ask`` again
        before ``tell`` returns the same batch. Rows may be evaluated in any way, but
        they must be told back in this order; a prefix may be told when a budget runs out.
        """
        if self._pending is None:
            self._pending = self._generate()
        return self._pending.copy()

    def _generate(self) -> np.ndarray:
        rng, lower, span = self._rng, self._lower, self._span
        if not self._started:
            if self._x0 is None:
                return lower + rng.random((self.n_init, self.dim)) * span
            rest = lower + rng.random((self.n_init - 1, self.dim)) * span
            return np.concatenate([self._x0[None, :], rest])
        m = self.m
        lo, hi = self._lo_ext, self._hi_ext
        if self.clip:  # the whole patch, clipped afterwards (bees-algorithm's convention)
            np.subtract(self._x, self._hw, out=lo[:m])
            np.add(self._x, self._hw, out=hi[:m])
        else:  # the patch intersected with the box
            np.maximum(self._x - self._hw, lower, out=lo[:m])
            np.minimum(self._x + self._hw, self._upper, out=hi[:m])
        if self._any_scouting:
            lo[:m][self._scouting] = lower
            hi[:m][self._scouting] = self._upper
        low = lo[self._owner]
        x = hi[self._owner]
        x -= low
        x *= rng.random(x.shape)
        x += low
        if self.clip:
            return np.clip(x, lower, self._upper, out=x)
        # Rounding in low + u*(high-low) could land one ulp past the upper bound.
        return np.minimum(x, self._upper, out=x)

    def tell(self, x: Any, f: Any) -> None:
        """Report the values ``f`` of the batch ``x`` returned by :meth:`ask`.

        Args:
            x: The asked rows (or the first ``k`` of them), shape ``(k, d)``. The points
                actually evaluated may be passed (e.g. after rounding); row ``i`` must
                still correspond to asked row ``i``.
            f: Their objective values, shape ``(k,)``. NaN and ±inf count as +inf.

        Raises:
            RuntimeError: If no batch is pending (call :meth:`ask` first).
            ValueError: If the shapes do not match the pending batch.
        """
        pending = self._pending
        if pending is None:
            raise RuntimeError("tell() called without a pending batch; call ask() first")
        x = np.asarray(x, dtype=float)
        f = np.asarray(f, dtype=float)
        k = x.shape[0] if x.ndim == 2 else -1
        if x.ndim != 2 or x.shape[1] != self.dim or not 1 <= k <= pending.shape[0]:
            raise BeesValueError(
                f"x must have shape (k, {self.dim}) with 1 <= k <= {pending.shape[0]} "
                f"(the asked batch or a prefix of it), got {x.shape}"
            )
        if f.shape != (k,):
            raise BeesValueError(f"f must have shape ({k},) to match x, got {f.shape}")
        f = np.where(np.isfinite(f), f, _INF)
        i = int(f.argmin())
        # no finite value yet: the first point told stands as best, so x is never NaN
        if f[i] < self._best_f or self._nfev == 0:
            self._best_f = float(f[i])
            self._best_x = x[i].copy()
        self._nfev += k
        if k < pending.shape[0]:  # a cut batch: pad the untold rows as never evaluated
            xs = pending.copy()
            xs[:k] = x
            fs = np.full(pending.shape[0], _INF)
            fs[:k] = f
            x, f = xs, fs
        if self._started:
            self._update(x, f, k)
            self._nit += 1
        else:
            order = np.argsort(f, kind="stable")[: self.m]
            self._x = x[order]
            self._f = f[order]
            self._hw = np.tile(self._hw0, (self.m, 1))
            self._started = True
        self._pending = None
        self._record()

    def _update(self, x: np.ndarray, f: np.ndarray, k: int) -> None:
        m, e, nep, nsp, nr = self.m, self.e, self.nep, self.nsp, self._n_recruits
        # Best recruit of every patch (blocks of nep rows, then blocks of nsp rows).
        fe = f[: e * nep].reshape(e, nep)
        fo = f[e * nep : nr].reshape(m - e, nsp)
        ie = fe.argmin(axis=1)
        io = fo.argmin(axis=1)
        best = np.concatenate([fe[self._ar_e, ie], fo[self._ar_r, io]])
        rows = np.concatenate([ie + self._ar_e * nep, io + e * nep + self._ar_r * nsp])
        improved = best < self._f
        scouting = self._scouting
        any_scouting = self._any_scouting
        if any_scouting:
            improved |= scouting
        if k < self._batch:  # patches with no evaluated recruit are left untouched
            searched = self._block_start < k
            improved &= searched
            fail = ~improved & searched
        else:
            fail = ~improved
        self._x[improved] = x[rows[improved]]
        self._f[improved] = best[improved]
        self._stag[improved] = 0
        if self.grow != 1.0:  # a scouted site gets the initial patch below instead
            widen = improved & ~scouting if any_scouting else improved
            self._hw[widen] = np.minimum(self._hw[widen] * self.grow, self._span)
        if any_scouting:
            self._hw[scouting & improved] = self._hw0
            scouting[:] = False
            self._any_scouting = False
        if self.shrink != 1.0:
            self._hw[fail] *= self.shrink
        self._stag[fail] += 1
        f_rank = self._f
        if self.stlim is not None:
            abandoned = self._stag >= self.stlim
            if abandoned.any():
                scouting |= abandoned
                self._any_scouting = True
                if self.restart == "scout":  # ranks worst: this cycle's scouts replace it
                    self._f[abandoned] = _INF
                self._stag[abandoned] = 0
        # Rank sites and this cycle's scouts together; the best m are the new sites.
        fs = f[nr:]
        if fs.size:
            pool_f = np.concatenate([f_rank, fs])
        else:
            pool_f = f_rank
        order = np.argsort(pool_f, kind="stable")[:m]
        if order[-1] == m - 1 and np.all(order[:-1] < order[1:]):
            return  # already ranked and no scout got in
        ns = fs.size
        self._x = np.concatenate([self._x, x[nr:]])[order]
        self._f = pool_f[order]
        self._hw = np.concatenate([self._hw, np.broadcast_to(self._hw0, (ns, self.dim))])[order]
        self._stag = np.concatenate([self._stag, np.zeros(ns, dtype=np.int64)])[order]
        self._scouting = np.concatenate([scouting, np.zeros(ns, dtype=bool)])[order]
        self._any_scouting = bool(self._scouting.any())

    def _record(self) -> None:
        if self._nhist == self._hist.shape[0]:
            grown = np.empty((2 * self._nhist, 2))
            grown[: self._nhist] = self._hist[: self._nhist]
            self._hist = grown
        self._hist[self._nhist, 0] = self._nfev
        self._hist[self._nhist, 1] = self._best_f
        self._nhist += 1

    # ------------------------------------------------------------------ state
    def state_dict(self) -> dict[str, Any]:
        """Return the complete state as a JSON-serializable dict.

        Contains only dicts, lists, strings, ints, floats, bools and ``None`` (which stands
        for +inf in value arrays), so ``json.loads(json.dumps(s))`` round-trips exactly.
        The random generator's ``bit_generator.state`` is included.
        """
        ngh = self._ngh_arg
        return {
            "version": _STATE_VERSION,
            "params": {
                "bounds": as_pairs(self._lower, self._upper),
                "x0": None if self._x0 is None else self._x0.tolist(),
                "n": self.n,
                "m": self.m,
                "e": self.e,
                "nep": self.nep,
                "nsp": self.nsp,
                "ngh": ngh.tolist() if isinstance(ngh, np.ndarray) else float(ngh),
                "ngh_mode": self.ngh_mode,
                "shrink": self._shrink_arg,
                "stlim": self._stlim_arg,
                "grow": self._grow_arg,
                "budget": self.budget,
                "clip": self.clip,
                "n_init": self._n_init_arg,
                "restart": self.restart,
            },
            "rng": {
                "bit_generator": type(self._rng.bit_generator).__name__,
                "state": _to_json(self._rng.bit_generator.state),
            },
            "started": self._started,
            "nfev": self._nfev,
            "nit": self._nit,
            "x": self._x.tolist(),
            "f": _enc(self._f),
            "half_width": self._hw.tolist(),
            "stagnation": self._stag.tolist(),
            "scouting": self._scouting.tolist(),
            "best_x": _enc(self._best_x),
            "best_f": None if not np.isfinite(self._best_f) else float(self._best_f),
            "pending": None if self._pending is None else self._pending.tolist(),
            "history": _enc(self._hist[: self._nhist]),
        }

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> BeesAlgorithm:
        """Rebuild an optimizer from :meth:`state_dict` output (e.g. after a JSON trip).

        Raises:
            ValueError: If the dict is not a valid state of this version.
        """
        try:
            if state["version"] != _STATE_VERSION:
                raise BeesValueError(
                    f"state version must be {_STATE_VERSION}, got {state['version']!r}"
                )
            p = state["params"]
            bitgen = getattr(np.random, state["rng"]["bit_generator"])()
            bitgen.state = _from_json(state["rng"]["state"])
            opt = cls(
                p["bounds"],
                x0=p["x0"],
                n=p["n"],
                m=p["m"],
                e=p["e"],
                nep=p["nep"],
                nsp=p["nsp"],
                ngh=p["ngh"],
                ngh_mode=p["ngh_mode"],
                shrink=p["shrink"],
                stlim=p["stlim"],
                grow=p.get("grow", 1.0),  # states of version 1.x before grow: no widening
                seed=np.random.Generator(bitgen),
                budget=p.get("budget"),
                clip=p.get("clip", False),
                n_init=p.get("n_init"),
                restart=p.get("restart", "scout"),
            )
            m, d = opt.m, opt.dim
            opt._started = bool(state["started"])
            opt._nfev = int(state["nfev"])
            opt._nit = int(state["nit"])
            if opt._started:
                opt._x = np.array(state["x"], dtype=float).reshape(m, d)
                opt._f = _dec(state["f"], (m,))
                opt._hw = np.array(state["half_width"], dtype=float).reshape(m, d)
                opt._stag = np.array(state["stagnation"], dtype=np.int64).reshape(m)
                opt._scouting = np.array(state["scouting"], dtype=bool).reshape(m)
                opt._any_scouting = bool(opt._scouting.any())
            best_x = np.array(state["best_x"], dtype=object)
            best_x[np.equal(best_x, None)] = np.nan
            opt._best_x = best_x.astype(float).reshape(d)
            opt._best_f = _INF if state["best_f"] is None else float(state["best_f"])
            pending = state["pending"]
            opt._pending = None if pending is None else np.array(pending, dtype=float)
            hist = state["history"]
            opt._hist = np.empty((max(64, 2 * len(hist)), 2))
            if hist:
                opt._hist[: len(hist)] = _dec(hist, (len(hist), 2))
            opt._nhist = len(hist)
        except (KeyError, TypeError, AttributeError) as exc:
            raise BeesValueError(f"state is not a valid BeesAlgorithm state: {exc!r}") from exc
        return opt
