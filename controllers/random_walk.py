"""random_walk: wander-1's states and actions with the actions drawn uniformly at random.

For the off-line model (paper 4.3.2): "at each step an action was selected according to a
discrete uniform distribution", and the counts of (s, a, s') were logged. Use it with
``nxtsim collect`` or ``nxtsim run random_walk``; any controller runs the same way with ``--epsilon 1``.
"""

from nxtsim.controllers.wander1 import Wander1


class RandomWalk(Wander1):
    NAME = "random_walk"
    DESCRIPTION = "wander-1 with uniform random actions, for data collection (paper 4.3.2)"
    EPSILON = 1.0  # always explore: uniform random actions
    N_STEPS = 20000
    EXPECTED_POLICY = None  # nothing is learned worth comparing


CONTROLLER = RandomWalk
