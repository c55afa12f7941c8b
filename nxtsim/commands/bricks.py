"""``nxtsim bricks``: the NXTs on USB and the serial ports a paired NXT may be on.

USB: every device 0694:0002, by serial number (the brick's Bluetooth address) and, when the brick
answers GETDEVICEINFO, its name; a brick that cannot be opened is shown with the reason
(permission: the udev rule of docs/real-robot.md). Serial: the Bluetooth rfcomm devices
(``/dev/rfcomm*``), the ports pyserial lists that are Bluetooth or name an NXT, and, with
``--all``, every serial port. Each line starts with the ``--brick`` value that uses it. When there
is nothing at all, one line says so and what to do. pyusb is imported only here, in ``run``.
"""

from __future__ import annotations

import argparse
import glob

NAME = "bricks"
HELP = "list the NXTs on USB and the serial ports of paired NXTs (Bluetooth)"

__all__ = ["NAME", "HELP", "add_arguments", "run", "serial_ports", "usb_lines", "report"]

#: one line when nothing is found
NOTHING_FOUND = (
    "no NXT found: none on USB and no Bluetooth serial port; plug the brick in with its USB "
    "cable (Linux: the udev rule of docs/real-robot.md) or pair and bind it over Bluetooth"
)
_BLUETOOTH_WORDS = ("bluetooth", "rfcomm", "nxt")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--all", action="store_true", help="list every serial port, not only Bluetooth ones"
    )
    parser.add_argument(
        "--no-names",
        action="store_true",
        help="do not open the USB bricks to ask their names (GETDEVICEINFO)",
    )


def serial_ports(all_ports: bool = False) -> list[tuple[str, str]]:
    """``(device, description)`` of the serial ports a paired NXT may be on (all, with
    ``all_ports``): rfcomm devices, and what pyserial's ``list_ports`` finds."""
    found: dict[str, str] = {}
    for device in sorted(glob.glob("/dev/rfcomm*")) + sorted(glob.glob("/dev/tty.*NXT*")):
        found[device] = "Bluetooth serial port"
    try:
        from serial.tools import list_ports
    except ImportError:  # pragma: no cover - pyserial is a dependency
        list_ports = None
    for port in list_ports.comports() if list_ports is not None else ():
        text = f"{port.device} {port.description} {port.hwid}".lower()
        if all_ports or any(word in text for word in _BLUETOOTH_WORDS):
            desc = port.description if port.description not in ("", "n/a") else "serial port"
            found.setdefault(port.device, desc)
    return sorted(found.items())


def usb_lines(names: bool = True, backend=None) -> list[str]:  # noqa: ANN001 - a pyusb backend
    """One line per NXT on USB; LinkError if USB cannot be searched (no pyusb or libusb)."""
    from nxtsim.link.device_info import device_info
    from nxtsim.link.usb import UsbTransport, find_bricks

    lines = []
    for brick in find_bricks(backend):
        if brick.serial is None:
            lines.append(f"  usb ({brick.where}): {brick.problem}")
            continue
        text = f"  {brick.spec:<18s}"
        if names:
            try:
                transport = UsbTransport(brick, timeout=0.5, reset=False)
            except Exception as exc:  # noqa: BLE001 - one brick's trouble is shown, not raised
                text += f" cannot open it: {exc}"
            else:
                try:
                    info = device_info(transport)
                finally:
                    transport.close()
                text += (
                    f" name {info.name!r}, {info.free_flash_bytes} bytes of flash free"
                    if info
                    else " (no name: the brick did not answer GETDEVICEINFO)"
                )
        lines.append(f"{text}  [{brick.where}]")
    return lines


def report(usb: list[str], usb_error: str | None, ports: list[tuple[str, str]]) -> list[str]:
    """The lines ``nxtsim bricks`` prints (one when there is nothing)."""
    if not usb and not ports:
        return [NOTHING_FOUND + (f" (USB: {usb_error})" if usb_error else "")]
    out = ["NXTs on USB:"]
    if usb_error:
        out.append(f"  cannot search USB: {usb_error}")
    out += usb or ([] if usb_error else ["  none"])
    out.append("Serial ports:")
    out += [f"  serial:{device:<20s} {desc}" for device, desc in ports] or ["  none"]
    return out


def run(args: argparse.Namespace) -> int:
    from nxtsim.errors import LinkError

    usb_error = None
    try:
        usb = usb_lines(names=not args.no_names)
    except LinkError as exc:
        usb, usb_error = [], str(exc)
    ports = serial_ports(all_ports=args.all)
    for line in report(usb, usb_error, ports):
        print(line)
    return 0
