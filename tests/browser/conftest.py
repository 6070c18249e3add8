"""Fixtures for the browser tests: a JupyterLab server on 127.0.0.1 and Debian's Chromium.

Every test in this folder is marked ``browser``. Without ``/usr/bin/chromium``, Playwright
for Python or JupyterLab the tests are skipped with a reason that says what to install;
``.ci/run`` installs Chromium, so CI always runs them.

The server serves a temporary copy of ``notebooks/`` (running a lesson never touches the
committed notebooks), with its own config, data, runtime, settings and workspace
directories, a random token and a free port, and is stopped after the session — also
when a test fails.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
SCREENSHOTS = ROOT / "screenshots"
CHROMIUM = Path("/usr/bin/chromium")
#: Chromium flags known to work on these machines (../shared/notes/jupyter-and-testing.md).
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
#: JupyterLab user settings for the test server: no autosave, no news or update checks,
#: every cell attached to the page (so widgets below the fold are in the DOM), and the
#: notebook's own kernel started without asking.
LAB_SETTINGS = {
    "@jupyterlab/docmanager-extension/plugin": {"autosave": False},
    "@jupyterlab/apputils-extension/notification": {"fetchNews": "false", "checkForUpdates": False},
    "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none", "autoStartDefaultKernel": True},
}


def missing_requirement() -> str | None:
    """Why the browser tests cannot run here, or None when they can."""
    if not CHROMIUM.exists():
        return (f"browser tests need Debian's Chromium at {CHROMIUM} "
                "(apt-get install -y chromium; .ci/run installs it)")
    for module, hint in (("playwright.sync_api", "playwright (pip install playwright; "
                                                 "no browser download is needed)"),
                         ("jupyterlab", "jupyterlab"), ("jupyterlab_widgets", "jupyterlab_widgets")):
        try:
            __import__(module)
        except ImportError:
            return f"browser tests need {hint} in {sys.prefix}"
    return None


def pytest_collection_modifyitems(config, items):
    reason = missing_requirement()
    for item in items:
        if HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.browser)
            if reason:
                item.add_marker(pytest.mark.skip(reason=reason))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _term_with_parent() -> None:
    """In the child, before exec: on Linux, get SIGTERM when pytest dies (so it never outlives us)."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class LabServer:
    """A JupyterLab server started from this environment's Python; stop() always stops it."""

    def __init__(self, base: Path):
        self.base = base
        self.root = base / "root"
        self.runtime = base / "runtime"
        self.token = secrets.token_hex(16)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = base / "jupyterlab.log"
        self.proc: subprocess.Popen | None = None

    def start(self, timeout: float = 90.0) -> None:
        shutil.copytree(ROOT / "notebooks", self.root / "notebooks",
                        ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        settings = self.base / "settings"
        for plugin, values in LAB_SETTINGS.items():
            path = settings / f"{plugin}.jupyterlab-settings"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(values))
        env = dict(os.environ,
                   JUPYTER_CONFIG_DIR=str(self.base / "config"),
                   JUPYTER_DATA_DIR=str(self.base / "data"),
                   JUPYTER_RUNTIME_DIR=str(self.runtime),
                   JUPYTERLAB_SETTINGS_DIR=str(settings),
                   JUPYTERLAB_WORKSPACES_DIR=str(self.base / "workspaces"),
                   IPYTHONDIR=str(self.base / "ipython"),
                   PYDEVD_DISABLE_FILE_VALIDATION="1")
        cmd = [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--allow-root",
               "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={self.port}", "--ServerApp.port_retries=0",
               f"--IdentityProvider.token={self.token}", f"--ServerApp.root_dir={self.root}",
               "--LabApp.news_url=", "--LabApp.extension_manager=readonly",
               "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
        self.log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, cwd=self.root, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True, preexec_fn=_term_with_parent)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"JupyterLab exited with {self.proc.returncode}:\n{self.log_text()}")
            try:
                self.api("GET", "/api/status")
                self.api("GET", "/lab/api/settings")
                return
            except (OSError, urllib.error.URLError):
                time.sleep(0.3)
        raise RuntimeError(f"JupyterLab did not answer within {timeout:.0f} s:\n{self.log_text()}")

    def api(self, method: str, path: str, body: dict | None = None, timeout: float = 10.0):
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.url + path, data=data, method=method,
                                         headers={"Authorization": f"token {self.token}",
                                                  "Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=timeout) as response:
            text = response.read()
        return json.loads(text) if text else None

    def lab_url(self, path: str) -> str:
        return f"{self.url}/lab/tree/{path}?token={self.token}&reset"

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace")[-6000:] if self.log_path.exists() else ""

    # --- the kernels of the open notebooks -------------------------------------------------
    def kernel_id(self, notebook: str) -> str:
        for session in self.api("GET", "/api/sessions"):
            if session.get("path") == notebook and session.get("kernel"):
                return session["kernel"]["id"]
        raise LookupError(f"no kernel runs {notebook}")

    def run_in_kernel(self, notebook: str, code: str, timeout: float = 30.0) -> str:
        """Run code in the notebook's own kernel (a second client) and return its stdout.

        For what the page does not show, such as the policy's ε. The notebook's page does
        not display this output (it belongs to another client's request).
        """
        from queue import Empty

        from jupyter_client import BlockingKernelClient

        connection = self.runtime / f"kernel-{self.kernel_id(notebook)}.json"
        client = BlockingKernelClient(connection_file=str(connection))
        client.load_connection_file()
        client.start_channels()
        deadline = time.monotonic() + timeout

        def answers(msg_id: str, patience: float):
            """The iopub messages answering msg_id, until the kernel is idle again."""
            until = min(deadline, time.monotonic() + patience)
            while time.monotonic() < until:
                try:
                    msg = client.get_iopub_msg(timeout=0.2)
                except Empty:
                    continue
                if msg["parent_header"].get("msg_id") == msg_id:
                    yield msg
                    if msg["msg_type"] == "status" and msg["content"]["execution_state"] == "idle":
                        return
            raise TimeoutError(f"the kernel of {notebook} did not answer within {timeout:.0f} s")

        out: list[str] = []
        try:
            # Not wait_for_ready(): it drains iopub until a quiet moment, which never comes
            # while a dashboard streams frames. Probe until iopub has joined (ZeroMQ drops
            # what is published before a subscriber joins).
            while True:
                try:
                    next(answers(client.kernel_info(), patience=1.0))
                    break
                except TimeoutError:
                    if time.monotonic() >= deadline:
                        raise
            for msg in answers(client.execute(code, store_history=False), patience=timeout):
                kind, content = msg["msg_type"], msg["content"]
                if kind == "stream" and content.get("name") == "stdout":
                    out.append(content["text"])
                elif kind == "error":
                    trace = re.sub(r"\x1b\[[0-9;]*m", "", "\n".join(content["traceback"]))
                    raise AssertionError(f"kernel code failed:\n{code}\n{trace}")
        finally:
            client.stop_channels()
        return "".join(out)

    def shutdown_kernels(self) -> None:
        for session in self.api("GET", "/api/sessions"):
            try:
                self.api("DELETE", f"/api/sessions/{session['id']}", timeout=20)
            except (OSError, urllib.error.URLError):
                pass

    def stop(self) -> None:
        if self.proc is None:
            return
        if self.proc.poll() is None:
            try:
                self.api("POST", "/api/shutdown", timeout=5)  # also shuts down the kernels
                self.proc.wait(timeout=20)
            except (OSError, urllib.error.URLError, subprocess.TimeoutExpired):
                pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)  # the group we started: server and its kernels
                self.proc.wait(timeout=10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                pass
        self.log.close()


# --- driving a notebook the way a student does ------------------------------------------------
#: A widget shown as its Python repr instead of a widget: the front-end package is missing.
WIDGET_REPR = (r"\b(Int|Float)(Range|Log)?(Slider|Text|Progress)\("
               r"|\b(HBox|VBox|Box|GridBox|Tab|Button|Dropdown|ToggleButtons|Label|HTML|Output|Play|Checkbox"
               r"|RadioButtons)\((value|children|layout|description)"
               r"|\b(LearningDashboard|RewardEditor|ValueIterationStepper)\(")  # crawlerlib's apps


class Notebook:
    """One notebook open in JupyterLab in a Playwright page."""

    def __init__(self, page, server: LabServer, path: str):
        self.page, self.server, self.path = page, server, path

    def open(self, timeout: float = 90_000) -> float:
        """Open the notebook by URL and wait for its kernel; returns the seconds it took."""
        start = time.perf_counter()
        self.page.goto(self.server.lab_url(self.path))
        self.page.wait_for_selector("#jp-main-dock-panel", timeout=timeout)
        self.page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=timeout)
        self.wait_kernel_idle(timeout)
        left = self.page.locator(".jp-SideBar.jp-mod-left .lm-TabBar-tab.lm-mod-current")
        if left.count():
            left.first.click()  # fold the file browser away, as for a presentation
        return time.perf_counter() - start

    def wait_kernel_idle(self, timeout: float = 90_000) -> None:
        """Wait for a started kernel that is idle (before it starts, the page says No Kernel, idle)."""
        self.page.wait_for_function(
            """() => {
                const panel = document.querySelector('.jp-NotebookPanel:not(.lm-mod-hidden)');
                const name = panel && panel.querySelector('.jp-Toolbar-kernelName');
                const state = panel && panel.querySelector('.jp-Notebook-ExecutionIndicator');
                return name && !/No Kernel/.test(name.textContent)
                       && state && state.getAttribute('data-status') === 'idle';
            }""", timeout=timeout)

    def run_all(self) -> None:
        """Run → Run All Cells, from the menu bar."""
        self.page.click(".lm-MenuBar-itemLabel:text-is('Run')")
        self.page.click(".lm-Menu-itemLabel:text-is('Run All Cells')")

    def wait_all_run(self, timeout: float = 180_000) -> None:
        """Wait until no cell is queued or running ([*]) and the kernel is idle."""
        self.page.wait_for_function(
            """() => [...document.querySelectorAll('.jp-NotebookPanel:not(.lm-mod-hidden) .jp-InputPrompt')]
                     .every(p => !p.textContent.includes('*'))""", timeout=timeout)
        self.wait_kernel_idle(timeout)

    def errors(self) -> list[str]:
        """The tracebacks shown in the notebook."""
        return self.page.locator("[data-mime-type='application/vnd.jupyter.error']").all_inner_texts()

    def widget_reprs(self) -> list[str]:
        """Outputs that show a widget as text (IntSlider(value=…)) instead of drawing it."""
        texts = self.page.locator(".jp-OutputArea-output[data-mime-type='text/plain']").all_inner_texts()
        missing = self.page.get_by_text("Error displaying widget").all_inner_texts()
        return [t[:200] for t in texts if re.search(WIDGET_REPR, t)] + missing

    def kernel(self, code: str, timeout: float = 30.0) -> str:
        """Run code in this notebook's kernel (for what the page does not show); its stdout."""
        return self.server.run_in_kernel(self.path, code, timeout)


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


