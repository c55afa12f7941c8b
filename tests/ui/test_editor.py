"""The arena editor driven by synthetic pygame events (SDL_VIDEODRIVER=dummy, off-screen)."""

from __future__ import annotations

import copy
import os
from pathlib import Path

import pygame
import pytest

from nxtsim.arena.model import Arena, Box, PolygonObstacle, Pose, Wall
from nxtsim.errors import ArenaError
from nxtsim.ui.drawing import COLORS
from nxtsim.ui.editor import Editor, Tool

SIZE = (1200, 760)
SHOTS = Path(os.environ["NXTSIM_SHOTS"]) if os.environ.get("NXTSIM_SHOTS") else None
COLORS_BAD = tuple(COLORS["bad"][:3])


def key(k, uni="", mod=0):
    return pygame.event.Event(pygame.KEYDOWN, key=k, mod=mod, unicode=uni)


class Mouse:
    """Drags and clicks at world points (cm) on an editor."""

    def __init__(self, editor):
        self.ed = editor

    def at(self, p):
        x, y = self.ed.tf.to_screen(p)
        return (int(round(x)), int(round(y)))

    def drag(self, p0, p1, steps=4):
        ed = self.ed
        ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=self.at(p0)))
        for k in range(1, steps + 1):
            q = (p0[0] + (p1[0] - p0[0]) * k / steps, p0[1] + (p1[1] - p0[1]) * k / steps)
            ed.handle_event(
                pygame.event.Event(
                    pygame.MOUSEMOTION, pos=self.at(q), rel=(0, 0), buttons=(1, 0, 0)
                )
            )
        ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=self.at(p1)))

    def click(self, p):
        self.drag(p, p, steps=1)


@pytest.fixture
def editor(tmp_path):
    ed = Editor(Arena.load("A"), pygame.Surface(SIZE), path=tmp_path / "A.toml")
    ed.render()
    return ed


def test_box_move_undo_redo_save_load_equal(editor, tmp_path):
    m = Mouse(editor)
    editor.handle_event(key(pygame.K_b, "b"))
    assert editor.tool == Tool.BOX
    m.drag((5.2, 49.9), (19.8, 62.1))  # snapped to the 5 cm grid
    assert editor.arena.obstacles == [Box((12.5, 55.0), (15.0, 10.0), 0.0)]
    editor.handle_event(key(pygame.K_v, "v"))
    m.drag((12.5, 55.0), (52.5, 55.0))
    assert editor.arena.obstacles[0].center == (52.5, 55.0)
    editor.render()
    editor.handle_event(key(pygame.K_z, "z", pygame.KMOD_CTRL))
    assert editor.arena.obstacles[0].center == (12.5, 55.0)
    editor.handle_event(key(pygame.K_y, "y", pygame.KMOD_CTRL))
    assert editor.arena.obstacles[0].center == (52.5, 55.0)
    editor.handle_event(key(pygame.K_s, "s", pygame.KMOD_CTRL))
    assert editor.message.startswith("saved") and not editor.dirty
    loaded = Arena.load(tmp_path / "A.toml")
    assert loaded == editor.arena
    loaded.save(tmp_path / "again.toml")
    assert Arena.load(tmp_path / "again.toml") == loaded
    assert (tmp_path / "again.toml").read_text() == (tmp_path / "A.toml").read_text()
    editor.render()


