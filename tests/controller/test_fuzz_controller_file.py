"""What a fuzzer found in students' controller files: every bad controller file is a clean nxtsim
error.

Each family is parametrised so that none of its cases can come back: the class constants
(refused when the controller is loaded, naming the constant and what is allowed), the sizes that
would hang or exhaust memory, the values the three methods return, the exceptions (and BaseExceptions) controller
code raises, and Ctrl-C while a controller's method never returns (a real ``nxtsim run`` process).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from helpers import cli

from nxtsim.cli import main
from nxtsim.controller.registry import load_controller
from nxtsim.errors import ControllerError

HEADER = """\
import time
from pathlib import Path

import numpy as np

from nxtsim import OUT_BC, QLearningController

"""

#: the three methods of a controller that works (each may be replaced by a case)
METHODS = {
    "observe_state": "return 1 + int(brick.sensor(2) > 0)",
    "execute_action": "brick.on_fwd(OUT_BC, 50)",
    "obtain_reward": "return 0.5",
}


def controller_source(constants: str = "", **methods: str) -> str:
    """A controller file: a 2-state, 3-action controller with ``constants`` added and ``methods``
    replaced (a method's body, or a whole ``def`` when it starts with ``def``)."""
    body = {**METHODS, **methods}
    lines = [HEADER, "class Fuzzed(QLearningController):", "    N_STATES = 2", "    N_ACTIONS = 3"]
    lines += ["    " + line for line in textwrap.dedent(constants).strip("\n").splitlines()]
    args = {
        "observe_state": "brick",
        "execute_action": "brick, a",
        "obtain_reward": "brick, s, a, sp",
    }
    for name, code in body.items():
        code = textwrap.dedent(code).strip("\n")
        if code.startswith("def "):
            lines += ["    " + line for line in code.splitlines()]
            continue
        lines.append(f"    def {name}(self, {args.get(name, 'brick')}):")
        lines += ["        " + line for line in code.splitlines()]
    return "\n".join(lines) + "\n"


def write_controller(tmp_path: Path, constants: str = "", **methods: str) -> Path:
    path = tmp_path / "fuzzed.py"
    path.write_text(controller_source(constants, **methods), encoding="utf-8")
    return path


def run_cli(capsys, path: Path, out: Path, steps: int = 5) -> tuple[int, str]:
    """``nxtsim run`` in this process; returns its status and what it printed on stderr."""
    status = main(["run", str(path), "--steps", str(steps), "--out", str(out), "--no-plots"])
    return status, capsys.readouterr().err


def assert_one_clean_line(err: str, *fragments: str) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, err)


# ---------------------------------------------------------------- constants, refused on loading

#: a constant (or a few) and the parts of the message that must name what is wrong and allowed
BAD_CONSTANTS = {
    "NAME int": ("NAME = 5", ["NAME", "5", "text"]),
    "NAME path": ("NAME = '../up'", ["NAME", "'../up'", "/"]),
    "DESCRIPTION int": ("DESCRIPTION = 3", ["DESCRIPTION", "text"]),
    "WHEEL_POWERS text": ("WHEEL_POWERS = 'fast'", ["WHEEL_POWERS", "'fast'", "-100..100"]),
    "WHEEL_POWERS power": ("WHEEL_POWERS = {1: (500, 0)}", ["WHEEL_POWERS", "500", "-100..100"]),
    "WHEEL_POWERS action": ("WHEEL_POWERS = {7: (50, 50)}", ["WHEEL_POWERS", "7", "1..3"]),
    "WHEEL_POWERS pair": ("WHEEL_POWERS = {1: 50}", ["WHEEL_POWERS", "(left, right)"]),
    "INITIAL_POLICY text": ("INITIAL_POLICY = 'a1'", ["INITIAL_POLICY", "'a1'", "1..3"]),
    "INITIAL_POLICY range": ("INITIAL_POLICY = 4", ["INITIAL_POLICY", "4", "1..3"]),
    "INITIAL_POLICY length": ("INITIAL_POLICY = (1, 2, 3)", ["INITIAL_POLICY", "one per state"]),
    "EXPECTED_POLICY ints": (
        "EXPECTED_POLICY = (4, 3)",
        ["EXPECTED_POLICY", "set", "make_expected"],
    ),
    "EXPECTED_POLICY actions": (
        "EXPECTED_POLICY = (frozenset({4}), frozenset({1}))",
        ["EXPECTED_POLICY", "4", "1..3"],
    ),
    "EXPECTED_POLICY empty set": (
        "EXPECTED_POLICY = (frozenset(), frozenset({1}))",
        ["EXPECTED_POLICY", "empty"],
    ),
    "EXPECTED_POLICY text": ("EXPECTED_POLICY = 'a4'", ["EXPECTED_POLICY", "'a4'"]),
    "STATE_NAMES text": ("STATE_NAMES = 'ab'", ["STATE_NAMES", "2 names"]),
    "ACTION_NAMES ints": ("ACTION_NAMES = (1, 2, 3)", ["ACTION_NAMES", "text"]),
    "ALPHA text": ("ALPHA = 'x'", ["ALPHA", "0..1"]),
    "GAMMA one": ("GAMMA = 1.0", ["GAMMA", "[0, 1)"]),
    "EPSILON nan": ("EPSILON = float('nan')", ["EPSILON", "0..1"]),
    "LEAST_EXPLORED": ("LEAST_EXPLORED = 2", ["LEAST_EXPLORED", "0..1"]),
    "ALPHA_SCHEDULE": ("ALPHA_SCHEDULE = 'fast'", ["ALPHA_SCHEDULE", "constant"]),
    "N_STEPS float": ("N_STEPS = 2.5", ["N_STEPS", "integer"]),
    "init argument": (
        "def __init__(self, speed):\n    self.speed = speed",
        ["__init__", "speed", "no argument"],
    ),
}

