"""The NXT on its USB cable, through pyusb: finding bricks, choosing one, and a transport.

The facts (LEGO's Bluetooth and USB developer kits; the NXT's USB descriptors):

- the NXT is a vendor-specific full-speed USB device, vendor 0x0694 (LEGO), product 0x0002,
  with one configuration whose interface 0 has one bulk OUT and one bulk IN endpoint of 64 bytes;
- a telegram travels as one bulk transfer of at most ``USB_PACKET_BYTES``, *without* the 2-byte
  length prefix of Bluetooth (:mod:`nxtsim.link.framing`); a reply comes back the same way;
- its iSerialNumber string is the brick's Bluetooth address as 12 hex digits
  (``001653010203``): ``--brick usb:SERIAL`` chooses a brick by it (colons may be typed).

pyusb is imported only when USB is used. It reaches the device through a libusb backend; where
none is installed, :func:`find_bricks` says how to get one.

**Tests** (and only tests) stand a pyusb backend in for libusb: the environment variable
``NXTSIM_USB_BACKEND=module:attr`` names a ``usb.backend.IBackend`` object, or a callable that
returns one, which :func:`usb_backend` hands to ``usb.core.find(backend=...)``. Every function here
also takes ``backend=`` for the same purpose. Nothing below pyusb is replaced in any other way.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from nxtsim.errors import LinkError, ProtocolError
from nxtsim.link.transport import USB_URL, Transport, normalise_serial

__all__ = [
    "USB_VENDOR_LEGO",
    "USB_PRODUCT_NXT",
    "USB_PACKET_BYTES",
    "BACKEND_ENV",
    "UsbBrick",
    "UsbTransport",
    "usb_backend",
    "find_bricks",
    "choose_brick",
    "normalise_serial",
    "open_usb",
]

USB_VENDOR_LEGO = 0x0694  #: LEGO's USB vendor id
USB_PRODUCT_NXT = 0x0002  #: the NXT's USB product id
USB_PACKET_BYTES = 64  # bytes: the NXT's bulk endpoints' packet size, the largest USB telegram
BACKEND_ENV = "NXTSIM_USB_BACKEND"  #: tests only: ``module:attr`` of a pyusb backend
#: what to do about a device that may not be opened, per system
PERMISSION_HINTS = {
    "linux": "install the udev rule of docs/real-robot.md (it gives the NXT to your login, no "
    "root needed), then plug the brick in again",
    "win32": "give the NXT the WinUSB driver with Zadig (docs/real-robot.md): LEGO's Fantom "
    "driver cannot be reached through libusb",
    "darwin": "close any program that holds the brick (NXT-G, BricxCC) and plug it in again",
}
_EACCES_LIKE = {1, 13}  # EPERM, EACCES: what libusb's LIBUSB_ERROR_ACCESS becomes in pyusb
_EBUSY = 16


def _pyusb() -> tuple[Any, Any]:
    """``usb.core`` and ``usb.util``, or LinkError saying how to install pyusb."""
    try:
        import usb.core
        import usb.util
    except ImportError:
        raise LinkError(
            "--brick usb needs pyusb, a dependency of nxtsim that is missing here: "
            "pip install pyusb (and a libusb, see docs/real-robot.md)"
        ) from None
    return usb.core, usb.util


def usb_backend(backend: Any = None) -> Any:
    """The pyusb backend to search with: ``backend`` if given, else the object the environment
    variable ``NXTSIM_USB_BACKEND`` names (tests), else None (pyusb's own choice of libusb)."""
    if backend is not None:
        return backend
    spec = os.environ.get(BACKEND_ENV, "").strip()
    if not spec:
        return None
    module_name, _, attr = spec.partition(":")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError, ValueError) as exc:
        raise LinkError(
            f"{BACKEND_ENV}={spec!r} names no object ({exc}): use module:attr"
        ) from None
    import usb.backend

    if not isinstance(obj, usb.backend.IBackend) and callable(obj):
        obj = obj()
    if not isinstance(obj, usb.backend.IBackend):
        raise LinkError(f"{BACKEND_ENV}={spec!r} is not a pyusb backend (usb.backend.IBackend)")
    return obj


@dataclass(frozen=True)
class UsbBrick:
    """An NXT found on USB: the pyusb device, its serial number (None if it could not be read)
    and, then, why not."""

    device: Any
    serial: str | None
    problem: str | None = None

    @property
    def where(self) -> str:
        """Where it is plugged in: ``bus 1 device 5``."""
        return f"bus {self.device.bus} device {self.device.address}"

    @property
    def spec(self) -> str:
        """The ``--brick`` value that chooses it."""
        return f"{USB_URL}:{self.serial}" if self.serial else USB_URL