def test_invalid_edit_refused_with_the_loaders_message(editor, tmp_path):
    m = Mouse(editor)
    editor.handle_event(key(pygame.K_b, "b"))
    m.drag((5, 50), (20, 60))
    good = copy.deepcopy(editor.arena)
    editor.handle_event(key(pygame.K_v, "v"))
    # drag the box half out of the enclosure: refused
    expected = copy.deepcopy(good)
    expected.obstacles[0] = Box((67.5, 55.0), (15.0, 10.0), 0.0)
    with pytest.raises(ArenaError) as exc:
        expected.validate()
    assert "outside the enclosure" in str(exc.value)
    m.drag((12.5, 55), (67.5, 55))
    assert editor.arena == good
    assert editor.message == f"refused: {exc.value}"
    # a box on the robot's start pose: refused with the loader's words
    editor.handle_event(key(pygame.K_b, "b"))
    m.drag((30, 30), (40, 40))
    assert editor.arena == good and "would overlap obstacles[1]" in editor.message
    # while dragging, the live check shows the message; a valid drop clears it
    editor.handle_event(key(pygame.K_v, "v"))
    ed = editor
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=m.at((12.5, 55))))
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((67.5, 55)), rel=(0, 0), buttons=(1, 0, 0))
    )
    assert ed.live_error and "outside the enclosure" in ed.live_error
    ed.render()
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=m.at((12.5, 60))))
    assert ed.live_error is None and ed.arena.obstacles[0].center == (12.5, 60.0)


def test_save_never_writes_an_invalid_arena_over_a_file(editor, tmp_path):
    assert editor.save()
    before = (tmp_path / "A.toml").read_bytes()
    editor.arena.obstacles.append(Box((35.0, 35.0), (10.0, 10.0), 0.0))  # on the start pose
    assert not editor.save()
    assert (
        editor.message.startswith("not saved:") and "would overlap obstacles[0]" in editor.message
    )
    assert (tmp_path / "A.toml").read_bytes() == before


def test_walls_polygons_start_pose_and_dimensions(editor):
    m = Mouse(editor)
    editor.handle_event(key(pygame.K_w, "w"))
    ed = editor
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=m.at((10, 60))))
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((30, 60)), rel=(0, 0), buttons=(1, 0, 0))
    )
    assert ed.preview_label == "wall 20.0 cm at 0 deg"
    ed.render()
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=m.at((30, 60))))
    assert ed.arena.walls == [Wall((10.0, 60.0), (30.0, 60.0), 1.0)]
    ed.handle_event(key(pygame.K_p, "p"))
    for p in [(50, 5), (65, 5), (60, 15)]:
        m.click(p)
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((55, 20)), rel=(0, 0), buttons=(0, 0, 0))
    )
    assert ed.preview_label.startswith("edge ")
    ed.render()
    ed.handle_event(key(pygame.K_RETURN, "\r"))
    assert ed.arena.obstacles == [PolygonObstacle([(50.0, 5.0), (65.0, 5.0), (60.0, 15.0)])]
    ed.handle_event(key(pygame.K_r, "r"))
    m.drag((40, 35), (50, 35))
    assert ed.arena.start == Pose(40.0, 35.0, 0.0)
    ed.handle_event(key(pygame.K_g, "g"))  # snap off
    assert ed.snapped((12.34, 5.0)) == (12.34, 5.0)
    ed.handle_event(key(pygame.K_g, "g"))
    ed.handle_event(key(pygame.K_MINUS, "-"))
    assert ed.grid_cm == 2.5 and ed.snapped((12.34, 5.0)) == (12.5, 5.0)
    ed.render()
    if SHOTS:
        ed.handle_event(key(pygame.K_b, "b"))
        ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=m.at((10, 10))))
        ed.handle_event(
            pygame.event.Event(
                pygame.MOUSEMOTION, pos=m.at((25, 20)), rel=(0, 0), buttons=(1, 0, 0)
            )
        )
        pygame.image.save(ed.render(), str(SHOTS / "editor.png"))


def test_select_rotate_resize_delete(editor):
    m = Mouse(editor)
    editor.handle_event(key(pygame.K_b, "b"))
    m.drag((10, 50), (30, 60))
    ed = editor
    assert ed.selection == ("obstacle", 0)
    ed.handle_event(key(pygame.K_COMMA, ","))
    assert ed.arena.obstacles[0].angle == 15.0
    ed.handle_event(key(pygame.K_PERIOD, "."))
    assert ed.arena.obstacles[0].angle == 0.0
    ed.handle_event(key(pygame.K_RIGHTBRACKET, "]"))
    assert ed.arena.obstacles[0].size == (25.0, 10.0)
    ed.handle_event(key(pygame.K_LEFTBRACKET, "["))
    ed.handle_event(key(pygame.K_v, "v"))
    ed.render()
    # drag the top-right corner handle from (30, 60) to (35, 65): the opposite corner stays
    m.drag((30, 60), (35, 65))
    box = ed.arena.obstacles[0]
    assert box.size == (25.0, 15.0) and box.center == (22.5, 57.5)
    ed.handle_event(key(pygame.K_UP))
    assert ed.arena.obstacles[0].center == (22.5, 62.5)
    ed.handle_event(key(pygame.K_DELETE))
    assert ed.arena.obstacles == []
    ed.handle_event(key(pygame.K_z, "z", pygame.KMOD_CTRL))
    assert ed.arena.obstacles[0].center == (22.5, 62.5)
    ed.handle_event(key(pygame.K_h, "h"))
    assert ed.show_help
    ed.render()


