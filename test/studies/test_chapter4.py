"""The Chapter 4 command: determinism, the committed page = the code's rendering of the committed metrics,
and the claim evaluators on constructed numbers."""
import copy
import json
import math
from pathlib import Path

import pytest

from arm_studies.chapter4 import study
from arm_studies.chapter4.claims import (CLAIMS, CONFIRMED, NOT_CONFIRMED, NOT_EVALUABLE, NOT_EVALUATED, PARTLY,
                                         evaluate, evaluate_claims, verdict)
from arm_studies.chapter4.grid import _stopped
from arm_studies.chapter4.readings import LEDGER
from arm_studies.chapter4.report import COMMAND, report_markdown
from arm_studies.chapter4.runs import relative_changes, settled_pass
from arm_studies.chapter4.study import main
from arm_studies.common.claims import unknown_thresholds

pytestmark = pytest.mark.slow   # regenerates the Chapter 4 examples (`make test-fast` leaves it out)

ROOT = Path(__file__).resolve().parents[2]
COMMITTED_OUT = ROOT / "docs" / "chapter4"
COMMITTED_REPORT = ROOT / "docs" / "chapter4_report.md"
SCALE = "0.02"      # pass counts x 0.02 (at least 2 passes each), no probes: seconds, not minutes


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """The shortened configuration, generated once (the result of compute() kept for the --check tests)."""
    root = tmp_path_factory.mktemp("chapter4")
    kept = []
    real = study.compute

    def keep(*a, **kw):
        kept.append(real(*a, **kw))
        return copy.deepcopy(kept[-1])

    study.compute = keep
    try:
        with LEDGER.tracking() as used:
            code = main(["--out", str(root / "chapter4"), "--report", str(root / "report.md"), "--scale", SCALE,
                         "--no-probes", "--quiet"])
    finally:
        study.compute = real
    return code, root, kept[0], set(used)


def _check_args(root):
    return ["--out", str(root / "chapter4"), "--report", str(root / "report.md"), "--scale", SCALE, "--no-probes",
            "--check", "--quiet"]


def test_files_and_determinism(generated):
    code, root, _, _ = generated
    assert code == 0
    report = (root / "report.md").read_text()
    assert COMMAND in report and "shortened configuration" in report
    pngs = sorted(p.name for p in (root / "chapter4").glob("*.png"))
    assert len(pngs) == 10
    for name in pngs:
        assert f"](chapter4/{name})" in report            # links relative to the page
        assert (root / "chapter4" / name).stat().st_size < 150_000
    # Determinism: the second, independent run of test_serial_and_two_workers_write_the_same_files gives
    # every one of these files byte for byte (a --check here would only repeat that run serially).


def test_check_notices_a_changed_file(generated, monkeypatch):
    _, root, result, _ = generated
    monkeypatch.setattr(study, "compute", lambda *a, **kw: copy.deepcopy(result))
    assert main(_check_args(root)) == 0
    for path in (root / "report.md", root / "chapter4" / "metrics.json", root / "chapter4" / "ex44.png"):
        old = path.read_bytes()
        path.write_bytes(old + b"\n")
        assert main(_check_args(root)) == 1, path
        path.write_bytes(old)
    assert main(_check_args(root)) == 0


def test_verdicts_in_the_generated_page_are_the_evaluators(generated):
    _, root, _, _ = generated
    result = json.loads((root / "chapter4" / "metrics.json").read_text())
    assert [c["verdict"] for c in evaluate_claims(result)] == [c["verdict"] for c in result["claims"]]
    report = (root / "report.md").read_text()
    for c in result["claims"]:
        assert f"| ({c['claim']}) {c['statement']} | **{c['verdict']}** under the text's reading" in report


def test_every_reading_is_used_and_every_threshold_declared(generated):
    """The runs take their settings from the ledger: without the probes, every reading but the probes' is
    read; every claim's thresholds are ledger readings."""
    *_, used = generated
    assert set(LEDGER.names) - used == {"probes_41", "probe_seeds_41", "probes_42", "probes_44"}
    assert unknown_thresholds(CLAIMS, LEDGER) == []
    assert "## Readings\n\n" in (generated[1] / "report.md").read_text()


