"""The lessons in a real browser: JupyterLab driven through Debian's Chromium.

(Notebook 7 and the Voilà presenter page: test_frontends_in_browser.py.)

Headless tests prove the widgets' logic; these prove what a student meets: the widgets
are drawn as widgets (not as text), a run animates, and clicks and drags reach the kernel
while it learns. Fixtures (the server, the browser, the Notebook driver) are in conftest.py.

The apps' parts are found by their stable CSS classes (``cl-dashboard``, ``cl-counter``,
``cl-start`` …, set with ``add_class`` in crawlerlib/ui; tests/ui checks they are there),
never by their visible texts, so rewording a button or a label does not break these tests.
The drivers (Notebook, Dashboard, VirtualRobotProcess) are in browser_drivers.py.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import nbformat
import pytest
from browser_drivers import Dashboard, VirtualRobotProcess

from crawlerlib.ui.editor import VIEWS
from crawlerlib.ui.environments import KINDS, SERIAL

SCREENSHOTS = Path(__file__).resolve().parents[2] / "screenshots"  # git-ignored

TINY = '''\
import threading, time
import ipywidgets as w
slider = w.IntSlider(value=3, min=0, max=10, description="speed")
ticks = w.Label("tick 0", layout=w.Layout(width="200px"))
echo = w.Label("")
slider.observe(lambda change: setattr(echo, "value", f"kernel saw {change['new']}"), names="value")
stop = threading.Event()
def tick():
    i = 0
    while not stop.is_set():
        i += 1
        ticks.value = f"tick {i}"
        time.sleep(0.04)
threading.Thread(target=tick, daemon=True).start()
w.VBox([slider, ticks, echo])
'''


def _write_notebook(path, *sources: str) -> None:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(src) for src in sources]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def _tick(label) -> int:
    return int(re.search(r"\d+", label.inner_text()).group())


def test_widgets_work_in_jupyterlab(lab_server, open_notebook, note):
    """The front end itself: widgets draw, a kernel thread's updates arrive, a drag reaches the kernel.

    A failure here (and not in a lesson) points at the installation, not at a lesson.
    """
    _write_notebook(lab_server.root / "smoke" / "widgets.ipynb", TINY)
    nb = open_notebook("smoke/widgets.ipynb")
    nb.run_all()
    nb.wait_all_run()
    assert nb.errors() == []
    assert nb.widget_reprs() == [], "widgets are shown as text: is jupyterlab_widgets installed?"
    page = nb.page
    slider = page.locator(".widget-slider", has=page.locator(".widget-label", has_text="speed"))
    slider.wait_for()
    ticks = page.locator(".widget-label", has_text="tick")
    first = _tick(ticks)
    page.wait_for_function("n => Number(document.querySelector('.widget-label:not(label)')"
                           ".textContent.match(/\\d+/)[0]) > n + 5", arg=first)

    nb.drag_slider(slider, 0.8)
    readout = slider.locator(".widget-readout")
    assert readout.inner_text() == "8"
    page.get_by_text("kernel saw 8").wait_for()
    assert nb.kernel("print(slider.value)").strip() == "8"

    updates = nb.count_changes(".widget-vbox .widget-label:not(label)", 2.0)
    note(f"smoke test: a kernel thread's label updates reached the page at {updates / 2.0:.0f} per s "
         f"(sent at 25 per s); the notebook opened in {nb.open_seconds:.1f} s")
    assert updates >= 10, "a background thread's widget updates do not reach the page"
    nb.kernel("stop.set()")


# --- the lessons -----------------------------------------------------------------------------------
#: The solution versions: every cell runs (the student versions stop at their first exercise).
LESSONS = {
    "00": "notebooks/solutions/00_meet_the_crawler.ipynb",
    "03": "notebooks/solutions/03_q_learning.ipynb",
    "05": "notebooks/solutions/05_from_simulation_to_the_robot.ipynb",
}


@pytest.fixture
def virtual_robot():
    robot = VirtualRobotProcess()
    try:
        yield robot
    finally:
        robot.stop()


def _open_lesson(open_notebook, path: str, frame: str = ".cl-robot svg .wheel"):
    """Open a lesson and run all its cells.

    Returns the notebook and the seconds from opening to the first drawn frame (the first
    widget picture matching ``frame``; by default the dashboard's robot drawing).
    """
    started = time.perf_counter()
    nb = open_notebook(path)
    nb.run_all()
    # The first frame, or a traceback (Run All stops at a cell that raises): fail fast, with it.
    nb.page.locator(f".jp-OutputArea-output {frame}, "
                    "[data-mime-type='application/vnd.jupyter.error']").first.wait_for(timeout=180_000)
    assert nb.errors() == [], f"{path} raised in the browser:\n" + "\n".join(nb.errors())[-3000:]
    first_frame = time.perf_counter() - started
    nb.wait_all_run()
    return nb, first_frame


def _check_human_trainer(dash: Dashboard) -> None:
    """A move button moves the robot exactly one cell (and one step)."""
    dash.pause()
    dash.tab("Human trainer")
    state, move, expected = dash.valid_move()
    before, drawing = dash.steps(), dash.drawing()
    dash.part(f"move-{move.lower()}").click()
    assert dash.wait_steps(before) == before + 1
    dash.wait_drawing_changes(drawing)
    after = int(dash.kernel("dashboard.env.state"))
    cols = int(dash.kernel("dashboard.env.cols"))
    assert after == expected, f"{move} from state {state} should reach {expected}, reached {after}"
    assert abs(after // cols - state // cols) + abs(after % cols - state % cols) == 1
    assert dash.steps() == before + 1, "one click, one step"


def _check_start_and_epsilon(dash: Dashboard, lesson: str, note) -> None:
    """Start animates the robot and the counter; the ε slider acts on the running policy."""
    dash.set_policy("ε-greedy")
    dash.learning_on()  # lesson 00 only drives the robot: learn here too
    dash.nb.drag_slider(dash.part("speed"), 1.0)
    assert dash.part("speed").locator(".widget-readout").inner_text() == "max"
    before, drawing = dash.steps(), dash.drawing()
    dash.part("start").click()
    dash.wait_steps(before + 50)
    assert dash.drawing() != drawing, "the robot drawing did not change while learning"

    # Performance: frames the page draws while learning, and the learning rate.
    page = dash.page
    page.evaluate("el => el.setAttribute('data-test-robot', '1')", dash.robot.element_handle())
    t0, s0 = time.perf_counter(), dash.steps()
    frames = dash.nb.count_changes("[data-test-robot]", 3.0)
    elapsed, s1 = time.perf_counter() - t0, dash.steps()
    fps, rate = frames / 3.0, (s1 - s0) / elapsed
    goal = "goal met" if fps >= 10 and rate >= 1000 else "GOAL NOT MET"
    note(f"lesson {lesson}: the dashboard drew {fps:.1f} frames/s in the browser while learning at "
         f"{rate:.0f} steps/s ({goal}: ≥ 10 fps at ≥ 1000 steps/s); its counter: "
         f"{dash.counter.inner_text()!r}")

    # ε during the run.
    slider = dash.part("epsilon")
    old = float(dash.kernel("dashboard.policy.epsilon"))
    target = 0.6 if old < 0.4 else 0.1
    dash.nb.drag_slider(slider, target)
    shown = float(slider.locator(".widget-readout").inner_text())
    assert abs(shown - target) < 0.05
    epsilon = float(dash.wait_kernel("dashboard.policy.epsilon", repr(shown)))
    assert epsilon == pytest.approx(shown), "the ε slider did not change the running policy's ε"
    assert dash.kernel("dashboard.running") == "True", "moving ε stopped the run"
    now = dash.steps()
    dash.wait_steps(now + 50)
    dash.wait_text(dash.counter, f"ε now {shown:.3f}")  # the counter shows the new ε


def _check_virtual_robot(dash: Dashboard, robot: VirtualRobotProcess) -> None:
    """The environment switch connects to the test's virtual robot and learning goes on there."""
    dash.tab("Environment")
    dash.part("environment").locator("button").nth(KINDS.index(SERIAL)).click()
    port = dash.part("port").locator("input")
    port.fill(robot.url)
    port.press("Tab")
    dash.part("connect").click()
    dash.wait_text(dash.part("environment-status"), "now in the serial robot")
    assert dash.kernel("dashboard.environments.kind") == "Serial robot"
    assert robot.url in dash.kernel("repr(dashboard.env)")
    walks, before = robot.walks, dash.steps()
    dash.part("start").click()
    dash.wait_steps(before + 20, timeout=30_000)
    assert dash.kernel("dashboard.running") == "True"
    deadline = time.monotonic() + 10
    while robot.walks < walks + 20 and time.monotonic() < deadline:
        time.sleep(0.2)  # it prints its log five times a second
    assert robot.walks >= walks + 20, "the steps did not go to the virtual robot"
    dash.part("pause").click()
    dash.part("disconnect").click()


@pytest.mark.parametrize("lesson", sorted(LESSONS))
def test_lesson_dashboard_in_browser(lesson, open_notebook, virtual_robot, note):
    """Run a lesson in JupyterLab and use its dashboard the way a student does."""
    nb, first_frame = _open_lesson(open_notebook, LESSONS[lesson])
    assert nb.errors() == [], f"lesson {lesson} raised in the browser"
    assert nb.widget_reprs() == [], "widgets are shown as text: is jupyterlab_widgets installed?"
    assert nb.page.locator(".jp-OutputArea-output .jupyter-widgets").count() > 20
    note(f"lesson {lesson}: the first robot frame was drawn {first_frame:.1f} s after opening the lesson "
         f"(opening with its kernel {nb.open_seconds:.1f} s, then Run All Cells)")
    dash = Dashboard(nb)
    dash.root.scroll_into_view_if_needed()
    _check_start_and_epsilon(dash, lesson, note)
    if lesson == "03":
        _screenshots(dash)
    _check_human_trainer(dash)
    dash.set_policy("ε-greedy")
    _check_virtual_robot(dash, virtual_robot)


def _screenshots(dash: Dashboard) -> None:
    """The whole dashboard while it learns, and its Q-values view (arrows and numbers)."""
    SCREENSHOTS.mkdir(exist_ok=True)
    page, size = dash.page, dash.page.viewport_size
    page.set_viewport_size({"width": size["width"], "height": 1400})  # the dashboard is taller than 960
    try:
        dash.root.scroll_into_view_if_needed()
        dash.root.screenshot(path=str(SCREENSHOTS / "dashboard.png"))
        _q_values_screenshot(dash)
    finally:
        page.set_viewport_size(size)


def _q_values_screenshot(dash: Dashboard) -> None:
    """The dashboard's Q-values view, then back to the rewards."""
    editor = dash.part("reward-editor")
    views = [value for _, value in VIEWS]
    picture = editor.locator(".cl-grid-picture")
    drawn = picture.inner_html()
    editor.locator(".cl-view button").nth(views.index("q")).click()
    dash.page.wait_for_function("([el, old]) => el.innerHTML !== old && el.querySelector('.greedy-badge')",
                                arg=[picture.element_handle(), drawn])
    editor.screenshot(path=str(SCREENSHOTS / "dashboard_q_values.png"))
    editor.locator(".cl-view button").nth(views.index("rewards")).click()


def test_reward_editor_in_browser(open_notebook, note):
    """Lesson 01's reward editor: a picked cell and a typed reward reach the kernel's world."""
    nb, first_frame = _open_lesson(open_notebook, "notebooks/solutions/01_model_the_rewards.ipynb",
                                   frame=".cl-reward-editor .cl-grid-picture svg")
    assert nb.errors() == [] and nb.widget_reprs() == []
    editor = nb.page.locator(".jp-OutputArea-output .cl-reward-editor:has(.cl-resize)").first  # `editor`
    editor.scroll_into_view_if_needed()
    picture = editor.locator(".cl-grid-picture")
    drawn = picture.inner_html()
    # A click on the drawn cell picks it (its group's texts span the cell: click their middle).
    box = picture.locator('g[data-cell="B2"]').first.bounding_box()
    nb.page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    nb.page.wait_for_function("el => el.value === 'B2'",
                              arg=editor.locator(".cl-cell select").element_handle())
    right = editor.locator(".cl-reward-right input")
    right.fill("5")
    right.press("Enter")
    nb.page.wait_for_function("([el, old]) => el.innerHTML !== old", arg=[picture.element_handle(), drawn])
    # B2 is column B, row 2; the world's rewards are indexed (row, column, action).
    assert nb.kernel("print(editor.world.rewards[2, 1, cl.Action.RIGHT])").strip() == "5.0"
    SCREENSHOTS.mkdir(exist_ok=True)
    editor.screenshot(path=str(SCREENSHOTS / "reward_editor.png"))
    note(f"lesson 01: the first picture was drawn {first_frame:.1f} s after opening the lesson")


def test_value_iteration_stepper_in_browser(open_notebook, note):
    """Lesson 02's stepper: the sweep button and the Play ticker (a browser-only timer) sweep."""
    nb, first_frame = _open_lesson(open_notebook, "notebooks/solutions/02_value_iteration.ipynb",
                                   frame=".cl-vi-stepper .cl-vi-picture svg")
    assert nb.errors() == [] and nb.widget_reprs() == []
    stepper = nb.page.locator(".jp-OutputArea-output .cl-vi-stepper").first
    stepper.scroll_into_view_if_needed()
    status = stepper.locator(".cl-vi-status")
    sweeps = int(nb.kernel("print(len(stepper.history))"))
    stepper.locator(".cl-sweep").click()
    status.filter(has_text=re.compile(rf"^sweep {sweeps + 1}:")).wait_for()
    play = stepper.locator(".cl-play")
    play.locator("button:has(i.fa-play)").click()  # the Play widget's timer lives in the browser
    status.filter(has_text=re.compile(rf"^sweep {sweeps + 3}:")).wait_for(timeout=20_000)
    play.locator("button:has(i.fa-pause)").click()
    assert int(nb.kernel("print(len(stepper.history))")) >= sweeps + 3
    SCREENSHOTS.mkdir(exist_ok=True)
    stepper.screenshot(path=str(SCREENSHOTS / "value_iteration_stepper.png"))
    note(f"lesson 02: the first picture was drawn {first_frame:.1f} s after opening the lesson")
