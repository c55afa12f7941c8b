"""The one place a controller class's constants are checked, when the controller is loaded.

:func:`check_controller_class` refuses a constant of the wrong kind or out of range with a
:class:`~nxtsim.errors.ControllerError` naming the controller file, the class, the constant, the
value and what is allowed, before anything runs (so no constant gives a traceback later). The limits
are the brick's:

* ``N_STATES`` and ``N_ACTIONS`` at most :data:`MAX_STATES` and :data:`MAX_ACTIONS` (256: a state
  or an action number, and each state's policy entry, fits in a byte), and their product at most
  :data:`MAX_PAIRS` (4096). The NXT gives a program 64 KB of RAM; the paper's template keeps a
  32-bit ``long`` Q value and a 32-bit visit count per state-action pair, 8 bytes a pair, so 4096
  pairs take 32 KB, half of it, leaving the rest for V, the policy, the transition counts' row and
  the program's own variables. The paper's largest task is 16 x 9 = 144 pairs.
* ``STEP_TIME`` 1 .. :data:`MAX_STEP_TIME_MS` (60,000 ms) and ``PROGRAM_TIME_MS``
  0 .. 60,000 ms: a step longer than a minute leaves the robot driving blind for that long (the
  paper's steps are 250 ms), and a simulated step advances that much physics.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable

from nxtsim.controller.deprecation import renamed_names
from nxtsim.errors import ControllerError, exception_text, value_text

__all__ = [
    "MAX_STATES",
    "MAX_ACTIONS",
    "MAX_PAIRS",
    "MAX_STEP_TIME_MS",
    "MAX_POWER",
    "check_controller_class",
    "exception_text",
    "value_text",
]

MAX_STATES = 256  #: a state number fits in a byte
MAX_ACTIONS = 256  #: an action number (a policy entry) fits in a byte
MAX_PAIRS = 4096  #: N_STATES x N_ACTIONS: Q (long) + count (long) = 32 KB of the NXT's 64 KB
MAX_STEP_TIME_MS = 60_000  #: one minute: the robot acts blind for a whole step
MAX_POWER = 100  #: motor power in % (the firmware's -100..100)
MAX_NAME = 64  #: characters of a controller's NAME (it names run folders and the Octave log)

_RAM_REASON = (
    "the brick keeps a 32-bit Q value and a 32-bit visit count per state-action pair in the "
    "NXT's 64 KB of program RAM"
)
_TIME_REASON = "a step longer than a minute leaves the robot acting blind that long"


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: object) -> bool:
    return (_is_int(v) or isinstance(v, float)) and math.isfinite(v)


def _is_action(v: object, n_actions: int) -> bool:
    """A 1-based action: an int (or a numpy integer) in 1..n_actions."""
    if isinstance(v, bool) or not hasattr(v, "__index__") or hasattr(v, "shape") and v.shape:
        return False
    try:
        return 1 <= v.__index__() <= n_actions
    except Exception:  # noqa: BLE001 - an object whose __index__ fails is no action
        return False


_shown = value_text


class _Checker:
    """Raises a ControllerError naming the file, the class and the constant."""

    def __init__(self, cls: type):
        self.cls = cls
        self.where = f"{getattr(cls, 'SOURCE', '<unknown>')}: {cls.__name__}"

    def fail(self, name: str, allowed: str, value: object) -> None:
        raise ControllerError(f"{self.where}.{name} must be {allowed}, got {_shown(value)}")

    def int_in(self, name: str, low: int, high: int, reason: str = "") -> int:
        v = getattr(self.cls, name)
        if not _is_int(v) or not low <= v <= high:
            why = f" ({reason})" if reason else ""
            self.fail(name, f"an integer in {low}..{high}{why}", v)
        return v

    def number_in(self, name: str, ok: Callable[[float], bool], allowed: str) -> None:
        v = getattr(self.cls, name)
        if not (_is_number(v) and ok(v)):
            self.fail(name, allowed, v)

    def text(self, name: str) -> str:
        v = getattr(self.cls, name)
        if not isinstance(v, str):
            self.fail(name, "a text", v)
        return v


def check_controller_class(cls: type) -> None:
    """Raise ControllerError if a Controller's constants describe no controller nxtsim can run."""
    c = _Checker(cls)
    name = c.text("NAME")
    if not name or len(name) > MAX_NAME or any(ch in name for ch in "/\\\0") or name in (".", ".."):
        c.fail("NAME", f"a text of 1..{MAX_NAME} characters without / or \\ (it names files)", name)
    c.text("DESCRIPTION")
    c.int_in("STEP_TIME", 1, MAX_STEP_TIME_MS, f"ms; {_TIME_REASON}")
    c.int_in("PROGRAM_TIME_MS", 0, MAX_STEP_TIME_MS, f"ms; {_TIME_REASON}")
    c.int_in("N_STEPS", 1, 10**12)
    _check_init(c)
    if hasattr(cls, "N_STATES"):
        _check_learning(c)


