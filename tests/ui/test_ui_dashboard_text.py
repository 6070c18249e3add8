"""What the dashboard says is true: the counter, the status line, the gait bars, the robot's
note, the environment's port and surface, and the controls that cannot act are greyed out."""

import re
import time
import types
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from ui_helpers import FAST_ROBOT, wait_for

import crawlerlib as cl
import crawlerlib.ui.dashboard as dashboard_module
from crawlerlib import draw as svg
from crawlerlib.robot.virtual import VirtualRobot
from crawlerlib.ui.dashboard import GAMMAS, _measured
from crawlerlib.worlds.crawler import CrawlerSim

pytestmark = pytest.mark.timeout(60)
NS = {"s": "http://www.w3.org/2000/svg"}
A = cl.Action


class Clock:
    """The dashboard's clock, moved by hand (the rate read-out is per second of this clock)."""

    def __init__(self, now=100.0):
        self.now = now

    def __call__(self):
        return self.now


def distance(d) -> str:
    return ET.fromstring(d.robot_view.value).find(".//s:text[@class='distance']", NS).text


def test_the_rate_is_only_shown_while_running_and_starts_again_after_reset(dashboards, monkeypatch):
    clock = Clock()
    monkeypatch.setattr(dashboard_module, "time", types.SimpleNamespace(monotonic=clock, sleep=time.sleep))
    d = dashboards(cl.recorded_robot(), seed=0, policy="Human trainer")
    d.start()  # the human trainer waits in the background
    for move in (A.DOWN, A.DOWN, A.DOWN):
        d.policies["Human trainer"].push(move)
    wait_for(lambda: d.experiment.total_steps == 3)
    clock.now += 2.0
    d.redraw()
    assert "2 steps/s" in d.counter.value  # 3 steps in 2 s, rounded
    d.pause()
    assert "steps/s" not in d.counter.value  # nothing runs while paused
    d.reset()
    d.start()
    clock.now += 2.0
    d.redraw()
    assert "0 steps/s" in d.counter.value and "-" not in d.counter.value  # was "-2 steps/s"
    d.pause()


def test_after_reset_the_robot_is_drawn_at_the_start(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=0, epsilon=0.0, initial=20)
    d.run(200)
    assert distance(d) != "distance 0.0 cm"
    d.reset()
    assert distance(d) == "distance 0.0 cm" and "at the start" in d.robot_view.value
    d.run(1)
    assert "last move" in d.robot_view.value


def test_the_note_says_what_a_reward_is_in_centimetres(dashboards):
    d = dashboards(cl.recorded_robot(), seed=0)
    for move in (A.DOWN, A.DOWN, A.DOWN, A.RIGHT):  # A3 → B3: +17 ticks
        d.push(move)
    tick = d._poses.tick_length(d.env)  # the stand-in crawler's encoder tick
    assert 0 < tick < 1
    assert f"last move RIGHT: 17 ticks = {17 * tick:+.2f} cm" in d.robot_view.value


def test_the_status_line_says_what_is_happening(dashboards):
    d = dashboards(cl.recorded_robot(), seed=1)
    assert d.status.value and d.status.layout.min_height  # there from the start: nothing jumps
    assert "ready" in d.status.value
    d.set_policy("Human trainer")
    d.start()
    assert "waiting for your move" in d.status.value
    d.pause()
    d.evaluate_greedily()
    assert "evaluating greedily (learning off)" in d.status.value
    d.start()
    assert "evaluating greedily (learning off) in the simulation" in d.status.value
    assert "learning in" not in d.status.value
    d.pause()
    d.set_learning(True)
    d.set_policy("ε-greedy")
    d.run(7)
    for n in range(8, 13):  # Pause, then Step: the status follows each step
        d.step_button.click()
        assert f"paused at step {n}" in d.status.value
    d.set_learning(False)
    assert "learning off" in d.status.value and "paused at step 12" in d.status.value


