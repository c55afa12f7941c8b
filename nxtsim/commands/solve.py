"""``nxtsim solve MODEL.npz [--gamma G] [--json]``: value iteration (paper 3.1) on a model."""

from __future__ import annotations

import argparse
import json

NAME = "solve"
HELP = (
    "value iteration on a model: V*, Q* and the optimal policy (ties as sets), as the paper's table"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="a model file (.npz) from nxtsim collect or nxtsim model")
    parser.add_argument("--gamma", type=float, default=0.9, help="discount rate (default 0.9)")
    parser.add_argument(
        "--tie-tol",
        type=float,
        default=None,
        help="actions within this of the best Q* count as ties (default 1%% of max|R|/(1-gamma))",
    )
    parser.add_argument(
        "--task",
        help="compare with this controller's expected policy (Tables 5, 6): a name or a .py path",
    )
    parser.add_argument("--markdown", action="store_true", help="print the table as markdown")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from nxtsim.analysis.model import FrequentistModel, value_iteration
    from nxtsim.controller.registry import controller_info, find_controller
    from nxtsim.errors import ModelError

    if not 0.0 <= args.gamma < 1.0:
        raise ModelError(f"--gamma must be in [0, 1), got {args.gamma}")
    if args.tie_tol is not None and not (np.isfinite(args.tie_tol) and args.tie_tol >= 0):
        raise ModelError(
            f"--tie-tol must be a finite number >= 0 (0: exact ties only), got {args.tie_tol!r}"
        )
    model = FrequentistModel.load(args.model)
    sol = value_iteration(model, args.gamma, tie_tol=args.tie_tol)
    task = args.task or model.provenance.get("task")
    info = controller_info(args.task) if args.task else find_controller(task)
    if info is not None:
        if (info.n_states, info.n_actions) != (model.n_states, model.n_actions):
            raise ModelError(
                f"{args.model}: the model is {model.n_states}x{model.n_actions} but controller "
                f"{info.name} is {info.n_states}x{info.n_actions}"
            )
    unseen = [[int(s) + 1, int(a) + 1] for s, a in zip(*np.nonzero(model.unseen), strict=True)]
    if args.json:
        print(json.dumps(_solution_json(sol, model, info, unseen), indent=2))
    else:
        _print_solution(sol, model, info, unseen, markdown=args.markdown)
    return 0


def _solution_json(sol, model, info, unseen: list[list[int]]) -> dict:
    """``--json``: the solution, the controller, the pairs never seen, the model's provenance."""
    out = sol.to_dict()
    out["task"] = info.name if info else None
    out["unseen_pairs"] = unseen
    out["provenance"] = model.provenance
    expected = info.expected if info else None
    if expected is not None:
        out["expected_policy_match"] = all(
            bool(sol.policy_sets[i] & expected[i]) and sol.policy_sets[i] <= expected[i]
            for i in range(model.n_states)
        )
    return out


def _print_solution(sol, model, info, unseen: list[list[int]], markdown: bool) -> None:
    """The optimal policy as the paper's table, then gamma, V* and the pairs never seen."""
    from nxtsim.learning.policy import format_policy_table

    state_names, action_names = _names(info, model)
    print(
        format_policy_table(
            list(sol.policy_sets),
            info.expected if info else None,
            state_names=state_names,
            action_names=action_names,
            markdown=markdown,
            learned_header="Optimal action",
        )
    )
    if not state_names or not action_names:
        print(
            f"(s1..s{model.n_states} are the model's states and a1..a{model.n_actions} its "
            "actions; the model records no names: give --task, or collect it from a run)"
        )
    print()
    print(f"gamma {sol.gamma}, {sol.iterations} iterations, ties within {sol.tie_tol:.4g}")
    print("V* = " + " ".join(f"s{i + 1}:{v:.4f}" for i, v in enumerate(sol.V)))
    if unseen:
        pairs = ", ".join(f"(s{s}, a{a})" for s, a in unseen)
        print(f"warning: never seen in the data (self-loop, reward 0): {pairs}")


def _names(info, model) -> tuple[list[str] | None, list[str] | None]:
    """State and action names: the shipped controller's, else those the model's provenance recorded."""
    if info is not None:
        return list(info.state_names), list(info.action_names)
    prov = model.provenance

    def fitting(names, n):
        return [str(x) for x in names] if isinstance(names, list) and len(names) == n else None

    return (
        fitting(prov.get("state_names"), model.n_states),
        fitting(prov.get("action_names"), model.n_actions),
    )
