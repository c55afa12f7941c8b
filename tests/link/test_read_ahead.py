"""ReadAhead on its own: an LCP client over loopback TCP to the emulated brick, a real Simulation.

What the step's burst holds, how long a reading stays in it, a miss, the sonar started ahead once,
the battery's reuse and its warning. The brick time ReadAhead sees is a clock the test sets.
"""

from __future__ import annotations

import pytest

import nxtsim
from nxtsim import OUT_B, OUT_C, S2, S3, S4
from nxtsim.link import lcp
from nxtsim.link.client import LcpClient
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer, parse_fault
from nxtsim.link.read_ahead import BATTERY_CACHE_MS, LOW_BATTERY_MV, PREFETCH_MEMORY, ReadAhead
from nxtsim.link.sonar import Sonar
from nxtsim.link.transport import open_transport
from nxtsim.sim.devices.touch import TouchSensor
from nxtsim.sim.devices.ultrasonic import Ultrasonic

SCALE = 20.0  # the emulated brick runs 20 x real time


class Link:
    """A ReadAhead on a live link; ``now_ms`` is its brick time."""

    def __init__(self, *faults: str, prefetch: bool = True) -> None:
        sim = nxtsim.Simulation(arena="A", seed=0)
        sim.place_robot(35.0, 35.0, 90.0)
        self.nxt = EmulatedNxt(sim, time_scale=SCALE, faults=[parse_fault(f) for f in faults])
        self.server = EmulatorServer(self.nxt, pty=False).start()
        self.client = LcpClient(open_transport(self.server.url, timeout=1.0), timeout=1.0)
        self.client.transact(  # the course's wiring, as SerialBrick sets it up
            [
                lcp.SetInputMode(p, TouchSensor.SENSOR_TYPE, TouchSensor.SENSOR_MODE)
                for p in (S2, S3)
            ]
            + [lcp.SetInputMode(S4, Ultrasonic.SENSOR_TYPE, Ultrasonic.SENSOR_MODE)]
        )
        self.warnings: list[str] = []
        sonar = Sonar(self.client, SCALE, self.warnings.append)
        self.now_ms = 0.0
        self.reads = ReadAhead(
            self.client, sonar, lambda: self.now_ms,
            time_scale=SCALE, prefetch=prefetch, warn=self.warnings.append,
        )  # fmt: skip

    def sent(self) -> dict[str, int]:
        """Telegrams the brick has handled so far, per opcode."""
        with self.nxt.lock:
            return dict(self.nxt.counts)

    def close(self) -> None:
        self.client.close()
        self.server.stop()
        assert self.server.error is None, self.server.error


@pytest.fixture
def link():
    made: list[Link] = []

    def make(*faults: str, **kw) -> Link:
        made.append(Link(*faults, **kw))
        return made[-1]

    yield make
    for one in made:
        one.close()


def _more(after: dict[str, int], before: dict[str, int]) -> dict[str, int]:
    return {k: n - before.get(k, 0) for k, n in after.items() if n != before.get(k, 0)}


def test_a_miss_reads_the_steps_usual_readings_in_one_round_trip(link) -> None:
    one = link()
    one.reads.expect([("tacho", OUT_B), ("tacho", OUT_C), ("touch", S3)])
    one.reads.next_step()
    trips, before = one.client.stats.step_trips, one.sent()
    assert one.reads.read("touch", S2) == 0  # released: the robot is on the open floor
    assert one.client.stats.step_trips - trips == 1
    assert _more(one.sent(), before) == {"GETINPUTVALUES": 2, "GETOUTPUTSTATE": 2}
    assert set(one.reads.cache) == {
        ("tacho", OUT_B),
        ("tacho", OUT_C),
        ("touch", S3),
        ("touch", S2),
    }
    before = one.sent()
    one.reads.read("tacho", OUT_B), one.reads.read("touch", S3)  # within the step: the cache
    assert one.sent() == before


def test_without_prefetch_a_miss_reads_only_itself(link) -> None:
    one = link(prefetch=False)
    one.reads.expect([("tacho", OUT_B), ("touch", S3)])
    recent = one.reads.next_step()
    before = one.sent()
    one.reads.fetch_step(recent)  # no burst at the step's start
    assert one.sent() == before
    one.reads.read("tacho", OUT_C)
    assert _more(one.sent(), before) == {"GETOUTPUTSTATE": 1}


def test_a_reading_left_unread_for_prefetch_memory_steps_leaves_the_burst(link) -> None:
    one = link()
    one.reads.expect([("tacho", OUT_B), ("touch", S3)])  # taken at step 0
    for step in range(1, PREFETCH_MEMORY + 3):
        recent = one.reads.next_step()
        one.reads.new_step()
        before = one.sent()
        one.reads.fetch_step(recent)
        one.reads.read("tacho", OUT_B)  # read every step: stays; the touch sensor is not
        burst = _more(one.sent(), before)
        if step <= PREFETCH_MEMORY:
            assert ("touch", S3) in recent and burst == {"GETOUTPUTSTATE": 1, "GETINPUTVALUES": 1}
        else:
            assert recent == [("tacho", OUT_B)] and burst == {"GETOUTPUTSTATE": 1}


def test_the_sonar_started_ahead_is_not_started_again_by_the_burst(link) -> None:
    one = link()
    one.reads.expect([("us", S4)])
    recent = one.reads.next_step()
    assert one.reads.sonar_ahead(recent) == [S4]
    before = one.sent()
    one.reads.start_sonar([S4])
    one.reads.new_step()
    one.reads.fetch_step(recent)
    got = _more(one.sent(), before)
    assert got["LSWRITE"] == 1 and got["LSREAD"] >= 1
    assert 0 < one.reads.cache[("us", S4)] < 255  # the arena's wall, in cm
    assert one.reads.us_started == set()  # the next step starts its own


def test_the_battery_is_reused_while_fresh_and_a_low_one_warned_once(link) -> None:
    one = link("low-battery:6600")
    one.reads.next_step()
    before = one.sent()
    mv = one.reads.battery_mv()
    assert 6400 <= mv <= 6800 < LOW_BATTERY_MV
    assert _more(one.sent(), before) == {"GETBATTERYLEVEL": 1}
    one.now_ms += BATTERY_CACHE_MS - 1
    one.reads.next_step()
    one.reads.new_step()
    before = one.sent()
    assert one.reads.battery_mv() == mv and one.sent() == before  # reused: no telegram
    one.now_ms += 2
    one.reads.next_step()
    one.reads.new_step()
    one.reads.battery_mv()
    assert _more(one.sent(), before) == {"GETBATTERYLEVEL": 1}
    assert len(one.warnings) == 1 and f"below {LOW_BATTERY_MV} mV" in one.warnings[0]
