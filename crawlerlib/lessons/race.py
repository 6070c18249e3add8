"""Lesson 06's race: every learner with the same optimism and its own tuned settings, over seeds.

:func:`tune` picks each TD learner's α and ε on tuning seeds (by the reward
earned on the way); :func:`race` then runs every learner on fresh seeds with
:func:`crawlerlib.batch_run`, and the model-based learner with
:func:`model_based_runs` — a vectorised version of
:class:`crawlerlib.ModelBasedLearner` for worlds whose moves always lead to the
same cell (the crawler; the rewards may be noisy), so that it too can run 50
seeds and more in a lesson. :func:`band` gives a curve's 95 % confidence band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crawlerlib._validate import check_int, check_number
from crawlerlib.learning.batch import _GaitTracker
from crawlerlib.learning.evaluation import best_gait, steps_to_hold
from crawlerlib.learning.helpers import greedy_mask, running_mean
from crawlerlib.worlds.gridworld import as_gridworld


@dataclass
class Entry:
    """One learner's runs in the race.

    Attributes:
        settings: the settings it raced with (e.g. ``{"alpha": 1.0, "epsilon": 0.05}``).
        rewards: ``(runs, steps)`` the reward of every step.
        gait_rewards: ``(runs, steps)`` the greedy gait's reward per step after every step.
        Q: ``(runs, S, 4)`` the final values (``-inf`` for impossible moves), when kept.
    """

    settings: dict
    rewards: np.ndarray
    gait_rewards: np.ndarray
    Q: np.ndarray | None = None


def tune(world, algorithm: str, *, seeds, steps: int, alphas=(0.3, 0.5, 1.0),
         epsilons=(0.0, 0.05, 0.1), **fixed) -> dict:
    """The α and ε (from the grids) under which ``algorithm`` earns most on the way, over ``seeds``."""
    from crawlerlib.learning.batch import batch_run

    runs = batch_run(world, algorithm, seeds=seeds, steps=steps, alpha=list(alphas),
                     epsilon=list(epsilons), **fixed)
    scores = {(a, e): float(runs.select(alpha=a, epsilon=e).rewards.mean()) for a in alphas for e in epsilons}
    alpha, epsilon = max(scores, key=scores.get)
    return {"alpha": alpha, "epsilon": epsilon}


def td_entry(world, algorithm: str, settings: dict, *, seeds, steps: int, **fixed) -> Entry:
    """``algorithm``'s race runs with ``settings`` (a :func:`crawlerlib.batch_run`)."""
    from crawlerlib.learning.batch import batch_run

    runs = batch_run(world, algorithm, seeds=seeds, steps=steps, track_gait=True, **settings, **fixed)
    return Entry(dict(settings), np.asarray(runs.rewards), np.asarray(runs.gait_rewards))


def prior_entry(world, priors, *, seeds, steps: int, algorithm: str = "q_learning", **settings) -> Entry:
    """Runs that each start from their own table in ``priors`` (e.g. one learned in the
    simulator per seed), with :func:`crawlerlib.batch_run`'s other ``settings``."""
    from crawlerlib.learning.batch import batch_run

    seeds = list(seeds)
    if len(priors) != len(seeds):
        raise ValueError(f"priors must hold one table per seed ({len(seeds)}), got {len(priors)}")
    runs = [batch_run(world, algorithm, seeds=[seed], steps=steps, track_gait=True, Q0=prior, **settings)
            for prior, seed in zip(priors, seeds)]
    shown = {k: v for k, v in settings.items() if k in ("alpha", "epsilon")}
    return Entry(shown, np.concatenate([r.rewards for r in runs]),
                 np.concatenate([r.gait_rewards for r in runs]))


