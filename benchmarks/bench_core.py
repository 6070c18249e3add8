"""Core benchmarks: the agent loop, batch runs, value iteration, and how fast each learner learns.

    python benchmarks/bench_core.py          # alone (about 1–2 minutes)
    python benchmarks/bench_core.py --tune   # the sweep behind SETTINGS["simulator"] (~40 min)
    python benchmarks/bench_core.py --tune model_based   # only some learners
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
  on the recorded robot and on the simulator (noise 1.5, as lesson 05 and the virtual robot
  use it), with the hyper-parameters below, and for Q-learning with the paper's settings.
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

#: The simulator as lesson 05 and the virtual robot use it: Gaussian sensor noise of 1.5 ticks
#: on every reward. (The default CrawlerSim() is noise-free.)
SIM_NOISE = 1.5
#: The paper's Q-learning settings: α 0.3, γ 0.9, ε 0.1, Q = 0 (a row of its own; the README
#: now uses cl.LAB_SETTINGS).
PAPER = dict(alpha=0.3, epsilon=0.1, initial=0.0)

#: Per learner and world: the settings that learned the best gait fastest, preferring settings
#: where ≥ 90 % of the runs end with the best gait (γ = 0.9 is part of the task); ``steps`` is
#: the run length.
#:
#: Recorded robot: a sweep over α ∈ {0.5, 1}, ε ∈ {0, 0.05, 0.1, 0.2, 0.4, 0.6}, initial Q ∈
#: {0, 30, 60, 100, 200}, λ ∈ {0.5, 0.8, 0.95} (its table does not change).
#:
#: Simulator: tuned on the fitted CrawlerSim (issue 10) with noise = SIM_NOISE and the lab's
#: γ = LAB_SETTINGS["gamma"] (at γ 0.9 its plan from columns C–E is not its best gait; see
#: docs/crawler_model.md), by ``python benchmarks/bench_core.py --tune`` (never part of a
#: benchmark run). TD learners, 3000 steps: α ∈ {0.3, 0.5, 1}, ε ∈ {0, 0.05, 0.1, 0.2, 0.3},
#: initial ∈ {0, 20, 40, 60, 100}, λ ∈ {0.5, 0.8}, 100 runs per setting. Model-based, 300 steps:
#: ε as above × optimistic ∈ SWEEP_OPTIMISTIC, screened on 20 runs (a Python loop per run), the
#: best 3 then on 100. The sweep uses seeds 100–199, not the benchmark's 0–99, so the rows are
#: not the lucky draws the sweep picked. Chosen: the lowest median steps to hold the best gait
#: among settings where ≥ 90 % of the sweep's runs held it at the end (ties: the lower 90th
#: percentile).
#:
#: - Every TD learner won with ε = 0 and initial = 100: the optimism does the exploring. With
#:   ε = 0, Q-learning, SARSA and expected SARSA make the same updates, hence equal rows. A
#:   separate check of initial 150, 200 and 300 was slower for every learner: the best gait's
#:   value is 5.5 / (1 − 0.95) = 110, and optimism far above it takes long to wear off.
#: - Model-based: ε 0 with optimistic 1000 or 600 (both median 91 in the sweep, p90 104 and 106,
#:   99 % held): any optimism above every real value makes each untried move the best one, so
#:   the size of it stops mattering.
#:
#: The simulator's best gait is A3 → A4 → A3, 5.50 per step. steps_to_best (and cl.GaitTracker)
#: compare the greedy gait's reward per step with best_gait's, not its cells.
SETTINGS = {
    "recorded robot": {
        "steps": 1000,
        "gamma": GAMMA,
        "q_learning": dict(alpha=1.0, epsilon=0.05, initial=60.0),
        "sarsa": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "expected_sarsa": dict(alpha=1.0, epsilon=0.05, initial=60.0),
        "q_lambda": dict(alpha=1.0, epsilon=0.1, initial=60.0, lam=0.8),
        "sarsa_lambda": dict(alpha=1.0, epsilon=0.0, initial=100.0, lam=0.5),
        "model_based": dict(epsilon=0.0, optimistic=200.0, steps=300),
    },
    "simulator": {
        "steps": 3000,
        "gamma": cl.LAB_SETTINGS["gamma"],
        "q_learning": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "sarsa": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "expected_sarsa": dict(alpha=1.0, epsilon=0.0, initial=100.0),
        "q_lambda": dict(alpha=1.0, epsilon=0.0, initial=100.0, lam=0.8),
        "sarsa_lambda": dict(alpha=0.5, epsilon=0.0, initial=100.0, lam=0.8),
        "model_based": dict(epsilon=0.0, optimistic=1000.0, steps=300),
    },
}
TD_LEARNERS = ("q_learning", "sarsa", "expected_sarsa", "q_lambda", "sarsa_lambda")
SWEEP = dict(alpha=[0.3, 0.5, 1.0], epsilon=[0.0, 0.05, 0.1, 0.2, 0.3],
             initial=[0.0, 20.0, 40.0, 60.0, 100.0])
SWEEP_LAM = [0.5, 0.8]
SWEEP_OPTIMISTIC = [0.0, 10.0, 20.0, 40.0, 100.0, 300.0, 600.0, 1000.0]


def worlds() -> dict:
    return {"recorded robot": cl.recorded_robot(), "simulator": cl.CrawlerSim(noise=SIM_NOISE)}


def row(name, value, baseline, ratio, goal, notes=""):
    return {"name": name, "value": value, "baseline": baseline, "ratio": ratio, "goal": goal, "notes": notes}


def best_of(repeats, **functions) -> dict:
    """``{name: (shortest seconds, last result)}`` of each function, over ``repeats`` rounds.

    Each round calls every function once, in turn, so a busy moment on the machine slows
    all of them rather than only the one that happened to be running.
    """
    best = {name: (np.inf, None) for name in functions}
    for _ in range(repeats):
        for name, function in functions.items():
            started = time.perf_counter()
            result = function()
            best[name] = (min(best[name][0], time.perf_counter() - started), result)
    return best


# --- the agent loop -------------------------------------------------------------------------


def single_agent(world, steps):
    """A function running the library's ε-greedy Q-learning agent for ``steps`` steps."""
    def run():
        Q = cl.QTable(world)
        agent = cl.Agent(cl.EpsilonGreedy(Q, 0.1, seed=0))
        agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=GAMMA))
        cl.Experiment(agent, world, steps=steps, seed=0).run()

    return run


