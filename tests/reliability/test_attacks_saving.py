"""Attacks on saving: the umask, the target's mode, symlinks, stale temporary files (issue 13, items 10-11).

Every file crawlerlib writes goes through ``crawlerlib._files.atomic_write_bytes``,
so these attacks run against it directly and once through ``QTable.save``.
"""

import os
import stat
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import crawlerlib as cl
from crawlerlib import _files
from crawlerlib._files import atomic_write_bytes


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask():
    """Set this process's umask for one test (the test's own doing), and restore it."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


# --- item 10: the umask ---------------------------------------------------------------------


def test_saving_never_changes_the_process_umask(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(os, "umask", lambda mask: calls.append(mask) or 0o022)
    atomic_write_bytes(tmp_path / "a.bin", b"x")
    assert calls == []


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664), (0o000, 0o666)])
def test_a_new_file_gets_the_usual_rights_under_the_umask(tmp_path, umask, mask, expected):
    umask(mask)
    path = atomic_write_bytes(tmp_path / "a.bin", b"x")
    assert mode(path) == expected


@pytest.mark.slow
def test_files_other_threads_create_during_saves_keep_their_mode(tmp_path, umask):
    """The race the review found: while a save ran, another thread's new file came out 0666."""
    umask(0o077)
    stop = threading.Event()
    modes = []

    def create():
        i = 0
        while not stop.is_set():
            path = tmp_path / f"other{i % 50}"
            fd = os.open(path, os.O_CREAT | os.O_WRONLY | os.O_TRUNC, 0o666)
            modes.append(stat.S_IMODE(os.fstat(fd).st_mode))
            os.close(fd)
            os.unlink(path)
            i += 1

    thread = threading.Thread(target=create)
    thread.start()
    try:
        for i in range(300):
            atomic_write_bytes(tmp_path / "saved.bin", bytes([i % 256]))
    finally:
        stop.set()
        thread.join()
    assert modes and set(modes) == {0o600}


# --- item 11: side effects of saving ----------------------------------------------------------


@pytest.mark.parametrize("old_mode", [0o600, 0o640, 0o664, 0o444])
def test_overwriting_keeps_the_targets_mode(tmp_path, umask, old_mode):
    umask(0o022)
    path = tmp_path / "q.bin"
    path.write_bytes(b"old")
    os.chmod(path, old_mode)
    atomic_write_bytes(path, b"new")
    assert path.read_bytes() == b"new" and mode(path) == old_mode


def test_a_saved_q_table_keeps_a_private_files_mode(tmp_path):
    world = cl.GridWorld(2, 2)
    path = tmp_path / "q.npz"
    cl.QTable(world).save(path)
    os.chmod(path, 0o600)
    cl.QTable(world, initial=1.0).save(path)
    assert mode(path) == 0o600
    assert cl.QTable.load(path).values.max() == 1.0


def test_saving_through_a_symlink_writes_its_target(tmp_path):
    target = tmp_path / "data" / "q.bin"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "q.bin"
    link.symlink_to(os.path.relpath(target, tmp_path))
    atomic_write_bytes(link, b"new")
    assert link.is_symlink() and target.read_bytes() == b"new"


def test_saving_through_a_chain_of_symlinks_and_a_dangling_one(tmp_path):
    target = tmp_path / "real.bin"
    (tmp_path / "b").symlink_to(target)        # dangling: the target does not exist yet
    (tmp_path / "a").symlink_to(tmp_path / "b")
    atomic_write_bytes(tmp_path / "a", b"new")
    assert (tmp_path / "a").is_symlink() and (tmp_path / "b").is_symlink()
    assert target.read_bytes() == b"new"


def test_saving_onto_a_folder_is_a_clear_error(tmp_path):
    folder = tmp_path / "q.npz"
    folder.mkdir()
    with pytest.raises(IsADirectoryError, match="q.npz"):
        atomic_write_bytes(folder, b"x")
    assert list(tmp_path.iterdir()) == [folder] and not list(folder.iterdir())


def test_saving_onto_a_fifo_or_through_a_link_to_one_never_replaces_it(tmp_path):
    """The same check refuses a device; the test attacks only what it made itself (a FIFO
    in its own folder), never a real device such as /dev/null."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "q.npz"
    link.symlink_to(fifo)
    for path in (fifo, link):
        with pytest.raises(OSError, match="is a device, FIFO or socket, not a file"):
            atomic_write_bytes(path, b"x")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe", "q.npz"]


def dead_pid() -> int:
    """The id of a process that has ended."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_temporary_files_of_a_killed_save_are_cleaned_up(tmp_path):
    target = tmp_path / "q.npz"
    stale = tmp_path / f".q.npz.{dead_pid()}-abcdef.tmp"
    live = tmp_path / f".q.npz.{os.getppid()}-abcdef.tmp"       # a save still running elsewhere
    other = tmp_path / f".other.npz.{dead_pid()}-abcdef.tmp"     # another target's
    old_style = tmp_path / ".q.npz.k2_8xq1z.tmp"                # mkstemp's name, before pids
    recent_old_style = tmp_path / ".q.npz.a1b2c3d4.tmp"
    for path in (stale, live, other, old_style, recent_old_style):
        path.write_bytes(b"half a file")
    an_hour_ago = time.time() - 2 * 3600
    os.utime(old_style, (an_hour_ago, an_hour_ago))
    atomic_write_bytes(target, b"whole")
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([target.name, live.name, other.name, recent_old_style.name])


def test_a_killed_save_leaves_the_old_file_and_the_next_save_cleans_up(tmp_path):
    target = tmp_path / "q.bin"
    target.write_bytes(b"old")
    # The child hangs where a big file's save spends its time (flushing to disk); we kill it there.
    script = ("import os, time, crawlerlib._files as f\n"
              "os.fsync = lambda fd: time.sleep(600)\n"
              f"f.atomic_write_bytes({str(target)!r}, b'x' * 100_000)\n")
    child = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.monotonic() + 60
    while not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]:
        assert time.monotonic() < deadline and child.poll() is None, "the save never started"
        time.sleep(0.01)
    child.kill()
    child.wait()
    assert target.read_bytes() == b"old"
    assert any(p.name.endswith(".tmp") for p in tmp_path.iterdir())
    atomic_write_bytes(target, b"new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.bin"]


def test_a_failed_write_removes_its_temporary_file(tmp_path, monkeypatch):
    def full_disk(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(_files.os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space"):
        atomic_write_bytes(tmp_path / "a.bin", b"x")
    assert list(tmp_path.iterdir()) == []


def test_concurrent_saves_of_one_target_leave_one_whole_file(tmp_path):
    path = tmp_path / "q.bin"
    payloads = [bytes([i]) * 100_000 for i in range(8)]
    threads = [threading.Thread(target=atomic_write_bytes, args=(path, p)) for p in payloads]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert path.read_bytes() in payloads
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.bin"]
    assert np.frombuffer(path.read_bytes(), np.uint8).std() == 0
