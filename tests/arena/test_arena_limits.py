"""Arena files that used to crash, hang or start the robot in a wall: each gets a clear ArenaError
(naming the field and what is allowed) before the physics sees it."""

from __future__ import annotations

import math
import time

import pytest

from nxtsim.arena.limits import MAX_OUTLINE_POINTS
from nxtsim.arena.model import Arena
from nxtsim.errors import ArenaError, RobotConfigError
from nxtsim.sim.simulation import Simulation

BOX = "[enclosure]\nrectangle = [100, 100]\n"
START = "[start]\nx = 50.0\ny = 50.0\n"


def circle(n: int, r: float = 40.0) -> str:
    pts = (
        f"[{50 + r * math.cos(2 * math.pi * i / n):.6f}, {50 + r * math.sin(2 * math.pi * i / n):.6f}]"
        for i in range(n)
    )
    return "[enclosure]\npolygon = [" + ", ".join(pts) + "]\n"


@pytest.mark.parametrize(
    "text, field, says",
    [
        (BOX + "[[obstacles]]\ncenter = [20, 80]\nsize = [1e-300, 1e-300]\n" + START,
         "obstacles[0].size", "0.1 to 10000 cm"),
        (BOX + "[[walls]]\nfrom = [10, 80]\nto = [30, 80]\nthickness = 1e-300\n" + START,
         "walls[0].thickness", "0.1 to 10000 cm"),
        (BOX + "[[walls]]\nfrom = [10, 80]\nto = [10, 80.0000001]\n" + START,
         "walls[0]", "at least 0.1 cm apart"),
        ("[enclosure]\nrectangle = [1e12, 100]\n" + START, "enclosure.rectangle[0]", "10000 cm"),
        ("[enclosure]\npolygon = [[0, 0], [1e300, 0], [0, 100]]\n[start]\nx = 10\ny = 50\n",
         "enclosure.polygon[1][0]", "within +-10000"),
        (BOX + "[start]\nx = 50.0\ny = 50.0\nheading = 1e300\n", "start.heading", "-360 to 360"),
        (BOX + "[[obstacles]]\ncenter = [20, 80]\nsize = [5, 5]\nangle = 1e300\n" + START,
         "obstacles[0].angle", "-360 to 360"),
        (BOX + "[[obstacles]]\ntype = []\ncenter = [20, 80]\nsize = [5, 5]\n" + START,
         "obstacles[0].type", "unknown obstacle type"),
        (circle(10_000), "enclosure.polygon", f"at most {MAX_OUTLINE_POINTS}"),
    ],
    ids=["tiny box", "thin wall", "short wall", "huge rectangle", "huge corner", "huge heading",
         "huge angle", "list as type", "10,000 corners"],
)  # fmt: skip
def test_unusable_numbers_and_sizes_are_refused_by_name(text, field, says):
    started = time.process_time()
    with pytest.raises(ArenaError) as exc:
        Arena.from_toml(text, source="t.toml")
    assert f"field '{field}'" in str(exc.value) and says in str(exc.value)
    assert time.process_time() - started < 5.0  # the 10,000-corner outline took minutes


def test_a_classroom_sized_outline_is_still_accepted():
    arena = Arena.from_toml(circle(MAX_OUTLINE_POINTS) + START)
    assert len(arena.enclosure) == MAX_OUTLINE_POINTS


U_SHAPE = "[enclosure]\npolygon = [[0, 0], [100, 0], [100, 100], [60, 100], [60, 40], [40, 40], [40, 100], [0, 100]]\n[start]\nx = 20\ny = 15\n"  # noqa: E501


