"""The vocabulary of the LEGO NXT firmware 1.29, defined once for every face of the brick.

The Simulation's Brick, the LCP emulator, SerialBrick and the bytecode VM all speak these numbers.
They are published facts: the LEGO MINDSTORMS NXT Communication Protocol and Direct Commands
documents (sensor types and modes, output modes, regulation modes, run states, as SETINPUTMODE,
SETOUTPUTSTATE and their replies carry them), the NXT Executable File Specification (the field
numbers of the output and input modules that the ``getout``/``setout``/``getin``/``setin``
instructions address) and the firmware's own headers (``c_output.iom``, ``c_input.iom``,
``c_input.c``: the update flags, the ADC's 10 bits, the light and sound sensors' spans, the boolean
threshold). Only :mod:`nxtsim.errors` may be imported here (the robot layer).
"""

from __future__ import annotations

from enum import IntEnum, IntFlag
from typing import NamedTuple

__all__ = [
    "SensorType",
    "SensorMode",
    "MODE_MASK",
    "SLOPE_MASK",
    "OutputMode",
    "RegulationMode",
    "RunState",
    "UpdateFlag",
    "OutputField",
    "InputField",
    "AD_MAX",
    "TOUCH_RAW_PRESSED",
    "TOUCH_RAW_RELEASED",
    "BOOLEAN_TRUE_AT_OR_BELOW",
    "US_I2C_ADDRESS",
    "US_DISTANCE_REGISTER",
    "INVALID_RELOAD_MS",
    "INVALID_RELOAD_SOUND_MS",
    "LIGHT_SPAN",
    "SOUND_SPAN",
    "AnalogSpan",
    "normalize",
    "scale",
]


class SensorType(IntEnum):
    """An input port's sensor type (SETINPUTMODE byte 3, the input module's ``Type`` field)."""

    NO_SENSOR = 0x00
    SWITCH = 0x01  # the touch sensor
    TEMPERATURE = 0x02  # the RCX temperature sensor
    REFLECTION = 0x03  # the RCX light sensor
    ANGLE = 0x04  # the RCX rotation sensor
    LIGHT_ACTIVE = 0x05  # the NXT light sensor, LED on
    LIGHT_INACTIVE = 0x06  # the NXT light sensor, LED off
    SOUND_DB = 0x07  # the NXT sound sensor, flat weighting
    SOUND_DBA = 0x08  # the NXT sound sensor, A-weighting
    CUSTOM = 0x09
    LOWSPEED = 0x0A  # an I2C sensor, unpowered
    LOWSPEED_9V = 0x0B  # an I2C sensor powered at 9 V (the ultrasonic sensor)
    HIGHSPEED = 0x0C  # port 4's RS-485 line
    COLORFULL = 0x0D  # the NXT 2.0 colour sensor (firmware 1.28 and later)
    COLORRED = 0x0E
    COLORGREEN = 0x0F
    COLORBLUE = 0x10
    COLORNONE = 0x11
    COLOREXIT = 0x12


class SensorMode(IntEnum):
    """An input port's mode (SETINPUTMODE byte 4): the top three bits pick what ``scaled`` is,
    the low five bits are the slope of the dynamic boolean (0: absolute thresholds)."""

    RAW = 0x00
    BOOLEAN = 0x20
    TRANSITIONCNT = 0x40
    PERIODCOUNTER = 0x60
    PCTFULLSCALE = 0x80
    CELSIUS = 0xA0
    FAHRENHEIT = 0xC0
    ANGLESTEP = 0xE0


MODE_MASK = 0xE0  #: the mode bits of a sensor mode
SLOPE_MASK = 0x1F  #: the slope bits of a sensor mode


class OutputMode(IntFlag):
    """SETOUTPUTSTATE mode bits (the output module's ``Mode`` field); 0 lets the motor coast."""

    COAST = 0x00
    MOTORON = 0x01
    BRAKE = 0x02  # short the windings between PWM pulses
    REGULATED = 0x04  # regulate as ``RegulationMode`` says
    ON = 0x01  # the LCP documents' short name of MOTORON


class RegulationMode(IntEnum):
    """SETOUTPUTSTATE regulation mode (the output module's ``RegMode`` field)."""

    IDLE = 0x00
    MOTOR_SPEED = 0x01  # hold the speed whatever the load (OnFwdReg)
    MOTOR_SYNC = 0x02  # keep two motors' counts together, with a turn ratio (OnFwdSync)
    SPEED = 0x01  # short names
    SYNC = 0x02


class RunState(IntEnum):
    """SETOUTPUTSTATE run state (the output module's ``RunState`` field)."""

    IDLE = 0x00
    RAMPUP = 0x10
    RUNNING = 0x20
    RAMPDOWN = 0x40
    RAMP_UP = 0x10  # the spelling nxtsim used before
    RAMP_DOWN = 0x40


