"""``nxtsim run PROG.rxe|PROG.nxc``: run a brick program on the simulated robot and log it.

The run folder gets ``trace.csv`` (the motor commands and sensor reads with brick time, pose and
battery; bounded by default, :mod:`nxtsim.runner.vm_trace`), ``summary.json`` (instructions run,
brick time, why it stopped, the files written, the sounds, the messages, the warnings),
``brick/`` (the program's own files), ``lcd.png`` and ``trajectory.png``. Before the program
starts, ``--file`` puts data files on the virtual brick and ``--message`` fills its mailboxes.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from nxtsim.atomic import write_atomic
from nxtsim.errors import OptionError, ProgramError, RunError
from nxtsim.robot.mailboxes import Mailboxes
from nxtsim.runner.outfiles import new_run_dir
from nxtsim.runner.vm_inputs import BrickInputs, load_data_files, parse_messages
from nxtsim.runner.vm_trace import TRACE_COLUMNS, ProgramTrace, check_trace_mode, read_path
from nxtsim.vm.files import BrickFiles
from nxtsim.vm.limits import (  # re-exported: the run's bounds
    DEFAULT_TIME_LIMIT_S,
    DEFAULT_WALL_LIMIT_S,
    MAX_INSTRUCTIONS,
    MAX_INSTRUCTIONS_PER_S,
    MAX_TIME_LIMIT_S,
    MAX_WALL_LIMIT_S,
    MIN_INSTRUCTIONS_PER_S,
    is_program_path,
)
from nxtsim.vm.machine import INSTRUCTIONS_PER_S, VM
from nxtsim.vm.rxe import load_rxe
from nxtsim.vm.syscalls import ButtonScript

__all__ = ["ProgramRun", "ProgramSession", "Limits", "BrickInputs", "run_program", "load_program",
           "check_instructions_per_s", "TRACE_COLUMNS", "is_program_path"]  # fmt: skip

CHUNK_MS = 1000  # brick ms run between checks for Ctrl-C and the wall time, at most
CHUNK_INSTRUCTIONS = 120_000  # instructions run between those checks, at most (~0.1 s of wall)


@dataclass
class ProgramRun:
    """What one program run produced."""

    summary: dict
    out: Path | None
    vm: VM
    wall_s: float
    files: dict[str, bytes] = field(default_factory=dict)


def load_program(program: str | Path, out: Path | None = None):
    """The Program of a .rxe, or of a .nxc compiled with nbc into ``out``; and the .rxe path."""
    p = Path(program)
    if not p.is_file():
        raise ProgramError(f"program {p} does not exist")
    if p.suffix.lower() == ".nxc":
        from nxtsim.vm.compile import compile_nxc

        dest = (out / p.with_suffix(".rxe").name) if out is not None else None
        p = compile_nxc(p, dest)
    return load_rxe(p), p


def _positive(value: object, most: float) -> bool:
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and 0 < value <= most
    )


@dataclass(frozen=True)
class Limits:
    """The bounds of one program run: brick time, wall time and (optionally) instructions.

    Every one is finite and positive; :meth:`check` raises OptionError naming the parameter
    (``time_limit``, ``wall_limit``, ``max_instructions``) otherwise."""

    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    wall_limit_s: float = DEFAULT_WALL_LIMIT_S
    max_instructions: int | None = None

    def check(self) -> Limits:
        """Raise OptionError for a bound out of range; returns self."""
        if not _positive(self.time_limit_s, MAX_TIME_LIMIT_S):
            raise OptionError(
                "time_limit",
                f"must be a number of brick seconds > 0 and at most {MAX_TIME_LIMIT_S:g} (a day)",
                self.time_limit_s,
            )
        if not _positive(self.wall_limit_s, MAX_WALL_LIMIT_S):
            raise OptionError(
                "wall_limit",
                f"must be a number of wall seconds > 0 and at most {MAX_WALL_LIMIT_S:g} (a day)",
                self.wall_limit_s,
            )
        n = self.max_instructions
        if n is not None and not (isinstance(n, int) and 0 < n <= MAX_INSTRUCTIONS):
            raise OptionError(
                "max_instructions", f"must be a count from 1 to {MAX_INSTRUCTIONS:g}", n
            )
        return self

    def as_dict(self) -> dict:
        """The bounds as summary.json records them."""
        return {"brick_time_s": self.time_limit_s, "wall_time_s": self.wall_limit_s,
                "instructions": self.max_instructions}  # fmt: skip


def check_instructions_per_s(value: object) -> float:
    """The CPU-time model's speed, or OptionError (``instructions_per_s``) out of range."""
    if not (_positive(value, MAX_INSTRUCTIONS_PER_S) and value >= MIN_INSTRUCTIONS_PER_S):
        raise OptionError(
            "instructions_per_s",
            f"must be a number from {MIN_INSTRUCTIONS_PER_S:g} to {MAX_INSTRUCTIONS_PER_S:g} "
            f"(the real brick runs about {INSTRUCTIONS_PER_S:g})",
            value,
        )
    return float(value)


