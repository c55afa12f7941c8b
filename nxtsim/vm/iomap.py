"""The firmware modules' I/O maps as a program (IOMapRead/IOMapWrite) sees them: which bytes
the virtual NXT models, and where each one comes from.

Module names, ids and field offsets are firmware 1.29's (``c_*.iom`` and each module's
``HEADER`` in ``c_*.c``; NBC's ``NBCCommon.h`` publishes the same offsets). A field is modelled
when the virtual NXT has the state behind it: the output and input ports (through
:class:`nxtsim.vm.io.BrickIO`, as GETOUT/SETOUT and GETIN/SETIN see them), the buttons' counts
and state, the display's normal screen, the sound module, the battery voltage, the running
program's tick, status and name, the free flash and the brick's name (the Comm module's
BrickData name, which NXC's ``SetBrickDataName`` writes). Any other byte of a real module is
not modelled: :func:`read_iomap` and :func:`write_iomap` refuse it with ERR_INVALID_FIELD and a
warning naming the module and the bytes. A name that is no module of firmware 1.29 gets the
loader's LDR_MODULENOTFOUND, as on the brick.
"""

from __future__ import annotations

import fnmatch
import struct
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["MODULES", "Module", "Field", "MapState", "find_module", "read_iomap", "write_iomap"]

NO_ERR, ERR_INVALID_FIELD, ERR_INVALID_SIZE = 0, -17, -19
LDR_MODULENOTFOUND = -112  # LOADER_ERR_BYTE(0x9000): the loader found no such module
MAX_IOM_BUFFER_BYTES = 64  # MAX_IOM_BUFFER_SIZE: the most one call moves
PROG_RUNNING = 2
DISPLAY_ON, DISPLAY_REFRESH = 0x01, 0x02
BTNSTATE_PRESSED_STATE = 0x80
LCD_BYTES = 800  # 8 lines of 100 columns
NAME_BYTES = 16  # SIZE_OF_BT_NAME
FILENAME_BYTES = 20  # FILENAME_LENGTH + 1
SLEEP_TIMEOUT_MIN = 10  # the brick's default sleep timer


class MapState:
    """The I/O-map state no other part of the VM keeps: the brick's name, the display flags, the
    bases of the button counts a program reset."""

    def __init__(self, brick_name: str = "NXT") -> None:
        self.brick_name = brick_name
        self.display_flags = DISPLAY_ON | DISPLAY_REFRESH
        self.pressed_base = [0, 0, 0, 0]
        self.sleep_timeout_min = SLEEP_TIMEOUT_MIN


@dataclass(frozen=True)
class Field:
    """``size`` bytes at ``offset``: ``fmt`` a struct code (or ``"s"`` for a byte string),
    ``get(vm)`` its value now, ``put(vm, value)`` a write (None: read-only on the brick)."""

    name: str
    offset: int
    size: int
    fmt: str
    get: Callable
    put: Callable | None = None

    def pack(self, vm) -> bytes:
        value = self.get(vm)
        if self.fmt == "s":
            return bytes(value)[: self.size].ljust(self.size, b"\0")
        return struct.pack("<" + self.fmt, value)

    def unpack(self, data: bytes):
        return data if self.fmt == "s" else struct.unpack("<" + self.fmt, data)[0]


@dataclass(frozen=True)
class Module:
    """One firmware module: its name as programs give it, its id, the fields modelled."""

    name: str
    module_id: int
    fields: tuple[Field, ...]


def _cstr(text: str, size: int) -> bytes:
    return text.encode("latin-1", "replace")[: size - 1].ljust(size, b"\0")


def _text(data: bytes) -> str:
    return bytes(data).split(b"\0", 1)[0].decode("latin-1")


# ---------------------------------------------------------------------- output and input ports
# (field name, offset in the port's record, struct code, BrickIO field): c_output.iom OUTPUT
_OUT = [("TachoCount", 0, "i", 4), ("BlockTachoCount", 4, "i", 13), ("RotationCount", 8, "i", 14),
        ("TachoLimit", 12, "I", 5), ("Flags", 18, "B", 0), ("Mode", 19, "B", 1),
        ("Speed", 20, "b", 2), ("ActualSpeed", 21, "b", 3), ("RegPParameter", 22, "B", 10),
        ("RegIParameter", 23, "B", 11), ("RegDParameter", 24, "B", 12), ("RunState", 25, "B", 6),
        ("RegMode", 26, "B", 8), ("Overloaded", 27, "B", 9), ("SyncTurnParameter", 28, "b", 7)]  # fmt: skip
