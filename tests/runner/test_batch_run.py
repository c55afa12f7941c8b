"""A robot's run in a batch is its single run: the same steps.csv rows and summary."""

from __future__ import annotations

import pytest

from nxtsim.errors import RunError
from nxtsim.runner.batch import run_batch
from nxtsim.runner.run import RunOptions, run_controller


@pytest.mark.parametrize("task", ["wander-1", "wander-2"])
def test_each_robot_of_a_batch_runs_its_single_run(task, tmp_path):
    seeds, steps = [0, 5, 11], 120
    options = [RunOptions(controller=task, arena="A", steps=steps, seed=k) for k in seeds]
    rows: dict[int, list[str]] = {n: [] for n in range(len(seeds))}
    runs = run_batch(options, on_step=lambda st: rows[st.index].append(st.row()))
    for n, seed in enumerate(seeds):
        out = tmp_path / f"{task}-{seed}"
        single = run_controller(RunOptions(controller=task, arena="A", steps=steps, seed=seed,
                                     out=str(out)), plots=False)  # fmt: skip
        logged = (out / "steps.csv").read_text(encoding="utf-8").splitlines()[1:]  # the rows
        assert rows[n] == logged, f"seed {seed}: steps.csv rows differ"
        alone = run_controller(RunOptions(controller=task, arena="A", steps=steps, seed=seed),
                         write_files=False)  # fmt: skip
        assert runs[n].summary == alone.summary
        assert runs[n].learner.state_dict() == single.learner.state_dict()
    assert len({tuple(r) for r in rows.values()}) == len(seeds)  # the seeds made different runs


def test_a_batch_refuses_runs_that_cannot_share_a_learner():
    with pytest.raises(RunError, match="parameters"):
        run_batch([RunOptions(controller="wander-1", steps=5, seed=0),
                   RunOptions(controller="wander-1", steps=5, seed=1, alpha=0.5)])  # fmt: skip
    with pytest.raises(RunError, match="one controller"):
        run_batch([RunOptions(controller="wander-1", steps=5),
                   RunOptions(controller="wander-2", steps=5)])  # fmt: skip


def test_reproduce_batches_give_the_single_runs_figures():
    from nxtsim.analysis.reproduce import run_case, run_case_batch

    got = run_case_batch(("wander-3", "C", 80, [2, 3], {}))
    assert got == [run_case(("wander-3", "C", 80, seed)) for seed in (2, 3)]


def test_physics_sweep_batches_give_the_single_units_results():
    from nxtsim.analysis.sweep import (
        make_units,
        physics_batches,
        run_physics_batch,
        run_physics_unit,
    )

    units = make_units("physics", alphas=[0.02, 0.2], gammas=[0.9], epsilons=[0.3], seeds=3,
                       steps=100, controller="wander-2", arena="A")  # fmt: skip
    batches = physics_batches(units, 2)
    assert sorted(len(b) for b in batches) == [1, 1, 2, 2]  # per grid point, seeds over 2 workers
    assert all(len({u["alpha"] for u in b}) == 1 for b in batches)
    for batch in batches:
        assert run_physics_batch(batch) == [run_physics_unit(u) for u in batch]
