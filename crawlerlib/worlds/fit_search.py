"""The search behind :func:`crawlerlib.fit_crawler`: the crawler's physics for many parameter
sets at once, and a small CMA-ES (covariance matrix adaptation evolution strategy).

Why CMA-ES: the table is a rounded, piecewise-smooth function of 16 coupled
parameters (the tip touches down or not), so gradients are not usable and a
grid is far too big; CMA-ES needs only table evaluations, and it evaluates a
whole population per generation, which numpy does in one vectorised call.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from crawlerlib.worlds.crawler_physics import (
    CrawlerGeometry,
    Surface,
    move_targets,
    stroke_displacements,
)


@dataclass(frozen=True)
class Parameter:
    """One physical parameter the fit searches, with the bounds a real crawler can have."""

    name: str
    low: float
    high: float
    unit: str
    meaning: str


#: The searched parameters and their physical bounds (docs/crawler_model.md explains them).
PARAMETERS = (
    Parameter("wheel_radius", 1.0, 5.0, "cm", "rear wheels; the rear axle is this high"),
    Parameter("shoulder_x", 3.0, 30.0, "cm", "shoulder joint ahead of the rear axle"),
    Parameter("shoulder_y", -5.0, 15.0, "cm", "shoulder joint above the rear axle"),
    Parameter("upper_arm", 3.0, 20.0, "cm", "shoulder to elbow"),
    Parameter("forearm", 3.0, 20.0, "cm", "elbow to tip"),
    Parameter("shoulder_first", -90.0, 90.0, "°", "shoulder angle at row 0"),
    Parameter("shoulder_last", -90.0, 90.0, "°", "shoulder angle at the last row"),
    Parameter("elbow_first", -170.0, 0.0, "°", "elbow angle at column A"),
    Parameter("elbow_last", -170.0, 0.0, "°", "elbow angle at the last column"),
    Parameter("tick_length", 0.01, 0.3, "cm", "body travel per encoder tick"),
    Parameter("claw", 0.0, 1.0, "", "how much the grip depends on where the claw points"),
    # An angle on the circle: searched over two turns so that no direction sits at a bound.
    Parameter("claw_angle", -360.0, 360.0, "°", "the claw's point, from the forearm's direction"),
    Parameter("claw_width", 2.0, 90.0, "°", "turn from straight down to a full skid or dig"),
    Parameter("grip", 0.2, 1.0, "", "fraction of a forward push that moves the body"),
    Parameter("back_grip", 0.0, 1.0, "", "friction pulling back, relative to pushing forward"),
    Parameter("hold_reach", 5.0, 300.0, "cm", "how far ahead the tip still holds the body"),
)
LOW = np.array([p.low for p in PARAMETERS])
HIGH = np.array([p.high for p in PARAMETERS])


def to_physics(x: np.ndarray, wheelbase: float | None = None,
               substeps: int = 20) -> tuple[CrawlerGeometry, Surface]:
    """The geometry and ground of one parameter vector (the front axle under the shoulder)."""
    v = dict(zip((p.name for p in PARAMETERS), map(float, x)))
    geometry = CrawlerGeometry(
        wheel_radius=v["wheel_radius"], wheelbase=wheelbase or max(v["shoulder_x"], 1.0),
        shoulder=(v["shoulder_x"], v["shoulder_y"]), upper_arm=v["upper_arm"],
        forearm=v["forearm"], shoulder_range=(v["shoulder_first"], v["shoulder_last"]),
        elbow_range=(v["elbow_first"], v["elbow_last"]), tick_length=v["tick_length"],
        claw=v["claw"], claw_angle=(v["claw_angle"] + 180.0) % 360.0 - 180.0,
        claw_width=v["claw_width"], hold_reach=v["hold_reach"], substeps=substeps)
    return geometry, Surface("fitted", grip=v["grip"], back_grip=v["back_grip"])



def from_physics(geometry: CrawlerGeometry, surface: Surface) -> np.ndarray:
    """The parameter vector of a geometry and ground (whose sink is 0)."""
    g = geometry
    return np.array([g.wheel_radius, *g.shoulder, g.upper_arm, g.forearm, *g.shoulder_range,
                     *g.elbow_range, g.tick_length, g.claw, g.claw_angle, g.claw_width,
                     surface.grip, surface.back_grip, g.hold_reach])


def batch_tables(X: np.ndarray, rows: int, cols: int,
                 substeps: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Unrounded reward tables ``(B, rows, cols, 4)`` in ticks of parameter vectors ``(B, D)``,
    and whether each parameter set puts the tip behind the rear axle somewhere (not allowed)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    b = len(X)
    col = {p.name: X[:, i].reshape(b, 1, 1, 1, 1) for i, p in enumerate(PARAMETERS)}
    geometry = SimpleNamespace(
        wheel_radius=col["wheel_radius"], shoulder=(col["shoulder_x"], col["shoulder_y"]),
        upper_arm=col["upper_arm"], forearm=col["forearm"], claw=col["claw"],
        claw_angle=col["claw_angle"], claw_width=col["claw_width"], hold_reach=col["hold_reach"])
    surface = SimpleNamespace(grip=col["grip"], back_grip=col["back_grip"], sink=0.0)
    shoulder = X[:, 5:6] + np.linspace(0.0, 1.0, rows) * (X[:, 6:7] - X[:, 5:6])
    elbow = X[:, 7:8] + np.linspace(0.0, 1.0, cols) * (X[:, 8:9] - X[:, 7:8])
    target = move_targets(rows, cols)
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    start = np.stack(np.broadcast_arrays(shoulder[:, r, None], elbow[:, c, None]), axis=-1)
    start = np.broadcast_to(start, (b, rows, cols, 4, 2))
    end = np.stack([shoulder[:, target[..., 0]], elbow[:, target[..., 1]]], axis=-1)
    t = np.linspace(0.0, 1.0, substeps + 1)[:, None]
    path = start[..., None, :] + t * (end - start)[..., None, :]
    ticks = stroke_displacements(geometry, path, surface).sum(axis=-1) / col["tick_length"][..., 0]
    a1 = np.radians(shoulder)[:, :, None]
    a2 = a1 + np.radians(elbow)[:, None, :]
    tip_x = (X[:, 1, None, None] + X[:, 3, None, None] * np.cos(a1)
             + X[:, 4, None, None] * np.cos(a2))
    return ticks, (tip_x <= 0).any(axis=(1, 2))


def cmaes(loss: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator, *,
          generations: int, population: int = 32, sigma: float = 0.3,
          patience: int = 80, start: np.ndarray | None = None) -> Iterator[tuple[float, np.ndarray]]:
    """Minimise ``loss`` (parameter vectors ``(B, D)`` → ``(B,)``) within the bounds.

    Searches the unit cube (each parameter scaled to its bounds); a candidate
    outside is clipped to the bounds and pays a penalty for the distance.
    Starts at ``start`` (a parameter vector) or at a random point.
    Yields ``(best loss, best parameter vector)`` after every generation and
    stops after ``generations``, when the step size has collapsed, or when the
    best has not improved for ``patience`` generations.
    """
    d = len(LOW)
    scale = HIGH - LOW
    mean = rng.uniform(0.1, 0.9, d) if start is None else (np.asarray(start) - LOW) / scale
    mu = population // 2
    weights = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    weights /= weights.sum()
    mueff = 1.0 / (weights ** 2).sum()
    cc = (4 + mueff / d) / (d + 4 + 2 * mueff / d)
    cs = (mueff + 2) / (d + mueff + 5)
    c1 = 2 / ((d + 1.3) ** 2 + mueff)
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((d + 2) ** 2 + mueff))
    damps = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (d + 1)) - 1) + cs
    chi_n = np.sqrt(d) * (1 - 1 / (4 * d) + 1 / (21 * d * d))
    pc, ps, cov = np.zeros(d), np.zeros(d), np.eye(d)
    best, best_x, since = np.inf, LOW + mean * scale, 0
    for generation in range(generations):
        eigenvalues, basis = np.linalg.eigh(cov)
        root = np.sqrt(np.maximum(eigenvalues, 1e-20))
        steps = (rng.standard_normal((population, d)) * root) @ basis.T
        unit = mean + sigma * steps
        inside = np.clip(unit, 0.0, 1.0)
        values = loss(LOW + inside * scale) + 10.0 * ((unit - inside) ** 2).sum(axis=1)
        order = np.argsort(values, kind="stable")
        if values[order[0]] < best - 1e-6:
            best, best_x, since = float(values[order[0]]), LOW + inside[order[0]] * scale, 0
        else:
            since += 1
        yield best, best_x
        chosen = steps[order[:mu]]
        step = weights @ chosen
        mean = mean + sigma * step
        whiten = basis @ np.diag(1 / root) @ basis.T
        ps = (1 - cs) * ps + np.sqrt(cs * (2 - cs) * mueff) * whiten @ step
        hsig = np.linalg.norm(ps) / np.sqrt(1 - (1 - cs) ** (2 * (generation + 1))) / chi_n \
            < 1.4 + 2 / (d + 1)
        pc = (1 - cc) * pc + hsig * np.sqrt(cc * (2 - cc) * mueff) * step
        cov = ((1 - c1 - cmu) * cov + c1 * (np.outer(pc, pc) + (1 - hsig) * cc * (2 - cc) * cov)
               + cmu * (chosen.T * weights) @ chosen)
        sigma *= np.exp((cs / damps) * (np.linalg.norm(ps) / chi_n - 1))
        if sigma < 1e-4 or since >= patience:
            return
