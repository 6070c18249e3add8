"""Value iteration one sweep at a time (lesson 02).

``cl.ui.ValueIterationStepper(world)`` shows the state values V and the greedy
arrows after every Bellman sweep, the largest change of V per sweep (the
Bellman residual, on a log scale: it shrinks by about γ per sweep), and the
gait the greedy policy walks compared with the best gait. Click *sweep* for
one sweep, *play* to keep sweeping, move γ to start again with another
discount. Click a cell of the drawing to see its Bellman backup: the value of
each move (its reward plus γ times the value of the cell it leads to) and the
best of them. ``run(n)`` does ``n`` sweeps without a browser; ``select("B3")``
picks a cell.
"""

from __future__ import annotations

import ipywidgets as widgets
import numpy as np

from crawlerlib import draw
from crawlerlib._validate import check_number
from crawlerlib.learning.evaluation import greedy_cycle
from crawlerlib.learning.planning import value_iteration_sweeps
from crawlerlib.ui.editor import BestGaitCache, _as_gridworld
from crawlerlib.ui.events import CellClicks
from crawlerlib.worlds.actions import Action
from crawlerlib.worlds.labels import cell_label, parse_cell


class ValueIterationStepper:
    """Step through value iteration on a grid world, one sweep per click.

    Args:
        world: a GridWorld or a CrawlerSim (its expected reward table).
        gamma: the discount factor to start with.
        cell: cell size of the drawing in pixels.

    Attributes:
        history: the :class:`~crawlerlib.learning.planning.Sweep` of every sweep so far.
        V: the state values now (zeros before the first sweep).
        Q: the action values of the last sweep (``None`` before the first).

    Example::

        stepper = cl.ui.ValueIterationStepper(cl.recorded_robot(), gamma=0.9)
        stepper.run(10)
        stepper.gait()     # the greedy gait after 10 sweeps
    """

    def __init__(self, world, gamma: float = 0.9, *, cell: float | None = None) -> None:
        self.world = _as_gridworld(world)
        gamma = check_number("gamma", gamma, 0, 1)  # before the slider, which would clamp it
        if cell is not None:
            check_number("cell", cell, 0, low_open=True)
        self.cell = cell
        self.selected: str | None = None
        self._best = BestGaitCache()
        self._ticking = False
        self._build(gamma)
        self.reset()

    def _build(self, gamma: float) -> None:
        self.sweep_button = widgets.Button(description="sweep", icon="step-forward",
                                           tooltip="one Bellman sweep over every state")
        self.reset_button = widgets.Button(description="reset", icon="undo", tooltip="V back to 0")
        self.play = widgets.Play(value=0, min=0, max=100_000, step=1, interval=500,
                                 description="play", show_repeat=False)
        self.gamma_slider = widgets.FloatSlider(value=gamma, min=0.0, max=1.0, step=0.01,
                                                description="γ", continuous_update=False,
                                                readout_format=".2f")
        self.picture = widgets.HTML()
        self.residual_plot = widgets.HTML()
        self.gait_view = widgets.HTML()
        self.status = widgets.HTML()
        self.backup = widgets.HTML("click a cell to see how its value is made")
        self.clicks = CellClicks(self.picture, lambda: (self.world.rows, self.world.cols, self.cell),
                                 self.select)
        self.sweep_button.on_click(lambda _: self.sweep())
        self.reset_button.on_click(lambda _: self.reset())
        self.play.observe(self._on_tick, "value")
        self.gamma_slider.observe(lambda change: self.reset(), "value")
        controls = widgets.HBox([self.sweep_button, self.play, self.reset_button, self.gamma_slider])
        self.widget = widgets.VBox([controls, self.status,
                                    widgets.HBox([self.picture,
                                                  widgets.VBox([self.residual_plot, self.gait_view,
                                                                self.backup])])])
        # Stable CSS classes for browser tests and custom styles (the visible texts may change).
        for name, widget in {"cl-vi-stepper": self.widget, "cl-sweep": self.sweep_button,
                             "cl-play": self.play, "cl-vi-reset": self.reset_button,
                             "cl-vi-gamma": self.gamma_slider, "cl-vi-status": self.status,
                             "cl-vi-picture": self.picture, "cl-residual-plot": self.residual_plot,
                             "cl-vi-gait-bars": self.gait_view, "cl-vi-backup": self.backup}.items():
            widget.add_class(name)

    def _repr_mimebundle_(self, **kwargs):
        bundle = self.widget._repr_mimebundle_(**kwargs)
        bundle["text/plain"] = repr(self)
        return bundle

    def __repr__(self) -> str:
        return f"ValueIterationStepper(γ={self.gamma:g}, {len(self.history)} sweeps)"

    # --- the plain-Python interface ---------------------------------------------------------

    @property
    def gamma(self) -> float:
        return float(self.gamma_slider.value)

    def reset(self) -> None:
        """Start again from V = 0 with the slider's γ."""
        self.history = []
        self.V = np.zeros(self.world.n_states)
        self.Q = None
        self._sweeps = value_iteration_sweeps(self.world, self.gamma)
        try:
            self._next = next(self._sweeps)  # computed now, shown on the first click: checks γ at once
            self.status.value = f"γ = {self.gamma:g}: V = 0 everywhere; press sweep"
        except ValueError as error:
            self._sweeps = self._next = None
            self.status.value = draw.error_html(error)
        self.redraw()

    def sweep(self) -> None:
        """One Bellman sweep: every state's value from its neighbours' values."""
        self.run(1)

    def run(self, sweeps: int) -> None:
        """``sweeps`` sweeps, then one redraw (for notebooks without a browser)."""
        if self._sweeps is None:
            return
        for _ in range(int(sweeps)):
            result, self._next = self._next, None
            self.history.append(result if result is not None else next(self._sweeps))
        if self.history:
            self.V, self.Q = self.history[-1].V, self.history[-1].Q
        self.redraw()

    @property
    def residuals(self) -> list[float]:
        """The largest change of V in each sweep so far."""
        return [s.residual for s in self.history]

    def gait(self):
        """The gait the greedy policy of the last sweep walks from the start cell (``None`` before)."""
        if self.Q is None:
            return None
        return greedy_cycle(self.Q, self.world, start=self.world.start)

    def best(self):
        """The world's best gait."""
        return self._best(self.world)

    def select(self, cell) -> str:
        """Pick a cell (``"B3"``, ``(row, col)`` or index): outline it and explain its value."""
        row, col = parse_cell(cell, self.world.rows, self.world.cols)
        self.selected = cell_label(row, col)
        self.redraw()
        return self.selected

    def backup_text(self) -> str:
        """The selected cell's Bellman backup in words (empty when no cell is selected)."""
        if self.selected is None:
            return ""
        row, col = parse_cell(self.selected, self.world.rows, self.world.cols)
        state = row * self.world.cols + col
        if self.world.terminal[row, col]:
            return f"{self.selected} is terminal: its value stays 0"
        if self.Q is None:
            return f"{self.selected}: V = 0 before the first sweep; press sweep"
        values = np.asarray(self.Q, dtype=float).reshape(-1, len(Action))[state]
        possible = np.asarray(self.world.valid, bool).reshape(-1, len(Action))[state]
        moves = [(Action(a).name, float(values[a])) for a in range(len(Action)) if possible[a]]
        if not moves:
            return f"{self.selected}: no move is possible, V = 0"
        best = max(value for _, value in moves)
        parts = ", ".join(f"<b>{name} {value:.2f}</b>" if value == best else f"{name} {value:.2f}"
                          for name, value in moves)
        return (f"{self.selected} after sweep {len(self.history)}: V = {best:.2f}, the best of {parts} "
                f"(each: its reward + γ × V of the cell it leads to)")

    # --- drawing ---------------------------------------------------------------------------

    def _on_tick(self, change) -> None:
        if not self._ticking and change["new"] != change["old"]:
            self._ticking = True
            try:
                self.sweep()
            finally:
                self._ticking = False

    def redraw(self) -> None:
        gait, best = self.gait(), self.best()
        gaits = {"greedy": gait, "best": best} if gait is not None else {"best": best}
        self.picture.value = draw.state_values(self.V, self.world, Q=self.Q, gaits=gaits, cell=self.cell,
                                              selected=self.selected)
        self.backup.value = self.backup_text() or "click a cell to see how its value is made"
        self.residual_plot.value = draw.line_chart(
            [(self.residuals, draw.GAIT_COLORS[0], "largest change of V")], log=True,
            title=f"sweep {len(self.history)} · Bellman residual (log scale)")
        self.gait_view.value = draw.gait_bars(gait, best, name="greedy")
        if self.history:
            last = self.history[-1]
            self.status.value = (f"sweep {last.index}: the largest change of V was {last.residual:.3g}"
                                 + (" — converged" if last.residual < 1e-6 else ""))
