"""A run: a controller on a Brick, logged step by step, checkpointed, resumable.

For a :class:`~nxtsim.controller.template.QLearningController` each step is paper Fig. 1
(:func:`nxtsim.learning.step.learning_step`); a reflex :class:`~nxtsim.controller.template.Controller`
gets one ``control`` call per step. :func:`run_controller` puts the pieces together: the options
(:mod:`~nxtsim.runner.options`), the brick or Simulation (:mod:`~nxtsim.runner.setup`), the loop
(:mod:`~nxtsim.runner.loop`) and its sinks, one module each: ``steps.csv``
(:mod:`~nxtsim.runner.steps_csv`), ``checkpoint.json`` (:mod:`~nxtsim.runner.checkpoint`), the
progress bar (:mod:`~nxtsim.runner.progress`), ``summary.json`` (:mod:`~nxtsim.runner.summary`),
the Octave ``<task>.log`` (:mod:`~nxtsim.runner.octave_log`) and ``learning.png`` /
``trajectory.png`` (:mod:`~nxtsim.runner.plots`). ``run.json`` holds the options (for
``--resume``); speed goes to ``timing.json``, never to the summary.

Resuming a simulated run re-runs it deterministically from step 1 and checks every regenerated row
against the rows already logged (any difference means the code, arena or options changed, and the
resume is refused), then continues: the result is the uninterrupted run, bit for bit. A run on a
real brick resumes from ``checkpoint.json``, checked against the controller and the log, and then learns from
every row logged after it (:mod:`~nxtsim.runner.resume`): the robot's steps cannot be replayed,
so none is dropped. A resume reads and checks the whole folder before it changes any file in it,
so a refused resume leaves the folder as it was; a finished run is reported complete, and
``steps`` extends it. Every file but the log is written atomically
(:mod:`~nxtsim.runner.outfiles`); a write that fails (a full disk) ends the run with one line
saying how to resume it.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path
from typing import Any

from nxtsim.controller.deprecation import renamed_names
from nxtsim.controller.registry import load_controller
from nxtsim.controller.template import QLearningController
from nxtsim.errors import ControllerError, LinkError, RunError
from nxtsim.learning.step import call_controller, new_controller
from nxtsim.robot.ports import OUT_BC
from nxtsim.runner.checkpoint import CheckpointSink, load_exploit_learner, save_checkpoint
from nxtsim.runner.finish import RunResult
from nxtsim.runner.hooks import DebugSink, HookSink
from nxtsim.runner.loop import RunLoop, StopOnSignal, StopRun
from nxtsim.runner.options import RunOptions, make_learner, resume_options
from nxtsim.runner.outfiles import (
    lock_run_folder,
    new_run_dir,
    prepare_out_folder,
    write_atomic,
    write_failed,
)
from nxtsim.runner.recording import RecordingBrick, tail_writer
from nxtsim.runner.resume import (
    check_extent,
    check_run_folder,
    checked_checkpoint,
    learn_from_logged_steps,
    read_logged_steps,
    recorded_physics_changes,
)
from nxtsim.runner.setup import RunTarget, battery_every, open_target
from nxtsim.runner.steps_csv import FLUSH_EVERY, REFLEX_COLUMNS, STEP_COLUMNS, StepsCsvSink
from nxtsim.runner.summary import (
    PolicyTracker,
    battery_summary,
    build_summary,
    line_summary,
    match_flags_from_log,
    policy_changes_from_log,
)

__all__ = [
    "RunOptions",
    "RunResult",
    "StopRun",
    "run_controller",
    "resume_options",
    "make_learner",
    "STEP_COLUMNS",
    "REFLEX_COLUMNS",
]


def run_controller(
    opts: RunOptions | None = None,
    *,
    resume: str | Path | None = None,
    progress: bool = False,
    plots: bool | str = True,
    debug=None,
    brick=None,
    sim=None,
    on_step=None,
    write_files: bool = True,
    exit_at_once: bool = False,
    **kwargs,
) -> RunResult:
    """Run a controller as ``nxtsim run`` does; returns the summary.

    ``opts`` (or keyword arguments of :class:`RunOptions`) say what to run. ``resume`` continues
    the run in that folder (the only keyword then allowed is ``steps``, which extends it); a run
    that has made all its steps raises :class:`~nxtsim.runner.resume.RunAlreadyComplete`. ``brick``/``sim`` pass an already built Brick or Simulation (the viewer
    does); ``on_step(info)`` is called after every step with a dict of what happened (the viewer
    draws from it) and may raise :class:`StopRun`. ``debug(update, learner, controller_cls)`` is shown
    each update (``--debug``); it may raise :class:`StopRun` too. Ctrl-C or SIGTERM stop the run
    (:class:`~nxtsim.runner.loop.StopOnSignal`); a second one raises KeyboardInterrupt, or with
    ``exit_at_once`` (the command line) ends the process at once. ``plots="worker"`` draws the
    plots in a process started as the run begins (:mod:`~nxtsim.runner.plot_worker`).
    """
    steps_given = False
    if resume is not None:
        if opts is not None or set(kwargs) - {"steps"}:
            raise TypeError("with resume, the only option that may be given is steps")
        opts = resume_options(resume)
        if kwargs.get("steps") is not None:
            opts.steps, steps_given = kwargs["steps"], True
    elif opts is None:
        opts = RunOptions(**kwargs)
    elif kwargs:
        raise TypeError("give either opts or keyword options, not both")
    run = _Run(opts, resume is not None, write_files, steps_given)
    run.exit_at_once = exit_at_once
    return run.execute(
        progress=progress, plots=plots, debug=debug, brick=brick, sim=sim, on_step=on_step
    )


class _Run:
    """One run's state between its phases: prepare, loop, finish."""

    def __init__(self, opts: RunOptions, resuming: bool, write_files: bool, steps_given=False):
        from nxtsim.errors import OptionError

        self.opts, self.resuming, self.write_files = opts, resuming, write_files
        self.steps_given = steps_given
        self.cls = load_controller(opts.controller)
        self.learning = issubclass(self.cls, QLearningController)
        try:
            opts.validate(self.cls)  # every option is checked before anything is opened or written
        except OptionError as exc:
            if not resuming or (steps_given and exc.parameter == "steps"):
                raise
            raise RunError(f"{Path(opts.out) / 'run.json'}: {exc}") from None
        self.n_steps = opts.n_steps(self.cls)
        self.exploit = None  # the learner of --exploit DIR, read before anything is written
        if self.learning and opts.exploit:
            self.exploit = load_exploit_learner(opts.exploit, self.cls)
        self.out: Path | None = None
        self.lock = None
        self.logged = None  # a resume: the steps already logged (resume.LoggedSteps)
        self.checkpoint: tuple[int, Any] = (0, None)  # a real brick's resume: its step, learner
        self.header = STEP_COLUMNS if self.learning else REFLEX_COLUMNS
        self.exit_at_once = False  # a second Ctrl-C ends the process (the command line)
        self.plot_worker = None  # the process drawing the plots (execute, plots="worker")

    def _prepare_out(self) -> None:
        """Make (or, resuming, read and check) the run folder; nothing is changed in a folder
        whose resume is refused."""
        if not self.write_files:
            return
        self.out = Path(self.opts.out) if self.opts.out else new_run_dir(self.cls.NAME or "run")
        if self.resuming:
            self.lock = lock_run_folder(self.out)
            check_run_folder(self.out, self.cls)  # no link out of it, no pipe, no device
            self.logged = read_logged_steps(self.out / "steps.csv", self.header)
            n = len(self.logged.rows)
            check_extent(self.out, n, self.n_steps, self.steps_given)
            if self.opts.brick != "sim":
                self.checkpoint = checked_checkpoint(self.out, self.cls, self.opts, n)
            warning = self.logged.warning(self.out / "steps.csv")
            if warning:
                print(f"warning: {warning}", file=sys.stderr)
            return
        prepare_out_folder(self.out)
        self.lock = lock_run_folder(self.out)
        self._save_run_json()

    def _save_run_json(self) -> None:
        try:
            record = self.opts.to_json()
            if self.opts.brick == "sim":
                from nxtsim.sim.provenance import physics_record

                record["physics"] = physics_record()  # read back by a resume, never as an option
            write_atomic(self.out / "run.json", json.dumps(record, indent=1) + "\n")
        except OSError as exc:
            raise write_failed(self.out, exc) from None

    def _learner(self, target: RunTarget):
        from nxtsim.sim.simulation import child_rng

        if not self.learning:
            return None
        from nxtsim.learning.qlearning import Greedy

        learner = make_learner(self.cls, self.opts, child_rng(self.opts.seed, "learner"))
        if self.exploit is None:
            return learner
        self.exploit.exploration = Greedy()  # the saved policy, followed without exploring
        self.exploit.rng = learner.rng
        return self.exploit

    def _steps_sink(self, target: RunTarget, learner):
        """The steps.csv sink, the first step to run and the learner (a real resume loads it)."""
        header = self.header
        path = self.out / "steps.csv" if self.out else None
        if not self.resuming or self.out is None:
            return (
                StepsCsvSink(path, header, flush_every=1 if target.real else FLUSH_EVERY),
                1,
                learner,
            )
        rows, keep = self.logged.rows, self.logged.keep_bytes
        on_open = self._save_run_json if self.steps_given else None  # run.json gets the new steps
        if not target.real:  # replayed and verified row by row
            sink = StepsCsvSink(path, header, verify=rows, keep_bytes=keep, run_dir=self.out,
                                on_open=on_open, changes=recorded_physics_changes(self.out))  # fmt: skip
            return sink, 1, learner
        ck_step, ck_learner = self.checkpoint
        if ck_learner is not None:
            learner = ck_learner
        if learner is not None:  # every row after the checkpoint is learned from, none dropped
            learn_from_logged_steps(learner, rows[ck_step:], header, not self.opts.exploit)
        sink = StepsCsvSink(path, header, keep_bytes=keep, on_open=on_open, flush_every=1)
        return sink, len(rows) + 1, learner

    def execute(self, *, progress, plots, debug, brick, sim, on_step) -> RunResult:
        from nxtsim.runner.plot_worker import PlotWorker

        self.plot_worker = PlotWorker() if plots == "worker" and self.write_files else None
        try:
            if self.resuming:  # the folder is checked before the brick is touched
                self._prepare_out()
                target = open_target(self.opts, brick, sim)
            else:
                target = open_target(self.opts, brick, sim)
                try:
                    self._prepare_out()
                except BaseException:
                    if target.owned:
                        target.brick.close()
                    raise
            try:
                return self._execute(target, progress, plots, debug, on_step)
            except BaseException:
                if target.owned:  # refused before the loop: release the port (again is harmless)
                    with contextlib.suppress(Exception):
                        target.brick.close()
                raise
        finally:
            if self.plot_worker is not None:
                self.plot_worker.close()
            if self.lock is not None:
                self.lock.close()

    def _execute(self, target, progress, plots, debug, on_step) -> RunResult:
        from nxtsim.runner.progress import ProgressSink

        learner = self._learner(target)
        csv, start, learner = self._steps_sink(target, learner)
        recording = RecordingBrick(target.brick)
        bar = ProgressSink.if_terminal(progress, self.n_steps, start - 1, self.cls.NAME)
        sinks: list = [csv]
        if debug is not None:
            sinks.append(DebugSink(debug, self.cls))
        if on_step is not None:
            sinks.append(HookSink(on_step))
        if bar is not None:
            sinks.append(bar)
        if self.out is not None and self.learning:
            sinks.append(CheckpointSink(self.out, self.opts.checkpoint_every, csv.verify_upto, csv,
                                        last=self.n_steps))  # fmt: skip
        hint = f": continue with: nxtsim run --resume {self.out}" if self.out else ""
        stop = StopOnSignal(self.cls.SOURCE, exit_at_once=self.exit_at_once, resume_hint=hint)
        loop = RunLoop(
            controller=new_controller(self.cls),
            brick=recording,
            start=start,
            n_steps=self.n_steps,
            row_tail=tail_writer(recording, target.sim, target.spec),
            sinks=sinks,
            stop=stop,
            learner=learner,
            tracker=PolicyTracker(learner, self.cls.EXPECTED_POLICY) if learner else None,
            learn=not self.opts.exploit,
            battery_every=battery_every(target),
            program_time=target.sim is not None,
        )
        t0 = time.perf_counter()
        try:
            try:
                status, message = self._loop(loop, stop, target, csv, bar)
            except ControllerError as exc:  # the controller failed: save what it learned, say so
                raise self._controller_failed(loop, csv, exc) from None
            wall = time.perf_counter() - t0
            replaying = loop.done < csv.written_upto  # stopped before the log's end
            return self._finish(loop, target, status, message, wall, plots, not replaying)
        except OSError as exc:  # a full disk, a folder removed under the run...
            raise write_failed(self.out, exc) from None

    def _controller_failed(self, loop: RunLoop, csv, exc: ControllerError) -> ControllerError:
        """The error of a controller method that failed (``finish`` too), once the checkpoint of the
        last whole step is saved (unless the run was still replaying its log): the run is not
        complete, and the message says how to resume it."""
        out = self.out
        if out is not None and self.learning and loop.done >= csv.written_upto:
            try:
                save_checkpoint(out, loop.done, loop.learner, "task-error")
            except OSError as write_exc:
                return write_failed(out, write_exc)
        if out is None or loop.done == 0:  # nothing to resume: the run starts over
            return exc
        return ControllerError(
            f"{exc}; the run stopped at step {loop.done}, not complete: after fixing the controller, "
            f"continue with: nxtsim run --resume {out}"
        )

    def _loop(self, loop: RunLoop, stop, target: RunTarget, csv, bar) -> tuple[str, str | None]:
        """Setup, the steps and (when all are done) the controller's ``finish``, under ``stop``."""
        status, message = "complete", None
        loop.done = loop.start - 1
        try:
            with stop:
                call_controller(loop.controller, "setup", loop.brick)
                loop.run_learning() if self.learning else loop.run_reflex()
                loop.done = self.n_steps
                call_controller(loop.controller, "finish", loop.brick)
        except (KeyboardInterrupt, StopRun) as exc:
            status = "interrupted"
            message = (
                f"stopped at step {loop.done} "
                f"({exc if isinstance(exc, StopRun) else stop.reason or 'Ctrl-C'}); "
                f"continue with: nxtsim run --resume {self.out}"
            )
        except LinkError as exc:
            status = "link-lost"
            message = (
                f"{exc}\nthe learning is saved: after reconnecting, continue with: "
                f"nxtsim run --resume {self.out}"
            )
        finally:
            if bar is not None:
                bar.close()
            try:
                target.brick.coast(OUT_BC)  # leave the motors unpowered
            except Exception:  # noqa: BLE001 - a lost link cannot stop its motors
                pass
            if target.owned:
                target.brick.close()  # brakes the motors and releases the port
            csv.close()  # last: on a full disk it raises, and the brick is released already
        return status, message

    def _finish(self, loop: RunLoop, target, status, message, wall, plots, write) -> RunResult:
        """The summary; and unless the run stopped while replaying its log (``write`` False: the
        folder then stays as it was), the checkpoint and every file of the run."""
        steps_done, learner = loop.done, loop.learner
        out = self.out if write else None
        if out is not None and self.learning:
            save_checkpoint(out, steps_done, learner, status)
        flags = loop.tracker.match_flags if loop.tracker else None
        changes = loop.tracker.changes if loop.tracker else []
        if target.real and self.resuming and out is not None and self.learning:
            log = out / "steps.csv"  # the steps before this session are in the log only
            if self.cls.EXPECTED_POLICY:
                flags = match_flags_from_log(log, self.cls.EXPECTED_POLICY)
            changes = policy_changes_from_log(log, learner.initial_policy)
        summary = build_summary(
            self.cls,
            self.opts,
            learner,
            arena_name=target.sim.arena.ref if target.sim is not None else self.opts.arena,
            steps_done=steps_done,
            n_steps=self.n_steps,
            status=status,
            match_flags=flags,
            policy_changes=changes,
        )
        if target.sim is not None and out is not None:
            summary.update(line_summary(out / "steps.csv", target.sim.arena))
        if out is not None:
            summary.update(battery_summary(out / "steps.csv", target.spec, self.cls))
        stats = target.stats()
        if target.real and stats is not None:
            summary["link"] = stats  # per-step commands and latency
        steps_run = steps_done - loop.start + 1
        sps = steps_run / wall if wall > 0 else 0.0
        files: list[str] = []
        if out is not None:
            from nxtsim.runner.finish import write_run_files

            timing = {"steps_per_s": sps, "wall_s": wall, "steps": steps_run,
                      "physics": summary.get("physics"), "link": target.stats()}  # fmt: skip
            arena = target.sim.arena if target.sim is not None else None
            files = write_run_files(self, summary, learner, timing, arena, plots and steps_done > 0)
        return RunResult(summary, self.out, sps, status, message, learner, files)


#: the name of nxtsim 0.1 (a controller was a "task"), deprecated for one release
__getattr__ = renamed_names(__name__, {"run_task": "run_controller"})
