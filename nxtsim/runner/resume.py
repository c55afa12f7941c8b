"""What a resume finds in a run folder, checked before anything in it is changed.

:func:`read_logged_steps` reads ``steps.csv``: the header must be the run's, the rows must be
steps 1, 2, 3... with no gap, and a torn last row (the disk filled up in the middle of it) is left
out, to be cut off when the run writes again. :func:`check_extent` compares the log with the
steps the run asks for (a finished run is :class:`RunAlreadyComplete`; a log longer than the run is
refused, never cut). :func:`checked_checkpoint` reads a real brick's ``checkpoint.json`` against
the controller and the log, and :func:`learn_from_logged_steps` brings the learner up to the last
logged step: a real robot's steps cannot be replayed, so every logged row is kept and learned
from.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from nxtsim.errors import RunError
from nxtsim.files import (
    MAX_LOG_BYTES,
    read_binary_file,
    read_run_folder_text,
    run_folder_file,
    short_path,
)

__all__ = [
    "LoggedSteps",
    "RunAlreadyComplete",
    "RUN_FOLDER_FILES",
    "check_run_folder",
    "read_logged_steps",
    "check_extent",
    "saved_status",
    "checked_checkpoint",
    "learner_from_checkpoint",
    "learn_from_logged_steps",
]


class RunAlreadyComplete(RunError):
    """The run asked to resume has made all its steps: nothing to do (the message says how to
    extend it)."""


#: the files of a run folder that a run reads or writes (besides its ``<task>.log``)
RUN_FOLDER_FILES = ("run.json", "steps.csv", "checkpoint.json", "summary.json", "timing.json")


def check_run_folder(out: Path, controller_cls) -> None:
    """Refuse a run folder one of whose files is a symbolic link (a resume would write through
    it, over a file outside the folder), a folder, a device or a pipe."""
    log = f"{(getattr(controller_cls, 'NAME', None) or 'run').replace('-', '')}.log"
    for name in (*RUN_FOLDER_FILES, log):
        run_folder_file(out, name, RunError)


@dataclass
class LoggedSteps:
    """The rows of a run's steps.csv as written, and how many bytes of the file hold them."""

    rows: list[str]
    keep_bytes: int  # header + whole rows; anything after it is a torn row
    torn: bool  # the file ended in the middle of a row
    dropped: bytes = b""  # the torn row (or part of the header) cut off when the run writes on

    def warning(self, path: Path) -> str | None:
        """The one line that tells what the resume drops (None: nothing)."""
        if not self.dropped:
            return None
        what = "part of the header" if not self.keep_bytes else "a row cut short"
        return (
            f"{short_path(path)}: the last {len(self.dropped)} bytes are {what} "
            f"({self.dropped[:40].decode('utf-8', 'replace')!r}): they are dropped when the run "
            f"writes on; the {len(self.rows)} whole steps are kept"
        )


def _torn_tail(path: Path, tail: bytes, header: str, n_rows: int) -> None:
    """Refuse a last, unfinished line that is not what the log was writing: the start of its
    header (nothing logged yet) or of step ``n_rows + 1`` (never another file's text)."""
    text = tail.decode("utf-8", "ignore")
    want = header if n_rows < 0 else f"{n_rows + 1},"
    if not (want.startswith(text) or text.startswith(want)):
        line = 1 if n_rows < 0 else n_rows + 2
        expected = "the header" if n_rows < 0 else f"step {n_rows + 1}"
        raise RunError(
            f"{short_path(path)}: line {line} is {text[:40]!r}, not {expected} of this run's "
            "log: the folder holds another file; resume refused, nothing changed"
        )


