"""Arena files: the built-ins, round trips, and one clear error for every kind of mistake."""

import pytest
from helpers import cli

from nxtsim.arena.model import Arena, Box, Wall, builtin_arena_names
from nxtsim.errors import ArenaError


def test_builtins_have_the_papers_dimensions():
    assert builtin_arena_names() == ["A", "B", "C", "D"]
    a, b, c, d = (Arena.load(n) for n in "ABCD")
    assert d.size == (150.0, 100.0) and not d.obstacles and len(d.floor) == 1
    assert d.floor[0].width_cm == 2.0 and d.floor[0].points[0] == d.floor[0].points[-1]
    assert a.size == (70.0, 70.0) and not a.obstacles
    assert b.size == (105.0, 70.0) and len(b.obstacles) == 1
    assert isinstance(b.obstacles[0], Box) and sorted(b.obstacles[0].size) == [8.0, 35.0]
    assert c.size == (200.0, 125.0) and len(c.obstacles) == 2
    # four 135-degree and two 90-degree corners
    import math

    pts = c.enclosure
    angles = []
    for i in range(len(pts)):
        p0, p1, p2 = pts[i - 1], pts[i], pts[(i + 1) % len(pts)]
        v1 = (p0[0] - p1[0], p0[1] - p1[1])
        v2 = (p2[0] - p1[0], p2[1] - p1[1])
        cos = (v1[0] * v2[0] + v1[1] * v2[1]) / math.hypot(*v1) / math.hypot(*v2)
        angles.append(round(math.degrees(math.acos(cos))))
    assert sorted(angles) == [90, 90, 135, 135, 135, 135]


def test_load_is_case_insensitive_and_box_works():
    assert Arena.load("a") == Arena.load("A")
    box = Arena.box(300, 200)
    assert box.size == (300.0, 200.0) and box.contains((150, 100))


def test_save_load_round_trip(tmp_path):
    for name in "ABC":
        a = Arena.load(name)
        path = a.save(tmp_path / f"{name}.toml")
        assert Arena.load(path) == a


def test_builtins_are_shipped_in_the_package():
    from importlib import resources

    names = sorted(
        p.name for p in resources.files("nxtsim.arenas").iterdir() if p.name.endswith(".toml")
    )
    assert names == ["A.toml", "B.toml", "C.toml", "D.toml"]


GOOD_START = "[start]\nx = 50.0\ny = 50.0\n"

BAD = {
    "not toml": ("this is = = not toml [", "not a valid TOML file"),
    "open enclosure": (
        "[enclosure]\npolygon = [[0, 0], [100, 0]]\n" + GOOD_START,
        "the enclosure is open",
    ),
    "collinear enclosure": (
        "[enclosure]\npolygon = [[0, 0], [50, 0], [100, 0]]\n" + GOOD_START,
        "the enclosure is open",
    ),
    "self-intersecting": (
        "[enclosure]\npolygon = [[0, 0], [100, 100], [100, 0], [0, 100]]\n" + GOOD_START,
        "intersects itself",
    ),
    "start outside": (
        "[enclosure]\nrectangle = [100, 100]\n[start]\nx = 150.0\ny = 50.0\n",
        "outside the enclosure",
    ),
    "start on obstacle": (
        "[enclosure]\nrectangle = [100, 100]\n[[obstacles]]\ncenter = [50, 50]\nsize = [10, 10]\n"
        + GOOD_START,
        "would overlap obstacles[0]",
    ),
    "start on a wall": (
        "[enclosure]\nrectangle = [100, 100]\n[[walls]]\nfrom = [40, 50]\nto = [60, 50]\n"
        + GOOD_START,
        "would overlap walls[0]",
    ),
    "obstacle outside": (
        "[enclosure]\nrectangle = [100, 100]\n[[obstacles]]\ncenter = [150, 50]\nsize = [10, 10]\n"
        + GOOD_START,
        "outside the enclosure",
    ),
    "zero size": (
        "[enclosure]\nrectangle = [100, 100]\n[[obstacles]]\ncenter = [20, 20]\nsize = [0, 10]\n"
        + GOOD_START,
        "must be greater than 0",
    ),
    "negative size": (
        "[enclosure]\nrectangle = [-100, 100]\n" + GOOD_START,
        "must be greater than 0",
    ),
    "unknown top key": (
        "colour = 'red'\n[enclosure]\nrectangle = [100, 100]\n" + GOOD_START,
        "unknown key",
    ),
    "unknown obstacle key": (
        "[enclosure]\nrectangle = [100, 100]\n[[obstacles]]\ncenter = [20, 20]\nsize = [5, 5]\n"
        "rotation = 3\n" + GOOD_START,
        "obstacles[0].rotation",
    ),
    "wrong type": ("[enclosure]\nrectangle = ['wide', 100]\n" + GOOD_START, "expected a number"),
    "missing enclosure": (GOOD_START, "enclosure"),
    "unknown robot key": (
        "[enclosure]\nrectangle = [100, 100]\n" + GOOD_START + "[robot]\nwings = 3\n",
        "unknown robot parameter 'wings'",
    ),
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_arena_files_get_one_clear_error(tmp_path, kind):
    text, expected = BAD[kind]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ArenaError) as info:
        Arena.load(path)
    message = str(info.value)
    assert str(path) in message
    assert expected in message, message


