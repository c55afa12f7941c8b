"""The caller's sinks of a run: ``on_step`` hooks (the viewer draws from them) and ``--debug``."""

from __future__ import annotations

from nxtsim.runner.loop import StepEvent

__all__ = ["HookSink", "DebugSink"]


class HookSink:
    """Calls the caller's ``on_step(info)`` with a dict of what happened (the viewer draws it)."""

    def __init__(self, hook):
        self.hook = hook

    def on_step(self, event: StepEvent) -> None:
        rec = event.record
        if rec is None:
            self.hook({"step": event.step})
            return
        self.hook(
            {
                "step": rec.step,
                "s": rec.s,
                "a": rec.a,
                "sp": rec.sp,
                "r": rec.r,
                "strategy": rec.strategy,
                "alpha": rec.alpha,
                "learner": event.learner,
                "policy": event.policy,
                "record": rec,
            }
        )


class DebugSink:
    """Shows each update to the ``--debug`` callable (which may raise StopRun)."""

    def __init__(self, debug, controller_cls):
        self.debug, self.controller_cls = debug, controller_cls

    def on_step(self, event: StepEvent) -> None:
        if event.record is not None and event.record.update is not None:
            self.debug(event.record.update, event.learner, self.controller_cls)