def test_a_slow_step_shows_pausing_and_stopping_until_it_is_true(dashboards):
    import threading

    inside, release = threading.Event(), threading.Event()

    class Slow(cl.GridWorld):
        def step(self, action):
            inside.set()
            release.wait(5)
            return super().step(action)

    d = dashboards(Slow(5, 5), seed=2)
    d.start()
    assert inside.wait(5)
    assert d.runner.pause(timeout=0.05) is False
    assert "pausing" in d.status.value
    d.step_button.click()  # refused while the step still runs
    assert "still running" in d.status.value
    assert d.runner.stop(timeout=0.05) is False
    assert "stopping" in d.status.value
    release.set()
    wait_for(lambda: d.runner.stopped)
    wait_for(lambda: "stopped" in d.status.value)


def test_gait_bars_and_hint_only_where_they_mean_something(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=3)
    d.run(20)
    assert d.gait_view.layout.visibility == "visible" and d.hint.layout.visibility == "visible"
    d.set_learning(False)
    assert d.gait_view.layout.visibility == "hidden" and d.hint.layout.visibility == "hidden"
    d.set_learning(True)
    assert d.gait_view.layout.visibility == "visible"


def test_a_robot_not_yet_measured_shows_best_not_measured_yet(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=4)
    d.use_environment("Virtual robot")
    d.redraw()
    assert "best: not measured yet" in d.gait_view.value and "0.00" not in d.gait_view.value
    assert d.hint.layout.visibility == "hidden"


def test_a_gait_is_measured_when_the_robot_tried_each_of_its_moves():
    robot = types.SimpleNamespace(rows=5, cols=5, move_counts=np.zeros((25, 4), int))
    gait = cl.Gait(["A3", "B3", "B4", "A4"], 5.75)
    assert not _measured(gait, robot)
    for cell, move in (("A3", A.RIGHT), ("B3", A.DOWN), ("B4", A.LEFT)):
        robot.move_counts[cl.recorded_robot().state_index(cell), move] = 2
    assert not _measured(gait, robot)  # A4 ↑ still untried
    robot.move_counts[cl.recorded_robot().state_index("A4"), A.UP] = 1
    assert _measured(gait, robot)
    assert _measured(gait, CrawlerSim())  # a simulation knows every move


def test_the_virtual_robot_shows_its_port_and_only_the_serial_robot_its_baud_rate(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=5)
    assert d.serial_row.layout.display == "none" and d.connect_button.layout.display == "none"
    d.use_environment("Virtual robot")
    url = d.environments.virtual.url
    assert url and url in d.environment_status.value and "baud" not in d.environment_status.value
    d.environment_buttons.value = "Serial robot"
    assert d.serial_row.layout.display is None and d.connect_button.layout.display is None
    d.environment_buttons.value = "Simulation"
    assert d.serial_row.layout.display == "none"


def test_the_serial_robot_shows_its_port_and_baud_rate(dashboards):
    with VirtualRobot(cl.recorded_robot(), transport="tcp", move_time=0, start="A3") as robot:
        d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=6)
        d.use_environment("Serial robot", port=robot.url, baudrate=19200)
        assert f"on {robot.url} at 19200 baud" in d.environment_status.value
        assert d.surface_buttons.disabled  # a real robot's ground is moved by hand


def test_the_surface_control_puts_the_simulator_and_the_virtual_robot_on_grass(dashboards):
    sim = CrawlerSim(noise=0.0, seed=0)
    d = dashboards(sim, seed=7)
    assert d.surface_buttons.value == "tar" and not d.surface_buttons.disabled
    tar_table = sim.to_gridworld().rewards.copy()
    d.surface_buttons.value = "grass"
    assert sim.surface == "grass" and "grass" in d.status.value
    assert not np.array_equal(sim.to_gridworld().rewards, tar_table)  # the best gait's world changed
    d.use_environment("Virtual robot")  # the recorded robot's table
    recorded = d.environments.virtual.world
    if not hasattr(recorded, "set_surface"):  # a reward table is swapped for the table on grass
        assert not np.array_equal(recorded.rewards, cl.recorded_robot().rewards)
    assert not d.surface_buttons.disabled
    d.surface_buttons.value = "tar"
    on_tar = d.environments.virtual.world
    assert getattr(on_tar, "surface", "tar") == "tar" and sim.surface == "grass"
    if not hasattr(on_tar, "set_surface"):
        assert np.array_equal(on_tar.rewards, cl.recorded_robot().rewards)
    d.run(5)  # the robot walks on
    d.use_environment("Simulation")  # one Surface setting: the simulation follows it
    assert d.surface_buttons.value == "tar" and sim.surface == "tar"


