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
import math
import os
from itertools import compress
from numbers import Integral
from pathlib import Path

import numpy as np

from crawlerlib._files import atomic_write_bytes
from crawlerlib._reading import (
    DamagedArchive,
    FileProblem,
    NpzReader,
    ShapeMismatch,
)
from crawlerlib._validate import check_number, short_repr
from crawlerlib.worlds.actions import N_ACTIONS

FORMAT = "crawlerlib.qtable"
VERSION = 1
NOT_A_TABLE = "{path} is not a crawlerlib Q-table file (save one with Q.save(path))"
MAX_SIDE = 1000  # rows and cols, as for every grid environment
_MEMBERS = ("header", "values", "valid")
_HEADER_KEYS = ("format", "version", "rows", "cols", "initial")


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
        self.rows, self.cols, valid = _grid_of(env)
        self.n_states = self.rows * self.cols
        self.valid = valid
        self.initial = check_number("initial", initial)
        self.values = np.full((self.n_states, N_ACTIONS), self.initial)

    @property
    def valid(self) -> np.ndarray:
        """``(S, 4)`` bool, the moves possible in each state: the world's, so read-only."""
        return self._valid

    @valid.setter
    def valid(self, valid) -> None:
        array = np.asarray(valid)
        if array.shape != (self.n_states, N_ACTIONS) or (
                array.dtype != bool and not np.isin(array, (0, 1)).all()):
            raise ValueError(f"valid must be a ({self.n_states}, 4) array of True/False (or 1/0), "
                             f"a flag for each move of each state; got {short_repr(valid)}")
        self._valid = array.astype(bool)  # the table's own copy
        self._valid.flags.writeable = False
        self._possible = self._valid.tolist()  # as Python flags, for max_value at every step

    # --- values ---------------------------------------------------------------------------

    def __getitem__(self, key):
        if type(key) is tuple and len(key) == 2:  # Q[s, a], at every step: checked inline
            s, a = key
            if type(s) is int and type(a) is int and 0 <= s < self.n_states and 0 <= a < N_ACTIONS:
                return self.values[key]
        return self.values[self._checked_key(key)]

    def __setitem__(self, key, value) -> None:
        """Write values; a NaN, an infinity or a value that is not a number is refused
        (a single NaN would spread through every update that reads it)."""
        if type(key) is not tuple or len(key) != 2 or type(key[0]) is not int \
                or type(key[1]) is not int or not 0 <= key[0] < self.n_states \
                or not 0 <= key[1] < N_ACTIONS:
            key = self._checked_key(key)
        kind = type(value)
        if kind is float or kind is np.float64:  # the learners' case: no numpy call
            if not math.isfinite(value):
                raise ValueError(self._not_finite(key, value))
        elif kind is not int:
            array = np.asarray(value)
            if array.dtype.kind not in "fiu":
                raise ValueError(f"Q-values must be numbers, got {short_repr(value)} for {self._where(key)}")
            if not np.isfinite(array).all():
                raise ValueError(self._not_finite(key, value))
        self.values[key] = value

    def _checked_key(self, key):
        """``key`` if every state and action it names is in range; negative numbers are
        refused (numpy would read ``Q[-1]`` as the last state)."""
        if type(key) is tuple and len(key) == 2 and type(key[0]) is int and type(key[1]) is int:
            if 0 <= key[0] < self.n_states and 0 <= key[1] < N_ACTIONS:
                return key
        elif type(key) is int and 0 <= key < self.n_states:
            return key
        parts = key if isinstance(key, tuple) else (key,)
        if any(part is None for part in parts):
            return key  # np.newaxis: numpy's own rules apply
        if len([p for p in parts if p is not Ellipsis]) > 2:
            raise IndexError(f"a Q-table has two indices, Q[state, action]; got {len(parts)}")
        if any(part is Ellipsis for part in parts):
            at = parts.index(Ellipsis)
            dims = list(range(at)) + list(range(2 - (len(parts) - at - 1), 2))
            parts = parts[:at] + parts[at + 1:]
        else:
            dims = list(range(len(parts)))
        for dim, part in zip(dims, parts):
            self._check_index(dim, part)
        return key

    def _check_index(self, dim: int, part) -> None:
        name, size = ("state", self.n_states) if dim == 0 else ("action", N_ACTIONS)
        allowed = (f"a state number from 0 to {self.n_states - 1}" if dim == 0
                   else "an action from 0 to 3 (UP, DOWN, LEFT, RIGHT)")
        if isinstance(part, (Integral, np.integer)) and not isinstance(part, (bool, np.bool_)):
            if not 0 <= part < size:
                raise IndexError(f"{name} must be {allowed}, got {part!r}")
        elif isinstance(part, (list, np.ndarray)):
            array = np.asarray(part)
            if array.dtype.kind in "iu" and array.size and (array.min() < 0 or array.max() >= size):
                bad = array[(array < 0) | (array >= size)].flat[0]
                raise IndexError(f"{name} must be {allowed}, got {bad!r}")

    def _where(self, key) -> str:
        if type(key) is tuple and len(key) == 2 and all(type(k) is int for k in key):
            return f"state {key[0]}, action {key[1]}"
        return f"Q[{short_repr(key)}]"

    def _not_finite(self, key, value) -> str:
        return (f"Q-values must be finite numbers (no NaN or infinity), got {short_repr(value)} "
                f"for {self._where(key)}")

    def action_values(self, state: int) -> np.ndarray:
        """The four values of ``state`` (a view; impossible actions included)."""
        if type(state) is int and 0 <= state < self.n_states:  # every step: checked inline
            return self.values[state]
        return self.values[self._checked_key(state)]

    def max_value(self, state: int) -> float:
        """``max_a Q(state, a)`` over the possible actions (0 if none are possible)."""
        # Plain Python on the four numbers: several times faster than numpy calls, and
        # Q-learning asks this at every step.
        if not 0 <= state < self.n_states:
            self._check_index(0, state)
        return max(compress(self.values[state].tolist(), self._possible[state]), default=0.0)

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
        twin.valid, twin.initial, twin.values = self.valid, self.initial, self.values.copy()
        return twin

    # --- files ----------------------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> Path:
        """Write the table to ``path`` (``.npz``), atomically.

        Raises:
            ValueError: the table holds something :meth:`load` would refuse
                (a NaN or an infinity written into ``values`` directly, an
                ``initial`` that is not a number, arrays of the wrong shape);
                nothing is written then.
        """
        header = {"format": FORMAT, "version": VERSION, "rows": self.rows, "cols": self.cols,
                  "initial": self.initial}
        values, valid = np.asarray(self.values), np.asarray(self.valid)
        problem = _table_problem(header, values, valid)
        if problem:
            raise ValueError(f"this Q-table cannot be saved: {problem}")
        buffer = io.BytesIO()
        np.savez(buffer, header=np.array(json.dumps(header)), values=values.astype(float),
                 valid=valid)
        return atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike, env=None) -> QTable:
        """Read a table saved by :meth:`save`.

        The file is checked before its arrays are read: it must be a regular file
        of at most ``crawlerlib._reading.MAX_NPZ_BYTES`` bytes (256 MiB), and each
        array's declared type and shape must be those of a table for the grid its
        header names (at most 1000 × 1000), so a small hostile file cannot make
        this read much more than the table it claims to hold.

        Args:
            path: the file.
            env: if given, the table must be for a world of the same shape,
                walls and limits (the same possible moves).

        Raises:
            FileNotFoundError: no such file.
            QTableFileError: the file is corrupt, not a Q-table, of a newer
                version, for a world of another size, or not a regular file.
        """
        path = Path(path)
        try:
            header, values, valid = _read_table(path)
        except DamagedArchive:
            # numpy's own text is not shown: it can tell a student to allow pickle.
            raise QTableFileError(NOT_A_TABLE.format(path=path)) from None
        except FileProblem as problem:
            raise QTableFileError(f"{path}: {problem}") from None
        rows, cols = header["rows"], header["cols"]
        if env is not None and (env.rows, env.cols) != (rows, cols):
            raise QTableFileError(f"{path} holds a Q-table for a {rows} × {cols} world, "
                                  f"but this environment is {env.rows} × {env.cols}")
        if env is not None and not np.array_equal(_grid_of(env)[2], valid):
            raise QTableFileError(f"{path} holds a Q-table for a world with other walls/limits "
                                  "(other moves are possible), not for this environment")
        table = object.__new__(cls)
        table.rows, table.cols, table.n_states = rows, cols, rows * cols
        table.initial = float(header["initial"])
        table.values, table.valid = values, valid
        return table

    def __repr__(self) -> str:
        return f"QTable({self.rows} × {self.cols}, initial={self.initial:g})"


