"""Commands that fail or refuse leave every file as it was (fuzzer findings).

Two real write failures are used, no mocking of nxtsim's code:

* ``/dev/full``: every write to it fails with ENOSPC (no space left on the device). An output
  path that is a symbolic link to it is a full disk for any code that follows the link.
* ``RLIMIT_FSIZE``: the command runs in a child process whose file-size limit is a few KB, so
  the kernel refuses (EFBIG, "File too large") any write past that size, in any file, however
  the code writes it. A model, a GIF or a PNG bigger than the limit fails part-way through,
  exactly as on a disk that fills up while the file is written.
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import cli, one_line_error

PROGRAM = Path(__file__).resolve().parents[1] / "nxc" / "drive_log.rxe"


def limited(*argv: str, fsize: int, prelude: str = "", tmp: Path | None = None):
    """``nxtsim ARGV`` in a child process that may not write past ``fsize`` bytes in any file;
    ``prelude`` is Python run first (to make slow computations quick, never to fake a write)."""

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    code = f"import sys\n{prelude}\nfrom nxtsim.cli import main\nsys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", **({"TMPDIR": str(tmp)} if tmp else {})}
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                          timeout=300, preexec_fn=limit, env=env)  # fmt: skip


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (names relative to it) with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def temporaries(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if ".tmp" in p.name]


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """A 300-step wander-1 run, its model and a robot file calibrated from it."""
    d = tmp_path_factory.mktemp("made")
    run = d / "run"
    assert cli("run", "--steps", "300", "--out", str(run), "--no-plots").returncode == 0
    model, robot = d / "model.npz", d / "robot.toml"
    assert cli("model", str(run / "steps.csv"), "--task", "wander-1", "--out",
               str(model)).returncode == 0  # fmt: skip
    assert cli("calibrate", str(run), "--out", str(robot)).returncode == 0
    return {"run": run, "model": model, "robot": robot}


# --- 1. a refused --exploit writes nothing -------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("exploit", ["/dev/zero", "/nonexistent", "garbage", "zero-link"])
@pytest.mark.parametrize("out", ["new", "only-run-json"])
def test_refused_exploit_writes_nothing(tmp_path, made, exploit, out):
    source = {"garbage": tmp_path / "garbage", "zero-link": tmp_path / "zero"}.get(exploit)
    if exploit == "garbage":
        source.mkdir()
        (source / "checkpoint.json").write_text('{"step": 3}')
    elif exploit == "zero-link":
        source.mkdir()
        (source / "checkpoint.json").symlink_to("/dev/zero")
    folder = tmp_path / "out"
    if out == "only-run-json":  # e.g. what an earlier refused run left behind
        folder.mkdir()
        (folder / "run.json").write_bytes((made["run"] / "run.json").read_bytes())
    before = snapshot(folder) if folder.exists() else None
    proc = cli("run", "--steps", "5", "--exploit", str(source or exploit), "--out", str(folder),
               timeout=60)  # fmt: skip
    line = one_line_error(proc)
    assert "exploit" in line, line
    assert (snapshot(folder) if folder.exists() else None) == before


# --- 2. collect --keep-run and run --out refuse a folder that holds files ------------------------


def _fill(folder: Path, content: str, made: dict[str, Path]) -> None:
    folder.mkdir()
    if content == "a run":
        for p in made["run"].iterdir():
            shutil.copy(p, folder / p.name)
    elif content == "a brick program's run":  # nxtsim run PROG.rxe: no steps.csv
        (folder / "trace.csv").write_text("tick,kind\n0,motor\n")
        (folder / "summary.json").write_text('{"program": "p.rxe"}\n')
    else:
        (folder / "notes.txt").write_text("mine\n")


@pytest.mark.slow
@pytest.mark.parametrize("content", ["a run", "a brick program's run", "notes"])
@pytest.mark.parametrize("command", ["collect", "run"])
def test_a_folder_holding_files_is_refused(tmp_path, made, command, content):
    folder = tmp_path / "taken"
    _fill(folder, content, made)
    before = snapshot(folder)
    if command == "collect":
        argv = ["collect", "--steps", "5", "--keep-run", str(folder), "--out",
                str(tmp_path / "m.npz")]  # fmt: skip
    else:
        argv = ["run", "--steps", "5", "--out", str(folder), "--no-plots"]
    line = one_line_error(cli(*argv, timeout=60))
    assert f"{folder} already holds" in line or f"{folder} is not empty" in line, line
    assert "choose another" in line, line
    assert snapshot(folder) == before
    assert not (tmp_path / "m.npz").exists()


# --- 3. a model's --out must end in .npz ---------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", ["notes.txt", "DIR", "model"])
@pytest.mark.parametrize("command", ["collect", "model"])
def test_model_out_must_end_in_npz(tmp_path, made, command, name):
    out = tmp_path / name
    if name == "DIR":
        out.mkdir()
    if command == "collect":
        argv = ["collect", "--steps", "5", "--out", str(out)]
    else:
        argv = ["model", str(made["run"] / "steps.csv"), "--task", "wander-1", "--out", str(out)]
    line = one_line_error(cli(*argv, timeout=60))
    assert "must end in .npz" in line and str(out) in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == (["DIR"] if name == "DIR" else [])


# --- 4 and 5. a write that fails part-way leaves the old file; one clean line --------------------

REPORT = "import nxtsim.analysis.reproduce as r\nr.reproduce = lambda *a, **k: []\n" \
         "r.format_report = lambda *a, **k: 'paper vs simulator\\n' * 400"  # fmt: skip


def _old_and_argv(tmp_path: Path, made: dict[str, Path], command: str):
    """The existing output the command would replace, its arguments, and the size limit."""
    run, model = made["run"], made["model"]
    old = tmp_path / {"model": "old.npz", "calibrate": "old.toml", "reproduce": "old.md",
                      "replay": "old.gif", "view": "old.png"}[command]  # fmt: skip
    source = {"model": model, "calibrate": made["robot"]}.get(command)
    old.write_bytes(source.read_bytes() if source else b"an older recording or report\n")
    view = ["view", "--steps", "5", "--no-window", "--no-plots", "--out", str(tmp_path / "v")]
    argv, fsize = {
        "model": (["model", str(run / "steps.csv"), "--task", "wander-2", "--out", str(old)], 1024),
        "calibrate": (["calibrate", str(run), "--out", str(old)], 128),
        "reproduce": (["reproduce", "--seeds", "1", "--out", str(old)], 1024),
        "replay": (["replay", str(run), "--no-window", "--record", str(old)], 4096),
        "view": ([*view, "--record", str(old)], 8192),
    }[command]
    return old, argv, fsize


@pytest.mark.slow
@pytest.mark.parametrize("command", ["model", "calibrate", "reproduce", "replay", "view"])
def test_a_write_that_fails_leaves_the_old_file(tmp_path, made, command):
    """RLIMIT_FSIZE (see the module docstring): the new file cannot be written past a few KB."""
    old, argv, fsize = _old_and_argv(tmp_path, made, command)
    before = old.read_bytes()
    proc = limited(*argv, fsize=fsize, prelude=REPORT if command == "reproduce" else "")
    line = one_line_error(proc)
    assert f"cannot write {old}: File too large" in line, line
    assert old.read_bytes() == before
    assert not temporaries(tmp_path), temporaries(tmp_path)


@pytest.mark.slow
def test_a_collection_that_cannot_write_offers_no_resume(tmp_path, made):
    """RLIMIT_FSIZE (see the module docstring): the random run, in a temporary folder, cannot
    write its log; that folder is removed, so the line must not offer to resume it."""
    old, scratch = tmp_path / "old.npz", tmp_path / "scratch"
    old.write_bytes(made["model"].read_bytes())
    scratch.mkdir()
    line = one_line_error(limited("collect", "--steps", "50", "--out", str(old), fsize=600,
                                  tmp=scratch))  # fmt: skip
    assert f"cannot write {scratch}" in line and "File too large" in line, line
    assert "--resume" not in line, line
    assert old.read_bytes() == made["model"].read_bytes() and not list(scratch.iterdir())


@pytest.mark.slow
def test_a_sweep_that_cannot_write_is_one_line(tmp_path, made):
    """RLIMIT_FSIZE (see the module docstring): no file of the sweep grows past 200 bytes."""
    out = tmp_path / "sweep"
    proc = limited("sweep", str(made["model"]), "--seeds", "2", "--steps", "50", "--workers",
                   "1", "--no-plots", "--out", str(out), fsize=200)  # fmt: skip
    line = one_line_error(proc)
    assert f"cannot write {out}{os.sep}" in line and "File too large" in line, line
    assert not temporaries(tmp_path), temporaries(tmp_path)


COMMANDS = ["model", "collect", "calibrate", "reproduce", "replay", "view"]


@pytest.mark.slow
@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_linked_to_a_device_is_refused(tmp_path, made, command):
    """Real /dev/full: the output is a symbolic link to it. Nothing may be written there, nor
    beside it (a temporary in /dev renamed over the device): one line, before any work."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    old, argv, _ = _old_and_argv(tmp_path, made, "model" if command == "collect" else command)
    if command == "collect":
        argv = ["collect", "--steps", "5", "--out", str(old)]
    old.unlink()
    old.symlink_to("/dev/full")
    devices = set(os.listdir("/dev"))
    proc = subprocess.run([sys.executable, "-c", "import sys\n" + REPORT +
                           "\nfrom nxtsim.cli import main\nsys.exit(main(sys.argv[1:]))", *argv],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    line = one_line_error(proc)
    assert f"{old}: it is a device or other special file" in line, line
    assert set(os.listdir("/dev")) == devices and old.is_symlink()


def test_a_brick_program_on_a_full_disk_is_one_line(tmp_path):
    """Real /dev/full: the program's trace.csv is a link to it, so every write of it fails with
    ENOSPC, as on a full disk."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    out = tmp_path / "prog"
    out.mkdir()
    (out / "trace.csv").symlink_to("/dev/full")
    proc = cli("run", str(PROGRAM), "--out", str(out), "--time-limit", "5", "--no-plots",
               timeout=120)  # fmt: skip
    line = one_line_error(proc)
    assert f"cannot write {out / 'trace.csv'}: No space left on device" in line, line
