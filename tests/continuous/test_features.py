"""Feature maps: tile coding (CMAC, with hashing) and radial basis functions."""

import numpy as np
import pytest

from crawlerlib.continuous.features import RBFFeatures, TileCoder

LOW, HIGH = [-1.2, -0.07], [0.5, 0.07]


def random_states(n, low=LOW, high=HIGH, seed=0):
    return np.random.default_rng(seed).uniform(low, high, size=(n, len(low)))


def test_every_point_activates_exactly_one_tile_per_tiling():
    coder = TileCoder(LOW, HIGH, tilings=8, tiles=8)
    assert coder.n_features == 8 * 9 * 9
    states = np.vstack([random_states(500), [LOW, HIGH, [LOW[0], HIGH[1]]]])
    indices, values = coder.active(states)
    assert indices.shape == values.shape == (len(states), 8) and np.all(values == 1)
    for row in indices:
        assert len(set(row)) == 8
        # Tiling t owns the feature numbers t*81 ... t*81 + 80: one tile from each.
        assert list(row // 81) == list(range(8))
    dense = coder.transform(states)
    assert dense.shape == (len(states), 648) and np.all(dense.sum(axis=1) == 8)


def test_one_state_and_many_give_the_same_tiles():
    coder = TileCoder(LOW, HIGH, tilings=4, tiles=[5, 7])
    states = random_states(20)
    many, _ = coder.active(states)
    assert all(np.array_equal(coder.active(s)[0], row) for s, row in zip(states, many))


def test_near_states_share_tiles_and_far_states_do_not():
    coder = TileCoder(LOW, HIGH, tilings=8, tiles=8)

    def shared(a, b):
        return len(set(coder.active(a)[0]) & set(coder.active(b)[0]))

    assert shared([-0.5, 0.0], [-0.5, 0.0]) == 8
    assert 4 <= shared([-0.5, 0.0], [-0.45, 0.0]) < 8  # a quarter of a tile apart
    assert shared([-0.5, 0.0], [0.3, 0.05]) == 0


def test_the_tilings_are_offset_by_fractions_of_a_tile():
    coder = TileCoder(LOW, HIGH, tilings=8, tiles=8)
    # Asymmetric offsets 1, 3: tiling t moves (t/8, 3t/8 mod 1) of a tile.
    assert coder.offsets[:, 0] == pytest.approx(np.arange(8) / 8)
    assert coder.offsets[:, 1] == pytest.approx((3 * np.arange(8) % 8) / 8)
    assert len({tuple(o) for o in coder.offsets}) == 8


def test_states_outside_the_range_use_the_border():
    coder = TileCoder(LOW, HIGH, tilings=8, tiles=8)
    assert np.array_equal(coder.active([-5.0, 1.0])[0], coder.active([-1.2, 0.07])[0])


def test_edges_and_tile_boxes_describe_the_drawn_tiles():
    coder = TileCoder([0.0, 0.0], [1.0, 2.0], tilings=4, tiles=4)
    assert coder.edges(0, 0) == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])
    # Tiling 1 is shifted by a quarter of a tile (0.0625) towards low.
    assert coder.edges(1, 0) == pytest.approx([0, 0.1875, 0.4375, 0.6875, 0.9375, 1.0])
    for state in random_states(50, [0, 0], [1, 2]):
        for t in range(4):
            lower, upper = coder.tile_box(state, t)
            assert np.all(lower <= state) and np.all(state <= upper)
            assert np.all(upper - lower <= coder.tile_width + 1e-12)


def test_hashing_keeps_large_spaces_small():
    coder = TileCoder([0] * 6, [1] * 6, tilings=16, tiles=10, size=4096)
    assert coder.hashed and coder.n_features == 4096
    indices, _ = coder.active(random_states(300, [0] * 6, [1] * 6))
    assert indices.min() >= 0 and indices.max() < 4096
    distinct = np.mean([len(set(row)) for row in indices])
    assert distinct > 15.9  # collisions inside one state are rare
    # The hash does not change between runs (Python's hash() would).
    again = TileCoder([0] * 6, [1] * 6, tilings=16, tiles=10, size=4096)
    assert np.array_equal(again.active([0.5] * 6)[0], coder.active([0.5] * 6)[0])
    # A size larger than the grid needs no hashing.
    assert not TileCoder(LOW, HIGH, tilings=8, tiles=8, size=4096).hashed


def test_rbf_rows_sum_to_one_when_normalized():
    rbf = RBFFeatures.grid(LOW, HIGH, points=[9, 7])
    assert rbf.n_features == 63 and rbf.dims == 2
    features = rbf.transform(random_states(200))
    assert features.shape == (200, 63) and features.sum(axis=1) == pytest.approx(np.ones(200))
    # Far outside every centre: still a proper average, not 0/0.
    assert rbf.transform([100.0, 100.0]).sum() == pytest.approx(1.0)


def test_unnormalized_rbf_is_a_gaussian_bump():
    rbf = RBFFeatures([[0.0, 0.0], [1.0, 0.0]], widths=[0.5, 1.0], normalized=False)
    # exp(-½ (1/0.5)²) = exp(-2) for the centre one unit away.
    assert rbf.transform([0.0, 0.0]) == pytest.approx([1.0, np.exp(-2.0)])
    assert rbf.transform([0.5, 2.0]) == pytest.approx([np.exp(-0.5 - 2)] * 2)
    assert rbf.activation_sum is None


@pytest.mark.parametrize("make, words", [
    (lambda: TileCoder([0, 0], [1]), "low and high must be lists of the same length"),
    (lambda: TileCoder([0], [0]), "every low must be smaller than its high"),
    (lambda: TileCoder([0, -np.inf], [1, np.inf]), "must be finite numbers"),
    (lambda: TileCoder([0], [1], tilings=0), "tilings must be between 1 and 4096, got 0"),
    (lambda: TileCoder([0, 0], [1, 1], tiles=[4, 0]), "tiles must be at least 1, got 0"),
    (lambda: TileCoder([0, 0], [1, 1], tiles=[4, 4, 4]), "tiles must be a whole number or a list of 2"),
    (lambda: TileCoder([0] * 8, [1] * 8, tiles=20), "too many to store: pass size="),
    (lambda: RBFFeatures([[0, 0]], widths=0.0), "widths must be greater than 0"),
    (lambda: RBFFeatures([[0, 0]], widths=[1, 1, 1]), "widths must be one number, 2 numbers"),
    (lambda: RBFFeatures.grid([0], [1], points=1), "points must be at least 2, got 1"),
])
def test_wrong_arguments_are_explained(make, words):
    with pytest.raises(ValueError, match=words):
        make()


def test_a_state_of_the_wrong_length_is_explained():
    with pytest.raises(ValueError, match="a state must have 2 numbers"):
        TileCoder(LOW, HIGH).active([0.1, 0.2, 0.3])


@pytest.mark.parametrize("state, shown", [([np.nan, 0.0], r"\[nan, 0.0\]"),
                                          ([0.1, np.inf], r"\[0.1, inf\]"),
                                          ([[0.1, 0.0], [np.nan, 0.0]], r"\[nan, 0.0\]")])
@pytest.mark.parametrize("make", [lambda: TileCoder(LOW, HIGH), lambda: TileCoder(LOW, HIGH, size=64),
                                  lambda: RBFFeatures([[0.0, 0.0], [1.0, 0.0]], widths=0.5)])
def test_a_state_that_is_not_finite_is_refused_and_shown(make, state, shown):
    with pytest.raises(ValueError, match=f"a state must be finite numbers, got {shown}"):
        make().active(state)
