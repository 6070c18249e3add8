"""Policies: how the agent picks its next action from the action values.

Introduced in lessons 00 (human trainer), 03 (ε-greedy) and 04 (decay, Softmax).
Every policy offers only possible actions (the environment's action mask) and
has two methods: ``select(state, mask)`` draws an action, and
``probabilities(state, mask)`` says how likely each action is (Expected SARSA
and the plots need this). Parameters are plain attributes checked on every
assignment, so a slider may change them between two steps.

A policy reads values through ``values.action_values(state)``, so the same
policies work for a :class:`~crawlerlib.learning.qtable.QTable` and for the
linear function approximators of lesson 07.
"""

from __future__ import annotations

from collections import deque
from itertools import compress
from numbers import Real

import numpy as np

from crawlerlib._validate import check_choice, check_int
from crawlerlib.learning.helpers import Range
from crawlerlib.worlds.actions import N_ACTIONS, Action, check_action

#: The temperatures Softmax accepts: below, it is Greedy; above, RandomPolicy.
MIN_TEMPERATURE, MAX_TEMPERATURE = 1e-6, 1e9
#: The policies' parameters and their allowed ranges (``batch_run`` and the dashboard read them).
RANGES = {
    "epsilon": Range(0.0, 1.0, shown=(0.0, 1.0)),
    "decay_rate": Range(0.0, 1.0, high_open=True, shown=(0.0, 0.999)),
    "temperature": Range(MIN_TEMPERATURE, MAX_TEMPERATURE, shown=(0.01, 100.0)),
}

_ALL_POSSIBLE: dict[int, np.ndarray] = {}


def _possible(mask, n: int) -> np.ndarray:
    """The mask as bools; every action is possible when there is no mask."""
    if mask is None:
        if n not in _ALL_POSSIBLE:
            _ALL_POSSIBLE[n] = np.ones(n, dtype=bool)
            _ALL_POSSIBLE[n].flags.writeable = False
        return _ALL_POSSIBLE[n]
    possible = np.asarray(mask, dtype=bool)
    if possible.shape != (n,):
        raise ValueError(_wrong_mask(mask, n))
    if not possible.any():
        raise ValueError("no action is possible in this state (the action mask is all zero)")
    return possible


def _wrong_mask(mask, n: int) -> str:
    return (f"mask must have one flag per action ({n}), true where the action is possible "
            f"(info['action_mask'] of the environment); got {mask!r}")


def best_indices(values: np.ndarray, mask=None) -> np.ndarray:
    """Indices of the possible actions of one state whose value is the highest (all of
    them on ties). For a bool mask over a whole table use
    :func:`crawlerlib.learning.helpers.greedy_mask`."""
    row = _as_list(values)
    return np.array(_best(row, _mask_list(mask, len(row))))


#: The older name of :func:`best_indices` (kept working; the drawings' ``best_actions``
#: is a bool mask, so the new name says which one this is).
best_actions = best_indices


# The helpers below work on plain Python lists: for four numbers that beats numpy's per-call
# overhead, and a policy runs them at every step (benchmarks/bench_core.py times the loop).


def _as_list(values) -> list:
    """Action values as a list of Python numbers."""
    if type(values) is np.ndarray:
        return values.tolist()
    return np.asarray(values, dtype=float).tolist()


def _mask_list(mask, n: int) -> list:
    """The mask as a list of flags (true: possible); all ``n`` possible when there is no mask."""
    if mask is None:
        return [True] * n
    ok = mask.tolist() if type(mask) is np.ndarray else np.asarray(mask).tolist()
    if len(ok) != n or type(ok[0]) is list:  # quicker than comparing shapes
        raise ValueError(_wrong_mask(mask, n))
    if not any(ok):
        raise ValueError("no action is possible in this state (the action mask is all zero)")
    return ok


def _possible_list(mask, n: int) -> list[int]:
    """The possible actions' indices."""
    return list(compress(range(n), _mask_list(mask, n)))


def _best(row: list, ok: list) -> list[int]:
    """The possible actions (``ok``: a flag for each, see :func:`_mask_list`) with the
    highest value in ``row``."""
    top = max(compress(row, ok))
    if row.count(top) == 1:  # the usual case: a single best value, so no tie to look for
        return [row.index(top)]
    return [a for a, v in enumerate(row) if v == top and ok[a]]


