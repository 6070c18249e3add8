"""Model-based learning: learn the world's table from experience, then plan on it.

This is the approach of the paper's earlier crawler: instead of nudging Q
towards each new sample (Q-learning), remember what every move did — the mean
reward of each (cell, action) and how often it led to each next cell — and
after every step plan the best values on that learned model with value
iteration. A move seen once is known, so on the deterministic robot this
learns from far fewer steps than Q-learning, at the price of planning (cheap
for 25 cells; each plan starts from the previous one's values).

Moves never tried have no model yet. By default they keep the value the
Q-table gave them — a table loaded from a file or learned in the simulator goes
on guiding the plan until the robot has tried those moves, and a fresh table
gives its initial value. ``optimistic=v`` values them at ``v`` instead: a high
``v`` makes the greedy policy go and try them ("optimism in the face of
uncertainty"). Technically an untried move leads to an imaginary end state
with that value as its reward, so value iteration gives it exactly that ``Q``.

The learned model saves to a small versioned ``.npz`` file (no pickle, written
atomically) next to the Q-table: :meth:`ModelBasedLearner.save_model` and
:meth:`ModelBasedLearner.load_model`; :class:`~crawlerlib.learning.checkpoint.Checkpoint`
saves both when given the learner.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np

from crawlerlib._files import atomic_write_bytes
from crawlerlib._reading import (
    DamagedArchive,
    FileProblem,
    NpzReader,
    ShapeMismatch,
)
from crawlerlib._validate import check_int, check_number, short_repr
from crawlerlib.learning.agent import Transition
from crawlerlib.learning.planning import value_iteration_sweeps
from crawlerlib.worlds.actions import N_ACTIONS
from crawlerlib.worlds.model import TabularModel

FORMAT = "crawlerlib.model"
VERSION = 1


class ModelFileError(ValueError):
    """A learned-model file that is corrupt, of another format, or for another world."""


class ModelBasedLearner:
    """An observer that learns a model of the world and re-plans after every step.

    It writes the planned action values into ``Q.values``, so the usual policies
    (ε-greedy, greedy, ...) act on the plan.

    Args:
        Q: the :class:`~crawlerlib.learning.qtable.QTable` to plan into.
        gamma: the discount factor, in [0, 1).
        optimistic: the value of moves never tried (``None``: the value the
            Q-table gave them — when the learner was made, or when someone
            else wrote it into the table later, e.g. by loading a file).
        theta: plan until no state value changes by more than this.
        max_sweeps: at most this many value-iteration sweeps per step.

    Attributes:
        visits: ``(S, 4)`` how often each move was tried.
        mean_reward: ``(S, 4)`` the mean reward seen for each move.
        counts: ``(S, 4, S)`` how often each move led to each next cell.
        terminal: ``(S,)`` cells seen to end an episode.
        prior: ``(S, 4)`` the Q-table's own values, used for moves never tried.
    """

    needs_next_action = False

    def __init__(self, Q, gamma: float = 0.9, optimistic: float | None = None,
                 theta: float = 1e-6, max_sweeps: int = 1000) -> None:
        self.Q = Q
        self.gamma = gamma
        self.optimistic = optimistic
        self.theta = check_number("theta", theta, 0, None, low_open=True)
        self.max_sweeps = check_int("max_sweeps", max_sweeps, 1)
        n = Q.n_states
        self.visits = np.zeros((n, N_ACTIONS), dtype=np.int64)
        self.mean_reward = np.zeros((n, N_ACTIONS))
        self.counts = np.zeros((n, N_ACTIONS, n))
        self.terminal = np.zeros(n, dtype=bool)
        self.prior = np.array(Q.values, dtype=float)
        self._written = self.prior.copy()  # what the table held after our last plan
        self._V = np.zeros(n + 1)  # the last plan's values (+ the imaginary end state)
        self.sweeps = 0  # sweeps used by the last plan

    @property
    def gamma(self) -> float:
        return self._gamma

    @gamma.setter
    def gamma(self, value: float) -> None:
        self._gamma = check_number("gamma", value, 0.0, 1.0, high_open=True)

    @property
    def optimistic(self) -> float | None:
        return self._optimistic

    @optimistic.setter
    def optimistic(self, value: float | None) -> None:
        self._optimistic = None if value is None else check_number("optimistic", value)

    def begin_episode(self) -> None:
        """Nothing to reset: the model holds across episodes."""

    def observe(self, t: Transition) -> float:
        """Add the transition to the model, re-plan, and return the TD error before planning."""
        s, a, s_next = int(t.state), int(t.action), int(t.next_state)
        bootstrap = 0.0 if t.terminated else self.gamma * self.Q.max_value(s_next)
        td_error = t.reward + bootstrap - self.Q[s, a]
        self.visits[s, a] += 1
        self.mean_reward[s, a] += (t.reward - self.mean_reward[s, a]) / self.visits[s, a]
        self.counts[s, a, s_next] += 1
        if t.terminated:
            self.terminal[s_next] = True
        self.plan()
        return float(td_error)

    def model(self) -> TabularModel:
        """The learned model, with one extra, imaginary end state (index ``S``) that
        every untried move leads to, with the reward that values it as ``optimistic``."""
        n = self.Q.n_states
        tried = self.visits > 0
        probs = np.zeros((n + 1, N_ACTIONS, n + 1))
        probs[:n, :, :n] = self.counts / np.maximum(self.visits, 1)[:, :, None]
        probs[:n, :, n] = ~tried
        probs[n, :, n] = 1.0
        self._adopt_outside_values()
        unknown = self.prior if self.optimistic is None else self.optimistic
        rewards = np.zeros((n + 1, N_ACTIONS))
        rewards[:n] = np.where(tried, self.mean_reward, unknown)
        valid = np.zeros((n + 1, N_ACTIONS), dtype=bool)
        valid[:n] = self.Q.valid
        next_states = np.broadcast_to(np.arange(n + 1), probs.shape)
        return TabularModel(next_states=next_states, probs=probs, rewards=rewards,
                            valid=valid, terminal=np.append(self.terminal, True))

    def plan(self) -> None:
        """Value iteration on the learned model, warm-started from the last plan."""
        sweep = None
        for sweep in value_iteration_sweeps(self.model(), self.gamma, V0=self._V):
            if sweep.residual < self.theta or sweep.index >= self.max_sweeps:
                break
        self._V, self.sweeps = sweep.V, sweep.index
        n = self.Q.n_states
        self.Q.values[self.Q.valid] = sweep.Q[:n][self.Q.valid]
        self._written = self.Q.values.copy()

    def _adopt_outside_values(self) -> None:
        """Values someone else wrote into the table since our last plan (a loaded
        file, a hand edit, a reset) become the values of the moves not tried yet."""
        changed = self.Q.values != self._written
        if changed.any():
            self.prior[changed] = self.Q.values[changed]
            self._written = self.Q.values.copy()

    # --- files ----------------------------------------------------------------------------

    def save_model(self, path: str | os.PathLike) -> Path:
        """Write the learned model (visits, mean rewards, transition counts, end cells)
        to ``path`` (``.npz``), atomically. Save the Q-table next to it.

        Raises:
            ValueError: the model holds something :meth:`load_model` would refuse
                (nothing is written then).
        """
        header = {"format": FORMAT, "version": VERSION, "rows": self.Q.rows, "cols": self.Q.cols}
        arrays = {"visits": self.visits, "mean_reward": self.mean_reward, "counts": self.counts,
                  "terminal": self.terminal}
        problem = _model_problem(arrays, self.Q)
        if problem:
            raise ValueError(f"this model cannot be saved ({problem})")
        buffer = io.BytesIO()
        np.savez(buffer, header=np.array(json.dumps(header)), **arrays)
        return atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def load_model(cls, path: str | os.PathLike, Q, **kwargs) -> ModelBasedLearner:
        """A learner on ``Q`` that knows the model saved at ``path``, with a fresh plan in ``Q``.

        Pass the Q-table saved with the model (:func:`~crawlerlib.learning.checkpoint.resume_qtable`):
        its values are used for the moves the model has not tried.

        The file is checked before its arrays are read: a regular file of at most
        ``crawlerlib._reading.MAX_NPZ_BYTES`` bytes (256 MiB) whose arrays are
        declared with the types and shapes of a model for ``Q``'s world; counts
        are whole numbers up to 2**53, and the plan on the model must give finite
        values (``Q`` is left as it was when the file is refused).

        Args:
            path: a file written by :meth:`save_model`.
            Q: the table to plan into (a world of the same size and walls).
            **kwargs: ``gamma``, ``optimistic``, ... as for the constructor.

        Raises:
            FileNotFoundError: no such file.
            ModelFileError: the file is corrupt, not a model, of a newer version,
                for a world of another size or with other walls/limits, or not a
                regular file.
        """
        learner = cls(Q, **kwargs)
        path = Path(path)
        try:
            arrays = _read_model(path, Q)
        except DamagedArchive:
            raise ModelFileError(f"{path} is not a crawlerlib model file "
                                 "(save one with learner.save_model(path))") from None
        except FileProblem as problem:
            raise ModelFileError(f"{path}: {problem}") from None
        learner.visits = arrays["visits"].astype(np.int64)
        learner.mean_reward = arrays["mean_reward"].astype(float)
        learner.counts = arrays["counts"].astype(float)
        learner.terminal = arrays["terminal"].astype(bool)
        before = Q.values.copy()
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # we check the outcome below
                learner.plan()
            finite = bool(np.isfinite(Q.values).all())
        except ValueError:
            finite = False
        if not finite:
            Q.values[...] = before
            raise ModelFileError(f"{path} is damaged: planning on its model gives values that are "
                                 "not finite numbers (its rewards are far too large)")
        return learner

    def __repr__(self) -> str:
        return f"ModelBasedLearner(gamma={self.gamma:g}, optimistic={self.optimistic!r})"


#: The largest visit or transition count a model file may hold: whole numbers are exact
#: in a float up to 2**53, so counts and their sums stay exact.
MAX_COUNT = 2**53
_MEMBERS = ("header", "visits", "mean_reward", "counts", "terminal")
_HEADER_KEYS = ("format", "version", "rows", "cols")


def _read_model(path: Path, Q) -> dict[str, np.ndarray]:
    """The arrays of a model file for ``Q``'s world, each checked before it is read."""
    n = Q.n_states
    with NpzReader(path) as archive:
        header = archive.header(_MEMBERS, FORMAT, VERSION, "model", _HEADER_KEYS,
                                "save one with learner.save_model(path)")
        if (header.get("rows"), header.get("cols")) != (Q.rows, Q.cols):
            raise FileProblem(f"it holds a model of a {short_repr(header.get('rows'))} × "
                              f"{short_repr(header.get('cols'))} world, but this Q-table is "
                              f"{Q.rows} × {Q.cols}")
        shapes = {"visits": (n, N_ACTIONS), "mean_reward": (n, N_ACTIONS),
                  "counts": (n, N_ACTIONS, n), "terminal": (n,)}
        arrays = {}
        for key, shape in shapes.items():
            try:
                arrays[key] = archive.array(key, "b" if key == "terminal" else "iuf", shape)
            except ShapeMismatch:
                raise FileProblem(f"damaged: its {key} array does not fit a "
                                  f"{Q.rows} × {Q.cols} world") from None
            except DamagedArchive:
                raise
            except FileProblem as problem:
                raise FileProblem(f"damaged: {problem}") from None
    problem = _model_problem(arrays, Q)
    if problem:
        raise FileProblem(problem)
    return arrays


