"""The contact study and the bumper's mechanics (a rigid bar on two spring-loaded buttons)."""

import json
import math

import pytest

import nxtsim
from nxtsim import OUT_BC, S2, S3
from nxtsim.analysis.contacts import Z_95, contact_study, wilson_interval
from nxtsim.arena.model import Arena, Box
from tests.helpers import cli


def test_wilson_interval_closed_forms():
    # k = 0: the lower bound is 0 and the upper one z^2 / (n + z^2)
    for n in (5, 40, 400):
        lo, hi = wilson_interval(0, n)
        assert lo == 0.0 and hi == pytest.approx(Z_95**2 / (n + Z_95**2))
        lo, hi = wilson_interval(n, n)
        assert hi == 1.0 and lo == pytest.approx(n / (n + Z_95**2))
    # symmetric about 1/2 for k = n/2, and narrower with more samples
    lo, hi = wilson_interval(20, 40)
    assert lo + hi == pytest.approx(1.0)
    lo2, hi2 = wilson_interval(200, 400)
    assert lo < lo2 < 0.5 < hi2 < hi
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.slow
def test_contact_study_command_json_and_gallery(tmp_path):
    png = tmp_path / "contacts.png"
    done = cli("analyze", "contacts", "wander-1", "--steps", "3000", "--json", "--png", str(png))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    rows = out["rows"]
    assert {(r["state"], r["action"]) for r in rows} == {
        (s, a) for s in ("s2", "s3", "s4") for a in ("a1", "a2", "a3", "a4")
    }
    assert sum(r["n"] for r in rows) == out["contact_steps"] > 100
    for r in rows:
        if not r["n"]:
            continue
        assert sum(r["next"].values()) == pytest.approx(1.0, abs=1e-3)
        # in wander-1 the bar is free exactly when the next state is s1
        assert r["freed"] == pytest.approx(r["next"].get("s1", 0.0), abs=1e-4)
        assert r["ci"][0] <= r["freed"] <= r["ci"][1]
    by = {(r["state"], r["action"]): r for r in rows}
    # stopping or driving on never frees a bar pressed against a wall often; turning does
    for s in ("s2", "s3"):
        assert by[(s, "a1")]["freed"] < 0.3 and by[(s, "a4")]["freed"] < 0.3
        assert by[(s, "a2")]["freed"] > 0.4 and by[(s, "a3")]["freed"] > 0.4
    assert sum(out["bar_position_cm"].values()) >= out["contact_steps"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_contact_study_is_deterministic():
    a = contact_study("wander-1", steps=600, seed=3).to_json()
    b = contact_study("wander-1", steps=600, seed=3).to_json()
    assert a == b


def test_contact_study_refuses_a_reflex_controller():
    done = cli("analyze", "contacts", "bumper_demo", "--steps", "10")
    assert done.returncode == 2 and "needs a Q-learning controller" in done.stderr


def _post_push(y_offset_cm: float):
    """Drive at a small post ``y_offset_cm`` left of the robot's axis until a button clicks."""
    arena = Arena.box(400, 400)
    arena.obstacles.append(Box((75.0, 200.0 + y_offset_cm), (2.0, 2.0), 0.0))
    sim = nxtsim.Simulation(arena=arena, seed=0)
    sim.place_robot(50, 200, 0.0)
    b = sim.brick
    b.on_fwd(OUT_BC, 60)
    for _ in range(100):
        b.wait(10)
        if b.sensor(S2) or b.sensor(S3):
            break
    return sim, b


def test_a_push_between_the_buttons_presses_both_and_near_an_end_only_that_one():
    sim, b = _post_push(0.0)
    b.wait(100)  # pushing on: the post sits between the buttons (1.5 cm each side)
    assert (b.sensor(S3), b.sensor(S2)) == (1, 1)
    _, b = _post_push(4.5)  # on the beam, well left of the buttons
    assert (b.sensor(S3), b.sensor(S2)) == (1, 0)
    _, b = _post_push(-4.5)
    assert (b.sensor(S3), b.sensor(S2)) == (0, 1)


def test_a_stopped_robot_keeps_its_bumper_pressed():
    """At rest against a post (brakes on) the bar stays pressed; backing off releases it."""
    sim, b = _post_push(6.5)
    assert b.sensor(S3) == 1
    b.off(OUT_BC)
    b.wait(1000)
    x0, y0, _ = sim.robot_pose()
    b.wait(1000)
    x1, y1, _ = sim.robot_pose()
    assert math.hypot(x1 - x0, y1 - y0) < 0.05  # at rest ...
    assert b.sensor(S3) == 1  # ... and still pressed
    b.on_rev(OUT_BC, 60)
    b.wait(300)  # backing off releases it
    assert (b.sensor(S3), b.sensor(S2)) == (0, 0)
