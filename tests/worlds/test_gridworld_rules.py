"""GridWorld keeps its rules inside: walls change through methods that keep the moves right,
settings are checked on every assignment, worlds are built from arrays in one checked step."""

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.worlds.actions import Action

UP, DOWN, LEFT, RIGHT = Action.UP, Action.DOWN, Action.LEFT, Action.RIGHT


def _moves(world):
    """The moves a fresh world with the same walls would allow (the rule, computed anew)."""
    return cl.GridWorld(world.rows, world.cols, walls=world.walls.copy()).valid


def test_neighbour_is_the_cell_a_move_leads_to_or_none_at_the_border():
    world = cl.GridWorld(3, 4)
    assert world.neighbour("B1", RIGHT) == (1, 2) and world.neighbour((1, 1), UP) == (0, 1)
    assert world.neighbour("A0", UP) is None and world.neighbour("D2", RIGHT) is None
    world.set_wall("B1", RIGHT)
    assert world.neighbour("B1", RIGHT) == (1, 2)  # walls aside: the editor's wall boxes need it
    with pytest.raises(ValueError, match="action must be one of"):
        world.neighbour("B1", 4)


def test_set_walls_replaces_every_wall_and_the_moves_follow():
    world = cl.GridWorld(2, 3)
    walls = np.zeros((2, 3, 4), dtype=bool)
    walls[0, 0, RIGHT] = True  # one side only, as a file may hold it
    world.set_walls(walls)
    assert not world.valid[0, RIGHT] and world.valid[1, LEFT]
    assert np.array_equal(world.valid, _moves(world))
    world.set_walls(np.ones((2, 3, 4), dtype=bool))
    assert not world.valid.any() and world.dead_end.all() and world.ends().all()


@pytest.mark.parametrize("walls, message", [
    (np.zeros((3, 2, 4), dtype=bool), r"walls must have shape \(2, 3, 4\)"),
    (np.full((2, 3, 4), 0.5), "walls must hold True/False"),
])
def test_set_walls_refuses_a_wrong_array_and_keeps_the_old_walls(walls, message):
    world = cl.GridWorld(2, 3)
    world.set_wall("A0", RIGHT)
    with pytest.raises(ValueError, match=message):
        world.set_walls(walls)
    assert world.walls[0, 0, RIGHT] and not world.valid[0, RIGHT]


def test_resized_keeps_what_fits_and_its_moves_match_its_walls():
    world = cl.GridWorld(3, 3, np.arange(36.0).reshape(3, 3, 4), terminals=["C2"], start="C2",
                         slip=0.2, max_steps=9, reward_noise=0.5)
    world.set_wall("A0", DOWN)
    world.set_wall("B1", RIGHT)  # on the new border's other side after the cut
    small = world.resized(2, 2)
    assert (small.rows, small.cols, small.start) == (2, 2, (1, 1))
    assert np.array_equal(small.rewards, world.rewards[:2, :2])
    assert small.walls[0, 0, DOWN] and small.walls[1, 0, UP] and small.walls[1, 1, RIGHT]
    assert not small.terminal.any()  # C2 was cut off
    assert np.array_equal(small.valid, _moves(small)) and not small.valid[0, DOWN]
    assert (small.slip, small.max_steps, small.reward_noise) == (0.2, 9, 0.5)
    big = small.resized(4, 5)
    assert big.rewards.shape == (4, 5, 4) and not big.rewards[2:].any() and not big.walls[:, 2:].any()
    assert np.array_equal(big.valid, _moves(big)) and world.rows == 3  # the old world is untouched
    with pytest.raises(ValueError, match="rows must be"):
        world.resized(0, 3)


def test_from_arrays_builds_the_world_the_arrays_describe():
    rewards = np.arange(24.0).reshape(2, 3, 4)
    walls = np.zeros((2, 3, 4), dtype=bool)
    walls[1, 1, UP] = True
    terminal = np.array([[False, False, True], [False, False, False]])
    world = cl.GridWorld.from_arrays(rewards, walls, terminal, start="B1", slip=0.1, max_steps=None)
    assert (world.rows, world.cols, world.start, world.slip, world.max_steps) == (2, 3, (1, 1), 0.1, None)
    assert np.array_equal(world.rewards, rewards) and world.terminal[0, 2] and world.terminal.sum() == 1
    assert not world.valid[4, UP] and world.valid[1, DOWN]  # one side only
    rewards[0, 0, 0] = 99
    walls[...] = True
    assert world.rewards[0, 0, 0] == 0 and world.valid.any()  # the world holds copies


