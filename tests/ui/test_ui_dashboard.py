"""The learning dashboard, driven headless: sliders, buttons, the human trainer, the robot switch."""

import re
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from ui_helpers import FAST_ROBOT, wait_for

import crawlerlib as cl
from crawlerlib.learning.model_based import ModelBasedLearner
from crawlerlib.robot.virtual import VirtualRobot
from crawlerlib.ui.dashboard import TABS, LearningDashboard, lab_defaults
from crawlerlib.worlds.crawler import CrawlerSim

pytestmark = pytest.mark.timeout(60)
NS = {"s": "http://www.w3.org/2000/svg"}
A = cl.Action


def arm(svg_text: str) -> str:
    return re.search(r'class="arm" points="([^"]+)"', svg_text).group(1)


def press(dashboard, key, **modifiers):
    """A synthetic ipyevents keydown over the dashboard's key area."""
    dashboard.key_area.handle({"type": "keydown", "event": "keydown", "key": key, **modifiers})


def current_cell(dashboard) -> str | None:
    root = ET.fromstring(dashboard.editor.picture.value)
    cells = [g.get("data-cell") for g in root.findall(".//s:g[@data-cell]", NS)
             if "current" in (g.get("class") or "")]
    return cells[0] if cells else None


def test_run_counts_steps_and_every_view_shows_them(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=0)
    assert d.run(120) == 120
    assert d.experiment.total_steps == 120
    assert "step 120" in d.counter.value
    plot = ET.fromstring(d.reward_plot.value)
    assert len(plot.find(".//s:polyline[@class='series']", NS).get("points").split()) == 120
    distance = ET.fromstring(d.robot_view.value).find(".//s:text[@class='distance']", NS).text
    assert distance == f"distance {d.env.body_x:.1f} cm"
    assert current_cell(d) == d.env.label(d.env.state)
    assert "best" in d.gait_view.value and "learned" in d.gait_view.value
    assert d.Q.values.any()  # it learned something
    assert repr(d) == "LearningDashboard(Simulation, Q-learning, ε-greedy, 120 steps)"


def test_sliders_change_the_running_learner_and_policy(dashboards):
    d = dashboards(seed=1)
    d.alpha_slider.value = 0.3
    d.gamma_slider.value = 0.75
    assert (d.learner.alpha, d.learner.gamma) == (0.3, 0.75)
    d.epsilon_slider.value = 0.05
    assert d.policies["ε-greedy"].epsilon == 0.05
    d.decay_dropdown.value = "exponential"
    d.decay_rate_slider.value = 0.1
    d.run(10)
    assert d.policies["ε-greedy"].epsilon == pytest.approx(0.05 * 0.9 ** 10)
    assert "ε now 0.017" in d.counter.value
    d.policy_dropdown.value = "Softmax"
    d.temperature_slider.value = 0.5
    assert isinstance(d.agent.policy, cl.Softmax) and d.agent.policy.temperature == pytest.approx(0.5)
    assert d.epsilon_slider.disabled and not d.temperature_slider.disabled
    d.algorithm_dropdown.value = "Q(λ)"
    d.lambda_slider.value = 0.4
    assert isinstance(d.learner, cl.QLambda) and d.learner.lam == 0.4 and d.learner.alpha == 0.3
    assert not d.lambda_slider.disabled


@pytest.mark.parametrize("name, kind", [("Q-learning", cl.QLearning), ("SARSA", cl.Sarsa),
                                        ("Q(λ)", cl.QLambda), ("SARSA(λ)", cl.SarsaLambda),
                                        ("Model-based", ModelBasedLearner)])
def test_every_algorithm_learns_into_the_same_q_table(dashboards, name, kind):
    d = dashboards(cl.recorded_robot(), seed=2, epsilon=0.3)
    d.algorithm_dropdown.value = name
    assert isinstance(d.learner, kind) and d.learner.Q is d.Q
    assert d.agent.observers == [d.learner]
    d.run(150)
    assert d.Q.values.any()
    assert d.alpha_slider.disabled == (name == "Model-based")


