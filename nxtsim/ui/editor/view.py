"""The editor's view: the arena, the selection and the gesture in progress, the side panel.

Draws on any Surface (on-screen or off-screen) with :mod:`nxtsim.ui.drawing`.
"""

from __future__ import annotations

import pygame

from nxtsim.arena.model import Arena
from nxtsim.robot.spec import RobotSpec
from nxtsim.ui.drawing import COLORS, RobotState, draw_arena, draw_help, draw_robot, draw_text
from nxtsim.ui.editor.model import START_PICK_CM
from nxtsim.ui.editor.tools import HANDLE_PX, HELP, TOOL_NAMES, Tool
from nxtsim.ui.style import font

__all__ = ["EditorView", "SIDE_WIDTH", "STATUS_HEIGHT", "bumper_points", "wrap", "fit_text"]

SIDE_WIDTH = 320  # px, the editor's side panel
STATUS_HEIGHT = 30  # px, the status line
WRAP_CHARS = 40  # characters per line of the side panel's error text


class EditorView:
    """The drawing half of the editor (mixed into :class:`nxtsim.ui.editor.Editor`)."""

    def render(self) -> pygame.Surface:
        """Draw the editor on ``self.surface`` and return it."""
        surf, tf = self.surface, self.tf
        surf.fill(COLORS["background"])
        draw_arena(surf, self.arena, tf, grid_cm=self.grid_cm)
        surf.set_clip(self.area)
        s = self.arena.start
        state = RobotState(s.x, s.y, s.heading)
        draw_robot(surf, tf, self.spec, state, bumper_points(self.spec), show_sonar=False)
        self._draw_selection(surf)
        self._draw_gesture(surf)
        surf.set_clip(None)
        self._draw_side(surf)
        self._draw_status(surf)
        if self.show_help:
            draw_help(surf, HELP)
        return surf

    def _draw_selection(self, surf: pygame.Surface) -> None:
        tf = self.tf
        color = COLORS["bad"] if self.live_error else COLORS["greedy"]
        if self.selection is None or not self.selection_exists():
            return
        item = self.selected()
        if item is None:  # the start pose
            s = self.arena.start
            pygame.draw.circle(surf, color, tf.to_screen((s.x, s.y)), tf.px(START_PICK_CM), 3)
            return
        points, closed = item.outline()
        pygame.draw.lines(surf, color, closed, [tf.to_screen(p) for p in points], 3)
        for q in map(tf.to_screen, item.handles()):
            box = (q[0] - HANDLE_PX, q[1] - HANDLE_PX, 2 * HANDLE_PX, 2 * HANDLE_PX)
            pygame.draw.rect(surf, color, box, 2)

    def _draw_gesture(self, surf: pygame.Surface) -> None:
        tf = self.tf
        d = self.drag
        if d is not None and d["mode"] == "draw":
            a, b = tf.to_screen(d["from"]), tf.to_screen(d["to"])
            color = COLORS["bad"] if self.live_error else COLORS["plot"]
            if self.tool == Tool.WALL:
                pygame.draw.line(surf, color, a, b, max(2, int(tf.px(1.0))))
            else:
                r = pygame.Rect(
                    min(a[0], b[0]), min(a[1], b[1]), abs(b[0] - a[0]), abs(b[1] - a[1])
                )
                pygame.draw.rect(surf, color, r, 2)
        if self.clicked:
            pts = [tf.to_screen(p) for p in self.clicked] + [tf.to_screen(self.mouse_world)]
            pygame.draw.lines(surf, COLORS["plot"], False, pts, 2)
            for q in pts[:-1]:
                pygame.draw.circle(surf, COLORS["plot"], q, 4)
        if self.preview_label:
            m = tf.to_screen(self.mouse_world)
            draw_text(surf, self.preview_label, (m[0] + 14, m[1] + 10), COLORS["plot"], 20)

    def _draw_status(self, surf: pygame.Surface) -> None:
        bar = pygame.Rect(0, self.area.bottom, self.area.w, STATUS_HEIGHT)
        pygame.draw.rect(surf, COLORS["panel"], bar)
        mx, my = self.mouse_world
        where = f"({mx:.1f}, {my:.1f}) cm"
        draw_text(surf, where, (bar.x + 8, bar.centery), COLORS["dim"], 18, "midleft")
        color = COLORS["bad"] if self.refused() else COLORS["text"]
        room = bar.right - (bar.x + 130) - 8
        text = fit_text(self.message, room, 18)
        if text != self.message:  # the side panel shows the whole message
            text = fit_text(self.message, room - font(18).size(" (see the panel)")[0], 18)
            text += " (see the panel)"
        draw_text(surf, text, (bar.x + 130, bar.centery), color, 18, "midleft")

    def refused(self) -> bool:
        """True while the last message is a refusal (an edit or a save the loader rejected)."""
        return self.message.startswith(("refused", "not saved"))

    def _draw_side(self, surf: pygame.Surface) -> None:
        r = self.side
        pygame.draw.rect(surf, COLORS["panel"], r)
        x, y = r.x + 12, r.y + 10
        name = self.arena.name + (" *" if self.dirty else "")
        draw_text(surf, f"arena {name}", (x, y), size=24)
        y += 24
        room = r.w - 24
        for line in self.file_lines():
            draw_text(surf, fit_text(line, room, 16, keep_end=True), (x, y), COLORS["dim"], 16)
            y += 16
        y += 2
        w, h = self.arena.size
        draw_text(surf, f"{w:g} x {h:g} cm", (x, y), COLORS["dim"], 18)
        y += 28
        for tool, label in TOOL_NAMES.items():
            color = COLORS["greedy"] if tool == self.tool else COLORS["text"]
            draw_text(surf, label, (x, y), color, 19)
            y += 20
        y += 8
        snap = f"grid {self.grid_cm:g} cm, snap {'on' if self.snap else 'off'}  (g, + -)"
        draw_text(surf, snap, (x, y), COLORS["dim"], 18)
        y += 28
        for line in self.describe_selection():
            draw_text(surf, line, (x, y), COLORS["text"], 18)
            y += 19
        y += 12
        bottom = r.bottom - 32  # above the hint line
        if self.live_error:
            draw_text(surf, "invalid: the loader would refuse it", (x, y), COLORS["bad"], 20)
            y = self._draw_wrapped(surf, self.live_error, (x, y + 20), bottom)
        else:
            draw_text(surf, "valid: the loader accepts it", (x, y), COLORS["ok"], 19)
            y += 20
        if self.refused() and not self.live_error:
            head, _, rest = self.message.partition(": ")
            y += 6
            draw_text(surf, f"{head} (the arena is as before):", (x, y), COLORS["bad"], 19)
            self._draw_wrapped(surf, rest, (x, y + 20), bottom)
        hint = "h: help   ctrl+s: save   t: test drive"
        draw_text(surf, hint, (x, r.bottom - 24), COLORS["dim"], 17)

    def _draw_wrapped(
        self, surf: pygame.Surface, text: str, at: tuple[int, int], bottom: int
    ) -> int:
        """``text`` wrapped to the side panel's width from ``at`` down; returns the next y."""
        x, y = at
        for line in wrap(text, WRAP_CHARS):
            if y + 17 > bottom:
                break
            draw_text(surf, line, (x, y), COLORS["bad"], 17)
            y += 17
        return y

    def file_lines(self) -> list[str]:
        """Which file is being edited and where Ctrl+S saves, for the side panel."""
        if self.opened is not None:
            lines = [f"file {self.opened}"]
        elif self.arena.is_builtin:
            lines = [f"built-in {self.arena.name} (shipped with nxtsim)"]
        else:
            lines = ["a new arena"]
        same = self.opened is not None and self.path is not None and self.path == self.opened
        if not same:
            lines += ["ctrl+s saves to:", f"  {self.path or '(nowhere yet)'}"]
        return lines

    def describe_selection(self) -> list[str]:
        """The side panel's lines about the selection (none without one)."""
        if self.selection is None or not self.selection_exists():
            return []
        kind, i = self.selection
        item = self.selected()
        if item is None:
            s = self.arena.start
            return ["start pose", f"  ({s.x:g}, {s.y:g}) cm, heading {s.heading:g} deg"]
        title = f"{kind}s[{i}]" if kind != "floor" else f"floor[{i}]"
        kind_name = getattr(item, "TYPE", "")
        return [f"{title}: {kind_name}" if kind_name else title, *item.describe()]


