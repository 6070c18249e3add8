"""One drawing package: SVG primitives, grids, charts and the robot, as plain strings.

Every picture of the apps (:mod:`crawlerlib.ui`), the lessons, :mod:`crawlerlib.plots`'
robot and the continuous problems (:mod:`crawlerlib.continuous.render`) is drawn with
these functions, from arrays, worlds and poses, without knowing about widgets:

- :mod:`crawlerlib.draw.svg` — :func:`document`, :func:`escape`, :func:`number`, :func:`color`,
  :func:`arrow`;
- :mod:`crawlerlib.draw.grids` — :func:`reward_table`, :func:`q_values`, :func:`state_values`;
- :mod:`crawlerlib.draw.charts` — :func:`line_chart`, :func:`reward_plot`, :func:`gait_bars`;
- :mod:`crawlerlib.draw.robot` — :func:`robot` and :func:`body_outline` (a pose's outline).
"""

from __future__ import annotations

from crawlerlib.draw.charts import (
    gait_bars,
    line_chart,
    reward_plot,
    running_average,
)
from crawlerlib.draw.grids import (
    EDITOR_ORDER,
    GAIT_OFFSETS,
    Q_KEY,
    REWARD_KEY,
    best_actions,
    cell_at,
    grid_width,
    q_values,
    reward_table,
    state_values,
)
from crawlerlib.draw.robot import (
    body_outline,
    robot,
)
from crawlerlib.draw.svg import (
    CURRENT_FILL,
    ERROR_HTML,
    FONT,
    GAIT_COLORS,
    NEGATIVE,
    POSITIVE,
    SELECTED_STROKE,
    TERMINAL_FILL,
    ZERO,
    arrow,
    color,
    colors,
    document,
    error_html,
    escape,
    number,
    text_color,
)

__all__ = [
    "CURRENT_FILL", "EDITOR_ORDER", "ERROR_HTML", "FONT", "GAIT_COLORS", "GAIT_OFFSETS", "NEGATIVE",
    "POSITIVE",
    "Q_KEY", "REWARD_KEY", "SELECTED_STROKE", "TERMINAL_FILL", "ZERO", "arrow", "best_actions",
    "body_outline", "cell_at", "color", "colors", "document", "error_html", "escape", "gait_bars",
    "grid_width", "line_chart", "number", "q_values", "reward_plot", "reward_table", "robot",
    "running_average", "state_values", "text_color",
]
