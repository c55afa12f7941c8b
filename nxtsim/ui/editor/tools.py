"""The editor's tools: what keys and mouse events do to the edit model.

Tools (keys): ``v`` select/move, ``w`` wall segment, ``p`` polygon, ``b`` box, ``r`` robot start
pose, ``m`` floor marking (black tape along the clicked points; Enter ends it, a click on the
first point closes the loop). Positions snap to the grid (``g`` on/off, ``+``/``-`` its size in
cm). ``,``/``.`` rotate the selection by 15 degrees (with shift: 1), ``[``/``]`` and ``{``/``}``
resize a box (``[``/``]`` a tape's width), arrows move it, Delete removes it; dragging a selected
box's corner resizes it. Ctrl+Z / Ctrl+Y undo and redo, Ctrl+S saves, ``t`` test-drives the
arena with the bumper demo, ``T`` with wander-1 learning, ``h`` shows the keys.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any

import pygame

from nxtsim.arena.floor import TAPE_REFLECTANCE, TAPE_WIDTH_CM, FloorMarking
from nxtsim.arena.model import Pose
from nxtsim.arena.obstacles import Box, PolygonObstacle, Wall
from nxtsim.ui.editor.model import NDIGITS, rounded_cm

__all__ = ["Tool", "ToolEvents", "TOOL_NAMES", "HELP", "ROTATE_STEP_DEG", "CLOSE_PX", "HANDLE_PX"]

ROTATE_STEP_DEG = 15.0
HANDLE_PX = 7  # half-size of a resize handle
CLOSE_PX = 8  # a click this close to the first corner closes a polygon or a tape loop
PICK_PX = 4  # a click this close to a wall or tape picks it


class Tool(IntEnum):
    """The editor's tools (the number keys 1..6 pick them too)."""

    SELECT = 1
    WALL = 2
    POLYGON = 3
    BOX = 4
    START = 5
    MARKING = 6


_TOOL_KEYS = {
    pygame.K_v: Tool.SELECT,
    pygame.K_1: Tool.SELECT,
    pygame.K_w: Tool.WALL,
    pygame.K_2: Tool.WALL,
    pygame.K_p: Tool.POLYGON,
    pygame.K_3: Tool.POLYGON,
    pygame.K_b: Tool.BOX,
    pygame.K_4: Tool.BOX,
    pygame.K_r: Tool.START,
    pygame.K_5: Tool.START,
    pygame.K_m: Tool.MARKING,
    pygame.K_6: Tool.MARKING,
}
TOOL_NAMES = {
    Tool.SELECT: "v  select, move, resize",
    Tool.WALL: "w  wall segment (drag)",
    Tool.POLYGON: "p  polygon (click corners, enter)",
    Tool.BOX: "b  box (drag corner to corner)",
    Tool.START: "r  robot start (click, drag heading)",
    Tool.MARKING: "m  tape on the floor (click, enter)",
}
HELP = [
    ("v w p b r m", "select / wall / polygon / box / start / tape"),
    ("drag", "move the selection; a box's corner: resize"),
    (", .  (shift)", "rotate the selection 15 (1) degrees"),
    ("[ ] { }", "box narrower/wider, lower/taller; tape width"),
    ("arrows", "move the selection one grid step"),
    ("delete", "delete the selection"),
    ("g  + -", "grid snap on/off, grid size"),
    ("ctrl+z  ctrl+y", "undo / redo"),
    ("ctrl+s", "save (refused while invalid)"),
    ("t  /  T", "test-drive: bumper demo / wander-1"),
    ("h", "this help;  esc: quit"),
]
GRID_STEPS_CM = (1.0, 2.5, 5.0, 10.0)  # grid sizes the +/- keys step through
_CLICKED_TOOLS = (Tool.POLYGON, Tool.MARKING)  # tools that collect clicked points


