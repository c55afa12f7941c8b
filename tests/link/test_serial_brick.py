"""SerialBrick -> a real pseudo-terminal (or loopback TCP) -> the emulated brick -> a real Simulation.

Every fault the emulator injects: the run survives, or stops with a clear LinkError. Every read
has a timeout; every server thread is stopped; nothing here can hang.
"""

from __future__ import annotations

import json
import math
import os
import time

import pytest

import nxtsim
from nxtsim import OUT_B, OUT_BC, OUT_C, S2, S3, S4
from nxtsim.errors import LinkError, PortError, RunError
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer, parse_fault
from nxtsim.link.serial_brick import SerialBrick, connect, parse_brick_spec
from nxtsim.robot.brick import US_NO_ECHO

SCALE = 20.0  # the emulated brick runs 20 x real time, SerialBrick paces to match


class Served:
    """A Simulation behind an emulated brick, served until ``close``."""

    def __init__(
        self,
        *faults: str,
        pty: bool = True,
        latency_ms: float = 0.0,
        seed: int = 0,
        time_scale: float = SCALE,
    ) -> None:
        self.sim = nxtsim.Simulation(arena="A", seed=seed)
        self.sim.place_robot(35.0, 35.0, 90.0)
        self.nxt = EmulatedNxt(
            self.sim, time_scale=time_scale, faults=[parse_fault(f) for f in faults]
        )
        self.server = EmulatorServer(self.nxt, pty=pty, latency_ms=latency_ms).start()
        self.warnings: list[str] = []

    def brick(self, **kw) -> SerialBrick:
        kw.setdefault("timeout", 0.3)
        kw.setdefault("time_scale", SCALE)
        return SerialBrick(self.server.url, warn=self.warnings.append, **kw)

    def pose(self) -> tuple[float, float, float]:
        with self.nxt.lock:
            return self.sim.robot_pose()

    def place(self, x: float, y: float, heading: float) -> None:
        """Move the robot, under the lock the emulator's thread steps the simulation with."""
        with self.nxt.lock:
            self.sim.place_robot(x, y, heading)

    def close(self) -> None:
        self.server.stop()
        assert not self.server.alive
        assert self.server.error is None, self.server.error


