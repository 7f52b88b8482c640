"""The checks of plain arguments that every package shares (ints, seeds, threads, reals).

One rule at every public boundary (``simulate``, ``evaluate``, ``task_objective``, both envs'
constructors and ``reset``): an integer argument is a Python ``int`` or a NumPy integer scalar
(``np.int64``, ``np.uint64``, ...); a ``bool``, a float (even ``2.0``), a string or an array is
refused with an error naming the field and the allowed range, never converted.
"""

from __future__ import annotations

import os

import numpy as np

from controllers.exceptions import InvalidParameterError

#: Seeds are 64-bit: every int in [0, SEED_END) gives its own noise stream.
SEED_END = 2**64
SEED_RANGE = "an int in [0, 2**64) (a Python or NumPy integer, not a bool, float or array)"


def is_integer(value: object) -> bool:
    """Whether ``value`` is a Python or NumPy integer scalar (a bool is not)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_real(value: object) -> bool:
    """Whether ``value`` is a real number: int or float (NumPy's too), not a bool or complex."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def real_array(value: object, field: str, allowed: str, names: tuple[str, ...] = ()) -> np.ndarray:
    """``value`` as a float array when every entry is a real number; else names the entry.

    ``names`` label the last axis (a law's parameter names) in the error; without them the
    entry is named by its index (``gains[1][2]``).

    Raises:
        InvalidParameterError: ``value`` is a string, a dict, None or ragged, or an entry is
            not a real number (a bool, a complex or a string is refused, not converted).
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(float, copy=False)
    if isinstance(value, str | bytes | dict) or value is None:
        raise InvalidParameterError(field, value, allowed)
    try:
        obj = np.asarray(value, dtype=object)
    except (TypeError, ValueError):  # a ragged nest of sequences
        raise InvalidParameterError(field, value, allowed) from None
    for index, entry in np.ndenumerate(obj):
        if not is_real(entry):
            n = len(names)
            if obj.ndim == 2 and obj.shape[1] == n:
                where = f"[{index[0]}].{names[index[1]]}"
            elif obj.shape == (n,):
                where = f".{names[index[0]]}"
            else:
                where = "".join(f"[{i}]" for i in index)
            kind = type(entry).__name__
            raise InvalidParameterError(f"{field}{where}", entry, f"a real number, not a {kind}")
    return obj.astype(float)


def check_int(value: object, field: str, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as an int in [``minimum``, ``maximum``] (a bool or a float is refused).

    Raises:
        InvalidParameterError: naming ``field`` and the allowed range.
    """
    if not is_integer(value) or value < minimum or (maximum is not None and value > maximum):
        allowed = f"an int >= {minimum}" if maximum is None else f"an int in [{minimum}, {maximum}]"
        raise InvalidParameterError(field, value, allowed + " (not a bool or a float)")
    return int(value)


def check_seed(seed: object, field: str = "seed", required: bool = False, why: str = "") -> int:
    """A seed: an int in [0, 2**64) (None gives 0 unless ``required``).

    Every such seed gives its own noise (``controllers.native`` passes all 64 bits).

    Args:
        why: for a required seed, what it draws; a missing one's error says so.

    Raises:
        InvalidParameterError: naming ``field`` and the range.
    """
    if seed is None:
        if not required:
            return 0
        if why:
            raise InvalidParameterError(field, seed, f"{SEED_RANGE}, required: {why}")
    if not is_integer(seed) or not 0 <= seed < SEED_END:
        raise InvalidParameterError(field, seed, SEED_RANGE)
    return int(seed)


def check_threads(threads: object, field: str = "threads") -> int:
    """Worker threads: an int >= 1, or None for the cores this process may run on.

    Raises:
        InvalidParameterError: naming ``field``.
    """
    if threads is None:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # not Linux
            return os.cpu_count() or 1
    if not is_integer(threads) or threads < 1:
        raise InvalidParameterError(
            field, threads, "None (all cores) or an int >= 1 (not a bool, float or string)"
        )
    return int(threads)