_POINTS_CACHE: dict[RobotSpec, list] = {}


def bumper_points(spec: RobotSpec) -> list:
    """The world's bumper outline for ``spec`` (built once from a throwaway world)."""
    if spec not in _POINTS_CACHE:
        from nxtsim.sim.simulation import Simulation

        _POINTS_CACHE[spec] = list(Simulation(Arena.box(100, 100), robot=spec).world.bumper_points)
    return _POINTS_CACHE[spec]


def fit_text(text: str, width_px: int, size: int, keep_end: bool = False) -> str:
    """``text``, cut short with "..." if it is wider than ``width_px`` at font ``size``
    (``keep_end``: cut its beginning instead, as for a long path)."""
    f = font(size)
    if f.size(text)[0] <= width_px:
        return text
    if keep_end:
        while text and f.size("..." + text)[0] > width_px:
            text = text[1:]
        return "..." + text
    while text and f.size(text + "...")[0] > width_px:
        text = text[:-1]
    return text.rstrip() + "..."


def wrap(text: str, width: int) -> list[str]:
    """``text`` in lines of at most ``width`` characters (a longer word is split)."""
    words, lines, line = [], [], ""
    for w in text.split():
        words += [w[i : i + width] for i in range(0, len(w), width)]
    for w in words:
        if len(line) + len(w) + 1 > width and line:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    if line:
        lines.append(line)
    return lines