def read_logged_steps(path: Path, header: list[str]) -> LoggedSteps:
    """The whole rows of ``path``, checked: its header is ``header`` and its steps are 1..n.

    A missing log is refused (the folder lost it: there is nothing to resume); a link is refused,
    never followed. A torn last line is kept out of the rows and reported (``dropped``)."""
    if run_folder_file(path.parent, path.name, RunError) is None:
        raise RunError(
            f"{short_path(path)}: missing: the run folder has lost its log, so there is nothing "
            "to resume; resume refused, nothing changed (start a new run in another folder)"
        )
    data = read_binary_file(path, "log", RunError, MAX_LOG_BYTES, follow_links=False)
    end = data.rfind(b"\n") + 1  # the bytes up to the last complete line
    want = ",".join(header)
    try:
        lines = data[:end].decode("utf-8").split("\n")[:-1]
    except UnicodeDecodeError as exc:
        raise RunError(
            f"{short_path(path)}: byte {exc.start} is not text: the log is damaged"
        ) from None
    if end < len(data):
        _torn_tail(path, data[end:], want, len(lines) - 1)
    if not lines:
        return LoggedSteps([], 0, end < len(data), data[end:])
    if lines[0] != want:
        raise RunError(
            f"{short_path(path)}: line 1 is not the header of this run's log (expected "
            f"{want[:60]}...): this folder holds another kind of run"
        )
    return _whole_rows(path, lines[1:], len(header), end, data[end:])


def _whole_rows(path: Path, rows: list[str], n_fields: int, end: int, tail: bytes) -> LoggedSteps:
    """The rows checked: step i on row i with ``n_fields`` columns; a last row that stops short
    is torn (kept out, reported)."""
    for i, row in enumerate(rows, 1):
        fields = row.split(",")
        if len(fields) != n_fields or fields[0] != str(i):
            if i == len(rows) and not tail and fields[0] == str(i):
                cut = row.encode("utf-8") + b"\n"  # a last row that stops short: also torn
                return LoggedSteps(rows[:-1], end - len(cut), True, cut)
            raise RunError(
                f"{short_path(path)}: line {i + 1} should be step {i} with {n_fields} columns, "
                f"found {row[:40]!r}: the log has a gap or a damaged row; resume refused, "
                "nothing changed"
            )
    return LoggedSteps(rows, end, bool(tail), tail)


def saved_status(out: Path) -> str | None:
    """The status the run last saved (summary.json), or None if it saved none."""
    try:
        text = read_run_folder_text(out, "summary.json", "run summary", RunError)
        summary = json.loads(text) if text is not None else None
    except (RunError, ValueError):
        return None
    return summary.get("status") if isinstance(summary, dict) else None


def check_extent(out: Path, n_logged: int, n_steps: int, steps_given: bool) -> None:
    """Refuse a log longer than the run asks for; say so when a run is already complete."""
    if n_logged > n_steps:
        how = "--steps asks for" if steps_given else "run.json says the run has"
        raise RunError(
            f"{out}: steps.csv holds {n_logged} steps but {how} {n_steps}: a resume never drops "
            f"logged steps (to extend the run, give --steps more than {n_logged})"
        )
    if n_logged == n_steps and saved_status(out) == "complete":
        raise RunAlreadyComplete(
            f"{out} is complete: {n_logged} of {n_steps} steps, nothing to do (extend it with "
            f"nxtsim run --resume {out} --steps N, N > {n_steps})"
        )


def learner_from_checkpoint(d, path: Path):
    """The Learner of checkpoint ``path``'s field ``learner`` (``d``); a RunError names the file
    and the field that is wrong."""
    from nxtsim.learning.qlearning import Learner

    if not isinstance(d, dict):
        raise RunError(
            f"{short_path(path)}: field 'learner' must be a JSON object (the learner's saved "
            f"state), found {json.dumps(d)[:40]}"
        )
    try:
        return Learner.from_state_dict(d)
    except RunError as exc:
        raise RunError(f"{short_path(path)}: field 'learner': {exc}") from None


