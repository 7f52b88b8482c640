"""The public error of the :mod:`bees` package.

:class:`BeesValueError` is a :class:`ValueError`, so ``except ValueError`` keeps working; its
message names the parameter, the allowed range and the value received.
"""

from __future__ import annotations

__all__ = ["BeesValueError"]


class BeesValueError(ValueError):
    """An argument of the Bees Algorithm is outside its allowed range."""
