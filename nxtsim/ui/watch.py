"""Watch a run (``nxtsim view``'s front end): a controller run as ``nxtsim run`` runs it, with a
:class:`~nxtsim.ui.viewer.LiveViewer` on its ``on_step`` hook.

:func:`view_run` refuses what it cannot draw (a real brick's run), opens the window, or draws
off-screen when nobody is watching (recording without a display), records the run when asked,
and keeps the last frame on screen until the window is closed.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

from nxtsim.errors import RunError
from nxtsim.runner.setup import build_simulation
from nxtsim.ui.drawing import WINDOW_SIZE
from nxtsim.ui.recording import Recorder
from nxtsim.ui.viewer import LiveViewer
from nxtsim.ui.window import display_available, open_window

__all__ = ["view_run"]


def view_run(
    opts,
    *,
    speed: float = 10.0,
    record: str | Path | None = None,
    record_width: int | None = None,
    record_every: int | None = None,
    window: bool | None = None,
    size: tuple[int, int] = WINDOW_SIZE,
    hold: bool = True,
    plots: bool = True,
    resume: str | Path | None = None,
):
    """Run ``opts`` as ``nxtsim run`` does, watched; returns ``(RunResult, LiveViewer)``.

    ``window`` None opens a window unless only recording was asked for without a display; with
    ``window=False`` everything is drawn off-screen (``record`` then keeps the pictures).
    """
    from nxtsim.controller.registry import load_controller
    from nxtsim.runner.run import resume_options, run_controller

    if resume is not None:
        opts = resume_options(resume)
    _refuse_a_real_brick(opts)
    cls = load_controller(opts.controller)
    recorder = Recorder(record, width=record_width) if record else None
    if window is None:
        window = not (recorder is not None and not display_available())
    if not window:
        speed = math.inf  # nobody is watching: no pacing
    pygame.font.init()
    surface = open_window(size, f"nxtsim view: {cls.NAME}") if window else pygame.Surface(size)
    n_steps = opts.steps if opts.steps is not None else cls.N_STEPS
    if record_every is None:
        record_every = recorder.default_every(n_steps) if recorder is not None else n_steps
    sim = build_simulation(opts)
    viewer = LiveViewer(
        sim,
        cls,
        surface,
        speed=speed,
        window=window,
        recorder=recorder,
        record_every=record_every,
        n_steps=n_steps,
    )
    try:
        run_opts = None if resume is not None else opts
        result = run_controller(
            run_opts, resume=resume, sim=sim, on_step=viewer.on_step, plots=plots
        )
        _finish(viewer, recorder, hold=hold and result.status == "complete")
    finally:
        if window:
            pygame.display.quit()
    return result, viewer


def _refuse_a_real_brick(opts) -> None:
    if opts.brick != "sim":
        raise RunError(
            "nxtsim view draws the simulation: --brick must be sim; watch a real brick's run "
            "afterwards with nxtsim replay RUN_DIR"
        )


def _finish(viewer: LiveViewer, recorder: Recorder | None, *, hold: bool) -> None:
    """After the run: close the recording on the last frame, draw it, hold it until closed."""
    if recorder is not None:
        recorder.close(viewer.render(interactive=False))
    viewer.render()
    if hold:
        from nxtsim.runner.loop import StopOnSignal

        with StopOnSignal() as stop:  # killed while showing the end: still say where it is
            viewer.hold(stop)
