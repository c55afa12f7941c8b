"""GETDEVICEINFO from the PC's side: the brick's name, Bluetooth address and free flash.

The system command 0x9B (LEGO's Bluetooth developer kit, "Communication protocol"): the request is
``01 9B``; the reply is ``02 9B status``, then the brick's name (15 bytes, NUL-terminated), its
Bluetooth address (7 bytes, the 6 of the address first), the Bluetooth signal strength (u32 LE) and
the free user flash in bytes (u32 LE): 33 bytes in all. :func:`device_info` asks it on a raw
transport and returns None when the brick answers anything else (an emulated brick without the
command answers ``0xBD`` "unknown command opcode"), so a listing can still show the brick.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass

from nxtsim.errors import LinkError, ProtocolError
from nxtsim.link.transport import Transport

__all__ = ["DeviceInfo", "GETDEVICEINFO", "device_info", "parse_device_info"]

GETDEVICEINFO = 0x9B  #: the system opcode
_REQUEST = bytes((0x01, GETDEVICEINFO))  # system command, reply wanted
_REPLY_BYTES = 33  # 3 + 15 (name) + 7 (address) + 4 (signal) + 4 (free flash)
_NAME_BYTES = 15


@dataclass(frozen=True)
class DeviceInfo:
    """What GETDEVICEINFO tells: name, Bluetooth address (``00:16:53:01:02:03``), free flash."""

    name: str
    bluetooth_address: str
    free_flash_bytes: int


def parse_device_info(reply: bytes) -> DeviceInfo | None:
    """The DeviceInfo of a GETDEVICEINFO reply telegram; None for a refusal or another reply."""
    if len(reply) < _REPLY_BYTES or reply[0] != 0x02 or reply[1] != GETDEVICEINFO or reply[2]:
        return None
    name = reply[3 : 3 + _NAME_BYTES].split(b"\0", 1)[0].decode("ascii", "replace")
    address = ":".join(f"{b:02X}" for b in reply[18:24])
    (free,) = struct.unpack_from("<I", reply, 29)
    return DeviceInfo(name, address, free)


def device_info(transport: Transport, timeout_s: float = 0.5) -> DeviceInfo | None:
    """Ask GETDEVICEINFO on ``transport``; None if the brick refuses it or is silent."""
    try:
        transport.discard()
        transport.send([_REQUEST])
        reply = transport.receive(time.monotonic() + timeout_s)
    except (LinkError, ProtocolError):
        return None
    return parse_device_info(reply) if reply else None
