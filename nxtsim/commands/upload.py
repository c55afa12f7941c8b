"""``nxtsim upload PROG.rxe --brick SPEC``: copy a program (or any file) to the brick's flash.

Uses LCP's system commands (OPEN WRITE, WRITE, CLOSE); a file of the same name is replaced. Works
with a real NXT on its USB cable (``usb``, ``usb:SERIAL``) or over Bluetooth
(``serial:/dev/rfcomm0``, ``serial:COM3``) and with ``nxtsim serve`` (``serial:/dev/pts/N``,
``tcp:HOST:PORT``). This module also holds the help text
that the link commands print when the brick does not answer.
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "upload"
HELP = "copy a program (.rxe) or another file to the brick over LCP"

__all__ = [
    "NAME",
    "HELP",
    "add_arguments",
    "run",
    "link_help",
    "add_brick_argument",
    "open_link",
    "read_program_file",
]

MAX_UPLOAD_BYTES = 1024 * 1024  # 1 MiB: more than the NXT's whole flash (256 KB)


def link_help(spec: str) -> str:
    """What a user can do when the brick named by ``spec`` does not answer."""
    if spec.startswith("tcp:"):
        return f"is `nxtsim serve --tcp PORT` running, and does {spec} name its port?"
    if spec == "usb" or spec.startswith("usb:"):
        return (
            "check that the NXT is switched on and its USB cable plugged in; `nxtsim bricks` "
            "lists the bricks it finds (docs/real-robot.md: the udev rule, Zadig, libusb)"
        )
    return (
        "check that the NXT is switched on and in range. On Linux, pair it once "
        "(bluetoothctl: pair, trust; passkey 1234) and bind it: sudo rfcomm bind 0 <NXT address> "
        "1, then use --brick serial:/dev/rfcomm0; on Windows the outgoing COM port "
        "(serial:COM3), on macOS serial:/dev/tty.NXT-DevB. On the USB cable use --brick usb "
        "(see docs/real-robot.md)"
    )


def add_brick_argument(parser: argparse.ArgumentParser) -> None:
    """The ``--brick SPEC`` option of the link commands."""
    parser.add_argument(
        "--brick",
        required=True,
        metavar="SPEC",
        help="usb or usb:SERIAL (the USB cable; nxtsim bricks lists them), serial:DEVICE "
        "(Bluetooth: serial:/dev/rfcomm0, serial:COM3, serial:/dev/tty.NXT-DevB; or the pty of "
        "nxtsim serve) or tcp:HOST:PORT",
    )


def open_link(spec: str):  # noqa: ANN201 - an LcpClient (imported lazily)
    """An LcpClient on the brick of ``spec``; LinkError with :func:`link_help` if it is silent."""
    from nxtsim.errors import LinkError
    from nxtsim.link.client import LcpClient
    from nxtsim.link.lcp import KeepAlive
    from nxtsim.link.transport import open_transport, parse_brick_spec

    try:
        client = LcpClient(open_transport(parse_brick_spec(spec)))
        client.transact([KeepAlive()])  # is anyone there? (and keep the brick awake)
    except LinkError as exc:
        raise LinkError(f"{exc}\n{link_help(spec)}") from None
    return client


def read_program_file(path: str | Path) -> bytes:
    """The bytes of the local file to upload, read through the safe reader (a missing file, a
    pipe, a device or a file larger than any brick's flash is refused, before any link opens)."""
    from nxtsim.errors import RunError
    from nxtsim.files import path_exists, read_binary_file, short_path

    if not path_exists(path, "file to upload", RunError):
        raise RunError(f"{short_path(path)}: no such file to upload")
    return read_binary_file(path, "file to upload", RunError, MAX_UPLOAD_BYTES)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="the file to copy (e.g. wander1.rxe)")
    add_brick_argument(parser)
    parser.add_argument(
        "--name", help="its name on the brick (default: the file's name; at most 15.3 characters)"
    )


def run(args: argparse.Namespace) -> int:
    from nxtsim.link.remote_files import brick_name, upload_file

    path = Path(args.file)
    data = read_program_file(path)
    name = brick_name(args.name or path.name)
    client = open_link(args.brick)
    try:
        replaced = upload_file(client, name, data)
    finally:
        client.close()
    print(
        f"uploaded {path} ({len(data)} bytes) to {args.brick} as {name}"
        + (" (replacing the file of that name)" if replaced else "")
    )
    return 0
