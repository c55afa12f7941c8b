"""A brick program's ``trace.csv``: one row per device access the program makes, with the brick
time, the simulated pose and the battery; bounded by default.

``full`` writes every access. ``bounded`` (the default) keeps the file and the memory small
whatever the program does, by three rules, each counted in summary.json (``trace``):

- a row equal to the last row written for its device (same kind and port, and for a reading the
  same quantity) and with the same value is coalesced: it adds nothing;
- a reading (encoder, touch, light, sound, sonar, battery, ...) is sampled: a changed value is
  written once at least ``SAMPLE_MS`` ms of brick time have passed since that device's last
  row. Commands (motor, tone, sound file, message, LCD text, brick name) are never sampled;
- whatever rows pass, at most ``MAX_ROWS_PER_S`` are written per second of brick time; the rest
  are dropped and the next row written says how many (``kind`` ``trace``, ``what`` ``dropped``).

So a bounded trace has at most ``MAX_ROWS_PER_S + 1`` rows per brick second, and the writer
holds one small record per device, however long the run. :func:`read_path` reads the pose
column back in bounded memory (for the trajectory plot), whatever the file's length.
"""

from __future__ import annotations

import csv
from pathlib import Path

from nxtsim.atomic import with_filename, writing
from nxtsim.errors import OptionError

__all__ = ["ProgramTrace", "TRACE_COLUMNS", "TRACE_MODES", "SAMPLE_MS", "MAX_ROWS_PER_S",
           "read_path", "check_trace_mode"]  # fmt: skip

TRACE_COLUMNS = ["time_ms", "kind", "port", "what", "value", "x_cm", "y_cm", "heading_deg",
                 "battery_mv"]  # fmt: skip
TRACE_MODES = ("bounded", "full")
SAMPLE_MS = 50  # brick ms between two rows of one reading (20 rows/s per device at most)
MAX_ROWS_PER_S = 200  # rows per brick second at most, all devices together
COMMAND_KINDS = frozenset({"motor", "tone", "sound_file", "message", "lcd", "brick"})
MAX_DEVICES = 4096  # device records kept (a program cannot name more; a guard all the same)
PATH_POINTS = 20_000  # poses read_path keeps at most
OUTPUT_KINDS = ("motor", "encoder")  # ports A-C; every other kind with a port is S1-S4


def check_trace_mode(mode: object) -> str:
    """``mode`` if it is one of TRACE_MODES, else OptionError naming ``trace``."""
    if mode not in TRACE_MODES:
        raise OptionError("trace", f"must be one of {', '.join(TRACE_MODES)}", mode)
    return str(mode)


class ProgramTrace:
    """The trace writer the VM calls as ``logger(tick_ms, kind, port, what, value)``;
    ``path=None`` writes nothing (the counts still go on)."""

    def __init__(self, path: Path | None, sim, mode: str = "bounded"):
        self.sim, self.path = sim, path
        self.full = check_trace_mode(mode) == "full"
        self.mode = mode
        self.events = self.rows = self.coalesced = self.sampled = self.dropped = 0
        self._last: dict[tuple, tuple] = {}  # device -> (tick, what, value) of its last row
        self._second, self._in_second, self._pending_drop = -1, 0, 0
        with writing(path or "trace.csv"):
            self.f = open(path, "w", encoding="utf-8", newline="") if path is not None else None
            self.w = csv.writer(self.f) if self.f is not None else None
            if self.w is not None:
                self.w.writerow(TRACE_COLUMNS)

    def __call__(self, tick, kind, port, what, value) -> None:
        self.events += 1
        if not self.full and not self._passes(tick, kind, port, what, value):
            return
        self._write(tick, kind, port, what, value)

    def _passes(self, tick, kind, port, what, value) -> bool:
        """The bounded mode's rules: coalesce, sample, cap (module docstring)."""
        command = kind in COMMAND_KINDS
        key = (kind, port) if command else (kind, port, what)
        last = self._last.get(key)
        if last is not None:
            if last[1] == what and last[2] == value:
                self.coalesced += 1
                return False
            if not command and tick - last[0] < SAMPLE_MS:
                self.sampled += 1
                return False
        second = tick // 1000
        if second != self._second:
            self._second, self._in_second = second, 0
        if self._in_second >= MAX_ROWS_PER_S:
            self.dropped += 1
            self._pending_drop += 1
            return False
        if len(self._last) >= MAX_DEVICES:
            self._last.clear()
        self._last[key] = (tick, what, value)
        self._in_second += 1
        if self._pending_drop:
            n, self._pending_drop = self._pending_drop, 0
            self._write(tick, "trace", -1, "dropped", n)
        return True

    def _write(self, tick, kind, port, what, value) -> None:
        self.rows += 1
        if self.w is None:
            return
        x, y, h = self.sim.robot_pose()
        port_name = "" if port < 0 else ("ABC"[port] if kind in OUTPUT_KINDS else f"S{port + 1}")
        try:
            self.w.writerow([tick, kind, port_name, what, value, f"{x:.2f}", f"{y:.2f}",
                             f"{h:.1f}", self.sim.brick.battery_level()])  # fmt: skip
        except OSError as exc:  # a full disk: the error names trace.csv
            raise with_filename(exc, self.path) from None

    def counts(self) -> dict:
        """What summary.json records of the trace."""
        return {"mode": self.mode, "events": self.events, "rows": self.rows,
                "coalesced": self.coalesced, "sampled": self.sampled, "dropped": self.dropped,
                "bound_rows_per_s": None if self.full else MAX_ROWS_PER_S + 1}  # fmt: skip

    def close(self) -> None:
        """Write the count of rows dropped at the end, if any, and close the file."""
        if self._pending_drop and self.w is not None:
            self._write(self._second * 1000 + 999, "trace", -1, "dropped", self._pending_drop)
            self._pending_drop = 0
        if self.f is not None:
            f, self.f, self.w = self.f, None, None
            with writing(self.path):
                f.close()


def read_path(trace_csv: str | Path, max_points: int = PATH_POINTS) -> list[tuple[float, float]]:
    """The (x_cm, y_cm) column pairs of a trace, streamed: at most ``max_points`` of them,
    evenly spaced over the file (every k-th row, k doubling as the file goes on)."""
    points: list[tuple[float, float]] = []
    stride, seen = 1, 0
    with open(trace_csv, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, [])
        try:
            ix, iy = header.index("x_cm"), header.index("y_cm")
        except ValueError:
            return []
        for row in reader:
            if len(row) <= max(ix, iy) or not row[ix] or not row[iy]:
                continue
            if seen % stride == 0:
                points.append((float(row[ix]), float(row[iy])))
                if len(points) >= max_points:
                    points = points[::2]
                    stride *= 2
            seen += 1
    return points
