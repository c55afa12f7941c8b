"""Device syscalls: sound, buttons, the low-speed port, random numbers, time, IOMapRead; and the
state they share (:class:`SyscallState`).

Layouts from ``c_cmd.c`` (``cCmdWrapSoundPlayTone``, ``cCmdWrapReadButton``,
``cCmdWrapCommLS*``, ``cCmdWrapRandomNumber``, ``cCmdWrapIOMapRead``). RandomNumber returns a
signed 16-bit value (IAR's ``rand``, as the firmware's comment says), drawn here from the run's
seed. Buttons are pressed by a script of (brick ms, button); pressing the exit button ends the
program as on the brick.
"""

from __future__ import annotations

import math
import struct

from nxtsim.errors import ProgramError, RunError
from nxtsim.vm.files import BrickFiles
from nxtsim.vm.lcd import LCD
from nxtsim.vm.syscalls.files import cstring, put

__all__ = ["DEVICE_CALLS", "SyscallState", "ButtonScript", "BUTTON_NAMES"]

#: button indices as NXC numbers them (BTNEXIT, BTNRIGHT, BTNLEFT, BTNCENTER)
BUTTON_NAMES = {"exit": 0, "right": 1, "left": 2, "enter": 3, "center": 3}
PRESS_MS = 150  # ms a scripted press holds the button down (a quick human press)
SOUND_STATE_IDLE, SOUND_STATE_TONE = 0x00, 0x03
SOUND_FLAGS_IDLE, SOUND_FLAGS_RUNNING = 0x00, 0x02
ERR_INVALID_PORT, ERR_INVALID_FIELD = -16, -17
UI_BATTERY_OFFSET = 4  # Ui.mod: BatteryVoltage, u16 mV
LOADER_FREE_FLASH_OFFSET = 4  # Loader.mod: FreeUserFlash, u32 bytes
COMMAND_TICK_OFFSET = 0x14  # Command.mod: Tick, u32 ms
RANDOM_BATCH = 1024  # numbers drawn at once (one call per number costs more than the VM)
SLEEP_TIMEOUT_MS = 10 * 60 * 1000  # the brick's default sleep timer (10 min)


class ButtonScript:
    """Scripted presses, e.g. ``"120:right,300:enter"`` (brick seconds : button)."""

    def __init__(self, text: str | None = None):
        self.presses: list[tuple[int, int]] = []  # (ms, button index)
        for item in (text or "").split(","):
            item = item.strip()
            if not item:
                continue
            when, _, name = item.partition(":")
            try:
                ms = int(round(float(when) * 1000))
            except ValueError:
                ms = -1
            if ms < 0 or name.strip().lower() not in BUTTON_NAMES:
                raise RunError(
                    f"--buttons: bad press {item!r}: write SECONDS:BUTTON, e.g. "
                    f"'120:right,300:enter'; buttons are {', '.join(sorted(BUTTON_NAMES))}"
                )
            self.presses.append((ms, BUTTON_NAMES[name.strip().lower()]))
        self.presses.sort()
        self.exit_ms = min((t for t, b in self.presses if b == 0), default=math.inf)

    def press(self, name: str, tick: int) -> None:
        """Press button ``name`` at ``tick`` ms (a key in the viewer)."""
        button = BUTTON_NAMES[name]
        self.presses.append((tick, button))
        if button == 0:
            self.exit_ms = min(self.exit_ms, tick)

    def pressed(self, button: int, tick: int) -> bool:
        """Is ``button`` held down at ``tick`` ms."""
        return any(b == button and t <= tick < t + PRESS_MS for t, b in self.presses)

    def releases(self, button: int, tick: int) -> int:
        """Press-and-release cycles of ``button`` completed by ``tick`` ms."""
        return sum(1 for t, b in self.presses if b == button and t + PRESS_MS <= tick)


class SyscallState:
    """What the syscalls share for one run: LCD, files, random stream, tones, buttons."""

    def __init__(self, vm, files: BrickFiles | None = None, buttons: ButtonScript | None = None):
        from nxtsim.sim.simulation import child_rng

        self.vm = vm
        self.lcd = LCD()
        self.files = files if files is not None else BrickFiles()
        self.rng = child_rng(vm.seed, "vm-random")
        self.tones: list[dict] = []
        self.tone_end_ms = 0
        self.buttons = buttons if buttons is not None else ButtonScript()
        self.button_reset = [0, 0, 0, 0]  # release counts already cleared by ReadButton
        self.warnings: list[str] = []  # what the program asked for that is not modelled
        self._randoms: list[int] = []

    def random16(self) -> int:
        """The next RandomNumber: a signed 16-bit value from the run's seed (drawn in batches)."""
        if not self._randoms:
            self._randoms = self.rng.integers(-32768, 32768, size=RANDOM_BATCH).tolist()[::-1]
        return self._randoms.pop()


def _play_tone(vm, m):
    V = vm.ds.values
    freq, dur, volume = V[m[1]] & 0xFFFF, V[m[2]] & 0xFFFF, min(4, V[m[4]] & 0xFF)
    vm.sys.tones.append({"time_ms": vm.tick, "frequency_hz": freq, "duration_ms": dur,
                         "volume": volume, "loop": bool(V[m[3]])})  # fmt: skip
    vm.sys.tone_end_ms = vm.tick + dur
    vm.sync()
    if hasattr(vm.brick, "play_tone"):  # a sound sensor on the robot hears it
        vm.brick.play_tone(freq, dur)
    vm.log("tone", -1, f"{freq} Hz", dur)
    put(vm, m[0], 0)


