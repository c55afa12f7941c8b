"""Device syscalls: buttons, the low-speed port, random numbers, time; and the state every
syscall shares (:class:`SyscallState`).

Layouts from ``c_cmd.c`` (``cCmdWrapReadButton``, ``cCmdWrapCommLS*``,
``cCmdWrapRandomNumber``). RandomNumber returns a
signed 16-bit value (IAR's ``rand``, as the firmware's comment says), drawn here from the run's
seed. Buttons are pressed by a script of (brick ms, button); pressing the exit button ends the
program as on the brick.
"""

from __future__ import annotations

import math

from nxtsim.errors import RunError
from nxtsim.robot.mailboxes import Mailboxes
from nxtsim.vm.files import BrickFiles
from nxtsim.vm.iomap import MapState
from nxtsim.vm.lcd import LCD
from nxtsim.vm.syscalls.files import put
from nxtsim.vm.syscalls.sound import Sound

__all__ = ["DEVICE_CALLS", "SyscallState", "ButtonScript", "BUTTON_NAMES"]

#: button indices as NXC numbers them (BTNEXIT, BTNRIGHT, BTNLEFT, BTNCENTER)
BUTTON_NAMES = {"exit": 0, "right": 1, "left": 2, "enter": 3, "center": 3}
PRESS_MS = 150  # ms a scripted press holds the button down (a quick human press)
ERR_INVALID_PORT = -16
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
    """What the syscalls share for one run: LCD, files, random stream, sound, buttons, the
    mailboxes (the brick's, when the emulated brick runs the program)."""

    def __init__(self, vm, files: BrickFiles | None = None, buttons: ButtonScript | None = None,
                 mailboxes: Mailboxes | None = None, brick_name: str = "NXT"):  # fmt: skip
        from nxtsim.sim.simulation import child_rng

        self.vm = vm
        self.lcd = LCD()
        self.files = files if files is not None else BrickFiles()
        self.rng = child_rng(vm.seed, "vm-random")
        self.sound = Sound(vm)
        self.mailboxes = mailboxes if mailboxes is not None else Mailboxes()
        self.messages_written: list[dict] = []  # the program's MessageWrite calls (the first ones)
        self.messages_read = 0
        self.buttons = buttons if buttons is not None else ButtonScript()
        self.button_reset = [0, 0, 0, 0]  # release counts already cleared by ReadButton
        self.warnings: list[str] = []  # what the program asked for that is not modelled
        self.maps = MapState(brick_name)
        self._randoms: list[int] = []

    @property
    def tones(self) -> list[dict]:
        """The tones played so far (the first ones: :attr:`Sound.tones`)."""
        return self.sound.tones

    def note(self, warning: str) -> None:
        """Record a warning once (summary.json ``warnings``)."""
        if warning not in self.warnings:
            self.warnings.append(warning)

    def random16(self) -> int:
        """The next RandomNumber: a signed 16-bit value from the run's seed (drawn in batches)."""
        if not self._randoms:
            self._randoms = self.rng.integers(-32768, 32768, size=RANDOM_BATCH).tolist()[::-1]
        return self._randoms.pop()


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


DEVICE_CALLS = {
    "ReadButton": (_read_button, 5),
    "CommLSWrite": (_ls_write, 4),
    "CommLSCheckStatus": (_ls_check, 3),
    "CommLSRead": (_ls_read, 4),
    "RandomNumber": (_random, 1),
    "GetStartTick": (_start_tick, 1),
    "KeepAlive": (_keep_alive, 1),
}
