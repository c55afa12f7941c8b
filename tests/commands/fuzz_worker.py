"""The fuzz test's worker process: runs one case per line of standard input, answers one line each.

A case is JSON: ``{"argv": [...nxtsim run options...], "robot": {...} or null, "arena": "..."}``;
the robot table is written to a TOML file and passed as ``--robot``; the optional arena text is
written to a file and passed as ``--arena`` (after the argv's own, so it wins). The worker parses the options with nxtsim's
own command line, builds the simulation and runs it with nxtsim's run loop, checking after every
step that the robot's axle centre is finite and inside the enclosure. It answers
``{"outcome": "error", "type": ..., "message": ...}`` for an error of nxtsim's own type (or a usage
error of the command line), ``{"outcome": "ran", "steps": N}`` for a run that stayed inside, and
``{"outcome": "bad", ...}`` for anything else. An abort inside Chipmunk kills only this process:
the test sees the pipe close and names the case.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import sys
import tempfile
import traceback

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import tomli_w  # noqa: E402

from nxtsim.arena.geometry import point_in_polygon  # noqa: E402
from nxtsim.cli import build_parser  # noqa: E402
from nxtsim.commands.run import options_from_args  # noqa: E402
from nxtsim.errors import NxtsimError  # noqa: E402
from nxtsim.runner.run import run_controller  # noqa: E402
from nxtsim.ui.viewer import build_simulation  # noqa: E402


class _Outside(Exception):
    pass


def run_case(case: dict, folder: str) -> dict:
    """One case's outcome (see the module docstring)."""
    argv = ["run", *case["argv"]]
    if case.get("robot") is not None:
        path = os.path.join(folder, "robot.toml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(tomli_w.dumps(case["robot"]))
        argv += ["--robot", path]
    if case.get("arena") is not None:
        path = os.path.join(folder, "arena.toml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(case["arena"])
        argv += ["--arena", path]
    usage = io.StringIO()
    try:
        with contextlib.redirect_stderr(usage):
            args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return {"outcome": "error", "type": "usage", "message": usage.getvalue().strip()[-300:],
                "status": exc.code}  # fmt: skip
    try:
        opts = options_from_args(args)
        sim = build_simulation(opts)
        enclosure = sim.arena.enclosure

        def check(info: dict) -> None:
            x, y, heading = sim.robot_pose()
            if not all(math.isfinite(v) for v in (x, y, heading)):
                raise _Outside(f"step {info['step']}: pose ({x}, {y}, {heading}) is not finite")
            if not point_in_polygon((x, y), enclosure):
                raise _Outside(f"step {info['step']}: axle centre ({x:.1f}, {y:.1f}) is outside")

        result = run_controller(opts, sim=sim, on_step=check, plots=False, write_files=False)
        return {"outcome": "ran", "steps": result.summary["steps"]}
    except NxtsimError as exc:
        return {"outcome": "error", "type": type(exc).__name__, "message": str(exc)[:300]}
    except _Outside as exc:
        return {"outcome": "bad", "type": "left the enclosure", "message": str(exc)}
    except Exception as exc:  # noqa: BLE001 - the point: anything else is a finding
        return {"outcome": "bad", "type": type(exc).__name__, "message": traceback.format_exc()}


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        for line in sys.stdin:
            answer = run_case(json.loads(line), folder)
            sys.stdout.write(json.dumps(answer) + "\n")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
