"""A brick program's trace.csv is bounded by default, and the run's memory does not grow with
its length, the trajectory plot included (issue 18, item 3)."""

import csv
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import nxtsim
from nxtsim.runner.vm_run import BrickInputs, run_program
from nxtsim.runner.vm_trace import MAX_ROWS_PER_S, SAMPLE_MS, ProgramTrace, read_path

NXC = Path(__file__).resolve().parents[1] / "nxc"
LOOP = NXC / "onfwd_loop.rxe"  # while (true) OnFwd(OUT_BC, 75);


@pytest.fixture(scope="module", autouse=True)
def _first_world():
    """The process's first world runs the physics self-test (~0.8 s): in setup, not in a test."""
    nxtsim.Simulation(arena="A", seed=0)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _tight_loop(tmp_path, seconds: float, commands: int):
    r = run_program(LOOP, out=tmp_path, time_limit_s=seconds, plots=False)
    t = r.summary["trace"]
    assert r.summary["motor_commands"] > commands  # a tight loop: ~12 commands a ms
    assert t["events"] == r.summary["motor_commands"] + 2  # + the two coasts at the end
    rows = _rows(tmp_path / "trace.csv")
    assert len(rows) == t["rows"] <= 4  # fwd B, fwd C, and the two coasts
    assert [(x["port"], x["what"]) for x in rows[:2]] == [("B", "fwd"), ("C", "fwd")]
    assert t["coalesced"] == t["events"] - t["rows"] and t["bound_rows_per_s"] == 201
    assert (tmp_path / "trace.csv").stat().st_size < 1000


def test_a_tight_onfwd_loop_writes_a_few_rows_not_one_per_command(tmp_path):
    _tight_loop(tmp_path, 0.3, 3000)


@pytest.mark.slow
def test_20_s_of_a_tight_onfwd_loop_stay_a_few_rows(tmp_path):
    """The issue's case: 796,800 rows (40 MB) in 20 s of brick time before; the bound is
    MAX_ROWS_PER_S + 1 = 201 rows per brick second, and this program needs 4 rows in all."""
    _tight_loop(tmp_path, 20, 200_000)


def test_full_trace_writes_every_access(tmp_path):
    r = run_program(LOOP, out=tmp_path, time_limit_s=0.05, plots=False,
                    inputs=BrickInputs(trace="full"))  # fmt: skip
    t = r.summary["trace"]
    assert t["mode"] == "full" and t["rows"] == t["events"] == len(_rows(tmp_path / "trace.csv"))
    assert t["rows"] > 1000


class _Pose:
    """A stand-in for the Simulation the trace reads the pose and battery from."""

    class brick:  # noqa: N801
        @staticmethod
        def battery_level():
            return 9000

    @staticmethod
    def robot_pose():
        return (1.0, 2.0, 3.0)


def test_readings_are_sampled_commands_are_not_and_each_second_is_capped(tmp_path):
    trace = ProgramTrace(tmp_path / "t.csv", _Pose())
    for ms in range(1000):  # an encoder read every ms, its value changing each time
        trace(ms, "encoder", 1, "tacho", ms)
    for k in range(600):  # commands of changing power in the next second, 600 of them
        trace(1000 + k, "motor", 2, "fwd", k + 1)
    trace(2500, "motor", 2, "off", 0)
    trace.close()
    rows = _rows(tmp_path / "t.csv")
    encoder = [int(x["time_ms"]) for x in rows if x["kind"] == "encoder"]
    assert encoder == list(range(0, 1000, SAMPLE_MS))  # one read per 50 ms written
    motor = [x for x in rows if x["kind"] == "motor"]
    assert len(motor) == MAX_ROWS_PER_S + 1  # the second's cap, then the off at 2.5 s
    dropped = [x for x in rows if x["kind"] == "trace"]
    assert [(x["time_ms"], x["value"]) for x in dropped] == [("2500", str(600 - MAX_ROWS_PER_S))]
    assert trace.counts()["dropped"] == 600 - MAX_ROWS_PER_S


def test_the_path_is_read_back_in_bounded_memory(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("time_ms,x_cm,y_cm\n" + "".join(f"{i},{i}.0,1.0\n" for i in range(10_001)))
    xy = read_path(path, max_points=1000)
    assert 500 <= len(xy) <= 1000
    steps = {round(b[0] - a[0]) for a, b in zip(xy, xy[1:], strict=False)}
    assert len(steps) == 1  # evenly spaced over the whole file
    assert xy[0] == (0.0, 1.0) and xy[-1][0] > 9000


#: the child's own peak: VmHWM, the high-water mark of this process image (getrusage's ru_maxrss
#: would not do: Linux carries it across exec, so a child of a big pytest process reports the
#: parent's size at the fork)
PEAK_RSS = textwrap.dedent("""
    import sys
    from nxtsim.runner.vm_run import BrickInputs, run_program
    r = run_program(sys.argv[1], out=sys.argv[2], time_limit_s=float(sys.argv[3]), plots=True)
    with open("/proc/self/status") as status:
        hwm_kb = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))
    print(hwm_kb, r.summary["trace"]["rows"])
""")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="VmHWM is Linux's")
def test_peak_memory_does_not_grow_with_the_length_of_the_run(tmp_path):
    """10 s and 40 s of a tight OnFwd loop, with the plots, each in a fresh process."""
    peak_kb, rows = {}, {}
    for seconds in (10, 40):
        proc = subprocess.run([sys.executable, "-c", PEAK_RSS, str(LOOP),
                               str(tmp_path / str(seconds)), str(seconds)],
                              capture_output=True, text=True, timeout=600)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        peak_kb[seconds], rows[seconds] = (int(v) for v in proc.stdout.split())
        assert (tmp_path / str(seconds) / "trajectory.png").is_file()
    assert rows[10] == rows[40] <= 4
    assert peak_kb[40] - peak_kb[10] < 8 * 1024, peak_kb  # under 8 MB more for 4x the run
    assert peak_kb[40] < 400 * 1024, peak_kb