#: sizes that would hang or exhaust memory, refused with the limit and its reason
HUGE = {
    "N_ACTIONS": ("N_ACTIONS = 10**6", ["N_ACTIONS", "1000000", "256", "RAM"]),
    "N_STATES": ("N_STATES = 10**9", ["N_STATES", "1000000000", "256", "RAM"]),
    "table": ("N_STATES = 200\nN_ACTIONS = 100", ["N_STATES x N_ACTIONS", "4096", "64 KB"]),
    "STEP_TIME": ("STEP_TIME = 10**9", ["STEP_TIME", "1000000000", "60000"]),
    "PROGRAM_TIME_MS": ("PROGRAM_TIME_MS = 10**9", ["PROGRAM_TIME_MS", "60000"]),
}


@pytest.mark.parametrize("case", sorted(BAD_CONSTANTS) + [f"huge {k}" for k in sorted(HUGE)])
def test_a_bad_constant_is_refused_when_the_controller_is_loaded(tmp_path, capsys, case):
    constants, fragments = HUGE[case[5:]] if case.startswith("huge ") else BAD_CONSTANTS[case]
    path = write_controller(tmp_path, constants)
    start = time.perf_counter()
    with pytest.raises(ControllerError) as info:
        load_controller(path)
    assert time.perf_counter() - start < 2
    for fragment in [str(path), *fragments]:
        assert fragment in str(info.value), (fragment, str(info.value))
    status, err = run_cli(capsys, path, tmp_path / "run")
    assert status == 2
    assert_one_clean_line(err, str(path), fragments[0])
    assert not (tmp_path / "run").exists()  # refused before anything is written


GOOD_CONSTANTS = {
    "powers": "WHEEL_POWERS = {1: (0, 0), 2: (-80, 80.0), 3: (100, -100)}",
    "policy per state": "INITIAL_POLICY = [3, np.int64(2)]",
    "expected sets": "EXPECTED_POLICY = [{1, 2}, frozenset({3})]",
    "largest table": "N_STATES = 16\nN_ACTIONS = 256",
}


@pytest.mark.parametrize("case", sorted(GOOD_CONSTANTS))
def test_the_allowed_forms_of_the_constants_load(tmp_path, case):
    path = write_controller(tmp_path, GOOD_CONSTANTS[case])
    assert load_controller(path).__name__ == "Fuzzed"


# ------------------------------------------------------------------ what the methods return

BAD_RETURNS = {
    "reward text": ({"obtain_reward": "return '1.5'"}, "obtain_reward", ["'1.5'", "str", "float"]),
    "reward bool": ({"obtain_reward": "return True"}, "obtain_reward", ["bool", "int or float"]),
    "reward nan": ({"obtain_reward": "return float('nan')"}, "obtain_reward", ["nan", "finite"]),
    "reward array": (
        {"obtain_reward": "return np.array([1.0])"},
        "obtain_reward",
        ["ndarray", "int or float"],
    ),
    "reward numpy text": (
        {"obtain_reward": "return np.str_('2')"},
        "obtain_reward",
        ["str", "int or float"],
    ),
    "state array": (
        {"observe_state": "return np.array([1])"},
        "observe_state",
        ["ndarray", "1..2"],
    ),
    "state 0-d array": ({"observe_state": "return np.array(1)"}, "observe_state", ["ndarray"]),
    "state float": ({"observe_state": "return 1.0"}, "observe_state", ["float", "1..2"]),
    "state range": ({"observe_state": "return 3"}, "observe_state", ["3", "1..2"]),
    "state numpy range": ({"observe_state": "return np.int8(-1)"}, "observe_state", ["-1", "1..2"]),
}


