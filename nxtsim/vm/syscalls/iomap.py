"""IOMapRead and IOMapWrite (``c_cmd.c``: ``cCmdWrapIOMapRead``: status, module name, offset,
count, buffer out; ``cCmdWrapIOMapWrite``: status, module name, offset, buffer) on the modules
:mod:`nxtsim.vm.iomap` models."""

from __future__ import annotations

from nxtsim.vm.iomap import read_iomap, write_iomap
from nxtsim.vm.syscalls.files import cstring, put

__all__ = ["IOMAP_CALLS"]


def _iomap_read(vm, m):
    V = vm.ds.values
    status, data = read_iomap(vm, cstring(V[m[1]]), V[m[2]] & 0xFFFF, V[m[3]] & 0xFFFF)
    put(vm, m[0], status)
    V[m[4]] = list(data)


def _iomap_write(vm, m):
    V = vm.ds.values
    data = bytes(x & 0xFF for x in V[m[3]])
    put(vm, m[0], write_iomap(vm, cstring(V[m[1]]), V[m[2]] & 0xFFFF, data))


#: syscall name -> (implementation, number of cluster members it needs)
IOMAP_CALLS = {
    "IOMapRead": (_iomap_read, 5),
    "IOMapWrite": (_iomap_write, 4),
}
