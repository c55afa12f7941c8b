"""nxt-python's own tools and backends against the emulated brick, as a user runs them.

``nxt-test`` and ``nxt-screenshot`` run as subprocesses at their defaults, finding the brick
through nxt-python's configuration file (``~/.nxt-python.conf`` in a temporary HOME) on
``nxtsim serve --pty``; ``find(name=...)``, the socket backend on ``serve --tcp`` and the usual
run / sleep / idle are checked with nxt-python as the client. nxt-python (GPL) is a test
dependency only.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import nxtsim
from nxtsim.link.emulator import EmulatedNxt, EmulatorServer

nxt_locator = pytest.importorskip("nxt.locator", reason="nxt-python is not installed")
nxt_socket = pytest.importorskip("nxt.backend.socket")
nxt_motor = pytest.importorskip("nxt.motor")
nxt_error = pytest.importorskip("nxt.error")
PIL_Image = pytest.importorskip("PIL.Image")

BIN = Path(sys.executable).parent
HERE = Path(__file__).parent


def _tool(name: str) -> str:
    path = BIN / name
    if not path.exists():
        found = shutil.which(name)
        if found is None:
            pytest.skip(f"{name} (nxt-python's tool) is not installed")
        return found
    return str(path)


def _home_with_config(tmp_path: Path, device: str) -> dict[str, str]:
    """An environment whose HOME holds nxt-python's configuration: the devfile backend on
    ``device``, the way a user points it at ``/dev/rfcomm0``."""
    home = tmp_path / "home"
    home.mkdir()
    (home / ".nxt-python.conf").write_text(
        f"[default]\nbackends = devfile\nfilename = {device}\n", encoding="utf-8"
    )
    env = dict(os.environ, HOME=str(home))
    env.pop("PYTHONPATH", None)  # the tools are nxt-python's, not nxtsim's
    return env


@pytest.fixture
def serve_pty():
    """``nxtsim serve --pty`` as a subprocess; yields the device path."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", "serve", "--pty"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 30.0)
        assert ready, "nxtsim serve printed nothing within 30 s"
        line = proc.stdout.readline()
        assert line.startswith("device: "), line
        yield line.split(": ", 1)[1].strip()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)