@pytest.fixture
def served():
    made: list[Served] = []

    def make(*faults: str, **kw) -> Served:
        s = Served(*faults, **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def wander(brick: SerialBrick, steps: int, sonar: bool = True) -> list[tuple[int, int, int, int]]:
    """A reflex controller, one step per 250 ms: back off a bumper, else forward."""
    seen = []
    for _ in range(steps):
        left, right = brick.sensor(S3), brick.sensor(S2)
        d = brick.sensor_us(S4) if sonar else 0
        turned = brick.motor_rotation_count(OUT_B)
        brick.reset_rotation_count(OUT_BC)
        assert left in (0, 1) and right in (0, 1) and 0 <= d <= 255
        seen.append((left, right, d, turned))
        if left or right:
            brick.on_rev(OUT_C if right else OUT_B, 60)
            brick.on_fwd(OUT_B if right else OUT_C, 20)
        else:
            brick.on_fwd(OUT_BC, 60)
        brick.wait(250)
    return seen


def test_brick_api_drives_the_simulated_robot(served) -> None:
    s = served()
    # start 45 cm from the north wall (the back of the chassis 3 cm off the south wall): even if
    # a loaded machine lets the emulated brick run on well past the 1 s asked for, the robot is
    # still on the open floor when the encoders are read
    s.place(35.0, 15.0, 90.0)
    with s.brick() as b:
        assert 8500 <= b.battery_level() <= 9600
        assert b.sleep_limit_ms == 600_000
        x0, y0, _ = s.pose()
        d0 = b.sensor_us(S4)
        b.on_fwd(OUT_BC, 80)
        for _ in range(4):
            b.wait(250)
        left, right = b.motor_rotation_count(OUT_C), b.motor_rotation_count(OUT_B)
        x1, y1, h1 = s.pose()
        assert y1 - y0 > 10 and abs(x1 - x0) < 3  # 1 s at power 80 drives north
        # the encoders agree with the distance (sampled at the step's start, as the robot moves)
        cm = (left + right) / 2 / 360 * math.pi * s.sim.spec.wheel_diameter_cm
        assert abs(cm - (y1 - y0)) < 6
        d1 = b.sensor_us(S4)
        if d1 == US_NO_ECHO:  # seed 0's 4th sonar sample is a modelled dropout (sonar_dropout),
            b.wait(60)  # which a loaded machine's pacing can make this read return: the next one
            d1 = b.sensor_us(S4)
        assert d1 < d0 - 8
        b.reset_rotation_count(OUT_BC)
        assert b.motor_rotation_count(OUT_B) == 0 == b.motor_rotation_count(OUT_C)
        for _ in range(8):
            b.wait(250)
        for _ in range(8):
            if b.sensor(S3) or b.sensor(S2):
                break
            b.wait(250)
        assert b.sensor(S3) == 1 or b.sensor(S2) == 1  # reached the north wall (y = 70)
        assert b.motor_rotation_count(OUT_B) > 0
        with pytest.raises(PortError, match="no touch sensor on S4"):
            b.sensor(S4)
        with pytest.raises(PortError, match="single port"):
            b.motor_rotation_count(OUT_BC)
        with pytest.raises(PortError, match="-100..100"):
            b.on_fwd(OUT_B, 101)
    # close() braked the motors: the robot stays where it is
    p1 = s.pose()
    time.sleep(0.1)
    p2 = s.pose()
    assert math.hypot(p2[0] - p1[0], p2[1] - p1[1]) < 0.2
    assert s.nxt.outputs[OUT_B].power == 0 and s.nxt.outputs[OUT_B].mode & 0x02


def test_steps_are_paced_by_deadline_and_counted(served) -> None:
    s = served()
    with s.brick() as b:
        wander(b, 2)
        t = time.monotonic()
        wander(b, 24)
        wall = time.monotonic() - t
        st = b.stats()
    step = 0.25 / SCALE
    assert 24 * step * 0.9 <= wall <= 24 * step + 0.25  # commands' latency is inside the step
    assert st["steps"] == 26 and st["step_budget_ms"] == pytest.approx(12.5)
    # read-ahead: touch x2, tacho x2, LSREAD in one burst; motors only when they change
    assert st["round_trips_per_step"]["mean"] <= 1.3
    assert 4 <= st["replies_per_step"]["mean"] <= 6
    assert st["commands_per_step"]["max"] <= 10
    assert st["timeouts"] == st["retries"] == st["i2c_failures"] == 0
    json.dumps(st)  # the run loop writes it as JSON


@pytest.mark.slow
def test_slow_link_warns_that_commands_exceed_the_step(served) -> None:
    s = served(latency_ms=30.0, time_scale=1.0)
    with s.brick(time_scale=1.0, prefetch=False, timeout=1.0) as b:
        b.sensor(S3), b.sensor(S2), b.motor_rotation_count(OUT_B), b.motor_rotation_count(OUT_C)
        b.wait(100)  # 4 round trips of ~60 ms cannot fit in 100 ms
        assert b.stats()["slow_steps"] == 1
    assert any("more than the 100 ms step" in w for w in s.warnings)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fault", "counter"),
    [
        ("drop:9", "retries"),
        ("delay:25:400", "stale_replies"),
        ("split:5", None),
        ("corrupt:6", "bad_replies"),
        ("i2c-pending:3", "i2c_retries"),
        ("i2c-busy:3", "i2c_retries"),
    ],
)
def test_the_run_survives_each_fault(served, fault: str, counter: str | None) -> None:
    s = served(fault)
    with s.brick() as b:
        seen = wander(b, 30)
        st = b.stats()
    assert len(seen) == 30
    assert any(d < 255 for _, _, d, _ in seen)
    if counter:
        assert st[counter] > 0, st
    assert st["i2c_failures"] == 0
    # it drove: 30 steps of 250 ms, mostly at power 60 (~400 deg/s)
    assert sum(abs(t) for *_, t in seen) > 1500


