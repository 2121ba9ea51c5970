"""The mapping study (arm_studies.mapping): every setting from the ledger, claims against the ledger,
serial and two workers give the same files."""
from __future__ import annotations

import pytest

import json

from arm_studies.common.claims import unknown_thresholds
from arm_studies.mapping import claims, report, runs
from arm_studies.mapping.readings import LEDGER
from arm_studies.mapping.study import main


def test_every_reading_of_the_ledger_is_used_and_every_claim_threshold_is_declared(tmp_path):
    book = LEDGER.replaced(samples=8, epochs=2, inits=1)
    with book.tracking() as used:
        work = runs.plan(book)
        results = [runs.train_one(r.config) for r in work]
        summary = runs.summarise(work, results, book)
        report.readme(summary, report.table(summary, book), book)
    assert set(book.names) - used == set()
    assert unknown_thresholds(claims.CLAIMS, LEDGER) == []
    assert {r.config["weights_seed"] for r in work if r.config["algorithm"] == "rls"} == \
           {r.config["weights_seed"] for r in work if r.config["algorithm"] == "backprop"}   # same start


@pytest.mark.slow
def test_serial_and_two_workers_write_the_same_files(tmp_path):
    args = ["--samples", "8", "--epochs", "3", "--inits", "1"]
    assert main(["--out", str(tmp_path / "serial"), "--workers", "1", *args]) == 0
    assert main(["--out", str(tmp_path / "two"), "--workers", "2", "--cache", str(tmp_path / "cache"), *args]) == 0
    names = sorted(p.name for p in (tmp_path / "serial").iterdir())
    assert names == ["README.md", "mapping_gaussian_bump.png", "mapping_sine_product.png", "summary.json", "table.md"]
    for n in names:
        assert (tmp_path / "serial" / n).read_bytes() == (tmp_path / "two" / n).read_bytes(), n
    summary = json.loads((tmp_path / "serial" / "summary.json").read_text())
    assert set(summary["tasks"]) == set(LEDGER.value("tasks"))
