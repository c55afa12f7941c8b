"""The one small hierarchy of errors nxtsim raises for things a user can fix.

Every message says what is wrong, where (file, field, line, port, value) and what is allowed.
The command line prints ``error: <message>`` for these and exits with status 2, never a traceback.
"""

from __future__ import annotations

__all__ = [
    "value_text",
    "exception_text",
    "NxtsimError",
    "ArenaError",
    "RobotConfigError",
    "PortError",
    "ControllerError",
    "RunError",
    "OptionError",
    "ModelError",
    "CalibrationError",
    "ProtocolError",
    "LinkError",
    "DisplayError",
    "ProgramError",
    "OutputError",
]


class NxtsimError(Exception):
    """Base class of every error meant for the user rather than for a developer."""


class ArenaError(NxtsimError):
    """An arena file or Arena object is invalid (names the file, field and what is allowed)."""


class RobotConfigError(NxtsimError):
    """A robot description has an unknown key, a wrong type or a value out of range."""


class PortError(NxtsimError):
    """A Brick call named a port that does not exist or has nothing attached."""


class ControllerError(NxtsimError):
    """A controller could not be found or loaded, or one of its methods misbehaved."""


class RunError(NxtsimError):
    """A run directory, checkpoint or run option is unusable."""


class OptionError(RunError):
    """A run option is unknown or out of range. ``parameter`` names it as the library does
    (``epsilon``, ``alpha_schedule``); the command line shows its flag instead (``--epsilon``)."""

    def __init__(self, parameter: str, requirement: str, value: object):
        self.parameter, self.requirement, self.value = parameter, requirement, value
        super().__init__(self.describe(parameter))

    def describe(self, name: str) -> str:
        """The message with the option called ``name`` (a parameter name or a CLI flag)."""
        return f"{name} {self.requirement}, got {self.value!r}"


class ModelError(NxtsimError):
    """An off-line model file or its inputs are invalid."""


class CalibrationError(ModelError):
    """Run logs cannot calibrate the robot: a folder without its steps.csv, too few steps or
    contacts to fit, columns that do not say what the fit needs (names the file and the fix)."""


class ProtocolError(NxtsimError):
    """A LEGO direct-command telegram is malformed (names the byte and what was expected)."""


class LinkError(NxtsimError):
    """The serial or TCP link to a brick failed, timed out or was lost."""


class DisplayError(NxtsimError):
    """No display is available for a window; says how to run headless or record instead."""


class ProgramError(NxtsimError):
    """A brick program (.rxe/.nxc) cannot be loaded or stopped with a firmware error (names the
    file, the section or instruction, and what the firmware allows)."""


class OutputError(NxtsimError):
    """An output file cannot be written there (a folder, a device, the wrong suffix)."""


def value_text(v: object, limit: int = 80) -> str:
    """``repr(v)``, at most ``limit`` characters, and never an exception of its own (a controller's
    value may have a ``__repr__`` that raises)."""
    try:
        text = repr(v)
    except KeyboardInterrupt:
        raise
    except BaseException:  # noqa: BLE001 - a value whose repr fails
        text = f"a {type(v).__name__} (whose repr() fails)"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def exception_text(exc: BaseException) -> str:
    """``Type: message`` of an exception a controller raised, even when its ``__str__`` raises."""
    try:
        message = str(exc)
    except KeyboardInterrupt:
        raise
    except BaseException:  # noqa: BLE001 - an exception whose str() fails
        message = "(its message cannot be shown: str() of it fails)"
    message = message if len(message) <= 300 else message[:297] + "..."
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__