def test_learning_off_acts_without_learning_and_evaluate_greedily(dashboards):
    d = dashboards(cl.recorded_robot(), seed=3)
    d.run(100)
    d.learning_toggle.value = False
    before = d.Q.values.copy()
    d.run(50)
    assert np.array_equal(d.Q.values, before) and d.experiment.total_steps == 150
    assert d.learning_toggle.description == "Learning off"
    d.learning_toggle.value = True
    d.evaluate_button.click()
    assert isinstance(d.agent.policy, cl.Greedy) and not d.learning
    assert d.policy_dropdown.value == "Greedy" and not d.learning_toggle.value
    d.run(20)
    assert np.array_equal(d.Q.values, before)


def test_human_trainer_buttons_move_the_robot_and_the_learner_watches(dashboards):
    world = cl.recorded_robot()
    d = dashboards(world, seed=4, alpha=0.5, gamma=0.9, initial=0)
    d.run(1)  # one step to start an episode (from A0)
    d.reset()
    picture = d.robot_view.value
    for _ in range(3):
        d.move_buttons[A.DOWN].click()  # A0 → A1 → A2 → A3
    assert d.policy_dropdown.value == "Human trainer" and isinstance(d.agent.policy, cl.HumanTrainer)
    assert d.env.label(d.env.state) == "A3" and d.experiment.total_steps == 3
    assert current_cell(d) == "A3"
    assert arm(d.robot_view.value) != arm(picture)  # the stand-in robot's arm moved down
    assert d.Q[world.state_index("A2"), A.DOWN] == pytest.approx(0.5 * 9)  # Q-learning watched
    press(d, "d")  # RIGHT from A3: +17
    assert d.env.label(d.env.state) == "B3"
    d.greedy_button.click()
    assert d.experiment.total_steps == 5 and "c62828" not in d.status.value


def test_human_trainer_with_sarsa_never_loses_a_step(dashboards):
    d = dashboards(cl.recorded_robot(), seed=5, algorithm="SARSA")
    d.set_policy("Human trainer")
    for action in (A.DOWN, A.DOWN, A.DOWN, A.RIGHT, A.DOWN):
        d.push(action)
    assert d.env.label(d.env.state) == "B4" and d.experiment.total_steps == 5
    assert d.run(10) == 0  # nothing queued: run stops at once instead of waiting


def test_human_trainer_in_the_background_waits_for_moves(dashboards):
    d = dashboards(cl.recorded_robot(), seed=6)
    d.set_policy("Human trainer")
    d.start()
    time.sleep(0.1)
    assert d.experiment.total_steps == 0 and d.runner.running
    d.push("DOWN")
    wait_for(lambda: d.experiment.total_steps == 1)
    d.pause()


def test_record_and_replay_a_demonstration(dashboards):
    world = cl.recorded_robot()
    d = dashboards(world, seed=7, alpha=1.0, gamma=0.5, initial=0)
    d.learning_toggle.value = False  # watch only: the demonstration teaches later
    d.record_toggle.value = True
    for key in ("s", "ArrowDown", "S", "d", "s", "a", "ArrowUp"):  # A0↓A1↓A2↓A3→B3↓B4←A4↑A3
        press(d, key)
    d.record_toggle.value = False
    assert len(d.demonstration) == 7 and "7 steps" in d.demo_label.value
    assert not d.Q.values.any()
    d.learning_toggle.value = True
    d.replay_button.click()
    assert d.Q[world.state_index("A3"), A.RIGHT] > 0 and d.Q[world.state_index("B3"), A.DOWN] == 20 + 0.5 * 0
    assert "replayed 7" in d.status.value


def test_replay_without_a_demonstration_says_so(dashboards):
    d = dashboards(cl.recorded_robot())
    d.replay_button.click()
    assert "no demonstration" in d.status.value


def test_optimistic_initial_values(dashboards):
    d = dashboards(cl.recorded_robot(), seed=15)
    d.initial_field.value = 30.0  # nothing learned yet: it applies at once
    assert np.all(d.Q.values == 30.0)
    d.run(50)
    learned = d.Q.values.copy()
    d.initial_field.value = 0.0  # now it waits for Reset
    assert np.array_equal(d.Q.values, learned) and "after Reset" in d.status.value
    d.reset()
    assert np.all(d.Q.values == 0.0)