@pytest.mark.parametrize("case", sorted(BAD_RETURNS))
def test_a_bad_return_value_is_a_clean_error(tmp_path, capsys, case):
    methods, method, fragments = BAD_RETURNS[case]
    path = write_controller(tmp_path, **methods)
    status, err = run_cli(capsys, path, tmp_path / "run")
    assert status == 2
    assert_one_clean_line(err, str(path), f"Fuzzed.{method}()", *fragments)


GOOD_RETURNS = {
    "numpy int state": {"observe_state": "return np.int64(2)"},
    "numpy float reward": {"obtain_reward": "return np.float32(0.25)"},
    "numpy int reward": {"obtain_reward": "return np.int16(-1)"},
    "int reward": {"obtain_reward": "return -1"},
}


@pytest.mark.parametrize("case", sorted(GOOD_RETURNS))
def test_numbers_of_numpy_kinds_are_accepted(tmp_path, capsys, case):
    path = write_controller(tmp_path, **GOOD_RETURNS[case])
    status, err = run_cli(capsys, path, tmp_path / "run")
    assert status == 0, err
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "complete"


# ---------------------------------------------------------- what controller code raises, at step 3

RAISE_AT_STEP_3 = "self.n = getattr(self, 'n', 0) + 1\nif self.n >= 3:\n    {raise_}\n"

RAISED = {
    "sys.exit(0)": ("import sys; sys.exit(0)", "SystemExit"),
    "SystemExit(3)": ("raise SystemExit(3)", "SystemExit"),
    "BaseException": ("raise BaseException('odd')", "BaseException"),
    "GeneratorExit": ("raise GeneratorExit", "GeneratorExit"),
    "bad __str__": (
        "class Odd(Exception):\n        def __str__(self):\n            raise ValueError\n    raise Odd",
        "Odd",
    ),
    "bad __str__ BaseException": (
        "class Odder(BaseException):\n        def __str__(self):\n"
        "            raise ValueError\n    raise Odder",
        "Odder",
    ),
    "brick.wait = None": ("brick.wait = None", "wait"),
}

RETURN_LINE = {"observe_state": "return 1", "execute_action": "pass", "obtain_reward": "return 0.0"}


@pytest.mark.parametrize("method", sorted(RETURN_LINE))
@pytest.mark.parametrize("case", sorted(RAISED))
def test_what_a_controller_raises_stops_the_run_with_its_checkpoint(tmp_path, capsys, case, method):
    raise_, shown = RAISED[case]
    body = RAISE_AT_STEP_3.format(raise_=raise_) + RETURN_LINE[method]
    path = write_controller(tmp_path, **{method: body})
    out = tmp_path / "run"
    status, err = run_cli(capsys, path, out, steps=10)
    assert status == 2
    assert_one_clean_line(err, str(path), f"Fuzzed.{method}()", shown, f"--resume {out}")
    ck = json.loads((out / "checkpoint.json").read_text())
    rows = (out / "steps.csv").read_text().splitlines()[1:]
    assert ck["status"] != "complete" and len(rows) == ck["step"] < 10


LIFECYCLE = {
    "setup": "def setup(self, brick):\n    raise SystemExit(0)",
    "finish": "def finish(self, brick):\n    raise RuntimeError('no more')",
    "finish exits": "def finish(self, brick):\n    raise SystemExit",
    "__init__ raises": "def __init__(self):\n    raise KeyError('x')",
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(LIFECYCLE))
def test_setup_finish_and_init_errors_are_reported_and_the_run_is_not_complete(
    tmp_path, capsys, case
):
    method = case.split()[0]
    path = write_controller(tmp_path, **{method: LIFECYCLE[case]})
    out = tmp_path / "run"
    status, err = run_cli(capsys, path, out, steps=4)
    assert status == 2
    assert_one_clean_line(err, str(path), f"Fuzzed.{method}()")
    summary = out / "summary.json"
    assert not summary.exists() or json.loads(summary.read_text())["status"] != "complete"
    if method == "finish":  # all steps ran; a resume after the fix finishes the run
        assert "--resume" in err
        path.write_text(
            controller_source(), encoding="utf-8"
        )  # a new process imports the fixed file
        done = cli("run", "--resume", str(out), "--no-plots", timeout=120)
        assert done.returncode == 0, done.stderr
        assert json.loads(summary.read_text())["status"] == "complete"


