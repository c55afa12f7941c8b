"""A pyusb backend that stands in for libusb: NXTs on a USB bus that nobody plugged in.

It is the one part of the USB path that tests replace (the project's rule: only libusb, below
pyusb). pyusb itself runs unchanged on top of it: ``usb.core.find(backend=...)`` enumerates the
devices, pyusb reads their descriptors, opens them, sets the configuration, claims interface 0,
reads the serial-number string with GET_DESCRIPTOR control transfers, and moves bulk transfers.

Each device has the NXT's descriptors (vendor 0x0694, product 0x0002, one configuration, interface
0 with a bulk OUT endpoint 0x01 and a bulk IN endpoint 0x82 of 64 bytes; strings "LEGO", "NXT" and
the serial number, the brick's Bluetooth address as 12 hex digits) and carries each bulk write, as
one telegram without a length prefix, to a real :class:`nxtsim.link.emulator.EmulatedNxt`; its
reply waits for the next bulk read, as on the brick. A read with nothing to answer waits its whole
timeout and times out, as libusb does.

nxtsim finds it through ``NXTSIM_USB_BACKEND=usb_standin:BACKEND`` (the test sets ``BACKEND``).
"""

from __future__ import annotations

import array
import collections
import errno
import inspect
import threading
import time
from types import SimpleNamespace
from typing import Any

import usb.backend
import usb.core

import nxtsim
from nxtsim.link.emulator import EmulatedNxt

OUT_EP = 0x01  # the NXT's bulk OUT endpoint
IN_EP = 0x82  # the NXT's bulk IN endpoint
PACKET = 64  # bytes: wMaxPacketSize of both
LANG_EN_US = 0x0409
GET_DESCRIPTOR = 0x06
STRING_DESCRIPTOR = 0x03

#: what ``NXTSIM_USB_BACKEND=usb_standin:BACKEND`` hands nxtsim (a test sets it)
BACKEND: Any = None


class StandInNxt:
    """One NXT on the stand-in bus: descriptors, an emulated brick behind its bulk endpoints."""

    def __init__(
        self,
        nxt: EmulatedNxt,
        serial: str,
        *,
        address: int = 5,
        permitted: bool = True,
    ) -> None:
        self.nxt = nxt
        self.serial = serial
        self.bus = 1
        self.address = address
        self.permitted = permitted
        self.plugged = True
        self.held_elsewhere = False  # another program has claimed interface 0
        self.replies: collections.deque[bytes] = collections.deque()
        self.writes: list[bytes] = []  # every bulk OUT transfer, in order
        self.configuration = 0
        self.claimed: set[int] = set()
        self.resets = 0
        self.opened = 0
        self.lock = threading.Lock()

    def strings(self) -> dict[int, str]:
        return {1: "LEGO", 2: "NXT", 3: self.serial}


def standin_nxt(
    serial: str,
    *,
    seed: int = 0,
    time_scale: float = 100.0,
    address: int = 5,
    permitted: bool = True,
    **nxt_kw: Any,
) -> StandInNxt:
    """A stand-in NXT with a Simulation of arena A behind its emulated brick (``nxt_kw`` go to
    EmulatedNxt: ``program_runner``, ``faults``)."""
    sim = nxtsim.Simulation(arena="A", seed=seed)
    sim.place_robot(35.0, 35.0, 90.0)
    nxt_kw.setdefault("log", lambda text: None)
    if "link" in inspect.signature(EmulatedNxt).parameters:
        nxt_kw.setdefault("link", "usb")  # an emulator that tells its links apart
    nxt = EmulatedNxt(sim, time_scale=time_scale, **nxt_kw)
    if hasattr(nxt, "bt_address"):  # the serial number is the brick's Bluetooth address
        nxt.bt_address = bytes.fromhex(serial) + b"\0" if len(serial) == 12 else nxt.bt_address
    return StandInNxt(nxt, serial, address=address, permitted=permitted)


def _usb_error(text: str, code: int, err: int) -> usb.core.USBError:
    return usb.core.USBError(text, error_code=code, errno=err)


