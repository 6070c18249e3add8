"""The drawing package: one home for the pictures, used by the apps, the plots and the continuous renders."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

import crawlerlib.draw as draw
from crawlerlib.continuous import pole, render
from crawlerlib.worlds.crawler import CrawlerSim


def test_drawing_needs_no_widgets():
    script = ("import sys\n"
              "class Block:\n"
              "    def find_spec(self, name, path=None, target=None):\n"
              "        if name.split('.')[0] in ('ipywidgets', 'ipyevents', 'matplotlib'):\n"
              "            raise ImportError(name)\n"
              "sys.meta_path.insert(0, Block())\n"
              "import crawlerlib.draw as d\n"
              "from crawlerlib.worlds.gridworld import GridWorld\n"
              "print(d.reward_table(GridWorld(2, 2)).startswith('<svg'))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True"


def test_the_body_outline_is_a_box_at_the_rear_wheel_of_a_pose():
    env = CrawlerSim(seed=0)
    env.reset(seed=0)
    env.step(3)
    pose = env.last_poses[-1]
    outline = np.array(draw.body_outline(pose))
    assert outline.shape == (4, 2)
    # the body box starts 2.5 cm behind the rear axle, along the body's pitch
    pitch = np.radians(pose.body_pitch)
    behind = np.array(pose.rear_wheel) + np.array([-2.5 * np.cos(pitch) + 0.6 * np.sin(pitch),
                                                   -2.5 * np.sin(pitch) - 0.6 * np.cos(pitch)])
    assert np.allclose(outline[0], behind)
    svg = draw.robot(env.last_poses)
    assert svg.count('class="body"') == 1 and "distance" in svg


def test_the_pole_drawing_takes_the_track_limit_from_the_environment(monkeypatch):
    before = render.pole_svg(0.0, 0.0)
    monkeypatch.setattr(pole, "TRACK_LIMIT", 1.0)
    after = render.pole_svg(0.0, 0.0)
    assert before != after
    assert render.pole_text(1.0, 0.0).splitlines()[1].index("#") == 49  # the far end of the track


def test_the_plots_running_mean_is_the_drawings_running_average():
    from crawlerlib import plots

    values = np.array([1.0, 3.0, -2.0, 4.0, 0.5])
    assert np.allclose(plots.running_mean(values, 2), draw.running_average(values, 2))
    assert np.allclose(draw.running_average(values, 2), [1.0, 2.0, 0.5, 1.0, 2.25])


def test_draw_and_ui_session_are_found_as_attributes():
    import crawlerlib as cl

    assert cl.draw.reward_table is draw.reward_table
    assert cl.ui.session.LearningSession.__name__ == "LearningSession"
