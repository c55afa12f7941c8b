"""nxtsim never writes into its installed package: numba's cache goes to the user's cache folder
(a cache left in ``site-packages/nxtsim`` outlives ``pip uninstall`` and turns the folder into a
namespace package that hides a later editable install)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import nxtsim

PACKAGE = Path(nxtsim.__file__).parent


@pytest.mark.slow
def test_numba_caches_in_the_user_cache_folder_not_in_the_package(tmp_path):
    code = (
        "import os, nxtsim, numba\n"
        "from nxtsim.learning import core\n"
        "print(os.environ['NUMBA_CACHE_DIR'])\n"
        "print(numba.config.CACHE_DIR)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    expected = str(tmp_path / "nxtsim" / "numba")
    assert done.stdout.split() == [expected, expected]


@pytest.mark.slow
def test_a_batch_writes_its_compiled_code_there(tmp_path):
    before = set(PACKAGE.rglob("*.nbi"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    done = subprocess.run(
        [sys.executable, "-m", "nxtsim", "reproduce", "--seeds", "1", "--workers", "1",
         "--out", str(tmp_path / "rep")],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert list((tmp_path / "nxtsim" / "numba").rglob("*.nbi"))
    assert set(PACKAGE.rglob("*.nbi")) == before
