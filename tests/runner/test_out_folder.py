"""The run folder: every reason it cannot be written gives one line, and a full disk (a real
tmpfs of 64 KiB) leaves a run that resumes to the uninterrupted one."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest
from helpers import cli, one_line_error

from nxtsim.runner.run import RunOptions, run_controller


@pytest.fixture
def mount(tmp_path):
    """Mount a tmpfs with the given options at a new folder; unmounted at the end."""
    mounted = []

    def make(options: str):
        if os.geteuid() != 0 or not shutil.which("mount"):
            pytest.skip("mounting a tmpfs needs root")
        point = tmp_path / f"mnt{len(mounted)}"
        point.mkdir()
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)],
                              capture_output=True, text=True)  # fmt: skip
        if proc.returncode:
            pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
        mounted.append(point)
        return point

    yield make
    for point in mounted:
        subprocess.run(["umount", str(point)], check=True)


@pytest.mark.slow
def test_out_that_cannot_hold_a_run_is_one_line(tmp_path, mount):
    afile = tmp_path / "afile"
    afile.write_text("mine")
    cases = {
        str(afile): "it is a file, not a folder",
        "/dev/null": "it is a device or other special file",
        str(tmp_path / ("x/" * 2100)): "the path is longer than the system allows",
        str(mount("ro,size=64k") / "run"): "no permission to write there (read-only)",
    }
    for out, shown in cases.items():
        line = one_line_error(cli("run", "--steps", "5", "--out", out, "--no-plots"))
        assert shown in line, line
    assert afile.read_text() == "mine"


@pytest.mark.slow
def test_a_full_disk_leaves_a_resumable_run(tmp_path, mount):
    whole = tmp_path / "whole"
    run_controller(RunOptions(steps=1500, out=str(whole)), plots=False)
    disk = mount("size=64k")
    out = disk / "run"
    line = one_line_error(cli("run", "--steps", "1500", "--out", str(out), "--no-plots"))
    assert "no space left on the device" in line and f"--resume {out}" in line, line
    assert all(p.stat().st_size > 0 for p in out.iterdir())  # no 0-byte file, no half file
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    subprocess.run(["mount", "-o", "remount,size=4m", str(disk)], check=True)  # space freed
    done = cli("run", "--resume", str(out), "--no-plots")
    assert done.returncode == 0, done.stderr
    for name in ("steps.csv", "summary.json"):
        assert (out / name).read_bytes() == (whole / name).read_bytes(), name


@pytest.mark.slow
def test_options_given_with_resume_are_refused_not_ignored(tmp_path):
    out = tmp_path / "run"
    assert cli("run", "--steps", "20", "--out", str(out), "--no-plots").returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for extra, named in ((["--arena", "C", "--seed", "3"], "--arena, --seed"),
                         (["wander-2"], "CONTROLLER"), (["--gamma", "0.5"], "--gamma")):  # fmt: skip
        for command in ("run", "view"):
            line = one_line_error(cli(command, *extra, "--resume", str(out), "--no-window"
                                      if command == "view" else "--no-plots"))  # fmt: skip
            assert f"{named} cannot be given with --resume" in line, line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing touched


@pytest.mark.slow
def test_watching_a_finished_run_says_it_is_complete_and_exits_0(tmp_path):
    out = tmp_path / "run"
    assert cli("run", "--steps", "20", "--out", str(out), "--no-plots").returncode == 0
    proc = cli("view", "--resume", str(out), "--no-window")
    assert proc.returncode == 0, proc.stderr
    assert "is complete: 20 of 20 steps" in proc.stdout
