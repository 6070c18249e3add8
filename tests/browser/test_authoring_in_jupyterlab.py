"""An author edits a lesson source as a notebook in JupyterLab (jupytext), and it still builds.

jupytext's server extension serves ``notebooks/src/NN_name.py`` as a notebook (JupyterLab:
right-click → Open With → Jupytext Notebook) and saves it back as the percent-format
``.py``. This goes through the server's contents API, as JupyterLab's page does, and then
opens the source as a notebook in the page.
"""

from __future__ import annotations

import urllib.parse

from browser_drivers import Notebook

from crawlerlib.lessons import authoring

SOURCE = "notebooks/src/02_value_iteration.py"


def _contents(server, path: str) -> str:
    return "/api/contents/" + urllib.parse.quote(path)


def test_a_lesson_source_opens_and_saves_as_a_notebook(lab_server):
    before = authoring.build_notebook(lab_server.root / SOURCE)
    model = lab_server.api("GET", _contents(lab_server, SOURCE) + "?type=notebook&content=1")
    assert model["type"] == "notebook"
    cells = model["content"]["cells"]
    sources = [("".join(c["source"]) if isinstance(c["source"], list) else c["source"]) for c in cells]
    assert [c.source for c in before.cells] == [s.strip("\n") for s in sources][-len(before.cells):]
    # The author adds a sentence to the first text cell and saves from JupyterLab.
    first_text = next(i for i, c in enumerate(cells) if c["cell_type"] == "markdown")
    cells[first_text]["source"] = sources[first_text] + "\n\nAn author's new sentence."
    lab_server.api("PUT", _contents(lab_server, SOURCE),
                   {"type": "notebook", "format": "json", "content": model["content"]})
    text = (lab_server.root / SOURCE).read_text("utf-8")
    assert "# An author's new sentence." in text, "the .py (percent format) was not written"
    after = authoring.build_notebook(lab_server.root / SOURCE)
    changed = [i for i, (a, b) in enumerate(zip(before.cells, after.cells)) if a.source != b.source]
    assert len(after.cells) == len(before.cells) and len(changed) == 1
    assert after.cells[changed[0]].source.endswith("An author's new sentence.")
    assert [c.metadata for c in after.cells] == [c.metadata for c in before.cells], "tags kept"


def test_jupyterlab_opens_a_lesson_source_as_a_notebook(page, lab_server):
    """What right-click → Open With → Jupytext Notebook does, through the app's own command."""
    nb = Notebook(page, lab_server, SOURCE)
    page.goto(f"{lab_server.url}/lab?token={lab_server.token}&reset")
    page.wait_for_function("() => window.jupyterapp && window.jupyterapp.shell")
    page.wait_for_selector("#jp-main-dock-panel")
    page.evaluate("""(path) => window.jupyterapp.commands.execute(
        'docmanager:open', {path, factory: 'Jupytext Notebook'})""", SOURCE)
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell")  # (JupyterLab asks for a kernel: not needed)
    built = authoring.build_notebook(lab_server.root / SOURCE)
    exercises = sum(authoring.EXERCISE in c.metadata.get("tags", []) for c in built.cells)
    assert nb.cell_count() >= len(built.cells)
    shown = page.evaluate("""(path) => {
        const panel = [...window.jupyterapp.shell.widgets('main')]
            .find(w => w.context && w.context.path === path);
        return panel.content.widgets
            .filter(c => (c.model.getMetadata('tags') || []).includes('exercise')).length;
    }""", SOURCE)
    assert shown == exercises > 0, "the exercise tags did not come through"