def test_concave_enclosure_refuses_walls_and_boxes_that_cross_its_notch():
    # every corner of the box and both ends of the wall are inside; their middles are in the notch
    box = U_SHAPE + "[[obstacles]]\ncenter = [50, 80]\nsize = [30, 5]\n"
    with pytest.raises(ArenaError, match=r"obstacles\[0\].*outside the enclosure"):
        Arena.from_toml(box)
    wall = U_SHAPE + "[[walls]]\nfrom = [20, 80]\nto = [80, 80]\n"
    with pytest.raises(ArenaError, match=r"walls\[0\].*passes outside the enclosure"):
        Arena.from_toml(wall)
    inside = U_SHAPE + "[[walls]]\nfrom = [20, 80]\nto = [35, 80]\n"
    assert len(Arena.from_toml(inside).walls) == 1


def test_the_start_clearance_follows_the_robot():
    # the course's robot reaches 12 cm behind its axle: a start 11.5 cm from the wall put its
    # back through the wall, and a fixed 11 cm clearance let it
    with pytest.raises(ArenaError, match="start.*outside the enclosure"):
        Arena.from_toml(BOX + "[start]\nx = 50\ny = 11.5\nheading = 90\n")
    Arena.from_toml(BOX + "[start]\nx = 50\ny = 13.5\nheading = 90\n")
    # a 40 cm bumper reaches past the wall from 20 cm away
    long_bumper = BOX + "[start]\nx = 50\ny = 70\nheading = 90\n[robot]\nbumper_x_cm = 40\n"
    with pytest.raises(ArenaError, match="does not fit"):
        Arena.from_toml(long_bumper)
    with pytest.raises(RobotConfigError, match="does not fit"):
        Simulation(Arena.from_toml(BOX + "[start]\nx = 50\ny = 62\nheading = 90\n"),
                   robot={"bumper_x_cm": 40.0})  # fmt: skip


def test_a_port_7_in_the_arenas_robot_table_is_refused():
    with pytest.raises(ArenaError, match="'ultrasonic' = 7 is not a port"):
        Arena.from_toml(BOX + START + "[robot]\nultrasonic = 7\n")
    with pytest.raises(ArenaError, match="'left_motor' = 7 is not a port"):
        Arena.from_toml(BOX + START + "[robot]\nleft_motor = 7\n")


def test_place_robot_refuses_a_pose_in_a_wall_or_obstacle_or_not_finite():
    sim = Simulation("B")
    before = sim.robot_pose()
    for pose, says in [
        ((52.5, 35.0, 0.0), r"obstacles\[0\]"),  # on B's box
        ((35.0, 5.0, 90.0), "outside the enclosure"),  # the chassis' back through the wall
        ((103.0, 35.0, 0.0), "outside the enclosure"),
        ((math.nan, 35.0, 0.0), "x must be a finite number"),
        ((20.0, 20.0, math.inf), "heading must be a finite number"),
    ]:
        with pytest.raises(RobotConfigError, match=says):
            sim.place_robot(*pose)
        assert sim.robot_pose() == before  # untouched
    sim.place_robot(80.0, 15.0, 0.0)
    x, y, heading = sim.robot_pose()
    assert (round(x, 6), round(y, 6), round(heading, 6)) == (80.0, 15.0, 0.0)


def test_an_arena_built_in_python_is_checked_before_the_physics_sees_it():
    bad = Arena(
        name="nan room", enclosure=[(0.0, 0.0), (math.nan, 0.0), (100.0, 100.0), (0.0, 100.0)]
    )
    with pytest.raises(ArenaError, match="not a usable coordinate"):
        Simulation(bad)


def test_thousands_of_obstacles_are_refused_by_their_count():
    boxes = "".join(
        f"[[obstacles]]\ncenter = [{5 + (k % 40) * 2.4}, {60 + (k // 40) * 2.4}]\nsize = [1, 1]\n"
        for k in range(600)
    )
    started = time.process_time()
    with pytest.raises(ArenaError, match="2404 corners in all.*at most 2000"):
        Arena.from_toml(
            "[enclosure]\nrectangle = [100, 100]\n" + boxes + "[start]\nx = 50\ny = 20\n"
        )
    assert time.process_time() - started < 5.0
