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
    if model.next_states.shape[-1] == 1:
        Q = model.rewards + gamma * (model.probs * V[model.next_states]).sum(axis=-1)
    else:  # Σ_k probs · V in one pass: quicker than product-then-sum for K > 1
        Q = model.rewards + gamma * np.einsum("sak,sak->sa", model.probs, V[model.next_states])
    return np.where(model.valid, Q, -np.inf)


def state_values(model: TabularModel, Q: np.ndarray) -> np.ndarray:
    """``V(s) = max_a Q(s, a)``; 0 for terminal states and states without a possible action."""
    stuck = model.terminal | ~_by_action(np.logical_or, model.valid)
    best = _by_action(np.maximum, np.where(model.valid, Q, -np.inf))
    return np.where(stuck, 0.0, best)


def _by_action(ufunc, values: np.ndarray) -> np.ndarray:
    """``ufunc`` over the 4 action columns, e.g. the row-wise maximum of an (S, 4) array.

    Same result as ``values.max(axis=1)``, but numpy reduces the four columns
    element-wise faster than it reduces each short row (benchmarks/bench_core.py).
    """
    return ufunc.reduce([values[:, a] for a in range(values.shape[1])])


def value_iteration_sweeps(world, gamma: float, V0: np.ndarray | None = None) -> Iterator[Sweep]:
    """Yield one :class:`Sweep` after another, for ever (the caller decides when to stop)."""
    model = model_of(world)
    gamma = _check_gamma(gamma, model)
    V = np.zeros(model.n_states) if V0 is None else np.array(V0, dtype=float)
    index = 0
    while True:
        Q = bellman_backup(model, V, gamma)
        new_V = state_values(model, Q)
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
