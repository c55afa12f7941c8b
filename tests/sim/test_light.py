"""The light sensor and the floor markings: the model, arena files, the line follower, the viewer."""

from __future__ import annotations

import json
import math

import numpy as np
import pygame
import pytest
from helpers import cli

import nxtsim
from nxtsim import S1, S2, S4
from nxtsim.arena.model import Arena
from nxtsim.controller.registry import load_controller
from nxtsim.errors import ArenaError, PortError, RobotConfigError
from nxtsim.runner.run import RunOptions, run_controller
from nxtsim.sim.devices import device_marks
from nxtsim.sim.devices.light import percent_of_raw, raw_of_percent
from nxtsim.ui.drawing import COLORS, marking_color
from nxtsim.ui.viewer import LiveViewer, build_simulation

NOISELESS = {"light_sigma_pct": 0.0}


def _expected(spec, reflectance: float, active: bool = True) -> int:
    """What the model says a noiseless sensor reads over a floor of ``reflectance``."""
    if active:
        level = spec.light_dark_pct + spec.light_gain_pct * reflectance
    else:
        level = spec.light_ambient_dark_pct + spec.light_ambient_gain_pct * reflectance
    return percent_of_raw(raw_of_percent(level))


def _sensor_over(sim, point, heading=0.0):
    """Put the robot so that the light sensor's spot is centred on ``point``."""
    h = math.radians(heading)
    lx = sim.spec.light_x_cm
    sim.place_robot(point[0] - lx * math.cos(h), point[1] - lx * math.sin(h), heading)


def test_tape_and_table_read_as_the_model_says():
    sim = nxtsim.Simulation("D", seed=0, robot=NOISELESS)
    spec = sim.spec
    _sensor_over(sim, (75.0, 20.0))  # on the bottom straight of the tape
    on_tape = sim.brick.sensor(S1)
    _sensor_over(sim, (75.0, 50.0))  # the middle of the table
    on_table = sim.brick.sensor(S1)
    assert on_tape == _expected(spec, 0.05)
    assert on_table == _expected(spec, 0.6)
    assert on_table - on_tape >= 15  # a line follower's contrast
    # half the spot on the tape: in between
    _sensor_over(sim, (75.0, 21.0))
    assert on_tape < sim.brick.sensor(S1) < on_table


def test_noise_and_ambient_mode():
    sim = nxtsim.Simulation("D", seed=1)
    _sensor_over(sim, (75.0, 50.0))
    readings = np.array([sim.brick.sensor(S1) for _ in range(400)])
    assert readings.std() > 0.3  # the noise is there
    assert abs(readings.mean() - _expected(sim.spec, 0.6)) < 1.0  # and centred on the model
    led_off = nxtsim.Simulation("D", seed=1, robot={**NOISELESS, "light_active": 0})
    _sensor_over(led_off, (75.0, 50.0))
    assert led_off.brick.sensor(S1) == _expected(led_off.spec, 0.6, active=False)
    assert led_off.brick.sensor(S1) < readings.mean()


def test_same_seed_same_readings_and_other_streams_untouched():
    a = nxtsim.Simulation("D", seed=4)
    b = nxtsim.Simulation("D", seed=4)
    assert [a.brick.sensor(S1) for _ in range(50)] == [b.brick.sensor(S1) for _ in range(50)]
    # reading the light sensor draws from its own stream: the sonar reads the same either way
    c = nxtsim.Simulation("D", seed=4)
    assert [a.brick.sensor_us(S4) for _ in range(3)] == [c.brick.sensor_us(S4) for _ in range(3)]


def test_port_errors_name_the_wiring():
    sim = nxtsim.Simulation("D", seed=0)
    with pytest.raises(PortError, match=r"S1 has the light sensor.*sensor\(S1\)"):
        sim.brick.sensor_us(S1)
    plain = nxtsim.Simulation("A", seed=0)
    with pytest.raises(PortError, match="nothing is attached to sensor port S1.*touch on S3"):
        plain.brick.sensor(S1)
    assert plain.brick.sensor(S2) in (0, 1)
    with pytest.raises(RobotConfigError, match="light_sensor_port.*1-4"):
        nxtsim.Simulation("A", robot={"light_sensor_port": 5})


def test_device_marks_follow_the_wiring():
    plain = nxtsim.Simulation("A").spec
    lit = nxtsim.Simulation("D").spec
    assert [m.color for m in device_marks(plain)] == ["sonar"]
    assert [m.color for m in device_marks(lit)] == ["sonar", "light"]


# ---------------------------------------------------------------------------- arena files
FLOORED = """
name = "F"
floor_reflectance = 0.7
[enclosure]
rectangle = [100.0, 100.0]
[[floor]]
polygon = [[10, 10], [40, 10], [40, 40], [10, 40]]
reflectance = 0.9
[[floor]]
polyline = [[0, 25], [100, 25]]
width_cm = 2.0
reflectance = 0.05
[start]
x = 70.0
y = 70.0
"""


