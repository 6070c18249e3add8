"""Re-execute every solution notebook in place, then regenerate the student notebooks.

    python scripts/execute_notebooks.py          # all lessons
    python scripts/execute_notebooks.py 02 04    # some

For authors after a library change: the committed outputs (which nbval compares)
become those of the current library. Prints each notebook's execution time.
Run ``scripts/build_notebooks.py`` instead after editing a lesson's source in
notebooks/src.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crawlerlib.lessons import authoring  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("lessons", nargs="*", help="lesson numbers (default: all)")
    parser.add_argument("--timeout", type=int, default=120, help="per-cell timeout in seconds")
    args = parser.parse_args()
    paths = sorted((ROOT / "notebooks" / "solutions").glob("[0-9][0-9]_*.ipynb"))
    if args.lessons:
        paths = [p for p in paths if p.name[:2] in args.lessons]
    authoring.execute_and_regenerate(paths, ROOT, args.timeout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
