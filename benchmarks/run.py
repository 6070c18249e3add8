"""Run every benchmark and print one table of ratios measured side by side.

    python benchmarks/run.py            # print the table
    python benchmarks/run.py --write    # also write it to docs/performance.md
    python benchmarks/run.py core ui    # only bench_core.py and bench_ui.py

Each ``bench_*.py`` beside this file has ``measure() -> list[dict]``; a row has
``name``, ``value``, ``baseline``, ``ratio``, ``goal`` and ``notes``. Every
ratio compares two things timed in the same process, one after the other, so
the number means something on a busy, shared machine where an absolute time
would not.

A benchmark that fails (on import or in ``measure()``) becomes one row naming
the error, its traceback goes to stderr, and the others still run; the exit
status is then 1. The time each group took goes to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
import traceback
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
        try:
            found = [dict(row) for row in importlib.import_module(f"bench_{name}").measure()]
        except (Exception, SystemExit) as error:  # one broken benchmark must not hide the others
            traceback.print_exc(file=sys.stderr)
            found = [failed_row(name, error)]
        rows.extend({"group": name, **row} for row in found)
        print(f"  done in {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    return rows


def failed_row(name: str, error: BaseException) -> dict:
    message = " ".join(str(error).split()) or "(no message)"
    return {"name": f"bench_{name} FAILED", "notes": f"{type(error).__name__}: {message}",
            "failed": True}


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    text = "" if value is None else str(value)
    return text.replace("|", "\\|").replace("\n", " ")  # a bare | would split the cell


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
    started = time.perf_counter()
    rows = collect(args.groups or available())
    print(f"all done in {time.perf_counter() - started:.0f} s", file=sys.stderr)
    text = table(rows)
    print(text)
    if args.write:
        page = HERE.parent / "docs" / "performance.md"
        intro = page.read_text().split("<!-- table -->")[0] if page.exists() else "# Performance\n\n"
        page.write_text(intro + "<!-- table -->\n" + text + "\n")
        print(f"written to {page}", file=sys.stderr)
    return 1 if any(row.get("failed") for row in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
