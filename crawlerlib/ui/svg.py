"""Pure functions that draw the apps' pictures as SVG strings.

Every live picture of the widgets — the reward table, the Q-values, the state
values with their arrows, the robot, the reward curve — is made here, from
arrays and worlds, without knowing about widgets. An SVG string shown in an
``ipywidgets.HTML`` needs no front-end extension (JupyterLab, Notebook 7,
VS Code and Voilà all show it), builds in about a millisecond, and is a plain
string, so tests can look inside it: every cell is a ``<g data-cell="B3">``
group whose ``class`` says whether it is ``selected``, ``current``,
``terminal`` or ``start``, and every number carries its ``data-action``.

Reusable pieces for other drawings: :func:`document` (wrap shapes in an
``<svg>``), :func:`color` (a diverging red–white–green scale),
:func:`number` (short numbers for small cells) and :func:`line_chart`.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence

import numpy as np

from crawlerlib.worlds.actions import ACTION_ARROWS, N_ACTIONS, Action
from crawlerlib.worlds.labels import column_letters, parse_cell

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


def _text(x: float, y: float, content: str, size: float, fill: str = "#212121",
          anchor: str = "middle", extra: str = "") -> str:
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-size="{size:.1f}" fill="{fill}" '
            f'text-anchor="{anchor}"{extra}>{content}</text>')


# --- the grid --------------------------------------------------------------------------------

#: Shared styles of the grid drawings. The class names are prefixed (``cl-``) and the rules
#: are the same in every drawing, because a page shows many SVGs and their styles mix.
#: The numbers at the cells' sides get a white halo, so they stay legible over fills and gait lines.
_STYLE = ("<style>.cl-up,.cl-down{text-anchor:middle}.cl-left{text-anchor:start}"
          ".cl-right{text-anchor:end}"
          ".cl-up,.cl-down,.cl-left,.cl-right{paint-order:stroke;stroke:#fff;"
          "stroke-width:3px;stroke-linejoin:round;stroke-opacity:0.85}"
          f".cl-pos{{fill:{POSITIVE}}}.cl-neg{{fill:{NEGATIVE}}}.cl-zero{{fill:{ZERO}}}"
          ".cl-pale{fill:#cfcfcf}.cl-q{fill:#263238}</style>")
_SIDE_CLASS = ("cl-up", "cl-down", "cl-left", "cl-right")
#: The same halo as attributes, for single texts.
_HALO = (' paint-order="stroke" stroke="#ffffff" stroke-width="3" stroke-linejoin="round"'
         ' stroke-opacity="0.85"')



class _Grid:
    """Where things are in a drawn grid: cell size, margins for the letters and numbers."""

    def __init__(self, rows: int, cols: int, cell: float | None = None, legend_lines: int = 0):
        self.rows, self.cols = rows, cols
        self.cell = float(cell) if cell else float(max(26, min(76, 560 // max(rows, cols))))
        self.left = 10 + 7 * len(str(rows - 1))
        self.top = 18.0
        self.legend = 16.0 * legend_lines
        self.width = self.left + cols * self.cell + 6
        self.height = self.top + rows * self.cell + 6 + self.legend
        self.font = max(7.0, min(14.0, self.cell * 0.18))

    def x(self, col: int) -> float:
        return self.left + col * self.cell

    def y(self, row: int) -> float:
        return self.top + row * self.cell

    def center(self, row: int, col: int) -> tuple[float, float]:
        return self.x(col) + self.cell / 2, self.y(row) + self.cell / 2

    def axes(self) -> str:
        """Column letters on top, row numbers on the left (as in the Teachingbox editor)."""
        size = 11.0
        parts = [_text(self.x(c) + self.cell / 2, self.top - 5, column_letters(c), size, "#555")
                 for c in range(self.cols)]
        parts += [_text(self.left - 4, self.y(r) + self.cell / 2 + 4, str(r), size, "#555", "end")
                  for r in range(self.rows)]
        return "".join(parts)

    def lines(self) -> str:
        """The grid's lines, as one path."""
        x0, y0, x1, y1 = self.x(0), self.y(0), self.x(self.cols), self.y(self.rows)
        d = "".join(f"M{self.x(c):.1f},{y0:.1f}V{y1:.1f}" for c in range(self.cols + 1))
        d += "".join(f"M{x0:.1f},{self.y(r):.1f}H{x1:.1f}" for r in range(self.rows + 1))
        return f'<path d="{d}" stroke="#b0bec5" fill="none"/>'

    def side_positions(self, row: int, col: int, font: float | None = None, inset: float | None = None):
        """Text anchor points of the four actions in a cell: UP, DOWN, LEFT, RIGHT.

        ``inset``: the LEFT and RIGHT numbers' distance from the cell's sides (default: a
        little room from the neighbours' numbers).
        """
        x, y, c, f = self.x(col), self.y(row), self.cell, font or self.font
        inset = max(2.5, c * 0.07) if inset is None else inset
        mid = y + c / 2 + f * 0.35
        return ((x + c / 2, y + f + 1), (x + c / 2, y + c - 3), (x + inset, mid), (x + c - inset, mid))


