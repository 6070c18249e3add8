"""The widget-free LearningSession: settings act on the learning objects, events reach observers,
and it works where ipywidgets is not installed."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from crawlerlib.learning.learners import ExpectedSarsa, QLearning, SarsaLambda
from crawlerlib.learning.policies import EpsilonGreedy, HumanTrainer
from crawlerlib.ui.session import ALGORITHMS, POLICIES, LearningSession
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.gridworld import GridWorld


def _world() -> GridWorld:
    world = GridWorld(3, 3, max_steps=None)
    world.rewards[...] = -1.0
    world.rewards[0, 1, Action.RIGHT] = 5.0  # the second move right from the start
    return world


def test_the_session_imports_and_learns_without_ipywidgets():
    script = textwrap.dedent("""
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("ipywidgets", "ipyevents", "traitlets"):
                    raise ImportError("blocked: " + name)
        sys.meta_path.insert(0, Block())
        from crawlerlib.ui.session import LearningSession
        from crawlerlib.worlds.gridworld import GridWorld
        session = LearningSession(GridWorld(3, 3), algorithm="SARSA", seed=0)
        session.alpha = 0.25
        print(session.run(50), session.learner.alpha, "ipywidgets" in sys.modules)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["50", "0.25", "False"]


def test_settings_act_on_the_running_learner_and_policies():
    session = LearningSession(_world(), algorithm="Q-learning", alpha=0.5, gamma=0.9, epsilon=0.3, seed=1)
    assert isinstance(session.learner, QLearning)
    session.alpha, session.gamma = 0.2, 0.5
    assert (session.learner.alpha, session.learner.gamma) == (0.2, 0.5)
    session.epsilon = 0.05
    assert session.policies["ε-greedy"].epsilon == 0.05
    session.temperature = 3.0
    assert session.policies["Softmax"].temperature == 3.0
    session.algorithm = "SARSA(λ)"
    assert isinstance(session.learner, SarsaLambda)
    assert (session.learner.alpha, session.learner.gamma) == (0.2, 0.5)  # from the settings
    assert session.learner in session.agent.observers


def test_expected_sarsa_is_offered_and_averages_over_the_policy_in_use():
    assert "Expected SARSA" in ALGORITHMS
    session = LearningSession(_world(), algorithm="Expected SARSA", seed=2)
    assert isinstance(session.learner, ExpectedSarsa)
    assert session.learner.policy is session.policies["ε-greedy"]
    session.policy = "Softmax"
    assert session.learner.policy is session.policies["Softmax"]
    assert session.run(30) == 30


@pytest.mark.parametrize(("name", "value"), [("alpha", 0.0), ("gamma", 1.0), ("epsilon", 1.5),
                                             ("policy", "Random"), ("algorithm", "TD(0)"),
                                             ("steps", 0), ("learning", "yes")])
def test_a_wrong_setting_is_refused_naming_it_and_nothing_changes(name, value):
    session = LearningSession(_world(), seed=0)
    before = getattr(session, name)
    with pytest.raises(ValueError, match=name):
        setattr(session, name, value)
    assert getattr(session, name) == before


def test_observers_hear_settings_and_events_once():
    session = LearningSession(_world(), seed=0)
    heard = []
    session.observe(lambda change: heard.append((change["name"], change["new"])))
    session.alpha = 0.3
    session.alpha = 0.3  # no change: no event
    session.learning = False
    session.reset()
    assert heard[:2] == [("alpha", 0.3), ("learning", False)]
    assert [name for name, _ in heard[2:]] == ["reset"]


def test_learning_off_leaves_q_alone_and_on_again_learns():
    session = LearningSession(_world(), epsilon=1.0, seed=3)
    session.learning = False
    session.run(40)
    assert np.all(session.Q.values == session.Q.initial)
    session.learning = True
    session.run(40)
    assert not np.all(session.Q.values == session.Q.initial)


