"""The command-line side of running brick programs: the options ``nxtsim run`` adds for a
``.rxe``/``.nxc`` argument, and what it prints."""

from __future__ import annotations

import argparse
import sys

from nxtsim.vm.limits import DEFAULT_TIME_LIMIT_S, DEFAULT_WALL_LIMIT_S

__all__ = [
    "add_program_arguments",
    "program_inputs",
    "program_limits",
    "refuse_program_flags",
    "run_program_command",
    "view_program_command",
]

#: the options only a brick program takes (argparse dest: flag)
PROGRAM_FLAGS = {
    "time_limit": "--time-limit",
    "wall_limit": "--wall-limit",
    "max_instructions": "--max-instructions",
    "buttons": "--buttons",
    "instructions_per_s": "--instructions-per-s",
    "trace": "--trace",
    "brick_files": "--file",
    "messages": "--message",
}


def add_program_arguments(p: argparse.ArgumentParser) -> None:
    """Options that apply when the argument of ``nxtsim run`` is a brick program."""
    g = p.add_argument_group("brick programs (PROG.rxe or PROG.nxc)")
    g.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help=f"stop a brick program after S seconds of brick time (default {DEFAULT_TIME_LIMIT_S:g}: "
        "a course run of 2000 steps takes about 520 s; at most 86400)",
    )
    g.add_argument(
        "--wall-limit",
        type=float,
        default=None,
        metavar="S",
        help=f"stop a brick program after S seconds of wall time (default {DEFAULT_WALL_LIMIT_S:g}; "
        "at most 86400)",
    )
    g.add_argument(
        "--max-instructions",
        type=int,
        default=None,
        metavar="N",
        help="stop a brick program after N instructions (default: no such bound)",
    )
    g.add_argument(
        "--buttons",
        metavar="SCRIPT",
        help='button presses at brick seconds, e.g. "120:right,300:enter" '
        "(left, right, enter, exit)",
    )
    g.add_argument(
        "--events",
        metavar="SCRIPT",
        help='sounds a sound sensor hears at brick seconds, e.g. "5.0:clap,12:shout" '
        "(clap, shout, whistle, talk); for controllers too",
    )
    g.add_argument(
        "--instructions-per-s",
        type=float,
        default=None,
        metavar="N",
        help="the brick's speed for the CPU-time model (default 120000; 1000 to 10^7)",
    )
    _add_brick_inputs(g)


def _add_brick_inputs(g) -> None:
    """What the virtual brick gets before the program starts, and how the run is traced."""
    g.add_argument(
        "--trace",
        choices=("bounded", "full"),
        default=None,
        help="trace.csv: bounded (default: equal rows coalesced, readings sampled every 50 ms, "
        "at most 201 rows per brick second) or full (every device access)",
    )
    g.add_argument(
        "--file",
        dest="brick_files",
        action="append",
        default=None,
        metavar="PATH",
        help="put the file PATH on the virtual brick before the program starts (repeatable)",
    )
    g.add_argument(
        "--message",
        dest="messages",
        action="append",
        default=None,
        metavar="BOX:TEXT",
        help="queue TEXT in mailbox BOX (0-9: the program's inboxes) before it starts "
        "(repeatable; as a PC's MESSAGEWRITE)",
    )


def refuse_program_flags(args: argparse.Namespace) -> None:
    """A learning run takes none of the brick-program options: refuse one given (even NaN)."""
    from nxtsim.errors import RunError

    for dest, flag in PROGRAM_FLAGS.items():
        value = getattr(args, dest, None)
        if value is not None:
            raise RunError(
                f"{flag} applies to brick programs (PROG.rxe or PROG.nxc) only, got {flag} "
                f"{value!r} for {args.controller}"
            )


