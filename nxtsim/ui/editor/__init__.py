"""The classroom arena editor: draw, select, move, rotate, resize, delete; undo; validate; save TOML.

An :class:`Editor` holds the arena being edited and reacts to plain pygame events
(:meth:`Editor.handle_event`), so tests drive it with synthetic ones (Minigrid style), and
:meth:`Editor.render` draws on any Surface, on-screen or off-screen. It is three parts:

- :mod:`~nxtsim.ui.editor.model`: the arena, the selection, undo/redo, validation, saving;
- :mod:`~nxtsim.ui.editor.tools`: the tools and what keys and the mouse do (the keys are listed
  there);
- :mod:`~nxtsim.ui.editor.view`: drawing the arena, the selection and the side panel.

This module puts them together, with the test drive and the window loop.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

from nxtsim.arena.model import Arena  # noqa: E402
from nxtsim.errors import ArenaError  # noqa: E402
from nxtsim.robot.spec import RobotSpec  # noqa: E402
from nxtsim.ui.drawing import Transform  # noqa: E402
from nxtsim.ui.editor.model import ArenaEdit, open_for_editing, save_problem  # noqa: E402
from nxtsim.ui.editor.tools import GRID_STEPS_CM, Tool, ToolEvents  # noqa: E402
from nxtsim.ui.editor.view import SIDE_WIDTH, STATUS_HEIGHT, EditorView  # noqa: E402
from nxtsim.ui.window import open_window  # noqa: E402

__all__ = ["Tool", "Editor", "edit_arena", "GRID_STEPS_CM", "SIDE_WIDTH"]

FRAME_RATE = 30  # frames per second of the editor's window
VIEW_PAD = 0.04  # the view shows this share of the arena's size around it


class Editor(EditorView, ToolEvents, ArenaEdit):
    """The arena editor on ``surface``; ``path`` is where Ctrl+S saves (None: ``<name>.toml``),
    ``opened`` the file the arena was read from (saving over another existing file needs
    ``force``)."""

    def __init__(
        self,
        arena: Arena,
        surface: pygame.Surface,
        path: str | Path | None = None,
        grid_cm: float = 5.0,
        opened: str | Path | None = None,
        force: bool = False,
    ):
        pygame.font.init()
        ArenaEdit.__init__(self, arena, path, grid_cm, opened=opened, force=force)
        self.surface = surface
        self.tool = Tool.SELECT
        self.preview_label = ""  # dimensions of what is being drawn
        self.show_help = False
        self.quit = False
        self.spec = RobotSpec.from_dict(arena.robot) if arena.robot else RobotSpec()
        self.drag: dict[str, Any] | None = None
        self.clicked: list[tuple[float, float]] = []
        self.mouse_world: tuple[float, float] = (0.0, 0.0)
        w, h = surface.get_size()
        self.area = pygame.Rect(0, 0, w - SIDE_WIDTH, h - STATUS_HEIGHT)
        self.side = pygame.Rect(w - SIDE_WIDTH, 0, SIDE_WIDTH, h)
        x0, y0, x1, y1 = self.arena.bounds
        pad = VIEW_PAD * max(x1 - x0, y1 - y0)
        self.tf = Transform((x0 - pad, y0 - pad, x1 + pad, y1 + pad), self.area)

    def test_drive(
        self,
        controller: str = "bumper_demo",
        steps: int = 400,
        seed: int = 0,
        window: bool = False,
        speed: float = 10.0,
    ):
        """Run ``controller`` on the arena as it is now (no files written); returns the RunResult."""
        from nxtsim.controller.registry import load_controller
        from nxtsim.runner.run import RunOptions, run_controller
        from nxtsim.sim.simulation import Simulation
        from nxtsim.ui.viewer import LiveViewer

        arena = copy.deepcopy(self.arena)
        sim = Simulation(arena, seed=seed)
        cls = load_controller(controller)
        viewer = LiveViewer(sim, cls, self.surface, speed=speed, window=window, n_steps=steps)
        opts = RunOptions(controller=controller, arena=arena.name, steps=steps, seed=seed)
        result = run_controller(
            opts, sim=sim, on_step=viewer.on_step, plots=False, write_files=False
        )
        if window and result.status == "complete":
            viewer.hold()
        self.message = f"test drive: {cls.NAME}, {result.summary['steps']} steps ({result.status})"
        return result

    def run(self) -> None:
        """The interactive loop on a window surface (until quit)."""
        clock = pygame.time.Clock()
        while not self.quit:
            for event in pygame.event.get():
                self.handle_event(event)
            if self.pending_drive:
                controller, self.pending_drive = self.pending_drive, None
                self.test_drive(
                    controller, steps=400 if controller == "bumper_demo" else 2000, window=True
                )
                pygame.event.clear()
            self.render()
            pygame.display.flip()
            clock.tick(FRAME_RATE)


def edit_arena(
    arena: str | Path | None = None,
    *,
    new: tuple[float, float] | None = None,
    out: str | Path | None = None,
    force: bool = False,
    size: tuple[int, int] = (1200, 760),
) -> Editor:
    """``nxtsim edit``: open the editor on a built-in name, an arena file, or a new empty box.

    Refused before a window opens (ArenaError) when Ctrl+S could only save over a shipped arena,
    or, without ``force``, over an existing file other than the one opened
    (:func:`~nxtsim.ui.editor.model.save_problem`).
    """
    the_arena, opened, path = open_for_editing(arena, new, out)
    problem = save_problem(path, opened, force)
    if problem is not None:
        raise ArenaError(f"cannot edit with ctrl+s saving to {path}: {problem}")
    surface = open_window(
        size,
        f"nxtsim edit: {path}",
        advice="no display to open the editor on: edit the arena's TOML file in a text editor "
        "(the format is in the docstring of nxtsim.arena and in arenas/*.toml), or start an X "
        "server (e.g. xvfb-run nxtsim edit ...)",
    )
    try:
        editor = Editor(the_arena, surface, path=path, opened=opened, force=force)
        editor.run()
    finally:
        pygame.display.quit()
    return editor
