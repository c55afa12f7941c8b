"""The docs' figures that commands produce, written into the docs by running those commands.

Command line (from the repository's folder, once nxtsim is installed; under a minute on 2 cores)::

    python tools/docs_tables.py [--root .] [--work DIR]   # run the commands, rewrite the docs
    python tools/docs_tables.py --render-only             # rewrite the docs from the stored data

It runs the documented commands exactly as a user runs them (``nxtsim collect``, ``nxtsim sweep
--json``, ``nxtsim solve --json``, ``nxtsim analyze precision --json``, ``nxtsim analyze contacts
--json``) and writes what they give between two marker comments in the .md files of :data:`DOCS`::

    <!-- BEGIN generated:NAME (python tools/docs_tables.py) -->
    ...
    <!-- END generated:NAME -->

The figures: the sweep table of README.md and docs/offline-study.md, the precision figures of
docs/offline-study.md, the optimal policies and their Q* of README.md and docs/physics.md, and the
contact study of README.md and docs/physics.md (the text of each block: ``tools/docs_render.py``).
The data they were made from goes to ``docs/generated.json``, with the same commands' results on
a small configuration (:data:`REDUCED`). ``tests/project/test_docs_tables.py`` checks that every block
holds what the stored data renders to (a hand edit of a figure fails) and reruns the small
configuration: when a change to the simulator, a controller, the learner or a command changes its
figures, the test fails until this script is run again, so the docs cannot go stale unnoticed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # docs_render, beside this file

from docs_render import MODELS, RENDERERS  # noqa: E402

__all__ = [
    "Config",
    "FULL",
    "REDUCED",
    "DOCS",
    "DATA_FILE",
    "COMMAND",
    "nxtsim",
    "compute",
    "render",
    "generated_blocks",
    "rendered_docs",
    "write_docs",
    "main",
]

COMMAND = "python tools/docs_tables.py"
DOCS = ("README.md", "docs/offline-study.md", "docs/physics.md")
DATA_FILE = "docs/generated.json"
_BLOCK = re.compile(
    r"(<!-- BEGIN generated:(?P<name>[\w-]+) [^>]*-->\n)(?P<body>.*?)(<!-- END generated:(?P=name) -->)",
    re.S,
)


@dataclass(frozen=True)
class Config:
    """What the commands are run with."""

    alphas: tuple[float, ...]
    gammas: tuple[float, ...]
    seeds: int  # learners per configuration
    steps: int  # learning steps per learner
    collect_steps: int  # random steps of each collected model
    epsilon: float = 0.3
    precision_seeds: int = 20
    arena: str = "A"
    collect_seed: int = 0
    executor: str = "process"


#: the configuration the docs show (the commands of README.md and docs/offline-study.md)
FULL = Config(
    alphas=(0.01, 0.02, 0.05, 0.1, 0.2),
    gammas=(0.5, 0.7, 0.8, 0.9, 0.95),
    seeds=100,
    steps=2000,
    collect_steps=20000,
)
#: a small configuration whose results are stored beside the full ones, for the test to rerun
REDUCED = Config(
    alphas=(0.02, 0.1),
    gammas=(0.8, 0.9),
    seeds=5,
    steps=300,
    collect_steps=2000,
    precision_seeds=5,
    executor="serial",
)


def nxtsim(*argv: str) -> str:
    """Run ``nxtsim ARGV`` in this process, as the command line does; returns its output."""
    from nxtsim.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main([str(a) for a in argv])
    if status != 0:
        raise RuntimeError(f"nxtsim {' '.join(map(str, argv))} exited with status {status}")
    return out.getvalue()


def _values(values) -> str:
    return ",".join(f"{v:g}" for v in values)


def _sweep(cfg: Config, model: Path, label: str, work: Path) -> list[dict]:
    rows = json.loads(
        nxtsim(
            "sweep",
            model,
            "--alpha",
            _values(cfg.alphas),
            "--gamma",
            _values(cfg.gammas),
            "--epsilon",
            f"{cfg.epsilon:g}",
            "--seeds",
            cfg.seeds,
            "--steps",
            cfg.steps,
            "--out",
            work / "sweeps" / label,
            "--executor",
            cfg.executor,
            "--no-plots",
            "--json",
        )  # fmt: skip
    )
    return [
        {
            "model": label,
            "alpha": r["alpha"],
            "gamma": r["gamma"],
            "success_rate": r["success_rate"],
            "learned_mean": r["learned_mean"],
        }  # fmt: skip
        for r in rows
    ]


def _solve(model: Path, label: str) -> dict:
    """``nxtsim solve MODEL --task LABEL --json``: the optimal policy, Q* and the names."""
    solved = json.loads(nxtsim("solve", model, "--task", label, "--json"))
    return {
        "policy": solved["policy"],
        "q": [[round(x, 6) for x in row] for row in solved["Q"]],
        "expected_policy_match": solved["expected_policy_match"],
        "action_names": solved["provenance"]["action_names"],
    }


def _contacts(cfg: Config, label: str, work: Path) -> dict:
    """``nxtsim analyze contacts LABEL --json``: the contact study of a task's random steps."""
    return json.loads(
        nxtsim(
            "analyze",
            "contacts",
            label,
            "--arena",
            cfg.arena,
            "--steps",
            cfg.collect_steps,
            "--seed",
            cfg.collect_seed,
            "--png",
            work / f"contacts-{label}.png",
            "--json",
        )  # fmt: skip
    )


