"""``nxtsim fetch NAME --brick SPEC [--out FILE]``: copy a file back from the brick (e.g. the
program's ``.log``); ``--list`` lists the brick's files instead."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "fetch"
HELP = "copy a file (e.g. a program's .log) back from the brick, or list its files"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from nxtsim.commands.upload import add_brick_argument

    parser.add_argument("name", metavar="NAME", nargs="?", help="the file on the brick")
    add_brick_argument(parser)
    parser.add_argument("--out", metavar="FILE", help="where to write it (default: ./NAME)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing FILE")
    parser.add_argument(
        "--list",
        nargs="?",
        const="*.*",
        metavar="PATTERN",
        help="list the brick's files (default pattern *.*; e.g. *.log) instead",
    )


def run(args: argparse.Namespace) -> int:
    from nxtsim.atomic import write_atomic
    from nxtsim.commands.upload import open_link
    from nxtsim.errors import RunError
    from nxtsim.link.remote_files import brick_name, list_files, read_file

    if args.list is None and not args.name:
        raise RunError("name the file to fetch, or give --list")
    name = brick_name(args.name) if args.list is None else ""
    out = Path(args.out or name)
    if name and out.exists() and not args.force:
        raise RunError(f"{out} exists: give --force to overwrite it, or --out another file")
    client = open_link(args.brick)
    try:
        if args.list is not None:
            files = list(list_files(client, args.list))
            for fname, size in files:
                print(f"{fname:20s} {size:7d} bytes")
            print(f"{len(files)} file(s) matching {args.list} on {args.brick}")
            return 0
        data = read_file(client, name)
    finally:
        client.close()
    try:
        write_atomic(out, data)
    except OSError as exc:
        raise RunError(f"cannot write {out}: {exc.strerror}") from None
    print(f"fetched {name} ({len(data)} bytes) from {args.brick} to {out}")
    return 0
