"""Reading Markdown pipe tables back as cells, for tests of the pages the bench writes."""

from __future__ import annotations

import re

_RULE = re.compile(r"^:?-+:?$")


def blocks(text: str) -> list[str | list[list[str]]]:
    """A Markdown page as its lines outside tables (each a string, as written) and its tables
    (each a list of rows of stripped cell texts, the header first, the rule row left out)."""
    out: list[str | list[list[str]]] = []
    for line in text.splitlines():
        if not line.startswith("|"):
            out.append(line)
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if all(_RULE.match(c) for c in cells):
            continue
        if not out or not isinstance(out[-1], list):
            out.append([])
        table = out[-1]
        assert isinstance(table, list)
        table.append(cells)
    return out