def _learner_from(d, path: Path, controller_cls, opts):
    if not isinstance(d, dict) or not d:
        raise RunError(
            f"{short_path(path)}: field 'learner' holds no learner ({str(d)[:40]}): resume refused"
        )
    learner = learner_from_checkpoint(d, path)
    want = (controller_cls.N_STATES, controller_cls.N_ACTIONS)
    if (learner.n_states, learner.n_actions) != want:
        raise RunError(
            f"{path}: the checkpoint's learner is {learner.n_states} x {learner.n_actions}, but "
            f"{controller_cls.NAME} has {want[0]} states x {want[1]} actions: it is another controller's"
        )
    if not opts.exploit:
        for name, saved, run in (
            ("arithmetic", learner.arithmetic, opts.arithmetic),
            ("algorithm", learner.algorithm, opts.algorithm),
            ("fp", learner.fp, opts.fp),
        ):
            if saved != run:
                raise RunError(f"{path}: the checkpoint's {name} is {saved!r}, the run's {run!r}")
    return learner


def checked_checkpoint(out: Path, controller_cls, opts, n_logged: int):
    """(step, learner) of a real brick's checkpoint, checked against the controller and the log;
    (0, None) when there is none yet. The learner is None for a reflex controller."""
    path = out / "checkpoint.json"
    text = read_run_folder_text(out, "checkpoint.json", "checkpoint", RunError)
    if text is None:
        return 0, None
    try:
        ck = json.loads(text)
    except ValueError as exc:
        raise RunError(
            f"{path}: the checkpoint is not valid JSON ({exc}); resume refused"
        ) from None
    step = ck.get("step") if isinstance(ck, dict) else None
    if isinstance(step, bool) or not isinstance(step, int) or step < 0:
        raise RunError(f"{path}: 'step' must be a whole number >= 0, found {step!r}")
    if step > n_logged:
        raise RunError(
            f"{path}: the checkpoint is at step {step}, but steps.csv holds only {n_logged} "
            "steps: the log was shortened or belongs to another run; resume refused"
        )
    if step == 0 or not hasattr(controller_cls, "N_STATES"):
        return step, None
    return step, _learner_from(ck.get("learner"), path, controller_cls, opts)


def learn_from_logged_steps(learner, rows: list[str], columns: list[str], learn: bool) -> None:
    """Feed the learner the logged transitions (s, a, reward, s') of ``rows``, as the run did
    after each step, drawing its exploration stream as the run drew it."""
    at = {name: i for i, name in enumerate(columns)}
    sarsa = learner.algorithm == "sarsa"
    steps = [r.split(",") for r in rows]
    for k, f in enumerate(steps):
        try:
            s, a, sp = int(f[at["s"]][1:]), int(f[at["a"]][1:]), int(f[at["sp"]][1:])
            r = float(f[at["reward"]])
            if not (1 <= s <= learner.n_states and 1 <= sp <= learner.n_states
                    and 1 <= a <= learner.n_actions):  # fmt: skip
                raise ValueError("a state or action out of range")
        except ValueError as exc:
            raise RunError(
                f"steps.csv, step {f[0]}: cannot learn from this row ({exc}); resume refused"
            ) from None
        learner.select_action(s)  # the choice the run made (its draw from the stream)
        if not learn:
            continue
        a_next = None
        if sarsa:
            # the action taken next; after the last row the greedy one (no draw: the resumed
            # loop draws its first choice itself)
            nxt = steps[k + 1][at["a"]] if k + 1 < len(steps) else None
            a_next = int(nxt[1:]) if nxt else int(learner.policy[sp - 1])
        learner.update(s, a, r, sp, a_next)


def recorded_physics_changes(out: Path) -> list[str]:
    """What differs between the physics path and library versions ``out/run.json`` recorded and
    this process's (:func:`nxtsim.sim.provenance.physics_changes`); a resume that replays
    differently names them as the cause."""
    from nxtsim.sim.provenance import physics_changes

    try:
        recorded = json.loads(read_run_folder_text(out, "run.json", "run file", RunError) or "{}")
    except (RunError, ValueError):
        return []
    return physics_changes(recorded.get("physics") if isinstance(recorded, dict) else None)
