"""Lesson 03's check of the agent–environment loop a student writes.

The student writes two functions:

- ``learn(env, Q, steps, alpha, gamma, epsilon, rng) -> rewards``: Q-learning for
  ``steps`` moves from ``env.reset()``, ε-greedy over the *possible* moves, the
  update's max over the *possible* next moves, ``Q`` (a numpy array ``(S, 4)``)
  changed in place;
- ``walk(env, Q, steps) -> rewards``: the greedy policy with learning off.

The check runs them on three tiny worlds built so that each classic mistake
shows: a two-cell world where every possible move is negative (so the max over
all four entries of ``Q[s_next]``, whose impossible moves stay 0, is wrong); a
three-cell world whose impossible move has the largest value (so ``argmax`` over
all four tries a move beyond a joint's limit), measured over many steps for ε;
and a greedy walk that must leave ``Q`` alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from crawlerlib.lessons.checks import FAIL, TODO, _call, _is_stub_value, _Outcome, _report, _wrong
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.gridworld import GridWorld


class _Watched:
    """An environment wrapper that remembers every (state, action) and each impossible move."""

    def __init__(self, world: GridWorld) -> None:
        self.world = world
        self.moves: list[tuple[int, int]] = []
        self.impossible: list[tuple[int, int]] = []

    def reset(self, *, seed=None, options=None):
        return self.world.reset(seed=seed, options=options)

    def step(self, action):
        state = self.world.state
        a = int(action)
        self.moves.append((state, a))
        if not self.world.valid[state, a]:
            self.impossible.append((state, a))
        return self.world.step(a)

    def __getattr__(self, name):
        return getattr(self.world, name)


def _ping_pong() -> GridWorld:
    """A0 ⇄ B0: one possible move in each cell, both negative (RIGHT −1, LEFT −2)."""
    world = GridWorld(1, 2, max_steps=None)
    world.set_reward("A0", "RIGHT", -1.0)
    world.set_reward("B0", "LEFT", -2.0)
    return world


def _corridor() -> GridWorld:
    """A0 – B0 – C0: in B0 both LEFT and RIGHT are possible."""
    world = GridWorld(1, 3, max_steps=None)
    world.set_reward("A0", "RIGHT", 1.0)
    world.set_reward("B0", "RIGHT", 2.0)
    world.set_reward("B0", "LEFT", -3.0)
    world.set_reward("C0", "LEFT", -1.0)
    return world


def _reference_q(steps: int, alpha: float, gamma: float, *, mistake: str | None = None) -> np.ndarray:
    """Q after ``steps`` moves in the ping-pong world (its path does not depend on ε),
    done right or with one of the classic ``mistake``s."""
    world = _ping_pong()
    Q = np.zeros((2, 4))
    s = 0
    for _ in range(steps):
        a = int(np.flatnonzero(world.valid[s])[0])
        r = world.expected_rewards[s, a]
        s2 = int(world.successor[s, a])
        best_next = Q[s2].max() if mistake == "all four" else Q[s2][world.valid[s2]].max()
        discount = 1.0 if mistake == "no gamma" else gamma
        target = r if mistake == "reward only" else r + discount * best_next
        delta = (Q[s, a] - target) if mistake == "sign" else (target - Q[s, a])
        Q[s, a] += (1.0 if mistake == "no alpha" else alpha) * delta
        s = s2
    return Q


def _rewards(name, got, steps, case) -> np.ndarray:
    if _is_stub_value(got):
        raise _Outcome([f"{TODO} {name}: not done yet — your function returned {got!r}. "
                        "Did you forget `return rewards`?"])
    try:
        values = np.asarray(list(got), dtype=float)
    except (TypeError, ValueError):
        raise _wrong(name, case, f"a list of {steps} rewards", got,
                     "collect the reward of every step in a list and return it.") from None
    if values.shape != (steps,):
        raise _wrong(name, case, f"a list of {steps} rewards", f"{values.size} values",
                     "append one reward per step (and make exactly `steps` moves).")
    return values


def _no_impossible(name, env, case):
    if env.impossible:
        s, a = env.impossible[0]
        raise _Outcome([f"{FAIL} {name}: your agent tried {Action(a).name} in {env.world.label(s)}, "
                        "a move that is not possible there (a joint at its limit).",
                        f"  case: {case}",
                        "  hint: choose only among the possible moves: "
                        "np.flatnonzero(info['action_mask']) lists them, for exploring *and* for the "
                        "greedy choice (argmax over all four entries can pick an impossible one)."])


def _share_right_in_b0(env) -> float:
    picks = [a for s, a in env.moves if s == 1]
    return float(np.mean([a == Action.RIGHT for a in picks])) if picks else float("nan")


def check_learning_loop(learn: Callable, walk: Callable) -> bool:
    """Check lesson 03's ``learn(env, Q, steps, alpha, gamma, epsilon, rng)`` and ``walk(env, Q, steps)``.

    Catches: impossible moves tried; the max over all four entries of ``Q[s_next]``
    (wrong where every possible move is negative); a TD error with the wrong sign; a
    missing α or γ; an inverted ε comparison, never exploring or always exploring;
    exploring only among the non-best moves; a greedy walk that still learns or explores.

    Returns:
        A :class:`~crawlerlib.lessons.verdicts.Verdict`, true when both functions are right.
    """
    name = "learning loop"

    def body():
        # 1. the update, in a world where every possible move is negative
        steps, alpha, gamma = 40, 0.5, 0.8
        env = _Watched(_ping_pong())
        Q = np.zeros((2, 4))
        case = ("A0 ⇄ B0 (1 × 2 cells; in each only one move is possible: A0 RIGHT −1, B0 LEFT −2), "
                f"Q all 0, steps={steps}, alpha={alpha}, gamma={gamma}, epsilon=0.2")
        got = _call(name, learn, case, env, Q, steps, alpha, gamma, 0.2, np.random.default_rng(0))
        _no_impossible(name, env, case)
        rewards = _rewards(name, got, steps, case)
        if not np.allclose(rewards, np.tile([-1.0, -2.0], steps // 2)):
            raise _wrong(name, case, "the rewards -1, -2, -1, -2, …", rewards[:6],
                         "return the reward of every step, in order, starting from env.reset().")
        right = _reference_q(steps, alpha, gamma)
        if np.allclose(Q, 0):
            raise _wrong(name, case, right[[0, 1], [3, 2]], Q[[0, 1], [3, 2]],
                         "Q did not change: update the array you were given in place "
                         "(Q[state, action] += alpha * td_error).", secret=True)
        if not np.allclose(Q, right, atol=1e-6):
            known = {
                "you took the max over all four entries of Q[next_state]; the impossible moves "
                "stay 0 there, and 0 beats every possible move when all of them are negative. "
                "Take the max over the *possible* next moves (info['action_mask'] after the step).":
                    _reference_q(steps, alpha, gamma, mistake="all four"),
                "your TD error has the wrong sign: target − Q(s, a), so Q moves towards the target.":
                    _reference_q(steps, alpha, gamma, mistake="sign"),
                "you forgot the learning rate: Q(s, a) += alpha * td_error.":
                    _reference_q(steps, alpha, gamma, mistake="no alpha"),
                "the future is not discounted: multiply the best next value by gamma.":
                    _reference_q(steps, alpha, gamma, mistake="no gamma"),
                "you left out the next state's value: the target is r + γ · max over possible a' "
                "of Q(s', a').": _reference_q(steps, alpha, gamma, mistake="reward only"),
            }
            hint = next((h for h, q in known.items() if np.allclose(Q, q, atol=1e-6)),
                        "after each step: δ = r + γ · (max over the possible next moves of "
                        "Q[next_state]) − Q[state, action], then Q[state, action] += α · δ.")
            raise _wrong(name, case, right[[0, 1], [3, 2]], Q[[0, 1], [3, 2]], hint, secret=True)

        # 2. ε-greedy over the possible moves (an impossible move holds the largest value)
        shares, cases = {}, {}
        for epsilon in (0.0, 0.5, 1.0):
            env = _Watched(_corridor())
            Q = np.zeros((3, 4))
            Q[1] = [9.0, 0.0, 0.0, 1.0]           # UP is impossible in B0; RIGHT is the best possible
            case = (f"A0 – B0 – C0 (1 × 3), Q[B0] = [UP 9 (impossible), DOWN 0 (impossible), LEFT 0, "
                    f"RIGHT 1], alpha=0 (no learning), epsilon={epsilon:g}, 3000 steps")
            _call(name, learn, case, env, Q, 3000, 0.0, 0.9, epsilon, np.random.default_rng(1))
            _no_impossible(name, env, case)
            shares[epsilon], cases[epsilon] = _share_right_in_b0(env), case
        want = {e: 1 - e / 2 for e in shares}
        for epsilon, share in shares.items():
            if abs(share - want[epsilon]) > 0.05:
                if all(abs(shares[e] - want[1 - e]) <= 0.05 for e in shares):
                    hint = ("your comparison is the wrong way round: you explore with probability 1 − ε. "
                            "Explore when rng.random() < epsilon.")
                elif all(abs(s - 0.5) <= 0.05 for s in shares.values()):
                    hint = "your agent always explores: take the best possible move unless you explore."
                elif all(s > 0.95 for s in shares.values()):
                    hint = ("your agent never explores: with probability ε choose a random *possible* "
                            "move (rng.choice(possible)).")
                elif epsilon == 1.0 and share < 0.05:
                    hint = ("when you explore, choose among *all* possible moves, the best one too, "
                            "uniformly.")
                else:
                    hint = ("explore with probability ε (a random possible move, rng.choice), else "
                            "take the possible move with the largest Q.")
                raise _wrong(name, cases[epsilon], f"RIGHT in B0 about {want[epsilon]:.0%} of the time",
                             f"{share:.0%}", hint)

        # 3. the greedy walk, learning off
        env = _Watched(_corridor())
        Q = np.zeros((3, 4))
        Q[1] = [9.0, 0.0, 0.0, 1.0]
        before = Q.copy()
        case = "A0 – B0 – C0, Q[B0] = [UP 9 (impossible), DOWN 0, LEFT 0, RIGHT 1], steps=20"
        got = _call("walk", walk, case, env, Q, 20)
        _no_impossible("walk", env, case)
        rewards = _rewards("walk", got, 20, case)
        if not np.array_equal(Q, before):
            raise _Outcome([f"{FAIL} walk: your greedy walk changed Q.",
                            f"  case: {case}",
                            "  hint: evaluating a policy means learning off: choose greedily, step, "
                            "collect the reward — no update."])
        if not np.allclose(rewards, [1.0] + [2.0, -1.0] * 9 + [2.0]):
            raise _wrong("walk", case, "A0 → B0 → C0 → B0 → C0 …: rewards 1, 2, -1, 2, -1, …",
                         rewards[:6], "walk greedily: always the possible move with the largest Q "
                         "(no random moves: ε = 0).")
        return ["your robot learns with the max over the moves it can make, explores with "
                "probability ε among them, and walks greedily with learning off."]

    return _report(name, body, "03")


def reference_learn(env, Q, steps, alpha, gamma, epsilon, rng) -> list[float]:
    """Lesson 03's ``learn``, done right: the version later cells use when a student's is not."""
    state, info = env.reset()
    rewards = []
    for _ in range(steps):
        possible = np.flatnonzero(info["action_mask"])
        if rng.random() < epsilon:
            action = int(rng.choice(possible))
        else:
            action = int(possible[np.argmax(Q[state, possible])])
        next_state, reward, _, _, info = env.step(action)
        possible_next = np.flatnonzero(info["action_mask"])
        Q[state, action] += alpha * (reward + gamma * Q[next_state, possible_next].max() - Q[state, action])
        rewards.append(reward)
        state = next_state
    return rewards


def reference_walk(env, Q, steps) -> list[float]:
    """Lesson 03's ``walk``, done right: greedy over the possible moves, learning off."""
    state, info = env.reset()
    rewards = []
    for _ in range(steps):
        possible = np.flatnonzero(info["action_mask"])
        state, reward, _, _, info = env.step(int(possible[np.argmax(Q[state, possible])]))
        rewards.append(reward)
    return rewards
