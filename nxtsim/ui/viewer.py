"""The live pygame viewer: watch a run learn, and record it.

:class:`LiveViewer` watches a run of :func:`nxtsim.runner.run.run_controller` through its ``on_step``
hook, with the brick's three buttons (single step, exploit, save and stop), pause, speed from real
time to as fast as it goes (frames are skipped; the learning never waits for the frame rate) and a
key-help overlay. Its handlers take plain pygame events, so tests drive them with synthetic ones
(Minigrid style). :class:`~nxtsim.ui.recording.Recorder` writes ``.png`` (the last frame), ``.gif`` or
``.mp4`` (the run), drawn without the interactive hints. :func:`open_window` raises
:class:`~nxtsim.errors.DisplayError` with what to do instead when there is no display. The
drawing itself is in :mod:`nxtsim.ui.drawing`, the replay in :mod:`nxtsim.ui.replay`, and
``nxtsim view``'s run (options, window, recording, the end held on screen) in
:mod:`nxtsim.ui.watch`.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

from nxtsim.runner.setup import build_simulation
from nxtsim.ui.drawing import (
    COLORS,
    MAX_FPS,
    PANEL_WIDTH,
    SPEEDS,
    TRAIL_STEPS,
    PanelInfo,
    PanelLayout,
    RobotState,
    Transform,
    draw_arena,
    draw_help,
    draw_panel,
    draw_robot,
    draw_text,
    draw_trail,
)
from nxtsim.ui.panel import draw_brick_buttons
from nxtsim.ui.recording import Recorder
from nxtsim.ui.window import no_events, open_window, speed_index

__all__ = ["LiveViewer", "WallClock", "Recorder", "open_window", "build_simulation"]


# ---------------------------------------------------------------------------- live viewing
_LIVE_HELP = [
    ("space", "pause / continue"),
    ("n  or  left", "single step (the brick's left button)"),
    ("e  or  enter", "exploit the current policy on/off (orange)"),
    ("s  or  right", "save and stop (the brick's right button)"),
    ("+ / -", "faster / slower"),
    ("1  /  0", "real time  /  as fast as it goes"),
    ("t", "trail on/off"),
    ("h  or  ?", "this help"),
    ("esc, close", "save and stop"),
]


@dataclass(frozen=True)
class WallClock:
    """The viewer's wall time: ``now()`` in seconds, and ``sleep(seconds)``."""

    now: Callable[[], float] = time.perf_counter
    sleep: Callable[[float], None] = time.sleep


