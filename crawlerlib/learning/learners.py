"""Tabular temporal-difference learners, attached to an agent as observers.

Introduced in lessons 03 (Q-learning) and 06 (the others). Each learner updates
a :class:`~crawlerlib.learning.qtable.QTable` from every transition it sees and
returns the TD error δ. α, γ and λ are attributes validated on every
assignment, so they may change between two steps.

A learner refuses a transition it cannot learn from before it writes anything:
a reward that is not a finite number (a NaN would spread through the whole
table), or a state or action outside its table (state −1 would silently write
into the last state).

:data:`LEARNERS` is the one registry of them: name, class, label, whether each is
on-policy or needs λ, and :data:`RANGES` holds their parameters' allowed ranges.
The command line, ``batch_run`` and the dashboard read it, so a new learner is
added here, in this file, and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from crawlerlib._validate import check_choice
from crawlerlib.learning.agent import Transition
from crawlerlib.learning.helpers import Range
from crawlerlib.learning.matching import check_same_world
from crawlerlib.worlds.actions import N_ACTIONS, Action
from crawlerlib.worlds.labels import cell_label

#: The learners' parameters and their allowed ranges (written once: the learners, the
#: command line, ``batch_run`` and the dashboard's sliders all read them here).
RANGES = {
    "alpha": Range(0.0, 1.0, low_open=True, shown=(0.01, 1.0)),
    "gamma": Range(0.0, 1.0, shown=(0.0, 0.999)),
    "lam": Range(0.0, 1.0, shown=(0.0, 1.0)),
}


class TDLearner:
    """Shared parts: the table, α and γ. Subclasses define :meth:`target`."""

    needs_next_action = False
    alpha = RANGES["alpha"].attribute("alpha")
    gamma = RANGES["gamma"].attribute("gamma")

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
    lam = RANGES["lam"].attribute("lam")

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


@dataclass(frozen=True)
class LearnerInfo:
    """One entry of :data:`LEARNERS`.

    Attributes:
        name: the key the command line, ``batch_run`` and ``cl.LAB_SETTINGS`` use.
        kind: the learner's class.
        label: the name shown to a student (the dashboard's menu).
        on_policy: learns the values of the policy it follows (SARSA) rather than of the
            greedy one (Q-learning).
        needs_lambda: has eligibility traces, so it takes ``lam`` and ``traces``.
        needs_policy: averages over the policy's next action, so it is made with the policy.
    """

    name: str
    kind: type
    label: str
    on_policy: bool
    needs_lambda: bool = False
    needs_policy: bool = False

    @property
    def needs_next_action(self) -> bool:
        """It updates only once the next action is chosen (SARSA, and the trace learners)."""
        return bool(self.kind.needs_next_action)

    @property
    def parameters(self) -> tuple[str, ...]:
        """The parameters it takes, each with its range in :data:`RANGES`."""
        return ("alpha", "gamma", "lam") if self.needs_lambda else ("alpha", "gamma")

    def make(self, Q, *, alpha: float = 0.1, gamma: float = 0.9, lam: float = 0.8,
             traces: str = "replacing", policy=None) -> TDLearner:
        """A new learner into ``Q`` (``lam`` and ``traces`` are used only if it has traces,
        ``policy`` only if it averages over the policy)."""
        if self.needs_policy:
            return self.kind(Q, policy, alpha, gamma)
        if self.needs_lambda:
            return self.kind(Q, alpha, gamma, lam, traces)
        return self.kind(Q, alpha, gamma)


#: Every tabular learner, by name, in the order menus list them.
LEARNERS: dict[str, LearnerInfo] = {info.name: info for info in (
    LearnerInfo("q_learning", QLearning, "Q-learning", on_policy=False),
    LearnerInfo("sarsa", Sarsa, "SARSA", on_policy=True),
    LearnerInfo("expected_sarsa", ExpectedSarsa, "Expected SARSA", on_policy=True,
                needs_policy=True),
    LearnerInfo("q_lambda", QLambda, "Q(λ)", on_policy=False, needs_lambda=True),
    LearnerInfo("sarsa_lambda", SarsaLambda, "SARSA(λ)", on_policy=True, needs_lambda=True),
)}


def learner_info(name: str) -> LearnerInfo:
    """The registry's entry for ``name`` (a key of :data:`LEARNERS` or a label).

    Raises:
        ValueError: naming the learners there are.
    """
    if isinstance(name, str):
        for info in LEARNERS.values():
            if name in (info.name, info.label):
                return info
    names = ", ".join(repr(key) for key in LEARNERS)
    labels = ", ".join(repr(info.label) for info in LEARNERS.values())
    raise ValueError(f"algorithm must be one of {names} (or a label: {labels}), got {name!r}")


def make_learner(name: str, Q, *, alpha: float = 0.1, gamma: float = 0.9, lam: float = 0.8,
                 traces: str = "replacing", policy=None) -> TDLearner:
    """A learner from the registry, e.g. ``make_learner("sarsa", Q, alpha=0.5)``.

    ``policy`` (the agent's) is needed by Expected SARSA; ``lam`` and ``traces`` by
    the λ learners. Each parameter is checked against :data:`RANGES`.
    """
    return learner_info(name).make(Q, alpha=alpha, gamma=gamma, lam=lam, traces=traces,
                                   policy=policy)
