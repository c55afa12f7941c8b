"""What the emulated brick answers to the commands beyond motors, sensors, I2C and files:
sound, mailboxes, the datalog, Bluetooth tables, properties, versions, data files, modules and
I/O maps, the brick's name, the poll buffers and the refused ones.

Each answer follows firmware 1.29 (``cCmdHandleRemoteCommands`` in ``c_cmd.c`` for direct
commands, ``cCommInterpreteCmd`` in ``c_comm.c`` for system commands), status codes included:

- MESSAGEWRITE: 0xC0 when the size is 0, over 59 or the message lacks its NUL; 0xEE for a queue
  past 19; 0xEC when no program runs. MESSAGEREAD: 0xEC, 0xEE, 0x40 (empty), else the message.
- PLAYSOUNDFILE and STARTPROGRAM of a missing file: 0xC0 (the firmware checks with FINDFIRST).
- DATALOGREAD: 0xEC without a program, else 0x40 (nothing on this brick writes the datalog).
- SETPROPERTY / GETPROPERTY of an unknown property: 0xBE.
- BOOTCOMMAND: refused (0x8A, four zero bytes): over Bluetooth the firmware refuses it, and the
  emulated brick never erases its firmware, on USB either (the server log says so).
  BTFACTORYRESET: 0x8A over Bluetooth, success over USB.
- POLLCOMMAND of more bytes than one reply carries: 0x8A; the poll buffers are always empty.
- READIOMAP is cut to the bytes one reply carries (119 over Bluetooth, 55 over USB).

:func:`execute` returns the reply, or None for a command handled elsewhere.
"""

from __future__ import annotations

import math
from typing import Any

from nxtsim.link import lcp
from nxtsim.link.lcp import Status

__all__ = ["execute", "FIRMWARE_VERSION", "PROTOCOL_VERSION", "BT_CONTACTS", "BT_CONNECTIONS"]

FIRMWARE_VERSION = (1, 29)  # (major, minor): FIRMWAREVERSION 0x011D in c_loader.iom
PROTOCOL_VERSION = (1, 124)  # (major, minor): PROTOCOLVERSION 0x017C
BT_CONTACTS = 30  # SIZE_OF_BT_DEVICE_TABLE
BT_CONNECTIONS = 4  # SIZE_OF_BT_CONNECT_TABLE
_SYSTEM_FILE_TYPES = (".rxe", ".sys", ".rtm")  # not data files (cCommCheckSysFileType)
_IOMAP_CHUNK = {"bluetooth": lcp.MAX_IOMAP_CHUNK, "usb": 64 - 9}  # SIZE_OF_*BUF - 9
_POLL_CHUNK = {"bluetooth": 128 - 7, "usb": 62 - 5}  # bytes one POLLCOMMAND reply carries


def _ok(c: lcp.Command, status: int = Status.SUCCESS) -> lcp.Reply:
    return lcp.StatusReply(status, c.OPCODE)


# ---------------------------------------------------------------------- direct commands
def _sound(nxt: Any, c: lcp.Command) -> lcp.Reply:
    s, now = nxt.sound, nxt.sim_ms
    if isinstance(c, lcp.PlayTone):
        s.freq_hz, s.duration_ms, s.mode, s.until_ms = c.frequency, c.duration, 2, now + c.duration
        s.played.append((now, f"tone {c.frequency} Hz {c.duration} ms"))
        if hasattr(nxt.brick, "play_tone"):  # a sound sensor on the robot hears it
            nxt.brick.play_tone(c.frequency, c.duration)
        return _ok(c)
    if isinstance(c, lcp.StopSoundPlayback):
        s.until_ms = 0.0
        return _ok(c)
    assert isinstance(c, lcp.PlaySoundFile)
    if c.name not in nxt.files.files:
        return _ok(c, Status.OUT_OF_RANGE)
    s.filename, s.mode = c.name, 1 if c.loop else 0
    s.until_ms = math.inf if c.loop else now  # the length of a sound file is not modelled
    s.played.append((now, f"file {c.name}" + (" (loop)" if c.loop else "")))
    nxt.warn_once(f"PLAYSOUNDFILE {c.name!r}: the emulated brick plays sound files silently")
    return _ok(c)


