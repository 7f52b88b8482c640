"""No import circles among the project's own modules: each module imports only downward.

The graph is grimp's (the library behind import-linter): it reads every import statement of
every module, at module level, inside functions and under ``if TYPE_CHECKING:`` alike, so an
import made lazy to dodge a circle at run time still counts as an edge here.
"""

from __future__ import annotations

import grimp
import pytest

PACKAGES: tuple[str, ...] = ("assets", "envs", "controllers", "bees", "experiments")


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    """The import graph of ``PACKAGES`` (no cache written into the checkout)."""
    return grimp.build_graph(*PACKAGES, cache_dir=None)


def _circles(graph: grimp.ImportGraph) -> list[tuple[str, ...]]:
    """Every distinct shortest circle through a direct import, each from its smallest module.

    A module importing itself is left out: ``python -m`` runs a module as ``__main__``, and
    its ``if __name__ == "__main__":`` block may import itself under its real name.
    """
    found: set[tuple[str, ...]] = set()
    for importer in graph.modules:
        for imported in graph.find_modules_directly_imported_by(importer):
            if imported == importer:
                continue
            back = graph.find_shortest_chain(importer=imported, imported=importer)
            if back is not None:
                circle = (importer, *back[:-1])
                start = circle.index(min(circle))
                found.add(circle[start:] + circle[:start])
    return sorted(found)


def _describe(graph: grimp.ImportGraph, circle: tuple[str, ...]) -> str:
    """``a -> b -> ... -> a``, then each import with its line (which of them to move)."""
    lines = [" -> ".join((*circle, circle[0]))]
    for importer, imported in zip(circle, (*circle[1:], circle[0]), strict=True):
        for detail in graph.get_import_details(importer=importer, imported=imported):
            lines.append(f"    {importer}:{detail['line_number']}: {detail['line_contents']}")
    return "\n".join(lines)


def test_no_import_circles(graph: grimp.ImportGraph) -> None:
    """Fails naming each circle, in order, with its import lines."""
    circles = _circles(graph)
    report = "\n".join(_describe(graph, c) for c in circles)
    assert not circles, (
        f"{len(circles)} import circle(s), each module must import downward:\n{report}"
    )