def _check_init(c: _Checker) -> None:
    """The run makes the controller with ``TheClass()``: its ``__init__`` may take no argument."""
    try:
        sig = inspect.signature(c.cls)
    except (TypeError, ValueError):
        return
    needed = [
        p.name
        for p in sig.parameters.values()
        if p.default is p.empty
        and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    ]
    if needed:
        raise ControllerError(
            f"{c.where}.__init__ must take no argument (the run makes the controller with "
            f"{c.cls.__name__}()), but it needs {', '.join(needed)}: give them defaults, or make "
            "them class constants"
        )


def _check_learning(c: _Checker) -> None:
    """The constants of a QLearningController: sizes, learning parameters, policies, names."""
    from nxtsim.learning.schedules import ALPHA_SCHEDULE_NAMES

    cls = c.cls
    n_s = c.int_in("N_STATES", 1, MAX_STATES, f"at most {MAX_STATES}: {_RAM_REASON}")
    n_a = c.int_in("N_ACTIONS", 1, MAX_ACTIONS, f"at most {MAX_ACTIONS}: {_RAM_REASON}")
    if n_s * n_a > MAX_PAIRS:
        raise ControllerError(
            f"{c.where}: N_STATES x N_ACTIONS = {n_s} x {n_a} = {n_s * n_a} must be at most "
            f"{MAX_PAIRS}: {_RAM_REASON} (8 bytes a pair: 4096 pairs take 32 KB, half of the "
            "64 KB; the paper's largest task is 16 x 9)"
        )
    c.number_in("ALPHA", lambda v: 0 <= v <= 1, "a number in 0..1 (the learning rate)")
    c.number_in("GAMMA", lambda v: 0 <= v < 1, "a number in [0, 1) (the discount rate)")
    c.number_in("EPSILON", lambda v: 0 <= v <= 1, "a number in 0..1 (exploration probability)")
    c.number_in("LEAST_EXPLORED", lambda v: 0 <= v <= 1, "a number in 0..1 (a share)")
    if cls.ALPHA_SCHEDULE not in ALPHA_SCHEDULE_NAMES:
        c.fail("ALPHA_SCHEDULE", "one of " + ", ".join(ALPHA_SCHEDULE_NAMES), cls.ALPHA_SCHEDULE)
    _check_initial_policy(c, n_s, n_a)
    _check_expected_policy(c, n_s, n_a)
    _check_wheel_powers(c, n_a)
    for name, n, what in (("STATE_NAMES", n_s, "state"), ("ACTION_NAMES", n_a, "action")):
        names = getattr(cls, name)
        ok = isinstance(names, (tuple, list)) and all(isinstance(x, str) for x in names)
        if not ok or len(names) not in (0, n):
            c.fail(name, f"a tuple of {n} names (texts), one per {what}, or empty", names)


def _check_initial_policy(c: _Checker, n_s: int, n_a: int) -> None:
    v = c.cls.INITIAL_POLICY
    one = _is_action(v, n_a)
    per_state = isinstance(v, (tuple, list)) and len(v) == n_s
    if not one and not (per_state and all(_is_action(a, n_a) for a in v)):
        c.fail(
            "INITIAL_POLICY",
            f"an action in 1..{n_a} (for every state) or a tuple of one per state ({n_s} "
            f"actions in 1..{n_a})",
            v,
        )


def _check_expected_policy(c: _Checker, n_s: int, n_a: int) -> None:
    v = c.cls.EXPECTED_POLICY
    if v is None:
        return
    allowed = (
        f"None or a tuple of {n_s} sets of actions in 1..{n_a}, one set per state (the "
        "acceptable actions), e.g. make_expected(4, 3, {2, 3}) from nxtsim.learning.policy"
    )
    if not isinstance(v, (tuple, list)) or len(v) != n_s:
        c.fail("EXPECTED_POLICY", allowed, v)
    for i, ok in enumerate(v, 1):
        if not isinstance(ok, (set, frozenset)):
            c.fail("EXPECTED_POLICY", allowed + f"; state {i} has no set", v)
        if not ok:
            c.fail("EXPECTED_POLICY", allowed + f"; the set of state {i} is empty", v)
        if not all(_is_action(a, n_a) for a in ok):
            c.fail("EXPECTED_POLICY", allowed + f"; state {i} names {_shown(set(ok))}", v)


def _check_wheel_powers(c: _Checker, n_a: int) -> None:
    v = c.cls.WHEEL_POWERS
    if v is None:
        return
    allowed = (
        f"None or a dict of action (1..{n_a}) to its (left, right) wheel powers, each in "
        f"-{MAX_POWER}..{MAX_POWER} %"
    )
    if not isinstance(v, dict):
        c.fail("WHEEL_POWERS", allowed, v)
    for a, pair in v.items():
        if not (_is_int(a) and 1 <= a <= n_a):
            c.fail("WHEEL_POWERS", allowed + f"; action {_shown(a)} does not exist", v)
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
            c.fail("WHEEL_POWERS", allowed + f"; action {a} has no (left, right) pair", v)
        if not all(_is_number(p) and abs(p) <= MAX_POWER for p in pair):
            c.fail("WHEEL_POWERS", allowed + f"; action {a} has {_shown(pair)}", v)


#: the name of nxtsim 0.1 (a controller was a "task"), deprecated for one release
__getattr__ = renamed_names(__name__, {"check_task_class": "check_controller_class"})