class StandInBackend(usb.backend.IBackend):
    """The pyusb backend of a bus with ``devices`` on it."""

    def __init__(self, *devices: StandInNxt) -> None:
        super().__init__()
        self.devices = list(devices)

    # ------------------------------------------------------------ enumeration, descriptors
    def enumerate_devices(self):
        return iter([d for d in self.devices if d.plugged])

    def get_device_descriptor(self, dev: StandInNxt):
        return SimpleNamespace(
            bLength=18, bDescriptorType=1, bcdUSB=0x0200, bDeviceClass=0, bDeviceSubClass=0,
            bDeviceProtocol=0, bMaxPacketSize0=8, idVendor=0x0694, idProduct=0x0002,
            bcdDevice=0x0000, iManufacturer=1, iProduct=2, iSerialNumber=3,
            bNumConfigurations=1, address=dev.address, bus=dev.bus, port_number=1,
            port_numbers=(1,), speed=2,  # full speed
        )  # fmt: skip

    def get_configuration_descriptor(self, dev: StandInNxt, config: int):
        if config != 0:
            raise IndexError(config)
        return SimpleNamespace(
            bLength=9, bDescriptorType=2, wTotalLength=32, bNumInterfaces=1,
            bConfigurationValue=1, iConfiguration=0, bmAttributes=0xC0, bMaxPower=0,
            extra_descriptors=[],
        )  # fmt: skip

    def get_interface_descriptor(self, dev: StandInNxt, intf: int, alt: int, config: int):
        if (intf, alt, config) != (0, 0, 0):
            raise IndexError((intf, alt, config))
        return SimpleNamespace(
            bLength=9, bDescriptorType=4, bInterfaceNumber=0, bAlternateSetting=0,
            bNumEndpoints=2, bInterfaceClass=0xFF, bInterfaceSubClass=0xFF,
            bInterfaceProtocol=0xFF, iInterface=0, extra_descriptors=[],
        )  # fmt: skip

    def get_endpoint_descriptor(self, dev: StandInNxt, ep: int, intf: int, alt: int, config: int):
        if ep not in (0, 1) or (intf, alt, config) != (0, 0, 0):
            raise IndexError(ep)
        return SimpleNamespace(
            bLength=7, bDescriptorType=5, bEndpointAddress=(OUT_EP, IN_EP)[ep],
            bmAttributes=0x02, wMaxPacketSize=PACKET, bInterval=0, bRefresh=0,
            bSynchAddress=0, extra_descriptors=[],
        )  # fmt: skip

    # ------------------------------------------------------------ handles
    def open_device(self, dev: StandInNxt) -> StandInNxt:
        self._check(dev)
        if not dev.permitted:
            raise _usb_error("Access denied (insufficient permissions)", -3, errno.EACCES)
        dev.opened += 1
        return dev

    def close_device(self, dev_handle: StandInNxt) -> None:
        dev_handle.claimed.clear()

    def set_configuration(self, dev_handle: StandInNxt, config_value: int) -> None:
        self._check(dev_handle)
        if dev_handle.held_elsewhere:
            raise _usb_error("Resource busy", -6, errno.EBUSY)
        dev_handle.configuration = config_value

    def get_configuration(self, dev_handle: StandInNxt) -> int:
        return dev_handle.configuration

    def set_interface_altsetting(self, dev_handle, intf, altsetting) -> None:
        pass

    def claim_interface(self, dev_handle: StandInNxt, intf: int) -> None:
        if dev_handle.configuration != 1:
            raise _usb_error("Not found (the device is not configured)", -5, errno.ENOENT)
        dev_handle.claimed.add(intf)

    def release_interface(self, dev_handle: StandInNxt, intf: int) -> None:
        dev_handle.claimed.discard(intf)

    def reset_device(self, dev_handle: StandInNxt) -> None:
        self._check(dev_handle)
        assert not dev_handle.held_elsewhere, "reset a brick another program holds"
        dev_handle.resets += 1
        dev_handle.replies.clear()
        dev_handle.configuration = 0
        dev_handle.claimed.clear()

    def is_kernel_driver_active(self, dev_handle, intf) -> bool:
        return False

    def clear_halt(self, dev_handle, ep) -> None:
        pass

    # ------------------------------------------------------------ transfers
    def ctrl_transfer(self, dev_handle: StandInNxt, bmRequestType, bRequest, wValue, wIndex,
                      data, timeout):  # fmt: skip
        self._check(dev_handle)
        kind, index = wValue >> 8, wValue & 0xFF
        if bmRequestType != 0x80 or bRequest != GET_DESCRIPTOR or kind != STRING_DESCRIPTOR:
            raise _usb_error("Pipe error (the NXT stalls other requests)", -9, errno.EPIPE)
        if index == 0:
            body = LANG_EN_US.to_bytes(2, "little")
        elif index in dev_handle.strings() and wIndex == LANG_EN_US:
            body = dev_handle.strings()[index].encode("utf-16-le")
        else:
            raise _usb_error("Pipe error (no such string)", -9, errno.EPIPE)
        desc = bytes((2 + len(body), STRING_DESCRIPTOR)) + body
        n = min(len(desc), len(data))
        data[:n] = array.array("B", desc[:n])
        return n

    def bulk_write(self, dev_handle: StandInNxt, ep: int, intf: int, data, timeout: int) -> int:
        self._check(dev_handle)
        if ep != OUT_EP or intf not in dev_handle.claimed:
            raise _usb_error(
                "Invalid parameter (endpoint or unclaimed interface)", -2, errno.EINVAL
            )
        packet = bytes(data)
        with dev_handle.lock:
            dev_handle.writes.append(packet)
        # the firmware takes each packet of up to 64 bytes as one telegram
        for i in range(0, len(packet), PACKET):
            reply = dev_handle.nxt.handle(packet[i : i + PACKET])
            if reply is not None:
                dev_handle.replies.append(reply)
        return len(packet)

    def bulk_read(self, dev_handle: StandInNxt, ep: int, intf: int, buff, timeout: int) -> int:
        self._check(dev_handle)
        if ep != IN_EP or intf not in dev_handle.claimed:
            raise _usb_error(
                "Invalid parameter (endpoint or unclaimed interface)", -2, errno.EINVAL
            )
        if not dev_handle.replies:
            time.sleep(timeout / 1000.0)  # nothing will come: libusb waits the whole timeout
            raise usb.core.USBTimeoutError("Operation timed out", -7, errno.ETIMEDOUT)
        reply = dev_handle.replies.popleft()
        if len(reply) > len(buff):
            raise _usb_error("Overflow (the reply is longer than the read)", -8, errno.EOVERFLOW)
        buff[: len(reply)] = array.array("B", reply)
        return len(reply)

    def _check(self, dev: StandInNxt) -> None:
        if not dev.plugged:
            raise _usb_error("No such device (it may have been disconnected)", -4, errno.ENODEV)


def one_brick() -> StandInBackend:
    """A bus with one stand-in NXT (serial 001653010203): ``NXTSIM_USB_BACKEND=usb_standin:one_brick``
    in another process (the variable may name a callable that returns the backend)."""
    return StandInBackend(standin_nxt("001653010203"))
