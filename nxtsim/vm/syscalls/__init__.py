"""SYSCALL: the firmware's system calls, ids as in LEGO 1.29's table (``c_cmd.c:159-211``).

Each implementation takes the VM and the ids of the argument cluster's members, in the order the
firmware's wrapper documents (``ArgV[0]`` is the result). Modelled: the file system, sound
(tones and files, logged), the LCD, the buttons, the low-speed port, RandomNumber, GetStartTick,
KeepAlive, the mailboxes (MessageWrite/MessageRead) and IOMapRead/IOMapWrite of the modelled
modules (:mod:`nxtsim.vm.iomap`). Others (Bluetooth, high speed, datalog, colour sensor, ...) and
the enhanced firmware's ids (48 and above) stop loading with a message naming them.
"""

from __future__ import annotations

from nxtsim.errors import ProgramError
from nxtsim.vm.syscalls.devices import DEVICE_CALLS, ButtonScript, SyscallState
from nxtsim.vm.syscalls.display import DISPLAY_CALLS
from nxtsim.vm.syscalls.files import FILE_CALLS
from nxtsim.vm.syscalls.iomap import IOMAP_CALLS
from nxtsim.vm.syscalls.messages import MESSAGE_CALLS
from nxtsim.vm.syscalls.sound import SOUND_CALLS

__all__ = ["build_syscall", "SyscallState", "ButtonScript", "SYSCALL_NAMES"]

SYSCALL_NAMES = (
    "FileOpenRead", "FileOpenWrite", "FileOpenAppend", "FileRead", "FileWrite", "FileClose",
    "FileResolveHandle", "FileRename", "FileDelete", "SoundPlayFile", "SoundPlayTone",
    "SoundGetState", "SoundSetState", "DrawText", "DrawPoint", "DrawLine", "DrawCircle",
    "DrawRect", "DrawPicture", "SetScreenMode", "ReadButton", "CommLSWrite", "CommLSRead",
    "CommLSCheckStatus", "RandomNumber", "GetStartTick", "MessageWrite", "MessageRead",
    "CommBTCheckStatus", "CommBTWrite", "CommBTRead", "KeepAlive", "IOMapRead", "IOMapWrite",
    "ColorSensorRead", "CommBTOnOff", "CommBTConnection", "CommHSWrite", "CommHSRead",
    "CommHSCheckStatus", "ReadSemData", "WriteSemData", "ComputeCalibValue",
    "UpdateCalibCacheInfo", "DatalogWrite", "DatalogGetTimes", "SetSleepTimeout", "ListFiles",
)  # fmt: skip
_CALLS = {**FILE_CALLS, **DISPLAY_CALLS, **DEVICE_CALLS, **SOUND_CALLS, **MESSAGE_CALLS,
          **IOMAP_CALLS}  # fmt: skip


def build_syscall(vm, sid: int, members: list[int], nxt: int, where: str):
    """The closure of ``syscall sid, cluster`` (its members' ids in ``members``)."""
    if sid >= len(SYSCALL_NAMES):
        raise ProgramError(
            f"{where}: syscall {sid} is an enhanced-firmware (NBC -EF) system call; the virtual "
            "NXT runs the standard firmware 1.29 only (syscalls 0-47): compile without -EF"
        )
    name = SYSCALL_NAMES[sid]
    impl = _CALLS.get(name)
    if impl is None:
        raise ProgramError(
            f"{where}: syscall {sid} ({name}) is not modelled by the virtual NXT; modelled: "
            + ", ".join(n for n in SYSCALL_NAMES if n in _CALLS)
        )
    fn, n_args = impl
    if len(members) < n_args:
        raise ProgramError(
            f"{where}: syscall {name} needs a cluster of {n_args} members, got {len(members)}"
        )

    def syscall():
        fn(vm, members)
        return nxt

    return syscall
