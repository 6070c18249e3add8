"""QTable: values, greedy choices, and its versioned .npz file."""

import io
import json
import os

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.learning.qtable import FORMAT, VERSION


@pytest.fixture
def world():
    return cl.GridWorld(3, 4)


@pytest.fixture
def table(world):
    Q = cl.QTable(world, initial=0.5)
    Q.values[...] = np.random.default_rng(0).normal(size=Q.values.shape)
    return Q


def write_npz(path, header, values, valid):
    buffer = io.BytesIO()
    np.savez(buffer, header=np.array(header if isinstance(header, str) else json.dumps(header)),
             values=values, valid=valid)
    path.write_bytes(buffer.getvalue())
    return path


def good_header(**changes):
    return {"format": FORMAT, "version": VERSION, "rows": 3, "cols": 4, "initial": 0.0, **changes}


# --- values -------------------------------------------------------------------------------


def test_new_table_holds_the_initial_value_and_the_possible_moves(world):
    Q = cl.QTable(world, initial=2.0)
    assert Q.values.shape == (12, 4) and np.all(Q.values == 2.0)
    assert np.array_equal(Q.valid, world.valid)
    assert Q[5, 1] == 2.0 and list(Q[5]) == [2.0] * 4


def test_indexing_reads_and_writes_the_array(world):
    Q = cl.QTable(world)
    Q[3, 1] = 7.0
    Q[4] = [1, 2, 3, 4]
    assert Q.values[3, 1] == 7.0 and list(Q.action_values(4)) == [1, 2, 3, 4]


def test_max_value_and_greedy_ignore_impossible_moves(world):
    Q = cl.QTable(world)
    Q[0] = [100.0, -1.0, 100.0, -2.0]  # UP and LEFT are impossible in A0
    assert Q.max_value(0) == -1.0
    assert Q.greedy_actions()[0] == cl.Action.DOWN
    assert Q.masked()[0, 0] == -np.inf


def test_greedy_actions_take_the_lowest_index_on_ties(world):
    assert list(cl.QTable(world).greedy_actions()[:2]) == [cl.Action.DOWN, cl.Action.DOWN]


def test_reset_and_copy(table):
    twin = table.copy()
    table.reset()
    assert np.all(table.values == 0.5) and not np.all(twin.values == 0.5)
    table.reset(initial=3)
    assert table.initial == 3 and np.all(table.values == 3)
    with pytest.raises(ValueError, match="read-only"):
        twin.valid[0, 1] = False  # the world's moves: they change only with the world
    assert table.valid[0, 1] and twin.valid[0, 1]


@pytest.mark.parametrize("bad", [float("nan"), "high", None, float("inf"), True])
def test_initial_must_be_a_finite_number(world, bad):
    with pytest.raises(ValueError, match="initial must be"):
        cl.QTable(world, initial=bad)
    if bad is not None:  # reset(initial=None) keeps the initial value
        with pytest.raises(ValueError, match="initial must be"):
            cl.QTable(world).reset(initial=bad)


# --- files --------------------------------------------------------------------------------


def test_save_and_load_round_trip(tmp_path, table, world):
    path = table.save(tmp_path / "q.npz")
    loaded = cl.QTable.load(path, world)
    assert np.array_equal(loaded.values, table.values)
    assert np.array_equal(loaded.valid, table.valid)
    assert (loaded.rows, loaded.cols, loaded.n_states, loaded.initial) == (3, 4, 12, 0.5)
    assert loaded.max_value(5) == table.max_value(5)
    assert os.listdir(tmp_path) == ["q.npz"]  # no temporary file left behind


def test_the_file_holds_no_pickle(tmp_path, table):
    path = table.save(tmp_path / "q.npz")
    with np.load(path, allow_pickle=False) as data:
        assert set(data.files) == {"header", "values", "valid"}


def test_saving_over_a_file_replaces_it(tmp_path, table, world):
    path = tmp_path / "q.npz"
    cl.QTable(world).save(path)
    table.save(path)
    assert np.array_equal(cl.QTable.load(path).values, table.values)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        cl.QTable.load(tmp_path / "nothing.npz")


def test_truncated_file(tmp_path, table):
    path = table.save(tmp_path / "q.npz")
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    expected = r"not a crawlerlib Q-table file \(save one with Q.save\(path\)\)"
    with pytest.raises(cl.QTableFileError, match=expected):
        cl.QTable.load(path)


@pytest.mark.parametrize("content", [b"", b"\x00" * 10, bytes(range(256)) * 8, b"PK\x03\x04garbage"])
def test_random_bytes(tmp_path, content):
    path = tmp_path / "q.npz"
    path.write_bytes(content)
    with pytest.raises(cl.QTableFileError):
        cl.QTable.load(path)


