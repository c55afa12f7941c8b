"""The brick's message queues ("mailboxes"): what a program's MessageWrite/MessageRead and a
PC's LCP MESSAGEWRITE/MESSAGEREAD share.

Firmware 1.29 facts (``c_cmd.h``, ``c_cmd.c``: ``cCmdMessageWrite``, ``cCmdMessageGetSize``,
``cCmdMessageRead``):

- 20 queues: 0-9 are the inboxes a PC or a master brick writes to, 10-19 the outboxes
  ("response" mailboxes, NXC's ``SendResponseString``) a PC reads with MESSAGEREAD;
- each queue holds at most 5 messages; a write to a full queue drops its oldest message;
- a message is a string of at most 59 bytes including its NUL terminator; a longer one is
  refused with ERR_INVALID_SIZE, a queue id of 20 or more with ERR_INVALID_QUEUE;
- reading an empty queue answers STAT_MSG_EMPTY_MAILBOX (0x40); a read may leave the message
  in the queue (``remove=False``);
- the queues belong to the running program: starting a program empties them (``clear``), and
  with no program running the firmware answers ERR_NO_PROG (the caller's check).

One object per brick, so that the program's VM and the emulated brick's LCP side can hold the
same queues; thread-safe. The statuses are the firmware's signed NXT_STATUS; LCP carries the same byte
(-18 is 0xEE), :mod:`nxtsim.link.emulator_commands` sends ``status & 0xFF``.
"""

from __future__ import annotations

import threading
from collections import deque

__all__ = [
    "Mailboxes",
    "QUEUE_COUNT",
    "INBOX_COUNT",
    "MESSAGES_PER_QUEUE",
    "MAX_MESSAGE_BYTES",
    "NO_ERR",
    "STAT_MSG_EMPTY_MAILBOX",
    "ERR_INVALID_QUEUE",
    "ERR_INVALID_SIZE",
    "ERR_NO_PROG",
]

QUEUE_COUNT = 20  # MESSAGE_QUEUE_COUNT
INBOX_COUNT = QUEUE_COUNT // 2  # INCOMING_QUEUE_COUNT: 0-9 in, 10-19 out
MESSAGES_PER_QUEUE = 5
MAX_MESSAGE_BYTES = 59  # MAX_MESSAGE_SIZE, the NUL terminator included
NO_ERR = 0
STAT_MSG_EMPTY_MAILBOX = 0x40  # 64
ERR_INVALID_QUEUE = -18  # 0xEE
ERR_INVALID_SIZE = -19  # 0xED
ERR_NO_PROG = -20  # 0xEC


class Mailboxes:
    """The 20 message queues of one brick; messages are bytes as the firmware stores them
    (the string's bytes and its NUL terminator)."""

    def __init__(self) -> None:
        self.queues: list[deque[bytes]] = [deque() for _ in range(QUEUE_COUNT)]
        self.dropped = 0  # messages pushed out of a full queue
        self._lock = threading.Lock()

    def clear(self) -> None:
        """Empty every queue (a program starts)."""
        with self._lock:
            for q in self.queues:
                q.clear()

    def write(self, box: int, data: bytes) -> int:
        """Queue ``data`` in ``box``; the firmware's status (0, ERR_INVALID_QUEUE,
        ERR_INVALID_SIZE). A full queue drops its oldest message first."""
        if not 0 <= box < QUEUE_COUNT:
            return ERR_INVALID_QUEUE
        if len(data) > MAX_MESSAGE_BYTES:
            return ERR_INVALID_SIZE
        with self._lock:
            q = self.queues[box]
            if len(q) >= MESSAGES_PER_QUEUE:
                q.popleft()
                self.dropped += 1
            q.append(bytes(data))
        return NO_ERR

    def size(self, box: int) -> int:
        """Messages waiting in ``box`` (0 for a queue that does not exist)."""
        if not 0 <= box < QUEUE_COUNT:
            return 0
        with self._lock:
            return len(self.queues[box])

    def read(self, box: int, remove: bool = True) -> tuple[int, bytes]:
        """(status, the oldest message of ``box``, or b"" with STAT_MSG_EMPTY_MAILBOX or
        ERR_INVALID_QUEUE); ``remove`` takes it out of the queue."""
        if not 0 <= box < QUEUE_COUNT:
            return ERR_INVALID_QUEUE, b""
        with self._lock:
            q = self.queues[box]
            if not q:
                return STAT_MSG_EMPTY_MAILBOX, b""
            return NO_ERR, (q.popleft() if remove else q[0])

    def pending(self) -> dict[int, list[bytes]]:
        """The messages still queued, by box (empty boxes left out)."""
        with self._lock:
            return {i: list(q) for i, q in enumerate(self.queues) if q}
