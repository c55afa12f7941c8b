"""The run loop: Fig. 1 steps (or reflex steps) one after another, each handed to the sinks.

The loop knows no file: the sinks (steps.csv, checkpoint, progress, and the caller's ``on_step``)
take each step's :class:`StepEvent`. Stopping is part of the API: raise :class:`StopRun` from a
sink or a hook (the viewer's "save and stop", the debugger's "q"), or let :class:`StopOnSignal`
turn Ctrl-C or SIGTERM into a stop at the end of the step.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from nxtsim.learning.step import StepRecord, first_state, learning_step, reflex_step

__all__ = ["StopRun", "StopOnSignal", "StepEvent", "RunLoop"]


class StopRun(Exception):
    """Stops a run at the end of the current step; the run saves everything and can be resumed.

    Raise it from an ``on_step`` hook or a debugger; its message says why (shown to the user)."""


class StopOnSignal:
    """While active, Ctrl-C and SIGTERM ask the loop to stop at the end of the step (raised inside
    pymunk's C callbacks an exception would be swallowed, and a whole step keeps the logs
    consistent). A second Ctrl-C interrupts at once. Off the main thread it does nothing."""

    def __init__(self):
        self.reason: str | None = None
        self._old: dict = {}

    def _on_signal(self, signum, frame) -> None:
        if signum == signal.SIGINT and self.reason is not None:
            raise KeyboardInterrupt
        self.reason = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C"

    def __enter__(self) -> StopOnSignal:
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                self._old[sig] = signal.signal(sig, self._on_signal)
            except ValueError:  # not the main thread: the caller handles signals
                break
        return self

    def __exit__(self, *exc) -> None:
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
    """Steps ``start..n_steps`` of ``task`` on ``brick``; ``done`` is the last step finished."""

    task: Any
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
    program_time: bool = True  # wait the task's PROGRAM_TIME_MS (simulated bricks only)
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
            reflex_step(self.task, brick, step)
            row = reflex_row(step, brick.current_tick(), self.row_tail())
            self._emit(StepEvent(step, None, None, None, None, row))

    def run_learning(self) -> None:
        from nxtsim.runner.steps_csv import learning_row

        self.done = self.start - 1
        task, learner, brick, tracker = self.task, self.learner, self.brick, self.tracker
        battery_every, row_tail = self.battery_every, self.row_tail
        s = first_state(task, brick)
        sarsa = learner.algorithm == "sarsa"
        choice = learner.select_action(s) if sarsa else None
        for step in range(self.start, self.n_steps + 1):
            rec = learning_step(
                task,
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
