"""Every path a user names is read through nxtsim's safe reader (:mod:`nxtsim.files`).

The families a fuzzer found, kept here so that none can come back: paths longer than the system
allows, empty and special files (``/dev/null``, ``/dev/zero``, a FIFO, ``/proc/self/mem``) where a
model, a log or a run folder is expected, files of the wrong kind or not UTF-8, corrupted run
folders (a missing or torn log, a damaged checkpoint, damaged rows), and symbolic links in a run
folder. Each must end in one clean ``error: ...`` line naming the file (status 2), never a
traceback, a hang or a MemoryError, and a refused resume changes no file.

The commands are called in this process (:func:`nxtsim.cli.main`) under a guard: an alarm turns a
hang into a failure, and an address-space limit turns reading ``/dev/zero`` into a MemoryError
instead of filling the machine's memory.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import shutil
import signal
import stat
from pathlib import Path

import pytest

from nxtsim.cli import main
from nxtsim.runner.run import RunOptions, run_controller

HANG_S = 5  # s: every case answers in well under a second
MEMORY_HEADROOM = 1 << 30  # bytes of address space a case may add (reading /dev/zero needs all)
STEPS = 30


class Hung(Exception):
    """A case did not answer within HANG_S."""


def _address_space() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


@contextlib.contextmanager
def guarded(memory: bool):
    """Raise Hung after HANG_S; with ``memory``, cap the address space near its current size."""

    def on_alarm(signum, frame):
        raise Hung(f"no answer within {HANG_S} s")

    old_handler = signal.signal(signal.SIGALRM, on_alarm)
    old_limit = resource.getrlimit(resource.RLIMIT_AS)
    signal.setitimer(signal.ITIMER_REAL, HANG_S)
    try:
        if memory:
            resource.setrlimit(
                resource.RLIMIT_AS, (_address_space() + MEMORY_HEADROOM, old_limit[1])
            )
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_handler)
        resource.setrlimit(resource.RLIMIT_AS, old_limit)


def nxtsim(capsys, *argv: str, memory: bool = False) -> tuple[int, str, str]:
    """(status, stdout, stderr) of ``nxtsim ARGV`` run in this process, guarded."""
    capsys.readouterr()
    with guarded(memory):
        status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def assert_clean_error(result: tuple[int, str, str], *shown: str) -> str:
    """One ``error:`` line (status 2) holding each of ``shown``; returns it."""
    status, _, err = result
    lines = err.strip().splitlines()
    assert status == 2 and lines and lines[-1].startswith("error: "), err
    assert all(line.startswith(("error: ", "resuming ", "warning: ")) for line in lines), err
    for text in shown:
        assert text in lines[-1], (text, err)
    assert len(lines[-1]) < 2000, "the message shows a shortened path"
    return lines[-1]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def device_zero(path: Path) -> Path:
    """A character device like /dev/zero at ``path`` (a link to it where nodes cannot be made)."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 5))
    except OSError:
        path.symlink_to("/dev/zero")
    return path


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def made_run(tmp_path_factory) -> Path:
    """A complete simulated wander-1 run of STEPS steps (with its checkpoint)."""
    out = tmp_path_factory.mktemp("made") / "run"
    run_controller(RunOptions(steps=STEPS, out=str(out), checkpoint_every=10), plots=False)
    return out


@pytest.fixture
def run_copy(made_run, tmp_path) -> Path:
    """A copy of the made run to damage."""
    out = tmp_path / "copy"
    shutil.copytree(made_run, out)
    return out


@pytest.fixture
def interrupted(tmp_path) -> Path:
    """A simulated run stopped at step 20 of STEPS (resumable)."""
    from nxtsim.runner.loop import StopRun

    def stop(info):
        if info["step"] == 20:
            raise StopRun("test")

    out = tmp_path / "part"
    run_controller(
        RunOptions(steps=STEPS, out=str(out), checkpoint_every=10), plots=False, on_step=stop
    )
    return out


@pytest.fixture(scope="module")
def model_file(made_run, tmp_path_factory) -> Path:
    from nxtsim.analysis.model import FrequentistModel

    path = tmp_path_factory.mktemp("model") / "m.npz"
    return FrequentistModel.from_steps_csv(made_run / "steps.csv", "wander-1").save(path)