def test_error_names_the_line():
    text = (
        "[enclosure]\nrectangle = [100, 100]\n\n[[obstacles]]\ncenter = [20, 20]\nsize = [5, 5]\n\n"
        "[[obstacles]]\ncenter = [70, 70]\nsize = [5, -5]\n" + GOOD_START
    )
    with pytest.raises(ArenaError, match=r"line 10: field 'obstacles\[1\].size'"):
        Arena.from_toml(text, source="x.toml")


@pytest.mark.slow
def test_cli_prints_the_error_without_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[enclosure]\nrectangle = [100, 100]\n[start]\nx = 500.0\ny = 5.0\n")
    proc = cli(
        "run",
        "bumper_demo",
        "--arena",
        str(path),
        "--steps",
        "5",
        "--out",
        str(tmp_path / "run"),
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("error: ") and "outside the enclosure" in proc.stderr


def test_arenas_command_lists_sizes():
    proc = cli("arenas", timeout=120)
    assert proc.returncode == 0
    lines = proc.stdout.splitlines()
    assert any(line.startswith("A ") and "70 x 70" in line for line in lines)
    assert any(line.startswith("B ") and "105 x 70" in line for line in lines)
    assert any(line.startswith("C ") and "200 x 125" in line for line in lines)


@pytest.mark.parametrize("name", ["A", "B", "C", "D"])
def test_saved_toml_writes_points_inline_and_round_trips(name, tmp_path):
    """Every coordinate used to get a line of its own (a square enclosure took 20 lines)."""
    import tomllib

    arena = Arena.load(name)
    arena.robot = {**arena.robot, "battery_v": 8.5}
    arena.walls.append(Wall((5.0, 60.0), (12.5, 60.0), 1.0))
    text = arena.save(tmp_path / "a.toml").read_text()
    again = Arena.load(tmp_path / "a.toml")
    assert again == arena
    assert tomllib.loads(text) == arena.to_dict()
    assert "from = [5.0, 60.0]" in text and "\n    5.0,\n" not in text
    if name == "C":
        assert "polygon = [[0.0, 0.0], [200.0, 0.0], [200.0, 95.0], [170.0, 125.0]," in text
    if name == "D":  # a long outline: whole [x, y] pairs packed on lines of at most 96 characters
        assert "    [75.0, 80.0], [45.0, 80.0], [39.79, 79.54]," in text
        assert max(len(line) for line in text.splitlines() if "[" in line) <= 96
    again.save(tmp_path / "b.toml")
    assert (tmp_path / "b.toml").read_text() == text
