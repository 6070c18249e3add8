"""The grid-world editor (lesson 01): model the robot's rewards cell by cell.

``cl.ui.RewardEditor(world)`` draws the grid like the Teachingbox editor (the
paper's Fig. 5): in every cell its Up / Left / Right / Down rewards, column
letters and row numbers, walls, terminal (T) and start (S) cells, and the
robot's current cell in yellow. Click a cell of the drawing (or choose it in
the drop-down) to select it, then edit its four rewards, its walls and its flags. The Q-values tab (Fig. 4)
shows four Q-values per cell and the greedy arrow, with the learned and the
best gait drawn on top. In live mode, every reward the robot observes is
written into the cell it came from, so the robot's reward table fills in as it
moves — as the Teachingbox did with the real robot.

Everything the widgets do is also a method (``select``, ``set_reward``,
``set_wall``, ``resize``, ``load``, ``save``, ``record``), so a notebook can
drive the editor without a browser.
"""

from __future__ import annotations

import threading

import ipywidgets as widgets
import numpy as np

from crawlerlib import draw
from crawlerlib._validate import check_number
from crawlerlib.draw.grids import EDITOR_ORDER  # noqa: F401 - the editor's name since before draw/
from crawlerlib.learning.evaluation import best_gait, greedy_cycle
from crawlerlib.ui.events import CellClicks
from crawlerlib.ui.runner import Throttle
from crawlerlib.ui.session import check_q_table  # noqa: F401 - the editor checks its Q with it
from crawlerlib.worlds.actions import N_ACTIONS, Action
from crawlerlib.worlds.gridworld import GridWorld, as_gridworld
from crawlerlib.worlds.labels import cell_label, parse_cell

#: What the best gait of a student's own model is: the gait value iteration plans on it.
PLANNED = "the gait your model plans"
#: Legend lines the drawing keeps free for the gaits (two each), so it never changes size.
LEGEND_LINES = 4
VIEWS = (("Rewards", "rewards"), ("Q-values", "q"))


def _as_gridworld(world) -> GridWorld:
    if world is None:
        return GridWorld(5, 5)
    return as_gridworld(world)


class BestGaitCache:
    """``best_gait(world)``, recomputed only when the world's rewards, walls or terminals change."""

    def __init__(self) -> None:
        self._key = None
        self._gait = None

    def __call__(self, world: GridWorld):
        key = (world.rows, world.cols, world.rewards.tobytes(), world.walls.tobytes(),
               world.terminal.tobytes())
        if key != self._key:
            self._gait, self._key = best_gait(world), key
        return self._gait