# ------------------------------------------------------------------ 1. overlong paths
LONG_PATHS = {"name": "x" * 300, "path": "a/" * 3000}
OVERLONG_COMMANDS = {
    "run --robot": ["run", "--robot", "{p}", "--steps", "1", "--out", "{tmp}/o"],
    "run --arena": ["run", "--arena", "{p}", "--steps", "1", "--out", "{tmp}/o"],
    "replay": ["replay", "{p}", "--no-window"],
    "replay --arena": ["replay", "{run}", "--arena", "{p}", "--no-window"],
    "edit": ["edit", "{p}"],
    "collect --arena": ["collect", "--arena", "{p}", "--out", "{tmp}/m.npz", "--steps", "5"],
    "model": ["model", "{p}", "--task", "wander-1", "--out", "{tmp}/m.npz"],
    "solve": ["solve", "{p}"],
    "sweep": ["sweep", "{p}", "--out", "{tmp}/sw"],
    "analyze precision": ["analyze", "precision", "{p}"],
    "calibrate": ["calibrate", "{p}"],
    "run --resume": ["run", "--resume", "{p}"],
    "run --exploit": ["run", "--exploit", "{p}", "--steps", "1", "--out", "{tmp}/o"],
}


@pytest.mark.parametrize("kind", sorted(LONG_PATHS))
@pytest.mark.parametrize("command", sorted(OVERLONG_COMMANDS))
def test_paths_longer_than_the_system_allows_are_a_clean_error(
    capsys, tmp_path, made_run, command, kind
):
    argv = [
        a.format(p=LONG_PATHS[kind], tmp=tmp_path, run=made_run) for a in OVERLONG_COMMANDS[command]
    ]
    assert_clean_error(nxtsim(capsys, *argv))


# ------------------------------------------------------------------ 2. empty and null models
MODEL_COMMANDS = {
    "solve": ["solve", "{p}"],
    "sweep": ["sweep", "{p}", "--out", "{tmp}/sw", "--seeds", "1", "--steps", "5"],
    "analyze precision": ["analyze", "precision", "{p}", "--seeds", "1", "--steps", "5"],
}


def _special(kind: str, tmp_path: Path) -> Path:
    """A path of ``kind``: an empty file, the null or zero device, a FIFO, a folder."""
    if kind == "empty":
        path = tmp_path / "empty.npz"
        path.write_bytes(b"")
        return path
    if kind == "fifo":
        os.mkfifo(tmp_path / "fifo.npz")
        return tmp_path / "fifo.npz"
    if kind == "folder":
        return tmp_path
    return Path({"null": "/dev/null", "zero": "/dev/zero"}[kind])


SHOWN_FOR = {
    "empty": "empty",
    "null": "not a regular file",
    "zero": "not a regular file",
    "fifo": "not a regular file",
    "folder": "not a regular file",
}


@pytest.mark.parametrize("kind", sorted(SHOWN_FOR))
@pytest.mark.parametrize("command", sorted(MODEL_COMMANDS))
def test_a_model_that_is_empty_or_a_special_file_is_refused(capsys, tmp_path, command, kind):
    path = _special(kind, tmp_path)
    argv = [a.format(p=path, tmp=tmp_path) for a in MODEL_COMMANDS[command]]
    assert_clean_error(nxtsim(capsys, *argv, memory=True), str(path), SHOWN_FOR[kind])


def test_a_model_file_that_is_not_a_model_is_refused(capsys, tmp_path, made_run):
    npy = tmp_path / "a.npy"
    import numpy as np

    np.save(npy, np.zeros(3))
    text = tmp_path / "t.npz"
    text.write_text("hello\n")
    for path in (npy, text, made_run / "steps.csv"):
        assert_clean_error(nxtsim(capsys, "solve", path), str(path), "not a model file")