def test_a_controller_file_that_exits_while_loading_is_a_clean_error(tmp_path, capsys):
    path = tmp_path / "fuzzed.py"
    path.write_text("import sys\nsys.exit(0)\n")
    status, err = run_cli(capsys, path, tmp_path / "run")
    assert status == 2
    assert_one_clean_line(err, str(path), "line 2", "SystemExit")


# ------------------------------------------------------------------------- Ctrl-C, SIGTERM

#: a method's body that blocks from step 3 on, after writing a marker file beside the controller
BLOCK = "if getattr(self, 'n', 0) >= 2:\n    Path(__file__).with_suffix('.blocked').touch()\n    {block}\nself.n = getattr(self, 'n', 0) + 1\n"

BLOCKS = {
    "sleep": "time.sleep(1000)",
    "busy loop": "while True: pass",
    "brick loop": "while True: brick.wait(1)",
    "sensor loop": "while True: brick.sensor(2)",
}


def _start(path: Path, out: Path, steps: int = 100000) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "nxtsim", "run", str(path), "--steps", str(steps)]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    return subprocess.Popen(
        [*cmd, "--out", str(out), "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _wait_for(proc: subprocess.Popen, ready, timeout: float = 120) -> None:
    deadline = time.time() + timeout
    while not ready():
        assert proc.poll() is None, proc.communicate()
        assert time.time() < deadline, "the run did not start"
        time.sleep(0.05)


def _stopped_within(proc: subprocess.Popen, seconds: float) -> str:
    start = time.time()
    try:
        _, err = proc.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"the run did not stop within {seconds} s")
    assert time.time() - start < seconds
    return err


@pytest.mark.slow
def test_ctrl_c_stops_a_running_controller_and_resume_continues(tmp_path):
    path = write_controller(tmp_path)
    out = tmp_path / "run"
    proc = _start(path, out, steps=50000)
    steps = out / "steps.csv"
    _wait_for(proc, lambda: steps.exists() and steps.stat().st_size > 5000)
    os.kill(proc.pid, signal.SIGINT)
    err = _stopped_within(proc, 10)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and f"nxtsim run --resume {out}" in err
    ck = json.loads((out / "checkpoint.json").read_text())
    assert 0 < ck["step"] < 50000 and len(steps.read_text().splitlines()) == ck["step"] + 1


@pytest.mark.slow
@pytest.mark.parametrize(
    "method,block,signame",
    [
        ("execute_action", "sleep", "SIGINT"),
        ("observe_state", "busy loop", "SIGINT"),
        ("obtain_reward", "brick loop", "SIGINT"),
        ("execute_action", "sensor loop", "SIGINT"),
        ("observe_state", "sleep", "SIGTERM"),
    ],
)
def test_one_signal_stops_a_controller_that_never_returns(tmp_path, method, block, signame):
    body = BLOCK.format(block=BLOCKS[block]) + RETURN_LINE[method]
    path = write_controller(tmp_path, **{method: body})
    out = tmp_path / "run"
    proc = _start(path, out)
    _wait_for(proc, path.with_suffix(".blocked").exists)
    time.sleep(0.2)  # well inside the block
    os.kill(proc.pid, getattr(signal, signame))
    err = _stopped_within(proc, 5)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and f"nxtsim run --resume {out}" in err, err
    ck = json.loads((out / "checkpoint.json").read_text())
    assert ck["step"] in (1, 2) and ck["status"] == "interrupted"  # the step before the block
    assert f"stopped at step {ck['step']}" in err, err
    assert len((out / "steps.csv").read_text().splitlines()) == ck["step"] + 1


@pytest.mark.slow
def test_a_second_ctrl_c_ends_the_process_at_once(tmp_path):
    """A controller that swallows the first Ctrl-C's KeyboardInterrupt still ends on the second."""
    swallow = (
        "if getattr(self, 'n', 0) >= 2:\n"
        "    Path(__file__).with_suffix('.blocked').touch()\n"
        "    while True:\n"
        "        try:\n"
        "            time.sleep(1000)\n"
        "        except KeyboardInterrupt:\n"
        "            Path(__file__).with_suffix('.swallowed').touch()\n"
        "self.n = getattr(self, 'n', 0) + 1\n"
    )
    path = write_controller(tmp_path, execute_action=swallow)
    proc = _start(path, tmp_path / "run")
    _wait_for(proc, path.with_suffix(".blocked").exists)
    time.sleep(0.2)
    os.kill(proc.pid, signal.SIGINT)
    _wait_for(proc, path.with_suffix(".swallowed").exists, timeout=5)
    time.sleep(0.2)
    assert proc.poll() is None  # the controller swallowed it
    os.kill(proc.pid, signal.SIGINT)
    err = _stopped_within(proc, 3)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "second" in err, err