def test_reset_forgets_everything(dashboards):
    d = dashboards(cl.recorded_robot(), seed=8)
    d.run(100)
    d.initial_field.value = 5.0
    d.reset_button.click()
    assert np.all(d.Q.values == 5.0) and d.Q.initial == 5.0
    assert d.experiment.total_steps == 0 and len(d.rewards) == 0
    assert not d.editor.observed.any() and not d.editor.world.rewards.any()
    assert "step 0" in d.counter.value


def test_save_and_load_the_q_table(dashboards, tmp_path):
    d = dashboards(cl.recorded_robot(), seed=9)
    d.run(100)
    learned = d.Q.values.copy()
    d.q_path_field.value = str(tmp_path / "q.npz")
    d.save_q_button.click()
    d.reset()
    d.load_q_button.click()
    assert np.array_equal(d.Q.values, learned) and "loaded" in d.status.value
    d.q_path_field.value = str(tmp_path / "nothing.npz")
    d.load_q_button.click()
    assert "nothing.npz" in d.status.value and "c62828" in d.status.value


def test_simulation_to_virtual_robot_keeps_the_q_table(dashboards):
    """The paper's experiment: learn in simulation, evaluate greedily on the robot, learn on."""
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=10,
                   virtual_options={**FAST_ROBOT, "world": CrawlerSim(noise=0.0)})
    d.run(300)
    Q, learned = d.Q, d.Q.values.copy()
    d.environment_buttons.value = "Virtual robot"
    assert type(d.env).__name__ == "CrawlerRobot" and d.environments.virtual is not None
    assert d.Q is Q and np.array_equal(d.Q.values, learned)
    assert "Q-table is kept" in d.status.value and not d.disconnect_button.disabled
    d.evaluate_button.click()
    d.run(20)
    assert np.array_equal(d.Q.values, learned)  # greedy evaluation: nothing learned
    assert d.editor.observed.sum() > 0  # the robot's reward table fills in
    d.learning_toggle.value = True
    d.policy_dropdown.value = "ε-greedy"
    d.run(30)
    assert not np.array_equal(d.Q.values, learned)  # learning goes on on the robot
    virtual = d.environments.virtual
    d.disconnect_button.click()
    assert d.environments.kind == "Simulation" and d.environment_buttons.value == "Simulation"
    assert d.environments.virtual is None
    with pytest.raises(cl.RobotError):  # the virtual robot was stopped: nobody answers on its port
        cl.CrawlerRobot(virtual.url, timeout=0.3, startup_timeout=0.3)


def test_serial_robot_errors_show_and_nothing_changes(dashboards, tmp_path):
    d = dashboards(cl.recorded_robot())
    d.environment_buttons.value = "Serial robot"
    assert not d.connect_button.disabled and "Connect" in d.environment_status.value
    d.port_dropdown.value = str(tmp_path / "no-such-port")
    d.connect_button.click()
    assert "no-such-port" in d.environment_status.value and "c62828" in d.environment_status.value
    assert d.environments.kind == "Simulation" and d.env is d.environments.simulation
    assert d.environment_buttons.value == "Simulation"


def test_serial_robot_connects_to_a_port(dashboards):
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0, start="A3") as robot:
        d = dashboards(cl.recorded_robot(), seed=11)
        d.environment_buttons.value = "Serial robot"
        d.port_dropdown.value = robot.url
        d.baud_dropdown.value = 19200
        d.connect_button.click()
        assert d.environments.kind == "Serial robot", d.environment_status.value
        d.run(5)
        assert d.experiment.total_steps == 5 and len(robot.log) >= 5
        d.disconnect_button.click()
        assert d.environments.kind == "Simulation"


class Breaks(cl.GridWorld):
    """A world whose fifth step fails, like a robot whose cable is pulled."""

    def __init__(self):
        super().__init__(5, 5)
        self.calls = 0

    def step(self, action):
        self.calls += 1
        if self.calls == 5:
            raise OSError("the cable is loose")
        return super().step(action)


def test_an_error_in_a_background_run_shows_in_the_status_line(dashboards):
    d = dashboards(Breaks(), seed=12)
    d.start()
    wait_for(lambda: not d.runner.running)
    assert "the cable is loose" in d.status.value and "OSError" in d.status.value
    assert d.experiment.total_steps == 4
    d.start()  # the next run starts a fresh episode and goes on
    wait_for(lambda: d.experiment.total_steps > 20)
    d.pause()