# ------------------------------------------------------------------ 3, 4. steps.csv of the wrong kind
def test_model_refuses_a_npz_a_non_utf8_log_and_proc_self_mem(capsys, tmp_path, model_file):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"step,s,a,sp,reward\n1,s1,a1,s1,0\n2,s\xff1,a1,s1,0\n")
    out = ["--task", "wander-1", "--out", tmp_path / "m2.npz"]
    assert_clean_error(nxtsim(capsys, "model", model_file, *out), str(model_file))
    line = assert_clean_error(nxtsim(capsys, "model", bad, *out), str(bad), "line 3")
    assert "UTF-8" in line
    assert_clean_error(nxtsim(capsys, "model", "/proc/self/mem", *out), "/proc/self/mem")


def test_calibrate_refuses_a_non_utf8_log(capsys, run_copy):
    with open(run_copy / "steps.csv", "ab") as f:
        f.write(b"31,\xff\xfe\n")
    assert_clean_error(nxtsim(capsys, "calibrate", run_copy), "steps.csv", "line 32", "UTF-8")


# ------------------------------------------------------------------ 5. start --upload
def test_start_upload_refuses_a_missing_file_before_opening_the_link(capsys, tmp_path):
    missing = tmp_path / "missing.log"
    line = assert_clean_error(
        nxtsim(capsys, "start", missing, "--upload", "--brick", "tcp:127.0.0.1:9"), str(missing)
    )
    assert "tcp:" not in line  # refused before any link was opened
    os.mkfifo(tmp_path / "fifo.rxe")
    for path in (tmp_path / "fifo.rxe", Path("/dev/zero"), tmp_path):
        result = nxtsim(
            capsys, "start", path, "--upload", "--brick", "tcp:127.0.0.1:9", memory=True
        )
        assert "tcp:" not in assert_clean_error(result, str(path), "not a regular file")


# ------------------------------------------------------------------ 6. corrupted run folders
@pytest.mark.parametrize("steps", [None, 40])
def test_resume_with_the_log_missing_is_refused_and_changes_nothing(capsys, interrupted, steps):
    (interrupted / "steps.csv").unlink()
    before = snapshot(interrupted)
    extra = ["--steps", str(steps)] if steps else []
    assert_clean_error(
        nxtsim(capsys, "run", "--resume", interrupted, "--no-plots", *extra), "steps.csv"
    )
    assert snapshot(interrupted) == before


HUGE = 10**400
BAD_LEARNERS = {
    "null": None,
    "int": 5,
    "list": [1, 2],
    "text": "q",
    "huge q": {"q": [[HUGE] * 4] * 4},
    "huge fp": {"config": {"fp": HUGE}},
    "huge n_states": {"config": {"n_states": HUGE}},
    "large n_states": {"config": {"n_states": 10**9}},
    "huge step": {"step": HUGE},
    "huge rng position": {"rng": {"position": HUGE}},
    "rng position text": {"rng": {"position": "0"}},
}


def _damage_learner(folder: Path, bad) -> None:
    path = folder / "checkpoint.json"
    ck = json.loads(path.read_text())
    if isinstance(bad, dict):
        for key, value in bad.items():
            if isinstance(value, dict):
                ck["learner"][key].update(value)
            else:
                ck["learner"][key] = value
    else:
        ck["learner"] = bad
    path.write_text(json.dumps(ck))


@pytest.mark.parametrize("case", sorted(BAD_LEARNERS))
def test_exploit_refuses_a_damaged_checkpoint_naming_file_and_field(
    capsys, run_copy, tmp_path, case
):
    _damage_learner(run_copy, BAD_LEARNERS[case])
    argv = ["run", "--exploit", run_copy, "--steps", "2", "--out", tmp_path / "o", "--no-plots"]
    assert_clean_error(nxtsim(capsys, *argv, memory=True), "checkpoint.json", "learner")


def _edit_row(folder: Path, line: int, column: str, value: str) -> None:
    path = folder / "steps.csv"
    lines = path.read_text(encoding="utf-8").split("\n")
    header = lines[0].split(",")
    fields = lines[line - 1].split(",")
    fields[header.index(column)] = value
    lines[line - 1] = ",".join(fields)
    path.write_text("\n".join(lines), encoding="utf-8")