_OUT_READ_ONLY = {"TachoCount", "BlockTachoCount", "RotationCount", "ActualSpeed", "Overloaded"}
OUTPUT_PORT_BYTES = 32
# c_input.iom INPUTSTRUCT: the fields GETIN/SETIN reach (BrickIO: type 0, mode 1, raw 2,
# normalised 3, scaled 4, invalid 5)
_IN = [("ADRaw", 2, "H", 2), ("SensorRaw", 4, "H", 3), ("SensorValue", 6, "h", 4),
       ("SensorType", 8, "B", 0), ("SensorMode", 9, "B", 1), ("InvalidData", 16, "B", 5)]  # fmt: skip
_IN_READ_ONLY = {"ADRaw", "SensorRaw", "SensorValue"}
INPUT_PORT_BYTES = 20


def _wrap(value: int, fmt: str) -> int:
    bits = 8 * struct.calcsize(fmt)
    value &= (1 << bits) - 1
    return value - (1 << bits) if fmt.islower() and value >> (bits - 1) else value


def _output_fields() -> tuple[Field, ...]:
    out = []
    for port in range(3):
        for name, off, fmt, f in _OUT:
            get = lambda vm, p=port, f=f, fmt=fmt: _wrap(vm.io.get_output(p, f), fmt)  # noqa: E731
            put = None if name in _OUT_READ_ONLY else (
                lambda vm, v, p=port, f=f: vm.io.set_output(p, [(f, v)]))  # fmt: skip
            out.append(Field(f"{name}[{port}]", port * OUTPUT_PORT_BYTES + off,
                             struct.calcsize(fmt), fmt, get, put))  # fmt: skip
    return tuple(out)


def _input_fields() -> tuple[Field, ...]:
    out = []
    for port in range(4):
        for name, off, fmt, f in _IN:
            get = lambda vm, p=port, f=f, fmt=fmt: _wrap(vm.io.get_input(p, f), fmt)  # noqa: E731
            put = None if name in _IN_READ_ONLY else (
                lambda vm, v, p=port, f=f: vm.io.set_input(p, f, v))  # fmt: skip
            out.append(Field(f"{name}[{port}]", port * INPUT_PORT_BYTES + off,
                             struct.calcsize(fmt), fmt, get, put))  # fmt: skip
    return tuple(out)


# ---------------------------------------------------------------------- buttons
def _presses(vm, button: int) -> int:
    return sum(1 for t, b in vm.sys.buttons.presses if b == button and t <= vm.tick)


def _button_fields() -> tuple[Field, ...]:
    out = []
    for b in range(4):

        def pressed(vm, b=b):
            return (_presses(vm, b) - vm.sys.maps.pressed_base[b]) & 0xFF

        def set_pressed(vm, v, b=b):
            vm.sys.maps.pressed_base[b] = _presses(vm, b) - v

        def released(vm, b=b):
            return (vm.sys.buttons.releases(b, vm.tick) - vm.sys.button_reset[b]) & 0xFF

        def set_released(vm, v, b=b):
            vm.sys.button_reset[b] = vm.sys.buttons.releases(b, vm.tick) - v

        def state(vm, b=b):
            return BTNSTATE_PRESSED_STATE if vm.sys.buttons.pressed(b, vm.tick) else 0

        zero = lambda vm: 0  # noqa: E731  (a scripted press is short: no long presses)
        out += [Field(f"PressedCnt[{b}]", 8 * b, 1, "B", pressed, set_pressed),
                Field(f"LongPressCnt[{b}]", 8 * b + 1, 1, "B", zero),
                Field(f"ShortRelCnt[{b}]", 8 * b + 2, 1, "B", released, set_released),
                Field(f"LongRelCnt[{b}]", 8 * b + 3, 1, "B", zero),
                Field(f"RelCnt[{b}]", 8 * b + 4, 1, "B", released, set_released),
                Field(f"State[{b}]", 32 + b, 1, "B", state)]  # fmt: skip
    return tuple(out)