def grid_width(rows: int, cols: int, *, cell: float | None = None) -> float:
    """The width in pixels of a grid drawing of that size (before its ``zoom``)."""
    return _Grid(rows, cols, cell).width


def cell_at(x: float, y: float, rows: int, cols: int, *, cell: float | None = None,
            zoom: float = 1.0) -> str | None:
    """The label of the cell at pixel ``(x, y)`` of a grid drawing (``None``: not on a cell).

    ``rows``, ``cols``, ``cell`` and ``zoom`` are those the drawing was made with
    (:func:`reward_table`, :func:`q_values`, :func:`state_values`); ``(x, y)`` is measured
    from the drawing's top left corner, as ipyevents' ``relativeX`` / ``relativeY``.
    """
    grid = _Grid(rows, cols, cell)
    x, y = x / zoom, y / zoom
    col = math.floor((x - grid.left) / grid.cell)
    row = math.floor((y - grid.top) / grid.cell)
    if 0 <= row < rows and 0 <= col < cols:
        return f"{column_letters(col)}{row}"
    return None


def _cell_index(cell, rows: int, cols: int) -> tuple[int, int] | None:
    if cell is None:
        return None
    return parse_cell(int(cell) if isinstance(cell, np.integer) else cell, rows, cols)


def _flags(world, rows: int, cols: int, selected, current) -> dict[tuple[int, int], str]:
    """The class names of the cells that are special: selected, current, terminal, start."""
    flags: dict[tuple[int, int], list[str]] = {}
    if world is not None:
        for cell in map(tuple, np.argwhere(world.terminal)):
            flags.setdefault(cell, []).append("terminal")
        flags.setdefault(tuple(world.start), []).append("start")
    for name, cell in (("selected", selected), ("current", current)):
        if cell is not None:
            flags.setdefault(cell, []).append(name)
    return {cell: " ".join(names) for cell, names in flags.items()}


def _open_cell(row: int, col: int, classes: str) -> str:
    label = f"{column_letters(col)}{row}"
    return f'<g data-cell="{label}" class="cell {classes}">' if classes else f'<g data-cell="{label}">'


def _cell_fill(grid: _Grid, row: int, col: int, classes: str) -> str:
    """A coloured background for the robot's current cell and for terminal cells."""
    if "current" in classes:
        paint = CURRENT_FILL
    elif "terminal" in classes:
        paint = TERMINAL_FILL
    else:
        return ""
    return (f'<rect x="{grid.x(col):.1f}" y="{grid.y(row):.1f}" width="{grid.cell:.1f}" '
            f'height="{grid.cell:.1f}" fill="{paint}"/>')


_MOVE_NAMES = tuple(Action(a).name for a in range(N_ACTIONS))


def _side_texts(grid: _Grid, row: int, col: int, values, possible, paints,
                font: float | None = None, inset: float | None = None, what: str = "") -> str:
    """The four numbers at a cell's sides; with ``what``, each has a tooltip such as
    "B3 DOWN: reward 20" (which cell and move a number belongs to)."""
    parts = []
    label = f"{column_letters(col)}{row}"
    for a, (tx, ty) in enumerate(grid.side_positions(row, col, font, inset)):
        if possible[a]:
            text = number(values[a])
            tip = f"<title>{label} {_MOVE_NAMES[a]}: {what} {text}</title>" if what else ""
            parts.append(f'<text x="{tx:.0f}" y="{ty:.0f}" class="{_SIDE_CLASS[a]} {paints[a]}">'
                         f'{text}{tip}</text>')
    return "".join(parts)


def _walls(grid: _Grid, walls: np.ndarray) -> str:
    """Thick lines on the walled sides of cells."""
    parts = []
    for row, col, a in np.argwhere(walls):
        x, y, c = grid.x(col), grid.y(row), grid.cell
        x1, y1, x2, y2 = ((x, y, x + c, y), (x, y + c, x + c, y + c),
                          (x, y, x, y + c), (x + c, y, x + c, y + c))[a]
        parts.append(f'<line class="wall" data-cell="{column_letters(col)}{row}" '
                     f'data-side="{Action(a).name}" x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" '
                     f'y2="{y2:.1f}" stroke="#263238" stroke-width="4" stroke-linecap="round"/>')
    return "".join(parts)


def _marks(grid: _Grid, row: int, col: int, classes: str) -> str:
    """The small S (start) and T (terminal) marks in a cell's corner."""
    marks = ("S" if "start" in classes else "") + ("T" if "terminal" in classes else "")
    if not marks:
        return ""
    x, y = grid.x(col), grid.y(row)
    return _text(x + 2, y + grid.font * 0.8, marks, grid.font * 0.75, "#37474f", "start",
                 ' font-weight="bold"')


def _selection(grid: _Grid, selected) -> str:
    if selected is None:
        return ""
    row, col = selected
    return (f'<rect class="selection" x="{grid.x(col) + 1.5:.1f}" y="{grid.y(row) + 1.5:.1f}" '
            f'width="{grid.cell - 3:.1f}" height="{grid.cell - 3:.1f}" fill="none" '
            f'stroke="{SELECTED_STROKE}" stroke-width="3"/>')


