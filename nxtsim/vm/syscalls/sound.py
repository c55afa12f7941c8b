"""Sound syscalls (SoundPlayFile, SoundPlayTone, SoundGetState, SoundSetState) and the sound
module's state that they and the Sound.mod I/O map share (:class:`Sound`).

Argument layouts and effects from ``c_cmd.c`` (``cCmdWrapSoundPlayFile``,
``cCmdWrapSoundPlayTone``, ``cCmdWrapSoundGetState``, ``cCmdWrapSoundSetState``): a call fills the
sound module's fields (file name or frequency and duration, mode, volume at most 4) and sets its
update flag; the program gets NO_ERR either way (the firmware does not check the file). The
virtual NXT plays nothing: every request is logged (the run's trace and summary) and the module
reports "playing" for the sound's length: a tone's duration, a sound file's samples over its
sample rate (NXT ``.rso`` header: format, data bytes, sample rate, play mode, big-endian u16s).
A looping sound plays until it is stopped.
"""

from __future__ import annotations

import math
import struct

from nxtsim.vm.syscalls.files import cstring, put

__all__ = ["SOUND_CALLS", "Sound", "MAX_LOGGED_SOUNDS"]

SOUND_STATE_IDLE, SOUND_STATE_FILE, SOUND_STATE_TONE, SOUND_STATE_STOP = 0x00, 0x02, 0x03, 0x04
SOUND_FLAGS_IDLE, SOUND_FLAGS_UPDATE, SOUND_FLAGS_RUNNING = 0x00, 0x01, 0x02
SOUND_MODE_ONCE, SOUND_MODE_LOOP, SOUND_MODE_TONE = 0x00, 0x01, 0x02
MAX_VOLUME = 4
DEFAULT_SAMPLE_RATE_HZ = 8000  # SAMPLERATE_DEFAULT: a file that gives none
RSO_HEADER_BYTES = 8
FILENAME_BYTES = 20  # FILENAME_LENGTH + 1
MAX_LOGGED_SOUNDS = 1000  # events kept in summary.json per kind (the count goes on)


