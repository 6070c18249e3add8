"""The model of a tabular world, as the arrays that planning needs.

Value iteration needs, for every state ``s`` and action ``a``, the expected
reward and the distribution of next states. We store that distribution as ``K``
possible outcomes per (s, a): ``next_states[s, a, k]`` with probability
``probs[s, a, k]``. A deterministic world has ``K = 1``; a slippery grid world
has ``K = 4`` (the four directions it may slip into); a learned model may use
``K = n_states``. This keeps a 100 × 100 grid small (no dense S × S matrix) and
lets every Bellman sweep be one vectorised numpy expression.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TabularModel:
    """Expected rewards and transition outcomes of a world with ``S`` states and 4 actions.

    Attributes:
        next_states: int array ``(S, 4, K)``, the possible next states.
        probs: float array ``(S, 4, K)``, their probabilities (each row sums to 1).
        rewards: float array ``(S, 4)``, the expected reward of each (state, action).
        valid: bool array ``(S, 4)``, which actions may be taken in each state.
        terminal: bool array ``(S,)``, states where an episode ends (value 0).
    """

    next_states: np.ndarray
    probs: np.ndarray
    rewards: np.ndarray
    valid: np.ndarray
    terminal: np.ndarray

    @property
    def n_states(self) -> int:
        return int(self.rewards.shape[0])

    @property
    def deterministic(self) -> bool:
        """True when every valid action has a single certain outcome."""
        certain = np.isclose(self.probs.max(axis=-1), 1.0)
        return bool(np.all(certain | ~self.valid))

    def successor(self) -> np.ndarray:
        """The most likely next state of each (state, action), shape ``(S, 4)``."""
        best = self.probs.argmax(axis=-1)
        return np.take_along_axis(self.next_states, best[..., None], axis=-1)[..., 0]
