"""Core benchmarks: the agent loop, batch runs, value iteration, and how fast each learner learns.

    python benchmarks/bench_core.py      # alone (about 1–2 minutes)
    python benchmarks/run.py core        # as part of the table in docs/performance.md

Every speed is a ratio of two things timed here, one after the other (best of
a few repeats), because the machines we run on are shared and noisy:

- the library's agent loop (Agent + EpsilonGreedy + QLearning + Experiment) vs a
  bare Python Q-learning loop doing the same on the same world;
- ``batch_run`` agent-steps per second vs that single agent;
- ``value_iteration`` on a 100 × 100 grid vs pymdptoolbox's ``ValueIteration.run()``
  on the same model as ``scipy.sparse`` matrices (only ``run()`` is timed: its
  constructor's input check alone takes ~30 s at this size, so we skip it);
- steps until each learner holds the best gait (its greedy gait is the best one
  and stays so to the end of the run), median and 90th percentile over 100 seeds,
  on the recorded robot and on the simulator, with the hyper-parameters below.
"""

from __future__ import annotations

import copy
import random
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run alone from a checkout
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import crawlerlib as cl  # noqa: E402
from crawlerlib.learning.batch import batch_run  # noqa: E402
from crawlerlib.learning.model_based import ModelBasedLearner  # noqa: E402

SEEDS = 100
GAMMA = 0.9

#: Per learner and world: the settings that learned the best gait fastest in a sweep over
#: α ∈ {0.5, 1}, ε ∈ {0, 0.05, 0.1, 0.2, 0.4, 0.6}, initial Q ∈ {0, 30, 60, 100, 200},
#: λ ∈ {0.5, 0.8, 0.95} (γ = 0.9 is part of the task), preferring settings where ≥ 90 % of
#: the runs end with the best gait. ``steps`` is the run length. (The simulator's settings
#: were tuned on CrawlerSim as of commit 32f3da8; a recalibrated simulator may favour others.)
SETTINGS = {
    "recorded robot": {
        "steps": 1000,
        "q_learning": dict(alpha=1.0, epsilon=0.05, initial=60.0),
        "sarsa": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "expected_sarsa": dict(alpha=1.0, epsilon=0.05, initial=60.0),
        "q_lambda": dict(alpha=1.0, epsilon=0.1, initial=60.0, lam=0.8),
        "sarsa_lambda": dict(alpha=1.0, epsilon=0.0, initial=100.0, lam=0.5),
        "model_based": dict(epsilon=0.0, optimistic=200.0, steps=300),
    },
    "simulator": {
        "steps": 3000,
        "q_learning": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "sarsa": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "expected_sarsa": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "q_lambda": dict(alpha=1.0, epsilon=0.6, initial=60.0, lam=0.8),
        "sarsa_lambda": dict(alpha=1.0, epsilon=0.0, initial=100.0, lam=0.1),
        "model_based": dict(epsilon=0.0, optimistic=300.0, steps=300),
    },
}


def row(name, value, baseline, ratio, goal, notes=""):
    return {"name": name, "value": value, "baseline": baseline, "ratio": ratio, "goal": goal, "notes": notes}


def best_of(repeats, function):
    """The shortest of ``repeats`` timings of ``function()`` (seconds) and its last result."""
    best, result = np.inf, None
    for _ in range(repeats):
        started = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - started)
    return best, result


# --- the agent loop -------------------------------------------------------------------------


def single_agent_steps_per_second(world, steps=20_000) -> float:
    def run():
        Q = cl.QTable(world)
        agent = cl.Agent(cl.EpsilonGreedy(Q, 0.1, seed=0))
        agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=GAMMA))
        cl.Experiment(agent, world, steps=steps, seed=0).run()

    return steps / best_of(3, run)[0]


def bare_loop_steps_per_second(world, steps=200_000) -> float:
    """The same ε-greedy Q-learning (random ties, possible moves only) as plain Python lists."""
    rewards, successor = world.expected_rewards.tolist(), world.successor.tolist()
    possible = [np.flatnonzero(world.valid[s]).tolist() for s in range(world.n_states)]

    def run():
        rng = random.Random(0)
        q = [[0.0] * 4 for _ in range(world.n_states)]
        s = world.state_index(world.start)
        for _ in range(steps):
            moves, row_ = possible[s], q[s]
            if rng.random() < 0.1:
                a = rng.choice(moves)
            else:
                top = max(row_[b] for b in moves)
                a = rng.choice([b for b in moves if row_[b] == top])
            s2 = successor[s][a]
            target = rewards[s][a] + GAMMA * max(q[s2][b] for b in possible[s2])
            row_[a] += 0.5 * (target - row_[a])
            s = s2

    return steps / best_of(3, run)[0]


def batch_steps_per_second(world, runs=2000, steps=1000) -> float:
    elapsed, _ = best_of(2, lambda: batch_run(world, "q_learning", seeds=runs, steps=steps,
                                               alpha=0.5, gamma=GAMMA, epsilon=0.1))
    return runs * steps / elapsed


def loop_rows() -> list[dict]:
    world = cl.recorded_robot()
    agent, bare = single_agent_steps_per_second(world), bare_loop_steps_per_second(world)
    batch = batch_steps_per_second(world)
    return [
        row("agent loop, steps/s (recorded robot)", agent, bare, agent / bare, "≥ 0.3",
            "Agent + EpsilonGreedy + QLearning + Experiment vs a bare Python loop"),
        row("batch_run, agent-steps/s (2000 runs)", batch, agent, batch / agent, "≥ 50",
            "q_learning, 2000 runs × 1000 steps vs the single agent"),
    ]