def model_based_runs(world, *, seeds: int, steps: int, gamma: float = 0.9, optimistic: float = 40.0,
                     theta: float = 0.1, max_sweeps: int = 200, seed: int = 0) -> Entry:
    """Greedy model-based learners (remember each move's mean reward, plan after every step).

    Like :class:`crawlerlib.ModelBasedLearner` with ``optimistic``: a move never tried
    is worth ``optimistic``; a tried move leads where it led (the crawler's moves always
    lead to the same cell) and earns its mean reward so far. Ties are broken at random.
    The greedy gait is tracked as :func:`crawlerlib.batch_run` tracks it: the cycle the
    greedy policy walks from the run's present cell.

    Args:
        world: a GridWorld or CrawlerSim (rewards sampled with its noise).
        seeds: the number of runs.
        steps: steps per run.
        gamma: the discount; optimistic: the value of untried moves.
        theta, max_sweeps: plan until no value changes by more than ``theta``.
        seed: the seed of the runs' random numbers.
    """
    grid = as_gridworld(world)
    sampler = world if callable(getattr(world, "sample_batch", None)) else grid   # keeps its noise
    runs = check_int("seeds", seeds, 1, 10_000)
    steps = check_int("steps", steps, 1)
    gamma = check_number("gamma", gamma, 0.0, 1.0, high_open=True)
    optimistic = check_number("optimistic", optimistic)
    valid, successor = grid.valid, grid.successor
    n_states = valid.shape[0]
    rng = np.random.default_rng(np.random.SeedSequence([runs, steps, seed, 2011]))
    index = np.arange(runs)
    visits = np.zeros((runs, n_states, 4))
    mean = np.zeros((runs, n_states, 4))
    V = np.full((runs, n_states), optimistic)
    Q = np.where(valid, optimistic, -np.inf)[None].repeat(runs, axis=0)
    state = np.full(runs, grid.start[0] * grid.cols + grid.start[1], dtype=np.int64)
    rewards = np.zeros((runs, steps))
    gait_rewards = np.zeros((runs, steps))
    tracker = _GaitTracker(grid, np.where(valid, Q, 0.0))
    world_rng = np.random.default_rng(np.random.SeedSequence([runs, steps, seed, 2012]))
    for t in range(steps):
        values = Q[index, state]
        best = greedy_mask(values)
        action = (rng.random((runs, 4)) * best).argmax(axis=1)
        nxt, reward = sampler.sample_batch(state, action, world_rng)[:2]
        visits[index, state, action] += 1
        mean[index, state, action] += (reward - mean[index, state, action]) / visits[index, state, action]
        tried = visits > 0
        for _ in range(max_sweeps):
            Q = np.where(valid, np.where(tried, mean + gamma * V[:, successor], optimistic), -np.inf)
            new_V = Q.max(axis=2)
            change = np.abs(new_V - V).max()
            V = new_V
            if change < theta:
                break
        rewards[:, t] = reward
        state = np.asarray(nxt, dtype=np.int64)
        gait_rewards[:, t] = tracker.update(np.where(valid, Q, 0.0), state)
    return Entry({"optimistic": optimistic}, rewards, gait_rewards, Q)


_SYMBOLS = {"alpha": "α", "epsilon": "ε", "optimistic": "Q₀", "lam": "λ"}


def ranking(entries: dict) -> str:
    """The learners by mean reward on the way, best first; equal ones joined by "=" ."""
    order = sorted(entries, key=lambda name: -float(entries[name].rewards.mean()))
    text = order[0]
    for before, name in zip(order, order[1:]):
        same = np.isclose(entries[before].rewards.mean(), entries[name].rewards.mean(), rtol=0, atol=1e-9)
        text += (" = " if same else " > ") + name
    return text


def race_summary(entries: dict, world) -> str:
    """One line per learner: how the runs ended, how soon they held the best gait, what they earned.

    "holds the best gait from" is the median step after which the greedy gait was the
    best one for good (over the runs that got there); the reward per step on the way is
    the mean over all steps and runs, ± its 95 % confidence interval over the runs.
    """
    best = best_gait(world).reward_per_step
    width = max([len("learner")] + [len(k) for k in entries])
    head = (f"{'learner':<{width}} | settings              | runs | ends at best | within 5 % | "
            f"holds best from | reward/step on the way")
    lines = [head, "-" * len(head)]
    for name, e in entries.items():
        final = e.gait_rewards[:, -1]
        held = np.array([np.inf if (h := steps_to_hold(row, best)) is None else h for row in e.gait_rewards])
        per_run = e.rewards.mean(axis=1)
        half = 1.96 * per_run.std(ddof=1) / np.sqrt(len(per_run)) if len(per_run) > 1 else 0.0
        settings = ", ".join(f"{_SYMBOLS.get(k, k)} {v:g}" for k, v in e.settings.items())
        median = f"{np.median(held[np.isfinite(held)]):>8.0f}" if np.isfinite(held).any() else f"{'—':>8}"
        at_best, near = np.mean(final >= best - 1e-9), np.mean(final >= 0.95 * best - 1e-9)
        lines.append(f"{name:<{width}} | {settings:<21} | {len(final):>4} | {at_best:>12.0%} | "
                     f"{near:>10.0%} | {median:>15} | {per_run.mean():>6.2f} ± {half:.2f}")
    return "\n".join(lines)


