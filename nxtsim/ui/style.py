"""The look shared by every window of nxtsim: sizes, colours, text and the key-help box.

Units: pixels. :mod:`nxtsim.ui.drawing` (the world), :mod:`nxtsim.ui.panel` (the side panel) and
the editor draw with these.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

__all__ = [
    "COLORS",
    "SPEEDS",
    "WINDOW_SIZE",
    "PANEL_WIDTH",
    "MARGIN",
    "MAX_FPS",
    "TRAIL_STEPS",
    "draw_text",
    "draw_help",
    "font",
]

WINDOW_SIZE = (1200, 720)  # px, default window
PANEL_WIDTH = 400  # px, the side panel
MARGIN = 18  # px around the arena
MAX_FPS = 30  # frames per second drawn at most
TRAIL_STEPS = 600  # steps kept in the fading trail

#: real-time factors the speed keys step through; math.inf = as fast as it goes
SPEEDS: tuple[float, ...] = (1, 2, 5, 10, 25, 100, math.inf)

COLORS: dict[str, tuple[int, int, int]] = {
    "background": (28, 30, 36),
    "outside": (58, 60, 68),
    "floor": (238, 234, 224),
    "grid": (222, 216, 204),
    "enclosure": (30, 30, 36),
    "wall": (40, 40, 48),
    "obstacle": (128, 100, 74),
    "obstacle_edge": (70, 52, 36),
    "chassis": (72, 122, 206),  # used by nothing else: the tests find the robot by it
    "brick": (214, 218, 226),
    "wheel": (18, 18, 18),
    "caster": (120, 120, 124),
    "bumper_off": (96, 96, 100),
    "bumper_lit": (255, 64, 32),  # a pressed bumper plate
    "sonar": (46, 160, 92),
    "sonar_far": (140, 180, 150),
    "light": (196, 36, 40),  # the light sensor's housing (its red LED)
    "sound": (150, 110, 40),  # the sound sensor's microphone housing
    "tape": (24, 24, 28),  # a floor marking of reflectance 0; 1 is white
    "trail": (222, 128, 36),
    "text": (232, 232, 236),
    "dim": (150, 152, 160),
    "panel": (38, 40, 48),
    "greedy": (255, 214, 0),  # the greedy action's frame in the Q heat map
    "ok": (90, 200, 110),
    "bad": (230, 90, 80),
    "explore": (255, 150, 60),
    "plot": (110, 170, 255),
}


def font(size: int) -> pygame.font.Font:
    """The default font at ``size`` px (made once)."""
    if not pygame.font.get_init():
        pygame.font.init()
    key = size
    cached = _FONTS.get(key)
    if cached is None:
        cached = _FONTS[key] = pygame.font.Font(None, size)
    return cached


_FONTS: dict[int, pygame.font.Font] = {}


def draw_text(
    surf, text: str, pos, color=None, size: int = 20, anchor: str = "topleft"
) -> pygame.Rect:
    """``text`` at ``pos`` (``anchor`` names the point of its box there); returns the box."""
    img = font(size).render(text, True, color or COLORS["text"])
    r = img.get_rect(**{anchor: pos})
    surf.blit(img, r)
    return r


def draw_help(surf: pygame.Surface, lines: Sequence[tuple[str, str]]) -> None:
    """A box of key help in the middle of ``surf``: (keys, what they do) per line."""
    w, h = 520, 32 + 22 * len(lines)
    box = pygame.Rect(0, 0, w, h)
    box.center = surf.get_rect().center
    layer = pygame.Surface(box.size, pygame.SRCALPHA)
    layer.fill((10, 10, 14, 225))
    surf.blit(layer, box.topleft)
    pygame.draw.rect(surf, COLORS["dim"], box, 1)
    y = box.y + 14
    for key, what in lines:
        draw_text(surf, key, (box.x + 18, y), COLORS["greedy"], 20)
        draw_text(surf, what, (box.x + 170, y), COLORS["text"], 20)
        y += 22