def test_an_error_in_a_headless_run_is_shown_and_raised(dashboards):
    d = dashboards(Breaks())
    with pytest.raises(OSError):
        d.run(10)
    assert "the cable is loose" in d.status.value


class BreaksWithABug(Breaks):
    """A world whose fifth step hits a bug that raises a KeyError (a LookupError)."""

    def step(self, action):
        if self.calls == 4:
            self.calls += 1
            raise KeyError("a bug")
        return super().step(action)


def test_a_lookup_error_from_a_bug_is_shown_not_mistaken_for_a_waiting_trainer(dashboards):
    d = dashboards(BreaksWithABug())
    with pytest.raises(KeyError):
        d.run(10)
    assert "a bug" in d.status.value and d.experiment.total_steps == 4


def test_sliders_act_while_it_runs_in_the_background(dashboards):
    d = dashboards(cl.recorded_robot(), seed=13)
    d.start()
    wait_for(lambda: d.experiment.total_steps > 50)
    d.epsilon_slider.value = 0.0
    d.alpha_slider.value = 0.9
    d.algorithm_dropdown.value = "SARSA"
    steps = d.experiment.total_steps
    wait_for(lambda: d.experiment.total_steps > steps + 50)
    d.pause()
    assert isinstance(d.learner, cl.Sarsa) and d.learner.alpha == 0.9
    assert d.learner in d.agent.observers and len(d.agent.observers) == 1
    assert "paused" in d.status.value


def test_a_new_dashboard_closes_the_old_one(dashboards):
    first = dashboards(cl.recorded_robot(), name="lesson-3")
    first.start()
    second = dashboards(cl.recorded_robot(), name="lesson-3")
    assert first.runner.stopped and first._closed
    with pytest.raises(RuntimeError, match="closed"):
        first.start()
    assert not second.runner.stopped


def test_speed_slider_limits_steps_per_second(dashboards):
    d = dashboards(cl.recorded_robot(), speed=20)
    assert d.speed_slider.value == 20 and d.runner.speed == 20
    d.start()
    time.sleep(0.5)
    d.pause()
    assert 3 <= d.experiment.total_steps <= 14
    d.speed_slider.value = 0
    assert d.runner.speed is None


def test_the_dashboard_displays_as_a_widget(dashboards):
    d = dashboards(cl.recorded_robot())
    bundle = d._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle
    assert bundle["text/plain"].startswith("LearningDashboard(Simulation")
    titles = [d.tabs.get_title(i) for i in range(len(d.tabs.children))]
    assert titles == ["Policy", "Algorithm", "Human trainer", "Environment", "Files"]


def test_an_impossible_move_is_skipped_not_learned(dashboards):
    d = dashboards(cl.recorded_robot(), seed=14)
    d.push("UP")  # from A0 the arm cannot go further up
    assert d.experiment.total_steps == 0 and "skipped UP" in d.status.value
    d.push("LEFT")
    d.push("DOWN")
    assert d.experiment.total_steps == 1 and d.env.label(d.env.state) == "A1"
    assert np.all(d.Q.values[~d.Q.valid] == d.Q.initial)


def test_the_dashboard_learns_exactly_like_the_plain_library(dashboards):
    """Watching changes nothing: the same seeds give the same Q-table as Algorithm 2 in code."""
    d = dashboards(CrawlerSim(noise=1.0, seed=0), seed=0, alpha=0.5, gamma=0.9, epsilon=0.2, steps=300,
                   initial=0)
    d.run(700)
    env = CrawlerSim(noise=1.0, seed=0)
    Q = cl.QTable(env)
    agent = cl.Agent(cl.EpsilonGreedy(Q, 0.2, seed=0))
    agent.add_observer(cl.QLearning(Q, 0.5, 0.9))
    cl.Experiment(agent, env, episodes=3, steps=300, seed=0).run(700)
    assert np.array_equal(d.Q.values, Q.values)


def all_classes(widget) -> set[str]:
    """Every CSS class in a widget tree (what the browser's DOM gets from ``add_class``)."""
    classes = set(widget._dom_classes)
    for child in getattr(widget, "children", ()):
        classes |= all_classes(child)
    return classes