def test_reset_forgets_q_and_restarts_the_decay_from_the_setting():
    session = LearningSession(_world(), epsilon=0.8, initial=2.0, seed=4)
    session.decay = "exponential"
    session.decay_rate = 0.1
    session.run(20)
    assert session.policies["ε-greedy"].epsilon < 0.8
    old_experiment = session.experiment
    session.reset()
    assert session.policies["ε-greedy"].epsilon == 0.8
    assert np.all(session.Q.values == 2.0)
    assert session.experiment is not old_experiment and session.experiment.total_steps == 0
    assert len(session.rewards) == 0


def test_the_initial_value_is_used_at_once_only_while_nothing_was_learned():
    session = LearningSession(_world(), seed=5)
    messages = []
    session.observe(lambda change: messages.append(change["new"]), "message")
    session.initial = 7.0
    assert np.all(session.Q.values == 7.0)
    session.run(10)
    session.initial = 1.0
    assert "after Reset" in messages[-1]
    session.reset()
    assert np.all(session.Q.values == 1.0)


def test_human_trainer_moves_record_and_replay():
    session = LearningSession(_world(), seed=6)
    session.record(True)
    for action in (Action.RIGHT, Action.RIGHT, Action.DOWN):
        session.push(action)
    assert isinstance(session.agent.policy, HumanTrainer) and session.policy == "Human trainer"
    assert session.run(10) == 3  # then it waits for the next move
    assert session.waiting
    session.record(False)
    assert len(session.demonstration) == 3
    session.Q.reset(0.0)
    assert session.replay() == 3
    assert session.Q.values[session.env.state_index((0, 1)), Action.RIGHT] > 0  # the 5 was learned


def test_evaluate_greedily_switches_policy_and_learning():
    session = LearningSession(_world(), seed=7)
    session.evaluate_greedily()
    assert (session.policy, session.learning) == ("Greedy", False)
    assert session.learner not in session.agent.observers


def test_save_and_load_the_q_table(tmp_path):
    session = LearningSession(_world(), epsilon=1.0, seed=8)
    session.run(50)
    path = session.save(tmp_path / "q.npz")
    learned = session.Q.values.copy()
    session.reset()
    session.load(path)
    assert np.array_equal(session.Q.values, learned)


def test_every_policy_and_algorithm_steps():
    for policy in POLICIES:
        for algorithm in ALGORITHMS:
            session = LearningSession(_world(), policy=policy, algorithm=algorithm, seed=9)
            if policy == "Human trainer":
                session.push(Action.DOWN)
                assert session.run(5) == 1
            else:
                assert session.run(5) == 5, (policy, algorithm)


def test_the_dashboard_links_its_widgets_to_the_session_both_ways():
    pytest.importorskip("ipywidgets")
    from crawlerlib.ui.dashboard import LearningDashboard

    dashboard = LearningDashboard(_world(), speed=None, seed=0, name="session-link-test")
    try:
        dashboard.alpha_slider.value = 0.3
        assert dashboard.session.alpha == 0.3 and dashboard.learner.alpha == 0.3
        dashboard.session.epsilon = 0.12
        assert dashboard.epsilon_slider.value == 0.12
        dashboard.session.algorithm = "Expected SARSA"
        assert dashboard.algorithm_dropdown.value == "Expected SARSA"
        assert "Expected SARSA" in dashboard.algorithm_dropdown.options
        dashboard.session.learning = False
        assert (dashboard.learning_toggle.value, dashboard.learning_toggle.description) == (False,
                                                                                        "Learning off")
        dashboard.session.reset()  # a reset from the session starts the views again too
        assert dashboard._fresh
        eps = dashboard.policies["ε-greedy"]
        assert isinstance(eps, EpsilonGreedy)
    finally:
        dashboard.close()


def test_a_gamma_between_the_sliders_stops_is_shown_as_a_stop_of_its_own():
    pytest.importorskip("ipywidgets")
    from crawlerlib.ui.dashboard import LearningDashboard

    dashboard = LearningDashboard(_world(), speed=None, seed=0, name="session-gamma-test")
    try:
        dashboard.session.gamma = 0.93
        assert dashboard.gamma_slider.value == 0.93
        assert dashboard.learner.gamma == 0.93
        dashboard.gamma_slider.value = 0.5
        assert dashboard.session.gamma == 0.5
    finally:
        dashboard.close()
