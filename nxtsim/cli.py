"""The ``nxtsim`` command line: one sub-command per module in :mod:`nxtsim.commands`.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``,
and imports anything heavy inside ``run`` so that ``nxtsim --help`` stays fast. Errors from
:mod:`nxtsim.errors` are printed as one line, ``error: ...``, with exit status 2; so is an OSError
that reaches this level (an output that cannot be written: a full disk), named by
:func:`nxtsim.atomic.describe_os_error` with the file and the system's reason.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from nxtsim import commands
from nxtsim.errors import NxtsimError

__all__ = ["main", "build_parser"]

#: the order commands are listed in ``nxtsim --help``; modules not named here follow alphabetically
_ORDER = [
    "run",
    "view",
    "replay",
    "edit",
    "arenas",
    "controllers",
    "collect",
    "model",
    "solve",
    "sweep",
    "analyze",
    "reproduce",
    "serve",
    "bench",
]


def _command_modules() -> list:
    names = [m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")]
    names.sort(key=lambda n: (_ORDER.index(n) if n in _ORDER else len(_ORDER), n))
    return [importlib.import_module(f"{commands.__name__}.{n}") for n in names]


def version_text() -> str:
    """Two lines: nxtsim's version; python's, pymunk's, Chipmunk's, numpy's (and numba's).

    Imported only when asked for (``nxtsim --help`` stays fast); numba is not imported at all,
    its installed version is read from its metadata."""
    from importlib.metadata import PackageNotFoundError, version

    import numpy
    import pymunk

    try:
        own = version("nxtsim")
    except PackageNotFoundError:  # run from a source tree that is not installed
        own = "(not installed)"
    parts = [f"python {sys.version.split()[0]}", f"pymunk {pymunk.version}",
             f"Chipmunk {pymunk.chipmunk_version}", f"numpy {numpy.__version__}"]  # fmt: skip
    try:
        parts.append(f"numba {version('numba')}")
    except PackageNotFoundError:
        pass
    return f"nxtsim {own}\n" + ", ".join(parts)


class _VersionAction(argparse.Action):
    """``nxtsim --version``: print :func:`version_text` and exit."""

    def __init__(
        self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None
    ):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(version_text())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="nxtsim",
        description="Q-learning on LEGO Mindstorms NXT robots: simulate, learn, study, view, "
        "and drive the real brick.",
    )
    parser.add_argument(
        "--version",
        action=_VersionAction,
        help="print nxtsim's version and those of python, pymunk, Chipmunk, numpy and numba",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _command_modules():
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``nxtsim`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        argv = ["run"]  # the embedded default: wander-1 in arena A
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        status = int(args._run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows up here for buffered output
        return status
    except BrokenPipeError:
        return _output_closed()
    except NxtsimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a file-size limit, a folder removed under us...
        from nxtsim.atomic import describe_os_error

        print(f"error: {describe_os_error(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _output_closed() -> int:
    """The reader of our output went away (``nxtsim arenas | head -1``): stop quietly.

    Standard output is pointed at the null device so that the interpreter's final flush does not
    report the broken pipe again; the status is the shell's for a process ended by SIGPIPE.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return 128 + 13  # SIGPIPE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