#: The classes tests/browser locates the dashboard's parts by: renaming one breaks this test first.
BROWSER_CLASSES = ("cl-dashboard", "cl-counter", "cl-robot", "cl-status", "cl-reward-editor", "cl-tabs",
                   "cl-start", "cl-pause", "cl-step", "cl-learning", "cl-speed", "cl-epsilon", "cl-policy",
                   "cl-move-up", "cl-move-down", "cl-move-left", "cl-move-right", "cl-environment",
                   "cl-port", "cl-connect", "cl-disconnect", "cl-environment-status", "cl-key-area",
                   "cl-key-status")


def test_stable_css_classes_for_the_browser_tests(dashboards):
    d = dashboards(cl.recorded_robot())
    assert set(BROWSER_CLASSES) <= all_classes(d.widget)
    assert "cl-dashboard" in d.widget._dom_classes and "cl-counter" in d.counter._dom_classes
    assert "cl-robot" in d.robot_view._dom_classes and "cl-status" in d.status._dom_classes
    assert "cl-reward-editor" in d.editor.widget._dom_classes
    assert "cl-epsilon" in d.epsilon_slider._dom_classes and "cl-speed" in d.speed_slider._dom_classes
    assert "cl-move-left" in d.move_buttons[A.LEFT]._dom_classes
    assert "cl-port" in d.port_dropdown._dom_classes and "cl-connect" in d.connect_button._dom_classes
    titles = [d.tabs.get_title(i) for i in range(len(d.tabs.children))]
    assert titles == list(TABS)  # the browser tests pick tabs by their place in TABS


def test_the_reward_plot_shows_real_step_numbers(dashboards):
    """The plot keeps the last 2000 rewards; its title and x axis still count the real steps."""
    d = dashboards(cl.recorded_robot(), seed=16)
    d.run(2100)
    texts = [t.text for t in ET.fromstring(d.reward_plot.value).iter(f"{{{NS['s']}}}text")]
    assert any(t and "step 2100 ·" in t for t in texts), texts
    assert "1801" in texts and "2100" in texts  # the 300 steps shown: 1801–2100, not 1701–2000
    d.reset()
    texts = [t.text for t in ET.fromstring(d.reward_plot.value).iter(f"{{{NS['s']}}}text")]
    assert any(t and "step 0 ·" in t for t in texts)


def test_the_initial_value_field_shows_the_given_q_tables(dashboards):
    world = cl.recorded_robot()
    d = dashboards(world, Q=cl.QTable(world, 7.0))
    assert d.initial_field.value == 7.0
    d.run(20)
    d.reset()
    assert np.all(d.Q.values == 7.0)
    assert dashboards(world).initial_field.value == (lab_defaults()["initial"] or 0.0)


def test_the_stuck_hint_is_shown_under_the_speed_slider(dashboards):
    d = dashboards()
    assert "initial Q to 20" in d.hint.value and "Raise ε" in d.hint.value
    assert d.hint in all_widgets(d.widget.children[1])


def all_widgets(widget) -> list:
    return [widget] + [w for child in getattr(widget, "children", ()) for w in all_widgets(child)]


@pytest.mark.slow
def test_the_defaults_give_a_good_first_run_on_the_paper_robot(dashboards):
    """Press Start with the defaults (the lab's settings, cl.LAB_SETTINGS) on the paper's robot
    with its sensor noise: the greedy gait walks forward on the noise-free table within 300
    steps (the paper's 30 s) in most seeds (tests/learning has the lab's own figure)."""
    pytest.importorskip("crawlerlib.learning.settings", reason="the defaults are cl.LAB_SETTINGS")
    forward = 0
    seeds = range(40)
    table = cl.recorded_robot()
    for seed in seeds:
        d = dashboards(cl.recorded_robot(noise=1.5, seed=seed), seed=seed, name="first-run")
        d.run(300)
        forward += cl.greedy_cycle(d.Q, table, start=d.env.state).reward_per_step > 0
    assert forward / len(seeds) >= 0.85, forward
    assert LearningDashboard.__init__.__kwdefaults__["speed"] == 20


