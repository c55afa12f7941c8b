"""``nxtsim calibrate``'s wall time on a 2500-step log (the teacher's procedure; target < 5 min).

The log is a simulated random walk of a non-default robot (the real brick's columns, and more);
the calibration is the command's own, with its defaults: the encoder replay, the two-stage
contact design on ``--jobs 2`` processes and the fitted robot's contact table.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

__all__ = ["calibrate_wall_s"]

ROBOT = {"touch_force_n": 2.0, "wall_friction": 0.7, "motor_speed_per_volt_dps": 105.0}


def calibrate_wall_s(steps: int = 2500, jobs: int = 2) -> float:
    """Seconds of wall time ``calibrate_runs`` takes on a ``steps``-step random_walk log."""
    from nxtsim.analysis.calibration import CalibrationOptions, calibrate_runs
    from nxtsim.runner.run import RunOptions, run_controller

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "walk"
        run_controller(
            RunOptions(controller="random_walk", steps=steps, seed=3, out=str(out), robot=ROBOT),
            plots=False,
        )
        started = time.perf_counter()
        calibrate_runs([out], CalibrationOptions(jobs=jobs))
        return time.perf_counter() - started


if __name__ == "__main__":  # pragma: no cover
    print(f"calibrate, {2500} steps: {calibrate_wall_s():.1f} s")