@pytest.mark.parametrize("arrays, message", [
    ((np.zeros((2, 3)),), r"rewards must be an array of shape \(rows, cols, 4\)"),
    ((np.zeros((2, 3, 5)),), r"rewards must be an array of shape \(rows, cols, 4\)"),
    ((np.zeros((2, 3, 4)), None, np.zeros((3, 2), dtype=bool)), r"terminal must be .* \(2, 3\)"),
    ((np.zeros((2, 3, 4)), None, np.full((2, 3), 2)), "terminal must be a True/False array"),
    ((np.full((2, 3, 4), np.nan),), "rewards must be finite"),
    ((np.zeros((2, 3, 4)), np.zeros((2, 3, 3), dtype=bool)), r"walls must have shape \(2, 3, 4\)"),
])
def test_from_arrays_names_the_wrong_array(arrays, message):
    with pytest.raises(ValueError, match=message):
        cl.GridWorld.from_arrays(*arrays)


@pytest.mark.parametrize("name, value, message", [
    ("slip", 1.5, "slip must be"), ("slip", "0.1", "slip must be"),
    ("max_steps", 0, "max_steps must be"), ("max_steps", 2.5, "max_steps must be"),
    ("start", "Z9", "Z9"), ("start", (5, 0), "outside the 3 × 3 grid"),
    ("reward_noise", -1, "reward_noise must be"),
])
def test_settings_are_checked_on_every_assignment_too(name, value, message):
    world = cl.GridWorld(3, 3, start="B1", slip=0.1, max_steps=10)
    with pytest.raises(ValueError, match=message):
        setattr(world, name, value)
    assert (world.start, world.slip, world.max_steps, world.reward_noise) == ((1, 1), 0.1, 10, 0.0)


def test_start_takes_a_label_and_stays_a_row_and_column():
    world = cl.GridWorld(3, 3)
    world.start = "C1"
    assert world.start == (1, 2) and world.reset()[0] == 5
    world.max_steps = None
    assert world.max_steps is None


@pytest.mark.parametrize("name", ["walls", "valid", "successor", "dead_end"])
def test_the_moves_derived_from_the_walls_cannot_be_written_apart_from_them(name):
    world = cl.GridWorld(2, 2)
    with pytest.raises(ValueError, match="read-only"):
        getattr(world, name)[0] = 0
    world.set_wall("A0", RIGHT)  # the walls' methods still derive them anew
    assert not world.valid[0, RIGHT] and world.successor[0, RIGHT] == 0


def test_only_the_reward_editor_still_calls_the_private_move_helpers():
    """``_update_moves`` and ``_neighbour`` are the worlds' own; the editor's calls are the last
    (its replacements are ``world.resized`` and ``world.neighbour``)."""
    import ast
    from pathlib import Path

    package = Path(cl.__file__).parent
    callers = set()
    for path in package.rglob("*.py"):
        if path.parent.name == "worlds" and path.stem in ("grid_env", "gridworld"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in ("_update_moves", "_neighbour"):
                callers.add(path.relative_to(package).as_posix())
    assert not callers


@pytest.mark.parametrize("name", ["w.json", "w.gridworld"])
def test_the_class_methods_and_the_functions_write_and_read_the_same_files(tmp_path, name):
    world = cl.GridWorld(2, 3, np.arange(24.0).reshape(2, 3, 4), terminals=["B1"], slip=0.3)
    world.set_wall("A0", RIGHT)
    first = world.save(tmp_path / ("a" + name))
    second = cl.save_gridworld(world, tmp_path / ("b" + name))
    assert first.read_bytes() == second.read_bytes()
    for loaded in (cl.GridWorld.load(first), cl.load_gridworld(second)):
        assert np.array_equal(loaded.rewards, world.rewards) and np.array_equal(loaded.valid, world.valid)
        assert loaded.terminal[1, 1] and loaded.slip == 0.3


def test_a_setting_the_world_refuses_is_a_file_error_naming_the_file(tmp_path):
    path = cl.GridWorld(2, 2).save(tmp_path / "w.json")
    path.write_text(path.read_text().replace('"slip": 0.0', '"slip": 5'))
    for load in (cl.GridWorld.load, cl.load_gridworld):
        with pytest.raises(cl.GridWorldFileError, match=r"w\.json: slip must be"):
            load(path)
