"""``nxtsim serve``'s front end: one simulated robot behind an emulated brick, served until stopped.

:func:`serve` builds the :class:`~nxtsim.sim.simulation.Simulation` (arena, seed, robot, placed
where asked, with the sounds a sound sensor hears), puts an
:class:`~nxtsim.link.emulator.EmulatedNxt` in front of it and an
:class:`~nxtsim.link.server.EmulatorServer` on a pseudo-terminal or TCP port, prints where to
connect, and serves until Ctrl-C, ``kill PID`` (SIGTERM, taken as Ctrl-C) or a disconnect fault.
The command line's flags are checked in :mod:`nxtsim.commands.serve`.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

from nxtsim.errors import RunError
from nxtsim.link.emulator import EmulatedNxt, ProgramRunner
from nxtsim.link.faults import parse_fault
from nxtsim.link.server import EmulatorServer

__all__ = ["serve"]


def serve(
    arena: str = "A",
    seed: int = 0,
    *,
    pty: bool = True,
    tcp_port: int = 0,
    time_scale: float = 1.0,
    latency_ms: float = 0.0,
    faults: Sequence[str] = (),
    place: tuple[float, float, float] | None = None,
    out: Any = None,
    runner_factory: Callable[[EmulatedNxt], ProgramRunner] | None = None,
    robot: dict[str, Any] | str | None = None,
    events: str | None = None,
) -> int:
    """``nxtsim serve``: build the Simulation, print ``device: PATH`` (or ``tcp: HOST:PORT``),
    flushed at once, and serve until Ctrl-C or a disconnect fault. Returns the exit status.

    ``runner_factory(nxt)`` gives the program runner of the emulated brick ``nxt`` (its
    simulation, lock and clock), for STARTPROGRAM. ``robot`` (a robot file or a table of
    RobotSpec fields) is the robot behind the brick, the default one when None; ``events``
    (``"5.0:clap,12:shout"``) are sounds at brick seconds that a sound sensor hears."""
    out = out or sys.stdout
    parsed = [parse_fault(f) for f in faults]
    sim = _simulation(arena, seed, robot, events, place)

    def log(text: str) -> None:
        print(text, file=out, flush=True)

    nxt = EmulatedNxt(sim, time_scale=time_scale, faults=parsed, log=log)
    if runner_factory is not None:
        nxt.program_runner = runner_factory(nxt)
    server = EmulatorServer(nxt, pty=pty, tcp_port=tcp_port, latency_ms=latency_ms, log=log)
    where = f"device: {server.device}" if pty else "tcp: {}:{}".format(*server.tcp_address)
    _serve_until_stopped(
        server, [where, _banner(arena, seed, robot, time_scale, latency_ms, faults)], log
    )
    if server.closed_reason:
        log(f"link closed: {server.closed_reason}")
    return 0


def _simulation(
    arena: str,
    seed: int,
    robot: dict[str, Any] | str | None,
    events: str | None,
    place: tuple[float, float, float] | None,
) -> Any:
    """The Simulation behind the brick: ``place`` checked first (RunError naming it), then the
    arena and robot built, the sound events scheduled and the robot placed."""
    from nxtsim.sim.devices.sound import parse_events
    from nxtsim.sim.simulation import Simulation

    if place is not None and not all(math.isfinite(v) for v in place):
        raise RunError(f"place must be three finite numbers (x cm, y cm, heading deg), got {place}")
    sim = Simulation(arena=arena, seed=seed, robot=robot or None)
    for at_s, kind in parse_events(events):  # sounds the robot's sound sensor hears
        sim.schedule_sound(at_s, kind)
    if place is not None:
        sim.place_robot(*place)
    return sim


def _banner(
    arena: str,
    seed: int,
    robot: dict[str, Any] | str | None,
    time_scale: float,
    latency_ms: float,
    faults: Sequence[str],
) -> str:
    """The line that says what is served: arena, seed, robot, speed, latency, faults."""
    return (
        f"serving arena {arena} seed {seed}"
        + (f", robot {robot}" if isinstance(robot, str) else ", robot overridden" if robot else "")
        + f" at {time_scale:g}x real time, "
        f"{latency_ms:g} ms latency per direction"
        + (f", faults {', '.join(faults)}" if faults else "")
        + "; Ctrl-C stops"
    )


def _serve_until_stopped(
    server: EmulatorServer, announce: Sequence[str], log: Callable[[str], None]
) -> None:
    """Say where and what is served (``announce``), then serve until Ctrl-C, SIGTERM (``kill
    PID``, taken as Ctrl-C where the main thread can take a signal) or the server's own end, then
    stop the server. SIGTERM is taken before the first line is said: a client that reads the
    device and at once kills the server still ends it cleanly."""

    def _terminate(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)  # `kill PID` stops it like Ctrl-C
    try:
        for line in announce:
            log(line)
        server.serve_forever()
    except KeyboardInterrupt:
        server.stop()
