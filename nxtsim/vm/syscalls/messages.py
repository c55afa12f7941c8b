"""Mailbox syscalls (MessageWrite, MessageRead) on :class:`nxtsim.robot.mailboxes.Mailboxes`.

Layouts from ``c_cmd.c`` (``cCmdWrapMessageWrite``: status, queue, message string;
``cCmdWrapMessageRead``: status, queue, remove, message string out). A read of an empty queue
gives the empty string and STAT_MSG_EMPTY_MAILBOX. On an empty inbox (0-9) the firmware would
also ask its Bluetooth slaves for a message; the virtual NXT has none (no connection is
configured), so, as on a brick without slaves, nothing more happens.
"""

from __future__ import annotations

from nxtsim.robot.mailboxes import NO_ERR
from nxtsim.vm.syscalls.files import cstring, put

__all__ = ["MESSAGE_CALLS", "MAX_LOGGED_MESSAGES"]

MAX_LOGGED_MESSAGES = 1000  # MessageWrite calls kept in summary.json (the count goes on)


def _message_write(vm, m):
    V = vm.ds.values
    box = V[m[1]] & 0xFF
    data = bytes(x & 0xFF for x in V[m[2]])  # the string with its NUL, as the firmware counts
    status = vm.sys.mailboxes.write(box, data)
    put(vm, m[0], status)
    st = vm.sys
    if len(st.messages_written) < MAX_LOGGED_MESSAGES:
        st.messages_written.append({"time_ms": vm.tick, "box": box, "text": cstring(V[m[2]]),
                                    "status": status})  # fmt: skip
    vm.log("message", -1, f"write box {box}", cstring(V[m[2]]))


def _message_read(vm, m):
    V = vm.ds.values
    box = V[m[1]] & 0xFF
    status, data = vm.sys.mailboxes.read(box, bool(V[m[2]]))
    if status == NO_ERR:
        body = list(data)
        V[m[3]] = body if body and body[-1] == 0 else body + [0]
        vm.sys.messages_read += 1
        vm.log("message", -1, f"read box {box}", cstring(body))
    else:
        V[m[3]] = [0]
    put(vm, m[0], status)


#: syscall name -> (implementation, number of cluster members it needs)
MESSAGE_CALLS = {
    "MessageWrite": (_message_write, 3),
    "MessageRead": (_message_read, 4),
}
