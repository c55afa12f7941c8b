"""Why a run did not learn the expected policy, in a line or two read from the run itself.

For each state whose learned action is not one the controller expects, it reads the run's log: when the
state first took the action it learned and what that step paid, and how many times the learner updated each
expected action there (the exploration counts of summary.json). The usual story on the course
robot is lock-in (README, "The paper's results, reproduced"): Q starts at 0, a tie goes to the
lowest action, so the first turn a contact state tries is a2; if it pays, it is exploited from
then on, and the expected turn is tried only by exploration, ~15 updates of alpha = 0.02 bringing
its Q to a quarter of its value.
"""

from __future__ import annotations

from pathlib import Path

from nxtsim.runner.steps_csv import read_columns

__all__ = ["why_not_learned"]

#: updates of an action at which a constant alpha has taken it about halfway to its value:
#: (1 - alpha)^n = 1/2 gives n ~ 0.69 / alpha
HALFWAY = 0.69


def _first_tries(steps_csv: Path) -> dict[tuple[str, str], tuple[int, str, str]]:
    """The first logged step of each (state, action): (step, next state, reward)."""
    cols = read_columns(steps_csv, "step", "s", "a", "sp", "reward")
    first: dict[tuple[str, str], tuple[int, str, str]] = {}
    for step, s, a, sp, r in zip(
        cols["step"], cols["s"], cols["a"], cols["sp"], cols["reward"], strict=True
    ):
        first.setdefault((s, a), (int(step), sp, r))
    return first


def _alpha_text(alpha: dict) -> tuple[str, float | None]:
    if alpha.get("kind") == "constant":
        return f"alpha {alpha['value']:g}", float(alpha["value"])
    return f"the {alpha.get('kind', '?')} alpha schedule", None


def why_not_learned(summary: dict, steps_csv: Path, limit: int = 2) -> list[str]:
    """At most ``limit`` lines, one per state the run got wrong, then what to try; empty when the
    run learned its expected policy or declares none."""
    expected = summary.get("expected_policy")
    if not expected or summary.get("expected_policy_match") or not Path(steps_csv).exists():
        return []
    first = _first_tries(Path(steps_csv))
    counts = summary.get("exploration") or []
    alpha_text, alpha = _alpha_text(summary.get("parameters", {}).get("alpha", {}))
    lines = []
    for i, (state, want) in enumerate(expected.items()):
        got = summary["policy"].get(state)
        if got in want or len(lines) >= limit:
            continue
        tried = first.get((state, got))
        row = counts[i] if i < len(counts) else []
        want_counts = ", ".join(f"{a} {row[int(a[1:]) - 1]} times" for a in want if row)
        line = f"{state} learned {got}, not {' or '.join(want)}: "
        if tried:
            step, sp, r = tried
            line += f"its first {got} (step {step}) led to {sp} with reward {r}; "
        line += f"it updated {want_counts} at {alpha_text}"
        if alpha and row and all(row[int(a[1:]) - 1] < HALFWAY / alpha for a in want):
            line += ", too few to overtake: lock-in (README, 'The paper's results, reproduced')"
        lines.append(line)
    if lines:
        lines.append(
            "try --alpha-schedule inverse-visits (eq. 9's 1/k per state and action), and see "
            "how often this robot learns it: nxtsim reproduce --vary"
        )
    return lines
