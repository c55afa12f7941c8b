"""``SerialBrick``: the Brick API on a real NXT, through LEGO direct commands over a link.

The same controller class that learned in the simulator drives the real robot::

    from nxtsim.link.serial_brick import connect
    with connect("serial:/dev/rfcomm0") as brick:     # or "usb", "serial:COM3", "tcp:127.0.0.1:5000"
        brick.on_fwd(OUT_BC, 80); brick.wait(250); brick.motor_rotation_count(OUT_B)

The layers: a transport (:mod:`nxtsim.link.transport`: a serial device or TCP, each telegram
behind its 2-byte length; or the USB cable, :mod:`nxtsim.link.usb`), an LCP client over it (:mod:`nxtsim.link.client`: retries, matching
replies, resyncs, statistics), the sonar's I2C exchange (:mod:`nxtsim.link.sonar`), the read-ahead of
a step's readings (:mod:`nxtsim.link.read_ahead`), and this Brick API: wiring, motors, step pacing.

Timing (the facts: ~30 ms per change of direction on Bluetooth, so >= 60 ms per command with a
reply; docs/real-robot.md gives the figures): commands that need no answer (motors, keep-alive,
starting the sonar's transaction) go as no-reply telegrams; ``wait(ms)`` ends a step, paced
against a deadline (``ms / time_scale`` of wall time including the link's latency; a warning says
when a step's commands alone take longer); with ``prefetch``, the readings of the last
``PREFETCH_MEMORY`` steps are asked in one burst right after the deadline, so a step costs one
round trip, and reads within a step return the values sampled at its start (where the paper's loop
observes ``s'``); the sonar's transaction starts ``US_LEAD_MS`` before the deadline;
``reset_rotation_count`` is kept on the host, so no wheel motion is lost.

KEEPALIVE is sent every ``KEEPALIVE_INTERVAL_MS`` (ordinary traffic does not reset the brick's
sleep timer); the motors are stopped on ``close()``, on leaving a ``with`` block (also on an error
or Ctrl-C) and at interpreter exit. Losing the link raises :class:`~nxtsim.errors.LinkError`
naming the device.
"""

from __future__ import annotations

import atexit
import sys
import time
import weakref
from collections.abc import Callable, Mapping
from typing import Any

from nxtsim.errors import LinkError, PortError, ProtocolError, RunError
from nxtsim.link import lcp
from nxtsim.link.client import DEFAULT_TIMEOUT_S, FLUSH_QUIET_S, LcpClient
from nxtsim.link.read_ahead import (
    BATTERY_CACHE_MS,
    LOW_BATTERY_MV,
    PREFETCH_MEMORY,
    US_LEAD_MS,
    ReadAhead,
)
from nxtsim.link.readings import motor_command
from nxtsim.link.sonar import Sonar
from nxtsim.link.stats import LinkStats
from nxtsim.link.transport import link_name, open_transport, parse_brick_spec
from nxtsim.robot.ports import OUT_B, OUT_C, S2, S3, S4, expand_output, output_name, sensor_name
from nxtsim.sim.devices.light import LightSensor
from nxtsim.sim.devices.sound import SoundSensor
from nxtsim.sim.devices.touch import TouchSensor
from nxtsim.sim.devices.ultrasonic import Ultrasonic

#: the analog sensors SerialBrick reads in percent, by a robot file's kind
ANALOG_KINDS = {cls.KIND: cls for cls in (LightSensor, SoundSensor)}

__all__ = [
    "SerialBrick",
    "connect",
    "parse_brick_spec",
    "BT_DIRECTION_SWITCH_MS",
    "DEFAULT_TIMEOUT_S",
    "KEEPALIVE_INTERVAL_MS",
    "BATTERY_CACHE_MS",
    "US_LEAD_MS",
    "LOW_BATTERY_MV",
    "PREFETCH_MEMORY",
]

BT_DIRECTION_SWITCH_MS = 30  # ms: Bluetooth's cost of each change of direction (>= 60 ms a reply)
KEEPALIVE_INTERVAL_MS = 60_000  # ms of brick time between KEEPALIVEs (sleep timer >= 2 min)
CLOSE_TIMEOUT_S = 0.5  # s: how long close() waits for the brake's confirmation


