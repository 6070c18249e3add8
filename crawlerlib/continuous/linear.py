"""Linear action values over features, and the semi-gradient TD learners that train them.

Introduced in lesson 07 (Sutton & Barto, 2nd ed., chapters 10 and 12). Instead
of a table, ``Q(s, a) = w_a · φ(s)``: one weight per feature and action, where
``φ`` is a feature map (:class:`~crawlerlib.continuous.features.TileCoder`,
:class:`~crawlerlib.continuous.features.RBFFeatures`). A TD error then moves
the weights of the features that were active, so one experience changes the
values of all similar states.

:class:`LinearQ` has ``action_values(state)`` like a
:class:`~crawlerlib.learning.qtable.QTable`, so ``EpsilonGreedy``, ``Greedy``
and ``Softmax`` work unchanged. The learners are observers with the same
interface as the tabular ones: ``observe(transition) -> td_error``,
``begin_episode()`` and ``needs_next_action``. Like them, a learner refuses a
step it cannot learn from before it changes a weight: a reward that is not a
finite number (a NaN would spread to every weight), an action that is not one of
the table's, or a state that is not finite numbers of the right length.
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np

from crawlerlib._validate import check_choice, check_int, check_number
from crawlerlib.continuous.features import check_feature_map
from crawlerlib.learning.learners import RANGES, TRACES

_CACHE_SIZE = 4  # a step needs the features of the state and of the next state


class LinearQ:
    """Action values that are linear in the features: ``Q(s, a) = weights[a] · φ(s)``.

    Introduced in lesson 07.

    Args:
        features: a feature map (``TileCoder``, ``RBFFeatures``, or anything with
            ``n_features``, ``dims`` and ``active(states)``).
        n_actions: the number of actions (``env.action_space.n``).
        initial: the value every ``Q(s, a)`` starts with. The weights start at
            ``initial / features.activation_sum`` so that this holds for every state;
            a non-zero value needs features whose sum is the same everywhere (tile
            coding, normalized RBFs). 0 is optimistic when all rewards are negative
            (the mountain car), which makes a greedy agent explore.

    Example:
        >>> env = MountainCar()
        >>> Q = LinearQ(TileCoder(env.low, env.high, tilings=8, tiles=8), n_actions=3)
        >>> policy = EpsilonGreedy(Q, epsilon=0.0)
    """

    def __init__(self, features, n_actions: int, initial: float = 0.0) -> None:
        self.features = check_feature_map(features)
        self.n_actions = check_int("n_actions", n_actions, 1)
        self.weights = np.zeros((self.n_actions, int(features.n_features)))
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self.reset(initial)

    # --- values ---------------------------------------------------------------------------

    def active(self, state) -> tuple[np.ndarray, np.ndarray]:
        """The active features ``(indices, values)`` of one state (remembered for a few states)."""
        state = np.asarray(state, dtype=float)
        key = state.tobytes()
        found = self._cache.get(key)
        if found is None:
            found = self.features.active(state)
            if found[0].ndim != 1:
                raise ValueError(f"expected one state of {self.features.dims} numbers, "
                                 f"got shape {state.shape}")
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.pop(next(iter(self._cache)))  # forget the oldest
            self._cache[key] = found
        return found

    def action_values(self, state) -> np.ndarray:
        """``Q(state, a)`` for every action, shape ``(n_actions,)``."""
        indices, values = self.active(state)
        return self.weights.take(indices, axis=1).dot(values)  # (take: faster than [:, i])

    def value(self, state, action: int) -> float:
        """``Q(state, action)``."""
        indices, values = self.active(state)
        return float(self.weights[action].take(indices).dot(values))

    def max_value(self, state) -> float:
        """``max_a Q(state, a)``."""
        return float(self.action_values(state).max())

    def values_many(self, states) -> np.ndarray:
        """The action values of many states at once: shape ``(N, n_actions)``."""
        indices, values = self.features.active(np.atleast_2d(np.asarray(states, dtype=float)))
        return np.einsum("ank,nk->na", self.weights[:, indices], values)

    # --- pictures of the value function ---------------------------------------------------

    def value_grid(self, low, high, points=41, *, dims: tuple[int, int] = (0, 1),
                   fixed=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The action values on a grid over two state variables, for plots.

        Args:
            low, high: the range of the two plotted variables, or of a whole state
                (e.g. ``env.low`` and ``env.high`` for the mountain car).
            points: grid points per variable: one number or ``(across, up)`` (≥ 2).
            dims: which two state variables to vary.
            fixed: a full state giving the other variables' values (default 0).

        Returns:
            ``(xs, ys, values)``: the grid points of ``dims[0]`` and of ``dims[1]``,
            and ``values[j, i, a] = Q(state with xs[i], ys[j], a)``.
        """
        dims_count = self.features.dims
        dx, dy = dims
        if dx == dy or not all(0 <= d < dims_count for d in dims):
            raise ValueError(f"dims must be two different state variables between 0 and "
                             f"{dims_count - 1}, got {dims!r}")
        low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        if low.shape == high.shape == (dims_count,):
            low, high = low[[dx, dy]], high[[dx, dy]]  # the bounds of a whole state
        if low.shape != (2,) or high.shape != (2,) or np.any(low >= high) \
                or not np.all(np.isfinite(np.concatenate([low, high]))):
            raise ValueError(f"low and high must give finite ranges (low < high) for the two "
                             f"plotted variables, got {low.tolist()} and {high.tolist()}")
        nx, ny = (points, points) if np.ndim(points) == 0 else points
        xs = np.linspace(low[0], high[0], check_int("points", nx, 2, 2000))
        ys = np.linspace(low[1], high[1], check_int("points", ny, 2, 2000))
        base = np.zeros(dims_count) if fixed is None else np.array(fixed, dtype=float)
        if base.shape != (dims_count,):
            raise ValueError(f"fixed must be a full state of {dims_count} numbers, got {fixed!r}")
        states = np.tile(base, (len(ys), len(xs), 1))
        states[..., dx] = xs[None, :]
        states[..., dy] = ys[:, None]
        values = self.values_many(states.reshape(-1, dims_count))
        return xs, ys, values.reshape(len(ys), len(xs), self.n_actions)

    def cost_to_go(self, low, high, points=41, **kwargs):
        """``−max_a Q(s, a)`` on a grid (Sutton & Barto's Fig. 10.1): ``(xs, ys, cost)``.

        For the mountain car, the cost to go is the expected number of steps to the
        goal. Arguments as in :meth:`value_grid`; ``cost[j, i]`` belongs to
        ``xs[i]``, ``ys[j]``.
        """
        xs, ys, values = self.value_grid(low, high, points, **kwargs)
        return xs, ys, -values.max(axis=-1)

    # --- housekeeping -----------------------------------------------------------------------

    def reset(self, initial: float | None = None) -> None:
        """Forget everything learned: every ``Q(s, a)`` back to ``initial``."""
        if initial is not None:
            initial = check_number("initial", initial)
            total = self.features.activation_sum
            if initial != 0 and not total:
                raise ValueError(f"initial must be 0 for {self.features!r}: its features do not "
                                 f"add up to the same number in every state (use "
                                 f"normalized=True for RBFs), got initial={initial!r}")
            self.initial = initial
        self.weights[...] = self.initial / (self.features.activation_sum or 1.0)

    def copy(self) -> LinearQ:
        """An independent copy (the same feature map, copied weights)."""
        twin = LinearQ(self.features, self.n_actions, self.initial)
        twin.weights[...] = self.weights
        return twin

    def __repr__(self) -> str:
        return f"LinearQ({self.features!r}, n_actions={self.n_actions})"


