"""The grid-world editor, driven headless: click, type, and check the world and the picture."""

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib import draw
from crawlerlib.ui.editor import RewardEditor
from crawlerlib.worlds.crawler import CrawlerSim

NS = {"s": "http://www.w3.org/2000/svg"}
A = cl.Action


def cell(editor: RewardEditor, label: str) -> ET.Element:
    root = ET.fromstring(editor.picture.value)
    (group,) = root.findall(f".//s:g[@data-cell='{label}']", NS)
    return group


def side_texts(group: ET.Element) -> dict[str, str]:
    out = {}
    for text in group.findall("s:text", NS):
        for name in text.get("class", "").split():
            if name in ("cl-up", "cl-down", "cl-left", "cl-right"):
                out[name[3:]] = text.text
    return out


def click(editor, label, dx=0.0, dy=0.0):
    """A synthetic ipyevents click at the centre of a cell of the drawing (plus dx, dy pixels)."""
    row, col = cl.worlds.labels.parse_cell(label, editor.world.rows, editor.world.cols)
    x, y = grid_centre(editor.picture.value, row, col)
    return editor.clicks.handle({"type": "click", "relativeX": round(x + dx), "relativeY": round(y + dy)})


def grid_centre(svg_text, row, col):
    """The centre of a cell, read from the drawn grid lines (not from the drawing code)."""
    path = ET.fromstring(svg_text).find(".//s:path[@stroke='#b0bec5']", NS).get("d")
    xs = sorted({float(v) for v in re.findall(r"M([\d.]+),[\d.]+V", path)})
    ys = sorted({float(v) for v in re.findall(r"M[\d.]+,([\d.]+)H", path)})
    return (xs[col] + xs[col + 1]) / 2, (ys[row] + ys[row + 1]) / 2


def test_clicking_a_cell_selects_it_and_fills_the_fields():
    editor = RewardEditor(cl.recorded_robot())
    assert editor.selected == "A0"
    assert click(editor, "B3") == "B3"
    assert editor.selected == "B3"
    fields = {a: f.value for a, f in editor.reward_fields.items()}
    assert fields == {A.UP: -9, A.LEFT: -8, A.RIGHT: 17, A.DOWN: 20}
    assert "selected" in cell(editor, "B3").get("class")
    assert click(editor, "C1", dx=-12, dy=12) == "C1"  # anywhere inside the cell
    assert editor.selected == "C1"
    assert editor.clicks.handle({"type": "click", "relativeX": 2, "relativeY": 2}) is None  # the margin
    assert editor.selected == "C1"
    editor.select("B3")
    assert "selected" not in (cell(editor, "A0").get("class") or "")
    editor.cell_dropdown.value = "D2"
    assert editor.selected == "D2" and editor.reward_fields[A.DOWN].value == 17


def test_typing_a_reward_changes_the_world_and_the_picture():
    world = cl.recorded_robot()
    editor = RewardEditor(world)
    editor.select("C3")
    editor.reward_fields[A.RIGHT].value = 42.0
    assert world.rewards[3, 2, A.RIGHT] == 42.0  # the world is edited in place
    assert side_texts(cell(editor, "C3"))["right"] == "42"
    assert "C3" in editor.status.value
    # impossible moves cannot be edited: column E has no RIGHT move
    editor.select("E3")
    assert editor.reward_fields[A.RIGHT].disabled
    assert not editor.reward_fields[A.LEFT].disabled


def test_walls_terminal_and_start():
    editor = RewardEditor(cl.GridWorld(3, 3))
    editor.select("B1")
    editor.wall_boxes[A.RIGHT].value = True
    world = editor.world
    assert world.walls[1, 1, A.RIGHT] and world.walls[1, 2, A.LEFT]
    assert not world.valid[world.state_index("B1"), A.RIGHT]
    walls = [w for w in ET.fromstring(editor.picture.value).iter(f"{{{NS['s']}}}line")
             if w.get("class") == "wall"]
    assert {(w.get("data-cell"), w.get("data-side")) for w in walls} == {("B1", "RIGHT"), ("C1", "LEFT")}
    editor.terminal_box.value = True
    assert world.terminal[1, 1] and "terminal" in cell(editor, "B1").get("class")
    editor.select("C2")
    editor.start_button.click()
    assert world.start == (2, 2) and "start" in cell(editor, "C2").get("class")
    # the border has no neighbour: its wall boxes are disabled
    assert editor.wall_boxes[A.RIGHT].disabled and editor.wall_boxes[A.DOWN].disabled


