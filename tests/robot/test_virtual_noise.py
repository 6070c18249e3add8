"""The virtual robot's encoder noise and ground: statistical tests, seeded (so never flaky).

By default the virtual robot serves the recorded table plus Gaussian noise of
σ 1.5 ticks, which the firmware rounds to whole ticks (and clips to a signed
byte). The firmware is driven directly here (no transport): thousands of walks
in a fraction of a second.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib import Action
from crawlerlib.robot.core import Firmware, on_grass
from crawlerlib.robot.protocol import WALK_AND_RETURN, Command
from crawlerlib.robot.virtual import DEFAULT_NOISE, default_world


def _walk(firmware, action) -> int:
    reply, entry = firmware.execute(Command(WALK_AND_RETURN, bytes([action])))
    return entry.reward


def _rounded_gaussian_moments(mean: float, sigma: float) -> tuple[float, float]:
    """Mean and σ of round(mean + N(0, σ²)), summed over the whole ticks."""
    ks = np.arange(math.floor(mean - 10 * sigma), math.ceil(mean + 10 * sigma) + 1)
    cdf = np.array([0.5 * (1 + math.erf((k + 0.5 - mean) / (sigma * math.sqrt(2)))) for k in ks])
    p = np.diff(np.concatenate([[0.0], cdf]))
    m = float((p * ks).sum())
    return m, float(np.sqrt((p * (ks - m) ** 2).sum()))


def test_the_noise_is_centred_on_the_table_with_the_documented_sigma():
    assert DEFAULT_NOISE == 1.5
    firmware = Firmware(default_world(seed=0), start="A3")
    n = 4000
    right, left = [], []
    for _ in range(n):
        right.append(_walk(firmware, Action.RIGHT))  # A3 → B3: +17 in the table
        left.append(_walk(firmware, Action.LEFT))  # B3 → A3: −8
    for samples, table in [(right, 17), (left, -8)]:
        samples = np.array(samples)
        assert np.all(samples == np.round(samples))  # whole ticks
        mean, sigma = _rounded_gaussian_moments(table, DEFAULT_NOISE)
        assert mean == pytest.approx(table, abs=1e-9)
        # Within 4 standard errors of the expected mean and σ of the rounded noise.
        assert abs(samples.mean() - table) < 4 * sigma / math.sqrt(n)
        assert abs(samples.std() - sigma) < 4 * sigma / math.sqrt(2 * n)
        assert abs(samples.std() - DEFAULT_NOISE) < 0.1  # rounding adds about 1/12 tick²


def test_every_possible_move_averages_to_the_recorded_table():
    table = cl.recorded_robot()
    firmware = Firmware(default_world(seed=1), start="A0")
    rng = np.random.default_rng(1)
    sums = np.zeros((table.n_states, 4))
    counts = np.zeros((table.n_states, 4))
    for _ in range(30_000):
        state = firmware.world.state
        action = int(rng.choice(np.flatnonzero(table.valid[state])))
        sums[state, action] += _walk(firmware, action)
        counts[state, action] += 1
    seen = counts > 0
    means = sums[seen] / counts[seen]
    expected = table.rewards.reshape(-1, 4)[seen]
    assert seen.sum() == table.valid.sum()  # every possible move was tried
    assert np.all(np.abs(means - expected) < 5 * 1.53 / np.sqrt(counts[seen]))


def test_noise_zero_gives_the_exact_table():
    firmware = Firmware(default_world(noise=0, seed=0), start="A3")
    assert [_walk(firmware, a) for a in [Action.RIGHT, Action.DOWN, Action.LEFT, Action.UP]] \
        == [17, 20, -6, -8]


def test_the_encoder_switch_and_the_surface_change():
    firmware = Firmware(cl.recorded_robot(), start="A3", invert_encoder=True,
                        surface_change_at=2)
    assert [_walk(firmware, Action.RIGHT), _walk(firmware, Action.LEFT)] == [-17, 8]
    grass = on_grass(cl.recorded_robot())
    assert not np.array_equal(grass.rewards, cl.recorded_robot().rewards)
    assert _walk(firmware, Action.RIGHT) == -round(grass.rewards[3, 0, Action.RIGHT])
    assert firmware.walks == 3 and firmware.world.state == grass.state_index("B3")


def test_a_reward_beyond_a_signed_byte_is_clipped():
    rewards = np.zeros((1, 2, 4))
    rewards[0, 0, Action.RIGHT] = 126.0
    world = cl.GridWorld(1, 2, rewards, reward_noise=5.0)
    world.reset(seed=0)
    firmware = Firmware(world)
    sent = []
    for _ in range(200):
        sent.append(_walk(firmware, Action.RIGHT))
        _walk(firmware, Action.LEFT)
    assert max(sent) == 127 and min(sent) < 126
