"""Evaluation: which gait has the robot learned, and is it the best one? (lessons 02–06)

A *gait* is a cycle of cells the robot repeats for ever, e.g. the recorded
robot's A3 → B3 → B4 → A4. Its quality is the mean reward per action around
the cycle. :func:`greedy_cycle` follows the greedy policy of a Q-table until it
repeats itself; :func:`best_gait` finds the best cycle of a deterministic world
exactly (a maximum mean cycle, Karp's algorithm); :func:`steps_to_hold` says
after how many steps a learning curve reached a target and stayed there.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from crawlerlib.learning.helpers import q_values
from crawlerlib.learning.planning import model_of
from crawlerlib.worlds.gridworld import as_gridworld


class Gait(NamedTuple):
    """A cycle of cells and its mean reward per action."""

    cells: list[str]
    reward_per_step: float

    def __str__(self) -> str:
        loop = " → ".join(self.cells + self.cells[:1]) if self.cells else "(no cycle)"
        return f"{loop}: {self.reward_per_step:.2f} per step"


def _world_parts(world):
    """Deterministic successor table, expected rewards, possible actions and labels."""
    grid = as_gridworld(world)  # no copy of a GridWorld: only a CrawlerSim's table is made
    model = model_of(grid)
    labels = grid.labels if hasattr(grid, "labels") else [str(s) for s in range(model.n_states)]
    return model.successor(), model.rewards, model.valid, model.terminal, labels, grid


def _rotate(cycle: list[int], cols: int) -> list[int]:
    """Start a cycle at its leftmost, then topmost cell, so equal cycles print alike."""
    first = min(range(len(cycle)), key=lambda i: (cycle[i] % cols, cycle[i] // cols))
    return cycle[first:] + cycle[:first]


def _values_of(Q, n_states: int) -> np.ndarray:
    """The ``(S, 4)`` action values of a QTable or an array, checked against the world."""
    try:
        values = np.asarray(q_values(Q), dtype=float)
    except (TypeError, ValueError):
        values = None
    if values is None or values.shape != (n_states, 4) or np.isnan(values).any():
        shape = getattr(values, "shape", None)
        raise ValueError(f"Q must be a QTable or a ({n_states}, 4) array of action values for this "
                         f"world; got {type(Q).__name__} with shape {shape}")
    return values


def greedy_cycle(Q, world, start=None) -> Gait:
    """The gait the greedy policy of ``Q`` walks in ``world``, from ``start``.

    Args:
        Q: a QTable or an array ``(S, 4)``.
        world: a GridWorld or CrawlerSim (its expected reward table is used).
        start: the first cell (default: the cell the world or robot is in now,
            because that is where the greedy policy would walk from).

    Returns:
        A :class:`Gait`: the cells of the cycle the greedy walk ends in and the
        mean expected reward per action on it. If the walk ends in a terminal
        cell, the cells walked and their mean reward.
    """
    parts = _world_parts(world)
    if start is None:
        start = getattr(world, "state", parts[-1].start)
    return _greedy_walk(Q, parts, start)


def _greedy_walk(Q, parts, start) -> Gait:
    """:func:`greedy_cycle` on the world's parts (a GaitTracker computes them once)."""
    successor, rewards, valid, terminal, labels, grid = parts
    values = np.where(valid, _values_of(Q, len(valid)), -np.inf)
    greedy = values.argmax(axis=1)
    s = grid.state_index(start)
    seen: dict[int, int] = {}
    path: list[int] = []
    while s not in seen and not terminal[s] and valid[s].any():
        seen[s] = len(path)
        path.append(s)
        s = int(successor[s, greedy[s]])
    cycle = path[seen[s]:] if s in seen else path
    if s in seen:
        cycle = _rotate(cycle, grid.cols)
    mean = float(np.mean([rewards[c, greedy[c]] for c in cycle])) if cycle else 0.0
    return Gait([labels[c] for c in cycle], mean)


