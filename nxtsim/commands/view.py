"""``nxtsim view``: the same run as ``nxtsim run``, watched live in a pygame window."""

from __future__ import annotations

import argparse
import math
import sys

from nxtsim.commands import run as run_command

NAME = "view"
HELP = "watch a run learn in a window (same options and files as nxtsim run)"


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels, got {text!r}") from None
    if w < 640 or h < 400:
        raise argparse.ArgumentTypeError(f"the window must be at least 640x400, got {text!r}")
    return w, h


def _speed(text: str) -> float:
    if text.lower() in ("max", "inf"):
        return math.inf
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a real-time factor (1 = real time) or 'max', got {text!r}"
        ) from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"the speed must be > 0, got {text!r}")
    return v


def add_viewer_arguments(p: argparse.ArgumentParser, default_speed: str = "10") -> None:
    """The options shared by view and replay: speed, recording, window size."""
    p.add_argument(
        "--speed",
        type=_speed,
        default=_speed(default_speed),
        help=f"real-time factor to start at: 1 = real time, 'max' = as fast as it goes "
        f"(default {default_speed}; + and - change it in the window)",
    )
    p.add_argument(
        "--record",
        metavar="FILE",
        help=".png (the last frame), .gif or .mp4 (the run); works without a display",
    )
    p.add_argument(
        "--record-every",
        type=int,
        metavar="N",
        help="steps between recorded frames (default: about 300 frames in all)",
    )
    p.add_argument(
        "--record-width",
        type=int,
        metavar="PX",
        help="scale recorded frames down to PX wide (default 480 for .gif, 960 for .mp4)",
    )
    p.add_argument(
        "--no-window",
        action="store_true",
        help="draw off-screen only (with --record: no display needed)",
    )
    p.add_argument("--size", type=_size, default=(1200, 720), help="window WIDTHxHEIGHT (px)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    run_command.add_arguments(p)
    add_viewer_arguments(p)


def run(args: argparse.Namespace) -> int:
    with run_command.cli_flags():
        return _view(args)


def _view(args: argparse.Namespace) -> int:
    from nxtsim.errors import RunError
    from nxtsim.runner.resume import RunAlreadyComplete
    from nxtsim.ui.watch import view_run
    from nxtsim.vm.limits import is_program_path

    if is_program_path(args.controller):  # a brick program: its LCD beside the arena
        from nxtsim.commands._program import view_program_command

        return view_program_command(args)

    from nxtsim.commands._program import refuse_program_flags

    refuse_program_flags(args)
    if args.debug:
        raise RunError("nxtsim view has its own step-by-step: press n (or space) in the window")
    if args.record_every is not None and args.record_every < 1:
        raise RunError(f"--record-every must be at least 1, got {args.record_every}")
    run_command.refuse_flags_with_resume(args)
    opts = run_command.options_from_args(args)
    try:
        result, viewer = view_run(
            opts,
            speed=args.speed,
            record=args.record,
            record_every=args.record_every,
            record_width=args.record_width,
            window=False if args.no_window else None,
            size=args.size,
            plots=not args.no_plots,
            resume=args.resume,
        )
    except RunAlreadyComplete as done:  # nothing to watch: as nxtsim run says it
        print(done)
        return 0
    s = result.summary
    print(
        f"{s['task']} in arena {s['arena']}, seed {s['seed']}: {s['steps']} steps ({s['status']}), "
        f"{result.steps_per_s:,.0f} steps/s, {viewer.frames} frames drawn"
    )
    if "policy" in s:
        print("policy: " + "  ".join(f"{k}->{v}" for k, v in s["policy"].items()))
    if result.out is not None:
        print(f"files: {result.out}/")
    if args.record:
        print(f"recorded: {args.record} ({viewer.recorder.frames} frames)")
    if getattr(result, "message", None):
        print(result.message, file=sys.stderr)
        return 130 if result.status == "interrupted" else 3
    return 0
