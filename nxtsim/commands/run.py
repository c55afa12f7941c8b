"""``nxtsim run``: run a controller headless (wander-1 in arena A by default) and log it."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from nxtsim.commands import finite_float, seed_type
from nxtsim.robot.spec import FIELD_RANGES
from nxtsim.runner.options import ALGORITHMS, ALPHA_SCHEDULE_NAMES, ARITHMETICS

NAME = "run"
HELP = "run a controller (default: wander-1 in arena A) and print the learned policy"


# long: an argparse table, one add_argument per flag of nxtsim run (nxtsim view shares them)
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "controller",
        nargs="?",
        default="wander-1",
        help="a name (wander-1, wander-2, wander-3, bumper_demo, random_walk), a .py path "
        "(Python code that runs: use only files you trust), or a brick program (.rxe, or .nxc "
        "compiled with nbc)",
    )
    p.add_argument(
        "--arena",
        default="A",
        help="A, B, C, D (default A) or an arena .toml file; a built-in name always means the "
        "built-in arena: write ./A or A.toml for a file of that name",
    )
    p.add_argument(
        "--steps",
        type=int,
        help="learning steps (default: the controller's N_STEPS); with --resume, extends the run "
        "to that many steps",
    )
    p.add_argument(
        "--seed", type=seed_type, default=0, help="drives all noise and exploration (default 0)"
    )
    p.add_argument("--out", help="run folder (default: a new folder under runs/)")
    p.add_argument(
        "--arithmetic",
        choices=ARITHMETICS,
        default="fixed",
        help="fixed: eq. (10) as on the brick (default); float: eq. (9)",
    )
    p.add_argument("--alpha", type=float, help="learning rate (default: the controller's, 0.02)")
    p.add_argument(
        "--alpha-schedule",
        choices=ALPHA_SCHEDULE_NAMES,
        help="constant (default), inverse-visits (1/k, eq. 9) or decreasing",
    )
    p.add_argument("--gamma", type=float, help="discount rate (default: the controller's, 0.9)")
    p.add_argument(
        "--epsilon", type=float, help="exploration probability (default: the controller's, 0.3)"
    )
    p.add_argument("--fp", type=int, default=10000, help="fixed-point scale FP (default 10000)")
    p.add_argument("--algorithm", choices=ALGORITHMS, default="q", help="q (default) or sarsa")
    p.add_argument(
        "--battery",
        type=finite_float(FIELD_RANGES["battery_v"].low, FIELD_RANGES["battery_v"].high, "V"),
        dest="battery_v",
        help="battery voltage to start with (4 to 10 V; 9.4 fresh)",
    )
    p.add_argument(
        "--command-latency-ms",
        type=finite_float(0.0, FIELD_RANGES["command_latency_ms"].high, "ms"),
        metavar="MS",
        help="simulate the link: motor commands take effect MS ms late (~60 over Bluetooth)",
    )
    p.add_argument(
        "--robot",
        metavar="FILE",
        help="a robot TOML file overriding RobotSpec fields (geometry, motors, wiring)",
    )
    p.add_argument(
        "--brick",
        default="sim",
        help="sim (default), usb or usb:SERIAL (the USB cable), serial:/dev/rfcomm0, "
        "serial:COM3 or tcp:HOST:PORT",
    )
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        help="pace a real/emulated brick X times faster than real time (default 1)",
    )
    p.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the interrupted run in DIR (with --steps N: extend it to N steps)",
    )
    p.add_argument(
        "--exploit", metavar="DIR", help="run the greedy policy learned in DIR, without learning"
    )
    p.add_argument(
        "--debug",
        action="store_true",
        help="pause after every step and show the update (Enter: next, c: continue, q: stop)",
    )
    p.add_argument(
        "--checkpoint-every", type=int, default=500, help="steps between checkpoints (default 500)"
    )
    p.add_argument("--no-plots", action="store_true", help="skip learning.png and trajectory.png")
    from nxtsim.commands._program import add_program_arguments

    add_program_arguments(p)


#: the command-line flag of each RunOptions parameter whose flag is not ``--`` + its name
FLAGS = {"controller": "CONTROLLER", "battery_v": "--battery", "exploit": "--exploit"}


def flag_of(parameter: str, extra: dict[str, str] | None = None) -> str:
    """The flag that sets a library parameter (``alpha_schedule`` -> ``--alpha-schedule``)."""
    table = {**FLAGS, **(extra or {})}
    return table.get(parameter, "--" + parameter.replace("_", "-"))


@contextmanager
def cli_flags(**extra: str) -> Iterator[None]:
    """Turn an OptionError (naming a parameter) into a RunError naming the command's flag."""
    from nxtsim.errors import OptionError, RunError

    try:
        yield
    except OptionError as exc:
        raise RunError(exc.describe(flag_of(exc.parameter, extra))) from None


