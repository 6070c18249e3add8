"""Grid-world files: JSON and Teachingbox XML round trips, and broken files refused with a clear message."""

import json

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.worlds.gridworld_files import from_json, from_teachingbox_xml, to_teachingbox_xml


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
    return {"format": "crawlerlib.gridworld", "version": 1, "rows": 1, "cols": 2,
            "cells": {"A0": {"right": 1.0, **cell}}}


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


def test_a_cell_with_every_move_walled_off_must_be_terminal(tmp_path):
    document = _document(walls=["right"])  # A0 of a 1 × 2 grid: its only move is walled off
    with pytest.raises(cl.GridWorldFileError, match="cell A0 is not terminal, but every move"):
        from_json(json.dumps(document))
    document["cells"]["A0"]["terminal"] = True
    world = from_json(json.dumps(document))
    assert world.terminal[0, 0]


def test_the_xml_format_is_checked_for_stuck_cells_too():
    world = cl.GridWorld(1, 2)
    world.set_wall("A0", "RIGHT")  # both sides: neither cell can move
    world.set_terminal("B0")
    text = to_teachingbox_xml(world)
    with pytest.raises(cl.GridWorldFileError, match="cell A0 is not terminal"):
        from_teachingbox_xml(text)
    world.set_terminal("A0")
    assert from_teachingbox_xml(to_teachingbox_xml(world)).terminal.all()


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
