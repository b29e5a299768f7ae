"""The one table formatter: aligned text, Markdown and CSV of string cells."""

from __future__ import annotations

import csv
import io

import pytest

from uav_fleet_planner.core.table import csv_text, markdown, text

HEADER = ("name", "n")
ROWS = [("alpha", "1"), ("b", "12345")]


@pytest.mark.parametrize("align, rule, expected", [
    ("<", False, ["name   n", "alpha  1", "b      12345"]),
    (">", False, [" name      n", "alpha      1", "    b  12345"]),
    ("<>", True, ["name       n", "------------", "alpha      1", "b      12345"]),
])
def test_text_pads_each_column_to_its_widest_cell_and_strips_line_ends(align, rule, expected) -> None:
    assert text(HEADER, ROWS, align=align, rule=rule).splitlines() == expected


def test_the_last_alignment_holds_for_the_remaining_columns() -> None:
    assert text(("a", "b", "c"), [("xx", "yy", "zz")], align="<>").splitlines() == ["a    b   c", "xx  yy  zz"]


@pytest.mark.parametrize("align", ["", "^", "<x"])
def test_a_bad_alignment_is_refused_naming_it(align) -> None:
    with pytest.raises(ValueError, match="align"):
        text(HEADER, ROWS, align=align)


def test_markdown_marks_right_columns_and_escapes_pipes() -> None:
    assert markdown(HEADER, [("a|b", "1")], align="<>").splitlines() == [
        "| name | n |", "|---|---:|", "| a\\|b | 1 |"]


def test_csv_round_trips_quotes_commas_and_empty_cells() -> None:
    out = csv_text(HEADER, [("a, \"b\"", None), ("c", 2)])
    assert out.endswith("\n") and "\r" not in out
    assert list(csv.reader(io.StringIO(out))) == [["name", "n"], ['a, "b"', ""], ["c", "2"]]
