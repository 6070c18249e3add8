"""SVG primitives: a document, text, numbers, colours and escaping, shared by every drawing.

Plain strings, no widgets: a drawing is a string a test can look inside and any
front end shows (an ``ipywidgets.HTML``, a notebook's ``IPython.display.SVG``).
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence

import numpy as np

FONT = "font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif"
POSITIVE, NEGATIVE, ZERO = "#1b7a34", "#c62828", "#9e9e9e"
CURRENT_FILL, SELECTED_STROKE, TERMINAL_FILL = "#ffe680", "#1565c0", "#cfd8dc"
#: Colours of gait overlays, in order: the learned gait, the best gait, others.
GAIT_COLORS = ("#1565c0", "#2e7d32", "#ef6c00", "#6a1b9a")


# --- small reusable helpers ------------------------------------------------------------------

def document(width: float, height: float, body: str | Sequence[str], title: str = "",
             block: bool = False, zoom: float = 1.0) -> str:
    """Wrap SVG shapes in an ``<svg>`` element of the given size (pixels).

    ``block``: displayed as a block, so the drawing starts exactly at its widget's top
    left corner (clicks on a grid are mapped to cells from there, :func:`cell_at`).
    ``zoom``: shown that many times larger, text and all (e.g. 1.5 for a projector); the
    drawing's own coordinates (``viewBox``) stay the same.
    """
    shapes = body if isinstance(body, str) else "".join(body)
    heading = f"<title>{escape(title)}</title>" if title else ""
    # max-width: a drawing wider than its place is shown smaller, never cut off
    style = FONT + ";max-width:100%;height:auto" + (";display:block" if block else "")
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width * zoom:.0f}" '
            f'height="{height * zoom:.0f}" viewBox="0 0 {width:.0f} {height:.0f}" '
            f'style="{style}">{heading}{shapes}</svg>')


def escape(text: object) -> str:
    """Text made safe to put inside SVG."""
    return html.escape(str(text), quote=True)


#: A red error line in a status widget (the apps' one error style).
ERROR_HTML = '<span style="color:#c62828"><b>{}</b></span>'


def error_html(message: object) -> str:
    """``message`` as a red, escaped error line for an ``HTML`` status widget."""
    return ERROR_HTML.format(escape(message))


def number(value: float) -> str:
    """A short form of a number for a small cell: ``17``, ``-3.5``, ``120``, ``0.4``."""
    value = float(value)
    if not math.isfinite(value):
        return "∞" if value > 0 else ("-∞" if value < 0 else "?")
    if value == int(value) and abs(value) < 1e5:
        return str(int(value))
    if abs(value) >= 10:
        return f"{value:.0f}"
    text = f"{value:.1f}"
    return "0" if text in ("0.0", "-0.0") else text


def color(value: float, scale: float) -> str:
    """A fill colour for ``value`` on a diverging scale: red (−scale) – white (0) – green (+scale)."""
    if scale <= 0 or not math.isfinite(value):
        return "#ffffff"
    t = max(-1.0, min(1.0, value / scale))
    if t >= 0:  # white -> green #43a047
        r, g, b = 255 - 188 * t, 255 - 95 * t, 255 - 184 * t
    else:  # white -> red #e53935
        r, g, b = 255 + 26 * t, 255 + 198 * t, 255 + 202 * t
    return f"#{int(r):02x}{int(g):02x}{int(b):02x}"


def colors(values: np.ndarray, scale: float) -> np.ndarray:
    """:func:`color` of every entry of an array, as an array of ``"#rrggbb"`` strings."""
    values = np.asarray(values, dtype=float)
    if scale <= 0:
        return np.full(values.shape, "#ffffff", dtype=object)
    t = np.clip(np.nan_to_num(values / scale, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)
    pos = t >= 0
    r = np.where(pos, 255 - 188 * t, 255 + 26 * t).astype(int)
    g = np.where(pos, 255 - 95 * t, 255 + 198 * t).astype(int)
    b = np.where(pos, 255 - 184 * t, 255 + 202 * t).astype(int)
    codes = (r << 16) | (g << 8) | b
    return np.array([f"#{code:06x}" for code in codes.ravel().tolist()], dtype=object).reshape(values.shape)


def text_color(value: float) -> str:
    """Green for a positive number, red for a negative one, grey for zero."""
    return POSITIVE if value > 0 else NEGATIVE if value < 0 else ZERO


def arrow(x: float, y: float, direction: int, length: float, colour: str) -> str:
    """A horizontal arrow starting at (x, y), pointing right (+1) or left (−1)."""
    tip = x + direction * length
    head = tip - direction * 8
    return (f'<line x1="{x:.1f}" y1="{y:.1f}" x2="{tip:.1f}" y2="{y:.1f}" stroke="{colour}" '
            f'stroke-width="3"/><polygon points="{tip:.1f},{y:.1f} {head:.1f},{y - 5:.1f} '
            f'{head:.1f},{y + 5:.1f}" fill="{colour}"/>')


def _text(x: float, y: float, content: str, size: float, fill: str = "#212121",
          anchor: str = "middle", extra: str = "") -> str:
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size:.1f}" fill="{fill}" '
            f'text-anchor="{anchor}"{extra}>{content}</text>')
