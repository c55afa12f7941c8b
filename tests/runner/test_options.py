"""One options model: the library names parameters, the command line names flags."""

from __future__ import annotations

import pytest

from nxtsim.cli import main
from nxtsim.controller.registry import load_controller
from nxtsim.errors import OptionError
from nxtsim.runner.options import RunOptions, make_learner


@pytest.mark.parametrize(
    "field, value, parameter, flag",
    [
        ("epsilon", 1.5, "epsilon", "--epsilon"),
        ("gamma", 1.0, "gamma", "--gamma"),
        ("steps", 0, "steps", "--steps"),
        ("alpha_schedule", "slow", "alpha_schedule", "--alpha-schedule"),
        ("fp", 0, "fp", "--fp"),
    ],
)
def test_bad_option_names_parameter_then_flag(field, value, parameter, flag, tmp_path, capsys):
    opts = RunOptions(**{field: value})
    with pytest.raises(OptionError) as info:
        opts.validate(load_controller("wander-1"))
    assert info.value.parameter == parameter
    assert str(info.value).startswith(f"{parameter} ") and "--" not in str(info.value)
    argv = {"epsilon": ["--epsilon", "1.5"], "gamma": ["--gamma", "1.0"], "steps": ["--steps", "0"],
            "fp": ["--fp", "0"]}.get(field)  # fmt: skip
    if argv is None:  # argparse itself refuses a schedule name outside its choices
        return
    assert main(["run", *argv, "--out", str(tmp_path / "r"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {flag} ") and repr(value) in err
    assert not (tmp_path / "r").exists()  # checked before anything is written


def test_every_alpha_schedule_builds_a_learner():
    cls = load_controller("wander-1")
    kinds = {
        make_learner(cls, RunOptions(alpha_schedule=k), None).alpha_schedule.kind
        for k in ("constant", "inverse-visits", "decreasing")
    }
    assert kinds == {"constant", "inverse-visits", "decreasing"}


def test_sweep_knows_all_three_schedules(tmp_path):
    from nxtsim.analysis.examples import illustrative_wander1_model
    from nxtsim.analysis.sweep import make_units, run_model_unit

    model = illustrative_wander1_model()
    path = model.save(tmp_path / "m.npz")
    units = make_units("model", alphas=[0.05], gammas=[0.9], epsilons=[0.3], seeds=2, steps=50,
                       model=str(path), alpha_schedule="decreasing")  # fmt: skip
    out = run_model_unit(units[0])
    assert 0.0 <= out["success_rate"] <= 1.0
    with pytest.raises(OptionError, match="alpha_schedule must be one of"):
        make_units("model", alphas=[0.05], gammas=[0.9], epsilons=[0.3], seeds=2, steps=50,
                   model=str(path), alpha_schedule="slow")  # fmt: skip
