"""The run loop: Fig. 1 steps (or reflex steps) one after another, each handed to the sinks.

The loop knows no file: the sinks (steps.csv, checkpoint, progress, and the caller's ``on_step``)
take each step's :class:`StepEvent`. Stopping is part of the API: raise :class:`StopRun` from a
sink or a hook (the viewer's "save and stop", the debugger's "q"), or let :class:`StopOnSignal`
turn Ctrl-C or SIGTERM into a stop at the end of the step (or at once, in the controller's own code).
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nxtsim.learning.step import StepRecord, first_state, learning_step, reflex_step

__all__ = ["StopRun", "StopOnSignal", "StepEvent", "RunLoop"]


class StopRun(Exception):
    """Stops a run at the end of the current step; the run saves everything and can be resumed.

    Raise it from an ``on_step`` hook or a debugger; its message says why (shown to the user)."""


class StopOnSignal:
    """While active, Ctrl-C and SIGTERM stop the run, which then saves everything and says how to
    resume it.

    The first signal asks the loop to stop at the end of the step (a whole step keeps the logs
    consistent), unless the controller's own code is running: a controller method that loops or sleeps may
    never end its step, so there a ``KeyboardInterrupt`` is raised at once and the run stops after
    the last whole step. When the signal arrives inside a pymunk callback, where an exception
    would be swallowed, it is retried every ``RETRY_S`` seconds (a ``SIGALRM`` timer, where the
    system has one) until the controller's code runs or the step ends. A second signal ends at once:
    with ``exit_at_once`` (the command line) the process exits with status 130 whatever the controller
    does with exceptions, the run folder keeping its last checkpoint; otherwise a
    ``KeyboardInterrupt`` is raised where the program is. Off the main thread it does nothing.
    """

    RETRY_S = 0.05

    def __init__(self, controller_source: str | None = None, *, exit_at_once: bool = False,
                 resume_hint: str = ""):  # fmt: skip
        self.reason: str | None = None
        self.exit_at_once, self.resume_hint = exit_at_once, resume_hint
        self._old: dict = {}
        self._alarm_old = None
        path = Path(controller_source) if controller_source else None
        self._controller_file = str(path) if path else None
        self._controller_dir = (
            str(path.parent) + os.sep if path and path.name == "__init__.py" else None
        )
        self._callbacks: tuple[str, ...] = ()

    def _in_controller(self, frame) -> bool:
        """True when the innermost frames are the controller's own code, not inside a pymunk
        callback (pymunk's Python wrappers of its C callbacks swallow what is raised in them)."""
        while frame is not None:
            name = frame.f_code.co_filename
            if self._callbacks and name.startswith(self._callbacks):
                return False
            if name == self._controller_file or (
                self._controller_dir and name.startswith(self._controller_dir)
            ):
                return True
            frame = frame.f_back
        return False

    def _on_signal(self, signum, frame) -> None:
        if self.reason is not None:
            self._second(signum)
        self.reason = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C"
        self._interrupt_controller(frame)

    def _second(self, signum) -> None:
        self._disarm()
        if not self.exit_at_once:
            raise KeyboardInterrupt
        what = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C"
        os.write(2, f"\nsecond {what}: stopped at once, without saving the step it was in; the "
                    f"run keeps its last checkpoint{self.resume_hint}\n".encode())  # fmt: skip
        os._exit(130)

    def _interrupt_controller(self, frame) -> None:
        if self._in_controller(frame):
            self._disarm()
            raise KeyboardInterrupt
        self._arm()

    def _on_alarm(self, signum, frame) -> None:
        if self.reason is not None:
            self._interrupt_controller(frame)

    def _arm(self) -> None:
        if self._alarm_old is not None or not hasattr(signal, "setitimer"):
            return
        self._alarm_old = signal.signal(signal.SIGALRM, self._on_alarm)
        signal.setitimer(signal.ITIMER_REAL, self.RETRY_S, self.RETRY_S)

    def _disarm(self) -> None:
        if self._alarm_old is None:
            return
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, self._alarm_old)
        self._alarm_old = None

    def __enter__(self) -> StopOnSignal:
        pymunk = sys.modules.get("pymunk")
        if pymunk is not None and getattr(pymunk, "__file__", None):
            self._callbacks = (str(Path(pymunk.__file__).parent) + os.sep,)
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                self._old[sig] = signal.signal(sig, self._on_signal)
            except ValueError:  # not the main thread: the caller handles signals
                break
        return self

    def __exit__(self, *exc) -> None:
        self._disarm()
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


@dataclass
class StepEvent:
    """One finished step as the sinks see it."""

    step: int
    record: StepRecord | None  # None for a reflex controller
    learner: Any
    policy: list[int] | None  # the greedy action of every state after the step (1-based)
    policy_text: str | None  # the same as the log's policy column
    row: str


@dataclass
class RunLoop:
    """Steps ``start..n_steps`` of ``controller`` on ``brick``; ``done`` is the last step finished."""

    controller: Any
    brick: Any
    start: int
    n_steps: int
    row_tail: Callable[[], str]
    sinks: Sequence[Any]
    stop: StopOnSignal
    learner: Any = None
    tracker: Any = None  # a summary.PolicyTracker for a learning run
    learn: bool = True
    battery_every: int = 1  # steps between battery reads (0: none)
    program_time: bool = True  # wait the controller's PROGRAM_TIME_MS (simulated bricks only)
    done: int = 0

    def _emit(self, event: StepEvent) -> None:
        self.done = event.step  # a sink that stops the run stops it after this step
        for sink in self.sinks:
            sink.on_step(event)
        if self.stop.reason:
            raise StopRun(self.stop.reason)

    def run_reflex(self) -> None:
        from nxtsim.runner.steps_csv import reflex_row

        self.done = self.start - 1
        brick = self.brick
        for step in range(self.start, self.n_steps + 1):
            reflex_step(self.controller, brick, step)
            row = reflex_row(step, brick.current_tick(), self.row_tail())
            self._emit(StepEvent(step, None, None, None, None, row))

    def run_learning(self) -> None:
        from nxtsim.runner.steps_csv import learning_row

        self.done = self.start - 1
        controller, learner, brick, tracker = (
            self.controller,
            self.learner,
            self.brick,
            self.tracker,
        )
        battery_every, row_tail = self.battery_every, self.row_tail
        s = first_state(controller, brick)
        sarsa = learner.algorithm == "sarsa"
        choice = learner.select_action(s) if sarsa else None
        for step in range(self.start, self.n_steps + 1):
            rec = learning_step(
                controller,
                learner,
                brick,
                s,
                step,
                choice=choice,
                learn=self.learn,
                read_battery=battery_every > 0 and step % battery_every == 0,
                program_time=self.program_time,
            )
            tracker.observe(rec, learner)
            row = learning_row(rec, brick.current_tick(), tracker.text, row_tail())
            self._emit(StepEvent(step, rec, learner, tracker.policy, tracker.text, row))
            choice = rec.next_choice
            s = rec.sp
