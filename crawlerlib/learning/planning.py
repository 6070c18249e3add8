"""Value iteration: planning with a model of the world (lesson 02).

The Bellman optimality update, for every state at once:

    Q(s, a) = R(s, a) + γ Σ_s' P(s' | s, a) V(s')
    V(s)    = max_a Q(s, a)   (over the possible actions)

repeated ("sweeps") until V changes by less than ``theta``. Each sweep is one
numpy expression over the model arrays of
:class:`~crawlerlib.worlds.model.TabularModel`, so even a 100 × 100 grid plans
quickly (timings: docs/performance.md). :func:`value_iteration_sweeps` yields every sweep, for lessons and
the stepper widget that show planning one sweep at a time.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from crawlerlib._validate import check_int, check_number
from crawlerlib.learning.helpers import by_action
from crawlerlib.worlds.gridworld import as_gridworld
from crawlerlib.worlds.model import TabularModel


def model_of(world) -> TabularModel:
    """The :class:`TabularModel` of a GridWorld, a CrawlerSim (its expected table) or a model."""
    if isinstance(world, TabularModel):
        return world
    if callable(getattr(world, "model", None)):
        return world.model()
    try:
        return as_gridworld(world).model()  # a CrawlerSim: its expected table
    except ValueError:
        raise ValueError(f"expected a GridWorld, CrawlerSim or TabularModel, got {world!r}") from None


@dataclass(frozen=True)
class Sweep:
    """The state of value iteration after sweep number ``index`` (1 = the first)."""

    index: int
    V: np.ndarray
    Q: np.ndarray
    residual: float


def bellman_backup(model: TabularModel, V: np.ndarray, gamma: float) -> np.ndarray:
    """One Bellman update: ``Q(s, a)`` from ``V``; impossible actions get ``-inf``."""
    return _Sweeper(model).backup(V, gamma)


def state_values(model: TabularModel, Q: np.ndarray) -> np.ndarray:
    """``V(s) = max_a Q(s, a)``; 0 for terminal states and states without a possible action."""
    stuck = model.terminal | ~by_action(np.logical_or, model.valid)
    return np.where(stuck, 0.0, by_action(np.maximum, np.where(model.valid, Q, -np.inf)))


class _Sweeper:
    """A model's arrays laid out once for fast sweeps: the same Bellman update, quicker.

    A sweep reads ``V`` at every outcome and weighs it by its probability. It is
    done as ``K`` in-place passes over contiguous, action-major ``(4, S)`` arrays,
    which makes fewer temporaries than one gather of the whole ``(S, 4, K)`` block.
    When every action has the same outcome states (a slippery grid: outcome ``k`` is
    "went in direction k"), ``V`` is read once per state rather than once per action.
    benchmarks/bench_core.py times it against pymdptoolbox.
    """

    def __init__(self, model: TabularModel):
        next_states, k = model.next_states, model.next_states.shape[-1]
        self.shared = k > 1 and bool((next_states == next_states[:, :1]).all())
        outcomes = next_states[:, 0, :].T if self.shared else next_states.transpose(2, 1, 0)
        self.outcomes = np.ascontiguousarray(outcomes)  # (K, S) if shared, else (K, 4, S)
        self.probs = np.ascontiguousarray(model.probs.transpose(2, 1, 0))  # (K, 4, S)
        self.certain = k == 1 and bool((self.probs == 1.0).all())
        self.rewards = np.where(model.valid, model.rewards, -np.inf).T.copy()  # -inf: impossible
        self.stuck = model.terminal | ~by_action(np.logical_or, model.valid)
        self.any_stuck = bool(self.stuck.any())
        self._term = np.empty(self.rewards.shape)

    def backup(self, V: np.ndarray, gamma: float) -> np.ndarray:
        """``Q = R + γ Σ_k P_k V[next_k]``, with ``-inf`` for impossible actions (a new array)."""
        if self.certain:  # one sure outcome per (s, a): no weights to multiply by
            Q = V.take(self.outcomes[0])
        else:
            Q = np.multiply(self.probs[0], V.take(self.outcomes[0]))
            for outcomes, probs in zip(self.outcomes[1:], self.probs[1:]):
                np.multiply(probs, V.take(outcomes), out=self._term)
                Q += self._term
        Q *= gamma
        Q += self.rewards
        return Q.T  # (S, 4), a view of the action-major array

    def values(self, Q: np.ndarray) -> np.ndarray:
        """``V(s) = max_a Q(s, a)`` of a backed-up ``Q``; 0 where the robot is stuck or done."""
        best = by_action(np.maximum, Q)
        return np.where(self.stuck, 0.0, best) if self.any_stuck else best


def value_iteration_sweeps(world, gamma: float, V0: np.ndarray | None = None) -> Iterator[Sweep]:
    """Yield one :class:`Sweep` after another, for ever (the caller decides when to stop)."""
    model = model_of(world)
    gamma = _check_gamma(gamma, model)
    V = np.zeros(model.n_states) if V0 is None else np.array(V0, dtype=float)
    sweeper = _Sweeper(model)
    index = 0
    while True:
        Q = sweeper.backup(V, gamma)
        new_V = sweeper.values(Q)
        index += 1
        residual = float(np.max(np.abs(new_V - V))) if V.size else 0.0
        V = new_V
        yield Sweep(index, V, Q, residual)


def value_iteration(world, gamma: float = 0.9, theta: float = 1e-8,
                    max_sweeps: int = 100_000, history: list | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Plan the optimal values of ``world`` with discount ``gamma``.

    Args:
        world: a GridWorld, a CrawlerSim (its expected reward table) or a TabularModel.
        gamma: the discount factor in [0, 1] (1 only for worlds with terminal states).
        theta: stop when no state value changes by more than this.
        max_sweeps: give up (with a warning) after this many sweeps.
        history: if a list is given, every :class:`Sweep` is appended to it.

    Returns:
        ``(V, Q)``: state values ``(S,)`` and action values ``(S, 4)``, with
        ``-inf`` for impossible actions.
    """
    theta = check_number("theta", theta, 0, None, low_open=True)
    max_sweeps = check_int("max_sweeps", max_sweeps, 1)
    for sweep in value_iteration_sweeps(world, gamma):
        if history is not None:
            history.append(sweep)
        if sweep.residual < theta:
            break
        if sweep.index >= max_sweeps:
            warnings.warn(f"value iteration stopped after {max_sweeps} sweeps without "
                          f"converging (last change {sweep.residual:.3g} > theta={theta:g})",
                          RuntimeWarning, stacklevel=2)
            break
    return sweep.V, sweep.Q


def _check_gamma(gamma: float, model: TabularModel) -> float:
    gamma = check_number("gamma", gamma, 0.0, 1.0)
    if gamma == 1.0 and not model.terminal.any():
        raise ValueError("gamma must be less than 1 for a world without terminal states "
                         "(like the crawler): with gamma = 1 the values grow for ever")
    return gamma
