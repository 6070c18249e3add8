"""Fit the simulator to a robot: system identification from a measured reward table.

``cl.fit_crawler(table)`` searches the physical parameters of
:class:`~crawlerlib.worlds.crawler.CrawlerSim` (geometry, joint ranges, encoder
tick, claw, grip and back grip; bounds in
:data:`~crawlerlib.worlds.fit_search.PARAMETERS` and docs/crawler_model.md) for
the simulator whose expected table is closest to the measured one, and says how
close it came: per-move residuals, mean absolute error, sign agreement, the
contact cells and best gaits of both, and whether plans transfer both ways.

The distance is the (count-weighted) mean absolute difference in ticks over the
measured possible moves. Absolute rather than squared: a robot's table holds
single readings, and one bad reading should not drag the whole fit.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np

from crawlerlib._validate import check_int
from crawlerlib.learning.evaluation import Gait, best_gait, greedy_cycle
from crawlerlib.learning.planning import value_iteration
from crawlerlib.worlds.crawler import CrawlerSim
from crawlerlib.worlds.crawler_physics import CrawlerGeometry, Surface, move_targets
from crawlerlib.worlds.fit_search import batch_tables, cmaes, to_physics
from crawlerlib.worlds.gridworld import GridWorld
from crawlerlib.worlds.labels import cell_label

RESTARTS = 12  # the search's budget: this many CMA-ES runs of GENERATIONS generations
GENERATIONS = 400  # at most, per run (a run that stops early leaves the rest to new runs)
MAX_RUNS = 100  # runs from random starts, at most
POLISHED = 2  # the best runs are then searched again closely around their result
POLISH_GENERATIONS, POLISH_SIGMA = 300, 0.05
SEARCH_SUBSTEPS = 10  # sub-steps per move while searching (the result uses the geometry's 20)
EXACT = 0.25  # stop early once the rounded table is this close (mean ticks) to the measured one
ACTIONS = ("up", "down", "left", "right")
#: The seed of the fit that made the default ``CrawlerSim()``. Seeds 0…3 fit the recorded robot
#: about equally well; this one was chosen among them for how it plans (docs/crawler_model.md
#: gives the figures of all four and why).
DEFAULT_FIT_SEED = 3


@dataclass
class FitResult:
    """What :func:`fit_crawler` found, and how well it matches the measured table.

    Attributes:
        sim: the fitted :class:`CrawlerSim` (noise-free; on its fitted ground).
        geometry, surface: its physical parameters.
        table: the measured table ``(rows, cols, 4)`` (NaN: not measured).
        weights: the weight of each move in the fit (0: impossible or not measured).
        residual: simulated minus measured ticks per cell and move (NaN where not compared).
        mae: mean absolute error in ticks over the measured possible moves.
        sign_agreement: fraction of those moves whose rewards have the same sign (or are both 0).
        contact_cells: ``(simulated, measured)`` number of cells with a non-zero move.
        best_gaits: ``(simulated, measured)`` best gaits (:class:`Gait`).
        transfer: ``(sim → robot, robot → sim)``: the gait the greedy policy of
            value iteration (γ 0.9) on one walks on the other, from its worst
            start cell, as a fraction of the other's best gait.
        seed, loss: the search's seed and its final weighted mean absolute error (unrounded);
            ``None`` and NaN for a :func:`compare` without a search.
    """

    sim: CrawlerSim
    geometry: CrawlerGeometry
    surface: Surface
    table: np.ndarray
    weights: np.ndarray
    residual: np.ndarray
    mae: float
    sign_agreement: float
    contact_cells: tuple[int, int]
    best_gaits: tuple[Gait, Gait]
    transfer: tuple[float, float]
    seed: int | None
    loss: float

    def residual_table(self) -> str:
        """The residuals as a Markdown table, each cell Up/Left/Right/Down like the notes."""
        rows, cols = self.table.shape[:2]
        head = "| row | " + " | ".join(cell_label(0, c)[0] for c in range(cols)) + " |"
        lines = [head, "|---" * (cols + 1) + "|"]
        for r in range(rows):
            cells = ["/".join("·" if np.isnan(v) else f"{v:+.0f}".replace("+0", "0")
                              for v in self.residual[r, c, [0, 2, 3, 1]]) for c in range(cols)]
            lines.append(f"| {r} | " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def _lines(self) -> list[tuple[str, str]]:
        g, s = self.geometry, self.surface
        sim_gait, robot_gait = self.best_gaits
        return [
            ("mean absolute error", f"{self.mae:.2f} ticks per move"),
            ("signs agree", f"{self.sign_agreement:.0%} of the moves"),
            ("contact cells", f"{self.contact_cells[0]} simulated, {self.contact_cells[1]} measured"),
            ("best gait, simulated", str(sim_gait)),
            ("best gait, measured", str(robot_gait)),
            ("transfer sim → robot", f"{self.transfer[0]:.0%} of the robot's best"),
            ("transfer robot → sim", f"{self.transfer[1]:.0%} of the simulator's best"),
            ("geometry", f"wheel r {g.wheel_radius:.2f} cm, shoulder ({g.shoulder[0]:.2f}, "
                         f"{g.shoulder[1]:.2f}) cm, arm {g.upper_arm:.2f} + {g.forearm:.2f} cm, "
                         f"shoulder {g.shoulder_range[0]:.1f}°…{g.shoulder_range[1]:.1f}°, "
                         f"elbow {g.elbow_range[0]:.1f}°…{g.elbow_range[1]:.1f}°, "
                         f"1 tick = {g.tick_length * 10:.3f} mm"),
            ("tip and ground", f"claw {g.claw:.2f} at {g.claw_angle:.1f}° (width "
                               f"{g.claw_width:.1f}°), holds within {g.hold_reach:.1f} cm, "
                               f"grip {s.grip:.2f}, back grip {s.back_grip:.2f}"),
        ]

    def __str__(self) -> str:
        width = max(len(k) for k, _ in self._lines())
        body = "\n".join(f"  {k:<{width}}  {v}" for k, v in self._lines())
        how = "compared with" if self.seed is None else f"fitted (seed {self.seed}) to"
        return (f"FitResult: a {self.table.shape[0]} × {self.table.shape[1]} simulator {how} "
                f"the table\n{body}\n"
                f"Residuals (simulated − measured, ticks; Up/Left/Right/Down):\n"
                f"{self.residual_table()}")

    def _repr_html_(self) -> str:
        rows = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                       f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
                       for k, v in self._lines())
        grid = self.residual
        cells = "".join(
            "<tr><th>" + str(r) + "</th>" + "".join(
                "<td>" + "/".join("·" if np.isnan(v) else f"{v:+.0f}"
                                  for v in grid[r, c, [0, 2, 3, 1]]) + "</td>"
                for c in range(grid.shape[1])) + "</tr>" for r in range(grid.shape[0]))
        head = "".join(f"<th>{cell_label(0, c)[0]}</th>" for c in range(grid.shape[1]))
        seed = "" if self.seed is None else f" (seed {self.seed})"
        return (f"<div><b>Simulator fitted to the table</b>{seed}"
                f"<table>{rows}</table><p>Residuals, simulated − measured "
                f"(ticks; Up/Left/Right/Down):</p><table><tr><th>row</th>{head}</tr>{cells}"
                f"</table></div>")


def fit_crawler(table, *, counts=None, seed: int = 0, progress: bool = False) -> FitResult:
    """Fit the crawler's physics to a measured reward table.

    Args:
        table: a GridWorld, or an array ``(rows, cols, 4)`` of rewards in ticks
            (action order Up, Down, Left, Right; NaN: not measured).
        counts: how often each move was measured, same shape, ≥ 0 (e.g. the
            dashboard's observed table). It weights the fit; a count of 0 means
            "not measured" (its value may then be NaN). Default: every
            possible move once.
        seed: seed of the search (the same seed gives the same fit).
        progress: show a progress bar (tqdm).

    Returns:
        A :class:`FitResult`; ``.sim`` is the fitted simulator.

    Raises:
        ValueError: a table of the wrong shape or all zeros, a 1 × 1 grid, NaN
            where ``counts`` says measured, negative counts.
    """
    rewards, valid = _table_of(table)
    weights = _weights(rewards, valid, counts)
    seed = check_int("seed", seed, 0)
    rows, cols = rewards.shape[:2]
    target = np.nan_to_num(rewards)
    w = weights / weights.sum()
    rounded_mask = weights > 0

    def loss(X):
        ticks, bad = batch_tables(X, rows, cols, SEARCH_SUBSTEPS)
        return np.where(bad, 1e3, (np.abs(ticks - target) * w).sum(axis=(1, 2, 3)))

    def exact(x):  # with the geometry's own sub-steps: the table the result will have
        ticks, _ = batch_tables(x, rows, cols, CrawlerGeometry().substeps)
        return np.abs(np.round(ticks[0]) - target)[rounded_mask].mean() <= EXACT

    bar = _progress_bar(RESTARTS * GENERATIONS + POLISHED * POLISH_GENERATIONS) if progress \
        else None
    # Streams: runs 0…RESTARTS-1, then the polishes, then any further runs.
    rngs = np.random.default_rng(seed).spawn(RESTARTS + POLISHED + MAX_RUNS)
    polish_rngs = rngs[RESTARTS:RESTARTS + POLISHED]
    runs: list[tuple[float, np.ndarray]] = []
    budget = RESTARTS * GENERATIONS  # a run that stops early leaves its rest to another run
    for rng in rngs[:RESTARTS] + rngs[RESTARTS + POLISHED:]:
        used = _run(cmaes(loss, rng, generations=min(GENERATIONS, budget)), min(GENERATIONS, budget),
                    bar, runs)
        budget -= used
        if budget <= 0 or exact(runs[-1][1][None]):
            break
    if not exact(min(runs, key=lambda r: r[0])[1][None]):
        starts = sorted(runs, key=lambda r: r[0])[:POLISHED]
        for rng, (_, x) in zip(polish_rngs, starts):
            _run(cmaes(loss, rng, generations=POLISH_GENERATIONS, sigma=POLISH_SIGMA, start=x),
                 POLISH_GENERATIONS, bar, runs)
    if bar is not None:
        bar.close()
    candidates = [x for _, x in runs]
    full = np.array([_full_loss(x, rows, cols, target, w) for x in candidates])
    best_x = candidates[int(np.argmin(full))]
    geometry, surface = to_physics(best_x)
    sim = CrawlerSim(rows, cols, geometry=geometry, surface=surface)
    return _result(sim, rewards, weights, valid, seed, float(full.min()))


def _run(search, generations: int, bar, runs: list) -> int:
    """Run one CMA-ES search to its end, ticking the progress bar; append its best
    ``(loss, vector)`` to ``runs`` and return the generations it used."""
    done, result = 0, (float("inf"), None)
    for result in search:
        done += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(error=f"{result[0]:.2f}")
    runs.append(result)
    return done


def _full_loss(x, rows, cols, target, w) -> float:
    ticks, bad = batch_tables(x, rows, cols, CrawlerGeometry().substeps)
    return float("inf") if bad[0] else float((np.abs(ticks[0] - target) * w).sum())


def compare(sim: CrawlerSim, table, counts=None) -> FitResult:
    """The figures of a :class:`FitResult` for any simulator against a measured table."""
    rewards, valid = _table_of(table)
    weights = _weights(rewards, valid, counts)
    return _result(sim, rewards, weights, valid, None, float("nan"))


def _result(sim, rewards, weights, valid, seed, loss) -> FitResult:
    rows, cols = rewards.shape[:2]
    simulated = sim.expected_rewards.reshape(rows, cols, 4)
    compared = weights > 0
    residual = np.where(compared, simulated - np.nan_to_num(rewards), np.nan)
    measured = np.nan_to_num(rewards)
    mae = float(np.abs(residual[compared]).mean())
    signs = float((np.sign(simulated) == np.sign(measured))[compared].mean())
    contact = (int((np.abs(simulated * valid).sum(-1) > 0).sum()),
               int((np.abs(measured * valid).sum(-1) > 0).sum()))
    robot = GridWorld(rows, cols, measured * valid, walls=~valid, max_steps=None)
    model = sim.to_gridworld()
    gaits = (best_gait(model), best_gait(robot))
    transfer = (_transfer(model, robot, gaits[1]), _transfer(robot, model, gaits[0]))
    return FitResult(sim, sim.geometry, sim.ground, rewards, weights, residual, mae, signs,
                     contact, gaits, transfer, seed, loss)


def _transfer(planned_on, walked_on, best: Gait) -> float:
    """The worst-start gait of value iteration's (γ 0.9) greedy policy on one world, walked on
    the other, as a fraction of the other's best gait."""
    _, q = value_iteration(planned_on, 0.9)
    worst = min(greedy_cycle(q, walked_on, start=s).reward_per_step
                for s in range(walked_on.n_states))
    return worst / best.reward_per_step if best.reward_per_step > 0 else float("nan")


def _table_of(table) -> tuple[np.ndarray, np.ndarray]:
    """The rewards ``(rows, cols, 4)`` and possible moves of a GridWorld or an array."""
    if isinstance(table, GridWorld):
        rewards, valid = np.array(table.rewards, dtype=float), table.valid.reshape(table.rewards.shape)
    else:
        try:
            rewards = np.array(table, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"table must be a GridWorld or an array (rows, cols, 4) of rewards, "
                             f"got {type(table).__name__}") from None
        if rewards.ndim != 3 or rewards.shape[2] != 4:
            raise ValueError(f"table must have the shape (rows, cols, 4): one reward per cell and "
                             f"move (Up, Down, Left, Right); got shape {rewards.shape}")
        rows, cols = rewards.shape[:2]
        target = move_targets(rows, cols)
        here = np.stack(np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij"), -1)
        valid = (target != here[:, :, None, :]).any(axis=-1)
    rows, cols = rewards.shape[:2]
    if rows < 2 or cols < 2:
        raise ValueError(f"table must have at least 2 rows and 2 columns (a joint needs two "
                         f"positions to move), got a {rows} × {cols} grid")
    if np.isinf(rewards).any():
        raise ValueError("table must hold finite rewards (NaN for a move not measured), "
                         "found an infinite one")
    return rewards, valid


def _weights(rewards: np.ndarray, valid: np.ndarray, counts) -> np.ndarray:
    """How much each move counts in the fit: its count, 0 if impossible or not measured."""
    if counts is None:
        counts = np.where(np.isnan(rewards), 0.0, 1.0)
    else:
        try:
            counts = np.array(counts, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"counts must be an array of the table's shape {rewards.shape}, got "
                             f"{type(counts).__name__}") from None
        if counts.shape != rewards.shape:
            raise ValueError(f"counts must have the table's shape {rewards.shape}, "
                             f"got shape {counts.shape}")
        if np.isnan(counts).any() or (counts < 0).any():
            bad = np.argwhere(np.isnan(counts) | (counts < 0))[0]
            raise ValueError(f"counts must be 0 or more, got {float(counts[tuple(bad)])!r} for "
                             f"{cell_label(bad[0], bad[1])} {ACTIONS[bad[2]]}")
        measured_nan = np.isnan(rewards) & (counts > 0) & valid
        if measured_nan.any():
            bad = np.argwhere(measured_nan)[0]
            raise ValueError(f"table has NaN for {cell_label(bad[0], bad[1])} {ACTIONS[bad[2]]}, "
                             f"but counts says it was measured {counts[tuple(bad)]:g} times; "
                             f"give its reward, or count 0 if it was not measured")
    weights = np.where(valid, counts, 0.0)
    if weights.sum() == 0:
        raise ValueError("table has no measured possible move to fit (all counts are 0)")
    if not np.any(np.nan_to_num(rewards)[weights > 0]):
        raise ValueError("table is all zeros: the tip never moved the body, so there is "
                         "nothing to fit (measure the robot with its arm on the ground)")
    return weights


def _progress_bar(total: int):
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is in environment.txt
        return None
    return tqdm(total=total, desc="fitting the simulator", unit="generation")
