"""The NXT's 100 x 64 monochrome LCD: text, points, lines, circles, rectangles, clear.

Coordinates as on the brick (``c_cmd_drawing.inc``): x to the right, y up from the bottom row
(``TRANSLATE_Y``); text goes on one of eight 8-pixel lines, ``(63 - y) // 8`` from the top, in
6-pixel character cells, clipped at the right edge; the program's first drawing clears the screen.
The glyphs are nxtsim's own 5 x 7 font (:mod:`nxtsim.vm.font`; the brick's own font is LEGO's).
"""

from __future__ import annotations

from pathlib import Path

from nxtsim.vm.font import glyph_columns

__all__ = ["LCD", "WIDTH", "HEIGHT"]

WIDTH, HEIGHT = 100, 64  # pixels
CHAR_W, LINE_H = 6, 8  # pixels per character cell (the brick's font is 6 x 8)
TEXT_LINES = HEIGHT // LINE_H
CLEAR_MASK = 0x0003  # DRAW_OPT_CLEAR_WHOLE_SCREEN | DRAW_OPT_CLEAR_EXCEPT_STATUS_SCREEN
_GLYPHS: dict[int, bytes] = {}


def _glyph(code: int) -> bytes:
    """The 6 column bytes of a printable character (cached)."""
    g = _GLYPHS.get(code)
    if g is None:
        g = _GLYPHS[code] = glyph_columns(chr(code))
    return g


class LCD:
    """A 100 x 64 bitmap with the firmware's drawing operations.

    Laid out as the brick's display buffer: eight text lines of 100 column bytes, bit 0 of a byte
    the line's top row, so a character is one slice of six bytes.
    """

    def __init__(self) -> None:
        self.buf = bytearray(WIDTH * TEXT_LINES)
        self.dirty = False  # has the program drawn yet (the first drawing clears)
        self.updates = 0

    def begin(self, options: int) -> None:
        """Before a drawing: clear if asked to, or if this is the program's first drawing."""
        if not self.dirty:
            self.dirty = True
            options = CLEAR_MASK
        if options & CLEAR_MASK:
            self.clear()
        self.updates += 1

    def clear(self) -> None:
        """Every pixel off."""
        self.buf[:] = bytes(WIDTH * TEXT_LINES)

    def set_pixel(self, x: int, y: int, on: int = 1) -> None:
        """Pixel (x, y) with y up from the bottom; off-screen pixels are ignored."""
        row = HEIGHT - 1 - y
        if 0 <= x < WIDTH and 0 <= row < HEIGHT:
            i, bit = (row >> 3) * WIDTH + x, 1 << (row & 7)
            self.buf[i] = self.buf[i] | bit if on else self.buf[i] & ~bit

    def pixel(self, x: int, y: int) -> int:
        """1 if pixel (x, y) (y up from the bottom) is dark."""
        row = HEIGHT - 1 - y
        if 0 <= x < WIDTH and 0 <= row < HEIGHT:
            return (self.buf[(row >> 3) * WIDTH + x] >> (row & 7)) & 1
        return 0

    def text(self, x: int, y: int, text: bytes) -> None:
        """Draw ``text`` on the line that holds y, from column x."""
        x &= 0xFF
        line = ((HEIGHT - 1 - (y & 0xFF)) & 0xF8) // LINE_H
        if not 0 <= line < TEXT_LINES:
            return
        n = min(len(text), max(0, (WIDTH - 1 - x) // CHAR_W))  # cells that end before the edge
        if n:
            glyphs = _GLYPHS
            cells = b"".join(glyphs.get(c) or _glyph(c) if 32 <= c < 127 else bytes(CHAR_W)
                             for c in text[:n])  # fmt: skip
            start = line * WIDTH + x
            self.buf[start : start + len(cells)] = cells

    def line(self, x0: int, y0: int, x1: int, y1: int) -> None:
        """A straight line (Bresenham) between two points, ends included."""
        dx, dy = abs(x1 - x0), -abs(y1 - y0)
        sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
        err = dx + dy
        for _ in range(WIDTH * HEIGHT):
            self.set_pixel(x0, y0)
            if x0 == x1 and y0 == y1:
                break
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x0 += sx
            if e2 <= dx:
                err += dx
                y0 += sy

    def circle(self, cx: int, cy: int, r: int) -> None:
        """A circle outline of radius r (midpoint algorithm)."""
        x, y, d = 0, r, 1 - r
        while x <= y:
            for px, py in ((x, y), (y, x), (-x, y), (-y, x), (x, -y), (y, -x), (-x, -y), (-y, -x)):
                self.set_pixel(cx + px, cy + py)
            x += 1
            if d < 0:
                d += 2 * x + 1
            else:
                y -= 1
                d += 2 * (x - y) + 1

    def rect(self, x: int, y: int, w: int, h: int) -> None:
        """A rectangle outline from corner (x, y) spanning w x h."""
        x1, y1 = x + w, y + h
        self.line(x, y, x1, y)
        self.line(x1, y, x1, y1)
        self.line(x1, y1, x, y1)
        self.line(x, y1, x, y)

    def rows(self) -> list[str]:
        """The screen as 64 strings of '#' and '.', top row first (for tests and logs)."""
        return [
            "".join("#" if self.pixel(c, HEIGHT - 1 - r) else "." for c in range(WIDTH))
            for r in range(HEIGHT)
        ]

    def image(self, scale: int = 4):
        """A Pillow image of the screen, dark pixels on the LCD's grey-green."""
        from PIL import Image

        im = Image.new("RGB", (WIDTH, HEIGHT), (178, 196, 160))
        px = im.load()
        for r in range(HEIGHT):
            for c in range(WIDTH):
                if self.pixel(c, HEIGHT - 1 - r):
                    px[c, r] = (30, 40, 30)
        return im.resize((WIDTH * scale, HEIGHT * scale), Image.NEAREST)

    def save_png(self, path: str | Path, scale: int = 4) -> None:
        """Save the screen as a PNG (``lcd.png``), whole or not at all."""
        import io

        from nxtsim.atomic import write_atomic

        data = io.BytesIO()
        self.image(scale).save(data, format="PNG")
        write_atomic(path, data.getvalue())
