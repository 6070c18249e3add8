"""Drivers that use a page the way a student or a lecturer does.

- :class:`Notebook` — a notebook open in JupyterLab or Notebook 7 (the same page parts:
  both are built from JupyterLab's components).
- :class:`VoilaPage` — the presenter page that Voilà serves.
- :class:`Dashboard` — a LearningDashboard on either, its parts found by their stable
  CSS classes (``cl-dashboard``, ``cl-counter``, ``cl-start`` …, set with ``add_class`` in
  crawlerlib/ui; tests/ui checks they are there), never by their visible texts.
- :class:`VirtualRobotProcess` — ``python -m crawlerlib.robot.virtual`` on a pty.

Every wait is for a condition in the page or the kernel, never a fixed sleep.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time

from crawlerlib.ui.dashboard import TABS

#: A widget shown as its Python repr instead of a widget: the front-end package is missing.
WIDGET_REPR = (r"\b(Int|Float)(Range|Log)?(Slider|Text|Progress)\("
               r"|\b(HBox|VBox|Box|GridBox|Tab|Button|Dropdown|ToggleButtons|Label|HTML|Output|Play|Checkbox"
               r"|RadioButtons)\((value|children|layout|description)"
               r"|\b(LearningDashboard|RewardEditor|ValueIterationStepper)\(")  # crawlerlib's apps

#: The keys that move the human trainer, by move (the lessons say "W A S D").
MOVE_KEYS = {"UP": "w", "DOWN": "s", "LEFT": "a", "RIGHT": "d"}

#: The notebook panel of a path, in JupyterLab and in Notebook 7 (both expose ``jupyterapp``
#: when started with ``expose_app_in_browser``).
_PANEL = """(path) => {
    const app = window.jupyterapp;
    if (!app) return null;
    return [...app.shell.widgets('main')].find(w => w.context && w.context.path === path) || null;
}"""


class Page:
    """What every front end's page offers: widget checks, slider drags, change counts."""

    def __init__(self, page):
        self.page = page

    def widget_reprs(self) -> list[str]:
        """Outputs that show a widget as text (IntSlider(value=…)) instead of drawing it."""
        texts = self.page.locator(".jp-OutputArea-output[data-mime-type='text/plain']").all_inner_texts()
        missing = self.page.get_by_text("Error displaying widget").all_inner_texts()
        return [t[:200] for t in texts if re.search(WIDGET_REPR, t)] + missing

    def errors(self) -> list[str]:
        """The tracebacks shown on the page."""
        return self.page.locator("[data-mime-type='application/vnd.jupyter.error']").all_inner_texts()

    def drag_slider(self, slider, fraction: float) -> None:
        """Drag an ipywidgets slider's handle with the mouse to a fraction of its track."""
        slider.scroll_into_view_if_needed()
        handle = slider.locator(".noUi-handle").first.bounding_box()
        track = slider.locator(".noUi-base").first.bounding_box()
        y = handle["y"] + handle["height"] / 2
        self.page.mouse.move(handle["x"] + handle["width"] / 2, y)
        self.page.mouse.down()
        self.page.mouse.move(track["x"] + fraction * track["width"], y, steps=8)
        self.page.mouse.up()

    def count_changes(self, selector: str, seconds: float) -> int:
        """How many times the element's content changed in the page during the given seconds."""
        return self.page.evaluate(
            """([selector, ms]) => new Promise(resolve => {
                const target = document.querySelector(selector);
                if (!target) { resolve(-1); return; }
                let n = 0;
                const obs = new MutationObserver(() => { n += 1; });
                obs.observe(target, {childList: true, subtree: true, characterData: true});
                setTimeout(() => { obs.disconnect(); resolve(n); }, ms);
            })""", [selector, int(seconds * 1000)])