def permission_hint() -> str:
    """What to do about a brick this system will not let nxtsim open."""
    return PERMISSION_HINTS.get(sys.platform, PERMISSION_HINTS["linux"])


def describe(exc: BaseException) -> str:
    """A pyusb error as text (libusb0's messages come as bytes)."""
    why = getattr(exc, "strerror", None) or (exc.args[0] if exc.args else type(exc).__name__)
    if isinstance(why, bytes):
        why = why.decode("utf-8", "replace")
    return str(why)


def _open_problem(exc: BaseException) -> str:
    """Why a device could not be opened, with what to do about it."""
    errno = getattr(exc, "errno", None)
    if errno in _EACCES_LIKE:
        return f"permission denied ({describe(exc)}): {permission_hint()}"
    if errno == _EBUSY:
        return (
            f"the brick is busy ({describe(exc)}): another program (nxt-python, NXT-G, "
            f"BricxCC) has it open; close it"
        )
    if sys.platform == "win32":
        return f"cannot open it ({describe(exc)}): {permission_hint()}"
    return f"cannot open it ({describe(exc)})"


def _default_backend() -> Any:
    """None (pyusb's search), or libusb-package's bundled libusb where pyusb finds none."""
    try:
        import usb.backend.libusb1 as libusb1

        if libusb1.get_backend() is not None:
            return None
    except Exception:  # noqa: BLE001 - a broken libusb: let pyusb's own search decide
        return None
    try:
        import libusb_package  # type: ignore[import-not-found]
    except ImportError:
        return None
    return libusb_package.get_libusb1_backend()


def _devices(backend: Any) -> list[Any]:
    core, _ = _pyusb()
    backend = usb_backend(backend)
    if backend is None:
        backend = _default_backend()
    try:
        return list(
            core.find(
                find_all=True, idVendor=USB_VENDOR_LEGO, idProduct=USB_PRODUCT_NXT, backend=backend
            )
        )
    except core.NoBackendError:
        raise LinkError(
            "pyusb found no libusb to reach USB devices: install it (Linux: the libusb-1.0-0 "
            "package; macOS: brew install libusb; Windows: pip install libusb-package, and the "
            "WinUSB driver through Zadig; see docs/real-robot.md)"
        ) from None
    except core.USBError as exc:
        raise LinkError(
            f"cannot list the USB devices ({describe(exc)}): libusb could not read the USB "
            f"buses (on Linux it needs /dev/bus/usb; a container must be given it)"
        ) from None


def _read_serial(device: Any) -> tuple[str | None, str | None]:
    """The device's serial-number string, or None and why it could not be read."""
    core, util = _pyusb()
    try:
        langids = util.get_langids(device)
        text = util.get_string(device, device.iSerialNumber, langids[0] if langids else 0x0409)
        return (normalise_serial(text) if text else None), None
    except core.USBError as exc:
        return None, _open_problem(exc)
    except ValueError as exc:  # no string descriptors
        return None, f"it reports no serial number ({exc})"
    finally:
        util.dispose_resources(device)


def find_bricks(backend: Any = None) -> list[UsbBrick]:
    """Every NXT on USB (vendor 0x0694, product 0x0002), with its serial number where it can be
    read. LinkError if pyusb or a libusb backend is missing."""
    found = []
    for device in _devices(backend):
        serial, problem = _read_serial(device)
        found.append(UsbBrick(device, serial, problem))
    return found


def choose_brick(bricks: Sequence[UsbBrick], serial: str | None) -> UsbBrick:
    """The brick ``serial`` names, or the only one; LinkError naming what was found otherwise."""
    if serial:
        wanted = normalise_serial(serial)
        for b in bricks:
            if b.serial == wanted:
                return b
        if not bricks:
            raise LinkError(f"no NXT on USB, so none with serial number {wanted}: {_NONE_HINT}")
        raise LinkError(
            f"no NXT on USB with serial number {wanted}: found {_names(bricks)}" + _problems(bricks)
        )
    if not bricks:
        raise LinkError(f"no NXT on USB: {_NONE_HINT}")
    if len(bricks) > 1:
        raise LinkError(
            f"{len(bricks)} NXTs on USB ({_names(bricks)}): choose one with --brick usb:SERIAL"
            + _problems(bricks)
        )
    if bricks[0].problem:
        raise LinkError(f"the NXT on USB ({bricks[0].where}): {bricks[0].problem}")
    return bricks[0]


_NONE_HINT = (
    "switch the brick on and plug its USB cable in (vendor 0694, product 0002); nxtsim bricks "
    "lists what is found"
)


def _names(bricks: Sequence[UsbBrick]) -> str:
    return ", ".join(b.serial or f"unreadable at {b.where}" for b in bricks)


