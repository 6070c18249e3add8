"""The dashboard in every front end a class uses: JupyterLab, Notebook 7 and the Voilà presenter page.

In each: the widgets draw (as widgets, not as text), Start animates the robot, a slider
acts on the running policy, and a key pressed over the robot moves it by one cell without
reaching the notebook (no saved file, no inserted or deleted cell, no scrolled page). The
presenter page must fit a 1024 × 768 projector. And opening a lesson does not mark it
modified. Each test starts its own server (conftest.py); the drivers are in
browser_drivers.py.
"""

from __future__ import annotations

import time
from pathlib import Path

import nbformat
import pytest
from browser_drivers import MOVE_KEYS, Dashboard, Notebook, VoilaPage

from crawlerlib.lessons import authoring

SCREENSHOTS = Path(__file__).resolve().parents[2] / "screenshots"  # git-ignored
#: Arrow keys by move (the second key press of the key test uses these).
ARROWS = {"UP": "ArrowUp", "DOWN": "ArrowDown", "LEFT": "ArrowLeft", "RIGHT": "ArrowRight"}
PROJECTOR = {"width": 1024, "height": 768}


def _scroll_positions(page) -> list[float]:
    """The page's scroll offsets and the summed offsets of all its elements (a key that
    scrolls anything changes one of them)."""
    return page.evaluate("""() => {
        const all = [...document.querySelectorAll('*')];
        return [window.scrollX, window.scrollY, all.reduce((s, e) => s + e.scrollTop, 0),
                all.reduce((s, e) => s + e.scrollLeft, 0)];
    }""")


def _wait_changes(dash: Dashboard, count: int, timeout: float = 30_000) -> float:
    """Wait until the robot drawing has changed ``count`` times; returns the seconds it took."""
    return dash.page.evaluate(
        """([el, count, ms]) => new Promise((resolve, reject) => {
            const start = performance.now();
            let n = 0;
            const obs = new MutationObserver(() => {
                n += 1;
                if (n >= count) { obs.disconnect(); resolve((performance.now() - start) / 1000); }
            });
            obs.observe(el, {childList: true, subtree: true, characterData: true});
            setTimeout(() => { obs.disconnect(); reject(new Error(`${n} of ${count} frames`)); }, ms);
        })""", [dash.robot.element_handle(), count, timeout])


def check_widgets_draw(front) -> None:
    assert front.errors() == [], "a cell raised in the browser"
    assert front.widget_reprs() == [], "widgets are shown as text: is jupyterlab_widgets installed?"
    assert front.page.locator(".cl-dashboard .jupyter-widgets").count() > 20


def check_start_animates(dash: Dashboard, where: str, note) -> None:
    """Start: the counter runs and the robot is redrawn, frame after frame."""
    dash.learning_on()
    before, drawing = dash.steps(), dash.drawing()
    dash.part("start").click()
    dash.wait_steps(before + 20)
    assert dash.drawing() != drawing, "the robot drawing did not change while learning"
    seconds = _wait_changes(dash, 20)
    note(f"{where}: after Start the robot was redrawn 20 times in {seconds:.1f} s "
         f"({20 / seconds:.0f} frames/s); counter {dash.counter.inner_text()!r}")


def check_slider_acts(dash: Dashboard) -> None:
    """Drag ε while learning: the running policy takes the new value, the run goes on."""
    slider = dash.part("epsilon")
    old = float(dash.kernel("dashboard.policy.epsilon"))
    target = 0.6 if old < 0.4 else 0.1
    dash.nb.drag_slider(slider, target)
    shown = float(slider.locator(".widget-readout").inner_text())
    assert abs(shown - target) < 0.05, f"the slider shows {shown} after a drag to {target}"
    epsilon = float(dash.wait_kernel("dashboard.policy.epsilon", repr(shown)))
    assert epsilon == pytest.approx(shown), "the ε slider did not change the running policy's ε"
    assert dash.kernel("dashboard.running") == "True", "moving ε stopped the run"


