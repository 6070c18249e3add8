"""The lessons' claims, as statistical tests over seeds, on the recorded robot and the simulator.

Each claim is asserted where it is robust (a run length and exploration setting
named in the test); where a claim does *not* hold for the lessons' settings, a
test pins that finding too, so a lesson cannot silently promise it. Numbers
measured when these tests were written are in the comments (fractions of runs).
"""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.batch import batch_run

pytestmark = pytest.mark.slow

# The recorded robot as listed in /work/shared/notes/robot.md: rows 0–4, columns A–E,
# each cell Up/Left/Right/Down (not the Action order UP, DOWN, LEFT, RIGHT).
NOTES_TABLE = """
0/0/0/0 0/0/0/0 0/0/0/0 0/0/0/0 0/0/0/0
0/0/0/0 0/0/0/0 0/0/0/0 0/0/0/4 0/0/0/6
0/0/0/9 0/0/0/11 0/0/15/0 -3/-10/12/17 -4/-11/0/16
-5/0/17/19 -9/-8/17/20 -16/-12/13/19 -18/-14/12/23 -16/-18/0/23
-8/0/14/0 -26/-6/16/0 -18/-14/9/0 -26/-15/10/0 -30/-15/0/0
"""


def notes_world() -> cl.GridWorld:
    rewards = np.zeros((5, 5, 4))
    for row, line in enumerate(NOTES_TABLE.strip().splitlines()):
        for col, cell in enumerate(line.split()):
            up, left, right, down = (float(v) for v in cell.split("/"))
            rewards[row, col] = [up, down, left, right]
    return cl.GridWorld(5, 5, rewards, max_steps=None)


class NoisyRewards(cl.GridWorld):
    """A grid world whose rewards carry Gaussian sensor noise (like the real encoder)."""

    def __init__(self, world: cl.GridWorld, noise: float) -> None:
        super().__init__(world.rows, world.cols, world.rewards, max_steps=None)
        self.noise = noise

    def _move(self, state, action):
        next_state, reward, terminated, extra = super()._move(state, action)
        return next_state, reward + self.noise * self.np_random.standard_normal(), terminated, extra

    def sample_batch(self, states, actions, rng):
        next_states, rewards, terminated = super().sample_batch(states, actions, rng)
        return next_states, rewards + self.noise * rng.standard_normal(np.shape(rewards)), terminated


def fraction_best(result, **params) -> float:
    return float(result.select(**params).holds_best().mean())


