"""``import crawlerlib`` works without pyserial: only the driver imports it, on first use."""

from __future__ import annotations

import subprocess
import sys


def test_only_the_driver_imports_pyserial():
    code = ("import sys, crawlerlib, crawlerlib.robot.protocol, crawlerlib.robot.errors, "
            "crawlerlib.learning.checkpoint, crawlerlib.cli\n"
            "assert 'serial' not in sys.modules, 'pyserial was imported'\n"
            "import crawlerlib.robot.environment\n"
            "assert 'serial' in sys.modules\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