def bare_loop(world, steps):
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

    return run


def loop_rows(agent_steps=20_000, bare_steps=200_000, runs=2000, steps=1000) -> list[dict]:
    world = cl.recorded_robot()
    timed = best_of(5, agent=single_agent(world, agent_steps), bare=bare_loop(world, bare_steps),
                    batch=lambda: batch_run(world, "q_learning", seeds=runs, steps=steps,
                                            alpha=0.5, gamma=GAMMA, epsilon=0.1))
    agent, bare = agent_steps / timed["agent"][0], bare_steps / timed["bare"][0]
    batch = runs * steps / timed["batch"][0]
    return [
        row("agent loop, steps/s (recorded robot)", agent, bare, agent / bare, "≥ 0.3",
            "Agent + EpsilonGreedy + QLearning + Experiment vs a bare Python loop "
            "(random.Random, lists); best of 5, interleaved"),
        row(f"batch_run, agent-steps/s ({runs} runs)", batch, agent, batch / agent, "≥ 50",
            f"q_learning, {runs} runs × {steps} steps vs the single agent; best of 5, interleaved"),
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
        solver = mdptoolbox_value_iteration(*sparse_mdp(model), 0.95)
        timed = best_of(3, ours=lambda: cl.value_iteration(model, 0.95, theta=1e-9),  # noqa: B023
                        theirs=lambda: _run(copy.deepcopy(solver)))  # noqa: B023
        (ours, (V, _)), (theirs, solved) = timed["ours"], timed["theirs"]
        sweeps = []
        cl.value_iteration(model, 0.95, theta=1e-9, history=sweeps)
        difference = float(np.abs(np.asarray(solved.V) - V).max())
        per_sweep = (theirs / solved.iter) / (ours / len(sweeps))
        rows.append(row(f"value iteration 100 × 100, slip {slip:g}, seconds", ours, theirs, theirs / ours,
                        "≥ 20× faster, same V within 1e-6",
                        f"pymdptoolbox run(), sparse P, γ = 0.95; max |ΔV| = {difference:.1e} "
                        f"({'within' if difference <= 1e-6 else 'NOT within'} 1e-6); "
                        f"{len(sweeps)} sweeps vs {solved.iter} iterations; "
                        f"time per sweep, theirs / ours: {per_sweep:.2f}"))
    return rows


def _run(solver):
    solver.run()
    return solver


# --- how fast each learner learns the best gait ------------------------------------------------


def percentile_90(values: np.ndarray) -> float:
    """Nearest-rank 90th percentile (works with ``inf`` for runs that never held the best gait)."""
    ordered = np.sort(values)
    return float(ordered[int(np.ceil(0.9 * len(ordered))) - 1])


def td_steps_to_best(world, algorithm, steps, settings, seeds=SEEDS, gamma=GAMMA) -> np.ndarray:
    result = batch_run(world, algorithm, seeds=seeds, steps=steps, gamma=gamma, track_gait=True,
                       **settings)
    return result.steps_to_best()


def model_based_steps_to_best(world, epsilon, optimistic, steps, seeds=range(SEEDS),
                              gamma=GAMMA) -> np.ndarray:
    held = []
    for seed in seeds:
        Q = cl.QTable(world)
        agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon, seed=seed))
        agent.add_observer(ModelBasedLearner(Q, gamma=gamma, optimistic=optimistic))
        experiment = cl.Experiment(agent, world, steps=steps, seed=seed)
        tracker = cl.GaitTracker(Q, world)
        experiment.add_step_observer(tracker)
        experiment.run()
        held.append(tracker.steps_to_best())
    return np.array([np.inf if h is None else h for h in held], dtype=float)


