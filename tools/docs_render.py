"""The text of the docs' generated blocks, from the data ``tools/docs_tables.py`` collects.

Each renderer takes the data of :func:`docs_tables.compute` (as stored in docs/generated.json)
and returns the block's text; every figure in that text is read from the data, and every claim
that depends on a figure is worded from it (a sentence that says "the paper's" only when the
solved policy matches the paper's table), so that rerunning the commands rewrites the prose too.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable

__all__ = ["MODELS", "RENDERERS", "DOC_WIDTH"]

#: the models of the tables: (label, task collected from with random actions, model file the docs name)
MODELS = (("wander-1", "random_walk", "m1.npz"), ("wander-2", "wander-2", "m2.npz"))
DOC_WIDTH = 100  # characters per line of the docs' prose
TABLES = {"wander-1": "Table 5", "wander-2": "Table 6"}
#: the turn away from and the turn towards the contact of the left-bumper state s2
AWAY, TOWARDS = "a3", "a2"


def _fill(text: str, bullet: bool = False) -> str:
    """``text`` wrapped to the docs' width (as a list item when ``bullet``), with a newline."""
    text = text.replace("%", " %")
    if bullet:
        return (
            textwrap.fill(text, width=DOC_WIDTH, initial_indent="- ", subsequent_indent="  ") + "\n"
        )
    return textwrap.fill(text, width=DOC_WIDTH) + "\n"


def _cell(row: dict) -> str:
    learned = row["learned_mean"]
    return f"{row['success_rate']:.2f} / " + (f"{learned:.0f}" if learned is not None else "-")


def sweep_table(data: dict) -> str:
    """The success rate / mean learned step table over alpha x gamma, one row per model and alpha."""
    cfg = data["config"]
    gammas = cfg["gammas"]
    by = {(r["model"], r["alpha"], r["gamma"]): r for r in data["sweep"]}
    head = "| model | alpha | " + " | ".join(
        (f"gamma {g:g}" if i == 0 else f"{g:g}") for i, g in enumerate(gammas)
    ) + " |"  # fmt: skip
    lines = [head, "|---|---|" + "---|" * len(gammas)]
    for label, _, _ in MODELS:
        for a in cfg["alphas"]:
            cells = " | ".join(_cell(by[(label, a, g)]) for g in gammas)
            lines.append(f"| {label} | {a:g} | {cells} |")
    return "\n".join(lines) + "\n"


def precision_text(data: dict) -> str:
    """The fixed-point against float paragraph of docs/offline-study.md."""
    p, q = data["precision"]["illustrative"], data["precision"]["wander-1"]
    n = data["config"]["precision_seeds"]
    steps = data["config"]["steps"]
    parted = q["policy_agreement"] < 1 or p["policy_agreement"] < 1
    text = (
        f"`precision` runs fixed and float learners on the same random streams ({n} learners, "
        f"{steps} steps, alpha {p['alpha']:g}, gamma {p['gamma']:g}): on the illustrative model "
        f"the largest |dQ| is {p['max_abs_dq']:.3g} (mean |dQ| {p['mean_abs_dq']:.3g}, mean dQ "
        f"{p['mean_dq']:.2g}), and {p['policy_agreement']:.0%} of the learners end with the same "
        f"policy. On the collected wander-1 model {q['policy_agreement']:.0%} end with the same "
        f"policy and the optimal one is reached by {q['optimal_fixed']:.0%} in fixed point and "
        f"{q['optimal_float']:.0%} in float; the largest |dQ| is {q['max_abs_dq']:.3g} (mean "
        f"|dQ| {q['mean_abs_dq']:.3g})"
        + (
            "; where the policies differ, a tiny difference flipped a greedy choice and the two "
            "runs parted."
            if parted
            else "."
        )  # fmt: skip
    )
    return _fill(text)


