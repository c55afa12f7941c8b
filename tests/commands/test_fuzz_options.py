"""What a fuzzer found: options and files that hung, crashed with a traceback, or were silently
accepted. Each family is parametrised so that none can come back: every refusal is one clean
``error:`` line naming the option, the value and what is allowed; nothing hangs (the ones that
used to hang run in a subprocess with a timeout)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import cli

NXC = Path(__file__).resolve().parents[1] / "nxc"
HANG_S = 60  # a case that used to hang must answer well within this


def _refused(r: subprocess.CompletedProcess, *words: str) -> None:
    """A clean refusal: status 2, one ``error:`` line naming ``words``, no traceback."""
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr[-1500:])
    assert "Traceback" not in r.stderr, r.stderr
    line = [x for x in r.stderr.splitlines() if x.startswith("error:")]
    assert len(line) == 1, r.stderr
    for w in words:
        assert w in line[0], (w, line[0])


@pytest.mark.slow
# ---------------------------------------------------------------- 1. analyze overflow/precision
@pytest.mark.parametrize(
    "args,flag",
    [
        (["overflow", "--alpha", "1e308"], "--alpha"),
        (["overflow", "--alpha", "-3.5"], "--alpha"),
        (["overflow", "--alpha", "0"], "--alpha"),
        (["overflow", "--alpha", "nan"], "--alpha"),
        (["overflow", "--alpha", "1e-9"], "--alpha"),
        (["overflow", "--r-max", "1e308"], "--r-max"),
        (["overflow", "--r-max", "inf"], "--r-max"),
        (["overflow", "--r-max", "0"], "--r-max"),
        (["overflow", "--r-max", "-1"], "--r-max"),
        (["overflow", "--r-max", "nan"], "--r-max"),
        (["overflow", "--fp", "0"], "--fp"),
        (["overflow", "--fp", "10", "--bits", "32"], "--fp"),
        (["overflow", "--fp", "99999999999"], "--fp"),
        (["precision", "--alpha", "1e-300"], "--alpha"),
        (["precision", "--alpha", "2"], "--alpha"),
        (["precision", "--gamma", "0.9999999999"], "--gamma"),
        (["precision", "--gamma", "nan"], "--gamma"),
        (["precision", "--epsilon", "-1"], "--epsilon"),
        (["precision", "--steps", "0"], "--steps"),
        (["precision", "--steps", "1000000000000"], "--steps"),
        (["precision", "--seeds", "-2147483648"], "--seeds"),
        (["precision", "--fp", "0"], "--fp"),
    ],
)
def test_analyze_refuses_values_it_cannot_study(args, flag):
    r = cli("analyze", *args, timeout=HANG_S)
    _refused(r, flag, "got")


@pytest.mark.parametrize("r_max", [1e-3, 1e6, 1e20])
def test_analyze_overflow_still_studies_a_large_or_small_reward(r_max):
    """A reward the study can represent is studied (the float limit converges relative to R)."""
    from nxtsim.analysis.fixedpoint_study import overflow_study

    (row,) = overflow_study(alpha=0.5, r_max=r_max, gammas=(0.9,))["rows"]
    assert row["q_max"] == pytest.approx(10.0, rel=1e-6)


@pytest.mark.slow
# ---------------------------------------------------------------- 2. model sizes
@pytest.mark.parametrize(
    "args,flag",
    [
        (["--n-states", "1000000000", "--n-actions", "2"], "--n-states"),
        (["--n-actions", "-2147483648"], "--n-actions"),
        (["--n-states", "0", "--n-actions", "2"], "--n-states"),
        (["--n-states", "4", "--n-actions", "0"], "--n-actions"),
        (["--n-states", "4", "--n-actions", "100000"], "--n-actions"),
    ],
)
def test_model_refuses_table_sizes_before_reading(tmp_path, args, flag):
    r = cli("model", "/dev/zero", *args, "--out", str(tmp_path / "m.npz"), timeout=HANG_S)
    _refused(r, flag, "got")


def test_model_refuses_a_device_instead_of_a_steps_file(tmp_path):
    r = cli("model", "/dev/zero", "--n-states", "4", "--n-actions", "4", "--out",
            str(tmp_path / "m.npz"), timeout=HANG_S)  # fmt: skip
    _refused(r, "/dev/zero", "regular file")


@pytest.mark.slow
# ---------------------------------------------------------------- 3. brick programs: bounds
@pytest.mark.parametrize(
    "args,flag",
    [
        (["--instructions-per-s", "1e9"], "--instructions-per-s"),
        (["--instructions-per-s", "nan"], "--instructions-per-s"),
        (["--instructions-per-s", "inf"], "--instructions-per-s"),
        (["--instructions-per-s", "0"], "--instructions-per-s"),
        (["--time-limit", "1e9"], "--time-limit"),
        (["--time-limit", "inf"], "--time-limit"),
        (["--time-limit", "nan"], "--time-limit"),
        (["--time-limit", "-1"], "--time-limit"),
        (["--wall-limit", "nan"], "--wall-limit"),
        (["--wall-limit", "0"], "--wall-limit"),
        (["--wall-limit", "1e9"], "--wall-limit"),
        (["--max-instructions", "0"], "--max-instructions"),
        (["--steps", "0"], "--steps"),
        (["--steps", "100"], "--steps"),
    ],
)
def test_program_run_refuses_unbounded_limits(tmp_path, args, flag):
    r = cli("run", str(NXC / "forever.rxe"), *args, "--out", str(tmp_path / "r"), "--no-plots",
            timeout=HANG_S)  # fmt: skip
    _refused(r, flag)


@pytest.mark.slow
@pytest.mark.parametrize(
    "args,status,said",
    [
        (["--time-limit", "2"], "time-limit", "brick time limit"),
        (["--time-limit", "86400", "--wall-limit", "1"], "wall-limit", "wall-time limit"),
        (["--max-instructions", "50000"], "instruction-limit", "instruction limit"),
    ],
)
def test_program_run_says_which_bound_stopped_it(tmp_path, args, status, said):
    out = tmp_path / "r"
    t0 = time.monotonic()
    r = cli("run", str(NXC / "forever.rxe"), *args, "--out", str(out), "--no-plots",
            timeout=HANG_S)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert time.monotonic() - t0 < HANG_S / 2
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == status and said in s["stopped_because"] and said in r.stdout
    assert set(s["limits"]) == {"brick_time_s", "wall_time_s", "instructions"}
    if status == "instruction-limit":
        assert 50000 <= s["instructions"] < 50000 + 1000


def test_program_end_is_named_as_such(tmp_path):
    out = tmp_path / "r"
    r = cli("run", str(NXC / "arith.rxe"), "--out", str(out), "--no-plots", timeout=HANG_S)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "finished" and "program end" in s["stopped_because"]


# ---------------------------------------------------------------- 4, 5. wrong acceptance
def _model_file(tmp_path: Path) -> Path:
    from nxtsim.analysis.model import FrequentistModel

    m = FrequentistModel.from_transitions([1, 2, 1], [1, 2, 2], [2, 1, 1], [1.0, 0.0, 1.0], 2, 2)
    return m.save(tmp_path / "m.npz")


@pytest.mark.slow
@pytest.mark.parametrize(
    "args,words",
    [
        (
            ["collect", "bumper_demo", "--steps", "5", "--out", "{tmp}/m.npz"],
            ["bumper_demo", "learning task"],
        ),
        (["run", "--time-limit", "nan", "--steps", "3", "--out", "{tmp}/w"], ["--time-limit"]),
        (["run", "--wall-limit", "5", "--steps", "3", "--out", "{tmp}/w"], ["--wall-limit"]),
        (
            ["sweep", "{model}", "--record-every", "-2147483648", "--out", "{tmp}/s"],
            ["--record-every", "got"],
        ),
        (["solve", "{model}", "--tie-tol", "inf"], ["--tie-tol", "got"]),
        (["solve", "{model}", "--tie-tol", "-1"], ["--tie-tol", "got"]),
        (["solve", "{model}", "--tie-tol", "nan"], ["--tie-tol", "got"]),
    ],
)
def test_options_that_were_silently_accepted_are_refused(tmp_path, args, words):
    model = _model_file(tmp_path)
    argv = [a.format(tmp=tmp_path, model=model) for a in args]
    r = cli(*argv, timeout=HANG_S)
    _refused(r, *words)


# ---------------------------------------------------------------- 6, 7. arena files
ARENA = """name = "fuzz"
[enclosure]
rectangle = [70.0, 70.0]
{extra}
[start]
x = 35.0
y = 35.0
heading = 90.0
"""


@pytest.mark.parametrize("kind", ["arena", "robot"])
def test_a_file_saved_with_a_byte_order_mark_is_read(tmp_path, kind):
    from nxtsim.arena.model import Arena
    from nxtsim.robot.spec import RobotSpec

    path = tmp_path / f"{kind}.toml"
    text = ARENA.format(extra="") if kind == "arena" else "wheel_diameter_cm = 5.6\n"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    if kind == "arena":
        assert Arena.load(path).name == "fuzz"
    else:
        assert RobotSpec.load(path).wheel_diameter_cm == 5.6


@pytest.mark.parametrize(
    "extra,field",
    [
        (
            "[[floor]]\npolyline = [[10.0, 10.0], [100.0, 10.0]]\nwidth_cm = 2.0\nreflectance = 0.1",
            "floor[0]",
        ),
        ("[[floor]]\npolyline = [[-5.0, 10.0], [-5.0, 60.0]]\nreflectance = 0.1", "floor[0]"),
        (
            "[[floor]]\npolygon = [[60.0, 60.0], [80.0, 60.0], [80.0, 65.0]]\nreflectance = 0.1",
            "floor[0]",
        ),
        # in the gap between the robot's body and its bumper: inside the robot at the start
        ('[[obstacles]]\ntype = "box"\ncenter = [35.0, 40.12]\nsize = [6.0, 0.2]', "start"),
        ('[[obstacles]]\ntype = "box"\ncenter = [35.0, 40.12]\nsize = [0.2, 0.2]', "start"),
    ],
)
def test_arena_refuses_markings_outside_and_solids_inside_the_robot(tmp_path, extra, field):
    from nxtsim.arena.model import Arena
    from nxtsim.errors import ArenaError

    path = tmp_path / "a.toml"
    path.write_text(ARENA.format(extra=extra), encoding="utf-8")
    with pytest.raises(ArenaError) as exc:
        Arena.load(path)
    assert str(path) in str(exc.value) and field in str(exc.value)


# ---------------------------------------------------------------- 8, 9. the viewer
def _viewer_env() -> dict:
    return {**os.environ, "SDL_VIDEODRIVER": "dummy"}


def test_view_of_a_program_writes_its_out_folder(tmp_path):
    out = tmp_path / "v"
    r = subprocess.run(
        [sys.executable, "-m", "nxtsim", "view", str(NXC / "files.rxe"), "--no-window",
         "--speed", "max", "--out", str(out)],
        capture_output=True, text=True, timeout=HANG_S, env=_viewer_env(),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "finished" and s["files_written"]
    assert all((out / "brick" / name).is_file() for name in s["files_written"])
    assert (out / "trace.csv").is_file() and (out / "lcd.png").is_file()
    assert str(out) in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("phase", ["running", "finished"])
def test_killed_viewer_says_where_the_run_folder_is(tmp_path, signame, phase):
    out = tmp_path / "v"
    steps = "30" if phase == "finished" else "30000"
    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", "view", "--steps", steps, "--out", str(out),
         "--no-plots", "--speed", "max" if phase == "finished" else "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_viewer_env(),
    )  # fmt: skip
    wanted = "summary.json" if phase == "finished" else "steps.csv"
    deadline = time.monotonic() + HANG_S
    while not (out / wanted).exists():
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(getattr(signal, signame))
    o, e = proc.communicate(timeout=HANG_S)
    assert str(out) in o + e, (proc.returncode, o, e)
    if phase == "running":
        assert "--resume" in e and proc.returncode == 130


@pytest.mark.slow
def test_killed_program_viewer_says_where_the_run_folder_is(tmp_path):
    out = tmp_path / "v"
    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", "view", str(NXC / "forever.rxe"), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_viewer_env(),
    )  # fmt: skip
    deadline = time.monotonic() + HANG_S
    while not (out / "trace.csv").exists():
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    o, e = proc.communicate(timeout=HANG_S)
    assert str(out) in o and "SIGTERM" in o + e, (o, e)
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"


# ---------------------------------------------------------------- 10. --version
def test_version_names_nxtsim_and_its_engines():
    import importlib.metadata

    import pymunk

    r = cli("--version", timeout=HANG_S)
    assert r.returncode == 0, r.stderr
    first, second = r.stdout.splitlines()[:2]
    assert first == f"nxtsim {importlib.metadata.version('nxtsim')}"
    for part in (f"python {sys.version.split()[0]}", f"pymunk {pymunk.version}",
                 f"Chipmunk {pymunk.chipmunk_version}", f"numpy {np.__version__}"):  # fmt: skip
        assert part in second, (part, second)


def test_version_and_help_import_nothing_heavy():
    code = (
        "import sys; from nxtsim.cli import main\n"
        "for argv in (['--version'],):\n"
        "    try: main(argv)\n"
        "    except SystemExit: pass\n"
        "heavy = [m for m in ('numba', 'pygame', 'matplotlib', 'scipy') if m in sys.modules]\n"
        "print('HEAVY', heavy)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "HEAVY []" in r.stdout, r.stdout + r.stderr


# ---------------------------------------------------------------- 11. link errors
@pytest.mark.parametrize("spec", ["tcp:127.0.0.1:1", "tcp:localhost:9"])
def test_link_errors_name_the_link_as_the_user_typed_it(spec):
    from nxtsim.errors import LinkError
    from nxtsim.link.serial_brick import connect

    with pytest.raises(LinkError) as exc:
        connect(spec, timeout=1.0)
    assert spec in str(exc.value) and "socket://" not in str(exc.value)


# ---------------------------------------------------------------- 12. calibrate
@pytest.mark.slow
def test_calibrate_accepts_an_interrupted_run(tmp_path):
    out = tmp_path / "run"
    r = cli("run", "--steps", "300", "--out", str(out), "--no-plots", "--seed", "1",
            timeout=HANG_S * 2)  # fmt: skip
    assert r.returncode == 0, r.stderr
    (out / "summary.json").unlink()  # what a killed run leaves
    c = cli("calibrate", str(out), timeout=HANG_S)
    assert c.returncode == 0, c.stderr
    assert "interrupted" in c.stderr and str(out) in c.stderr
    assert "speed" in c.stdout or "[motors]" in c.stdout or c.stdout.strip()
