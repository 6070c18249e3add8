"""Cell labels as in the Teachingbox grid-world editor: column letter + row number.

``"A3"`` is column A (g_x index 0) and row 3 (g_y index 3). Columns past Z go on
as in a spreadsheet (AA, AB, ...), so a 100 × 100 grid has labels too.
The state index of a cell is ``row * cols + col``.
"""

from __future__ import annotations

import re

import numpy as np

from crawlerlib._validate import short_repr

# Bounded: a label from a hostile file cannot make a huge number (ASCII digits only).
_LABEL = re.compile(r"([A-Z]{1,7})([0-9]{1,9})")


def column_letters(col: int) -> str:
    """``0 -> "A"``, ``25 -> "Z"``, ``26 -> "AA"``."""
    letters = ""
    col += 1
    while col:
        col, rest = divmod(col - 1, 26)
        letters = chr(ord("A") + rest) + letters
    return letters


def cell_label(row: int, col: int) -> str:
    """The label of the cell at ``(row, col)``, e.g. ``cell_label(3, 0) == "A3"``."""
    return f"{column_letters(col)}{row}"


def parse_cell(cell: object, rows: int, cols: int) -> tuple[int, int]:
    """Turn ``"A3"``, ``(row, col)`` or a state index into ``(row, col)``.

    Raises:
        ValueError: if the cell is malformed or outside the ``rows × cols`` grid.
    """
    if isinstance(cell, str):
        match = _LABEL.fullmatch(cell.strip().upper())
        if not match:
            raise ValueError(f"cell must look like 'A3' (column letter, row number), got {short_repr(cell)}")
        col = 0
        for letter in match.group(1):
            col = col * 26 + (ord(letter) - ord("A") + 1)
        row, col = int(match.group(2)), col - 1
    elif isinstance(cell, tuple) and len(cell) == 2 and all(_is_whole(v) for v in cell):
        row, col = (int(v) for v in cell)
    elif _is_whole(cell):
        if not 0 <= int(cell) < rows * cols:
            raise ValueError(f"state must be between 0 and {rows * cols - 1}, got {short_repr(cell)}")
        row, col = divmod(int(cell), cols)
    else:
        raise ValueError(f"cell must be a label like 'A3', a (row, col) pair or a state index, "
                         f"got {short_repr(cell)}")
    if not (0 <= row < rows and 0 <= col < cols):
        last = cell_label(rows - 1, cols - 1)
        raise ValueError(f"cell {short_repr(cell)} is outside the {rows} × {cols} grid (A0 … {last})")
    return row, col


def _is_whole(value: object) -> bool:
    """An int or numpy integer, but not a bool (True is not cell 1)."""
    return hasattr(value, "__index__") and not isinstance(value, (bool, np.bool_))