def check_keys_move_the_robot(dash: Dashboard, notebook: Notebook | None = None) -> None:
    """Over the robot, W A S D and the arrow keys move it one cell each, and nothing else
    happens: the key goes no further than the dashboard (not to the notebook's shortcuts: no
    saved file, no inserted or deleted cell, no other cell selected), and the page does not
    scroll."""
    dash.pause()
    cells = notebook.cell_count() if notebook else None
    dirty = notebook.is_dirty() if notebook else None
    # Any key event that gets past the dashboard reaches the document.
    dash.page.evaluate("""() => { window.clPastDashboard = [];
        document.addEventListener('keydown', e => window.clPastDashboard.push(e.key)); }""")
    for keys in (MOVE_KEYS, ARROWS):
        state, move, expected = dash.valid_move()
        key = keys[move]
        dash.part("key-area").hover()
        dash.wait_text(dash.part("key-status"), "keys on")
        before, drawing, scrolled = dash.steps(), dash.drawing(), _scroll_positions(dash.page)
        dash.page.keyboard.press(key)
        assert dash.wait_steps(before) == before + 1, f"{key!r}: one key, one step"
        dash.wait_drawing_changes(drawing)
        after = int(dash.kernel("dashboard.env.state"))
        assert after == expected, f"{key!r} from state {state} should reach {expected}, reached {after}"
        assert dash.steps() == before + 1, f"{key!r}: one key, one step"
        assert dash.page.evaluate("() => window.clPastDashboard") == [], f"{key!r} got past the dashboard"
        assert dash.page.evaluate("el => el.contains(document.activeElement)",
                                  dash.part("key-area").element_handle()), \
            f"{key!r} moved the focus out of the dashboard (the notebook took the key)"
        assert _scroll_positions(dash.page) == scrolled, f"{key!r} scrolled the page"
    assert dash.kernel("dashboard.policy_dropdown.value") == "Human trainer"
    if notebook:
        assert notebook.cell_count() == cells, "a key reached the notebook: a cell was inserted or deleted"
        assert notebook.is_dirty() == dirty, "a key reached the notebook: it was saved"


def check_fits(front, dash: Dashboard) -> None:
    """At 1024 × 768 the whole dashboard is on screen: no scrolling either way."""
    page = front.page
    assert page.viewport_size == PROJECTOR
    width, height = page.evaluate("() => [document.documentElement.scrollWidth, "
                                  "document.documentElement.scrollHeight]")
    box = dash.root.bounding_box()
    assert width <= PROJECTOR["width"], f"the page is {width} px wide: it scrolls sideways at 1024 × 768"
    assert box["x"] >= 0 and box["x"] + box["width"] <= PROJECTOR["width"], box
    assert box["y"] >= 0 and box["y"] + box["height"] <= PROJECTOR["height"], \
        f"the dashboard ends at {box['y'] + box['height']:.0f} px, below a 768 px screen"
    assert height <= PROJECTOR["height"], f"the page is {height} px tall: it scrolls at 1024 × 768"


# --- the presenter page ---------------------------------------------------------------------------


def test_presenter_page_in_voila(page, voila_server, note):
    """`python run.py present`: the dashboard alone, working and on one 1024 × 768 screen."""
    page.set_viewport_size(PROJECTOR)
    front = VoilaPage(page, voila_server)
    seconds = front.open()
    note(f"presenter page (Voilà): the robot was drawn {seconds:.1f} s after the page was asked for")
    check_widgets_draw(front)
    dash = Dashboard(front)
    assert (dash.kernel("dashboard.layout"), dash.kernel("dashboard.font_scale")) == ("compact", "1.5")
    assert page.locator(".jp-InputArea, .jp-Cell-inputWrapper").count() == 0, "Voilà shows the code"
    check_start_animates(dash, "presenter page (Voilà)", note)
    check_slider_acts(dash)
    SCREENSHOTS.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOTS / "presenter.png"))
    check_keys_move_the_robot(dash)
    check_fits(front, dash)


# --- Notebook 7 ---------------------------------------------------------------------------------