#: How far a gait's line runs beside the line between cell centres (in cells), to the right of
#: its direction: clear of the numbers at the middle of the cells' sides and of the greedy
#: badge, and a move and its way back run side by side. Each gait has its own distance.
GAIT_OFFSETS = (0.24, 0.36, 0.3, 0.18)
#: Legend text: pixels per character (11.5 px system-ui, generous) and line height.
_LEGEND_CHAR, _LEGEND_LINE = 6.4, 16.0


def _wrap(text: str, chars: int) -> list[str]:
    """``text`` in lines of at most ``chars`` characters, broken after a gait's arrows or spaces."""
    words = text.replace(" → ", " →\x00").replace("  (", "\x00(").split("\x00")
    lines, line = [], ""
    for word in words:
        if line and len(line) + 1 + len(word) > chars:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    return lines + [line] if line else lines


def _gaits(grid: _Grid, gaits, rows: int, cols: int) -> tuple[str, list]:
    """Closed arrowed paths through the cells of each gait, and their legend entries."""
    shapes, legend = [], []
    for i, (name, gait) in enumerate(gaits):
        paint = GAIT_COLORS[i % len(GAIT_COLORS)]
        marker = f"cl-arrow-{paint[1:]}"
        shapes.append(f'<defs><marker id="{marker}" viewBox="0 0 10 10" refX="9" refY="5" '
                      f'markerWidth="3.5" markerHeight="3.5" orient="auto-start-reverse">'
                      f'<path d="M0,0 L10,5 L0,10 z" fill="{paint}"/></marker></defs>')
        cells = [parse_cell(c, rows, cols) for c in gait.cells]
        shift = GAIT_OFFSETS[i % len(GAIT_OFFSETS)] * grid.cell
        for j, (r, c) in enumerate(cells if len(cells) > 1 else []):
            r2, c2 = cells[(j + 1) % len(cells)]
            x1, y1 = grid.center(r, c)
            x2, y2 = grid.center(r2, c2)
            dx, dy = x2 - x1, y2 - y1
            length = math.hypot(dx, dy) or 1.0
            trim = grid.cell * 0.18 / length
            nx, ny = -dy / length * shift, dx / length * shift
            shapes.append(
                f'<line class="gait" data-gait="{escape(name)}" x1="{x1 + dx * trim + nx:.1f}" '
                f'y1="{y1 + dy * trim + ny:.1f}" x2="{x2 - dx * trim + nx:.1f}" '
                f'y2="{y2 - dy * trim + ny:.1f}" stroke="{paint}" stroke-width="3" opacity="0.8" '
                f'marker-end="url(#{marker})"/>')
        path = " → ".join(gait.cells + gait.cells[:1]) if gait.cells else "(no cycle)"
        legend.append((name, paint, f"{name}: {path}  ({gait.reward_per_step:.2f} per step)"))
    return "".join(shapes), legend


def _legend(grid: _Grid, legend: list, reserve: int, explain: str) -> tuple[str, float]:
    """The legend under the grid, wrapped to the grid's width; returns it and its height.

    ``reserve``: lines kept free even when there is less to say, so the drawing keeps its
    size when a gait is switched on or grows (nothing next to it or under it jumps).
    """
    chars = max(20, int((grid.width - grid.left - 20) / _LEGEND_CHAR))
    y = grid.top + grid.rows * grid.cell + 18
    parts = []
    if explain:
        for line in _wrap(explain, chars + 2):
            parts.append(_text(grid.left, y, escape(line), 11, "#616161", "start", ' class="key"'))
            y += _LEGEND_LINE
    used = 0
    for name, paint, text in legend:
        lines = _wrap(text, chars)
        parts.append(f'<rect x="{grid.left:.1f}" y="{y - 9:.1f}" width="10" height="10" fill="{paint}"/>')
        for line in lines:
            parts.append(_text(grid.left + 14, y, escape(line), 11.5, "#212121", "start",
                               f' class="legend" data-gait="{escape(name)}"'))
            y += _LEGEND_LINE
        used += len(lines)
    key_lines = len(_wrap(explain, chars + 2)) if explain else 0
    height = _LEGEND_LINE * (key_lines + max(used, reserve))
    return "".join(parts), height


def _normalise_gaits(gaits) -> list:
    if not gaits:
        return []
    if isinstance(gaits, dict):
        return list(gaits.items())
    return list(gaits)


def _finish(grid: _Grid, fills: list[str], cells: list[str], world, gaits, selected, title: str,
            zoom: float = 1.0, legend_lines: int | None = None, explain: str = "") -> str:
    """The whole document, bottom to top: the cells' fills, the grid lines, walls and gaits,
    then the cells' numbers and arrows (so no line hides a number), the selection, the legend."""
    walls = _walls(grid, world.walls) if world is not None else ""
    shapes, entries = _gaits(grid, gaits, grid.rows, grid.cols)
    reserve = len(entries) if legend_lines is None else legend_lines
    legend, legend_height = _legend(grid, entries, reserve, explain)
    parts = [_STYLE, grid.axes(), *fills, grid.lines(), walls, shapes, *cells,
             _selection(grid, selected), legend]
    height = grid.top + grid.rows * grid.cell + 6 + legend_height
    return document(grid.width, height, parts, title, block=True, zoom=zoom)