class RewardEditor:
    """Edit a grid world's rewards, walls and flags; watch Q-values and a live reward table.

    Args:
        world: the GridWorld to edit in place (default: an empty 5 × 5 world). A
            CrawlerSim is turned into its expected-reward table (a copy).
        Q: a QTable to show in the Q-values tab (``show_q`` sets it later).
        live: start in live mode: rewards not yet observed are drawn pale
            (use :meth:`watch` or :meth:`record` to feed it).
        cell: cell size in pixels (default: fits the grid in about 560 px).
        editing: show the editing panel (cell drop-down, fields, size, files) and pick cells by click; the
            dashboard's live table leaves it out.
        simple: only what modelling the rewards needs (lesson 01): no Q-values tab, learned
            gait, walls, terminal flag or resize; the best gait is shown as what it is,
            "the gait your model plans".
        zoom: show the drawing that many times larger, text and all (a projector: 1.5).

    Attributes:
        world: the GridWorld being edited (a new object after :meth:`resize` or :meth:`load`).
        selected: the selected cell's label, e.g. ``"B3"``.
        current: the robot's current state (highlighted), or ``None``.
        observed: bool ``(S, 4)``: which rewards live mode has written.
        model: the world the gaits are measured in (default ``None``: the edited world).
            In live mode the table is only what was observed so far, so the
            dashboard sets the simulator's model here.
        widget: the ipywidgets box (a notebook shows the editor itself, too).

    Example::

        editor = cl.ui.RewardEditor(cl.recorded_robot())
        editor.select("A3")
        editor.set_reward("A3", "RIGHT", 17)
        editor            # show it
    """

    def __init__(self, world=None, *, Q=None, live: bool = False, cell: float | None = None,
                 editing: bool = True, simple: bool = False, zoom: float = 1.0) -> None:
        self.world = _as_gridworld(world)
        if Q is not None:
            check_q_table(Q, self.world)
        if cell is not None:
            check_number("cell", cell, 0, low_open=True)
        self.zoom = check_number("zoom", zoom, 0.5, 3.0)
        self.simple = bool(simple)
        self.best_name = PLANNED if self.simple else "best"
        self.Q = Q
        self.cell = cell
        self.live = bool(live)
        self.current: int | None = None
        self.model = None
        self.selected = cell_label(*self.world.start)
        self.observed = np.zeros((self.world.n_states, N_ACTIONS), dtype=bool)
        self.on_change: list = []  # callbacks(editor) after every edit
        self.throttle = Throttle(20)
        self._best = BestGaitCache()
        self._filling = False  # True while the fields are being filled from the world
        self._lock = threading.RLock()
        self.editing = bool(editing)
        self._build(editing)
        self.select(self.selected)

    # --- widgets ----------------------------------------------------------------------------

    def _build(self, editing: bool) -> None:
        self.picture = widgets.HTML(layout=widgets.Layout(overflow="auto"))
        self.view_buttons = widgets.ToggleButtons(options=VIEWS, value="rewards",
                                                  style={"button_width": "90px"})
        self.learned_box = widgets.Checkbox(value=True, description="learned gait", indent=False,
                                            layout=widgets.Layout(width="auto", margin="0 0 0 12px"))
        self.best_box = widgets.Checkbox(value=False, description=PLANNED if self.simple else "best gait",
                                         indent=False,
                                         layout=widgets.Layout(width="auto", margin="0 0 0 12px"))
        self.cell_dropdown = widgets.Dropdown(description="cell", layout=widgets.Layout(width="150px"))
        self.reward_fields = {a: widgets.FloatText(description=a.name.capitalize(),
                                                   layout=widgets.Layout(width="150px"))
                              for a in EDITOR_ORDER}
        self.wall_boxes = {a: widgets.Checkbox(description=f"wall {a.name.lower()}", indent=False,
                                               layout=widgets.Layout(width="110px"))
                           for a in EDITOR_ORDER}
        self.terminal_box = widgets.Checkbox(description="terminal", indent=False)
        self.start_button = widgets.Button(description="start here", icon="flag",
                                           layout=widgets.Layout(width="110px"))
        self.rows_field = widgets.BoundedIntText(min=1, max=100, description="rows",
                                                 layout=widgets.Layout(width="130px"))
        self.cols_field = widgets.BoundedIntText(min=1, max=100, description="columns",
                                                 layout=widgets.Layout(width="130px"))
        self.resize_button = widgets.Button(description="resize", layout=widgets.Layout(width="80px"))
        self.path_field = widgets.Text(value="world.json", description="file",
                                       placeholder="world.json or robot.gridworld",
                                       layout=widgets.Layout(width="260px"))
        self.load_button = widgets.Button(description="load", icon="folder-open",
                                          layout=widgets.Layout(width="80px"))
        self.save_button = widgets.Button(description="save", icon="save",
                                          layout=widgets.Layout(width="80px"))
        self.status = widgets.HTML()
        self.clicks = CellClicks(self.picture, lambda: (self.world.rows, self.world.cols, self.cell),
                                 lambda label: self._guard(self.select, label),
                                 zoom=self.zoom) if editing else None

        self.view_buttons.observe(lambda change: self.redraw(), "value")
        self.learned_box.observe(lambda change: self.redraw(), "value")
        self.best_box.observe(lambda change: self.redraw(), "value")
        self.cell_dropdown.observe(self._on_dropdown, "value")
        for action, field in self.reward_fields.items():
            field.observe(lambda change, a=action: self._on_reward(a, change["new"]), "value")
        for action, box in self.wall_boxes.items():
            box.observe(lambda change, a=action: self._on_wall(a, change["new"]), "value")
        self.terminal_box.observe(lambda change: self._on_terminal(change["new"]), "value")
        self.start_button.on_click(lambda _: self._guard(self.set_start, self.selected))
        self.resize_button.on_click(
            lambda _: self._guard(self.resize, self.rows_field.value, self.cols_field.value))
        self.load_button.on_click(lambda _: self._guard(self.load, self.path_field.value))
        self.save_button.on_click(lambda _: self._guard(self.save, self.path_field.value))

        fields = self.reward_fields
        cell_panel = widgets.VBox([
            self.cell_dropdown,
            widgets.HBox([widgets.HTML(layout=widgets.Layout(width="75px")), fields[Action.UP]]),
            widgets.HBox([fields[Action.LEFT], fields[Action.RIGHT]]),
            widgets.HBox([widgets.HTML(layout=widgets.Layout(width="75px")), fields[Action.DOWN]]),
            widgets.HBox([self.wall_boxes[Action.UP], self.wall_boxes[Action.DOWN]]),
            widgets.HBox([self.wall_boxes[Action.LEFT], self.wall_boxes[Action.RIGHT]]),
            widgets.HBox([self.terminal_box, self.start_button]),
        ])
        size_panel = self.size_panel = widgets.HBox([self.rows_field, self.cols_field, self.resize_button])
        file_panel = widgets.HBox([self.path_field, self.load_button, self.save_button])
        side = widgets.VBox([cell_panel, size_panel, file_panel])
        self.widget = widgets.VBox([
            widgets.HBox([self.view_buttons, self.learned_box, self.best_box]),
            widgets.HBox([self.picture, side] if editing else [self.picture]),
        ] + ([self.status] if editing else []))
        if self.simple:  # controls that mean nothing while modelling rewards
            for widget in (self.view_buttons, self.learned_box, self.terminal_box, size_panel,
                           *self.wall_boxes.values()):
                widget.layout.display = "none"
        self._add_classes()
        self._rebuild_for_size()

    def _add_classes(self) -> None:
        """Stable CSS classes (``cl-…``) for browser tests and custom styles; the visible texts may change."""
        named = {"cl-reward-editor": self.widget, "cl-grid-picture": self.picture,
                 "cl-view": self.view_buttons, "cl-learned-gait": self.learned_box,
                 "cl-best-gait": self.best_box, "cl-cell": self.cell_dropdown,
                 "cl-terminal": self.terminal_box, "cl-start-here": self.start_button,
                 "cl-rows": self.rows_field, "cl-cols": self.cols_field, "cl-resize": self.resize_button,
                 "cl-file": self.path_field, "cl-load": self.load_button, "cl-save": self.save_button,
                 "cl-editor-status": self.status}
        for action in EDITOR_ORDER:
            named[f"cl-reward-{action.name.lower()}"] = self.reward_fields[action]
            named[f"cl-wall-{action.name.lower()}"] = self.wall_boxes[action]
        for name, widget in named.items():
            widget.add_class(name)

    def _rebuild_for_size(self) -> None:
        """Drop-down options and size fields for the world's current size."""
        world = self.world
        labels = world.labels
        self._filling = True
        try:
            self.cell_dropdown.options = labels
            self.rows_field.value, self.cols_field.value = world.rows, world.cols
        finally:
            self._filling = False
        self.observed = np.zeros((world.n_states, N_ACTIONS), dtype=bool)

    def _repr_mimebundle_(self, **kwargs):
        bundle = self.widget._repr_mimebundle_(**kwargs)
        bundle["text/plain"] = repr(self)
        return bundle

    def __repr__(self) -> str:
        return f"RewardEditor({self.world.rows} × {self.world.cols}, selected {self.selected})"

    # --- callbacks: thin, they call the methods ----------------------------------------------

    def _guard(self, method, *args) -> None:
        """Run a method for a widget; a mistake goes to the status line instead of a traceback."""
        try:
            method(*args)
        except (ValueError, OSError) as error:
            self.status.value = draw.error_html(error)

    def _on_dropdown(self, change) -> None:
        if not self._filling and change["new"] is not None and change["new"] != self.selected:
            self._guard(self.select, change["new"])

    def _on_reward(self, action: Action, value) -> None:
        if not self._filling:
            self._guard(self.set_reward, self.selected, action, value)

    def _on_wall(self, action: Action, wall: bool) -> None:
        if not self._filling:
            self._guard(self.set_wall, self.selected, action, wall)

    def _on_terminal(self, terminal: bool) -> None:
        if not self._filling:
            self._guard(self.set_terminal, self.selected, terminal)

    # --- editing ---------------------------------------------------------------------------

    def select(self, cell) -> str:
        """Select a cell (``"B3"``, ``(row, col)`` or index); its values fill the fields."""
        row, col = parse_cell(cell, self.world.rows, self.world.cols)
        self.selected = cell_label(row, col)
        self._fill_fields()
        self.status.value = f"cell {self.selected} selected"
        self.redraw()
        return self.selected

    def _fill_fields(self) -> None:
        row, col = parse_cell(self.selected, self.world.rows, self.world.cols)
        state = row * self.world.cols + col
        self._filling = True
        try:
            self.cell_dropdown.value = self.selected
            for action, field in self.reward_fields.items():
                field.value = float(self.world.rewards[row, col, action])
                walled = self.world.walls[row, col, action]
                field.disabled = not self.world.valid[state, action] and not walled
            for action, box in self.wall_boxes.items():
                box.value = bool(self.world.walls[row, col, action])
                box.disabled = self.world.neighbour((row, col), action) is None
            self.terminal_box.value = bool(self.world.terminal[row, col])
        finally:
            self._filling = False

    def set_reward(self, cell, action, reward: float) -> None:
        """Set the reward of moving from ``cell`` in direction ``action`` (``"UP"`` or 0)."""
        self.world.set_reward(cell, action, reward)
        self._changed(cell, f"reward of {_label(cell, self.world)} {_name(action)} = {reward:g}")

    def set_wall(self, cell, action, wall: bool = True) -> None:
        """Put (or take away) a wall on one side of ``cell`` (and on the neighbour's side)."""
        self.world.set_wall(cell, action, wall)
        self._changed(cell, f"wall {'set' if wall else 'removed'}: {_label(cell, self.world)} "
                            f"{_name(action)}")

    def set_terminal(self, cell, terminal: bool = True) -> None:
        """Mark (or unmark) ``cell`` as terminal: entering it ends an episode."""
        self.world.set_terminal(cell, terminal)
        self._changed(cell, f"{_label(cell, self.world)} is {'now' if terminal else 'no longer'} terminal")

    def set_start(self, cell) -> None:
        """Episodes start in ``cell``."""
        self.world.set_start(cell)
        self._changed(cell, f"episodes start in {_label(cell, self.world)}")

    def _changed(self, cell, message: str) -> None:
        if _label(cell, self.world) == self.selected:
            self._fill_fields()
        self.status.value = draw.escape(message)
        self.redraw()
        for callback in self.on_change:
            callback(self)

    def resize(self, rows: int, cols: int) -> GridWorld:
        """Make the grid ``rows × cols``, keeping what fits of the rewards, walls and flags."""
        new = self.world.resized(rows, cols)
        self._replace_world(new, f"the grid is now {rows} × {cols}")
        return new

    def load(self, path) -> GridWorld:
        """Load a world from ``.json`` or a Teachingbox ``.gridworld`` file."""
        from crawlerlib.worlds.gridworld_files import load_gridworld

        world = load_gridworld(path)
        self._replace_world(world, f"loaded {path} ({world.rows} × {world.cols})")
        return world

    def save(self, path) -> None:
        """Save the world as ``.json`` or, when ``path`` ends in ``.gridworld``, Teachingbox XML."""
        from crawlerlib.worlds.gridworld_files import save_gridworld

        written = save_gridworld(self.world, path)
        self.status.value = draw.escape(f"saved {written}")

    def _replace_world(self, world: GridWorld, message: str) -> None:
        with self._lock:
            self.world = world
            if self.Q is not None and (self.Q.rows, self.Q.cols) != (world.rows, world.cols):
                self.Q = None
            self.current = None
            self._rebuild_for_size()
        start = cell_label(*world.start)
        self.selected = start
        self.select(start)
        self.status.value = draw.escape(message)
        for callback in self.on_change:
            callback(self)

    # --- Q-values and live mode ---------------------------------------------------------------

    def show_q(self, Q, view: bool = True) -> None:
        """Show the Q-values of ``Q`` (a QTable for this world's size) in the Q-values tab."""
        check_q_table(Q, self.world)
        self.Q = Q
        if view:
            self.view_buttons.value = "q"
        self.redraw()

    def record(self, transition, redraw: bool = True) -> None:
        """Live mode: write an observed reward into the cell and direction it came from.

        ``transition`` is a :class:`~crawlerlib.learning.agent.Transition` (what an
        experiment's step observers get as ``record.transition``). Moves that were
        not possible are skipped. With ``redraw``, redraws at most 20 times a second.
        """
        info = transition.info or {}
        if info.get("invalid_action"):
            return
        state = int(transition.state)
        action = int(info.get("executed_action", transition.action))
        with self._lock:
            if not 0 <= state < self.world.n_states:
                return
            self.world.rewards.reshape(-1, N_ACTIONS)[state, action] = float(transition.reward)
            self.observed[state, action] = True
            self.current = int(transition.next_state)
        self.live = True
        if redraw and self.throttle.ready():
            self.redraw()

    def watch(self, experiment) -> None:
        """Live mode for an experiment: each of its steps is written in by :meth:`record`."""
        self.live = True
        experiment.add_step_observer(lambda _, step: self.record(step.transition))

    def clear_live(self) -> None:
        """Live mode: start an empty table — every reward 0, none observed, no current cell
        (the dashboard calls it on Reset and when it switches to another body)."""
        with self._lock:
            self.world.rewards[...] = 0.0
            self.observed[...] = False
            self.current = None
        self.redraw()

    def clear_observed(self) -> None:
        """Live mode: forget which rewards were observed (they turn pale again)."""
        self.observed[...] = False
        self.redraw()

    # --- drawing ---------------------------------------------------------------------------

    def gaits(self) -> dict:
        """The gaits drawn on top: the learned (greedy) gait and the best gait, as ticked."""
        shown = {}
        world = self.model if self.model is not None else self.world
        if self.learned_box.value and self.Q is not None:
            start = self.current if self.current is not None else self.world.start
            shown["learned"] = greedy_cycle(self.Q, world, start=start)
        if self.best_box.value:
            shown[self.best_name] = self._best(world)
        return shown

    def frame(self) -> str:
        """The picture as an SVG string (what the widget shows)."""
        with self._lock:
            gaits = self.gaits()
            selected = self.selected if self.editing else None
            options = dict(selected=selected, current=self.current, gaits=gaits, cell=self.cell,
                           zoom=self.zoom, legend_lines=LEGEND_LINES, explain=self.editing)
            if self.view_buttons.value == "q" and self.Q is not None and not self.simple:
                return draw.q_values(self.Q, self.world, **options)
            observed = self.observed if self.live else None
            return draw.reward_table(self.world, observed=observed, **options)

    def redraw(self) -> None:
        """Draw the picture again (the widgets call this after every change)."""
        self.picture.value = self.frame()


def _label(cell, world) -> str:
    return cell_label(*parse_cell(cell, world.rows, world.cols))


def _name(action) -> str:
    return action.upper() if isinstance(action, str) else Action(int(action)).name