def _read_table(path: Path) -> tuple[dict, np.ndarray, np.ndarray]:
    """Header and arrays of a Q-table file, each checked before the next is read."""
    with NpzReader(path) as archive:
        header = archive.header(_MEMBERS, FORMAT, VERSION, "Q-table", _HEADER_KEYS,
                                "save one with Q.save(path)")
        rows, cols = header.get("rows"), header.get("cols")
        if not all(_is_size(n) for n in (rows, cols)):
            raise FileProblem(f"damaged: its grid of {short_repr(rows)} × {short_repr(cols)} is not one of "
                              f"1 to {MAX_SIDE} rows and columns")
        shape = (rows * cols, N_ACTIONS)
        try:
            values = archive.array("values", "fiu", shape).astype(float)
            valid = archive.array("valid", "b", shape, itemsize=1)
        except ShapeMismatch as problem:
            raise FileProblem(f"damaged: its arrays do not match its {rows} × {cols} grid "
                              f"({problem})") from None
        except DamagedArchive:
            raise
        except FileProblem as problem:
            raise FileProblem(f"damaged: {problem}") from None
    problem = _table_problem(header, values, valid)
    if problem:
        raise FileProblem(f"damaged: {problem}")
    return header, values, valid


def _table_problem(header: dict, values: np.ndarray, valid: np.ndarray) -> str | None:
    """What :meth:`QTable.load` would refuse in a table's content (shared with save)."""
    rows, cols = header.get("rows"), header.get("cols")
    if not all(_is_size(n) for n in (rows, cols)):
        return (f"its grid of {short_repr(rows)} × {short_repr(cols)} is not one of 1 to {MAX_SIDE} "
                "rows and columns")
    shape = (rows * cols, N_ACTIONS)
    if values.shape != shape or valid.shape != shape or values.dtype.kind not in "fiu" \
            or valid.dtype.kind != "b":
        return f"its arrays do not match its {rows} × {cols} grid"
    if not np.all(np.isfinite(values)):
        state, action = np.argwhere(~np.isfinite(values))[0]
        return (f"it holds values that are not finite (state {state}, action {action} is "
                f"{values[state, action]}); Q-values must be finite numbers")
    initial = header.get("initial")
    if isinstance(initial, bool) or not isinstance(initial, (int, float)) or not np.isfinite(initial):
        return f"its initial value {short_repr(initial)} is not a number"
    return None


def _is_size(n: object) -> bool:
    return isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_SIDE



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