def test_floor_markings_reflectance_and_round_trip(tmp_path):
    arena = Arena.from_toml(FLOORED, "F.toml")
    assert arena.reflectance_at((70, 70)) == 0.7  # bare floor
    assert arena.reflectance_at((15, 15)) == 0.9  # the painted square
    assert arena.reflectance_at((20, 25.5)) == 0.05  # the tape, laid over the square
    assert arena.reflectance_at((20, 26.5)) == 0.9
    assert arena.distance_to_markings((50, 30)) == pytest.approx(5.0)
    again = Arena.load(arena.save(tmp_path / "F.toml"))
    assert again == arena and again.floor == arena.floor


BAD_FLOORS = [
    ("reflectance = 1.5", "floor[1].reflectance", "0..1"),
    ('reflectance = "dark"', "floor[1].reflectance", "expected a number"),
    ("width_cm = -2.0", "floor[1].width_cm", "greater than 0"),
    ("colour = 3", "floor[1].colour", "unknown key"),
    ("polyline = [[0, 25]]", "floor[1].polyline", "at least 2 points"),
    ("polyline = [[0, 25], [5]]", "floor[1].polyline[1]", "expected a point"),
]


@pytest.mark.slow
@pytest.mark.parametrize("change,field,what", BAD_FLOORS)
def test_a_bad_floor_table_gets_one_clear_error(tmp_path, change, field, what):
    key = change.split(" =")[0]
    lines = FLOORED.splitlines()
    second = max(i for i, line in enumerate(lines) if line == "[[floor]]")
    kept = [line for i, line in enumerate(lines) if not (i > second and line.startswith(key + " "))]
    kept.insert(second + 1, change)
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(kept) + "\n")
    with pytest.raises(ArenaError) as err:
        Arena.load(path)
    message = str(err.value)
    assert str(path) in message and f"'{field}'" in message and what in message, message
    assert "\n" not in message  # one error, one line
    out = str(tmp_path / "out")  # the CLI: the message, no traceback
    result = cli("run", "bumper_demo", "--arena", str(path), "--steps", "1", "--out", out)
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert field in result.stderr


def test_floor_needs_exactly_one_shape():
    both = FLOORED.replace(
        "polygon = [[10, 10]", "polyline = [[0, 0], [1, 1]]\npolygon = [[10, 10]"
    )
    with pytest.raises(ArenaError, match=r"'floor\[0\]'.*exactly one of polygon"):
        Arena.from_toml(both, "both.toml")
    no_width = FLOORED.replace("width_cm = 2.0\n", "")
    with pytest.raises(ArenaError, match=r"'floor\[1\]'.*width_cm"):
        Arena.from_toml(no_width, "nowidth.toml")


# ---------------------------------------------------------------------------- line follower
@pytest.mark.slow
def test_line_follower_stays_on_the_tape(tmp_path):
    out = tmp_path / "lf"
    result = cli(
        "run", "line_follow", "--arena", "D", "--seed", "0", "--out", str(out), "--no-plots"
    )
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    fraction = summary["line_within_5cm_fraction"]
    print(f"line_within_5cm_fraction = {fraction}")
    assert summary["steps"] == 600 and fraction >= 0.8
    # it goes round the oval, not just along a straight: the heading turns through all quadrants
    rows = (out / "steps.csv").read_text().splitlines()[1:]
    headings = [float(r.split(",")[-1]) for r in rows]
    assert {int(h // 90) for h in headings} == {0, 1, 2, 3}


def test_summary_of_an_arena_without_markings_has_no_line_key():
    opts = RunOptions(controller="bumper_demo", arena="A", steps=5, seed=0)
    result = run_controller(opts, plots=False, write_files=False)
    assert not any(k.startswith("line_") for k in result.summary)


# ---------------------------------------------------------------------------- drawing
def test_viewer_draws_the_markings():
    opts = RunOptions(controller="line_follow", arena="D", steps=1)
    sim = build_simulation(opts)
    surf = pygame.Surface((1200, 720))
    viewer = LiveViewer(sim, load_controller("line_follow"), surf)
    viewer.render()
    tape = marking_color(0.05)
    tf = viewer.tf
    assert tuple(surf.get_at(tf.to_pixel((75.0, 20.0))))[:3] == tape  # the bottom straight
    assert tuple(surf.get_at(tf.to_pixel((14.5, 50.0))))[:3] == tape  # the left half circle
    assert tuple(surf.get_at(tf.to_pixel((75.0, 50.0))))[:3] != tape  # the table inside
    assert tuple(surf.get_at(tf.to_pixel((75.0, 24.0))))[:3] != tape  # 4 cm off the tape
    # the light sensor is drawn where it is mounted
    x, y, h = sim.robot_pose()
    lx = sim.spec.light_x_cm
    spot = (x + lx * math.cos(math.radians(h)), y + lx * math.sin(math.radians(h)))
    assert tuple(surf.get_at(tf.to_pixel(spot)))[:3] == COLORS["light"]
