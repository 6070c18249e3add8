"""Grid-world files: JSON and Teachingbox XML round trips, and broken files refused with a clear message."""

import json

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.worlds.gridworld_files import from_json, to_teachingbox_xml


def _world():
    world = cl.GridWorld(2, 3, np.arange(24, dtype=float).reshape(2, 3, 4), terminals=["C1"],
                         start="B0", max_steps=50)
    world.set_wall("A0", "RIGHT")
    return world


def _same(a, b):
    assert (a.rows, a.cols) == (b.rows, b.cols)
    assert np.array_equal(a.rewards, b.rewards) and np.array_equal(a.walls, b.walls)
    assert np.array_equal(a.terminal, b.terminal) and np.array_equal(a.valid, b.valid)


@pytest.mark.parametrize("name", ["w.json", "w.gridworld"])
def test_round_trip(tmp_path, name):
    world = _world()
    cl.save_gridworld(world, tmp_path / name)
    loaded = cl.load_gridworld(tmp_path / name)
    _same(loaded, world)
    if name.endswith(".json"):  # the Teachingbox format holds no start cell or episode limit
        assert (loaded.start, loaded.max_steps) == (world.start, world.max_steps)


def _document(**cell):
    """A 1 × 2 world listing both cells with all four rewards; ``cell`` changes A0."""
    zero = {"up": 0.0, "down": 0.0, "left": 0.0, "right": 0.0}
    return {"format": "crawlerlib.gridworld", "version": 1, "rows": 1, "cols": 2,
            "cells": {"A0": {**zero, "right": 1.0, **cell}, "B0": dict(zero)}}


@pytest.mark.parametrize("name", ["w.json", "w.gridworld"])
def test_round_trip_keeps_start_slip_max_steps_and_noise(tmp_path, name):
    world = cl.GridWorld(2, 3, np.arange(24, dtype=float).reshape(2, 3, 4), start="C1", slip=0.25,
                         max_steps=None, reward_noise=1.5)
    loaded = cl.load_gridworld(cl.save_gridworld(world, tmp_path / name))
    _same(loaded, world)
    assert (loaded.start, loaded.slip, loaded.max_steps, loaded.reward_noise) == ((1, 2), 0.25, None, 1.5)


def test_a_default_world_s_teachingbox_file_has_only_the_teachingbox_attributes():
    text = to_teachingbox_xml(cl.GridWorld(2, 2))
    assert '<GridWorld cols="2" rows="2">' in text
    text = to_teachingbox_xml(cl.GridWorld(2, 2, start="B1", slip=0.5, max_steps=7, reward_noise=2.0))
    assert '<GridWorld cols="2" rows="2" start="B1" slip="0.5" maxSteps="7" rewardNoise="2.0">' in text


@pytest.mark.parametrize("terminal", ["no", "false", 0, 1, None, [True]])
def test_terminal_must_be_a_json_boolean(terminal):
    with pytest.raises(cl.GridWorldFileError, match=r'cell A0: "terminal" must be true or false'):
        from_json(json.dumps(_document(terminal=terminal)))


def test_terminal_true_and_false_load():
    assert from_json(json.dumps(_document(terminal=True))).terminal[0, 0]
    assert not from_json(json.dumps(_document(terminal=False))).terminal[0, 0]


@pytest.mark.parametrize("walls", [5, "left", {"left": True}, None])
def test_walls_must_be_a_list_of_sides(walls):
    with pytest.raises(cl.GridWorldFileError, match=r'cell A0: "walls" must be a list of sides'):
        from_json(json.dumps(_document(walls=walls)))


def test_a_wall_side_must_be_a_side_name():
    with pytest.raises(cl.GridWorldFileError, match="wall side must be one of"):
        from_json(json.dumps(_document(walls=["sideways"])))


def test_a_binary_file_is_a_grid_world_file_error(tmp_path):
    path = tmp_path / "w.json"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(cl.GridWorldFileError, match=r"w.json: not a text file"):
        cl.load_gridworld(path)


def test_a_world_with_a_walled_off_cell_saves_and_loads_as_a_dead_end(tmp_path):
    """Issue 13 item 7: one rule for building and loading -- such a cell is allowed everywhere,
    a dead end that ends an episode, whose value is 0."""
    world = cl.GridWorld(3, 3, np.ones((3, 3, 4)), max_steps=None)
    for action in cl.Action:
        world.set_wall("B1", action)
    assert world.dead_end[world.state_index("B1")] and not world.terminal[1, 1]
    for name in ("w.json", "w.gridworld"):
        loaded = cl.load_gridworld(cl.save_gridworld(world, tmp_path / name))
        _same(loaded, world)
        assert loaded.dead_end[4] and loaded.ends()[4] and not loaded.terminal[1, 1]


def test_a_dead_end_ends_an_episode_and_is_worth_zero():
    world = cl.GridWorld(1, 3, np.ones((1, 3, 4)), max_steps=None)
    for action in cl.Action:  # one-sided: B0 can still enter C0, C0 cannot leave
        world.set_wall("C0", action, both_sides=False)
    world.reset(seed=0, options={"start": "B0"})
    assert world.step(int(cl.Action.RIGHT))[2] is True
    V, Q = cl.value_iteration(world, gamma=0.9)
    assert V[2] == 0.0 and Q[1, cl.Action.RIGHT] == pytest.approx(1.0)  # 1 + γ · 0
    model = world.model()
    assert model.terminal[2] and not model.terminal[1]
    _, _, terminated = world.sample_batch(np.array([1]), np.array([int(cl.Action.RIGHT)]),
                                          np.random.default_rng(0))
    assert terminated.tolist() == [True]
    result = cl.batch_run(world, seeds=5, steps=200, epsilon=0.5)  # no NaN from the dead end
    assert np.isfinite(result.Q).all()


def test_batch_run_refuses_a_dead_end_start():
    world = cl.GridWorld(1, 2)
    world.set_wall("A0", "RIGHT")
    with pytest.raises(ValueError, match="start cell A0 has every move walled off"):
        cl.batch_run(world, seeds=2, steps=5)


@pytest.mark.parametrize("bad, message", [(0, "max_steps must be at least 1, got 0"),
                                          ("x", "max_steps must be a whole number, got 'x'"),
                                          (2.5, "max_steps must be a whole number")])
def test_recorded_robot_checks_max_steps(bad, message):
    with pytest.raises(ValueError, match=message):
        cl.recorded_robot(max_steps=bad)


def test_recorded_robot_max_steps_limits_episodes():
    assert cl.recorded_robot().max_steps is None
    world = cl.recorded_robot(max_steps=3)
    world.reset(seed=0)
    ends = [world.step(cl.Action.DOWN)[3] for _ in range(3)]
    assert ends == [False, False, True]