def test_low_battery_is_reported_and_survived(served) -> None:
    s = served("low-battery:6600")
    with s.brick() as b:
        assert 6400 <= b.battery_level() <= 6800
        wander(b, 5)
    assert any("6" in w and "mV" in w and "batteries" in w for w in s.warnings)


def test_disconnect_raises_a_link_error_naming_the_device(served) -> None:
    s = served("disconnect:40")
    with s.brick() as b:
        with pytest.raises(LinkError) as info:
            wander(b, 100)
    msg = str(info.value)
    assert s.server.device in msg and "switched on" in msg
    assert "rfcomm" not in msg  # Bluetooth help is the command line's (and the docs'), not here


def test_tcp_link_and_connect_spec(served) -> None:
    s = served(pty=False)
    host, port = s.server.tcp_address
    assert host == "127.0.0.1"
    with connect(f"tcp:{host}:{port}", time_scale=SCALE, timeout=0.3) as b:
        assert b.port_url == f"socket://127.0.0.1:{port}"
        wander(b, 5)
        assert b.stats()["steps"] == 5


def test_tcp_disconnect_then_reconnect(served) -> None:
    s = served("disconnect:30", pty=False)
    with pytest.raises(LinkError, match="lost the link"):
        with s.brick() as b:
            wander(b, 50)
    with s.brick() as b:  # the server takes the next client, as a re-paired brick would
        wander(b, 3)


def test_no_brick_on_the_line_is_a_clear_error() -> None:
    master, slave = os.openpty()  # a line nobody answers on
    try:
        t = time.monotonic()
        with pytest.raises(LinkError, match="no answer from a brick on /dev/pts/"):
            SerialBrick(os.ttyname(slave), timeout=0.2, retries=1)
        assert time.monotonic() - t < 3
    finally:
        os.close(master)
        os.close(slave)
    with pytest.raises(LinkError, match="cannot open the brick's link /nonexistent/rfcomm9"):
        SerialBrick("/nonexistent/rfcomm9")


def test_brick_spec_forms() -> None:
    assert parse_brick_spec("serial:/dev/rfcomm0") == "/dev/rfcomm0"
    assert parse_brick_spec("serial:COM3") == "COM3"
    assert parse_brick_spec("tcp:127.0.0.1:5000") == "socket://127.0.0.1:5000"
    for bad in ("usb:", "tcp:localhost", "serial:", "/dev/rfcomm0", "tcp:host:99999"):
        with pytest.raises(
            RunError, match="usb or usb:SERIAL .* serial:DEVICE .* or tcp:HOST:PORT"
        ):
            parse_brick_spec(bad)


def test_bad_fault_spec_is_a_clear_error() -> None:
    with pytest.raises(RunError, match="unknown fault"):
        parse_fault("flood")
    assert parse_fault("delay:3").value == 2500.0


