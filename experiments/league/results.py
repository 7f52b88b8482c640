"""The league's results file: one JSON line per finished run, each appended atomically.

A line is written with a single ``os.write`` of the complete line (``O_APPEND``) followed by
``fsync`` (``experiments.io.append_jsonl``), so a line on disk is either whole or, if the machine
died inside that one write, a torn tail without its newline. Opening the file for appending cuts
such a tail off (it was an unfinished run, which the rerun repeats); reading skips it. A line that
is damaged otherwise (not UTF-8, not JSON, a field missing or of the wrong type) is skipped with
a warning naming its line number (``experiments.io.read_jsonl``), so its run is rerun. Nothing
else ever rewrites the file.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from experiments.io import append_jsonl, read_jsonl

__all__ = ["RESULTS_NAME", "ResultsFile", "check_record"]

RESULTS_NAME = "results.jsonl"


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def check_record(obj: Any) -> str | None:
    """Why ``obj`` is not a usable run record (None if it is): the fields the league reads."""
    if not isinstance(obj, dict):
        return f"a JSON {type(obj).__name__}, not a record"
    for name in ("task", "optimizer"):
        if not isinstance(obj.get(name), str):
            return f"{name!r} missing or not a string"
    for name in ("seed", "evals"):
        if not _is_int(obj.get(name)):
            return f"{name!r} missing or not an integer"
    if not _is_number(obj.get("best_f")) or math.isnan(obj["best_f"]):
        return f"'best_f' missing or not a number (got {obj.get('best_f')!r})"
    x = obj.get("best_x")
    if not isinstance(x, list) or not all(_is_number(v) for v in x):
        return "'best_x' missing or not a list of numbers"
    return None


class ResultsFile:
    """Append-only JSON-lines file of run records."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def records(self) -> Iterator[dict[str, Any]]:
        """Every usable record in file order (a torn last line and bad lines are skipped)."""
        for _, obj in read_jsonl(self.path, check_record):
            yield obj

    def repair(self) -> None:
        """Cuts a torn last line (no newline) so the next append starts on a fresh line."""
        if not self.path.exists():
            return
        with self.path.open("r+b") as fh:
            data = fh.read()
            if data and not data.endswith(b"\n"):
                fh.truncate(data.rfind(b"\n") + 1)
                fh.flush()
                os.fsync(fh.fileno())

    def append(self, record: dict[str, Any]) -> None:
        """Writes one record as one line: a single write, then fsync."""
        append_jsonl(self.path, record)
