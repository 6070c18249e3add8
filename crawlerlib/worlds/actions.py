"""The four actions, in the one numbering used everywhere.

``Action.UP=0, DOWN=1, LEFT=2, RIGHT=3`` is also the action byte of the robot's
serial protocol, the order of the last axis of every reward and Q array, and
the order of the four rewards in a ``.gridworld`` file. UP lowers the row index
(row 0 is "arm up"); RIGHT raises the column index.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Action(IntEnum):
    """A move of one joint by one position."""

    UP = 0
    DOWN = 1
    LEFT = 2
    RIGHT = 3


N_ACTIONS = len(Action)

#: (row change, column change) of each action, indexed by ``Action``.
ACTION_DELTAS = np.array([(-1, 0), (1, 0), (0, -1), (0, 1)], dtype=np.int64)

#: Arrows used in text and SVG drawings, indexed by ``Action``.
ACTION_ARROWS = ("↑", "↓", "←", "→")


def check_action(action: object) -> int:
    """Return ``action`` as an int, or raise a clear error if it is not 0–3."""
    if isinstance(action, (int, np.integer)) and not isinstance(action, bool):
        if 0 <= int(action) < N_ACTIONS:
            return int(action)
    names = ", ".join(f"{a.name}={a.value}" for a in Action)
    raise ValueError(f"action must be one of {names}, got {action!r}")
