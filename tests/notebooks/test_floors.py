"""changing_floors (Q-learning over seeds while the floor changes) and lesson 03's settings check."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.lessons import checks, floor_check
from crawlerlib.lessons.floors import changing_floors, floor_table


def corridor(reward_right):
    world = cl.GridWorld(1, 2, max_steps=None)
    world.set_reward("A0", "RIGHT", reward_right)
    world.set_reward("B0", "LEFT", 0.0)
    return world


def test_the_floor_changes_after_the_given_steps():
    runs = changing_floors([corridor(1.0), corridor(-1.0)], steps_per_floor=10, alpha=0.5,
                           epsilon=0.0, seeds=3)
    # A0 RIGHT, B0 LEFT, ... : every other step earns the floor's A0 reward
    assert np.allclose(runs.rewards[:, :10:2], 1.0) and np.allclose(runs.rewards[:, 10::2], -1.0)
    assert np.allclose(runs.rewards[:, 1::2], 0.0)
    assert runs.rewards.shape == (3, 20) and len(runs.final_gaits()) == 3


def test_settings_are_combined_and_seeded():
    floors = [cl.recorded_robot(), cl.recorded_robot(slip=0.0)]
    a = changing_floors(floors, steps_per_floor=50, alpha=[0.1, 0.9], epsilon=[0.0, 0.2], noise=1.5, seeds=4)
    b = changing_floors(floors, steps_per_floor=50, alpha=[0.1, 0.9], epsilon=[0.0, 0.2], noise=1.5, seeds=4)
    assert np.array_equal(a.rewards, b.rewards) and len(a.rewards) == 16
    assert sorted(set(zip(a.alpha.tolist(), a.epsilon.tolist()))) == [(0.1, 0.0), (0.1, 0.2), (0.9, 0.0),
                                                                      (0.9, 0.2)]
    assert np.isclose(a.mean_reward(0.1, 0.0), a.rewards[(a.alpha == 0.1) & (a.epsilon == 0.0)].mean())
    text = floor_table(a, block=25, frozen=[1.0, 2.0], best=3.0)
    assert "frozen" in text and "beats frozen from" in text and len(text.splitlines()) == 8


def test_a_learner_on_a_changed_floor_finds_its_new_best_gait():
    robot = cl.recorded_robot()
    moved = robot.copy()
    moved.rewards[...] = np.where(robot.rewards > 0, 0.5 * robot.rewards, 1.5 * robot.rewards)
    runs = changing_floors([robot, moved], steps_per_floor=3000, alpha=0.5, epsilon=0.2, noise=0.0, seeds=20)
    best = cl.best_gait(moved).reward_per_step
    assert np.mean([g.reward_per_step >= best - 1e-9 for g in runs.final_gaits()]) >= 0.5


@pytest.mark.parametrize("kwargs, words", [
    (dict(alpha=1.5), "alpha must be"), (dict(epsilon=-0.1), "epsilon must be"),
    (dict(seeds=0), "seeds must be"), (dict(steps_per_floor=0), "steps_per_floor must be"),
])
def test_bad_settings_are_refused_by_name(kwargs, words):
    with pytest.raises(ValueError, match=words):
        changing_floors([corridor(1.0)], **kwargs)


def test_floors_must_share_their_cells():
    with pytest.raises(ValueError, match="same cells"):
        changing_floors([corridor(1.0), cl.GridWorld(2, 2)])


# --- the settings check --------------------------------------------------------------------


@pytest.fixture(scope="module")
def grid():
    runs, frozen = floor_check.floor_experiment(list(floor_check.ALPHAS), list(floor_check.EPSILONS))
    return {(a, e): runs.mean_reward(a, e) for a in floor_check.ALPHAS for e in floor_check.EPSILONS}


def test_the_best_setting_of_the_grid_passes(capsys, grid):
    a, e = max(grid, key=grid.get)
    assert floor_check.check_floor_settings(a, e)
    assert capsys.readouterr().out.startswith(checks.PASS)


def test_a_poor_setting_fails_with_a_direction_and_no_answer(capsys, grid):
    a, e = min(grid, key=grid.get)
    assert not floor_check.check_floor_settings(a, e)
    out = capsys.readouterr().out
    assert out.startswith(checks.FAIL) and "hint:" in out and ("α" in out or "exploring" in out)
    best = max(grid, key=grid.get)
    assert f"alpha={best[0]}" not in out and "expected" not in out


def test_stub_and_nonsense(capsys):
    assert not floor_check.check_floor_settings(..., ...)
    assert "not done yet" in capsys.readouterr().out
    assert not floor_check.check_floor_settings(0.0, 0.1)
    assert "never learns" in capsys.readouterr().out


def test_its_vdbe_is_the_library_s_vdbe():
    """Where every cell has one possible move, exploring changes nothing: ε(s) must match cl.VDBE."""
    world = cl.GridWorld(1, 2, max_steps=None)
    world.set_reward("A0", "RIGHT", -1.0)
    world.set_reward("B0", "LEFT", 3.0)
    runs = changing_floors([world], steps_per_floor=30, alpha=0.5, gamma=0.9, epsilon=1.0, sigma=0.7, seeds=2)
    Q = cl.QTable(world)
    vdbe = cl.VDBE(Q, sigma=0.7, epsilon=1.0, seed=0)
    agent = cl.Agent(vdbe)
    agent.add_observer(cl.QLearning(Q, alpha=0.5, gamma=0.9))
    agent.add_observer(vdbe)
    cl.Experiment(agent, world, steps=30, seed=0).run()
    assert np.allclose(runs.epsilons, vdbe.epsilons) and np.allclose(runs.Q[0], Q.values)


def test_its_softmax_draws_by_value_and_only_possible_moves():
    world = cl.GridWorld(1, 3, max_steps=None)
    for cell, move, reward in (("A0", "RIGHT", 1.0), ("B0", "RIGHT", 2.0), ("B0", "LEFT", -3.0),
                               ("C0", "LEFT", -1.0)):
        world.set_reward(cell, move, reward)
    Q0 = np.zeros((3, 4))
    Q0[1] = [50.0, 50.0, 0.0, 1.0]            # UP and DOWN are impossible in B0, however good they look
    runs = changing_floors([world], steps_per_floor=400, alpha=0.0, temperature=1.0, seeds=50, Q0=Q0)
    r = runs.rewards
    assert set(np.unique(r)) <= {1.0, 2.0, -3.0, -1.0}     # never an impossible move (reward 0)
    share_right = (r == 2.0).sum() / ((r == 2.0).sum() + (r == -3.0).sum())
    assert abs(share_right - np.e / (1 + np.e)) < 0.02


def test_vdbe_and_softmax_settings_are_combined_and_kept():
    floors = [cl.recorded_robot(noise=1.5)]
    runs = changing_floors(floors, steps_per_floor=20, epsilon=1.0, sigma=[0.1, 1.0], seeds=3)
    assert sorted(set(runs.sigma.tolist())) == [0.1, 1.0] and np.isnan(runs.temperature).all()
    runs = changing_floors(floors, steps_per_floor=20, temperature=[1.0, 10.0], seeds=3)
    assert sorted(set(runs.temperature.tolist())) == [1.0, 10.0] and np.isnan(runs.sigma).all()
    with pytest.raises(ValueError, match="not both"):
        changing_floors(floors, sigma=1.0, temperature=1.0)
