"""Sweeps: value lists and ranges, equal results on serial, process-pool and Dask executors,
restart skipping finished units, files and figures."""

from __future__ import annotations

import csv
import json

import pytest

from nxtsim.analysis.examples import illustrative_wander1_model
from nxtsim.analysis.sweep import make_units, parse_values, run_sweep, unit_key
from nxtsim.cli import main
from nxtsim.errors import RunError


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    return str(illustrative_wander1_model().save(tmp_path_factory.mktemp("m") / "w1.npz"))


def _units(model_path, **kw):
    args = dict(alphas=[0.02, 0.1], gammas=[0.8, 0.9], epsilons=[0.3], seeds=12, steps=300,
                model=model_path, record_every=50)  # fmt: skip
    args.update(kw)
    return make_units("model", **args)


def test_parse_values():
    assert parse_values("0.01,0.02") == [0.01, 0.02]
    assert parse_values("0.01:0.1:10")[:3] == [0.01, 0.02, 0.03] and len(parse_values("0:1:5")) == 5
    assert parse_values("0.005, 0.01:0.02:2") == [0.005, 0.01, 0.02]
    with pytest.raises(RunError, match="start:stop:count"):
        parse_values("0.1:0.2", "alpha")
    with pytest.raises(RunError, match="--gamma"):
        parse_values("abc", "gamma")
    with pytest.raises(RunError, match=r"gamma must be in \[0, 1\), got 1\.0"):
        make_units("model", alphas=[0.1], gammas=[1.0], epsilons=[0.3], seeds=1, steps=1)


@pytest.mark.slow
def test_executors_give_identical_results(model_path, tmp_path):
    from distributed import Client, LocalCluster

    units = _units(model_path)
    serial = run_sweep(units, tmp_path / "serial", executor="serial", plots=False)
    pool = run_sweep(units, tmp_path / "pool", executor="process", workers=2, plots=False)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:  # fmt: skip
        dask = run_sweep(units, tmp_path / "dask", executor=client, plots=False)
    assert serial == pool == dask
    assert len(serial) == 4 and [r["alpha"] for r in serial] == [0.02, 0.02, 0.1, 0.1]
    texts = {(tmp_path / d / "results.csv").read_text() for d in ("serial", "pool", "dask")}
    assert len(texts) == 1
    for r in serial:
        assert 0.0 <= r["success_rate"] <= 1.0 and r["regret_mean"] >= 0.0


def test_restart_skips_finished_units(model_path, tmp_path):
    units = _units(model_path)
    out = tmp_path / "sw"
    first = run_sweep(units[:2], out, plots=False)
    assert len(first) == 2
    log = (out / "units.jsonl").read_text().splitlines()
    assert len(log) == 2
    # a cut line (interrupted write) is simply run again
    (out / "units.jsonl").write_text("\n".join(log) + '\n{"key": "trunc')
    calls = []
    import nxtsim.analysis.sweep as sw

    real = sw.run_one

    def counting(unit):
        calls.append(unit_key(unit))
        return real(unit)

    sw.run_one = counting
    try:
        rows = run_sweep(units, out, plots=False)
    finally:
        sw.run_one = real
    assert sorted(calls) == sorted(unit_key(u) for u in units[2:])
    assert rows == run_sweep(units, tmp_path / "fresh", plots=False)


@pytest.mark.slow
def test_sweep_command_writes_csv_and_pngs(model_path, tmp_path, capsys):
    out = tmp_path / "cli"
    rc = main(["sweep", model_path, "--alpha", "0.02,0.05", "--gamma", "0.8:0.9:2", "--seeds", "8",
               "--steps", "200", "--out", str(out), "--workers", "1", "--json"])  # fmt: skip
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 4
    with open(out / "results.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [float(r["gamma"]) for r in table] == [0.8, 0.9, 0.8, 0.9]
    for name in ("heatmap_success.png", "heatmap_steps.png", "learning_curves.png"):
        assert (out / name).stat().st_size > 1000
    assert main(["sweep", "--out", str(out)]) == 2
    assert "MODEL.npz or --physics" in capsys.readouterr().err


def test_physics_sweep_serial_equals_process_pool(tmp_path):
    units = make_units("physics", alphas=[0.02], gammas=[0.9], epsilons=[0.3], seeds=2, steps=150,
                       controller="wander-1", arena="A")  # fmt: skip
    assert len(units) == 2 and {u["seed_index"] for u in units} == {0, 1}
    serial = run_sweep(units, tmp_path / "s", executor="serial", plots=False)
    pool = run_sweep(units, tmp_path / "p", executor="process", workers=2, plots=False)
    assert serial == pool and len(serial) == 1
    assert serial[0]["regret_mean"] is None and 0.0 <= serial[0]["success_rate"] <= 1.0
    lines = (tmp_path / "s" / "units.jsonl").read_text().splitlines()
    assert all("policy" in json.loads(x)["result"] for x in lines)
