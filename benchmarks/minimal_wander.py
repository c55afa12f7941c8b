"""The start-up bench's reference: a minimal pymunk script that does what ``nxtsim run`` does by
default, as a whole process, and nothing more.

Arena A's walls (70 x 70 cm), the course robot's chassis and bumper halves on a kinematic drive
body with two friction-limited wheel joints, 2000 wander-1 steps of 250 ms (25 substeps of 10 ms),
the bumpers queried after each step, a fixed-point Q update of eq. (10) in Python integers, and
one CSV row written per step. It imports only pymunk and the standard library, so that its time
is what any Python program of the task must pay: interpreter, pymunk, the steps and the file.

Usage: ``python minimal_wander.py OUT.csv [STEPS]``.
"""

import csv
import math
import random
import sys

import pymunk

STEP_S, SUBSTEPS = 0.25, 25  # a control step and its physics substeps
SPEED_CM_S = 14.0  # wheel surface speed at power 80
TRACK_CM = 11.0
FP, ALPHA_FP, GAMMA_FP = 10000, 200, 9000  # Table 3 in fixed point
REWARD_FP = (0, 1000, 1000, 10000)  # stop, left, right, forward without contact (Table 2)
WHEELS = ((0.0, 0.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0))


def c_div(a: int, b: int) -> int:
    q = abs(a) // b
    return q if a >= 0 else -q


def main(out_path: str, steps: int = 2000) -> None:
    space = pymunk.Space()
    space.iterations = 10
    corners = [(0, 0), (70, 0), (70, 70), (0, 70)]
    space.add(*[pymunk.Segment(space.static_body, corners[i], corners[(i + 1) % 4], 0.5)
                for i in range(4)])  # fmt: skip
    body = pymunk.Body(0.65, 0.65 * (17.0**2 + 13.0**2) / 12.0)
    chassis = pymunk.Poly(body, [(-8, -6.5), (9, -6.5), (9, 6.5), (-8, 6.5)])
    left = pymunk.Segment(body, (9, 0), (9, 8.75), 0.4)
    right = pymunk.Segment(body, (9, -8.75), (9, 0), 0.4)
    for shape in (chassis, left, right):
        shape.filter = pymunk.ShapeFilter(group=1)
    drive = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    space.add(body, drive, chassis, left, right)
    for y in (TRACK_CM / 2, -TRACK_CM / 2):
        joint = pymunk.PivotJoint(drive, body, (0.0, y), (0.0, y))
        joint.max_bias, joint.max_force = 0.0, 0.8 * 0.65 * 0.7 / 2 * 981.0
        space.add(joint)
    body.position = drive.position = (35.0, 35.0)
    body.angle = drive.angle = math.pi / 2
    rng = random.Random(0)
    q = [[0] * 4 for _ in range(4)]
    state = 0
    with open(out_path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["step", "s", "a", "sp", "reward", "x_cm", "y_cm", "heading_deg"])
        for step in range(1, steps + 1):
            a = rng.randrange(4) if rng.random() < 0.3 else max(range(4), key=q[state].__getitem__)
            fl, fr = WHEELS[a]
            v, omega = 0.5 * (fl + fr) * SPEED_CM_S, (fr - fl) * SPEED_CM_S / TRACK_CM
            angle = body.angle
            drive.position, drive.angle = body.position, angle
            drive.velocity = (v * math.cos(angle), v * math.sin(angle))
            drive.angular_velocity = omega
            for _ in range(SUBSTEPS):
                space.step(STEP_S / SUBSTEPS)
            hit_l, hit_r = bool(space.shape_query(left)), bool(space.shape_query(right))
            sp = hit_l + 2 * hit_r
            r = -7000 if hit_l and hit_r else -2000 if sp else REWARD_FP[a]
            target = r + c_div(GAMMA_FP * max(q[sp]), FP)
            q[state][a] = c_div((FP - ALPHA_FP) * q[state][a], FP) + c_div(ALPHA_FP * target, FP)
            x, y = body.position
            out.writerow([step, state + 1, a + 1, sp + 1, r / FP, f"{x:.2f}", f"{y:.2f}",
                          f"{math.degrees(body.angle) % 360:.2f}"])  # fmt: skip
            state = sp


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 2000)
