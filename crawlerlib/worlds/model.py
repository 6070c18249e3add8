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

    def __post_init__(self) -> None:
        """Check shapes and probabilities at once, so a wrong model fails here, not deep in planning."""
        n = np.shape(self.rewards)[0] if np.ndim(self.rewards) == 2 else -1
        expected = {"rewards": (n, 4), "valid": (n, 4), "terminal": (n,)}
        for name, shape in expected.items():
            if np.shape(getattr(self, name)) != shape or n < 1:
                raise ValueError(f"{name} must have shape {shape} for a model of {n} states, "
                                 f"got {np.shape(getattr(self, name))}")
        if np.ndim(self.next_states) != 3 or np.shape(self.next_states)[:2] != (n, 4) \
                or np.shape(self.probs) != np.shape(self.next_states):
            raise ValueError(f"next_states and probs must both have shape ({n}, 4, K), "
                             f"got {np.shape(self.next_states)} and {np.shape(self.probs)}")
        if self.next_states.min() < 0 or self.next_states.max() >= n:
            raise ValueError(f"next_states must be state numbers between 0 and {n - 1}")
        # min/max rather than np.allclose: this runs for every plan of a model-based learner
        if self.probs.min() < 0 or np.abs(self.probs.sum(axis=-1) - 1.0).max() > 1e-8:
            raise ValueError("probs must be non-negative and sum to 1 over the outcomes of each (s, a)")
        if not np.isfinite(self.rewards).all():
            raise ValueError("rewards must be finite numbers (no NaN or infinity)")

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
