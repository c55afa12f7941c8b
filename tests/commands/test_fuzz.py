"""Fuzzing the inputs a user controls: every input gets a clean nxtsim error or a run that stays
finite and inside the enclosure; nothing aborts or hangs.

The cases run in one worker process (tests/commands/fuzz_worker.py), so that an abort inside Chipmunk
fails this test, naming the case, instead of killing the test session; a case that takes longer
than CASE_TIMEOUT is a hang. Robot files, run options and arena files are fuzzed here: an arena
case is the TOML of a shipped arena (A, B, C, D) with some of its values mutated (numbers to
nan, inf, huge or negative, lists nested, vertices duplicated or multiplied, keys dropped); the
worker writes it to a file and passes it as ``--arena``.
"""

from __future__ import annotations

import copy
import json
import math
import os
import select
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nxtsim.arena.model import builtin_arena_names
from nxtsim.errors import ArenaError
from nxtsim.files import parse_toml
from nxtsim.robot.spec import FIELD_RANGES, MOTOR_PORT_FIELDS, SENSOR_PORT_FIELDS

CASE_TIMEOUT = 10.0  # s: far longer than any case needs (a few ms of simulated steps)
WORKER = Path(__file__).with_name("fuzz_worker.py")

# ------------------------------------------------------------------ strategies
_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, -0.0, 1e-300, 1e308, -1e308]),
)


def _in_range(name: str):
    r = FIELD_RANGES[name]
    if isinstance(r.low, int) and isinstance(r.high, int):
        return st.integers(int(r.low), int(r.high))
    return st.floats(r.low, r.high)


# mostly values inside the ranges, so that many odd robots reach the physics; the rest is junk
_field_value = {
    name: st.one_of(
        _in_range(name), _in_range(name), _in_range(name),
        _numbers, st.booleans(), st.text(max_size=3),
    )
    for name in FIELD_RANGES
}  # fmt: skip
_port_value = st.one_of(st.integers(-2, 8), st.integers(-(2**40), 2**40), st.floats())
robot_tables = st.dictionaries(
    st.sampled_from(
        sorted(FIELD_RANGES) + list(MOTOR_PORT_FIELDS + SENSOR_PORT_FIELDS) + ["no_such_field"]
    ),  # fmt: skip
    st.just(None),
    max_size=4,
).flatmap(
    lambda keys: st.fixed_dictionaries(
        {
            k: _field_value.get(k, _port_value if k != "no_such_field" else st.integers())
            for k in keys
        }
    )
)


def _number_text():
    return st.one_of(
        st.sampled_from(["nan", "inf", "-inf", "1e308", "-5", "0", "7.2", "9.4", "x", ""]),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(2**70), 2**70).map(str),
    )


@st.composite
def run_argv(draw) -> list[str]:
    argv = [
        draw(st.sampled_from(["wander-1", "wander-2", "wander-3", "bumper_demo", "random_walk"])),
        "--arena",
        draw(st.sampled_from(["A", "B", "C"])),
        "--steps",
        str(draw(st.integers(1, 12))),
    ]
    if draw(st.integers(0, 4)) == 0:
        argv += ["--seed", draw(st.one_of(_number_text(), st.integers(0, 2**32 - 1).map(str)))]
    for option, lo, hi in _OPTIONS:
        pick = draw(st.integers(0, 5))
        if pick == 0:
            argv += [option, draw(_number_text())]
        elif pick == 1:
            argv += [option, repr(draw(st.floats(lo, hi)))]
    return argv


_OPTIONS = [  # option and the range of sensible values
    ("--battery", 4.0, 10.0),
    ("--command-latency-ms", 0.0, 300.0),
    ("--alpha", 0.001, 1.0),
    ("--gamma", 0.0, 0.99),
    ("--epsilon", 0.0, 1.0),
]


def _shipped_arena(name: str) -> dict:
    from importlib import resources

    text = resources.files("nxtsim.arenas").joinpath(f"{name}.toml").read_text(encoding="utf-8")
    return parse_toml(text, name, ArenaError)


_SHIPPED = {name: _shipped_arena(name) for name in builtin_arena_names()}
_odd_numbers = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e12, -1e12, 1e-300, 0, -1]),
    st.floats(-1e6, 1e6),
    st.integers(-(2**63), 2**63 - 1),
)


