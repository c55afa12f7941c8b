"""A sweep folder is reused only by the same sweep: same model, parameters and code."""

from __future__ import annotations

import json

import pytest

from nxtsim.analysis.examples import illustrative_wander1_model
from nxtsim.analysis.sweep import make_units, run_sweep
from nxtsim.analysis.sweep_folder import SWEEP_FILE, code_version
from nxtsim.cli import main
from nxtsim.errors import RunError


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("m")
    coarse = illustrative_wander1_model(samples_per_pair=20).save(d / "coarse.npz")
    fine = illustrative_wander1_model(samples_per_pair=100).save(d / "fine.npz")
    return str(coarse), str(fine)


def _units(model, **kw):
    args = dict(alphas=[0.02], gammas=[0.9], epsilons=[0.3], seeds=6, steps=150, model=model)
    args.update(kw)
    return make_units("model", **args)


def test_a_folder_of_another_model_is_refused_then_recomputed_with_force(models, tmp_path):
    coarse, fine = models
    out = tmp_path / "sw"
    first = run_sweep(_units(coarse), out, plots=False)
    with pytest.raises(RunError, match="another sweep's results.*model_sha256.*--force"):
        run_sweep(_units(fine), out, plots=False)
    assert run_sweep(_units(coarse), out, plots=False) == first  # the same sweep resumes
    forced = run_sweep(_units(fine), out, plots=False, force=True)
    assert forced == run_sweep(_units(fine), tmp_path / "fresh", plots=False)
    assert json.loads((out / SWEEP_FILE).read_text())["code"] == code_version()


def test_other_parameters_or_code_are_refused_but_the_grid_may_grow(models, tmp_path):
    coarse, _ = models
    out = tmp_path / "sw"
    run_sweep(_units(coarse), out, plots=False)
    with pytest.raises(RunError, match="steps: 150 there, 200 now"):
        run_sweep(_units(coarse, steps=200), out, plots=False)
    rows = run_sweep(_units(coarse, alphas=[0.02, 0.05]), out, plots=False)
    assert [r["alpha"] for r in rows] == [0.02, 0.05]
    record = json.loads((out / SWEEP_FILE).read_text())
    (out / SWEEP_FILE).write_text(json.dumps({**record, "code": "nxtsim 0.0.1 source x"}))
    with pytest.raises(RunError, match="code: 'nxtsim 0.0.1 source x' there"):
        run_sweep(_units(coarse), out, plots=False)
    (out / SWEEP_FILE).unlink()
    with pytest.raises(RunError, match="no sweep.json"):
        run_sweep(_units(coarse), out, plots=False)


def test_the_sweep_command_refuses_clearly(models, tmp_path, capsys):
    coarse, fine = models
    out = str(tmp_path / "cli")
    common = ["--seeds", "4", "--steps", "100", "--out", out, "--workers", "1", "--no-plots"]
    assert main(["sweep", coarse, *common]) == 0
    capsys.readouterr()
    assert main(["sweep", fine, *common]) == 2
    assert "cannot reuse" in capsys.readouterr().err
    assert main(["sweep", fine, *common, "--force"]) == 0


@pytest.mark.parametrize("executor", ["dask://", "dask://:8786", "dask://host", "dask://host:x"])
def test_a_dask_address_without_host_or_port_is_a_clean_error(models, tmp_path, executor):
    with pytest.raises(RunError, match="dask://HOST:PORT"):
        run_sweep(_units(models[0]), tmp_path / "d", executor=executor, plots=False)
