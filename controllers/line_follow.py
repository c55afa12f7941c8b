"""Line follower: a reflex controller that keeps the light sensor on the edge of a tape line.

No learning. The light sensor (on S1, looking down ahead of the axle) reads about 32 % over black
tape and about 50 % over the light table of arena D; half-way between is the edge. Each step the
robot steers in proportion to how far the reading is from the edge's value: too light, turn
toward the tape (left); too dark, turn away from it. It follows the tape's right-hand edge with
the tape on its left, so in arena D it goes round the oval counter-clockwise.
"""

from nxtsim import OUT_B, OUT_C, S1, Controller

LEFT_WHEEL = OUT_C  # the course's wiring
RIGHT_WHEEL = OUT_B
LIGHT = S1
EDGE_PCT = 41  # % half-way between the tape (~32 %) and the table (~50 %)
BASE_POWER = 35  # % power on both wheels at the edge
GAIN = 2  # % power more on one wheel, less on the other, per % of light off the edge
MAX_TURN = 25  # % power: the steering is capped here


class LineFollow(Controller):
    NAME = "line_follow"
    DESCRIPTION = "reflex: follow the edge of a tape line with the light sensor on S1"
    STEP_TIME = 100  # ms: the line needs quicker corrections than the wander controllers' 250 ms
    N_STEPS = 600

    def control(self, brick, step):
        error = brick.sensor(LIGHT) - EDGE_PCT  # > 0: too light, the tape is to the left
        turn = max(-MAX_TURN, min(MAX_TURN, GAIN * error))
        brick.on_fwd(LEFT_WHEEL, BASE_POWER - turn)
        brick.on_fwd(RIGHT_WHEEL, BASE_POWER + turn)
