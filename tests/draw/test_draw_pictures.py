"""The SVG pictures are strings: check that they show what they should."""

import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib import draw as svg
from crawlerlib.learning.evaluation import Gait
from crawlerlib.worlds.crawler import CrawlerSim

NS = {"s": "http://www.w3.org/2000/svg"}


def parse(text: str) -> ET.Element:
    """Every picture must be well-formed XML (a browser would show nothing otherwise)."""
    return ET.fromstring(text)


def cell(root: ET.Element, label: str) -> ET.Element:
    found = root.findall(f".//s:g[@data-cell='{label}']", NS)
    assert len(found) == 1, f"expected one group for {label}, found {len(found)}"
    return found[0]


def numbers(group: ET.Element) -> dict[str, str]:
    """The numbers of a cell by side: {'up': '0', 'right': '17', ...}."""
    out = {}
    for text in group.findall("s:text", NS):
        sides = [c[3:] for c in text.get("class", "").split() if c in
                 ("cl-up", "cl-down", "cl-left", "cl-right")]
        if sides:
            out[sides[0]] = text.text
    return out


def test_reward_table_shows_the_recorded_robot_like_the_editor():
    world = cl.recorded_robot()
    root = parse(svg.reward_table(world))
    # A3: Up -5, Left impossible (column A), Right 17, Down 19 (paper's Fig. 5)
    assert numbers(cell(root, "A3")) == {"up": "-5", "right": "17", "down": "19"}
    assert numbers(cell(root, "D2")) == {"up": "-3", "left": "-10", "right": "12", "down": "17"}
    # A0 has no up and no left move: nothing is drawn there
    assert set(numbers(cell(root, "A0"))) == {"down", "right"}
    texts = [t.text for t in root.iter(f"{{{NS['s']}}}text")]
    for letter in "ABCDE":
        assert letter in texts
    for row in "01234":
        assert row in texts


def test_reward_colours_follow_the_sign():
    world = cl.recorded_robot()
    root = parse(svg.reward_table(world))
    classes = {t.text: t.get("class") for t in cell(root, "B3").findall("s:text", NS)}
    assert "cl-pos" in classes["20"] and "cl-neg" in classes["-9"]


def test_selected_current_terminal_start_and_walls():
    world = cl.GridWorld(3, 4, terminals=["D2"], start="B1")
    world.set_wall("B1", "RIGHT")
    root = parse(svg.reward_table(world, selected="C0", current=(2, 0)))
    assert "selected" in cell(root, "C0").get("class")
    assert "current" in cell(root, "A2").get("class")
    assert "terminal" in cell(root, "D2").get("class")
    assert "start" in cell(root, "B1").get("class")
    walls = {(w.get("data-cell"), w.get("data-side")) for w in root.iter(f"{{{NS['s']}}}line")
             if w.get("class") == "wall"}
    assert walls == {("B1", "RIGHT"), ("C1", "LEFT")}
    # a walled move is impossible, so it shows no number
    assert "right" not in numbers(cell(root, "B1"))
    # one selection outline, around C0
    selection = root.findall(".//s:rect[@class='selection']", NS)
    assert len(selection) == 1


def test_live_mode_draws_unobserved_rewards_pale():
    world = cl.recorded_robot()
    observed = np.zeros((25, 4), dtype=bool)
    observed[world.state_index("A3"), cl.Action.RIGHT] = True
    root = parse(svg.reward_table(world, observed=observed))
    classes = {t.text: t.get("class") for t in cell(root, "A3").findall("s:text", NS)}
    assert "cl-pos" in classes["17"] and "cl-pale" in classes["19"]


def test_gaits_are_drawn_as_arrowed_cycles_with_a_legend():
    world = cl.recorded_robot()
    best = cl.best_gait(world)
    learned = Gait(["A3", "B3"], 4.5)
    text = svg.reward_table(world, gaits={"learned": learned, "best": best})
    root = parse(text)
    lines = [e for e in root.iter(f"{{{NS['s']}}}line") if e.get("class") == "gait"]
    assert sum(e.get("data-gait") == "best" for e in lines) == len(best.cells) == 4
    assert sum(e.get("data-gait") == "learned" for e in lines) == 2
    legend = " ".join(t.text or "" for t in root.iter(f"{{{NS['s']}}}text") if t.get("class") == "legend")
    assert "A3 → B3 → B4 → A4 → A3" in legend and "5.75 per step" in legend
    assert "4.50 per step" in legend


def test_q_values_show_the_four_values_and_the_greedy_arrow():
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    s = world.state_index("B3")
    Q[s] = [1.0, 2.5, -3.0, 7.25]
    root = parse(svg.q_values(Q, world, selected="B3"))
    b3 = cell(root, "B3")
    assert numbers(b3) == {"up": "1", "down": "2.5", "left": "-3", "right": "7.2"}
    arrows = [t for t in b3.findall("s:text", NS) if t.get("class") == "greedy"]
    assert [a.get("data-action") for a in arrows] == ["RIGHT"] and arrows[0].text == "→"
    # cells whose possible actions are all equal (nothing learned) get no arrow
    assert not [t for t in cell(root, "C0").findall("s:text", NS) if t.get("class") == "greedy"]


