"""Any modelled sensor on any port, read the same by the Brick API, the emulator and the VM;
the device table is the one list of kinds; missing hardware is a warning, never a silent 0."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import nxtsim
from nxtsim.errors import RobotConfigError, RunError
from nxtsim.link import lcp
from nxtsim.link.emulator import EmulatedNxt
from nxtsim.robot.firmware import SensorMode, SensorType
from nxtsim.robot.spec import RobotSpec
from nxtsim.runner.vm_run import run_program
from nxtsim.sim.devices import SENSOR_KINDS, device_marks, wiring_text
from nxtsim.sim.devices.sound import a_weighting_db, parse_events, percent_of_db

NXC = Path(__file__).resolve().parents[1] / "nxc"
LINE_FOLLOWER = {
    "sensors": [
        {"port": "S1", "kind": "light", "x_cm": 8.0, "y_cm": 1.5},
        {"port": "S2", "kind": "light", "x_cm": 8.0, "y_cm": -1.5},
        {"port": "S3", "kind": "sound", "x_cm": -2.0},
        {"port": "S4", "kind": "ultrasonic", "x_cm": 2.0},
    ]
}
#: per kind: a robot with that sensor on S3, the LCP type a client sets, what reads it
ONE_OF_EACH = {
    "touch": ({"side": "left"}, SensorType.SWITCH, SensorMode.BOOLEAN),
    "light": ({"active": 1}, SensorType.LIGHT_ACTIVE, SensorMode.PCTFULLSCALE),
    "sound": ({}, SensorType.SOUND_DB, SensorMode.PCTFULLSCALE),
    "ultrasonic": ({}, SensorType.LOWSPEED_9V, SensorMode.RAW),
}


def _robot(kind: str, **extra) -> dict:
    return {"sensors": [{"port": "S3", "kind": kind, "x_cm": 3.0, **extra}]}


def test_two_light_sensors_see_the_floor_under_each(tmp_path):
    sim = nxtsim.Simulation(arena="D", seed=0, robot=LINE_FOLLOWER)
    spec = sim.spec
    assert wiring_text(spec) == "light on S1, light on S2, sound on S3, ultrasonic on S4"
    assert [m.color for m in device_marks(spec)] == ["sonar", "light", "light", "sound"]
    # heading west along the tape's north straight (y = 80): step across it
    readings = []
    for k in range(17):
        sim.place_robot(75.0, 76.0 + 0.5 * k, 180.0)
        left, right = sim.brick.sensor(nxtsim.S1), sim.brick.sensor(nxtsim.S2)
        readings.append((left < 35, right < 35))  # dark: over the tape
    # the right sensor (world y + 1.5 heading west) meets the tape first, then both, the left last
    assert readings[0] == (False, False) and readings[-1] == (False, False)
    assert (False, True) in readings and (True, False) in readings
    assert readings.index((False, True)) < readings.index((True, False))
    assert sim.brick.sensor_us(nxtsim.S4) > 0


def test_every_kind_of_the_table_is_reachable_from_a_robot_file_the_emulator_and_the_vm():
    assert sorted(k.KIND for k in SENSOR_KINDS) == sorted(ONE_OF_EACH)
    for kind in SENSOR_KINDS:
        options, stype, smode = ONE_OF_EACH[kind.KIND]
        assert stype in kind.SENSOR_TYPES
        sim = nxtsim.Simulation(arena="A", seed=1, robot=_robot(kind.KIND, **options))
        device = sim.world.sensors.get(nxtsim.S3)
        assert isinstance(device, kind)  # a robot file put it there
        assert sim.brick.input_device_note(nxtsim.S3, stype) is None
        nxt = EmulatedNxt(sim, clock=lambda: 0.0, log=lambda text: None)
        nxt.handle(lcp.encode_command(lcp.SetInputMode(nxtsim.S3, stype, smode)))
        assert nxt.warnings == []  # the emulator found it
        reply = lcp.decode_reply(nxt.handle(lcp.encode_command(lcp.GetInputValues(2))))
        assert (reply.sensor_type, reply.sensor_mode) == (stype, smode)
        if kind.KIND != "ultrasonic":  # the sonar answers over I2C, not GETINPUTVALUES
            v = sim.brick.input_values(nxtsim.S3, stype, smode)  # what the VM's GETIN reads
            assert 0 <= v.raw <= 1023 and 0 <= v.normalized <= 1023
            assert reply.raw < 1023 or kind.KIND == "touch"  # an analog device loads the port


def test_a_sensor_set_up_where_the_robot_has_another_is_a_warning_naming_port_and_kinds():
    sim = nxtsim.Simulation(arena="A", seed=0)  # the course's robot: touch S2 S3, sonar S4
    notes: list[str] = []
    nxt = EmulatedNxt(sim, clock=lambda: 0.0, log=notes.append)
    for _ in range(2):
        nxt.handle(lcp.encode_command(lcp.SetInputMode(0, SensorType.LIGHT_ACTIVE, 0x80)))
    nxt.handle(lcp.encode_command(lcp.SetInputMode(1, SensorType.SOUND_DB, 0x80)))
    assert nxt.warnings == [
        "S1: set up as a light sensor (LIGHT_ACTIVE), but the robot has nothing there (not "
        "modelled: the port reads as an open input)",
        "S2: set up as a sound sensor (SOUND_DB), but the robot has the touch sensor there (not "
        "modelled: the port reads as an open input)",
    ]
    assert notes == [f"warning: {w}" for w in nxt.warnings]  # each said once
    reply = lcp.decode_reply(nxt.handle(lcp.encode_command(lcp.GetInputValues(0))))
    assert (reply.raw, reply.normalized, reply.scaled) == (1023, 0, 0)  # an open light port
    nxt.handle(lcp.encode_command(lcp.SetInputMode(2, SensorType.SWITCH, 0x40)))  # a touch port
    assert nxt.warnings[-1] == (
        "S3: sensor mode TRANSITIONCNT is not modelled (the scaled value reads the normalised "
        "value)"
    )


@pytest.mark.slow
def test_the_vm_reads_light_and_sound_and_warns_of_what_is_missing(tmp_path):
    if not shutil.which("nbc"):
        pytest.skip("nbc is not installed")
    robot = {"sensors": [{"port": "S1", "kind": "light", "x_cm": 8.0},
                         {"port": "S2", "kind": "sound", "x_cm": -2.0}]}  # fmt: skip
    sim = nxtsim.Simulation(arena="A", seed=0, robot=robot)
    sim.schedule_sound(1.0, "clap")
    r = run_program(NXC / "sensors.nxc", out=tmp_path, plots=False, sim=sim)
    assert r.summary["status"] == "finished"
    light, raw, normalized, quiet, clap, touch = map(int, r.files["sensors.txt"].split())
    # arena A's floor (reflectance 0.6) under an LED-on sensor: 30 + 33 x 0.6 = 49.8 %
    assert 47 <= light <= 53 and 500 <= raw <= 600 and 450 <= normalized <= 560
    assert 6 <= quiet <= 12  # a 45 dB room: 100 x 10^((45 - 90) / 43) = 9 %
    assert clap >= 95  # a clap at 90 dB: full scale
    assert touch == 0
    assert r.summary["warnings"] == [
        "S4: set up as a touch sensor (SWITCH), but the robot has nothing there (not "
        "modelled: the port reads as an open input)",
        "OUT_A: the program drives an output with no motor attached (not modelled: the port "
        "turns nothing)",
    ]


def test_sound_field_figures():
    assert abs(a_weighting_db(1000.0)) < 0.1 and -20 < a_weighting_db(100.0) < -18
    assert round(percent_of_db(35.0)) == 5 and round(percent_of_db(60.0)) == 20
    assert percent_of_db(95.0) == 100.0
    assert parse_events("5.0:clap, 12:whistle") == [(5.0, "clap"), (12.0, "whistle")]
    for bad in ("5.0:bang", "x:clap", "-1:clap", "5.0"):
        with pytest.raises(RunError, match="SECONDS:KIND"):
            parse_events(bad)
    sim = nxtsim.Simulation(arena="A", seed=0, robot=_robot("sound", weighting="dBA"))
    field = sim.world.sound
    assert field.level_db(0.0) == 45.0 and field.level_db(0.0, a_weighted=True) == 39.0
    sim.brick.play_tone(100, 500)  # a low tone: loud in dB, much softer in dBA
    assert field.level_db(100.0) > 69 and field.level_db(100.0, a_weighted=True) < 53
    with pytest.raises(RunError, match="clap"):
        sim.schedule_sound(1.0, "bang")


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ({"sensors": [{"port": "S5", "kind": "light"}]}, r"#1: port = 'S5' is not a sensor port"),
        ({"sensors": [{"port": 1, "kind": "colour"}]}, r"kind 'colour' is not a modelled sensor"),
        ({"sensors": [{"port": 1, "kind": "light", "x_cm": 90}]}, r"x_cm = 90 is out of range"),
        ({"sensors": [{"port": 1, "kind": "light", "active": 2}]}, r"active = 2 is not allowed"),
        ({"sensors": [{"port": 1, "kind": "touch", "speed": 2}]}, r"has no field 'speed'"),
        ({"sensors": [{"port": 1, "kind": "light"}, {"port": "S1", "kind": "sound"}]},
         r"#2: port S1 is already the light sensor's"),
        ({"sensors": [{"kind": "light"}]}, r"needs port and kind"),
        ({"sensors": {"port": 1}}, r"must be an array of tables"),
        ({"sensors": [{"port": 1, "kind": "light"}], "light_sensor_port": 2},
         r"'light_sensor_port' cannot be set beside it"),
    ],
)  # fmt: skip
def test_bad_sensor_tables_are_refused_naming_the_table(robot, message):
    with pytest.raises(RobotConfigError, match=message):
        nxtsim.Simulation(arena="A", seed=0, robot=robot)


def test_a_robot_file_with_sensor_tables_loads(tmp_path):
    path = tmp_path / "follower.toml"
    path.write_text(
        '[[sensors]]\nport = "S1"\nkind = "light"\nx_cm = 8.0\ny_cm = 1.5\n\n'
        '[[sensors]]\nport = "S2"\nkind = "light"\nx_cm = 8.0\ny_cm = -1.5\nactive = 0\n',
        encoding="utf-8",
    )
    spec = RobotSpec.load(path)
    assert [(p.port, p.kind, p.option("active")) for p in spec.placements] == [
        (0, "light", None),
        (1, "light", 0),
    ]
    sim = nxtsim.Simulation(arena="A", seed=0, robot=path)
    assert [sim.world.sensors.get(p).active for p in (0, 1)] == [True, False]
    assert spec.light_sensor == 0  # the first light sensor, for the code that knows one


FOLLOWER_ROBOT = {"sensors": [{"port": "S1", "kind": "light", "x_cm": 8.0, "y_cm": 1.5},
                              {"port": "S2", "kind": "light", "x_cm": 8.0, "y_cm": -1.5}]}  # fmt: skip


def _off_tape_cm(sim: nxtsim.Simulation) -> float:
    """How far the point between the two light sensors is from arena D's tape (cm)."""
    import math

    x, y, h = sim.robot_pose()
    px, py = x + 8.0 * math.cos(math.radians(h)), y + 8.0 * math.sin(math.radians(h))
    line = sim.arena.floor[0].points
    best = float("inf")
    for (ax, ay), (bx, by) in zip(line, line[1:], strict=False):
        dx, dy = bx - ax, by - ay
        t = max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.hypot(px - ax - t * dx, py - ay - t * dy))
    return best


