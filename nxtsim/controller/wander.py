"""What the wander controllers share: the course's wiring and the reward of paper 4.3.1 and Table 2.

A controller file imports it as any module:
``from nxtsim.controller.wander import bumpers, turn_or_go``.
"""

from nxtsim.robot.ports import OUT_B, OUT_C, S2, S3, S4

__all__ = [
    "LEFT_WHEEL",
    "RIGHT_WHEEL",
    "LEFT_BUMPER",
    "RIGHT_BUMPER",
    "SONAR",
    "R_FORWARD",
    "R_TURN",
    "R_ONE_BUMPER",
    "R_BOTH_BUMPERS",
    "FORWARD_THRESHOLD_DEG",
    "bumpers",
    "start_step",
    "encoder_reward",
    "turn_or_go",
    "turn_or_go_powers",
]

LEFT_WHEEL = OUT_C  # the course's wiring (docs/design.md, "The robot")
RIGHT_WHEEL = OUT_B
LEFT_BUMPER = S3
RIGHT_BUMPER = S2
SONAR = S4

# Table 2: rewards
R_FORWARD = 1.0  # both wheels forward, no collision
R_TURN = 0.1  # one wheel forward, no collision
R_ONE_BUMPER = -0.2  # one bumper collides
R_BOTH_BUMPERS = -0.7  # both bumpers collide
FORWARD_THRESHOLD_DEG = 20  # encoder increase in one step that counts as "forward" (deg)

# The NXC loop's own brick time per step, outside Wait(STEP_TIME) (docs/physics.md derives it):
# display update ~5, step tone started ~1, fixed-point Q update ~4 (ms; an estimate, 5-20 ms).
# A sonar read costs its own brick time on top, charged per read (RobotSpec.sonar_read_ms, 22 ms).
LOOP_TIME_MS = 10


def bumpers(brick):
    """(left, right) bumper readings, 0 or 1."""
    return brick.sensor(LEFT_BUMPER), brick.sensor(RIGHT_BUMPER)


def start_step(brick):
    """Zero both encoders so that the reward sees this step's increase alone."""
    brick.reset_rotation_count(LEFT_WHEEL)
    brick.reset_rotation_count(RIGHT_WHEEL)


def encoder_reward(brick, left_pressed, right_pressed):
    """Paper 4.3.1: reward from the encoders' increase, cancelled by the bumper penalties.

    Both wheels forward past the threshold: 1; one wheel: 0.1; otherwise 0. A pressed bumper
    overrides any positive reward: -0.2 for one, -0.7 for both (Table 2). The wheels may spin
    against a wall while the encoders count: that is why the penalty exists.
    """
    if left_pressed and right_pressed:
        return R_BOTH_BUMPERS
    if left_pressed or right_pressed:
        return R_ONE_BUMPER
    forward = (brick.motor_rotation_count(LEFT_WHEEL) > FORWARD_THRESHOLD_DEG) + (
        brick.motor_rotation_count(RIGHT_WHEEL) > FORWARD_THRESHOLD_DEG
    )
    return R_FORWARD if forward == 2 else R_TURN if forward == 1 else 0.0


def turn_or_go(brick, a, speed):
    """Table 1's actions: a1 stop, a2 left-turn, a3 right-turn (spins on the spot), a4 forward."""
    if a == 1:
        brick.off(LEFT_WHEEL)
        brick.off(RIGHT_WHEEL)
    elif a == 2:  # left-turn: counter-clockwise
        brick.on_rev(LEFT_WHEEL, speed)
        brick.on_fwd(RIGHT_WHEEL, speed)
    elif a == 3:  # right-turn
        brick.on_fwd(LEFT_WHEEL, speed)
        brick.on_rev(RIGHT_WHEEL, speed)
    else:  # move forward
        brick.on_fwd(LEFT_WHEEL, speed)
        brick.on_fwd(RIGHT_WHEEL, speed)


def turn_or_go_powers(speed):
    """The (left, right) wheel powers (%) of :func:`turn_or_go`'s actions a1..a4."""
    return {1: (0, 0), 2: (-speed, speed), 3: (speed, -speed), 4: (speed, speed)}
