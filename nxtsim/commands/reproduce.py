"""``nxtsim reproduce``: the paper's results next to the simulator's, as a markdown table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "reproduce"
HELP = "run the paper's experiments over many seeds and compare with its tables"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, default=20, help="seeds per experiment (default 20)")
    p.add_argument("--workers", type=int, help="processes (default: all cores)")
    p.add_argument(
        "--out", default="reproduce.md", help="markdown file to write (default reproduce.md)"
    )


def run(args: argparse.Namespace) -> int:
    from nxtsim.analysis.reproduce import format_report, reproduce
    from nxtsim.errors import RunError

    if args.seeds < 1:
        raise RunError(f"--seeds must be at least 1, got {args.seeds}")
    results = reproduce(args.seeds, args.workers, progress=sys.stderr.isatty())
    report = format_report(results, args.seeds)
    Path(args.out).write_text(report, encoding="utf-8")
    print(report)
    print(f"written to {args.out}")
    return 0