def program_limits(args: argparse.Namespace):
    """The run's Limits and instructions/s from the command line, checked (OptionError names
    the parameter; ``cli_flags`` shows its flag). A program takes no --steps."""
    from nxtsim.errors import RunError
    from nxtsim.runner.vm_run import Limits, check_instructions_per_s
    from nxtsim.vm.machine import INSTRUCTIONS_PER_S

    if getattr(args, "steps", None) is not None:
        raise RunError(
            f"--steps does not apply to a brick program (it runs until it ends or a limit stops "
            f"it: --time-limit, --wall-limit, --max-instructions), got --steps {args.steps}"
        )
    limits = Limits(
        DEFAULT_TIME_LIMIT_S if args.time_limit is None else args.time_limit,
        DEFAULT_WALL_LIMIT_S if args.wall_limit is None else args.wall_limit,
        args.max_instructions,
    ).check()
    ips = INSTRUCTIONS_PER_S if args.instructions_per_s is None else args.instructions_per_s
    return limits, check_instructions_per_s(ips)


def program_inputs(args: argparse.Namespace):
    """The run's BrickInputs from the command line (--buttons, --file, --message, --trace)."""
    from nxtsim.runner.vm_inputs import BrickInputs

    return BrickInputs(args.buttons, tuple(args.brick_files or ()), tuple(args.messages or ()),
                       args.trace or "bounded")  # fmt: skip


def sound_script_sim(args: argparse.Namespace):
    """The Simulation with ``--events`` scheduled (None without them: the run makes its own)."""
    from nxtsim.sim.devices.sound import parse_events

    events = parse_events(getattr(args, "events", None))
    if not events:
        return None
    import nxtsim

    sim = nxtsim.Simulation(arena=args.arena, seed=args.seed, robot=args.robot)
    for at_s, kind in events:
        sim.schedule_sound(at_s, kind)
    return sim


def run_program_command(args: argparse.Namespace) -> int:
    """Run ``args.controller`` (a .rxe/.nxc path) and print what happened."""
    from nxtsim.runner.vm_run import run_program

    limits, ips = program_limits(args)
    sim = sound_script_sim(args)
    result = run_program(
        args.controller,
        arena=args.arena,
        seed=args.seed,
        out=args.out if args.out else "auto",
        limits=limits,
        inputs=program_inputs(args),
        instructions_per_s=ips,
        robot=args.robot,
        plots=not args.no_plots,
        sim=sim,
    )
    s = result.summary
    print(
        f"{s['program']} in arena {s['arena']}, seed {s['seed']}: {s['instructions']:,} "
        f"instructions in {s['brick_time_ms'] / 1000:.1f} s of brick time "
        f"({result.wall_s:.2f} s wall); {s['stopped_because']}"
    )
    files = "trace.csv, summary.json, brick/, lcd.png" + (
        "" if args.no_plots else ", trajectory.png"
    )
    return _outcome(s, result.out, files)


def _outcome(s: dict, out, files: str, recorded: str | None = None) -> int:
    """What a finished program wrote and warned, its run folder; the command's exit code (2 for
    a firmware error, 130 when interrupted)."""
    for name, size in s["files_written"].items():
        print(f"  wrote {name} ({size} bytes)")
    for w in s["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    if out is not None:
        print(f"files: {out}/ ({files})")
    if recorded:
        print(f"recorded: {recorded}")
    if s["status"] == "error":
        print(f"error: {s['stopped_because'][len('error: ') :]}", file=sys.stderr)
        return 2
    return 130 if s["status"] == "interrupted" else 0


def view_program_command(args: argparse.Namespace) -> int:
    """``nxtsim view PROG.rxe``: the program live, the LCD beside the arena; its run folder is the
    one ``nxtsim run`` writes (``--out DIR``, else a new folder under runs/)."""
    from nxtsim.ui.vm_view import view_program

    limits, ips = program_limits(args)
    result, frames = view_program(
        args.controller,
        arena=args.arena,
        seed=args.seed,
        limits=limits,
        inputs=program_inputs(args),
        instructions_per_s=ips,
        speed=args.speed,
        size=args.size,
        window=not args.no_window,
        record=args.record,
        robot=args.robot,
        out=args.out if args.out else "auto",
    )
    s = result.summary
    print(
        f"{args.controller}: {s['instructions']:,} instructions, "
        f"{s['brick_time_ms'] / 1000:.1f} s of brick time, {frames} frames drawn "
        f"({s['status']}); {s['stopped_because']}"
    )
    return _outcome(s, result.out, "trace.csv, summary.json, brick/, lcd.png", args.record)
