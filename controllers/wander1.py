"""wander-1: learn to wander dodging obstacles after touching them (paper 4.2, Tables 1, 2, 5).

States (Table 1): s1 no bumper pressed, s2 left bumper pressed, s3 right bumper pressed, s4 both.
Actions (Table 1): a1 stop, a2 left-turn, a3 right-turn, a4 move forward; speed 80.
Rewards (Table 2): 1 forward, 0.1 turn, -0.2 one bumper, -0.7 both bumpers.
Parameters (Tables 3 and 5): epsilon-greedy 30 %, alpha 0.02, gamma 0.9, 2000 steps of 250 ms.
Learned policy on the robot (Table 5): s1 -> a4, s2 -> a3, s3 -> a2, s4 -> a2 or a3.
"""

from nxtsim import QLearningController
from nxtsim.controller.wander import (
    LOOP_TIME_MS,
    bumpers,
    encoder_reward,
    start_step,
    turn_or_go,
    turn_or_go_powers,
)

SPEED = 80  # % power (Table 5)


class Wander1(QLearningController):
    NAME = "wander-1"
    DESCRIPTION = "4 bumper states x 4 actions (paper Tables 1, 5)"
    N_STATES = 4
    N_ACTIONS = 4
    STEP_TIME = 250  # ms
    PROGRAM_TIME_MS = LOOP_TIME_MS  # ms: no sonar read
    N_STEPS = 2000
    INITIAL_POLICY = 1  # stop, everywhere
    ALPHA = 0.02
    GAMMA = 0.9
    EPSILON = 0.3
    STATE_NAMES = (
        "no bumper pressed",
        "left bumper pressed",
        "right bumper pressed",
        "both bumpers pressed",
    )
    ACTION_NAMES = ("stop", "left-turn", "right-turn", "move forward")
    WHEEL_POWERS = turn_or_go_powers(SPEED)
    EXPECTED_POLICY = (frozenset({4}), frozenset({3}), frozenset({2}), frozenset({2, 3}))

    def observe_state(self, brick):
        left, right = bumpers(brick)
        self.pressed = (left, right)
        return 1 + left + 2 * right

    def execute_action(self, brick, a):
        start_step(brick)  # zero the encoders: the reward sees this step alone
        turn_or_go(brick, a, SPEED)

    def obtain_reward(self, brick, s, a, sp):
        return encoder_reward(brick, *self.pressed)  # pressed as observed in sp