def _messages(nxt: Any, c: lcp.Command) -> lcp.Reply:
    running = nxt.program_name() is not None
    if isinstance(c, lcp.MessageWrite):
        data = c.data
        if not data or len(data) > lcp.MAX_MESSAGE_BYTES or data[-1] != 0:
            return _ok(c, Status.OUT_OF_RANGE)
        if c.inbox >= 20:
            return _ok(c, Status.INVALID_QUEUE)
        if not running:
            return _ok(c, Status.NO_ACTIVE_PROGRAM)
        return _ok(c, nxt.mailboxes.write(c.inbox, data) & 0xFF)  # NXT_STATUS as its byte
    assert isinstance(c, lcp.MessageRead)
    if not running:
        return lcp.MessageReadReply(Status.NO_ACTIVE_PROGRAM, c.local_inbox)
    status, data = nxt.mailboxes.read(c.remote_inbox, c.remove)
    return lcp.MessageReadReply(status & 0xFF, c.local_inbox, data)


def _bluetooth(nxt: Any, c: lcp.Command) -> lcp.Reply:
    if isinstance(c, lcp.BtGetContactCount):
        return lcp.BtGetContactCountReply(Status.SUCCESS, BT_CONTACTS)
    if isinstance(c, lcp.BtGetConnCount):
        return lcp.BtGetConnCountReply(Status.SUCCESS, BT_CONNECTIONS)
    # no known devices, and the PC's name on the connection is not known: empty entries
    if isinstance(c, lcp.BtGetContactName):
        return lcp.BtGetContactNameReply(Status.SUCCESS, 0, b"")
    return lcp.BtGetConnNameReply(Status.SUCCESS, 0, b"")


