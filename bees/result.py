"""The result object of :func:`bees.minimize` (:class:`BeesResult`).

Modelled on ``scipy.optimize.OptimizeResult``: attribute access (``res.x``) and item access
(``res["x"]``) both work.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from bees.algorithm import BeesAlgorithm

__all__ = ["BeesResult", "Status"]


class Status(IntEnum):
    """Why a run stopped (``BeesResult.status``)."""

    RUNNING = -1
    """A callback snapshot: the run is still in progress."""
    TARGET = 0
    """The best value reached ``target``."""
    MAX_EVALS = 1
    """``max_evals`` evaluations were spent."""
    MAX_ITER = 2
    """``max_iter`` foraging cycles were completed."""
    CALLBACK = 3
    """The callback returned True."""


@dataclass(repr=False, eq=False)
class BeesResult:
    """Outcome (or callback snapshot) of a Bees Algorithm run.

    Attributes:
        x: Best point found, shape ``(d,)``; the first point evaluated if ``fun`` never
            returned a finite value.
        fun: Its value (``inf`` if ``fun`` never returned a finite value).
        nfev: Number of objective evaluations (calls, or rows when vectorized).
        nit: Number of foraging cycles after the initial population.
        success: False if a ``target`` was given and not reached, or if ``fun`` never
            returned a finite value.
        message: Why the run stopped, in words.
        history: ``(nit + 1, 2)`` array of ``[nfev, best_f]`` after the initial population
            and after every cycle; ``best_f`` never increases.
        status: A :class:`Status` code.
    """

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    success: bool
    message: str
    history: np.ndarray
    status: Status = Status.RUNNING
    _algorithm: BeesAlgorithm | None = field(default=None, compare=False)

    @classmethod
    def from_algorithm(
        cls, algorithm: BeesAlgorithm, *, success: bool, message: str, status: Status
    ) -> BeesResult:
        """Snapshot the best-so-far of ``algorithm``."""
        return cls(
            x=algorithm.best_x,
            fun=algorithm.best_f,
            nfev=algorithm.nfev,
            nit=algorithm.nit,
            success=success,
            message=message,
            history=algorithm.history,
            status=status,
            _algorithm=algorithm,
        )

    def state_dict(self) -> dict[str, Any]:
        """JSON-serializable optimizer state at the time of this result, for resuming.

        Pass it to ``bees.minimize(..., state=...)`` or ``BeesAlgorithm.from_state``. For a
        callback snapshot, call it inside the callback (the run moves on afterwards).

        Raises:
            RuntimeError: If the optimizer has moved on since this result was made.
        """
        alg = self._algorithm
        if alg is None:
            raise RuntimeError("this result carries no optimizer state")
        if alg.nfev != self.nfev or alg.nit != self.nit:
            raise RuntimeError(
                "the optimizer has moved on since this snapshot; call state_dict() inside "
                "the callback"
            )
        return alg.state_dict()

    def keys(self) -> list[str]:
        """Public field names, as for ``OptimizeResult``."""
        return [f.name for f in fields(self) if not f.name.startswith("_")]

    def __getitem__(self, key: str) -> Any:
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def __repr__(self) -> str:
        x = np.array2string(np.asarray(self.x), precision=6, separator=", ")
        return (
            f"BeesResult(message={self.message!r}, success={self.success}, "
            f"status={self.status.name}, fun={self.fun!r}, x={x}, nfev={self.nfev}, "
            f"nit={self.nit}, history=<{len(self.history)} rows>)"
        )
