"""``nxtsim controllers``: list the controllers shipped with nxtsim."""

from __future__ import annotations

import argparse

NAME = "controllers"
HELP = "list the controllers that nxtsim ships"


def add_arguments(p: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    from nxtsim.controller.registry import builtin_controllers, load_controller
    from nxtsim.controller.template import QLearningController

    print(f"{'name':<13} {'kind':<10} {'states x actions':<17} {'steps':>6}  description")
    for name in builtin_controllers():
        cls = load_controller(name)
        if issubclass(cls, QLearningController):
            kind, size = "Q-learning", f"{cls.N_STATES} x {cls.N_ACTIONS}"
        else:
            kind, size = "reflex", "-"
        print(f"{name:<13} {kind:<10} {size:<17} {cls.N_STEPS:>6}  {cls.DESCRIPTION}")
    return 0
