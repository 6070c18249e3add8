"""Fixtures of the widget tests."""

from __future__ import annotations

import pytest
from ui_helpers import FAST_ROBOT

from crawlerlib.ui.dashboard import LearningDashboard


@pytest.fixture
def dashboards(request):
    """``dashboards(env=None, **options)`` makes a dashboard that is closed after the test
    (no speed limit, the fast virtual robot, a name of its own)."""
    made = []

    def make(env=None, **options):
        options.setdefault("speed", None)
        options.setdefault("virtual_options", FAST_ROBOT)
        options.setdefault("name", f"{request.node.name}-{len(made)}")
        dashboard = LearningDashboard(env, **options)
        made.append(dashboard)
        return dashboard

    yield make
    for dashboard in made:
        dashboard.close()
