"""Robot files of any values inside the documented ranges run, or are refused cleanly: none ends
the process by a signal (the compiled tick loop that once read out of bounds on such files is
gone; this family keeps it from coming back, whatever replaces it)."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nxtsim.robot.spec import FIELD_RANGES

pytestmark = pytest.mark.slow  # each example is a whole nxtsim process


def _run(tmp_path, text: str) -> subprocess.CompletedProcess:
    robot = tmp_path / "r.toml"
    robot.write_text(text, encoding="utf-8")
    return subprocess.run(
        [sys.executable, "-m", "nxtsim", "run", "wander-2", "--robot", str(robot), "--steps",
         "60", "--no-plots", "--out", str(tmp_path / "run")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def _assert_clean(done: subprocess.CompletedProcess) -> None:
    assert done.returncode >= 0, f"killed by {signal.Signals(-done.returncode).name}"
    assert "Traceback" not in done.stderr, done.stderr[-2000:]
    if done.returncode != 0:
        assert done.stderr.strip().startswith("error:"), done.stderr[-2000:]


def test_a_motor_tick_near_the_step_runs(tmp_path):
    """The value that crashed the interpreter: a motor tick of 249.751 ms."""
    done = _run(tmp_path, "motor_tick_ms = 249.751\n")
    _assert_clean(done)
    assert done.returncode == 0, done.stderr


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(values=st.dictionaries(st.sampled_from(sorted(FIELD_RANGES)), st.floats(0, 1), min_size=3,
                              max_size=8))  # fmt: skip
def test_random_fields_inside_their_ranges_run_or_are_refused(tmp_path_factory, values):
    tmp_path = tmp_path_factory.mktemp("robot")
    lines = []
    for name, share in sorted(values.items()):
        low, high, _ = FIELD_RANGES[name]
        lines.append(f"{name} = {low + share * (high - low)!r}")
    _assert_clean(_run(tmp_path, "\n".join(lines) + "\n"))


def test_an_arena_at_the_documented_maximum_costs_what_a_small_one_does(tmp_path):
    """A 10,000 x 10,000 cm enclosure (the largest coordinates an arena file may hold): the world
    keeps no grid that grows with the enclosure, so two steps take a moment and little memory
    (this took 8.8 GB and 36 s with the free-space clearance grid)."""
    arena = tmp_path / "big.toml"
    arena.write_text(
        'name = "big"\n[enclosure]\nrectangle = [10000.0, 10000.0]\n'
        "[start]\nx = 5000.0\ny = 5000.0\nheading = 0.0\n",
        encoding="utf-8",
    )
    code = (
        "import resource, sys, time\n"
        "from nxtsim.cli import main\n"
        "t = time.perf_counter()\n"
        f"rc = main(['run', '--arena', {str(arena)!r}, '--steps', '2', '--no-plots', "
        f"'--out', {str(tmp_path / 'run')!r}])\n"
        "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
        "sys.exit(rc)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    seconds, max_rss_kb = done.stdout.split()[-2:]
    assert float(seconds) < 10.0
    assert int(max_rss_kb) < 1_000_000  # under 1 GB (a plain run uses about 100 MB)


def test_buttons_in_one_place_are_refused_by_name(tmp_path):
    """``bumper_overlap_cm = 0`` put both buttons at the middle: the lever divided by zero."""
    done = _run(tmp_path, "bumper_overlap_cm = 0\n")
    _assert_clean(done)
    assert done.returncode != 0 and "bumper_overlap_cm" in done.stderr
