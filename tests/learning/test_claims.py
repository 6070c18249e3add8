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
    for world in (robot, sim):
        best = cl.best_gait(world).reward_per_step
        _, near = cl.value_iteration(world, 0.5)
        _, far = cl.value_iteration(world, 0.9)
        for start in range(25):
            assert cl.greedy_cycle(near, world, start=start).reward_per_step < best
            assert cl.greedy_cycle(far, world, start=start).reward_per_step == best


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
    # A setting robust to the simulator's calibration: α = 1, ε = 0.6, 3000 steps. Measured
    # γ = 0.9 → 0.99 and γ = 0.5 → 0 (CrawlerSim of commit 32f3da8, best gait 6.83 per step,
    # where lesson 03's ε = 0.2 from Q = 0 found it in 0 of 200 runs in 2000 steps); with the
    # recalibrated simulator of 12:28 (best gait 5.00) lesson 03's settings give 0.87 vs 0.
    result = batch_run(sim, seeds=40, steps=3000, alpha=1.0, gamma=[0.5, 0.9], epsilon=0.6)
    assert fraction_best(result, gamma=0.5) == 0.0
    assert fraction_best(result, gamma=0.9) >= 0.85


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
    # measured at 3000 steps, α = 1: ε = 0 → 0, ε = 0.4 → 0.71, ε = 0.6 → 0.99 (commit 32f3da8)
    result = batch_run(sim, seeds=40, steps=3000, alpha=1.0, gamma=0.9, epsilon=[0.0, 0.6])
    best = cl.best_gait(sim).reward_per_step
    assert all(g.reward_per_step < best for g in result.select(epsilon=0.0).greedy_gaits())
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
    # measured, share of steps off the best gait: robot α = 0.1 → 0.05, α = 0.9 → 0.57;
    # simulator (lesson 03) α = 0.05 → 0.45, α = 0.9 → 0.82
    world = NoisyRewards(robot, 3.0) if make_world == "robot" else cl.CrawlerSim(noise=3.0)
    small = 0.1 if make_world == "robot" else 0.05
    _, planned = cl.value_iteration(world, 0.9)
    result = batch_run(world, seeds=40, steps=1000, alpha=[small, 0.9], gamma=0.9, epsilon=0.1,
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