def illustrative_text(data: dict) -> str:
    """The sweep of the hand-written wander-1 model, in a paragraph of docs/offline-study.md."""
    cfg = data["config"]
    by = {(r["alpha"], r["gamma"]): r for r in data["illustrative"]}
    a, (g1, g2) = 0.02, (0.8, 0.9)
    if (a, g1) not in by or (a, g2) not in by:
        return ""
    learned = [r for r in data["illustrative"] if r["learned_mean"] is not None]
    fast = min(learned, key=lambda r: r["learned_mean"])
    always = [x for x in cfg["alphas"]
              if all(by[(y, g)]["success_rate"] == 1 for y in cfg["alphas"] if y <= x
                     for g in cfg["gammas"])]  # fmt: skip
    top = max(cfg["alphas"])
    late = [by[(top, g)] for g in cfg["gammas"]]
    steps = [r["learned_mean"] for r in late if r["learned_mean"] is not None]
    text = (
        f"On the illustrative hand-written wander-1 model (`nxtsim.analysis.examples`), alpha {a:g} "
        f"with gamma {g1:g} and {g2:g} learns in {by[(a, g1)]['learned_mean']:.0f} and "
        f"{by[(a, g2)]['learned_mean']:.0f} steps on average ({by[(a, g1)]['success_rate']:.0%} "
        f"and {by[(a, g2)]['success_rate']:.0%} success; the fastest configuration, alpha "
        f"{fast['alpha']:g} with gamma {fast['gamma']:g}, takes {fast['learned_mean']:.0f})"
        + (f"; every learner succeeds at alpha <= {max(always):g}" if always else "")
        + (
            f", and alpha {top:g} learns late ({min(steps):.0f}-{max(steps):.0f} steps) and less "
            f"often ({100 * min(r['success_rate'] for r in late):.0f}-"
            f"{max(r['success_rate'] for r in late):.0%} success)."
            if steps
            else "."
        )  # fmt: skip
    )
    return _fill(text)


def _q(data: dict, label: str, state: str, action: str) -> float:
    """Q*(state, action) of the solved model ``label`` (states and actions named s1.., a1..)."""
    return data["solve"][label]["q"][int(state[1:]) - 1][int(action[1:]) - 1]


def _row(data: dict, label: str, state: str, action: str) -> dict:
    """The contact study's row of ``label`` for (state, action)."""
    rows = data["contacts"][label]["rows"]
    return next(r for r in rows if r["state"] == state and r["action"] == action)


def _ties(solved: dict) -> str:
    """The states whose optimal actions tie, as "s4 a2 or a3"."""
    return ", ".join(f"{s} {' or '.join(a)}" for s, a in solved["policy"].items() if len(a) > 1)


def _commands(steps: int) -> str:
    """The commands that collect and solve the two models, as a user types them."""
    extra = f" --steps {steps}" if steps != 20000 else ""
    return "; ".join(
        f"`nxtsim collect {task}{extra} --out {file}; nxtsim solve {file} --task {label}`"
        for label, task, file in MODELS
    )


def _near_note(data: dict) -> str:
    """wander-2's near state s1: its best turn's Q* against forward's."""
    best = max(_q(data, "wander-2", "s1", "a2"), _q(data, "wander-2", "s1", "a3"))
    forward = _q(data, "wander-2", "s1", "a4")
    return (
        f"in the near state s1 the best turn's Q* is {best:.2f} against {forward:.2f} for forward"
    )


def _policies(data: dict) -> tuple[bool, str]:
    """Whether both solved policies are the paper's, and a clause that says what they are."""
    parts, both = [], True
    for label, _, _ in MODELS:
        solved, table = data["solve"][label], TABLES[label]
        if solved["expected_policy_match"]:
            ties = _ties(solved)
            notes = [f"ties {ties}"] if ties else []
        else:
            both = False
            table = f"not {table} for {label}"
            notes = [", ".join(f"{s} {' or '.join(a)}" for s, a in solved["policy"].items())]
        if label == "wander-2":
            notes.append(_near_note(data))
        parts.append(table + (f" ({'; '.join(notes)})" if notes else ""))
    return both, " and ".join(parts)


def _s2_margins(data: dict) -> tuple[str, str]:
    """Q* of s2's turn away against the turn towards the contact, wander-1 then wander-2."""
    w1 = f"{_q(data, 'wander-1', 's2', AWAY):.2f} against {_q(data, 'wander-1', 's2', TOWARDS):.2f}"
    w2 = f"{_q(data, 'wander-2', 's2', AWAY):.2f} against {_q(data, 'wander-2', 's2', TOWARDS):.2f}"
    return w1, w2


def readme_optimal(data: dict) -> str:
    """README's bullet on the optimal policies of the collected models."""
    both, policies = _policies(data)
    w1, w2 = _s2_margins(data)
    head = ("The simulated robot's optimal policies are the paper's." if both
            else "The simulated robot's optimal policies are not all the paper's.")  # fmt: skip
    steps = data["config"]["collect_steps"]
    text = (
        f"**{head}** Value iteration on {steps:,} random steps ({_commands(steps)}) gives "
        f"{policies}. In s2 the turn away is worth Q* {w1} towards the contact in wander-1, "
        f"{w2} in wander-2."
    )
    return _fill(text, bullet=True)