class ToolEvents:
    """The event half of the editor (mixed into :class:`nxtsim.ui.editor.Editor`).

    Uses the edit model's methods (:class:`~nxtsim.ui.editor.model.ArenaEdit`) and the view's
    transform ``tf`` and drawing ``area``; keeps the gesture in progress in ``drag`` (a dict) and
    the points clicked so far in ``clicked``.
    """

    tool: Tool
    drag: dict[str, Any] | None
    clicked: list[tuple[float, float]]
    pending_drive: str | None = None  # a test drive asked for by a key, run by the window loop

    # ------------------------------------------------------------------ dispatch
    def handle_event(self, event) -> None:
        """React to one pygame event (keys, mouse, window close)."""
        t = event.type
        if t == pygame.QUIT:
            self.quit = True
        elif t == pygame.KEYDOWN:
            self._key(event)
        elif t == pygame.MOUSEBUTTONDOWN:
            if event.button == 1:
                self._mouse_down(event.pos)
            elif event.button == 3 and self.tool in _CLICKED_TOOLS:
                self.finish_clicked()
            elif event.button in (4, 5) and self.selection is not None:  # wheel: rotate
                self.rotate_selection(ROTATE_STEP_DEG if event.button == 4 else -ROTATE_STEP_DEG)
        elif t == pygame.MOUSEWHEEL and self.selection is not None:
            self.rotate_selection(ROTATE_STEP_DEG * (1 if event.y > 0 else -1))
        elif t == pygame.MOUSEMOTION:
            self._mouse_move(event.pos)
        elif t == pygame.MOUSEBUTTONUP and event.button == 1:
            self._mouse_up(event.pos)

    # ------------------------------------------------------------------ keys
    def _key(self, event) -> None:
        key, mod, uni = event.key, getattr(event, "mod", 0), getattr(event, "unicode", "")
        ctrl = bool(mod & (pygame.KMOD_CTRL | pygame.KMOD_META))
        shift = bool(mod & pygame.KMOD_SHIFT)
        if self.show_help:
            self.show_help = False
            if key in (pygame.K_ESCAPE, pygame.K_h):
                return
        if ctrl:
            self._ctrl_key(key, shift)
        elif key == pygame.K_ESCAPE:
            self._escape()
        elif key in _TOOL_KEYS and not (key == pygame.K_r and shift):
            self.tool = _TOOL_KEYS[key]
            self.clicked = []
            self.message = TOOL_NAMES[self.tool]
        elif key in (pygame.K_RETURN, pygame.K_KP_ENTER) and self.tool in _CLICKED_TOOLS:
            self.finish_clicked()
        elif key in (pygame.K_DELETE, pygame.K_BACKSPACE):
            self.delete_selection()
        elif not self._edit_key(key, uni, shift):
            self._setting_key(key, uni, shift)

    def _ctrl_key(self, key: int, shift: bool) -> None:
        if key == pygame.K_z and shift:
            self.redo()
        elif key == pygame.K_z:
            self.undo()
        elif key == pygame.K_y:
            self.redo()
        elif key == pygame.K_s:
            self.save()

    def _escape(self) -> None:
        if self.clicked or self.drag:
            self.clicked, self.drag, self.preview_label = [], None, ""
            if self.before is not None:  # a move, resize or start pose dragged half-way
                self.arena, self.before = self.before, None
            self.live_error = None
            self.message = "cancelled"
        elif self.dirty and self.message != "unsaved changes: esc again to quit without saving":
            self.message = "unsaved changes: esc again to quit without saving"
        else:
            self.quit = True

    def _edit_key(self, key: int, uni: str, shift: bool) -> bool:
        """Rotate, resize or move the selection; False if the key does none of these."""
        g = self.grid_cm
        resize = {"[": (-g, 0.0), "]": (g, 0.0), "{": (0.0, -g), "}": (0.0, g)}
        if uni in (",", "<") or key == pygame.K_COMMA:
            self.rotate_selection(1.0 if shift or uni == "<" else ROTATE_STEP_DEG)
        elif uni in (".", ">") or key == pygame.K_PERIOD:
            self.rotate_selection(-1.0 if shift or uni == ">" else -ROTATE_STEP_DEG)
        elif uni in resize:
            self.resize_selection(*resize[uni])
        elif key in (pygame.K_LEFT, pygame.K_RIGHT, pygame.K_UP, pygame.K_DOWN):
            d = g if self.snap else 1.0
            dx = {pygame.K_LEFT: -d, pygame.K_RIGHT: d}.get(key, 0.0)
            dy = {pygame.K_DOWN: -d, pygame.K_UP: d}.get(key, 0.0)
            self.move_selection(dx, dy)
        else:
            return False
        return True

    def _setting_key(self, key: int, uni: str, shift: bool) -> None:
        if key == pygame.K_g:
            self.snap = not self.snap
            self.message = f"grid snap {'on' if self.snap else 'off'} ({self.grid_cm:g} cm)"
        elif uni == "+" or key in (pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS):
            self._grid_step(1)
        elif uni == "-" or key in (pygame.K_MINUS, pygame.K_KP_MINUS):
            self._grid_step(-1)
        elif key == pygame.K_t:
            self.pending_drive = "wander-1" if shift or uni == "T" else "bumper_demo"
        elif key in (pygame.K_h, pygame.K_F1) or uni == "?":
            self.show_help = True

    def _grid_step(self, d: int) -> None:
        steps = list(GRID_STEPS_CM)
        i = min(range(len(steps)), key=lambda k: abs(steps[k] - self.grid_cm))
        self.grid_cm = steps[max(0, min(len(steps) - 1, i + d))]
        self.message = f"grid {self.grid_cm:g} cm"

    # ------------------------------------------------------------------ mouse
    def _corner_handle(self, pos) -> int | None:
        item = self.selected()
        if item is None:
            return None
        for k, c in enumerate(item.handles()):
            q = self.tf.to_screen(c)
            if abs(q[0] - pos[0]) <= HANDLE_PX + 2 and abs(q[1] - pos[1]) <= HANDLE_PX + 2:
                return k
        return None

    def _mouse_down(self, pos) -> None:
        if not self.area.collidepoint(pos):
            return
        raw = self.tf.to_world(pos)
        p = self.snapped(raw)
        self.mouse_world = p
        tool = self.tool
        if tool == Tool.SELECT:
            corner = self._corner_handle(pos)
            if corner is not None:
                self.begin()
                self.drag = {"mode": "resize", "corner": corner}
                return
            self.selection = self.pick(raw, PICK_PX / self.tf.scale + 0.5)
            if self.selection is not None:
                self.begin()
                self.drag = {"mode": "move", "from": raw}
                self.message = f"selected {self.selection[0]} {self.selection[1]}"
        elif tool in (Tool.WALL, Tool.BOX):
            self.drag = {"mode": "draw", "from": p, "to": p}
        elif tool in _CLICKED_TOOLS:
            if len(self.clicked) >= (3 if tool == Tool.POLYGON else 2):
                q0 = self.tf.to_screen(self.clicked[0])
                if math.hypot(q0[0] - pos[0], q0[1] - pos[1]) <= CLOSE_PX:
                    self.finish_clicked(close=True)
                    return
            self.clicked.append(p)
        elif tool == Tool.START:
            self.begin()
            self.arena.start = Pose(p[0], p[1], self.arena.start.heading)
            self.drag = {"mode": "start", "from": p}
            self.validate_live()

    def _mouse_move(self, pos) -> None:
        p = self.snapped(self.tf.to_world(pos))
        self.mouse_world = p
        d = self.drag
        if self.tool in _CLICKED_TOOLS and self.clicked:
            last = self.clicked[-1]
            self.preview_label = f"edge {math.hypot(p[0] - last[0], p[1] - last[1]):.1f} cm"
            pts = [*self.clicked, p]
            if self.tool == Tool.POLYGON and len(pts) >= 3:
                self.validate_with("obstacle", PolygonObstacle(pts))
            elif self.tool == Tool.MARKING:
                self.validate_with("floor", FloorMarking(pts, TAPE_REFLECTANCE, TAPE_WIDTH_CM))
        if d is None:
            return
        mode = d["mode"]
        if mode == "move":  # the displacement snaps to the grid, so things keep their alignment
            kind, i = self.selection
            raw = self.tf.to_world(pos)
            dx, dy = self.snapped((raw[0] - d["from"][0], raw[1] - d["from"][1]))
            self.move_item(kind, i, dx, dy)
            self.validate_live()
            self.preview_label = f"moved {dx:+.1f}, {dy:+.1f} cm"
        elif mode == "resize":
            self._drag_corner(d["corner"], p)
        elif mode == "draw":
            d["to"] = p
            (x0, y0), (x1, y1) = d["from"], p
            if self.tool == Tool.WALL:
                length = math.hypot(x1 - x0, y1 - y0)
                ang = math.degrees(math.atan2(y1 - y0, x1 - x0))
                self.preview_label = f"wall {length:.1f} cm at {ang:.0f} deg"
            else:
                self.preview_label = f"box {abs(x1 - x0):.1f} x {abs(y1 - y0):.1f} cm"
            drawn = self._drawn_item(d["from"], p)
            if isinstance(drawn, str):
                self.live_error = None
            else:
                self.validate_with(*drawn)
        elif mode == "start":
            s = self.arena.start
            if (p[0], p[1]) != (s.x, s.y):
                s.heading = rounded_cm(math.degrees(math.atan2(p[1] - s.y, p[0] - s.x)) % 360.0)
            self.preview_label = f"start ({s.x:g}, {s.y:g}) cm, heading {s.heading:.0f} deg"
            self.validate_live()

    def _drag_corner(self, corner: int, p: tuple[float, float]) -> None:
        """The grabbed corner follows the mouse; the opposite corner stays put."""
        kind, i = self.selection
        reshaped = self.before.obstacles[i].with_corner(corner, p) if kind == "obstacle" else None
        if reshaped is not None:
            self.arena.obstacles[i] = reshaped.rounded(NDIGITS)
            self.preview_label = reshaped.describe()[-1].strip()
        self.validate_live()

    def _mouse_up(self, pos) -> None:
        d = self.drag
        if d is None:
            return
        if d["mode"] != "draw":
            self._mouse_move(pos)  # the drop point counts, even without a motion event before it
        self.drag = None
        self.preview_label = ""
        mode = d["mode"]
        if mode == "move":
            if self.arena == self.before:
                self.before = None
                return
            self.commit(f"moved {self.selection[0]} {self.selection[1]}")
        elif mode == "resize":
            self.commit("resized the box")
        elif mode == "start":
            s = self.arena.start
            self.commit(f"start pose ({s.x:g}, {s.y:g}) cm, heading {s.heading:g} deg")
        elif mode == "draw":
            self._finish_drawn(d["from"], self.snapped(self.tf.to_world(pos)))

    def _drawn_item(
        self, p0: tuple[float, float], p1: tuple[float, float]
    ) -> tuple[str, Any] | str:
        """The wall or box dragged from ``p0`` to ``p1`` as (kind, item), or why there is none."""
        if self.tool == Tool.WALL:
            if p0 == p1:
                return "a wall needs two different end points: drag"
            return "wall", Wall(p0, p1)
        w, h = abs(p1[0] - p0[0]), abs(p1[1] - p0[1])
        if w == 0 or h == 0:
            return "a box needs a width and a height: drag corner to corner"
        center = (rounded_cm((p0[0] + p1[0]) / 2), rounded_cm((p0[1] + p1[1]) / 2))
        return "obstacle", Box(center, (rounded_cm(w), rounded_cm(h)), 0.0)

    def _finish_drawn(self, p0: tuple[float, float], p1: tuple[float, float]) -> None:
        """A wall or a box dragged from ``p0`` to ``p1``."""
        drawn = self._drawn_item(p0, p1)
        self.live_error = None
        if isinstance(drawn, str):
            self.message = drawn
            return
        kind, item = drawn
        what = (
            "added a wall"
            if kind == "wall"
            else f"added a box {item.size[0]:g} x {item.size[1]:g} cm"
        )
        self.add(kind, item, what)

    def finish_clicked(self, close: bool = False) -> None:
        """End the polygon or the tape being clicked (``close``: the tape ends where it began)."""
        pts = list(self.clicked)
        self.clicked = []
        self.preview_label = ""
        self.live_error = None
        if self.tool == Tool.MARKING:
            if len(pts) < 2:
                self.message = "tape needs at least 2 points"
                return
            if close:
                pts.append(pts[0])
            tape = FloorMarking(pts, TAPE_REFLECTANCE, TAPE_WIDTH_CM)
            self.add("floor", tape, f"added tape through {len(pts)} points")
            return
        if len(pts) < 3:
            self.message = "a polygon needs at least 3 corners"
            return
        self.add("obstacle", PolygonObstacle(pts), f"added a polygon of {len(pts)} corners")