def _problems(bricks: Sequence[UsbBrick]) -> str:
    text = "".join(f"; {b.where}: {b.problem}" for b in bricks if b.problem)
    return text


class UsbTransport(Transport):
    """Telegrams as bulk transfers on an NXT's interface 0: one transfer per telegram, no length
    prefix. ``timeout`` bounds each write (s); reads take the caller's deadline. ``reset=False``
    leaves the device as it is (a listing only asks the brick its name)."""

    def __init__(self, brick: UsbBrick, *, timeout: float = 2.0, reset: bool = True) -> None:
        core, util = _pyusb()
        self._core, self._util = core, util
        self.name = brick.spec if brick.serial else f"usb ({brick.where})"
        self._device = brick.device
        self._write_ms = max(1, int(timeout * 1000))
        try:
            # first: the configuration cannot be set while another program holds the brick
            # (busy), so a brick in use is never reset under that program
            self._device.set_configuration()
            if reset and os.name != "nt":
                # a brick left mid-transfer by an earlier client answers again after a reset
                # (skipped on Windows, where a reset has been reported to lose the brick)
                self._device.reset()
                self._device.set_configuration()
            intf = self._device.get_active_configuration()[(0, 0)]
            self._out = util.find_descriptor(intf, custom_match=self._bulk(util.ENDPOINT_OUT))
            self._in = util.find_descriptor(intf, custom_match=self._bulk(util.ENDPOINT_IN))
            if self._out is not None and self._in is not None:
                util.claim_interface(self._device, intf.bInterfaceNumber)
        except core.USBError as exc:
            util.dispose_resources(self._device)
            raise LinkError(f"cannot open the NXT on {self.name}: {_open_problem(exc)}") from None
        if self._out is None or self._in is None:
            util.dispose_resources(self._device)
            raise LinkError(
                f"the USB device on {self.name} has no bulk OUT and IN endpoints on interface 0: "
                f"is it an NXT running LEGO's firmware?"
            )

    @staticmethod
    def _bulk(direction: int):  # noqa: ANN205 - a pyusb custom_match
        import usb.util as util

        def match(ep: Any) -> bool:
            return (
                util.endpoint_direction(ep.bEndpointAddress) == direction
                and util.endpoint_type(ep.bmAttributes) == util.ENDPOINT_TYPE_BULK
            )

        return match

    def lost(self, why: BaseException | str) -> LinkError:
        return LinkError(
            f"lost the link to the brick on {self.name} ({why}): check that the NXT is switched "
            f"on and its USB cable plugged in"
        )

    def send(self, telegrams: Sequence[bytes]) -> None:
        """Write each telegram as its own bulk transfer (no length prefix)."""
        for t in telegrams:
            if not 1 <= len(t) <= USB_PACKET_BYTES:
                raise ProtocolError(
                    f"a telegram of {len(t)} bytes does not fit the NXT's USB packet "
                    f"(1..{USB_PACKET_BYTES} bytes)"
                )
            self._write(bytes(t))

    def receive(self, deadline: float) -> bytes | None:
        """One reply telegram (one bulk transfer), or None if none came by ``deadline``."""
        while True:
            left_s = deadline - time.monotonic()
            if left_s <= 0:
                return None
            data = self._read(USB_PACKET_BYTES, left_s)
            if data:
                return data

    def discard(self, quiet_s: float = 0.0) -> int:
        """Read and drop replies until none comes for ``quiet_s`` (at least 1 ms)."""
        dropped = 0
        while True:
            data = self._read(USB_PACKET_BYTES, quiet_s)
            if not data:
                return dropped
            dropped += len(data)

    def _write(self, data: bytes) -> None:
        try:
            self._out.write(data, self._write_ms)
        except self._core.USBError as exc:  # a timeout too: the brick takes no more
            raise self.lost(exc) from None

    def _read(self, n: int, timeout: float) -> bytes:
        ms = max(1, math.ceil(timeout * 1000))  # 0 would mean "forever" to libusb
        try:
            return bytes(self._in.read(n, ms))
        except self._core.USBTimeoutError:
            return b""
        except self._core.USBError as exc:
            raise self.lost(exc) from None

    def _waiting(self) -> int:
        return 0  # USB has no count of waiting bytes: discard() reads with a timeout

    def _close(self) -> None:
        self._util.dispose_resources(self._device)


def open_usb(serial: str | None = None, *, timeout: float = 2.0, backend: Any = None) -> Transport:
    """The transport to the NXT on USB that ``serial`` names (or the only one), opened."""
    brick = choose_brick(find_bricks(backend), serial)
    return UsbTransport(brick, timeout=timeout)
