"""The composite study (arm_studies.composite): the text's schedule, the verdicts against the ledger's margin,
and one short regeneration that reads every reading of the ledger."""
from __future__ import annotations

import pytest

import json

import numpy as np

from arm_studies.common.claims import unknown_thresholds
from arm_studies.composite import claims, runs
from arm_studies.composite.readings import LEDGER
from arm_studies.composite.study import main

T = 0.01


def test_composite_schedule_and_verdicts():
    changes = runs.schedule_changes(T)
    assert sorted({c.k for c in changes}) == [40, 258, 300]
    assert [c.values["variant"] for c in changes if c.joint == "joint_1"] == [1, 2, 1]
    t = np.arange(360) * T
    v = runs.schedule_variant(t)
    assert v[39] == 2 and v[40] == 1 and v[257] == 1 and v[258] == 2 and v[299] == 2 and v[300] == 1
    m = {label: {"status": "finished", "rms_ee_error": x, "rms_ee_error_after": y}
         for label, x, y in [("control 1 only", 4.0, 1.0), ("control 2 only", 4.5, 1.2),
                             ("rule-switched", 3.9, 1.1), ("classifier-switched", 4.2, 0.9),
                             ("dissertation's schedule", 3.0, 0.5)]}
    random = {"rms_ee_error": 3.95, "rms_ee_error_after": 0.95}
    got = {(r["run"], r["window"]): r["verdict"] for r in claims.verdicts(m, random)}
    # random switching is in the verdict itself: beating both fixed controls is not enough
    assert got[("rule-switched", "whole run")] == claims.BEATS
    assert got[("rule-switched", "after 0.4 s")] == claims.NOT_BEATS
    assert got[("classifier-switched", "whole run")] == claims.NOT_BEATS
    assert got[("classifier-switched", "after 0.4 s")] == claims.BEATS
    slower = claims.verdicts(m, {"rms_ee_error": 3.5, "rms_ee_error_after": 0.5})
    assert {(r["run"], r["window"]): r["verdict"] for r in slower}[("rule-switched", "whole run")] == \
        claims.BEATS_FIXED_ONLY
    own = {r["window"]: r["beats_both"] for r in claims.verdicts(m, random) if r["run"] == claims.RANDOM}
    assert own == {"whole run": True, "after 0.4 s": True}     # the null model against the fixed controls
    # The margin is the ledger's: beating control 1 by 0.1 is not enough at a margin of 0.2.
    strict = {(r["run"], r["window"]): r["beats_both"] for r in claims.verdicts(m, random,
                                                                                LEDGER.replaced(margin=0.2))}
    assert not strict[("rule-switched", "whole run")] and strict[("dissertation's schedule", "whole run")]
    assert unknown_thresholds(claims.CLAIMS, LEDGER) == []


def test_mimics_is_judged_against_always_control_2():
    judge = lambda a, base, k: claims.MIMICS.judge({"agreement": a, "always_control_2": base, "kappa": k},  # noqa: E731
                                                   LEDGER)
    assert judge(0.73, 0.83, 0.11) == "not confirmed"       # below the majority class: no mimicry
    assert judge(0.90, 0.83, 0.40) == "partly"
    assert judge(0.95, 0.83, 0.80) == "confirmed"
    assert LEDGER.value("mimic_kappa") == 0.6


@pytest.mark.slow
def test_a_short_regeneration_reads_every_reading_and_opens_the_page_with_the_ledger(tmp_path):
    book = LEDGER.replaced(classifier_probes={"rls seed 1": {"seed": 1}}, random={"seeds": (0,), "p1": 0.25,
                                                                                  "dwell": 5}, timing_repeats=1)
    out, page = tmp_path / "figures", tmp_path / "page.md"
    with book.tracking() as used:
        code = main(["--out", str(out), "--report", str(page), "--jobs", "1", "--quiet"],
                    ledger=book)
    assert code == 0
    assert set(book.names) - used == set()
    doc = json.loads((out / "metrics.json").read_text())
    assert [label for label, _ in book.value("rule_readings")] == [r["label"] for r in doc["rule_readings"]]
    assert [label for label, _ in book.value("classifier_readings")] == [r["label"] for r in doc["classifier_readings"]]
    assert doc["mimics"]["verdict"] in claims.MIMICS.verdicts
    assert set(doc["probes"]) == {"bundled", "rls seed 1"}
    text = page.read_text()
    assert text.index("## Readings") < text.index("## Setup") and "| `selection` |" in text
    n = len(book.value("rule_readings"))
    windows = tuple(f"| {run} | {w} |" for run in ("rule-switched", "classifier-switched")
                    for w in ("whole run", "after 0.4 s"))
    rule_rows = [line for line in text.splitlines() if line.startswith(windows[:2])]
    assert len(rule_rows) == 2 and all(f'(OCR: "{claims.BEATS_BOTH.ocr}")' in r and f"of {n} readings" in r
                                       for r in rule_rows)
    m = len(book.value("classifier_readings")) + 1          # and the one probe net
    assert sum(f"of {m} readings" in line for line in text.splitlines() if line.startswith(windows[2:])) == 2
    assert f"| {claims.RANDOM} | whole run |" in text and f'(OCR: "{claims.MIMICS.ocr}")' in text
    for png in ("reference.png", "error.png", "switching.png"):
        assert (out / png).stat().st_size > 1000 and f"](figures/{png})" in text
