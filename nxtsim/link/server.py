"""Carries an emulated brick's telegrams on a pseudo-terminal or a loopback TCP port.

A real pseudo-terminal (``os.openpty`` in raw mode; clients open the slave device, e.g.
``/dev/pts/5``, like ``/dev/rfcomm0``) or a TCP socket on a loopback address. Both carry each
telegram behind its 2-byte little-endian length, as Bluetooth does. The server behaves like a
brick for any client:

- it handles at most one telegram per ``BRICK_TICK_MS`` of brick time (the firmware runs its
  modules, communication included, once per 1 ms tick), so a client that polls back to back sees
  an I2C transaction complete after a few polls, as on a real brick;
- the link is an ordered stream: a late reply holds back the replies behind it;
- a partial telegram followed by ``INTER_BYTE_TIMEOUT_S`` of silence is dropped, so a truncated
  frame does not put the stream out of step;
- one TCP client at a time: a second one is refused (its connection reset, and the log says so);
  a client that stops reading is dropped after ``stall_timeout_s``, and its replies discarded;
- a TCP client whose first byte is 0x98 speaks nxt-python's socket protocol instead (unframed
  telegrams, :mod:`nxtsim.link.socket_framing`); any other first byte starts a length prefix.
"""

from __future__ import annotations

import collections
import contextlib
import heapq
import itertools
import math
import os
import select
import socket
import struct
import termios
import threading
import time
import tty
from collections.abc import Callable
from typing import Any

from nxtsim.errors import ProtocolError, RunError
from nxtsim.link import lcp
from nxtsim.link.faults import DEFAULT_DELAY_MS
from nxtsim.link.socket_framing import GOODBYE, HELLO, LINK_TYPE, RawTelegramReader

__all__ = [
    "EmulatorServer",
    "BRICK_TICK_MS",
    "IDLE_TICK_S",
    "INTER_BYTE_TIMEOUT_S",
    "SPLIT_GAP_MS",
    "STALL_TIMEOUT_S",
    "MAX_LATENCY_MS",
    "WRITTEN_KEPT",
]

BRICK_TICK_MS = 1.0  # ms of brick time: the firmware's scheduler tick; one telegram per tick
IDLE_TICK_S = 0.02  # s of wall time: the simulation is advanced at least this often
INTER_BYTE_TIMEOUT_S = 0.1  # s of wall time without a byte that drops a partial telegram
SPLIT_GAP_MS = 20.0  # ms of wall time between the two parts of a split reply
STALL_TIMEOUT_S = 5.0  # s a client may leave its replies unread before it is dropped
MAX_LATENCY_MS = 10_000.0  # ms: the largest latency per direction the server may add
WRITTEN_KEPT = 64  # reply frames kept in ``written`` (the latest ones)


