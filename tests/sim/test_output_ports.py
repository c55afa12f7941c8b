"""The output module (firmware 1.29 semantics) as LCP clients meet it through the emulated brick:
counts that survive a new command, tacho limits ending in the right run state, speed regulation
and synchronisation. The brick's clock is a fake one moved by the test (no wall time)."""

from __future__ import annotations

from pathlib import Path

import nxtsim
from nxtsim.link import lcp
from nxtsim.link.emulator import EmulatedNxt
from nxtsim.robot.firmware import OutputMode, RegulationMode, RunState
from nxtsim.sim.devices.output_module import OutputPorts

NXC = Path(__file__).resolve().parents[1] / "nxc"
ON = OutputMode.MOTORON
REG = OutputMode.MOTORON | OutputMode.REGULATED | OutputMode.BRAKE


class Brick:
    """An emulated brick on a big empty floor, its clock moved by :meth:`run`."""

    def __init__(self, volts: float | None = None, seed: int = 0):
        self.sim = nxtsim.Simulation(arena=nxtsim.Arena.box(600, 600), seed=seed)
        self.sim.place_robot(300.0, 300.0, 90.0)
        if volts is not None:
            self.sim.set_battery(volts)
        self.t = [0.0]
        self.notes: list[str] = []
        self.nxt = EmulatedNxt(self.sim, clock=lambda: self.t[0], log=self.notes.append)

    def ask(self, command: lcp.Command) -> lcp.Reply:
        return lcp.decode_reply(self.nxt.handle(lcp.encode_command(command)))

    def run(self, seconds: float) -> None:
        self.t[0] += seconds
        self.nxt.advance()

    def set(self, port, power, mode=ON, reg=0, turn=0, state=RunState.RUNNING, limit=0):
        reply = self.ask(lcp.SetOutputState(port, power, mode, reg, turn, state, limit))
        assert reply.status == 0

    def state(self, port) -> lcp.Reply:
        return self.ask(lcp.GetOutputState(port))

    def until_idle(self, port, most_s: float = 5.0) -> lcp.Reply:
        for _ in range(int(most_s / 0.02)):
            self.run(0.02)
            s = self.state(port)
            if s.run_state == RunState.IDLE:
                return s
        raise AssertionError(f"port {port} still running after {most_s} s")


def test_a_plain_setoutputstate_resets_no_count():
    b = Brick()
    b.set(1, 60)
    b.run(1.0)
    before = b.state(1)
    assert before.tacho_count > 300 and before.block_tacho_count == before.tacho_count
    b.set(1, 30)  # a new command: the firmware resets nothing
    after = b.state(1)
    assert after.tacho_count >= before.tacho_count
    assert after.block_tacho_count >= before.block_tacho_count
    assert after.rotation_count >= before.rotation_count
    b.ask(lcp.ResetMotorPosition(1, relative=True))  # only the flag resets the block count
    s = b.state(1)
    assert abs(s.block_tacho_count) <= 1 and s.tacho_count >= before.tacho_count


def test_run_then_a_limited_turn_turns_the_limit():
    b = Brick()
    b.set(1, 60)
    b.run(1.0)
    start = b.state(1).rotation_count
    b.set(1, 40, mode=REG, reg=RegulationMode.MOTOR_SPEED, limit=180)
    end = b.until_idle(1)
    b.set(1, 0, mode=ON | OutputMode.BRAKE)  # hold it, as a client does after the limit
    b.run(0.3)
    turned = b.state(1).rotation_count - start
    assert end.run_state == RunState.IDLE
    assert 175 <= turned <= 200, turned  # the limit, plus the run-down a brick has too
    assert b.state(1).tacho_count > 400  # TachoCount still counts from the start


def test_limits_end_idle_and_ramps_reach_the_set_power():
    b = Brick()
    b.set(2, 70, state=RunState.RAMPUP, limit=360)
    b.run(0.2)
    mid = b.state(2)
    assert mid.run_state == RunState.RAMPUP and 0 < mid.tacho_count < 360
    end = b.until_idle(2)
    assert end.tacho_count >= 360
    port = b.nxt.ports.ports[2]
    assert port.state == RunState.IDLE
    b.run(0.3)  # idle: the power ran down to 0 and the motor floats
    assert port.actual == 0 and port.applied == ("coast", 0)


