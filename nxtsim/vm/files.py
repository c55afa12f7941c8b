"""The brick's flash file system as a program sees it: create, open, read, write, close, delete,
rename, with the brick's limits.

Limits from LEGO's firmware (``d_loader.h``): 122,112 bytes of user flash (``SIZEOFUSERFLASH``),
files stored in 256-byte sectors with a 36-byte header, names of at most 19 characters
(15.3), 16 open handles. Status codes are the loader's (NBC ``uNXTConstants.pas``). The files live
in a ``dict`` name -> bytes that the caller may share (the emulated brick's own files); when a
folder is given, every closed file is written there at once.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

__all__ = ["BrickFiles", "USER_FLASH_BYTES", "SUCCESS", "NOSPACE", "FILENOTFOUND", "EOFEXSPECTED"]

USER_FLASH_BYTES = 122_112  # SIZEOFUSERFLASH: 0x140000 - 512 - 0x122100
SECTOR_BYTES = 256  # SECTORSIZE
FILE_HEADER_BYTES = 36  # HEADERFIXEDSIZE: name (20) + 4 + 4 + 4 + 2 + 2
FILENAME_LENGTH = 19  # characters, without the NUL
MAX_HANDLES = 16
SUCCESS, NOMOREHANDLES, NOSPACE, EOFEXSPECTED = 0x0000, 0x8100, 0x8200, 0x8400
ENDOFFILE, FILENOTFOUND, HANDLEALREADYCLOSED, FILEISBUSY = 0x8500, 0x8700, 0x8800, 0x8B00
FILE_EXISTS, ILLEGALFILENAME, ILLEGALHANDLE = 0x8F00, 0x9200, 0x9300
_NAME_RE = re.compile(r"^[A-Za-z0-9_\-]{1,15}\.[A-Za-z0-9_\-]{1,3}$")


def _sectors(size: int) -> int:
    return math.ceil((size + FILE_HEADER_BYTES) / SECTOR_BYTES) * SECTOR_BYTES


class BrickFiles:
    """Files by name with the flash's capacity; handles for the program's open files."""

    def __init__(self, files: dict[str, bytes] | None = None, folder: str | Path | None = None):
        self.files: dict[str, bytes] = files if files is not None else {}
        self.folder = Path(folder) if folder is not None else None
        self.handles: dict[int, list] = {}  # handle -> [name, mode, data bytearray, size, pos]
        self.written: dict[str, int] = {}
        self.warnings: list[str] = []

    # ------------------------------------------------------------------ capacity
    def used_bytes(self) -> int:
        """Flash taken by every file (whole sectors with headers), open files at their size."""
        sizes = {n: len(b) for n, b in self.files.items()}
        for name, mode, _data, size, _pos in self.handles.values():
            if mode == "w":
                sizes[name] = size
        return sum(_sectors(s) for s in sizes.values())

    def free_bytes(self) -> int:
        """What ``FreeMemory`` reports: user flash not taken by files."""
        return max(0, USER_FLASH_BYTES - self.used_bytes())

    def add(self, name: str, data: bytes) -> str | None:
        """Put a whole file on the brick before the program starts (a download); None, or why
        the brick would refuse it (a name of 1-19 printable ASCII characters, the free flash)."""
        if not 1 <= len(name) <= FILENAME_LENGTH or not all(32 <= ord(c) < 127 for c in name):
            return (
                f"the brick's file names are 1-{FILENAME_LENGTH} printable ASCII characters "
                f"(15.3 as NXC writes them), got {name!r}"
            )
        old = self.files.pop(name, None)
        if _sectors(len(data)) > self.free_bytes():
            if old is not None:
                self.files[name] = old
            return (
                f"{name} ({len(data):,} bytes, {_sectors(len(data)):,} in flash sectors) does not "
                f"fit the {self.free_bytes():,} bytes of flash left of {USER_FLASH_BYTES:,}"
            )
        self.files[name] = bytes(data)
        return None

    # ------------------------------------------------------------------ operations
    def _new_handle(self) -> int | None:
        for h in range(MAX_HANDLES):
            if h not in self.handles:
                return h
        return None

    def _busy(self, name: str) -> bool:
        return any(v[0] == name for v in self.handles.values())

    def open_write(self, name: str, size: int, tick: int = 0) -> tuple[int, int]:
        """(status, handle): create ``name`` with room for ``size`` bytes."""
        if not _NAME_RE.match(name):
            return ILLEGALFILENAME, 0
        if name in self.files or self._busy(name):
            return FILE_EXISTS, 0
        h = self._new_handle()
        if h is None:
            return NOMOREHANDLES, 0
        need = _sectors(size)
        if need > USER_FLASH_BYTES - self.used_bytes():
            self.warnings.append(
                f"at {tick} ms: the brick's file system is full: creating {name!r} of {size} "
                f"bytes needs {need} bytes of flash, {self.free_bytes()} of "
                f"{USER_FLASH_BYTES} are free (CreateFile returned NOSPACE, 0x8200)"
            )
            return NOSPACE, 0
        self.handles[h] = [name, "w", bytearray(), size, 0]
        return SUCCESS, h

    def open_append(self, name: str) -> tuple[int, int, int]:
        """(status, handle, bytes remaining) to append to an existing file."""
        if name not in self.files:
            return FILENOTFOUND, 0, 0
        if self._busy(name):
            return FILEISBUSY, 0, 0
        h = self._new_handle()
        if h is None:
            return NOMOREHANDLES, 0, 0
        data = bytearray(self.files.pop(name))
        size = _sectors(len(data)) - FILE_HEADER_BYTES
        self.handles[h] = [name, "w", data, size, len(data)]
        return SUCCESS, h, size - len(data)

    def open_read(self, name: str) -> tuple[int, int, int]:
        """(status, handle, file length)."""
        if name not in self.files:
            return FILENOTFOUND, 0, 0
        h = self._new_handle()
        if h is None:
            return NOMOREHANDLES, 0, 0
        data = bytearray(self.files[name])
        self.handles[h] = [name, "r", data, len(data), 0]
        return SUCCESS, h, len(data)

    def write(self, handle: int, data: bytes, tick: int = 0) -> tuple[int, int]:
        """(status, bytes written); past the file's size only what fits is written."""
        entry = self.handles.get(handle)
        if entry is None or entry[1] != "w":
            return HANDLEALREADYCLOSED, 0
        name, _mode, buf, size, _pos = entry
        room = size - len(buf)
        if len(data) > room:
            buf += data[: max(0, room)]
            self.warnings.append(
                f"at {tick} ms: file {name!r} is full: it was created for {size} bytes and the "
                f"program wrote {len(data) - max(0, room)} bytes more (EOFEXSPECTED, 0x8400)"
            )
            return EOFEXSPECTED, max(0, room)
        buf += data
        return SUCCESS, len(data)

    def read(self, handle: int, count: int) -> tuple[int, bytes]:
        """(status, bytes) read from the current position."""
        entry = self.handles.get(handle)
        if entry is None or entry[1] != "r":
            return HANDLEALREADYCLOSED, b""
        buf, pos = entry[2], entry[4]
        data = bytes(buf[pos : pos + count])
        entry[4] = pos + len(data)
        return (SUCCESS if len(data) == count else ENDOFFILE), data

    def close(self, handle: int) -> int:
        """Close a handle; a written file is kept at the length written (and saved)."""
        if handle >= MAX_HANDLES:
            return ILLEGALHANDLE
        entry = self.handles.pop(handle, None)
        if entry is None:
            return HANDLEALREADYCLOSED
        name, mode, buf = entry[0], entry[1], entry[2]
        if mode == "w":
            self.files[name] = bytes(buf)
            self.written[name] = len(buf)
            self._save(name)
        return SUCCESS

    def delete(self, name: str) -> int:
        """Remove a file (not one that is open)."""
        if name not in self.files:
            return FILENOTFOUND
        if self._busy(name):
            return FILEISBUSY
        del self.files[name]
        self.written.pop(name, None)
        if self.folder is not None and (self.folder / name).exists():
            (self.folder / name).unlink()
        return SUCCESS

    def rename(self, old: str, new: str) -> int:
        """Rename a closed file."""
        if not _NAME_RE.match(new):
            return ILLEGALFILENAME
        if old not in self.files:
            return FILENOTFOUND
        if new in self.files:
            return FILE_EXISTS
        if self._busy(old):
            return FILEISBUSY
        self.files[new] = self.files.pop(old)
        if old in self.written:
            self.written[new] = self.written.pop(old)
        if self.folder is not None:
            if (self.folder / old).exists():
                (self.folder / old).unlink()
            self._save(new)
        return SUCCESS

    def close_all(self) -> None:
        """Close every open handle (the firmware does so when a program ends)."""
        for h in list(self.handles):
            self.close(h)

    def _save(self, name: str) -> None:
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        from nxtsim.atomic import write_atomic

        write_atomic(self.folder / name, self.files[name])
