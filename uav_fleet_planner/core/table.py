"""Tables of string cells as aligned text, Markdown or CSV: the one formatter of every printed table.

A table is a header and rows, each a sequence of cells already formatted as strings. ``align``
gives each column's alignment, ``"<"`` (left) or ``">"`` (right), one letter per column; the last
letter holds for the columns after it, so ``"<<>"`` is two left columns, then right ones.
"""

from __future__ import annotations

import csv
import io
from typing import Sequence

Cells = Sequence[str]


def _alignments(align: str, n: int) -> list[str]:
    if not align or set(align) - {"<", ">"}:
        raise ValueError(f"align: {align!r} is not a string of '<' and '>'")
    return [align[min(i, len(align) - 1)] for i in range(n)]


def text(header: Cells, rows: Sequence[Cells], align: str = "<", rule: bool = False) -> str:
    """Columns as wide as their widest cell, two spaces apart, each line without trailing spaces;
    ``rule`` puts a line of dashes as long as the header's under it."""
    lines = [header, *rows]
    sides = _alignments(align, len(header))
    widths = [max(len(line[c]) for line in lines) for c in range(len(header))]
    out = ["  ".join(cell.rjust(w) if side == ">" else cell.ljust(w)
                     for cell, w, side in zip(line, widths, sides)).rstrip() for line in lines]
    if rule:
        out.insert(1, "-" * len(out[0]))
    return "\n".join(out)


def markdown(header: Cells, rows: Sequence[Cells], align: str = "<") -> str:
    """A GitHub-flavoured Markdown table (no final newline); ``|`` in a cell is escaped and the
    right-aligned columns are marked ``---:``."""
    rule = "|" + "|".join("---:" if side == ">" else "---" for side in _alignments(align, len(header))) + "|"
    body = ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in [header, *rows]]
    return "\n".join([body[0], rule, *body[1:]])


def csv_text(header: Cells, rows: Sequence[Sequence[object]]) -> str:
    """CSV text, one line per row ending in ``\\n``; a cell that is None is empty."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return out.getvalue()