def _sound_state(vm, m):
    playing = vm.tick < vm.sys.tone_end_ms
    put(vm, m[0], SOUND_STATE_TONE if playing else SOUND_STATE_IDLE)
    put(vm, m[1], SOUND_FLAGS_RUNNING if playing else SOUND_FLAGS_IDLE)


def _sound_set_state(vm, m):
    if vm.ds.values[m[1]] == 4:  # SOUND_STATE_STOP
        vm.sys.tone_end_ms = vm.tick
    put(vm, m[0], vm.ds.values[m[1]])


def _read_button(vm, m):
    V = vm.ds.values
    idx = V[m[1]] & 0xFF
    st = vm.sys
    if idx >= 4:
        put(vm, m[0], ERR_INVALID_PORT)
        put(vm, m[2], 0)
        put(vm, m[3], 0)
        return
    if not st.buttons.presses:  # nothing scripted: no button is ever pressed
        V[m[2]] = V[m[3]] = V[m[0]] = 0
        return
    count = st.buttons.releases(idx, vm.tick)
    put(vm, m[2], 1 if st.buttons.pressed(idx, vm.tick) else 0)
    put(vm, m[3], count - st.button_reset[idx])
    if V[m[4]]:
        st.button_reset[idx] = count
    put(vm, m[0], 0)


def _ls_write(vm, m):
    V = vm.ds.values
    put(vm, m[0], vm.io.ls_write(V[m[1]] & 0xFF, bytes(x & 0xFF for x in V[m[2]]), V[m[3]] & 0xFF))


def _ls_check(vm, m):
    status, ready = vm.io.ls_status(vm.ds.values[m[1]] & 0xFF)
    put(vm, m[0], status)
    put(vm, m[2], ready)


def _ls_read(vm, m):
    V = vm.ds.values
    status, data = vm.io.ls_read(V[m[1]] & 0xFF, V[m[3]] & 0xFF)
    put(vm, m[0], status)
    V[m[2]] = list(data)


def _random(vm, m):
    put(vm, m[0], vm.sys.random16())


def _start_tick(vm, m):
    put(vm, m[0], vm.start_tick)


def _keep_alive(vm, m):
    put(vm, m[0], SLEEP_TIMEOUT_MS)


def _iomap_read(vm, m):
    V = vm.ds.values
    module, offset, count = cstring(V[m[1]]), V[m[2]] & 0xFFFF, V[m[3]] & 0xFFFF
    image = _iomap_image(vm, module)
    if image is None:
        raise ProgramError(
            f"IOMapRead of module {module!r} is not modelled by the virtual NXT (modelled: "
            "Ui.mod battery voltage, Loader.mod free flash, Command.mod tick)"
        )
    if offset + count > len(image[0]) or not image[1](offset, count):
        note = (
            f"IOMapRead of {module} bytes {offset}..{offset + count - 1} is not modelled: "
            "the program got ERR_INVALID_FIELD and zeros"
        )
        if note not in vm.sys.warnings:
            vm.sys.warnings.append(note)
        put(vm, m[0], ERR_INVALID_FIELD)
        V[m[4]] = [0] * count
        return
    put(vm, m[0], 0)
    V[m[4]] = list(image[0][offset : offset + count])


def _iomap_image(vm, module: str):
    """(bytes, is-modelled(offset, count)) of the IOMap fields the virtual NXT knows."""
    name = module.lower()
    if name == "ui.mod":
        vm.sync()
        data = bytearray(40)
        struct.pack_into("<H", data, UI_BATTERY_OFFSET, int(vm.brick.battery_level()) & 0xFFFF)
        vm.log("battery", -1, "mV", int(vm.brick.battery_level()))
        return data, lambda o, n: o >= UI_BATTERY_OFFSET and o + n <= UI_BATTERY_OFFSET + 2
    if name == "loader.mod":
        data = bytearray(8)
        struct.pack_into("<I", data, LOADER_FREE_FLASH_OFFSET, vm.sys.files.free_bytes())
        return data, lambda o, n: o >= LOADER_FREE_FLASH_OFFSET and o + n <= 8
    if name == "command.mod":
        data = bytearray(COMMAND_TICK_OFFSET + 4)
        struct.pack_into("<I", data, COMMAND_TICK_OFFSET, vm.tick_now() & 0xFFFFFFFF)
        return data, lambda o, n: o >= COMMAND_TICK_OFFSET
    return None


DEVICE_CALLS = {
    "SoundPlayTone": (_play_tone, 5),
    "SoundGetState": (_sound_state, 2),
    "SoundSetState": (_sound_set_state, 3),
    "ReadButton": (_read_button, 5),
    "CommLSWrite": (_ls_write, 4),
    "CommLSCheckStatus": (_ls_check, 3),
    "CommLSRead": (_ls_read, 4),
    "RandomNumber": (_random, 1),
    "GetStartTick": (_start_tick, 1),
    "KeepAlive": (_keep_alive, 1),
    "IOMapRead": (_iomap_read, 5),
}