# ---------------------------------------------------------------------- display, sound, ui, ...
def _set_screen(vm, data: bytes, start: int = 0) -> None:
    lcd = vm.sys.lcd
    lcd.buf[start : start + len(data)] = data
    lcd.dirty = True
    lcd.updates += 1


def _set_display_flags(vm, v: int) -> None:
    vm.sys.maps.display_flags = v
    if not v & DISPLAY_ON:
        vm.sys.note("Display.mod Flags: the virtual LCD does not switch off (DISPLAY_ON cleared)")


def _battery(vm) -> int:
    vm.sync()
    mv = int(vm.brick.battery_level()) & 0xFFFF
    vm.log("battery", -1, "mV", mv)
    return mv


def _set_brick_name(vm, data: bytes) -> None:
    vm.sys.maps.brick_name = _text(data)
    vm.log("brick", -1, "name", vm.sys.maps.brick_name)


def _sound_field(attr: str):
    def put(vm, v):
        setattr(vm.sys.sound, attr, v)

    return put


def _sound_flags(vm, v: int) -> None:
    if v & 0x01:  # SOUND_FLAGS_UPDATE: play what the fields say
        vm.sys.sound.update()


def _sound_state(vm, v: int) -> None:
    if v == 0x04:  # SOUND_STATE_STOP
        vm.sys.sound.stop()


_S = lambda vm: vm.sys.sound  # noqa: E731
SOUND_FIELDS = (
    Field("Freq", 0, 2, "H", lambda vm: _S(vm).freq_hz, _sound_field("freq_hz")),
    Field("Duration", 2, 2, "H", lambda vm: _S(vm).duration_ms, _sound_field("duration_ms")),
    Field("SampleRate", 4, 2, "H", lambda vm: _S(vm).sample_rate_hz, _sound_field("sample_rate_hz")),
    Field("SoundFilename", 6, FILENAME_BYTES, "s", lambda vm: _cstr(_S(vm).filename, FILENAME_BYTES),
          lambda vm, d: _sound_field("filename")(vm, _text(d))),
    Field("Flags", 26, 1, "B", lambda vm: _S(vm).flags(), _sound_flags),
    Field("State", 27, 1, "B", lambda vm: _S(vm).current_state(), _sound_state),
    Field("Mode", 28, 1, "B", lambda vm: _S(vm).mode, _sound_field("mode")),
    Field("Volume", 29, 1, "B", lambda vm: _S(vm).volume, lambda vm, v: _sound_field("volume")(vm, min(4, v))),
)  # fmt: skip

MODULES: tuple[Module, ...] = (
    Module("Command.mod", 0x00010001, (
        Field("Tick", 20, 4, "I", lambda vm: vm.tick_now() & 0xFFFFFFFF),
        Field("ProgStatus", 28, 1, "B", lambda vm: PROG_RUNNING),
        Field("Awake", 29, 1, "B", lambda vm: 1),
        Field("FileName", 32, FILENAME_BYTES, "s", lambda vm: _cstr(vm.prog.name, FILENAME_BYTES)),
    )),
    Module("Output.mod", 0x00020001, _output_fields()),
    Module("Input.mod", 0x00030001, _input_fields()),
    Module("Button.mod", 0x00040001, _button_fields()),
    Module("Comm.mod", 0x00050001, (
        Field("BrickDataName", 1126, NAME_BYTES, "s",
              lambda vm: _cstr(vm.sys.maps.brick_name, NAME_BYTES), _set_brick_name),
    )),
    Module("IOCtrl.mod", 0x00060001, ()),
    Module("Sound.mod", 0x00080001, SOUND_FIELDS),
    Module("Loader.mod", 0x00090001, (
        Field("FreeUserFlash", 4, 4, "I", lambda vm: vm.sys.files.free_bytes()),
    )),
    Module("Display.mod", 0x000A0001, (
        Field("Flags", 117, 1, "B", lambda vm: vm.sys.maps.display_flags, _set_display_flags),
        Field("Normal", 119, LCD_BYTES, "s", lambda vm: bytes(vm.sys.lcd.buf), _set_screen),
    )),
    Module("Low Speed.mod", 0x000B0001, ()),
    Module("Ui.mod", 0x000C0001, (
        Field("BatteryVoltage", 4, 2, "H", _battery),
        Field("SleepTimeout", 33, 1, "B", lambda vm: vm.sys.maps.sleep_timeout_min,
              lambda vm, v: setattr(vm.sys.maps, "sleep_timeout_min", v)),
        Field("Rechargeable", 35, 1, "B", lambda vm: 0),  # six AA cells (docs/physics.md)
    )),
)  # fmt: skip


