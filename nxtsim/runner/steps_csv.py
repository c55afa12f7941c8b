"""``steps.csv``: its one schema, its writer (the run's first sink) and its one reader.

One row per step, flushed as the run goes. A learning run logs the Fig. 1 step (``s, a, sp,
reward, strategy, alpha, q_sa, policy``) and then the robot (encoders, the four sensor ports,
battery, pose); a reflex run logs only the robot. States and actions are written as the paper
labels them (``s3``, ``a2``); ``policy`` is the greedy action of every state, space-separated.
New columns may be added at the end; readers find columns by name.
"""

from __future__ import annotations

import csv
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from nxtsim.errors import NxtsimError, RunError

__all__ = [
    "SENSOR_COLUMNS",
    "TAIL_COLUMNS",
    "STEP_COLUMNS",
    "REFLEX_COLUMNS",
    "FLUSH_EVERY",
    "policy_text",
    "learning_row",
    "reflex_row",
    "read_steps",
    "read_columns",
    "parse_policy",
    "StepsCsvSink",
]

SENSOR_COLUMNS = ["sensor_S1", "sensor_S2", "sensor_S3", "sensor_S4"]
TAIL_COLUMNS = [
    "enc_left",
    "enc_right",
    *SENSOR_COLUMNS,
    "battery_mv",
    "x_cm",
    "y_cm",
    "heading_deg",
]
#: steps.csv of a learning run (docs/design.md, the contracts)
STEP_COLUMNS = [
    "step",
    "time_ms",
    "s",
    "a",
    "sp",
    "reward",
    "strategy",
    "alpha",
    "q_sa",
    "policy",
    *TAIL_COLUMNS,
]
#: steps.csv of a reflex controller
REFLEX_COLUMNS = ["step", "time_ms", *TAIL_COLUMNS]
FLUSH_EVERY = 200  # rows between flushes of steps.csv in a simulated run (a real brick: every row)


def policy_text(policy) -> str:
    """The ``policy`` column: ``a4 a3 a2 ...``, one greedy action per state."""
    return " ".join(f"a{int(x)}" for x in policy)


def learning_row(rec, time_ms: int, policy: str, tail: str) -> str:
    """The steps.csv line of a learning step (``rec`` a :class:`~nxtsim.learning.step.StepRecord`)."""
    return (
        f"{rec.step},{time_ms},s{rec.s},a{rec.a},s{rec.sp},{rec.r:g},{rec.strategy},"
        f"{rec.alpha:g},{rec.q_sa:.6g},{policy},{tail}"
    )


def reflex_row(step: int, time_ms: int, tail: str) -> str:
    """The steps.csv line of a reflex step."""
    return f"{step},{time_ms},{tail}"


def parse_policy(text: str) -> list[int]:
    """The ``policy`` column back as actions (``a4 a3`` -> [4, 3]); for logs read from disk."""
    return [int(t[1:]) for t in text.split()]


def _refuse_devices(path: Path, error: type[NxtsimError]) -> None:
    """A folder or a device (``/dev/zero`` never ends) is no steps file; a pipe may be."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # open() says why
    if stat.S_ISDIR(mode) or stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a device"
        raise error(f"{path}: cannot read the steps file: it is {kind}, not a regular file")


def read_steps(
    steps_csv: str | Path,
    need: tuple[str, ...] = (),
    *,
    error: type[NxtsimError] = RunError,
    purpose: str = "a steps.csv",
) -> Iterator[tuple[int, dict[str, str]]]:
    """The one reader of steps.csv: (line number, row by column name) for each step.

    Columns are found by name (extra ones are ignored, so new columns can be added). A file that
    cannot be opened, or lacks one of ``need``, raises ``error`` naming the file and the columns;
    ``purpose`` says what the caller reads it for."""
    path = Path(steps_csv)
    _refuse_devices(path, error)
    try:
        f = open(path, encoding="utf-8", newline="")
    except OSError as exc:
        raise error(f"{path}: cannot read the steps file ({exc.strerror})") from None
    with f:
        reader = csv.DictReader(f)
        if need and reader.fieldnames is None:
            raise error(f"{path}: empty file, expected a header with columns {','.join(need)}")
        missing = [c for c in need if c not in (reader.fieldnames or [])]
        if missing:
            raise error(
                f"{path}: line 1: missing column(s) {', '.join(sorted(missing))}; {purpose} "
                f"needs {', '.join(need)} (found: {', '.join(reader.fieldnames or [])})"
            )
        for row in reader:
            yield reader.line_num, row


def read_columns(steps_csv: str | Path, *names: str) -> dict[str, list[str]]:
    """The named columns of a steps.csv as lists of strings (a missing column reads as "")."""
    cols: dict[str, list[str]] = {n: [] for n in names}
    for _, row in read_steps(steps_csv):
        for n in names:
            cols[n].append(row.get(n, ""))
    return cols


class StepsCsvSink:
    """Writes the rows; on a resumed simulated run first checks each replayed row against the log.

    ``verify`` are the rows already logged: step k must replay to exactly ``verify[k-1]`` (any
    difference means the code, the arena or the options changed, and the resume is refused).
    ``keep_bytes`` (a resume) is how much of the existing file stays: its header and the rows
    kept (a torn last row beyond it is cut off). The file is not touched before every row of
    ``verify`` has replayed as logged, so a refused resume leaves it as it was; ``on_open`` is
    called just before the first write (the run then updates its ``run.json``). ``flush_every``
    rows go to the disk together: a real brick's run flushes every row, since its steps cannot
    be replayed and a step costs a quarter of a second anyway."""

    def __init__(
        self,
        path: Path | None,
        header: list[str],
        *,
        verify: list[str] | None = None,
        keep_bytes: int | None = None,
        run_dir: Path | None = None,
        on_open=None,
        flush_every: int = FLUSH_EVERY,
    ):
        self.flush_every = max(1, int(flush_every))
        self.verify = verify or []
        self.run_dir = run_dir
        self.path, self.header, self.keep_bytes, self.on_open = path, header, keep_bytes, on_open
        self.file = None
        self.written_upto = len(self.verify)  # the last step in the file
        if path is not None and not self.verify:
            self._open()

    def _open(self) -> None:
        if self.on_open is not None:
            self.on_open()
        if self.keep_bytes is None:
            self.file = open(self.path, "w", encoding="utf-8", newline="")
            self.file.write(",".join(self.header) + "\n")
            return
        with open(self.path, "r+b") as f:
            f.truncate(self.keep_bytes)  # a torn last row (a full disk) is cut off here
        self.file = open(self.path, "a", encoding="utf-8", newline="")
        if self.keep_bytes == 0:
            self.file.write(",".join(self.header) + "\n")

    @property
    def verify_upto(self) -> int:
        """The last step that is checked against the old log rather than new."""
        return len(self.verify)

    def on_step(self, event) -> None:
        self.write(event.step, event.row)

    def write(self, step: int, row: str) -> None:
        if step <= len(self.verify):
            if self.verify[step - 1] != row:
                raise RunError(
                    f"cannot resume {self.run_dir}: step {step} replays differently from the "
                    "log (the code, the arena or the options changed since the run began); the "
                    "run folder is left as it was: start a new run"
                )
            return
        if self.path is None:
            return
        if self.file is None:
            self._open()
        self.file.write(row + "\n")
        self.written_upto = step
        if step % self.flush_every == 0:
            self.file.flush()

    def flush(self) -> None:
        if self.file is not None:
            self.file.flush()

    def close(self) -> None:
        if self.file is not None:
            f, self.file = self.file, None
            f.close()  # flushes; on a full disk this raises, and the file is closed anyway