@pytest.fixture
def open_notebook(page, lab_server):
    """open_notebook("notebooks/x.ipynb") -> a Notebook open in a fresh tab (not yet run)."""
    def _open(path: str) -> Notebook:
        notebook = Notebook(page, lab_server, path)
        notebook.open_seconds = notebook.open()
        return notebook
    return _open


@pytest.fixture(scope="session")
def lab_server(tmp_path_factory):
    server = LabServer(tmp_path_factory.mktemp("jupyterlab"))
    try:
        server.start()
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="session")
def chromium(tmp_path_factory):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=str(CHROMIUM),
            headless=True, args=CHROMIUM_ARGS, viewport={"width": 1280, "height": 960})
        try:
            yield context
        finally:
            context.close()


@pytest.fixture
def page(chromium, lab_server, request):
    """A fresh tab; on failure it saves a screenshot and prints the page's console errors."""
    shot = SCREENSHOTS / f"failed-{request.node.name}.png"
    shot.unlink(missing_ok=True)
    page = chromium.new_page()
    page.set_default_timeout(30_000)
    console: list[str] = []
    page.on("console", lambda m: console.append(f"{m.type}: {m.text}") if m.type in ("error", "warning")
            else None)
    page.on("pageerror", lambda e: console.append(f"pageerror: {e}"))
    yield page
    failed = getattr(request.node, "rep_call", None) is not None and request.node.rep_call.failed
    if failed:
        SCREENSHOTS.mkdir(exist_ok=True)
        try:
            page.screenshot(path=str(shot))
        except Exception as exc:  # the page may be gone; the report matters more
            console.append(f"(no failure screenshot: {exc})")
        print("\n--- browser console ---\n" + "\n".join(console[-40:]))
        print("\n--- JupyterLab log ---\n" + lab_server.log_text()[-3000:])
    page.close()
    lab_server.shutdown_kernels()  # the next lesson gets the (two, shared) cores


NOTES = pytest.StashKey[list]()


@pytest.fixture
def note(request):
    """note("...") prints a measurement and repeats it in the run's summary (shown even when
    pytest captures the output of passing tests)."""
    notes = request.config.stash.setdefault(NOTES, [])

    def _note(line: str) -> None:
        print(line)
        notes.append(line)
    return _note


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    notes = config.stash.get(NOTES, [])
    if notes:
        terminalreporter.section("the lessons in the browser: timings")
        for line in notes:
            terminalreporter.line(line)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)
