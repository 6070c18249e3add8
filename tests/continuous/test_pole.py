"""Pole balancing: the equations of Barto, Sutton & Anderson (1983), checked by hand."""

import math
import warnings
from xml.etree import ElementTree

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from crawlerlib.continuous.pole import (
    ANGLE_LIMIT,
    PoleBalance,
    cart_pole_accelerations,
    cart_pole_step,
    wrap_angle,
)


def started(state, **kwargs):
    env = PoleBalance(**kwargs)
    env.reset(seed=0, options={"state": state})
    return env


def test_a_push_right_from_rest_by_hand():
    # θ̈ = (-10 / 1.1) / (0.5 (4/3 - 0.1/1.1)) = -9.0909 / 0.621212 = -14.6341
    # ẍ = (10 + 0.05 · 14.6341) / 1.1 = 9.7561; one Euler step of 0.02 s:
    env = started((0, 0, 0, 0))
    obs, reward, terminated, truncated, info = env.step(1)
    assert obs == pytest.approx([0.0, 0.195122, 0.0, -0.292683], abs=1e-6)
    assert (reward, terminated, truncated, info) == (0.0, False, False, {})


def test_a_leaning_pole_pushed_left_by_hand():
    # θ = 0.1: sin 0.0998334, cos 0.9950042. θ̈ = (0.978367 + 9.045493) / 0.621665 = 16.1242
    # ẍ = (-10 - 0.05 · 16.1242 · 0.9950042) / 1.1 = -9.82017
    assert cart_pole_accelerations((0, 0, 0.1, 0), -10.0) == pytest.approx((-9.82017, 16.1242),
                                                                          rel=1e-5)
    # Positions move with the old velocities (Euler, as in the paper).
    assert cart_pole_step((1.0, 0.5, 0.1, -0.2), -10.0)[::2] == pytest.approx((1.01, 0.096))


def test_friction_slows_the_cart():
    x_acc, theta_acc = cart_pole_accelerations((0, 1.0, 0, 0), 0.0)
    assert x_acc < 0 < theta_acc
    assert cart_pole_accelerations((0, 0, 0, 0), 0.0) == (0.0, 0.0)


def test_the_pole_falls_beyond_12_degrees():
    env = started((0, 0, ANGLE_LIMIT - 1e-4, 1.0))
    obs, reward, terminated, truncated, _ = env.step(0)
    assert obs[2] > ANGLE_LIMIT and (reward, terminated, truncated) == (-1.0, True, False)


def test_the_cart_must_stay_on_the_track():
    env = started((2.39, 1.0, 0, 0))
    assert env.step(1)[1:3] == (-1.0, True)


def test_a_balanced_pole_is_truncated_at_the_step_limit():
    env = started((0, 0, 0, 0), max_steps=4)
    results = [env.step(a)[1:4] for a in (1, 0, 0, 1)]
    assert results[-1] == (0.0, False, True) and all(r == (0.0, False, False) for r in results[:3])


def test_starts_near_upright_and_is_seeded():
    env = PoleBalance()
    starts = np.array([env.reset(seed=s)[0] for s in range(30)])
    assert np.all(np.abs(starts) <= 0.05) and len(np.unique(starts[:, 2])) == 30
    assert np.array_equal(PoleBalance().reset(seed=4)[0], env.reset(seed=4)[0])


def test_swing_up_starts_hanging_and_rewards_height():
    env = PoleBalance(swing_up=True)
    obs, _ = env.reset(seed=1)
    assert abs(abs(obs[2]) - math.pi) <= 0.05 and not env.upright
    _, reward, terminated, _, _ = env.step(1)
    assert reward == pytest.approx(0.0, abs=0.01) and not terminated
    env.reset(options={"state": (0, 0, 0.0, 0)})
    assert env.step(1)[1] == pytest.approx(1.0, abs=1e-3) and env.upright
    # The pole may turn over: its angle wraps around instead of failing.
    env.reset(options={"state": (0, 0, math.pi - 0.01, 2.0)})
    obs, _, terminated, _, _ = env.step(0)
    assert obs[2] < 0 and not terminated


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


def test_passes_gymnasiums_checker():
    for kwargs in ({}, {"swing_up": True}, {"render_mode": "ansi"}, {"render_mode": "svg"}):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # any complaint of the checker fails the test
            warnings.filterwarnings("ignore", message=".*alternative render modes.*")
            check_env(PoleBalance(**kwargs))


def test_renders_as_text_and_svg():
    env = started((1.2, 0, 0.3, 0), render_mode="ansi")
    text = env.render()
    assert "/" in text and "#" in text and "x=+1.20 m" in text
    env.step(0)
    root = ElementTree.fromstring(env.to_svg())
    assert root.tag.endswith("svg")
    assert PoleBalance(render_mode="svg").render().startswith("<svg")


def test_wrong_arguments_are_explained():
    with pytest.raises(ValueError, match="swing_up must be True or False"):
        PoleBalance(swing_up="yes")
    with pytest.raises(ValueError, match="max_steps must be at least 1"):
        PoleBalance(max_steps=-5)
    env = PoleBalance()
    with pytest.raises(ValueError, match="options\\['state'\\] must be 4 finite numbers"):
        env.reset(options={"state": (0, 0, 0)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be 0 \\(push left\\) or 1"):
        env.step(2)


def test_the_swing_up_can_be_done_on_the_track():
    # A hand-made controller: pump energy into the swing (push against θ̇ cos θ) while a
    # spring pulls the cart to the middle. It swings the pole through upright again and again
    # and never leaves the track (holding it there is what the learner has to find).
    env = PoleBalance(swing_up=True, max_steps=500)
    (x, x_dot, theta, theta_dot), _ = env.reset(seed=0)
    ups, truncated = 0, False
    while not truncated:
        push = 2 * -theta_dot * math.cos(theta) - 0.5 * x - 1.0 * x_dot
        (x, x_dot, theta, theta_dot), _, terminated, truncated, _ = env.step(int(push > 0))
        assert not terminated
        ups += env.upright
    assert ups > 10
