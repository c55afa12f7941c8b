"""Transports: how telegram bytes reach a brick. The serial and TCP ones carry every telegram
behind its 2-byte length (:mod:`nxtsim.link.framing`), as Bluetooth's serial port profile does:

- :class:`SerialTransport`: a serial device file opened with pyserial (``/dev/rfcomm0`` after
  binding a paired NXT, ``COM3``, ``/dev/tty.NXT-DevB``, or the pty of ``nxtsim serve --pty``);
- :class:`TcpTransport`: a TCP connection (``nxtsim serve --tcp PORT``).

The USB cable carries each telegram as one bulk transfer without the prefix:
:class:`nxtsim.link.usb.UsbTransport` (``usb`` or ``usb:SERIAL``; pyusb is imported only then).

:func:`open_transport` opens one from a ``--brick`` value (:func:`parse_brick_spec`). Reads take
a deadline; losing the link raises :class:`~nxtsim.errors.LinkError` naming it.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Sequence
from typing import Any

from nxtsim.errors import LinkError, RunError
from nxtsim.link.framing import LENGTH_PREFIX_BYTES, check_length, frame

__all__ = [
    "Transport",
    "SerialTransport",
    "TcpTransport",
    "parse_brick_spec",
    "link_name",
    "open_transport",
    "BRICK_SPEC_FORMS",
    "USB_URL",
    "normalise_serial",
]

#: the ``--brick`` forms, for messages
BRICK_SPEC_FORMS = (
    "usb or usb:SERIAL (the NXT on its USB cable), serial:DEVICE (e.g. serial:/dev/rfcomm0, "
    "serial:COM3) or tcp:HOST:PORT"
)
USB_URL = "usb"  #: the link URL of ``--brick usb``; ``usb:SERIAL`` chooses a brick by serial


class Transport:
    """A framed byte stream to a brick. Subclasses provide ``_write``, ``_read`` (at most n
    bytes, waiting at most ``timeout`` s, b"" if none came), ``_waiting`` and ``_close``."""

    name = ""  #: what the user named (``/dev/rfcomm0``, ``socket://127.0.0.1:5000``)

    def send(self, telegrams: Sequence[bytes]) -> None:
        """Write ``telegrams``, each behind its length, in one burst."""
        try:
            self._write(b"".join(frame(t) for t in telegrams))
        except OSError as exc:
            raise self.lost(exc) from None

    def receive(self, deadline: float) -> bytes | None:
        """One telegram, or None if it is not complete by ``deadline`` (monotonic s). An
        impossible length raises :class:`~nxtsim.link.telegram.TelegramError`."""
        head = self._read_exact(LENGTH_PREFIX_BYTES, deadline)
        if head is None:
            return None
        n = struct.unpack("<H", head)[0]
        check_length(n, head)
        return self._read_exact(n, deadline)

    def discard(self, quiet_s: float = 0.0) -> int:
        """Drop the bytes waiting; with ``quiet_s``, until the line is quiet that long. Returns
        how many bytes were dropped."""
        dropped = 0
        try:
            while True:
                waiting = self._waiting()
                if waiting:
                    dropped += len(self._read(waiting, 0.0))
                    continue
                if quiet_s <= 0:
                    return dropped
                chunk = self._read(1, quiet_s)
                if not chunk:
                    return dropped
                dropped += len(chunk)
        except OSError as exc:
            raise self.lost(exc) from None

    def lost(self, why: BaseException | str) -> LinkError:
        """The LinkError of a lost link."""
        return LinkError(
            f"lost the link to the brick on {self.name} ({why}): check that the NXT is switched "
            f"on and in range"
        )

    def close(self) -> None:
        """Close the link; safe to call twice."""
        try:
            self._close()
        except OSError:
            pass  # closing a dead link must not raise

    def _read_exact(self, n: int, deadline: float) -> bytes | None:
        buf = b""
        while len(buf) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                buf += self._read(n - len(buf), left)
            except OSError as exc:
                raise self.lost(exc) from None
        return buf

    def _write(self, data: bytes) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _read(self, n: int, timeout: float) -> bytes:  # pragma: no cover - abstract
        raise NotImplementedError

    def _waiting(self) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def _close(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class SerialTransport(Transport):
    """A serial device file (Bluetooth's rfcomm, a pty), opened with pyserial."""

    def __init__(self, device: str, *, baudrate: int = 115200, timeout: float = 2.0) -> None:
        import serial

        self.name = str(device)
        self._serial_error: tuple[type[Exception], ...] = (serial.SerialException,)
        try:  # pyserial's flush() is termios' tcdrain, whose error is no OSError
            import termios

            self._serial_error += (termios.error,)
        except ImportError:  # pragma: no cover - Windows
            pass
        try:
            self._ser: Any = serial.serial_for_url(
                self.name, baudrate=baudrate, timeout=timeout, write_timeout=timeout
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"cannot open the brick's link {self.name}: {exc}") from None

    def _write(self, data: bytes) -> None:
        try:
            self._ser.write(data)
            self._ser.flush()
        except self._serial_error as exc:
            raise OSError(str(exc)) from None

    def _read(self, n: int, timeout: float) -> bytes:
        try:
            self._ser.timeout = timeout
            return self._ser.read(n)
        except self._serial_error as exc:
            raise OSError(str(exc)) from None

    def _waiting(self) -> int:
        try:
            return self._ser.in_waiting
        except self._serial_error as exc:
            raise OSError(str(exc)) from None

    def _close(self) -> None:
        self._ser.close()


class TcpTransport(Transport):
    """A TCP connection to a brick server (``nxtsim serve --tcp PORT``)."""

    def __init__(self, host: str, port: int, *, timeout: float = 2.0) -> None:
        self.name = f"tcp:{host}:{port}"  # as the user types it (--brick tcp:HOST:PORT)
        try:
            self._sock = socket.create_connection((host, port), timeout=timeout)
            # no Nagle delay on the small telegrams (40 ms stalls against delayed ACKs otherwise)
            self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except ConnectionResetError as exc:
            raise self.lost(exc) from None
        except OSError as exc:
            raise LinkError(f"cannot open the brick's link {self.name}: {exc}") from None

    def lost(self, why: BaseException | str) -> LinkError:
        if isinstance(why, ConnectionResetError):
            return LinkError(
                f"the brick server on {self.name} reset the connection: it serves one client "
                f"at a time and may be busy with another"
            )
        return super().lost(why)

    def _write(self, data: bytes) -> None:
        self._sock.settimeout(None)
        self._sock.sendall(data)

    def _read(self, n: int, timeout: float) -> bytes:
        self._sock.settimeout(timeout if timeout > 0 else 0.0)
        try:
            data = self._sock.recv(n)
        except (TimeoutError, BlockingIOError):
            return b""
        if not data:
            raise ConnectionAbortedError("the server closed the connection")
        return data

    def _waiting(self) -> int:
        self._sock.settimeout(0.0)
        try:
            data = self._sock.recv(4096, socket.MSG_PEEK)
        except BlockingIOError:
            return 0
        if not data:
            raise ConnectionAbortedError("the server closed the connection")
        return len(data)

    def _close(self) -> None:
        self._sock.close()


def link_name(url: str) -> str:
    """The link as the user names it: ``tcp:HOST:PORT`` for ``socket://HOST:PORT``, else the
    device."""
    return "tcp:" + url[len("socket://") :] if url.startswith("socket://") else url


def normalise_serial(text: str) -> str:
    """A serial number as the NXT reports it over USB: its Bluetooth address without separators,
    upper case (``00:16:53:01:02:03`` -> ``001653010203``)."""
    return str(text).strip().replace(":", "").replace("-", "").upper()


def parse_brick_spec(spec: str) -> str:
    """The link URL of a ``--brick`` value: the device of ``serial:DEVICE`` (``serial:COM3``,
    ``serial:/dev/rfcomm0``), ``socket://HOST:PORT`` of ``tcp:HOST:PORT``, ``usb`` of ``usb``
    and ``usb:SERIAL`` of ``usb:SERIAL`` (the serial number without colons, upper case);
    RunError otherwise."""
    text = str(spec).strip()
    kind, _, rest = text.partition(":")
    if text == USB_URL:
        return USB_URL
    if kind == USB_URL and rest:
        serial = normalise_serial(rest)
        if serial.isalnum() and serial.isascii():
            return f"{USB_URL}:{serial}"
    if kind == "serial" and rest:
        return rest
    if kind == "tcp" and rest:
        host, _, port = rest.rpartition(":")
        if host and port.isdigit() and 0 < int(port) < 65536:
            return f"socket://{host}:{int(port)}"
    raise RunError(f"brick {spec!r}: use {BRICK_SPEC_FORMS}")


def open_transport(url: str, *, timeout: float = 2.0) -> Transport:
    """The transport of a link URL (a device, ``socket://HOST:PORT``, ``usb[:SERIAL]``), opened."""
    if url == USB_URL or url.startswith(USB_URL + ":"):
        from nxtsim.link.usb import open_usb

        return open_usb(url.partition(":")[2] or None, timeout=timeout)
    if url.startswith("socket://"):
        host, _, port = url[len("socket://") :].rpartition(":")
        if not port.isdigit():
            raise RunError(f"link {link_name(url)!r}: use tcp:HOST:PORT")
        return TcpTransport(host, int(port), timeout=timeout)
    return SerialTransport(url, timeout=timeout)