@pytest.mark.parametrize("options, message", [
    ({"policy": "x"}, "policy must be one of 'ε-greedy', 'Softmax', 'Greedy', 'Human trainer', 'VDBE', "
                      "got 'x'"),
    ({"algorithm": "TD"}, "algorithm must be one of .*got 'TD'"),
    ({"gamma": 1.5}, "gamma must be between 0 and 0.999, got 1.5"),
    ({"alpha": 0}, "alpha must be between 0.01 and 1, got 0"),
    ({"epsilon": 1.5}, "epsilon must be between 0 and 1, got 1.5"),
    ({"temperature": 0}, "temperature must be between 0.01 and 100, got 0"),
    ({"lam": -0.1}, "lam must be between 0 and 1, got -0.1"),
    ({"steps": 0}, "steps must be between 1 and 1e\\+07, got 0"),
    ({"speed": -5}, "speed must be between 0 and 1000, got -5"),
    ({"Q": "table"}, "Q must be a QTable"),
])
def test_a_wrong_argument_is_refused_with_its_name_and_range(dashboards, options, message):
    with pytest.raises(ValueError, match=message):
        dashboards(CrawlerSim(), **options)


def test_a_wrong_environment_or_q_table_size_is_refused(dashboards):
    with pytest.raises(ValueError, match="env must be an environment .* got 'x'"):
        dashboards("x")
    with pytest.raises(ValueError, match="Q is for a 2 × 2 world, this world is 5 × 5"):
        dashboards(CrawlerSim(), Q=cl.QTable(cl.GridWorld(2, 2)))


def test_a_refused_argument_leaves_the_previous_dashboard_open(dashboards):
    first = dashboards(CrawlerSim(), name="kept")
    with pytest.raises(ValueError):
        dashboards(CrawlerSim(), name="kept", policy="x")
    assert not first._closed


def test_gamma_up_to_0_999_is_kept_not_clamped(dashboards):
    d = dashboards(CrawlerSim(), gamma=0.995)
    assert d.gamma_slider.value == 0.995 and d.learner.gamma == 0.995


def test_keys_over_the_robot_steer_the_human_trainer_and_say_when_they_are_on(dashboards):
    d = dashboards(cl.recorded_robot(), seed=3)
    area = d.key_area
    assert area.events is not None and area.events.source is area.widget
    assert set(area.events.watched_events) == {"keydown", "mouseenter", "mouseleave"}
    assert area.events.prevent_default_action  # no page scroll, no JupyterLab shortcut
    assert "point here to steer" in area.label.value
    area.handle({"type": "mouseenter"})
    assert "keys on" in area.label.value
    for key in ("ArrowDown", "s", "S"):  # A0 → A1 → A2 → A3
        press(d, key)
    assert d.env.label(d.env.state) == "A3" and d.policy_dropdown.value == "Human trainer"
    d.key_area.handle({"type": "keydown", "key": "Ä", "code": "KeyD"})  # W A S D by position
    assert d.env.label(d.env.state) == "B3"
    press(d, "s", ctrlKey=True)  # Ctrl+S is not a move
    press(d, "x")
    assert d.env.label(d.env.state) == "B3" and d.experiment.total_steps == 4
    area.handle({"type": "mouseleave"})
    assert "point here to steer" in area.label.value


def test_the_key_area_marks_itself_so_that_notebook7_keeps_its_shortcuts_back():
    """Lumino skips its shortcuts inside an element with data-lm-suppress-shortcuts; the key
    status line carries the snippet that puts it on the key area (checked in a browser by
    tests/browser: 'a' over the robot inserts no cell in Notebook 7)."""
    from crawlerlib.ui.events import MARK_AREA, SUPPRESS_SHORTCUTS, KeyArea

    area = KeyArea([], lambda action: None)
    assert SUPPRESS_SHORTCUTS == "data-lm-suppress-shortcuts"
    assert MARK_AREA in area.label.value
    assert "closest('.cl-key-area')" in MARK_AREA
    assert f"setAttribute('{SUPPRESS_SHORTCUTS}','true')" in MARK_AREA
    assert "cl-key-area" in area.widget._dom_classes
    area.handle({"type": "mouseenter"})
    assert MARK_AREA in area.label.value  # still there when the line changes