class Sound:
    """The sound module of one run: what it was last asked to play and until when."""

    def __init__(self, vm) -> None:
        self.vm = vm
        self.freq_hz = 0
        self.duration_ms = 0
        self.sample_rate_hz = 0
        self.filename = ""
        self.mode = SOUND_MODE_ONCE
        self.volume = MAX_VOLUME
        self.end_ms: float = 0  # brick ms when the current sound ends (inf: looping)
        self.state = SOUND_STATE_IDLE  # what is playing until end_ms
        self.tones: list[dict] = []
        self.files: list[dict] = []
        self.tones_played = 0
        self.files_played = 0

    # -------------------------------------------------------------- what the module reports
    def current_state(self) -> int:
        """The State field now: FILE or TONE while a sound plays, else IDLE."""
        return self.state if self.vm.tick < self.end_ms else SOUND_STATE_IDLE

    def flags(self) -> int:
        """The Flags field now: RUNNING while a sound plays."""
        playing = self.vm.tick < self.end_ms
        return SOUND_FLAGS_RUNNING if playing else SOUND_FLAGS_IDLE

    def stop(self) -> None:
        """SOUND_STATE_STOP: silence now."""
        self.end_ms = min(self.end_ms, self.vm.tick)

    def update(self) -> None:
        """SOUND_FLAGS_UPDATE: play what the fields now say (a tone in tone mode, else the file)."""
        loop = bool(self.mode & SOUND_MODE_LOOP)
        if self.mode & SOUND_MODE_TONE:
            self.play_tone(self.freq_hz, self.duration_ms, self.volume, loop)
        else:
            self.play_file(self.filename, self.volume, loop)

    # -------------------------------------------------------------- requests
    def play_tone(self, freq_hz: int, duration_ms: int, volume: int, loop: bool) -> None:
        """Play (log) a tone of ``freq_hz`` for ``duration_ms`` (until stopped if ``loop``)."""
        vm = self.vm
        self.freq_hz, self.duration_ms = freq_hz & 0xFFFF, duration_ms & 0xFFFF
        self.volume = min(MAX_VOLUME, volume & 0xFF)
        self.mode = SOUND_MODE_TONE | (SOUND_MODE_LOOP if loop else 0)
        self.state = SOUND_STATE_TONE
        self.end_ms = math.inf if loop else vm.tick + self.duration_ms
        self.tones_played += 1
        if len(self.tones) < MAX_LOGGED_SOUNDS:
            self.tones.append({"time_ms": vm.tick, "frequency_hz": self.freq_hz,
                               "duration_ms": self.duration_ms, "volume": self.volume,
                               "loop": bool(loop)})  # fmt: skip
        vm.log("tone", -1, f"{self.freq_hz} Hz", self.duration_ms)
        if hasattr(vm.brick, "play_tone"):  # a sound sensor on the robot hears it
            vm.sync()
            vm.brick.play_tone(self.freq_hz, self.duration_ms)

    def play_file(self, name: str, volume: int, loop: bool) -> None:
        """Play (log) the sound file ``name`` from the brick's files."""
        vm = self.vm
        self.filename = name[: FILENAME_BYTES - 1]
        self.volume = min(MAX_VOLUME, volume & 0xFF)
        self.mode = SOUND_MODE_LOOP if loop else SOUND_MODE_ONCE
        self.sample_rate_hz = 0
        length_ms, note = self._file_length_ms(name)
        self.state = SOUND_STATE_FILE
        if length_ms is None:
            self.end_ms = vm.tick
        else:
            self.end_ms = math.inf if loop else vm.tick + length_ms
        if note and note not in vm.sys.warnings:
            vm.sys.warnings.append(note)
        self.files_played += 1
        if len(self.files) < MAX_LOGGED_SOUNDS:
            self.files.append({"time_ms": vm.tick, "file": name, "volume": self.volume,
                               "loop": bool(loop), "length_ms": length_ms})  # fmt: skip
        vm.log("sound_file", -1, name, length_ms if length_ms is not None else "")

    def _file_length_ms(self, name: str) -> tuple[int | None, str | None]:
        """(how long the file plays in ms, or None if nothing plays; a warning or None)."""
        data = self.vm.sys.files.files.get(name)
        if data is None:
            return None, (
                f"SoundPlayFile({name!r}): no such file on the virtual brick, so the brick plays "
                "nothing (put it there with --file)"
            )
        if not name.lower().endswith(".rso") or len(data) < RSO_HEADER_BYTES:
            return 0, (
                f"SoundPlayFile({name!r}): only .rso sound files are timed by the virtual NXT; "
                "this one counts as 0 ms of sound"
            )
        _fmt, n_bytes, rate, _mode = struct.unpack_from(">4H", data)
        rate = rate or DEFAULT_SAMPLE_RATE_HZ
        self.sample_rate_hz = rate
        return int(min(n_bytes, len(data) - RSO_HEADER_BYTES) * 1000 // rate), None


def _play_file(vm, m):
    V = vm.ds.values
    vm.sys.sound.play_file(cstring(V[m[1]]), V[m[3]], bool(V[m[2]]))
    put(vm, m[0], 0)


def _play_tone(vm, m):
    V = vm.ds.values
    vm.sys.sound.play_tone(V[m[1]], V[m[2]], V[m[4]], bool(V[m[3]]))
    put(vm, m[0], 0)


def _sound_state(vm, m):
    sound = vm.sys.sound
    put(vm, m[0], sound.current_state())
    put(vm, m[1], sound.flags())


def _sound_set_state(vm, m):
    V = vm.ds.values
    sound = vm.sys.sound
    state = V[m[1]] & 0xFF
    if state == SOUND_STATE_STOP:
        sound.stop()
    put(vm, m[0], state)
    if V[m[2]] & SOUND_FLAGS_UPDATE:  # the flags are ORed in: UPDATE plays the fields again
        sound.update()


#: syscall name -> (implementation, number of cluster members it needs)
SOUND_CALLS = {
    "SoundPlayFile": (_play_file, 4),
    "SoundPlayTone": (_play_tone, 5),
    "SoundGetState": (_sound_state, 2),
    "SoundSetState": (_sound_set_state, 3),
}
