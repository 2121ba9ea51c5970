"""arm_graph.sweep_study: study-function runs keyed by their configuration, cached, serial == 2 workers."""
from __future__ import annotations

import pytest

import json

import numpy as np

from arm_graph.sweep_study import StudyRun, execute_study, metrics_or_raise, run_studies


def noisy_mean(config: dict) -> dict:
    """A study function: a number that depends on every bit of the configuration (and a NaN)."""
    rng = np.random.default_rng(config["seed"])
    x = rng.normal(size=config["n"]) * config["scale"]
    return {"mean": float(x.mean()), "third": float(x[2]), "nan": float("nan"), "n": config["n"]}


FN = f"{__name__}:noisy_mean"


def grid():
    return [StudyRun(FN, {"seed": s, "n": 50, "scale": sc}) for s in (0, 1, 2) for sc in (0.1, 1.0 / 3.0)]


def test_the_key_is_the_configuration_hash_and_the_order_of_the_keys_does_not_count():
    a = StudyRun(FN, {"seed": 0, "n": 5, "scale": 1.0})
    b = StudyRun(FN, {"scale": 1.0, "n": 5, "seed": 0})
    assert a.key() == b.key() and len(a.key()) == 64
    assert StudyRun(FN, {"seed": 1, "n": 5, "scale": 1.0}).key() != a.key()
    assert StudyRun("other.module:noisy_mean", a.config).key() != a.key()


def test_a_failing_study_run_is_an_error_row_not_an_exception():
    r = execute_study(StudyRun(FN, {"seed": 0}))
    assert r.status == "error" and "KeyError" in r.error and r.metrics is None
    assert execute_study(StudyRun("no_colon", {})).status == "error"


@pytest.mark.slow
def test_serial_and_two_workers_give_the_same_numbers_and_the_cache_skips_finished_runs(tmp_path):
    serial = metrics_or_raise(run_studies(grid(), serial=True))
    assert serial[0] == json.loads(json.dumps(noisy_mean(grid()[0].config)))
    out = tmp_path / "grid"
    dask = metrics_or_raise(run_studies(grid(), workers=2, out=out, imports=(__name__,)))
    assert json.dumps(dask) == json.dumps(serial)              # bit for bit (NaN included)
    lines = (out / "runs.jsonl").read_text().splitlines()
    assert len(lines) == len(grid())
    cached = metrics_or_raise(run_studies(grid() + [grid()[0]], serial=True, out=out))
    assert json.dumps(cached) == json.dumps(serial + serial[:1])
    assert len((out / "runs.jsonl").read_text().splitlines()) == len(grid())   # nothing ran again