def test_speed_regulation_holds_the_speed_on_a_low_battery():
    speeds = {}
    for volts, regulated in ((9.4, True), (7.2, True), (9.4, False), (7.2, False)):
        b = Brick(volts=volts)
        if regulated:
            b.set(1, 40, mode=REG, reg=RegulationMode.MOTOR_SPEED)
        else:
            b.set(1, 40)
        b.run(1.0)
        a = b.state(1).tacho_count
        b.run(1.0)
        speeds[volts, regulated] = b.state(1).tacho_count - a  # deg/s
    # regulated: power 40 means 400 deg/s whatever the battery; open loop it sags with it
    assert abs(speeds[9.4, True] - 400) < 20 and abs(speeds[7.2, True] - 400) < 20
    assert speeds[9.4, False] - speeds[7.2, False] > 40


def test_sync_keeps_two_motors_together_and_turn_ratio_splits_them():
    drift = {}
    for sync in (False, True):
        b = Brick(volts=7.0)  # a low battery: the motors' mismatch shows most
        for port in (1, 2):
            if sync:
                b.set(port, 30, mode=REG, reg=RegulationMode.MOTOR_SYNC)
            else:
                b.set(port, 30)
        b.run(4.0)
        drift[sync] = b.state(1).block_tacho_count - b.state(2).block_tacho_count
    assert abs(drift[True]) <= 5 < abs(drift[False]), drift
    b = Brick()
    for port in (1, 2):
        b.set(port, 50, mode=REG, reg=RegulationMode.MOTOR_SYNC, turn=50)
    b.run(2.0)
    one, two = b.state(1).block_tacho_count, b.state(2).block_tacho_count
    # a positive turn ratio holds the first port back: the counts part at turn x power x 10 %
    # per 100 ms (50 x 50 % x 100 counts: 500 deg/s), however the two motors share it
    assert two > 0 > one and abs((two - one) - 1000) < 60, (one, two)


def test_a_synchronised_limit_stops_both():
    b = Brick()
    for port in (1, 2):
        b.set(port, 60, mode=REG, reg=RegulationMode.MOTOR_SYNC, limit=360)
    b.until_idle(1)
    assert b.state(2).run_state == RunState.IDLE
    for port in (1, 2):
        assert 355 <= b.state(port).tacho_count <= 400


def test_an_output_with_no_motor_is_a_warning_once():
    b = Brick()
    b.set(0, 50)  # OUT_A: the default robot has its motors on B and C
    b.set(0, 60)
    assert [n for n in b.notes if "OUT_A" in n] == [
        "warning: OUT_A: the program drives an output with no motor attached (not modelled: "
        "the port turns nothing)"
    ]
    assert b.nxt.warnings == [b.notes[-1][len("warning: ") :]]


def test_the_brick_api_path_is_untouched():
    """A Simulation driven through its Brick alone never meets the output module."""
    sim = nxtsim.Simulation(arena="A", seed=0)
    b = sim.brick
    b.on_fwd(nxtsim.OUT_BC, 80)
    b.wait(500)
    reference = (b.motor_rotation_count(nxtsim.OUT_B), sim.robot_pose())
    sim2 = nxtsim.Simulation(arena="A", seed=0)
    OutputPorts(sim2.brick)  # made, never used
    sim2.brick.on_fwd(nxtsim.OUT_BC, 80)
    sim2.brick.wait(500)
    assert (sim2.brick.motor_rotation_count(nxtsim.OUT_B), sim2.robot_pose()) == reference


def test_nxc_regulated_synced_and_rotated_motors_on_the_vm():
    """tests/nxc/sync.nxc (nbc-compiled): OnFwdReg, OnFwdSync and RotateMotorEx through the VM's
    SETOUT/GETOUT, on a fresh and on a low battery."""
    from nxtsim.runner.vm_run import run_program

    for volts in (9.4, 7.0):
        sim = nxtsim.Simulation(arena=nxtsim.Arena.box(600, 600), seed=0)
        sim.place_robot(300.0, 300.0, 90.0)
        sim.set_battery(volts)
        r = run_program(NXC / "sync.rxe", out=None, plots=False, sim=sim)
        assert r.summary["status"] == "finished" and r.summary["warnings"] == []
        speed, sync_b, sync_c, rot_b, rot_c = map(int, r.files["sync.txt"].split())
        assert abs(speed - 400) <= 20  # OnFwdReg(40): 400 deg/s on either battery
        assert sync_b > 300 and abs(sync_b - sync_c) <= 3  # OnFwdSync: together
        assert abs(rot_b - 360) <= 10 and abs(rot_c - 360) <= 10  # RotateMotorEx(360)
