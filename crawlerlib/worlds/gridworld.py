"""A grid world with a reward for every (cell, action): the editor's model of a robot.

This is the world students model in the reward editor (lesson 01) and plan on
with value iteration (lesson 02). The file formats (JSON and the Teachingbox
``.gridworld`` XML) live in :mod:`crawlerlib.worlds.gridworld_format`, which
knows arrays, not this class; ``cl.load_gridworld``/``cl.save_gridworld`` in
:mod:`crawlerlib.worlds.gridworld_files`. This module imports neither of the two
the other way round: a world is built from a file's arrays by :meth:`GridWorld.from_parts`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from crawlerlib._validate import check_int, check_number, checked_property
from crawlerlib.worlds.actions import N_ACTIONS, Action, check_action
from crawlerlib.worlds.grid_env import GridEnv
from crawlerlib.worlds.gridworld_format import GridWorldParts, read_world, write_world
from crawlerlib.worlds.labels import parse_cell
from crawlerlib.worlds.model import TabularModel


class GridWorld(GridEnv):
    """A ``rows × cols`` grid with per-(cell, action) rewards, walls and terminal cells.

    Description:
        Each cell is a pose of the robot's two joints; each action moves one joint
        by one position. The reward of moving from a cell in a direction is a
        number you choose (or one measured on a robot). Walls block a side of a
        cell; entering a terminal cell ends the episode. A cell whose every move is
        walled off (or leaves the grid) is a *dead end*: entering it ends the
        episode too, and its value is 0, as a terminal cell's. With ``slip > 0`` the
        world is stochastic: with that probability the move goes in a random
        possible direction instead of the chosen one. With ``reward_noise > 0``
        every reward sampled by :meth:`step` and :meth:`sample_batch` gets
        Gaussian noise of that standard deviation, like a robot's encoder
        readings; the table (``rewards``, :meth:`model`) stays the expected value.

    Action Space:
        ``Discrete(4)``: ``Action.UP=0, DOWN=1, LEFT=2, RIGHT=3``.

    Observation Space:
        ``Discrete(rows * cols)``: state ``row * cols + col``.

    Reward:
        ``rewards[row, col, action]`` of the move actually made, plus
        ``N(0, reward_noise²)`` noise; exactly 0 for a move that is not possible
        (``info["invalid_action"]``).

    Episode End:
        Terminated on entering a terminal cell or a dead end; truncated after ``max_steps``.

    Arguments:
        rows, cols: grid size (the crawler: 5 × 5).
        rewards: array ``(rows, cols, 4)``, default all zero.
        walls: bool array ``(rows, cols, 4)``: a wall on that side of the cell.
        terminals: cells (``"E4"``, ``(row, col)`` or index) that end an episode.
        start: the start cell, default ``"A0"``.
        slip: probability in ``[0, 1]`` that a move goes in a random possible direction.
        max_steps: episode length limit (``None`` for no limit).
        reward_noise: standard deviation, in reward units and ≥ 0, of the Gaussian
            noise added to every sampled reward; seeded by ``reset(seed=...)``.
        render_mode: ``None`` or ``"ansi"``.
    """

    def __init__(
        self,
        rows: int,
        cols: int,
        rewards: np.ndarray | None = None,
        *,
        walls: np.ndarray | None = None,
        terminals: Iterable[object] = (),
        start: object = (0, 0),
        slip: float = 0.0,
        max_steps: int | None = 100,
        reward_noise: float = 0.0,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(rows, cols, walls=walls, start=start, max_steps=max_steps,
                         render_mode=render_mode)
        self.rewards = np.zeros((self.rows, self.cols, N_ACTIONS))
        if rewards is not None:
            rewards = np.asarray(rewards, dtype=float)
            if rewards.shape != self.rewards.shape:
                raise ValueError(f"rewards must have shape {self.rewards.shape}, got {rewards.shape}")
            if not np.all(np.isfinite(rewards)):
                raise ValueError("rewards must be finite numbers (no NaN or infinity)")
            self.rewards[...] = rewards
        self.terminal = np.zeros((self.rows, self.cols), dtype=bool)
        for cell in terminals:
            self.terminal[parse_cell(cell, self.rows, self.cols)] = True
        self.slip = slip
        self.reward_noise = reward_noise

    @classmethod
    def from_arrays(
        cls,
        rewards: np.ndarray,
        walls: np.ndarray | None = None,
        terminal: np.ndarray | None = None,
        *,
        start: object = (0, 0),
        slip: float = 0.0,
        max_steps: int | None = 100,
        reward_noise: float = 0.0,
        render_mode: str | None = None,
    ) -> GridWorld:
        """The world of the arrays a loader or an editor has built, checked once.

        Args:
            rewards: array ``(rows, cols, 4)``; its shape gives the grid's size.
            walls: bool array ``(rows, cols, 4)``, default none.
            terminal: bool array ``(rows, cols)``: the terminal cells, default none.
            start, slip, max_steps, reward_noise, render_mode: as for :class:`GridWorld`.

        Raises:
            ValueError: naming the array or setting that is wrong, as the constructor does.
        """
        shape = np.shape(rewards)
        if len(shape) != 3 or shape[2] != N_ACTIONS:
            raise ValueError(f"rewards must be an array of shape (rows, cols, {N_ACTIONS}), "
                             f"got shape {shape}")
        rows, cols = shape[:2]
        terminals: list[tuple[int, int]] = []
        if terminal is not None:
            flags = np.asarray(terminal)
            if flags.shape != (rows, cols) or (flags.dtype != bool and not np.isin(flags, (0, 1)).all()):
                raise ValueError(f"terminal must be a True/False array of shape {(rows, cols)}, "
                                 f"got {flags.dtype} of shape {flags.shape}")
            terminals = [(int(r), int(c)) for r, c in np.argwhere(flags)]
        return cls(rows, cols, rewards, walls=walls, terminals=terminals, start=start, slip=slip,
                   max_steps=max_steps, reward_noise=reward_noise, render_mode=render_mode)

    @classmethod
    def from_parts(cls, parts: GridWorldParts) -> GridWorld:
        """The world of a file's :class:`~crawlerlib.worlds.gridworld_format.GridWorldParts`
        (see :meth:`from_arrays`)."""
        return cls.from_arrays(parts.rewards, parts.walls, parts.terminal, start=parts.start,
                               slip=parts.slip, max_steps=parts.max_steps,
                               reward_noise=parts.reward_noise)

    slip = checked_property("slip", 0.0, 1.0)

    @property
    def reward_noise(self) -> float:
        """Standard deviation of the Gaussian noise on every sampled reward (0 = none)."""
        return self._reward_noise

    @reward_noise.setter
    def reward_noise(self, value: float) -> None:
        noise = check_number("reward_noise", value, 0.0)
        if not math.isfinite(noise):
            raise ValueError(f"reward_noise must be a finite number, at least 0, got {value!r}")
        self._reward_noise = noise

    # --- editing --------------------------------------------------------------------------

    def set_reward(self, cell: object, action: int | str, reward: float) -> None:
        """Set the reward of moving from ``cell`` in direction ``action`` (``"UP"`` or 0)."""
        row, col = parse_cell(cell, self.rows, self.cols)
        self.rewards[row, col, _action(action)] = check_number("reward", reward)

    def set_wall(self, cell: object, action: int | str, wall: bool = True,
                 both_sides: bool = True) -> None:
        """Put (or remove) a wall on one side of a cell, and by default on the neighbour's side."""
        row, col = parse_cell(cell, self.rows, self.cols)
        a = _action(action)
        self._walls[row, col, a] = bool(wall)
        neighbour = self.neighbour((row, col), a)
        if both_sides and neighbour is not None:
            self._walls[neighbour + (_OPPOSITE[a],)] = bool(wall)
        self._update_moves()

    def set_walls(self, walls: np.ndarray) -> None:
        """Replace every wall at once with the bool array ``walls`` ``(rows, cols, 4)``.

        Each side is taken as given (a wall on one side of a pair of cells only
        blocks moves out of that cell), as in a file.
        """
        self._walls[...] = self._checked_walls(walls)
        self._update_moves()

    def set_terminal(self, cell: object, terminal: bool = True) -> None:
        """Mark (or unmark) a cell as terminal."""
        self.terminal[parse_cell(cell, self.rows, self.cols)] = terminal

    def set_start(self, cell: object) -> None:
        """Choose the start cell."""
        self.start = cell

    def resized(self, rows: int, cols: int) -> GridWorld:
        """A new ``rows × cols`` world keeping what fits of the rewards, walls and terminal
        cells; the start moves inside if it no longer fits; the settings stay."""
        rows = check_int("rows", rows, 1, 1000)
        cols = check_int("cols", cols, 1, 1000)
        r, c = min(rows, self.rows), min(cols, self.cols)
        rewards = np.zeros((rows, cols, N_ACTIONS))
        walls = np.zeros((rows, cols, N_ACTIONS), dtype=bool)
        terminal = np.zeros((rows, cols), dtype=bool)
        rewards[:r, :c], walls[:r, :c], terminal[:r, :c] = \
            self.rewards[:r, :c], self.walls[:r, :c], self.terminal[:r, :c]
        start = (min(self.start[0], rows - 1), min(self.start[1], cols - 1))
        # A plain GridWorld, whatever subclass this is (a subclass may build itself otherwise).
        return GridWorld.from_arrays(rewards, walls, terminal, start=start, slip=self.slip,
                                     max_steps=self.max_steps, reward_noise=self.reward_noise,
                                     render_mode=self.render_mode)

    def copy(self) -> GridWorld:
        """An independent copy (same rewards, walls, flags and settings), as a plain GridWorld."""
        return GridWorld.from_arrays(self.rewards.copy(), self.walls.copy(), self.terminal.copy(),
                                     start=self.start, slip=self.slip, max_steps=self.max_steps,
                                     reward_noise=self.reward_noise, render_mode=self.render_mode)

    # --- the model, for planning ----------------------------------------------------------

    def model(self) -> TabularModel:
        """Expected rewards and transition outcomes for value iteration."""
        n = self.n_states
        reward_of_move = np.where(self.valid, self.rewards.reshape(n, N_ACTIONS), 0.0)
        terminal = self.ends()
        if self.slip == 0.0:
            next_states = self.successor[:, :, None]
            probs = np.ones((n, N_ACTIONS, 1))
        else:
            # Outcome k = "the move went in direction k": intended with 1 - slip,
            # and each possible direction with slip / (number of possible directions).
            counts = np.maximum(self.valid.sum(axis=1, keepdims=True), 1)
            spread = self.slip * self.valid / counts
            probs = np.repeat(spread[:, None, :], N_ACTIONS, axis=1)
            probs = probs + (1 - self.slip) * np.eye(N_ACTIONS)[None]
            probs = np.where(self.valid[:, :, None], probs, np.eye(N_ACTIONS)[None])
            next_states = np.repeat(self.successor[:, None, :], N_ACTIONS, axis=1)
        expected = (probs * reward_of_move[:, None, :]).sum(-1) if self.slip else reward_of_move
        return TabularModel(next_states=next_states, probs=probs, rewards=expected,
                            valid=self.valid.copy(), terminal=terminal)

    def save(self, path: str | os.PathLike) -> Path:
        """Save as JSON, or as Teachingbox XML when ``path`` ends in ``.gridworld``
        (the same as ``cl.save_gridworld(world, path)``)."""
        return write_world(self, path, GridWorld.from_parts)

    @classmethod
    def load(cls, path: str | os.PathLike) -> GridWorld:
        """Load a world saved by :meth:`save` or by the Teachingbox editor
        (the same as ``cl.load_gridworld(path)``)."""
        return read_world(path, cls.from_parts)

    def to_gridworld(self) -> GridWorld:
        """A grid world is its own model (here for symmetry with CrawlerSim)."""
        return self.copy()

    # --- sampling -------------------------------------------------------------------------

    def _move(self, state: int, action: int):
        done = action
        slip = self._slip  # the checked value, read without the property on every step
        if slip and self.np_random.random() < slip:
            done = int(self.np_random.choice(np.flatnonzero(self.valid[state])))
        # item() with a flat index reads the (rows, cols, ...) arrays as they are now, edits
        # included, and returns a Python number: no reshape and no numpy scalar per step.
        next_state = self.successor.item(state, done)
        reward = self.rewards.item(state * N_ACTIONS + done)
        if self._reward_noise:  # no draw without noise: a noiseless world samples as before
            reward += self._reward_noise * float(self.np_random.standard_normal())
        terminated = self.terminal.item(next_state) or self.dead_end.item(next_state)
        return next_state, reward, terminated, {"executed_action": done}

    def sample_batch(self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator):
        """Vectorised ``step`` for many independent copies (used by ``batch_run``).

        Args:
            states, actions: int arrays of the same shape; actions must be possible.
            rng: the generator for slips and reward noise.

        Returns:
            ``(next_states, rewards, terminated)`` arrays of that shape.
        """
        done = actions
        if self.slip:
            slipped = rng.random(states.shape) < self.slip
            valid = self.valid[states]
            choice = (rng.random(states.shape)[..., None] * valid.sum(-1, keepdims=True)).astype(int)
            random_action = (np.cumsum(valid, axis=-1) > choice).argmax(axis=-1)
            done = np.where(slipped, random_action, actions)
        moves = states * N_ACTIONS + done  # flat positions: take() is quicker than [states, done]
        next_states = self.successor.take(moves)
        rewards = self.rewards.take(moves)
        if self._reward_noise:
            rewards = rewards + self._reward_noise * rng.standard_normal(rewards.shape)
        return next_states, rewards, self.ends().take(next_states)

    def ends(self) -> np.ndarray:
        """``(S,)``: the states where an episode ends, terminal cells and dead ends.

        This is the one rule for a cell with every move walled off, for worlds built,
        edited and loaded alike: it is allowed, and it is a dead end whose value is 0.
        """
        return self.terminal.reshape(-1) | self.dead_end

    @property
    def expected_rewards(self) -> np.ndarray:
        """Rewards as ``(S, 4)``, for learners and plots."""
        return self.rewards.reshape(self.n_states, N_ACTIONS)

    def __repr__(self) -> str:
        noise = f", reward_noise={self.reward_noise:g}" if self.reward_noise else ""
        return f"GridWorld({self.rows}, {self.cols}, slip={self.slip:g}{noise})"


def as_gridworld(world) -> GridWorld:
    """The grid world behind ``world``: a GridWorld itself (not a copy), or the expected
    reward table of an environment such as CrawlerSim (``to_gridworld()``)."""
    if isinstance(world, GridWorld):
        return world
    if callable(getattr(world, "to_gridworld", None)):
        return world.to_gridworld()
    raise ValueError(f"world must be a GridWorld or an environment with to_gridworld() "
                     f"(like cl.CrawlerSim()), got {world!r}")


_OPPOSITE = (Action.DOWN, Action.UP, Action.RIGHT, Action.LEFT)


def _action(action: int | str) -> int:
    if isinstance(action, str):
        try:
            return int(Action[action.strip().upper()])
        except KeyError:
            raise ValueError(f"action must be UP, DOWN, LEFT or RIGHT, got {action!r}") from None
    return check_action(action)