class UpdateFlag(IntFlag):
    """The output module's ``UpdateFlags`` bits: what the firmware applies on its next pass."""

    UPDATE_MODE = 0x01
    UPDATE_SPEED = 0x02
    UPDATE_TACHO_LIMIT = 0x04
    RESET_COUNT = 0x08  # TachoCount (and the limit's origin)
    UPDATE_PID_VALUES = 0x10
    RESET_BLOCK_COUNT = 0x20  # BlockTachoCount
    RESET_ROTATION_COUNT = 0x40  # RotationCount
    PENDING_UPDATES = 0x80


class OutputField(IntEnum):
    """Field numbers of an output port in the ``getout``/``setout`` instructions."""

    UPDATE_FLAGS = 0
    OUTPUT_MODE = 1
    POWER = 2
    ACTUAL_SPEED = 3
    TACHO_COUNT = 4
    TACHO_LIMIT = 5
    RUN_STATE = 6
    TURN_RATIO = 7
    REG_MODE = 8
    OVERLOAD = 9
    REG_P_VALUE = 10
    REG_I_VALUE = 11
    REG_D_VALUE = 12
    BLOCK_TACHO_COUNT = 13
    ROTATION_COUNT = 14


class InputField(IntEnum):
    """Field numbers of an input port in the ``getin``/``setin`` instructions."""

    TYPE = 0
    INPUT_MODE = 1
    RAW_VALUE = 2
    NORMALIZED_VALUE = 3
    SCALED_VALUE = 4
    INVALID_DATA = 5


AD_MAX = 1023  #: the input ports' 10-bit ADC: raw counts 0..1023 (full scale = nothing pulls down)
TOUCH_RAW_PRESSED = 183  #: raw counts of a closed touch switch (its resistor against the pull-up)
TOUCH_RAW_RELEASED = AD_MAX  #: raw counts of an open one
#: the absolute boolean (slope 0): a normalized value at or below 45 % of full scale is true
BOOLEAN_TRUE_AT_OR_BELOW = AD_MAX * 45 // 100
US_I2C_ADDRESS = 0x02  #: the LEGO ultrasonic sensor's I2C address (8-bit form)
US_DISTANCE_REGISTER = 0x42  #: its register holding the first echo's distance (cm)
INVALID_RELOAD_MS = 20  #: ms a port reports InvalidData after a type change (c_input.c)
INVALID_RELOAD_SOUND_MS = 300  #: the same for the sound sensor's types


class AnalogSpan(NamedTuple):
    """An analog sensor's span as the firmware normalises it (inverted): its zero in raw counts
    and the span as a percent of full scale."""

    zero: int
    pct_dyn: int


def _span(zero_mv: int, full_mv: int) -> AnalogSpan:
    """The firmware's span in its own integers: 5000 mV over 1023 counts taken as 4 mV a count."""
    zero = zero_mv // (5000 // AD_MAX)
    full = AD_MAX * full_mv // 5000
    return AnalogSpan(zero, (full - zero) * 100 // AD_MAX)


LIGHT_SPAN = _span(800, 4400)  #: the NXT light sensor: 200 counts, 68 %
SOUND_SPAN = _span(650, 4980)  #: the NXT sound sensor: 162 counts, 83 %

_SPANS = {
    SensorType.LIGHT_ACTIVE: LIGHT_SPAN,
    SensorType.LIGHT_INACTIVE: LIGHT_SPAN,
    SensorType.SOUND_DB: SOUND_SPAN,
    SensorType.SOUND_DBA: SOUND_SPAN,
}


def normalize(sensor_type: int, raw: int) -> int:
    """The firmware's normalized value (0..1023) of ``raw`` ADC counts on a port of
    ``sensor_type``: the light and sound sensors are taken over their span and inverted (more
    light or sound, higher); a switch and the other analog types keep the raw count."""
    span = _SPANS.get(sensor_type)
    if span is None:
        return max(0, min(AD_MAX, raw))
    value = max(0, raw - span.zero) * 100 // span.pct_dyn
    return AD_MAX - min(AD_MAX, value)


def scale(sensor_mode: int, normalized: int) -> int | None:
    """The scaled value of a port in ``sensor_mode`` from its normalized value, as the firmware
    computes it in the stateless modes (RAW: the normalized value; BOOLEAN: 1 at or below 45 % of
    full scale; PCTFULLSCALE: 0..100). None for the modes that count edges or convert to degrees,
    which nxtsim does not model."""
    mode = sensor_mode & MODE_MASK
    if mode == SensorMode.RAW:
        return normalized
    if mode == SensorMode.BOOLEAN:
        return 1 if normalized <= BOOLEAN_TRUE_AT_OR_BELOW else 0
    if mode == SensorMode.PCTFULLSCALE:
        return normalized * 100 // AD_MAX
    return None