class EmulatorServer:
    """Serves an :class:`~nxtsim.link.emulator.EmulatedNxt` on a pseudo-terminal or TCP port.

    ``latency_ms`` is added in each direction: a telegram is handled ``latency_ms`` after it
    arrived, its reply written ``latency_ms`` after that (about 30 ms per direction on real
    Bluetooth, so >= 60 ms per command with a reply). Telegrams are handled in order; the link is
    full duplex, so a client may send several before reading the replies.

    Use :meth:`start` (a background thread) and :meth:`stop`, or :meth:`serve_forever`.
    """

    def __init__(
        self,
        nxt: Any,
        *,
        pty: bool = True,
        tcp_port: int = 0,
        host: str = "127.0.0.1",
        latency_ms: float = 0.0,
        stall_timeout_s: float = STALL_TIMEOUT_S,
        log: Callable[[str], None] | None = None,
    ) -> None:
        if not (isinstance(latency_ms, int | float) and math.isfinite(latency_ms)) or not (
            0 <= latency_ms <= MAX_LATENCY_MS
        ):
            raise RunError(
                f"latency_ms must be a finite number in 0..{MAX_LATENCY_MS:g} ms, "
                f"got {latency_ms!r}"
            )
        self.nxt = nxt
        self.latency_s = float(latency_ms) / 1000.0
        self.tick_s = BRICK_TICK_MS / 1000.0 / nxt.time_scale
        self.stall_timeout_s = float(stall_timeout_s)
        self.log = log or nxt.log
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._listen: socket.socket | None = None
        self._conn: socket.socket | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self.device = ""  # the pty's slave path, or ""
        self.url = ""  # what a client opens: the device path or socket://HOST:PORT
        self.closed_reason = ""
        self._reader: lcp.FrameReader | RawTelegramReader = lcp.FrameReader()
        self._raw: bool | None = False  # nxt-python's unframed protocol; None: not known yet
        self._last_byte = 0.0  # when the last request byte arrived (wall s)
        self._out = bytearray()  # reply bytes not yet written
        self._out_since = 0.0  # when _out last became non-empty or drained a byte
        self._seq = itertools.count()
        self._events: list[tuple[float, int, str, bytes]] = []  # (due, seq, kind, data)
        self._last_in_due = 0.0
        self._last_out_due = 0.0
        self._disconnected = False
        self._replies = 0  # replies produced (for the periodic faults)
        #: the latest reply frames written (tests compare them); bounded
        self.written: collections.deque[bytes] = collections.deque(maxlen=WRITTEN_KEPT)
        self.refused = 0  # clients refused while another was served
        self.dropped = 0  # clients dropped because they stopped reading
        self.truncated = 0  # partial telegrams dropped after the inter-byte timeout
        self.error: BaseException | None = None
        if pty:
            self._open_pty()
        else:
            self._open_tcp(host, int(tcp_port))

    def _open_pty(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line discipline: a byte pipe like rfcomm
        termios.tcflush(self._slave, termios.TCIOFLUSH)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self.url = self.device

    def _open_tcp(self, host: str, port: int) -> None:
        self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listen.bind((host, port))
        self._listen.listen(4)
        h, p = self._listen.getsockname()[:2]
        self.url = f"socket://{h}:{p}"
        self.tcp_address = (h, p)

    # ------------------------------------------------------------------ control
    def start(self) -> EmulatorServer:
        """Serve in a daemon thread; returns self."""
        self._thread = threading.Thread(target=self._run, name="nxtsim-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """Stop serving and close everything (joins the thread)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
        self._close_all()

    def serve_forever(self) -> None:
        """Serve in the calling thread until :meth:`stop`, a disconnect fault or Ctrl-C."""
        self._run()
        if self.error is not None:
            raise self.error

    def __enter__(self) -> EmulatorServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def alive(self) -> bool:
        """True while the server thread runs."""
        return self._thread is not None and self._thread.is_alive()

    # ------------------------------------------------------------------ loop
    def _fd(self) -> int | None:
        if self._master is not None:
            return self._master
        return self._conn.fileno() if self._conn is not None else None

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self._step()
        except Exception as exc:  # reported to the owner, never silent
            self.error = exc
        finally:
            self._close_all()

    def _step(self) -> None:
        now = time.monotonic()
        timeout = IDLE_TICK_S
        if self._events:
            timeout = min(timeout, self._events[0][0] - now)
        if self._reader.pending:
            timeout = min(timeout, self._last_byte + INTER_BYTE_TIMEOUT_S - now)
        fd = self._fd()
        listen = self._listen.fileno() if self._listen is not None else None
        rfds = [f for f in (fd, listen) if f is not None]
        wfds = [fd] if fd is not None and self._out else []
        readable: list[int] = []
        writable: list[int] = []
        if rfds:
            readable, writable, _ = select.select(rfds, wfds, [], max(0.0, timeout))
        else:
            time.sleep(max(0.0, timeout))
        if fd is not None and fd in readable:
            self._receive(fd)  # before accepting: a client that just closed frees its place
        if listen is not None and listen in readable:
            self._accept()
        if self._out and self._fd() is not None and self._fd() in writable:
            self._flush_out()
        self._check_timeouts()
        self.nxt.advance()
        if self.nxt.asleep:
            self._disconnect("the brick switched itself off: no KEEPALIVE within its sleep limit")
        self._run_due()

    def _accept(self) -> None:
        conn, peer = self._listen.accept()
        if self._conn is not None:
            # busy: refuse with a reset, so the client knows at once
            conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            conn.close()
            self.refused += 1
            self.log(f"refused a client from {peer[0]}:{peer[1]}: serving another one")
            return
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        self._conn = conn
        self._raw = None  # the first byte tells which protocol the client speaks
        self._reader = lcp.FrameReader()
        self._out.clear()
        self._events.clear()

    def _client_gone(self) -> None:
        if self._conn is not None:  # the TCP client went away: wait for the next one
            with contextlib.suppress(OSError):
                self._conn.close()
            self._conn = None
        self._events.clear()
        self._out.clear()
        self._reader = lcp.FrameReader()
        self._raw = False

    def _receive(self, fd: int) -> None:
        try:
            data = os.read(fd, 4096) if self._master is not None else self._conn.recv(4096)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._client_gone()
            return
        self._last_byte = time.monotonic()
        if self._raw is None:
            self._raw = data[0] == HELLO
            if self._raw:
                self._reader = RawTelegramReader()
        try:
            telegrams = self._reader.feed(data)
        except ProtocolError:
            telegrams = []  # out of step: the reader dropped its buffer; the brick ignores it
        for t in telegrams:
            if self._raw and t[0] in (HELLO, GOODBYE):
                if t[0] == HELLO:  # the link type, behind any reply due; GOODBYE: a close follows
                    due = max(self._last_byte, self._last_out_due)
                    self._last_out_due = due
                    heapq.heappush(self._events, (due, next(self._seq), "out", LINK_TYPE))
                continue
            due = max(self._last_byte + self.latency_s, self._last_in_due + self.tick_s)
            self._last_in_due = due
            heapq.heappush(self._events, (due, next(self._seq), "in", t))

    def _check_timeouts(self) -> None:
        now = time.monotonic()
        if self._reader.pending and now - self._last_byte >= INTER_BYTE_TIMEOUT_S:
            self._reader.clear()
            self.truncated += 1
        if self._out and now - self._out_since > self.stall_timeout_s:
            self.dropped += 1
            self.log(
                f"dropped a client that read no reply for {self.stall_timeout_s:g} s "
                f"({len(self._out)} bytes unread)"
            )
            if self._master is not None:
                with contextlib.suppress(OSError):
                    termios.tcflush(self._slave, termios.TCIFLUSH)  # its unread replies
                self._events.clear()
                self._out.clear()
                self._reader.clear()
            else:
                self._client_gone()

    def _run_due(self) -> None:
        now = time.monotonic()
        while self._events and self._events[0][0] <= now:
            _, _, kind, data = heapq.heappop(self._events)
            if kind == "in":
                self._handle(data)
            else:
                if not self._out:
                    self._out_since = time.monotonic()
                self._out += data
                self._flush_out()
            now = time.monotonic()

    def _handle(self, telegram: bytes) -> None:
        reply = self.nxt.handle(telegram)
        disc = self.nxt.faults.get("disconnect")
        if disc is not None and not self._disconnected and self.nxt.requests >= disc.n:
            self._disconnected = True  # once: a TCP server then takes the next client
            self._disconnect(f"disconnect fault after {disc.n} requests")
            return
        if reply is None:
            return
        self._replies += 1
        k = self._replies
        f = self.nxt.faults
        out = reply if self._raw else lcp.frame(reply)
        if "drop" in f and k % f["drop"].n == 0:
            return
        extra = 0.0
        if "delay" in f and k % f["delay"].n == 0:
            extra = (f["delay"].value or DEFAULT_DELAY_MS) / 1000.0
        if "corrupt" in f and k % f["corrupt"].n == 0:
            pos = (0, 2, 3, 4)[(k // f["corrupt"].n) % 4]
            b = bytearray(out)
            b[pos] ^= 0xFF
            out = bytes(b)
        due = max(time.monotonic() + self.latency_s + extra, self._last_out_due)
        parts = [out]
        if "split" in f and k % f["split"].n == 0 and len(out) > 1:
            parts = [out[: len(out) // 2], out[len(out) // 2 :]]
        for i, part in enumerate(parts):
            at = due + i * SPLIT_GAP_MS / 1000.0
            heapq.heappush(self._events, (at, next(self._seq), "out", part))
            self._last_out_due = at  # an ordered stream: what follows comes after
        self.written.append(out)

    def _flush_out(self) -> None:
        fd = self._fd()
        if fd is None:
            self._out.clear()
            return
        try:
            if self._master is not None:
                n = os.write(fd, self._out)
            else:
                n = self._conn.send(self._out)
        except BlockingIOError:
            return
        except OSError:
            self._out.clear()  # the client is gone; its next read tells it
            return
        if n:
            del self._out[:n]
            self._out_since = time.monotonic()

    def _disconnect(self, reason: str) -> None:
        self.closed_reason = reason
        self._events.clear()
        self._out.clear()
        if self._master is not None:
            self._stop.set()
            self._close_all()
        elif self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.shutdown(socket.SHUT_RDWR)
            self._client_gone()
            self.nxt.wake()

    def _close_all(self) -> None:
        for fd_name in ("_master", "_slave"):
            fd = getattr(self, fd_name)
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
                setattr(self, fd_name, None)
        for s_name in ("_conn", "_listen"):
            s = getattr(self, s_name)
            if s is not None:
                with contextlib.suppress(OSError):
                    s.close()
                setattr(self, s_name, None)