class Notebook(Page):
    """One notebook open in JupyterLab or Notebook 7 in a Playwright page."""

    def __init__(self, page, server, path: str):
        super().__init__(page)
        self.server, self.path = server, path
        self.open_seconds = 0.0

    def open(self, timeout: float = 90_000) -> float:
        """Open the notebook by URL and wait for its kernel; returns the seconds it took."""
        start = time.perf_counter()
        self.page.goto(self.server.notebook_url(self.path))
        self.page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=timeout)
        self.wait_kernel_idle(timeout)
        left = self.page.locator(".jp-SideBar.jp-mod-left .lm-TabBar-tab.lm-mod-current")
        if left.count():
            left.first.click()  # fold JupyterLab's file browser away, as for a presentation
        return time.perf_counter() - start

    def wait_kernel_idle(self, timeout: float = 90_000) -> None:
        """Wait for the page's own kernel connection: started, named and idle."""
        self.page.wait_for_function(
            f"""(path) => {{
                const panel = ({_PANEL})(path);
                const context = panel && panel.sessionContext;
                const kernel = context && context.session && context.session.kernel;
                return !!(kernel && kernel.status === 'idle' && kernel.connectionStatus === 'connected'
                          && !/No Kernel/.test(context.kernelDisplayName));
            }}""", arg=self.path, timeout=timeout)

    def settled(self) -> None:
        """Wait until the page has taken in the kernel's info and spec (what Jupyter writes
        into the notebook's metadata when it opens it)."""
        self.page.evaluate(
            f"""async (path) => {{
                const panel = ({_PANEL})(path);
                const kernel = panel.sessionContext.session.kernel;
                await kernel.info;
                await kernel.spec;
                await new Promise(resolve => setTimeout(resolve, 0));
            }}""", self.path)

    def is_dirty(self) -> bool:
        """Whether the page marks the notebook modified (unsaved changes)."""
        return self.page.evaluate(f"(path) => ({_PANEL})(path).context.model.dirty", self.path)

    def metadata(self) -> dict:
        """The notebook's metadata as the page holds it."""
        return self.page.evaluate(f"(path) => ({_PANEL})(path).context.model.metadata", self.path)

    def cell_count(self) -> int:
        return self.page.evaluate(f"(path) => ({_PANEL})(path).content.widgets.length", self.path)

    def run_all(self) -> None:
        """Run → Run All Cells, from the menu bar (JupyterLab and Notebook 7 have the same)."""
        self.page.click(".lm-MenuBar-itemLabel:text-is('Run')")
        self.page.click(".lm-Menu-itemLabel:text-is('Run All Cells')")

    def wait_all_run(self, timeout: float = 180_000) -> None:
        """Wait until no cell is queued or running ([*]) and the kernel is idle."""
        self.page.wait_for_function(
            """() => [...document.querySelectorAll('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-InputPrompt')]
                     .every(p => !p.textContent.includes('*'))""", timeout=timeout)
        self.wait_kernel_idle(timeout)

    def kernel(self, code: str, timeout: float = 30.0) -> str:
        """Run code in this notebook's kernel (for what the page does not show); its stdout."""
        return self.server.run_in_kernel(self.path, code, timeout)


class VoilaPage(Page):
    """The presenter page: Voilà runs notebooks/present.ipynb and shows only its outputs."""

    def __init__(self, page, server):
        super().__init__(page)
        self.server = server
        self.open_seconds = 0.0

    def open(self, timeout: float = 120_000) -> float:
        """Load the page and wait until the dashboard's robot is drawn; returns the seconds."""
        start = time.perf_counter()
        self.page.goto(self.server.page_url())
        self.page.locator(".cl-dashboard .cl-robot svg").first.wait_for(timeout=timeout)
        return time.perf_counter() - start

    def kernel(self, code: str, timeout: float = 30.0) -> str:
        return self.server.run_in_kernel("notebooks/present.ipynb", code, timeout)


