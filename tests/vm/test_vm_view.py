"""``nxtsim view PROG.rxe``: the program runs live with its LCD beside the arena (headless here)."""

from pathlib import Path

import pygame
import pytest
from helpers import cli

NXC = Path(__file__).resolve().parents[1] / "nxc"


def test_view_draws_the_lcd_beside_the_arena(tmp_path):
    out = tmp_path / "frame.png"
    r = cli("view", str(NXC / "devices.rxe"), "--no-window", "--record", str(out),
            "--buttons", "3:enter", "--speed", "max", "--size", "1200x720")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "(finished)" in r.stdout
    img = pygame.image.load(str(out))
    assert img.get_size() == (1200, 720)
    lcd_x, lcd_y, scale = 1200 - 400 - 20, 40, 4  # where the viewer puts the 100 x 64 LCD
    dark = (30, 40, 30)
    # the program's last drawing: a line along the LCD's bottom row, and the circle's top
    assert tuple(img.get_at((lcd_x + 50 * scale + 1, lcd_y + 63 * scale + 1)))[:3] == dark
    assert tuple(img.get_at((lcd_x + 50 * scale + 1, lcd_y + 11 * scale + 1)))[:3] == dark
    assert tuple(img.get_at((lcd_x + 50 * scale + 1, lcd_y + 31 * scale + 1)))[:3] != dark


def _text_pixels(img, y0: int, y1: int) -> int:
    lcd_x = 1200 - 400 - 20
    background = tuple(img.get_at((lcd_x - 5, y0)))[:3]
    return sum(
        tuple(img.get_at((x, y)))[:3] != background
        for x in range(lcd_x, 1190, 2)
        for y in range(y0, y1, 2)
    )


@pytest.mark.slow
def test_view_shows_a_warning_line_for_missing_hardware(tmp_path):
    """sensors.rxe sets up S4 (nothing there) and drives OUT_A (no motor): the panel says so."""
    frames = {}
    for prog in ("sensors.rxe", "rotate.rxe"):
        out = tmp_path / f"{prog}.png"
        r = cli("view", str(NXC / prog), "--no-window", "--record", str(out), "--speed", "max",
                "--size", "1200x720")  # fmt: skip
        assert r.returncode == 0, r.stderr
        frames[prog] = pygame.image.load(str(out))
    y = 40 + 64 * 4 + 20 + 26 * 4  # the line under the four status lines
    assert _text_pixels(frames["sensors.rxe"], y, y + 20) > 20
    assert _text_pixels(frames["rotate.rxe"], y, y + 20) == 0
