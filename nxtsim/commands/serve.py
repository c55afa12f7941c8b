"""``nxtsim serve``: an emulated NXT brick speaking LEGO direct commands on a pty or TCP port.

Test a serial setup without hardware: ``nxtsim serve --pty`` prints ``device: /dev/pts/N`` as its
first line; then ``nxtsim run wander-1 --brick serial:/dev/pts/N`` drives the simulated robot
through the very code that drives a real brick (see :mod:`nxtsim.link.emulator`).
"""

from __future__ import annotations

import argparse

NAME = "serve"
HELP = "serve an emulated NXT (LEGO direct commands) on a pseudo-terminal or a TCP port"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--arena", default="A", help="built-in arena name or arena file (default A)"
    )
    parser.add_argument("--seed", type=int, default=0, help="simulation seed (default 0)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--pty",
        action="store_true",
        help="serve on a new pseudo-terminal (the default); prints 'device: /dev/pts/N' first",
    )
    where.add_argument(
        "--tcp",
        type=int,
        metavar="PORT",
        help="serve on 127.0.0.1:PORT instead (0 picks a free port); prints 'tcp: HOST:PORT'",
    )
    parser.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        metavar="X",
        help="run the brick X times faster than real time (default 1); match it with "
        "nxtsim run --time-scale X",
    )
    parser.add_argument(
        "--latency-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="add MS ms of latency per direction (real Bluetooth: about 30)",
    )
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND[:N[:VALUE]]",
        help="inject a fault (repeatable): drop:N, delay:N:MS, split:N, corrupt:N, "
        "disconnect:N, i2c-pending:N, i2c-busy:N, low-battery:MV",
    )
    parser.add_argument(
        "--robot",
        metavar="FILE",
        help="a robot TOML file (or a shipped robot's name) for the robot behind the brick: "
        "a stand-in for a real robot that is not the default one",
    )
    parser.add_argument(
        "--events",
        metavar="SCRIPT",
        help='sounds a sound sensor hears at brick seconds, e.g. "5.0:clap,12:shout" '
        "(clap, shout, whistle, talk)",
    )
    parser.add_argument(
        "--place",
        type=float,
        nargs=3,
        metavar=("X", "Y", "HEADING"),
        help="place the robot at X, Y cm facing HEADING degrees",
    )


def _check_flags(args: argparse.Namespace) -> None:
    """Each flag's value, checked before anything opens; RunError naming the flag otherwise."""
    import math

    from nxtsim.errors import RunError
    from nxtsim.link.emulator import MAX_TIME_SCALE, parse_fault
    from nxtsim.link.server import MAX_LATENCY_MS

    if not (math.isfinite(args.time_scale) and 0 < args.time_scale <= MAX_TIME_SCALE):
        raise RunError(
            f"--time-scale {args.time_scale:g}: give a finite number in (0, {MAX_TIME_SCALE:g}]"
        )
    if not (math.isfinite(args.latency_ms) and 0 <= args.latency_ms <= MAX_LATENCY_MS):
        raise RunError(
            f"--latency-ms {args.latency_ms:g}: give a finite number of ms in "
            f"0..{MAX_LATENCY_MS:g} (real Bluetooth: about 30)"
        )
    from nxtsim.sim.devices.sound import parse_events

    parse_events(args.events)
    if args.place and not all(math.isfinite(v) for v in args.place):
        raise RunError(f"--place {' '.join(f'{v:g}' for v in args.place)}: give finite numbers")
    for f in args.fault:
        try:
            parse_fault(f)
        except RunError as exc:
            raise RunError(f"--{exc}") from None


def run(args: argparse.Namespace) -> int:
    from nxtsim.link.serve import serve
    from nxtsim.vm.program import make_program_runner

    _check_flags(args)
    return serve(
        runner_factory=lambda nxt: make_program_runner(nxt.brick, seed=args.seed),
        arena=args.arena,
        seed=args.seed,
        pty=args.tcp is None,
        tcp_port=args.tcp or 0,
        time_scale=args.time_scale,
        latency_ms=args.latency_ms,
        faults=args.fault,
        place=tuple(args.place) if args.place else None,
        robot=args.robot,
        events=args.events,
    )