def test_serial_and_two_workers_write_the_same_files(generated, tmp_path):
    """A second, independent run (on two workers, into an empty cache) writes every file of the first, serial
    one byte for byte: the study is deterministic and its workers change nothing."""
    _, root, _, _ = generated
    args = ["--report", str(tmp_path / "report.md"), "--scale", SCALE, "--no-probes", "--quiet"]
    assert main(["--out", str(tmp_path / "chapter4"), "--workers", "2", "--cache", str(tmp_path / "cache"),
                 *args]) == 0
    for path in sorted((root / "chapter4").iterdir()):
        assert (tmp_path / "chapter4" / path.name).read_bytes() == path.read_bytes(), path.name
    assert (tmp_path / "report.md").read_bytes() == (root / "report.md").read_bytes()


def test_committed_page_is_the_rendering_of_the_committed_metrics():
    """docs/chapter4_report.md is exactly what the code writes from docs/chapter4/metrics.json, its verdicts
    are what the evaluators compute from those numbers, and every figure it links is committed.
    (`make chapter4` regenerates both; `--check` compares a fresh run byte for byte.)"""
    result = json.loads((COMMITTED_OUT / "metrics.json").read_text())
    assert result["inputs"]["shortened"] == ""
    assert [c["verdict"] for c in evaluate_claims(result)] == [c["verdict"] for c in result["claims"]]
    figures = sorted(p.name for p in COMMITTED_OUT.glob("*.png"))
    page = report_markdown(result, COMMITTED_OUT, COMMITTED_REPORT)
    assert page == COMMITTED_REPORT.read_text()
    for name in figures:
        assert f"](chapter4/{name})" in page


def test_bad_scale_is_refused(capsys, tmp_path):
    assert main(["--out", str(tmp_path), "--scale", "0"]) == 2
    assert "--scale" in capsys.readouterr().err


# -- evaluators on constructed numbers ------------------------------------------------------
def _41(gain, dyn2, static_last, passes=200):
    dyn = [1.0, 0.5, dyn2] + [dyn2] * 3
    st = [1.0] * passes + [static_last]
    return {"gain": gain, "dynamic": {"frozen": dyn, "a-priori": dyn}, "static": {"frozen": st, "a-priori": st}}


def test_verdict_levels():
    assert verdict([]) == NOT_EVALUATED
    assert verdict([{"holds": True}]) == CONFIRMED
    assert verdict([{"holds": True}, {"holds": False}]) == PARTLY
    assert verdict([{"holds": False}]) == NOT_CONFIRMED


def _claim(cid):
    return lambda measured: evaluate(cid, measured)


claim_41a, claim_41b, claim_41c, claim_42, claim_43, claim_44a, claim_44b, claim_45 = (
    _claim(c) for c in ("4.1a", "4.1b", "4.1c", "4.2", "4.3", "4.4a", "4.4b", "4.5"))


def test_claims_41():
    runs = [_41(0.5, 5e-5, 3e-3), _41(0.8, 5e-5, 2e-3)]
    assert claim_41a(runs)["verdict"] == CONFIRMED and claim_41a(runs)["cases"] == 4
    assert claim_41b(runs)["verdict"] == CONFIRMED
    assert claim_41c(runs)["verdict"] == CONFIRMED
    runs = [_41(0.5, 5e-5, 3e-3), _41(0.8, 2e-4, 1e-2)]
    assert claim_41a(runs)["verdict"] == PARTLY
    assert claim_41b(runs)["verdict"] == PARTLY          # 1e-2 is not "about 3e-3" (factor 3)
    # Fewer than 200 static passes cannot confirm "after 200 passes"; a non-finite MSE (None) never holds.
    short = [_41(0.5, 5e-5, 3e-3, passes=20)]
    assert claim_41b(short)["verdict"] == NOT_CONFIRMED
    broken = [_41(0.5, None, 3e-3)]
    assert claim_41a(broken)["verdict"] == NOT_CONFIRMED and claim_41c(broken)["verdict"] == NOT_CONFIRMED


def test_settling():
    assert relative_changes([[1.0, 0.0], [1.0, 0.1], [1.0, 0.1]]) == pytest.approx([0.1, 0.0])
    changes = [0.5, 1e-4, 0.2, 1e-4, 1e-5, 1e-6]
    assert settled_pass(changes, 1e-3) == 4               # below from pass 4 to the end (not pass 2: it rises again)
    assert settled_pass(changes + [0.1], 1e-3) is None    # above at the cap: never
    assert settled_pass([1e-5], 1e-3) == 1