def best_gait(world) -> Gait:
    """The exact best gait of a deterministic world: its maximum mean cycle.

    Uses Karp's algorithm over the possible moves (edges weighted by their
    expected reward), then reads the cycle off the best walk. Terminal cells
    have no outgoing moves.
    """
    successor, rewards, valid, terminal, labels, grid = _world_parts(world)
    moves = valid & ~terminal[:, None]
    src, act = np.nonzero(moves)
    dst, weight = successor[src, act], rewards[src, act]
    n = len(rewards)
    if len(src) == 0:
        return Gait([], 0.0)
    # best[k, v]: the highest total reward of a walk of exactly k moves ending in v.
    best = np.full((n + 1, n), -np.inf)
    best[0] = 0.0
    came_from = np.zeros((n + 1, n), dtype=np.int64)
    for k in range(1, n + 1):
        totals = best[k - 1, src] + weight
        order = np.argsort(totals, kind="stable")  # later (larger) totals overwrite earlier
        best[k, dst[order]] = totals[order]
        came_from[k, dst[order]] = src[order]
    with np.errstate(invalid="ignore"):
        ks = np.arange(n)[:, None]
        ratios = (best[n][None, :] - best[:n]) / (n - ks)
        ratios[np.isnan(ratios)] = -np.inf
    worst = ratios.min(axis=0)
    worst[~np.isfinite(best[n])] = -np.inf
    if not np.isfinite(worst).any():  # no walk of n moves: the moves form no cycle at all
        return Gait([], 0.0)
    end = int(np.argmax(worst))
    walk = [end]
    for k in range(n, 0, -1):
        walk.append(int(came_from[k, walk[-1]]))
    walk.reverse()
    cycle = _best_cycle_on_walk(walk, successor, rewards, valid)
    mean = float(np.mean(_cycle_rewards(cycle, successor, rewards, valid)))
    return Gait([labels[c] for c in _rotate(cycle, grid.cols)], mean)


def _cycle_rewards(cycle, successor, rewards, valid) -> list[float]:
    """Reward of each move around a cycle (the best move when two cells share several)."""
    out = []
    for i, s in enumerate(cycle):
        nxt = cycle[(i + 1) % len(cycle)]
        out.append(max(rewards[s, a] for a in range(4) if valid[s, a] and successor[s, a] == nxt))
    return out


def _best_cycle_on_walk(walk, successor, rewards, valid) -> list[int]:
    """Among the simple cycles in a walk, the one with the highest mean reward."""
    best, best_mean = [], -np.inf
    last_seen: dict[int, int] = {}
    for i, s in enumerate(walk):
        if s in last_seen:
            cycle = walk[last_seen[s]:i]
            if len(set(cycle)) == len(cycle):
                mean = np.mean(_cycle_rewards(cycle, successor, rewards, valid))
                if mean > best_mean + 1e-12 or (np.isclose(mean, best_mean) and len(cycle) < len(best)):
                    best, best_mean = cycle, mean
        last_seen[s] = i
    return best


def steps_to_hold(series, target: float, tol: float = 1e-9) -> int | None:
    """Steps until ``series`` reached ``target`` and never fell below it again.

    ``series[t]`` is a measurement after step ``t + 1`` (e.g. the greedy gait's
    reward per step). Returns that number of steps, or ``None`` if the series
    does not end at the target.
    """
    values = np.asarray(series, dtype=float)
    below = np.flatnonzero(values < target - tol)
    if len(values) == 0 or (len(below) and below[-1] == len(values) - 1):
        return None
    return int(below[-1] + 2) if len(below) else 1


class GaitTracker:
    """A step observer for an :class:`~crawlerlib.learning.experiment.Experiment` that
    records the greedy gait's reward per step after every step.

    Example::

        tracker = cl.GaitTracker(Q, env)
        experiment.add_step_observer(tracker)
        experiment.run()
        tracker.steps_to_best()   # steps until the learned gait is and stays the best
    """

    def __init__(self, Q, world) -> None:
        self.Q = Q
        self.world = as_gridworld(world)
        self.best = best_gait(self.world)
        self.series: list[float] = []
        self._parts = _world_parts(self.world)  # the world is fixed: compute its model once

    def __call__(self, experiment, record) -> None:
        gait = _greedy_walk(self.Q, self._parts, record.transition.next_state)
        self.series.append(gait.reward_per_step)

    def steps_to_best(self, tol: float = 1e-9) -> int | None:
        return steps_to_hold(self.series, self.best.reward_per_step, tol)
