"""Lesson 05's calibrated simulator, fitted in advance (a search takes a minute or more).

:func:`slippery_fit` is what ``cl.fit_crawler(measured, seed=0).sim`` returned for the
table that lesson 05's slippery virtual robot (``VirtualRobot(slippery_floor(recorded_robot()),
seed=1)``) measured in 600 random moves (``RandomPolicy(seed=0)``, ``Experiment(seed=0)``).
``tests/notebooks/test_lesson_claims.py`` checks that it still fits that table and that
its plan walks forward there.
"""

from __future__ import annotations

from crawlerlib.worlds.crawler import CrawlerSim
from crawlerlib.worlds.crawler_physics import CrawlerGeometry, Surface

#: The fitted physical parameters, as :func:`crawlerlib.fit_crawler` found them.
GEOMETRY = {"wheel_radius": 2.6011694166134145, "wheelbase": 11.595634885353213,
            "shoulder": (11.595634885353213, 5.715615597151256), "upper_arm": 10.20011574730507,
            "forearm": 11.801391678970118, "shoulder_range": (52.046959878143724, -28.12387163506888),
            "elbow_range": (-45.871764864822524, -101.45933834533615), "tick_length": 0.2611597736743722,
            "claw": 0.2666135462418871, "claw_angle": 119.42578312842289, "claw_width": 71.79269844330821,
            "hold_reach": 155.03819346332634, "substeps": 20}
SURFACE = {"name": "fitted", "grip": 0.9834653228757286, "sink": 0.0, "back_grip": 0.692242598713807}


def slippery_fit(**kwargs) -> CrawlerSim:
    """The simulator fitted to lesson 05's slippery robot (keyword arguments go to CrawlerSim)."""
    return CrawlerSim(geometry=CrawlerGeometry(**GEOMETRY), surface=Surface(**SURFACE), **kwargs)
