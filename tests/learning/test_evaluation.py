"""Gaits: the greedy cycle, the exact best gait (against brute force), steps to hold, the tracker."""

import numpy as np
import pytest

import crawlerlib as cl

UP, DOWN, LEFT, RIGHT = cl.Action


def random_world(seed, rows, cols, walls=0, terminals=0):
    rng = np.random.default_rng(seed)
    world = cl.GridWorld(rows, cols, rng.integers(-9, 10, (rows, cols, 4)).astype(float), max_steps=None)
    for _ in range(walls):
        world.set_wall((int(rng.integers(rows)), int(rng.integers(cols))), int(rng.integers(4)))
    for _ in range(terminals):
        world.set_terminal((int(rng.integers(rows)), int(rng.integers(cols))))
    return world


def simple_cycles(world):
    """Every simple cycle of possible moves (none leaving a terminal cell), as (cells, rewards)."""
    n = world.n_states
    terminal = world.terminal.reshape(-1)
    rewards = world.expected_rewards
    edges = {s: [(int(world.successor[s, a]), rewards[s, a]) for a in range(4)
                 if world.valid[s, a] and not terminal[s]] for s in range(n)}
    cycles = []

    def extend(path, gains):
        for nxt, r in edges[path[-1]]:
            if nxt == path[0]:
                cycles.append((list(path), gains + [r]))
            elif nxt > path[0] and nxt not in path:  # each cycle once: from its smallest cell
                extend(path + [nxt], gains + [r])

    for start in range(n):
        extend([start], [])
    return cycles


def brute_force_best(world):
    return max((np.mean(gains) for _, gains in simple_cycles(world)), default=None)


def is_cycle_of(world, cells):
    states = [world.state_index(c) for c in cells]
    for s, nxt in zip(states, states[1:] + states[:1]):
        assert any(world.valid[s, a] and world.successor[s, a] == nxt for a in range(4))
    return len(set(states)) == len(states)


# --- best gait ----------------------------------------------------------------------------


@pytest.mark.parametrize("rows, cols", [(1, 2), (2, 2), (2, 3), (3, 3), (1, 5), (3, 4)])
@pytest.mark.parametrize("seed", range(12))
def test_best_gait_is_the_maximum_mean_cycle(rows, cols, seed):
    world = random_world(seed, rows, cols, walls=seed % 4, terminals=seed % 3 == 2)
    expected = brute_force_best(world)
    gait = cl.best_gait(world)
    if expected is None:
        assert gait.cells == [] and gait.reward_per_step == 0.0
        return
    assert gait.reward_per_step == pytest.approx(expected, abs=1e-9)
    assert is_cycle_of(world, gait.cells)
    states = [world.state_index(c) for c in gait.cells]
    gains = [world.expected_rewards[s, a] for s, nxt in zip(states, states[1:] + states[:1])
             for a in range(4) if world.valid[s, a] and world.successor[s, a] == nxt]
    assert np.mean(gains) == pytest.approx(gait.reward_per_step)


def test_the_recorded_robot_s_best_gait():
    gait = cl.best_gait(cl.recorded_robot())
    assert gait.cells == ["A3", "B3", "B4", "A4"]
    assert gait.reward_per_step == 5.75
    assert str(gait) == "A3 → B3 → B4 → A4 → A3: 5.75 per step"
    assert gait.reward_per_step == pytest.approx(brute_force_best(cl.recorded_robot()))


def test_best_gait_of_a_world_without_cycles():
    assert cl.best_gait(cl.GridWorld(1, 2, terminals=["A0", "B0"])) == cl.Gait([], 0.0)
    assert cl.best_gait(cl.GridWorld(1, 2, terminals=["B0"])) == cl.Gait([], 0.0)  # A0 → B0 ends
    assert cl.best_gait(cl.GridWorld(2, 2, terminals=["B0", "A1"])) == cl.Gait([], 0.0)
    assert str(cl.Gait([], 0.0)).startswith("(no cycle)")