@pytest.mark.slow
def test_new_arena_and_test_drive(tmp_path):
    ed = Editor(Arena.box(150, 100), pygame.Surface(SIZE), path=tmp_path / "new.toml")
    ed.handle_event(key(pygame.K_b, "b"))
    Mouse(ed).drag((90, 20), (100, 80))
    assert len(ed.arena.obstacles) == 1
    result = ed.test_drive("bumper_demo", steps=30)
    assert result.status == "complete" and result.summary["steps"] == 30
    assert ed.message.startswith("test drive: bumper_demo")
    result = ed.test_drive("wander-1", steps=20)
    assert result.summary["task"] == "wander-1" and not (tmp_path / "new.toml").exists()
    assert ed.save() and Arena.load(tmp_path / "new.toml") == ed.arena


def test_escape_asks_before_dropping_changes(editor):
    Mouse(editor).drag((5, 50), (20, 60)) if editor.handle_event(
        key(pygame.K_b, "b")
    ) is None else None
    editor.handle_event(key(pygame.K_ESCAPE))
    assert not editor.quit and "unsaved" in editor.message
    editor.handle_event(key(pygame.K_ESCAPE))
    assert editor.quit


def test_tape_tool_adds_moves_and_saves_a_floor_marking(editor, tmp_path):
    from nxtsim.arena.floor import TAPE_REFLECTANCE, TAPE_WIDTH_CM
    from nxtsim.ui.drawing import COLORS, marking_color

    m = Mouse(editor)
    ed = editor
    ed.handle_event(key(pygame.K_m, "m"))
    assert ed.tool == Tool.MARKING
    for p in [(10, 10), (60, 10), (60, 20)]:
        m.click(p)
    ed.handle_event(key(pygame.K_RETURN, "\r"))
    (tape,) = ed.arena.floor
    assert tape.points == [(10.0, 10.0), (60.0, 10.0), (60.0, 20.0)]
    assert (tape.width_cm, tape.reflectance) == (TAPE_WIDTH_CM, TAPE_REFLECTANCE)
    assert ed.selection == ("floor", 0)
    surf = ed.render()
    assert tuple(surf.get_at(m.at((35, 10))))[:3] == COLORS["greedy"]  # the selection's outline
    assert tuple(surf.get_at(m.at((35, 10.6))))[:3] == marking_color(TAPE_REFLECTANCE)
    assert tuple(surf.get_at(m.at((35, 12))))[:3] != marking_color(TAPE_REFLECTANCE)
    ed.handle_event(key(pygame.K_RIGHTBRACKET, "]"))  # wider tape
    assert ed.arena.floor[0].width_cm == TAPE_WIDTH_CM + ed.grid_cm
    ed.handle_event(key(pygame.K_z, "z", pygame.KMOD_CTRL))
    ed.handle_event(key(pygame.K_v, "v"))
    m.drag((35, 10), (35, 15))  # pick the tape by its line and drag it up one grid step
    assert ed.arena.floor[0].points[0] == (10.0, 15.0)
    # a loop: clicking the first point again closes it
    ed.handle_event(key(pygame.K_m, "m"))
    for p in [(20, 50), (50, 50), (35, 60), (20, 50)]:
        m.click(p)
    assert ed.arena.floor[1].points[0] == ed.arena.floor[1].points[-1] == (20.0, 50.0)
    assert ed.save() and Arena.load(tmp_path / "A.toml").floor == ed.arena.floor
    ed.selection = ("floor", 1)
    ed.handle_event(key(pygame.K_DELETE))
    assert len(ed.arena.floor) == 1


