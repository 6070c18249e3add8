"""The reference firmware builds with Debian's avr-gcc without a warning, and fits an Uno."""

from __future__ import annotations

import subprocess

import pytest
from firmware_sim import FIRMWARE, build, missing_requirements, write_table

import crawlerlib as cl

pytestmark = pytest.mark.firmware


def test_the_default_firmware_builds_without_warnings_and_fits(tmp_path):
    if missing_requirements():
        pytest.skip("needs the Debian packages " + ", ".join(missing_requirements()))
    elf, harness, output = build(tmp_path / "default")
    assert "warning" not in output.lower(), output
    assert elf.exists() and (tmp_path / "default" / "crawler.hex").exists() and harness.exists()
    sizes = subprocess.run(["avr-size", str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = map(int, sizes.stdout.splitlines()[1].split()[:3])
    assert text + data <= 32 * 1024 - 512  # flash, less the Uno's 512-byte bootloader
    assert data + bss <= 1024  # leaves most of the 2 KiB RAM to the stack


def test_the_test_build_warns_about_nothing_either(firmware_build):
    *_, output = firmware_build  # built with -Werror and the short moves of TEST_BUILD
    assert "warning" not in output.lower(), output


def test_the_shipped_table_is_the_recorded_robot(tmp_path):
    """firmware/sim/recorded_robot.txt (for running the harness by hand) is crawlerlib's table."""
    write_table(tmp_path / "table.txt", cl.recorded_robot().rewards)
    shipped = FIRMWARE / "sim" / "recorded_robot.txt"
    assert shipped.read_text() == (tmp_path / "table.txt").read_text()
