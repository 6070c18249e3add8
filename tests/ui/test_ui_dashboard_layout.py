"""The compact layout for a lecture and the larger font for a projector (headless: the widget
tree and the drawings' sizes; the browser tests measure the page)."""

import xml.etree.ElementTree as ET

import ipywidgets as widgets
import pytest

import crawlerlib as cl
from crawlerlib.ui.dashboard import LearningDashboard
from crawlerlib.worlds.crawler import CrawlerSim

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def dashboards():
    made = []

    def make(env=None, **options):
        options.setdefault("speed", None)
        options.setdefault("name", f"layout-{len(made)}")
        dashboard = LearningDashboard(env if env is not None else CrawlerSim(noise=0.0, seed=0), **options)
        made.append(dashboard)
        return dashboard

    yield make
    for dashboard in made:
        dashboard.close()


def descendants(widget):
    yield widget
    for child in getattr(widget, "children", ()):
        yield from descendants(child)


def size(svg_text):
    root = ET.fromstring(svg_text)
    return float(root.get("width")), float(root.get("height"))


def test_compact_puts_the_pictures_beside_one_short_row_of_sliders(dashboards):
    d = dashboards(layout="compact")
    d.run(10)
    top = d.widget.children
    rows = [w for w in top if isinstance(w, widgets.HBox)]
    sliders = [w for w in rows if d.epsilon_slider in w.children]
    assert len(sliders) == 1
    assert list(sliders[0].children) == [d.speed_slider, d.epsilon_slider, d.alpha_slider, d.gamma_slider]
    pictures = next(w for w in rows if d.key_area.widget in w.children)
    assert d.reward_plot in pictures.children[1].children and d.gait_view in pictures.children[1].children
    folded = d.more.children[0].children
    assert d.more in top and d.tabs in folded and d.editor.widget in folded
    assert d.more.selected_index is None  # folded away
    every = list(descendants(d.widget))
    for widget in (d.epsilon_slider, d.alpha_slider, d.gamma_slider):  # each shown once
        assert every.count(widget) == 1
    assert "cl-layout-compact" in d.widget._dom_classes and "cl-more" in d.more._dom_classes


@pytest.mark.parametrize("scale", [1.0, 1.5])
def test_compact_fits_a_1024_by_768_screen(dashboards, scale):
    d = dashboards(layout="compact", font_scale=scale)
    d.run(10)
    robot, plot, gaits = size(d.robot_view.value), size(d.reward_plot.value), size(d.gait_view.value)
    assert robot[0] + plot[0] <= 840 - 10  # two columns: JupyterLab at 1024 px, side bar closed
    line = 22 * scale
    widget_rows = 2 * 32 * scale + 2 * line  # buttons and sliders; counter and status
    pictures = max(robot[1] + line, plot[1] + gaits[1] + line)  # the key line, the hint
    folded = 36 * scale  # the folded header
    assert widget_rows + pictures + folded <= 768 - 120  # the browser's and the page's own bars
    row = sum(float(w.layout.width.rstrip("px")) for w in (d.speed_slider, d.epsilon_slider,
                                                            d.alpha_slider, d.gamma_slider))
    buttons = sum(float(b.layout.width.rstrip("px")) for b in (d.start_button, d.pause_button, d.step_button,
                                                                d.reset_button, d.learning_toggle))
    assert row <= 840 and buttons <= 840  # JupyterLab's notebook at 1024 px, side bar closed


def test_full_layout_is_unchanged_by_default(dashboards):
    d = dashboards()
    assert d.layout == "full" and d.more is None and d.tabs in d.widget.children
    assert size(d.robot_view.value) == (380, 170)


def test_font_scale_scales_the_widgets_text_and_the_drawings(dashboards):
    d = dashboards(font_scale=1.5)
    d.run(5)
    style = d.widget.children[0]
    assert isinstance(style, widgets.HTML) and "--jp-widgets-font-size:20px" in style.value
    assert "cl-font-150" in d.widget._dom_classes
    assert size(d.robot_view.value) == (570, 255)
    view_box = ET.fromstring(d.robot_view.value).get("viewBox")
    assert view_box == "0 0 380 170"  # the same drawing, shown larger
    assert size(d.editor.picture.value)[0] == pytest.approx(1.5 * float(
        ET.fromstring(d.editor.picture.value).get("viewBox").split()[2]), abs=1)
    plain = dashboards(name="plain")
    first = plain.widget.children[0]
    assert not isinstance(first, widgets.HTML) or "<style>" not in first.value


@pytest.mark.parametrize("options, message", [
    ({"layout": "tiny"}, "layout"), ({"font_scale": 5}, "font_scale"), ({"font_scale": "big"}, "font_scale")])
def test_a_wrong_layout_or_font_scale_is_refused(dashboards, options, message):
    with pytest.raises(ValueError, match=message):
        dashboards(**options)


def test_defaults_come_from_the_lab_settings_when_there_are_some(dashboards, monkeypatch):
    import sys
    import types

    settings = types.ModuleType("crawlerlib.learning.settings")
    settings.LAB_SETTINGS = {"algorithm": "sarsa", "alpha": 1.0, "gamma": 0.9, "epsilon": 0.0,
                             "initial": 40.0}
    monkeypatch.setitem(sys.modules, "crawlerlib.learning.settings", settings)
    d = dashboards(cl.recorded_robot())
    assert d.algorithm_dropdown.value == "SARSA" and d.learner.alpha == 1.0
    assert d.policies["ε-greedy"].epsilon == 0.0 and d.initial_field.value == 40.0
    assert float(d.Q.values[0, 1]) == 40.0
    given = dashboards(cl.recorded_robot(), alpha=0.3, epsilon=0.2, initial=0, algorithm="Q-learning")
    chosen = (given.learner.alpha, given.policies["ε-greedy"].epsilon, given.initial_field.value)
    assert chosen == (0.3, 0.2, 0)
