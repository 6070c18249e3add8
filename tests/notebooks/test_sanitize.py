"""notebooks/sanitize.cfg: what nbval blanks out before it compares a cell's output."""

from __future__ import annotations

import configparser
import re
from pathlib import Path

CFG = Path(__file__).parents[2] / "notebooks" / "sanitize.cfg"


def sanitize(text: str) -> str:
    """Apply the file's patterns the way nbval does (in order, re.sub)."""
    parser = configparser.ConfigParser()
    parser.read(CFG, encoding="utf-8")
    for section in parser.sections():
        text = re.sub(parser[section]["regex"], parser[section]["replace"], text)
    return text


def test_numbers_between_two_drawings_are_still_compared():
    text = '<svg width="10"><text>1</text></svg>\nreward per step 4.25\n<svg>\n<g/></svg>'
    assert sanitize(text) == "<SVG>\nreward per step 4.25\n<SVG>"


def test_times_and_addresses_are_blanked():
    assert sanitize("took 12.5 ms at 0xdeadbeef, 3 s per step") == "took TIME at ADDRESS, 3 s per step"
