"""``nxtsim view PROG.rxe``: the brick program running, the arena on the left, the LCD on the right.

Keys: left/right arrows and Enter are the NXT's buttons, Backspace the exit button (it ends the
program, as on the brick); + and - change the speed; Esc or q closes the window. With
``--no-window`` nothing is shown (``--record FILE.png`` still saves the last frame).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from nxtsim.errors import DisplayError, ProgramError

__all__ = ["view_program"]

FRAME_MS = 33  # wall ms per frame (30 frames per second)
LCD_SCALE = 4  # screen pixels per LCD pixel
TRAIL_POINTS = 3000  # poses kept for the trail
SPEED_STEP = 2.0  # factor of one + or - key press
MAX_CHUNK_MS = 2000  # brick ms run per frame at most ("max" speed)
VIEW_TIME_LIMIT_S = 60.0  # brick seconds a view runs when no limits are given


def _keymap(pygame) -> dict:
    return {pygame.K_LEFT: "left", pygame.K_RIGHT: "right", pygame.K_RETURN: "enter",
            pygame.K_KP_ENTER: "enter", pygame.K_BACKSPACE: "exit"}  # fmt: skip


def view_program(
    program: str | Path,
    arena="A",
    seed: int = 0,
    speed: float = 1.0,
    size: tuple[int, int] = (1200, 720),
    window: bool = True,
    record: str | None = None,
    robot=None,
    out: str | Path | None = None,
    limits=None,
    instructions_per_s: float | None = None,
    inputs=None,
):
    """Run ``program`` live; returns (the run's :class:`~nxtsim.runner.vm_run.ProgramRun`,
    frames drawn).

    The run is the one ``nxtsim run`` makes (``out``: its folder, with the program's own files
    in ``brick/``; None writes nothing), within the same ``limits``
    (:class:`~nxtsim.runner.vm_run.Limits`; default 60 s of brick time) and with the same
    ``inputs`` (:class:`~nxtsim.runner.vm_inputs.BrickInputs`: buttons, files, messages, trace).
    One loop does a frame: keys to buttons, a chunk of brick time, the arena, the LCD, the text.
    SIGTERM and Ctrl-C end the program and keep the folder, as closing the window does.
    """
    import os

    if not window:
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    import pygame

    from nxtsim.runner.vm_run import BrickInputs, Limits, ProgramSession
    from nxtsim.vm.machine import INSTRUCTIONS_PER_S

    session = ProgramSession(program, arena=arena, seed=seed, out=out,
                             inputs=inputs or BrickInputs(),
                             instructions_per_s=instructions_per_s or INSTRUCTIONS_PER_S,
                             robot=robot, limits=limits or Limits(VIEW_TIME_LIMIT_S))  # fmt: skip
    pygame.display.init()
    pygame.font.init()
    try:
        screen = pygame.display.set_mode(size) if window else pygame.Surface(size)
    except pygame.error as exc:
        session.finish("closed", plots=False)
        raise DisplayError(
            f"no display for the window ({exc}): use --no-window --record FILE.png to run headless"
        ) from None
    frame = _Frame(pygame, screen, session, Path(program).name, size)
    reason, error, frames = _play(pygame, window, session, frame, speed)
    result = session.finish(reason, error, plots=False)
    if record:
        pygame.image.save(screen, record)
    pygame.quit()
    return result, frames


def _play(pygame, window: bool, session, frame, speed: float) -> tuple[str | None, str | None, int]:
    """The frame loop until the program ends, a limit, the window or a signal stops it:
    (reason, firmware error or None, frames drawn)."""
    from nxtsim.runner.loop import StopOnSignal

    frames, reason, error = 0, None, None
    try:
        with StopOnSignal() as stop:
            while reason is None:
                t0 = time.perf_counter()
                reason, speed = _keys(pygame, window, session, speed)
                if reason is None and stop.reason is not None:
                    reason = f"interrupted-{stop.reason}"
                if reason is not None:
                    break
                chunk = MAX_CHUNK_MS if math.isinf(speed) else max(1, int(FRAME_MS * speed))
                try:
                    reason = session.advance(chunk)
                except ProgramError as exc:
                    reason, error = "error", str(exc)
                frame.draw(speed, error or (reason or "running"))
                frames += 1
                if window:
                    pygame.display.flip()
                    time.sleep(max(0.0, FRAME_MS / 1000 - (time.perf_counter() - t0)))
    except KeyboardInterrupt:
        reason = "interrupted"
    return reason, error, frames


def _keys(pygame, window: bool, session, speed: float) -> tuple[str | None, float]:
    """The window's events: ("closed" or None, the speed after + and -); buttons to the script."""
    keys = _keymap(pygame)
    for ev in pygame.event.get() if window else []:
        if ev.type == pygame.QUIT or (
            ev.type == pygame.KEYDOWN and ev.key in (pygame.K_ESCAPE, pygame.K_q)
        ):
            return "closed", speed
        if ev.type == pygame.KEYDOWN and ev.key in keys:
            session.script.press(keys[ev.key], session.vm.tick)
        elif ev.type == pygame.KEYDOWN and ev.unicode in "+-":
            speed = speed * SPEED_STEP if ev.unicode == "+" else speed / SPEED_STEP
    return None, speed


class _Frame:
    """Draws one frame: the arena with the robot and its trail, the LCD, the status lines."""

    def __init__(self, pygame, screen, session, name: str, size: tuple[int, int]):
        from nxtsim.ui.drawing import Transform

        self.pygame, self.screen, self.session, self.name = pygame, screen, session, name
        self.lcd_w, self.lcd_h = 100 * LCD_SCALE, 64 * LCD_SCALE
        arena_rect = pygame.Rect(0, 0, size[0] - self.lcd_w - 40, size[1])
        self.tf = Transform(session.sim.arena.bounds, arena_rect)
        self.font = pygame.font.Font(None, 24)
        self.lcd_pos = (size[0] - self.lcd_w - 20, 40)
        self.trail: list[tuple[float, float]] = []

    def draw(self, speed: float, status: str) -> None:
        from nxtsim.ui.drawing import COLORS, RobotState, draw_arena, draw_robot, draw_trail

        pygame, screen, sim, vm = self.pygame, self.screen, self.session.sim, self.session.vm
        self.trail.append(sim.robot_pose()[:2])
        del self.trail[:-TRAIL_POINTS]
        screen.fill(COLORS["outside"])
        draw_arena(screen, sim.arena, self.tf)
        draw_trail(screen, self.tf, self.trail)
        draw_robot(screen, self.tf, sim.spec, RobotState.from_sim(sim), sim.world.bumper_points,
                   arena=sim.arena)  # fmt: skip
        image = vm.sys.lcd.image(LCD_SCALE).tobytes()
        screen.blit(pygame.image.fromstring(image, (self.lcd_w, self.lcd_h), "RGB"), self.lcd_pos)
        lines = [f"{self.name}   brick time {vm.tick / 1000:7.1f} s",
                 f"{vm.instructions:,} instructions   speed x{speed:g}",
                 "arrows, Enter: NXT buttons   Backspace: exit", status]  # fmt: skip
        warnings = vm.io.all_warnings() + vm.sys.warnings
        if warnings:  # unmodelled or missing hardware: one line, the latest, and how many
            more = f" (+{len(warnings) - 1} more)" if len(warnings) > 1 else ""
            lines.append(f"warning: {warnings[-1][:70]}{more}")
        x, y = self.lcd_pos[0], self.lcd_pos[1] + self.lcd_h + 20
        for k, text in enumerate(lines):
            screen.blit(self.font.render(text, True, COLORS["text"]), (x, y + 26 * k))