class Dashboard:
    """A LearningDashboard as the page shows it (its parts found by their ``cl-`` classes).

    ``name`` is the Python name the dashboard has in the kernel (for what the page does
    not show, such as the policy's ε).
    """

    def __init__(self, front, name: str = "dashboard"):
        self.nb, self.page, self.name = front, front.page, name
        self.root = self.page.locator(".cl-dashboard").last
        self.counter = self.root.locator(".cl-counter")
        self.status = self.root.locator(".cl-status")
        self.robot = self.root.locator(".cl-robot")

    def part(self, name: str):
        """The widget with class ``cl-<name>``: ``part("start")`` is the Start button."""
        return self.root.locator(f".cl-{name}")

    def tab(self, title: str) -> None:
        self.part("tabs").locator(".lm-TabBar-tab").nth(TABS.index(title)).click()

    def steps(self) -> int:
        return int(re.search(r"step (\d+)", self.counter.inner_text()).group(1))

    def drawing(self) -> str:
        return self.robot.inner_html()

    def wait_steps(self, more_than: int, timeout: float = 20_000) -> int:
        self.page.wait_for_function(
            """([el, n]) => Number((el.textContent.match(/step (\\d+)/) || [0, -1])[1]) > n""",
            arg=[self.counter.element_handle(), more_than], timeout=timeout)
        return self.steps()

    def wait_drawing_changes(self, old: str, timeout: float = 20_000) -> None:
        self.page.wait_for_function("([el, old]) => el.innerHTML !== old",
                                    arg=[self.robot.element_handle(), old], timeout=timeout)

    def wait_text(self, part, pattern, timeout: float = 30_000) -> None:
        """Wait until a part (a locator) shows text matching ``pattern`` (a string or regex)."""
        part.filter(has_text=pattern).wait_for(timeout=timeout)

    def kernel(self, expression: str) -> str:
        return self.nb.kernel(f"print({expression.replace('dashboard.', self.name + '.')})").strip()

    def wait_kernel(self, expression: str, wanted: str, timeout: float = 15.0) -> str:
        """Ask the kernel until ``expression`` prints ``wanted`` (a widget's message is on its way)."""
        deadline = time.monotonic() + timeout
        while (got := self.kernel(expression)) != wanted and time.monotonic() < deadline:
            time.sleep(0.2)
        return got

    def set_policy(self, name: str) -> None:
        self.tab("Policy")
        self.part("policy").locator("select").select_option(name)
        self.wait_kernel("dashboard.policy_dropdown.value", name)

    def learning_on(self) -> None:
        """Switch learning on if it is off (the toggle is ``mod-active`` while on)."""
        toggle = self.part("learning")
        if "mod-active" not in (toggle.get_attribute("class") or "").split():
            toggle.click()
            self.root.locator(".cl-learning.mod-active").wait_for()

    def pause(self) -> None:
        """Pause and wait until the runner has stopped (the click is a message to the kernel)."""
        self.part("pause").click()
        assert self.wait_kernel("dashboard.running", "False") == "False", "Pause did not stop the run"

    def valid_move(self) -> tuple[int, str, int]:
        """(state, a move possible from it, the state it leads to), asked of the kernel."""
        if self.kernel("dashboard.experiment.step_in_episode") == "0":
            # At an episode's end the next move starts a new episode in the start cell, not in
            # the cell drawn: take one step first, so the robot is where the picture shows it.
            before = self.steps()
            self.part("step").click()
            self.wait_steps(before)
        state = int(self.kernel("dashboard.env.state"))
        moves = self.kernel("[cl.Action(a).name for a in dashboard.env.valid_actions(dashboard.env.state)]")
        move = re.findall(r"'(\w+)'", moves)[0]
        expected = int(self.kernel(f"dashboard.env.successor[{state}, cl.Action.{move}]"))
        return state, move, expected


class VirtualRobotProcess:
    """``python -m crawlerlib.robot.virtual`` on a pty, started by the test; counts the commands it serves."""

    def __init__(self, move_time: float = 0.02):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "crawlerlib.robot.virtual", "--verbose", "--move-time", str(move_time)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        first = self.proc.stdout.readline()
        match = re.search(r" on (\S+)", first)
        if not match:
            self.stop()
            raise RuntimeError(f"the virtual robot did not start: {first!r}")
        self.url = match.group(1)
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())

    @property
    def walks(self) -> int:
        """The WALK commands it has answered (one per step learned on it)."""
        return sum(1 for line in self.lines if line.startswith("WALK"))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
