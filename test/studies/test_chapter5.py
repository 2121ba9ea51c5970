"""The Chapter 5 study (arm_studies/chapter5.py): verdicts computed from the numbers, the committed page true
to its metrics, deterministic figures. The full regeneration is `make chapter5` (about a minute)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from arm_studies import chapter5 as ch5

pytestmark = pytest.mark.slow   # regenerates Chapter 5 figures (`make test-fast` leaves it out)

ROOT = Path(__file__).resolve().parents[2]
METRICS = ROOT / "docs" / "chapter5" / "metrics.json"
REPORT = ROOT / "docs" / "chapter5_report.md"


@pytest.fixture(scope="module")
def committed():
    return json.loads(METRICS.read_text())


def test_committed_verdicts_are_the_claim_functions_of_the_committed_numbers(committed):
    m = dict(committed)
    # metrics.json is written with sorted keys; the claims list the runs in the study's order.
    for key, order in (("regulation", ch5.REGULATION), ("load", ch5.LOAD), ("following", ch5.FOLLOWING),
                       ("tracking", tuple(ch5.TRACKING) + ch5.COMPARISON)):
        m[key] = {k: m[key][k] for k in order}
    sim = {float(k): v for k, v in m["simple"]["schedules"].items()}
    again = [ch5.claim_fig53(sim), ch5.claim_fig55(sim), ch5.claim_theorem(m["simple"]["theorem_5_2"]),
             ch5.claim_schedule_end(m["probes"]["schedule_end"]), ch5.claim_regulation_fastest(m["regulation"]),
             ch5.claim_two_lines(m["regulation"]), ch5.claim_share(m["regulation"]),
             ch5.claim_chattering(m["regulation"]), ch5.claim_load(m["load"]), ch5.claim_following(m["following"]),
             ch5.claim_order(m["tracking"]), ch5.claim_tracking_best(m["tracking"])]
    assert [(c["id"], c["verdict"], c["numbers"]) for c in again] == \
           [(c["id"], c["verdict"], c["numbers"]) for c in m["claims"]]
    page = REPORT.read_text()
    for c in m["claims"]:
        assert f"({c['id']}) {c['text']} | **{c['verdict']}** | {c['numbers']} |" in page
    assert ch5.COMMAND in page and "](chapter5/fig5_5.png)" in page


def _tracking(rms, mx, fixed=(0.004, 0.009)):
    rows = {"p=8, lam=15": fixed[0], "p=22, lam=3": fixed[1]}
    out = {k: {"after_reaching": {"rms": v, "max": v, "from": 0.1}} for k, v in rows.items()}
    for k in ch5.ADAPTIVE_ROWS:
        out[k] = {"after_reaching": {"rms": rms, "max": mx, "from": 0.1}}
    return out


def test_the_order_of_1e_3_claim_is_a_stated_number():
    assert ch5.claim_order(_tracking(0.001, 0.003))["verdict"] == "confirmed"
    assert ch5.claim_order(_tracking(0.001, 0.004))["verdict"] == "not confirmed"     # max above 10^-2.5 m
    assert ch5.claim_order(_tracking(0.0035, 0.003))["verdict"] == "not confirmed"
    assert ch5.claim_tracking_best(_tracking(0.001, 0.003))["verdict"] == "confirmed"
    assert ch5.claim_tracking_best(_tracking(0.005, 0.005))["verdict"] == "not confirmed"


def test_regulation_claims_on_constructed_numbers():
    def reg(times, lines=(2, 2, 2), shares=(0.9, 0.85, 0.8)):
        out = {k: {"settle_time": t, "u_total_variation": [1.0, 1.0, 1.0]} for k, t in times.items()}
        out["adaptive"]["joints"] = [{"lines": k, "sliding_share": s} for k, s in zip(lines, shares)]
        return out

    fast = {"p=5, c=1": None, "p=5, c=5": 2.0, "p=1, c=1": None, "p=1, c=5": 3.0, "adaptive": 1.5}
    assert ch5.claim_regulation_fastest(reg(fast))["verdict"] == "confirmed"
    assert ch5.claim_regulation_fastest(reg(dict(fast, adaptive=None)))["verdict"] == "not confirmed"
    assert ch5.claim_two_lines(reg(fast, lines=(2, 3, 2)))["verdict"] == "partly confirmed"
    assert ch5.claim_share(reg(fast, shares=(0.79, 0.5, 0.7)))["verdict"] == "not confirmed"


def test_simplified_system_figures_are_deterministic(tmp_path):
    sim = ch5.simple_schedules()
    for name in ("a", "b"):
        ch5.fig_5_3(sim, tmp_path / f"{name}.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (ROOT / "docs" / "chapter5" / "fig5_3.png").read_bytes()


def test_bad_out_is_one_line_and_exit_2(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert ch5.main(["--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert "not a folder" in err and "Traceback" not in err