def compute(cfg: Config, work: Path) -> dict:
    """Run the commands of ``cfg`` in the folder ``work``; the figures the docs show."""
    from nxtsim.analysis.examples import illustrative_wander1_model

    sweep, models, solve, contacts = [], {}, {}, {}
    for label, task, _ in MODELS:
        model = work / f"{label}.npz"
        nxtsim("collect", task, "--arena", cfg.arena, "--steps", cfg.collect_steps,
               "--seed", cfg.collect_seed, "--out", model)  # fmt: skip
        models[label] = model
        sweep += _sweep(cfg, model, label, work)
        solve[label] = _solve(model, label)
        contacts[label] = _contacts(cfg, label, work)
    illustrative = work / "illustrative.npz"
    illustrative_wander1_model().save(illustrative)
    precision = {
        "illustrative": json.loads(
            nxtsim(
                "analyze",
                "precision",
                "--steps",
                cfg.steps,
                "--seeds",
                cfg.precision_seeds,
                "--json",
            )
        ),  # fmt: skip
        "wander-1": json.loads(
            nxtsim(
                "analyze",
                "precision",
                models["wander-1"],
                "--steps",
                cfg.steps,
                "--seeds",
                cfg.precision_seeds,
                "--json",
            )
        ),  # fmt: skip
    }
    for p in precision.values():
        p.pop("model", None)  # names the model file, a temporary path
    return {
        "config": asdict(cfg),
        "sweep": sweep,
        "illustrative": _sweep(cfg, illustrative, "illustrative", work),
        "precision": precision,
        "solve": solve,
        "contacts": contacts,
    }


def render(name: str, data: dict) -> str:
    """The text of the block ``name`` for ``data`` (as :func:`compute` returns it)."""
    if name not in RENDERERS:
        raise KeyError(f"no renderer for the generated block {name!r} (tools/docs_render.py)")
    return RENDERERS[name](data)


def generated_blocks(text: str) -> dict[str, list[str]]:
    """The bodies of the generated blocks of a document, by marker name."""
    found: dict[str, list[str]] = {}
    for m in _BLOCK.finditer(text):
        found.setdefault(m.group("name"), []).append(m.group("body"))
    return found


def rendered_docs(root: Path, data: dict) -> dict[Path, str]:
    """Every doc of :data:`DOCS` under ``root`` with its generated blocks rewritten for ``data``."""
    out = {}
    for name in DOCS:
        path = root / name
        text = path.read_text(encoding="utf-8")
        out[path] = _BLOCK.sub(
            lambda m: m.group(1) + render(m.group("name"), data) + m.group(4), text
        )
    return out


def write_docs(root: Path, data: dict) -> list[Path]:
    """Rewrite every generated block of the docs under ``root``; returns the files changed.

    Every doc is rendered before any is written, so a block that cannot be rendered leaves them
    all as they were."""
    new = rendered_docs(root, data)
    changed = [p for p, text in new.items() if p.read_text(encoding="utf-8") != text]
    for path in changed:
        path.write_text(new[path], encoding="utf-8")
    return changed


def _run_commands(work: Path) -> dict:
    """The full and the reduced configurations' data, as stored (one JSON round trip)."""
    (work / "full").mkdir(parents=True, exist_ok=True)
    (work / "reduced").mkdir(parents=True, exist_ok=True)
    data = compute(FULL, work / "full")
    data["reduced"] = compute(REDUCED, work / "reduced")
    return json.loads(json.dumps(data))  # the docs render from what the test reads


def main(argv: list[str] | None = None) -> int:
    """Run the full and the reduced configurations, store their data, rewrite the docs."""
    parser = argparse.ArgumentParser(prog=COMMAND, description=__doc__.split("\n")[0])
    parser.add_argument("--root", default=str(Path(__file__).resolve().parents[1]),
                        help="the repository (default: the one this script is in)")  # fmt: skip
    parser.add_argument(
        "--work", help="folder for the models and sweeps (default: a temporary one)"
    )
    parser.add_argument("--render-only", action="store_true",
                        help=f"rewrite the blocks from the stored {DATA_FILE} without running "
                             "the commands (after a change to tools/docs_render.py)")  # fmt: skip
    args = parser.parse_args(argv)
    root = Path(args.root)
    if args.render_only:
        data = json.loads((root / DATA_FILE).read_text(encoding="utf-8"))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            data = _run_commands(Path(args.work or tmp))
    changed = write_docs(root, data)
    if not args.render_only:
        (root / DATA_FILE).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        print(f"wrote {root / DATA_FILE}")
    for path in changed:
        print(f"updated {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
