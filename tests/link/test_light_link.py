"""The light sensor over the link: the emulated brick and SerialBrick, on a real pseudo-terminal,
agree with a Simulation reading the same floor."""

from __future__ import annotations

import nxtsim
from nxtsim import S1, S2, S3
from nxtsim.link import lcp
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer
from nxtsim.link.serial_brick import SerialBrick, connect
from nxtsim.sim.devices.light import (
    SENSOR_MODE_PCTFULLSCALE,
    SENSOR_TYPE_LIGHT_ACTIVE,
    SENSOR_TYPE_LIGHT_INACTIVE,
    normalized_of_raw,
    percent_of_raw,
)

SCALE = 20.0  # the emulated brick runs 20 x real time, SerialBrick paces to match
NOISELESS = {"light_sigma_pct": 0.0}
#: spots on arena D: on the tape, on its edge, the table, the tape's half circle, just outside
SPOTS = [(75.0, 20.0), (75.0, 21.0), (75.0, 50.0), (135.5, 50.0), (60.0, 81.2)]


def _place(sim: nxtsim.Simulation, spot: tuple[float, float]) -> None:
    sim.place_robot(spot[0] - sim.spec.light_x_cm, spot[1], 0.0)  # facing +x, sensor on the spot


def test_serial_brick_reads_what_the_simulation_reads() -> None:
    sim = nxtsim.Simulation("D", seed=0, robot=NOISELESS)
    reference = nxtsim.Simulation("D", seed=0, robot=NOISELESS)
    nxt = EmulatedNxt(sim, time_scale=SCALE)
    server = EmulatorServer(nxt, pty=True).start()
    try:
        assert server.url.startswith("/dev/")  # a real pseudo-terminal
        with connect(f"serial:{server.url}", time_scale=SCALE, robot=sim.spec, timeout=0.5) as b:
            assert isinstance(b, SerialBrick) and list(b.analog) == [S1]
            seen = []
            for spot in SPOTS:
                with nxt.lock:  # the emulator's thread steps the simulation under this lock
                    _place(sim, spot)
                _place(reference, spot)
                b.wait(100)  # a new step: the reading is fetched afresh
                seen.append(b.sensor(S1))
                assert seen[-1] == reference.brick.sensor(S1), spot
            assert len(set(seen)) >= 3  # tape, edge and table differ
    finally:
        server.stop()
    assert server.error is None, server.error


def _input_values(nxt: EmulatedNxt, sensor_type: int, mode: int) -> lcp.GetInputValuesReply:
    nxt.handle(lcp.encode_command(lcp.SetInputMode(S1, sensor_type, mode)))
    reply = lcp.decode_reply(nxt.handle(lcp.encode_command(lcp.GetInputValues(S1))))
    assert isinstance(reply, lcp.GetInputValuesReply)
    return reply


def test_emulator_encodes_the_light_sensor_as_the_brick_does() -> None:
    sim = nxtsim.Simulation("D", seed=0, robot=NOISELESS)
    reference = nxtsim.Simulation("D", seed=0, robot={**NOISELESS, "light_active": 0})
    nxt = EmulatedNxt(sim, time_scale=SCALE)
    for spot in SPOTS[:3]:
        with nxt.lock:
            _place(sim, spot)
        active = _input_values(nxt, SENSOR_TYPE_LIGHT_ACTIVE, SENSOR_MODE_PCTFULLSCALE)
        assert active.sensor_type == SENSOR_TYPE_LIGHT_ACTIVE and active.valid
        assert 0 <= active.raw <= 1023 and active.scaled == percent_of_raw(active.raw)
        assert active.scaled == sim.brick.sensor(S1)
        raw_mode = _input_values(nxt, SENSOR_TYPE_LIGHT_ACTIVE, 0x00)
        assert raw_mode.raw == active.raw  # RAW mode: scaled is the firmware's normalized value
        assert raw_mode.scaled == raw_mode.normalized == normalized_of_raw(active.raw)
        assert active.normalized * 100 // 1023 == active.scaled
        _place(reference, spot)
        ambient = _input_values(nxt, SENSOR_TYPE_LIGHT_INACTIVE, SENSOR_MODE_PCTFULLSCALE)
        assert ambient.scaled == reference.brick.sensor(S1) < active.scaled  # LED off: darker


def test_serial_brick_reads_two_light_sensors_and_a_sound_sensor() -> None:
    """A robot file's [[sensors]]: two light sensors (one with its LED off) and a sound sensor in
    dBA, each set up on the brick as its device says and read in percent, as the Simulation
    reads them; a clap is heard over the link."""
    robot = {"light_sigma_pct": 0.0, "sensors": [
        {"port": "S1", "kind": "light", "x_cm": 8.0, "y_cm": 1.5},
        {"port": "S2", "kind": "light", "x_cm": 8.0, "y_cm": -1.5, "active": 0},
        {"port": "S3", "kind": "sound", "weighting": "dBA"},
    ]}  # fmt: skip
    sim = nxtsim.Simulation("D", seed=0, robot=robot)
    reference = nxtsim.Simulation("D", seed=0, robot=robot)
    nxt = EmulatedNxt(sim, time_scale=SCALE)
    server = EmulatorServer(nxt, pty=True).start()
    try:
        with connect(f"serial:{server.url}", time_scale=SCALE, robot=sim.spec, timeout=0.5) as b:
            assert b.analog == {
                S1: (SENSOR_TYPE_LIGHT_ACTIVE, SENSOR_MODE_PCTFULLSCALE),
                S2: (SENSOR_TYPE_LIGHT_INACTIVE, SENSOR_MODE_PCTFULLSCALE),
                S3: (lcp.SensorType.SOUND_DBA, SENSOR_MODE_PCTFULLSCALE),
            }
            with nxt.lock:
                _place(sim, SPOTS[0])
            _place(reference, SPOTS[0])
            b.wait(100)
            for port in (S1, S2):
                assert b.sensor(port) == reference.brick.sensor(port), port
            quiet = b.sensor(S3)
            with nxt.lock:
                sim.schedule_sound(sim.brick.current_tick() / 1000 + 0.05, "clap")
            loud = 0
            for _ in range(6):  # the clap lasts a few tens of ms: look for it step by step
                b.wait(20)
                loud = max(loud, b.sensor(S3))
            assert loud > quiet + 20, (quiet, loud)
    finally:
        server.stop()
    assert server.error is None, server.error