def _model_problem(arrays: dict, Q) -> str | None:
    """What is wrong with a model's arrays for the table ``Q``, or ``None`` (load and save)."""
    n = Q.n_states
    shapes = {"visits": (n, N_ACTIONS), "mean_reward": (n, N_ACTIONS), "counts": (n, N_ACTIONS, n),
              "terminal": (n,)}
    for key, shape in shapes.items():
        if np.shape(arrays[key]) != shape or np.asarray(arrays[key]).dtype.kind not in "biuf":
            return f"damaged: its {key} array does not fit a {Q.rows} × {Q.cols} world"
    if not all(np.all(np.isfinite(arrays[key])) for key in ("visits", "mean_reward", "counts")):
        return "damaged: it holds values that are not finite"
    visits, counts = arrays["visits"], arrays["counts"]
    for name, array in (("visits", visits), ("counts", counts)):
        if np.any(array < 0) or np.any(array > MAX_COUNT) or np.any(array != np.round(array)):
            return f"damaged: its {name} are not whole numbers from 0 to 2**53"
    if not np.array_equal(counts.sum(axis=2), visits):
        return "damaged: its transition counts do not add up to its visits"
    if np.any(visits[~np.asarray(Q.valid, dtype=bool)] > 0):
        return "it is for a world with other walls/limits: it has tried moves this world does not allow"
    return None

