"""The Chapter 4 arm study (arm_studies.chapter4_arm): the verdict's logic and one short regeneration."""
from __future__ import annotations

import json

import pytest

from arm_studies import chapter4_arm as ch4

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
    assert ch4.CLOSELY == {"max_fraction": 0.10, "rms_fraction": 0.02}
    assert ch4.verdict(m)["verdict"] == word


def test_a_short_regeneration_writes_the_page_figures_and_metrics_and_check_compares_them(tmp_path, capsys):
    out, page = tmp_path / "figures", tmp_path / "page.md"
    args = ["--out", str(out), "--report", str(page), "--motions", "--quiet"]
    assert ch4.main(args) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc["runs"]) == {ch4.MAIN}
    assert set(doc["runs"][ch4.MAIN]) == set(ch4.CONTROLLERS) | set(ch4.PROBES)
    m = doc["runs"][ch4.MAIN]["dnn"]
    assert m["status"] == "finished" and m["initial_ee_error"] > 0.03
    assert doc["verdict"] == ch4.verdict(m)
    text = page.read_text()
    assert f"**Verdict: {doc['verdict']['verdict']}.**" in text
    for png in (f"{ch4.MAIN}.png", f"{ch4.MAIN}_joints.png"):
        assert (out / png).stat().st_size > 1000 and f"](figures/{png})" in text     # linked relative to the page
    assert ch4.main(args + ["--check"]) == 0                    # the regeneration is identical
    page.write_text(text.replace("Verdict", "verdict"))
    assert ch4.main(args + ["--check"]) == 1
    assert f"differs from a fresh run: {page}" in capsys.readouterr().err