def _background(grid: _Grid) -> str:
    return (f'<rect x="{grid.x(0):.1f}" y="{grid.y(0):.1f}" width="{grid.cell * grid.cols:.1f}" '
            f'height="{grid.cell * grid.rows:.1f}" fill="#ffffff"/>')


#: The key under a grid: which number is which move.
_SIDES = "(top ↑ UP, bottom ↓ DOWN, left ← LEFT, right → RIGHT)"
REWARD_KEY = f"each number: the reward of a move from its cell {_SIDES}"
Q_KEY = f"each number: the Q-value of a move from its cell {_SIDES}"


def reward_table(world, *, selected=None, current=None, observed: np.ndarray | None = None,
                 gaits=None, cell: float | None = None, zoom: float = 1.0,
                 legend_lines: int | None = None, explain: bool = False) -> str:
    """The grid-world editor's picture (the paper's Fig. 5): every cell's four rewards.

    Args:
        world: a GridWorld (rewards, walls, terminal and start cells).
        selected: the selected cell (``"B3"``, ``(row, col)`` or index), outlined in blue.
        current: the robot's current cell, filled yellow.
        observed: optional bool array ``(S, 4)``: rewards not yet observed (live mode)
            are drawn pale.
        gaits: ``{"learned": gait, "best": gait}`` or a list of ``(name, Gait)``, drawn
            as arrowed cycles with their reward per step in a legend.
        cell: cell size in pixels (default: fits the grid in about 560 px).
        zoom: show it that many times larger, text and all (a projector: 1.5).
        legend_lines: legend lines to keep free (default: one per gait); an editor keeps
            room for its gaits, so switching one on does not move what is next to it.
        explain: a key under the grid saying which number is which move, and a tooltip
            on every number ("B3 DOWN: reward 20").

    Returns:
        An SVG string. Each cell is a group ``<g data-cell="A3" …>`` (with
        ``class="cell selected current terminal start"`` as far as they apply); each
        reward a ``<text class="cl-up cl-pos">`` (side ``cl-up``/``cl-down``/``cl-left``/
        ``cl-right``; colour ``cl-pos``/``cl-neg``/``cl-zero``, or ``cl-pale`` while not
        observed). Impossible moves (borders, walls) show no number.
    """
    rows, cols = world.rows, world.cols
    gaits = _normalise_gaits(gaits)
    grid = _Grid(rows, cols, cell, len(gaits))
    selected, current = _cell_index(selected, rows, cols), _cell_index(current, rows, cols)
    flags = _flags(world, rows, cols, selected, current)
    valid = np.asarray(world.valid).reshape(rows, cols, N_ACTIONS)
    rewards = world.rewards
    paints = np.where(rewards > 0, "cl-pos", np.where(rewards < 0, "cl-neg", "cl-zero"))
    if observed is not None:
        paints = np.where(np.asarray(observed, bool).reshape(rows, cols, N_ACTIONS), paints, "cl-pale")
    fills = [_background(grid)] + [_cell_fill(grid, row, col, classes)
                                   for (row, col), classes in flags.items()]
    cells = [f'<g font-size="{grid.font:.1f}">']
    numbers, possible, paints = rewards.tolist(), valid.tolist(), paints.tolist()
    for row in range(rows):
        for col in range(cols):
            classes = flags.get((row, col), "")
            cells.append(_open_cell(row, col, classes)
                         + _side_texts(grid, row, col, numbers[row][col], possible[row][col],
                                       paints[row][col], what="reward" if explain else "")
                         + _marks(grid, row, col, classes) + "</g>")
    cells.append("</g>")
    return _finish(grid, fills, cells, world, gaits, selected, "reward table", zoom, legend_lines,
                   REWARD_KEY if explain else "")


def _values_of(Q) -> np.ndarray:
    return np.asarray(Q.values if hasattr(Q, "values") else Q, dtype=float)


def _valid_of(Q, world, shape) -> np.ndarray:
    if world is not None:
        return np.asarray(world.valid, bool).reshape(shape)
    if hasattr(Q, "valid"):
        return np.asarray(Q.valid, bool).reshape(shape)
    return np.isfinite(_values_of(Q)).reshape(shape)