def test_a_simulated_virtual_body_changes_its_own_ground(dashboards):
    body = CrawlerSim(noise=0.0, seed=1)
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=7, virtual_options={**FAST_ROBOT, "world": body})
    d.use_environment("Virtual robot")
    d.set_surface("grass")
    assert body.surface == "grass" and d.environments.virtual.world is body


def test_a_world_without_a_surface_greys_the_control_out(dashboards):
    d = dashboards(cl.recorded_robot(), seed=8)
    assert d.surface_buttons.disabled
    with pytest.raises(ValueError, match="no surface"):
        d.set_surface("grass")


def test_impossible_moves_are_greyed_out(dashboards):
    d = dashboards(cl.recorded_robot(), seed=9)
    buttons = d.move_buttons
    assert buttons[A.LEFT].disabled and buttons[A.UP].disabled  # A0: the top left corner
    assert not buttons[A.RIGHT].disabled and not buttons[A.DOWN].disabled
    d.push(A.RIGHT)  # B0
    assert not buttons[A.LEFT].disabled and buttons[A.UP].disabled


def test_the_gamma_slider_stops_at_round_values_and_keeps_a_given_one(dashboards):
    d = dashboards(cl.recorded_robot(), gamma=0.93)
    values = [value for _, value in d.gamma_slider.options]
    assert 0.5 in values and 0.9 in values and 0.999 in values and 0.93 in values
    assert values == sorted(values) and set(GAMMAS) <= set(values)
    d.gamma_slider.value = 0.5
    assert d.learner.gamma == 0.5


def test_the_share_of_a_gait_that_walks_backwards_is_said_in_words():
    text = svg.gait_bars(cl.Gait(["A3", "B3"], -2.5), cl.Gait(["A3", "B3", "B4", "A4"], 5.75))
    share = ET.fromstring(text).find(".//s:text[@class='share']", NS).text
    assert share == "walks backwards (-2.50 per step)"
    text = svg.gait_bars(cl.Gait(["A3", "B3"], 2.875), cl.Gait(["A3", "B3", "B4", "A4"], 5.75))
    assert ET.fromstring(text).find(".//s:text[@class='share']", NS).text == "50% of the best gait"


def test_a_log_axis_never_shows_zero():
    text = svg.line_chart([([20.0, 2.0, 1e-3, 1e-7], "#000", "residual")], log=True)
    ticks = [t.text for t in ET.fromstring(text).iter(f"{{{NS['s']}}}text") if t.get("text-anchor") == "end"]
    assert "0" not in ticks and "1e-07" in ticks and "20" in ticks


def test_the_stepper_residual_axis_reads_its_smallest_residual():
    stepper = cl.ui.ValueIterationStepper(cl.recorded_robot(), gamma=0.9)
    stepper.run(200)
    smallest = min(stepper.residuals)
    ticks = [t.text for t in ET.fromstring(stepper.residual_plot.value).iter(f"{{{NS['s']}}}text")
             if t.get("text-anchor") == "end"]
    assert f"{smallest:.2g}" in ticks and "0" not in ticks


def test_counter_and_status_never_show_a_negative_rate_or_stale_step(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=10)
    d.run(30)
    d.reset()
    assert not re.search(r"-\d+ steps/s", d.counter.value)
    assert "step 0" in d.counter.value