def find_module(name_or_id: str | int) -> Module | None:
    """The module a program names (case-insensitive, wildcards as the loader's FINDFIRSTMODULE
    takes them, first match) or gives by id; None if firmware 1.29 has none."""
    for m in MODULES:
        if isinstance(name_or_id, int):
            if m.module_id == name_or_id:
                return m
        elif fnmatch.fnmatch(m.name.lower(), name_or_id.lower()):
            return m
    return None


def _fields_in(module: Module, offset: int, count: int) -> tuple[list[Field], list[int]]:
    """The fields overlapping bytes offset..offset+count-1, and the bytes no field covers."""
    end = offset + count
    hits = [f for f in module.fields if f.offset < end and offset < f.offset + f.size]
    covered = set()
    for f in hits:
        covered.update(range(max(f.offset, offset), min(f.offset + f.size, end)))
    return hits, [b for b in range(offset, end) if b not in covered]


def _refuse(vm, module: Module, what: str, offset: int, count: int, missing: list[int]) -> int:
    names = ", ".join(sorted({f.name.split("[")[0] for f in module.fields})) or "none"
    where = f"bytes {offset}..{offset + count - 1}" if count > 1 else f"byte {offset}"
    gap = f"{missing[0]}..{missing[-1]}" if len(missing) > 1 else f"{missing[0]}"
    vm.sys.note(
        f"{what} of {module.name} {where} is not modelled (byte {gap} is no modelled field; "
        f"modelled: {names}): the program got ERR_INVALID_FIELD"
    )
    return ERR_INVALID_FIELD


def read_iomap(vm, module_name: str | int, offset: int, count: int) -> tuple[int, bytes]:
    """IOMapRead: (status, ``count`` bytes from ``offset``) of a module's map, now."""
    if count > MAX_IOM_BUFFER_BYTES:
        return ERR_INVALID_SIZE, b""
    module = find_module(module_name)
    if module is None:
        vm.sys.note(f"IOMapRead of {module_name!r}: firmware 1.29 has no such module "
                    "(the program got LDR_MODULENOTFOUND)")  # fmt: skip
        return LDR_MODULENOTFOUND, b""
    hits, missing = _fields_in(module, offset, count)
    if missing:
        return _refuse(vm, module, "IOMapRead", offset, count, missing), bytes(count)
    image = bytearray(count)
    for f in hits:
        data = f.pack(vm)
        lo, hi = max(f.offset, offset), min(f.offset + f.size, offset + count)
        image[lo - offset : hi - offset] = data[lo - f.offset : hi - f.offset]
    return NO_ERR, bytes(image)


def write_iomap(vm, module_name: str | int, offset: int, data: bytes) -> int:
    """IOMapWrite: store ``data`` at ``offset`` of a module's map; the status."""
    if len(data) > MAX_IOM_BUFFER_BYTES:
        return ERR_INVALID_SIZE
    module = find_module(module_name)
    if module is None:
        vm.sys.note(f"IOMapWrite of {module_name!r}: firmware 1.29 has no such module "
                    "(the program got LDR_MODULENOTFOUND)")  # fmt: skip
        return LDR_MODULENOTFOUND
    hits, missing = _fields_in(module, offset, len(data))
    read_only = [f.name for f in hits if f.put is None]
    if missing or read_only:
        if not missing:
            vm.sys.note(f"IOMapWrite of {module.name} {', '.join(read_only)}: read-only on the "
                        "brick (the firmware overwrites it); the program got ERR_INVALID_FIELD")  # fmt: skip
            return ERR_INVALID_FIELD
        return _refuse(vm, module, "IOMapWrite", offset, len(data), missing)
    for f in hits:
        lo, hi = max(f.offset, offset), min(f.offset + f.size, offset + len(data))
        if f.fmt == "s" and f.name == "Normal":
            _set_screen(vm, data[lo - offset : hi - offset], lo - f.offset)
            continue
        current = bytearray(f.pack(vm))
        current[lo - f.offset : hi - f.offset] = data[lo - offset : hi - offset]
        f.put(vm, f.unpack(bytes(current)))
    return NO_ERR
