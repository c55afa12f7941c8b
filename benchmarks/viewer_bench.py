"""The viewer's cost: learning steps/s of a run watched at full speed vs the same run headless.

Issue 5 asks that the viewer at its top speed keep at least half of the headless learning rate:
rendering skips frames (at most 30 a second) so that the learning never waits for the screen.
Both runs are the same ``nxtsim run`` (wander-1, arena A, fixed point, steps.csv written, no
plots); the viewer draws into a real pygame display surface (the dummy video driver when there is
no display), events pumped and the display flipped each frame, as ``nxtsim view --speed max``.
"""

from __future__ import annotations

import math
import os
import tempfile

__all__ = ["bench_viewer"]


def _headless(opts_kw: dict, out: str) -> float:
    from nxtsim.runner.run import RunOptions, run_controller

    return run_controller(RunOptions(**opts_kw, out=out), plots=False).steps_per_s


def _viewed(opts_kw: dict, out: str) -> tuple[float, int]:
    import pygame

    from nxtsim.controller.registry import load_controller
    from nxtsim.runner.run import RunOptions, run_controller
    from nxtsim.ui.drawing import WINDOW_SIZE
    from nxtsim.ui.viewer import LiveViewer, build_simulation

    opts = RunOptions(**opts_kw, out=out)
    pygame.display.init()
    surface = pygame.display.set_mode(WINDOW_SIZE)
    try:
        sim = build_simulation(opts)
        viewer = LiveViewer(
            sim, load_controller(opts.controller), surface, speed=math.inf, window=True
        )
        result = run_controller(opts, sim=sim, on_step=viewer.on_step, plots=False)
    finally:
        pygame.display.quit()
    return result.steps_per_s, viewer.frames


def bench_viewer(
    controller: str = "wander-1", arena: str = "A", steps: int = 6000, repeats: int = 2
) -> dict:
    """``viewer_steps_per_s``, ``viewer_headless_steps_per_s`` and their ratio (target >= 0.5).

    Headless and viewed runs alternate ``repeats`` times; the best of each is kept.
    """
    if not any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER")):
        os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    kw = dict(controller=controller, arena=arena, steps=steps, seed=0, checkpoint_every=0)
    headless, viewed, frames = 0.0, 0.0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            headless = max(headless, _headless(kw, f"{tmp}/h{i}"))
            v, f = _viewed(kw, f"{tmp}/v{i}")
            if v > viewed:
                viewed, frames = v, f
    return {
        "viewer_steps_per_s": viewed,
        "viewer_headless_steps_per_s": headless,
        "viewer_over_headless": viewed / headless if headless else 0.0,
        "viewer_frames": frames,
        "viewer_video_driver": os.environ.get("SDL_VIDEODRIVER", "default"),
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(bench_viewer(), indent=1))