@pytest.mark.slow
def test_link_loss_mid_run_checkpoints_and_resume_continues(served, tmp_path) -> None:
    from nxtsim.runner.run import RunOptions, run_controller

    s = served("disconnect:500", pty=False)  # about 100 steps in, once
    host, port = s.server.tcp_address
    out = tmp_path / "real-run"
    opts = RunOptions(
        controller="wander-1",
        steps=240,
        seed=1,
        out=str(out),
        brick=f"tcp:{host}:{port}",
        time_scale=SCALE,
        checkpoint_every=50,
    )
    first = run_controller(opts, plots=False)
    assert first.status == "link-lost"
    assert (
        f"tcp:{host}:{port}" in first.message
        and "socket://" not in first.message
        and "--resume" in first.message
    )
    ck = json.loads((out / "checkpoint.json").read_text())
    rows = (out / "steps.csv").read_text().splitlines()[1:]
    assert 50 < ck["step"] < 240 and ck["step"] == first.summary["steps"] == len(rows)

    second = run_controller(
        resume=out, plots=False
    )  # the same --brick, as `nxtsim run --resume DIR`
    assert second.status == "complete" and second.summary["steps"] == 240
    rows = (out / "steps.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, 241))  # no step lost or doubled
    link = json.loads((out / "timing.json").read_text())["link"]
    assert link["steps"] == 240 - ck["step"] and link["round_trips_per_step"]["mean"] < 1.5


def _step_figures(path) -> dict[str, float]:
    import csv

    with open(path, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    s1a4 = [float(r["reward"]) for r in rows if r["s"] == "s1" and r["a"] == "a4"]
    return {
        "steps": len(rows),
        "mean_reward": sum(float(r["reward"]) for r in rows) / len(rows),
        "in_s1": sum(r["s"] == "s1" for r in rows) / len(rows),
        "forward_ok": sum(v == 1 for v in s1a4) / len(s1a4),
    }


def _serial_run(served, tmp_path, controller: str, steps: int, seed: int, name: str):
    from nxtsim.runner.run import RunOptions, run_controller

    s = served(seed=seed)
    s.place(*nxtsim.Simulation(arena="A", seed=seed).robot_pose())  # the default start
    return run_controller(
        RunOptions(
            controller=controller,
            steps=steps,
            seed=seed,
            out=str(tmp_path / name),
            brick=f"serial:{s.server.device}",
            time_scale=SCALE,
        ),
        plots=False,
    )


@pytest.mark.slow
def test_over_serial_the_robot_sees_the_world_the_simulation_shows(served, tmp_path) -> None:
    """Random actions (the off-line model's data collection) on the Simulation and over
    SerialBrick -> pty -> emulated brick at 20 x: the world they meet (rewards, time free of
    contact, forward success) agrees within the noise of one run. A random walk, because a learner's own
    choices would make two runs of one seed part ways; many-seed learning figures:
    ``python -m nxtsim.benchmarks.serial_bench compare``."""
    from nxtsim.runner.run import RunOptions, run_controller

    steps, seed = 800, 2
    # the two runs part after a few steps (the link's timing), so the serial run is compared with
    # the Simulation's mean over 8 seeds: one simulated run's own spread (forward_ok 0.64-0.79
    # over seeds 0-7) would otherwise be counted twice
    sims = []
    for k in range(8):
        out = tmp_path / f"sim{k}"
        run_controller(
            RunOptions(controller="random_walk", steps=steps, seed=k, out=str(out)), plots=False
        )
        sims.append(_step_figures(out / "steps.csv"))
    direct = {key: sum(f[key] for f in sims) / len(sims) for key in sims[0]}
    result = _serial_run(served, tmp_path, "random_walk", steps, seed, "serial")
    assert result.status == "complete"
    serial = _step_figures(tmp_path / "serial" / "steps.csv")
    assert direct["steps"] == serial["steps"] == steps
    assert abs(direct["mean_reward"] - serial["mean_reward"]) < 0.15, (direct, serial)
    assert abs(direct["in_s1"] - serial["in_s1"]) < 0.12, (direct, serial)
    assert abs(direct["forward_ok"] - serial["forward_ok"]) < 0.15, (direct, serial)
    assert serial["forward_ok"] > 0.5  # forward in s1 mostly pays: the link does not blur it


@pytest.mark.slow
def test_wander1_learns_over_serial_and_reports_the_link(served, tmp_path) -> None:
    """wander-1 learns over the link: it completes, summary.json carries the link's per-step
    commands and latency, and the learner's Q moved. (Whether it learns the same policy as on the
    Simulation is a many-seed question: ``python -m nxtsim.benchmarks.serial_bench compare``; a
    single short real-time run is not repeatable enough to assert it.)"""
    steps, seed = 320, 2
    result = _serial_run(served, tmp_path, "wander-1", steps, seed, "serial")
    assert result.status == "complete" and result.summary["steps"] == steps
    link = result.summary["link"]
    assert link["steps"] >= steps and link["commands_per_step"]["mean"] < 8
    assert link["latency_ms"]["mean"] < link["step_budget_ms"]
    q = result.summary["q"]
    assert max(max(row) for row in q) > 0.1  # rewards reached the learner through the link


@pytest.mark.slow
def test_nxtsim_serve_prints_its_device_first_and_serves(tmp_path) -> None:
    import select
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", "serve", "--pty", "--time-scale", "20", "--seed", "4"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 20.0)
        assert ready, "nxtsim serve printed nothing within 20 s"
        first = proc.stdout.readline()
        assert first.startswith("device: /dev/pts/"), first
        with SerialBrick(first.split(": ", 1)[1].strip(), time_scale=SCALE, timeout=1.0) as b:
            b.on_fwd(OUT_BC, 50)
            for _ in range(4):
                b.wait(250)
            assert b.motor_rotation_count(OUT_B) > 100
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    assert proc.returncode == 0, proc.stderr.read()


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["drop:2", "delay:4:250"])
def test_stale_replies_are_never_taken_as_answers_to_a_retry(served, fault: str) -> None:
    """Over a lossy link a reply that comes after its timeout must not answer the retried request:
    the wheel turns one way, so every accepted rotation count is at least the one before."""
    s = served(fault, time_scale=1.0)
    with s.brick(time_scale=1.0, timeout=0.15, retries=4, prefetch=False, ultrasonic=None) as b:
        b.on_fwd(OUT_B, 40)
        counts = []
        for _ in range(12):
            counts.append(b.motor_rotation_count(OUT_B))
            b.wait(20)
        st = b.stats()
    assert counts == sorted(counts) and counts[-1] > counts[0] + 10, counts
    assert st["retries"] > 0
    if fault.startswith("delay"):
        assert st["stale_replies"] > 0  # the late replies were seen, counted and dropped


@pytest.mark.slow
def test_the_help_and_the_docs_agree_on_what_a_link_can_be(tmp_path) -> None:
    import subprocess
    import sys
    from pathlib import Path

    docs = (Path(__file__).resolve().parents[2] / "docs" / "real-robot.md").read_text()
    assert "udev" in docs and "Zadig" in docs and "--brick usb" in docs
    with pytest.raises(RunError) as info:
        parse_brick_spec("usb:")
    helps = [str(info.value)]
    for cmd in ("run", "upload", "fetch", "start"):
        helps.append(
            subprocess.run(
                [sys.executable, "-m", "nxtsim", cmd, "--help"],
                capture_output=True,
                text=True,
                timeout=60,
            ).stdout
        )
    assert all("serial:/dev/rfcomm0" in h for h in helps)
    assert all("usb:SERIAL" in h for h in helps)  # the USB cable is --brick usb
    assert not any("ttyUSB" in h for h in helps)  # a USB cable is not a serial port
    # the documented benchmark command runs from any folder
    assert "python -m benchmarks." not in docs
    proc = subprocess.run(
        [sys.executable, "-m", "nxtsim.benchmarks.serial_bench", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert proc.returncode == 0 and "budget" in proc.stdout


@pytest.mark.slow
def test_nxtsim_serve_killed_as_soon_as_it_names_its_device_ends_cleanly() -> None:
    """A script that reads the device line and kills the server at once: exit status 0, not a
    death by SIGTERM (the handler is in place before the first line is printed)."""
    import signal
    import subprocess
    import sys

    for _ in range(3):
        proc = subprocess.Popen([sys.executable, "-m", "nxtsim", "serve", "--pty"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
        try:
            assert proc.stdout.readline().startswith("device: /dev/")
            proc.send_signal(signal.SIGTERM)
            proc.wait(20)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(5)
        assert proc.returncode == 0, (proc.returncode, proc.stderr.read())
