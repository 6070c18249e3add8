"""``python -m crawlerlib``: the command line (see :mod:`crawlerlib.cli`)."""

import sys

from crawlerlib.cli import main

sys.exit(main())
