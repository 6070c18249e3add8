"""ipywidgets apps for the lessons; they call the pure functions of the library and draw SVG.

- :class:`RewardEditor` — the grid-world editor (lesson 01), with a Q-values tab and live mode.
- :class:`ValueIterationStepper` — value iteration one sweep at a time (lesson 02).
- :class:`LearningDashboard` — learning with live controls, views and the robot switch (lessons 03–05).

The pictures come from :mod:`crawlerlib.draw` (pure functions returning SVG
strings, usable without ipywidgets); the settings and the learning objects of the
dashboard live in a widget-free :class:`~crawlerlib.ui.session.LearningSession`; learning runs in a
:class:`~crawlerlib.ui.runner.Runner` thread; keys and clicks on the drawings
come through ipyevents (:mod:`crawlerlib.ui.events`). Built on stock ipywidgets
and ipyevents, so the apps work in JupyterLab, Notebook 7, VS Code and Voilà
(without ipyevents the buttons and drop-downs still work). The apps are
imported on first use, so ``crawlerlib.ui.session`` works without ipywidgets.
"""

from __future__ import annotations

import importlib

_APPS = {
    "LearningDashboard": "crawlerlib.ui.dashboard",
    "RewardEditor": "crawlerlib.ui.editor",
    "ValueIterationStepper": "crawlerlib.ui.stepper",
    "Runner": "crawlerlib.ui.runner",
}

#: Modules that ``crawlerlib.ui.<name>`` finds without an import of their own (none needs ipywidgets).
_MODULES = ("session",)

__all__ = list(_APPS)


def __getattr__(name: str):
    if name in _MODULES:
        return importlib.import_module(f"crawlerlib.ui.{name}")
    module = _APPS.get(name)
    if module is None:
        raise AttributeError(f"module 'crawlerlib.ui' has no attribute {name!r}")
    try:
        value = getattr(importlib.import_module(module), name)
    except ImportError as error:
        if "ipywidgets" in str(error):
            raise ImportError("the widgets need ipywidgets: pip install ipywidgets "
                              "(and jupyterlab_widgets for JupyterLab)") from error
        raise
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_APPS) | set(_MODULES))
