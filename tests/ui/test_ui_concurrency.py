"""Random sequences of clicks and slider moves while the dashboard learns in the background.

Whatever a class of students clicks, and in whatever order: nothing raises,
nothing deadlocks (the test has a timeout) and the Q-table stays consistent —
one table shared by the policies and the learner, finite, and untouched where
a move is not possible.
"""

import random
import time

import numpy as np
import pytest
from ui_helpers import FAST_ROBOT

import crawlerlib as cl
from crawlerlib.ui.dashboard import ALGORITHMS, POLICIES, LearningDashboard
from crawlerlib.worlds.crawler import CrawlerSim


def check(d: LearningDashboard) -> None:
    Q = d.Q
    assert d.learner.Q is Q
    assert all(policy.values is Q for policy in d.policies.values())
    assert d.agent.policy in d.policies.values()
    vdbe = d.policies["VDBE"]
    assert [o for o in d.agent.observers if o is not vdbe] in ([], [d.learner])
    assert (vdbe in d.agent.observers) == (d.agent.policy is vdbe)  # VDBE watches only while in use
    assert Q.values.shape == (25, 4) and np.all(np.isfinite(Q.values))
    assert np.all(Q.values[~Q.valid] == Q.initial), "a move that is not possible was learned"
    assert d.runner.error is None, repr(d.runner.error)
    assert "c62828" not in d.status.value, d.status.value
    assert "c62828" not in d.environment_status.value, d.environment_status.value


def operations(d: LearningDashboard, rng: random.Random):
    return [
        lambda: d.start_button.click(),
        lambda: d.start_button.click(),
        lambda: d.pause_button.click(),
        lambda: d.step_button.click(),
        lambda: d.reset_button.click(),
        lambda: d.run(rng.randint(1, 20)),
        lambda: setattr(d.alpha_slider, "value", rng.uniform(0.01, 1)),
        lambda: setattr(d.gamma_slider, "value", rng.choice(d.gamma_slider.options)[1]),
        lambda: setattr(d.epsilon_slider, "value", rng.uniform(0, 1)),
        lambda: setattr(d.temperature_slider, "value", 10 ** rng.uniform(-2, 2)),
        lambda: setattr(d.lambda_slider, "value", rng.uniform(0, 1)),
        lambda: setattr(d.decay_dropdown, "value", rng.choice(["constant", "exponential", "linear"])),
        lambda: setattr(d.speed_slider, "value", rng.choice([5, 100, 1000, 0])),
        lambda: setattr(d.policy_dropdown, "value", rng.choice(POLICIES)),
        lambda: setattr(d.algorithm_dropdown, "value", rng.choice(ALGORITHMS)),
        lambda: setattr(d.learning_toggle, "value", not d.learning_toggle.value),
        lambda: d.move_buttons[cl.Action(rng.randrange(4))].click(),
        lambda: d.greedy_button.click(),
        lambda: setattr(d.record_toggle, "value", not d.record_toggle.value),
        lambda: d.evaluate_button.click(),
        lambda: setattr(d.environment_buttons, "value", rng.choice(["Simulation", "Virtual robot"])),
    ]


@pytest.mark.timeout(90)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_clicks_during_a_run_keep_everything_consistent(seed):
    rng = random.Random(seed)
    d = LearningDashboard(CrawlerSim(noise=1.0, seed=seed), seed=seed, speed=None,
                          name=f"concurrency-{seed}", virtual_options=FAST_ROBOT)
    try:
        ops = operations(d, rng)
        d.start()
        for _ in range(120):
            rng.choice(ops)()
            time.sleep(rng.uniform(0, 0.01))
            check(d)
        d.pause()
        assert not d.runner.running
        steps = d.experiment.total_steps
        d.set_policy("ε-greedy")
        d.set_learning(True)
        d.run(10)
        assert d.experiment.total_steps == steps + 10
        check(d)
    finally:
        d.close()
    assert d.runner.stopped and d.environments.virtual is None
