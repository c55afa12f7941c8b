"""The emulated brick's file system: what LCP's system commands see.

Flash for user files is about ``FLASH_BYTES`` (128 KB); names are at most 15.3 characters, as on
the brick (``wander1.rxe``, ``wander1.log``). Up to ``MAX_HANDLES`` files are open at once. A file
opened for writing declares its size; it is stored when closed. Every refusal is a status the brick
answers (``FILE_EXISTS``, ``NO_SPACE``, ``FILE_NOT_FOUND``, ``ILLEGAL_FILE_NAME`` ...).
"""

from __future__ import annotations

import fnmatch
import re
from dataclasses import dataclass, field

from nxtsim.link import system as sc
from nxtsim.link.direct import Command
from nxtsim.link.direct_replies import Reply
from nxtsim.link.telegram import Status

__all__ = ["FLASH_BYTES", "MAX_HANDLES", "BrickFileSystem", "valid_brick_name"]

FLASH_BYTES = 128 * 1024  # bytes of flash for user files (issue 11: "the brick's ~128 KB limit")
MAX_HANDLES = 16  # files open at once
_NAME = re.compile(r"^[A-Za-z0-9_\-]{1,15}\.[A-Za-z0-9_]{1,3}$")
_PATTERN = re.compile(r"^[A-Za-z0-9_\-*]{1,15}\.[A-Za-z0-9_*]{1,3}$")


def valid_brick_name(name: str) -> bool:
    """True if ``name`` is a brick file name: at most 15 characters, a dot, at most 3."""
    return bool(_NAME.match(name))


@dataclass
class _Open:
    name: str
    writing: bool
    size: int  # bytes declared (writing) or stored (reading)
    data: bytearray = field(default_factory=bytearray)
    pos: int = 0  # read position
    data_file: bool = False  # opened with OPENWRITEDATA / OPENAPPENDDATA