class _LinearTD:
    """Shared parts of the semi-gradient learners: α, γ, λ, the traces, the update."""

    alpha = RANGES["alpha"].attribute("alpha")
    gamma = RANGES["gamma"].attribute("gamma")
    lam = RANGES["lam"].attribute("lam")

    def __init__(self, Q: LinearQ, alpha: float, gamma: float, lam: float,
                 traces: str) -> None:
        if not isinstance(Q, LinearQ):
            raise ValueError(f"Q must be a LinearQ (linear action values over features), "
                             f"got {Q!r}")
        self.Q = Q
        self.alpha = alpha
        self.gamma = gamma
        self.lam = lam
        self.traces = check_choice("traces", traces, TRACES)
        self.eligibility = np.zeros_like(Q.weights)

    def begin_episode(self) -> None:
        """Clear the eligibility traces."""
        self.eligibility[...] = 0.0

    def target(self, t) -> float:
        raise NotImplementedError

    def observe(self, t) -> float:
        """Learn from one transition; returns the TD error δ = target − Q(s, a).

        Raises:
            ValueError: the reward is not finite, the action (or the next one) is not
                an action of ``Q``, or a state is not finite numbers of the right length;
                nothing is learned from that step.
        """
        a, b, n, reward = t.action, t.next_action, self.Q.n_actions, t.reward
        try:  # quick tests at every step; _problem() finds the words
            fine = -1 < a < n and (b is None or -1 < b < n) and reward - reward == 0.0
        except TypeError:  # a reward or an action that is not a number
            fine = False
        # reward - reward is nan for ±inf; type() is int first: the usual case, with no call
        if not (fine and (type(a) is int or _whole(a))
                and (b is None or type(b) is int or _whole(b))):
            raise ValueError(self._problem(t))
        indices, values = self.Q.active(t.state)
        target = self.target(t)  # before the update: it reads the current weights
        delta = target - self.Q.value(t.state, t.action)
        if self.lam == 0.0:
            # No traces: only the active weights move (the fast, one-step case).
            np.add.at(self.Q.weights[t.action], indices, self.alpha * delta * values)
            return delta
        row = self.eligibility[t.action]
        if self.traces == "replacing":
            row[indices] = np.maximum(row[indices], values)  # = 1 for active tiles
        else:
            np.add.at(row, indices, values)
        self.Q.weights += (self.alpha * delta) * self.eligibility
        self.eligibility *= self.gamma * self.lam * self._keep_traces(t)
        return delta

    def _keep_traces(self, t) -> float:
        return 1.0

    def _problem(self, t) -> str:
        """What is wrong with a transition's action or reward, in words."""
        n = self.Q.n_actions
        allowed = f"a whole number from 0 to {n - 1} (env.action_space.n is {n})"
        for name in ("action", "next_action"):
            value = getattr(t, name)
            if (value is not None or name == "action") and not (_whole(value) and 0 <= value < n):
                return f"{name} must be an action of the LinearQ: {allowed}, got {value!r}"
        shown = f"{float(t.reward):g}" if isinstance(t.reward, Real) else repr(t.reward)
        state = np.asarray(t.state).tolist() if isinstance(t.state, (np.ndarray, list, tuple)) \
            else t.state
        return (f"the environment gave the reward {shown} for action {int(t.action)} in state "
                f"{state}: a reward must be a finite number; {type(self).__name__} learned "
                f"nothing from it")

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(alpha={self.alpha:g}, gamma={self.gamma:g}, "
                f"lam={self.lam:g}, traces={self.traces!r})")