def test_a_plain_npy_file_is_not_a_table(tmp_path):
    path = tmp_path / "q.npy"
    np.save(path, np.zeros((12, 4)))
    with pytest.raises(cl.QTableFileError):
        cl.QTable.load(path)


@pytest.mark.parametrize("header, message", [
    (good_header(format="something.else"), "not a crawlerlib Q-table file"),
    ([1, 2, 3], "not a crawlerlib Q-table file"),
    ("{not json", "not a crawlerlib Q-table file"),
    (good_header(version=2), "format version 2"),
    (good_header(version="1"), "format version '1'"),
    (good_header(rows=4), "do not match its 4 × 4 grid"),
    (good_header(rows="3"), r"grid of '3' × 4 is not one of 1 to 1000 rows and columns"),
    (good_header(rows=0, cols=0), "grid of 0 × 0 is not one of 1 to 1000"),
    (good_header(rows=True), "grid of True × 4 is not one of"),
    (good_header(rows=1001, cols=1), "grid of 1001 × 1 is not one of"),
    (good_header(initial="zero"), "initial value 'zero' is not a number"),
    (good_header(initial=None), "initial value None is not a number"),
])
def test_bad_headers(tmp_path, header, message):
    path = write_npz(tmp_path / "q.npz", header, np.zeros((12, 4)), np.ones((12, 4), bool))
    with pytest.raises(cl.QTableFileError, match=message):
        cl.QTable.load(path)


def test_missing_array(tmp_path):
    path = tmp_path / "q.npz"
    np.savez(path, header=np.array(json.dumps(good_header())), values=np.zeros((12, 4)))
    with pytest.raises(cl.QTableFileError, match="not a crawlerlib Q-table file"):
        cl.QTable.load(path)


@pytest.mark.parametrize("values, valid", [
    (np.zeros((12, 3)), np.ones((12, 4), bool)),
    (np.zeros((12, 4)), np.ones((11, 4), bool)),
    (np.zeros(48), np.ones((12, 4), bool)),
])
def test_wrong_shapes(tmp_path, values, valid):
    path = write_npz(tmp_path / "q.npz", good_header(), values, valid)
    with pytest.raises(cl.QTableFileError, match="damaged"):
        cl.QTable.load(path)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_values_that_are_not_finite(tmp_path, bad):
    values = np.zeros((12, 4))
    values[3, 2] = bad
    path = write_npz(tmp_path / "q.npz", good_header(), values, np.ones((12, 4), bool))
    with pytest.raises(cl.QTableFileError, match="not finite"):
        cl.QTable.load(path)


def test_loading_a_table_for_another_world_is_a_clear_error(tmp_path, table):
    path = table.save(tmp_path / "q.npz")
    with pytest.raises(cl.QTableFileError, match="for a 3 × 4 world, but this environment is 5 × 5"):
        cl.QTable.load(path, cl.recorded_robot())


def test_file_errors_are_value_errors():
    assert issubclass(cl.QTableFileError, ValueError)


@pytest.mark.parametrize("env", [None, 5, np.zeros((3, 4)), "world"])
def test_a_table_needs_an_environment(env):
    with pytest.raises(ValueError, match=r"env must be an environment with rows, cols and valid moves, "
                                         r"like cl.CrawlerSim\(\); got"):
        cl.QTable(env)


def test_an_empty_table_file_is_refused(tmp_path):
    path = write_npz(tmp_path / "q.npz", good_header(rows=0, cols=4), np.zeros((0, 4)), np.ones((0, 4), bool))
    with pytest.raises(cl.QTableFileError, match="damaged"):
        cl.QTable.load(path)


def test_a_table_for_other_walls_is_refused(tmp_path, table, world):
    path = table.save(tmp_path / "q.npz")
    walled = world.copy()
    walled.set_wall("B1", "RIGHT")
    with pytest.raises(cl.QTableFileError, match="other walls/limits"):
        cl.QTable.load(path, walled)
    assert np.array_equal(cl.QTable.load(path, world).values, table.values)


@pytest.mark.parametrize("content", [b"", b"\x00" * 10, b"PK\x03\x04garbage"])
def test_corrupt_files_never_mention_pickle(tmp_path, content):
    path = tmp_path / "q.npz"
    path.write_bytes(content)
    with pytest.raises(cl.QTableFileError, match="not a crawlerlib Q-table file") as info:
        cl.QTable.load(path)
    assert "pickle" not in str(info.value).lower()


def test_an_object_array_file_never_mentions_pickle(tmp_path):
    path = tmp_path / "q.npz"
    np.savez(path, header=np.array(json.dumps(good_header())), values=np.array([None] * 48, dtype=object),
             valid=np.ones((12, 4), bool))
    with pytest.raises(cl.QTableFileError, match=r"damaged: its values array holds Python objects") as info:
        cl.QTable.load(path)
    assert "pickle" not in str(info.value).lower()
