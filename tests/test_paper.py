"""controllers.paper holds the paper's numbers: checked against the paper's own text."""

import re
from pathlib import Path

import pytest

from controllers import paper

PAPER_MD = Path(__file__).resolve().parents[1].parent / "shared" / "paper.md"


@pytest.fixture(scope="module")
def text() -> str:
    if not PAPER_MD.is_file():
        pytest.skip(f"the paper is not beside the checkout ({PAPER_MD})")
    return PAPER_MD.read_text()


def _row(text: str, label: str) -> list[float]:
    """The numbers of the Table 2 row that starts with ``label`` (tab-separated)."""
    line = next(x for x in text.splitlines() if x.startswith(label + "\t"))
    return [float(v) for v in re.findall(r"[-+]?\d+\.?\d*", line.split("\t", 1)[1])]


def test_table1_colony_and_box(text):
    header = next(i for i, x in enumerate(text.splitlines()) if x.startswith("n\tm\te"))
    values = text.splitlines()[header + 1].split("\t")
    assert dict(zip(("n", "m", "e", "nep", "nsp", "ngh"), map(float, values[:6]), strict=True)) == (
        paper.TABLE1
    )
    upper, lower = (list(map(float, re.findall(r"\d+", v))) for v in values[6:8])
    assert [hi for _, hi in paper.GAIN_BOUNDS] == upper
    assert [lo for lo, _ in paper.GAIN_BOUNDS] == lower


def test_table2_gains_and_objective(text):
    for label, attr in (("k", "k"), ("b", "b"), ("i", "i")):
        initial, optimum = _row(text, label)[:2]
        assert getattr(paper.PAPER_INITIAL, attr) == initial
        assert getattr(paper.PAPER_OPTIMUM, attr) == optimum
    initial, optimum = _row(text, "f_{obj}")[:2]
    assert (paper.F_OBJ_INITIAL, paper.F_OBJ_OPTIMUM) == (initial, optimum)


def test_budget_and_force_band(text):
    assert f"completed with {paper.EVALUATIONS} iterations" in text
    lo, hi = paper.FORCE_BAND
    assert f"ranges from {lo} N to {hi} N" in text
