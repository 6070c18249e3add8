"""Loading and saving grid worlds: ``cl.load_gridworld`` and ``cl.save_gridworld``.

The formats (our versioned JSON and the Teachingbox ``.gridworld`` XML) and
their strict reading are described and implemented in
:mod:`crawlerlib.worlds.gridworld_format`, which works on plain arrays; this
module turns them into a :class:`~crawlerlib.worlds.gridworld.GridWorld`
through ``GridWorld.from_parts``, which checks them as for any world. A file's
problem is a :class:`GridWorldFileError` naming the file.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.gridworld_format import (
    FORMAT,
    MAX_SIDE,
    VERSION,
    GridWorldFileError,
    GridWorldParts,
    built,
    parts_from_json,
    parts_from_teachingbox_xml,
    read_world,
    to_json,
    to_teachingbox_xml,
    write_world,
)

__all__ = ["FORMAT", "MAX_SIDE", "VERSION", "GridWorldFileError", "GridWorldParts", "from_json",
           "from_teachingbox_xml", "load_gridworld", "rewards_from_editor_table", "save_gridworld",
           "to_json", "to_teachingbox_xml"]


def save_gridworld(world: GridWorld, path: str | os.PathLike) -> Path:
    """Save ``world`` as JSON, or as Teachingbox XML if ``path`` ends in ``.gridworld``.

    Returns:
        The path written.

    Raises:
        ValueError: the world cannot be saved so that it loads again (too big for
            a file of at most 16 MiB, or a value edited into an invalid one).
    """
    return write_world(world, path, GridWorld.from_parts)


def load_gridworld(path: str | os.PathLike) -> GridWorld:
    """Load a grid world from ``.json`` or ``.gridworld`` (Teachingbox XML).

    Raises:
        FileNotFoundError: no such file.
        GridWorldFileError: naming the file and what is wrong with it.
    """
    return read_world(path, GridWorld.from_parts)


def from_json(text: str) -> GridWorld:
    """Build a world from :func:`to_json`'s text."""
    return built(parts_from_json(text), GridWorld.from_parts)


def from_teachingbox_xml(text: str) -> GridWorld:
    """Build a world from a Teachingbox ``.gridworld`` XML document."""
    return built(parts_from_teachingbox_xml(text), GridWorld.from_parts)


def rewards_from_editor_table(table: str) -> np.ndarray:
    """Parse rewards written like the editor shows them: one line per row, one
    ``Up/Left/Right/Down`` group per cell (as in the paper's Fig. 5), into an
    array ``(rows, cols, 4)`` in ``Action`` order."""
    lines = [line.split() for line in table.strip().splitlines() if line.strip()]
    rewards = np.zeros((len(lines), len(lines[0]), 4))
    for row, cells in enumerate(lines):
        if len(cells) != len(lines[0]):
            raise ValueError(f"row {row} has {len(cells)} cells, row 0 has {len(lines[0])}")
        for col, cell in enumerate(cells):
            up, left, right, down = (float(v) for v in cell.split("/"))
            rewards[row, col] = (up, down, left, right)
    return rewards
