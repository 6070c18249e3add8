"""Moved to :mod:`crawlerlib.draw` (one drawing package for the apps, the lessons and the plots).

This module only re-exports it, for code written before the move; new code imports
``crawlerlib.draw``.
"""

from __future__ import annotations

from crawlerlib.draw import *  # noqa: F403
from crawlerlib.draw import __all__  # noqa: F401