def test_q_values_without_a_world_use_the_table_shape():
    Q = np.zeros((6, 4))
    Q[4, 1] = 1.0
    root = parse(svg.q_values(Q, rows=2, cols=3))
    assert len(root.findall(".//s:g[@data-cell]", NS)) == 6


def test_state_values_heat_map_with_ties_shows_every_best_arrow():
    world = cl.GridWorld(3, 3)
    V = np.arange(9.0) - 4
    Q = np.zeros((9, 4))
    Q[world.state_index("B1")] = [5, 0, 5, 1]     # UP and LEFT tie
    Q[world.state_index("A0")] = [0, 1, 0, 2]     # RIGHT
    root = parse(svg.state_values(V, world, Q=np.where(world.valid, Q, -np.inf)))
    values = {g.get("data-cell"): g.find("s:text[@class='value']", NS).text
              for g in root.findall(".//s:g[@data-cell]", NS)}
    assert values["A0"] == "-4" and values["C2"] == "4"
    arrows = {g.get("data-cell"): sorted(t.get("data-action")
                                         for t in g.findall("s:text[@class='greedy']", NS))
              for g in root.findall(".//s:g[@data-cell]", NS)}
    assert arrows["B1"] == ["LEFT", "UP"]
    assert arrows["A0"] == ["RIGHT"]
    assert arrows["C2"] == []  # all possible actions equal: nothing to point at


@pytest.mark.parametrize("value, text", [(17, "17"), (-3.0, "-3"), (2.345, "2.3"), (123.4, "123"),
                                         (-0.04, "0"), (0.35, "0.3"), (float("inf"), "∞")])
def test_number(value, text):
    assert svg.number(value) == text


def test_colour_scale_goes_from_red_over_white_to_green():
    assert svg.color(0, 1) == "#ffffff"
    assert svg.color(1, 1) == "#43a047"
    assert svg.color(-5, 1) == "#e53935"
    assert list(svg.colors(np.array([-1.0, 0.0, 1.0]), 1.0)) == ["#e53935", "#ffffff", "#43a047"]


def test_running_average_and_reward_plot():
    rewards = [0, 2, 4, 6]
    assert np.allclose(svg.running_average(rewards, 2), [0, 1, 3, 5])
    root = parse(svg.reward_plot(np.arange(500.0), window=10, last=300))
    series = root.findall(".//s:polyline[@class='series']", NS)
    assert [s.get("data-label") for s in series] == ["reward", "average of 10"]
    assert len(series[0].get("points").split()) == 300
    assert "step 500" in " ".join(t.text or "" for t in root.iter(f"{{{NS['s']}}}text"))
    parse(svg.reward_plot([]))  # an empty plot is still a picture


def test_line_chart_log_scale_skips_non_positive_values():
    root = parse(svg.line_chart([([10.0, 1.0, 0.1, 0.0], "#000", "residual")], log=True))
    (series,) = root.findall(".//s:polyline", NS)
    assert len(series.get("points").split()) == 3


def test_gait_bars_compare_the_learned_gait_with_the_best():
    best = Gait(["A3", "B3", "B4", "A4"], 5.75)
    learned = Gait(["B3", "B4"], 2.875)
    root = parse(svg.gait_bars(learned, best))
    bars = {r.get("data-gait"): float(r.get("width")) for r in root.findall(".//s:rect[@class='bar']", NS)}
    assert bars["learned"] == pytest.approx(bars["best"] / 2, abs=0.1)
    share = root.find(".//s:text[@class='share']", NS).text
    assert share == "50% of the best gait"
    parse(svg.gait_bars(None, best))


def test_robot_is_drawn_from_the_simulator_pose_and_animates_a_move():
    env = CrawlerSim()
    env.reset()
    still = parse(svg.robot(env.pose()))
    assert still.find(".//s:animate", NS) is None
    for action in (cl.Action.DOWN,) * 4 + (cl.Action.RIGHT,):  # down to the ground, then a stroke
        env.step(action)
    moving = svg.robot(env.last_poses, duration=0.3)
    root = parse(moving)
    body = root.find(".//s:polygon[@class='body']", NS)
    animation = body.find("s:animate", NS)
    assert animation is not None and animation.get("dur") == "0.300s"
    assert len(animation.get("values").split(";")) == len(env.last_poses)
    distance = root.find(".//s:text[@class='distance']", NS).text
    assert distance == f"distance {env.body_x:.1f} cm" and env.body_x > 0
    # the arm ends at the tip of the last pose
    arm_points = root.find(".//s:polyline[@class='arm']", NS).get("points").split()
    tip = root.find(".//s:circle[@class='tip']", NS)
    assert arm_points[-1] == f"{tip.get('cx')},{tip.get('cy')}"