def _summary(held: np.ndarray, steps: int) -> str:
    return (f"p90 = {percentile_90(held):g}; {np.isfinite(held).mean():.0%} of {len(held)} "
            f"runs hold it after {steps} steps")


def learner_rows() -> list[dict]:
    rows = []
    for world_name, world in worlds().items():
        settings = SETTINGS[world_name]
        where = world_name if world_name != "simulator" else f"simulator, noise {SIM_NOISE:g}"
        goal = "median ≤ 100 (best learner)" if world_name == "recorded robot" else ""
        gamma = settings["gamma"]
        for learner in TD_LEARNERS + ("model_based",):
            chosen = dict(settings[learner])
            if learner == "model_based":
                held = model_based_steps_to_best(world, **chosen, gamma=gamma)
                steps = chosen.pop("steps")
            else:
                steps = settings["steps"]
                held = td_steps_to_best(world, learner, steps, chosen, gamma=gamma)
            params = ", ".join(f"{k}={v:g}" for k, v in chosen.items())
            rows.append(row(f"{learner} steps to best gait ({where}), median", float(np.median(held)),
                            None, None, goal, f"{_summary(held, steps)}; γ={gamma:g}, {params}"))
        held = td_steps_to_best(world, "q_learning", settings["steps"], PAPER)
        params = ", ".join(f"{k}={v:g}" for k, v in PAPER.items())
        rows.append(row(f"q_learning, the paper's settings, steps to best gait ({where}), median",
                        float(np.median(held)), None, None, "",
                        f"{_summary(held, settings['steps'])}; γ={GAMMA:g}, {params} (not tuned)"))
    return rows


# --- the sweep behind SETTINGS["simulator"] (python benchmarks/bench_core.py --tune) ------------


def _rank(candidates: list[tuple[dict, np.ndarray]]) -> list[tuple[dict, np.ndarray]]:
    """Settings best first: ≥ 90 % held before the rest, then lower median, then lower p90."""
    def key(item):
        held = item[1]
        share = np.isfinite(held).mean()
        return (share < 0.9, -share if share < 0.9 else 0.0, np.median(held), percentile_90(held))
    return sorted(candidates, key=key)


def tune(learners=TD_LEARNERS + ("model_based",), show: int = 5) -> dict:
    """Sweep the learners' settings on the simulator; print the best few and return the winners."""
    world, steps = cl.CrawlerSim(noise=SIM_NOISE), SETTINGS["simulator"]["steps"]
    gamma = SETTINGS["simulator"]["gamma"]
    seeds = list(range(100, 100 + SEEDS))
    chosen = {}
    for learner in (name for name in learners if name in TD_LEARNERS):
        grid = dict(SWEEP, **({"lam": SWEEP_LAM} if learner in ("q_lambda", "sarsa_lambda") else {}))
        result = batch_run(world, learner, seeds=seeds, steps=steps, gamma=gamma, track_gait=True, **grid)
        held, groups = result.steps_to_best(), {}
        for p, h in zip(result.params, held):
            groups.setdefault(tuple((k, p[k]) for k in grid), []).append(h)
        chosen[learner] = _report(learner, [(dict(k), np.array(v)) for k, v in groups.items()], show)
    if "model_based" in learners:  # a Python loop per run: screen on 20 seeds, then the best 3 on all
        def measure_each(settings, n):
            return [(setting, model_based_steps_to_best(world, steps=300, seeds=seeds[:n], gamma=gamma,
                                                        **setting))
                    for setting in settings]
        screen = [dict(epsilon=e, optimistic=o) for e in SWEEP["epsilon"] for o in SWEEP_OPTIMISTIC]
        ranked = _rank(measure_each(screen, 20))
        _report("model_based, 20 seeds", ranked, show)
        chosen["model_based"] = _report("model_based, the best 3 on 100 seeds",
                                        measure_each([setting for setting, _ in ranked[:3]], SEEDS), show)
    return chosen


def _report(learner, candidates, show) -> dict:
    ranked = _rank(candidates)
    print(f"{learner} ({len(candidates)} settings):")
    for setting, held in ranked[:show]:
        print(f"  {setting}: median {np.median(held):g}, p90 {percentile_90(held):g}, "
              f"{np.isfinite(held).mean():.0%} of {len(held)} held")
    return ranked[0][0]


def measure() -> list[dict]:
    """All rows, for benchmarks/run.py."""
    return loop_rows() + value_iteration_rows() + learner_rows()


def main() -> int:
    started = time.perf_counter()
    args = sys.argv[1:]
    if args[:1] == ["--tune"]:  # --tune [learner ...]
        print(tune(tuple(args[1:]) or TD_LEARNERS + ("model_based",)))
        print(f"({time.perf_counter() - started:.0f} s)", file=sys.stderr)
        return 0
    for r in measure():
        print(" | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k] if r[k] is not None else "")
                         for k in ("name", "value", "baseline", "ratio", "goal", "notes")))
    print(f"({time.perf_counter() - started:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