def test_resize_keeps_what_fits():
    world = cl.recorded_robot()
    editor = RewardEditor(world)
    editor.rows_field.value, editor.cols_field.value = 4, 6
    editor.resize_button.click()
    new = editor.world
    assert (new.rows, new.cols) == (4, 6)
    assert np.array_equal(new.rewards[:4, :5], world.rewards[:4])
    assert np.all(new.rewards[:, 5] == 0)
    assert editor.cell_dropdown.options[-1] == "F3"
    assert click(editor, "F3") == "F3" and editor.selected == "F3"  # clicks follow the new size
    assert len(ET.fromstring(editor.picture.value).findall(".//s:g[@data-cell]", NS)) == 24


def test_big_grids_are_clicked_and_chosen_in_the_drop_down_too():
    editor = RewardEditor(cl.GridWorld(20, 20))
    assert len(editor.cell_dropdown.options) == 400
    assert click(editor, "S18") == "S18" and editor.selected == "S18"
    editor.cell_dropdown.value = "T19"
    assert "selected" in cell(editor, "T19").get("class")


@pytest.mark.parametrize("name", ["robot.json", "robot.gridworld"])
def test_save_and_load_buttons(tmp_path, name):
    editor = RewardEditor(cl.recorded_robot())
    editor.set_wall("C2", "DOWN")
    editor.set_terminal("E4")
    editor.path_field.value = str(tmp_path / name)
    editor.save_button.click()
    assert (tmp_path / name).exists() and "saved" in editor.status.value
    other = RewardEditor(cl.GridWorld(2, 3))
    other.path_field.value = str(tmp_path / name)
    other.load_button.click()
    assert (other.world.rows, other.world.cols) == (5, 5)
    assert np.array_equal(other.world.rewards, editor.world.rewards)
    assert other.world.walls[2, 2, A.DOWN] and other.world.terminal[4, 4]
    assert len(other.cell_dropdown.options) == 25


def test_a_bad_file_shows_its_error_in_the_status_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    editor = RewardEditor()
    editor.path_field.value = str(bad)
    editor.load_button.click()
    assert "not valid JSON" in editor.status.value and "c62828" in editor.status.value
    editor.path_field.value = str(tmp_path / "missing.json")
    editor.load_button.click()
    assert "missing.json" in editor.status.value
    assert (editor.world.rows, editor.world.cols) == (5, 5)


def test_q_values_tab_with_the_learned_and_the_best_gait():
    world = cl.recorded_robot()
    V, Qv = cl.value_iteration(world, 0.9)
    Q = cl.QTable(world)
    Q.values[...] = np.where(world.valid, Qv, 0.0)
    editor = RewardEditor(world)
    editor.show_q(Q)
    editor.best_box.value = True
    assert editor.view_buttons.value == "q"
    root = ET.fromstring(editor.picture.value)
    assert root.find("s:title", NS).text == "Q-values"
    arrow = root.find(".//s:g[@data-cell='A3']/s:text[@class='greedy']", NS)
    assert arrow.get("data-action") == "RIGHT"
    legends = [t.text for t in root.iter(f"{{{NS['s']}}}text") if t.get("class") == "legend"]
    assert any(t.startswith("learned: A3 → B3 → B4 → A4") for t in legends)
    assert any(t.startswith("best: A3 → B3 → B4 → A4") for t in legends)
    editor.view_buttons.value = "rewards"
    assert ET.fromstring(editor.picture.value).find("s:title", NS).text == "reward table"
    with pytest.raises(ValueError, match="5 × 5"):
        editor.show_q(cl.QTable(cl.GridWorld(3, 3)))


def test_live_mode_fills_in_the_observed_reward_table():
    env = CrawlerSim(noise=0.0, seed=1)
    Q = cl.QTable(env)
    agent = cl.Agent(cl.RandomPolicy(seed=3))
    experiment = cl.Experiment(agent, env, episodes=1, steps=200, seed=1)
    editor = RewardEditor(cl.GridWorld(5, 5), Q=Q)
    editor.watch(experiment)
    experiment.run()
    history = experiment.history
    expected = env.to_gridworld().rewards.reshape(25, 4)
    seen = editor.observed
    assert seen.sum() > 20
    observed_pairs = {(s, a) for s, a in zip(history.state, history.action)
                      if env.valid[s, a]}
    assert {tuple(p) for p in np.argwhere(seen)} == observed_pairs
    table = editor.world.rewards.reshape(25, 4)
    assert np.array_equal(table[seen], expected[seen])
    editor.redraw()
    assert "current" in cell(editor, env.label(env.state)).get("class")
    # a reward never observed is pale, an observed one has its colour
    s, a = next(iter(observed_pairs))
    group = cell(editor, env.label(s))
    side = ("up", "down", "left", "right")[a]
    (text,) = [t for t in group.findall("s:text", NS) if f"cl-{side}" in t.get("class").split()]
    assert "cl-pale" not in text.get("class")
    assert "cl-pale" in editor.picture.value or seen.sum() == env.valid.sum()


