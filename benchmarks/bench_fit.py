"""Fitting the simulator to the recorded robot: how long it takes, and how close it comes.

The time is this process's CPU time (``time.process_time``) for one
``cl.fit_crawler(cl.recorded_robot(), seed=DEFAULT_FIT_SEED)``, a 5 × 5 fit on
one core; the goal (issue 10) is ≤ 60 s, so the ratio is the CPU time over 60 s.
The other rows are the default simulator's figures against the recorded table
(the issue's goals; docs/crawler_model.md explains the ones not reached).

    python benchmarks/bench_fit.py
"""

from __future__ import annotations

import time

import crawlerlib as cl
from crawlerlib.worlds.fitting import DEFAULT_FIT_SEED, compare, fit_crawler

BUDGET = 60.0  # seconds of one core for a 5 × 5 fit


def measure() -> list[dict]:
    cpu, wall = time.process_time(), time.perf_counter()
    fitted = fit_crawler(cl.recorded_robot(), seed=DEFAULT_FIT_SEED)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    default = compare(cl.CrawlerSim(), cl.recorded_robot())
    same = bool((fitted.sim.expected_rewards == default.sim.expected_rewards).all())
    to_robot, to_sim = default.transfer
    return [
        {"name": "fit_crawler, 5 × 5, CPU seconds", "value": cpu, "baseline": BUDGET,
         "ratio": cpu / BUDGET, "goal": "≤ 1 (60 s on one core)",
         "notes": f"wall {wall:.0f} s; the refit {'equals' if same else 'DIFFERS FROM'} the default"},
        {"name": "default sim: mean absolute error (ticks)", "value": default.mae,
         "goal": "≤ 3", "notes": "over the 80 possible moves"},
        {"name": "default sim: signs agree", "value": default.sign_agreement, "goal": "≥ 0.9"},
        {"name": "default sim: contact cells", "value": default.contact_cells[0],
         "baseline": default.contact_cells[1], "goal": "17 ± 2",
         "notes": "cells with a non-zero move; baseline = the recorded table's"},
        {"name": "default sim: transfer sim → robot (worst start)", "value": to_robot,
         "goal": "≥ 0.8", "notes": "γ 0.9 plans the D4 ↔ E4 pump from columns C–E"},
        {"name": "default sim: transfer robot → sim (worst start)", "value": to_sim,
         "goal": "≥ 0.8", "notes": f"best gaits: sim {default.best_gaits[0]}"},
    ]


if __name__ == "__main__":
    for row in measure():
        print(row)
