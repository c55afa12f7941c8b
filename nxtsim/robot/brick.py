"""The Brick API: the one interface a controller sees, NXC-flavoured, integers in and out.

``SimBrick`` implements it on the physics world (:mod:`nxtsim.sim.world`); ``SerialBrick``
(:mod:`nxtsim.link.serial_brick`) implements it on a real NXT through LEGO direct commands. A controller
written against :class:`Brick` runs unchanged on both.

Units, as on the brick: power -100..100 (percent), degrees, centimetres, millivolts, milliseconds.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from nxtsim.robot.firmware import US_DISTANCE_REGISTER, US_I2C_ADDRESS

__all__ = [
    "Brick",
    "US_NO_ECHO",
    "US_I2C_ADDRESS",
    "US_DISTANCE_REGISTER",
    "US_DISTANCE_QUERY",
]

#: what ``sensor_us`` returns when no echo comes back (cm)
US_NO_ECHO = 255
#: the low-speed (I2C) bytes that ask the ultrasonic sensor for its distance: address, register
US_DISTANCE_QUERY = bytes((US_I2C_ADDRESS, US_DISTANCE_REGISTER))


@runtime_checkable
class Brick(Protocol):
    """What a controller may call. Names follow NXC (``OnFwd`` -> ``on_fwd``)."""

    def on_fwd(self, port: int, power: int) -> None:
        """Run the motor(s) on ``port`` forward at ``power`` (0..100 %)."""

    def on_rev(self, port: int, power: int) -> None:
        """Run the motor(s) on ``port`` backward at ``power`` (0..100 %)."""

    def off(self, port: int) -> None:
        """Stop the motor(s) on ``port`` with the brake (short-circuited windings)."""

    def coast(self, port: int) -> None:
        """Cut the power of the motor(s) on ``port``; they roll freely (NXC ``Float``/``Coast``)."""

    def wait(self, ms: int) -> None:
        """Let ``ms`` milliseconds pass (simulated time on SimBrick, real time on a real brick)."""

    def motor_rotation_count(self, port: int) -> int:
        """Integer degrees the motor on a single ``port`` turned since its last reset."""

    def reset_rotation_count(self, port: int) -> None:
        """Set the rotation count of the motor(s) on ``port`` to zero."""

    def sensor(self, port: int) -> int:
        """The sensor on ``port`` as NXC's ``Sensor()``: a touch sensor 1 pressed, 0 released;
        a light sensor its light in percent, 0..100."""

    def sensor_us(self, port: int) -> int:
        """The ultrasonic sensor on ``port``: integer cm, 255 when there is no echo."""

    def battery_level(self) -> int:
        """The battery voltage in mV (the brick reports it in steps of about 14 mV)."""

    def current_tick(self) -> int:
        """Milliseconds since the brick started."""