class Policy:
    """Base class. Subclasses implement :meth:`probabilities` (and may override :meth:`select`)."""

    #: Whether the policy reads action values (a random policy does not).
    needs_values = True

    def __init__(self, values=None, seed: int | None = None) -> None:
        if values is None and self.needs_values or (
                values is not None and not callable(getattr(values, "action_values", None))):
            raise ValueError(f"{type(self).__name__} needs the action values to choose from: "
                             f"a cl.QTable(env) (or a cl.LinearQ); got {values!r}")
        self.values = values
        self.seed(seed)

    def select(self, state, mask=None) -> int:
        """Draw an action for ``state`` among the possible ones."""
        p = self.probabilities(state, mask)
        return int(self.rng.choice(len(p), p=p))

    def probabilities(self, state, mask=None) -> np.ndarray:
        """Probability of each action in ``state``."""
        raise NotImplementedError

    def after_step(self) -> None:
        """Called once after every step (decaying policies use it)."""

    def parameters(self) -> dict[str, float]:
        """The parameters worth logging at each step (the experiment's history keeps ε)."""
        return {}

    def plan_next(self, state, mask=None) -> tuple[int, bool]:
        """The next action, chosen early for an on-policy learner such as SARSA.

        Returns ``(action, committed)``: ``committed`` is False when the action is
        only a stand-in for the learner and the agent should choose again when
        the step comes (a human trainer whose person has not decided yet).
        """
        return self.select(state, mask), True

    def seed(self, seed: int | None) -> None:
        """Restart the random generator (``None``: a fresh, unpredictable one)."""
        if seed is not None:
            seed = check_int("seed", seed, 0)
        self.rng = np.random.default_rng(seed)

    def _action_values(self, state) -> np.ndarray:
        return np.asarray(self.values.action_values(state), dtype=float)

    def _pick(self, actions) -> int:
        """One of ``actions`` (a list or array) uniformly at random (no draw when there is only one)."""
        if len(actions) == 1:
            return int(actions[0])
        return int(actions[self.rng.integers(len(actions))])


class Greedy(Policy):
    """Always a best action; ties are broken at random."""

    def probabilities(self, state, mask=None) -> np.ndarray:
        values = self._action_values(state)
        p = np.zeros(len(values))
        p[best_indices(values, mask)] = 1.0
        return p / p.sum()

    def select(self, state, mask=None) -> int:
        row = _as_list(self.values.action_values(state))
        return self._pick(_best(row, _mask_list(mask, len(row))))


class RandomPolicy(Policy):
    """A uniformly random possible action (needs no values)."""

    needs_values = False

    def __init__(self, seed: int | None = None, n_actions: int = N_ACTIONS) -> None:
        super().__init__(None, seed)
        self.n_actions = check_int("n_actions", n_actions, 1)

    def probabilities(self, state, mask=None) -> np.ndarray:
        possible = _possible(mask, self.n_actions)
        return possible / possible.sum()


DECAYS = ("constant", "exponential", "linear")


