"""Files that survive a kill: atomic writes and an append-only JSON-lines checkpoint."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


def write_atomic(path: Path, text: str | bytes) -> None:
    """Writes ``path`` through a temporary file and a rename, so it is never half-written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(text, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, obj: Any) -> None:
    """Atomic JSON dump (indented, NaN/inf refused so the file stays standard JSON)."""
    write_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


class Checkpoint:
    """One JSON object per line: a header with the run's settings, then one line per cycle.

    Each line is flushed and fsynced as it is written; a line cut by a kill is ignored on load.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def start(self, header: dict) -> None:
        """Begins a new checkpoint (replacing any old one) with ``header``."""
        write_atomic(self.path, json.dumps({"header": header}) + "\n")

    def append(self, record: dict) -> None:
        """Appends one cycle."""
        with open(self.path, "a") as f:
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def load(self) -> tuple[dict, list[dict]]:
        """The header and the complete cycle records.

        Raises:
            FileNotFoundError: no checkpoint there.
            ValueError: the file has no valid header.
        """
        header, records = None, []
        with open(self.path) as f:
            for line in f:
                try:
                    obj = json.loads(line)
                except json.JSONDecodeError:
                    break  # the line being written when the run was killed
                if header is None:
                    if "header" not in obj:
                        raise ValueError(f"{self.path} does not start with a checkpoint header")
                    header = obj["header"]
                else:
                    records.append(obj)
        if header is None:
            raise ValueError(f"{self.path} is empty")
        return header, records