def test_editor_draws_the_tape_of_arena_d(tmp_path):
    from nxtsim.ui.drawing import marking_color

    ed = Editor(Arena.load("D"), pygame.Surface(SIZE), path=tmp_path / "D.toml")
    surf = ed.render()
    assert tuple(surf.get_at(Mouse(ed).at((75, 20))))[:3] == marking_color(0.05)
    ed.selection = ed.pick((75.0, 20.2), 0.5)
    assert ed.selection == ("floor", 0)
    assert any("tape 2 cm wide" in line for line in ed.describe_selection())


def test_drawing_a_box_onto_the_start_pose_is_invalid_while_dragging_and_refused_in_full(editor):
    """The side panel used to say "valid" while a box being drawn covered the start pose; the
    refusal then showed only in the bottom bar, cut off at 110 characters."""
    from nxtsim.ui.editor.view import wrap

    m = Mouse(editor)
    ed = editor
    ed.handle_event(key(pygame.K_b, "b"))
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=m.at((5, 5))))
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((15, 15)), rel=(0, 0), buttons=(1, 0, 0))
    )
    assert ed.live_error is None  # a 10 x 10 box off the robot: valid so far
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((45, 45)), rel=(0, 0), buttons=(1, 0, 0))
    )
    assert ed.live_error and "would overlap obstacles[0]" in ed.live_error
    assert ed.arena.obstacles == []  # nothing added while drawing
    shot = ed.render()
    if SHOTS:
        pygame.image.save(shot, str(SHOTS / "editor_drawing_invalid.png"))
    side = shot.subsurface(ed.side)
    bad = [y for y in range(side.get_height()) for x in range(0, side.get_width(), 2)
           if tuple(side.get_at((x, y)))[:3] == COLORS_BAD]  # fmt: skip
    assert bad, "the side panel shows the live refusal in red"
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONUP, button=1, pos=m.at((45, 45))))
    assert ed.arena.obstacles == [] and ed.live_error is None
    assert ed.refused() and "would overlap obstacles[0]" in ed.message
    assert len(ed.message) > 110  # longer than the bottom bar showed
    rest = ed.message.partition(": ")[2]
    lines = wrap(rest, 40)
    assert " ".join(lines) == rest  # every word of it, wrapped
    assert 20 * len(lines) < ed.side.h - 400  # and room for it in the panel
    shot = ed.render()
    if SHOTS:
        pygame.image.save(shot, str(SHOTS / "editor_refused.png"))
    # Esc in the middle of a move puts the obstacle back
    ed.handle_event(key(pygame.K_b, "b"))
    m.drag((5, 50), (20, 60))
    ed.handle_event(key(pygame.K_v, "v"))
    ed.handle_event(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=m.at((12.5, 55))))
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((40, 55)), rel=(0, 0), buttons=(1, 0, 0))
    )
    ed.handle_event(key(pygame.K_ESCAPE))
    assert ed.arena.obstacles[0].center == (12.5, 55.0) and ed.live_error is None


def test_a_polygon_being_clicked_is_checked_live(editor):
    m = Mouse(editor)
    ed = editor
    ed.handle_event(key(pygame.K_p, "p"))
    for p in [(5, 50), (20, 50)]:
        m.click(p)
    ed.handle_event(
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((12, 62)), rel=(0, 0), buttons=(0, 0, 0))
    )
    assert ed.live_error is None
    ed.handle_event(  # the third corner on the robot: the loader would refuse it
        pygame.event.Event(pygame.MOUSEMOTION, pos=m.at((35, 35)), rel=(0, 0), buttons=(0, 0, 0))
    )
    assert ed.live_error and "would overlap obstacles[0]" in ed.live_error
    ed.handle_event(key(pygame.K_ESCAPE))
    assert ed.live_error is None and ed.clicked == []