def band(rewards: np.ndarray, window: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(steps, mean, low, high)``: the running mean of every run over ``window`` steps,
    averaged over the runs, with its 95 % confidence band (± 1.96 standard errors)."""
    rewards = np.asarray(rewards, dtype=float)
    window = check_int("window", window, 1)
    smooth = running_mean(rewards, window, partial=False)
    mean = smooth.mean(axis=0)
    half = 1.96 * smooth.std(axis=0, ddof=1) / np.sqrt(len(smooth)) if len(smooth) > 1 else 0 * mean
    steps = np.arange(window, rewards.shape[1] + 1)
    return steps, mean, mean - half, mean + half


#: The learners of lesson 06's race, by the names the lesson uses.
RACERS = ("q_learning", "sarsa", "expected_sarsa", "q_lambda", "sarsa_lambda", "model-based")


def check_ranking(ranking, names=RACERS) -> bool:
    """Record a predicted ranking: every learner of ``names`` once, best first.

    A prediction is not right or wrong before the race, so this check only makes
    sure it can be compared with the result afterwards.
    """
    from crawlerlib.lessons.checks import FAIL, TODO, _is_stub_value, _Outcome, _report

    name = "ranking"

    def body():
        if _is_stub_value(ranking) or (isinstance(ranking, list) and ... in ranking):
            raise _Outcome([f"{TODO} {name}: not done yet — set `my_ranking` to a list of the six names, "
                            "best first."])
        given = list(ranking) if isinstance(ranking, (list, tuple)) else None
        if given is None or sorted(map(str, given)) != sorted(names):
            missing = sorted(set(names) - set(map(str, given or [])))
            extra = sorted(set(map(str, given or [])) - set(names))
            raise _Outcome([f"{FAIL} {name}: name every learner once: {', '.join(names)}."]
                           + ([f"  missing: {', '.join(missing)}"] if missing else [])
                           + ([f"  not a learner of the race: {', '.join(extra)}"] if extra else []))
        return ["your prediction is noted; the race will tell."]

    return _report(name, body, "06", design=True)


def cliff_world():
    """Sutton & Barto's cliff walk (Example 6.6): 4 × 12 cells, start A3, goal L3.

    Every move costs 1; a move into the cliff (B3 … K3) costs 100 and ends the episode
    there (the book sends the agent back to the start instead; ending it keeps the same
    lesson for a learner that restarts after each episode).
    """
    from crawlerlib.worlds.actions import ACTION_DELTAS
    from crawlerlib.worlds.gridworld import GridWorld
    from crawlerlib.worlds.labels import cell_label

    rows, cols = 4, 12
    world = GridWorld(rows, cols, max_steps=None, start="A3",
                      terminals=[cell_label(rows - 1, c) for c in range(1, cols)])
    for r in range(rows):
        for c in range(cols):
            for a, (dr, dc) in enumerate(ACTION_DELTAS):
                into_cliff = r + dr == rows - 1 and 1 <= c + dc <= cols - 2
                world.rewards[r, c, a] = -100.0 if into_cliff else -1.0
    return world


def greedy_path_row(Q, world, start: str = "A3", limit: int = 100) -> int:
    """The row nearest the top (0) that the greedy path from ``start`` to an end cell passes."""
    values = np.where(world.valid, np.asarray(getattr(Q, "values", Q), dtype=float), -np.inf)
    s = world.state_index(start)
    top = s // world.cols
    ends = world.ends()
    for _ in range(limit):
        s = int(world.successor[s, int(values[s].argmax())])
        top = min(top, s // world.cols)
        if ends[s]:
            break
    return int(top)
