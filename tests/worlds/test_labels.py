"""Cell labels: column letter + row number, as in the Teachingbox editor."""

import numpy as np
import pytest

from crawlerlib.worlds.labels import cell_label, column_letters, parse_cell


@pytest.mark.parametrize("col, letters", [(0, "A"), (1, "B"), (25, "Z"), (26, "AA"), (27, "AB"),
                                          (51, "AZ"), (52, "BA"), (701, "ZZ"), (702, "AAA")])
def test_column_letters_go_on_like_a_spreadsheet(col, letters):
    assert column_letters(col) == letters


def test_a3_is_column_a_row_3():
    assert cell_label(3, 0) == "A3"
    assert parse_cell("A3", 5, 5) == (3, 0)


@pytest.mark.parametrize("rows, cols", [(5, 5), (1, 30), (100, 100), (3, 800)])
def test_label_and_parse_are_inverse_on_every_cell(rows, cols):
    for row in {0, rows // 2, rows - 1}:
        for col in range(cols):
            assert parse_cell(cell_label(row, col), rows, cols) == (row, col)


def test_parse_accepts_lower_case_spaces_pairs_and_state_indices():
    assert parse_cell(" b4 ", 5, 5) == (4, 1)
    assert parse_cell((2, 3), 5, 5) == (2, 3)
    assert parse_cell(7, 5, 5) == (1, 2)
    assert parse_cell(np.int64(7), 5, 5) == (1, 2)
    assert parse_cell((np.int64(2), np.int64(3)), 5, 5) == (2, 3)


@pytest.mark.parametrize("bad", ["A", "3A", "A-1", "", "A3B", "Ä3"])
def test_malformed_labels_say_what_a_label_looks_like(bad):
    with pytest.raises(ValueError, match="look like 'A3'"):
        parse_cell(bad, 5, 5)


@pytest.mark.parametrize("bad", ["F0", "A5", (5, 0), (0, -1), (-1, 0)])
def test_cells_outside_the_grid_are_rejected_with_the_grid_size(bad):
    with pytest.raises(ValueError, match="outside the 5 × 5 grid"):
        parse_cell(bad, 5, 5)


@pytest.mark.parametrize("bad", [25, -1])
def test_state_indices_outside_the_grid_are_rejected(bad):
    with pytest.raises(ValueError, match="state must be between 0 and 24"):
        parse_cell(bad, 5, 5)


@pytest.mark.parametrize("bad", [3.0, None, (1, 2, 3), [1, 2], True, (1.5, 2), ("a", "b"), (True, 0)])
def test_other_things_are_not_cells(bad):
    with pytest.raises(ValueError, match="cell"):
        parse_cell(bad, 5, 5)


@pytest.mark.parametrize("bad", ["A" + "9" * 5000, "A" * 5000 + "1", "A٣", "A3\n4", "10**5000"])
def test_huge_or_non_ascii_labels_are_refused_in_a_short_message(bad):
    bad = 10**5000 if bad == "10**5000" else bad  # an int too long to print
    with pytest.raises(ValueError, match="cell must look like 'A3'|state must be between") as info:
        parse_cell(bad, 5, 5)
    assert len(str(info.value)) < 200
