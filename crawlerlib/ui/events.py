"""Keyboard and mouse for the apps, through ipyevents.

A text field that listens for W A S D works only while it has the focus; a
key pressed anywhere else goes to JupyterLab, where ``s`` saves, ``a`` inserts
a cell and ``d d`` deletes one. ipyevents (a small, well-kept widget library)
gives a widget the keys while the mouse pointer is over it: it stops each key
event there (no JupyterLab shortcut, no page scroll) and hands it to Python.
Notebook 7 looks at its shortcuts before ipyevents sees the key, so the key area
also carries Lumino's ``data-lm-suppress-shortcuts`` attribute (:data:`MARK_AREA`).

- :class:`KeyArea` — arrow keys and W A S D on an area of the dashboard, with
  a line of text that says whether the area has the keys right now.
- :class:`CellClicks` — a click on a drawn grid picks the cell under the pointer
  (the geometry comes from :func:`crawlerlib.ui.draw.cell_at`, the same numbers
  the drawing used).

Both take plain event dictionaries (what ipyevents sends), so tests drive them
with synthetic events: ``area.handle({"type": "keydown", "key": "ArrowUp"})``.
"""

from __future__ import annotations

from collections.abc import Callable

import ipywidgets as widgets

from crawlerlib import draw
from crawlerlib.worlds.actions import Action

#: Keys and what they do: a move, or ``"greedy"`` (one greedy move).
KEYS = {
    "arrowup": Action.UP, "w": Action.UP,
    "arrowdown": Action.DOWN, "s": Action.DOWN,
    "arrowleft": Action.LEFT, "a": Action.LEFT,
    "arrowright": Action.RIGHT, "d": Action.RIGHT,
    "g": "greedy",
}
#: The same by physical key (``event.code``), so W A S D work on any keyboard layout.
CODES = {"KeyW": Action.UP, "KeyS": Action.DOWN, "KeyA": Action.LEFT, "KeyD": Action.RIGHT,
         "KeyG": "greedy"}
HAS_KEYS = "⌨ keys on: ← ↑ → ↓ / W A S D, G greedy"
NO_KEYS = "point here to steer: ← ↑ → ↓ / W A S D"
#: The attribute that makes Lumino (JupyterLab, Notebook 7) skip its keyboard shortcuts for a key
#: whose target is inside the element that carries it.
SUPPRESS_SHORTCUTS = "data-lm-suppress-shortcuts"
#: Puts :data:`SUPPRESS_SHORTCUTS` on the key area's own element once the front end shows it.
#: ipywidgets cannot set an attribute on a widget's element, so a hidden image that cannot load
#: sets it from its ``onerror`` (an HTML widget's content is the page's HTML, and its inline
#: handlers run; nothing else runs). Where they do not run, nothing breaks: keys still steer,
#: only Notebook 7's shortcuts are not held back.
_MARK_SCRIPT = (f"var a=this.closest('.cl-key-area');"
                f"if(a){{a.setAttribute('{SUPPRESS_SHORTCUTS}','true')}}")
MARK_AREA = f'<img alt="" src="data:," style="display:none" onerror="{_MARK_SCRIPT}">'


def key_action(event: dict):
    """The move a key event asks for (an :class:`Action` or ``"greedy"``), or ``None``.

    Keys with Ctrl, Alt or Meta are left alone (they are the browser's and JupyterLab's).
    """
    if event.get("ctrlKey") or event.get("altKey") or event.get("metaKey"):
        return None
    action = CODES.get(str(event.get("code", "")))
    if action is None:
        action = KEYS.get(str(event.get("key", "")).lower())
    return action


def _event_widget(source, events: list[str], *, prevent_default: bool):
    """An ipyevents ``Event`` on ``source``, or ``None`` where ipyevents is not installed."""
    try:
        from ipyevents import Event
    except ImportError:
        return None
    return Event(source=source, watched_events=events, prevent_default_action=prevent_default,
                 ignore_modifier_key_events=True)


class KeyArea:
    """An area that takes the arrow keys and W A S D while the mouse pointer is over it.

    Args:
        content: the widgets the area shows (e.g. the robot's picture).
        on_key: called with the :class:`Action` (or ``"greedy"``) of every key pressed.

    Attributes:
        widget: the area (a ``VBox``: the content, then the line that says who has the keys).
        label: that line.
        active: whether the pointer is over the area (the area has the keys).
        events: the ipyevents ``Event`` (``None`` without ipyevents).
    """

    def __init__(self, content: list, on_key: Callable[[object], None]) -> None:
        self.on_key = on_key
        self.active = False
        self.label = widgets.HTML(self._label_text())
        self.label.add_class("cl-key-status")
        self.widget = widgets.VBox(list(content) + [self.label])
        self.widget.add_class("cl-key-area")
        self.events = _event_widget(self.widget, ["keydown", "mouseenter", "mouseleave"],
                                    prevent_default=True)
        if self.events is not None:
            self.events.on_dom_event(self.handle)
        else:
            self.label.value = draw.escape("keys need ipyevents (pip install ipyevents); use the "
                                          "buttons of the Human trainer tab")

    def _label_text(self) -> str:
        if self.active:
            text = f'<span style="color:#1565c0"><b>{draw.escape(HAS_KEYS)}</b></span>'
        else:
            text = f'<span style="color:#616161">{draw.escape(NO_KEYS)}</span>'
        # a div wraps without a widget's tall lines
        return f'<div style="line-height:1.35">{text}</div>{MARK_AREA}'

    def handle(self, event: dict) -> None:
        """Handle one ipyevents event dictionary (keydown, mouseenter, mouseleave)."""
        kind = event.get("type") or event.get("event")
        if kind == "mouseenter":
            self.active = True
        elif kind == "mouseleave":
            self.active = False
        elif kind == "keydown":
            self.active = True  # ipyevents sends keys only while the pointer is here
            action = key_action(event)
            if action is not None:
                self.on_key(action)
        else:
            return
        self.label.value = self._label_text()


class CellClicks:
    """Clicks on a grid drawing pick cells.

    Args:
        picture: the ``HTML`` widget that shows the grid's SVG.
        geometry: called with no arguments, returns ``(rows, cols, cell)`` of the drawing
            now (the same ``cell`` the drawing was made with, ``None`` for the default).
        on_cell: called with the label (``"B3"``) of the cell clicked.
        zoom: the drawing's zoom.
    """

    def __init__(self, picture, geometry: Callable[[], tuple], on_cell: Callable[[str], None], *,
                 zoom: float = 1.0) -> None:
        self.geometry = geometry
        self.zoom = zoom
        self.on_cell = on_cell
        self.events = _event_widget(picture, ["click"], prevent_default=False)
        if self.events is not None:
            self.events.on_dom_event(self.handle)

    def handle(self, event: dict) -> str | None:
        """Handle one click event; returns the label of the cell picked (``None``: no cell there)."""
        if (event.get("type") or event.get("event")) != "click":
            return None
        x, y = event.get("relativeX"), event.get("relativeY")
        if x is None or y is None:
            return None
        rows, cols, cell = self.geometry()
        zoom = self.zoom
        shown = event.get("boundingRectWidth")
        drawn = draw.grid_width(rows, cols, cell=cell) * zoom
        if shown and 0 < float(shown) < drawn:  # the page shows the drawing smaller (max-width)
            zoom *= float(shown) / drawn
        label = draw.cell_at(float(x), float(y), rows, cols, cell=cell, zoom=zoom)
        if label is not None:
            self.on_cell(label)
        return label
