"""The contact study (``nxtsim analyze contacts``): what each action does from each contact state.

A controller runs in the simulator with actions drawn uniformly over its actions (as the paper's
data collection, 4.3.2), each step lasting the controller's ``STEP_TIME`` plus its program time
(``PROGRAM_TIME_MS`` and the step's sonar reads, :func:`nxtsim.learning.step.program_time_ms`). For
every step that starts with a bumper pressed it records the state reached, whether the bar came
free (no bumper pressed at the next observation), where on the bar the contact was, the angle of
the wall to the robot's heading, and the robot's outline before and after. From these:

* P(s' | s, a) for every contact state s and action a, with the share of steps that freed the bar
  and its 95 % Wilson score interval;
* histograms of the contact's place on the bar and of the wall's incidence angle;
* ``contacts.png``: per contact state and action, before/after outlines drawn in the wall's frame
  (the wall along the top edge, the contacts' centroid at the origin).

This is what decides which turn a learner settles on in a contact state (docs/physics.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nxtsim.atomic import save_figure
from nxtsim.learning.policy import action_label, state_label

__all__ = [
    "ContactSample",
    "ContactStudy",
    "contact_study",
    "format_study",
    "plot_contacts",
    "wilson_interval",
]

Z_95 = 1.959964  # two-sided 95 % normal quantile
GALLERY_PER_CELL = 6  # outlines drawn per (state, action) in contacts.png
POSITION_BIN_CM = 2.0  # width of the contact-position histogram's bins (cm across the bar)
ANGLE_BIN_DEG = 15.0  # width of the incidence histogram's bins (degrees)


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a proportion k/n (0..1); (0, 1) when n = 0."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class ContactSample:
    """One step that started with the bar pressed."""

    state: int
    action: int
    next_state: int
    freed: bool
    bar_y_cm: list[float]  # the contacts' places across the bar (body frame, left positive)
    incidence_deg: float  # heading against the wall's inward normal: 0 head-on, + wall to the left
    wall_origin: tuple[float, float]  # the contacts' centroid (world cm)
    wall_normal: tuple[float, float]  # unit normal out of the wall, into the robot
    pose_before: tuple[float, float, float]
    pose_after: tuple[float, float, float]


@dataclass
class ContactStudy:
    task: str
    arena: str
    steps: int
    seed: int
    n_states: int
    n_actions: int
    contact_states: list[int]
    samples: list[ContactSample] = field(default_factory=list)
    outline: list[tuple[float, float]] = field(default_factory=list)  # body frame, closed
    bar: list[tuple[float, float]] = field(default_factory=list)  # the bumper polyline

    def rows(self) -> list[dict]:
        """One row per (contact state, action): n, P(s'|s,a), freed share and its interval."""
        out = []
        for s in self.contact_states:
            for a in range(1, self.n_actions + 1):
                cell = [x for x in self.samples if x.state == s and x.action == a]
                n = len(cell)
                counts: dict[str, float] = {}
                for x in cell:
                    key = state_label(x.next_state)
                    counts[key] = counts.get(key, 0) + 1
                freed = sum(x.freed for x in cell)
                lo, hi = wilson_interval(freed, n)
                out.append(
                    {
                        "state": state_label(s),
                        "action": action_label(a),
                        "n": n,
                        "next": {
                            k: round(counts[k] / n, 4) for k in sorted(counts, key=_label_key)
                        },
                        "freed": round(freed / n, 4) if n else None,
                        "ci": [round(lo, 4), round(hi, 4)],
                    }
                )
        return out

    def position_histogram(self) -> dict[str, int]:
        """Contacts per ``POSITION_BIN_CM`` bin across the bar (key: the bin's left edge, cm)."""
        return _histogram([y for x in self.samples for y in x.bar_y_cm], POSITION_BIN_CM)

    def incidence_histogram(self) -> dict[str, int]:
        """Contacts per ``ANGLE_BIN_DEG`` bin of the incidence angle (key: left edge, degrees)."""
        return _histogram([x.incidence_deg for x in self.samples], ANGLE_BIN_DEG)

    def to_json(self) -> dict:
        return {
            "task": self.task,
            "arena": self.arena,
            "steps": self.steps,
            "seed": self.seed,
            "contact_steps": len(self.samples),
            "rows": self.rows(),
            "bar_position_cm": self.position_histogram(),
            "incidence_deg": self.incidence_histogram(),
        }


def _label_key(label: str) -> int:
    return int(label[1:])


def _histogram(values: list[float], width: float) -> dict[str, int]:
    counts: dict[float, int] = {}
    for v in values:
        edge = math.floor(v / width) * width
        counts[edge] = counts.get(edge, 0) + 1
    return {f"{k:g}": counts[k] for k in sorted(counts)}


def _contact_of(world) -> tuple[list[float], tuple[float, float], tuple[float, float]] | None:
    """The bar's contacts now: their places across the bar, the wall normal of the one farthest
    forward (the robot leans on it hardest) and the contacts' centroid (world cm)."""
    contacts = world.sensing.bumper_contacts()
    if not contacts:
        return None
    body = world.body
    lead = max(contacts, key=lambda c: body.world_to_local((c[3], c[4])).x)
    cx = sum(c[3] for c in contacts) / len(contacts)
    cy = sum(c[4] for c in contacts) / len(contacts)
    return [c[0] for c in contacts], (lead[1], lead[2]), (cx, cy)


def contact_study(
    task: str,
    arena: str = "A",
    steps: int = 20000,
    seed: int = 0,
    robot: dict | None = None,
    program_ms: int | None = None,
) -> ContactStudy:
    """Run ``task`` for ``steps`` uniformly random actions and keep every step begun in contact.

    The controller's own ``observe_state`` and ``execute_action`` run on a simulated brick; a state is a
    contact state when a bumper was pressed at most of its observations. ``program_ms``, when
    given, replaces each step's program time (calibration gives each step the length the log's
    steps had).
    """
    from nxtsim.controller.registry import load_controller
    from nxtsim.controller.template import QLearningController
    from nxtsim.sim.simulation import Simulation, child_rng

    cls = load_controller(task)
    if not issubclass(cls, QLearningController):
        from nxtsim.errors import RunError

        raise RunError(
            f"{task}: the contact study needs a Q-learning controller (states and actions)"
        )
    sim = Simulation(arena=arena, seed=seed, robot=dict(robot) if robot else None)
    world, controller = sim.world, cls()
    pressed_visits, raw = _random_walk(sim, controller, steps, child_rng(seed, "contact-study"),
                                       program_ms)  # fmt: skip
    contact_states = [
        i for i in range(1, cls.N_STATES + 1) if pressed_visits[i, 0] * 2 > pressed_visits[i, 1]
    ]
    study = ContactStudy(cls.NAME, sim.arena.name, steps, seed, cls.N_STATES, cls.N_ACTIONS,
                         contact_states, outline=_outline(sim.spec),
                         bar=[tuple(p) for p in world.bumper_points])  # fmt: skip
    for s, a, sp, freed, (ys, (nx, ny), centre), before, after in raw:
        if s not in contact_states:
            continue
        heading = math.radians(before[2])
        # incidence: the heading against the direction into the wall (-normal), signed
        into = math.atan2(-ny, -nx)
        inc = (math.degrees(heading - into) + 180.0) % 360.0 - 180.0
        study.samples.append(
            ContactSample(s, a, sp, freed, ys, inc, centre, (nx, ny), before, after)
        )
    return study


def _random_walk(sim, controller, steps: int, rng, program_ms: int | None):
    """``steps`` uniformly random actions of ``controller`` on ``sim``; returns (per state: the
    steps begun with a bumper pressed and all the steps, the steps begun in contact)."""
    from nxtsim.learning.step import program_time_ms

    cls, world, brick = type(controller), sim.world, sim.brick
    controller.setup(brick)
    pressed_visits = np.zeros((cls.N_STATES + 1, 2), dtype=int)  # [state] -> (pressed, visits)
    raw = []
    s = controller.observe_state(brick)
    for _ in range(steps):
        pressed = any(world.bumpers())
        pressed_visits[s] += (int(pressed), 1)
        contact = _contact_of(world) if pressed else None
        before = sim.robot_pose()
        a = int(rng.integers(1, cls.N_ACTIONS + 1))
        read_ms = brick.read_time_ms
        controller.execute_action(brick, a)
        brick.wait(cls.STEP_TIME)
        sp = controller.observe_state(brick)
        freed = not any(world.bumpers())
        controller.obtain_reward(brick, s, a, sp)
        # the loop's and reads' time, or the step's given program time
        wait_ms = program_time_ms(controller, brick, read_ms) if program_ms is None else program_ms
        if wait_ms:
            brick.wait(wait_ms)
        if contact is not None:
            raw.append((s, a, sp, freed, contact, before, sim.robot_pose()))
        s = sp
    return pressed_visits, raw


def _outline(spec) -> list[tuple[float, float]]:
    """The chassis rectangle in the body frame (closed polygon)."""
    hw = spec.chassis_half_width_cm
    b, f = spec.chassis_back_cm, spec.chassis_front_cm
    return [(b, -hw), (f, -hw), (f, hw), (b, hw), (b, -hw)]


def _in_wall_frame(points, pose, origin, normal) -> np.ndarray:
    """Body-frame points of a robot at ``pose``, in the frame of the wall: x along the wall, y
    along the normal (the wall at y = 0, the robot below it), origin at the contact."""
    x, y, h = pose
    c, s = math.cos(math.radians(h)), math.sin(math.radians(h))
    p = np.asarray(points, dtype=float)
    wx = x + c * p[:, 0] - s * p[:, 1] - origin[0]
    wy = y + s * p[:, 0] + c * p[:, 1] - origin[1]
    nx, ny = normal  # out of the wall; the frame's y axis is -normal (towards the wall)
    tx, ty = -ny, nx
    return np.column_stack((wx * tx + wy * ty, -(wx * nx + wy * ny)))


def plot_contacts(study: ContactStudy, out: str | Path) -> Path:
    """``contacts.png``: one panel per (contact state, action), before (blue) and after (red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, cols = len(study.contact_states), study.n_actions
    fig, axes = plt.subplots(
        max(rows, 1), cols, figsize=(2.6 * cols, 2.6 * max(rows, 1)), squeeze=False
    )
    table = {(r["state"], r["action"]): r for r in study.rows()}
    for i, s in enumerate(study.contact_states or [0]):
        for j in range(cols):
            ax = axes[i][j]
            a = j + 1
            cell = [x for x in study.samples if x.state == s and x.action == a]
            for k, x in enumerate(cell[:GALLERY_PER_CELL]):
                alpha = 0.9 - 0.1 * k
                for pose, colour in ((x.pose_before, "tab:blue"), (x.pose_after, "tab:red")):
                    for shape, lw in ((study.outline, 0.8), (study.bar, 1.8)):
                        pts = _in_wall_frame(shape, pose, x.wall_origin, x.wall_normal)
                        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=lw, alpha=alpha)
            ax.axhline(0.0, color="black", lw=2.5)
            ax.set_xlim(-25, 25)
            ax.set_ylim(-32, 6)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            row = table.get((state_label(s), action_label(a)))
            if row and row["n"]:
                ax.set_title(
                    f"{state_label(s)} {action_label(a)}: freed {100 * row['freed']:.0f} % "
                    f"(n {row['n']})",
                    fontsize=8,
                )
    fig.suptitle(
        f"{study.task} in {study.arena}: before (blue) and after (red) one random step, "
        "wall on top",
        fontsize=9,
    )
    fig.tight_layout()
    out = Path(out)
    try:
        return save_figure(fig, out, dpi=110)
    finally:
        plt.close(fig)


def format_study(study: ContactStudy) -> str:
    """The text report: the transition table, then where and at what angle the bar touches."""
    lines = [
        f"{study.task} in {study.arena}: {study.steps} uniformly random steps (seed "
        f"{study.seed}), {len(study.samples)} begun in contact",
        f"{'s':<4}{'a':<4}{'n':>6}  {'freed':>6}  {'95 % interval':<14}  P(s'|s,a)",
    ]
    for r in study.rows():
        nxt = ", ".join(f"{k} {v:.2f}" for k, v in r["next"].items())
        freed = "-" if r["freed"] is None else f"{r['freed']:.2f}"
        lines.append(
            f"{r['state']:<4}{r['action']:<4}{r['n']:>6}  {freed:>6}  "
            f"[{r['ci'][0]:.2f}, {r['ci'][1]:.2f}]    {nxt}"
        )
    lines.append("")
    lines.append(
        "contact place across the bar (cm, left +): " + _hist_text(study.position_histogram())
    )
    lines.append("wall incidence (deg, 0 head-on, + wall to the left): "
                 + _hist_text(study.incidence_histogram()))  # fmt: skip
    return "\n".join(lines)


def _hist_text(h: dict[str, int]) -> str:
    return "  ".join(f"{k}:{v}" for k, v in h.items())