class EpsilonGreedy(Policy):
    """With probability ε a random possible action, otherwise a best one.

    Args:
        values: the Q-table (anything with ``action_values(state)``).
        epsilon: the exploration rate in [0, 1].
        decay: ``"constant"``; ``"exponential"`` (ε shrinks by the fraction
            ``decay_rate`` every step: ε ← ε · (1 − decay_rate)); or ``"linear"``
            (ε falls by ``(epsilon − min_epsilon) / decay_steps`` each step).
        decay_rate: the fraction lost per step for exponential decay, in [0, 1).
        decay_steps: steps to reach ``min_epsilon`` for linear decay.
        min_epsilon: ε never decays below this; at most ``epsilon``.
        seed: seed of the policy's random generator.

    A slider may set ``epsilon`` at any time, even below ``min_epsilon`` (then it
    stays there: a decay never raises ε); :meth:`restart_decay` starts a linear
    decay again from the present ε.
    """

    def __init__(self, values, epsilon: float = 0.1, *, decay: str = "constant",
                 decay_rate: float = 0.01, decay_steps: int = 1000,
                 min_epsilon: float = 0.0, seed: int | None = None) -> None:
        super().__init__(values, seed)
        self.epsilon = epsilon
        self.decay = decay
        self.decay_rate = decay_rate
        self.decay_steps = decay_steps
        self.min_epsilon = min_epsilon
        self._linear_from = self.epsilon

    epsilon = RANGES["epsilon"].attribute("epsilon")
    decay_rate = RANGES["decay_rate"].attribute("decay_rate")
    decay_steps = property(
        lambda self: self._decay_steps,
        lambda self, v: setattr(self, "_decay_steps", check_int("decay_steps", v, 1)))

    @property
    def min_epsilon(self) -> float:
        return self._min_epsilon

    @min_epsilon.setter
    def min_epsilon(self, value: float) -> None:
        checked = RANGES["epsilon"].check("min_epsilon", value)
        if checked > self.epsilon:
            raise ValueError(f"min_epsilon ({checked:g}) must not be above epsilon "
                             f"({self.epsilon:g}): ε decays down to min_epsilon, so start with "
                             f"a higher epsilon or lower the minimum")
        self._min_epsilon = checked

    def restart_decay(self, epsilon: float | None = None) -> None:
        """Start the decay again from the present ε (or from ``epsilon``, if given).

        A linear decay then takes ``decay_steps`` steps again to reach ``min_epsilon``;
        an exponential decay has no memory, so only a new ``epsilon`` changes it.
        """
        if epsilon is not None:
            self.epsilon = epsilon
        self._linear_from = self.epsilon

    @property
    def decay(self) -> str:
        return self._decay

    @decay.setter
    def decay(self, value: str) -> None:
        self._decay = check_choice("decay", value, DECAYS)
        self._linear_from = getattr(self, "_epsilon", 0.0)

    def probabilities(self, state, mask=None) -> np.ndarray:
        values = self._action_values(state)
        possible = _possible(mask, len(values))
        p = self.epsilon * possible / possible.sum()
        best = best_indices(values, mask)
        p[best] += (1.0 - self.epsilon) / len(best)
        return p

    def select(self, state, mask=None) -> int:
        row = _as_list(self.values.action_values(state))
        ok = _mask_list(mask, len(row))
        if self.rng.random() < self.epsilon:
            return self._pick(list(compress(range(len(row)), ok)))
        return self._pick(_best(row, ok))

    def after_step(self) -> None:
        if self._decay == "constant":  # the checked value, read without the property every step
            return
        if self.epsilon <= self.min_epsilon:
            return  # never decay below min_epsilon, and never raise ε up to it
        if self.decay == "exponential":
            self.epsilon = max(self.min_epsilon, self.epsilon * (1.0 - self.decay_rate))
        elif self.decay == "linear":
            step = (self._linear_from - self.min_epsilon) / self.decay_steps
            left = self.epsilon - step
            # decay_steps steps reach min_epsilon exactly, not a rounding error above it
            self.epsilon = self.min_epsilon if left < self.min_epsilon + 1e-9 * step else left

    def parameters(self) -> dict[str, float]:
        return {"epsilon": self._epsilon}

    def __repr__(self) -> str:
        return f"EpsilonGreedy(epsilon={self.epsilon:g}, decay={self.decay!r})"


class Softmax(Policy):
    """Boltzmann exploration: P(a) ∝ exp(Q(s, a) / temperature).

    A high temperature is nearly random; a low one nearly greedy. The temperature
    must be between :data:`MIN_TEMPERATURE` and :data:`MAX_TEMPERATURE`.
    """

    def __init__(self, values, temperature: float = 1.0, seed: int | None = None) -> None:
        super().__init__(values, seed)
        self.temperature = temperature

    @property
    def temperature(self) -> float:
        return self._temperature

    @temperature.setter
    def temperature(self, value: float) -> None:
        if isinstance(value, Real) and not isinstance(value, bool) and not (
                MIN_TEMPERATURE <= value <= MAX_TEMPERATURE):
            raise ValueError(f"temperature must be between {MIN_TEMPERATURE:g} and "
                             f"{MAX_TEMPERATURE:g}, got {value!r} (colder is cl.Greedy, "
                             f"hotter is cl.RandomPolicy: use those)")
        self._temperature = RANGES["temperature"].check("temperature", value)

    def probabilities(self, state, mask=None) -> np.ndarray:
        values = self._action_values(state)
        possible = _possible(mask, len(values))
        with np.errstate(over="ignore"):  # a huge gap between values: exp(-inf) = 0
            scaled = np.where(possible, (values - values[possible].max()) / self.temperature,
                              -np.inf)
        weights = np.exp(scaled)
        return weights / weights.sum()

    def parameters(self) -> dict[str, float]:
        return {"temperature": self._temperature}

    def __repr__(self) -> str:
        return f"Softmax(temperature={self.temperature:g})"