def test_claims_44():
    def r(d, s):
        return {"dynamic": {"settled": {"0.001": d}}, "static": {"settled": {"0.001": s}}}

    assert claim_44a(r(14, 55))["verdict"] == CONFIRMED
    assert claim_44a(r(None, 55))["verdict"] == NOT_CONFIRMED
    assert claim_44a(r(3, None))["verdict"] == CONFIRMED        # never is the slowest
    assert claim_44a(r(None, None))["verdict"] == NOT_CONFIRMED
    assert claim_44b(r(14, 55))["verdict"] == CONFIRMED
    assert claim_44b(r(28, 111))["verdict"] == PARTLY            # factor 2 holds for 28, not for 111
    assert claim_44b(r(None, 6))["verdict"] == NOT_CONFIRMED


def test_claims_42_43_45():
    as_measured = LEDGER.replaced(evaluable_42=True)
    assert evaluate("4.2", {"dynamic": {"frozen": [1.0, 1e-3]}, "static": {"frozen": [1.0, 1e-2]}},
                    as_measured)["verdict"] == CONFIRMED
    assert evaluate("4.2", {"dynamic": {"frozen": [1.0, None]}, "static": {"frozen": [1.0, 1e-2]}},
                    as_measured)["verdict"] == NOT_CONFIRMED
    runs = [{"gain": 0.5, "reference": "u1", "dynamic": {"rms": 0.1}, "static": {"rms": 0.2}},
            {"gain": 0.5, "reference": "u2", "dynamic": {"rms": math.inf}, "static": {"rms": 0.2}}]
    assert claim_43(runs)["verdict"] == PARTLY
    runs = [{"omega": 1.0, "dynamic": {"rms": 0.1, "u_clips": 0}, "static": {"rms": None, "u_clips": 0}}]
    assert claim_45(runs)["verdict"] == CONFIRMED


def test_42_and_45_are_not_evaluable_as_stated_and_the_comparison_is_kept():
    """(4.2): the text gives neither input nor steps, so under the text's reading it is not evaluable; with the
    assumed record and steps (evaluable_42 = True) it is the comparison. (4.5): a command at the limit in more
    than the declared share of the samples makes it not evaluable, below that the comparison decides."""
    r42 = {"dynamic": {"frozen": [1.0, 1e-3]}, "static": {"frozen": [1.0, 1e-2]}}
    assert evaluate("4.2", r42)["verdict"] == NOT_EVALUABLE
    assert evaluate("4.2", r42, LEDGER.replaced(evaluable_42=True))["verdict"] == CONFIRMED
    K = LEDGER.value("samples_42")

    def run(clips):
        return [{"omega": 1.0, "dynamic": {"rms": 0.1, "u_clips": clips}, "static": {"rms": 0.2, "u_clips": 0}}]

    assert evaluate("4.5", run(int(0.6 * K)))["verdict"] == NOT_EVALUABLE
    assert evaluate("4.5", run(int(0.4 * K)))["verdict"] == CONFIRMED
    assert evaluate("4.5", run(int(0.6 * K)))["holds"] == 1         # the measured comparison stays in the row


def test_training_stops_when_its_error_stops_falling():
    assert not _stopped([1.0, 0.5, 0.4], 3, 1e-3)                     # not yet a window of history
    assert not _stopped([1.0, 0.9, 0.8, 0.7, 0.6], 3, 1e-3)          # still falling
    assert _stopped([1.0, 0.5, 0.5, 0.5, 0.5], 3, 1e-3)              # the lowest value has not moved over 3 passes
    assert _stopped([1.0, 0.5, 0.6, 0.7, 0.8], 3, 1e-3)


def test_the_readings_section_puts_the_texts_reading_first(generated):
    _, root, result, _ = generated
    rd = result["readings"]
    assert rd["rows"][0]["readings"] == {} and len(rd["rows"]) == 6
    assert {tuple(sorted(r["readings"].items())) for r in rd["rows"][1:]} == {
        (("r_k", r),) for r in ("pi k/100", "k/100")} | {(("input_form_41", "six terms"), ("r_k", r)) for r in
                                                          ("pi k/100", "k/100")} | {(("input_form_41", "six terms"),)}
    assert len(rd["verdicts_41a"]) == 12 and len(rd["starts_41"]) == 24
    page = (root / "report.md").read_text()
    assert "## The readings side by side" in page and "of 6 readings" in page and "of 12 readings" in page
    for r in rd["starts_41"]:     # the baselines beside the threshold are the same for both start states
        assert set(r["baselines"]) >= {"repeat_last", "least_squares"}
