"""Attacks on the Q-table's values and indices (issue 13, items 8 and 13, the QTable part).

A NaN written into a table spreads through every update that reads it, and a
file holding one is refused on load, so the table refuses non-finite writes
and never saves what its loader would refuse. A negative index would wrap
around (``Q[-1]`` is the last state in numpy), so it is refused too.
"""

import numpy as np
import pytest

import crawlerlib as cl


@pytest.fixture
def Q():
    return cl.QTable(cl.GridWorld(3, 4), initial=0.5)  # 12 states


# --- non-finite writes (item 8) ---------------------------------------------------------------


@pytest.mark.parametrize("key", [(3, 1), 3, (slice(None), 2), (np.int64(3), np.int64(1)), ...])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -np.inf, np.float32("nan")])
def test_non_finite_writes_are_refused(Q, key, bad):
    with pytest.raises(ValueError, match="Q-values must be finite numbers"):
        Q[key] = bad
    assert np.all(Q.values == 0.5)


def test_a_row_with_one_nan_is_refused_whole(Q):
    with pytest.raises(ValueError, match=r"finite numbers .* for Q\[3\]"):
        Q[3] = [1.0, 2.0, np.nan, 4.0]
    assert np.all(Q.values[3] == 0.5)


@pytest.mark.parametrize("bad", ["1.5", b"1", True, None, [1, "x", 3, 4], 1 + 2j])
def test_values_that_are_not_numbers_are_refused(Q, bad):
    with pytest.raises(ValueError, match="Q-values must be"):
        Q[3, 1] = bad
    assert Q[3, 1] == 0.5


def test_finite_writes_still_work_as_before(Q):
    Q[3, 1] = 2.0
    Q[4] = [1, 2, 3, 4]
    Q[:, 0] = np.arange(12)
    Q[5, 2] += 0.25
    Q[np.int64(6), 3] = np.float32(1.5)
    assert (Q[3, 1], Q[4, 2], Q[7, 0], Q[5, 2], Q[6, 3]) == (2.0, 3.0, 7.0, 0.75, 1.5)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_table_with_a_nan_written_directly_is_not_saved(tmp_path, Q, bad):
    """Q.values is a public array, so a NaN can get in; save refuses it and keeps the old file."""
    path = Q.save(tmp_path / "q.npz")
    before = path.read_bytes()
    Q.values[7, 2] = bad
    with pytest.raises(ValueError, match=r"cannot be saved: .*state 7, action 2"):
        Q.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.npz"]
    assert np.all(cl.QTable.load(path).values == 0.5)


@pytest.mark.parametrize("change", [
    lambda Q: setattr(Q, "initial", float("nan")),
    lambda Q: setattr(Q, "values", np.zeros((11, 4))),
    lambda Q: setattr(Q, "values", np.full((12, 4), "x")),
    lambda Q: setattr(Q, "rows", 2000),
])
def test_a_table_that_load_would_refuse_is_never_written(tmp_path, Q, change):
    change(Q)
    with pytest.raises(ValueError, match="cannot be saved"):
        Q.save(tmp_path / "q.npz")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("moves", [np.ones((11, 4), bool), np.full((12, 4), 2), np.full((12, 4), "x")])
def test_a_table_refuses_moves_of_another_shape_or_not_flags(Q, moves):
    with pytest.raises(ValueError, match=r"valid must be a \(12, 4\) array of True/False"):
        Q.valid = moves
    assert Q.valid.shape == (12, 4) and Q.valid.dtype == bool


def test_every_table_that_saves_loads(tmp_path):
    rng = np.random.default_rng(0)
    for rows, cols in [(1, 2), (5, 5), (3, 7), (40, 25)]:
        world = cl.GridWorld(rows, cols)
        Q = cl.QTable(world, initial=float(rng.normal()))
        Q.values[...] = rng.normal(0, 1e300, Q.values.shape)
        loaded = cl.QTable.load(Q.save(tmp_path / "q.npz"), world)
        assert np.array_equal(loaded.values, Q.values) and loaded.initial == Q.initial


# --- indices (item 13) ------------------------------------------------------------------------


@pytest.mark.parametrize("key", [-1, (-1, 0), (0, -1), 12, (12, 0), (0, 4), (np.int64(-1), 0),
                                 ([0, -1], [1, 2]), (np.array([3, 12]), 0), (..., -1), (-3, ...)])
def test_indices_out_of_range_are_refused_not_wrapped(Q, key):
    with pytest.raises(IndexError, match="must be (a state number from 0 to 11|an action from 0 to 3)"):
        Q[key]
    with pytest.raises(IndexError):
        Q[key] = 1.0
    assert np.all(Q.values == 0.5)


@pytest.mark.parametrize("method", ["max_value", "action_values"])
@pytest.mark.parametrize("state", [-1, 12])
def test_the_state_methods_refuse_out_of_range_states(Q, method, state):
    with pytest.raises(IndexError, match="state must be a state number from 0 to 11"):
        getattr(Q, method)(state)


def test_ordinary_indexing_still_works(Q):
    Q.values[...] = np.arange(48).reshape(12, 4)
    assert Q[11, 3] == 47 and list(Q[2]) == [8, 9, 10, 11]
    assert list(Q[:, 0][:3]) == [0, 4, 8] and Q[..., 1][1] == 5
    assert list(Q[np.array([0, 11]), np.array([1, 2])]) == [1, 46]
    assert Q[Q.valid].shape == (int(Q.valid.sum()),) and Q[1:3].shape == (2, 4)
    assert Q[np.int64(5), np.uint8(2)] == 22 and Q[-2:].shape == (2, 4)  # slices keep numpy's rules
    assert Q.max_value(np.int64(11)) == max(v for v, ok in zip(Q[11], Q.valid[11]) if ok)
