"""Transfer with a prior: how many robot steps until the greedy gait is the robot's best.

On the noisy recorded robot (``cl.recorded_robot(noise=1.5)``, in-process), over
100 seeds of 300 steps, the steps until the greedy gait (walked from the robot's
cell on the noise-free table) is within 5 % of the robot's best gait and stays
there, for four starts:

- Q-learning with ``cl.LAB_SETTINGS``, from scratch (Q₀ everywhere) and from the
  fitted simulator's prior (Q₀ = the simulator's planned action values);
- ``ModelBasedLearner`` (γ from LAB_SETTINGS, greedy), from scratch (optimistic
  untried moves, Q₀ of LAB_SETTINGS) and from the simulator's model: each move
  starts as one pseudo-reading of the simulator's reward and successor, which
  the robot's own readings then outweigh.

A run that never settles counts as 300 steps (so the median is an upper bound
when that happens in half the runs). The goal (issue 10): median ≤ 30 steps
(3 s of robot time) with the model-based prior.

    python benchmarks/bench_transfer.py
"""

from __future__ import annotations

import numpy as np

import crawlerlib as cl

SEEDS, STEPS, NOISE, WITHIN = 100, 300, 1.5, 0.05


def sim_prior_q(gamma: float) -> np.ndarray:
    """The fitted simulator's planned action values (value iteration, noise-free)."""
    return cl.value_iteration(cl.CrawlerSim(), gamma)[1]


def seed_model(learner: cl.ModelBasedLearner, sim: cl.CrawlerSim) -> None:
    """Give a model-based learner one pseudo-reading of every possible move of ``sim``."""
    valid = sim.valid
    learner.visits[valid] = 1
    learner.mean_reward[valid] = sim.expected_rewards[valid]
    states, actions = np.nonzero(valid)
    learner.counts[states, actions, sim.successor[states, actions]] = 1
    learner.plan()


def run(kind: str, seed: int, steps: int = STEPS) -> int:
    """Steps until the greedy gait holds within 5 % of the robot's best (``steps`` if never)."""
    s = cl.LAB_SETTINGS
    robot = cl.recorded_robot(noise=NOISE)
    truth = cl.recorded_robot()
    Q = cl.QTable(robot, initial=s["initial"])
    if kind == "q, sim prior":
        Q.values[robot.valid] = sim_prior_q(s["gamma"])[robot.valid]
    if kind.startswith("q"):
        agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=s["epsilon"], seed=seed))
        agent.add_observer(cl.QLearning(Q, alpha=s["alpha"], gamma=s["gamma"]))
    else:
        agent = cl.Agent(cl.Greedy(Q, seed=seed))
        learner = cl.ModelBasedLearner(Q, gamma=s["gamma"])
        if kind == "model, sim prior":
            seed_model(learner, cl.CrawlerSim())
        agent.add_observer(learner)
    experiment = cl.Experiment(agent, robot, steps=steps, seed=seed)
    tracker = cl.GaitTracker(Q, truth)
    experiment.add_step_observer(tracker)
    experiment.run()
    held = cl.steps_to_hold(tracker.series, (1 - WITHIN) * tracker.best.reward_per_step)
    return steps if held is None else held


KINDS = ("q, scratch", "q, sim prior", "model, scratch", "model, sim prior")


def measure_steps(seeds: int = SEEDS) -> dict[str, np.ndarray]:
    """Per kind of start, the steps to the best gait of every seed."""
    return {kind: np.array([run(kind, seed) for seed in range(seeds)]) for kind in KINDS}


def measure() -> list[dict]:
    found = measure_steps()
    rows = []
    for kind, steps in found.items():
        scratch = found[kind.split(",")[0] + ", scratch"]
        rows.append({
            "name": f"steps to the robot's best gait ({kind})",
            "value": float(np.median(steps)),
            "baseline": float(np.median(scratch)),
            "ratio": float(np.median(steps) / max(np.median(scratch), 1)),
            "goal": "median ≤ 30 with the model prior" if kind == "model, sim prior" else "",
            "notes": (f"median of {len(steps)} seeds on recorded_robot(noise={NOISE}); "
                      f"quartiles {np.percentile(steps, 25):.0f}–{np.percentile(steps, 75):.0f}; "
                      f"{np.mean(steps >= STEPS):.0%} never settled in {STEPS}"),
        })
    return rows


if __name__ == "__main__":
    for row in measure():
        print(row)
