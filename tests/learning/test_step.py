"""The one Fig. 1 step: the vectorised learner equals it row by row; program time is waited out."""

from __future__ import annotations

import numpy as np
import pytest

from nxtsim import Simulation
from nxtsim.analysis.examples import random_model
from nxtsim.analysis.vectorised import learner_streams, run_vectorised
from nxtsim.controller.registry import load_controller
from nxtsim.errors import ControllerError
from nxtsim.learning.qlearning import Learner
from nxtsim.learning.step import first_state, learning_step
from nxtsim.learning.streams import word_uniform


class ModelWorld:
    """A controller whose world is a FrequentistModel: s' drawn from T(s, a, .) with the model stream
    (one stream word per step, word 0 for the start state), the reward its mean R(s, a, s')."""

    STEP_TIME = 250  # ms
    PROGRAM_TIME_MS = 0  # ms
    SOURCE = __file__

    def __init__(self, model, stream):
        self.N_STATES = model.n_states
        self.cum_t = np.cumsum(model.T, axis=2)
        self.start = np.cumsum(model.state_distribution)
        self.rmean = model.reward_mean
        self.stream = stream
        self.s = None
        self.a = None

    def _draw(self, cum_row) -> int:
        u = word_uniform(self.stream.next_word())
        return min(int((cum_row <= u).sum()), cum_row.shape[-1] - 1) + 1

    def execute_action(self, brick, a):
        self.a = a

    def observe_state(self, brick):
        row = self.start if self.s is None else self.cum_t[self.s - 1, self.a - 1]
        self.s = self._draw(row)
        return self.s

    def obtain_reward(self, brick, s, a, sp):
        return float(self.rmean[s - 1, a - 1, sp - 1])


class BrickClock:
    """The only part of a Brick a model world needs: its clock."""

    def __init__(self):
        self.t = 0

    def wait(self, ms):
        self.t += ms

    def current_tick(self):
        return self.t


@pytest.mark.parametrize(
    "kw", [dict(arithmetic="fixed"), dict(arithmetic="float"), dict(algorithm="sarsa")]
)
def test_vectorised_learner_equals_the_step_function_row_by_row(kw):
    model = random_model(4, 3, seed=5)
    seed, i, steps = 7, 2, 60
    sel, trans = learner_streams(seed, i)
    controller, brick = ModelWorld(model, trans), BrickClock()
    ln = Learner(model.n_states, model.n_actions, rng=sel, **kw)
    s = first_state(controller, brick)
    choice = ln.select_action(s) if ln.algorithm == "sarsa" else None
    total = 0.0
    for k in range(1, steps + 1):
        rec = learning_step(controller, ln, brick, s, k, choice=choice)
        total += rec.r
        res = run_vectorised(model, k, ids=[i], seed=seed, **kw)
        assert np.array_equal(res.q_raw[0], ln.q_raw), f"step {k}: Q differs"
        assert np.array_equal(res.policy[0], ln.policy), f"step {k}: policy differs"
        assert np.array_equal(res.exploration_counts[0], ln.exploration_counts)
        assert res.reward_total[0] == pytest.approx(total, abs=1e-9)
        s, choice = rec.sp, rec.next_choice
    assert brick.t == 250 * steps


def test_program_time_is_waited_after_observing():
    base = load_controller("wander-1")
    slow = type(
        "SlowWander", (base,), {"PROGRAM_TIME_MS": base.PROGRAM_TIME_MS + 40, "NAME": "slow"}
    )
    ticks = {}
    for cls in (base, slow):
        sim = Simulation(arena="A", seed=0)
        controller = cls()
        ln = Learner(cls.N_STATES, cls.N_ACTIONS, rng=np.random.default_rng(0))
        s = first_state(controller, sim.brick)
        for k in range(1, 6):
            s = learning_step(controller, ln, sim.brick, s, k).sp
        ticks[cls.NAME] = sim.brick.current_tick()
    assert ticks["wander-1"] == 5 * (250 + base.PROGRAM_TIME_MS)
    assert ticks["slow"] == 5 * (250 + base.PROGRAM_TIME_MS + 40)


def test_a_controller_method_that_raises_is_named():
    class Broken(ModelWorld):
        def obtain_reward(self, brick, s, a, sp):
            return 1 / 0

    model = random_model(3, 2, seed=1)
    sel, trans = learner_streams(0, 0)
    controller = Broken(model, trans)
    ln = Learner(3, 2, rng=sel)
    s = first_state(controller, BrickClock())
    with pytest.raises(
        ControllerError, match=r"Broken\.obtain_reward\(\) raised ZeroDivisionError"
    ):
        learning_step(controller, ln, BrickClock(), s, 1)


def test_a_real_brick_log_uses_the_configured_wiring():
    from nxtsim import OUT_A, OUT_B
    from nxtsim.runner.recording import RecordingBrick, log_tail

    sim = Simulation(arena="A", seed=0, robot={"left_motor": OUT_A, "right_motor": OUT_B})
    rec = RecordingBrick(sim.brick)
    rec.on_fwd(OUT_A, 80)
    rec.wait(500)
    left, right = rec.motor_rotation_count(OUT_A), rec.motor_rotation_count(OUT_B)
    assert left > 100 and abs(right) < 5  # only the left wheel ran
    enc_left, enc_right = log_tail(rec, None, sim.spec).split(",")[:2]  # read as a real brick's
    assert (int(enc_left), int(enc_right)) == (left, right)