class ProgramSession:
    """One program on a simulated robot with its run folder (``out=None``: nothing written):
    what ``nxtsim run`` and ``nxtsim view`` share. :meth:`advance` runs a chunk of brick time
    within the limits; :meth:`finish` ends the program and writes the folder."""

    def __init__(self, program, *, arena="A", seed=0, out="auto",
                 inputs: BrickInputs | None = None, instructions_per_s=INSTRUCTIONS_PER_S,
                 robot=None, sim=None, limits: Limits = Limits(),
                 mailboxes: Mailboxes | None = None):  # fmt: skip
        import nxtsim

        self.limits = limits.check()
        ips = check_instructions_per_s(instructions_per_s)
        inputs = inputs or BrickInputs()
        trace = check_trace_mode(inputs.trace)
        data_files = load_data_files(inputs.files)
        self.mailboxes = parse_messages(inputs.messages, mailboxes)
        self.script = ButtonScript(inputs.buttons)
        if not Path(program).is_file():
            raise ProgramError(f"program {program} does not exist")
        name = Path(program).stem
        out_dir = new_run_dir(name) if out == "auto" else (Path(out) if out is not None else None)
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
        self.out = out_dir
        self.prog, self.rxe_path = load_program(program, out_dir)
        self.files = BrickFiles(folder=out_dir / "brick" if out_dir is not None else None)
        self.files.files[self.rxe_path.name] = self.rxe_path.read_bytes()  # it takes flash
        for name, data in data_files.items():
            why = self.files.add(name, data)
            if why is not None:
                raise RunError(f"--file {name}: {why}")
        self.files.written.clear()
        self.sim = (
            sim if sim is not None else nxtsim.Simulation(arena=arena, seed=seed, robot=robot)
        )
        self.trace = ProgramTrace(out_dir / "trace.csv" if out_dir is not None else None,
                                  self.sim, trace)  # fmt: skip
        self.vm = VM(self.prog, self.sim.brick, seed=seed, instructions_per_s=ips,
                     logger=self.trace, files=self.files, buttons=self.script,
                     mailboxes=self.mailboxes)  # fmt: skip
        self.limit_ms = int(round(self.limits.time_limit_s * 1000))
        self.t0 = time.perf_counter()

    def bound(self) -> str | None:
        """The limit the run has reached ("time-limit", "wall-limit", "instruction-limit")."""
        if self.vm.tick >= self.limit_ms:
            return "time-limit"
        most = self.limits.max_instructions
        if most is not None and self.vm.instructions >= most:
            return "instruction-limit"
        if time.perf_counter() - self.t0 >= self.limits.wall_limit_s:
            return "wall-limit"
        return None

    def advance(self, chunk_ms: int) -> str | None:
        """Run at most ``chunk_ms`` brick ms (fewer near a limit); why it stopped, or None."""
        vm = self.vm
        reason = self.bound()
        if reason is not None:
            return reason
        chunk = min(chunk_ms, max(1, CHUNK_INSTRUCTIONS // vm.ipms))  # ~0.1 s of wall time
        most = self.limits.max_instructions
        if most is not None:
            chunk = min(chunk, max(1, (most - vm.instructions) // vm.ipms))
        return vm.run(min(self.limit_ms, vm.tick + chunk)) or self.bound()

    def finish(
        self, reason: str | None, error: str | None = None, plots: bool = True
    ) -> ProgramRun:
        """End the program (motors coast, files close) and write the run folder."""
        try:
            self.vm.shutdown()
        finally:
            self.trace.close()
        wall = time.perf_counter() - self.t0
        summary = _summary(self, reason, error, wall)
        out_dir = self.out
        if out_dir is not None:
            write_atomic(out_dir / "summary.json", json.dumps(summary, indent=1) + "\n")
            self.vm.sys.lcd.save_png(out_dir / "lcd.png")
            if plots:
                from nxtsim.runner.plots import plot_path

                path = read_path(out_dir / "trace.csv")  # bounded, however long the trace
                plot_path(path, self.sim.arena, out_dir / "trajectory.png", "trace poses")
        files = self.files
        written = {n: files.files[n] for n in files.written if n in files.files}
        return ProgramRun(summary, out_dir, self.vm, wall, written)


def run_program(
    program: str | Path,
    arena="A",
    seed: int = 0,
    out: str | Path | None = "auto",
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    buttons: str | None = None,
    instructions_per_s: float = INSTRUCTIONS_PER_S,
    robot=None,
    plots: bool = True,
    sim=None,
    limits: Limits | None = None,
    inputs: BrickInputs | None = None,
) -> ProgramRun:
    """Run the .rxe (or .nxc, compiled with nbc) ``program`` on a simulated robot in ``arena``
    until it ends or a bound stops it: ``time_limit_s`` brick seconds, or ``limits`` (brick
    seconds, wall seconds, instructions: :class:`Limits`, instead of ``time_limit_s``);
    ``out=None`` writes nothing. The summary's ``status`` and ``stopped_because`` say which (a
    limit name, or the program's end).

    ``inputs``: the buttons, data files, messages and trace mode (:class:`BrickInputs`);
    ``buttons`` is a shorthand for ``BrickInputs(buttons=...)``."""
    if limits is None:
        limits = Limits(time_limit_s, DEFAULT_WALL_LIMIT_S)
    elif time_limit_s != DEFAULT_TIME_LIMIT_S:
        raise OptionError(
            "time_limit", "give the brick time once: time_limit_s or limits", time_limit_s
        )
    inputs = inputs or BrickInputs()
    if buttons is not None:
        if inputs.buttons is not None:
            raise OptionError("buttons", "give the button script once: buttons or inputs", buttons)
        inputs = replace(inputs, buttons=buttons)
    session = ProgramSession(program, arena=arena, seed=seed, out=out, inputs=inputs,
                             instructions_per_s=instructions_per_s, robot=robot, sim=sim,
                             limits=limits)  # fmt: skip
    from nxtsim.runner.loop import StopOnSignal

    reason, error = None, None
    try:
        with StopOnSignal() as stop:
            while reason is None:
                reason = session.advance(CHUNK_MS)
                if reason is None and stop.reason is not None:
                    reason = f"interrupted-{stop.reason}"
    except ProgramError as exc:
        reason, error = "error", str(exc)
    except KeyboardInterrupt:
        reason = "interrupted"
    return session.finish(reason, error, plots)


def _why(session: ProgramSession, reason: str | None, error: str | None, wall: float) -> str:
    """The ``stopped_because`` text: which bound stopped the program, or how it ended."""
    vm, lim = session.vm, session.limits
    at = f"at {vm.tick / 1000:g} s of brick time"
    if reason and reason.startswith("interrupted-"):
        return f"interrupted ({reason[len('interrupted-') :]}) {at}"
    return {
        "time-limit": f"brick time limit: stopped after {lim.time_limit_s:g} s of brick time "
        "(--time-limit)",
        "wall-limit": f"wall-time limit: stopped after {wall:.1f} s of wall time "
        f"(--wall-limit {lim.wall_limit_s:g}) {at}",
        "instruction-limit": f"instruction limit: stopped after {vm.instructions:,} "
        f"instructions (--max-instructions {lim.max_instructions}) {at}",
        "finished": "program end: every task ended",
        "stopped": "program end: the program called Stop",
        "aborted": "program end: the exit button was pressed (--buttons)",
        "closed": f"closed: the window was closed {at}",
        "interrupted": f"interrupted (Ctrl-C) {at}",
        "error": f"error: {error}",
    }[reason or "time-limit"]


def _summary(session: ProgramSession, reason: str | None, error: str | None, wall: float) -> dict:
    vm, sim = session.vm, session.sim
    files = vm.sys.files
    x, y, h = sim.robot_pose()
    status = reason or "time-limit"
    return {
        "program": session.rxe_path.name,
        "arena": sim.arena.name,
        "seed": vm.seed,
        "status": "interrupted" if status.startswith("interrupted") else status,
        "stopped_because": _why(session, reason, error, wall),
        "limits": session.limits.as_dict(),
        "instructions": vm.instructions,
        "brick_time_ms": vm.tick,
        "instructions_per_s_model": vm.ipms * 1000,
        "wall_s": round(wall, 3),
        "motor_commands": vm.io.motor_commands,
        "trace_rows": session.trace.rows,
        "trace": session.trace.counts(),
        "files_written": {n: files.written[n] for n in sorted(files.written)},
        "free_flash_bytes": files.free_bytes(),
        "tones": vm.sys.sound.tones,
        "tones_played": vm.sys.sound.tones_played,
        "sound_files": vm.sys.sound.files,
        "sound_files_played": vm.sys.sound.files_played,
        "messages_written": vm.sys.messages_written,
        "messages_read": vm.sys.messages_read,
        "mailboxes_left": {
            str(box): [m.split(b"\0", 1)[0].decode("latin-1") for m in msgs]
            for box, msgs in session.mailboxes.pending().items()
        },
        "brick_name": vm.sys.maps.brick_name,
        "lcd_updates": vm.sys.lcd.updates,
        "warnings": list(files.warnings) + list(vm.sys.warnings) + vm.io.all_warnings(),
        "final_pose": {"x_cm": round(x, 2), "y_cm": round(y, 2), "heading_deg": round(h, 1)},
    }
