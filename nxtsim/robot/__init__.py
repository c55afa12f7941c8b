"""The NXT robot as a controller sees it: port constants, the Brick API, and the robot's build (RobotSpec)."""

from nxtsim.robot.brick import Brick
from nxtsim.robot.ports import OUT_A, OUT_AB, OUT_ABC, OUT_AC, OUT_B, OUT_BC, OUT_C, S1, S2, S3, S4
from nxtsim.robot.spec import RobotSpec

__all__ = [
    "Brick",
    "RobotSpec",
    "OUT_A",
    "OUT_B",
    "OUT_C",
    "OUT_AB",
    "OUT_AC",
    "OUT_BC",
    "OUT_ABC",
    "S1",
    "S2",
    "S3",
    "S4",
]
