"""The Chapter 4 arm study (arm_studies.chapter4_arm): the verdict's logic and one short regeneration."""
from __future__ import annotations

import json

import pytest

from arm_studies.chapter4_arm import claims
from arm_studies.chapter4_arm.readings import LEDGER
from arm_studies.chapter4_arm.study import main
from arm_studies.common.claims import unknown_thresholds

MAIN = LEDGER.value("main")

pytestmark = pytest.mark.slow   # regenerates the Sec. 4.5 arm study (`make test-fast` leaves it out)


def metrics(e0=0.05, rms=0.0005, mx=0.004, sat=0, status="finished"):
    return {"initial_ee_error": e0, "rms_ee_after": rms, "max_ee_after": mx, "saturated_samples_after": sat,
            "status": status}


@pytest.mark.parametrize("m, word", [
    (metrics(), "confirmed"),                               # 1 % and 8 % of the 50 mm mismatch
    (metrics(mx=0.006), "partly"),                          # max 12 %: only the RMS condition holds
    (metrics(sat=1), "partly"),                             # saturated after 0.2 s
    (metrics(rms=0.0011, mx=0.004), "not confirmed"),       # RMS 2.2 %
    (metrics(status="diverged"), "not confirmed"),
])
def test_the_verdict_is_the_stated_criterion(m, word):
    assert LEDGER.value("closely") == {"max_fraction": 0.10, "rms_fraction": 0.02}
    assert claims.verdict(m)["verdict"] == word
    assert unknown_thresholds(claims.CLAIMS, LEDGER) == []


def test_a_short_regeneration_writes_the_page_figures_and_metrics_and_check_compares_them(tmp_path, capsys):
    out, page = tmp_path / "figures", tmp_path / "page.md"
    args = ["--out", str(out), "--report", str(page), "--motions", "--quiet"]
    with LEDGER.tracking() as used:
        assert main(args) == 0
    assert set(LEDGER.names) - used == {"motions"}          # every reading used; --motions replaced that one
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc["runs"]) == {MAIN}
    assert set(doc["runs"][MAIN]) == set(LEDGER.value("controllers")) | set(LEDGER.value("probes"))
    m = doc["runs"][MAIN]["dnn"]
    assert m["status"] == "finished" and m["initial_ee_error"] > 0.03
    assert doc["verdict"] == claims.verdict(m)
    text = page.read_text()
    assert f"**Verdict: {doc['verdict']['verdict']}.**" in text
    for png in (f"{MAIN}.png", f"{MAIN}_joints.png"):
        assert (out / png).stat().st_size > 1000 and f"](figures/{png})" in text     # linked relative to the page
    assert main(args + ["--check"]) == 0                    # the regeneration is identical
    page.write_text(text.replace("Verdict", "verdict"))
    assert main(args + ["--check"]) == 1
    assert f"differs from a fresh run: {page}" in capsys.readouterr().err
