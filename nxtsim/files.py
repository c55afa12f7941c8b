"""Reading the files a user hands to nxtsim, safely: arena, robot, model and run-folder files.

Every loader goes through these functions, so that every one refuses the same bad inputs before it
reads a byte: a device or a pipe (``/dev/zero`` would fill the memory, a FIFO would wait forever),
a directory, a file larger than any real input, a path longer than the system allows, or text that
is not UTF-8. A file is opened without blocking and checked on its open descriptor, so a pipe put
in its place after a check cannot hang the reader either. A run folder's own files are never
read through a symbolic link (:func:`run_folder_file`): a resume writes to them, and must never
write to a file outside the folder. TOML is parsed here too, so that a pathological nesting depth
gives a clear error instead of a RecursionError.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

from nxtsim.errors import NxtsimError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "MAX_INPUT_BYTES",
    "MAX_LOG_BYTES",
    "SHOWN_PATH_CHARS",
    "short_path",
    "os_reason",
    "parse_json_object",
    "path_exists",
    "open_regular_file",
    "check_regular_file",
    "read_text_file",
    "read_binary_file",
    "utf8_lines",
    "run_folder_file",
    "read_run_folder_text",
    "parse_toml",
    "read_toml_file",
    "looks_like_path",
    "parse_json_object",
]

MAX_INPUT_BYTES = 4 * 1024 * 1024  # 4 MiB: the largest arena, robot or JSON file nxtsim reads
MAX_LOG_BYTES = 2 * 1024**3  # 2 GiB: a steps.csv of some ten million steps
SHOWN_PATH_CHARS = 120  # characters of a path shown in a message (PATH_MAX is 4096)
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)


def short_path(path: str | Path) -> str:
    """``path`` as text, shortened in the middle when it is too long to show on one line."""
    text = str(path)
    if len(text) <= SHOWN_PATH_CHARS:
        return text
    half = SHOWN_PATH_CHARS // 2
    return f"{text[:half]}...{text[-half:]} ({len(text)} characters)"


def os_reason(exc: OSError) -> str:
    """What an OSError means, in a few words a user can act on."""
    if exc.errno == errno.ENAMETOOLONG:
        return "the path is longer than the system allows"
    if exc.errno == errno.ELOOP:
        return "it is a symbolic link (or a loop of links)"
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "no permission (read-only)"
    if exc.errno == errno.ENOSPC:
        return "no space left on the device"
    return exc.strerror or str(exc)


def parse_json_object(text: str, shown: str, error: type[NxtsimError]) -> dict[str, Any]:
    """The JSON object ``text`` (a run folder's summary, options or checkpoint); ``error`` names
    ``shown`` when it is not JSON or not an object."""
    import json

    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{shown}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise error(f"{shown}: expected a JSON object, not a {type(data).__name__}")
    return data


def path_exists(path: str | Path, what: str, error: type[NxtsimError]) -> bool:
    """True if something is at ``path`` (a dangling link counts), False if nothing is; ``error``
    when the system cannot even look (a path too long, a component that is not a folder...)."""
    try:
        os.lstat(path)
    except FileNotFoundError:
        return False
    except NotADirectoryError:
        return False
    except OSError as exc:
        raise error(f"{short_path(path)}: cannot read the {what}: {os_reason(exc)}") from None
    return True


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    return "a device, pipe or socket"


def open_regular_file(
    path: str | Path,
    what: str,
    error: type[NxtsimError],
    max_bytes: int = MAX_INPUT_BYTES,
    *,
    follow_links: bool = True,
) -> BinaryIO:
    """``path`` opened for reading in binary, once it is known to be a regular file of at most
    ``max_bytes``; ``error`` names it as ``what`` otherwise.

    The file is opened without blocking (a FIFO does not wait for a writer) and checked on its
    descriptor, so nothing put in its place after a check can hang the reader. With
    ``follow_links`` False a symbolic link is refused (a run folder's own files)."""
    shown = short_path(path)
    flags = os.O_RDONLY | _NONBLOCK | (0 if follow_links else _NOFOLLOW)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if exc.errno == errno.ENXIO:  # a socket
            raise error(
                f"{shown}: cannot read the {what}: it is a socket, not a regular file"
            ) from None
        if exc.errno == errno.ELOOP and not follow_links:
            raise error(
                f"{shown}: cannot read the {what}: it is a symbolic link; a run folder's files "
                "must be its own (nxtsim never follows a link out of a run folder)"
            ) from None
        raise error(f"{shown}: cannot read the {what}: {os_reason(exc)}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(
                f"{shown}: cannot read the {what}: it is {_kind(info.st_mode)}, not a regular file"
            )
        if info.st_size > max_bytes:
            raise error(
                f"{shown}: the {what} is {info.st_size:,} bytes: larger than the {max_bytes:,} "
                "bytes any such file needs"
            )
        if _NONBLOCK:
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def check_regular_file(
    path: str | Path,
    what: str,
    error: type[NxtsimError],
    max_bytes: int = MAX_INPUT_BYTES,
    *,
    follow_links: bool = True,
) -> int:
    """The size of ``path`` once it is known to be a regular file of at most ``max_bytes`` (see
    :func:`open_regular_file`): call it before a reader that opens the path itself."""
    with open_regular_file(path, what, error, max_bytes, follow_links=follow_links) as f:
        return os.fstat(f.fileno()).st_size


def read_binary_file(
    path: str | Path,
    what: str,
    error: type[NxtsimError],
    max_bytes: int = MAX_INPUT_BYTES,
    *,
    follow_links: bool = True,
) -> bytes:
    """The bytes of the regular file ``path`` (at most ``max_bytes``; see
    :func:`open_regular_file`)."""
    with open_regular_file(path, what, error, max_bytes, follow_links=follow_links) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as exc:
            raise error(f"{short_path(path)}: cannot read the {what}: {os_reason(exc)}") from None
    if len(data) > max_bytes:  # it grew after the check
        raise error(f"{short_path(path)}: the {what} is larger than {max_bytes:,} bytes")
    return data


def _not_utf8(path: str | Path, what: str, data: bytes, exc: UnicodeDecodeError) -> str:
    return f"byte {exc.start + 1} is 0x{data[exc.start]:02x}: the {what} is not UTF-8 text"


def read_text_file(
    path: str | Path,
    what: str,
    error: type[NxtsimError],
    max_bytes: int = MAX_INPUT_BYTES,
    *,
    follow_links: bool = True,
) -> str:
    """The UTF-8 text of the regular file ``path``; ``error`` names it as ``what`` otherwise.
    A leading byte-order mark (Windows Notepad saves one) is dropped.

    Refuses, before reading it, anything that is not a regular file and any file larger than
    ``max_bytes`` (see :func:`open_regular_file`).
    """
    data = read_binary_file(path, what, error, max_bytes, follow_links=follow_links)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{short_path(path)}: {_not_utf8(path, what, data, exc)}") from None


def utf8_lines(
    lines: Iterable[bytes], path: str | Path, what: str, error: type[NxtsimError]
) -> Iterator[str]:
    """The lines of a binary file as text, for a line reader (csv): a line that is not UTF-8
    raises ``error`` naming the file and the line."""
    number = 0
    iterator = iter(lines)
    while True:
        number += 1
        try:
            raw = next(iterator)
        except StopIteration:
            return
        except OSError as exc:
            raise error(f"{short_path(path)}: cannot read the {what}: {os_reason(exc)}") from None
        try:
            yield raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise error(
                f"{short_path(path)}: line {number}: {_not_utf8(path, what, raw, exc)}"
            ) from None


def run_folder_file(folder: str | Path, name: str, error: type[NxtsimError]) -> Path | None:
    """``folder/name`` if it is a regular file of the run folder, None if there is none; ``error``
    if it is a symbolic link (nxtsim never follows a link out of a run folder), a folder, a
    device or a pipe."""
    path = Path(folder) / name
    try:
        info = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise error(f"{short_path(path)}: cannot read it: {os_reason(exc)}") from None
    if stat.S_ISLNK(info.st_mode):
        raise error(
            f"{short_path(path)}: it is a symbolic link (to {short_path(os.readlink(path))}); a "
            "run folder's files must be its own: nxtsim never follows a link out of a run folder"
        )
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{short_path(path)}: it is {_kind(info.st_mode)}, not a regular file")
    return path


def read_run_folder_text(
    folder: str | Path,
    name: str,
    what: str,
    error: type[NxtsimError],
    max_bytes: int = MAX_INPUT_BYTES,
) -> str | None:
    """The UTF-8 text of the run folder's file ``name``, None if there is none (see
    :func:`run_folder_file`; a link is refused, never followed)."""
    path = run_folder_file(folder, name, error)
    if path is None:
        return None
    return read_text_file(path, what, error, max_bytes, follow_links=False)


def parse_toml(text: str, source: str, error: type[NxtsimError]) -> dict[str, Any]:
    """The TOML document ``text``; ``error`` names ``source`` and the problem otherwise."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not a valid TOML file: {exc}") from None
    except RecursionError:
        raise error(
            f"{source}: not a valid TOML file: arrays or tables nested too deeply"
        ) from None


def read_toml_file(path: str | Path, what: str, error: type[NxtsimError]) -> dict[str, Any]:
    """:func:`read_text_file` then :func:`parse_toml`."""
    return parse_toml(read_text_file(path, what, error), short_path(path), error)


def looks_like_path(text: str, suffix: str) -> bool:
    """True if ``text`` names a file rather than a built-in: it has a folder separator or ``suffix``.

    Built-in names win otherwise, so that a file called ``A`` in the working folder never silently
    replaces built-in arena A (write ``./A`` to mean the file).
    """
    seps = {"/", os.sep} | ({os.altsep} if os.altsep else set())
    return any(s in text for s in seps) or text.lower().endswith(suffix)
