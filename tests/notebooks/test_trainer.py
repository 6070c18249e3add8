"""cl.lessons.demonstrated: lesson 04's human-trainer experiment, and its bad input."""

from __future__ import annotations

import pytest

import crawlerlib as cl


def test_the_demonstration_reaches_the_stroke_it_shows_on_the_noise_free_robot():
    robot = cl.recorded_robot()
    assert cl.lessons.demonstrated(robot, 0).cells == ["A3", "B3", "B4", "A4"]
    assert cl.lessons.demonstrated(robot, 0, moves=[]).reward_per_step < cl.best_gait(robot).reward_per_step


@pytest.mark.parametrize(("kwargs", "name"), [({"seed": -1}, "seed"), ({"seed": 0, "steps": 5}, "steps")])
def test_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        cl.lessons.demonstrated(cl.recorded_robot(), **kwargs)