class LinearSarsaLambda(_LinearTD):
    """Semi-gradient SARSA(λ): the on-policy learner of Sutton & Barto's mountain car.

    Introduced in lesson 07 (Sutton & Barto, 2nd ed., §10.1 and §12.7). With
    ``δ = r + γ Q(s', a') − Q(s, a)`` (just ``r − Q(s, a)`` at the goal), every
    step does ``z ← trace(z, φ(s))`` for the action taken, ``w ← w + α δ z``
    and ``z ← γ λ z``. ``lam=0`` is one-step semi-gradient SARSA (Fig. 10.2).

    Args:
        Q: the :class:`LinearQ` to train.
        alpha: step size per weight, in (0, 1]. With tile coding divide by the number
            of tilings: ``alpha=0.5 / 8`` for 8 tilings is Sutton & Barto's choice.
        gamma: discount, in [0, 1] (1 for the mountain car: episodes end).
        lam: trace decay λ, in [0, 1].
        traces: ``"replacing"`` (a feature's trace is reset to its value, 1 for a
            tile, and never grows beyond it) or ``"accumulating"`` (traces add up).
    """

    needs_next_action = True

    def __init__(self, Q: LinearQ, alpha: float = 0.5 / 8, gamma: float = 1.0,
                 lam: float = 0.9, traces: str = "replacing") -> None:
        super().__init__(Q, alpha, gamma, lam, traces)

    def target(self, t) -> float:
        if t.terminated or t.next_action is None:
            return float(t.reward)
        return t.reward + self.gamma * self.Q.value(t.next_state, t.next_action)


class LinearQLearning(_LinearTD):
    """Semi-gradient Q-learning, with Watkins's traces when λ > 0.

    Introduced in lesson 07. ``δ = r + γ max_a' Q(s', a') − Q(s, a)``: off-policy,
    it learns the greedy policy's values whatever the agent does. With λ > 0 the
    traces are cut after an exploratory (non-greedy) action, as in the tabular
    Q(λ), because later rewards no longer tell about the greedy policy.

    Args:
        Q: the :class:`LinearQ` to train.
        alpha: step size per weight, in (0, 1] (divide by the number of tilings).
        gamma: discount, in [0, 1].
        lam: trace decay λ, in [0, 1] (0: plain one-step Q-learning).
        traces: ``"replacing"`` or ``"accumulating"``.
    """

    def __init__(self, Q: LinearQ, alpha: float = 0.5 / 8, gamma: float = 1.0,
                 lam: float = 0.0, traces: str = "replacing") -> None:
        super().__init__(Q, alpha, gamma, lam, traces)

    @property
    def needs_next_action(self) -> bool:
        """Only the traces need to know the next action (to cut them after exploring)."""
        return self.lam > 0

    def target(self, t) -> float:
        if t.terminated:
            return float(t.reward)
        return t.reward + self.gamma * self.Q.max_value(t.next_state)

    def _keep_traces(self, t) -> float:
        if t.terminated or t.next_action is None:
            return 0.0
        values = self.Q.action_values(t.next_state)
        return 1.0 if values[t.next_action] == values.max() else 0.0


def _whole(value) -> bool:
    """True for an int or a numpy integer (not a bool, not a float)."""
    return type(value) is int or (isinstance(value, Integral) and not isinstance(value, bool))
