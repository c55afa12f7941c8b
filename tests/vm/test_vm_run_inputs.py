"""``nxtsim run PROG.nxc`` from any folder with any ``--out`` (the real nbc), and what a run puts
on the virtual brick first: ``--file PATH`` and ``--message BOX:TEXT`` (issue 18, item 3)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nxtsim.cli import main

NXC = Path(__file__).resolve().parents[1] / "nxc"
needs_nbc = pytest.mark.skipif(
    shutil.which("nbc") is None, reason="needs nbc (apt-get install nbc)"
)

READER = """// reads the data file the run put on the brick and writes its length and first line
byte h;
unsigned int cnt;
task main()
{
  byte out;
  unsigned int size, n;
  string line, text;
  OpenFileRead("params.txt", size, h);
  ReadLnString(h, line);
  CloseFile(h);
  CreateFile("seen.txt", 64, out);
  text = NumToStr(size);
  WriteLnString(out, text, n);
  WriteLnString(out, line, n);
  CloseFile(out);
}
"""


def _run_in(cwd: Path, *argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nxtsim", "run", *argv], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


@needs_nbc
@pytest.mark.slow
@pytest.mark.parametrize("out", ["rel/out", "ABS"])
def test_nxc_from_another_folder_compiles_and_runs(tmp_path, out):
    """The source in a subfolder, the working folder elsewhere, --out relative or absolute."""
    (tmp_path / "src").mkdir()
    (tmp_path / "work").mkdir()
    shutil.copy(NXC / "arith.nxc", tmp_path / "src" / "arith.nxc")
    folder = tmp_path / "abs-out" if out == "ABS" else Path(out)
    r = _run_in(tmp_path / "work", "../src/arith.nxc", "--out", str(folder), "--no-plots")
    assert r.returncode == 0, r.stderr
    run_dir = folder if folder.is_absolute() else tmp_path / "work" / folder
    assert (run_dir / "arith.rxe").read_bytes() == (NXC / "arith.rxe").read_bytes()
    assert (run_dir / "brick" / "arith.txt").read_bytes().split(b"\r\n")[0] == b"-3"


@needs_nbc
@pytest.mark.slow
def test_file_puts_a_data_file_on_the_brick_before_the_program_starts(tmp_path):
    (tmp_path / "reader.nxc").write_text(READER)
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "params.txt").write_bytes(b"alpha=0.5\r\nrest\r\n")
    r = _run_in(tmp_path, "reader.nxc", "--file", "data/params.txt", "--out", "run",
                "--no-plots")  # fmt: skip
    assert r.returncode == 0, r.stderr
    seen = (tmp_path / "run" / "brick" / "seen.txt").read_bytes().decode().split("\r\n")
    assert seen[:2] == ["17", "alpha=0.5"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert "params.txt" not in summary["files_written"]  # it was put there, not written


def test_bad_file_and_message_options_are_one_line_each(tmp_path, capsys):
    prog = str(NXC / "messages.rxe")
    big = tmp_path / "big.bin"
    big.write_bytes(bytes(130_000))
    long_name = tmp_path / ("x" * 20 + ".txt")
    long_name.write_text("x")
    cases = [
        (["--file", str(tmp_path / "nope.txt")], "nope.txt"),
        (["--file", str(big)], "130,000"),
        (["--file", str(long_name)], "1-19 printable ASCII characters"),
        (["--message", "hello"], "write BOX:TEXT"),
        (["--message", "25:x"], "mailbox 0-19"),
        (["--message", "0:" + "y" * 59], "at most 58"),
    ]
    for extra, words in cases:
        assert main(["run", prog, "--out", str(tmp_path / "o"), "--no-plots", *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and words in err, (extra, err)
        assert len(err.strip().splitlines()) == 1, err


def test_program_options_are_refused_for_a_learning_run(tmp_path, capsys):
    for extra in (["--trace", "full"], ["--message", "0:x"], ["--file", "a.txt"]):
        assert main(["run", "wander-1", "--steps", "5", "--out", str(tmp_path / "o"), *extra]) == 2
        assert "applies to brick programs" in capsys.readouterr().err


@pytest.mark.slow
def test_view_takes_the_same_inputs_and_prints_the_warnings(tmp_path):
    r = subprocess.run([sys.executable, "-m", "nxtsim", "view", str(NXC / "messages.rxe"),
                        "--no-window", "--speed", "max", "--message", "0:from view",
                        "--out", str(tmp_path / "v")], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "SDL_VIDEODRIVER": "dummy"})  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "v" / "brick" / "messages.txt").read_bytes().decode().split("\r\n")
    assert lines[:2] == ["0", "from view"]
    assert "warning: SoundPlayFile('beep.rso'): no such file on the virtual brick" in r.stderr
