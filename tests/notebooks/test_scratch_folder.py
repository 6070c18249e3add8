"""The lessons' scratch folder: in the temporary folder, one per user."""

from __future__ import annotations

import getpass

import pytest

from crawlerlib.lessons import experiments


@pytest.fixture
def tmp_temp(tmp_path, monkeypatch):
    monkeypatch.setattr("tempfile.gettempdir", lambda: str(tmp_path))
    return tmp_path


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