class LiveViewer:
    """Watches a run of ``run_controller`` through its ``on_step`` hook and draws it on ``surface``.

    ``window`` True flips the display after each frame; False renders off-screen (recording, tests).
    ``events`` returns the pending pygame events (default ``pygame.event.get``), so tests feed it
    synthetic ones; ``wall`` is the wall clock (seconds) and its sleep, so tests run it on their own time. Rendering is skipped between frames
    (at most ``max_fps`` a second) and paced to the chosen real-time factor, never the other way
    round: at the top speed the learning runs at nearly its headless rate.
    """

    def __init__(
        self,
        sim,
        controller_cls: type,
        surface: pygame.Surface,
        *,
        speed: float = 10.0,
        window: bool = False,
        recorder: Recorder | None = None,
        record_every: int = 1,
        events: Callable[[], list] | None = None,
        wall: WallClock = WallClock(),
        max_fps: float = MAX_FPS,
        n_steps: int | None = None,
    ):
        pygame.font.init()
        self.sim = sim
        self.cls = controller_cls
        self.surface = surface
        self.window = window
        self.recorder = recorder
        self.record_every = max(1, int(record_every))
        self.events = events or (pygame.event.get if window else no_events)
        self.clock, self.sleep = wall.now, wall.sleep
        self.frame_period = 1.0 / max_fps
        self.n_steps = n_steps or getattr(controller_cls, "N_STEPS", None)
        self.speed_index = speed_index(speed)
        self.paused = False
        self.step_once = False
        self.exploit = False
        self.stop_requested = False
        self.show_help = False
        self.show_trail = True
        self.frames = 0
        self.info: dict[str, Any] = {"step": 0}
        self.hold_text = ""  # what the window says after the run (see hold)
        self.learner = None
        self._saved_exploration = None
        self.trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_STEPS)
        self.reward_blocks: list[float] = []
        self._block = 0.0
        self._body = sim.world.body
        w, h = surface.get_size()
        self.arena_rect = pygame.Rect(0, 0, w - PANEL_WIDTH, h)
        self.panel_rect = pygame.Rect(w - PANEL_WIDTH, 0, PANEL_WIDTH, h)
        self.tf = Transform(sim.arena.bounds, self.arena_rect)
        self._background = pygame.Surface(surface.get_size())
        self._background.fill(COLORS["background"])
        draw_arena(self._background, sim.arena, self.tf)
        self.layout: PanelLayout | None = None
        self._next_frame = 0.0
        self._rt_reset()
        x, y = self._body.position
        self.trail.append((x, y))

    # -------------------------------------------------------------- state
    @property
    def speed(self) -> float:
        """The real-time factor now (math.inf: as fast as it goes)."""
        return SPEEDS[self.speed_index]

    def _rt_reset(self) -> None:
        self._rt_wall = self.clock()
        self._rt_sim_ms = self.sim.time_ms

    def set_exploit(self, on: bool) -> None:
        """Exploit the current policy (no exploration) or go back to the controller's strategy."""
        self.exploit = bool(on)
        learner = self.learner
        if learner is None:
            return
        from nxtsim.learning.qlearning import Greedy

        if on and self._saved_exploration is None:
            self._saved_exploration = learner.exploration
            learner.exploration = Greedy()
        elif not on and self._saved_exploration is not None:
            learner.exploration = self._saved_exploration
            self._saved_exploration = None

    def handle_event(self, event) -> None:
        """React to one pygame event (keys, window close, clicks on the brick's buttons)."""
        if event.type == pygame.QUIT:
            self.stop_requested = True
        elif event.type == pygame.KEYDOWN:
            key, uni = event.key, getattr(event, "unicode", "")
            if self.show_help and key not in (pygame.K_h, pygame.K_F1) and uni != "?":
                self.show_help = False
                if key == pygame.K_ESCAPE:
                    return
            if key == pygame.K_SPACE:
                self.paused = not self.paused
                self._rt_reset()
            elif key in (pygame.K_n, pygame.K_LEFT):
                self.paused = True
                self.step_once = True
            elif key in (pygame.K_e, pygame.K_RETURN, pygame.K_KP_ENTER):
                self.set_exploit(not self.exploit)
            elif key in (pygame.K_s, pygame.K_q, pygame.K_RIGHT, pygame.K_ESCAPE):
                self.stop_requested = True
            elif uni == "+" or key in (
                pygame.K_PLUS,
                pygame.K_EQUALS,
                pygame.K_KP_PLUS,
                pygame.K_UP,
            ):
                self.speed_index = min(self.speed_index + 1, len(SPEEDS) - 1)
                self._rt_reset()
            elif uni == "-" or key in (pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_DOWN):
                self.speed_index = max(self.speed_index - 1, 0)
                self._rt_reset()
            elif key == pygame.K_1:
                self.speed_index = 0
                self._rt_reset()
            elif key == pygame.K_0:
                self.speed_index = len(SPEEDS) - 1
            elif key == pygame.K_t:
                self.show_trail = not self.show_trail
            elif key in (pygame.K_h, pygame.K_F1) or uni == "?":
                self.show_help = not self.show_help

    def pump(self) -> None:
        """Handle every pending event."""
        for event in self.events():
            self.handle_event(event)

    # -------------------------------------------------------------- the run's hook
    def on_step(self, info: dict) -> None:
        """``run_controller``'s ``on_step``: take the step in, draw when a frame is due, obey the keys."""
        from nxtsim.runner.loop import StopRun

        self.info = info
        learner = info.get("learner")
        if learner is not None and learner is not self.learner:
            self.learner = learner
            if self.exploit:
                self.set_exploit(True)
        r = info.get("r")
        if r is not None:
            self._block += r
            if info["step"] % 100 == 0:
                self.reward_blocks.append(self._block)
                self._block = 0.0
        x, y = self._body.position
        self.trail.append((x, y))
        if self.recorder is not None and info["step"] % self.record_every == 0:
            self.recorder.add(self.render(interactive=False))
        now = self.clock()
        speed = self.speed
        if now >= self._next_frame:
            self._frame(now)
        if math.isfinite(speed):  # pace to the real-time factor, drawing while waiting
            target = self._rt_wall + (self.sim.time_ms - self._rt_sim_ms) / 1000.0 / speed
            while not self.stop_requested and not self.paused:
                now = self.clock()
                if now >= target or not math.isfinite(self.speed):
                    break
                self.sleep(min(target - now, self.frame_period))
                if self.clock() >= self._next_frame:
                    self._frame(self.clock())
                if self.speed != speed:
                    break
        if self.step_once:
            self.step_once = False
            self._frame(self.clock())
        while self.paused and not self.step_once and not self.stop_requested:
            self.sleep(self.frame_period)
            self._frame(self.clock())
            if not self.window and not self._has_scripted_events():
                break  # off-screen with nothing left to tell it to continue
        if self.stop_requested:
            self._frame(self.clock())
            raise StopRun("save and stop")

    def _has_scripted_events(self) -> bool:
        return self.events is not no_events

    def _frame(self, now: float) -> None:
        self.pump()
        self.render()
        if self.window:
            pygame.display.flip()
        self.frames += 1
        self._next_frame = now + self.frame_period

    # -------------------------------------------------------------- drawing
    def panel_info(self) -> PanelInfo:
        """The panel's contents now."""
        cls, info, sim = self.cls, self.info, self.sim
        left, right = sim.world.bumpers()
        sonar = sim.world.sonar
        reading = f"{sonar.held} cm" if sonar.last_sample_ms is not None else "-"
        status: list[tuple[str, tuple[int, int, int]]] = []
        speed = self.speed
        status.append(
            ("max speed" if not math.isfinite(speed) else f"{speed:g}x real time", COLORS["dim"])
        )
        if self.paused:
            status.append(("PAUSED", COLORS["greedy"]))
        if self.exploit:
            status.append(("EXPLOIT", COLORS["explore"]))
        learner = info.get("learner") or self.learner
        return PanelInfo(
            title=f"{cls.NAME or cls.__name__}  in  {sim.arena.ref}",
            step=info.get("step", 0),
            n_steps=self.n_steps,
            time_ms=sim.time_ms,
            s=info.get("s"),
            a=info.get("a"),
            sp=info.get("sp"),
            r=info.get("r"),
            alpha=info.get("alpha"),
            strategy=info.get("strategy"),
            q=learner.q if learner is not None else None,
            policy=[int(v) for v in learner.policy] if learner is not None else None,
            expected=getattr(cls, "EXPECTED_POLICY", None),
            state_names=getattr(cls, "STATE_NAMES", ()),
            action_names=getattr(cls, "ACTION_NAMES", ()),
            reward_blocks=self.reward_blocks,
            sensors=f"bumper L {left} R {right}   sonar {reading}",
            status=status,
        )

    def render(self, interactive: bool = True) -> pygame.Surface:
        """Draw the whole view on ``self.surface`` and return it.

        ``interactive`` False leaves out what only a window user can use (the key hints, the
        buttons, the help overlay): the frames of a recording.
        """
        surf = self.surface
        surf.blit(self._background, (0, 0))
        surf.set_clip(self.arena_rect)
        if self.show_trail:
            draw_trail(surf, self.tf, self.trail)
        draw_robot(
            surf,
            self.tf,
            self.sim.spec,
            RobotState.from_sim(self.sim),
            self.sim.world.bumper_points,
            arena=self.sim.arena,
        )
        surf.set_clip(None)
        self.layout = draw_panel(surf, self.panel_rect, self.panel_info())
        if not interactive:
            return surf
        draw_text(
            surf,
            "h: help",
            (self.panel_rect.x + 12, self.panel_rect.bottom - 26),
            COLORS["dim"],
            18,
        )
        draw_brick_buttons(
            surf, pygame.Rect(self.panel_rect.x + 90, self.panel_rect.bottom - 62, 300, 50)
        )
        if self.show_help:
            draw_help(surf, _LIVE_HELP)
        return surf

    def hold(self, stop=None) -> None:
        """After the run: keep showing the last frame until the window is closed.

        The run is saved by then, so the keys that save and stop (s, right, q, esc) close the
        window; the keys that would run on (n, left, space, e, enter) say that the run is over.
        ``stop`` (a :class:`~nxtsim.runner.loop.StopOnSignal`) closes it on SIGTERM or Ctrl-C,
        so that the command still says where the run folder is.
        """
        if not self.window:
            return
        closing = (pygame.K_ESCAPE, pygame.K_q, pygame.K_s, pygame.K_RIGHT)
        running_on = (pygame.K_n, pygame.K_LEFT, pygame.K_SPACE, pygame.K_e, pygame.K_RETURN)
        self.hold_text = "run finished and saved: esc or s to close"
        while stop is None or stop.reason is None:
            for event in self.events():
                if event.type == pygame.QUIT or (
                    event.type == pygame.KEYDOWN and event.key in closing
                ):
                    return
                if event.type == pygame.KEYDOWN and event.key in running_on:
                    steps = self.info.get("step", 0)
                    self.hold_text = (
                        f"the run is over ({steps} steps): no more steps; esc or s to close"
                    )
                elif event.type == pygame.KEYDOWN and event.key in (pygame.K_h, pygame.K_t):
                    self.handle_event(event)
            self.render()
            draw_text(
                self.surface, self.hold_text, (self.arena_rect.x + 10, 8), COLORS["greedy"], 22
            )
            pygame.display.flip()
            self.sleep(0.05)
