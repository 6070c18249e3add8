"""VDBE: value-difference based exploration, the Teachingbox's own exploration method.

Tokic (KI 2010, LNAI 6359, pp. 203–210): instead of one ε for the whole world,
every state has its own ε(s), driven by how much learning still changes the
values there. After each step in state ``s`` the value of the move just made
changed by Δ (α times the TD error); then

    f(Δ, σ) = (1 − e^(−|Δ|/σ)) / (1 + e^(−|Δ|/σ))
    ε(s) ← δ · f(Δ, σ) + (1 − δ) · ε(s)

with δ = 1 / (number of actions) by default. Where the values have settled
(Δ ≈ 0) the robot stops exploring; where they still move — at the start, or
after the ground changed — it explores again. σ (in the units of Q, here
ticks) says how large a change counts as "still learning".

:class:`VDBESoftmax` (Tokic & Palm, KI 2011) explores by Softmax instead of
uniformly when it explores.

Both are a policy *and* an observer: add the same object to the agent as its
policy and as an observer (the learner may come before or after it)::

    vdbe = cl.VDBE(Q, sigma=1.0)
    agent = cl.Agent(vdbe)
    agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
    agent.add_observer(vdbe)

Introduced in lesson 04.
"""

from __future__ import annotations

import math

import numpy as np

from crawlerlib._validate import check_number, checked_property
from crawlerlib.learning.policies import (
    Policy,
    _as_list,
    _best,
    _mask_list,
    _possible,
    _possible_list,
    best_actions,
)


class VDBE(Policy):
    """ε-greedy with one ε per state, set by the recent changes of the values there.

    Args:
        values: the Q-table (a :class:`~crawlerlib.QTable`; VDBE needs its states).
        sigma: σ > 0, the inverse sensitivity: a value change of about σ ticks gives
            about half of the largest exploration push.
        delta: δ in (0, 1], how fast ε(s) follows; default 1 / the number of actions.
        epsilon: the starting ε of every state, in [0, 1] (1: explore everywhere at first).
        seed: seed of the policy's random generator.

    Attributes:
        epsilons: ``(S,)`` the present ε of every state.
    """

    sigma = checked_property("sigma", 0.0, None, low_open=True)

    def __init__(self, values, sigma: float = 1.0, delta: float | None = None, *,
                 epsilon: float = 1.0, seed: int | None = None) -> None:
        super().__init__(values, seed)
        n_states = getattr(values, "n_states", None)
        table = getattr(values, "values", None)
        if n_states is None or table is None:
            raise ValueError(f"{type(self).__name__} keeps one ε per state, so it needs a Q-table "
                             f"(cl.QTable(env)); got {values!r}")
        self.sigma = sigma
        n_actions = np.asarray(table).shape[1]
        self.delta = 1.0 / n_actions if delta is None else delta
        start = check_number("epsilon", epsilon, 0.0, 1.0)
        self.epsilons = np.full(n_states, start)
        self._seen = np.array(table, dtype=float, copy=True)
        self._last: tuple[int, int] | None = None

    @property
    def delta(self) -> float:
        return self._delta

    @delta.setter
    def delta(self, value: float) -> None:
        self._delta = check_number("delta", value, 0.0, 1.0, low_open=True)

    def epsilon_of(self, state) -> float:
        """ε of ``state``."""
        return float(self.epsilons[int(state)])

    # --- the observer side ------------------------------------------------------------

    def observe(self, transition) -> None:
        """Remember which move was made; ε(s) is updated in :meth:`after_step`, once the
        learners (before or after this observer) have changed the values."""
        self._last = (int(transition.state), int(transition.action))

    def begin_episode(self) -> None:
        """ε(s) carries over between episodes (it is about the values, not the episode)."""

    def after_step(self) -> None:
        if self._last is None:
            return
        s, a = self._last
        self._last = None
        now = float(self.values.values[s, a])
        change = now - self._seen[s, a]
        self._seen[s, a] = now
        self.epsilons[s] = self.delta * _pull(change, self.sigma) + (1 - self.delta) * self.epsilons[s]

    # --- the policy side --------------------------------------------------------------

    def probabilities(self, state, mask=None) -> np.ndarray:
        values = self._action_values(state)
        possible = _possible(mask, len(values))
        eps = self.epsilon_of(state)
        p = eps * self._explore_probabilities(values, possible)
        best = best_actions(values, mask)
        p[best] += (1.0 - eps) / len(best)
        return p

    def select(self, state, mask=None) -> int:
        row = _as_list(self.values.action_values(state))
        if self.rng.random() < self.epsilon_of(state):
            return self._explore(row, mask)
        return self._pick(_best(row, _mask_list(mask, len(row))))

    def _explore_probabilities(self, values: np.ndarray, possible: np.ndarray) -> np.ndarray:
        return possible / possible.sum()

    def _explore(self, row: list, mask) -> int:
        return self._pick(_possible_list(mask, len(row)))

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(sigma={self.sigma:g}, delta={self.delta:g}, "
                f"mean ε={self.epsilons.mean():.3f})")


class VDBESoftmax(VDBE):
    """VDBE whose exploring moves are drawn by Softmax (Tokic & Palm, KI 2011).

    With probability ε(s) a move drawn with P(a) ∝ exp(Q(s, a) / T) among the
    possible ones, otherwise a best one.

    Args:
        values, sigma, delta, epsilon, seed: as for :class:`VDBE`.
        temperature: T > 0 of the Softmax draw, in the units of Q.
    """

    temperature = checked_property("temperature", 0.0, None, low_open=True)

    def __init__(self, values, sigma: float = 1.0, delta: float | None = None, *,
                 temperature: float = 1.0, epsilon: float = 1.0, seed: int | None = None) -> None:
        super().__init__(values, sigma, delta, epsilon=epsilon, seed=seed)
        self.temperature = temperature

    def _explore_probabilities(self, values: np.ndarray, possible: np.ndarray) -> np.ndarray:
        z = np.where(possible, values, -np.inf)
        w = np.exp((z - z[possible].max()) / self.temperature)
        return w / w.sum()

    def _explore(self, row: list, mask) -> int:
        p = self._explore_probabilities(np.asarray(row, dtype=float), _possible(mask, len(row)))
        return int(self.rng.choice(len(p), p=p))

    def __repr__(self) -> str:
        return (f"VDBESoftmax(sigma={self.sigma:g}, delta={self.delta:g}, "
                f"temperature={self.temperature:g}, mean ε={self.epsilons.mean():.3f})")


def _pull(change: float, sigma: float) -> float:
    """f(Δ, σ) = (1 − e^(−|Δ|/σ)) / (1 + e^(−|Δ|/σ)), in [0, 1): 0 for no change."""
    x = math.exp(-abs(change) / sigma)
    return (1.0 - x) / (1.0 + x)
