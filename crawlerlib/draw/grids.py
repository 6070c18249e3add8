"""The grid drawings: the reward table, the Q-values and the state values of a grid world.

Every cell is a ``<g data-cell="B3">`` group whose ``class`` says whether it is
``selected``, ``current``, ``terminal`` or ``start``, and every number carries its
``data-action``, so tests and the apps' click handling can find them.
"""

from __future__ import annotations

import math

import numpy as np

from crawlerlib.contracts import q_values as q_values_of
from crawlerlib.draw.svg import (
    CURRENT_FILL,
    GAIT_COLORS,
    NEGATIVE,
    POSITIVE,
    SELECTED_STROKE,
    TERMINAL_FILL,
    ZERO,
    _text,
    colors,
    document,
    escape,
    number,
)
from crawlerlib.learning.helpers import greedy_mask
from crawlerlib.worlds.actions import ACTION_ARROWS, N_ACTIONS, Action
from crawlerlib.worlds.labels import column_letters, parse_cell

# --- the grid --------------------------------------------------------------------------------

#: The order the Teachingbox editor shows a cell's four moves in (the fields, the legend).
EDITOR_ORDER = (Action.UP, Action.LEFT, Action.RIGHT, Action.DOWN)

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
    return np.asarray(q_values_of(Q), dtype=float)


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
    """Bool ``(..., 4)``: the best possible actions of every cell (the arrows drawn) — none
    where all possible actions are equal (nothing to point at yet, e.g. before learning)."""
    best = greedy_mask(values, valid, tol=1e-12)
    valid = np.asarray(valid, dtype=bool)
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
