"""What the Brick API asks the brick for, as LCP telegrams: a reading's request and its value,
and the SETOUTPUTSTATE of a motor setting.

A reading is a ``(kind, port)`` key: ``("touch", S2)``, ``("analog", S1)`` (a light or sound sensor), ``("tacho", OUT_B)``, ``("us", S4)``,
``("battery", 0)``. ``READ_REQUEST[kind](port)`` is its command; ``READ_VALUE[kind](reply)`` its
value (the sonar's LSREAD reply is finished by :class:`~nxtsim.link.sonar.Sonar`).
"""

from __future__ import annotations

from collections.abc import Callable

from nxtsim.link import lcp

__all__ = ["READ_REQUEST", "READ_VALUE", "motor_command"]

#: the command that reads each kind of reading on a port
READ_REQUEST: dict[str, Callable[[int], lcp.Command]] = {
    "touch": lcp.GetInputValues,
    "analog": lcp.GetInputValues,
    "tacho": lcp.GetOutputState,
    "us": lcp.LsRead,
    "battery": lambda port: lcp.GetBatteryLevel(),
}
#: the value of each kind of reading in its reply (touch: 1 pressed; tacho: degrees; mV)
READ_VALUE: dict[str, Callable[[lcp.Reply], int]] = {
    "touch": lambda reply: 1 if reply.scaled != 0 else 0,
    "analog": lambda reply: reply.scaled,  # percent (PCTFULLSCALE mode): light, sound
    "tacho": lambda reply: reply.rotation_count,
    "battery": lambda reply: reply.millivolts,
}
_BRAKE = lcp.OutputMode.ON | lcp.OutputMode.BRAKE


def motor_command(port: int, power: int, how: str) -> lcp.SetOutputState:
    """SETOUTPUTSTATE for ``how`` = "on" (at ``power``, -100..100), "off" (brake) or "coast"."""
    if how == "on" and power != 0:
        return lcp.SetOutputState(port, power, _BRAKE, 0, 0, lcp.RunState.RUNNING, 0)
    if how == "coast":
        return lcp.SetOutputState(port, 0, lcp.OutputMode.COAST, 0, 0, lcp.RunState.IDLE, 0)
    return lcp.SetOutputState(port, 0, _BRAKE, 0, 0, lcp.RunState.RUNNING, 0)  # off / power 0