DAMAGED_CELLS = {
    "empty x": ("x_cm", ""),
    "empty heading": ("heading_deg", ""),
    "nan pose": ("y_cm", "nan"),
    "empty action": ("a", ""),
    "empty state": ("s", ""),
    "bad state": ("sp", "sx"),
    "state out of range": ("s", "s99"),
    "step 1e308": ("step", "1e308"),
    "step repeated": ("step", "3"),
    "garbage policy": ("policy", "garbage"),
    "short policy": ("policy", "a1 a2"),
    "policy out of range": ("policy", "a1 a9 a1 a1"),
    "infinite reward": ("reward", "inf"),
    "empty reward": ("reward", ""),
    "bad time": ("time_ms", "soon"),
}


@pytest.mark.parametrize("case", sorted(DAMAGED_CELLS))
def test_replay_refuses_a_damaged_cell_naming_file_and_line(capsys, run_copy, case):
    column, value = DAMAGED_CELLS[case]
    _edit_row(run_copy, 5, column, value)
    assert_clean_error(nxtsim(capsys, "replay", run_copy, "--no-window"), "steps.csv", "line 5")


def _rewrite(folder: Path, change) -> None:
    path = folder / "steps.csv"
    lines = path.read_text(encoding="utf-8").split("\n")
    change(lines)
    path.write_text("\n".join(lines), encoding="utf-8")


def _swap(lines):
    lines[4], lines[5] = lines[5], lines[4]


def _extra_column(lines):
    lines[4] += ",1,2"


def _short_row(lines):
    lines[4] = ",".join(lines[4].split(",")[:5])


def _long_field(lines):
    lines[4] = "4," + "9" * 140_000


DAMAGED_ROWS = {
    "steps out of order": _swap,
    "extra columns": _extra_column,
    "missing columns": _short_row,
    "field over the csv limit": _long_field,
}


@pytest.mark.parametrize("case", sorted(DAMAGED_ROWS))
def test_replay_refuses_damaged_rows_naming_file_and_line(capsys, run_copy, case):
    _rewrite(run_copy, DAMAGED_ROWS[case])
    assert_clean_error(nxtsim(capsys, "replay", run_copy, "--no-window"), "steps.csv", "line 5")


def test_replay_refuses_a_log_that_is_not_utf8(capsys, run_copy):
    with open(run_copy / "steps.csv", "ab") as f:
        f.write(b"\xff\xfe\n")
    assert_clean_error(
        nxtsim(capsys, "replay", run_copy, "--no-window"), "steps.csv", "line 32", "UTF-8"
    )


# ------------------------------------------------------------------ 7. special files
def _named(kind: str, tmp_path: Path) -> Path:
    if kind == "fifo":
        os.mkfifo(tmp_path / "special")
        return tmp_path / "special"
    return Path("/dev/zero")


NAMED_FILE_COMMANDS = {
    "model": ["model", "{p}", "--task", "wander-1", "--out", "{tmp}/m.npz"],
    "solve": ["solve", "{p}"],
    "sweep": ["sweep", "{p}", "--out", "{tmp}/sw"],
    "analyze precision": ["analyze", "precision", "{p}"],
    "replay --arena": ["replay", "{run}", "--arena", "{p}", "--no-window"],
    "run --robot": ["run", "--robot", "{p}", "--steps", "1", "--out", "{tmp}/o"],
}


@pytest.mark.parametrize("kind", ["fifo", "zero"])
@pytest.mark.parametrize("command", sorted(NAMED_FILE_COMMANDS))
def test_a_special_file_named_is_refused_at_once(capsys, tmp_path, made_run, command, kind):
    path = _named(kind, tmp_path)
    argv = [a.format(p=path, tmp=tmp_path, run=made_run) for a in NAMED_FILE_COMMANDS[command]]
    assert_clean_error(nxtsim(capsys, *argv, memory=True), str(path), "not a regular file")


FOLDER_COMMANDS = {
    "replay": ["replay", "{d}", "--no-window"],
    "calibrate": ["calibrate", "{d}"],
    "run --resume": ["run", "--resume", "{d}", "--no-plots"],
    "run --resume --steps": ["run", "--resume", "{d}", "--steps", "40", "--no-plots"],
    "run --exploit": ["run", "--exploit", "{d}", "--steps", "2", "--out", "{tmp}/o", "--no-plots"],
}
FOLDER_FILES = {
    "replay": ["steps.csv", "run.json", "summary.json"],
    "calibrate": ["steps.csv", "summary.json"],
    "run --resume": ["steps.csv", "run.json", "checkpoint.json", "summary.json"],
    "run --resume --steps": ["steps.csv", "run.json"],
    "run --exploit": ["checkpoint.json"],
}
FOLDER_CASES = [
    (command, name, kind)
    for command, names in sorted(FOLDER_FILES.items())
    for name in names
    for kind in ("fifo", "zero")
]


