"""Where each robot figure comes from: sourced, estimated (with a range), or a setting.

Every field of :class:`~nxtsim.robot.spec.RobotSpec` is in exactly one of the tables below (a test
checks it, and that docs/physics.md says the same):

* :data:`SOURCED` -- a published figure, a part's dimension, a build fact or a measurement,
  with its source;
* :data:`ESTIMATED` -- no source was found: the value is reasoned from the parts, and its
  plausible range is carried as uncertainty: ``nxtsim reproduce --vary`` draws every one of them
  from its range for each run (:mod:`nxtsim.analysis.vary`), and a real robot's log settles
  them (``nxtsim calibrate``);
* :data:`SETTINGS` -- not a property of the robot: integration settings, the wiring, and the
  light sensor the paper's robot does not carry.

The ranges are the ones docs/physics.md documents (DESIGN 6, "Honest physics": a default has a
source or is labelled an estimate with a range).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Estimate", "SOURCED", "ESTIMATED", "SETTINGS", "estimated_fields"]


class Estimate(NamedTuple):
    """An estimated field's plausible range (inclusive, in the field's unit) and the reasoning."""

    low: float
    high: float
    why: str


_PHOTOS = "read from the course's build photos"

#: field -> its source
SOURCED: dict[str, str] = {
    "wheel_diameter_cm": "LEGO 56 x 26 tyre",
    "track_cm": "paper 4.1: two driving wheels separated 11 cm",
    "chassis_half_width_cm": "the track plus the tyres' width (11 + 2.6 cm)",
    "bumper_half_width_cm": "build facts: the 15-module beam, 15 x 0.8 cm",
    "sonar_y_cm": "build facts: the sonar is centred on the brick",
    "mass_kg": "Castor Bot 600-624 g, plus the bar and the sonar",
    "motor_gain_left": "the reference motor: the gains are relative to it",
    "battery_empty_v": "6 x AA at 1.1 V a cell (Energizer runtime data)",
    "battery_capacity_mah": "AA alkaline cells (Energizer runtime data)",
    "battery_internal_ohm": "6 x AA at ~0.15 ohm a cell (Energizer data)",
    "battery_step_mv": "the firmware's battery resolution",
    "sonar_gain": "measured fit, reading = 0.976 d + 1.9 cm (jasonatwood.io)",
    "sonar_offset_cm": "measured fit (jasonatwood.io)",
    "sonar_sigma_cm": "measured fit (jasonatwood.io)",
    "sonar_range_cm": "LEGO data: no echo past ~2 m",
    "sonar_min_cm": "LEGO data: unreliable under ~6 cm",
    "sonar_period_ms": "LEGO data: ~20 Hz",
    "command_latency_ms": "the paper's NXC programs run on the brick: no link",
}

#: field -> its plausible range (the default inside it) and why
ESTIMATED: dict[str, Estimate] = {
    "chassis_back_cm": Estimate(-14.0, -10.0, _PHOTOS + ": the caster end"),
    "chassis_front_cm": Estimate(3.0, 6.0, _PHOTOS + ": the motors and the upright brick"),
    "bumper_x_cm": Estimate(8.0, 10.0, _PHOTOS + ": the bar 8-10 cm ahead of the axle"),
    "bumper_wing_cm": Estimate(3.0, 4.5, _PHOTOS + ": 17-18 cm wide overall"),
    "bumper_wing_angle_deg": Estimate(30.0, 60.0, _PHOTOS + ": angled back"),
    "bumper_tail_cm": Estimate(0.0, 3.0, _PHOTOS + ": short wings going back"),
    "bumper_overlap_cm": Estimate(
        1.2, 2.5, "half the buttons' spacing: two 3-module sensors side by side, or a little apart"
    ),
    "touch_force_n": Estimate(0.5, 2.0, "no published click force found"),
    "caster_x_cm": Estimate(-12.0, -8.0, _PHOTOS + ": the caster at the back"),
    "sonar_x_cm": Estimate(-3.0, 3.0, _PHOTOS + ": above the axle, within a few cm"),
    "axle_load_fraction": Estimate(0.6, 0.8, "the brick and motors sit on the axle"),
    "wheel_mu": Estimate(0.6, 1.0, "rubber on a table: no measurement"),
    "caster_rolling_mu": Estimate(0.02, 0.1, "a swivel caster: no measurement"),
    "wall_friction": Estimate(0.2, 0.6, "LEGO ABS on a painted or wooden wall: no measurement"),
    "motor_speed_per_volt_dps": Estimate(
        97.0,
        125.0,
        "the course's note 'above 700 degrees in 1 s at power 100' is a lower bound (97); "
        "Hurbain and leJOS put the no-load speed 15-35 % above it, the load takes some back",
    ),
    "motor_deadband_v": Estimate(0.5, 1.2, "no measurement (nxtsim calibrate fits it)"),
    "motor_time_constant_ms": Estimate(20.0, 100.0, "a guess: the NXT motor's lag, tens of ms"),
    "brake_time_constant_ms": Estimate(10.0, 30.0, "NXT brake behaviour: no measurement"),
    "coast_time_constant_ms": Estimate(80.0, 200.0, "NXT float behaviour: no measurement"),
    "motor_gain_right": Estimate(
        0.98, 1.0, "paper 5.2.4 says the robot drifts right; by how much is not given"
    ),
    "motor_deadband_extra_right_v": Estimate(0.0, 0.12, "the drift's growth as the battery sags"),
    "motor_noise": Estimate(0.0, 0.01, "step-to-step spread: no measurement"),
    "motor_current_a": Estimate(0.18, 0.52, "NXT current figures, +-50 %"),
    "motor_idle_current_a": Estimate(0.03, 0.09, "NXT current figures, +-50 %"),
    "brick_current_a": Estimate(0.03, 0.09, "NXT current figures, +-50 %"),
    "battery_v": Estimate(9.0, 9.6, "6 fresh AA cells; the paper does not say how fresh"),
    "sonar_cone_deg": Estimate(20.0, 30.0, "LEGO data and NXT forums: 20-30 degrees"),
    "sonar_max_incidence_deg": Estimate(30.0, 40.0, "NXT forums: echoes lost past 30-40 degrees"),
    "sonar_dropout": Estimate(0.0, 0.02, "'rare dropouts' (NXT forums): no rate published"),
    "sonar_read_ms": Estimate(
        15, 30, "NXC's SensorUS: a 15 ms wait, the I2C request, 15 ms polls: 15-30 ms"
    ),
}

#: field -> why it is not a property of the course robot to vary
SETTINGS: dict[str, str] = {
    "sonar_rays": "how finely the cone is sampled",
    "substep_ms": "physics integration",
    "motor_tick_ms": "physics integration (the motors' control period)",
    "left_motor": "the course's wiring",
    "right_motor": "the course's wiring",
    "left_bumper": "the course's wiring",
    "right_bumper": "the course's wiring",
    "ultrasonic": "the course's wiring",
    "sensors_extra": "reserved",
    "sensors": "a robot file's [[sensors]] tables: which sensors, where (the flat wiring when empty)",
    **{
        name: "the light sensor: not on the paper's robot (light_sensor_port 0)"
        for name in (
            "light_sensor_port",
            "light_x_cm",
            "light_y_cm",
            "light_spot_cm",
            "light_active",
            "light_dark_pct",
            "light_gain_pct",
            "light_ambient_dark_pct",
            "light_ambient_gain_pct",
            "light_sigma_pct",
        )
    },
}


def estimated_fields(pinned: set[str] | frozenset[str] = frozenset()) -> list[str]:
    """The estimated fields in a fixed order, less those ``pinned`` (set by a robot file)."""
    return [name for name in ESTIMATED if name not in pinned]
