"""``nxtsim run PROG.rxe|PROG.nxc``: run a brick program on the simulated robot and log it.

The run folder gets ``trace.csv`` (every motor command and sensor read with brick time, pose and
battery), ``summary.json`` (instructions run, brick time, why it stopped, the files written, the
tones), ``brick/`` (the program's own files), ``lcd.png`` and ``trajectory.png``.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from nxtsim.atomic import with_filename, write_atomic, writing
from nxtsim.errors import ProgramError, RunError
from nxtsim.vm.files import BrickFiles
from nxtsim.vm.machine import INSTRUCTIONS_PER_S, VM
from nxtsim.vm.rxe import load_rxe
from nxtsim.vm.syscalls import ButtonScript

__all__ = ["ProgramRun", "run_program", "load_program", "TRACE_COLUMNS", "is_program_path"]

TRACE_COLUMNS = ["time_ms", "kind", "port", "what", "value", "x_cm", "y_cm", "heading_deg",
                 "battery_mv"]  # fmt: skip
PROGRAM_SUFFIXES = (".rxe", ".nxc")
DEFAULT_TIME_LIMIT_S = 900.0  # s of brick time: 2000 steps of 250 ms and the program's own time
CHUNK_MS = 1000  # brick ms run between checks for Ctrl-C


def is_program_path(arg: str | None) -> bool:
    """True if a ``nxtsim run`` argument names a brick program (.rxe or .nxc)."""
    return bool(arg) and str(arg).lower().endswith(PROGRAM_SUFFIXES)


@dataclass
class ProgramRun:
    """What one program run produced."""

    summary: dict
    out: Path | None
    vm: VM
    wall_s: float
    files: dict[str, bytes] = field(default_factory=dict)


class _Trace:
    """trace.csv, one row per device access, with the simulated pose and the battery."""

    def __init__(self, path: Path | None, sim):
        self.sim, self.path = sim, path
        self.rows = 0
        with writing(path or "trace.csv"):
            self.f = open(path, "w", encoding="utf-8", newline="") if path is not None else None
            self.w = csv.writer(self.f) if self.f is not None else None
            if self.w is not None:
                self.w.writerow(TRACE_COLUMNS)

    def __call__(self, tick, kind, port, what, value) -> None:
        self.rows += 1
        if self.w is None:
            return
        x, y, h = self.sim.robot_pose()
        port_name = "" if port < 0 else (f"S{port + 1}" if kind in ("touch", "ultrasonic")
                                          else "ABC"[port])  # fmt: skip
        try:
            self.w.writerow([tick, kind, port_name, what, value, f"{x:.2f}", f"{y:.2f}",
                             f"{h:.1f}", self.sim.brick.battery_level()])  # fmt: skip
        except OSError as exc:  # a full disk: the error names trace.csv
            raise with_filename(exc, self.path) from None

    def close(self) -> None:
        if self.f is not None:
            f, self.f, self.w = self.f, None, None
            with writing(self.path):
                f.close()


def _new_run_dir(name: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for i in range(1000):
        p = Path("runs") / (f"{name}-{stamp}" + (f"-{i}" if i else ""))
        if not p.exists():
            return p
    raise RunError("cannot find a free folder name under runs/")  # pragma: no cover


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
) -> ProgramRun:
    """Run the .rxe (or .nxc, compiled with nbc) ``program`` for at most ``time_limit_s`` brick
    seconds on a simulated robot in ``arena``; ``out=None`` writes nothing."""
    import nxtsim

    if not time_limit_s > 0:
        raise RunError(f"--time-limit must be > 0 seconds, got {time_limit_s!r}")
    script = ButtonScript(buttons)
    if not Path(program).is_file():
        raise ProgramError(f"program {program} does not exist")
    name = Path(program).stem
    out_dir = _new_run_dir(name) if out == "auto" else (Path(out) if out is not None else None)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    prog, rxe_path = load_program(program, out_dir)
    if sim is None:
        sim = nxtsim.Simulation(arena=arena, seed=seed, robot=robot)
    trace = _Trace(out_dir / "trace.csv" if out_dir is not None else None, sim)
    files = BrickFiles(folder=out_dir / "brick" if out_dir is not None else None)
    files.files[rxe_path.name] = rxe_path.read_bytes()  # the program itself takes flash
    files.written.clear()
    vm = VM(prog, sim.brick, seed=seed, instructions_per_s=instructions_per_s, logger=trace,
            files=files, buttons=script)  # fmt: skip
    limit_ms = int(round(time_limit_s * 1000))
    t0 = time.perf_counter()
    error = None
    try:
        reason = None
        while reason is None and vm.tick < limit_ms:
            reason = vm.run(min(limit_ms, vm.tick + CHUNK_MS))
    except ProgramError as exc:
        reason, error = "error", str(exc)
    except KeyboardInterrupt:
        reason = "interrupted"
    finally:
        vm.shutdown()
        trace.close()
    wall = time.perf_counter() - t0
    summary = _summary(vm, prog, rxe_path, sim, reason, error, limit_ms, wall, trace.rows)
    if out_dir is not None:
        write_atomic(out_dir / "summary.json", json.dumps(summary, indent=1) + "\n")
        vm.sys.lcd.save_png(out_dir / "lcd.png")
        if plots:
            from nxtsim.runner.plots import plot_trajectory

            plot_trajectory(out_dir / "trace.csv", sim.arena, out_dir / "trajectory.png")
    written = {n: files.files[n] for n in files.written if n in files.files}
    return ProgramRun(summary, out_dir, vm, wall, written)


def _summary(vm, prog, rxe_path, sim, reason, error, limit_ms, wall, trace_rows) -> dict:
    why = {
        None: f"time limit: stopped after {limit_ms / 1000:g} s of brick time (--time-limit)",
        "finished": "finished: every task ended",
        "stopped": "stopped: the program called Stop",
        "aborted": "aborted: the exit button was pressed (--buttons)",
        "interrupted": "interrupted (Ctrl-C)",
        "error": f"error: {error}",
    }[reason]
    files = vm.sys.files
    x, y, h = sim.robot_pose()
    return {
        "program": rxe_path.name,
        "arena": sim.arena.name,
        "seed": vm.seed,
        "status": reason or "time-limit",
        "stopped_because": why,
        "instructions": vm.instructions,
        "brick_time_ms": vm.tick,
        "instructions_per_s_model": vm.ipms * 1000,
        "wall_s": round(wall, 3),
        "motor_commands": vm.io.motor_commands,
        "trace_rows": trace_rows,
        "files_written": {n: files.written[n] for n in sorted(files.written)},
        "free_flash_bytes": files.free_bytes(),
        "tones": vm.sys.tones,
        "lcd_updates": vm.sys.lcd.updates,
        "warnings": list(files.warnings) + list(vm.sys.warnings),
        "final_pose": {"x_cm": round(x, 2), "y_cm": round(y, 2), "heading_deg": round(h, 1)},
    }
