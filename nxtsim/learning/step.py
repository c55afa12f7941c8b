"""One step of the paper's Fig. 1, in one function, returning one record per step.

Paper Fig. 1::

    a = exploitation_exploration_strategy(s)
    execute_action(a); wait(STEP_TIME)
    sp = observe_state(); R = obtain_reward(s, a, sp)
    Q(s,a) update (eq. 9 float / eq. 10 fixed); V(s), Policy(s), alpha updates; s = sp

:func:`learning_step` is that step for any controller object (``observe_state``, ``execute_action``,
``obtain_reward`` and the class constants ``STEP_TIME`` and ``PROGRAM_TIME_MS``) on any Brick. The
run loop (:mod:`nxtsim.runner.loop`), the viewer (through the run loop) and the Gymnasium
environment (:mod:`nxtsim.gym`, with the agent's action and no learner) all call it; a test checks
the vectorised learner against it row by row. After observing s' the step waits the program's own
time once the reward is read (:func:`program_time_ms`: the controller's ``PROGRAM_TIME_MS``, 0 by
default, plus the brick time of the sonar reads the step made), so that a controller models what its NXC
program spends outside ``Wait`` (docs/physics.md). Whatever a controller method raises becomes a
:class:`~nxtsim.errors.ControllerError` that names the controller's file, line and method.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path
from typing import Any, NamedTuple

from nxtsim.errors import ControllerError, LinkError

__all__ = [
    "StepRecord",
    "learning_step",
    "act_and_observe",
    "reflex_step",
    "program_time_ms",
    "first_state",
    "controller_error",
    "call_controller",
    "new_controller",
    "checked_state",
    "checked_reward",
]


class StepRecord(NamedTuple):
    """What one Fig. 1 step did: the transition, the choice, and the learner's update.

    Immutable, and a named tuple rather than a frozen dataclass: one is made per step (and per
    robot in a batch), and a tuple is made several times faster."""

    step: int
    s: int
    a: int
    sp: int
    r: float
    strategy: str  # how a was chosen (the exploration strategy's name, or "agent")
    alpha: float  # the learning rate used (0 when nothing was learned)
    q_sa: float | None  # Q(s, a) after the step (None without a learner)
    policy_changed: bool  # the greedy action of s changed
    update: Any = None  # the learner's UpdateRecord (None when nothing was learned)
    next_choice: tuple[int, str] | None = None  # SARSA: the action already chosen for sp


#: errors a controller method raises that pass as they are: already located, a lost link (the run
#: saves and says how to resume), or Ctrl-C
_PASSED_THROUGH = (ControllerError, LinkError, KeyboardInterrupt)


def controller_error(controller, method: str, exc: BaseException) -> ControllerError:
    """A ControllerError naming the controller's file, the line in it (the innermost line of the controller's
    own code: its file, or a file of its package), the method and the error. A BaseException
    that is no Exception (``sys.exit()``, ``SystemExit``, ``GeneratorExit``) is named as such:
    a controller must not end the program."""
    from nxtsim.errors import exception_text

    src = type(controller).SOURCE
    package = str(Path(src).parent) + "/" if Path(src).name == "__init__.py" else None
    tb, where = exc.__traceback__, src
    while tb is not None:
        name = tb.tb_frame.f_code.co_filename
        if name == src or (package and name.startswith(package)):
            where = f"{name}, line {tb.tb_lineno}"
        tb = tb.tb_next
    extra = ""
    if not isinstance(exc, Exception):
        kind = "SystemExit" if isinstance(exc, SystemExit) else "BaseException"
        extra = (
            f" (the controller raised {kind}: a controller method must return, not end the program)"
        )
    return ControllerError(
        f"{where}: {type(controller).__name__}.{method}() raised {exception_text(exc)}{extra}"
    )


def call_controller(controller, method: str, *args):
    """Call a controller method; anything it raises (a BaseException too, but Ctrl-C) becomes a
    ControllerError naming it."""
    try:
        return getattr(controller, method)(*args)
    except _PASSED_THROUGH:
        raise
    except BaseException as exc:
        raise controller_error(controller, method, exc) from exc


def new_controller(cls):
    """``cls()``, the controller object of a run; what its ``__init__`` raises is a ControllerError."""
    try:
        return cls()
    except _PASSED_THROUGH:
        raise
    except BaseException as exc:
        controller = object.__new__(cls)  # only for the message's file and class names
        raise controller_error(controller, "__init__", exc) from exc


def _value(value) -> str:
    from nxtsim.errors import value_text

    return f"{value_text(value)} ({type(value).__name__})"


def checked_state(controller, value, n_states: int) -> int:
    """``observe_state``'s answer as an int in 1..n_states, or a ControllerError saying why not.
    An int or a numpy integer scalar is a state; an array (even of one int) is not."""
    if type(value) is int and 1 <= value <= n_states:  # the common case, checked first
        return value
    where = f"{type(controller).SOURCE}: {type(controller).__name__}.observe_state()"
    if isinstance(value, _numpy_integer()):
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ControllerError(
            f"{where} returned {_value(value)}; it must return an int state number in "
            f"1..{n_states} (a numpy integer scalar will do; an array will not)"
        )
    if not 1 <= value <= n_states:
        raise ControllerError(
            f"{where} returned {value}, outside the states 1..{n_states} (N_STATES = {n_states})"
        )
    return value


def _numpy_integer() -> tuple[type, ...]:
    np = sys.modules.get("numpy")
    return (np.integer,) if np is not None else ()


def _numpy_number() -> tuple[type, ...]:
    np = sys.modules.get("numpy")
    return (np.integer, np.floating) if np is not None else ()


def checked_reward(controller, value) -> float:
    """``obtain_reward``'s answer as a finite float, or a ControllerError saying why not: an int
    or a float (or a numpy integer or floating scalar), finite; not a bool, a text or an array."""
    if type(value) is float:  # the common case, checked first
        number = value
    elif isinstance(value, (int, float, *_numpy_number())) and not isinstance(value, bool):
        try:
            number = float(value)
        except OverflowError:  # an int beyond any float
            number = math.inf
    else:
        number = None
    if number is None or not math.isfinite(number):
        raise ControllerError(
            f"{type(controller).SOURCE}: {type(controller).__name__}.obtain_reward() returned "
            f"{_value(value)}; it must return an int or float, finite (a numpy scalar of those "
            "kinds will do)"
        )
    return number


def first_state(controller, brick) -> int:
    """The state the first step starts from (Fig. 1: ``s = observe_state()`` before the loop)."""
    return checked_state(
        controller, call_controller(controller, "observe_state", brick), controller.N_STATES
    )


def learning_step(
    controller,
    learner,
    brick,
    s: int,
    step: int,
    *,
    choice: tuple[int, str] | None = None,
    learn: bool = True,
    read_battery: bool = False,
    program_time: bool = True,
) -> StepRecord:
    """One Fig. 1 step of ``controller`` from state ``s`` on ``brick``; returns its :class:`StepRecord`.

    ``choice`` is the (action, strategy) already chosen (SARSA's ``next_choice`` of the previous
    step, or the Gymnasium agent's action); otherwise ``learner`` chooses. ``learner`` None (Gym)
    or ``learn`` False (``--exploit``) leave the Q-table alone. ``read_battery`` reads the battery
    once after the reward (the log's battery column; on a real brick a read is a command).
    ``program_time`` False skips the program-time wait (:func:`program_time_ms`): over a link the
    PC's own computing time passes for real and must not be simulated on top.
    """
    a, strategy = choice if choice is not None else learner.select_action(s)
    sp, r = act_and_observe(
        controller, brick, s, a, read_battery=read_battery, program_time=program_time
    )
    if learner is None:
        return StepRecord(step, s, a, sp, r, strategy, 0.0, None, False)
    sarsa = learner.algorithm == "sarsa"
    next_choice = learner.select_action(sp) if sarsa else None
    if not learn:
        return StepRecord(
            step, s, a, sp, r, strategy, 0.0, learner.q[s - 1, a - 1], False, None, next_choice
        )
    update = learner.update(s, a, r, sp, next_choice[0] if sarsa else None)
    return StepRecord(step, s, a, sp, r, strategy, update.alpha, update.q_sa,
                      update.policy_changed, update, next_choice)  # fmt: skip


def act_and_observe(
    controller, brick, s: int, a: int, *, read_battery: bool = False, program_time: bool = True
) -> tuple[int, float]:
    """The middle of a Fig. 1 step: execute ``a``, wait ``STEP_TIME``, observe s', read the
    reward, wait the controller's program time; returns ``(s', R)``. The batched runs
    (:mod:`nxtsim.runner.batch`) call it for each robot between one choice and one update of all
    their learners."""
    phase = "execute_action"  # the part running, for an error message
    read_ms = getattr(brick, "read_time_ms", 0) if program_time else 0
    try:
        controller.execute_action(brick, a)
        phase = ""
        brick.wait(controller.STEP_TIME)
        phase = "observe_state"
        sp = checked_state(controller, controller.observe_state(brick), controller.N_STATES)
        phase = "obtain_reward"
        r = checked_reward(controller, controller.obtain_reward(brick, s, a, sp))
        phase = ""
        if program_time:
            wait = program_time_ms(controller, brick, read_ms)
            if wait:
                brick.wait(wait)  # the NXC loop's own time after the reward
    except _PASSED_THROUGH:
        raise
    except (
        BaseException
    ) as exc:  # a brick's PortError too: the message says where in the controller
        if phase == "":
            raise
        raise controller_error(controller, phase, exc) from exc
    if read_battery:
        brick.battery_level()
    return sp, r


def program_time_ms(controller, brick, read_ms_before: int = 0) -> int:
    """The brick time (ms) a step's own program took outside ``Wait``: the controller's
    ``PROGRAM_TIME_MS`` (the loop's display, tone and update) plus what the step's sensor reads
    cost on the brick (a simulated brick's ``read_time_ms`` since ``read_ms_before``: NXC's
    ``SensorUS`` takes ``sonar_read_ms``, 15-30 ms, each call). So a step that read no sonar
    (wander-2 with a bumper pressed) is charged the loop alone. A brick that keeps no
    ``read_time_ms`` (a real one passes its time for real) adds nothing."""
    return controller.PROGRAM_TIME_MS + getattr(brick, "read_time_ms", 0) - read_ms_before


def reflex_step(controller, brick, step: int) -> None:
    """One step of a reflex controller: ``control(brick, step)``, then wait ``STEP_TIME``, then
    the program's own time (:func:`program_time_ms`)."""
    cls = type(controller)
    read_ms = getattr(brick, "read_time_ms", 0)
    call_controller(controller, "control", brick, step)
    brick.wait(cls.STEP_TIME)
    wait = program_time_ms(controller, brick, read_ms)
    if wait:
        brick.wait(wait)


#: the names of nxtsim 0.1 (a controller was a "task"), deprecated for one release (this layer
#: sits below nxtsim.controller, so it says so itself rather than through controller.deprecation)
_RENAMED = {
    "call_task": "call_controller",
    "new_task": "new_controller",
    "task_error": "controller_error",
}


def __getattr__(name: str) -> Any:
    new = _RENAMED.get(name)
    if new is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(
        f"{__name__}.{name} is deprecated: use {__name__}.{new} (the old name goes after one "
        "release)",
        DeprecationWarning,
        stacklevel=2,
    )
    return globals()[new]
