"""The Q-table: one value per (state, action), backed by a numpy array.

Introduced in lesson 03. ``Q[s]`` is the row of four action values of state
``s``, ``Q[s, a]`` one value. The table remembers which actions are possible in
each state (from the environment), so greedy choices never pick an impossible
move, and it saves to a small versioned ``.npz`` file that any numpy can read
(no pickle), written atomically so a crash never leaves half a file.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from itertools import compress
from numbers import Integral
from pathlib import Path

import numpy as np

from crawlerlib._files import atomic_write_bytes, header_problem
from crawlerlib._validate import check_number
from crawlerlib.worlds.actions import N_ACTIONS

FORMAT = "crawlerlib.qtable"
VERSION = 1
NOT_A_TABLE = "{path} is not a crawlerlib Q-table file (save one with Q.save(path))"


class QTableFileError(ValueError):
    """A Q-table file that is corrupt, of another format, or for another world."""


class QTable:
    """Action values ``Q(s, a)`` for a grid-shaped environment.

    Args:
        env: the environment (GridWorld, CrawlerSim, CrawlerRobot, ...): gives the
            grid size, the labels and the possible actions.
        initial: the starting value of every entry; a high value ("optimistic
            initial values") makes the agent try every action.
    """

    def __init__(self, env, initial: float = 0.0) -> None:
        self.rows, self.cols, self.valid = _grid_of(env)
        self.n_states = self.rows * self.cols
        self.initial = check_number("initial", initial)
        self.values = np.full((self.n_states, N_ACTIONS), self.initial)

    # --- values ---------------------------------------------------------------------------

    def __getitem__(self, key):
        return self.values[key]

    def __setitem__(self, key, value) -> None:
        self.values[key] = value

    def action_values(self, state: int) -> np.ndarray:
        """The four values of ``state`` (a view; impossible actions included)."""
        return self.values[state]

    def max_value(self, state: int) -> float:
        """``max_a Q(state, a)`` over the possible actions (0 if none are possible)."""
        # Plain Python on the four numbers: several times faster than numpy calls, and
        # Q-learning asks this at every step.
        return max(compress(self.values[state].tolist(), self.valid[state].tolist()), default=0.0)

    def masked(self) -> np.ndarray:
        """A copy with ``-inf`` for impossible actions."""
        return np.where(self.valid, self.values, -np.inf)

    def greedy_actions(self) -> np.ndarray:
        """The greedy action of every state (lowest index on ties), shape ``(S,)``."""
        return self.masked().argmax(axis=1)

    def reset(self, initial: float | None = None) -> None:
        """Forget everything learned: every entry back to ``initial``."""
        if initial is not None:
            self.initial = check_number("initial", initial)
        self.values[...] = self.initial

    def copy(self) -> QTable:
        twin = object.__new__(QTable)
        twin.rows, twin.cols, twin.n_states = self.rows, self.cols, self.n_states
        twin.valid, twin.initial, twin.values = self.valid.copy(), self.initial, self.values.copy()
        return twin

    # --- files ----------------------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> Path:
        """Write the table to ``path`` (``.npz``), atomically."""
        header = {"format": FORMAT, "version": VERSION, "rows": self.rows, "cols": self.cols,
                  "initial": self.initial}
        buffer = io.BytesIO()
        np.savez(buffer, header=np.array(json.dumps(header)), values=self.values,
                 valid=self.valid)
        return atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike, env=None) -> QTable:
        """Read a table saved by :meth:`save`.

        Args:
            path: the file.
            env: if given, the table must be for a world of the same shape,
                walls and limits (the same possible moves).

        Raises:
            FileNotFoundError: no such file.
            QTableFileError: the file is corrupt, not a Q-table, of a newer
                version, or for a world of another size.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                values = np.array(data["values"], dtype=float)
                valid = np.array(data["valid"], dtype=bool)
        except FileNotFoundError:
            raise
        except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile, EOFError):
            # TypeError: a plain .npy file loads as one array, not as a table's archive.
            # numpy's own text is not shown: it can tell a student to allow pickle.
            raise QTableFileError(NOT_A_TABLE.format(path=path)) from None
        problem = header_problem(header, FORMAT, VERSION, "Q-table")
        if problem:
            raise QTableFileError(f"{path}: {problem}")
        rows, cols = header.get("rows"), header.get("cols")
        sizes_ok = all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in (rows, cols))
        shape = (rows * cols, N_ACTIONS) if sizes_ok else None
        if shape is None or values.shape != shape or valid.shape != shape:
            raise QTableFileError(f"{path} is damaged: its arrays do not match its {rows} × {cols} grid")
        if not np.all(np.isfinite(values)):
            raise QTableFileError(f"{path} is damaged: it holds values that are not finite")
        if env is not None and (env.rows, env.cols) != (rows, cols):
            raise QTableFileError(f"{path} holds a Q-table for a {rows} × {cols} world, "
                                  f"but this environment is {env.rows} × {env.cols}")
        if env is not None and not np.array_equal(_grid_of(env)[2], valid):
            raise QTableFileError(f"{path} holds a Q-table for a world with other walls/limits "
                                  "(other moves are possible), not for this environment")
        initial = header.get("initial", 0.0)
        if isinstance(initial, bool) or not isinstance(initial, (int, float)) or not np.isfinite(initial):
            raise QTableFileError(f"{path} is damaged: its initial value {initial!r} is not a number")
        table = object.__new__(cls)
        table.rows, table.cols, table.n_states = rows, cols, rows * cols
        table.initial = float(initial)
        table.values, table.valid = values, valid
        return table

    def __repr__(self) -> str:
        return f"QTable({self.rows} × {self.cols}, initial={self.initial:g})"


def _grid_of(env) -> tuple[int, int, np.ndarray]:
    """``rows, cols, valid`` of an environment, or a ValueError that says what one is."""
    try:
        rows, cols = env.rows, env.cols
        ok = all(isinstance(n, Integral) and not isinstance(n, bool) and n >= 1 for n in (rows, cols))
        valid = np.array(env.valid, dtype=bool).reshape(int(rows) * int(cols), N_ACTIONS) if ok else None
    except (AttributeError, TypeError, ValueError):
        valid = None
    if valid is None:
        raise ValueError("env must be an environment with rows, cols and valid moves, "
                         f"like cl.CrawlerSim(); got {env!r}")
    return int(rows), int(cols), valid