@pytest.mark.parametrize("command, name, kind", FOLDER_CASES)
def test_a_special_file_in_a_run_folder_is_refused_at_once(
    capsys, tmp_path, run_copy, command, name, kind
):
    member = run_copy / name
    member.unlink()
    if kind == "fifo":
        os.mkfifo(member)
    else:
        device_zero(member)
    argv = [a.format(d=run_copy, tmp=tmp_path) for a in FOLDER_COMMANDS[command]]
    before = sorted(p.name for p in run_copy.iterdir())
    assert_clean_error(nxtsim(capsys, *argv, memory=True), name)
    assert sorted(p.name for p in run_copy.iterdir()) == before


# ------------------------------------------------------------------ 8. symbolic links
LINKED = ["steps.csv", "checkpoint.json", "run.json", "summary.json", "timing.json", "wander1.log"]


@pytest.mark.parametrize("name", LINKED)
def test_resume_never_follows_a_link_out_of_the_run_folder(capsys, tmp_path, interrupted, name):
    outside = tmp_path / f"outside-{name}"
    shutil.move(interrupted / name, outside)
    (interrupted / name).symlink_to(outside)
    kept = outside.read_bytes()
    before = snapshot(interrupted)
    line = assert_clean_error(
        nxtsim(capsys, "run", "--resume", interrupted, "--steps", "40", "--no-plots"), name
    )
    assert "link" in line
    assert outside.read_bytes() == kept
    assert (interrupted / name).is_symlink() and snapshot(interrupted) == before


@pytest.mark.parametrize("command", ["replay", "calibrate", "run --exploit"])
def test_reading_a_run_folder_never_follows_a_link_out_of_it(capsys, tmp_path, run_copy, command):
    name = FOLDER_FILES[command][0]
    outside = tmp_path / "outside"
    shutil.move(run_copy / name, outside)
    (run_copy / name).symlink_to(outside)
    argv = [a.format(d=run_copy, tmp=tmp_path) for a in FOLDER_COMMANDS[command]]
    assert "link" in assert_clean_error(nxtsim(capsys, *argv), name)


# ------------------------------------------------------------------ 9. a log torn in its first line
def _log_torn_to(folder: Path, keep_lines: int, tail: str) -> str:
    path = folder / "steps.csv"
    lines = path.read_text(encoding="utf-8").split("\n")
    path.write_text("".join(x + "\n" for x in lines[:keep_lines]) + tail, encoding="utf-8")
    return tail


@pytest.mark.parametrize(
    "keep_lines, tail",
    [(0, "step,time_ms,s,a,s"), (1, "1,260,s1,a1,s1,0,exp"), (11, "11,2860,s1,a")],
)
def test_a_torn_log_is_resumed_with_a_warning_naming_what_is_dropped(
    capsys, made_run, interrupted, keep_lines, tail
):
    _log_torn_to(interrupted, keep_lines, tail)
    status, _, err = nxtsim(capsys, "run", "--resume", interrupted, "--no-plots")
    assert status == 0, err
    warning = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert len(warning) == 1, err
    assert "steps.csv" in warning[0] and f"{len(tail)} bytes" in warning[0], warning
    assert (interrupted / "steps.csv").read_bytes() == (made_run / "steps.csv").read_bytes()


@pytest.mark.parametrize("tail", ["hello", "step;time", "7,260,s1"])
def test_a_torn_line_that_is_not_the_log_is_refused(capsys, interrupted, tail):
    _log_torn_to(interrupted, 0 if tail != "7,260,s1" else 3, tail)
    before = snapshot(interrupted)
    assert_clean_error(nxtsim(capsys, "run", "--resume", interrupted, "--no-plots"), "steps.csv")
    assert snapshot(interrupted) == before
