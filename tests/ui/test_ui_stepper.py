"""Value iteration one sweep per click, driven headless."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib.ui.stepper import ValueIterationStepper

NS = {"s": "http://www.w3.org/2000/svg"}


def values_in_picture(stepper) -> dict[str, str]:
    root = ET.fromstring(stepper.picture.value)
    return {g.get("data-cell"): g.find("s:text[@class='value']", NS).text
            for g in root.findall(".//s:g[@data-cell]", NS)}


def test_one_sweep_per_click():
    stepper = ValueIterationStepper(cl.recorded_robot(), gamma=0.9)
    assert stepper.history == [] and set(values_in_picture(stepper).values()) == {"0"}
    stepper.sweep_button.click()
    assert len(stepper.history) == 1
    # after one sweep V(s) is the best immediate reward: A3 → B3 earns 17, B3 → B4 earns 20
    assert values_in_picture(stepper)["A3"] == "19"
    assert values_in_picture(stepper)["B3"] == "20"
    stepper.sweep_button.click()
    assert len(stepper.history) == 2
    assert "sweep 2" in stepper.status.value
    assert stepper.residuals[1] < stepper.residuals[0]


def test_sweeps_converge_to_value_iteration_and_to_the_best_gait():
    world = cl.recorded_robot()
    stepper = ValueIterationStepper(world, gamma=0.9)
    stepper.run(300)
    V, Q = cl.value_iteration(world, 0.9)
    assert np.allclose(stepper.V, V, atol=1e-6)
    assert stepper.residuals[-1] < 1e-8 and "converged" in stepper.status.value
    assert stepper.gait().cells == stepper.best().cells == ["A3", "B3", "B4", "A4"]
    bars = ET.fromstring(stepper.gait_view.value)
    assert bars.find(".//s:text[@class='share']", NS).text == "100% of the best gait"
    # the residual plot shows one point per sweep
    (series,) = ET.fromstring(stepper.residual_plot.value).findall(".//s:polyline", NS)
    assert len(series.get("points").split()) == 300 - sum(r <= 0 for r in stepper.residuals)


def test_greedy_arrows_follow_the_last_sweep():
    stepper = ValueIterationStepper(cl.recorded_robot(), gamma=0.9)
    stepper.run(100)
    root = ET.fromstring(stepper.picture.value)
    path = ".//s:g[@data-cell='A3']/s:text[@class='greedy']"
    arrows = [t.get("data-action") for t in root.findall(path, NS)]
    assert arrows == ["RIGHT"]


def test_moving_gamma_starts_again_and_a_near_sighted_robot_walks_a_worse_gait():
    stepper = ValueIterationStepper(cl.recorded_robot(), gamma=0.9)
    stepper.run(5)
    stepper.gamma_slider.value = 0.1
    assert stepper.history == [] and stepper.gamma == 0.1
    stepper.run(100)
    assert stepper.gait().reward_per_step < stepper.best().reward_per_step


def test_gamma_one_without_terminal_states_is_explained_in_the_status_line():
    stepper = ValueIterationStepper(cl.recorded_robot())
    stepper.gamma_slider.value = 1.0
    assert "gamma must be less than 1" in stepper.status.value
    stepper.sweep_button.click()  # does nothing, raises nothing
    assert stepper.history == []
    stepper.gamma_slider.value = 0.5
    stepper.sweep()
    assert len(stepper.history) == 1


def test_play_ticks_sweep_and_reset_clears():
    stepper = ValueIterationStepper(cl.GridWorld(3, 3, np.ones((3, 3, 4))), gamma=0.5)
    stepper.play.value = 1
    stepper.play.value = 2
    assert len(stepper.history) == 2
    stepper.reset_button.click()
    assert stepper.history == [] and not stepper.V.any() and stepper.Q is None
    assert repr(stepper) == "ValueIterationStepper(γ=0.5, 0 sweeps)"


def test_stable_css_classes_for_the_browser_tests():
    stepper = ValueIterationStepper(cl.recorded_robot())
    assert "cl-vi-stepper" in stepper.widget._dom_classes
    assert "cl-sweep" in stepper.sweep_button._dom_classes and "cl-play" in stepper.play._dom_classes
    assert "cl-vi-status" in stepper.status._dom_classes


@pytest.mark.parametrize("gamma, allowed", [(2, "between 0 and 1, got 2"), (-3, "between 0 and 1, got -3"),
                                            ("0.9", "a number")])
def test_a_wrong_gamma_is_refused_before_the_slider_clamps_it(gamma, allowed):
    with pytest.raises(ValueError, match=f"gamma must be {allowed}"):
        ValueIterationStepper(cl.recorded_robot(), gamma=gamma)


def test_clicking_a_cell_shows_its_bellman_backup():
    world = cl.recorded_robot()
    stepper = ValueIterationStepper(world, gamma=0.9)
    centre = svg_cell_centre(stepper, 3, 1)
    assert stepper.clicks.handle({"type": "click", "relativeX": centre[0], "relativeY": centre[1]}) == "B3"
    assert stepper.selected == "B3" and "before the first sweep" in stepper.backup.value
    root = ET.fromstring(stepper.picture.value)
    assert "selected" in root.find(".//s:g[@data-cell='B3']", NS).get("class")
    stepper.sweep()  # from V = 0, each move is worth its reward
    text = stepper.backup.value
    up, down, left, right = world.rewards[3, 1]
    assert f"<b>DOWN {down:.2f}</b>" in text and f"UP {up:.2f}" in text and f"LEFT {left:.2f}" in text
    assert f"V = {max(up, down, left, right):.2f}" in text
    stepper.sweep()  # now γ × V of the next cell counts
    q = stepper.Q[3 * world.cols + 1]
    assert f"V = {q[world.valid[3 * world.cols + 1]].max():.2f}" in stepper.backup.value


def svg_cell_centre(stepper, row, col):
    """A cell's centre, read from the drawn grid lines."""
    import re

    path = ET.fromstring(stepper.picture.value).find(".//s:path[@stroke='#b0bec5']", NS).get("d")
    xs = sorted({float(v) for v in re.findall(r"M([\d.]+),[\d.]+V", path)})
    ys = sorted({float(v) for v in re.findall(r"M[\d.]+,([\d.]+)H", path)})
    return round((xs[col] + xs[col + 1]) / 2), round((ys[row] + ys[row + 1]) / 2)
