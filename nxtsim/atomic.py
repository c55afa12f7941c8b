"""Writing output files safely: whole or not at all, and a clear line when a write fails.

:func:`write_atomic` writes a file through a temporary file of a unique name in the same folder,
renamed over the old file only once every byte is on the disk: a full disk, a file-size limit or
an interruption leave the old file as it was and no temporary behind. :func:`replaced` does the
same for writers that need a file name (ffmpeg). :func:`check_output_file` refuses, before any
work is done, an output that cannot be a file (a folder, a device, the wrong suffix).

A write that fails raises :class:`OSError` naming the output (never its temporary file);
:func:`writing` adds the name to an OSError raised without one (a file object's ``write`` on a
full disk), and :func:`describe_os_error` is the one line the command line prints for it.
"""

from __future__ import annotations

import errno
import io
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from nxtsim.errors import NxtsimError, OutputError
from nxtsim.files import short_path

__all__ = [
    "write_atomic",
    "replaced",
    "check_output_file",
    "writing",
    "with_filename",
    "describe_os_error",
    "short_path",
    "save_figure",
]

_UMASK = os.umask(0)  # read once (it can only be read by setting it), then put back
os.umask(_UMASK)
#: errors that mean the data could not be stored (as opposed to a path that cannot be opened)
WRITE_ERRNOS = {errno.ENOSPC, errno.EFBIG, errno.EIO, errno.EROFS, getattr(errno, "EDQUOT", -1)}


def with_filename(exc: OSError, path: str | os.PathLike, always: bool = False) -> OSError:
    """``exc`` naming ``path`` if it names no file (a file object's write on a full disk) or
    ``always`` (it names a temporary file); the subclass follows the errno."""
    if exc.filename is not None and not always:
        return exc
    if exc.errno is None:
        return OSError(errno.EIO, str(exc), os.fspath(path))
    return OSError(exc.errno, exc.strerror or str(exc), os.fspath(path))


@contextmanager
def writing(path: str | os.PathLike) -> Iterator[None]:
    """Around the writes of ``path``: an OSError raised there names ``path``."""
    try:
        yield
    except OSError as exc:
        raise with_filename(exc, path) from None


def describe_os_error(exc: OSError) -> str:
    """The one-line message of an OSError: the file, what failed, and the system's reason."""
    reason = exc.strerror or str(exc)
    if exc.filename is None:
        return f"cannot write the output: {reason}" if exc.errno in WRITE_ERRNOS else reason
    shown = short_path(exc.filename)
    if exc.errno in WRITE_ERRNOS:
        return f"cannot write {shown}: {reason}"
    return f"{shown}: {reason}"


def _target(path: Path, error: type[NxtsimError] = OutputError) -> Path:
    """The file a write of ``path`` replaces: the file a symbolic link names, if it is one;
    refuses a folder, a device or another special file (a write must not replace those)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return path  # a new file (or a link to a file yet to be made: it replaces the link)
    except OSError as exc:
        raise with_filename(exc, path) from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{short_path(path)}: it is a folder, not a file: name a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{short_path(path)}: it is a device or other special file: name a file")
    return Path(os.path.realpath(path))


def check_output_file(
    path: str | os.PathLike,
    flag: str,
    suffix: str | None = None,
    error: type[NxtsimError] = OutputError,
) -> Path:
    """Refuse, before any work, an output ``path`` (given with ``flag``, e.g. ``--out``) that
    does not end in ``suffix`` or cannot be a file; returns it as a Path."""
    path = Path(path)
    if suffix is not None and path.suffix.lower() != suffix:
        raise error(
            f"{flag} {short_path(path)}: the file name must end in {suffix} "
            f"(e.g. {flag} {path.stem or 'model'}{suffix})"
        )
    _target(path, error)
    return path


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def write_atomic(path: str | os.PathLike, data: str | bytes, durable: bool = True) -> Path:
    """Write ``data`` (text is UTF-8) to ``path`` all at once: readers see the old file or the
    new one, never a part. The temporary file has a unique name, so two writers never share it;
    on any failure it is removed, the old file is left intact, and the OSError names ``path``.
    ``durable`` syncs the data to the disk before the rename (a power cut keeps the old file or
    the new one); a file that can be made again (timing.json) skips that wait."""
    with replaced(path) as tmp:
        fd = os.open(tmp, os.O_WRONLY)
        try:
            _write_all(fd, data.encode("utf-8") if isinstance(data, str) else data)
            if durable:
                os.fsync(fd)
        finally:
            os.close(fd)
    return Path(path)


@contextmanager
def replaced(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary file beside ``path`` for the caller to write; renamed over ``path`` when the
    block ends normally, removed when it raises (an OSError then names ``path``)."""
    path = Path(path)
    target = _target(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp" + target.suffix,
                                   dir=target.parent)  # fmt: skip
        os.close(fd)
    except OSError as exc:  # it names the temporary file: name the output instead
        raise with_filename(exc, path, always=True) from None
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # the permissions of any file the user creates
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise with_filename(exc, path, always=exc.filename in (None, tmp)) from None
        raise


def save_figure(fig, path: str | os.PathLike, **savefig: object) -> Path:
    """Save the Matplotlib figure ``fig`` to ``path`` (its suffix is the format), atomically."""
    data = io.BytesIO()
    fig.savefig(data, format=Path(path).suffix.lstrip(".").lower() or "png", **savefig)
    return write_atomic(path, data.getvalue())
