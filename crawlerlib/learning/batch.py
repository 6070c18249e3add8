"""Many independent learners at once, vectorised with numpy (the lessons' sweeps).

A lesson that asks "does γ = 0.5 find the best gait?" needs dozens of runs per
setting. :func:`batch_run` runs them side by side: every run has its own
Q-table, state and hyper-parameters, and one numpy expression advances all of
them by one step. It does what ``cl.Agent`` + ``cl.EpsilonGreedy`` + a TD learner
+ ``cl.Experiment`` do for one run, with the same update rules, so the learning
curves are statistically the same (the tests check this), only much faster::

    result = cl.batch_run(cl.recorded_robot(), "q_learning", seeds=50, steps=300,
                          gamma=[0.5, 0.9], alpha=0.5, epsilon=0.1)
    result.select(gamma=0.9).holds_best().mean()   # fraction of runs with the best gait

Parameters given as lists make a grid: every combination of the listed values
is run once per seed. All runs share one random generator seeded from the
seeds, so a batch is exactly reproducible, but one run's numbers depend on the
other runs in its batch.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.learning.evaluation import Gait, best_gait, greedy_cycle, steps_to_hold
from crawlerlib.learning.helpers import by_action, first_best, greedy_mask, q_values, running_mean
from crawlerlib.learning.learners import LEARNERS, TRACES
from crawlerlib.learning.learners import RANGES as LEARNER_RANGES
from crawlerlib.learning.planning import model_of
from crawlerlib.learning.policies import DECAYS
from crawlerlib.learning.policies import RANGES as POLICY_RANGES
from crawlerlib.worlds.actions import N_ACTIONS

#: The registry's learners whose update :class:`_BatchLearner` vectorises (its ``next_value``).
_VECTORISED = ("q_learning", "sarsa", "expected_sarsa", "q_lambda", "sarsa_lambda")
#: The learners ``batch_run`` knows, by name, and the single-agent classes they match.
ALGORITHMS = {name: LEARNERS[name].kind.__name__ for name in _VECTORISED}
#: Those that need the next action before updating, and those with eligibility traces.
ON_POLICY = tuple(name for name in ALGORITHMS if LEARNERS[name].needs_next_action)
WITH_TRACES = tuple(name for name in ALGORITHMS if LEARNERS[name].needs_lambda)
#: At most this many runs per call (all seeds × all parameter combinations): memory stays bounded.
MAX_RUNS = 100_000

#: Allowed range of each parameter that may be given as a list: (low, high, low_open),
#: the learners' and the policy's (learners.RANGES, policies.RANGES).
RANGES = {name: (r.low, r.high, r.low_open) for name, r in
          {**LEARNER_RANGES, "epsilon": POLICY_RANGES["epsilon"]}.items()}
RANGES["initial"] = (None, None, False)


@dataclass
class BatchResult:
    """What :func:`batch_run` returns: one row per run.

    Attributes:
        rewards: ``(runs, steps)`` the reward of every step of every run.
        Q: ``(runs, S, 4)`` each run's final Q-table.
        states: ``(runs,)`` the cell each run is in at the end.
        params: one dict per run: ``seed``, ``alpha``, ``gamma``, ``epsilon``,
            ``initial`` (unused when ``Q0`` was given) and ``lam`` for the λ learners.
        algorithm: the learner's name, e.g. ``"q_learning"``.
        world: the environment's model as a GridWorld (for gaits).
        gait_rewards: ``(runs, steps)`` the greedy gait's reward per step after
            every step (what :class:`~crawlerlib.learning.evaluation.GaitTracker`
            records), or ``None`` unless ``batch_run(..., track_gait=True)``.
    """

    rewards: np.ndarray
    Q: np.ndarray
    states: np.ndarray
    params: list[dict]
    algorithm: str
    world: object = field(repr=False)
    gait_rewards: np.ndarray | None = None

    @property
    def runs(self) -> int:
        return len(self.params)

    def param(self, name: str) -> np.ndarray:
        """One parameter of every run as an array, e.g. ``result.param("gamma")``."""
        if name not in self.params[0]:
            raise ValueError(f"name must be one of {', '.join(self.params[0])}, got {name!r}")
        return np.array([p[name] for p in self.params])

    def select(self, **criteria) -> BatchResult:
        """The runs whose parameters equal the given values, e.g. ``select(gamma=0.9)``."""
        keep = np.ones(self.runs, dtype=bool)
        for name, value in criteria.items():
            keep &= np.isclose(self.param(name), value)
        if not keep.any():
            raise ValueError(f"no run has {criteria}")
        params = [self.params[i] for i in np.flatnonzero(keep)]
        gaits = None if self.gait_rewards is None else self.gait_rewards[keep]
        return BatchResult(self.rewards[keep], self.Q[keep], self.states[keep], params,
                           self.algorithm, self.world, gaits)

    def mean_curve(self, window: int = 1) -> np.ndarray:
        """Mean reward per step over the runs; ``window > 1`` also averages over that many steps."""
        window = check_int("window", window, 1, self.rewards.shape[1])
        return running_mean(self.rewards.mean(axis=0), window, partial=False)

    def greedy_gaits(self, world=None) -> list[Gait]:
        """The gait each run's final greedy policy walks from the run's last cell
        (see ``cl.greedy_cycle``)."""
        world = self.world if world is None else world
        return [greedy_cycle(q, world, start=int(s)) for q, s in zip(self.Q, self.states)]

    def holds_best(self, world=None, tol: float = 1e-9) -> np.ndarray:
        """Per run: does the final greedy policy walk a gait as good as the best one?"""
        world = self.world if world is None else world
        best = best_gait(world).reward_per_step
        return np.array([g.reward_per_step >= best - tol for g in self.greedy_gaits(world)])

    def steps_to_best(self, tol: float = 1e-9) -> np.ndarray:
        """Per run: steps until the greedy gait was the best one and stayed so; ``inf`` if not.

        Needs ``batch_run(..., track_gait=True)``.
        """
        if self.gait_rewards is None:
            raise ValueError("steps_to_best needs the gait after every step: "
                             "run batch_run(..., track_gait=True)")
        best = best_gait(self.world).reward_per_step
        held = [steps_to_hold(row, best, tol) for row in self.gait_rewards]
        return np.array([np.inf if h is None else h for h in held], dtype=float)


def batch_run(env, algorithm: str = "q_learning", *, seeds: int | Sequence[int] = 20,
              steps: int = 300, alpha=0.1, gamma=0.9, epsilon=0.1, initial=0.0, lam=0.8,
              traces: str = "replacing", decay: str = "constant", decay_rate: float = 0.01,
              decay_steps: int = 1000, min_epsilon: float = 0.0,
              episode_steps: int | None = None, track_gait: bool = False,
              Q0: np.ndarray | None = None) -> BatchResult:
    """Run many independent ε-greedy learners in ``env`` at once.

    Args:
        env: a GridWorld or CrawlerSim: anything with ``valid``, ``start`` and
            ``sample_batch(states, actions, rng)``.
        algorithm: ``"q_learning"``, ``"sarsa"``, ``"expected_sarsa"``,
            ``"q_lambda"`` or ``"sarsa_lambda"``.
        seeds: how many runs per setting (``20`` means seeds 0–19), or the seeds.
        steps: steps per run.
        alpha, gamma, epsilon, initial, lam: a number, or a list of numbers to
            try every combination (``initial`` is the Q-table's starting value,
            ``lam`` is used by the λ learners only).
        traces: ``"replacing"`` or ``"accumulating"`` eligibility traces.
        decay, decay_rate, decay_steps, min_epsilon: ε's schedule, as in
            :class:`~crawlerlib.learning.policies.EpsilonGreedy`.
        episode_steps: restart from the start cell after this many steps
            (default: the environment's ``max_steps``; ``None`` = never). Entering
            a terminal cell also restarts.
        track_gait: record the greedy gait after every step (for ``steps_to_best``).
        Q0: start every run from this table ``(S, 4)`` (a QTable or an array,
            e.g. one learned before) instead of ``initial`` everywhere.

    Returns:
        A :class:`BatchResult`.

    Raises:
        ValueError: a parameter outside its range, or an environment without ``sample_batch``.
    """
    algorithm = check_choice("algorithm", algorithm, tuple(ALGORITHMS))
    if not callable(getattr(env, "sample_batch", None)):
        raise ValueError(f"env must have sample_batch(states, actions, rng), like GridWorld or "
                         f"CrawlerSim; got {env!r}")
    steps = check_int("steps", steps, 1)
    if getattr(env, "surface_change_at", None) is not None:
        raise ValueError("batch_run samples one fixed reward table, so it cannot follow "
                         "surface_change_at; run a cl.Experiment for a surface change, or "
                         "batch_run on CrawlerSim(surface='grass') for the new ground")
    if episode_steps is None:
        episode_steps = getattr(env, "max_steps", None)
    if episode_steps is not None:
        episode_steps = check_int("episode_steps", episode_steps, 1)
    schedule = _EpsilonSchedule(check_choice("decay", decay, DECAYS),
                                check_number("decay_rate", decay_rate, 0, 1, high_open=True),
                                check_int("decay_steps", decay_steps, 1),
                                check_number("min_epsilon", min_epsilon, 0, 1))
    names = ["alpha", "gamma", "epsilon", "initial"] + (["lam"] if algorithm in WITH_TRACES else [])
    given = {"alpha": alpha, "gamma": gamma, "epsilon": epsilon, "initial": initial, "lam": lam}
    lists = {name: _check_list(name, given[name]) for name in names}
    if schedule.minimum > min(lists["epsilon"]):
        raise ValueError(f"min_epsilon ({schedule.minimum:g}) must not be above epsilon "
                         f"({min(lists['epsilon']):g}): ε decays down to min_epsilon, so start "
                         "with a higher epsilon or lower the minimum (as cl.EpsilonGreedy)")
    params = _grid(_check_seeds(seeds), lists)
    valid = np.asarray(env.valid, dtype=bool).reshape(-1, N_ACTIONS)
    start = int(env.state_index(env.start))
    if not valid[start].any():
        raise ValueError(f"the start cell {env.label(start)} has every move walled off: no run "
                         "could take a step; choose another start (set_start) or open a side")
    table = None if Q0 is None else _check_table(Q0, valid)
    runner = _BatchLearner(env, algorithm, params, schedule, check_choice("traces", traces, TRACES),
                           episode_steps, bool(track_gait), table)
    return runner.run(steps)


# --- parameters ---------------------------------------------------------------------------


def _check_seeds(seeds) -> list[int]:
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        return list(range(check_int("seeds", seeds, 1, MAX_RUNS)))
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, (Sequence, np.ndarray)) or len(seeds) == 0:
        raise ValueError(f"seeds must be a number of runs (at least 1) or a list of seeds, got {seeds!r}")
    if len(seeds) > MAX_RUNS:
        raise ValueError(f"seeds may list at most {MAX_RUNS} seeds, got {len(seeds)}")
    return [check_int("seed", s, 0) for s in seeds]


def _check_list(name: str, value) -> list[float]:
    """A number or a non-empty list of numbers, each within the parameter's range."""
    low, high, low_open = RANGES[name]
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
    if not values:
        raise ValueError(f"{name} must be a number or a non-empty list of numbers, got {value!r}")
    return [check_number(name, v, low, high, low_open=low_open) for v in values]


def _check_table(Q0, valid: np.ndarray) -> np.ndarray:
    """A starting Q-table of the environment's shape, with finite values."""
    table = np.asarray(q_values(Q0), dtype=float)
    if table.shape != valid.shape:
        raise ValueError(f"Q0 must have shape {valid.shape} (states × actions), got {table.shape}")
    table = np.where(valid, table, 0.0)  # value iteration marks impossible moves -inf
    if not np.all(np.isfinite(table)):
        raise ValueError("Q0 must hold finite numbers (no NaN or infinity)")
    return table


def _grid(seeds: list[int], lists: dict[str, list[float]]) -> list[dict]:
    """One dict per run: every combination of the listed values, once per seed."""
    names = list(lists)
    return [{"seed": seed, **dict(zip(names, combo, strict=True))}
            for combo in itertools.product(*lists.values()) for seed in seeds]


@dataclass(frozen=True)
class _EpsilonSchedule:
    """ε after ``t`` steps, exactly as ``EpsilonGreedy.after_step`` changes it."""

    decay: str
    rate: float
    steps: int
    minimum: float

    def at(self, epsilon: np.ndarray, t: int) -> np.ndarray:
        if self.decay == "exponential":
            decayed = epsilon * (1.0 - self.rate) ** t
        elif self.decay == "linear":
            decayed = epsilon - t * (epsilon - self.minimum) / self.steps
        else:
            return epsilon
        # EpsilonGreedy never decays below min_epsilon (batch_run refuses a minimum above ε).
        return np.maximum(self.minimum, decayed)


# --- the vectorised learner ---------------------------------------------------------------


class _BatchLearner:
    """The state of all runs (Q-tables, states, traces) and one vectorised step.

    Every run's table is a block of rows in one flat view of ``Q`` (run ``i``'s state
    ``s`` is row ``i·S + s``), so reading the rows of all runs is one ``take``: numpy's
    ``take`` gathers rows many times quicker than fancy indexing ``Q[runs, states]``.
    """

    def __init__(self, env, algorithm: str, params: list[dict], schedule: _EpsilonSchedule,
                 traces: str, episode_steps: int | None, track_gait: bool,
                 Q0: np.ndarray | None) -> None:
        self.env, self.algorithm, self.params = env, algorithm, params
        self.schedule, self.traces, self.episode_steps = schedule, traces, episode_steps
        self.valid = np.asarray(env.valid, dtype=bool).reshape(-1, N_ACTIONS)
        self.start = int(env.state_index(env.start))
        self.world = env.to_gridworld() if hasattr(env, "to_gridworld") else env
        n = len(params)
        column = {name: np.array([p[name] for p in params], dtype=float) for name in params[0]}
        self.alpha, self.gamma, self.epsilon0 = column["alpha"], column["gamma"], column["epsilon"]
        self.lam = column.get("lam")
        self.rng = np.random.default_rng(np.random.SeedSequence([p["seed"] for p in params]))
        self.runs = np.arange(n)
        if Q0 is None:
            self.Q = column["initial"][:, None, None] * np.ones(self.valid.shape)
        else:
            self.Q = np.repeat(Q0[None], n, axis=0)
        self.E = np.zeros_like(self.Q) if algorithm in WITH_TRACES else None
        self._rows = self.Q.reshape(-1, N_ACTIONS)  # views of Q: updates land in Q itself
        self._entries = self.Q.reshape(-1)
        self._first_row = self.runs * self.valid.shape[0]
        self.tracker = _GaitTracker(self.world, self.Q) if track_gait else None

    def run(self, steps: int) -> BatchResult:
        n = len(self.runs)
        rewards = np.empty((n, steps))
        gaits = np.empty((n, steps)) if self.tracker else None
        state = np.full(n, self.start)
        action = np.zeros(n, dtype=np.int64)
        fresh = np.ones(n, dtype=bool)  # runs that need an action chosen in their state
        in_episode = np.zeros(n, dtype=np.int64)
        for t in range(steps):
            epsilon = self.schedule.at(self.epsilon0, t)
            if fresh.any():
                action = np.where(fresh, self.select(state, epsilon), action)
            next_state, reward, terminated = self.env.sample_batch(state, action, self.rng)
            terminated = np.asarray(terminated, dtype=bool)
            rewards[:, t] = reward
            if self.algorithm in ON_POLICY:  # SARSA-like learners choose the next action first
                next_action, fresh = self.select(next_state, epsilon), terminated
            else:
                next_action, fresh = action, np.ones(n, dtype=bool)
            self.update(state, action, reward, next_state, terminated, next_action, epsilon)
            state, action = next_state, next_action
            if gaits is not None:
                gaits[:, t] = self.tracker.update(self.Q, state)
            in_episode += 1
            ended = terminated | (in_episode >= (self.episode_steps or steps + 1))
            if ended.any():
                state, in_episode, fresh = self.restart(ended, state, in_episode, fresh)
        return BatchResult(rewards, self.Q, state, self.params, self.algorithm, self.world, gaits)

    def q_rows(self, state: np.ndarray) -> np.ndarray:
        """``(runs, 4)``: each run's action values in its ``state`` (a copy)."""
        return self._rows.take(self._first_row + state, axis=0)

    def entries(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The flat positions in ``Q`` of each run's ``(state, action)``."""
        return (self._first_row + state) * N_ACTIONS + action

    def restart(self, ended, state, in_episode, fresh):
        """Send the runs whose episode ended back to the start cell: a new episode
        (traces cleared, and a new first action chosen there)."""
        if self.E is not None:
            self.E[ended] = 0.0
        return (np.where(ended, self.start, state), np.where(ended, 0, in_episode),
                fresh | ended)

    # --- the policy -----------------------------------------------------------------------

    def select(self, state: np.ndarray, epsilon: np.ndarray) -> np.ndarray:
        """ε-greedy for every run: random among the possible actions with probability ε,
        else random among the best ones (ties broken at random, as ``cl.EpsilonGreedy``)."""
        valid = self.valid.take(state, axis=0)
        best = greedy_mask(self.q_rows(state), valid)
        explore = self.rng.random(len(state)) < epsilon
        allowed = np.where(explore[:, None], valid, best)
        keys = np.where(allowed, self.rng.random(valid.shape), -1.0)
        return first_best(keys)

    def probabilities(self, state: np.ndarray, epsilon: np.ndarray) -> np.ndarray:
        """ε-greedy action probabilities ``(runs, 4)`` (for Expected SARSA)."""
        valid = self.valid.take(state, axis=0)
        best = greedy_mask(self.q_rows(state), valid)
        explore = epsilon[:, None] * valid / valid.sum(axis=1, keepdims=True)
        return explore + (1.0 - epsilon[:, None]) * best / best.sum(axis=1, keepdims=True)

    # --- the learners ---------------------------------------------------------------------

    def next_value(self, next_state, next_action, epsilon) -> np.ndarray:
        """The bootstrapped value of the next state each learner uses in its target."""
        if self.algorithm in ("q_learning", "q_lambda"):
            possible = self.valid.take(next_state, axis=0)
            return by_action(np.maximum, np.where(possible, self.q_rows(next_state), -np.inf))
        if self.algorithm == "expected_sarsa":
            p = self.probabilities(next_state, epsilon)
            return by_action(np.add, p * np.where(p > 0, self.q_rows(next_state), 0.0))
        return self._entries.take(self.entries(next_state, next_action))  # SARSA, SARSA(λ)

    def update(self, state, action, reward, next_state, terminated, next_action, epsilon) -> None:
        """One TD update of every run's Q-table (with traces for the λ learners)."""
        bootstrap = np.where(terminated, 0.0, self.next_value(next_state, next_action, epsilon))
        at = self.entries(state, action)
        delta = reward + self.gamma * bootstrap - self._entries.take(at)
        if self.E is None:
            self._entries[at] += self.alpha * delta  # one entry per run: no index repeats
            return
        if self.traces == "replacing":
            self.E[self.runs, state, action] = 1.0
        else:
            self.E[self.runs, state, action] += 1.0
        self.Q += (self.alpha * delta)[:, None, None] * self.E
        keep = self.gamma * self.lam
        if self.algorithm == "q_lambda":  # Watkins: cut the traces after an exploratory action
            keep = keep * (~terminated & self.is_greedy(next_state, next_action))
        self.E *= keep[:, None, None]

    def is_greedy(self, state, action) -> np.ndarray:
        greedy = greedy_mask(self.q_rows(state), self.valid.take(state, axis=0))
        return greedy[self.runs, action]


class _GaitTracker:
    """The greedy gait's reward per step of every run, updated after every step.

    As ``cl.GaitTracker`` does, the gait is the cycle the greedy policy walks
    from the run's current cell. We keep, per run, that gait's reward from
    *every* cell, and recompute it only for runs whose greedy policy changed
    (rare after the first steps), walking all of their cells at once.
    """

    def __init__(self, world, Q: np.ndarray) -> None:
        model = model_of(world)
        self.world = world
        self.successor, self.rewards = model.successor(), model.rewards
        self.valid = model.valid
        # The vectorised walk needs every state to have a move and no terminal cells.
        self.simple = bool(self.valid.any(axis=1).all() and not model.terminal.any())
        self.greedy = self.greedy_actions(Q)
        self.from_cell = self.gait_rewards(Q, self.greedy) if self.simple else None

    def greedy_actions(self, Q: np.ndarray) -> np.ndarray:
        """Greedy action per state, lowest index on ties (as ``cl.greedy_cycle``)."""
        return np.where(self.valid, Q, -np.inf).argmax(axis=-1)

    def update(self, Q: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The gait reward per step of every run, walking from ``state``."""
        if not self.simple:
            return np.array([greedy_cycle(q, self.world, start=s).reward_per_step
                             for q, s in zip(Q, state)])
        greedy = self.greedy_actions(Q)
        changed = np.flatnonzero((greedy != self.greedy).any(axis=1))
        self.greedy = greedy
        if changed.size:
            self.from_cell[changed] = self.gait_rewards(Q[changed], greedy[changed])
        return self.from_cell[np.arange(len(Q)), state]

    def gait_rewards(self, Q: np.ndarray, greedy: np.ndarray) -> np.ndarray:
        """``(runs, S)``: the reward per step of the cycle the greedy walk from each cell ends in."""
        n, n_states = greedy.shape
        cells = np.arange(n_states)
        step_to = self.successor[cells, greedy]  # (n, S): where each greedy move leads
        gain = self.rewards[cells, greedy]
        state = np.broadcast_to(cells, (n, n_states))
        for _ in range(n_states):  # after S moves every walk is on its cycle
            state = np.take_along_axis(step_to, state, axis=1)
        entry, total, length = state, np.zeros((n, n_states)), np.zeros((n, n_states))
        going = np.ones((n, n_states), dtype=bool)
        for _ in range(n_states):  # once around the cycle
            total += np.where(going, np.take_along_axis(gain, state, axis=1), 0.0)
            length += going
            state = np.take_along_axis(step_to, state, axis=1)
            going &= state != entry
            if not going.any():
                break
        return total / length