# --- value iteration vs pymdptoolbox ----------------------------------------------------------


def sparse_mdp(model):
    """pymdptoolbox's P (one scipy.sparse S × S matrix per action) and R (S × 4).

    Impossible moves stay put at a huge cost (pymdptoolbox has no masks);
    terminal states would be absorbing (these worlds have none).
    """
    import scipy.sparse as sp

    n = model.n_states
    rows = np.broadcast_to(np.arange(n)[:, None], model.next_states.shape[::2])
    P = [sp.csr_matrix((model.probs[:, a].ravel(), (rows.ravel(), model.next_states[:, a].ravel())),
                       shape=(n, n)) for a in range(4)]
    return P, np.where(model.valid, model.rewards, -1e6)


def mdptoolbox_value_iteration(P, R, gamma):
    """A ValueIteration ready to run(), built without its slow input check and iteration bound."""
    import mdptoolbox.mdp as mdp
    import mdptoolbox.util as util

    check, bound = util.check, mdp.ValueIteration._boundIter
    util.check = lambda *args: None  # validated by construction above; ~30 s at this size
    mdp.ValueIteration._boundIter = lambda self, epsilon: None  # keep max_iter as given
    try:
        return mdp.ValueIteration(P, R, gamma, epsilon=1e-9, max_iter=100_000)
    finally:
        util.check, mdp.ValueIteration._boundIter = check, bound


def value_iteration_rows() -> list[dict]:
    try:
        import mdptoolbox  # noqa: F401
        import scipy  # noqa: F401
    except ImportError:
        return [row("value iteration 100 × 100", None, None, None, "≥ 20× faster",
                    "skipped: needs pymdptoolbox and scipy")]
    rng = np.random.default_rng(0)
    rows = []
    for slip in (0.0, 0.1):
        world = cl.GridWorld(100, 100, rng.normal(0, 1, (100, 100, 4)), slip=slip, max_steps=None)
        model = world.model()
        ours, (V, _) = best_of(3, lambda: cl.value_iteration(model, 0.95, theta=1e-9))  # noqa: B023
        sweeps = []
        cl.value_iteration(model, 0.95, theta=1e-9, history=sweeps)
        solver = mdptoolbox_value_iteration(*sparse_mdp(model), 0.95)
        theirs, solved = best_of(3, lambda: _run(copy.deepcopy(solver)))  # noqa: B023
        difference = float(np.abs(np.asarray(solved.V) - V).max())
        rows.append(row(f"value iteration 100 × 100, slip {slip:g}, seconds", ours, theirs, theirs / ours,
                        "≥ 20× faster", f"pymdptoolbox run(), sparse P; max |ΔV| = {difference:.1e}; "
                        f"{len(sweeps)} sweeps vs {solved.iter} iterations, γ = 0.95"))
    return rows


def _run(solver):
    solver.run()
    return solver


# --- how fast each learner learns the best gait ------------------------------------------------


def percentile_90(values: np.ndarray) -> float:
    """Nearest-rank 90th percentile (works with ``inf`` for runs that never held the best gait)."""
    ordered = np.sort(values)
    return float(ordered[int(np.ceil(0.9 * len(ordered))) - 1])


def td_steps_to_best(world, algorithm, steps, settings) -> np.ndarray:
    result = batch_run(world, algorithm, seeds=SEEDS, steps=steps, gamma=GAMMA, track_gait=True,
                       **settings)
    return result.steps_to_best()


def model_based_steps_to_best(world, epsilon, optimistic, steps) -> np.ndarray:
    held = []
    for seed in range(SEEDS):
        Q = cl.QTable(world)
        agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon, seed=seed))
        agent.add_observer(ModelBasedLearner(Q, gamma=GAMMA, optimistic=optimistic))
        experiment = cl.Experiment(agent, world, steps=steps, seed=seed)
        tracker = cl.GaitTracker(Q, world)
        experiment.add_step_observer(tracker)
        experiment.run()
        held.append(tracker.steps_to_best())
    return np.array([np.inf if h is None else h for h in held], dtype=float)


def learner_rows() -> list[dict]:
    worlds = {"recorded robot": cl.recorded_robot(), "simulator": cl.CrawlerSim()}
    rows = []
    for world_name, world in worlds.items():
        settings = SETTINGS[world_name]
        for learner in ("q_learning", "sarsa", "expected_sarsa", "q_lambda", "sarsa_lambda", "model_based"):
            chosen = dict(settings[learner])
            if learner == "model_based":
                held = model_based_steps_to_best(world, **chosen)
                steps = chosen.pop("steps")
            else:
                steps = settings["steps"]
                held = td_steps_to_best(world, learner, steps, chosen)
            goal = "median ≤ 100 (best learner)" if world_name == "recorded robot" else ""
            params = ", ".join(f"{k}={v:g}" for k, v in chosen.items())
            rows.append(row(f"{learner} steps to best gait ({world_name}), median", float(np.median(held)),
                            None, None, goal,
                            f"p90 = {percentile_90(held):g}; {np.isfinite(held).mean():.0%} of {SEEDS} "
                            f"runs hold it after {steps} steps; γ={GAMMA:g}, {params}"))
    return rows


def measure() -> list[dict]:
    """All rows, for benchmarks/run.py."""
    return loop_rows() + value_iteration_rows() + learner_rows()


def main() -> int:
    started = time.perf_counter()
    for r in measure():
        print(" | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k] if r[k] is not None else "")
                         for k in ("name", "value", "baseline", "ratio", "goal", "notes")))
    print(f"({time.perf_counter() - started:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
