"""wander-2: wander-1 plus the sonar (paper 5.2.3, Table 6).

States: s1 near obstacle (no contact, distance <= NEAR_CM), s2 left contact, s3 right contact,
s4 both (front) contact, s5 far (no contact, distance > NEAR_CM). Actions as wander-1 (a1 stop,
a2 left-turn, a3 right-turn, a4 forward); speed 50; rewards, alpha, gamma, epsilon as wander-1.
Learned policy (Table 6): s1 -> a2 or a3, s2 -> a3, s3 -> a2, s4 -> a2 or a3, s5 -> a4.
In scenario A it was learned in 531 steps on average (128 to 1154).

The paper gives no threshold. NEAR_CM is the course code's published threshold for this robot as
built, 25 (nxc/wander2.nxc; wander-3's first range ends at 25 too): a sourced value, not one chosen
for the table it gives. With the sonar above the axle, 9 cm behind the bar face, 25 reads as the bar
~15 cm from the wall (docs/physics.md). The sonar is read only when no bumper is pressed, so a step
in contact costs the loop's time alone (no SensorUS).
"""

from nxtsim import QLearningController
from nxtsim.controller.wander import (
    LOOP_TIME_MS,
    SONAR,
    bumpers,
    encoder_reward,
    start_step,
    turn_or_go,
    turn_or_go_powers,
)

SPEED = 50  # % power (paper 5.2.3)
NEAR_CM = 25  # sonar reading (cm) at or below which an obstacle is near (the course code's)


class Wander2(QLearningController):
    NAME = "wander-2"
    DESCRIPTION = "bumpers + sonar near/far: 5 states x 4 actions (paper Table 6)"
    N_STATES = 5
    N_ACTIONS = 4
    STEP_TIME = 250  # ms
    PROGRAM_TIME_MS = LOOP_TIME_MS  # ms; a step without contact reads the sonar: +sonar_read_ms
    N_STEPS = 2000
    INITIAL_POLICY = 1
    ALPHA = 0.02
    GAMMA = 0.9
    EPSILON = 0.3
    STATE_NAMES = (
        "near obstacle",
        "left contact",
        "right contact",
        "front contact",
        "far obstacle",
    )
    ACTION_NAMES = ("stop", "left-turn", "right-turn", "move forward")
    WHEEL_POWERS = turn_or_go_powers(SPEED)
    EXPECTED_POLICY = (
        frozenset({2, 3}),
        frozenset({3}),
        frozenset({2}),
        frozenset({2, 3}),
        frozenset({4}),
    )

    def observe_state(self, brick):
        left, right = bumpers(brick)
        self.pressed = (left, right)
        if left or right:
            return 1 + left + 2 * right  # s2, s3, s4 as in wander-1
        return 1 if brick.sensor_us(SONAR) <= NEAR_CM else 5

    def execute_action(self, brick, a):
        start_step(brick)  # zero the encoders: the reward sees this step alone
        turn_or_go(brick, a, SPEED)

    def obtain_reward(self, brick, s, a, sp):
        return encoder_reward(brick, *self.pressed)
