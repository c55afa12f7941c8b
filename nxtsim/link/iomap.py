"""The emulated brick's firmware modules and their I/O maps (READIOMAP / WRITEIOMAP, FINDFIRSTMODULE).

Module names, ids and the order FINDFIRSTMODULE lists them in are firmware 1.29's
(``pModuleHeaders`` in ``m_sched.c``, each module's ``HEADER``); I/O map sizes are the sizes of
the firmware's ``IOMAP*`` structures (``c_*.iom``, ARM alignment) and field offsets are NBC's
published ones (``NBCCommon.h``: ``DisplayOffsetNormal`` = 119, ``UIOffsetBatteryVoltage`` = 4 ...).

What a read shows is live where the emulated brick models it:

- Display.mod: the 100 x 64 screen (``Normal``, 8 lines of 100 column bytes, bit 0 the top row of
  a line) is the running program's LCD when the program runner provides one (``handle.screen``),
  else the brick's own screen buffer, which WRITEIOMAP can draw into; Flags says display on.
- Ui.mod: battery voltage, sleep timeout (minutes), volume, rechargeable (no: AA cells).
- Loader.mod: free user flash. Command.mod: the tick (ms), the running program's file name.
- Comm.mod: the brick's name (SETBRICKNAME, or a program's SetBrickDataName) and its address.
- Output.mod / Input.mod: each port's counts, limit, mode, power, run state, regulation, turn
  ratio / sensor type, mode, raw, normalised and scaled values (what GETOUTPUTSTATE and
  GETINPUTVALUES answer).
- Sound.mod: the tone or file playing, its state, mode and volume. Button.mod: no button pressed.

Everything else (Low Speed.mod's buffers, the Bluetooth tables, the VM's memory pool, IOCtrl) is
kept as bytes a client may write and read back, and the first read or write of it says once, in
the server log, that it is not modelled.
"""

from __future__ import annotations

import fnmatch
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from nxtsim.link.telegram import Status

__all__ = ["Module", "MODULES", "SCREEN_OFFSET", "SCREEN_BYTES", "SoundState", "IoMaps"]

SCREEN_OFFSET = 119  # Display.mod: Normal[8][100] (DisplayOffsetNormal)
SCREEN_BYTES = 800  # 100 columns x 8 lines of 8 pixels
DISPLAY_FLAGS_OFFSET = 117  # Display.mod: Flags; DISPLAY_ON | DISPLAY_REFRESH
COMM_NAME_OFFSET = 1126  # Comm.mod: BrickData.Name (16 bytes)
COMM_ADDRESS_OFFSET = 1144  # Comm.mod: BrickData.BdAddr (7 bytes)
OUTPUT_STRIDE, INPUT_STRIDE = 32, 20  # bytes per port in Output.mod / Input.mod


@dataclass(frozen=True)
class Module:
    """A firmware module: name as FINDFIRSTMODULE gives it, id, I/O map size and the byte
    ranges (start, end) the emulated brick models."""

    name: str
    module_id: int
    iomap_size: int  # bytes
    modelled: tuple[tuple[int, int], ...]
    writable: tuple[tuple[int, int], ...] = ()  # what a WRITEIOMAP there acts on


def _ports(stride: int, count: int, spans: tuple[tuple[int, int], ...]) -> tuple:
    return tuple((p * stride + a, p * stride + b) for p in range(count) for a, b in spans)


MODULES: tuple[Module, ...] = (
    Module("Comm.mod", 0x00050001, 1896, ((COMM_NAME_OFFSET, COMM_ADDRESS_OFFSET + 7),),
           ((COMM_NAME_OFFSET, COMM_NAME_OFFSET + 16),)),
    Module("Input.mod", 0x00030001, 416, _ports(INPUT_STRIDE, 4, ((2, 11), (16, 17)))),
    Module("Button.mod", 0x00040001, 36, ((0, 36),)),
    Module("Display.mod", 0x000A0001, 1720, ((DISPLAY_FLAGS_OFFSET, 919),), ((SCREEN_OFFSET, 919),)),
    Module("Loader.mod", 0x00090001, 8, ((4, 8),)),
    Module("Low Speed.mod", 0x000B0001, 167, ()),
    Module(
        "Output.mod",
        0x00020001,
        100,
        _ports(OUTPUT_STRIDE, 3, ((0, 16), (19, 21), (25, 27), (28, 29))),
    ),  # fmt: skip
    Module("Sound.mod", 0x00080001, 30, ((0, 30),), ((29, 30),)),
    Module("IOCtrl.mod", 0x00060001, 2, ()),
    Module("Command.mod", 0x00010001, 32828, ((20, 24), (32, 52))),
    Module("Ui.mod", 0x000C0001, 40, ((4, 6), (33, 34), (35, 37)), ((33, 34), (36, 37))),
)  # fmt: skip
_BY_ID = {m.module_id: m for m in MODULES}


