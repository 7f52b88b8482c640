"""The league's results file: one JSON line per finished run, each appended atomically.

A line is written with a single ``os.write`` of the complete line (``O_APPEND``) followed by
``fsync``, so a line on disk is either whole or, if the machine died inside that one write, a
torn tail without its newline. Opening the file for appending cuts such a tail off (it was an
unfinished run, which the rerun repeats); reading skips it. Nothing else ever rewrites the file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["RESULTS_NAME", "ResultsFile"]

RESULTS_NAME = "results.jsonl"


class ResultsFile:
    """Append-only JSON-lines file of run records."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def records(self) -> Iterator[dict[str, Any]]:
        """Every complete record in file order (a torn last line is skipped)."""
        if not self.path.exists():
            return
        with self.path.open("rb") as fh:
            for raw in fh:
                if not raw.endswith(b"\n"):
                    return  # torn tail of an interrupted write
                try:
                    yield json.loads(raw)
                except json.JSONDecodeError:
                    continue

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
        line = (json.dumps(record, separators=(",", ":"), allow_nan=True) + "\n").encode()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            written = os.write(fd, line)
            if written != len(line):  # a short write on a full disk: say so, never half-record
                raise OSError(f"short write to {self.path}: {written} of {len(line)} bytes")
            os.fsync(fd)
        finally:
            os.close(fd)
