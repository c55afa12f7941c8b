"""A real NXT on a USB cable, through pyusb and the system's libusb: skipped when none is plugged in
(pyusb finds no 0694:0002, has no libusb backend, or sees no USB bus).

Run it with the brick switched on and plugged in: ``python -m pytest tests/link/test_usb_real.py -v``.
It reads the brick (battery, sleep limit, encoders, file list) and turns motor B for half a second
at power 30: lift the robot first.
"""

from __future__ import annotations

import pytest

from nxtsim import OUT_B
from nxtsim.cli import main
from nxtsim.errors import LinkError
from nxtsim.link.serial_brick import SerialBrick
from nxtsim.link.usb import BACKEND_ENV, find_bricks


@pytest.fixture
def real_brick(monkeypatch):
    """The serial number of the one real NXT on USB, or a skip saying why there is none."""
    monkeypatch.delenv(BACKEND_ENV, raising=False)  # the system's libusb, never a stand-in
    try:
        bricks = find_bricks()
    except LinkError as exc:
        pytest.skip(f"no USB to search: {exc}")
    if not bricks:
        pytest.skip("no NXT (0694:0002) plugged in")
    usable = [b for b in bricks if b.serial]
    if not usable:
        pytest.fail(f"an NXT is plugged in but cannot be opened: {bricks[0].problem}")
    return usable[0].serial


def test_a_real_brick_answers_over_usb(real_brick, capsys) -> None:
    brick = SerialBrick(f"usb:{real_brick}", ultrasonic=None, warn=lambda text: None)
    try:
        assert 4000 < brick.battery_level() < 10500  # mV: six AA cells or the rechargeable pack
        assert brick.sleep_limit_ms is not None and brick.sleep_limit_ms >= 0
        before = brick.motor_rotation_count(OUT_B)
        brick.on_fwd(OUT_B, 30)
        brick.wait(500)
        brick.off(OUT_B)
        brick.wait(200)
        assert brick.motor_rotation_count(OUT_B) != before  # a motor on B turned
    finally:
        brick.close()
    assert main(["fetch", "--list", "--brick", f"usb:{real_brick}"]) == 0
    assert "file(s) matching" in capsys.readouterr().out
    assert main(["bricks"]) == 0
    assert f"usb:{real_brick}" in capsys.readouterr().out
