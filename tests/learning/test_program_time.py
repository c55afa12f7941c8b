"""The NXC loop's own time: a step lasts STEP_TIME plus the task's PROGRAM_TIME_MS of brick time,
plus the brick time of the sonar reads the step made (RobotSpec.sonar_read_ms each)."""

import csv

import pytest

from nxtsim.controller.registry import load_controller
from nxtsim.controller.template import QLearningController
from nxtsim.robot.spec import RobotSpec
from nxtsim.runner.run import RunOptions, run_controller

#: the states whose observation read the sonar (wander-2 reads it only with no bumper pressed)
SONAR_READ = {"wander-1": set(), "wander-2": {"s1", "s5"}, "wander-3": None}  # None: every step


def test_the_template_defaults_to_no_program_time():
    assert QLearningController.PROGRAM_TIME_MS == 0


@pytest.mark.parametrize("task", ["wander-1", "wander-2", "wander-3"])
def test_a_step_lasts_step_time_plus_program_time_plus_its_reads(task, tmp_path):
    cls = load_controller(task)
    assert 5 <= cls.PROGRAM_TIME_MS <= 20  # display, tone and update: the sonar is charged per read
    read_ms = RobotSpec().sonar_read_ms
    assert 15 <= read_ms <= 30  # NXC's SensorUS alone costs 15-30 ms of brick time
    run_controller(RunOptions(controller=task, steps=40, seed=1, out=str(tmp_path)), plots=False)
    with open(tmp_path / "steps.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    reads = SONAR_READ[task]
    want = [
        cls.STEP_TIME + cls.PROGRAM_TIME_MS + (read_ms if reads is None or r["sp"] in reads else 0)
        for r in rows[1:]
    ]
    got = [int(b["time_ms"]) - int(a["time_ms"]) for a, b in zip(rows, rows[1:], strict=False)]
    assert got == want
    if task == "wander-2":  # both kinds of step happened: in contact (no read) and out of it
        assert len(set(got)) == 2


def test_a_slower_sonar_read_lengthens_only_the_steps_that_read_it(tmp_path):
    times = {}
    for ms in (15, 30):
        out = tmp_path / str(ms)
        opts = RunOptions(controller="wander-3", steps=5, seed=0, out=str(out),
                          robot={"sonar_read_ms": ms})  # fmt: skip
        run_controller(opts, plots=False)
        with open(out / "steps.csv", newline="") as f:
            times[ms] = [int(r["time_ms"]) for r in csv.DictReader(f)]
    assert times[30][-1] - times[15][-1] == 5 * 15
