"""What a run runs on: the Simulation (built here and nowhere else) or a real brick.

:func:`build_simulation` is the Simulation of a run's options (arena, seed, robot, battery,
start pose); ``nxtsim run``, ``nxtsim view``, the editor's test drive and the tests all build it
here. :func:`open_target` gives the Brick a run drives: the one passed in, the Simulation's, or
a real brick over ``usb``, ``serial:`` or ``tcp:``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["build_simulation", "RunTarget", "open_target", "battery_every", "BATTERY_EVERY_REAL"]


def build_simulation(opts) -> Any:
    """The Simulation of ``opts`` (a :class:`~nxtsim.runner.options.RunOptions`)."""
    from nxtsim.sim.simulation import Simulation

    sim = Simulation(arena=opts.arena, seed=opts.seed, robot=opts.robot or None)
    if opts.battery_v is not None:
        sim.set_battery(opts.battery_v)
    if opts.start is not None:
        sim.place_robot(*opts.start)
    if getattr(opts, "events", None):  # scripted sounds (``--events``)
        from nxtsim.sim.devices.sound import parse_events

        for at_s, kind in parse_events(opts.events):
            sim.schedule_sound(at_s, kind)
    return sim


@dataclass
class RunTarget:
    """The Brick of a run, its Simulation (None on a real brick), the wiring, and who closes it."""

    brick: Any
    sim: Any
    spec: Any
    real: bool
    owned: bool  # opened here: the run closes it at the end

    def stats(self) -> dict | None:
        """The link's per-step figures, if the brick keeps them."""
        return self.brick.stats() if hasattr(self.brick, "stats") else None


def open_target(opts, brick=None, sim=None) -> RunTarget:
    """The brick to run on: ``brick`` or ``sim`` as given, else what ``opts.brick`` names."""
    from nxtsim.robot.spec import RobotSpec

    spec = RobotSpec.from_dict(opts.robot) if opts.robot else RobotSpec()
    if brick is not None:
        return RunTarget(brick, sim, sim.spec if sim is not None else spec, sim is None, False)
    if sim is not None:
        return RunTarget(sim.brick, sim, sim.spec, False, False)
    if opts.brick == "sim":
        sim = build_simulation(opts)
        return RunTarget(sim.brick, sim, sim.spec, False, False)
    from nxtsim.link.serial_brick import connect

    real = connect(opts.brick, time_scale=opts.time_scale, robot=spec if opts.robot else None)
    return RunTarget(real, None, spec, True, True)


BATTERY_EVERY_REAL = 40  # steps between battery reads on a real brick (each read is a command)


def battery_every(target: RunTarget) -> int:
    """Steps between battery reads for the log: none on the Simulation's own brick (the log reads
    its battery), 1 on another brick over a Simulation, ``BATTERY_EVERY_REAL`` on a real one."""
    if target.sim is None:
        return BATTERY_EVERY_REAL
    return 0 if target.brick is target.sim.brick else 1