def q_values(Q, world=None, *, rows: int | None = None, cols: int | None = None, selected=None,
             current=None, gaits=None, cell: float | None = None, zoom: float = 1.0,
             legend_lines: int | None = None, explain: bool = False) -> str:
    """The Q-values view (the paper's Fig. 4): four values per cell and the greedy arrow.

    Each cell is split into four triangles coloured by their value (green
    positive, red negative); the arrow in the middle points to the best
    action (no arrow while all possible actions are equal, e.g. before learning).

    Args:
        Q: a QTable or an array ``(S, 4)``.
        world: the GridWorld it belongs to (possible moves, walls, terminal and start cells);
            without one, ``rows``/``cols`` (or the QTable's) give the shape.
        selected, current, gaits, cell, zoom, legend_lines, explain: as in :func:`reward_table`.

    Returns:
        An SVG string; cells and numbers are marked as in :func:`reward_table` (numbers
        ``class="cl-up cl-q"``), the greedy arrow is ``<text class="greedy" data-action="UP">``.
    """
    rows = world.rows if world is not None else rows or Q.rows
    cols = world.cols if world is not None else cols or Q.cols
    values = _values_of(Q).reshape(rows, cols, N_ACTIONS)
    valid = _valid_of(Q, world, (rows, cols, N_ACTIONS))
    gaits = _normalise_gaits(gaits)
    grid = _Grid(rows, cols, cell, len(gaits))
    selected, current = _cell_index(selected, rows, cols), _cell_index(current, rows, cols)
    flags = _flags(world, rows, cols, selected, current)
    finite = np.abs(values[valid & np.isfinite(values)])
    scale = float(finite.max()) if finite.size else 0.0
    c = grid.cell
    paints = ("cl-q",) * N_ACTIONS
    colours = colors(values, scale).tolist()
    best = best_actions(values, valid)
    single = (best.sum(-1) == 1).tolist()
    arrow = best.argmax(-1).tolist()
    terminal = world.terminal.tolist() if world is not None else [[False] * cols] * rows
    shaded = (valid & (values != 0)).tolist()
    numbers, possible = values.tolist(), valid.tolist()
    fills = [_background(grid)]
    font = _q_font(grid)
    cells = [f'<g font-size="{font:.1f}">']
    for row in range(rows):
        for col in range(cols):
            classes = flags.get((row, col), "")
            x, y = grid.x(col), grid.y(row)
            cx, cy = x + c / 2, y + c / 2
            if "current" in classes or "terminal" in classes:
                fills.append(_cell_fill(grid, row, col, classes))
            else:
                corners = ((x, y), (x + c, y), (x + c, y + c), (x, y + c))
                for a, (i, j) in enumerate(((0, 1), (3, 2), (0, 3), (1, 2))):  # UP, DOWN, LEFT, RIGHT
                    if shaded[row][col][a]:
                        (x1, y1), (x2, y2) = corners[i], corners[j]
                        fills.append(f'<polygon points="{x1:.0f},{y1:.0f} {x2:.0f},{y2:.0f} '
                                     f'{cx:.0f},{cy:.0f}" fill="{colours[row][col][a]}"/>')
            cell_parts = [_open_cell(row, col, classes),
                          # at the very sides: the middle belongs to the greedy arrow
                          _side_texts(grid, row, col, numbers[row][col], possible[row][col], paints,
                                      font, inset=2.5, what="Q" if explain else "")]
            if single[row][col] and not terminal[row][col]:
                cell_parts.append(_greedy_badge(cx, cy, c, arrow[row][col]))
            cell_parts.append(_marks(grid, row, col, classes) + "</g>")
            cells.append("".join(cell_parts))
    cells.append("</g>")
    return _finish(grid, fills, cells, world, gaits, selected, "Q-values", zoom, legend_lines,
                   Q_KEY if explain else "")


def _q_font(grid: _Grid) -> float:
    """The Q-values' font: four numbers and an arrow share a cell, so a little smaller."""
    return max(7.0, min(12.0, grid.cell * 0.15))


def _greedy_badge(cx: float, cy: float, c: float, action: int) -> str:
    """The greedy arrow in the middle of a cell, on a small white disc (clear of the four numbers)."""
    size = c * 0.21
    return (f'<circle class="greedy-badge" cx="{cx:.1f}" cy="{cy:.1f}" r="{c * 0.1:.1f}" '
            f'fill="#ffffff" fill-opacity="0.9"/>'
            + _text(cx, cy + size * 0.34, ACTION_ARROWS[action], size, "#0d47a1",
                    extra=f' font-weight="bold" class="greedy" data-action="{Action(action).name}"'))


