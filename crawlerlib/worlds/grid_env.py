"""The shared base of every grid-shaped environment: GridWorld, CrawlerSim, CrawlerRobot.

A state is a cell ``(row, col)`` numbered ``row * cols + col``; an action moves
one joint by one position (see :mod:`crawlerlib.worlds.actions`). The base class
knows which moves are possible (borders and walls), hands out the action mask,
and implements Gymnasium's ``reset``/``step`` around one method that subclasses
provide, :meth:`GridEnv._move`, which says what a possible move yields.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from crawlerlib._validate import check_int
from crawlerlib.worlds.actions import ACTION_ARROWS, ACTION_DELTAS, N_ACTIONS, Action, check_action
from crawlerlib.worlds.labels import cell_label, parse_cell


class GridEnv(gym.Env):
    """A Gymnasium environment on a ``rows × cols`` grid with the four joint moves.

    An action that is not possible (a joint at its limit, or a wall) leaves the
    state unchanged with reward 0 and ``info["invalid_action"] = True``, so
    random agents and Gymnasium's checker work; learners use
    ``info["action_mask"]`` to offer only possible actions. ``dead_end[s]`` is true
    for a state with no possible move at all (every side walled off or off the
    grid); a GridWorld ends an episode there, as in a terminal cell.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 10}

    def __init__(
        self,
        rows: int,
        cols: int,
        *,
        walls: np.ndarray | None = None,
        start: object = (0, 0),
        max_steps: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.rows = check_int("rows", rows, 1, 1000)
        self.cols = check_int("cols", cols, 1, 1000)
        if self.rows * self.cols < 2:
            raise ValueError(f"a grid needs at least 2 cells, got {rows} × {cols}")
        self.n_states = self.rows * self.cols
        self._walls = np.zeros((self.rows, self.cols, N_ACTIONS), dtype=bool)
        if walls is not None:
            self._walls[...] = self._checked_walls(walls)
        self.walls = self._walls.view()  # read-only: walls change through set_wall/set_walls
        self.walls.flags.writeable = False
        self.start = start
        self.max_steps = max_steps
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.render_mode = render_mode
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        self.observation_space = gym.spaces.Discrete(self.n_states)
        self.state = self.state_index(self.start)
        self.steps = 0
        self._update_moves()

    # --- cells, labels and possible moves -------------------------------------------------

    def state_index(self, cell: object) -> int:
        """The state number of a cell given as ``"A3"``, ``(row, col)`` or an index."""
        row, col = parse_cell(cell, self.rows, self.cols)
        return row * self.cols + col

    def cell(self, state: int) -> tuple[int, int]:
        """``(row, col)`` of a state number."""
        return divmod(int(state), self.cols)

    def label(self, state: int) -> str:
        """The editor label of a state, e.g. ``"A3"``."""
        return self._labels[int(state)]

    @property
    def labels(self) -> list[str]:
        """Labels of all states, in state order."""
        return list(self._labels)

    @property
    def start(self) -> tuple[int, int]:
        """The start cell ``(row, col)``; set it as ``"A3"``, ``(row, col)`` or an index."""
        return self._start

    @start.setter
    def start(self, cell: object) -> None:
        self._start = parse_cell(cell, self.rows, self.cols)

    @property
    def max_steps(self) -> int | None:
        """Episode length limit (at least 1), or ``None`` for none."""
        return self._max_steps

    @max_steps.setter
    def max_steps(self, value: int | None) -> None:
        self._max_steps = None if value is None else check_int("max_steps", value, 1)

    def neighbour(self, cell: object, action: int) -> tuple[int, int] | None:
        """The cell ``action`` leads to from ``cell`` when no wall is in the way, or ``None``
        when it would leave the grid."""
        row, col = parse_cell(cell, self.rows, self.cols)
        d_row, d_col = ACTION_DELTAS[check_action(action)]
        r, c = row + int(d_row), col + int(d_col)
        return (r, c) if 0 <= r < self.rows and 0 <= c < self.cols else None

    def _checked_walls(self, walls: object) -> np.ndarray:
        """``walls`` as a bool array of this grid's shape ``(rows, cols, 4)``, or a ValueError."""
        array = np.asarray(walls)
        shape = (self.rows, self.cols, N_ACTIONS)
        if array.shape != shape:
            raise ValueError(f"walls must have shape {shape} (a wall on each side of each "
                             f"cell), got {array.shape}")
        if array.dtype != bool and not np.isin(array, (0, 1)).all():
            raise ValueError("walls must hold True/False (or 1/0) values only")
        return array.astype(bool)

    def _update_moves(self) -> None:
        """Recompute ``valid`` (S × 4), ``successor`` (S × 4) and ``dead_end`` (S,) from
        borders and walls.

        Every change of ``walls`` inside the library goes through here (the walls'
        setters call it), so the derived moves always match the walls.
        """
        rows, cols = np.divmod(np.arange(self.n_states), self.cols)
        to_row = rows[:, None] + ACTION_DELTAS[:, 0]
        to_col = cols[:, None] + ACTION_DELTAS[:, 1]
        inside = (to_row >= 0) & (to_row < self.rows) & (to_col >= 0) & (to_col < self.cols)
        self.valid = inside & ~self._walls.reshape(self.n_states, N_ACTIONS)
        target = np.where(self.valid, to_row * self.cols + to_col, np.arange(self.n_states)[:, None])
        self.successor = target.astype(np.int64)
        # A cell with no possible move is a dead end (see GridWorld): entering it ends an episode.
        self.dead_end = ~self.valid.any(axis=1)
        self._masks = self.valid.astype(np.int8)
        # Derived from the walls, so read-only: a write into one of them would leave the others
        # (and the walls) telling another story. Change the walls through set_wall/set_walls.
        for derived in (self.valid, self.successor, self.dead_end, self._masks):
            derived.flags.writeable = False
        # One row object per state, made once: step() copies a row instead of slicing anew.
        self._mask_rows = list(self._masks)
        self._labels = [cell_label(*divmod(s, self.cols)) for s in range(self.n_states)]

    def valid_actions(self, state: int | None = None) -> list[Action]:
        """The actions possible in ``state`` (default: the current state)."""
        s = self.state if state is None else self.state_index(state)
        return [Action(a) for a in np.flatnonzero(self.valid[s])]

    def action_mask(self, state: int | None = None) -> np.ndarray:
        """1 for each possible action, 0 otherwise (int8, Gymnasium's convention)."""
        s = self.state if state is None else self.state_index(state)
        return self._mask_rows[s].copy()

    # --- Gymnasium API --------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode in the start cell (or ``options["start"]``)."""
        super().reset(seed=seed)
        self._on_seed(seed)
        start = (options or {}).get("start", self.start)
        self.state = self._start_state(start)
        self.steps = 0
        return self.state, self._info(invalid=False)

    def step(self, action):
        """Move one joint; returns ``(obs, reward, terminated, truncated, info)``."""
        # A plain int 0-3 (what agents pass) needs no further checking; this runs every step.
        a = action if type(action) is int and 0 <= action < N_ACTIONS else check_action(action)
        s = self.state
        possible = self.valid.item(s, a)
        if possible:
            next_state, reward, terminated, extra = self._move(s, a)
        else:
            next_state, reward, terminated, extra = s, 0.0, False, {}
        self.state = int(next_state)
        self.steps += 1
        limit = self._max_steps  # the checked value, read without the property on every step
        truncated = limit is not None and self.steps >= limit and not terminated
        info = self._info(not possible)
        info.update(extra)
        return self.state, float(reward), bool(terminated), bool(truncated), info

    def _info(self, invalid: bool) -> dict[str, Any]:
        return {
            "action_mask": self._mask_rows[self.state].copy(),  # a copy: the caller may write to it
            "invalid_action": invalid,
            "label": self._labels[self.state],
        }

    def render(self) -> str | None:
        """Text picture of the grid with the current cell marked ``@``."""
        if self.render_mode != "ansi":
            return None
        row, col = self.cell(self.state)
        header = "   " + " ".join(f"{chr(65 + c) if c < 26 else '?':>1}" for c in range(self.cols))
        lines = [header]
        for r in range(self.rows):
            marks = ["@" if (r, c) == (row, col) else "." for c in range(self.cols)]
            lines.append(f"{r:>2} " + " ".join(marks))
        return "\n".join(lines) + "\n"

    # --- what subclasses provide ----------------------------------------------------------

    def _start_state(self, start: object) -> int:
        """The state an episode starts in; a robot overrides this to ask the hardware."""
        return self.state_index(start)

    def _on_seed(self, seed: int | None) -> None:
        """Hook for subclasses that keep their own random generators."""

    def _move(self, state: int, action: int) -> tuple[int, float, bool, dict]:
        """Carry out a possible move: ``(next_state, reward, terminated, extra_info)``."""
        raise NotImplementedError

    def arrow(self, action: int) -> str:
        """The arrow drawn for an action."""
        return ACTION_ARROWS[action]
