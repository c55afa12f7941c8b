"""Which file ``nxtsim edit`` opens and which it may save over; how a run names its arena."""

from __future__ import annotations

import json

import pygame
import pytest

from nxtsim.arena.model import Arena, shipped_arena_folder
from nxtsim.cli import main
from nxtsim.errors import ArenaError
from nxtsim.ui.editor import Editor, edit_arena
from nxtsim.ui.editor.model import open_for_editing

SIZE = (1200, 760)
THREE_BOXES = """name = "C"
[enclosure]
rectangle = [200, 125]
[[obstacles]]
center = [150, 30]
size = [10, 10]
[[obstacles]]
center = [150, 60]
size = [10, 10]
[[obstacles]]
center = [150, 90]
size = [10, 10]
[start]
x = 40
y = 40
"""


def ctrl_s() -> pygame.event.Event:
    return pygame.event.Event(pygame.KEYDOWN, key=pygame.K_s, mod=pygame.KMOD_CTRL, unicode="s")


def test_edit_c_opens_an_existing_c_toml_as_itself_and_saves_it_back(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "C.toml").write_text(THREE_BOXES)
    arena, opened, target = open_for_editing("C")
    assert len(arena.obstacles) == 3  # the file, not built-in C (which has 2)
    assert opened is not None and opened.name == "C.toml" and target.name == "C.toml"
    ed = Editor(arena, pygame.Surface(SIZE), path=target, opened=opened)
    ed.render()
    ed.handle_event(ctrl_s())
    assert ed.message == "saved C.toml"
    assert len(Arena.load("./C.toml").obstacles) == 3
    # without the file, C is the built-in, saved as a copy here
    (tmp_path / "C.toml").unlink()
    arena, opened, target = open_for_editing("C")
    assert opened is None and arena.is_builtin and target.name == "C.toml"


def test_saving_over_another_existing_file_needs_force(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text(THREE_BOXES)
    (tmp_path / "other.toml").write_text(THREE_BOXES.replace("[150, 90]", "[150, 100]"))
    before = (tmp_path / "other.toml").read_bytes()
    with pytest.raises(ArenaError, match="other.toml exists and is not the file being edited"):
        edit_arena("mine.toml", out="other.toml")  # refused before any window opens
    with pytest.raises(ArenaError, match="--force"):
        edit_arena("B", out="other.toml")
    # the editor itself refuses too (the file appeared after it opened)
    arena, opened, _ = open_for_editing("mine.toml")
    ed = Editor(arena, pygame.Surface(SIZE), path=tmp_path / "other.toml", opened=opened)
    ed.handle_event(ctrl_s())
    assert ed.message.startswith("not saved:") and "--force" in ed.message
    assert (tmp_path / "other.toml").read_bytes() == before
    forced = Editor(arena, pygame.Surface(SIZE), path="other.toml", opened=opened, force=True)
    forced.handle_event(ctrl_s())
    assert forced.message == "saved other.toml"
    assert Arena.load("other.toml") == arena
    # the command line says so in one line, status 2
    assert main(["edit", "mine.toml", "--out", "other.toml"]) == 2


def test_a_shipped_arena_is_never_overwritten(tmp_path, monkeypatch, capsys):
    shipped = shipped_arena_folder()
    before = (shipped / "B.toml").read_bytes()
    with pytest.raises(ArenaError, match="shipped with nxtsim.*save a copy"):
        edit_arena(str(shipped / "B.toml"))  # by its path
    with pytest.raises(ArenaError, match="shipped with nxtsim"):
        edit_arena(str(shipped / "B.toml"), force=True)  # not even with --force
    monkeypatch.chdir(shipped)  # from inside the shipped arenas' folder
    with pytest.raises(ArenaError, match="shipped with nxtsim"):
        edit_arena("B")
    arena, opened, target = open_for_editing("B")
    ed = Editor(arena, pygame.Surface(SIZE), path=target, opened=opened, force=True)
    ed.handle_event(ctrl_s())
    assert "shipped with nxtsim" in ed.message
    assert (shipped / "B.toml").read_bytes() == before


def test_a_run_names_a_file_arena_by_its_path(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "C.toml").write_text(THREE_BOXES)
    (tmp_path / "C").write_text(THREE_BOXES)
    assert Arena.load("C").ref == "C"
    assert Arena.load("C.toml").ref == "C.toml"
    assert Arena.load("./C").ref == "./C"  # a path, never the built-in C
    assert Arena.load(Arena.load("./C").ref).source != Arena.load("C").source
    for arena, shown in (("C", "arena C,"), ("C.toml", "arena C.toml,")):
        out = tmp_path / f"run_{arena}"
        code = main(["run", "bumper_demo", "--arena", arena, "--steps", "3", "--no-plots",
                     "--out", str(out)])  # fmt: skip
        assert code == 0
        assert shown in capsys.readouterr().out
        assert json.loads((out / "summary.json").read_text())["arena"] == shown[6:-1]
