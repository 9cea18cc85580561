"""The folder sandbox: names inside the folder only, decks only, sizes within the limit."""

import os

import pytest

from mimic.studio.workspace import Workspace, WorkspaceError, examples_root


@pytest.fixture
def space(tmp_path):
    (tmp_path / "a.deck").write_text("/A\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.csmp").write_text("TITLE B\n")
    (tmp_path / ".git").mkdir()
    (tmp_path / ".git" / "hidden.deck").write_text("")
    (tmp_path / "notes.txt").write_text("")
    return Workspace.open(tmp_path, 1000)


def test_the_folder_lists_its_decks_and_not_hidden_folders(space):
    assert space.decks() == ["a.deck", "sub/b.csmp"]


@pytest.mark.parametrize("name", ["../a.deck", "/etc/passwd.deck", "sub/../../x.deck"])
def test_a_name_leading_out_of_the_folder_is_refused(space, name):
    with pytest.raises(WorkspaceError) as info:
        space.resolve(name)
    assert info.value.status == 403


@pytest.mark.parametrize("name", ["notes.txt", "", "a.deck\x00.txt", "sub\\b.csmp"])
def test_a_name_that_is_not_a_deck_is_refused(space, name):
    with pytest.raises(WorkspaceError) as info:
        space.resolve(name)
    assert info.value.status == 400


def test_a_link_leading_out_of_the_folder_is_neither_listed_nor_read(space, tmp_path_factory):
    outside = tmp_path_factory.mktemp("outside") / "secret.deck"
    outside.write_text("secret")
    os.symlink(outside, space.root / "link.deck")
    assert "link.deck" not in space.decks()
    with pytest.raises(WorkspaceError) as info:
        space.read("link.deck")
    assert info.value.status == 403


def test_a_deck_is_saved_once_then_replaced_only_when_asked(space):
    assert space.save("new.deck", "/NEW\n") == {"name": "new.deck", "bytes": 5}
    with pytest.raises(WorkspaceError) as info:
        space.save("new.deck", "/OTHER\n")
    assert info.value.status == 409
    space.save("new.deck", "/OTHER\n", overwrite=True)
    assert space.read("new.deck")["text"] == "/OTHER\n"


def test_a_deck_over_the_size_limit_is_neither_saved_nor_read(space):
    with pytest.raises(WorkspaceError) as info:
        space.save("big.deck", "*" * 1001)
    assert info.value.status == 413
    (space.root / "big.deck").write_text("*" * 1001)
    with pytest.raises(WorkspaceError) as info:
        space.read("big.deck")
    assert info.value.status == 413


def test_saving_into_a_missing_folder_says_so(space):
    with pytest.raises(WorkspaceError) as info:
        space.save("nowhere/x.deck", "/X\n")
    assert info.value.status == 404


def test_the_examples_are_read_only_copies_of_mimics_decks(space):
    groups = {g["key"]: g["decks"] for g in space.examples()}
    assert "polynomial.deck" in groups["thesis"] and "csmp/lag.csmp" in groups["csmp"]
    assert "examples/spring_mass.deck" in groups["examples"]
    deck = space.read("csmp/lag.csmp", example=True)
    assert deck["name"] == "lag.csmp" and deck["text"] == (examples_root() / "csmp" / "lag.csmp").read_text()
    with pytest.raises(WorkspaceError):
        space.read("../pyproject.toml", example=True)
