"""What a brick program's run puts on the virtual brick before the program starts: data files
(``--file PATH``, as a download from the PC would) and mailbox messages (``--message BOX:TEXT``,
as a PC's MESSAGEWRITE would)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from nxtsim.errors import RunError
from nxtsim.files import read_binary_file
from nxtsim.robot.mailboxes import MAX_MESSAGE_BYTES, QUEUE_COUNT, Mailboxes
from nxtsim.vm.files import USER_FLASH_BYTES

__all__ = ["BrickInputs", "load_data_files", "parse_messages"]


@dataclass(frozen=True)
class BrickInputs:
    """What a program run gives the virtual brick, and how it logs it: the button script
    (``"120:right,300:enter"``), data files put on the brick first (``--file``), messages queued
    in its mailboxes first (``"BOX:TEXT"``, ``--message``), the trace mode (``"bounded"`` or
    ``"full"``, ``--trace``)."""

    buttons: str | None = None
    files: tuple[str | Path, ...] = ()
    messages: tuple[str, ...] = ()
    trace: str = "bounded"


def load_data_files(paths: Iterable[str | Path]) -> dict[str, bytes]:
    """name on the brick (the file's own name) -> its bytes, for each ``--file`` path; a missing,
    special or too large file, or two files of one name, is a RunError naming it."""
    out: dict[str, bytes] = {}
    for path in paths or ():
        p = Path(path)
        data = read_binary_file(p, "data file for the brick (--file)", RunError, USER_FLASH_BYTES)
        if p.name in out:
            raise RunError(f"--file {path}: a second file named {p.name} (names are one folder)")
        out[p.name] = data
    return out


def parse_messages(messages: Iterable[str], mailboxes: Mailboxes | None = None) -> Mailboxes:
    """The mailboxes with each ``BOX:TEXT`` queued in order (``mailboxes``, else new ones)."""
    boxes = mailboxes if mailboxes is not None else Mailboxes()
    for item in messages or ():
        box_text, sep, text = str(item).partition(":")
        try:
            box = int(box_text)
        except ValueError:
            box = -1
        if not sep or not 0 <= box < QUEUE_COUNT:
            raise RunError(
                f"--message {item!r}: write BOX:TEXT with BOX a mailbox 0-{QUEUE_COUNT - 1} "
                "(0-9 are the program's inboxes), e.g. --message 0:go"
            )
        try:
            data = text.encode("ascii") + b"\0"
        except UnicodeEncodeError:
            raise RunError(f"--message {item!r}: the brick's messages are ASCII text") from None
        if len(data) > MAX_MESSAGE_BYTES:
            raise RunError(
                f"--message {item!r}: {len(data) - 1} characters; a message holds at most "
                f"{MAX_MESSAGE_BYTES - 1} (firmware 1.29)"
            )
        boxes.write(box, data)
    return boxes
