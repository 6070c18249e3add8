"""GridWorld's reward noise: Gaussian, seeded, in step() and sample_batch(); the model is unchanged."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.worlds.actions import Action

UP, DOWN, LEFT, RIGHT = Action.UP, Action.DOWN, Action.LEFT, Action.RIGHT


def numbered_world(rows=3, cols=4, **kwargs):
    """Every (cell, action) has a distinct reward 10 * state + action."""
    rewards = (10 * np.arange(rows * cols)[:, None] + np.arange(4)).reshape(rows, cols, 4)
    return cl.GridWorld(rows, cols, rewards.astype(float), **kwargs)


def step_rewards(world, n, seed):
    """``n`` rewards of moving RIGHT then LEFT between A0 and B0, with their table values."""
    world.reset(seed=seed)
    got, table = [], []
    for i in range(n):
        action = RIGHT if i % 2 == 0 else LEFT
        s = world.state
        got.append(world.step(int(action))[1])
        table.append(world.rewards.reshape(-1, 4)[s, action])
    return np.array(got), np.array(table)


def test_step_noise_has_the_tables_mean_and_the_asked_sigma():
    world = numbered_world(reward_noise=2.5)
    got, table = step_rewards(world, 20_000, seed=1)
    residual = got - table
    # The mean of 20 000 draws has a standard error of 2.5 / 141 ≈ 0.018; the sample
    # standard deviation is within about 0.5 % of σ. Seeded: the numbers are fixed.
    assert abs(residual.mean()) < 5 * 2.5 / np.sqrt(len(got))
    assert residual.std() == pytest.approx(2.5, rel=0.03)
    assert np.all(residual != 0.0)


def test_noise_is_seeded_by_reset_like_the_rest_of_the_environment():
    a, _ = step_rewards(numbered_world(reward_noise=1.0, slip=0.2), 200, seed=7)
    b, _ = step_rewards(numbered_world(reward_noise=1.0, slip=0.2), 200, seed=7)
    c, _ = step_rewards(numbered_world(reward_noise=1.0, slip=0.2), 200, seed=8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_impossible_moves_stay_exactly_zero_with_noise():
    world = numbered_world(reward_noise=5.0)
    world.reset(seed=0)
    _, reward, _, _, info = world.step(int(UP))  # A0: the arm cannot go higher
    assert info["invalid_action"] and reward == 0.0


def test_sample_batch_noise_has_the_tables_mean_and_the_asked_sigma():
    world = numbered_world(reward_noise=0.7)
    states = np.repeat(np.arange(world.n_states), 4)
    actions = np.tile(np.arange(4), world.n_states)
    ok = world.valid[states, actions]
    states, actions = states[ok], actions[ok]
    n = 5000
    _, rewards, _ = world.sample_batch(np.repeat(states, n), np.repeat(actions, n),
                                       np.random.default_rng(3))
    rewards = rewards.reshape(-1, n)
    expected = world.rewards.reshape(-1, 4)[states, actions]
    assert np.all(np.abs(rewards.mean(axis=1) - expected) < 5 * 0.7 / np.sqrt(n))
    assert np.all(np.abs(rewards.std(axis=1) / 0.7 - 1) < 0.06)


def test_batch_run_samples_the_noise():
    """All rewards 5: without noise every step earns exactly 5, with σ = 2 the steps
    scatter around 5 with that spread."""
    world = cl.GridWorld(3, 3, np.full((3, 3, 4), 5.0), max_steps=None, reward_noise=2.0)
    noisy = cl.batch_run(world, seeds=40, steps=500, epsilon=0.3)
    assert noisy.rewards.mean() == pytest.approx(5.0, abs=5 * 2.0 / np.sqrt(noisy.rewards.size))
    assert noisy.rewards.std() == pytest.approx(2.0, rel=0.03)
    world.reward_noise = 0.0
    quiet = cl.batch_run(world, seeds=40, steps=500, epsilon=0.3)
    assert np.all(quiet.rewards == 5.0)


def test_noise_zero_draws_nothing_so_runs_are_exactly_as_before():
    """Noise 0 consumes no random numbers: a deterministic world's generator is untouched
    by stepping and by sample_batch, and a slippery world's slips stay where they were."""
    world = numbered_world(reward_noise=0.0)
    world.reset(seed=4)
    before = world.np_random.bit_generator.state
    got, table = step_rewards(world, 50, seed=4)
    assert world.np_random.bit_generator.state == before
    assert np.array_equal(got, table)
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    world.sample_batch(np.array([0, 1]), np.array([int(RIGHT), int(LEFT)]), rng)
    assert rng.bit_generator.state == before
    # A slippery world: with noise 0 it slips exactly as a world made without the argument.
    runs = []
    for kwargs in ({}, {"reward_noise": 0.0}):
        w = numbered_world(slip=0.4, **kwargs)
        w.reset(seed=9)
        runs.append([w.step(int(RIGHT if i % 2 == 0 else DOWN))[0] for i in range(100)])
    assert runs[0] == runs[1]


def test_the_model_and_expected_rewards_ignore_the_noise():
    quiet, noisy = numbered_world(slip=0.2), numbered_world(slip=0.2, reward_noise=3.0)
    assert np.array_equal(quiet.model().rewards, noisy.model().rewards)
    assert np.array_equal(quiet.model().probs, noisy.model().probs)
    assert np.array_equal(quiet.expected_rewards, noisy.expected_rewards)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "1", True, None])
def test_bad_noise_is_a_value_error_naming_it(bad):
    with pytest.raises(ValueError, match="reward_noise"):
        numbered_world(reward_noise=bad)
    world = numbered_world()
    with pytest.raises(ValueError, match="reward_noise"):
        world.reward_noise = bad
    assert world.reward_noise == 0.0
    with pytest.raises(ValueError, match="noise"):
        cl.recorded_robot(noise=bad)


def test_copy_and_json_files_keep_the_noise(tmp_path):
    world = numbered_world(reward_noise=1.5)
    assert world.copy().reward_noise == 1.5
    world.save(tmp_path / "w.json")
    assert cl.GridWorld.load(tmp_path / "w.json").reward_noise == 1.5


def test_recorded_robot_noise_and_seed():
    quiet = cl.recorded_robot()
    assert quiet.reward_noise == 0.0
    a, b = cl.recorded_robot(noise=1.0, seed=3), cl.recorded_robot(noise=1.0, seed=3)
    assert a.reward_noise == 1.0
    assert np.array_equal(a.rewards, quiet.rewards)
    moves = [int(DOWN)] * 3 + [int(RIGHT), int(DOWN), int(LEFT), int(UP)] * 5
    ra = [a.step(m)[1] for m in moves]
    rb = [b.step(m)[1] for m in moves]
    assert ra == rb
    rq = [quiet.step(m)[1] for m in moves]
    assert ra != rq
    with pytest.raises(ValueError, match="seed"):
        cl.recorded_robot(seed=-1)
