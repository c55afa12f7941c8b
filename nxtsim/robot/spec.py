"""The description of one robot: geometry, wiring and every device figure, all parameters.

Defaults follow docs/design.md ("The robot") (the course's differential-drive robot, paper 4.1). Body frame:
x forward, y to the robot's left, origin at the middle of the drive axle, centimetres.
An arena file's ``[robot]`` table or a robot TOML file overrides any field by name.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple

from nxtsim.errors import RobotConfigError
from nxtsim.files import path_exists, read_toml_file, short_path
from nxtsim.robot.placement import SensorPlacement, parse_sensor_tables
from nxtsim.robot.ports import OUT_A, OUT_B, OUT_C, S2, S3, S4, SENSOR_PORTS

__all__ = [
    "RobotSpec",
    "FieldRange",
    "FIELD_RANGES",
    "MOTOR_PORT_FIELDS",
    "SENSOR_PORT_FIELDS",
    "check_robot_fields",
    "check_field",
]


class FieldRange(NamedTuple):
    """The values a robot field may take (inclusive, in the field's unit) and why."""

    low: float
    high: float
    why: str


_LEGO_CM = "a LEGO robot is a few tens of cm across"
#: every numeric robot field and its physically sensible range; a new field adds one line here
#: (a test checks that every numeric field of RobotSpec has an entry and its default fits)
FIELD_RANGES: dict[str, FieldRange] = {
    "wheel_diameter_cm": FieldRange(2.0, 10.0, "LEGO wheels are 2 to 10 cm across"),
    "track_cm": FieldRange(4.0, 40.0, "wheel to wheel; " + _LEGO_CM),
    "chassis_back_cm": FieldRange(-40.0, -1.0, "behind the axle; " + _LEGO_CM),
    "chassis_front_cm": FieldRange(1.0, 40.0, "ahead of the axle; " + _LEGO_CM),
    "chassis_half_width_cm": FieldRange(2.0, 20.0, _LEGO_CM),
    "bumper_x_cm": FieldRange(1.0, 40.0, "ahead of the axle; " + _LEGO_CM),
    "bumper_half_width_cm": FieldRange(1.0, 25.0, _LEGO_CM),
    "bumper_wing_cm": FieldRange(0.0, 15.0, _LEGO_CM),
    "bumper_tail_cm": FieldRange(0.0, 10.0, "short wings going back; " + _LEGO_CM),
    "bumper_wing_angle_deg": FieldRange(0.0, 90.0, "angled back from the bar"),
    "bumper_overlap_cm": FieldRange(
        0.3, 10.0, "half the spacing of the two buttons (the bar's lever divides by it)"
    ),
    "touch_force_n": FieldRange(0.05, 20.0, "the LEGO touch sensor clicks at about 1 N"),
    "caster_x_cm": FieldRange(-40.0, 40.0, _LEGO_CM),
    "sonar_x_cm": FieldRange(-40.0, 40.0, _LEGO_CM),
    "sonar_y_cm": FieldRange(-20.0, 20.0, _LEGO_CM),
    "mass_kg": FieldRange(0.1, 5.0, "an NXT robot weighs 0.3 to 2 kg"),
    "axle_load_fraction": FieldRange(0.05, 1.0, "a share of the weight"),
    "wheel_mu": FieldRange(0.05, 2.0, "rubber on a floor: about 0.5 to 1"),
    "caster_rolling_mu": FieldRange(0.0, 1.0, "a rolling-resistance coefficient"),
    "wall_friction": FieldRange(0.0, 2.0, "a friction coefficient"),
    "motor_speed_per_volt_dps": FieldRange(10.0, 300.0, "the NXT motor: about 100 deg/s per V"),
    "motor_deadband_v": FieldRange(0.0, 5.0, "below the battery voltage"),
    "motor_time_constant_ms": FieldRange(1.0, 1000.0, "the NXT motor: tens of ms"),
    "brake_time_constant_ms": FieldRange(1.0, 1000.0, "the NXT motor: tens of ms"),
    "coast_time_constant_ms": FieldRange(1.0, 5000.0, "the NXT motor: about 0.1 s"),
    "motor_gain_left": FieldRange(0.5, 1.5, "a relative gain near 1"),
    "motor_gain_right": FieldRange(0.5, 1.5, "a relative gain near 1"),
    "motor_deadband_extra_right_v": FieldRange(-1.0, 1.0, "a small mismatch between motors"),
    "motor_noise": FieldRange(0.0, 0.5, "a relative sigma"),
    "motor_current_a": FieldRange(0.0, 3.0, "the NXT motor stalls at about 2 A"),
    "motor_idle_current_a": FieldRange(0.0, 1.0, "a fraction of the running current"),
    "battery_v": FieldRange(4.0, 10.0, "six AA cells: at most ~9.6 V fresh, 4 V is flat"),
    "battery_empty_v": FieldRange(3.0, 10.0, "six AA cells"),
    "battery_capacity_mah": FieldRange(100.0, 10000.0, "AA cells hold about 2000 mAh"),
    "battery_internal_ohm": FieldRange(0.0, 10.0, "six AA cells: about 1 ohm"),
    "brick_current_a": FieldRange(0.0, 1.0, "the brick draws tens of mA"),
    "battery_step_mv": FieldRange(1.0, 100.0, "the brick reports mV in ~14 mV steps"),
    "sonar_cone_deg": FieldRange(1.0, 90.0, "the LEGO sonar's cone is about 25 degrees wide"),
    "sonar_rays": FieldRange(1, 64, "rays cast across the cone"),
    "sonar_max_incidence_deg": FieldRange(0.0, 90.0, "an angle to the wall's normal"),
    "sonar_range_cm": FieldRange(10.0, 255.0, "the LEGO sonar reads at most 255 cm"),
    "sonar_gain": FieldRange(0.5, 1.5, "a calibration gain near 1"),
    "sonar_offset_cm": FieldRange(-20.0, 20.0, "a calibration offset of a few cm"),
    "sonar_sigma_cm": FieldRange(0.0, 20.0, "noise of a few cm at most"),
    "sonar_min_cm": FieldRange(0.0, 50.0, "the sonar is blind closer than ~6 cm"),
    "sonar_period_ms": FieldRange(1, 1000, "the LEGO sonar pings at ~20 Hz"),
    "sonar_dropout": FieldRange(0.0, 0.99, "a probability below 1"),
    "sonar_read_ms": FieldRange(0, 1000, "NXC's SensorUS takes 15-30 ms of brick time"),
    "command_latency_ms": FieldRange(0.0, 2000.0, "Bluetooth adds ~60 ms"),
    "substep_ms": FieldRange(1.0, 20.0, "a physics substep the solver keeps stable"),
    "motor_tick_ms": FieldRange(1.0, 250.0, "at most one learning step"),
    "light_sensor_port": FieldRange(0, 4, "1-4 = S1..S4 as printed on the brick; 0 = none"),
    "light_x_cm": FieldRange(-40.0, 40.0, _LEGO_CM),
    "light_y_cm": FieldRange(-20.0, 20.0, _LEGO_CM),
    "light_spot_cm": FieldRange(0.1, 5.0, "the LED lights a spot about 1 cm wide"),
    "light_active": FieldRange(0, 1, "1: LED on (reflected light), 0: LED off (ambient)"),
    "light_dark_pct": FieldRange(0.0, 100.0, "a percent reading"),
    "light_gain_pct": FieldRange(0.0, 100.0, "a percent reading per unit of reflectance"),
    "light_ambient_dark_pct": FieldRange(0.0, 100.0, "a percent reading"),
    "light_ambient_gain_pct": FieldRange(0.0, 100.0, "a percent reading per unit of reflectance"),
    "light_sigma_pct": FieldRange(0.0, 20.0, "noise of a few percent at most"),
}
#: fields holding an output port (OUT_A..OUT_C) and a sensor port (S1..S4); one line per device
MOTOR_PORT_FIELDS: tuple[str, ...] = ("left_motor", "right_motor")
SENSOR_PORT_FIELDS: tuple[str, ...] = ("left_bumper", "right_bumper", "ultrasonic")


@dataclass(frozen=True)
class RobotSpec:
    """Every physical figure of the simulated robot (units in the field names or comments)."""

    # --- geometry (cm, body frame) ---
    wheel_diameter_cm: float = 5.6  # 56 x 26 tyre; 4.32 for the 43.2 mm tyre
    track_cm: float = 11.0  # between the wheels' contact points (paper 4.1)
    chassis_back_cm: float = -12.0  # rear edge of the chassis (caster end)
    chassis_front_cm: float = 4.0  # front of the motors and the upright brick
    chassis_half_width_cm: float = 7.0  # wheels included
    bumper_x_cm: float = 9.0  # the bar's front face, 8-10 cm ahead of the axle (build photos)
    bumper_half_width_cm: float = 6.0  # the 15-module beam: 15 x 0.8 cm = 12 cm
    bumper_wing_cm: float = 3.9  # the angled piece at each end of the beam ...
    bumper_wing_angle_deg: float = 45.0  # ... angled back 45 degrees: 17.5 cm wide overall
    bumper_tail_cm: float = 1.6  # short wings going straight back from the angled ends
    bumper_overlap_cm: float = 1.5  # half the spacing of the two touch sensors' buttons
    touch_force_n: float = 1.0  # force along a touch sensor's axis that clicks it (N)
    caster_x_cm: float = -10.0  # caster contact point
    sonar_x_cm: float = 0.0  # on top of the upright brick, above the axle (build photos)
    sonar_y_cm: float = 0.0
    # --- mass ---
    mass_kg: float = 0.65
    axle_load_fraction: float = 0.7  # of the weight on the drive axle; the rest on the caster
    # --- friction ---
    wheel_mu: float = 0.8  # rubber on a table
    caster_rolling_mu: float = 0.05  # rolling resistance of the swivel caster
    wall_friction: float = 0.4  # bumper/chassis against the walls
    # --- motors (DC model) ---
    motor_speed_per_volt_dps: float = (
        97.0  # loaded wheel speed per volt above the deadband, deg/s/V
    )
    motor_deadband_v: float = 0.8  # below this effective voltage the motor does not turn
    motor_time_constant_ms: float = 50.0  # first-order lag of the wheel speed
    brake_time_constant_ms: float = 15.0  # speed decay with the windings shorted (Off)
    coast_time_constant_ms: float = 120.0  # speed decay with no power (Coast/Float)
    motor_gain_left: float = 1.0  # per-motor gain mismatch: the left motor is
    motor_gain_right: float = 0.996  # a little stronger, so the robot drifts right
    motor_deadband_extra_right_v: float = 0.06  # and its right motor needs a little more voltage
    motor_noise: float = 0.003  # relative sigma of a motor's gain, drawn per command
    motor_current_a: float = 0.35  # current at power 100 (A), plus the idle current
    motor_idle_current_a: float = 0.06  # A per running motor
    # --- battery: 6 x AA ---
    battery_v: float = 9.4  # open-circuit voltage at the start
    battery_empty_v: float = 6.6  # open-circuit voltage when exhausted
    battery_capacity_mah: float = 2000.0
    battery_internal_ohm: float = 0.9  # sag under load
    brick_current_a: float = 0.06  # the brick itself
    battery_step_mv: float = 13.7  # resolution of battery_level()
    # --- ultrasonic sensor ---
    sonar_cone_deg: float = 25.0  # full width of the cone
    sonar_rays: int = 7  # rays cast across the cone
    sonar_max_incidence_deg: float = 35.0  # beyond this incidence the echo is lost
    sonar_range_cm: float = 200.0  # farther than this: no echo (255)
    sonar_gain: float = 0.976  # reading = gain * d + offset (measured fits)
    sonar_offset_cm: float = 1.9
    sonar_sigma_cm: float = 1.0
    sonar_min_cm: float = 6.0  # closer than this the reading is unreliable
    sonar_period_ms: int = 50  # ~20 Hz; the last reading is held in between
    sonar_dropout: float = 0.005  # probability a reading is lost (255)
    sonar_read_ms: int = 22  # brick time of one NXC SensorUS call (a 15 ms wait, the I2C request,
    #                          15 ms polls: 15-30 ms), charged to the step that read it
    # --- light sensor (nxtsim.sim.devices.light; figures and sources in docs/physics.md) ---
    light_sensor_port: int = 0  # 1-4 = S1..S4 as printed on the brick; 0 = no light sensor
    light_x_cm: float = 8.0  # the spot on the floor, ahead of the axle (under the bumper arm)
    light_y_cm: float = 0.0
    light_spot_cm: float = 1.0  # diameter of the lit spot the reading averages
    light_active: int = 1  # 1: LED on (reflected light), 0: LED off (ambient light)
    light_dark_pct: float = 30.0  # active reading over a black (reflectance 0) floor, %
    light_gain_pct: float = 33.0  # active reading per unit of reflectance, %
    light_ambient_dark_pct: float = 16.0  # LED off: reading at reflectance 0 in room light, %
    light_ambient_gain_pct: float = 16.0  # LED off: per unit of reflectance, %
    light_sigma_pct: float = 0.7  # noise of one reading, %
    # --- the controller's link to the brick ---
    command_latency_ms: float = 0.0  # motor commands take effect this late (0: NXC on the brick;
    #                                  ~60 over Bluetooth, see docs/real-robot.md)
    # --- physics integration ---
    substep_ms: float = 10.0  # pymunk substep
    motor_tick_ms: float = 50.0  # wheel constraints updated at this period
    # --- wiring (the course's) ---
    left_motor: int = OUT_C
    right_motor: int = OUT_B
    left_bumper: int = S3
    right_bumper: int = S2
    ultrasonic: int = S4
    sensors_extra: tuple = field(default=())  # reserved: other sensors are not modelled
    #: the robot file's ``[[sensors]]`` (nxtsim.robot.placement); () = the flat wiring above
    sensors: tuple[SensorPlacement, ...] = field(default=())

    @classmethod
    def from_dict(cls, d: dict[str, Any], source: str = "robot") -> RobotSpec:
        """The default robot with the fields in ``d`` overridden; unknown keys and wrong types raise."""
        if not isinstance(d, dict):
            raise RobotConfigError(f"{source}: expected a table of robot parameters, got {d!r}")
        known = {f.name: f for f in fields(cls)}
        values: dict[str, Any] = {}
        if "sensors" in d:
            d = dict(d)
            values["sensors"] = parse_sensor_tables(d.pop("sensors"), source)
            flat = [k for k in (*SENSOR_PORT_FIELDS, "light_sensor_port") if k in d]
            if flat:
                raise RobotConfigError(
                    f"{source}: [[sensors]] lists every sensor of the robot, so "
                    f"{', '.join(repr(k) for k in flat)} cannot be set beside it: give that "
                    "sensor its own [[sensors]] table"
                )
        for key, value in d.items():
            if key not in known:
                close = [k for k in known if k.split("_")[0] == key.split("_")[0]]
                hint = f" (did you mean {', '.join(close[:4])}?)" if close else ""
                raise RobotConfigError(f"{source}: unknown robot parameter '{key}'{hint}")
            default = known[key].default
            if isinstance(default, bool) or isinstance(default, tuple):
                raise RobotConfigError(
                    f"{source}: robot parameter '{key}' cannot be set from a file"
                )
            if isinstance(default, int):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise RobotConfigError(
                        f"{source}: robot parameter '{key}' must be an integer, got {value!r}"
                    )
            elif isinstance(default, float):
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise RobotConfigError(
                        f"{source}: robot parameter '{key}' must be a number, got {value!r}"
                    )
                try:
                    value = float(value)
                except OverflowError:
                    raise RobotConfigError(
                        f"{source}: robot parameter '{key}' = {str(value)[:12]}... is too large"
                    ) from None
            values[key] = value
        check_robot_fields({**dataclasses.asdict(cls()), **values}, source)
        return dataclasses.replace(cls(), **values)

    @classmethod
    def load(cls, path: str | Path) -> RobotSpec:
        """A robot TOML file: ``key = value`` lines overriding the defaults; a name without a
        file (``legacy-sonar-back``) is one of the robot files shipped in ``robots/``."""
        path = Path(path)
        name_only = path.suffix == "" and path.parent == Path(".")
        if name_only and not path_exists(path, "robot file", RobotConfigError):
            from importlib import resources

            shipped = resources.files("nxtsim.robots") / f"{path.name}.toml"
            if shipped.is_file():
                path = Path(str(shipped))
        data = read_toml_file(path, "robot file", RobotConfigError)
        return cls.from_dict(data, source=short_path(path))

    def replace(self, **changes: Any) -> RobotSpec:
        """A copy with some fields changed (validated)."""
        check_robot_fields({**dataclasses.asdict(self), **changes})
        return dataclasses.replace(self, **changes)

    def __post_init__(self) -> None:
        self.check()

    def check(self, source: str = "robot") -> None:
        """Raise RobotConfigError for values that make no physical sense (see FIELD_RANGES)."""
        check_robot_fields(dataclasses.asdict(self), source)

    def footprint_cm(self) -> list[list[tuple[float, float]]]:
        """The robot seen from above, as the world builds it: chassis and bumper polygons (cm).

        Body frame (x forward, origin at the middle of the drive axle): the chassis rectangle,
        then the bumper bar with its wings as one closed outline.
        """
        wing = math.radians(self.bumper_wing_angle_deg)
        wing_dx = self.bumper_wing_cm * math.cos(wing)
        wing_dy = self.bumper_wing_cm * math.sin(wing)
        hw, bw, bx = self.chassis_half_width_cm, self.bumper_half_width_cm, self.bumper_x_cm
        back, front = self.chassis_back_cm, self.chassis_front_cm
        chassis = [(back, -hw), (front, -hw), (front, hw), (back, hw)]
        bumper = [(bx - wing_dx, -bw - wing_dy), (bx, -bw), (bx, bw), (bx - wing_dx, bw + wing_dy)]
        return [chassis, bumper]

    @property
    def light_sensor(self) -> int | None:
        """The (first) light sensor's port (``S1`` = 0 .. ``S4`` = 3), or None when there is none."""
        ports = [p.port for p in self.placements if p.kind == "light"]
        return ports[0] if ports else None

    @property
    def placements(self) -> tuple[SensorPlacement, ...]:
        """Every sensor of the robot with its port and position: the ``[[sensors]]`` tables, or
        the flat wiring (touch sensors on the bumper's two halves, the ultrasonic sensor, the
        light sensor if ``light_sensor_port`` is set)."""
        if self.sensors:
            return self.sensors
        found = [
            SensorPlacement(self.left_bumper, "touch", self.bumper_x_cm, 0.0, (("side", "left"),)),
            SensorPlacement(
                self.right_bumper, "touch", self.bumper_x_cm, 0.0, (("side", "right"),)
            ),  # fmt: skip
            SensorPlacement(self.ultrasonic, "ultrasonic", self.sonar_x_cm, self.sonar_y_cm),
        ]
        if self.light_sensor_port:
            found.append(SensorPlacement(self.light_sensor_port - 1, "light", self.light_x_cm,
                                         self.light_y_cm, (("active", self.light_active),)))  # fmt: skip
        return tuple(found)

    @property
    def wheel_circumference_cm(self) -> float:
        """cm travelled per wheel revolution."""
        return math.pi * self.wheel_diameter_cm


def check_field(name: str, value: float, source: str = "robot") -> None:
    """Raise RobotConfigError unless ``value`` is finite and inside FIELD_RANGES[name]."""
    allowed = FIELD_RANGES[name]
    if not (allowed.low <= value <= allowed.high):  # also refuses NaN
        raise RobotConfigError(
            f"{source}: robot parameter '{name}' = {value!r} is out of range: allowed "
            f"{allowed.low:g} to {allowed.high:g} ({allowed.why})"
        )


def check_robot_fields(values: dict[str, Any], source: str = "robot") -> None:
    """Raise RobotConfigError naming the first field of ``values`` outside its allowed range.

    Checks every field in FIELD_RANGES (finite, inside the range), the wiring (motors on OUT_A..
    OUT_C, sensors on S1..S4, no port used twice) and the few relations between fields.
    """
    for name in FIELD_RANGES:
        check_field(name, values[name], source)
    _check_ports(values, MOTOR_PORT_FIELDS, (OUT_A, OUT_B, OUT_C), "OUT_A, OUT_B or OUT_C", source)
    _check_ports(values, SENSOR_PORT_FIELDS, SENSOR_PORTS, "S1..S4 (0..3)", source)
    light = values["light_sensor_port"]
    taken = {values[name]: name for name in SENSOR_PORT_FIELDS}
    if light and light - 1 in taken:
        raise RobotConfigError(
            f"{source}: robot parameter 'light_sensor_port' = {light} (S{light}) is the port of "
            f"'{taken[light - 1]}': each sensor needs a port of its own"
        )
    relations = [
        ("motor_tick_ms", ">=", "substep_ms", values["motor_tick_ms"] >= values["substep_ms"]),
        ("battery_v", ">", "battery_empty_v", values["battery_v"] > values["battery_empty_v"]),
        (
            "bumper_x_cm",
            ">=",
            "chassis_front_cm",
            values["bumper_x_cm"] >= values["chassis_front_cm"],
        ),
        (
            "bumper_half_width_cm",
            ">",
            "bumper_overlap_cm",
            values["bumper_half_width_cm"] > values["bumper_overlap_cm"],
        ),
    ]
    for a, op, b, holds in relations:
        if not holds:
            raise RobotConfigError(
                f"{source}: robot parameter '{a}' ({values[a]:g}) must be {op} '{b}' ({values[b]:g})"
            )


def _check_ports(
    values: dict[str, Any], names: tuple[str, ...], allowed: tuple[int, ...], say: str, source: str
) -> None:
    seen: dict[int, str] = {}
    for name in names:
        port = values[name]
        if port not in allowed:
            raise RobotConfigError(
                f"{source}: robot parameter '{name}' = {port!r} is not a port: use {say}"
            )
        if port in seen:
            raise RobotConfigError(
                f"{source}: '{name}' and '{seen[port]}' are both wired to port {port}: "
                "one device per port"
            )
        seen[port] = name
