"""Lesson 01's check: a reward model passes only when the gait it plans, walked on the recorded
robot, earns at least 90 % of the best gait, and each classic mistake is named."""

from __future__ import annotations

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.lessons import checks, model_check

U, D, L, R = (int(a) for a in (cl.Action.UP, cl.Action.DOWN, cl.Action.LEFT, cl.Action.RIGHT))
ROBOT = cl.recorded_robot()


def world_of(table):
    model = cl.GridWorld(5, 5)
    for s, a in zip(*np.nonzero(ROBOT.valid)):
        model.set_reward(int(s), int(a), float(table[s, a]))
    return model


def reference():
    """The lesson's reference model: reasoned from the robot's motion, not copied from the table."""
    t = np.zeros((25, 4))
    for row in range(5):
        for col in range(5):
            s = row * 5 + col
            if row >= 3:                     # the tip is on the ground
                t[s, R], t[s, L], t[s, U] = 15, -10, -5 - 5 * col
            if row == 3:
                t[s, D] = 20                 # press the tip in
            if row == 2:
                t[s, D] = 10                 # touch down
    return np.where(ROBOT.valid, t, 0.0)


def lift_rewarded(t):
    t = t.copy()
    t[:, U] = np.abs(t[:, U])
    return t


def touch_down_missing(t):
    t = t.copy()
    t[:, D] = 0
    return t


def strokes_only(t):
    t = t.copy()
    t[:, [U, D]] = 0
    return t


def left_right_swapped(t):
    t = t.copy()
    t[:, [L, R]] = t[:, [R, L]]
    return t


def signs_flipped(t):
    return -t


MISTAKES = {"lift rewarded": lift_rewarded, "touch-down missing": touch_down_missing,
            "strokes only": strokes_only, "left and right swapped": left_right_swapped,
            "signs flipped": signs_flipped}


@pytest.mark.parametrize("table", [ROBOT.expected_rewards, reference()], ids=["the table", "reasoned"])
def test_a_good_model_passes(capsys, table):
    assert checks.FAIL not in capsys.readouterr().out
    verdict = model_check.check_reward_model(world_of(table))
    out = capsys.readouterr().out
    assert verdict, out
    assert out.startswith(checks.PASS) and verdict.exercise == "01.reward_model"


@pytest.mark.parametrize("start", ["the table", "reasoned"])
@pytest.mark.parametrize("mistake", sorted(MISTAKES))
def test_each_classic_mistake_is_named(capsys, mistake, start):
    base = ROBOT.expected_rewards if start == "the table" else reference()
    model = world_of(MISTAKES[mistake](base))
    verdict = model_check.check_reward_model(model)
    out = capsys.readouterr().out
    assert not verdict, out
    assert out.splitlines()[0].startswith(f"{checks.FAIL} reward model:") and mistake in out.splitlines()[0]
    assert model_check.MISTAKES[mistake] in out
    assert "expected" not in out


def test_a_planned_gait_below_ninety_percent_fails_even_with_every_sign_right(capsys):
    t = reference()
    t[:, U] = np.where(t[:, U] < 0, -10, 0)            # lifting costs the same everywhere
    model = world_of(t)
    assert model_check.diagnose(model, ROBOT) == []
    planned = cl.best_gait(model)
    walked = cl.lessons.cycle_reward(ROBOT, planned.cells)
    assert walked < 0.9 * cl.best_gait(ROBOT).reward_per_step
    assert not model_check.check_reward_model(model)
    assert "not good enough on the robot" in capsys.readouterr().out


def test_ninety_percent_is_enough(capsys):
    """A3 ↔ A4 earns 5.50, 96 % of the best gait's 5.75: a model that plans it passes."""
    model = world_of(reference())
    planned = cl.best_gait(model)
    assert planned.cells == ["A3", "A4"]
    assert model_check.check_reward_model(model)


def test_hints_first_then_the_robot_s_measurements_never_a_model(capsys):
    model = world_of(lift_rewarded(ROBOT.expected_rewards))
    model_check.check_reward_model(model)
    first = capsys.readouterr().out
    for _ in range(5):
        model_check.check_reward_model(model)
    later = capsys.readouterr().out
    assert "earned (yours / on the robot)" not in first and "second try" in first
    assert "earned (yours / on the robot)" in later and "E4 UP   : 30 / -30" in later
    assert "expected" not in first + later


def test_not_done_and_wrong_shapes(capsys):
    assert not model_check.check_reward_model(None)
    assert "not done yet" in capsys.readouterr().out
    assert not model_check.check_reward_model(cl.GridWorld(5, 5))
    assert "every reward of your model is 0" in capsys.readouterr().out
    assert not model_check.check_reward_model(cl.GridWorld(3, 3))
    assert "not a 5 × 5 GridWorld" in capsys.readouterr().out
    assert checks.TRIES["01.reward_model"] == 1        # only the wrong size was a wrong try


def test_another_robot_can_judge(capsys):
    sim = cl.CrawlerSim()
    assert model_check.check_reward_model(world_of(np.where(ROBOT.valid, sim.expected_rewards, 0)), sim)