def test_a_crawler_sim_is_edited_as_its_reward_table():
    env = CrawlerSim()
    editor = RewardEditor(env)
    assert np.array_equal(editor.world.rewards, env.to_gridworld().rewards)
    assert repr(editor) == "RewardEditor(5 × 5, selected A0)"
    bundle = editor._repr_mimebundle_()
    assert bundle["text/plain"] == repr(editor)
    assert "application/vnd.jupyter.widget-view+json" in bundle


def test_an_svg_frame_is_small_and_quick_enough_to_redraw_often():
    editor = RewardEditor(cl.recorded_robot())
    assert len(editor.frame()) < 20_000


def test_stable_css_classes_for_the_browser_tests():
    editor = RewardEditor(cl.recorded_robot())
    assert "cl-reward-editor" in editor.widget._dom_classes
    assert "cl-grid-picture" in editor.picture._dom_classes
    assert "cl-cell" in editor.cell_dropdown._dom_classes
    assert "cl-reward-right" in editor.reward_fields[A.RIGHT]._dom_classes


def test_a_q_table_of_another_size_is_refused_when_the_editor_is_made():
    small = cl.QTable(cl.GridWorld(2, 2))
    with pytest.raises(ValueError, match="Q is for a 2 × 2 world, this world is 5 × 5"):
        RewardEditor(CrawlerSim(), Q=small)
    with pytest.raises(ValueError, match="Q must be a QTable"):
        RewardEditor(CrawlerSim(), Q=np.zeros((25, 4)))


def svg_size(text):
    root = ET.fromstring(text)
    return float(root.get("width")), float(root.get("height"))


def test_the_drawing_keeps_its_size_when_gaits_are_shown_or_grow():
    world = cl.recorded_robot()
    editor = RewardEditor(world, Q=cl.QTable(world))
    plain = svg_size(editor.picture.value)
    editor.best_box.value = True
    editor.learned_box.value = True
    assert svg_size(editor.picture.value) == plain  # the side panel did not move
    editor.view_buttons.value = "q"
    assert svg_size(editor.picture.value) == plain
    long = cl.Gait([f"{c}{r}" for c, r in zip("AABBCCDDEEDDCCBB", [0, 1] * 8)][:12], 1.25)
    options = dict(legend_lines=4, explain=True)
    assert svg_size(draw.reward_table(world, gaits={"best": long, "learned": long}, **options)) == plain
    legend = [t.text for t in ET.fromstring(draw.reward_table(world, gaits={"best": long}, **options))
              .iter(f"{{{NS['s']}}}text") if t.get("class") == "legend"]
    assert len(legend) == 2 and " ".join(legend).count("→") == 12  # wrapped, nothing lost


def text_box(text):
    """The box a side number covers (pixels), from its anchor, size and length."""
    x, y, n = float(text.get("x")), float(text.get("y")), len(text.text)
    size, width = 13.0, 0.62 * 13.0 * n
    sides = ("cl-up", "cl-down", "cl-left", "cl-right")
    side = next(name for name in text.get("class").split() if name in sides)
    left = {"cl-left": x, "cl-right": x - width}.get(side, x - width / 2)
    return left, y - 0.75 * size, left + width, y + 0.2 * size


def crosses(line, box, steps=50):
    x1, y1, x2, y2 = (float(line.get(k)) for k in ("x1", "y1", "x2", "y2"))
    points = ((x1 + (x2 - x1) * t / steps, y1 + (y2 - y1) * t / steps) for t in range(steps + 1))
    return any(box[0] <= x <= box[2] and box[1] <= y <= box[3] for x, y in points)


@pytest.mark.parametrize("view", ["rewards", "q"])
def test_gait_arrows_do_not_cover_the_numbers(view):
    world = cl.recorded_robot()
    Q = cl.QTable(world)
    gait = cl.Gait(["A3", "B3", "B4", "A4"], 5.75)
    gaits = {"learned": gait, "best": gait}  # both on the same cells: the worst case
    if view == "q":
        root = ET.fromstring(draw.q_values(Q, world, gaits=gaits))
    else:
        root = ET.fromstring(draw.reward_table(world, gaits=gaits))
    lines = [e for e in root.iter(f"{{{NS['s']}}}line") if e.get("class") == "gait"]
    numbers = [t for t in root.iter(f"{{{NS['s']}}}text")
               if any(c in (t.get("class") or "") for c in ("cl-up", "cl-down", "cl-left", "cl-right"))]
    assert len(lines) == 8 and numbers
    covered = [(line.get("data-gait"), number.text) for line in lines for number in numbers
               if crosses(line, text_box(number))]
    assert covered == []


