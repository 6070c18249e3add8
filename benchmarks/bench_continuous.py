"""Lesson 07's continuous problems: how fast they learn, and what the features cost per step.

Learning: episodes until the mountain car first reaches the goal in under 200
steps (median over 10 seeds), for semi-gradient SARSA(λ = 0.9) against the
setting of Sutton & Barto's Fig. 10.2 (one-step semi-gradient SARSA, the same
8 tilings of 8 × 8 tiles, α = 0.5/8, ε = 0, Q = 0), reproduced here with
crawlerlib in the same process.

Speed: environment steps per second of a full ``Experiment`` with tile-coded
SARSA(λ), and of a bare loop of features plus learner, against a bare loop of
``env.step`` with a fixed sequence of actions.

    python benchmarks/bench_continuous.py
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

SEEDS = 10
EPISODES = 100
SPEED_STEPS = 20_000


def _mountain_car_learner(seed: int, lam: float):
    import crawlerlib as cl
    from crawlerlib.continuous import LinearQ, LinearSarsaLambda, MountainCar, TileCoder

    env = MountainCar()
    Q = LinearQ(TileCoder(env.low, env.high, tilings=8, tiles=8), n_actions=3)
    agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.0, seed=seed))
    learner = LinearSarsaLambda(Q, alpha=0.5 / 8, gamma=1.0, lam=lam)
    agent.add_observer(learner)
    return env, Q, agent, learner


def episodes_to_200(seed: int, lam: float) -> int:
    """The number of the first episode (1, 2, …) with fewer than 200 steps (EPISODES + 1: never)."""
    import crawlerlib as cl

    env, _, agent, _ = _mountain_car_learner(seed, lam)
    experiment = cl.Experiment(agent, env, episodes=EPISODES, steps=5000, seed=seed)
    reached = []

    def check(exp, episode, total):
        if -total < 200:
            reached.append(episode + 1)
            exp.stop()

    experiment.add_episode_observer(check)
    experiment.run()
    return reached[0] if reached else EPISODES + 1


def _steps_per_second(run, steps: int) -> float:
    started = time.perf_counter()
    run(steps)
    return steps / (time.perf_counter() - started)


def speed(steps: int = SPEED_STEPS) -> dict[str, float]:
    """Steps per second of three loops over the mountain car, timed one after the other."""
    import crawlerlib as cl
    from crawlerlib.learning.agent import Transition

    actions = np.random.default_rng(0).integers(3, size=steps).tolist()

    def bare(n):
        env, *_ = _mountain_car_learner(0, 0.9)
        env.reset(seed=0)
        for i in range(n):
            if env.step(actions[i])[2]:
                env.reset()

    def features_and_learner(n):
        env, Q, _, learner = _mountain_car_learner(0, 0.9)
        state, _ = env.reset(seed=0)
        action = int(np.argmax(Q.action_values(state)))
        for _ in range(n):
            next_state, reward, terminated, truncated, _ = env.step(action)
            next_action = int(np.argmax(Q.action_values(next_state)))
            learner.observe(Transition(state, action, reward, next_state, terminated, truncated,
                                       next_action))
            state, action = next_state, next_action
            if terminated or truncated:
                state, _ = env.reset()
                learner.begin_episode()
                action = int(np.argmax(Q.action_values(state)))

    def experiment(n):
        env, _, agent, _ = _mountain_car_learner(0, 0.9)
        cl.Experiment(agent, env, episodes=n, steps=5000, seed=0).run(max_steps=n)

    return {"bare": _steps_per_second(bare, steps),
            "features": _steps_per_second(features_and_learner, steps),
            "experiment": _steps_per_second(experiment, steps)}


def measure(seeds: int = SEEDS) -> list[dict]:
    """Rows for benchmarks/run.py: name, value, baseline, ratio, goal, notes."""
    with_traces = statistics.median(episodes_to_200(s, lam=0.9) for s in range(seeds))
    one_step = statistics.median(episodes_to_200(s, lam=0.0) for s in range(seeds))
    rates = speed()
    setting = "8 tilings of 8 × 8, α = 0.5/8, ε = 0, Q = 0"
    return [
        {"name": "mountain car: episodes until one takes < 200 steps, SARSA(λ=0.9)",
         "value": with_traces, "baseline": one_step, "ratio": with_traces / one_step,
         "goal": "≤ 1",
         "notes": f"median over {seeds} seeds; baseline: one-step semi-gradient SARSA, the "
                  f"setting of Sutton & Barto's Fig. 10.2, same process; {setting}"},
        {"name": "mountain car: steps/s, tile-coded SARSA(λ) in an Experiment",
         "value": f"{rates['experiment']:.0f}/s", "baseline": f"{rates['bare']:.0f}/s",
         "ratio": rates["experiment"] / rates["bare"], "goal": "",
         "notes": "Agent + EpsilonGreedy + History included; baseline: bare env.step loop "
                  "with fixed actions"},
        {"name": "mountain car: steps/s, tile features + SARSA(λ) update, no Agent",
         "value": f"{rates['features']:.0f}/s", "baseline": f"{rates['bare']:.0f}/s",
         "ratio": rates["features"] / rates["bare"], "goal": "≥ 0.05",
         "notes": "greedy argmax by hand: the cost of crawlerlib.continuous itself"},
    ]


if __name__ == "__main__":
    sys.path.insert(0, ".")
    for row in measure():
        print(" | ".join(str(row[key]) if not isinstance(row[key], float) else f"{row[key]:.3g}"
                         for key in ("name", "value", "baseline", "ratio", "goal", "notes")))
