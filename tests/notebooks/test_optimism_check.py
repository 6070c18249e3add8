"""Lesson 04's optimistic-start exercise: 300 actions on the noisy recorded robot, the lab's settings."""

from __future__ import annotations

import pytest

from crawlerlib.lessons import checks, optimism_check


@pytest.fixture(scope="module")
def table():
    return optimism_check.optimism_table(optimism_check.optimism_experiment(list(optimism_check.INITIALS)))


def test_the_sweet_spot_is_optimistic_but_not_far_above_the_true_values(table):
    """The lesson's claims: a moderate start walks forward in most runs, too low settles, far too high
    (well above the best gait's value ρ / (1 − γ)) is slower."""
    forward = {v: f for v, (f, _) in table.items()}
    gait = {v: g for v, (_, g) in table.items()}
    best_start = max(gait, key=gait.get)
    worth = 5.75 / (1 - optimism_check.SETTINGS["gamma"])        # the best gait's value, ρ / (1 − γ)
    assert 20 <= best_start < worth and forward[best_start] >= optimism_check.FORWARD
    assert gait[0.0] < 0.5 * gait[best_start]                    # too low: settles early
    assert gait[200.0] < 0.5 * gait[best_start] and gait[500.0] <= gait[200.0] + 0.2   # far too high: slow
    assert forward[500.0] < forward[best_start] - 0.3


def test_a_good_value_passes_and_others_get_a_direction(capsys, table):
    good = max(table, key=lambda v: table[v][1])
    assert optimism_check.check_initial_value(good)
    assert capsys.readouterr().out.startswith(checks.PASS)
    assert not optimism_check.check_initial_value(0)
    assert "start higher" in capsys.readouterr().out
    assert not optimism_check.check_initial_value(500)
    out = capsys.readouterr().out
    assert "start lower" in out and "expected" not in out


def test_stub_and_nonsense(capsys):
    assert not optimism_check.check_initial_value(...)
    assert "not done yet" in capsys.readouterr().out
    assert not optimism_check.check_initial_value(-5)
    assert "from 0 to 10000" in capsys.readouterr().out