def test_a_key_and_tooltips_say_which_cell_and_move_a_number_belongs_to():
    editor = RewardEditor(cl.recorded_robot())
    root = ET.fromstring(editor.picture.value)
    key = " ".join(t.text for t in root.iter(f"{{{NS['s']}}}text") if t.get("class") == "key")
    assert "top ↑ UP" in key and "bottom ↓ DOWN" in key and "reward of a move from its cell" in key
    tips = {t.find("s:title", NS).text for t in cell(editor, "B3").findall("s:text", NS)
            if t.find("s:title", NS) is not None}
    assert {"B3 DOWN: reward 20", "B3 UP: reward -9", "B3 RIGHT: reward 17", "B3 LEFT: reward -8"} <= tips
    assert numbers(editor, "B3")["down"] == "20"  # the number itself reads as before


def numbers(editor, label):
    out = {}
    for text in cell(editor, label).findall("s:text", NS):
        for name in text.get("class", "").split():
            if name in ("cl-up", "cl-down", "cl-left", "cl-right"):
                out[name[3:]] = text.text
    return out


def test_simple_hides_what_means_nothing_while_modelling_rewards():
    editor = RewardEditor(cl.GridWorld(5, 5), simple=True)
    hidden = [editor.view_buttons, editor.learned_box, editor.terminal_box, *editor.wall_boxes.values()]
    assert all(w.layout.display == "none" for w in hidden)
    assert editor.size_panel.layout.display == "none"  # rows, columns, resize
    assert all(editor.reward_fields[a].layout.display != "none" for a in A)
    assert editor.best_box.description == "the gait your model plans"
    editor.set_reward("A0", "RIGHT", 5)
    editor.set_reward("B0", "LEFT", 1)
    editor.best_box.value = True
    legends = [t.text for t in ET.fromstring(editor.picture.value).iter(f"{{{NS['s']}}}text")
               if t.get("class") == "legend"]
    assert legends and legends[0].startswith("the gait your model plans: A0 → B0")
    assert "the gait your model plans" in editor.gaits()
    plain = RewardEditor(cl.GridWorld(5, 5))
    assert plain.view_buttons.layout.display != "none" and plain.best_box.description == "best gait"


def test_clicks_on_a_zoomed_drawing_pick_the_right_cell():
    editor = RewardEditor(cl.recorded_robot(), zoom=1.5)
    width, _ = svg_size(editor.picture.value)
    drawn = float(ET.fromstring(editor.picture.value).get("viewBox").split()[2])
    assert width == pytest.approx(1.5 * drawn, abs=1)
    row, col = 3, 1
    x, y = grid_centre(editor.picture.value, row, col)
    assert editor.clicks.handle({"type": "click", "relativeX": x * 1.5, "relativeY": y * 1.5}) == "B3"
    with pytest.raises(ValueError, match="zoom"):
        RewardEditor(cl.recorded_robot(), zoom=0)


def test_clicks_on_a_drawing_shown_smaller_than_drawn_pick_the_right_cell():
    editor = RewardEditor(cl.recorded_robot())
    width, _ = svg_size(editor.picture.value)
    x, y = grid_centre(editor.picture.value, 3, 1)
    shown = 0.6 * width  # the page had less room: max-width shrank the drawing
    event = {"type": "click", "relativeX": x * 0.6, "relativeY": y * 0.6, "boundingRectWidth": shown}
    assert editor.clicks.handle(event) == "B3"
    wide = {"type": "click", "relativeX": x, "relativeY": y, "boundingRectWidth": 2 * width}
    assert editor.clicks.handle(wide) == "B3"  # a wider place does not stretch the drawing


def test_clear_live_empties_the_live_table():
    world = cl.GridWorld(5, 5)
    editor = RewardEditor(world, live=True)
    from crawlerlib.learning.agent import Transition

    editor.record(Transition(state=0, action=A.DOWN, reward=9.0, next_state=5, info={}))
    assert editor.world.rewards[0, 0, A.DOWN] == 9 and editor.observed.sum() == 1 and editor.current == 5
    editor.clear_live()
    assert not editor.world.rewards.any() and not editor.observed.any() and editor.current is None
    assert "cl-pale" in editor.picture.value and 'class="cell current' not in editor.picture.value