def best_actions(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Bool ``(..., 4)``: the best possible actions of every cell — none where all
    possible actions are equal (nothing to point at yet, e.g. before learning)."""
    values, valid = np.asarray(values, dtype=float), np.asarray(valid, dtype=bool)
    candidates = np.where(valid, values, -np.inf)
    top = candidates.max(axis=-1, keepdims=True)
    best = valid & (np.abs(candidates - top) <= 1e-12)
    undecided = (best.sum(-1) == valid.sum(-1)) & (valid.sum(-1) > 1)
    return best & ~undecided[..., None]


def state_values(V, world, *, Q=None, selected=None, current=None, gaits=None,
                 cell: float | None = None, zoom: float = 1.0) -> str:
    """A value heat map: each cell coloured by V(s) with its number, and the greedy arrows.

    Args:
        V: state values, shape ``(S,)`` or ``(rows, cols)``.
        world: the GridWorld (shape, walls, terminal and start cells).
        Q: action values ``(S, 4)`` (a QTable or array); if given, arrows point to the
            best actions (all of them when several tie).
        selected, current, gaits, cell, zoom: as in :func:`reward_table`.

    Returns:
        An SVG string; cells as in :func:`reward_table`, the value ``<text class="value">``,
        the arrows ``<text class="greedy" data-action="RIGHT">``.
    """
    rows, cols = world.rows, world.cols
    values = np.asarray(V, dtype=float).reshape(rows, cols)
    gaits = _normalise_gaits(gaits)
    grid = _Grid(rows, cols, cell, len(gaits))
    selected, current = _cell_index(selected, rows, cols), _cell_index(current, rows, cols)
    flags = _flags(world, rows, cols, selected, current)
    finite = np.abs(values[np.isfinite(values)])
    scale = float(finite.max()) if finite.size else 0.0
    valid = np.asarray(world.valid, bool).reshape(rows, cols, N_ACTIONS)
    arrows = [[[] for _ in range(cols)] for _ in range(rows)]
    if Q is not None:
        best = best_actions(_values_of(Q).reshape(rows, cols, N_ACTIONS), valid) & ~world.terminal[..., None]
        for row, col, a in np.argwhere(best).tolist():
            arrows[row][col].append(a)
    fills = colors(values, scale).tolist()
    numbers = values.tolist()
    c = grid.cell
    offsets = ((0, -0.3), (0, 0.36), (-0.32, 0.04), (0.32, 0.04))
    backgrounds, cells = [], []
    for row in range(rows):
        for col in range(cols):
            classes = flags.get((row, col), "")
            x, y = grid.x(col), grid.y(row)
            cx, cy = x + c / 2, y + c / 2
            fill = CURRENT_FILL if "current" in classes else (
                TERMINAL_FILL if "terminal" in classes else fills[row][col])
            backgrounds.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{c:.1f}" height="{c:.1f}" '
                               f'fill="{fill}"/>')
            cell_parts = [_open_cell(row, col, classes),
                          _text(cx, cy + grid.font * 0.35, number(numbers[row][col]), grid.font * 1.05,
                                "#212121", extra=' class="value"' + _HALO)]
            for a in arrows[row][col]:
                dx, dy = offsets[a]
                cell_parts.append(_text(cx + dx * c, cy + dy * c + c * 0.06, ACTION_ARROWS[a],
                                        c * 0.24, "#0d47a1",
                                        extra=f' class="greedy" data-action="{Action(a).name}"' + _HALO))
            cell_parts.append(_marks(grid, row, col, classes) + "</g>")
            cells.append("".join(cell_parts))
    return _finish(grid, backgrounds, cells, world, gaits, selected, "state values", zoom)


# --- charts ----------------------------------------------------------------------------------

def line_chart(lines: Sequence[tuple[Sequence[float], str, str]], *, width: float = 380,
               height: float = 130, title: str = "", log: bool = False, x0: int = 0,
               zero_line: bool = True, zoom: float = 1.0) -> str:
    """A small line chart: ``lines`` is a list of ``(values, colour, label)``.

    Args:
        lines: the series, drawn against their index (``x0`` is the first index shown).
        width, height: size in pixels.
        title: text above the chart (left); the labels go on the right.
        log: logarithmic y axis (non-positive values are left out).
        x0: index of the first value, for the x-axis labels.
        zero_line: draw y = 0 (linear axis only).
        zoom: show it that many times larger, text and all.
    """
    left, right, top, bottom = 44.0, 8.0, 20.0, 18.0
    plot_w, plot_h = width - left - right, height - top - bottom
    series = [(np.asarray(v, dtype=float), paint, label) for v, paint, label in lines]
    if log:
        series = [(np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan), p, lab)
                  for v, p, lab in series]
    finite = np.concatenate([v[np.isfinite(v)] for v, _, _ in series] or [np.zeros(0)])
    n = max((len(v) for v, _, _ in series), default=0)
    low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if not log and zero_line:
        low, high = min(low, 0.0), max(high, 0.0)
    if high - low < 1e-12:
        low, high = low - 1.0, high + 1.0

    def px(i):
        return left + (i / max(n - 1, 1)) * plot_w

    def py(v):
        return top + (high - v) / (high - low) * plot_h

    parts = [f'<rect x="{left:.1f}" y="{top:.1f}" width="{plot_w:.1f}" height="{plot_h:.1f}" '
             f'fill="#fafafa" stroke="#e0e0e0"/>']
    if not log and zero_line and low < 0 < high:
        parts.append(f'<line x1="{left:.1f}" x2="{left + plot_w:.1f}" y1="{py(0):.1f}" y2="{py(0):.1f}" '
                     f'stroke="#bdbdbd" stroke-dasharray="3,3"/>')
    for v, paint, label in series:
        points = " ".join(f"{px(i):.1f},{py(y):.1f}" for i, y in enumerate(v) if math.isfinite(y))
        if points:
            parts.append(f'<polyline class="series" data-label="{escape(label)}" points="{points}" '
                         f'fill="none" stroke="{paint}" stroke-width="1.6"/>')
    tick = (lambda v: f"{10 ** v:.2g}") if log else number  # a log axis never reaches 0
    parts.append(_text(left - 4, top + 8, tick(high), 10, "#616161", "end"))
    parts.append(_text(left - 4, top + plot_h, tick(low), 10, "#616161", "end"))
    parts.append(_text(left, height - 4, str(x0 + 1 if n else 0), 10, "#616161", "start"))
    parts.append(_text(left + plot_w, height - 4, str(x0 + n), 10, "#616161", "end"))
    parts.append(_text(left, 13, escape(title), 11.5, "#212121", "start"))
    legend = "  ".join(f'<tspan fill="{paint}">■ {escape(label)}</tspan>'
                       for _, paint, label in series if label)
    parts.append(_text(left + plot_w / 2, height - 4, legend, 10.5, "#212121"))
    return document(width, height, parts, title or "chart", zoom=zoom)


def running_average(values: Sequence[float], window: int) -> np.ndarray:
    """The mean of the last ``window`` values at every step (fewer at the start)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return v
    sums = np.cumsum(np.insert(v, 0, 0.0))
    idx = np.arange(1, len(v) + 1)
    start = np.maximum(idx - window, 0)
    return (sums[idx] - sums[start]) / (idx - start)


def reward_plot(rewards: Sequence[float], *, window: int = 20, last: int = 300,
                width: float = 380, height: float = 130, steps: int | None = None,
                zoom: float = 1.0) -> str:
    """Reward per step with its running average (the paper's Fig. 5 curve), last ``last`` steps.

    Args:
        rewards: the recent rewards, oldest first (a learner may keep only the latest ones).
        window: steps in the running average.
        last: how many of the latest steps to draw.
        width, height: size in pixels.
        steps: the real step number of the last reward (default ``len(rewards)``): the title
            and the x axis show real step numbers even when ``rewards`` holds only the latest.
        zoom: show it that many times larger, text and all.
    """
    rewards = np.asarray(rewards, dtype=float)
    steps = len(rewards) if steps is None else int(steps)
    if steps < len(rewards):
        raise ValueError(f"steps must be at least the number of rewards ({len(rewards)}), got {steps}")
    average = running_average(rewards, window)
    start = max(0, len(rewards) - last)
    mean = f"{average[-1]:.2f}" if len(average) else "–"
    return line_chart([(rewards[start:], "#b0bec5", "reward"),
                       (average[start:], "#1565c0", f"average of {window}")],
                      width=width, height=height, x0=steps - (len(rewards) - start), zoom=zoom,
                      title=(f"reward per step · step {steps} · average {mean}" if width >= 330
                             else f"reward · step {steps} · average {mean}"))  # a narrow plot


def gait_bars(learned, best, *, width: float = 380, name: str = "learned", best_name: str = "best",
              zoom: float = 1.0) -> str:
    """The learned gait's reward per step as a bar against the best gait's.

    Args:
        learned, best: :class:`~crawlerlib.learning.evaluation.Gait` (or ``None``).
        width: size in pixels.
        name: what to call the first gait (``"learned"``, ``"greedy"``).
        best_name: what to call the second.
        zoom: show it that many times larger, text and all.
    """
    rows = [(label, gait, paint) for label, gait, paint in
            ((name, learned, GAIT_COLORS[0]), (best_name, best, GAIT_COLORS[1])) if gait is not None]
    scale = max([abs(g.reward_per_step) for _, g, _ in rows] + [1e-9])
    bar_left, bar_w = 70.0, width - 130.0
    parts = []
    for k, (label, gait, paint) in enumerate(rows):
        y = 8 + 34 * k
        share = max(0.0, gait.reward_per_step) / scale
        path = " → ".join(gait.cells + gait.cells[:1]) if gait.cells else "(no cycle)"
        parts.append(_text(bar_left - 6, y + 12, label, 12, "#212121", "end"))
        parts.append(f'<rect x="{bar_left:.1f}" y="{y:.1f}" width="{bar_w:.1f}" height="16" fill="#eeeeee"/>'
                     f'<rect class="bar" data-gait="{label}" x="{bar_left:.1f}" y="{y:.1f}" '
                     f'width="{bar_w * share:.1f}" height="16" fill="{paint}"/>')
        parts.append(_text(bar_left + bar_w + 6, y + 12, f"{gait.reward_per_step:.2f}", 12, paint, "start",
                           ' font-weight="bold"'))
        parts.append(_text(bar_left, y + 28, escape(path), 10, "#616161", "start"))
    if learned is not None and best is not None and best.reward_per_step > 0:
        share = learned.reward_per_step / best.reward_per_step
        words = (f"{share:.0%} of the {best_name} gait" if share >= 0
                 else f"walks backwards ({learned.reward_per_step:.2f} per step)")
        parts.append(_text(bar_left, 8 + 34 * len(rows) + 8, escape(words), 11.5,
                           "#212121", "start", ' class="share"'))
    return document(width, 20 + 34 * len(rows), parts, "learned gait against the best gait", zoom=zoom)


# --- the robot -------------------------------------------------------------------------------

def body_outline(pose) -> list[tuple[float, float]]:
    """The body's corners in world coordinates: a box from behind the rear axle to the shoulder."""
    (rx, ry), (sx, sy) = pose.rear_wheel, pose.shoulder
    pitch = math.radians(pose.body_pitch)
    cos, sin = math.cos(pitch), math.sin(pitch)
    # The shoulder in the body frame (un-rotate it), then the box's corners in the body frame.
    bx, by = (sx - rx) * cos + (sy - ry) * sin, -(sx - rx) * sin + (sy - ry) * cos
    corners = ((-2.5, -0.6), (bx, -0.6), (bx, by + 1.2), (-2.5, by + 1.2))
    return [(rx + x * cos - y * sin, ry + x * sin + y * cos) for x, y in corners]


def robot(poses, *, width: float = 380, height: float = 170, duration: float = 0.25,
          note: str = "", zoom: float = 1.0) -> str:
    """The crawler drawn from its pose: ground, wheels, body, arm and the distance travelled.

    Args:
        poses: a :class:`~crawlerlib.worlds.crawler_physics.Pose`, or the list of poses
            of one move (``CrawlerSim.last_poses``): the drawing shows the last one and,
            in a browser, animates from the first to the last in ``duration`` seconds.
        width, height: size in pixels.
        duration: seconds of the animation between the first and the last pose.
        note: a line of text under the distance (e.g. the surface or the last reward).
        zoom: show it that many times larger, text and all.
    """
    poses = list(poses) if isinstance(poses, (list, tuple)) else [poses]
    last = poses[-1]
    scale = width / 62.0  # pixels per cm
    ground = height - 26.0
    left_cm = last.body_x - 14.0

    def px(x: float, y: float) -> tuple[float, float]:
        return (x - left_cm) * scale, ground - y * scale

    def points(pts) -> str:
        return " ".join("{:.1f},{:.1f}".format(*px(x, y)) for x, y in pts)

    def shapes(pose) -> dict[str, str]:
        return {"body": points(body_outline(pose)),
                "arm": points([pose.shoulder, pose.elbow, pose.tip])}

    final = shapes(last)
    animated = len(poses) > 1 and duration > 0
    frames = [shapes(p) for p in poses] if animated else []
    radius = max(last.rear_wheel[1], 0.5) * scale

    def animate(attribute: str, values: list[str]) -> str:
        if not animated:
            return ""
        return (f'<animate attributeName="{attribute}" values="{";".join(values)}" '
                f'dur="{duration:.3f}s" fill="freeze"/>')

    parts = [f'<rect width="{width:.0f}" height="{height:.0f}" fill="#f5f9ff"/>',
             f'<rect y="{ground:.1f}" width="{width:.0f}" height="{height - ground:.1f}" fill="#e8e2d6"/>',
             f'<line x1="0" x2="{width:.0f}" y1="{ground:.1f}" y2="{ground:.1f}" stroke="#6d4c41" '
             f'stroke-width="2"/>']
    first_mark = math.floor(left_cm / 5.0) * 5  # ground marks every 5 cm move with the world
    for mark in range(int(first_mark), int(left_cm + width / scale) + 5, 5):
        x, _ = px(mark, 0)
        tall = mark % 10 == 0
        low = ground + (7 if tall else 4)
        parts.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{ground:.1f}" y2="{low:.1f}" stroke="#6d4c41"/>')
        if tall:
            parts.append(_text(x, ground + 18, str(mark), 9.5, "#6d4c41"))
    parts.append(f'<polygon class="body" points="{final["body"]}" fill="#90a4ae" stroke="#37474f" '
                 f'stroke-width="1.5">{animate("points", [f["body"] for f in frames])}</polygon>')
    for name in ("rear_wheel", "front_wheel"):
        cx, cy = px(*getattr(last, name))
        moves = [px(*getattr(p, name)) for p in poses] if animated else []
        parts.append(f'<circle class="wheel" cx="{cx:.1f}" cy="{cy:.1f}" r="{radius:.1f}" fill="#37474f">'
                     f'{animate("cx", [f"{x:.1f}" for x, _ in moves])}'
                     f'{animate("cy", [f"{y:.1f}" for _, y in moves])}</circle>')
    tip_color = "#d84315" if last.contact else "#455a64"
    parts.append(f'<polyline class="arm" points="{final["arm"]}" fill="none" stroke="{tip_color}" '
                 f'stroke-width="4" stroke-linejoin="round" stroke-linecap="round">'
                 f'{animate("points", [f["arm"] for f in frames])}</polyline>')
    tx, ty = px(*last.tip)
    tips = [px(*p.tip) for p in poses] if animated else []
    parts.append(f'<circle class="tip" cx="{tx:.1f}" cy="{ty:.1f}" r="3" fill="{tip_color}">'
                 f'{animate("cx", [f"{x:.1f}" for x, _ in tips])}'
                 f'{animate("cy", [f"{y:.1f}" for _, y in tips])}</circle>')
    parts.append(_text(8, 16, f"distance {last.body_x:.1f} cm", 12.5, "#212121", "start",
                       ' class="distance" font-weight="bold"'))
    if note:
        parts.append(_text(8, 31, escape(note), 11, "#424242", "start"))
    contact = "tip on the ground" if last.contact else "tip in the air"
    parts.append(_text(width - 8, 16, contact, 11, tip_color, "end"))
    return document(width, height, parts, "the crawling robot", zoom=zoom)