def test_robot_pose_changes_the_picture():
    env = CrawlerSim()
    env.reset()
    before = svg.robot(env.pose(), duration=0)
    env.step(cl.Action.DOWN)
    after = svg.robot(env.pose(), duration=0)
    arm = re.compile(r'class="arm" points="([^"]+)"')
    assert arm.search(before).group(1) != arm.search(after).group(1)


def test_text_is_escaped():
    root = parse(svg.line_chart([([1, 2], "#000", "<a & b>")], title="x < y"))
    assert root.find(".//s:tspan", NS).text == "■ <a & b>"
    assert "x < y" in [t.text for t in root.iter(f"{{{NS['s']}}}text")]


def test_svg_module_needs_no_ipywidgets():
    import subprocess
    import sys

    code = ("import sys, crawlerlib.draw as s, crawlerlib as cl; s.reward_table(cl.recorded_robot()); "
            "assert 'ipywidgets' not in sys.modules and 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_reward_plot_counts_real_steps_when_it_holds_only_the_latest_rewards():
    root = parse(svg.reward_plot(np.arange(2000.0), last=300, steps=33_927))
    texts = [t.text or "" for t in root.iter(f"{{{NS['s']}}}text")]
    assert any("step 33927 ·" in t for t in texts)
    assert "33628" in texts and "33927" in texts  # the x axis: the last 300 real step numbers
    with pytest.raises(ValueError, match="steps must be at least"):
        svg.reward_plot([1.0, 2.0], steps=1)


#: Character widths in em of DejaVu Sans, the widest of the usual sans-serif fonts.
_EM = {"-": 0.37, ".": 0.32}


def _extent(text: ET.Element, font: float) -> tuple[float, float, float, float]:
    """The box (x0, y0, x1, y1) a number's text covers."""
    x, y = float(text.get("x")), float(text.get("y"))
    width = font * sum(_EM.get(ch, 0.64) for ch in text.text)
    side = text.get("class", "")
    x0 = x if "cl-left" in side else x - width if "cl-right" in side else x - width / 2
    return x0, y - 0.73 * font, x0 + width, y


def test_q_values_arrow_sits_in_the_middle_clear_of_the_four_numbers():
    """Every cell's greedy arrow is on a disc at the cell's centre, and no number (up to four
    characters, like -0.7 or -12) reaches into that disc or into another number."""
    world = CrawlerSim().to_gridworld()
    Q = cl.QTable(world)
    rng = np.random.default_rng(0)
    wide = [-0.7, -4.3, 12.0, -12.0, -100.0, 7.1, 45.0]  # the widest short numbers
    Q.values[...] = np.where(world.valid, rng.choice(wide, Q.values.shape), 0)
    text = svg.q_values(Q, world, gaits={"learned": cl.best_gait(world)})
    root = parse(text)
    font = float(root.find(".//s:g[@font-size]", NS).get("font-size"))
    checked = 0
    for group in root.findall(".//s:g[@data-cell]", NS):
        badge = group.find("s:circle[@class='greedy-badge']", NS)
        arrow = group.find("s:text[@class='greedy']", NS)
        if arrow is None:
            continue
        cx, cy, r = (float(badge.get(k)) for k in ("cx", "cy", "r"))
        assert float(arrow.get("x")) == pytest.approx(cx)
        boxes = [_extent(t, font) for t in group.findall("s:text", NS) if t.get("class") != "greedy"
                 and "cl-" in (t.get("class") or "")]
        assert len(boxes) >= 2
        for x0, y0, x1, y1 in boxes:
            nearest_x, nearest_y = min(max(cx, x0), x1), min(max(cy, y0), y1)
            assert math.hypot(nearest_x - cx, nearest_y - cy) > r, (group.get("data-cell"), x0, x1, r)
        for i, a in enumerate(boxes):
            for b in boxes[i + 1:]:
                assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], group.get("data-cell")
        checked += 1
    assert checked >= 20
    # the gait lines are drawn before (under) the numbers, so no line hides a number
    assert text.index('class="gait"') < text.index('class="cl-up')


def test_grid_numbers_have_a_halo_and_are_drawn_over_the_gaits():
    world = cl.recorded_robot()
    text = svg.reward_table(world, gaits={"best": cl.best_gait(world)})
    assert "paint-order:stroke" in text
    assert text.index('class="gait"') < text.index('class="cl-')
    values = svg.state_values(np.zeros(25), world, gaits={"best": cl.best_gait(world)})
    assert values.index('class="gait"') < values.index('class="value"')


def test_the_apps_share_one_error_style():
    """One error template (svg.ERROR_HTML), escaped; no app keeps its own copy."""
    import crawlerlib.ui.dashboard as dashboard
    import crawlerlib.ui.editor as editor
    import crawlerlib.ui.stepper as stepper

    assert svg.error_html("a < b") == svg.ERROR_HTML.format("a &lt; b")
    for module in (dashboard, editor, stepper):
        assert not hasattr(module, "_ERROR")
        assert "c62828" not in open(module.__file__, encoding="utf-8").read()