# --- greedy cycle -------------------------------------------------------------------------


def test_greedy_cycle_follows_the_greedy_policy_from_the_given_cell():
    world = cl.recorded_robot()
    _, Q = cl.value_iteration(world, 0.9)
    assert cl.greedy_cycle(Q, world, start="E0").cells == ["A3", "B3", "B4", "A4"]
    table = cl.QTable(world)
    table.values[...] = np.where(np.isfinite(Q), Q, 0.0)
    assert cl.greedy_cycle(table, world, start="A0").reward_per_step == 5.75


def test_greedy_cycle_starts_where_the_robot_is_by_default():
    world = cl.GridWorld(1, 4, max_steps=None)
    world.set_reward("A0", RIGHT, 2)
    world.set_reward("B0", LEFT, 2)
    world.set_reward("C0", RIGHT, 1)
    world.set_reward("D0", LEFT, 1)
    Q = np.zeros((4, 4))
    Q[0, RIGHT] = Q[1, LEFT] = Q[2, RIGHT] = Q[3, LEFT] = 1.0
    world.reset(options={"start": "D0"})
    assert cl.greedy_cycle(Q, world).cells == ["C0", "D0"]
    assert cl.greedy_cycle(Q, world, start="A0") == cl.Gait(["A0", "B0"], 2.0)


def test_greedy_cycle_into_a_terminal_cell_returns_the_path():
    world = cl.GridWorld(1, 3, terminals=["C0"], max_steps=None)
    world.set_reward("A0", RIGHT, 1)
    world.set_reward("B0", RIGHT, 3)
    Q = np.zeros((3, 4))
    Q[:, RIGHT] = 1.0
    assert cl.greedy_cycle(Q, world, start="A0") == cl.Gait(["A0", "B0"], 2.0)


def test_greedy_cycle_ignores_values_of_impossible_moves():
    world = cl.GridWorld(2, 2, max_steps=None)
    Q = np.zeros((4, 4))
    Q[:, UP] = 100.0  # impossible in row 0
    Q[0, RIGHT] = 1.0  # A0 → B0, then B0 ↔ B1 (UP is possible in B1)
    assert cl.greedy_cycle(Q, world, start="A0").cells == ["B0", "B1"]


def test_greedy_cycle_prints_cycles_from_their_leftmost_then_topmost_cell():
    world = cl.GridWorld(2, 2, max_steps=None)
    Q = np.zeros((4, 4))
    Q[1, DOWN] = Q[3, LEFT] = Q[2, UP] = Q[0, RIGHT] = 1.0  # B0 → B1 → A1 → A0 → B0
    assert cl.greedy_cycle(Q, world, start="B1").cells == ["A0", "B0", "B1", "A1"]


# --- steps to hold and the tracker ----------------------------------------------------------


@pytest.mark.parametrize("series, expected", [
    ([0, 0, 5, 5], 3), ([5, 5], 1), ([5, 0], None), ([], None), ([0, 5, 0, 5, 5], 4), ([6, 7], 1),
    ([4.999999999999, 5], 1),
])
def test_steps_to_hold(series, expected):
    assert cl.steps_to_hold(series, 5.0) == expected


def test_gait_tracker_records_one_value_per_step_and_finds_when_the_best_gait_held():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.2, seed=1))
    agent.add_observer(cl.QLearning(Q, alpha=1.0, gamma=0.9))
    experiment = cl.Experiment(agent, world, steps=3000, seed=1)
    tracker = cl.GaitTracker(Q, world)
    experiment.add_step_observer(tracker)
    history = experiment.run()
    assert len(tracker.series) == 3000
    assert tracker.best.reward_per_step == 5.75
    held = tracker.steps_to_best()
    assert held == cl.steps_to_hold(tracker.series, 5.75)
    final = cl.greedy_cycle(Q, world, start=history.next_state[-1]).reward_per_step
    assert tracker.series[-1] == final
    assert (held is not None) == (final == 5.75)
