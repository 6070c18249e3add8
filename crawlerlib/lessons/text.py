"""Plain-text pictures of a grid for the lessons: reward tables, values, greedy arrows.

Text, not figures, because a lesson's key results are compared by nbval and a
printed table is exact where a picture is not. The figures are in
:mod:`crawlerlib.plots` and the widgets in :mod:`crawlerlib.ui`.
"""

from __future__ import annotations

import numpy as np

from crawlerlib.draw import EDITOR_ORDER
from crawlerlib.learning.helpers import q_values
from crawlerlib.worlds.actions import ACTION_ARROWS, Action
from crawlerlib.worlds.gridworld import as_gridworld
from crawlerlib.worlds.labels import cell_label, column_letters


def _table(rows: int, cols: int, cell_text, width: int) -> str:
    header = "    " + " ".join(f"{column_letters(c):^{width}}" for c in range(cols))
    lines = [header]
    for r in range(rows):
        lines.append(f"{r:>3} " + " ".join(f"{cell_text(r, c):^{width}}" for c in range(cols)))
    return "\n".join(lines)


def _cycle_cells(cycle) -> set[str]:
    if cycle is None:
        return set()
    return set(getattr(cycle, "cells", cycle))


def reward_table(world, cycle=None) -> str:
    """The reward of every move as the editor shows it: ``Up/Left/Right/Down`` per cell.

    Args:
        world: a GridWorld or CrawlerSim (its noise-free table).
        cycle: a :class:`~crawlerlib.Gait` (or list of labels) whose cells get a ``*``.
    """
    grid = as_gridworld(world)
    rewards = grid.expected_rewards
    marked = _cycle_cells(cycle)

    def text(r, c):
        s = r * grid.cols + c
        four = "/".join(f"{rewards[s, a]:g}" for a in EDITOR_ORDER)
        return four + ("*" if cell_label(r, c) in marked else "")

    width = max(len(text(r, c)) for r in range(grid.rows) for c in range(grid.cols))
    note = "each cell: Up/Left/Right/Down" + ("; * = a cell of the gait" if marked else "")
    return _table(grid.rows, grid.cols, text, width) + "\n(" + note + ")"


def value_grid(V, rows: int, cols: int, digits: int = 1) -> str:
    """State values ``V`` (length ``rows * cols``) laid out as the grid."""
    V = np.asarray(V, dtype=float).reshape(rows, cols)
    cells = [[f"{v:.{digits}f}" for v in row] for row in V]
    width = max(len(t) for row in cells for t in row)
    return _table(rows, cols, lambda r, c: cells[r][c].rjust(width), width)


def policy_grid(Q, world, cycle=None) -> str:
    """The greedy action of every cell as an arrow; cells of ``cycle`` in brackets."""
    grid = as_gridworld(world)
    values = np.asarray(q_values(Q), dtype=float)
    best = np.where(grid.valid, values, -np.inf).argmax(axis=1)
    marked = _cycle_cells(cycle)

    def text(r, c):
        arrow = ACTION_ARROWS[best[r * grid.cols + c]]
        return f"[{arrow}]" if cell_label(r, c) in marked else arrow

    return _table(grid.rows, grid.cols, text, 3)


def cycle_reward(world, cells) -> float:
    """Mean reward per step of walking the cycle ``cells`` (labels) in ``world``.

    ``nan`` when two consecutive cells are not one possible move apart.
    """
    grid = as_gridworld(world)
    cells = list(getattr(cells, "cells", cells))
    if not cells:
        return float("nan")
    rewards = grid.expected_rewards
    total = 0.0
    for here, there in zip(cells, cells[1:] + cells[:1]):
        s, t = grid.state_index(here), grid.state_index(there)
        moves = [a for a in range(4) if grid.valid[s, a] and grid.successor[s, a] == t]
        if not moves:
            return float("nan")
        total += max(rewards[s, a] for a in moves)
    return total / len(cells)


def move_between(world, here, there) -> Action:
    """The action that moves from cell ``here`` to the neighbouring cell ``there``."""
    grid = as_gridworld(world)
    s, t = grid.state_index(here), grid.state_index(there)
    for a in Action:
        if grid.valid[s, a] and grid.successor[s, a] == t:
            return a
    raise ValueError(f"{here} and {there} are not one possible move apart")
