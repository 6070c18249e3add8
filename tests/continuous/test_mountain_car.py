"""The mountain car: Sutton & Barto's dynamics (§10.1), checked against steps computed by hand."""

import math
import warnings
from xml.etree import ElementTree

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from crawlerlib.continuous.mountain_car import MountainCar, hill_height, mountain_car_step


def started(position, velocity=0.0, **kwargs):
    env = MountainCar(**kwargs)
    env.reset(seed=0, options={"position": position, "velocity": velocity})
    return env


def test_a_push_right_from_rest_by_hand():
    # v = 0 + 0.001 - 0.0025 cos(-1.5) = 0.001 - 0.0025 * 0.0707372 = 0.000823157
    env = started(-0.5)
    obs, reward, terminated, truncated, info = env.step(2)
    assert obs == pytest.approx([-0.499176843, 0.000823157], abs=1e-9)
    assert (reward, terminated, truncated, info) == (-1.0, False, False, {})


def test_no_push_and_push_left_by_hand():
    assert mountain_car_step(-0.5, 0.0, 1) == pytest.approx((-0.500176843, -0.000176843), abs=1e-9)
    assert mountain_car_step(-0.5, 0.0, 0) == pytest.approx((-0.501176843, -0.001176843), abs=1e-9)
    # On the right slope gravity pulls back: at x = 0, cos 0 = 1, so v = -0.0025.
    assert mountain_car_step(0.0, 0.0, 1) == pytest.approx((-0.0025, -0.0025))


def test_the_speed_is_capped_at_0_07():
    assert mountain_car_step(-0.5, 0.07, 2) == pytest.approx((-0.43, 0.07))
    assert mountain_car_step(-0.5, -0.07, 0)[1] == -0.07


def test_the_left_wall_stops_the_car():
    # v = -0.05 - 0.0025 cos(-3.57) = -0.0477; x = -1.2377 is beyond the wall.
    assert mountain_car_step(-1.19, -0.05, 1) == (-1.2, 0.0)


def test_reaching_the_goal_ends_the_episode():
    env = started(0.49, 0.02)
    obs, reward, terminated, truncated, _ = env.step(2)
    assert obs[0] == 0.5 and obs[1] == pytest.approx(0.02 + 0.001 - 0.0025 * math.cos(1.47))
    assert (reward, terminated, truncated) == (-1.0, True, False)


def test_the_step_limit_truncates():
    env = started(-0.5, max_steps=3)
    ends = [env.step(1)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]


def test_resets_start_at_rest_near_the_bottom_and_are_seeded():
    env = MountainCar()
    starts = np.array([env.reset(seed=s)[0] for s in range(50)])
    assert np.all((starts[:, 0] >= -0.6) & (starts[:, 0] < -0.4)) and np.all(starts[:, 1] == 0)
    assert len(np.unique(starts[:, 0])) == 50
    again = MountainCar()
    assert np.array_equal(again.reset(seed=7)[0], env.reset(seed=7)[0])


def test_seeded_runs_repeat_exactly():
    def run():
        env, rng = MountainCar(), np.random.default_rng(3)
        env.reset(seed=3)
        return [env.step(int(rng.integers(3)))[0] for _ in range(200)]

    assert np.array_equal(run(), run())


def test_passes_gymnasiums_checker():
    for mode in (None, "ansi", "svg"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # any complaint of the checker fails the test
            warnings.filterwarnings("ignore", message=".*alternative render modes.*")
            check_env(MountainCar(render_mode=mode))


def test_renders_as_text_and_svg():
    env = started(-0.5, render_mode="ansi")
    text = env.render()
    assert text.count("o") == 1 and "F" in text and "x=-0.500" in text
    env.step(2)
    svg = env.to_svg()
    root = ElementTree.fromstring(svg)
    assert root.tag.endswith("svg") and root.get("width") == "400"
    assert svg.count("<polygon") >= 3  # the hill, the flag and the push arrow
    assert MountainCar(render_mode="svg").render().startswith("<svg")


def test_the_hill():
    assert hill_height([-math.pi / 6, 0.0]) == pytest.approx([-1.0, 0.0])


@pytest.mark.parametrize("kwargs, words", [
    ({"max_steps": 0}, "max_steps must be at least 1, got 0"),
    ({"render_mode": "human"}, "render_mode must be one of 'ansi', 'svg'"),
])
def test_wrong_arguments_are_explained(kwargs, words):
    with pytest.raises(ValueError, match=words):
        MountainCar(**kwargs)


def test_wrong_actions_and_starts_are_explained():
    env = started(-0.5)
    for action in (3, -1, 1.0, True, "right"):
        with pytest.raises(ValueError, match="action must be 0 .*2 .*push right"):
            env.step(action)
    with pytest.raises(ValueError, match="position must be between -1.2 and 0.5, got 0.7"):
        env.reset(options={"position": 0.7})
    with pytest.raises(ValueError, match="velocity must be between -0.07 and 0.07"):
        env.reset(options={"velocity": 0.1})