def _properties(nxt: Any, c: lcp.Command) -> lcp.Reply:
    size = lcp.Property.SIZES.get(c.prop)
    if isinstance(c, lcp.GetProperty):
        if size is None:
            return lcp.GetPropertyReply(Status.UNKNOWN_OPCODE)
        value = {
            lcp.Property.BT_ON_OFF: 1,
            lcp.Property.SOUND_LEVEL: nxt.sound.volume,
            lcp.Property.SLEEP_TIMEOUT: (nxt.sleep_limit_ms // 60000) * 60000,
        }[c.prop]
        return lcp.GetPropertyReply(Status.SUCCESS, value.to_bytes(size, "little"))
    assert isinstance(c, lcp.SetProperty)
    if size is None or len(c.value) < size:
        return _ok(c, Status.UNKNOWN_OPCODE if size is None else Status.INSANE_PACKET)
    value = int.from_bytes(c.value[:size], "little")
    if c.prop == lcp.Property.SOUND_LEVEL:
        nxt.sound.volume = min(4, value)
    elif c.prop == lcp.Property.SLEEP_TIMEOUT:
        nxt.sleep_limit_ms = (value // 60000) * 60000  # the firmware keeps whole minutes
    elif value == 0:
        nxt.warn_once("SETPROPERTY Bluetooth off: the emulated brick's link stays on")
    return _ok(c)


def _direct(nxt: Any, c: lcp.Command) -> lcp.Reply | None:
    if isinstance(c, lcp.PlayTone | lcp.PlaySoundFile | lcp.StopSoundPlayback):
        return _sound(nxt, c)
    if isinstance(c, lcp.MessageWrite | lcp.MessageRead):
        return _messages(nxt, c)
    if isinstance(c, lcp.ResetInputScaledValue):
        if nxt.input_mode(c.port) in (0x40, 0x60):  # transition / period counters
            nxt.warn_once(
                f"RESETINPUTSCALEDVALUE on S{c.port + 1}: counting modes are not modelled"
            )
        return _ok(c)
    if isinstance(c, lcp.DatalogRead):
        running = nxt.program_name() is not None
        return lcp.DatalogReadReply(Status.MAILBOX_EMPTY if running else Status.NO_ACTIVE_PROGRAM)
    if isinstance(c, lcp.DatalogSetTimes):
        nxt.datalog_sync_time = c.sync_time
        return _ok(c)
    if isinstance(c, lcp.UpdateResetCount):
        nxt.reset_tacho_count(c.port)
        return _ok(c)
    if isinstance(c, lcp.SetProperty | lcp.GetProperty):
        return _properties(nxt, c)
    if isinstance(
        c, lcp.BtGetContactCount | lcp.BtGetContactName | lcp.BtGetConnCount | lcp.BtGetConnName
    ):
        return _bluetooth(nxt, c)
    return None


# ---------------------------------------------------------------------- system commands
def _files(nxt: Any, c: lcp.Command) -> lcp.Reply:
    fs = nxt.files
    if isinstance(c, lcp.OpenWriteLinear):
        r = fs.execute(lcp.OpenWrite(c.name, c.size))
        return lcp.OpenWriteLinearReply(r.status, r.handle)
    if isinstance(c, lcp.OpenWriteData):
        if c.name.lower().endswith(_SYSTEM_FILE_TYPES):
            return lcp.OpenWriteDataReply(Status.ILLEGAL_FILE_NAME)
        status, handle = fs.open_write(c.name, c.size, data_file=True)
        return lcp.OpenWriteDataReply(status, handle)
    if isinstance(c, lcp.OpenAppendData):
        status, handle, room = fs.open_append(c.name)
        return lcp.OpenAppendDataReply(status, handle, room)
    if isinstance(c, lcp.CropDataFile):
        return lcp.CropDataFileReply(fs.crop(c.handle), c.handle)
    assert isinstance(c, lcp.DeleteUserFlash)
    fs.delete_all()
    return _ok(c)


def _modules(nxt: Any, c: lcp.Command) -> lcp.Reply:
    maps = nxt.iomaps
    if isinstance(c, lcp.CloseModuleHandle):
        return lcp.CloseModuleHandleReply(maps.close(), 0)
    if isinstance(c, lcp.FindFirstModule):
        status, m = maps.find_first(c.pattern)
        cls = lcp.FindFirstModuleReply
    else:
        status, m = maps.find_next()
        cls = lcp.FindNextModuleReply
    if m is None:
        return cls(status)
    return cls(status, 0, m.name, m.module_id, 0, m.iomap_size)  # module size: 0 in 1.29


def _iomap(nxt: Any, c: lcp.Command) -> lcp.Reply:
    if isinstance(c, lcp.ReadIoMap):
        count = min(c.count, _IOMAP_CHUNK[nxt.link])
        status, data = nxt.iomaps.read(c.module_id, c.offset, count)
        return lcp.ReadIoMapReply(status, c.module_id, data)
    assert isinstance(c, lcp.WriteIoMap)
    status, written = nxt.iomaps.write(c.module_id, c.offset, c.data)
    return lcp.WriteIoMapReply(status, c.module_id, written)


def _brick(nxt: Any, c: lcp.Command) -> lcp.Reply:
    if isinstance(c, lcp.GetFirmwareVersion):
        (pmaj, pmin), (fmaj, fmin) = PROTOCOL_VERSION, FIRMWARE_VERSION
        return lcp.GetFirmwareVersionReply(Status.SUCCESS, pmin, pmaj, fmin, fmaj)
    if isinstance(c, lcp.GetDeviceInfo):
        return lcp.GetDeviceInfoReply(
            Status.SUCCESS, nxt.brick_name, nxt.bt_address, (0, 0, 0, 0), nxt.free_flash()
        )
    if isinstance(c, lcp.BtGetAddress):
        return lcp.BtGetAddressReply(Status.SUCCESS, nxt.bt_address)
    if isinstance(c, lcp.SetBrickName):
        nxt.set_brick_name(c.name)
        return _ok(c)
    if isinstance(c, lcp.BootCommand):
        nxt.log(
            "BOOTCOMMAND refused (0x8A): the emulated brick never erases its firmware"
            + ("" if nxt.link == "usb" else "; a brick refuses it over Bluetooth too")
        )
        return lcp.BootCommandReply(Status.UNDEFINED_ERROR)
    if isinstance(c, lcp.BtFactoryReset):
        return _ok(c, Status.SUCCESS if nxt.link == "usb" else Status.UNDEFINED_ERROR)
    if isinstance(c, lcp.PollCommandLength):
        return lcp.PollCommandLengthReply(Status.SUCCESS, c.buffer, 0)
    assert isinstance(c, lcp.PollCommand)
    if c.length > _POLL_CHUNK[nxt.link]:
        return lcp.PollCommandReply(Status.UNDEFINED_ERROR, c.buffer)
    return lcp.PollCommandReply(Status.SUCCESS, c.buffer, b"", c.length)


_SYSTEM_HANDLERS = {
    **{
        t: _files
        for t in (
            lcp.OpenWriteLinear,
            lcp.OpenWriteData,
            lcp.OpenAppendData,
            lcp.CropDataFile,
            lcp.DeleteUserFlash,
        )
    },
    **{t: _modules for t in (lcp.FindFirstModule, lcp.FindNextModule, lcp.CloseModuleHandle)},
    lcp.ReadIoMap: _iomap,
    lcp.WriteIoMap: _iomap,
}


def execute(nxt: Any, c: lcp.Command) -> lcp.Reply | None:
    """The reply of emulated brick ``nxt`` to ``c``, or None if ``c`` is not one of these."""
    if not c.SYSTEM:
        return _direct(nxt, c)
    if type(c) in lcp.SYSTEM_EXTRA_COMMANDS.values():
        handler = _SYSTEM_HANDLERS.get(type(c), _brick)
        return handler(nxt, c)
    return None
