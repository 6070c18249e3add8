"""The apps in a real Jupyter kernel: learning runs in the background while other cells execute."""

import nbformat
import pytest
from nbclient import NotebookClient

CELLS = [
    "import crawlerlib as cl, time\n"
    "d = cl.ui.LearningDashboard(cl.recorded_robot(), seed=0, speed=None)\nd",
    "d.start(); time.sleep(1.0)",  # other cells run while it learns
    "d.alpha_slider.value = 0.9; time.sleep(0.3)",
    "d.pause(); print(d.experiment.total_steps > 100, d.learner.alpha, d.runner.error)",
    "cl.ui.RewardEditor(cl.recorded_robot())",
    "s = cl.ui.ValueIterationStepper(cl.recorded_robot()); s.run(5); s",
    "d2 = cl.ui.LearningDashboard(cl.recorded_robot()); print(d.runner.stopped); d2.close()",
]


@pytest.mark.timeout(120)
def test_apps_in_a_kernel():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(source) for source in CELLS]
    NotebookClient(nb, timeout=60, kernel_name="python3").execute()
    outputs = [cell.outputs for cell in nb.cells]
    dashboard = outputs[0][0]["data"]
    assert "application/vnd.jupyter.widget-view+json" in dashboard
    assert dashboard["text/plain"] == "LearningDashboard(Simulation, Q-learning, ε-greedy, 0 steps)"
    assert outputs[3][0]["text"] == "True 0.9 None\n"
    assert outputs[4][0]["data"]["text/plain"] == "RewardEditor(5 × 5, selected A0)"
    assert outputs[5][0]["data"]["text/plain"] == "ValueIterationStepper(γ=0.9, 5 sweeps)"
    assert outputs[6][0]["text"] == "True\n"  # re-running the cell stopped the old runner
    assert not [o for cell in outputs for o in cell if o.get("name") == "stderr"]
