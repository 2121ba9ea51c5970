"""The Chapter 4 arm study (arm_studies.chapter4_arm): the verdict's logic and one short regeneration."""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from arm_studies.chapter4_arm import claims
from arm_studies.chapter4_arm.readings import LEDGER
from arm_studies.chapter4_arm.runs import metrics_of
from arm_studies.chapter4_arm.study import main
from arm_studies.common.claims import unknown_thresholds

MAIN = LEDGER.value("main")
END_EFFECTOR = LEDGER.replaced(space="end-effector")


def metrics(e0=0.05, rms=0.0005, mx=0.004, sat=0, status="finished", joints=None):
    """A run's metrics; ``joints``: (RMS, max) after 0.2 s per joint, against mismatches 0.05 rad, 0.05 rad, 0.02 m."""
    joints = joints or ((0.0005, 0.002), (0.0005, 0.002), (0.0002, 0.001))
    return {"initial_ee_error": e0, "rms_ee_after": rms, "max_ee_after": mx, "saturated_samples_after": sat,
            "status": status, "initial_joint_error": [0.05, 0.05, 0.02],
            "rms_joint_error_after": [r for r, _ in joints], "max_joint_error_after": [m for _, m in joints],
            "saturated_samples_after_per_joint": [sat, 0, 0]}


@pytest.mark.parametrize("m, word", [
    (metrics(), "confirmed"),                               # 1 % and 8 % of the 50 mm mismatch
    (metrics(mx=0.006), "partly confirmed"),                # max 12 %: only the RMS condition holds
    (metrics(sat=1), "partly confirmed"),                   # saturated after 0.2 s
    (metrics(rms=0.0011, mx=0.004), "not confirmed"),       # RMS 2.2 %
    (metrics(status="diverged"), "not confirmed"),
])
def test_the_end_effector_reading_is_its_stated_criterion(m, word):
    assert LEDGER.value("closely") == {"max_fraction": 0.10, "rms_fraction": 0.02}
    assert claims.verdict(m, END_EFFECTOR)["verdict"] == word
    assert unknown_thresholds(claims.CLAIMS, LEDGER) == []


@pytest.mark.parametrize("joints, word", [
    (None, "confirmed"),                                                          # every joint 1 % / 4-5 %
    (((0.0005, 0.002), (0.0005, 0.002), (0.00045, 0.001)), "partly confirmed"),   # joint 3 RMS 2.25 %
    (((0.0005, 0.006), (0.0005, 0.002), (0.0002, 0.001)), "partly confirmed"),    # joint 1 max 12 %
    (((0.0011, 0.002), (0.0011, 0.002), (0.00045, 0.001)), "not confirmed"),      # no joint meets its RMS
])
def test_the_texts_reading_judges_each_joint_against_its_own_mismatch(joints, word):
    m = metrics(joints=joints)                  # the end effector is within its limits in every case
    assert LEDGER.value("space") == "joint"
    assert claims.verdict(m)["verdict"] == word
    assert claims.verdict(m, END_EFFECTOR)["verdict"] == "confirmed"


def test_the_joint_space_claim_is_computed_from_the_joint_errors_of_the_run():
    """Joint 3 off by 0.6 mm after 0.2 s (3 % of its 20 mm mismatch), joints 1-2 on the reference: the end
    effector is off by the same 0.6 mm (about 1 % of its mismatch), the joint criterion fails joint 3's RMS."""
    t = np.arange(241) * LEDGER.value("period")
    ref = np.column_stack([np.sin(t), np.cos(t), 0.5 + 0.1 * np.sin(t)])
    pos = ref.copy()
    pos[0] += (0.05, -0.05, 0.02)
    pos[t >= 0.2, 2] += 0.0006
    log = SimpleNamespace(t=t, position=pos, ref_position=ref, effort=np.zeros((241, 3)), status="finished",
                          saturations=[0, 0, 0])
    m = metrics_of(log, {})
    assert m["initial_joint_error"] == pytest.approx([0.05, 0.05, 0.02])
    assert m["rms_joint_error_after"] == pytest.approx([0.0, 0.0, 0.0006])
    assert m["rms_ee_after"] == pytest.approx(0.0006) and m["initial_ee_error"] > 0.03     # the same window
    assert m["window_s"] == pytest.approx([0.2, 2.4])
    v = claims.verdict(m)
    assert v["parts"]["joint_3"]["rms_fraction"] == pytest.approx(0.03) and not v["parts"]["joint_3"]["rms_ok"]
    assert v["verdict"] == "partly confirmed"
    assert claims.verdict(m, END_EFFECTOR)["verdict"] == "confirmed"


@pytest.mark.slow   # regenerates the Sec. 4.5 arm study (`make test-fast` leaves it out)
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
