"""The generated blocks of ``benchmarks/README.md``: each script's record, between its markers."""

from __future__ import annotations


def replace_block(readme: str, begin: str, end: str, text: str) -> str:
    """``readme`` with the block between the markers ``begin`` and ``end`` replaced by ``text``."""
    head, rest = readme.split(begin, 1)
    return head + begin + "\n" + text + "\n" + end + rest.split(end, 1)[1]