@pytest.mark.slow
def test_a_two_sensor_nxc_line_follower_follows_arena_d_on_the_vm_and_on_serve():
    """tests/nxc/follow2.nxc (nbc-compiled) laps arena D's oval: on the VM, and uploaded to the
    emulated brick and started over LCP, the same program on the same robot does the same."""
    import math

    from nxtsim.runner.vm_run import ProgramSession
    from nxtsim.vm.program import make_program_runner

    sim = nxtsim.Simulation(arena="D", seed=0, robot=FOLLOWER_ROBOT)
    session = ProgramSession(NXC / "follow2.rxe", out=None, sim=sim)
    poses, off = [], []
    for _ in range(250):  # 25 s of brick time
        session.advance(100)
        poses.append(sim.robot_pose())
        off.append(_off_tape_cm(sim))
    path = sum(math.dist(a[:2], b[:2]) for a, b in zip(poses, poses[1:], strict=False))
    assert max(off) < 2.0 and path > 308  # more than one lap of the 308 cm oval, on the tape
    assert session.vm.io.all_warnings() == []

    served = nxtsim.Simulation(arena="D", seed=0, robot=FOLLOWER_ROBOT)
    t = [0.0]
    nxt = EmulatedNxt(served, clock=lambda: t[0], log=lambda text: None,
                      program_runner=make_program_runner(served.brick))  # fmt: skip
    nxt.files.files["follow2.rxe"] = (NXC / "follow2.rxe").read_bytes()
    reply = lcp.decode_reply(nxt.handle(lcp.encode_command(lcp.StartProgram("follow2.rxe"))))
    assert reply.status == 0
    off_served = []
    for _ in range(250):
        t[0] += 0.1
        nxt.advance()
        off_served.append(_off_tape_cm(served))
    assert max(off_served) < 2.0
    assert math.dist(served.robot_pose()[:2], sim.robot_pose()[:2]) < 5.0  # the same run