GREEDY = "greedy"


class NothingQueued(LookupError):
    """A human trainer was asked for an action before the person chose one."""


class HumanTrainer(Policy):
    """The next action comes from a person: a queue filled by buttons or by code.

    ``push(Action.RIGHT)`` queues a move; ``push("greedy")`` queues "whatever the
    Q-table thinks best". When the queue is empty, the ``fallback`` policy
    chooses (``None``: :meth:`select` raises :class:`NothingQueued`, so an experiment
    waits for the person instead of guessing).
    """

    needs_values = False  # only "greedy" needs them

    def __init__(self, values=None, fallback: Policy | None = None,
                 seed: int | None = None) -> None:
        super().__init__(values, seed)
        if fallback is not None and not isinstance(fallback, Policy):
            raise ValueError(f"fallback must be a policy (e.g. cl.Greedy(Q)) or None, got {fallback!r}")
        self.fallback = fallback
        self.queue: deque = deque()
        #: Queued moves that were not possible where the robot was, and so were skipped
        #: (like the Teachingbox's action filter, which sent nothing for them).
        self.skipped: list[int] = []

    def push(self, action) -> None:
        """Queue an action (0–3, an ``Action``, its name, or ``"greedy"``)."""
        if isinstance(action, str) and action.lower() == GREEDY:
            self.queue.append(GREEDY)
            return
        if isinstance(action, str):
            if action.upper() not in Action.__members__:
                raise ValueError(f"action must be UP, DOWN, LEFT, RIGHT or 'greedy', got {action!r}")
            action = Action[action.upper()]
        self.queue.append(check_action(action))

    def clear(self) -> None:
        self.queue.clear()

    @property
    def waiting(self) -> int:
        """How many actions are queued."""
        return len(self.queue)

    def select(self, state, mask=None) -> int:
        if mask is not None:
            _possible(mask, N_ACTIONS)  # one flag per action
        while self.queue and self.queue[0] != GREEDY and mask is not None and not mask[self.queue[0]]:
            self.skipped.append(self.queue.popleft())
        if not self.queue:
            if self.fallback is None:
                raise NothingQueued("the human trainer has no action queued: push one first")
            return self.fallback.select(state, mask)
        choice = self.queue.popleft()
        if choice == GREEDY:
            if self.values is None:
                raise ValueError("'greedy' needs the trainer to know the Q-table: HumanTrainer(Q)")
            return self._pick(best_indices(self._action_values(state), mask))
        return int(choice)

    def parameters(self) -> dict[str, float]:
        """The fallback policy's, when there is one (it acts when nothing is queued)."""
        return {} if self.fallback is None else self.fallback.parameters()

    def plan_next(self, state, mask=None) -> tuple[int, bool]:
        """With nothing queued, the greedy action stands in for an on-policy learner,
        and the person's next push decides what the robot really does."""
        if self.queue or self.fallback is not None or self.values is None:
            return self.select(state, mask), True
        return self._pick(best_indices(self._action_values(state), mask)), False

    def probabilities(self, state, mask=None) -> np.ndarray:
        if mask is not None:
            _possible(mask, N_ACTIONS)  # one flag per action
        if self.queue and self.queue[0] != GREEDY:
            p = np.zeros(N_ACTIONS)
            p[self.queue[0]] = 1.0
            return p
        if self.queue or self.fallback is None:
            return Greedy(self.values).probabilities(state, mask)
        return self.fallback.probabilities(state, mask)
