"""Tabular temporal-difference learners, attached to an agent as observers.

Introduced in lessons 03 (Q-learning) and 06 (the others). Each learner updates
a :class:`~crawlerlib.learning.qtable.QTable` from every transition it sees and
returns the TD error δ. α, γ and λ are attributes validated on every
assignment, so they may change between two steps.

A learner refuses a transition it cannot learn from before it writes anything:
a reward that is not a finite number (a NaN would spread through the whole
table), or a state or action outside its table (state −1 would silently write
into the last state).
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np

from crawlerlib._validate import check_choice, checked_property
from crawlerlib.learning.agent import Transition
from crawlerlib.learning.matching import check_same_world
from crawlerlib.worlds.actions import N_ACTIONS, Action
from crawlerlib.worlds.labels import cell_label


class TDLearner:
    """Shared parts: the table, α and γ. Subclasses define :meth:`target`."""

    needs_next_action = False
    alpha = checked_property("alpha", 0.0, 1.0, low_open=True)
    gamma = checked_property("gamma", 0.0, 1.0)

    def __init__(self, Q, alpha: float = 0.1, gamma: float = 0.9) -> None:
        if not (hasattr(Q, "values") and callable(getattr(Q, "max_value", None))):
            raise ValueError(f"{type(self).__name__} learns into a Q-table: pass cl.QTable(env), "
                             f"got {Q!r}")
        self.Q = Q
        self.alpha = alpha
        self.gamma = gamma

    def begin_episode(self) -> None:
        """Nothing to reset for one-step learners."""

    def target(self, t: Transition) -> float:
        raise NotImplementedError

    def td_error(self, t: Transition) -> float:
        """δ = target − Q(s, a).

        Raises:
            ValueError: the reward is not finite, or a state or the action is not in the table.
        """
        Q, s, a, reward = self.Q, t.state, t.action, t.reward
        try:  # quick tests at every step; _problem() finds the words
            if -1 < s < Q.n_states and -1 < a < N_ACTIONS and -1 < t.next_state < Q.n_states \
                    and reward - reward == 0.0:  # false for nan and ±inf
                # .item() gives a Python float: quicker arithmetic than a numpy scalar. It
                # (and the target's indexing) refuses a float or a bool as a state or action.
                return self.target(t) - Q.values.item(s, a)
        except (TypeError, IndexError):
            if self._problem(t) is None:
                raise  # a bug elsewhere, not in the transition
        raise ValueError(self._problem(t) or f"cannot learn from {t!r}")

    def _problem(self, t: Transition) -> str | None:
        """What is wrong with a transition, in words (``None``: nothing)."""
        n = self.Q.n_states
        for name in ("state", "next_state"):
            value = getattr(t, name)
            if not (_whole(value) and 0 <= value < n):
                return (f"{name} must be a state of the Q-table's {self.Q.rows} × {self.Q.cols} "
                        f"world (a whole number from 0 to {n - 1}), got {value!r}")
        if not (_whole(t.action) and 0 <= t.action < N_ACTIONS):
            return f"action must be 0, 1, 2 or 3 (UP, DOWN, LEFT, RIGHT), got {t.action!r}"
        where = (f"{Action(int(t.action)).name} in state {int(t.state)} "
                 f"({cell_label(*divmod(int(t.state), self.Q.cols))})")
        shown = f"{float(t.reward):g}" if isinstance(t.reward, Real) else repr(t.reward)
        if isinstance(t.reward, Real) and np.isfinite(t.reward):
            return None
        return (f"the environment gave the reward {shown} for {where}: a reward must be a "
                f"finite number (is there a NaN or an infinity in the world's rewards?); "
                f"{type(self).__name__} learned nothing from it")

    def observe(self, t: Transition) -> float:
        delta = self.td_error(t)
        self.Q.values[t.state, t.action] += self.alpha * delta
        return float(delta)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(alpha={self.alpha:g}, gamma={self.gamma:g})"


class QLearning(TDLearner):
    """The paper's Algorithm 1: Q(s,a) ← Q(s,a) + α [r + γ max_a' Q(s',a') − Q(s,a)].

    Off-policy: it learns the greedy policy's values whatever the agent does.
    """

    def target(self, t: Transition) -> float:
        if t.terminated:
            return t.reward
        return t.reward + self.gamma * self.Q.max_value(t.next_state)


class Sarsa(TDLearner):
    """On-policy: Q(s,a) ← Q(s,a) + α [r + γ Q(s',a') − Q(s,a)], a' the action actually taken next."""

    needs_next_action = True

    def target(self, t: Transition) -> float:
        if t.terminated or t.next_action is None:
            return t.reward
        return t.reward + self.gamma * self.Q[t.next_state, t.next_action]


class ExpectedSarsa(TDLearner):
    """Like SARSA, but averages over the policy's next action: r + γ Σ π(a'|s') Q(s',a')."""

    def __init__(self, Q, policy, alpha: float = 0.1, gamma: float = 0.9) -> None:
        super().__init__(Q, alpha, gamma)
        if not callable(getattr(policy, "probabilities", None)):
            raise ValueError(f"ExpectedSarsa needs the agent's policy (to average over its next "
                             f"action), e.g. ExpectedSarsa(Q, policy); got {policy!r}")
        check_same_world(getattr(policy, "values", None), f"the Q-table of its policy "
                         f"{type(policy).__name__}", Q, "the Q-table ExpectedSarsa learns into")
        self.policy = policy

    def target(self, t: Transition) -> float:
        if t.terminated:
            return t.reward
        mask = t.next_mask if t.next_mask is not None else self.Q.valid[t.next_state]
        p = self.policy.probabilities(t.next_state, mask)
        values = np.where(p > 0, self.Q[t.next_state], 0.0)
        return t.reward + self.gamma * float(p @ values)


def _whole(*numbers) -> bool:
    """True if every one is a whole number (an int or a numpy integer, not a bool or a float)."""
    return all(isinstance(x, Integral) and not isinstance(x, bool) for x in numbers)


TRACES = ("replacing", "accumulating")


class _TraceLearner(TDLearner):
    """Eligibility traces: every recently visited (s, a) shares in each TD error."""

    needs_next_action = True
    lam = checked_property("lam", 0.0, 1.0)

    def __init__(self, Q, alpha: float = 0.1, gamma: float = 0.9, lam: float = 0.8,
                 traces: str = "replacing") -> None:
        super().__init__(Q, alpha, gamma)
        self.lam = lam
        self.traces = check_choice("traces", traces, TRACES)
        self.eligibility = np.zeros_like(Q.values)

    def begin_episode(self) -> None:
        self.eligibility[...] = 0.0

    def observe(self, t: Transition) -> float:
        delta = self.td_error(t)
        if self.traces == "replacing":
            self.eligibility[t.state, t.action] = 1.0
        else:
            self.eligibility[t.state, t.action] += 1.0
        self.Q.values += self.alpha * delta * self.eligibility
        self.eligibility *= self.gamma * self.lam * self._keep_traces(t)
        return float(delta)

    def _keep_traces(self, t: Transition) -> float:
        return 1.0


class SarsaLambda(_TraceLearner, Sarsa):
    """SARSA(λ) with replacing or accumulating traces; λ = 0 is plain SARSA."""


class QLambda(_TraceLearner, QLearning):
    """Watkins's Q(λ): Q-learning with traces, cut after an exploratory (non-greedy) action."""

    def _keep_traces(self, t: Transition) -> float:
        if t.terminated or t.next_action is None:
            return 0.0
        values = self.Q.masked()[t.next_state]
        return 1.0 if values[t.next_action] == values.max() else 0.0