@dataclass
class SoundState:
    """Sound.mod as PLAYTONE, PLAYSOUNDFILE and STOPSOUNDPLAYBACK leave it (the emulated brick
    makes no sound: it keeps what plays and until when)."""

    freq_hz: int = 0
    duration_ms: int = 0
    filename: str = ""
    mode: int = 0  # SOUND_MODE: 0 once, 1 loop, 2 tone
    volume: int = 4  # 0..4
    until_ms: float = 0.0  # brick time the tone or file ends (inf for a loop)
    played: list = field(default_factory=list)  # (brick ms, "tone 440 Hz 100 ms" / "file x")

    def state(self, now_ms: float) -> tuple[int, int]:
        """(Flags, State): running and TONE (3) or FILE (2) while playing, else idle."""
        if now_ms >= self.until_ms:
            return 0, 0
        return 0x02, 0x03 if self.mode == 2 else 0x02


class IoMaps:
    """The I/O maps of one emulated brick; ``nxt`` gives the live values (see the module text)."""

    def __init__(self, nxt: Any, warn: Callable[[str], None]) -> None:
        self.nxt = nxt
        self.warn = warn
        self.stored = {m.module_id: bytearray(m.iomap_size) for m in MODULES}
        self.screen = bytearray(SCREEN_BYTES)  # the brick's own screen (no program drawing)
        self._search: list[Module] | None = None
        self._noted: set[tuple[str, int]] = set()

    # ------------------------------------------------------------------ modules
    def find_first(self, pattern: str) -> tuple[int, Module | None]:
        """FINDFIRSTMODULE: (status, module); one search at a time (0x81 NO_MORE_HANDLES)."""
        if self._search is not None:
            return Status.NO_MORE_HANDLES, None
        self._search = [m for m in MODULES if fnmatch.fnmatchcase(m.name.lower(), pattern.lower())]
        return self.find_next()

    def find_next(self) -> tuple[int, Module | None]:
        """FINDNEXTMODULE: (status, module), 0x90 MODULE_NOT_FOUND when none is left."""
        if not self._search:
            return Status.MODULE_NOT_FOUND, None
        return Status.SUCCESS, self._search.pop(0)

    def close(self) -> int:
        """CLOSEMODULEHANDLE: the search ends (always SUCCESS, as on the brick)."""
        self._search = None
        return Status.SUCCESS

    # ------------------------------------------------------------------ read / write
    def read(self, module_id: int, offset: int, count: int) -> tuple[int, bytes]:
        """READIOMAP: (status, bytes); 0x90 for an unknown module, 0x91 past its end."""
        m = _BY_ID.get(module_id)
        if m is None:
            return Status.MODULE_NOT_FOUND, b""
        if offset + count > m.iomap_size:
            return Status.OUT_OF_BOUNDARY, b""
        self._note(m, offset, count, m.modelled, "reads the bytes last written (zeros at first)")
        image = self._image(m)
        return Status.SUCCESS, bytes(image[offset : offset + count])

    def write(self, module_id: int, offset: int, data: bytes) -> tuple[int, int]:
        """WRITEIOMAP: (status, bytes written)."""
        m = _BY_ID.get(module_id)
        if m is None:
            return Status.MODULE_NOT_FOUND, 0
        if offset + len(data) > m.iomap_size:
            return Status.OUT_OF_BOUNDARY, 0
        what = "keeps the bytes but nothing acts on them (a read shows the live values)"
        self._note(m, offset, len(data), m.writable, what)
        self.stored[module_id][offset : offset + len(data)] = data
        self._apply(m, offset, data)
        return Status.SUCCESS, len(data)

    def _note(self, m: Module, offset: int, count: int, ranges: tuple, what: str) -> None:
        inside = any(a <= offset and offset + count <= b for a, b in ranges)
        key = (m.name, 0 if "reads" in what else 1)
        if count and not inside and key not in self._noted:
            self._noted.add(key)
            verb = "reading" if key[1] == 0 else "writing"
            self.warn(
                f"I/O map {m.name} bytes {offset}..{offset + count - 1}: {verb} them is not "
                f"modelled by the emulated brick: it {what} (modelled: "
                + (", ".join(f"{a}..{b - 1}" for a, b in ranges) or "none")
                + ")"
            )

    # ------------------------------------------------------------------ live values
    def _image(self, m: Module) -> bytearray:
        img = bytearray(self.stored[m.module_id])
        render = getattr(self, "_render_" + m.name.split(".")[0].replace(" ", "").lower(), None)
        if render is not None:
            render(img)
        return img

    def _render_display(self, img: bytearray) -> None:
        img[DISPLAY_FLAGS_OFFSET] = 0x03  # DISPLAY_ON | DISPLAY_REFRESH
        img[SCREEN_OFFSET : SCREEN_OFFSET + SCREEN_BYTES] = self.nxt.screen_bytes()

    def _render_ui(self, img: bytearray) -> None:
        struct.pack_into("<H", img, 4, int(self.nxt.battery_mv()) & 0xFFFF)
        img[33] = min(255, int(self.nxt.sleep_limit_ms // 60000))
        img[35] = 0  # not rechargeable: six AA cells
        img[36] = self.nxt.sound.volume

    def _render_loader(self, img: bytearray) -> None:
        struct.pack_into("<I", img, 4, self.nxt.free_flash())

    def _render_command(self, img: bytearray) -> None:
        struct.pack_into("<I", img, 20, int(self.nxt.sim_ms) & 0xFFFFFFFF)
        name = (self.nxt.program_name() or "").encode("ascii", "replace")[:19]
        img[32:52] = name.ljust(20, b"\0")

    def _render_comm(self, img: bytearray) -> None:
        img[COMM_NAME_OFFSET : COMM_NAME_OFFSET + 16] = self.nxt.brick_name[:15].ljust(16, b"\0")
        img[COMM_ADDRESS_OFFSET : COMM_ADDRESS_OFFSET + 7] = self.nxt.bt_address

    def _render_button(self, img: bytearray) -> None:
        img[0:36] = bytes(36)  # nobody presses the emulated brick's buttons

    def _render_sound(self, img: bytearray) -> None:
        s = self.nxt.sound
        flags, state = s.state(self.nxt.sim_ms)
        struct.pack_into("<HHH", img, 0, s.freq_hz & 0xFFFF, s.duration_ms & 0xFFFF, 8000)
        img[6:26] = s.filename.encode("ascii", "replace")[:19].ljust(20, b"\0")
        img[26:30] = bytes((flags, state, s.mode, s.volume))

    def _render_output(self, img: bytearray) -> None:
        for p in range(3):
            r = self.nxt.output_state(p)
            base = p * OUTPUT_STRIDE
            struct.pack_into("<iiiI", img, base, r.tacho_count, r.block_tacho_count,
                             r.rotation_count, r.tacho_limit)  # fmt: skip
            struct.pack_into("<Bb", img, base + 19, r.mode, r.power)
            struct.pack_into("<BB", img, base + 25, r.run_state, r.regulation)
            struct.pack_into("<b", img, base + 28, r.turn_ratio)

    def _render_input(self, img: bytearray) -> None:
        for p in range(4):
            v = self.nxt.input_values(p)
            base = p * INPUT_STRIDE
            struct.pack_into("<HHhBBB", img, base + 2, v.raw, v.normalized, v.scaled,
                             v.sensor_type, v.sensor_mode, 1 if v.scaled else 0)  # fmt: skip
            img[base + 16] = 0 if v.valid else 1

    # ------------------------------------------------------------------ writes that act
    def _apply(self, m: Module, offset: int, data: bytes) -> None:
        end = offset + len(data)
        if (
            m.name == "Display.mod"
            and offset < SCREEN_OFFSET + SCREEN_BYTES
            and end > SCREEN_OFFSET
        ):
            img = self.stored[m.module_id]
            self.screen[:] = img[SCREEN_OFFSET : SCREEN_OFFSET + SCREEN_BYTES]
        elif m.name == "Comm.mod" and offset < COMM_NAME_OFFSET + 16 and end > COMM_NAME_OFFSET:
            img = self.stored[m.module_id]
            self.nxt.set_brick_name(bytes(img[COMM_NAME_OFFSET : COMM_NAME_OFFSET + 16]))
        elif m.name == "Ui.mod" and offset <= 33 < end:
            self.nxt.sleep_limit_ms = self.stored[m.module_id][33] * 60000
        if m.name in ("Ui.mod", "Sound.mod"):
            at = 36 if m.name == "Ui.mod" else 29
            if offset <= at < end:
                self.nxt.sound.volume = min(4, self.stored[m.module_id][at])
