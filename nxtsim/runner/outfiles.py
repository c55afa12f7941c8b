"""Writing a run folder safely: atomic files, a usable out folder, one run at a time, clear errors.

``summary.json``, ``timing.json``, ``checkpoint.json``, ``run.json`` and the Octave log are written
whole or not at all (:func:`write_atomic`, the one of :mod:`nxtsim.atomic` that every output file
of nxtsim is written with), so a full disk or two resumes at once never leave a 0-byte or half
file. :func:`prepare_out_folder` turns every reason a folder cannot hold a run (a folder holding
files already, a regular file, ``/dev/null``, a read-only place, a name longer than the system
allows) into one line naming the folder; :func:`lock_run_folder` refuses a second nxtsim in the
same folder; :func:`write_failed` is the message of a write that failed during a run (a full disk).
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from nxtsim.atomic import write_atomic
from nxtsim.errors import RunError
from nxtsim.files import os_reason, short_path

__all__ = [
    "write_atomic",
    "prepare_out_folder",
    "lock_run_folder",
    "write_failed",
    "short_path",
    "new_run_dir",
]


def _reason(exc: OSError) -> str:
    """:func:`nxtsim.files.os_reason`, in the words of a write."""
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "no permission to write there (read-only)"
    return os_reason(exc)


def prepare_out_folder(out: Path) -> None:
    """Create the run folder ``out`` (and its parents), or raise one line saying why it cannot
    hold a new run (a run or other files are there already, it is a file, it cannot be
    written): a new run never replaces a file it did not write."""
    shown = short_path(out)
    try:
        if os.path.lexists(out / "steps.csv"):
            raise RunError(
                f"{shown} already holds a run: choose another out folder, or continue it "
                f"with nxtsim run --resume {shown}"
            )
        if out.exists() and not out.is_dir():
            kind = "a file" if out.is_file() else "a device or other special file"
            raise RunError(f"out folder {shown}: it is {kind}, not a folder: name a folder")
        held = sorted(os.listdir(out)) if out.is_dir() else []
        if held:
            more = f" and {len(held) - 3} more" if len(held) > 3 else ""
            raise RunError(
                f"{shown} is not empty (it holds {', '.join(held[:3])}{more}): choose another "
                "out folder, a new or an empty one"
            )
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK | os.X_OK):
            raise RunError(f"out folder {shown}: no permission to write there (read-only)")
    except OSError as exc:
        raise RunError(f"out folder {shown}: cannot create it: {_reason(exc)}") from None


def lock_run_folder(out: Path):
    """Hold an exclusive lock on the folder ``out`` until the returned object is closed; refuse
    when another nxtsim holds it (two runs appending to one steps.csv would interleave rows).
    Creates no file. Returns None where the system has no such locks."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        return None
    try:
        fd = os.open(out, os.O_RDONLY)
    except OSError as exc:
        raise RunError(f"{short_path(out)}: cannot open the run folder: {_reason(exc)}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise RunError(
            f"{short_path(out)}: another nxtsim is running in this folder; wait for it to end"
        ) from None
    return _FolderLock(fd)


class _FolderLock:
    def __init__(self, fd: int):
        self.fd: int | None = fd

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing releases the lock
            self.fd = None


def write_failed(out: Path | None, exc: OSError) -> RunError:
    """The one-line error of a write that failed during a run (a full disk): what failed, that
    the steps logged so far are kept, and how to continue."""
    where = short_path(exc.filename) if exc.filename else short_path(out)
    error = RunError(
        f"cannot write {where}: {_reason(exc)}; the steps logged so far are kept: free some "
        f"space, then continue with: nxtsim run --resume {short_path(out)}"
    )
    error.os_error = exc  # for a caller whose run folder is a temporary one (nxtsim collect)
    return error


def new_run_dir(name: str) -> Path:
    """A folder under ``runs/`` named after ``name`` and the time, that does not exist yet."""
    import time

    stamp = time.strftime("%Y%m%d-%H%M%S")
    for i in range(1000):
        p = Path("runs") / (f"{name}-{stamp}" + (f"-{i}" if i else ""))
        if not p.exists():
            return p
    raise RunError("cannot find a free folder name under runs/")  # pragma: no cover
