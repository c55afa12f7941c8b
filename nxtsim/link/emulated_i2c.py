"""The emulated brick's low-speed (I2C) ports and the LEGO ultrasonic sensor's registers.

LSWRITE starts a transaction that completes ``I2C_BYTE_MS`` per byte later (brick time);
LSGETSTATUS answers 0x20 PENDING until then, then the bytes ready; LSREAD returns them (and keeps
returning them until the next LSWRITE). Register 0x42 is the distance in cm read from the
simulation at the moment the transaction ran; 0x00 holds the version "V1.0", 0x08 "LEGO", 0x10
"Sonar", 0x14 "10E-2m"; 0x41 (command) and 0x40 (interval) can be written.
"""

from __future__ import annotations

from collections.abc import Callable

from nxtsim.link.direct import US_DISTANCE_REGISTER, US_I2C_ADDRESS, LsWrite, SensorType
from nxtsim.link.telegram import Status
from nxtsim.sim.devices.ultrasonic import US_INFO_REGISTERS

__all__ = ["I2C_BYTE_MS", "US_STRINGS", "I2cPort"]

I2C_BYTE_MS = 1.0  # ms of brick time per byte of a low-speed (I2C) transaction (~9.6 kbit/s)
#: the ultrasonic sensor's identity: per-register strings (read zero padded to the length asked)
US_STRINGS = US_INFO_REGISTERS  # the sonar's identification registers (the device's)
_LOWSPEED_TYPES = (SensorType.LOWSPEED, SensorType.LOWSPEED_9V)


class I2cPort:
    """One sensor port's low-speed state: the ultrasonic sensor's registers and the transaction.

    ``distance()`` reads the simulated sensor (cm) when a transaction covers register 0x42.
    """

    def __init__(self, distance: Callable[[], int]) -> None:
        self.distance = distance
        self.registers = bytearray(0x60)
        self.registers[0x40] = 0x01  # continuous measurement interval
        self.registers[0x41] = 0x02  # command: continuous measurement
        self.ready_at = 0.0  # brick ms when the transaction completes
        self.result: bytes = b""
        self.failed = False  # the last transaction got no acknowledge (wrong address)
        self.busy = False  # the last LSWRITE found the bus busy
        self.pending_left = 0  # extra PENDING answers still owed (fault)

    def write(
        self, c: LsWrite, sensor_type: int, now_ms: float, busy: bool, extra_pending: int
    ) -> int:
        """Start the transaction of LSWRITE ``c`` at brick time ``now_ms``; its status."""
        if sensor_type not in _LOWSPEED_TYPES:
            return Status.BUS_ERROR  # not configured as a low-speed port
        if busy:
            self.busy, self.result = True, b""
            return Status.CHANNEL_BUSY
        self.busy = False
        self.ready_at = now_ms + I2C_BYTE_MS * (len(c.data) + c.rx_length + 1)
        self.pending_left = extra_pending
        address, payload = c.data[0], c.data[1:]
        self.failed = address != US_I2C_ADDRESS
        self.result = b""
        if self.failed or not payload:
            return Status.SUCCESS
        reg = payload[0]
        if len(payload) > 1:  # a register write
            self.registers[reg : reg + len(payload) - 1] = payload[1:]
            del self.registers[0x60:]
        if c.rx_length:
            if reg <= US_DISTANCE_REGISTER < reg + c.rx_length:
                self.registers[US_DISTANCE_REGISTER] = max(0, min(255, int(self.distance())))
            if reg in US_STRINGS:  # identity strings: each register address reads its own string
                self.result = US_STRINGS[reg].ljust(c.rx_length, b"\0")[: c.rx_length]
            else:
                self.result = bytes(self.registers[reg : reg + c.rx_length]).ljust(
                    c.rx_length, b"\0"
                )
        return Status.SUCCESS

    def status(self, now_ms: float) -> int:
        """LSGETSTATUS / LSREAD status at brick time ``now_ms``."""
        if self.busy:
            return Status.CHANNEL_BUSY
        if self.failed:
            return Status.BUS_ERROR
        if now_ms < self.ready_at:
            return Status.PENDING
        if self.pending_left > 0:
            self.pending_left -= 1
            return Status.PENDING
        return Status.SUCCESS
