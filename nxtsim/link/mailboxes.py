"""The brick's mailboxes: the message queues a program and the PC share (firmware 1.29).

Facts (``c_cmd.h``, ``cCmdMessageWrite`` / ``cCmdMessageRead`` in ``c_cmd.c``):

- 20 queues. 0..9 are the program's inboxes: the PC writes them with MESSAGEWRITE and the
  program reads them (NXC ``ReceiveMessage(queue, ...)``). 10..19 are its outboxes: the program
  writes them (NXC ``SendResponseString(queue, ...)`` writes ``queue + 10``) and the PC reads them
  with MESSAGEREAD. The firmware does not enforce that split; neither does this class.
- Each queue holds at most 5 messages; a write to a full queue drops the oldest message.
- A message is at most 59 bytes including its NUL terminator (the LCP side checks the NUL).

The API, used by the emulator (LCP) and by the virtual machine's MessageWrite / MessageRead
syscalls. The emulator keeps its :class:`Mailboxes` as ``nxt.mailboxes`` (a runner factory sees
it) and hands it to ``program_runner(name, rxe, brick_files, mailboxes=...)`` when the runner
takes that keyword. Messages are stored as the firmware stores them: the bytes with their NUL.

- ``write(box, data) -> status``: append ``data`` (bytes) to queue ``box``. Returns 0 (success),
  0xEE (INVALID_QUEUE: ``box`` not in 0..19) or 0xED (ILLEGAL_SIZE: more than 59 bytes).
- ``read(box, remove=True) -> (status, data)``: the oldest message of queue ``box``, taken off it
  if ``remove``. Status 0 with the bytes, 0x40 (MAILBOX_EMPTY) with ``b""``, or 0xEE.
- ``size(box)``: messages waiting; ``clear()``: empty every queue (a program starts or stops).

The status numbers are :class:`nxtsim.link.telegram.Status` (the VM's syscalls return the same
codes to the program). All methods are thread-safe.
"""

from __future__ import annotations

import collections
import threading

from nxtsim.link.telegram import Status

__all__ = ["QUEUES", "INBOXES", "QUEUE_DEPTH", "MAX_MESSAGE_BYTES", "Mailboxes"]

QUEUES = 20  # message queues (MESSAGE_QUEUE_COUNT)
INBOXES = QUEUES // 2  # queues 0..9 are the program's inboxes (INCOMING_QUEUE_COUNT)
QUEUE_DEPTH = 5  # messages per queue (MESSAGES_PER_QUEUE)
MAX_MESSAGE_BYTES = 59  # bytes per message, NUL included (MAX_MESSAGE_SIZE)


class Mailboxes:
    """The 20 message queues of one brick."""

    def __init__(self) -> None:
        self._queues = [collections.deque(maxlen=QUEUE_DEPTH) for _ in range(QUEUES)]
        self._lock = threading.Lock()
        self.dropped = 0  # messages pushed out of a full queue

    def write(self, box: int, data: bytes) -> int:
        """Append ``data`` to queue ``box``; the status as the firmware returns it."""
        if not isinstance(box, int) or not 0 <= box < QUEUES:
            return Status.INVALID_QUEUE
        data = bytes(data)
        if len(data) > MAX_MESSAGE_BYTES:
            return Status.ILLEGAL_SIZE
        with self._lock:
            q = self._queues[box]
            if len(q) == QUEUE_DEPTH:
                self.dropped += 1  # the deque drops the oldest, as the firmware does
            q.append(data)
        return Status.SUCCESS

    def read(self, box: int, remove: bool = True) -> tuple[int, bytes]:
        """``(status, message)``: the oldest message of queue ``box``."""
        if not isinstance(box, int) or not 0 <= box < QUEUES:
            return Status.INVALID_QUEUE, b""
        with self._lock:
            q = self._queues[box]
            if not q:
                return Status.MAILBOX_EMPTY, b""
            return Status.SUCCESS, q.popleft() if remove else q[0]

    def size(self, box: int) -> int:
        """Messages waiting in queue ``box`` (0 for a queue that does not exist)."""
        if not isinstance(box, int) or not 0 <= box < QUEUES:
            return 0
        with self._lock:
            return len(self._queues[box])

    def clear(self) -> None:
        """Empty every queue (the firmware's queues live in the program's dataspace)."""
        with self._lock:
            for q in self._queues:
                q.clear()