def test_vdbe_acts_and_watches_only_while_it_is_the_policy(dashboards):
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=11, policy="VDBE")
    vdbe = d.policies["VDBE"]
    assert isinstance(vdbe, cl.VDBE) and vdbe in d.agent.observers and d.learner in d.agent.observers
    assert not d.sigma_slider.disabled and d.epsilon_slider.disabled
    d.run(300)
    assert vdbe.epsilons.min() < 1.0  # ε fell where the values settled
    assert "ε here" in d.counter.value
    d.sigma_slider.value = 10.0
    assert vdbe.sigma == pytest.approx(10.0)
    d.set_policy("ε-greedy")
    assert vdbe not in d.agent.observers and d.sigma_slider.disabled
    d.set_policy("VDBE")
    d.reset()
    fresh = d.policies["VDBE"]
    assert fresh is not vdbe and np.all(fresh.epsilons == 1.0) and fresh.sigma == pytest.approx(10.0)
    assert d.agent.policy is fresh and fresh in d.agent.observers and vdbe not in d.agent.observers


class FakeFit:
    """What fit_crawler returns, made at once (the real search is the simulator's tests' job)."""

    def __init__(self, calls):
        self.calls = calls

    def __call__(self, table, *, counts=None, seed=0, progress=False):
        self.calls.append((np.array(table), np.array(counts), seed))
        sim = CrawlerSim(table.shape[0], table.shape[1], noise=0.0, surface="grass")
        return types.SimpleNamespace(sim=sim, mae=1.25, _repr_html_=lambda: "<b>fit: 1.25 ticks</b>")


def test_fit_simulator_fits_what_the_robot_measured_and_offers_it(dashboards, monkeypatch):
    import crawlerlib.worlds.fitting as fitting

    calls = []
    monkeypatch.setattr(fitting, "fit_crawler", FakeFit(calls))
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=12)
    with pytest.raises(ValueError, match="nothing measured on a robot"):
        d.fit_simulator()
    d.use_environment("Virtual robot")
    robot = d.env
    d.run(40)
    counts = robot.move_counts.reshape(5, 5, 4).copy()
    means = robot.reward_sums.reshape(5, 5, 4) / np.maximum(counts, 1)
    d.use_environment("Simulation")  # what the robot measured is kept
    result = d.fit_simulator(seed=3)
    table, given_counts, seed = calls[-1]
    assert seed == 3 and np.array_equal(given_counts, counts) and given_counts.sum() == 40
    assert np.all(np.isnan(table[counts == 0])) and np.allclose(table[counts > 0], means[counts > 0])
    assert "Fitted simulation" in d.environment_buttons.options and "1.25 ticks" in d.fit_status.value
    d.environment_buttons.value = "Fitted simulation"
    assert d.env is result.sim and d.environments.kind == "Fitted simulation"
    assert d.surface_buttons.disabled  # on the ground fitted to the robot
    assert not d.environments.connected
    d.run(10)
    assert d.experiment.total_steps == 50  # the Q-table went on learning in the fitted simulator
    d.environment_buttons.value = "Simulation"
    assert d.env is d.environments.simulation


def test_the_fit_button_fits_in_the_background(dashboards, monkeypatch):
    import crawlerlib.worlds.fitting as fitting

    calls = []
    monkeypatch.setattr(fitting, "fit_crawler", FakeFit(calls))
    d = dashboards(CrawlerSim(noise=0.0, seed=0), seed=13)
    d.fit_button.click()
    assert "nothing measured" in d.status.value and calls == []
    d.use_environment("Virtual robot")
    d.run(10)
    d.fit_button.click()
    wait_for(lambda: "Fitted simulation" in d.environment_buttons.options)
    wait_for(lambda: not d.fit_button.disabled)
    assert len(calls) == 1 and d.environments.kind == "Virtual robot"


def test_without_ipyevents_the_buttons_still_work_and_the_key_line_says_why(dashboards, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "ipyevents", None)  # not installed
    d = dashboards(cl.recorded_robot(), seed=14)
    assert d.key_area.events is None and "pip install ipyevents" in d.key_area.label.value
    d.move_buttons[A.DOWN].click()
    assert d.experiment.total_steps == 1
    editor = cl.ui.RewardEditor(cl.recorded_robot())
    assert editor.clicks.events is None
    editor.cell_dropdown.value = "B3"
    assert editor.selected == "B3"