@pytest.mark.slow
def test_nxt_test_and_nxt_screenshot_pass_against_nxtsim_serve(serve_pty, tmp_path) -> None:
    env = _home_with_config(tmp_path, serve_pty)
    for args in (["--no-sound"], []):  # the sound test plays four tones and waits for them
        run = subprocess.run(
            [_tool("nxt-test"), *args], cwd=tmp_path, env=env, capture_output=True, text=True,
            timeout=60,
        )  # fmt: skip
        assert run.returncode == 0, run.stderr
        out = run.stdout
        assert "NXT brick name: NXT" in out and "Host address: 00:16:53:" in out
        assert "Protocol version 1.124" in out and "Firmware version 1.29" in out
        mv = int(out.split("Battery level ")[1].split()[0])
        assert 8000 < mv < 9700
    assert "Play test sound...done." in out
    shot = tmp_path / "screen.png"
    run = subprocess.run(
        [_tool("nxt-screenshot"), str(shot)], cwd=tmp_path, env=env, capture_output=True,
        text=True, timeout=60,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    with PIL_Image.open(shot) as img:
        assert img.size == (100, 64)
        assert set(img.convert("L").tobytes()) == {255}  # no program has drawn: a blank screen


@pytest.mark.slow
def test_nxt_test_through_the_socket_backend_on_nxtsim_serve_tcp(tmp_path) -> None:
    """``nxtsim serve --tcp 0``, and nxt-python's ``nxt-test`` configured for its socket backend
    (the protocol of ``nxt-server``) at that port."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "nxtsim", "serve", "--tcp", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 30.0)
        assert ready, "nxtsim serve printed nothing within 30 s"
        line = proc.stdout.readline()
        assert line.startswith("tcp: "), line
        host, port = line.split(": ", 1)[1].strip().rsplit(":", 1)
        home = tmp_path / "home"
        home.mkdir()
        (home / ".nxt-python.conf").write_text(
            f"[default]\nbackends = socket\nserver_host = {host}\nserver_port = {port}\n",
            encoding="utf-8",
        )
        env = dict(os.environ, HOME=str(home))
        env.pop("PYTHONPATH", None)
        run = subprocess.run(
            [_tool("nxt-test"), "--no-sound"], cwd=tmp_path, env=env, capture_output=True,
            text=True, timeout=60,
        )  # fmt: skip
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
    assert run.returncode == 0, run.stderr
    assert "NXT brick name: NXT" in run.stdout and "Firmware version 1.29" in run.stdout


@pytest.mark.slow
def test_nxt_screenshot_shows_the_running_programs_lcd(tmp_path) -> None:
    from nxtsim.vm.program import make_program_runner

    sim = nxtsim.Simulation(arena="A", seed=0)
    nxt = EmulatedNxt(sim, log=lambda text: None)
    nxt.program_runner = make_program_runner(sim.brick, seed=0)
    nxt.files.files["lcd_hello.rxe"] = (HERE.parent / "nxc" / "lcd_hello.rxe").read_bytes()
    server = EmulatorServer(nxt).start()
    try:
        with nxt.lock:
            nxt.handle(bytes((0x00, 0x00)) + b"lcd_hello.rxe".ljust(20, b"\0"))
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with nxt.lock:
                if nxt.program is not None and nxt.program[1].vm.sys.lcd.updates >= 2:
                    break
            time.sleep(0.05)
        shot = tmp_path / "lcd.png"
        env = _home_with_config(tmp_path, server.device)
        run = subprocess.run(
            [_tool("nxt-screenshot"), str(shot)], cwd=tmp_path, env=env,
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert run.returncode == 0, run.stderr
        with nxt.lock:
            expected = nxt.program[1].vm.sys.lcd.image(1)
    finally:
        server.stop()
    with PIL_Image.open(shot) as img:
        got = [v < 128 for v in img.convert("L").tobytes()]
    want = [v < 128 for v in expected.convert("L").tobytes()]
    assert sum(got) > 100  # "HELLO NXT" and a rectangle are on the screen
    assert got == want  # pixel for pixel what the program drew


def test_find_by_name_uses_getdeviceinfo() -> None:
    sim = nxtsim.Simulation(arena="A", seed=0)
    nxt = EmulatedNxt(sim, log=lambda text: None)
    nxt.set_brick_name(b"Robo3")
    server = EmulatorServer(nxt).start()
    try:
        brick = nxt_locator.find(name="Robo3", backends=["devfile"], filename=server.device)
        try:
            assert brick.get_device_info()[0] == "Robo3"
            brick.set_brick_name("Robo4")
        finally:
            brick.close()
        with pytest.raises(nxt_locator.BrickNotFoundError):
            nxt_locator.find(name="Robo3", backends=["devfile"], filename=server.device)
    finally:
        server.stop()
    assert nxt.brick_name == b"Robo4" and nxt.counts["GETDEVICEINFO"] >= 3


@pytest.mark.slow
def test_nxt_pythons_socket_backend_on_tcp(tmp_path) -> None:
    sim = nxtsim.Simulation(arena="A", seed=3)
    sim.place_robot(35.0, 30.0, 90.0)
    nxt = EmulatedNxt(sim, log=lambda text: None)
    server = EmulatorServer(nxt, pty=False).start()
    host, port = server.tcp_address
    try:
        brick = next(nxt_socket.get_backend().find(server_host=host, server_port=port))
        try:
            assert brick._sock.type == "ipbluetooth"
            assert 8000 < brick.get_battery_level() < 9700
            assert brick.get_firmware_version() == ((1, 124), (1, 29))
            left, right = brick.get_motor(nxt_motor.Port.C), brick.get_motor(nxt_motor.Port.B)
            left.run(60)  # two no-reply telegrams back to back on one TCP stream
            right.run(60)
            time.sleep(0.5)
            left.idle()
            right.idle()
            turned = right.get_tacho().rotation_count, left.get_tacho().rotation_count
            data = bytes(range(200))  # several WRITE telegrams of the socket's 60-byte blocks
            with brick.open_file("t.log", "wb", len(data)) as f:
                f.write(data)
            with brick.open_file("t.log", "rb") as f:
                back = f.read()
            with pytest.raises(nxt_error.NoActiveProgramError):
                brick.message_write(0, b"hi")
        finally:
            brick.close()
    finally:
        server.stop()
    assert server.error is None, server.error
    assert all(t > 150 for t in turned), turned
    assert back == data and nxt.files.files["t.log"] == data


@pytest.mark.slow
def test_run_sleep_idle_moves_the_motor_as_a_brick_does() -> None:
    """nxt-python's usual ``m.run(80); time.sleep(1); m.idle()``: the brick's clock runs while
    the client sleeps, and the wheel turns what the Simulation turns in the same time."""
    ref = nxtsim.Simulation(arena="A", seed=3)
    ref.place_robot(35.0, 20.0, 90.0)
    ref.brick.on_fwd(1, 80)
    ref.brick.wait(1000)
    ref.brick.coast(1)
    ref.brick.wait(500)
    expected = ref.brick.motor_rotation_count(1)

    import nxt.backend.devfile as devfile

    sim = nxtsim.Simulation(arena="A", seed=3)
    sim.place_robot(35.0, 20.0, 90.0)
    nxt = EmulatedNxt(sim, log=lambda text: None)
    server = EmulatorServer(nxt).start()
    try:
        brick = next(devfile.get_backend().find(filename=server.device))
        try:
            m = brick.get_motor(nxt_motor.Port.B)
            t0 = time.monotonic()
            m.run(80)
            time.sleep(1)
            m.idle()
            ran_s = time.monotonic() - t0
            time.sleep(0.5)  # it coasts to a stop
            tacho = m.get_tacho()
            turned = tacho.rotation_count
        finally:
            brick.close()
    finally:
        server.stop()
    assert expected > 500  # a brick turns ~600 degrees in 1 s at power 80
    # the client's own run/idle took ran_s (a little over 1 s): the wheel ran that long
    assert abs(turned - expected * ran_s) < 0.12 * expected, (turned, expected, ran_s)
    # idle's SETOUTPUTSTATE carries no reset flag: firmware 1.29 keeps the tacho count too
    assert tacho.tacho_count == turned, (tacho.tacho_count, turned)


@pytest.mark.parametrize("scale", [1.0, 5.0])
def test_the_brick_clock_runs_without_a_server_or_a_client(scale: float) -> None:
    sim = nxtsim.Simulation(arena="A", seed=0)
    nxt = EmulatedNxt(sim, log=lambda text: None, time_scale=scale)
    nxt.start_clock()
    try:
        time.sleep(0.3)
        with nxt.lock:
            ms = nxt.sim_ms
    finally:
        nxt.stop_clock()
    # brick time followed the wall clock (times the scale) with nobody asking
    assert 200 * scale <= ms <= 600 * scale


def test_nxt_python_mailboxes_reach_the_running_program() -> None:
    import nxt.backend.devfile as devfile

    class Program:
        running = True

        def stop(self) -> None:
            self.running = False

    sim = nxtsim.Simulation(arena="A", seed=0)
    nxt = EmulatedNxt(sim, log=lambda text: None, program_runner=lambda n, r, f: Program())
    nxt.files.files["p.rxe"] = b"MindstormsNXT"
    server = EmulatorServer(nxt).start()
    try:
        brick = next(devfile.get_backend().find(filename=server.device))
        try:
            brick.start_program("p.rxe")
            brick.message_write(0, b"go")  # nxt-python adds the NUL
            with nxt.lock:
                assert nxt.mailboxes.read(0) == (0, b"go\0")
                nxt.mailboxes.write(10, b"done\0")  # the program's answer in its outbox
            assert brick.message_read(10, 3, True) == (3, b"done\0")
            with pytest.raises(nxt_error.EmptyMailboxError):
                brick.message_read(10, 3, True)
            brick.stop_program()
            with pytest.raises(nxt_error.NoActiveProgramError):
                brick.message_write(0, b"late")
        finally:
            brick.close()
    finally:
        server.stop()
