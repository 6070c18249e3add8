"""Fixtures for the browser tests: Jupyter servers on 127.0.0.1 and Debian's Chromium.

Every test in this folder is marked ``browser``. Without ``/usr/bin/chromium``, Playwright
for Python, JupyterLab, Notebook 7 or Voilà the tests are skipped with a reason that says
what to install; ``.ci/run`` installs Chromium, so CI always runs them.

Each test gets its own server — ``lab_server`` (JupyterLab), ``notebook_server``
(Notebook 7) or ``voila_server`` (the presenter page, started with the command that
``python run.py present`` runs). A server serves a temporary copy of ``notebooks/``
(running a lesson never touches the committed notebooks), with its own config, data,
runtime, settings and workspace directories, a random token and a free port; it is
stopped with its kernels when the test ends, also when the test fails (then its log is
printed with the page's console and a screenshot is saved in ``screenshots/``).

The drivers that use a page the way a student does are in ``browser_drivers.py``.
"""

from __future__ import annotations

import glob
import importlib.util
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
#: JupyterLab / Notebook 7 user settings for the test servers: no autosave, no news or
#: update checks, every cell attached to the page (so widgets below the fold are in the
#: DOM), and the notebook's own kernel started without asking.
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
                         ("jupyterlab", "jupyterlab"), ("jupyterlab_widgets", "jupyterlab_widgets"),
                         ("notebook", "notebook (Notebook 7)"), ("voila", "voila")):
        try:
            __import__(module)
        except ImportError:
            return f"browser tests need {hint} in {sys.prefix} (python run.py installs environment.txt)"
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


def run_script():
    """run.py as a module: the tests start the presenter with the very command it runs."""
    spec = importlib.util.spec_from_file_location("crawlerlib_run_script", ROOT / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class Server:
    """A Jupyter-based server started from this environment's Python; stop() always stops it.

    Subclasses say which command to run (:meth:`command`) and when it is ready (:meth:`ready`).
    """

    name = "server"

    def __init__(self, base: Path):
        self.base = base
        self.root = base / "root"
        self.runtime = base / "runtime"
        self.token = secrets.token_hex(16)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = base / f"{self.name}.log"
        self.proc: subprocess.Popen | None = None
        self.log = None

    def command(self) -> list:
        raise NotImplementedError

    def ready(self) -> bool:
        raise NotImplementedError

    def environment(self) -> dict:
        settings = self.base / "settings"
        for plugin, values in LAB_SETTINGS.items():
            path = settings / f"{plugin}.jupyterlab-settings"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(values))
        return dict(os.environ,
                    JUPYTER_CONFIG_DIR=str(self.base / "config"),
                    JUPYTER_DATA_DIR=str(self.base / "data"),
                    JUPYTER_RUNTIME_DIR=str(self.runtime),
                    JUPYTERLAB_SETTINGS_DIR=str(settings),
                    JUPYTERLAB_WORKSPACES_DIR=str(self.base / "workspaces"),
                    IPYTHONDIR=str(self.base / "ipython"),
                    PYDEVD_DISABLE_FILE_VALIDATION="1")

    def start(self, timeout: float = 90.0) -> None:
        shutil.copytree(ROOT / "notebooks", self.root / "notebooks",
                        ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        env = self.environment()
        self.runtime.mkdir(parents=True, exist_ok=True)
        self.log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.command(), cwd=self.root, env=env, stdout=self.log,
                                     stderr=subprocess.STDOUT, start_new_session=True,
                                     preexec_fn=_term_with_parent)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.name} exited with {self.proc.returncode}:\n{self.log_text()}")
            try:
                if self.ready():
                    return
            except (OSError, urllib.error.URLError):
                pass
            time.sleep(0.3)
        raise RuntimeError(f"{self.name} did not answer within {timeout:.0f} s:\n{self.log_text()}")

    def get(self, path: str, timeout: float = 10.0) -> bytes:
        request = urllib.request.Request(self.url + path, headers={"Authorization": f"token {self.token}"})
        with urllib.request.urlopen(request, timeout=timeout) as response:
            return response.read()

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace")[-6000:] if self.log_path.exists() else ""

    # --- the kernels --------------------------------------------------------------------------
    def connection_file(self, notebook: str) -> Path:
        raise NotImplementedError

    def run_in_kernel(self, notebook: str, code: str, timeout: float = 30.0) -> str:
        """Run code in the notebook's own kernel (a second client) and return its stdout.

        For what the page does not show, such as the policy's ε. The page does not display
        this output (it belongs to another client's request).
        """
        from queue import Empty

        from jupyter_client import BlockingKernelClient

        client = BlockingKernelClient(connection_file=str(self.connection_file(notebook)))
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

    def graceful_stop(self) -> None:
        """Ask the server to stop (subclasses: an API call); stop() kills what is left."""

    def stop(self) -> None:
        if self.proc is None:
            return
        if self.proc.poll() is None:
            try:
                self.graceful_stop()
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
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # kernels left in the group, if any
        except ProcessLookupError:
            pass
        if self.log is not None:
            self.log.close()


