"""Q-learning over seeds on a robot whose floor changes: the paper's tar → grass experiment.

:func:`crawlerlib.batch_run` samples one fixed reward table; here the table
changes after a number of steps (tar, then grass, then tar again ...), which is
what lesson 03's α experiment and its "a new floor every 1000 steps" exercise
need. Every run is an independent ε-greedy Q-learner (random among the best
moves on ties, as :class:`crawlerlib.EpsilonGreedy`), all run at once with
numpy, seeded so a lesson always prints the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crawlerlib._validate import check_int, check_number
from crawlerlib.learning.evaluation import greedy_cycle
from crawlerlib.learning.helpers import greedy_mask
from crawlerlib.worlds.gridworld import as_gridworld


@dataclass
class FloorRuns:
    """What :func:`changing_floors` returns.

    Attributes:
        rewards: ``(runs, steps)`` the reward of every step (what the robot earned online).
        Q: ``(runs, S, 4)`` each run's table at the end.
        states: ``(runs,)`` each run's last cell.
        floors: the worlds in the order the robot walked on them.
        steps_per_floor: how many steps each floor lasted.
        alpha, epsilon, sigma, temperature: ``(runs,)`` each run's settings (σ is NaN
            unless the run explored by VDBE, the temperature NaN unless by Softmax).
        epsilons: ``(runs, S)`` each run's ε per state at the end (VDBE; else the constant ε).
    """

    rewards: np.ndarray
    Q: np.ndarray
    states: np.ndarray
    floors: list
    steps_per_floor: int
    alpha: np.ndarray
    epsilon: np.ndarray
    epsilons: np.ndarray
    sigma: np.ndarray
    temperature: np.ndarray

    def mean_reward(self, alpha: float | None = None, epsilon: float | None = None) -> float:
        """The mean online reward of the runs with these settings (default: all runs)."""
        keep = np.ones(len(self.rewards), dtype=bool)
        if alpha is not None:
            keep &= np.isclose(self.alpha, alpha)
        if epsilon is not None:
            keep &= np.isclose(self.epsilon, epsilon)
        if not keep.any():
            raise ValueError(f"no runs with alpha={alpha} and epsilon={epsilon}")
        return float(self.rewards[keep].mean())

    def block_means(self, block: int) -> np.ndarray:
        """Mean reward over the runs in blocks of ``block`` steps: ``(steps // block,)``."""
        block = check_int("block", block, 1)
        n = self.rewards.shape[1] // block
        return self.rewards[:, : n * block].reshape(len(self.rewards), n, block).mean(axis=(0, 2))

    def final_gaits(self):
        """The greedy gait of every run at the end, walked on the last floor."""
        world = self.floors[-1]
        return [greedy_cycle(self.Q[i], world, start=int(self.states[i])) for i in range(len(self.Q))]


def floor_noise(floor) -> float:
    """The reward noise σ a floor reads with: a GridWorld's ``reward_noise``, a CrawlerSim's ``noise``."""
    for name in ("reward_noise", "noise"):
        value = getattr(floor, name, None)
        if value is not None:
            return float(value)
    return 0.0


def changing_floors(floors: Sequence, *, steps_per_floor: int = 1000, alpha=0.5,
                    gamma: float = 0.9, epsilon=0.1, noise: float | None = None,
                    seeds: int = 20, Q0=None, start=None, initial: float = 0.0,
                    sigma=None, temperature=None) -> FloorRuns:
    """Q-learning runs that walk on each of ``floors`` in turn, ``steps_per_floor`` steps each.

    Args:
        floors: worlds with the same cells (CrawlerSim(surface=...), GridWorlds); their
            noise-free tables are used, plus Gaussian sensor noise (see ``noise``).
        steps_per_floor: steps on each floor before the next one.
        alpha, epsilon: a number, or a list of numbers to try every combination
            (``seeds`` runs each).
        gamma: the discount.
        noise: the reward noise σ in ticks on every floor; ``None`` (the default) reads
            each floor as noisily as it is itself (a GridWorld's ``reward_noise``, a
            CrawlerSim's ``noise``), so ``cl.recorded_robot(noise=1.5)`` is read with σ 1.5.
        seeds: the number of runs per setting.
        Q0: the table every run starts from (e.g. values planned for the first floor),
            default ``initial`` everywhere.
        start: the start cell (default: the first floor's start).
        initial: the starting value of every entry when there is no ``Q0``.
        sigma: explore by VDBE (:class:`crawlerlib.VDBE`) with this σ (a number or a
            list, combined like α and ε) instead of a constant ε: every state's ε starts
            at ``epsilon`` and follows the value changes there, with δ = 1/4.
        temperature: explore by Softmax (:class:`crawlerlib.Softmax`) with this
            temperature (a number or a list) instead: every move is drawn with
            P(a) ∝ exp(Q(s, a) / T) among the possible ones; ε is not used.
    """
    worlds = [as_gridworld(f) for f in floors]
    if not worlds:
        raise ValueError("floors must hold at least one world, got none")
    shape = (worlds[0].rows, worlds[0].cols)
    if any((w.rows, w.cols) != shape or not np.array_equal(w.valid, worlds[0].valid) for w in worlds):
        raise ValueError("floors must all have the same cells and possible moves")
    steps_per_floor = check_int("steps_per_floor", steps_per_floor, 1)
    alphas = [check_number("alpha", a, 0.0, 1.0) for a in np.atleast_1d(alpha).tolist()]
    epsilons = [check_number("epsilon", e, 0.0, 1.0) for e in np.atleast_1d(epsilon).tolist()]
    gamma = check_number("gamma", gamma, 0.0, 1.0, high_open=True)
    noises = [floor_noise(f) for f in floors] if noise is None else \
        [check_number("noise", noise, 0.0)] * len(worlds)
    per_setting = check_int("seeds", seeds, 1, 10_000)
    sigmas = [np.nan] if sigma is None else \
        [check_number("sigma", x, 0.0, low_open=True) for x in np.atleast_1d(sigma).tolist()]
    temperatures = [np.nan] if temperature is None else \
        [check_number("temperature", x, 0.0, low_open=True) for x in np.atleast_1d(temperature).tolist()]
    if sigma is not None and temperature is not None:
        raise ValueError("give sigma (VDBE) or temperature (Softmax), not both")
    settings = np.array([(a, e, x, t) for a in alphas for e in epsilons for x in sigmas
                         for t in temperatures for _ in range(per_setting)])
    runs = len(settings)
    alpha, epsilon, sigma_run, temp_run = settings.T
    vdbe, softmax = sigma is not None, temperature is not None
    valid = worlds[0].valid
    successor = worlds[0].successor
    n_states = valid.shape[0]
    Q = np.full((runs, n_states, 4), float(check_number("initial", initial)))
    eps_state = np.repeat(epsilon[:, None], n_states, axis=1)
    if Q0 is not None:
        table = np.asarray(getattr(Q0, "values", Q0), dtype=float)
        if table.shape != (n_states, 4):
            raise ValueError(f"Q0 must have shape {(n_states, 4)}, got {table.shape}")
        Q[:] = np.where(np.isfinite(table), table, 0.0)
    first = worlds[0]
    s0 = first.state_index(start) if start is not None else first.start[0] * first.cols + first.start[1]
    state = np.full(runs, s0, dtype=np.int64)
    rng = np.random.default_rng(np.random.SeedSequence([per_setting, len(alphas), len(epsilons),
                                                        len(sigmas), len(temperatures), 2010]))
    rewards = np.zeros((runs, steps_per_floor * len(worlds)))
    index = np.arange(runs)
    for f, world in enumerate(worlds):
        table = world.expected_rewards
        noise = noises[f]
        for t in range(steps_per_floor):
            mask = valid[state]
            values = np.where(mask, Q[index, state], -np.inf)
            best = greedy_mask(values)
            if softmax:
                weights = np.exp((values - values.max(axis=1, keepdims=True)) / temp_run[:, None])
                cumulative = np.cumsum(weights, axis=1)
                draw = rng.random(runs) * cumulative[:, -1]
                action = np.minimum((cumulative < draw[:, None]).sum(axis=1), 3)
            else:
                explore = rng.random(runs) < (eps_state[index, state] if vdbe else epsilon)
                pool = np.where(explore[:, None], mask, best)
                action = (rng.random((runs, 4)) * pool).argmax(axis=1)   # uniform among the pool
            reward = table[state, action] + noise * rng.standard_normal(runs)
            nxt = successor[state, action]
            target = reward + gamma * np.where(valid[nxt], Q[index, nxt], -np.inf).max(axis=1)
            change = alpha * (target - Q[index, state, action])                   # α per run
            Q[index, state, action] += change
            if vdbe:
                pull = np.tanh(np.abs(change) / (2 * sigma_run))   # = (1 − e^(−|Δ|/σ)) / (1 + e^(−|Δ|/σ))
                eps_state[index, state] = 0.25 * pull + 0.75 * eps_state[index, state]
            rewards[:, f * steps_per_floor + t] = reward
            state = nxt
    return FloorRuns(rewards, Q, state, worlds, steps_per_floor, alpha, epsilon, eps_state, sigma_run,
                     temp_run)


def floor_table(runs: FloorRuns, *, block: int = 500, frozen=None, best: float | None = None) -> str:
    """One line per α (and ε): the mean reward per block of steps, against a frozen robot.

    Args:
        runs: a :func:`changing_floors` result.
        block: steps per column.
        frozen: what a robot that stopped learning earns per step on each floor (a list,
            one number per floor), printed as the first line and used for "beats frozen from".
        best: the last floor's best gait per step: the share of runs whose final greedy
            gait is it, and within 5 % of it.
    """
    n_blocks = runs.rewards.shape[1] // block
    head = f"{'alpha':>5} {'eps':>5} | " + " ".join(f"{(i + 1) * block:>5}" for i in range(n_blocks))
    head += " | beats frozen from"
    if best is not None:
        head += " | final: best gait | within 5 %"
    lines = [head, "-" * len(head)]
    frozen_blocks = None
    if frozen is not None:
        per_step = np.repeat(np.asarray(frozen, dtype=float), runs.steps_per_floor)
        frozen_blocks = per_step[: n_blocks * block].reshape(n_blocks, block).mean(axis=1)
        lines.append(f"{'frozen':>11} | " + " ".join(f"{v:>5.2f}" for v in frozen_blocks))
    gaits = np.array([g.reward_per_step for g in runs.final_gaits()]) if best is not None else None
    for a in np.unique(runs.alpha):
        for e in np.unique(runs.epsilon[runs.alpha == a]):
            keep = (runs.alpha == a) & (runs.epsilon == e)
            n = runs.rewards[keep][:, : n_blocks * block].reshape(keep.sum(), n_blocks, block)
            means = n.mean(axis=(0, 2))
            line = f"{a:>5g} {e:>5g} | " + " ".join(f"{v:>5.2f}" for v in means)
            if frozen_blocks is not None:
                # the first block after which the learner stays ahead of the frozen robot
                ahead = means > frozen_blocks + 1e-9
                stays = [i for i in range(n_blocks) if ahead[i:].all()]
                line += f" | {'step ' + str(stays[0] * block + 1) if stays else 'never':>17}"
            if gaits is not None:
                mine = gaits[keep]
                line += (f" | {np.mean(mine >= best - 1e-9):>15.0%} | "
                         f"{np.mean(mine >= 0.95 * best - 1e-9):>10.0%}")
            lines.append(line)
    lines.append(f"(mean reward per step over the runs in each block of {block} steps; "
                 f"{int(keep.sum())} runs per line)")
    return "\n".join(lines)


def exploration_table(groups: dict, best: float) -> str:
    """One line per exploration setting: how the runs ended and what they earned on the way.

    Args:
        groups: ``{label: FloorRuns}`` (e.g. one VDBE σ or one ε per entry).
        best: the best gait's reward per step on the (last) floor.
    """
    width = max([len("setting")] + [len(label) for label in groups])
    head = f"{'setting':<{width}} | runs | best gait | within 5 % | forward | reward/step on the way"
    lines = [head, "-" * len(head)]
    for label, runs in groups.items():
        gaits = np.array([g.reward_per_step for g in runs.final_gaits()])
        lines.append(f"{label:<{width}} | {len(gaits):>4} | {np.mean(gaits >= best - 1e-9):>9.0%} | "
                     f"{np.mean(gaits >= 0.95 * best - 1e-9):>10.0%} | {np.mean(gaits > 1e-9):>7.0%} | "
                     f"{runs.rewards.mean():>8.2f}")
    return "\n".join(lines)


def spread(groups: dict, best: float) -> tuple[float, float, float, float]:
    """(lowest, highest share of runs ending within 5 % of the best gait; lowest, highest
    reward per step on the way) over the settings of ``groups``."""
    shares = [np.mean([g.reward_per_step >= 0.95 * best - 1e-9 for g in r.final_gaits()])
              for r in groups.values()]
    earned = [float(r.rewards.mean()) for r in groups.values()]
    return float(min(shares)), float(max(shares)), min(earned), max(earned)


def subset(runs: FloorRuns, keep: np.ndarray) -> FloorRuns:
    """The runs where ``keep`` is true (e.g. ``runs.epsilon == 0.1``)."""
    keep = np.asarray(keep, dtype=bool)
    return FloorRuns(runs.rewards[keep], runs.Q[keep], runs.states[keep], runs.floors,
                     runs.steps_per_floor, runs.alpha[keep], runs.epsilon[keep], runs.epsilons[keep],
                     runs.sigma[keep], runs.temperature[keep])


def slippery_floor(world):
    """The world on a made-up slippery floor: every move that moves the body forward earns
    half as much, every move that pushes it back costs half as much again.

    A fixed table, for lessons and tests that need "the ground changed" without depending
    on the simulator's calibration.
    """
    other = as_gridworld(world).copy()
    other.rewards[...] = np.where(other.rewards > 0, 0.5 * other.rewards, 1.5 * other.rewards)
    return other
