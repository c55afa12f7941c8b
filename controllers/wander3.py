"""wander-3: 16 states x 9 actions for smoother wandering (paper 5.2.4).

States: 4 sonar distance ranges x 4 bumper combinations, numbered
``s = 1 + 4 * bumpers + range`` with bumpers 0 none, 1 left, 2 right, 3 both and range 0..3 for
the distances in RANGES_CM (so s1..s4 are the contact-free states, nearest first).
Actions: each wheel forward, backward or stopped, ``a = 1 + 3 * left + right`` with 0 stopped,
1 forward, 2 backward (a1 both stopped, a5 both forward, a9 both backward).
Speed 50; rewards, alpha and gamma as wander-2; 2000 or 15000 steps. Exploration (5.2.4): when
exploring, 60 % of the time the least-explored action of the state. No single policy was learned;
the learned policies circle the arena clockwise because the robot drifts right.
"""

from nxtsim import QLearningController
from nxtsim.controller.wander import (
    LEFT_WHEEL,
    LOOP_TIME_MS,
    RIGHT_WHEEL,
    SONAR,
    bumpers,
    encoder_reward,
    start_step,
)

SPEED = 50  # % power
RANGES_CM = (25, 40, 70)  # upper bounds of the sonar ranges 0, 1, 2 (cm); range 3 beyond
WHEEL = ("stopped", "forward", "backward")


class Wander3(QLearningController):
    NAME = "wander-3"
    DESCRIPTION = "4 sonar ranges x 4 bumper combinations, 9 wheel actions (paper 5.2.4)"
    N_STATES = 16
    N_ACTIONS = 9
    STEP_TIME = 250  # ms
    PROGRAM_TIME_MS = LOOP_TIME_MS  # ms; each step's sonar read adds its own (sonar_read_ms)
    N_STEPS = 2000
    INITIAL_POLICY = 1
    ALPHA = 0.02
    GAMMA = 0.9
    EPSILON = 0.3
    LEAST_EXPLORED = 0.6
    STATE_NAMES = tuple(
        f"{b}, {r}"
        for b in ("no contact", "left contact", "right contact", "both contacts")
        for r in ("< 25 cm", "25-40 cm", "40-70 cm", "> 70 cm")
    )
    WHEEL_POWERS = {
        1 + 3 * lw + rw: (SPEED * (0, 1, -1)[lw], SPEED * (0, 1, -1)[rw])
        for lw in range(3)
        for rw in range(3)
    }
    ACTION_NAMES = tuple(f"L {WHEEL[lw]} / R {WHEEL[rw]}" for lw in range(3) for rw in range(3))

    def observe_state(self, brick):
        left, right = bumpers(brick)
        self.pressed = (left, right)
        d = brick.sensor_us(SONAR)
        rng = sum(d > limit for limit in RANGES_CM)
        return 1 + 4 * (left + 2 * right) + rng

    def execute_action(self, brick, a):
        start_step(brick)
        left, right = divmod(a - 1, 3)
        for port, mode in ((LEFT_WHEEL, left), (RIGHT_WHEEL, right)):
            if mode == 0:
                brick.off(port)
            elif mode == 1:
                brick.on_fwd(port, SPEED)
            else:
                brick.on_rev(port, SPEED)

    def obtain_reward(self, brick, s, a, sp):
        return encoder_reward(brick, *self.pressed)
