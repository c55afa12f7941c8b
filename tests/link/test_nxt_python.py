"""nxt-python, an independent LCP client, drives the emulated brick through a real pty.

nxt-python (GPL) is used here only as a test client through its ``devfile`` backend, the one it
uses for ``/dev/rfcomm0``; the emulated brick behind the pty is a real :class:`nxtsim.Simulation`.
"""

from __future__ import annotations

import math
import time

import pytest

import nxtsim
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer

nxt_devfile = pytest.importorskip("nxt.backend.devfile", reason="nxt-python is not installed")
nxt_motor = pytest.importorskip("nxt.motor")
nxt_generic = pytest.importorskip("nxt.sensor.generic")
nxt_sensor = pytest.importorskip("nxt.sensor")
nxt_error = pytest.importorskip("nxt.error")

WALL_Y = 70.0  # cm: arena A's north wall


@pytest.fixture
def served():
    sim = nxtsim.Simulation(arena="A", seed=3)
    sim.place_robot(35.0, 30.0, 90.0)
    nxt = EmulatedNxt(sim, time_scale=1.0)
    # the default: no added latency (nxt-python polls LSGETSTATUS back to back)
    server = EmulatorServer(nxt).start()
    brick = next(nxt_devfile.get_backend().find(filename=server.device))
    try:
        yield sim, nxt, server, brick
    finally:
        brick.close()
        server.stop()
        assert not server.alive and server.error is None


def pose(nxt: EmulatedNxt, sim: nxtsim.Simulation) -> tuple[float, float, float]:
    with nxt.lock:
        return sim.robot_pose()


@pytest.mark.slow
def test_battery_motor_tacho_touch_and_ultrasonic(served) -> None:
    sim, nxt, server, brick = served
    mv = brick.get_battery_level()
    assert 8500 <= mv <= 9600  # 6 fresh AA cells (~9.4 V) under the brick's own load

    touch = brick.get_sensor(nxt_sensor.Port.S2, nxt_generic.Touch)  # right bumper
    sonar = brick.get_sensor(nxt_sensor.Port.S4, nxt_generic.Ultrasonic)
    info = sonar.get_sensor_info()
    assert (info.version, info.product_id, info.sensor_type) == ("V1.0", "LEGO", "Sonar")
    assert touch.get_sample() is False

    # the sonar looks north at the wall; it sits sonar_x_cm behind the axle
    x, y, _ = pose(nxt, sim)
    expected = WALL_Y - (y + sim.spec.sonar_x_cm)
    assert abs(sonar.get_sample() - expected) < 6

    left = brick.get_motor(nxt_motor.Port.C)
    right = brick.get_motor(nxt_motor.Port.B)
    left.reset_position(False)
    right.reset_position(False)
    left.run(70)
    right.run(70)
    deadline = time.monotonic() + 4.0
    pressed = False
    while time.monotonic() < deadline and not pressed:
        time.sleep(0.05)
        pressed = touch.get_sample()
    tacho = right.get_tacho()
    left.brake()
    right.brake()
    assert pressed, "driving north never pressed the right bumper"
    x2, y2, _ = pose(nxt, sim)
    assert y2 > y + 15  # it drove north, to the wall
    assert tacho.rotation_count > 300  # degrees: the wheel turned (and may slip at the wall)
    # the encoder agrees with the distance driven (before the wall, wheels roll without slip)
    travelled_deg = (y2 - y) / (math.pi * sim.spec.wheel_diameter_cm) * 360
    assert tacho.rotation_count >= 0.9 * travelled_deg
    near = sonar.get_sample()
    assert near < expected - 15  # closer to the wall now

    # braked: the robot stays put
    time.sleep(0.3)
    x3, y3, _ = pose(nxt, sim)
    time.sleep(0.3)
    x4, y4, _ = pose(nxt, sim)
    assert math.hypot(x4 - x3, y4 - y3) < 0.5
    assert brick.keep_alive() == nxt.sleep_limit_ms
    assert nxt.counts["LSWRITE"] >= 4 and nxt.counts["SETOUTPUTSTATE"] >= 4


@pytest.mark.slow
def test_ultrasonic_at_the_defaults_of_nxt_python_and_nxtsim_serve() -> None:
    """As a user runs it: ``nxtsim serve --pty``, then nxt-python's Ultrasonic with its defaults
    (it polls LSGETSTATUS 30 times back to back; the brick handles one telegram per 1 ms tick)."""
    import select
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", "serve", "--pty", "--place", "35", "30", "90"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 20.0)
        assert ready, "nxtsim serve printed nothing within 20 s"
        device = proc.stdout.readline().split(": ", 1)[1].strip()
        brick = next(nxt_devfile.get_backend().find(filename=device))
        try:
            sonar = nxt_generic.Ultrasonic(brick, nxt_sensor.Port.S4)
            info = sonar.get_sensor_info()
            distances = [sonar.get_distance() for _ in range(5)]
        finally:
            brick.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
    assert (info.version, info.product_id, info.sensor_type) == ("V1.0", "LEGO", "Sonar")
    sim = nxtsim.Simulation(arena="A", seed=0)
    expected = WALL_Y - (30.0 + sim.spec.sonar_x_cm)  # the north wall, seen from (35, 30)
    assert all(abs(d - expected) < 6 for d in distances), (distances, expected)


def test_nxt_python_uploads_lists_and_reads_back_a_file(served) -> None:
    sim, nxt, server, brick = served
    data = bytes(range(256)) * 3  # 768 bytes: several WRITE telegrams
    with brick.open_file("prog.rxe", "wb", len(data)) as f:
        f.write(data)
    assert nxt.files.files["prog.rxe"] == data
    assert list(brick.find_files("*.rxe")) == [("prog.rxe", len(data))]
    with brick.open_file("prog.rxe", "rb") as f:
        assert f.read() == data
    with pytest.raises(nxt_error.FileExistsError):
        brick.open_file("prog.rxe", "wb", 10)
    with pytest.raises(nxt_error.FileNotFoundError):
        brick.open_file("absent.log", "rb")
    with pytest.raises(nxt_error.NoActiveProgramError):  # no program runner installed
        brick.start_program("prog.rxe")
    brick.file_delete("prog.rxe")
    assert list(brick.find_files()) == []
    with pytest.raises(nxt_error.NoActiveProgramError):
        brick.get_current_program_name()


@pytest.mark.slow
def test_turn_after_run_turns_what_it_was_asked(served) -> None:
    """nxt-python's ``turn`` at its defaults after a ``run``: the counts a new SETOUTPUTSTATE
    does not reset (firmware 1.29) keep its target right. (It used to turn 577 degrees.)"""
    sim, nxt, server, brick = served
    m = brick.get_motor(nxt_motor.Port.C)
    m.run(60)
    time.sleep(1.0)
    m.idle()
    time.sleep(0.3)
    start = m.get_tacho()
    m.turn(40, 180)  # polls the tacho count; brakes once within 30 degrees of the target
    time.sleep(0.3)
    end = m.get_tacho()
    turned = end.rotation_count - start.rotation_count
    assert end.tacho_count - start.tacho_count == turned  # neither count was reset
    # nxt-python stops at a poll within 30 degrees of the target or past it, and polls every
    # 0.1 s: at power 40 (400 deg/s regulated) that is up to 40 degrees past 180
    assert 150 <= turned <= 225, turned
