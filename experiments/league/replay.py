"""A league run's evaluations logged as they happen, so a stopped run resumes where it stopped.

Every optimizer of the league is deterministic given its seed: started again, it asks the same
points in the same order. ``ReplayLog`` wraps a run's objective and appends each batch it
evaluates (points, values, the run's seconds so far) to a JSON-lines file. A rerun of the same
job answers its batches from that file while they are the same points, bit for bit, instead of
rolling them out again, then evaluates on. The numbers are the uninterrupted run's by
construction; only the optimizer's own work is repeated.

Before a log is trusted, its first point is rolled out again and must give its logged value
to the task's reproduction tolerance: a log written by code whose task has changed since is
dropped, as a finished run of that task would be rerun (``jobs.stale_keys``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from experiments.io import read_jsonl

__all__ = ["ReplayLog"]


class ReplayLog:
    """``fun`` (a batch of points -> values) that logs its batches to ``path`` and replays them.

    Args:
        fun: the run's objective, (n, d) -> (n,).
        path: the log; a missing file starts an empty one.
        rtol: how closely the log's first value must come out again for the log to be used.
    """

    def __init__(self, fun: Callable[[np.ndarray], np.ndarray], path: Path, rtol: float) -> None:
        self.fun = fun
        self.path = Path(path)
        #: the batches so far, in order: {"x": points, "f": values, "s": the run's seconds}
        self.entries: list[dict] = [entry for _, entry in read_jsonl(self.path)]
        if self.entries and not self._reproduces(rtol):
            self.entries = []
        self._rewrite()  # drops a torn last line, or a log that no longer holds
        self._next = 0
        self.replayed = 0  #: evaluations answered from the log
        self._before = 0.0  # the logged run's seconds up to its last replayed batch
        self._since = time.perf_counter()

    def _reproduces(self, rtol: float) -> bool:
        first = self.entries[0]
        x = np.asarray(first["x"], dtype=float)[:1]
        now = float(np.asarray(self.fun(x), dtype=float)[0])
        then = float(first["f"][0])
        return bool(np.isclose(now, then, rtol=rtol, atol=0.0) or (now == then))

    def _rewrite(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text("".join(json.dumps(e) + "\n" for e in self.entries))

    def seconds(self) -> float:
        """The run's seconds of evaluation so far, those before a stop included."""
        return self._before + time.perf_counter() - self._since

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self._next < len(self.entries):
            entry = self.entries[self._next]
            logged = np.asarray(entry["x"], dtype=float)
            if logged.shape == x.shape and np.array_equal(logged, x):
                self._next += 1
                self.replayed += x.shape[0]
                self._before, self._since = float(entry["s"]), time.perf_counter()
                return np.asarray(entry["f"], dtype=float)
            self.entries = self.entries[: self._next]  # another run from here: its rest is not ours
            self._rewrite()
        f = np.asarray(self.fun(x), dtype=float)
        entry = {"x": x.tolist(), "f": f.reshape(-1).tolist(), "s": self.seconds()}
        self.entries.append(entry)
        self._next = len(self.entries)
        with self.path.open("a") as fh:  # a killed process keeps what it flushed
            fh.write(json.dumps(entry) + "\n")
        return f