def test_lesson_dashboard_in_notebook7(open_notebook7, note):
    """Lesson 00 in Notebook 7: run it all, then drive its dashboard."""
    started = time.perf_counter()
    nb = open_notebook7("notebooks/solutions/00_meet_the_crawler.ipynb")
    nb.run_all()
    nb.page.locator(".jp-OutputArea-output .cl-dashboard .cl-robot svg").first.wait_for(timeout=180_000)
    note(f"Notebook 7: lesson 00's robot was drawn {time.perf_counter() - started:.1f} s after opening it")
    nb.wait_all_run()
    check_widgets_draw(nb)
    dash = Dashboard(nb)
    dash.root.scroll_into_view_if_needed()
    dash.set_policy("ε-greedy")
    check_start_animates(dash, "Notebook 7, lesson 00", note)
    check_slider_acts(dash)
    check_keys_move_the_robot(dash, nb)


def test_keys_in_notebook7_stay_in_the_dashboard(open_notebook7):
    """The issue's repro in Notebook 7: 'a' over the robot must not insert a cell.

    Notebook 7 handles its shortcuts in the capture phase on the document (JupyterLab 4 in
    the bubble phase), before ipyevents' own capture listener can stop the key; the key
    area carries Lumino's ``data-lm-suppress-shortcuts`` for that.
    """
    nb = open_notebook7("notebooks/present.ipynb")
    nb.run_all()
    nb.page.locator(".jp-OutputArea-output .cl-dashboard .cl-robot svg").first.wait_for(timeout=120_000)
    nb.wait_all_run()
    dash = Dashboard(nb)
    dash.pause()
    cells = nb.cell_count()
    state, move, _ = dash.valid_move()
    dash.part("key-area").hover()
    dash.wait_text(dash.part("key-status"), "keys on")
    before = dash.steps()
    nb.page.keyboard.press("a")            # LEFT (or impossible), and a shortcut in Notebook 7
    nb.page.keyboard.press(MOVE_KEYS[move])  # a move, so that we know both keys have been handled
    dash.wait_steps(before)
    assert nb.cell_count() == cells, "'a' over the robot inserted a cell in Notebook 7"


def test_keys_in_jupyterlab_stay_in_the_dashboard(open_notebook):
    """The issue's repro in JupyterLab: keys over the robot steer it and never edit the notebook."""
    nb = open_notebook("notebooks/present.ipynb")
    nb.run_all()
    nb.page.locator(".jp-OutputArea-output .cl-dashboard .cl-robot svg").first.wait_for(timeout=120_000)
    nb.wait_all_run()
    check_widgets_draw(nb)
    dash = Dashboard(nb)
    check_keys_move_the_robot(dash, nb)


# --- opening a lesson -------------------------------------------------------------------------------


@pytest.mark.parametrize("front_end", ["lab_server", "notebook_server"])
@pytest.mark.parametrize("notebook", ["built", "notebooks/00_meet_the_crawler.ipynb",
                                      "notebooks/present.ipynb"])
def test_opening_a_lesson_does_not_mark_it_modified(front_end, notebook, page, request):
    """A lesson opens unmodified: its metadata is what Jupyter writes (the kernelspec's display
    name and the kernel's language_info). "built": fresh from lessons.authoring; the others as
    committed (after ``python scripts/execute_notebooks.py``)."""
    server = request.getfixturevalue(front_end)
    if notebook == "built":
        source = authoring.notebooks_dir() / "src" / "00_meet_the_crawler.py"
        notebook = "fresh/00_meet_the_crawler.ipynb"
        (server.root / "fresh").mkdir()
        authoring.write_notebook(authoring.student_notebook(authoring.build_notebook(source)),
                                 server.root / notebook)
    path = server.root / notebook
    stored = nbformat.read(path, as_version=4)
    nb = Notebook(page, server, notebook)
    nb.open()
    nb.settled()
    assert nb.metadata()["kernelspec"] == stored.metadata["kernelspec"]
    assert nb.metadata()["language_info"] == stored.metadata["language_info"]
    assert not nb.is_dirty(), "opening the lesson marked it modified"
    assert nbformat.read(path, as_version=4) == stored