class JupyterServer(Server):
    """JupyterLab (``app="lab"``) or Notebook 7 (``app="notebook"``)."""

    def __init__(self, base: Path, app: str = "lab"):
        self.app = app
        self.name = {"lab": "JupyterLab", "notebook": "Notebook 7"}[app]
        super().__init__(base)

    def command(self) -> list:
        own = {"lab": ["--LabApp.news_url=", "--LabApp.extension_manager=readonly",
                       "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
                       "--LabApp.expose_app_in_browser=True"],
               "notebook": ["--JupyterNotebookApp.expose_app_in_browser=True"]}[self.app]
        return [sys.executable, "-m", "jupyter", self.app, "--no-browser", "--allow-root",
                "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={self.port}", "--ServerApp.port_retries=0",
                f"--IdentityProvider.token={self.token}", f"--ServerApp.root_dir={self.root}", *own]

    def ready(self) -> bool:
        self.api("GET", "/api/status")
        self.api("GET", "/lab/api/settings")
        return True

    def api(self, method: str, path: str, body: dict | None = None, timeout: float = 10.0):
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.url + path, data=data, method=method,
                                         headers={"Authorization": f"token {self.token}",
                                                  "Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=timeout) as response:
            text = response.read()
        return json.loads(text) if text else None

    def notebook_url(self, path: str) -> str:
        if self.app == "lab":
            return f"{self.url}/lab/tree/{path}?token={self.token}&reset"
        return f"{self.url}/notebooks/{path}?token={self.token}"

    lab_url = notebook_url  # the name the first tests used

    def kernel_id(self, notebook: str) -> str:
        for session in self.api("GET", "/api/sessions"):
            if session.get("path") == notebook and session.get("kernel"):
                return session["kernel"]["id"]
        raise LookupError(f"no kernel runs {notebook}")

    def connection_file(self, notebook: str) -> Path:
        return self.runtime / f"kernel-{self.kernel_id(notebook)}.json"

    def shutdown_kernels(self) -> None:
        for session in self.api("GET", "/api/sessions"):
            try:
                self.api("DELETE", f"/api/sessions/{session['id']}", timeout=20)
            except (OSError, urllib.error.URLError):
                pass

    def graceful_stop(self) -> None:
        self.api("POST", "/api/shutdown", timeout=5)  # also shuts down the kernels


#: LabServer is JupyterLab (the name the first tests used).
LabServer = JupyterServer


class VoilaServer(Server):
    """``python run.py present``'s command: Voilà serving notebooks/present.ipynb alone."""

    name = "Voilà"

    def command(self) -> list:
        run = run_script()
        return run.command("present", Path(sys.executable),
                           ["--no-browser", f"--port={self.port}", "--Voila.ip=127.0.0.1",
                            f"--token={self.token}", "--show_tracebacks=True",
                            f"--Voila.connection_dir_root={self.runtime}"])

    def ready(self) -> bool:
        # Not GET /: that renders the notebook (starts a kernel). The log says when it listens.
        if "Voilà is running at" not in self.log_text() and "Voila is running at" not in self.log_text():
            return False
        with socket.create_connection(("127.0.0.1", self.port), timeout=2):
            return True

    def page_url(self) -> str:
        return f"{self.url}/?token={self.token}"

    def connection_file(self, notebook: str = "notebooks/present.ipynb") -> Path:
        """The kernel of the page (Voilà starts one per page view; the tests open one)."""
        files = sorted(glob.glob(str(self.runtime / "**" / "kernel-*.json"), recursive=True),
                       key=os.path.getmtime)
        if not files:
            raise LookupError("no Voilà kernel runs (is the page open?)")
        return Path(files[-1])


# --- fixtures ---------------------------------------------------------------------------------------


def _serving(server: Server, request):
    """Start ``server``; stop it after the test, printing its log if the test failed."""
    try:
        server.start()
        yield server
    finally:
        if _failed(request):
            print(f"\n--- {server.name} log ---\n" + server.log_text()[-3000:])
        server.stop()


@pytest.fixture
def lab_server(tmp_path_factory, request):
    """A JupyterLab server of this test's own."""
    yield from _serving(JupyterServer(tmp_path_factory.mktemp("jupyterlab"), "lab"), request)


@pytest.fixture
def notebook_server(tmp_path_factory, request):
    """A Notebook 7 server of this test's own."""
    yield from _serving(JupyterServer(tmp_path_factory.mktemp("notebook7"), "notebook"), request)


@pytest.fixture
def voila_server(tmp_path_factory, request):
    """Voilà serving the presenter page, started as ``python run.py present`` starts it."""
    yield from _serving(VoilaServer(tmp_path_factory.mktemp("voila")), request)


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


def _failed(request) -> bool:
    report = getattr(request.node, "rep_call", None)
    return report is not None and report.failed


@pytest.fixture
def page(chromium, request):
    """A fresh tab; on failure a screenshot and the page's console errors are kept (see
    pytest_runtest_makereport: taken while the test's servers still run)."""
    shot = SCREENSHOTS / f"failed-{request.node.name}.png"
    shot.unlink(missing_ok=True)
    page = chromium.new_page()
    page.set_default_timeout(30_000)
    console: list[str] = []
    page.on("console", lambda m: console.append(f"{m.type}: {m.text}") if m.type in ("error", "warning")
            else None)
    page.on("pageerror", lambda e: console.append(f"pageerror: {e}"))
    request.node.browser_console = console
    try:
        yield page
    finally:
        page.close()


def _keep_failure(item, report) -> None:
    """The failed test's page as it was (screenshot) and its console, before any teardown."""
    page = item.funcargs.get("page")
    if page is None or page.is_closed():
        return
    console = getattr(item, "browser_console", [])
    SCREENSHOTS.mkdir(exist_ok=True)
    try:
        page.screenshot(path=str(SCREENSHOTS / f"failed-{item.name}.png"))
    except Exception as exc:  # the page may be gone; the report matters more
        console.append(f"(no failure screenshot: {exc})")
    report.sections.append(("browser console", "\n".join(console[-40:])))


@pytest.fixture
def open_notebook(page, lab_server):
    """open_notebook("notebooks/x.ipynb") -> a Notebook open in JupyterLab (not yet run)."""
    from browser_drivers import Notebook

    def _open(path: str) -> Notebook:
        notebook = Notebook(page, lab_server, path)
        notebook.open_seconds = notebook.open()
        return notebook
    return _open


@pytest.fixture
def open_notebook7(page, notebook_server):
    """open_notebook7("notebooks/x.ipynb") -> a Notebook open in Notebook 7 (not yet run)."""
    from browser_drivers import Notebook

    def _open(path: str) -> Notebook:
        notebook = Notebook(page, notebook_server, path)
        notebook.open_seconds = notebook.open()
        return notebook
    return _open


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
    if report.when == "call" and report.failed:
        _keep_failure(item, report)