class SerialBrick:
    """The Brick API over LEGO direct commands on a link (see the module docstring).

    Parameters
    ----------
    port_url:
        A device (``/dev/rfcomm0``, ``COM3``, ``/dev/tty.NXT-DevB``, a pty),
        ``socket://HOST:PORT``, or ``usb`` / ``usb:SERIAL`` (the NXT on its USB cable).
    timeout:
        Seconds a reply may take before it counts as lost (2 s).
    time_scale:
        Pace steps this many times faster than real time (to match ``nxtsim serve --time-scale``).
    motors, bumpers, ultrasonic:
        The robot's wiring, left before right (the course's: (OUT_C, OUT_B), (S3, S2), S4);
        None for a sensor the robot does not have.
    analog_sensors:
        Port -> (LCP type, mode) of each light or sound sensor (:func:`connect` makes it from
        the robot's wiring): ``sensor(port)`` reads them in percent.
    retries:
        How many times a lost or garbled reply is requested again before the link counts as lost.
    prefetch:
        Read each step's readings in one burst right after the deadline (see the module docstring).
    warn:
        Called with each warning's text (default: printed to stderr as ``warning: ...``).
    """

    def __init__(
        self,
        port_url: str,
        *,
        timeout: float = DEFAULT_TIMEOUT_S,
        time_scale: float = 1.0,
        motors: tuple[int, int] = (OUT_C, OUT_B),
        bumpers: tuple[int | None, int | None] = (S3, S2),
        ultrasonic: int | None = S4,
        analog_sensors: Mapping[int, tuple[int, int]] | None = None,
        retries: int = 3,
        prefetch: bool = True,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        if not 0 < time_scale < float("inf"):
            raise RunError(f"time_scale must be a finite number > 0, got {time_scale!r}")
        if not 0 < timeout < float("inf"):
            raise RunError(f"timeout must be a finite number > 0 s, got {timeout!r}")
        self.port_url = str(port_url)
        self.time_scale = float(time_scale)
        self.prefetch = bool(prefetch)
        self.motors = (int(motors[0]), int(motors[1]))  # left, right
        self.touch_ports = tuple(int(p) for p in bumpers if p is not None)  # left, right
        self.ultrasonic_ports = () if ultrasonic is None else (int(ultrasonic),)
        self.analog = {int(p): (int(t), int(m)) for p, (t, m) in (analog_sensors or {}).items()}
        self._warn = warn or (lambda text: print(f"warning: {text}", file=sys.stderr, flush=True))
        self._stats = LinkStats()
        self._client = LcpClient(
            open_transport(self.port_url, timeout=timeout),
            timeout=timeout,
            retries=retries,
            stats=self._stats,
        )
        self._sonar = Sonar(self._client, self.time_scale, self._warn)
        self._readings = ReadAhead(
            self._client, self._sonar, self._brick_ms,
            time_scale=self.time_scale, prefetch=self.prefetch, warn=self._warn,
        )  # fmt: skip
        # host-side state
        self._offset = {p: 0 for p in (0, 1, 2)}  # rotation count offsets (reset on the host)
        self._motor_state: dict[int, tuple[int, int]] = {}  # what SETOUTPUTSTATE last set
        self._last_keepalive_ms = 0.0
        self.sleep_limit_ms: int | None = None
        self._budget_ms = 0.0
        self._t0 = time.monotonic()
        self._step_start = self._t0
        _OPEN.add(self)
        try:
            self._setup()
        except BaseException:
            self.close()
            raise

    @property
    def commands(self) -> int:
        """Telegrams sent so far."""
        return self._stats.commands

    # ------------------------------------------------------------------ setup / close
    def _setup(self) -> None:
        self._client.drain(FLUSH_QUIET_S)
        try:
            battery, keep = self._client.transact([lcp.GetBatteryLevel(), lcp.KeepAlive()])
        except LinkError as exc:
            raise LinkError(
                f"no answer from a brick on {link_name(self.port_url)} ({exc})"
            ) from None
        self._readings.note_battery(battery.millivolts)
        self.sleep_limit_ms = keep.sleep_limit
        self._last_keepalive_ms = self._brick_ms()
        setup: list[lcp.Command] = [lcp.ResetMotorPosition(p, False) for p in self.motors]
        setup += [
            lcp.SetInputMode(p, TouchSensor.SENSOR_TYPE, TouchSensor.SENSOR_MODE)
            for p in self.touch_ports
        ]
        setup += [
            lcp.SetInputMode(p, Ultrasonic.SENSOR_TYPE, Ultrasonic.SENSOR_MODE)
            for p in self.ultrasonic_ports
        ]
        setup += [lcp.SetInputMode(p, kind, mode) for p, (kind, mode) in self.analog.items()]
        self._client.transact(setup)
        for p in self.ultrasonic_ports:
            self._sonar.check(p)
        # the first steps read ahead what the wiring offers, until the controller's own use shows
        self._readings.expect(
            [("tacho", p) for p in self.motors]
            + [("touch", p) for p in self.touch_ports]
            + [("us", p) for p in self.ultrasonic_ports]
        )
        self._stats.end_step(record=False)

    def close(self) -> None:
        """Stop the motors (brake) and close the link; safe to call twice."""
        client = self._client
        if client.closed:
            return
        if not client.broken:
            stop = motor_command(lcp.PORT_ALL, 0, "off")
            saved, client.timeout = client.timeout, min(client.timeout, CLOSE_TIMEOUT_S)
            try:  # one try, confirmed by its reply: the link may be dying
                client.transact([stop], retries=0)
            except (LinkError, ProtocolError):
                pass
            finally:
                client.timeout = saved
        client.close()
        _OPEN.discard(self)

    def __enter__(self) -> SerialBrick:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ time
    def _brick_ms(self) -> float:
        return (time.monotonic() - self._t0) * 1000.0 * self.time_scale

    def current_tick(self) -> int:
        """Milliseconds since the link opened, in brick time (wall time x time_scale)."""
        return int(self._brick_ms())

    def wait(self, ms: int) -> None:
        """End the step: sleep until ``ms / time_scale`` s after the previous step's deadline."""
        if isinstance(ms, bool) or not isinstance(ms, int) or ms < 0:
            raise PortError(f"wait needs a whole number of milliseconds >= 0, got {ms!r}")
        if ms == 0:
            return  # no time passes: not a step boundary
        step_s = ms / 1000.0 / self.time_scale
        self._budget_ms = step_s * 1000.0
        warning = self._stats.slow_step_warning(step_s)
        if warning:
            self._warn(warning)
        self._stats.end_step(record=True)
        target = self._step_start + step_s
        now = time.monotonic()
        if target < now:
            self._stats.count("overruns")
            target = now
        recent = self._readings.next_step()
        us_ports = self._readings.sonar_ahead(recent)
        if us_ports:
            _sleep_until(target - US_LEAD_MS / 1000.0 / self.time_scale)
            self._readings.start_sonar(us_ports)
        _sleep_until(target)
        self._step_start = target
        self._readings.new_step()
        if self._brick_ms() - self._last_keepalive_ms >= KEEPALIVE_INTERVAL_MS:
            self._client.send([lcp.KeepAlive()])
            self._last_keepalive_ms = self._brick_ms()
            self._stats.count("keepalives")
        self._readings.fetch_step(recent)

    # ------------------------------------------------------------------ readings
    def motor_rotation_count(self, port: int) -> int:
        """Degrees the motor on a single port turned since its last reset (GETOUTPUTSTATE)."""
        singles = expand_output(port)
        if len(singles) != 1:
            raise PortError(
                f"motor_rotation_count needs a single port (OUT_A, OUT_B or OUT_C), got "
                f"{output_name(port)}"
            )
        p = singles[0]
        return self._readings.read("tacho", p) - self._offset[p]

    def reset_rotation_count(self, port: int) -> None:
        """Zero the rotation count of the motor(s) on ``port`` (kept on the host: no command)."""
        for p in expand_output(port):
            self._offset[p] = self._readings.read("tacho", p)

    def sensor(self, port: int) -> int:
        """A touch sensor: 1 pressed, 0 released (GETINPUTVALUES, scaled != 0); a light or a
        sound sensor: percent (GETINPUTVALUES in PCTFULLSCALE mode, the scaled value)."""
        if port in self.analog:
            return self._readings.read("analog", port)
        if port not in self.touch_ports:
            raise PortError(self._no_sensor(port, "touch sensor"))
        return self._readings.read("touch", port)

    def sensor_us(self, port: int) -> int:
        """The ultrasonic sensor: cm, 255 = no echo (LSWRITE ``US_DISTANCE_QUERY``, LSREAD)."""
        if port not in self.ultrasonic_ports:
            raise PortError(self._no_sensor(port, "ultrasonic sensor"))
        return self._readings.read("us", port)

    def battery_level(self) -> int:
        """Battery mV (GETBATTERYLEVEL; a reading is reused for ``BATTERY_CACHE_MS``)."""
        return self._readings.battery_mv()

    def _no_sensor(self, port: int, what: str) -> str:
        if port not in (0, 1, 2, 3):
            return f"sensor port {port!r} does not exist: use S1, S2, S3 or S4"

        def names(ports) -> str:
            return ", ".join(sensor_name(p) for p in ports) or "none"

        return (
            f"no {what} on {sensor_name(port)} in this robot's wiring: touch sensors on "
            f"{names(self.touch_ports)}, ultrasonic on {names(self.ultrasonic_ports)}, light "
            f"or sound on {names(self.analog)}"
        )

    # ------------------------------------------------------------------ motors
    def _set(self, port: int, power: int, how: str) -> None:
        if isinstance(power, bool) or not isinstance(power, int) or not -100 <= power <= 100:
            raise PortError(
                f"power for {output_name(port)} must be an integer in -100..100, got {power!r}"
            )
        out = []
        for p in expand_output(port):
            state = (power, {"on": 1, "off": 2, "coast": 3}[how])
            if self._motor_state.get(p) == state:
                continue  # already so: no telegram
            self._motor_state[p] = state
            out.append(motor_command(p, power, how))
        if out:
            self._client.send(out)

    def on_fwd(self, port: int, power: int) -> None:
        """Run the motor(s) forward at ``power`` % (SETOUTPUTSTATE, no reply)."""
        self._set(port, power, "on")

    def on_rev(self, port: int, power: int) -> None:
        """Run the motor(s) backward at ``power`` % (SETOUTPUTSTATE, no reply)."""
        if isinstance(power, int) and not isinstance(power, bool):
            power = -power
        self._set(port, power, "on")

    def off(self, port: int) -> None:
        """Brake the motor(s) (power 0, mode ON|BRAKE)."""
        self._set(port, 0, "off")

    def coast(self, port: int) -> None:
        """Let the motor(s) roll freely (mode COAST, run state IDLE)."""
        self._set(port, 0, "coast")

    # ------------------------------------------------------------------ statistics
    def stats(self) -> dict[str, Any]:
        """Per-step command count and latency, and the link's error counters (for summary.json).

        ``latency_ms`` is the wall time a step spent in link I/O; ``step_budget_ms`` the wall
        time a step may last (``ms / time_scale``).
        """
        return {
            "link": link_name(self.port_url),
            "time_scale": self.time_scale,
            "prefetch": self.prefetch,
            **self._stats.summary(),
            "step_budget_ms": round(self._budget_ms, 3),
            "battery_mv": self._readings.battery[1] if self._readings.battery else None,
            "sleep_limit_ms": self.sleep_limit_ms,
        }


def _sleep_until(t: float) -> None:
    left = t - time.monotonic()
    if left > 0:
        time.sleep(left)


#: bricks still open; their motors are stopped at interpreter exit
_OPEN: weakref.WeakSet[SerialBrick] = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for brick in list(_OPEN):
        brick.close()


def connect(spec: str, *, time_scale: float = 1.0, robot: Any = None, **kwargs: Any) -> SerialBrick:
    """A :class:`SerialBrick` for a ``--brick`` value (``usb``, ``usb:SERIAL``,
    ``serial:/dev/rfcomm0``, ``serial:COM3``, ``tcp:HOST:PORT``); ``robot`` (a RobotSpec) gives
    the wiring (its placements: a robot file's ``[[sensors]]`` or its flat keys), else the
    course's."""
    url = parse_brick_spec(spec)
    if robot is not None:
        bumpers: dict[str, int | None] = {"left": None, "right": None}
        wiring: dict[str, Any] = {"motors": (robot.left_motor, robot.right_motor),
                                  "ultrasonic": None, "analog_sensors": {}}  # fmt: skip
        for p in robot.placements:  # the kinds SerialBrick reads, where they are
            if p.kind == "touch":
                bumpers[p.option("side", "left")] = p.port
            elif p.kind == "ultrasonic":
                wiring["ultrasonic"] = p.port
            elif p.kind in ANALOG_KINDS:  # light, sound: set up as the device says, read in %
                wiring["analog_sensors"][p.port] = ANALOG_KINDS[p.kind].lcp_setup(p)
        wiring["bumpers"] = (bumpers["left"], bumpers["right"])
        for name, value in wiring.items():
            kwargs.setdefault(name, value)  # what the caller gave wins
    return SerialBrick(url, time_scale=time_scale, **kwargs)
