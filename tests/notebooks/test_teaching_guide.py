"""docs/teaching.md's claims table names tests that exist."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GUIDE = ROOT / "docs" / "teaching.md"
DEFAULT = ROOT / "tests" / "notebooks" / "test_lesson_claims.py"


def claims_rows() -> list[str]:
    text = GUIDE.read_text("utf-8")
    table = text[text.index("## Claims and where they are backed"):]
    table = table[:table.index("\n## ", 1)]
    return [line for line in table.splitlines() if line.startswith("| ") and "`" in line.split("|")[-2]]


def test_every_test_the_claims_table_names_exists():
    rows = claims_rows()
    assert len(rows) > 20
    missing = []
    for row in rows:
        for name in re.findall(r"`([^`]+)`", row.split("|")[-2]):
            path, _, test = name.rpartition("::")
            if "…" in test or not test.startswith("test_"):
                continue  # an abbreviated name
            source = (ROOT / path if path else DEFAULT).read_text("utf-8")
            if not re.search(rf"def {re.escape(test)}\(", source):
                missing.append(name)
    assert not missing, missing
