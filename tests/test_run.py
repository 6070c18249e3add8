"""run.py: the commands it runs, and that `python run.py lessons` starts JupyterLab as root."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load_run():
    spec = importlib.util.spec_from_file_location("crawlerlib_run_script", ROOT / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


run = _load_run()
PY = Path("venv-python")


def test_lessons_as_root_passes_allow_root_and_says_so(monkeypatch, capsys):
    monkeypatch.setattr(os, "geteuid", lambda: 0, raising=False)
    cmd = run.command("lessons", PY, [])
    assert cmd == [PY, "-m", "jupyter", "lab", run.FIRST_LESSON, "--allow-root"]
    printed = capsys.readouterr().out.strip().splitlines()
    assert len(printed) == 1 and "--allow-root" in printed[0] and "root" in printed[0]


def test_lessons_as_a_user_or_on_windows_adds_nothing(monkeypatch, capsys):
    monkeypatch.setattr(os, "geteuid", lambda: 1000, raising=False)
    assert run.command("lessons", PY, ["--port=9999"]) == [PY, "-m", "jupyter", "lab", run.FIRST_LESSON,
                                                             "--port=9999"]
    monkeypatch.delattr(os, "geteuid", raising=False)  # Windows has none
    assert not run.running_as_root()
    assert "--allow-root" not in run.command("lessons", PY, [])
    assert capsys.readouterr().out == ""


def test_allow_root_given_by_hand_is_not_doubled(monkeypatch):
    monkeypatch.setattr(os, "geteuid", lambda: 0, raising=False)
    assert run.command("lessons", PY, ["--allow-root"]).count("--allow-root") == 1


def test_present_serves_the_presenter_notebook_with_voila():
    assert run.command("present", PY, ["--port=8867"]) == [PY, "-m", "voila", "notebooks/present.ipynb",
                                                           "--port=8867"]
    nb = json.loads((ROOT / run.PRESENTER).read_text("utf-8"))
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert len(code) == 1 and "LearningDashboard" in "".join(code[0]["source"])
    assert all(not c.get("outputs") for c in code), "the presenter notebook is stored without outputs"


def test_test_command_runs_the_whole_suite_and_passes_extra_arguments():
    cmd = run.command("test", PY, ["tests/learning", "-x"])
    assert cmd[:3] == [PY, "-m", "pytest"] and cmd[-2:] == ["tests/learning", "-x"]
    assert "notebooks/solutions" in cmd and "--nbval" in cmd


def test_an_unknown_command_prints_the_usage_and_installs_nothing(monkeypatch, capsys):
    monkeypatch.setattr(run, "install", lambda: pytest.fail("must not install"))
    assert run.main(["lesson"]) == 2
    assert "python run.py present" in capsys.readouterr().out


@pytest.mark.skipif(not run.running_as_root(), reason="only a root account shows Jupyter's refusal")
def test_the_lessons_command_really_starts_jupyterlab_as_root(tmp_path):
    """The command run.py builds starts a server as root (without the flag Jupyter exits)."""
    cmd = run.command("lessons", Path(sys.executable),
                      ["--no-browser", "--ServerApp.ip=127.0.0.1", "--ServerApp.port=0",
                       "--IdentityProvider.token=test", "--LabApp.news_url=",
                       "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"])
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(tmp_path / "config"),
               JUPYTER_DATA_DIR=str(tmp_path / "data"),
               JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"), IPYTHONDIR=str(tmp_path / "ipython"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "workspaces"))
    log = tmp_path / "lab.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while "http://127.0.0.1:" not in (text := log.read_text(errors="replace")):
            assert proc.poll() is None, f"JupyterLab exited as root:\n{text}"
            assert time.monotonic() < deadline, f"JupyterLab did not start:\n{text}"
            time.sleep(0.2)
        assert "Running as root is not recommended" not in log.read_text(errors="replace")
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_the_presenter_notebook_runs_headless_and_shows_the_dashboard(tmp_path):
    """What Voilà runs: one cell, no error, a widget as its output (the browser test uses it)."""
    import shutil

    from crawlerlib.lessons import authoring

    copy = tmp_path / "present.ipynb"
    shutil.copyfile(ROOT / run.PRESENTER, copy)
    _, nb = authoring.execute_notebook(copy, write=False)
    (cell,) = nb.cells
    kinds = [o["output_type"] for o in cell.outputs]
    assert "error" not in kinds, cell.outputs
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in cell.outputs)
