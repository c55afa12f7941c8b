"""Recording runs to MP4 and GIF: every frame reaches the file (read back with a real ffmpeg),
GIFs stay small (palette, frame budget, width), and recordings leave out the interactive hints."""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np
import pygame
import pytest
from helpers import cli
from PIL import Image

from nxtsim.runner.run import RunOptions, run_controller
from nxtsim.ui.drawing import COLORS
from nxtsim.ui.recording import FRAME_BUDGET, GIF_COLOURS, Recorder
from nxtsim.ui.watch import view_run


def mp4_frames(path) -> tuple[dict, int]:
    """ffmpeg's own count of the frames in ``path`` (decoded, not from the header)."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    return meta, sum(1 for _ in reader)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "w1"
    run_controller(
        RunOptions(controller="wander-1", arena="A", steps=120, seed=2, out=str(out)), plots=False
    )
    return out


@pytest.mark.slow
def test_view_records_every_frame_into_the_mp4(tmp_path):
    opts = RunOptions(controller="wander-1", arena="B", steps=60, seed=0, out=str(tmp_path / "r"))
    _, viewer = view_run(opts, record=tmp_path / "v.mp4", window=False, record_every=3, plots=False)
    meta, n = mp4_frames(tmp_path / "v.mp4")
    assert n == viewer.recorder.frames == 20
    assert meta["fps"] == 10 and meta["size"] == (960, 576)


@pytest.mark.slow
def test_replay_cli_reports_the_frames_ffmpeg_finds(run_dir, tmp_path):
    out = tmp_path / "r.mp4"
    proc = cli("replay", str(run_dir), "--record", str(out), "--no-window", "--record-every", "4")
    assert proc.returncode == 0, proc.stderr
    _, n = mp4_frames(out)
    assert n == 30 + 1  # rows 0, 4, ..., 116 and the last row
    assert f"recorded: {out} ({n} frames of 120 steps)" in proc.stdout


@pytest.mark.slow
def test_gif_uses_one_small_palette_a_frame_budget_and_the_width_option(run_dir, tmp_path):
    out = tmp_path / "r.gif"
    proc = cli("replay", str(run_dir), "--record", str(out), "--no-window", "--record-width", "320")
    assert proc.returncode == 0, proc.stderr
    gif = Image.open(out)
    assert gif.size[0] == 320
    assert gif.n_frames == 120  # a short run: every row (under the budget of 150 frames)
    rec = Recorder(tmp_path / "x.gif")
    assert rec.default_every(2000) == 2000 // FRAME_BUDGET[".gif"]  # ~150 frames for a long run
    colours = set()
    for i in range(gif.n_frames):
        gif.seek(i)
        colours |= {c for _, c in gif.convert("RGB").getcolors(1 << 16)}
    assert len(colours) <= GIF_COLOURS


def test_recorded_frames_leave_out_the_buttons(tmp_path):
    opts = RunOptions(controller="wander-1", arena="A", steps=10, seed=0, out=str(tmp_path / "r"))
    _, viewer = view_run(opts, record=tmp_path / "last.png", window=False, plots=False)
    box = pygame.Rect(viewer.panel_rect.x + 90, viewer.panel_rect.bottom - 62, 300, 50)

    def orange_in_box(surface) -> int:
        pixels = pygame.surfarray.array3d(surface.subsurface(box))
        return int(np.all(pixels == COLORS["explore"], axis=-1).sum())

    assert orange_in_box(viewer.render(interactive=True)) > 0  # the exploit button
    assert orange_in_box(viewer.render(interactive=False)) == 0
    saved = pygame.image.load(str(tmp_path / "last.png"))
    assert orange_in_box(saved) == 0