def _debugger():
    state = {"pause": True}

    def show(rec, learner, cls):
        if not state["pause"]:
            return
        names = cls.ACTION_NAMES
        fmt = " ".join(f"{x:8.4f}" for x in rec.q_before)
        fmt2 = " ".join(f"{x:8.4f}" for x in rec.q_after)
        print(
            f"\nstep {rec.step}: s{rec.s} --a{rec.a} ({names[rec.a - 1] if names else ''})--> "
            f"s{rec.sp}   R = {rec.r:g}   alpha = {rec.alpha:g}"
        )
        print(f"  Q(s{rec.s},:) before: {fmt}")
        print(f"  Q(s{rec.s},:) after:  {fmt2}")
        if rec.overflows:
            print(f"  OVERFLOW: {rec.overflows}")
        try:
            answer = input("  [Enter] next step, c continue, q save and stop: ").strip().lower()
        except EOFError:
            answer = "c"
        if answer == "c":
            state["pause"] = False
        elif answer == "q":
            from nxtsim.runner.loop import StopRun

            raise StopRun("stopped from the debugger")

    return show


def options_from_args(args: argparse.Namespace):
    """The RunOptions that the options of ``nxtsim run`` (and ``nxtsim view``) describe."""
    from nxtsim.runner.options import RunOptions

    return RunOptions(
        controller=args.controller,
        arena=args.arena,
        steps=args.steps,
        seed=args.seed,
        out=args.out,
        arithmetic=args.arithmetic,
        alpha=args.alpha,
        alpha_schedule=args.alpha_schedule,
        gamma=args.gamma,
        epsilon=args.epsilon,
        fp=args.fp,
        algorithm=args.algorithm,
        brick=args.brick,
        time_scale=args.time_scale,
        checkpoint_every=args.checkpoint_every,
        exploit=args.exploit,
        battery_v=args.battery_v,
        robot=robot_overrides(args.robot, args.command_latency_ms),
        events=getattr(args, "events", None),
    )


def robot_overrides(path: str | None, latency_ms: float | None = None) -> dict:
    """The fields of a robot file (and ``--command-latency-ms``) that differ from the default."""
    import dataclasses

    from nxtsim.robot.spec import RobotSpec

    default = RobotSpec()
    spec = RobotSpec.load(path) if path else default
    if latency_ms is not None:
        spec = spec.replace(command_latency_ms=latency_ms)
    overrides = {
        f.name: getattr(spec, f.name)
        for f in dataclasses.fields(spec)
        if getattr(spec, f.name) != getattr(default, f.name)
    }
    if "sensors" in overrides:  # [[sensors]] as the tables a robot file holds (JSON for run.json)
        overrides["sensors"] = [p.table() for p in overrides["sensors"]]
    return overrides


def _say_what_resume_runs(run_dir: str) -> None:
    """Tell which controller file ``--resume`` will execute: a run folder names Python code."""
    import json
    from pathlib import Path

    from nxtsim.controller.registry import builtin_controllers
    from nxtsim.errors import RunError
    from nxtsim.files import read_run_folder_text

    try:
        meta = json.loads(read_run_folder_text(run_dir, "run.json", "run file", RunError) or "")
        controller = str(meta["controller"])
    except (RunError, ValueError, KeyError, TypeError):
        return  # the resume itself says what is wrong with the folder
    if controller in builtin_controllers():
        print(f"resuming {run_dir}: controller {controller} (shipped with nxtsim)", file=sys.stderr)
    else:
        print(
            f"resuming {run_dir}: executing the controller file {Path(controller).resolve()} "
            "(Python code: resume only runs whose code you trust)",
            file=sys.stderr,
        )


def run(args: argparse.Namespace) -> int:
    with cli_flags():
        return _run(args)


#: what may be given with ``--resume``: everything else is the resumed run's own (run.json)
RESUME_FLAGS = {"resume", "steps", "no_plots", "debug"}


def refuse_flags_with_resume(args: argparse.Namespace) -> None:
    """With ``--resume``, refuse any run option given that the resumed run would ignore."""
    from nxtsim.errors import RunError

    if not args.resume:
        return
    parser = argparse.ArgumentParser(add_help=False)
    add_arguments(parser)
    defaults = vars(parser.parse_args([]))
    given = [
        flag_of(name) for name, default in defaults.items()
        if name not in RESUME_FLAGS and getattr(args, name, default) != default
    ]  # fmt: skip
    if given:
        raise RunError(
            f"{', '.join(given)} cannot be given with --resume: the run in {args.resume} goes on "
            "with its own options (run.json); only --steps (to extend it), --no-plots and --debug "
            "may be given"
        )


def _run(args: argparse.Namespace) -> int:
    from nxtsim.vm.limits import is_program_path

    if is_program_path(args.controller):  # a brick program (.rxe/.nxc) runs on the virtual NXT
        from nxtsim.commands._program import run_program_command

        return run_program_command(args)
    from nxtsim.commands._program import refuse_program_flags

    refuse_program_flags(args)
    refuse_flags_with_resume(args)
    result = _learn(args)
    if result is None:
        return 0
    from nxtsim.commands._run_report import report_run

    return report_run(args, result)


def _learn(args: argparse.Namespace):
    """The run (new, or resumed from ``--resume``): its result, or None when a resumed run was
    already complete (said on stdout)."""
    from nxtsim.runner.resume import RunAlreadyComplete
    from nxtsim.runner.run import run_controller

    debug = _debugger() if args.debug else None
    common = {
        "progress": True,
        "plots": False if args.no_plots else "worker",
        "debug": debug,
        "exit_at_once": True,
    }
    if not args.resume:
        return run_controller(options_from_args(args), **common)
    _say_what_resume_runs(args.resume)
    try:
        return run_controller(resume=args.resume, steps=args.steps, **common)
    except RunAlreadyComplete as done:
        print(done)
        return None
