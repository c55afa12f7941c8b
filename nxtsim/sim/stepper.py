"""How a world steps Chipmunk: one motor tick = lay the drive body on the chassis, then substeps.

Two ways, the same numbers:

* ``"cffi"``: Chipmunk's own functions (``cpSpaceStep``, ``cpBodySetVelocity``, ...) called
  through the declarations of pymunk's cffi module, which skips pymunk's Python wrappers
  (``Space.step`` costs about twice ``cpSpaceStep`` for this small space);
* ``"pymunk"``: pymunk's public API (``Space.step``, ``Body.position``, ...), used where the cffi
  module cannot be imported or fails the self-test.

Neither reads or writes Chipmunk's memory: every value goes through a declared C function. The
sensors follow the same path (:class:`~nxtsim.sim.sensing.CffiSensing` reads the arbiters through
Chipmunk's functions). Before the first world uses ``"cffi"``, :func:`physics_path` steps a small
body-and-joints system both ways, reads its contacts both ways, and compares the results bit for
bit; if they differ, it warns once and every world of the process uses ``"pymunk"``.
``NXTSIM_PHYSICS=pymunk`` forces the public path (the tests use it to
show that both give the same ``steps.csv``).
"""

from __future__ import annotations

import math
import os
import warnings
from itertools import repeat

import pymunk

__all__ = ["physics_path", "make_stepper", "PATHS"]

PATHS = ("cffi", "pymunk")
_chosen: str | None = None  # the process's path, settled by the first physics_path()


def _cffi_lib():
    """pymunk's cffi library, or None where it cannot be imported."""
    try:
        from pymunk._chipmunk import lib
    except ImportError:  # pragma: no cover - a pymunk built without its cffi module
        return None
    return lib


class PublicStepper:
    """Steps through pymunk's public API."""

    name = "pymunk"

    def __init__(self, space: pymunk.Space, body: pymunk.Body, drive: pymunk.Body):
        self.space, self.body, self.drive = space, body, drive

    def tick(self, speed_cm_s: float, spin_rad_s: float, substeps: int, substep_s: float) -> None:
        """Lay the drive body on the chassis, moving at ``speed_cm_s`` along the heading and
        turning at ``spin_rad_s``, and step the space ``substeps`` times."""
        body, drive = self.body, self.drive
        angle = body.angle
        drive.position = body.position
        drive.angle = angle
        drive.velocity = (speed_cm_s * math.cos(angle), speed_cm_s * math.sin(angle))
        drive.angular_velocity = spin_rad_s
        step = self.space.step
        for _ in repeat(None, substeps):
            step(substep_s)


class CffiStepper(PublicStepper):
    """Steps through Chipmunk's functions as pymunk's cffi module declares them (no wrappers)."""

    name = "cffi"

    def __init__(self, space: pymunk.Space, body: pymunk.Body, drive: pymunk.Body):
        super().__init__(space, body, drive)
        self._lib = _cffi_lib()
        # the C handles pymunk hands its own calls; each is the argument of a declared function
        self._c_space, self._c_body, self._c_drive = space._space, body._body, drive._body

    def tick(self, speed_cm_s: float, spin_rad_s: float, substeps: int, substep_s: float) -> None:
        """As :meth:`PublicStepper.tick`, through the C functions."""
        lib, c_body, c_drive, c_space = self._lib, self._c_body, self._c_drive, self._c_space
        angle = lib.cpBodyGetAngle(c_body)
        lib.cpBodySetPosition(c_drive, lib.cpBodyGetPosition(c_body))  # the cpVect as it came
        lib.cpBodySetAngle(c_drive, angle)
        lib.cpBodySetVelocity(c_drive, (speed_cm_s * math.cos(angle), speed_cm_s * math.sin(angle)))
        lib.cpBodySetAngularVelocity(c_drive, spin_rad_s)
        step = lib.cpSpaceStep
        for _ in repeat(None, substeps):
            step(c_space, substep_s)  # no post-step callbacks are ever registered here


def _probe_system() -> tuple[pymunk.Space, pymunk.Body, pymunk.Body]:
    """A small robot-like system: a box on two friction joints to a kinematic drive body, a
    caster joint, and a wall it runs into (so contacts and their cached impulses take part)."""
    space = pymunk.Space()
    space.iterations = 10
    wall = pymunk.Segment(space.static_body, (8.0, -20.0), (8.0, 20.0), 0.5)
    body = pymunk.Body(0.65, 40.0)
    box = pymunk.Poly.create_box(body, (12.0, 10.0))
    box.friction = 0.4
    drive = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    space.add(wall, body, box, drive)
    for y in (5.5, -5.5):
        joint = pymunk.PivotJoint(drive, body, (0.0, y), (0.0, y))
        joint.max_bias, joint.max_force = 0.0, 180.0
        space.add(joint)
    caster = pymunk.PivotJoint(space.static_body, body, (0.0, 0.0), (-6.0, 0.0))
    caster.max_bias, caster.max_force = 0.0, 10.0
    space.add(caster)
    return space, body, drive


def _probe(path: str) -> tuple[float, ...]:
    """The probe system's state after a run into its wall and a spin against it, with the push
    its box (as if it were the bumper bar) puts on two buttons, all computed on ``path``."""
    from nxtsim.robot.spec import RobotSpec
    from nxtsim.sim.sensing import make_sensing

    space, body, drive = _probe_system()
    stepper = (CffiStepper if path == "cffi" else PublicStepper)(space, body, drive)
    sensing = make_sensing(path, space, body, list(body.shapes), RobotSpec(), 1.0)
    pushes = []
    for k in range(40):
        stepper.tick(15.0 if k < 25 else 2.0, 0.0 if k < 25 else 2.5, 5, 0.01)
        pushes += sensing.button_pushes()
    return (*body.position, body.angle, *body.velocity, body.angular_velocity, *pushes)


def _cffi_agrees() -> bool:
    """True if stepping through the C functions gives pymunk's numbers, bit for bit."""
    try:
        cffi, public = _probe("cffi"), _probe("pymunk")
    except (AttributeError, TypeError):  # a pymunk whose objects hold no C handle by that name
        return False
    return cffi == public and any(public[6:])  # equal, and the box did press on the buttons


def physics_path() -> str:
    """The path every world of this process steps Chipmunk by (:data:`PATHS`), settled once."""
    global _chosen
    if _chosen is None:
        forced = os.environ.get("NXTSIM_PHYSICS", "")
        if forced == "pymunk":
            _chosen = "pymunk"
        elif _cffi_lib() is None:
            warnings.warn(
                "pymunk's cffi module is not importable: stepping through pymunk's Python API "
                "(the same numbers, slower)",
                RuntimeWarning,
                stacklevel=2,
            )
            _chosen = "pymunk"
        elif not _cffi_agrees():
            warnings.warn(
                "Chipmunk's C functions did not give pymunk's numbers in the self-test: "
                "stepping through pymunk's Python API (the same numbers, slower)",
                RuntimeWarning,
                stacklevel=2,
            )
            _chosen = "pymunk"
        else:
            _chosen = "cffi"
    return _chosen


def make_stepper(space: pymunk.Space, body: pymunk.Body, drive: pymunk.Body) -> PublicStepper:
    """The stepper of the process's :func:`physics_path` for one world."""
    cls = CffiStepper if physics_path() == "cffi" else PublicStepper
    return cls(space, body, drive)
