"""The lessons' scratch folder: in the temporary folder, one per user, private to that user."""

from __future__ import annotations

import getpass

import pytest

from crawlerlib.lessons import experiments


@pytest.fixture
def tmp_temp(tmp_path, monkeypatch):
    monkeypatch.setattr("tempfile.gettempdir", lambda: str(tmp_path))
    experiments.forget_scratch_folders()
    yield tmp_path
    experiments.forget_scratch_folders()


def test_each_user_gets_their_own_folder(tmp_temp, monkeypatch):
    monkeypatch.setattr(getpass, "getuser", lambda: "ada")
    ada = experiments.scratch_folder()
    monkeypatch.setattr(getpass, "getuser", lambda: "bob")
    bob = experiments.scratch_folder()
    assert ada == tmp_temp / "crawlerlib-lessons-ada" and ada.is_dir()
    assert bob == tmp_temp / "crawlerlib-lessons-bob" and bob != ada
    assert experiments.scratch_folder("mine") == tmp_temp / "mine"


@pytest.mark.parametrize("user", [OSError("no login name"), KeyError("uid 1234"), "", "../..", "a b/c"])
def test_a_missing_or_odd_login_name_still_gives_a_safe_folder(tmp_temp, monkeypatch, user):
    def getuser():
        if isinstance(user, Exception):
            raise user
        return user

    monkeypatch.setattr(getpass, "getuser", getuser)
    folder = experiments.scratch_folder()
    assert folder.parent == tmp_temp and folder.is_dir()
    assert folder.name.startswith("crawlerlib-lessons-") and len(folder.name) > len("crawlerlib-lessons-")


# --- a folder someone else could have planted (issue 13, item 1) -----------------------------

posix_only = pytest.mark.skipif(not hasattr(__import__("os"), "getuid"), reason="POSIX owners and modes")


def plant(folder):
    """What another user does: make the folder writable for everyone and leave a file in it."""
    folder.mkdir()
    (folder / "simulation_q.npz").write_bytes(b"someone else's table")
    folder.chmod(0o777)


@posix_only
def test_a_folder_everyone_can_write_is_not_used(tmp_temp, monkeypatch):
    monkeypatch.setattr(getpass, "getuser", lambda: "ada")
    planted = tmp_temp / "crawlerlib-lessons-ada"
    plant(planted)
    with pytest.warns(UserWarning, match="can be written by other users"):
        folder = experiments.scratch_folder()
    assert folder != planted and folder.is_dir()
    assert not (folder / "simulation_q.npz").exists()
    assert folder.stat().st_mode & 0o077 == 0 and folder.stat().st_uid == __import__("os").getuid()
    assert experiments.scratch_folder() == folder   # the same safe folder for the rest of the session


@posix_only
def test_a_folder_owned_by_someone_else_is_not_used(tmp_temp, monkeypatch):
    import os

    monkeypatch.setattr(getpass, "getuser", lambda: "ada")
    theirs = tmp_temp / "crawlerlib-lessons-ada"
    theirs.mkdir(mode=0o700)
    real_uid = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: real_uid + 1)   # as if the folder were another user's
    with pytest.warns(UserWarning, match="belongs to another user"):
        folder = experiments.scratch_folder()
    assert folder != theirs and folder.is_dir()


@posix_only
def test_a_symlink_is_not_followed(tmp_temp, monkeypatch):
    monkeypatch.setattr(getpass, "getuser", lambda: "ada")
    elsewhere = tmp_temp / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    (tmp_temp / "crawlerlib-lessons-ada").symlink_to(elsewhere)
    with pytest.warns(UserWarning, match="symbolic link"):
        folder = experiments.scratch_folder()
    assert folder.resolve() != elsewhere.resolve() and not folder.is_symlink()


@posix_only
def test_the_users_own_private_folder_is_reused(tmp_temp, monkeypatch):
    monkeypatch.setattr(getpass, "getuser", lambda: "ada")
    first = experiments.scratch_folder()
    (first / "grass_q.npz").write_bytes(b"mine")
    experiments.forget_scratch_folders()
    again = experiments.scratch_folder()
    assert again == first == tmp_temp / "crawlerlib-lessons-ada"
    assert (again / "grass_q.npz").read_bytes() == b"mine"
    assert first.stat().st_mode & 0o777 == 0o700


@pytest.mark.parametrize("name", ["", "../x", "a/b", 3])
def test_a_name_that_is_not_a_plain_folder_name_is_refused(tmp_temp, name):
    with pytest.raises(ValueError, match="name must be a plain folder name"):
        experiments.scratch_folder(name)