class BrickFileSystem:
    """Files by name (``files``: name -> bytes, which a running program may also write), and the
    handles of the system commands."""

    def __init__(self, capacity: int = FLASH_BYTES) -> None:
        self.capacity = int(capacity)
        self.files: dict[str, bytes] = {}
        #: data files (OPENWRITEDATA) and the room each was created with, in bytes
        self.data_sizes: dict[str, int] = {}
        self._open: dict[int, _Open] = {}
        self._finds: dict[int, list[str]] = {}

    def used(self) -> int:
        """Bytes stored (a data file counts the room it was created with), and reserved by files
        open for writing."""
        reserved = sum(
            h.size for h in self._open.values() if h.writing and h.name not in self.files
        )
        stored = sum(max(len(v), self.data_sizes.get(n, 0)) for n, v in self.files.items())
        return stored + reserved

    def free_bytes(self) -> int:
        """Free user flash (GETDEVICEINFO, Loader.mod's FreeUserFlash)."""
        return max(0, self.capacity - self.used())

    def _handle(self) -> int | None:
        for h in range(MAX_HANDLES):
            if h not in self._open and h not in self._finds:
                return h
        return None

    def execute(self, c: Command) -> Reply:
        """The reply to system command ``c``."""
        handler = {
            sc.OpenWrite: self._open_write,
            sc.Write: self._write,
            sc.Close: self._close,
            sc.OpenRead: self._open_read,
            sc.Read: self._read,
            sc.Delete: self._delete,
            sc.FindFirst: self._find_first,
            sc.FindNext: self._find_next,
        }[type(c)]
        return handler(c)

    def _open_write(self, c: sc.OpenWrite) -> Reply:
        return sc.OpenWriteReply(*self.open_write(c.name, c.size))

    def open_write(self, name: str, size: int, data_file: bool = False) -> tuple[int, int]:
        """OPEN WRITE (or OPENWRITEDATA with ``data_file``): (status, handle)."""
        if not valid_brick_name(name):
            return Status.ILLEGAL_FILE_NAME, 0
        if name in self.files or any(h.name == name for h in self._open.values()):
            return Status.FILE_EXISTS, 0
        if self.used() + size > self.capacity:
            return Status.NO_SPACE, 0
        h = self._handle()
        if h is None:
            return Status.NO_MORE_HANDLES, 0
        self._open[h] = _Open(name, True, size, data_file=data_file)
        return Status.SUCCESS, h

    def open_append(self, name: str) -> tuple[int, int, int]:
        """OPENAPPENDDATA: (status, handle, room left in bytes). Only a data file with room left
        opens (0x8D APPEND_NOT_POSSIBLE, 0x8E FILE_FULL, 0x8B FILE_BUSY, as ``dLoaderOpenAppend``)."""
        if not valid_brick_name(name):
            return Status.ILLEGAL_FILE_NAME, 0, 0
        data = self.files.get(name)
        if data is None:
            return Status.FILE_NOT_FOUND, 0, 0
        if any(h.name == name for h in self._open.values()):
            return Status.FILE_BUSY, 0, 0
        if name not in self.data_sizes:
            return Status.APPEND_NOT_POSSIBLE, 0, 0
        room = self.data_sizes[name] - len(data)
        if room <= 0:
            return Status.FILE_FULL, 0, 0
        h = self._handle()
        if h is None:
            return Status.NO_MORE_HANDLES, 0, 0
        self._open[h] = _Open(name, True, self.data_sizes[name], bytearray(data), data_file=True)
        return Status.SUCCESS, h, room

    def crop(self, handle: int) -> int:
        """CROPDATAFILE: the data file open on ``handle`` keeps only the bytes written."""
        f = self._open.get(handle)
        if f is None or not f.writing or not f.data_file:
            return Status.ILLEGAL_HANDLE
        f.size = len(f.data)
        return Status.SUCCESS

    def delete_all(self) -> None:
        """DELETEUSERFLASH: every file and handle goes."""
        self.files.clear()
        self.data_sizes.clear()
        self._open.clear()
        self._finds.clear()

    def _write(self, c: sc.Write) -> Reply:
        f = self._open.get(c.handle)
        if f is None or not f.writing:
            return sc.WriteReply(Status.ILLEGAL_HANDLE, c.handle)
        room = f.size - len(f.data)
        chunk = c.data[:room]
        f.data += chunk
        status = Status.SUCCESS if len(chunk) == len(c.data) else Status.FILE_FULL
        return sc.WriteReply(status, c.handle, len(chunk))

    def _close(self, c: sc.Close) -> Reply:
        if c.handle in self._finds:
            del self._finds[c.handle]
            return sc.CloseReply(Status.SUCCESS, c.handle)
        f = self._open.pop(c.handle, None)
        if f is None:
            return sc.CloseReply(Status.HANDLE_ALREADY_CLOSED, c.handle)
        if f.writing:
            self.files[f.name] = bytes(f.data)
            if f.data_file:
                self.data_sizes[f.name] = f.size
        return sc.CloseReply(Status.SUCCESS, c.handle)

    def _open_read(self, c: sc.OpenRead) -> Reply:
        if not valid_brick_name(c.name):
            return sc.OpenReadReply(Status.ILLEGAL_FILE_NAME)
        data = self.files.get(c.name)
        if data is None:
            return sc.OpenReadReply(Status.FILE_NOT_FOUND)
        h = self._handle()
        if h is None:
            return sc.OpenReadReply(Status.NO_MORE_HANDLES)
        self._open[h] = _Open(c.name, False, len(data), bytearray(data))
        return sc.OpenReadReply(Status.SUCCESS, h, len(data))

    def _read(self, c: sc.Read) -> Reply:
        f = self._open.get(c.handle)
        if f is None or f.writing:
            return sc.ReadReply(Status.ILLEGAL_HANDLE, c.handle)
        chunk = bytes(f.data[f.pos : f.pos + c.length])
        f.pos += len(chunk)
        status = Status.SUCCESS if len(chunk) == c.length else Status.END_OF_FILE
        return sc.ReadReply(status, c.handle, chunk)

    def _delete(self, c: sc.Delete) -> Reply:
        if not valid_brick_name(c.name):
            return sc.DeleteReply(Status.ILLEGAL_FILE_NAME, c.name)
        if any(h.name == c.name for h in self._open.values()):
            return sc.DeleteReply(Status.FILE_BUSY, c.name)
        if self.files.pop(c.name, None) is None:
            return sc.DeleteReply(Status.FILE_NOT_FOUND, c.name)
        self.data_sizes.pop(c.name, None)
        return sc.DeleteReply(Status.SUCCESS, c.name)

    def _find_first(self, c: sc.FindFirst) -> Reply:
        if not _PATTERN.match(c.pattern):
            return sc.FindFirstReply(Status.ILLEGAL_FILE_NAME)
        names = sorted(n for n in self.files if fnmatch.fnmatchcase(n, c.pattern))
        if not names:
            return sc.FindFirstReply(Status.FILE_NOT_FOUND)
        h = self._handle()
        if h is None:
            return sc.FindFirstReply(Status.NO_MORE_HANDLES)
        self._finds[h] = names[1:]
        return sc.FindFirstReply(Status.SUCCESS, h, names[0], len(self.files[names[0]]))

    def _find_next(self, c: sc.FindNext) -> Reply:
        left = self._finds.get(c.handle)
        if left is None:
            return sc.FindNextReply(Status.ILLEGAL_HANDLE, c.handle)
        while left and left[0] not in self.files:
            left.pop(0)  # deleted since the search began
        if not left:  # the handle stays open until CLOSE, as nxt-python expects
            return sc.FindNextReply(Status.FILE_NOT_FOUND, c.handle)
        name = left.pop(0)
        return sc.FindNextReply(Status.SUCCESS, c.handle, name, len(self.files[name]))
