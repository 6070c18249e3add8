"""Set-up for the whole test run (the library's tests and the lessons under nbval).

Every kernel the tests start (nbval's, the lesson tests', the grader's) gets a fresh IPython
folder of this run's own. Kernels that share ``~/.ipython`` share its history database: when
another kernel holds it, IPython prints a warning into whatever cell is running, which can
land in front of a check's verdict and fail a test that has nothing wrong with it.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

_IPYTHON_DIR = tempfile.mkdtemp(prefix="crawlerlib-ipython-")
os.environ["IPYTHONDIR"] = _IPYTHON_DIR
atexit.register(shutil.rmtree, _IPYTHON_DIR, ignore_errors=True)