def readme_contacts(data: dict) -> str:
    """README's bullet on the contact study of wander-1."""
    away, towards = _row(data, "wander-1", "s2", AWAY), _row(data, "wander-1", "s2", TOWARDS)
    onward = _row(data, "wander-1", "s3", TOWARDS)
    to_s3 = towards["next"].get("s3", 0.0)
    both = away["freed"] > 0.5 and towards["freed"] > 0.5
    steps = data["config"]["collect_steps"]
    extra = f" --steps {steps}" if steps != 20000 else ""
    text = (
        f"**The contact study** (`nxtsim analyze contacts wander-1{extra}`, docs/physics.md) "
        f"shows why the gap is small: from s2 the turn away frees the bar in {away['freed']:.2f} "
        f"of the steps, the turn towards it in {towards['freed']:.2f} (and {to_s3:.2f} lead to "
        f"s3, from which the next turn frees it in {onward['freed']:.2f})."
        + (" Both escape." if both else "")
    )
    return _fill(text, bullet=True)


def physics_optimal(data: dict) -> str:
    """docs/physics.md's paragraph on the optimal policies and their margins."""
    _, policies = _policies(data)
    w1, w2 = _s2_margins(data)
    one = (_row(data, "wander-1", "s2", AWAY), _row(data, "wander-1", "s2", TOWARDS))
    two = (_row(data, "wander-2", "s2", AWAY), _row(data, "wander-2", "s2", TOWARDS))
    slower = two[0]["freed"] < one[0]["freed"] and two[1]["freed"] < one[1]["freed"]
    steps = data["config"]["collect_steps"]
    text = (
        f"Value iteration on a model from {steps:,} random steps of the default robot "
        f"({_commands(steps)}) gives {policies}. In s2, Q* of the turn away is {w1} for the turn towards the contact in wander-1 "
        f"({w2} in wander-2"
        + (
            ", where the spin at power 50 is slower and a jammed corner stays jammed longer"
            if slower
            else ""
        )  # fmt: skip
        + f": `nxtsim analyze contacts wander-2` has s2 {AWAY} free the bar in "
        f"{two[0]['freed']:.2f} of the steps, {TOWARDS} in {two[1]['freed']:.2f})."
    )
    return _fill(text)


def _next_text(row: dict) -> str:
    return ", ".join(f"{s} {p:.2f}" for s, p in row["next"].items())


def physics_contacts(data: dict) -> str:
    """docs/physics.md's table of the contact study of wander-1, and its histograms."""
    study = data["contacts"]["wander-1"]
    names = data["solve"]["wander-1"]["action_names"]
    lines = [
        f"For the default robot (seed {study['seed']}, {study['contact_steps']} of "
        f"{study['steps']:,} steps begun in contact):",
        "",
        "| state | action | n | freed | 95 % interval | P(s' \\| s, a) |",
        "|---|---|---|---|---|---|",
    ]
    for r in study["rows"]:
        freed = "-" if r["freed"] is None else f"{r['freed']:.2f}"
        lo, hi = r["ci"]
        name = names[int(r["action"][1:]) - 1]
        lines.append(f"| {r['state']} | {r['action']} {name} | {r['n']} | {freed} | "
                     f"{lo:.2f}-{hi:.2f} | {_next_text(r)} |")  # fmt: skip
    where = study["bar_position_cm"]
    ends = sum(n for edge, n in where.items() if float(edge) >= 6 or float(edge) + 2 <= -6)
    share = ends / max(1, sum(where.values()))
    hist = ", ".join(f"{k}: {v}" for k, v in where.items())
    angles = ", ".join(f"{k}: {v}" for k, v in study["incidence_deg"].items())
    lines += ["", _fill(
        f"Where the bar touches (contact points per 2 cm across the bar, left positive, by the "
        f"bin's left edge): {hist} — {share:.0%} on the angled ends (|y| >= 6 cm). Wall incidence "
        f"(degrees from head-on, per 15): {angles}."
    ).rstrip("\n")]  # fmt: skip
    return "\n".join(lines) + "\n"


#: the generated blocks, by marker name
RENDERERS: dict[str, Callable[[dict], str]] = {
    "sweep-table": sweep_table,
    "precision": precision_text,
    "illustrative-sweep": illustrative_text,
    "optimal-policies": readme_optimal,
    "contact-study": readme_contacts,
    "physics-optimal": physics_optimal,
    "physics-contacts": physics_contacts,
}
