"""``nxtsim start PROG.rxe --brick SPEC``: run a program that is on the brick (STARTPROGRAM).

``--upload`` copies the local file first. ``--stop`` stops the running program instead.
"""

from __future__ import annotations

import argparse

NAME = "start"
HELP = "start a program on the brick (STARTPROGRAM), optionally uploading it first"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from nxtsim.commands.upload import add_brick_argument

    parser.add_argument("program", metavar="PROG.rxe", nargs="?", help="the program's file name")
    add_brick_argument(parser)
    parser.add_argument("--upload", action="store_true", help="upload the local PROG.rxe first")
    parser.add_argument("--stop", action="store_true", help="stop the running program instead")


def run(args: argparse.Namespace) -> int:
    from nxtsim.commands.upload import open_link, read_program_file
    from nxtsim.errors import LinkError, RunError
    from nxtsim.link.lcp import Status, status_name
    from nxtsim.link.remote_files import (
        brick_name,
        current_program,
        start_program,
        stop_program,
        upload_file,
    )

    if not args.stop and not args.program:
        raise RunError("name the program to start (PROG.rxe), or give --stop")
    program = None
    if args.upload and not args.stop:  # the file is read before any link is opened
        program = read_program_file(args.program)
    client = open_link(args.brick)
    try:
        if args.stop:
            print("stopped the running program" if stop_program(client) else "no program ran")
            return 0
        name = brick_name(args.program)
        if args.upload:
            upload_file(client, name, program)
        try:
            start_program(client, name)
        except LinkError as exc:
            # firmware 1.29 answers a missing program 0xC0 (it checks with FINDFIRST)
            if any(
                status_name(s) in str(exc) for s in (Status.FILE_NOT_FOUND, Status.OUT_OF_RANGE)
            ):
                raise LinkError(
                    f"{exc}: upload it first (nxtsim upload {args.program} --brick {args.brick}, "
                    f"or nxtsim start --upload)"
                ) from None
            raise
        running = current_program(client)
    finally:
        client.close()
    print(f"started {name} on {args.brick}" + (f" (running: {running})" if running else ""))
    return 0