def _paths(value, path=()):
    """Every path (keys and indices) to a value inside a parsed TOML document."""
    yield path
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, (*path, i))


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _mutated(draw, value):
    """``value`` changed by one of the mutations a fuzzer tries."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return draw(st.one_of(_odd_numbers, st.just(-value), st.just(value * 1e9)))
    if isinstance(value, list) and value:
        how = draw(st.sampled_from(["nest", "duplicate", "multiply", "drop", "empty", "reverse"]))
        if how == "nest":
            return [value] if draw(st.booleans()) else [[v] for v in value]
        if how == "duplicate":
            i = draw(st.integers(0, len(value) - 1))
            return value[: i + 1] + [value[i]] + value[i + 1 :]
        if how == "multiply":  # huge vertex counts: the same outline many times over
            return value * max(2, draw(st.sampled_from([2, 50, 2000, 10000])) // len(value))
        if how == "drop":
            return value[:-1]
        return [] if how == "empty" else value[::-1]
    return draw(st.one_of(st.text(max_size=3), st.booleans(), _odd_numbers, st.just([])))


@st.composite
def arena_texts(draw) -> str:
    """The TOML of a shipped arena with a few of its values mutated or its keys dropped."""
    doc = copy.deepcopy(_SHIPPED[draw(st.sampled_from(sorted(_SHIPPED)))])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent, key = _get(doc, path[:-1]), path[-1]
        if isinstance(parent, dict) and draw(st.integers(0, 4)) == 0:
            del parent[key]  # a key dropped
        else:
            parent[key] = _mutated(draw, parent[key])
    return tomli_w.dumps(doc)


CASES = st.fixed_dictionaries(
    {
        "argv": run_argv(),
        "robot": st.one_of(st.none(), robot_tables),
        "arena": st.one_of(st.none(), st.none(), arena_texts()),
    }
)

# ------------------------------------------------------------------ the worker


class Worker:
    """The worker process; restarted after it dies so that one finding does not hide the rest."""

    def __init__(self):
        env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
        self.proc = subprocess.Popen(
            [sys.executable, str(WORKER)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )

    def ask(self, case: dict | str) -> dict:
        """The worker's answer to ``case`` (a line of text is sent as it is)."""
        try:
            self.proc.stdin.write((case if isinstance(case, str) else json.dumps(case)) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass  # it died already: the read below says so
        ready, _, _ = select.select([self.proc.stdout], [], [], CASE_TIMEOUT)
        if not ready:
            self.proc.kill()
            pytest.fail(f"hang: no answer within {CASE_TIMEOUT} s to {case}")
        line = self.proc.stdout.readline()
        if not line:
            status = self.proc.wait(timeout=5)
            err = self.proc.stderr.read()[-2000:]
            pytest.fail(f"the process died (status {status}) on {case}:\n{err}")
        return json.loads(line)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=10)


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.close()


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
          HealthCheck.too_slow])  # fmt: skip
@given(case=CASES)
def test_every_input_is_a_clean_error_or_a_run_inside_the_enclosure(worker, case):
    answer = worker.ask(case)  # Python's json carries NaN and inf
    assert answer["outcome"] in ("error", "ran"), f"{case}: {answer['type']}: {answer['message']}"
    if answer["outcome"] == "error" and answer["type"] == "usage":
        assert answer["status"] == 2 and "error:" in answer["message"]


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
          HealthCheck.too_slow])  # fmt: skip
@given(arena=arena_texts(), task=st.sampled_from(["wander-1", "bumper_demo", "line_follow"]))
def test_every_arena_file_is_a_clean_error_or_a_run_inside_the_enclosure(worker, arena, task):
    answer = worker.ask({"argv": [task, "--steps", "4"], "robot": None, "arena": arena})
    assert answer["outcome"] in ("error", "ran"), f"{arena}: {answer['type']}: {answer['message']}"


def test_the_worker_reports_a_dead_process_as_a_failure():
    """The harness itself: a process that dies mid-case is reported, not hidden."""
    w = Worker()
    with pytest.raises(pytest.fail.Exception, match="the process died"):
        w.ask("not json")  # the worker dies of it, as it would of an abort
    assert w.proc.returncode != 0


def test_the_worker_takes_arena_files(worker):
    """The hook for the arena cases: an arena text reaches nxtsim's own loader."""
    deep = worker.ask({"argv": ["wander-1", "--steps", "2"], "arena": "a = " + "[" * 1000})
    assert deep["type"] == "ArenaError"
    box = "[enclosure]\nrectangle = [100, 100]\n"
    assert worker.ask({"argv": ["wander-1", "--steps", "2"], "arena": box})["outcome"] == "ran"
