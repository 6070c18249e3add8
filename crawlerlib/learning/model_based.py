"""Model-based learning: learn the world's table from experience, then plan on it.

This is the approach of the paper's earlier crawler: instead of nudging Q
towards each new sample (Q-learning), remember what every move did — the mean
reward of each (cell, action) and how often it led to each next cell — and
after every step plan the best values on that learned model with value
iteration. A move seen once is known, so on the deterministic robot this
learns from far fewer steps than Q-learning, at the price of planning (cheap
for 25 cells; each plan starts from the previous one's values).

Moves never tried have no model yet. By default they keep the Q-table's
initial value; ``optimistic=v`` values them at ``v`` instead: a high ``v`` makes
the greedy policy go and try them ("optimism in the face of uncertainty").
Technically an untried move leads to an imaginary end state with reward
``v``, so value iteration gives it exactly ``Q = v``.
"""

from __future__ import annotations

import numpy as np

from crawlerlib._validate import check_int, check_number
from crawlerlib.learning.agent import Transition
from crawlerlib.learning.planning import value_iteration_sweeps
from crawlerlib.worlds.actions import N_ACTIONS
from crawlerlib.worlds.model import TabularModel


class ModelBasedLearner:
    """An observer that learns a model of the world and re-plans after every step.

    It writes the planned action values into ``Q.values``, so the usual policies
    (ε-greedy, greedy, ...) act on the plan.

    Args:
        Q: the :class:`~crawlerlib.learning.qtable.QTable` to plan into.
        gamma: the discount factor, in [0, 1).
        optimistic: the value of moves never tried (``None``: the table's
            initial value).
        theta: plan until no state value changes by more than this.
        max_sweeps: at most this many value-iteration sweeps per step.

    Attributes:
        visits: ``(S, 4)`` how often each move was tried.
        mean_reward: ``(S, 4)`` the mean reward seen for each move.
        counts: ``(S, 4, S)`` how often each move led to each next cell.
        terminal: ``(S,)`` cells seen to end an episode.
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
        unknown = self.Q.initial if self.optimistic is None else self.optimistic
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

    def __repr__(self) -> str:
        return f"ModelBasedLearner(gamma={self.gamma:g}, optimistic={self.optimistic!r})"
