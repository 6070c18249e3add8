"""The lessons in a real browser: JupyterLab driven through Debian's Chromium.

Headless tests prove the widgets' logic; these prove what a student meets: the widgets
are drawn as widgets (not as text), a run animates, and clicks and drags reach the kernel
while it learns. Fixtures (the server, the browser, the Notebook driver) are in conftest.py.
"""

from __future__ import annotations

import re

import nbformat

from crawlerlib import __version__  # noqa: F401 - the package must import in this environment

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


def test_widgets_work_in_jupyterlab(lab_server, open_notebook):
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
    print(f"\nsmoke: a kernel thread's label updates reached the page at {updates / 2.0:.0f} per s "
          f"(sent at 25 per s); notebook opened in {nb.open_seconds:.1f} s")
    assert updates >= 10, "a background thread's widget updates do not reach the page"
    nb.kernel("stop.set()")
