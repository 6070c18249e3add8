"""Run every benchmark and print one table of ratios measured side by side.

    python benchmarks/run.py            # print the table
    python benchmarks/run.py --write    # also write it to docs/performance.md
    python benchmarks/run.py core ui    # only bench_core.py and bench_ui.py

Each ``bench_*.py`` beside this file has ``measure() -> list[dict]``; a row has
``name``, ``value``, ``baseline``, ``ratio``, ``goal`` and ``notes``. Every
ratio compares two things timed in the same process, one after the other, so
the number means something on a busy, shared machine where an absolute time
would not.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
COLUMNS = ("name", "value", "baseline", "ratio", "goal", "notes")


def available() -> list[str]:
    return sorted(p.stem.removeprefix("bench_") for p in HERE.glob("bench_*.py"))


def collect(names: list[str]) -> list[dict]:
    sys.path.insert(0, str(HERE))
    rows = []
    for name in names:
        started = time.perf_counter()
        print(f"running bench_{name} ...", file=sys.stderr, flush=True)
        module = importlib.import_module(f"bench_{name}")
        for row in module.measure():
            rows.append({"group": name, **row})
        print(f"  done in {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    return rows


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    return "" if value is None else str(value)


def table(rows: list[dict]) -> str:
    lines = ["| group | " + " | ".join(COLUMNS) + " |", "|" + "---|" * (len(COLUMNS) + 1)]
    for row in rows:
        cells = [row["group"]] + [_cell(row.get(c)) for c in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("groups", nargs="*", help=f"which benchmarks (default all: {available()})")
    parser.add_argument("--write", action="store_true", help="write docs/performance.md")
    args = parser.parse_args()
    unknown = set(args.groups) - set(available())
    if unknown:
        parser.error(f"unknown benchmark(s) {sorted(unknown)}; available: {available()}")
    rows = collect(args.groups or available())
    text = table(rows)
    print(text)
    if args.write:
        page = HERE.parent / "docs" / "performance.md"
        intro = page.read_text().split("<!-- table -->")[0] if page.exists() else "# Performance\n\n"
        page.write_text(intro + "<!-- table -->\n" + text + "\n")
        print(f"written to {page}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
