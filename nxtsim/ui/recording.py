"""Recording the viewers to a file: ``.png`` (the last frame), ``.gif`` or ``.mp4`` (the run).

MP4 frames are piped to ffmpeg through ``imageio-ffmpeg`` (``pip install 'nxtsim[record]'``), one
frame per :meth:`Recorder.add`. GIFs are written with Pillow (installed with matplotlib) and kept
small: frames scaled to ``width`` px (480 by default), one shared 64-colour palette without
dithering, so that Pillow stores only the part of each frame that changed, and fewer frames
(about 150 for a whole run, see :meth:`Recorder.default_every`).

Every file is written whole or not at all (:mod:`nxtsim.atomic`): PNG and GIF are encoded in
memory and written at once, ffmpeg writes an MP4 to a temporary file renamed over the old one
when it is finished; a write that fails leaves an older file of that name intact.
"""

from __future__ import annotations

import io
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import pygame

from nxtsim.atomic import check_output_file, replaced, write_atomic
from nxtsim.errors import DisplayError

__all__ = ["Recorder", "DEFAULT_WIDTH", "FRAME_BUDGET"]

DEFAULT_WIDTH = {".gif": 480, ".mp4": 960}  # px: frames wider than this are scaled down
FRAME_BUDGET = {".gif": 150, ".mp4": 300}  # frames of a whole run when the caller does not say
GIF_COLOURS = 64  # palette size: the drawings use a few flat colours


class Recorder:
    """Frames of a run to a file: ``.png`` keeps the last frame, ``.gif``/``.mp4`` the run.

    ``fps`` is the playback rate of the file; ``width`` scales wider frames down (px; even for
    MP4, whose encoder needs even sizes). :attr:`frames` counts the frames written.
    """

    def __init__(self, path: str | Path, fps: float = 10.0, width: int | None = None):
        self.path = Path(path)
        self.kind = self.path.suffix.lower()
        self.fps = float(fps)
        self.frames = 0
        self._last: pygame.Surface | None = None
        self._mp4 = None  # the imageio-ffmpeg frame generator
        self._gif: list = []  # Pillow images, palette-quantised
        if self.kind not in (".png", ".gif", ".mp4"):
            raise DisplayError(
                f"--record {path}: unknown file type {self.kind or '(none)'!r}; use .png (last "
                "frame), .gif or .mp4 (the whole run)"
            )
        if not self.path.parent.exists():
            raise DisplayError(f"--record {path}: the folder {self.path.parent} does not exist")
        check_output_file(self.path, "--record", error=DisplayError)  # not a folder or device
        self._mp4_file = ExitStack()  # holds the MP4's temporary file until close
        if width is not None and not 16 <= width <= 7680:
            raise DisplayError(f"--record-width {width}: use 16 to 7680 px")
        self.width = width or DEFAULT_WIDTH.get(self.kind, 0)
        if self.kind == ".mp4":
            try:
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise DisplayError(
                    f"--record {path}: recording an .mp4 needs ffmpeg through imageio-ffmpeg: "
                    "pip install 'nxtsim[record]' (or record a .gif, which needs nothing more)"
                ) from None

    def default_every(self, n_steps: int) -> int:
        """Steps between frames so that a run of ``n_steps`` gives about the frame budget."""
        if self.kind == ".png":
            return max(1, n_steps)
        return max(1, n_steps // FRAME_BUDGET[self.kind])

    def add(self, surface: pygame.Surface) -> None:
        """Take one frame."""
        self.frames += 1
        if self.kind == ".png":
            self._last = surface.copy()
            return
        frame = self._scaled(surface)
        w, h = frame.get_size()
        rgb = pygame.image.tobytes(frame, "RGB")
        if self.kind == ".mp4":
            self._mp4_writer((w, h)).send(rgb)
        else:
            self._add_gif(np.frombuffer(rgb, dtype=np.uint8).reshape(h, w, 3))

    def _scaled(self, surface: pygame.Surface) -> pygame.Surface:
        w, h = surface.get_size()
        if w > self.width:
            w, h = self.width, max(2, round(h * self.width / w))
        if self.kind == ".mp4":
            w, h = w // 2 * 2, h // 2 * 2
        if (w, h) == surface.get_size():
            return surface
        return pygame.transform.smoothscale(surface, (w, h))

    def _mp4_writer(self, size: tuple[int, int]):
        if self._mp4 is None:
            import imageio_ffmpeg

            tmp = self._mp4_file.enter_context(replaced(self.path))
            self._mp4 = imageio_ffmpeg.write_frames(
                str(tmp), size, fps=self.fps, macro_block_size=2, quality=6
            )
            self._mp4.send(None)  # start ffmpeg
        return self._mp4

    def _add_gif(self, arr: np.ndarray) -> None:
        from PIL import Image

        image = Image.fromarray(arr, "RGB")
        if not self._gif:
            palette = image.quantize(GIF_COLOURS, dither=Image.Dither.NONE)
            self._gif.append(palette)
        else:
            self._gif.append(image.quantize(palette=self._gif[0], dither=Image.Dither.NONE))

    def close(self, surface: pygame.Surface | None = None) -> Path:
        """Finish the file; ``surface`` is the last frame (taken if no frame was yet)."""
        if surface is not None and (self.kind == ".png" or self.frames == 0):
            self.add(surface)
        if self.kind == ".png" and self._last is not None:
            data = io.BytesIO()
            pygame.image.save(self._last, data, self.path.name)
            write_atomic(self.path, data.getvalue())
        elif self._mp4 is not None:
            with self._mp4_file:  # renamed over the old file once ffmpeg has finished it
                mp4, self._mp4 = self._mp4, None
                mp4.close()
        elif self._gif:
            first, *rest = self._gif
            data = io.BytesIO()
            first.save(
                data,
                format="GIF",
                save_all=True,
                append_images=rest,
                duration=round(1000.0 / self.fps),
                loop=0,
                optimize=False,
            )
            write_atomic(self.path, data.getvalue())
            self._gif = []
        return self.path