def significantly_more(a, b, z=3.0) -> bool:
    """The mean of sample ``a`` exceeds that of ``b`` by more than ``z`` standard errors."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    se = np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return a.mean() - b.mean() > z * max(se, 1e-12)


@pytest.fixture(scope="module")
def robot():
    return cl.recorded_robot()


@pytest.fixture(scope="module")
def sim():
    return cl.CrawlerSim()


def test_the_recorded_robot_is_the_table_of_the_notes(robot):
    assert np.array_equal(robot.rewards, notes_world().rewards)
    assert str(cl.best_gait(robot)) == "A3 → B3 → B4 → A4 → A3: 5.75 per step"


# --- γ: a near-sighted robot learns a near-sighted gait ----------------------------------


def test_planning_with_gamma_0_5_gives_a_worse_gait_and_0_9_the_best(robot, sim):
    # On the fitted simulator γ 0.9 plans the best gait from A0 (the start) but, from columns
    # C–E, the D4 ↔ E4 pump (+15, −15: 0 per step); from γ 0.93 on, the best gait from
    # every start (LAB_SETTINGS has γ 0.95).
    for world, far_gamma in ((robot, 0.9), (sim, 0.95)):
        best = cl.best_gait(world).reward_per_step
        _, near = cl.value_iteration(world, 0.5)
        _, far = cl.value_iteration(world, far_gamma)
        for start in range(25):
            assert cl.greedy_cycle(near, world, start=start).reward_per_step < best
            assert cl.greedy_cycle(far, world, start=start).reward_per_step == best
    _, lab = cl.value_iteration(sim, 0.9)
    assert cl.greedy_cycle(lab, sim, start="A0").reward_per_step == cl.best_gait(sim).reward_per_step
    assert cl.greedy_cycle(lab, sim, start="E0").cells == ["D4", "E4"]


def test_gamma_0_9_learns_the_best_gait_and_0_5_never_on_the_recorded_robot(robot):
    # lesson 03's settings; measured: γ = 0.9 → 0.51 of 200 runs, γ = 0.5 → 0
    result = batch_run(robot, seeds=100, steps=2000, alpha=0.5, gamma=[0.5, 0.9], epsilon=0.2)
    assert fraction_best(result, gamma=0.5) == 0.0
    assert fraction_best(result, gamma=0.9) >= 0.35
    gaits = result.select(gamma=0.5).greedy_gaits()
    assert sum(g.cells == ["D4", "E4"] for g in gaits) >= 0.9 * len(gaits)  # the planned near-sighted cycle


def test_the_gamma_claim_with_the_single_agent_classes(robot):
    # α = 1 and ε = 0.4 make 1000 steps enough; batch_run measured 0.80 of 100 runs for γ = 0.9
    found = {}
    for gamma in (0.5, 0.9):
        found[gamma] = []
        for seed in range(20):
            Q = cl.QTable(robot)
            agent = cl.Agent(cl.EpsilonGreedy(Q, epsilon=0.4, seed=seed))
            agent.add_observer(cl.QLearning(Q, alpha=1.0, gamma=gamma))
            history = cl.Experiment(agent, robot, steps=1000, seed=seed).run()
            gait = cl.greedy_cycle(Q, robot, start=history.next_state[-1])
            found[gamma].append(gait.reward_per_step == 5.75)
    assert np.mean(found[0.5]) == 0.0
    assert np.mean(found[0.9]) >= 0.5


def test_a_300_step_lab_run_rarely_learns_the_best_gait(robot):
    # The paper's robot learned *a* forward gait in one 300-step episode. With lesson 03's
    # settings the *best* gait takes longer: measured 0.005 of 200 runs after 300 steps.
    result = batch_run(robot, seeds=100, steps=300, alpha=0.5, gamma=0.9, epsilon=0.2)
    assert result.holds_best().mean() <= 0.05


def test_gamma_claim_on_the_simulator(sim):
    # The fitted simulator (best gait A3 ↔ A4, 5.50), α = 1, ε = 0.6, 3000 steps, 40 runs.
    # Measured: γ = 0.95 → 1.0, γ = 0.5 → 0; γ = 0.9 → 0.05 (the D4 ↔ E4 pump holds it).
    result = batch_run(sim, seeds=40, steps=3000, alpha=1.0, gamma=[0.5, 0.9, 0.95], epsilon=0.6)
    assert fraction_best(result, gamma=0.5) == 0.0
    assert fraction_best(result, gamma=0.95) >= 0.9
    assert fraction_best(result, gamma=0.9) <= 0.2


# --- ε: a robot that never explores gets stuck ---------------------------------------------


def test_epsilon_zero_gets_stuck_and_exploring_finds_the_best_gait_more_often(robot):
    # lesson 04's sweep; measured over 200 runs: ε = 0 → 0, 0.1 → 0.37, 0.2 → 0.41,
    # 0.3 → 0.63, 0.5 → 0.89
    result = batch_run(robot, seeds=100, steps=2000, alpha=0.5, gamma=0.9,
                       epsilon=[0.0, 0.1, 0.2, 0.3, 0.5])
    greedy = result.select(epsilon=0.0)
    best = cl.best_gait(robot).reward_per_step
    assert np.mean([g.reward_per_step < best for g in greedy.greedy_gaits()]) >= 0.95  # a worse cycle
    for epsilon in (0.1, 0.2, 0.3, 0.5):
        assert significantly_more(result.select(epsilon=epsilon).holds_best(), greedy.holds_best())
    assert significantly_more(result.select(epsilon=0.5).holds_best(),
                              result.select(epsilon=0.1).holds_best())


def test_epsilon_claim_on_the_simulator(sim):
    # measured at 3000 steps, α = 1, γ = 0.95 (40 runs): ε = 0 → 0.075, 0.3 → 0.625, 0.6 → 1.0
    result = batch_run(sim, seeds=40, steps=3000, alpha=1.0, gamma=0.95, epsilon=[0.0, 0.6])
    best = cl.best_gait(sim).reward_per_step
    assert np.mean([g.reward_per_step < best for g in result.select(epsilon=0.0).greedy_gaits()]) >= 0.8
    assert significantly_more(result.select(epsilon=0.6).holds_best(),
                              result.select(epsilon=0.0).holds_best())


# --- α: with noisy rewards a large α shakes the gait ---------------------------------------


def off_best(result, world, alpha):
    """Per run: the share of steps at which the greedy gait was not the best one, and how often it left it."""
    best = cl.best_gait(world).reward_per_step
    at_best = result.select(alpha=alpha).gait_rewards >= best - 1e-9
    return 1 - at_best.mean(axis=1), (at_best[:, :-1] & ~at_best[:, 1:]).sum(axis=1)


@pytest.mark.parametrize("make_world", ["robot", "sim"])
def test_with_noisy_rewards_a_large_alpha_leaves_the_best_gait_more_often(make_world, robot):
    # Every run starts from the planned values (it already walks the best gait), σ = 3 ticks.
    # measured, share of steps off the best gait: robot (γ 0.9) α = 0.1 → 0.05, α = 0.9 → 0.57;
    # the fitted simulator (γ 0.95, where γ 0.9 plans the D4 ↔ E4 pump from columns C–E)
    # α = 0.05 → 0.0, α = 0.9 → 0.29
    world = NoisyRewards(robot, 3.0) if make_world == "robot" else cl.CrawlerSim(noise=3.0)
    small = 0.1 if make_world == "robot" else 0.05
    gamma = 0.9 if make_world == "robot" else 0.95
    _, planned = cl.value_iteration(world, gamma)
    result = batch_run(world, seeds=40, steps=1000, alpha=[small, 0.9], gamma=gamma, epsilon=0.1,
                       Q0=planned, track_gait=True)
    share_small, leaves_small = off_best(result, world, small)
    share_large, leaves_large = off_best(result, world, 0.9)
    assert significantly_more(share_large, share_small)
    assert significantly_more(leaves_large, leaves_small)
    assert fraction_best(result, alpha=small) > fraction_best(result, alpha=0.9)


def test_the_noisy_world_is_noisy_in_both_samplers(robot):
    world = NoisyRewards(robot, 3.0)
    world.reset(seed=0)
    rewards = [world.step(cl.Action.DOWN if i % 2 == 0 else cl.Action.UP)[1] for i in range(200)]
    assert 2.0 < np.std(rewards[::2]) < 4.0
    states, actions = np.zeros(2000, int), np.ones(2000, int)  # A0, DOWN: reward 0
    _, batch_rewards, _ = world.sample_batch(states, actions, np.random.default_rng(0))
    assert 2.7 < batch_rewards.std() < 3.3 and abs(batch_rewards.mean()) < 0.3


# --- the lab's settings and the paper's headline -------------------------------------------


def forward_fraction(result, world) -> float:
    """Share of runs whose final greedy gait (from the run's cell) moves forward on ``world``."""
    return float(np.mean([g.reward_per_step > 0 for g in result.greedy_gaits(world)]))


def test_lab_settings_walk_forward_within_300_actions_on_the_noisy_robot(robot):
    # The paper's headline: a forward gait in about 30 s (300 actions). Measured over seeds
    # 0–199: 0.98 (seeds 200–399: 0.97); the paper's α 0.3, γ 0.9, ε 0.1, Q₀ 0 → 0.16.
    s = cl.LAB_SETTINGS
    assert set(s) == {"algorithm", "alpha", "gamma", "epsilon", "initial"}
    noisy = cl.recorded_robot(noise=1.5)
    lab = batch_run(noisy, s["algorithm"], seeds=200, steps=300, alpha=s["alpha"],
                    gamma=s["gamma"], epsilon=s["epsilon"], initial=s["initial"])
    assert forward_fraction(lab, robot) >= 0.95
    paper = batch_run(noisy, seeds=200, steps=300, alpha=0.3, gamma=0.9, epsilon=0.1, initial=0.0)
    assert forward_fraction(paper, robot) <= 0.3


def test_the_simulators_model_as_a_prior_finds_the_robots_best_gait_at_once():
    # benchmarks/bench_transfer.py over 100 seeds of 300 steps: median 1 step with the model
    # prior, against ≥ 300 (most runs never settle) from scratch. Here 20 seeds of 100 steps.
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_transfer.py"
    spec = importlib.util.spec_from_file_location("bench_transfer", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    steps = np.array([bench.run("model, sim prior", seed, steps=100) for seed in range(20)])
    scratch = np.array([bench.run("q, scratch", seed, steps=100) for seed in range(20)])
    assert np.median(steps) <= 30
    assert np.median(scratch) > 30
